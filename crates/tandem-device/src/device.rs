//! The UDP bridge as a session [`Device`]: each valid pose packet becomes a [`TickInput`]
//! (tick = count of poses accepted, time = the packet's timestamp less the first accepted
//! one's: [`DeviceClock`]), and each tick's output
//! goes back to the device as a [`GuidancePacket`] answering that pose.

use crate::protocol::{GuidancePacket, PosePacket};
use crate::trial_control::{self, ButtonWatch, TrialEnd, TrialStart};
use crate::udp::{BridgeStats, Received, UdpBridge};
use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::time::{Duration, Instant};
use tandem_session::PoseMsg;
use tandem_session::{BoxError, Device, DeviceEnd, DeviceInput, EndReason, ParticipantEnd};
use tandem_session::{TickInput, TickOutput};

/// How long a receive waits before the loop looks at its interrupt flag again.
pub const RECEIVE_POLL: Duration = Duration::from_millis(50);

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
    control: TrialControl,
}

/// What the device knows of trial control (protocol version 2): the trial message, which
/// peer said hello, the buttons, the counts.
#[derive(Debug, Default)]
struct TrialControl {
    /// The trial message, framed (`None`: `tandem run` with no trial to tell).
    trial: Option<(u32, u32, Vec<u8>)>,
    /// The last peer that said hello.
    peer: Option<SocketAddr>,
    watch: ButtonWatch,
    pending: Option<ParticipantEnd>,
    hellos: u64,
    trial_sent: u64,
    end_sent: u64,
}

/// How many times the end message is sent (a datagram may be lost; repeats are equal).
pub const END_REPEATS: u32 = 3;

impl UdpDevice {
    /// Binds `addr` (see [`UdpBridge::bind`]).
    pub fn bind(addr: SocketAddr) -> std::io::Result<UdpDevice> {
        Ok(UdpDevice {
            bridge: UdpBridge::bind(addr)?,
            tick: 0,
            last_rx: Instant::now(),
            answering: None,
            clock: DeviceClock::default(),
            control: TrialControl::default(),
        })
    }

    /// Tells a device that says hello (protocol version 2) about `trial`; refused when its
    /// message is too long for one datagram.
    pub fn with_trial(
        mut self,
        trial: &TrialStart,
    ) -> Result<UdpDevice, trial_control::ControlError> {
        let framed = trial_control::encode_control(trial_control::TRIAL_MAGIC, trial)?;
        self.control.trial = Some((trial.trial, trial.trials, framed));
        Ok(self)
    }

    /// True when the device served said hello: its buttons mean something and it is told
    /// the end.
    fn speaks_control(&self) -> bool {
        self.control.peer.is_some() && self.control.peer == self.bridge.peer()
    }

    /// Answers a hello with the trial message: any peer before the first pose, then only
    /// the device served (a stranger cannot make the session send for it).
    fn on_hello(&mut self, from: SocketAddr) -> std::io::Result<()> {
        self.control.hellos += 1;
        if self.bridge.peer().is_some_and(|p| p != from) {
            return Ok(());
        }
        self.control.peer = Some(from);
        if let Some((_, _, framed)) = &self.control.trial {
            self.bridge.send_control(framed, from)?;
            self.control.trial_sent += 1;
        }
        Ok(())
    }

    fn on_pose(&mut self, p: PosePacket) -> DeviceInput {
        self.last_rx = Instant::now();
        let time = self.clock.session_time(p.timestamp_ns);
        let input = tick_input(self.tick, time, &p);
        self.tick += 1;
        self.answering = Some(p);
        if self.speaks_control() {
            self.control.pending = self.control.watch.press(p.buttons);
        }
        DeviceInput::Pose(input)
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
        if let Some(end) = self.control.pending.take() {
            return Ok(DeviceInput::Participant(end));
        }
        Ok(match self.bridge.recv(RECEIVE_POLL)? {
            Received::Timeout if self.tick > 0 && self.last_rx.elapsed() > SILENCE => {
                DeviceInput::Ended(DeviceEnd::Silent)
            }
            Received::Timeout | Received::Dropped(_) => DeviceInput::Idle,
            Received::Hello { from, .. } => {
                self.on_hello(from)?;
                DeviceInput::Idle
            }
            Received::Pose(p) => self.on_pose(p),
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
        let t = &self.control;
        c.extend([
            ("hellos".to_string(), t.hellos),
            ("trial_sent".to_string(), t.trial_sent),
            ("end_sent".to_string(), t.end_sent),
        ]);
        Some(c)
    }

    /// Tells a device that said hello how the trial ended ([`END_REPEATS`] times; a send
    /// that fails is not retried: the recording is what counts).
    fn session_ended(&mut self, ended_by: &EndReason, last: &TickOutput, ticks: u64) {
        let (Some(peer), true) = (self.control.peer, self.speaks_control() || self.tick == 0)
        else {
            return;
        };
        let (trial, trials) = self.control.trial.as_ref().map_or((1, 1), |t| (t.0, t.1));
        let end = TrialEnd {
            protocol: trial_control::CONTROL_VERSION,
            trial,
            reason: tandem_recording::EndReason::from(*ended_by).to_string(),
            goal_reached: last.goal_reached,
            ticks,
            duration_s: last.time,
            more: trial < trials,
        };
        let Ok(framed) = trial_control::encode_control(trial_control::END_MAGIC, &end) else {
            return;
        };
        for _ in 0..END_REPEATS {
            if self.bridge.send_control(&framed, peer).is_ok() {
                self.control.end_sent += 1;
            }
        }
    }
}
