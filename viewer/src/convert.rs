//! Offline conversion: recordings read tick by tick into a Rerun stream.

use crate::logger::{Out, SessionLogger, sanitize};
use crate::{ConversionStats, Sink, ViewOptions, ViewerError, open_stream};
use rerun::RecordingStream;
use serde::de::DeserializeOwned;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use tandem_model::{BuildOptions, EnvironmentModel};
use tandem_recording::session::{RecordedTick, SessionReader, topics};
use tandem_session::io::{
    AuthorityMsg, EventMsg, GeometricPlanMsg, GuidanceMsg, IntentMsg, ObstaclesMsg,
    TopologicalPlanMsg,
};

/// Most undecodable messages reported one by one per session.
const MAX_DAMAGE_LINES: usize = 8;

/// Entity roots for the inputs: none for one session, the file stems (made unique) for several.
pub(crate) fn roots(inputs: &[PathBuf]) -> Vec<String> {
    if inputs.len() <= 1 {
        return vec![String::new(); inputs.len()];
    }
    let mut seen = BTreeSet::new();
    inputs
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let stem = p
                .file_stem()
                .map(|s| sanitize(&s.to_string_lossy()))
                .unwrap_or_else(|| format!("session{}", i + 1));
            let mut r = stem.clone();
            let mut n = 2;
            while !seen.insert(r.clone()) {
                r = format!("{stem}_{n}");
                n += 1;
            }
            r
        })
        .collect()
}

