//! Salvaging damaged recordings: [`recover`].

use std::{
    collections::HashMap,
    fs::File,
    io::{BufWriter, Read, Seek, SeekFrom, Write},
    path::Path,
};

use mcap::records::{MessageHeader, Metadata, op};
use serde::Serialize;

use crate::{
    RecorderOptions, RecordingError, Result,
    error::RecordingError as E,
    reader::{ChannelInfo, Item, Mode, RecordingReader},
};

/// What [`recover`] kept.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct RecoverReport {
    /// Messages written to the output.
    pub messages_kept: u64,
    /// Log time of the last message kept.
    pub last_log_time_ns: Option<u64>,
    /// Attachments written to the output.
    pub attachments_kept: u64,
    /// Metadata records written to the output.
    pub metadata_kept: u64,
    /// True if the input was already a cleanly closed file with no damage found.
    pub closed_cleanly_before: bool,
    /// Description of the damage found in the input (`None` if there was none).
    pub damage: Option<String>,
}

/// Reads `input` as far as possible and writes everything readable (schemas, channels, messages,
/// attachments, metadata, in their original order) to `output` as a valid, indexed MCAP.
///
/// Damage handling: a record whose framing is intact but whose content is corrupted (bad chunk
/// CRC, bad attachment CRC, undecodable record) is skipped and reading continues after it; a
/// truncated file or a corrupted length field ends the salvage at that record. Messages of a
/// damaged chunk are dropped as a whole, so the messages kept are exactly those of the intact
/// chunks, in file order.
///
/// Fails with [`RecordingError::NotMcap`] if `input` is not an MCAP file at all.
pub fn recover(input: impl AsRef<Path>, output: impl AsRef<Path>) -> Result<RecoverReport> {
    let input = input.as_ref();
    let output = output.as_ref();
    if let (Ok(a), Ok(b)) = (input.canonicalize(), output.canonicalize())
        && a == b
    {
        return Err(E::InvalidOptions(format!(
            "recover: output {} is the input file; write to a different path",
            output.display()
        )));
    }
    let mode = Mode {
        keep_attachment_data: true,
        salvage: true,
    };
    let (mut reader, mut damages) = match RecordingReader::open_with(input, mode) {
        Ok(r) => (Some(r), Vec::new()),
        // The magic itself is cut off: nothing to salvage, but still write a valid empty file.
        Err(e @ E::Damaged { .. }) => (None, vec![e.to_string()]),
        Err(e) => return Err(e),
    };

    let profile = reader
        .as_mut()
        .map(peek_profile)
        .transpose()?
        .flatten()
        .unwrap_or_else(|| crate::writer::DEFAULT_PROFILE.to_string());
    let opts = RecorderOptions::new().profile(profile).mcap_options();
    let file = File::create(output).map_err(|e| E::io(output, "create", e))?;
    let werr = |what: String| {
        let path = output.to_path_buf();
        move |source| E::Write { path, what, source }
    };
    let mut w = opts
        .create(BufWriter::new(file))
        .map_err(werr("MCAP header".into()))?;

    let mut report = RecoverReport {
        messages_kept: 0,
        last_log_time_ns: None,
        attachments_kept: 0,
        metadata_kept: 0,
        closed_cleanly_before: false,
        damage: None,
    };
    let mut channel_map: HashMap<u16, u16> = HashMap::new();
    let mut schema_map: HashMap<u16, u16> = HashMap::new();

    if let Some(reader) = reader.as_mut() {
        while let Some(item) = reader.next_item() {
            match item {
                Ok(Item::Message(m)) => {
                    let out_id = match channel_map.get(&m.channel_id) {
                        Some(id) => *id,
                        None => {
                            let Some(ch) =
                                reader.channels().into_iter().find(|c| c.id == m.channel_id)
                            else {
                                continue;
                            };
                            let id = add_channel(&mut w, &ch, &mut schema_map, output)?;
                            channel_map.insert(m.channel_id, id);
                            id
                        }
                    };
                    w.write_to_known_channel(
                        &MessageHeader {
                            channel_id: out_id,
                            sequence: m.sequence,
                            log_time: m.log_time_ns,
                            publish_time: m.publish_time_ns,
                        },
                        &m.data,
                    )
                    .map_err(werr(format!("message on topic {}", m.topic)))?;
                    report.messages_kept += 1;
                    report.last_log_time_ns = Some(m.log_time_ns);
                }
                Ok(Item::Attachment(a)) => {
                    w.attach(&mcap::Attachment {
                        log_time: a.log_time_ns,
                        create_time: a.create_time_ns,
                        name: a.name.clone(),
                        media_type: a.media_type.clone(),
                        data: std::borrow::Cow::Borrowed(&a.data),
                    })
                    .map_err(werr(format!("attachment {}", a.name)))?;
                    report.attachments_kept += 1;
                }
                Ok(Item::Metadata(md)) => {
                    w.write_metadata(&Metadata {
                        name: md.name.clone(),
                        metadata: md.metadata,
                    })
                    .map_err(werr(format!("metadata {}", md.name)))?;
                    report.metadata_kept += 1;
                }
                Err(e) => {
                    damages.push(damage_text(&e));
                    break;
                }
            }
        }
        damages.splice(0..0, reader.take_damages());
        // Channels defined but never used still belong in the output.
        for ch in reader.channels() {
            if let std::collections::hash_map::Entry::Vacant(v) = channel_map.entry(ch.id) {
                let id = add_channel(&mut w, &ch, &mut schema_map, output)?;
                v.insert(id);
            }
        }
        report.closed_cleanly_before =
            damages.is_empty() && reader.saw_data_end() && has_footer(input);
        if damages.is_empty() && !report.closed_cleanly_before {
            damages.push("file has no valid footer: it was not closed cleanly".to_string());
        }
    }

    w.finish().map_err(werr("summary and footer".into()))?;
    let mut inner = w.into_inner();
    inner.flush().map_err(|e| E::io(output, "flush", e))?;
    inner
        .get_ref()
        .sync_all()
        .map_err(|e| E::io(output, "sync", e))?;
    if !damages.is_empty() {
        report.damage = Some(damages.join("; "));
    }
    Ok(report)
}

