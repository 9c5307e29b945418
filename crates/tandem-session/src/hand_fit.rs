//! Estimators of the participant fit for hands that are not Tandem's own operator (issue 36):
//! the stochastic part of the recorded positions (velocity noise, tremor, tracker noise), the
//! smoothing window the velocities are estimated over, and the hand-model family chosen by
//! blocked cross-validation over time.
//!
//! # Stochastic part
//! From the position increments `d_i = x_{i+1} − x_i` of every axis:
//! * **tremor**: a Welch periodogram of `d` (blocks of 2 s, each block's mean removed, so a
//!   bin is 0.5 Hz wide) over 4–16 Hz; the band is the peak bin (sought in 6–14 Hz) ± 1 Hz,
//!   the floor the larger of the medians below and above the band (a background falling with
//!   frequency is no tremor). Band power above 3 × the floor is a tremor: frequency the
//!   power-weighted centroid of the band, amplitude from the power above the floor (a
//!   sinusoid of amplitude `A` has increments of amplitude `2 A sin(ω dt / 2)`); it is kept
//!   from 0.1 mm up.
//! * **velocity and tracker noise**: from the second differences `e_i = d_i − d_{i−1}` (the
//!   tremor's share removed), `V = E[e²]` and `C = E[e_i e_{i+1}]`: white velocity noise of
//!   variance `a = σ_v² dt²` gives `(2a, −a)`, white position noise of variance `b = σ_t²`
//!   gives `(6b, −4b)`, so `a = 2V + 3C` and `b = −(V + 2C) / 2`. A tracker noise below
//!   0.02 mm (and below 20 % of the per-tick velocity noise step) is taken as absent; with
//!   neither tremor nor tracker noise the velocity noise is the robust MAD estimate of
//!   `participant` (unchanged for Tandem's own operator).
//!
//! # Smoothing window
//! Velocities (and, by the same moving average, the felt force they are regressed on, so the
//! regression stays unbiased) are averaged over `m` ticks: the shortest of 1 tick, 20, 50 ms,
//! one tremor period, 100, 150 and 200 ms whose predicted noise — `σ_v / √m`, `√2 σ_t / W`
//! and the tremor's `A ω |sinc(f W)| / √2` — is at most 0.03 m/s (else the quietest). The
//! window is in seconds, so the estimate works the same from 60 Hz to 1 kHz.
//!
//! # Families and cross-validation
//! A family is a transform of the felt force the hand's velocity is regressed on: first
//! order and linear (Tandem's operator), second order (the force through a first-order lag
//! τ), saturating (`tanh(|f| / f_s) / tanh(F / f_s)`), and both. The ticks scored are those
//! where the hand is still or moves along the felt force (a test of direction that favours no
//! family: the steps a first-order fit calls own motion include those where a saturating
//! hand outruns a linear one), less its own movements of at least 0.5 s. They are cut into
//! [`FOLDS`] contiguous blocks of time; for each candidate the delay and gain are fitted on
//! all blocks but one and scored on the one left out. The choice is the least held-out error,
//! unless first order does within [`FAMILY_PARSIMONY`] of it (then first order, the
//! simplest). Steps are scored at about 100 Hz and on at most [`MAX_SCORED`] of
//! them. Each fold's delay and gain are kept (a jackknife).
//!
//! # Parameter uncertainty
//! A block bootstrap of the chosen family's delay and gain ([`bootstrap()`]): their 95 %
//! intervals, and the draws a counterfactual's seeded runs sample.

mod bootstrap;
mod consensus;

pub use bootstrap::{Bootstrap, BootstrapInput, DRAWS, ParamInterval, bootstrap, speed_interval};
pub use consensus::{Consensus, ConsensusInput, consensus, consensus_peaks};

use nalgebra::Vector3;
use serde::Serialize;

