//! Recording and replay benchmarks (a bench command printing figures):
//! `cargo bench -p tandem-replay --bench pipeline [-- --minutes M] [--paced-seconds S]`.
//!
//! * recording overhead per tick on the recording thread (median, p99), paced at 1 kHz for S
//!   seconds (default 30) as a live session, with floors (the block row alone, nothing at
//!   all) and split by what the recorder does on the tick; and unpaced, with the write
//!   throughput;
//! * size of an M-minute 1 kHz session (default 10);
//! * replay speed as a multiple of real time, and peak memory (VmHWM of a child process)
//!   replaying a short recording and one 10× longer.
#![allow(clippy::unwrap_used, missing_docs, clippy::print_stdout)]

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_recording::RecorderOptions;
use tandem_recording::SessionRecorder;
use tandem_session::tick_block;
use tandem_session::{OperatorScript, SessionConfig, SessionStack, SimulatedOperator, TickOutput};

fn model() -> (Arc<EnvironmentModel>, Scene) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../experiments/scenes/env1.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let scene = Scene::parse_str("env1.toml", &text).unwrap();
    (
        Arc::new(EnvironmentModel::build(scene.clone(), &BuildOptions::default()).unwrap()),
        scene,
    )
}

fn pct(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() as f64 - 1.0) * p).round() as usize]
}

/// Records `ticks` ticks of a wandering operator (it never settles: compliance 0.3 and noise)
/// to `path`, as fast as possible or, `paced`, at 1 kHz of wall time as a live session does
/// (the writer thread then keeps up, as it must in a trial); returns per-tick record times (µs)
/// on the recording thread and messages written.
fn record(path: &Path, ticks: u64, paced: bool) -> (Vec<f64>, u64) {
    record_with(path, ticks, paced, Mode::Recorder(RecorderOptions::new()))
}

/// What the timed part of a recorded tick does.
#[derive(Clone)]
enum Mode {
    /// The session recorder with these options.
    Recorder(RecorderOptions),
    /// Only the tick's messages as JSON, into a reused buffer (the floor of a JSON recorder).
    JsonOnly,
    /// Only the tick's block row appended to a reused buffer (the floor of the v2 recorder).
    RowOnly,
    /// Nothing: the floor of the measurement itself (clock reads, the cache after a sleep).
    Nothing,
}

/// [`record`] doing `mode` as the recorded part of each tick.
fn record_with(path: &Path, ticks: u64, paced: bool, mode: Mode) -> (Vec<f64>, u64) {
    let (m, scene) = model();
    let cfg = SessionConfig::default();
    let script = OperatorScript::parse(
        "wander",
        "[operator]\ncompliance = 0.3\nnoise = 0.05\nspeed = 0.4\n",
    )
    .unwrap();
    let info = common::bench_info(&scene, &cfg, &script);
    let mut json = Vec::with_capacity(64 * 1024);
    let options = match &mode {
        Mode::Recorder(o) => Some(o.clone()),
        _ => None,
    };
    let mut rec = options.map(|options| {
        SessionRecorder::create(
            path,
            options,
            &info,
            &[(
                "scene/env1.toml".to_string(),
                scene.source.as_bytes().to_vec(),
            )],
        )
        .unwrap()
    });
    let mut stack = SessionStack::new(Arc::clone(&m), "cube", cfg.clone(), 1).unwrap();
    let mut op =
        SimulatedOperator::new(&m, "cube", &script, 1, cfg.rate_hz, cfg.planner.force_limit)
            .unwrap();
    let mut out = TickOutput::default();
    let mut input = op.first_input();
    let mut times = Vec::with_capacity(ticks as usize);
    let mut messages = 0u64;
    let start = Instant::now();
    for i in 0..ticks {
        if paced {
            let due = start + std::time::Duration::from_micros(i * 1000);
            std::thread::sleep(due.saturating_duration_since(Instant::now()));
        }
        stack.tick(&input, &mut out);
        let t = Instant::now();
        match (&mut rec, &mode) {
            (Some(rec), _) => rec.record_tick(&input, &out).unwrap(),
            (None, Mode::RowOnly) => {
                if i % 50 == 0 {
                    json.clear();
                }
                tick_block::push_raw(&mut json, i, &input, &out).unwrap();
            }
            (None, Mode::JsonOnly) => {
                json.clear();
                serde_json::to_writer(&mut json, &input).unwrap();
                for m in out.messages() {
                    serde_json::to_writer(&mut json, &m).unwrap();
                }
            }
            (None, _) => {}
        }
        times.push(t.elapsed().as_secs_f64() * 1e6);
        messages += 5 + out.events.len() as u64 + u64::from(out.topological_plan.is_some()) * 2;
        input = op.next_input(&out);
    }
    if let Some(rec) = rec {
        rec.finish(&Default::default()).unwrap();
    }
    (times, messages)
}

