//! # tandem-recording — the session recording contract
//!
//! What a Tandem session writes to MCAP and how it is read back ([`session`]): the topics and
//! schemas of [`tandem_session::channel`], the `/session/info` header and the scene
//! attachments ([`session::SessionHeader`]), the recorder as a session sink, and a streaming
//! reader that returns a recording tick by tick and decodes it back into `TickOutput`s.
//!
//! The generic MCAP layer underneath (crash-safe writer, streaming reader, recovery, info) is
//! the `tandem-mcap` crate, re-exported here so that `tandem_recording::Recorder` and friends
//! keep working; see its documentation for the file layout and the crash-safety contract.
//!
//! [`loop_timing`] is `/session/loop`, the wall-clock timing of a live session's loop, which
//! a live runner writes beside the outputs (never part of them: replays do not compare it).
//!
//! [`read_ahead::ReadAhead`] reads a session's ticks on a thread of its own, for the callers
//! that stream a whole recording (replay, conversion).
//!
//! [`SessionEnd`] is the `session_end` record (how the session ended, [`EndReason`], the
//! stack's and the bridge's counters) and [`TrialLabels`] the labels a study puts on a trial:
//! each written and read in one place, tolerant of the keys of other versions.
//!
//! [`scene_file`] reads a scene and its meshes from disk (with the limits on mesh paths and
//! sizes) for the recorder's callers: `tandem run`, `tandem plan`, the study loader.

pub mod loop_timing;
pub mod read_ahead;
pub mod scene_file;
pub mod session;
mod session_end;
pub mod ticks;
mod trial_labels;

pub use session_end::{BridgeCounters, EndReason, SESSION_END, SessionEnd, SessionEndError};
pub use trial_labels::{LabelError, TrialLabels};

pub use tandem_mcap::*;
