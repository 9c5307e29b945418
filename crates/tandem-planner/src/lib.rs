//! # tandem-planner — the multilayer planner of Cailhol et al. (IJIDeM 2015)
//!
//! One type per planner class of the paper (§4.3.1, Fig. 3):
//!
//! * [`TopologicalPlanner`] — Dijkstra over the topological graph with temporary start and
//!   goal nodes (coarse planning, eq. 1–3);
//! * [`SemanticPlanner`] — coordinates the whole planning: asks for the topological path,
//!   chooses the geometric strategy of every step from the place semantics, runs the fine
//!   planning and assembles the [`Plan`];
//! * [`CollisionChecker`], [`border_milestone`], [`rrt`], [`rrt_connect`] — the geometric
//!   planner: milestones inside borders, direct segments, RRT / RRT-Connect inside cluttered
//!   places (fine planning, §3.2.2);
//! * [`LocalPlanner`] — the guidance *Torsor* toward the next milestone (1 kHz haptic tick);
//! * [`ProcessMonitor`] — milestone / border / goal reaching (§3.2.4);
//! * [`PlanJob`] — a plan made in slices of bounded [`work`] (for the 1 kHz tick).
//!
//! Four modules stay namespaces, their items not also at the crate root: [`work`] (what a
//! work unit is: `work::Work`, `work::nearest_units`, …), [`rrt_only`] (the baseline planner
//! of §5, RRT over the whole workspace: `rrt_only::plan`), [`experiment`] (repeated seeded
//! runs of a case and their results, plain data: `experiment::run_case`; the tables and
//! charts are `tandem-report`'s) and [`fit_adapter`] (the Table 3 fit tests for the planner:
//! `fit_adapter::compatibility`, `fit_adapter::crossing`).
//!
//! **Determinism.** All randomness comes from a [`tandem_model::SeededRng`] passed in by the
//! caller: the same seed gives the same plan bit for bit. The crate reads no clock, does no IO,
//! spawns no thread and never iterates a hash map.
//!
//! **Counting.** A *random configuration* is every configuration drawn from a sampler
//! (milestone sampling, RRT samples including goal-biased ones), accepted or not; the same rule
//! is applied to the multilayer planner and to the RRT-only baseline.

mod config;
mod error;
pub mod experiment;
pub mod fit_adapter;
mod geometric_planner;
mod local_planner;
mod nearest_neighbour;
mod plan;
mod plan_job;
mod process_monitor;
pub mod rrt_only;
mod semantic_planner;
mod topological_planner;
pub mod work;

pub use config::{Gains, MAX_COST, MAX_SAMPLES, PlannerConfig, RrtConfig, RrtOnlyOrientation};
pub use error::PlannerError;
pub use geometric_planner::{
    BorderMilestone, CollisionChecker, ConnectSearch, MilestoneSearch, OrientationSampling,
    RrtOutcome, RrtSearch, SampleSpace, ShortcutSearch, border_milestone, config_distance, rrt,
    rrt_connect, shortcut, uniform_rotation,
};
pub use local_planner::{LocalPlanner, Torsor, Velocity};
pub use nearest_neighbour::{BUFFER, MAX_TREE, NearestIndex};
pub use plan::{Milestone, MilestoneKind, Plan, PlannedStep, RrtTree, StrategyChoice, path_length};
pub use plan_job::{MAX_REROUTES, PlanJob, Progress};
pub use process_monitor::{Events, MAX_EVENTS, MonitorEvent, ProcessMonitor};
pub use semantic_planner::{FitCache, PlanRequest, SemanticPlanner, Strategy};
pub use topological_planner::{
    PathCost, TopologicalPath, TopologicalPlanner, TopologicalQuery, TopologicalStep,
};

/// Result type of this crate.
pub type Result<T> = std::result::Result<T, PlannerError>;
