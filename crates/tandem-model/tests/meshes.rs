//! Triangle meshes as obstacles: a closed mesh is a solid (octree cells inside it are fixed,
//! an object inside it collides, a start or goal inside it is refused), an open mesh is a
//! surface (with a warning), a mesh cube answers every collision query exactly as the
//! equivalent box does, a 100k-triangle mesh builds, the shipped housing scene is watertight,
//! and bad mesh input is a located error, never a panic.
#![allow(clippy::unwrap_used, missing_docs)]
#![allow(
    clippy::disallowed_methods,
    reason = "test meshes: any values do (issue 37)"
)]

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use std::path::Path;
use tandem_model::Obstacle;
use tandem_model::{BuildOptions, EnvironmentModel};
use tandem_model::{CellClass, FreeSpace};
use tandem_model::{MAX_MESH_TRIANGLES, MeshError, TriangleMesh, parse_mesh, prepare_mesh};
use tandem_model::{MeshLoadError, Shape, ShapeSpec, build_shape};
use tandem_model::{ModelError, Scene, SeededRng};

// ---------------------------------------------------------------------------------------
// Mesh generators.

/// An axis-aligned cube of half side `h` centred on the origin, as OBJ text (quads wound
/// outwards); `skip` leaves out one face (0..6), making the mesh open.
fn cube_obj(h: f64, skip: Option<usize>) -> String {
    let mut s = String::new();
    for z in [-h, h] {
        for y in [-h, h] {
            for x in [-h, h] {
                s += &format!("v {x} {y} {z}\n");
            }
        }
    }
    // Vertex k = x bit 0, y bit 1, z bit 2 (1-based in OBJ).
    let faces = [
        [1, 3, 4, 2], // z-
        [5, 6, 8, 7], // z+
        [1, 2, 6, 5], // y-
        [3, 7, 8, 4], // y+
        [1, 5, 7, 3], // x-
        [2, 4, 8, 6], // x+
    ];
    for (i, f) in faces.iter().enumerate() {
        if Some(i) != skip {
            s += &format!("f {} {} {} {}\n", f[0], f[1], f[2], f[3]);
        }
    }
    s
}

/// A closed UV sphere of radius `r` centred on the origin: `2 · lon · (lat − 1)` triangles.
fn sphere_obj(r: f64, lat: usize, lon: usize) -> String {
    let mut s = String::with_capacity(64 * lat * lon);
    s += &format!("v 0 0 {r}\n");
    for i in 1..lat {
        let th = std::f64::consts::PI * i as f64 / lat as f64;
        for j in 0..lon {
            let ph = std::f64::consts::TAU * j as f64 / lon as f64;
            s += &format!(
                "v {} {} {}\n",
                r * th.sin() * ph.cos(),
                r * th.sin() * ph.sin(),
                r * th.cos()
            );
        }
    }
    s += &format!("v 0 0 {}\n", -r);
    let ring = |i: usize, j: usize| 2 + (i - 1) * lon + j % lon; // 1-based, ring i in 1..lat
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

// ---------------------------------------------------------------------------------------
// Scenes.

const CUBE_FILE: &str = "cube.obj";

fn scene_text(shape: &str, rotation: [f64; 3], goal: [f64; 3]) -> String {
    format!(
        r#"name = "mesh test"

[workspace]
min = [0.0, 0.0, 0.0]
max = [4.0, 4.0, 4.0]

[octree]
min_cell = 0.25

[[obstacles]]
name = "block"
shape = {shape}
pose = {{ position = [2.0, 2.0, 2.0], rotation_deg = {rotation:?} }}

[[objects]]
name = "probe"
shape = {{ kind = "box", half_extents = [0.1, 0.1, 0.1] }}
start = {{ position = [0.3, 0.3, 0.3] }}
goal = {{ position = {goal:?} }}
"#
    )
}

fn mesh_shape(file: &str) -> String {
    format!(r#"{{ kind = "mesh", file = "{file}" }}"#)
}

const BOX_SHAPE: &str = r#"{ kind = "box", half_extents = [1.0, 1.0, 1.0] }"#;

fn parse(text: &str, files: &[(&str, Vec<u8>)]) -> Result<Scene, ModelError> {
    Scene::parse("s.toml", text, &mut |name| {
        files
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, b)| b.clone())
            .ok_or_else(|| format!("no file '{name}'"))
    })
}

