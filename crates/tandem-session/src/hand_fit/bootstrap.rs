//! Parameter uncertainty of the participant fit: a block bootstrap of the delay and gain.
//!
//! The following steps are cut into contiguous blocks of time (at least [`MIN_BLOCK_S`] long,
//! at most [`MAX_BLOCKS`], at least [`MIN_BLOCKS`]), long enough that a block carries the
//! hand's correlated residual (its smoothing, its own movements) whole. Each of [`DRAWS`]
//! draws resamples the blocks with replacement (a seeded [`SeededRng`], so the same recording
//! gives the same intervals) and refits the delay and gain by least squares over every delay
//! within [`HALF_WIDTH_S`] of the fitted one, from per-block sufficient statistics; the
//! interval of each parameter is the 2.5–97.5 % percentile of its draws. A draw whose delay
//! is at the edge of the searched range is counted in [`Bootstrap::at_edge`]: the interval is
//! then a lower bound of the uncertainty.

use nalgebra::Vector3;
use serde::Serialize;
use tandem_model::SeededRng;

/// Bootstrap draws.
pub const DRAWS: usize = 200;
/// Shortest block of time, s.
pub const MIN_BLOCK_S: f64 = 1.0;
/// Most blocks.
pub const MAX_BLOCKS: usize = 20;
/// Fewest blocks (a short recording has shorter blocks).
pub const MIN_BLOCKS: usize = 5;
/// Delays searched on either side of the fitted one, s.
pub const HALF_WIDTH_S: f64 = 0.1;
/// Seed of the resampling.
const SEED: u64 = 0x0B00_7577;

/// A parameter's 95 % interval.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ParamInterval {
    /// 2.5 % percentile.
    pub lo: f64,
    /// 97.5 % percentile.
    pub hi: f64,
}

impl ParamInterval {
    /// The interval with both bounds raised to at least `floor` (a parameter the model bounds
    /// below, such as the speed by the gain).
    pub fn at_least(self, floor: f64) -> Self {
        ParamInterval {
            lo: self.lo.max(floor),
            hi: self.hi.max(floor),
        }
    }

    /// Half the interval's width relative to `estimate` (infinite at a zero estimate with a
    /// non-zero width).
    pub fn relative_half_width(&self, estimate: f64) -> f64 {
        let half = 0.5 * (self.hi - self.lo);
        if half <= 0.0 {
            0.0
        } else if estimate == 0.0 {
            f64::INFINITY
        } else {
            half / estimate.abs()
        }
    }

    /// Whether `x` lies within the interval.
    pub fn contains(&self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }
}

/// The bootstrap distribution of the delay and gain.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Bootstrap {
    /// Draws made.
    pub draws: usize,
    /// Blocks of time resampled.
    pub blocks: usize,
    /// Reaction delay, s.
    pub delay_s: ParamInterval,
    /// Gain (`compliance · speed`), m/s.
    pub gain: ParamInterval,
    /// Draws whose delay lay at the edge of the searched range.
    pub at_edge: usize,
    /// The hand's speed over its own intents resampled with replacement (`None`: no intent):
    /// wide when the intents disagree on the speed ([`speed_interval`]).
    pub speed: Option<ParamInterval>,
    /// Every draw's (delay s, gain), in draw order: what seeded counterfactual runs sample.
    #[serde(skip)]
    pub samples: Vec<(f64, f64)>,
}

/// What [`bootstrap`] resamples.
pub struct BootstrapInput<'a> {
    /// Velocities per step.
    pub v: &'a [Vector3<f64>],
    /// The chosen family's regressor per step (zero before the first).
    pub g: &'a [Vector3<f64>],
    /// Steps where the hand follows the guidance.
    pub follow: &'a [bool],
    /// The fitted delay, steps.
    pub lag: usize,
    /// Largest delay, steps.
    pub max_lag: usize,
    /// Tick interval, s.
    pub dt: f64,
}

/// Per lag, per block: (Σ v·g, Σ g·g, Σ v·v).
type BlockStats = Vec<Vec<[f64; 3]>>;

