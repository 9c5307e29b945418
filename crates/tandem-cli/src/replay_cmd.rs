//! `tandem replay` (one recording or a batch) and `tandem report merge`.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use tandem_recording::write_atomic;
use tandem_replay::{ClosedLoopOptions, closed_loop_file};
use tandem_replay::{
    MergeError, Shard, ShardReport, SummaryRow, closed_loop_batch, list_recordings, merge_reports,
    replay_batch, shard_file_name,
};
use tandem_replay::{ReplayOptions, fit_file, replay_file};
use tandem_report::{counterfactual_csv, counterfactual_markdown, summary_csv};
use tandem_session::ConfigOverride;

/// Arguments of `tandem replay`.
#[derive(Clone, Debug, clap::Args)]
pub struct ReplayArgs {
    /// A recording, or folders / several recordings for a batch.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Configuration override (TOML).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Write the replayed session to this recording (single file only).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Report: `.json` or `.md` for one recording, the summary `.csv` for a batch.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Take the K-th of N deterministic slices (`K/N`); `slurm` for the task of a whole job
    /// array; `slurm/N` for task K of `--array=1-N` (also right when re-running some tasks).
    #[arg(long)]
    pub shard: Option<String>,
    /// Worker threads for a batch.
    #[arg(long, default_value_t = crate::args::default_threads())]
    pub threads: usize,
    /// Exit with status 3 unless every replay is bit-identical.
    #[arg(long)]
    pub require_identical: bool,
    /// Closed loop: the participant fitted from the recording drives the (changed) stack,
    /// instead of the recorded poses; the report compares recorded and counterfactual trials.
    #[arg(long, conflicts_with = "require_identical")]
    pub closed_loop: bool,
    /// Closed loop: K more counterfactual runs over the fit's noise seeds and fold
    /// parameters; the report gives each metric's range.
    #[arg(long, default_value_t = 0, requires = "closed_loop")]
    pub replays: usize,
    /// Closed loop: exit with status 8 when the fit's self-consistency marks the
    /// counterfactual unreliable (docs/counterfactual.md).
    #[arg(long, requires = "closed_loop")]
    pub require_reliable: bool,
}

fn read_override(p: &Option<PathBuf>) -> Result<Option<ConfigOverride>> {
    p.as_ref()
        .map(|p| {
            tandem_recording::read_text(p)
                .map(|text| ConfigOverride::new(p.display().to_string(), text))
                .with_context(|| format!("cannot read config {}", p.display()))
        })
        .transpose()
}

