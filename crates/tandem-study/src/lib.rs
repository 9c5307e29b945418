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
//! Running trials is the `tandem study run` command's job (it records each trial with
//! `tandem run`'s machinery).

pub mod manifest;
pub mod pattern;
pub mod report;
pub mod sequence;
pub mod study;
pub mod trial_results;

pub use manifest::{Manifest, TrialRecord, TrialStatus};
pub use pattern::{Pattern, PatternError};
pub use sequence::{PlannedTrial, trial_seed};
pub use study::{Condition, Grouping, Order, Study, StudyError};
