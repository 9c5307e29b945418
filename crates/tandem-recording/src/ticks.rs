//! `/session/ticks` (schema v2): the session's inputs and outputs, a block of consecutive
//! ticks per message ([`tandem_session::tick_block`]), and the human-readable channels beside
//! it at a lower rate.
//!
//! A block message is JSON, `{"first_tick":N,"ticks":n,"data":"<base64>"}`, so that every
//! channel of a recording stays JSON with a JSON Schema (the official Python reader, `rerun
//! mcap` and Foxglove open it as they open the others). A block holds at most
//! [`BLOCK_TICKS`] ticks or [`BLOCK_SPAN_NS`] of session time; its log time is its last
//! tick's. It is written when full, before any `/session/loop` message and when the
//! recording closes, so a crash loses at most one block more than the chunk interval.
//!
//! The v1 channels (`/device/pose`, `/guidance/torsor`, `/authority/weight`,
//! `/intent/estimate`, `/scene/obstacles`) are a *mirror* for people and tools that read
//! JSON: each is written once per [`MIRROR_PERIOD_NS`] of session time, one channel per tick
//! from the first tick of the period, and plans and events every time, at their tick.
//!
//! The recording thread does one thing per tick: it appends the tick's raw record
//! ([`tandem_session::tick_block::push_raw`]) to a reused buffer and hands a copy to the
//! recorder's `/session/ticks` stream ([`tandem_mcap::Stream`]). Everything else, the mirror
//! messages, the plans and events (their JSON is the record's blobs) and the blocks, is made
//! by the stream's `TickAssembler` on the writer thread, in the order the ticks came.

use base64::Engine;
use base64::engine::{Simd, general_purpose};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::io::Write;
use tandem_mcap::{Assembler, MessageSink, RecordingError};
use tandem_session::OutputChannel;
use tandem_session::tick_block::{self, BlockTick, RawTick};

/// The base64 engine of the blocks: standard alphabet, padded; SIMD where the CPU has it
/// (detected once), the same bytes either way.
static BASE64: std::sync::LazyLock<Simd> =
    std::sync::LazyLock::new(|| Simd::standard(general_purpose::PAD));

/// The topic of the blocks.
pub const TICKS_TOPIC: &str = "/session/ticks";

/// Its schema.
pub const TICKS_SCHEMA: &str = "tandem.TickBlock.v2";

/// Most ticks in one block (50 ms at 1 kHz).
pub const BLOCK_TICKS: usize = 50;

/// Most session time one block spans, ns.
pub const BLOCK_SPAN_NS: u64 = 50_000_000;

/// Period of the human-readable mirror of the every-tick channels, ns (10 Hz).
pub const MIRROR_PERIOD_NS: u64 = 100_000_000;

/// The `/session/ticks` message (its JSON Schema is the channel's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TickBlockMsg {
    /// Tick of the first row.
    pub first_tick: u64,
    /// Rows in the block.
    pub ticks: u32,
    /// The block ([`tandem_session::tick_block`]), base64 (RFC 4648, padded).
    pub data: String,
}

/// Which mirror channel a tick writes, if any.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Mirror {
    /// `/device/pose`.
    Input,
    /// An every-tick output channel.
    Output(OutputChannel),
}

/// The every-tick channels in the order a 100 ms period mirrors them, one per tick.
const MIRROR_ORDER: [Mirror; 5] = [
    Mirror::Input,
    Mirror::Output(OutputChannel::Guidance),
    Mirror::Output(OutputChannel::Authority),
    Mirror::Output(OutputChannel::Intent),
    Mirror::Output(OutputChannel::Obstacles),
];

/// The MCAP channels a [`TickAssembler`] writes on.
#[derive(Clone, Debug)]
pub(crate) struct TickChannels {
    /// `/session/ticks`.
    pub ticks: u16,
    /// `/device/pose` (the mirror).
    pub input: u16,
    /// One per output channel, in [`OutputChannel::ALL`] order (the mirror).
    pub outputs: Vec<u16>,
}

/// The `/session/ticks` stream's [`Assembler`], on the writer thread: it takes each tick's
/// raw record ([`tick_block::push_raw`]) and writes the tick's mirror messages, then its
/// block when the block is full (or flushed).
#[derive(Debug)]
pub(crate) struct TickAssembler {
    channels: TickChannels,
    /// The ticks of the open block, as [`tick_block::push_raw`] appended them.
    raw: Vec<u8>,
    ticks: usize,
    /// Tick and log time of the open block's first tick.
    first: Option<(u64, u64)>,
    last_ns: u64,
    mirror_bucket: Option<u64>,
    mirror_next: usize,
    /// The payload being made.
    payload: Vec<u8>,
}

