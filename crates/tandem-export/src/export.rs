//! Exporting recordings: one file, or a folder as one dataset (every file of the same
//! columns, written beside each other in the folder's layout).

use crate::sink::{CsvSink, FileSink, ParquetSink};
use crate::table::{BorderKey, Layout, RecordingInfo, RowWriter};
use crate::{Damage, ExportError};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tandem_model::{BuildOptions, EnvironmentModel};
use tandem_recording::SessionReader;
use tandem_session::TickDecoder;
use tandem_session::TickOutput;

/// The file format of an export.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Comma-separated values with a header line.
    Csv,
    /// Apache Parquet (zstd-compressed, one row group per 65 536 rows).
    Parquet,
}

impl Format {
    /// The file extension (`csv`, `parquet`).
    pub fn extension(self) -> &'static str {
        match self {
            Format::Csv => "csv",
            Format::Parquet => "parquet",
        }
    }
}

/// One recording exported.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Exported {
    /// The recording.
    pub recording: PathBuf,
    /// The file written.
    pub out: PathBuf,
    /// Rows written (one per recorded input).
    pub rows: u64,
}

/// A folder exported: the files written and the recordings that failed (damaged ones were
/// exported up to the damage and are among the failures too).
#[derive(Debug)]
pub struct DirExport {
    /// The shared column layout.
    pub layout: Layout,
    /// Files written completely, in recording order.
    pub files: Vec<Exported>,
    /// Recordings that could not be exported, or only in part.
    pub failed: Vec<ExportError>,
}

/// A recording opened, with its scene model.
struct Opened {
    reader: SessionReader,
    model: Arc<EnvironmentModel>,
}

/// Opens a recording and builds its scene model (from its attachments), reusing `cache`
/// (keyed by the scene digest) when the scene was built before.
fn open(
    path: &Path,
    cache: &mut BTreeMap<String, Arc<EnvironmentModel>>,
) -> Result<Opened, ExportError> {
    let reader = SessionReader::open(path).map_err(|source| ExportError::Open {
        path: path.to_path_buf(),
        source,
    })?;
    let digest = reader.info().scene_digest.clone();
    if let Some(model) = cache.get(&digest) {
        let model = Arc::clone(model);
        return Ok(Opened { reader, model });
    }
    let p = path.display().to_string();
    let scene = tandem_replay::rebuild_scene(&reader, &p).map_err(|source| ExportError::Scene {
        path: path.to_path_buf(),
        source: Box::new(source),
    })?;
    let model = EnvironmentModel::build(scene, &BuildOptions::default()).map_err(|source| {
        ExportError::Scene {
            path: path.to_path_buf(),
            source: Box::new(source),
        }
    })?;
    let model = Arc::new(model);
    cache.insert(digest, Arc::clone(&model));
    Ok(Opened { reader, model })
}

/// Exports one recording to `out_dir/<stem>.<ext>` with its own labels and borders as
/// columns. A damaged recording is exported up to the damage, then reported as
/// [`ExportError::Damaged`] (the file is written and says how many rows it has).
pub fn export_file(path: &Path, out_dir: &Path, format: Format) -> Result<Exported, ExportError> {
    let opened = open(path, &mut BTreeMap::new())?;
    let labels = opened.reader.info().labels.keys().cloned();
    let layout = Layout::new(labels, BorderKey::of(&opened.model));
    let name = file_name(path);
    let out = out_dir.join(Path::new(&name).with_extension(format.extension()));
    write_table(opened, &layout, path, &name, &out, format)
}

/// Exports every recording under `dir` (recursively, `*.mcap`, sorted) into `out_dir`,
/// mirroring the folder's layout (`P01/01-guided.mcap` → `P01/01-guided.parquet`). Every
/// file has the same columns (the union of the recordings' labels and scene borders), so a
/// reader takes the folder as one dataset (`pandas.read_parquet(out_dir)`).
pub fn export_dir(dir: &Path, out_dir: &Path, format: Format) -> Result<DirExport, ExportError> {
    let list =
        tandem_replay::list_recordings(&[dir.to_path_buf()]).map_err(|source| ExportError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    if list.is_empty() {
        return Err(ExportError::NoRecordings {
            dir: dir.to_path_buf(),
        });
    }
    let mut cache = BTreeMap::new();
    let mut failed = Vec::new();
    let mut usable = Vec::new();
    let (mut labels, mut borders) = (BTreeSet::new(), BTreeSet::new());
    for path in list {
        match open(&path, &mut cache) {
            Ok(o) => {
                labels.extend(o.reader.info().labels.keys().cloned());
                borders.extend(BorderKey::of(&o.model));
                usable.push(path);
            }
            Err(e) => failed.push(e),
        }
    }
    let layout = Layout::new(labels, borders.into_iter().collect());
    let mut files = Vec::new();
    for path in usable {
        let name = relative_name(dir, &path);
        let out = out_dir.join(Path::new(&name).with_extension(format.extension()));
        let written = open(&path, &mut cache)
            .and_then(|o| write_table(o, &layout, &path, &name, &out, format));
        match written {
            Ok(e) => files.push(e),
            Err(e) => failed.push(e),
        }
    }
    Ok(DirExport {
        layout,
        files,
        failed,
    })
}

/// The file name of a recording (its path if it has none).
fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into(),
    )
}

