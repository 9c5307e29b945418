//! The paper's *Authority controller* (§3.3, §4.3.2): an H-mode (Flemisch et al. 2012,
//! the paper's [13]) that perceives how involved the user is from the motion and scales
//! the *Local planner*'s guidance torsor by an authority weight α — "the more the user is
//! involved, the more authority he has".
//!
//! # Formula
//!
//! Each update gets the session time `t`, the user's velocity **v** (m/s, from
//! [`crate::trajectory::Trajectory::velocity`]) and the guidance force **f** (N, the force
//! part of the unscaled torsor). With `dt = min(t − t_prev, max_dt_s)` (0 on the first
//! update or a repeated time):
//!
//! 1. **Speed weight** — an idle or trembling hand is not disagreeing:
//!    `w = clamp((|v| − idle_speed) / (full_speed − idle_speed), 0, 1)`.
//! 2. **Raw disagreement** — `d_raw = w · (1 − cos θ) / 2 ∈ [0, 1]`, with
//!    `cos θ = v·f / (|v| |f|)`: 0 along the guidance, ½ perpendicular to it, 1 against it.
//!    `d_raw = 0` when `|f| < min_guidance_force` (nothing to disagree with) or `|v| = 0`.
//! 3. **Low-pass** (exact first-order discretisation, time constant `τ = disagreement_tau_s`):
//!    `d ← d + (1 − e^(−dt/τ)) · (d_raw − d)`. A non-finite **v** or **f** leaves `d`
//!    unchanged (no information, no loss of authority).
//! 4. **Hysteresis** — *Following* → *Exploring* when `d > enter_exploring` (`d_hi`);
//!    *Exploring* → *Following* when `d < leave_exploring` (`d_lo`), `d_lo < d_hi`.
//! 5. **Authority** — target `α* = 1` when following, `α_min` when exploring; with
//!    `e = α* − α`, α moves toward α* by
//!    `Δα = sign(e) · min(|e|, clamp(|e| · (1 − e^(−dt/τ_α)), r_min·dt, r_max·dt))`:
//!    a first-order approach (time constant `τ_α = alpha_tau_s`, smooth) whose speed is at
//!    most `r_max` (it never jumps) and at least `r_min` (it never lingers near the
//!    target: it gets there in finite time). α is finally clamped to `[α_min, 1]`.
//!
//! The guidance applied to the device is `α · torsor`.
//!
//! # Documented times
//!
//! For a sustained raw disagreement `D > d_hi` starting from any state, α reaches α_min
//! within `T_explore = τ·ln(D / (D − d_hi)) + (1 − α_min) / r_min` (the filter's crossing of
//! `d_hi` from `d = 0`, then the ramp at no less than `r_min`), plus two ticks of
//! discretisation. After the user follows again (`d_raw = 0`), α is back to ≥ 0.95 within
//! `T_recover = τ·ln(1 / d_lo) + (0.95 − α_min) / r_min` (plus two ticks), whatever the
//! disagreement was (`d ≤ 1`). α never moves faster than `r_max`: going from 1 to α_min
//! takes at least `(1 − α_min) / r_max`. The bounds hold while updates are at most
//! `max_dt_s` apart (longer gaps count as `max_dt_s`).
//!
//! With the defaults (`α_min = 0.2, τ = 0.1 s, d_hi = 0.3, d_lo = 0.15, r_min = 2 /s,
//! r_max = 8 /s`):
//!
//! * pushing **perpendicular** to the guidance at full speed (`D = 0.5`): α reaches α_min
//!   **within 0.5 s** (`0.092 + 0.4 = 0.492 s`); pushing **against** it (`D = 1`): within
//!   0.44 s; in practice about 0.3 s, since the first-order part runs faster than `r_min`;
//! * after following again, α is ≥ 0.95 **within 0.6 s** (`0.190 + 0.375 = 0.565 s`);
//! * α never drops from 1 to α_min in less than 0.1 s;
//! * a user following within ±45° of the guidance (`D ≤ 0.146 < d_lo`) never enters
//!   *Exploring*; an idle user (`|v| ≤ idle_speed = 0.01 m/s`) has `D = 0`.
//!
//! [`AuthorityConfig::time_to_alpha_min_bound`] and [`AuthorityConfig::recovery_time_bound`]
//! compute these bounds for any configuration.

use crate::error::{Result, check};
use serde::{Deserialize, Serialize};
use tandem_model::ErrNum;

