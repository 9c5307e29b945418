//! Offline conversion: recordings read tick by tick into a Rerun stream.

use crate::logger::{Out, SessionLogger, sanitize};
use crate::{ConversionStats, Sink, ViewOptions, ViewerError, open_stream};
use rerun::RecordingStream;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tandem_model::{BuildOptions, EnvironmentModel};
use tandem_recording::session::{RecordedTick, SessionReader};
use tandem_session::TickOutput;
use tandem_session::channel::TickDecoder;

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

/// The scene model of a recording, or why there is none (only the recorded data is shown).
fn session_model(reader: &SessionReader, p: &str) -> Result<Arc<EnvironmentModel>, String> {
    let scene = tandem_replay::replay::rebuild_scene(reader, p).map_err(|e| {
        format!("{p}: the scene cannot be rebuilt ({e}); only the recorded data is shown")
    })?;
    EnvironmentModel::build(scene, &BuildOptions::default())
        .map(Arc::new)
        .map_err(|e| {
            format!("{p}: the scene model cannot be built ({e}); only the recorded data is shown")
        })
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
    let model = match session_model(&reader, &p) {
        Ok(model) => {
            lg.log_model(out, &model, &object);
            Some(model)
        }
        Err(why) => {
            lg.stats.damage.push(why);
            None
        }
    };
    let mut decoder = TickDecoder::new(model);
    let mut tick = TickOutput::default();
    let mut bad = 0u64;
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
        decoder.decode_lenient(rt.tick, rt.input.as_ref(), rt.messages(), &mut tick, |e| {
            bad += 1;
            if lg.stats.damage.len() < MAX_DAMAGE_LINES {
                lg.stats
                    .damage
                    .push(format!("{p}: undecodable message skipped: {e}"));
            }
        });
        lg.log_tick(out, rt.input.as_ref(), &tick);
    }
    if bad > MAX_DAMAGE_LINES as u64 {
        lg.stats
            .damage
            .push(format!("{p}: {bad} undecodable messages skipped in all"));
    }
    lg.finish(out);
    lg.stats.clone()
}
