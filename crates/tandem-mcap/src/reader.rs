//! Streaming reader: [`RecordingReader`], [`RawMessage`], attachments and metadata.

use std::{
    collections::{BTreeMap, HashMap, VecDeque},
    fs::File,
    io::{Read, Seek, SeekFrom},
    path::{Path, PathBuf},
    sync::Arc,
};

use mcap::{
    parse_record,
    records::{self, Record, op},
    sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions},
};
use serde::{Deserialize, de::DeserializeOwned};

use crate::{
    RecordingError, Result,
    error::{Damage, RecordingError as E},
};

/// Upper bound on a chunk's uncompressed size accepted by the reader. A corrupted size field
/// larger than this is reported as damage instead of attempting a huge allocation.
pub const MAX_CHUNK_UNCOMPRESSED_BYTES: usize = 256 * 1024 * 1024;

const READ_BLOCK: usize = 64 * 1024;
const OPCODE_LEN_SIZE: u64 = 9;

/// A schema/channel pair as found in the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// MCAP channel id.
    pub id: u16,
    /// Topic name.
    pub topic: Arc<str>,
    /// Message encoding (`json` for Tandem files).
    pub message_encoding: String,
    /// Channel metadata.
    pub metadata: BTreeMap<String, String>,
    /// MCAP schema id (0 = no schema).
    pub schema_id: u16,
    /// Schema name, e.g. `tandem.DevicePose.v1` (empty if no schema).
    pub schema_name: Arc<str>,
    /// Schema encoding (`jsonschema` for Tandem files).
    pub schema_encoding: String,
    /// Schema bytes (the JSON Schema document for Tandem files).
    pub schema: Arc<[u8]>,
}

/// One message read from a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawMessage {
    /// Topic name.
    pub topic: Arc<str>,
    /// Schema name, e.g. `tandem.DevicePose.v1`.
    pub schema_name: Arc<str>,
    /// MCAP channel id.
    pub channel_id: u16,
    /// MCAP `sequence`: the low 32 bits of the tick (wrapping). See [`RawMessage::tick`].
    pub sequence: u32,
    /// Session time in ns.
    pub log_time_ns: u64,
    /// Publish time in ns (equal to `log_time_ns` in Tandem files).
    pub publish_time_ns: u64,
    /// Byte offset of the top-level record (chunk or message) holding this message.
    pub offset: u64,
    /// The payload (JSON for Tandem files).
    pub data: Vec<u8>,
}

#[derive(Deserialize)]
struct TickOnly {
    tick: u64,
}

impl RawMessage {
    /// Decodes the JSON payload into `T`.
    pub fn decode<T: DeserializeOwned>(&self) -> Result<T> {
        serde_json::from_slice(&self.data).map_err(|source| E::Decode {
            topic: self.topic.to_string(),
            schema_name: self.schema_name.to_string(),
            log_time_ns: self.log_time_ns,
            source,
        })
    }

    /// The full 64-bit tick, read from the payload's `"tick"` field (the authoritative value;
    /// `sequence` only holds its low 32 bits). `None` if the payload has no such field.
    ///
    /// Tandem messages start with it (`{"tick":N,`), which is read without parsing the rest of
    /// the payload (a replay asks this of every message); any other payload is parsed.
    pub fn tick(&self) -> Option<u64> {
        leading_tick(&self.data).or_else(|| {
            serde_json::from_slice::<TickOnly>(&self.data)
                .ok()
                .map(|t| t.tick)
        })
    }
}

/// The tick of a payload that starts with `{"tick":N,` or `{"tick":N}` (N a JSON integer
/// that fits a `u64`), without looking further.
fn leading_tick(data: &[u8]) -> Option<u64> {
    let rest = data.strip_prefix(br#"{"tick":"#)?;
    let digits = rest.iter().take_while(|b| b.is_ascii_digit()).count();
    let leading_zero = digits > 1 && rest[0] == b'0';
    if digits == 0 || leading_zero || !matches!(rest.get(digits), Some(b',' | b'}')) {
        return None;
    }
    std::str::from_utf8(&rest[..digits]).ok()?.parse().ok()
}

/// An attachment read from a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AttachmentRecord {
    /// Attachment name.
    pub name: String,
    /// Media type, e.g. `application/json`.
    pub media_type: String,
    /// Session time in ns.
    pub log_time_ns: u64,
    /// Create time in ns (equal to `log_time_ns` in Tandem files).
    pub create_time_ns: u64,
    /// Size of the attachment data in bytes.
    pub size: u64,
    /// Byte offset of the attachment record.
    pub offset: u64,
    /// The data (empty when the reader was asked not to keep attachment data).
    pub data: Vec<u8>,
}

