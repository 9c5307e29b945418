//! Crash safety: SIGKILL mid-session loses at most one chunk interval; Ctrl-C closes the file.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::io::Read;
use std::process::Stdio;
use std::time::{Duration, Instant};
use tandem_mcap::{DEFAULT_CHUNK_INTERVAL_NS, info};
use tandem_recording::BLOCK_SPAN_NS;
use tandem_recording::SessionReader;

/// Starts a real-time recording, reads its status line until session time `until` (s).
fn start(rec: &std::path::Path, until: f64) -> (std::process::Child, f64) {
    let mut child = tandem()
        .args(["run", "--realtime", "--duration", "60", "--script"])
        .arg("experiments/scripts/env1-fig11a-narrow-passage.toml")
        .arg("--record")
        .arg(rec)
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut err = child.stderr.take().unwrap();
    let mut buf = Vec::new();
    let mut seen = 0.0;
    let t0 = Instant::now();
    let mut byte = [0u8; 1];
    while seen < until {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "no status line progress"
        );
        if err.read(&mut byte).unwrap() == 0 {
            panic!("child ended early: {}", String::from_utf8_lossy(&buf));
        }
        buf.push(byte[0]);
        if byte[0] == b'\r' || byte[0] == b'\n' {
            let line = String::from_utf8_lossy(&buf).to_string();
            if let Some(rest) = line.trim().strip_prefix("t=")
                && let Some(num) = rest.split_whitespace().next()
                && let Ok(t) = num.parse::<f64>()
            {
                seen = t;
            }
            buf.clear();
        }
    }
    // Keep draining stderr so the child never blocks on a full pipe.
    std::thread::spawn(move || {
        let mut sink = Vec::new();
        let _ = err.read_to_end(&mut sink);
    });
    (child, seen)
}

#[test]
fn sigkill_mid_session_loses_at_most_one_chunk_interval_and_recover_rebuilds_the_file() {
    let d = tmp("sigkill");
    let rec = d.join("killed.mcap");
    let (mut child, seen) = start(&rec, 2.0);
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();

    // The damaged file: `info` says so and points at `tandem recover`.
    let o = tandem().arg("info").arg(&rec).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("tandem recover"), "{err}");
    // So do an export (of the rows before the damage) and a conversion for Rerun.
    let o = tandem()
        .args(["export", "--format", "csv", "--out"])
        .arg(d.join("tables"))
        .arg(&rec)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("tandem recover"),
        "{err}"
    );
    #[cfg(feature = "viewer")]
    {
        let out = ok(&tandem()
            .arg("view")
            .arg(&rec)
            .arg("--save")
            .arg(d.join("killed.rrd"))
            .output()
            .unwrap());
        assert!(out.contains("tandem recover"), "{out}");
    }

    let fixed = d.join("recovered.mcap");
    let out = ok(&tandem()
        .arg("recover")
        .arg(&rec)
        .arg(&fixed)
        .output()
        .unwrap());
    assert!(out.contains("recovered"), "{out}");
    let i = info(&fixed).unwrap();
    assert!(i.closed_cleanly);

    // Everything up to one interval (and the open block of ticks) before the kill survived,
    // tick after tick.
    let mut r = SessionReader::open(&fixed).unwrap();
    let mut ticks = Vec::new();
    let mut last = 0u64;
    while let Some(t) = r.next_tick().unwrap() {
        ticks.push(t.tick);
        last = t.log_time_ns;
    }
    let n = ticks.len() as u64;
    assert_eq!(ticks, (0..n).collect::<Vec<_>>());
    let kept_s = last as f64 * 1e-9;
    let interval_s = (DEFAULT_CHUNK_INTERVAL_NS + BLOCK_SPAN_NS) as f64 * 1e-9;
    assert!(
        kept_s >= seen - interval_s - 0.01,
        "kept up to {kept_s} s but the session had reached {seen} s (interval {interval_s} s)"
    );
    // The recovered file still rebuilds and replays its session.
    let sr = SessionReader::open(&fixed).unwrap();
    assert_eq!(sr.info().object, "cube");
    let rep = tandem_replay::replay_file(&fixed, &Default::default()).unwrap();
    assert!(rep.bit_identical, "{}", rep.to_markdown());
    assert!(rep.ticks + 1 >= n);
}

#[test]
fn ctrl_c_closes_the_file_properly() {
    let d = tmp("ctrlc");
    let rec = d.join("interrupted.mcap");
    let (mut child, _) = start(&rec, 1.0);
    let st = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let status = child.wait().unwrap();
    // 130: interrupted (README's exit codes), the recording closed and kept.
    assert_eq!(status.code(), Some(130), "exit {status:?}");
    let i = info(&rec).unwrap();
    assert!(i.closed_cleanly, "{i}");
    let r = SessionReader::open(&rec).unwrap();
    let mut r = r;
    while r.next_tick().unwrap().is_some() {}
    let end = r
        .raw()
        .metadata()
        .iter()
        .find(|m| m.name == "session_end")
        .expect("session_end metadata")
        .clone();
    assert_eq!(
        end.metadata.get("ended_by").map(String::as_str),
        Some("interrupted")
    );
}
