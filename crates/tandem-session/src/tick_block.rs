//! The compact encoding of a run of ticks (recording schema v2's `/session/ticks`): every
//! input and every output of up to a few dozen consecutive ticks in one message, lossless.
//!
//! Each tick is a *row* of 64-bit words, in a fixed walk of its fields ([`row`]): its log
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

use crate::channel::OutputChannel;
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
/// ones are [`crate::channel::TickDecoder`]'s).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BlockTick {
    /// MCAP log time the recorder gave the tick, ns.
    pub log_time_ns: u64,
    /// The input.
    pub input: TickInput,
    /// The output.
    pub output: TickOutput,
}

/// Accumulates ticks into one block; reused across blocks (its buffers keep their capacity).
#[derive(Clone, Debug, Default)]
pub struct BlockWriter {
    words: Vec<u64>,
    /// Start of each row in `words`, plus the end.
    rows: Vec<usize>,
    /// (row, channel index, range in `blob_bytes`).
    blobs: Vec<(u32, u8, std::ops::Range<usize>)>,
    blob_bytes: Vec<u8>,
}

impl BlockWriter {
    /// An empty writer.
    pub fn new() -> Self {
        BlockWriter {
            rows: vec![0],
            ..Default::default()
        }
    }

    /// Ticks in the block so far.
    pub fn len(&self) -> usize {
        self.rows.len().saturating_sub(1)
    }

    /// True when no tick was added since the last [`finish`](Self::finish).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Adds one tick.
    pub fn push(
        &mut self,
        log_time_ns: u64,
        input: &TickInput,
        out: &TickOutput,
    ) -> serde_json::Result<()> {
        if self.rows.is_empty() {
            self.rows.push(0);
        }
        let row = self.len() as u32;
        row::write(&mut self.words, log_time_ns, input, out);
        self.rows.push(self.words.len());
        for m in out.messages() {
            let ch = m.channel();
            if ch.multiplicity() == crate::channel::Multiplicity::EveryTick {
                continue;
            }
            let start = self.blob_bytes.len();
            m.write_json(&mut self.blob_bytes)?;
            self.blobs
                .push((row, ch.index() as u8, start..self.blob_bytes.len()));
        }
        Ok(())
    }

    /// Appends the block's bytes to `buf` and empties the writer.
    pub fn finish(&mut self, buf: &mut Vec<u8>) {
        let n = self.len();
        let width = self.uniform_width();
        put_u32(buf, FORMAT);
        put_u32(buf, n as u32);
        put_u32(buf, width as u32);
        if width > 0 {
            for c in 0..width {
                for b in (0..8).rev() {
                    let shift = 8 * b;
                    let mut prev = 0u64;
                    for r in 0..n {
                        let w = self.words[r * width + c];
                        buf.push((w.wrapping_sub(prev) >> shift) as u8);
                        prev = w;
                    }
                }
            }
        } else {
            for r in 0..n {
                let row = &self.words[self.rows[r]..self.rows[r + 1]];
                put_u32(buf, row.len() as u32);
                for w in row {
                    buf.extend_from_slice(&w.to_le_bytes());
                }
            }
        }
        put_u32(buf, self.blobs.len() as u32);
        for (row, ch, range) in &self.blobs {
            put_u32(buf, *row);
            buf.push(*ch);
            put_u32(buf, range.len() as u32);
            buf.extend_from_slice(&self.blob_bytes[range.clone()]);
        }
        self.words.clear();
        self.rows.clear();
        self.rows.push(0);
        self.blobs.clear();
        self.blob_bytes.clear();
    }