/// Blocks of time of the cross-validation.
pub const FOLDS: usize = 5;
/// A minimum-jerk speed profile is chosen only if its squared error is this much (relative)
/// below constant speed's.
pub const PARSIMONY: f64 = 0.02;
/// A richer hand-model family is chosen only if its held-out error is this much (relative)
/// below first order's.
pub const FAMILY_PARSIMONY: f64 = 0.05;
/// The predicted velocity noise a smoothing window aims at, m/s.
pub const TARGET_NOISE: f64 = 0.03;
/// Most steps a family is scored on: about 100 s at 1 kHz (a recording up to that long is
/// scored on every step its smoothing allows; a longer one on every k-th, which keeps the fit
/// of a 10-minute recording within its time budget: `benches/closed_loop.rs`).
pub const MAX_SCORED: usize = 100_000;
/// Most threads the families are scored on.
pub const WORKERS: usize = 4;

/// The stochastic part of a recording's positions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Stochastic {
    /// White velocity noise per axis and tick, m/s (`None`: use the MAD estimate).
    pub velocity_noise: Option<f64>,
    /// Tremor amplitude per axis, m (0: none found).
    pub tremor: f64,
    /// Tremor frequency, Hz.
    pub tremor_hz: f64,
    /// Tracker white position noise per axis, m.
    pub tracker_noise: f64,
}

/// Increments of the positions, per step.
fn increments(pos: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    pos.windows(2).map(|w| w[1] - w[0]).collect()
}

/// Welch periodogram of `d` at `freqs` (Hz), summed over axes, mean over blocks of `b` steps.
fn periodogram(d: &[Vector3<f64>], dt: f64, b: usize, freqs: &[f64]) -> Vec<f64> {
    let blocks = d.len() / b;
    let mut p = vec![0.0; freqs.len()];
    if blocks == 0 {
        return p;
    }
    for blk in d.chunks_exact(b).take(blocks) {
        let mean = blk.iter().sum::<Vector3<f64>>() / b as f64;
        for (fi, &f) in freqs.iter().enumerate() {
            let w = std::f64::consts::TAU * f * dt;
            let (s1, c1) = libm::sincos(w);
            // Rotating phasor by recurrence (re-normalised every block).
            let (mut c, mut s) = (1.0, 0.0);
            let mut acc = [(0.0, 0.0); 3];
            for x in blk {
                let y = x - mean;
                for a in 0..3 {
                    acc[a].0 += y[a] * c;
                    acc[a].1 += y[a] * s;
                }
                (c, s) = (c * c1 - s * s1, s * c1 + c * s1);
            }
            p[fi] += acc.iter().map(|(re, im)| re * re + im * im).sum::<f64>();
        }
    }
    p.iter_mut().for_each(|x| *x /= blocks as f64 * 3.0);
    p
}

/// The tremor (amplitude m, frequency Hz) in the increments, if any.
fn tremor(d: &[Vector3<f64>], dt: f64) -> (f64, f64) {
    let b = ((2.0 / dt).round() as usize).max(4);
    // Bins every 0.5 Hz from 4 to 16 Hz, below Nyquist.
    let freqs: Vec<f64> = (8..=32)
        .map(|k| k as f64 * 0.5)
        .filter(|&f| f < 0.45 / dt)
        .collect();
    if freqs.len() < 9 || d.len() < 2 * b {
        return (0.0, 0.0);
    }
    let p = periodogram(d, dt, b, &freqs);
    // The peak within 6–14 Hz; the floor is the larger of the medians on either side of the
    // band, so that a background falling with frequency (the hand's own motion) is no peak.
    let inner = (0..p.len()).filter(|&i| (6.0..=14.0).contains(&freqs[i]));
    let peak = inner.max_by(|&i, &j| p[i].total_cmp(&p[j])).unwrap_or(0);
    let band: Vec<usize> = (peak.saturating_sub(2)..(peak + 3).min(p.len())).collect();
    let side = |xs: Vec<f64>| {
        let mut xs = xs;
        xs.sort_by(f64::total_cmp);
        xs.get(xs.len() / 2).copied()
    };
    let lower = side((0..band[0]).map(|i| p[i]).collect());
    let upper = side((band[band.len() - 1] + 1..p.len()).map(|i| p[i]).collect());
    let (Some(lower), Some(upper)) = (lower, upper) else {
        return (0.0, 0.0);
    };
    let floor = lower.max(upper);
    let power: f64 = band.iter().map(|&i| p[i]).sum();
    let excess = power - floor * band.len() as f64;
    if power <= 3.0 * floor * band.len() as f64 || excess <= 0.0 {
        return (0.0, 0.0);
    }
    let hz = band.iter().map(|&i| p[i] * freqs[i]).sum::<f64>() / power;
    let step_amp = 2.0 * (excess.sqrt()) / b as f64;
    let amp = step_amp / (2.0 * libm::sin(std::f64::consts::PI * hz * dt)).max(1e-12);
    if amp < 1e-4 { (0.0, 0.0) } else { (amp, hz) }
}

