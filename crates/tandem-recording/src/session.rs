//! The session recording contract (the topics, the header, reading back tick by tick): the
//! crate documentation describes it.

use crate::loop_timing::{LOOP_TIMING_SCHEMA, LOOP_TIMING_TOPIC, LoopTiming};
use crate::ticks::{TICKS_SCHEMA, TICKS_TOPIC, TickAssembler, TickBlockMsg, TickChannels};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::ops::ControlFlow;
use std::path::Path;
use tandem_mcap::{
    RawMessage, Recorder, RecorderOptions, RecordingError, RecordingReader, Stream, Topic, Untyped,
};
use tandem_model::Scene;
use tandem_session::tick_block::{self, BlockTick};
use tandem_session::{BoxError, TickSink};
use tandem_session::{INPUT, OutputChannel, TickDecoder};
use tandem_session::{
    OperatorScript, SessionConfig, SessionCounters, SessionError, TickInput, TickOutput,
};

/// Version of the session recording layout (bumped with any schema change). Version 2 holds
/// the ticks in `/session/ticks` blocks ([`crate::TickBlockMsg`]); version 1 had one JSON message per
/// channel and tick, and is still read.
pub const SCHEMA_VERSION: u32 = 2;

/// The oldest layout version this Tandem reads.
pub const OLDEST_SCHEMA_VERSION: u32 = 1;

/// Schema of `/session/info`.
pub const SESSION_INFO_SCHEMA: &str = "tandem.SessionInfo.v1";

/// Topic names (those of the input and output channels come from [`tandem_session::OutputChannel`]).
pub mod topics {
    use tandem_session::{INPUT, OutputChannel};

    /// Session description, once.
    pub const SESSION_INFO: &str = "/session/info";
    /// Inputs.
    pub const DEVICE_POSE: &str = INPUT.topic;
    /// New topological plans.
    pub const PLAN_TOPOLOGICAL: &str = OutputChannel::TopologicalPlan.topic();
    /// New geometric plans.
    pub const PLAN_GEOMETRIC: &str = OutputChannel::GeometricPlan.topic();
    /// Guidance torsor.
    pub const GUIDANCE: &str = OutputChannel::Guidance.topic();
    /// Authority weight.
    pub const AUTHORITY: &str = OutputChannel::Authority.topic();
    /// Intent estimate.
    pub const INTENT: &str = OutputChannel::Intent.topic();
    /// Moving obstacles.
    pub const OBSTACLES: &str = OutputChannel::Obstacles.topic();
    /// Events.
    pub const EVENTS: &str = OutputChannel::Events.topic();
    /// Loop timing of a live run (outside the outputs).
    pub const SESSION_LOOP: &str = crate::loop_timing::LOOP_TIMING_TOPIC;
    /// The blocks of ticks (schema v2).
    pub const SESSION_TICKS: &str = crate::ticks::TICKS_TOPIC;
    /// Every topic a live run writes, sorted.
    pub const ALL: [&str; 11] = [
        AUTHORITY,
        DEVICE_POSE,
        GUIDANCE,
        INTENT,
        EVENTS,
        PLAN_GEOMETRIC,
        PLAN_TOPOLOGICAL,
        OBSTACLES,
        SESSION_INFO,
        SESSION_LOOP,
        SESSION_TICKS,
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

/// Who built the recorder of a session: written to `/session/info`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BuildStamp {
    /// Tandem version (Cargo package version).
    pub tandem_version: String,
    /// Git revision of the build, or `unknown`.
    pub git_revision: String,
}

/// The header of a session recording: `/session/info` and the attachments (the scene file as
/// `scene/<file name>`, each mesh as `scene/<mesh path>`).
#[derive(Clone, Debug, PartialEq)]
pub struct SessionHeader {
    /// `/session/info`.
    pub info: SessionInfo,
    /// Attachments as (name, bytes), the scene first.
    pub attachments: Vec<(String, Vec<u8>)>,
}

/// What a session recording is made of, before it starts.
#[derive(Clone, Copy, Debug)]
pub struct SessionSetup<'a> {
    /// The scene (its source and meshes are attached).
    pub scene: &'a Scene,
    /// Manipulated object.
    pub object: &'a str,
    /// Seed of the session.
    pub seed: u64,
    /// The device kind (`sim`, `udp`, …).
    pub device: &'a str,
    /// The session configuration.
    pub config: &'a SessionConfig,
    /// The operator script of a simulated session.
    pub script: Option<&'a OperatorScript>,
    /// Free labels.
    pub labels: &'a BTreeMap<String, String>,
    /// Who records.
    pub build: &'a BuildStamp,
}

