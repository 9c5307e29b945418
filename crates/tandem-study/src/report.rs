//! The study report: per-trial metrics gathered from the recordings (or from replays with a
//! configuration variant); one row per participant × condition (the participant's mean and
//! median over their included trials) first; then per condition, statistics over the
//! participants (n = participants, Student-t 95 % intervals); paired comparisons between
//! conditions (mean difference and its interval, paired t-test, Cohen's d_z, Wilcoxon
//! signed-rank); the device of every participant (conditions are summarised per device, never
//! pooled across devices); the excluded recordings with their reasons (practice, redo,
//! partial, device failure); as CSV, Markdown and one SVG plot per metric ([`render`]).

mod classify;
mod render;

pub use classify::{RecordingStatus, StudyRecording, study_recordings};

use crate::manifest::{self, Manifest, TrialEnd};
use crate::study::Study;
use crate::trial_results::{BlockPosition, block_positions};
use serde::{Serialize, Serializer};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::PoisonError;
use tandem_recording::SessionReader;
use tandem_replay::ReplayOptions;
use tandem_report::{MeanCi, Paired};
use tandem_session::TickDecoder;
use tandem_session::{ConfigOverride, TickOutput};
use tandem_session::{SummaryBuilder, TrialSummary};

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
    /// A count (a trial's value is an integer).
    pub count: bool,
    /// The range the metric cannot leave, if bounded (α is in [0, 1]); plots show exactly it.
    pub bounds: Option<(f64, f64)>,
    /// The value of a trial (None: not defined, e.g. time to goal of a trial that missed it).
    pub value: fn(&TrialSummary) -> Option<f64>,
}

/// The metrics of the report, in column order.
pub const METRICS: [Metric; 7] = [
    Metric {
        key: "time_to_goal_s",
        label: "Time to goal",
        unit: "s",
        count: false,
        bounds: None,
        value: |s| s.time_to_goal_s,
    },
    Metric {
        key: "path_length_m",
        label: "Path length",
        unit: "m",
        count: false,
        bounds: None,
        value: |s| Some(s.path_length_m),
    },
    Metric {
        key: "replans",
        label: "Re-plans",
        unit: "",
        count: true,
        bounds: None,
        value: |s| Some(s.replans as f64),
    },
    Metric {
        key: "time_against_guidance_s",
        label: "Time against the guidance",
        unit: "s",
        count: false,
        bounds: None,
        value: |s| Some(s.time_exploring_s),
    },
    Metric {
        key: "mean_alpha",
        label: "Mean authority weight α",
        unit: "",
        count: false,
        bounds: Some((0.0, 1.0)),
        value: |s| Some(s.mean_alpha),
    },
    Metric {
        key: "intent_switches",
        label: "Intent switches",
        unit: "",
        count: true,
        bounds: None,
        value: |s| Some(s.intent_switches as f64),
    },
    Metric {
        key: "random_configurations",
        label: "Random configurations",
        unit: "",
        count: true,
        bounds: None,
        value: |s| Some(s.random_configurations as f64),
    },
];

/// How the report chooses its trials.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReportOptions {
    /// Summarise the recordings ended by a device failure too (they are listed as excluded
    /// otherwise).
    pub include_device_failures: bool,
}

/// One trial in the summaries and its metrics.
#[derive(Clone, Debug, Serialize)]
pub struct TrialRow {
    /// Participant.
    pub participant: String,
    /// Device of the recording (`/session/info`: `sim`, `udp`, `web`).
    pub device: String,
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
    /// How the recorded session ended (the manifest's `ended_by`; written `""` when it has
    /// none).
    #[serde(serialize_with = "end_text")]
    pub ended_by: Option<TrialEnd>,
    /// `finished`, or `device-failure` when those are included on request.
    pub status: RecordingStatus,
    /// Block and place in the block of the participant's sequence (`trial_results.csv`).
    pub block: BlockPosition,
    /// Wall-clock start, seconds since the Unix epoch (the manifest's).
    pub started_unix_s: Option<u64>,
    /// Wall-clock end, seconds since the Unix epoch (the manifest's).
    pub ended_unix_s: Option<u64>,
    /// Metrics (recorded, or replayed with the variant).
    pub metrics: TrialSummary,
}

