//! The half of a [`Recorder`](crate::Recorder) that owns the file: the MCAP writer, the open
//! chunk and its interval. It runs either inline (on the caller's thread) or on the recorder's
//! writer thread ([`crate::writer_thread`]); both feed it the same [`Command`]s in the same order,
//! so the bytes of the file do not depend on the mode or on thread timing: chunks close on
//! session time (log times), never on wall time.

use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::PathBuf;

use mcap::records::{MessageHeader, Metadata};

use crate::stream::{Assembler, MessageSink};
use crate::{
    MESSAGE_ENCODING, RecordingError, Result, SCHEMA_ENCODING, error::RecordingError as E,
};

/// A reply to a command that the caller waits for.
pub(crate) type Reply<T> = std::sync::mpsc::SyncSender<Result<T>>;

/// What a recorder asks of the file, in the order it asks. Messages and `Advance` are
/// fire-and-forget on the writer thread (their errors are reported on a later call); the
/// others carry their reply.
pub(crate) enum Op {
    /// One serialised message.
    Message {
        /// Its MCAP header.
        header: MessageHeader,
        /// Its JSON bytes (the buffer goes back to the recorder's pool once written).
        data: Vec<u8>,
    },
    /// Add a stream; its index is the number of streams added before it.
    AddStream(Box<dyn Assembler>),
    /// The next record of a stream, too long for the writer thread's ring.
    Record {
        /// Index of the stream.
        stream: usize,
        /// The record.
        bytes: Vec<u8>,
    },
    /// Write what a stream holds open.
    FlushStream(usize),
    /// Session time has reached this log time (ns).
    Advance(u64),
    /// Register a topic; replies with the channel id.
    Register {
        topic: String,
        schema_name: String,
        schema_json: Vec<u8>,
        reply: Reply<u16>,
    },
    /// Write an attachment and flush.
    Attach {
        attachment: mcap::Attachment<'static>,
        reply: Reply<()>,
    },
    /// Write a metadata record and flush.
    Metadata {
        metadata: Metadata,
        reply: Reply<()>,
    },
    /// Close the open chunk and flush.
    Flush { reply: Reply<()> },
}

/// An [`Op`], or the last request: write the summary and footer and hand back the writer.
pub(crate) enum Command<W> {
    /// Anything but the end.
    Op(Op),
    /// The end; replies with the underlying writer.
    Finish { reply: Reply<W> },
}

/// The MCAP writer and the state of its open chunk.
pub(crate) struct FileWriter<W: Write + Seek> {
    path: PathBuf,
    chunk_interval_ns: u64,
    writer: mcap::Writer<W>,
    /// Topic of each channel, for error messages.
    topic_of: BTreeMap<u16, String>,
    /// Log time of the first message in the currently open chunk, if one is open.
    chunk_start_ns: Option<u64>,
    /// The streams' assemblers (`None` while one is running).
    streams: Vec<Option<Box<dyn Assembler>>>,
}

impl<W: Write + Seek> FileWriter<W> {
    /// Wraps an MCAP writer whose header is already written.
    pub(crate) fn new(path: PathBuf, chunk_interval_ns: u64, writer: mcap::Writer<W>) -> Self {
        Self {
            path,
            chunk_interval_ns,
            writer,
            topic_of: BTreeMap::new(),
            chunk_start_ns: None,
            streams: Vec::new(),
        }
    }

    /// The error of a writer that can write no more.
    pub(crate) fn stopped(&self) -> RecordingError {
        E::WriterStopped {
            path: self.path.clone(),
        }
    }

    fn err(&self, what: String) -> impl FnOnce(mcap::McapError) -> RecordingError + use<W> {
        let path = self.path.clone();
        move |source| E::Write { path, what, source }
    }

    /// Carries out one [`Op`], sending its reply if it has one; returns the error of a
    /// fire-and-forget op.
    pub(crate) fn handle(&mut self, op: Op) -> Result<()> {
        match op {
            Op::Message { header, data } => self.message(&header, &data),
            Op::AddStream(assembler) => {
                self.streams.push(Some(assembler));
                Ok(())
            }
            Op::Record { stream, bytes } => self.record(stream, &bytes),
            Op::FlushStream(stream) => self.with_stream(stream, |a, sink| a.flush(sink)),
            Op::Advance(now_ns) => self.advance(now_ns),
            Op::Register {
                topic,
                schema_name,
                schema_json,
                reply,
            } => {
                let _ = reply.send(self.register(&topic, &schema_name, &schema_json));
                Ok(())
            }
            Op::Attach { attachment, reply } => {
                let _ = reply.send(self.attach(&attachment));
                Ok(())
            }
            Op::Metadata { metadata, reply } => {
                let _ = reply.send(self.metadata(&metadata));
                Ok(())
            }
            Op::Flush { reply } => {
                let _ = reply.send(self.close_chunk("flush".to_string()));
                Ok(())
            }
        }
    }

