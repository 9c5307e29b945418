//! Round trip: typed messages on three topics plus attachment and metadata.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use std::collections::BTreeMap;

use common::*;
use tandem_mcap::{Compression, Recorder, RecorderOptions, RecordingError, RecordingReader, info};

fn roundtrip_with(compression: Option<Compression>, name: &str) {
    let dir = tmp_dir(name);
    let path = dir.join("session.mcap");
    let ticks = 3_000;
    let w = write_session(
        &path,
        ticks,
        RecorderOptions::new().compression(compression),
    );

    let mut reader = RecordingReader::open(&path).unwrap();
    let (mut poses, mut statuses, mut events) = (vec![], vec![], vec![]);
    let mut last_offset = 0;
    for m in reader.by_ref() {
        let m = m.unwrap();
        assert!(m.offset >= last_offset, "messages must come in file order");
        last_offset = m.offset;
        assert_eq!(m.publish_time_ns, m.log_time_ns);
        let tick = m.tick().unwrap();
        assert_eq!(m.sequence, tick as u32);
        assert_eq!(m.log_time_ns, tick * TICK_NS);
        match &*m.topic {
            "/device/pose" => {
                assert_eq!(&*m.schema_name, "tandem.DevicePose.v1");
                poses.push((m.log_time_ns, m.decode::<DevicePose>().unwrap()));
            }
            "/planner/status" => {
                assert_eq!(&*m.schema_name, "tandem.PlannerStatus.v1");
                statuses.push((m.log_time_ns, m.decode::<PlannerStatus>().unwrap()));
            }
            "/trial/events" => {
                assert_eq!(&*m.schema_name, "tandem.TrialEvent.v1");
                events.push((m.log_time_ns, m.decode::<TrialEvent>().unwrap()));
            }
            other => panic!("unexpected topic {other}"),
        }
    }
    assert!(reader.closed_cleanly());
    assert_eq!(poses, w.poses);
    assert_eq!(statuses, w.statuses);
    assert_eq!(events, w.events);
    assert_eq!(
        reader.messages_read(),
        (poses.len() + statuses.len() + events.len()) as u64
    );
    assert_eq!(reader.last_log_time_ns(), Some((ticks - 1) * TICK_NS));
    assert_eq!(reader.profile(), Some("tandem"));
    assert!(reader.library().unwrap().starts_with("tandem-recording/"));

    let atts = reader.attachments();
    assert_eq!(atts.len(), 1);
    assert_eq!(atts[0].name, "scene.json");
    assert_eq!(atts[0].media_type, "application/json");
    assert_eq!(atts[0].data, w.attachment);
    assert_eq!(atts[0].size, w.attachment.len() as u64);
    let md = reader.metadata();
    assert_eq!(md.len(), 1);
    assert_eq!(md[0].name, "trial");
    assert_eq!(md[0].metadata, w.meta);

    let channels = reader.channels();
    let topics: Vec<&str> = channels.iter().map(|c| &*c.topic).collect();
    assert_eq!(topics, ["/device/pose", "/planner/status", "/trial/events"]);
    for c in &channels {
        assert_eq!(c.message_encoding, "json");
        assert_eq!(c.schema_encoding, "jsonschema");
        let schema: serde_json::Value = serde_json::from_slice(&c.schema).unwrap();
        assert!(
            schema.get("properties").unwrap().get("tick").is_some(),
            "{schema}"
        );
    }

    let i = info(&path).unwrap();
    assert!(i.closed_cleanly);
    assert_eq!(i.message_count, reader.messages_read());
}

#[test]
fn roundtrip_zstd() {
    roundtrip_with(Some(Compression::Zstd), "rt_zstd");
}

#[test]
fn roundtrip_lz4() {
    roundtrip_with(Some(Compression::Lz4), "rt_lz4");
}

#[test]
fn roundtrip_uncompressed() {
    roundtrip_with(None, "rt_none");
}

#[test]
fn in_memory_writer_roundtrip() {
    let dir = tmp_dir("in_memory");
    let mut rec = Recorder::new(std::io::Cursor::new(Vec::new()), RecorderOptions::new()).unwrap();
    let t = rec
        .register_topic::<TrialEvent>("/e", "tandem.TrialEvent.v1")
        .unwrap();
    for tick in 0..10 {
        rec.write(&t, tick, tick * 10, &event(tick)).unwrap();
    }
    assert_eq!(rec.messages_written(), 10);
    let bytes = rec.finish().unwrap().into_inner();
    let path = dir.join("mem.mcap");
    std::fs::write(&path, bytes).unwrap();
    let got: Vec<TrialEvent> = RecordingReader::open(&path)
        .unwrap()
        .map(|m| m.unwrap().decode().unwrap())
        .collect();
    assert_eq!(got, (0..10).map(event).collect::<Vec<_>>());
}

#[test]
fn options_are_validated() {
    let dir = tmp_dir("options");
    for bad in [0, 1_000_000_001, u64::MAX] {
        let err = Recorder::create(
            dir.join("x.mcap"),
            RecorderOptions::new().chunk_interval_ns(bad),
        )
        .err()
        .unwrap();
        assert!(matches!(err, RecordingError::InvalidOptions(_)), "{err}");
    }
    assert!(
        Recorder::create(
            dir.join("ok.mcap"),
            RecorderOptions::new().chunk_interval_ns(1_000_000_000)
        )
        .is_ok()
    );
    let o = RecorderOptions::new();
    assert_eq!(o.get_chunk_interval_ns(), 250_000_000);
    assert_eq!(o.get_profile(), "tandem");
    assert_eq!(o.get_compression(), Some(Compression::Zstd));
}

