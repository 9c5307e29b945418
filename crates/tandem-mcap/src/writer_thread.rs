//! The recorder's writer thread: it owns the [`FileWriter`] (chunk compression, file writes)
//! and takes [`Command`]s from a bounded queue, so the thread that records (the 1 kHz session
//! loop) only serialises messages into pooled buffers and enqueues them.
//!
//! The writer thread polls its queue (every [`POLL`] when idle) instead of blocking on it, so a
//! send never has to wake a parked thread: enqueueing is a few atomic operations, no system
//! call. A full queue (the disk stalled for [`QUEUE_LEN`] messages) blocks the sender rather than
//! dropping data. Written buffers go back to the recorder through a pool channel, so a
//! recording in its steady state allocates nothing per message.

use std::io::{Seek, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use crate::file_writer::{Command, FileWriter, Op, Reply};
use crate::{RecordingError, Result, error::RecordingError as E};

/// Capacity of the queue to the writer thread, in commands (a 1 kHz session sends about seven
/// per tick: one `Advance` and its messages, so this is over a second of recording).
pub const QUEUE_LEN: usize = 8192;

/// How long the idle writer thread sleeps before looking at its queue again. It bounds how far
/// the file lags behind the recorder in the steady state.
pub const POLL: Duration = Duration::from_micros(500);

/// The first error the writer thread met, for the recorder to report on its next call.
#[derive(Default)]
struct Failure {
    happened: AtomicBool,
    error: Mutex<Option<RecordingError>>,
}

impl Failure {
    fn set(&self, e: RecordingError) {
        if let Ok(mut slot) = self.error.lock()
            && slot.is_none()
        {
            *slot = Some(e);
            self.happened.store(true, Ordering::Release);
        }
    }
}

/// The recorder's end of the writer thread.
pub(crate) struct WriterThread<W> {
    path: PathBuf,
    tx: Option<SyncSender<Command<W>>>,
    pool: Receiver<Vec<u8>>,
    failure: Arc<Failure>,
    handle: Option<JoinHandle<()>>,
}

impl<W: Write + Seek + Send + 'static> WriterThread<W> {
    /// Moves `file` to a new thread named `tandem-mcap-writer`.
    pub(crate) fn spawn(path: PathBuf, file: FileWriter<W>) -> Result<Self> {
        let (tx, rx) = sync_channel(QUEUE_LEN);
        let (pool_tx, pool) = sync_channel(QUEUE_LEN);
        let failure = Arc::new(Failure::default());
        let f = Arc::clone(&failure);
        let handle = std::thread::Builder::new()
            .name("tandem-mcap-writer".to_string())
            .spawn(move || run(file, &rx, &pool_tx, &f))
            .map_err(|e| E::io(path.clone(), "start the writer thread", e))?;
        Ok(Self {
            path,
            tx: Some(tx),
            pool,
            failure,
            handle: Some(handle),
        })
    }

    /// An empty buffer for the next message: a written one back from the writer thread, or a
    /// new one while the pool fills up.
    pub(crate) fn buffer(&self) -> Vec<u8> {
        let mut b = self
            .pool
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(256));
        b.clear();
        b
    }

    /// Enqueues a fire-and-forget op, after reporting any earlier failure of the thread.
    pub(crate) fn send(&mut self, op: Op) -> Result<()> {
        self.check()?;
        let tx = self.tx.as_ref().ok_or_else(|| self.stopped())?;
        tx.send(Command::Op(op)).map_err(|_| self.stopped())
    }

    /// Enqueues an op with a reply and waits for it.
    pub(crate) fn call<T>(&mut self, op: impl FnOnce(Reply<T>) -> Op) -> Result<T> {
        let (reply, answer) = sync_channel(1);
        self.send(op(reply))?;
        answer.recv().map_err(|_| self.stopped())?
    }

    /// Writes the summary and footer, stops the thread and returns the writer.
    pub(crate) fn finish(mut self) -> Result<W> {
        self.check()?;
        let (reply, answer) = sync_channel(1);
        let tx = self.tx.take().ok_or_else(|| self.stopped())?;
        tx.send(Command::Finish { reply })
            .map_err(|_| self.stopped())?;
        let out = answer.recv().map_err(|_| self.stopped())?;
        self.join()?;
        out
    }

    fn check(&self) -> Result<()> {
        if !self.failure.happened.load(Ordering::Acquire) {
            return Ok(());
        }
        let taken = self.failure.error.lock().ok().and_then(|mut e| e.take());
        Err(taken.unwrap_or_else(|| self.stopped()))
    }

    fn stopped(&self) -> RecordingError {
        E::WriterStopped {
            path: self.path.clone(),
        }
    }

    fn join(&mut self) -> Result<()> {
        match self.handle.take().map(JoinHandle::join) {
            Some(Err(_)) => Err(self.stopped()),
            _ => Ok(()),
        }
    }
}

impl<W> Drop for WriterThread<W> {
    /// Closing the queue makes the thread write what is queued, then drop the MCAP writer,
    /// which writes the summary and footer (best effort); this waits for it.
    fn drop(&mut self) {
        self.tx = None;
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// The writer thread's loop: commands in queue order until `Finish` or a closed queue.
fn run<W: Write + Seek + Send>(
    mut file: FileWriter<W>,
    rx: &Receiver<Command<W>>,
    pool: &SyncSender<Vec<u8>>,
    failure: &Failure,
) {
    let mut failed = false;
    loop {
        let op = match rx.try_recv() {
            Ok(Command::Op(op)) if failed => {
                refuse(op, pool, || file.stopped());
                continue;
            }
            Ok(Command::Op(op)) => op,
            Ok(Command::Finish { reply }) => {
                let _ = reply.send(if failed {
                    Err(file.stopped())
                } else {
                    file.finish()
                });
                return;
            }
            Err(TryRecvError::Empty) => {
                std::thread::sleep(POLL);
                continue;
            }
            Err(TryRecvError::Disconnected) => return,
        };
        let result = match op {
            Op::Message {
                header,
                data,
                encode,
            } => {
                let r = file.message_encoded(&header, &data, encode);
                let _ = pool.try_send(data);
                r
            }
            op => file.handle(op),
        };
        if let Err(e) = result {
            failure.set(e);
            failed = true;
        }
    }
}

/// After a failure the file is left alone (the MCAP writer's state is unknown): buffers go back
/// to the pool and every reply is an error.
fn refuse(op: Op, pool: &SyncSender<Vec<u8>>, stopped: impl Fn() -> RecordingError) {
    match op {
        Op::Message { data, .. } => {
            let _ = pool.try_send(data);
        }
        Op::Advance(_) => {}
        Op::Register { reply, .. } => {
            let _ = reply.send(Err(stopped()));
        }
        Op::Attach { reply, .. } | Op::Metadata { reply, .. } | Op::Flush { reply } => {
            let _ = reply.send(Err(stopped()));
        }
    }
}
