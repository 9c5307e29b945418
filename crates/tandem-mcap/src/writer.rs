//! Writing recordings: [`RecorderOptions`], [`Recorder`], [`Topic`].

use std::{
    borrow::Cow,
    collections::BTreeMap,
    fs::File,
    io::{BufWriter, Seek, Write},
    marker::PhantomData,
    path::{Path, PathBuf},
    sync::atomic::{AtomicU64, Ordering},
};

use mcap::records::{MessageHeader, Metadata};
use schemars::JsonSchema;
use serde::Serialize;

use crate::file_writer::{FileWriter, Op, Reply};
use crate::stream::{Assembler, Stream};
use crate::writer_thread::WriterThread;
use crate::{Result, error::RecordingError as E};

/// Default chunk interval: 250 ms of session time.
pub const DEFAULT_CHUNK_INTERVAL_NS: u64 = 250_000_000;
/// Largest chunk interval accepted: 1 s of session time.
pub const MAX_CHUNK_INTERVAL_NS: u64 = 1_000_000_000;
/// Default MCAP profile written to the header.
pub const DEFAULT_PROFILE: &str = "tandem";
/// Upper bound on the uncompressed size of one chunk; a chunk is also closed when it grows past
/// this, whatever the session time (this only makes chunks smaller, never weakens the
/// crash-safety contract).
pub const MAX_CHUNK_BYTES: u64 = 4 * 1024 * 1024;

/// The library string written to the MCAP header. It names `tandem-recording`, the crate that
/// wrote this layer before it was split out (the recordings' header bytes stay the same; the
/// version is the workspace's, shared by both crates).
pub fn library_identifier() -> String {
    format!(
        "tandem-recording/{} ({})",
        env!("CARGO_PKG_VERSION"),
        mcap::LIBRARY_IDENTIFIER
    )
}

/// Chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Compression {
    /// Zstandard (the default).
    Zstd,
    /// LZ4 frame.
    Lz4,
}

impl From<Compression> for mcap::Compression {
    fn from(c: Compression) -> Self {
        match c {
            Compression::Zstd => mcap::Compression::Zstd,
            Compression::Lz4 => mcap::Compression::Lz4,
        }
    }
}

/// Options for a [`Recorder`], builder style.
///
/// ```
/// use tandem_mcap::{Compression, RecorderOptions};
/// let opts = RecorderOptions::new()
///     .chunk_interval_ns(100_000_000)
///     .compression(Some(Compression::Lz4))
///     .profile("tandem");
/// # let _ = opts;
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecorderOptions {
    chunk_interval_ns: u64,
    compression: Option<Compression>,
    profile: String,
    writer_thread: bool,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        Self {
            chunk_interval_ns: DEFAULT_CHUNK_INTERVAL_NS,
            compression: Some(Compression::Zstd),
            profile: DEFAULT_PROFILE.to_string(),
            writer_thread: true,
        }
    }
}

impl RecorderOptions {
    /// Defaults: 250 ms chunk interval, zstd, profile `"tandem"`, writer thread on.
    pub fn new() -> Self {
        Self::default()
    }

    /// Close (and flush) the open chunk once the session time since its first message reaches
    /// `ns`. Must be in `1..=1_000_000_000` (checked when the recorder is created).
    pub fn chunk_interval_ns(mut self, ns: u64) -> Self {
        self.chunk_interval_ns = ns;
        self
    }

    /// Chunk compression, `None` for uncompressed chunks.
    pub fn compression(mut self, compression: Option<Compression>) -> Self {
        self.compression = compression;
        self
    }

    /// MCAP header profile (default `"tandem"`).
    pub fn profile(mut self, profile: impl Into<String>) -> Self {
        self.profile = profile.into();
        self
    }