fn cube_files() -> Vec<(&'static str, Vec<u8>)> {
    vec![
        (CUBE_FILE, cube_obj(1.0, None).into_bytes()),
        ("open.obj", cube_obj(1.0, Some(1)).into_bytes()),
    ]
}

fn cube_scene(rotation: [f64; 3]) -> Scene {
    parse(
        &scene_text(&mesh_shape(CUBE_FILE), rotation, [3.7, 3.7, 3.7]),
        &cube_files(),
    )
    .unwrap()
}

fn box_scene(rotation: [f64; 3]) -> Scene {
    parse(&scene_text(BOX_SHAPE, rotation, [3.7, 3.7, 3.7]), &[]).unwrap()
}

fn octree(scene: &Scene) -> FreeSpace {
    FreeSpace::build(&scene.workspace, &scene.obstacles, scene.min_cell)
}

/// 1-based line of the first line of `text` containing `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

fn no_mesh(_: &str) -> Result<TriangleMesh, MeshLoadError> {
    Err(MeshLoadError::Unavailable("no meshes".into()))
}

fn box_shape(he: [f64; 3]) -> Shape {
    build_shape(&ShapeSpec::Box { half_extents: he }, &mut no_mesh).unwrap()
}

/// A five-branch star prism (eight convex parts).
fn star_shape() -> Shape {
    let text = r#"kind = "prism"
height = 0.2
profile = { star = 5, radius = 0.35, inner_radius = 0.15 }
"#;
    let spec: ShapeSpec = toml::from_str(text).unwrap();
    build_shape(&spec, &mut no_mesh).unwrap()
}

fn random_pose(rng: &mut SeededRng, lo: f64, hi: f64) -> Isometry3<f64> {
    let q = Quaternion::new(rng.normal(), rng.normal(), rng.normal(), rng.normal());
    Isometry3::from_parts(
        Translation3::new(rng.range(lo, hi), rng.range(lo, hi), rng.range(lo, hi)),
        UnitQuaternion::from_quaternion(q),
    )
}

/// Every collision answer of `o` against `shape` at `pose`, through every path.
fn answers(o: &Obstacle, shape: &Shape, pose: &Isometry3<f64>) -> [bool; 3] {
    [
        o.intersects_at(0.0, shape, pose),
        o.shape.intersects(&o.pose, shape, pose),
        shape.intersects(pose, &o.shape, &o.pose),
    ]
}

// ---------------------------------------------------------------------------------------
// Closed meshes are solids.

#[test]
fn closed_cube_fills_the_octree_and_matches_the_box() {
    let scene = cube_scene([0.0; 3]);
    let s = scene.obstacles[0].shape.surface.as_ref().unwrap();
    assert!(s.closed && s.open_edges == 0);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let fs = octree(&scene);
    let counts = fs.counts();
    assert!(counts.fixed > 0, "{counts:?}");
    let inside = |p: Point3<f64>| (0..3).all(|k| (1.0..=3.0).contains(&p[k]));
    for l in fs.leaves() {
        let want = if inside(l.aabb.center()) {
            CellClass::Fixed
        } else {
            CellClass::Free
        };
        assert_eq!(l.class, want, "leaf {:?}", l.aabb);
    }
    // The solid's inside stops splitting early: [2,3]^3 is one fixed leaf at depth 2.
    let centre = fs.leaves()[fs.locate(&[2.0, 2.0, 2.0]).unwrap()];
    assert_eq!(centre.class, CellClass::Fixed);
    assert_eq!(centre.depth, 2);
    assert!(centre.depth < fs.max_depth());
    // Same leaves, same classes as the equivalent box, axis-aligned and rotated.
    for rot in [[0.0; 3], [30.0, 20.0, 10.0]] {
        let (a, b) = (octree(&cube_scene(rot)), octree(&box_scene(rot)));
        assert_eq!(a.leaves(), b.leaves(), "rotation {rot:?}");
    }
}

