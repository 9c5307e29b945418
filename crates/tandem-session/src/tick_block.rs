//! The compact encoding of a run of ticks (recording schema v2's `/session/ticks`): every
//! input and every output of up to a few dozen consecutive ticks in one message, lossless.
//!
//! Each tick is a *row* of 64-bit words, in a fixed walk of its fields (`row`): its log
//! time, the [`TickInput`], then the every-tick outputs ([`GuidanceMsg`], [`AuthorityMsg`],
//! [`IntentMsg`], [`ObstaclesMsg`]). Floats are their IEEE bits (NaN payloads, infinities and
//! −0 are kept), options a presence word then the value (0 when absent), lists a length then
//! the items. The rare outputs (plans and events) are *blobs*: the JSON of their message, as
//! the v1 channels hold it.
//!
//! When all rows of a block have the same length (the usual case: the candidate and obstacle
//! counts change only between places) they are stored by column, each word minus the same
//! word of the previous row (wrapping, on the bits: the first row minus 0), split into byte
//! planes (most significant byte first). A smooth signal sampled at 1 kHz changes only the low
//! bytes of its bits, so the planes are mostly zeros and the chunk compression removes them
//! (the difference compresses 8 % better than XOR on a recorded trial, for counters and clocks
//! it is constant). Otherwise each row is stored as is, after its length.
//!
//! ```text
//! u32 FORMAT · u32 ticks · u32 width (0: rows of different lengths)
//! width > 0: width · 8 planes of `ticks` bytes (column c, byte b: byte b of word c's difference)
//! width = 0: per tick: u32 length, length words (little-endian)
//! u32 blobs · per blob: u32 row, u8 channel (index in OutputChannel::ALL), u32 length, JSON
//! ```
//! All integers little-endian. Decoding checks every length against what is left, so a
//! damaged block is an error ([`BlockError`]), never a panic or an allocation beyond its size.

use crate::channel::{OutputChannel, OutputMessage};
use crate::io::*;
use thiserror::Error;

/// Version of the block layout, its first word.
pub const FORMAT: u32 = 1;

/// Most ticks a block may hold (a writer flushes far earlier; the bound keeps a damaged
/// block from asking for a huge allocation).
pub const MAX_BLOCK_TICKS: usize = 100_000;

/// Most words in one row (a tick with thousands of intent candidates or obstacles).
pub const MAX_ROW_WORDS: usize = 1 << 20;

/// Why a block does not decode.
#[derive(Debug, Error)]
pub enum BlockError {
    /// The block ends before a field it announces.
    #[error("tick block cut short: {what} needs {need} bytes at byte {at}, the block has {len}")]
    Truncated {
        /// The field.
        what: &'static str,
        /// Bytes needed.
        need: usize,
        /// Where.
        at: usize,
        /// The block's length.
        len: usize,
    },
    /// Another layout version.
    #[error("tick block format {found}, this Tandem reads format {FORMAT}")]
    Format {
        /// The version found.
        found: u32,
    },
    /// A count over its limit.
    #[error("tick block: {what} {value} is over the limit {limit}")]
    TooLarge {
        /// What.
        what: &'static str,
        /// Its value.
        value: usize,
        /// The limit.
        limit: usize,
    },
    /// A row does not hold the fields it should.
    #[error("tick block row {row}: {detail}")]
    Row {
        /// Row index in the block.
        row: usize,
        /// What is wrong.
        detail: String,
    },
    /// A blob does not decode as its channel's message.
    #[error("tick block row {row}: {topic}: {source}")]
    Blob {
        /// Row index in the block.
        row: usize,
        /// The channel's topic.
        topic: &'static str,
        /// What the JSON decoder says.
        #[source]
        source: serde_json::Error,
    },
    /// Bytes left after the last blob.
    #[error("tick block: {0} bytes after the last blob")]
    Trailing(usize),
}

/// One decoded tick: its log time, its input and its output (the wire fields; the derived
/// ones are [`crate::TickDecoder`]'s).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BlockTick {
    /// MCAP log time the recorder gave the tick, ns.
    pub log_time_ns: u64,
    /// The input.
    pub input: TickInput,
    /// The output.
    pub output: TickOutput,
}

/// Appends one tick to `raw`, the row-major form a block is made from ([`encode_raw`]):
/// its row (a `u32` word count, then the words) and its blobs (a `u32` count; per blob the
/// channel's index as a byte, a `u32` length, the JSON). Appending is all a recording thread
/// does per tick; the block is made where the file is written. A tick without blobs (no
/// plan, no event: nearly all of them) can also be written in place
/// ([`raw_len_without_blobs`], [`write_raw_without_blobs`]).
pub fn push_raw(
    raw: &mut Vec<u8>,
    log_time_ns: u64,
    input: &TickInput,
    out: &TickOutput,
) -> serde_json::Result<()> {
    put_row(raw, log_time_ns, input, out);
    let at = raw.len();
    put_u32(raw, 0);
    let mut blobs = 0u32;
    for m in out.messages().filter(|m| !is_every_tick(m)) {
        raw.push(m.channel().index() as u8);
        let len_at = raw.len();
        put_u32(raw, 0);
        m.write_json(raw)?;
        let len = (raw.len() - len_at - 4) as u32;
        raw[len_at..len_at + 4].copy_from_slice(&len.to_le_bytes());
        blobs += 1;
    }
    raw[at..at + 4].copy_from_slice(&blobs.to_le_bytes());
    Ok(())
}

