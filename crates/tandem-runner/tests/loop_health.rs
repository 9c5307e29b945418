//! The loop timing of a live run (`/session/loop`) and `tandem doctor`'s diagnosis of it: a
//! paced session whose loop is starved (a sink that sleeps 100 ms every 200 ticks) is flagged,
//! the same session unstarved passes; the timing stays out of the outputs (replays are still
//! bit-identical).
#![allow(clippy::unwrap_used, missing_docs)]

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_recording::{BuildStamp, SessionReader};
use tandem_replay::{DoctorReport, Thresholds, diagnose};
use tandem_runner::{DeviceSpec, RunSpec, SessionRun};
use tandem_session::{BoxError, TickSink};
use tandem_session::{OperatorScript, SessionConfig, SessionCounters, TickInput, TickOutput};

fn spec(record: PathBuf, realtime: bool) -> RunSpec {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../experiments/scenes/env1.toml");
    let scene = Scene::parse_str("env1.toml", &std::fs::read_to_string(path).unwrap()).unwrap();
    let model = Arc::new(EnvironmentModel::build(scene.clone(), &BuildOptions::default()).unwrap());
    RunSpec {
        scene,
        model,
        object: "cube".into(),
        seed: 3,
        config: SessionConfig::default(),
        device: DeviceSpec::Sim {
            script: OperatorScript::default(),
            realtime,
        },
        duration_s: 1.5,
        record,
        labels: BTreeMap::new(),
        build: BuildStamp {
            tandem_version: "test".into(),
            git_revision: "test".into(),
        },
        status: false,
    }
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("loop-health");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// Sleeps `pause` every `every` ticks: a loop starved by a slow sink.
struct Starve {
    every: u64,
    pause: Duration,
}

impl TickSink for Starve {
    fn on_tick(
        &mut self,
        input: &TickInput,
        _: &TickOutput,
        _: &SessionCounters,
    ) -> Result<ControlFlow<()>, BoxError> {
        if input.tick > 0 && input.tick.is_multiple_of(self.every) {
            std::thread::sleep(self.pause);
        }
        Ok(ControlFlow::Continue(()))
    }
}

/// Thresholds a loaded 2-core machine meets on a clean paced run of the debug build (measured
/// there with two builds running: p99 jitter 4.6–6.5 ms, longest interval 7–92 ms, one
/// interval over 25 ms at worst): up to 3 gaps of 50 ms are allowed; the starved loop has 7
/// stalls of 100 ms.
fn generous() -> Thresholds {
    Thresholds {
        min_rate_hz: Some(800.0),
        max_p99_jitter_ms: Some(50.0),
        max_gap_ms: Some(50.0),
        max_gaps: 3,
        ..Thresholds::default()
    }
}

/// One live run at a time: the paced runs must not share the two cores with each other.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn run(name: &str, realtime: bool, starve: Option<Starve>) -> DoctorReport {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let rec = tmp(name);
    let run = SessionRun::prepare(spec(rec.clone(), realtime)).unwrap();
    let report = match starve {
        Some(mut s) => run.run(&mut [&mut s], &AtomicBool::new(false)),
        None => run.run(&mut [], &AtomicBool::new(false)),
    }
    .unwrap();
    assert_eq!(report.ended_by, tandem_recording::EndReason::Duration);
    let d = diagnose(&rec, &generous()).unwrap();
    println!("{name}:\n{}", d.to_text());
    d
}

fn check(d: &DoctorReport, name: &str) -> &'static str {
    d.checks
        .iter()
        .find(|c| c.name == name)
        .unwrap()
        .status
        .as_str()
}

