//! The static layers of a scene model in Rerun, drawn to be read at a glance: obstacles solid
//! with their edges, places as outlines coloured by complexity and named once (their fills
//! hidden by default), borders and the topological graph (edge distances hidden by default),
//! and the colour legend (an annotation context, so hovering names the class, plus a
//! markdown legend view).
//!
//! Lines and points are sized in UI points, not metres, so a 4 m room and a 60 m floor read
//! the same.

use crate::logger::{Out, f3, mesh_of, sanitize, transform_of, ui};
use std::collections::BTreeMap;
use tandem_model::CellClass;
use tandem_model::TriangleMesh;
use tandem_model::{Complexity, EnvironmentModel, ObstacleId, Pose};
use tandem_session::PoseMsg;

/// Class ids of the annotation context (`world`): place complexity and octree cell class.
const CLASS_FREE: u16 = 11;
const CLASS_FIXED: u16 = 12;
const CLASS_MOVING: u16 = 13;

/// Angle between two faces above which their shared edge is drawn, degrees.
const FEATURE_EDGE_DEG: f64 = 20.0;

/// Colour of a complexity level, green (low) to red (very high), with alpha.
pub(crate) fn complexity_color(c: Complexity, alpha: u8) -> rerun::Color {
    let (r, g, b) = match c {
        Complexity::Low => (40, 170, 60),
        Complexity::Average => (200, 170, 20),
        Complexity::High => (235, 120, 20),
        Complexity::VeryHigh => (210, 30, 30),
    };
    rerun::Color::from_unmultiplied_rgba(r, g, b, alpha)
}

fn complexity_class(c: Complexity) -> u16 {
    match c {
        Complexity::Low => 1,
        Complexity::Average => 2,
        Complexity::High => 3,
        Complexity::VeryHigh => 4,
    }
}

/// Colour of fixed obstacles (opaque) and of moving ones.
pub(crate) fn obstacle_color() -> rerun::Color {
    rerun::Color::from_rgb(176, 180, 192)
}
pub(crate) fn moving_obstacle_color() -> rerun::Color {
    rerun::Color::from_rgb(235, 140, 40)
}

/// The markdown of the legend view.
pub(crate) const LEGEND_MARKDOWN: &str = "\
**Places**: outlines named on their floor, by complexity: green low, yellow average, orange \
high, red very high; magenta = cluttered (RRT inside). Fills, octree: eye icon in the \
blueprint panel.

**Obstacles**: grey fixed, orange moving. **Borders**: blue slabs, named on hover.

