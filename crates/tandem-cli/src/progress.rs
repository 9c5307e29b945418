//! Progress of a batch of work (experiment runs, batch replays) on standard error: an
//! `indicatif` bar on a terminal; in a log (where indicatif draws nothing) one plain line per
//! tenth of the work, so the log gets a few readable lines, not one endless `\r` line.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal as _;

/// A batch's progress, shared by its worker threads.
pub struct Progress {
    bar: ProgressBar,
    total: u64,
    terminal: bool,
    /// What an item is, in log lines ("runs", "replayed").
    what: &'static str,
}

impl Progress {
    /// Progress over `total` items; log lines read `<what> <done>/<total> <message> (<t> s)`.
    pub fn new(total: usize, what: &'static str) -> Progress {
        let total = total as u64;
        let terminal = std::io::stderr().is_terminal();
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        // A valid template; the fallback only keeps this free of a panic path.
        let style = ProgressStyle::with_template("[{bar:30}] {pos}/{len} {msg} ({elapsed})")
            .map(|s| s.progress_chars("#>."))
            .unwrap_or_else(|_| ProgressStyle::default_bar());
        bar.set_style(style);
        Progress {
            bar,
            total,
            terminal,
            what,
        }
    }

    /// Item number `done` (1-based, in completion order) is finished; `message` describes
    /// it. On a terminal the bar advances with it as its message; in a log a line is written
    /// for every tenth of the work and for the last item.
    pub fn done(&self, done: usize, message: impl FnOnce() -> String) {
        let done = done as u64;
        if self.terminal {
            self.bar.set_message(message());
            self.bar.set_position(done);
        } else if done.is_multiple_of((self.total / 10).max(1)) || done == self.total {
            let message = message();
            let gap = if message.is_empty() { "" } else { " " };
            eprintln!(
                "{} {done}/{}{gap}{message} ({:.1} s)",
                self.what,
                self.total,
                self.bar.elapsed().as_secs_f64()
            );
        }
    }

    /// Ends the bar (leaves its last state on the terminal).
    pub fn finish(&self) {
        self.bar.finish();
    }
}