/// Parameters of the H-mode. All times in seconds, speeds in m/s, forces in N.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AuthorityConfig {
    /// Lowest authority weight, in (0, 1]. Default 0.2.
    pub alpha_min: f64,
    /// Time constant τ of the disagreement low-pass, > 0. Default 0.1 s.
    pub disagreement_tau_s: f64,
    /// `d_hi`: enter *Exploring* above this filtered disagreement. Default 0.3.
    pub enter_exploring: f64,
    /// `d_lo`: back to *Following* below this filtered disagreement (< `d_hi`). Default 0.15.
    pub leave_exploring: f64,
    /// Speeds up to this weigh 0 (tremor, idle hand). Default 0.01 m/s.
    pub idle_speed: f64,
    /// Speeds from this on weigh 1 (> `idle_speed`). Default 0.05 m/s.
    pub full_speed: f64,
    /// Below this guidance force norm there is no direction to disagree with. Default 1e-3 N.
    pub min_guidance_force: f64,
    /// Time constant τ_α of α's first-order approach, > 0. Default 0.1 s.
    pub alpha_tau_s: f64,
    /// `r_min`: α moves at least this fast toward its target (1/s). Default 2.
    pub alpha_rate_min: f64,
    /// `r_max`: α moves at most this fast (1/s), ≥ `r_min`. Default 8.
    pub alpha_rate_max: f64,
    /// Longer gaps between updates count as this (s), > 0. Default 0.1.
    pub max_dt_s: f64,
}

impl Default for AuthorityConfig {
    fn default() -> Self {
        Self {
            alpha_min: 0.2,
            disagreement_tau_s: 0.1,
            enter_exploring: 0.3,
            leave_exploring: 0.15,
            idle_speed: 0.01,
            full_speed: 0.05,
            min_guidance_force: 1e-3,
            alpha_tau_s: 0.1,
            alpha_rate_min: 2.0,
            alpha_rate_max: 8.0,
            max_dt_s: 0.1,
        }
    }
}

impl AuthorityConfig {
    /// Checks every field and their ordering.
    pub fn validate(&self) -> Result<()> {
        const C: &str = "authority";
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        check(
            self.alpha_min.is_finite() && self.alpha_min > 0.0 && self.alpha_min <= 1.0,
            C,
            "alpha_min",
            || format!("must be in (0, 1], got {}", ErrNum(self.alpha_min)),
        )?;
        check(
            pos(self.disagreement_tau_s),
            C,
            "disagreement_tau_s",
            || {
                format!(
                    "must be finite and > 0, got {}",
                    ErrNum(self.disagreement_tau_s)
                )
            },
        )?;
        check(pos(self.alpha_tau_s), C, "alpha_tau_s", || {
            format!("must be finite and > 0, got {}", ErrNum(self.alpha_tau_s))
        })?;
        check(pos(self.max_dt_s), C, "max_dt_s", || {
            format!("must be finite and > 0, got {}", ErrNum(self.max_dt_s))
        })?;
        check(
            nonneg(self.leave_exploring) && self.leave_exploring < 1.0,
            C,
            "leave_exploring",
            || format!("must be in [0, 1), got {}", ErrNum(self.leave_exploring)),
        )?;
        check(
            self.enter_exploring.is_finite()
                && self.enter_exploring > self.leave_exploring
                && self.enter_exploring < 1.0,
            C,
            "enter_exploring",
            || {
                format!(
                    "must be in (leave_exploring = {}, 1), got {}",
                    self.leave_exploring, self.enter_exploring
                )
            },
        )?;
        check(nonneg(self.idle_speed), C, "idle_speed", || {
            format!("must be finite and ≥ 0, got {}", ErrNum(self.idle_speed))
        })?;
        check(
            self.full_speed.is_finite() && self.full_speed > self.idle_speed,
            C,
            "full_speed",
            || {
                format!(
                    "must be finite and > idle_speed = {}, got {}",
                    self.idle_speed, self.full_speed
                )
            },
        )?;
        check(
            nonneg(self.min_guidance_force),
            C,
            "min_guidance_force",
            || {
                format!(
                    "must be finite and ≥ 0, got {}",
                    ErrNum(self.min_guidance_force)
                )
            },
        )?;
        check(pos(self.alpha_rate_min), C, "alpha_rate_min", || {
            format!(
                "must be finite and > 0, got {}",
                ErrNum(self.alpha_rate_min)
            )
        })?;
        check(
            self.alpha_rate_max.is_finite() && self.alpha_rate_max >= self.alpha_rate_min,
            C,
            "alpha_rate_max",
            || {
                format!(
                    "must be finite and ≥ alpha_rate_min = {}, got {}",
                    self.alpha_rate_min, self.alpha_rate_max
                )
            },
        )
    }

    /// Upper bound (s) on the time α takes from 1 to α_min under a sustained raw
    /// disagreement `d_raw` (see the module docs), not counting tick discretisation;
    /// `None` when `d_raw ≤ enter_exploring` (it never leaves *Following*).
    pub fn time_to_alpha_min_bound(&self, d_raw: f64) -> Option<f64> {
        (d_raw > self.enter_exploring).then(|| {
            self.disagreement_tau_s * libm::log(d_raw / (d_raw - self.enter_exploring))
                + (1.0 - self.alpha_min) / self.alpha_rate_min
        })
    }

