//! The session reader over arbitrary bytes as a file: every tick it can read, then the
//! damage as an error, never a panic or an unbounded allocation.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = std::env::temp_dir().join(format!("tandem-fuzz-read-{}.mcap", std::process::id()));
    if std::fs::write(&path, data).is_err() {
        return;
    }
    if let Ok(mut r) = tandem_recording::SessionReader::open(&path) {
        for _ in 0..100_000 {
            match r.next_tick() {
                Ok(Some(_)) => {}
                _ => break,
            }
        }
    }
});
