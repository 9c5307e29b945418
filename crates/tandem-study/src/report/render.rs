//! The report's files: CSV tables, `report.md`, `report.json` and one SVG per metric.
//!
//! Numbers: counts as integers; a trial's metrics with 12 significant digits (the recorded
//! value without float noise: `5.161`, not `5.1610000000000005`); statistics with 6 in CSV
//! and 4 in Markdown; p-values with 3 decimals (`< 0.001` below).

use super::{
    Cell, Comparison, ConditionSummary, METRICS, Metric, Report, ReportError, TrialRow, io,
};
use crate::manifest::TrialEnd;
use serde::Serialize;
use std::path::{Path, PathBuf};
use tandem_report::{
    CsvTable, GroupMean, Interval, MeanCi, PairedChart, Sig, Subject, YAxis, p_value, sig,
    sig_fixed,
};

/// Significant digits of a trial's metric in CSV.
const TRIAL_DIGITS: usize = 12;
/// Significant digits of a statistic in Markdown.
const MD_DIGITS: usize = 4;

/// A statistic in CSV (6 significant digits).
type Stat = Sig<6>;

fn stat(v: Option<f64>) -> Option<Stat> {
    v.map(Sig)
}

/// A Markdown number: 4 significant digits, `–` when undefined.
fn md(v: Option<f64>) -> String {
    v.map_or("–".to_string(), |x| sig_fixed(x, MD_DIGITS))
}

/// A value of `m` in Markdown: for a count, no trailing zeros (a trial's `3`, a mean's `42.5`).
fn md_of(m: &Metric, v: Option<f64>) -> String {
    match v {
        Some(x) if m.count => sig(
            x,
            MD_DIGITS.max(if x.fract() == 0.0 { TRIAL_DIGITS } else { 0 }),
        ),
        _ => md(v),
    }
}

fn md_interval(ci: Option<Interval>) -> String {
    ci.map_or(String::new(), |c| {
        format!(" [{}, {}]", md(Some(c.low)), md(Some(c.high)))
    })
}

/// A metric's unit in parentheses, with a leading space ("" if it has none).
fn unit_suffix(m: &Metric) -> String {
    if m.unit.is_empty() {
        String::new()
    } else {
        format!(" ({})", m.unit)
    }
}

/// A Markdown table's header and separator: `first` columns (left), then `rest` (right).
fn md_table(first: &[&str], rest: &[String]) -> String {
    let mut s = String::from("|");
    for c in first {
        s.push_str(&format!(" {c} |"));
    }
    for c in rest {
        s.push_str(&format!(" {c} |"));
    }
    s.push_str("\n|");
    s.push_str(&"---|".repeat(first.len()));
    s.push_str(&"---:|".repeat(rest.len()));
    s.push('\n');
    s
}

fn metric_headers() -> Vec<String> {
    METRICS
        .iter()
        .map(|m| format!("{}{}", m.label, unit_suffix(m)))
        .collect()
}

/// The fixed columns of a `trials.csv` row (the metrics follow).
#[derive(Serialize)]
struct TrialCsvRow<'a> {
    participant: &'a str,
    device: &'a str,
    condition: &'a str,
    trial: u32,
    repetition: u32,
    status: &'a str,
    file: &'a str,
    seed: u64,
    ended_by: Option<&'a TrialEnd>,
    goal_reached: bool,
}

/// The fixed columns of a `summary.csv` row (mean, median and sd of each metric follow).
#[derive(Serialize)]
struct CellCsvRow<'a> {
    participant: &'a str,
    device: &'a str,
    condition: &'a str,
    trials: usize,
    goals: usize,
}

/// One `conditions.csv` row.
#[derive(Serialize)]
struct ConditionCsvRow<'a> {
    device: &'a str,
    condition: &'a str,
    metric: &'a str,
    participants: usize,
    n: usize,
    mean: Option<Stat>,
    sd: Option<Stat>,
    ci95_low: Option<Stat>,
    ci95_high: Option<Stat>,
    median: Option<Stat>,
}

