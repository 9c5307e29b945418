//! Replaying one recording.

use crate::report::{ChannelDiff, ReplayReport};
use std::path::Path;
use std::sync::Arc;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_recording::ReadAhead;
use tandem_recording::RecordingError;
use tandem_recording::{RecordedTick, SessionInfo, SessionReader, SessionRecorder};
use tandem_recording::{RecorderOptions, SessionEnd};
use tandem_session::{ConfigOverride, SessionConfig, SessionError, SessionStack, TickOutput};
use tandem_session::{OutputChannel, OutputMessage, TickDecoder};
use tandem_session::{OutputDigest, push_frame};
use tandem_session::{SummaryBuilder, TrialSummary};
use thiserror::Error;

/// Why a replay could not run.
#[derive(Debug, Error)]
pub enum ReplayError {
    /// The recording could not be read at all.
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// The recording lacks what is needed to rebuild the session.
    #[error("{path}: {detail}")]
    Incomplete {
        /// File.
        path: String,
        /// What is missing.
        detail: String,
    },
    /// The embedded scene does not build.
    #[error("{path}: the embedded scene does not build: {source}")]
    Scene {
        /// File.
        path: String,
        /// Model error.
        source: tandem_model::ModelError,
    },
    /// The recorded or overridden configuration is invalid.
    #[error("{path}: configuration: {detail}")]
    Config {
        /// File.
        path: String,
        /// What is wrong.
        detail: String,
    },
    /// The configuration override does not apply on the recorded configuration (the error
    /// names the override's file, line and column).
    #[error("configuration override {error} (replaying {path})")]
    Override {
        /// The recording.
        path: String,
        /// What is wrong, where in the override.
        error: tandem_session::ConfigError,
    },
    /// A recorded message does not decode.
    #[error("{path}: tick {tick}: {topic}: {source}")]
    Decode {
        /// File.
        path: String,
        /// Tick.
        tick: u64,
        /// Topic.
        topic: String,
        /// What the JSON decoder says.
        #[source]
        source: serde_json::Error,
    },
    /// The participant model does not fit the recording (too short, too noisy, no guidance).
    #[error("{path}: {source}")]
    Fit {
        /// File.
        path: String,
        /// Why.
        source: tandem_session::FitError,
    },
    /// A replayed message does not serialise (never one of Tandem's own types).
    #[error("{path}: tick {tick}: a replayed message does not serialise: {source}")]
    Encode {
        /// File.
        path: String,
        /// Tick.
        tick: u64,
        /// What the JSON encoder says.
        #[source]
        source: serde_json::Error,
    },
}

impl ReplayError {
    /// A decoding error of the recording at `path`.
    pub fn decode(path: &str, e: SessionError) -> ReplayError {
        match e {
            SessionError::Decode {
                topic,
                tick,
                source,
            } => ReplayError::Decode {
                path: path.to_string(),
                tick,
                topic,
                source,
            },
            other => ReplayError::Config {
                path: path.to_string(),
                detail: other.to_string(),
            },
        }
    }
}

/// Options of a replay.
#[derive(Clone, Debug, Default)]
pub struct ReplayOptions {
    /// A TOML override of the session configuration (same shape as `SessionConfig`).
    pub config_override: Option<ConfigOverride>,
    /// Write the replayed session to this file.
    pub out: Option<std::path::PathBuf>,
}

/// Rebuilds the scene of a recording from its attachments.
pub fn rebuild_scene(reader: &SessionReader, path: &str) -> Result<Scene, ReplayError> {
    let info = reader.info();
    let text =
        reader
            .attachment(&info.scene_attachment)
            .ok_or_else(|| ReplayError::Incomplete {
                path: path.to_string(),
                detail: format!("scene attachment '{}' is missing", info.scene_attachment),
            })?;
    let text = std::str::from_utf8(text).map_err(|e| ReplayError::Incomplete {
        path: path.to_string(),
        detail: format!("scene attachment is not UTF-8: {e}"),
    })?;
    let name = format!("{path}#{}", info.scene_attachment);
    let scene = Scene::parse(&name, text, &mut |mesh| {
        reader
            .attachment(&format!("scene/{mesh}"))
            .map(|b| b.to_vec())
            .ok_or_else(|| format!("mesh attachment 'scene/{mesh}' is missing"))
    })
    .map_err(|source| ReplayError::Scene {
        path: path.to_string(),
        source,
    })?;
    if scene.digest != info.scene_digest {
        return Err(ReplayError::Incomplete {
            path: path.to_string(),
            detail: format!(
                "scene digest mismatch: recorded {}, attachment gives {}",
                info.scene_digest, scene.digest
            ),
        });
    }
    Ok(scene)
}

