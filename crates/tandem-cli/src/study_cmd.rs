//! `tandem study run|report`: a participant's trial sequence, and the study's report.
//!
//! The protocol, the sequence, the manifest and the report live in `tandem-study`; this
//! module runs the trials (each one a session of `tandem-runner`, set up in memory from its
//! condition, see [`crate::run`]) and talks to the operator. Format and behaviour:
//! `docs/studies.md`.

use crate::args::{DeviceArgs, DeviceKind};
use crate::prompt::Prompt;
use crate::run;
use anyhow::{Context, Result};
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use tandem_device::{DEFAULT_INPUT_RATE_HZ, WebStation};
use tandem_runner::{RunReport, RunSpec};
use tandem_study::BoxError;
use tandem_study::{
    Answer, Manifest, Operator, PlannedTrial, Study, StudyEvent, StudyRunConfig, StudyRunner,
    StudyStop, TrialOutcome, TrialRun, TrialRunner,
};

/// Arguments of `tandem study run`.
#[derive(Clone, Debug, clap::Args)]
pub struct StudyRunArgs {
    /// The study file (experiments/studies/*.toml).
    pub study: PathBuf,
    /// Participant id, e.g. P07.
    #[arg(long)]
    pub participant: String,
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Do not pause between trials.
    #[arg(long)]
    pub unattended: bool,
    /// Overwrite a participant that already finished.
    #[arg(long)]
    pub force: bool,
    /// Root folder of the recordings.
    #[arg(long, default_value = "recordings")]
    pub recordings: PathBuf,
}

/// Arguments of `tandem study report`.
#[derive(Clone, Debug, clap::Args)]
pub struct StudyReportArgs {
    /// The study file.
    pub study: PathBuf,
    /// Replay every recording with this configuration variant first.
    #[arg(long)]
    pub replay_config: Option<PathBuf>,
    /// Root folder of the recordings.
    #[arg(long, default_value = "recordings")]
    pub recordings: PathBuf,
    /// Folder for the report (default: recordings/<study>/report).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Summarise the recordings ended by a device failure too (listed as excluded otherwise).
    #[arg(long)]
    pub include_device_failures: bool,
}

/// The experimenter at the terminal: asked before each trial (unless `--unattended` or the
/// operator page drives), told what happened on standard output.
struct Terminal {
    prompt: Option<Prompt>,
    total: usize,
}

impl Operator for Terminal {
    fn ask(&mut self, m: &Manifest, next: &PlannedTrial, instructions: &str) -> Answer {
        match self.prompt.as_mut() {
            Some(p) => ask(p, m, next, instructions),
            None => Answer::Start,
        }
    }

    fn tell(&mut self, event: &StudyEvent<'_>) {
        println!("{}", event_text(event, self.total));
    }
}

/// What the terminal says of `event`.
fn event_text(event: &StudyEvent<'_>, total: usize) -> String {
    match event {
        StudyEvent::Replaced { why, to } => {
            format!("{why}: --force, previous folder moved to {}", to.display())
        }
        StudyEvent::Rerun {
            index,
            crashed,
            kept_as,
        } => {
            let how = if *crashed {
                "did not finish (the runner died)"
            } else {
                "was interrupted"
            };
            let kept = kept_as.map_or(String::new(), |f| {
                format!("\n  its partial recording is kept as {f}")
            });
            format!("trial {index} {how}: it is run again from the start{kept}")
        }
        StudyEvent::Redo { index, kept_as } => {
            format!("trial {index} will be run again; its recording is kept as {kept_as}")
        }
        StudyEvent::DeviceFailed {
            trial,
            outcome,
            kept_as,
        } => format!(
            "trial {} ({}) ended by {}: it will be run again; the attempt is kept as {kept_as}",
            trial.index, trial.condition, outcome.ended_by
        ),
        StudyEvent::TrialEnded {
            trial,
            outcome,
            record,
        } => trial_line(trial, outcome, record, total),
    }
}

