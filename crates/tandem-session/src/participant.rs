//! The participant model fitted from a recording: what the hand did, in the terms of the
//! [`SimulatedOperator`](crate::SimulatedOperator)'s hand model, so that a fitted participant
//! can drive a session again (closed-loop counterfactual replay).
//!
//! # Model
//! With `g(t)` the guidance force sent at tick `t` (the applied, α-weighted force), `F` the
//! device's force limit and `D` the reaction delay in ticks, the hand's velocity at tick `i` is
//!
//! * following: `v_i = k · g_{i−D} / F + ε` with `k = compliance · speed` (the gain), and
//! * during an own intent (the hand heads for a target of its own, a border or a place
//!   centre `c`): `v_i = 0.7 · speed · u_i + 0.3 · k · g_{i−D} / F + ε`, or
//!   `v_i = speed · u_i + ε` when it ignores the guidance, with `u_i` the unit vector from
//!   the hand to `c`;
//!
//! with `ε ~ N(0, noise²)` per axis, and the angular velocity `ω_i = turn_gain · τ_{i−D}`.
//!
//! # Estimators
//! 1. **Velocities** by finite differences of the recorded poses (positions, and the rotation
//!    between successive orientations), at the recording's median tick interval.
//! 2. **Noise level** first, independently of the rest: the velocity noise is white while
//!    the hand's own motion is smooth at 1 kHz, so `σ = 1.4826 · MAD(Δv) / √2` over the
//!    tick-to-tick velocity differences of every axis.
//! 3. **Delay and gain** by least squares of `v_i` on `g_{i−D} / F`, for every delay `D` up to
//!    [`FitOptions::max_delay_s`] (coarse steps, then every tick around the best): the delay
//!    is the one with the least residual (the cross-correlation peak), the gain its slope.
//! 4. **Own intents**: ticks whose residual, averaged over a 50 ms window, stands above the
//!    noise (`4 σ / √w` and 10 % of the gain) belong to the hand's own motion; runs of at
//!    least 0.1 s are the intents. The gain and delay are re-fitted on the other ticks (three
//!    rounds). For each intent, every border and place centre of the model is tried as the
//!    target, with and without the guidance term; the target, the mode and `speed` are the
//!    least-squares best.
//! 5. **Compliance** `= k / speed` when at least one intent gave the speed. Without one,
//!    speed and compliance are not separable (only their product moves the hand): compliance
//!    1 is assumed and a warning says so.
//! 6. **Turn gain** by least squares of `ω_i` on `τ_{i−D}` outside intents that ignore the
//!    guidance.
//! 7. **Fit quality**: `R²` of the velocity predicted by the whole model, and the residual RMS.
//! 8. **Route**: the places the hand passed through, in order (a place is left when the hand
//!    is no longer inside it).
//!
//! For hands that are not Tandem's own operator (issue 36, [`crate::hand_fit`]): before step
//! 2 the stochastic part of the positions (velocity noise, tremor, tracker noise) is
//! estimated and the velocities and felt forces are averaged over a window chosen from it
//! (one tick for Tandem's operator: the steps above unchanged); after step 4 the hand-model
//! family (first or second order, linear or saturating) is chosen by blocked
//! cross-validation and, if it is not first order, steps 3–4 run again on its regressor; each
//! intent's speed profile (constant or minimum-jerk) is chosen by least squares.
//!
//! Everything is a deterministic function of the samples (no RNG, no clock).

use crate::hand_fit::{
    self, BootstrapInput, ChoiceInput, ConsensusInput, Family, FamilyChoice, Stochastic,
};
use crate::io::PoseMsg;
use crate::operator::profile_at;
use crate::script::{
    HandOrder, IntentProfile, IntentSpec, OperatorParams, OperatorScript, Response,
};
use nalgebra::{UnitQuaternion, Vector3};
use serde::Serialize;
use std::ops::Range;
use tandem_model::EnvironmentModel;
use thiserror::Error;

/// One tick of a recording as the fit sees it: the pose the device sent and the guidance the
/// stack answered with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitSample {
    /// Session time, s.
    pub time: f64,
    /// The device pose.
    pub pose: PoseMsg,
    /// Guidance force applied, N.
    pub force: [f64; 3],
    /// Guidance torque applied, N·m.
    pub torque: [f64; 3],
    /// The stack made a new plan at this tick.
    pub plan: bool,
}

/// Settings of a fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// The device's force limit, N (the session configuration's `planner.force_limit`).
    pub force_limit: f64,
    /// Longest reaction delay considered, s.
    pub max_delay_s: f64,
    /// Shortest recording that can be fitted, s.
    pub min_duration_s: f64,
    /// Below this `R²` of the velocity prediction the recording is too noisy to fit.
    pub min_r2: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            force_limit: 10.0,
            max_delay_s: 0.5,
            min_duration_s: 1.0,
            min_r2: 0.1,
        }
    }
}

/// Why a recording cannot be fitted.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum FitError {
    /// Too few ticks or too short a time.
    #[error(
        "too short to fit: {ticks} ticks over {duration_s:.3} s (at least {needed_s} s of poses are needed)"
    )]
    TooShort {
        /// Ticks given.
        ticks: usize,
        /// Session time they span, s.
        duration_s: f64,
        /// The minimum, s.
        needed_s: f64,
    },
    /// A sample holds a non-finite value, or time does not advance.
    #[error("tick {index} (t = {time} s): {what}")]
    BadSample {
        /// Index of the sample.
        index: usize,
        /// Its time.
        time: f64,
        /// What is wrong.
        what: &'static str,
    },
    /// The guidance never acted, so nothing tells how the hand follows it.
    #[error("the guidance force is zero throughout: compliance and delay cannot be fitted")]
    NoGuidance,
    /// The model explains too little of the hand's motion.
    #[error(
        "too noisy to fit: the fitted model explains R² = {r2:.3} of the hand's velocity (at least {min_r2} needed)"
    )]
    TooNoisy {
        /// The fit's R².
        r2: f64,
        /// The threshold.
        min_r2: f64,
    },
}

