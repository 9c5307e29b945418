#![allow(clippy::unwrap_used, missing_docs)]
//! Experiment aggregation and renderings.

mod common;

use common::*;
use std::time::Duration;
use tandem_planner::PlannerConfig;
use tandem_planner::experiment::{
    ExperimentCase, PlannerKind, Stats, run_case, run_case_timed, to_csv, to_markdown, to_svg,
};

#[test]
fn stats_by_hand() {
    let s = Stats::of(&[1.0, 2.0, 3.0, 4.0]);
    assert_eq!(s.n, 4);
    assert_eq!(s.mean, 2.5);
    assert!((s.std - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
    assert_eq!(Stats::of(&[]).n, 0);
}

#[test]
fn cases_aggregate_and_render() {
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
    assert_eq!(a.time_ms.unwrap().mean, 2.0);
    assert!(b.time_ms.is_none());
    let rc: Vec<f64> = a
        .per_run
        .iter()
        .map(|r| r.random_configurations as f64)
        .collect();
    assert_eq!(a.random_configurations, Stats::of(&rc));
    assert_eq!(a.per_run[3].seed, 103);
    // Same cases again: identical aggregates.
    assert_eq!(
        run_case(&ml, &cfg).unwrap().random_configurations,
        a.random_configurations
    );

    let results = vec![a, b];
    let csv = to_csv(&results);
    assert_eq!(csv.lines().count(), 3);
    assert!(
        csv.lines()
            .nth(1)
            .unwrap()
            .starts_with("corridors,corridors,cube,multilayer,5,1.0000,")
    );
    let md = to_markdown(&results);
    assert!(md.contains("| corridors | corridors | cube | rrt |"));
    let svg = to_svg(&results, "Random configurations <test>");
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("&lt;test&gt;"));
    assert_eq!(svg.matches("<rect x=").count(), 2 + 2); // 2 bars + 2 legend swatches
}
