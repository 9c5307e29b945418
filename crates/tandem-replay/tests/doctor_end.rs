//! `tandem doctor` reads the typed `session_end`: how the session ended, the bridge's
//! counters, and a damaged record reported as damage (not a panic, not a silent pass).
#![allow(clippy::unwrap_used, missing_docs)]

use std::collections::BTreeMap;
use std::path::PathBuf;
use tandem_recording::{BridgeCounters, EndReason, RecorderOptions, SessionEnd};
use tandem_recording::{SCHEMA_VERSION, SessionInfo, SessionRecorder};
use tandem_replay::{CheckStatus, Thresholds, diagnose};

/// A recording without ticks closed with `end`.
fn closed_with(name: &str, end: &SessionEnd) -> PathBuf {
    let info = SessionInfo {
        schema_version: SCHEMA_VERSION,
        tandem_version: env!("CARGO_PKG_VERSION").into(),
        git_revision: "test".into(),
        scene_name: "none".into(),
        scene_attachment: "scene/none.toml".into(),
        scene_digest: String::new(),
        object: "cube".into(),
        seed: 1,
        rate_hz: 1000.0,
        device: "udp".into(),
        config: serde_json::json!({}),
        script: None,
        labels: BTreeMap::new(),
    };
    let dir = std::env::temp_dir().join(format!("tandem-doctor-end-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.mcap"));
    let rec = SessionRecorder::create(&path, RecorderOptions::new(), &info, &[]).unwrap();
    rec.finish(end).unwrap();
    path
}

/// The `complete` check of a report.
fn complete(r: &tandem_replay::DoctorReport) -> CheckStatus {
    r.checks
        .iter()
        .find(|c| c.name == "complete")
        .unwrap()
        .status
}

#[test]
fn the_reason_and_the_bridge_are_read_typed() {
    let counters = BTreeMap::from([
        ("accepted".to_string(), 90),
        ("malformed".to_string(), 6),
        ("duplicate".to_string(), 4),
        ("hellos".to_string(), 1),
    ]);
    let end = SessionEnd {
        ended_by: Some(EndReason::DeviceSilent),
        ticks: Some(0),
        bridge: Some(BridgeCounters::from_device(&counters)),
        ..SessionEnd::default()
    };
    let r = diagnose(&closed_with("typed", &end), &Thresholds::default()).unwrap();
    assert_eq!(r.ended_by, Some(EndReason::DeviceSilent));
    let b = r.bridge.as_ref().unwrap();
    assert_eq!((b.received, b.dropped, b.lost), (100, 10, None));
    assert_eq!(b.dropped_by_cause["malformed"], 6);
    assert_eq!(complete(&r), CheckStatus::Pass);
}

#[test]
fn a_damaged_session_end_is_damage() {
    let end = SessionEnd {
        other: BTreeMap::from([("ticks".to_string(), "lots".to_string())]),
        ..SessionEnd::default()
    };
    let r = diagnose(&closed_with("damaged", &end), &Thresholds::default()).unwrap();
    assert_eq!(r.ended_by, None);
    let damage = r.damage.as_deref().unwrap();
    assert!(damage.contains("`ticks`"), "{damage}");
    assert_eq!(complete(&r), CheckStatus::Fail);
}