/// `path` relative to `dir`, with `/` separators.
fn relative_name(dir: &Path, path: &Path) -> String {
    match path.strip_prefix(dir) {
        Ok(rel) => rel
            .components()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect::<Vec<_>>()
            .join("/"),
        Err(_) => file_name(path),
    }
}

/// Creates the sink of `format` at `path`.
fn create_sink(
    format: Format,
    path: &Path,
    layout: &Layout,
) -> Result<Box<dyn FileSink>, ExportError> {
    Ok(match format {
        Format::Csv => Box::new(CsvSink::create(path, layout.columns())?),
        Format::Parquet => Box::new(ParquetSink::create(path, layout.columns())?),
    })
}

/// Writes the table of one opened recording to `out` (through a temporary file beside it,
/// renamed once closed; removed if writing fails).
fn write_table(
    opened: Opened,
    layout: &Layout,
    path: &Path,
    name: &str,
    out: &Path,
    format: Format,
) -> Result<Exported, ExportError> {
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| ExportError::Io { path: p, source }
    };
    let dir = out.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let tmp = dir.join(format!(".{}.partial", file_name(out)));
    let written = fill(opened, layout, path, name, &tmp, format)
        .and_then(|r| std::fs::rename(&tmp, out).map_err(io(out)).map(|()| r));
    let (rows, damage) = written.inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })?;
    match damage {
        None => Ok(Exported {
            recording: path.to_path_buf(),
            out: out.to_path_buf(),
            rows,
        }),
        Some(damage) => Err(ExportError::Damaged {
            path: path.to_path_buf(),
            out: out.to_path_buf(),
            rows,
            damage: Box::new(damage),
        }),
    }
}

/// Writes every readable tick of `opened` to a new file `tmp`; returns the rows written and
/// the damage that ended the reading early, if any.
fn fill(
    mut opened: Opened,
    layout: &Layout,
    path: &Path,
    name: &str,
    tmp: &Path,
    format: Format,
) -> Result<(u64, Option<Damage>), ExportError> {
    let mut sink = create_sink(format, tmp, layout)?;
    let labels = opened.reader.info().labels.clone();
    let info = RecordingInfo {
        name: name.to_string(),
        status: study_status(path),
        device: opened.reader.info().device.clone(),
    };
    let mut rows = RowWriter::new(layout, &info, &labels, &opened.model);
    let mut decoder = TickDecoder::new(Some(Arc::clone(&opened.model)));
    let mut tick = TickOutput::default();
    let mut count = 0u64;
    let damage = loop {
        let rt = match opened.reader.next_tick() {
            Ok(Some(rt)) => rt,
            Ok(None) => break None,
            Err(e) => break Some(Damage::Recording(e)),
        };
        let Some(input) = &rt.input else { continue };
        if let Err(e) = rt.decode(&mut decoder, &mut tick) {
            break Some(Damage::Decode(e));
        }
        rows.row(input, &tick, sink.as_mut())?;
        count += 1;
    };
    let mut notes = vec![
        ("tandem.recording".to_string(), name.to_string()),
        ("tandem.rows".to_string(), count.to_string()),
    ];
    if let Some(d) = &damage {
        notes.push(("tandem.damage".to_string(), d.to_string()));
    }
    sink.finish(&notes)?;
    Ok((count, damage))
}

/// The recording's fate in the study manifest (`study.json`) of its folder: `finished`,
/// `redo`, `partial`, `device-failure`, `unlisted` when the manifest does not list it; ""
/// without a readable manifest.
pub fn study_status(path: &Path) -> String {
    let (Some(dir), Some(file)) = (path.parent(), path.file_name()) else {
        return String::new();
    };
    let mpath = dir.join(tandem_study::MANIFEST_FILE_NAME);
    let Ok(m) = tandem_study::Manifest::load(&mpath) else {
        return String::new();
    };
    let file = file.to_string_lossy();
    tandem_study::study_recordings(&m)
        .iter()
        .find(|r| r.file == file)
        .map_or("unlisted".to_string(), |r| r.status.as_str().to_string())
}
