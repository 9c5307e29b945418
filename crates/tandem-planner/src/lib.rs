//! # tandem-planner — the multilayer planner of Cailhol et al. (IJIDeM 2015)
//!
//! One module per planner class of the paper (§4.3.1, Fig. 3):
//!
//! * [`topological_planner`] — Dijkstra over the topological graph with temporary start and
//!   goal nodes (coarse planning, eq. 1–3);
//! * [`semantic_planner`] — coordinates the whole planning: asks for the topological path,
//!   chooses the geometric strategy of every step from the place semantics, runs the fine
//!   planning and assembles the [`Plan`];
//! * [`geometric_planner`] — milestones inside borders, direct segments, RRT / RRT-Connect
//!   inside cluttered places (fine planning, §3.2.2);
//! * [`local_planner`] — the guidance *Torsor* toward the next milestone (1 kHz haptic tick);
//! * [`process_monitor`] — milestone / border / goal reaching (§3.2.4);
//! * [`plan_job`] — a plan made in slices of bounded [`work`] (for the 1 kHz tick);
//! * [`rrt_only`] — the baseline planner of §5 (RRT over the whole workspace);
//! * [`experiment`] — repeated seeded runs of a case and their results (plain data; the
//!   tables and charts are `tandem-report`'s).
//!
//! **Determinism.** All randomness comes from a [`tandem_model::SeededRng`] passed in by the
//! caller: the same seed gives the same plan bit for bit. The crate reads no clock, does no IO,
//! spawns no thread and never iterates a hash map.
//!
//! **Counting.** A *random configuration* is every configuration drawn from a sampler
//! (milestone sampling, RRT samples including goal-biased ones), accepted or not; the same rule
//! is applied to the multilayer planner and to the RRT-only baseline.

pub mod config;
pub mod error;
pub mod experiment;
pub mod fit_adapter;
pub mod geometric_planner;
pub mod local_planner;
pub mod nearest_neighbour;
pub mod plan;
pub mod plan_job;
pub mod process_monitor;
pub mod rrt_only;
pub mod semantic_planner;
pub mod topological_planner;
pub mod work;

pub use config::{Gains, PlannerConfig, RrtConfig, RrtOnlyOrientation};
pub use error::PlannerError;
pub use local_planner::{LocalPlanner, Torsor};
pub use plan::{Milestone, MilestoneKind, Plan, PlannedStep, RrtTree, StrategyChoice};
pub use plan_job::{PlanJob, Progress};
pub use process_monitor::{MonitorEvent, ProcessMonitor};
pub use semantic_planner::{FitCache, PlanRequest, SemanticPlanner, Strategy};
pub use topological_planner::{
    PathCost, TopologicalPath, TopologicalPlanner, TopologicalQuery, TopologicalStep,
};
pub use work::Work;

/// Result type of this crate.
pub type Result<T> = std::result::Result<T, PlannerError>;
