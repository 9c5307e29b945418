//! Session time starts at the first accepted pose whatever the device's clock reads (a VR
//! app's clock at 40 s, Unix nanoseconds); the mapping is kept in `session_end`. Such a
//! device used to get a trial of one tick (Unix time: ended by duration at once).
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::net::UdpSocket;
use std::time::Duration;
use tandem_device::PosePacket;
use tandem_recording::SessionReader;

#[test]
fn a_device_clock_in_unix_nanoseconds_gives_a_trial_of_the_full_duration() {
    let d = tmp("device-clock");
    let rec = d.join("udp.mcap");
    let mut cmd = tandem();
    cmd.args(["run", "--quiet", "--device", "udp", "--bind", "127.0.0.1:0"])
        .args(["--duration", "2", "--record"])
        .arg(&rec);
    let (child, addr) = spawn_listening(&mut cmd, "udp://");
    let dev = UdpSocket::bind("127.0.0.1:0").unwrap();
    dev.set_read_timeout(Some(Duration::from_millis(500)))
        .unwrap();
    let t0: u64 = 1_766_500_000_000_000_000; // December 2025, in Unix nanoseconds
    let mut buf = [0u8; 256];
    let mut answered = 0;
    for seq in 0..3000u32 {
        let p = PosePacket {
            seq,
            timestamp_ns: t0 + u64::from(seq) * 1_000_000,
            position: [0.6, 3.2, 1.0],
            orientation: [0.0, 0.0, 0.0, 1.0],
            buttons: 0,
        };
        dev.send_to(&p.encode(), &addr).unwrap();
        if dev.recv_from(&mut buf).is_err() {
            break; // the session ended
        }
        answered += 1;
    }
    let out = child.wait_with_output().unwrap();
    let so = ok(&out);
    assert!(so.contains("ended by duration"), "{so}");
    assert!(
        (2000..=2002).contains(&answered),
        "{answered} poses answered"
    );
    let mut r = SessionReader::open(&rec).unwrap();
    let first = r.next_tick().unwrap().unwrap();
    assert_eq!(first.input.unwrap().time, 0.0);
    drop(r);
    let end = session_end(&rec);
    assert_eq!(end["bridge.clock_offset_ns"], t0.to_string());
    let anchor: u64 = end["bridge.clock_anchor_unix_ns"].parse().unwrap();
    assert!(
        anchor > t0,
        "the wall clock when the first pose came: {anchor}"
    );
}
