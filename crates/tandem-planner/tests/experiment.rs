#![allow(clippy::unwrap_used, missing_docs)]
//! Experiment runs and their aggregation (the renderings are tested in tandem-report).

mod common;

use common::*;
use std::time::Duration;
use tandem_planner::PlannerConfig;
use tandem_planner::experiment::{ExperimentCase, PlannerKind, run_case, run_case_timed};

#[test]
fn cases_aggregate() {
    let m = build(CORRIDORS);
    let cfg = PlannerConfig::default();
    let ml = ExperimentCase {
        label: "corridors".into(),
        model: &m,
        object: "cube".into(),
        kind: PlannerKind::Multilayer,
        runs: 5,
        base_seed: 100,
    };
    let rrt = ExperimentCase {
        kind: PlannerKind::Rrt,
        ..ml.clone()
    };
    let mut calls = 0;
    let mut timer = |f: &mut dyn FnMut()| {
        calls += 1;
        f();
        Duration::from_millis(2)
    };
    let a = run_case_timed(&ml, &cfg, &mut timer).unwrap();
    let b = run_case(&rrt, &cfg).unwrap();
    assert_eq!(calls, 5);
    assert_eq!(a.per_run.len(), 5);
    assert_eq!(a.success_rate, 1.0);
    assert_eq!(a.times_ms(), vec![2.0; 5]);
    assert!(b.times_ms().is_empty());
    assert_eq!(a.per_run[3].seed, 103);
    assert_eq!(a.path_lengths().len(), 5);
    // Same cases again: identical results.
    assert_eq!(
        run_case(&ml, &cfg).unwrap().random_configurations(),
        a.random_configurations()
    );
}
