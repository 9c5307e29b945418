//! The simulated operator: a device source that moves the object by following the guidance it
//! feels, with configurable compliance, reaction delay, speed and seeded noise, and scripted
//! intents ([`crate::script`]). It exists to run synthetic trials reproducibly.
//!
//! # Hand model
//! With `g(t − delay)` the guidance torsor felt (force limit `F`), the hand velocity is
//! `v = compliance · speed · f / F` (full speed at a saturated guidance force) plus
//! `N(0, noise²)` per axis; its angular velocity is `turn_gain · τ`. While a scripted intent
//! is active the hand heads straight for the intent's target at `speed` instead
//! (with 30 % of the guidance still followed unless `ignore_guidance`).
//!
//! # Hand model families (issue 36)
//! The parameters of [`OperatorParams`] select wider families; their defaults are the model
//! above, whose outputs they leave bit for bit as they were:
//! * `model = "second-order"`: the velocity above is a command the hand's velocity follows
//!   through a first-order lag `lag` (mass and impedance: second order in position);
//! * `response = "saturating"`: the following speed grows as
//!   `tanh(|f| / saturation_force) / tanh(F / saturation_force)` of `compliance · speed`;
//! * `intent_profile = "minimum-jerk"`: an own movement has a bell-shaped speed profile of
//!   peak `speed` and lasts `1.875 · D / speed` (`D` the distance to the target at its start);
//! * `tremor` (amplitude, m) at `tremor_hz` (each axis at its own frequency within ±0.5 Hz,
//!   random phase) and `tracker_noise` (white, m) are added to the reported position, not to
//!   the hand's state; their randomness comes from a generator of their own, so adding them
//!   leaves the velocity noise's sequence unchanged.

