//! Shapes of obstacles and manipulated objects: their scene-file form ([`ShapeSpec`]) and the
//! collision geometry built from it ([`Shape`], parry3d).
//!
//! Every solid shape is kept as a list of convex parts (exact for boxes, convex hulls,
//! convex prisms; an ear-clipping decomposition for non-convex prisms such as a star; an exact
//! half-plane decomposition for a wall pierced by convex holes). Triangle meshes loaded from
//! OBJ/STL are kept as parry `TriMesh` surfaces ([`SurfaceMesh`]).
//!
//! A **closed** mesh (watertight, consistently oriented, see [`crate::mesh::prepare_mesh`]) is
//! a solid: every collision test adds to the surface test a point-in-mesh test (ray casts
//! through the mesh's BVH, [`SurfaceMesh::contains_point`]): a convex part that does not
//! cross the surface lies wholly inside or wholly outside it, so one of its points decides. An **open** mesh stays
//! a surface: its inside is free space.

use crate::mesh::{TriangleMesh, prepare_mesh};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::query::{Ray, RayCast};
use parry3d_f64::shape::{SharedShape, TriMesh};
use serde::{Deserialize, Serialize};

/// A 2D polygon profile as written in scene files. Exactly one of the forms is given.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileSpec {
    /// Explicit vertices `[x, y]` (metres), counter-clockwise or clockwise.
    pub points: Option<Vec<[f64; 2]>>,
    /// A regular polygon with this many sides (3 = triangle, 4 = square, 5 = pentagon…).
    pub regular: Option<u32>,
    /// A star with this many branches.
    pub star: Option<u32>,
    /// A circle, approximated by a regular polygon with `segments` sides (default 48).
    pub circle: Option<bool>,
    /// Circumradius of a regular polygon, outer radius of a star, radius of a circle.
    pub radius: Option<f64>,
    /// Inner radius of a star.
    pub inner_radius: Option<f64>,
    /// Number of sides used to approximate a circle.
    pub segments: Option<u32>,
    /// Rotation of the profile about its centre, degrees.
    #[serde(default)]
    pub rotation_deg: f64,
}

/// A hole through a [`ShapeSpec`] of kind `pierced_wall`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HoleSpec {
    /// Optional name (for messages).
    #[serde(default)]
    pub name: Option<String>,
    /// Centre of the hole in the wall's local `x, y`.
    pub center: [f64; 2],
    /// The hole's outline (must be convex).
    pub profile: ProfileSpec,
}

/// A shape as written in scene files: `kind` selects which other fields apply.
///
/// | kind | fields |
/// |---|---|
/// | `box` | `half_extents` |
/// | `sphere` | `radius` |
/// | `cylinder` | `radius`, `half_height` (axis = local z) |
/// | `prism` | `profile`, `height` (extruded along local z, centred) |
/// | `convex` | `points` (convex hull) |
/// | `mesh` | `file` (OBJ or STL, relative to the scene file), optional `scale` (a closed mesh is a solid, an open one a surface) |
/// | `pierced_wall` | `size = [w, h]` (local x, y), `thickness` (local z), `holes` |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeSpec {
    /// Which kind of shape.
    pub kind: String,
    /// Box half extents, metres.
    pub half_extents: Option<[f64; 3]>,
    /// Sphere or cylinder radius, metres.
    pub radius: Option<f64>,
    /// Cylinder half height, metres.
    pub half_height: Option<f64>,
    /// Prism profile.
    pub profile: Option<ProfileSpec>,
    /// Prism height, metres.
    pub height: Option<f64>,
    /// Convex hull points, metres.
    pub points: Option<Vec<[f64; 3]>>,
    /// Mesh file, relative to the scene file.
    pub file: Option<String>,
    /// Uniform scale applied to a mesh (default 1).
    pub scale: Option<f64>,
    /// Pierced wall size `[width, height]`, metres.
    pub size: Option<[f64; 2]>,
    /// Pierced wall thickness, metres.
    pub thickness: Option<f64>,
    /// Pierced wall holes.
    pub holes: Option<Vec<HoleSpec>>,
}

impl ShapeSpec {
    /// A spec of `kind` with every field unset (fill in the ones the kind needs).
    pub fn of_kind(kind: &str) -> Self {
        ShapeSpec {
            kind: kind.into(),
            half_extents: None,
            radius: None,
            half_height: None,
            profile: None,
            height: None,
            points: None,
            file: None,
            scale: None,
            size: None,
            thickness: None,
            holes: None,
        }
    }
}

/// One convex part of a solid shape, in the shape's local frame.
#[derive(Clone)]
pub struct ConvexPart {
    /// Collision shape of the part (already placed in the shape frame by `offset`).
    pub shape: SharedShape,
    /// Where the part sits in the shape frame.
    pub offset: Isometry3<f64>,
    /// Points whose convex hull is (or tightly approximates) the part, in the shape frame.
    pub points: Vec<Point3<f64>>,
    /// When the part is an axis-aligned box in the shape frame: its bounds (fast paths).
    pub local_box: Option<Aabb>,
}

impl std::fmt::Debug for ConvexPart {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ConvexPart")
            .field("points", &self.points.len())
            .field("local_box", &self.local_box)
            .finish()
    }
}

