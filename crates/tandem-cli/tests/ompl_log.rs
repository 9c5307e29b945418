//! `tandem experiment --ompl-log`: the runs as OMPL benchmark logs, one per case, that OMPL's
//! own `ompl_benchmark_statistics` (PyPI `ompl`) reads into its SQLite database; the database
//! is then checked with Python's `sqlite3`.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::path::Path;
use std::process::Command;

/// A small experiment: env1 (and env3 when `two_cases`), both planners, 3 multilayer runs and
/// 2 RRT-only runs per case.
fn write_experiment(dir: &Path, two_cases: bool) -> std::path::PathBuf {
    let case = |label: &str| {
        format!(
            "[[case]]\nlabel = \"{label}\"\nscene = \"{}\"\nobject = \"cube\"\n",
            repo()
                .join(format!("experiments/scenes/{label}.toml"))
                .display()
        )
    };
    let mut text = "name = \"small\"\ntitle = \"small\"\nruns = 3\nrrt_runs = 2\n\
                    base_seed = 5\nplanners = [\"multilayer\", \"rrt\"]\noutput = \"out\"\n\
                    [planner]\nrrt_only_max_samples = 20000\n"
        .to_string();
    text.push_str(&case("env1"));
    if two_cases {
        text.push_str(&case("env3"));
    }
    let file = dir.join(if two_cases { "two.toml" } else { "one.toml" });
    std::fs::write(&file, text).unwrap();
    file
}

fn experiment(file: &Path, out: &Path, log: &Path) -> String {
    ok(&tandem()
        .arg("experiment")
        .arg(file)
        .args(["--threads", "2", "--out"])
        .arg(out)
        .arg("--ompl-log")
        .arg(log)
        .output()
        .unwrap())
}

/// `experiments`, `planners` and runs per (experiment, planner) of an OMPL database, as JSON.
const DB_SUMMARY: &str = r#"
import json, sqlite3, sys
c = sqlite3.connect(sys.argv[1])
q = lambda s: [list(r) for r in c.execute(s)]
print(json.dumps({
  "experiments": q("SELECT name, runcount, seed, hostname FROM experiments ORDER BY id"),
  "planners": q("SELECT name FROM plannerConfigs ORDER BY id"),
  "runs": q("SELECT e.name, p.name, COUNT(*), SUM(r.solved), COUNT(r.time),"
            " SUM(r.random_configurations), MIN(r.seed), MAX(r.seed)"
            " FROM runs r JOIN experiments e ON e.id = r.experimentid"
            " JOIN plannerConfigs p ON p.id = r.plannerid GROUP BY r.experimentid, r.plannerid"
            " ORDER BY r.experimentid, r.plannerid"),
  "best": q("SELECT COUNT(*) FROM bestPlannerConfigs"),
}))
"#;

/// Runs `ompl_benchmark_statistics LOGS -d DB` and returns the database summary.
fn ompl_database(logs: &[std::path::PathBuf], db: &Path) -> serde_json::Value {
    let o = Command::new("ompl_benchmark_statistics")
        .args(logs)
        .arg("-d")
        .arg(db)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "ompl_benchmark_statistics failed:\n{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let o = Command::new("python3")
        .args(["-c", DB_SUMMARY])
        .arg(db)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn have_ompl() -> bool {
    have(
        "OMPL's ompl_benchmark_statistics (PyPI ompl)",
        Command::new("ompl_benchmark_statistics").arg("--help"),
    )
}

/// The number of runs a log says it holds for each planner, in order.
fn planner_runs(log: &str) -> Vec<(String, usize)> {
    let lines: Vec<&str> = log.lines().collect();
    let mut found = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        if let Some(name) = l.strip_prefix("geometric_") {
            let runs_line = lines[i..].iter().find(|l| l.ends_with(" runs")).unwrap();
            let n: usize = runs_line.split(' ').next().unwrap().parse().unwrap();
            found.push((name.to_string(), n));
        }
    }
    found
}

