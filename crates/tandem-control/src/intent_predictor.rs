//! The paper's *Intent predictor* (§3.3, §4.3.2), after Dragan & Srinivasa (the paper's
//! [9]): within the current *Place*, the potential goals are its *Borders*; the predictor
//! keeps a probability over them from the observed motion and decides a topological
//! re-plan when the user clearly heads for a border other than the planned one.
//!
//! # Formula
//!
//! For each candidate border *g* (at most [`MAX_CANDIDATES`]), with the motion ξ_S→Q from
//! the window start *S* to the current position *Q*:
//!
//! `P(g | ξ_S→Q) ∝ exp(−β·C(ξ_S→Q) − β·V_g(Q)) / exp(−β·V_g(S)) · P(g)`
//!
//! * `C(ξ_S→Q)` — the cost of the path travelled: its length in metres (summed over every
//!   update);
//! * `V_g(x)` — the cost-to-go from *x* to border *g*: the straight-line (Euclidean)
//!   distance from *x* to *g*'s region (an axis-aligned box; 0 inside it);
//! * `β` — the rationality ([`IntentConfig::rationality`], 1/m): how many nats of evidence
//!   one metre of progress toward a border is worth;
//! * `P(g)` — the prior: uniform, with the planned border's weight multiplied by
//!   [`IntentConfig::planned_prior`] (≥ 1 favours the plan).
//!
//! It is evaluated in log space, `ℓ_g = ln P(g) − β·(C + V_g(Q) − V_g(S))`, and normalised
//! by log-sum-exp (`p_g = exp(ℓ_g − max ℓ) / Σ exp(ℓ_h − max ℓ)`), so that arbitrarily
//! large distances neither underflow nor overflow. Note that `C` is common to every goal,
//! so it cancels in the normalisation: what discriminates the borders is the progress
//! `V_g(S) − V_g(Q)` made toward each of them. It is kept in the formula (and reported as
//! [`IntentEstimate::path_cost`]) to stay the paper's estimator.
//!
//! # Short horizon
//!
//! With `horizon_s = None`, *S* is the start of the step (given to
//! [`IntentPredictor::reset`]), exactly as in [9]. By default (`horizon_s = Some(1.5)`),
//! *S* is instead the position `horizon_s` seconds ago (or the step start, if more recent),
//! taken from a ring of anchors kept every `anchor_period_s`. The reason: over a whole
//! step the evidence accumulates, so a user who first went along the planned direction
//! for a while and then changes his mind would have to undo all that progress before the
//! new border could dominate; with a sliding window, only the last `horizon_s` of motion
//! count, so late intent changes are noticed within about `horizon_s` + dwell. The price
//! is that evidence is bounded by what the user travels in the window: to reach
//! probability `p` against `n` equally-unaffected candidates one needs about
//! `β·Δ ≥ ln(p/(1−p) · Σ other priors / own prior)` of progress `Δ` within the window
//! (defaults: ≈ 0.22 m in 1.5 s against the planned border and two others).
//!
//! # Decision
//!
//! When the most likely border is not the planned one and its probability is
//! ≥ `threshold`, continuously (same border, every update) for `dwell_s` seconds of session
//! time, [`IntentDecision::Replan`] is emitted **once**; the predictor then stays silent
//! until the next [`IntentPredictor::reset`] (a new plan or step). While the condition
//! holds but the dwell has not elapsed, the decision is [`IntentDecision::Considering`].
//! With `planned = None` (no plan yet), every border counts as "other".
//!
//! [`IntentPredictor::update`] does not allocate: candidates and probabilities are stored
//! inline ([`InlineVec`]) and the anchor ring is allocated in [`IntentPredictor::new`].

use crate::error::{ControlError, Result, check};
use crate::inline_vec::InlineVec;
use crate::trajectory::Ring;
use serde::{Deserialize, Serialize};
use tandem_model::ErrNum;
use tandem_model::distance as dist;
use tandem_model::{BorderId, Region};

/// The most candidate borders a place may have for the predictor.
pub const MAX_CANDIDATES: usize = 16;

/// A potential goal: a border of the current place.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// The border.
    pub border: BorderId,
    /// Its centre (where the planner would aim), metres.
    pub centre: [f64; 3],
    /// Its region (the overlap of the two places); `V_g` is the distance to it.
    pub region: Region,
}

impl Default for Candidate {
    fn default() -> Self {
        Self {
            border: BorderId(0),
            centre: [0.0; 3],
            region: Region {
                min: [0.0; 3],
                max: [0.0; 3],
            },
        }
    }
}