/// The attachment name of a scene file: `scene/<file name>`. A built-in scene (its file is
/// written `<built-in NAME>`) is attached as `scene/NAME`.
pub fn scene_attachment_name(scene_file: &str) -> String {
    let builtin = scene_file
        .strip_prefix("<built-in ")
        .and_then(|r| r.strip_suffix('>'));
    let name = match builtin {
        Some(name) => name.to_string(),
        None => Path::new(scene_file)
            .file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "scene.toml".to_string()),
    };
    format!("scene/{name}")
}

impl SessionHeader {
    /// The header of a session set up as `s`.
    pub fn new(s: &SessionSetup<'_>) -> Result<SessionHeader, RecordingError> {
        let scene_attachment = scene_attachment_name(&s.scene.file);
        let mut attachments = vec![(scene_attachment.clone(), s.scene.source.as_bytes().to_vec())];
        for (name, bytes) in &s.scene.meshes {
            attachments.push((format!("scene/{name}"), bytes.clone()));
        }
        let info = SessionInfo {
            schema_version: SCHEMA_VERSION,
            tandem_version: s.build.tandem_version.clone(),
            git_revision: s.build.git_revision.clone(),
            scene_name: s.scene.name.clone(),
            scene_attachment,
            scene_digest: s.scene.digest.clone(),
            object: s.object.to_string(),
            seed: s.seed,
            rate_hz: s.config.rate_hz,
            device: s.device.to_string(),
            config: json_value("config", s.config)?,
            script: s.script.map(|sc| json_value("script", sc)).transpose()?,
            labels: s.labels.clone(),
        };
        Ok(SessionHeader { info, attachments })
    }
}

/// A part of `/session/info` as a JSON value.
fn json_value<T: Serialize>(what: &str, v: &T) -> Result<serde_json::Value, RecordingError> {
    serde_json::to_value(v).map_err(|source| RecordingError::Serialize {
        topic: topics::SESSION_INFO.to_string(),
        schema_name: format!("{SESSION_INFO_SCHEMA} ({what})"),
        source,
    })
}

/// Media type of an attachment, by file extension.
fn media_type(name: &str) -> &'static str {
    if name.ends_with(".toml") {
        "application/toml"
    } else if name.ends_with(".obj") {
        "model/obj"
    } else if name.ends_with(".stl") {
        "model/stl"
    } else {
        "application/octet-stream"
    }
}

/// Writes a session recording: the header, then the ticks in `/session/ticks` blocks with
/// their human-readable mirror ([`crate::ticks`]).
pub struct SessionRecorder<W: Write + Seek> {
    rec: Recorder<W>,
    /// `/session/ticks` and its mirror, made by a [`TickAssembler`] where the file is
    /// written.
    ticks_stream: Stream,
    /// The raw record of the tick being recorded (reused: it stops growing after the first
    /// ticks, so recording a tick allocates nothing).
    record: Vec<u8>,
    /// `/session/loop`, once registered.
    loop_timing: Option<Topic<LoopTiming>>,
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

impl<W: Write + Seek + Send + 'static> SessionRecorder<W> {
    /// Starts a session recording on an open recorder.
    pub fn start(
        mut rec: Recorder<W>,
        info: &SessionInfo,
        attachments: &[(String, Vec<u8>)],
    ) -> Result<Self, RecordingError> {
        let info_topic =
            rec.register_topic::<SessionInfo>(topics::SESSION_INFO, SESSION_INFO_SCHEMA)?;
        let input: Topic<TickInput> = rec.register_topic(INPUT.topic, &INPUT.schema_id())?;
        let outputs = OutputChannel::ALL
            .iter()
            .map(|ch| rec.register_with_schema(ch.topic(), &ch.spec().schema_id(), &ch.schema()))
            .collect::<Result<Vec<Topic<Untyped>>, _>>()?;
        let ticks_topic: Topic<TickBlockMsg> = rec.register_topic(TICKS_TOPIC, TICKS_SCHEMA)?;
        for (name, bytes) in attachments {
            rec.attach(name, media_type(name), bytes, 0)?;
        }
        // The info message after the attachments: a streaming reader has the scene by the time
        // it reaches /session/info.
        rec.write(&info_topic, 0, 0, info)?;
        rec.metadata("session", session_metadata(info))?;
        let channels = TickChannels {
            ticks: ticks_topic.channel_id(),
            input: input.channel_id(),
            outputs: outputs.iter().map(Topic::channel_id).collect(),
        };
        let ticks_stream = rec.add_stream(Box::new(TickAssembler::new(channels)))?;
        Ok(SessionRecorder {
            rec,
            ticks_stream,
            record: Vec::with_capacity(4096),
            loop_timing: None,
            last_ns: 0,
            ticks: 0,
        })
    }