    /// Upper bound (s) on the time α takes to get back to `level` (≤ 1) from any state once
    /// the user follows the guidance (`d_raw = 0`), not counting tick discretisation.
    pub fn recovery_time_bound(&self, level: f64) -> f64 {
        let detect = if self.leave_exploring > 0.0 {
            self.disagreement_tau_s * libm::log(1.0 / self.leave_exploring).max(0.0)
        } else {
            f64::INFINITY
        };
        detect + (level - self.alpha_min).max(0.0) / self.alpha_rate_min
    }
}

/// Who the H-mode thinks is leading.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AuthorityMode {
    /// The user follows the guidance: the planner has authority (α → 1).
    #[default]
    Following,
    /// The user pushes elsewhere: authority goes to the user (α → α_min).
    Exploring,
}

/// The controller's output, recorded every tick.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AuthorityState {
    /// Session time of the update, seconds.
    pub t: f64,
    /// Authority weight α ∈ [α_min, 1] that scales the guidance torsor.
    pub alpha: f64,
    /// Filtered disagreement `d` ∈ [0, 1].
    pub disagreement: f64,
    /// Instantaneous disagreement `d_raw` ∈ [0, 1].
    pub raw_disagreement: f64,
    /// Current hysteresis mode.
    pub mode: AuthorityMode,
}

impl AuthorityState {
    const INITIAL: AuthorityState = AuthorityState {
        t: 0.0,
        alpha: 1.0,
        disagreement: 0.0,
        raw_disagreement: 0.0,
        mode: AuthorityMode::Following,
    };
}

/// The H-mode authority controller. Pure: state changes only through [`Self::update`].
#[derive(Clone, Debug)]
pub struct AuthorityController {
    config: AuthorityConfig,
    state: AuthorityState,
    last_t: Option<f64>,
}

fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

impl AuthorityController {
    /// A controller with full authority to the planner (α = 1, *Following*).
    pub fn new(config: AuthorityConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            config,
            state: AuthorityState::INITIAL,
            last_t: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &AuthorityConfig {
        &self.config
    }

    /// The latest output.
    pub fn state(&self) -> AuthorityState {
        self.state
    }

    /// The current authority weight α.
    pub fn alpha(&self) -> f64 {
        self.state.alpha
    }

    /// Back to α = 1, *Following*, no history.
    pub fn reset(&mut self) {
        self.state = AuthorityState::INITIAL;
        self.last_t = None;
    }

    /// The instantaneous disagreement `d_raw` (formula steps 1–2), `None` when an input is
    /// not finite.
    pub fn raw_disagreement(&self, velocity: &[f64; 3], guidance_force: &[f64; 3]) -> Option<f64> {
        if !velocity.iter().chain(guidance_force).all(|x| x.is_finite()) {
            return None;
        }
        let c = &self.config;
        let speed = norm(velocity);
        let force = norm(guidance_force);
        if speed <= 0.0 || force < c.min_guidance_force || force <= 0.0 {
            return Some(0.0);
        }
        let w = ((speed - c.idle_speed) / (c.full_speed - c.idle_speed)).clamp(0.0, 1.0);
        let dot: f64 = (0..3).map(|i| velocity[i] * guidance_force[i]).sum();
        let cos = (dot / (speed * force)).clamp(-1.0, 1.0);
        Some((w * 0.5 * (1.0 - cos)).clamp(0.0, 1.0))
    }

    /// One tick: session time `t` (s), user velocity (m/s), unscaled guidance force (N).
    /// A non-finite or earlier `t` changes nothing and returns the current state.
    pub fn update(
        &mut self,
        t: f64,
        velocity: [f64; 3],
        guidance_force: [f64; 3],
    ) -> AuthorityState {
        if !t.is_finite() || self.last_t.is_some_and(|l| t < l) {
            return self.state;
        }
        let raw = self.raw_disagreement(&velocity, &guidance_force);
        let c = &self.config;
        let dt = self.last_t.map_or(0.0, |l| (t - l).min(c.max_dt_s));
        self.last_t = Some(t);
        let s = &mut self.state;
        s.t = t;

        if let Some(raw) = raw {
            s.raw_disagreement = raw;
            let k = 1.0 - libm::exp(-dt / c.disagreement_tau_s);
            s.disagreement = (s.disagreement + k * (raw - s.disagreement)).clamp(0.0, 1.0);
        }

        s.mode = match s.mode {
            AuthorityMode::Following if s.disagreement > c.enter_exploring => {
                AuthorityMode::Exploring
            }
            AuthorityMode::Exploring if s.disagreement < c.leave_exploring => {
                AuthorityMode::Following
            }
            m => m,
        };

        let target = match s.mode {
            AuthorityMode::Following => 1.0,
            AuthorityMode::Exploring => c.alpha_min,
        };
        let e = target - s.alpha;
        if e != 0.0 && dt > 0.0 {
            let first_order = e.abs() * (1.0 - libm::exp(-dt / c.alpha_tau_s));
            let step = first_order
                .clamp(c.alpha_rate_min * dt, c.alpha_rate_max * dt)
                .min(e.abs());
            s.alpha += step.copysign(e);
        }
        s.alpha = s.alpha.clamp(c.alpha_min, 1.0);
        self.state
    }
}
