//! Running a participant's sequence: resuming, crashed and interrupted trials, device
//! failures, redos, the manifest's transitions and the order of `fsync`s. One trial is run
//! by a [`TrialRunner`] (`tandem study run` records a session with `tandem-runner`); the
//! experimenter is asked and told through an [`Operator`]. Both are traits so that every
//! transition is tested here with fakes, without a session or a terminal.
//!
//! The transitions of one trial record (`study.json`, [`Manifest`]):
//! - planned → `running` (saved before the session starts);
//! - `running` → `finished` when the session ended by the goal, the time limit or the
//!   participant; the recording is synced to disk, then its folder, then the manifest
//!   (so a finished record always names a complete file, with its SHA-256);
//! - `running` → `interrupted` on Ctrl-C (the recording closed), or when the session failed
//!   to run (the error is kept in `ended_by`); the study stops;
//! - `running` → discarded (`<nn>-<condition>.device-failure-N.mcap`) when the device failed
//!   (`device-silent`, `device-invalid`): the same trial is offered again;
//! - `finished` → discarded (`.redo-N.mcap`, with the operator's reason) on a redo;
//! - on resume, `running` (the runner died) and `interrupted` records are discarded
//!   (`.partial-N.mcap`, reason `crashed` / `interrupted`) and their trials run again.

use crate::manifest::TrialStatus;
use crate::manifest::{self, Discarded, Manifest, ManifestError, TrialEnd, TrialRecord};
use crate::{Condition, PlannedTrial, Study, StudyError};
use std::path::{Path, PathBuf};
use tandem_recording::{EndReason, TrialLabels};

/// The error a trial runner reports (it lives in another crate).
pub type BoxError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// What the experimenter answers before a trial.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Answer {
    /// Start the trial.
    Start,
    /// Redo the last finished trial, for this reason (kept in the manifest).
    Redo(String),
    /// Stop here (resumable).
    Stop,
}

/// How a trial's session ended, as the runner reports it.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialOutcome {
    /// `goal`, `duration`, `interrupted`, `participant-done`, `device-silent`, …
    pub ended_by: EndReason,
    /// Ticks recorded.
    pub ticks: u64,
    /// Session time at the end, s.
    pub duration_s: f64,
    /// Goal reached.
    pub goal_reached: bool,
    /// Plans made.
    pub plans: u64,
}

impl TrialOutcome {
    /// Ctrl-C ended it.
    pub fn interrupted(&self) -> bool {
        self.ended_by == EndReason::Interrupted
    }

    /// The device failed (`device-silent`, `device-invalid`).
    pub fn device_failed(&self) -> bool {
        self.ended_by.is_device_failure()
    }
}

/// One trial to run.
#[derive(Clone, Debug)]
pub struct TrialRun<'a> {
    /// The planned trial.
    pub trial: &'a PlannedTrial,
    /// Its condition.
    pub condition: &'a Condition,
    /// The recording to write.
    pub record: &'a Path,
    /// Labels for the recording (study, digest, participant, condition, trial, …).
    pub labels: TrialLabels,
    /// Trials in the sequence.
    pub total: usize,
}

/// Runs one trial (records its session).
pub trait TrialRunner {
    /// Runs `t` to its end and reports how it ended; an error leaves the trial interrupted.
    fn run(&mut self, t: &TrialRun<'_>) -> Result<TrialOutcome, BoxError>;

    /// Told after the manifest recorded the trial; `more`: another trial follows now.
    fn ended(&mut self, outcome: &TrialOutcome, more: bool) {
        let _ = (outcome, more);
    }
}

/// What the runner tells the experimenter.
#[derive(Clone, Debug, PartialEq)]
pub enum StudyEvent<'a> {
    /// A previous folder was moved aside (`--force`).
    Replaced {
        /// Why it could not be resumed.
        why: &'a str,
        /// Where it is now.
        to: &'a Path,
    },
    /// A trial left unfinished by an earlier run will be run again.
    Rerun {
        /// Its index.
        index: u32,
        /// The runner died during it (else: interrupted).
        crashed: bool,
        /// Its partial recording's new name.
        kept_as: Option<&'a str>,
    },
    /// A finished trial is redone; its recording is kept as `kept_as`.
    Redo {
        /// Its index.
        index: u32,
        /// New name of its recording.
        kept_as: &'a str,
    },
    /// The device failed: the trial is offered again.
    DeviceFailed {
        /// The trial.
        trial: &'a PlannedTrial,
        /// How it ended.
        outcome: &'a TrialOutcome,
        /// New name of the attempt's recording.
        kept_as: &'a str,
    },
    /// A trial ended and is recorded.
    TrialEnded {
        /// The trial.
        trial: &'a PlannedTrial,
        /// How it ended.
        outcome: &'a TrialOutcome,
        /// Its recording.
        record: &'a Path,
    },
}

