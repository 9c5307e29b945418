//! Benchmark of building each paper scene's full model: parse, octree, places, borders,
//! graph. `cargo bench -p tandem-model --bench build_model`.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use tandem_model::Scene;
use tandem_model::environment::{BuildOptions, EnvironmentModel, PlaceSource};

fn scene_text(name: &str) -> String {
    let p =
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../experiments/scenes/{name}.toml"));
    std::fs::read_to_string(p).unwrap()
}

fn build(name: &str, text: &str, places: PlaceSource) -> EnvironmentModel {
    let scene = Scene::parse_str(&format!("{name}.toml"), text).unwrap();
    EnvironmentModel::build(scene, &BuildOptions { places }).unwrap()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("build_model");
    g.sample_size(20);
    for name in ["env1", "env2", "env3", "env4", "shapes"] {
        let text = scene_text(name);
        g.bench_function(format!("{name}/declared"), |b| {
            b.iter(|| black_box(build(name, black_box(&text), PlaceSource::Auto)))
        });
        g.bench_function(format!("{name}/identified"), |b| {
            b.iter(|| black_box(build(name, black_box(&text), PlaceSource::Identify)))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