/// What an own intent headed for.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FittedTarget {
    /// A border, by label.
    Border(String),
    /// A place, by name.
    Place(String),
}

/// One of the hand's own intents, found in the recording.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FittedIntent {
    /// Session time of its first tick, s.
    pub from_time: f64,
    /// Session time of its last tick, s.
    pub last_time: f64,
    /// How it ended.
    pub ended: IntentEnd,
    /// Where the hand headed.
    pub target: FittedTarget,
    /// The guidance played no part while it lasted.
    pub ignore_guidance: bool,
    /// Hand speed toward the target (peak speed of a minimum-jerk movement), m/s.
    pub speed: f64,
    /// A minimum-jerk movement's duration, s (`None`: constant speed).
    pub duration_s: Option<f64>,
}

/// How an own intent ended, which says how long a fitted participant keeps it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum IntentEnd {
    /// The hand reached the target: kept until it is reached.
    Reached,
    /// The session re-planned (within 50 ms of its end): kept until the session re-plans
    /// through the target or the hand reaches it.
    Replanned,
    /// Neither: the participant gave up; kept until the same time.
    GaveUp,
    /// The recording ends during it.
    RecordingEnd,
}

/// How well the model explains the recording.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FitQuality {
    /// Velocity samples used.
    pub samples: usize,
    /// `R²` of the velocity predicted by the fitted model.
    pub r2_velocity: f64,
    /// RMS of the velocity residual per axis, m/s.
    pub residual_rms: f64,
    /// Whether an own intent gave the speed apart from the compliance.
    pub speed_identified: bool,
    /// What the fit had to assume or could not tell.
    pub warnings: Vec<String>,
    /// The velocity smoothing window, s (one tick: raw differences).
    pub smoothing_s: f64,
    /// The hand-model family chosen by cross-validation, with its held-out score.
    pub family: FamilyChoice,
    /// Per cross-validation fold: (reaction delay s, gain m/s) fitted without that block.
    pub folds: Vec<(f64, f64)>,
    /// The block bootstrap of the reaction delay and gain: their 95 % intervals.
    pub bootstrap: hand_fit::Bootstrap,
}

/// A participant model fitted from a recording.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParticipantFit {
    /// Hand parameters in the simulated operator's terms (`seed` 0).
    pub params: FittedParams,
    /// `compliance · speed`: hand speed at a saturated guidance force, m/s.
    pub gain: f64,
    /// The hand's own intents, in time order.
    pub intents: Vec<FittedIntent>,
    /// The places the hand passed through, in order.
    pub route: Vec<String>,
    /// Fit quality.
    pub quality: FitQuality,
}

/// The fitted hand parameters (the fields of [`OperatorParams`] a fit can tell).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FittedParams {
    /// Fraction of the guidance followed.
    pub compliance: f64,
    /// Reaction delay, s.
    pub reaction_delay: f64,
    /// Hand speed at full guidance or toward an own target, m/s.
    pub speed: f64,
    /// Velocity noise per axis, m/s.
    pub noise: f64,
    /// Rotation gain, rad/s per N·m.
    pub turn_gain: f64,
    /// Second-order lag, s (0: first order).
    pub lag: f64,
    /// Saturating response's bend force, N (`None`: linear).
    pub saturation_force: Option<f64>,
    /// Own movements are minimum-jerk (else constant speed).
    pub minimum_jerk: bool,
    /// Tremor amplitude per axis, m.
    pub tremor: f64,
    /// Tremor frequency, Hz.
    pub tremor_hz: f64,
    /// Tracker position noise per axis, m.
    pub tracker_noise: f64,
}

impl ParticipantFit {
    /// The fitted participant as an operator script: its parameters (noise seed `seed`) and
    /// its intents, each from its first tick until its last.
    pub fn to_script(&self, seed: u64) -> OperatorScript {
        let p = &self.params;
        OperatorScript {
            operator: OperatorParams {
                compliance: p.compliance,
                reaction_delay: p.reaction_delay,
                speed: p.speed,
                noise: p.noise,
                seed,
                turn_gain: p.turn_gain,
                model: if p.lag > 0.0 {
                    HandOrder::SecondOrder
                } else {
                    HandOrder::FirstOrder
                },
                lag: p.lag,
                response: if p.saturation_force.is_some() {
                    Response::Saturating
                } else {
                    Response::Linear
                },
                saturation_force: p
                    .saturation_force
                    .unwrap_or(OperatorParams::default().saturation_force),
                intent_profile: if p.minimum_jerk {
                    IntentProfile::MinimumJerk
                } else {
                    IntentProfile::Constant
                },
                tremor: p.tremor,
                tremor_hz: if p.tremor > 0.0 {
                    p.tremor_hz.clamp(
                        crate::script::limits::TREMOR_HZ.0,
                        crate::script::limits::TREMOR_HZ.1,
                    )
                } else {
                    OperatorParams::default().tremor_hz
                },
                tracker_noise: p.tracker_noise,
            },
            intent: self
                .intents
                .iter()
                .map(|i| IntentSpec {
                    from_time: Some(i.from_time),
                    in_step: None,
                    until_time: (i.ended == IntentEnd::GaveUp).then_some(i.last_time),
                    head_for_border: match &i.target {
                        FittedTarget::Border(b) => Some(b.clone()),
                        FittedTarget::Place(_) => None,
                    },
                    head_for_place: match &i.target {
                        FittedTarget::Place(p) => Some(p.clone()),
                        FittedTarget::Border(_) => None,
                    },
                    ignore_guidance: i.ignore_guidance,
                })
                .collect(),
        }
    }
}

