//! The paper's re-planning scenarios (Fig. 11 a/b, Fig. 15 a/b) with the simulated operator,
//! and the compliant baseline.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use tandem_session::OperatorScript;
use tandem_session::{EventKind, PlanReason};

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

#[test]
fn compliant_operator_reaches_the_goal_along_the_first_plan_in_every_environment() {
    for env in ["env1", "env2", "env3", "env4"] {
        let m = model(env);
        let (s, trace) = run(&m, "cube", OperatorScript::default(), 1, 60.0);
        assert!(s.goal_reached, "{env}: goal not reached in 60 s: {s:?}");
        assert_eq!(
            s.replans, 0,
            "{env}: a compliant operator re-planned: {:?}",
            s.topological_paths
        );
        assert_eq!(s.rejected_inputs, 0);
        // Following the guidance keeps the authority with the planner.
        let low = trace.alphas().iter().filter(|(_, a)| *a < 0.9).count();
        assert!(
            (low as f64) < 0.02 * trace.outputs.len() as f64,
            "{env}: alpha below 0.9 on {low} of {} ticks",
            trace.outputs.len()
        );
    }
}

fn first_replan(trace: &Trace) -> Option<(f64, PlanReason)> {
    trace.outputs.iter().find_map(|o| {
        o.events.iter().find_map(|e| match &e.event {
            EventKind::Replan { reason, plan } if *plan > 0 => Some((e.time, reason.clone())),
            _ => None,
        })
    })
}

#[test]
fn fig11a_user_prefers_the_narrow_passage_in_the_first_step() {
    let m = model("env1");
    let (s, trace) = run(
        &m,
        "cube",
        script("env1-fig11a-narrow-passage.toml"),
        3,
        60.0,
    );
    assert_eq!(
        s.topological_paths[0],
        names(&["P1", "P4", "P3", "P7", "P2"])
    );
    let (t, reason) = first_replan(&trace).expect("a re-plan");
    let b16 = m.borders.iter().find(|b| b.label == "B1-6").unwrap().id;
    assert!(
        matches!(reason, PlanReason::Intent { border, .. } if border == b16),
        "re-planned for {reason:?}"
    );
    assert_eq!(
        s.topological_paths[1],
        names(&["P1", "P6", "P2"]),
        "{:?}",
        s.topological_paths
    );
    assert!(s.goal_reached, "{s:?}");
    // While the user pushed for the passage against the guidance, authority went to the user;
    // after the re-plan the guidance agrees with the user and authority comes back.
    let before: Vec<f64> = trace
        .alphas()
        .iter()
        .filter(|(x, _)| *x <= t)
        .map(|(_, a)| *a)
        .collect();
    let min_before = before.iter().cloned().fold(1.0, f64::min);
    assert!(
        min_before < 0.6,
        "alpha stayed at {min_before} while the user explored"
    );
    let end = trace.outputs.last().unwrap().authority.alpha;
    assert!(end > 0.9, "alpha {end} did not recover");
}

#[test]
fn fig11b_user_ignores_the_guidance_in_the_third_step() {
    let m = model("env1");
    let (s, trace) = run(&m, "cube", script("env1-fig11b-third-step.toml"), 4, 60.0);
    assert_eq!(
        s.topological_paths[0],
        names(&["P1", "P4", "P3", "P7", "P2"])
    );
    let (_, reason) = first_replan(&trace).expect("a re-plan");
    assert!(
        matches!(
            reason,
            PlanReason::Intent { .. } | PlanReason::LeftPlannedPlace { .. }
        ),
        "{reason:?}"
    );
    let new = &s.topological_paths[1];
    assert_eq!(
        new,
        &names(&["P3", "P8", "P2"]),
        "{:?}",
        s.topological_paths
    );
    assert!(s.goal_reached, "{s:?}");
    // Hole P8 lies about 50 degrees off the guidance toward P7, so the H-mode sees a clear but
    // moderate disagreement (d_raw = (1 - cos 50°)/2 ≈ 0.18, under the 0.3 exploring threshold):
    // the intent predictor re-plans before the authority has to move to the user.
    let (t_replan, _) = first_replan(&trace).unwrap();
    let before = trace
        .outputs
        .iter()
        .filter(|o| o.time <= t_replan)
        .map(|o| o.authority.disagreement)
        .fold(0.0, f64::max);
    let steady = trace
        .outputs
        .iter()
        .filter(|o| o.time < 1.0)
        .map(|o| o.authority.disagreement)
        .fold(0.0, f64::max);
    assert!(
        before > 0.1 && before > 3.0 * steady,
        "disagreement {before} (steady {steady})"
    );
    assert!(
        s.min_alpha > 0.9,
        "authority left the planner although the re-plan came first"
    );
    assert!(trace.outputs.last().unwrap().authority.alpha > 0.95);
}

#[test]
fn same_trial_twice_gives_identical_output_streams() {
    let m = model("env1");
    let (a, ta) = run(
        &m,
        "cube",
        script("env1-fig11a-narrow-passage.toml"),
        9,
        30.0,
    );
    let (b, tb) = run(
        &m,
        "cube",
        script("env1-fig11a-narrow-passage.toml"),
        9,
        30.0,
    );
    assert_eq!(a.digest, b.digest);
    assert_eq!(ta.outputs, tb.outputs);
    let (c, _) = run(
        &m,
        "cube",
        script("env1-fig11a-narrow-passage.toml"),
        10,
        30.0,
    );
    assert_ne!(
        a.digest, c.digest,
        "the seed must matter (operator noise, RRT)"
    );
}

#[test]
fn fig15a_triangle_user_heads_for_the_pentagonal_hole() {
    let m = model("shapes");
    let (s, trace) = run(
        &m,
        "triangle",
        script("shapes-fig15a-pentagonal-hole.toml"),
        2,
        60.0,
    );
    assert_eq!(
        s.topological_paths[0],
        names(&["P1", "P6", "P2", "P8", "P3"])
    );
    let (_, reason) = first_replan(&trace).expect("a re-plan");
    let b17 = m.borders.iter().find(|b| b.label == "B1-7").unwrap().id;
    assert!(
        matches!(reason, PlanReason::Intent { border, .. } if border == b17),
        "{reason:?}"
    );
    assert_eq!(
        s.topological_paths[1][..2],
        names(&["P1", "P7"]),
        "{:?}",
        s.topological_paths
    );
    assert!(s.goal_reached, "{s:?}");
    assert!(
        s.min_alpha < 0.6,
        "authority never moved to the user: {}",
        s.min_alpha
    );
    assert!(trace.outputs.last().unwrap().authority.alpha > 0.9);
}

#[test]
fn fig15b_triangle_user_heads_for_the_narrow_passage_in_the_middle_place() {
    let m = model("shapes");
    let (s, trace) = run(
        &m,
        "triangle",
        script("shapes-fig15b-narrow-passage.toml"),
        2,
        60.0,
    );
    assert_eq!(
        s.topological_paths[0],
        names(&["P1", "P6", "P2", "P8", "P3"])
    );
    let (_, reason) = first_replan(&trace).expect("a re-plan");
    assert!(
        matches!(
            reason,
            PlanReason::Intent { .. } | PlanReason::LeftPlannedPlace { .. }
        ),
        "{reason:?}"
    );
    assert_eq!(
        s.topological_paths[1],
        names(&["P2", "P9", "P3"]),
        "{:?}",
        s.topological_paths
    );
    assert!(s.goal_reached, "{s:?}");
    assert!(s.min_alpha < 0.6);
    assert!(trace.outputs.last().unwrap().authority.alpha > 0.9);
}