    /// Compress and write on a writer thread (the default), so the recording thread only
    /// serialises; `false` does everything on the caller's thread, so that the file is up to
    /// date when each call returns. The file's bytes are the same either way.
    pub fn writer_thread(mut self, on: bool) -> Self {
        self.writer_thread = on;
        self
    }

    /// Whether compression and writes run on a writer thread.
    pub fn get_writer_thread(&self) -> bool {
        self.writer_thread
    }

    /// The configured chunk interval in ns.
    pub fn get_chunk_interval_ns(&self) -> u64 {
        self.chunk_interval_ns
    }

    /// The configured compression.
    pub fn get_compression(&self) -> Option<Compression> {
        self.compression
    }

    /// The configured profile.
    pub fn get_profile(&self) -> &str {
        &self.profile
    }

    /// Checks the options, returning [`RecordingError::InvalidOptions`](crate::RecordingError::InvalidOptions) if they are not allowed.
    pub fn validate(&self) -> Result<()> {
        if self.chunk_interval_ns == 0 {
            return Err(E::InvalidOptions(
                "chunk_interval_ns must be at least 1 ns".to_string(),
            ));
        }
        if self.chunk_interval_ns > MAX_CHUNK_INTERVAL_NS {
            return Err(E::InvalidOptions(format!(
                "chunk_interval_ns {} exceeds the maximum of {} ns (1 s): a crash could lose more than 1 s of data",
                self.chunk_interval_ns, MAX_CHUNK_INTERVAL_NS
            )));
        }
        Ok(())
    }

    pub(crate) fn mcap_options(&self) -> mcap::WriteOptions {
        mcap::WriteOptions::new()
            .profile(self.profile.clone())
            .library(library_identifier())
            .compression(self.compression.map(Into::into))
            .chunk_size(Some(MAX_CHUNK_BYTES))
            // Buffer each chunk in memory and write it in one go when it closes: the file then
            // never holds a placeholder chunk header, only whole chunks plus at most a torn tail.
            .disable_seeking(true)
            // Synchronous compression: no worker threads, chunk bytes exist when flush returns.
            .compression_threads(0)
    }
}

static NEXT_RECORDER_ID: AtomicU64 = AtomicU64::new(1);

/// A typed handle to a registered topic, returned by [`Recorder::register_topic`].
///
/// It can only be used with the recorder that created it, and only to write values of `T`.
pub struct Topic<T> {
    recorder_id: u64,
    channel_id: u16,
    topic: String,
    schema_name: String,
    _type: PhantomData<fn(&T)>,
}

impl<T> Clone for Topic<T> {
    fn clone(&self) -> Self {
        Self {
            recorder_id: self.recorder_id,
            channel_id: self.channel_id,
            topic: self.topic.clone(),
            schema_name: self.schema_name.clone(),
            _type: PhantomData,
        }
    }
}

impl<T> std::fmt::Debug for Topic<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Topic")
            .field("topic", &self.topic)
            .field("schema_name", &self.schema_name)
            .field("channel_id", &self.channel_id)
            .finish()
    }
}

impl<T> Topic<T> {
    /// The topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// The schema name, e.g. `tandem.DevicePose.v1`.
    pub fn schema_name(&self) -> &str {
        &self.schema_name
    }

    /// The MCAP channel id.
    pub fn channel_id(&self) -> u16 {
        self.channel_id
    }
}

/// The message type of a topic registered with an explicit schema
/// ([`Recorder::register_with_schema`]): any serialisable value can be written on it
/// ([`Recorder::write_untyped`]); the caller keeps values and schema in agreement.
#[derive(Debug)]
pub enum Untyped {}

struct Registered {
    channel_id: u16,
    schema_name: String,
    schema_json: Vec<u8>,
}

/// Where the file-owning half of a recorder runs.
enum Backend<W: Write + Seek> {
    /// On the caller's thread.
    Inline(Box<FileWriter<W>>),
    /// On the writer thread.
    Thread(WriterThread<W>),
    /// After `finish`.
    Finished,
}

