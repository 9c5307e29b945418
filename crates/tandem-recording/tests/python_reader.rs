//! Writes a sample recording for the official Python reader (`tests/checks/check_mcap.py` at the repository root) and, if
//! `python3` with the `mcap` package is available, runs the checker on it.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use std::process::Command;

use common::*;
use tandem_mcap::{Compression, RecorderOptions};

#[test]
fn sample_file_passes_python_reader() {
    let dir = tmp_dir("sample");
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/checks/check_mcap.py"
    );
    for (name, c) in [
        ("sample_zstd.mcap", Some(Compression::Zstd)),
        ("sample_lz4.mcap", Some(Compression::Lz4)),
        ("sample_none.mcap", None),
    ] {
        let path = dir.join(name);
        write_session(&path, 1_000, RecorderOptions::new().compression(c));
        println!("sample recording: {}", path.display());
        let has_mcap = Command::new("python3")
            .args(["-c", "import mcap"])
            .status()
            .is_ok_and(|s| s.success());
        if !has_mcap {
            println!("python3 with the `mcap` package not found; skipping {script}");
            continue;
        }
        let out = Command::new("python3")
            .arg(script)
            .arg(&path)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        println!("{stdout}{}", String::from_utf8_lossy(&out.stderr));
        assert!(
            out.status.success(),
            "check_mcap.py failed on {}",
            path.display()
        );
        assert!(stdout.contains("messages=1110"), "{stdout}");
    }
}
