//! The output contract: for every channel a session records, its topic, schema name and
//! version, how a [`TickOutput`] is encoded into messages and how recorded messages decode
//! back into a [`TickOutput`]. The recorder, the digest, the replayer and both viewer paths go
//! through this module, so that a channel is described in one place.
//!
//! | channel | topic | schema | messages per tick |
//! |---|---|---|---|
//! | [`INPUT`] | `/device/pose` | `tandem.DevicePose.v1` | one ([`TickInput`]) |
//! | [`OutputChannel::TopologicalPlan`] | `/plan/topological` | `tandem.TopologicalPlan.v1` | on plan ticks |
//! | [`OutputChannel::GeometricPlan`] | `/plan/geometric` | `tandem.GeometricPlan.v1` | on plan ticks |
//! | [`OutputChannel::Guidance`] | `/guidance/torsor` | `tandem.Guidance.v1` | one |
//! | [`OutputChannel::Authority`] | `/authority/weight` | `tandem.Authority.v1` | one |
//! | [`OutputChannel::Intent`] | `/intent/estimate` | `tandem.Intent.v1` | one |
//! | [`OutputChannel::Obstacles`] | `/scene/obstacles` | `tandem.Obstacles.v1` | one |
//! | [`OutputChannel::Events`] | `/monitor/events` | `tandem.Event.v1` | one per event |
//!
//! "Messages per tick" is the stream of a live session (what the digest, the replayer and the
//! live viewer see). A recording (schema v2) holds every tick in compact blocks
//! ([`crate::tick_block`]) and these channels' JSON as a lower-rate mirror; a v1 recording
//! holds exactly the messages of this table.
//!
//! The output channels are one table (`output_channels!` below): adding one is adding a row
//! (and the field to [`TickOutput`], and the code filling it in the stack).
//! Within a tick the outputs come in [`OutputChannel::ALL`] order (the digest order).
//! [`TickOutput::messages`] lists them without allocating; [`TickDecoder`] turns them back
//! into the very [`TickOutput`] the stack produced, including the fields that are not on the
//! wire (`accepted`, `place`, `step`, `goal_reached`), which it derives from the events, the
//! recorded input and the scene model.

use crate::io::*;
use crate::stack::SessionError;
use schemars::{Schema, schema_for};
use serde::{Serialize, Serializer};
use std::sync::Arc;
use tandem_model::EnvironmentModel;

/// What one recorded channel is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChannelSpec {
    /// MCAP topic.
    pub topic: &'static str,
    /// Schema name without its version, e.g. `tandem.Guidance`.
    pub schema_name: &'static str,
    /// Schema version (bumped with any change of the message's shape).
    pub schema_version: u32,
}

impl ChannelSpec {
    /// The versioned schema name written to a recording, e.g. `tandem.Guidance.v1`.
    pub fn schema_id(&self) -> String {
        format!("{}.v{}", self.schema_name, self.schema_version)
    }
}

/// The input channel: every [`TickInput`], exactly as received (the replayer feeds these).
pub const INPUT: ChannelSpec = ChannelSpec {
    topic: "/device/pose",
    schema_name: "tandem.DevicePose",
    schema_version: 1,
};

/// The JSON Schema of the input channel.
pub fn input_schema() -> Schema {
    schema_for!(TickInput)
}

/// How many messages a channel carries per tick, and so how its [`TickOutput`] field is held.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Multiplicity {
    /// Exactly one (a plain field).
    EveryTick,
    /// One on the ticks that made a plan, none otherwise (an `Option` field).
    OnPlan,
    /// One per event of the tick (a `Vec` field).
    PerEvent,
}

/// The `k`-th message of a field held with the given multiplicity.
macro_rules! nth {
    (EveryTick, $field:expr, $k:expr) => {
        Some(&$field).filter(|_| $k == 0)
    };
    (OnPlan, $field:expr, $k:expr) => {
        $field.as_ref().filter(|_| $k == 0)
    };
    (PerEvent, $field:expr, $k:expr) => {
        $field.get($k)
    };
}

/// Stores one decoded message into a field held with the given multiplicity.
macro_rules! store {
    (EveryTick, $field:expr, $v:expr) => {
        $field = $v
    };
    (OnPlan, $field:expr, $v:expr) => {
        $field = Some($v)
    };
    (PerEvent, $field:expr, $v:expr) => {
        $field.push($v)
    };
}

