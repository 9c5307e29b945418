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

/// Spawns `cmd` (standard output and error piped) and reads its standard error until a word
/// `SCHEME://ADDR` names where it listens (`udp://`, `http://`); returns the child and `ADDR`
/// (without a trailing `/`). The rest of standard error is drained on a thread, so that the
/// child never blocks on a full pipe.
pub fn spawn_listening(cmd: &mut Command, scheme: &str) -> (std::process::Child, String) {
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    let mut addr = None;
    while addr.is_none() && err.read_line(&mut line).unwrap() > 0 {
        addr = line
            .split_whitespace()
            .find_map(|w| w.strip_prefix(scheme))
            .map(|a| a.trim_end_matches('/').to_string());
        line.clear();
    }
    std::thread::spawn(move || for _ in err.lines() {});
    let addr = addr.unwrap_or_else(|| panic!("the child never said where it listens ({scheme})"));
    (child, addr)
}

/// The `session_end` metadata of a recording (read to its end).
pub fn session_end(rec: &Path) -> std::collections::BTreeMap<String, String> {
    let mut r = tandem_recording::session::SessionReader::open(rec).unwrap();
    while r.next_tick().unwrap().is_some() {}
    r.raw()
        .metadata()
        .iter()
        .find(|m| m.name == "session_end")
        .expect("session_end metadata")
        .metadata
        .clone()
}