/// Asks and tells the experimenter.
pub trait Operator {
    /// What to do before `next` (its condition's `instructions` to read out).
    fn ask(&mut self, m: &Manifest, next: &PlannedTrial, instructions: &str) -> Answer;

    /// Something happened.
    fn tell(&mut self, event: &StudyEvent<'_>);
}

/// Why a study could not be run.
#[derive(Debug, thiserror::Error)]
pub enum StudyRunError {
    /// The study file or the participant id.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// The manifest could not be read or written.
    #[error(transparent)]
    Manifest(#[from] ManifestError),
    /// A file could not be created, moved or synced.
    #[error("{what} {path}: {source}")]
    Io {
        /// What was done.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// Why it failed.
        #[source]
        source: std::io::Error,
    },
    /// The participant's folder cannot be resumed (and `force` was not given).
    #[error(
        "{0}. Nothing was changed; --force starts the participant over (the old folder is kept, renamed)"
    )]
    CannotResume(String),
    /// The manifest names a condition the study does not have.
    #[error("condition '{0}' of the manifest is not in the study")]
    UnknownCondition(String),
    /// The study gives the participant no trial.
    #[error("study '{study}' plans no trial for participant {participant}")]
    EmptySequence {
        /// Study id.
        study: String,
        /// Participant.
        participant: String,
    },
    /// A trial's session could not be run (the trial is left interrupted, resumable).
    #[error("trial {index} ({condition}) failed: {source}")]
    Trial {
        /// Its index.
        index: u32,
        /// Its condition.
        condition: String,
        /// Why.
        #[source]
        source: BoxError,
    },
}

fn io<'p>(what: &'static str, path: &'p Path) -> impl FnOnce(std::io::Error) -> StudyRunError + 'p {
    move |source| StudyRunError::Io {
        what,
        path: path.to_path_buf(),
        source,
    }
}

/// Where and for whom a sequence runs.
#[derive(Clone, Debug)]
pub struct StudyRunConfig<'a> {
    /// Participant id.
    pub participant: &'a str,
    /// Device name recorded in the manifest (`sim`, `udp`, `web`).
    pub device: &'a str,
    /// Root folder of the recordings (the participant's folder is `root/<study>/<id>`).
    pub root: &'a Path,
    /// Start over when the folder cannot be resumed (the old one is kept, renamed).
    pub force: bool,
    /// The wall clock, seconds since the Unix epoch (this crate reads none itself).
    pub now_unix_s: fn() -> u64,
}

/// How a run of the sequence stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StudyStop {
    /// Every trial is finished.
    Complete,
    /// The operator stopped before a trial.
    ByOperator,
    /// Ctrl-C ended a trial (it will be run again).
    Interrupted,
}

/// What a run of the sequence did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StudyRunOutcome {
    /// How it stopped.
    pub stop: StudyStop,
    /// Trials finished (all runs).
    pub finished: usize,
    /// Trials in the sequence.
    pub total: usize,
    /// The participant's folder.
    pub dir: PathBuf,
}

/// A participant's sequence, opened (resumed or new) and ready to run.
#[derive(Debug)]
pub struct StudyRunner<'s> {
    study: &'s Study,
    participant: String,
    dir: PathBuf,
    manifest: Manifest,
    now: fn() -> u64,
}

