//! The StudyRunner's transitions with a fake trial runner and a scripted operator: every
//! path of a participant's sequence (finished, interrupted and resumed, crashed and resumed,
//! device failure re-run, redo with its reason, stop and resume, a failing session, a
//! folder that cannot be resumed) without a session or a terminal.
#![allow(clippy::unwrap_used, missing_docs)]

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use tandem_recording::EndReason;
use tandem_study::BoxError;
use tandem_study::{
    Answer, Manifest, Operator, PlannedTrial, Study, StudyEvent, StudyRunConfig, StudyRunError,
    StudyRunner, StudyStop, TrialEnd, TrialOutcome, TrialRun, TrialRunner, TrialStatus,
};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tandem-study-runner-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A two-condition study, one trial each, no practice.
fn study(dir: &Path) -> Study {
    let scene = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../experiments/scenes/env1.toml")
        .canonicalize()
        .unwrap();
    let cond = |name: &str| {
        format!(
            "[[conditions]]\nname = \"{name}\"\nscene = \"{}\"\nobject = \"cube\"\n",
            scene.display()
        )
    };
    let text = format!(
        "id = \"s\"\nparticipants = \"^P[0-9]{{2}}$\"\ntrials_per_condition = 1\norder = \"fixed\"\n\
         duration = 5\n\n{}\n{}",
        cond("firm"),
        cond("soft")
    );
    let p = dir.join("s.toml");
    std::fs::write(&p, text).unwrap();
    Study::load(&p).unwrap()
}

fn now() -> u64 {
    1_700_000_000
}

fn cfg<'a>(root: &'a Path, participant: &'static str, force: bool) -> StudyRunConfig<'a> {
    StudyRunConfig {
        participant,
        device: "udp",
        root,
        force,
        now_unix_s: now,
    }
}

/// Runs trials by writing their recording and giving the next scripted end reason (`goal`
/// when the script is empty); `"error"` fails the session.
#[derive(Default)]
struct Fake {
    ends: VecDeque<&'static str>,
    ran: Vec<u32>,
    told_more: Vec<bool>,
}

impl TrialRunner for Fake {
    fn run(&mut self, t: &TrialRun<'_>) -> Result<TrialOutcome, BoxError> {
        self.ran.push(t.trial.index);
        assert_eq!(t.labels.participant.as_deref(), Some("P01"));
        assert_eq!(t.labels.trial, Some(t.trial.index));
        let end = self.ends.pop_front().unwrap_or("goal");
        if end == "error" {
            return Err("the scene cannot be loaded".into());
        }
        std::fs::write(t.record, format!("recording of trial {}", t.trial.index)).unwrap();
        Ok(TrialOutcome {
            ended_by: EndReason::parse(end),
            ticks: 100 + u64::from(t.trial.index),
            duration_s: 0.5,
            goal_reached: end == "goal",
            plans: 1,
        })
    }

    fn ended(&mut self, _: &TrialOutcome, more: bool) {
        self.told_more.push(more);
    }
}

/// Answers from a script (`Start` when it is empty) and keeps what it was told.
#[derive(Default)]
struct Scripted {
    answers: VecDeque<Answer>,
    told: Vec<String>,
}

impl Operator for Scripted {
    fn ask(&mut self, _: &Manifest, _: &PlannedTrial, _: &str) -> Answer {
        self.answers.pop_front().unwrap_or(Answer::Start)
    }

    fn tell(&mut self, e: &StudyEvent<'_>) {
        self.told.push(match e {
            StudyEvent::Replaced { .. } => "replaced".to_string(),
            StudyEvent::Rerun { index, crashed, .. } => format!("rerun {index} crashed={crashed}"),
            StudyEvent::Redo { index, .. } => format!("redo {index}"),
            StudyEvent::DeviceFailed { trial, .. } => format!("device-failed {}", trial.index),
            StudyEvent::TrialEnded { trial, outcome, .. } => {
                format!("ended {} {}", trial.index, outcome.ended_by)
            }
        });
    }
}

fn manifest(root: &Path) -> Manifest {
    Manifest::load(&root.join("s/P01/study.json")).unwrap()
}

