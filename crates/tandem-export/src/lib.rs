//! # tandem-export — recordings out to the tools analysts use
//!
//! `tandem export REC|DIR --format csv|parquet` writes one row per recorded input: time,
//! the recording's status in its study (from the manifest: a redone or partial attempt is
//! told apart from the trial that counts) and its device, pose, velocity, the guidance sent,
//! α and disagreement, the intent probability of every
//! border of the scene, place and step, the tick's events, rejected inputs marked, and the
//! recording's study labels ([`Layout`] and [`Column`] list the columns).
//!
//! - [`export_file`]: one recording → `<stem>.csv` / `<stem>.parquet`;
//! - [`export_dir`]: a folder → the same layout of files, all with the same columns, which
//!   pandas, polars and pyarrow read as one dataset (`pandas.read_parquet(DIR)`).
//!
//! Recordings are read through [`tandem_recording::SessionReader`] and decoded with
//! [`tandem_session::TickDecoder`] (the scene model rebuilt from the recording's
//! attachments gives the place). Nothing is held per row: CSV is written row by row, Parquet
//! in Arrow record batches of [`BATCH_ROWS`] rows, one row group each. A damaged recording
//! is exported up to the damage and then reported ([`ExportError::Damaged`]).

mod export;
mod sink;
mod table;

pub use export::{DirExport, Exported, Format, export_dir, export_file, study_status};
pub use table::{
    BorderKey, Cell, Column, ColumnType, FIXED, INTENT_PREFIX, Layout, RECORDING_COLUMNS,
    RecordingInfo, RowWriter, TYPED_LABELS, TableSink, event_name, label_column, label_type,
};

pub use sink::BATCH_ROWS;

use std::path::PathBuf;

/// Why a recording stopped being readable part-way.
#[derive(Debug, thiserror::Error)]
pub enum Damage {
    /// The file is damaged or truncated.
    #[error(transparent)]
    Recording(tandem_recording::RecordingError),
    /// A recorded message does not decode.
    #[error(transparent)]
    Decode(tandem_session::SessionError),
}

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The recording cannot be opened as a Tandem session.
    #[error("{}: {}", path.display(), without_path(path, source))]
    Open {
        /// The recording.
        path: PathBuf,
        /// Why.
        source: tandem_recording::RecordingError,
    },
    /// The recording's scene cannot be rebuilt (needed for places and border names).
    #[error("{}: the scene cannot be rebuilt from the recording: {source}", path.display())]
    Scene {
        /// The recording.
        path: PathBuf,
        /// Why.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The recording is damaged: the rows before the damage were written.
    #[error(
        "{}: damaged after {rows} rows ({}); {} holds the {rows} rows read before it",
        path.display(),
        without_path(path, damage),
        out.display()
    )]
    Damaged {
        /// The recording.
        path: PathBuf,
        /// The file written.
        out: PathBuf,
        /// Rows written.
        rows: u64,
        /// What is damaged.
        damage: Box<Damage>,
    },
    /// A folder holds no recording.
    #[error("{}: no recording (*.mcap) in this folder", dir.display())]
    NoRecordings {
        /// The folder.
        dir: PathBuf,
    },
    /// Reading or writing a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Writing CSV.
    #[error("{}: {source}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// Why.
        source: csv::Error,
    },
    /// Writing Parquet.
    #[error("{}: {source}", path.display())]
    Parquet {
        /// The file.
        path: PathBuf,
        /// Why.
        source: parquet::errors::ParquetError,
    },
    /// A row does not fit its layout (a bug, reported rather than panicking).
    #[error("{}: internal error: {detail}", path.display())]
    Internal {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        detail: String,
    },
}

/// The text of `e` without a leading `<path>: ` (errors of the recording layer name their
/// file; the export's message names it once).
fn without_path(path: &std::path::Path, e: &dyn std::fmt::Display) -> String {
    let text = e.to_string();
    let prefix = format!("{}: ", path.display());
    text.strip_prefix(&prefix)
        .map_or(text.clone(), str::to_string)
}
