//! Batch replay: many recordings, several threads, deterministic shards, mergeable reports.
//!
//! The list of recordings is every `*.mcap` below the given paths, sorted by path. Shard
//! `K/N` (1-based) takes the recordings whose index `i` in that list has `i % N == K − 1`.
//! Each recording is replayed by one worker; results are stored by list index, so the summary
//! is the same whatever the number of threads. A shard report carries what `report merge`
//! needs to check the shards belong together: the digest of the full list, of the
//! configuration override and the Tandem version. The summary CSV of the rows is
//! `tandem-report`'s.

use crate::closed_loop::{ClosedLoopOptions, Intervals, TrialMetrics, closed_loop_file};
use crate::replay::{ReplayOptions, replay_file};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};
use tandem_recording::TrialLabels;
use tandem_session::ConfigOverride;

/// Every `*.mcap` file below `roots` (files given directly are kept), sorted, deduplicated.
pub fn list_recordings(roots: &[PathBuf]) -> std::io::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for r in roots {
        if r.is_dir() {
            walk(r, &mut out)?;
        } else {
            out.push(r.clone());
        }
    }
    out.sort();
    out.dedup();
    Ok(out)
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            walk(&p, out)?;
        } else if p.extension().is_some_and(|e| e == "mcap") {
            out.push(p);
        }
    }
    Ok(())
}

/// A shard `K/N` (1-based `k`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1-based index.
    pub k: u32,
    /// Count.
    pub n: u32,
}

/// Why a shard specification (`K/N`, a Slurm task's environment) is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    /// Not of the form `K/N`.
    #[error("shard '{0}' is not K/N")]
    NotKOverN(String),
    /// `K` or `N` is not a number.
    #[error("shard '{shard}': {which} is not a number")]
    NotANumber {
        /// The shard as given.
        shard: String,
        /// `K` or `N`.
        which: &'static str,
    },
    /// Not `1 <= K <= N`.
    #[error("shard {k}/{n}: need 1 <= K <= N")]
    OutOfRange {
        /// K.
        k: u32,
        /// N.
        n: u32,
    },
    /// A Slurm variable is not set.
    #[error("{0} is not set{hint}", hint = if *.0 == "SLURM_ARRAY_TASK_ID" { " (is this a Slurm job array task?)" } else { "" })]
    Unset(&'static str),
    /// A Slurm variable is not a number.
    #[error("{name} '{value}' is not a number")]
    NotANumberVar {
        /// Variable.
        name: &'static str,
        /// Its value.
        value: String,
    },
    /// `SLURM_ARRAY_TASK_ID` is outside `1..=N` with `--shard slurm/N`.
    #[error(
        "SLURM_ARRAY_TASK_ID {id} is not a shard of 1..{n}: with --shard slurm/{n} submit the array as --array=1-{n} (or a subset of it)"
    )]
    NotATask {
        /// The task id.
        id: u32,
        /// N.
        n: u32,
    },
}

/// A Slurm variable as a number.
fn slurm_var(get: &dyn Fn(&str) -> Option<String>, name: &'static str) -> Result<u32, ShardError> {
    let raw = get(name).ok_or(ShardError::Unset(name))?;
    raw.trim().parse().map_err(|_| ShardError::NotANumberVar {
        name,
        value: raw.clone(),
    })
}

impl Shard {
    /// The whole list.
    pub const ALL: Shard = Shard { k: 1, n: 1 };