/// The stochastic part of the positions `pos` at tick interval `dt`.
pub fn stochastic(pos: &[Vector3<f64>], dt: f64) -> Stochastic {
    let d = increments(pos);
    let (amp, hz) = tremor(&d, dt);
    let e: Vec<Vector3<f64>> = d.windows(2).map(|w| w[1] - w[0]).collect();
    let n = e.len().saturating_sub(1).max(1) as f64;
    let v: f64 = e.iter().map(|x| x.norm_squared()).sum::<f64>() / (3.0 * e.len().max(1) as f64);
    let c: f64 = e.windows(2).map(|w| w[0].dot(&w[1])).sum::<f64>() / (3.0 * n);
    let (v, c) = if amp > 0.0 {
        let k = 2.0 * libm::sin(std::f64::consts::PI * hz * dt);
        let var = amp * amp * k.powi(4) / 2.0;
        (
            v - var,
            c - var * libm::cos(std::f64::consts::TAU * hz * dt),
        )
    } else {
        (v, c)
    };
    let a = (2.0 * v + 3.0 * c).max(0.0);
    let b = (-(v + 2.0 * c) / 2.0).max(0.0);
    let tracker = b.sqrt();
    let tracker = if tracker < 2e-5 || tracker < 0.2 * a.sqrt() {
        0.0
    } else {
        tracker
    };
    Stochastic {
        velocity_noise: (amp > 0.0 || tracker > 0.0).then(|| a.sqrt() / dt),
        tremor: amp,
        tremor_hz: if amp > 0.0 { hz } else { 0.0 },
        tracker_noise: tracker,
    }
}

/// The smoothing window in ticks for `s` at `dt` (module documentation), given the velocity
/// noise `sigma` (m/s).
pub fn window(s: &Stochastic, sigma: f64, dt: f64) -> usize {
    let mut seconds = vec![dt, 0.02, 0.05, 0.1, 0.15, 0.2];
    if s.tremor > 0.0 {
        seconds.push(1.0 / s.tremor_hz);
    }
    seconds.sort_by(f64::total_cmp);
    let noise = |m: usize| window_noise(s, sigma, dt, m);
    let ms: Vec<usize> = seconds
        .iter()
        .map(|w| ((w / dt).round() as usize).max(1))
        .collect();
    ms.iter()
        .copied()
        .find(|&m| noise(m) <= TARGET_NOISE)
        .or_else(|| {
            ms.iter()
                .copied()
                .min_by(|&a, &b| noise(a).total_cmp(&noise(b)))
        })
        .unwrap_or(1)
}

/// The predicted noise of velocities averaged over `m` ticks (module documentation).
pub fn window_noise(s: &Stochastic, sigma: f64, dt: f64, m: usize) -> f64 {
    if s.tremor == 0.0 && s.tracker_noise == 0.0 && m == 1 {
        return sigma;
    }
    let w = m as f64 * dt;
    let x = s.tremor_hz * w;
    let sinc = if x > 0.0 {
        libm::sin(std::f64::consts::PI * x) / (std::f64::consts::PI * x)
    } else {
        1.0
    };
    let tremor =
        s.tremor * std::f64::consts::TAU * s.tremor_hz * sinc.abs() / std::f64::consts::SQRT_2;
    let v = sigma / (m as f64).sqrt();
    let t = std::f64::consts::SQRT_2 * s.tracker_noise / w;
    (v * v + t * t + tremor * tremor).sqrt()
}