/// A convex part placed in the world: its world isometry and its world bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlacedPart {
    /// The part's world isometry (shape pose × part offset).
    pub iso: Isometry3<f64>,
    /// The part's world bounds.
    pub aabb: Aabb,
}

impl PlacedPart {
    /// `part` of a shape placed at `pose`.
    #[inline]
    pub fn new(part: &ConvexPart, pose: &Isometry3<f64>) -> Self {
        let iso = pose * part.offset;
        Self {
            iso,
            aabb: part.shape.compute_aabb(&iso),
        }
    }
}

/// Collision geometry of an obstacle or object, in its local frame.
#[derive(Clone, Debug)]
pub struct Shape {
    /// The scene-file kind it was built from.
    pub kind: String,
    /// Convex decomposition (empty for triangle meshes).
    pub parts: Vec<ConvexPart>,
    /// The triangle mesh surface, for `mesh` shapes.
    pub surface: Option<SurfaceMesh>,
    /// Bounds in the local frame.
    pub local_aabb: Aabb,
    /// A 2D cross-section profile in local `x, y` for prisms and cylinders.
    pub profile: Option<Vec<[f64; 2]>>,
    /// Extent along local z for prisms, cylinders and pierced walls.
    pub depth: Option<f64>,
}

/// A triangle-mesh surface with its parry collider.
#[derive(Clone)]
pub struct SurfaceMesh {
    /// Collider (a parry `TriMesh`; when closed, wound outwards).
    pub shape: SharedShape,
    /// The mesh data (scaled, welded, degenerate triangles dropped, outward when closed).
    pub mesh: TriangleMesh,
    /// Watertight and consistently oriented: the mesh bounds a solid.
    pub closed: bool,
    /// Boundary or non-manifold edges (0 when closed).
    pub open_edges: usize,
}

impl std::fmt::Debug for SurfaceMesh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SurfaceMesh")
            .field("triangles", &self.mesh.triangles.len())
            .field("closed", &self.closed)
            .field("open_edges", &self.open_edges)
            .finish()
    }
}

impl SurfaceMesh {
    /// True if the mesh is closed and the world point `p` lies inside it, the mesh placed at
    /// `pose` (false for an open mesh). Bounded cost: a bounds test, then at most three ray
    /// casts through the mesh's BVH (first hit only). A ray from a point inside a closed,
    /// outward-wound mesh first hits a triangle from behind; the majority of three rays in
    /// skewed directions decides, so that a ray grazing an edge cannot flip the answer.
    /// (Nearest-triangle queries are avoided: a point deep inside a finely tessellated
    /// round mesh is nearly equidistant from thousands of triangles.)
    pub fn contains_point(&self, pose: &Isometry3<f64>, p: &Point3<f64>) -> bool {
        if !self.closed {
            return false;
        }
        let Some(tm) = self.shape.as_trimesh() else {
            return false;
        };
        let local = pose.inverse_transform_point(p);
        let b = tm.local_aabb();
        if !(0..3).all(|k| b.mins[k] <= local[k] && local[k] <= b.maxs[k]) {
            return false;
        }
        let reach = 2.0 * b.extents().norm() + 1e-6;
        let backface = |dir: &[f64; 3]| {
            let ray = Ray::new(local, Vector3::new(dir[0], dir[1], dir[2]));
            tm.cast_local_ray_and_get_normal(&ray, reach, false)
                .is_some_and(|hit| tm.is_backface(hit.feature))
        };
        let (a, b) = (backface(&RAY_DIRECTIONS[0]), backface(&RAY_DIRECTIONS[1]));
        if a == b {
            a
        } else {
            backface(&RAY_DIRECTIONS[2])
        }
    }

    /// True if the surface, placed at `pose`, touches the convex `shape` placed at `iso`.
    fn touches(&self, pose: &Isometry3<f64>, iso: &Isometry3<f64>, shape: &SharedShape) -> bool {
        parry3d_f64::query::intersection_test(pose, &*self.shape, iso, &**shape).unwrap_or(true)
    }
}

/// Unit directions of the point-in-mesh rays: skewed, so that they are not parallel to the
/// faces or edges of axis-aligned or grid-like meshes.
const RAY_DIRECTIONS: [[f64; 3]; 3] = [
    [
        0.371_390_676_354_103_9,
        0.557_086_014_531_155_8,
        0.742_781_352_708_207_8,
    ], // (2, 3, 4) / √29
    [
        -0.816_496_580_927_726,
        0.408_248_290_463_863,
        0.408_248_290_463_863,
    ], // (-2, 1, 1) / √6
    [
        0.267_261_241_912_424_4,
        -0.534_522_483_824_848_8,
        0.801_783_725_737_273_2,
    ], // (1, -2, 3) / √14
];

/// A point of the convex part `part` whose world isometry is `iso` (one of its hull points,
/// or its origin): when the part does not cross a closed surface, this point is inside the
/// surface exactly when the whole part is.
#[inline]
fn reference_point(part: &ConvexPart, iso: &Isometry3<f64>) -> Point3<f64> {
    match part.points.first() {
        Some(p) => iso * part.offset.inverse_transform_point(p),
        None => iso * Point3::origin(),
    }
}