/// A trial's end as its text, `""` for none (the report's JSON wrote a string before the end
/// was typed).
fn end_text<S: Serializer>(end: &Option<TrialEnd>, s: S) -> Result<S::Ok, S::Error> {
    match end {
        Some(end) => s.collect_str(end),
        None => s.serialize_str(""),
    }
}

/// A recording left out of the summaries, and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Excluded {
    /// Participant.
    pub participant: String,
    /// Index of the trial in the sequence.
    pub trial: u32,
    /// Condition.
    pub condition: String,
    /// A practice trial.
    pub practice: bool,
    /// Its fate (`finished` for a practice trial).
    pub status: RecordingStatus,
    /// Why it is excluded: `practice`, `redo`, `partial`, `device-failure`.
    pub reason: &'static str,
    /// The manifest's detail (`redo: <reason>`, `crashed`, `device-silent`…).
    pub detail: String,
    /// Recording (path).
    pub file: String,
}

/// A participant: device and counts of included and excluded recordings.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParticipantRow {
    /// Participant.
    pub participant: String,
    /// Device of the included trials (`sim`; several joined by `+`; "" without any).
    pub device: String,
    /// Trials in the summaries.
    pub included: usize,
    /// Practice trials.
    pub practice: usize,
    /// Recordings set aside by a redo.
    pub redo: usize,
    /// Partial recordings (crashed, interrupted, stale, running).
    pub partial: usize,
    /// Recordings ended by a device failure (excluded unless asked).
    pub device_failure: usize,
}

/// A participant × condition cell: its trials' statistics.
#[derive(Clone, Debug, Serialize)]
pub struct Cell {
    /// Participant.
    pub participant: String,
    /// The participant's device.
    pub device: String,
    /// Condition.
    pub condition: String,
    /// Trials.
    pub trials: usize,
    /// Trials that reached the goal.
    pub goals: usize,
    /// Per metric (same order as [`METRICS`]): over the participant's trials (time to goal
    /// over those that reached it).
    pub stats: Vec<MeanCi>,
}

/// A condition's statistics over the participants of one device.
#[derive(Clone, Debug, Serialize)]
pub struct ConditionSummary {
    /// Device.
    pub device: String,
    /// Condition.
    pub condition: String,
    /// Participants with trials in the condition.
    pub participants: usize,
    /// Per metric: over the participants' means (n = participants with a value).
    pub stats: Vec<MeanCi>,
}

/// A paired comparison of two conditions on one metric, over one device's participants.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    /// Device.
    pub device: String,
    /// Index into [`METRICS`].
    pub metric: usize,
    /// The first condition (in declaration order).
    pub a: String,
    /// The second; differences are `b − a`.
    pub b: String,
    /// The participants with a mean in both.
    pub participants: Vec<String>,
    /// The comparison (`None` without such participants).
    pub paired: Option<Paired>,
}

/// A whole study's report.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Study id.
    pub study: String,
    /// The configuration variant replayed, if any.
    pub variant: Option<String>,
    /// Device failures are in the summaries (on request).
    pub include_device_failures: bool,
    /// Conditions in declaration order.
    pub conditions: Vec<String>,
    /// Participants with a manifest, sorted.
    pub participants: Vec<String>,
    /// Devices of the summaries (participants' devices), sorted.
    pub devices: Vec<String>,
    /// Per participant: device and counts.
    pub participant_rows: Vec<ParticipantRow>,
    /// Per-trial rows of the summaries (participant, then trial index).
    pub trials: Vec<TrialRow>,
    /// Recordings left out, and why.
    pub excluded: Vec<Excluded>,
    /// Participant × condition cells.
    pub cells: Vec<Cell>,
    /// Per device and condition: statistics over the participants' means.
    pub by_condition: Vec<ConditionSummary>,
    /// Per device, metric and pair of conditions: paired comparisons.
    pub comparisons: Vec<Comparison>,
    /// Things the reader should know (incomplete participants, changed files, devices…).
    pub notes: Vec<String>,
}

impl Report {
    /// Participants with at least one trial in the summaries.
    pub fn participants_with_trials(&self) -> usize {
        self.participant_rows
            .iter()
            .filter(|p| p.included > 0)
            .count()
    }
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
        let mpath = d.join(manifest::MANIFEST_FILE_NAME);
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
    ended_by: Option<TrialEnd>,
    status: RecordingStatus,
    block: BlockPosition,
    started_unix_s: Option<u64>,
    ended_unix_s: Option<u64>,
}