#[test]
fn a_sequence_runs_to_the_end_with_synced_recordings_and_their_digests() {
    let root = scratch("complete");
    let s = study(&root);
    let (mut fake, mut op) = (Fake::default(), Scripted::default());
    let mut r = StudyRunner::open(&s, &cfg(&root, "P01", false), &mut op).unwrap();
    let out = r.run(&mut fake, &mut op).unwrap();
    assert_eq!(
        (out.stop, out.finished, out.total),
        (StudyStop::Complete, 2, 2)
    );
    assert_eq!(fake.ran, [1, 2]);
    assert_eq!(fake.told_more, [true, false]);
    let m = manifest(&root);
    assert!(m.complete);
    assert_eq!(m.device, "udp");
    for t in &m.trials {
        assert_eq!(t.status, TrialStatus::Finished);
        assert_eq!(t.ended_by, Some(TrialEnd::Ended(EndReason::Goal)));
        assert_eq!(t.ticks, 100 + u64::from(t.index));
        let bytes = std::fs::read(root.join("s/P01").join(&t.file)).unwrap();
        assert_eq!(
            t.sha256.as_deref(),
            Some(tandem_study::sha256_hex(&bytes).as_str())
        );
    }
    // A finished participant is not run again.
    let again = StudyRunner::open(&s, &cfg(&root, "P01", false), &mut op).unwrap_err();
    assert!(
        matches!(again, StudyRunError::CannotResume(ref why) if why.contains("already finished"))
    );
}

#[test]
fn an_interrupted_trial_stops_the_study_and_is_run_again_on_resume() {
    let root = scratch("interrupted");
    let s = study(&root);
    let mut op = Scripted::default();
    let mut fake = Fake {
        ends: VecDeque::from(["goal", "interrupted"]),
        ..Fake::default()
    };
    let mut r = StudyRunner::open(&s, &cfg(&root, "P01", false), &mut op).unwrap();
    let out = r.run(&mut fake, &mut op).unwrap();
    assert_eq!((out.stop, out.finished), (StudyStop::Interrupted, 1));
    assert_eq!(
        fake.told_more,
        [true, false],
        "no next trial is announced after Ctrl-C"
    );
    let m = manifest(&root);
    assert_eq!(m.record(2).unwrap().status, TrialStatus::Interrupted);
    assert_eq!(
        m.record(2).unwrap().ticks,
        102,
        "the interrupted trial's ticks are kept"
    );
    let mut op = Scripted::default();
    let mut fake = Fake::default();
    let mut r = StudyRunner::open(&s, &cfg(&root, "P01", false), &mut op).unwrap();
    assert_eq!(op.told, ["rerun 2 crashed=false"]);
    let out = r.run(&mut fake, &mut op).unwrap();
    assert_eq!((out.stop, out.finished), (StudyStop::Complete, 2));
    assert_eq!(fake.ran, [2]);
    let m = manifest(&root);
    assert_eq!(m.discarded.len(), 1);
    assert_eq!(m.discarded[0].reason, "interrupted");
    assert!(root.join("s/P01").join(&m.discarded[0].file).exists());
    assert!(m.complete);
}

#[test]
fn a_trial_left_running_by_a_dead_runner_is_set_aside_as_crashed() {
    let root = scratch("crashed");
    let s = study(&root);
    let mut op = Scripted::default();
    let mut fake = Fake {
        ends: VecDeque::from(["goal", "error"]),
        ..Fake::default()
    };
    let mut r = StudyRunner::open(&s, &cfg(&root, "P01", false), &mut op).unwrap();
    let e = r.run(&mut fake, &mut op).unwrap_err();
    assert!(matches!(e, StudyRunError::Trial { index: 2, .. }), "{e}");
    assert!(e.to_string().contains("the scene cannot be loaded"), "{e}");
    let mpath = root.join("s/P01/study.json");
    let m = Manifest::load(&mpath).unwrap();
    let t2 = m.record(2).unwrap();
    assert_eq!(t2.status, TrialStatus::Interrupted);
    let Some(TrialEnd::Error(message)) = &t2.ended_by else {
        panic!("{:?}", t2.ended_by);
    };
    assert!(message.contains("the scene cannot be loaded"), "{message}");
    let written = std::fs::read_to_string(&mpath).unwrap();
    assert!(written.contains("\"ended_by\": \"error: "), "{written}");
    // Now as a runner killed mid-trial leaves it: `running`, a partial file.
    let text = std::fs::read_to_string(&mpath)
        .unwrap()
        .replace("\"interrupted\"", "\"running\"");
    std::fs::write(&mpath, text).unwrap();
    std::fs::write(root.join("s/P01").join(&t2.file), "half a recording").unwrap();
    let mut op = Scripted::default();
    let mut r = StudyRunner::open(&s, &cfg(&root, "P01", false), &mut op).unwrap();
    assert_eq!(op.told, ["rerun 2 crashed=true"]);
    r.run(&mut Fake::default(), &mut op).unwrap();
    let m = manifest(&root);
    assert_eq!(m.discarded[0].reason, "crashed");
    assert!(m.complete);
}

