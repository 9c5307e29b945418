//! The obstacles of a scene as world axis-aligned boxes, for planners outside Tandem: the
//! input of the OMPL comparison (`experiments/bench/ompl-compare.sh`, which plans with native
//! OMPL's RRTConnect on the same obstacles as `benches/planning.rs`).
//!
//!   cargo run --release --locked -p tandem-planner --example obstacle_boxes -- SCENE OBJECT
//!
//! The model is built as the planning bench builds it (`Scene::parse`, meshes resolved
//! relative to the scene's directory, then `EnvironmentModel::build` with the default
//! options). Printed to stdout, as JSON:
//!
//! * `workspace`: `min`, `max` (metres);
//! * `obstacles`: per obstacle its `name`, `kind` (`fixed` / `moving`) and `parts`: every
//!   convex part's world bounds at session time 0 (`min`, `max`), with two flags:
//!   `axis_aligned_box` (the part is a box, `local_box`, whose world rotation maps axes to
//!   axes: every rotation-matrix entry is 0 or ±1 within 1e-12) and `aabb_exact` (the part's
//!   hull points include all 8 corners of its world bounds, so the part *is* its bounds — true
//!   also for the hull-built slabs of a pierced wall). A part with neither flag is larger as
//!   its bounds: a test against the bounds is conservative. An obstacle with a surface mesh
//!   has one more part, `"source": "surface"`, the mesh's world bounds (never exact);
//! * `object`: the object named OBJECT, its `start` and `goal` positions, its `half_extents`
//!   and `local_min` / `local_max` (its bounds in its own frame, `shape.local_aabb`), and
//!   `axis_aligned_box` (one box part, not rotated at start or goal);
//! * `summary`: counts of parts, exact boxes and exact bounds.
#![allow(clippy::unwrap_used, missing_docs)]

use nalgebra::{Isometry3, Point3};
use parry3d_f64::bounding_volume::Aabb;
use serde_json::{Value, json};
use std::path::Path;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_model::{ConvexPart, PlacedPart, axis_aligned};

/// `[x, y, z]` of a point.
fn xyz(p: &Point3<f64>) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// True if the hull points of `part`, placed by `pose`, include all 8 corners of `aabb`
/// (within 1e-9 m): the part then fills its bounds.
fn fills(part: &ConvexPart, pose: &Isometry3<f64>, aabb: &Aabb) -> bool {
    let world: Vec<Point3<f64>> = part.points.iter().map(|p| pose * p).collect();
    aabb.vertices()
        .iter()
        .all(|c| world.iter().any(|w| (w - c).abs().max() < 1e-9))
}

/// One part's JSON entry.
fn part_json(part: &ConvexPart, placed: &PlacedPart, pose: &Isometry3<f64>) -> Value {
    json!({
        "min": xyz(&placed.aabb.mins),
        "max": xyz(&placed.aabb.maxs),
        "axis_aligned_box": part.local_box.is_some() && axis_aligned(&placed.iso.rotation),
        "aabb_exact": fills(part, pose, &placed.aabb),
    })
}

/// Every obstacle's JSON entry, and the counts of parts, exact boxes and exact bounds.
fn obstacles_json(scene: &Scene) -> (Vec<Value>, (usize, usize, usize)) {
    let (mut parts, mut boxes, mut exact) = (0usize, 0usize, 0usize);
    let mut obstacles = Vec::new();
    for o in &scene.obstacles {
        let pose = o.pose_at(0.0);
        let mut entries: Vec<Value> = match o.fixed_parts() {
            Some((placed, _)) => (o.shape.parts.iter().zip(placed))
                .map(|(part, pp)| part_json(part, pp, &pose))
                .collect(),
            None => o
                .parts_at(0.0)
                .map(|(part, pp)| part_json(part, &pp, &pose))
                .collect(),
        };
        for e in &entries {
            parts += 1;
            boxes += usize::from(e["axis_aligned_box"] == true);
            exact += usize::from(e["aabb_exact"] == true);
        }
        if let Some(s) = &o.shape.surface {
            let b = s.shape.compute_aabb(&pose);
            parts += 1;
            entries.push(json!({
                "min": xyz(&b.mins),
                "max": xyz(&b.maxs),
                "axis_aligned_box": false,
                "aabb_exact": false,
                "source": "surface",
            }));
        }
        obstacles.push(json!({
            "name": o.name,
            "kind": if o.motion.is_some() { "moving" } else { "fixed" },
            "parts": entries,
        }));
    }
    (obstacles, (parts, boxes, exact))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 3 {
        eprintln!("usage: obstacle_boxes SCENE.toml OBJECT");
        std::process::exit(2);
    }
    let path = Path::new(&args[1]);
    let dir = path.parent().unwrap_or(Path::new("."));
    let text = std::fs::read_to_string(path).unwrap();
    let mut resolve = |m: &str| std::fs::read(dir.join(m)).map_err(|e| e.to_string());
    let scene = Scene::parse(&path.display().to_string(), &text, &mut resolve).unwrap();
    let model = EnvironmentModel::build(scene, &BuildOptions::default()).unwrap();
    let scene = &model.scene;

    let (obstacles, (parts, boxes, exact)) = obstacles_json(scene);

    let Some(obj) = scene.object(&args[2]) else {
        let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
        eprintln!(
            "no object '{}' in {} (objects: {names:?})",
            args[2], scene.file
        );
        std::process::exit(2);
    };
    let la = &obj.shape.local_aabb;
    let object_box = obj.shape.surface.is_none()
        && obj.shape.parts.len() == 1
        && obj.shape.parts[0].local_box.is_some()
        && obj.start.rotation.angle() < 1e-12
        && obj.goal.rotation.angle() < 1e-12;
    let t = |iso: &Isometry3<f64>| {
        let v = iso.translation.vector;
        [v.x, v.y, v.z]
    };
    let out = json!({
        "scene": scene.name,
        "file": scene.file,
        "time": 0.0,
        "workspace": { "min": xyz(&scene.workspace.mins), "max": xyz(&scene.workspace.maxs) },
        "object": {
            "name": obj.name,
            "start": t(&obj.start),
            "goal": t(&obj.goal),
            "half_extents": [la.half_extents().x, la.half_extents().y, la.half_extents().z],
            "local_min": xyz(&la.mins),
            "local_max": xyz(&la.maxs),
            "axis_aligned_box": object_box,
        },
        "obstacles": obstacles,
        "summary": { "parts": parts, "axis_aligned_boxes": boxes, "aabb_exact": exact },
    });
    println!("{}", serde_json::to_string_pretty(&out).unwrap());
}