/// What one recording measured: its metrics and its device.
struct Measured {
    metrics: TrialSummary,
    device: String,
}

/// [`build_report_with`] with the default options (device failures excluded).
pub fn build_report(
    study: &Study,
    root: &Path,
    variant: Option<&ConfigOverride>,
    threads: usize,
) -> Result<Report, ReportError> {
    build_report_with(study, root, variant, threads, ReportOptions::default())
}

/// Builds the report: every finished, non-practice trial of every participant under
/// `root/<study>/` (and, with `options.include_device_failures`, the recordings ended by a
/// device failure); every other recording the manifests know of is listed as excluded. With
/// `variant` (a configuration override) every recording is replayed with it on `threads`
/// workers and the replayed metrics are used.
pub fn build_report_with(
    study: &Study,
    root: &Path,
    variant: Option<&ConfigOverride>,
    threads: usize,
    options: ReportOptions,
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
    let (mut jobs, mut excluded) = (Vec::new(), Vec::new());
    for (dir, m) in &found {
        manifest_notes(study, m, &mut notes);
        let positions = block_positions(&m.sequence, study.grouping);
        for r in study_recordings(m) {
            let path = dir.join(&r.file);
            if let Some(reason) = exclusion(&r, options) {
                excluded.push(Excluded {
                    participant: m.participant.clone(),
                    trial: r.index,
                    condition: r.condition,
                    practice: r.practice,
                    status: r.status,
                    reason,
                    detail: r.detail,
                    file: path.display().to_string(),
                });
                continue;
            }
            check_digest(&r, &path, &mut notes)?;
            jobs.push(job(m, r, path, &positions));
        }
    }
    excluded.sort_by(|a, b| (&a.participant, a.trial).cmp(&(&b.participant, b.trial)));
    jobs.sort_by(|a, b| (&a.participant, a.trial).cmp(&(&b.participant, b.trial)));
    let measured = measure(&jobs, variant, threads);
    let mut trials = Vec::new();
    for (j, r) in jobs.into_iter().zip(measured) {
        trials.push(trial_row(j, r?));
    }
    let participants: Vec<String> = found.iter().map(|(_, m)| m.participant.clone()).collect();
    let conditions: Vec<String> = study.conditions.iter().map(|c| c.name.clone()).collect();
    let participant_rows = participant_rows(&found, &trials, &excluded);
    device_notes(&participant_rows, options, &trials, &mut notes);
    let cells = cells(&participant_rows, &conditions, &trials);
    let devices: Vec<String> = cells
        .iter()
        .map(|c| c.device.clone())
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    let by_condition = by_condition(&devices, &conditions, &cells);
    let comparisons = comparisons(&devices, &conditions, &cells);
    Ok(Report {
        study: study.id.clone(),
        variant: variant.map(|v| v.file.clone()),
        include_device_failures: options.include_device_failures,
        conditions,
        participants,
        devices,
        participant_rows,
        trials,
        excluded,
        cells,
        by_condition,
        comparisons,
        notes,
    })
}

/// Why a recording is left out of the summaries (`None`: it is in).
fn exclusion(r: &StudyRecording, options: ReportOptions) -> Option<&'static str> {
    match r.status {
        RecordingStatus::Finished if r.practice => Some("practice"),
        RecordingStatus::Finished => None,
        RecordingStatus::DeviceFailure if options.include_device_failures && !r.practice => None,
        RecordingStatus::DeviceFailure => Some("device-failure"),
        RecordingStatus::Redo => Some("redo"),
        RecordingStatus::Partial => Some("partial"),
    }
}

/// Notes about a participant's manifest: another version of the study file, incomplete.
fn manifest_notes(study: &Study, m: &Manifest, notes: &mut Vec<String>) {
    if m.study_digest != study.digest {
        notes.push(format!(
            "{}: recorded with a different version of the study file (digest {}…)",
            m.participant,
            &m.study_digest[..m.study_digest.len().min(12)]
        ));
    }
    if !m.complete {
        let main = m.sequence.iter().filter(|p| !p.practice).count();
        let done = study_recordings(m)
            .iter()
            .filter(|r| r.status == RecordingStatus::Finished && !r.practice)
            .count();
        notes.push(format!(
            "{}: incomplete ({done} of {main} trials finished)",
            m.participant
        ));
    }
}