**Plan**: thick orange = topological path (when comparing: the trial's colour, translucent); \
white = geometric path; dots = milestones (green once reached).

**Object**: its shape (blue) with a dot on it, its trail (last 10 s) and whole path; red \
arrow = guidance force, yellow = torque.";

/// Logs the annotation context (class names and colours) at `{root}world`.
fn annotation_context(out: &mut Out, root: &str) {
    let rgba = |c: rerun::Color| c.0;
    let mut classes: Vec<(u16, &str, rerun::Rgba32)> = [
        (Complexity::Low, "place: low complexity"),
        (Complexity::Average, "place: average complexity"),
        (Complexity::High, "place: high complexity"),
        (Complexity::VeryHigh, "place: very high complexity"),
    ]
    .into_iter()
    .map(|(c, name)| (complexity_class(c), name, rgba(complexity_color(c, 255))))
    .collect();
    classes.extend([
        (
            CLASS_FREE,
            "octree: free cell",
            rgba(rerun::Color::from_rgb(80, 200, 120)),
        ),
        (
            CLASS_FIXED,
            "octree: fixed cell",
            rgba(rerun::Color::from_rgb(120, 120, 130)),
        ),
        (
            CLASS_MOVING,
            "octree: moving cell",
            rgba(moving_obstacle_color()),
        ),
    ]);
    out.log_static(
        &format!("{root}world"),
        &rerun::AnnotationContext::new(classes),
    );
}

/// Logs every static layer of `model` under `{root}world/`; returns the entity of each
/// obstacle (moving ones are transformed over time by the session that owns the scene).
pub(crate) fn log_scene(
    out: &mut Out,
    root: &str,
    model: &EnvironmentModel,
    octree: bool,
) -> BTreeMap<ObstacleId, String> {
    let w = |rel: &str| format!("{root}world/{rel}");
    out.log_static(&w(""), &rerun::ViewCoordinates::RIGHT_HAND_Z_UP());
    annotation_context(out, root);
    out.log_static(
        &format!("{root}legend"),
        &rerun::TextDocument::from_markdown(LEGEND_MARKDOWN),
    );
    workspace(out, &w("geometry/workspace"), model);
    let paths = obstacles(out, &w("geometry/obstacles"), model);
    if octree {
        octree_leaves(out, &w("geometry/octree"), model);
    }
    places(out, &w("semantic"), model);
    topology(out, &w("topology"), model);
    paths
}

fn workspace(out: &mut Out, path: &str, model: &EnvironmentModel) {
    let ws = &model.scene.workspace;
    out.log_static(
        path,
        &rerun::Boxes3D::from_mins_and_sizes(
            [[ws.mins.x as f32, ws.mins.y as f32, ws.mins.z as f32]],
            [[
                (ws.maxs.x - ws.mins.x) as f32,
                (ws.maxs.y - ws.mins.y) as f32,
                (ws.maxs.z - ws.mins.z) as f32,
            ]],
        )
        .with_colors([rerun::Color::from_unmultiplied_rgba(120, 120, 120, 255)])
        .with_radii([ui(0.75)])
        .with_fill_mode(rerun::FillMode::MajorWireframe),
    );
}

fn obstacles(out: &mut Out, base: &str, model: &EnvironmentModel) -> BTreeMap<ObstacleId, String> {
    let mut paths = BTreeMap::new();
    let ws = &model.scene.workspace;
    let (lo, hi) = (
        [ws.mins.x, ws.mins.y, ws.mins.z],
        [ws.maxs.x, ws.maxs.y, ws.maxs.z],
    );
    for o in &model.scene.obstacles {
        let path = format!("{base}/{}", sanitize(&o.name));
        let moving = o.motion.is_some();
        let mut mesh = o.shape.render_mesh();
        if moving {
            if let Some(t) = transform_of(&PoseMsg::from(Pose::from_isometry(&o.pose))) {
                // The start pose is static; the recorded poses override it over time.
                out.log_static(&path, &t);
            }
        } else {
            // In world coordinates, cut to the workspace: walls are often made larger than
            // it, and their outside parts would hide the scene.
            for v in &mut mesh.vertices {
                let p = o.pose.transform_point(&(*v).into());
                *v = [p.x, p.y, p.z];
            }
            mesh = clip_to_box(&mesh, &lo, &hi);
        }
        let color = if moving {
            moving_obstacle_color()
        } else {
            obstacle_color()
        };
        out.log_static(&format!("{path}/mesh"), &mesh_of(&mesh, color));
        let edges = feature_edges(&mesh);
        if !edges.is_empty() {
            out.log_static(
                &format!("{path}/edges"),
                &rerun::LineStrips3D::new(edges.iter().map(|e| e.to_vec()))
                    .with_colors([rerun::Color::from_rgb(70, 72, 82)])
                    .with_radii([ui(0.75)]),
            );
        }
        paths.insert(o.id, path);
    }
    paths
}

/// The edges of a mesh worth drawing: borders of open surfaces and creases sharper than
/// [`FEATURE_EDGE_DEG`] (not the diagonals that split a flat face into triangles). Vertices
/// are matched by position, so meshes whose faces do not share vertices work too.
pub(crate) fn feature_edges(mesh: &TriangleMesh) -> Vec<[[f32; 3]; 2]> {
    let key = |p: &[f64; 3]| p.map(|x| (x * 1e6).round() as i64);
    let mut normals: BTreeMap<([i64; 3], [i64; 3]), Vec<[f64; 3]>> = BTreeMap::new();
    let mut points: BTreeMap<[i64; 3], [f64; 3]> = BTreeMap::new();
    for t in &mesh.triangles {
        let Some(v) = t
            .iter()
            .map(|&i| mesh.vertices.get(i as usize).copied())
            .collect::<Option<Vec<_>>>()
        else {
            continue;
        };
        let n = unit_normal(&v[0], &v[1], &v[2]);
        for (a, b) in [(0, 1), (1, 2), (2, 0)] {
            let (ka, kb) = (key(&v[a]), key(&v[b]));
            points.insert(ka, v[a]);
            points.insert(kb, v[b]);
            normals.entry((ka.min(kb), ka.max(kb))).or_default().push(n);
        }
    }
    let cos_max = FEATURE_EDGE_DEG.to_radians().cos();
    normals
        .iter()
        .filter(|(_, ns)| match ns.as_slice() {
            [a, b] => dot(a, b) < cos_max,
            _ => true,
        })
        .filter_map(|((ka, kb), _)| Some([f3(points.get(ka)?), f3(points.get(kb)?)]))
        .collect()
}

/// The part of a triangle mesh inside the box `[lo, hi]` (each triangle clipped against the
/// six faces and fanned back into triangles; the cut is left open).
pub(crate) fn clip_to_box(mesh: &TriangleMesh, lo: &[f64; 3], hi: &[f64; 3]) -> TriangleMesh {
    let mut out = TriangleMesh::default();
    for t in &mesh.triangles {
        let Some(mut poly) = t
            .iter()
            .map(|&i| mesh.vertices.get(i as usize).copied())
            .collect::<Option<Vec<_>>>()
        else {
            continue;
        };
        for axis in 0..3 {
            poly = clip_polygon(&poly, axis, lo[axis], 1.0);
            poly = clip_polygon(&poly, axis, hi[axis], -1.0);
        }
        if poly.len() < 3 {
            continue;
        }
        let base = out.vertices.len() as u32;
        out.vertices.extend(&poly);
        for k in 1..poly.len() as u32 - 1 {
            out.triangles.push([base, base + k, base + k + 1]);
        }
    }
    out
}

/// Sutherland–Hodgman step: the part of `poly` where `side · (p[axis] − at) ≥ 0`.
fn clip_polygon(poly: &[[f64; 3]], axis: usize, at: f64, side: f64) -> Vec<[f64; 3]> {
    let inside = |p: &[f64; 3]| side * (p[axis] - at) >= 0.0;
    let mut out = Vec::with_capacity(poly.len() + 2);
    for (i, a) in poly.iter().enumerate() {
        let b = &poly[(i + 1) % poly.len()];
        if inside(a) {
            out.push(*a);
        }
        if inside(a) != inside(b) {
            let s = (at - a[axis]) / (b[axis] - a[axis]);
            let mut p = [0, 1, 2].map(|k| a[k] + s * (b[k] - a[k]));
            p[axis] = at;
            out.push(p);
        }
    }
    out
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn unit_normal(a: &[f64; 3], b: &[f64; 3], c: &[f64; 3]) -> [f64; 3] {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    let l = dot(&n, &n).sqrt();
    if l > 0.0 && l.is_finite() {
        n.map(|x| x / l)
    } else {
        [0.0; 3]
    }
}

fn octree_leaves(out: &mut Out, base: &str, model: &EnvironmentModel) {
    for (class, name, id) in [
        (CellClass::Free, "free", CLASS_FREE),
        (CellClass::Fixed, "fixed", CLASS_FIXED),
        (CellClass::Moving, "moving", CLASS_MOVING),
    ] {
        let leaves: Vec<_> = model
            .free_space
            .leaves()
            .iter()
            .filter(|c| c.class == class)
            .collect();
        if leaves.is_empty() {
            continue;
        }
        let mins = leaves
            .iter()
            .map(|c| [c.aabb.mins.x, c.aabb.mins.y, c.aabb.mins.z].map(|x| x as f32));
        let sizes = leaves.iter().map(|c| {
            let d = c.aabb.maxs - c.aabb.mins;
            [d.x as f32, d.y as f32, d.z as f32]
        });
        out.log_static(
            &format!("{base}/{name}"),
            &rerun::Boxes3D::from_mins_and_sizes(mins, sizes)
                .with_class_ids([id])
                .with_show_labels(false)
                .with_radii([ui(0.5)]),
        );
    }
}

fn half_sizes(e: [f64; 3]) -> [f32; 3] {
    e.map(|x| (x / 2.0) as f32)
}

/// Places: hidden fills, outlines, names on the floor of each place, cluttered ones marked.
fn places(out: &mut Out, base: &str, model: &EnvironmentModel) {
    let pls = &model.places;
    if pls.is_empty() {
        return;
    }
    let centres = || pls.iter().map(|pl| f3(&pl.region.center()));
    let halves = || pls.iter().map(|pl| half_sizes(pl.region.extents()));
    let classes = || pls.iter().map(|pl| complexity_class(pl.complexity));
    out.log_static(
        &format!("{base}/places"),
        &rerun::Boxes3D::from_centers_and_half_sizes(centres(), halves())
            .with_colors(pls.iter().map(|pl| complexity_color(pl.complexity, 40)))
            .with_class_ids(classes())
            .with_show_labels(false)
            .with_fill_mode(rerun::FillMode::Solid),
    );
    out.log_static(
        &format!("{base}/outlines"),
        &rerun::Boxes3D::from_centers_and_half_sizes(centres(), halves())
            .with_colors(pls.iter().map(|pl| complexity_color(pl.complexity, 255)))
            .with_class_ids(classes())
            .with_show_labels(false)
            .with_radii([ui(1.0)])
            .with_fill_mode(rerun::FillMode::MajorWireframe),
    );
    let name = |pl: &tandem_model::Place| match (&pl.shape, pl.cluttered) {
        (Some(tag), true) => format!("{} · shape {tag} · cluttered", pl.name),
        (Some(tag), false) => format!("{} · shape {tag}", pl.name),
        (None, true) => format!("{} · cluttered", pl.name),
        (None, false) => pl.name.clone(),
    };
    out.log_static(
        &format!("{base}/names"),
        &rerun::Points3D::new(pls.iter().map(|pl| {
            let c = pl.region.center();
            f3(&[c[0], c[1], pl.region.min[2]])
        }))
        .with_colors(pls.iter().map(|pl| complexity_color(pl.complexity, 255)))
        .with_class_ids(classes())
        .with_radii([ui(2.0)])
        .with_labels(pls.iter().map(name)),
    );
    let cluttered: Vec<_> = pls.iter().filter(|p| p.cluttered).collect();
    if !cluttered.is_empty() {
        out.log_static(
            &format!("{base}/cluttered"),
            &rerun::Boxes3D::from_centers_and_half_sizes(
                cluttered.iter().map(|pl| f3(&pl.region.center())),
                cluttered.iter().map(|pl| half_sizes(pl.region.extents())),
            )
            .with_colors([rerun::Color::from_rgb(190, 60, 220)])
            .with_radii([ui(1.5)])
            .with_fill_mode(rerun::FillMode::MajorWireframe),
        );
    }
}

/// Borders (slabs and their centres, named on hover), graph edges, and the edge distances (hidden
/// by default: they crowd the middle of the view).
fn topology(out: &mut Out, base: &str, model: &EnvironmentModel) {
    let bs = &model.borders;
    if !bs.is_empty() {
        out.log_static(
            &format!("{base}/borders"),
            &rerun::Boxes3D::from_centers_and_half_sizes(
                bs.iter().map(|b| f3(&b.region.center())),
                bs.iter().map(|b| half_sizes(b.region.extents())),
            )
            .with_colors([rerun::Color::from_unmultiplied_rgba(60, 110, 235, 90)])
            .with_fill_mode(rerun::FillMode::Solid),
        );
        out.log_static(
            &format!("{base}/border_centres"),
            &rerun::Points3D::new(bs.iter().map(|b| f3(&b.center)))
                .with_colors([rerun::Color::from_rgb(60, 110, 235)])
                .with_radii([ui(3.0)])
                .with_labels(bs.iter().map(|b| b.label.clone()))
                // Named on hover: shown, a dozen border labels cover the rooms and the plan.
                .with_show_labels(false),
        );
    }
    let centre: BTreeMap<_, _> = bs.iter().map(|b| (b.id, b.center)).collect();
    let edges: Vec<([f64; 3], [f64; 3], f64)> = model
        .graph
        .edges()
        .iter()
        .filter_map(|e| Some((*centre.get(&e.from)?, *centre.get(&e.to)?, e.distance)))
        .collect();
    if edges.is_empty() {
        return;
    }
    out.log_static(
        &format!("{base}/graph"),
        &rerun::LineStrips3D::new(edges.iter().map(|(a, b, _)| vec![f3(a), f3(b)]))
            .with_colors([rerun::Color::from_unmultiplied_rgba(90, 130, 240, 160)])
            .with_radii([ui(1.0)]),
    );
    out.log_static(
        &format!("{base}/distances"),
        &rerun::Points3D::new(
            edges
                .iter()
                .map(|(a, b, _)| f3(&[0, 1, 2].map(|i| 0.5 * (a[i] + b[i])))),
        )
        .with_radii([ui(0.5)])
        .with_colors([rerun::Color::from_rgb(90, 130, 240)])
        .with_labels(edges.iter().map(|(_, _, d)| format!("{d:.2} m"))),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> TriangleMesh {
        // A unit cube as 12 triangles that share its 8 corners.
        let v: Vec<[f64; 3]> = (0..8)
            .map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64])
            .collect();
        let quads = [
            [0, 1, 3, 2],
            [4, 6, 7, 5],
            [0, 4, 5, 1],
            [2, 3, 7, 6],
            [0, 2, 6, 4],
            [1, 5, 7, 3],
        ];
        let triangles = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        TriangleMesh {
            vertices: v,
            triangles,
        }
    }

    #[test]
    fn a_cube_has_its_twelve_edges_and_no_face_diagonal() {
        let edges = feature_edges(&cube());
        assert_eq!(edges.len(), 12, "{edges:?}");
        for [a, b] in &edges {
            let differing = (0..3).filter(|&i| a[i] != b[i]).count();
            assert_eq!(differing, 1, "a diagonal {a:?}–{b:?} was drawn");
        }
    }

    #[test]
    fn clipping_keeps_what_is_inside_the_box() {
        // The unit cube cut at x = 0.5: the half inside, its cut face open.
        let half = clip_to_box(&cube(), &[-1.0; 3], &[0.5, 2.0, 2.0]);
        assert!(half.vertices.iter().all(|v| v[0] <= 0.5 + 1e-12));
        let area: f64 = half
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| half.vertices[i as usize]);
                let n = [
                    (b[1] - a[1]) * (c[2] - a[2]) - (b[2] - a[2]) * (c[1] - a[1]),
                    (b[2] - a[2]) * (c[0] - a[0]) - (b[0] - a[0]) * (c[2] - a[2]),
                    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]),
                ];
                0.5 * dot(&n, &n).sqrt()
            })
            .sum();
        // One full face (x = 0) and four half faces; the cut itself is open.
        assert!((area - 3.0).abs() < 1e-9, "{area}");
        // Entirely outside: nothing left.
        assert!(
            clip_to_box(&cube(), &[2.0; 3], &[3.0; 3])
                .triangles
                .is_empty()
        );
    }

    #[test]
    fn an_open_surface_keeps_its_border() {
        // One triangle: all three edges border the surface.
        let m = TriangleMesh {
            vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            triangles: vec![[0, 1, 2]],
        };
        assert_eq!(feature_edges(&m).len(), 3);
    }
}