/// `trial 03/12 firm: goal after 8.412 s, 8412 ticks, 2 re-plans -> …/03-firm.mcap`.
fn trial_line(t: &PlannedTrial, o: &TrialOutcome, record: &Path, total: usize) -> String {
    let width = total.to_string().len().max(2);
    format!(
        "trial {:0width$}/{total} {}{}: {} after {:.3} s, {} ticks, {} re-plans -> {}",
        t.index,
        t.condition,
        if t.practice { " (practice)" } else { "" },
        if o.goal_reached {
            "goal".to_string()
        } else {
            format!("ended by {}", o.ended_by)
        },
        o.duration_s,
        o.ticks,
        o.plans.saturating_sub(1),
        record.display()
    )
}

/// Asks the experimenter what to do before trial `next` (its instructions shown); only a key
/// pressed at this prompt counts.
fn ask(prompt: &mut Prompt, m: &Manifest, next: &PlannedTrial, instructions: &str) -> Answer {
    let total = m.sequence.len();
    let last = m.last_finished();
    if !instructions.is_empty() {
        eprintln!("instructions for the participant: {instructions}");
    }
    loop {
        let redo = last.map_or(String::new(), |l| {
            format!(", r = redo trial {} ({})", l.index, l.condition)
        });
        let question = format!(
            "next: trial {}/{total} '{}'{} — Enter = start{redo}, q = stop > ",
            next.index,
            next.condition,
            if next.practice { " (practice)" } else { "" }
        );
        let Some(line) = prompt.ask(&question) else {
            eprintln!(
                "\nstandard input is closed: stopping here (use --unattended to run without pauses)"
            );
            return Answer::Stop;
        };
        match line.trim() {
            "" => return Answer::Start,
            "q" | "Q" => return Answer::Stop,
            "r" | "R" if last.is_some() => return Answer::Redo(redo_reason(prompt)),
            "r" | "R" => eprintln!("no finished trial to redo"),
            other => eprintln!("unknown answer '{other}' (Enter, r or q)"),
        }
    }
}

/// Asks why a trial is redone (kept in the manifest with the set-aside recording).
fn redo_reason(prompt: &mut Prompt) -> String {
    eprint!("reason for the redo (kept in the manifest) > ");
    let reason = prompt.read().unwrap_or_default();
    match reason.trim() {
        "" => "redo".to_string(),
        r => format!("redo: {r}"),
    }
}

/// What `tandem study run` says, and whether Ctrl-C stopped it (exit 130).
pub struct StudyRunOutcome {
    /// The closing text.
    pub text: String,
    /// A trial was interrupted by Ctrl-C.
    pub interrupted: bool,
}

/// Each trial a recorded session of `tandem-runner`, set up in memory from its condition.
struct SessionTrials<'a> {
    /// The arguments; `--bind` with port 0 becomes the port the first trial was given, so
    /// that a UDP device finds every later trial where it found the first.
    args: StudyRunArgs,
    study: &'a Study,
    station: Option<Arc<WebStation>>,
    stop: Arc<AtomicBool>,
    in_trial: Arc<AtomicBool>,
    status_line: bool,
    last: Option<RunReport>,
}

