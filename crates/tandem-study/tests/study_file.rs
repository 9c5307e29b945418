//! Study files: validation errors name the line; sequences are deterministic and
//! counterbalanced.
#![allow(clippy::unwrap_used, missing_docs)]

use std::path::{Path, PathBuf};
use tandem_study::{Order, Study, StudyError};

fn experiments() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../experiments")
        .canonicalize()
        .unwrap()
}

/// A study with three conditions; `extra` is inserted after the header.
fn study_text(extra: &str, conditions: &str) -> String {
    let e = experiments();
    let env1 = e.join("scenes/env1.toml");
    let script = e.join("scripts/env1-fig11a-narrow-passage.toml");
    let default_conditions = format!(
        r#"
[[conditions]]
name = "a"
scene = "{env1}"
object = "cube"
script = "{script}"
[conditions.config]
guidance = true

[[conditions]]
name = "b"
scene = "{env1}"
object = "cube"
[conditions.config]
guidance = false

[[conditions]]
name = "c"
scene = "{env1}"
object = "cube"
duration = 5
"#,
        env1 = env1.display(),
        script = script.display()
    );
    format!(
        "id = \"t\"\nparticipants = \"^P[0-9]{{2}}$\"\ntrials_per_condition = 2\n{extra}\n{}",
        if conditions.is_empty() {
            default_conditions
        } else {
            conditions.to_string()
        }
    )
}

