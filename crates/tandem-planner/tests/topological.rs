#![allow(clippy::unwrap_used, missing_docs)]
//! Coarse planning: eq. (1)–(3) costs by hand, forced borders, same-place queries, no path,
//! and the expected topological paths of the paper environments.

mod common;

use common::*;
use tandem_model::{BorderId, SemanticInterpreter};
use tandem_planner::{PlannerError, TopologicalPlanner, TopologicalQuery};

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn eq3_costs_by_hand_match_the_planner_path_cost() {
    let m = build(CORRIDORS);
    let tp = TopologicalPlanner::new(&m, SemanticInterpreter::default());
    let q = TopologicalQuery::new([1.0, 2.0, 1.0], [5.0, 2.0, 1.0], None);
    let path = tp.plan(&q).unwrap();
    // By hand (eq. 3, C = 0 low, 0.5 average, 5 very high):
    //  via P4 (average): node B1-4 = (0 + 0.5)/2 = 0.25; edge in P4 = 1.8 m × 0.5 = 0.9;
    //                    node B2-4 = 0.25; start/goal edges in low rooms cost 0 → 1.4
    //  via P3 (very high): 2.5 + 1.8 × 5 + 2.5 = 14
    assert_eq!(place_names(&m, &path), ["P1", "P4", "P2"]);
    assert!((path.cost - 1.4).abs() < 1e-12, "cost {}", path.cost);
    let b14 = m.border(path.steps[0].border.unwrap());
    let b24 = m.border(path.steps[1].border.unwrap());
    assert_eq!(b14.center, [2.1, 3.6, 1.0]);
    assert_eq!(b24.center, [3.9, 3.6, 1.0]);
    let d = dist([1.0, 2.0, 1.0], b14.center)
        + dist(b14.center, b24.center)
        + dist(b24.center, [5.0, 2.0, 1.0]);
    assert!((path.distance - d).abs() < 1e-12);
    assert_eq!(path.steps[2].border, None);
}

#[test]
fn forcing_a_border_first_plans_through_it() {
    let m = build(CORRIDORS);
    let tp = TopologicalPlanner::new(&m, SemanticInterpreter::default());
    let p1 = place_id(&m, "P1");
    let p3 = place_id(&m, "P3");
    let b13 = m.border_between(p1, p3).unwrap();
    let q = TopologicalQuery {
        through: Some(b13),
        ..TopologicalQuery::new([1.0, 2.0, 1.0], [5.0, 2.0, 1.0], None)
    };
    let path = tp.plan(&q).unwrap();
    assert_eq!(place_names(&m, &path), ["P1", "P3", "P2"]);
    assert_eq!(path.steps[0].border, Some(b13));
    assert!((path.cost - 14.0).abs() < 1e-12, "cost {}", path.cost);
    // A border not adjacent to the current place is refused.
    let p2 = place_id(&m, "P2");
    let b23 = m.border_between(p2, p3).unwrap();
    let bad = TopologicalQuery {
        through: Some(b23),
        ..q
    };
    assert!(matches!(
        tp.plan(&bad),
        Err(PlannerError::BorderNotAdjacent { .. })
    ));
    assert!(matches!(
        tp.plan(&TopologicalQuery {
            through: Some(BorderId(99)),
            ..q
        }),
        Err(PlannerError::UnknownBorder(_))
    ));
}

#[test]
fn planning_from_any_current_position() {
    let m = build(CORRIDORS);
    let tp = TopologicalPlanner::new(&m, SemanticInterpreter::default());
    // From inside corridor P3 the cheapest way is to go on through P3 (2.5 to leave P3 into
    // P2 plus 5 × 0.9 m) rather than back (0.9 × 5 + 2.5 + 0.25 + 0.9 + 0.25).
    let path = tp
        .plan(&TopologicalQuery::new(
            [3.0, 0.4, 1.0],
            [5.0, 2.0, 1.0],
            None,
        ))
        .unwrap();
    assert_eq!(place_names(&m, &path), ["P3", "P2"]);
    assert!((path.cost - (0.9 * 5.0 + 2.5)).abs() < 1e-12);
}

