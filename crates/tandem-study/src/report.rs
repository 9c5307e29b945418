//! The study report: per-trial metrics gathered from the recordings (or from replays with a
//! configuration variant), tables per participant × condition as CSV and Markdown, and one
//! SVG plot per metric by condition.

use crate::manifest::{self, Manifest, TrialStatus};
use crate::study::Study;
use crate::trial_results::{BlockPosition, blocks};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::PoisonError;
use tandem_recording::session::SessionReader;
use tandem_replay::ReplayOptions;
use tandem_report::{Bar, BarChart, CsvTable, Num, Stats, YScale};
use tandem_session::channel::TickDecoder;
use tandem_session::trial::{SummaryBuilder, TrialSummary};
use tandem_session::{ConfigOverride, TickOutput};

/// Why the report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// IO.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Error.
        source: std::io::Error,
    },
    /// A manifest.
    #[error(transparent)]
    Manifest(#[from] manifest::ManifestError),
    /// A recording could not be read or replayed.
    #[error("{0}")]
    Recording(String),
    /// Nothing to report.
    #[error("{0}")]
    Empty(String),
    /// The report does not serialise to JSON.
    #[error("{path}: {source}")]
    Json {
        /// File.
        path: String,
        /// Error.
        #[source]
        source: serde_json::Error,
    },
    /// A table or a plot could not be rendered.
    #[error(transparent)]
    Render(#[from] tandem_report::ReportError),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// A reported metric.
pub struct Metric {
    /// Column name.
    pub key: &'static str,
    /// Human label.
    pub label: &'static str,
    /// Unit ("" if none).
    pub unit: &'static str,
    /// The value of a trial (None: not defined, e.g. time to goal of a trial that missed it).
    pub value: fn(&TrialSummary) -> Option<f64>,
}

/// The metrics of the report, in column order.
pub const METRICS: [Metric; 7] = [
    Metric {
        key: "time_to_goal_s",
        label: "Time to goal",
        unit: "s",
        value: |s| s.time_to_goal_s,
    },
    Metric {
        key: "path_length_m",
        label: "Path length",
        unit: "m",
        value: |s| Some(s.path_length_m),
    },
    Metric {
        key: "replans",
        label: "Re-plans",
        unit: "",
        value: |s| Some(s.replans as f64),
    },
    Metric {
        key: "time_against_guidance_s",
        label: "Time against the guidance",
        unit: "s",
        value: |s| Some(s.time_exploring_s),
    },
    Metric {
        key: "mean_alpha",
        label: "Mean authority weight",
        unit: "",
        value: |s| Some(s.mean_alpha),
    },
    Metric {
        key: "intent_switches",
        label: "Intent switches",
        unit: "",
        value: |s| Some(s.intent_switches as f64),
    },
    Metric {
        key: "random_configurations",
        label: "Random configurations",
        unit: "",
        value: |s| Some(s.random_configurations as f64),
    },
];

/// One finished, non-practice trial and its metrics.
#[derive(Clone, Debug, Serialize)]
pub struct TrialRow {
    /// Participant.
    pub participant: String,
    /// Condition.
    pub condition: String,
    /// Index in the participant's sequence.
    pub trial: u32,
    /// Repetition of the condition.
    pub repetition: u32,
    /// Recording (path).
    pub file: String,
    /// Seed.
    pub seed: u64,
    /// How the recorded session ended.
    pub ended_by: String,
    /// Block and place in the block of the participant's sequence (`trial_results.csv`).
    pub block: BlockPosition,
    /// Wall-clock start, seconds since the Unix epoch (the manifest's).
    pub started_unix_s: Option<u64>,
    /// Wall-clock end, seconds since the Unix epoch (the manifest's).
    pub ended_unix_s: Option<u64>,
    /// Metrics (recorded, or replayed with the variant).
    pub metrics: TrialSummary,
}

/// A participant × condition cell: its trials' means.
#[derive(Clone, Debug, Serialize)]
pub struct Cell {
    /// Participant.
    pub participant: String,
    /// Condition.
    pub condition: String,
    /// Trials.
    pub trials: usize,
    /// Trials that reached the goal.
    pub goals: usize,
    /// Per metric (same order as [`METRICS`]).
    pub stats: Vec<Stats>,
}

/// A whole study's report.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Study id.
    pub study: String,
    /// The configuration variant replayed, if any.
    pub variant: Option<String>,
    /// Conditions in declaration order.
    pub conditions: Vec<String>,
    /// Participants with at least one manifest, sorted.
    pub participants: Vec<String>,
    /// Per-trial rows (participant, then trial index).
    pub trials: Vec<TrialRow>,
    /// Participant × condition cells.
    pub cells: Vec<Cell>,
    /// Per condition, per metric: statistics over the participants' means.
    pub by_condition: Vec<(String, Vec<Stats>)>,
    /// Things the reader should know (incomplete participants, changed files…).
    pub notes: Vec<String>,
}

/// Metrics of a recording as recorded (no replay): the same computation as the replayer's
/// `recorded_metrics`.
pub fn recorded_metrics(path: &Path) -> Result<TrialSummary, ReportError> {
    let p = path.display().to_string();
    let mut reader =
        SessionReader::open(path).map_err(|e| ReportError::Recording(format!("{p}: {e}")))?;
    let mut b = SummaryBuilder::new(reader.info().rate_hz);
    let mut decoder = TickDecoder::new(None);
    let mut out = TickOutput::default();
    while let Some(rt) = reader
        .next_tick()
        .map_err(|e| ReportError::Recording(format!("{p}: {e}")))?
    {
        let Some(input) = &rt.input else { continue };
        rt.decode(&mut decoder, &mut out)
            .map_err(|e| ReportError::Recording(format!("{p}: {e}")))?;
        b.add(input, &out);
    }
    Ok(b.finish())
}

fn sha256_file(path: &Path) -> std::io::Result<String> {
    Ok(manifest::sha256_hex(&std::fs::read(path)?))
}

/// The manifests of a study under `root/<study id>/`: one per participant folder whose name
/// is the manifest's participant (folders set aside by `--force` are skipped), sorted.
pub fn manifests(study: &Study, root: &Path) -> Result<Vec<(PathBuf, Manifest)>, ReportError> {
    let dir = root.join(&study.id);
    let mut out = Vec::new();
    let entries = std::fs::read_dir(&dir).map_err(io(&dir))?;
    let mut dirs: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    for d in dirs {
        let mpath = d.join(manifest::FILE_NAME);
        if !mpath.is_file() {
            continue;
        }
        let m = Manifest::load(&mpath)?;
        let name = d
            .file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        if m.participant != name || m.study != study.id {
            continue;
        }
        out.push((d, m));
    }
    Ok(out)
}

/// One recording to measure.
#[derive(Clone, Debug)]
struct Job {
    participant: String,
    condition: String,
    trial: u32,
    repetition: u32,
    path: PathBuf,
    seed: u64,
    ended_by: String,
    block: BlockPosition,
    started_unix_s: Option<u64>,
    ended_unix_s: Option<u64>,
}

/// Builds the report: every finished, non-practice trial of every participant under
/// `root/<study>/`; with `variant` (a configuration override) every
/// recording is replayed with it on `threads` workers and the replayed metrics are used.
pub fn build(
    study: &Study,
    root: &Path,
    variant: Option<&ConfigOverride>,
    threads: usize,
) -> Result<Report, ReportError> {
    let found = manifests(study, root)?;
    if found.is_empty() {
        return Err(ReportError::Empty(format!(
            "no participant of study '{}' under {}",
            study.id,
            root.join(&study.id).display()
        )));
    }
    let mut notes = Vec::new();
    let mut jobs = Vec::new();
    let mut participants = Vec::new();
    for (dir, m) in &found {
        participants.push(m.participant.clone());
        if m.study_digest != study.digest {
            notes.push(format!(
                "{}: recorded with a different version of the study file (digest {}…)",
                m.participant,
                &m.study_digest[..m.study_digest.len().min(12)]
            ));
        }
        if !m.complete {
            let main = m.sequence.iter().filter(|p| !p.practice).count();
            let done = m
                .trials
                .iter()
                .filter(|t| t.status == TrialStatus::Finished && !t.practice)
                .count();
            notes.push(format!(
                "{}: incomplete ({done} of {main} trials finished)",
                m.participant
            ));
        }
        let positions = blocks(&m.sequence, study.grouping);
        for t in &m.trials {
            if t.status != TrialStatus::Finished || t.practice {
                continue;
            }
            let path = dir.join(&t.file);
            if let Some(want) = &t.sha256 {
                match sha256_file(&path) {
                    Ok(h) if &h == want => {}
                    Ok(_) => notes.push(format!(
                        "{}: changed since it was recorded (SHA-256 differs)",
                        path.display()
                    )),
                    Err(e) => return Err(io(&path)(e)),
                }
            }
            let repetition = m
                .sequence
                .iter()
                .find(|p| p.index == t.index)
                .map_or(0, |p| p.repetition);
            let block = m.sequence.iter().position(|p| p.index == t.index).map_or(
                BlockPosition {
                    block: 0,
                    in_block: 0,
                },
                |i| positions[i],
            );
            jobs.push(Job {
                participant: m.participant.clone(),
                condition: t.condition.clone(),
                trial: t.index,
                repetition,
                path,
                seed: t.seed,
                ended_by: t.ended_by.clone().unwrap_or_default(),
                block,
                started_unix_s: Some(t.started_unix_s),
                ended_unix_s: t.ended_unix_s,
            });
        }
    }
    let measured = measure(&jobs, variant, threads);
    let mut trials = Vec::new();
    for (j, r) in jobs.into_iter().zip(measured) {
        trials.push(TrialRow {
            participant: j.participant,
            condition: j.condition,
            trial: j.trial,
            repetition: j.repetition,
            file: j.path.display().to_string(),
            seed: j.seed,
            ended_by: j.ended_by,
            block: j.block,
            started_unix_s: j.started_unix_s,
            ended_unix_s: j.ended_unix_s,
            metrics: r?,
        });
    }

    let conditions: Vec<String> = study.conditions.iter().map(|c| c.name.clone()).collect();
    let mut cells = Vec::new();
    for p in &participants {
        for c in &conditions {
            let rows: Vec<&TrialRow> = trials
                .iter()
                .filter(|t| &t.participant == p && &t.condition == c)
                .collect();
            if rows.is_empty() {
                continue;
            }
            let stats = METRICS
                .iter()
                .map(|m| {
                    Stats::of(
                        &rows
                            .iter()
                            .filter_map(|t| (m.value)(&t.metrics))
                            .collect::<Vec<_>>(),
                    )
                })
                .collect();
            cells.push(Cell {
                participant: p.clone(),
                condition: c.clone(),
                trials: rows.len(),
                goals: rows.iter().filter(|t| t.metrics.goal_reached).count(),
                stats,
            });
        }
    }
    let by_condition = conditions
        .iter()
        .map(|c| {
            let stats = (0..METRICS.len())
                .map(|k| {
                    Stats::of(
                        &cells
                            .iter()
                            .filter(|cell| &cell.condition == c)
                            .filter_map(|cell| cell.stats[k].mean)
                            .collect::<Vec<_>>(),
                    )
                })
                .collect();
            (c.clone(), stats)
        })
        .collect();
    Ok(Report {
        study: study.id.clone(),
        variant: variant.map(|v| v.file.clone()),
        conditions,
        participants,
        trials,
        cells,
        by_condition,
        notes,
    })
}

fn measure(
    jobs: &[Job],
    variant: Option<&ConfigOverride>,
    threads: usize,
) -> Vec<Result<TrialSummary, ReportError>> {
    let one = |j: &Job| -> Result<TrialSummary, ReportError> {
        match variant {
            None => recorded_metrics(&j.path),
            Some(over) => {
                let opts = ReplayOptions {
                    config_override: Some(over.clone()),
                    out: None,
                };
                tandem_replay::replay_file(&j.path, &opts)
                    .map(|r| r.replayed_metrics)
                    .map_err(|e| ReportError::Recording(e.to_string()))
            }
        }
    };
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: std::sync::Mutex<Vec<Option<Result<TrialSummary, ReportError>>>> =
        std::sync::Mutex::new((0..jobs.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..threads.clamp(1, jobs.len().max(1)) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                    let Some(j) = jobs.get(i) else { break };
                    let r = one(j);
                    results.lock().unwrap_or_else(PoisonError::into_inner)[i] = Some(r);
                }
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_else(PoisonError::into_inner)
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err(ReportError::Recording("a worker failed".into()))))
        .collect()
}

