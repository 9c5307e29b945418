//! Trial control over UDP (protocol version 2, docs/device-protocol.md), through the real
//! binary: a device that says hello is told the trial (study, participant, condition,
//! instructions, start pose) and its end; its buttons end the trial (done, give up) on a
//! press, not on a button still held; a version 1 device's buttons are only recorded.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::process::Child;
use tandem_device::buttons;

fn start_run(rec: &std::path::Path, extra: &[&str]) -> (Child, String) {
    let mut cmd = tandem();
    cmd.args(["run", "--quiet", "--device", "udp", "--bind", "127.0.0.1:0"])
        .args(extra)
        .arg("--record")
        .arg(rec);
    spawn_listening(&mut cmd, "udp://")
}

#[test]
fn a_device_that_says_hello_gets_the_trial_and_its_end_and_done_ends_it() {
    let d = tmp("trial-control-done");
    let rec = d.join("done.mcap");
    let (child, addr) = start_run(&rec, &["--duration", "60"]);
    let mut dev = Dev::new(&addr);
    let trial = dev.hello();
    assert_eq!((trial.trial, trial.trials, trial.protocol), (1, 1, 2));
    assert_eq!(trial.object, "cube");
    assert_eq!(trial.rate_hz, 1000.0);
    let at = trial.start.position;
    // A second hello before the first pose gets the same trial again.
    assert_eq!(dev.hello(), trial);
    for _ in 0..200 {
        dev.pose(at, 0).unwrap();
    }
    // The press is a pose like any other (answered, recorded); then the trial ends.
    dev.pose(at, buttons::DONE).unwrap();
    let end = dev.answer().unwrap_err();
    assert_eq!(end.reason, "participant-done");
    assert_eq!((end.trial, end.ticks, end.more), (1, 201, false));
    assert!((end.duration_s - 0.2).abs() < 1e-9, "{end:?}");
    // Sent three times, equal.
    for _ in 0..2 {
        assert_eq!(dev.end_of(&dev.recv()), end);
    }
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    assert!(ok(&out).contains("ended by participant-done"));
    let e = session_end(&rec);
    assert_eq!(e["ended_by"], "participant-done");
    assert_eq!(e["ticks"], "201");
    assert_eq!(e["bridge.end_sent"], "3");
    assert_eq!(e["bridge.trial_sent"], "2");
    assert_eq!(e["bridge.clock_offset_ns"], "40001000000");
    let rep = tandem_replay::replay_file(&rec, &Default::default()).unwrap();
    assert!(rep.bit_identical, "{}", rep.to_markdown());
}

#[test]
fn a_button_held_from_before_does_nothing_until_released_and_give_up_ends_it() {
    let d = tmp("trial-control-held");
    let rec = d.join("held.mcap");
    let (child, addr) = start_run(&rec, &["--duration", "60"]);
    let mut dev = Dev::new(&addr);
    let at = dev.hello().start.position;
    for _ in 0..50 {
        dev.pose(at, buttons::DONE).unwrap();
    }
    for _ in 0..10 {
        dev.pose(at, buttons::PAUSE).unwrap();
    }
    dev.pose(at, buttons::GIVE_UP).unwrap();
    let end = dev.answer().unwrap_err();
    assert_eq!(
        (end.reason.as_str(), end.ticks),
        ("participant-gave-up", 61)
    );
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    assert_eq!(session_end(&rec)["ended_by"], "participant-gave-up");
}

#[test]
fn a_version_1_device_s_buttons_are_only_recorded() {
    let d = tmp("trial-control-v1");
    let rec = d.join("v1.mcap");
    let (child, addr) = start_run(&rec, &["--duration", "0.1"]);
    let mut dev = Dev::new(&addr);
    let at = [0.6, 3.2, 1.0];
    let mut ended = None;
    for k in 0..200 {
        let pressed = if k % 2 == 0 { 0 } else { buttons::DONE };
        if let Err(e) = dev.pose(at, pressed) {
            ended = Some(e);
            break;
        }
        if dev.seq == 101 {
            break;
        }
    }
    assert!(
        ended.is_none(),
        "a version 1 device is never sent an end message"
    );
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let e = session_end(&rec);
    assert_eq!(e["ended_by"], "duration");
    assert_eq!(e["bridge.end_sent"], "0");
    let mut r = tandem_recording::SessionReader::open(&rec).unwrap();
    let mut pressed = 0;
    while let Some(t) = r.next_tick().unwrap() {
        pressed += u32::from(t.input.is_some_and(|i| i.buttons == buttons::DONE));
    }
    assert!(pressed >= 50, "the buttons are recorded: {pressed}");
}

#[test]
fn a_study_tells_the_device_its_study_participant_condition_and_instructions() {
    let d = tmp("trial-control-study");
    let study = d.join("study.toml");
    std::fs::write(
        &study,
        format!(
            r#"id = "ctl-study"
participants = "^P[0-9]{{2}}$"
trials_per_condition = 1
order = "fixed"
duration = 30

[[conditions]]
name = "guided"
scene = "{}"
object = "cube"
instructions = "Bring the cube to the green box, then press Done."
"#,
            repo().join("experiments/scenes/env1.toml").display()
        ),
    )
    .unwrap();
    let mut cmd = tandem();
    cmd.args(["study", "run"])
        .arg(&study)
        .args(["--participant", "P01", "--unattended", "--device", "udp"])
        .args(["--bind", "127.0.0.1:0", "--recordings"])
        .arg(d.join("recordings"));
    let (child, addr) = spawn_listening(&mut cmd, "udp://");
    let mut dev = Dev::new(&addr);
    let trial = dev.hello();
    assert_eq!(trial.study.as_deref(), Some("ctl-study"));
    assert_eq!(trial.participant.as_deref(), Some("P01"));
    assert_eq!(trial.condition.as_deref(), Some("guided"));
    assert_eq!(
        trial.instructions,
        "Bring the cube to the green box, then press Done."
    );
    assert_eq!((trial.trial, trial.trials, trial.practice), (1, 1, false));
    let at = trial.start.position;
    dev.pose(at, 0).unwrap();
    dev.pose(at, buttons::DONE).unwrap();
    let end = dev.answer().unwrap_err();
    assert_eq!((end.reason.as_str(), end.more), ("participant-done", false));
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let pdir = d.join("recordings/ctl-study/P01");
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(pdir.join("study.json")).unwrap()).unwrap();
    assert_eq!(m["trials"][0]["status"], "finished", "{m}");
    assert_eq!(m["trials"][0]["ended_by"], "participant-done", "{m}");
}
