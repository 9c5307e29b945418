//! A fingerprint of an output stream: XXH3-128 over every output message's *wire form*
//! ([`OutputMessage::write_wire`]: the words a recording's tick block holds for an every-tick
//! message, the JSON for a plan or an event), in tick order and, within a tick, in the
//! channel order of [`OutputChannel::ALL`] ([`TickOutput::messages`]). Each message enters as
//! its channel's index, its length and its bytes.
//!
//! The wire form is exact: two streams have the same digest when their messages are equal
//! bit for bit (NaN payloads and −0 included). It is what a schema v2 recording stores, so a
//! recording's digest is recomputed from its blocks without encoding any JSON, and a live,
//! recorded or replayed session digest the same way (issue 17: JSON encoding was 45 % of a
//! whole-process replay). The digest guards against accidents (a change that alters outputs),
//! not adversaries, so a fast non-cryptographic hash does; 128 bits make an accidental
//! collision out of reach.

use crate::channel::{OutputChannel, OutputMessage};
use crate::io::TickOutput;
use xxhash_rust::xxh3::Xxh3Default;

/// Output topics in digest order (the topics of [`OutputChannel::ALL`]).
pub const OUTPUT_TOPICS: [&str; OutputChannel::COUNT] = {
    let mut t = [""; OutputChannel::COUNT];
    let mut i = 0;
    while i < OutputChannel::ALL.len() {
        t[i] = OutputChannel::ALL[i].topic();
        i += 1;
    }
    t
};

/// Running digest of an output stream.
#[derive(Clone, Default)]
pub struct OutputDigest {
    hasher: Xxh3Default,
    messages: u64,
    scratch: Vec<u8>,
}

impl std::fmt::Debug for OutputDigest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OutputDigest")
            .field("messages", &self.messages)
            .finish()
    }
}

impl OutputDigest {
    /// An empty digest.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one message of `channel` given as its wire form.
    pub fn add_wire(&mut self, channel: OutputChannel, wire: &[u8]) {
        self.hasher.update(&[channel.index() as u8]);
        self.hasher.update(&(wire.len() as u64).to_le_bytes());
        self.hasher.update(wire);
        self.messages += 1;
    }

    /// Adds `messages` messages given as consecutive frames ([`push_frame`]): the same as
    /// [`add_wire`](Self::add_wire) of each, in one call.
    pub fn add_frames(&mut self, frames: &[u8], messages: u64) {
        self.hasher.update(frames);
        self.messages += messages;
    }

    /// Adds one message, encoding its wire form. A plan or event that does not serialise (a
    /// non-string map key; never one of Tandem's) is digested as its error text, so that it
    /// still changes the digest.
    pub fn add(&mut self, m: &OutputMessage<'_>) {
        let mut buf = std::mem::take(&mut self.scratch);
        buf.clear();
        if let Err(e) = m.write_wire(&mut buf) {
            buf.clear();
            buf.extend_from_slice(format!("unserialisable: {e}").as_bytes());
        }
        self.add_wire(m.channel(), &buf);
        self.scratch = buf;
    }

    /// Adds every output message of one tick, in [`OutputChannel::ALL`] order.
    pub fn add_tick(&mut self, out: &TickOutput) {
        for m in out.messages() {
            self.add(&m);
        }
    }

    /// Messages digested so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// The hex digest so far.
    pub fn hex(&self) -> String {
        format!("{:032x}", self.hasher.digest128())
    }
}

/// Appends one message to `buf` as the digest frames it (its channel's index as a byte, its
/// length as a little-endian `u64`, then the bytes `write` appends); returns where the bytes
/// are. On an error `buf` is left as it was.
pub fn push_frame(
    buf: &mut Vec<u8>,
    channel: OutputChannel,
    write: impl FnOnce(&mut Vec<u8>) -> serde_json::Result<()>,
) -> serde_json::Result<std::ops::Range<usize>> {
    let at = buf.len();
    buf.push(channel.index() as u8);
    buf.extend_from_slice(&[0; 8]);
    if let Err(e) = write(buf) {
        buf.truncate(at);
        return Err(e);
    }
    let len = (buf.len() - at - 9) as u64;
    buf[at + 1..at + 9].copy_from_slice(&len.to_le_bytes());
    Ok(at + 9..buf.len())
}