/// Ticks of a 50 ms window at interval `dt` (at least 1).
fn window_ticks(dt: f64, seconds: f64) -> usize {
    ((seconds / dt).round() as usize).max(1)
}

/// The samples as velocities: per step `i` (from sample `i` to `i + 1`) the linear and angular
/// velocity, and the tick interval.
struct Kinematics {
    dt: f64,
    v: Vec<Vector3<f64>>,
    w: Vec<Vector3<f64>>,
    /// Felt force per step, divided by the force limit: the family's regressor, smoothed.
    g: Vec<Vector3<f64>>,
    /// Felt force per step, divided by the force limit, as recorded.
    g_raw: Vec<Vector3<f64>>,
    /// Smoothing window, steps.
    window: usize,
    torque: Vec<Vector3<f64>>,
    pos: Vec<Vector3<f64>>,
    time: Vec<f64>,
}

fn check(samples: &[FitSample], opts: &FitOptions) -> Result<f64, FitError> {
    let duration = match (samples.first(), samples.last()) {
        (Some(a), Some(b)) => b.time - a.time,
        _ => 0.0,
    };
    if samples.len() < 10 || duration.is_nan() || duration < opts.min_duration_s {
        return Err(FitError::TooShort {
            ticks: samples.len(),
            duration_s: duration.max(0.0),
            needed_s: opts.min_duration_s,
        });
    }
    for (index, s) in samples.iter().enumerate() {
        let finite = s.time.is_finite()
            && s.pose.position.iter().all(|x| x.is_finite())
            && s.pose.orientation.iter().all(|x| x.is_finite())
            && s.force.iter().chain(&s.torque).all(|x| x.is_finite());
        if !finite {
            return Err(FitError::BadSample {
                index,
                time: s.time,
                what: "a non-finite pose, time or guidance",
            });
        }
        // Both times are finite here (checked above, in order).
        if index > 0 && s.time <= samples[index - 1].time {
            return Err(FitError::BadSample {
                index,
                time: s.time,
                what: "session time does not advance",
            });
        }
    }
    let mut steps: Vec<f64> = samples.windows(2).map(|w| w[1].time - w[0].time).collect();
    Ok(median(&mut steps))
}

impl Kinematics {
    /// Every `s`-th step (its series taken every `s` steps, its tick `s` times longer).
    fn every(&self, s: usize) -> Kinematics {
        let pick = |x: &[Vector3<f64>]| x.iter().step_by(s).copied().collect();
        Kinematics {
            dt: self.dt * s as f64,
            v: pick(&self.v),
            w: pick(&self.w),
            g: pick(&self.g),
            g_raw: pick(&self.g_raw),
            window: self.window.div_ceil(s),
            torque: pick(&self.torque),
            pos: pick(&self.pos),
            time: self.time.iter().step_by(s).copied().collect(),
        }
    }
}

fn kinematics(samples: &[FitSample], opts: &FitOptions) -> Result<Kinematics, FitError> {
    let dt = check(samples, opts)?;
    let limit = opts.force_limit.max(1e-9);
    let quat = |p: &PoseMsg| {
        let [x, y, z, w] = p.orientation;
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z))
    };
    let mut k = Kinematics {
        dt,
        v: Vec::new(),
        w: Vec::new(),
        g: Vec::new(),
        g_raw: Vec::new(),
        window: 1,
        torque: Vec::new(),
        pos: Vec::new(),
        time: Vec::new(),
    };
    for pair in samples.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let pa = Vector3::from(a.pose.position);
        k.v.push((Vector3::from(b.pose.position) - pa) / dt);
        k.w.push((quat(&b.pose) * quat(&a.pose).inverse()).scaled_axis() / dt);
        k.g.push(Vector3::from(a.force) / limit);
        k.g_raw.push(Vector3::from(a.force) / limit);
        k.torque.push(Vector3::from(a.torque));
        k.pos.push(pa);
        k.time.push(a.time);
    }
    Ok(k)
}

