//! Replaying one recording.

use crate::report::{ChannelDiff, ReplayReport};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_recording::RecorderOptions;
use tandem_recording::RecordingError;
use tandem_recording::session::{
    RecordedTick, SessionInfo, SessionReader, SessionRecorder, digest_outputs,
};
use tandem_session::channel::{OutputChannel, TickDecoder};
use tandem_session::digest::OutputDigest;
use tandem_session::trial::{SummaryBuilder, TrialSummary};
use tandem_session::{ConfigOverride, SessionConfig, SessionError, SessionStack, TickOutput};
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
        source: tandem_session::participant::FitError,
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

/// The replayed tick's output messages as the recorder writes them, in channel order. The
/// buffers are reused from tick to tick.
#[derive(Default)]
struct Encoded {
    bytes: Vec<u8>,
    spans: Vec<(OutputChannel, std::ops::Range<usize>)>,
}

impl Encoded {
    fn encode(&mut self, out: &TickOutput) -> serde_json::Result<()> {
        self.bytes.clear();
        self.spans.clear();
        for m in out.messages() {
            let start = self.bytes.len();
            m.write_json(&mut self.bytes)?;
            self.spans.push((m.channel(), start..self.bytes.len()));
        }
        Ok(())
    }

    fn messages(&self) -> impl Iterator<Item = (OutputChannel, &[u8])> {
        self.spans.iter().map(|(c, r)| (*c, &self.bytes[r.clone()]))
    }

    fn channel(&self, ch: OutputChannel) -> impl Iterator<Item = &[u8]> {
        self.messages()
            .filter(move |(c, _)| *c == ch)
            .map(|(_, b)| b)
    }

    fn len(&self) -> usize {
        self.spans.len()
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

    /// Compares one tick; `recorded` is the decoded recording (`None`: identical to `out`).
    fn add(
        &mut self,
        rt: &RecordedTick,
        replayed: &Encoded,
        out: &TickOutput,
        recorded: Option<&TickOutput>,
    ) {
        let recorded = recorded.unwrap_or(out);
        for (ch, ac) in OutputChannel::ALL.iter().zip(&mut self.acc) {
            let a: Vec<&[u8]> = rt.topic(ch.topic()).collect();
            let b: Vec<&[u8]> = replayed.channel(*ch).collect();
            ac.diff.recorded += a.len() as u64;
            ac.diff.replayed += b.len() as u64;
            let differs = (0..a.len().max(b.len()))
                .filter(|&k| a.get(k) != b.get(k))
                .count() as u64;
            if differs > 0 {
                ac.diff.differing += differs;
                if ac.diff.first_divergence_tick.is_none() {
                    ac.diff.first_divergence_tick = Some(out.tick);
                    ac.diff.first_divergence_time_s = Some(out.time);
                }
            }
            if let Some(d) = numeric_difference(*ch, recorded, out).filter(|d| d.is_finite()) {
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

/// True when the recorded tick holds exactly the replayed messages, byte for byte.
fn same_tick(rt: &RecordedTick, replayed: &Encoded) -> bool {
    rt.output_count() == replayed.len()
        && OutputChannel::ALL
            .iter()
            .all(|ch| rt.topic(ch.topic()).eq(replayed.channel(*ch)))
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
    let mut rec_digest = OutputDigest::new();
    let mut rep_digest = OutputDigest::new();
    let mut rec_summary = SummaryBuilder::without_digest(s.info.rate_hz);
    let mut rep_summary = SummaryBuilder::without_digest(s.config.rate_hz);
    let mut decoder = TickDecoder::new(Some(Arc::clone(&s.model)));
    let (mut out, mut recorded) = (TickOutput::default(), TickOutput::default());
    let mut replayed = Encoded::default();
    let mut ticks = 0u64;
    let mut damage = None;
    loop {
        let rt = match s.reader.next_tick() {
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
        digest_outputs(&rt, &mut rec_digest);
        replayed
            .encode(&out)
            .map_err(|source| ReplayError::Encode {
                path: pstr.clone(),
                tick: input.tick,
                source,
            })?;
        for (ch, bytes) in replayed.messages() {
            rep_digest.add_json(ch.topic(), bytes);
        }
        // When every message of the tick is byte-identical the recorded outputs are the
        // replayed ones: decode the recording only for ticks that differ.
        let identical = same_tick(&rt, &replayed);
        if identical {
            decoder.skip(Some(&input), &out);
        } else {
            rt.decode(&mut decoder, &mut recorded)
                .map_err(|e| ReplayError::decode(&pstr, e))?;
        }
        let rec_out = if identical { &out } else { &recorded };
        rec_summary.add(&input, rec_out);
        rep_summary.add(&input, &out);
        cmp.add(&rt, &replayed, &out, (!identical).then_some(&recorded));
        if let Some(w) = s.writer.as_mut() {
            w.record_tick(&input, &out)?;
        }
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
        let mut end = BTreeMap::new();
        end.insert("ticks".to_string(), ticks.to_string());
        end.insert("replay_of".to_string(), pstr.clone());
        w.finish(end)?;
    }
    let channels = cmp.finish();
    let bit_identical =
        channels.iter().all(|c| c.differing == 0) && rec_digest.hex() == rep_digest.hex();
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
        recorded_digest: rec_digest.hex(),
        replayed_digest: rep_digest.hex(),
        channels,
        recorded_metrics: TrialSummary {
            digest: rec_digest.hex(),
            ..rec_summary.finish()
        },
        replayed_metrics: TrialSummary {
            digest: rep_digest.hex(),
            ..rep_summary.finish()
        },
        damage,
    })
}