/// A metadata record read from a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetadataRecord {
    /// Record name.
    pub name: String,
    /// Key/value pairs.
    pub metadata: BTreeMap<String, String>,
    /// Byte offset of the metadata record.
    pub offset: u64,
}

/// What the streaming pass yields internally, in file order.
#[derive(Debug)]
pub(crate) enum Item {
    Message(RawMessage),
    Attachment(AttachmentRecord),
    Metadata(MetadataRecord),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Reading,
    Done,
    Failed,
}

/// How the streaming pass reacts to damage.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Mode {
    /// Keep attachment bytes in memory.
    pub keep_attachment_data: bool,
    /// Skip records whose content is damaged but whose framing is intact (recover); stop
    /// reading at DataEnd; don't validate whole-section CRCs.
    pub salvage: bool,
}

/// Streams the messages of a recording in file order, with memory bounded by the largest chunk
/// (not the file length).
///
/// Iterating yields `Result<RawMessage>`; after the first `Err` the iterator ends. Attachments,
/// metadata and channels are collected as they stream by and are available from
/// [`attachments`](Self::attachments), [`metadata`](Self::metadata) and
/// [`channels`](Self::channels) (complete once iteration has ended). A file that was not closed
/// cleanly (no footer) yields all its complete messages and then a
/// [`RecordingError::Damaged`] error.
pub struct RecordingReader {
    path: PathBuf,
    file: File,
    file_len: u64,
    fed: u64,
    lin: LinearReader,
    st: State,
}

struct State {
    mode: Mode,
    pos: u64,
    schemas: HashMap<u16, (Arc<str>, String, Arc<[u8]>)>,
    channels: HashMap<u16, Arc<ChannelInfo>>,
    pending: VecDeque<Item>,
    attachments: Vec<AttachmentRecord>,
    metadata: Vec<MetadataRecord>,
    header: Option<records::Header>,
    statistics: Option<records::Statistics>,
    messages_read: u64,
    last_log_time_ns: Option<u64>,
    phase: Phase,
    saw_data_end: bool,
    saw_footer: bool,
    has_summary: bool,
    damages: Vec<String>,
    dropped_unknown_channel: u64,
}

pub(crate) fn opcode_name(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "Header",
        op::FOOTER => "Footer",
        op::SCHEMA => "Schema",
        op::CHANNEL => "Channel",
        op::MESSAGE => "Message",
        op::CHUNK => "Chunk",
        op::MESSAGE_INDEX => "MessageIndex",
        op::CHUNK_INDEX => "ChunkIndex",
        op::ATTACHMENT => "Attachment",
        op::ATTACHMENT_INDEX => "AttachmentIndex",
        op::STATISTICS => "Statistics",
        op::METADATA => "Metadata",
        op::METADATA_INDEX => "MetadataIndex",
        op::SUMMARY_OFFSET => "SummaryOffset",
        op::DATA_END => "DataEnd",
        0x80..=0xff => "private",
        _ => "unknown",
    }
}

fn describe_foreign(head: &[u8]) -> String {
    let hex: Vec<String> = head.iter().take(8).map(|b| format!("{b:02X}")).collect();
    let kind = if head.starts_with(b"\x89PNG\r\n\x1a\n") {
        " (this is a PNG image)"
    } else if head.starts_with(b"\x89MCAP") {
        " (MCAP magic with an unsupported version byte)"
    } else if head.starts_with(b"PK\x03\x04") {
        " (this is a ZIP archive)"
    } else if head.starts_with(b"\x1f\x8b") {
        " (this is gzip data)"
    } else if head.starts_with(b"#ROSBAG") {
        " (this is a ROS 1 bag)"
    } else if head.starts_with(b"SQLite format 3") {
        " (this is an SQLite database, e.g. a ROS 2 .db3 bag)"
    } else if head.first().is_some_and(|b| *b == b'{' || *b == b'[') {
        " (looks like JSON text)"
    } else {
        ""
    };
    format!(
        "does not start with the MCAP magic 89 4D 43 41 50 30 0D 0A; first bytes are {}{kind}",
        hex.join(" ")
    )
}

