//! Closed-loop counterfactual replay (issue 16) from the real binary: the participant fitted
//! from a recording drives the stack again. With no change it reproduces the recorded trial;
//! a variant that should help (a cost model that plans the route the participant chose)
//! removes the re-plan and reaches the goal sooner; one that should hurt (no intent
//! re-planning: the planner never follows the participant) reaches it later; it is
//! deterministic, writes a normal recording marked as a counterfactual, and its digest for
//! the golden recording is pinned (`TANDEM_BLESS=1` to regenerate, with the reason).
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// `tandem replay REC --closed-loop [--config C] --report R.json [--out O]` → the report.
fn closed_loop(rec: &Path, dir: &Path, name: &str, config: Option<&str>, out: bool) -> Value {
    let report = dir.join(format!("{name}.json"));
    let mut cmd = tandem();
    cmd.arg("replay")
        .arg(rec)
        .arg("--closed-loop")
        .arg("--report")
        .arg(&report);
    if let Some(text) = config {
        let c = dir.join(format!("{name}.toml"));
        std::fs::write(&c, text).unwrap();
        cmd.arg("--config").arg(c);
    }
    if out {
        cmd.arg("--out").arg(dir.join(format!("{name}.mcap")));
    }
    ok(&cmd.output().unwrap());
    serde_json::from_slice(&std::fs::read(report).unwrap()).unwrap()
}

/// A full fig. 11 a trial: the operator prefers the narrow passage P6 and makes the session
/// re-plan through it.
fn fig11a(dir: &Path) -> PathBuf {
    let rec = dir.join("fig11a.mcap");
    let script = repo().join("experiments/scripts/env1-fig11a-narrow-passage.toml");
    sim_run(
        &rec,
        &["--duration", "60", "--script", script.to_str().unwrap()],
    );
    rec
}

fn time_to_goal(trial: &Value) -> f64 {
    trial["time_to_goal_s"].as_f64().unwrap()
}

#[test]
fn closed_loop_reproduces_helps_and_hurts_as_it_should() {
    let d = tmp("closed-loop");
    let rec = fig11a(&d);
    let same = closed_loop(&rec, &d, "same", None, true);
    let (r, c) = (&same["recorded"], &same["counterfactual"]);
    assert_eq!(r["replans"], 1, "{same}");
    assert_eq!(c["goal_reached"], true, "{same}");
    assert_eq!(c["topological_paths"], r["topological_paths"], "{same}");
    let rel = (time_to_goal(c) - time_to_goal(r)).abs() / time_to_goal(r);
    assert!(
        rel <= 0.1,
        "time to goal {} vs {}",
        time_to_goal(c),
        time_to_goal(r)
    );
    assert!(same["parting"].is_null(), "{}", same["parting"]);

    // Helps: very high places cost as much as high ones, so the planner takes the narrow
    // passage the participant wanted from the start.
    let help = closed_loop(
        &rec,
        &d,
        "help",
        Some("[planner.cost_model]\ncomplexity = [0.0, 0.5, 1.0, 1.0]\n"),
        false,
    );
    let c = &help["counterfactual"];
    assert_eq!(c["replans"], 0, "{help}");
    assert_eq!(c["topological_paths"][0][1], "P6", "{help}");
    assert!(time_to_goal(c) < time_to_goal(r), "{help}");
    assert!(!help["parting"].is_null());

    // Hurts: the session never re-plans from the participant's intent.
    let hurt = closed_loop(&rec, &d, "hurt", Some("intent_replanning = false\n"), false);
    let c = &hurt["counterfactual"];
    assert_eq!(c["replans"], 0, "{hurt}");
    assert!(time_to_goal(c) > time_to_goal(r), "{hurt}");
    assert!(
        c["time_exploring_s"].as_f64().unwrap() > r["time_exploring_s"].as_f64().unwrap(),
        "{hurt}"
    );

    // Deterministic, and the counterfactual is a normal recording naming its source.
    let again = closed_loop(&rec, &d, "again", None, false);
    assert_eq!(
        again["counterfactual"]["digest"],
        same["counterfactual"]["digest"]
    );
    let cf = d.join("same.mcap");
    let info = ok(&tandem()
        .arg("info")
        .arg(&cf)
        .arg("--json")
        .output()
        .unwrap());
    assert!(info.contains("fitted-participant"), "{info}");
    assert!(info.contains("counterfactual_of"), "{info}");
    let replay = tandem()
        .arg("replay")
        .arg(&cf)
        .arg("--require-identical")
        .output();
    ok(&replay.unwrap());
    #[cfg(feature = "viewer")]
    {
        let rrd = d.join("same.rrd");
        ok(&tandem()
            .arg("view")
            .arg(&cf)
            .arg("--save")
            .arg(&rrd)
            .output()
            .unwrap());
        assert!(std::fs::metadata(&rrd).unwrap().len() > 0);
    }
}

