//! Real sockets on loopback: good and bad datagrams.
#![allow(clippy::unwrap_used, missing_docs)]

use std::net::UdpSocket;
use std::time::Duration;
use tandem_device::{DropReason, Received};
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

/// Sends `packets` from `dev` and returns what the bridge made of each.
fn feed(bridge: &mut UdpBridge, dev: &UdpSocket, packets: &[PosePacket]) -> Vec<Received> {
    let addr = bridge.local_addr().unwrap();
    packets
        .iter()
        .map(|p| {
            dev.send_to(&p.encode(), addr).unwrap();
            next(bridge)
        })
        .collect()
}

/// A 1 kHz stream of `n` poses from sequence `seq` and time `t` (ns).
fn stream(seq: u32, t: u64, n: u32) -> Vec<PosePacket> {
    (0..n)
        .map(|k| pose(seq.wrapping_add(k), t + u64::from(k) * 1_000_000))
        .collect()
}

/// Index of the first packet accepted, if any.
fn first_pose(r: &[Received]) -> Option<usize> {
    r.iter().position(|x| matches!(x, Received::Pose(_)))
}

fn bridge_and_device() -> (UdpBridge, UdpSocket) {
    let bridge = UdpBridge::bind("127.0.0.1:0".parse().unwrap()).unwrap();
    (bridge, UdpSocket::bind("127.0.0.1:0").unwrap())
}

#[test]
fn a_poisoned_sequence_number_does_not_lock_the_device_out() {
    let (mut bridge, dev) = bridge_and_device();
    let sane = stream(10, 1_000_000_000, 5);
    assert_eq!(first_pose(&feed(&mut bridge, &dev, &sane)), Some(0));
    // A valid packet with sequence 0xFFFFFFFF is behind 14 in serial-number order: dropped,
    // and the stream goes on.
    let r = feed(&mut bridge, &dev, &[pose(u32::MAX, 1_005_500_000)]);
    assert!(matches!(
        r[0],
        Received::Dropped(DropReason::OutOfOrder { .. })
    ));
    // One almost half the range ahead is accepted; the sane stream then takes over again.
    let r = feed(&mut bridge, &dev, &[pose(0x7fff_0000, 1_006_000_000)]);
    assert!(matches!(r[0], Received::Pose(_)));
    let r = feed(&mut bridge, &dev, &stream(15, 1_007_000_000, 20));
    let k = first_pose(&r).expect("the sane stream is taken back");
    assert_eq!(k + 1, tandem_device::RESYNC_AFTER as usize);
    assert!(r[k..].iter().all(|x| matches!(x, Received::Pose(_))));
    assert_eq!(bridge.stats().resynced, 1);
}

#[test]
fn a_sequence_wrapping_past_u32_max_goes_on() {
    let (mut bridge, dev) = bridge_and_device();
    let r = feed(&mut bridge, &dev, &stream(u32::MAX - 2, 1_000_000_000, 6));
    assert!(r.iter().all(|x| matches!(x, Received::Pose(_))), "{r:?}");
    assert_eq!(bridge.stats().resynced, 0);
}

#[test]
fn a_poisoned_or_jumping_timestamp_does_not_lock_the_device_out() {
    let (mut bridge, dev) = bridge_and_device();
    feed(&mut bridge, &dev, &stream(1, 1_000_000_000, 3));
    // One packet stamped u64::MAX is accepted by the bridge (the session refuses it)...
    let r = feed(&mut bridge, &dev, &[pose(4, u64::MAX)]);
    assert!(matches!(r[0], Received::Pose(_)));
    // ...and the sane stream that follows resumes within RESYNC_AFTER packets (8 ms).
    let r = feed(&mut bridge, &dev, &stream(5, 1_004_000_000, 12));
    assert_eq!(
        first_pose(&r),
        Some(tandem_device::RESYNC_AFTER as usize - 1)
    );
    // A clock that jumps back 0.3 s and goes on from there is taken too.
    let r = feed(&mut bridge, &dev, &stream(17, 716_000_000, 12));
    assert_eq!(
        first_pose(&r),
        Some(tandem_device::RESYNC_AFTER as usize - 1)
    );
    assert_eq!(bridge.stats().resynced, 2);
    // Stray out-of-order packets alone never take over.
    let mut mixed = Vec::new();
    for k in 0..20u32 {
        mixed.push(pose(29 + k, 729_000_000 + u64::from(k) * 1_000_000));
        mixed.push(pose(3, 1_000 + u64::from(k))); // stale, inconsistent with the stream
    }
    let r = feed(&mut bridge, &dev, &mixed);
    for (k, x) in r.iter().enumerate() {
        assert_eq!(
            matches!(x, Received::Pose(_)),
            k % 2 == 0,
            "packet {k}: {x:?}"
        );
    }
    assert_eq!(bridge.stats().resynced, 2);
}