    /// Registers `/session/loop` (a live runner does so before the first tick, so that the
    /// first window's message does not wait for a registration). Idempotent.
    pub fn register_loop_timing(&mut self) -> Result<(), RecordingError> {
        if self.loop_timing.is_none() {
            let topic = self
                .rec
                .register_topic::<LoopTiming>(LOOP_TIMING_TOPIC, LOOP_TIMING_SCHEMA)?;
            self.loop_timing = Some(topic);
        }
        Ok(())
    }

    /// Records one window of loop timing, after the outputs of its last tick (registering
    /// `/session/loop` first if needed). Not an output: see [`crate::loop_timing`].
    pub fn record_loop_timing(&mut self, m: &LoopTiming) -> Result<(), RecordingError> {
        self.register_loop_timing()?;
        self.write_block()?;
        let ns = to_ns(m.time).max(self.last_ns);
        self.last_ns = ns;
        if let Some(topic) = &self.loop_timing {
            self.rec.write(topic, m.tick, ns, m)?;
        }
        Ok(())
    }

    /// Records one tick: its raw record goes to the `/session/ticks` stream, whose
    /// assembler writes the tick's mirror messages and, when full, its block
    /// ([`crate::ticks`]). A tick without plans or events (nearly all) is written straight
    /// into the recorder's ring; the others are made here first (their JSON's length is
    /// known only once written).
    pub fn record_tick(
        &mut self,
        input: &TickInput,
        out: &TickOutput,
    ) -> Result<(), RecordingError> {
        // Log times never go backwards, even for a rejected input with a wild timestamp.
        let ns = to_ns(out.time).max(self.last_ns);
        self.last_ns = ns;
        match tick_block::raw_len_without_blobs(out) {
            Some(len) => self.rec.record_with(&self.ticks_stream, len, |b| {
                tick_block::write_raw_without_blobs(b, ns, input, out)
            })?,
            None => self.record_with_blobs(ns, input, out)?,
        }
        self.ticks += 1;
        Ok(())
    }

    /// Records a tick with plans or events: its raw record is made in a reused buffer, then
    /// handed over.
    fn record_with_blobs(
        &mut self,
        ns: u64,
        input: &TickInput,
        out: &TickOutput,
    ) -> Result<(), RecordingError> {
        self.record.clear();
        tick_block::push_raw(&mut self.record, ns, input, out).map_err(|source| {
            RecordingError::Serialize {
                topic: TICKS_TOPIC.to_string(),
                schema_name: TICKS_SCHEMA.to_string(),
                source,
            }
        })?;
        self.rec.record(&self.ticks_stream, &self.record)
    }

    /// Writes the open block (made on the writer thread).
    fn write_block(&mut self) -> Result<(), RecordingError> {
        self.rec.flush_stream(&self.ticks_stream)
    }

