//! Summary statistics of the reports: mean and sample standard deviation ([`Stats`]), a mean
//! with its Student-t 95 % interval and median ([`MeanCi`]), and paired comparisons
//! ([`Paired`]: mean difference with its interval, paired t-test, Cohen's d_z with an
//! approximate interval, Wilcoxon signed-rank test).
//!
//! Distributions (Student's t, the normal) are `statrs`'s; the Wilcoxon signed-rank
//! distribution is computed here exactly (see [`Wilcoxon`]).

use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

/// Mean and sample standard deviation of some values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Number of values.
    pub n: usize,
    /// Mean (`None` without values).
    pub mean: Option<f64>,
    /// Sample standard deviation, n − 1 in the denominator (`None` with fewer than two values).
    pub sd: Option<f64>,
}

impl Stats {
    /// The statistics of `values`.
    pub fn of(values: &[f64]) -> Stats {
        let n = values.len();
        if n == 0 {
            return Stats::default();
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let sd = (n > 1).then(|| {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        });
        Stats {
            n,
            mean: Some(mean),
            sd,
        }
    }

    /// The mean, 0 without values (the experiment tables' convention).
    pub fn mean_or_zero(&self) -> f64 {
        self.mean.unwrap_or(0.0)
    }

    /// The standard deviation, 0 with fewer than two values (the experiment tables' convention).
    pub fn sd_or_zero(&self) -> f64 {
        self.sd.unwrap_or(0.0)
    }

    /// Half-width of the Student-t 95 % interval of the mean, `t(0.975, n − 1) · sd / √n`
    /// (`None` with fewer than two values).
    pub fn ci95_half_width(&self) -> Option<f64> {
        let sd = self.sd?;
        Some(t975(self.n.checked_sub(1)?)? * sd / (self.n as f64).sqrt())
    }
}

/// The `p` quantile of Student's t with `df` degrees of freedom (`None` if `df` is not
/// positive or `p` is not in (0, 1)).
pub fn t_quantile(p: f64, df: f64) -> Option<f64> {
    if !(p > 0.0 && p < 1.0) {
        return None;
    }
    StudentsT::new(0.0, 1.0, df).ok().map(|t| t.inverse_cdf(p))
}

/// `t(0.975, df)`, the factor of a two-sided 95 % interval (`None` for df = 0).
pub fn t975(df: usize) -> Option<f64> {
    t_quantile(0.975, df as f64)
}

/// Two-sided p-value of a t statistic with `df` degrees of freedom (`None` if `df` is not
/// positive or `t` is NaN).
pub fn t_two_sided_p(t: f64, df: f64) -> Option<f64> {
    if t.is_nan() {
        return None;
    }
    let dist = StudentsT::new(0.0, 1.0, df).ok()?;
    Some((2.0 * dist.sf(t.abs())).min(1.0))
}

/// A closed interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Lower end.
    pub low: f64,
    /// Upper end.
    pub high: f64,
}

impl Interval {
    /// `centre ± half`.
    pub fn around(centre: f64, half: f64) -> Interval {
        Interval {
            low: centre - half,
            high: centre + half,
        }
    }
}

/// A mean with its spread: n, mean, sample sd, median and the Student-t 95 % interval of the
/// mean (`mean ± t(0.975, n − 1) · sd / √n`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeanCi {
    /// Number of values.
    pub n: usize,
    /// Mean (`None` without values).
    pub mean: Option<f64>,
    /// Sample standard deviation (`None` with fewer than two values).
    pub sd: Option<f64>,
    /// Median (`None` without values).
    pub median: Option<f64>,
    /// 95 % interval of the mean (`None` with fewer than two values).
    pub ci95: Option<Interval>,
}

/// Relative size below which a standard deviation is rounding noise of equal values (the
/// sum of n equal doubles is not always n times the value): it is taken as 0.
pub const SD_NOISE: f64 = 1e-12;

/// `s` with a standard deviation below [`SD_NOISE`] × the largest magnitude of `values` set
/// to 0 (equal values give exactly 0, not `1.4e-16`).
fn denoised(values: &[f64]) -> Stats {
    let mut s = Stats::of(values);
    let scale = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if s.sd.is_some_and(|sd| sd <= SD_NOISE * scale) {
        s.sd = Some(0.0);
    }
    s
}

