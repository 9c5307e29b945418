//! Schema v2: ticks recorded in `/session/ticks` blocks read back bit for bit (NaN inputs,
//! events, plans, a change of the candidate count), the 10 Hz mirror, the writer thread's
//! bytes equal the inline mode's (a session longer than its record ring included), and damaged
//! or cut files read up to the damage without a panic, and the same when read ahead on a
//! thread.
#![allow(clippy::unwrap_used, missing_docs)]
#![allow(
    clippy::disallowed_methods,
    reason = "synthetic ticks: any values do (issue 37)"
)]

mod common;

use std::path::Path;
use tandem_model::BorderId;
use tandem_recording::BLOCK_TICKS;
use tandem_recording::ReadAhead;
use tandem_recording::{
    RecordedTick, SCHEMA_VERSION, SessionInfo, SessionReader, SessionRecorder, topics,
};
use tandem_recording::{RecorderOptions, RecordingError};
use tandem_session::{
    EventKind, EventMsg, IntentCandidate, PlanReason, PoseMsg, TickInput, TickOutput,
    TopologicalPlanMsg,
};
use tandem_session::{OutputChannel, TickDecoder};

const TICKS: u64 = 777;

fn info() -> SessionInfo {
    SessionInfo {
        schema_version: SCHEMA_VERSION,
        tandem_version: "test".into(),
        git_revision: "test".into(),
        scene_name: "none".into(),
        scene_attachment: "scene/none.toml".into(),
        scene_digest: "0".into(),
        object: "cube".into(),
        seed: 1,
        rate_hz: 1000.0,
        device: "sim".into(),
        config: serde_json::Value::Null,
        script: None,
        labels: Default::default(),
    }
}

/// Tick `t`: a wandering pose (NaN at tick 100), three intent candidates then four, an
/// event every 97 ticks and a plan at tick 300.
fn tick(t: u64) -> (TickInput, TickOutput) {
    let time = t as f64 * 1e-3;
    let mut input = TickInput {
        tick: t,
        time,
        pose: PoseMsg {
            position: [time.sin(), 1.0 + 0.1 * time, -0.0],
            orientation: [0.0, 0.0, (0.5 * time).sin(), (0.5 * time).cos()],
        },
        ..Default::default()
    };
    if t == 100 {
        input.pose.position[1] = f64::NAN;
    }
    let mut out = TickOutput {
        tick: t,
        time,
        ..Default::default()
    };
    out.guidance.tick = t;
    out.guidance.time = time;
    out.guidance.force = [time.cos(), 0.5, 1e-9 * time];
    out.authority.tick = t;
    out.authority.time = time;
    out.authority.alpha = 1.0 - 0.1 * time.sin().abs();
    out.intent.tick = t;
    out.intent.time = time;
    let n = if t < 400 { 3 } else { 4 };
    out.intent.candidates = (0..n)
        .map(|k| IntentCandidate {
            border: BorderId(k),
            probability: (time + f64::from(k)).sin().abs(),
        })
        .collect();
    out.obstacles.tick = t;
    out.obstacles.time = time;
    if t.is_multiple_of(97) {
        out.events.push(EventMsg {
            tick: t,
            time,
            event: EventKind::MilestoneReached {
                milestone: t as u32,
                step: 1,
            },
        });
    }
    if t == 300 {
        out.topological_plan = Some(TopologicalPlanMsg {
            tick: t,
            time,
            plan: 1,
            reason: PlanReason::Initial,
            steps: vec![],
            cost: 1.5,
            distance: 2.5,
        });
    }
    (input, out)
}

fn record(path: &Path) {
    record_with(path, RecorderOptions::new());
}

fn record_with(path: &Path, options: RecorderOptions) {
    record_ticks(path, options, TICKS);
}

fn record_ticks(path: &Path, options: RecorderOptions, ticks: u64) {
    let mut rec = SessionRecorder::create(path, options, &info(), &[]).unwrap();
    for t in 0..ticks {
        let (i, o) = tick(t);
        rec.record_tick(&i, &o).unwrap();
    }
    rec.finish(&Default::default()).unwrap();
}

/// The wire messages of a tick as JSON, for a bit-exact comparison.
fn wire(out: &TickOutput) -> Vec<Vec<u8>> {
    out.messages()
        .map(|m| {
            let mut b = Vec::new();
            m.write_json(&mut b).unwrap();
            b
        })
        .collect()
}

/// Reads a recording to its end or first error; the ticks read, and whether it ended on an
/// error.
fn read_all(path: &Path) -> (Vec<(TickInput, TickOutput)>, bool) {
    let Ok(mut r) = SessionReader::open(path) else {
        return (vec![], true);
    };
    let mut dec = TickDecoder::new(None);
    let mut got = vec![];
    loop {
        match r.next_tick() {
            Ok(Some(t)) => {
                let mut out = TickOutput::default();
                if t.decode(&mut dec, &mut out).is_err() {
                    return (got, true);
                }
                got.push((t.input.unwrap(), out));
                assert!(got.len() as u64 <= TICKS, "more ticks than written");
            }
            Ok(None) => return (got, false),
            Err(_) => return (got, true),
        }
    }
}

