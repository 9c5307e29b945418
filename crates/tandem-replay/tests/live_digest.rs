//! One digest for one output stream: a live trial's digest (`TrialSummary::digest`, each
//! tick digested as the stack produced it) is the digest a replay recomputes from the
//! recording's tick blocks, and the replay's own. The three are computed by different code
//! (`OutputDigest::add_tick`, and the replayer's framed wire bytes of both sides).
#![allow(clippy::unwrap_used, missing_docs)]

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::Arc;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_recording::RecorderOptions;
use tandem_recording::{SCHEMA_VERSION, SessionInfo, SessionRecorder};
use tandem_replay::{ReplayOptions, replay_file};
use tandem_session::{OperatorScript, SessionConfig};
use tandem_session::{TrialSpec, run_trial};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn a_live_trials_digest_is_its_recordings_and_its_replays() {
    let text = std::fs::read_to_string(repo().join("experiments/scenes/env1.toml")).unwrap();
    let scene = Scene::parse_str("env1.toml", &text).unwrap();
    let model = Arc::new(EnvironmentModel::build(scene.clone(), &BuildOptions::default()).unwrap());
    let script_file = repo().join("experiments/scripts/env1-fig11a-narrow-passage.toml");
    let script =
        OperatorScript::parse("fig11a", &std::fs::read_to_string(script_file).unwrap()).unwrap();
    let spec = TrialSpec {
        object: "cube".into(),
        config: SessionConfig::default(),
        seed: 42,
        script: script.clone(),
        max_duration_s: 12.0,
        linger_s: 0.2,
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
        rate_hz: spec.config.rate_hz,
        device: "sim".into(),
        config: serde_json::to_value(&spec.config).unwrap(),
        script: Some(serde_json::to_value(&script).unwrap()),
        labels: Default::default(),
    };
    let dir = std::env::temp_dir().join(format!("tandem-live-digest-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("trial.mcap");
    let attachments = [("scene/env1.toml".to_string(), text.into_bytes())];
    let mut rec =
        SessionRecorder::create(&path, RecorderOptions::new(), &info, &attachments).unwrap();
    let live = run_trial(Arc::clone(&model), &spec, &mut |i, o| {
        rec.record_tick(i, o).unwrap();
        ControlFlow::Continue(())
    })
    .unwrap();
    rec.finish(&Default::default()).unwrap();
    assert!(live.ticks > 1000, "{} ticks", live.ticks);
    assert!(
        !live.topological_paths.is_empty(),
        "plans are part of the digest"
    );

    let rep = replay_file(&path, &ReplayOptions::default()).unwrap();
    assert!(rep.bit_identical, "{}", rep.to_markdown());
    assert_eq!(rep.ticks, live.ticks);
    assert_eq!(rep.recorded_digest, live.digest);
    assert_eq!(rep.replayed_digest, live.digest);
    std::fs::remove_dir_all(&dir).unwrap();
}
