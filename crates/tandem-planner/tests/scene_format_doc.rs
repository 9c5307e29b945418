#![allow(clippy::unwrap_used, missing_docs)]
//! The worked example of `docs/scene-format.md` plans as the page says: the cube goes
//! P1 → P2 (the doorway) → P3, with RRT in P3, which the moving cart clutters.

use tandem_model::{BuildOptions, EnvironmentModel, Scene, SeededRng};
use tandem_planner::{PlannerConfig, SemanticPlanner, Strategy};

/// The first TOML block after the page's heading "A worked example".
fn worked_example() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/scene-format.md");
    let doc = std::fs::read_to_string(path).unwrap();
    let rest = doc.split_once("## A worked example").unwrap().1;
    let block = rest.split_once("```toml\n").unwrap().1;
    block.split_once("```").unwrap().0.to_string()
}

#[test]
fn the_worked_example_plans_through_the_doorway() {
    let scene = Scene::parse_str("doorway.toml", &worked_example()).unwrap();
    let model = EnvironmentModel::build(scene, &BuildOptions::default()).unwrap();
    let sp = SemanticPlanner::new(&model, PlannerConfig::default()).unwrap();
    let plan = sp.plan_object("cube", &mut SeededRng::new(1)).unwrap();
    assert!(plan.success);
    let places: Vec<&str> = (plan.topological_path.steps.iter())
        .map(|s| model.places[s.place.0 as usize].name.as_str())
        .collect();
    assert_eq!(places, ["P1", "P2", "P3"]);
    let last = plan.steps.last().unwrap();
    assert_eq!(last.choice.strategy, Strategy::Rrt, "P3 is cluttered");
}
