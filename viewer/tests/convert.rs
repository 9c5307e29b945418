//! The converter emits the documented entity paths and timelines for a golden recording (a
//! short simulated Fig. 11 a trial recorded in-process), handles two sessions and damage.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use std::path::PathBuf;
use tandem_viewer::{Align, ConversionStats, LiveView, Sink, ViewOptions, convert, convert_to_rrd};

fn golden() -> PathBuf {
    let dir = common::tmp_dir("golden");
    let p = dir.join("golden.mcap");
    let ticks = common::record_trial(&p, 2.0, 1);
    assert!(ticks >= 1000, "{ticks}");
    p
}

/// The entity paths every converted trial has (relative to the session root).
const EXPECTED: &[&str] = &[
    "events",
    "legend",
    "series/authority/alpha",
    "series/guidance/force_norm",
    "series/plan/random_configurations",
    "world",
    "world/device/guidance/force",
    "world/device/guidance/torque",
    "world/device/object",
    "world/device/object/marker",
    "world/device/object/mesh",
    "world/device/path",
    "world/device/trail",
    "world/geometry/octree/fixed",
    "world/geometry/octree/free",
    "world/geometry/workspace",
    "world/plan/milestones",
    "world/semantic/cluttered",
    "world/semantic/names",
    "world/semantic/outlines",
    "world/semantic/places",
    "world/topology/border_centres",
    "world/topology/borders",
    "world/topology/distances",
    "world/topology/graph",
    "world/topology/path",
];

fn assert_paths(stats: &ConversionStats, prefix: &str) {
    for e in EXPECTED {
        let p = format!("{prefix}{e}");
        assert!(
            stats.entity_paths.contains(&p),
            "missing {p}; logged: {:#?}",
            stats.entity_paths
        );
    }
    let has = |start: &str| {
        stats
            .entity_paths
            .iter()
            .any(|p| p.starts_with(&format!("{prefix}{start}")))
    };
    assert!(has("world/geometry/obstacles/"), "obstacle meshes");
    assert!(has("series/intent/"), "intent series per candidate border");
    // A moving obstacle (O4 in environment 1) has a mesh under a transformed entity.
    assert!(
        stats
            .entity_paths
            .contains(&format!("{prefix}world/geometry/obstacles/O4/mesh"))
            && stats
                .entity_paths
                .contains(&format!("{prefix}world/geometry/obstacles/O4/edges")),
        "{:#?}",
        stats.entity_paths
    );
}