/// p50 and p99 of the paced ticks (in tick order) by what the recorder makes of them at
/// 1 kHz: ordinary ticks, the first five of each 100 ms (a mirror message each), the last of
/// each 50 (a block). The recording thread does the same on all three (it copies the tick's
/// record into the ring); the writer thread makes the messages.
fn by_class(times: &[f64]) -> String {
    let mut classes: [(&str, Vec<f64>); 3] =
        [("ordinary", vec![]), ("mirror", vec![]), ("block", vec![])];
    for (i, t) in times.iter().enumerate() {
        let c = match i {
            _ if i % 100 < 5 => 1,
            _ if i % 50 == 49 => 2,
            _ => 0,
        };
        classes[c].1.push(*t);
    }
    let parts: Vec<String> = classes
        .iter_mut()
        .map(|(name, v)| format!("{name} p50 {:.2} p99 {:.2}", pct(v, 0.5), pct(v, 0.99)))
        .collect();
    format!("{} µs", parts.join(" · "))
}

/// How steady the tail is: the p99 of each 5 s of paced ticks (a shared machine has noisy
/// spells, when the floor of the measurement rises too) and the share of ticks over 3 µs.
fn by_window(times: &[f64]) -> String {
    let mut p99: Vec<f64> = times
        .chunks(5000)
        .map(|w| pct(&mut w.to_vec(), 0.99))
        .collect();
    let over = times.iter().filter(|t| **t > 3.0).count();
    let share = 100.0 * over as f64 / times.len().max(1) as f64;
    let (min, max) = (pct(&mut p99, 0.0), pct(&mut p99, 1.0));
    let median = pct(&mut p99, 0.5);
    format!(
        "p99 of each 5 s: min {min:.2} median {median:.2} max {max:.2} µs · {share:.1} % of ticks over 3 µs"
    )
}

