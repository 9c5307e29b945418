#![allow(clippy::unwrap_used, missing_docs)]
//! Local planner torsor and process monitor.

mod common;

use common::*;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use tandem_model::SeededRng;
use tandem_planner::Velocity;
use tandem_planner::{LocalPlanner, MonitorEvent, PlannerConfig, ProcessMonitor, SemanticPlanner};

#[test]
fn force_norm_never_exceeds_the_limit() {
    let lp = LocalPlanner::from_config(&PlannerConfig::default());
    let mut rng = SeededRng::new(11);
    let cur = Isometry3::identity();
    for _ in 0..2000 {
        let t = Isometry3::from_parts(
            Translation3::new(
                rng.range(-5.0, 5.0),
                rng.range(-5.0, 5.0),
                rng.range(-5.0, 5.0),
            ),
            tandem_planner::uniform_rotation(&mut rng),
        );
        let v = Velocity {
            linear: [
                rng.range(-3.0, 3.0),
                rng.range(-3.0, 3.0),
                rng.range(-3.0, 3.0),
            ],
            angular: [rng.range(-3.0, 3.0), 0.0, 0.0],
        };
        let w = lp.torsor(&cur, &t, Some(&v));
        assert!(
            w.force_norm() <= lp.force_limit + 1e-12,
            "{}",
            w.force_norm()
        );
        assert!(w.torque_norm() <= lp.torque_limit + 1e-12);
    }
    // Small error: unsaturated, linear in the error.
    let t = Isometry3::translation(0.01, 0.0, 0.0);
    let w = lp.torsor(&cur, &t, None);
    assert!((w.force[0] - lp.gains.k_p * 0.01).abs() < 1e-12);
}

#[test]
fn torque_direction_reduces_orientation_error() {
    let lp = LocalPlanner::from_config(&PlannerConfig::default());
    let mut rng = SeededRng::new(12);
    for _ in 0..500 {
        let cur = Isometry3::from_parts(
            Translation3::identity(),
            tandem_planner::uniform_rotation(&mut rng),
        );
        let tgt = Isometry3::from_parts(
            Translation3::identity(),
            tandem_planner::uniform_rotation(&mut rng),
        );
        let before = cur.rotation.angle_to(&tgt.rotation);
        if !(1e-3..=std::f64::consts::PI - 1e-3).contains(&before) {
            continue;
        }
        let w = lp.torsor(&cur, &tgt, None);
        // Rotate a little along the torque (world frame) and check the error decreased.
        let dir = Vector3::from(w.torque).normalize() * 1e-3;
        let moved = UnitQuaternion::from_scaled_axis(dir) * cur.rotation;
        assert!(moved.angle_to(&tgt.rotation) < before);
    }
}

#[test]
fn monitor_follows_the_plan_to_the_goal() {
    let m = build(CORRIDORS);
    let cfg = PlannerConfig::default();
    let sp = SemanticPlanner::new(&m, cfg.clone()).unwrap();
    let plan = sp.plan_object("cube", &mut SeededRng::new(2)).unwrap();
    let mut mon = ProcessMonitor::new(&plan, &m, &cfg);
    let mut events = Vec::new();
    // Walk the waypoints densely.
    let wps = plan.waypoints();
    for w in wps.windows(2) {
        let (a, b) = (w[0].to_isometry().unwrap(), w[1].to_isometry().unwrap());
        for k in 0..=100 {
            let q = tandem_model::interpolate(&a, &b, k as f64 / 100.0);
            events.extend(mon.update(&q).iter());
        }
    }
    assert!(mon.finished());
    assert!(matches!(
        events.last(),
        Some(MonitorEvent::GoalReached { .. })
    ));
    let entered = events
        .iter()
        .filter(|e| matches!(e, MonitorEvent::BorderEntered { .. }))
        .count();
    let started = events
        .iter()
        .filter(|e| matches!(e, MonitorEvent::StepStarted { .. }))
        .count();
    assert_eq!(entered, 2);
    assert_eq!(started, 2);
    // The first border is entered before its milestone configuration (border region reached).
    let first = events
        .iter()
        .position(|e| matches!(e, MonitorEvent::BorderEntered { .. }))
        .unwrap();
    assert_eq!(events[first + 1], MonitorEvent::StepStarted { step: 1 });
}

#[test]
fn monitor_geometric_milestone_needs_theta_d() {
    let m = build(CORRIDORS);
    let cfg = PlannerConfig::default();
    let sp = SemanticPlanner::new(&m, cfg.clone()).unwrap();
    let plan = sp.plan_object("cube", &mut SeededRng::new(2)).unwrap();
    let mut mon = ProcessMonitor::new(&plan, &m, &cfg);
    // Far from everything: nothing happens.
    assert!(
        mon.update(&Isometry3::translation(0.3, 0.3, 0.3))
            .is_empty()
    );
    assert_eq!(mon.next_milestone(), 0);
    // Jumping straight to the goal: reaching the goal needs the earlier milestones first.
    let g = plan.milestones.last().unwrap().pose.to_isometry().unwrap();
    let ev = mon.update(&g);
    assert!(
        !ev.iter()
            .any(|e| matches!(e, MonitorEvent::GoalReached { .. }))
    );
}