impl TickAssembler {
    /// An assembler writing on `channels`.
    pub fn new(channels: TickChannels) -> Self {
        TickAssembler {
            channels,
            raw: Vec::with_capacity(64 * 1024),
            ticks: 0,
            first: None,
            last_ns: 0,
            mirror_bucket: None,
            mirror_next: 0,
            payload: Vec::with_capacity(64 * 1024),
        }
    }

    /// The mirror channel this tick writes: one per tick, from the first tick of each
    /// [`MIRROR_PERIOD_NS`] (so no tick makes more than one mirror message).
    fn mirror(&mut self, ns: u64) -> Option<Mirror> {
        let bucket = ns / MIRROR_PERIOD_NS;
        if self.mirror_bucket != Some(bucket) {
            self.mirror_bucket = Some(bucket);
            self.mirror_next = 0;
        }
        let m = MIRROR_ORDER.get(self.mirror_next).copied();
        self.mirror_next += 1;
        m
    }

    /// Writes the mirror message of `m` made from `record`, a tick at `tick`, `ns`.
    fn write_mirror(
        &mut self,
        m: Mirror,
        record: &[u8],
        (tick, ns): (u64, u64),
        sink: &mut dyn MessageSink,
    ) -> Result<(), RecordingError> {
        let (channel, topic) = match m {
            Mirror::Input => (self.channels.input, tandem_session::INPUT.topic),
            Mirror::Output(ch) => (self.channels.outputs[ch.index()], ch.topic()),
        };
        self.payload.clear();
        m.encoder()(record, &mut self.payload).map_err(|detail| refused(topic, ns, detail))?;
        sink.write(channel, tick, ns, &self.payload)
    }
}

/// The error of a record the assembler cannot make a message of.
fn refused(topic: &str, log_time_ns: u64, detail: String) -> RecordingError {
    RecordingError::Encode {
        topic: topic.to_string(),
        log_time_ns,
        detail,
    }
}

impl Assembler for TickAssembler {
    /// Takes one tick: its every-tick mirror message if it has one, its plans and events
    /// (their JSON is the record's blobs), then the block if this tick fills it.
    fn push(&mut self, record: &[u8], sink: &mut dyn MessageSink) -> Result<(), RecordingError> {
        let t = RawTick::parse(record)
            .map_err(|e| refused(TICKS_TOPIC, self.last_ns, e.to_string()))?;
        let (tick, ns) = (t.tick, t.log_time_ns);
        let (_, first_ns) = *self.first.get_or_insert((tick, ns));
        self.raw.extend_from_slice(record);
        self.ticks += 1;
        self.last_ns = ns;
        if let Some(m) = self.mirror(ns) {
            self.write_mirror(m, record, (tick, ns), sink)?;
        }
        for (ch, json) in t.blobs() {
            sink.write(self.channels.outputs[ch.index()], tick, ns, json)?;
        }
        if self.ticks >= BLOCK_TICKS || ns.saturating_sub(first_ns) >= BLOCK_SPAN_NS {
            self.flush(sink)?;
        }
        Ok(())
    }

    /// Writes the open block, if a tick is open.
    fn flush(&mut self, sink: &mut dyn MessageSink) -> Result<(), RecordingError> {
        let Some((first_tick, _)) = self.first.take() else {
            return Ok(());
        };
        self.payload.clear();
        let made = encode_block_message(&self.raw, &mut self.payload);
        self.raw.clear();
        self.ticks = 0;
        made.map_err(|detail| refused(TICKS_TOPIC, self.last_ns, detail))?;
        sink.write(self.channels.ticks, first_tick, self.last_ns, &self.payload)
    }
}

/// Makes one mirror channel's message from a tick's raw record.
type MirrorEncoder = fn(raw: &[u8], out: &mut Vec<u8>) -> Result<(), String>;

impl Mirror {
    /// The encoder of this mirror channel: one tick's raw record to the channel's JSON
    /// message.
    fn encoder(self) -> MirrorEncoder {
        match self {
            Mirror::Input => mirror_input,
            Mirror::Output(OutputChannel::Guidance) => mirror_output::<1>,
            Mirror::Output(OutputChannel::Authority) => mirror_output::<2>,
            Mirror::Output(OutputChannel::Intent) => mirror_output::<3>,
            Mirror::Output(_) => mirror_output::<4>,
        }
    }
}