#[test]
fn a_goal_inside_the_closed_mesh_is_refused_where_it_is_written() {
    let text = scene_text(&mesh_shape(CUBE_FILE), [0.0; 3], [2.0, 2.25, 2.0]);
    let err = parse(&text, &cube_files()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, ModelError::Invalid { .. }), "{msg}");
    assert!(
        msg.contains(
            "object 'probe': goal [2.0, 2.25, 2.0] is inside the closed mesh 'cube.obj' of obstacle 'block'"
        ),
        "{msg}"
    );
    assert_eq!(err.location().line, line_of(&text, "goal ="), "{msg}");
    assert!(msg.starts_with(&format!("s.toml:{}:", line_of(&text, "goal ="))));
    // Straddling the surface is a plain collision.
    let text = scene_text(&mesh_shape(CUBE_FILE), [0.0; 3], [3.05, 2.0, 2.0]);
    let msg = parse(&text, &cube_files()).unwrap_err().to_string();
    assert!(
        msg.contains("is in collision with obstacle 'block'"),
        "{msg}"
    );
}

#[test]
fn an_open_mesh_is_a_surface_with_a_warning() {
    let text = scene_text(&mesh_shape("open.obj"), [0.0; 3], [2.0, 2.0, 2.0]);
    let scene = parse(&text, &cube_files()).expect("a goal inside an open mesh is free");
    let s = scene.obstacles[0].shape.surface.as_ref().unwrap();
    assert!(!s.closed);
    assert_eq!(s.open_edges, 4);
    let line = line_of(&text, "kind = \"mesh\"");
    assert_eq!(
        scene.warnings,
        vec![format!(
            "s.toml:{line}:9: obstacle 'block': mesh 'open.obj' is not closed (4 boundary or non-manifold edges): treated as a surface, its inside is free space"
        )]
    );
    let fs = octree(&scene);
    let centre = fs.leaves()[fs.locate(&[2.0, 2.0, 2.0]).unwrap()];
    assert_eq!(centre.class, CellClass::Free);
    assert!(fs.counts().fixed > 0, "the surface itself is occupied");
    let o = &scene.obstacles[0];
    let probe = box_shape([0.2; 3]);
    assert_eq!(
        answers(o, &probe, &Isometry3::translation(2.0, 2.0, 2.0)),
        [false; 3]
    );
    assert_eq!(
        answers(o, &probe, &Isometry3::translation(2.0, 2.0, 1.0)),
        [true; 3],
        "across the bottom face (the top one is missing)"
    );
}

#[test]
fn inside_collides_outside_does_not_straddling_does() {
    let scene = cube_scene([0.0; 3]);
    let o = &scene.obstacles[0];
    for shape in [box_shape([0.2, 0.1, 0.3]), star_shape()] {
        let rot = UnitQuaternion::from_euler_angles(0.3, -0.2, 0.7);
        let at = |x: f64, y: f64, z: f64| Isometry3::from_parts(Translation3::new(x, y, z), rot);
        assert_eq!(answers(o, &shape, &at(2.0, 2.1, 1.9)), [true; 3], "inside");
        assert_eq!(
            answers(o, &shape, &at(0.5, 0.5, 0.5)),
            [false; 3],
            "outside"
        );
        assert_eq!(
            answers(o, &shape, &at(3.0, 2.0, 2.0)),
            [true; 3],
            "straddling"
        );
    }
    // Boxes (octree cells, places) inside, outside, across.
    let id = o.pose;
    let b = |lo: f64, hi: f64| Aabb::new(Point3::new(lo, lo, lo), Point3::new(hi, hi, hi));
    assert!(o.shape.intersects_aabb(&id, &b(1.5, 2.5)));
    assert!(o.shape.contains_aabb(&id, &b(1.5, 2.5)));
    assert!(
        o.shape.contains_aabb(&id, &b(1.0, 3.0)),
        "faces on the surface"
    );
    assert!(!o.shape.intersects_aabb(&id, &b(0.1, 0.5)));
    assert!(!o.shape.contains_aabb(&id, &b(0.1, 0.5)));
    assert!(o.shape.intersects_aabb(&id, &b(2.5, 3.5)));
    assert!(!o.shape.contains_aabb(&id, &b(2.5, 3.5)));
    assert!(
        o.shape.intersects_aabb(&id, &b(0.5, 3.5)),
        "box around the mesh"
    );
}