/// Converts recordings and sends them to `sink` (one recording, several sessions under
/// separate roots on the same timelines), with the default layout.
pub fn convert(
    inputs: &[PathBuf],
    sink: &Sink,
    opts: &ViewOptions,
) -> Result<ConversionStats, ViewerError> {
    opts.validate()?;
    if inputs.is_empty() {
        return Err(ViewerError::NoInput);
    }
    // Open every input before creating the sink: a missing file leaves no empty .rrd behind.
    let readers = inputs
        .iter()
        .map(|p| {
            SessionReader::open(p).map_err(|source| ViewerError::Open {
                path: p.display().to_string(),
                source,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let name = inputs
        .iter()
        .map(|p| {
            p.file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_default()
        })
        .collect::<Vec<_>>()
        .join(" vs ");
    let rec = open_stream(sink, &name)?;
    let stats = convert_readers(&rec, inputs, readers, opts)?;
    rec.flush_blocking()
        .map_err(|e| ViewerError::Flush(e.to_string()))?;
    drop(rec);
    Ok(stats)
}

/// Converts one recording to an `.rrd` file.
pub fn convert_to_rrd(
    input: &Path,
    output: &Path,
    opts: &ViewOptions,
) -> Result<ConversionStats, ViewerError> {
    convert(
        &[input.to_path_buf()],
        &Sink::Save(output.to_path_buf()),
        opts,
    )
}

/// Converts recordings into an existing stream (for instance a memory sink), with the layout.
pub fn convert_into(
    rec: &RecordingStream,
    inputs: &[PathBuf],
    opts: &ViewOptions,
) -> Result<ConversionStats, ViewerError> {
    opts.validate()?;
    if inputs.is_empty() {
        return Err(ViewerError::NoInput);
    }
    let readers = inputs
        .iter()
        .map(|p| {
            SessionReader::open(p).map_err(|source| ViewerError::Open {
                path: p.display().to_string(),
                source,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    convert_readers(rec, inputs, readers, opts)
}

fn convert_readers(
    rec: &RecordingStream,
    inputs: &[PathBuf],
    readers: Vec<SessionReader>,
    opts: &ViewOptions,
) -> Result<ConversionStats, ViewerError> {
    let roots = roots(inputs);
    let workspace = readers.first().and_then(|r| {
        let ws = tandem_replay::replay::rebuild_scene(r, "").ok()?.workspace;
        Some((
            [ws.mins.x, ws.mins.y, ws.mins.z],
            [ws.maxs.x, ws.maxs.y, ws.maxs.z],
        ))
    });
    crate::blueprint::send(rec, &roots, workspace)?;
    let mut out = Out::new(rec.clone());
    let mut stats = ConversionStats::default();
    for ((path, reader), root) in inputs.iter().zip(readers).zip(&roots) {
        let s = convert_session(&mut out, path, reader, root, opts);
        stats.sessions.push(s);
    }
    stats.entity_paths = std::mem::take(&mut out.paths);
    stats.timelines = std::mem::take(&mut out.timelines);
    stats.log_error_count = out.error_count;
    stats.log_errors = std::mem::take(&mut out.errors);
    Ok(stats)
}

struct Decoder<'a> {
    path: &'a str,
    bad: u64,
}

impl Decoder<'_> {
    fn decode<T: DeserializeOwned>(
        &mut self,
        lg: &mut SessionLogger,
        tick: u64,
        topic: &str,
        bytes: &[u8],
    ) -> Option<T> {
        match serde_json::from_slice(bytes) {
            Ok(v) => Some(v),
            Err(e) => {
                self.bad += 1;
                if lg.stats.damage.len() < MAX_DAMAGE_LINES {
                    lg.stats.damage.push(format!(
                        "{}: tick {tick}: undecodable {topic} message skipped: {e}",
                        self.path
                    ));
                }
                None
            }
        }
    }
}

fn convert_session(
    out: &mut Out,
    path: &Path,
    mut reader: SessionReader,
    root: &str,
    opts: &ViewOptions,
) -> crate::SessionStats {
    let p = path.display().to_string();
    let mut lg = SessionLogger::new(root, opts);
    lg.stats.source = p.clone();
    lg.stats.scene = reader.info().scene_name.clone();
    let object = reader.info().object.clone();
    out.rec.reset_time();
    match tandem_replay::replay::rebuild_scene(&reader, &p) {
        Ok(scene) => match EnvironmentModel::build(scene, &BuildOptions::default()) {
            Ok(model) => lg.log_model(out, &model, &object),
            Err(e) => lg.stats.damage.push(format!(
                "{p}: the scene model cannot be built ({e}); only the recorded data is shown"
            )),
        },
        Err(e) => lg.stats.damage.push(format!(
            "{p}: the scene cannot be rebuilt ({e}); only the recorded data is shown"
        )),
    }
    let mut dec = Decoder { path: &p, bad: 0 };
    loop {
        let rt: RecordedTick = match reader.next_tick() {
            Ok(Some(t)) => t,
            Ok(None) => break,
            Err(e) => {
                lg.stats.damage.push(format!(
                    "{p}: damaged after {} complete ticks ({e}); the readable part was converted",
                    lg.stats.ticks_read
                ));
                break;
            }
        };
        // The recorder's log time is the tick's session time, never going backwards.
        let time = rt.log_time_ns as f64 * 1e-9;
        lg.count_tick(time, rt.input.as_ref().map(|i| &i.pose.position));
        let view = lg.is_view_tick(time);
        let mut time_set = false;
        let mut guidance = None;
        let mut authority = None;
        let mut intent = None;
        let mut obstacles = None;
        for (topic, bytes) in &rt.outputs {
            let topic = topic.as_str();
            match topic {
                topics::PLAN_TOPOLOGICAL => {
                    if let Some(m) =
                        dec.decode::<TopologicalPlanMsg>(&mut lg, rt.tick, topic, bytes)
                    {
                        if !time_set {
                            out.set_time(rt.tick, time);
                            time_set = true;
                        }
                        lg.topological(out, &m);
                    }
                }
                topics::PLAN_GEOMETRIC => {
                    if let Some(m) = dec.decode::<GeometricPlanMsg>(&mut lg, rt.tick, topic, bytes)
                    {
                        if !time_set {
                            out.set_time(rt.tick, time);
                            time_set = true;
                        }
                        lg.geometric(out, &m);
                    }
                }
                topics::EVENTS => {
                    if let Some(m) = dec.decode::<EventMsg>(&mut lg, rt.tick, topic, bytes) {
                        if !time_set {
                            out.set_time(rt.tick, time);
                            time_set = true;
                        }
                        lg.event(out, &m);
                    }
                }
                topics::GUIDANCE if view => {
                    guidance = dec.decode::<GuidanceMsg>(&mut lg, rt.tick, topic, bytes)
                }
                topics::AUTHORITY if view => {
                    authority = dec.decode::<AuthorityMsg>(&mut lg, rt.tick, topic, bytes)
                }
                topics::INTENT if view => {
                    intent = dec.decode::<IntentMsg>(&mut lg, rt.tick, topic, bytes)
                }
                topics::OBSTACLES if view => {
                    obstacles = dec.decode::<ObstaclesMsg>(&mut lg, rt.tick, topic, bytes)
                }
                _ => {}
            }
        }
        if view {
            if !time_set {
                out.set_time(rt.tick, time);
            }
            lg.frame(
                out,
                time,
                rt.input.as_ref().map(|i| &i.pose),
                guidance.as_ref(),
                authority.as_ref(),
                intent.as_ref(),
                obstacles.as_ref(),
            );
        }
    }
    if dec.bad > MAX_DAMAGE_LINES as u64 {
        lg.stats.damage.push(format!(
            "{p}: {} undecodable messages skipped in all",
            dec.bad
        ));
    }
    lg.finish(out);
    lg.stats.clone()
}
