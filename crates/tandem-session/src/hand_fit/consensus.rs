//! More starts of the participant fit's delay and gain, ones that own movements cannot pull:
//! the delays and gains many steps agree with.
//!
//! The first start regresses the velocity on the felt force over the steps where the hand is
//! still or moves along it. When own movements make most of a recording (a long movement
//! toward a border, still following 30 % of the guidance, moves along the force too), that
//! regression is pulled toward their speed and the rounds that follow can collapse: every
//! step is called own motion and the gain goes to zero. Steps that follow the guidance all
//! agree on one gain; an own movement agrees with a gain that drifts with its speed and the
//! force. So for each delay, every step (one every [`STRIDE_S`]) votes for the interval of
//! gains its velocity is consistent with (`v ≈ g · f` within `3 σ + 5 %` of its speed), in
//! [`BIN`]-wide bins from [`MIN_GAIN`] to [`MAX_GAIN`]. The peaks of the most votes over the
//! coarse delays (as in the least-squares search), less those with few votes, are the
//! starts: each with its delay refined over the fine ones, and its gain the middle of the
//! bins with its most votes (the lowest bin, where every step too slow for the others
//! votes, holds no peak). Which start wins is the fit's to decide, by the squared error of
//! the whole model (an own movement at a steady speed along the force can outvote the
//! following).

use nalgebra::Vector3;

/// Width of a gain bin, m/s.
pub const BIN: f64 = 0.005;
/// Smallest gain voted for, m/s (a still hand agrees with gain zero whatever it feels).
pub const MIN_GAIN: f64 = 0.02;
/// Largest gain voted for, m/s.
pub const MAX_GAIN: f64 = 4.0;
/// Fewest votes of a peak, in seconds of steps (a few agreeing steps are chance, or the
/// steep start of a saturating response).
pub const MIN_VOTES_S: f64 = 1.0;
/// Fewest votes of a peak, relative to the top peak's.
pub const MIN_SHARE: f64 = 0.2;
/// Time between the steps that vote, s.
pub const STRIDE_S: f64 = 0.01;

/// What [`consensus`] votes over.
pub struct ConsensusInput<'a> {
    /// Velocity per step (smoothed).
    pub v: &'a [Vector3<f64>],
    /// Felt force per step divided by the force limit (smoothed, the same window).
    pub g: &'a [Vector3<f64>],
    /// Velocity noise per axis of the smoothed velocities, m/s.
    pub noise: f64,
    /// Largest delay searched, steps.
    pub max_lag: usize,
    /// Tick interval, s.
    pub dt: f64,
}

/// The consensus: delay in steps, gain, and how many steps voted for it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Consensus {
    /// Delay, steps.
    pub lag: usize,
    /// Gain, m/s at the force limit.
    pub gain: f64,
    /// Steps consistent with both.
    pub votes: usize,
}

impl ConsensusInput<'_> {
    /// How far from `g · f` a velocity `v` may be and still agree with the gain `g`.
    pub fn tolerance(&self, v: &Vector3<f64>) -> f64 {
        3.0 * self.noise + 0.05 * v.norm() + 1e-6
    }

    /// The velocity at step `i` agrees with `gain` at `lag`.
    pub fn agrees(&self, i: usize, lag: usize, gain: f64) -> bool {
        let f = if i >= lag {
            self.g[i - lag]
        } else {
            Vector3::zeros()
        };
        (self.v[i] - f * gain).norm() <= self.tolerance(&self.v[i])
    }

    /// The steps that vote and the squared norm of every felt force.
    fn voters(&self) -> Voters {
        let stride = ((STRIDE_S / self.dt).round() as usize).max(1);
        Voters {
            steps: (0..self.v.len())
                .step_by(stride)
                .map(|i| {
                    let v = self.v[i];
                    (i, v, v.norm_squared(), self.tolerance(&v))
                })
                .collect(),
            ff: self.g.iter().map(|f| f.norm_squared()).collect(),
        }
    }

    /// The votes per gain bin at `lag` into `hist`.
    fn votes(&self, voters: &Voters, lag: usize, hist: &mut Vec<i64>) {
        let bins = (MAX_GAIN / BIN) as usize + 2;
        hist.clear();
        hist.resize(bins, 0);
        for &(i, v, vv, tol) in voters.steps.iter().filter(|s| s.0 >= lag) {
            let ff = voters.ff[i - lag];
            if ff < 1e-6 {
                continue;
            }
            let dot = v.dot(&self.g[i - lag]);
            let gi = dot / ff;
            // The velocity's part across the force, squared.
            if vv - dot * gi > tol * tol {
                continue;
            }
            let half = tol / ff.sqrt();
            let (lo, hi) = ((gi - half).max(MIN_GAIN), (gi + half).min(MAX_GAIN));
            if hi < lo {
                continue;
            }
            hist[(lo / BIN) as usize] += 1;
            hist[(hi / BIN) as usize + 1] -= 1;
        }
        let mut run = 0i64;
        for d in hist.iter_mut() {
            run += *d;
            *d = run;
        }
    }
}

