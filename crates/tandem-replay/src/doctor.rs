//! `tandem doctor`: the health of a trial's loop, from its recording alone.
//!
//! Structural checkers (`tandem info`, the MCAP readers) see a well-formed file; a trial can
//! still have run badly: a loop that fell behind, ticks that came in bursts after a stall,
//! inputs the stack refused, packets the UDP bridge dropped. [`diagnose`] reads
//!
//! - the wall-clock loop timing of `/session/loop` ([`tandem_recording::loop_timing`]; live
//!   runs only): the rate achieved, tick-interval quantiles (the mean of the intervals in the
//!   quantile's histogram bin, exact for a steady device; recordings without the bins' sums:
//!   the bin's upper edge, about +15 %), jitter (the p99 interval minus the nominal period),
//!   late ticks, gaps, the lag behind real time;
//! - the recorded inputs: steps of the device's own clock between accepted inputs (a UDP
//!   device's lost packets show as long steps), and the inputs the stack refused, by reason
//!   (`input_rejected` events);
//! - the `session_end` counters: how the session ended, the bridge's dropped packets by cause;
//!
//! and sets them against [`Thresholds`]. The rate, jitter and gap thresholds default to the
//! device's own rate, measured from its clock (accepted inputs per second of session time),
//! not to the configuration's nominal `rate_hz`: a steady 500 Hz device recorded with the
//! default 1 kHz is judged as a 500 Hz device, a 90 Hz browser as a 90 Hz one. A recording without loop timing (made before it was
//! recorded, or by a replay) is diagnosed on the rest; a run that was not paced (a simulation
//! as fast as it computes) has its rate, jitter and gaps reported but not checked.
//!
//! The module lives here, beside the replayer and the participant fit, because it is an
//! analysis of recordings like them; `tandem-recording` only defines what is written.

use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;
use tandem_recording::{BridgeCounters, EndReason, RecordingError, SessionEnd};
use tandem_recording::{HIST_BINS, IntervalHistogram, LoopTiming};
use tandem_recording::{RecordedTick, SessionReader, topics};

/// The default minimum rate, as a fraction of the recording's nominal rate.
pub const DEFAULT_MIN_RATE_FRACTION: f64 = 0.95;
/// Default [`Thresholds::max_p99_jitter_ms`]: this, or [`DEFAULT_JITTER_PERIODS`] of the
/// nominal period if more (a 1 kHz device: 1 ms; a 90 Hz browser: 5.6 ms).
pub const DEFAULT_MAX_P99_JITTER_MS: f64 = 1.0;
/// Default jitter allowed, in nominal periods (see [`DEFAULT_MAX_P99_JITTER_MS`]).
pub const DEFAULT_JITTER_PERIODS: f64 = 0.5;
/// Default [`Thresholds::max_gap_ms`]: this, or [`DEFAULT_GAP_PERIODS`] nominal periods if
/// more (a 1 kHz device: 10 ms; a 90 Hz browser: 33 ms).
pub const DEFAULT_MAX_GAP_MS: f64 = 10.0;
/// Default gap, in nominal periods (see [`DEFAULT_MAX_GAP_MS`]).
pub const DEFAULT_GAP_PERIODS: f64 = 3.0;
/// Default [`Thresholds::max_round_trip_p99_ms`]: pose sent to its guidance received, as the
/// device measured it (the operator page).
pub const DEFAULT_MAX_ROUND_TRIP_P99_MS: f64 = 20.0;
/// Default [`Thresholds::max_rejected_pct`].
pub const DEFAULT_MAX_REJECTED_PCT: f64 = 1.0;
/// Default [`Thresholds::max_dropped_pct`].
pub const DEFAULT_MAX_DROPPED_PCT: f64 = 1.0;
/// A step of the device clock longer than this many nominal periods is counted as late.
pub const LATE_STEP_FACTOR: f64 = 2.0;

