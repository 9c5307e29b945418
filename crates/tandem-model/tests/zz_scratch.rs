#![allow(clippy::unwrap_used, missing_docs)]
mod common;
use tandem_model::environment::PlaceSource;

#[test]
fn dump() {
    let names: Vec<String> = std::env::var("SCENES").unwrap_or("env1".into()).split(',').map(String::from).collect();
    for n in names {
        for src in [PlaceSource::Auto, PlaceSource::Identify] {
            let t = std::time::Instant::now();
            let m = common::build(&n, src);
            println!("== {n} {src:?} built in {:?}; leaves {:?}", t.elapsed(), m.free_space.counts());
            for p in &m.places {
                println!("  {} {:?} {:?} {:?} clut={}", p.name, p.region.min, p.region.max, p.complexity, p.cluttered);
            }
            for b in &m.borders {
                println!("  {} {:?} c={:?}", b.label, b.places, b.center);
            }
        }
    }
}
