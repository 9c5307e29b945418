//! The golden recordings of `recordings/golden/` replay bit-identical: any unintended change
//! to the planner stack fails here. See `recordings/README.md` to regenerate them when a
//! change is intended.
#![allow(clippy::unwrap_used, missing_docs)]

use std::path::PathBuf;
use tandem_replay::list_recordings;
use tandem_replay::{ReplayOptions, replay_file};

#[test]
fn every_golden_recording_replays_bit_identical() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../recordings/golden");
    let list = list_recordings(&[dir]).unwrap();
    assert!(list.len() >= 5, "golden recordings missing: {list:?}");
    let mut scenes = Vec::new();
    for path in &list {
        assert!(
            std::fs::metadata(path).unwrap().len() < 1_000_000,
            "{} is over 1 MB",
            path.display()
        );
        let rep = replay_file(path, &ReplayOptions::default()).unwrap();
        assert!(rep.damage.is_none(), "{}: {:?}", path.display(), rep.damage);
        assert!(
            rep.ticks > 1000,
            "{}: only {} ticks",
            path.display(),
            rep.ticks
        );
        assert!(
            rep.bit_identical,
            "{} no longer replays bit-identical:\n{}",
            path.display(),
            rep.to_markdown()
        );
        scenes.push(rep.scene);
    }
    scenes.sort();
    scenes.dedup();
    assert_eq!(scenes, ["env1", "env2", "env3", "env4", "shapes"]);
}

/// Schema v1 recordings (one JSON message per channel and tick) are still read: the former
/// golden of env1 (Fig. 11 a), recorded before issue 37 moved the elementary functions to the
/// `libm` crate, replays whole (every tick, no damage) with the same plans, and its replayed
/// digest is pinned, so a change in how v1 inputs are read fails here. Its outputs differ
/// from the recorded ones by an ulp in the intent probabilities and the moving obstacle's
/// poses (the platform's libm then); `TANDEM_BLESS=1` re-pins the digest when the stack's
/// outputs change on purpose.
#[test]
fn a_v1_recording_is_still_read_whole() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let path = root.join("recordings/v1/env1-fig11a.mcap");
    let rep = replay_file(&path, &ReplayOptions::default()).unwrap();
    assert!(rep.damage.is_none(), "{:?}", rep.damage);
    assert_eq!(rep.ticks, 2001, "{}", rep.to_markdown());
    assert_eq!(
        rep.recorded_metrics.topological_paths,
        rep.replayed_metrics.topological_paths,
        "{}",
        rep.to_markdown()
    );
    assert_eq!(
        rep.recorded_metrics.random_configurations,
        rep.replayed_metrics.random_configurations,
        "{}",
        rep.to_markdown()
    );
    let pinned = root.join("crates/tandem-replay/tests/golden/v1-env1-fig11a-replayed.digest");
    if std::env::var_os("TANDEM_BLESS").is_some() {
        std::fs::create_dir_all(pinned.parent().unwrap()).unwrap();
        std::fs::write(&pinned, format!("{}\n", rep.replayed_digest)).unwrap();
    }
    let want = std::fs::read_to_string(&pinned)
        .unwrap_or_else(|_| panic!("missing {}; run with TANDEM_BLESS=1 once", pinned.display()));
    assert_eq!(rep.replayed_digest, want.trim(), "{}", rep.to_markdown());
}
