#![allow(clippy::unwrap_used, missing_docs)]
//! The planning half of the generated-corpus check (issue 13): on every scene of the corpus
//! (`tandem_model::scene_generator`, 200 seeds; the topology half is
//! `tandem-model/tests/generated_corpus.rs`), the multilayer planner plans the manipulated
//! object from its start room to its goal room (two rooms the ground truth connects), and
//! every local path of the plan is free when re-checked densely, not trusting the planner.

mod common;

use common::first_collision;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;
use tandem_model::scene_generator::{GeneratorConfig, generate};
use tandem_model::{BuildOptions, EnvironmentModel, SeededRng};
use tandem_planner::{PlannerConfig, SemanticPlanner};

/// Seeds of the corpus (the same as the topology check's).
const CORPUS_SEEDS: u64 = 200;

/// What planning on one seed gave: `Err` says why it failed; `Ok` is the planning time, s.
fn plan_seed(seed: u64) -> Result<f64, String> {
    let g = generate(&GeneratorConfig::corpus(seed));
    let scene = g.parse().map_err(|e| format!("scene: {e}"))?;
    let model = EnvironmentModel::build(scene, &BuildOptions::default())
        .map_err(|e| format!("model: {e}"))?;
    let object = &model.scene.objects[0].name;
    let planner = SemanticPlanner::new(&model, PlannerConfig::default())
        .map_err(|e| format!("planner: {e}"))?;
    let t0 = Instant::now();
    let plan = planner
        .plan_object(object, &mut SeededRng::new(seed))
        .map_err(|e| format!("plan: {e}"))?;
    let secs = t0.elapsed().as_secs_f64();
    if !plan.success {
        return Err(format!("plan unsuccessful ({} steps)", plan.steps.len()));
    }
    if let Some((step, pose)) = first_collision(&model, &plan, object) {
        return Err(format!("step {step} collides at {pose}"));
    }
    Ok(secs)
}

/// Every seed on worker threads, results in seed order.
fn plan_corpus() -> Vec<(u64, Result<f64, String>)> {
    let next = AtomicU64::new(0);
    let out = Mutex::new(Vec::new());
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                loop {
                    let seed = next.fetch_add(1, Ordering::SeqCst);
                    if seed >= CORPUS_SEEDS {
                        break;
                    }
                    let r = plan_seed(seed);
                    out.lock().unwrap().push((seed, r));
                }
            });
        }
    });
    let mut v = out.into_inner().unwrap();
    v.sort_by_key(|r| r.0);
    v
}

#[test]
fn every_generated_scene_plans_from_its_start_room_to_its_goal_room() {
    let results = plan_corpus();
    let failures: Vec<(u64, &String)> = results
        .iter()
        .filter_map(|(s, r)| r.as_ref().err().map(|e| (*s, e)))
        .collect();
    let mut times: Vec<f64> = results.iter().filter_map(|(_, r)| r.clone().ok()).collect();
    times.sort_by(f64::total_cmp);
    let at = |p: f64| times[((p * times.len() as f64).ceil() as usize).clamp(1, times.len()) - 1];
    if !times.is_empty() {
        eprintln!(
            "corpus planning: {} of {CORPUS_SEEDS} plan and re-check free; plan time p50 {:.1} ms, \
             p99 {:.1} ms, max {:.1} ms",
            times.len(),
            1e3 * at(0.5),
            1e3 * at(0.99),
            1e3 * times.last().unwrap()
        );
    }
    assert!(
        failures.is_empty(),
        "{} seeds fail: {failures:?}",
        failures.len()
    );
}