#[test]
fn a_starved_paced_loop_is_flagged_and_a_clean_one_passes() {
    let starved = run(
        "starved.mcap",
        true,
        Some(Starve {
            every: 200,
            pause: Duration::from_millis(100),
        }),
    );
    let l = starved.loop_timing.as_ref().unwrap();
    assert!(l.paced);
    assert_eq!(l.ticks, starved.ticks, "every tick is timed once");
    // 1.5 s of ticks: stalls before ticks 200, 400, … 1400 (7), each a late tick and a gap.
    assert!(l.late >= 7 && l.gaps >= 7, "{l:?}");
    assert!(l.interval_max_ms >= 100.0, "{l:?}");
    assert!(
        l.max_lag_ms >= 90.0,
        "the loop fell behind real time: {l:?}"
    );
    assert_eq!(check(&starved, "gap"), "fail");
    assert!(!starved.healthy);

    let clean = run("clean.mcap", true, None);
    let l = clean.loop_timing.as_ref().unwrap();
    assert!(l.paced);
    assert!((l.rate_hz - 1000.0).abs() < 30.0, "{l:?}");
    assert!(l.interval_p50_ms > 0.5 && l.interval_p50_ms < 1.5, "{l:?}");
    assert_eq!(l.windows, 2, "one window per second, the last partial");
    assert!(clean.healthy, "{}", clean.to_text());
    assert_eq!(clean.rejected.total, 0);
    assert!(clean.bridge.is_none());

    // The loop timing is no output: the replay of the starved run is bit-identical.
    let replay = tandem_replay::replay_file(&tmp("starved.mcap"), &Default::default()).unwrap();
    assert!(replay.bit_identical, "{}", replay.to_markdown());
}

#[test]
fn an_unpaced_run_is_timed_but_not_judged_on_its_rate() {
    let d = run("unpaced.mcap", false, None);
    let l = d.loop_timing.as_ref().unwrap();
    assert!(!l.paced);
    assert_eq!(l.ticks, 1501);
    for name in ["rate", "jitter", "gap"] {
        assert_eq!(check(&d, name), "skipped", "{name}");
    }
    assert_eq!(check(&d, "rejected"), "pass");
    assert_eq!(check(&d, "complete"), "pass");
    assert!(d.healthy);
    // Two windows: ticks 0..=1000 and 1001..=1500, on the ticks that closed them.
    let mut r = SessionReader::open(tmp("unpaced.mcap")).unwrap();
    let mut at = Vec::new();
    while let Some(t) = r.next_tick().unwrap() {
        for m in t.decode_loop_timing() {
            at.push((t.tick, m.unwrap().ticks));
        }
        assert!(t.messages().all(|(topic, _)| topic != "/session/loop"));
    }
    assert_eq!(at, vec![(1000, 1001), (1500, 500)]);
}

#[test]
fn a_loop_timing_message_with_the_wrong_bins_is_an_error_naming_file_and_tick() {
    use tandem_recording::LoopTiming;
    use tandem_recording::RecorderOptions;
    use tandem_recording::{SessionHeader, SessionRecorder, SessionSetup};
    let s = spec(tmp("bad-bins.mcap"), true);
    let header = SessionHeader::new(&SessionSetup {
        scene: &s.scene,
        object: &s.object,
        seed: s.seed,
        device: "sim",
        config: &s.config,
        script: None,
        labels: &s.labels,
        build: &s.build,
    })
    .unwrap();
    let mut rec = SessionRecorder::create(
        &s.record,
        RecorderOptions::new(),
        &header.info,
        &header.attachments,
    )
    .unwrap();
    rec.record_loop_timing(&LoopTiming {
        tick: 42,
        time: 0.042,
        ticks: 3,
        intervals: vec![1, 2, 3],
        interval_sums_s: Vec::new(),
        max_interval_s: 0.001,
        late: 0,
        wall_s: 0.042,
        lag_s: 0.0,
        max_lag_s: 0.0,
        nominal_period_s: 0.001,
        paced: true,
        round_trip_ms: Vec::new(),
    })
    .unwrap();
    rec.finish(&Default::default()).unwrap();
    let e = diagnose(&s.record, &Thresholds::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad-bins.mcap") && e.contains("tick 42") && e.contains("3 histogram bins"),
        "{e}"
    );
}