fn mirror_input(raw: &[u8], out: &mut Vec<u8>) -> Result<(), String> {
    let t = tick_block::decode_raw_tick(raw).map_err(|e| e.to_string())?;
    serde_json::to_writer(out, &t.input).map_err(|e| e.to_string())
}

/// The message of the `K`-th channel of [`MIRROR_ORDER`] (an output channel).
fn mirror_output<const K: usize>(raw: &[u8], out: &mut Vec<u8>) -> Result<(), String> {
    let Mirror::Output(ch) = MIRROR_ORDER[K] else {
        return Err(format!("mirror channel {K} is not an output"));
    };
    let t = tick_block::decode_raw_tick(raw).map_err(|e| e.to_string())?;
    let m = t.output.messages().find(|m| m.channel() == ch);
    let m = m.ok_or_else(|| format!("no {} message in the tick", ch.topic()))?;
    m.write_json(out).map_err(|e| e.to_string())
}

/// The `/session/ticks` message of the raw ticks `raw` (the block, base64 in its JSON
/// envelope). Runs on the recorder's writer thread.
pub(crate) fn encode_block_message(raw: &[u8], out: &mut Vec<u8>) -> Result<(), String> {
    let mut block = Vec::with_capacity(raw.len());
    let s = tick_block::encode_raw(raw, &mut block).map_err(|e| e.to_string())?;
    // Writing to a Vec cannot fail.
    let _ = write!(
        out,
        "{{\"first_tick\":{},\"ticks\":{},\"data\":\"",
        s.first_tick, s.ticks
    );
    let start = out.len();
    out.resize(
        start + base64::encoded_len(block.len(), true).unwrap_or(0),
        0,
    );
    let n = BASE64.encode_slice(&block, &mut out[start..]).unwrap_or(0);
    out.truncate(start + n);
    out.extend_from_slice(b"\"}");
    Ok(())
}

/// Reusable buffers of [`decode_block`].
#[derive(Debug, Default)]
pub(crate) struct BlockScratch {
    bytes: Vec<u8>,
    block: tick_block::Scratch,
}

/// The block envelope, borrowing its base64 (which has no escapes to copy out).
#[derive(Deserialize)]
struct TickBlockRef<'a> {
    first_tick: u64,
    ticks: u32,
    #[serde(borrow)]
    data: std::borrow::Cow<'a, str>,
}

/// The envelope exactly as [`encode_block_message`] writes it, `{"first_tick":N,"ticks":n,
/// "data":"…"}`, read without a JSON parser: (first tick, ticks, the base64). `None` for any
/// other text, which the JSON parser then reads (and names what is wrong with it).
fn written_envelope(data: &[u8]) -> Option<(u64, u32, &[u8])> {
    let (first_tick, rest) = json_integer(data.strip_prefix(b"{\"first_tick\":")?)?;
    let (ticks, rest) = json_integer(rest.strip_prefix(b",\"ticks\":")?)?;
    let b64 = rest.strip_prefix(b",\"data\":\"")?.strip_suffix(b"\"}")?;
    Some((first_tick, u32::try_from(ticks).ok()?, b64))
}

/// A non-negative JSON integer at the start of `s` (no sign, no leading zero), and the rest.
fn json_integer(s: &[u8]) -> Option<(u64, &[u8])> {
    let digits = s.iter().take_while(|b| b.is_ascii_digit()).count();
    if digits == 0 || (digits > 1 && s[0] == b'0') {
        return None;
    }
    let mut v = 0u64;
    for &b in &s[..digits] {
        v = v.checked_mul(10)?.checked_add(u64::from(b - b'0'))?;
    }
    Some((v, &s[digits..]))
}

/// Reads a `/session/ticks` envelope, its data decoded into `bytes`: (first tick, ticks).
fn read_envelope(data: &[u8], bytes: &mut Vec<u8>) -> Result<(u64, u32), String> {
    bytes.clear();
    // The base64 alphabet has no character a JSON string escapes, so when the written
    // envelope's data decodes, it is the string a JSON parser reads (scanning it for escapes
    // was 4% of a whole-process replay). Anything else goes through the parser.
    if let Some((first_tick, ticks, b64)) = written_envelope(data) {
        if BASE64.decode_vec(b64, bytes).is_ok() {
            return Ok((first_tick, ticks));
        }
        bytes.clear();
    }
    let msg: TickBlockRef<'_> = serde_json::from_slice(data).map_err(|e| e.to_string())?;
    BASE64
        .decode_vec(msg.data.as_bytes(), bytes)
        .map_err(|e| format!("data is not base64: {e}"))?;
    Ok((msg.first_tick, msg.ticks))
}

