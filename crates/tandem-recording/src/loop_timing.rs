//! `/session/loop`: the wall-clock timing of a live session's loop, once per second of
//! session time — outside the stack's output contract.
//!
//! A live runner (`tandem-runner`) measures the wall-clock interval between consecutive ticks
//! and writes one [`LoopTiming`] message per second of session time (and one for the last,
//! partial second). The message carries a fixed log-scale histogram of the intervals
//! ([`IntervalHistogram`], [`HIST_BINS`] bins from [`HIST_MIN_S`] to 10 s), so windows add up
//! and a whole session's quantiles are exact to a bin.
//!
//! These messages are wall-clock measurements: they differ from run to run and a replay does
//! not produce them. They are therefore no part of the outputs: the reader keeps them apart
//! ([`crate::RecordedTick::loop_timing`]), the digest and the
//! replayer's comparison never see them.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Topic of the loop timing.
pub const LOOP_TIMING_TOPIC: &str = "/session/loop";
/// Schema of `/session/loop`.
pub const LOOP_TIMING_SCHEMA: &str = "tandem.LoopTiming.v1";
/// Lower edge of the histogram's first bin, s (shorter intervals are counted in bin 0).
pub const HIST_MIN_S: f64 = 1e-5;
/// Bins per decade of interval (each bin spans a factor 10^(1/8) ≈ 1.33).
pub const BINS_PER_DECADE: usize = 8;
/// Bins of the histogram: 6 decades, 10 µs to 10 s (longer intervals are counted in the last).
pub const HIST_BINS: usize = 6 * BINS_PER_DECADE;

/// Relative slack of the bin edges (in bins): floating-point rounding of an exact edge.
const EDGE_TOLERANCE: f64 = 1e-9;

/// One window of loop timing (`/session/loop`): the ticks since the previous message.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct LoopTiming {
    /// The last tick of the window (first field: readers find a message's tick without
    /// parsing it).
    pub tick: u64,
    /// Session time of that tick, s.
    pub time: f64,
    /// Ticks in the window.
    pub ticks: u64,
    /// Intervals between consecutive ticks in the window, per bin of [`IntervalHistogram`]
    /// ([`HIST_BINS`] counts; the first tick of a session has no interval).
    #[schemars(length(equal = 48))]
    pub intervals: Vec<u64>,
    /// Longest interval of the window, s (0 when it has none).
    pub max_interval_s: f64,
    /// Intervals longer than twice the nominal period.
    pub late: u64,
    /// Wall-clock time from the session's first tick to the window's last, s.
    pub wall_s: f64,
    /// How far the session is behind real time at the window's last tick, s: the wall clock
    /// minus the session time elapsed since the first tick, less the smallest such value so
    /// far (the moment the loop was most ahead counts as on time; a paced device never runs
    /// ahead of real time, so that moment was on time). Never negative.
    pub lag_s: f64,
    /// The largest lag at any tick of the window, s.
    pub max_lag_s: f64,
    /// The nominal tick period, s (1 / `rate_hz`).
    pub nominal_period_s: f64,
    /// The inputs came at wall-clock time: a UDP device, or a simulation paced at real time.
    /// `false`: a simulation run as fast as it computes (its rate and jitter say nothing of
    /// a live loop).
    pub paced: bool,
    /// The sum of the intervals counted in each bin, s ([`HIST_BINS`] values; absent in
    /// recordings made before it was recorded): a quantile is then the mean of the intervals
    /// in its bin ([`IntervalHistogram::quantile_mean`]), exact for a steady device, instead
    /// of the bin's upper edge.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub interval_sums_s: Vec<f64>,
    /// Round trips the device measured in the window, ms: from sending a pose to receiving
    /// the guidance that answers it (the operator page reports them; absent for devices
    /// that do not).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub round_trip_ms: Vec<f64>,
}

