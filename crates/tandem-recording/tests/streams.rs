//! Streams (`tandem_mcap::Stream`): records reach their assembler whole and in the order of
//! the recorder's calls, interleaved with its other writes, whether they wrap around the
//! writer thread's ring or are longer than it; the writer thread writes the bytes the inline
//! mode writes; what an assembler holds back is written at the end, even when the recorder is
//! dropped.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use common::*;
use std::io::Cursor;
use tandem_mcap::{
    Assembler, MessageSink, RING_BYTES, Recorder, RecorderOptions, RecordingError, RecordingReader,
    Stream,
};

/// Writes its records in groups of `group`: one message per group, saying how many records
/// and bytes it holds and a checksum of them, at the log time of its last record.
struct Groups {
    channel: u16,
    group: usize,
    held: Vec<Vec<u8>>,
    last: (u64, u64),
}

/// The message of a group of records (also what the test expects).
fn group_message(records: &[Vec<u8>]) -> String {
    let bytes: usize = records.iter().map(Vec::len).sum();
    let sum = records
        .iter()
        .flatten()
        .fold(0u64, |h, &b| h.wrapping_mul(31).wrapping_add(u64::from(b)));
    format!(
        r#"{{"records":{},"bytes":{bytes},"sum":{sum}}}"#,
        records.len()
    )
}

impl Assembler for Groups {
    fn push(&mut self, record: &[u8], sink: &mut dyn MessageSink) -> Result<(), RecordingError> {
        let tick = u64::from_le_bytes(record[..8].try_into().unwrap());
        self.last = (tick, tick * TICK_NS);
        self.held.push(record.to_vec());
        if self.held.len() == self.group {
            self.flush(sink)?;
        }
        Ok(())
    }

    fn flush(&mut self, sink: &mut dyn MessageSink) -> Result<(), RecordingError> {
        if self.held.is_empty() {
            return Ok(());
        }
        let m = group_message(&self.held);
        self.held.clear();
        sink.write(self.channel, self.last.0, self.last.1, m.as_bytes())
    }
}

/// Registers `/test/groups` on `rec` and adds a stream writing groups of `group` records
/// there.
fn groups_stream<W>(rec: &mut Recorder<W>, group: usize) -> Stream
where
    W: std::io::Write + std::io::Seek + Send + 'static,
{
    let groups = rec
        .register_topic::<serde_json::Value>("/test/groups", "test.Group.v1")
        .unwrap();
    let assembler = Groups {
        channel: groups.channel_id(),
        group,
        held: vec![],
        last: (0, 0),
    };
    rec.add_stream(Box::new(assembler)).unwrap()
}

/// The record of `tick`: the tick, then bytes of a length that varies (a few longer than
/// the ring).
fn record(tick: u64) -> Vec<u8> {
    let len = match tick {
        _ if tick % 500 == 250 => RING_BYTES + 1000,
        _ => ((tick * 7919) as usize) % (RING_BYTES / 256),
    };
    let mut r = tick.to_le_bytes().to_vec();
    r.extend((0..len).map(|i| (i as u64 * 13 + tick) as u8));
    r
}

/// Records `ticks` ticks: a stream record each, a message every 7th tick, a flush of the
/// stream every 100th, metadata half-way; returns the file.
fn streamed(options: RecorderOptions, ticks: u64, finish: bool) -> Vec<u8> {
    let mut rec = Recorder::new(Cursor::new(Vec::new()), options).unwrap();
    let stream = groups_stream(&mut rec, 5);
    let poses = rec
        .register_topic::<DevicePose>("/device/pose", "tandem.DevicePose.v1")
        .unwrap();
    for tick in 0..ticks {
        rec.record(&stream, &record(tick)).unwrap();
        if tick % 7 == 0 {
            rec.write(&poses, tick, tick * TICK_NS, &pose(tick))
                .unwrap();
        }
        if tick % 100 == 99 {
            rec.flush_stream(&stream).unwrap();
        }
        if tick == ticks / 2 {
            rec.metadata("half", Default::default()).unwrap();
        }
    }
    if !finish {
        drop(rec);
        return Vec::new();
    }
    rec.finish().unwrap().into_inner()
}

/// The messages `streamed` must write, in order: (topic, payload).
fn expected(ticks: u64) -> Vec<(String, Vec<u8>)> {
    let mut out = vec![];
    let mut held = vec![];
    let flush = |held: &mut Vec<Vec<u8>>, out: &mut Vec<(String, Vec<u8>)>| {
        if !held.is_empty() {
            out.push(("/test/groups".to_string(), group_message(held).into_bytes()));
            held.clear();
        }
    };
    for tick in 0..ticks {
        held.push(record(tick));
        if held.len() == 5 {
            flush(&mut held, &mut out);
        }
        if tick % 7 == 0 {
            let json = serde_json::to_vec(&pose(tick)).unwrap();
            out.push(("/device/pose".to_string(), json));
        }
        if tick % 100 == 99 {
            flush(&mut held, &mut out);
        }
    }
    flush(&mut held, &mut out);
    out
}

fn messages(bytes: Vec<u8>) -> Vec<(String, Vec<u8>)> {
    let dir = tmp_dir("streams_read");
    let path = dir.join("streamed.mcap");
    std::fs::write(&path, bytes).unwrap();
    RecordingReader::open(&path)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (m.topic.to_string(), m.data.to_vec())
        })
        .collect()
}

#[test]
fn records_keep_their_order_across_the_ring_and_the_queue() {
    let ticks = 2_003;
    // The ring wraps several times; four records are longer than it.
    let total: usize = (0..ticks).map(|t| record(t).len()).sum();
    assert!(total > 7 * RING_BYTES, "{total}");
    let threaded = streamed(RecorderOptions::new(), ticks, true);
    let got = messages(threaded.clone());
    let want = expected(ticks);
    assert_eq!(got.len(), want.len());
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        assert!(g == w, "message {i}: {g:?} instead of {w:?}");
    }
    let inline = streamed(RecorderOptions::new().writer_thread(false), ticks, true);
    assert!(
        threaded == inline,
        "the writer thread writes the inline bytes"
    );
}

#[test]
fn a_dropped_recorder_writes_what_its_stream_holds() {
    for writer_thread in [true, false] {
        let dir = tmp_dir("streams_drop");
        let path = dir.join(format!("dropped_{writer_thread}.mcap"));
        {
            let opts = RecorderOptions::new().writer_thread(writer_thread);
            let mut rec = Recorder::create(&path, opts).unwrap();
            let stream = groups_stream(&mut rec, 5);
            for tick in 0..13u64 {
                rec.record(&stream, &tick.to_le_bytes()).unwrap();
            }
        }
        let got: Vec<String> = RecordingReader::open(&path)
            .unwrap()
            .map(|m| String::from_utf8(m.unwrap().data.to_vec()).unwrap())
            .collect();
        let counts: Vec<&str> = got.iter().map(|m| &m[..13]).collect();
        assert_eq!(
            counts,
            [r#"{"records":5,"#, r#"{"records":5,"#, r#"{"records":3,"#],
            "writer thread {writer_thread}: {got:?}"
        );
    }
}

#[test]
fn a_stream_of_another_recorder_is_refused() {
    let mut a = Recorder::new(Cursor::new(Vec::new()), RecorderOptions::new()).unwrap();
    let mut b = Recorder::new(Cursor::new(Vec::new()), RecorderOptions::new()).unwrap();
    let stream = groups_stream(&mut a, 1);
    let r = b.record(&stream, &[0; 8]);
    assert!(
        matches!(r, Err(RecordingError::NoStream { index: 0, .. })),
        "{r:?}"
    );
}
