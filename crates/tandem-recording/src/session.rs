//! The session recording contract: which topics a Tandem session writes, with which schemas,
//! and how a recording is read back tick by tick.
//!
//! | topic | schema | content |
//! |---|---|---|
//! | `/session/info` | `tandem.SessionInfo.v1` | once, at time 0: config, seed, scene digest, object, versions |
//! | `/device/pose` | `tandem.DevicePose.v1` | every input, exactly as received (the replayer feeds these) |
//! | `/plan/topological` | `tandem.TopologicalPlan.v1` | each new plan: steps, strategies, cost |
//! | `/plan/geometric` | `tandem.GeometricPlan.v1` | each new plan: milestones, step paths, trees, random configurations |
//! | `/guidance/torsor` | `tandem.Guidance.v1` | every tick |
//! | `/authority/weight` | `tandem.Authority.v1` | every tick |
//! | `/intent/estimate` | `tandem.Intent.v1` | every tick |
//! | `/scene/obstacles` | `tandem.Obstacles.v1` | every tick: moving obstacle poses |
//! | `/monitor/events` | `tandem.Event.v1` | each event |
//!
//! Within a tick the input comes first, then the outputs in
//! [`tandem_session::digest::OUTPUT_TOPICS`] order; every message carries its `tick`. The
//! scene file (`scene/<name>`) and its meshes (`scene/<mesh path>`) are attachments; the
//! metadata record `session` repeats the key facts, and `session_end` holds the closing
//! counters. A recording alone is enough to rebuild and replay its session.

use crate::error::RecordingError;
use crate::reader::{RawMessage, RecordingReader};
use crate::writer::{Recorder, RecorderOptions, Topic};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::Path;
use tandem_session::digest::{OUTPUT_TOPICS, OutputDigest};
use tandem_session::io::{
    AuthorityMsg, EventMsg, GeometricPlanMsg, GuidanceMsg, IntentMsg, ObstaclesMsg,
    TopologicalPlanMsg,
};
use tandem_session::{TickInput, TickOutput};

/// Version of the session recording layout (bumped with any schema change).
pub const SCHEMA_VERSION: u32 = 1;

/// Topic names.
pub mod topics {
    /// Session description, once.
    pub const SESSION_INFO: &str = "/session/info";
    /// Inputs.
    pub const DEVICE_POSE: &str = "/device/pose";
    /// New topological plans.
    pub const PLAN_TOPOLOGICAL: &str = "/plan/topological";
    /// New geometric plans.
    pub const PLAN_GEOMETRIC: &str = "/plan/geometric";
    /// Guidance torsor.
    pub const GUIDANCE: &str = "/guidance/torsor";
    /// Authority weight.
    pub const AUTHORITY: &str = "/authority/weight";
    /// Intent estimate.
    pub const INTENT: &str = "/intent/estimate";
    /// Moving obstacles.
    pub const OBSTACLES: &str = "/scene/obstacles";
    /// Events.
    pub const EVENTS: &str = "/monitor/events";
    /// Every topic, sorted.
    pub const ALL: [&str; 9] = [
        AUTHORITY,
        DEVICE_POSE,
        GUIDANCE,
        INTENT,
        EVENTS,
        PLAN_GEOMETRIC,
        PLAN_TOPOLOGICAL,
        OBSTACLES,
        SESSION_INFO,
    ];
}

/// `/session/info`: what is needed to rebuild and replay the session.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SessionInfo {
    /// [`SCHEMA_VERSION`] of the writer.
    pub schema_version: u32,
    /// Tandem version (Cargo package version).
    pub tandem_version: String,
    /// Git revision of the build, or `unknown`.
    pub git_revision: String,
    /// Scene name.
    pub scene_name: String,
    /// Attachment holding the scene file (`scene/<file name>`).
    pub scene_attachment: String,
    /// SHA-256 of the scene and its meshes.
    pub scene_digest: String,
    /// Manipulated object.
    pub object: String,
    /// Seed of the session.
    pub seed: u64,
    /// Tick rate, Hz.
    pub rate_hz: f64,
    /// `sim` or `udp`.
    pub device: String,
    /// The full session configuration (a `tandem_session::SessionConfig`).
    pub config: serde_json::Value,
    /// The operator script of a simulated session (an `OperatorScript`), if any.
    pub script: Option<serde_json::Value>,
    /// Free labels (study, participant, condition, trial…), sorted by key.
    pub labels: BTreeMap<String, String>,
}

/// The typed topic handles of a session recording.
pub struct SessionRecorder<W: Write + Seek> {
    rec: Recorder<W>,
    pose: Topic<TickInput>,
    topo: Topic<TopologicalPlanMsg>,
    geo: Topic<GeometricPlanMsg>,
    guidance: Topic<GuidanceMsg>,
    authority: Topic<AuthorityMsg>,
    intent: Topic<IntentMsg>,
    obstacles: Topic<ObstaclesMsg>,
    events: Topic<EventMsg>,
    last_ns: u64,
    ticks: u64,
}

