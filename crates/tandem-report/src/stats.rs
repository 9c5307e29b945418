//! Mean and sample standard deviation, the one summary of every report.

use serde::{Deserialize, Serialize};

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
}

#[cfg(test)]
mod tests {
    use super::*;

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
    }
}
