//! The README's tour runs top to bottom on a fresh clone: every `$T …` line of its `sh` block,
//! in order, in a scratch folder holding a copy of `experiments/` (what a new user has after
//! `git clone`), with the debug binary for `$T`. Only Fig. 14 is left out (17 minutes).
//! `doctor` may exit 7 (a loop threshold missed on a loaded machine): it ran and reported;
//! a line that says "(exit N)" must end with N.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::path::Path;
use std::process::Command;

/// The tour's command lines (continuations joined), from README.md.
fn tour_lines(readme: &str) -> Vec<String> {
    let start = readme.find("## A tour").expect("README has a tour");
    let block = &readme[start..];
    let open = block.find("```sh\n").expect("the tour is an sh block") + 6;
    let close = open + block[open..].find("```").unwrap();
    let mut lines = Vec::new();
    let mut pending = String::new();
    for line in block[open..close].lines() {
        let line = line.trim_end();
        if let Some(head) = line.strip_suffix('\\') {
            pending.push_str(head);
            continue;
        }
        pending.push_str(line);
        let full = std::mem::take(&mut pending);
        if full.trim_start().starts_with("$T ") {
            lines.push(full.trim().to_string());
        }
    }
    lines
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let dest = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_tree(&e.path(), &dest);
        } else {
            std::fs::copy(e.path(), dest).unwrap();
        }
    }
}

#[test]
fn the_readme_tour_runs_in_order_on_a_fresh_copy() {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let lines = tour_lines(&readme);
    assert!(lines.len() >= 20, "{lines:?}");
    let d = tmp("readme-tour");
    copy_tree(&repo().join("experiments"), &d.join("experiments"));
    let _ = std::fs::remove_dir_all(d.join("experiments/results"));
    let bin = env!("CARGO_BIN_EXE_tandem");
    for line in lines.iter().filter(|l| !l.contains("fig14.toml")) {
        let started = std::time::Instant::now();
        let out = Command::new("sh")
            .arg("-c")
            .arg(line)
            .env("T", bin)
            .current_dir(&d)
            .output()
            .unwrap();
        let code = out.status.code();
        // A line may say which other exit it ends with, e.g. "(exit 4)": a plan with no path.
        let stated = line
            .split("(exit ")
            .nth(1)
            .and_then(|r| r.split(')').next())
            .and_then(|n| n.parse::<i32>().ok());
        let allowed = if line.contains("$T doctor") {
            matches!(code, Some(0 | 7))
        } else {
            code == Some(stated.unwrap_or(0))
        };
        assert!(
            allowed,
            "README tour line failed ({code:?}): {line}\nstdout:\n{}\nstderr:\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        eprintln!("{:>6.1} s  {line}", started.elapsed().as_secs_f64());
    }
    // What the lines say they make is there.
    for made in [
        "trial.mcap",
        "trial.rrd",
        "trial.parquet",
        "replayed.mcap",
        "cf.md",
        "recordings/guidance-env1/P01/study.json",
        "recordings/guidance-env1/report/summary.csv",
        "tables",
        "gen.json",
    ] {
        assert!(d.join(made).exists(), "the tour did not make {made}");
    }
}

#[test]
fn the_shipped_variant_is_the_worked_example_of_the_config_docs() {
    let doc = std::fs::read_to_string(repo().join("docs/config.md")).unwrap();
    let shipped = std::fs::read_to_string(repo().join("experiments/variants/gentle.toml")).unwrap();
    let body: String = shipped
        .lines()
        .skip_while(|l| l.starts_with('#'))
        .map(|l| format!("{l}\n"))
        .collect();
    assert!(
        doc.contains(&body),
        "experiments/variants/gentle.toml differs from docs/config.md's worked variant"
    );
}
