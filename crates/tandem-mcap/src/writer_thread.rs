//! The recorder's writer thread: it owns the [`FileWriter`] (chunk compression, file writes)
//! and takes [`Command`]s from a bounded queue, so the thread that records (the 1 kHz session
//! loop) only serialises messages into pooled buffers and enqueues them, or writes a stream
//! record into the record ring ([`crate::stream`]).
//!
//! The writer thread polls its queue (every [`POLL`] when idle) instead of blocking on it, so a
//! send never has to wake a parked thread: enqueueing is a few atomic operations, no system
//! call. A full queue (the disk stalled for [`QUEUE_LEN`] messages) blocks the sender rather than
//! dropping data. Written buffers go back to the recorder through a pool channel, so a
//! recording in its steady state allocates nothing per message. The record ring is
//! written over once when the thread starts, so a record written into it meets no page fault.

use std::io::{Seek, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use crate::file_writer::{Command, FileWriter, Op, Reply};
use crate::stream::RING_BYTES;
use crate::{RecordingError, Result, error::RecordingError as E};

/// Capacity of the queue to the writer thread, in commands (a 1 kHz session sends about one
/// per tick, its stream record, so this is several seconds of recording; the record ring,
/// [`RING_BYTES`], is usually the first to fill).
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

/// Bytes before each record in the ring: its stream's index and its length (`u32` each,
/// little-endian).
const RECORD_HEADER: usize = 8;

/// A command, and how many ring bytes were written before it was sent: the writer thread
/// hands those records to their streams before it carries the command out, so records and
/// commands keep the order of the recorder's calls.
struct Queued<W> {
    ring_pos: u64,
    command: Command<W>,
}

/// The recorder's end of the writer thread.
pub(crate) struct WriterThread<W> {
    path: PathBuf,
    tx: Option<SyncSender<Queued<W>>>,
    /// Where stream records go ([`crate::stream`]).
    ring: rtrb::Producer<u8>,
    /// Bytes written to `ring` so far.
    ring_pos: u64,
    /// Where a record that wraps around the ring's end is made before it is copied in.
    wrapped: Vec<u8>,
    pool: Receiver<Vec<u8>>,
    failure: Arc<Failure>,
    handle: Option<JoinHandle<()>>,
}

impl<W: Write + Seek + Send + 'static> WriterThread<W> {
    /// Moves `file` to a new thread named `tandem-mcap-writer`.
    pub(crate) fn spawn(path: PathBuf, file: FileWriter<W>) -> Result<Self> {
        let (tx, rx) = sync_channel(QUEUE_LEN);
        let (pool_tx, pool) = sync_channel(QUEUE_LEN);
        let (mut ring, mut consumer) = rtrb::RingBuffer::new(RING_BYTES);
        prefault(&mut ring, &mut consumer);
        let records = Records {
            path: path.clone(),
            ring: consumer,
            consumed: 0,
            scratch: Vec::new(),
        };
        let failure = Arc::new(Failure::default());
        let f = Arc::clone(&failure);
        let handle = std::thread::Builder::new()
            .name("tandem-mcap-writer".to_string())
            .spawn(move || run(file, &rx, records, &pool_tx, &f))
            .map_err(|e| E::io(path.clone(), "start the writer thread", e))?;
        Ok(Self {
            path,
            tx: Some(tx),
            ring,
            ring_pos: 0,
            wrapped: Vec::new(),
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
        let queued = Queued {
            ring_pos: self.ring_pos,
            command: Command::Op(op),
        };
        tx.send(queued).map_err(|_| self.stopped())
    }

    /// Enqueues the next record of stream `stream` in the ring, `len` bytes that `fill`
    /// writes there (into a scratch buffer first when the record wraps around the ring's
    /// end), waiting for room while the writer thread catches up: no queue command, no
    /// allocation. A record longer than the ring is moved in a command instead.
    pub(crate) fn record_with(
        &mut self,
        stream: usize,
        len: usize,
        fill: impl FnOnce(&mut [u8]),
    ) -> Result<()> {
        self.check()?;
        let total = RECORD_HEADER + len;
        let header = match (u32::try_from(stream), u32::try_from(len)) {
            (Ok(index), Ok(len)) if total <= RING_BYTES => record_header(index, len),
            _ => {
                let mut bytes = vec![0; len];
                fill(&mut bytes);
                return self.send(Op::Record { stream, bytes });
            }
        };
        // (An uninitialised chunk, dropped unused, asks for room without writing over it;
        // it sees the reader's progress only when the room it last saw runs out.)
        if self.ring.write_chunk_uninit(total).is_err() {
            self.wait_for_room(total)?;
        }
        let Self { ring, path, .. } = self;
        let mut chunk = ring
            .write_chunk(total)
            .map_err(|_| E::WriterStopped { path: path.clone() })?;
        match chunk.as_mut_slices() {
            (a, _) if a.len() >= total => {
                a[..RECORD_HEADER].copy_from_slice(&header);
                fill(&mut a[RECORD_HEADER..total]);
            }
            (a, b) => {
                self.wrapped.clear();
                self.wrapped.resize(len, 0);
                fill(&mut self.wrapped);
                put(a, b, 0, &header);
                put(a, b, RECORD_HEADER, &self.wrapped);
            }
        }
        chunk.commit_all();
        self.ring_pos += total as u64;
        Ok(())
    }

    /// Sleeps until the ring has `total` free bytes, reporting a failure of the thread.
    fn wait_for_room(&mut self, total: usize) -> Result<()> {
        while self.ring.slots() < total {
            self.check()?;
            if self.ring.is_abandoned() {
                return Err(self.stopped());
            }
            std::thread::sleep(POLL);
        }
        Ok(())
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
        let queued = Queued {
            ring_pos: self.ring_pos,
            command: Command::Finish { reply },
        };
        tx.send(queued).map_err(|_| self.stopped())?;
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

/// The bytes before a record in the ring ([`RECORD_HEADER`]).
fn record_header(index: u32, len: u32) -> [u8; RECORD_HEADER] {
    let mut header = [0u8; RECORD_HEADER];
    header[..4].copy_from_slice(&index.to_le_bytes());
    header[4..].copy_from_slice(&len.to_le_bytes());
    header
}

/// Copies `src` to offset `at` of the two slices `a` then `b` taken as one.
fn put(a: &mut [u8], b: &mut [u8], at: usize, src: &[u8]) {
    if at < a.len() {
        let n = (a.len() - at).min(src.len());
        a[at..at + n].copy_from_slice(&src[..n]);
        b[..src.len() - n].copy_from_slice(&src[n..]);
    } else {
        let at = at - a.len();
        b[at..at + src.len()].copy_from_slice(src);
    }
}

/// Copies the two slices `a` then `b` taken as one into `out`.
fn get<'a>((a, b): (&'a [u8], &[u8]), out: &'a mut Vec<u8>) -> &'a [u8] {
    if b.is_empty() {
        return a;
    }
    out.clear();
    out.extend_from_slice(a);
    out.extend_from_slice(b);
    out
}

/// Writes over the whole ring once, so that its pages are in memory before the first record
/// (the recording thread then never meets a page fault there).
fn prefault(ring: &mut rtrb::Producer<u8>, consumer: &mut rtrb::Consumer<u8>) {
    if let Ok(chunk) = ring.write_chunk(RING_BYTES) {
        chunk.commit_all();
    }
    if let Ok(chunk) = consumer.read_chunk(RING_BYTES) {
        chunk.commit_all();
    }
}

/// The writer thread's end of the record ring.
struct Records {
    /// The recording's file, for errors.
    path: PathBuf,
    ring: rtrb::Consumer<u8>,
    /// Bytes read out of the ring so far.
    consumed: u64,
    /// A record that wraps around the end of the ring, made contiguous.
    scratch: Vec<u8>,
}

impl Records {
    /// Hands the records before ring position `pos` to their streams (or, without a file,
    /// after a failure, drops them).
    fn drain_to<W: Write + Seek>(
        &mut self,
        pos: u64,
        mut file: Option<&mut FileWriter<W>>,
    ) -> Result<()> {
        while self.consumed < pos {
            self.next(file.as_deref_mut())?;
        }
        Ok(())
    }

    /// Hands the records the ring holds now to their streams.
    fn drain<W: Write + Seek>(&mut self, file: Option<&mut FileWriter<W>>) -> Result<()> {
        let pos = self.consumed + self.ring.slots() as u64;
        self.drain_to(pos, file)
    }

    /// Reads the next record (the producer committed it whole) and hands it over.
    fn next<W: Write + Seek>(&mut self, file: Option<&mut FileWriter<W>>) -> Result<()> {
        let stopped = || E::WriterStopped {
            path: self.path.clone(),
        };
        let chunk = self.ring.read_chunk(RECORD_HEADER).map_err(|_| stopped())?;
        let mut header = [0u8; RECORD_HEADER];
        header.copy_from_slice(get(chunk.as_slices(), &mut self.scratch));
        chunk.commit_all();
        let [i0, i1, i2, i3, l0, l1, l2, l3] = header;
        let stream = u32::from_le_bytes([i0, i1, i2, i3]) as usize;
        let len = u32::from_le_bytes([l0, l1, l2, l3]) as usize;
        let chunk = self.ring.read_chunk(len).map_err(|_| stopped())?;
        let r = match file {
            Some(file) => file.record(stream, get(chunk.as_slices(), &mut self.scratch)),
            None => Ok(()),
        };
        chunk.commit_all();
        self.consumed += (RECORD_HEADER + len) as u64;
        r
    }
}

/// The writer thread's loop: records and commands in the order they were made, until
/// `Finish` or a closed queue.
fn run<W: Write + Seek + Send>(
    mut file: FileWriter<W>,
    rx: &Receiver<Queued<W>>,
    mut records: Records,
    pool: &SyncSender<Vec<u8>>,
    failure: &Failure,
) {
    let mut failed = false;
    loop {
        // What the ring holds is looked at before the queue: when the queue is empty, no
        // command was sent before those records (each command follows its records).
        let ready = records.ring.slots() as u64;
        let queued = match rx.try_recv() {
            Ok(queued) => queued,
            Err(TryRecvError::Empty) if ready == 0 => {
                std::thread::sleep(POLL);
                continue;
            }
            Err(TryRecvError::Empty) => {
                let pos = records.consumed + ready;
                let r = records.drain_to(pos, (!failed).then_some(&mut file));
                fail_on(r, &mut failed, failure);
                continue;
            }
            Err(TryRecvError::Disconnected) => {
                if !failed && records.drain(Some(&mut file)).is_ok() {
                    let _ = file.flush_streams();
                }
                return;
            }
        };
        let r = records.drain_to(queued.ring_pos, (!failed).then_some(&mut file));
        fail_on(r, &mut failed, failure);
        match queued.command {
            Command::Op(op) if failed => refuse(op, pool, || file.stopped()),
            Command::Op(op) => fail_on(carry_out(&mut file, op, pool), &mut failed, failure),
            Command::Finish { reply } => {
                let _ = reply.send(if failed {
                    Err(file.stopped())
                } else {
                    file.finish()
                });
                return;
            }
        }
    }
}

/// Keeps the first error of the thread.
fn fail_on(r: Result<()>, failed: &mut bool, failure: &Failure) {
    if let Err(e) = r {
        failure.set(e);
        *failed = true;
    }
}

/// Carries out one op on the file (a message's buffer goes back to the pool).
fn carry_out<W: Write + Seek>(
    file: &mut FileWriter<W>,
    op: Op,
    pool: &SyncSender<Vec<u8>>,
) -> Result<()> {
    match op {
        Op::Message { header, data } => {
            let r = file.message(&header, &data);
            let _ = pool.try_send(data);
            r
        }
        op => file.handle(op),
    }
}

/// After a failure the file is left alone (the MCAP writer's state is unknown): buffers go back
/// to the pool and every reply is an error.
fn refuse(op: Op, pool: &SyncSender<Vec<u8>>, stopped: impl Fn() -> RecordingError) {
    match op {
        Op::Message { data, .. } => {
            let _ = pool.try_send(data);
        }
        Op::Advance(_) | Op::AddStream(_) | Op::Record { .. } | Op::FlushStream(_) => {}
        Op::Register { reply, .. } => {
            let _ = reply.send(Err(stopped()));
        }
        Op::Attach { reply, .. } | Op::Metadata { reply, .. } | Op::Flush { reply } => {
            let _ = reply.send(Err(stopped()));
        }
    }
}