    /// Hands the next record of stream `index` to its assembler.
    pub(crate) fn record(&mut self, index: usize, record: &[u8]) -> Result<()> {
        self.with_stream(index, |a, sink| a.push(record, sink))
    }

    /// Runs `f` on the assembler of stream `index`, with this file as its sink.
    pub(crate) fn with_stream(
        &mut self,
        index: usize,
        f: impl FnOnce(&mut dyn Assembler, &mut dyn MessageSink) -> Result<()>,
    ) -> Result<()> {
        let Some(mut assembler) = self.streams.get_mut(index).and_then(Option::take) else {
            return Err(E::NoStream {
                path: self.path.clone(),
                index,
            });
        };
        let r = f(assembler.as_mut(), self);
        self.streams[index] = Some(assembler);
        r
    }

    /// Writes what every stream holds open, in the order they were added.
    pub(crate) fn flush_streams(&mut self) -> Result<()> {
        (0..self.streams.len()).try_for_each(|i| self.with_stream(i, |a, sink| a.flush(sink)))
    }

    /// Writes one message, closing the open chunk first if it has spanned the interval.
    pub(crate) fn message(&mut self, header: &MessageHeader, data: &[u8]) -> Result<()> {
        self.advance(header.log_time)?;
        if let Err(source) = self.writer.write_to_known_channel(header, data) {
            let topic = self.topic_of.get(&header.channel_id).cloned();
            return Err(E::Write {
                path: self.path.clone(),
                what: format!(
                    "message on topic {} at {} ns",
                    topic.as_deref().unwrap_or("?"),
                    header.log_time
                ),
                source,
            });
        }
        if self.chunk_start_ns.is_none() {
            self.chunk_start_ns = Some(header.log_time);
        }
        Ok(())
    }

    /// Closes and flushes the open chunk if it has been open for at least the interval (or if
    /// session time went backwards, so the contract cannot silently stretch).
    pub(crate) fn advance(&mut self, now_ns: u64) -> Result<()> {
        if let Some(start) = self.chunk_start_ns
            && (now_ns < start || now_ns - start >= self.chunk_interval_ns)
        {
            self.close_chunk(format!("chunk closed at session time {now_ns} ns"))?;
        }
        Ok(())
    }

    /// Adds a schema and a channel, flushed at once.
    pub(crate) fn register(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema_json: &[u8],
    ) -> Result<u16> {
        let err = self.err(format!("schema {schema_name} for topic {topic}"));
        let schema_id = self
            .writer
            .add_schema(schema_name, SCHEMA_ENCODING, schema_json)
            .map_err(err)?;
        let err = self.err(format!("channel for topic {topic}"));
        let channel_id = self
            .writer
            .add_channel(schema_id, topic, MESSAGE_ENCODING, &BTreeMap::new())
            .map_err(err)?;
        self.close_chunk(format!("channel for topic {topic}"))?;
        self.topic_of.insert(channel_id, topic.to_string());
        Ok(channel_id)
    }

    /// Writes an attachment outside chunks and flushes.
    pub(crate) fn attach(&mut self, attachment: &mcap::Attachment<'_>) -> Result<()> {
        let err = self.err(format!("attachment {}", attachment.name));
        self.writer.attach(attachment).map_err(err)?;
        self.close_chunk(format!("attachment {}", attachment.name))
    }

    /// Writes a metadata record outside chunks and flushes.
    pub(crate) fn metadata(&mut self, metadata: &Metadata) -> Result<()> {
        let err = self.err(format!("metadata {}", metadata.name));
        self.writer.write_metadata(metadata).map_err(err)?;
        self.close_chunk(format!("metadata {}", metadata.name))
    }

    /// Closes the open chunk (if any) and flushes the underlying writer.
    pub(crate) fn close_chunk(&mut self, what: String) -> Result<()> {
        let err = self.err(what);
        self.writer.flush().map_err(err)?;
        self.chunk_start_ns = None;
        Ok(())
    }

    /// Writes what the streams hold open, closes the last chunk, writes the summary and
    /// footer, flushes, returns the writer.
    pub(crate) fn finish(mut self) -> Result<W> {
        self.flush_streams()?;
        let Self {
            mut writer, path, ..
        } = self;
        writer.finish().map_err(|source| E::Write {
            path: path.clone(),
            what: "summary and footer".to_string(),
            source,
        })?;
        let mut inner = writer.into_inner();
        inner.flush().map_err(|e| E::io(path, "flush", e))?;
        Ok(inner)
    }
}

impl<W: Write + Seek> MessageSink for FileWriter<W> {
    fn write(&mut self, channel_id: u16, tick: u64, log_time_ns: u64, data: &[u8]) -> Result<()> {
        let header = MessageHeader {
            channel_id,
            sequence: tick as u32,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        self.message(&header, data)
    }
}
