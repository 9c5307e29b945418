//! The operator station on loopback, with a real WebSocket client: the page's files, one
//! operator at a time, the trial flow (Ready, poses, guidance, closing), and hostile input
//! (garbage frames, oversized frames, floods, a second page).
#![allow(clippy::unwrap_used, missing_docs)]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tandem_device::{
    Coupling, EVENT_QUEUE, MAX_MESSAGE, SceneView, TrialInfo, WebDevice, WebStation,
};
use tandem_device::{GuidancePacket, PosePacket};
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_session::{Device, DeviceInput};
use tandem_session::{SessionConfig, SessionStack, TickOutput};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

type Client = WebSocket<MaybeTlsStream<TcpStream>>;

fn model() -> Arc<EnvironmentModel> {
    let text = include_str!("../../../experiments/scenes/env1.toml");
    let scene = Scene::parse_str("env1.toml", text).unwrap();
    Arc::new(EnvironmentModel::build(scene, &BuildOptions::default()).unwrap())
}

fn trial(model: &EnvironmentModel, index: u32) -> TrialInfo {
    TrialInfo {
        study: None,
        participant: None,
        index,
        total: 3,
        condition: None,
        practice: false,
        instructions: "Bring the cube to the green ghost.".into(),
        coupling: Coupling::PseudoHaptic,
        coupling_gain: 0.025,
        coupling_gain_rot: 2.0,
        input_rate_hz: 90.0,
        duration_s: 30.0,
        force_limit_n: 10.0,
        torque_limit_nm: 0.5,
        overlay: true,
        scene: SceneView::new(model, "cube").unwrap(),
    }
}

fn station() -> Arc<WebStation> {
    WebStation::bind("127.0.0.1:0".parse().unwrap()).unwrap()
}

fn connect(addr: SocketAddr) -> Client {
    let (mut ws, _) = tungstenite::connect(format!("ws://{addr}/ws")).unwrap();
    if let MaybeTlsStream::Plain(s) = ws.get_mut() {
        s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    }
    ws
}

/// The next text message's JSON (binary frames are skipped).
fn next_json(ws: &mut Client) -> serde_json::Value {
    loop {
        match ws.read().unwrap() {
            Message::Text(t) => return serde_json::from_str(&t).unwrap(),
            Message::Binary(_) => continue,
            other => panic!("unexpected {other:?}"),
        }
    }
}

fn http_get(addr: SocketAddr, request: &str) -> String {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    s.write_all(request.as_bytes()).unwrap();
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    String::from_utf8_lossy(&out).to_string()
}

fn pose(seq: u32, t_ns: u64) -> PosePacket {
    PosePacket {
        seq,
        timestamp_ns: t_ns,
        position: [0.5, 3.0, 0.5],
        orientation: [0.0, 0.0, 0.0, 1.0],
        buttons: 0,
    }
}

/// Asks the device until it has something other than `Idle` (or `limit` passes).
fn next_input(dev: &mut WebDevice, limit: Duration) -> DeviceInput {
    let start = Instant::now();
    while start.elapsed() < limit {
        match dev.next(None).unwrap() {
            DeviceInput::Idle => continue,
            other => return other,
        }
    }
    DeviceInput::Idle
}

/// Lets the device take events until `limit` passes.
fn pump(dev: &mut WebDevice, limit: Duration) {
    let start = Instant::now();
    while start.elapsed() < limit {
        let _ = dev.next(None).unwrap();
    }
}

