//! What the replay benches share.

use tandem_model::Scene;
use tandem_recording::{SCHEMA_VERSION, SessionInfo};
use tandem_session::{OperatorScript, SessionConfig};

/// The session header of a bench trial of the simulated operator with `script`, in `scene`
/// (attached as `scene/env1.toml`), object `cube`, seed 1.
pub fn bench_info(scene: &Scene, cfg: &SessionConfig, script: &OperatorScript) -> SessionInfo {
    SessionInfo {
        schema_version: SCHEMA_VERSION,
        tandem_version: env!("CARGO_PKG_VERSION").into(),
        git_revision: "bench".into(),
        scene_name: scene.name.clone(),
        scene_attachment: "scene/env1.toml".into(),
        scene_digest: scene.digest.clone(),
        object: "cube".into(),
        seed: 1,
        rate_hz: cfg.rate_hz,
        device: "sim".into(),
        config: serde_json::to_value(cfg).unwrap(),
        script: Some(serde_json::to_value(script).unwrap()),
        labels: Default::default(),
    }
}