/// The output channels, one row each: the variant (of [`OutputChannel`] and
/// [`OutputMessage`]) and message type, the topic, (schema name, schema version), the
/// multiplicity and the [`TickOutput`] field. Everything else in this module is generated from the rows.
macro_rules! output_channels {
    ($(
        $(#[$doc:meta])*
        $variant:ident($ty:ty) = $topic:literal, ($schema:literal, $version:literal), $mult:ident, $field:ident;
    )*) => {
        /// An output channel of the session stack.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum OutputChannel {
            $( $(#[$doc])* $variant, )*
        }

        /// One output message, borrowed from a [`TickOutput`]. Serialises as the message itself
        /// (the recorded JSON).
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub enum OutputMessage<'a> {
            $( $(#[$doc])* $variant(&'a $ty), )*
        }

        impl OutputChannel {
            /// Every output channel, in the order of a tick's messages (and of the digest).
            pub const ALL: [OutputChannel; OutputChannel::COUNT] = [$(OutputChannel::$variant),*];

            /// How many output channels there are.
            pub const COUNT: usize = [$($topic),*].len();

            /// Topic and schema of the channel.
            pub const fn spec(self) -> ChannelSpec {
                match self {
                    $(OutputChannel::$variant => ChannelSpec {
                        topic: $topic,
                        schema_name: $schema,
                        schema_version: $version,
                    },)*
                }
            }

            /// How many messages the channel carries per tick.
            pub const fn multiplicity(self) -> Multiplicity {
                match self {
                    $(OutputChannel::$variant => Multiplicity::$mult,)*
                }
            }

            /// The JSON Schema of the channel's message type.
            pub fn schema(self) -> Schema {
                match self {
                    $(OutputChannel::$variant => schema_for!($ty),)*
                }
            }

            /// The `k`-th message of this channel in `out`.
            pub fn message(self, out: &TickOutput, k: usize) -> Option<OutputMessage<'_>> {
                match self {
                    $(OutputChannel::$variant => {
                        nth!($mult, out.$field, k).map(OutputMessage::$variant)
                    })*
                }
            }

            /// Decodes one recorded message of this channel into `out`.
            pub(crate) fn decode_into(self, json: &[u8], out: &mut TickOutput) -> serde_json::Result<()> {
                match self {
                    $(OutputChannel::$variant => {
                        store!($mult, out.$field, serde_json::from_slice::<$ty>(json)?)
                    })*
                }
                Ok(())
            }
        }

        impl OutputMessage<'_> {
            /// The channel the message goes on.
            pub fn channel(&self) -> OutputChannel {
                match self {
                    $(OutputMessage::$variant(_) => OutputChannel::$variant,)*
                }
            }
        }

        impl Serialize for OutputMessage<'_> {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                match self {
                    $(OutputMessage::$variant(m) => m.serialize(s),)*
                }
            }
        }
    };
}

output_channels! {
    /// `/plan/topological`: [`TickOutput::topological_plan`].
    TopologicalPlan(TopologicalPlanMsg) =
        "/plan/topological", ("tandem.TopologicalPlan", 1), OnPlan, topological_plan;
    /// `/plan/geometric`: [`TickOutput::geometric_plan`].
    GeometricPlan(GeometricPlanMsg) =
        "/plan/geometric", ("tandem.GeometricPlan", 1), OnPlan, geometric_plan;
    /// `/guidance/torsor`: [`TickOutput::guidance`].
    Guidance(GuidanceMsg) = "/guidance/torsor", ("tandem.Guidance", 1), EveryTick, guidance;
    /// `/authority/weight`: [`TickOutput::authority`].
    Authority(AuthorityMsg) = "/authority/weight", ("tandem.Authority", 1), EveryTick, authority;
    /// `/intent/estimate`: [`TickOutput::intent`].
    Intent(IntentMsg) = "/intent/estimate", ("tandem.Intent", 1), EveryTick, intent;
    /// `/scene/obstacles`: [`TickOutput::obstacles`].
    Obstacles(ObstaclesMsg) = "/scene/obstacles", ("tandem.Obstacles", 1), EveryTick, obstacles;
    /// `/monitor/events`: [`TickOutput::events`], one message per event.
    Events(EventMsg) = "/monitor/events", ("tandem.Event", 1), PerEvent, events;
}

impl OutputChannel {
    /// The channel's topic.
    pub const fn topic(self) -> &'static str {
        self.spec().topic
    }

    /// The channel recorded on `topic`.
    pub fn from_topic(topic: &str) -> Option<OutputChannel> {
        Self::ALL.into_iter().find(|c| c.topic() == topic)
    }

    /// Position in [`OutputChannel::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }
}

impl OutputMessage<'_> {
    /// The topic the message goes on.
    pub fn topic(&self) -> &'static str {
        self.channel().topic()
    }

    /// Appends the message's JSON (the bytes a recording holds) to `buf`.
    pub fn write_json(&self, buf: &mut Vec<u8>) -> serde_json::Result<()> {
        serde_json::to_writer(buf, self)
    }

    /// Appends the message's wire form ([`crate::tick_block::write_wire`]: its block words,
    /// or its JSON for a plan or an event) to `buf`: equal exactly when the messages are
    /// equal bit for bit.
    pub fn write_wire(&self, buf: &mut Vec<u8>) -> serde_json::Result<()> {
        crate::tick_block::write_wire(self, buf)
    }
}

