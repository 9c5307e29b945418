//! `info()`: counts, rates, time span, attachments, metadata, Display and JSON.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use common::*;
use tandem_mcap::{RecorderOptions, RecordingError, info};

#[test]
fn info_reports_everything() {
    let dir = tmp_dir("info");
    let path = dir.join("session.mcap");
    let w = write_session(&path, 2_001, RecorderOptions::new());
    let i = info(&path).unwrap();
    assert!(i.closed_cleanly);
    assert_eq!(i.profile, "tandem");
    assert!(i.library.starts_with("tandem-recording/"), "{}", i.library);
    assert_eq!(i.file_size, std::fs::metadata(&path).unwrap().len());
    assert_eq!(i.start_ns, Some(0));
    assert_eq!(i.end_ns, Some(2_000 * TICK_NS));
    assert_eq!(i.duration_ns, 2_000 * TICK_NS);
    let total = w.poses.len() + w.statuses.len() + w.events.len();
    assert_eq!(i.message_count, total as u64);
    assert!(i.chunk_count.unwrap() >= 8, "2 s at 250 ms per chunk");

    let names: Vec<&str> = i.topics.iter().map(|t| t.topic.as_str()).collect();
    assert_eq!(names, ["/device/pose", "/planner/status", "/trial/events"]);
    let rates: Vec<f64> = i.topics.iter().map(|t| t.rate_hz.unwrap()).collect();
    for (got, want) in rates.iter().zip([1000.0, 100.0, 10.0]) {
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    }
    assert_eq!(i.topics[0].message_count, w.poses.len() as u64);
    assert_eq!(i.topics[1].schema_name, "tandem.PlannerStatus.v1");
    assert_eq!(i.topics[2].message_encoding, "json");

    assert_eq!(i.attachments.len(), 1);
    assert_eq!(i.attachments[0].name, "scene.json");
    assert_eq!(i.attachments[0].size, w.attachment.len() as u64);
    assert_eq!(i.metadata.len(), 1);
    assert_eq!(i.metadata[0].metadata, w.meta);

    let text = i.to_string();
    println!("{text}");
    for needle in [
        "Closed cleanly: yes",
        "Duration:       2.000000000 s",
        "/device/pose",
        "tandem.DevicePose.v1",
        "1000.00",
        "scene.json",
        "participant=P07",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    let json: serde_json::Value = serde_json::to_value(&i).unwrap();
    assert_eq!(json["topics"][0]["topic"], "/device/pose");
    assert_eq!(json["message_count"], total as u64);
    assert_eq!(json["closed_cleanly"], true);
}

#[test]
fn info_on_damaged_file_says_what_and_that_it_can_be_salvaged() {
    let dir = tmp_dir("info_damaged");
    let path = dir.join("session.mcap");
    write_session(&path, 500, RecorderOptions::new());
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let err = info(&cut).unwrap_err();
    assert!(matches!(err, RecordingError::Damaged { .. }), "{err}");
    let e = err.to_string();
    println!("{e}");
    assert!(
        e.contains("cut.mcap") && e.contains("byte offset") && e.contains("can be salvaged"),
        "{e}"
    );
}

/// A minimal MCAP whose only message is a `/session/info` with `json`.
fn write_info_only(path: &std::path::Path, json: &str) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::Writer::new(file).unwrap();
    let schema = w
        .add_schema("tandem.SessionInfo", "jsonschema", b"{}")
        .unwrap();
    let ch = w
        .add_channel(schema, "/session/info", "json", &Default::default())
        .unwrap();
    let header = mcap::records::MessageHeader {
        channel_id: ch,
        sequence: 0,
        log_time: 0,
        publish_time: 0,
    };
    w.write_to_known_channel(&header, json.as_bytes()).unwrap();
    w.finish().unwrap();
}

#[test]
fn a_session_info_without_or_with_another_schema_version_says_which() {
    let dir = tmp_dir("info-schema");
    let path = dir.join("r.mcap");
    write_info_only(&path, r#"{"tandem_version": "0.1.0"}"#);
    let e = tandem_recording::SessionReader::open(&path)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("no schema_version"), "{e}");
    assert!(!e.contains('?'), "{e}");
    write_info_only(&path, r#"{"schema_version": 99}"#);
    let e = tandem_recording::SessionReader::open(&path)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("schema version 99"), "{e}");
}
