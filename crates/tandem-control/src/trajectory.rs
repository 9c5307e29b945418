//! The paper's *Trajectory* and *Step trajectory* (§4.3.2): the recorded motion of the
//! manipulated object, from which the *Authority controller* and the *Intent predictor*
//! take the instantaneous movement.
//!
//! * [`Trajectory`] — the whole session: a fixed-capacity ring of decimated samples (one
//!   kept every [`TrajectoryConfig::session_period_s`]; the oldest are overwritten when a
//!   session outlasts the ring), running totals (path length over *every* pushed sample,
//!   duration), and a short full-rate ring from which the instantaneous velocity is taken.
//! * [`StepTrajectory`] — the current topological step: reset by
//!   [`Trajectory::begin_step`]; holds the step's start point *S*, its accumulated path cost
//!   *C(ξ_S→Q)* (the length travelled since *S*) and its own decimated ring.
//!
//! Times are session times in seconds given by the caller; nothing here reads a clock.
//! Every buffer is allocated in [`Trajectory::new`]; [`Trajectory::push`] never allocates.
//!
//! **Velocity** ([`Trajectory::velocity`]) is the finite difference between the newest
//! sample *n* and the newest older sample *o* with `n.t − o.t ≥ velocity_window_s` (or the
//! oldest sample of the full-rate ring when none is that old): `v = (p_n − p_o) / (t_n − t_o)`.
//! When `t_n − t_o ≤ 1e-9 s` (a single sample, or repeated timestamps) it is zero, never NaN.

use crate::error::{ControlError, Result, check};
use serde::{Deserialize, Serialize};
use tandem_model::ErrNum;
use tandem_model::Pose;
use tandem_model::distance as dist;

/// Below this time difference (s) a finite difference is not taken; also the tolerance of
/// the decimation periods (so that 1 ms ticks keep exactly one sample every 10 ms).
pub const MIN_DT: f64 = 1e-9;

/// A fixed-capacity ring buffer: pushing onto a full ring overwrites the oldest value.
/// Allocated once, in [`Ring::new`].
#[derive(Clone, Debug)]
pub struct Ring<T: Copy + Default> {
    buf: Box<[T]>,
    head: usize,
    len: usize,
}

impl<T: Copy + Default> Ring<T> {
    /// An empty ring holding up to `capacity` values (at least one).
    pub fn new(capacity: usize) -> Self {
        Self {
            buf: vec![T::default(); capacity.max(1)].into_boxed_slice(),
            head: 0,
            len: 0,
        }
    }

    /// How many values it can hold.
    pub fn capacity(&self) -> usize {
        self.buf.len()
    }

    /// How many values it holds.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when it holds nothing.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// True when the next push overwrites the oldest value.
    pub fn is_full(&self) -> bool {
        self.len == self.buf.len()
    }

    /// Removes every value (keeps the storage).
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    /// Appends `value`, overwriting the oldest when full.
    pub fn push(&mut self, value: T) {
        let cap = self.buf.len();
        let idx = (self.head + self.len) % cap;
        self.buf[idx] = value;
        if self.len == cap {
            self.head = (self.head + 1) % cap;
        } else {
            self.len += 1;
        }
    }

    /// Removes and returns the oldest value.
    pub fn pop_oldest(&mut self) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        let v = self.buf[self.head];
        self.head = (self.head + 1) % self.buf.len();
        self.len -= 1;
        Some(v)
    }

    /// The `i`-th value, oldest first.
    pub fn get(&self, i: usize) -> Option<T> {
        (i < self.len).then(|| self.buf[(self.head + i) % self.buf.len()])
    }

    /// The oldest value.
    pub fn oldest(&self) -> Option<T> {
        self.get(0)
    }

    /// The newest value.
    pub fn newest(&self) -> Option<T> {
        self.len.checked_sub(1).and_then(|i| self.get(i))
    }

    /// How many of the oldest `n` values (at most [`Self::len`]) satisfy `pred`, when `pred`
    /// holds on a prefix of them (as [`slice::partition_point`]); a binary search.
    pub fn partition_point(&self, n: usize, mut pred: impl FnMut(&T) -> bool) -> usize {
        let (mut lo, mut hi) = (0, n.min(self.len));
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if pred(&self.buf[(self.head + mid) % self.buf.len()]) {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// The values, oldest first.
    pub fn iter(&self) -> impl DoubleEndedIterator<Item = T> + ExactSizeIterator + '_ {
        (0..self.len).map(move |i| self.buf[(self.head + i) % self.buf.len()])
    }
}

/// A timestamped pose.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Session time, seconds.
    pub t: f64,
    /// The manipulated object's pose.
    pub pose: Pose,
}

impl Sample {
    /// Position of the pose, metres.
    pub fn position(&self) -> [f64; 3] {
        self.pose.position
    }
}