/// What a healthy loop must achieve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Thresholds {
    /// Lowest tick rate achieved on the wall clock, Hz (`None`: 95 % of the nominal rate).
    pub min_rate_hz: Option<f64>,
    /// Largest p99 jitter (p99 tick interval minus the nominal period), ms (`None`: the
    /// default for the recording's rate, [`DEFAULT_MAX_P99_JITTER_MS`]).
    pub max_p99_jitter_ms: Option<f64>,
    /// A tick interval this long or longer is a gap, ms (counted to a histogram bin: the
    /// threshold is rounded up to the next bin edge; 1, 10 and 100 ms are edges; `None`: the
    /// default for the recording's rate, [`DEFAULT_MAX_GAP_MS`]).
    pub max_gap_ms: Option<f64>,
    /// Largest p99 round trip the device measured, ms (devices that report it).
    pub max_round_trip_p99_ms: f64,
    /// Gaps allowed.
    pub max_gaps: u64,
    /// Largest share of inputs the stack refused, %.
    pub max_rejected_pct: f64,
    /// Largest share of UDP datagrams the bridge dropped, %.
    pub max_dropped_pct: f64,
}

impl Thresholds {
    /// Refuses a threshold that is negative or not a number (it would fail or pass anything).
    pub fn validate(&self) -> Result<(), DoctorError> {
        let all = [
            ("min_rate_hz", self.min_rate_hz.unwrap_or(0.0)),
            ("max_p99_jitter_ms", self.max_p99_jitter_ms.unwrap_or(0.0)),
            ("max_gap_ms", self.max_gap_ms.unwrap_or(0.0)),
            ("max_round_trip_p99_ms", self.max_round_trip_p99_ms),
            ("max_rejected_pct", self.max_rejected_pct),
            ("max_dropped_pct", self.max_dropped_pct),
        ];
        match all.iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
            Some((name, value)) => Err(DoctorError::Threshold {
                name,
                value: *value,
            }),
            None => Ok(()),
        }
    }

    /// The gap threshold, ms (its default at 1 kHz when not filled in by [`Self::for_rate`]).
    pub fn gap_ms(&self) -> f64 {
        self.max_gap_ms.unwrap_or(DEFAULT_MAX_GAP_MS)
    }

    /// The jitter threshold, ms (its default at 1 kHz when not filled in).
    pub fn jitter_ms(&self) -> f64 {
        self.max_p99_jitter_ms.unwrap_or(DEFAULT_MAX_P99_JITTER_MS)
    }

    /// The thresholds with every default filled in for a device of `rate_hz`.
    pub fn for_rate(&self, rate_hz: f64) -> Thresholds {
        let period_ms = if rate_hz > 0.0 { 1e3 / rate_hz } else { 0.0 };
        Thresholds {
            min_rate_hz: Some(
                self.min_rate_hz
                    .unwrap_or(DEFAULT_MIN_RATE_FRACTION * rate_hz),
            ),
            max_p99_jitter_ms: Some(
                self.max_p99_jitter_ms
                    .unwrap_or(DEFAULT_MAX_P99_JITTER_MS.max(DEFAULT_JITTER_PERIODS * period_ms)),
            ),
            max_gap_ms: Some(
                self.max_gap_ms
                    .unwrap_or(DEFAULT_MAX_GAP_MS.max(DEFAULT_GAP_PERIODS * period_ms)),
            ),
            ..*self
        }
    }
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            min_rate_hz: None,
            max_p99_jitter_ms: None,
            max_gap_ms: None,
            max_round_trip_p99_ms: DEFAULT_MAX_ROUND_TRIP_P99_MS,
            max_gaps: 0,
            max_rejected_pct: DEFAULT_MAX_REJECTED_PCT,
            max_dropped_pct: DEFAULT_MAX_DROPPED_PCT,
        }
    }
}

