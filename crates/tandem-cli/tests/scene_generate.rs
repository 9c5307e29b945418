//! `tandem scene generate` end to end: generate → `scene check` → `plan` on generated scenes
//! (the planning half of the corpus check of issue 13; the topology half is
//! `tandem-model/tests/generated_corpus.rs`).
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::path::Path;
use tandem_model::scene_generator::{GeneratorConfig, generate};

/// Corpus seeds planned through the binary (1 to 3 floors, see `GeneratorConfig::corpus`).
const PLAN_SEEDS: [u64; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9];

fn generate_to(dir: &Path, cfg: &GeneratorConfig) -> (std::path::PathBuf, std::path::PathBuf) {
    let scene = dir.join(format!("{}.toml", cfg.scene_name()));
    let truth = dir.join(format!("{}.json", cfg.scene_name()));
    let kind = cfg.kind.word();
    let out = tandem()
        .args(["scene", "generate", "--kind", kind])
        .args(["--seed", &cfg.seed.to_string()])
        .args(["--floors", &cfg.floors.to_string()])
        .arg("--out")
        .arg(&scene)
        .arg("--truth")
        .arg(&truth)
        .output()
        .unwrap();
    ok(&out);
    (scene, truth)
}

/// What went wrong with one seed, if anything.
fn check_and_plan(dir: &Path, seed: u64) -> Option<String> {
    let cfg = GeneratorConfig::corpus(seed);
    let (scene, truth) = generate_to(dir, &cfg);
    let g = generate(&cfg);
    assert_eq!(
        std::fs::read_to_string(&scene).unwrap(),
        g.toml,
        "seed {seed}: the CLI writes the library's bytes"
    );
    for (name, bytes) in &g.meshes {
        assert_eq!(
            &std::fs::read(dir.join(name)).unwrap(),
            bytes,
            "mesh {name}"
        );
    }
    let t: serde_json::Value = serde_json::from_slice(&std::fs::read(&truth).unwrap()).unwrap();
    assert_eq!(t["rooms"].as_array().unwrap().len(), g.truth.rooms.len());
    assert_eq!(t["doors"].as_array().unwrap().len(), g.truth.doors.len());

    let check = tandem()
        .args(["scene", "check", "--json"])
        .arg(&scene)
        .output()
        .unwrap();
    if !check.status.success() {
        return Some(format!(
            "scene check failed: {}",
            String::from_utf8_lossy(&check.stderr).trim()
        ));
    }
    let plan = tandem()
        .args(["plan", "--object", "cube", "--json", "--scene"])
        .arg(&scene)
        .output()
        .unwrap();
    if !plan.status.success() {
        return Some(format!(
            "plan failed: {}",
            String::from_utf8_lossy(&plan.stderr).trim()
        ));
    }
    let p: serde_json::Value = serde_json::from_slice(&plan.stdout).unwrap();
    if p["success"] != serde_json::Value::Bool(true) {
        return Some(format!(
            "plan unsuccessful after {} samples, topological path {}",
            p["random_configurations"], p["topological_path"]
        ));
    }
    None
}

#[test]
fn generated_scenes_check_and_plan() {
    let dir = tmp("scene_generate_plan");
    let mut failures = Vec::new();
    for seed in PLAN_SEEDS {
        if let Some(why) = check_and_plan(&dir, seed) {
            eprintln!("seed {seed}: {why}");
            failures.push(seed);
        }
    }
    eprintln!(
        "generated scenes: {} of {} plan from start to goal",
        PLAN_SEEDS.len() - failures.len(),
        PLAN_SEEDS.len()
    );
    assert!(failures.is_empty(), "seeds {failures:?} do not plan");
}

#[test]
fn generate_prints_to_stdout_and_writes_meshes_and_the_large_floor() {
    let dir = tmp("scene_generate_files");
    // Standard output: a one-floor seed without meshes.
    let seed = (0..100)
        .find(|&s| generate(&GeneratorConfig::rooms(s, 1)).meshes.is_empty())
        .unwrap();
    let out = tandem()
        .args(["scene", "generate", "--seed", &seed.to_string()])
        .output()
        .unwrap();
    assert_eq!(ok(&out), generate(&GeneratorConfig::rooms(seed, 1)).toml);

    // A seed with a mesh obstacle: the mesh goes next to --out, and the scene checks.
    let seed = (0..100)
        .find(|&s| !generate(&GeneratorConfig::rooms(s, 1)).meshes.is_empty())
        .unwrap();
    let cfg = GeneratorConfig::rooms(seed, 1);
    let (scene, _) = generate_to(&dir, &cfg);
    for (name, bytes) in &generate(&cfg).meshes {
        assert_eq!(&std::fs::read(dir.join(name)).unwrap(), bytes);
    }
    let text = std::fs::read_to_string(&scene).unwrap();
    assert!(text.contains("kind = \"mesh\""));

    // The large floor.
    let (floor, truth) = generate_to(&dir, &GeneratorConfig::floor(1));
    let text = std::fs::read_to_string(&floor).unwrap();
    assert!(text.matches("[[obstacles]]").count() >= 2000);
    assert!(text.contains("rotation_deg"));
    assert!(truth.exists());

    // Bad arguments are refused by clap.
    let out = tandem()
        .args(["scene", "generate", "--floors", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
}
