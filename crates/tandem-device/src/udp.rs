//! The UDP endpoint of a session.

use crate::protocol::{GuidancePacket, POSE_PACKET_LEN, PosePacket, ProtocolError};
use crate::trial_control;
use std::collections::BTreeMap;
use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

/// Counters of what the bridge received (all monotone).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BridgeStats {
    /// Pose packets accepted.
    pub accepted: u64,
    /// Dropped: wrong length, magic, version, CRC or non-finite values.
    pub malformed: u64,
    /// Dropped: larger than a pose packet.
    pub oversized: u64,
    /// Dropped: sequence number before the last accepted one (serial-number order, so a
    /// sequence that wraps past `u32::MAX` goes on).
    pub out_of_order: u64,
    /// Dropped: same sequence number as the last accepted one.
    pub duplicate: u64,
    /// Dropped: timestamp not after the last accepted one.
    pub stale_time: u64,
    /// Dropped: from another peer than the one the session is serving.
    pub foreign_peer: u64,
    /// Guidance packets sent.
    pub sent: u64,
    /// Times the bridge re-anchored on a new stream: [`RESYNC_AFTER`] consecutive packets
    /// dropped as out of order or stale but consistent among themselves (the device's clock
    /// or sequence jumped, or one poisoned packet was accepted before them).
    pub resynced: u64,
    /// Sequence numbers skipped between consecutive accepted packets of one stream: poses
    /// the device numbered that never arrived (not counted across a resync).
    pub lost: u64,
    /// Gaps in the accepted sequence (each skipping one number or more).
    pub seq_gaps: u64,
}

/// Consecutive self-consistent packets (sequence and timestamp increasing from one to the
/// next) after which a stream the bridge was dropping is taken as the device's: at 1 kHz,
/// 8 ms. A device that goes on sending sane packets is never locked out.
pub const RESYNC_AFTER: u32 = 8;

impl BridgeStats {
    /// The counters by name, as stored with the session (`bridge.<name>` in `session_end`).
    pub fn counters(&self) -> BTreeMap<String, u64> {
        BTreeMap::from([
            ("accepted".to_string(), self.accepted),
            ("malformed".to_string(), self.malformed),
            ("oversized".to_string(), self.oversized),
            ("out_of_order".to_string(), self.out_of_order),
            ("duplicate".to_string(), self.duplicate),
            ("stale_time".to_string(), self.stale_time),
            ("foreign_peer".to_string(), self.foreign_peer),
            ("sent".to_string(), self.sent),
            ("resynced".to_string(), self.resynced),
            ("lost".to_string(), self.lost),
            ("seq_gaps".to_string(), self.seq_gaps),
        ])
    }

    /// All dropped packets.
    pub fn dropped(&self) -> u64 {
        self.malformed
            + self.oversized
            + self.out_of_order
            + self.duplicate
            + self.stale_time
            + self.foreign_peer
    }
}

/// True if sequence number `a` comes after `b` in serial-number order (RFC 1982): within
/// half the `u32` range ahead, so that a sequence wrapping past `u32::MAX` goes on.
pub fn seq_after(a: u32, b: u32) -> bool {
    a != b && a.wrapping_sub(b) < 1 << 31
}

/// The session side of the device bridge: a socket and its [`PacketFilter`].
#[derive(Debug)]
pub struct UdpBridge {
    socket: UdpSocket,
    filter: PacketFilter,
    buf: [u8; 2048],
}

/// What the bridge keeps of the stream it serves, and its counters: which datagrams are
/// poses of that stream (no socket, no clock: a pure state machine, tested on its own).
#[derive(Clone, Debug, Default)]
pub struct PacketFilter {
    peer: Option<SocketAddr>,
    last_seq: Option<u32>,
    last_time: Option<u64>,
    /// The stream of dropped packets that may take over: its peer, last sequence, last
    /// timestamp, packets so far.
    candidate: Option<(SocketAddr, u32, u64, u32)>,
    stats: BridgeStats,
}

/// What a receive produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Received {
    /// A valid, in-order pose.
    Pose(PosePacket),
    /// A datagram was dropped (counted); the reason is given for logs.
    Dropped(DropReason),
    /// Nothing arrived within the timeout.
    Timeout,
    /// A trial-control hello (protocol version 2, [`crate::trial_control`]) from `from`.
    Hello {
        /// Who said it.
        from: SocketAddr,
        /// The protocol version it speaks.
        version: u8,
    },
}

/// Why a datagram was dropped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DropReason {
    /// Larger than a pose packet.
    Oversized(usize),
    /// Failed validation.
    Malformed,
    /// Sequence went backwards.
    OutOfOrder {
        /// Its sequence.
        seq: u32,
        /// Last accepted.
        last: u32,
    },
    /// Same sequence again.
    Duplicate(u32),
    /// Timestamp not increasing.
    StaleTime,
    /// From a second peer.
    ForeignPeer,
}

