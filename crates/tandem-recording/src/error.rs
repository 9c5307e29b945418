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
    #[error(
        "{path}: damaged at byte offset {offset}: {what} ({messages_before} messages read before the damage, last log time {last}); \
         to salvage everything readable run `tandem recover {in_path} OUT.mcap`",
        last = fmt_time(*.last_log_time_ns),
        in_path = .path.display()
    )]
    Damaged {
        /// The file.
        path: PathBuf,
        /// Byte offset of the record where the damage was found.
        offset: u64,
        /// What is wrong.
        what: String,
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
