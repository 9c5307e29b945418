#![allow(clippy::unwrap_used, missing_docs)]
//! The RRT-only baseline.

mod common;

use common::*;
use tandem_model::SeededRng;
use tandem_planner::{PlanRequest, PlannerConfig};

#[test]
fn finds_a_path_in_a_simple_scene() {
    let m = build(CORRIDORS);
    let obj = m.object("cube").unwrap();
    let cfg = PlannerConfig::default();
    let plan =
        tandem_planner::rrt_only::plan(&m, &cfg, &PlanRequest::new(obj), &mut SeededRng::new(3))
            .unwrap();
    assert!(plan.success);
    assert!(plan.random_configurations > 0);
    assert!(plan.random_configurations < cfg.rrt_only_max_samples);
    assert_eq!(first_collision(&m, &plan, "cube"), None);
    let a = serde_json::to_string(&plan).unwrap();
    let again =
        tandem_planner::rrt_only::plan(&m, &cfg, &PlanRequest::new(obj), &mut SeededRng::new(3))
            .unwrap();
    assert_eq!(a, serde_json::to_string(&again).unwrap());
}

#[test]
fn reports_failure_when_capped() {
    let m = build(CORRIDORS);
    let obj = m.object("cube").unwrap();
    let cfg = PlannerConfig {
        rrt_only_max_samples: 5,
        ..PlannerConfig::default()
    };
    let plan =
        tandem_planner::rrt_only::plan(&m, &cfg, &PlanRequest::new(obj), &mut SeededRng::new(3))
            .unwrap();
    assert!(!plan.success);
    assert_eq!(plan.random_configurations, 5);
    assert!(plan.steps[0].choice.reason.contains("cap"));
}

#[test]
fn rrt_connect_baseline() {
    let m = build(CORRIDORS);
    let obj = m.object("cube").unwrap();
    let mut cfg = PlannerConfig::default();
    cfg.rrt.connect = true;
    let plan =
        tandem_planner::rrt_only::plan(&m, &cfg, &PlanRequest::new(obj), &mut SeededRng::new(9))
            .unwrap();
    assert!(plan.success);
    assert_eq!(first_collision(&m, &plan, "cube"), None);
}

/// By default the baseline plans in all six degrees of freedom (orientations uniform over
/// SO(3)): its path turns the object although start and goal orientations are equal. With
/// `rrt_only_orientation = "between"` every configuration keeps that single orientation.
#[test]
fn samples_orientations_over_so3_by_default_and_between_on_request() {
    let m = build(CORRIDORS);
    let obj = m.object("cube").unwrap();
    let orientations = |cfg: &PlannerConfig| -> Vec<[f64; 4]> {
        let plan =
            tandem_planner::rrt_only::plan(&m, cfg, &PlanRequest::new(obj), &mut SeededRng::new(3))
                .unwrap();
        assert!(plan.success);
        plan.milestones
            .iter()
            .map(|ms| ms.pose.orientation)
            .collect()
    };
    let start = obj.start.rotation.coords;
    let start = [start.x, start.y, start.z, start.w];
    let turned = |q: &[f64; 4]| (0..4).map(|k| (q[k] - start[k]).abs()).sum::<f64>() > 1e-6;
    let uniform = orientations(&PlannerConfig::default());
    assert!(uniform.iter().any(turned), "{uniform:?}");
    let between = orientations(&PlannerConfig {
        rrt_only_orientation: tandem_planner::RrtOnlyOrientation::Between,
        ..PlannerConfig::default()
    });
    assert!(!between.iter().any(turned), "{between:?}");
}