/// Session time (s) to MCAP log time (ns); non-finite or negative times map to 0.
pub fn to_ns(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e9).round() as u64
    } else {
        0
    }
}

impl SessionRecorder<std::io::BufWriter<std::fs::File>> {
    /// Creates the file and writes the session header (info, attachments, metadata).
    pub fn create(
        path: impl AsRef<Path>,
        options: RecorderOptions,
        info: &SessionInfo,
        attachments: &[(String, Vec<u8>)],
    ) -> Result<Self, RecordingError> {
        let rec = Recorder::create(path, options)?;
        Self::start(rec, info, attachments)
    }
}

impl<W: Write + Seek> SessionRecorder<W> {
    /// Starts a session recording on an open recorder.
    pub fn start(
        mut rec: Recorder<W>,
        info: &SessionInfo,
        attachments: &[(String, Vec<u8>)],
    ) -> Result<Self, RecordingError> {
        let info_topic =
            rec.register_topic::<SessionInfo>(topics::SESSION_INFO, "tandem.SessionInfo.v1")?;
        let pose = rec.register_topic(topics::DEVICE_POSE, "tandem.DevicePose.v1")?;
        let topo = rec.register_topic(topics::PLAN_TOPOLOGICAL, "tandem.TopologicalPlan.v1")?;
        let geo = rec.register_topic(topics::PLAN_GEOMETRIC, "tandem.GeometricPlan.v1")?;
        let guidance = rec.register_topic(topics::GUIDANCE, "tandem.Guidance.v1")?;
        let authority = rec.register_topic(topics::AUTHORITY, "tandem.Authority.v1")?;
        let intent = rec.register_topic(topics::INTENT, "tandem.Intent.v1")?;
        let obstacles = rec.register_topic(topics::OBSTACLES, "tandem.Obstacles.v1")?;
        let events = rec.register_topic(topics::EVENTS, "tandem.Event.v1")?;
        for (name, bytes) in attachments {
            let media = if name.ends_with(".toml") {
                "application/toml"
            } else if name.ends_with(".obj") {
                "model/obj"
            } else if name.ends_with(".stl") {
                "model/stl"
            } else {
                "application/octet-stream"
            };
            rec.attach(name, media, bytes, 0)?;
        }
        // The info message after the attachments: a streaming reader has the scene by the time
        // it reaches /session/info.
        rec.write(&info_topic, 0, 0, info)?;
        let mut meta = BTreeMap::new();
        meta.insert("schema_version".into(), info.schema_version.to_string());
        meta.insert("tandem_version".into(), info.tandem_version.clone());
        meta.insert("git_revision".into(), info.git_revision.clone());
        meta.insert("scene".into(), info.scene_name.clone());
        meta.insert("scene_digest".into(), info.scene_digest.clone());
        meta.insert("object".into(), info.object.clone());
        meta.insert("seed".into(), info.seed.to_string());
        meta.insert("device".into(), info.device.clone());
        for (k, v) in &info.labels {
            meta.insert(format!("label.{k}"), v.clone());
        }
        rec.metadata("session", meta)?;
        Ok(SessionRecorder {
            rec,
            pose,
            topo,
            geo,
            guidance,
            authority,
            intent,
            obstacles,
            events,
            last_ns: 0,
            ticks: 0,
        })
    }

    /// Records one tick: the input, then every output.
    pub fn record_tick(
        &mut self,
        input: &TickInput,
        out: &TickOutput,
    ) -> Result<(), RecordingError> {
        // Log times never go backwards, even for a rejected input with a wild timestamp.
        let ns = to_ns(out.time).max(self.last_ns);
        self.last_ns = ns;
        let tick = input.tick;
        self.rec.write(&self.pose, tick, ns, input)?;
        if let Some(p) = &out.topological_plan {
            self.rec.write(&self.topo, tick, ns, p)?;
        }
        if let Some(p) = &out.geometric_plan {
            self.rec.write(&self.geo, tick, ns, p)?;
        }
        self.rec.write(&self.guidance, tick, ns, &out.guidance)?;
        self.rec.write(&self.authority, tick, ns, &out.authority)?;
        self.rec.write(&self.intent, tick, ns, &out.intent)?;
        self.rec.write(&self.obstacles, tick, ns, &out.obstacles)?;
        for e in &out.events {
            self.rec.write(&self.events, tick, ns, e)?;
        }
        self.ticks += 1;
        Ok(())
    }

    /// Ticks recorded so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Writes the closing counters as the `session_end` metadata record and closes the file.
    pub fn finish(mut self, end: BTreeMap<String, String>) -> Result<W, RecordingError> {
        self.rec.metadata("session_end", end)?;
        self.rec.finish()
    }
}