/// The loop's wall-clock timing over the whole session (`/session/loop`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LoopReport {
    /// The inputs came at wall-clock time (UDP, or a paced simulation).
    pub paced: bool,
    /// Windows recorded (one per second of session time).
    pub windows: u64,
    /// Ticks they count.
    pub ticks: u64,
    /// Wall-clock time from the first tick to the last, s.
    pub wall_s: f64,
    /// Tick intervals per wall-clock second (a paced loop timed from when it was on time:
    /// see `achieved_rate`).
    pub rate_hz: f64,
    /// Median tick interval, ms (the mean of the intervals in its histogram bin; the bin's
    /// upper edge for recordings without bin sums).
    pub interval_p50_ms: f64,
    /// 99th percentile tick interval, ms (likewise, at most the longest).
    pub interval_p99_ms: f64,
    /// Longest tick interval, ms.
    pub interval_max_ms: f64,
    /// `interval_p99_ms` minus the nominal period (0 if below), ms.
    pub jitter_p99_ms: f64,
    /// Intervals longer than twice the nominal period.
    pub late: u64,
    /// Intervals in the histogram bins at or above the gap threshold.
    pub gaps: u64,
    /// Largest lag of session time behind the wall clock at any tick, ms.
    pub max_lag_ms: f64,
    /// The lag at the last tick, ms.
    pub final_lag_ms: f64,
    /// The non-empty histogram bins: `[from_ms, to_ms, count]`.
    pub histogram: Vec<(f64, f64, u64)>,
    /// Round trips the device measured, if it reports them (the operator page).
    pub round_trip: Option<RoundTripReport>,
}

/// Pose → guidance round trips as the device measured them (exact quantiles of the samples).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RoundTripReport {
    /// Samples.
    pub samples: u64,
    /// Median, ms.
    pub p50_ms: f64,
    /// 99th percentile (nearest rank), ms.
    pub p99_ms: f64,
    /// Longest, ms.
    pub max_ms: f64,
}

impl RoundTripReport {
    /// The report of `samples` (ms; non-finite ones left out), `None` if there are none.
    pub fn of(samples: impl IntoIterator<Item = f64>) -> Option<RoundTripReport> {
        let mut v: Vec<f64> = samples.into_iter().filter(|s| s.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let rank = |q: f64| v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Some(RoundTripReport {
            samples: v.len() as u64,
            p50_ms: rank(0.5),
            p99_ms: rank(0.99),
            max_ms: v[v.len() - 1],
        })
    }
}

/// Inputs the stack refused.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RejectedReport {
    /// All refused inputs.
    pub total: u64,
    /// Their share of the inputs, %.
    pub pct: f64,
    /// By reason (`non_finite`, `outside_workspace`, `time_backwards`, `time_jump`), sorted.
    pub by_reason: BTreeMap<String, u64>,
}

/// The device's own clock, from the accepted inputs' session times.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct DeviceClockReport {
    /// Longest step between consecutive accepted inputs, ms.
    pub max_step_ms: f64,
    /// Steps longer than twice the nominal period (lost or late device samples).
    pub late_steps: u64,
    /// The device's own rate: accepted inputs per second of its clock (`None` with fewer
    /// than two). The rate, jitter and gap thresholds follow it, so that a steady 500 Hz
    /// device recorded with the default 1 kHz `rate_hz` is judged as a 500 Hz device.
    pub rate_hz: Option<f64>,
}

/// The UDP bridge's counters (`session_end`).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct BridgeReport {
    /// Datagrams received (accepted and dropped).
    pub received: u64,
    /// Datagrams dropped.
    pub dropped: u64,
    /// Their share of those received, %.
    pub dropped_pct: f64,
    /// Dropped, by cause (`malformed`, `oversized`, `out_of_order`, `duplicate`,
    /// `stale_time`, `foreign_peer`), sorted.
    pub dropped_by_cause: BTreeMap<String, u64>,
    /// Sequence numbers that never arrived (gaps between accepted packets), when recorded.
    pub lost: Option<u64>,
    /// Times the bridge re-anchored on a new stream.
    pub resynced: u64,
}

