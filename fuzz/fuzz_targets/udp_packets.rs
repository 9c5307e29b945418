//! The UDP bridge's packet filter over arbitrary datagram sequences from two peers: every
//! datagram is classified and counted, and a sane stream sent afterwards is served again
//! within `RESYNC_AFTER` packets (no lock-out).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::net::SocketAddr;
use tandem_device::PosePacket;
use tandem_device::{PacketFilter, RESYNC_AFTER, Received};

fuzz_target!(|data: &[u8]| {
    let peers: [SocketAddr; 2] = [
        "127.0.0.1:4000".parse().expect("addr"),
        "127.0.0.1:4001".parse().expect("addr"),
    ];
    let mut f = PacketFilter::default();
    let mut last = (0u32, 0u64);
    // Records: [peer|len] then len bytes; a 64-byte record is patched into a valid packet
    // (its sequence and timestamp kept) so that valid-but-hostile packets are common.
    let mut rest = data;
    while let Some((&head, tail)) = rest.split_first() {
        let len = (head as usize & 0x7f).min(tail.len());
        let (bytes, next) = tail.split_at(len);
        rest = next;
        let peer = peers[(head >> 7) as usize];
        let datagram = if len >= 12 {
            let seq = u32::from_le_bytes(bytes[0..4].try_into().expect("4"));
            let t = u64::from_le_bytes(bytes[4..12].try_into().expect("8"));
            PosePacket {
                seq,
                timestamp_ns: t,
                position: [0.5; 3],
                orientation: [0.0, 0.0, 0.0, 1.0],
                buttons: 0,
            }
            .encode()
            .to_vec()
        } else {
            bytes.to_vec()
        };
        if let Received::Pose(p) = f.classify(&datagram, peer) {
            last = (p.seq, p.timestamp_ns);
        }
    }
    // A sane 1 kHz stream from peer 0, starting after whatever came before.
    // (A device whose clock is about to saturate is not sane: such a stream restarts at 1 ms.)
    let t0 = if last.1 < u64::MAX / 2 {
        last.1 + 1_000_000
    } else {
        1_000_000
    };
    let (mut seq, mut t) = (last.0.wrapping_add(1), t0);
    let mut first_served = None;
    for i in 0..(4 * RESYNC_AFTER) {
        let pkt = PosePacket {
            seq,
            timestamp_ns: t,
            position: [0.5; 3],
            orientation: [0.0, 0.0, 0.0, 1.0],
            buttons: 0,
        };
        if matches!(f.classify(&pkt.encode(), peers[0]), Received::Pose(_)) {
            first_served.get_or_insert(i);
        } else if first_served.is_some() {
            panic!("a sane packet was dropped after the stream was served again");
        }
        seq = seq.wrapping_add(1);
        t += 1_000_000;
    }
    let served = first_served.expect("a sane stream is served again");
    assert!(served <= RESYNC_AFTER, "served only after {served} packets");
});
