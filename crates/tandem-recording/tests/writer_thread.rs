//! The writer thread: same bytes as the inline mode, everything on disk after `flush`, errors of
//! the thread reported (not lost, no hang), a dropped recorder still closes its file.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use common::*;
use std::io::{Cursor, Seek, SeekFrom, Write};
use tandem_mcap::{Recorder, RecorderOptions, RecordingError, RecordingReader, info};

/// Records the same calls as `write_session` into memory, in the given mode.
fn session_bytes(options: RecorderOptions, ticks: u64) -> Vec<u8> {
    let mut rec = Recorder::new(Cursor::new(Vec::new()), options).unwrap();
    let pose_t = rec
        .register_topic::<DevicePose>("/device/pose", "tandem.DevicePose.v1")
        .unwrap();
    let event_t = rec
        .register_topic::<TrialEvent>("/trial/events", "tandem.TrialEvent.v1")
        .unwrap();
    rec.attach("scene.json", "application/json", b"{}", 0)
        .unwrap();
    for tick in 0..ticks {
        let t = tick * TICK_NS;
        rec.write(&pose_t, tick, t, &pose(tick)).unwrap();
        if tick.is_multiple_of(97) {
            rec.write(&event_t, tick, t, &event(tick)).unwrap();
        }
        if tick == ticks / 2 {
            rec.metadata("half", Default::default()).unwrap();
        }
        rec.advance(t).unwrap();
    }
    rec.finish().unwrap().into_inner()
}

#[test]
fn threaded_and_inline_recorders_write_the_same_bytes() {
    for (interval, compression) in [
        (250_000_000, Some(tandem_mcap::Compression::Zstd)),
        (20_000_000, Some(tandem_mcap::Compression::Lz4)),
        (1_000_000, None),
    ] {
        let opts = RecorderOptions::new()
            .chunk_interval_ns(interval)
            .compression(compression);
        let threaded = session_bytes(opts.clone(), 3_000);
        let inline = session_bytes(opts.writer_thread(false), 3_000);
        assert!(threaded.len() > 10_000);
        assert!(
            threaded == inline,
            "interval {interval} ns, {compression:?}: {} vs {} bytes",
            threaded.len(),
            inline.len()
        );
    }
}

#[test]
fn after_flush_the_file_holds_every_message_written_before_it() {
    let dir = tmp_dir("writer_thread_flush");
    let path = dir.join("live.mcap");
    let mut rec = Recorder::create(&path, RecorderOptions::new()).unwrap();
    assert!(
        rec.options().get_writer_thread(),
        "the writer thread is the default"
    );
    let t = rec
        .register_topic::<DevicePose>("/device/pose", "tandem.DevicePose.v1")
        .unwrap();
    for tick in 0..500u64 {
        rec.write(&t, tick, tick * TICK_NS, &pose(tick)).unwrap();
        if tick % 125 == 124 {
            rec.flush().unwrap();
            let copy = dir.join(format!("copy_{tick}.mcap"));
            std::fs::copy(&path, &copy).unwrap();
            let got = RecordingReader::open(&copy)
                .unwrap()
                .take_while(Result::is_ok)
                .count() as u64;
            assert_eq!(got, tick + 1, "after flush at tick {tick}");
        }
    }
    rec.finish().unwrap();
    assert_eq!(info(&path).unwrap().message_count, 500);
}

/// A writer that accepts `budget` bytes, then fails every write.
struct FailingAfter {
    inner: Cursor<Vec<u8>>,
    budget: usize,
}

impl Write for FailingAfter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.inner.get_ref().len() + buf.len() > self.budget {
            return Err(std::io::Error::other("disk full (test)"));
        }
        self.inner.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for FailingAfter {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.inner.seek(pos)
    }
}

#[test]
fn an_error_on_the_writer_thread_is_returned_by_a_later_call() {
    let w = FailingAfter {
        inner: Cursor::new(Vec::new()),
        budget: 20_000,
    };
    let mut rec = Recorder::new(w, RecorderOptions::new().chunk_interval_ns(1_000_000)).unwrap();
    let t = rec
        .register_topic::<DevicePose>("/device/pose", "tandem.DevicePose.v1")
        .unwrap();
    let mut first_err = None;
    for tick in 0..100_000u64 {
        let r = rec
            .write(&t, tick, tick * TICK_NS, &pose(tick))
            .and_then(|()| rec.advance(tick * TICK_NS));
        if let Err(e) = r {
            first_err = Some((tick, e));
            break;
        }
    }
    let (tick, e) = first_err.expect("the failing disk is reported");
    assert!(tick > 10, "some ticks fit in 20 kB ({tick})");
    assert!(
        matches!(&e, RecordingError::Write { what, .. } if what.contains("ns")),
        "the first error is the writer's, naming what it wrote: {e}"
    );
    let mut chain = e.to_string();
    let mut source = std::error::Error::source(&e);
    while let Some(s) = source {
        chain.push_str(&format!(": {s}"));
        source = s.source();
    }
    assert!(chain.contains("disk full (test)"), "{chain}");
    // Later calls say the writer has stopped; none hangs or panics.
    let again = rec.write(&t, tick + 1, (tick + 1) * TICK_NS, &pose(tick));
    assert!(
        matches!(again, Err(RecordingError::WriterStopped { .. })),
        "{again:?}"
    );
    assert!(rec.finish().is_err());
}

#[test]
fn a_recorder_dropped_without_finish_still_closes_its_file() {
    let dir = tmp_dir("writer_thread_drop");
    let path = dir.join("dropped.mcap");
    {
        let mut rec = Recorder::create(&path, RecorderOptions::new()).unwrap();
        let t = rec
            .register_topic::<DevicePose>("/device/pose", "tandem.DevicePose.v1")
            .unwrap();
        for tick in 0..2_000u64 {
            rec.write(&t, tick, tick * TICK_NS, &pose(tick)).unwrap();
        }
    }
    let i = info(&path).unwrap();
    assert!(i.closed_cleanly);
    assert_eq!(i.message_count, 2_000);
}
