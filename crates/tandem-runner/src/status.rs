//! The live status line of a running session (on standard error): redrawn in place by
//! `indicatif` on a terminal; when standard error is a file or a pipe (where indicatif draws
//! nothing), one plain line every few seconds of session time, so a log gets readable lines.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::{IsTerminal as _, Write as _};
use std::ops::ControlFlow;
use std::sync::Arc;
use tandem_model::EnvironmentModel;
use tandem_session::{BoxError, TickSink};
use tandem_session::{SessionCounters, TickInput, TickOutput};

/// How often the line is refreshed on a terminal, session seconds.
const EVERY_S: f64 = 0.1;
/// How often a line is written when standard error is not a terminal, session seconds.
const EVERY_S_LOGGED: f64 = 5.0;

/// Writes one plain line; a closed or full standard error must not stop a session (unlike
/// `eprintln!`, which panics), so a failed write is dropped: it is a status, not a report.
fn log_line(line: &str) {
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// Shows session time, place, step, α and re-plans.
pub struct StatusLine {
    model: Arc<EnvironmentModel>,
    last_shown: f64,
    /// The in-place line, on a terminal only.
    bar: Option<ProgressBar>,
}

impl StatusLine {
    /// A status line for a session in `model`.
    pub fn new(model: Arc<EnvironmentModel>) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
            // "{msg}" is a valid template; the fallback only keeps this free of a panic path.
            let style = ProgressStyle::with_template("{msg}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner());
            bar.set_style(style);
            bar
        });
        StatusLine {
            model,
            last_shown: f64::NEG_INFINITY,
            bar,
        }
    }

    /// The line for one tick.
    pub fn line(&self, out: &TickOutput, plans: u64) -> String {
        let place = out
            .place
            .map(|p| self.model.place(p).name.clone())
            .unwrap_or_else(|| "-".into());
        format!(
            "t={:8.3} s  place {:<5} step {:>2}  alpha {:.2}  re-plans {:>2}{}",
            out.time,
            place,
            out.step + 1,
            out.authority.alpha,
            plans.saturating_sub(1),
            if out.goal_reached { "  GOAL" } else { "" }
        )
    }

    /// Shows the line of the last tick and ends it (at the end of the session).
    pub fn finish(&self, out: &TickOutput, plans: u64) {
        let line = self.line(out, plans);
        match &self.bar {
            Some(bar) => bar.finish_with_message(line),
            None => log_line(&line),
        }
    }
}

impl TickSink for StatusLine {
    fn on_tick(
        &mut self,
        _: &TickInput,
        out: &TickOutput,
        counters: &SessionCounters,
    ) -> Result<ControlFlow<()>, BoxError> {
        let every = if self.bar.is_some() {
            EVERY_S
        } else {
            EVERY_S_LOGGED
        };
        if out.time - self.last_shown >= every {
            self.last_shown = out.time;
            let line = self.line(out, counters.plans);
            match &self.bar {
                Some(bar) => bar.set_message(line),
                None => log_line(&line),
            }
        }
        Ok(ControlFlow::Continue(()))
    }
}
