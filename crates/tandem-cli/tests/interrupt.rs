//! Ctrl-C ends a session the same way on every device: the recording closed with
//! `session_end` (ended by `interrupted`, the ticks counted), exit 130. A UDP session used to
//! die with "Interrupted system call" (the signal broke the socket's wait) and no
//! `session_end`.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::net::UdpSocket;
use std::process::Child;
use std::time::Duration;
use tandem_device::PosePacket;

/// Starts `tandem run` with `args`; returns it and the address it names after `scheme://`.
fn start(rec: &std::path::Path, args: &[&str], scheme: &str) -> (Child, String) {
    let mut cmd = tandem();
    cmd.args(["run", "--quiet", "--duration", "60"])
        .args(args)
        .arg("--record")
        .arg(rec);
    spawn_listening(&mut cmd, scheme)
}

fn interrupt(child: &Child) {
    let st = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
}

fn pose(seq: u32) -> PosePacket {
    PosePacket {
        seq,
        timestamp_ns: u64::from(seq + 1) * 1_000_000,
        position: [0.6, 3.2, 1.0],
        orientation: [0.0, 0.0, 0.0, 1.0],
        buttons: 0,
    }
}

#[test]
fn ctrl_c_during_a_udp_session_closes_the_recording_and_exits_130() {
    let d = tmp("sigint-udp");
    let rec = d.join("udp.mcap");
    let (child, addr) = start(
        &rec,
        &["--device", "udp", "--bind", "127.0.0.1:0"],
        "udp://",
    );
    let dev = UdpSocket::bind("127.0.0.1:0").unwrap();
    dev.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let mut buf = [0u8; 256];
    for seq in 0..300 {
        dev.send_to(&pose(seq).encode(), &addr).unwrap();
        dev.recv_from(&mut buf).unwrap();
    }
    // Interrupted while the session waits in the socket for the next pose.
    std::thread::sleep(Duration::from_millis(200));
    interrupt(&child);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{out:?}");
    let end = session_end(&rec);
    assert_eq!(end["ended_by"], "interrupted");
    assert_eq!(end["ticks"], "300");
}

#[test]
fn ctrl_c_while_a_udp_session_waits_for_its_device_exits_130_with_a_closed_recording() {
    let d = tmp("sigint-udp-idle");
    let rec = d.join("udp.mcap");
    let (child, _) = start(
        &rec,
        &["--device", "udp", "--bind", "127.0.0.1:0"],
        "udp://",
    );
    std::thread::sleep(Duration::from_millis(300));
    interrupt(&child);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{out:?}");
    assert_eq!(session_end(&rec)["ended_by"], "interrupted");
}

#[test]
fn ctrl_c_while_the_operator_page_waits_for_ready_exits_130_with_a_closed_recording() {
    let d = tmp("sigint-web");
    let rec = d.join("web.mcap");
    let (child, _) = start(
        &rec,
        &["--device", "web", "--bind", "127.0.0.1:0"],
        "http://",
    );
    std::thread::sleep(Duration::from_millis(300));
    interrupt(&child);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{out:?}");
    assert_eq!(session_end(&rec)["ended_by"], "interrupted");
}

/// A one-condition, two-trial study driven over UDP.
fn udp_study(dir: &std::path::Path) -> std::path::PathBuf {
    let p = dir.join("udp-study.toml");
    let text = format!(
        r#"id = "udp-study"
participants = "^P[0-9]{{2}}$"
trials_per_condition = 2
order = "fixed"
duration = 30

[[conditions]]
name = "guided"
scene = "{}"
object = "cube"
"#,
        repo().join("experiments/scenes/env1.toml").display()
    );
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn ctrl_c_during_a_udp_study_trial_keeps_its_ticks_in_the_manifest_and_exits_130() {
    let d = tmp("sigint-udp-study");
    let study = udp_study(&d);
    let recs = d.join("recordings");
    let mut cmd = tandem();
    cmd.args(["study", "run"])
        .arg(&study)
        .args(["--participant", "P01", "--unattended", "--device", "udp"])
        .args(["--bind", "127.0.0.1:0", "--recordings"])
        .arg(&recs);
    let (child, addr) = spawn_listening(&mut cmd, "udp://");
    let dev = UdpSocket::bind("127.0.0.1:0").unwrap();
    dev.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let mut buf = [0u8; 256];
    for seq in 0..500 {
        dev.send_to(&pose(seq).encode(), &addr).unwrap();
        dev.recv_from(&mut buf).unwrap();
    }
    interrupt(&child);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{out:?}");
    let pdir = recs.join("udp-study/P01");
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(pdir.join("study.json")).unwrap()).unwrap();
    let t = &m["trials"][0];
    assert_eq!(t["status"], "interrupted", "{m}");
    assert_eq!(t["ticks"], 500, "{m}");
    assert_eq!(t["ended_by"], "interrupted", "{m}");
    assert_eq!(session_end(&pdir.join("01-guided.mcap"))["ticks"], "500");
}
