//! Bad inputs never stop the stack: they are rejected, counted and held.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::sync::Arc;
use tandem_session::{EventKind, PoseMsg, RejectReason};
use tandem_session::{OperatorScript, SessionConfig, SessionStack, SimulatedOperator, TickOutput};

#[test]
fn nan_outside_backwards_and_jumping_inputs_are_rejected_and_the_trial_goes_on() {
    let m = model("env1");
    let cfg = SessionConfig::default();
    let mut stack = SessionStack::new(Arc::clone(&m), "cube", cfg.clone(), 5).unwrap();
    let mut op = SimulatedOperator::new(
        &m,
        "cube",
        &OperatorScript::default(),
        5,
        cfg.rate_hz,
        cfg.planner.force_limit,
    )
    .unwrap();
    let mut out = TickOutput::default();
    let mut input = op.first_input();
    let mut rejected = Vec::new();
    let mut goal = false;
    for k in 0..60_000u64 {
        let mut fed = input;
        match k {
            100 => fed.pose.position[0] = f64::NAN,
            200 => fed.pose.orientation = [0.0; 4],
            300 => fed.pose.position = [100.0, 0.0, 0.0],
            400 => fed.time -= 0.5,
            500 => fed.time += 10.0,
            600 => fed.time = f64::INFINITY,
            700 => fed.velocity = Some([f64::NAN; 6]),
            _ => {}
        }
        let before = out.guidance;
        stack.tick(&fed, &mut out);
        if !out.accepted {
            let reason = out
                .events
                .iter()
                .find_map(|e| match e.event {
                    EventKind::InputRejected { reason, .. } => Some(reason),
                    _ => None,
                })
                .unwrap();
            rejected.push((k, reason));
            // The previous guidance is held.
            assert_eq!(out.guidance.force, before.force, "tick {k}");
        }
        if out.goal_reached {
            goal = true;
            break;
        }
        input = op.next_input(&out);
    }
    assert_eq!(
        rejected,
        vec![
            (100, RejectReason::NonFinite),
            (200, RejectReason::NonFinite),
            (300, RejectReason::OutsideWorkspace),
            (400, RejectReason::TimeBackwards),
            (500, RejectReason::TimeJump),
            (600, RejectReason::NonFinite),
            (700, RejectReason::NonFinite),
        ]
    );
    assert_eq!(stack.counters().rejected, 7);
    assert!(
        goal,
        "the trial did not reach the goal after the bad inputs"
    );
}

#[test]
fn unknown_object_and_bad_config_are_clear_errors() {
    let m = model("env1");
    let e = SessionStack::new(Arc::clone(&m), "teapot", SessionConfig::default(), 0)
        .err()
        .unwrap();
    assert!(
        e.to_string().contains("teapot") && e.to_string().contains("cube"),
        "{e}"
    );
    let cfg = SessionConfig {
        rate_hz: -1.0,
        ..SessionConfig::default()
    };
    let e = SessionStack::new(m, "cube", cfg, 0).err().unwrap();
    assert!(e.to_string().contains("rate_hz"), "{e}");
    let _ = PoseMsg::default();
}