/// Whether `m` goes in its tick's row (else it is a blob).
fn is_every_tick(m: &OutputMessage<'_>) -> bool {
    m.channel().multiplicity() == crate::channel::Multiplicity::EveryTick
}

/// The length in bytes of the raw record [`push_raw`] makes of a tick without blobs (no plan,
/// no event), which [`write_raw_without_blobs`] can write in place; `None` for a tick with
/// blobs.
pub fn raw_len_without_blobs(out: &TickOutput) -> Option<usize> {
    if !out.messages().all(|m| is_every_tick(&m)) {
        return None;
    }
    Some(4 + row::words(out) * row::WORD + 4)
}

/// Writes into `buf` the bytes [`push_raw`] appends for a tick without blobs; `buf` must be
/// [`raw_len_without_blobs`] long (other lengths are a bug: the call panics).
pub fn write_raw_without_blobs(
    buf: &mut [u8],
    log_time_ns: u64,
    input: &TickInput,
    out: &TickOutput,
) {
    let mut b = row::Slice { b: buf, at: 0 };
    put_row(&mut b, log_time_ns, input, out);
    row::Put::put(&mut b, &0u32.to_le_bytes());
    assert_eq!(b.at, b.b.len(), "raw record of {} bytes", b.b.len());
}

/// Puts a raw record's row: its word count (`u32`), then its words.
fn put_row(b: &mut impl row::Put, log_time_ns: u64, input: &TickInput, out: &TickOutput) {
    b.put(&(row::words(out) as u32).to_le_bytes());
    row::write(b, log_time_ns, input, out);
}

/// Appends the *wire form* of one output message to `buf`: the words its row holds
/// (little-endian) for an every-tick message, its JSON (the blob) for a rare one. Two
/// messages are the same bit for bit (NaN payloads and −0 included) exactly when their wire
/// forms are equal; it is what the digest and the replayer compare.
pub fn write_wire(m: &OutputMessage<'_>, buf: &mut Vec<u8>) -> serde_json::Result<()> {
    if row::write_message(buf, m) {
        Ok(())
    } else {
        m.write_json(buf)
    }
}

/// What [`encode_raw`] made: the tick of the first row and the number of rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BlockSummary {
    /// Tick of the first row (0 for an empty block).
    pub first_tick: u64,
    /// Rows.
    pub ticks: usize,
}

/// Appends the block made of the ticks [`push_raw`] put in `raw` to `out`.
pub fn encode_raw(raw: &[u8], out: &mut Vec<u8>) -> Result<BlockSummary, BlockError> {
    let mut c = Cursor { b: raw, at: 0 };
    let mut words = Vec::with_capacity(raw.len() / 8);
    let mut rows = vec![0usize];
    let mut blobs = Vec::new();
    while c.at < raw.len() {
        let n = c.count("raw row length", MAX_ROW_WORDS)?;
        let bytes = c.take(n * 8, "raw row")?;
        words.extend(bytes.chunks_exact(8).map(word));
        rows.push(words.len());
        let row = rows.len() - 2;
        for _ in 0..c.count("raw blobs", MAX_BLOCK_TICKS)? {
            let ch = c.take(1, "raw blob channel")?[0];
            let len = c.u32("raw blob length")? as usize;
            blobs.push((row as u32, ch, c.take(len, "raw blob")?));
        }
    }
    let n = rows.len() - 1;
    if n > MAX_BLOCK_TICKS {
        return Err(BlockError::TooLarge {
            what: "ticks",
            value: n,
            limit: MAX_BLOCK_TICKS,
        });
    }
    let w = rows.get(1).copied().unwrap_or(0);
    let width = if rows.windows(2).all(|p| p[1] - p[0] == w) {
        w
    } else {
        0
    };
    put_u32(out, FORMAT);
    put_u32(out, n as u32);
    put_u32(out, width as u32);
    if width > 0 {
        for col in 0..width {
            for b in (0..8).rev() {
                let mut prev = 0u64;
                for r in 0..n {
                    let x = words[r * width + col];
                    out.push((x.wrapping_sub(prev) >> (8 * b)) as u8);
                    prev = x;
                }
            }
        }
    } else {
        for r in 0..n {
            let row = &words[rows[r]..rows[r + 1]];
            put_u32(out, row.len() as u32);
            for x in row {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
    }
    put_u32(out, blobs.len() as u32);
    for (row, ch, json) in blobs {
        put_u32(out, row);
        out.push(ch);
        put_u32(out, json.len() as u32);
        out.extend_from_slice(json);
    }
    Ok(BlockSummary {
        first_tick: words.get(1).copied().unwrap_or(0),
        ticks: n,
    })
}

fn word(b: &[u8]) -> u64 {
    u64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]])
}

/// Accumulates ticks into one block ([`push_raw`] then [`encode_raw`] in one place); reused
/// across blocks.
#[derive(Clone, Debug, Default)]
pub struct BlockWriter {
    raw: Vec<u8>,
    ticks: usize,
}

impl BlockWriter {
    /// An empty writer.
    pub fn new() -> Self {
        BlockWriter::default()
    }

