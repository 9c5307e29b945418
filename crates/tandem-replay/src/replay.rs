//! Replaying one recording.

use crate::report::{ChannelDiff, ReplayReport};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_recording::RecorderOptions;
use tandem_recording::RecordingError;
use tandem_recording::session::{
    RecordedTick, SessionInfo, SessionReader, SessionRecorder, digest_outputs, topics,
};
use tandem_session::digest::{OUTPUT_TOPICS, OutputDigest};
use tandem_session::io::{
    AuthorityMsg, EventMsg, GeometricPlanMsg, GuidanceMsg, IntentMsg, ObstaclesMsg,
    TopologicalPlanMsg,
};
use tandem_session::trial::{SummaryBuilder, TrialSummary};
use tandem_session::{SessionConfig, SessionStack, TickInput, TickOutput};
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
    /// A recorded message does not decode.
    #[error("{path}: tick {tick}: {topic}: {detail}")]
    Decode {
        /// File.
        path: String,
        /// Tick.
        tick: u64,
        /// Topic.
        topic: String,
        /// Decoder message.
        detail: String,
    },
}

/// Options of a replay.
#[derive(Clone, Debug, Default)]
pub struct ReplayOptions {
    /// A TOML override of the session configuration (same shape as `SessionConfig`).
    pub config_override: Option<String>,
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
    over: Option<&str>,
    path: &str,
) -> Result<SessionConfig, ReplayError> {
    let base: SessionConfig =
        serde_json::from_value(info.config.clone()).map_err(|e| ReplayError::Config {
            path: path.to_string(),
            detail: format!("recorded configuration does not load: {e}"),
        })?;
    match over {
        None => Ok(base),
        Some(text) => base
            .with_override(text)
            .map_err(|detail| ReplayError::Config {
                path: path.to_string(),
                detail,
            }),
    }
}

fn decode<T: serde::de::DeserializeOwned>(
    bytes: &[u8],
    path: &str,
    tick: u64,
    topic: &str,
) -> Result<T, ReplayError> {
    serde_json::from_slice(bytes).map_err(|e| ReplayError::Decode {
        path: path.to_string(),
        tick,
        topic: topic.to_string(),
        detail: e.to_string(),
    })
}

/// Decodes a recorded tick's outputs back into a [`TickOutput`] (for metrics).
pub fn recorded_output(rt: &RecordedTick, path: &str) -> Result<TickOutput, ReplayError> {
    let mut out = TickOutput {
        tick: rt.tick,
        time: rt.log_time_ns as f64 * 1e-9,
        accepted: true,
        ..Default::default()
    };
    for (topic, bytes) in &rt.outputs {
        let t = rt.tick;
        match topic.as_str() {
            topics::PLAN_TOPOLOGICAL => {
                out.topological_plan = Some(decode::<TopologicalPlanMsg>(bytes, path, t, topic)?)
            }
            topics::PLAN_GEOMETRIC => {
                out.geometric_plan = Some(decode::<GeometricPlanMsg>(bytes, path, t, topic)?)
            }
            topics::GUIDANCE => {
                let g: GuidanceMsg = decode(bytes, path, t, topic)?;
                out.time = g.time;
                out.guidance = g;
            }
            topics::AUTHORITY => out.authority = decode::<AuthorityMsg>(bytes, path, t, topic)?,
            topics::INTENT => out.intent = decode::<IntentMsg>(bytes, path, t, topic)?,
            topics::OBSTACLES => out.obstacles = decode::<ObstaclesMsg>(bytes, path, t, topic)?,
            topics::EVENTS => {
                let e: EventMsg = decode(bytes, path, t, topic)?;
                if matches!(e.event, tandem_session::io::EventKind::InputRejected { .. }) {
                    out.accepted = false;
                }
                if matches!(e.event, tandem_session::io::EventKind::GoalReached) {
                    out.goal_reached = true;
                }
                out.events.push(e);
            }
            _ => {}
        }
    }
    out.place = out.intent.place;
    Ok(out)
}

/// The JSON the recorder writes for each output message of a tick, in digest order.
pub fn output_messages(out: &TickOutput) -> Vec<(&'static str, Vec<u8>)> {
    let mut v: Vec<(&'static str, Vec<u8>)> = Vec::with_capacity(8);
    let mut push = |topic: &'static str, bytes: serde_json::Result<Vec<u8>>| {
        if let Ok(b) = bytes {
            v.push((topic, b));
        }
    };
    if let Some(p) = &out.topological_plan {
        push(OUTPUT_TOPICS[0], serde_json::to_vec(p));
    }
    if let Some(p) = &out.geometric_plan {
        push(OUTPUT_TOPICS[1], serde_json::to_vec(p));
    }
    push(OUTPUT_TOPICS[2], serde_json::to_vec(&out.guidance));
    push(OUTPUT_TOPICS[3], serde_json::to_vec(&out.authority));
    push(OUTPUT_TOPICS[4], serde_json::to_vec(&out.intent));
    push(OUTPUT_TOPICS[5], serde_json::to_vec(&out.obstacles));
    for e in &out.events {
        push(OUTPUT_TOPICS[6], serde_json::to_vec(e));
    }
    v
}

#[derive(Default)]
struct Acc {
    diff: ChannelDiff,
    sum_sq: f64,
    n: u64,
}

