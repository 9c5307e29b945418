//! Issue 35's lab scenario end to end, through the real binary: a two-condition study with a
//! practice trial, one participant driven over UDP (trial control, version 2) who is
//! interrupted once by Ctrl-C and resumed, two simulated participants, then `study report`.
//! The manifest is checked after each step, and the report's numbers are checked against
//! what the UDP device did (path lengths it drove) and recomputed from the report's own
//! per-participant rows (paired differences).
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tandem_device::buttons;

fn write_study(dir: &Path) -> PathBuf {
    let scene = repo().join("experiments/scenes/env1.toml");
    let text = format!(
        "id = \"lab\"\nparticipants = \"^P[0-9]{{2}}$\"\ntrials_per_condition = 1\norder = \"fixed\"\n\
         condition_order = [\"guided\", \"unguided\"]\npractice = [\"guided\"]\nduration = 20\n\n\
         [[conditions]]\nname = \"guided\"\nscene = \"{s}\"\nobject = \"cube\"\n\
         instructions = \"Follow the arrow; press Done at the green box.\"\n\n\
         [[conditions]]\nname = \"unguided\"\nscene = \"{s}\"\nobject = \"cube\"\n\
         [conditions.config]\nguidance = false\n",
        s = scene.display()
    );
    let p = dir.join("lab.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn study_run(study: &Path, recs: &Path, participant: &str, udp: bool) -> std::process::Command {
    let mut cmd = tandem();
    cmd.args(["study", "run"])
        .arg(study)
        .args(["--participant", participant, "--unattended", "--recordings"])
        .arg(recs);
    if udp {
        cmd.args(["--device", "udp", "--bind", "127.0.0.1:0"]);
    }
    cmd
}

/// Drives the next trial from its start along +x, `steps` steps of `step` m, then presses
/// Done; returns the trial index.
fn drive(dev: &mut Dev, steps: u32, step: f64) -> u32 {
    let t = dev.hello();
    let [x, y, z] = t.start.position;
    for k in 0..=steps {
        let done = if k == steps { buttons::DONE } else { 0 };
        dev.pose([x + f64::from(k) * step, y, z], done).unwrap();
    }
    let end = dev.answer().unwrap_err();
    assert_eq!(
        (end.trial, end.reason.as_str()),
        (t.trial, "participant-done")
    );
    assert_eq!(end.ticks, u64::from(steps) + 1);
    t.trial
}

fn manifest(recs: &Path, who: &str) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(recs.join("lab").join(who).join("study.json")).unwrap())
        .unwrap()
}

fn read_csv(path: &Path) -> Vec<BTreeMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let head = r.headers().unwrap().clone();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            head.iter()
                .zip(rec.iter())
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

fn num(s: &str) -> f64 {
    s.parse().unwrap_or_else(|_| panic!("not a number: {s:?}"))
}

/// P01 over UDP: the practice and the guided trial finish (Done), the unguided one is cut
/// by Ctrl-C after 300 poses; the resumed run offers it again and it finishes.
fn run_udp_participant(study: &Path, recs: &Path) {
    let (child, addr) = spawn_listening(&mut study_run(study, recs, "P01", true), "udp://");
    let mut dev = Dev::new(&addr);
    assert_eq!(drive(&mut dev, 50, 0.001), 1);
    assert_eq!(drive(&mut dev, 200, 0.001), 2);
    let t = dev.hello();
    assert_eq!((t.trial, t.condition.as_deref()), (3, Some("unguided")));
    for _ in 0..300 {
        dev.pose(t.start.position, 0).unwrap();
    }
    let st = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{out:?}");
    let m = manifest(recs, "P01");
    assert_eq!(m["complete"], false, "{m}");
    assert_eq!(m["trials"][2]["status"], "interrupted", "{m}");
    assert_eq!(m["trials"][2]["ticks"], 300, "{m}");
    // Resumed: trial 3 again, from scratch, on the port of the new run.
    let (child, addr) = spawn_listening(&mut study_run(study, recs, "P01", true), "udp://");
    let mut dev = Dev::new(&addr);
    assert_eq!(drive(&mut dev, 150, 0.002), 3);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{out:?}");
}