/// Centred moving average of `x` over `m` samples (shorter at the ends).
pub fn moving_average(x: &[Vector3<f64>], m: usize) -> Vec<Vector3<f64>> {
    if m <= 1 {
        return x.to_vec();
    }
    let n = x.len();
    let mut prefix = vec![Vector3::zeros(); n + 1];
    for i in 0..n {
        prefix[i + 1] = prefix[i] + x[i];
    }
    (0..n)
        .map(|i| {
            let a = i.saturating_sub(m / 2);
            let b = (a + m).min(n);
            (prefix[b] - prefix[a]) / (b - a) as f64
        })
        .collect()
}

/// A hand-model family: how the felt force becomes the regressor of the hand's velocity.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Family {
    /// Second order: time constant of the lag, s (0: first order).
    pub lag_s: f64,
    /// Saturating response: the bend force, N (`None`: linear).
    pub saturation_n: Option<f64>,
}

impl Family {
    /// First order, linear: Tandem's operator.
    pub const FIRST_ORDER: Family = Family {
        lag_s: 0.0,
        saturation_n: None,
    };

    /// A short name, e.g. `second-order(0.100 s)+saturating(3.0 N)`.
    pub fn name(&self) -> String {
        let order = if self.lag_s > 0.0 {
            format!("second-order({:.3} s)", self.lag_s)
        } else {
            "first-order".to_string()
        };
        match self.saturation_n {
            None => order,
            Some(f) => format!("{order}+saturating({f:.1} N)"),
        }
    }

    /// The candidates tried.
    pub fn candidates() -> Vec<Family> {
        let mut out = vec![Family::FIRST_ORDER];
        for lag_s in [0.02, 0.04, 0.07, 0.1, 0.15, 0.2, 0.3] {
            out.push(Family {
                lag_s,
                saturation_n: None,
            });
        }
        for f in [1.0, 2.0, 3.5, 5.0, 8.0] {
            out.push(Family {
                lag_s: 0.0,
                saturation_n: Some(f),
            });
            for lag_s in [0.05, 0.1, 0.2] {
                out.push(Family {
                    lag_s,
                    saturation_n: Some(f),
                });
            }
        }
        out
    }

    /// The regressor of the family from the felt force divided by the force limit `limit`.
    pub fn transform(&self, g: &[Vector3<f64>], limit: f64, dt: f64) -> Vec<Vector3<f64>> {
        // The bend's value at the force limit, computed once (the same value every step).
        let at_limit = self.saturation_n.map(|fs| libm::tanh(limit / fs));
        let sat = |x: Vector3<f64>| match (self.saturation_n, at_limit) {
            (Some(fs), Some(t)) => {
                let n = x.norm();
                if n <= 0.0 {
                    return x;
                }
                let r = libm::tanh(n * limit / fs) / t;
                x * (r / n)
            }
            _ => x,
        };
        if self.lag_s <= 0.0 {
            return g.iter().map(|&x| sat(x)).collect();
        }
        let a = 1.0 - libm::exp(-dt / self.lag_s);
        let mut y = Vector3::zeros();
        g.iter()
            .map(|&x| {
                y += (sat(x) - y) * a;
                y
            })
            .collect()
    }
}

/// One candidate's cross-validation score.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CandidateScore {
    /// The family's name.
    pub family: String,
    /// Held-out `R²` of the following velocity (1 − held-out SSE / SST).
    pub held_out_r2: f64,
}

/// The family chosen and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FamilyChoice {
    /// The chosen family.
    pub chosen: Family,
    /// Its name.
    pub name: String,
    /// Its held-out `R²`.
    pub held_out_r2: f64,
    /// First order's held-out `R²`, for comparison.
    pub first_order_r2: f64,
    /// The best few candidates, best first.
    pub best: Vec<CandidateScore>,
    /// Per fold: (delay in steps, gain) fitted without that block.
    #[serde(skip)]
    pub folds: Vec<(usize, f64)>,
}

