//! The UDP bridge as a session [`Device`]: each valid pose packet becomes a [`TickInput`]
//! (tick = count of poses accepted, time = the packet's timestamp less the first accepted
//! one's: [`DeviceClock`]), and each tick's output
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
    clock: DeviceClock,
}

impl UdpDevice {
    /// Binds `addr` (see [`UdpBridge::bind`]).
    pub fn bind(addr: SocketAddr) -> std::io::Result<UdpDevice> {
        Ok(UdpDevice {
            bridge: UdpBridge::bind(addr)?,
            tick: 0,
            last_rx: Instant::now(),
            answering: None,
            clock: DeviceClock::default(),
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

/// How the device's clock maps to session time: session time starts at the first accepted
/// pose, whatever the device's clock read then (a VR app's clock at 40 s, Unix nanoseconds).
/// Kept in `session_end` (`bridge.clock_offset_ns`, `bridge.clock_anchor_unix_ns`: the wall
/// clock when that pose was accepted), so that a recording can be aligned with other devices
/// of the lab: `device time = session time + offset`, `wall time ≈ anchor + session time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DeviceClock {
    /// The device's timestamp of the first accepted pose, ns.
    pub offset_ns: Option<u64>,
    /// Unix time when it was accepted, ns.
    pub anchor_unix_ns: Option<u64>,
}

impl DeviceClock {
    /// Session time of a device timestamp, s (the first one call fixes the offset). A later
    /// timestamp before the first (a device clock that jumped back) gives a negative time,
    /// which the stack refuses as time going backwards, as it would the raw timestamp.
    pub fn session_time(&mut self, timestamp_ns: u64) -> f64 {
        let t0 = *self.offset_ns.get_or_insert_with(|| {
            self.anchor_unix_ns = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .ok()
                .and_then(|d| u64::try_from(d.as_nanos()).ok());
            timestamp_ns
        });
        (i128::from(timestamp_ns) - i128::from(t0)) as f64 * 1e-9
    }

    /// The mapping as `session_end` counters.
    pub fn counters(&self) -> impl Iterator<Item = (String, u64)> {
        [
            ("clock_offset_ns", self.offset_ns),
            ("clock_anchor_unix_ns", self.anchor_unix_ns),
        ]
        .into_iter()
        .filter_map(|(k, v)| Some((k.to_string(), v?)))
    }
}

/// The session input of a pose packet at session time `time` (see [`DeviceClock`]).
pub fn tick_input(tick: u64, time: f64, p: &PosePacket) -> TickInput {
    TickInput {
        tick,
        time,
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
                let time = self.clock.session_time(p.timestamp_ns);
                let input = tick_input(self.tick, time, &p);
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
        let mut c = self.bridge.stats().counters();
        c.extend(self.clock.counters());
        Some(c)
    }
}
