//! A plan made in slices of bounded work (`PlanJob`, for the 1 kHz tick) is the plan made in
//! one go, bit for bit, whatever the budget; no slice spends more than its budget; and a
//! plan whose work exceeds one slice (RRT in a cluttered place) still reaches the goal.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use common::{CORRIDORS, HOLES, build, paper_scene};
use tandem_model::EnvironmentModel;
use tandem_model::SeededRng;
use tandem_planner::MAX_TREE;
use tandem_planner::RrtSearch;
use tandem_planner::work::{MAX_ITEM_UNITS, Work, nearest_units, rebuild_units};
use tandem_planner::{Plan, PlanRequest, PlannerConfig, Progress, SemanticPlanner};

/// The plan of `object` made in slices of `budget` units; the number of slices.
fn sliced(sp: &SemanticPlanner<'_>, req: &PlanRequest<'_>, seed: u64, budget: u64) -> (Plan, u32) {
    let mut rng = SeededRng::new(seed);
    let mut job = sp.start(req);
    // An RRT iteration in a tree too large for the budget runs alone in its slice; the
    // advancement of a local-path test is charged after it (at most two in an iteration).
    let largest_tree = sp.config().rrt.max_samples as usize + 1;
    let iteration =
        RrtSearch::ITERATION_UNITS + nearest_units(largest_tree) + rebuild_units(MAX_TREE);
    let bound = budget.max(iteration);
    loop {
        let mut work = Work::new(budget);
        let progress = job.advance(sp, req.object, &mut work, &mut rng);
        let over = 2 * work.largest_after();
        assert!(
            work.spent() <= bound + over,
            "a slice spent {}",
            work.spent()
        );
        if let Progress::Ready(plan) = progress {
            return (plan.unwrap(), job.slices());
        }
        assert!(job.slices() < 1_000_000, "the job does not end");
    }
}

fn check_scene(m: &EnvironmentModel, object: &str, config: PlannerConfig, seeds: u64) -> u32 {
    let sp = SemanticPlanner::new(m, config).unwrap();
    let o = m.object(object).unwrap();
    sp.prepare(o);
    let req = PlanRequest::new(o);
    let mut most = 0;
    for seed in 0..seeds {
        let whole = sp.plan(&req, &mut SeededRng::new(seed)).unwrap();
        for budget in [13, 200] {
            let (plan, slices) = sliced(&sp, &req, seed, budget);
            assert_eq!(plan, whole, "{object}, seed {seed}, budget {budget}");
            most = most.max(slices);
        }
    }
    most
}

#[test]
fn sliced_plans_are_the_one_go_plans_in_the_paper_scenes() {
    for (scene, object) in [
        ("env1", "cube"),
        ("env3", "cube"),
        ("env4", "cube"),
        ("shapes", "triangle"),
    ] {
        let Some(m) = paper_scene(scene) else {
            continue;
        };
        check_scene(&m, object, PlannerConfig::default(), 2);
    }
}

#[test]
fn a_plan_longer_than_a_slice_reaches_the_goal_identically() {
    // The corridors scene's cluttered place is crossed by an RRT: many slices of 13 units.
    let m = build(CORRIDORS);
    let mut cfg = PlannerConfig::default();
    let slices = check_scene(&m, "cube", cfg.clone(), 3);
    assert!(slices > 3, "{slices} slices");
    cfg.rrt.connect = true;
    cfg.rrt.keep_trees = true;
    check_scene(&m, "cube", cfg, 3);
    let holes = build(HOLES);
    for o in &holes.scene.objects {
        check_scene(&holes, &o.name, PlannerConfig::default(), 2);
    }
}

#[test]
fn a_coarse_failure_is_ready_in_the_first_slice() {
    let m = build(CORRIDORS);
    let sp = SemanticPlanner::new(&m, PlannerConfig::default()).unwrap();
    let o = m.object("cube").unwrap();
    let mut req = PlanRequest::new(o);
    req.goal.translation.vector.x = 100.0; // outside every place
    let mut job = sp.start(&req);
    let mut work = Work::new(MAX_ITEM_UNITS);
    let p = job.advance(&sp, o, &mut work, &mut SeededRng::new(1));
    assert!(matches!(p, Progress::Ready(Err(_))), "{p:?}");
    // Below the coarse search's units, nothing happens.
    let mut job = sp.start(&req);
    let mut work = Work::new(MAX_ITEM_UNITS - 1);
    let p = job.advance(&sp, o, &mut work, &mut SeededRng::new(1));
    assert!(matches!(p, Progress::Pending) && work.spent() == 0, "{p:?}");
}
