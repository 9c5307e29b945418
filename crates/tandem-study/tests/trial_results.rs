//! `trial_results.csv` of a small simulated study (2 conditions × 2 trials after a practice
//! trial, one participant, recorded through the library runner): UXF's header, one row per
//! trial, block numbers from the sequence, times from the manifest, and the metrics equal to
//! the report's own `trials.csv`.
#![allow(clippy::unwrap_used, missing_docs)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use tandem_model::{BuildOptions, EnvironmentModel};
use tandem_recording::BuildStamp;
use tandem_runner::{DeviceSpec, RunSpec};
use tandem_session::OperatorScript;
use tandem_study::{MANIFEST_FILE_NAME, METRICS, Study, build_report, sha256_hex};
use tandem_study::{Manifest, TrialRecord, TrialStatus};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn write_study(dir: &Path) -> PathBuf {
    let r = repo().canonicalize().unwrap();
    let text = format!(
        r#"id = "uxf"
participants = "^P[0-9]{{2}}$"
trials_per_condition = 2
order = "fixed"
condition_order = ["guided", "unguided"]
practice = ["guided"]
duration = 0.6

[[conditions]]
name = "guided"
scene = "{env1}"
object = "cube"
script = "{script}"
[conditions.config]
rate_hz = 100.0

[[conditions]]
name = "unguided"
scene = "{env1}"
object = "cube"
script = "{script}"
[conditions.config]
rate_hz = 100.0
guidance = false
"#,
        env1 = r.join("experiments/scenes/env1.toml").display(),
        script = r
            .join("experiments/scripts/env1-fig11a-narrow-passage.toml")
            .display()
    );
    let p = dir.join("uxf.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs every trial of P01's sequence and writes the manifest as `tandem study run` does;
/// trial `i` (1-based) starts at wall-clock 1000 + 10 i s and ends 4 s later.
fn run_participant(study: &Study, root: &Path) {
    let dir = root.join(&study.id).join("P01");
    std::fs::create_dir_all(&dir).unwrap();
    let seq = study.sequence("P01").unwrap();
    let mut m = Manifest::new(study, "P01", "sim", seq.clone(), 1000);
    for p in &seq {
        let cond = study
            .conditions
            .iter()
            .find(|c| c.name == p.condition)
            .unwrap();
        let scene = tandem_recording::load_scene(&cond.scene).unwrap();
        let model =
            Arc::new(EnvironmentModel::build(scene.clone(), &BuildOptions::default()).unwrap());
        let script_path = cond.script.as_ref().unwrap();
        let script = OperatorScript::parse(
            &script_path.display().to_string(),
            &std::fs::read_to_string(script_path).unwrap(),
        )
        .unwrap();
        let file = dir.join(&p.file);
        let rep = tandem_runner::run(
            RunSpec {
                scene,
                model,
                object: cond.object.clone(),
                seed: p.seed,
                config: cond.config.clone(),
                device: DeviceSpec::Sim {
                    script,
                    realtime: false,
                },
                duration_s: cond.duration_s,
                record: file.clone(),
                labels: BTreeMap::new(),
                build: BuildStamp {
                    tandem_version: "test".into(),
                    git_revision: "test".into(),
                },
                status: false,
            },
            &AtomicBool::new(false),
        )
        .unwrap();
        let start = 1000 + 10 * u64::from(p.index);
        m.set_record(TrialRecord {
            index: p.index,
            file: p.file.clone(),
            seed: p.seed,
            condition: p.condition.clone(),
            practice: p.practice,
            status: TrialStatus::Finished,
            ended_by: Some(rep.ended_by.clone().into()),
            goal_reached: rep.goal_reached,
            ticks: rep.ticks,
            duration_s: rep.duration_s,
            sha256: Some(sha256_hex(&std::fs::read(&file).unwrap())),
            started_unix_s: start,
            ended_unix_s: Some(start + 4),
        });
    }
    m.save(&dir.join(MANIFEST_FILE_NAME), 1100).unwrap();
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<BTreeMap<String, String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows = r
        .records()
        .map(|rec| {
            let rec = rec.unwrap();
            header
                .iter()
                .cloned()
                .zip(rec.iter().map(str::to_string))
                .collect()
        })
        .collect();
    (header, rows)
}

#[test]
fn trial_results_follow_uxf_and_agree_with_the_report() {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("trial_results");
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let study = Study::load(&write_study(&d)).unwrap();
    let root = d.join("recordings");
    run_participant(&study, &root);
    let rep = build_report(&study, &root, None, 1).unwrap();
    let out = d.join("report");
    let files = rep.write(&out).unwrap();
    assert!(files.contains(&out.join("trial_results.csv")));

    let (header, rows) = read_csv(&out.join("trial_results.csv"));
    let mut want: Vec<&str> = vec![
        "experiment",
        "ppid",
        "session_num",
        "block_num",
        "trial_num",
        "trial_num_in_block",
        "condition",
        "start_time",
        "end_time",
        "repetition",
        "seed",
        "ended_by",
        "goal_reached",
    ];
    want.extend(METRICS.iter().map(|m| m.key));
    want.push("recording");
    assert_eq!(header, want);
    assert_eq!(rows.len(), 4, "one row per trial, practice excluded");

    // (trial, condition, block, trial in block): the practice trial is block 1.
    let layout: Vec<(String, String, String, String)> = rows
        .iter()
        .map(|r| {
            (
                r["trial_num"].clone(),
                r["condition"].clone(),
                r["block_num"].clone(),
                r["trial_num_in_block"].clone(),
            )
        })
        .collect();
    let s = |v: &str| v.to_string();
    assert_eq!(
        layout,
        [
            (s("2"), s("guided"), s("2"), s("1")),
            (s("3"), s("guided"), s("2"), s("2")),
            (s("4"), s("unguided"), s("3"), s("1")),
            (s("5"), s("unguided"), s("3"), s("2")),
        ]
    );
    let (_, trials) = read_csv(&out.join("trials.csv"));
    assert_eq!(trials.len(), rows.len());
    for (r, t) in rows.iter().zip(&trials) {
        assert_eq!(r["experiment"], "uxf");
        assert_eq!(r["ppid"], "P01");
        assert_eq!(r["session_num"], "1");
        let trial: u64 = r["trial_num"].parse().unwrap();
        assert_eq!(r["start_time"], (1000 + 10 * trial).to_string());
        assert_eq!(r["end_time"], (1004 + 10 * trial).to_string());
        assert_eq!(r["trial_num"], t["trial"]);
        assert_eq!(r["recording"], t["file"]);
        for k in [
            "condition",
            "repetition",
            "seed",
            "ended_by",
            "goal_reached",
        ] {
            assert_eq!(r[k], t[k], "{k}");
        }
        for m in &METRICS {
            assert_eq!(r[m.key], t[m.key], "{}", m.key);
            // Invariant-locale numbers: digits, one '.', an optional '-'; no ',' or exponent.
            assert!(
                r[m.key]
                    .chars()
                    .all(|c| c.is_ascii_digit() || c == '.' || c == '-'),
                "{} = {}",
                m.key,
                r[m.key]
            );
        }
        let path_length: f64 = r["path_length_m"].parse().unwrap();
        assert!(path_length > 0.0);
    }
}