impl From<(BorderId, [f64; 3], Region)> for Candidate {
    fn from((border, centre, region): (BorderId, [f64; 3], Region)) -> Self {
        Self {
            border,
            centre,
            region,
        }
    }
}

impl Candidate {
    /// `V_g(x)` without β: Euclidean distance from `x` to the region (0 inside).
    pub fn distance(&self, x: &[f64; 3]) -> f64 {
        let mut s = 0.0;
        for i in 0..3 {
            let d = (self.region.min[i] - x[i])
                .max(x[i] - self.region.max[i])
                .max(0.0);
            s += d * d;
        }
        s.sqrt()
    }

    fn is_valid(&self) -> bool {
        self.centre.iter().all(|v| v.is_finite())
            && (0..3).all(|i| {
                self.region.min[i].is_finite()
                    && self.region.max[i].is_finite()
                    && self.region.min[i] <= self.region.max[i]
            })
    }
}

/// Parameters of the intent predictor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IntentConfig {
    /// Rationality β, 1/m (> 0): nats of evidence per metre of progress. Default 10.
    pub rationality: f64,
    /// Prior weight of the planned border relative to the others' 1 (> 0). Default 2.
    pub planned_prior: f64,
    /// Probability a non-planned border must reach to be considered, in (0, 1]. Default 0.7.
    pub threshold: f64,
    /// How long (s, session time) it must hold before a re-plan is decided, ≥ 0. Default 0.3.
    pub dwell_s: f64,
    /// Sliding window length (s, > 0), or `None` for the whole step. Default `Some(1.5)`.
    pub horizon_s: Option<f64>,
    /// Anchor period of the sliding window (s, > 0); its resolution. Default 0.01.
    pub anchor_period_s: f64,
}

impl Default for IntentConfig {
    fn default() -> Self {
        Self {
            rationality: 10.0,
            planned_prior: 2.0,
            threshold: 0.7,
            dwell_s: 0.3,
            horizon_s: Some(1.5),
            anchor_period_s: 0.01,
        }
    }
}

/// Upper bound on `horizon_s / anchor_period_s` (the anchor ring's size).
const MAX_ANCHORS: f64 = 1_000_000.0;

impl IntentConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        const C: &str = "intent";
        let pos = |v: f64| v.is_finite() && v > 0.0;
        check(pos(self.rationality), C, "rationality", || {
            format!(
                "must be finite and > 0 (1/m), got {}",
                ErrNum(self.rationality)
            )
        })?;
        check(pos(self.planned_prior), C, "planned_prior", || {
            format!("must be finite and > 0, got {}", ErrNum(self.planned_prior))
        })?;
        check(
            self.threshold > 0.0 && self.threshold <= 1.0,
            C,
            "threshold",
            || format!("must be in (0, 1], got {}", ErrNum(self.threshold)),
        )?;
        check(
            self.dwell_s.is_finite() && self.dwell_s >= 0.0,
            C,
            "dwell_s",
            || format!("must be finite and ≥ 0, got {}", ErrNum(self.dwell_s)),
        )?;
        check(pos(self.anchor_period_s), C, "anchor_period_s", || {
            format!(
                "must be finite and > 0, got {}",
                ErrNum(self.anchor_period_s)
            )
        })?;
        if let Some(h) = self.horizon_s {
            check(pos(h), C, "horizon_s", || {
                format!("must be finite and > 0 when given, got {}", ErrNum(h))
            })?;
            check(
                h / self.anchor_period_s <= MAX_ANCHORS,
                C,
                "horizon_s",
                || {
                    format!(
                        "horizon_s / anchor_period_s must be ≤ {MAX_ANCHORS}, got {}",
                        h / self.anchor_period_s
                    )
                },
            )?;
        }
        Ok(())
    }

    fn anchor_capacity(&self) -> usize {
        match self.horizon_s {
            Some(h) => (h / self.anchor_period_s).ceil() as usize + 3,
            None => 1,
        }
    }
}

/// The probability of one candidate border.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BorderProbability {
    /// The border.
    pub border: BorderId,
    /// `P(g | ξ_S→Q)`.
    pub probability: f64,
}

impl Default for BorderProbability {
    fn default() -> Self {
        Self {
            border: BorderId(0),
            probability: 0.0,
        }
    }
}

