//! Property test of the bridge's packet filter over seeded random datagram sequences (issue
//! 15: no lock-out, no panic, every datagram counted). Each case is a random hostile prefix —
//! garbage bytes, truncated and bit-flipped packets, poisoned sequence numbers and timestamps
//! (`u32::MAX`, `u64::MAX`, 0, huge jumps either way), duplicates, a second peer — followed by
//! a sane 1 kHz stream from one device, which must be served again within `RESYNC_AFTER`
//! packets and from then on lose none. `TANDEM_PROPTEST_CASES` sets the case budget
//! (default 100 000; the figure in the issue note was run with 10^6).
#![allow(clippy::unwrap_used, missing_docs)]

use std::net::SocketAddr;
use tandem_device::PosePacket;
use tandem_device::{PacketFilter, RESYNC_AFTER, Received};

/// splitmix64: a small seeded generator (the test needs no crate for it).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

fn pose(seq: u32, t: u64) -> PosePacket {
    PosePacket {
        seq,
        timestamp_ns: t,
        position: [0.5, 0.5, 0.5],
        orientation: [0.0, 0.0, 0.0, 1.0],
        buttons: 0,
    }
}

/// A seq or timestamp a broken device might send.
fn wild(rng: &mut Rng, base: u64, max: u64) -> u64 {
    match rng.below(6) {
        0 => 0,
        1 => max,
        2 => rng.next() & max,
        3 => base.wrapping_add(rng.below(1 << 40)) & max,
        4 => base.wrapping_sub(rng.below(1 << 40)) & max,
        _ => base.wrapping_add(1) & max,
    }
}

/// One hostile datagram.
fn hostile(rng: &mut Rng, seq: u32, t: u64) -> Vec<u8> {
    match rng.below(5) {
        0 => (0..rng.below(200)).map(|_| rng.next() as u8).collect(),
        1 => {
            let mut b = pose(seq, t).encode().to_vec();
            let k = rng.below(b.len() as u64 * 8) as usize;
            b[k / 8] ^= 1 << (k % 8);
            b
        }
        2 => pose(seq, t).encode()[..rng.below(84) as usize].to_vec(),
        _ => {
            let s = wild(rng, u64::from(seq), u64::from(u32::MAX)) as u32;
            pose(s, wild(rng, t, u64::MAX)).encode().to_vec()
        }
    }
}

/// Runs one case; returns the number of sane packets before the device was served again.
fn case(rng: &mut Rng) -> usize {
    let device: SocketAddr = "127.0.0.1:40000".parse().unwrap();
    let other: SocketAddr = "127.0.0.1:40001".parse().unwrap();
    let mut f = PacketFilter::default();
    let (mut seq, mut t) = (rng.next() as u32, rng.below(1 << 50));
    let mut offered = 0u64;
    for _ in 0..rng.below(40) {
        let from = if rng.below(4) == 0 { other } else { device };
        let bytes = if rng.below(3) == 0 {
            seq = seq.wrapping_add(1);
            t += 1_000_000;
            pose(seq, t).encode().to_vec()
        } else {
            hostile(rng, seq, t)
        };
        f.classify(&bytes, from);
        offered += 1;
    }
    // The device (restarted, perhaps, with a new clock and sequence) sends sanely.
    let (mut seq, mut t) = if rng.below(2) == 0 {
        (seq, t)
    } else {
        (rng.next() as u32, rng.below(1 << 50))
    };
    let from = if rng.below(5) == 0 { other } else { device };
    let mut first = None;
    for k in 0..3 * RESYNC_AFTER as usize {
        seq = seq.wrapping_add(1);
        t += 1_000_000;
        let got = f.classify(&pose(seq, t).encode(), from);
        offered += 1;
        match (got, first) {
            (Received::Pose(p), None) => {
                assert_eq!((p.seq, p.timestamp_ns), (seq, t));
                first = Some(k);
            }
            (Received::Pose(_), Some(_)) => {}
            (r, Some(_)) => panic!("sane packet {k} dropped after the device was served: {r:?}"),
            (_, None) => {}
        }
    }
    let s = f.stats();
    assert_eq!(
        s.accepted + s.dropped(),
        offered,
        "every datagram counted: {s:?}"
    );
    first.expect("the sane stream is served")
}

#[test]
fn a_sane_stream_is_served_within_resync_after_packets_whatever_came_before() {
    let cases: u64 = std::env::var("TANDEM_PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100_000);
    let mut rng = Rng(0x7a4d_e11e);
    let mut worst = 0;
    for _ in 0..cases {
        worst = worst.max(case(&mut rng));
    }
    eprintln!(
        "{cases} cases: a sane stream served after at most {} packets",
        worst + 1
    );
    assert!(
        worst < RESYNC_AFTER as usize,
        "served after {} packets",
        worst + 1
    );
}