/// The block bootstrap of the delay and gain (module documentation).
pub fn bootstrap(c: &BootstrapInput) -> Bootstrap {
    let n = c.v.len();
    let duration = n as f64 * c.dt;
    let blocks = ((duration / MIN_BLOCK_S).floor() as usize).clamp(MIN_BLOCKS, MAX_BLOCKS);
    let half = ((HALF_WIDTH_S / c.dt).round() as usize).max(1);
    let lags: Vec<usize> = (c.lag.saturating_sub(half)..=(c.lag + half).min(c.max_lag)).collect();
    if n < blocks || lags.is_empty() {
        return Bootstrap::default();
    }
    let stats = block_stats(c, &lags, blocks);
    let mut rng = SeededRng::new(SEED ^ n as u64);
    let mut weights = vec![0.0; blocks];
    let mut samples = Vec::with_capacity(DRAWS);
    let mut at_edge = 0;
    for _ in 0..DRAWS {
        weights.iter_mut().for_each(|w| *w = 0.0);
        for _ in 0..blocks {
            weights[rng.index(blocks)] += 1.0;
        }
        let (li, gain) = refit(&stats, &weights);
        let edge = (li == 0 && lags[0] > 0) || (li + 1 == lags.len() && lags[li] < c.max_lag);
        at_edge += usize::from(edge);
        samples.push((lags[li] as f64 * c.dt, gain));
    }
    Bootstrap {
        draws: DRAWS,
        blocks,
        delay_s: percentiles(samples.iter().map(|s| s.0)),
        gain: percentiles(samples.iter().map(|s| s.1)),
        at_edge,
        speed: None,
        samples,
    }
}

/// The 95 % interval of the hand's speed (the intents' speeds weighted by their lengths, as
/// the fit's estimate) when its intents, given as (steps, speed), are resampled with
/// replacement, [`DRAWS`] times from a fixed seed. One intent gives a zero-width interval: it
/// cannot show a disagreement.
pub fn speed_interval(intents: &[(usize, f64)]) -> ParamInterval {
    if intents.is_empty() {
        return ParamInterval::default();
    }
    let mut rng = SeededRng::new(SEED ^ 0x5EED ^ intents.len() as u64);
    let draws = (0..DRAWS).map(|_| {
        let (mut num, mut den) = (0.0, 0.0);
        for _ in 0..intents.len() {
            let (len, speed) = intents[rng.index(intents.len())];
            num += speed * len as f64;
            den += len as f64;
        }
        if den > 0.0 { num / den } else { 0.0 }
    });
    percentiles(draws)
}

/// The sufficient statistics of every lag in every block (a long recording on every k-th
/// step, as the family choice: [`super::MAX_SCORED`]).
fn block_stats(c: &BootstrapInput, lags: &[usize], blocks: usize) -> BlockStats {
    let n = c.v.len();
    let stride = n.div_ceil(super::MAX_SCORED).max(1);
    let mut stats = vec![vec![[0.0; 3]; blocks]; lags.len()];
    for i in (0..n).step_by(stride).filter(|&i| c.follow[i]) {
        let b = (i * blocks / n).min(blocks - 1);
        let vv = c.v[i].norm_squared();
        for (s, &lag) in stats.iter_mut().zip(lags) {
            let g = if i >= lag {
                c.g[i - lag]
            } else {
                Vector3::zeros()
            };
            let sb = &mut s[b];
            sb[0] += c.v[i].dot(&g);
            sb[1] += g.norm_squared();
            sb[2] += vv;
        }
    }
    stats
}

/// The lag index with the least weighted residual (the smaller on a tie) and its gain.
fn refit(stats: &BlockStats, weights: &[f64]) -> (usize, f64) {
    let mut best = (0, 0.0, f64::INFINITY);
    for (li, s) in stats.iter().enumerate() {
        let (mut vg, mut gg, mut vv) = (0.0, 0.0, 0.0);
        for (sb, w) in s.iter().zip(weights) {
            vg += w * sb[0];
            gg += w * sb[1];
            vv += w * sb[2];
        }
        let gain = if gg > 0.0 { vg / gg } else { 0.0 };
        let sse = vv - gain * vg;
        if sse < best.2 {
            best = (li, gain, sse);
        }
    }
    (best.0, best.1)
}