#[test]
fn a_udp_participant_interrupted_and_resumed_and_two_simulated_ones_give_a_checked_report() {
    let d = tmp("udp-study-report");
    let study = write_study(&d);
    let recs = d.join("recordings");
    run_udp_participant(&study, &recs);
    let m = manifest(&recs, "P01");
    assert_eq!(m["complete"], true, "{m}");
    assert_eq!(m["device"], "udp");
    let trials = m["trials"].as_array().unwrap();
    assert_eq!(trials.len(), 3);
    for (t, ticks) in trials.iter().zip([51, 201, 151]) {
        assert_eq!(t["status"], "finished", "{t}");
        assert_eq!(t["ended_by"], "participant-done", "{t}");
        assert_eq!(t["ticks"], ticks, "{t}");
    }
    let discarded = m["discarded"].as_array().unwrap();
    assert_eq!(discarded.len(), 1, "{m}");
    assert_eq!(discarded[0]["index"], 3);
    assert_eq!(discarded[0]["reason"], "interrupted");
    assert_eq!(discarded[0]["record"]["ticks"], 300);
    for who in ["P02", "P03"] {
        let out = study_run(&study, &recs, who, false).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{out:?}");
    }

    let out_dir = d.join("report");
    let rep = tandem()
        .args(["study", "report"])
        .arg(&study)
        .arg("--recordings")
        .arg(&recs)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    let text = ok(&rep);
    assert!(text.contains("6 trials of 3 participants"), "{text}");
    check_report(&out_dir);
}

fn check_report(out: &Path) {
    let summary = read_csv(&out.join("summary.csv"));
    assert_eq!(
        summary.len(),
        6,
        "3 participants × 2 conditions, practice left out"
    );
    let cell = |who: &str, cond: &str| {
        summary
            .iter()
            .find(|r| r["participant"] == who && r["condition"] == cond)
            .unwrap_or_else(|| panic!("no row {who} {cond}"))
    };
    // The UDP participant's path lengths are what the device drove: 200 × 1 mm, 150 × 2 mm.
    let (g, u) = (cell("P01", "guided"), cell("P01", "unguided"));
    assert_eq!((g["device"].as_str(), g["trials"].as_str()), ("udp", "1"));
    assert!((num(&g["path_length_m_mean"]) - 0.2).abs() < 1e-9, "{g:?}");
    assert!((num(&u["path_length_m_mean"]) - 0.3).abs() < 1e-9, "{u:?}");
    assert_eq!(cell("P02", "guided")["device"], "sim");
    // Paired comparison of the simulated participants (devices are never pooled), recomputed
    // from their rows.
    let comps = read_csv(&out.join("comparisons.csv"));
    let row = comps
        .iter()
        .find(|r| r["device"] == "sim" && r["metric"] == "path_length_m")
        .expect("a sim path-length comparison");
    let diffs: Vec<f64> = ["P02", "P03"]
        .iter()
        .map(|p| {
            let a = num(&cell(p, &row["condition_a"])["path_length_m_mean"]);
            let b = num(&cell(p, &row["condition_b"])["path_length_m_mean"]);
            b - a
        })
        .collect();
    assert_eq!(row["n"], "2");
    let md = (diffs[0] + diffs[1]) / 2.0;
    assert!(
        (num(&row["mean_diff"]) - md).abs() <= 1e-5 * md.abs().max(1e-3),
        "{row:?} vs {md}"
    );
    assert!(
        !comps
            .iter()
            .any(|r| r["device"] == "udp" && r["n"] != "1" && r["n"] != "0")
    );
    // The practice trials and the interrupted attempt are excluded and listed.
    let excluded = read_csv(&out.join("excluded.csv"));
    let of = |who: &str, reason: &str| {
        excluded
            .iter()
            .filter(|r| r["participant"] == who && r["reason"] == reason)
            .count()
    };
    assert_eq!(
        (of("P01", "practice"), of("P01", "partial")),
        (1, 1),
        "{excluded:?}"
    );
    assert_eq!(of("P02", "practice"), 1);
    assert!(out.join("path_length_m.svg").exists());
}
