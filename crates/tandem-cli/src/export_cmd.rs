//! `tandem export REC|DIR --format csv|parquet [--out DIR]`: per-tick tables of recordings
//! (the columns and formats are `tandem-export`'s).

use anyhow::{Result, bail};
use std::path::PathBuf;
use tandem_export::{ExportError, Exported, Format};

/// Arguments of `tandem export`.
#[derive(Clone, Debug, clap::Args)]
pub struct ExportArgs {
    /// A recording, or a folder of recordings (searched recursively for *.mcap).
    pub input: PathBuf,
    /// File format.
    #[arg(long, value_enum)]
    pub format: FormatArg,
    /// Output folder (default: beside the recording; for a folder, DIR/export).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `--format`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum FormatArg {
    /// CSV with a header line.
    Csv,
    /// Apache Parquet (one dataset for a folder).
    Parquet,
}

impl From<FormatArg> for Format {
    fn from(f: FormatArg) -> Format {
        match f {
            FormatArg::Csv => Format::Csv,
            FormatArg::Parquet => Format::Parquet,
        }
    }
}

fn line(e: &Exported) -> String {
    format!(
        "{} -> {} ({} rows)\n",
        e.recording.display(),
        e.out.display(),
        e.rows
    )
}

/// Runs `tandem export`; returns what to print. A damaged recording is exported up to the
/// damage and then reported as an error (exit 1), as is any recording of a folder that
/// could not be exported.
pub fn export_cmd(a: &ExportArgs) -> Result<String> {
    let format = Format::from(a.format);
    if !a.input.is_dir() {
        let out = match &a.out {
            Some(o) => o.clone(),
            None => a
                .input
                .parent()
                .filter(|p| !p.as_os_str().is_empty())
                .map_or_else(|| PathBuf::from("."), PathBuf::from),
        };
        let e = tandem_export::export_file(&a.input, &out, format)?;
        return Ok(line(&e));
    }
    let out = a.out.clone().unwrap_or_else(|| a.input.join("export"));
    let r = tandem_export::export_dir(&a.input, &out, format)?;
    let mut text: String = r.files.iter().map(line).collect();
    text.push_str(&format!(
        "{} of {} recordings exported to {} ({} columns{})\n",
        r.files.len(),
        r.files.len() + r.failed.len(),
        out.display(),
        r.layout.columns().len(),
        if matches!(format, Format::Parquet) {
            "; read it as one dataset: pandas.read_parquet(DIR)"
        } else {
            ""
        }
    ));
    if r.failed.is_empty() {
        return Ok(text);
    }
    print!("{text}");
    let why: Vec<String> = r.failed.iter().map(ExportError::to_string).collect();
    bail!(
        "{} recording(s) not (fully) exported:\n  {}",
        why.len(),
        why.join("\n  ")
    )
}