fn median(xs: &mut [f64]) -> f64 {
    if xs.is_empty() {
        return 0.0;
    }
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// `σ = 1.4826 · MAD(Δv) / √2` over every axis of the tick-to-tick velocity changes.
fn noise_level(v: &[Vector3<f64>]) -> f64 {
    let mut d: Vec<f64> = v
        .windows(2)
        .flat_map(|w| (0..3).map(move |i| w[1][i] - w[0][i]))
        .collect();
    let m = median(&mut d);
    let mut dev: Vec<f64> = d.iter().map(|x| (x - m).abs()).collect();
    1.4826 * median(&mut dev) / std::f64::consts::SQRT_2
}

/// The felt force at step `i` with a delay of `lag` steps (zero before the first tick).
fn felt(g: &[Vector3<f64>], i: usize, lag: usize) -> Vector3<f64> {
    if i >= lag {
        g[i - lag]
    } else {
        Vector3::zeros()
    }
}

/// Least-squares gains of `v` on the felt force at each of `lags` over the steps `used`
/// (indices, in order), and their residual sums of squares. Lags are summed four at a time
/// in one pass over the steps; each lag's sums add its terms in step order, as one lag
/// alone would.
fn gains_at(k: &Kinematics, lags: &[usize], used: &[usize], vv: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(lags.len());
    for chunk in lags.chunks(4) {
        let mut sums = [(0.0f64, 0.0f64); 4];
        for &i in used {
            let v = k.v[i];
            for (s, &lag) in sums.iter_mut().zip(chunk) {
                if i >= lag {
                    let f = k.g[i - lag];
                    s.0 += v.dot(&f);
                    s.1 += f.norm_squared();
                }
            }
        }
        out.extend(sums.iter().take(chunk.len()).map(|&(vg, gg)| {
            if gg <= 0.0 {
                (0.0, vv)
            } else {
                let gain = vg / gg;
                (gain, vv - gain * vg)
            }
        }));
    }
    out
}

/// The delay (in steps) with the least residual, coarse then fine, and its gain.
fn delay_and_gain(k: &Kinematics, max_lag: usize, use_step: &[bool]) -> (usize, f64) {
    let used: Vec<usize> = (0..k.v.len()).filter(|&i| use_step[i]).collect();
    let vv: f64 = used.iter().fold(0.0, |acc, &i| acc + k.v[i].norm_squared());
    let coarse = (max_lag / 40).max(1);
    let best = |lags: Vec<usize>| {
        let fits = gains_at(k, &lags, &used, vv);
        lags.into_iter()
            .zip(fits)
            .min_by(|a, b| a.1.1.total_cmp(&b.1.1).then(a.0.cmp(&b.0)))
            .map(|(lag, (gain, _))| (lag, gain))
            .unwrap_or((0, 0.0))
    };
    let (rough, _) = best((0..=max_lag).step_by(coarse).collect());
    let lo = rough.saturating_sub(coarse);
    let hi = (rough + coarse).min(max_lag);
    best((lo..=hi).collect())
}

/// Steps whose residual, averaged over a window, stands above the noise: the hand's own
/// motion. Runs shorter than `min_run` are dropped, gaps shorter than `window` filled.
fn own_motion(k: &Kinematics, lag: usize, gain: f64, sigma: f64) -> Vec<bool> {
    let n = k.v.len();
    let w = window_ticks(k.dt, 0.05);
    let r: Vec<Vector3<f64>> = (0..n).map(|i| k.v[i] - felt(&k.g, i, lag) * gain).collect();
    let mut prefix = vec![Vector3::zeros(); n + 1];
    for i in 0..n {
        prefix[i + 1] = prefix[i] + r[i];
    }
    let threshold = (4.0 * sigma / (w as f64).sqrt())
        .max(0.1 * gain.abs())
        .max(1e-6);
    let mut own: Vec<bool> = (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(w / 2), (i + w / 2 + 1).min(n));
            ((prefix[b] - prefix[a]) / (b - a) as f64).norm() > threshold
        })
        .collect();
    fill_gaps(&mut own, w);
    drop_short_runs(&mut own, window_ticks(k.dt, 0.1));
    own
}

/// A first guess of the steps where the hand follows the guidance, before any gain is known:
/// over a 50 ms window, the hand is still (its mean velocity within the noise), or it moves
/// along the guidance felt (cosine above 0.9). Moving with no guidance, or across it, is the
/// hand's own motion.
fn initial_follow(k: &Kinematics, sigma: f64) -> Vec<bool> {
    let n = k.v.len();
    let w = window_ticks(k.dt, 0.05);
    let sums = |x: &[Vector3<f64>]| {
        let mut p = vec![Vector3::zeros(); n + 1];
        for i in 0..n {
            p[i + 1] = p[i] + x[i];
        }
        p
    };
    let (pv, pg) = (sums(&k.v), sums(&k.g));
    let still = 3.0 * sigma / (w as f64).sqrt();
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(w / 2), (i + w / 2 + 1).min(n));
            let len = (b - a) as f64;
            let (v, g) = ((pv[b] - pv[a]) / len, (pg[b] - pg[a]) / len);
            if v.norm() <= still {
                true
            } else if g.norm() <= 1e-12 {
                false
            } else {
                v.dot(&g) / (v.norm() * g.norm()) > 0.9
            }
        })
        .collect()
}

/// Runs of `true` as index ranges.
fn runs(flags: &[bool]) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, &f) in flags.iter().chain(std::iter::once(&false)).enumerate() {
        match (f, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push(s..i);
                start = None;
            }
            _ => {}
        }
    }
    out
}

fn fill_gaps(flags: &mut [bool], max_gap: usize) {
    let r = runs(flags);
    for pair in r.windows(2) {
        if pair[1].start - pair[0].end <= max_gap {
            flags[pair[0].end..pair[1].start].fill(true);
        }
    }
}

fn drop_short_runs(flags: &mut [bool], min_len: usize) {
    for run in runs(flags) {
        if run.len() < min_len {
            flags[run].fill(false);
        }
    }
}

/// The candidate targets of an intent: every border centre and place centre.
fn targets(model: &EnvironmentModel) -> Vec<(FittedTarget, Vector3<f64>)> {
    let borders = model.borders.iter().map(|b| {
        (
            FittedTarget::Border(b.label.clone()),
            Vector3::from(b.center),
        )
    });
    let places = model.places.iter().map(|p| {
        (
            FittedTarget::Place(p.name.clone()),
            Vector3::from(p.region.center()),
        )
    });
    borders.chain(places).collect()
}

/// The centre of `target` among the `candidates` ([`targets`]).
fn centre_of(
    candidates: &[(FittedTarget, Vector3<f64>)],
    target: &FittedTarget,
) -> Option<Vector3<f64>> {
    candidates
        .iter()
        .find(|(t, _)| t == target)
        .map(|(_, c)| *c)
}

