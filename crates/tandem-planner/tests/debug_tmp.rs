#![allow(clippy::unwrap_used, missing_docs)]
mod common;
use common::*;
#[test]
fn dbg() {
    let m = paper_scene("shapes").unwrap();
    let sp = tandem_planner::SemanticPlanner::new(&m, Default::default()).unwrap();
    let mut hist = vec![];
    for seed in 0..200 {
        let plan = sp.plan_object("triangle", &mut tandem_model::SeededRng::new(seed)).unwrap();
        hist.push((plan.random_configurations, plan.steps.iter().map(|s| (s.random_configurations, s.path.len())).collect::<Vec<_>>()));
    }
    hist.sort_by_key(|h| h.0);
    for h in hist.iter().rev().take(5) { println!("{h:?}"); }
    println!("median {:?}", hist[100]);
}