impl Shape {
    /// A triangle mesh of the whole shape for display (convex parts are hulled).
    pub fn render_mesh(&self) -> TriangleMesh {
        let mut out = TriangleMesh::default();
        for part in &self.parts {
            let (vs, ts) = parry3d_f64::transformation::convex_hull(&part.points);
            let base = out.vertices.len() as u32;
            out.vertices.extend(vs.iter().map(|p| [p.x, p.y, p.z]));
            out.triangles
                .extend(ts.iter().map(|t| [t[0] + base, t[1] + base, t[2] + base]));
        }
        if let Some(s) = &self.surface {
            let base = out.vertices.len() as u32;
            out.vertices.extend(s.mesh.vertices.iter().copied());
            out.triangles.extend(
                s.mesh
                    .triangles
                    .iter()
                    .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
            );
        }
        out
    }

    /// Radius of the smallest origin-centred sphere containing the shape.
    pub fn bounding_radius(&self) -> f64 {
        let a = &self.local_aabb;
        a.mins.coords.abs().sup(&a.maxs.coords.abs()).norm()
    }

    /// True if the shape, placed at `pose`, intersects the shape `other` placed at `other_pose`
    /// (convex parts against convex parts and surface meshes; parts are placed on the fly, see
    /// `Obstacle::intersects_at` for the cached version used by the planner).
    pub fn intersects(
        &self,
        pose: &Isometry3<f64>,
        other: &Shape,
        other_pose: &Isometry3<f64>,
    ) -> bool {
        let wa = self.local_aabb.transform_by(pose);
        if !aabb_overlap(&wa, &other.local_aabb.transform_by(other_pose)) {
            return false;
        }
        other.intersects_placed(other_pose, &wa, || {
            self.parts
                .iter()
                .map(move |p| (p, PlacedPart::new(p, pose)))
        }) || self
            .surface
            .as_ref()
            .is_some_and(|s| other.intersects_surface(other_pose, pose, s))
    }

    /// True if one of this shape's convex parts, the shape placed at `pose`, intersects one
    /// of the convex parts `others` yields already placed in the world (`others_aabb`: their
    /// union's bounds, to skip parts of this shape far from all of them). Only pairs whose
    /// world bounds overlap go to parry's exact test. No allocation: each of this shape's
    /// parts is placed once, `others` is called once per part that survives the bounds test.
    pub fn intersects_placed<'p, I>(
        &self,
        pose: &Isometry3<f64>,
        others_aabb: &Aabb,
        others: impl Fn() -> I,
    ) -> bool
    where
        I: Iterator<Item = (&'p ConvexPart, PlacedPart)>,
    {
        self.parts.iter().any(|pa| {
            let a = PlacedPart::new(pa, pose);
            aabb_overlap(&a.aabb, others_aabb)
                && others().any(|(pb, b)| {
                    aabb_overlap(&a.aabb, &b.aabb)
                        && parry3d_f64::query::intersection_test(
                            &a.iso, &*pa.shape, &b.iso, &*pb.shape,
                        )
                        .unwrap_or(true)
                })
        }) || self.surface.as_ref().is_some_and(|s| {
            let mine = self.local_aabb.transform_by(pose);
            let near = || others().filter(move |(_, b)| aabb_overlap(&b.aabb, &mine));
            (s.closed && near().any(|(pb, b)| s.contains_point(pose, &reference_point(pb, &b.iso))))
                || near().any(|(pb, b)| s.touches(pose, &b.iso, &pb.shape))
        })
    }

    /// True if one of this shape's convex parts, the shape placed at `pose`, intersects the
    /// mesh `surface` placed at `surface_pose`: crosses or touches its surface, or (for a
    /// closed mesh) lies inside it.
    pub fn intersects_surface(
        &self,
        pose: &Isometry3<f64>,
        surface_pose: &Isometry3<f64>,
        surface: &SurfaceMesh,
    ) -> bool {
        // A point inside the solid is a collision whether or not the part also crosses the
        // surface; testing it first (a few ray casts) spares the triangle tests of poses that
        // reach deep into the mesh.
        self.inside_surface(pose, surface_pose, surface)
            || self.crosses_surface(pose, surface_pose, surface)
    }

    /// True if one of this shape's convex parts, the shape placed at `pose`, crosses or
    /// touches the triangles of `surface` placed at `surface_pose` (the surface test alone).
    pub fn crosses_surface(
        &self,
        pose: &Isometry3<f64>,
        surface_pose: &Isometry3<f64>,
        surface: &SurfaceMesh,
    ) -> bool {
        self.parts
            .iter()
            .any(|pa| surface.touches(surface_pose, &(pose * pa.offset), &pa.shape))
    }

    /// True if `surface` is closed and one of this shape's convex parts, the shape placed at
    /// `pose`, has its reference point inside it. When [`Self::crosses_surface`] is false,
    /// this says whether the shape lies inside the solid.
    pub fn inside_surface(
        &self,
        pose: &Isometry3<f64>,
        surface_pose: &Isometry3<f64>,
        surface: &SurfaceMesh,
    ) -> bool {
        surface.closed
            && self.parts.iter().any(|pa| {
                surface.contains_point(surface_pose, &reference_point(pa, &(pose * pa.offset)))
            })
    }

    /// True if the shape at `pose` intersects the axis-aligned box `aabb` (world frame).
    pub fn intersects_aabb(&self, pose: &Isometry3<f64>, aabb: &Aabb) -> bool {
        if !aabb_overlap(&self.local_aabb.transform_by(pose), aabb) {
            return false;
        }
        let he = aabb.half_extents();
        let cub = parry3d_f64::shape::Cuboid::new(he);
        let cpose = Isometry3::translation(aabb.center().x, aabb.center().y, aabb.center().z);
        for p in &self.parts {
            let ip = pose * p.offset;
            if let Some(lb) = p.local_box
                && pose.rotation == UnitQuaternion::identity()
            {
                let wb = lb.translated(&pose.translation.vector);
                if aabb_overlap_strict(&wb, aabb) {
                    return true;
                }
                continue;
            }
            if parry3d_f64::query::intersection_test(&ip, &*p.shape, &cpose, &cub).unwrap_or(true) {
                return true;
            }
        }
        if let Some(s) = &self.surface
            && (parry3d_f64::query::intersection_test(pose, &*s.shape, &cpose, &cub)
                .unwrap_or(true)
                || s.contains_point(pose, &aabb.center()))
        {
            return true;
        }
        false
    }

    /// True if the axis-aligned box `aabb` (world frame) lies entirely inside one convex part,
    /// or inside a closed mesh (its surface does not cross the box, shrunk by 1e-9 m so that
    /// a face lying on the surface does not count, and the box's centre is inside).
    pub fn contains_aabb(&self, pose: &Isometry3<f64>, aabb: &Aabb) -> bool {
        let corners = aabb.vertices();
        self.parts.iter().any(|p| {
            let ip = pose * p.offset;
            corners.iter().all(|c| p.shape.contains_point(&ip, c))
        }) || self
            .surface
            .as_ref()
            .is_some_and(|s| surface_contains_aabb(s, pose, aabb))
    }
}

