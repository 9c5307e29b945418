//! ARCHITECTURE.md names only what exists: every file or folder path it quotes, every module of
//! its code map's tables, and the module of every `tandem_crate::module::…` path.
#![allow(clippy::unwrap_used, missing_docs)]

use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The text between backticks, in order.
fn quoted(doc: &str) -> Vec<&str> {
    doc.split('`').skip(1).step_by(2).collect()
}

/// Source folders of the workspace's crates.
fn source_dirs(root: &Path) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(root.join("crates"))
        .unwrap()
        .map(|e| e.unwrap().path().join("src"))
        .collect();
    dirs.push(root.join("viewer/src"));
    dirs
}

/// A crate's module `name` (a file or a folder with `mod.rs`).
fn module_exists(src: &Path, name: &str) -> bool {
    src.join(format!("{name}.rs")).is_file() || src.join(name).join("mod.rs").is_file()
}

const TOP: [&str; 10] = [
    "crates/",
    "viewer/",
    "experiments/",
    "docs/",
    "tests/",
    "recordings/",
    "examples/",
    "fuzz/",
    "scripts/",
    ".ci/",
];

#[test]
fn every_path_and_module_architecture_md_names_exists() {
    let root = repo();
    let doc = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let mut missing = Vec::new();
    for q in quoted(&doc) {
        if q.contains(' ') || q.contains('<') || q.contains('*') {
            continue;
        }
        if TOP.iter().any(|t| q.starts_with(t)) {
            if !root.join(q.trim_end_matches('/')).exists() {
                missing.push(q.to_string());
            }
        } else if q.ends_with(".rs") && q.contains('/') {
            // A file inside a crate's sources (`geometric_planner/sweep.rs`, `web/http.rs`).
            let found = source_dirs(&root).iter().any(|s| s.join(q).is_file())
                || std::fs::read_dir(root.join("crates"))
                    .unwrap()
                    .any(|e| e.unwrap().path().join(q).is_file());
            if !found {
                missing.push(q.to_string());
            }
        } else if let Some(rest) = q.strip_prefix("tandem_") {
            // `tandem_model::scene::MAX_OBSTACLES`: the crate and, when lower case, its module.
            let mut parts = rest.split("::");
            let krate = parts.next().unwrap();
            let dir = if krate == "viewer" {
                root.join("viewer")
            } else {
                root.join("crates")
                    .join(format!("tandem-{}", krate.replace('_', "-")))
            };
            if !dir.join("Cargo.toml").is_file() {
                missing.push(q.to_string());
                continue;
            }
            if let Some(m) = parts.next().filter(|m| {
                m.chars().next().is_some_and(|c| c.is_ascii_lowercase())
                    && parts.clone().count() > 0
            }) && !module_exists(&dir.join("src"), m)
            {
                missing.push(q.to_string());
            }
        }
    }
    // The code map's tables: `| paper | module | …` rows of a crate's section.
    let mut src: Option<PathBuf> = None;
    for line in doc.lines() {
        if let Some(h) = line.strip_prefix("### `") {
            let dir = h.split('`').next().unwrap().trim_end_matches('/');
            src = Some(root.join(dir).join("src"));
        } else if line.starts_with("## ") {
            src = None;
        } else if let (Some(s), true) = (&src, line.starts_with('|')) {
            let cells: Vec<&str> = line.split('|').collect();
            if let Some(m) = cells.get(2).and_then(|c| quoted(c).first().copied())
                && m.chars().all(|c| c.is_ascii_lowercase() || c == '_')
                && !module_exists(s, m)
            {
                missing.push(format!("{} module {m}", s.display()));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "ARCHITECTURE.md names what does not exist: {missing:?}"
    );
}