#[test]
fn the_page_and_its_files_are_served_and_bad_requests_refused() {
    let st = station();
    let a = st.local_addr();
    let index = http_get(a, "GET / HTTP/1.1\r\nHost: x\r\n\r\n");
    assert!(index.starts_with("HTTP/1.1 200 OK"), "{index}");
    assert!(index.contains("text/html"), "{index}");
    assert!(index.to_lowercase().contains("<!doctype html"), "{index}");
    let missing = http_get(a, "GET /no-such-file.js HTTP/1.1\r\n\r\n");
    assert!(missing.starts_with("HTTP/1.1 404"), "{missing}");
    let up = http_get(a, "GET /../../etc/passwd HTTP/1.1\r\n\r\n");
    assert!(up.starts_with("HTTP/1.1 400"), "{up}");
    let post = http_get(a, "POST / HTTP/1.1\r\nContent-Length: 0\r\n\r\n");
    assert!(post.starts_with("HTTP/1.1 405"), "{post}");
    let garbage = http_get(a, "\x00\x01\x02 not http at all\r\n\r\n");
    assert!(garbage.starts_with("HTTP/1.1 400"), "{garbage}");
    let plain_ws = http_get(a, "GET /ws HTTP/1.1\r\n\r\n");
    assert!(plain_ws.starts_with("HTTP/1.1 426"), "{plain_ws}");
    // A head that never ends is cut at 16 KiB, not read forever.
    let huge = format!("GET / HTTP/1.1\r\nX: {}\r\n", "a".repeat(40_000));
    let r = http_get(a, &huge);
    assert!(r.is_empty() || r.starts_with("HTTP/1.1 431"), "{r}");
}

#[test]
fn a_second_page_is_refused_with_a_message_and_the_first_keeps_the_station() {
    let st = station();
    let mut first = connect(st.local_addr());
    assert_eq!(next_json(&mut first)["type"], "welcome");
    let mut second = connect(st.local_addr());
    let refused = next_json(&mut second);
    assert_eq!(refused["type"], "refused");
    assert!(
        refused["reason"]
            .as_str()
            .unwrap()
            .contains("already connected")
    );
    assert!(matches!(
        second.read(),
        Ok(Message::Close(_)) | Err(tungstenite::Error::ConnectionClosed)
    ));
    assert_eq!(st.stats().refused_peers, 1);
    // The first page still gets what is published.
    let m = model();
    let _dev = WebDevice::new(Arc::clone(&st), Arc::clone(&m), &trial(&m, 1));
    let t = next_json(&mut first);
    assert_eq!(t["type"], "trial");
    assert_eq!(t["trial"]["index"], 1);
    assert_eq!(t["trial"]["coupling"], "pseudo-haptic");
    assert_eq!(t["trial"]["scene"]["object"]["name"], "cube");
    assert!(
        !t["trial"]["scene"]["obstacles"]
            .as_array()
            .unwrap()
            .is_empty()
    );
}