/// Replays one recording.
pub fn replay_file(path: &Path, opts: &ReplayOptions) -> Result<ReplayReport, ReplayError> {
    let pstr = path.display().to_string();
    let mut reader = SessionReader::open(path)?;
    let info = reader.info().clone();
    let scene = rebuild_scene(&reader, &pstr)?;
    let model = Arc::new(
        EnvironmentModel::build(scene.clone(), &BuildOptions::default()).map_err(|source| {
            ReplayError::Scene {
                path: pstr.clone(),
                source,
            }
        })?,
    );
    let config = replay_config(&info, opts.config_override.as_deref(), &pstr)?;
    let mut stack = SessionStack::new(Arc::clone(&model), &info.object, config.clone(), info.seed)
        .map_err(|e| ReplayError::Config {
            path: pstr.clone(),
            detail: e.to_string(),
        })?;
    let mut writer = match &opts.out {
        Some(p) => {
            let mut out_info = info.clone();
            out_info.config = serde_json::to_value(&config).unwrap_or(serde_json::Value::Null);
            out_info.tandem_version = env!("CARGO_PKG_VERSION").to_string();
            out_info.labels.insert("replay_of".into(), pstr.clone());
            let mut atts: Vec<(String, Vec<u8>)> = reader
                .raw()
                .attachments()
                .iter()
                .map(|a| (a.name.clone(), a.data.clone()))
                .collect();
            atts.sort();
            Some(SessionRecorder::create(
                p,
                RecorderOptions::new(),
                &out_info,
                &atts,
            )?)
        }
        None => None,
    };

    let mut acc: BTreeMap<&'static str, Acc> = BTreeMap::new();
    for t in OUTPUT_TOPICS {
        acc.insert(
            t,
            Acc {
                diff: ChannelDiff {
                    topic: t.to_string(),
                    ..Default::default()
                },
                ..Default::default()
            },
        );
    }
    let mut rec_digest = OutputDigest::new();
    let mut rep_digest = OutputDigest::new();
    let mut rec_summary = SummaryBuilder::without_digest(info.rate_hz);
    let mut rep_summary = SummaryBuilder::without_digest(config.rate_hz);
    let mut out = TickOutput::default();
    let mut ticks = 0u64;
    let mut damage = None;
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
        let input: TickInput = input;
        stack.tick(&input, &mut out);
        ticks += 1;
        digest_outputs(&rt, &mut rec_digest);
        let replayed = output_messages(&out);
        for (topic, bytes) in &replayed {
            rep_digest.add_json(topic, bytes);
        }
        // When every message of the tick is byte-identical the recorded outputs are the
        // replayed ones: decode the recording only for ticks that differ.
        let same_tick = rt.outputs.len() == replayed.len()
            && OUTPUT_TOPICS.iter().all(|topic| {
                rt.topic(topic).eq(replayed
                    .iter()
                    .filter(|(t, _)| t == topic)
                    .map(|(_, b)| b.as_slice()))
            });
        let recorded = if same_tick {
            None
        } else {
            Some(recorded_output(&rt, &pstr)?)
        };
        rec_summary.add(&input, recorded.as_ref().unwrap_or(&out));
        rep_summary.add(&input, &out);
        for topic in OUTPUT_TOPICS {
            let a: Vec<&[u8]> = rt.topic(topic).collect();
            let b: Vec<&[u8]> = replayed
                .iter()
                .filter(|(t, _)| *t == topic)
                .map(|(_, b)| b.as_slice())
                .collect();
            let Some(ac) = acc.get_mut(topic) else {
                continue;
            };
            ac.diff.recorded += a.len() as u64;
            ac.diff.replayed += b.len() as u64;
            let n = a.len().max(b.len());
            let mut differs = 0u64;
            for k in 0..n {
                if a.get(k) != b.get(k) {
                    differs += 1;
                }
            }
            if differs > 0 {
                ac.diff.differing += differs;
                if ac.diff.first_divergence_tick.is_none() {
                    ac.diff.first_divergence_tick = Some(input.tick);
                    ac.diff.first_divergence_time_s = Some(out.time);
                }
            }
            // Numeric differences of the torsor and the authority weight.
            let recorded = recorded.as_ref().unwrap_or(&out);
            let d = match topic {
                t if t == topics::GUIDANCE => Some(
                    (0..3)
                        .map(|i| (recorded.guidance.force[i] - out.guidance.force[i]).powi(2))
                        .sum::<f64>()
                        .sqrt(),
                ),
                t if t == topics::AUTHORITY => {
                    Some((recorded.authority.alpha - out.authority.alpha).abs())
                }
                _ => None,
            };
            if let Some(d) = d.filter(|d| d.is_finite()) {
                ac.sum_sq += d * d;
                ac.n += 1;
                let m = ac.diff.max_difference.get_or_insert(0.0);
                if d > *m {
                    *m = d;
                }
            }
        }
        if let Some(w) = writer.as_mut() {
            w.record_tick(&input, &out)?;
        }
    }
    if let Some(w) = writer {
        let mut end = BTreeMap::new();
        end.insert("ticks".to_string(), ticks.to_string());
        end.insert("replay_of".to_string(), pstr.clone());
        w.finish(end)?;
    }
    let mut channels: Vec<ChannelDiff> = acc
        .into_values()
        .map(|mut a| {
            if a.n > 0 {
                a.diff.rms_difference = Some((a.sum_sq / a.n as f64).sqrt());
            }
            a.diff
        })
        .collect();
    channels.sort_by(|a, b| a.topic.cmp(&b.topic));
    let bit_identical =
        channels.iter().all(|c| c.differing == 0) && rec_digest.hex() == rep_digest.hex();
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
