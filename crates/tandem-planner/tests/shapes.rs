#![allow(clippy::unwrap_used, missing_docs)]
//! Shape semantics (§5.2.2): the star takes the triangular hole by default (shape tags
//! only) and the pentagonal hole in fit-aware mode.

mod common;

use common::*;
use tandem_model::SeededRng;
use tandem_planner::{PlannerConfig, SemanticPlanner};

fn hole_of(m: &tandem_model::EnvironmentModel, plan: &tandem_planner::Plan) -> Vec<String> {
    plan.topological_path
        .steps
        .iter()
        .map(|s| m.place(s.place))
        .filter_map(|p| p.shape.clone())
        .collect()
}

#[test]
fn inline_holes_default_and_fit_aware() {
    let m = build(HOLES);
    // Costs (eq. 3 + shape_mismatch 10): a hole place is high (C = 1), +10 when its tag
    // differs from the object's. Crossing a hole between the two low rooms costs
    // C/2 + 0.3 m × C + C/2 = 1.3 C.
    //  triangle object: triangular hole 1.3, every other hole 1.3 × 11 = 14.3 → triangular.
    //  star: every hole mismatches → all 14.3; the lexicographic tie-break on distance picks
    //        the triangular hole, nearest to the start and goal (y = 1 vs hole y = 0.8).
    let sp = SemanticPlanner::new(&m, PlannerConfig::default()).unwrap();
    let mut rng = SeededRng::new(7);
    let tri = sp.plan_object("triangle", &mut rng).unwrap();
    assert_eq!(hole_of(&m, &tri), ["triangular"]);
    assert!((tri.topological_path.cost - 1.3).abs() < 1e-9);
    assert!(tri.success);
    assert_eq!(first_collision(&m, &tri, "triangle"), None);

    let star = sp.plan_object("star", &mut rng).unwrap();
    assert_eq!(hole_of(&m, &star), ["triangular"]);
    assert!((star.topological_path.cost - 14.3).abs() < 1e-9);
    // The star cannot pass the triangular hole: the plan is inaccurate (paper §5.2.2).
    assert!(!star.success);

    // Fit-aware: triangle, square and round holes are excluded for the star (Table 3).
    let cfg = PlannerConfig {
        fit_aware: true,
        ..PlannerConfig::default()
    };
    let sp = SemanticPlanner::new(&m, cfg).unwrap();
    let star = sp.plan_object("star", &mut rng).unwrap();
    assert_eq!(hole_of(&m, &star), ["pentagonal"]);
    assert!(star.success, "{:#?}", star.steps);
    assert_eq!(first_collision(&m, &star, "star"), None);
    let tri = sp.plan_object("triangle", &mut rng).unwrap();
    assert_eq!(hole_of(&m, &tri), ["triangular"]);
}

#[test]
fn fit_adapter_matches_table3_for_the_inline_holes() {
    let m = build(HOLES);
    let fits = |obj: &str| {
        let o = m.object(obj).unwrap();
        let mut v: Vec<String> = tandem_planner::fit_adapter::compatibility(&m, o)
            .into_iter()
            .filter(|(p, ok)| *ok && m.place(*p).shape.is_some())
            .map(|(p, _)| m.place(p).shape.clone().unwrap())
            .collect();
        v.sort();
        v
    };
    assert_eq!(fits("star"), ["pentagonal"]);
    // The inline triangle (circumradius 0.2) is small enough for every hole of this scene
    // (round r 0.22 included); shapes.toml's Table 3 geometry is tested below.
    assert_eq!(
        fits("triangle"),
        ["pentagonal", "round", "square", "triangular"]
    );
}

#[test]
fn paper_shapes_scene() {
    let m = paper_scene("shapes").expect("experiments/scenes/shapes.toml");
    // Costs (shapes.toml header; eq. 3 + shape_mismatch 10): a hole is high (C = 1, +10 when
    // its tag differs from the object's); its borders' centres are 0.5 m apart, so a hole
    // costs C/2 + 0.5 C + C/2 = 1.5 C: 1.5 with the matching tag, 16.5 otherwise. Then P2,
    // and the large passage P8 (high, 1.5) rather than the narrow P9 (very high, 7.5).
    let default = SemanticPlanner::new(&m, PlannerConfig::default()).unwrap();
    let fit_aware = SemanticPlanner::new(
        &m,
        PlannerConfig {
            fit_aware: true,
            ..PlannerConfig::default()
        },
    )
    .unwrap();
    for (obj, hole) in [
        ("circle", "round"),
        ("square", "square"),
        ("triangle", "triangular"),
        ("pentagon", "pentagonal"),
    ] {
        let plan = default.plan_object(obj, &mut SeededRng::new(3)).unwrap();
        assert_eq!(hole_of(&m, &plan), [hole], "{obj}");
        assert_eq!(
            place_names(&m, &plan.topological_path)[2..],
            ["P2", "P8", "P3"],
            "{obj}"
        );
        assert!((plan.topological_path.cost - 3.0).abs() < 1e-9, "{obj}");
        assert!(plan.success, "{obj}: {:#?}", plan.steps);
        assert_eq!(first_collision(&m, &plan, obj), None, "{obj}");
    }
    // The star matches no hole: every hole costs 16.5 (total 18). The tie is broken by
    // distance: the star starts in front of the triangular hole (y = 2.3, the paper's Fig. 13
    // query), so the triangular hole wins — and the star cannot pass it (§5.2.2): the plan
    // fails, as the paper's did.
    let star = m.object("star").unwrap();
    let req = tandem_planner::PlanRequest::new(star);
    let plan = default.plan(&req, &mut SeededRng::new(3)).unwrap();
    assert_eq!(hole_of(&m, &plan), ["triangular"]);
    assert!((plan.topological_path.cost - 18.0).abs() < 1e-9);
    assert!(!plan.success);
    // Fit-aware: only the pentagonal hole is compatible (Table 3), whatever the start.
    let plan = fit_aware.plan(&req, &mut SeededRng::new(3)).unwrap();
    assert_eq!(hole_of(&m, &plan), ["pentagonal"]);
    assert!(plan.success, "{:#?}", plan.steps);
    assert_eq!(first_collision(&m, &plan, "star"), None);
}
