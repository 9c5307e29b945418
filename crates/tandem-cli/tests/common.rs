//! Helpers of the end-to-end tests: run the real `tandem` binary.
#![allow(dead_code, clippy::unwrap_used, missing_docs)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn tandem() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tandem"));
    c.current_dir(repo());
    c
}

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

pub fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("e2e")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub fn ok(out: &Output) -> String {
    let so = String::from_utf8_lossy(&out.stdout).to_string();
    let se = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        out.status.success(),
        "tandem failed ({:?})\nstdout:\n{so}\nstderr:\n{se}",
        out.status
    );
    so
}

/// True if an external checker is available. In CI (`CI=true`, where `.ci/run` installs the
/// checkers) a missing one is a failure, never a silent pass; elsewhere the test says SKIPPED.
pub fn have(what: &str, probe: &mut Command) -> bool {
    let found = probe.output().is_ok_and(|o| o.status.success());
    if !found {
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("{what} is not installed but CI=true: .ci/run must install it");
        }
        println!("SKIPPED: {what} is not installed (pip install -r .ci/requirements.txt)");
    }
    found
}

pub fn sim_run(rec: &Path, extra: &[&str]) -> String {
    let mut c = tandem();
    c.args(["run", "--quiet", "--record"]).arg(rec).args(extra);
    ok(&c.output().unwrap())
}
