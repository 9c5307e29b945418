//! `/session/ticks` (schema v2): the session's inputs and outputs, a block of consecutive
//! ticks per message ([`tandem_session::tick_block`]), and the human-readable channels beside
//! it at a lower rate.
//!
//! A block message is JSON, `{"first_tick":N,"ticks":n,"data":"<base64>"}`, so that every
//! channel of a recording stays JSON with a JSON Schema (the official Python reader, `rerun
//! mcap` and Foxglove open it as they open the others). A block holds at most
//! [`BLOCK_TICKS`] ticks or [`BLOCK_SPAN_NS`] of session time, and is written before any
//! `/session/loop` message and when the recording closes, so a crash loses at most one
//! block more than the chunk interval.
//!
//! The v1 channels (`/device/pose`, `/guidance/torsor`, `/authority/weight`,
//! `/intent/estimate`, `/scene/obstacles`) are written for the first tick of every
//! [`MIRROR_PERIOD_NS`] of session time, and plans and events every time, right after the
//! block holding their tick: a *mirror* for people and tools that read JSON. Tandem reads the
//! blocks only.

use base64::Engine;
use base64::engine::general_purpose::STANDARD as BASE64;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::io::Write;
use tandem_session::channel::{Multiplicity, OutputChannel};
use tandem_session::tick_block::{self, BlockTick, BlockWriter};
use tandem_session::{TickInput, TickOutput};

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

/// Which channel a held-back mirror message goes on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum MirrorChannel {
    /// `/device/pose`.
    Input,
    /// An output channel.
    Output(OutputChannel),
}

/// One mirror message held back until its block is written.
#[derive(Clone, Debug)]
pub(crate) struct Mirror {
    pub channel: MirrorChannel,
    pub tick: u64,
    pub log_time_ns: u64,
    pub json: std::ops::Range<usize>,
}

/// The ticks of the open block and the mirror messages waiting for it; every buffer is
/// reused from block to block.
#[derive(Debug, Default)]
pub(crate) struct BlockBuffer {
    block: BlockWriter,
    first: Option<(u64, u64)>,
    bytes: Vec<u8>,
    /// The JSON of the block message.
    pub message: Vec<u8>,
    /// Mirror messages, in the order they go after the block.
    pub mirrors: Vec<Mirror>,
    /// Their JSON.
    pub mirror_bytes: Vec<u8>,
    mirror_bucket: Option<u64>,
}

impl BlockBuffer {
    /// Adds a tick; true when the block is full and must be written.
    pub fn push(
        &mut self,
        ns: u64,
        input: &TickInput,
        out: &TickOutput,
    ) -> serde_json::Result<bool> {
        let (_, first_ns) = *self.first.get_or_insert((input.tick, ns));
        self.block.push(ns, input, out)?;
        let bucket = ns / MIRROR_PERIOD_NS;
        let full_mirror = self.mirror_bucket != Some(bucket);
        if full_mirror {
            self.mirror_bucket = Some(bucket);
            self.hold(MirrorChannel::Input, input.tick, ns, input)?;
        }
        for m in out.messages() {
            let ch = m.channel();
            if full_mirror || ch.multiplicity() != Multiplicity::EveryTick {
                self.hold(MirrorChannel::Output(ch), input.tick, ns, &m)?;
            }
        }
        Ok(self.block.len() >= BLOCK_TICKS || ns.saturating_sub(first_ns) >= BLOCK_SPAN_NS)
    }

    fn hold(
        &mut self,
        channel: MirrorChannel,
        tick: u64,
        log_time_ns: u64,
        v: &impl Serialize,
    ) -> serde_json::Result<()> {
        let start = self.mirror_bytes.len();
        serde_json::to_writer(&mut self.mirror_bytes, v)?;
        self.mirrors.push(Mirror {
            channel,
            tick,
            log_time_ns,
            json: start..self.mirror_bytes.len(),
        });
        Ok(())
    }

    /// Closes the open block: its message goes to [`Self::message`], and the (first tick,
    /// log time) it is written at is returned; `None` when no tick is open. The mirrors stay
    /// until [`Self::clear_mirrors`].
    pub fn close(&mut self) -> Option<(u64, u64)> {
        let (first_tick, first_ns) = self.first.take()?;
        let ticks = self.block.len();
        self.bytes.clear();
        self.block.finish(&mut self.bytes);
        self.message.clear();
        // Writing to a Vec cannot fail.
        let _ = write!(
            self.message,
            "{{\"first_tick\":{first_tick},\"ticks\":{ticks},\"data\":\""
        );
        let start = self.message.len();
        self.message.resize(
            start + base64::encoded_len(self.bytes.len(), true).unwrap_or(0),
            0,
        );
        let n = BASE64
            .encode_slice(&self.bytes, &mut self.message[start..])
            .unwrap_or(0);
        self.message.truncate(start + n);
        self.message.extend_from_slice(b"\"}");
        Some((first_tick, first_ns))
    }

    /// Forgets the mirrors (after they were written).
    pub fn clear_mirrors(&mut self) {
        self.mirrors.clear();
        self.mirror_bytes.clear();
    }
}

/// Why a block message does not decode.
pub(crate) fn decode_block(data: &[u8], out: &mut Vec<BlockTick>) -> Result<(), String> {
    let msg: TickBlockMsg = serde_json::from_slice(data).map_err(|e| e.to_string())?;
    let bytes = BASE64
        .decode(msg.data.as_bytes())
        .map_err(|e| format!("data is not base64: {e}"))?;
    tick_block::decode(&bytes, out).map_err(|e| e.to_string())?;
    let first = out.first().map(|t| t.input.tick);
    if out.len() != msg.ticks as usize || (first.is_some() && first != Some(msg.first_tick)) {
        return Err(format!(
            "the message says {} ticks from tick {}, the block holds {} from tick {}",
            msg.ticks,
            msg.first_tick,
            out.len(),
            first.map_or("-".to_string(), |t| t.to_string())
        ));
    }
    Ok(())
}