    /// Parses `K/N`.
    pub fn parse(s: &str) -> Result<Shard, ShardError> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| ShardError::NotKOverN(s.to_string()))?;
        let number = |v: &str, which| {
            v.trim().parse::<u32>().map_err(|_| ShardError::NotANumber {
                shard: s.to_string(),
                which,
            })
        };
        Shard::new(number(k, "K")?, number(n, "N")?)
    }

    /// Checks `1 ≤ k ≤ n`.
    pub fn new(k: u32, n: u32) -> Result<Shard, ShardError> {
        if n == 0 || k == 0 || k > n {
            return Err(ShardError::OutOfRange { k, n });
        }
        Ok(Shard { k, n })
    }

    /// The shard of a Slurm job array task: `SLURM_ARRAY_TASK_ID` (0- or 1-based, see
    /// `SLURM_ARRAY_TASK_MIN`) and `SLURM_ARRAY_TASK_COUNT`.
    pub fn from_slurm_env(get: &dyn Fn(&str) -> Option<String>) -> Result<Shard, ShardError> {
        let id = slurm_var(get, "SLURM_ARRAY_TASK_ID")?;
        let count = slurm_var(get, "SLURM_ARRAY_TASK_COUNT")?;
        let min = slurm_var(get, "SLURM_ARRAY_TASK_MIN").unwrap_or(0);
        Shard::new(id - min.min(id) + 1, count)
    }

    /// The shard of a Slurm job array task when the shard count is given: `K` is
    /// `SLURM_ARRAY_TASK_ID` itself (submit with `--array=1-N`), `N` is `n`. Unlike
    /// [`Shard::from_slurm_env`] this stays right when only some tasks are re-submitted
    /// (`sbatch --array=3 ...`), where Slurm's task count and minimum describe the re-run,
    /// not the original array.
    pub fn from_slurm_array_id(
        get: &dyn Fn(&str) -> Option<String>,
        n: u32,
    ) -> Result<Shard, ShardError> {
        let id = slurm_var(get, "SLURM_ARRAY_TASK_ID")?;
        if id == 0 || id > n {
            return Err(ShardError::NotATask { id, n });
        }
        Shard::new(id, n)
    }

    /// Selects this shard's items (round robin over the sorted list).
    pub fn select<T: Clone>(&self, items: &[T]) -> Vec<(usize, T)> {
        items
            .iter()
            .enumerate()
            .filter(|(i, _)| (*i as u32) % self.n == self.k - 1)
            .map(|(i, x)| (i, x.clone()))
            .collect()
    }
}

/// One row of the batch summary.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SummaryRow {
    /// Index in the full sorted list.
    pub index: usize,
    /// Recording path as listed.
    pub recording: String,
    /// `ok`, `diverged` or `error`.
    pub status: String,
    /// Ticks replayed.
    pub ticks: u64,
    /// Bit-identical.
    pub bit_identical: bool,
    /// First divergence tick.
    pub first_divergence_tick: Option<u64>,
    /// Goal reached (recorded / replayed).
    pub goal_recorded: bool,
    /// Goal reached in the replay.
    pub goal_replayed: bool,
    /// Time to goal recorded, s.
    pub time_to_goal_recorded_s: Option<f64>,
    /// Time to goal replayed, s.
    pub time_to_goal_replayed_s: Option<f64>,
    /// Re-plans recorded.
    pub replans_recorded: u64,
    /// Re-plans replayed.
    pub replans_replayed: u64,
    /// Random configurations recorded.
    pub random_configurations_recorded: u64,
    /// Random configurations replayed.
    pub random_configurations_replayed: u64,
    /// Max force difference, N.
    pub max_force_difference_n: f64,
    /// Replayed output digest.
    pub digest: String,
    /// Error message.
    pub error: String,
    /// A closed-loop batch's comparison (`None` in an open-loop batch).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub closed_loop: Option<ClosedLoopRow>,
}

/// The trial metrics a closed-loop batch compares.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RowMetrics {
    /// Goal reached.
    pub goal_reached: bool,
    /// Time to goal, s.
    pub time_to_goal_s: Option<f64>,
    /// Path length, m.
    pub path_length_m: f64,
    /// Re-plans.
    pub replans: u64,
    /// Mean authority weight.
    pub mean_alpha: f64,
    /// Time in exploring mode, s.
    pub time_exploring_s: f64,
    /// Largest guidance force, N.
    pub peak_force_n: f64,
}

impl From<&TrialMetrics> for RowMetrics {
    fn from(m: &TrialMetrics) -> Self {
        let s = &m.summary;
        RowMetrics {
            goal_reached: s.goal_reached,
            time_to_goal_s: s.time_to_goal_s,
            path_length_m: s.path_length_m,
            replans: s.replans,
            mean_alpha: s.mean_alpha,
            time_exploring_s: s.time_exploring_s,
            peak_force_n: m.peak_force_n,
        }
    }
}

/// One recording of a closed-loop batch: recorded against counterfactual.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoopRow {
    /// The recording's `condition` label (a study's), empty without one.
    pub condition: String,
    /// The recording's `participant` label, empty without one.
    pub participant: String,
    /// The recorded trial.
    pub recorded: RowMetrics,
    /// The counterfactual trial.
    pub counterfactual: RowMetrics,
    /// Session time of the first plan where they part (`None`: same plans, or the
    /// counterfactual made fewer).
    pub parted_at_s: Option<f64>,
    /// The fit's R² of the hand's velocity.
    pub fit_r2: f64,
    /// The fit reproduces its own recording within the documented thresholds
    /// ([`crate::fidelity_limits`]); when false the counterfactual is no result.
    #[serde(default)]
    pub reliable: bool,
    /// The thresholds the fit's self-consistency exceeded (empty when reliable).
    #[serde(default)]
    pub unreliable_because: Vec<String>,
    /// The counterfactual's ranges over seeded runs (`None` without `--replays`).
    #[serde(default)]
    pub seeded: Option<Intervals>,
}