/// True if the closed mesh `s` at `pose` holds the whole box `aabb` (see
/// [`Shape::contains_aabb`]).
fn surface_contains_aabb(s: &SurfaceMesh, pose: &Isometry3<f64>, aabb: &Aabb) -> bool {
    if !s.closed {
        return false;
    }
    let e = 1e-9;
    let he = aabb.half_extents() - Vector3::repeat(e);
    if he.min() <= 0.0 {
        return s.contains_point(pose, &aabb.center());
    }
    let c = aabb.center();
    let cub = SharedShape::cuboid(he.x, he.y, he.z);
    !s.touches(pose, &Isometry3::translation(c.x, c.y, c.z), &cub) && s.contains_point(pose, &c)
}

/// Overlap of two boxes with positive volume.
pub fn aabb_overlap_strict(a: &Aabb, b: &Aabb) -> bool {
    (0..3).all(|i| a.mins[i] < b.maxs[i] && b.mins[i] < a.maxs[i])
}

/// Overlap of two closed boxes.
pub fn aabb_overlap(a: &Aabb, b: &Aabb) -> bool {
    (0..3).all(|i| a.mins[i] <= b.maxs[i] && b.mins[i] <= a.maxs[i])
}

/// Most vertices a generated profile (regular polygon, star, circle) may have.
pub const MAX_PROFILE_VERTICES: u32 = 1024;

fn pos(name: &str, v: Option<f64>, what: &str) -> Result<f64, String> {
    match v {
        None => Err(format!("{name} needs `{what}`")),
        Some(x) if !x.is_finite() || x <= 0.0 => Err(format!(
            "{name}: `{what}` must be a positive number, got {x}"
        )),
        Some(x) => Ok(x),
    }
}

impl ProfileSpec {
    /// The polygon (counter-clockwise) this profile denotes.
    pub fn polygon(&self) -> Result<Vec<[f64; 2]>, String> {
        let forms = [
            self.points.is_some(),
            self.regular.is_some(),
            self.star.is_some(),
            self.circle == Some(true),
        ]
        .iter()
        .filter(|b| **b)
        .count();
        if forms != 1 {
            return Err(
                "a profile needs exactly one of `points`, `regular`, `star`, `circle = true`"
                    .to_string(),
            );
        }
        let rot = self.rotation_deg.to_radians();
        let ring = |n: u32, r: f64, phase: f64| -> Vec<[f64; 2]> {
            (0..n)
                .map(|k| {
                    let a = phase + rot + std::f64::consts::TAU * k as f64 / n as f64;
                    [r * a.cos(), r * a.sin()]
                })
                .collect()
        };
        let poly = if let Some(p) = &self.points {
            p.clone()
        } else if let Some(n) = self.regular {
            if !(3..=MAX_PROFILE_VERTICES).contains(&n) {
                return Err(format!(
                    "a regular polygon needs 3 to {MAX_PROFILE_VERTICES} sides, got {n}"
                ));
            }
            let r = pos("regular polygon", self.radius, "radius")?;
            ring(n, r, std::f64::consts::FRAC_PI_2)
        } else if let Some(n) = self.star {
            if !(3..=MAX_PROFILE_VERTICES / 2).contains(&n) {
                return Err(format!(
                    "a star needs 3 to {} branches, got {n}",
                    MAX_PROFILE_VERTICES / 2
                ));
            }
            let r = pos("star", self.radius, "radius")?;
            let ri = pos("star", self.inner_radius, "inner_radius")?;
            if ri >= r {
                return Err(format!(
                    "star inner_radius {ri} must be smaller than radius {r}"
                ));
            }
            let outer = ring(n, r, std::f64::consts::FRAC_PI_2);
            let inner = ring(
                n,
                ri,
                std::f64::consts::FRAC_PI_2 + std::f64::consts::PI / n as f64,
            );
            outer
                .into_iter()
                .zip(inner)
                .flat_map(|(a, b)| [a, b])
                .collect()
        } else {
            let r = pos("circle", self.radius, "radius")?;
            let n = self.segments.unwrap_or(48);
            if !(8..=MAX_PROFILE_VERTICES).contains(&n) {
                return Err(format!(
                    "a circle needs 8 to {MAX_PROFILE_VERTICES} segments, got {n}"
                ));
            }
            ring(n, r, 0.0)
        };
        normalize_polygon(poly)
    }
}