fn md_num(v: Option<f64>) -> String {
    v.map_or("–".to_string(), |x| format!("{x:.3}"))
}

/// The fixed columns of a `trials.csv` row (the metrics follow).
#[derive(Serialize)]
struct TrialCsvRow<'a> {
    participant: &'a str,
    condition: &'a str,
    trial: u32,
    repetition: u32,
    file: &'a str,
    seed: u64,
    ended_by: &'a str,
    goal_reached: bool,
}

/// The fixed columns of a `summary.csv` row (mean and sd of each metric follow).
#[derive(Serialize)]
struct CellCsvRow<'a> {
    participant: &'a str,
    condition: &'a str,
    trials: usize,
    goals: usize,
}

/// A metric's unit in parentheses, with a leading space ("" if it has none).
fn unit_suffix(m: &Metric) -> String {
    if m.unit.is_empty() {
        String::new()
    } else {
        format!(" ({})", m.unit)
    }
}

/// A Markdown table header: the first column, then one per metric.
fn md_header(first: &str) -> String {
    let mut s = format!("| {first} |");
    for m in &METRICS {
        s.push_str(&format!(" {}{} |", m.label, unit_suffix(m)));
    }
    s.push_str("\n|---|");
    s.push_str(&"---:|".repeat(METRICS.len()));
    s.push('\n');
    s
}