    /// Ticks in the block so far.
    pub fn len(&self) -> usize {
        self.ticks
    }

    /// True when no tick was added since the last [`finish`](Self::finish).
    pub fn is_empty(&self) -> bool {
        self.ticks == 0
    }

    /// Adds one tick.
    pub fn push(
        &mut self,
        log_time_ns: u64,
        input: &TickInput,
        out: &TickOutput,
    ) -> serde_json::Result<()> {
        push_raw(&mut self.raw, log_time_ns, input, out)?;
        self.ticks += 1;
        Ok(())
    }

    /// Appends the block's bytes to `buf` and empties the writer.
    pub fn finish(&mut self, buf: &mut Vec<u8>) -> Result<BlockSummary, BlockError> {
        let r = encode_raw(&self.raw, buf);
        self.raw.clear();
        self.ticks = 0;
        r
    }
}

fn put_u32(buf: &mut Vec<u8>, v: u32) {
    buf.extend_from_slice(&v.to_le_bytes());
}

/// Reads a block's fields in order, checking every length.
struct Cursor<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, need: usize, what: &'static str) -> Result<&'a [u8], BlockError> {
        let end = self.at.checked_add(need).filter(|&e| e <= self.b.len());
        let Some(end) = end else {
            return Err(BlockError::Truncated {
                what,
                need,
                at: self.at,
                len: self.b.len(),
            });
        };
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn u32(&mut self, what: &'static str) -> Result<u32, BlockError> {
        let s = self.take(4, what)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }

    fn count(&mut self, what: &'static str, limit: usize) -> Result<usize, BlockError> {
        let v = self.u32(what)? as usize;
        if v > limit {
            return Err(BlockError::TooLarge {
                what,
                value: v,
                limit,
            });
        }
        Ok(v)
    }
}

/// One tick [`push_raw`] appended, read without decoding its row: its log time, its tick
/// and its blobs (the JSON of its plans and events, which is each message's JSON as
/// [`OutputMessage::write_json`] writes it).
#[derive(Clone, Copy, Debug)]
pub struct RawTick<'a> {
    /// MCAP log time the recorder gave the tick, ns (the row's first word).
    pub log_time_ns: u64,
    /// The input's tick (the row's second word).
    pub tick: u64,
    blobs: &'a [u8],
    count: usize,
}