/// Consensus starts of the delay and gain the fit tries besides the first ([`best_start`]).
const CONSENSUS_STARTS: usize = 3;

/// The best target, mode and speed of the intent over `steps`: (target, ignore, speed, sse).
fn fit_intent(
    k: &Kinematics,
    steps: Range<usize>,
    lag: usize,
    gain: f64,
    candidates: &[(FittedTarget, Vector3<f64>)],
) -> Option<(FittedTarget, bool, f64, f64)> {
    let mut best: Option<(FittedTarget, bool, f64, f64)> = None;
    for (target, centre) in candidates {
        for ignore in [false, true] {
            let (a, follow) = if ignore { (1.0, 0.0) } else { (0.7, 0.3) };
            let (mut vu, mut uu) = (0.0, 0.0);
            let rest: Vec<(Vector3<f64>, Vector3<f64>)> = steps
                .clone()
                .map(|i| {
                    let to = centre - k.pos[i];
                    let u = if to.norm() > 1e-9 {
                        to / to.norm()
                    } else {
                        Vector3::zeros()
                    };
                    (k.v[i] - felt(&k.g, i, lag) * (gain * follow), u * a)
                })
                .collect();
            for (r, u) in &rest {
                vu += r.dot(u);
                uu += u.norm_squared();
            }
            if uu <= 0.0 {
                continue;
            }
            let speed = (vu / uu).max(0.0);
            let sse: f64 = rest
                .iter()
                .map(|(r, u)| (r - u * speed).norm_squared())
                .sum();
            if best.as_ref().is_none_or(|b| sse < b.3) {
                best = Some((target.clone(), ignore, speed, sse));
            }
        }
    }
    best
}

/// The velocity an intent toward `centre` predicts at step `i`.
fn intent_velocity(
    k: &Kinematics,
    i: usize,
    centre: &Vector3<f64>,
    (ignore, speed): (bool, f64),
    (lag, gain): (usize, f64),
) -> Vector3<f64> {
    let (a, follow) = if ignore { (1.0, 0.0) } else { (0.7, 0.3) };
    let to = centre - k.pos[i];
    let u = if to.norm() > 1e-9 {
        to / to.norm()
    } else {
        Vector3::zeros()
    };
    u * (a * speed) + felt(&k.g, i, lag) * (gain * follow)
}

/// Moves each end of an intent's run (the 50 ms detection window blurs them) to the step
/// that best splits following from the intent: the least squared error of the two models
/// within one window of the detected end.
fn refine_run(
    k: &Kinematics,
    run: Range<usize>,
    fitted: &(FittedTarget, bool, f64, f64),
    (lag, gain): (usize, f64),
    candidates: &[(FittedTarget, Vector3<f64>)],
) -> Range<usize> {
    let Some(centre) = centre_of(candidates, &fitted.0) else {
        return run;
    };
    let w = window_ticks(k.dt, 0.05);
    let n = k.v.len();
    let err = |i: usize, intent: bool| {
        let model = if intent {
            intent_velocity(k, i, &centre, (fitted.1, fitted.2), (lag, gain))
        } else {
            felt(&k.g, i, lag) * gain
        };
        (k.v[i] - model).norm_squared()
    };
    // Split point `b` of [lo, hi): steps before it follow `before`, the rest `!before`.
    let split = |lo: usize, hi: usize, before_intent: bool| {
        (lo..=hi)
            .map(|b| {
                let cost: f64 = (lo..hi).map(|i| err(i, (i < b) == before_intent)).sum();
                (b, cost)
            })
            .min_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)))
            .map_or(lo, |(b, _)| b)
    };
    let start = split(
        run.start.saturating_sub(w),
        (run.start + w).min(run.end),
        false,
    );
    let end = split(
        run.end.saturating_sub(w).max(start),
        (run.end + w).min(n),
        true,
    );
    if end > start { start..end } else { run }
}

/// How the intent over steps `run` ended: at its target, at a re-plan, at the recording's
/// end, or none of these.
fn intent_end(
    model: &EnvironmentModel,
    samples: &[FitSample],
    run: &Range<usize>,
    target: &FittedTarget,
    dt: f64,
) -> IntentEnd {
    // Step i goes from sample i to sample i + 1: the hand's position after the last step.
    let after = run.end;
    if after + 1 >= samples.len() {
        return IntentEnd::RecordingEnd;
    }
    let region = match target {
        FittedTarget::Border(b) => model
            .borders
            .iter()
            .find(|x| &x.label == b)
            .map(|x| x.region),
        FittedTarget::Place(p) => model.place_named(p).map(|x| x.region),
    };
    if region.is_some_and(|r| r.contains(&samples[after].pose.position)) {
        return IntentEnd::Reached;
    }
    let w = window_ticks(dt, 0.05);
    let near = after.saturating_sub(w)..(after + w + 1).min(samples.len());
    if samples[near].iter().any(|s| s.plan) {
        IntentEnd::Replanned
    } else {
        IntentEnd::GaveUp
    }
}

/// Three rounds of delay and gain on the following steps, then the own-motion steps.
fn follow_rounds(
    k: &Kinematics,
    max_lag: usize,
    sigma: f64,
    mut follow: Vec<bool>,
) -> (usize, f64, Vec<bool>) {
    let (mut lag, mut gain) = (0, 0.0);
    let mut own = Vec::new();
    for _ in 0..3 {
        (lag, gain) = delay_and_gain(k, max_lag, &follow);
        own = own_motion(k, lag, gain, sigma);
        follow = own.iter().map(|o| !o).collect();
    }
    (lag, gain, own)
}

