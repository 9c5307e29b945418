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

use crate::error::{MeshLoadError, ShapeBuildError};
use crate::mesh::{TriangleMesh, prepare_mesh};
use crate::polygon::ProfileSpec;
use crate::polygon::{is_convex, rect_minus_convex, triangulate};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::query::{Ray, RayCast};
use parry3d_f64::shape::{SharedShape, TriMesh};
use serde::{Deserialize, Serialize};

/// A hole through a [`ShapeSpec::PiercedWall`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HoleSpec {
    /// Optional name (for messages).
    #[serde(default)]
    pub name: Option<String>,
    /// Centre of the hole in the wall's local `x, y`.
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub center: [f64; 2],
    /// The hole's outline (must be convex).
    pub profile: ProfileSpec,
}

/// A shape as written in scene files: `kind` selects the variant, and serde checks that the
/// table holds exactly that kind's fields (a missing field, or one of another kind, is a
/// [`crate::ModelError::Syntax`] error at the shape's `{…}`).
///
/// | kind | fields |
/// |---|---|
/// | `box` | `half_extents` |
/// | `sphere` | `radius` |
/// | `cylinder` | `radius`, `half_height` (axis = local z) |
/// | `prism` | `profile`, `height` (extruded along local z, centred) |
/// | `convex` | `points` (convex hull) |
/// | `mesh` | `file` (OBJ or STL, relative to the scene file), optional `scale` (a closed mesh is a solid, an open one a surface) |
/// | `pierced_wall` | `size = [w, h]` (local x, y), `thickness` (local z), optional `holes` |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapeSpec {
    /// An axis-aligned box centred on the origin.
    Box {
        /// Half extents, metres.
        #[serde(deserialize_with = "crate::fixed_array::exact")]
        half_extents: [f64; 3],
    },
    /// A sphere centred on the origin.
    Sphere {
        /// Radius, metres.
        radius: f64,
    },
    /// A cylinder along local z, centred on the origin.
    Cylinder {
        /// Radius, metres.
        radius: f64,
        /// Half height, metres.
        half_height: f64,
    },
    /// A 2D profile extruded along local z, centred on the origin.
    Prism {
        /// The profile in local `x, y`.
        profile: ProfileSpec,
        /// Height, metres.
        height: f64,
    },
    /// The convex hull of points.
    Convex {
        /// The points, metres.
        #[serde(deserialize_with = "crate::fixed_array::exact_vec")]
        points: Vec<[f64; 3]>,
    },
    /// A triangle mesh file.
    Mesh {
        /// OBJ or STL file, relative to the scene file.
        file: String,
        /// Uniform scale applied to the mesh (default 1).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        scale: Option<f64>,
    },
    /// A wall in the local `x, y` plane pierced by convex holes side by side.
    PiercedWall {
        /// `[width, height]` along local x and y, metres.
        #[serde(deserialize_with = "crate::fixed_array::exact")]
        size: [f64; 2],
        /// Thickness along local z, metres.
        thickness: f64,
        /// The holes (none: a plain wall).
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        holes: Vec<HoleSpec>,
    },
}

