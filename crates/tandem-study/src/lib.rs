//! # tandem-study — studies: trial protocols per participant, resumable, reported
//!
//! A *study file* (TOML, `experiments/studies/*.toml`, format in `docs/studies.md`) declares
//! conditions (scene, object, planner configuration, optional operator script), trials per
//! condition, their order (fixed, a Latin square over participants, or a shuffle seeded by
//! the participant id), practice trials and the accepted participant ids.
//!
//! - [`Study::load`] parses and validates it, with `file:line:column` errors;
//! - [`Study::sequence`] gives a participant's deterministic trial sequence with seeds;
//! - [`manifest::Manifest`] is the participant's `study.json`, written atomically;
//! - [`report::build`] gathers the recordings' metrics (or replays them with a variant) into
//!   tables and plots; [`trial_results`] adds UXF's one-row-per-trial `trial_results.csv`.
//!
//! - [`StudyRunner`] runs a participant's sequence: resume, crashed and interrupted trials,
//!   device failures, redos, the manifest's transitions and fsync order; one trial is run by
//!   a [`TrialRunner`] (`tandem study run` records a session with `tandem run`'s machinery)
//!   and the experimenter is asked through an [`Operator`].

pub mod manifest;
pub mod pattern;
pub mod report;
pub mod sequence;
pub mod study;
pub mod study_runner;
pub mod trial_results;

pub use manifest::{Manifest, TrialRecord, TrialStatus};
pub use pattern::{Pattern, PatternError};
pub use sequence::{PlannedTrial, trial_seed};
pub use study::{Condition, Grouping, Order, Study, StudyError};
pub use study_runner::{
    Answer, Operator, StudyEvent, StudyRunConfig, StudyRunError, StudyRunOutcome, StudyRunner,
    StudyStop, TrialOutcome, TrialRun, TrialRunner,
};