/// The delay, gain and own-motion steps of the best start: the steps still or along the force
/// (`along`), and up to [`CONSENSUS_STARTS`] delays and gains many steps agree with
/// ([`hand_fit::consensus_peaks`]), which own movements cannot pull when they make most of
/// the recording. A consensus start within 5 % of the first's gain is not tried. The starts
/// are compared on the steps taken every 10 ms ([`Kinematics::every`]): each runs its rounds
/// there, and the best has the least squared error of following and intents
/// ([`start_error`]; the first on a tie). A consensus start that wins with a gain more than
/// 5 % from the first's runs its rounds again on every step, from its delay and gain.
fn best_start(
    k: &Kinematics,
    (max_lag, noise): (usize, f64),
    along: &[bool],
    candidates: &[(FittedTarget, Vector3<f64>)],
) -> (usize, f64, Vec<bool>) {
    let first = follow_rounds(k, max_lag, noise, along.to_vec());
    let off_first = |gain: f64| (gain - first.1).abs() > 0.05 * first.1.abs();
    let input = ConsensusInput {
        v: &k.v,
        g: &k.g,
        noise,
        max_lag,
        dt: k.dt,
    };
    let peaks: Vec<_> = hand_fit::consensus_peaks(&input, CONSENSUS_STARTS)
        .into_iter()
        .filter(|c| off_first(c.gain))
        .collect();
    if peaks.is_empty() {
        return first;
    }
    let s = window_ticks(k.dt, 0.01);
    let kd = k.every(s);
    let coarse = |lag: usize| (lag + s / 2) / s;
    let every_own: Vec<bool> = first.2.iter().step_by(s).copied().collect();
    let mut best = (
        None,
        start_error(&kd, (coarse(first.0), first.1), &every_own, candidates),
    );
    let input = ConsensusInput {
        v: &kd.v,
        g: &kd.g,
        max_lag: coarse(max_lag),
        dt: kd.dt,
        ..input
    };
    for c in peaks {
        let agree = (0..kd.v.len())
            .map(|i| input.agrees(i, coarse(c.lag), c.gain))
            .collect();
        let (lag, gain, own) = follow_rounds(&kd, coarse(max_lag), noise, agree);
        let e = start_error(&kd, (lag, gain), &own, candidates);
        if e < best.1 {
            best = (Some((lag * s, gain)), e);
        }
    }
    match best.0 {
        // A start that ends at the first's gain is the first (its delay found on every step).
        Some((lag, gain)) if off_first(gain) => {
            let follow = own_motion(k, lag, gain, noise).iter().map(|o| !o).collect();
            follow_rounds(k, max_lag, noise, follow)
        }
        _ => first,
    }
}

/// Squared error of following at `(lag, gain)` outside `own`, plus that of the best intent
/// over each of its runs (constant speed or minimum jerk).
fn start_error(
    k: &Kinematics,
    (lag, gain): (usize, f64),
    own: &[bool],
    candidates: &[(FittedTarget, Vector3<f64>)],
) -> f64 {
    let follow = |r: Range<usize>| -> f64 {
        r.map(|i| (k.v[i] - felt(&k.g, i, lag) * gain).norm_squared())
            .sum()
    };
    let mut sse = 0.0;
    let mut last = 0;
    for r in runs(own) {
        sse += follow(last..r.start);
        last = r.end;
        sse += match fit_intent(k, r.clone(), lag, gain, candidates) {
            None => follow(r),
            Some((target, ignore, speed, constant)) => {
                let jerk = centre_of(candidates, &target).map_or(f64::INFINITY, |c| {
                    fit_jerk(k, &r, (ignore, speed), &c, (lag, gain)).1
                });
                constant.min(jerk)
            }
        };
    }
    sse + follow(last..k.v.len())
}

/// Averages every per-step series of `k` over `m` steps.
fn smooth(k: &mut Kinematics, m: usize) {
    k.window = m;
    if m <= 1 {
        return;
    }
    k.v = hand_fit::moving_average(&k.v, m);
    k.w = hand_fit::moving_average(&k.w, m);
    k.g = hand_fit::moving_average(&k.g, m);
    k.torque = hand_fit::moving_average(&k.torque, m);
    k.pos = hand_fit::moving_average(&k.pos, m);
}