impl TrialRunner for SessionTrials<'_> {
    fn run(&mut self, t: &TrialRun<'_>) -> Result<TrialOutcome, BoxError> {
        let at = (self.station.as_ref(), self.study, t.total);
        let spec = trial_spec(&self.args, t, self.status_line, at)
            .map_err(|e| BoxError::from(crate::exit::message(&e)))?;
        self.in_trial.store(true, Ordering::SeqCst);
        let result = run::execute(spec, None, &self.stop);
        self.in_trial.store(false, Ordering::SeqCst);
        let rep = result.map_err(|e| BoxError::from(crate::exit::message(&e)))?;
        if self.args.device.device == DeviceKind::Udp {
            self.args.device.bind = rep.device_address.or(self.args.device.bind);
        }
        let outcome = TrialOutcome {
            ended_by: rep.ended_by.clone(),
            ticks: rep.ticks,
            duration_s: rep.duration_s,
            goal_reached: rep.goal_reached,
            plans: rep.plans,
        };
        self.last = Some(rep);
        Ok(outcome)
    }

    fn ended(&mut self, _: &TrialOutcome, more: bool) {
        if let (Some(st), Some(rep)) = (&self.station, &self.last) {
            run::tell_ended(st, rep, more);
        }
    }
}

/// Ctrl-C: during a trial it ends the trial (closed recording, re-run on resume); between
/// trials it exits at once (the manifest is always consistent there).
fn install_ctrl_c(stop: &Arc<AtomicBool>, in_trial: &Arc<AtomicBool>) -> Result<()> {
    let (stop, in_trial) = (Arc::clone(stop), Arc::clone(in_trial));
    ctrlc::set_handler(move || {
        if in_trial.load(Ordering::SeqCst) {
            stop.store(true, Ordering::SeqCst);
        } else {
            eprintln!(
                "\ninterrupted between trials; nothing is lost, run the same command to resume"
            );
            std::process::exit(130);
        }
    })
    .map_err(|e| anyhow::anyhow!("cannot install the Ctrl-C handler: {e}"))
}

/// Runs `tandem study run`.
pub fn study_run(a: &StudyRunArgs) -> Result<StudyRunOutcome> {
    let study = Study::load(&a.study)?;
    let cfg = StudyRunConfig {
        participant: &a.participant,
        device: a.device.device.name(),
        root: &a.recordings,
        force: a.force,
        now_unix_s,
    };
    let mut terminal = Terminal {
        prompt: None,
        total: 0,
    };
    let mut runner = StudyRunner::open(&study, &cfg, &mut terminal)?;
    terminal.total = runner.manifest().sequence.len();
    let stop = Arc::new(AtomicBool::new(false));
    let in_trial = Arc::new(AtomicBool::new(false));
    install_ctrl_c(&stop, &in_trial)?;
    // With the operator page, its Ready button starts each trial (no prompt here).
    let station = (a.device.device == DeviceKind::Web)
        .then(|| run::open_station(&a.device))
        .transpose()?;
    terminal.prompt = (!a.unattended && station.is_none()).then(Prompt::stdin);
    let mut trials = SessionTrials {
        args: a.clone(),
        study: &study,
        station,
        stop: Arc::clone(&stop),
        in_trial,
        status_line: !a.unattended && std::io::stderr().is_terminal(),
        last: None,
    };
    let outcome = runner.run(&mut trials, &mut terminal)?;
    if let Some(st) = &trials.station {
        let message = match outcome.stop {
            StudyStop::Complete => "All trials are done. Thank you for taking part!",
            _ => "The experimenter paused the study. Please wait.",
        };
        run::tell_done(st, message);
    }
    Ok(StudyRunOutcome {
        text: closing_text(&study, &a.participant, &outcome),
        interrupted: stop.load(Ordering::SeqCst),
    })
}

/// What `tandem study run` says at the end.
fn closing_text(study: &Study, participant: &str, o: &tandem_study::StudyRunOutcome) -> String {
    let (done, total, dir) = (o.finished, o.total, o.dir.display());
    let how = match o.stop {
        StudyStop::Complete => {
            return format!(
                "participant {participant} finished study '{}': {done}/{total} trials in {dir}\n",
                study.id
            );
        }
        StudyStop::ByOperator => "by the operator",
        StudyStop::Interrupted => "by Ctrl-C (the interrupted trial will be run again)",
    };
    format!(
        "stopped {how}: {done}/{total} trials finished in {dir}; run the same command to resume\n"
    )
}

