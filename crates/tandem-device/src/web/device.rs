//! One trial driven from the operator page, as a session [`Device`].
//!
//! The trial is published to the station when the device is made; the page shows it with a
//! Ready button. Poses count only after the participant pressed Ready on that trial: the
//! first pose is tick 0. Each pose frame goes through the same [`PacketFilter`] as a UDP
//! datagram (same validation, counters and resync), and each accepted pose is answered with
//! a guidance packet. The page closing (or reloading) after Ready ends the trial at once as
//! `device-silent`; before Ready the trial waits for a page to connect again.

use super::messages::{PageMsg, ServerMsg, StateMsg, TrialInfo};
use super::station::{Outgoing, StationEvent, WebStation};
use crate::device::{DeviceClock, guidance_packet, tick_input};
use crate::protocol::PosePacket;
use crate::trial_control::ButtonWatch;
use crate::udp::{PacketFilter, Received};
use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use tandem_model::EnvironmentModel;
use tandem_session::Mode;
use tandem_session::{BoxError, Device, DeviceEnd, DeviceInput, ParticipantEnd};
use tandem_session::{TickInput, TickOutput};

/// State messages per second of session time.
pub const STATE_RATE_HZ: f64 = 15.0;

/// Round trips the page measured (pose sent → its guidance received), ms, not yet taken by
/// the recorder: shared between the device (which receives them) and the loop timing.
#[derive(Clone, Debug, Default)]
pub struct RoundTrips(Arc<Mutex<Vec<f64>>>);

impl RoundTrips {
    /// Adds samples (non-finite and negative ones are dropped).
    pub fn add(&self, samples: &[f64]) {
        let mut v = self.0.lock().unwrap_or_else(|e| e.into_inner());
        v.extend(
            samples
                .iter()
                .copied()
                .filter(|s| s.is_finite() && *s >= 0.0),
        );
    }

    /// Takes the samples collected so far.
    pub fn take(&self) -> Vec<f64> {
        std::mem::take(&mut *self.0.lock().unwrap_or_else(|e| e.into_inner()))
    }
}

/// The operator page as the device of one trial.
pub struct WebDevice {
    station: Arc<WebStation>,
    model: Arc<EnvironmentModel>,
    trial: u32,
    /// The connection that pressed Ready, and its address (the filter's peer).
    driver: Option<(u64, SocketAddr)>,
    filter: PacketFilter,
    tick: u64,
    last_rx: Instant,
    answering: Option<PosePacket>,
    next_state_t: f64,
    plan: Option<Vec<[f64; 3]>>,
    round_trips: RoundTrips,
    before_ready: u64,
    sent: u64,
    clock: DeviceClock,
    watch: ButtonWatch,
    pending: Option<ParticipantEnd>,
}

impl std::fmt::Debug for WebDevice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WebDevice")
            .field("trial", &self.trial)
            .field("tick", &self.tick)
            .finish_non_exhaustive()
    }
}

impl WebDevice {
    /// A device for `info`'s trial on `station` (the trial is published to the page now).
    pub fn new(station: Arc<WebStation>, model: Arc<EnvironmentModel>, info: &TrialInfo) -> Self {
        station.drain_events();
        station.publish_trial(ServerMsg::Trial { trial: info }.to_json());
        WebDevice {
            station,
            model,
            trial: info.index,
            driver: None,
            filter: PacketFilter::default(),
            tick: 0,
            last_rx: Instant::now(),
            answering: None,
            next_state_t: 0.0,
            plan: None,
            round_trips: RoundTrips::default(),
            before_ready: 0,
            sent: 0,
            clock: DeviceClock::default(),
            watch: ButtonWatch::default(),
            pending: None,
        }
    }

    /// The round trips the page reports, for the loop timing.
    pub fn round_trips(&self) -> RoundTrips {
        self.round_trips.clone()
    }

    /// True once the participant pressed Ready.
    fn started(&self) -> bool {
        self.driver.is_some()
    }

    /// What a quiet poll means: the driving page gone or silent ends the trial.
    fn on_timeout(&self) -> DeviceInput {
        let Some((conn, _)) = self.driver else {
            return DeviceInput::Idle;
        };
        let gone = self.station.operator().is_none_or(|(c, _)| c != conn);
        if gone || self.last_rx.elapsed() > crate::device::SILENCE {
            DeviceInput::Ended(DeviceEnd::Silent)
        } else {
            DeviceInput::Idle
        }
    }