    /// Ticks recorded so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Writes the closing counters as the `session_end` metadata record and closes the file.
    pub fn finish(mut self, end: &crate::SessionEnd) -> Result<W, RecordingError> {
        self.write_block()?;
        self.rec.metadata(crate::SESSION_END, end.to_metadata())?;
        self.rec.finish()
    }
}

/// The `session` metadata record: the key facts of `/session/info`.
fn session_metadata(info: &SessionInfo) -> BTreeMap<String, String> {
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
    meta
}

/// One tick read back from a recording: the input and the recorded outputs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordedTick {
    /// Tick index.
    pub tick: u64,
    /// Log time, ns.
    pub log_time_ns: u64,
    /// The input as recorded.
    pub input: Option<TickInput>,
    /// Schema v1: the output messages as (topic, JSON bytes), in file order.
    json: Vec<(String, Vec<u8>)>,
    /// Schema v2: the block's wire fields of the outputs.
    wire: Option<Box<TickOutput>>,
    /// Schema v2: their messages' JSON, made on first need ([`Self::messages`]).
    encoded: std::cell::OnceCell<Vec<(String, Vec<u8>)>>,
    /// `/session/loop` messages recorded after this tick (JSON bytes): wall-clock timing,
    /// not an output (see [`crate::loop_timing`]).
    pub loop_timing: Vec<Vec<u8>>,
}

impl RecordedTick {
    /// Becomes the block's tick `b` (schema v2), keeping its own buffers; `b` is left with
    /// the storage of the output this tick held, for the next block.
    fn refill(&mut self, b: &mut BlockTick) {
        self.tick = b.input.tick;
        self.log_time_ns = b.log_time_ns;
        self.input = Some(b.input);
        self.json.clear();
        self.encoded = std::cell::OnceCell::new();
        self.loop_timing.clear();
        match &mut self.wire {
            Some(w) => std::mem::swap(&mut **w, &mut b.output),
            None => self.wire = Some(Box::new(std::mem::take(&mut b.output))),
        }
    }

    /// Adds a message of the tick other than its input: loop timing apart, outputs in order.
    fn push(&mut self, m: RawMessage) {
        if &*m.topic == topics::SESSION_LOOP {
            self.loop_timing.push(m.data);
        } else {
            self.json.push((m.topic.to_string(), m.data));
        }
    }

    /// The output messages as (topic, JSON): as recorded (v1), or as
    /// [`TickOutput::messages`] encodes the block's tick (v2: the bytes a v1 recording holds;
    /// encoded on the first call).
    fn outputs(&self) -> &[(String, Vec<u8>)] {
        let Some(wire) = &self.wire else {
            return &self.json;
        };
        self.encoded.get_or_init(|| {
            wire.messages()
                .filter_map(|m| {
                    let mut json = Vec::new();
                    m.write_json(&mut json).ok()?;
                    Some((m.topic().to_string(), json))
                })
                .collect()
        })
    }

    /// Schema v2: the recorded outputs' wire fields as the block holds them (the fields the
    /// recording does not store, such as `place`, at their defaults; [`Self::decode`] derives
    /// them). `None` for a v1 tick, whose outputs are JSON ([`Self::messages`]).
    pub fn wire(&self) -> Option<&TickOutput> {
        self.wire.as_deref()
    }

    /// Output messages of one topic.
    pub fn topic<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = &'a [u8]> + 'a {
        self.outputs()
            .iter()
            .filter(move |(t, _)| t == topic)
            .map(|(_, b)| b.as_slice())
    }

    /// True if the tick has a message on `channel` (without encoding anything).
    pub fn has(&self, channel: OutputChannel) -> bool {
        match &self.wire {
            Some(w) => channel.message(w, 0).is_some(),
            None => self.json.iter().any(|(t, _)| t == channel.topic()),
        }
    }

    /// The loop timing recorded after this tick, decoded.
    pub fn decode_loop_timing(&self) -> impl Iterator<Item = serde_json::Result<LoopTiming>> {
        self.loop_timing.iter().map(|b| serde_json::from_slice(b))
    }

    /// The output messages as (topic, JSON), in file order.
    pub fn messages(&self) -> impl Iterator<Item = (&str, &[u8])> {
        self.outputs()
            .iter()
            .map(|(t, b)| (t.as_str(), b.as_slice()))
    }

