//! A fingerprint of an output stream: SHA-256 over every output message's JSON, in tick order
//! and, within a tick, in the fixed topic order of [`OUTPUT_TOPICS`]. The recorder writes the
//! same JSON, so a recording's digest can be recomputed from the file and compared with a
//! replay's.

use crate::io::TickOutput;
use serde::Serialize;
use sha2::{Digest, Sha256};

/// Output topics in digest order.
pub const OUTPUT_TOPICS: [&str; 7] = [
    "/plan/topological",
    "/plan/geometric",
    "/guidance/torsor",
    "/authority/weight",
    "/intent/estimate",
    "/scene/obstacles",
    "/monitor/events",
];

/// Running digest of an output stream.
#[derive(Clone, Default)]
pub struct OutputDigest {
    hasher: Sha256,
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
        self.hasher.update((topic.len() as u32).to_le_bytes());
        self.hasher.update(topic.as_bytes());
        self.hasher.update((json.len() as u64).to_le_bytes());
        self.hasher.update(json);
        self.messages += 1;
    }

    /// Adds one message of `topic`, serialising it.
    pub fn add<T: Serialize>(&mut self, topic: &str, msg: &T) {
        let mut buf = std::mem::take(&mut self.scratch);
        buf.clear();
        if serde_json::to_writer(&mut buf, msg).is_ok() {
            self.add_json(topic, &buf);
        }
        self.scratch = buf;
    }

    /// Adds every output message of one tick, in [`OUTPUT_TOPICS`] order.
    pub fn add_tick(&mut self, out: &TickOutput) {
        if let Some(p) = &out.topological_plan {
            self.add(OUTPUT_TOPICS[0], p);
        }
        if let Some(p) = &out.geometric_plan {
            self.add(OUTPUT_TOPICS[1], p);
        }
        self.add(OUTPUT_TOPICS[2], &out.guidance);
        self.add(OUTPUT_TOPICS[3], &out.authority);
        self.add(OUTPUT_TOPICS[4], &out.intent);
        self.add(OUTPUT_TOPICS[5], &out.obstacles);
        for e in &out.events {
            self.add(OUTPUT_TOPICS[6], e);
        }
    }

    /// Messages digested so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// The hex digest so far.
    pub fn hex(&self) -> String {
        self.hasher
            .clone()
            .finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }
}
