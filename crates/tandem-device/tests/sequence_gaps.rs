//! The bridge counts the sequence numbers that never arrived (`lost`, in `seq_gaps` gaps),
//! for `tandem doctor`; duplicates, reordering and a resync are not losses.
#![allow(clippy::unwrap_used, missing_docs)]

use std::net::SocketAddr;
use tandem_device::PosePacket;
use tandem_device::{PacketFilter, RESYNC_AFTER, Received};

fn packet(seq: u32, t_ms: u64) -> Vec<u8> {
    PosePacket {
        seq,
        timestamp_ns: t_ms * 1_000_000,
        position: [0.5, 0.5, 0.5],
        orientation: [0.0, 0.0, 0.0, 1.0],
        buttons: 0,
    }
    .encode()
    .to_vec()
}

#[test]
fn skipped_sequence_numbers_are_lost_and_nothing_else_is() {
    let from: SocketAddr = "127.0.0.1:9000".parse().unwrap();
    let mut f = PacketFilter::default();
    let mut send = |seq: u32, t: u64| f.classify(&packet(seq, t), from);
    // 1, 2, then 3 and 4 lost, 5, a duplicate 5, an old 4, then 9 (6, 7, 8 lost).
    for (seq, t) in [(1, 1), (2, 2), (5, 5), (5, 6), (4, 7), (9, 9)] {
        send(seq, t);
    }
    let s = f.stats();
    assert_eq!((s.accepted, s.duplicate, s.out_of_order), (4, 1, 1));
    assert_eq!((s.lost, s.seq_gaps), (2 + 3, 2));

    // A device that restarts its sequence is taken back after RESYNC_AFTER packets: the
    // restart is no loss, and an in-order stream after it loses nothing.
    let mut f = PacketFilter::default();
    for k in 0..100u32 {
        f.classify(&packet(1000 + k, u64::from(k)), from);
    }
    for k in 0..(RESYNC_AFTER + 50) {
        let r = f.classify(&packet(k, u64::from(200 + k)), from);
        if k + 1 >= RESYNC_AFTER {
            assert!(matches!(r, Received::Pose(_)), "{k}: {r:?}");
        }
    }
    let s = f.stats();
    assert_eq!(s.resynced, 1);
    assert_eq!((s.lost, s.seq_gaps), (0, 0));
    // A sequence wrapping past u32::MAX goes on without a loss.
    let mut f = PacketFilter::default();
    for (k, seq) in [u32::MAX - 1, u32::MAX, 0, 1].into_iter().enumerate() {
        f.classify(&packet(seq, k as u64 + 1), from);
    }
    assert_eq!((f.stats().accepted, f.stats().lost), (4, 0));
}
