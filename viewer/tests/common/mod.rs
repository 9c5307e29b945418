//! Shared helpers: short simulated trials recorded in-process.
#![allow(clippy::unwrap_used, dead_code, missing_docs)]

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_recording::RecorderOptions;
use tandem_recording::{SCHEMA_VERSION, SessionInfo, SessionRecorder};
use tandem_session::{OperatorScript, SessionConfig};
use tandem_session::{TrialSpec, run_trial};

pub const ENV1: &str = include_str!("../../../experiments/scenes/env1.toml");
pub const FIG11A: &str =
    include_str!("../../../experiments/scripts/env1-fig11a-narrow-passage.toml");

pub fn tmp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("tandem-viewer")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub fn env1() -> (Scene, Arc<EnvironmentModel>) {
    let scene = Scene::parse_str("env1.toml", ENV1).unwrap();
    let model = EnvironmentModel::build(scene.clone(), &BuildOptions::default()).unwrap();
    (scene, Arc::new(model))
}

pub fn session_header(
    scene: &Scene,
    config: &SessionConfig,
    script: &OperatorScript,
    seed: u64,
) -> (SessionInfo, Vec<(String, Vec<u8>)>) {
    let info = SessionInfo {
        schema_version: SCHEMA_VERSION,
        tandem_version: "test".into(),
        git_revision: "unknown".into(),
        scene_name: scene.name.clone(),
        scene_attachment: "scene/env1.toml".into(),
        scene_digest: scene.digest.clone(),
        object: "cube".into(),
        seed,
        rate_hz: config.rate_hz,
        device: "sim".into(),
        config: serde_json::to_value(config).unwrap(),
        script: Some(serde_json::to_value(script).unwrap()),
        labels: BTreeMap::new(),
    };
    (
        info,
        vec![(
            "scene/env1.toml".to_string(),
            scene.source.as_bytes().to_vec(),
        )],
    )
}

/// Records a simulated Fig. 11 a trial in environment 1 (`max_s` seconds of session time at
/// the default 1 kHz) to `path`; returns the ticks recorded.
pub fn record_trial(path: &Path, max_s: f64, seed: u64) -> u64 {
    record_labelled(path, max_s, seed, &[])
}

/// Same with study labels (`participant`, `condition`, …) in `/session/info`.
pub fn record_labelled(path: &Path, max_s: f64, seed: u64, labels: &[(&str, &str)]) -> u64 {
    let (scene, model) = env1();
    let config = SessionConfig::default();
    let script = OperatorScript::parse("fig11a.toml", FIG11A).unwrap();
    let (mut info, atts) = session_header(&scene, &config, &script, seed);
    info.labels = labels
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let mut rec = SessionRecorder::create(path, RecorderOptions::new(), &info, &atts).unwrap();
    let spec = TrialSpec {
        object: "cube".into(),
        config,
        seed,
        script,
        max_duration_s: max_s,
        linger_s: 0.0,
    };
    let mut err = None;
    run_trial(model, &spec, &mut |i, o| match rec.record_tick(i, o) {
        Ok(()) => ControlFlow::Continue(()),
        Err(e) => {
            err = Some(e);
            ControlFlow::Break(())
        }
    })
    .unwrap();
    assert!(err.is_none(), "{err:?}");
    let ticks = rec.ticks();
    rec.finish(&Default::default()).unwrap();
    ticks
}
