//! Measuring the loop: wall-clock intervals between ticks, summarised once per second of
//! session time into `/session/loop` ([`tandem_recording::loop_timing`]).
//!
//! [`LoopTimer`] is the measurement (it is given the instants, so it can be tested with
//! made-up ones); [`TimedRecorder`] is the sink that records each tick and, when a window
//! closes, its [`LoopTiming`]. Per tick it reads the clock once and updates fixed arrays: no
//! allocation (a window's message allocates its bins once a second).

use std::io::{Seek, Write};
use std::ops::ControlFlow;
use std::time::Instant;
use tandem_device::RoundTrips;
use tandem_recording::RecordingError;
use tandem_recording::SessionRecorder;
use tandem_recording::{HIST_BINS, IntervalHistogram, LoopTiming};
use tandem_session::{BoxError, TickSink};
use tandem_session::{SessionCounters, TickInput, TickOutput};

/// Session time covered by one `/session/loop` message, s.
pub const WINDOW_S: f64 = 1.0;
/// An interval longer than this many nominal periods is counted as late.
pub const LATE_FACTOR: f64 = 2.0;

/// The current window's counts.
/// The sum of the intervals of each histogram bin, s (`LoopTiming::interval_sums_s`).
#[derive(Clone, Copy, Debug)]
struct BinSums([f64; HIST_BINS]);

impl Default for BinSums {
    fn default() -> Self {
        BinSums([0.0; HIST_BINS])
    }
}

#[derive(Clone, Copy, Debug, Default)]
struct Window {
    ticks: u64,
    intervals: IntervalHistogram,
    sums: BinSums,
    max_interval_s: f64,
    late: u64,
    last_tick: u64,
    last_time: f64,
    lag_s: f64,
    max_lag_s: Option<f64>,
}

/// Wall-clock timing of a session's ticks, one [`LoopTiming`] per [`WINDOW_S`] of session time.
#[derive(Clone, Debug)]
pub struct LoopTimer {
    nominal_period_s: f64,
    paced: bool,
    /// The first tick: its instant and session time.
    start: Option<(Instant, f64)>,
    last: Option<Instant>,
    /// The smallest raw lag so far (wall clock minus session time since the first tick):
    /// the moment the loop was most ahead, taken as on time.
    min_raw_lag_s: f64,
    next_window_at: f64,
    window: Window,
}

impl LoopTimer {
    /// A timer for a loop ticking at `rate_hz`; `paced` says whether the inputs come at
    /// wall-clock time (recorded as [`LoopTiming::paced`]).
    pub fn new(rate_hz: f64, paced: bool) -> Self {
        LoopTimer {
            nominal_period_s: 1.0 / rate_hz,
            paced,
            start: None,
            last: None,
            min_raw_lag_s: f64::INFINITY,
            next_window_at: f64::INFINITY,
            window: Window::default(),
        }
    }

    /// Counts a tick seen at `now` (index `tick`, session time `time`); returns the window's
    /// message when this tick closes it.
    pub fn observe(&mut self, now: Instant, tick: u64, time: f64) -> Option<LoopTiming> {
        let time = if time.is_finite() { time } else { 0.0 };
        let t0 = match self.start {
            Some((_, t0)) => t0,
            None => {
                self.start = Some((now, time));
                self.next_window_at = time + WINDOW_S;
                time
            }
        };
        if let Some(last) = self.last.replace(now) {
            let dt = now.saturating_duration_since(last).as_secs_f64();
            let w = &mut self.window;
            w.intervals.add(dt);
            w.sums.0[IntervalHistogram::bin_of(dt)] += dt;
            w.max_interval_s = w.max_interval_s.max(dt);
            w.late += u64::from(dt > LATE_FACTOR * self.nominal_period_s);
        }
        let w = &mut self.window;
        w.ticks += 1;
        w.last_tick = tick;
        w.last_time = if w.ticks == 1 {
            time
        } else {
            w.last_time.max(time)
        };
        if let Some((start, _)) = self.start {
            let raw = now.saturating_duration_since(start).as_secs_f64() - (time - t0);
            self.min_raw_lag_s = self.min_raw_lag_s.min(raw);
            let lag = raw - self.min_raw_lag_s;
            w.lag_s = lag;
            w.max_lag_s = Some(w.max_lag_s.map_or(lag, |m| m.max(lag)));
        }
        if time < self.next_window_at {
            return None;
        }
        self.next_window_at += WINDOW_S;
        if self.next_window_at <= time {
            // Session time jumped (a device clock re-anchored): the next window starts here.
            self.next_window_at = time + WINDOW_S;
        }
        self.close(now)
    }

    /// The last, partial window (at the end of the session), if it holds a tick.
    pub fn finish(&mut self) -> Option<LoopTiming> {
        let last = self.last?;
        self.close(last)
    }

    /// The message of the current window, which is then emptied (`None` when it is empty).
    fn close(&mut self, now: Instant) -> Option<LoopTiming> {
        let (start, _) = self.start?;
        let w = std::mem::take(&mut self.window);
        if w.ticks == 0 {
            return None;
        }
        let wall_s = now.saturating_duration_since(start).as_secs_f64();
        Some(LoopTiming {
            tick: w.last_tick,
            time: w.last_time,
            ticks: w.ticks,
            intervals: w.intervals.counts().to_vec(),
            interval_sums_s: w.sums.0.to_vec(),
            max_interval_s: w.max_interval_s,
            late: w.late,
            wall_s,
            lag_s: w.lag_s,
            max_lag_s: w.max_lag_s.unwrap_or(0.0),
            nominal_period_s: self.nominal_period_s,
            paced: self.paced,
            round_trip_ms: Vec::new(),
        })
    }
}

