//! A real session over loopback driven by the shipped example client, with garbage mixed in.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::process::{Command, Stdio};
use tandem_recording::session::SessionReader;

#[test]
fn a_session_over_udp_with_the_example_client_reaches_the_goal_and_drops_bad_packets() {
    let d = tmp("udp");
    let rec = d.join("udp.mcap");
    // A free port: bind, read it, release.
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let session = tandem()
        .args([
            "run",
            "--quiet",
            "--device",
            "udp",
            "--duration",
            "60",
            "--bind",
        ])
        .arg(format!("127.0.0.1:{port}"))
        .arg("--record")
        .arg(&rec)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(500));
    let client = Command::new("python3")
        .arg(repo().join("examples/udp_device_client.py"))
        .args([
            "--port",
            &port.to_string(),
            "--start",
            "0.6",
            "3.2",
            "1.0",
            "--ticks",
            "60000",
        ])
        .args(["--gain", "0.05", "--garbage-every", "100"])
        .output()
        .unwrap();
    let cout = String::from_utf8_lossy(&client.stdout).to_string();
    assert!(
        client.status.success(),
        "client: {cout}{}",
        String::from_utf8_lossy(&client.stderr)
    );
    assert!(cout.contains("goal reached"), "{cout}");
    let out = session.wait_with_output().unwrap();
    let so = ok(&out);
    assert!(so.contains("ended by goal"), "{so}");
    // Garbage and duplicates were dropped and counted, never fed to the stack.
    assert!(
        so.contains("\"malformed\":") || so.contains("malformed"),
        "{so}"
    );
    let sr = SessionReader::open(&rec).unwrap();
    assert_eq!(sr.info().device, "udp");
    let mut r = sr;
    let mut ticks = 0;
    while let Some(t) = r.next_tick().unwrap() {
        assert_eq!(t.tick, ticks);
        ticks += 1;
    }
    let end = r
        .raw()
        .metadata()
        .iter()
        .find(|m| m.name == "session_end")
        .unwrap()
        .clone();
    let malformed: u64 = end.metadata["bridge.malformed"].parse().unwrap();
    let duplicate: u64 = end.metadata["bridge.duplicate"].parse().unwrap();
    let accepted: u64 = end.metadata["bridge.accepted"].parse().unwrap();
    assert!(malformed > 0 && duplicate > 0, "{:?}", end.metadata);
    assert_eq!(accepted, ticks, "every accepted pose is one recorded tick");
    // A UDP session replays bit-identical like any other.
    let rep = tandem_replay::replay_file(&rec, &Default::default()).unwrap();
    assert!(rep.bit_identical, "{}", rep.to_markdown());
}
