//! A recording's configuration is input like any other: a rate of 0, a negative one, 1e308
//! or NaN is refused with an error naming the file and the key, not replayed
//! "bit-identical" with infinite metrics.
#![allow(clippy::unwrap_used, missing_docs)]

use std::path::{Path, PathBuf};
use std::sync::Arc;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_recording::RecorderOptions;
use tandem_recording::{SCHEMA_VERSION, SessionInfo, SessionRecorder};
use tandem_replay::{ReplayError, ReplayOptions, replay_file};
use tandem_session::{OperatorScript, SessionConfig};
use tandem_session::{TrialSpec, run_trial};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A short simulated trial recorded with `config` (and `rate_hz`) written in its info.
fn record(path: &Path, rate_hz: f64, config: serde_json::Value) {
    let text = std::fs::read_to_string(repo().join("experiments/scenes/env1.toml")).unwrap();
    let scene = Scene::parse_str("env1.toml", &text).unwrap();
    let model = Arc::new(EnvironmentModel::build(scene.clone(), &BuildOptions::default()).unwrap());
    let spec = TrialSpec {
        object: "cube".into(),
        config: SessionConfig::default(),
        seed: 1,
        script: OperatorScript::default(),
        max_duration_s: 0.05,
        linger_s: 0.0,
    };
    let info = SessionInfo {
        schema_version: SCHEMA_VERSION,
        tandem_version: env!("CARGO_PKG_VERSION").into(),
        git_revision: "test".into(),
        scene_name: scene.name.clone(),
        scene_attachment: "scene/env1.toml".into(),
        scene_digest: scene.digest.clone(),
        object: spec.object.clone(),
        seed: spec.seed,
        rate_hz,
        device: "sim".into(),
        config,
        script: Some(serde_json::to_value(&spec.script).unwrap()),
        labels: Default::default(),
    };
    let attachments = [("scene/env1.toml".to_string(), text.into_bytes())];
    let mut rec =
        SessionRecorder::create(path, RecorderOptions::new(), &info, &attachments).unwrap();
    run_trial(Arc::clone(&model), &spec, &mut |i, o| {
        rec.record_tick(i, o).unwrap();
        std::ops::ControlFlow::Continue(())
    })
    .unwrap();
    rec.finish(&Default::default()).unwrap();
}

#[test]
fn a_recorded_rate_of_zero_negative_huge_or_nan_is_refused_naming_the_key() {
    let dir = std::env::temp_dir().join(format!("tandem-recorded-config-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (k, rate) in [0.0, -5.0, 1e308, f64::NAN].into_iter().enumerate() {
        let mut cfg = serde_json::to_value(SessionConfig::default()).unwrap();
        cfg["rate_hz"] = serde_json::json!(rate);
        let path = dir.join(format!("rate-{k}.mcap"));
        record(&path, rate, cfg);
        let e = replay_file(&path, &ReplayOptions::default()).unwrap_err();
        // NaN is written as JSON null: a damaged /session/info rather than a bad value.
        assert!(
            matches!(e, ReplayError::Config { .. } | ReplayError::Recording(_)),
            "{rate}: {e}"
        );
        let text = e.to_string();
        let what = if rate.is_nan() {
            "its /session/info is damaged"
        } else {
            "rate_hz"
        };
        assert!(
            text.contains(what) && text.contains(&format!("rate-{k}.mcap")),
            "{text}"
        );
        assert!(text.len() < 400, "{text}");
    }
    // The info's rate and its configuration's must agree.
    let path = dir.join("mismatch.mcap");
    record(
        &path,
        500.0,
        serde_json::to_value(SessionConfig::default()).unwrap(),
    );
    let e = replay_file(&path, &ReplayOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .contains("rate_hz 500 but its configuration says 1000"),
        "{e}"
    );
    // A sane one replays.
    let path = dir.join("sane.mcap");
    record(
        &path,
        1000.0,
        serde_json::to_value(SessionConfig::default()).unwrap(),
    );
    assert!(
        replay_file(&path, &ReplayOptions::default())
            .unwrap()
            .bit_identical
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