impl Report {
    /// `trials.csv`: one row per trial (metrics as shortest round-trip numbers, empty if
    /// undefined).
    pub fn trials_csv(&self) -> Result<String, ReportError> {
        let fixed = [
            "participant",
            "condition",
            "trial",
            "repetition",
            "file",
            "seed",
            "ended_by",
            "goal_reached",
        ];
        let mut table = CsvTable::new(fixed.into_iter().chain(METRICS.iter().map(|m| m.key)))?;
        for t in &self.trials {
            let row = TrialCsvRow {
                participant: &t.participant,
                condition: &t.condition,
                trial: t.trial,
                repetition: t.repetition,
                file: &t.file,
                seed: t.seed,
                ended_by: &t.ended_by,
                goal_reached: t.metrics.goal_reached,
            };
            let metrics: Vec<Option<Num>> = METRICS
                .iter()
                .map(|m| (m.value)(&t.metrics).map(Num))
                .collect();
            table.row(&(row, metrics))?;
        }
        Ok(table.finish()?)
    }

    /// `summary.csv`: one row per participant × condition, mean and sd of each metric.
    pub fn summary_csv(&self) -> Result<String, ReportError> {
        let mut header: Vec<String> = ["participant", "condition", "trials", "goals"]
            .map(String::from)
            .to_vec();
        for m in &METRICS {
            header.push(format!("{}_mean", m.key));
            header.push(format!("{}_sd", m.key));
        }
        let mut table = CsvTable::new(header)?;
        for c in &self.cells {
            let row = CellCsvRow {
                participant: &c.participant,
                condition: &c.condition,
                trials: c.trials,
                goals: c.goals,
            };
            let stats: Vec<(Option<Num>, Option<Num>)> = c
                .stats
                .iter()
                .map(|st| (st.mean.map(Num), st.sd.map(Num)))
                .collect();
            table.row(&(row, stats))?;
        }
        Ok(table.finish()?)
    }