impl<'a> RawTick<'a> {
    /// Reads exactly one record of [`push_raw`].
    pub fn parse(raw: &'a [u8]) -> Result<RawTick<'a>, BlockError> {
        let mut c = Cursor { b: raw, at: 0 };
        let n = c.count("raw row length", MAX_ROW_WORDS)?;
        let words = c.take(n * 8, "raw row")?;
        if n < 2 {
            return Err(BlockError::Row {
                row: 0,
                detail: format!("{n} words: no log time and tick"),
            });
        }
        let count = c.count("raw blobs", MAX_BLOCK_TICKS)?;
        let start = c.at;
        for _ in 0..count {
            let ch = usize::from(c.take(1, "raw blob channel")?[0]);
            if ch >= OutputChannel::COUNT {
                return Err(BlockError::Row {
                    row: 0,
                    detail: format!(
                        "blob channel {ch}: there are {} channels",
                        OutputChannel::COUNT
                    ),
                });
            }
            let len = c.u32("raw blob length")? as usize;
            c.take(len, "raw blob")?;
        }
        if c.at != raw.len() {
            return Err(BlockError::Trailing(raw.len() - c.at));
        }
        Ok(RawTick {
            log_time_ns: word(&words[..8]),
            tick: word(&words[8..16]),
            blobs: &raw[start..],
            count,
        })
    }

    /// The blobs in the order [`push_raw`] wrote them ([`OutputChannel::ALL`] order): each
    /// channel and its message's JSON.
    pub fn blobs(&self) -> impl Iterator<Item = (OutputChannel, &'a [u8])> + 'a {
        let mut c = Cursor {
            b: self.blobs,
            at: 0,
        };
        (0..self.count).filter_map(move |_| {
            let ch = *c.take(1, "raw blob channel").ok()?.first()?;
            let len = c.u32("raw blob length").ok()? as usize;
            let json = c.take(len, "raw blob").ok()?;
            Some((*OutputChannel::ALL.get(usize::from(ch))?, json))
        })
    }
}

/// Decodes one tick [`push_raw`] appended (exactly one record).
pub fn decode_raw_tick(raw: &[u8]) -> Result<BlockTick, BlockError> {
    let mut c = Cursor { b: raw, at: 0 };
    let n = c.count("raw row length", MAX_ROW_WORDS)?;
    let words: Vec<u64> = c
        .take(n * 8, "raw row")?
        .chunks_exact(8)
        .map(word)
        .collect();
    let mut t = row::read(&words).map_err(|detail| BlockError::Row { row: 0, detail })?;
    for _ in 0..c.count("raw blobs", MAX_BLOCK_TICKS)? {
        let ch = c.take(1, "raw blob channel")?[0] as usize;
        let len = c.u32("raw blob length")? as usize;
        let json = c.take(len, "raw blob")?;
        blob_into(0, ch, json, &mut t.output)?;
    }
    match raw.len() - c.at {
        0 => Ok(t),
        rest => Err(BlockError::Trailing(rest)),
    }
}

/// Decodes one blob (channel index `ch`) of row `row` into `out`.
fn blob_into(row: usize, ch: usize, json: &[u8], out: &mut TickOutput) -> Result<(), BlockError> {
    let Some(&channel) = OutputChannel::ALL.get(ch) else {
        return Err(BlockError::Row {
            row,
            detail: format!(
                "blob channel {ch}: there are {} channels",
                OutputChannel::COUNT
            ),
        });
    };
    channel
        .decode_into(json, out)
        .map_err(|source| BlockError::Blob {
            row,
            topic: channel.topic(),
            source,
        })
}

/// Decodes a block into `out` (one tick a row, in order; the ticks it held are reused).
pub fn decode(bytes: &[u8], out: &mut Vec<BlockTick>) -> Result<(), BlockError> {
    decode_with(bytes, &mut Scratch::default(), out)
}

/// The buffers a decoder reuses from block to block, so that decoding allocates only the
/// ticks' own lists.
#[derive(Clone, Debug, Default)]
pub struct Scratch {
    /// The block's rows, row-major.
    words: Vec<u64>,
    /// One column's differences.
    column: Vec<u64>,
    /// Where each row ends in `words`.
    ends: Vec<usize>,
}

/// [`decode`] with the caller's [`Scratch`]. The ticks `out` holds are filled again (their
/// lists keep their storage), so that decoding block after block into the same `out`
/// allocates nothing once the lists have grown.
pub fn decode_with(
    bytes: &[u8],
    scratch: &mut Scratch,
    out: &mut Vec<BlockTick>,
) -> Result<(), BlockError> {
    let mut c = Cursor { b: bytes, at: 0 };
    if let Err(e) = read_words(&mut c, scratch) {
        out.clear();
        return Err(e);
    }
    read_ticks(&scratch.words, &scratch.ends, out)?;
    read_blobs(&mut c, out)?;
    match bytes.len() - c.at {
        0 => Ok(()),
        rest => Err(BlockError::Trailing(rest)),
    }
}

/// The block's header and rows, into `scratch.words` (row-major) and `scratch.ends` (where
/// each row ends).
fn read_words(c: &mut Cursor<'_>, scratch: &mut Scratch) -> Result<(), BlockError> {
    let format = c.u32("format")?;
    if format != FORMAT {
        return Err(BlockError::Format { found: format });
    }
    let n = c.count("ticks", MAX_BLOCK_TICKS)?;
    let width = c.count("row width", MAX_ROW_WORDS)?;
    scratch.ends.clear();
    if width > 0 {
        read_columns(c, n, width, scratch)?;
        scratch.ends.extend((1..=n).map(|r| r * width));
    } else {
        read_rows(c, n, &mut scratch.words, &mut scratch.ends)?;
    }
    Ok(())
}

/// The rows (ending at `ends` in `words`) into the ticks of `out`, reusing the ticks it
/// holds (and their lists' storage) before new ones; `out` ends with one tick a row, or with
/// the rows before the first that does not decode.
fn read_ticks(words: &[u64], ends: &[usize], out: &mut Vec<BlockTick>) -> Result<(), BlockError> {
    out.resize_with(ends.len(), BlockTick::default);
    let mut start = 0;
    for (r, (&end, t)) in ends.iter().zip(out.iter_mut()).enumerate() {
        if let Err(detail) = row::read_into(&words[start..end], t) {
            out.truncate(r);
            return Err(BlockError::Row { row: r, detail });
        }
        start = end;
    }
    Ok(())
}

/// The blobs of a block, decoded into their rows' outputs.
fn read_blobs(c: &mut Cursor<'_>, out: &mut [BlockTick]) -> Result<(), BlockError> {
    let n = out.len();
    let blobs = c.count("blobs", MAX_BLOCK_TICKS * 64)?;
    for _ in 0..blobs {
        let r = c.u32("blob row")? as usize;
        let ch = c.take(1, "blob channel")?[0] as usize;
        let len = c.u32("blob length")? as usize;
        let json = c.take(len, "blob")?;
        let Some(t) = out.get_mut(r) else {
            return Err(BlockError::Row {
                row: r,
                detail: format!("a blob for row {r} of a block of {n} ticks"),
            });
        };
        blob_into(r, ch, json, &mut t.output)?;
    }
    Ok(())
}

/// The rows of a block stored by column, into `scratch.words` (row-major, `width` words a
/// row).
fn read_columns(
    c: &mut Cursor<'_>,
    n: usize,
    width: usize,
    scratch: &mut Scratch,
) -> Result<(), BlockError> {
    let need = n
        .checked_mul(width)
        .and_then(|x| x.checked_mul(8))
        .unwrap_or(usize::MAX);
    let planes = c.take(need, "columns")?;
    let Scratch { words, column, .. } = scratch;
    words.clear();
    words.resize(n * width, 0);
    if n == 0 {
        return Ok(());
    }
    for (col, planes) in planes.chunks_exact(8 * n).enumerate() {
        // The byte planes come most significant first: shift each in.
        column.clear();
        column.resize(n, 0);
        for plane in planes.chunks_exact(n) {
            for (d, &byte) in column.iter_mut().zip(plane) {
                *d = (*d << 8) | u64::from(byte);
            }
        }
        let mut prev = 0u64;
        for (w, d) in words[col..].iter_mut().step_by(width).zip(column.iter()) {
            prev = prev.wrapping_add(*d);
            *w = prev;
        }
    }
    Ok(())
}

/// The rows of a block stored row by row, into `words`; `ends` gets each row's end.
fn read_rows(
    c: &mut Cursor<'_>,
    n: usize,
    words: &mut Vec<u64>,
    ends: &mut Vec<usize>,
) -> Result<(), BlockError> {
    words.clear();
    for _ in 0..n {
        let len = c.count("row length", MAX_ROW_WORDS)?;
        let bytes = c.take(len * 8, "row")?;
        words.extend(bytes.chunks_exact(8).map(word));
        ends.push(words.len());
    }
    Ok(())
}

/// The walk of a tick's fields into words, and back.
mod row {
    use super::*;

    /// A row part of a fixed `N` bytes (little-endian words), built on the stack (once
    /// inlined, every offset is a constant: no bounds check, no length kept in memory), then
    /// appended to the row in one copy. Writing a row word by word into the `Vec` cost four
    /// times as much (a capacity check and a stored length per word).
    struct Fixed<const N: usize> {
        a: [u8; N],
        n: usize,
    }

    impl<const N: usize> Fixed<N> {
        #[inline(always)]
        fn new() -> Self {
            Fixed { a: [0; N], n: 0 }
        }

        #[inline(always)]
        fn u(&mut self, x: u64) {
            self.a[self.n..self.n + WORD].copy_from_slice(&x.to_le_bytes());
            self.n += WORD;
        }

        #[inline(always)]
        fn f(&mut self, x: f64) {
            self.u(x.to_bits());
        }

        #[inline(always)]
        fn fs(&mut self, xs: &[f64]) {
            for x in xs {
                self.f(*x);
            }
        }

        #[inline(always)]
        fn opt(&mut self, x: Option<u32>) {
            self.u(u64::from(x.is_some()));
            self.u(x.map_or(0, u64::from));
        }

        #[inline(always)]
        fn opt_fs<const M: usize>(&mut self, x: &Option<[f64; M]>) {
            self.u(u64::from(x.is_some()));
            self.fs(&x.unwrap_or([0.0; M]));
        }

        #[inline(always)]
        fn pose(&mut self, p: &PoseMsg) {
            self.fs(&p.position);
            self.fs(&p.orientation);
        }

        /// The bytes, all `N` of them written (a part that writes fewer or more is a bug
        /// the first test meets).
        #[inline(always)]
        fn done(self) -> [u8; N] {
            assert_eq!(self.n, N, "row part of {N} bytes");
            self.a
        }
    }

    /// Where a row's bytes go: the end of a `Vec`, or an exact-size slice ([`Slice`]).
    pub(super) trait Put {
        /// Appends `bytes`.
        fn put(&mut self, bytes: &[u8]);
    }

    impl Put for Vec<u8> {
        #[inline(always)]
        fn put(&mut self, bytes: &[u8]) {
            self.extend_from_slice(bytes);
        }
    }

    /// A slice filled from the front (writing past its end is a bug: a panic).
    pub(super) struct Slice<'a> {
        pub(super) b: &'a mut [u8],
        pub(super) at: usize,
    }

    impl Put for Slice<'_> {
        #[inline(always)]
        fn put(&mut self, bytes: &[u8]) {
            self.b[self.at..self.at + bytes.len()].copy_from_slice(bytes);
            self.at += bytes.len();
        }
    }