#[test]
fn golden_recording_entity_paths_and_timelines() {
    let rec = golden();
    let out = rec.with_file_name("golden.rrd");
    let stats = convert_to_rrd(&rec, &out, &ViewOptions::default()).unwrap();
    println!("{}", stats.summary());
    assert!(stats.is_clean(), "{}", stats.summary());
    assert_paths(&stats, "");
    assert_eq!(
        stats
            .timelines
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
        ["tick", "time"]
    );
    let s = &stats.sessions[0];
    assert_eq!(s.scene, "env1");
    assert!(s.plans >= 1 && s.events >= 1, "{s:?}");
    // 2 s at 1 kHz decimated to 50 Hz: about 100 logged ticks.
    assert!(s.ticks_read >= 2000, "{s:?}");
    assert!((95..=105).contains(&s.ticks_logged), "{s:?}");
    assert!(std::fs::metadata(&out).unwrap().len() > 10_000);
    // The view rate is configurable.
    let stats10 = convert_to_rrd(
        &rec,
        &out.with_file_name("golden10.rrd"),
        &ViewOptions {
            view_rate_hz: 10.0,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        (19..=21).contains(&stats10.sessions[0].ticks_logged),
        "{:?}",
        stats10.sessions[0]
    );
    assert!(
        ViewOptions {
            view_rate_hz: 0.0,
            ..Default::default()
        }
        .validate()
        .is_err()
    );
}

#[test]
fn two_trials_share_one_scene_with_a_trail_and_series_each() {
    let dir = common::tmp_dir("two");
    let a = dir.join("a.mcap");
    let b = dir.join("b.mcap");
    common::record_trial(&a, 0.5, 1);
    common::record_trial(&b, 0.5, 2);
    let stats = convert(
        &[a, b],
        &Sink::Save(dir.join("ab.rrd")),
        &ViewOptions::default(),
    )
    .unwrap();
    assert!(stats.is_clean(), "{}", stats.summary());
    assert_eq!(stats.sessions.len(), 2);
    assert_eq!(stats.sessions[0].root, "a");
    assert_eq!(stats.sessions[1].root, "b");
    let has = |p: &str| stats.entity_paths.contains(p);
    // The scene once, at the top; each trial's device, plan and series of its own.
    for p in [
        "world/geometry/workspace",
        "world/semantic/outlines",
        "world/trials/a/device/object",
        "world/trials/b/device/object",
        "world/trials/b/device/trail",
        "world/trials/a/plan/milestones",
        "series/authority/a",
        "series/authority/b",
        "series/guidance/b",
        "events/a",
        "events/b",
    ] {
        assert!(has(p), "missing {p}: {:#?}", stats.entity_paths);
    }
    assert!(
        !stats
            .entity_paths
            .iter()
            .any(|p| p.starts_with("a/") || p.starts_with("b/") || p.starts_with("series/intent")),
        "no per-trial scene, no per-trial intent plot: {:#?}",
        stats.entity_paths
    );
}

#[test]
fn trials_are_labelled_by_study_labels_and_aligned_on_an_event() {
    let dir = common::tmp_dir("study");
    let mut inputs = Vec::new();
    for (i, (p, c)) in [("P01", "guided"), ("P01", "free"), ("P02", "guided")]
        .into_iter()
        .enumerate()
    {
        let f = dir.join(format!("t{i}.mcap"));
        let trial = format!("{}", i + 1);
        common::record_labelled(
            &f,
            2.5,
            i as u64 + 1,
            &[("participant", p), ("condition", c), ("trial", &trial)],
        );
        inputs.push(f);
    }
    let opts = ViewOptions {
        align: Align::FirstBorder,
        ..Default::default()
    };
    let stats = convert(&inputs, &Sink::Save(dir.join("study.rrd")), &opts).unwrap();
    let roots: Vec<&str> = stats.sessions.iter().map(|s| s.root.as_str()).collect();
    assert_eq!(roots, ["P01-guided-1", "P01-free-2", "P02-guided-3"]);
    assert!(
        stats
            .entity_paths
            .contains("world/trials/P02-guided-3/device/trail")
    );
    for (s, f) in stats.sessions.iter().zip(&inputs) {
        // The offset is the session time of the first border entered, read independently.
        let first = first_border_time(f);
        match first {
            Some(t) => {
                assert!(s.notes.is_empty(), "{s:?}");
                assert!(
                    (s.time_offset_s - t).abs() < 1e-12,
                    "{} vs {t}",
                    s.time_offset_s
                );
                assert!(t > 0.0);
            }
            None => {
                assert_eq!(s.time_offset_s, 0.0);
                assert!(s.notes[0].contains("border entry"), "{s:?}");
            }
        }
    }
}

/// The session time of the first `BorderEntered` event of a recording.
fn first_border_time(p: &std::path::Path) -> Option<f64> {
    use tandem_session::OutputChannel;
    use tandem_session::{EventKind, EventMsg};
    let mut r = tandem_recording::SessionReader::open(p).unwrap();
    while let Some(t) = r.next_tick().unwrap() {
        for m in t.topic(OutputChannel::Events.topic()) {
            let e: EventMsg = serde_json::from_slice(m).unwrap();
            if matches!(e.event, EventKind::BorderEntered { .. }) {
                return Some(e.time);
            }
        }
    }
    None
}

#[test]
fn damaged_recording_converts_the_readable_part() {
    let dir = common::tmp_dir("damaged");
    let p = dir.join("full.mcap");
    common::record_trial(&p, 1.0, 1);
    let bytes = std::fs::read(&p).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let stats = convert_to_rrd(&cut, &dir.join("cut.rrd"), &ViewOptions::default()).unwrap();
    let s = &stats.sessions[0];
    assert!(s.ticks_read > 0, "{s:?}");
    assert!(!s.damage.is_empty(), "the damage is reported: {s:?}");
    assert!(stats.entity_paths.contains("world/device/object"));
    // Garbage is refused with an error, not a panic.
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file at all").unwrap();
    assert!(convert_to_rrd(&junk, &dir.join("junk.rrd"), &ViewOptions::default()).is_err());
    assert!(!dir.join("junk.rrd").exists());
    assert!(
        convert(
            &[],
            &Sink::Save(dir.join("none.rrd")),
            &ViewOptions::default()
        )
        .is_err()
    );
}

#[test]
fn live_view_logs_the_same_layers() {
    let dir = common::tmp_dir("live");
    let (_, model) = common::env1();
    let mut live = LiveView::new(
        &Sink::Save(dir.join("live.rrd")),
        &model,
        "cube",
        &ViewOptions::default(),
    )
    .unwrap();
    let script = tandem_session::OperatorScript::parse("fig11a.toml", common::FIG11A).unwrap();
    let spec = tandem_session::TrialSpec {
        object: "cube".into(),
        config: tandem_session::SessionConfig::default(),
        seed: 1,
        script,
        max_duration_s: 0.5,
        linger_s: 0.0,
    };
    tandem_session::run_trial(model.clone(), &spec, &mut |i, o| {
        live.on_tick(i, o);
        std::ops::ControlFlow::Continue(())
    })
    .unwrap();
    let stats = live.finish().unwrap();
    assert!(stats.is_clean(), "{}", stats.summary());
    for e in EXPECTED.iter().filter(|e| **e != "world/device/path") {
        assert!(stats.entity_paths.contains(*e), "missing {e}");
    }
    assert_eq!(stats.timelines.len(), 2);
    assert!(dir.join("live.rrd").exists());
}

/// Ticks neither shown nor carrying a plan or an event are counted without being decoded: the
/// logged ticks are still exactly those the decimation picks from the fully decoded times,
/// and every plan and event of the recording is logged.
#[test]
fn decimation_logs_exactly_the_due_ticks_and_every_plan_and_event() {
    use tandem_recording::SessionReader;
    use tandem_session::TickDecoder;
    use tandem_session::TickOutput;
    // Its own recording: the other tests re-record `golden.mcap` while they run.
    let rec = common::tmp_dir("decimation").join("trial.mcap");
    assert!(common::record_trial(&rec, 2.0, 1) >= 1000);
    for rate in [50.0, 7.0, 333.0] {
        let opts = ViewOptions {
            view_rate_hz: rate,
            ..Default::default()
        };
        let stats = convert_to_rrd(&rec, &rec.with_file_name("trial.rrd"), &opts).unwrap();
        let s = &stats.sessions[0];
        let mut reader = SessionReader::open(&rec).unwrap();
        let (mut decoder, mut out) = (TickDecoder::new(None), TickOutput::default());
        let (mut due, mut next, mut plans, mut events, mut ticks) =
            (0u64, f64::NEG_INFINITY, 0u64, 0u64, 0u64);
        while let Some(t) = reader.next_tick().unwrap() {
            t.decode(&mut decoder, &mut out).unwrap();
            ticks += 1;
            plans += u64::from(out.topological_plan.is_some());
            events += out.events.len() as u64;
            // The documented rule: a tick is shown when 1/rate has passed since the last
            // shown one's slot (slots re-anchor after a gap).
            let dt = 1.0 / rate;
            if out.time + 1e-9 >= next {
                next = if next.is_finite() && out.time - next < dt {
                    next + dt
                } else {
                    out.time + dt
                };
                due += 1;
            }
        }
        assert_eq!(s.ticks_read, ticks, "rate {rate}");
        assert_eq!(s.ticks_logged, due, "rate {rate}");
        assert_eq!((s.plans, s.events), (plans, events), "rate {rate}");
        assert!(plans >= 1 && events >= 1);
    }
}

/// Series values are sent by columns: every value reaches the stream once, in tick order,
/// both those of full columns and the rest sent when the conversion ends.
#[test]
fn series_values_all_reach_the_stream_by_columns() {
    let path = common::tmp_dir("series-columns").join("trial.mcap");
    common::record_trial(&path, 6.0, 1);
    // 1 kHz view rate: more values than one column holds.
    let opts = ViewOptions {
        view_rate_hz: 1000.0,
        ..Default::default()
    };
    let (rec, storage) = rerun::RecordingStreamBuilder::new("series-columns")
        .memory()
        .unwrap();
    let stats = tandem_viewer::convert_into(&rec, &[path], &opts).unwrap();
    rec.flush_blocking().unwrap();
    let logged = stats.sessions[0].ticks_logged;
    assert!(
        logged > 4096,
        "{logged} ticks logged: not more than a column"
    );
    let mut ticks = vec![];
    for m in storage.take() {
        let rerun::log::LogMsg::ArrowMsg(_, arrow) = m else {
            continue;
        };
        let chunk = rerun::log::Chunk::from_arrow_msg(&arrow).unwrap();
        if chunk.is_static() || chunk.entity_path().to_string() != "/series/authority/alpha" {
            continue;
        }
        let name = rerun::time::TimelineName::from(tandem_viewer::TIMELINE_TICK);
        let tick = chunk.timelines().get(&name).unwrap();
        ticks.extend(tick.times_raw().iter().copied());
    }
    assert_eq!(
        ticks.len() as u64,
        logged,
        "one alpha value per logged tick"
    );
    assert!(
        ticks.windows(2).all(|w| w[0] < w[1]),
        "in tick order, once each"
    );
}