#[test]
fn mesh_cube_and_box_agree_on_seeded_random_poses() {
    let mut rng = SeededRng::new(13);
    let mut seen = [0usize; 3]; // free, hit with the centre outside, hit with it inside
    for rot in [[0.0; 3], [30.0, 20.0, 10.0]] {
        let (mesh, solid) = (cube_scene(rot), box_scene(rot));
        let (m, b) = (&mesh.obstacles[0], &solid.obstacles[0]);
        for shape in [box_shape([0.3, 0.15, 0.1]), star_shape()] {
            for k in 0..300 {
                let pose = random_pose(&mut rng, 0.2, 3.8);
                let want = answers(b, &shape, &pose);
                assert_eq!(want[0], want[1]);
                assert_eq!(want[0], want[2]);
                assert_eq!(
                    answers(m, &shape, &pose),
                    want,
                    "pose {k} {pose:?} rot {rot:?}"
                );
                let c = pose.translation.vector;
                let centre_in = m
                    .shape
                    .contains_aabb(&m.pose, &Aabb::new(c.into(), c.into()));
                seen[usize::from(want[0]) + usize::from(want[0] && centre_in)] += 1;
                // Random boxes: the octree's queries.
                let he = Vector3::new(
                    rng.range(0.01, 0.6),
                    rng.range(0.01, 0.6),
                    rng.range(0.01, 0.6),
                );
                let q = Aabb::new(Point3::from(c - he), Point3::from(c + he));
                assert_eq!(
                    m.shape.intersects_aabb(&m.pose, &q),
                    b.shape.intersects_aabb(&b.pose, &q),
                    "box {q:?}"
                );
                assert_eq!(
                    m.shape.contains_aabb(&m.pose, &q),
                    b.shape.contains_aabb(&b.pose, &q),
                    "box {q:?}"
                );
            }
        }
    }
    assert!(
        seen.iter().all(|&n| n > 50),
        "every case is exercised: {seen:?}"
    );
}

// ---------------------------------------------------------------------------------------
// Real CAD sizes.

#[test]
fn a_100k_triangle_sphere_builds_its_model() {
    let obj = sphere_obj(0.75, 160, 320);
    let text = r#"name = "sphere"

[workspace]
min = [0.0, 0.0, 0.0]
max = [2.0, 2.0, 2.0]

[[obstacles]]
name = "ball"
shape = { kind = "mesh", file = "sphere.obj" }
pose = { position = [1.0, 1.0, 1.0] }

[[objects]]
name = "probe"
shape = { kind = "box", half_extents = [0.05, 0.05, 0.05] }
start = { position = [0.1, 1.0, 1.0] }
goal = { position = [1.9, 1.0, 1.0] }

[[places]]
name = "all"
region = { min = [0.0, 0.0, 0.0], max = [2.0, 2.0, 2.0] }
complexity = "low"
"#;
    let scene = parse(text, &[("sphere.obj", obj.into_bytes())]).unwrap();
    let s = scene.obstacles[0].shape.surface.as_ref().unwrap();
    assert!(
        s.mesh.triangles.len() >= 100_000,
        "{}",
        s.mesh.triangles.len()
    );
    assert!(s.closed);
    let model = EnvironmentModel::build(scene, &BuildOptions::default()).unwrap();
    let fs = &model.free_space;
    let centre = fs.leaves()[fs.locate(&[1.0, 1.0, 1.0]).unwrap()];
    assert_eq!(centre.class, CellClass::Fixed);
    assert!(centre.depth < fs.max_depth());
    let probe = box_shape([0.05; 3]);
    assert!(model.collides_fixed(&probe, &Isometry3::translation(1.2, 0.9, 1.1)));
    assert!(!model.collides_fixed(&probe, &Isometry3::translation(0.1, 0.1, 0.1)));
}

// ---------------------------------------------------------------------------------------
// The shipped mesh scene.

