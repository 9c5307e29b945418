//! Benchmark of closed triangle meshes at CAD sizes: building the whole model (parse the OBJ,
//! weld and check the mesh, BVH, octree, places, borders, graph) of a scene whose only
//! obstacle is a closed UV sphere of ~100k and ~400k triangles, and the cost of one collision
//! check of a box object against it (`Obstacle::intersects_at`, the planner's path) at seeded
//! random poses across the surface, just outside it (within the object's size), deep
//! inside, and outside the sphere within its bounds.
//! `cargo bench -p tandem-model --bench mesh_model`.
#![allow(missing_docs, clippy::unwrap_used)]
#![allow(
    clippy::disallowed_methods,
    reason = "a synthetic mesh: any values do (issue 37)"
)]

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use std::hint::black_box;
use tandem_model::{BuildOptions, EnvironmentModel};
use tandem_model::{Scene, SeededRng};

/// Sphere radius, metres (centred in a 2 m workspace).
const R: f64 = 0.75;

/// A closed UV sphere of radius `r` centred on the origin: `2 · lon · (lat − 1)` triangles.
fn sphere_obj(r: f64, lat: usize, lon: usize) -> String {
    let mut s = String::with_capacity(64 * lat * lon);
    s += &format!("v 0 0 {r}\n");
    for i in 1..lat {
        let th = std::f64::consts::PI * i as f64 / lat as f64;
        for j in 0..lon {
            let ph = std::f64::consts::TAU * j as f64 / lon as f64;
            let (x, y, z) = (
                r * th.sin() * ph.cos(),
                r * th.sin() * ph.sin(),
                r * th.cos(),
            );
            s += &format!("v {x} {y} {z}\n");
        }
    }
    s += &format!("v 0 0 {}\n", -r);
    let ring = |i: usize, j: usize| 2 + (i - 1) * lon + j % lon;
    let south = 2 + (lat - 1) * lon;
    for j in 0..lon {
        s += &format!("f 1 {} {}\n", ring(1, j), ring(1, j + 1));
        s += &format!("f {south} {} {}\n", ring(lat - 1, j + 1), ring(lat - 1, j));
    }
    for i in 1..lat - 1 {
        for j in 0..lon {
            let (a, b) = (ring(i, j), ring(i, j + 1));
            let (c, d) = (ring(i + 1, j), ring(i + 1, j + 1));
            s += &format!("f {a} {c} {d}\nf {a} {d} {b}\n");
        }
    }
    s
}

const SCENE: &str = r#"name = "sphere"

[workspace]
min = [0.0, 0.0, 0.0]
max = [2.0, 2.0, 2.0]

[[obstacles]]
name = "ball"
shape = { kind = "mesh", file = "sphere.obj" }
pose = { position = [1.0, 1.0, 1.0] }

[[objects]]
name = "probe"
shape = { kind = "box", half_extents = [0.05, 0.03, 0.02] }
start = { position = [0.06, 1.0, 1.0] }
goal = { position = [1.94, 1.0, 1.0] }

[[places]]
name = "all"
region = { min = [0.0, 0.0, 0.0], max = [2.0, 2.0, 2.0] }
complexity = "low"
"#;

fn build(obj: &[u8]) -> EnvironmentModel {
    let scene = Scene::parse("sphere.toml", SCENE, &mut |_| Ok(obj.to_vec())).unwrap();
    EnvironmentModel::build(scene, &BuildOptions::default()).unwrap()
}

/// 1024 seeded poses whose distance from the sphere's centre is in `[lo, hi)` (directions
/// and orientations uniform), kept inside the sphere's bounds.
fn poses(rng: &mut SeededRng, lo: f64, hi: f64) -> Vec<Isometry3<f64>> {
    let mut out = Vec::new();
    while out.len() < 1024 {
        let d = Vector3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
        let p = d * rng.range(lo, hi);
        if p.abs().max() > R {
            continue;
        }
        let q = Quaternion::new(rng.normal(), rng.normal(), rng.normal(), rng.normal());
        out.push(Isometry3::from_parts(
            Translation3::from(p + Vector3::repeat(1.0)),
            UnitQuaternion::from_quaternion(q),
        ));
    }
    out
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("mesh_model");
    g.sample_size(10);
    for (label, lat, lon) in [("100k", 160, 320), ("400k", 320, 640)] {
        let obj = sphere_obj(R, lat, lon).into_bytes();
        let model = build(&obj);
        let tris = model.scene.obstacles[0]
            .shape
            .surface
            .as_ref()
            .unwrap()
            .mesh
            .triangles
            .len();
        let counts = model.free_space.counts();
        eprintln!("{label}: {tris} triangles, octree leaves {counts:?}");
        g.bench_function(format!("build/{label}"), |b| {
            b.iter(|| black_box(build(black_box(&obj))))
        });
        let o = &model.scene.obstacles[0];
        let shape = &model.scene.objects[0].shape;
        let mut rng = SeededRng::new(7);
        for (case, lo, hi) in [
            ("near", R - 0.06, R + 0.06),
            ("near_outside", R + 0.03, R + 0.12),
            ("inside", 0.0, 0.5 * R),
            ("outside", 1.1 * R, 1.7 * R),
        ] {
            let ps = poses(&mut rng, lo, hi);
            let hits = ps.iter().filter(|p| o.intersects_at(0.0, shape, p)).count();
            eprintln!("{label}/{case}: {hits} of {} poses collide", ps.len());
            let mut k = 0usize;
            g.bench_function(format!("check/{label}/{case}"), |b| {
                b.iter(|| {
                    k = (k + 1) % ps.len();
                    black_box(o.intersects_at(0.0, shape, black_box(&ps[k])))
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
