//! `tandem study run|report`: a participant's trial sequence, and the study's report.
//!
//! The protocol, the sequence, the manifest and the report live in `tandem-study`; this
//! module runs the trials (each one a session of `tandem-runner`, set up in memory from its
//! condition, see [`crate::run`]) and talks to the operator. Format and behaviour:
//! `docs/studies.md`.

use crate::args::{DeviceArgs, DeviceKind};
use crate::prompt::Prompt;
use crate::run;
use anyhow::{Context, Result, bail};
use std::collections::BTreeMap;
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use tandem_device::web::{DEFAULT_INPUT_RATE_HZ, WebStation};
use tandem_runner::RunSpec;
use tandem_study::manifest::{self, Discarded, Manifest, TrialRecord, TrialStatus, aside_name};
use tandem_study::{Condition, PlannedTrial, Study};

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

/// The operator's answer at a pause.
enum Answer {
    Start,
    /// Redo the last finished trial, for this reason.
    Redo(String),
    Stop,
}

/// Moves an existing participant folder aside as `<participant>.replaced-N`.
fn set_aside(dir: &Path) -> Result<PathBuf> {
    let name = dir
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let parent = dir.parent().unwrap_or(Path::new("."));
    let to = (1..)
        .map(|n| parent.join(format!("{name}.replaced-{n}")))
        .find(|p| !p.exists())
        .unwrap_or_else(|| parent.join(format!("{name}.replaced")));
    std::fs::rename(dir, &to).with_context(|| format!("cannot move {} aside", dir.display()))?;
    Ok(to)
}

/// Loads the participant's manifest, or starts a new one; applies `--force`.
fn open_manifest(
    a: &StudyRunArgs,
    study: &Study,
    sequence: &[PlannedTrial],
    dir: &Path,
) -> Result<Manifest> {
    let mpath = dir.join(manifest::FILE_NAME);
    let device = a.device.device.name();
    if !mpath.exists() {
        return Ok(Manifest::new(
            study,
            &a.participant,
            device,
            sequence.to_vec(),
            now_unix_s(),
        ));
    }
    let refusal = match Manifest::load(&mpath) {
        Err(e) => Err(format!("{e}")),
        Ok(m) => {
            if m.study != study.id || m.participant != a.participant {
                Err(format!(
                    "{} belongs to study '{}', participant '{}'",
                    mpath.display(),
                    m.study,
                    m.participant
                ))
            } else if m.study_digest != study.digest {
                Err(format!(
                    "the study file {} changed since participant {} started (manifest {}); the recorded \
                     trials followed the old protocol",
                    study.file.display(),
                    a.participant,
                    mpath.display()
                ))
            } else if m.sequence != sequence {
                Err(format!(
                    "the planned sequence of participant {} differs from the one in {} (a different Tandem version?)",
                    a.participant,
                    mpath.display()
                ))
            } else if m.complete {
                Err(format!(
                    "participant {} already finished study '{}' ({} trials in {})",
                    a.participant,
                    study.id,
                    m.sequence.len(),
                    dir.display()
                ))
            } else {
                Ok(m)
            }
        }
    };
    match refusal {
        Ok(mut m) => {
            m.device = device.to_string();
            Ok(m)
        }
        Err(why) if a.force => {
            let to = set_aside(dir)?;
            println!("{why}: --force, previous folder moved to {}", to.display());
            Ok(Manifest::new(
                study,
                &a.participant,
                device,
                sequence.to_vec(),
                now_unix_s(),
            ))
        }
        Err(why) => bail!(
            "{why}. Nothing was changed; --force starts the participant over (the old folder is kept, renamed)"
        ),
    }
}

