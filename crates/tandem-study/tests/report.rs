//! The study report of a small simulated study (2 conditions × 2 trials after a practice
//! trial, participants P01–P03 complete, P04 with its practice trial only), recorded through
//! the library runner, with a redo (P01), a device failure (P02) and a crashed attempt (P03)
//! set aside as `tandem study run` does. The report's numbers are checked against values
//! recomputed here from the recordings: n per condition (participants, not trials), the
//! per-participant means, the paired differences and t statistics, the excluded list, the
//! number formatting and `--include-device-failures`.
#![allow(clippy::unwrap_used, missing_docs)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use tandem_model::{BuildOptions, EnvironmentModel};
use tandem_recording::{BuildStamp, EndReason};
use tandem_runner::{DeviceSpec, RunSpec};
use tandem_session::OperatorScript;
use tandem_session::TrialSummary;
use tandem_study::{Discarded, Manifest, TrialRecord, TrialStatus};
use tandem_study::{
    MANIFEST_FILE_NAME, METRICS, ReportOptions, build_report, build_report_with, recorded_metrics,
    sha256_hex,
};
use tandem_study::{PlannedTrial, Study};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn write_study(dir: &Path) -> PathBuf {
    let r = repo().canonicalize().unwrap();
    let cond = |name: &str, guidance: bool| {
        format!(
            "[[conditions]]\nname = \"{name}\"\nscene = \"{}\"\nobject = \"cube\"\nscript = \"{}\"\n\
             [conditions.config]\nrate_hz = 100.0\nguidance = {guidance}\n",
            r.join("experiments/scenes/env1.toml").display(),
            r.join("experiments/scripts/env1-fig11a-narrow-passage.toml")
                .display()
        )
    };
    let text = format!(
        "id = \"paired\"\nparticipants = \"^P[0-9]{{2}}$\"\ntrials_per_condition = 2\n\
         order = \"latin_square\"\ncondition_order = [\"guided\", \"unguided\"]\n\
         practice = [\"guided\"]\nduration = 0.8\n\n{}\n{}",
        cond("guided", true),
        cond("unguided", false)
    );
    let p = dir.join("paired.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Records trial `p` of the study to `file` with the simulated operator.
fn record(study: &Study, p: &PlannedTrial, file: &Path) -> tandem_runner::RunReport {
    let cond = study.condition(&p.condition).unwrap();
    let scene = tandem_recording::load_scene(&cond.scene).unwrap();
    let model = Arc::new(EnvironmentModel::build(scene.clone(), &BuildOptions::default()).unwrap());
    let script_path = cond.script.as_ref().unwrap();
    let script = OperatorScript::parse(
        &script_path.display().to_string(),
        &std::fs::read_to_string(script_path).unwrap(),
    )
    .unwrap();
    tandem_runner::run(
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
            record: file.to_path_buf(),
            labels: BTreeMap::new(),
            build: BuildStamp {
                tandem_version: "test".into(),
                git_revision: "test".into(),
            },
            status: false,
        },
        &AtomicBool::new(false),
    )
    .unwrap()
}

fn finished(p: &PlannedTrial, file: &Path, rep: &tandem_runner::RunReport) -> TrialRecord {
    TrialRecord {
        index: p.index,
        file: file.file_name().unwrap().to_string_lossy().into(),
        seed: p.seed,
        condition: p.condition.clone(),
        practice: p.practice,
        status: TrialStatus::Finished,
        ended_by: Some(rep.ended_by.clone().into()),
        goal_reached: rep.goal_reached,
        ticks: rep.ticks,
        duration_s: rep.duration_s,
        sha256: Some(sha256_hex(&std::fs::read(file).unwrap())),
        started_unix_s: 1000,
        ended_unix_s: Some(1004),
    }
}

/// What is set aside before trial `index` of a participant is recorded for good.
#[derive(Clone, Copy)]
enum Aside {
    Redo,
    DeviceFailure,
    Crashed,
}

/// Runs `upto` trials of the participant's sequence; `aside` sets a first attempt of one
/// trial aside (recorded, then listed under `discarded` with its reason).
fn run_participant(
    study: &Study,
    root: &Path,
    who: &str,
    upto: usize,
    aside: Option<(u32, Aside)>,
) {
    let dir = root.join(&study.id).join(who);
    std::fs::create_dir_all(&dir).unwrap();
    let seq = study.sequence(who).unwrap();
    let mut m = Manifest::new(study, who, "sim", seq.clone(), 1000);
    for p in seq.iter().take(upto) {
        if let Some((index, kind)) = aside.filter(|(i, _)| *i == p.index) {
            let (tag, reason) = match kind {
                Aside::Redo => ("redo", "redo: participant sneezed"),
                Aside::DeviceFailure => ("device-failure", "device-silent"),
                Aside::Crashed => ("partial", "crashed"),
            };
            let stem = p.file.trim_end_matches(".mcap");
            let file = dir.join(format!("{stem}.{tag}-1.mcap"));
            let rep = record(study, p, &file);
            let mut rec = finished(p, &file, &rep);
            if matches!(kind, Aside::DeviceFailure) {
                rec.ended_by = Some(EndReason::DeviceSilent.into());
            }
            if matches!(kind, Aside::Crashed) {
                rec.status = TrialStatus::Running;
            }
            m.discarded.push(Discarded {
                index,
                file: rec.file.clone(),
                reason: reason.into(),
                record: Some(rec),
            });
        }
        let file = dir.join(&p.file);
        let rep = record(study, p, &file);
        m.set_record(finished(p, &file, &rep));
    }
    m.save(&dir.join(MANIFEST_FILE_NAME), 1100).unwrap();
}

fn read_csv(text: &str) -> Vec<BTreeMap<String, String>> {
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    r.records()
        .map(|rec| {
            header
                .iter()
                .cloned()
                .zip(rec.unwrap().iter().map(str::to_string))
                .collect()
        })
        .collect()
}

/// `cell` is `want` to the report's 6 significant digits.
fn close6(want: f64, cell: &str, what: &str) {
    let got: f64 = cell.parse().unwrap_or_else(|_| panic!("{what}: '{cell}'"));
    assert!(
        (want - got).abs() <= 1e-5 * want.abs().max(1e-9),
        "{what}: want {want}, report {got}"
    );
}

/// Significant digits of a decimal number's text.
fn significant(cell: &str) -> usize {
    let digits: String = cell.chars().filter(char::is_ascii_digit).collect();
    digits.trim_start_matches('0').len()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn values(s: &TrialSummary) -> Vec<Option<f64>> {
    METRICS.iter().map(|m| (m.value)(s)).collect()
}

#[test]
fn the_report_counts_participants_compares_pairs_and_lists_exclusions() {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("study-report");
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let study = Study::load(&write_study(&d)).unwrap();
    let root = d.join("recordings");
    run_participant(&study, &root, "P01", 5, Some((2, Aside::Redo)));
    run_participant(&study, &root, "P02", 5, Some((3, Aside::DeviceFailure)));
    run_participant(&study, &root, "P03", 5, Some((4, Aside::Crashed)));
    run_participant(&study, &root, "P04", 1, None);

    let rep = build_report(&study, &root, None, 2).unwrap();
    assert_eq!(rep.trials.len(), 12, "4 trials of 3 participants");
    assert_eq!(rep.participants_with_trials(), 3);
    assert!(
        rep.headline().starts_with(
            "12 trials of 3 participants (device: sim); excluded recordings: practice 4, \
             redone 1, partial 1, device failure 1"
        ),
        "{}",
        rep.headline()
    );
    assert!(
        rep.notes
            .iter()
            .any(|n| n.starts_with("P04: no included trial"))
    );
    assert!(rep.notes.iter().any(|n| n.starts_with("P04: incomplete")));
    assert_eq!(rep.devices, ["sim"]);

    // The excluded list: (participant, trial, reason, detail).
    let excluded: Vec<(String, u32, &str, String)> = rep
        .excluded
        .iter()
        .map(|e| (e.participant.clone(), e.trial, e.reason, e.detail.clone()))
        .collect();
    let s = |v: &str| v.to_string();
    let practice_end = |p: &str| {
        rep.excluded
            .iter()
            .find(|e| e.participant == p && e.trial == 1)
            .unwrap()
            .detail
            .clone()
    };
    assert_eq!(
        excluded,
        [
            (s("P01"), 1, "practice", practice_end("P01")),
            (s("P01"), 2, "redo", s("redo: participant sneezed")),
            (s("P02"), 1, "practice", practice_end("P02")),
            (s("P02"), 3, "device-failure", s("device-silent")),
            (s("P03"), 1, "practice", practice_end("P03")),
            (s("P03"), 4, "partial", s("crashed")),
            (s("P04"), 1, "practice", practice_end("P04")),
        ]
    );
    let counts: Vec<(usize, usize, usize, usize, usize)> = rep
        .participant_rows
        .iter()
        .map(|p| (p.included, p.practice, p.redo, p.partial, p.device_failure))
        .collect();
    assert_eq!(
        counts,
        [
            (4, 1, 1, 0, 0),
            (4, 1, 0, 0, 1),
            (4, 1, 0, 1, 0),
            (0, 1, 0, 0, 0)
        ]
    );

    // Per-participant means recomputed from the recordings the manifests count.
    let mut cell: BTreeMap<(String, String), Vec<TrialSummary>> = BTreeMap::new();
    for who in ["P01", "P02", "P03"] {
        for p in study.sequence(who).unwrap().iter().filter(|p| !p.practice) {
            let file = root.join("paired").join(who).join(&p.file);
            let s = recorded_metrics(&file).unwrap();
            cell.entry((who.into(), p.condition.clone()))
                .or_default()
                .push(s);
        }
    }
    let cell_mean = |who: &str, c: &str, k: usize| -> Option<f64> {
        let v: Vec<f64> = cell[&(who.to_string(), c.to_string())]
            .iter()
            .filter_map(|s| values(s)[k])
            .collect();
        (!v.is_empty()).then(|| mean(&v))
    };
    let out = d.join("report");
    rep.write(&out).unwrap();
    let summary = read_csv(&std::fs::read_to_string(out.join("summary.csv")).unwrap());
    assert_eq!(summary.len(), 6, "3 participants × 2 conditions");
    for row in &summary {
        assert_eq!(row["trials"], "2");
        assert_eq!(row["device"], "sim");
        for (k, m) in METRICS.iter().enumerate() {
            let col = &row[&format!("{}_mean", m.key)];
            match cell_mean(&row["participant"], &row["condition"], k) {
                Some(want) => close6(want, col, &format!("{row:?} {}", m.key)),
                None => assert!(col.is_empty(), "{}", m.key),
            }
        }
    }
    // By condition: n = participants (3), not trials (6).
    assert!(rep.by_condition.iter().all(|c| c.participants == 3));
    let conditions = read_csv(&rep.conditions_csv().unwrap());
    assert_eq!(conditions.len(), 2 * METRICS.len());
    for row in &conditions {
        assert_eq!(row["participants"], "3");
        let k = METRICS.iter().position(|m| m.key == row["metric"]).unwrap();
        let means: Vec<f64> = ["P01", "P02", "P03"]
            .iter()
            .filter_map(|p| cell_mean(p, &row["condition"], k))
            .collect();
        assert_eq!(row["n"], means.len().to_string());
        if let Some(m) = (!means.is_empty()).then(|| mean(&means)) {
            close6(m, &row["mean"], &format!("{row:?}"));
        }
    }
    // Paired comparisons: unguided − guided over the three participants, t = mean / (sd/√n).
    let comparisons = read_csv(&rep.comparisons_csv().unwrap());
    assert_eq!(comparisons.len(), METRICS.len());
    let mut tested = 0;
    for row in &comparisons {
        assert_eq!(
            (row["condition_a"].as_str(), row["condition_b"].as_str()),
            ("guided", "unguided")
        );
        let k = METRICS.iter().position(|m| m.key == row["metric"]).unwrap();
        let diffs: Vec<f64> = ["P01", "P02", "P03"]
            .iter()
            .filter_map(|p| Some(cell_mean(p, "unguided", k)? - cell_mean(p, "guided", k)?))
            .collect();
        assert_eq!(row["n"], diffs.len().to_string(), "{row:?}");
        if diffs.is_empty() {
            assert!(row["mean_diff"].is_empty());
            continue;
        }
        let md = mean(&diffs);
        close6(md, &row["mean_diff"], &format!("{row:?} mean_diff"));
        let sd =
            (diffs.iter().map(|x| (x - md).powi(2)).sum::<f64>() / (diffs.len() - 1) as f64).sqrt();
        if sd > 1e-12 * md.abs().max(1.0) {
            let t = md / (sd / (diffs.len() as f64).sqrt());
            close6(t, &row["t"], &format!("{row:?} t"));
            close6(md / sd, &row["d_z"], &format!("{row:?} d_z"));
            assert_eq!(row["df"], "2");
            let p: f64 = row["p"].parse().unwrap();
            assert!((0.0..=1.0).contains(&p));
            // Wilcoxon with 3 pairs: the smallest exact two-sided p is 2/8.
            let w: f64 = row["wilcoxon_p"].parse().unwrap();
            assert!(w >= 0.25 - 1e-12, "{row:?}");
            tested += 1;
        }
    }
    assert!(
        tested >= 2,
        "some metrics differ between participants: {comparisons:?}"
    );

    // Clean numbers: counts as integers, statistics with at most 6 significant digits.
    let trials = read_csv(&rep.trials_csv().unwrap());
    assert_eq!(trials.len(), 12);
    for row in &trials {
        assert_eq!(row["status"], "finished");
        assert_eq!(row["device"], "sim");
        for key in ["replans", "intent_switches", "random_configurations"] {
            assert!(
                row[key].chars().all(|c| c.is_ascii_digit()),
                "{key}: {}",
                row[key]
            );
        }
    }
    for (name, rows) in [
        ("summary", &summary),
        ("conditions", &conditions),
        ("comparisons", &comparisons),
    ] {
        for row in rows.iter() {
            for (col, v) in row.iter() {
                if v.parse::<f64>().is_ok() {
                    assert!(significant(v) <= 6, "{name}.{col} = {v}");
                    assert!(!v.contains('e'), "{name}.{col} = {v}");
                }
            }
        }
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("| P01 | sim | 4 | 1 | 1 | 0 | 0 |"), "{md}");
    assert!(md.contains("| P02 | 03 |"), "{md}");
    assert!(md.contains("guided (n = 3)"), "{md}");
    let excluded_csv = read_csv(&std::fs::read_to_string(out.join("excluded.csv")).unwrap());
    assert_eq!(excluded_csv.len(), 7);
    assert!(excluded_csv.iter().any(|r| r["status"] == "device-failure"
        && r["file"].ends_with("03-guided.device-failure-1.mcap")
            | r["file"].ends_with("03-unguided.device-failure-1.mcap")));

    // On request the device failure is summarised too: P02 has 3 trials of its condition.
    let opts = ReportOptions {
        include_device_failures: true,
    };
    let with = build_report_with(&study, &root, None, 1, opts).unwrap();
    assert_eq!(with.trials.len(), 13);
    assert_eq!(with.excluded.len(), 6);
    let failed = study.sequence("P02").unwrap()[2].condition.clone();
    let p02 = with
        .cells
        .iter()
        .find(|c| c.participant == "P02" && c.condition == failed)
        .unwrap();
    assert_eq!(p02.trials, 3);
    assert!(
        with.notes
            .iter()
            .any(|n| n.contains("device failure are included"))
    );
}
