//! Shared helpers of the planner tests: inline scenes, paper scene loading, and an independent
//! dense collision check of plans.
#![allow(dead_code, clippy::unwrap_used, missing_docs)]

use nalgebra::Isometry3;
use std::path::PathBuf;
use tandem_model::interpolate;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_planner::Plan;

/// Two rooms joined by two corridors around a fixed block: P3 (south, very high) and P4
/// (north, average, cluttered by the moving obstacle M which sits on the straight line between
/// P4's borders at t = 0).
pub const CORRIDORS: &str = r#"
name = "corridors"
[workspace]
min = [0.0, 0.0, 0.0]
max = [6.0, 4.0, 2.0]
[octree]
min_cell = 0.125

[[obstacles]]
name = "W"
shape = { kind = "box", half_extents = [0.6, 1.2, 1.0] }
pose = { position = [3.0, 2.0, 1.0] }

[[obstacles]]
name = "M"
shape = { kind = "box", half_extents = [0.1, 0.15, 0.15] }
pose = { position = [3.0, 3.6, 1.0] }
motion = { kind = "back_and_forth", to = { position = [3.0, 3.6, 1.6] }, period = 4.0 }

[[objects]]
name = "cube"
shape = { kind = "box", half_extents = [0.1, 0.1, 0.1] }
start = { position = [1.0, 2.0, 1.0] }
goal = { position = [5.0, 2.0, 1.0] }

[[places]]
name = "P1"
region = { min = [0.0, 0.0, 0.0], max = [2.2, 4.0, 2.0] }
complexity = "low"
[[places]]
name = "P2"
region = { min = [3.8, 0.0, 0.0], max = [6.0, 4.0, 2.0] }
complexity = "low"
[[places]]
name = "P3"
region = { min = [2.0, 0.0, 0.0], max = [4.0, 0.8, 2.0] }
complexity = "very_high"
[[places]]
name = "P4"
region = { min = [2.0, 3.2, 0.0], max = [4.0, 4.0, 2.0] }
complexity = "average"
"#;

/// Two disconnected pairs of places: {P1, P2} and {P3, P4}.
pub const DISCONNECTED: &str = r#"
name = "disconnected"
[workspace]
min = [0.0, 0.0, 0.0]
max = [4.0, 4.0, 2.0]
[[objects]]
name = "cube"
shape = { kind = "box", half_extents = [0.1, 0.1, 0.1] }
start = { position = [0.5, 0.5, 0.5] }
goal = { position = [3.5, 3.5, 0.5] }
[[places]]
name = "P1"
region = { min = [0.0, 0.0, 0.0], max = [2.0, 2.0, 2.0] }
complexity = "low"
[[places]]
name = "P2"
region = { min = [1.5, 0.0, 0.0], max = [4.0, 2.0, 2.0] }
complexity = "low"
[[places]]
name = "P3"
region = { min = [0.0, 3.0, 0.0], max = [2.0, 4.0, 2.0] }
complexity = "low"
[[places]]
name = "P4"
region = { min = [1.5, 3.0, 0.0], max = [4.0, 4.0, 2.0] }
complexity = "low"
"#;

/// A wall at x = 2 pierced by four holes (y = 0.8 triangular, 1.6 square, 2.4 round,
/// 3.2 pentagonal; all at z = 1); rooms L1 (x < 1.9) and L2 (x > 2.1), low; every hole place
/// is `high` with its shape tag. Objects are prisms extruded along world x (same
/// orientation as the wall: local x → world y, local y → world z, local z → world x).
/// Table 3 geometry: the star (outer 0.27) only fits the pentagon (circumradius 0.30); the
/// round hole (r 0.22) is smaller than the star, the square (half side 0.212) and triangle
/// (inradius 0.15) too.
pub const HOLES: &str = r#"
name = "holes"
[workspace]
min = [0.0, 0.0, 0.0]
max = [4.0, 4.0, 2.0]
[octree]
min_cell = 0.125

[[obstacles]]
name = "wall"
shape = { kind = "pierced_wall", size = [4.4, 2.4], thickness = 0.1, holes = [
  { name = "triangle", center = [-1.2, 0.0], profile = { regular = 3, radius = 0.3 } },
  { name = "square", center = [-0.4, 0.0], profile = { regular = 4, radius = 0.3 } },
  { name = "round", center = [0.4, 0.0], profile = { circle = true, radius = 0.22 } },
  { name = "pentagon", center = [1.2, 0.0], profile = { regular = 5, radius = 0.3 } },
] }
pose = { position = [2.0, 2.0, 1.0], rotation_deg = [90.0, 0.0, 90.0] }