/// Checks a polygon (finite, ≥ 3 vertices, non-zero area, simple enough) and makes it
/// counter-clockwise.
pub fn normalize_polygon(mut poly: Vec<[f64; 2]>) -> Result<Vec<[f64; 2]>, String> {
    if poly.len() < 3 {
        return Err(format!(
            "a polygon needs at least 3 vertices, got {}",
            poly.len()
        ));
    }
    if poly.len() > MAX_PROFILE_VERTICES as usize {
        return Err(format!(
            "a polygon may have at most {MAX_PROFILE_VERTICES} vertices, got {}",
            poly.len()
        ));
    }
    if poly.iter().any(|p| !p[0].is_finite() || !p[1].is_finite()) {
        return Err("polygon has a non-finite vertex".to_string());
    }
    let a = signed_area(&poly);
    if a.abs() < 1e-12 {
        return Err("polygon is degenerate (zero area)".to_string());
    }
    if a < 0.0 {
        poly.reverse();
    }
    Ok(poly)
}

/// Signed area (positive for counter-clockwise).
pub fn signed_area(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let a = poly[i];
            let b = poly[(i + 1) % n];
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        * 0.5
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// True for a convex counter-clockwise polygon.
pub fn is_convex(poly: &[[f64; 2]]) -> bool {
    let n = poly.len();
    (0..n).all(|i| cross(poly[i], poly[(i + 1) % n], poly[(i + 2) % n]) >= -1e-12)
}

/// Ear-clipping triangulation of a simple counter-clockwise polygon.
pub fn triangulate(poly: &[[f64; 2]]) -> Result<Vec<[[f64; 2]; 3]>, String> {
    let mut idx: Vec<usize> = (0..poly.len()).collect();
    let mut out = Vec::new();
    let mut guard = 0;
    while idx.len() > 3 {
        guard += 1;
        if guard > 10 * poly.len() * poly.len() + 10 {
            return Err("polygon is not simple (self-intersecting)".to_string());
        }
        let n = idx.len();
        let mut clipped = false;
        for i in 0..n {
            let (a, b, c) = (
                poly[idx[(i + n - 1) % n]],
                poly[idx[i]],
                poly[idx[(i + 1) % n]],
            );
            if cross(a, b, c) <= 1e-15 {
                continue;
            }
            let inside = idx.iter().any(|&k| {
                let p = poly[k];
                if p == a || p == b || p == c {
                    return false;
                }
                cross(a, b, p) >= 0.0 && cross(b, c, p) >= 0.0 && cross(c, a, p) >= 0.0
            });
            if inside {
                continue;
            }
            out.push([a, b, c]);
            idx.remove(i);
            clipped = true;
            break;
        }
        if !clipped {
            return Err("polygon is not simple (no ear found)".to_string());
        }
    }
    out.push([poly[idx[0]], poly[idx[1]], poly[idx[2]]]);
    Ok(out)
}

/// Clips a convex polygon by the half-plane `n · p <= d`.
fn clip(poly: &[[f64; 2]], n: [f64; 2], d: f64) -> Vec<[f64; 2]> {
    let side = |p: [f64; 2]| n[0] * p[0] + n[1] * p[1] - d;
    let mut out = Vec::new();
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        let (sa, sb) = (side(a), side(b));
        if sa <= 0.0 {
            out.push(a);
        }
        if (sa < 0.0 && sb > 0.0) || (sa > 0.0 && sb < 0.0) {
            let t = sa / (sa - sb);
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    out
}

/// Convex decomposition of `rect \ hole` for a convex counter-clockwise `hole` inside
/// the rectangle: piece *i* holds the points outside edge *i* but inside every earlier edge.
pub fn rect_minus_convex(rect: [[f64; 2]; 2], hole: &[[f64; 2]]) -> Vec<Vec<[f64; 2]>> {
    let [lo, hi] = rect;
    let mut remaining = vec![
        [lo[0], lo[1]],
        [hi[0], lo[1]],
        [hi[0], hi[1]],
        [lo[0], hi[1]],
    ];
    let mut pieces = Vec::new();
    let n = hole.len();
    for i in 0..n {
        let a = hole[i];
        let b = hole[(i + 1) % n];
        // Outward normal of a CCW edge a->b is (dy, -dx).
        let nrm = [b[1] - a[1], -(b[0] - a[0])];
        let d = nrm[0] * a[0] + nrm[1] * a[1];
        let outside = clip(&remaining, [-nrm[0], -nrm[1]], -d);
        if outside.len() >= 3 && signed_area(&outside).abs() > 1e-12 {
            pieces.push(outside);
        }
        remaining = clip(&remaining, nrm, d);
        if remaining.len() < 3 {
            break;
        }
    }
    pieces
}

fn prism_points(poly: &[[f64; 2]], z0: f64, z1: f64) -> Vec<Point3<f64>> {
    poly.iter()
        .flat_map(|p| [Point3::new(p[0], p[1], z0), Point3::new(p[0], p[1], z1)])
        .collect()
}

fn hull_part(points: Vec<Point3<f64>>) -> Result<ConvexPart, String> {
    let shape = SharedShape::convex_hull(&points)
        .ok_or_else(|| "convex hull is degenerate (flat or too few points)".to_string())?;
    Ok(ConvexPart {
        shape,
        offset: Isometry3::identity(),
        points,
        local_box: None,
    })
}

/// A mesh as collision geometry: scaled and checked by [`prepare_mesh`], then a parry
/// `TriMesh` (BVH only: containment is decided by ray casts, see
/// [`SurfaceMesh::contains_point`], so parry's pseudo-normals, whose hash maps cost more
/// than the BVH on large meshes, are not computed).
fn surface_mesh(mesh: TriangleMesh, scale: f64) -> Result<SurfaceMesh, String> {
    let (mesh, topo) = prepare_mesh(mesh, scale).map_err(|err| err.to_string())?;
    let verts: Vec<Point3<f64>> = mesh
        .vertices
        .iter()
        .map(|v| Point3::new(v[0], v[1], v[2]))
        .collect();
    let tm = TriMesh::new(verts, mesh.triangles.clone())
        .map_err(|err| format!("cannot build the triangle mesh: {err:?}"))?;
    Ok(SurfaceMesh {
        shape: SharedShape::new(tm),
        mesh,
        closed: topo.closed,
        open_edges: topo.open_edges,
    })
}

fn box_part(center: Vector3<f64>, he: Vector3<f64>) -> ConvexPart {
    let lb = Aabb::new(Point3::from(center - he), Point3::from(center + he));
    ConvexPart {
        shape: SharedShape::cuboid(he.x, he.y, he.z),
        offset: Isometry3::from_parts(Translation3::from(center), UnitQuaternion::identity()),
        points: lb.vertices().to_vec(),
        local_box: Some(lb),
    }
}

fn aabb_of(points: impl Iterator<Item = Point3<f64>>) -> Aabb {
    let mut a = Aabb::new_invalid();
    for p in points {
        a.take_point(p);
    }
    a
}

/// Builds the geometry of a spec. `load_mesh` turns a mesh file name into a mesh (the caller
/// does the IO); its error is reported as a mesh error by the scene parser.
pub fn build_shape(
    spec: &ShapeSpec,
    load_mesh: &mut dyn FnMut(&str) -> Result<TriangleMesh, String>,
) -> Result<Shape, ShapeBuildError> {
    let e = |m: String| ShapeBuildError::Invalid(m);
    let mut profile = None;
    let mut depth = None;
    let mut surface = None;
    let parts: Vec<ConvexPart> = match spec.kind.as_str() {
        "box" => {
            let he = spec
                .half_extents
                .ok_or_else(|| e("box needs `half_extents`".into()))?;
            if he.iter().any(|v| !v.is_finite() || *v <= 0.0) {
                return Err(e(format!("box half_extents must be positive, got {he:?}")));
            }
            profile = Some(vec![
                [-he[0], -he[1]],
                [he[0], -he[1]],
                [he[0], he[1]],
                [-he[0], he[1]],
            ]);
            depth = Some(2.0 * he[2]);
            vec![box_part(Vector3::zeros(), Vector3::from(he))]
        }
        "sphere" => {
            let r = pos("sphere", spec.radius, "radius").map_err(e)?;
            let mut pts = Vec::new();
            for i in 0..=8 {
                let th = std::f64::consts::PI * i as f64 / 8.0;
                for j in 0..16 {
                    let ph = std::f64::consts::TAU * j as f64 / 16.0;
                    pts.push(Point3::new(
                        r * th.sin() * ph.cos(),
                        r * th.sin() * ph.sin(),
                        r * th.cos(),
                    ));
                }
            }
            vec![ConvexPart {
                shape: SharedShape::ball(r),
                offset: Isometry3::identity(),
                points: pts,
                local_box: None,
            }]
        }
        "cylinder" => {
            let r = pos("cylinder", spec.radius, "radius").map_err(e)?;
            let hh = pos("cylinder", spec.half_height, "half_height").map_err(e)?;
            let n = 32;
            let circle: Vec<[f64; 2]> = (0..n)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / n as f64;
                    [r * a.cos(), r * a.sin()]
                })
                .collect();
            let pts = prism_points(&circle, -hh, hh);
            profile = Some(circle);
            depth = Some(2.0 * hh);
            // parry's cylinder axis is y; turn it onto z.
            let offset = Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_euler_angles(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
            );
            vec![ConvexPart {
                shape: SharedShape::cylinder(hh, r),
                offset,
                points: pts,
                local_box: None,
            }]
        }
        "prism" => {
            let ps = spec
                .profile
                .as_ref()
                .ok_or_else(|| e("prism needs `profile`".into()))?;
            let h = pos("prism", spec.height, "height").map_err(e)?;
            let poly = ps.polygon().map_err(e)?;
            let parts = if is_convex(&poly) {
                vec![hull_part(prism_points(&poly, -h / 2.0, h / 2.0)).map_err(e)?]
            } else {
                triangulate(&poly)
                    .map_err(e)?
                    .into_iter()
                    .map(|t| hull_part(prism_points(&t, -h / 2.0, h / 2.0)))
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(e)?
            };
            profile = Some(poly);
            depth = Some(h);
            parts
        }
        "convex" => {
            let pts = spec
                .points
                .as_ref()
                .ok_or_else(|| e("convex needs `points`".into()))?;
            if pts.len() < 4 {
                return Err(e(format!(
                    "convex needs at least 4 points, got {}",
                    pts.len()
                )));
            }
            if pts.iter().flatten().any(|v| !v.is_finite()) {
                return Err(e("convex has a non-finite point".into()));
            }
            let pts: Vec<Point3<f64>> = pts.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect();
            let a = aabb_of(pts.iter().copied());
            if a.extents().min() < 1e-9 {
                return Err(e("convex points are flat (zero volume)".into()));
            }
            vec![hull_part(pts).map_err(e)?]
        }
        "mesh" => {
            let file = spec
                .file
                .as_ref()
                .ok_or_else(|| e("mesh needs `file`".into()))?;
            let scale = spec.scale.unwrap_or(1.0);
            if !scale.is_finite() || scale <= 0.0 {
                return Err(e(format!("mesh scale must be positive, got {scale}")));
            }
            let mesh = load_mesh(file).map_err(|m| ShapeBuildError::Mesh(file.clone(), m))?;
            surface = Some(
                surface_mesh(mesh, scale).map_err(|m| ShapeBuildError::Mesh(file.clone(), m))?,
            );
            Vec::new()
        }
        "pierced_wall" => {
            let [w, h] = spec
                .size
                .ok_or_else(|| e("pierced_wall needs `size = [width, height]`".into()))?;
            if !(w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0) {
                return Err(e(format!(
                    "pierced_wall size must be positive, got {:?}",
                    [w, h]
                )));
            }
            let t = pos("pierced_wall", spec.thickness, "thickness").map_err(e)?;
            let holes = spec.holes.clone().unwrap_or_default();
            let mut hs: Vec<(Vec<[f64; 2]>, f64, f64, String)> = Vec::new();
            for (k, hole) in holes.iter().enumerate() {
                let label = hole
                    .name
                    .clone()
                    .unwrap_or_else(|| format!("hole {}", k + 1));
                let poly = hole
                    .profile
                    .polygon()
                    .map_err(|m| e(format!("{label}: {m}")))?;
                if !is_convex(&poly) {
                    return Err(e(format!("{label}: hole profiles must be convex")));
                }
                let poly: Vec<[f64; 2]> = poly
                    .iter()
                    .map(|p| [p[0] + hole.center[0], p[1] + hole.center[1]])
                    .collect();
                let (xmin, xmax) = poly
                    .iter()
                    .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p[0]), b.max(p[0])));
                let (ymin, ymax) = poly
                    .iter()
                    .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p[1]), b.max(p[1])));
                if xmin <= -w / 2.0 || xmax >= w / 2.0 || ymin <= -h / 2.0 || ymax >= h / 2.0 {
                    return Err(e(format!("{label}: hole reaches the edge of the wall")));
                }
                hs.push((poly, xmin, xmax, label));
            }
            hs.sort_by(|a, b| a.1.total_cmp(&b.1));
            for pair in hs.windows(2) {
                if pair[1].1 <= pair[0].2 {
                    return Err(e(format!(
                        "{} and {} overlap horizontally; holes must be side by side",
                        pair[0].3, pair[1].3
                    )));
                }
            }
            let mut parts = Vec::new();
            let mut x_lo = -w / 2.0;
            for i in 0..hs.len() {
                let x_hi = if i + 1 < hs.len() {
                    0.5 * (hs[i].2 + hs[i + 1].1)
                } else {
                    w / 2.0
                };
                for piece in rect_minus_convex([[x_lo, -h / 2.0], [x_hi, h / 2.0]], &hs[i].0) {
                    parts.push(hull_part(prism_points(&piece, -t / 2.0, t / 2.0)).map_err(e)?);
                }
                x_lo = x_hi;
            }
            if hs.is_empty() {
                parts.push(box_part(
                    Vector3::zeros(),
                    Vector3::new(w / 2.0, h / 2.0, t / 2.0),
                ));
            }
            depth = Some(t);
            parts
        }
        other => {
            return Err(e(format!(
                "unknown shape kind '{other}' (expected box, sphere, cylinder, prism, convex, mesh, pierced_wall)"
            )));
        }
    };
    let mut local_aabb = aabb_of(parts.iter().flat_map(|p| p.points.iter().copied()));
    if let Some(s) = &surface {
        for v in &s.mesh.vertices {
            local_aabb.take_point(Point3::new(v[0], v[1], v[2]));
        }
    }
    if local_aabb.extents().iter().any(|v| !v.is_finite()) {
        return Err(e("shape has no extent".into()));
    }
    Ok(Shape {
        kind: spec.kind.clone(),
        parts,
        surface,
        local_aabb,
        profile,
        depth,
    })
}