    /// Appends the words `part` makes of each item.
    fn put_each<T, const M: usize>(b: &mut impl Put, items: &[T], part: impl Fn(&T) -> [u8; M]) {
        for item in items {
            b.put(&part(item));
        }
    }

    /// Bytes of a word.
    pub(super) const WORD: usize = 8;
    /// Bytes of the input part of a row (the log time first).
    const INPUT: usize = 22 * WORD;
    /// Bytes of a guidance message.
    const GUIDANCE: usize = 16 * WORD;
    /// Bytes of an authority message.
    const AUTHORITY: usize = 5 * WORD;
    /// Bytes of an intent message before its candidates.
    const INTENT_HEAD: usize = 9 * WORD;
    /// Bytes of an intent candidate.
    const CANDIDATE: usize = 2 * WORD;
    /// Bytes of an obstacles message before its obstacles.
    const OBSTACLES_HEAD: usize = 3 * WORD;
    /// Bytes of one obstacle.
    const OBSTACLE: usize = 8 * WORD;

    /// The number of words [`write`] makes of a tick.
    pub(super) fn words(o: &TickOutput) -> usize {
        let fixed = INPUT + GUIDANCE + AUTHORITY + INTENT_HEAD + OBSTACLES_HEAD;
        let lists = o.intent.candidates.len() * CANDIDATE + o.obstacles.obstacles.len() * OBSTACLE;
        (fixed + lists) / WORD
    }

    /// Appends the row of one tick (little-endian words, [`words`] of them) to `b`.
    pub(super) fn write(b: &mut impl Put, ns: u64, i: &TickInput, o: &TickOutput) {
        b.put(&input(ns, i));
        b.put(&guidance(&o.guidance));
        b.put(&authority(&o.authority));
        intent(b, &o.intent);
        obstacles(b, &o.obstacles);
    }