impl RecordingReader {
    /// Opens `path` for streaming. Fails at once with [`RecordingError::NotMcap`] if the file is
    /// empty or does not start with the MCAP magic.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        Self::open_with(
            path.as_ref(),
            Mode {
                keep_attachment_data: true,
                salvage: false,
            },
        )
    }

    pub(crate) fn open_with(path: &Path, mode: Mode) -> Result<Self> {
        let mut file = File::open(path).map_err(|e| E::io(path, "open", e))?;
        let file_len = file.metadata().map_err(|e| E::io(path, "stat", e))?.len();
        if file_len == 0 {
            return Err(E::NotMcap {
                path: path.to_path_buf(),
                reason: "file is empty (0 bytes)".to_string(),
            });
        }
        let mut head = [0u8; 16];
        let n = read_fully(&mut file, &mut head).map_err(|e| E::io(path, "read", e))?;
        let head = &head[..n];
        if head.len() < mcap::MAGIC.len() {
            if mcap::MAGIC.starts_with(head) {
                return Err(E::Damaged {
                    path: path.to_path_buf(),
                    offset: 0,
                    what: Damage::MagicCut { file_len },
                    messages_before: 0,
                    last_log_time_ns: None,
                });
            }
            return Err(E::NotMcap {
                path: path.to_path_buf(),
                reason: format!("file is only {file_len} bytes; {}", describe_foreign(head)),
            });
        }
        if &head[..mcap::MAGIC.len()] != mcap::MAGIC {
            return Err(E::NotMcap {
                path: path.to_path_buf(),
                reason: describe_foreign(head),
            });
        }
        // The linear reader re-reads the magic: the data-section CRC covers it.
        file.seek(SeekFrom::Start(0))
            .map_err(|e| E::io(path, "seek", e))?;
        let limit = usize::try_from(file_len).unwrap_or(usize::MAX);
        let opts = LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_check_finishes_after_end_magic(true)
            .with_validate_data_section_crc(!mode.salvage)
            .with_validate_summary_section_crc(!mode.salvage)
            .with_record_length_limit(limit);
        Ok(Self {
            path: path.to_path_buf(),
            file,
            file_len,
            fed: 0,
            lin: LinearReader::new_with_options(opts),
            st: State {
                mode,
                pos: mcap::MAGIC.len() as u64,
                schemas: HashMap::new(),
                channels: HashMap::new(),
                pending: VecDeque::new(),
                attachments: Vec::new(),
                metadata: Vec::new(),
                header: None,
                statistics: None,
                messages_read: 0,
                last_log_time_ns: None,
                phase: Phase::Reading,
                saw_data_end: false,
                saw_footer: false,
                has_summary: false,
                damages: Vec::new(),
                dropped_unknown_channel: 0,
            },
        })
    }

    /// The file being read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Size of the file in bytes (when opened).
    pub fn file_len(&self) -> u64 {
        self.file_len
    }

    /// The header's profile (`None` until the header record was read).
    pub fn profile(&self) -> Option<&str> {
        self.st.header.as_ref().map(|h| h.profile.as_str())
    }

    /// The header's library string (`None` until the header record was read).
    pub fn library(&self) -> Option<&str> {
        self.st.header.as_ref().map(|h| h.library.as_str())
    }

    /// Attachments seen so far, in file order.
    pub fn attachments(&self) -> &[AttachmentRecord] {
        &self.st.attachments
    }

    /// Metadata records seen so far, in file order.
    pub fn metadata(&self) -> &[MetadataRecord] {
        &self.st.metadata
    }

    /// Channels seen so far, sorted by topic.
    pub fn channels(&self) -> Vec<Arc<ChannelInfo>> {
        let mut v: Vec<_> = self.st.channels.values().cloned().collect();
        v.sort_by(|a, b| a.topic.cmp(&b.topic).then(a.id.cmp(&b.id)));
        v
    }

    /// Messages yielded so far.
    pub fn messages_read(&self) -> u64 {
        self.st.messages_read
    }

    /// Log time of the last message yielded.
    pub fn last_log_time_ns(&self) -> Option<u64> {
        self.st.last_log_time_ns
    }

    /// True once iteration has ended without error (footer and end magic reached and valid).
    pub fn closed_cleanly(&self) -> bool {
        self.st.phase == Phase::Done && self.st.saw_footer
    }

    /// True if the footer points at a summary section (only meaningful after a clean end).
    pub fn has_summary(&self) -> bool {
        self.st.has_summary
    }

    /// The summary's Statistics record, if one was read.
    pub(crate) fn statistics(&self) -> Option<&records::Statistics> {
        self.st.statistics.as_ref()
    }

    pub(crate) fn saw_data_end(&self) -> bool {
        self.st.saw_data_end
    }

    /// Damage skipped in salvage mode, in file order.
    pub(crate) fn take_damages(&mut self) -> Vec<String> {
        let mut d = std::mem::take(&mut self.st.damages);
        if self.st.dropped_unknown_channel > 0 {
            d.push(format!(
                "{} messages referenced a channel whose definition was lost, dropped",
                self.st.dropped_unknown_channel
            ));
        }
        d
    }

    /// Reads (and discards) the remaining messages, e.g. to collect all attachments and
    /// metadata or to check the file is intact.
    pub fn read_to_end(&mut self) -> Result<()> {
        for m in self.by_ref() {
            m?;
        }
        Ok(())
    }

    fn damage(&self, offset: u64, what: Damage) -> RecordingError {
        E::Damaged {
            path: self.path.clone(),
            offset,
            what,
            messages_before: self.st.messages_read,
            last_log_time_ns: self.st.last_log_time_ns,
        }
    }

    /// Reads the 9-byte record header at `offset` for diagnostics.
    fn peek_record_header(&mut self, offset: u64) -> Option<(u8, u64, usize)> {
        let mut buf = [0u8; 9];
        let ok = self.file.seek(SeekFrom::Start(offset)).is_ok();
        let n = if ok {
            read_fully(&mut self.file, &mut buf).unwrap_or(0)
        } else {
            0
        };
        let _ = self.file.seek(SeekFrom::Start(self.fed));
        if n == 0 {
            return None;
        }
        let len = if n == 9 {
            let mut l = [0u8; 8];
            l.copy_from_slice(&buf[1..9]);
            u64::from_le_bytes(l)
        } else {
            0
        };
        Some((buf[0], len, n))
    }

    fn truncation(&mut self) -> Damage {
        let pos = self.st.pos;
        let file_len = self.file_len;
        match self.peek_record_header(pos) {
            None if self.st.saw_footer => Damage::NoClosingMagic { file_len },
            None => Damage::NoFooter { file_len },
            Some((opcode, _, n)) if n < 9 => Damage::HeaderCut {
                record: opcode_name(opcode),
                present: n,
            },
            Some((opcode, len, _)) => Damage::RecordCut {
                record: opcode_name(opcode),
                opcode,
                claims: len,
                available: file_len.saturating_sub(pos + OPCODE_LEN_SIZE),
            },
        }
    }

    fn describe_mcap_error(&mut self, e: mcap::McapError) -> Damage {
        use mcap::McapError as M;
        match e {
            M::UnexpectedEof => self.truncation(),
            M::RecordTooLarge { opcode, len } => Damage::RecordTooLarge {
                record: opcode_name(opcode),
                opcode,
                len,
                file_len: self.file_len,
            },
            M::BadMagic => Damage::BadClosingMagic,
            M::BytesAfterEndMagic => Damage::BytesAfterEnd {
                file_len: self.file_len,
            },
            M::BadDataCrc { saved, calculated } => Damage::DataCrc { saved, calculated },
            M::BadSummaryCrc { saved, calculated } => Damage::SummaryCrc { saved, calculated },
            other => Damage::Invalid(Box::new(other)),
        }
    }

    /// Feeds the linear reader. Fails if the file is too short.
    fn feed(&mut self, need: usize) -> std::result::Result<(), Damage> {
        let remaining = self.file_len.saturating_sub(self.fed);
        if remaining == 0 {
            self.lin.notify_read(0);
            return Ok(());
        }
        if need as u64 > remaining {
            return Err(self.truncation());
        }
        let want = need
            .max(READ_BLOCK)
            .min(usize::try_from(remaining).unwrap_or(usize::MAX));
        let buf = self.lin.insert(want);
        match read_fully(&mut self.file, buf) {
            Ok(n) => {
                self.lin.notify_read(n);
                self.fed += n as u64;
                Ok(())
            }
            Err(e) => Err(Damage::Io(e)),
        }
    }

    /// Advances by one top-level record. `Ok(false)` at the clean end of the file.
    fn step(&mut self) -> Result<bool> {
        loop {
            let need = match self.lin.next_event() {
                None => return self.at_end().map(|()| false),
                Some(Err(e)) => {
                    let what = self.describe_mcap_error(e);
                    return Err(self.damage(self.st.pos, what));
                }
                Some(Ok(LinearReadEvent::ReadRequest(n))) => n,
                Some(Ok(LinearReadEvent::Record { opcode, data })) => {
                    let offset = self.st.pos;
                    self.st.pos += OPCODE_LEN_SIZE + data.len() as u64;
                    return match self.st.handle(opcode, data, offset) {
                        Ok(()) => Ok(true),
                        Err(what) => {
                            if self.st.mode.salvage {
                                self.st
                                    .damages
                                    .push(format!("byte offset {offset}: {what}"));
                                Ok(true)
                            } else {
                                Err(self.damage(offset, what))
                            }
                        }
                    };
                }
            };
            if let Err(what) = self.feed(need) {
                return Err(self.damage(self.st.pos, what));
            }
        }
    }

    fn at_end(&mut self) -> Result<()> {
        if let Some(stats) = &self.st.statistics
            && stats.message_count != self.st.messages_read
        {
            let what = Damage::StatisticsMismatch {
                recorded: stats.message_count,
                found: self.st.messages_read,
            };
            return Err(self.damage(self.st.pos, what));
        }
        Ok(())
    }

    pub(crate) fn next_item(&mut self) -> Option<Result<Item>> {
        loop {
            if let Some(item) = self.st.pending.pop_front() {
                if let Item::Message(m) = &item {
                    self.st.messages_read += 1;
                    self.st.last_log_time_ns = Some(m.log_time_ns);
                }
                return Some(Ok(item));
            }
            if self.st.phase != Phase::Reading {
                return None;
            }
            if self.st.mode.salvage && self.st.saw_data_end {
                self.st.phase = Phase::Done;
                return None;
            }
            match self.step() {
                Ok(true) => {}
                Ok(false) => self.st.phase = Phase::Done,
                Err(e) => {
                    self.st.phase = Phase::Failed;
                    return Some(Err(e));
                }
            }
        }
    }
}

