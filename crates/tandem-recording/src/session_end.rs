//! The `session_end` metadata record, typed: how a session ended ([`EndReason`]), the stack's
//! counters, the bridge's counters ([`BridgeCounters`]) and, for a derived recording, what it
//! was derived from. Written by [`SessionEnd::to_metadata`] and read by
//! [`SessionEnd::from_metadata`], here only.
//!
//! The record is a map of text keys to text values, written sorted by key:
//!
//! | key | written by | value |
//! |---|---|---|
//! | `ended_by` | live runs, counterfactuals | an [`EndReason`]'s text |
//! | `ticks` | all | ticks recorded, decimal |
//! | `accepted`, `rejected`, `plans` | live runs | the stack's counters, decimal |
//! | `goal_reached` | live runs | `true` or `false` |
//! | `bridge.<name>` | live runs on a UDP or web device | the bridge's counters, decimal |
//! | `replay_of` | `replay --record` | the recording replayed |
//! | `counterfactual_of` | `replay --closed-loop --record` | the recording fitted |
//!
//! Every key is optional (a replay writes two, a recording closed by a test none). Reading
//! is tolerant of other versions: a key this version does not know is kept in
//! [`SessionEnd::other`] (or [`BridgeCounters::other`]) and written back unchanged, and an
//! end reason it does not know is read as [`EndReason::Other`] with its text. A known key
//! whose value does not parse is a [`SessionEndError`] naming the key. Writing what was read
//! gives the same map, so the bytes of a file are the same as before the types.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::collections::BTreeMap;
use std::fmt;
use tandem_session::{DeviceEnd, ParticipantEnd};

/// The name of the metadata record.
pub const SESSION_END: &str = "session_end";

/// Why a session ended, as recorded in `session_end` and study manifests. The one source of
/// each reason's text ([`EndReason::as_str`]).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum EndReason {
    /// `goal`: the goal was reached.
    Goal,
    /// `duration`: the maximum duration was reached.
    Duration,
    /// `interrupted`: interrupted (Ctrl-C).
    Interrupted,
    /// `sink`: a sink stopped the session.
    Sink,
    /// `device-silent`: a live device sent nothing for too long.
    DeviceSilent,
    /// `device-invalid`: the stack refused every input for too long.
    DeviceInvalid,
    /// `inputs-exhausted`: recorded inputs ran out (a replay's device).
    InputsExhausted,
    /// `participant-done`: the participant said the task is done.
    ParticipantDone,
    /// `participant-gave-up`: the participant gave up.
    ParticipantGaveUp,
    /// A reason this version does not know (written by another version), kept as written.
    Other(String),
}

impl EndReason {
    /// Every known reason (not [`EndReason::Other`]).
    pub const KNOWN: [EndReason; 9] = [
        EndReason::Goal,
        EndReason::Duration,
        EndReason::Interrupted,
        EndReason::Sink,
        EndReason::DeviceSilent,
        EndReason::DeviceInvalid,
        EndReason::InputsExhausted,
        EndReason::ParticipantDone,
        EndReason::ParticipantGaveUp,
    ];

    /// The recorded text: `goal`, `duration`, `device-silent`, … (an unknown reason's own).
    pub fn as_str(&self) -> &str {
        match self {
            EndReason::Goal => "goal",
            EndReason::Duration => "duration",
            EndReason::Interrupted => "interrupted",
            EndReason::Sink => "sink",
            EndReason::DeviceSilent => "device-silent",
            EndReason::DeviceInvalid => "device-invalid",
            EndReason::InputsExhausted => "inputs-exhausted",
            EndReason::ParticipantDone => "participant-done",
            EndReason::ParticipantGaveUp => "participant-gave-up",
            EndReason::Other(text) => text,
        }
    }

    /// The reason recorded as `text`; a text no known reason has is [`EndReason::Other`].
    pub fn parse(text: &str) -> EndReason {
        EndReason::KNOWN
            .into_iter()
            .find(|r| r.as_str() == text)
            .unwrap_or_else(|| EndReason::Other(text.to_string()))
    }

    /// The device failed (`device-silent`, `device-invalid`): the trial is not a result.
    /// An unknown reason is not a device failure.
    pub fn is_device_failure(&self) -> bool {
        matches!(self, EndReason::DeviceSilent | EndReason::DeviceInvalid)
    }
}

impl From<tandem_session::EndReason> for EndReason {
    fn from(r: tandem_session::EndReason) -> EndReason {
        use tandem_session::EndReason as S;
        match r {
            S::Goal => EndReason::Goal,
            S::Duration => EndReason::Duration,
            S::Interrupted => EndReason::Interrupted,
            S::Sink => EndReason::Sink,
            S::Device(DeviceEnd::Silent) => EndReason::DeviceSilent,
            S::Device(DeviceEnd::InputsExhausted) => EndReason::InputsExhausted,
            S::Participant(ParticipantEnd::Done) => EndReason::ParticipantDone,
            S::Participant(ParticipantEnd::GaveUp) => EndReason::ParticipantGaveUp,
            S::DeviceInvalid => EndReason::DeviceInvalid,
        }
    }
}

