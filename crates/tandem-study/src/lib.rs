//! # tandem-study — studies: trial protocols per participant, resumable, reported
//!
//! A *study file* (TOML, `experiments/studies/*.toml`, format in `docs/studies.md`) declares
//! conditions (scene, object, planner configuration, optional operator script), trials per
//! condition, their order (fixed, a Latin square over participants, or a shuffle seeded by
//! the participant id), practice trials and the accepted participant ids.
//!
//! - [`Study::load`] parses and validates it, with `file:line:column` errors;
//! - [`Study::sequence`] gives a participant's deterministic trial sequence with seeds;
//! - [`Manifest`] is the participant's `study.json`, written atomically;
//! - [`build_report`] gathers the recordings' metrics (or replays them with a variant) into
//!   tables and plots, with UXF's one-row-per-trial `trial_results.csv` beside them
//!   ([`TRIAL_RESULTS_COLUMNS`], [`block_positions`]).
//!
//! - [`StudyRunner`] runs a participant's sequence: resume, crashed and interrupted trials,
//!   device failures, redos, the manifest's transitions and fsync order; one trial is run by
//!   a [`TrialRunner`] (`tandem study run` records a session with `tandem run`'s machinery)
//!   and the experimenter is asked through an [`Operator`].

mod manifest;
mod pattern;
mod report;
mod sequence;
mod study;
mod study_runner;
mod trial_results;

pub use manifest::{
    Discarded, MANIFEST_FILE_NAME, MANIFEST_FORMAT, Manifest, ManifestError, TrialEnd, TrialRecord,
    TrialStatus, aside_name, is_plain_file_name, sha256_hex,
};
pub use pattern::{MAX_COMPILED_BYTES, Pattern, PatternError};
pub use report::{
    Cell, Comparison, ConditionSummary, Excluded, METRICS, Metric, ParticipantRow, RecordingStatus,
    Report, ReportError, ReportOptions, StudyRecording, TrialRow, build_report, build_report_with,
    manifests, recorded_metrics, study_recordings,
};
pub use sequence::{PlannedTrial, fnv1a64, participant_number, trial_seed};
pub use study::{Condition, DEFAULT_DURATION_S, Grouping, Order, Study, StudyError, is_safe_name};
pub use study_runner::{
    Answer, BoxError, Operator, StudyEvent, StudyRunConfig, StudyRunError, StudyRunOutcome,
    StudyRunner, StudyStop, TrialOutcome, TrialRun, TrialRunner,
};
pub use trial_results::{BlockPosition, TRIAL_RESULTS_COLUMNS, block_positions};