impl Iterator for RecordingReader {
    type Item = Result<RawMessage>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            match self.next_item()? {
                Ok(Item::Message(m)) => return Some(Ok(m)),
                Ok(Item::Attachment(a)) => self.st.attachments.push(a),
                Ok(Item::Metadata(m)) => self.st.metadata.push(m),
                Err(e) => return Some(Err(e)),
            }
        }
    }
}

/// Checks that an attachment record whose fields before the data parse has room for its data
/// and CRC: mcap 0.26's `parse_record` slices `body[header..len - 4]` before checking, and
/// panics on a record too short for the CRC (found by the `session_reader` fuzzer).
fn attachment_fits(body: &[u8]) -> std::result::Result<(), Damage> {
    let u32_at = |at: usize| -> Option<usize> {
        Some(u32::from_le_bytes(body.get(at..at.checked_add(4)?)?.try_into().ok()?) as usize)
    };
    // log time, create time (8 + 8), name and media type (u32 length + bytes each), data length.
    let name_end = u32_at(16).and_then(|n| 20usize.checked_add(n));
    let media_end = name_end.and_then(|at| at.checked_add(4)?.checked_add(u32_at(at)?));
    let Some(header_len) = media_end.and_then(|at| at.checked_add(8)) else {
        return Ok(()); // too short for its fields: parse_record reports it
    };
    let Some(data_len) = body
        .get(header_len - 8..header_len)
        .and_then(|b| b.try_into().ok())
        .map(u64::from_le_bytes)
    else {
        return Ok(());
    };
    let available = (body.len() - header_len) as u64;
    if data_len.saturating_add(4) > available {
        return Err(Damage::Malformed {
            record: opcode_name(op::ATTACHMENT),
            source: Box::new(mcap::McapError::BadAttachmentLength {
                header: data_len.saturating_add(4),
                available,
            }),
        });
    }
    Ok(())
}