/// A fixed log-scale histogram of tick intervals: [`HIST_BINS`] bins, bin `i` holding
/// intervals in `[HIST_MIN_S · 10^(i/8), HIST_MIN_S · 10^((i+1)/8))`, the first bin also
/// those below and the last those above. Allocation-free; histograms add up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IntervalHistogram {
    counts: [u64; HIST_BINS],
}

impl Default for IntervalHistogram {
    fn default() -> Self {
        IntervalHistogram {
            counts: [0; HIST_BINS],
        }
    }
}

impl IntervalHistogram {
    /// The bin of an interval of `s` seconds (non-finite or negative: bin 0).
    #[expect(
        clippy::disallowed_methods,
        reason = "a wall-clock interval, measured, never replayed or digested (issue 37)"
    )]
    pub fn bin_of(s: f64) -> usize {
        if s.is_nan() || s <= HIST_MIN_S {
            return 0;
        }
        // The tolerance puts an interval of exactly a bin edge (1 ms) into the bin it starts.
        let b = ((s / HIST_MIN_S).log10() * BINS_PER_DECADE as f64 + EDGE_TOLERANCE).floor();
        if b >= (HIST_BINS - 1) as f64 {
            HIST_BINS - 1
        } else {
            b as usize
        }
    }

    /// Lower edge of bin `i`, s.
    #[expect(
        clippy::disallowed_methods,
        reason = "bins of wall-clock intervals, never replayed or digested (issue 37)"
    )]
    pub fn lower_edge(i: usize) -> f64 {
        HIST_MIN_S * 10f64.powf(i as f64 / BINS_PER_DECADE as f64)
    }

    /// Upper edge of bin `i`, s.
    pub fn upper_edge(i: usize) -> f64 {
        Self::lower_edge(i + 1)
    }

    /// Counts one interval of `s` seconds.
    pub fn add(&mut self, s: f64) {
        self.counts[Self::bin_of(s)] += 1;
    }

    /// Adds recorded counts (a [`LoopTiming::intervals`]); false, adding nothing, when
    /// `counts` does not have [`HIST_BINS`] entries.
    pub fn merge(&mut self, counts: &[u64]) -> bool {
        if counts.len() != HIST_BINS {
            return false;
        }
        for (c, n) in self.counts.iter_mut().zip(counts) {
            *c = c.saturating_add(*n);
        }
        true
    }

    /// The counts, bin by bin.
    pub fn counts(&self) -> &[u64; HIST_BINS] {
        &self.counts
    }

    /// Intervals counted.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// Intervals in the bins that start at or above `s` (to a bin: the bin holding `s`
    /// is not counted unless `s` is its lower edge).
    pub fn count_from(&self, s: f64) -> u64 {
        let first = Self::bin_of(s);
        let from = if Self::lower_edge(first) * (1.0 + EDGE_TOLERANCE) >= s {
            first
        } else {
            first + 1
        };
        self.counts.iter().skip(from).sum()
    }

    /// The bin holding the `q` quantile (0..=1), `None` when empty.
    fn quantile_bin(&self, q: f64) -> Option<usize> {
        let total = self.total();
        if total == 0 {
            return None;
        }
        let rank = ((q.clamp(0.0, 1.0) * total as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (i, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return Some(i);
            }
        }
        Some(HIST_BINS - 1)
    }

    /// The `q` quantile as the mean of the intervals in the bin holding it, from `sums` (the
    /// sum of the intervals of each bin, [`LoopTiming::interval_sums_s`] added up): exact when
    /// the bin holds one value (a steady device's 2.000 ms is 2.000 ms, not the bin's edge
    /// 2.371 ms), within the bin otherwise. The upper edge ([`Self::quantile`]) when `sums`
    /// does not have [`HIST_BINS`] values.
    pub fn quantile_mean(&self, q: f64, sums: &[f64]) -> Option<f64> {
        let i = self.quantile_bin(q)?;
        if sums.len() != HIST_BINS || self.counts[i] == 0 {
            return Some(Self::upper_edge(i));
        }
        Some(sums[i] / self.counts[i] as f64)
    }

    /// The `q` quantile (0..=1) as the upper edge of the bin holding it: at least that
    /// fraction of the intervals is at most this long. `None` when empty.
    pub fn quantile(&self, q: f64) -> Option<f64> {
        self.quantile_bin(q).map(Self::upper_edge)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_are_log_spaced_and_clamped() {
        assert_eq!(IntervalHistogram::bin_of(0.0), 0);
        assert_eq!(IntervalHistogram::bin_of(f64::NAN), 0);
        assert_eq!(IntervalHistogram::bin_of(-1.0), 0);
        assert_eq!(IntervalHistogram::bin_of(1e-6), 0);
        assert_eq!(
            IntervalHistogram::bin_of(1e-3),
            16,
            "1 ms starts the 17th bin"
        );
        assert_eq!(IntervalHistogram::bin_of(0.999e-3), 15);
        assert_eq!(IntervalHistogram::bin_of(1e3), HIST_BINS - 1);
        for i in 0..HIST_BINS {
            let mid = (IntervalHistogram::lower_edge(i) * IntervalHistogram::upper_edge(i)).sqrt();
            assert_eq!(IntervalHistogram::bin_of(mid), i);
        }
        assert!((IntervalHistogram::upper_edge(HIST_BINS - 1) - 10.0).abs() < 1e-9);
    }

    #[test]
    fn quantiles_are_exact_to_a_bin() {
        let mut h = IntervalHistogram::default();
        assert_eq!(h.quantile(0.5), None);
        // 98 intervals of 1.1 ms, one of 5 ms, one of 30 ms.
        for _ in 0..98 {
            h.add(1.1e-3);
        }
        h.add(5e-3);
        h.add(30e-3);
        let bin = |s| IntervalHistogram::upper_edge(IntervalHistogram::bin_of(s));
        assert_eq!(h.quantile(0.5), Some(bin(1.1e-3)));
        assert_eq!(h.quantile(0.98), Some(bin(1.1e-3)));
        assert_eq!(h.quantile(0.99), Some(bin(5e-3)));
        assert_eq!(h.quantile(1.0), Some(bin(30e-3)));
        assert!(bin(30e-3) >= 30e-3 && bin(30e-3) < 30e-3 * 1.34);
        assert_eq!(h.count_from(10e-3), 1);
        assert_eq!(h.count_from(2e-3), 2);
        assert_eq!(h.total(), 100);
    }

    #[test]
    fn a_quantile_from_the_bin_sums_is_the_intervals_own_value() {
        let mut h = IntervalHistogram::default();
        let mut sums = vec![0.0; HIST_BINS];
        for _ in 0..500 {
            h.add(2e-3);
            sums[IntervalHistogram::bin_of(2e-3)] += 2e-3;
        }
        let edge = h.quantile(0.5).expect("not empty");
        assert!(edge > 2.3e-3, "the bin's edge: {edge}");
        let mean = h.quantile_mean(0.5, &sums).expect("not empty");
        assert!((mean - 2e-3).abs() < 1e-15, "{mean}");
        assert_eq!(h.quantile_mean(0.5, &[]), Some(edge), "no sums: the edge");
        assert_eq!(IntervalHistogram::default().quantile_mean(0.5, &sums), None);
    }

    #[test]
    fn windows_add_up_to_the_whole() {
        let mut whole = IntervalHistogram::default();
        let (mut a, mut b) = (whole, whole);
        for k in 0..1000u32 {
            let s = 1e-4 * f64::from(1 + k % 37);
            whole.add(s);
            if k < 400 { a.add(s) } else { b.add(s) }
        }
        let mut sum = IntervalHistogram::default();
        assert!(sum.merge(a.counts()) && sum.merge(b.counts()));
        assert_eq!(sum, whole);
        assert!(!sum.merge(&[1, 2, 3]), "a wrong length is refused");
        assert_eq!(sum, whole);
    }
}
