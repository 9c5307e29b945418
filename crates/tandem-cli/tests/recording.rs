//! `tandem run` → MCAP: topics, ticks, log times, attachments, session info; independent
//! checkers (official Python MCAP reader, `rerun mcap check`); `tandem info`.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::process::Command;
use tandem_mcap::RecordingReader;
use tandem_recording::{SessionReader, topics};
use tandem_session::SessionConfig;

#[test]
fn a_recorded_simulated_trial_holds_every_topic_every_tick_in_blocks_and_its_scene() {
    let d = tmp("recording");
    let rec = d.join("trial.mcap");
    let out = sim_run(
        &rec,
        &[
            "--scene",
            "experiments/scenes/env1.toml",
            "--script",
            "experiments/scripts/env1-fig11a-narrow-passage.toml",
            "--seed",
            "5",
        ],
    );
    assert!(out.contains("goal reached"), "{out}");

    // Raw pass: every topic, monotonic log times, the pose mirror.
    let mut reader = RecordingReader::open(&rec).unwrap();
    let mut counts = std::collections::BTreeMap::<String, u64>::new();
    let mut last_time = 0u64;
    let mut mirrored = std::collections::BTreeMap::new();
    for m in reader.by_ref() {
        let m = m.unwrap();
        assert!(
            m.log_time_ns >= last_time,
            "log time went back at {}",
            m.topic
        );
        last_time = m.log_time_ns;
        *counts.entry(m.topic.to_string()).or_default() += 1;
        if &*m.topic == topics::DEVICE_POSE {
            mirrored.insert(m.tick().unwrap(), m.data.clone());
        }
    }
    assert!(reader.closed_cleanly());
    for t in topics::ALL {
        assert!(
            counts.get(t).copied().unwrap_or(0) > 0,
            "topic {t} missing: {counts:?}"
        );
    }
    // The ticks, from the blocks: consecutive, each with its input and one message of each
    // every-tick channel; the mirror holds exactly the JSON of its tick's input.
    let mut sr = SessionReader::open(&rec).unwrap();
    let mut n = 0u64;
    while let Some(t) = sr.next_tick().unwrap() {
        assert_eq!(t.tick, n, "consecutive ticks");
        for topic in [
            topics::GUIDANCE,
            topics::AUTHORITY,
            topics::INTENT,
            topics::OBSTACLES,
        ] {
            assert_eq!(t.topic(topic).count(), 1, "{topic} at tick {n}");
        }
        if let Some(json) = mirrored.get(&n) {
            assert_eq!(
                &serde_json::to_vec(&t.input.unwrap()).unwrap(),
                json,
                "tick {n}"
            );
        }
        n += 1;
    }
    assert!(n > 1000, "{n} ticks");
    // One pose mirrored per 100 ms of session time (10 Hz), blocks of at most 50 ticks.
    let mirrors = counts[topics::DEVICE_POSE];
    assert!(
        mirrors.abs_diff(n / 100) <= 1,
        "{mirrors} mirrors of {n} ticks"
    );
    assert!(counts[topics::SESSION_TICKS] * 50 >= n);
    assert_eq!(counts[topics::SESSION_INFO], 1);
    assert!(
        counts[topics::PLAN_TOPOLOGICAL] >= 2,
        "initial plan + the re-plan"
    );

    // The recording alone rebuilds the session: info + scene attachment.
    let sr = SessionReader::open(&rec).unwrap();
    let info = sr.info().clone();
    assert_eq!(
        (info.object.as_str(), info.seed, info.scene_name.as_str()),
        ("cube", 5, "env1")
    );
    let cfg: SessionConfig = serde_json::from_value(info.config.clone()).unwrap();
    assert_eq!(cfg, SessionConfig::default());
    let scene = tandem_replay::rebuild_scene(&sr, "trial").unwrap();
    assert_eq!(scene.digest, info.scene_digest);
    let on_disk = std::fs::read_to_string(repo().join("experiments/scenes/env1.toml")).unwrap();
    assert_eq!(scene.source, on_disk);

    // tandem info, human and JSON.
    let text = ok(&tandem().arg("info").arg(&rec).output().unwrap());
    assert!(
        text.contains("Closed cleanly: yes")
            && text.contains("/device/pose")
            && text.contains("seed 5"),
        "{text}"
    );
    let json: serde_json::Value = serde_json::from_str(&ok(&tandem()
        .args(["info", "--json"])
        .arg(&rec)
        .output()
        .unwrap()))
    .unwrap();
    assert_eq!(json["session"]["object"], "cube");

    // Independent checkers.
    if have(
        "python3 with the mcap package",
        Command::new("python3").args(["-c", "import mcap, jsonschema"]),
    ) {
        let o = Command::new("python3")
            .arg(repo().join("tests/checks/check_mcap.py"))
            .arg(&rec)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
    }
    if have("the Rerun CLI 0.36", Command::new("rerun").arg("--version")) {
        let o = Command::new("rerun")
            .args(["mcap", "check"])
            .arg(&rec)
            .output()
            .unwrap();
        let so = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success(),
            "rerun mcap check failed:\n{so}{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(!so.contains("error") && !so.contains("warn"), "{so}");
    }
}

#[test]
fn scene_check_prints_json_and_fails_on_bad_scenes() {
    let out = ok(&tandem()
        .args(["scene", "check", "--json", "experiments/scenes/env1.toml"])
        .output()
        .unwrap());
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in ["places", "borders", "edges", "octree"] {
        assert!(v.get(k).is_some(), "missing key {k}");
    }
    assert_eq!(v["places"].as_array().unwrap().len(), 8);
    let d = tmp("badscene");
    let bad = d.join("bad.toml");
    std::fs::write(
        &bad,
        "name = \"x\"\n[workspace]\nmin = [0,0,0]\nmax = [1,1,1]\nbogus = 3\n",
    )
    .unwrap();
    let o = tandem()
        .args(["scene", "check"])
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.toml:5") && err.contains("bogus"), "{err}");
}
