//! Plans bounded by a work budget per tick (issue 39): a plan that needs more than one tick's
//! `plan_work_per_tick` is made over several ticks, no tick spends more than the budget (but
//! for a lone item larger than it and local-path advancement charged after it), the
//! session still reaches the goal, and the same trial gives the same output stream bit for
//! bit. With the default budget every plan of the paper scenes is made in the tick that asks
//! for it (so the pinned digests and golden recordings stay).
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::sync::Arc;
use tandem_model::EnvironmentModel;
use tandem_planner::MAX_TREE;
use tandem_planner::RrtSearch;
use tandem_planner::work::{nearest_units, rebuild_units};
use tandem_session::OutputDigest;
use tandem_session::{
    OperatorScript, SessionConfig, SessionCounters, SessionStack, SimulatedOperator, TickOutput,
};

struct Run {
    digest: String,
    counters: SessionCounters,
    goal: bool,
    /// Ticks before the first plan was ready.
    waited: u64,
}

fn run_budget(m: &Arc<EnvironmentModel>, object: &str, sc: &OperatorScript, budget: u64) -> Run {
    let cfg = SessionConfig {
        plan_work_per_tick: budget,
        ..SessionConfig::default()
    };
    let mut stack = SessionStack::new(Arc::clone(m), object, cfg.clone(), 5).unwrap();
    let mut op =
        SimulatedOperator::new(m, object, sc, 5, cfg.rate_hz, cfg.planner.force_limit).unwrap();
    let mut out = TickOutput::default();
    let mut input = op.first_input();
    let mut digest = OutputDigest::new();
    let mut waited = 0;
    // An item larger than the budget runs alone in its tick (an RRT iteration in a tree of
    // `n` configurations, with an index rebuild); a local-path test's advancement is charged
    // after it (at most two in an item).
    let rrt = &cfg.planner.rrt;
    let item = RrtSearch::ITERATION_UNITS
        + nearest_units(rrt.max_samples as usize + 1)
        + rebuild_units(MAX_TREE);
    let bound = budget.max(item);
    for _ in 0..40_000 {
        stack.tick(&input, &mut out);
        digest.add_tick(&out);
        let over = 2 * stack.tick_work_after();
        assert!(stack.tick_work() <= bound + over, "tick {}", out.tick);
        if stack.plan().is_none() {
            waited += 1;
            assert_eq!(
                out.guidance.force, [0.0; 3],
                "no guidance before the first plan"
            );
        }
        if out.goal_reached {
            break;
        }
        input = op.next_input(&out);
    }
    Run {
        digest: digest.hex(),
        counters: stack.counters(),
        goal: out.goal_reached,
        waited,
    }
}

#[test]
fn a_plan_over_many_ticks_reaches_the_goal_and_replays_identically() {
    for (scene, object) in [("env1", "cube"), ("shapes", "triangle")] {
        let m = model(scene);
        let sc = OperatorScript::default();
        let a = run_budget(&m, object, &sc, 8);
        assert!(a.goal, "{scene}: goal not reached");
        assert!(
            a.counters.plan_slices > a.counters.plans && a.waited > 1,
            "{scene}: the first plan should take several ticks: {:?}, waited {}",
            a.counters,
            a.waited
        );
        let b = run_budget(&m, object, &sc, 8);
        assert_eq!(a.digest, b.digest, "{scene}: not bit-identical");
    }
}

#[test]
fn intent_replans_over_many_ticks_stay_deterministic() {
    let m = model("env1");
    let sc = script("env1-fig11a-narrow-passage.toml");
    let a = run_budget(&m, "cube", &sc, 16);
    let b = run_budget(&m, "cube", &sc, 16);
    assert!(a.counters.plans >= 2, "{:?}", a.counters);
    assert_eq!(a.digest, b.digest);
}

#[test]
fn with_the_default_budget_every_paper_plan_fits_in_its_tick() {
    for (scene, object, sc) in [
        ("env1", "cube", "env1-fig11a-narrow-passage.toml"),
        ("shapes", "triangle", "shapes-fig15a-pentagonal-hole.toml"),
    ] {
        let m = model(scene);
        let r = run_budget(
            &m,
            object,
            &script(sc),
            SessionConfig::default().plan_work_per_tick,
        );
        assert_eq!(
            r.counters.plan_slices, r.counters.plans,
            "{scene}: {:?}",
            r.counters
        );
        assert_eq!(
            r.waited, 0,
            "{scene}: the first plan is made in the first tick"
        );
    }
}