impl ShapeSpec {
    /// The kind as written in scene files (`box`, `pierced_wall`…).
    pub fn kind(&self) -> &'static str {
        match self {
            ShapeSpec::Box { .. } => "box",
            ShapeSpec::Sphere { .. } => "sphere",
            ShapeSpec::Cylinder { .. } => "cylinder",
            ShapeSpec::Prism { .. } => "prism",
            ShapeSpec::Convex { .. } => "convex",
            ShapeSpec::Mesh { .. } => "mesh",
            ShapeSpec::PiercedWall { .. } => "pierced_wall",
        }
    }

    /// The mesh file of a `mesh` spec, as written in the scene.
    pub fn mesh_file(&self) -> Option<&str> {
        match self {
            ShapeSpec::Mesh { file, .. } => Some(file),
            _ => None,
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
    /// True when the part is the box of its points' bounds (its points are that box's eight
    /// corners, as a box or a rectangular piece of a pierced wall): placed with an
    /// axis-aligned rotation, it fills its world bounds ([`PlacedPart::fills_aabb`]).
    pub box_like: bool,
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
    /// True when the part fills `aabb` (to rounding): a [`ConvexPart::box_like`] part placed
    /// with an [`axis_aligned`] rotation. The distance between two such parts is the distance
    /// between their bounds.
    pub fills_aabb: bool,
}

impl PlacedPart {
    /// `part` of a shape placed at `pose`.
    #[inline]
    pub fn new(part: &ConvexPart, pose: &Isometry3<f64>) -> Self {
        let iso = pose * part.offset;
        Self {
            iso,
            aabb: part.shape.compute_aabb(&iso),
            fills_aabb: part.box_like && axis_aligned(&iso.rotation),
        }
    }
}

/// True when `rotation` maps the axes onto the axes: every entry of its matrix is within
/// 1e-12 of 0 or ±1 (a box so turned is its own bounds, to within 1e-12 of its size).
pub fn axis_aligned(rotation: &UnitQuaternion<f64>) -> bool {
    let q = rotation.quaternion();
    if q.w == 1.0 && q.i == 0.0 && q.j == 0.0 && q.k == 0.0 {
        return true;
    }
    rotation
        .to_rotation_matrix()
        .matrix()
        .iter()
        .all(|v| v.abs() < 1e-12 || (v.abs() - 1.0).abs() < 1e-12)
}

/// True when `points` are exactly the eight corners of their bounds (each corner at least
/// once, no other point).
fn is_box_of(points: &[Point3<f64>]) -> bool {
    let b = aabb_of(points.iter().copied());
    let mut corners = 0u8;
    for p in points {
        let mut bit = 0;
        for k in 0..3 {
            if p[k] == b.maxs[k] {
                bit |= 1 << k;
            } else if p[k] != b.mins[k] {
                return false;
            }
        }
        corners |= 1 << bit;
    }
    corners == 0xFF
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
    /// The holes of a pierced wall, in its local `x, y` (empty for every other kind).
    pub holes: Vec<ShapeHole>,
}

/// A hole of a pierced wall as built: its outline and its Table 3 shape tag.
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeHole {
    /// The outline in the wall's local `x, y` (counter-clockwise, convex).
    pub polygon: Vec<[f64; 2]>,
    /// The shape tag of the paper's Table 3 its profile gives (`round` for a circle,
    /// `triangular`, `square`, `pentagonal` for regular polygons of 3, 4, 5 sides, `star`);
    /// otherwise the hole's name, if it has one.
    pub tag: Option<String>,
}

impl ShapeHole {
    /// True if the local point `(x, y)` is inside the outline (closed).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let n = self.polygon.len();
        n >= 3
            && (0..n).all(|i| {
                let (a, b) = (self.polygon[i], self.polygon[(i + 1) % n]);
                (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]) >= -1e-12
            })
    }
}

