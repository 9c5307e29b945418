//! `tandem doctor REC [--json]`: the health of a recorded trial's loop
//! ([`tandem_replay::doctor`]), with thresholds from the command line.

use anyhow::{Context, Result};
use std::path::PathBuf;
use tandem_replay::{
    DEFAULT_MAX_DROPPED_PCT, DEFAULT_MAX_REJECTED_PCT, DEFAULT_MAX_ROUND_TRIP_P99_MS, Thresholds,
    diagnose,
};

/// `tandem doctor`'s arguments.
#[derive(clap::Args)]
pub struct DoctorArgs {
    /// The recording.
    pub file: PathBuf,
    /// JSON output.
    #[arg(long)]
    pub json: bool,
    /// Lowest tick rate achieved on the wall clock, Hz [default: 95 % of the recording's rate].
    #[arg(long, value_name = "HZ")]
    pub min_rate_hz: Option<f64>,
    /// Largest p99 jitter: the 99th-percentile tick interval minus the nominal period, ms
    /// [default: 1 ms, or half the nominal period if more].
    #[arg(long, value_name = "MS")]
    pub max_p99_jitter_ms: Option<f64>,
    /// A tick interval this long or longer is a gap, ms (to a histogram bin: rounded up to
    /// the next bin edge; 1, 10, 100 ms are edges) [default: 10 ms, or 3 nominal periods if
    /// more].
    #[arg(long, value_name = "MS")]
    pub max_gap_ms: Option<f64>,
    /// Largest p99 pose -> guidance round trip the device measured (the operator page), ms.
    #[arg(long, value_name = "MS", default_value_t = DEFAULT_MAX_ROUND_TRIP_P99_MS)]
    pub max_round_trip_p99_ms: f64,
    /// Gaps allowed.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub max_gaps: u64,
    /// Largest share of inputs the stack refused, %.
    #[arg(long, value_name = "PCT", default_value_t = DEFAULT_MAX_REJECTED_PCT)]
    pub max_rejected_pct: f64,
    /// Largest share of UDP datagrams the bridge dropped, %.
    #[arg(long, value_name = "PCT", default_value_t = DEFAULT_MAX_DROPPED_PCT)]
    pub max_dropped_pct: f64,
}

/// Diagnoses the recording: the report (text or JSON) and whether it is healthy.
pub fn doctor_cmd(a: &DoctorArgs) -> Result<(String, bool)> {
    let limits = Thresholds {
        min_rate_hz: a.min_rate_hz,
        max_p99_jitter_ms: a.max_p99_jitter_ms,
        max_gap_ms: a.max_gap_ms,
        max_round_trip_p99_ms: a.max_round_trip_p99_ms,
        max_gaps: a.max_gaps,
        max_rejected_pct: a.max_rejected_pct,
        max_dropped_pct: a.max_dropped_pct,
    };
    let report = diagnose(&a.file, &limits)
        .with_context(|| format!("tandem doctor {}", a.file.display()))?;
    let text = if a.json {
        let mut j = serde_json::to_string_pretty(&report)?;
        j.push('\n');
        j
    } else {
        report.to_text()
    };
    Ok((text, report.healthy))
}
