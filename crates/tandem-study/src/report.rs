//! The study report: per-trial metrics gathered from the recordings (or from replays with a
//! configuration variant), tables per participant × condition as CSV and Markdown, and one
//! SVG plot per metric by condition.

use crate::manifest::{self, Manifest, TrialStatus};
use crate::study::Study;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::PoisonError;
use tandem_recording::session::SessionReader;
use tandem_replay::ReplayOptions;
use tandem_session::TickOutput;
use tandem_session::channel::TickDecoder;
use tandem_session::trial::{SummaryBuilder, TrialSummary};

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
    /// Metrics (recorded, or replayed with the variant).
    pub metrics: TrialSummary,
}

/// Mean and standard deviation of the defined values of a metric.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Stat {
    /// Values defined.
    pub n: usize,
    /// Mean (None if n = 0).
    pub mean: Option<f64>,
    /// Sample standard deviation (None if n < 2).
    pub sd: Option<f64>,
}

impl Stat {
    /// Statistics of `values`.
    pub fn of(values: &[f64]) -> Stat {
        let n = values.len();
        if n == 0 {
            return Stat::default();
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let sd = (n > 1).then(|| {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        });
        Stat {
            n,
            mean: Some(mean),
            sd,
        }
    }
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
    pub stats: Vec<Stat>,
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
    pub by_condition: Vec<(String, Vec<Stat>)>,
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
}

/// Builds the report: every finished, non-practice trial of every participant under
/// `root/<study>/`; with `variant` (a configuration override, TOML text, and its name) every
/// recording is replayed with it on `threads` workers and the replayed metrics are used.
pub fn build(
    study: &Study,
    root: &Path,
    variant: Option<(&str, &str)>,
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
            jobs.push(Job {
                participant: m.participant.clone(),
                condition: t.condition.clone(),
                trial: t.index,
                repetition,
                path,
                seed: t.seed,
                ended_by: t.ended_by.clone().unwrap_or_default(),
            });
        }
    }
    let measured = measure(&jobs, variant.map(|v| v.0), threads);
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
                    Stat::of(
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
                    Stat::of(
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
        variant: variant.map(|v| v.1.to_string()),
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
    variant: Option<&str>,
    threads: usize,
) -> Vec<Result<TrialSummary, ReportError>> {
    let one = |j: &Job| -> Result<TrialSummary, ReportError> {
        match variant {
            None => recorded_metrics(&j.path),
            Some(text) => {
                let opts = ReplayOptions {
                    config_override: Some(text.to_string()),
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

/// A number as CSV: shortest round-trip representation, empty if undefined.
fn num(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x}"))
}

fn md_num(v: Option<f64>) -> String {
    v.map_or("–".to_string(), |x| format!("{x:.3}"))
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

impl Report {
    /// `trials.csv`: one row per trial.
    pub fn trials_csv(&self) -> String {
        let mut s =
            String::from("participant,condition,trial,repetition,file,seed,ended_by,goal_reached");
        for m in &METRICS {
            let _ = write!(s, ",{}", m.key);
        }
        s.push('\n');
        for t in &self.trials {
            let _ = write!(
                s,
                "{},{},{},{},{},{},{},{}",
                csv_field(&t.participant),
                csv_field(&t.condition),
                t.trial,
                t.repetition,
                csv_field(&t.file),
                t.seed,
                csv_field(&t.ended_by),
                t.metrics.goal_reached
            );
            for m in &METRICS {
                let _ = write!(s, ",{}", num((m.value)(&t.metrics)));
            }
            s.push('\n');
        }
        s
    }

    /// `summary.csv`: one row per participant × condition, mean and sd of each metric.
    pub fn summary_csv(&self) -> String {
        let mut s = String::from("participant,condition,trials,goals");
        for m in &METRICS {
            let _ = write!(s, ",{k}_mean,{k}_sd", k = m.key);
        }
        s.push('\n');
        for c in &self.cells {
            let _ = write!(
                s,
                "{},{},{},{}",
                csv_field(&c.participant),
                csv_field(&c.condition),
                c.trials,
                c.goals
            );
            for st in &c.stats {
                let _ = write!(s, ",{},{}", num(st.mean), num(st.sd));
            }
            s.push('\n');
        }
        s
    }

    /// `report.md`.
    pub fn markdown(&self) -> String {
        let mut s = format!("# Study `{}`\n\n", self.study);
        match &self.variant {
            Some(v) => {
                let _ = writeln!(s, "Metrics of the recordings **replayed with `{v}`**.\n");
            }
            None => s.push_str("Metrics as recorded.\n\n"),
        }
        let _ = writeln!(
            s,
            "{} participants, conditions: {}. Practice trials are excluded. Time to goal is \
             averaged over the trials that reached it; sd is the sample standard deviation.\n",
            self.participants.len(),
            self.conditions.join(", ")
        );
        for n in &self.notes {
            let _ = writeln!(s, "- **note**: {n}");
        }
        if !self.notes.is_empty() {
            s.push('\n');
        }
        let header = |s: &mut String, first: &str| {
            let _ = write!(s, "| {first} |");
            for m in &METRICS {
                let unit = if m.unit.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", m.unit)
                };
                let _ = write!(s, " {}{unit} |", m.label);
            }
            s.push('\n');
            s.push_str("|---|");
            for _ in &METRICS {
                s.push_str("---:|");
            }
            s.push('\n');
        };
        s.push_str("## By condition (mean ± sd over participants)\n\n");
        header(&mut s, "Condition");
        for (c, stats) in &self.by_condition {
            let _ = write!(s, "| {c} |");
            for st in stats {
                let sd = st.sd.map_or(String::new(), |x| format!(" ± {x:.3}"));
                let _ = write!(s, " {}{sd} |", md_num(st.mean));
            }
            s.push('\n');
        }
        s.push_str("\n## Participant × condition (mean over trials)\n\n");
        header(&mut s, "Participant / condition (trials, goals)");
        for c in &self.cells {
            let _ = write!(
                s,
                "| {} / {} ({}, {}) |",
                c.participant, c.condition, c.trials, c.goals
            );
            for st in &c.stats {
                let _ = write!(s, " {} |", md_num(st.mean));
            }
            s.push('\n');
        }
        s.push_str("\n## Trials\n\n");
        header(&mut s, "Participant / trial / condition (ended by)");
        for t in &self.trials {
            let _ = write!(
                s,
                "| {} / {:02} / {} ({}) |",
                t.participant, t.trial, t.condition, t.ended_by
            );
            for m in &METRICS {
                let _ = write!(s, " {} |", md_num((m.value)(&t.metrics)));
            }
            s.push('\n');
        }
        s.push_str("\n## Plots\n\n");
        for m in &METRICS {
            let _ = writeln!(s, "![{}]({}.svg)", m.label, m.key);
        }
        s
    }

    /// The SVG plot of metric `k` (index into [`METRICS`]): one bar per condition (mean over
    /// participants), ± sd whiskers, one dot per participant mean.
    pub fn svg(&self, k: usize) -> String {
        let m = &METRICS[k];
        let (w, h) = (640.0f64, 400.0f64);
        let (left, right, top, bottom) = (70.0, 20.0, 40.0, 60.0);
        let pw = w - left - right;
        let ph = h - top - bottom;
        let mut vmax = 0.0f64;
        for (_, stats) in &self.by_condition {
            let st = stats[k];
            vmax = vmax.max(st.mean.unwrap_or(0.0) + st.sd.unwrap_or(0.0));
        }
        for c in &self.cells {
            vmax = vmax.max(c.stats[k].mean.unwrap_or(0.0));
        }
        let step = nice_step(if vmax > 0.0 { vmax } else { 1.0 } / 5.0);
        let top_v = (vmax / step).ceil().max(1.0) * step;
        let y = |v: f64| top + ph - (v / top_v) * ph;
        let unit = if m.unit.is_empty() {
            String::new()
        } else {
            format!(" ({})", m.unit)
        };
        let mut s = String::new();
        let _ = writeln!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"12\">"
        );
        let _ = writeln!(s, "<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>");
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">{}{} by condition — {}</text>",
            w / 2.0,
            xml(m.label),
            xml(&unit),
            xml(&self.study)
        );
        // Axis and grid.
        let mut v = 0.0;
        while v <= top_v + step * 1e-9 {
            let yy = y(v);
            let _ = writeln!(
                s,
                "<line x1=\"{left}\" y1=\"{yy:.2}\" x2=\"{:.2}\" y2=\"{yy:.2}\" stroke=\"#ddd\"/>",
                left + pw
            );
            let _ = writeln!(
                s,
                "<text x=\"{:.2}\" y=\"{:.2}\" text-anchor=\"end\">{}</text>",
                left - 6.0,
                yy + 4.0,
                fmt_tick(v, step)
            );
            v += step;
        }
        let _ = writeln!(
            s,
            "<line x1=\"{left}\" y1=\"{top}\" x2=\"{left}\" y2=\"{:.2}\" stroke=\"black\"/>",
            top + ph
        );
        let _ = writeln!(
            s,
            "<line x1=\"{left}\" y1=\"{:.2}\" x2=\"{:.2}\" y2=\"{:.2}\" stroke=\"black\"/>",
            top + ph,
            left + pw,
            top + ph
        );
        let n = self.by_condition.len().max(1) as f64;
        let slot = pw / n;
        let colours = [
            "#4e79a7", "#f28e2b", "#59a14f", "#e15759", "#76b7b2", "#edc948", "#b07aa1", "#9c755f",
        ];
        let np = self.participants.len().max(1) as f64;
        for (i, (c, stats)) in self.by_condition.iter().enumerate() {
            let cx = left + slot * (i as f64 + 0.5);
            let bw = slot * 0.5;
            let st = stats[k];
            if let Some(mean) = st.mean {
                let _ = writeln!(
                    s,
                    "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"{bw:.2}\" height=\"{:.2}\" fill=\"{}\" fill-opacity=\"0.6\"><title>{}: mean {mean}</title></rect>",
                    cx - bw / 2.0,
                    y(mean),
                    (top + ph - y(mean)).max(0.0),
                    colours[i % colours.len()],
                    xml(c)
                );
                if let Some(sd) = st.sd {
                    let (y0, y1) = (y((mean - sd).max(0.0)), y(mean + sd));
                    let _ = writeln!(
                        s,
                        "<path d=\"M{cx:.2} {y0:.2} V{y1:.2} M{:.2} {y0:.2} H{:.2} M{:.2} {y1:.2} H{:.2}\" stroke=\"black\" fill=\"none\"/>",
                        cx - 6.0,
                        cx + 6.0,
                        cx - 6.0,
                        cx + 6.0
                    );
                }
            }
            if st.mean.is_none() {
                let _ = writeln!(
                    s,
                    "<text x=\"{cx:.2}\" y=\"{:.2}\" text-anchor=\"middle\" fill=\"#888\">no data</text>",
                    top + ph - 6.0
                );
            }
            for (pi, p) in self.participants.iter().enumerate() {
                let Some(cell) = self
                    .cells
                    .iter()
                    .find(|cell| &cell.participant == p && &cell.condition == c)
                else {
                    continue;
                };
                let Some(v) = cell.stats[k].mean else {
                    continue;
                };
                let dx = (pi as f64 + 0.5) / np * bw * 0.8 - bw * 0.4;
                let _ = writeln!(
                    s,
                    "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"3.5\" fill=\"black\" fill-opacity=\"0.75\"><title>{}: {v}</title></circle>",
                    cx + dx,
                    y(v),
                    xml(p)
                );
            }
            let _ = writeln!(
                s,
                "<text x=\"{cx:.2}\" y=\"{:.2}\" text-anchor=\"middle\">{}</text>",
                top + ph + 18.0,
                xml(c)
            );
        }
        let _ = writeln!(
            s,
            "<text x=\"{:.2}\" y=\"{:.2}\" text-anchor=\"middle\" fill=\"#555\">bars: mean over participants ± sd; dots: participant means</text>",
            w / 2.0,
            h - 14.0
        );
        s.push_str("</svg>\n");
        s
    }

    /// Writes `trials.csv`, `summary.csv`, `report.md`, `report.json` and one
    /// `<metric>.svg` per metric into `out`; returns the files written.
    pub fn write(&self, out: &Path) -> Result<Vec<PathBuf>, ReportError> {
        std::fs::create_dir_all(out).map_err(io(out))?;
        let mut files: Vec<(PathBuf, String)> = vec![
            (out.join("trials.csv"), self.trials_csv()),
            (out.join("summary.csv"), self.summary_csv()),
            (out.join("report.md"), self.markdown()),
            (
                out.join("report.json"),
                serde_json::to_string_pretty(self).map_err(|source| ReportError::Json {
                    path: out.join("report.json").display().to_string(),
                    source,
                })? + "\n",
            ),
        ];
        for (k, m) in METRICS.iter().enumerate() {
            files.push((out.join(format!("{}.svg", m.key)), self.svg(k)));
        }
        for (p, text) in &files {
            manifest::write_atomic(p, text.as_bytes()).map_err(io(p))?;
        }
        Ok(files.into_iter().map(|(p, _)| p).collect())
    }
}

fn nice_step(raw: f64) -> f64 {
    let e = raw.log10().floor();
    let base = 10f64.powf(e);
    let f = raw / base;
    let m = if f <= 1.0 {
        1.0
    } else if f <= 2.0 {
        2.0
    } else if f <= 5.0 {
        5.0
    } else {
        10.0
    };
    m * base
}

fn fmt_tick(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    format!("{v:.decimals$}")
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