/// The configuration a replay runs with.
pub fn replay_config(
    info: &SessionInfo,
    over: Option<&ConfigOverride>,
    path: &str,
) -> Result<SessionConfig, ReplayError> {
    let base: SessionConfig =
        serde_json::from_value(info.config.clone()).map_err(|e| ReplayError::Config {
            path: path.to_string(),
            detail: format!("recorded configuration does not load: {e}"),
        })?;
    // A recording's configuration is input like any other: a rate of 0, a negative one or
    // 1e308 would replay "bit-identical" with infinite metrics.
    base.validate().map_err(|e| ReplayError::Config {
        path: path.to_string(),
        detail: format!("the recorded configuration is invalid: {e}"),
    })?;
    if info.rate_hz.to_bits() != base.rate_hz.to_bits() {
        return Err(ReplayError::Config {
            path: path.to_string(),
            detail: format!(
                "/session/info says rate_hz {} but its configuration says {}",
                tandem_model::ErrNum(info.rate_hz),
                tandem_model::ErrNum(base.rate_hz)
            ),
        });
    }
    match over {
        None => Ok(base),
        Some(o) => base
            .with_override(o)
            .map_err(|error| ReplayError::Override {
                path: path.to_string(),
                error,
            }),
    }
}

/// A tick's output messages, each as bytes in one form (the wire form, or the JSON of a
/// schema v1 recording), in channel order. The buffers are reused from tick to tick.
#[derive(Default)]
struct Encoded {
    bytes: Vec<u8>,
    spans: Vec<(OutputChannel, std::ops::Range<usize>)>,
    /// Recorded messages on no output topic (a v1 file written by another tool).
    foreign: usize,
}

impl Encoded {
    /// `out`'s messages in their wire form (schema v2, and the digest).
    fn wire(&mut self, out: &TickOutput) -> serde_json::Result<()> {
        self.encode(out, |m, b| m.write_wire(b))
    }

    /// `out`'s messages as JSON (what a schema v1 recording holds).
    fn json(&mut self, out: &TickOutput) -> serde_json::Result<()> {
        self.encode(out, |m, b| m.write_json(b))
    }

    fn encode(
        &mut self,
        out: &TickOutput,
        form: impl Fn(&OutputMessage<'_>, &mut Vec<u8>) -> serde_json::Result<()>,
    ) -> serde_json::Result<()> {
        self.clear();
        for m in out.messages() {
            let span = push_frame(&mut self.bytes, m.channel(), |b| form(&m, b))?;
            self.spans.push((m.channel(), span));
        }
        Ok(())
    }

    /// A schema v1 tick's recorded JSON messages, copied.
    fn recorded_json(&mut self, rt: &RecordedTick) {
        self.clear();
        for (topic, json) in rt.messages() {
            let Some(ch) = OutputChannel::from_topic(topic) else {
                self.foreign += 1;
                continue;
            };
            let start = self.bytes.len();
            self.bytes.extend_from_slice(json);
            self.spans.push((ch, start..self.bytes.len()));
        }
        // Compared channel by channel, in order; a file's order across channels need not be.
        self.spans.sort_by_key(|(ch, _)| *ch);
    }

    fn clear(&mut self) {
        self.bytes.clear();
        self.spans.clear();
        self.foreign = 0;
    }

    fn messages(&self) -> impl Iterator<Item = (OutputChannel, &[u8])> {
        self.spans.iter().map(|(c, r)| (*c, &self.bytes[r.clone()]))
    }

    fn channel(&self, ch: OutputChannel) -> impl Iterator<Item = &[u8]> {
        self.messages()
            .filter(move |(c, _)| *c == ch)
            .map(|(_, b)| b)
    }

    /// True when both hold the same messages, byte for byte.
    fn same(&self, other: &Encoded) -> bool {
        self.foreign == 0 && other.foreign == 0 && self.messages().eq(other.messages())
    }

    /// Adds the messages (encoded in their wire form, [`Self::wire`]) to `d`.
    fn digest(&self, d: &mut OutputDigest) {
        d.add_frames(&self.bytes, self.spans.len() as u64);
    }
}

/// Per-channel comparison of a recording with its replay.
struct Comparison {
    acc: Vec<Acc>,
}

#[derive(Default)]
struct Acc {
    diff: ChannelDiff,
    sum_sq: f64,
    n: u64,
}

impl Comparison {
    fn new() -> Self {
        let acc = OutputChannel::ALL
            .iter()
            .map(|ch| Acc {
                diff: ChannelDiff {
                    topic: ch.topic().to_string(),
                    ..Default::default()
                },
                ..Default::default()
            })
            .collect();
        Comparison { acc }
    }