/// Sizes and rates of the trajectory buffers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrajectoryConfig {
    /// Keep one session sample every this many seconds (0 keeps every sample). Default 0.05.
    pub session_period_s: f64,
    /// Session ring capacity (samples). Default 72 000 (one hour at 20 Hz).
    pub session_capacity: usize,
    /// Keep one step sample every this many seconds. Default 0.01.
    pub step_period_s: f64,
    /// Step ring capacity (samples). Default 12 000 (two minutes at 100 Hz).
    pub step_capacity: usize,
    /// Finite-difference window of the velocity, seconds. Default 0.05.
    pub velocity_window_s: f64,
    /// Full-rate ring capacity used for the velocity (≥ 2). Default 256, which covers the
    /// window at up to 5 kHz; at higher rates the window is shortened to what the ring holds.
    pub recent_capacity: usize,
}

impl Default for TrajectoryConfig {
    fn default() -> Self {
        Self {
            session_period_s: 0.05,
            session_capacity: 72_000,
            step_period_s: 0.01,
            step_capacity: 12_000,
            velocity_window_s: 0.05,
            recent_capacity: 256,
        }
    }
}

impl TrajectoryConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        const C: &str = "trajectory";
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        check(nonneg(self.session_period_s), C, "session_period_s", || {
            format!(
                "must be finite and ≥ 0, got {}",
                ErrNum(self.session_period_s)
            )
        })?;
        check(nonneg(self.step_period_s), C, "step_period_s", || {
            format!("must be finite and ≥ 0, got {}", ErrNum(self.step_period_s))
        })?;
        check(
            self.velocity_window_s.is_finite() && self.velocity_window_s > 0.0,
            C,
            "velocity_window_s",
            || {
                format!(
                    "must be finite and > 0, got {}",
                    ErrNum(self.velocity_window_s)
                )
            },
        )?;
        let m = MAX_RING_CAPACITY;
        for (name, v, min) in [
            ("session_capacity", self.session_capacity, 1),
            ("step_capacity", self.step_capacity, 1),
            ("recent_capacity", self.recent_capacity, 2),
        ] {
            check((min..=m).contains(&v), C, name, || {
                format!("must be in [{min}, {m}], got {v}")
            })?;
        }
        Ok(())
    }
}

/// Largest ring capacity, samples: an hour at 1 kHz and then some. The rings are allocated
/// when the stack is built; 2^62 used to panic with "capacity overflow".
pub const MAX_RING_CAPACITY: usize = 4_000_000;

/// The paper's *Step trajectory*: the motion since the start *S* of the current
/// topological step.
#[derive(Clone, Debug)]
pub struct StepTrajectory {
    index: u32,
    start: Option<Sample>,
    last: Option<Sample>,
    length: f64,
    samples: Ring<Sample>,
    period_s: f64,
}

impl StepTrajectory {
    fn new(capacity: usize, period_s: f64) -> Self {
        Self {
            index: 0,
            start: None,
            last: None,
            length: 0.0,
            samples: Ring::new(capacity),
            period_s,
        }
    }

    fn restart(&mut self, at: Option<Sample>) {
        self.index = self.index.wrapping_add(1);
        self.start = at;
        self.last = at;
        self.length = 0.0;
        self.samples.clear();
        if let Some(s) = at {
            self.samples.push(s);
        }
    }

    fn push(&mut self, s: Sample) {
        match self.last {
            None => {
                self.start = Some(s);
                self.samples.push(s);
            }
            Some(last) => {
                self.length += dist(&last.pose.position, &s.pose.position);
                let kept = self.samples.newest().map_or(f64::NEG_INFINITY, |k| k.t);
                if s.t - kept + MIN_DT >= self.period_s {
                    self.samples.push(s);
                }
            }
        }
        self.last = Some(s);
    }

    /// How many steps were begun before this one (0 for the first).
    pub fn index(&self) -> u32 {
        self.index
    }

    /// The start point *S* of the step (`None` until a sample arrives).
    pub fn start(&self) -> Option<Sample> {
        self.start
    }

    /// The latest sample *Q* of the step.
    pub fn last(&self) -> Option<Sample> {
        self.last
    }

    /// *C(ξ_S→Q)*: the length travelled since *S*, metres.
    pub fn cost(&self) -> f64 {
        self.length
    }

    /// Time since *S*, seconds.
    pub fn duration(&self) -> f64 {
        match (self.start, self.last) {
            (Some(s), Some(l)) => l.t - s.t,
            _ => 0.0,
        }
    }

    /// The step's decimated samples, oldest first (starting with *S* until it is
    /// overwritten).
    pub fn samples(&self) -> &Ring<Sample> {
        &self.samples
    }
}

/// Running figures of a trajectory, small enough to record every tick.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrajectorySummary {
    /// Latest session time, seconds.
    pub t: f64,
    /// Session duration (latest − first sample time), seconds.
    pub duration_s: f64,
    /// Session path length, metres.
    pub path_length_m: f64,
    /// Index of the current step.
    pub step_index: u32,
    /// Length travelled in the step, metres.
    pub step_cost_m: f64,
    /// Duration of the step, seconds.
    pub step_duration_s: f64,
    /// Instantaneous velocity, m/s.
    pub velocity: [f64; 3],
}

