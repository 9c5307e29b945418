//! Streams: records handed over raw and assembled into messages where the file is written
//! ([`Stream`]).

use crate::Result;

/// Size of a recorder's record ring, bytes: about 14 s of a 1 kHz session's ticks (584 bytes
/// each in environment 1), what a stalled disk can hold up before the recording thread waits
/// (as it waits on a full queue). Its pages are touched when the recorder starts (a few
/// milliseconds).
pub const RING_BYTES: usize = 8 << 20;

/// Where an [`Assembler`] writes its messages: the file, in order, with the recorder's chunk
/// rules (the crash-safety contract of the [crate docs](crate)).
pub trait MessageSink {
    /// Writes one message on the channel `channel_id` ([`crate::Topic::channel_id`]) with MCAP
    /// sequence `tick as u32` and log (and publish) time `log_time_ns`.
    fn write(&mut self, channel_id: u16, tick: u64, log_time_ns: u64, data: &[u8]) -> Result<()>;
}

/// Turns the records of a stream into messages, where the file is written.
pub trait Assembler: Send {
    /// Takes the next record of the stream, writing to `sink` what it completes.
    fn push(&mut self, record: &[u8], sink: &mut dyn MessageSink) -> Result<()>;

    /// Writes whatever is still open ([`crate::Recorder::flush_stream`], and before the
    /// file's summary).
    fn flush(&mut self, sink: &mut dyn MessageSink) -> Result<()>;
}

/// A stream of one [`crate::Recorder`] ([`crate::Recorder::add_stream`]).
///
/// Streams: records that the recording thread hands over as they are, and that an
/// [`Assembler`] turns into messages where the file is written (on the writer thread when
/// there is one).
///
/// With a writer thread, a record is written into a ring of [`RING_BYTES`] (a wait-free
/// single-producer ring, `rtrb`), allocated and written over when the recorder starts; each
/// command of the writer thread's queue says how much of the ring came before it, so records
/// keep their place among the recorder's other writes. Handing a record over is writing it
/// and one atomic store (with [`crate::Recorder::record_with`] the record is made in the ring
/// itself): no allocation, no lock, no queue command, no page fault. A record
/// longer than the ring travels in a command, in a `Vec`. The assembler
/// keeps whatever state its messages need (an open block of ticks, say) and decides when to
/// write them.
#[derive(Debug)]
pub struct Stream {
    pub(crate) recorder_id: u64,
    pub(crate) index: usize,
}