    /// Appends the words of an every-tick message to `b` (`false`: a rare message, which
    /// has no words but its blob).
    pub(super) fn write_message(b: &mut Vec<u8>, m: &OutputMessage<'_>) -> bool {
        match m {
            OutputMessage::Guidance(g) => b.put(&guidance(g)),
            OutputMessage::Authority(a) => b.put(&authority(a)),
            OutputMessage::Intent(it) => intent(b, it),
            OutputMessage::Obstacles(ob) => obstacles(b, ob),
            OutputMessage::TopologicalPlan(_)
            | OutputMessage::GeometricPlan(_)
            | OutputMessage::Events(_) => return false,
        }
        true
    }

    /// The input part of a row, its log time first.
    fn input(ns: u64, i: &TickInput) -> [u8; INPUT] {
        let mut w = Fixed::new();
        w.u(ns);
        w.u(i.tick);
        w.f(i.time);
        w.pose(&i.pose);
        w.opt_fs(&i.velocity);
        w.opt_fs(&i.user_force);
        w.u(u64::from(i.buttons));
        w.done()
    }

    fn guidance(g: &GuidanceMsg) -> [u8; GUIDANCE] {
        let mut w = Fixed::new();
        w.u(g.tick);
        w.f(g.time);
        for v in [&g.force, &g.torque, &g.raw_force, &g.raw_torque] {
            w.fs(v);
        }
        w.opt(g.milestone);
        w.done()
    }

    fn authority(a: &AuthorityMsg) -> [u8; AUTHORITY] {
        let mut w = Fixed::new();
        w.u(a.tick);
        w.fs(&[a.time, a.alpha, a.disagreement]);
        w.u(u64::from(a.mode == Mode::Exploring));
        w.done()
    }

    fn intent(b: &mut impl Put, it: &IntentMsg) {
        let mut w = Fixed::<INTENT_HEAD>::new();
        w.u(it.tick);
        w.f(it.time);
        w.opt(it.place.map(|p| p.0));
        w.opt(it.planned.map(|b| b.0));
        w.opt(it.most_likely.map(|b| b.0));
        w.u(it.candidates.len() as u64);
        b.put(&w.done());
        put_each(b, &it.candidates, |c| {
            let mut w = Fixed::<CANDIDATE>::new();
            w.u(u64::from(c.border.0));
            w.f(c.probability);
            w.done()
        });
    }

    fn obstacles(b: &mut impl Put, ob: &ObstaclesMsg) {
        let mut w = Fixed::<OBSTACLES_HEAD>::new();
        w.u(ob.tick);
        w.f(ob.time);
        w.u(ob.obstacles.len() as u64);
        b.put(&w.done());
        put_each(b, &ob.obstacles, |p| {
            let mut w = Fixed::<OBSTACLE>::new();
            w.u(u64::from(p.id.0));
            w.pose(&p.pose);
            w.done()
        });
    }

    /// The list `v` held, emptied (its storage kept); `v` is left without storage.
    fn take_cleared<T>(v: &mut Vec<T>) -> Vec<T> {
        let mut x = std::mem::take(v);
        x.clear();
        x
    }

