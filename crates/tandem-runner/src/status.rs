//! The live status line of a running session (on standard error).

use std::io::{IsTerminal as _, Write as _};
use std::ops::ControlFlow;
use std::sync::Arc;
use tandem_model::EnvironmentModel;
use tandem_session::runner::{BoxError, TickSink};
use tandem_session::{SessionCounters, TickInput, TickOutput};

/// How often the line is refreshed on a terminal, session seconds.
const EVERY_S: f64 = 0.1;
/// How often a line is written when standard error is a file or a pipe (one line each, so a
/// log gets readable lines, not one endless `\r` line), session seconds.
const EVERY_S_LOGGED: f64 = 5.0;

/// Shows session time, place, step, α and re-plans every 0.1 s of session time.
pub struct StatusLine {
    model: Arc<EnvironmentModel>,
    last_shown: f64,
    terminal: bool,
}

impl StatusLine {
    /// A status line for a session in `model`.
    pub fn new(model: Arc<EnvironmentModel>) -> Self {
        StatusLine {
            model,
            last_shown: f64::NEG_INFINITY,
            terminal: std::io::stderr().is_terminal(),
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
        let line = self.line(out, plans);
        let line = if self.terminal {
            line.as_str()
        } else {
            line.trim_start_matches('\r')
        };
        let _ = writeln!(std::io::stderr(), "{line}");
    }
}

impl TickSink for StatusLine {
    fn on_tick(
        &mut self,
        _: &TickInput,
        out: &TickOutput,
        counters: &SessionCounters,
    ) -> Result<ControlFlow<()>, BoxError> {
        let every = if self.terminal {
            EVERY_S
        } else {
            EVERY_S_LOGGED
        };
        if out.time - self.last_shown >= every {
            self.last_shown = out.time;
            let line = self.line(out, counters.plans);
            let _ = if self.terminal {
                write!(std::io::stderr(), "{line}")
            } else {
                writeln!(std::io::stderr(), "{}", line.trim_start_matches('\r'))
            };
        }
        Ok(ControlFlow::Continue(()))
    }
}