impl State {
    fn handle(&mut self, opcode: u8, data: &[u8], offset: u64) -> std::result::Result<(), Damage> {
        match opcode {
            op::CHUNK => self.handle_chunk(data, offset),
            op::HEADER
            | op::SCHEMA
            | op::CHANNEL
            | op::MESSAGE
            | op::ATTACHMENT
            | op::METADATA
            | op::STATISTICS
            | op::FOOTER
            | op::DATA_END => {
                if opcode == op::ATTACHMENT {
                    attachment_fits(data)?;
                }
                let rec = parse_record(opcode, data).map_err(|e| Damage::Malformed {
                    record: opcode_name(opcode),
                    source: Box::new(e),
                })?;
                match rec {
                    Record::Attachment { header, data, .. } => {
                        let item = AttachmentRecord {
                            name: header.name,
                            media_type: header.media_type,
                            log_time_ns: header.log_time,
                            create_time_ns: header.create_time,
                            size: data.len() as u64,
                            offset,
                            data: if self.mode.keep_attachment_data {
                                data.into_owned()
                            } else {
                                Vec::new()
                            },
                        };
                        self.push(Item::Attachment(item));
                        Ok(())
                    }
                    Record::Metadata(m) => {
                        self.push(Item::Metadata(MetadataRecord {
                            name: m.name,
                            metadata: m.metadata,
                            offset,
                        }));
                        Ok(())
                    }
                    Record::Message { header, data } => {
                        let mut staged = Vec::with_capacity(1);
                        self.message(header, &data, offset, &mut staged)?;
                        self.pending.extend(staged);
                        Ok(())
                    }
                    Record::Header(h) => {
                        if self.header.is_none() {
                            self.header = Some(h);
                        }
                        Ok(())
                    }
                    Record::Statistics(s) => {
                        self.statistics = Some(s);
                        Ok(())
                    }
                    Record::DataEnd(_) => {
                        self.saw_data_end = true;
                        Ok(())
                    }
                    Record::Footer(f) => {
                        self.saw_footer = true;
                        self.has_summary = f.summary_start != 0;
                        Ok(())
                    }
                    other => self.definition(other, offset),
                }
            }
            // Indexes, summary offsets, private and unknown records carry nothing we need.
            _ => Ok(()),
        }
    }

