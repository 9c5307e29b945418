//! `study.json` as earlier versions wrote it: typed on reading (`ended_by` is a
//! [`TrialEnd`]) and written back to the same bytes.
//!
//! `data/manifest-v1.json` is a manifest written by `tandem study run` before `ended_by` was
//! typed, with an unknown end reason and a device failure put in its trials, and set-aside
//! records added in the writer's layout (a trial that failed to run, a crashed one, a device
//! failure).

#![allow(clippy::unwrap_used)]

use std::path::PathBuf;
use tandem_recording::EndReason;
use tandem_study::{Manifest, RecordingStatus, TrialEnd, study_recordings};

const OLD: &str = include_str!("data/manifest-v1.json");

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tandem-manifest-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn load_old(dir: &std::path::Path) -> Manifest {
    let path = dir.join("study.json");
    std::fs::write(&path, OLD).unwrap();
    Manifest::load(&path).unwrap()
}

#[test]
fn an_old_manifest_is_written_back_byte_for_byte() {
    let d = scratch("bytes");
    let mut m = load_old(&d);
    let again = d.join("again.json");
    let updated = m.updated_unix_s;
    m.save(&again, updated).unwrap();
    assert_eq!(std::fs::read_to_string(&again).unwrap(), OLD);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn ended_by_is_read_typed_and_an_unknown_reason_is_kept() {
    let d = scratch("typed");
    let m = load_old(&d);
    let ends: Vec<_> = m.trials.iter().map(|t| t.ended_by.clone()).collect();
    assert_eq!(
        ends,
        [
            Some(TrialEnd::Ended(EndReason::Goal)),
            Some(TrialEnd::Ended(EndReason::Other("battery-flat".into()))),
            Some(TrialEnd::Ended(EndReason::DeviceSilent)),
        ]
    );
    let aside: Vec<_> = (m.discarded.iter())
        .map(|d| d.record.as_ref().unwrap().ended_by.clone())
        .collect();
    assert_eq!(
        aside,
        [
            Some(TrialEnd::Error(
                "cannot bind UDP 127.0.0.1:47800: Address in use".into()
            )),
            None,
            Some(TrialEnd::Ended(EndReason::DeviceInvalid)),
        ]
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_classification_uses_the_typed_end() {
    let d = scratch("classify");
    let m = load_old(&d);
    let got: Vec<_> = study_recordings(&m)
        .into_iter()
        .map(|r| (r.file, r.status, r.detail))
        .collect();
    let want = [
        ("01-guided.mcap", RecordingStatus::Finished, "goal"),
        (
            "02-unguided.mcap",
            RecordingStatus::Finished,
            "battery-flat",
        ),
        (
            "03-guided.mcap",
            RecordingStatus::DeviceFailure,
            "device-silent",
        ),
        (
            "02-unguided.partial-1.mcap",
            RecordingStatus::Partial,
            "interrupted",
        ),
        (
            "02-unguided.partial-2.mcap",
            RecordingStatus::Partial,
            "crashed",
        ),
        (
            "03-guided.device-failure-1.mcap",
            RecordingStatus::DeviceFailure,
            "device-invalid",
        ),
    ];
    let want: Vec<_> = (want.into_iter())
        .map(|(f, s, d)| (f.to_string(), s, d.to_string()))
        .collect();
    assert_eq!(got, want);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn every_text_reads_back_to_itself() {
    let known = EndReason::KNOWN.map(|r| r.as_str().to_string());
    let others = [
        "",
        "battery-flat",
        "error: ",
        "error: no scene",
        "error:x",
        "Error: y",
    ];
    for text in known.iter().map(String::as_str).chain(others) {
        assert_eq!(TrialEnd::parse(text).to_string(), text);
        let json = serde_json::to_string(&TrialEnd::parse(text)).unwrap();
        assert_eq!(json, serde_json::to_string(text).unwrap());
    }
    assert_eq!(TrialEnd::parse("error: x"), TrialEnd::Error("x".into()));
    assert_eq!(
        TrialEnd::parse("error:x"),
        TrialEnd::Ended(EndReason::Other("error:x".into()))
    );
}

#[test]
fn only_a_failed_device_is_a_device_failure() {
    for r in EndReason::KNOWN {
        let failed = matches!(r, EndReason::DeviceSilent | EndReason::DeviceInvalid);
        assert_eq!(TrialEnd::Ended(r).is_device_failure(), failed);
    }
    assert!(!TrialEnd::Error("device-silent".into()).is_device_failure());
    assert!(!TrialEnd::Ended(EndReason::Other("device-gone".into())).is_device_failure());
    assert_eq!(TrialEnd::Error("x".into()).reason(), None);
}
