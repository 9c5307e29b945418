//! `tandem run --device web` through the real binary, with a WebSocket client standing in for
//! the page (the browser tests in `tests/browser/` drive the real page): a compliant "hand"
//! that follows the guidance reaches the goal, the recording replays bit-identical and is
//! healthy; a second page is refused; closing the page mid-trial ends it as `device-silent`
//! (exit 6) with the recording closed and readable.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::net::TcpStream;
use std::process::Child;
use std::time::Duration;
use tandem_device::{GuidancePacket, PosePacket};
use tandem_recording::SessionReader;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

type Client = WebSocket<MaybeTlsStream<TcpStream>>;

/// Starts `tandem run --device web`; returns it and the station's address.
fn start(rec: &std::path::Path, extra: &[&str]) -> (Child, String) {
    let mut cmd = tandem();
    cmd.args(["run", "--quiet", "--device", "web", "--bind", "127.0.0.1:0"])
        .arg("--record")
        .arg(rec)
        .args(extra);
    spawn_listening(&mut cmd, "http://")
}

fn connect(addr: &str) -> Client {
    let (mut ws, _) = tungstenite::connect(format!("ws://{addr}/ws")).unwrap();
    if let MaybeTlsStream::Plain(s) = ws.get_mut() {
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    }
    ws
}

/// The next JSON text message of type `kind`.
fn wait_for(ws: &mut Client, kind: &str) -> serde_json::Value {
    loop {
        if let Message::Text(t) = ws.read().unwrap() {
            let v: serde_json::Value = serde_json::from_str(&t).unwrap();
            if v["type"] == kind {
                return v;
            }
        }
    }
}

/// The guidance answering the last pose.
fn guidance(ws: &mut Client) -> GuidancePacket {
    loop {
        if let Message::Binary(b) = ws.read().unwrap() {
            return GuidancePacket::decode(&b).unwrap();
        }
    }
}

fn send_pose(ws: &mut Client, seq: u32, position: [f64; 3]) {
    let p = PosePacket {
        seq,
        timestamp_ns: (u64::from(seq) + 1) * 1_000_000_000 / 90,
        position,
        orientation: [0.0, 0.0, 0.0, 1.0],
        buttons: 0,
    };
    ws.send(Message::binary(p.encode().to_vec())).unwrap();
}

#[test]
fn a_page_following_the_guidance_reaches_the_goal_and_the_recording_replays_identical() {
    let d = tmp("web-goal");
    let rec = d.join("web.mcap");
    let (child, addr) = start(&rec, &["--duration", "120"]);
    let mut ws = connect(&addr);
    let trial = wait_for(&mut ws, "trial")["trial"].clone();
    assert_eq!(trial["input_rate_hz"], 90.0);
    assert_eq!(trial["coupling"], "pseudo-haptic");
    let start = &trial["scene"]["object"]["start"]["position"];
    let mut pos: [f64; 3] = std::array::from_fn(|i| start[i].as_f64().unwrap());
    // A second page is refused while this one drives the station.
    let mut other = connect(&addr);
    let refused = wait_for(&mut other, "refused");
    assert!(refused["reason"].as_str().unwrap().contains("already"));

    ws.send(Message::text(
        r#"{"type":"hello","user_agent":"test","xr":false}"#,
    ))
    .unwrap();
    ws.send(Message::text(r#"{"type":"ready","trial":1}"#))
        .unwrap();
    // The pseudo-haptic coupling of the page: velocity = gain · force, at 90 Hz.
    let gain = trial["coupling_gain"].as_f64().unwrap() * 2.0;
    let mut reached = false;
    for seq in 0..(90 * 120) {
        send_pose(&mut ws, seq, pos);
        let g = guidance(&mut ws);
        assert_eq!(g.seq, seq);
        if seq % 90 == 0 {
            let rtt = format!(
                r#"{{"type":"rtt","samples_ms":[{}]}}"#,
                0.5 + f64::from(seq % 7)
            );
            ws.send(Message::text(rtt)).unwrap();
        }
        if g.goal_reached {
            reached = true;
            break;
        }
        for i in 0..3 {
            pos[i] += gain * g.force[i] / 90.0;
        }
    }
    assert!(reached, "the compliant page did not reach the goal");
    let ended = wait_for(&mut ws, "ended");
    assert_eq!(ended["reason"], "goal");
    assert_eq!(ended["more"], false);
    assert_eq!(wait_for(&mut ws, "done")["type"], "done");
    let out = child.wait_with_output().unwrap();
    let so = ok(&out);
    assert!(so.contains("goal reached"), "{so}");

    let reader = SessionReader::open(&rec).unwrap();
    let info = reader.info();
    assert_eq!(info.device, "web");
    assert_eq!(info.rate_hz, 90.0);
    assert_eq!(info.labels["coupling"], "pseudo-haptic");
    assert_eq!(info.labels["input_rate_hz"], "90");
    let replay = tandem()
        .arg("replay")
        .arg(&rec)
        .arg("--require-identical")
        .output()
        .unwrap();
    ok(&replay);
    let doctor = tandem().arg("doctor").arg(&rec).output().unwrap();
    let text = ok(&doctor);
    assert!(text.contains("round trip"), "{text}");
    assert!(text.contains("verdict    healthy"), "{text}");
}

#[test]
fn closing_the_page_mid_trial_ends_it_device_silent_with_the_recording_kept() {
    let d = tmp("web-close");
    let rec = d.join("web.mcap");
    let (child, addr) = start(&rec, &["--duration", "60"]);
    let mut ws = connect(&addr);
    let trial = wait_for(&mut ws, "trial")["trial"].clone();
    let start = &trial["scene"]["object"]["start"]["position"];
    let pos: [f64; 3] = std::array::from_fn(|i| start[i].as_f64().unwrap());
    ws.send(Message::text(r#"{"type":"ready","trial":1}"#))
        .unwrap();
    for seq in 0..200 {
        send_pose(&mut ws, seq, pos);
        guidance(&mut ws);
    }
    drop(ws);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(6), "{out:?}");
    let so = String::from_utf8_lossy(&out.stdout);
    assert!(so.contains("ended by device-silent"), "{so}");
    assert!(so.contains("recorded 200 ticks"), "{so}");
    let info = tandem().arg("info").arg(&rec).output().unwrap();
    ok(&info);
    let replay = tandem()
        .arg("replay")
        .arg(&rec)
        .arg("--require-identical")
        .output()
        .unwrap();
    ok(&replay);
}