/// Runs `tandem replay`; returns the text to print and whether the result is "identical".
pub fn replay_cmd(a: &ReplayArgs) -> Result<(String, bool)> {
    let over = read_override(&a.config)?;
    let single = a.inputs.len() == 1 && a.inputs[0].is_file() && a.shard.is_none();
    if a.closed_loop && single {
        return closed_loop_cmd(a, over);
    }
    if single {
        let rep = replay_file(
            &a.inputs[0],
            &ReplayOptions {
                config_override: over,
                out: a.out.clone(),
            },
        )?;
        let mut text = rep.to_markdown();
        write_report(a.report.as_deref(), &text, &rep)?;
        if rep.damage.is_some() {
            let hint = crate::record_tools::recover_hint(&a.inputs[0]);
            text.push_str(&format!("The recording is damaged; {hint}.\n"));
        }
        if let Some(o) = &a.out {
            text.push_str(&format!("\nreplayed session written to {}\n", o.display()));
        }
        return Ok((text, rep.bit_identical && rep.damage.is_none()));
    }
    if a.out.is_some() {
        bail!("--out is for a single recording; a batch writes only its summary (--report)");
    }
    let shard = match a.shard.as_deref() {
        None => Shard::ALL,
        Some("slurm") => Shard::from_slurm_env(&|k| std::env::var(k).ok())?,
        Some(s) if s.starts_with("slurm/") => {
            let n: u32 = s["slurm/".len()..]
                .trim()
                .parse()
                .map_err(|_| anyhow::anyhow!("shard '{s}': N is not a number"))?;
            Shard::from_slurm_array_id(&|k| std::env::var(k).ok(), n)?
        }
        Some(s) => Shard::parse(s)?,
    };
    let list = list_recordings(&a.inputs)?;
    if list.is_empty() {
        bail!("no .mcap recordings found in {:?}", a.inputs);
    }
    let selected = shard.select(&list).len();
    eprintln!(
        "replaying {selected} of {} recordings (shard {}/{}) on {} threads",
        list.len(),
        shard.k,
        shard.n,
        a.threads
    );
    let bar = crate::progress::Progress::new(selected, "replayed");
    let progress = |done: usize, _total: usize| bar.done(done, String::new);
    let report = if a.closed_loop {
        closed_loop_batch(&list, shard, over.as_ref(), a.replays, a.threads, &progress)
    } else {
        replay_batch(&list, shard, over.as_ref(), a.threads, &progress)
    };
    bar.finish();
    let csv = batch_csv(&report.rows, a.closed_loop)?;
    // The flag: every replay bit-identical or, closed loop, every counterfactual reliable.
    let identical = report.rows.iter().all(|r| match &r.closed_loop {
        Some(c) => c.reliable,
        None => r.bit_identical,
    });
    if a.closed_loop && a.shard.is_none() {
        let md = counterfactual_markdown(&report.rows);
        if let Some(r) = &a.report {
            let path = r.with_extension("md");
            write_atomic(&path, md.as_bytes())
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        eprint!("{md}");
    }
    match (&a.report, a.shard.is_some()) {
        (Some(r), true) => {
            let name = shard_file_name(r, shard);
            write_atomic(&name, &serde_json::to_vec_pretty(&report)?)
                .with_context(|| format!("cannot write {}", name.display()))?;
            Ok((
                format!("{csv}shard report written to {}\n", name.display()),
                identical,
            ))
        }
        (Some(r), false) => {
            write_atomic(r, csv.as_bytes())
                .with_context(|| format!("cannot write {}", r.display()))?;
            Ok((
                format!("{csv}summary written to {}\n", r.display()),
                identical,
            ))
        }
        (None, _) => Ok((csv, identical)),
    }
}

/// `tandem report merge DIR [--out FILE]`.
pub fn merge_cmd(dir: &Path, out: Option<&Path>) -> Result<String> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name().is_some_and(|n| {
                n.to_string_lossy().contains(".shard-") && n.to_string_lossy().ends_with(".json")
            })
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(MergeError::Empty(dir.display().to_string()).into());
    }
    let mut reports = Vec::new();
    for f in &files {
        let text = std::fs::read(f).with_context(|| format!("cannot read {}", f.display()))?;
        let r: ShardReport = serde_json::from_slice(&text).map_err(|e| MergeError::Bad {
            file: f.display().to_string(),
            detail: e.to_string(),
        })?;
        reports.push((f.display().to_string(), r));
    }
    let closed_loop = reports.first().is_some_and(|r| r.1.mode == "closed-loop");
    let rows = merge_reports(reports)?;
    let csv = batch_csv(&rows, closed_loop)?;
    if closed_loop {
        let md = counterfactual_markdown(&rows);
        if let Some(o) = out {
            let path = o.with_extension("md");
            write_atomic(&path, md.as_bytes())
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        eprint!("{md}");
    }
    if let Some(o) = out {
        write_atomic(o, csv.as_bytes()).with_context(|| format!("cannot write {}", o.display()))?;
        return Ok(format!(
            "merged {} shard reports into {}\n",
            files.len(),
            o.display()
        ));
    }
    Ok(csv)
}

/// Runs `tandem fit`: the fitted participant as text or JSON.
pub fn fit_cmd(file: &Path, json: bool) -> Result<String> {
    let report = fit_file(file)?;
    Ok(if json {
        serde_json::to_string_pretty(&report).context("cannot write the fit as JSON")?
    } else {
        report.to_text().trim_end().to_string()
    })
}

/// `tandem replay REC --closed-loop`: the counterfactual report (Markdown on the terminal;
/// `--report` as `.md` or JSON).
/// The flag is whether the counterfactual is reliable.
fn closed_loop_cmd(a: &ReplayArgs, over: Option<ConfigOverride>) -> Result<(String, bool)> {
    let opts = ClosedLoopOptions {
        config_override: over,
        out: a.out.clone(),
        replays: a.replays,
    };
    let rep = closed_loop_file(&a.inputs[0], &opts)?;
    let mut text = rep.to_markdown();
    write_report(a.report.as_deref(), &text, &rep)?;
    if let Some(o) = &a.out {
        text.push_str(&format!(
            "\ncounterfactual session written to {}\n",
            o.display()
        ));
    }
    Ok((text, rep.fidelity.reliable))
}

/// The summary CSV of a batch: the replay summary, or recorded against counterfactual.
fn batch_csv(rows: &[SummaryRow], closed_loop: bool) -> Result<String> {
    Ok(if closed_loop {
        counterfactual_csv(rows)?
    } else {
        summary_csv(rows)?
    })
}

/// Writes a single recording's report to `path`: the Markdown `md` for a `.md` file, else
/// `report` as JSON.
fn write_report(path: Option<&Path>, md: &str, report: &impl serde::Serialize) -> Result<()> {
    let Some(r) = path else {
        return Ok(());
    };
    let bytes = if r.extension().is_some_and(|e| e == "md") {
        md.as_bytes().to_vec()
    } else {
        serde_json::to_vec_pretty(report)?
    };
    write_atomic(r, &bytes).with_context(|| format!("cannot write {}", r.display()))
}
