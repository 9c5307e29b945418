//! The golden recordings of `recordings/golden/` replay bit-identical: any unintended change
//! to the planner stack fails here. See `recordings/README.md` to regenerate them when a
//! change is intended.
#![allow(clippy::unwrap_used, missing_docs)]

use std::path::PathBuf;
use tandem_replay::batch::list_recordings;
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