#[test]
fn pinned_counterfactual_of_the_golden_recording() {
    let d = tmp("closed-loop-golden");
    let golden = repo().join("recordings/golden/env1-fig11a.mcap");
    let rep = closed_loop(&golden, &d, "golden", None, false);
    let digest = rep["counterfactual"]["digest"]
        .as_str()
        .unwrap()
        .to_string();
    let path = repo().join("crates/tandem-cli/tests/golden/env1-fig11a-closed-loop.digest");
    if std::env::var_os("TANDEM_BLESS").is_some() {
        std::fs::write(&path, format!("{digest}\n")).unwrap();
    }
    let pinned = std::fs::read_to_string(&path)
        .unwrap_or_else(|_| panic!("missing {}; run with TANDEM_BLESS=1 once", path.display()));
    assert_eq!(
        digest,
        pinned.trim(),
        "the counterfactual of the golden recording changed"
    );
}

#[test]
fn seeded_runs_sample_the_bootstrap_and_the_report_shows_its_intervals() {
    let d = tmp("closed-loop-seeded-single");
    let golden = repo().join("recordings/golden/env1-fig11a.mcap");
    let o = tandem()
        .arg("replay")
        .arg(&golden)
        .arg("--closed-loop")
        .arg("--replays")
        .arg("3")
        .arg("--report")
        .arg(d.join("r.json"))
        .output()
        .unwrap();
    let md = ok(&o);
    assert!(
        md.contains("95 % bootstrap intervals (200 draws over"),
        "{md}"
    );
    assert!(
        md.contains("Over 4 seeded runs (noise seeds and the fit's bootstrap draws"),
        "{md}"
    );
    let v: Value = serde_json::from_slice(&std::fs::read(d.join("r.json")).unwrap()).unwrap();
    let b = &v["fit"]["fit"]["quality"]["bootstrap"];
    assert_eq!(b["draws"], 200, "{b}");
    let iv = &v["intervals"];
    assert_eq!(iv["runs"], 4, "{iv}");
    let lo = iv["path_length_m"]["lo"].as_f64().unwrap();
    let hi = iv["path_length_m"]["hi"].as_f64().unwrap();
    assert!(lo <= hi && lo > 0.0, "{iv}");
}

#[test]
fn closed_loop_of_what_cannot_be_fitted_is_an_error() {
    let d = tmp("closed-loop-bad");
    let rec = d.join("short.mcap");
    sim_run(&rec, &["--duration", "0.2"]);
    let o = tandem()
        .arg("replay")
        .arg(&rec)
        .arg("--closed-loop")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("too short to fit"), "{err}");
    // A variant the recorded configuration does not take is named, not a panic.
    let c = d.join("bad.toml");
    std::fs::write(&c, "[planner]\nforce_limit = -1.0\n").unwrap();
    let golden = repo().join("recordings/golden/env1-fig11a.mcap");
    let o = tandem()
        .arg("replay")
        .arg(&golden)
        .arg("--closed-loop")
        .arg("--config")
        .arg(&c)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("bad.toml:2"), "{err}");
}

