//! A real session over loopback driven by the shipped example client, with garbage mixed in.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::process::{Command, Stdio};
use tandem_recording::SessionReader;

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
            "--v1",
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

#[test]
fn the_example_client_takes_part_in_a_study_told_each_trial_and_presses_done() {
    let d = tmp("udp-example-study");
    let study = d.join("study.toml");
    let scene = repo().join("experiments/scenes/env1.toml");
    std::fs::write(
        &study,
        format!(
            "id = \"ex\"\nparticipants = \"^P[0-9]{{2}}$\"\ntrials_per_condition = 2\n\
             order = \"fixed\"\nduration = 30\n\n[[conditions]]\nname = \"guided\"\n\
             scene = \"{}\"\nobject = \"cube\"\ninstructions = \"Press Done when there.\"\n",
            scene.display()
        ),
    )
    .unwrap();
    let mut cmd = tandem();
    cmd.args(["study", "run"])
        .arg(&study)
        .args(["--participant", "P07", "--unattended", "--device", "udp"])
        .args(["--bind", "127.0.0.1:0", "--recordings"])
        .arg(d.join("recordings"));
    let (session, addr) = spawn_listening(&mut cmd, "udp://");
    let port = addr.rsplit(':').next().unwrap().to_string();
    let client = Command::new("python3")
        .arg(repo().join("examples/udp_device_client.py"))
        .args(["--port", &port, "--trials", "2", "--done-after", "0.5"])
        .output()
        .unwrap();
    let cout = String::from_utf8_lossy(&client.stdout).to_string();
    assert!(client.status.success(), "client: {cout}{client:?}");
    assert!(cout.contains("trial 1 of 2: condition guided; instructions: Press Done when there."));
    assert!(
        cout.contains("trial 2 ended: participant-done after 501 ticks"),
        "{cout}"
    );
    let out = session.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("recordings/ex/P07/study.json")).unwrap())
            .unwrap();
    for t in 0..2 {
        assert_eq!(m["trials"][t]["status"], "finished", "{m}");
        assert_eq!(m["trials"][t]["ended_by"], "participant-done", "{m}");
    }
}