/// A shard's report (what `report merge` joins).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShardReport {
    /// Format marker.
    pub format: String,
    /// Tandem version.
    pub tandem_version: String,
    /// Digest of the full recording list (paths and sizes).
    pub list_digest: String,
    /// Number of recordings in the full list.
    pub list_len: usize,
    /// Digest of the configuration override text (empty string when none).
    pub config_digest: String,
    /// Which shard.
    pub shard: Shard,
    /// `open-loop` (recorded inputs) or `closed-loop` (fitted participants).
    #[serde(default = "open_loop")]
    pub mode: String,
    /// Seeded runs per recording of a closed-loop batch (`--replays`).
    #[serde(default)]
    pub replays: usize,
    /// Rows of this shard, by index.
    pub rows: Vec<SummaryRow>,
}

fn hex(d: impl AsRef<[u8]>) -> String {
    hex::encode(d)
}

/// Digest of a recording list (paths and file sizes).
pub fn list_digest(list: &[PathBuf]) -> String {
    let mut h = Sha256::new();
    for p in list {
        h.update(p.display().to_string().as_bytes());
        h.update([0]);
        let len = std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
        h.update(len.to_le_bytes());
    }
    hex(h.finalize())
}

/// Digest of a configuration override.
pub fn config_digest(text: Option<&str>) -> String {
    hex(Sha256::digest(text.unwrap_or("").as_bytes()))
}

fn open_loop() -> String {
    "open-loop".to_string()
}

/// Replays `shard` of `list` on `threads` workers; `progress(done, total)` is called after
/// each recording.
pub fn replay_batch(
    list: &[PathBuf],
    shard: Shard,
    config_override: Option<&ConfigOverride>,
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> ShardReport {
    let rows = rows_on_threads(&shard.select(list), threads, progress, &|index, path| {
        replay_row(index, path, config_override)
    });
    shard_report(list, shard, config_override, open_loop(), rows)
}

/// Closed-loop replays of `shard` of `list` (each recording's fitted participant drives the
/// stack with the override, plus `replays` seeded runs each), on `threads` workers, like
/// [`replay_batch`].
pub fn closed_loop_batch(
    list: &[PathBuf],
    shard: Shard,
    config_override: Option<&ConfigOverride>,
    replays: usize,
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> ShardReport {
    let rows = rows_on_threads(&shard.select(list), threads, progress, &|index, path| {
        closed_loop_row(index, path, config_override, replays)
    });
    ShardReport {
        replays,
        ..shard_report(list, shard, config_override, "closed-loop".into(), rows)
    }
}

fn shard_report(
    list: &[PathBuf],
    shard: Shard,
    config_override: Option<&ConfigOverride>,
    mode: String,
    rows: Vec<SummaryRow>,
) -> ShardReport {
    ShardReport {
        format: "tandem-shard-report/1".to_string(),
        tandem_version: env!("CARGO_PKG_VERSION").to_string(),
        list_digest: list_digest(list),
        list_len: list.len(),
        config_digest: config_digest(config_override.map(|o| o.text.as_str())),
        shard,
        mode,
        replays: 0,
        rows,
    }
}

/// The row of every item, made by `row` on `threads` workers and stored by item, so the
/// result does not depend on the thread count.
fn rows_on_threads(
    items: &[(usize, PathBuf)],
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
    row: &(dyn Fn(usize, &Path) -> SummaryRow + Sync),
) -> Vec<SummaryRow> {
    let total = items.len();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<SummaryRow>>> = Mutex::new(vec![None; total]);
    let threads = threads.clamp(1, total.max(1));
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                loop {
                    let j = next.fetch_add(1, Ordering::SeqCst);
                    if j >= total {
                        break;
                    }
                    let (index, path) = &items[j];
                    let r = row(*index, path);
                    results.lock().unwrap_or_else(PoisonError::into_inner)[j] = Some(r);
                    let d = done.fetch_add(1, Ordering::SeqCst) + 1;
                    progress(d, total);
                }
            });
        }
    });
    // Every item has its row: one whose worker died is an error row, never a missing one.
    results
        .into_inner()
        .unwrap_or_else(PoisonError::into_inner)
        .into_iter()
        .zip(items)
        .map(|(r, (index, path))| {
            r.unwrap_or_else(|| SummaryRow {
                error: "the worker replaying it stopped".to_string(),
                ..error_row(*index, path)
            })
        })
        .collect()
}