/// One `comparisons.csv` row.
#[derive(Serialize)]
struct ComparisonCsvRow<'a> {
    device: &'a str,
    metric: &'a str,
    condition_a: &'a str,
    condition_b: &'a str,
    n: usize,
    mean_diff: Option<Stat>,
    sd_diff: Option<Stat>,
    ci95_low: Option<Stat>,
    ci95_high: Option<Stat>,
    t: Option<Stat>,
    df: Option<usize>,
    p: Option<Stat>,
    d_z: Option<Stat>,
    d_z_ci95_low: Option<Stat>,
    d_z_ci95_high: Option<Stat>,
    wilcoxon_w_plus: Option<Stat>,
    wilcoxon_p: Option<Stat>,
    wilcoxon_exact: Option<bool>,
}

impl<'a> ComparisonCsvRow<'a> {
    fn of(c: &'a Comparison) -> Self {
        let p = c.paired.as_ref();
        let w = p.and_then(|p| p.wilcoxon);
        ComparisonCsvRow {
            device: &c.device,
            metric: METRICS[c.metric].key,
            condition_a: &c.a,
            condition_b: &c.b,
            n: c.participants.len(),
            mean_diff: stat(p.map(|p| p.mean_diff)),
            sd_diff: stat(p.and_then(|p| p.sd_diff)),
            ci95_low: stat(p.and_then(|p| p.ci95).map(|c| c.low)),
            ci95_high: stat(p.and_then(|p| p.ci95).map(|c| c.high)),
            t: stat(p.and_then(|p| p.t)),
            df: p.map(|p| p.df),
            p: stat(p.and_then(|p| p.p)),
            d_z: stat(p.and_then(|p| p.d_z)),
            d_z_ci95_low: stat(p.and_then(|p| p.d_z_ci95).map(|c| c.low)),
            d_z_ci95_high: stat(p.and_then(|p| p.d_z_ci95).map(|c| c.high)),
            wilcoxon_w_plus: stat(w.map(|w| w.w_plus)),
            wilcoxon_p: stat(w.map(|w| w.p)),
            wilcoxon_exact: w.map(|w| w.exact),
        }
    }
}

/// One `excluded.csv` row.
#[derive(Serialize)]
struct ExcludedCsvRow<'a> {
    participant: &'a str,
    trial: u32,
    condition: &'a str,
    practice: bool,
    status: &'a str,
    reason: &'a str,
    detail: &'a str,
    file: &'a str,
}

/// The header a serde row writes for itself.
fn header<T: Serialize>(row: &T) -> Result<Vec<String>, ReportError> {
    Ok(tandem_report::header_of(row)?
        .split(',')
        .map(str::to_string)
        .collect())
}

impl Report {
    /// A trial's metrics as CSV cells (12 significant digits; empty if undefined).
    pub(crate) fn trial_metrics(t: &TrialRow) -> Vec<Option<Sig<TRIAL_DIGITS>>> {
        METRICS
            .iter()
            .map(|m| (m.value)(&t.metrics).map(Sig))
            .collect()
    }

    /// `trials.csv`: one row per included trial.
    pub fn trials_csv(&self) -> Result<String, ReportError> {
        let fixed = [
            "participant",
            "device",
            "condition",
            "trial",
            "repetition",
            "status",
            "file",
            "seed",
            "ended_by",
            "goal_reached",
        ];
        let mut table = CsvTable::new(fixed.into_iter().chain(METRICS.iter().map(|m| m.key)))?;
        for t in &self.trials {
            let row = TrialCsvRow {
                participant: &t.participant,
                device: &t.device,
                condition: &t.condition,
                trial: t.trial,
                repetition: t.repetition,
                status: t.status.as_str(),
                file: &t.file,
                seed: t.seed,
                ended_by: t.ended_by.as_ref(),
                goal_reached: t.metrics.goal_reached,
            };
            table.row(&(row, Self::trial_metrics(t)))?;
        }
        Ok(table.finish()?)
    }

