//! Tick benchmarks (a bench command, not criterion: it reports median and p99 of individual
//! ticks). `cargo bench -p tandem-session --bench tick`.
//!
//! * a tick without re-plan: every tick of compliant trials in each paper scene;
//! * a tick with re-plan: the ticks that made a plan (initial plans and intent re-plans of the
//!   Fig. 11 a / Fig. 15 a scripts) over many seeds.
#![allow(clippy::unwrap_used, missing_docs, clippy::print_stdout)]

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_session::{OperatorScript, SessionConfig, SessionStack, SimulatedOperator, TickOutput};

fn model(name: &str) -> Arc<EnvironmentModel> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../../experiments/scenes/{name}.toml"));
    let text = std::fs::read_to_string(&path).unwrap();
    let scene = Scene::parse_str(name, &text).unwrap();
    Arc::new(EnvironmentModel::build(scene, &BuildOptions::default()).unwrap())
}

fn script(name: &str) -> OperatorScript {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../experiments/scripts/{name}"));
    OperatorScript::parse(name, &std::fs::read_to_string(path).unwrap()).unwrap()
}

fn pct(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let i = ((v.len() as f64 - 1.0) * p).round() as usize;
    v[i]
}

/// Runs a trial, timing every tick; returns (steady tick times, plan tick times, stack
/// construction time) in µs.
fn trial(
    m: &Arc<EnvironmentModel>,
    object: &str,
    sc: &OperatorScript,
    seed: u64,
) -> (Vec<f64>, Vec<f64>, f64) {
    let cfg = SessionConfig::default();
    let t = Instant::now();
    let mut stack = SessionStack::new(Arc::clone(m), object, cfg.clone(), seed).unwrap();
    let built = t.elapsed().as_secs_f64() * 1e6;
    let mut op =
        SimulatedOperator::new(m, object, sc, seed, cfg.rate_hz, cfg.planner.force_limit).unwrap();
    let mut out = TickOutput::default();
    let mut input = op.first_input();
    let (mut steady, mut plans) = (Vec::new(), Vec::new());
    for _ in 0..60_000 {
        let t = Instant::now();
        stack.tick(&input, &mut out);
        let us = t.elapsed().as_secs_f64() * 1e6;
        if out.topological_plan.is_some() {
            plans.push(us);
        } else {
            steady.push(us);
        }
        if out.goal_reached {
            break;
        }
        input = op.next_input(&out);
    }
    (steady, plans, built)
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        println!("tick: bench");
        return;
    }
    println!("tick benchmark (release build; µs per tick)");
    println!(
        "{:<10} {:<9} {:>8} {:>9} {:>9} {:>9}",
        "scene", "object", "ticks", "p50", "p99", "max"
    );
    let mut all = Vec::new();
    for (scene, object) in [
        ("env1", "cube"),
        ("env2", "cube"),
        ("env3", "cube"),
        ("env4", "cube"),
        ("shapes", "triangle"),
    ] {
        let m = model(scene);
        let (mut steady, _, _) = trial(&m, object, &OperatorScript::default(), 1);
        all.extend_from_slice(&steady);
        let n = steady.len();
        let (p50, p99) = (pct(&mut steady, 0.5), pct(&mut steady, 0.99));
        let max = steady.last().copied().unwrap_or(0.0);
        println!("{scene:<10} {object:<9} {n:>8} {p50:>9.2} {p99:>9.2} {max:>9.1}");
    }
    let n = all.len();
    println!(
        "{:<20} {n:>8} {:>9.2} {:>9.2}   (tick without re-plan)",
        "all",
        pct(&mut all, 0.5),
        pct(&mut all, 0.99)
    );
    let mut plans = Vec::new();
    for (scene, object, sc) in [
        ("env1", "cube", "env1-fig11a-narrow-passage.toml"),
        ("env1", "cube", "env1-fig11b-third-step.toml"),
        ("shapes", "triangle", "shapes-fig15a-pentagonal-hole.toml"),
    ] {
        let m = model(scene);
        let s = script(sc);
        let (mut initial, mut again, mut built) = (Vec::new(), Vec::new(), Vec::new());
        for seed in 0..20 {
            let (_, p, b) = trial(&m, object, &s, seed);
            built.push(b);
            if let Some((first, rest)) = p.split_first() {
                initial.push(*first);
                again.extend_from_slice(rest);
            }
        }
        println!(
            "  {scene} {sc}: stack construction (fit tests of every hole), p50 {:.1} µs",
            pct(&mut built, 0.5)
        );
        for (what, these) in [("initial plans", &mut initial), ("re-plans", &mut again)] {
            let n = these.len();
            if n == 0 {
                continue;
            }
            let (p50, p90) = (pct(these, 0.5), pct(these, 0.9));
            let max = these.last().copied().unwrap_or(0.0);
            println!(
                "  {scene} {sc}: {n} {what}, p50 {p50:.1} µs, p90 {p90:.1} µs, max {max:.1} µs"
            );
            plans.extend_from_slice(these);
        }
    }
    let n = plans.len();
    println!(
        "{:<20} {n:>8} {:>9.1} {:>9.1}   (tick with re-plan: initial and intent re-plans, 60 trials)",
        "re-plan",
        pct(&mut plans, 0.5),
        pct(&mut plans, 0.99)
    );
}
