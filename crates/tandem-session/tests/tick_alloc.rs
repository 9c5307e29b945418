//! ARCHITECTURE.md's invariant "the 1 kHz tick does not allocate once the stack is built; only
//! a tick that works on a plan allocates", enforced: every tick of trials in the paper's scenes is counted by a
//! counting global allocator (`allocation-counter`, per thread), and a tick that made no plan
//! must allocate nothing.
#![allow(clippy::unwrap_used, missing_docs)]

use std::path::PathBuf;
use std::sync::Arc;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_session::{OperatorScript, SessionConfig, SessionStack, SimulatedOperator, TickOutput};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn model(name: &str) -> Arc<EnvironmentModel> {
    let path = repo().join(format!("experiments/scenes/{name}.toml"));
    let scene = Scene::parse_str(name, &std::fs::read_to_string(path).unwrap()).unwrap();
    Arc::new(EnvironmentModel::build(scene, &BuildOptions::default()).unwrap())
}

fn script(name: &str) -> OperatorScript {
    let path = repo().join(format!("experiments/scripts/{name}"));
    OperatorScript::parse(name, &std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Ticks `n` times; returns (ticks without a plan, those that allocated, first offenders).
fn count(scene: &str, object: &str, sc: &OperatorScript, n: usize) -> (usize, usize, Vec<String>) {
    let m = model(scene);
    let cfg = SessionConfig::default();
    let mut stack = SessionStack::new(Arc::clone(&m), object, cfg.clone(), 7).unwrap();
    let mut op =
        SimulatedOperator::new(&m, object, sc, 7, cfg.rate_hz, cfg.planner.force_limit).unwrap();
    let mut out = TickOutput::default();
    let mut input = op.first_input();
    let (mut steady, mut allocating, mut first) = (0, 0, Vec::new());
    for k in 0..n {
        let slices = stack.counters().plan_slices;
        let info = allocation_counter::measure(|| stack.tick(&input, &mut out));
        // A tick that worked on a plan (a slice of it, or all of it) may allocate.
        let planned = stack.counters().plan_slices != slices || out.topological_plan.is_some();
        if !planned {
            steady += 1;
            if info.count_total > 0 {
                allocating += 1;
                if first.len() < 5 {
                    first.push(format!(
                        "tick {k} (t = {:.3} s): {} allocations, {} bytes",
                        out.time, info.count_total, info.bytes_total
                    ));
                }
            }
        }
        input = op.next_input(&out);
    }
    (steady, allocating, first)
}

#[test]
fn a_tick_that_makes_no_plan_allocates_nothing() {
    let cases = [
        ("env1", "cube", "env1-fig11a-narrow-passage.toml"),
        ("env1", "cube", "env1-fig11b-third-step.toml"),
        ("shapes", "triangle", "shapes-fig15a-pentagonal-hole.toml"),
    ];
    for (scene, object, file) in cases {
        let sc = script(file);
        let (steady, allocating, first) = count(scene, object, &sc, 6_000);
        assert!(steady > 5_000, "{scene}: {steady} steady ticks");
        assert_eq!(
            allocating, 0,
            "{scene}: {allocating} of {steady} ticks without a plan allocated: {first:?}"
        );
    }
}
