//! Random access to attachments and metadata through the summary section.

use std::{
    fs::File,
    io::{Seek, SeekFrom},
    path::Path,
};

use mcap::{
    parse_record,
    records::{self, Record, op},
};

use crate::{
    AttachmentRecord, MetadataRecord, RecordingReader, Result,
    error::RecordingError as E,
    reader::{opcode_name, read_fully},
};

/// Footer record (9 + 20 bytes) plus closing magic.
const TAIL_LEN: u64 = 9 + 20 + 8;
/// Refuse summary sections larger than this (a corrupted footer could claim anything).
const MAX_SUMMARY_BYTES: u64 = 256 * 1024 * 1024;
/// Refuse indexed records larger than this.
const MAX_INDEXED_RECORD_BYTES: u64 = 1 << 30;

/// All attachments (with data) and metadata records of a recording, in file order.
///
/// For a cleanly closed file this seeks: it reads the footer, checks the summary CRC, and reads
/// only the records the attachment and metadata indexes point at, whatever the file length.
/// Without a summary (e.g. a file that was never closed) it falls back to a streaming pass over
/// the whole file, which fails with [`RecordingError::Damaged`](crate::RecordingError::Damaged)
/// if the file is damaged.
pub fn read_attachments_and_metadata(
    path: impl AsRef<Path>,
) -> Result<(Vec<AttachmentRecord>, Vec<MetadataRecord>)> {
    let path = path.as_ref();
    if let Some(found) = via_summary(path)? {
        return Ok(found);
    }
    let mut reader = RecordingReader::open(path)?;
    reader.read_to_end()?;
    Ok((reader.attachments().to_vec(), reader.metadata().to_vec()))
}

fn damaged(path: &Path, offset: u64, what: String) -> E {
    E::Damaged {
        path: path.to_path_buf(),
        offset,
        what: crate::error::Damage::Summary(what),
        messages_before: 0,
        last_log_time_ns: None,
    }
}

fn read_at(f: &mut File, path: &Path, offset: u64, len: u64) -> Result<Vec<u8>> {
    f.seek(SeekFrom::Start(offset))
        .map_err(|e| E::io(path, "seek", e))?;
    let mut buf = vec![0u8; len as usize];
    let n = read_fully(f, &mut buf).map_err(|e| E::io(path, "read", e))?;
    if n as u64 != len {
        return Err(damaged(
            path,
            offset,
            format!("index points at {len} bytes but the file ends after {n}"),
        ));
    }
    Ok(buf)
}

/// Splits `buf` (a sequence of records starting at file offset `base`) into records.
fn records_in(
    path: &Path,
    buf: &[u8],
    base: u64,
) -> Result<Vec<(u64, u8, std::ops::Range<usize>)>> {
    let mut out = Vec::new();
    let mut at = 0usize;
    while at < buf.len() {
        if buf.len() - at < 9 {
            return Err(damaged(
                path,
                base + at as u64,
                "summary section ends inside a record header".to_string(),
            ));
        }
        let opcode = buf[at];
        let mut l = [0u8; 8];
        l.copy_from_slice(&buf[at + 1..at + 9]);
        let len = u64::from_le_bytes(l);
        let start = at + 9;
        if len > (buf.len() - start) as u64 {
            return Err(damaged(
                path,
                base + at as u64,
                format!(
                    "summary {} record claims {len} bytes, past the end of the summary section",
                    opcode_name(opcode)
                ),
            ));
        }
        let end = start + len as usize;
        out.push((base + at as u64, opcode, start..end));
        at = end;
    }
    Ok(out)
}

type Found = (Vec<AttachmentRecord>, Vec<MetadataRecord>);