    /// Reads a row's words in the order [`write`] put them.
    struct Words<'a> {
        w: &'a [u64],
        at: usize,
    }

    impl Words<'_> {
        fn u(&mut self) -> Result<u64, String> {
            let v = self.w.get(self.at).copied().ok_or_else(|| {
                format!("the row ends after {} words, more are needed", self.w.len())
            })?;
            self.at += 1;
            Ok(v)
        }

        fn f(&mut self) -> Result<f64, String> {
            self.u().map(f64::from_bits)
        }

        fn fs<const N: usize>(&mut self) -> Result<[f64; N], String> {
            let mut a = [0.0; N];
            for x in &mut a {
                *x = self.f()?;
            }
            Ok(a)
        }

        fn u32(&mut self, what: &str) -> Result<u32, String> {
            let v = self.u()?;
            u32::try_from(v).map_err(|_| format!("{what} {v} does not fit in 32 bits"))
        }

        fn flag(&mut self, what: &str) -> Result<bool, String> {
            match self.u()? {
                0 => Ok(false),
                1 => Ok(true),
                v => Err(format!("{what}: presence flag {v}, not 0 or 1")),
            }
        }

        fn opt(&mut self, what: &str) -> Result<Option<u32>, String> {
            let some = self.flag(what)?;
            let v = self.u32(what)?;
            Ok(some.then_some(v))
        }

        fn opt_fs<const N: usize>(&mut self, what: &str) -> Result<Option<[f64; N]>, String> {
            let some = self.flag(what)?;
            let v = self.fs::<N>()?;
            Ok(some.then_some(v))
        }

        fn len(&mut self, what: &str, item_words: usize) -> Result<usize, String> {
            let n = self.u()?;
            let left = (self.w.len() - self.at) / item_words;
            if n > left as u64 {
                return Err(format!("{what}: {n} announced, room for {left}"));
            }
            Ok(n as usize)
        }
    }

    fn pose(r: &mut Words<'_>) -> Result<PoseMsg, String> {
        Ok(PoseMsg {
            position: r.fs()?,
            orientation: r.fs()?,
        })
    }

    /// The tick of a row.
    pub(super) fn read(w: &[u64]) -> Result<BlockTick, String> {
        let mut t = BlockTick::default();
        read_into(w, &mut t)?;
        Ok(t)
    }

    /// The tick of a row, into `t`: all it held is replaced, but its lists keep their
    /// storage (a reader that reuses its ticks then allocates nothing per tick).
    pub(super) fn read_into(w: &[u64], t: &mut BlockTick) -> Result<(), String> {
        let reused = TickOutput {
            intent: IntentMsg {
                candidates: take_cleared(&mut t.output.intent.candidates),
                ..Default::default()
            },
            obstacles: ObstaclesMsg {
                obstacles: take_cleared(&mut t.output.obstacles.obstacles),
                ..Default::default()
            },
            events: take_cleared(&mut t.output.events),
            ..Default::default()
        };
        let r = &mut Words { w, at: 0 };
        let log_time_ns = r.u()?;
        let input = TickInput {
            tick: r.u()?,
            time: r.f()?,
            pose: pose(r)?,
            velocity: r.opt_fs("velocity")?,
            user_force: r.opt_fs("user_force")?,
            buttons: r.u32("buttons")?,
        };
        let guidance = GuidanceMsg {
            tick: r.u()?,
            time: r.f()?,
            force: r.fs()?,
            torque: r.fs()?,
            raw_force: r.fs()?,
            raw_torque: r.fs()?,
            milestone: r.opt("milestone")?,
        };
        let authority = AuthorityMsg {
            tick: r.u()?,
            time: r.f()?,
            alpha: r.f()?,
            disagreement: r.f()?,
            mode: if r.flag("mode")? {
                Mode::Exploring
            } else {
                Mode::Following
            },
        };
        let mut o = TickOutput {
            tick: input.tick,
            time: guidance.time,
            guidance,
            authority,
            ..reused
        };
        let it = &mut o.intent;
        it.tick = r.u()?;
        it.time = r.f()?;
        it.place = r.opt("place")?.map(PlaceId);
        it.planned = r.opt("planned")?.map(BorderId);
        it.most_likely = r.opt("most_likely")?.map(BorderId);
        let n = r.len("candidates", 2)?;
        for _ in 0..n {
            let border = BorderId(r.u32("border")?);
            let probability = r.f()?;
            it.candidates.push(IntentCandidate {
                border,
                probability,
            });
        }
        o.obstacles.tick = r.u()?;
        o.obstacles.time = r.f()?;
        let n = r.len("obstacles", 8)?;
        for _ in 0..n {
            let id = ObstacleId(r.u32("obstacle id")?);
            o.obstacles
                .obstacles
                .push(ObstaclePose { id, pose: pose(r)? });
        }
        if r.at != w.len() {
            return Err(format!("{} words after the last field", w.len() - r.at));
        }
        *t = BlockTick {
            log_time_ns,
            input,
            output: o,
        };
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// A tick whose fields all differ from their defaults, with `candidates` intent candidates.
    fn tick(t: u64, candidates: usize, events: bool) -> BlockTick {
        let time = t as f64 * 1e-3;
        let mut o = TickOutput {
            tick: t,
            time,
            ..Default::default()
        };
        o.guidance = GuidanceMsg {
            tick: t,
            time,
            force: [1.0 / 3.0, -0.0, f64::MIN_POSITIVE],
            torque: [0.0, 1e-300, -2.5],
            raw_force: [time * 0.5, 1.0 - time, 7.0],
            raw_torque: [0.0; 3],
            milestone: t.is_multiple_of(2).then_some(t as u32),
        };
        o.authority = AuthorityMsg {
            tick: t,
            time,
            alpha: 0.2 + time,
            disagreement: 1e-6 * time,
            mode: if t.is_multiple_of(3) {
                Mode::Exploring
            } else {
                Mode::Following
            },
        };
        o.intent = IntentMsg {
            tick: t,
            time,
            place: Some(PlaceId(2)),
            planned: None,
            candidates: (0..candidates)
                .map(|k| IntentCandidate {
                    border: BorderId(k as u32),
                    probability: 1.0 / (k + 1) as f64,
                })
                .collect(),
            most_likely: Some(BorderId(0)),
        };
        o.obstacles = ObstaclesMsg {
            tick: t,
            time,
            obstacles: vec![ObstaclePose {
                id: ObstacleId(3),
                pose: PoseMsg {
                    position: [time, 0.9, 2.0],
                    orientation: [0.0, 0.0, 0.0, 1.0],
                },
            }],
        };
        if events {
            o.events.push(EventMsg {
                tick: t,
                time,
                event: EventKind::InputRejected {
                    reason: RejectReason::NonFinite,
                    count: 4,
                },
            });
            o.events.push(EventMsg {
                tick: t,
                time,
                event: EventKind::GoalReached,
            });
        }
        let input = TickInput {
            tick: t,
            time,
            pose: PoseMsg {
                position: [f64::NAN, f64::INFINITY, -0.0],
                orientation: [f64::from_bits(0x7ff8_0000_dead_beef), 0.0, 0.0, 1.0],
            },
            velocity: (!t.is_multiple_of(2)).then_some([
                1.0,
                2.0,
                3.0,
                4.0,
                5.0,
                f64::NEG_INFINITY,
            ]),
            user_force: Some([0.5; 3]),
            buttons: 0xffff_ffff,
        };
        BlockTick {
            log_time_ns: t * 1_000_000,
            input,
            output: o,
        }
    }

    fn encode(ticks: &[BlockTick]) -> Vec<u8> {
        let mut w = BlockWriter::new();
        for t in ticks {
            w.push(t.log_time_ns, &t.input, &t.output).unwrap();
        }
        let mut buf = Vec::new();
        let summary = w.finish(&mut buf).unwrap();
        assert_eq!(summary.ticks, ticks.len());
        assert!(w.is_empty());
        buf
    }

    /// Bit-exact comparison (NaN != NaN under `PartialEq`).
    fn same(a: &BlockTick, b: &BlockTick) -> bool {
        format!("{a:?}") == format!("{b:?}")
            && a.input.pose.orientation[0].to_bits() == b.input.pose.orientation[0].to_bits()
            && a.output.guidance.force[1].to_bits() == b.output.guidance.force[1].to_bits()
    }

    #[test]
    fn blocks_decode_to_the_ticks_bit_for_bit() {
        // Uniform rows (columns), and rows of different lengths (a candidate appears).
        for candidates in [[3usize; 50], std::array::from_fn(|k| 2 + k / 25)] {
            let ticks: Vec<BlockTick> = (0..50)
                .map(|k| tick(1000 + k as u64, candidates[k], k % 17 == 0))
                .collect();
            let bytes = encode(&ticks);
            let mut back = Vec::new();
            decode(&bytes, &mut back).unwrap();
            assert_eq!(back.len(), ticks.len());
            for (a, b) in ticks.iter().zip(&back) {
                assert!(same(a, b), "{a:?}\n{b:?}");
            }
        }
    }

    #[test]
    fn a_record_written_in_place_is_the_one_push_raw_makes() {
        for (candidates, events) in [(0, false), (1, false), (3, false), (3, true), (0, true)] {
            let t = tick(7, candidates, events);
            let mut pushed = vec![0xee];
            push_raw(&mut pushed, t.log_time_ns, &t.input, &t.output).unwrap();
            let Some(len) = raw_len_without_blobs(&t.output) else {
                assert!(events, "{candidates} candidates: no length without blobs");
                continue;
            };
            assert!(!events, "a tick with events has blobs");
            assert_eq!(len, pushed.len() - 1);
            let mut placed = vec![0xdd; len];
            write_raw_without_blobs(&mut placed, t.log_time_ns, &t.input, &t.output);
            assert_eq!(placed, pushed[1..]);
        }
    }

    #[test]
    #[should_panic(expected = "raw record")]
    fn a_record_of_the_wrong_length_is_a_bug_caught() {
        let t = tick(7, 2, false);
        let len = raw_len_without_blobs(&t.output).unwrap();
        write_raw_without_blobs(&mut vec![0; len + 8], t.log_time_ns, &t.input, &t.output);
    }

    #[test]
    fn a_writer_is_reused_across_blocks() {
        let mut w = BlockWriter::new();
        let mut back = Vec::new();
        for first in [0u64, 10, 20] {
            let ticks: Vec<BlockTick> = (first..first + 10).map(|t| tick(t, 2, t == 15)).collect();
            for t in &ticks {
                w.push(t.log_time_ns, &t.input, &t.output).unwrap();
            }
            let mut buf = Vec::new();
            w.finish(&mut buf).unwrap();
            decode(&buf, &mut back).unwrap();
            assert!(ticks.iter().zip(&back).all(|(a, b)| same(a, b)));
        }
    }

    #[test]
    fn smooth_signals_give_mostly_zero_planes() {
        let ticks: Vec<BlockTick> = (0..50).map(|t| tick(t, 3, false)).collect();
        let bytes = encode(&ticks);
        let zeros = bytes.iter().filter(|&&b| b == 0).count();
        assert!(
            zeros * 10 > bytes.len() * 7,
            "{zeros} zero bytes of {}",
            bytes.len()
        );
    }

    #[test]
    fn damaged_blocks_are_errors_not_panics() {
        for candidates in [[2usize; 20], std::array::from_fn(|k| 1 + k / 10)] {
            let ticks: Vec<BlockTick> = (0..20)
                .map(|k| tick(k as u64, candidates[k], k == 5))
                .collect();
            let bytes = encode(&ticks);
            let mut back = Vec::new();
            for cut in 0..bytes.len() {
                assert!(decode(&bytes[..cut], &mut back).is_err(), "cut at {cut}");
            }
            let mut longer = bytes.clone();
            longer.push(0);
            assert!(matches!(
                decode(&longer, &mut back),
                Err(BlockError::Trailing(1))
            ));
            let mut other = bytes.clone();
            other[0] = 9;
            assert!(matches!(
                decode(&other, &mut back),
                Err(BlockError::Format { found: 9 })
            ));
            // Flipping any byte never panics (it may still decode: a float's bits are free).
            for k in 0..bytes.len() {
                let mut b = bytes.clone();
                b[k] ^= 0xa5;
                let _ = decode(&b, &mut back);
            }
        }
    }
}
