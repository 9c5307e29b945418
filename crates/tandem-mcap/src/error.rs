//! The crate's single error type.

use std::path::PathBuf;

/// Every error this crate returns.
///
/// Messages carry the values needed to act on them: the file, the byte offset, the topic.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// An I/O operation on a file failed.
    #[error("{path}: {action} failed: {source}")]
    Io {
        /// The file involved (`<writer>` for a caller-supplied writer).
        path: PathBuf,
        /// What was being done, e.g. "open", "read", "write".
        action: &'static str,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },

    /// The file is MCAP but not a Tandem session recording of a schema version this build
    /// reads.
    #[error("{path}: {detail}")]
    Schema {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the versions involved.
        detail: String,
    },

    /// A stream's [`crate::Assembler`] could not make a message of its records.
    #[error("encoding a message for topic {topic} at {log_time_ns} ns failed: {detail}")]
    Encode {
        /// The topic.
        topic: String,
        /// Its log time.
        log_time_ns: u64,
        /// What the encoder says.
        detail: String,
    },

    /// A record or flush named a stream the file does not have.
    #[error("{path}: no stream {index} in this recorder")]
    NoStream {
        /// The file.
        path: PathBuf,
        /// The stream's index.
        index: usize,
    },

    /// The recorder can write no more: it was finished, or its writer thread stopped (it
    /// panicked, or an error it met was already returned).
    #[error("{path}: the recorder's writer has stopped; nothing more can be written")]
    WriterStopped {
        /// The file (`<writer>` for a caller-supplied writer).
        path: PathBuf,
    },

    /// [`RecorderOptions`](crate::RecorderOptions) hold a value that is not allowed.
    #[error("invalid recorder options: {0}")]
    InvalidOptions(String),

    /// The MCAP writer failed while writing `what`.
    #[error("{path}: writing {what} failed: {source}")]
    Write {
        /// The file (`<writer>` for a caller-supplied writer).
        path: PathBuf,
        /// What was being written, e.g. "message on topic /pose".
        what: String,
        /// The underlying MCAP error.
        #[source]
        source: mcap::McapError,
    },

    /// A message could not be serialized to JSON.
    #[error("serializing a message for topic {topic} (schema {schema_name}) failed: {source}")]
    Serialize {
        /// The topic.
        topic: String,
        /// The schema name.
        schema_name: String,
        /// The underlying error.
        #[source]
        source: serde_json::Error,
    },

    /// A topic was registered twice with different schemas.
    #[error(
        "topic {topic} is already registered with schema {existing}; cannot register it again with schema {requested}"
    )]
    TopicConflict {
        /// The topic.
        topic: String,
        /// The schema name it was first registered with.
        existing: String,
        /// The schema name of the conflicting registration.
        requested: String,
    },

    /// A [`Topic`](crate::Topic) handle was used with a recorder that did not create it.
    #[error("topic handle for {topic} belongs to a different recorder")]
    ForeignHandle {
        /// The topic of the handle.
        topic: String,
    },

    /// The file is not an MCAP file at all (empty, or wrong magic bytes).
    #[error("{path}: not an MCAP file: {reason}")]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// Why, e.g. "file is empty" or "starts with the PNG signature".
        reason: String,
    },

    /// The file is an MCAP file but is damaged (truncated, corrupted, or never closed).
    /// [`crate::recover`] salvages what can be read; the message says so without naming a
    /// command, which is the caller's to add.
    #[error(
        "{path}: damaged at byte offset {offset}: {what} ({messages_before} messages read before the damage, last log time {last}); \
         everything readable can be salvaged into a valid file",
        last = fmt_time(*.last_log_time_ns)
    )]
    Damaged {
        /// The file.
        path: PathBuf,
        /// Byte offset of the record where the damage was found.
        offset: u64,
        /// What is wrong.
        what: Damage,
        /// How many messages were read successfully before the damage.
        messages_before: u64,
        /// Log time (session ns) of the last message read before the damage.
        last_log_time_ns: Option<u64>,
    },

    /// A message payload could not be decoded into the requested type.
    #[error(
        "decoding message on topic {topic} (schema {schema_name}, log time {log_time_ns} ns) failed: {source}"
    )]
    Decode {
        /// The topic.
        topic: String,
        /// The schema name.
        schema_name: String,
        /// The message's log time.
        log_time_ns: u64,
        /// The underlying error.
        #[source]
        source: serde_json::Error,
    },
}