fn via_summary(path: &Path) -> Result<Option<Found>> {
    let mut f = File::open(path).map_err(|e| E::io(path, "open", e))?;
    let len = f.metadata().map_err(|e| E::io(path, "stat", e))?.len();
    if len < mcap::MAGIC.len() as u64 + TAIL_LEN {
        return Ok(None);
    }
    let footer_offset = len - TAIL_LEN;
    let tail = read_at(&mut f, path, footer_offset, TAIL_LEN)?;
    if tail[0] != op::FOOTER || tail[1..9] != 20u64.to_le_bytes() || &tail[29..] != mcap::MAGIC {
        return Ok(None);
    }
    let footer = match parse_record(op::FOOTER, &tail[9..29]) {
        Ok(Record::Footer(footer)) => footer,
        _ => return Ok(None),
    };
    let summary_start = footer.summary_start;
    if summary_start == 0 {
        return Ok(None);
    }
    if summary_start < mcap::MAGIC.len() as u64
        || summary_start > footer_offset
        || footer_offset - summary_start > MAX_SUMMARY_BYTES
    {
        return Err(damaged(
            path,
            footer_offset,
            format!("footer points at summary start {summary_start}, outside the file"),
        ));
    }
    let summary = read_at(&mut f, path, summary_start, footer_offset - summary_start)?;
    if footer.summary_crc != 0 {
        let mut h = crc32fast::Hasher::new();
        h.update(&summary);
        h.update(&tail[..9 + 16]);
        let calculated = h.finalize();
        if calculated != footer.summary_crc {
            return Err(damaged(
                path,
                summary_start,
                format!(
                    "summary section CRC mismatch (stored {:08X}, computed {calculated:08X})",
                    footer.summary_crc
                ),
            ));
        }
    }
    let mut atts = Vec::new();
    let mut metas = Vec::new();
    for (at, opcode, range) in records_in(path, &summary, summary_start)? {
        let body = &summary[range];
        let bad = |e: mcap::McapError| {
            damaged(
                path,
                at,
                format!("invalid {} record: {e}", opcode_name(opcode)),
            )
        };
        match opcode {
            op::ATTACHMENT_INDEX => {
                let Record::AttachmentIndex(idx) = parse_record(opcode, body).map_err(bad)? else {
                    continue;
                };
                let rec = read_indexed(&mut f, path, idx.offset, idx.length, op::ATTACHMENT)?;
                match parse_record(op::ATTACHMENT, &rec) {
                    Ok(Record::Attachment { header, data, .. }) => atts.push(AttachmentRecord {
                        name: header.name,
                        media_type: header.media_type,
                        log_time_ns: header.log_time,
                        create_time_ns: header.create_time,
                        size: data.len() as u64,
                        offset: idx.offset,
                        data: data.into_owned(),
                    }),
                    Ok(_) => {}
                    Err(e) => {
                        return Err(damaged(
                            path,
                            idx.offset,
                            format!("invalid Attachment record {}: {e}", idx.name),
                        ));
                    }
                }
            }
            op::METADATA_INDEX => {
                let Record::MetadataIndex(idx) = parse_record(opcode, body).map_err(bad)? else {
                    continue;
                };
                let rec = read_indexed(&mut f, path, idx.offset, idx.length, op::METADATA)?;
                match parse_record(op::METADATA, &rec) {
                    Ok(Record::Metadata(records::Metadata { name, metadata })) => {
                        metas.push(MetadataRecord {
                            name,
                            metadata,
                            offset: idx.offset,
                        })
                    }
                    Ok(_) => {}
                    Err(e) => {
                        return Err(damaged(
                            path,
                            idx.offset,
                            format!("invalid Metadata record {}: {e}", idx.name),
                        ));
                    }
                }
            }
            _ => {}
        }
    }
    atts.sort_by_key(|a| a.offset);
    metas.sort_by_key(|m| m.offset);
    Ok(Some((atts, metas)))
}

/// Reads the whole record (opcode + length + body) an index points at; returns the body.
fn read_indexed(f: &mut File, path: &Path, offset: u64, length: u64, want: u8) -> Result<Vec<u8>> {
    if !(9..=MAX_INDEXED_RECORD_BYTES).contains(&length) {
        return Err(damaged(
            path,
            offset,
            format!("index gives an implausible record length {length}"),
        ));
    }
    let mut rec = read_at(f, path, offset, length)?;
    let mut l = [0u8; 8];
    l.copy_from_slice(&rec[1..9]);
    if rec[0] != want || u64::from_le_bytes(l) != length - 9 {
        return Err(damaged(
            path,
            offset,
            format!(
                "index points at a {} record, expected {}",
                opcode_name(rec[0]),
                opcode_name(want)
            ),
        ));
    }
    rec.drain(..9);
    Ok(rec)
}
