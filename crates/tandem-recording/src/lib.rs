//! # tandem-recording — the session recording contract
//!
//! What a Tandem session writes to MCAP and how it is read back: the topics and schemas of
//! `tandem_session`'s channels ([`topics`]), the `/session/info` header and the scene
//! attachments ([`SessionHeader`]), the recorder as a session sink ([`SessionRecorder`]),
//! and a streaming reader that returns a recording tick by tick and decodes it back into
//! `TickOutput`s ([`SessionReader`]).
//!
//! The generic MCAP layer underneath (crash-safe writer, streaming reader, recovery, info) is
//! the `tandem-mcap` crate; see its documentation for the file layout and the crash-safety
//! contract. Of it, only [`RecorderOptions`] and [`RecordingError`] are re-exported here.
//!
//! [`LoopTiming`] is `/session/loop`, the wall-clock timing of a live session's loop, which
//! a live runner writes beside the outputs (never part of them: replays do not compare it).
//!
//! [`ReadAhead`] reads a session's ticks on a thread of its own, for the callers
//! that stream a whole recording (replay, conversion).
//!
//! [`SessionEnd`] is the `session_end` record (how the session ended, [`EndReason`], the
//! stack's and the bridge's counters) and [`TrialLabels`] the labels a study puts on a trial:
//! each written and read in one place, tolerant of the keys of other versions.
//!
//! [`load_scene`] reads a scene and its meshes from disk (with the limits on mesh paths and
//! sizes) for the recorder's callers: `tandem run`, `tandem plan`, the study loader;
//! [`write_atomic`] writes a file whole (manifests, reports), so that a crash leaves the old
//! one or the new one.
//!
//! # The recording contract
//!
//! | topic | schema | content |
//! |---|---|---|
//! | `/session/info` | `tandem.SessionInfo.v1` | once, at time 0: config, seed, scene digest, object, versions |
//! | `/session/ticks` | `tandem.TickBlock.v2` | every input and output, a block of up to 50 ticks per message ([`TickBlockMsg`]): what Tandem reads |
//! | `/device/pose` | `tandem.DevicePose.v1` | mirror: the input of one tick per 100 ms |
//! | `/plan/topological` | `tandem.TopologicalPlan.v1` | mirror: each new plan: steps, strategies, cost |
//! | `/plan/geometric` | `tandem.GeometricPlan.v1` | mirror: each new plan: milestones, step paths, trees, random configurations |
//! | `/guidance/torsor` | `tandem.Guidance.v1` | mirror: one tick per 100 ms |
//! | `/authority/weight` | `tandem.Authority.v1` | mirror: one tick per 100 ms |
//! | `/intent/estimate` | `tandem.Intent.v1` | mirror: one tick per 100 ms |
//! | `/scene/obstacles` | `tandem.Obstacles.v1` | mirror: moving obstacle poses, one tick per 100 ms |
//! | `/monitor/events` | `tandem.Event.v1` | mirror: each event |
//! | `/session/loop` | `tandem.LoopTiming.v1` | live runs, once per second of session time: wall-clock tick intervals ([`LoopTiming`]) |
//!
//! This is schema version 2 ([`SCHEMA_VERSION`]). Version 1 recordings (the goldens) have no
//! `/session/ticks`: every tick's input and outputs are JSON messages on the channels above,
//! and [`SessionReader`] reads them as before. The *mirror* channels of version 2 hold the same
//! JSON at a lower rate, for people and tools; Tandem reads the blocks only.
//!
//! The input and output channels, their schemas and their encoding are defined once, in
//! [`tandem_session::OutputChannel`] (the block layout in [`tandem_session::tick_block`]); this
//! crate adds `/session/info` and `/session/loop`. The loop timing is
//! wall-clock data, outside the output contract: [`SessionReader`] keeps it apart from the
//! outputs ([`RecordedTick::loop_timing`]), so digests and replays never see it, and
//! recordings without it (replays, older recordings) read the same.
//! The scene file (`scene/<name>`) and its meshes (`scene/<mesh path>`) are attachments
//! ([`SessionHeader`]); the metadata record `session` repeats the key facts, and `session_end`
//! holds the closing counters. A recording alone is enough to rebuild and replay its session;
//! [`RecordedTick::decode`] gives back the `TickOutput` the stack produced.

mod atomic_write;
mod loop_timing;
mod read_ahead;
mod scene_file;
mod session;
mod session_end;
mod ticks;
mod trial_labels;

pub use atomic_write::{sync_dir, write_atomic};
pub use loop_timing::{
    BINS_PER_DECADE, HIST_BINS, HIST_MIN_S, IntervalHistogram, LOOP_TIMING_SCHEMA,
    LOOP_TIMING_TOPIC, LoopTiming,
};
pub use read_ahead::{READ_AHEAD_BATCH_TICKS, READ_AHEAD_BATCHES, ReadAhead};
pub use scene_file::{
    FileKind, MAX_SCENE_FILE_BYTES, MAX_TEXT_FILE_BYTES, SceneFileError, load_scene, read_bounded,
    read_mesh, read_text,
};
pub use session::{
    BuildStamp, OLDEST_SCHEMA_VERSION, REUSED_TICKS, RecordedTick, SCHEMA_VERSION,
    SESSION_INFO_SCHEMA, SessionHeader, SessionInfo, SessionReader, SessionRecorder, SessionSetup,
    scene_attachment_name, to_ns, topics,
};
pub use session_end::{BridgeCounters, EndReason, SESSION_END, SessionEnd, SessionEndError};
pub use ticks::{
    BLOCK_SPAN_NS, BLOCK_TICKS, MIRROR_PERIOD_NS, TICKS_SCHEMA, TICKS_TOPIC, TickBlockMsg,
};
pub use trial_labels::{LabelError, TrialLabels};

/// The recorder's options and the error of every recording call, from `tandem-mcap` (they
/// are in this crate's signatures: [`SessionRecorder::create`], [`SessionReader::open`]).
/// Everything else of the generic MCAP layer (the raw recorder and reader, `info`,
/// `recover`) is `tandem_mcap`'s own.
pub use tandem_mcap::{RecorderOptions, RecordingError};