/// The steps that vote (index, velocity, its squared norm, tolerance) and `|f|²` per step.
struct Voters {
    steps: Vec<(usize, Vector3<f64>, f64, f64)>,
    ff: Vec<f64>,
}

/// Up to `k` consensus peaks, most votes first (module documentation): for each gain bin the
/// most votes over the coarse delays; a peak is a bin with no more votes within 10 % of its
/// gain on either side and at least [`MIN_VOTES_S`] and [`MIN_SHARE`] of the top's votes,
/// its delay refined over the fine delays around it. Empty if no step
/// agrees with any gain (no guidance felt).
pub fn consensus_peaks(input: &ConsensusInput, k: usize) -> Vec<Consensus> {
    let mut hist = Vec::new();
    let voters = input.voters();
    let coarse = (input.max_lag / 40).max(1);
    // Per gain bin: the most votes over the coarse delays, and that delay.
    let mut profile: Vec<(i64, usize)> = Vec::new();
    for lag in (0..=input.max_lag).step_by(coarse) {
        input.votes(&voters, lag, &mut hist);
        profile.resize(hist.len(), (0, 0));
        for (p, &c) in profile.iter_mut().zip(&hist) {
            if c > p.0 {
                *p = (c, lag);
            }
        }
    }
    // The lowest voted bin collects every step too slow for the others: no peak there.
    let floor = (MIN_GAIN / BIN) as usize;
    let mut peaks: Vec<(usize, i64, usize)> = (floor + 1..profile.len())
        .filter(|&b| profile[b].0 > 0 && is_peak(&profile, b))
        .map(|b| (b, profile[b].0, profile[b].1))
        .collect();
    peaks.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let stride = ((STRIDE_S / input.dt).round()).max(1.0);
    let top = peaks.first().map_or(0, |p| p.1);
    peaks.retain(|p| {
        p.1 as f64 * stride * input.dt >= MIN_VOTES_S && p.1 as f64 >= MIN_SHARE * top as f64
    });
    peaks.truncate(k);
    peaks
        .into_iter()
        .map(|(bin, _, rough)| {
            let lo = rough.saturating_sub(coarse);
            let hi = (rough + coarse).min(input.max_lag);
            let votes: Vec<i64> = (lo..=hi)
                .map(|lag| {
                    input.votes(&voters, lag, &mut hist);
                    hist[bin]
                })
                .collect();
            let lag = lo + middle_of_most(&votes);
            input.votes(&voters, lag, &mut hist);
            let (gain, votes) = plateau_middle(&hist, bin);
            Consensus { lag, gain, votes }
        })
        .collect()
}