/// The result of one check.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CheckStatus {
    /// Within the threshold.
    Pass,
    /// Violated.
    Fail,
    /// Not applicable to this recording (not paced, no loop timing, no bridge).
    Skipped,
}

impl CheckStatus {
    /// `pass`, `fail` or `skipped`.
    pub fn as_str(self) -> &'static str {
        match self {
            CheckStatus::Pass => "pass",
            CheckStatus::Fail => "fail",
            CheckStatus::Skipped => "skipped",
        }
    }
}

/// One threshold, checked or skipped.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    /// `rate`, `jitter`, `gap`, `rejected`, `dropped`, `complete`.
    pub name: String,
    /// The measured value (`None` when skipped).
    pub value: Option<f64>,
    /// The limit.
    pub limit: f64,
    /// Its result.
    pub status: CheckStatus,
    /// What was compared, or why it was skipped.
    pub detail: String,
}

/// The health of a recorded trial's loop.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DoctorReport {
    /// The recording.
    pub recording: String,
    /// Device kind (`sim`, `udp`, …).
    pub device: String,
    /// Nominal tick rate, Hz.
    pub rate_hz: f64,
    /// Ticks recorded.
    pub ticks: u64,
    /// Session time from the first tick to the last, s.
    pub duration_s: f64,
    /// How the session ended (`session_end`), if it was closed (serialized as its text).
    pub ended_by: Option<EndReason>,
    /// Where the recording is damaged (what came before was diagnosed).
    pub damage: Option<String>,
    /// The loop timing; `None`: no loop timing recorded.
    pub loop_timing: Option<LoopReport>,
    /// The device's clock.
    pub device_clock: DeviceClockReport,
    /// Refused inputs.
    pub rejected: RejectedReport,
    /// The UDP bridge (UDP devices only).
    pub bridge: Option<BridgeReport>,
    /// The thresholds applied.
    pub thresholds: Thresholds,
    /// Each threshold's result, in a fixed order.
    pub checks: Vec<Check>,
    /// No check failed.
    pub healthy: bool,
}