    /// `summary.csv`: one row per participant × condition, mean, median and sd of each metric
    /// over the participant's trials.
    pub fn summary_csv(&self) -> Result<String, ReportError> {
        let mut cols: Vec<String> = ["participant", "device", "condition", "trials", "goals"]
            .map(String::from)
            .to_vec();
        for m in &METRICS {
            for s in ["mean", "median", "sd"] {
                cols.push(format!("{}_{s}", m.key));
            }
        }
        let mut table = CsvTable::new(cols)?;
        for c in &self.cells {
            let row = CellCsvRow {
                participant: &c.participant,
                device: &c.device,
                condition: &c.condition,
                trials: c.trials,
                goals: c.goals,
            };
            let stats: Vec<[Option<Stat>; 3]> = c
                .stats
                .iter()
                .map(|st| [stat(st.mean), stat(st.median), stat(st.sd)])
                .collect();
            table.row(&(row, stats))?;
        }
        Ok(table.finish()?)
    }

    /// `conditions.csv`: per device, condition and metric, statistics over the participants'
    /// means (long format).
    pub fn conditions_csv(&self) -> Result<String, ReportError> {
        let mut rows = Vec::new();
        for s in &self.by_condition {
            for (m, st) in METRICS.iter().zip(&s.stats) {
                rows.push(ConditionCsvRow {
                    device: &s.device,
                    condition: &s.condition,
                    metric: m.key,
                    participants: s.participants,
                    n: st.n,
                    mean: stat(st.mean),
                    sd: stat(st.sd),
                    ci95_low: stat(st.ci95.map(|c| c.low)),
                    ci95_high: stat(st.ci95.map(|c| c.high)),
                    median: stat(st.median),
                });
            }
        }
        csv_of(&rows, &ConditionCsvRow::empty())
    }

    /// `comparisons.csv`: the paired comparisons.
    pub fn comparisons_csv(&self) -> Result<String, ReportError> {
        let rows: Vec<ComparisonCsvRow> =
            self.comparisons.iter().map(ComparisonCsvRow::of).collect();
        let empty = Comparison {
            device: String::new(),
            metric: 0,
            a: String::new(),
            b: String::new(),
            participants: Vec::new(),
            paired: None,
        };
        csv_of(&rows, &ComparisonCsvRow::of(&empty))
    }

    /// `excluded.csv`: the recordings left out, and why.
    pub fn excluded_csv(&self) -> Result<String, ReportError> {
        let rows: Vec<ExcludedCsvRow> = self
            .excluded
            .iter()
            .map(|e| ExcludedCsvRow {
                participant: &e.participant,
                trial: e.trial,
                condition: &e.condition,
                practice: e.practice,
                status: e.status.as_str(),
                reason: e.reason,
                detail: &e.detail,
                file: &e.file,
            })
            .collect();
        let empty = ExcludedCsvRow {
            participant: "",
            trial: 0,
            condition: "",
            practice: false,
            status: "",
            reason: "",
            detail: "",
            file: "",
        };
        csv_of(&rows, &empty)
    }
}

impl ConditionCsvRow<'_> {
    fn empty() -> Self {
        ConditionCsvRow {
            device: "",
            condition: "",
            metric: "",
            participants: 0,
            n: 0,
            mean: None,
            sd: None,
            ci95_low: None,
            ci95_high: None,
            median: None,
        }
    }
}

/// A table of serde rows under the header of `example`'s type.
fn csv_of<T: Serialize>(rows: &[T], example: &T) -> Result<String, ReportError> {
    let mut table = CsvTable::new(header(example)?)?;
    for r in rows {
        table.row(r)?;
    }
    Ok(table.finish()?)
}