/// What the predictor asks of the topological planner.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum IntentDecision {
    /// Keep the current plan.
    #[default]
    Keep,
    /// Another border dominates but not yet for the dwell time.
    Considering {
        /// The dominating border.
        via: BorderId,
        /// Its probability.
        probability: f64,
        /// How long it has dominated, seconds.
        held_s: f64,
    },
    /// Re-plan the topological path through `via` (emitted once per reset).
    Replan {
        /// The border the user heads for.
        via: BorderId,
        /// Its probability.
        probability: f64,
    },
}

/// The predictor's output, recorded every update.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct IntentEstimate {
    /// Session time of the update, seconds.
    pub t: f64,
    /// One probability per candidate, sorted by border id; they sum to 1.
    pub probabilities: InlineVec<BorderProbability, MAX_CANDIDATES>,
    /// The most probable border (lowest id on ties); `None` without candidates.
    pub most_likely: Option<BorderId>,
    /// `C(ξ_S→Q)`: length travelled from the window start *S*, metres.
    pub path_cost: f64,
    /// The decision.
    pub decision: IntentDecision,
}

impl IntentEstimate {
    /// The probability of `border` (0 when it is not a candidate).
    pub fn probability(&self, border: BorderId) -> f64 {
        self.probabilities
            .iter()
            .find(|p| p.border == border)
            .map_or(0.0, |p| p.probability)
    }
}

#[derive(Clone, Copy, Debug, Default)]
struct Anchor {
    t: f64,
    position: [f64; 3],
    /// Path length from the step start to here.
    cost: f64,
}

/// The intent predictor over the borders of the current place.
#[derive(Clone, Debug)]
pub struct IntentPredictor {
    config: IntentConfig,
    candidates: InlineVec<Candidate, MAX_CANDIDATES>,
    log_prior: [f64; MAX_CANDIDATES],
    planned: Option<BorderId>,
    anchors: Ring<Anchor>,
    last_t: f64,
    last_position: [f64; 3],
    cost: f64,
    pending: Option<(BorderId, f64)>,
    fired: bool,
    estimate: IntentEstimate,
}