impl MeanCi {
    /// The summary of `values` (NaNs are the caller's to leave out).
    pub fn of(values: &[f64]) -> MeanCi {
        let s = denoised(values);
        let ci95 = s
            .mean
            .zip(s.ci95_half_width())
            .map(|(m, h)| Interval::around(m, h));
        MeanCi {
            n: s.n,
            mean: s.mean,
            sd: s.sd,
            median: median(values),
            ci95,
        }
    }
}

/// The median of `values` (the mean of the two middle values for an even count; `None`
/// without values).
pub fn median(values: &[f64]) -> Option<f64> {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(v[n / 2]),
        _ => Some((v[n / 2 - 1] + v[n / 2]) / 2.0),
    }
}

/// A paired comparison of two conditions over the same units (participants): the differences
/// `b − a`, their mean with its Student-t 95 % interval, the paired t-test, Cohen's d_z and the
/// Wilcoxon signed-rank test.
///
/// - `t = mean / (sd / √n)` with `n − 1` degrees of freedom, two-sided p.
/// - `d_z = mean / sd` (the standardised mean difference of paired data). Its 95 % interval
///   is the normal approximation `d_z ± z(0.975) · √(1/n + d_z² / (2n))` (an approximation to
///   the noncentral-t interval, conservative enough for reporting but not exact for small n:
///   the report says so).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Paired {
    /// Number of pairs.
    pub n: usize,
    /// Mean of the differences `b − a`.
    pub mean_diff: f64,
    /// Sample sd of the differences (`None` with fewer than two pairs).
    pub sd_diff: Option<f64>,
    /// 95 % interval of the mean difference.
    pub ci95: Option<Interval>,
    /// The paired t statistic (`None` when sd is 0 or missing).
    pub t: Option<f64>,
    /// Degrees of freedom, n − 1.
    pub df: usize,
    /// Two-sided p of the t-test.
    pub p: Option<f64>,
    /// Cohen's d_z = mean / sd.
    pub d_z: Option<f64>,
    /// Approximate 95 % interval of d_z (see the type's documentation).
    pub d_z_ci95: Option<Interval>,
    /// The Wilcoxon signed-rank test (`None` when every difference is 0).
    pub wilcoxon: Option<Wilcoxon>,
}

impl Paired {
    /// The comparison of the pairs `(a, b)` (`None` without pairs).
    pub fn of(pairs: &[(f64, f64)]) -> Option<Paired> {
        let d: Vec<f64> = pairs.iter().map(|(a, b)| b - a).collect();
        let s = denoised(&d);
        let mean = s.mean?;
        let df = s.n - 1;
        let sd = s.sd.filter(|sd| *sd > 0.0);
        let t = sd.map(|sd| mean / (sd / (s.n as f64).sqrt()));
        let d_z = sd.map(|sd| mean / sd);
        Some(Paired {
            n: s.n,
            mean_diff: mean,
            sd_diff: s.sd,
            ci95: s.ci95_half_width().map(|h| Interval::around(mean, h)),
            t,
            df,
            p: t.and_then(|t| t_two_sided_p(t, df as f64)),
            d_z,
            d_z_ci95: d_z.and_then(|d| d_z_interval(d, s.n)),
            wilcoxon: Wilcoxon::of(&d),
        })
    }
}

/// The approximate 95 % interval of d_z: `d ± z(0.975) · √(1/n + d² / (2n))`.
fn d_z_interval(d: f64, n: usize) -> Option<Interval> {
    let z = Normal::new(0.0, 1.0).ok()?.inverse_cdf(0.975);
    let n = n as f64;
    Some(Interval::around(
        d,
        z * (1.0 / n + d * d / (2.0 * n)).sqrt(),
    ))
}

/// Pairs beyond which the Wilcoxon p-value is the normal approximation.
pub const WILCOXON_EXACT_MAX: usize = 50;

/// The Wilcoxon signed-rank test of some differences: zeros dropped, ties given their mean
/// rank, `W+` the sum of the ranks of the positive differences. Up to [`WILCOXON_EXACT_MAX`]
/// non-zero differences the two-sided p is exact (the permutation distribution of `W+` over
/// the observed ranks, ties included); beyond, the normal approximation with the tie
/// correction and a continuity correction of ½.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wilcoxon {
    /// Non-zero differences.
    pub n: usize,
    /// Sum of the ranks of the positive differences.
    pub w_plus: f64,
    /// Two-sided p.
    pub p: f64,
    /// `p` is exact (not the normal approximation).
    pub exact: bool,
}