/// Writes one session recording as MCAP.
///
/// See the [crate docs](crate) for the file layout and the crash-safety contract. Call
/// [`finish`](Self::finish) to close the file and see errors; a recorder dropped without it
/// still writes what its streams hold open, the summary and footer (best effort, errors
/// ignored). By default chunk compression and file writes run on a writer thread
/// ([`RecorderOptions::writer_thread`]): a write serialises the message into a pooled buffer
/// and enqueues it, a stream record is written into the record ring ([`Stream`]); an
/// error the writer thread meets is returned by a later call.
pub struct Recorder<W: Write + Seek> {
    id: u64,
    path: PathBuf,
    options: RecorderOptions,
    backend: Backend<W>,
    topics: BTreeMap<String, Registered>,
    scratch: Vec<u8>,
    messages_written: u64,
    streams: usize,
}

impl Recorder<BufWriter<File>> {
    /// Creates (truncates) the file at `path` and starts a recording in it.
    pub fn create(path: impl AsRef<Path>, options: RecorderOptions) -> Result<Self> {
        let path = path.as_ref();
        options.validate()?;
        let file = File::create(path).map_err(|e| E::io(path, "create", e))?;
        Self::start(
            BufWriter::with_capacity(256 * 1024, file),
            options,
            path.to_path_buf(),
        )
    }
}