    fn push(&mut self, item: Item) {
        self.pending.push_back(item);
    }

    fn definition(&mut self, rec: Record<'_>, offset: u64) -> std::result::Result<(), Damage> {
        match rec {
            Record::Schema { header, data } => {
                if header.id == 0 {
                    return Err(Damage::SchemaIdZero {
                        name: header.name,
                        offset,
                    });
                }
                self.schemas.entry(header.id).or_insert_with(|| {
                    (
                        Arc::from(header.name.as_str()),
                        header.encoding,
                        Arc::from(data.as_ref()),
                    )
                });
                Ok(())
            }
            Record::Channel(c) => {
                if self.channels.contains_key(&c.id) {
                    return Ok(());
                }
                let (schema_name, schema_encoding, schema) = if c.schema_id == 0 {
                    (Arc::from(""), String::new(), Arc::from(&[][..]))
                } else {
                    match self.schemas.get(&c.schema_id) {
                        Some((n, e, d)) => (n.clone(), e.clone(), d.clone()),
                        None => {
                            return Err(Damage::UnknownSchema {
                                topic: c.topic,
                                channel: c.id,
                                schema: c.schema_id,
                            });
                        }
                    }
                };
                self.channels.insert(
                    c.id,
                    Arc::new(ChannelInfo {
                        id: c.id,
                        topic: Arc::from(c.topic.as_str()),
                        message_encoding: c.message_encoding,
                        metadata: c.metadata,
                        schema_id: c.schema_id,
                        schema_name,
                        schema_encoding,
                        schema,
                    }),
                );
                Ok(())
            }
            _ => Ok(()),
        }
    }

