//! Repeated planning runs and their aggregation (paper Fig. 10 and Fig. 14), as pure
//! computation: no IO and no clock. Planning time is measured by the caller through a timer
//! callback wrapping each run ([`run_case_timed`]); [`run_case`] records no time.
//! The results are plain data: their statistics, tables and chart are `tandem-report`'s.

use crate::Result;
use crate::config::PlannerConfig;
use crate::error::PlannerError;
use crate::plan::Plan;
use crate::semantic_planner::{PlanRequest, SemanticPlanner};
use serde::{Deserialize, Serialize};
use std::time::Duration;
use tandem_model::{EnvironmentModel, SeededRng};

/// Which planner a case runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlannerKind {
    /// The multilayer planner (semantic + topological + geometric).
    Multilayer,
    /// The RRT-only baseline.
    Rrt,
}

impl PlannerKind {
    /// `multilayer` or `rrt`.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Multilayer => "multilayer",
            PlannerKind::Rrt => "rrt",
        }
    }
}

/// One experimental case: a scene, an object, a planner, N runs.
#[derive(Clone, Debug)]
pub struct ExperimentCase<'a> {
    /// Group label (bars of the same label are drawn side by side), e.g. `env1` or `star`.
    pub label: String,
    /// The scene model.
    pub model: &'a EnvironmentModel,
    /// Name of the object to move.
    pub object: String,
    /// Planner.
    pub kind: PlannerKind,
    /// Number of runs.
    pub runs: u32,
    /// Run `i` uses seed `base_seed + i`.
    pub base_seed: u64,
}

/// One run's outcome.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Run index.
    pub run: u32,
    /// Seed used.
    pub seed: u64,
    /// Plan success.
    pub success: bool,
    /// Random configurations drawn.
    pub random_configurations: u64,
    /// Geometric path length, metres.
    pub path_length: f64,
    /// Planning time measured by the caller, milliseconds.
    pub time_ms: Option<f64>,
}

/// The aggregate of one case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    /// Group label.
    pub label: String,
    /// Scene name.
    pub scene: String,
    /// Object name.
    pub object: String,
    /// Planner.
    pub kind: PlannerKind,
    /// Runs.
    pub runs: u32,
    /// Fraction of successful runs.
    pub success_rate: f64,
    /// Every run.
    pub per_run: Vec<RunResult>,
}

impl CaseResult {
    /// Random configurations drawn by each run.
    pub fn random_configurations(&self) -> Vec<f64> {
        self.per_run
            .iter()
            .map(|r| r.random_configurations as f64)
            .collect()
    }

    /// Path length of each successful run, metres.
    pub fn path_lengths(&self) -> Vec<f64> {
        self.per_run
            .iter()
            .filter(|r| r.success)
            .map(|r| r.path_length)
            .collect()
    }

    /// Planning time of each timed run, milliseconds (empty when the caller did not time).
    pub fn times_ms(&self) -> Vec<f64> {
        self.per_run.iter().filter_map(|r| r.time_ms).collect()
    }
}

/// Plans once with the given planner and seed.
pub fn run_once(
    model: &EnvironmentModel,
    config: &PlannerConfig,
    object: &str,
    kind: PlannerKind,
    seed: u64,
) -> Result<Plan> {
    let obj = model
        .object(object)
        .ok_or_else(|| PlannerError::UnknownObject(object.to_string()))?;
    let mut rng = SeededRng::new(seed);
    let req = PlanRequest::new(obj);
    match kind {
        PlannerKind::Multilayer => {
            SemanticPlanner::new(model, config.clone())?.plan(&req, &mut rng)
        }
        PlannerKind::Rrt => crate::rrt_only::plan(model, config, &req, &mut rng),
    }
}

/// Runs a case without timing.
pub fn run_case(case: &ExperimentCase<'_>, config: &PlannerConfig) -> Result<CaseResult> {
    let mut untimed = |f: &mut dyn FnMut()| {
        f();
        None
    };
    run_case_inner(case, config, &mut untimed)
}

/// Runs a case; `timer` is called once per run with the run as a closure, must call it exactly
/// once, and returns how long it took (the caller owns the clock), e.g.
/// a closure that reads its own monotonic timer before and after calling `f`.
pub fn run_case_timed(
    case: &ExperimentCase<'_>,
    config: &PlannerConfig,
    timer: &mut dyn FnMut(&mut dyn FnMut()) -> Duration,
) -> Result<CaseResult> {
    let mut timed = |f: &mut dyn FnMut()| Some(timer(f));
    run_case_inner(case, config, &mut timed)
}

fn run_case_inner(
    case: &ExperimentCase<'_>,
    config: &PlannerConfig,
    timer: &mut dyn FnMut(&mut dyn FnMut()) -> Option<Duration>,
) -> Result<CaseResult> {
    let mut per_run = Vec::with_capacity(case.runs as usize);
    for run in 0..case.runs {
        per_run.push(run_one(case, config, run, timer)?);
    }
    Ok(aggregate(case, per_run))
}

/// Runs run number `run` of a case (seed `base_seed + run`); `timer` as in
/// [`run_case_timed`] (return `None` for an untimed run). Runs are independent: a caller may
/// run them on several threads and [`aggregate`] them in run order, which gives the same
/// [`CaseResult`] as [`run_case_timed`] (times aside).
pub fn run_one(
    case: &ExperimentCase<'_>,
    config: &PlannerConfig,
    run: u32,
    timer: &mut dyn FnMut(&mut dyn FnMut()) -> Option<Duration>,
) -> Result<RunResult> {
    let seed = case.base_seed.wrapping_add(u64::from(run));
    let mut out: Option<Result<Plan>> = None;
    let d = timer(&mut || {
        out = Some(run_once(case.model, config, &case.object, case.kind, seed));
    });
    let plan = match out {
        Some(r) => r?,
        None => run_once(case.model, config, &case.object, case.kind, seed)?,
    };
    Ok(RunResult {
        run,
        seed,
        success: plan.success,
        random_configurations: plan.random_configurations,
        path_length: plan.path_length(),
        time_ms: d.map(|d| d.as_secs_f64() * 1e3),
    })
}

/// The result of a case from its runs (in run order; `case.runs` is reported as given).
pub fn aggregate(case: &ExperimentCase<'_>, per_run: Vec<RunResult>) -> CaseResult {
    let n = per_run.len().max(1) as f64;
    CaseResult {
        label: case.label.clone(),
        scene: case.model.scene.name.clone(),
        object: case.object.clone(),
        kind: case.kind,
        runs: case.runs,
        success_rate: per_run.iter().filter(|r| r.success).count() as f64 / n,
        per_run,
    }
}