    /// [`decode`](Self::decode) of some channels only (`None`: all), a message that does not
    /// decode handed to `skipped` and the rest decoded. A v2 tick is already decoded (every
    /// channel, nothing to skip).
    pub fn decode_lenient(
        &self,
        decoder: &mut TickDecoder,
        only: Option<&[OutputChannel]>,
        out: &mut TickOutput,
        skipped: impl FnMut(SessionError),
    ) {
        match &self.wire {
            Some(w) => decoder.decode_wire(self.input.as_ref(), w, out),
            None => {
                let wanted = self.messages().filter(|(topic, _)| {
                    only.is_none_or(|o| o.iter().any(|c| c.topic() == *topic))
                });
                decoder.decode_lenient(self.tick, self.input.as_ref(), wanted, out, skipped)
            }
        }
    }

    /// Decodes the tick back into the [`TickOutput`] the stack produced (`decoder` carries
    /// what the ticks before told; feed it every tick in order). `out` is overwritten. A v2
    /// tick is already decoded: no JSON is parsed.
    pub fn decode(
        &self,
        decoder: &mut TickDecoder,
        out: &mut TickOutput,
    ) -> Result<(), SessionError> {
        self.decode_only(decoder, None, out)
    }

    /// [`decode`](Self::decode) of some channels only (`None`: all; the others keep their
    /// default). The first message that does not decode is the error.
    pub fn decode_only(
        &self,
        decoder: &mut TickDecoder,
        only: Option<&[OutputChannel]>,
        out: &mut TickOutput,
    ) -> Result<(), SessionError> {
        let mut first = None;
        self.decode_lenient(decoder, only, out, |e| {
            first.get_or_insert(e);
        });
        first.map_or(Ok(()), Err)
    }
}

/// Streams a session recording tick by tick (memory does not grow with its length).
pub struct SessionReader {
    reader: RecordingReader,
    info: SessionInfo,
    pending: Option<RawMessage>,
    deferred: Option<RecordingError>,
    done: bool,
    /// The file, for errors.
    path: std::path::PathBuf,
    /// Ticks of the last block not returned yet (schema v2).
    queue: std::collections::VecDeque<RecordedTick>,
    /// Decoding scratch (schema v2).
    block: Vec<BlockTick>,
    /// Decoding buffers (schema v2).
    scratch: crate::ticks::BlockScratch,
    /// Ticks handed back ([`Self::recycle`]), to be filled again.
    free: Vec<RecordedTick>,
}

/// Most ticks a [`SessionReader`] keeps for reuse ([`SessionReader::recycle`]): two blocks'.
pub const REUSED_TICKS: usize = 2 * crate::ticks::BLOCK_TICKS;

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
        // A damaged /session/info is named with its file (the decoder's error names only
        // the topic).
        let damaged = |e: RecordingError| RecordingError::Schema {
            path: path.to_path_buf(),
            detail: format!("its /session/info is damaged: {e}"),
        };
        let v: serde_json::Value = m.decode().map_err(damaged)?;
        let version = v.get("schema_version").and_then(|x| x.as_u64());
        let readable = u64::from(OLDEST_SCHEMA_VERSION)..=u64::from(SCHEMA_VERSION);
        if !version.is_some_and(|v| readable.contains(&v)) {
            return Err(RecordingError::Schema {
                path: path.to_path_buf(),
                detail: match version {
                    Some(v) => format!(
                        "recording has session schema version {v}, this Tandem reads versions {OLDEST_SCHEMA_VERSION} to {SCHEMA_VERSION}; replay it with the Tandem version that wrote it (see its /session/info tandem_version)"
                    ),
                    None => format!(
                        "its /session/info has no schema_version (an unsigned integer; this Tandem reads version {SCHEMA_VERSION}): not a session written by Tandem, or damaged"
                    ),
                },
            });
        }
        let info = m.decode::<SessionInfo>().map_err(damaged)?;
        Ok(SessionReader {
            reader,
            info,
            pending: None,
            deferred: None,
            done: false,
            path: path.to_path_buf(),
            queue: Default::default(),
            block: Vec::new(),
            scratch: Default::default(),
            free: Vec::new(),
        })
    }

    /// The session description.
    pub fn info(&self) -> &SessionInfo {
        &self.info
    }

    /// The file being read.
    pub fn path(&self) -> &Path {
        &self.path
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
        if self.info.schema_version >= 2 {
            return self.next_block_tick();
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
                c.push(m);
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
                c.push(m);
            }
            cur = Some(c);
        }
    }
}