impl Wilcoxon {
    /// The test of `diffs` (`None` if none is non-zero).
    pub fn of(diffs: &[f64]) -> Option<Wilcoxon> {
        let mut d: Vec<f64> = diffs.iter().copied().filter(|x| *x != 0.0).collect();
        if d.is_empty() {
            return None;
        }
        d.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
        let ranks = mean_ranks(&d);
        let w_plus: f64 = d
            .iter()
            .zip(&ranks)
            .filter(|(x, _)| **x > 0.0)
            .map(|(_, r)| r)
            .sum();
        let n = d.len();
        let (p, exact) = if n <= WILCOXON_EXACT_MAX {
            (exact_p(&ranks, w_plus), true)
        } else {
            (normal_p(&d, w_plus)?, false)
        };
        Some(Wilcoxon {
            n,
            w_plus,
            p,
            exact,
        })
    }
}

/// Ranks 1..n of values sorted by magnitude, ties (equal magnitudes) given their mean rank.
fn mean_ranks(sorted: &[f64]) -> Vec<f64> {
    let mut ranks = vec![0.0; sorted.len()];
    let mut i = 0;
    while i < sorted.len() {
        let mut j = i;
        while j + 1 < sorted.len() && sorted[j + 1].abs() == sorted[i].abs() {
            j += 1;
        }
        let r = (i + j) as f64 / 2.0 + 1.0;
        ranks[i..=j].fill(r);
        i = j + 1;
    }
    ranks
}

/// Exact two-sided p of `W+` given the ranks: each rank is positive or negative with
/// probability ½. Ranks doubled are integers (mean ranks are halves), so the distribution is
/// a table over `2 W+`.
fn exact_p(ranks: &[f64], w_plus: f64) -> f64 {
    let doubled: Vec<usize> = ranks.iter().map(|r| (2.0 * r).round() as usize).collect();
    let total: usize = doubled.iter().sum();
    let mut prob = vec![0.0f64; total + 1];
    prob[0] = 1.0;
    let mut reach = 0;
    for &r in &doubled {
        for s in (0..=reach).rev() {
            let p = prob[s] / 2.0;
            prob[s] = p;
            prob[s + r] += p;
        }
        reach += r;
    }
    let w = (2.0 * w_plus).round() as usize;
    let lower: f64 = prob[..=w.min(total)].iter().sum();
    let upper: f64 = prob[w.min(total)..].iter().sum();
    (2.0 * lower.min(upper)).min(1.0)
}