/// The Table 3 tag of a hole's profile (see [`ShapeHole::tag`]).
fn hole_tag(hole: &HoleSpec) -> Option<String> {
    let p = &hole.profile;
    let by_form = match (p.circle, p.regular, p.star) {
        (Some(true), _, _) => Some("round"),
        (_, Some(3), _) => Some("triangular"),
        (_, Some(4), _) => Some("square"),
        (_, Some(5), _) => Some("pentagonal"),
        (_, _, Some(_)) => Some("star"),
        _ => None,
    };
    by_form.map(str::to_string).or_else(|| hole.name.clone())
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

/// The mesh loader [`build_shape`] is given: a mesh file name as written in the scene to its
/// triangles (the caller does the IO).
pub type MeshLoader<'a> = dyn FnMut(&str) -> Result<TriangleMesh, MeshLoadError> + 'a;

/// Builds the geometry of a spec. `load_mesh` turns a mesh file name into a mesh; its error
/// comes back as [`ShapeBuildError::Mesh`] naming the file.
pub fn build_shape(
    spec: &ShapeSpec,
    load_mesh: &mut MeshLoader<'_>,
) -> Result<Shape, ShapeBuildError> {
    let geometry = match spec {
        ShapeSpec::Box { half_extents } => box_geometry(*half_extents)?,
        ShapeSpec::Sphere { radius } => sphere_geometry(*radius)?,
        ShapeSpec::Cylinder {
            radius,
            half_height,
        } => cylinder_geometry(*radius, *half_height)?,
        ShapeSpec::Prism { profile, height } => prism_geometry(profile, *height)?,
        ShapeSpec::Convex { points } => convex_geometry(points)?,
        ShapeSpec::Mesh { file, scale } => mesh_geometry(file, *scale, load_mesh)?,
        ShapeSpec::PiercedWall {
            size,
            thickness,
            holes,
        } => pierced_wall_geometry(*size, *thickness, holes)?,
    };
    geometry.into_shape(spec.kind())
}

/// What the builder of one kind makes: the [`Shape`] fields but its kind and bounds.
#[derive(Default)]
struct Geometry {
    parts: Vec<ConvexPart>,
    surface: Option<SurfaceMesh>,
    profile: Option<Vec<[f64; 2]>>,
    depth: Option<f64>,
    holes: Vec<ShapeHole>,
}

impl Geometry {
    /// Solid geometry of convex parts alone.
    fn of_parts(parts: Vec<ConvexPart>) -> Self {
        Geometry {
            parts,
            ..Default::default()
        }
    }

    /// The shape of `kind`, its bounds those of every part point and mesh vertex.
    fn into_shape(self, kind: &str) -> Result<Shape, ShapeBuildError> {
        let mut local_aabb = aabb_of(self.parts.iter().flat_map(|p| p.points.iter().copied()));
        if let Some(s) = &self.surface {
            for v in &s.mesh.vertices {
                local_aabb.take_point(Point3::new(v[0], v[1], v[2]));
            }
        }
        if local_aabb.extents().iter().any(|v| !v.is_finite()) {
            return Err(ShapeBuildError::NoExtent);
        }
        Ok(Shape {
            kind: kind.to_string(),
            parts: self.parts,
            surface: self.surface,
            local_aabb,
            profile: self.profile,
            depth: self.depth,
            holes: self.holes,
        })
    }
}

/// Largest length a scene may give a shape (half extent, radius, height, size), metres: the
/// bound of mesh coordinates ([`crate::MAX_MESH_COORDINATE`]). Far larger boxes lose the
/// precision the collision tests need (a 1e300 box around the start was not seen).
pub const MAX_SHAPE_LENGTH: f64 = crate::mesh::MAX_MESH_COORDINATE;

/// A usable shape length: finite, positive, at most [`MAX_SHAPE_LENGTH`].
fn is_length(v: f64) -> bool {
    v.is_finite() && v > 0.0 && v <= MAX_SHAPE_LENGTH
}

/// `value` if it is a usable length ([`is_length`]), else the error naming `kind` and `field`.
fn positive(kind: &'static str, field: &'static str, value: f64) -> Result<f64, ShapeBuildError> {
    if is_length(value) {
        Ok(value)
    } else {
        Err(ShapeBuildError::NotPositive { kind, field, value })
    }
}

/// `box`: one box part; its cross-section in local `x, y` is the profile.
fn box_geometry(he: [f64; 3]) -> Result<Geometry, ShapeBuildError> {
    if !he.iter().all(|v| is_length(*v)) {
        return Err(ShapeBuildError::BoxHalfExtents(he));
    }
    Ok(Geometry {
        parts: vec![box_part(Vector3::zeros(), Vector3::from(he))],
        surface: None,
        profile: Some(vec![
            [-he[0], -he[1]],
            [he[0], -he[1]],
            [he[0], he[1]],
            [-he[0], he[1]],
        ]),
        depth: Some(2.0 * he[2]),
        holes: Vec::new(),
    })
}

/// `sphere`: one ball part, its hull points on 9 parallels × 16 meridians.
fn sphere_geometry(radius: f64) -> Result<Geometry, ShapeBuildError> {
    let r = positive("sphere", "radius", radius)?;
    let mut pts = Vec::new();
    for i in 0..=8 {
        let th = std::f64::consts::PI * i as f64 / 8.0;
        for j in 0..16 {
            let ph = std::f64::consts::TAU * j as f64 / 16.0;
            pts.push(Point3::new(
                r * libm::sin(th) * libm::cos(ph),
                r * libm::sin(th) * libm::sin(ph),
                r * libm::cos(th),
            ));
        }
    }
    Ok(Geometry::of_parts(vec![ConvexPart {
        shape: SharedShape::ball(r),
        offset: Isometry3::identity(),
        points: pts,
        local_box: None,
        box_like: false,
    }]))
}

/// `cylinder`: one parry cylinder turned onto local z; its profile a 32-gon.
fn cylinder_geometry(radius: f64, half_height: f64) -> Result<Geometry, ShapeBuildError> {
    let r = positive("cylinder", "radius", radius)?;
    let hh = positive("cylinder", "half_height", half_height)?;
    let n = 32;
    let circle: Vec<[f64; 2]> = (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            [r * libm::cos(a), r * libm::sin(a)]
        })
        .collect();
    let pts = prism_points(&circle, -hh, hh);
    // parry's cylinder axis is y; turn it onto z.
    let offset = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_euler_angles(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
    );
    Ok(Geometry {
        parts: vec![ConvexPart {
            shape: SharedShape::cylinder(hh, r),
            offset,
            points: pts,
            local_box: None,
            box_like: false,
        }],
        surface: None,
        profile: Some(circle),
        depth: Some(2.0 * hh),
        holes: Vec::new(),
    })
}