#[test]
fn same_place_is_one_step() {
    let m = build(CORRIDORS);
    let tp = TopologicalPlanner::new(&m, SemanticInterpreter::default());
    let path = tp
        .plan(&TopologicalQuery::new(
            [0.5, 0.5, 0.5],
            [1.5, 3.0, 1.0],
            None,
        ))
        .unwrap();
    assert_eq!(path.steps.len(), 1);
    assert_eq!(path.steps[0].place, place_id(&m, "P1"));
    assert_eq!(path.steps[0].border, None);
    assert_eq!(path.cost, 0.0);
}

#[test]
fn no_path_names_the_places() {
    let m = build(DISCONNECTED);
    let tp = TopologicalPlanner::new(&m, SemanticInterpreter::default());
    let err = tp
        .plan(&TopologicalQuery::new(
            [0.5, 0.5, 0.5],
            [3.5, 3.5, 0.5],
            None,
        ))
        .unwrap_err();
    assert_eq!(
        err,
        PlannerError::NoTopologicalPath {
            start_place: "P1".into(),
            goal_place: "P4".into()
        }
    );
    let msg = err.to_string();
    assert!(msg.contains("'P1'") && msg.contains("'P4'"), "{msg}");
    // Also through the semantic planner.
    let sp = tandem_planner::SemanticPlanner::new(&m, Default::default()).unwrap();
    let mut rng = tandem_model::SeededRng::new(1);
    assert!(matches!(
        sp.plan_object("cube", &mut rng),
        Err(PlannerError::NoTopologicalPath { .. })
    ));
    // Outside every place.
    assert!(matches!(
        tp.plan(&TopologicalQuery::new(
            [0.5, 2.5, 0.5],
            [3.5, 3.5, 0.5],
            None
        )),
        Err(PlannerError::OutsidePlaces { what: "start", .. })
    ));
}

/// Expected least-cost paths of the paper environments (Fig. 8), derived from the costs
/// documented in each scene file (eq. 3; a passage X between two low rooms costs
/// 2 × C_X/2 for its two border nodes + 0.5 m × C_X for its edge = 1.5 C_X).
fn expected(env: &str) -> Option<(&'static [&'static str], f64)> {
    match env {
        // env1: P4 (A, average) and P7 (B, average): 1.5 × (0.5 + 0.5) = 1.5, cheaper than
        // P6 (narrow, 7.5), P4+P8 (2.25), P5+P7 (2.25), P5+P8 (3.0).
        "env1" => Some((&["P1", "P4", "P3", "P7", "P2"], 1.5)),
        // env2: O1 up, hole N whole: P6 average → direct 1.5 × 0.5 = 0.75 beats via P3 1.5.
        "env2" => Some((&["P1", "P6", "P2"], 0.75)),
        // env3: O2 down, P7 very high: P4 + P8 = 1.5 × (0.5 + 1) = 2.25 beats P6 7.5,
        // P4 + P7 8.25, P5 + P8 3.0, P5 + P7 9.0.
        "env3" => Some((&["P1", "P4", "P3", "P8", "P2"], 2.25)),
        // env4: O3 slid, P4 very high: P5 + P7 = 1.5 × (1 + 0.5) = 2.25 beats P6 7.5,
        // P5 + P8 3.0, P4 + P7 8.25, P4 + P8 9.0.
        "env4" => Some((&["P1", "P5", "P3", "P7", "P2"], 2.25)),
        _ => None,
    }
}

#[test]
fn paper_environments_give_the_expected_topological_paths() {
    let mut checked = 0;
    for env in ["env1", "env2", "env3", "env4"] {
        let m = paper_scene(env).unwrap_or_else(|| panic!("experiments/scenes/{env}.toml"));
        let Some((places, cost)) = expected(env) else {
            panic!("{env}.toml exists: add its expected path to this test");
        };
        let obj = &m.scene.objects[0];
        let p = |iso: &nalgebra::Isometry3<f64>| {
            let v = iso.translation.vector;
            [v.x, v.y, v.z]
        };
        let tp = TopologicalPlanner::new(&m, SemanticInterpreter::default());
        let path = tp
            .plan(&TopologicalQuery::new(
                p(&obj.start),
                p(&obj.goal),
                obj.shape_tag.as_deref(),
            ))
            .unwrap();
        assert_eq!(place_names(&m, &path), places, "{env}");
        assert!((path.cost - cost).abs() < 1e-9, "{env}: cost {}", path.cost);
        checked += 1;
    }
    assert_eq!(checked, 4);
}