/// What is wrong at the damaged place of a recording ([`RecordingError::Damaged`]).
#[derive(Debug, thiserror::Error)]
pub enum Damage {
    /// The file is shorter than the MCAP magic.
    #[error("file is only {file_len} bytes: the MCAP magic itself is cut off")]
    MagicCut {
        /// File length, bytes.
        file_len: u64,
    },
    /// The file ends without a footer: the recorder did not close it.
    #[error(
        "file ends at byte {file_len} without a footer: the recording was not closed cleanly (process killed?)"
    )]
    NoFooter {
        /// File length, bytes.
        file_len: u64,
    },
    /// The file ends right after the footer.
    #[error(
        "file ends at byte {file_len} right after the footer: the closing MCAP magic is missing"
    )]
    NoClosingMagic {
        /// File length, bytes.
        file_len: u64,
    },
    /// The file ends inside a record header.
    #[error("file ends inside the header of a {record} record ({present} of 9 bytes present)")]
    HeaderCut {
        /// The record type.
        record: &'static str,
        /// Header bytes present.
        present: usize,
    },
    /// A record is longer than what is left of the file.
    #[error(
        "{record} record (opcode {opcode:#04x}) claims {claims} bytes but only {available} bytes remain: file truncated (or length field corrupted)"
    )]
    RecordCut {
        /// The record type.
        record: &'static str,
        /// Its opcode.
        opcode: u8,
        /// The length it claims.
        claims: u64,
        /// The bytes left.
        available: u64,
    },
    /// A record claims to be longer than the whole file.
    #[error(
        "{record} record (opcode {opcode:#04x}) claims a length of {len} bytes, more than the whole file ({file_len} bytes): corrupted length field"
    )]
    RecordTooLarge {
        /// The record type.
        record: &'static str,
        /// Its opcode.
        opcode: u8,
        /// The length it claims.
        len: u64,
        /// File length, bytes.
        file_len: u64,
    },
    /// The bytes after the footer are not the closing magic.
    #[error("bytes after the footer are not the closing MCAP magic (corrupted end of file)")]
    BadClosingMagic,
    /// Bytes follow the closing magic.
    #[error("unexpected bytes after the closing MCAP magic (file is {file_len} bytes)")]
    BytesAfterEnd {
        /// File length, bytes.
        file_len: u64,
    },
    /// The data section's CRC does not match.
    #[error(
        "data section CRC mismatch (stored {saved:08X}, computed {calculated:08X}): bytes before this offset are corrupted"
    )]
    DataCrc {
        /// Stored CRC.
        saved: u32,
        /// Computed CRC.
        calculated: u32,
    },
    /// The summary section's CRC does not match.
    #[error(
        "summary section CRC mismatch (stored {saved:08X}, computed {calculated:08X}): the summary/index is corrupted"
    )]
    SummaryCrc {
        /// Stored CRC.
        saved: u32,
        /// Computed CRC.
        calculated: u32,
    },
    /// The MCAP parser refused a record.
    #[error("invalid record: {0}")]
    Invalid(#[source] Box<mcap::McapError>),
    /// A record of a known type does not parse.
    #[error("invalid {record} record: {source}")]
    Malformed {
        /// The record type.
        record: &'static str,
        /// What the parser says.
        #[source]
        source: Box<mcap::McapError>,
    },
    /// Reading the file failed.
    #[error("I/O error while reading: {0}")]
    Io(#[source] std::io::Error),
    /// A schema record has the reserved id 0.
    #[error("schema record {name} at offset {offset} has the invalid id 0")]
    SchemaIdZero {
        /// Schema name.
        name: String,
        /// Byte offset.
        offset: u64,
    },
    /// A channel names a schema that was never defined.
    #[error("channel {topic} (id {channel}) references unknown schema id {schema}")]
    UnknownSchema {
        /// The channel's topic.
        topic: String,
        /// Channel id.
        channel: u16,
        /// Schema id.
        schema: u16,
    },
    /// A message names a channel that was never defined.
    #[error("message at log time {log_time_ns} ns references unknown channel id {channel}")]
    UnknownChannel {
        /// The message's log time.
        log_time_ns: u64,
        /// Channel id.
        channel: u16,
    },
    /// A chunk does not decode (its CRC, its compression or one of its records).
    #[error("damaged chunk: {0}")]
    Chunk(Box<Damage>),
    /// A chunk's records do not decode.
    #[error("{0}")]
    Records(#[source] Box<mcap::McapError>),
    /// The summary statistics disagree with the data section.
    #[error("summary statistics record {recorded} messages but the data section holds {found}")]
    StatisticsMismatch {
        /// Messages the statistics count.
        recorded: u64,
        /// Messages read.
        found: u64,
    },
    /// The summary section or an index is inconsistent with the file.
    #[error("{0}")]
    Summary(String),
}

fn fmt_time(t: Option<u64>) -> String {
    match t {
        Some(t) => format!("{t} ns"),
        None => "none".to_string(),
    }
}

impl RecordingError {
    /// Shorthand for an [`RecordingError::Io`].
    pub(crate) fn io(
        path: impl Into<PathBuf>,
        action: &'static str,
        source: std::io::Error,
    ) -> Self {
        Self::Io {
            path: path.into(),
            action,
            source,
        }
    }

    /// True if this error reports a damaged (but MCAP) file.
    pub fn is_damage(&self) -> bool {
        matches!(self, Self::Damaged { .. })
    }
}

/// Result alias for this crate.
pub type Result<T, E = RecordingError> = std::result::Result<T, E>;