#[test]
fn a_device_failure_is_kept_aside_and_the_same_trial_offered_again() {
    let root = scratch("device");
    let s = study(&root);
    let mut op = Scripted::default();
    let mut fake = Fake {
        ends: VecDeque::from(["device-silent", "participant-done"]),
        ..Fake::default()
    };
    let mut r = StudyRunner::open(&s, &cfg(&root, "P01", false), &mut op).unwrap();
    let out = r.run(&mut fake, &mut op).unwrap();
    assert_eq!(out.stop, StudyStop::Complete);
    assert_eq!(fake.ran, [1, 1, 2]);
    assert_eq!(
        op.told,
        [
            "device-failed 1",
            "ended 1 participant-done",
            "ended 2 goal"
        ]
    );
    let m = manifest(&root);
    assert_eq!(m.discarded.len(), 1);
    assert_eq!(m.discarded[0].reason, "device-silent");
    assert!(
        m.discarded[0].file.contains("device-failure"),
        "{}",
        m.discarded[0].file
    );
    assert_eq!(
        m.record(1).unwrap().ended_by,
        Some(TrialEnd::Ended(EndReason::ParticipantDone))
    );
    assert_eq!(m.record(1).unwrap().status, TrialStatus::Finished);
}

#[test]
fn a_redo_sets_the_last_trial_aside_with_its_reason_and_stop_resumes_later() {
    let root = scratch("redo");
    let s = study(&root);
    let mut op = Scripted {
        answers: VecDeque::from([
            Answer::Start,
            Answer::Redo("redo: the participant sneezed".into()),
            Answer::Start,
            Answer::Stop,
        ]),
        ..Scripted::default()
    };
    let mut fake = Fake::default();
    let mut r = StudyRunner::open(&s, &cfg(&root, "P01", false), &mut op).unwrap();
    let out = r.run(&mut fake, &mut op).unwrap();
    assert_eq!((out.stop, out.finished), (StudyStop::ByOperator, 1));
    assert_eq!(fake.ran, [1, 1]);
    let m = manifest(&root);
    assert_eq!(m.discarded[0].reason, "redo: the participant sneezed");
    assert!(!m.complete);
    let mut r = StudyRunner::open(&s, &cfg(&root, "P01", false), &mut op).unwrap();
    let out = r.run(&mut fake, &mut op).unwrap();
    assert_eq!((out.stop, out.finished), (StudyStop::Complete, 2));
}

#[test]
fn a_folder_of_another_participant_is_refused_unless_forced() {
    let root = scratch("refused");
    let s = study(&root);
    let mut op = Scripted::default();
    StudyRunner::open(&s, &cfg(&root, "P01", false), &mut op)
        .unwrap()
        .run(&mut Fake::default(), &mut op)
        .unwrap();
    let mpath = root.join("s/P01/study.json");
    let text = std::fs::read_to_string(&mpath)
        .unwrap()
        .replace("\"P01\"", "\"P02\"");
    std::fs::write(&mpath, text).unwrap();
    let e = StudyRunner::open(&s, &cfg(&root, "P01", false), &mut op).unwrap_err();
    assert!(
        matches!(e, StudyRunError::CannotResume(ref why) if why.contains("participant 'P02'")),
        "{e}"
    );
    let mut op = Scripted::default();
    let r = StudyRunner::open(&s, &cfg(&root, "P01", true), &mut op).unwrap();
    assert_eq!(op.told, ["replaced"]);
    assert!(r.manifest().trials.is_empty());
    assert!(root.join("s/P01.replaced-1/study.json").exists());
}
