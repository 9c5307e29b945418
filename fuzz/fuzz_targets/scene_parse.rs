//! The scene parser on arbitrary text: an error or a scene, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let _ = tandem_model::Scene::parse_str("fuzz.toml", &text);
});