fn vm_hwm_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "--list") {
        println!("pipeline: bench");
        return;
    }
    // Child mode: replay one file and print the peak memory.
    if let Some(i) = args.iter().position(|a| a == "--replay-child") {
        let path = PathBuf::from(&args[i + 1]);
        let t = Instant::now();
        let rep = tandem_replay::replay_file(&path, &Default::default()).unwrap();
        let s = t.elapsed().as_secs_f64();
        assert!(rep.bit_identical);
        println!("{} {} {}", rep.ticks, s, vm_hwm_kib());
        return;
    }
    let minutes: f64 = args
        .iter()
        .position(|a| a == "--minutes")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(10.0);
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("pipeline-bench");
    std::fs::create_dir_all(&dir).unwrap();

    let long = dir.join("long.mcap");
    let ticks = (minutes * 60_000.0) as u64;
    let paced_s: f64 = args
        .iter()
        .position(|a| a == "--paced-seconds")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(30.0);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("recording thread, {paced_s} s paced at 1 kHz as a live session ({cores} cores):");
    for (mode, opts) in [
        ("writer thread", Mode::Recorder(RecorderOptions::new())),
        (
            "inline (before)",
            Mode::Recorder(RecorderOptions::new().writer_thread(false)),
        ),
        ("JSON only", Mode::JsonOnly),
        ("block row only", Mode::RowOnly),
        ("nothing (floor)", Mode::Nothing),
    ] {
        let n = (paced_s * 1000.0) as u64;
        let (mut paced, _) = record_with(&dir.join("paced.mcap"), n, true, opts);
        let classes = by_class(&paced);
        let windows = by_window(&paced);
        println!(
            "  {mode:<16} overhead per tick: p50 {:.2} µs, p99 {:.2} µs, max {:.1} µs",
            pct(&mut paced, 0.5),
            pct(&mut paced, 0.99),
            pct(&mut paced, 1.0)
        );
        println!("{:>20}{classes}", "");
        println!("{:>20}{windows}", "");
    }
    let t0 = Instant::now();
    let (mut times, messages) = record(&long, ticks, false);
    let wall = t0.elapsed().as_secs_f64();
    let size = std::fs::metadata(&long).unwrap().len();
    let rec_total: f64 = times.iter().sum::<f64>() * 1e-6;
    println!(
        "recording, {minutes} min at 1 kHz as fast as possible ({ticks} ticks, {messages} messages, zstd chunks of 250 ms):"
    );
    println!(
        "  overhead per tick: p50 {:.2} µs, p99 {:.2} µs (unpaced: includes waiting for a full queue)",
        pct(&mut times, 0.5),
        pct(&mut times, 0.99)
    );
    println!(
        "  write throughput: {:.0} messages/s (record time only); session simulated + recorded in {wall:.1} s",
        messages as f64 / rec_total
    );
    println!(
        "  file size: {:.1} MB ({:.0} bytes per tick)",
        size as f64 / 1e6,
        size as f64 / ticks as f64
    );

    let short = dir.join("short.mcap");
    let short_ticks = ticks / 10;
    record(&short, short_ticks, false);
    let exe = std::env::current_exe().unwrap();
    println!("replay (child process each):");
    for (name, path, n) in [("short", &short, short_ticks), ("10x longer", &long, ticks)] {
        let o = std::process::Command::new(&exe)
            .arg("--replay-child")
            .arg(path)
            .output()
            .unwrap();
        let s = String::from_utf8_lossy(&o.stdout);
        let v: Vec<&str> = s.split_whitespace().collect();
        assert!(
            o.status.success() && v.len() == 3,
            "{s}{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let secs: f64 = v[1].parse().unwrap();
        let kib: f64 = v[2].parse().unwrap();
        println!(
            "  {name:<11} {n:>7} ticks ({:.0} s of session): {secs:.2} s = {:.0}x real time, peak memory {:.1} MiB",
            n as f64 / 1000.0,
            n as f64 / 1000.0 / secs,
            kib / 1024.0
        );
    }
    fit_and_closed_loop(&long, ticks);
}

/// The participant fit and the closed-loop replay of the long recording (in process).
fn fit_and_closed_loop(long: &Path, ticks: u64) {
    let t = Instant::now();
    let fit = match tandem_replay::fit_file(long) {
        Ok(fit) => fit,
        // A short run (`--minutes 0.1`) may hold too little of the operator to fit.
        Err(e) => {
            println!("participant fit refused ({e}); closed-loop replay skipped (it needs a fit)");
            return;
        }
    };
    let secs = t.elapsed().as_secs_f64();
    let p = fit.fit.params;
    println!(
        "participant fit: {secs:.2} s for {ticks} ticks (compliance {:.3} of 0.3, speed {:.3} of 0.4, noise {:.4} of 0.05, R² {:.3})",
        p.compliance, p.speed, p.noise, fit.fit.quality.r2_velocity
    );
    let t = Instant::now();
    let cf = tandem_replay::closed_loop_file(long, &Default::default()).unwrap();
    let secs = t.elapsed().as_secs_f64();
    let s = &cf.counterfactual.summary;
    println!(
        "closed-loop replay (fit included): {secs:.2} s for {} ticks ({:.0} s of session) = {:.0}x real time, ended by {}",
        s.ticks,
        s.duration_s,
        s.duration_s / secs,
        cf.ended_by
    );
}