/// `prism`: one hull part for a convex profile, one per ear triangle otherwise.
fn prism_geometry(profile: &ProfileSpec, height: f64) -> Result<Geometry, ShapeBuildError> {
    let h = positive("prism", "height", height)?;
    let poly = profile.polygon()?;
    let slab = |ring: &[[f64; 2]]| hull_part(prism_points(ring, -h / 2.0, h / 2.0));
    let parts = if is_convex(&poly) {
        vec![slab(&poly)?]
    } else {
        triangulate(&poly)?
            .iter()
            .map(|t| slab(t))
            .collect::<Result<Vec<_>, _>>()?
    };
    Ok(Geometry {
        parts,
        surface: None,
        profile: Some(poly),
        depth: Some(h),
        holes: Vec::new(),
    })
}

/// `convex`: one hull part of at least 4 finite points spanning a volume.
fn convex_geometry(points: &[[f64; 3]]) -> Result<Geometry, ShapeBuildError> {
    if points.len() < 4 {
        return Err(ShapeBuildError::TooFewPoints(points.len()));
    }
    if points.iter().flatten().any(|v| !v.is_finite()) {
        return Err(ShapeBuildError::NonFinitePoint);
    }
    let pts: Vec<Point3<f64>> = points
        .iter()
        .map(|p| Point3::new(p[0], p[1], p[2]))
        .collect();
    if aabb_of(pts.iter().copied()).extents().min() < 1e-9 {
        return Err(ShapeBuildError::Flat);
    }
    Ok(Geometry::of_parts(vec![hull_part(pts)?]))
}

/// `mesh`: a surface, no convex parts.
fn mesh_geometry(
    file: &str,
    scale: Option<f64>,
    load_mesh: &mut MeshLoader<'_>,
) -> Result<Geometry, ShapeBuildError> {
    let scale = scale.unwrap_or(1.0);
    if !scale.is_finite() || scale <= 0.0 {
        return Err(ShapeBuildError::MeshScale(scale));
    }
    let mesh_error = |error| ShapeBuildError::Mesh {
        file: file.to_string(),
        error,
    };
    let mesh = load_mesh(file).map_err(mesh_error)?;
    Ok(Geometry {
        surface: Some(surface_mesh(mesh, scale).map_err(mesh_error)?),
        ..Default::default()
    })
}

/// A hole of a pierced wall, placed in the wall's `x, y`: its polygon, x range and label.
struct WallHole {
    poly: Vec<[f64; 2]>,
    x_min: f64,
    x_max: f64,
    label: String,
    tag: Option<String>,
}