/// The study labels of a recording; damaged ones leave the label columns empty and are
/// added to `error`.
fn study_labels(
    labels: &std::collections::BTreeMap<String, String>,
    error: &mut String,
) -> TrialLabels {
    TrialLabels::from_labels(labels).unwrap_or_else(|e| {
        if !error.is_empty() {
            error.push_str("; ");
        }
        error.push_str(&e.to_string());
        TrialLabels::default()
    })
}

fn closed_loop_row(
    index: usize,
    path: &Path,
    config_override: Option<&ConfigOverride>,
    replays: usize,
) -> SummaryRow {
    let opts = ClosedLoopOptions {
        config_override: config_override.cloned(),
        out: None,
        replays,
    };
    let mut row = error_row(index, path);
    match closed_loop_file(path, &opts) {
        Err(e) => row.error = e.to_string(),
        Ok(r) => {
            let (rec, cf) = (&r.recorded.summary, &r.counterfactual.summary);
            row.status = "ok".into();
            row.ticks = cf.ticks;
            row.goal_recorded = rec.goal_reached;
            row.goal_replayed = cf.goal_reached;
            row.time_to_goal_recorded_s = rec.time_to_goal_s;
            row.time_to_goal_replayed_s = cf.time_to_goal_s;
            row.replans_recorded = rec.replans;
            row.replans_replayed = cf.replans;
            row.random_configurations_recorded = rec.random_configurations;
            row.random_configurations_replayed = cf.random_configurations;
            row.digest = cf.digest.clone();
            row.error = r.fit.damage.clone().unwrap_or_default();
            let labels = study_labels(&r.labels, &mut row.error);
            row.closed_loop = Some(ClosedLoopRow {
                condition: labels.condition.unwrap_or_default(),
                participant: labels.participant.unwrap_or_default(),
                recorded: RowMetrics::from(&r.recorded),
                counterfactual: RowMetrics::from(&r.counterfactual),
                parted_at_s: r.parting.as_ref().and_then(|p| p.time_s),
                fit_r2: r.fit.fit.quality.r2_velocity,
                reliable: r.fidelity.reliable,
                unreliable_because: r.fidelity.reasons.clone(),
                seeded: r.intervals.clone(),
            });
        }
    }
    row
}

/// The row of a recording that could not be replayed (its `error` still empty).
fn error_row(index: usize, path: &Path) -> SummaryRow {
    SummaryRow {
        index,
        recording: path.display().to_string(),
        status: "error".into(),
        ticks: 0,
        bit_identical: false,
        first_divergence_tick: None,
        goal_recorded: false,
        goal_replayed: false,
        time_to_goal_recorded_s: None,
        time_to_goal_replayed_s: None,
        replans_recorded: 0,
        replans_replayed: 0,
        random_configurations_recorded: 0,
        random_configurations_replayed: 0,
        max_force_difference_n: 0.0,
        digest: String::new(),
        error: String::new(),
        closed_loop: None,
    }
}

fn replay_row(index: usize, path: &Path, config_override: Option<&ConfigOverride>) -> SummaryRow {
    let opts = ReplayOptions {
        config_override: config_override.cloned(),
        out: None,
    };
    let mut row = error_row(index, path);
    match replay_file(path, &opts) {
        Err(e) => row.error = e.to_string(),
        Ok(r) => {
            row.status = if r.damage.is_some() {
                "damaged".into()
            } else if r.bit_identical {
                "ok".into()
            } else {
                "diverged".into()
            };
            row.ticks = r.ticks;
            row.bit_identical = r.bit_identical;
            row.first_divergence_tick = r.first_divergence().map(|d| d.0);
            row.goal_recorded = r.recorded_metrics.goal_reached;
            row.goal_replayed = r.replayed_metrics.goal_reached;
            row.time_to_goal_recorded_s = r.recorded_metrics.time_to_goal_s;
            row.time_to_goal_replayed_s = r.replayed_metrics.time_to_goal_s;
            row.replans_recorded = r.recorded_metrics.replans;
            row.replans_replayed = r.replayed_metrics.replans;
            row.random_configurations_recorded = r.recorded_metrics.random_configurations;
            row.random_configurations_replayed = r.replayed_metrics.random_configurations;
            row.max_force_difference_n = r
                .channels
                .iter()
                .find(|c| c.topic == tandem_recording::topics::GUIDANCE)
                .and_then(|c| c.max_difference)
                .unwrap_or(0.0);
            row.digest = r.replayed_digest;
            row.error = r.damage.unwrap_or_default();
        }
    }
    row
}