use crate::io::{EventKind, PlanReason, PoseMsg, TickInput, TickOutput};
use crate::script::{
    HandOrder, IntentProfile, IntentSpec, OperatorParams, OperatorScript, Response,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use tandem_model::{BorderId, EnvironmentModel, PlaceId, Pose, Region, SeededRng};

#[derive(Clone, Debug)]
struct ResolvedIntent {
    spec: IntentSpec,
    target: [f64; 3],
    region: Region,
    border: Option<BorderId>,
    place: Option<PlaceId>,
    /// Minimum-jerk movement: its start time and duration, set when it starts.
    profile: Option<(f64, f64)>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum IntentState {
    Waiting,
    Active,
    Done,
}

/// Why a script does not fit a scene.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OperatorError {
    /// A target names no border or place of the scene.
    #[error("intent {index}: the scene has no {what} '{name}' (known: {known})")]
    UnknownTarget {
        /// 1-based intent index.
        index: usize,
        /// `border` or `place`.
        what: &'static str,
        /// The name in the script.
        name: String,
        /// Names available.
        known: String,
    },
    /// The object is not in the scene.
    #[error("the scene has no object '{0}'")]
    UnknownObject(String),
}

/// A simulated operator holding the manipulated object.
#[derive(Clone, Debug)]
pub struct SimulatedOperator {
    params: OperatorParams,
    intents: Vec<(ResolvedIntent, IntentState)>,
    rng: SeededRng,
    pose: Isometry3<f64>,
    felt: Vec<[f64; 6]>,
    felt_head: usize,
    force_limit: f64,
    dt: f64,
    tick: u64,
    /// The hand's velocity (second order), m/s.
    velocity: Vector3<f64>,
    /// Tremor and tracker noise: their own generator, per-axis frequencies and phases.
    jitter: Option<Jitter>,
    /// What tremor and tracker noise add to the reported position now.
    offset: Vector3<f64>,
}

/// The stochastic part of the reported position: tremor and tracker noise.
#[derive(Clone, Debug)]
struct Jitter {
    rng: SeededRng,
    hz: [f64; 3],
    phase: [f64; 3],
}

impl SimulatedOperator {
    /// An operator for `object` of `model`, starting at the object's start pose, ticking at
    /// `rate_hz`, with `force_limit` the device's force saturation (N).
    pub fn new(
        model: &EnvironmentModel,
        object: &str,
        script: &OperatorScript,
        seed: u64,
        rate_hz: f64,
        force_limit: f64,
    ) -> Result<Self, OperatorError> {
        let obj = model
            .scene
            .object(object)
            .ok_or_else(|| OperatorError::UnknownObject(object.to_string()))?;
        let mut intents = Vec::new();
        for (i, spec) in script.intent.iter().enumerate() {
            let resolved = if let Some(label) = &spec.head_for_border {
                let b = model
                    .borders
                    .iter()
                    .find(|b| &b.label == label)
                    .ok_or_else(|| OperatorError::UnknownTarget {
                        index: i + 1,
                        what: "border",
                        name: label.clone(),
                        known: model
                            .borders
                            .iter()
                            .map(|b| b.label.as_str())
                            .collect::<Vec<_>>()
                            .join(", "),
                    })?;
                ResolvedIntent {
                    spec: spec.clone(),
                    target: b.center,
                    region: b.region,
                    border: Some(b.id),
                    place: None,
                    profile: None,
                }
            } else {
                let name = spec.head_for_place.clone().unwrap_or_default();
                let p = model
                    .place_named(&name)
                    .ok_or_else(|| OperatorError::UnknownTarget {
                        index: i + 1,
                        what: "place",
                        name: name.clone(),
                        known: model
                            .places
                            .iter()
                            .map(|p| p.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", "),
                    })?;
                ResolvedIntent {
                    spec: spec.clone(),
                    target: p.region.center(),
                    region: p.region,
                    border: None,
                    place: Some(p.id),
                    profile: None,
                }
            };
            intents.push((resolved, IntentState::Waiting));
        }
        let dt = 1.0 / rate_hz;
        let delay_ticks = (script.operator.reaction_delay / dt).round() as usize;
        let p = &script.operator;
        let jitter = (p.tremor > 0.0 || p.tracker_noise > 0.0).then(|| {
            let mut rng =
                SeededRng::new(seed ^ p.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x7EE3);
            let hz = [0; 3].map(|_| p.tremor_hz + rng.range(-0.5, 0.5));
            let phase = [0; 3].map(|_| rng.range(0.0, std::f64::consts::TAU));
            Jitter { rng, hz, phase }
        });
        let mut op = SimulatedOperator {
            params: script.operator.clone(),
            intents,
            rng: SeededRng::new(seed ^ script.operator.seed.wrapping_mul(0xA24B_AED4_963E_E407)),
            pose: obj.start,
            felt: vec![[0.0; 6]; delay_ticks + 1],
            felt_head: 0,
            force_limit: force_limit.max(1e-9),
            dt,
            tick: 0,
            velocity: Vector3::zeros(),
            jitter,
            offset: Vector3::zeros(),
        };
        op.update_offset();
        Ok(op)
    }

    /// The first input (at time 0, at the start pose).
    pub fn first_input(&mut self) -> TickInput {
        self.tick = 0;
        self.input()
    }

    /// Draws the tremor and tracker noise of the current tick.
    fn update_offset(&mut self) {
        let t = self.tick as f64 * self.dt;
        let (amp, sd) = (self.params.tremor, self.params.tracker_noise);
        if let Some(j) = self.jitter.as_mut() {
            self.offset = Vector3::from_fn(|i, _| {
                let tremor = amp * libm::sin(std::f64::consts::TAU * j.hz[i] * t + j.phase[i]);
                tremor + sd * j.rng.normal()
            });
        }
    }

    fn input(&self) -> TickInput {
        let mut pose = self.pose;
        if self.jitter.is_some() {
            pose.translation.vector += self.offset;
        }
        TickInput {
            tick: self.tick,
            time: self.tick as f64 * self.dt,
            pose: PoseMsg::from(Pose::from_isometry(&pose)),
            velocity: None,
            user_force: None,
            buttons: 0,
        }
    }

    /// True while a scripted intent drives the hand.
    pub fn intent_active(&self) -> bool {
        self.intents.iter().any(|(_, s)| *s == IntentState::Active)
    }

    /// Moves the hand for one tick given the stack's last output, and returns the next input.
    pub fn next_input(&mut self, last: &TickOutput) -> TickInput {
        let g = &last.guidance;
        let n = self.felt.len();
        self.felt[self.felt_head] = [
            g.force[0],
            g.force[1],
            g.force[2],
            g.torque[0],
            g.torque[1],
            g.torque[2],
        ];
        self.felt_head = (self.felt_head + 1) % n;
        // The oldest entry is the one felt now (delay_ticks old).
        let felt = self.felt[self.felt_head % n];
        let t = self.tick as f64 * self.dt;
        let p = self.pose.translation.vector;
        let pos = [p.x, p.y, p.z];

        // Intent bookkeeping.
        for (ri, st) in self.intents.iter_mut() {
            match st {
                IntentState::Waiting => {
                    let by_time = ri.spec.from_time.is_some_and(|ft| t >= ft);
                    let by_step = ri.spec.in_step.is_some_and(|s| last.step + 1 == s);
                    if by_time || by_step {
                        *st = IntentState::Active;
                        if self.params.intent_profile == IntentProfile::MinimumJerk {
                            let d = (Vector3::from(ri.target) - p).norm();
                            let speed = self.params.speed.max(1e-9);
                            ri.profile = Some((t, (1.875 * d / speed).max(self.dt)));
                        }
                    }
                }
                IntentState::Active => {
                    let reached = ri.region.contains(&pos);
                    let replanned = last.events.iter().any(|e| match &e.event {
                        EventKind::Replan {
                            reason: PlanReason::Intent { border, .. },
                            ..
                        } => Some(*border) == ri.border,
                        EventKind::Replan {
                            reason: PlanReason::LeftPlannedPlace { place },
                            ..
                        } => Some(*place) == ri.place,
                        _ => false,
                    });
                    let expired = ri.spec.until_time.is_some_and(|u| t >= u);
                    let over = ri.profile.is_some_and(|(t0, d)| t >= t0 + d);
                    if reached || replanned || expired || over {
                        *st = IntentState::Done;
                    }
                }
                IntentState::Done => {}
            }
        }
        let active = self
            .intents
            .iter()
            .find(|(_, s)| *s == IntentState::Active)
            .map(|(r, _)| r.clone());

        let follow = self.follow(Vector3::new(felt[0], felt[1], felt[2]));
        let command = match &active {
            Some(ri) => {
                let to = Vector3::from(ri.target) - p;
                let dir = if to.norm() > 1e-9 {
                    to / to.norm()
                } else {
                    Vector3::zeros()
                };
                let toward = dir * (self.params.speed * profile_at(ri.profile, t));
                if ri.spec.ignore_guidance {
                    toward
                } else {
                    toward * 0.7 + follow * 0.3
                }
            }
            None => follow,
        };
        let mut v = match self.params.model {
            HandOrder::FirstOrder => command,
            HandOrder::SecondOrder => {
                let a = if self.params.lag > 0.0 {
                    1.0 - libm::exp(-self.dt / self.params.lag)
                } else {
                    1.0
                };
                self.velocity += (command - self.velocity) * a;
                self.velocity
            }
        };
        if self.params.noise > 0.0 {
            v += Vector3::new(self.rng.normal(), self.rng.normal(), self.rng.normal())
                * self.params.noise;
        }
        let w = if active.as_ref().is_some_and(|r| r.spec.ignore_guidance) {
            Vector3::zeros()
        } else {
            Vector3::new(felt[3], felt[4], felt[5]) * self.params.turn_gain
        };
        let new_p = p + v * self.dt;
        let rot = UnitQuaternion::from_scaled_axis(w * self.dt) * self.pose.rotation;
        self.pose = Isometry3::from_parts(Translation3::from(new_p), rot);
        self.tick += 1;
        self.update_offset();
        self.input()
    }

    /// The velocity the hand follows the felt force `f` with (linear or saturating).
    fn follow(&self, f: Vector3<f64>) -> Vector3<f64> {
        let p = &self.params;
        match p.response {
            Response::Linear => f * (p.compliance * p.speed / self.force_limit),
            Response::Saturating => {
                let n = f.norm();
                if n <= 0.0 {
                    return Vector3::zeros();
                }
                let fs = p.saturation_force.max(1e-9);
                let full = libm::tanh(self.force_limit / fs);
                f * (p.compliance * p.speed * libm::tanh(n / fs) / (full * n))
            }
        }
    }
}

/// The fraction of full speed of a movement with `profile` (start, duration) at `t`: 1 for a
/// constant-speed movement, `16 s²(1 − s)²` of a minimum-jerk one at `s = (t − start) / T`.
pub fn profile_at(profile: Option<(f64, f64)>, t: f64) -> f64 {
    match profile {
        None => 1.0,
        Some((t0, d)) => {
            let s = ((t - t0) / d).clamp(0.0, 1.0);
            16.0 * s * s * (1.0 - s) * (1.0 - s)
        }
    }
}