#[test]
fn the_housing_scene_is_watertight_and_valid() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments/scenes/housing.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let dir = path.parent().unwrap().to_path_buf();
    let scene = Scene::parse("housing.toml", &text, &mut |name| {
        std::fs::read(dir.join(name)).map_err(|e| e.to_string())
    })
    .unwrap();
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let housing = scene
        .obstacles
        .iter()
        .find(|o| o.name == "housing")
        .unwrap();
    let s = housing.shape.surface.as_ref().unwrap();
    assert!(s.closed && s.open_edges == 0, "housing.obj is watertight");
    // The mesh as written is already outward and welded.
    let raw = parse_mesh(
        "housing.obj",
        &std::fs::read(dir.join("meshes/housing.obj")).unwrap(),
    )
    .unwrap();
    let (_, topo) = prepare_mesh(raw, 1.0).unwrap();
    assert!(
        topo.closed && !topo.flipped && topo.removed_vertices == 0,
        "{topo:?}"
    );
    // Walls are solid, the cavity and the opening are free.
    let part = &scene.object("part").unwrap().shape;
    let at = |x: f64, y: f64, z: f64| Isometry3::translation(x, y, z);
    assert!(
        !housing.intersects_at(0.0, part, &at(0.875, 1.0, 0.84375)),
        "cavity"
    );
    assert!(
        !housing.intersects_at(0.0, part, &at(1.22, 1.0, 0.84375)),
        "opening"
    );
    let small = box_shape([0.01; 3]);
    assert!(
        housing.intersects_at(0.0, &small, &at(0.53, 1.0, 0.84)),
        "inside the -x wall"
    );
    let model = EnvironmentModel::build(scene, &BuildOptions::default()).unwrap();
    let fs = &model.free_space;
    let wall = fs.leaves()[fs.locate(&[0.53, 1.0, 0.84]).unwrap()];
    assert_eq!(wall.class, CellClass::Fixed);
    let cavity = fs.leaves()[fs.locate(&[0.875, 1.0, 0.84]).unwrap()];
    assert_eq!(cavity.class, CellClass::Free);
    assert_eq!(model.places.len(), 3);
    assert_eq!(model.borders.len(), 2);
}

// ---------------------------------------------------------------------------------------
// Bad mesh input.

