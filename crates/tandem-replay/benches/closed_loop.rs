//! Closed-loop counterfactual speed (issue 36, item 6), a bench command printing figures:
//! `cargo bench -p tandem-replay --bench closed_loop [-- --minutes M] [--keep]`.
//!
//! Records an M-minute (default 10) 1 kHz trial in environment 1 of a hand that is not
//! Tandem's operator (second order with a 0.1 s lag, slow enough to take about the whole
//! time: a faster hand reaches the goal sooner), then times, in this process,
//! `closed_loop_file` on it: fit plus one closed-loop run as recorded, and fit plus the
//! counterfactual and the fidelity run with a variant (the two runs on two threads). Each
//! figure is the best of three; the machine's core count is printed. The whole process
//! (`tandem replay --closed-loop`) adds only its start-up: measure it with
//! `/usr/bin/time -v target/release/tandem replay --closed-loop <the printed recording>`
//! (`--keep` keeps it; it is removed otherwise).
#![allow(clippy::unwrap_used, missing_docs, clippy::print_stdout)]

mod common;

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_recording::RecorderOptions;
use tandem_recording::SessionRecorder;
use tandem_replay::{ClosedLoopOptions, closed_loop_file};
use tandem_session::{ConfigOverride, OperatorScript, SessionConfig};
use tandem_session::{TrialSpec, run_trial};

const HAND: &str = "[operator]\ncompliance = 1.0\nreaction_delay = 0.08\nspeed = 0.009\n\
noise = 0.01\nmodel = \"second-order\"\nlag = 0.1\n";

fn scene_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../experiments/scenes/env1.toml")
}

/// Records the trial to `path`; returns its ticks.
fn record(path: &Path, minutes: f64) -> u64 {
    let text = std::fs::read_to_string(scene_path()).unwrap();
    let scene = Scene::parse_str("env1.toml", &text).unwrap();
    let model = Arc::new(EnvironmentModel::build(scene.clone(), &BuildOptions::default()).unwrap());
    let config = SessionConfig::default();
    let script = OperatorScript::parse("bench-hand", HAND).unwrap();
    let info = common::bench_info(&scene, &config, &script);
    let attachment = ("scene/env1.toml".to_string(), text.into_bytes());
    let mut rec =
        SessionRecorder::create(path, RecorderOptions::new(), &info, &[attachment]).unwrap();
    let spec = TrialSpec {
        object: "cube".into(),
        config,
        seed: 1,
        script,
        max_duration_s: minutes * 60.0,
        linger_s: 0.0,
    };
    let summary = run_trial(model, &spec, &mut |i, o| {
        rec.record_tick(i, o).unwrap();
        ControlFlow::Continue(())
    })
    .unwrap();
    rec.finish(&Default::default()).unwrap();
    summary.ticks
}

/// Best of three wall times of `closed_loop_file`, s, and the last report's R².
fn time(path: &Path, opts: &ClosedLoopOptions) -> (f64, f64, bool) {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..3 {
        let t = Instant::now();
        let r = closed_loop_file(path, opts).unwrap();
        best = best.min(t.elapsed().as_secs_f64());
        last = Some(r);
    }
    let r = last.unwrap();
    (
        best,
        r.fit.fit.quality.r2_velocity,
        r.counterfactual.summary.goal_reached,
    )
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let minutes = args
        .iter()
        .position(|a| a == "--minutes")
        .and_then(|i| args.get(i + 1))
        .map_or(10.0, |m| m.parse().unwrap());
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    let dir = std::env::temp_dir().join(format!("tandem-bench-closed-loop-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("hand.mcap");
    let t = Instant::now();
    let ticks = record(&path, minutes);
    println!(
        "recorded {ticks} ticks ({:.1} min at 1 kHz) to {} in {:.2} s; {cores} cores",
        ticks as f64 / 60_000.0,
        path.display(),
        t.elapsed().as_secs_f64()
    );
    let (s, r2, goal) = time(&path, &ClosedLoopOptions::default());
    println!("fit + closed-loop replay as recorded: {s:.2} s (fit R² {r2:.3}, goal {goal})");
    let variant = ConfigOverride::new("bench variant", "[authority]\nalpha_min = 0.2\n");
    let opts = ClosedLoopOptions {
        config_override: Some(variant),
        ..ClosedLoopOptions::default()
    };
    let (s, _, goal) = time(&path, &opts);
    println!("fit + counterfactual + fidelity run (a variant): {s:.2} s (goal {goal})");
    if args.iter().any(|a| a == "--keep") {
        println!("kept {}", path.display());
    } else {
        std::fs::remove_dir_all(&dir).ok();
    }
}