#[test]
fn a_single_case_experiment_writes_one_log_that_ompl_reads() {
    let d = tmp("ompl_log_one");
    let file = write_experiment(&d, false);
    let log = d.join("logs/small.log");
    let stdout = experiment(&file, &d.join("out"), &log);
    assert!(stdout.contains(&log.display().to_string()), "{stdout}");
    let text = std::fs::read_to_string(&log).unwrap();
    assert_eq!(
        planner_runs(&text),
        [("multilayer".to_string(), 3), ("rrt".to_string(), 2)]
    );
    // Every run line holds the five values, each followed by "; ".
    let runs: Vec<&str> = text.lines().filter(|l| l.ends_with("; ")).collect();
    assert_eq!(runs.len(), 5, "{text}");
    assert!(runs.iter().all(|l| l.matches("; ").count() == 5), "{text}");
    assert!(text.contains("\nrrt_only_max_samples = 20000\n"), "{text}");

    if have_ompl() {
        let db = ompl_database(std::slice::from_ref(&log), &d.join("small.db"));
        assert_eq!(
            db["experiments"],
            serde_json::json!([["small-env1", -1, "5", "UNKNOWN"]]),
            "{db}"
        );
        assert_eq!(
            db["planners"],
            serde_json::json!([["geometric_multilayer"], ["geometric_rrt"]])
        );
        let runs = db["runs"].as_array().unwrap();
        assert_eq!(runs.len(), 2, "{db}");
        for (row, (planner, n)) in runs.iter().zip([("multilayer", 3i64), ("rrt", 2)]) {
            assert_eq!(row[0], "small-env1");
            assert_eq!(row[1], format!("geometric_{planner}"));
            assert_eq!(row[2], n, "{db}");
            assert_eq!(row[4], n, "every run is timed: {db}");
            assert!(row[5].as_i64().unwrap() > 0, "{db}");
            assert_eq!((row[6].as_i64(), row[7].as_i64()), (Some(5), Some(4 + n)));
        }
        // The multilayer planner solves env1 every time.
        assert_eq!(runs[0][3], 3, "{db}");
        assert_eq!(db["best"], serde_json::json!([[2]]), "{db}");
    }
}

#[test]
fn an_experiment_of_two_cases_writes_one_log_per_case() {
    let d = tmp("ompl_log_two");
    let file = write_experiment(&d, true);
    let stdout = experiment(&file, &d.join("out"), &d.join("x.log"));
    let logs = [d.join("x-env1.log"), d.join("x-env3.log")];
    for l in &logs {
        assert!(stdout.contains(&l.display().to_string()), "{stdout}");
    }
    assert!(!d.join("x.log").exists());
    let csv = std::fs::read_to_string(d.join("out/small.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    if have_ompl() {
        let db = ompl_database(&logs, &d.join("x.db"));
        assert_eq!(
            db["experiments"],
            serde_json::json!([
                ["small-env1", -1, "5", "UNKNOWN"],
                ["small-env3", -1, "5", "UNKNOWN"]
            ])
        );
        // The same planner configurations in both logs: two planners, not four.
        assert_eq!(
            db["planners"],
            serde_json::json!([["geometric_multilayer"], ["geometric_rrt"]])
        );
        let counts: Vec<(String, String, i64)> = db["runs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                let s = |i: usize| r[i].as_str().unwrap().to_string();
                (s(0), s(1), r[2].as_i64().unwrap())
            })
            .collect();
        let want: Vec<(String, String, i64)> = [
            ("small-env1", "multilayer", 3),
            ("small-env1", "rrt", 2),
            ("small-env3", "multilayer", 3),
            ("small-env3", "rrt", 2),
        ]
        .iter()
        .map(|(e, p, n)| (e.to_string(), format!("geometric_{p}"), *n))
        .collect();
        assert_eq!(counts, want, "{db}");
    }
}

#[test]
fn cases_whose_log_names_would_clash_are_refused_before_anything_is_written() {
    let d = tmp("ompl_log_clash");
    let env1 = repo().join("experiments/scenes/env1.toml");
    let case = |label: &str| {
        format!(
            "[[case]]\nlabel = \"{label}\"\nscene = \"{}\"\nobject = \"cube\"\n",
            env1.display()
        )
    };
    let file = d.join("clash.toml");
    std::fs::write(
        &file,
        format!(
            "name = \"clash\"\ntitle = \"clash\"\nruns = 1\nplanners = [\"multilayer\"]\n{}{}",
            case("a b"),
            case("a/b")
        ),
    )
    .unwrap();
    let o = tandem()
        .arg("experiment")
        .arg(&file)
        .arg("--out")
        .arg(d.join("out"))
        .arg("--ompl-log")
        .arg(d.join("x.log"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("x-a_b.log"), "{err}");
    assert!(!d.join("out").exists() && !d.join("x-a_b.log").exists());
}
