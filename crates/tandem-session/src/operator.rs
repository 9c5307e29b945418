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

use crate::io::{EventKind, PlanReason, PoseMsg, TickInput, TickOutput};
use crate::script::{IntentSpec, OperatorParams, OperatorScript};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use tandem_model::{BorderId, EnvironmentModel, PlaceId, Pose, Region, SeededRng};

#[derive(Clone, Debug)]
struct ResolvedIntent {
    spec: IntentSpec,
    target: [f64; 3],
    region: Region,
    border: Option<BorderId>,
    place: Option<PlaceId>,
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
                }
            };
            intents.push((resolved, IntentState::Waiting));
        }
        let dt = 1.0 / rate_hz;
        let delay_ticks = (script.operator.reaction_delay / dt).round() as usize;
        Ok(SimulatedOperator {
            params: script.operator.clone(),
            intents,
            rng: SeededRng::new(seed ^ script.operator.seed.wrapping_mul(0xA24B_AED4_963E_E407)),
            pose: obj.start,
            felt: vec![[0.0; 6]; delay_ticks + 1],
            felt_head: 0,
            force_limit: force_limit.max(1e-9),
            dt,
            tick: 0,
        })
    }

    /// The first input (at time 0, at the start pose).
    pub fn first_input(&mut self) -> TickInput {
        self.tick = 0;
        self.input()
    }

    fn input(&self) -> TickInput {
        TickInput {
            tick: self.tick,
            time: self.tick as f64 * self.dt,
            pose: PoseMsg::from(Pose::from_isometry(&self.pose)),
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
                    if reached || replanned || expired {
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

        let follow = Vector3::new(felt[0], felt[1], felt[2])
            * (self.params.compliance * self.params.speed / self.force_limit);
        let mut v = match &active {
            Some(ri) => {
                let to = Vector3::from(ri.target) - p;
                let dir = if to.norm() > 1e-9 {
                    to / to.norm()
                } else {
                    Vector3::zeros()
                };
                let toward = dir * self.params.speed;
                if ri.spec.ignore_guidance {
                    toward
                } else {
                    toward * 0.7 + follow * 0.3
                }
            }
            None => follow,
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
        self.input()
    }
}