    /// Compares one tick's recorded messages with the replayed ones (in the same form);
    /// `recorded` is the decoded recording (`None`: identical to `out`, the usual case, which
    /// only counts the messages).
    fn add(
        &mut self,
        rec: &Encoded,
        rep: &Encoded,
        out: &TickOutput,
        recorded: Option<&TickOutput>,
    ) {
        let Some(recorded) = recorded else {
            for (ch, _) in &rep.spans {
                let d = &mut self.acc[ch.index()].diff;
                d.recorded += 1;
                d.replayed += 1;
            }
            return self.add_numeric(out, out);
        };
        for (ch, ac) in OutputChannel::ALL.iter().zip(&mut self.acc) {
            let (mut a, mut b) = (rec.channel(*ch), rep.channel(*ch));
            let mut differs = 0;
            loop {
                let (x, y) = (a.next(), b.next());
                if x.is_none() && y.is_none() {
                    break;
                }
                ac.diff.recorded += u64::from(x.is_some());
                ac.diff.replayed += u64::from(y.is_some());
                differs += u64::from(x != y);
            }
            if differs > 0 {
                ac.diff.differing += differs;
                if ac.diff.first_divergence_tick.is_none() {
                    ac.diff.first_divergence_tick = Some(out.tick);
                    ac.diff.first_divergence_time_s = Some(out.time);
                }
            }
        }
        self.add_numeric(recorded, out);
    }

    /// Adds the numeric differences of the channels that have one ([`numeric_difference`]).
    fn add_numeric(&mut self, recorded: &TickOutput, out: &TickOutput) {
        for ch in [OutputChannel::Guidance, OutputChannel::Authority] {
            let ac = &mut self.acc[ch.index()];
            if let Some(d) = numeric_difference(ch, recorded, out).filter(|d| d.is_finite()) {
                ac.sum_sq += d * d;
                ac.n += 1;
                let m = ac.diff.max_difference.get_or_insert(0.0);
                if d > *m {
                    *m = d;
                }
            }
        }
    }

    /// The per-channel diffs, sorted by topic.
    fn finish(self) -> Vec<ChannelDiff> {
        let mut channels: Vec<ChannelDiff> = self
            .acc
            .into_iter()
            .map(|mut a| {
                if a.n > 0 {
                    a.diff.rms_difference = Some((a.sum_sq / a.n as f64).sqrt());
                }
                a.diff
            })
            .collect();
        channels.sort_by(|a, b| a.topic.cmp(&b.topic));
        channels
    }
}

/// The numeric difference compared on a channel: the force norm of the torsor, |Δα|.
fn numeric_difference(ch: OutputChannel, a: &TickOutput, b: &TickOutput) -> Option<f64> {
    match ch {
        OutputChannel::Guidance => Some(
            (0..3)
                .map(|i| (a.guidance.force[i] - b.guidance.force[i]).powi(2))
                .sum::<f64>()
                .sqrt(),
        ),
        OutputChannel::Authority => Some((a.authority.alpha - b.authority.alpha).abs()),
        _ => None,
    }
}

/// The encodings one tick is compared and digested in, reused from tick to tick. A schema
/// v2 recording is compared in the wire form (no JSON is made); a v1 recording holds JSON,
/// so the replayed tick is also encoded as JSON to compare it.
#[derive(Default)]
struct Forms {
    /// The replayed messages, wire form.
    rep: Encoded,
    /// The recorded messages: wire form (v2) or JSON (v1).
    rec: Encoded,
    /// v1: the replayed messages as JSON.
    rep_json: Encoded,
    /// Whether the last tick was compared as JSON.
    json: bool,
}

impl Forms {
    /// Encodes the recorded tick and the replayed `out`; true when they are identical.
    fn compare(&mut self, rt: &RecordedTick, out: &TickOutput) -> serde_json::Result<bool> {
        self.rep.wire(out)?;
        self.json = match rt.wire() {
            Some(w) => {
                self.rec.wire(w)?;
                false
            }
            None => {
                self.rec.recorded_json(rt);
                self.rep_json.json(out)?;
                true
            }
        };
        let (rec, rep) = self.compared();
        Ok(rec.same(rep))
    }

