//! Summaries of recordings, like `ros2 bag info`: [`info`], [`RecordingInfo`].

use std::{collections::BTreeMap, fmt, path::Path};

use serde::Serialize;

use crate::{
    Result,
    reader::{Mode, RecordingReader},
};

/// Per-topic statistics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TopicInfo {
    /// Topic name.
    pub topic: String,
    /// Schema name, e.g. `tandem.DevicePose.v1`.
    pub schema_name: String,
    /// Message encoding (`json`).
    pub message_encoding: String,
    /// Number of messages.
    pub message_count: u64,
    /// Log time of the first message (session ns).
    pub first_ns: Option<u64>,
    /// Log time of the last message (session ns).
    pub last_ns: Option<u64>,
    /// Mean message rate in Hz: `(count - 1) / (last - first)`, `None` with fewer than two
    /// messages or zero time span.
    pub rate_hz: Option<f64>,
}

/// One attachment, without its data.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct AttachmentInfo {
    /// Attachment name.
    pub name: String,
    /// Media type.
    pub media_type: String,
    /// Size in bytes.
    pub size: u64,
    /// Session time in ns.
    pub log_time_ns: u64,
}

/// One metadata record.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct MetadataInfo {
    /// Record name.
    pub name: String,
    /// Key/value pairs.
    pub metadata: BTreeMap<String, String>,
}

/// What [`info`] reports about a recording. Serializable (for `--json`) and printable.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordingInfo {
    /// The file.
    pub path: String,
    /// File size in bytes.
    pub file_size: u64,
    /// MCAP header profile.
    pub profile: String,
    /// MCAP header library.
    pub library: String,
    /// True if the file has a valid footer and summary section.
    pub closed_cleanly: bool,
    /// Total number of messages.
    pub message_count: u64,
    /// Number of chunks (from the summary statistics, if present).
    pub chunk_count: Option<u32>,
    /// Earliest message log time (session ns).
    pub start_ns: Option<u64>,
    /// Latest message log time (session ns).
    pub end_ns: Option<u64>,
    /// `end - start` in ns (0 without messages).
    pub duration_ns: u64,
    /// Topics, sorted by name.
    pub topics: Vec<TopicInfo>,
    /// Attachments, sorted by name then log time.
    pub attachments: Vec<AttachmentInfo>,
    /// Metadata records, sorted by name (stable: same-name records keep file order).
    pub metadata: Vec<MetadataInfo>,
}

#[derive(Default)]
struct Acc {
    count: u64,
    first: Option<u64>,
    last: Option<u64>,
}

/// Reads the whole recording (streaming, constant memory), validating every chunk and CRC, and
/// summarizes it.
///
/// A damaged or not cleanly closed file is an error ([`crate::RecordingError::Damaged`]) that
/// says what is damaged and where, and that the readable part can be salvaged
/// ([`crate::recover`]).
pub fn info(path: impl AsRef<Path>) -> Result<RecordingInfo> {
    let path = path.as_ref();
    let mut reader = RecordingReader::open_with(
        path,
        Mode {
            keep_attachment_data: false,
            salvage: false,
        },
    )?;
    let mut per_channel: BTreeMap<u16, Acc> = BTreeMap::new();
    let mut start: Option<u64> = None;
    let mut end: Option<u64> = None;
    let mut total = 0u64;
    for m in reader.by_ref() {
        let m = m?;
        total += 1;
        let t = m.log_time_ns;
        start = Some(start.map_or(t, |s| s.min(t)));
        end = Some(end.map_or(t, |e| e.max(t)));
        let acc = per_channel.entry(m.channel_id).or_default();
        acc.count += 1;
        acc.first = Some(acc.first.map_or(t, |s| s.min(t)));
        acc.last = Some(acc.last.map_or(t, |e| e.max(t)));
    }
    let mut topics: Vec<TopicInfo> = reader
        .channels()
        .into_iter()
        .map(|ch| {
            let acc = per_channel.remove(&ch.id).unwrap_or_default();
            let rate_hz = match (acc.first, acc.last) {
                (Some(f), Some(l)) if acc.count >= 2 && l > f => {
                    Some((acc.count - 1) as f64 / ((l - f) as f64 * 1e-9))
                }
                _ => None,
            };
            TopicInfo {
                topic: ch.topic.to_string(),
                schema_name: ch.schema_name.to_string(),
                message_encoding: ch.message_encoding.clone(),
                message_count: acc.count,
                first_ns: acc.first,
                last_ns: acc.last,
                rate_hz,
            }
        })
        .collect();
    topics.sort_by(|a, b| {
        a.topic
            .cmp(&b.topic)
            .then(a.schema_name.cmp(&b.schema_name))
    });
    let mut attachments: Vec<AttachmentInfo> = reader
        .attachments()
        .iter()
        .map(|a| AttachmentInfo {
            name: a.name.clone(),
            media_type: a.media_type.clone(),
            size: a.size,
            log_time_ns: a.log_time_ns,
        })
        .collect();
    attachments.sort_by(|a, b| a.name.cmp(&b.name).then(a.log_time_ns.cmp(&b.log_time_ns)));
    let mut metadata: Vec<MetadataInfo> = reader
        .metadata()
        .iter()
        .map(|m| MetadataInfo {
            name: m.name.clone(),
            metadata: m.metadata.clone(),
        })
        .collect();
    metadata.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(RecordingInfo {
        path: path.display().to_string(),
        file_size: reader.file_len(),
        profile: reader.profile().unwrap_or_default().to_string(),
        library: reader.library().unwrap_or_default().to_string(),
        closed_cleanly: reader.closed_cleanly() && reader.has_summary(),
        message_count: total,
        chunk_count: reader.statistics().map(|s| s.chunk_count),
        start_ns: start,
        end_ns: end,
        duration_ns: match (start, end) {
            (Some(s), Some(e)) => e - s,
            _ => 0,
        },
        topics,
        attachments,
        metadata,
    })
}