/// Decodes a `/session/ticks` message into `out`; the error says why it does not decode.
pub(crate) fn decode_block(
    data: &[u8],
    scratch: &mut BlockScratch,
    out: &mut Vec<BlockTick>,
) -> Result<(), String> {
    let (first_tick, ticks) = read_envelope(data, &mut scratch.bytes)?;
    tick_block::decode_with(&scratch.bytes, &mut scratch.block, out).map_err(|e| e.to_string())?;
    let first = out.first().map(|t| t.input.tick);
    if out.len() != ticks as usize || (first.is_some() && first != Some(first_tick)) {
        return Err(format!(
            "the message says {ticks} ticks from tick {first_tick}, the block holds {} from tick {}",
            out.len(),
            first.map_or("-".to_string(), |t| t.to_string())
        ));
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use tandem_session::{TickInput, TickOutput};

    /// What the JSON parser alone makes of an envelope: (first tick, ticks, data decoded).
    fn parsed(data: &[u8]) -> Result<(u64, u32, Vec<u8>), String> {
        let msg: TickBlockRef<'_> = serde_json::from_slice(data).map_err(|e| e.to_string())?;
        let mut bytes = vec![];
        BASE64
            .decode_vec(msg.data.as_bytes(), &mut bytes)
            .map_err(|e| format!("data is not base64: {e}"))?;
        Ok((msg.first_tick, msg.ticks, bytes))
    }

    #[test]
    fn envelopes_read_without_the_parser_are_what_the_parser_reads() {
        let b64 = BASE64.encode(b"block bytes \xfb\xef\xbe\xff\xfe\xff: base64 with + and /");
        assert!(b64.contains('/') && b64.contains('+'), "{b64}");
        let cases = [
            format!(r#"{{"first_tick":120,"ticks":50,"data":"{b64}"}}"#),
            r#"{"first_tick":0,"ticks":0,"data":""}"#.to_string(),
            format!(r#"{{ "first_tick":120,"ticks":50,"data":"{b64}"}}"#),
            format!(r#"{{"ticks":50,"first_tick":120,"data":"{b64}"}}"#),
            format!(
                r#"{{"first_tick":120,"ticks":50,"data":"{}"}}"#,
                b64.replace('/', "\\/")
            ),
            format!(r#"{{"first_tick":0120,"ticks":50,"data":"{b64}"}}"#),
            format!(r#"{{"first_tick":120,"ticks":5000000000,"data":"{b64}"}}"#),
            format!(r#"{{"first_tick":18446744073709551616,"ticks":1,"data":"{b64}"}}"#),
            format!(r#"{{"first_tick":120,"ticks":50,"data":"{b64}"}} "#),
            r#"{"first_tick":120,"ticks":50,"data":"ab\"cd"}"#.to_string(),
            r#"{"first_tick":120,"ticks":50,"data":"not base64!"}"#.to_string(),
            r#"{"first_tick":120,"ticks":50,"data":"AAAA"#.to_string(),
        ];
        for c in &cases {
            let mut bytes = vec![7];
            let got = read_envelope(c.as_bytes(), &mut bytes).map(|(f, t)| (f, t, bytes));
            assert_eq!(got, parsed(c.as_bytes()), "{c}");
        }
        // The first two are read without the parser, the rest by it.
        let fast: Vec<bool> = cases
            .iter()
            .map(|c| written_envelope(c.as_bytes()).is_some())
            .collect();
        assert_eq!(&fast[..3], &[true, true, false]);
    }

    #[test]
    fn the_written_envelope_is_read_without_the_parser() {
        let mut raw = vec![];
        let (input, output) = (TickInput::default(), TickOutput::default());
        tick_block::push_raw(&mut raw, 5, &input, &output).unwrap();
        let mut msg = vec![];
        encode_block_message(&raw, &mut msg).unwrap();
        let (first_tick, ticks, _) = written_envelope(&msg).unwrap();
        assert_eq!((first_tick, ticks), (0, 1));
        let mut bytes = vec![];
        let got = read_envelope(&msg, &mut bytes).map(|(f, t)| (f, t, bytes));
        assert_eq!(got, parsed(&msg));
    }
}