/// The paper's *Trajectory*: the whole session's motion, plus the current
/// [`StepTrajectory`].
#[derive(Clone, Debug)]
pub struct Trajectory {
    config: TrajectoryConfig,
    session: Ring<Sample>,
    recent: Ring<Sample>,
    first: Option<Sample>,
    last: Option<Sample>,
    length: f64,
    pushes: u64,
    step: StepTrajectory,
}

impl Trajectory {
    /// Allocates every buffer; fails on an invalid configuration.
    pub fn new(config: TrajectoryConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            session: Ring::new(config.session_capacity),
            recent: Ring::new(config.recent_capacity),
            step: StepTrajectory::new(config.step_capacity, config.step_period_s),
            first: None,
            last: None,
            length: 0.0,
            pushes: 0,
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &TrajectoryConfig {
        &self.config
    }

    /// Records the pose at session time `t`. Rejects non-finite values and times earlier
    /// than the latest sample (equal times are accepted). Never allocates.
    pub fn push(&mut self, t: f64, pose: Pose) -> Result<()> {
        if !t.is_finite() {
            return Err(ControlError::NonFinite { what: "time" });
        }
        if !pose.is_finite() {
            return Err(ControlError::NonFinite { what: "pose" });
        }
        if let Some(last) = self.last {
            if t < last.t {
                return Err(ControlError::TimeWentBackwards { t, last: last.t });
            }
            self.length += dist(&last.pose.position, &pose.position);
        }
        let s = Sample { t, pose };
        let kept = self.session.newest().map_or(f64::NEG_INFINITY, |k| k.t);
        if self.first.is_none() || t - kept + MIN_DT >= self.config.session_period_s {
            self.session.push(s);
        }
        self.first.get_or_insert(s);
        self.last = Some(s);
        self.recent.push(s);
        self.step.push(s);
        self.pushes += 1;
        Ok(())
    }

    /// Begins a new topological step at the latest sample (its start *S*); before any
    /// sample, the step starts at the next one.
    pub fn begin_step(&mut self) {
        self.step.restart(self.last);
    }

    /// The current step.
    pub fn step(&self) -> &StepTrajectory {
        &self.step
    }

    /// The decimated session samples, oldest first.
    pub fn samples(&self) -> &Ring<Sample> {
        &self.session
    }

    /// The latest full-rate samples, oldest first: those the velocity is taken over.
    pub fn recent(&self) -> &Ring<Sample> {
        &self.recent
    }

    /// The first sample of the session.
    pub fn first(&self) -> Option<Sample> {
        self.first
    }

    /// The latest sample.
    pub fn last(&self) -> Option<Sample> {
        self.last
    }

    /// How many samples were pushed (all of them, not only those kept).
    pub fn push_count(&self) -> u64 {
        self.pushes
    }

    /// Session path length, metres (over every pushed sample).
    pub fn path_length(&self) -> f64 {
        self.length
    }

    /// Session duration, seconds.
    pub fn duration(&self) -> f64 {
        match (self.first, self.last) {
            (Some(f), Some(l)) => l.t - f.t,
            _ => 0.0,
        }
    }

    /// Instantaneous velocity (m/s) by finite difference over the configured window; zero
    /// when fewer than two distinct timestamps are available.
    ///
    /// The older end is the newest earlier sample at least the window before the newest one,
    /// or the oldest sample held when none is. Times never decrease, so `newest − t ≥ window`
    /// holds on a prefix of the ring and a binary search finds that end (the ring holds 256
    /// samples by default; this runs every tick).
    pub fn velocity(&self) -> [f64; 3] {
        let Some(n) = self.recent.newest() else {
            return [0.0; 3];
        };
        let earlier = self.recent.len() - 1;
        let w = self.config.velocity_window_s;
        let far_enough = self.recent.partition_point(earlier, |s| n.t - s.t >= w);
        let o = match far_enough.checked_sub(1) {
            Some(i) => self.recent.get(i),
            None => self.recent.oldest(),
        }
        .unwrap_or(n);
        let dt = n.t - o.t;
        if dt <= MIN_DT {
            return [0.0; 3];
        }
        let (p, q) = (n.pose.position, o.pose.position);
        [0, 1, 2].map(|i| (p[i] - q[i]) / dt)
    }

    /// Running figures for recording.
    pub fn summary(&self) -> TrajectorySummary {
        TrajectorySummary {
            t: self.last.map_or(0.0, |s| s.t),
            duration_s: self.duration(),
            path_length_m: self.length,
            step_index: self.step.index,
            step_cost_m: self.step.length,
            step_duration_s: self.step.duration(),
            velocity: self.velocity(),
        }
    }
}