impl Report {
    /// The first lines of `report.md` (and of `tandem study report`'s output): what was
    /// counted, from which participants and devices, and what was excluded.
    pub fn headline(&self) -> String {
        let with = self.participants_with_trials();
        let devices = if self.devices.is_empty() {
            String::new()
        } else {
            format!(" (device: {})", self.devices.join(", "))
        };
        let count = |r: &str| self.excluded.iter().filter(|e| e.reason == r).count();
        let participants = if with == 1 {
            "participant"
        } else {
            "participants"
        };
        format!(
            "{} trials of {with} {participants}{devices}; excluded recordings: practice {}, \
             redone {}, partial {}, device failure {}",
            self.trials.len(),
            count("practice"),
            count("redo"),
            count("partial"),
            count("device-failure"),
        )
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
            "{}. Conditions: {}.\n\n",
            self.headline(),
            self.conditions.join(", ")
        ));
        s.push_str(METHOD);
        for n in &self.notes {
            s.push_str(&format!("- **note**: {n}\n"));
        }
        if !self.notes.is_empty() {
            s.push('\n');
        }
        self.md_participants(&mut s);
        self.md_cells(&mut s);
        self.md_conditions(&mut s);
        self.md_comparisons(&mut s);
        self.md_excluded(&mut s);
        self.md_trials(&mut s);
        s.push_str("\n## Plots\n\n");
        for m in &METRICS {
            s.push_str(&format!("![{}]({}.svg)\n", m.label, m.key));
        }
        s
    }

    /// The sections of `report.md` that `tandem study report` prints: by condition and the
    /// paired comparisons.
    pub fn terminal_summary(&self) -> String {
        let md = self.markdown();
        let section = |title: &str| {
            md.find(title).map_or(String::new(), |i| {
                let rest = &md[i..];
                let end = rest[3..].find("\n## ").map_or(rest.len(), |e| e + 4);
                rest[..end].to_string()
            })
        };
        section("## By condition") + &section("## Paired comparisons")
    }

    fn md_participants(&self, s: &mut String) {
        s.push_str("## Participants\n\n");
        let rest = [
            "included",
            "practice",
            "redone",
            "partial",
            "device failures",
        ]
        .map(String::from);
        s.push_str(&md_table(&["Participant", "Device"], &rest));
        for p in &self.participant_rows {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} |\n",
                p.participant,
                p.device,
                p.included,
                p.practice,
                p.redo,
                p.partial,
                p.device_failure
            ));
        }
    }

    fn md_cells(&self, s: &mut String) {
        s.push_str("\n## Participant × condition (mean over the participant's trials)\n\n");
        let mut rest = vec!["Trials".to_string(), "Goals".to_string()];
        rest.extend(metric_headers());
        s.push_str(&md_table(&["Participant", "Device", "Condition"], &rest));
        for c in &self.cells {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} |",
                c.participant, c.device, c.condition, c.trials, c.goals
            ));
            for (m, st) in METRICS.iter().zip(&c.stats) {
                s.push_str(&format!(" {} |", md_of(m, st.mean)));
            }
            s.push('\n');
        }
    }

    fn md_conditions(&self, s: &mut String) {
        s.push_str(
            "\n## By condition (over participants: mean ± sd [95 % CI], n = participants)\n",
        );
        for d in &self.devices {
            let mine: Vec<&ConditionSummary> = self
                .by_condition
                .iter()
                .filter(|c| &c.device == d)
                .collect();
            s.push_str(&format!("\n### Device `{d}`\n\n"));
            let rest: Vec<String> = mine
                .iter()
                .map(|c| format!("{} (n = {})", c.condition, c.participants))
                .collect();
            s.push_str(&md_table(&["Metric"], &rest));
            for (k, m) in METRICS.iter().enumerate() {
                s.push_str(&format!("| {}{} |", m.label, unit_suffix(m)));
                for c in &mine {
                    s.push_str(&format!(" {} |", md_mean_ci(&c.stats[k], c.participants)));
                }
                s.push('\n');
            }
        }
    }

    fn md_comparisons(&self, s: &mut String) {
        s.push_str(
            "\n## Paired comparisons (difference b − a over participants)\n\n\
             Mean difference with its 95 % t interval, paired t-test, Cohen's d_z with its \
             approximate 95 % interval, Wilcoxon signed-rank test (exact p).\n\n",
        );
        let rest = [
            "n",
            "Mean difference [95 % CI]",
            "t (df)",
            "p",
            "d_z [95 % CI ≈]",
            "Wilcoxon W+",
            "p (Wilcoxon)",
        ]
        .map(String::from);
        s.push_str(&md_table(&["Device", "Metric", "b − a"], &rest));
        for c in &self.comparisons {
            let m = &METRICS[c.metric];
            s.push_str(&format!(
                "| {} | {}{} | {} − {} |",
                c.device,
                m.label,
                unit_suffix(m),
                c.b,
                c.a
            ));
            s.push_str(&md_paired(c));
            s.push('\n');
        }
    }

    fn md_excluded(&self, s: &mut String) {
        s.push_str("\n## Excluded recordings\n\n");
        if self.excluded.is_empty() {
            s.push_str("None.\n");
            return;
        }
        s.push_str(&md_table(
            &[
                "Participant",
                "Trial",
                "Condition",
                "Reason",
                "Detail",
                "File",
            ],
            &[],
        ));
        for e in &self.excluded {
            s.push_str(&format!(
                "| {} | {:02} | {} | {} | {} | {} |\n",
                e.participant,
                e.trial,
                e.condition,
                e.reason,
                e.detail,
                Path::new(&e.file)
                    .file_name()
                    .map_or(String::new(), |f| f.to_string_lossy().into_owned())
            ));
        }
    }

    fn md_trials(&self, s: &mut String) {
        s.push_str("\n## Included trials\n\n");
        s.push_str(&md_table(
            &["Participant", "Trial", "Condition", "Ended by"],
            &metric_headers(),
        ));
        for t in &self.trials {
            s.push_str(&format!(
                "| {} | {:02} | {} | {} |",
                t.participant,
                t.trial,
                t.condition,
                t.ended_by
                    .as_ref()
                    .map_or(String::new(), ToString::to_string)
            ));
            for m in &METRICS {
                s.push_str(&format!(" {} |", md_of(m, (m.value)(&t.metrics))));
            }
            s.push('\n');
        }
    }
}

