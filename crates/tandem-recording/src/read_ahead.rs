//! Reading a session on a thread of its own: [`ReadAhead`] takes a [`SessionReader`] and
//! decompresses and decodes its ticks while the caller works on the ones before (a replay
//! runs the stack, a conversion logs to Rerun). On two cores a whole-process replay spends
//! about half its time reading (issue 17), so the two halves overlap.
//!
//! The ticks come out exactly as [`SessionReader::next_tick`] gives them, in order, the
//! error of a damaged tail after every tick before it; only the timing of the reading
//! changes. Memory is bounded: at most [`READ_AHEAD_BATCHES`] batches of [`READ_AHEAD_BATCH_TICKS`] ticks wait to
//! be used, as many handed back wait to be refilled, and the reader keeps at most
//! [`crate::REUSED_TICKS`] more for its next blocks.

use crate::session::{RecordedTick, SessionReader};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use tandem_mcap::RecordingError;

/// Ticks sent to the caller at once.
pub const READ_AHEAD_BATCH_TICKS: usize = 256;

/// Batches read ahead at most.
pub const READ_AHEAD_BATCHES: usize = 4;

type Batch<T> = Result<Vec<T>, RecordingError>;

/// The ticks of a [`SessionReader`], read ahead on a thread, each made into a `T` there
/// ([`ReadAhead::with`]; by default the [`RecordedTick`] itself, boxed).
///
/// Ticks handed back once used ([`ReadAhead::give_back`]) go back to the reading thread:
/// the next ticks are decoded into their buffers ([`SessionReader::recycle`]) and their
/// batch's storage is reused, so that neither thread allocates or frees per tick.
pub struct ReadAhead<T: Send + 'static = Box<RecordedTick>> {
    rx: Receiver<Batch<T>>,
    batch: std::vec::IntoIter<T>,
    /// Used ticks, sent back to the reading thread a batch at a time.
    spent: Vec<T>,
    spent_tx: Option<SyncSender<Vec<T>>>,
    /// The reader thread (joined on drop, after the channel is closed).
    thread: Option<std::thread::JoinHandle<()>>,
    done: bool,
}

impl ReadAhead<Box<RecordedTick>> {
    /// Starts reading `reader`'s ticks on a new thread. Each comes boxed, so that handing it
    /// from batch to caller and back moves a pointer, not the tick.
    pub fn new(reader: SessionReader) -> Self {
        Self::with(reader, |t, slot| std::mem::replace(&mut **slot, t))
    }
}

impl<T: Send + Default + 'static> ReadAhead<T> {
    /// Starts reading `reader`'s ticks on a new thread, where `prepare` makes each into a `T`
    /// (work on a tick that does not need the caller's state, moved off its thread). It fills
    /// a `T` handed back earlier when there is one, so that its buffers are reused, or a new
    /// one, and returns a tick it no longer needs (the one it was given, or one it held),
    /// whose buffers the reader decodes the next ticks into.
    pub fn with(
        reader: SessionReader,
        prepare: impl FnMut(RecordedTick, &mut T) -> RecordedTick + Send + 'static,
    ) -> Self {
        let (tx, rx) = sync_channel(READ_AHEAD_BATCHES);
        let (spent_tx, spent_rx) = sync_channel(READ_AHEAD_BATCHES);
        let path = reader.path().to_path_buf();
        let thread = std::thread::Builder::new()
            .name("tandem-read-ahead".into())
            .spawn(move || read(reader, prepare, &tx, &spent_rx));
        let mut ahead = ReadAhead {
            rx,
            batch: Vec::new().into_iter(),
            spent: Vec::new(),
            spent_tx: Some(spent_tx),
            thread: None,
            done: false,
        };
        match thread {
            Ok(t) => ahead.thread = Some(t),
            // No thread to be had (the reader went with the closure): the first read says so.
            Err(source) => {
                let (tx, rx) = sync_channel(1);
                let _ = tx.send(Err(RecordingError::Io {
                    path,
                    action: "start the read-ahead thread",
                    source,
                }));
                ahead.rx = rx;
            }
        }
        ahead
    }

    /// The next tick, `None` at the end: [`SessionReader::next_tick`]'s sequence.
    pub fn next_tick(&mut self) -> Result<Option<T>, RecordingError> {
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

    /// Hands back a tick the caller is done with, to be reused (or dropped) on the reading
    /// thread. Optional: a tick simply dropped is freed on the caller's thread.
    pub fn give_back(&mut self, t: T) {
        if self.spent.capacity() == 0 {
            self.spent.reserve_exact(READ_AHEAD_BATCH_TICKS);
        }
        self.spent.push(t);
        if self.spent.len() < READ_AHEAD_BATCH_TICKS {
            return;
        }
        let full = std::mem::take(&mut self.spent);
        if let Some(tx) = &self.spent_tx {
            match tx.try_send(full) {
                // The reading thread is behind on frees, or gone: free here.
                Err(TrySendError::Full(_)) => {}
                Err(TrySendError::Disconnected(_)) => self.spent_tx = None,
                Ok(()) => {}
            }
        }
    }
}

impl<T: Send + 'static> Drop for ReadAhead<T> {
    fn drop(&mut self) {
        // Closing the channels stops the thread at its next send.
        self.spent_tx = None;
        let (_, rx) = sync_channel(0);
        drop(std::mem::replace(&mut self.rx, rx));
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Values handed back, to be filled again, and the batches' storage.
struct Pool<T> {
    free: Vec<T>,
    batches: Vec<Vec<T>>,
}

impl<T: Default> Pool<T> {
    /// A value to fill: one handed back if any (taking the next returned batch when the pool
    /// is empty), else a new one.
    fn value(&mut self, spent: &Receiver<Vec<T>>) -> T {
        if self.free.is_empty()
            && let Ok(mut used) = spent.try_recv()
        {
            self.free.append(&mut used);
            self.batches.push(used);
        }
        self.free.pop().unwrap_or_default()
    }

    /// Empty storage for the next batch.
    fn batch(&mut self) -> Vec<T> {
        self.batches
            .pop()
            .unwrap_or_else(|| Vec::with_capacity(READ_AHEAD_BATCH_TICKS))
    }
}

/// The reader thread: batches of ticks until the end, an error, or a closed channel.
fn read<T: Default>(
    mut reader: SessionReader,
    mut prepare: impl FnMut(RecordedTick, &mut T) -> RecordedTick,
    tx: &SyncSender<Batch<T>>,
    spent: &Receiver<Vec<T>>,
) {
    let mut pool = Pool {
        free: Vec::new(),
        batches: Vec::new(),
    };
    let mut batch = pool.batch();
    loop {
        match reader.next_tick() {
            Ok(Some(t)) => {
                let mut value = pool.value(spent);
                let used = prepare(t, &mut value);
                reader.recycle(used);
                batch.push(value);
                if batch.len() == READ_AHEAD_BATCH_TICKS {
                    let full = std::mem::replace(&mut batch, pool.batch());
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