/// Fits the participant model to `samples` (one per tick, in order) in `model`'s scene.
pub fn fit_participant(
    model: &EnvironmentModel,
    samples: &[FitSample],
    opts: &FitOptions,
) -> Result<ParticipantFit, FitError> {
    let mut k = kinematics(samples, opts)?;
    if k.g.iter().all(|g| g.norm_squared() == 0.0) {
        return Err(FitError::NoGuidance);
    }
    let positions: Vec<Vector3<f64>> = samples
        .iter()
        .map(|s| Vector3::from(s.pose.position))
        .collect();
    let stochastic = hand_fit::stochastic(&positions, k.dt);
    let sigma = stochastic
        .velocity_noise
        .unwrap_or_else(|| noise_level(&k.v));
    let m = hand_fit::window(&stochastic, sigma, k.dt);
    smooth(&mut k, m);
    let noise = hand_fit::window_noise(&stochastic, sigma, k.dt, m);
    let max_lag = ((opts.max_delay_s / k.dt).round() as usize).min(k.v.len() / 2);
    let along = initial_follow(&k, noise);
    let candidates = targets(model);
    let (mut lag, mut gain, mut own) = best_start(&k, (max_lag, noise), &along, &candidates);
    let limit = opts.force_limit.max(1e-9);
    let follow: Vec<bool> = own.iter().map(|o| !o).collect();
    // The family is chosen on the still or along-the-force ticks, less long own movements
    // (`hand_fit` module documentation).
    let mut long_own = own.clone();
    drop_short_runs(&mut long_own, window_ticks(k.dt, 0.5));
    let choice_mask: Vec<bool> = along.iter().zip(&long_own).map(|(a, o)| *a && !o).collect();
    let family = hand_fit::choose_family(&ChoiceInput {
        v: &k.v,
        g_raw: &k.g_raw,
        follow: &choice_mask,
        window: m,
        dt: k.dt,
        limit,
        max_lag,
    });
    if family.chosen != Family::FIRST_ORDER {
        k.g = hand_fit::moving_average(&family.chosen.transform(&k.g_raw, limit, k.dt), m);
        (lag, gain, own) = follow_rounds(&k, max_lag, noise, follow);
    }
    let follow: Vec<bool> = own.iter().map(|o| !o).collect();
    let bootstrap = hand_fit::bootstrap(&BootstrapInput {
        v: &k.v,
        g: &k.g,
        follow: &follow,
        lag,
        max_lag,
        dt: k.dt,
    });
    let fitted: Vec<(Range<usize>, FittedIntent, f64)> = runs(&own)
        .into_iter()
        .filter_map(|r| {
            let first = fit_intent(&k, r.clone(), lag, gain, &candidates)?;
            let r = refine_run(&k, r, &first, (lag, gain), &candidates);
            let (target, ignore_guidance, speed, sse) =
                fit_intent(&k, r.clone(), lag, gain, &candidates)?;
            let ended = intent_end(model, samples, &r, &target, k.dt);
            let intent = FittedIntent {
                from_time: k.time[r.start],
                last_time: k.time[r.end - 1],
                ended,
                target,
                ignore_guidance,
                speed,
                duration_s: None,
            };
            Some((r, intent, sse))
        })
        .collect();
    let intents = choose_profile(&k, fitted, (lag, gain), &candidates);
    finish(
        model,
        samples,
        &k,
        opts,
        Parts {
            lag,
            gain,
            sigma,
            intents,
            family,
            stochastic,
            bootstrap,
        },
    )
}

/// The minimum-jerk movement of an intent over `run` at `speed`: (start time, duration).
fn jerk_profile(
    k: &Kinematics,
    run: &Range<usize>,
    centre: &Vector3<f64>,
    speed: f64,
) -> (f64, f64) {
    let d = (centre - k.pos[run.start]).norm();
    (k.time[run.start], (1.875 * d / speed.max(1e-9)).max(k.dt))
}