fn secs(ns: u64) -> String {
    format!("{}.{:09} s", ns / 1_000_000_000, ns % 1_000_000_000)
}

fn bytes(n: u64) -> String {
    if n < 1024 {
        format!("{n} B")
    } else if n < 1024 * 1024 {
        format!("{:.1} KiB", n as f64 / 1024.0)
    } else if n < 1024 * 1024 * 1024 {
        format!("{:.1} MiB", n as f64 / (1024.0 * 1024.0))
    } else {
        format!("{:.2} GiB", n as f64 / (1024.0 * 1024.0 * 1024.0))
    }
}

impl fmt::Display for RecordingInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "File:           {} ({})",
            self.path,
            bytes(self.file_size)
        )?;
        writeln!(f, "Profile:        {}", self.profile)?;
        writeln!(f, "Library:        {}", self.library)?;
        writeln!(
            f,
            "Closed cleanly: {}",
            if self.closed_cleanly {
                "yes (footer + summary)"
            } else {
                "no"
            }
        )?;
        writeln!(
            f,
            "Duration:       {} (session time)",
            secs(self.duration_ns)
        )?;
        match (self.start_ns, self.end_ns) {
            (Some(s), Some(e)) => {
                writeln!(f, "Start:          {} ({s} ns)", secs(s))?;
                writeln!(f, "End:            {} ({e} ns)", secs(e))?;
            }
            _ => writeln!(f, "Start/End:      (no messages)")?,
        }
        writeln!(f, "Messages:       {}", self.message_count)?;
        if let Some(c) = self.chunk_count {
            writeln!(f, "Chunks:         {c}")?;
        }
        writeln!(f, "Topics:         {}", self.topics.len())?;
        if !self.topics.is_empty() {
            let tw = self
                .topics
                .iter()
                .map(|t| t.topic.len())
                .max()
                .unwrap_or(0)
                .max(5);
            let sw = self
                .topics
                .iter()
                .map(|t| t.schema_name.len())
                .max()
                .unwrap_or(0)
                .max(6);
            writeln!(
                f,
                "  {:<tw$}  {:<sw$}  {:>10}  {:>10}",
                "TOPIC", "SCHEMA", "MESSAGES", "RATE (Hz)"
            )?;
            for t in &self.topics {
                let rate = t
                    .rate_hz
                    .map_or_else(|| "-".to_string(), |r| format!("{r:.2}"));
                writeln!(
                    f,
                    "  {:<tw$}  {:<sw$}  {:>10}  {:>10}",
                    t.topic, t.schema_name, t.message_count, rate
                )?;
            }
        }
        writeln!(f, "Attachments:    {}", self.attachments.len())?;
        for a in &self.attachments {
            writeln!(
                f,
                "  {}  [{}]  {}  at {}",
                a.name,
                a.media_type,
                bytes(a.size),
                secs(a.log_time_ns)
            )?;
        }
        writeln!(f, "Metadata:       {}", self.metadata.len())?;
        for m in &self.metadata {
            let kv: Vec<String> = m.metadata.iter().map(|(k, v)| format!("{k}={v}")).collect();
            writeln!(f, "  {}: {}", m.name, kv.join(", "))?;
        }
        Ok(())
    }
}
