//! Studies end to end through the real `tandem` binary: a simulated study of 2 conditions ×
//! 2 trials × 3 participants (plus a practice trial), its layout, labels, Latin-square order,
//! and its report checked against the recordings; resuming, `--force`, the operator's pauses.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use tandem_recording::SessionReader;
use tandem_session::TickDecoder;
use tandem_session::TickOutput;
use tandem_session::{SummaryBuilder, TrialSummary};

/// A small study: 100 Hz trials in environment 1 (the guided one reaches the goal in about
/// 7.4 s of session time, ~750 ticks; the unguided one stops after 4 s).
fn write_study(dir: &Path, id: &str) -> PathBuf {
    let r = repo();
    let text = format!(
        r#"id = "{id}"
participants = "^P[0-9]{{2}}$"
trials_per_condition = 2
order = "latin_square"
practice = ["guided"]
duration = 20

[[conditions]]
name = "guided"
scene = "{env1}"
object = "cube"
script = "{script}"
[conditions.config]
rate_hz = 100.0
guidance = true

[[conditions]]
name = "unguided"
scene = "{env1}"
object = "cube"
script = "{script}"
duration = 4
[conditions.config]
rate_hz = 100.0
guidance = false
"#,
        env1 = r.join("experiments/scenes/env1.toml").display(),
        script = r
            .join("experiments/scripts/env1-fig11a-narrow-passage.toml")
            .display()
    );
    let p = dir.join(format!("{id}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

fn study_run(study: &Path, rec: &Path, participant: &str, extra: &[&str]) -> std::process::Output {
    tandem()
        .args(["study", "run"])
        .arg(study)
        .args(["--participant", participant, "--recordings"])
        .arg(rec)
        .args(extra)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

/// A recording's messages (topic, log time, bytes), attachments and metadata, without the
/// wall-clock loop timing (`/session/loop`, which differs from run to run): what a re-run of
/// a simulated trial must reproduce byte for byte.
fn deterministic_part(path: &Path) -> (Vec<(String, u64, Vec<u8>)>, Vec<String>) {
    let mut r = tandem_mcap::RecordingReader::open(path).unwrap();
    let messages = r
        .by_ref()
        .map(|m| m.unwrap())
        .filter(|m| &*m.topic != tandem_recording::topics::SESSION_LOOP)
        .map(|m| (m.topic.to_string(), m.log_time_ns, m.data))
        .collect();
    let mut rest: Vec<String> = r
        .attachments()
        .iter()
        .map(|a| format!("{} {:?}", a.name, a.data))
        .collect();
    rest.extend(
        r.metadata()
            .iter()
            .map(|m| format!("{} {:?}", m.name, m.metadata)),
    );
    (messages, rest)
}

fn manifest(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// Metrics of a recording, recomputed here from its recorded outputs.
fn recompute(path: &Path) -> TrialSummary {
    let mut r = SessionReader::open(path).unwrap();
    let mut b = SummaryBuilder::new(r.info().rate_hz);
    let mut decoder = TickDecoder::new(None);
    let mut out = TickOutput::default();
    while let Some(rt) = r.next_tick().unwrap() {
        if let Some(input) = &rt.input {
            rt.decode(&mut decoder, &mut out).unwrap();
            b.add(input, &out);
        }
    }
    b.finish()
}

fn metric_values(s: &TrialSummary) -> Vec<Option<f64>> {
    vec![
        s.time_to_goal_s,
        Some(s.path_length_m),
        Some(s.replans as f64),
        Some(s.time_exploring_s),
        Some(s.mean_alpha),
        Some(s.intent_switches as f64),
        Some(s.random_configurations as f64),
    ]
}

const METRIC_COLUMNS: [&str; 7] = [
    "time_to_goal_s",
    "path_length_m",
    "replans",
    "time_against_guidance_s",
    "mean_alpha",
    "intent_switches",
    "random_configurations",
];

fn read_csv(path: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            assert_eq!(cells.len(), header.len(), "{l}");
            header
                .iter()
                .cloned()
                .zip(cells.iter().map(|c| c.to_string()))
                .collect()
        })
        .collect()
}

/// `cell` is `a` to the report's trial precision (12 significant digits).
fn close(a: Option<f64>, cell: &str, what: &str) {
    close_to(a, cell, what, 1e-9);
}

/// `cell` is `a` within `rel` (relative; absolute below 1).
fn close_to(a: Option<f64>, cell: &str, what: &str, rel: f64) {
    match a {
        None => assert!(cell.is_empty(), "{what}: expected empty, got {cell}"),
        Some(a) => {
            let b: f64 = cell.parse().unwrap_or_else(|_| panic!("{what}: '{cell}'"));
            assert!(
                (a - b).abs() <= rel * a.abs().max(1.0),
                "{what}: {a} vs {b}"
            );
        }
    }
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

#[test]
fn a_simulated_study_runs_end_to_end_and_its_report_matches_the_recordings() {
    let d = tmp("study-e2e");
    let study = write_study(&d, "guide2");
    let rec = d.join("recordings");
    for p in ["P01", "P02", "P03"] {
        let out = ok(&study_run(&study, &rec, p, &["--unattended"]));
        assert!(
            out.contains(&format!(
                "participant {p} finished study 'guide2': 5/5 trials"
            )),
            "{out}"
        );
    }

    // Layout and counterbalancing: the practice trial, then the participant's Latin-square row.
    let expected: BTreeMap<&str, [&str; 5]> = BTreeMap::from([
        (
            "P01",
            ["guided", "guided", "guided", "unguided", "unguided"],
        ),
        (
            "P02",
            ["guided", "unguided", "unguided", "guided", "guided"],
        ),
        (
            "P03",
            ["guided", "guided", "guided", "unguided", "unguided"],
        ),
    ]);
    let mut names: Vec<String> = std::fs::read_dir(rec.join("guide2"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    names.sort();
    assert_eq!(names, ["P01", "P02", "P03"]);
    for (p, conds) in &expected {
        let pdir = rec.join("guide2").join(p);
        let mut files: Vec<String> = std::fs::read_dir(&pdir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .filter(|n| !n.starts_with('.'))
            .collect();
        files.sort();
        let mut want: Vec<String> = conds
            .iter()
            .enumerate()
            .map(|(i, c)| format!("{:02}-{c}.mcap", i + 1))
            .collect();
        want.push("study.json".into());
        assert_eq!(files, want, "{p}");

        let m = manifest(&pdir.join("study.json"));
        assert_eq!(m["format"], "tandem-study-manifest/1");
        assert_eq!(m["study"], "guide2");
        assert_eq!(m["participant"], *p);
        assert_eq!(m["complete"], true);
        assert_eq!(m["sequence"].as_array().unwrap().len(), 5);
        let trials = m["trials"].as_array().unwrap();
        assert_eq!(trials.len(), 5);
        for (i, t) in trials.iter().enumerate() {
            let file = pdir.join(t["file"].as_str().unwrap());
            assert_eq!(t["status"], "finished");
            assert_eq!(t["index"], i as u64 + 1);
            assert_eq!(t["condition"], conds[i]);
            assert_eq!(t["practice"], i == 0);
            assert!(
                t["ended_by"] == "goal" || t["ended_by"] == "duration",
                "{t}"
            );
            assert_eq!(
                t["sha256"].as_str().unwrap(),
                tandem_study::sha256_hex(&std::fs::read(&file).unwrap())
            );
            // Labels in /session/info and in the MCAP `session` metadata.
            let r = SessionReader::open(&file).unwrap();
            let info = r.info();
            assert_eq!(info.seed, t["seed"].as_u64().unwrap());
            assert_eq!(
                info.seed,
                tandem_study::trial_seed("guide2", p, i as u32 + 1)
            );
            let l = &info.labels;
            assert_eq!(l["study"], "guide2");
            assert_eq!(l["participant"], *p);
            assert_eq!(l["condition"], conds[i]);
            assert_eq!(l["trial"], (i + 1).to_string());
            assert_eq!(l["practice"], (i == 0).to_string());
            assert_eq!(info.rate_hz, 100.0);
            assert_eq!(info.config["guidance"], conds[i] == "guided");
            let meta = tandem_mcap::info(&file).unwrap();
            let session = meta.metadata.iter().find(|m| m.name == "session").unwrap();
            assert_eq!(session.metadata["label.study"], "guide2");
            assert_eq!(session.metadata["label.participant"], *p);
            assert_eq!(session.metadata["label.condition"], conds[i]);
            assert_eq!(session.metadata["label.trial"], (i + 1).to_string());
        }
    }

    // The report, against metrics recomputed from the recordings.
    let out_dir = d.join("report");
    let text = ok(&tandem()
        .args(["study", "report"])
        .arg(&study)
        .arg("--recordings")
        .arg(&rec)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap());
    assert!(text.contains("12 trials of 3 participants"), "{text}");
    for f in ["trials.csv", "summary.csv", "report.md", "report.json"] {
        assert!(out_dir.join(f).is_file(), "{f}");
    }
    for m in METRIC_COLUMNS {
        let svg = std::fs::read_to_string(out_dir.join(format!("{m}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg ")
                && svg.contains("xmlns=\"http://www.w3.org/2000/svg\"")
                && svg.trim_end().ends_with("</svg>")
        );
        // A dot per participant and condition with a value, and the legend's dot.
        assert_eq!(
            svg.matches("<circle").count(),
            if m == "time_to_goal_s" { 3 + 1 } else { 6 + 1 },
            "{m}"
        );
    }
    let rows = read_csv(&out_dir.join("trials.csv"));
    assert_eq!(rows.len(), 12, "practice trials are excluded");
    let mut per_cell: BTreeMap<(String, String), Vec<TrialSummary>> = BTreeMap::new();
    for row in &rows {
        let p = &row["participant"];
        let idx: usize = row["trial"].parse().unwrap();
        assert!(idx >= 2);
        assert_eq!(row["condition"], expected[p.as_str()][idx - 1]);
        let file = rec
            .join("guide2")
            .join(p)
            .join(format!("{idx:02}-{}.mcap", row["condition"]));
        assert_eq!(Path::new(&row["file"]), file);
        let s = recompute(&file);
        assert_eq!(row["goal_reached"], s.goal_reached.to_string());
        for (col, v) in METRIC_COLUMNS.iter().zip(metric_values(&s)) {
            close(v, &row[*col], &format!("{p} trial {idx} {col}"));
        }
        per_cell
            .entry((p.clone(), row["condition"].clone()))
            .or_default()
            .push(s);
    }
    // Guided trials reach the goal, unguided ones do not (the operator follows the guidance).
    assert!(
        rows.iter()
            .all(|r| (r["condition"] == "guided") == (r["goal_reached"] == "true"))
    );
    let summary = read_csv(&out_dir.join("summary.csv"));
    assert_eq!(summary.len(), 6);
    for row in &summary {
        let cell = &per_cell[&(row["participant"].clone(), row["condition"].clone())];
        assert_eq!(row["trials"], cell.len().to_string());
        assert_eq!(
            row["goals"],
            cell.iter().filter(|s| s.goal_reached).count().to_string()
        );
        for (k, col) in METRIC_COLUMNS.iter().enumerate() {
            let vals: Vec<f64> = cell.iter().filter_map(|s| metric_values(s)[k]).collect();
            // Statistics are written with 6 significant digits.
            close_to(
                mean(&vals),
                &row[&format!("{col}_mean")],
                &format!("{row:?} {col}"),
                1e-5,
            );
        }
    }
    let md = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert!(md.contains("| P02 | sim | unguided | 2 | 0 |"), "{md}");
    assert!(md.contains("![Path length](path_length_m.svg)"));

    // With a variant that changes nothing, the replayed metrics equal the recorded ones; the
    // default folder is named after the variant.
    let noop = d.join("noop.toml");
    std::fs::write(&noop, "").unwrap();
    let text = ok(&tandem()
        .args(["study", "report"])
        .arg(&study)
        .arg("--recordings")
        .arg(&rec)
        .arg("--replay-config")
        .arg(&noop)
        .output()
        .unwrap());
    assert!(text.contains("replayed with"), "{text}");
    let replayed = read_csv(&rec.join("guide2/report-noop/trials.csv"));
    assert_eq!(replayed.len(), 12);
    for (a, b) in rows.iter().zip(&replayed) {
        for col in METRIC_COLUMNS {
            assert_eq!(a[col], b[col], "{col}");
        }
    }
    // A real variant (no intent-driven re-planning) changes the re-plans of the trials where
    // the operator heads for the narrow passage.
    let off = d.join("no-intent.toml");
    std::fs::write(&off, "intent_replanning = false\n").unwrap();
    ok(&tandem()
        .args(["study", "report"])
        .arg(&study)
        .arg("--recordings")
        .arg(&rec)
        .arg("--replay-config")
        .arg(&off)
        .output()
        .unwrap());
    let varied = read_csv(&rec.join("guide2/report-no-intent/trials.csv"));
    assert_eq!(varied.len(), 12);
    let changed = rows
        .iter()
        .zip(&varied)
        .filter(|(a, b)| a["replans"] != b["replans"])
        .count();
    assert!(changed > 0, "{varied:?}");

    // A finished participant is not overwritten without --force…
    let o = study_run(&study, &rec, "P01", &["--unattended"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("participant P01 already finished study 'guide2'") && err.contains("--force"),
        "{err}"
    );
    let before = std::fs::read(rec.join("guide2/P01/02-guided.mcap")).unwrap();
    let before_content = deterministic_part(&rec.join("guide2/P01/02-guided.mcap"));
    // …with it the old folder is kept aside and the participant runs again, identically.
    let out = ok(&study_run(
        &study,
        &rec,
        "P01",
        &["--unattended", "--force"],
    ));
    assert!(out.contains("P01.replaced-1"), "{out}");
    assert_eq!(
        std::fs::read(rec.join("guide2/P01.replaced-1/02-guided.mcap")).unwrap(),
        before
    );
    assert_eq!(
        deterministic_part(&rec.join("guide2/P01/02-guided.mcap")),
        before_content,
        "trials are deterministic (but for their wall-clock loop timing)"
    );
    // The set-aside folder is not part of the report.
    let text = ok(&tandem()
        .args(["study", "report"])
        .arg(&study)
        .arg("--recordings")
        .arg(&rec)
        .output()
        .unwrap());
    assert!(text.contains("12 trials of 3 participants"), "{text}");

    // A changed study file is refused for a participant that started with the old one.
    let o = study_run(&study, &rec, "P04", &["--unattended"]);
    ok(&o);
    std::fs::write(
        &study,
        std::fs::read_to_string(&study)
            .unwrap()
            .replace("duration = 4", "duration = 5"),
    )
    .unwrap();
    let o = study_run(&study, &rec, "P04", &["--unattended"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("changed since participant P04 started"),
        "{err}"
    );
    // Bad participant ids are refused.
    let o = study_run(&study, &rec, "P4", &["--unattended"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("does not match the study's pattern '^P[0-9]{2}$'"),
        "{err}"
    );
}

/// Runs attended, as an experimenter at the terminal: `answers[k]` is typed when the k-th
/// prompt (a line of standard error ending in `> `) is shown, and standard input is closed
/// after the last one has been answered and another prompt shows.
fn attended(study: &Path, rec: &Path, participant: &str, answers: &[&str]) -> String {
    use std::io::Read as _;
    let mut child = tandem()
        .args(["study", "run"])
        .arg(study)
        .args(["--participant", participant, "--recordings"])
        .arg(rec)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take();
    let mut err = child.stderr.take().unwrap();
    let (mut seen, mut byte, mut next) = (Vec::new(), [0u8; 1], 0);
    while err.read(&mut byte).unwrap() == 1 {
        seen.push(byte[0]);
        if seen.ends_with(b"> ") {
            match (answers.get(next), stdin.as_mut()) {
                (Some(a), Some(w)) => w.write_all(a.as_bytes()).unwrap(),
                _ => stdin = None,
            }
            next += 1;
        }
    }
    let out = child.wait_with_output().unwrap();
    let mut s = ok(&out);
    s.push_str(&String::from_utf8_lossy(&seen));
    s
}

#[test]
fn the_operator_pauses_between_trials_stops_and_redoes() {
    let d = tmp("study-attended");
    let study = write_study(&d, "attended");
    let rec = d.join("recordings");
    let pdir = rec.join("attended/P02");
    // Start trial 1, then `q`: one trial done.
    let out = attended(&study, &rec, "P02", &["\n", "q\n"]);
    assert!(
        out.contains("stopped by the operator: 1/5 trials finished"),
        "{out}"
    );
    let m = manifest(&pdir.join("study.json"));
    assert_eq!(m["complete"], false);
    assert_eq!(m["trials"].as_array().unwrap().len(), 1);
    // Resume: trial 2, then redo it (`r`, with a reason), run it again, then standard input
    // closes: stop.
    let out = attended(
        &study,
        &rec,
        "P02",
        &["\n", "r\n", "participant sneezed\n", "\n"],
    );
    assert!(out.contains("trial 2 will be run again"), "{out}");
    assert!(
        out.contains("stopped by the operator: 2/5 trials finished"),
        "{out}"
    );
    let m = manifest(&pdir.join("study.json"));
    let disc = m["discarded"].as_array().unwrap();
    assert_eq!(disc.len(), 1);
    assert_eq!(disc[0]["reason"], "redo: participant sneezed");
    assert_eq!(disc[0]["file"], "02-unguided.redo-1.mcap");
    assert_eq!(
        deterministic_part(&pdir.join("02-unguided.redo-1.mcap")),
        deterministic_part(&pdir.join("02-unguided.mcap")),
        "same seed, same trial (but for its wall-clock loop timing)"
    );
    // Unattended finishes the rest.
    let out = ok(&study_run(&study, &rec, "P02", &["--unattended"]));
    assert!(out.contains("5/5 trials"), "{out}");
    assert_eq!(manifest(&pdir.join("study.json"))["complete"], true);
    // The report counts trial 2 once and lists the redone attempt with its reason.
    let out_dir = d.join("report");
    let text = ok(&tandem()
        .args(["study", "report"])
        .arg(&study)
        .arg("--recordings")
        .arg(&rec)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap());
    assert!(
        text.contains(
            "4 trials of 1 participant (device: sim); excluded recordings: practice 1, redone 1"
        ),
        "{text}"
    );
    assert_eq!(read_csv(&out_dir.join("trials.csv")).len(), 4);
    let excluded = read_csv(&out_dir.join("excluded.csv"));
    let redo: Vec<_> = excluded.iter().filter(|r| r["reason"] == "redo").collect();
    assert_eq!(redo.len(), 1, "{excluded:?}");
    assert_eq!(redo[0]["trial"], "2");
    assert_eq!(redo[0]["detail"], "redo: participant sneezed");
}

#[test]
fn keys_typed_while_a_trial_runs_do_not_start_the_next_trials() {
    let d = tmp("study-typeahead");
    let study = write_study(&d, "typeahead");
    let rec = d.join("recordings");
    // Enter at the first prompt starts trial 1; the two Enters typed right after it come
    // while the trial runs. They are thrown away at the next prompt, which then waits for
    // a fresh answer (standard input closes: stop).
    let out = attended(&study, &rec, "P03", &["\n\n\n"]);
    assert!(
        out.contains("2 line(s) typed before this prompt were ignored"),
        "{out}"
    );
    assert!(
        out.contains("stopped by the operator: 1/5 trials finished"),
        "{out}"
    );
    let m = manifest(&rec.join("typeahead/P03/study.json"));
    assert_eq!(m["trials"].as_array().unwrap().len(), 1);
}

#[test]
fn bad_study_files_are_reported_with_their_line() {
    let d = tmp("study-bad");
    let good = std::fs::read_to_string(write_study(&d, "bad")).unwrap();
    let cases = [
        (
            "condition_order = [\"guided\", \"ungided\"]\n",
            "unknown condition 'ungided'",
        ),
        ("", "has no object 'sphere'"),
        ("", "scene"),
        ("", "trials_per_condition must be between 1 and 999, got 0"),
    ];
    for (k, (extra, what)) in cases.iter().enumerate() {
        let mut text = good.replacen("duration = 20\n", &format!("duration = 20\n{extra}"), 1);
        match k {
            1 => text = text.replacen("object = \"cube\"", "object = \"sphere\"", 1),
            2 => text = text.replacen("env1.toml", "env9.toml", 1),
            3 => text = text.replace("trials_per_condition = 2", "trials_per_condition = 0"),
            _ => {}
        }
        let needle = ["ungided", "sphere", "env9", "trials_per_condition"][k];
        let line = text.lines().position(|l| l.contains(needle)).unwrap() + 1;
        let p = d.join(format!("bad{k}.toml"));
        std::fs::write(&p, &text).unwrap();
        let o = tandem()
            .args(["study", "run"])
            .arg(&p)
            .args(["--participant", "P01", "--unattended", "--recordings"])
            .arg(d.join("r"))
            .output()
            .unwrap();
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(&format!("{}:{line}:", p.display())),
            "line {line}: {err}"
        );
        assert!(err.contains(what), "{what}: {err}");
        assert!(!d.join("r").exists(), "nothing is written for a bad study");
    }
}

#[test]
fn a_manifest_naming_a_file_outside_its_folder_is_refused_by_report_and_run() {
    let d = tmp("study-escape");
    let study = write_study(&d, "esc");
    let rec = d.join("rec");
    let o = study_run(&study, &rec, "P01", &["--unattended"]);
    assert_eq!(o.status.code(), Some(0), "{o:?}");
    // A file outside the study the report must not read.
    std::fs::write(d.join("secret.mcap"), "not yours").unwrap();
    let mpath = rec.join("esc/P01/study.json");
    let m = std::fs::read_to_string(&mpath).unwrap();
    let first = manifest(&mpath)["trials"][1]["file"]
        .as_str()
        .unwrap()
        .to_string();
    std::fs::write(&mpath, m.replace(&first, "../../../secret.mcap")).unwrap();
    let report = tandem()
        .args(["study", "report"])
        .arg(&study)
        .arg("--recordings")
        .arg(&rec)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&report.stderr).to_string();
    assert_eq!(report.status.code(), Some(1), "{err}");
    assert!(
        err.contains("study.json") && err.contains("not a file name of the participant's folder"),
        "{err}"
    );
    let again = study_run(&study, &rec, "P01", &["--unattended"]);
    let err = String::from_utf8_lossy(&again.stderr).to_string();
    assert_eq!(again.status.code(), Some(1), "{err}");
    assert!(err.contains("../../../secret.mcap"), "{err}");
}
