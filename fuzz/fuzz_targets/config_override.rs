//! A session configuration override (`run --config`, `replay --config`) on arbitrary text:
//! refused, or a configuration the stack can be built with (ring capacities bounded).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::sync::{Arc, OnceLock};
use tandem_model::{BuildOptions, EnvironmentModel};

fn model() -> Arc<EnvironmentModel> {
    static MODEL: OnceLock<Arc<EnvironmentModel>> = OnceLock::new();
    Arc::clone(MODEL.get_or_init(|| {
        let text = include_str!("../../experiments/scenes/env1.toml");
        let scene = tandem_model::Scene::parse_str("env1.toml", text).expect("env1 parses");
        Arc::new(EnvironmentModel::build(scene, &BuildOptions::default()).expect("env1 builds"))
    }))
}

fuzz_target!(|data: &[u8]| {
    let over = tandem_session::ConfigOverride::new("fuzz.toml", String::from_utf8_lossy(data));
    let base = tandem_session::SessionConfig::default();
    // Refused with a location (never a panic, whatever the text), or a buildable stack.
    if let Ok(cfg) = base.with_override(&over) {
        let _ = tandem_session::SessionStack::new(model(), "cube", cfg, 1);
    }
});