/// A note when an included recording no longer has the SHA-256 of its manifest record.
fn check_digest(
    r: &StudyRecording,
    path: &Path,
    notes: &mut Vec<String>,
) -> Result<(), ReportError> {
    let Some(want) = r.record.as_ref().and_then(|t| t.sha256.as_ref()) else {
        return Ok(());
    };
    let h = sha256_file(path).map_err(io(path))?;
    if &h != want {
        notes.push(format!(
            "{}: changed since it was recorded (SHA-256 differs)",
            path.display()
        ));
    }
    Ok(())
}

fn job(m: &Manifest, r: StudyRecording, path: PathBuf, positions: &[BlockPosition]) -> Job {
    let block = m
        .sequence
        .iter()
        .position(|p| p.index == r.index)
        .and_then(|i| positions.get(i).copied())
        .unwrap_or(BlockPosition {
            block: 0,
            in_block: 0,
        });
    let record = r.record.as_ref();
    Job {
        participant: m.participant.clone(),
        condition: r.condition,
        trial: r.index,
        repetition: r.repetition,
        path,
        seed: record.map_or(0, |t| t.seed),
        ended_by: record.and_then(|t| t.ended_by.clone()),
        status: r.status,
        block,
        started_unix_s: record.map(|t| t.started_unix_s),
        ended_unix_s: record.and_then(|t| t.ended_unix_s),
    }
}

fn trial_row(j: Job, m: Measured) -> TrialRow {
    TrialRow {
        participant: j.participant,
        device: m.device,
        condition: j.condition,
        trial: j.trial,
        repetition: j.repetition,
        file: j.path.display().to_string(),
        seed: j.seed,
        ended_by: j.ended_by,
        status: j.status,
        block: j.block,
        started_unix_s: j.started_unix_s,
        ended_unix_s: j.ended_unix_s,
        metrics: m.metrics,
    }
}

/// Per participant: the device of their included trials (several joined by `+`; the
/// manifest's without any) and the counts.
fn participant_rows(
    found: &[(PathBuf, Manifest)],
    trials: &[TrialRow],
    excluded: &[Excluded],
) -> Vec<ParticipantRow> {
    found
        .iter()
        .map(|(_, m)| {
            let p = &m.participant;
            let mine: Vec<&TrialRow> = trials.iter().filter(|t| &t.participant == p).collect();
            let devices: BTreeSet<&str> = mine.iter().map(|t| t.device.as_str()).collect();
            let count = |reason: &str| {
                excluded
                    .iter()
                    .filter(|e| &e.participant == p && e.reason == reason)
                    .count()
            };
            ParticipantRow {
                participant: p.clone(),
                device: if devices.is_empty() {
                    m.device.clone()
                } else {
                    devices.into_iter().collect::<Vec<_>>().join("+")
                },
                included: mine.len(),
                practice: count("practice"),
                redo: count("redo"),
                partial: count("partial"),
                device_failure: count("device-failure"),
            }
        })
        .collect()
}

/// Notes on devices: participants on several devices, several devices in the study,
/// participants without an included trial, device failures included on request.
fn device_notes(
    rows: &[ParticipantRow],
    options: ReportOptions,
    trials: &[TrialRow],
    notes: &mut Vec<String>,
) {
    let mut by_device: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.included > 0) {
        by_device.entry(&r.device).or_default().push(&r.participant);
        if r.device.contains('+') {
            notes.push(format!(
                "{}: trials on several devices ({}); summarised as a device group of its own",
                r.participant, r.device
            ));
        }
    }
    if by_device.len() > 1 {
        let groups: Vec<String> = by_device
            .iter()
            .map(|(d, ps)| format!("{d}: {}", ps.join(", ")))
            .collect();
        notes.push(format!(
            "participants used different devices ({}); conditions are summarised and compared \
             within each device, never pooled across devices",
            groups.join("; ")
        ));
    }
    for r in rows.iter().filter(|r| r.included == 0) {
        notes.push(format!(
            "{}: no included trial (not counted among the participants)",
            r.participant
        ));
    }
    let failures = trials
        .iter()
        .filter(|t| t.status == RecordingStatus::DeviceFailure)
        .count();
    if options.include_device_failures {
        notes.push(format!(
            "recordings ended by a device failure are included on request: {failures} of them"
        ));
    }
}