impl UdpBridge {
    /// Binds `addr` (use `127.0.0.1:PORT`; port 0 picks a free one).
    pub fn bind(addr: SocketAddr) -> io::Result<Self> {
        let socket = UdpSocket::bind(addr)?;
        Ok(UdpBridge {
            socket,
            filter: PacketFilter::default(),
            buf: [0u8; 2048],
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Counters so far.
    pub fn stats(&self) -> BridgeStats {
        self.filter.stats
    }

    /// The device being served (the first peer that sent a valid pose).
    pub fn peer(&self) -> Option<SocketAddr> {
        self.filter.peer
    }

    /// Waits up to `timeout` for one datagram and classifies it.
    pub fn recv(&mut self, timeout: Duration) -> io::Result<Received> {
        self.socket
            .set_read_timeout(Some(timeout.max(Duration::from_micros(1))))?;
        let (n, from) = match self.socket.recv_from(&mut self.buf) {
            Ok(v) => v,
            // A signal (Ctrl-C) interrupting the wait is a time-out: the session loop then
            // sees its interrupt flag and ends the session as `interrupted`, recording closed.
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock
                        | io::ErrorKind::TimedOut
                        | io::ErrorKind::Interrupted
                ) =>
            {
                return Ok(Received::Timeout);
            }
            Err(e) => return Err(e),
        };
        let datagram = &self.buf[..n];
        if datagram.starts_with(&trial_control::HELLO_MAGIC) {
            return Ok(match trial_control::decode_hello(datagram) {
                Ok(version) => Received::Hello { from, version },
                Err(_) => {
                    self.filter.stats.malformed += 1;
                    Received::Dropped(DropReason::Malformed)
                }
            });
        }
        Ok(self.filter.classify(datagram, from))
    }

    /// Sends one trial-control datagram to `to` (a hello's sender or the device served).
    pub fn send_control(&self, datagram: &[u8], to: SocketAddr) -> io::Result<()> {
        self.socket.send_to(datagram, to).map(|_| ())
    }

    /// Sends guidance to the device being served (no-op before the first valid pose).
    pub fn send(&mut self, g: &GuidancePacket) -> io::Result<()> {
        if let Some(peer) = self.filter.peer {
            self.socket.send_to(&g.encode(), peer)?;
            self.filter.stats.sent += 1;
        }
        Ok(())
    }
}

impl PacketFilter {
    /// Counters so far.
    pub fn stats(&self) -> BridgeStats {
        self.stats
    }

    /// Classifies one datagram from `from`: a pose of the stream served, or dropped (and
    /// counted). Never fails, whatever the bytes.
    pub fn classify(&mut self, datagram: &[u8], from: SocketAddr) -> Received {
        let n = datagram.len();
        if n > POSE_PACKET_LEN {
            self.stats.oversized += 1;
            return Received::Dropped(DropReason::Oversized(n));
        }
        let pkt = match PosePacket::decode(datagram) {
            Ok(p) => p,
            Err(ProtocolError::Length { .. })
            | Err(ProtocolError::Magic(_))
            | Err(ProtocolError::Version(_))
            | Err(ProtocolError::Crc { .. })
            | Err(ProtocolError::NonFinite) => {
                self.stats.malformed += 1;
                return Received::Dropped(DropReason::Malformed);
            }
        };
        let foreign = self.peer.is_some_and(|p| p != from);
        let refused = if foreign {
            Some(DropReason::ForeignPeer)
        } else {
            self.out_of_stream(&pkt)
        };
        if let Some(reason) = refused
            && !self.takes_over(&pkt, from)
        {
            match reason {
                DropReason::StaleTime => self.stats.stale_time += 1,
                DropReason::Duplicate(_) => self.stats.duplicate += 1,
                DropReason::ForeignPeer => self.stats.foreign_peer += 1,
                _ => self.stats.out_of_order += 1,
            }
            return Received::Dropped(reason);
        }
        if refused.is_none() {
            self.count_gap(pkt.seq);
        }
        self.candidate = None;
        self.peer = Some(from);
        self.last_seq = Some(pkt.seq);
        self.last_time = Some(pkt.timestamp_ns);
        self.stats.accepted += 1;
        Received::Pose(pkt)
    }

    /// Counts the sequence numbers skipped before `seq`, accepted in order after the last.
    fn count_gap(&mut self, seq: u32) {
        if let Some(last) = self.last_seq {
            let skipped = u64::from(seq.wrapping_sub(last).wrapping_sub(1));
            if skipped > 0 {
                self.stats.lost += skipped;
                self.stats.seq_gaps += 1;
            }
        }
    }

    /// Why `pkt` does not follow the accepted stream, if it does not.
    fn out_of_stream(&self, pkt: &PosePacket) -> Option<DropReason> {
        if let Some(last) = self.last_seq {
            if pkt.seq == last {
                return Some(DropReason::Duplicate(pkt.seq));
            }
            if !seq_after(pkt.seq, last) {
                return Some(DropReason::OutOfOrder { seq: pkt.seq, last });
            }
        }
        match self.last_time {
            Some(t) if pkt.timestamp_ns <= t => Some(DropReason::StaleTime),
            _ => None,
        }
    }

    /// Counts `pkt` from `from` into the candidate stream of dropped packets; true when that
    /// stream has [`RESYNC_AFTER`] consistent packets in a row from one peer and takes over
    /// (counted in `resynced`). A device restarted on another port is served again that way;
    /// while the served device keeps sending, a second one never gets 8 packets in a row.
    fn takes_over(&mut self, pkt: &PosePacket, from: SocketAddr) -> bool {
        let count = match self.candidate {
            Some((peer, seq, t, n))
                if peer == from && seq_after(pkt.seq, seq) && pkt.timestamp_ns > t =>
            {
                n + 1
            }
            _ => 1,
        };
        self.candidate = Some((from, pkt.seq, pkt.timestamp_ns, count));
        let over = count >= RESYNC_AFTER;
        if over {
            self.stats.resynced += 1;
        }
        over
    }
}