fn same_input(a: &TickInput, b: &TickInput) -> bool {
    serde_json::to_vec(a).unwrap() == serde_json::to_vec(b).unwrap()
}

#[test]
fn recorded_ticks_read_back_bit_for_bit_from_the_blocks() {
    let d = common::tmp_dir("ticks-roundtrip");
    let path = d.join("s.mcap");
    record(&path);
    let (got, damaged) = read_all(&path);
    assert!(!damaged);
    assert_eq!(got.len() as u64, TICKS);
    for (t, (i, o)) in got.iter().enumerate() {
        let (wi, wo) = tick(t as u64);
        assert!(same_input(i, &wi), "input of tick {t}");
        assert_eq!(wire(o), wire(&wo), "outputs of tick {t}");
    }
    assert!(got[100].0.pose.position[1].is_nan());

    // The mirror: one pose per 100 ms; every event and plan; blocks of at most 50 ticks.
    // Each mirror message is the JSON of its channel's message at its tick.
    let mut r = tandem_mcap::RecordingReader::open(&path).unwrap();
    let mut counts = std::collections::BTreeMap::<String, u64>::new();
    for m in r.by_ref() {
        let m = m.unwrap();
        *counts.entry(m.topic.to_string()).or_default() += 1;
        if &*m.topic == topics::DEVICE_POSE {
            let (i, _) = tick(m.tick().unwrap());
            assert_eq!(m.data, serde_json::to_vec(&i).unwrap());
        } else if let Some(ch) = OutputChannel::from_topic(&m.topic) {
            let (_, o) = tick(m.tick().unwrap());
            let want: Vec<Vec<u8>> = o
                .messages()
                .filter(|x| x.channel() == ch)
                .map(|x| serde_json::to_vec(&x).unwrap())
                .collect();
            assert!(want.contains(&m.data), "{} at tick {:?}", m.topic, m.tick());
        }
    }
    assert_eq!(counts[topics::DEVICE_POSE], TICKS.div_ceil(100));
    assert_eq!(counts[topics::GUIDANCE], TICKS.div_ceil(100));
    assert_eq!(counts[topics::EVENTS], TICKS.div_ceil(97));
    assert_eq!(counts[topics::PLAN_TOPOLOGICAL], 1);
    assert_eq!(
        counts[topics::SESSION_TICKS],
        TICKS.div_ceil(BLOCK_TICKS as u64)
    );
}