/// The session of one trial, from its condition (scene, object, configuration override,
/// script, duration, pacing), held in memory.
fn trial_spec(
    a: &StudyRunArgs,
    t: &TrialRun<'_>,
    status: bool,
    at: (Option<&Arc<WebStation>>, &Study, usize),
) -> Result<RunSpec> {
    let (cond, next) = (t.condition, t.trial);
    let (scene, model) = run::load_scene(Some(&cond.scene))?;
    let name = format!("condition '{}'", cond.name);
    // The page sends at 90 Hz unless the condition sets its own rate.
    let sets_rate =
        toml::from_str::<toml::Table>(&cond.config_toml).is_ok_and(|t| t.contains_key("rate_hz"));
    let rate = (at.0.is_some() && !sets_rate).then_some(DEFAULT_INPUT_RATE_HZ);
    let config = run::config_with(Some((&name, &cond.config_toml)), rate)?;
    let script = match a.device.device {
        DeviceKind::Sim => {
            run::load_script_for(cond.script.as_deref(), &model, &cond.object, &config)?
        }
        DeviceKind::Udp | DeviceKind::Web => run::load_script(cond.script.as_deref())?,
    };
    let (station, study, total) = at;
    let trial = run::TrialContext {
        model: &model,
        object: &cond.object,
        config: &config,
        duration_s: cond.duration_s,
        at: run::TrialPlace {
            study: Some(study.id.clone()),
            participant: Some(a.participant.clone()),
            index: next.index,
            total: u32::try_from(total).unwrap_or(u32::MAX),
            condition: Some(cond.name.clone()),
            practice: next.practice,
            instructions: cond.instructions.clone(),
            coupling: cond.coupling,
        },
    };
    let device = run::device_spec(&a.device, script, cond.realtime, station, &trial)?;
    Ok(RunSpec {
        scene,
        model,
        object: cond.object.clone(),
        seed: next.seed,
        config,
        device,
        duration_s: cond.duration_s,
        record: t.record.to_path_buf(),
        labels: t.labels.to_labels(),
        build: run::build_stamp(),
        status,
    })
}

/// Runs `tandem study report`.
pub fn study_report(a: &StudyReportArgs) -> Result<String> {
    let study = Study::load(&a.study)?;
    let variant = match &a.replay_config {
        Some(p) => {
            let text = tandem_recording::read_text(p)
                .with_context(|| format!("cannot read {}", p.display()))?;
            let over = tandem_session::ConfigOverride::new(p.display().to_string(), text);
            tandem_session::SessionConfig::default().with_override(&over)?;
            Some(over)
        }
        None => None,
    };
    let out = a.out.clone().unwrap_or_else(|| {
        let name = match &a.replay_config {
            Some(p) => format!(
                "report-{}",
                p.file_stem()
                    .map(|s| s.to_string_lossy().to_string())
                    .unwrap_or_default()
            ),
            None => "report".to_string(),
        };
        a.recordings.join(&study.id).join(name)
    });
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let options = tandem_study::ReportOptions {
        include_device_failures: a.include_device_failures,
    };
    let report =
        tandem_study::build_report_with(&study, &a.recordings, variant.as_ref(), threads, options)?;
    let files = report.write(&out)?;
    let by_condition = report.terminal_summary();
    let mut text = format!(
        "study '{}': {}{}\n",
        study.id,
        report.headline(),
        report
            .variant
            .as_ref()
            .map_or(String::new(), |v| format!(", replayed with {v}"))
    );
    for n in &report.notes {
        text.push_str(&format!("note: {n}\n"));
    }
    text.push('\n');
    text.push_str(&by_condition);
    text.push_str(&format!(
        "\nwrote {} files to {}\n",
        files.len(),
        out.display()
    ));
    Ok(text)
}

/// Seconds since the Unix epoch, now (manifest bookkeeping only; never reaches a session).
fn now_unix_s() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}