/// How the numbers are made, in `report.md`.
const METHOD: &str = "Each participant's value in a condition is the mean over their included \
trials (time to goal over the trials that reached it); conditions are summarised over \
participants (n = participants; sd is the sample standard deviation; 95 % intervals are \
Student's t with n − 1 degrees of freedom). Paired comparisons take the participants with a \
value in both conditions. d_z = mean difference / sd of the differences; its interval is the \
normal approximation d_z ± 1.96 · √(1/n + d_z²/(2n)), rough for small n. Practice trials, \
redone and partial recordings and recordings ended by a device failure are excluded and \
listed.\n\n";

/// `mean ± sd [lo, hi]`, with `(n = k)` when fewer participants than the condition's have a
/// value.
fn md_mean_ci(st: &MeanCi, participants: usize) -> String {
    let sd = st
        .sd
        .map_or(String::new(), |x| format!(" ± {}", md(Some(x))));
    let n = if st.n < participants {
        format!(" (n = {})", st.n)
    } else {
        String::new()
    };
    format!("{}{sd}{}{n}", md(st.mean), md_interval(st.ci95))
}

/// The cells of one comparison row after its first three.
fn md_paired(c: &Comparison) -> String {
    let Some(p) = &c.paired else {
        return format!(" {} | – | – | – | – | – | – |", c.participants.len());
    };
    let t =
        p.t.map_or("–".to_string(), |t| format!("{} ({})", md(Some(t)), p.df));
    let w = p.wilcoxon;
    format!(
        " {} | {}{} | {t} | {} | {}{} | {} | {} |",
        p.n,
        md(Some(p.mean_diff)),
        md_interval(p.ci95),
        p.p.map_or("–".to_string(), p_value),
        md(p.d_z),
        md_interval(p.d_z_ci95),
        w.map_or("–".to_string(), |w| sig(w.w_plus, 6)),
        w.map_or("–".to_string(), |w| p_value(w.p)),
    )
}