/// Why a recording could not be diagnosed.
#[derive(Debug, thiserror::Error)]
pub enum DoctorError {
    /// It could not be opened or is not a session recording.
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// A threshold is negative or not a finite number.
    #[error("threshold {name} = {}: must be a finite number >= 0", tandem_model::ErrNum(*.value))]
    Threshold {
        /// Its name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A `/session/loop` message does not decode.
    #[error("{path}: tick {tick}: /session/loop: {detail}")]
    LoopTiming {
        /// File.
        path: String,
        /// Tick it was recorded with.
        tick: u64,
        /// What is wrong.
        detail: String,
    },
}

/// What a pass over the ticks gathers.
#[derive(Default)]
struct Gathered {
    ticks: u64,
    first_time: Option<f64>,
    last_time: f64,
    last_accepted: Option<f64>,
    clock: DeviceClockReport,
    rejected: RejectedReport,
    windows: Vec<LoopTiming>,
    damage: Option<String>,
}

/// Diagnoses the recording at `path` against `limits`.
pub fn diagnose(path: &Path, limits: &Thresholds) -> Result<DoctorReport, DoctorError> {
    limits.validate()?;
    let pstr = path.display().to_string();
    let mut reader = SessionReader::open(path)?;
    let info = reader.info().clone();
    let nominal = 1.0 / info.rate_hz;
    let mut g = Gathered::default();
    loop {
        match reader.next_tick() {
            Ok(Some(rt)) => gather(&mut g, &rt, nominal, &pstr)?,
            Ok(None) => break,
            Err(e) => {
                g.damage = Some(e.to_string());
                break;
            }
        }
    }
    let end = closing_record(&reader, &mut g.damage);
    g.rejected.pct = pct(g.rejected.total, g.ticks);
    let first_time = g.first_time.unwrap_or(0.0);
    let accepted = g.ticks - g.rejected.total;
    let span = g.last_time - first_time;
    g.clock.rate_hz = (accepted >= 2 && span > 0.0).then(|| (accepted - 1) as f64 / span);
    let limits = &limits.for_rate(g.clock.rate_hz.unwrap_or(info.rate_hz));
    let loop_timing = loop_report(&g.windows, limits.gap_ms(), first_time);
    let bridge = end
        .as_ref()
        .and_then(|e| e.bridge.as_ref())
        .and_then(bridge_report);
    let mut report = DoctorReport {
        recording: pstr,
        device: info.device.clone(),
        rate_hz: info.rate_hz,
        ticks: g.ticks,
        duration_s: g.first_time.map_or(0.0, |t| g.last_time - t),
        ended_by: end.and_then(|e| e.ended_by),
        damage: g.damage,
        loop_timing,
        device_clock: g.clock,
        rejected: g.rejected,
        bridge,
        thresholds: *limits,
        checks: Vec::new(),
        healthy: true,
    };
    report.checks = checks(&report, limits);
    report.healthy = report.checks.iter().all(|c| c.status != CheckStatus::Fail);
    Ok(report)
}

/// The recording's `session_end`; a damaged one is the recording's damage (unless it has
/// some already) and counts as not closed.
fn closing_record(reader: &SessionReader, damage: &mut Option<String>) -> Option<SessionEnd> {
    match SessionEnd::find(reader.raw().metadata())? {
        Ok(end) => Some(end),
        Err(e) => {
            damage.get_or_insert(e.to_string());
            None
        }
    }
}

/// Adds one tick: its input's clock step or refusal, its loop timing.
fn gather(
    g: &mut Gathered,
    rt: &RecordedTick,
    nominal: f64,
    path: &str,
) -> Result<(), DoctorError> {
    for m in rt.decode_loop_timing() {
        let m = m.map_err(|e| loop_error(path, rt.tick, e.to_string()))?;
        if m.intervals.len() != HIST_BINS {
            let n = m.intervals.len();
            let detail = format!("{n} histogram bins, expected {HIST_BINS}");
            return Err(loop_error(path, rt.tick, detail));
        }
        g.windows.push(m);
    }
    let Some(input) = &rt.input else {
        return Ok(());
    };
    g.ticks += 1;
    let refused = rejection_reason(rt);
    if let Some(reason) = &refused {
        g.rejected.total += 1;
        *g.rejected.by_reason.entry(reason.clone()).or_default() += 1;
        return Ok(());
    }
    let t = input.time;
    g.first_time.get_or_insert(t);
    g.last_time = t;
    if let Some(prev) = g.last_accepted.replace(t) {
        let step = t - prev;
        g.clock.max_step_ms = g.clock.max_step_ms.max(step * 1e3);
        g.clock.late_steps += u64::from(step > LATE_STEP_FACTOR * nominal);
    }
    Ok(())
}

fn loop_error(path: &str, tick: u64, detail: String) -> DoctorError {
    DoctorError::LoopTiming {
        path: path.to_string(),
        tick,
        detail,
    }
}

/// The reason of the tick's `input_rejected` event, if its input was refused.
fn rejection_reason(rt: &RecordedTick) -> Option<String> {
    rt.topic(topics::EVENTS).find_map(|bytes| {
        let v: serde_json::Value = serde_json::from_slice(bytes).ok()?;
        (v.get("kind")?.as_str()? == "input_rejected").then(|| {
            v.get("reason")
                .and_then(|r| r.as_str())
                .unwrap_or("unknown")
                .to_string()
        })
    })
}

/// `part` of `whole` in %, 0 of nothing.
fn pct(part: u64, whole: u64) -> f64 {
    if whole == 0 {
        0.0
    } else {
        100.0 * part as f64 / whole as f64
    }
}

/// The session's loop timing from its windows (`None`: none recorded).
/// Tick intervals per wall-clock second. A paced loop is timed from when it was on time: its
/// first tick usually comes late (the initial plan) and the device's held-back inputs are
/// then caught up in a burst, so the wall clock from the first tick would be short by that
/// delay; the paced span is the session time from `first_time` to the last tick plus the
/// lag at the end. An unpaced loop is timed on the wall clock from its first tick.
fn achieved_rate(windows: &[LoopTiming], intervals: u64, first_time: f64) -> f64 {
    let Some(last) = windows.last() else {
        return 0.0;
    };
    let paced = windows.iter().all(|w| w.paced);
    let span = if paced {
        last.time - first_time + last.lag_s
    } else {
        last.wall_s
    };
    if span > 0.0 {
        intervals as f64 / span
    } else {
        0.0
    }
}

fn loop_report(windows: &[LoopTiming], gap_ms: f64, first_time: f64) -> Option<LoopReport> {
    let last = windows.last()?;
    let mut h = IntervalHistogram::default();
    for w in windows {
        h.merge(&w.intervals);
    }
    // Bin sums when every window has them (older recordings do not: bin edges then).
    let sums: Vec<f64> = if windows.iter().all(|w| w.interval_sums_s.len() == HIST_BINS) {
        (0..HIST_BINS)
            .map(|i| windows.iter().map(|w| w.interval_sums_s[i]).sum())
            .collect()
    } else {
        Vec::new()
    };
    let ticks: u64 = windows.iter().map(|w| w.ticks).sum();
    let max_s = windows.iter().map(|w| w.max_interval_s).fold(0.0, f64::max);
    let q = |p| {
        h.quantile_mean(p, &sums)
            .map_or(0.0, |s: f64| s.min(max_s) * 1e3)
    };
    let p99 = q(0.99);
    let histogram = h
        .counts()
        .iter()
        .enumerate()
        .filter(|(_, c)| **c > 0)
        .map(|(i, c)| {
            let ms = |s: f64| (s * 1e6).round() / 1e3;
            let edges = (
                IntervalHistogram::lower_edge(i),
                IntervalHistogram::upper_edge(i),
            );
            (ms(edges.0), ms(edges.1), *c)
        })
        .collect();
    Some(LoopReport {
        paced: windows.iter().all(|w| w.paced),
        windows: windows.len() as u64,
        ticks,
        wall_s: last.wall_s,
        rate_hz: achieved_rate(windows, h.total(), first_time),
        interval_p50_ms: q(0.5),
        interval_p99_ms: p99,
        interval_max_ms: max_s * 1e3,
        jitter_p99_ms: (p99 - last.nominal_period_s * 1e3).max(0.0),
        late: windows.iter().map(|w| w.late).sum(),
        gaps: h.count_from(gap_ms * 1e-3),
        max_lag_ms: windows
            .iter()
            .map(|w| w.max_lag_s)
            .fold(f64::NEG_INFINITY, f64::max)
            * 1e3,
        final_lag_ms: last.lag_s * 1e3,
        histogram,
        round_trip: RoundTripReport::of(
            windows.iter().flat_map(|w| w.round_trip_ms.iter().copied()),
        ),
    })
}

/// The bridge's report from its `session_end` counters, if it counted accepted packets.
fn bridge_report(b: &BridgeCounters) -> Option<BridgeReport> {
    let accepted = b.accepted?;
    let dropped_by_cause = b.dropped_by_cause();
    let dropped: u64 = dropped_by_cause.values().sum();
    Some(BridgeReport {
        received: accepted + dropped,
        dropped,
        dropped_pct: pct(dropped, accepted + dropped),
        dropped_by_cause,
        lost: b.lost,
        resynced: b.resynced.unwrap_or(0),
    })
}

/// One check of `value` against `limit` (`at_least`: a minimum, else a maximum).
fn check(name: &str, value: f64, limit: f64, at_least: bool, what: &str) -> Check {
    let ok = if at_least {
        value >= limit
    } else {
        value <= limit
    };
    let op = match (ok, at_least) {
        (true, true) => ">=",
        (true, false) => "<=",
        (false, true) => "<",
        (false, false) => ">",
    };
    Check {
        name: name.to_string(),
        value: Some(value),
        limit,
        status: if ok {
            CheckStatus::Pass
        } else {
            CheckStatus::Fail
        },
        detail: format!("{what} {} {op} {}", round3(value), round3(limit)),
    }
}

/// The gap check: intervals of at least `max_gap_ms` against `max_gaps`.
fn gap_check(l: &LoopReport, t: &Thresholds) -> Check {
    let what = format!("tick intervals >= {} ms", round3(t.gap_ms()));
    let mut c = check("gap", l.gaps as f64, t.max_gaps as f64, false, &what);
    let _ = write!(c.detail, " (longest {:.3} ms)", l.interval_max_ms);
    c
}

fn skipped(name: &str, limit: f64, why: &str) -> Check {
    Check {
        name: name.to_string(),
        value: None,
        limit,
        status: CheckStatus::Skipped,
        detail: why.to_string(),
    }
}

fn round3(v: f64) -> f64 {
    (v * 1e3).round() / 1e3
}

/// The checks of `r` against `t`: rate, jitter, gap (paced loop timing only), rejected,
/// dropped (UDP only), complete.
fn checks(r: &DoctorReport, t: &Thresholds) -> Vec<Check> {
    let min_rate = t
        .min_rate_hz
        .unwrap_or(DEFAULT_MIN_RATE_FRACTION * r.device_clock.rate_hz.unwrap_or(r.rate_hz));
    let mut out = match &r.loop_timing {
        Some(l) if l.paced => vec![
            check(
                "rate",
                l.rate_hz,
                min_rate,
                true,
                "ticks per wall-clock second",
            ),
            check(
                "jitter",
                l.jitter_p99_ms,
                t.jitter_ms(),
                false,
                "p99 jitter, ms,",
            ),
            gap_check(l, t),
        ],
        other => {
            let why = if other.is_some() {
                "the run was not paced (a simulation as fast as it computes)"
            } else {
                "no loop timing recorded"
            };
            vec![
                skipped("rate", min_rate, why),
                skipped("jitter", t.jitter_ms(), why),
                skipped("gap", t.max_gaps as f64, why),
            ]
        }
    };
    out.push(check(
        "rejected",
        r.rejected.pct,
        t.max_rejected_pct,
        false,
        "refused inputs, %,",
    ));
    out.push(match &r.bridge {
        Some(b) => check(
            "dropped",
            b.dropped_pct,
            t.max_dropped_pct,
            false,
            "dropped datagrams, %,",
        ),
        None => skipped("dropped", t.max_dropped_pct, "no UDP bridge"),
    });
    out.push(
        match r.loop_timing.as_ref().and_then(|l| l.round_trip.as_ref()) {
            Some(rt) => check(
                "round_trip",
                rt.p99_ms,
                t.max_round_trip_p99_ms,
                false,
                "p99 pose -> guidance round trip, ms,",
            ),
            None => skipped(
                "round_trip",
                t.max_round_trip_p99_ms,
                "the device reported no round trips",
            ),
        },
    );
    let complete = r.damage.is_none() && r.ended_by.is_some();
    out.push(Check {
        name: "complete".to_string(),
        value: Some(f64::from(u8::from(complete))),
        limit: 1.0,
        status: if complete {
            CheckStatus::Pass
        } else {
            CheckStatus::Fail
        },
        detail: match (&r.damage, &r.ended_by) {
            (Some(d), _) => format!("damaged: {d}"),
            (None, None) => "not closed (no session_end): the recorder was killed".to_string(),
            (None, Some(e)) => format!("closed, ended by {e}"),
        },
    });
    out
}

impl DoctorReport {
    /// The report as text, one fact per line, the verdict last.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let ended = self
            .ended_by
            .as_ref()
            .map_or("(not closed)", EndReason::as_str);
        let _ = writeln!(
            s,
            "recording  {} ({}, {} Hz nominal, {} ticks over {:.3} s, ended by {ended})",
            self.recording, self.device, self.rate_hz, self.ticks, self.duration_s
        );
        match &self.loop_timing {
            None => {
                let _ = writeln!(s, "loop       no loop timing recorded");
            }
            Some(l) => self.loop_text(&mut s, l),
        }
        let c = &self.device_clock;
        let _ = writeln!(
            s,
            "device     clock steps: longest {:.3} ms, {} longer than {} periods; {}",
            c.max_step_ms,
            c.late_steps,
            LATE_STEP_FACTOR,
            c.rate_hz
                .map_or("no rate (fewer than two inputs)".to_string(), |r| format!(
                    "{r:.3} inputs per second of its clock (thresholds follow it)"
                ))
        );
        let reasons = join_counts(&self.rejected.by_reason);
        let _ = writeln!(
            s,
            "inputs     {} refused ({:.3} %){reasons}",
            self.rejected.total, self.rejected.pct
        );
        if let Some(b) = &self.bridge {
            let lost = b
                .lost
                .map_or(String::new(), |n| format!(", {n} lost (sequence gaps)"));
            let _ = writeln!(
                s,
                "bridge     {} datagrams, {} dropped ({:.3} %){}{lost}, {} resyncs",
                b.received,
                b.dropped,
                b.dropped_pct,
                join_counts(&b.dropped_by_cause),
                b.resynced
            );
        }
        for c in &self.checks {
            let status = c.status.as_str();
            let _ = writeln!(s, "check      {:<8} {status:<7} {}", c.name, c.detail);
        }
        let verdict = if self.healthy { "healthy" } else { "UNHEALTHY" };
        let _ = writeln!(s, "verdict    {verdict}");
        s
    }

