//! The experimenter's prompt between trials: answers come only from keys pressed at the
//! prompt. A reader thread takes standard input line by line as it comes; each prompt first
//! throws away what was typed before it was shown (two Enters pressed during a trial must not
//! start the next two trials without a fresh confirmation).

use std::io::BufRead as _;
use std::sync::mpsc::{Receiver, channel};

/// Standard input, read on its own thread.
pub struct Prompt {
    lines: Receiver<Option<String>>,
    closed: bool,
}

impl Prompt {
    /// Starts reading standard input (once per process).
    pub fn stdin() -> Prompt {
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let stdin = std::io::stdin();
            for line in stdin.lock().lines() {
                let Ok(line) = line else { break };
                if tx.send(Some(line)).is_err() {
                    return;
                }
            }
            let _ = tx.send(None);
        });
        Prompt {
            lines: rx,
            closed: false,
        }
    }

    /// Lines typed before now, thrown away; how many there were.
    pub fn drain(&mut self) -> usize {
        let mut n = 0;
        while let Ok(line) = self.lines.try_recv() {
            match line {
                Some(_) => n += 1,
                None => self.closed = true,
            }
        }
        n
    }

    /// Shows `question` (after draining what was typed before) and waits for the answer;
    /// `None` when standard input is closed.
    pub fn ask(&mut self, question: &str) -> Option<String> {
        let dropped = self.drain();
        if dropped > 0 {
            eprintln!("({dropped} line(s) typed before this prompt were ignored)");
        }
        eprint!("{question}");
        self.read()
    }

    /// The next line typed (no draining: the answer to a follow-up question).
    pub fn read(&mut self) -> Option<String> {
        if self.closed {
            return None;
        }
        match self.lines.recv() {
            Ok(Some(line)) => Some(line),
            Ok(None) | Err(_) => {
                self.closed = true;
                None
            }
        }
    }
}