/// `pierced_wall`: the wall cut at the middle between neighbouring holes into slabs, each
/// slab minus its hole decomposed into convex pieces ([`rect_minus_convex`]); a wall without
/// holes is one box.
fn pierced_wall_geometry(
    size: [f64; 2],
    thickness: f64,
    holes: &[HoleSpec],
) -> Result<Geometry, ShapeBuildError> {
    let [w, h] = size;
    if !(is_length(w) && is_length(h)) {
        return Err(ShapeBuildError::WallSize(size));
    }
    let t = positive("pierced_wall", "thickness", thickness)?;
    let hs = wall_holes(w, h, holes)?;
    let mut parts = Vec::new();
    let mut x_lo = -w / 2.0;
    for (i, hole) in hs.iter().enumerate() {
        let x_hi = match hs.get(i + 1) {
            Some(next) => 0.5 * (hole.x_max + next.x_min),
            None => w / 2.0,
        };
        for piece in rect_minus_convex([[x_lo, -h / 2.0], [x_hi, h / 2.0]], &hole.poly) {
            parts.push(hull_part(prism_points(&piece, -t / 2.0, t / 2.0))?);
        }
        x_lo = x_hi;
    }
    if hs.is_empty() {
        parts.push(box_part(
            Vector3::zeros(),
            Vector3::new(w / 2.0, h / 2.0, t / 2.0),
        ));
    }
    let holes = hs
        .into_iter()
        .map(|h| ShapeHole {
            polygon: h.poly,
            tag: h.tag,
        })
        .collect();
    Ok(Geometry {
        depth: Some(t),
        holes,
        ..Geometry::of_parts(parts)
    })
}

/// The holes of a `w × h` pierced wall placed and checked (convex, inside the wall, side by
/// side), sorted from left to right.
fn wall_holes(w: f64, h: f64, holes: &[HoleSpec]) -> Result<Vec<WallHole>, ShapeBuildError> {
    let mut hs = Vec::with_capacity(holes.len());
    for (k, hole) in holes.iter().enumerate() {
        let label = hole
            .name
            .clone()
            .unwrap_or_else(|| format!("hole {}", k + 1));
        let poly = match hole.profile.polygon() {
            Ok(poly) if is_convex(&poly) => poly,
            Ok(_) => return Err(ShapeBuildError::HoleNotConvex { hole: label }),
            Err(error) => return Err(ShapeBuildError::HoleProfile { hole: label, error }),
        };
        let poly: Vec<[f64; 2]> = poly
            .iter()
            .map(|p| [p[0] + hole.center[0], p[1] + hole.center[1]])
            .collect();
        let (x_min, x_max) = poly
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p[0]), b.max(p[0])));
        let (y_min, y_max) = poly
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p[1]), b.max(p[1])));
        if x_min <= -w / 2.0 || x_max >= w / 2.0 || y_min <= -h / 2.0 || y_max >= h / 2.0 {
            return Err(ShapeBuildError::HoleAtEdge { hole: label });
        }
        hs.push(WallHole {
            poly,
            x_min,
            x_max,
            label,
            tag: hole_tag(hole),
        });
    }
    hs.sort_by(|a, b| a.x_min.total_cmp(&b.x_min));
    for pair in hs.windows(2) {
        if pair[1].x_min <= pair[0].x_max {
            return Err(ShapeBuildError::HolesOverlap {
                left: pair[0].label.clone(),
                right: pair[1].label.clone(),
            });
        }
    }
    Ok(hs)
}

/// The points of the prism `poly × [z0, z1]`.
fn prism_points(poly: &[[f64; 2]], z0: f64, z1: f64) -> Vec<Point3<f64>> {
    poly.iter()
        .flat_map(|p| [Point3::new(p[0], p[1], z0), Point3::new(p[0], p[1], z1)])
        .collect()
}

/// A convex part: the hull of `points`, in the shape frame.
fn hull_part(points: Vec<Point3<f64>>) -> Result<ConvexPart, ShapeBuildError> {
    let shape = SharedShape::convex_hull(&points).ok_or(ShapeBuildError::DegenerateHull)?;
    Ok(ConvexPart {
        shape,
        offset: Isometry3::identity(),
        box_like: is_box_of(&points),
        points,
        local_box: None,
    })
}