#[test]
fn topic_registration_rules() {
    let dir = tmp_dir("topics");
    let mut rec = Recorder::create(dir.join("t.mcap"), RecorderOptions::new()).unwrap();
    let a = rec
        .register_topic::<DevicePose>("/pose", "tandem.DevicePose.v1")
        .unwrap();
    let b = rec
        .register_topic::<DevicePose>("/pose", "tandem.DevicePose.v1")
        .unwrap();
    assert_eq!(a.channel_id(), b.channel_id());
    let err = rec
        .register_topic::<TrialEvent>("/pose", "tandem.TrialEvent.v1")
        .unwrap_err();
    assert!(err.to_string().contains("/pose"), "{err}");

    let mut other = Recorder::create(dir.join("o.mcap"), RecorderOptions::new()).unwrap();
    let err = other.write(&a, 0, 0, &pose(0)).unwrap_err();
    assert!(matches!(err, RecordingError::ForeignHandle { .. }), "{err}");
    rec.finish().unwrap();
    other.finish().unwrap();
}

#[test]
fn decode_error_names_topic() {
    let dir = tmp_dir("decode_err");
    let path = dir.join("d.mcap");
    let mut rec = Recorder::create(&path, RecorderOptions::new()).unwrap();
    let t = rec
        .register_topic::<TrialEvent>("/trial/events", "tandem.TrialEvent.v1")
        .unwrap();
    rec.write(&t, 5, 5_000, &event(5)).unwrap();
    rec.finish().unwrap();
    let m = RecordingReader::open(&path)
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    let err = m.decode::<DevicePose>().unwrap_err();
    let s = err.to_string();
    assert!(s.contains("/trial/events") && s.contains("5000"), "{s}");
}

#[test]
fn sequence_wraps_but_tick_is_exact() {
    let dir = tmp_dir("wrap");
    let path = dir.join("w.mcap");
    let mut rec = Recorder::create(&path, RecorderOptions::new()).unwrap();
    let t = rec
        .register_topic::<TrialEvent>("/e", "tandem.TrialEvent.v1")
        .unwrap();
    let big = (1u64 << 32) + 7;
    rec.write(&t, big, 1, &event(big)).unwrap();
    rec.finish().unwrap();
    let m = RecordingReader::open(&path)
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    assert_eq!(m.sequence, 7);
    assert_eq!(m.tick(), Some(big));
}

#[test]
fn empty_recording_is_valid() {
    let dir = tmp_dir("empty_rec");
    let path = dir.join("e.mcap");
    let rec = Recorder::create(&path, RecorderOptions::new()).unwrap();
    rec.finish().unwrap();
    let mut r = RecordingReader::open(&path).unwrap();
    assert!(r.next().is_none());
    assert!(r.closed_cleanly());
    let i = info(&path).unwrap();
    assert_eq!(i.message_count, 0);
    assert!(i.topics.is_empty());
    let _ = BTreeMap::<String, String>::new();
}

#[test]
fn attachments_and_metadata_by_summary_index() {
    use tandem_mcap::read_attachments_and_metadata;
    let dir = tmp_dir("by_index");
    let path = dir.join("s.mcap");
    let mut rec = Recorder::create(&path, RecorderOptions::new()).unwrap();
    let t = rec
        .register_topic::<TrialEvent>("/e", "tandem.TrialEvent.v1")
        .unwrap();
    rec.attach("first.bin", "application/octet-stream", &[1, 2, 3], 0)
        .unwrap();
    for tick in 0..2_000 {
        rec.write(&t, tick, tick * TICK_NS, &event(tick)).unwrap();
    }
    let mut md = BTreeMap::new();
    md.insert("result".to_string(), "success".to_string());
    rec.metadata("outcome", md.clone()).unwrap();
    let big: Vec<u8> = (0..100_000u32).map(|i| (i % 251) as u8).collect();
    rec.attach(
        "final_scene.json",
        "application/json",
        &big,
        2_000 * TICK_NS,
    )
    .unwrap();
    rec.finish().unwrap();

    let (atts, metas) = read_attachments_and_metadata(&path).unwrap();
    assert_eq!(atts.len(), 2);
    assert_eq!(atts[0].name, "first.bin");
    assert_eq!(atts[0].data, [1, 2, 3]);
    assert_eq!(atts[1].name, "final_scene.json");
    assert_eq!(atts[1].data, big);
    assert_eq!(atts[1].log_time_ns, 2_000 * TICK_NS);
    assert_eq!(metas.len(), 1);
    assert_eq!(metas[0].metadata, md);

    // Same answer as the streaming pass.
    let mut r = RecordingReader::open(&path).unwrap();
    r.read_to_end().unwrap();
    assert_eq!(r.attachments(), &atts[..]);
    assert_eq!(r.metadata(), &metas[..]);

    // A file without a summary falls back to streaming, which reports the damage.
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() - 100]).unwrap();
    let e = read_attachments_and_metadata(&cut).unwrap_err();
    assert!(e.is_damage(), "{e}");

    // A corrupted summary is detected by its CRC.
    let mut flipped = bytes.clone();
    let n = flipped.len();
    flipped[n - 60] ^= 0x10;
    let bad = dir.join("bad_summary.mcap");
    std::fs::write(&bad, &flipped).unwrap();
    let e = read_attachments_and_metadata(&bad).unwrap_err().to_string();
    assert!(e.contains("bad_summary.mcap") && e.contains("CRC"), "{e}");
}