/// The messages of one tick, in [`OutputChannel::ALL`] order ([`TickOutput::messages`]).
#[derive(Clone, Debug)]
pub struct Messages<'a> {
    out: &'a TickOutput,
    channel: usize,
    k: usize,
}

impl<'a> Iterator for Messages<'a> {
    type Item = OutputMessage<'a>;

    fn next(&mut self) -> Option<OutputMessage<'a>> {
        while let Some(&ch) = OutputChannel::ALL.get(self.channel) {
            if let Some(m) = ch.message(self.out, self.k) {
                self.k += 1;
                return Some(m);
            }
            self.channel += 1;
            self.k = 0;
        }
        None
    }
}

impl TickOutput {
    /// Every output message of the tick, in [`OutputChannel::ALL`] order; allocates nothing.
    pub fn messages(&self) -> Messages<'_> {
        Messages {
            out: self,
            channel: 0,
            k: 0,
        }
    }
}

/// Rebuilds the [`TickOutput`]s of a recorded session, tick by tick in order. The fields that
/// are not recorded follow from what is: `accepted` (no `input_rejected` event), `goal_reached`
/// (a `goal_reached` event so far), `step` (the last `step_started`, 0 after a `replan`) and
/// `place` (the scene model's place at the accepted input's position, held over rejected
/// inputs; `None` without a model).
#[derive(Clone, Debug, Default)]
pub struct TickDecoder {
    model: Option<Arc<EnvironmentModel>>,
    goal_reached: bool,
    step: u32,
    place: Option<PlaceId>,
}

impl TickDecoder {
    /// A decoder for a session in `model` (without it, `place` decodes as `None`).
    pub fn new(model: Option<Arc<EnvironmentModel>>) -> Self {
        TickDecoder {
            model,
            ..Default::default()
        }
    }

    /// Decodes tick `tick`: its recorded `input` and its output messages as (topic, JSON) in
    /// file order (topics that are not output channels are skipped). `out` is overwritten.
    /// The first message that does not decode is the error.
    pub fn decode<'m>(
        &mut self,
        tick: u64,
        input: Option<&TickInput>,
        messages: impl IntoIterator<Item = (&'m str, &'m [u8])>,
        out: &mut TickOutput,
    ) -> Result<(), SessionError> {
        let mut first = None;
        self.decode_lenient(tick, input, messages, out, |e| {
            first.get_or_insert(e);
        });
        first.map_or(Ok(()), Err)
    }

    /// Like [`decode`](Self::decode), but a message that does not decode is handed to
    /// `skipped` and the rest of the tick is decoded (its channel keeps its default value).
    pub fn decode_lenient<'m>(
        &mut self,
        tick: u64,
        input: Option<&TickInput>,
        messages: impl IntoIterator<Item = (&'m str, &'m [u8])>,
        out: &mut TickOutput,
        mut skipped: impl FnMut(SessionError),
    ) {
        *out = TickOutput::default();
        for (topic, json) in messages {
            let Some(ch) = OutputChannel::from_topic(topic) else {
                continue;
            };
            if let Err(source) = ch.decode_into(json, out) {
                skipped(SessionError::Decode {
                    topic: topic.to_string(),
                    tick,
                    source,
                });
            }
        }
        out.tick = tick;
        out.time = out.guidance.time;
        self.derive(input, out);
    }

    /// Like [`decode`](Self::decode), for a tick whose recorded messages are already decoded
    /// (a schema v2 block holds the wire fields): `out` becomes `wire` with the derived fields.
    pub fn decode_wire(
        &mut self,
        input: Option<&TickInput>,
        wire: &TickOutput,
        out: &mut TickOutput,
    ) {
        out.clone_from(wire);
        self.derive(input, out);
    }

    /// Advances over a tick whose recorded messages are known to equal `out`'s (for instance
    /// byte-identical to a replay's), without decoding them.
    pub fn skip(&mut self, input: Option<&TickInput>, out: &TickOutput) {
        self.advance(input, &out.events);
    }

    /// Fills the fields that are not recorded.
    fn derive(&mut self, input: Option<&TickInput>, out: &mut TickOutput) {
        out.accepted = self.advance(input, &out.events);
        out.goal_reached = self.goal_reached;
        out.step = self.step;
        out.place = self.place;
    }

    /// Updates the state with one tick; says whether its input was accepted.
    fn advance(&mut self, input: Option<&TickInput>, events: &[EventMsg]) -> bool {
        let mut accepted = true;
        for e in events {
            match e.event {
                EventKind::InputRejected { .. } => accepted = false,
                EventKind::GoalReached => self.goal_reached = true,
                EventKind::Replan { .. } => self.step = 0,
                EventKind::StepStarted { step, .. } => self.step = step,
                _ => {}
            }
        }
        if accepted {
            self.place = match (&self.model, input) {
                (Some(m), Some(i)) => m.place_at(&i.pose.position),
                _ => None,
            };
        }
        accepted
    }
}