/// Per-block sufficient statistics (Σ v·g, Σ g·g, Σ v·v) per lag.
type Stats = Vec<[[f64; 3]; FOLDS]>;

/// The per-block statistics of every lag: the same sums, in the same order, as a direct loop
/// over `i` with block `i · FOLDS / n`, but the block boundaries and squared norms are
/// computed once and the steps are visited in tiles every lag shares (bit for bit the
/// direct loop's result, several times faster on long recordings).
fn block_stats(v: &[Vector3<f64>], g: &[Vector3<f64>], pre: &Prepared, lags: &[usize]) -> Stats {
    let gg: Vec<f64> = g.iter().map(|f| f.norm_squared()).collect();
    let mut s: Stats = vec![[[0.0; 3]; FOLDS]; lags.len()];
    for b in 0..FOLDS {
        let range = pre.bounds[b]..pre.bounds[b + 1];
        each_step(range, lags, pre.stride, pre.keep, |li, lag, i| {
            let sb = &mut s[li][b];
            sb[0] += v[i].dot(&g[i - lag]);
            sb[1] += gg[i - lag];
        });
    }
    for (sl, vv) in s.iter_mut().zip(&pre.vv) {
        for (sb, x) in sl.iter_mut().zip(vv) {
            sb[2] = *x;
        }
    }
    s
}

/// Calls `f(lag index, lag, i)` for every lag and every step `i` of `range` scored at that
/// lag (`i = lag + k · stride` and `keep[i]`), in increasing `i` for each lag. The steps are
/// taken in tiles of [`TILE`] and every lag visits a tile before the next, so the lags share
/// what the cache holds.
fn each_step(
    range: std::ops::Range<usize>,
    lags: &[usize],
    stride: usize,
    keep: &[bool],
    mut f: impl FnMut(usize, usize, usize),
) {
    let mut c = range.start;
    while c < range.end {
        let end = (c + TILE).min(range.end);
        for (li, &lag) in lags.iter().enumerate() {
            let start = c.max(lag);
            if start >= end {
                continue;
            }
            let first = lag + (start - lag).div_ceil(stride) * stride;
            for i in (first..end).step_by(stride) {
                if keep[i] {
                    f(li, lag, i);
                }
            }
        }
        c = end;
    }
}

/// Steps per tile of [`each_step`].
const TILE: usize = 2048;

/// What every family's scoring shares: the blocks, the steps scored and `Σ v·v` per lag.
struct Prepared<'a> {
    keep: &'a [bool],
    stride: usize,
    /// Block `b` is the steps `bounds[b]..bounds[b + 1]`.
    bounds: [usize; FOLDS + 1],
    /// Per lag and block, `Σ v·v` over the scored steps.
    vv: Vec<[f64; FOLDS]>,
}

impl<'a> Prepared<'a> {
    fn new(v: &[Vector3<f64>], keep: &'a [bool], lags: &[usize], stride: usize) -> Self {
        let n = v.len();
        // Step `i` is in block `min(i · FOLDS / n, FOLDS − 1)`: block `b` starts at the
        // first `i` with `i · FOLDS ≥ b · n`.
        let mut bounds = [n; FOLDS + 1];
        for (b, x) in bounds.iter_mut().enumerate().take(FOLDS) {
            *x = (b * n).div_ceil(FOLDS).min(n);
        }
        let v2: Vec<f64> = v.iter().map(|x| x.norm_squared()).collect();
        let mut vv = vec![[0.0; FOLDS]; lags.len()];
        for b in 0..FOLDS {
            each_step(bounds[b]..bounds[b + 1], lags, stride, keep, |li, _, i| {
                vv[li][b] += v2[i];
            });
        }
        Prepared {
            keep,
            stride,
            bounds,
            vv,
        }
    }
}