fn damage_text(e: &RecordingError) -> String {
    match e {
        E::Damaged { offset, what, .. } => format!("byte offset {offset}: {what}"),
        other => other.to_string(),
    }
}

/// Reads the header record (the first record after the magic) to carry the profile over.
fn peek_profile(reader: &mut RecordingReader) -> Result<Option<String>> {
    let mut f = File::open(reader.path()).map_err(|e| E::io(reader.path(), "open", e))?;
    let mut head = [0u8; 9];
    if f.seek(SeekFrom::Start(mcap::MAGIC.len() as u64)).is_err()
        || crate::reader::read_fully(&mut f, &mut head).unwrap_or(0) < 9
        || head[0] != op::HEADER
    {
        return Ok(None);
    }
    let mut l = [0u8; 8];
    l.copy_from_slice(&head[1..]);
    let len = u64::from_le_bytes(l);
    if len > 64 * 1024 || len > reader.file_len() {
        return Ok(None);
    }
    let mut body = vec![0u8; len as usize];
    if f.read_exact(&mut body).is_err() {
        return Ok(None);
    }
    Ok(match mcap::parse_record(op::HEADER, &body) {
        Ok(mcap::records::Record::Header(h)) => Some(h.profile),
        _ => None,
    })
}

/// Structural check for a footer record and closing magic at the end of the file.
pub(crate) fn has_footer(path: &Path) -> bool {
    const TAIL: u64 = 9 + 20 + 8;
    let Ok(mut f) = File::open(path) else {
        return false;
    };
    let Ok(len) = f.metadata().map(|m| m.len()) else {
        return false;
    };
    if len < mcap::MAGIC.len() as u64 + TAIL || f.seek(SeekFrom::End(-(TAIL as i64))).is_err() {
        return false;
    }
    let mut tail = [0u8; TAIL as usize];
    if f.read_exact(&mut tail).is_err() {
        return false;
    }
    tail[0] == op::FOOTER && tail[1..9] == 20u64.to_le_bytes() && &tail[29..] == mcap::MAGIC
}

fn add_channel<W: Write + Seek>(
    w: &mut mcap::Writer<W>,
    ch: &ChannelInfo,
    schema_map: &mut HashMap<u16, u16>,
    output: &Path,
) -> Result<u16> {
    let werr = |what: String| {
        let path = output.to_path_buf();
        move |source| E::Write { path, what, source }
    };
    let schema_id = if ch.schema_id == 0 {
        0
    } else if let Some(id) = schema_map.get(&ch.schema_id) {
        *id
    } else {
        let id = w
            .add_schema(&ch.schema_name, &ch.schema_encoding, &ch.schema)
            .map_err(werr(format!("schema {}", ch.schema_name)))?;
        schema_map.insert(ch.schema_id, id);
        id
    };
    w.add_channel(schema_id, &ch.topic, &ch.message_encoding, &ch.metadata)
        .map_err(werr(format!("channel {}", ch.topic)))
}
