//! Damaged and foreign files: truncation at many offsets, bit flips, non-MCAP input.
//! None of these may panic; every failure must be a clear error.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use std::path::Path;

use common::*;
use tandem_mcap::{Compression, RecorderOptions, RecordingError, RecordingReader, info, recover};

type Msg = (u64, String, Vec<u8>);

/// Every message readable before the first error, and the error.
fn read_all(path: &Path) -> (Vec<Msg>, Option<RecordingError>) {
    let mut r = match RecordingReader::open(path) {
        Ok(r) => r,
        Err(e) => return (vec![], Some(e)),
    };
    let mut v = vec![];
    for m in r.by_ref() {
        match m {
            Ok(m) => v.push((m.log_time_ns, m.topic.to_string(), m.data)),
            Err(e) => {
                if let RecordingError::Damaged {
                    messages_before,
                    last_log_time_ns,
                    ..
                } = &e
                {
                    assert_eq!(*messages_before, v.len() as u64);
                    assert_eq!(*last_log_time_ns, v.last().map(|m| m.0));
                }
                return (v, Some(e));
            }
        }
    }
    assert!(r.closed_cleanly());
    (v, None)
}

fn source_file(dir: &Path, compression: Option<Compression>) -> (Vec<u8>, Vec<Msg>) {
    let path = dir.join("source.mcap");
    write_session(
        &path,
        800,
        RecorderOptions::new()
            .chunk_interval_ns(20_000_000)
            .compression(compression),
    );
    let (msgs, err) = read_all(&path);
    assert!(err.is_none());
    (std::fs::read(&path).unwrap(), msgs)
}