/// Held-out SSE of the statistics, and per fold the (lag index, gain) trained without it.
fn cross_validate(stats: &Stats) -> (f64, Vec<(usize, f64)>) {
    let mut total = 0.0;
    let mut folds = Vec::with_capacity(FOLDS);
    for b in 0..FOLDS {
        let train = |s: &[[f64; 3]; FOLDS], k: usize| -> f64 {
            (0..FOLDS).filter(|&x| x != b).map(|x| s[x][k]).sum()
        };
        let best = stats
            .iter()
            .enumerate()
            .map(|(li, s)| {
                let (vg, gg, vv) = (train(s, 0), train(s, 1), train(s, 2));
                let gain = if gg > 0.0 { vg / gg } else { 0.0 };
                (li, gain, vv - gain * vg)
            })
            .min_by(|a, b| a.2.total_cmp(&b.2).then(a.0.cmp(&b.0)));
        let Some((li, gain, _)) = best else { continue };
        let [vg, gg, vv] = stats[li][b];
        total += vv - 2.0 * gain * vg + gain * gain * gg;
        folds.push((li, gain));
    }
    (total, folds)
}

/// The inputs of a family choice.
pub struct ChoiceInput<'a> {
    /// Smoothed velocities per step.
    pub v: &'a [Vector3<f64>],
    /// Raw felt force per step, divided by the force limit.
    pub g_raw: &'a [Vector3<f64>],
    /// Steps where the hand follows the guidance.
    pub follow: &'a [bool],
    /// Smoothing window in steps (applied to each regressor).
    pub window: usize,
    /// Tick interval, s.
    pub dt: f64,
    /// Force limit, N.
    pub limit: f64,
    /// Largest delay, steps.
    pub max_lag: usize,
}

/// Chooses the family by blocked cross-validation (module documentation).
pub fn choose_family(c: &ChoiceInput) -> FamilyChoice {
    let coarse = (c.max_lag / 40).max(1);
    let lags: Vec<usize> = (0..=c.max_lag).step_by(coarse).collect();
    // Scored at about 100 Hz (the smoothed velocities vary little faster), and on at most
    // about MAX_SCORED steps: a long recording is scored on every k-th step.
    let stride = ((0.01 / c.dt).round() as usize)
        .clamp(1, c.window.max(1))
        .max(c.v.len().div_ceil(MAX_SCORED));
    let mean = {
        let (mut s, mut k) = (Vector3::zeros(), 0usize);
        for (i, v) in c.v.iter().enumerate() {
            if c.follow[i] {
                s += v;
                k += 1;
            }
        }
        s / k.max(1) as f64
    };
    let sst: f64 = (0..c.v.len())
        .filter(|&i| c.follow[i])
        .map(|i| (c.v[i] - mean).norm_squared())
        .sum::<f64>()
        .max(1e-300);
    let pre = Prepared::new(c.v, c.follow, &lags, stride);
    let score = |fam: Family| {
        let g = moving_average(&fam.transform(c.g_raw, c.limit, c.dt), c.window);
        let (sse, folds) = cross_validate(&block_stats(c.v, &g, &pre, &lags));
        let folds = folds.into_iter().map(|(li, k)| (lags[li], k)).collect();
        (fam, 1.0 - sse / sst, folds)
    };
    let mut scored = crate::ordered_map(&Family::candidates(), WORKERS, &|f: &Family| score(*f));
    let first = scored[0].1;
    let first_err = 1.0 - first;
    let best_idx = (0..scored.len())
        .max_by(|&a, &b| scored[a].1.total_cmp(&scored[b].1).then(b.cmp(&a)))
        .unwrap_or(0);
    let chosen_idx = if 1.0 - scored[best_idx].1 < first_err * (1.0 - FAMILY_PARSIMONY) {
        best_idx
    } else {
        0
    };
    let (chosen, r2, folds) = scored[chosen_idx].clone();
    scored.sort_by(|a, b| b.1.total_cmp(&a.1));
    FamilyChoice {
        chosen,
        name: chosen.name(),
        held_out_r2: r2,
        first_order_r2: first,
        best: scored
            .iter()
            .take(4)
            .map(|(f, r2, _)| CandidateScore {
                family: f.name(),
                held_out_r2: *r2,
            })
            .collect(),
        folds,
    }
}
