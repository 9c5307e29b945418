//! The chunk-interval crash-safety contract, checked on the bytes actually on disk while the
//! recorder is still open (a copy of the partial file stands in for a SIGKILLed process). The
//! SIGKILL of a real session, with the writer thread, is `tandem-cli/tests/crash.rs`.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use common::*;
use tandem_mcap::{Recorder, RecorderOptions, RecordingError, RecordingReader, info, recover};

/// The inline mode: the file is up to date when each call returns, so a copy taken between
/// calls is what a SIGKILL at that point leaves. The writer thread writes the same bytes
/// (`writer_thread.rs`), later by at most what is queued.
fn inline() -> RecorderOptions {
    RecorderOptions::new().writer_thread(false)
}

/// Reads a crashed copy: returns the (log_time, tick) of every message before the damage and the
/// final error.
fn read_partial(path: &std::path::Path) -> (Vec<(u64, u64)>, Option<RecordingError>) {
    let mut got = vec![];
    let mut err = None;
    for m in RecordingReader::open(path).unwrap() {
        match m {
            Ok(m) => got.push((m.log_time_ns, m.tick().unwrap())),
            Err(e) => {
                err = Some(e);
                break;
            }
        }
    }
    (got, err)
}

fn check_interval(interval_ns: u64, name: &str) {
    let dir = tmp_dir(name);
    let path = dir.join("live.mcap");
    let mut rec = Recorder::create(&path, inline().chunk_interval_ns(interval_ns)).unwrap();
    let pose_t = rec
        .register_topic::<DevicePose>("/device/pose", "tandem.DevicePose.v1")
        .unwrap();
    let status_t = rec
        .register_topic::<PlannerStatus>("/planner/status", "tandem.PlannerStatus.v1")
        .unwrap();
    let mut written: Vec<(u64, u64)> = vec![];
    let mut snapshots = 0;
    for tick in 0..2_500u64 {
        let t = tick * TICK_NS;
        rec.write(&pose_t, tick, t, &pose(tick)).unwrap();
        written.push((t, tick));
        if tick.is_multiple_of(7) {
            rec.write(&status_t, tick, t, &status(tick)).unwrap();
            written.push((t, tick));
        }
        rec.advance(t).unwrap();
        if tick.is_multiple_of(173) || tick == 2_499 {
            // "Crash" now: take whatever is in the file on disk.
            let crashed = dir.join(format!("crash_{tick}.mcap"));
            std::fs::copy(&path, &crashed).unwrap();
            let (got, err) = read_partial(&crashed);
            let err = err.expect("a crashed file is not closed cleanly");
            let msg = err.to_string();
            assert!(msg.contains("not closed cleanly"), "tick {tick}: {msg}");
            assert!(msg.contains("crash_"), "error names the file: {msg}");
            // What survived is a prefix of what was written...
            assert_eq!(&written[..got.len()], &got[..], "tick {tick}");
            // ...holding every message older than one interval.
            let must_have = written
                .iter()
                .filter(|(lt, _)| *lt + interval_ns <= t)
                .count();
            assert!(
                got.len() >= must_have,
                "tick {tick}: only {} of the {must_have} messages older than {interval_ns} ns are on disk",
                got.len()
            );
            // And not much more than that is lost: the open chunk spans < one interval.
            let at_risk = written.len() - got.len();
            let within_interval = written
                .iter()
                .filter(|(lt, _)| *lt + interval_ns > t)
                .count();
            assert!(at_risk <= within_interval, "tick {tick}");

            // recover() turns it into a clean file holding exactly those messages.
            let fixed = dir.join(format!("fixed_{tick}.mcap"));
            let report = recover(&crashed, &fixed).unwrap();
            assert!(!report.closed_cleanly_before);
            assert_eq!(report.messages_kept, got.len() as u64);
            assert!(report.damage.unwrap().contains("not closed cleanly"));
            let i = info(&fixed).unwrap();
            assert!(i.closed_cleanly);
            assert_eq!(i.message_count, got.len() as u64);
            snapshots += 1;
        }
    }
    rec.finish().unwrap();
    assert!(snapshots > 10);
    assert_eq!(info(&path).unwrap().message_count, written.len() as u64);
}

#[test]
fn default_interval_is_honoured_on_disk() {
    check_interval(250_000_000, "crash_250ms");
}

#[test]
fn short_interval_is_honoured_on_disk() {
    check_interval(20_000_000, "crash_20ms");
}

#[test]
fn max_interval_is_honoured_on_disk() {
    check_interval(1_000_000_000, "crash_1s");
}

#[test]
fn advance_closes_chunk_without_new_messages() {
    let dir = tmp_dir("crash_advance");
    let path = dir.join("live.mcap");
    let mut rec = Recorder::create(&path, inline()).unwrap();
    let t = rec
        .register_topic::<TrialEvent>("/trial/events", "tandem.TrialEvent.v1")
        .unwrap();
    rec.write(&t, 0, 0, &event(0)).unwrap();
    rec.advance(249_999_999).unwrap();
    let copy = dir.join("before.mcap");
    std::fs::copy(&path, &copy).unwrap();
    assert_eq!(
        read_partial(&copy).0.len(),
        0,
        "chunk still open before the interval"
    );
    rec.advance(250_000_000).unwrap();
    std::fs::copy(&path, &copy).unwrap();
    assert_eq!(
        read_partial(&copy).0,
        vec![(0, 0)],
        "chunk closed once the interval passed"
    );
    rec.finish().unwrap();
}

#[test]
fn attachments_and_metadata_are_flushed_at_once() {
    let dir = tmp_dir("crash_attach");
    let path = dir.join("live.mcap");
    // The default mode: attach and metadata wait for the writer thread.
    let mut rec = Recorder::create(&path, RecorderOptions::new()).unwrap();
    rec.attach("scene.json", "application/json", b"{}", 0)
        .unwrap();
    rec.metadata("trial", [("k".to_string(), "v".to_string())].into())
        .unwrap();
    let copy = dir.join("copy.mcap");
    std::fs::copy(&path, &copy).unwrap();
    let mut r = RecordingReader::open(&copy).unwrap();
    assert!(r.read_to_end().is_err());
    assert_eq!(r.attachments().len(), 1);
    assert_eq!(r.metadata().len(), 1);
    let out = dir.join("fixed.mcap");
    let rep = recover(&copy, &out).unwrap();
    assert_eq!((rep.attachments_kept, rep.metadata_kept), (1, 1));
    rec.finish().unwrap();
}
