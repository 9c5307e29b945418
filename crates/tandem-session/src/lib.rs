//! # tandem-session — the deterministic session stack
//!
//! [`SessionStack`] joins the planners of `tandem-planner` and the control-sharing classes of
//! `tandem-control` into one state machine: `tick(input) -> output`, inputs are session time
//! and the device pose, outputs are the guidance torsor, the authority weight, the intent
//! estimate, plan updates and events ([`TickInput`], [`TickOutput`]; which message goes on
//! which recorded channel, and back: [`OutputChannel`], [`TickDecoder`]).
//! [`SimulatedOperator`] is a device source that follows the guidance (with scripted intents,
//! [`OperatorScript`]); [`run_trial`] runs a whole simulated trial and [`OutputDigest`]
//! fingerprints an output stream. [`run_session`] is the session loop every caller shares
//! (device → stack → sinks, until an end condition). [`fit_participant`] fits the simulated
//! operator's hand model back to a recorded hand.
//!
//! Two modules stay namespaces of free functions, their items not also at the crate root:
//! [`tick_block`] (the compact tick encoding: `tick_block::push_raw`, `tick_block::decode`,
//! …) and [`hand_fit`] (the fit's estimators: `hand_fit::stochastic`, `hand_fit::window`,
//! …). [`script_limits`] holds the bounds of operator scripts.
//!
//! **Determinism.** Same scene, config, seed and inputs → bit-identical outputs: no clock, no
//! IO, no hash-map iteration, no threads in the stack, one seeded generator. (The offline
//! participant fit spreads independent computations over threads with [`ordered_map`],
//! whose results do not depend on them.)

mod channel;
mod config;
mod config_override;
mod digest;
pub mod hand_fit;
mod io;
mod lossless;
mod operator;
mod participant;
mod runner;
mod script;
mod stack;
pub mod tick_block;
mod trial;

pub use channel::{
    ChannelSpec, INPUT, Messages, Multiplicity, OutputChannel, OutputMessage, TickDecoder,
    input_schema,
};
pub use config::{ConfigError, MAX_PLAN_WORK_PER_TICK, PLAN_WORK_PER_TICK, SessionConfig};
pub use config_override::ConfigOverride;
pub use digest::{OUTPUT_TOPICS, OutputDigest, push_frame};
pub use io::{
    AuthorityMsg, EventKind, EventMsg, GeometricPlanMsg, GuidanceMsg, IntentCandidate, IntentMsg,
    MAX_CANDIDATES, MilestoneMsg, Mode, ObstaclePose, ObstaclesMsg, PlanReason, PoseMsg,
    RejectReason, TickInput, TickOutput, TopologicalPlanMsg, TopologicalStepMsg, TreeMsg,
};
pub use lossless::JsonF64;
pub use operator::{OperatorError, SimulatedOperator, profile_at};
pub use participant::{
    FitError, FitOptions, FitQuality, FitSample, FittedIntent, FittedParams, FittedTarget,
    IntentEnd, ParticipantFit, fit_participant, route,
};
pub use runner::{
    BoxError, Device, DeviceEnd, DeviceInput, EndConditions, EndReason, FnSink,
    MAX_REJECTED_IN_A_ROW, ParticipantEnd, RecordedInputs, RunOutcome, TickSink, run_session,
};
pub use script::{
    HandOrder, IntentProfile, IntentSpec, OperatorParams, OperatorScript, Response, ScriptError,
    limits as script_limits,
};
pub use stack::{SessionCounters, SessionError, SessionStack, TIME_RESYNC_INPUTS};
pub use trial::{SummaryBuilder, TrialError, TrialSpec, TrialSummary, run_trial};

/// The planner's enums that the messages carry ([`MilestoneMsg::kind`],
/// [`TopologicalStepMsg::strategy`]), so that a reader of messages needs no planner
/// dependency. The typed ids of the messages are `tandem_model`'s (`PlaceId`, `BorderId`,
/// `ObstacleId`), not re-exported.
pub use tandem_planner::{MilestoneKind, Strategy};

mod ordered;
pub use ordered::ordered_map;