/// Parses the cube scene with `file` resolving to `bytes` (and `extra` in the shape).
fn bad(file: &str, extra: &str, bytes: Vec<u8>) -> (String, ModelError) {
    let shape = format!(r#"{{ kind = "mesh", file = "{file}"{extra} }}"#);
    let text = scene_text(&shape, [0.0; 3], [3.7, 3.7, 3.7]);
    let err = parse(&text, &[(file, bytes)]).unwrap_err();
    (text, err)
}

#[test]
fn bad_mesh_input_is_a_located_error() {
    let mut stl_header = vec![0u8; 80];
    stl_header.extend_from_slice(&10_000_000u32.to_le_bytes());
    let mut huge_face = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\nf");
    for _ in 0..MAX_MESH_TRIANGLES + 3 {
        huge_face += " 1";
    }
    let garbage: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    let cube = cube_obj(1.0, None).into_bytes();
    let cases: Vec<(&str, &str, Vec<u8>, &str)> = vec![
        ("e.obj", "", Vec::new(), "the file is empty"),
        (
            "g.obj",
            "",
            garbage.clone(),
            "not a text mesh file: invalid UTF-8 at byte",
        ),
        ("g.stl", "", garbage, "not an STL file"),
        (
            "t.obj",
            "",
            b"hello\nworld\n".to_vec(),
            "mesh has no triangles",
        ),
        ("x.ply", "", cube.clone(), "unknown mesh format"),
        (
            "n.obj",
            "",
            b"v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n".to_vec(),
            "line 3: vertex 3 has a non-finite coordinate",
        ),
        (
            "i.obj",
            "",
            b"v 0 0 0\nv 1 0 inf\nv 0 1 0\nf 1 2 3\n".to_vec(),
            "line 2: vertex 2 has a non-finite coordinate",
        ),
        (
            "c.obj",
            ", scale = 1e-308",
            cube.clone(),
            "largest side is 2e-308 m, below 1e-9 m",
        ),
        ("c.obj", ", scale = 1e300", cube.clone(), "beyond ±1e9 m"),
        (
            "d.obj",
            "",
            b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n".to_vec(),
            "all 2 triangles are degenerate",
        ),
        (
            "h.stl",
            "",
            stl_header,
            "binary STL header declares 10000000 triangles (500000084 bytes) but the file has 84 bytes",
        ),
        (
            "f.obj",
            "",
            huge_face.into_bytes(),
            "more than 2000000 triangles",
        ),
        (
            "o.obj",
            "",
            b"v 0 0 0\nf 1 2 3\n".to_vec(),
            "line 2: face index 2 out of range",
        ),
    ];
    for (file, extra, bytes, fragment) in cases {
        let (text, err) = bad(file, extra, bytes);
        let msg = err.to_string();
        assert!(matches!(err, ModelError::Mesh { .. }), "{file}: {msg}");
        assert!(msg.contains(fragment), "{file}: {msg}");
        let line = line_of(&text, "kind = \"mesh\"");
        assert!(
            msg.starts_with(&format!("s.toml:{line}:9: mesh '{file}': ")),
            "{file}: {msg}"
        );
    }
    // The resolver's refusal (e.g. a path leaving the scene's folder) reaches the user located.
    let text = scene_text(&mesh_shape("../x.obj"), [0.0; 3], [3.7, 3.7, 3.7]);
    let err = Scene::parse("s.toml", &text, &mut |_| {
        Err("mesh paths must be relative to the scene file and stay below it".into())
    })
    .unwrap_err();
    let line = line_of(&text, "kind = \"mesh\"");
    assert_eq!(
        err.to_string(),
        format!(
            "s.toml:{line}:9: mesh '../x.obj': mesh paths must be relative to the scene file and stay below it"
        )
    );
}

#[test]
fn mesh_errors_carry_their_values() {
    let mut obj = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    for _ in 0..=MAX_MESH_TRIANGLES {
        obj += "f 1 2 3\n";
    }
    assert_eq!(
        parse_mesh("a.obj", obj.as_bytes()),
        Err(MeshError::TooManyTriangles {
            count: MAX_MESH_TRIANGLES + 1,
            limit: MAX_MESH_TRIANGLES
        })
    );
    assert_eq!(
        parse_mesh("a.obj", b"v 0 0 0\nv 1 0 0\nv 0 -inf 0\n"),
        Err(MeshError::NonFinite { line: 3, vertex: 3 })
    );
    // A binary STL with a NaN vertex.
    let mut stl = vec![0u8; 80];
    stl.extend_from_slice(&1u32.to_le_bytes());
    stl.extend_from_slice(&[0u8; 12]);
    for c in [0f32, 0., 0., 1., 0., 0., 0., f32::NAN, 0.] {
        stl.extend_from_slice(&c.to_le_bytes());
    }
    stl.extend_from_slice(&[0u8; 2]);
    assert_eq!(
        parse_mesh("a.stl", &stl),
        Err(MeshError::NonFiniteFacet { facet: 1 })
    );
    // Degenerate triangles are dropped; the rest stays.
    let mut obj = cube_obj(1.0, None);
    obj += "f 1 1 2\nf 1 2 1\n";
    let (m, t) = prepare_mesh(parse_mesh("c.obj", obj.as_bytes()).unwrap(), 1.0).unwrap();
    assert_eq!(t.dropped_degenerate, 2);
    assert_eq!(m.triangles.len(), 12);
    assert!(t.closed);
    // An STL cube (unwelded, 36 vertices) is welded and closed.
    let cube = parse_mesh("c.obj", cube_obj(0.5, None).as_bytes()).unwrap();
    let mut stl = vec![0u8; 80];
    stl.extend_from_slice(&(cube.triangles.len() as u32).to_le_bytes());
    for t in &cube.triangles {
        stl.extend_from_slice(&[0u8; 12]);
        for &i in t {
            for c in cube.vertices[i as usize] {
                stl.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        stl.extend_from_slice(&[0u8; 2]);
    }
    let (m, t) = prepare_mesh(parse_mesh("c.stl", &stl).unwrap(), 1.0).unwrap();
    assert!(t.closed, "{t:?}");
    assert_eq!((m.vertices.len(), t.removed_vertices), (8, 28));
}
