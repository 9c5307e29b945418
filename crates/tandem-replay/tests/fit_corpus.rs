//! A CI-sized subset of the fit's validation corpus (issue 36): one hand of each family, at
//! both rates, fitted and replayed closed loop with no change. The whole corpus:
//! `cargo run --release -p tandem-replay --example fit_corpus`.
#![allow(clippy::unwrap_used, missing_docs)]

use std::path::PathBuf;
use tandem_replay::corpus::{CorpusOptions, corpus_scenes, details, evaluate, generate, table};

#[test]
fn a_subset_of_the_corpus_meets_the_targets() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../experiments/scenes");
    let scenes = corpus_scenes(&dir).unwrap();
    // The first 5 hands are one of each family, in env1 at 1 kHz.
    let hands = generate(5, 36, &scenes);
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
    assert!(time_ok >= 4 && route_ok >= 4, "{report}");
}
