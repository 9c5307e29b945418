//! Tick benchmarks (a bench command, not criterion: it reports median and p99 of individual
//! ticks). `cargo bench -p tandem-session --bench tick`.
//!
//! * a tick without re-plan: every tick of compliant trials in each paper scene;
//! * a tick with re-plan: the ticks that made a plan (initial plans and intent re-plans of the
//!   Fig. 11 a / Fig. 15 a scripts) over many seeds, each the least of 3 identical runs;
//! * the generated floors (issue 39: office corpus floors 0-9, the cluttered 60 x 40 m floors):
//!   every tick of a session whose device holds random free poses of the floor, each the least
//!   of 3 identical runs (another process's preemption is not the tick's), the ticks that
//!   worked on a plan apart.
#![allow(clippy::unwrap_used, missing_docs, clippy::print_stdout)]

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;
use tandem_model::{BuildOptions, EnvironmentModel, Pose, Scene, SeededRng};
use tandem_session::{
    OperatorScript, SessionConfig, SessionStack, SimulatedOperator, TickInput, TickOutput,
};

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
            // The least of 3 identical runs, tick by tick: another process's preemption is
            // not the tick's.
            let (_, mut p, b) = trial(&m, object, &s, seed);
            for _ in 0..2 {
                let (_, again, _) = trial(&m, object, &s, seed);
                p.iter_mut().zip(again).for_each(|(a, b)| *a = a.min(b));
            }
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
        "{:<20} {n:>8} {:>9.1} {:>9.1}   (tick with re-plan: initial and intent re-plans, 60 trials, least of 3 runs)",
        "re-plan",
        pct(&mut plans, 0.5),
        pct(&mut plans, 0.99)
    );
    floors();
}

/// Ticks of one hold, 0.4 s: longer than the re-plan cooldown.
const HOLD_TICKS: usize = 400;

/// The generated floors: per floor a 6 s session (15 holds of random free poses, the first
/// the object's start), timed per tick as the least of 3 identical runs.
fn floors() {
    use tandem_model::scene_generator::{GeneratorConfig, generate};
    let mut cfgs: Vec<GeneratorConfig> = (0..10).map(GeneratorConfig::office).collect();
    cfgs.extend((0..3).map(GeneratorConfig::office_floor));
    println!(
        "\ngenerated floors: a device holding 15 random free poses 0.4 s each (µs per tick, least of 3 runs)"
    );
    println!(
        "{:<24} {:>6} {:>6} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "floor", "plans", "slices", "plan p50", "plan p99", "plan max", "other p99", "other max"
    );
    let (mut all_plan, mut all_other) = (Vec::new(), Vec::new());
    for cfg in cfgs {
        let g = generate(&cfg);
        let Ok(m) = EnvironmentModel::build(g.parse().unwrap(), &BuildOptions::default()) else {
            println!("{:<24} model build failed", g.name);
            continue;
        };
        let m = Arc::new(m);
        let holds = holds(&m, 15, &mut SeededRng::new(cfg.seed));
        let mut best: Vec<f64> = Vec::new();
        let mut planned = Vec::new();
        let mut counters = Default::default();
        for _ in 0..3 {
            let (times, p, c) = hold_session(&m, &holds);
            if best.is_empty() {
                best = times;
            } else {
                best.iter_mut().zip(times).for_each(|(b, t)| *b = b.min(t));
            }
            (planned, counters) = (p, c);
        }
        let (mut plan, mut other): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
        for (t, p) in best.iter().zip(&planned) {
            if *p { plan.push(*t) } else { other.push(*t) }
        }
        all_plan.extend_from_slice(&plan);
        all_other.extend_from_slice(&other);
        let c: tandem_session::SessionCounters = counters;
        println!(
            "{:<24} {:>6} {:>6} {:>9.1} {:>9.1} {:>9.1} {:>9.2} {:>9.1}",
            g.name,
            c.plans,
            c.plan_slices,
            pct(&mut plan, 0.5),
            pct(&mut plan, 0.99),
            pct(&mut plan, 1.0),
            pct(&mut other, 0.99),
            pct(&mut other, 1.0)
        );
    }
    let (np, no) = (all_plan.len(), all_other.len());
    println!(
        "all floors: {np} ticks that planned p50 {:.1} p99 {:.1} max {:.1} µs; {no} others p99 {:.2} µs",
        pct(&mut all_plan, 0.5),
        pct(&mut all_plan, 0.99),
        pct(&mut all_plan, 1.0),
        pct(&mut all_other, 0.99)
    );
}

/// `n` poses: the first object's start, then free poses of random places (its orientation).
fn holds(m: &EnvironmentModel, n: usize, rng: &mut SeededRng) -> Vec<nalgebra::Isometry3<f64>> {
    let o = &m.scene.objects[0];
    let cfg = tandem_planner::PlannerConfig::default();
    let checker = tandem_planner::CollisionChecker::new(m, &o.shape, 0.0, &cfg.rrt);
    let mut out = vec![o.start];
    while out.len() < n {
        let r = m.places[rng.index(m.places.len())].region;
        let p = nalgebra::Vector3::new(
            rng.range(r.min[0], r.max[0]),
            rng.range(r.min[1], r.max[1]),
            rng.range(r.min[2], r.max[2]),
        );
        let q = nalgebra::Isometry3::from_parts(p.into(), o.start.rotation);
        if checker.valid(&q) {
            out.push(q);
        }
    }
    out
}

/// Runs the hold session: per tick its time (µs) and whether it worked on a plan.
fn hold_session(
    m: &Arc<EnvironmentModel>,
    holds: &[nalgebra::Isometry3<f64>],
) -> (Vec<f64>, Vec<bool>, tandem_session::SessionCounters) {
    let object = &m.scene.objects[0].name;
    let mut stack = SessionStack::new(Arc::clone(m), object, SessionConfig::default(), 1).unwrap();
    let mut out = TickOutput::default();
    let (mut times, mut planned) = (Vec::new(), Vec::new());
    for k in 0..holds.len() * HOLD_TICKS {
        let input = TickInput {
            tick: k as u64,
            time: k as f64 * 1e-3,
            pose: Pose::from_isometry(&holds[k / HOLD_TICKS]).into(),
            velocity: None,
            user_force: None,
            buttons: 0,
        };
        let slices = stack.counters().plan_slices;
        let t = Instant::now();
        stack.tick(&input, &mut out);
        times.push(t.elapsed().as_secs_f64() * 1e6);
        planned.push(stack.counters().plan_slices != slices);
    }
    (times, planned, stack.counters())
}
