//! The baseline of §5: a single RRT (or RRT-Connect) over the whole workspace from the
//! object's start to its goal, with the same collision checking and the same counting of random
//! configurations as the multilayer planner, capped at `rrt_only_max_samples` (paper: one
//! million). Hitting the cap is reported as a failure (`success: false`). Orientations are
//! sampled uniformly over SO(3) by default (`rrt_only_orientation`), so the object has its six
//! degrees of freedom and may turn to fit a hole.

use crate::Result;
use crate::config::{PlannerConfig, RrtOnlyOrientation};
use crate::geometric_planner::{
    CollisionChecker, OrientationSampling, SampleSpace, rrt, rrt_connect, shortcut,
};
use crate::plan::{Milestone, MilestoneKind, Plan, PlannedStep, StrategyChoice};
use crate::semantic_planner::{PlanRequest, Strategy};
use crate::topological_planner::TopologicalPath;
use tandem_model::{EnvironmentModel, PlaceId, Pose, Region, SeededRng};

/// Plans `req` with the RRT-only baseline. The plan has an empty topological path and one step
/// (place id 0, named `workspace`).
pub fn plan(
    model: &EnvironmentModel,
    config: &PlannerConfig,
    req: &PlanRequest<'_>,
    rng: &mut SeededRng,
) -> Result<Plan> {
    config.validate()?;
    let checker = CollisionChecker::new(model, &req.object.shape, req.time, &config.rrt);
    let space = SampleSpace {
        region: Region::from_aabb(&model.scene.workspace),
        parts: Vec::new(),
        orientation: match config.rrt_only_orientation {
            RrtOnlyOrientation::Between => {
                OrientationSampling::Between(req.from.rotation, req.goal.rotation)
            }
            RrtOnlyOrientation::Uniform => OrientationSampling::Uniform,
        },
    };
    let connect = config.rrt.connect;
    let cap = config.rrt_only_max_samples;
    let valid_ends = checker.valid(&req.from) && checker.valid(&req.goal);
    let out = if valid_ends {
        if connect {
            rrt_connect(
                &checker,
                &space,
                &req.from,
                &req.goal,
                &config.rrt,
                cap,
                rng,
            )
        } else {
            rrt(
                &checker,
                &space,
                &req.from,
                &req.goal,
                &config.rrt,
                cap,
                rng,
            )
        }
    } else {
        crate::geometric_planner::RrtOutcome {
            path: None,
            samples: 0,
            trees: Vec::new(),
        }
    };
    let success = out.path.is_some();
    let path = match out.path {
        Some(p) if config.rrt.shortcut => shortcut(&checker, &p),
        Some(p) => p,
        None => vec![req.from, req.goal],
    };
    let strategy = if connect {
        Strategy::RrtConnect
    } else {
        Strategy::Rrt
    };
    let reason = if success {
        format!(
            "RRT-only baseline over the whole workspace ({} random configurations)",
            out.samples
        )
    } else if !valid_ends {
        "RRT-only baseline: the start or the goal collides".to_string()
    } else {
        format!("RRT-only baseline: no path within the cap of {cap} random configurations")
    };
    let milestones = path
        .iter()
        .enumerate()
        .skip(1)
        .map(|(k, p)| Milestone {
            step: 0,
            kind: if k + 1 == path.len() {
                MilestoneKind::Goal
            } else {
                MilestoneKind::Geometric
            },
            pose: Pose::from_isometry(p),
            border: None,
            colliding: false,
        })
        .collect();
    Ok(Plan {
        object: req.object.name.clone(),
        at_time: req.time,
        topological_path: TopologicalPath {
            steps: Vec::new(),
            cost: 0.0,
            distance: 0.0,
        },
        steps: vec![PlannedStep {
            index: 0,
            place: PlaceId(0),
            place_name: "workspace".to_string(),
            border: None,
            border_label: None,
            choice: StrategyChoice {
                step: 0,
                strategy,
                reason,
            },
            path: path.iter().map(Pose::from_isometry).collect(),
            collision_free: success,
            random_configurations: out.samples,
        }],
        milestones,
        trees: out.trees,
        random_configurations: out.samples,
        success,
    })
}