    /// The recorded and replayed messages in the form they were compared in.
    fn compared(&self) -> (&Encoded, &Encoded) {
        (
            &self.rec,
            if self.json { &self.rep_json } else { &self.rep },
        )
    }

    /// Adds the tick to both digests; `rec_out` is the recorded tick decoded (for v1, whose
    /// recorded JSON is not the wire form).
    fn digest(&self, identical: bool, rec_out: &TickOutput, d: &mut Digests) {
        if identical && d.rec.is_none() {
            self.rep.digest(&mut d.rep);
            return;
        }
        let rec = d.rec.get_or_insert_with(|| d.rep.clone());
        self.rep.digest(&mut d.rep);
        if self.json {
            rec.add_tick(rec_out);
        } else {
            self.rec.digest(rec);
        }
    }
}

/// The recorded and the replayed digests. While every tick is identical they are one and the
/// same (the same bytes went into both), so only one is computed until the first difference.
#[derive(Default)]
struct Digests {
    rep: OutputDigest,
    /// `None`: the same as `rep` so far.
    rec: Option<OutputDigest>,
}

impl Digests {
    /// (recorded, replayed), in hex.
    fn hex(&self) -> (String, String) {
        let rep = self.rep.hex();
        (
            self.rec
                .as_ref()
                .map_or_else(|| rep.clone(), OutputDigest::hex),
            rep,
        )
    }
}

/// The recording, the stack rebuilt from it, and the optional replayed recording.
struct Session {
    reader: SessionReader,
    info: SessionInfo,
    model: Arc<EnvironmentModel>,
    config: SessionConfig,
    stack: SessionStack,
    writer: Option<SessionRecorder<std::io::BufWriter<std::fs::File>>>,
}

fn open_session(path: &Path, pstr: &str, opts: &ReplayOptions) -> Result<Session, ReplayError> {
    let reader = SessionReader::open(path)?;
    let info = reader.info().clone();
    let scene = rebuild_scene(&reader, pstr)?;
    let model = Arc::new(
        EnvironmentModel::build(scene, &BuildOptions::default()).map_err(|source| {
            ReplayError::Scene {
                path: pstr.to_string(),
                source,
            }
        })?,
    );
    let config = replay_config(&info, opts.config_override.as_ref(), pstr)?;
    let stack = SessionStack::new(Arc::clone(&model), &info.object, config.clone(), info.seed)
        .map_err(|e| ReplayError::Config {
            path: pstr.to_string(),
            detail: e.to_string(),
        })?;
    let writer = match &opts.out {
        Some(p) => Some(replay_writer(&reader, &info, &config, pstr, p)?),
        None => None,
    };
    Ok(Session {
        reader,
        info,
        model,
        config,
        stack,
        writer,
    })
}

/// The recorder of the replayed session: the recording's header, with the configuration
/// replayed, this Tandem's version and a `replay_of` label.
fn replay_writer(
    reader: &SessionReader,
    info: &SessionInfo,
    config: &SessionConfig,
    pstr: &str,
    out: &Path,
) -> Result<SessionRecorder<std::io::BufWriter<std::fs::File>>, ReplayError> {
    let mut out_info = info.clone();
    out_info.config = serde_json::to_value(config).map_err(|e| ReplayError::Config {
        path: pstr.to_string(),
        detail: format!("the replayed configuration does not serialise: {e}"),
    })?;
    out_info.tandem_version = env!("CARGO_PKG_VERSION").to_string();
    out_info.labels.insert("replay_of".into(), pstr.to_string());
    Ok(SessionRecorder::create(
        out,
        RecorderOptions::new(),
        &out_info,
        &attachments(reader),
    )?)
}

/// The recording's attachments (scene and meshes), sorted by name, to copy into a recording
/// derived from it.
pub fn attachments(reader: &SessionReader) -> Vec<(String, Vec<u8>)> {
    let mut atts: Vec<(String, Vec<u8>)> = reader
        .raw()
        .attachments()
        .iter()
        .map(|a| (a.name.clone(), a.data.clone()))
        .collect();
    atts.sort();
    atts
}

/// Replays one recording.
pub fn replay_file(path: &Path, opts: &ReplayOptions) -> Result<ReplayReport, ReplayError> {
    let pstr = path.display().to_string();
    let mut s = open_session(path, &pstr, opts)?;
    let mut cmp = Comparison::new();
    let mut digests = Digests::default();
    let mut rec_summary = SummaryBuilder::without_digest(s.info.rate_hz);
    let mut rep_summary = SummaryBuilder::without_digest(s.config.rate_hz);
    let mut decoder = TickDecoder::new(Some(Arc::clone(&s.model)));
    let (mut out, mut recorded) = (TickOutput::default(), TickOutput::default());
    let mut forms = Forms::default();
    let mut ticks = 0u64;
    let mut damage = None;
    let mut reader = ReadAhead::new(s.reader);
    loop {
        let rt = match reader.next_tick() {
            Ok(Some(rt)) => rt,
            Ok(None) => break,
            Err(e) => {
                damage = Some(e.to_string());
                break;
            }
        };
        let Some(input) = rt.input else {
            continue;
        };
        s.stack.tick(&input, &mut out);
        ticks += 1;
        let encode = |source| ReplayError::Encode {
            path: pstr.clone(),
            tick: input.tick,
            source,
        };
        // When every message of the tick is byte-identical the recorded outputs are the
        // replayed ones: decode the recording only for ticks that differ.
        let identical = forms.compare(&rt, &out).map_err(encode)?;
        if identical {
            decoder.skip(Some(&input), &out);
        } else {
            rt.decode(&mut decoder, &mut recorded)
                .map_err(|e| ReplayError::decode(&pstr, e))?;
        }
        let rec_out = if identical { &out } else { &recorded };
        forms.digest(identical, rec_out, &mut digests);
        rec_summary.add(&input, rec_out);
        rep_summary.add(&input, &out);
        let (rec, rep) = forms.compared();
        cmp.add(rec, rep, &out, (!identical).then_some(&recorded));
        if let Some(w) = s.writer.as_mut() {
            w.record_tick(&input, &out)?;
        }
        // Refilled with the next ticks on the reading thread (dropped there when it has
        // enough).
        reader.give_back(rt);
    }
    if ticks == 0 {
        // "Bit-identical: 0 ticks" would read as a pass: nothing was compared.
        return Err(ReplayError::Incomplete {
            path: pstr,
            detail: format!(
                "no readable pose input: nothing to replay{}",
                damage.map_or(String::new(), |d| format!(" ({d})"))
            ),
        });
    }
    if let Some(w) = s.writer {
        w.finish(&SessionEnd {
            ticks: Some(ticks),
            replay_of: Some(pstr.clone()),
            ..SessionEnd::default()
        })?;
    }
    let channels = cmp.finish();
    let (rec_digest, rep_digest) = digests.hex();
    let bit_identical = channels.iter().all(|c| c.differing == 0) && rec_digest == rep_digest;
    let info = &s.info;
    Ok(ReplayReport {
        recording: pstr,
        scene: info.scene_name.clone(),
        object: info.object.clone(),
        seed: info.seed,
        recorded_with: format!("{} ({})", info.tandem_version, info.git_revision),
        replayed_with: env!("CARGO_PKG_VERSION").to_string(),
        config_overridden: opts.config_override.is_some(),
        ticks,
        bit_identical,
        recorded_digest: rec_digest.clone(),
        replayed_digest: rep_digest.clone(),
        channels,
        recorded_metrics: TrialSummary {
            digest: rec_digest,
            ..rec_summary.finish()
        },
        replayed_metrics: TrialSummary {
            digest: rep_digest,
            ..rep_summary.finish()
        },
        damage,
    })
}