/// `tandem replay DIR --closed-loop …` → (CSV, Markdown written next to it).
fn closed_loop_batch(dir: &Path, extra: &[&str], report: &Path) -> String {
    let mut cmd = tandem();
    cmd.arg("replay")
        .arg(dir)
        .arg("--closed-loop")
        .arg("--report")
        .arg(report);
    ok(&cmd.args(extra).output().unwrap())
}

#[test]
fn closed_loop_batches_by_condition_independent_of_threads_and_shards() {
    let d = tmp("closed-loop-batch");
    let recs = d.join("recs");
    std::fs::create_dir_all(&recs).unwrap();
    for (name, condition, seed) in [("a1", "A", "1"), ("a2", "A", "2"), ("b1", "B", "3")] {
        let rec = recs.join(format!("{name}.mcap"));
        let label = format!("condition={condition}");
        sim_run(
            &rec,
            &["--duration", "1.5", "--seed", seed, "--label", &label],
        );
    }
    let one = closed_loop_batch(&recs, &["--threads", "1"], &d.join("one.csv"));
    let two = closed_loop_batch(&recs, &["--threads", "2"], &d.join("two.csv"));
    let csv = std::fs::read_to_string(d.join("one.csv")).unwrap();
    assert_eq!(csv, std::fs::read_to_string(d.join("two.csv")).unwrap());
    assert_eq!(one.replace("one.csv", ""), two.replace("two.csv", ""));
    assert_eq!(csv.lines().count(), 4, "{csv}");
    assert!(
        csv.lines().nth(1).unwrap().contains("a1.mcap,A,,ok,true,,"),
        "the operator's own fit is reliable: {csv}"
    );
    assert!(
        csv.lines()
            .next()
            .unwrap()
            .contains(",time_to_goal_counterfactual_lo_s,"),
        "{csv}"
    );
    let md = std::fs::read_to_string(d.join("one.md")).unwrap();
    assert!(md.contains("## A: 2 recordings"), "{md}");
    assert!(md.contains("## B: 1 recordings"), "{md}");
    assert!(md.contains("| path length | 2 |"), "{md}");
    // Shards merge into the same summary.
    let shards = d.join("shards");
    for k in ["1/2", "2/2"] {
        closed_loop_batch(&recs, &["--shard", k], &shards.join("s.csv"));
    }
    let mut merge = tandem();
    merge.args(["report", "merge"]).arg(&shards).arg("--out");
    ok(&merge.arg(d.join("merged.csv")).output().unwrap());
    assert_eq!(std::fs::read_to_string(d.join("merged.csv")).unwrap(), csv);
    assert_eq!(std::fs::read_to_string(d.join("merged.md")).unwrap(), md);
}

#[test]
fn a_batch_with_seeded_runs_gives_ranges_and_exit_8_only_when_unreliable() {
    let d = tmp("closed-loop-batch-seeded");
    let recs = d.join("recs");
    std::fs::create_dir_all(&recs).unwrap();
    sim_run(
        &recs.join("a1.mcap"),
        &["--duration", "1.5", "--label", "condition=A"],
    );
    let out = tandem()
        .arg("replay")
        .arg(&recs)
        .args([
            "--closed-loop",
            "--replays",
            "2",
            "--require-reliable",
            "--report",
        ])
        .arg(d.join("s.csv"))
        .output()
        .unwrap();
    let csv = std::fs::read_to_string(d.join("s.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let get = |k: &str| row[header.iter().position(|h| *h == k).unwrap()];
    assert_eq!(get("seeded_runs"), "3", "{csv}");
    let lo: f64 = get("path_length_counterfactual_lo_m").parse().unwrap();
    let hi: f64 = get("path_length_counterfactual_hi_m").parse().unwrap();
    let main: f64 = get("path_length_counterfactual_m").parse().unwrap();
    assert!(lo <= main && main <= hi, "{csv}");
    let md = std::fs::read_to_string(d.join("s.md")).unwrap();
    assert!(md.contains("Seeded runs (3 per recording"), "{md}");
    let expected = if get("reliable") == "true" { 0 } else { 8 };
    assert_eq!(out.status.code(), Some(expected), "{csv}");
}