/// Why shard reports do not merge.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MergeError {
    /// No report found.
    #[error("no shard reports in {0}")]
    Empty(String),
    /// Reports disagree on N.
    #[error("shard counts differ: {a} says N = {na}, {b} says N = {nb}")]
    Count {
        /// First file.
        a: String,
        /// Its N.
        na: u32,
        /// Other file.
        b: String,
        /// Its N.
        nb: u32,
    },
    /// A shard is missing.
    #[error("shard {k}/{n} is missing (have {have})")]
    Missing {
        /// Missing K.
        k: u32,
        /// N.
        n: u32,
        /// Shards present.
        have: String,
    },
    /// A shard appears twice.
    #[error("shard {k}/{n} appears twice: {a} and {b}")]
    Duplicate {
        /// K.
        k: u32,
        /// N.
        n: u32,
        /// First file.
        a: String,
        /// Second file.
        b: String,
    },
    /// A shard came from a different list, config or version.
    #[error("{file} ({what}) differs from {reference}: {detail}")]
    Mismatch {
        /// Offending file.
        file: String,
        /// `recording list`, `config` or `Tandem version`.
        what: String,
        /// Reference file.
        reference: String,
        /// Values.
        detail: String,
    },
    /// A file is not a shard report.
    #[error("{file}: not a shard report: {detail}")]
    Bad {
        /// File.
        file: String,
        /// Parser message.
        detail: String,
    },
}

/// Merges shard reports (file name, report) into the rows a single machine would have
/// produced, refusing incomplete or inconsistent sets.
pub fn merge_reports(
    mut reports: Vec<(String, ShardReport)>,
) -> Result<Vec<SummaryRow>, MergeError> {
    reports.sort_by(|a, b| (a.1.shard.k, &a.0).cmp(&(b.1.shard.k, &b.0)));
    let Some((ref_name, reference)) = reports.first().cloned() else {
        return Err(MergeError::Empty(String::new()));
    };
    for (name, r) in &reports {
        if r.shard.n != reference.shard.n {
            return Err(MergeError::Count {
                a: ref_name.clone(),
                na: reference.shard.n,
                b: name.clone(),
                nb: r.shard.n,
            });
        }
        for (what, a, b) in [
            ("recording list", &reference.list_digest, &r.list_digest),
            ("config", &reference.config_digest, &r.config_digest),
            (
                "Tandem version",
                &reference.tandem_version,
                &r.tandem_version,
            ),
            ("mode", &reference.mode, &r.mode),
            (
                "seeded runs (--replays)",
                &reference.replays.to_string(),
                &r.replays.to_string(),
            ),
        ] {
            if a != b {
                return Err(MergeError::Mismatch {
                    file: name.clone(),
                    what: what.to_string(),
                    reference: ref_name.clone(),
                    detail: format!("{b} vs {a}"),
                });
            }
        }
    }
    let n = reference.shard.n;
    for w in reports.windows(2) {
        if w[0].1.shard.k == w[1].1.shard.k {
            return Err(MergeError::Duplicate {
                k: w[0].1.shard.k,
                n,
                a: w[0].0.clone(),
                b: w[1].0.clone(),
            });
        }
    }
    let have: Vec<u32> = reports.iter().map(|r| r.1.shard.k).collect();
    for k in 1..=n {
        if !have.contains(&k) {
            return Err(MergeError::Missing {
                k,
                n,
                have: have
                    .iter()
                    .map(|k| format!("{k}/{n}"))
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
    }
    let mut rows: Vec<SummaryRow> = reports.into_iter().flat_map(|r| r.1.rows).collect();
    rows.sort_by_key(|r| r.index);
    Ok(rows)
}

/// The per-shard report file name for `summary` (e.g. `summary.csv` → `summary.shard-2-of-4.json`).
pub fn shard_file_name(summary: &Path, shard: Shard) -> PathBuf {
    let stem = summary
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "summary".into());
    summary.with_file_name(format!("{stem}.shard-{}-of-{}.json", shard.k, shard.n))
}
