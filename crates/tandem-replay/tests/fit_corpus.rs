//! A CI-sized subset of the fit's validation corpus (issue 36): one hand of each family, on
//! the three scenes and at both rates, fitted and replayed closed loop with no change. The whole corpus:
//! `cargo run --release -p tandem-replay --example fit_corpus`.
#![allow(clippy::unwrap_used, missing_docs)]

use std::path::PathBuf;
use tandem_replay::corpus::{CorpusOptions, corpus_scenes, details, evaluate, generate, table};
use tandem_session::hand_fit::DRAWS;

#[test]
fn a_subset_of_the_corpus_meets_the_targets() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../experiments/scenes");
    let scenes = corpus_scenes(&dir).unwrap();
    // The first 5 hands are one of each family, in env1 at 1 kHz; then a hand in shapes
    // (6), one on the generated floor (12), both at 1 kHz, and one in env1 at 90 Hz (18):
    // the same hands as in the whole corpus of seed 36.
    let all = generate(19, 36, &scenes);
    let hands: Vec<_> = [0, 1, 2, 3, 4, 6, 12, 18].map(|i| all[i].clone()).to_vec();
    assert_eq!(hands[7].rate_hz, 90.0);
    assert_ne!(hands[5].scene, hands[6].scene);
    let opts = CorpusOptions::default();
    let results: Vec<_> = hands
        .iter()
        .map(|h| evaluate(&scenes, h, &opts).unwrap())
        .collect();
    let report = format!("{}\n{}", table(&results), details(&results));
    println!("{report}");
    for r in &results {
        assert!(r.fit.is_some(), "{report}");
    }
    let time_ok = results.iter().filter(|r| r.time_ok()).count();
    let route_ok = results.iter().filter(|r| r.route_ok()).count();
    let n = results.len();
    assert!(time_ok + 1 >= n && route_ok + 1 >= n, "{report}");
    // Parameters the bootstrap says the data tell to 10 % are recovered to 10 %.
    let rec: Vec<_> = results
        .iter()
        .flat_map(|r| r.recovery())
        .filter(|r| r.identifiable)
        .collect();
    let ok = rec.iter().filter(|r| r.ok).count();
    assert!(rec.len() >= 2 * n && ok * 10 >= rec.len() * 9, "{report}");
    // Every fit has its bootstrap, and its estimate lies within its own intervals.
    for r in &results {
        let f = r.fit.as_ref().unwrap();
        let b = &f.quality.bootstrap;
        assert_eq!((b.draws, b.samples.len()), (DRAWS, DRAWS), "{report}");
        assert!(b.delay_s.contains(f.params.reaction_delay), "{report}");
        assert!(b.gain.lo <= f.gain && f.gain <= b.gain.hi, "{report}");
    }
}