/// Why a shape could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum ShapeBuildError {
    /// The spec itself is wrong.
    Invalid(String),
    /// The mesh file (name, reason) could not be loaded.
    Mesh(String, String),
}

#[cfg(test)]
mod tests {
    use super::*;

    fn no_mesh(_: &str) -> Result<TriangleMesh, String> {
        Err("no meshes in this test".into())
    }

    fn spec(kind: &str) -> ShapeSpec {
        ShapeSpec::of_kind(kind)
    }

    #[test]
    fn star_is_decomposed_and_collides_like_a_star() {
        let mut s = spec("prism");
        s.profile = Some(ProfileSpec {
            star: Some(5),
            radius: Some(1.0),
            inner_radius: Some(0.4),
            ..Default::default()
        });
        s.height = Some(0.2);
        let star = build_shape(&s, &mut no_mesh).expect("star builds");
        assert_eq!(star.parts.len(), 8, "10-gon star -> 8 ear triangles");
        let mut b = spec("box");
        b.half_extents = Some([0.05, 0.05, 0.05]);
        let probe = build_shape(&b, &mut no_mesh).expect("box");
        let id = Isometry3::identity();
        // Centre is inside, a point between two branches (angle of an inner vertex, radius 0.7) is not.
        assert!(star.intersects(&id, &probe, &id));
        let a = std::f64::consts::FRAC_PI_2 + std::f64::consts::PI / 5.0;
        let gap = Isometry3::translation(0.8 * a.cos(), 0.8 * a.sin(), 0.0);
        assert!(!star.intersects(&id, &probe, &gap));
        let tip = Isometry3::translation(0.0, 0.9, 0.0);
        assert!(star.intersects(&id, &probe, &tip));
    }