    fn on_event(&mut self, e: StationEvent) -> DeviceInput {
        match e {
            StationEvent::Page { conn, msg } => self.on_page(conn, msg),
            StationEvent::Closed { conn } if self.driver.is_some_and(|(c, _)| c == conn) => {
                DeviceInput::Ended(DeviceEnd::Silent)
            }
            StationEvent::Closed { .. } => DeviceInput::Idle,
            StationEvent::Frame { conn, bytes } => match self.driver {
                Some((c, peer)) if c == conn => self.on_frame(&bytes, peer),
                _ => {
                    self.before_ready += 1;
                    DeviceInput::Idle
                }
            },
        }
    }

    fn on_page(&mut self, conn: u64, msg: PageMsg) -> DeviceInput {
        match msg {
            PageMsg::Ready { trial } if trial == self.trial && !self.started() => {
                if let Some((c, peer)) = self.station.operator().filter(|(c, _)| *c == conn) {
                    self.driver = Some((c, peer));
                    self.last_rx = Instant::now();
                }
            }
            PageMsg::Rtt { samples_ms } if self.driver.is_some_and(|(c, _)| c == conn) => {
                self.round_trips.add(&samples_ms);
            }
            _ => {}
        }
        DeviceInput::Idle
    }

    fn on_frame(&mut self, bytes: &[u8], peer: SocketAddr) -> DeviceInput {
        self.last_rx = Instant::now();
        match self.filter.classify(bytes, peer) {
            Received::Pose(p) => {
                let time = self.clock.session_time(p.timestamp_ns);
                let input = tick_input(self.tick, time, &p);
                self.tick += 1;
                self.answering = Some(p);
                // The page's Done and Give up buttons are the protocol's buttons.
                self.pending = self.watch.press(p.buttons);
                DeviceInput::Pose(input)
            }
            Received::Dropped(_) | Received::Timeout | Received::Hello { .. } => DeviceInput::Idle,
        }
    }

    /// The state message of `out`, when one is due.
    fn state(&mut self, out: &TickOutput) -> Option<StateMsg> {
        if let Some(g) = &out.geometric_plan {
            self.plan = Some(g.step_paths.iter().flatten().map(|p| p.position).collect());
        }
        if out.time < self.next_state_t && !out.goal_reached {
            return None;
        }
        self.next_state_t = out.time + 1.0 / STATE_RATE_HZ;
        let moving = out
            .obstacles
            .obstacles
            .iter()
            .map(|o| super::messages::MovingPose {
                name: self
                    .model
                    .scene
                    .obstacles
                    .get(o.id.index())
                    .map_or_else(String::new, |ob| ob.name.clone()),
                position: o.pose.position,
                orientation: o.pose.orientation,
            })
            .collect();
        Some(StateMsg {
            t: out.time,
            alpha: out.authority.alpha,
            mode: match out.authority.mode {
                Mode::Following => "following",
                Mode::Exploring => "exploring",
            },
            place: out.place.map(|p| self.model.place(p).name.clone()),
            goal_reached: out.goal_reached,
            moving,
            plan: self.plan.take(),
        })
    }
}

impl Device for WebDevice {
    fn kind(&self) -> &str {
        "web"
    }

    fn next(&mut self, _: Option<&TickOutput>) -> Result<DeviceInput, BoxError> {
        if let Some(end) = self.pending.take() {
            return Ok(DeviceInput::Participant(end));
        }
        Ok(match self.station.next_event(crate::device::RECEIVE_POLL) {
            None => self.on_timeout(),
            Some(e) => self.on_event(e),
        })
    }

    fn feedback(&mut self, _: &TickInput, out: &TickOutput) -> Result<(), BoxError> {
        let Some((conn, _)) = self.driver else {
            return Ok(());
        };
        if let Some(p) = self.answering.take() {
            let g = guidance_packet(&p, out).encode();
            self.station.send(conn, Outgoing::Guidance(g));
            self.sent += 1;
        }
        if let Some(state) = self.state(out) {
            self.station.send(conn, Outgoing::State(Box::new(state)));
        }
        Ok(())
    }

    fn counters(&self) -> Option<BTreeMap<String, u64>> {
        let mut stats = self.filter.stats();
        stats.sent = self.sent;
        let w = self.station.stats();
        let mut c = stats.counters();
        c.extend(self.clock.counters());
        c.extend([
            ("before_ready".to_string(), self.before_ready),
            ("web_refused_peers".to_string(), w.refused_peers),
            ("web_bad_control".to_string(), w.bad_control),
            ("web_flood_dropped".to_string(), w.flood_dropped),
            ("web_protocol_closed".to_string(), w.protocol_closed),
            ("web_send_dropped".to_string(), w.send_dropped),
        ]);
        Some(c)
    }
}
