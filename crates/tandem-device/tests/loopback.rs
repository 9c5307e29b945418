//! Real sockets on loopback: good and bad datagrams.
#![allow(clippy::unwrap_used, missing_docs)]

use std::net::UdpSocket;
use std::time::Duration;
use tandem_device::udp::{DropReason, Received};
use tandem_device::{GuidancePacket, PosePacket, UdpBridge};

fn pose(seq: u32, t: u64) -> PosePacket {
    PosePacket {
        seq,
        timestamp_ns: t,
        position: [0.5, 0.5, 0.5],
        orientation: [0.0, 0.0, 0.0, 1.0],
        buttons: 0,
    }
}

fn next(b: &mut UdpBridge) -> Received {
    for _ in 0..100 {
        match b.recv(Duration::from_millis(50)).unwrap() {
            Received::Timeout => continue,
            r => return r,
        }
    }
    panic!("nothing received");
}

#[test]
fn bad_packets_are_dropped_and_counted_and_the_bridge_keeps_serving() {
    let mut bridge = UdpBridge::bind("127.0.0.1:0".parse().unwrap()).unwrap();
    let addr = bridge.local_addr().unwrap();
    let dev = UdpSocket::bind("127.0.0.1:0").unwrap();
    dev.set_read_timeout(Some(Duration::from_secs(2))).unwrap();

    dev.send_to(&pose(1, 1_000).encode(), addr).unwrap();
    assert!(matches!(next(&mut bridge), Received::Pose(p) if p.seq == 1));
    bridge
        .send(&GuidancePacket {
            seq: 1,
            timestamp_ns: 1_000,
            force: [1.0, 0.0, 0.0],
            torque: [0.0; 3],
            authority: 1.0,
            goal_reached: false,
            input_rejected: false,
        })
        .unwrap();
    let mut buf = [0u8; 256];
    let (n, _) = dev.recv_from(&mut buf).unwrap();
    let g = GuidancePacket::decode(&buf[..n]).unwrap();
    assert_eq!((g.seq, g.force[0]), (1, 1.0));

    // Garbage, oversized, truncated, duplicate, out-of-order, stale time.
    dev.send_to(b"hello, this is not a pose", addr).unwrap();
    assert_eq!(next(&mut bridge), Received::Dropped(DropReason::Malformed));
    dev.send_to(&[0u8; 1400], addr).unwrap();
    assert!(matches!(
        next(&mut bridge),
        Received::Dropped(DropReason::Oversized(1400))
    ));
    dev.send_to(&pose(2, 2_000).encode()[..40], addr).unwrap();
    assert_eq!(next(&mut bridge), Received::Dropped(DropReason::Malformed));
    dev.send_to(&pose(1, 3_000).encode(), addr).unwrap();
    assert_eq!(
        next(&mut bridge),
        Received::Dropped(DropReason::Duplicate(1))
    );
    dev.send_to(&pose(5, 5_000).encode(), addr).unwrap();
    assert!(matches!(next(&mut bridge), Received::Pose(p) if p.seq == 5));
    dev.send_to(&pose(4, 6_000).encode(), addr).unwrap();
    assert_eq!(
        next(&mut bridge),
        Received::Dropped(DropReason::OutOfOrder { seq: 4, last: 5 })
    );
    dev.send_to(&pose(6, 5_000).encode(), addr).unwrap();
    assert_eq!(next(&mut bridge), Received::Dropped(DropReason::StaleTime));
    // A second device is refused while the first is served.
    let other = UdpSocket::bind("127.0.0.1:0").unwrap();
    other.send_to(&pose(9, 9_000).encode(), addr).unwrap();
    assert_eq!(
        next(&mut bridge),
        Received::Dropped(DropReason::ForeignPeer)
    );
    dev.send_to(&pose(7, 7_000).encode(), addr).unwrap();
    assert!(matches!(next(&mut bridge), Received::Pose(p) if p.seq == 7));

    let s = bridge.stats();
    assert_eq!(s.accepted, 3);
    assert_eq!(
        (
            s.malformed,
            s.oversized,
            s.duplicate,
            s.out_of_order,
            s.stale_time,
            s.foreign_peer
        ),
        (2, 1, 1, 1, 1, 1)
    );
    assert_eq!(s.dropped(), 7);
}
