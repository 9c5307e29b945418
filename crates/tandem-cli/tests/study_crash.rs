//! Studies survive SIGKILL: the runner is killed in the middle of a trial; running the same
//! command again resumes at that trial, earlier trials untouched, the manifest valid.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

fn manifest(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

#[test]
fn sigkill_mid_trial_then_rerun_resumes_at_that_trial_with_earlier_trials_intact() {
    let d = tmp("study-sigkill");
    let r = repo();
    // Two fast trials, then two trials paced at wall-clock time (2 s each).
    let study = d.join("crash.toml");
    std::fs::write(
        &study,
        format!(
            r#"id = "crash"
participants = "^P[0-9]{{2}}$"
trials_per_condition = 2
order = "fixed"

[[conditions]]
name = "fast"
scene = "{env1}"
object = "cube"
script = "{script}"
duration = 10
[conditions.config]
rate_hz = 100.0

[[conditions]]
name = "slow"
scene = "{env1}"
object = "cube"
script = "{script}"
duration = 2
realtime = true
[conditions.config]
rate_hz = 100.0
"#,
            env1 = r.join("experiments/scenes/env1.toml").display(),
            script = r
                .join("experiments/scripts/env1-fig11a-narrow-passage.toml")
                .display()
        ),
    )
    .unwrap();
    let rec = d.join("recordings");
    let pdir = rec.join("crash/P01");
    let mpath = pdir.join("study.json");
    let mut child = tandem()
        .args(["study", "run"])
        .arg(&study)
        .args(["--participant", "P01", "--unattended", "--recordings"])
        .arg(&rec)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();

    // Wait until trial 3 (slow) is running and its recording has data, then SIGKILL.
    let t0 = Instant::now();
    loop {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "trial 3 never started"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the runner ended before the kill"
        );
        let running = std::fs::read(&mpath)
            .ok()
            .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
            .is_some_and(|m| {
                m["trials"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|t| t["index"] == 3 && t["status"] == "running")
            });
        if running && std::fs::metadata(pdir.join("03-slow.mcap")).is_ok_and(|m| m.len() > 0) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(500));
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();

    // The manifest is valid JSON: trials 1 and 2 finished, 3 running.
    let m = manifest(&mpath);
    assert_eq!(m["complete"], false);
    let t = m["trials"].as_array().unwrap();
    assert_eq!(t.len(), 3);
    assert_eq!(t[0]["status"], "finished");
    assert_eq!(t[1]["status"], "finished");
    assert_eq!(t[2]["status"], "running");
    let first = std::fs::read(pdir.join("01-fast.mcap")).unwrap();
    let second = std::fs::read(pdir.join("02-fast.mcap")).unwrap();
    let partial = std::fs::read(pdir.join("03-slow.mcap")).unwrap();
    assert!(!tandem_mcap::info(pdir.join("03-slow.mcap")).is_ok_and(|i| i.closed_cleanly));

    // Re-run: resumes at trial 3, from scratch.
    let out = ok(&tandem()
        .args(["study", "run"])
        .arg(&study)
        .args(["--participant", "P01", "--unattended", "--recordings"])
        .arg(&rec)
        .stdin(Stdio::null())
        .output()
        .unwrap());
    assert!(
        out.contains("trial 3 did not finish (the runner died)"),
        "{out}"
    );
    assert!(out.contains("03-slow.partial-1.mcap"), "{out}");
    assert!(
        !out.contains("trial 01/4") && !out.contains("trial 02/4"),
        "finished trials are not re-run: {out}"
    );
    assert!(
        out.contains("trial 03/4 slow") && out.contains("trial 04/4 slow"),
        "{out}"
    );
    assert!(out.contains("4/4 trials"), "{out}");

    // Earlier trials byte-identical, the partial recording kept aside, the new one complete.
    assert_eq!(std::fs::read(pdir.join("01-fast.mcap")).unwrap(), first);
    assert_eq!(std::fs::read(pdir.join("02-fast.mcap")).unwrap(), second);
    assert_eq!(
        std::fs::read(pdir.join("03-slow.partial-1.mcap")).unwrap(),
        partial
    );
    for f in ["03-slow.mcap", "04-slow.mcap"] {
        let i = tandem_mcap::info(pdir.join(f)).unwrap();
        assert!(i.closed_cleanly, "{f}");
    }
    let m = manifest(&mpath);
    assert_eq!(m["complete"], true);
    let t = m["trials"].as_array().unwrap();
    assert_eq!(t.len(), 4);
    assert!(t.iter().all(|t| t["status"] == "finished"));
    assert_eq!(t[0]["sha256"], tandem_study::sha256_hex(&first));
    let disc = m["discarded"].as_array().unwrap();
    assert_eq!(disc.len(), 1);
    assert_eq!(disc[0]["index"], 3);
    assert_eq!(disc[0]["reason"], "crashed");
    assert_eq!(disc[0]["file"], "03-slow.partial-1.mcap");
    // No temporary manifest left behind.
    assert!(
        std::fs::read_dir(&pdir).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .contains(".tmp-"))
    );
}
