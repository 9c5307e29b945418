//! The live status line of a running session (on standard error).

use std::io::Write as _;
use std::ops::ControlFlow;
use std::sync::Arc;
use tandem_model::EnvironmentModel;
use tandem_session::runner::{BoxError, TickSink};
use tandem_session::{SessionCounters, TickInput, TickOutput};

/// How often the line is refreshed, session seconds.
const EVERY_S: f64 = 0.1;

/// Shows session time, place, step, α and re-plans every 0.1 s of session time.
pub struct StatusLine {
    model: Arc<EnvironmentModel>,
    last_shown: f64,
}

impl StatusLine {
    /// A status line for a session in `model`.
    pub fn new(model: Arc<EnvironmentModel>) -> Self {
        StatusLine {
            model,
            last_shown: -1.0,
        }
    }

    /// The line for one tick (starting with `\r`).
    pub fn line(&self, out: &TickOutput, plans: u64) -> String {
        let place = out
            .place
            .map(|p| self.model.place(p).name.clone())
            .unwrap_or_else(|| "-".into());
        format!(
            "\rt={:8.3} s  place {:<5} step {:>2}  alpha {:.2}  re-plans {:>2}{}",
            out.time,
            place,
            out.step + 1,
            out.authority.alpha,
            plans.saturating_sub(1),
            if out.goal_reached { "  GOAL" } else { "" }
        )
    }

    /// Writes the line of the last tick and ends it (at the end of the session).
    pub fn finish(&self, out: &TickOutput, plans: u64) {
        let _ = writeln!(std::io::stderr(), "{}", self.line(out, plans));
    }
}

impl TickSink for StatusLine {
    fn on_tick(
        &mut self,
        _: &TickInput,
        out: &TickOutput,
        counters: &SessionCounters,
    ) -> Result<ControlFlow<()>, BoxError> {
        if out.time - self.last_shown >= EVERY_S {
            self.last_shown = out.time;
            let _ = write!(std::io::stderr(), "{}", self.line(out, counters.plans));
        }
        Ok(ControlFlow::Continue(()))
    }
}
