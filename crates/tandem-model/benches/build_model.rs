//! Benchmark of building each paper scene's full model: parse, octree, places, borders,
//! graph. `cargo bench -p tandem-model --bench build_model`.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use tandem_model::Scene;
use tandem_model::scene_generator::{GeneratorConfig, generate};
use tandem_model::{BuildOptions, EnvironmentModel, PlaceSource};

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
    floor(c);
}

/// The generated 60 x 40 x 3 m building floors: `floor` (thousands of wall boxes, some at an
/// angle, 0.8 m doors) and `office_floor` (the same size as a cluttered, scanned office: the
/// issue 39 target of 0.5 s): the whole model build with identified places (parse, octree,
/// raster, rooms, passages, borders, graph). Prints each floor's size once.
fn floor(c: &mut Criterion) {
    floor_bench(c, "floor_60x40", GeneratorConfig::floor(1));
    floor_bench(c, "office_floor_60x40", GeneratorConfig::office_floor(1));
}

/// One generated floor's build, named `{label}/identified`.
fn floor_bench(c: &mut Criterion, label: &str, cfg: GeneratorConfig) {
    let generated = generate(&cfg);
    let m = EnvironmentModel::build(generated.parse().unwrap(), &BuildOptions::default()).unwrap();
    let dims = m.free_space.grid_dims();
    println!(
        "{label}: {} obstacles, grid {}x{}x{} (cell {:.3} m), {} octree leaves, {} places, {} borders, {} doors in the truth",
        m.scene.obstacles.len(),
        dims[0],
        dims[1],
        dims[2],
        m.free_space.min_cell_size().max(),
        m.free_space.leaves().len(),
        m.places.len(),
        m.borders.len(),
        generated.truth.doors.len()
    );
    let mut g = c.benchmark_group("build_model");
    g.sample_size(10);
    g.bench_function(format!("{label}/identified"), |b| {
        b.iter(|| {
            let scene = generated.parse().unwrap();
            black_box(EnvironmentModel::build(scene, &BuildOptions::default()).unwrap())
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