    /// `report.md`.
    pub fn markdown(&self) -> String {
        let mut s = format!("# Study `{}`\n\n", self.study);
        match &self.variant {
            Some(v) => s.push_str(&format!(
                "Metrics of the recordings **replayed with `{v}`**.\n\n"
            )),
            None => s.push_str("Metrics as recorded.\n\n"),
        }
        s.push_str(&format!(
            "{} participants, conditions: {}. Practice trials are excluded. Time to goal is \
             averaged over the trials that reached it; sd is the sample standard deviation.\n\n",
            self.participants.len(),
            self.conditions.join(", ")
        ));
        for n in &self.notes {
            s.push_str(&format!("- **note**: {n}\n"));
        }
        if !self.notes.is_empty() {
            s.push('\n');
        }
        s.push_str("## By condition (mean ± sd over participants)\n\n");
        s.push_str(&md_header("Condition"));
        for (c, stats) in &self.by_condition {
            s.push_str(&format!("| {c} |"));
            for st in stats {
                let sd = st.sd.map_or(String::new(), |x| format!(" ± {x:.3}"));
                s.push_str(&format!(" {}{sd} |", md_num(st.mean)));
            }
            s.push('\n');
        }
        s.push_str("\n## Participant × condition (mean over trials)\n\n");
        s.push_str(&md_header("Participant / condition (trials, goals)"));
        for c in &self.cells {
            s.push_str(&format!(
                "| {} / {} ({}, {}) |",
                c.participant, c.condition, c.trials, c.goals
            ));
            for st in &c.stats {
                s.push_str(&format!(" {} |", md_num(st.mean)));
            }
            s.push('\n');
        }
        s.push_str("\n## Trials\n\n");
        s.push_str(&md_header("Participant / trial / condition (ended by)"));
        for t in &self.trials {
            s.push_str(&format!(
                "| {} / {:02} / {} ({}) |",
                t.participant, t.trial, t.condition, t.ended_by
            ));
            for m in &METRICS {
                s.push_str(&format!(" {} |", md_num((m.value)(&t.metrics))));
            }
            s.push('\n');
        }
        s.push_str("\n## Plots\n\n");
        for m in &METRICS {
            s.push_str(&format!("![{}]({}.svg)\n", m.label, m.key));
        }
        s
    }