    #[test]
    fn pierced_wall_leaves_its_holes_open() {
        let mut w = spec("pierced_wall");
        w.size = Some([4.0, 2.0]);
        w.thickness = Some(0.1);
        w.holes = Some(vec![
            HoleSpec {
                name: Some("tri".into()),
                center: [-1.0, 0.0],
                profile: ProfileSpec {
                    regular: Some(3),
                    radius: Some(0.5),
                    ..Default::default()
                },
            },
            HoleSpec {
                name: Some("round".into()),
                center: [1.0, 0.0],
                profile: ProfileSpec {
                    circle: Some(true),
                    radius: Some(0.4),
                    ..Default::default()
                },
            },
        ]);
        let wall = build_shape(&w, &mut no_mesh).expect("wall builds");
        let mut b = spec("box");
        b.half_extents = Some([0.1, 0.1, 0.3]);
        let rod = build_shape(&b, &mut no_mesh).expect("box");
        let id = Isometry3::identity();
        assert!(!wall.intersects(&id, &rod, &Isometry3::translation(1.0, 0.0, 0.0)));
        assert!(!wall.intersects(&id, &rod, &Isometry3::translation(-1.0, -0.05, 0.0)));
        assert!(wall.intersects(&id, &rod, &Isometry3::translation(0.0, 0.0, 0.0)));
        assert!(wall.intersects(&id, &rod, &Isometry3::translation(1.0, 0.35, 0.0)));
        // Total area of the pieces = wall minus holes.
        let area: f64 = wall
            .parts
            .iter()
            .map(|p| {
                let ring: Vec<[f64; 2]> = p
                    .points
                    .iter()
                    .filter(|q| q.z > 0.0)
                    .map(|q| [q.x, q.y])
                    .collect();
                signed_area(&ring).abs()
            })
            .sum();
        let tri = 3.0 * 3f64.sqrt() / 4.0 * 0.25;
        let circle = 0.5 * 48.0 * 0.16 * (std::f64::consts::TAU / 48.0).sin();
        assert!((area - (8.0 - tri - circle)).abs() < 1e-9, "area {area}");
    }

    #[test]
    fn degenerate_shapes_are_rejected_with_reasons() {
        let mut b = spec("box");
        b.half_extents = Some([1.0, 0.0, 1.0]);
        assert!(
            matches!(build_shape(&b, &mut no_mesh), Err(ShapeBuildError::Invalid(m)) if m.contains("positive"))
        );
        let mut p = spec("prism");
        p.height = Some(1.0);
        p.profile = Some(ProfileSpec {
            points: Some(vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]),
            ..Default::default()
        });
        assert!(
            matches!(build_shape(&p, &mut no_mesh), Err(ShapeBuildError::Invalid(m)) if m.contains("degenerate"))
        );
        let mut c = spec("convex");
        c.points = Some(vec![
            [0.0; 3],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ]);
        assert!(build_shape(&c, &mut no_mesh).is_err());
        assert!(build_shape(&spec("blob"), &mut no_mesh).is_err());
        let mut m = spec("mesh");
        m.file = Some("x.obj".into());
        assert!(
            matches!(build_shape(&m, &mut no_mesh), Err(ShapeBuildError::Mesh(f, _)) if f == "x.obj")
        );
    }
}
