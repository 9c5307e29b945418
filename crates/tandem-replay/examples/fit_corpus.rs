//! The whole validation corpus of the participant fit and closed-loop replay (issue 36):
//! `cargo run --release -p tandem-replay --example fit_corpus -- [HANDS] [SEED]` prints the
//! target table, then one line per hand (default: 60 hands, seed 36).
#![allow(clippy::unwrap_used, clippy::print_stdout)]

use std::path::PathBuf;
use tandem_replay::corpus::{CorpusOptions, corpus_scenes, details, evaluate, generate, table};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(60);
    let seed: u64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(36);
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../experiments/scenes");
    let scenes = corpus_scenes(&dir).unwrap();
    let hands = generate(n, seed, &scenes);
    let opts = CorpusOptions::default();
    // Two threads: whole hands, results in corpus order.
    let results: Vec<_> = std::thread::scope(|s| {
        let chunks: Vec<_> = hands
            .chunks(hands.len().div_ceil(2).max(1))
            .map(|c| {
                s.spawn(|| {
                    c.iter()
                        .map(|h| evaluate(&scenes, h, &opts).unwrap())
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        chunks.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    println!("{}", table(&results));
    println!("{}", details(&results));
}
