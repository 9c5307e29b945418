//! The determinism contract pinned: the digest of one trial's outputs is committed. If a change
//! to the planner stack is intended, regenerate with
//! `TANDEM_BLESS=1 cargo test -p tandem-session --test golden_digest` and commit the new file
//! together with the change (and the replay diff report of the golden recordings).
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;

#[test]
fn pinned_digest_of_a_fig11a_trial() {
    let m = model("env1");
    let (s, _) = run(
        &m,
        "cube",
        script("env1-fig11a-narrow-passage.toml"),
        42,
        30.0,
    );
    let path = repo().join("crates/tandem-session/tests/golden/env1-fig11a-seed42.digest");
    if std::env::var_os("TANDEM_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, format!("{}\n", s.digest)).unwrap();
    }
    let pinned = std::fs::read_to_string(&path)
        .unwrap_or_else(|_| panic!("missing {}; run with TANDEM_BLESS=1 once", path.display()));
    assert_eq!(
        s.digest,
        pinned.trim(),
        "the output stream of the pinned trial changed ({} ticks, {} plans)",
        s.ticks,
        s.topological_paths.len()
    );
}