    fn loop_text(&self, s: &mut String, l: &LoopReport) {
        let paced = if l.paced { "paced" } else { "not paced" };
        let _ = writeln!(
            s,
            "loop       {paced}: {:.1} Hz over {:.3} s of wall clock ({} windows)",
            l.rate_hz, l.wall_s, l.windows
        );
        let _ = writeln!(
            s,
            "intervals  p50 {:.3} ms, p99 {:.3} ms (jitter p99 {:.3} ms), max {:.3} ms; {} late, {} gaps >= {} ms",
            l.interval_p50_ms,
            l.interval_p99_ms,
            l.jitter_p99_ms,
            l.interval_max_ms,
            l.late,
            l.gaps,
            round3(self.thresholds.gap_ms())
        );
        if let Some(r) = &l.round_trip {
            let _ = writeln!(
                s,
                "round trip pose -> guidance as the device measured it: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms ({} samples)",
                r.p50_ms, r.p99_ms, r.max_ms, r.samples
            );
        }
        let _ = writeln!(
            s,
            "lag        behind real time: at most {:.3} ms, {:.3} ms at the end",
            l.max_lag_ms, l.final_lag_ms
        );
    }
}

/// ` (a 1, b 2)` for the non-zero counts, empty if none.
fn join_counts(counts: &BTreeMap<String, u64>) -> String {
    let parts: Vec<String> = counts
        .iter()
        .filter(|(_, n)| **n > 0)
        .map(|(k, n)| format!("{k} {n}"))
        .collect();
    if parts.is_empty() {
        String::new()
    } else {
        format!(": {}", parts.join(", "))
    }
}