#[test]
fn poses_count_after_ready_and_each_is_answered_with_guidance() {
    let st = station();
    let m = model();
    let mut dev = WebDevice::new(Arc::clone(&st), Arc::clone(&m), &trial(&m, 2));
    let mut ws = connect(st.local_addr());
    assert_eq!(next_json(&mut ws)["type"], "welcome");
    assert_eq!(
        next_json(&mut ws)["type"],
        "trial",
        "a page that connects late is told the trial"
    );

    // Before Ready poses are ignored.
    ws.send(Message::binary(pose(0, 1).encode().to_vec()))
        .unwrap();
    pump(&mut dev, Duration::from_millis(200));
    // Ready for another trial is ignored too.
    ws.send(Message::text(r#"{"type":"ready","trial":7}"#))
        .unwrap();
    ws.send(Message::binary(pose(1, 2).encode().to_vec()))
        .unwrap();
    pump(&mut dev, Duration::from_millis(200));
    assert!(matches!(dev.next(None).unwrap(), DeviceInput::Idle));

    ws.send(Message::text(r#"{"type":"ready","trial":2}"#))
        .unwrap();
    ws.send(Message::binary(pose(0, 1_000).encode().to_vec()))
        .unwrap();
    let DeviceInput::Pose(input) = next_input(&mut dev, Duration::from_secs(5)) else {
        panic!("no pose after Ready");
    };
    assert_eq!(input.tick, 0);
    assert_eq!(
        input.time, 0.0,
        "session time starts at the first accepted pose"
    );

    let mut stack = SessionStack::new(Arc::clone(&m), "cube", SessionConfig::default(), 1).unwrap();
    let mut out = TickOutput::default();
    stack.tick(&input, &mut out);
    dev.feedback(&input, &out).unwrap();
    let g = loop {
        if let Message::Binary(b) = ws.read().unwrap() {
            break GuidancePacket::decode(&b).unwrap();
        }
    };
    assert_eq!((g.seq, g.timestamp_ns), (0, 1_000));
    assert_eq!(g.force, out.guidance.force);
    assert_eq!(g.authority, out.authority.alpha);
    let state = next_json(&mut ws);
    assert_eq!(state["type"], "state");
    assert!(
        state["plan"].as_array().is_some_and(|p| !p.is_empty()),
        "{state}"
    );
    assert_eq!(state["moving"][0]["name"], "O4");

    // Garbage after Ready: counted by the same filter as UDP, never a tick.
    ws.send(Message::binary(b"not a pose".to_vec())).unwrap();
    ws.send(Message::binary(vec![0u8; 200])).unwrap();
    ws.send(Message::binary(pose(0, 1_000).encode().to_vec()))
        .unwrap();
    ws.send(Message::text("{not json")).unwrap();
    ws.send(Message::text(
        r#"{"type":"rtt","samples_ms":[1.5,2.5,"x"]}"#,
    ))
    .unwrap();
    ws.send(Message::text(r#"{"type":"rtt","samples_ms":[1.5,2.5]}"#))
        .unwrap();
    pump(&mut dev, Duration::from_millis(300));
    let c = dev.counters().unwrap();
    assert_eq!(c["malformed"], 1);
    assert_eq!(c["oversized"], 1);
    assert_eq!(c["duplicate"], 1);
    assert_eq!(c["before_ready"], 2);
    assert_eq!(c["web_bad_control"], 2);
    assert_eq!(dev.round_trips().take(), vec![1.5, 2.5]);

    // Closing the page mid-trial ends it at once as device-silent.
    ws.close(None).unwrap();
    let _ = ws.flush();
    assert_eq!(
        next_input(&mut dev, Duration::from_secs(5)),
        DeviceInput::Ended(tandem_session::DeviceEnd::Silent)
    );
}

#[test]
fn a_page_gone_before_ready_leaves_the_trial_waiting_for_the_next_page() {
    let st = station();
    let m = model();
    let mut dev = WebDevice::new(Arc::clone(&st), Arc::clone(&m), &trial(&m, 1));
    let mut ws = connect(st.local_addr());
    assert_eq!(next_json(&mut ws)["type"], "welcome");
    drop(ws);
    pump(&mut dev, Duration::from_millis(300));
    // A reload: the new page is told the same trial and can start it.
    let mut again = connect(st.local_addr());
    assert_eq!(next_json(&mut again)["type"], "welcome");
    assert_eq!(next_json(&mut again)["trial"]["index"], 1);
    again
        .send(Message::text(r#"{"type":"ready","trial":1}"#))
        .unwrap();
    again
        .send(Message::binary(pose(0, 5).encode().to_vec()))
        .unwrap();
    assert!(matches!(
        next_input(&mut dev, Duration::from_secs(5)),
        DeviceInput::Pose(_)
    ));
}

#[test]
fn a_flood_is_dropped_at_a_bounded_queue_and_an_oversized_frame_closes_the_page() {
    let st = station();
    let m = model();
    let mut dev = WebDevice::new(Arc::clone(&st), Arc::clone(&m), &trial(&m, 1));
    let mut ws = connect(st.local_addr());
    ws.send(Message::text(r#"{"type":"ready","trial":1}"#))
        .unwrap();
    // Nobody takes events while the page floods.
    for k in 0..(EVENT_QUEUE as u32 * 8) {
        ws.send(Message::binary(pose(k, u64::from(k) + 1).encode().to_vec()))
            .unwrap();
    }
    let start = Instant::now();
    while st.stats().flood_dropped == 0 && start.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(st.stats().flood_dropped > 0, "{:?}", st.stats());
    // The session takes what got through; the rest was dropped at the queue, never stored.
    let mut poses = 0u64;
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(2) {
        if let DeviceInput::Pose(_) = dev.next(None).unwrap() {
            poses += 1;
        }
    }
    let sent = u64::from(EVENT_QUEUE as u32 * 8);
    assert!(
        poses > 0 && poses + st.stats().flood_dropped <= sent,
        "{poses} {:?}",
        st.stats()
    );

    // A frame over the limit closes the connection (counted); the trial ends.
    let _ = ws.send(Message::binary(vec![0u8; MAX_MESSAGE + 1]));
    assert_eq!(
        next_input(&mut dev, Duration::from_secs(5)),
        DeviceInput::Ended(tandem_session::DeviceEnd::Silent)
    );
    assert_eq!(st.stats().protocol_closed, 1);
}
