//! # tandem-replay — re-run the planner stack against recordings
//!
//! [`replay::replay_file`] streams a recording, rebuilds its scene from the attachment and its
//! configuration and seed from `/session/info`, feeds the recorded inputs tick by tick into
//! the current [`tandem_session::SessionStack`] (optionally with configuration overrides),
//! compares every output channel with the recorded one and reports ([`report`]):
//! bit-identical with the output digest, or per channel the first divergence, the number of
//! differing messages and, for the torsor and the authority weight, max and RMS differences —
//! with the trial metrics side by side. [`batch`] replays many recordings on several threads
//! with a result independent of the thread count, in deterministic shards. [`doctor`] reads a
//! recording's loop timing, refused inputs and bridge counters into a health verdict.

pub mod batch;
pub mod closed_loop;
pub mod corpus;
pub mod doctor;
pub mod fit;
pub mod replay;
pub mod report;

pub use fit::{FitReport, fit_file};
pub use replay::{ReplayError, ReplayOptions, replay_file};
pub use report::ReplayReport;