impl fmt::Display for EndReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Serialize for EndReason {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for EndReason {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<EndReason, D::Error> {
        Ok(EndReason::parse(&String::deserialize(d)?))
    }
}

/// A `session_end` value that does not parse.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SessionEndError {
    /// A known key holds a value of the wrong kind.
    #[error("session_end: `{key}` = {value:?} is not {expected}")]
    Value {
        /// The key.
        key: String,
        /// Its value, as recorded.
        value: String,
        /// What it should be.
        expected: &'static str,
    },
    /// `ended_by` is empty.
    #[error("session_end: `ended_by` is empty")]
    EmptyReason,
}

/// Parses the value of `key` as a `T` (`expected` names it for the error).
fn parse<T: std::str::FromStr>(
    key: &str,
    value: &str,
    expected: &'static str,
) -> Result<T, SessionEndError> {
    value.parse().map_err(|_| SessionEndError::Value {
        key: key.to_string(),
        value: value.to_string(),
        expected,
    })
}

/// Defines [`BridgeCounters`] and its key table once.
macro_rules! bridge_counters {
    ($($(#[$doc:meta])* $name:ident),* $(,)?) => {
        /// The counters a device's bridge keeps (`bridge.<name>` in `session_end`): the
        /// packet counters of a UDP or web device and the device's clock mapping. Each is
        /// `None` when not recorded (older versions recorded fewer).
        #[derive(Clone, Debug, Default, PartialEq, Eq)]
        pub struct BridgeCounters {
            $($(#[$doc])* pub $name: Option<u64>,)*
            /// Counters of a particular device (`hellos`, `web_*`, …) or of another
            /// version, by name (without `bridge.`).
            pub other: BTreeMap<String, u64>,
        }

        impl BridgeCounters {
            /// The named counters, by name (without `bridge.`).
            fn named(&self) -> [(&'static str, Option<u64>); [$(stringify!($name)),*].len()] {
                [$((stringify!($name), self.$name)),*]
            }

            /// The slot of counter `name`, if it is a named one.
            fn slot(&mut self, name: &str) -> Option<&mut Option<u64>> {
                match name {
                    $(stringify!($name) => Some(&mut self.$name),)*
                    _ => None,
                }
            }
        }
    };
}

bridge_counters! {
    /// Pose packets accepted.
    accepted,
    /// Dropped: wrong length, magic, version, CRC or non-finite values.
    malformed,
    /// Dropped: larger than a pose packet.
    oversized,
    /// Dropped: sequence number before the last accepted one.
    out_of_order,
    /// Dropped: same sequence number as the last accepted one.
    duplicate,
    /// Dropped: timestamp not after the last accepted one.
    stale_time,
    /// Dropped: from another peer than the one the session serves.
    foreign_peer,
    /// Guidance packets sent.
    sent,
    /// Times the bridge re-anchored on a new stream.
    resynced,
    /// Sequence numbers that never arrived.
    lost,
    /// Gaps in the accepted sequence.
    seq_gaps,
    /// The device's timestamp of the first accepted pose, ns.
    clock_offset_ns,
    /// Unix time when it was accepted, ns.
    clock_anchor_unix_ns,
}

impl BridgeCounters {
    /// The prefix of the bridge's keys in `session_end`.
    pub const PREFIX: &'static str = "bridge.";

    /// The causes of a dropped packet, in the order of their names.
    pub const DROP_CAUSES: [&'static str; 6] = [
        "duplicate",
        "foreign_peer",
        "malformed",
        "out_of_order",
        "oversized",
        "stale_time",
    ];

    /// The counters a device reports (`Device::counters`), by name.
    pub fn from_device(counters: &BTreeMap<String, u64>) -> BridgeCounters {
        let mut b = BridgeCounters::default();
        for (name, v) in counters {
            b.set(name, *v);
        }
        b
    }

    /// Sets counter `name` (a named one, or one of [`Self::other`]).
    fn set(&mut self, name: &str, v: u64) {
        match self.slot(name) {
            Some(slot) => *slot = Some(v),
            None => {
                self.other.insert(name.to_string(), v);
            }
        }
    }

    /// Every recorded counter by name (without `bridge.`), sorted.
    pub fn all(&self) -> BTreeMap<String, u64> {
        let named = self.named().into_iter();
        let named = named.filter_map(|(k, v)| Some((k.to_string(), v?)));
        named.chain(self.other.clone()).collect()
    }

    /// The dropped packets by cause ([`Self::DROP_CAUSES`]; an unrecorded cause counts 0).
    pub fn dropped_by_cause(&self) -> BTreeMap<String, u64> {
        let all = self.all();
        let count = |k: &str| all.get(k).copied().unwrap_or(0);
        let causes = Self::DROP_CAUSES.iter();
        causes.map(|k| (k.to_string(), count(k))).collect()
    }
}

/// Written as the map of [`BridgeCounters::all`] (`{"accepted": 10, …}`), as the counters
/// were before they were typed.
impl Serialize for BridgeCounters {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.all().serialize(s)
    }
}

/// The `session_end` record of a recording.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SessionEnd {
    /// How the session ended (`ended_by`; a replay's record has none).
    pub ended_by: Option<EndReason>,
    /// Ticks recorded (`ticks`).
    pub ticks: Option<u64>,
    /// Inputs the stack accepted (`accepted`).
    pub accepted: Option<u64>,
    /// Inputs the stack refused (`rejected`).
    pub rejected: Option<u64>,
    /// Plans made (`plans`).
    pub plans: Option<u64>,
    /// The goal was reached (`goal_reached`).
    pub goal_reached: Option<bool>,
    /// The bridge's counters (`bridge.*`), if the device had a bridge.
    pub bridge: Option<BridgeCounters>,
    /// The recording this one replays (`replay_of`).
    pub replay_of: Option<String>,
    /// The recording this one is the counterfactual of (`counterfactual_of`).
    pub counterfactual_of: Option<String>,
    /// Keys this version does not know, with their values, kept as read and written back
    /// (a known key put here is written as is unless its typed field is set, which wins).
    pub other: BTreeMap<String, String>,
}

impl SessionEnd {
    /// The record as written: text keys and values, sorted by key.
    pub fn to_metadata(&self) -> BTreeMap<String, String> {
        let mut m = self.other.clone();
        let mut put = |k: &str, v: Option<String>| {
            if let Some(v) = v {
                m.insert(k.to_string(), v);
            }
        };
        put("ended_by", self.ended_by.as_ref().map(|r| r.to_string()));
        put("ticks", self.ticks.map(|n| n.to_string()));
        put("accepted", self.accepted.map(|n| n.to_string()));
        put("rejected", self.rejected.map(|n| n.to_string()));
        put("plans", self.plans.map(|n| n.to_string()));
        put("goal_reached", self.goal_reached.map(|b| b.to_string()));
        put("replay_of", self.replay_of.clone());
        put("counterfactual_of", self.counterfactual_of.clone());
        for (k, v) in self.bridge.iter().flat_map(BridgeCounters::all) {
            m.insert(format!("{}{k}", BridgeCounters::PREFIX), v.to_string());
        }
        m
    }

    /// The record read back from its metadata; see the module for the rules.
    pub fn from_metadata(m: &BTreeMap<String, String>) -> Result<SessionEnd, SessionEndError> {
        let mut end = SessionEnd::default();
        for (k, v) in m {
            end.read(k, v)?;
        }
        Ok(end)
    }

    /// Reads one key.
    fn read(&mut self, k: &str, v: &str) -> Result<(), SessionEndError> {
        const COUNT: &str = "an unsigned integer";
        match k {
            "ended_by" if v.is_empty() => return Err(SessionEndError::EmptyReason),
            "ended_by" => self.ended_by = Some(EndReason::parse(v)),
            "ticks" => self.ticks = Some(parse(k, v, COUNT)?),
            "accepted" => self.accepted = Some(parse(k, v, COUNT)?),
            "rejected" => self.rejected = Some(parse(k, v, COUNT)?),
            "plans" => self.plans = Some(parse(k, v, COUNT)?),
            "goal_reached" => self.goal_reached = Some(parse(k, v, "true or false")?),
            "replay_of" => self.replay_of = Some(v.to_string()),
            "counterfactual_of" => self.counterfactual_of = Some(v.to_string()),
            _ => match k.strip_prefix(BridgeCounters::PREFIX) {
                Some(name) => {
                    let n = parse(k, v, COUNT)?;
                    self.bridge
                        .get_or_insert_with(Default::default)
                        .set(name, n);
                }
                None => {
                    self.other.insert(k.to_string(), v.to_string());
                }
            },
        }
        Ok(())
    }

    /// The last `session_end` record among a recording's metadata, read (`None`: the
    /// recording was not closed).
    pub fn find(
        metadata: &[tandem_mcap::MetadataRecord],
    ) -> Option<Result<SessionEnd, SessionEndError>> {
        let m = metadata.iter().rev().find(|m| m.name == SESSION_END)?;
        Some(SessionEnd::from_metadata(&m.metadata))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests;