    /// The common row length, or 0 when rows differ.
    fn uniform_width(&self) -> usize {
        let w = self.rows.get(1).copied().unwrap_or(0);
        let uniform = self.rows.windows(2).all(|p| p[1] - p[0] == w);
        if uniform && w > 0 { w } else { 0 }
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

/// Decodes a block into `out` (cleared first), tick by tick in order.
pub fn decode(bytes: &[u8], out: &mut Vec<BlockTick>) -> Result<(), BlockError> {
    out.clear();
    let mut c = Cursor { b: bytes, at: 0 };
    let format = c.u32("format")?;
    if format != FORMAT {
        return Err(BlockError::Format { found: format });
    }
    let n = c.count("ticks", MAX_BLOCK_TICKS)?;
    let width = c.count("row width", MAX_ROW_WORDS)?;
    let words = if width > 0 {
        read_columns(&mut c, n, width)?
    } else {
        read_rows(&mut c, n)?
    };
    for (r, row) in words.iter().enumerate() {
        out.push(row::read(row).map_err(|detail| BlockError::Row { row: r, detail })?);
    }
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
        let Some(&channel) = OutputChannel::ALL.get(ch) else {
            return Err(BlockError::Row {
                row: r,
                detail: format!(
                    "blob channel {ch}: there are {} channels",
                    OutputChannel::COUNT
                ),
            });
        };
        channel
            .decode_into(json, &mut t.output)
            .map_err(|source| BlockError::Blob {
                row: r,
                topic: channel.topic(),
                source,
            })?;
    }
    match bytes.len() - c.at {
        0 => Ok(()),
        rest => Err(BlockError::Trailing(rest)),
    }
}

fn read_columns(c: &mut Cursor<'_>, n: usize, width: usize) -> Result<Vec<Vec<u64>>, BlockError> {
    let need = n
        .checked_mul(width)
        .and_then(|x| x.checked_mul(8))
        .unwrap_or(usize::MAX);
    let planes = c.take(need, "columns")?;
    let mut rows = vec![vec![0u64; width]; n];
    for col in 0..width {
        let mut prev = 0u64;
        let mut delta = vec![0u64; n];
        for (k, b) in (0..8).rev().enumerate() {
            let plane = &planes[(col * 8 + k) * n..(col * 8 + k + 1) * n];
            for (d, &byte) in delta.iter_mut().zip(plane) {
                *d |= u64::from(byte) << (8 * b);
            }
        }
        for (row, d) in rows.iter_mut().zip(delta) {
            prev = prev.wrapping_add(d);
            row[col] = prev;
        }
    }
    Ok(rows)
}

fn read_rows(c: &mut Cursor<'_>, n: usize) -> Result<Vec<Vec<u64>>, BlockError> {
    let mut rows = Vec::with_capacity(n.min(c.b.len() / 4));
    for _ in 0..n {
        let len = c.count("row length", MAX_ROW_WORDS)?;
        let bytes = c.take(len * 8, "row")?;
        rows.push(
            bytes
                .chunks_exact(8)
                .map(|w| u64::from_le_bytes([w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]]))
                .collect(),
        );
    }
    Ok(rows)
}

/// The walk of a tick's fields into words, and back.
mod row {
    use super::*;

    fn f(w: &mut Vec<u64>, x: f64) {
        w.push(x.to_bits());
    }

    fn fs(w: &mut Vec<u64>, xs: &[f64]) {
        w.extend(xs.iter().map(|x| x.to_bits()));
    }

    fn opt(w: &mut Vec<u64>, x: Option<u32>) {
        w.push(u64::from(x.is_some()));
        w.push(x.map_or(0, u64::from));
    }

    fn opt_fs<const N: usize>(w: &mut Vec<u64>, x: &Option<[f64; N]>) {
        w.push(u64::from(x.is_some()));
        fs(w, &x.unwrap_or([0.0; N]));
    }

    /// Appends the row of one tick.
    pub(super) fn write(w: &mut Vec<u64>, ns: u64, i: &TickInput, o: &TickOutput) {
        w.extend([ns, i.tick]);
        f(w, i.time);
        fs(w, &i.pose.position);
        fs(w, &i.pose.orientation);
        opt_fs(w, &i.velocity);
        opt_fs(w, &i.user_force);
        w.push(u64::from(i.buttons));
        let g = &o.guidance;
        w.push(g.tick);
        f(w, g.time);
        for v in [&g.force, &g.torque, &g.raw_force, &g.raw_torque] {
            fs(w, v);
        }
        opt(w, g.milestone);
        let a = &o.authority;
        w.push(a.tick);
        fs(w, &[a.time, a.alpha, a.disagreement]);
        w.push(u64::from(a.mode == Mode::Exploring));
        let it = &o.intent;
        w.push(it.tick);
        f(w, it.time);
        opt(w, it.place.map(|p| p.0));
        opt(w, it.planned.map(|b| b.0));
        opt(w, it.most_likely.map(|b| b.0));
        w.push(it.candidates.len() as u64);
        for c in &it.candidates {
            w.push(u64::from(c.border.0));
            f(w, c.probability);
        }
        let ob = &o.obstacles;
        w.push(ob.tick);
        f(w, ob.time);
        w.push(ob.obstacles.len() as u64);
        for p in &ob.obstacles {
            w.push(u64::from(p.id.0));
            fs(w, &p.pose.position);
            fs(w, &p.pose.orientation);
        }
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
            ..Default::default()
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
        Ok(BlockTick {
            log_time_ns,
            input,
            output: o,
        })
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
            raw_force: [time.sin(), time.cos(), 7.0],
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
        w.finish(&mut buf);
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
    fn a_writer_is_reused_across_blocks() {
        let mut w = BlockWriter::new();
        let mut back = Vec::new();
        for first in [0u64, 10, 20] {
            let ticks: Vec<BlockTick> = (first..first + 10).map(|t| tick(t, 2, t == 15)).collect();
            for t in &ticks {
                w.push(t.log_time_ns, &t.input, &t.output).unwrap();
            }
            let mut buf = Vec::new();
            w.finish(&mut buf);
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