fn truncation(compression: Option<Compression>, name: &str) {
    let dir = tmp_dir(name);
    let (bytes, all) = source_file(&dir, compression);
    let len = bytes.len();
    // Schemas, channels, the attachment and the metadata all precede the first message's chunk.
    let first_msg_offset = RecordingReader::open(dir.join("source.mcap"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .offset as usize;
    let mut offsets: Vec<usize> = (0..600.min(len)).collect();
    offsets.extend((600..len).step_by(97));
    offsets.extend(len.saturating_sub(300)..=len);
    offsets.sort_unstable();
    offsets.dedup();

    let cut_path = dir.join("cut.mcap");
    let out_path = dir.join("recovered.mcap");
    let mut prev_kept = 0u64;
    for &cut in &offsets {
        std::fs::write(&cut_path, &bytes[..cut]).unwrap();

        // Streaming reader: a prefix of the messages, then a clear error.
        let (got, err) = read_all(&cut_path);
        assert_eq!(&all[..got.len()], &got[..], "cut at {cut}");
        if cut == len {
            assert!(err.is_none());
        } else {
            let err = err.unwrap_or_else(|| panic!("cut at {cut} of {len} went unnoticed"));
            let msg = err.to_string();
            assert!(msg.contains("cut.mcap"), "cut at {cut}: {msg}");
            if cut == 0 {
                assert!(matches!(err, RecordingError::NotMcap { .. }), "{msg}");
            } else {
                assert!(err.is_damage(), "cut at {cut}: {msg}");
                assert!(msg.contains("byte offset"), "{msg}");
            }
            // info refuses: the file is damaged (the CLI adds the `tandem recover` command).
            let ie = info(&cut_path).unwrap_err();
            if cut > 0 {
                assert!(
                    matches!(ie, RecordingError::Damaged { .. }),
                    "cut at {cut}: {ie}"
                );
            }
        }

        // recover: never panics, keeps a growing prefix, output re-reads cleanly.
        match recover(&cut_path, &out_path) {
            Ok(rep) => {
                assert!(
                    rep.messages_kept >= prev_kept,
                    "cut at {cut}: kept fewer messages than a shorter cut"
                );
                prev_kept = rep.messages_kept;
                assert!(rep.messages_kept >= got.len() as u64);
                assert_eq!(rep.closed_cleanly_before, cut == len, "cut at {cut}");
                assert_eq!(
                    rep.damage.is_none(),
                    cut == len,
                    "cut at {cut}: {:?}",
                    rep.damage
                );
                let i = info(&out_path).unwrap();
                assert!(i.closed_cleanly);
                assert_eq!(i.message_count, rep.messages_kept);
                let (rec_msgs, e) = read_all(&out_path);
                assert!(e.is_none());
                assert_eq!(&all[..rec_msgs.len()], &rec_msgs[..], "cut at {cut}");
                assert_eq!(rep.last_log_time_ns, rec_msgs.last().map(|m| m.0));
                if cut >= first_msg_offset {
                    // schemas/channels, attachment and metadata come first in the file.
                    assert_eq!(i.topics.len(), 3, "cut at {cut}");
                    assert_eq!(rep.attachments_kept, 1, "cut at {cut}");
                    assert_eq!(rep.metadata_kept, 1, "cut at {cut}");
                }
            }
            Err(e) => {
                assert_eq!(cut, 0, "only the empty file is unrecoverable: {e}");
                assert!(matches!(e, RecordingError::NotMcap { .. }));
            }
        }
    }
    assert_eq!(prev_kept, all.len() as u64);
}

#[test]
fn truncated_at_many_offsets_zstd() {
    truncation(Some(Compression::Zstd), "trunc_zstd");
}

#[test]
fn truncated_at_many_offsets_uncompressed() {
    truncation(None, "trunc_none");
}

fn bit_flips(compression: Option<Compression>, name: &str, flips: usize) {
    let dir = tmp_dir(name);
    let (bytes, all) = source_file(&dir, compression);
    let bad = dir.join("flipped.mcap");
    let out = dir.join("recovered.mcap");
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ flips as u64);
    let mut detected = 0;
    for i in 0..flips {
        let mut b = bytes.clone();
        // Bias a third of the flips towards the first 400 bytes (header, schemas, channels).
        let at = if i.is_multiple_of(3) {
            rng.below(400) as usize
        } else {
            rng.below(b.len() as u64) as usize
        };
        b[at] ^= 1 << rng.below(8);
        std::fs::write(&bad, &b).unwrap();

        let (got, err) = read_all(&bad);
        match err {
            None => assert_eq!(got, all, "undetected flip at {at} changed the data"),
            Some(e) => {
                detected += 1;
                let msg = e.to_string();
                assert!(msg.contains("flipped.mcap"), "{msg}");
                assert!(
                    matches!(
                        e,
                        RecordingError::Damaged { .. } | RecordingError::NotMcap { .. }
                    ),
                    "flip at {at}: {msg}"
                );
            }
        }
        let _ = info(&bad);
        if let Ok(rep) = recover(&bad, &out) {
            let i = info(&out).unwrap();
            assert!(i.closed_cleanly);
            assert_eq!(i.message_count, rep.messages_kept);
        }
    }
    // CRCs cover every byte that matters; nearly every flip must be caught.
    assert!(
        detected * 10 >= flips * 9,
        "only {detected} of {flips} flips detected"
    );
}

#[test]
fn bit_flips_never_panic_zstd() {
    bit_flips(Some(Compression::Zstd), "flip_zstd", 300);
}

#[test]
fn bit_flips_never_panic_uncompressed() {
    bit_flips(None, "flip_none", 300);
}

#[test]
fn bit_flip_in_one_chunk_loses_only_that_chunk_on_recover() {
    let dir = tmp_dir("flip_one_chunk");
    let (mut bytes, all) = source_file(&dir, None);
    // Flip a byte in the middle of the file: inside some chunk's message payload.
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x01;
    let bad = dir.join("bad.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let (got, err) = read_all(&bad);
    assert!(err.unwrap().to_string().contains("CRC"));
    let out = dir.join("out.mcap");
    let rep = recover(&bad, &out).unwrap();
    assert!(
        rep.damage.as_deref().unwrap().contains("CRC"),
        "{:?}",
        rep.damage
    );
    assert!(
        rep.messages_kept > got.len() as u64,
        "recover continues past a damaged chunk"
    );
    assert!(rep.messages_kept < all.len() as u64);
    let (kept, e) = read_all(&out);
    assert!(e.is_none());
    // Kept messages are the original ones in order, with one gap.
    let mut it = all.iter();
    for k in &kept {
        assert!(
            it.any(|a| a == k),
            "recovered message not in the original, or out of order"
        );
    }
}

#[test]
fn foreign_files_give_clear_errors() {
    let dir = tmp_dir("foreign");
    let mut rng = Rng(42);
    let random: Vec<u8> = (0..4096).map(|_| rng.next_u64() as u8).collect();
    let mut png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR".to_vec();
    png.extend_from_slice(&[0u8; 64]);
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty.mcap", vec![], "empty"),
        ("random.mcap", random, "MCAP magic"),
        ("image.mcap", png, "PNG"),
        ("text.mcap", b"{\"not\": \"mcap\"}".to_vec(), "JSON"),
        ("tiny.mcap", b"ab".to_vec(), "only 2 bytes"),
    ];
    for (name, bytes, expect) in cases {
        let p = dir.join(name);
        std::fs::write(&p, &bytes).unwrap();
        let e = RecordingReader::open(&p).err().unwrap();
        let msg = e.to_string();
        assert!(matches!(e, RecordingError::NotMcap { .. }), "{name}: {msg}");
        assert!(msg.contains(name) && msg.contains(expect), "{name}: {msg}");
        assert!(info(&p).is_err());
        let re = recover(&p, dir.join("out.mcap")).unwrap_err();
        assert!(matches!(re, RecordingError::NotMcap { .. }), "{name}: {re}");
    }
    // The magic alone is an MCAP file that was never written to: damaged, not foreign.
    let p = dir.join("magic_only.mcap");
    std::fs::write(&p, mcap::MAGIC).unwrap();
    let e = RecordingReader::open(&p)
        .unwrap()
        .next()
        .unwrap()
        .unwrap_err();
    assert!(e.to_string().contains("not closed cleanly"), "{e}");
    let rep = recover(&p, dir.join("out.mcap")).unwrap();
    assert_eq!(rep.messages_kept, 0);
    assert!(info(dir.join("out.mcap")).unwrap().closed_cleanly);
    // A missing file is an I/O error naming the path.
    let e = RecordingReader::open(dir.join("missing.mcap"))
        .err()
        .unwrap();
    assert!(e.to_string().contains("missing.mcap"), "{e}");
}

#[test]
fn trailing_garbage_is_reported() {
    let dir = tmp_dir("trailing");
    let (mut bytes, _) = source_file(&dir, Some(Compression::Zstd));
    bytes.extend_from_slice(b"garbage");
    let p = dir.join("t.mcap");
    std::fs::write(&p, &bytes).unwrap();
    let (_, err) = read_all(&p);
    let msg = err.unwrap().to_string();
    assert!(msg.contains("after the closing MCAP magic"), "{msg}");
}

#[test]
fn recover_refuses_to_overwrite_input() {
    let dir = tmp_dir("recover_same");
    let (_, _) = source_file(&dir, None);
    let p = dir.join("source.mcap");
    assert!(recover(&p, &p).is_err());
    assert!(info(&p).unwrap().closed_cleanly, "input untouched");
}

/// Every input the fuzzers crashed on (`tests/fuzz_crashes/`, named by target): read to the end
/// as the fuzz target does, an error or the ticks it holds, never a panic.
#[test]
fn inputs_the_fuzzers_crashed_on_are_errors_not_panics() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_crashes");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        n += 1;
        if let Ok(mut r) = tandem_recording::SessionReader::open(&path) {
            let mut ticks = 0;
            while let Ok(Some(_)) = r.next_tick() {
                ticks += 1;
                assert!(ticks < 100_000, "{}", path.display());
            }
        }
    }
    assert!(n >= 1, "the crash corpus is in {}", dir.display());
}
