#![allow(clippy::unwrap_used, missing_docs)]
//! Plans on generated office floors (issue 39) that once failed, each for its own reason:
//! a speck just inside an enclosure's slot blocks the slot for the cube (the plan is
//! re-routed through the lid hole), and a start in free space along a ragged wall that no
//! place covers (taken to be in the nearest place). Every local path is re-checked densely.

mod common;

use common::first_collision;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use tandem_model::scene_generator::{GeneratorConfig, generate};
use tandem_model::{BuildOptions, EnvironmentModel, SeededRng};
use tandem_planner::{PlanRequest, PlannerConfig, SemanticPlanner};

fn at(p: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::identity(),
    )
}

fn plan(seed: u64, from: [f64; 3], goal: [f64; 3]) -> (EnvironmentModel, tandem_planner::Plan) {
    let g = generate(&GeneratorConfig::office(seed));
    let m = EnvironmentModel::build(g.parse().unwrap(), &BuildOptions::default()).unwrap();
    let planner = SemanticPlanner::new(&m, PlannerConfig::default()).unwrap();
    let object = &m.scene.objects[0];
    let req = PlanRequest {
        object,
        from: at(from),
        goal: at(goal),
        through: None,
        time: 0.0,
    };
    let p = planner.plan(&req, &mut SeededRng::new(7)).unwrap();
    (m, p)
}

#[test]
fn a_blocked_slot_is_avoided_through_the_lid_hole() {
    // Seed 25: from inside the enclosure to the room around it.
    let (m, p) = plan(25, [15.9, 6.5, 0.3], [5.0, 2.0, 1.0]);
    assert!(p.success, "{:#?}", p.steps);
    let name = m.scene.objects[0].name.clone();
    assert_eq!(first_collision(&m, &p, &name), None);
    let shapes: Vec<_> = p
        .steps
        .iter()
        .filter_map(|s| m.place(s.place).shape.clone())
        .collect();
    assert_eq!(shapes, ["square"], "through the lid's square hole");
}

#[test]
fn a_start_along_a_ragged_wall_outside_every_place_is_planned() {
    // Seed 4: the start is 4 mm outside the nearest place, against a ragged wall.
    let from = [0.7365799496540251, 4.359249470178562, 2.205338686102808];
    let g = generate(&GeneratorConfig::office(4));
    let goal = g.parse().unwrap().objects[0].goal.translation.vector;
    let (m, p) = plan(4, from, [goal.x, goal.y, goal.z]);
    assert!(m.places_containing(&from).is_empty());
    assert!(p.success, "{:#?}", p.steps);
    let name = m.scene.objects[0].name.clone();
    assert_eq!(first_collision(&m, &p, &name), None);
}
