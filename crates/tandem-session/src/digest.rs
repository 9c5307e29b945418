//! A fingerprint of an output stream: XXH3-128 over every output message's JSON, in tick order
//! and, within a tick, in the channel order of [`OutputChannel::ALL`]
//! ([`TickOutput::messages`]). The recorder writes the same JSON, so a recording's digest can
//! be recomputed from the file and compared with a replay's.
//!
//! The digest guards against accidents (a change that alters outputs), not adversaries, so a
//! fast non-cryptographic hash does: XXH3 runs at memory speed where SHA-256 took 41 % of a
//! whole-process replay (issue 17). 128 bits make an accidental collision out of reach.

use crate::channel::OutputChannel;
use crate::io::TickOutput;
use serde::Serialize;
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

    /// Adds one message of `topic` given as its JSON bytes.
    pub fn add_json(&mut self, topic: &str, json: &[u8]) {
        self.hasher.update(&(topic.len() as u32).to_le_bytes());
        self.hasher.update(topic.as_bytes());
        self.hasher.update(&(json.len() as u64).to_le_bytes());
        self.hasher.update(json);
        self.messages += 1;
    }

    /// Adds one message of `topic`, serialising it. A message that does not serialise (a
    /// non-string map key; never one of Tandem's) is digested as its error text, so that it
    /// still changes the digest.
    pub fn add<T: Serialize>(&mut self, topic: &str, msg: &T) {
        let mut buf = std::mem::take(&mut self.scratch);
        buf.clear();
        if let Err(e) = serde_json::to_writer(&mut buf, msg) {
            buf.clear();
            buf.extend_from_slice(format!("unserialisable: {e}").as_bytes());
        }
        self.add_json(topic, &buf);
        self.scratch = buf;
    }

    /// Adds every output message of one tick, in [`OutputChannel::ALL`] order.
    pub fn add_tick(&mut self, out: &TickOutput) {
        for m in out.messages() {
            self.add(m.topic(), &m);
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
