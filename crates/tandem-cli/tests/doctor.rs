//! `tandem doctor`: a real-time run passes at about 1 kHz, a threshold it cannot meet gives
//! exit code 7, an old recording has no loop timing (and passes on the rest), unreadable
//! input and bad thresholds are errors (exit 1).
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;

fn code(o: &std::process::Output) -> i32 {
    o.status.code().unwrap()
}

#[test]
fn a_realtime_run_is_healthy_at_one_kilohertz_and_a_strict_threshold_fails_it() {
    let d = tmp("doctor");
    let rec = d.join("rt.mcap");
    sim_run(&rec, &["--realtime", "--duration", "2"]);
    // Thresholds a loaded 2-core machine meets with the debug build (the defaults are a
    // study's: 95 % of the rate, 1 ms of p99 jitter, 10 ms gaps).
    let o = tandem()
        .args(["doctor", "--json", "--min-rate-hz", "800"])
        .args([
            "--max-p99-jitter-ms",
            "50",
            "--max-gap-ms",
            "50",
            "--max-gaps",
            "3",
        ])
        .arg(&rec)
        .output()
        .unwrap();
    let json: serde_json::Value = serde_json::from_str(&ok(&o)).unwrap();
    assert_eq!(code(&o), 0);
    let l = &json["loop_timing"];
    assert_eq!(l["paced"], true);
    let rate = l["rate_hz"].as_f64().unwrap();
    assert!((rate - 1000.0).abs() < 30.0, "{rate}");
    assert_eq!(json["healthy"], true);
    assert_eq!(json["ticks"], 2001);
    assert_eq!(json["rejected"]["total"], 0);
    assert_eq!(json["ended_by"], "duration");
    let names: Vec<&str> = json["checks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["rate", "jitter", "gap", "rejected", "dropped", "complete"]
    );

    // No paced loop reaches 2 kHz at a 1 kHz rate: exit code 7, the rate check named.
    let o = tandem()
        .args(["doctor", "--min-rate-hz", "2000", "--max-gap-ms", "1000"])
        .arg(&rec)
        .output()
        .unwrap();
    assert_eq!(code(&o), 7, "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("verdict    UNHEALTHY"), "{text}");
    assert!(
        text.lines()
            .any(|l| l.contains("rate") && l.contains("fail")),
        "{text}"
    );
}

#[test]
fn an_old_recording_has_no_loop_timing_and_passes_on_the_rest() {
    let o = tandem()
        .args(["doctor", "recordings/v1/env1-fig11a.mcap"])
        .output()
        .unwrap();
    let text = ok(&o);
    assert!(text.contains("no loop timing recorded"), "{text}");
    assert!(text.contains("verdict    healthy"), "{text}");
    let o = tandem()
        .args(["doctor", "--json", "recordings/v1/env1-fig11a.mcap"])
        .output()
        .unwrap();
    let json: serde_json::Value = serde_json::from_str(&ok(&o)).unwrap();
    assert!(json["loop_timing"].is_null());
    let skipped = json["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["status"] == "skipped")
        .count();
    assert_eq!(skipped, 4, "rate, jitter, gap and dropped: {json}");
}

#[test]
fn unreadable_input_and_bad_thresholds_are_errors() {
    let d = tmp("doctor-bad");
    let junk = d.join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file at all").unwrap();
    let o = tandem().arg("doctor").arg(&junk).output().unwrap();
    assert_eq!(code(&o), 1);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("junk.mcap"), "{err}");
    let o = tandem()
        .args([
            "doctor",
            "--max-gap-ms=-1",
            "recordings/golden/env1-fig11a.mcap",
        ])
        .output()
        .unwrap();
    assert_eq!(code(&o), 1);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("max_gap_ms = -1"), "{err}");
}
