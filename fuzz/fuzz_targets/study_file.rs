//! Study files on arbitrary text (scenes and scripts it names are looked up under a folder
//! that holds none: only the study file's own parsing and validation run).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let base = Path::new("/nonexistent-fuzz-base");
    let _ = tandem_study::Study::parse("fuzz", &text, base, &base.join("fuzz.toml"));
});