    fn message(
        &mut self,
        header: records::MessageHeader,
        data: &[u8],
        offset: u64,
        staged: &mut Vec<Item>,
    ) -> std::result::Result<(), Damage> {
        let Some(ch) = self.channels.get(&header.channel_id) else {
            if self.mode.salvage {
                self.dropped_unknown_channel += 1;
                return Ok(());
            }
            return Err(Damage::UnknownChannel {
                log_time_ns: header.log_time,
                channel: header.channel_id,
            });
        };
        staged.push(Item::Message(RawMessage {
            topic: ch.topic.clone(),
            schema_name: ch.schema_name.clone(),
            channel_id: header.channel_id,
            sequence: header.sequence,
            log_time_ns: header.log_time,
            publish_time_ns: header.publish_time,
            offset,
            data: data.to_vec(),
        }));
        Ok(())
    }

    /// Decodes one chunk. Its CRC is checked before any record is used, and its messages are
    /// only released if the whole chunk decodes: a damaged chunk contributes nothing.
    fn handle_chunk(&mut self, body: &[u8], offset: u64) -> std::result::Result<(), Damage> {
        let chunk = |d: Damage| Damage::Chunk(Box::new(d));
        uncompressed_records_fit(body).map_err(chunk)?;
        let limit = MAX_CHUNK_UNCOMPRESSED_BYTES.max(body.len() + OPCODE_LEN_SIZE as usize);
        let mut lin = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true)
                .with_prevalidate_chunk_crcs(true)
                .with_record_length_limit(limit),
        );
        let mut fed = false;
        let mut staged = Vec::new();
        loop {
            match lin.next_event() {
                None => break,
                Some(Err(e)) => return Err(chunk(Damage::Records(Box::new(e)))),
                Some(Ok(LinearReadEvent::ReadRequest(_))) => {
                    if fed {
                        lin.notify_read(0);
                    } else {
                        let total = body.len() + OPCODE_LEN_SIZE as usize;
                        let buf = lin.insert(total);
                        buf[0] = op::CHUNK;
                        buf[1..9].copy_from_slice(&(body.len() as u64).to_le_bytes());
                        buf[9..total].copy_from_slice(body);
                        lin.notify_read(total);
                        fed = true;
                    }
                }
                Some(Ok(LinearReadEvent::Record { opcode, data })) => match opcode {
                    op::SCHEMA | op::CHANNEL => {
                        let rec = parse_record(opcode, data).map_err(|e| {
                            chunk(Damage::Malformed {
                                record: opcode_name(opcode),
                                source: Box::new(e),
                            })
                        })?;
                        // Apply definitions as they come: later messages in this chunk use them.
                        // (The chunk CRC was verified before the first record was yielded.)
                        self.definition(rec, offset).map_err(chunk)?;
                    }
                    op::MESSAGE => {
                        let rec = parse_record(opcode, data).map_err(|e| {
                            chunk(Damage::Malformed {
                                record: "Message",
                                source: Box::new(e),
                            })
                        })?;
                        if let Record::Message { header, data } = rec {
                            self.message(header, &data, offset, &mut staged)
                                .map_err(chunk)?;
                        }
                    }
                    _ => {}
                },
            }
        }
        self.pending.extend(staged);
        Ok(())
    }
}