/// Normal approximation of the two-sided p of `W+` (tie and continuity corrected).
fn normal_p(sorted: &[f64], w_plus: f64) -> Option<f64> {
    let n = sorted.len() as f64;
    let mean = n * (n + 1.0) / 4.0;
    let mut ties = 0.0;
    let mut i = 0;
    while i < sorted.len() {
        let j = sorted[i..]
            .iter()
            .take_while(|x| x.abs() == sorted[i].abs())
            .count();
        let t = j as f64;
        ties += t * t * t - t;
        i += j;
    }
    let var = n * (n + 1.0) * (2.0 * n + 1.0) / 24.0 - ties / 48.0;
    if var <= 0.0 {
        return None;
    }
    let z = ((w_plus - mean).abs() - 0.5).max(0.0) / var.sqrt();
    let normal = Normal::new(0.0, 1.0).ok()?;
    Some((2.0 * normal.sf(z)).min(1.0))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol, "{a} vs {b}");
    }

    #[test]
    fn stats_by_hand() {
        let s = Stats::of(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(s.n, 4);
        assert_eq!(s.mean, Some(2.5));
        assert!(s.sd.is_some_and(|sd| (sd - (5.0f64 / 3.0).sqrt()).abs() < 1e-12));
        assert_eq!(Stats::of(&[]), Stats::default());
        assert_eq!(Stats::of(&[7.0]).sd, None);
        assert_eq!(Stats::of(&[7.0]).sd_or_zero(), 0.0);
        assert_eq!(Stats::of(&[]).mean_or_zero(), 0.0);
        assert_eq!(Stats::of(&[7.0]).ci95_half_width(), None);
    }

    #[test]
    fn t_quantiles_match_the_tables() {
        // Values of the usual printed tables (3 decimals).
        for (df, t) in [
            (1, 12.706),
            (2, 4.303),
            (11, 2.201),
            (30, 2.042),
            (60, 2.000),
        ] {
            close(t975(df).unwrap(), t, 5e-4);
        }
        close(t975(100_000).unwrap(), 1.960, 5e-4);
        assert_eq!(t975(0), None);
        assert_eq!(t_quantile(1.0, 3.0), None);
        close(t_two_sided_p(2.201, 11.0).unwrap(), 0.05, 1e-3);
    }

    #[test]
    fn mean_ci_and_median() {
        let m = MeanCi::of(&[1.0, 2.0, 3.0, 10.0]);
        assert_eq!(m.median, Some(2.5));
        let ci = m.ci95.unwrap();
        let half = 3.182 * m.sd.unwrap() / 2.0;
        close(ci.high - 4.0, half, 1e-3);
        close(4.0 - ci.low, half, 1e-3);
        assert_eq!(MeanCi::of(&[5.0]).ci95, None);
        // Equal values: sd exactly 0, whatever the rounding of their sum.
        let alpha = 0.726_000_000_000_1;
        assert_eq!(MeanCi::of(&[alpha, alpha, alpha]).sd, Some(0.0));
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[]), None);
    }

    #[test]
    fn a_paired_comparison_by_hand() {
        // Differences 1, 2, 3, 4, 6: mean 3.2, sd √3.7.
        let pairs = [(1.0, 2.0), (2.0, 4.0), (0.0, 3.0), (5.0, 9.0), (1.0, 7.0)];
        let p = Paired::of(&pairs).unwrap();
        assert_eq!((p.n, p.df), (5, 4));
        close(p.mean_diff, 3.2, 1e-12);
        let sd = 3.7f64.sqrt();
        close(p.sd_diff.unwrap(), sd, 1e-12);
        let t = 3.2 / (sd / 5f64.sqrt());
        close(p.t.unwrap(), t, 1e-12);
        close(p.d_z.unwrap(), 3.2 / sd, 1e-12);
        // t = 3.7199 with 4 df: p = 0.020476 (the closed form of t with 4 df,
        // F(t) = 1/2 + 3/4 · x (1 − x²/3), x = t / √(t² + 4)).
        close(p.p.unwrap(), 0.020476, 1e-5);
        let ci = p.ci95.unwrap();
        close(ci.low, 3.2 - 2.776 * sd / 5f64.sqrt(), 2e-3);
        // All 5 differences positive: W+ = 15, exact two-sided p = 2 / 32.
        let w = p.wilcoxon.unwrap();
        assert_eq!((w.n, w.w_plus, w.exact), (5, 15.0, true));
        close(w.p, 0.0625, 1e-12);
        // Equal differences: no t, no d_z.
        let flat = Paired::of(&[(0.0, 1.0), (1.0, 2.0)]).unwrap();
        assert_eq!((flat.t, flat.d_z, flat.p), (None, None, None));
        assert_eq!(Paired::of(&[]), None);
    }

    #[test]
    fn wilcoxon_with_ties_and_zeros() {
        // The 0 is dropped; ranks 1.5 1.5 3.5 3.5 5; W+ = 13.5. Of the 32 sign patterns, 3
        // give W+ ≥ 13.5 (all positive, or all but one rank 1.5): p = 2 · 3/32.
        let w = Wilcoxon::of(&[1.0, -1.0, 2.0, 2.0, 0.0, 3.0]).unwrap();
        assert_eq!((w.n, w.w_plus), (5, 13.5));
        close(w.p, 0.1875, 1e-12);
        assert_eq!(Wilcoxon::of(&[0.0, 0.0]), None);
        // Large n: the normal approximation, symmetric data give p near 1.
        let many: Vec<f64> = (1..=60)
            .map(|i| if i % 2 == 0 { i as f64 } else { -(i as f64) })
            .collect();
        let w = Wilcoxon::of(&many).unwrap();
        assert!(!w.exact && w.p > 0.8, "{w:?}");
    }
}
