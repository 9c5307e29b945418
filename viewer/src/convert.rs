//! Offline conversion: recordings read tick by tick into a Rerun stream.

use crate::blueprint::Layout;
use crate::compare;
use crate::logger::{Out, Paths, SessionLogger};
use crate::{ConversionStats, Sink, ViewOptions, ViewerError, open_stream};
use rerun::RecordingStream;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tandem_model::{BuildOptions, EnvironmentModel};
use tandem_recording::ReadAhead;
use tandem_recording::{RecordedTick, RecordingError, SessionReader};
use tandem_session::TickOutput;
use tandem_session::{OutputChannel, TickDecoder};

/// Most undecodable messages reported one by one per session.
const MAX_DAMAGE_LINES: usize = 8;

/// Converts recordings and sends them to `sink` with the default layout: one session alone,
/// or several as trials compared in one view (the scene drawn once, one trail and one series
/// per trial, aligned on [`ViewOptions::align`]; see the crate docs).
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
    let mut plan = compare::plan(inputs, &readers);
    let notes = compare::align(inputs, &mut plan, opts.align);
    let layout = Layout {
        scenes: plan.scenes.clone(),
        force_limit: opts
            .force_limit_n
            .unwrap_or_else(|| readers.first().map_or(f64::NAN, force_limit)),
        comparison: readers.len() > 1,
    };
    crate::blueprint::send(rec, &layout)?;
    let mut out = Out::new(rec.clone());
    let mut stats = ConversionStats {
        color_key: plan.color_key.clone(),
        ..Default::default()
    };
    for (((path, reader), paths), note) in inputs.iter().zip(readers).zip(plan.paths).zip(notes) {
        let mut s = convert_session(&mut out, path, reader, paths, opts);
        s.notes.extend(note);
        stats.sessions.push(s);
    }
    out.flush_series();
    stats.entity_paths = std::mem::take(&mut out.paths);
    stats.timelines = std::mem::take(&mut out.timelines);
    stats.log_error_count = out.error_count;
    stats.log_errors = std::mem::take(&mut out.errors);
    Ok(stats)
}

/// The device's force limit in a recording's configuration, N (NaN when absent).
pub(crate) fn force_limit(reader: &SessionReader) -> f64 {
    reader.info().config["planner"]["force_limit"]
        .as_f64()
        .unwrap_or(f64::NAN)
}

/// The scene model of a recording, or why there is none (only the recorded data is shown).
fn session_model(reader: &SessionReader, p: &str) -> Result<Arc<EnvironmentModel>, String> {
    let scene = tandem_replay::rebuild_scene(reader, p).map_err(|e| {
        format!("{p}: the scene cannot be rebuilt ({e}); only the recorded data is shown")
    })?;
    EnvironmentModel::build(scene, &BuildOptions::default())
        .map(Arc::new)
        .map_err(|e| {
            format!("{p}: the scene model cannot be built ({e}); only the recorded data is shown")
        })
}

/// A recorded tick's session time, from its log time (the recorder writes the rounded
/// nanoseconds of the tick's time; `SessionLogger::is_view_due` allows for the rounding).
fn tick_time(rt: &RecordedTick) -> f64 {
    rt.log_time_ns as f64 * 1e-9
}

/// True if the tick has a message shown whenever it comes: a plan or an event.
fn has_discrete(rt: &RecordedTick) -> bool {
    [
        OutputChannel::TopologicalPlan,
        OutputChannel::GeometricPlan,
        OutputChannel::Events,
    ]
    .into_iter()
    .any(|ch| rt.has(ch))
}

fn convert_session(
    out: &mut Out,
    path: &Path,
    reader: SessionReader,
    paths: Paths,
    opts: &ViewOptions,
) -> crate::SessionStats {
    let p = path.display().to_string();
    let offset = paths.time_offset;
    let mut lg = SessionLogger::new(paths, opts);
    lg.stats.source = p.clone();
    lg.stats.time_offset_s = offset;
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
    // Read and decompressed on a thread of its own, while this one logs.
    let mut reader = ReadAhead::new(reader);
    loop {
        let rt: Box<RecordedTick> = match reader.next_tick() {
            Ok(Some(t)) => t,
            Ok(None) => break,
            Err(e) => {
                lg.stats.damaged_file = matches!(e, RecordingError::Damaged { .. });
                lg.stats.damage.push(format!(
                    "{p}: damaged after {} complete ticks ({e}); the readable part was converted",
                    lg.stats.ticks_read
                ));
                break;
            }
        };
        if !lg.is_view_due(tick_time(&rt)) && !has_discrete(&rt) {
            // Counted, not decoded: most ticks of a 1 kHz recording are neither shown (the
            // view rate decimates them) nor carry a plan or an event; decoding their output
            // messages was a quarter of a conversion's time. The decoder's state moves on as
            // if decoded: without an event message the tick's events are empty.
            decoder.skip(rt.input.as_ref(), &TickOutput::default());
            lg.count_tick(tick_time(&rt), rt.input.as_ref().map(|i| &i.pose.position));
            reader.give_back(rt);
            continue;
        }
        rt.decode_lenient(&mut decoder, None, &mut tick, |e| {
            bad += 1;
            if lg.stats.damage.len() < MAX_DAMAGE_LINES {
                lg.stats
                    .damage
                    .push(format!("{p}: undecodable message skipped: {e}"));
            }
        });
        lg.log_tick(out, rt.input.as_ref(), &tick);
        reader.give_back(rt);
    }
    if bad > MAX_DAMAGE_LINES as u64 {
        lg.stats
            .damage
            .push(format!("{p}: {bad} undecodable messages skipped in all"));
    }
    lg.finish(out);
    lg.stats.clone()
}