impl<'s> StudyRunner<'s> {
    /// Opens the participant's folder: a new manifest, or the one there if it belongs to the
    /// same study file and sequence (else refused, or moved aside with `force`); trials an
    /// earlier run left unfinished are set aside to be run again.
    pub fn open(
        study: &'s Study,
        cfg: &StudyRunConfig<'_>,
        op: &mut dyn Operator,
    ) -> Result<StudyRunner<'s>, StudyRunError> {
        study.check_participant(cfg.participant)?;
        let sequence = study.sequence(cfg.participant)?;
        if sequence.is_empty() {
            return Err(StudyRunError::EmptySequence {
                study: study.id.clone(),
                participant: cfg.participant.to_string(),
            });
        }
        let dir = cfg.root.join(&study.id).join(cfg.participant);
        let manifest = open_manifest(study, cfg, &sequence, &dir, op)?;
        std::fs::create_dir_all(&dir).map_err(io("cannot create", &dir))?;
        let mut runner = StudyRunner {
            study,
            participant: cfg.participant.to_string(),
            dir,
            manifest,
            now: cfg.now_unix_s,
        };
        runner.set_aside_unfinished(op)?;
        Ok(runner)
    }

    /// The manifest as it stands.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// The participant's folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn save(&mut self) -> Result<(), StudyRunError> {
        let path = self.dir.join(manifest::MANIFEST_FILE_NAME);
        Ok(self.manifest.save(&path, (self.now)())?)
    }

    /// Trials left `running` (the runner died) or `interrupted` (Ctrl-C) are run again from
    /// scratch; their recordings are kept as `<nn>-<condition>.partial-N.mcap`.
    fn set_aside_unfinished(&mut self, op: &mut dyn Operator) -> Result<(), StudyRunError> {
        let stale: Vec<u32> = (self.manifest.trials.iter())
            .filter(|t| t.status != TrialStatus::Finished)
            .map(|t| t.index)
            .collect();
        for index in stale {
            let Some(rec) = self.manifest.take_record(index) else {
                continue;
            };
            let crashed = rec.status == TrialStatus::Running;
            let kept_as = move_aside(&self.dir, &rec.file, "partial")?;
            op.tell(&StudyEvent::Rerun {
                index,
                crashed,
                kept_as: kept_as.as_deref(),
            });
            if let Some(file) = kept_as {
                let reason = if crashed { "crashed" } else { "interrupted" };
                self.manifest.discarded.push(Discarded {
                    index,
                    file,
                    reason: reason.to_string(),
                    record: Some(rec),
                });
            }
        }
        self.save()
    }

    /// Runs the trials left, asking `op` before each; stops when all are finished, when the
    /// operator says so, or on Ctrl-C (a trial that ended `interrupted`).
    pub fn run(
        &mut self,
        trials: &mut dyn TrialRunner,
        op: &mut dyn Operator,
    ) -> Result<StudyRunOutcome, StudyRunError> {
        let stop = loop {
            let Some(next) = self.manifest.next_unfinished().cloned() else {
                break StudyStop::Complete;
            };
            let cond = self
                .study
                .condition(&next.condition)
                .ok_or_else(|| StudyRunError::UnknownCondition(next.condition.clone()))?;
            match op.ask(&self.manifest, &next, &cond.instructions) {
                Answer::Start => {}
                Answer::Stop => break StudyStop::ByOperator,
                Answer::Redo(reason) => {
                    self.redo_last(reason, op)?;
                    continue;
                }
            }
            let (outcome, failed_as) = self.run_one(&next, cond, trials)?;
            if let Some(kept_as) = &failed_as {
                op.tell(&StudyEvent::DeviceFailed {
                    trial: &next,
                    outcome: &outcome,
                    kept_as,
                });
                continue;
            }
            let record = self.dir.join(&next.file);
            op.tell(&StudyEvent::TrialEnded {
                trial: &next,
                outcome: &outcome,
                record: &record,
            });
            if outcome.interrupted() {
                break StudyStop::Interrupted;
            }
        };
        Ok(StudyRunOutcome {
            stop,
            finished: self.manifest.finished(),
            total: self.manifest.sequence.len(),
            dir: self.dir.clone(),
        })
    }

    /// Sets the last finished trial aside (`.redo-N.mcap`) so that it is run again.
    fn redo_last(&mut self, reason: String, op: &mut dyn Operator) -> Result<(), StudyRunError> {
        let Some(last) = self.manifest.last_finished().map(|l| l.index) else {
            return Ok(());
        };
        let Some(rec) = self.manifest.take_record(last) else {
            return Ok(());
        };
        let file = move_aside(&self.dir, &rec.file, "redo")?.unwrap_or_default();
        op.tell(&StudyEvent::Redo {
            index: last,
            kept_as: &file,
        });
        self.manifest.discarded.push(Discarded {
            index: last,
            file,
            reason,
            record: Some(rec),
        });
        self.save()
    }

    /// The record of `next` as it starts.
    fn start_record(&mut self, next: &PlannedTrial) -> Result<TrialRecord, StudyRunError> {
        // A recording without a finished record (e.g. left by hand) is never overwritten.
        if let Some(file) = move_aside(&self.dir, &next.file, "partial")? {
            self.manifest.discarded.push(Discarded {
                index: next.index,
                file,
                reason: "stale".into(),
                record: None,
            });
        }
        let rec = TrialRecord {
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
            started_unix_s: (self.now)(),
            ended_unix_s: None,
        };
        self.manifest.set_record(rec.clone());
        self.save()?;
        Ok(rec)
    }

    /// The study labels of `next`'s recording.
    fn labels(&self, next: &PlannedTrial) -> TrialLabels {
        TrialLabels {
            study: Some(self.study.id.clone()),
            study_digest: Some(self.study.digest.clone()),
            participant: Some(self.participant.clone()),
            condition: Some(next.condition.clone()),
            trial: Some(next.index),
            repetition: Some(next.repetition),
            practice: Some(next.practice),
        }
    }

    /// Runs `next` and records how it went; with the new name of its recording when the
    /// device failed (the trial is then offered again).
    fn run_one(
        &mut self,
        next: &PlannedTrial,
        cond: &Condition,
        trials: &mut dyn TrialRunner,
    ) -> Result<(TrialOutcome, Option<String>), StudyRunError> {
        let mut rec = self.start_record(next)?;
        let record = self.dir.join(&next.file);
        let run = TrialRun {
            trial: next,
            condition: cond,
            record: &record,
            labels: self.labels(next),
            total: self.manifest.sequence.len(),
        };
        let result = trials.run(&run);
        rec.ended_unix_s = Some((self.now)());
        let outcome = match result {
            Ok(o) => o,
            Err(source) => {
                rec.status = TrialStatus::Interrupted;
                rec.ended_by = Some(TrialEnd::Error(source.to_string()));
                self.manifest.set_record(rec);
                self.save()?;
                return Err(StudyRunError::Trial {
                    index: next.index,
                    condition: next.condition.clone(),
                    source,
                });
            }
        };
        self.finish_record(rec, &record, &outcome)?;
        let failed_as = if outcome.device_failed() {
            self.discard_device_failure(next, &outcome)?
        } else {
            None
        };
        self.save()?;
        let more = self.manifest.next_unfinished().is_some() && !outcome.interrupted();
        trials.ended(&outcome, more);
        Ok((outcome, failed_as))
    }

    /// Fills `rec` from the outcome once the recording is on disk: the file synced, then its
    /// folder, so that the manifest never names a file that is not complete.
    fn finish_record(
        &mut self,
        mut rec: TrialRecord,
        record: &Path,
        outcome: &TrialOutcome,
    ) -> Result<(), StudyRunError> {
        let bytes = std::fs::read(record).map_err(io("cannot read back", record))?;
        std::fs::File::open(record)
            .and_then(|f| f.sync_all())
            .map_err(io("cannot sync", record))?;
        tandem_recording::sync_dir(&self.dir).map_err(io("cannot sync", &self.dir))?;
        rec.ticks = outcome.ticks;
        rec.duration_s = outcome.duration_s;
        rec.goal_reached = outcome.goal_reached;
        rec.ended_by = Some(TrialEnd::Ended(outcome.ended_by.clone()));
        rec.sha256 = Some(manifest::sha256_hex(&bytes));
        rec.status = if outcome.interrupted() {
            TrialStatus::Interrupted
        } else {
            TrialStatus::Finished
        };
        self.manifest.set_record(rec);
        Ok(())
    }

    /// The device gave up (the page closed or reloaded, a UDP device went silent): the
    /// attempt is kept aside and the same trial is run again, never counted.
    fn discard_device_failure(
        &mut self,
        next: &PlannedTrial,
        outcome: &TrialOutcome,
    ) -> Result<Option<String>, StudyRunError> {
        let Some(rec) = self.manifest.take_record(next.index) else {
            return Ok(None);
        };
        let file = move_aside(&self.dir, &rec.file, "device-failure")?.unwrap_or_default();
        self.manifest.discarded.push(Discarded {
            index: next.index,
            file: file.clone(),
            reason: outcome.ended_by.to_string(),
            record: Some(rec),
        });
        Ok(Some(file))
    }
}

