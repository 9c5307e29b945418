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