/// The best minimum-jerk speed of an intent (grid around its constant speed) and its SSE.
fn fit_jerk(
    k: &Kinematics,
    run: &Range<usize>,
    (ignore, speed): (bool, f64),
    centre: &Vector3<f64>,
    (lag, gain): (usize, f64),
) -> (f64, f64) {
    let base = speed.max(1e-3);
    (0..=34)
        .map(|j| base * (0.8 + 0.05 * j as f64))
        .map(|speed| {
            let profile = Some(jerk_profile(k, run, centre, speed));
            let sse: f64 = run
                .clone()
                .map(|i| {
                    let mode = (ignore, speed * profile_at(profile, k.time[i]));
                    (k.v[i] - intent_velocity(k, i, centre, mode, (lag, gain))).norm_squared()
                })
                .sum();
            (speed, sse)
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((base, f64::INFINITY))
}

/// Chooses constant or minimum-jerk speed profiles for all intents (the least total squared
/// error, minimum-jerk only if [`hand_fit::PARSIMONY`] better).
fn choose_profile(
    k: &Kinematics,
    fitted: Vec<(Range<usize>, FittedIntent, f64)>,
    fit: (usize, f64),
    candidates: &[(FittedTarget, Vector3<f64>)],
) -> Vec<(Range<usize>, FittedIntent)> {
    let centre = |t: &FittedTarget| centre_of(candidates, t);
    let jerk: Vec<Option<(f64, f64)>> = fitted
        .iter()
        .map(|(r, i, _)| {
            centre(&i.target).map(|c| fit_jerk(k, r, (i.ignore_guidance, i.speed), &c, fit))
        })
        .collect();
    let constant: f64 = fitted.iter().map(|(_, _, sse)| sse).sum();
    let minimum: f64 = jerk.iter().map(|j| j.map_or(f64::INFINITY, |j| j.1)).sum();
    let use_jerk = !fitted.is_empty() && minimum < constant * (1.0 - hand_fit::PARSIMONY);
    fitted
        .into_iter()
        .zip(jerk)
        .map(|((r, mut i, _), j)| {
            if let (true, Some((speed, _)), Some(c)) = (use_jerk, j, centre(&i.target)) {
                i.speed = speed;
                i.duration_s = Some(jerk_profile(k, &r, &c, speed).1);
            }
            (r, i)
        })
        .collect()
}

/// The estimates [`finish`] turns into a [`ParticipantFit`].
struct Parts {
    lag: usize,
    gain: f64,
    sigma: f64,
    /// Each intent with the steps it spans.
    intents: Vec<(Range<usize>, FittedIntent)>,
    family: FamilyChoice,
    stochastic: Stochastic,
    bootstrap: hand_fit::Bootstrap,
}

fn finish(
    model: &EnvironmentModel,
    samples: &[FitSample],
    k: &Kinematics,
    opts: &FitOptions,
    p: Parts,
) -> Result<ParticipantFit, FitError> {
    let mut warnings = Vec::new();
    let speed_identified = !p.intents.is_empty();
    let speed = if speed_identified {
        let weighted: f64 = p
            .intents
            .iter()
            .map(|(r, i)| i.speed * r.len() as f64)
            .sum();
        let total: f64 = p.intents.iter().map(|(r, _)| r.len() as f64).sum();
        let own = weighted / total;
        if own < p.gain {
            // The script's following speed is compliance x speed with compliance at most 1:
            // an own speed under the gain would slow the replayed following (a constant
            // profile fitted to bell-shaped movements gives their mean speed, half the peak).
            warnings.push(format!(
                "the own movements ({own:.3} m/s) are slower than the following gain ({:.3} m/s): speed = gain, compliance 1",
                p.gain
            ));
        }
        own.max(p.gain)
    } else {
        warnings.push(
            "no own intent in the recording: speed and compliance cannot be told apart (only their product, the gain, moves the hand); compliance 1 assumed".to_string(),
        );
        p.gain
    };
    let compliance = if speed > 0.0 {
        (p.gain / speed).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut bootstrap = p.bootstrap.clone();
    if speed_identified {
        let intents: Vec<(usize, f64)> =
            p.intents.iter().map(|(r, i)| (r.len(), i.speed)).collect();
        bootstrap.speed = Some(hand_fit::speed_interval(&intents).at_least(p.gain));
    }
    let predicted = predict(k, &p, model);
    let (r2, rms) = r2_and_rms(&k.v, &predicted);
    if r2.is_nan() || r2 < opts.min_r2 {
        return Err(FitError::TooNoisy {
            r2,
            min_r2: opts.min_r2,
        });
    }
    let turn_gain = turn_gain(k, p.lag, &p.intents);
    if turn_gain.is_none() {
        warnings.push("no guidance torque: turn gain not identified (0 assumed)".to_string());
    }
    let minimum_jerk = p.intents.iter().any(|(_, i)| i.duration_s.is_some());
    let folds = p
        .family
        .folds
        .iter()
        .map(|&(lag, gain)| (lag as f64 * k.dt, gain))
        .collect();
    Ok(ParticipantFit {
        params: FittedParams {
            compliance,
            reaction_delay: p.lag as f64 * k.dt,
            speed,
            noise: p.sigma,
            turn_gain: turn_gain.unwrap_or(0.0),
            lag: p.family.chosen.lag_s,
            saturation_force: p.family.chosen.saturation_n,
            minimum_jerk,
            tremor: p.stochastic.tremor,
            tremor_hz: p.stochastic.tremor_hz,
            tracker_noise: p.stochastic.tracker_noise,
        },
        gain: p.gain,
        intents: p.intents.into_iter().map(|(_, i)| i).collect(),
        route: route(model, samples),
        quality: FitQuality {
            samples: k.v.len(),
            r2_velocity: r2,
            residual_rms: rms,
            speed_identified,
            warnings,
            smoothing_s: k.window as f64 * k.dt,
            family: p.family,
            folds,
            bootstrap,
        },
    })
}

/// The velocity the fitted model predicts at every step.
fn predict(k: &Kinematics, p: &Parts, model: &EnvironmentModel) -> Vec<Vector3<f64>> {
    let mut out: Vec<Vector3<f64>> = (0..k.v.len())
        .map(|i| felt(&k.g, i, p.lag) * p.gain)
        .collect();
    let centres = targets(model);
    for (run, intent) in &p.intents {
        let Some(centre) = centre_of(&centres, &intent.target) else {
            continue;
        };
        let profile = intent.duration_s.map(|d| (intent.from_time, d));
        for i in run.clone() {
            let mode = (
                intent.ignore_guidance,
                intent.speed * profile_at(profile, k.time[i]),
            );
            out[i] = intent_velocity(k, i, &centre, mode, (p.lag, p.gain));
        }
    }
    out
}

/// `R²` of `predicted` against `v` (about the mean velocity) and the residual RMS per axis.
fn r2_and_rms(v: &[Vector3<f64>], predicted: &[Vector3<f64>]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let mean = v.iter().sum::<Vector3<f64>>() / n;
    let sst: f64 = v.iter().map(|x| (x - mean).norm_squared()).sum();
    let sse: f64 = v
        .iter()
        .zip(predicted)
        .map(|(a, b)| (a - b).norm_squared())
        .sum();
    let r2 = if sst > 0.0 { 1.0 - sse / sst } else { 0.0 };
    (r2, (sse / (3.0 * n)).sqrt())
}

/// Least-squares turn gain outside intents that ignore the guidance; `None` without torque.
fn turn_gain(k: &Kinematics, lag: usize, intents: &[(Range<usize>, FittedIntent)]) -> Option<f64> {
    let ignoring: Vec<&Range<usize>> = intents
        .iter()
        .filter(|(_, i)| i.ignore_guidance)
        .map(|(r, _)| r)
        .collect();
    let (mut wt, mut tt) = (0.0, 0.0);
    for i in (0..k.w.len()).filter(|i| !ignoring.iter().any(|r| r.contains(i))) {
        let t = felt(&k.torque, i, lag);
        wt += k.w[i].dot(&t);
        tt += t.norm_squared();
    }
    (tt > 0.0).then(|| wt / tt)
}

/// The places the hand passed through, in order: the place it is in is kept while it stays
/// inside; on leaving it, the lowest-id place containing the hand is next.
pub fn route(model: &EnvironmentModel, samples: &[FitSample]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut current = None;
    for s in samples {
        let inside = model.places_containing(&s.pose.position);
        if current.is_some_and(|c| inside.contains(&c)) {
            continue;
        }
        if let Some(&next) = inside.first() {
            current = Some(next);
            out.push(model.places[next.0 as usize].name.clone());
        }
    }
    out
}
