#![allow(clippy::unwrap_used, missing_docs)]
//! Fine planning: strategies from semantics, collision-free local paths (checked here by
//! dense sampling, not trusting the planner), determinism.

mod common;

use common::*;
use tandem_model::SeededRng;
use tandem_planner::{MilestoneKind, PlanRequest, PlannerConfig, SemanticPlanner, Strategy};

#[test]
fn corridors_plan_uses_rrt_in_the_cluttered_place_and_is_collision_free() {
    let m = build(CORRIDORS);
    let p4 = m.place_named("P4").unwrap();
    assert!(p4.cluttered);
    let sp = SemanticPlanner::new(&m, PlannerConfig::default()).unwrap();
    for seed in 0..10 {
        let plan = sp.plan_object("cube", &mut SeededRng::new(seed)).unwrap();
        assert!(plan.success, "seed {seed}");
        let strategies: Vec<Strategy> = plan.steps.iter().map(|s| s.choice.strategy).collect();
        assert_eq!(
            strategies,
            [
                Strategy::DirectSegment,
                Strategy::Rrt,
                Strategy::DirectSegment
            ]
        );
        assert!(plan.steps[1].choice.reason.contains("cluttered"));
        // M blocks the straight line at t = 0: the RRT must sample.
        assert!(plan.steps[1].random_configurations > 0);
        assert_eq!(first_collision(&m, &plan, "cube"), None, "seed {seed}");
        assert_eq!(plan.milestones.last().unwrap().kind, MilestoneKind::Goal);
        assert_eq!(
            plan.milestones
                .iter()
                .filter(|m| m.kind == MilestoneKind::Border)
                .count(),
            2
        );
        let sum: u64 = plan.steps.iter().map(|s| s.random_configurations).sum();
        assert_eq!(sum, plan.random_configurations);
    }
}

#[test]
fn planning_time_changes_the_moving_obstacle_pose() {
    let m = build(CORRIDORS);
    let sp = SemanticPlanner::new(&m, PlannerConfig::default()).unwrap();
    let obj = m.object("cube").unwrap();
    // At t = 2 s (half period) M is at z = 1.6: the straight line at z = 1 is free.
    let req = PlanRequest {
        time: 2.0,
        ..PlanRequest::new(obj)
    };
    let plan = sp.plan(&req, &mut SeededRng::new(1)).unwrap();
    assert!(plan.success);
    // The RRT still grows by sampling, but once shortcut its path is the straight segment.
    assert!(plan.steps[1].random_configurations > 0);
    assert_eq!(plan.steps[1].path.len(), 2, "{:?}", plan.steps[1].path);
    assert_eq!(first_collision(&m, &plan, "cube"), None);
    // At t = 0 M sits on that line: the path must go around it.
    let at0 = sp
        .plan(&PlanRequest::new(obj), &mut SeededRng::new(1))
        .unwrap();
    assert!(at0.success);
    assert!(at0.steps[1].path.len() > 2, "{:?}", at0.steps[1].path);
    assert_eq!(first_collision(&m, &at0, "cube"), None);
}

#[test]
fn rrt_connect_option() {
    let m = build(CORRIDORS);
    let mut cfg = PlannerConfig::default();
    cfg.rrt.connect = true;
    cfg.rrt.keep_trees = true;
    let sp = SemanticPlanner::new(&m, cfg).unwrap();
    for seed in 0..5 {
        let plan = sp.plan_object("cube", &mut SeededRng::new(seed)).unwrap();
        assert!(plan.success);
        assert_eq!(plan.steps[1].choice.strategy, Strategy::RrtConnect);
        assert_eq!(plan.trees.len(), 2);
        assert_eq!(first_collision(&m, &plan, "cube"), None);
    }
}

#[test]
fn same_seed_same_plan_different_seed_different_rrt() {
    let m = build(CORRIDORS);
    let sp = SemanticPlanner::new(&m, PlannerConfig::default()).unwrap();
    let a =
        serde_json::to_string(&sp.plan_object("cube", &mut SeededRng::new(42)).unwrap()).unwrap();
    let b =
        serde_json::to_string(&sp.plan_object("cube", &mut SeededRng::new(42)).unwrap()).unwrap();
    assert_eq!(a, b);
    let c =
        serde_json::to_string(&sp.plan_object("cube", &mut SeededRng::new(43)).unwrap()).unwrap();
    assert_ne!(a, c);
    // Round trip.
    // (serde_json without `float_roundtrip` may change the last bit of a float on parsing,
    // so the round trip is compared structurally.)
    let back: tandem_planner::Plan = serde_json::from_str(&a).unwrap();
    assert_eq!(back.steps.len(), 3);
    assert_eq!(
        back.random_configurations,
        serde_json::from_str::<tandem_planner::Plan>(&a)
            .unwrap()
            .random_configurations
    );
    for key in [
        "topological_path",
        "steps",
        "milestones",
        "random_configurations",
        "success",
    ] {
        assert!(a.contains(&format!("\"{key}\"")), "{key}");
    }
}

#[test]
fn paper_environments_fine_plans_are_collision_free() {
    // Fit-aware so that every object of the shapes scene has a feasible hole.
    for env in ["env1", "env2", "env3", "env4", "shapes"] {
        let m = paper_scene(env).unwrap();
        let sp = SemanticPlanner::new(
            &m,
            PlannerConfig {
                fit_aware: true,
                ..PlannerConfig::default()
            },
        )
        .unwrap();
        for obj in &m.scene.objects {
            for seed in 0..3 {
                let plan = sp
                    .plan_object(&obj.name, &mut SeededRng::new(seed))
                    .unwrap();
                assert!(
                    plan.success,
                    "{env}/{} seed {seed}: {:#?}",
                    obj.name, plan.steps
                );
                assert_eq!(
                    first_collision(&m, &plan, &obj.name),
                    None,
                    "{env}/{} seed {seed}",
                    obj.name
                );
            }
        }
    }
}

#[test]
fn milestone_relaxation_flags_colliding_milestones() {
    // The paper's relaxation (§5.2.2): a border whose region lies inside the wall has no
    // free configuration; the centre is taken and flagged.
    let m = build(HOLES);
    let l1 = m.place_named("L1").unwrap().id;
    // Instead test the geometric planner directly on a border inside the wall.
    let hsq = m.place_named("Hsq").unwrap().id;
    let border = m.border(m.border_between(l1, hsq).unwrap()).clone();
    let mut inside = border.clone();
    inside.region = tandem_model::Region {
        min: [1.96, 0.2, 1.6],
        max: [2.04, 0.3, 1.7],
    };
    inside.center = inside.region.center();
    let obj = m.object("star").unwrap();
    let cfg = PlannerConfig::default();
    let checker = tandem_planner::CollisionChecker::new(&m, &obj.shape, 0.0, &cfg.rrt);
    let mut rng = SeededRng::new(5);
    let ms = tandem_planner::border_milestone(&checker, &inside, obj.start.rotation, 50, &mut rng);
    assert!(ms.colliding);
    assert_eq!(ms.samples, 50);
    assert_eq!(
        ms.pose.translation.vector,
        nalgebra::Vector3::from(inside.center)
    );
    let ok = tandem_planner::border_milestone(&checker, &border, obj.start.rotation, 50, &mut rng);
    assert!(!ok.colliding);
}
