//! Pacing a device at wall-clock time.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};
use tandem_session::{BoxError, Device, DeviceInput};
use tandem_session::{TickInput, TickOutput};

/// Holds each input of `D` until the wall clock, started at the first input, reaches its
/// session time (a simulated operator then runs in real time).
pub struct Paced<D> {
    inner: D,
    start: Option<Instant>,
}

impl<D: Device> Paced<D> {
    /// Paces `inner`.
    pub fn new(inner: D) -> Self {
        Paced { inner, start: None }
    }
}

impl<D: Device> Device for Paced<D> {
    fn kind(&self) -> &str {
        self.inner.kind()
    }

    fn next(&mut self, last: Option<&TickOutput>) -> Result<DeviceInput, BoxError> {
        let next = self.inner.next(last)?;
        if let DeviceInput::Pose(input) = &next {
            let start = *self.start.get_or_insert_with(Instant::now);
            if input.time.is_finite() && input.time > 0.0 {
                let due = Duration::from_secs_f64(input.time);
                let ahead = due.saturating_sub(start.elapsed());
                if !ahead.is_zero() {
                    std::thread::sleep(ahead);
                }
            }
        }
        Ok(next)
    }

    fn feedback(&mut self, input: &TickInput, out: &TickOutput) -> Result<(), BoxError> {
        self.inner.feedback(input, out)
    }

    fn counters(&self) -> Option<BTreeMap<String, u64>> {
        self.inner.counters()
    }
}