/// Every record of an uncompressed chunk fits in the chunk's records, headers included
/// (`mcap` 0.26's linear reader subtracts a record's length from what is left of the chunk
/// without checking: an overflow panic with overflow checks on, found twice by the
/// `session_reader` fuzzer). Other
/// faults of the chunk are left to the reader, which reports them.
fn uncompressed_records_fit(body: &[u8]) -> std::result::Result<(), Damage> {
    let u64_at = |i: usize| {
        body.get(i..i.checked_add(8)?)
            .and_then(|b| <[u8; 8]>::try_from(b).ok())
            .map(u64::from_le_bytes)
    };
    // Chunk body: start and end times, uncompressed size (u64 each), CRC (u32), compression
    // (u32 length + text), records length (u64), records.
    let compression_len = body
        .get(28..32)
        .and_then(|b| <[u8; 4]>::try_from(b).ok())
        .map(u32::from_le_bytes);
    if compression_len != Some(0) {
        return Ok(());
    }
    let Some(records_len) = u64_at(32) else {
        return Ok(());
    };
    let present = body.get(40..).unwrap_or_default();
    let records = &present[..present
        .len()
        .min(usize::try_from(records_len).unwrap_or(usize::MAX))];
    let mut pos = 0usize;
    while let Some(head) = records.get(pos..pos + OPCODE_LEN_SIZE as usize) {
        let len = u64::from_le_bytes(<[u8; 8]>::try_from(&head[1..]).unwrap_or_default());
        let available = (records.len() - pos - OPCODE_LEN_SIZE as usize) as u64;
        if len > available {
            return Err(Damage::RecordCut {
                record: opcode_name(head[0]),
                opcode: head[0],
                claims: len,
                available,
            });
        }
        pos += OPCODE_LEN_SIZE as usize + len as usize;
    }
    // Fewer bytes left than a record header: the reader would take the header from past the
    // chunk's records and underflow the same way (found by the fuzzer too).
    if let Some(&opcode) = records.get(pos) {
        return Err(Damage::RecordCut {
            record: opcode_name(opcode),
            opcode,
            claims: OPCODE_LEN_SIZE,
            available: (records.len() - pos) as u64,
        });
    }
    Ok(())
}

/// Reads until `buf` is full or EOF; returns the number of bytes read.
pub(crate) fn read_fully(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parsed(data: &[u8]) -> Option<u64> {
        serde_json::from_slice::<TickOnly>(data)
            .ok()
            .map(|t| t.tick)
    }

    #[test]
    fn record_names_read_once_in_messages() {
        // Every message writes "{name} record": a private or unknown opcode must not read
        // "private record record".
        let e = crate::error::Damage::HeaderCut {
            record: opcode_name(0x81),
            present: 3,
        };
        assert_eq!(
            e.to_string(),
            "file ends inside the header of a private record (3 of 9 bytes present)"
        );
        assert_eq!(format!("{} record", opcode_name(0x7f)), "unknown record");
    }

    #[test]
    fn the_leading_tick_is_the_parsed_tick_or_nothing() {
        let cases: [&[u8]; 14] = [
            br#"{"tick":0,"time":0.0}"#,
            br#"{"tick":7}"#,
            br#"{"tick":18446744073709551615,"a":1}"#,
            br#"{"tick":18446744073709551616,"a":1}"#,
            br#"{"tick":012,"a":1}"#,
            br#"{"tick":-1,"a":1}"#,
            br#"{"tick":1.5,"a":1}"#,
            br#"{"tick":1e3,"a":1}"#,
            br#"{"tick": 3,"a":1}"#,
            br#"{"time":0.0,"tick":9}"#,
            br#"{"tick":"4"}"#,
            br#"{"tick":}"#,
            br#"{"tick":42"#,
            br#""#,
        ];
        for data in cases {
            let fast = leading_tick(data);
            // Whenever the fast path answers, the full parse agrees with it.
            if let Some(t) = fast {
                assert_eq!(parsed(data), Some(t), "{}", String::from_utf8_lossy(data));
            }
        }
        assert_eq!(leading_tick(br#"{"tick":7}"#), Some(7));
        assert_eq!(leading_tick(br#"{"tick":012,"a":1}"#), None);
        assert_eq!(leading_tick(br#"{"tick":1.5,"a":1}"#), None);
        assert_eq!(leading_tick(br#"{"tick":18446744073709551616}"#), None);
        assert_eq!(leading_tick(br#"{"tick":42"#), None);
    }
}