/// The 2.5 and 97.5 % percentiles of `x` (nearest rank).
fn percentiles(x: impl Iterator<Item = f64>) -> ParamInterval {
    let mut v: Vec<f64> = x.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return ParamInterval::default();
    }
    v.sort_by(f64::total_cmp);
    let last = (v.len() - 1) as f64;
    ParamInterval {
        lo: v[(0.025 * last).floor() as usize],
        hi: v[(0.975 * last).ceil() as usize],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hand following a random force at delay `lag` with gain 0.4, plus noise.
    fn hand(n: usize, lag: usize, noise: f64) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let mut rng = SeededRng::new(7);
        let mut g = Vec::with_capacity(n);
        let mut x = Vector3::zeros();
        for _ in 0..n {
            let step = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), 0.0);
            x = (x * 0.98 + step * 0.05).map(|c: f64| c.clamp(-1.0, 1.0));
            g.push(x);
        }
        let v = (0..n)
            .map(|i| {
                let f = if i >= lag {
                    g[i - lag]
                } else {
                    Vector3::zeros()
                };
                f * 0.4 + Vector3::new(rng.range(-noise, noise), rng.range(-noise, noise), 0.0)
            })
            .collect();
        (v, g)
    }

    fn run(n: usize, lag: usize, noise: f64) -> Bootstrap {
        let (v, g) = hand(n, lag, noise);
        let follow = vec![true; n];
        bootstrap(&BootstrapInput {
            v: &v,
            g: &g,
            follow: &follow,
            lag,
            max_lag: 500,
            dt: 0.001,
        })
    }

    #[test]
    fn a_clean_hand_has_a_tight_interval_around_its_parameters() {
        let b = run(20_000, 120, 0.001);
        assert_eq!((b.draws, b.blocks, b.samples.len()), (DRAWS, 20, DRAWS));
        assert!(b.delay_s.contains(0.120), "{:?}", b.delay_s);
        assert!(
            b.gain.contains(0.4) || (b.gain.lo - 0.4).abs() < 1e-3,
            "{:?}",
            b.gain
        );
        assert!(
            b.delay_s.relative_half_width(0.12) < 0.02,
            "{:?}",
            b.delay_s
        );
        assert_eq!(b.at_edge, 0);
    }

    #[test]
    fn noise_widens_the_interval_and_the_same_input_gives_the_same_draws() {
        let clean = run(8_000, 80, 0.001);
        let noisy = run(8_000, 80, 0.6);
        assert!(
            noisy.gain.hi - noisy.gain.lo > 5.0 * (clean.gain.hi - clean.gain.lo),
            "{:?} vs {:?}",
            noisy.gain,
            clean.gain
        );
        assert_eq!(noisy, run(8_000, 80, 0.6));
        assert_eq!(clean.blocks, 8);
    }

    #[test]
    fn too_few_steps_give_no_draws() {
        let b = run(3, 0, 0.0);
        assert_eq!(b.draws, 0);
        assert!(b.samples.is_empty());
    }

    #[test]
    fn intents_that_disagree_widen_the_speed_interval() {
        let one = speed_interval(&[(500, 0.4)]);
        assert_eq!((one.lo, one.hi), (0.4, 0.4));
        let agree = speed_interval(&[(500, 0.40), (300, 0.41), (200, 0.39)]);
        let disagree = speed_interval(&[(500, 0.40), (300, 0.10), (200, 0.25)]);
        assert!(agree.relative_half_width(0.4) < 0.05, "{agree:?}");
        assert!(disagree.relative_half_width(0.3) > 0.2, "{disagree:?}");
        assert!(disagree.contains(0.3), "{disagree:?}");
        assert_eq!(speed_interval(&[]), ParamInterval::default());
    }

    #[test]
    fn percentiles_take_the_nearest_ranks() {
        let p = percentiles((0..=100).map(f64::from));
        assert_eq!((p.lo, p.hi), (2.0, 98.0));
        assert_eq!(
            ParamInterval { lo: 1.0, hi: 3.0 }.relative_half_width(2.0),
            0.5
        );
        assert_eq!(
            ParamInterval { lo: 1.0, hi: 1.0 }.relative_half_width(0.0),
            0.0
        );
    }
}
