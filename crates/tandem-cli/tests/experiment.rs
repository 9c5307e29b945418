//! `tandem experiment`: CSV, Markdown and SVG outputs, and results that do not depend on the
//! number of worker threads (runs are seeded and gathered in run order).
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;

/// The CSV rows without the two planning-time columns (the only wall-clock figures).
fn without_times(csv: &str) -> Vec<String> {
    csv.lines()
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            cells[..cells.len() - 2].join(",")
        })
        .collect()
}

#[test]
fn experiment_results_are_the_same_on_one_or_two_threads() {
    let d = tmp("experiment");
    let file = d.join("small.toml");
    std::fs::write(
        &file,
        format!(
            r#"name = "small"
title = "small"
runs = 6
rrt_runs = 4
base_seed = 3
planners = ["multilayer", "rrt"]
output = "out"

[planner]
rrt_only_max_samples = 20000

[[case]]
label = "env1"
scene = "{env1}"
object = "cube"

[[case]]
label = "env3"
scene = "{env3}"
object = "cube"
"#,
            env1 = repo().join("experiments/scenes/env1.toml").display(),
            env3 = repo().join("experiments/scenes/env3.toml").display(),
        ),
    )
    .unwrap();
    let mut csvs = Vec::new();
    for threads in ["1", "2"] {
        let out = d.join(format!("out{threads}"));
        let stdout = ok(&tandem()
            .args([
                "experiment",
                file.to_str().unwrap(),
                "--threads",
                threads,
                "--out",
            ])
            .arg(&out)
            .output()
            .unwrap());
        assert!(
            stdout.contains("| env3 | env3 | cube | rrt | 4 |"),
            "{stdout}"
        );
        assert!(out.join("small.md").is_file() && out.join("small.svg").is_file());
        csvs.push(std::fs::read_to_string(out.join("small.csv")).unwrap());
    }
    let (one, two) = (without_times(&csvs[0]), without_times(&csvs[1]));
    assert_eq!(one, two);
    // Header + 2 cases × 2 planners, and the multilayer planner draws fewer random
    // configurations than RRT-only in both scenes (paper Fig. 10).
    assert_eq!(one.len(), 5, "{one:?}");
    let mean = |row: &str| row.split(',').nth(6).unwrap().parse::<f64>().unwrap();
    for scene in ["env1", "env3"] {
        let ml = one
            .iter()
            .find(|r| r.starts_with(&format!("{scene},{scene},cube,multilayer")))
            .unwrap();
        let rrt = one
            .iter()
            .find(|r| r.starts_with(&format!("{scene},{scene},cube,rrt")))
            .unwrap();
        assert!(mean(ml) < mean(rrt), "{ml} / {rrt}");
    }
}
