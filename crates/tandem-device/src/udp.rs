//! The UDP endpoint of a session.

use crate::protocol::{GuidancePacket, POSE_PACKET_LEN, PosePacket, ProtocolError};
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
    /// Dropped: sequence number lower than the last accepted one.
    pub out_of_order: u64,
    /// Dropped: same sequence number as the last accepted one.
    pub duplicate: u64,
    /// Dropped: timestamp not after the last accepted one.
    pub stale_time: u64,
    /// Dropped: from another peer than the one the session is serving.
    pub foreign_peer: u64,
    /// Guidance packets sent.
    pub sent: u64,
}

impl BridgeStats {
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

/// The session side of the device bridge.
#[derive(Debug)]
pub struct UdpBridge {
    socket: UdpSocket,
    peer: Option<SocketAddr>,
    last_seq: Option<u32>,
    last_time: Option<u64>,
    stats: BridgeStats,
    buf: [u8; 2048],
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
            peer: None,
            last_seq: None,
            last_time: None,
            stats: BridgeStats::default(),
            buf: [0u8; 2048],
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Counters so far.
    pub fn stats(&self) -> BridgeStats {
        self.stats
    }

    /// The device being served (the first peer that sent a valid pose).
    pub fn peer(&self) -> Option<SocketAddr> {
        self.peer
    }

    /// Waits up to `timeout` for one datagram and classifies it.
    pub fn recv(&mut self, timeout: Duration) -> io::Result<Received> {
        self.socket
            .set_read_timeout(Some(timeout.max(Duration::from_micros(1))))?;
        let (n, from) = match self.socket.recv_from(&mut self.buf) {
            Ok(v) => v,
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                return Ok(Received::Timeout);
            }
            Err(e) => return Err(e),
        };
        Ok(self.classify(n, from))
    }

    fn classify(&mut self, n: usize, from: SocketAddr) -> Received {
        if n > POSE_PACKET_LEN {
            self.stats.oversized += 1;
            return Received::Dropped(DropReason::Oversized(n));
        }
        let pkt = match PosePacket::decode(&self.buf[..n]) {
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
        if let Some(p) = self.peer
            && p != from
        {
            self.stats.foreign_peer += 1;
            return Received::Dropped(DropReason::ForeignPeer);
        }
        if let Some(last) = self.last_seq {
            if pkt.seq == last {
                self.stats.duplicate += 1;
                return Received::Dropped(DropReason::Duplicate(pkt.seq));
            }
            if pkt.seq < last {
                self.stats.out_of_order += 1;
                return Received::Dropped(DropReason::OutOfOrder { seq: pkt.seq, last });
            }
        }
        if let Some(t) = self.last_time
            && pkt.timestamp_ns <= t
        {
            self.stats.stale_time += 1;
            return Received::Dropped(DropReason::StaleTime);
        }
        self.peer = Some(from);
        self.last_seq = Some(pkt.seq);
        self.last_time = Some(pkt.timestamp_ns);
        self.stats.accepted += 1;
        Received::Pose(pkt)
    }

    /// Sends guidance to the device being served (no-op before the first valid pose).
    pub fn send(&mut self, g: &GuidancePacket) -> io::Result<()> {
        if let Some(peer) = self.peer {
            self.socket.send_to(&g.encode(), peer)?;
            self.stats.sent += 1;
        }
        Ok(())
    }
}