/// A mesh as collision geometry: scaled and checked by [`prepare_mesh`], then a parry
/// `TriMesh` (BVH only: containment is decided by ray casts, see
/// [`SurfaceMesh::contains_point`], so parry's pseudo-normals, whose hash maps cost more
/// than the BVH on large meshes, are not computed).
fn surface_mesh(mesh: TriangleMesh, scale: f64) -> Result<SurfaceMesh, MeshLoadError> {
    let (mesh, topo) = prepare_mesh(mesh, scale)?;
    let verts: Vec<Point3<f64>> = mesh
        .vertices
        .iter()
        .map(|v| Point3::new(v[0], v[1], v[2]))
        .collect();
    let tm = TriMesh::new(verts, mesh.triangles.clone())
        .map_err(|err| MeshLoadError::TriMesh(format!("{err:?}")))?;
    Ok(SurfaceMesh {
        shape: SharedShape::new(tm),
        mesh,
        closed: topo.closed,
        open_edges: topo.open_edges,
    })
}

/// A box part of half extents `he` centred at `center` in the shape frame.
fn box_part(center: Vector3<f64>, he: Vector3<f64>) -> ConvexPart {
    let lb = Aabb::new(Point3::from(center - he), Point3::from(center + he));
    ConvexPart {
        shape: SharedShape::cuboid(he.x, he.y, he.z),
        offset: Isometry3::from_parts(Translation3::from(center), UnitQuaternion::identity()),
        points: lb.vertices().to_vec(),
        local_box: Some(lb),
        box_like: true,
    }
}