/// The recorder as a sink, timing the loop: each tick is recorded, then, when a window
/// closes, its `/session/loop` message.
pub struct TimedRecorder<W: Write + Seek + Send + 'static> {
    recorder: SessionRecorder<W>,
    timer: LoopTimer,
    round_trips: Option<RoundTrips>,
}

impl<W: Write + Seek + Send + 'static> TimedRecorder<W> {
    /// Records into `recorder` (registering `/session/loop` now), timing with `timer`.
    pub fn new(mut recorder: SessionRecorder<W>, timer: LoopTimer) -> Result<Self, RecordingError> {
        recorder.register_loop_timing()?;
        Ok(TimedRecorder {
            recorder,
            timer,
            round_trips: None,
        })
    }

    /// Also records the round trips the device reports, with the window they came in.
    pub fn with_round_trips(mut self, round_trips: Option<RoundTrips>) -> Self {
        self.round_trips = round_trips;
        self
    }

    fn record_window(&mut self, mut m: LoopTiming) -> Result<(), RecordingError> {
        if let Some(r) = &self.round_trips {
            m.round_trip_ms = r.take();
        }
        self.recorder.record_loop_timing(&m)
    }

    /// Records the last, partial window (call once the loop ended) and gives the recorder
    /// back, to be finished.
    pub fn finish(mut self) -> Result<SessionRecorder<W>, RecordingError> {
        if let Some(m) = self.timer.finish() {
            self.record_window(m)?;
        }
        Ok(self.recorder)
    }
}

impl<W: Write + Seek + Send + 'static> TickSink for TimedRecorder<W> {
    fn on_tick(
        &mut self,
        input: &TickInput,
        out: &TickOutput,
        _: &SessionCounters,
    ) -> Result<ControlFlow<()>, BoxError> {
        let now = Instant::now();
        self.recorder.record_tick(input, out)?;
        if let Some(m) = self.timer.observe(now, input.tick, out.time) {
            self.record_window(m)?;
        }
        Ok(ControlFlow::Continue(()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    /// Ticks at 1 kHz of session time, at the wall-clock instants `at(k)`.
    fn run(ticks: u64, at: impl Fn(u64) -> Duration) -> Vec<LoopTiming> {
        let t0 = Instant::now();
        let mut timer = LoopTimer::new(1000.0, true);
        let mut out: Vec<LoopTiming> = (0..ticks)
            .filter_map(|k| timer.observe(t0 + at(k), k, k as f64 * 1e-3))
            .collect();
        out.extend(timer.finish());
        out
    }

    #[test]
    fn a_steady_loop_gives_one_window_a_second_and_no_late_tick() {
        let w = run(2500, |k| Duration::from_micros(1000 * k));
        assert_eq!(w.len(), 3, "two full seconds and the last half");
        assert_eq!(w.iter().map(|m| m.ticks).sum::<u64>(), 2500);
        assert_eq!((w[0].tick, w[1].tick, w[2].tick), (1000, 2000, 2499));
        let mut all = IntervalHistogram::default();
        for m in &w {
            assert!(all.merge(&m.intervals));
            assert_eq!(m.late, 0);
            assert!((m.max_interval_s - 1e-3).abs() < 1e-9);
            assert!(m.lag_s.abs() < 1e-9, "{}", m.lag_s);
        }
        assert_eq!(all.total(), 2499, "every interval counted once");
        assert_eq!(all.count_from(1e-3), 2499);
        assert!((w[2].wall_s - 2.499).abs() < 1e-9);
    }

    #[test]
    fn a_stall_is_late_its_length_the_max_and_the_lag_grows() {
        // 30 ms stall before tick 500; then the loop runs on at 1 ms, 29 ms behind.
        let w = run(1500, |k| {
            Duration::from_micros(1000 * k + if k >= 500 { 29_000 } else { 0 })
        });
        assert_eq!(w[0].late, 1);
        assert!((w[0].max_interval_s - 0.030).abs() < 1e-9);
        assert!((w[0].lag_s - 0.029).abs() < 1e-9);
        assert!((w[0].max_lag_s - 0.029).abs() < 1e-9);
        assert_eq!(w[1].late, 0);
        assert!((w[1].lag_s - 0.029).abs() < 1e-9, "the lag stays");
        assert!(
            !w.iter()
                .any(|m| m.intervals.len() != tandem_recording::HIST_BINS)
        );
    }

    #[test]
    fn a_late_start_caught_up_is_no_lag() {
        // The first tick came 20 ms late (the initial plan); the paced device then delivers
        // the held-back inputs at once until the loop is on time again.
        let w = run(1200, |k| Duration::from_micros((1000 * k).max(20_000)));
        assert!(w[0].max_lag_s.abs() < 1e-9, "{}", w[0].max_lag_s);
        assert!(w[1].lag_s.abs() < 1e-9);
        assert_eq!(w[0].late, 0);
    }

    #[test]
    fn no_tick_no_window() {
        let mut timer = LoopTimer::new(1000.0, false);
        assert_eq!(timer.finish(), None);
    }
}