/// The middle gain of the run of bins with the most votes within 10 % of bin `b`'s gain,
/// and those votes.
fn plateau_middle(hist: &[i64], b: usize) -> (f64, usize) {
    let w = ((0.1 * (b as f64 + 0.5)).ceil() as usize).max(2);
    let (lo, hi) = (b.saturating_sub(w), (b + w + 1).min(hist.len()));
    let top = hist[lo..hi].iter().copied().max().unwrap_or(0);
    let first = lo + hist[lo..hi].iter().position(|&c| c == top).unwrap_or(0);
    let len = hist[first..].iter().take_while(|&&c| c == top).count();
    ((first as f64 + 0.5 * len as f64) * BIN, top.max(0) as usize)
}

/// The middle index of the indices with the most votes (a slowly turning force leaves
/// neighbouring delays as consistent as the true one; their middle is the unbiased pick).
fn middle_of_most(votes: &[i64]) -> usize {
    let top = votes.iter().copied().max().unwrap_or(0);
    let most: Vec<usize> = (0..votes.len()).filter(|&i| votes[i] == top).collect();
    most.get(most.len() / 2).copied().unwrap_or(0)
}

/// Bin `b` has the most votes within 10 % of its gain (the first bin of a plateau).
fn is_peak(profile: &[(i64, usize)], b: usize) -> bool {
    let w = ((0.1 * (b as f64 + 0.5)).ceil() as usize).max(2);
    let c = profile[b].0;
    let left = profile[b.saturating_sub(w)..b].iter().all(|p| p.0 < c);
    let right = profile[b + 1..(b + w + 1).min(profile.len())]
        .iter()
        .all(|p| p.0 <= c);
    left && right
}

/// The delay and gain the most steps agree with (module documentation); `None` if no step
/// is consistent with any gain (no guidance felt).
pub fn consensus(input: &ConsensusInput) -> Option<Consensus> {
    consensus_peaks(input, 1).into_iter().next()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// A hand that follows the force (gain 0.4, delay 5 steps) for its first 2 s of 8, then
    /// moves on its own at 0.5 m/s along the force, 70 % of it plus 30 % following.
    fn intent_dominated() -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let n = 8000;
        let g: Vec<Vector3<f64>> = (0..n)
            .map(|i| {
                let a = i as f64 * 0.002;
                Vector3::new(libm::cos(a), libm::sin(a), 0.0) * (0.5 + 0.5 * libm::sin(3.0 * a))
            })
            .collect();
        let v = (0..n)
            .map(|i| {
                let f = if i >= 5 { g[i - 5] } else { Vector3::zeros() };
                if i < n / 4 {
                    f * 0.4
                } else {
                    let u = if f.norm() > 0.0 { f / f.norm() } else { f };
                    u * (0.7 * 0.5) + f * (0.3 * 0.4)
                }
            })
            .collect();
        (v, g)
    }

    #[test]
    fn finds_the_following_gain_when_own_movements_dominate() {
        let (v, g) = intent_dominated();
        let input = ConsensusInput {
            v: &v,
            g: &g,
            noise: 0.001,
            max_lag: 50,
            dt: 0.001,
        };
        let c = consensus(&input).unwrap();
        // The force turns 0.01 rad in 5 ms: delays a few steps off agree as well (the
        // least-squares rounds that follow refine it).
        assert!(c.lag.abs_diff(5) <= 2, "{c:?}");
        assert!((c.gain - 0.4).abs() <= BIN, "{c:?}");
        // A least-squares gain over every step is pulled far from it.
        let (vg, gg) = (5..v.len()).fold((0.0, 0.0), |(a, b), i| {
            (a + v[i].dot(&g[i - 5]), b + g[i - 5].norm_squared())
        });
        assert!((vg / gg - 0.4).abs() > 0.1);
        assert!(input.agrees(100, 5, c.gain));
        assert!(!input.agrees(6000, 5, c.gain));
    }

    #[test]
    fn no_guidance_no_consensus() {
        let v = vec![Vector3::new(0.1, 0.0, 0.0); 100];
        let g = vec![Vector3::zeros(); 100];
        let input = ConsensusInput {
            v: &v,
            g: &g,
            noise: 0.001,
            max_lag: 10,
            dt: 0.01,
        };
        assert_eq!(consensus(&input), None);
    }
}