[[objects]]
name = "star"
shape_tag = "star"
shape = { kind = "prism", profile = { star = 5, radius = 0.27, inner_radius = 0.12 }, height = 0.08 }
start = { position = [1.0, 1.0, 1.0], rotation_deg = [90.0, 0.0, 90.0] }
goal = { position = [3.0, 1.0, 1.0], rotation_deg = [90.0, 0.0, 90.0] }

[[objects]]
name = "triangle"
shape_tag = "triangular"
shape = { kind = "prism", profile = { regular = 3, radius = 0.2 }, height = 0.08 }
start = { position = [1.0, 1.0, 1.0], rotation_deg = [90.0, 0.0, 90.0] }
goal = { position = [3.0, 1.0, 1.0], rotation_deg = [90.0, 0.0, 90.0] }

[[places]]
name = "L1"
region = { min = [0.0, 0.0, 0.0], max = [1.9, 4.0, 2.0] }
complexity = "low"
[[places]]
name = "L2"
region = { min = [2.1, 0.0, 0.0], max = [4.0, 4.0, 2.0] }
complexity = "low"
[[places]]
name = "Htri"
region = { min = [1.8, 0.5, 0.7], max = [2.2, 1.1, 1.3] }
complexity = "high"
shape = "triangular"
[[places]]
name = "Hsq"
region = { min = [1.8, 1.3, 0.7], max = [2.2, 1.9, 1.3] }
complexity = "high"
shape = "square"
[[places]]
name = "Hround"
region = { min = [1.8, 2.1, 0.7], max = [2.2, 2.7, 1.3] }
complexity = "high"
shape = "round"
[[places]]
name = "Hpent"
region = { min = [1.8, 2.9, 0.7], max = [2.2, 3.5, 1.3] }
complexity = "high"
shape = "pentagonal"
"#;

pub fn build(text: &str) -> EnvironmentModel {
    let scene = Scene::parse_str("inline.toml", text).unwrap();
    EnvironmentModel::build(scene, &BuildOptions::default()).unwrap()
}

pub fn scenes_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../experiments/scenes")
}

/// Loads `experiments/scenes/<name>.toml` if it exists.
pub fn paper_scene(name: &str) -> Option<EnvironmentModel> {
    let dir = scenes_dir();
    let path = dir.join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path).ok()?;
    let mut resolve = |m: &str| std::fs::read(dir.join(m)).map_err(|e| e.to_string());
    let scene = Scene::parse(&path.display().to_string(), &text, &mut resolve).unwrap();
    Some(EnvironmentModel::build(scene, &BuildOptions::default()).unwrap())
}

pub fn place_id(model: &EnvironmentModel, name: &str) -> tandem_model::PlaceId {
    model
        .place_named(name)
        .unwrap_or_else(|| panic!("no place {name}"))
        .id
}

pub fn place_names(
    model: &EnvironmentModel,
    path: &tandem_planner::TopologicalPath,
) -> Vec<String> {
    path.steps
        .iter()
        .map(|s| model.place(s.place).name.clone())
        .collect()
}

/// Checks every local path of the plan by its own dense sampling (1 cm, 0.01 rad), at the
/// plan's time, not trusting the planner. Returns the first colliding configuration.
pub fn first_collision(
    model: &EnvironmentModel,
    plan: &Plan,
    object: &str,
) -> Option<(usize, Isometry3<f64>)> {
    let shape = &model.object(object).unwrap().shape;
    for step in &plan.steps {
        for w in step.path.windows(2) {
            let a = w[0].to_isometry().unwrap();
            let b = w[1].to_isometry().unwrap();
            let dp = (b.translation.vector - a.translation.vector).norm();
            let da = a.rotation.angle_to(&b.rotation);
            let n = ((dp / 0.01).max(da / 0.01).ceil() as usize).max(1);
            for k in 0..=n {
                let q = interpolate(&a, &b, k as f64 / n as f64);
                if model.collides_at(shape, &q, plan.at_time)
                    || !inside_workspace_tight(model, shape, &q)
                {
                    return Some((step.index, q));
                }
            }
        }
    }
    None
}

/// Exact "inside the workspace" test from the convex parts' bounds
/// (`EnvironmentModel::inside_workspace` uses the rotated local box, which is loose).
pub fn inside_workspace_tight(
    model: &EnvironmentModel,
    shape: &tandem_model::Shape,
    pose: &Isometry3<f64>,
) -> bool {
    shape.parts.iter().all(|p| {
        let b = p.shape.compute_aabb(&(pose * p.offset));
        tandem_model::inside_workspace(&model.scene.workspace, &b)
    })
}