impl<W: Write + Seek + Send + 'static> Recorder<W> {
    /// Starts a recording on `writer` (the MCAP magic and header are written immediately).
    pub fn new(writer: W, options: RecorderOptions) -> Result<Self> {
        Self::start(writer, options, PathBuf::from("<writer>"))
    }

    fn start(writer: W, options: RecorderOptions, path: PathBuf) -> Result<Self> {
        options.validate()?;
        let header_err = |source| E::Write {
            path: path.clone(),
            what: "MCAP header".to_string(),
            source,
        };
        let mut writer = options.mcap_options().create(writer).map_err(header_err)?;
        writer.flush().map_err(header_err)?;
        let file = FileWriter::new(path.clone(), options.chunk_interval_ns, writer);
        let backend = if options.writer_thread {
            Backend::Thread(WriterThread::spawn(path.clone(), file)?)
        } else {
            Backend::Inline(Box::new(file))
        };
        Ok(Self {
            id: NEXT_RECORDER_ID.fetch_add(1, Ordering::Relaxed),
            path,
            options,
            backend,
            topics: BTreeMap::new(),
            scratch: Vec::with_capacity(1024),
            messages_written: 0,
            streams: 0,
        })
    }

    /// The options this recorder was created with.
    pub fn options(&self) -> &RecorderOptions {
        &self.options
    }

    /// Number of messages written so far by the `write` calls (not those a stream's
    /// assembler makes).
    pub fn messages_written(&self) -> u64 {
        self.messages_written
    }

    /// The error of a finished recorder.
    fn stopped(&self) -> crate::RecordingError {
        E::WriterStopped {
            path: self.path.clone(),
        }
    }

    /// Runs an op with a reply: inline with `inline`, or on the writer thread as `op`.
    fn call<T>(
        &mut self,
        inline: impl FnOnce(&mut FileWriter<W>) -> Result<T>,
        op: impl FnOnce(Reply<T>) -> Op,
    ) -> Result<T> {
        match &mut self.backend {
            Backend::Inline(file) => inline(file),
            Backend::Thread(thread) => thread.call(op),
            Backend::Finished => Err(self.stopped()),
        }
    }

    /// Registers `topic` with the JSON Schema of `T` under `schema_name`.
    ///
    /// Schema names carry a version chosen by the caller, e.g. `tandem.DevicePose.v1`.
    /// The schema and channel records are flushed to the file at once, so they survive a crash.
    /// Registering the same topic again with the same schema returns an equivalent handle;
    /// with a different schema it is an error.
    pub fn register_topic<T: JsonSchema>(
        &mut self,
        topic: &str,
        schema_name: &str,
    ) -> Result<Topic<T>> {
        self.register_with_schema(topic, schema_name, &schemars::schema_for!(T))
    }

    /// Registers `topic` with the JSON Schema `schema` under `schema_name`, for messages of type
    /// `T` (usually [`Untyped`], when the type is chosen at run time). Same rules as
    /// [`register_topic`](Self::register_topic).
    pub fn register_with_schema<T>(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &schemars::Schema,
    ) -> Result<Topic<T>> {
        let schema_json = serde_json::to_vec(schema).map_err(|source| E::Serialize {
            topic: topic.to_string(),
            schema_name: schema_name.to_string(),
            source,
        })?;
        let channel_id = match self.topics.get(topic) {
            Some(existing)
                if existing.schema_name == schema_name && existing.schema_json == schema_json =>
            {
                existing.channel_id
            }
            Some(existing) => {
                return Err(E::TopicConflict {
                    topic: topic.to_string(),
                    existing: existing.schema_name.clone(),
                    requested: schema_name.to_string(),
                });
            }
            None => self.add_topic(topic, schema_name, schema_json)?,
        };
        Ok(Topic {
            recorder_id: self.id,
            channel_id,
            topic: topic.to_string(),
            schema_name: schema_name.to_string(),
            _type: PhantomData,
        })
    }

    fn add_topic(&mut self, topic: &str, schema_name: &str, schema_json: Vec<u8>) -> Result<u16> {
        let (t, s, j) = (
            topic.to_string(),
            schema_name.to_string(),
            schema_json.clone(),
        );
        let channel_id = self.call(
            |f| f.register(topic, schema_name, &schema_json),
            |reply| Op::Register {
                topic: t,
                schema_name: s,
                schema_json: j,
                reply,
            },
        )?;
        self.topics.insert(
            topic.to_string(),
            Registered {
                channel_id,
                schema_name: schema_name.to_string(),
                schema_json,
            },
        );
        Ok(channel_id)
    }

    /// Closes the open chunk (if any) and flushes the underlying writer, so everything written so
    /// far is in the file (handed to the OS; no `fsync`). With the writer thread, this waits
    /// until the thread has written everything queued before it.
    pub fn flush(&mut self) -> Result<()> {
        self.call(
            |f| f.close_chunk("flush".to_string()),
            |reply| Op::Flush { reply },
        )
    }

    /// Tells the recorder that session time has reached `now_ns` without writing anything.
    ///
    /// Closes and flushes the open chunk if it has been open for at least the chunk interval, so
    /// the crash-safety contract holds even when no message follows. Call it once per tick.
    pub fn advance(&mut self, now_ns: u64) -> Result<()> {
        match &mut self.backend {
            Backend::Inline(file) => file.advance(now_ns),
            Backend::Thread(thread) => thread.send(Op::Advance(now_ns)),
            Backend::Finished => Err(self.stopped()),
        }
    }

    /// Writes `value` on `topic` at session time `log_time_ns` (also used as publish time).
    ///
    /// The MCAP `sequence` field is set to `tick as u32` (wrapping: it is the low 32 bits of the
    /// tick, and wraps after 2^32 ticks, ~49.7 days at 1 kHz). The authoritative tick is the `tick`
    /// field that `T` carries in its JSON payload.
    ///
    /// If the open chunk has spanned at least the chunk interval of session time, it is closed
    /// and flushed first.
    pub fn write<T: Serialize>(
        &mut self,
        topic: &Topic<T>,
        tick: u64,
        log_time_ns: u64,
        value: &T,
    ) -> Result<()> {
        self.write_value(topic, tick, log_time_ns, value)
    }

    /// Writes `value` on a topic registered with an explicit schema, like
    /// [`write`](Self::write).
    pub fn write_untyped<S: Serialize + ?Sized>(
        &mut self,
        topic: &Topic<Untyped>,
        tick: u64,
        log_time_ns: u64,
        value: &S,
    ) -> Result<()> {
        self.write_value(topic, tick, log_time_ns, value)
    }

    /// Writes a payload that is already the JSON of a message of `topic`'s schema (the
    /// caller serialised it, e.g. to hold it back and write it later), like
    /// [`write`](Self::write). The bytes are not checked.
    pub fn write_json_bytes<T>(
        &mut self,
        topic: &Topic<T>,
        tick: u64,
        log_time_ns: u64,
        json: &[u8],
    ) -> Result<()> {
        self.write_with(topic, tick, log_time_ns, |data| {
            data.extend_from_slice(json);
            Ok(())
        })
    }

    /// Adds a stream whose records `assembler` turns into messages, where the file is
    /// written ([`Stream`]). The assembler sees the records in the order of this
    /// recorder's calls, interleaved with its other writes as they were made.
    pub fn add_stream(&mut self, assembler: Box<dyn Assembler>) -> Result<Stream> {
        match &mut self.backend {
            Backend::Inline(file) => file.handle(Op::AddStream(assembler))?,
            Backend::Thread(thread) => thread.send(Op::AddStream(assembler))?,
            Backend::Finished => return Err(self.stopped()),
        }
        self.streams += 1;
        Ok(Stream {
            recorder_id: self.id,
            index: self.streams - 1,
        })
    }

    /// Hands `record` to `stream`'s assembler: on the writer thread, a copy of it travels in
    /// the recorder's ring (no allocation up to [`RING_BYTES`](crate::RING_BYTES)). The
    /// assembler's errors are returned by a later call, as a message's are.
    pub fn record(&mut self, stream: &Stream, record: &[u8]) -> Result<()> {
        let index = self.stream_index(stream)?;
        match &mut self.backend {
            Backend::Inline(file) => file.record(index, record),
            _ => self.record_with(stream, record.len(), |b| b.copy_from_slice(record)),
        }
    }

    /// Hands `stream`'s assembler a record of `len` bytes that `fill` writes (the slice it
    /// gets is `len` long): on the writer thread, straight into the recorder's ring whenever
    /// the record does not wrap around its end, so the record is written once and copied
    /// never. Otherwise as [`record`](Self::record).
    pub fn record_with(
        &mut self,
        stream: &Stream,
        len: usize,
        fill: impl FnOnce(&mut [u8]),
    ) -> Result<()> {
        let index = self.stream_index(stream)?;
        match &mut self.backend {
            Backend::Inline(file) => {
                self.scratch.clear();
                self.scratch.resize(len, 0);
                fill(&mut self.scratch);
                file.record(index, &self.scratch)
            }
            Backend::Thread(thread) => thread.record_with(index, len, fill),
            Backend::Finished => Err(self.stopped()),
        }
    }

    /// Makes `stream`'s assembler write what it holds open, before anything written after
    /// this call. [`finish`](Self::finish) flushes every stream.
    pub fn flush_stream(&mut self, stream: &Stream) -> Result<()> {
        let index = self.stream_index(stream)?;
        match &mut self.backend {
            Backend::Inline(file) => file.handle(Op::FlushStream(index)),
            Backend::Thread(thread) => thread.send(Op::FlushStream(index)),
            Backend::Finished => Err(self.stopped()),
        }
    }

    fn stream_index(&self, stream: &Stream) -> Result<usize> {
        if stream.recorder_id != self.id {
            return Err(E::NoStream {
                path: self.path.clone(),
                index: stream.index,
            });
        }
        Ok(stream.index)
    }

    /// The header of a message on `topic` (which must be this recorder's).
    fn header<T>(&self, topic: &Topic<T>, tick: u64, log_time_ns: u64) -> Result<MessageHeader> {
        if topic.recorder_id != self.id {
            return Err(E::ForeignHandle {
                topic: topic.topic.clone(),
            });
        }
        Ok(MessageHeader {
            channel_id: topic.channel_id,
            sequence: tick as u32,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        })
    }

    fn write_value<T, S: Serialize + ?Sized>(
        &mut self,
        topic: &Topic<T>,
        tick: u64,
        log_time_ns: u64,
        value: &S,
    ) -> Result<()> {
        self.write_with(topic, tick, log_time_ns, |data| {
            serde_json::to_writer(data, value).map_err(|source| E::Serialize {
                topic: topic.topic.clone(),
                schema_name: topic.schema_name.clone(),
                source,
            })
        })
    }

    /// Writes one message whose payload `fill` puts into a pooled buffer.
    fn write_with<T>(
        &mut self,
        topic: &Topic<T>,
        tick: u64,
        log_time_ns: u64,
        fill: impl FnOnce(&mut Vec<u8>) -> Result<()>,
    ) -> Result<()> {
        let header = self.header(topic, tick, log_time_ns)?;
        let mut data = match &self.backend {
            Backend::Thread(thread) => thread.buffer(),
            _ => std::mem::take(&mut self.scratch),
        };
        data.clear(); // the inline scratch holds the previous message
        fill(&mut data)?;
        match &mut self.backend {
            Backend::Inline(file) => {
                let r = file.message(&header, &data);
                self.scratch = data;
                r?;
            }
            Backend::Thread(thread) => thread.send(Op::Message { header, data })?,
            Backend::Finished => return Err(self.stopped()),
        }
        self.messages_written += 1;
        Ok(())
    }

    /// Stores a file (scene, config, ...) as an MCAP attachment at session time `log_time_ns`.
    ///
    /// Closes the open chunk and flushes, so the attachment is in the file when this returns.
    pub fn attach(
        &mut self,
        name: &str,
        media_type: &str,
        bytes: &[u8],
        log_time_ns: u64,
    ) -> Result<()> {
        self.call(
            |f| {
                f.attach(&attachment(
                    name,
                    media_type,
                    Cow::Borrowed(bytes),
                    log_time_ns,
                ))
            },
            |reply| Op::Attach {
                attachment: attachment(name, media_type, Cow::Owned(bytes.to_vec()), log_time_ns),
                reply,
            },
        )
    }

    /// Writes a metadata record named `name`. Closes the open chunk and flushes.
    pub fn metadata(&mut self, name: &str, metadata: BTreeMap<String, String>) -> Result<()> {
        let metadata = Metadata {
            name: name.to_string(),
            metadata,
        };
        let m = metadata.clone();
        self.call(|f| f.metadata(&m), |reply| Op::Metadata { metadata, reply })
    }

    /// Closes the last chunk, writes the summary section (indexes, statistics) and footer,
    /// flushes, and returns the underlying writer.
    pub fn finish(mut self) -> Result<W> {
        match std::mem::replace(&mut self.backend, Backend::Finished) {
            Backend::Inline(file) => file.finish(),
            Backend::Thread(thread) => thread.finish(),
            Backend::Finished => Err(self.stopped()),
        }
    }
}

impl<W: Write + Seek> Drop for Recorder<W> {
    /// An inline recorder dropped without [`finish`](Self::finish) writes what its streams
    /// hold open (the MCAP writer then writes the summary when it drops); the writer thread
    /// does the same when its queue closes.
    fn drop(&mut self) {
        if let Backend::Inline(file) = &mut self.backend {
            let _ = file.flush_streams();
        }
    }
}

/// An attachment record logged and created at `log_time_ns`.
fn attachment<'a>(
    name: &str,
    media_type: &str,
    data: Cow<'a, [u8]>,
    log_time_ns: u64,
) -> mcap::Attachment<'a> {
    mcap::Attachment {
        log_time: log_time_ns,
        create_time: log_time_ns,
        name: name.to_string(),
        media_type: media_type.to_string(),
        data,
    }
}
