//! The UDP bridge as a session [`Device`]: each valid pose packet becomes a [`TickInput`]
//! (tick = count of poses accepted, time = the packet's timestamp), and each tick's output
//! goes back to the device as a [`GuidancePacket`] answering that pose.

use crate::protocol::{GuidancePacket, PosePacket};
use crate::udp::{BridgeStats, Received, UdpBridge};
use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::time::{Duration, Instant};
use tandem_session::io::PoseMsg;
use tandem_session::runner::{BoxError, Device, DeviceInput};
use tandem_session::{TickInput, TickOutput};

/// How long a receive waits before the loop looks at its interrupt flag again.
pub const POLL: Duration = Duration::from_millis(50);

/// After the first pose, the session ends (`device-silent`) when nothing arrives this long.
pub const SILENCE: Duration = Duration::from_secs(10);

/// A VR engine or haptic driver over UDP, serving one session.
#[derive(Debug)]
pub struct UdpDevice {
    bridge: UdpBridge,
    tick: u64,
    last_rx: Instant,
    answering: Option<PosePacket>,
}

impl UdpDevice {
    /// Binds `addr` (see [`UdpBridge::bind`]).
    pub fn bind(addr: SocketAddr) -> std::io::Result<UdpDevice> {
        Ok(UdpDevice {
            bridge: UdpBridge::bind(addr)?,
            tick: 0,
            last_rx: Instant::now(),
            answering: None,
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.bridge.local_addr()
    }

    /// The bridge's counters.
    pub fn stats(&self) -> BridgeStats {
        self.bridge.stats()
    }
}

/// The session input of a pose packet.
pub fn tick_input(tick: u64, p: &PosePacket) -> TickInput {
    TickInput {
        tick,
        time: p.timestamp_ns as f64 * 1e-9,
        pose: PoseMsg {
            position: p.position,
            orientation: p.orientation,
        },
        velocity: None,
        user_force: None,
        buttons: p.buttons,
    }
}

/// The guidance packet answering pose `p` with the tick's output.
pub fn guidance_packet(p: &PosePacket, out: &TickOutput) -> GuidancePacket {
    GuidancePacket {
        seq: p.seq,
        timestamp_ns: p.timestamp_ns,
        force: out.guidance.force,
        torque: out.guidance.torque,
        authority: out.authority.alpha,
        goal_reached: out.goal_reached,
        input_rejected: !out.accepted,
    }
}

impl Device for UdpDevice {
    fn kind(&self) -> &str {
        "udp"
    }

    fn next(&mut self, _: Option<&TickOutput>) -> Result<DeviceInput, BoxError> {
        Ok(match self.bridge.recv(POLL)? {
            Received::Timeout if self.tick > 0 && self.last_rx.elapsed() > SILENCE => {
                DeviceInput::Ended("device-silent".to_string())
            }
            Received::Timeout | Received::Dropped(_) => DeviceInput::Idle,
            Received::Pose(p) => {
                self.last_rx = Instant::now();
                let input = tick_input(self.tick, &p);
                self.tick += 1;
                self.answering = Some(p);
                DeviceInput::Pose(input)
            }
        })
    }

    fn feedback(&mut self, _: &TickInput, out: &TickOutput) -> Result<(), BoxError> {
        if let Some(p) = self.answering.take() {
            self.bridge.send(&guidance_packet(&p, out))?;
        }
        Ok(())
    }

    fn counters(&self) -> Option<BTreeMap<String, u64>> {
        Some(self.bridge.stats().counters())
    }
}