/// Loads the participant's manifest, or starts a new one; applies `force`.
fn open_manifest(
    study: &Study,
    cfg: &StudyRunConfig<'_>,
    sequence: &[PlannedTrial],
    dir: &Path,
    op: &mut dyn Operator,
) -> Result<Manifest, StudyRunError> {
    let mpath = dir.join(manifest::MANIFEST_FILE_NAME);
    let fresh = || {
        Manifest::new(
            study,
            cfg.participant,
            cfg.device,
            sequence.to_vec(),
            (cfg.now_unix_s)(),
        )
    };
    if !mpath.exists() {
        return Ok(fresh());
    }
    match resumable(study, cfg.participant, sequence, &mpath) {
        Ok(mut m) => {
            m.device = cfg.device.to_string();
            Ok(m)
        }
        Err(why) if cfg.force => {
            let to = set_aside(dir)?;
            op.tell(&StudyEvent::Replaced { why: &why, to: &to });
            Ok(fresh())
        }
        Err(why) => Err(StudyRunError::CannotResume(why)),
    }
}

/// The manifest at `mpath` if the participant can go on with it, else why not.
fn resumable(
    study: &Study,
    participant: &str,
    sequence: &[PlannedTrial],
    mpath: &Path,
) -> Result<Manifest, String> {
    let m = Manifest::load(mpath).map_err(|e| e.to_string())?;
    let at = mpath.display();
    if m.study != study.id || m.participant != participant {
        return Err(format!(
            "{at} belongs to study '{}', participant '{}'",
            m.study, m.participant
        ));
    }
    if m.study_digest != study.digest {
        return Err(format!(
            "the study file {} changed since participant {participant} started (manifest {at}); \
             the recorded trials followed the old protocol",
            study.file.display()
        ));
    }
    if m.sequence != sequence {
        return Err(format!(
            "the planned sequence of participant {participant} differs from the one in {at} \
             (a different Tandem version?)"
        ));
    }
    if m.complete {
        return Err(format!(
            "participant {participant} already finished study '{}' ({} trials in {})",
            study.id,
            m.sequence.len(),
            mpath.parent().unwrap_or(Path::new(".")).display()
        ));
    }
    Ok(m)
}

/// Moves an existing participant folder aside as `<participant>.replaced-N`.
fn set_aside(dir: &Path) -> Result<PathBuf, StudyRunError> {
    let name = dir
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let parent = dir.parent().unwrap_or(Path::new("."));
    let to = (1..)
        .map(|n| parent.join(format!("{name}.replaced-{n}")))
        .find(|p| !p.exists())
        .unwrap_or_else(|| parent.join(format!("{name}.replaced")));
    std::fs::rename(dir, &to).map_err(io("cannot move aside", dir))?;
    Ok(to)
}

/// Moves `file` (in `dir`) aside as `<stem>.<tag>-N.mcap` if it exists; returns the new name.
fn move_aside(dir: &Path, file: &str, tag: &str) -> Result<Option<String>, StudyRunError> {
    let p = dir.join(file);
    if !p.exists() {
        return Ok(None);
    }
    let to = manifest::aside_name(dir, file, tag);
    std::fs::rename(&p, &to).map_err(io("cannot move aside", &p))?;
    tandem_recording::sync_dir(dir).map_err(io("cannot sync", dir))?;
    Ok(to.file_name().map(|s| s.to_string_lossy().to_string()))
}