/// The blocks are made on the writer thread; the file's bytes are those of the inline mode.
#[test]
fn blocks_made_on_the_writer_thread_give_the_inline_bytes() {
    let d = common::tmp_dir("ticks-thread");
    let (a, b) = (d.join("thread.mcap"), d.join("inline.mcap"));
    record_with(&a, RecorderOptions::new().writer_thread(true));
    record_with(&b, RecorderOptions::new().writer_thread(false));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

/// A session longer than the writer thread's record ring (a record that wraps around its end
/// is made aside and copied in two parts; the others are written in place) gives the inline
/// bytes too, and reads back whole.
#[test]
fn a_session_that_wraps_the_record_ring_gives_the_inline_bytes() {
    let one = tandem_session::tick_block::raw_len_without_blobs(&tick(1).1).unwrap();
    let ticks = (tandem_mcap::RING_BYTES / one * 3 / 2) as u64;
    let d = common::tmp_dir("ticks-wrap");
    let (a, b) = (d.join("thread.mcap"), d.join("inline.mcap"));
    record_ticks(&a, RecorderOptions::new().writer_thread(true), ticks);
    record_ticks(&b, RecorderOptions::new().writer_thread(false), ticks);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let mut r = SessionReader::open(&a).unwrap();
    let (read, error) = sequence(|| r.next_tick());
    assert_eq!((read.len() as u64, error.is_none()), (ticks, true));
}

#[test]
fn cut_or_damaged_v2_files_read_a_prefix_and_never_panic() {
    let d = common::tmp_dir("ticks-damage");
    let path = d.join("s.mcap");
    record(&path);
    let bytes = std::fs::read(&path).unwrap();
    let bad = d.join("bad.mcap");
    let mut rng = common::Rng(42);
    for k in 0..300 {
        let mut b = bytes.clone();
        if k % 2 == 0 {
            b.truncate(rng.below(bytes.len() as u64) as usize);
        } else {
            for _ in 0..1 + rng.below(4) {
                let at = rng.below(b.len() as u64) as usize;
                b[at] ^= 1 << rng.below(8);
            }
        }
        std::fs::write(&bad, &b).unwrap();
        let (got, _) = read_all(&bad);
        if k % 2 == 0 {
            // A cut file holds a prefix of the ticks, exactly.
            for (t, (i, _)) in got.iter().enumerate() {
                assert!(same_input(i, &tick(t as u64).0), "cut {k}: tick {t}");
            }
        }
    }
}

/// Every tick a reader gives, to its end, then the error it ended on.
fn sequence(
    mut next: impl FnMut() -> Result<Option<RecordedTick>, RecordingError>,
) -> (Vec<RecordedTick>, Option<String>) {
    let mut ticks = vec![];
    loop {
        match next() {
            Ok(Some(t)) => ticks.push(t),
            Ok(None) => return (ticks, None),
            Err(e) => return (ticks, Some(e.to_string())),
        }
    }
}

#[test]
fn reading_ahead_gives_the_readers_ticks_and_errors() {
    let d = common::tmp_dir("ticks-read-ahead");
    let path = d.join("s.mcap");
    record(&path);
    let bytes = std::fs::read(&path).unwrap();
    let bad = d.join("bad.mcap");
    let mut rng = common::Rng(7);
    let mut damaged = 0;
    for k in 0..60 {
        let mut b = bytes.clone();
        if k > 0 {
            b.truncate(bytes.len() / 8 + rng.below(bytes.len() as u64 * 7 / 8) as usize);
        }
        std::fs::write(&bad, &b).unwrap();
        let Ok(mut r) = SessionReader::open(&bad) else {
            continue;
        };
        let direct = sequence(|| r.next_tick());
        let mut ahead = ReadAhead::new(SessionReader::open(&bad).unwrap());
        let read_ahead = sequence(|| ahead.next_tick().map(|t| t.map(|b| *b)));
        assert_eq!(direct.0.len(), read_ahead.0.len(), "cut {k}: tick count");
        // Debug, not ==: the recorded NaN inputs are not equal to themselves.
        assert_eq!(
            format!("{direct:?}"),
            format!("{read_ahead:?}"),
            "cut {k}: the same ticks and error"
        );
        damaged += usize::from(direct.1.is_some());
        if k == 0 {
            assert_eq!(direct.0.len() as u64, TICKS, "the whole file");
            assert!(direct.1.is_none());
        }
    }
    assert!(damaged > 10, "cuts that end on an error: {damaged}");
}

/// A recording of many read-ahead batches (more than the read-ahead holds, so that its reader
/// gets ticks and batches back before the end), in a new directory `name`, and its ticks as
/// a reader gives them (as text: the recorded NaN inputs are not equal to themselves).
fn long_recording(name: &str) -> (std::path::PathBuf, Vec<String>) {
    let path = common::tmp_dir(name).join("s.mcap");
    let n = 20 * tandem_recording::READ_AHEAD_BATCH_TICKS as u64 + 7;
    record_ticks(&path, RecorderOptions::new(), n);
    let mut r = SessionReader::open(&path).unwrap();
    let direct: Vec<String> = sequence(|| r.next_tick())
        .0
        .iter()
        .map(|t| format!("{t:?}"))
        .collect();
    assert_eq!(direct.len() as u64, n);
    (path, direct)
}

#[test]
fn ticks_prepared_ahead_and_handed_back_are_the_readers() {
    let (path, direct) = long_recording("ticks-read-ahead-prepared");
    let reader = SessionReader::open(&path).unwrap();
    // Each value is filled in place: a handed-back one keeps its old text until then.
    let mut ahead = ReadAhead::with(reader, |t, slot: &mut (u64, String)| {
        slot.1.clear();
        slot.1.push_str(&format!("{t:?}"));
        slot.0 = t.tick;
        t
    });
    let mut prepared = vec![];
    while let Some(t) = ahead.next_tick().unwrap() {
        prepared.push(t.1.clone());
        assert_eq!(t.0, prepared.len() as u64 - 1, "in tick order");
        // Every other tick handed back, the rest dropped here: both are allowed.
        if t.0 % 2 == 0 {
            ahead.give_back(t);
        }
    }
    assert_eq!(prepared, direct);
}

#[test]
fn ticks_decoded_into_recycled_ones_are_the_fresh_ones() {
    let (path, direct) = long_recording("ticks-recycled");
    // Handed back three ticks late, so that ticks with a plan, an event or more candidates
    // are refilled with ticks that have fewer.
    let mut r = SessionReader::open(&path).unwrap();
    let mut held = std::collections::VecDeque::new();
    let mut recycled = vec![];
    while let Some(t) = r.next_tick().unwrap() {
        recycled.push(format!("{t:?}"));
        held.push_back(t);
        if held.len() > 3 {
            r.recycle(held.pop_front().unwrap());
        }
    }
    assert_eq!(recycled, direct, "the reader, recycling");
    // The read-ahead hands every tick back to its reader.
    let mut ahead = ReadAhead::new(SessionReader::open(&path).unwrap());
    let mut given_back = vec![];
    while let Some(t) = ahead.next_tick().unwrap() {
        given_back.push(format!("{t:?}"));
        ahead.give_back(t);
    }
    assert_eq!(given_back, direct, "the read-ahead, every tick handed back");
}