impl IntentPredictor {
    /// A predictor without candidates (it returns empty estimates until
    /// [`Self::reset`]); allocates the anchor ring.
    pub fn new(config: IntentConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            anchors: Ring::new(config.anchor_capacity()),
            config,
            candidates: InlineVec::new(),
            log_prior: [0.0; MAX_CANDIDATES],
            planned: None,
            last_t: f64::NEG_INFINITY,
            last_position: [0.0; 3],
            cost: 0.0,
            pending: None,
            fired: false,
            estimate: IntentEstimate::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &IntentConfig {
        &self.config
    }

    /// The candidates, sorted by border id.
    pub fn candidates(&self) -> &[Candidate] {
        &self.candidates
    }

    /// The planned border of the current step.
    pub fn planned(&self) -> Option<BorderId> {
        self.planned
    }

    /// The latest estimate.
    pub fn estimate(&self) -> &IntentEstimate {
        &self.estimate
    }

    /// True once a re-plan was decided since the last reset.
    pub fn has_decided(&self) -> bool {
        self.fired
    }

    /// Starts a new step (or a new plan): the candidate borders of the place, the planned
    /// one, and the start *S* (`t`, `position`). Re-arms the decision. On error the
    /// predictor is left without candidates.
    pub fn reset(
        &mut self,
        candidates: &[Candidate],
        planned: Option<BorderId>,
        t: f64,
        position: [f64; 3],
    ) -> Result<()> {
        self.candidates.clear();
        self.planned = None;
        self.anchors.clear();
        self.pending = None;
        self.fired = false;
        self.cost = 0.0;
        self.estimate = IntentEstimate::default();
        if !t.is_finite() {
            return Err(ControlError::NonFinite { what: "time" });
        }
        if !position.iter().all(|v| v.is_finite()) {
            return Err(ControlError::NonFinite { what: "position" });
        }
        if candidates.len() > MAX_CANDIDATES {
            return Err(ControlError::TooManyCandidates {
                count: candidates.len(),
                max: MAX_CANDIDATES,
            });
        }
        let mut sorted: InlineVec<Candidate, MAX_CANDIDATES> = InlineVec::new();
        for c in candidates {
            if !c.is_valid() {
                return Err(ControlError::InvalidCandidate(c.border));
            }
            if sorted.iter().any(|s| s.border == c.border) {
                return Err(ControlError::DuplicateCandidate(c.border));
            }
            let _ = sorted.push(*c);
        }
        sorted.as_mut_slice().sort_unstable_by_key(|c| c.border);
        if let Some(p) = planned
            && !sorted.iter().any(|c| c.border == p)
        {
            return Err(ControlError::PlannedNotACandidate(p));
        }
        let weight = |c: &Candidate| {
            if Some(c.border) == planned {
                self.config.planned_prior
            } else {
                1.0
            }
        };
        let total: f64 = sorted.iter().map(weight).sum();
        for (i, c) in sorted.iter().enumerate() {
            self.log_prior[i] = libm::log(weight(c) / total);
        }
        self.candidates = sorted;
        self.planned = planned;
        self.last_t = t;
        self.last_position = position;
        self.anchors.push(Anchor {
            t,
            position,
            cost: 0.0,
        });
        self.compute(t, position);
        Ok(())
    }

    /// One update at session time `t` with the current position `Q`. A non-finite input or
    /// an earlier `t` is ignored: the previous estimate is returned (with its decision
    /// turned to `Keep` if it was the one-shot `Replan`).
    pub fn update(&mut self, t: f64, position: [f64; 3]) -> IntentEstimate {
        if !t.is_finite() || t < self.last_t || !position.iter().all(|v| v.is_finite()) {
            let mut e = self.estimate;
            if matches!(e.decision, IntentDecision::Replan { .. }) {
                e.decision = IntentDecision::Keep;
            }
            return e;
        }
        if self.candidates.is_empty() {
            self.last_t = t;
            self.estimate = IntentEstimate {
                t,
                ..IntentEstimate::default()
            };
            return self.estimate;
        }
        self.cost += dist(&self.last_position, &position);
        self.last_t = t;
        self.last_position = position;
        if let Some(h) = self.config.horizon_s {
            let newest = self.anchors.newest().map_or(f64::NEG_INFINITY, |a| a.t);
            if t - newest + crate::trajectory::MIN_DT >= self.config.anchor_period_s {
                self.anchors.push(Anchor {
                    t,
                    position,
                    cost: self.cost,
                });
            }
            while self.anchors.len() >= 2 && self.anchors.get(1).is_some_and(|a| a.t <= t - h) {
                self.anchors.pop_oldest();
            }
        }
        self.compute(t, position);
        self.estimate
    }

    fn compute(&mut self, t: f64, q: [f64; 3]) {
        let start = self.anchors.oldest().unwrap_or(Anchor {
            t,
            position: q,
            cost: self.cost,
        });
        let beta = self.config.rationality;
        let path_cost = (self.cost - start.cost).max(0.0);
        let n = self.candidates.len();
        let mut log_w = [f64::NEG_INFINITY; MAX_CANDIDATES];
        let mut max = f64::NEG_INFINITY;
        for (i, c) in self.candidates.iter().enumerate() {
            let l = self.log_prior[i]
                - beta * (path_cost + c.distance(&q) - c.distance(&start.position));
            log_w[i] = l;
            max = max.max(l);
        }
        let mut sum = 0.0;
        for l in &mut log_w[..n] {
            *l = libm::exp(*l - max);
            sum += *l;
        }
        let mut probabilities = InlineVec::new();
        let mut best: Option<(BorderId, f64)> = None;
        for (i, c) in self.candidates.iter().enumerate() {
            let p = log_w[i] / sum;
            let _ = probabilities.push(BorderProbability {
                border: c.border,
                probability: p,
            });
            if best.is_none_or(|(_, bp)| p > bp) {
                best = Some((c.border, p));
            }
        }
        let decision = self.decide(t, best);
        self.estimate = IntentEstimate {
            t,
            probabilities,
            most_likely: best.map(|b| b.0),
            path_cost,
            decision,
        };
    }

    fn decide(&mut self, t: f64, best: Option<(BorderId, f64)>) -> IntentDecision {
        if self.fired {
            return IntentDecision::Keep;
        }
        let Some((via, probability)) = best else {
            return IntentDecision::Keep;
        };
        if Some(via) == self.planned || probability < self.config.threshold {
            self.pending = None;
            return IntentDecision::Keep;
        }
        let since = match self.pending {
            Some((b, since)) if b == via => since,
            _ => {
                self.pending = Some((via, t));
                t
            }
        };
        let held_s = t - since;
        if held_s >= self.config.dwell_s {
            self.fired = true;
            self.pending = None;
            IntentDecision::Replan { via, probability }
        } else {
            IntentDecision::Considering {
                via,
                probability,
                held_s,
            }
        }
    }
}