impl Report {
    /// The chart of metric `k` (index into [`METRICS`]): a dot per participant and
    /// condition, a line joining each participant's conditions, the mean over participants
    /// with its 95 % interval per device.
    pub fn chart(&self, k: usize) -> PairedChart {
        let m = &METRICS[k];
        let series: Vec<String> = self
            .devices
            .iter()
            .map(|d| format!("participant ({d})"))
            .collect();
        let subjects = self
            .participant_rows
            .iter()
            .filter(|p| p.included > 0)
            .map(|p| Subject {
                name: p.participant.clone(),
                series: self
                    .devices
                    .iter()
                    .position(|d| d == &p.device)
                    .unwrap_or(0),
                values: self
                    .conditions
                    .iter()
                    .map(|c| self.cell(&p.participant, c).and_then(|x| x.stats[k].mean))
                    .collect(),
            })
            .collect();
        let means = self
            .by_condition
            .iter()
            .map(|s| GroupMean {
                series: self
                    .devices
                    .iter()
                    .position(|d| d == &s.device)
                    .unwrap_or(0),
                condition: self
                    .conditions
                    .iter()
                    .position(|c| c == &s.condition)
                    .unwrap_or(0),
                mean: s.stats[k].mean,
                ci95: s.stats[k].ci95.map(|c| (c.low, c.high)),
            })
            .collect();
        PairedChart {
            title: format!("{}{} — {}", m.label, unit_suffix(m), self.study),
            x_label: "condition".into(),
            y_label: format!("{}{}", m.label, unit_suffix(m)),
            y_axis: m
                .bounds
                .map_or(YAxis::FromZero, |(a, b)| YAxis::Bounded(a, b)),
            conditions: self.conditions.clone(),
            series,
            subjects,
            means,
            mean_label: "mean ± 95 % CI".into(),
            size: (720, 440),
        }
    }

    fn cell(&self, participant: &str, condition: &str) -> Option<&Cell> {
        self.cells
            .iter()
            .find(|c| c.participant == participant && c.condition == condition)
    }

    /// The SVG plot of metric `k` (see [`Report::chart`]).
    pub fn svg(&self, k: usize) -> Result<String, ReportError> {
        Ok(self.chart(k).to_svg()?)
    }

    /// Writes `trials.csv`, `trial_results.csv` (UXF's convention, [`crate::TRIAL_RESULTS_COLUMNS`]),
    /// `summary.csv`, `conditions.csv`, `comparisons.csv`, `excluded.csv`, `report.md`,
    /// `report.json` and one `<metric>.svg` per metric into `out`; returns the files
    /// written. Nothing is written when any of them fails to render.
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
            (out.join("conditions.csv"), self.conditions_csv()?),
            (out.join("comparisons.csv"), self.comparisons_csv()?),
            (out.join("excluded.csv"), self.excluded_csv()?),
            (out.join("report.md"), self.markdown()),
            (json_path, json),
        ];
        for (k, m) in METRICS.iter().enumerate() {
            files.push((out.join(format!("{}.svg", m.key)), self.svg(k)?));
        }
        for (p, text) in &files {
            tandem_recording::write_atomic(p, text.as_bytes()).map_err(io(p))?;
        }
        Ok(files.into_iter().map(|(p, _)| p).collect())
    }
}