fn parse(text: &str) -> Result<Study, StudyError> {
    Study::parse("study.toml", text, Path::new("/"), Path::new("study.toml"))
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

/// Asserts the error is `study.toml:LINE:...` with LINE the line containing `needle`, and
/// that its message contains `what`.
fn assert_error_at(text: &str, needle: &str, what: &str) {
    let e = parse(text).unwrap_err().to_string();
    let line = line_of(text, needle);
    assert!(
        e.starts_with(&format!("study.toml:{line}:")),
        "expected line {line} ({needle}): {e}"
    );
    assert!(e.contains(what), "expected '{what}' in: {e}");
}

#[test]
fn the_example_study_loads() {
    let s = Study::load(&experiments().join("studies/guidance-env1.toml")).unwrap();
    assert_eq!(s.id, "guidance-env1");
    assert_eq!(s.order, Order::LatinSquare);
    assert_eq!(s.conditions.len(), 2);
    assert!(s.conditions[0].config.guidance);
    assert!(!s.conditions[1].config.guidance);
    assert_eq!(s.conditions[1].duration_s, 30.0);
    let seq = s.sequence("P01").unwrap();
    assert_eq!(seq.len(), 7);
    assert!(seq[0].practice);
    assert_eq!(seq[0].file, "01-guided.mcap");
}

#[test]
fn unknown_condition_in_the_order_list_names_its_line() {
    let t = study_text("condition_order = [\"a\",\n  \"zz\",\n  \"b\", \"c\"]", "");
    assert_error_at(&t, "\"zz\"", "unknown condition 'zz'");
    let t = study_text("practice = [\"a\", \"nope\"]", "");
    assert_error_at(&t, "practice", "unknown condition 'nope'");
    let t = study_text("condition_order = [\"a\", \"b\"]", "");
    assert_error_at(&t, "condition_order", "'c' is missing");
}

#[test]
fn unknown_scene_or_object_names_its_line() {
    let t = study_text("", "").replace(
        "scenes/env1.toml\"\nobject = \"cube\"\n[conditions.config]\nguidance = false",
        "scenes/env9.toml\"\nobject = \"cube\"\n[conditions.config]\nguidance = false",
    );
    assert_error_at(&t, "env9", "scene");
    assert!(parse(&t).unwrap_err().to_string().contains("env9.toml"));
    let t = study_text("", "").replacen(
        "object = \"cube\"\n[conditions.config]\nguidance = false",
        "object = \"sphere\"\n[conditions.config]\nguidance = false",
        1,
    );
    assert_error_at(&t, "sphere", "has no object 'sphere' (objects: cube)");
}

#[test]
fn zero_trials_and_bad_values_name_their_line() {
    let t = study_text("", "").replace("trials_per_condition = 2", "trials_per_condition = 0");
    assert_error_at(
        &t,
        "trials_per_condition",
        "trials_per_condition must be between 1 and 999, got 0",
    );
    assert_error_at(
        &study_text("order = \"random\"", ""),
        "order = ",
        "unknown order 'random'",
    );
    assert_error_at(
        &study_text("grouping = \"mixed\"", ""),
        "grouping",
        "unknown grouping",
    );
    let t = study_text("", "").replace("^P[0-9]{2}$", "P[0-9");
    assert_error_at(&t, "participants", "bad participant pattern");
    assert_error_at(
        &study_text("", "").replace("duration = 5", "duration = -1"),
        "duration = -1",
        "positive",
    );
    let t = study_text("", "").replace("guidance = false", "guidance = \"no\"");
    let e = parse(&t).unwrap_err().to_string();
    // The `[conditions.config]` header of condition b, the line above the bad key.
    let header = line_of(&t, "guidance = \"no\"") - 1;
    assert!(e.starts_with(&format!("study.toml:{header}:")), "{e}");
    assert!(e.contains("expected a boolean in `guidance`"), "{e}");
    assert!(e.contains("condition 'b': config"), "{e}");
    assert_error_at(
        &study_text("colour = 3", ""),
        "colour",
        "unknown field `colour`",
    );
    let dup = study_text("", "").replacen("name = \"b\"", "name = \"a\"", 1);
    let e = parse(&dup).unwrap_err().to_string();
    assert!(e.contains("declared twice"), "{e}");
}

#[test]
fn participant_ids_are_checked() {
    let s = parse(&study_text("", "")).unwrap();
    assert!(s.sequence("P07").is_ok());
    let e = s.sequence("P7").unwrap_err().to_string();
    assert!(
        e.contains("does not match the study's pattern '^P[0-9]{2}$'"),
        "{e}"
    );
}

#[test]
fn latin_square_rotates_rows_over_participants() {
    let s = parse(&study_text(
        "order = \"latin_square\"\npractice = [\"c\"]",
        "",
    ))
    .unwrap();
    let conds = |p: &str| {
        s.sequence(p)
            .unwrap()
            .iter()
            .map(|t| t.condition.clone())
            .collect::<Vec<_>>()
            .join("")
    };
    assert_eq!(conds("P01"), "caabbcc");
    assert_eq!(conds("P02"), "cbbccaa");
    assert_eq!(conds("P03"), "cccaabb");
    assert_eq!(conds("P04"), conds("P01"));
    let seq = s.sequence("P02").unwrap();
    assert!(seq[0].practice && !seq[1].practice);
    assert_eq!(seq[0].repetition, 1);
    assert_eq!(seq[6].repetition, 2);
    assert_eq!(
        seq.iter().map(|t| t.file.as_str()).collect::<Vec<_>>()[..3],
        ["01-c.mcap", "02-b.mcap", "03-b.mcap"]
    );

    let i = parse(&study_text(
        "order = \"latin_square\"\ngrouping = \"interleaved\"",
        "",
    ))
    .unwrap();
    let conds = i
        .sequence("P02")
        .unwrap()
        .iter()
        .map(|t| t.condition.clone())
        .collect::<String>();
    assert_eq!(conds, "bcabca");
}

#[test]
fn fixed_order_and_seeded_shuffle_are_deterministic() {
    let f = parse(&study_text("condition_order = [\"c\", \"a\", \"b\"]", "")).unwrap();
    for p in ["P01", "P02"] {
        let c: String = f
            .sequence(p)
            .unwrap()
            .iter()
            .map(|t| t.condition.clone())
            .collect();
        assert_eq!(c, "ccaabb");
    }
    let s = parse(&study_text("order = \"shuffle\"", "")).unwrap();
    let mut distinct = std::collections::BTreeSet::new();
    for n in 1..=12 {
        let p = format!("P{n:02}");
        let a = s.sequence(&p).unwrap();
        assert_eq!(
            a,
            s.sequence(&p).unwrap(),
            "same participant, same sequence"
        );
        let c: String = a.iter().map(|t| t.condition.clone()).collect();
        assert_eq!(c.len(), 6);
        for x in ["a", "b", "c"] {
            assert_eq!(c.matches(x).count(), 2);
        }
        distinct.insert(c);
    }
    assert!(distinct.len() > 1, "the shuffle depends on the participant");
    // Seeds depend on study, participant and index only.
    let a = f.sequence("P01").unwrap();
    let b = f.sequence("P02").unwrap();
    assert_ne!(a[0].seed, b[0].seed);
    assert_ne!(a[0].seed, a[1].seed);
    assert_eq!(a[0].seed, tandem_study::trial_seed("t", "P01", 1));
}