/// The bounds of `points` (invalid, i.e. infinite, when there are none).
fn aabb_of(points: impl Iterator<Item = Point3<f64>>) -> Aabb {
    let mut a = Aabb::new_invalid();
    for p in points {
        a.take_point(p);
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::polygon::signed_area;

    fn no_mesh(_: &str) -> Result<TriangleMesh, MeshLoadError> {
        Err(MeshLoadError::Unavailable("no meshes in this test".into()))
    }

    fn cube(half: [f64; 3]) -> Shape {
        build_shape(&ShapeSpec::Box { half_extents: half }, &mut no_mesh).expect("box")
    }

    #[test]
    fn star_is_decomposed_and_collides_like_a_star() {
        let s = ShapeSpec::Prism {
            profile: ProfileSpec {
                star: Some(5),
                radius: Some(1.0),
                inner_radius: Some(0.4),
                ..Default::default()
            },
            height: 0.2,
        };
        let star = build_shape(&s, &mut no_mesh).expect("star builds");
        assert_eq!(star.parts.len(), 8, "10-gon star -> 8 ear triangles");
        let probe = cube([0.05, 0.05, 0.05]);
        let id = Isometry3::identity();
        // Centre is inside, a point between two branches (angle of an inner vertex, radius 0.7) is not.
        assert!(star.intersects(&id, &probe, &id));
        let a = std::f64::consts::FRAC_PI_2 + std::f64::consts::PI / 5.0;
        let gap = Isometry3::translation(0.8 * libm::cos(a), 0.8 * libm::sin(a), 0.0);
        assert!(!star.intersects(&id, &probe, &gap));
        let tip = Isometry3::translation(0.0, 0.9, 0.0);
        assert!(star.intersects(&id, &probe, &tip));
    }

    #[test]
    fn box_like_parts_fill_their_bounds_only_when_axis_aligned() {
        let wall = |profile| ShapeSpec::PiercedWall {
            size: [4.0, 2.0],
            thickness: 0.1,
            holes: vec![HoleSpec {
                name: None,
                center: [0.0, 0.0],
                profile,
            }],
        };
        let square = ProfileSpec {
            points: Some(vec![[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]),
            ..Default::default()
        };
        let triangle = ProfileSpec {
            regular: Some(3),
            radius: Some(0.5),
            ..Default::default()
        };
        // A square hole cuts the wall into boxes; a triangular one into other pieces.
        let squared = build_shape(&wall(square), &mut no_mesh).expect("wall builds");
        assert!(squared.parts.iter().all(|p| p.box_like));
        let pierced = build_shape(&wall(triangle), &mut no_mesh).expect("wall builds");
        assert!(pierced.parts.iter().any(|p| !p.box_like));
        let turned = UnitQuaternion::from_euler_angles(std::f64::consts::FRAC_PI_2, 0.0, 0.0);
        let tilted = UnitQuaternion::from_euler_angles(0.3, 0.0, 0.0);
        let at = |rot| Isometry3::from_parts(Translation3::new(0.5, 1.0, 2.0), rot);
        let b = cube([0.2, 0.3, 0.4]);
        assert!(PlacedPart::new(&b.parts[0], &at(turned)).fills_aabb);
        assert!(!PlacedPart::new(&b.parts[0], &at(tilted)).fills_aabb);
        // A box-like piece turned a quarter fills its bounds: their corners are its points.
        for part in &squared.parts {
            let placed = PlacedPart::new(part, &at(turned));
            assert!(placed.fills_aabb);
            for p in &part.points {
                let w = at(turned) * p;
                for k in 0..3 {
                    let (lo, hi) = (placed.aabb.mins[k], placed.aabb.maxs[k]);
                    assert!((w[k] - lo).abs() < 1e-12 || (w[k] - hi).abs() < 1e-12);
                }
            }
        }
        assert!(!is_box_of(&[Point3::origin(), Point3::new(1.0, 1.0, 1.0)]));
    }

    #[test]
    fn pierced_wall_leaves_its_holes_open() {
        let w = ShapeSpec::PiercedWall {
            size: [4.0, 2.0],
            thickness: 0.1,
            holes: vec![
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
            ],
        };
        let wall = build_shape(&w, &mut no_mesh).expect("wall builds");
        let rod = cube([0.1, 0.1, 0.3]);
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
        let circle = 0.5 * 48.0 * 0.16 * libm::sin(std::f64::consts::TAU / 48.0);
        assert!((area - (8.0 - tri - circle)).abs() < 1e-9, "area {area}");
    }

    #[test]
    fn degenerate_shapes_are_rejected_with_reasons() {
        let b = ShapeSpec::Box {
            half_extents: [1.0, 0.0, 1.0],
        };
        let e = build_shape(&b, &mut no_mesh).expect_err("flat box");
        assert_eq!(e, ShapeBuildError::BoxHalfExtents([1.0, 0.0, 1.0]));
        assert!(e.to_string().contains("positive"), "{e}");
        let p = ShapeSpec::Prism {
            height: 1.0,
            profile: ProfileSpec {
                points: Some(vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]),
                ..Default::default()
            },
        };
        let e = build_shape(&p, &mut no_mesh).expect_err("flat profile");
        assert_eq!(
            e,
            ShapeBuildError::Profile(crate::polygon::PolygonError::ZeroArea)
        );
        assert!(e.to_string().contains("degenerate"), "{e}");
        let c = ShapeSpec::Convex {
            points: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]],
        };
        assert_eq!(
            build_shape(&c, &mut no_mesh).err(),
            Some(ShapeBuildError::Flat)
        );
        let s = ShapeSpec::Sphere { radius: -1.0 };
        let e = build_shape(&s, &mut no_mesh).expect_err("negative radius");
        assert_eq!(
            e.to_string(),
            "sphere: `radius` must be a positive number of at most 1e9 m, got -1"
        );
        let s = ShapeSpec::Sphere { radius: 1e300 };
        let e = build_shape(&s, &mut no_mesh).expect_err("huge radius");
        assert!(e.to_string().contains("at most 1e9 m"), "{e}");
        let m = ShapeSpec::Mesh {
            file: "x.obj".into(),
            scale: None,
        };
        assert!(
            matches!(build_shape(&m, &mut no_mesh), Err(ShapeBuildError::Mesh { file, error: MeshLoadError::Unavailable(_) }) if file == "x.obj")
        );
    }

    #[test]
    fn each_kind_takes_its_own_fields_only() {
        let parse = |t: &str| toml::from_str::<ShapeSpec>(t).map_err(|e| e.message().to_string());
        assert_eq!(
            parse("kind = \"sphere\"\nradius = 0.5"),
            Ok(ShapeSpec::Sphere { radius: 0.5 })
        );
        let e = parse("kind = \"box\"").expect_err("no half_extents");
        assert!(e.contains("missing field `half_extents`"), "{e}");
        let e = parse("kind = \"sphere\"\nradius = 0.5\nhalf_extents = [1, 1, 1]")
            .expect_err("a box field on a sphere");
        assert!(e.contains("unknown field `half_extents`"), "{e}");
        let e = parse("kind = \"blob\"").expect_err("unknown kind");
        assert!(e.contains("unknown variant `blob`"), "{e}");
    }
}