    /// The chart of metric `k` (index into [`METRICS`]): one bar per condition (mean over
    /// participants) with ± sd whiskers, one dot per participant mean.
    pub fn chart(&self, k: usize) -> BarChart {
        let m = &METRICS[k];
        let bars = self
            .by_condition
            .iter()
            .enumerate()
            .map(|(i, (c, stats))| Bar {
                group: i,
                series: 0,
                mean: stats[k].mean,
                sd: stats[k].sd,
                points: self
                    .participants
                    .iter()
                    .filter_map(|p| {
                        let cell = self
                            .cells
                            .iter()
                            .find(|cell| &cell.participant == p && &cell.condition == c)?;
                        cell.stats[k].mean
                    })
                    .collect(),
            })
            .collect();
        BarChart {
            title: format!(
                "{}{} by condition — {}",
                m.label,
                unit_suffix(m),
                self.study
            ),
            x_label: "condition".into(),
            y_label: format!("{}{}", m.label, unit_suffix(m)),
            scale: YScale::Linear,
            groups: self.by_condition.iter().map(|(c, _)| c.clone()).collect(),
            series: vec!["mean over participants ± sd".into()],
            bars,
            points_label: Some("participant means".into()),
            size: (640, 400),
        }
    }

    /// The SVG plot of metric `k` (see [`Report::chart`]).
    pub fn svg(&self, k: usize) -> Result<String, ReportError> {
        Ok(self.chart(k).to_svg()?)
    }

    /// Writes `trials.csv`, `trial_results.csv` (UXF's convention, [`crate::trial_results`]),
    /// `summary.csv`, `report.md`, `report.json` and one
    /// `<metric>.svg` per metric into `out`; returns the files written. Nothing is written
    /// when any of them fails to render.
    pub fn write(&self, out: &Path) -> Result<Vec<PathBuf>, ReportError> {
        std::fs::create_dir_all(out).map_err(io(out))?;
        let json_path = out.join("report.json");
        let json = serde_json::to_string_pretty(self).map_err(|source| ReportError::Json {
            path: json_path.display().to_string(),
            source,
        })? + "\n";
        let mut files: Vec<(PathBuf, String)> = vec![
            (out.join("trials.csv"), self.trials_csv()?),
            (out.join("trial_results.csv"), self.trial_results_csv()?),
            (out.join("summary.csv"), self.summary_csv()?),
            (out.join("report.md"), self.markdown()),
            (json_path, json),
        ];
        for (k, m) in METRICS.iter().enumerate() {
            files.push((out.join(format!("{}.svg", m.key)), self.svg(k)?));
        }
        for (p, text) in &files {
            manifest::write_atomic(p, text.as_bytes()).map_err(io(p))?;
        }
        Ok(files.into_iter().map(|(p, _)| p).collect())
    }
}
