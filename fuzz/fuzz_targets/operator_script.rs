//! Operator scripts on arbitrary text: an error at a line and column, or a script whose
//! every value is within its documented limits.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let _ = tandem_session::OperatorScript::parse("fuzz.toml", &text);
});