/// One tick read back from a recording: the input and the recorded outputs' JSON per topic.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordedTick {
    /// Tick index.
    pub tick: u64,
    /// Log time, ns.
    pub log_time_ns: u64,
    /// The input as recorded.
    pub input: Option<TickInput>,
    /// Output messages as (topic, JSON bytes), in file order.
    pub outputs: Vec<(String, Vec<u8>)>,
}

impl RecordedTick {
    /// Output messages of one topic.
    pub fn topic<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = &'a [u8]> + 'a {
        self.outputs
            .iter()
            .filter(move |(t, _)| t == topic)
            .map(|(_, b)| b.as_slice())
    }
}

/// Streams a session recording tick by tick (memory does not grow with its length).
pub struct SessionReader {
    reader: RecordingReader,
    info: SessionInfo,
    pending: Option<RawMessage>,
    deferred: Option<RecordingError>,
    done: bool,
}

impl SessionReader {
    /// Opens a recording and reads its `/session/info`. Refuses another schema version with
    /// an error that names both versions.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, RecordingError> {
        let path = path.as_ref();
        let mut reader = RecordingReader::open(path)?;
        let not_session = || RecordingError::Schema {
            path: path.to_path_buf(),
            detail: "not a Tandem session recording: its first message is not /session/info"
                .to_string(),
        };
        let m = match reader.next() {
            Some(m) => m?,
            None => return Err(not_session()),
        };
        if &*m.topic != topics::SESSION_INFO {
            return Err(not_session());
        }
        let v: serde_json::Value = m.decode()?;
        let version = v.get("schema_version").and_then(|x| x.as_u64());
        if version != Some(u64::from(SCHEMA_VERSION)) {
            return Err(RecordingError::Schema {
                path: path.to_path_buf(),
                detail: format!(
                    "recording has session schema version {}, this Tandem reads version {SCHEMA_VERSION}; replay it with the Tandem version that wrote it (see its /session/info tandem_version)",
                    version.map_or("?".to_string(), |v| v.to_string())
                ),
            });
        }
        let info = m.decode::<SessionInfo>()?;
        let pending = None;
        Ok(SessionReader {
            reader,
            info,
            pending,
            deferred: None,
            done: false,
        })
    }

    /// The session description.
    pub fn info(&self) -> &SessionInfo {
        &self.info
    }

    /// The underlying reader (attachments and metadata seen so far, counters).
    pub fn raw(&self) -> &RecordingReader {
        &self.reader
    }

    /// Attachment bytes by name (the scene and its meshes are written before any tick).
    pub fn attachment(&self, name: &str) -> Option<&[u8]> {
        self.reader
            .attachments()
            .iter()
            .find(|a| a.name == name)
            .map(|a| a.data.as_slice())
    }

    /// The next tick, `None` at the end. A damaged tail gives an error after every complete
    /// tick before it was returned (the tick cut by the damage is dropped).
    pub fn next_tick(&mut self) -> Result<Option<RecordedTick>, RecordingError> {
        if let Some(e) = self.deferred.take() {
            self.done = true;
            return Err(e);
        }
        if self.done {
            return Ok(None);
        }
        let mut cur: Option<RecordedTick> = None;
        loop {
            let m = match self.pending.take() {
                Some(m) => m,
                None => match self.reader.next() {
                    None => {
                        self.done = true;
                        return Ok(cur);
                    }
                    Some(Err(e)) => {
                        // The tick being assembled may be incomplete: drop it, report damage.
                        self.done = true;
                        return Err(e);
                    }
                    Some(Ok(m)) => m,
                },
            };
            if &*m.topic == topics::SESSION_INFO {
                continue;
            }
            let tick = m.tick().unwrap_or(0);
            if let Some(c) = &mut cur {
                if c.tick != tick || &*m.topic == topics::DEVICE_POSE {
                    self.pending = Some(m);
                    return Ok(cur);
                }
                c.outputs.push((m.topic.to_string(), m.data));
                continue;
            }
            let mut c = RecordedTick {
                tick,
                log_time_ns: m.log_time_ns,
                ..Default::default()
            };
            if &*m.topic == topics::DEVICE_POSE {
                c.input = Some(m.decode()?);
            } else {
                c.outputs.push((m.topic.to_string(), m.data));
            }
            cur = Some(c);
        }
    }
}

/// The digest of a recording's output stream, as [`OutputDigest`] computes it for a live or
/// replayed session (same topics, same order, same bytes).
pub fn digest_outputs(tick: &RecordedTick, digest: &mut OutputDigest) {
    for topic in OUTPUT_TOPICS {
        for bytes in tick.topic(topic) {
            digest.add_json(topic, bytes);
        }
    }
}
