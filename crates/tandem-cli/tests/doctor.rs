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
    // The median interval from the intervals themselves (their bin's mean), not the edge of
    // the bin 1 ms starts (1.334 ms).
    let p50 = l["interval_p50_ms"].as_f64().unwrap();
    assert!((0.9..1.1).contains(&p50), "p50 {p50} ms");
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
        [
            "rate",
            "jitter",
            "gap",
            "rejected",
            "dropped",
            "round_trip",
            "complete"
        ]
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
    assert_eq!(
        skipped, 5,
        "rate, jitter, gap, dropped and round trip: {json}"
    );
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

/// A steady 500 Hz UDP device, recorded with the default `rate_hz` of 1 kHz: doctor measures
/// the device's rate from its clock and judges the loop against it (the rate check failed
/// with "499.999 < 950" before, unless `rate_hz` was set).
#[test]
fn a_steady_500_hz_device_is_judged_at_its_own_rate() {
    let d = tmp("doctor-500hz");
    let rec = d.join("udp.mcap");
    let mut cmd = tandem();
    cmd.args(["run", "--quiet", "--device", "udp", "--bind", "127.0.0.1:0"])
        .args(["--duration", "1.5", "--record"])
        .arg(&rec);
    let (child, addr) = spawn_listening(&mut cmd, "udp://");
    let dev = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    dev.set_read_timeout(Some(std::time::Duration::from_millis(500)))
        .unwrap();
    let start = std::time::Instant::now();
    let mut buf = [0u8; 256];
    for seq in 0..1000u32 {
        // Paced at 2 ms on the wall clock, timestamps exactly 2 ms apart.
        let due = start + std::time::Duration::from_micros(2000 * u64::from(seq));
        std::thread::sleep(due.saturating_duration_since(std::time::Instant::now()));
        let p = tandem_device::PosePacket {
            seq,
            timestamp_ns: 7_000_000_000 + u64::from(seq) * 2_000_000,
            position: [0.6, 3.2, 1.0],
            orientation: [0.0, 0.0, 0.0, 1.0],
            buttons: 0,
        };
        dev.send_to(&p.encode(), &addr).unwrap();
        if dev.recv_from(&mut buf).is_err() {
            break;
        }
    }
    ok(&child.wait_with_output().unwrap());
    let o = tandem()
        .args(["doctor", "--json"])
        .arg(&rec)
        .output()
        .unwrap();
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let measured = json["device_clock"]["rate_hz"].as_f64().unwrap();
    assert!((measured - 500.0).abs() < 1e-6, "{measured}");
    let rate = json["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "rate")
        .unwrap()
        .clone();
    assert_eq!(rate["limit"].as_f64().unwrap(), 0.95 * measured, "{rate}");
    assert_eq!(rate["status"], "pass", "{json}");
}