/// The participant × condition cells (participants without trials in a condition have none).
fn cells(rows: &[ParticipantRow], conditions: &[String], trials: &[TrialRow]) -> Vec<Cell> {
    let mut out = Vec::new();
    for p in rows {
        for c in conditions {
            let mine: Vec<&TrialRow> = trials
                .iter()
                .filter(|t| t.participant == p.participant && &t.condition == c)
                .collect();
            if mine.is_empty() {
                continue;
            }
            let stats = METRICS
                .iter()
                .map(|m| {
                    let v: Vec<f64> = mine.iter().filter_map(|t| (m.value)(&t.metrics)).collect();
                    MeanCi::of(&v)
                })
                .collect();
            out.push(Cell {
                participant: p.participant.clone(),
                device: p.device.clone(),
                condition: c.clone(),
                trials: mine.len(),
                goals: mine.iter().filter(|t| t.metrics.goal_reached).count(),
                stats,
            });
        }
    }
    out
}

/// Per device and condition, statistics over the participants' means.
fn by_condition(
    devices: &[String],
    conditions: &[String],
    cells: &[Cell],
) -> Vec<ConditionSummary> {
    let mut out = Vec::new();
    for d in devices {
        for c in conditions {
            let mine: Vec<&Cell> = cells
                .iter()
                .filter(|x| &x.device == d && &x.condition == c)
                .collect();
            let stats = (0..METRICS.len())
                .map(|k| {
                    let v: Vec<f64> = mine.iter().filter_map(|x| x.stats[k].mean).collect();
                    MeanCi::of(&v)
                })
                .collect();
            out.push(ConditionSummary {
                device: d.clone(),
                condition: c.clone(),
                participants: mine.len(),
                stats,
            });
        }
    }
    out
}

/// Per device, metric and pair of conditions (declaration order), the paired comparison
/// over the participants with a mean in both.
fn comparisons(devices: &[String], conditions: &[String], cells: &[Cell]) -> Vec<Comparison> {
    let mean = |d: &str, p: &str, c: &str, k: usize| {
        cells
            .iter()
            .find(|x| x.device == d && x.participant == p && x.condition == c)
            .and_then(|x| x.stats[k].mean)
    };
    let mut out = Vec::new();
    for d in devices {
        let people: BTreeSet<&str> = cells
            .iter()
            .filter(|x| &x.device == d)
            .map(|x| x.participant.as_str())
            .collect();
        for k in 0..METRICS.len() {
            for (i, a) in conditions.iter().enumerate() {
                for b in &conditions[i + 1..] {
                    let mut participants = Vec::new();
                    let mut pairs = Vec::new();
                    for p in &people {
                        if let (Some(x), Some(y)) = (mean(d, p, a, k), mean(d, p, b, k)) {
                            participants.push(p.to_string());
                            pairs.push((x, y));
                        }
                    }
                    out.push(Comparison {
                        device: d.clone(),
                        metric: k,
                        a: a.clone(),
                        b: b.clone(),
                        participants,
                        paired: Paired::of(&pairs),
                    });
                }
            }
        }
    }
    out
}

/// The device of a recording (`/session/info`).
fn recording_device(path: &Path) -> Result<String, ReportError> {
    SessionReader::open(path)
        .map(|r| r.info().device.clone())
        .map_err(|e| ReportError::Recording(format!("{}: {e}", path.display())))
}

fn measure_one(j: &Job, variant: Option<&ConfigOverride>) -> Result<Measured, ReportError> {
    let device = recording_device(&j.path)?;
    let metrics = match variant {
        None => recorded_metrics(&j.path)?,
        Some(over) => {
            let opts = ReplayOptions {
                config_override: Some(over.clone()),
                out: None,
            };
            tandem_replay::replay_file(&j.path, &opts)
                .map(|r| r.replayed_metrics)
                .map_err(|e| ReportError::Recording(e.to_string()))?
        }
    };
    Ok(Measured { metrics, device })
}

fn measure(
    jobs: &[Job],
    variant: Option<&ConfigOverride>,
    threads: usize,
) -> Vec<Result<Measured, ReportError>> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: std::sync::Mutex<Vec<Option<Result<Measured, ReportError>>>> =
        std::sync::Mutex::new((0..jobs.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..threads.clamp(1, jobs.len().max(1)) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                    let Some(j) = jobs.get(i) else { break };
                    let r = measure_one(j, variant);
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
