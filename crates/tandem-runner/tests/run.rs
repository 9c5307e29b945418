//! A recorded simulated session through the library runner replays bit-identical, and a
//! raised interrupt ends it at once with a closed recording.
#![allow(clippy::unwrap_used, missing_docs)]

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_recording::{BuildStamp, SessionReader};
use tandem_runner::{DeviceSpec, RunSpec, run};
use tandem_session::{OperatorScript, SessionConfig};

fn spec(record: PathBuf, duration_s: f64) -> RunSpec {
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
            realtime: false,
        },
        duration_s,
        record,
        labels: BTreeMap::from([("k".to_string(), "v".to_string())]),
        build: BuildStamp {
            tandem_version: "test".into(),
            git_revision: "test".into(),
        },
        status: false,
    }
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("runner")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn a_simulated_session_is_recorded_and_replays_bit_identical() {
    let rec = tmp("sim").join("nested/sim.mcap");
    let rep = run(spec(rec.clone(), 1.0), &AtomicBool::new(false)).unwrap();
    assert_eq!(rep.ended_by, tandem_recording::EndReason::Duration);
    assert_eq!(rep.ticks, 1001);
    assert!(rep.bridge.is_none());
    let r = SessionReader::open(&rec).unwrap();
    assert_eq!(r.info().device, "sim");
    assert_eq!(r.info().scene_attachment, "scene/env1.toml");
    assert_eq!(r.info().labels["k"], "v");
    assert!(r.info().script.is_some());
    let replay = tandem_replay::replay_file(&rec, &Default::default()).unwrap();
    assert!(replay.bit_identical, "{}", replay.to_markdown());
    assert_eq!(replay.ticks, rep.ticks);
}

#[test]
fn an_interrupt_ends_the_session_with_a_closed_recording() {
    let rec = tmp("stop").join("stop.mcap");
    let rep = run(spec(rec.clone(), 100.0), &AtomicBool::new(true)).unwrap();
    assert_eq!(
        (&rep.ended_by, rep.ticks),
        (&tandem_recording::EndReason::Interrupted, 0)
    );
    let mut r = SessionReader::open(&rec).unwrap();
    assert!(r.next_tick().unwrap().is_none());
    let end = r
        .raw()
        .metadata()
        .iter()
        .find(|m| m.name == "session_end")
        .unwrap();
    assert_eq!(end.metadata["ended_by"], "interrupted");
}
