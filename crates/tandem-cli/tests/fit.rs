//! `tandem fit` from the real binary (issue 16): the golden recording's scripted operator is
//! read back (its intent toward B1-6 from 0.3 s, its speed and delay, the delay's bootstrap
//! interval), as text and JSON; a
//! recording too short to fit exits 1 saying so.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;

#[test]
fn fit_reads_back_the_golden_operator() {
    let golden = repo().join("recordings/golden/env1-fig11a.mcap");
    let o = tandem().arg("fit").arg(&golden).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(text.contains("heads for border B1-6"), "{text}");
    assert!(text.contains("ignoring the guidance"), "{text}");
    let o = tandem()
        .arg("fit")
        .arg(&golden)
        .arg("--json")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let p = &v["fit"]["params"];
    // The script: compliance 1, reaction delay 0.05 s, speed 0.5 m/s, noise 0.01 m/s.
    assert!((p["speed"].as_f64().unwrap() - 0.5).abs() < 0.05, "{p}");
    assert!(
        (p["reaction_delay"].as_f64().unwrap() - 0.05).abs() < 0.02,
        "{p}"
    );
    assert!((p["compliance"].as_f64().unwrap() - 1.0).abs() < 0.1, "{p}");
    assert!((p["noise"].as_f64().unwrap() - 0.01).abs() < 0.003, "{p}");
    let intent = &v["fit"]["intents"][0];
    assert_eq!(intent["target"]["border"], "B1-6");
    assert!(
        (intent["from_time"].as_f64().unwrap() - 0.3).abs() < 0.02,
        "{intent}"
    );
    assert!(v["fit"]["quality"]["r2_velocity"].as_f64().unwrap() > 0.9);
    // The bootstrap's 95 % intervals hold the script's delay and the fitted estimate.
    let b = &v["fit"]["quality"]["bootstrap"];
    assert_eq!(b["draws"], 200, "{b}");
    let (lo, hi) = (
        b["delay_s"]["lo"].as_f64().unwrap(),
        b["delay_s"]["hi"].as_f64().unwrap(),
    );
    let d = p["reaction_delay"].as_f64().unwrap();
    assert!(lo <= d && d <= hi && hi - lo < 0.02, "{b}");
    assert!(
        text.contains("95 % bootstrap intervals (200 draws"),
        "{text}"
    );
}

#[test]
fn a_recording_too_short_to_fit_is_an_error() {
    let d = tmp("fit-short");
    let rec = d.join("short.mcap");
    sim_run(&rec, &["--duration", "0.2"]);
    let o = tandem().arg("fit").arg(&rec).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("too short to fit"), "{err}");
    assert!(err.contains("short.mcap"), "{err}");
}