/// Moves `file` (in `dir`) aside as `<stem>.<tag>-N.mcap` if it exists; returns the new name.
fn move_aside(dir: &Path, file: &str, tag: &str) -> Result<Option<String>> {
    let p = dir.join(file);
    if !p.exists() {
        return Ok(None);
    }
    let to = aside_name(dir, file, tag);
    std::fs::rename(&p, &to).with_context(|| format!("cannot move {} aside", p.display()))?;
    manifest::sync_dir(dir)?;
    Ok(to.file_name().map(|s| s.to_string_lossy().to_string()))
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

/// Runs `tandem study run`.
pub fn study_run(args: &StudyRunArgs) -> Result<StudyRunOutcome> {
    // `--bind` with port 0 becomes the port the first trial was given, so that a UDP device
    // finds every later trial of the study where it found the first.
    let mut a = args.clone();
    let study = Study::load(&a.study)?;
    study.check_participant(&a.participant)?;
    let sequence = study.sequence(&a.participant)?;
    let dir = a.recordings.join(&study.id).join(&a.participant);
    let mpath = dir.join(manifest::FILE_NAME);
    let mut out = String::new();
    let mut m = open_manifest(&a, &study, &sequence, &dir)?;
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;

    // Trials left `running` (the runner died) or `interrupted` (Ctrl-C) are run again from
    // scratch; their recordings are kept as `<nn>-<condition>.partial-N.mcap`.
    let stale: Vec<u32> = m
        .trials
        .iter()
        .filter(|t| t.status != TrialStatus::Finished)
        .map(|t| t.index)
        .collect();
    for index in stale {
        let Some(rec) = m.take_record(index) else {
            continue;
        };
        let (reason, how) = if rec.status == TrialStatus::Running {
            ("crashed", "did not finish (the runner died)")
        } else {
            ("interrupted", "was interrupted")
        };
        println!("trial {index} {how}: it is run again from the start");
        if let Some(file) = move_aside(&dir, &rec.file, "partial")? {
            println!("  its partial recording is kept as {file}");
            m.discarded.push(Discarded {
                index,
                file,
                reason: reason.to_string(),
                record: Some(rec),
            });
        }
    }
    m.save(&mpath, now_unix_s())?;

    // Ctrl-C: during a trial it ends the trial (closed recording, re-run on resume); between
    // trials it exits at once (the manifest is always consistent there).
    let stop = Arc::new(AtomicBool::new(false));
    let in_trial = Arc::new(AtomicBool::new(false));
    {
        let (stop, in_trial) = (Arc::clone(&stop), Arc::clone(&in_trial));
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
        .map_err(|e| anyhow::anyhow!("cannot install the Ctrl-C handler: {e}"))?;
    }

    let total = m.sequence.len();
    let width = total.to_string().len().max(2);
    let mut stopped: Option<&str> = None;
    let status_line = !a.unattended && std::io::stderr().is_terminal();
    // With the operator page, its Ready button starts each trial (no prompt here).
    let station = (a.device.device == DeviceKind::Web)
        .then(|| run::open_station(&a.device))
        .transpose()?;
    let mut prompt = (!a.unattended && station.is_none()).then(Prompt::stdin);
    while let Some(next) = m.next_unfinished().cloned() {
        if let Some(prompt) = prompt.as_mut() {
            let instructions = study
                .condition(&next.condition)
                .map_or("", |c| c.instructions.as_str());
            match ask(prompt, &m, &next, instructions) {
                Answer::Start => {}
                Answer::Stop => {
                    stopped = Some("by the operator");
                    break;
                }
                Answer::Redo(reason) => {
                    let Some(last) = m.last_finished().map(|l| l.index) else {
                        continue;
                    };
                    let Some(rec) = m.take_record(last) else {
                        continue;
                    };
                    let file = move_aside(&dir, &rec.file, "redo")?.unwrap_or_default();
                    println!("trial {last} will be run again; its recording is kept as {file}");
                    m.discarded.push(Discarded {
                        index: last,
                        file,
                        reason,
                        record: Some(rec),
                    });
                    m.save(&mpath, now_unix_s())?;
                    continue;
                }
            }
        }
        let Some(cond) = study.condition(&next.condition) else {
            bail!(
                "condition '{}' of the manifest is not in the study",
                next.condition
            )
        };
        // A recording without a finished record (e.g. left by hand) is never overwritten.
        if let Some(file) = move_aside(&dir, &next.file, "partial")? {
            m.discarded.push(Discarded {
                index: next.index,
                file,
                reason: "stale".into(),
                record: None,
            });
        }
        let record = dir.join(&next.file);
        let started = now_unix_s();
        let mut rec = TrialRecord {
            index: next.index,
            file: next.file.clone(),
            seed: next.seed,
            condition: next.condition.clone(),
            practice: next.practice,
            status: TrialStatus::Running,
            ended_by: None,
            goal_reached: false,
            ticks: 0,
            duration_s: 0.0,
            sha256: None,
            started_unix_s: started,
            ended_unix_s: None,
        };
        m.set_record(rec.clone());
        m.save(&mpath, now_unix_s())?;

        let labels = BTreeMap::from([
            ("study".to_string(), study.id.clone()),
            ("study_digest".to_string(), study.digest.clone()),
            ("participant".to_string(), a.participant.clone()),
            ("condition".to_string(), next.condition.clone()),
            ("trial".to_string(), next.index.to_string()),
            ("repetition".to_string(), next.repetition.to_string()),
            ("practice".to_string(), next.practice.to_string()),
        ]);
        let at = (station.as_ref(), &study, total);
        let spec = trial_spec(&a, cond, &next, record.clone(), labels, status_line, at)?;
        in_trial.store(true, Ordering::SeqCst);
        let result = run::execute(spec, None, &stop);
        in_trial.store(false, Ordering::SeqCst);
        rec.ended_unix_s = Some(now_unix_s());
        let rep = match result {
            Ok(rep) => {
                if a.device.device == DeviceKind::Udp {
                    a.device.bind = rep.device_address.or(a.device.bind);
                }
                rep
            }
            Err(e) => {
                rec.status = TrialStatus::Interrupted;
                rec.ended_by = Some(format!("error: {}", crate::exit::message(&e)));
                m.set_record(rec);
                m.save(&mpath, now_unix_s())?;
                return Err(e.context(format!("trial {} ({}) failed", next.index, next.condition)));
            }
        };
        // The recording must be on disk before the manifest says it is finished.
        let bytes = std::fs::read(&record)
            .with_context(|| format!("cannot read back {}", record.display()))?;
        std::fs::File::open(&record)
            .and_then(|f| f.sync_all())
            .with_context(|| format!("cannot sync {}", record.display()))?;
        manifest::sync_dir(&dir)?;
        rec.ticks = rep.ticks;
        rec.duration_s = rep.duration_s;
        rec.goal_reached = rep.goal_reached;
        rec.ended_by = Some(rep.ended_by.clone());
        rec.sha256 = Some(manifest::sha256_hex(&bytes));
        let interrupted = rep.ended_by == "interrupted";
        let device_failed = rep.ended_by.starts_with("device-");
        rec.status = if interrupted {
            TrialStatus::Interrupted
        } else {
            TrialStatus::Finished
        };
        m.set_record(rec);
        if device_failed {
            // The device gave up (the page closed or reloaded, a UDP device went silent):
            // the attempt is kept aside and the same trial is run again, never counted.
            if let Some(rec) = m.take_record(next.index) {
                let file = move_aside(&dir, &rec.file, "device-failure")?.unwrap_or_default();
                println!(
                    "trial {} ({}) ended by {}: it will be run again; the attempt is kept as {file}",
                    next.index, next.condition, rep.ended_by
                );
                m.discarded.push(Discarded {
                    index: next.index,
                    file,
                    reason: rep.ended_by.clone(),
                    record: Some(rec),
                });
            }
        }
        m.save(&mpath, now_unix_s())?;
        if let Some(st) = &station {
            run::tell_ended(st, &rep, m.next_unfinished().is_some() && !interrupted);
        }
        if device_failed {
            continue;
        }
        println!(
            "trial {:0width$}/{total} {}{}: {} after {:.3} s, {} ticks, {} re-plans -> {}",
            next.index,
            next.condition,
            if next.practice { " (practice)" } else { "" },
            if rep.goal_reached {
                "goal".to_string()
            } else {
                format!("ended by {}", rep.ended_by)
            },
            rep.duration_s,
            rep.ticks,
            rep.plans.saturating_sub(1),
            record.display()
        );
        if interrupted {
            stopped = Some("by Ctrl-C (the interrupted trial will be run again)");
            break;
        }
    }
    let done = m.finished();
    if let Some(st) = &station {
        let message = match stopped {
            None => "All trials are done. Thank you for taking part!",
            Some(_) => "The experimenter paused the study. Please wait.",
        };
        run::tell_done(st, message);
    }
    match stopped {
        None => out.push_str(&format!(
            "participant {} finished study '{}': {done}/{total} trials in {}\n",
            a.participant,
            study.id,
            dir.display()
        )),
        Some(how) => out.push_str(&format!(
            "stopped {how}: {done}/{total} trials finished in {}; run the same command to resume\n",
            dir.display()
        )),
    }
    Ok(StudyRunOutcome {
        text: out,
        interrupted: stop.load(Ordering::SeqCst),
    })
}

/// The session of one trial, from its condition (scene, object, configuration override,
/// script, duration, pacing), held in memory.
fn trial_spec(
    a: &StudyRunArgs,
    cond: &Condition,
    next: &PlannedTrial,
    record: PathBuf,
    labels: BTreeMap<String, String>,
    status: bool,
    at: (Option<&Arc<WebStation>>, &Study, usize),
) -> Result<RunSpec> {
    let (scene, model) = run::load_scene(Some(&cond.scene))?;
    let name = format!("condition '{}'", cond.name);
    // The page sends at 90 Hz unless the condition sets its own rate.
    let sets_rate =
        toml::from_str::<toml::Table>(&cond.config_toml).is_ok_and(|t| t.contains_key("rate_hz"));
    let rate = (at.0.is_some() && !sets_rate).then_some(DEFAULT_INPUT_RATE_HZ);
    let config = run::config_with(Some((&name, &cond.config_toml)), rate)?;
    let script = run::load_script(cond.script.as_deref())?;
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
        record,
        labels,
        build: run::build_stamp(),
        status,
    })
}

/// Runs `tandem study report`.
pub fn study_report(a: &StudyReportArgs) -> Result<String> {
    let study = Study::load(&a.study)?;
    let variant = match &a.replay_config {
        Some(p) => {
            let text = tandem_recording::scene_file::read_text(p)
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
    let options = tandem_study::report::ReportOptions {
        include_device_failures: a.include_device_failures,
    };
    let report = tandem_study::report::build_with(
        &study,
        &a.recordings,
        variant.as_ref(),
        threads,
        options,
    )?;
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
