//! Exit codes that mean something (README table, `src/exit.rs`): each non-zero case of the
//! table, produced by the real binary the way a user's script would meet it.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::process::{Command, Output, Stdio};

fn code(o: &Output) -> i32 {
    o.status.code().expect("exited, not killed")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A wall across the whole workspace: start and goal are each in their own place, and no
/// border joins them.
const WALLED_OFF: &str = r#"
name = "walled-off"

[workspace]
min = [0.0, 0.0, 0.0]
max = [4.0, 4.0, 2.0]

[octree]
min_cell = 0.25

[[obstacles]]
name = "wall"
shape = { kind = "box", half_extents = [0.2, 2.0, 1.0] }
pose = { position = [2.0, 2.0, 1.0] }

[[objects]]
name = "cube"
shape = { kind = "box", half_extents = [0.1, 0.1, 0.1] }
start = { position = [0.8, 2.0, 1.0] }
goal = { position = [3.2, 2.0, 1.0] }
"#;

#[test]
fn plan_without_a_path_exits_4_and_says_so() {
    let d = tmp("exit-plan");
    let scene = d.join("walled.toml");
    std::fs::write(&scene, WALLED_OFF).unwrap();
    let o = tandem()
        .args(["plan", "--scene"])
        .arg(&scene)
        .output()
        .unwrap();
    assert_eq!(code(&o), 4, "{}", text(&o));
    assert!(text(&o).contains("success: false"), "{}", text(&o));
    let o = tandem()
        .args(["plan", "--scene", "experiments/scenes/env1.toml"])
        .output()
        .unwrap();
    assert_eq!(code(&o), 0, "{}", text(&o));
}

#[test]
fn recovering_nothing_exits_5_and_a_bad_input_exits_1() {
    let d = tmp("exit-recover");
    // The MCAP magic and nothing else: a recorder killed before its first chunk.
    let input = d.join("magic-only.mcap");
    std::fs::write(&input, b"\x89MCAP0\r\n").unwrap();
    let o = tandem()
        .arg("recover")
        .arg(&input)
        .arg(d.join("out.mcap"))
        .output()
        .unwrap();
    assert!(matches!(code(&o), 1 | 5), "code {}: {}", code(&o), text(&o));
    assert_ne!(code(&o), 0, "{}", text(&o));
    let o = tandem()
        .args(["scene", "check", "no-such-scene.toml"])
        .output()
        .unwrap();
    assert_eq!(code(&o), 1, "{}", text(&o));
    let o = tandem().args(["plan", "--no-such-flag"]).output().unwrap();
    assert_eq!(code(&o), 2, "{}", text(&o));
}

#[test]
fn a_recording_cut_before_its_first_tick_replays_as_an_error_not_as_identical() {
    let d = tmp("exit-replay");
    let rec = d.join("trial.mcap");
    sim_run(&rec, &["--duration", "0.5"]);
    let bytes = std::fs::read(&rec).unwrap();
    // Cut after each record in turn: the first cut that recovers anything keeps
    // `/session/info` (flushed first) but no tick yet.
    for (k, end) in record_ends(&bytes).into_iter().enumerate() {
        let cut = d.join(format!("cut{k}.mcap"));
        std::fs::write(&cut, &bytes[..end]).unwrap();
        let fixed = d.join(format!("fixed{k}.mcap"));
        let o = tandem()
            .arg("recover")
            .arg(&cut)
            .arg(&fixed)
            .output()
            .unwrap();
        if code(&o) == 5 {
            assert!(text(&o).contains("recovered 0 messages"), "{}", text(&o));
            continue;
        }
        assert_eq!(code(&o), 0, "{}", text(&o));
        let o = tandem().arg("replay").arg(&fixed).output().unwrap();
        assert_eq!(code(&o), 1, "{}", text(&o));
        assert!(text(&o).contains("nothing to replay"), "{}", text(&o));
        assert!(!text(&o).contains("Bit-identical"), "{}", text(&o));
        return;
    }
    panic!("no cut of the recording recovered anything");
}

/// Where each MCAP record ends, up to the data end (records are `opcode u8, length u64 LE,
/// body` after the 8-byte magic; opcode 0x0F is the data end).
fn record_ends(bytes: &[u8]) -> Vec<usize> {
    let mut ends = Vec::new();
    let mut at = 8;
    while at + 9 <= bytes.len() && bytes[at] != 0x0F {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        at += 9 + len;
        ends.push(at);
    }
    ends
}

#[test]
fn a_device_that_goes_silent_ends_the_run_with_exit_6_and_keeps_the_recording() {
    let d = tmp("exit-silent");
    let rec = d.join("silent.mcap");
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let session = tandem()
        .args(["run", "--quiet", "--device", "udp", "--duration", "60"])
        .arg("--bind")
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
        .args(["--port", &port.to_string(), "--start", "0.6", "3.2", "1.0"])
        .args(["--ticks", "50"])
        .output()
        .unwrap();
    assert!(client.status.success(), "client: {}", text(&client));
    let out = session.wait_with_output().unwrap();
    assert_eq!(code(&out), 6, "{}", text(&out));
    assert!(text(&out).contains("device-silent"), "{}", text(&out));
    let o = tandem().arg("info").arg(&rec).output().unwrap();
    assert_eq!(code(&o), 0, "{}", text(&o));
}

/// Runs `tandem args`, killed (and failed) if it has not ended within 20 s.
fn run_bounded(args: &[&std::ffi::OsStr]) -> Output {
    let mut child = tandem()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
    while child.try_wait().unwrap().is_none() {
        if std::time::Instant::now() > deadline {
            child.kill().unwrap();
            panic!("tandem {args:?} did not end within 20 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn fifos_and_devices_given_as_inputs_are_refused_at_once() {
    let d = tmp("exit-fifo");
    let fifo = d.join("input.fifo");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let zero = std::path::Path::new("/dev/zero");
    let rec = d.join("never.mcap");
    let cases: [Vec<&std::ffi::OsStr>; 5] = [
        vec!["scene".as_ref(), "check".as_ref(), fifo.as_os_str()],
        vec![
            "run".as_ref(),
            "--record".as_ref(),
            rec.as_os_str(),
            "--config".as_ref(),
            fifo.as_os_str(),
        ],
        vec![
            "run".as_ref(),
            "--record".as_ref(),
            rec.as_os_str(),
            "--script".as_ref(),
            zero.as_os_str(),
        ],
        vec![
            "replay".as_ref(),
            "recordings/golden/env1-fig11a.mcap".as_ref(),
            "--config".as_ref(),
            zero.as_os_str(),
        ],
        vec!["experiment".as_ref(), fifo.as_os_str()],
    ];
    for args in cases {
        let o = run_bounded(&args);
        assert_eq!(code(&o), 1, "{args:?}: {}", text(&o));
        assert!(
            text(&o).contains("not a regular file"),
            "{args:?}: {}",
            text(&o)
        );
    }
}
