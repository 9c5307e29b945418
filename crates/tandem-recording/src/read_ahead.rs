//! Reading a session on a thread of its own: [`ReadAhead`] takes a [`SessionReader`] and
//! decompresses and decodes its ticks while the caller works on the ones before (a replay
//! runs the stack, a conversion logs to Rerun). On two cores a whole-process replay spends
//! about half its time reading (issue 17), so the two halves overlap.
//!
//! The ticks come out exactly as [`SessionReader::next_tick`] gives them, in order, the
//! error of a damaged tail after every tick before it; only the timing of the reading
//! changes. Memory is bounded: at most [`BATCHES`] batches of [`BATCH_TICKS`] ticks wait.

use crate::session::{RecordedTick, SessionReader};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use tandem_mcap::RecordingError;

/// Ticks sent to the caller at once.
pub const BATCH_TICKS: usize = 256;

/// Batches read ahead at most.
pub const BATCHES: usize = 4;

type Batch = Result<Vec<RecordedTick>, RecordingError>;

/// The ticks of a [`SessionReader`], read ahead on a thread.
pub struct ReadAhead {
    rx: Receiver<Batch>,
    batch: std::vec::IntoIter<RecordedTick>,
    /// The reader thread (joined on drop, after the channel is closed).
    thread: Option<std::thread::JoinHandle<()>>,
    done: bool,
}

impl ReadAhead {
    /// Starts reading `reader`'s ticks on a new thread.
    pub fn new(reader: SessionReader) -> ReadAhead {
        let (tx, rx) = sync_channel(BATCHES);
        let path = reader.path().to_path_buf();
        let thread = std::thread::Builder::new()
            .name("tandem-read-ahead".into())
            .spawn(move || read(reader, &tx));
        match thread {
            Ok(t) => ReadAhead {
                rx,
                batch: Vec::new().into_iter(),
                thread: Some(t),
                done: false,
            },
            // No thread to be had (the reader went with the closure): the first read says so.
            Err(source) => {
                let (tx, rx) = sync_channel(1);
                let _ = tx.send(Err(RecordingError::Io {
                    path,
                    action: "start the read-ahead thread",
                    source,
                }));
                ReadAhead {
                    rx,
                    batch: Vec::new().into_iter(),
                    thread: None,
                    done: false,
                }
            }
        }
    }

    /// The next tick, `None` at the end: [`SessionReader::next_tick`]'s sequence.
    pub fn next_tick(&mut self) -> Result<Option<RecordedTick>, RecordingError> {
        loop {
            if let Some(t) = self.batch.next() {
                return Ok(Some(t));
            }
            if self.done {
                return Ok(None);
            }
            match self.rx.recv() {
                Ok(Ok(b)) => self.batch = b.into_iter(),
                Ok(Err(e)) => {
                    self.done = true;
                    return Err(e);
                }
                Err(_) => {
                    self.done = true;
                    return Ok(None);
                }
            }
        }
    }
}

impl Drop for ReadAhead {
    fn drop(&mut self) {
        // Closing the channel stops the thread at its next send.
        let (_, rx) = sync_channel(0);
        drop(std::mem::replace(&mut self.rx, rx));
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The reader thread: batches of ticks until the end, an error, or a closed channel.
fn read(mut reader: SessionReader, tx: &SyncSender<Batch>) {
    let mut batch = Vec::with_capacity(BATCH_TICKS);
    loop {
        match reader.next_tick() {
            Ok(Some(t)) => {
                batch.push(t);
                if batch.len() == BATCH_TICKS {
                    let full = std::mem::replace(&mut batch, Vec::with_capacity(BATCH_TICKS));
                    if tx.send(Ok(full)).is_err() {
                        return;
                    }
                }
            }
            Ok(None) => {
                let _ = tx.send(Ok(batch));
                return;
            }
            Err(e) => {
                if tx.send(Ok(batch)).is_ok() {
                    let _ = tx.send(Err(e));
                }
                return;
            }
        }
    }
}