impl SessionReader {
    /// The next message, `None` at the end (then the reader is done).
    fn next_message(&mut self) -> Option<Result<RawMessage, RecordingError>> {
        let m = self.pending.take().map(Ok).or_else(|| self.reader.next());
        if m.is_none() {
            self.done = true;
        }
        m
    }

    /// [`next_tick`](Self::next_tick) in a schema v2 recording: ticks come from the
    /// `/session/ticks` blocks; the mirror channels are skipped; the loop timing that follows
    /// a block belongs to its last tick.
    fn next_block_tick(&mut self) -> Result<Option<RecordedTick>, RecordingError> {
        loop {
            if let Some(mut t) = self.queue.pop_front() {
                if self.queue.is_empty() {
                    self.collect_loop_timing(&mut t);
                }
                return Ok(Some(t));
            }
            if self.done {
                return Ok(None);
            }
            let m = match self.next_message() {
                None => return Ok(None),
                Some(Err(e)) => {
                    self.done = true;
                    return Err(e);
                }
                Some(Ok(m)) => m,
            };
            if &*m.topic == topics::SESSION_TICKS {
                self.read_block(&m)?;
            } else if &*m.topic == topics::SESSION_LOOP {
                // Loop timing before any tick (as a v1 reader gives it: a tick without input).
                return Ok(Some(RecordedTick {
                    tick: m.tick().unwrap_or(0),
                    log_time_ns: m.log_time_ns,
                    loop_timing: vec![m.data],
                    ..Default::default()
                }));
            }
        }
    }

    /// Decodes a block message into the queue.
    fn read_block(&mut self, m: &RawMessage) -> Result<(), RecordingError> {
        let path = self.path.clone();
        let damaged = |detail: String| RecordingError::Schema {
            path: path.clone(),
            detail: format!(
                "{} at {} ns: {detail}",
                topics::SESSION_TICKS,
                m.log_time_ns
            ),
        };
        if let Err(e) = crate::ticks::decode_block(&m.data, &mut self.scratch, &mut self.block) {
            self.done = true;
            return Err(damaged(e));
        }
        for b in &mut self.block {
            let mut t = self.free.pop().unwrap_or_default();
            t.refill(b);
            self.queue.push_back(t);
        }
        Ok(())
    }

    /// Takes back a tick the caller is done with: the next ticks are decoded into its buffers
    /// (schema v2), so that reading allocates nothing per tick. Optional; at most
    /// [`REUSED_TICKS`] are kept, the rest dropped.
    pub fn recycle(&mut self, t: RecordedTick) {
        if self.free.len() < REUSED_TICKS {
            self.free.push(t);
        }
    }

    /// Adds the `/session/loop` messages before the next block to `t`. Damage met on the way
    /// is reported after `t`.
    fn collect_loop_timing(&mut self, t: &mut RecordedTick) {
        while !self.done {
            match self.next_message() {
                None => break,
                Some(Err(e)) => {
                    self.deferred = Some(e);
                    break;
                }
                Some(Ok(m)) if &*m.topic == topics::SESSION_TICKS => {
                    self.pending = Some(m);
                    break;
                }
                Some(Ok(m)) if &*m.topic == topics::SESSION_LOOP => t.loop_timing.push(m.data),
                Some(Ok(_)) => {}
            }
        }
    }
}

impl<W: Write + Seek + Send + 'static> TickSink for SessionRecorder<W> {
    fn on_tick(
        &mut self,
        input: &TickInput,
        out: &TickOutput,
        _: &SessionCounters,
    ) -> Result<ControlFlow<()>, BoxError> {
        self.record_tick(input, out)?;
        Ok(ControlFlow::Continue(()))
    }
}
