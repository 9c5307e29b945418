//! # tandem-replay — re-run the planner stack against recordings
//!
//! [`replay_file`] streams a recording, rebuilds its scene from the attachment and its
//! configuration and seed from `/session/info`, feeds the recorded inputs tick by tick into
//! the current [`tandem_session::SessionStack`] (optionally with configuration overrides),
//! compares every output channel with the recorded one and reports ([`ReplayReport`]):
//! bit-identical with the output digest, or per channel the first divergence, the number of
//! differing messages and, for the torsor and the authority weight, max and RMS differences —
//! with the trial metrics side by side. [`replay_batch`] replays many recordings on several
//! threads with a result independent of the thread count, in deterministic shards
//! ([`Shard`]). [`closed_loop_file`] is the counterfactual replay of a fitted participant
//! ([`fit_file`]), validated on the hands of [`corpus`]. [`diagnose`] reads a recording's
//! loop timing, refused inputs and bridge counters into a health verdict.
//!
//! [`corpus`] stays a module: a namespace of the validation corpus's functions
//! (`corpus::generate`, `corpus::evaluate`, `corpus::table`), whose items are not also at
//! the crate root; so does [`fidelity_limits`], the thresholds' constants.

mod batch;
mod closed_loop;
pub mod corpus;
mod doctor;
mod fit;
mod replay;
mod report;

pub use batch::{
    ClosedLoopRow, MergeError, RowMetrics, Shard, ShardError, ShardReport, SummaryRow,
    closed_loop_batch, config_digest, list_digest, list_recordings, merge_reports, replay_batch,
    shard_file_name,
};
pub use closed_loop::{
    ClosedLoopOptions, CounterfactualReport, Fidelity, Intervals, Parting, Range, TrialMetrics,
    closed_loop_file, fidelity_limits, time_limit,
};
pub use doctor::{
    BridgeReport, Check, CheckStatus, DEFAULT_GAP_PERIODS, DEFAULT_JITTER_PERIODS,
    DEFAULT_MAX_DROPPED_PCT, DEFAULT_MAX_GAP_MS, DEFAULT_MAX_P99_JITTER_MS,
    DEFAULT_MAX_REJECTED_PCT, DEFAULT_MAX_ROUND_TRIP_P99_MS, DEFAULT_MIN_RATE_FRACTION,
    DeviceClockReport, DoctorError, DoctorReport, LATE_STEP_FACTOR, LoopReport, RejectedReport,
    RoundTripReport, Thresholds, diagnose,
};
pub use fit::{FitReport, fit_file};
pub use replay::{
    ReplayError, ReplayOptions, attachments, rebuild_scene, replay_config, replay_file,
};
pub use report::{ChannelDiff, ReplayReport};
