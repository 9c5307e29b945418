//! `recover` over arbitrary bytes: a valid file of what could be kept, or an error.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir();
    let pid = std::process::id();
    let input = dir.join(format!("tandem-fuzz-recover-in-{pid}.mcap"));
    let output = dir.join(format!("tandem-fuzz-recover-out-{pid}.mcap"));
    if std::fs::write(&input, data).is_err() {
        return;
    }
    let _ = tandem_mcap::recover(&input, &output);
});
