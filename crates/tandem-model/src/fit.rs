//! Geometric compatibility of manipulated objects and wall holes (the paper's Table 3,
//! §5.2.1), decided by collision checking with parry3d through [`Shape::intersects_placed`].
//!
//! # The question
//! Can `object` cross the wall through the hole that place `place` stands for, when it may
//! turn about the wall normal and shift a little sideways, while it is translated along the
//! normal from one side of the wall to the other?
//!
//! # The hole frame ([`hole_frame`])
//! * The **walls** are the fixed obstacles whose world bounds overlap the place region.
//! * **Axis.** When one of them is a `pierced_wall` whose slab (its thickness around its pose
//!   origin) holds the region centre and which the region crosses (the region is longer than
//!   the thickness along the wall's normal), the axis is that wall's local `z` in the world.
//!   Otherwise (a gap beside a box wall, a mesh…) the axis is the world axis along which the
//!   region sticks out of the walls' bounds on both sides while the line through the region
//!   centre along that axis stays free; the slab is the walls' bounds along that axis.
//! * **Centre.** The centre of the place region, moved along the axis onto the slab's
//!   mid-plane. (A declared hole place's region is the hole's bounding box; an identified one
//!   is the box of the cells inside the hole, within a cell of it.)
//!
//! # The search ([`passes_through_with`])
//! The object's local `z` (a prism's or cylinder's axis) is turned onto the hole axis, then
//! the object is turned by `θ` about the axis, for `θ` every `rotation_step_deg` over one
//! period of the object's rotational symmetry (360° / k when its profile repeats k times, so a
//! pentagon is tried over 72°). For each `θ` the object's cross-section is centred on the hole
//! centre (bounding-box centre on bounding-box centre) and shifted by lateral offsets on a
//! `(2·offset_steps + 1)²` grid spanning `± offset_fraction` of the hole's half size, nearest
//! first. A candidate pose is first tested with the object centred in the wall slab (most
//! candidates fail there), then at every position along the axis from first contact with the
//! slab to leaving it, `positions_per_thickness` positions per wall thickness. Positions out
//! of the slab cannot touch the wall, so they are not tested. Only the wall parts near the
//! hole are kept for the test. The first candidate free at every position wins.
//!
//! Moving obstacles are ignored: compatibility is a property of the static wall.

use crate::environment::EnvironmentModel;
use crate::error::MeshLoadError;
use crate::ids::{ObstacleId, PlaceId};
use crate::scene::ManipulatedObject;
use crate::shape::{ConvexPart, PlacedPart, Shape, SurfaceMesh, aabb_overlap};
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use serde::{Deserialize, Serialize};

/// Outcome of a fit test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitResult {
    /// The object crosses the hole without touching the wall.
    pub passes: bool,
    /// The turn about the hole axis that works, degrees (when it passes).
    pub rotation_deg: Option<f64>,
    /// The lateral offset from the hole centre that works, metres along the hole frame's
    /// `u` and `v` axes (when it passes).
    pub offset: Option<[f64; 2]>,
    /// The hole axis used, world frame (`None` when the place is not a hole in a wall).
    pub axis: Option<[f64; 3]>,
    /// The pose that works, centred in the wall slab (when it passes): moving it along
    /// `axis` through the wall is collision-free.
    pub pose: Option<Isometry3<f64>>,
}

impl FitResult {
    fn fail(axis: Option<[f64; 3]>) -> Self {
        FitResult {
            passes: false,
            rotation_deg: None,
            offset: None,
            axis,
            pose: None,
        }
    }
}

/// Sampling parameters of the search.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitParams {
    /// Rotation step about the hole axis, degrees.
    pub rotation_step_deg: f64,
    /// Lateral offsets: this many steps each way on each of the two lateral axes.
    pub offset_steps: u32,
    /// The offset grid spans this fraction of the hole's half size (per lateral axis).
    pub offset_fraction: f64,
    /// Positions along the axis per wall thickness.
    pub positions_per_thickness: u32,
}

impl Default for FitParams {
    fn default() -> Self {
        FitParams {
            rotation_step_deg: 0.5,
            offset_steps: 2,
            offset_fraction: 0.3,
            positions_per_thickness: 8,
        }
    }
}

/// Where a hole is: its axis, centre, lateral frame and the wall slab around it.
#[derive(Clone, Debug, PartialEq)]
pub struct HoleFrame {
    /// Unit axis (the wall normal), world frame.
    pub normal: Vector3<f64>,
    /// First lateral unit axis.
    pub u: Vector3<f64>,
    /// Second lateral unit axis (`normal × u`).
    pub v: Vector3<f64>,
    /// Hole centre on the wall's mid-plane.
    pub center: Point3<f64>,
    /// Wall thickness along the axis, metres.
    pub thickness: f64,
    /// Half size of the place region along `u` and `v`, metres.
    pub half_size: [f64; 2],
    /// The fixed obstacles forming the wall.
    pub walls: Vec<ObstacleId>,
}

/// Derives the hole frame of `place` (see the module doc), or `None` when the place is not a
/// hole through a wall (no fixed obstacle overlaps it, or no axis crosses it).
pub fn hole_frame(model: &EnvironmentModel, place: PlaceId) -> Option<HoleFrame> {
    let region = model.places.get(place.index())?.region;
    let ra = region.aabb();
    let walls: Vec<&crate::obstacle::Obstacle> = model
        .scene
        .obstacles
        .iter()
        .filter(|o| o.motion.is_none())
        .filter(|o| {
            let b = o.shape.local_aabb.transform_by(&o.pose);
            (0..3).all(|i| b.mins[i] <= ra.maxs[i] + 1e-9 && ra.mins[i] <= b.maxs[i] + 1e-9)
        })
        .collect();
    if walls.is_empty() {
        return None;
    }
    let c = Point3::from(region.center());
    let ext = Vector3::from(region.extents());
    // A pierced wall whose slab holds the region centre and which the region crosses.
    let pierced = walls.iter().find_map(|w| {
        if w.shape.kind != "pierced_wall" {
            return None;
        }
        let n = w.pose.rotation * Vector3::z();
        let t = w.shape.depth.unwrap_or(w.shape.local_aabb.extents().z);
        let mid = w.pose.translation.vector.dot(&n);
        let across = ext.x * n.x.abs() + ext.y * n.y.abs() + ext.z * n.z.abs();
        ((c.coords.dot(&n) - mid).abs() <= 0.5 * t + 1e-9 && across > t + 1e-9)
            .then_some((n, mid, t))
    });
    let (normal, mid, thickness) = if let Some(found) = pierced {
        found
    } else {
        let mut wb = Aabb::new_invalid();
        for w in &walls {
            let b = w.shape.local_aabb.transform_by(&w.pose);
            wb.take_point(b.mins);
            wb.take_point(b.maxs);
        }
        let probe = box_probe(model.free_space.min_cell_size().min() * 0.25)?;
        let a = (0..3).find(|&a| {
            let sticks_out = ra.mins[a] < wb.mins[a] - 1e-9 && ra.maxs[a] > wb.maxs[a] + 1e-9;
            let samples = 64;
            let free = (0..=samples).all(|k| {
                let mut p = c;
                p[a] = ra.mins[a] + (ra.maxs[a] - ra.mins[a]) * k as f64 / samples as f64;
                !walls.iter().any(|w| {
                    w.shape
                        .intersects(&w.pose, &probe, &Isometry3::translation(p.x, p.y, p.z))
                })
            });
            sticks_out && free
        })?;
        let mut n = Vector3::zeros();
        n[a] = 1.0;
        (n, 0.5 * (wb.mins[a] + wb.maxs[a]), wb.maxs[a] - wb.mins[a])
    };
    let center = c - n_dot(&normal, &c.coords, mid) * normal;
    let u = any_perpendicular(&normal);
    let v = normal.cross(&u);
    let half = |d: &Vector3<f64>| 0.5 * (d.x.abs() * ext.x + d.y.abs() * ext.y + d.z.abs() * ext.z);
    Some(HoleFrame {
        normal,
        u,
        v,
        center,
        thickness,
        half_size: [half(&u), half(&v)],
        walls: walls.iter().map(|w| w.id).collect(),
    })
}

fn n_dot(n: &Vector3<f64>, p: &Vector3<f64>, mid: f64) -> f64 {
    n.dot(p) - mid
}

fn box_probe(half: f64) -> Option<Shape> {
    let spec = crate::shape::ShapeSpec::Box {
        half_extents: [half; 3],
    };
    crate::shape::build_shape(&spec, &mut |name| {
        Err(MeshLoadError::Unavailable(format!(
            "no mesh '{name}' for a box"
        )))
    })
    .ok()
}

/// A unit vector perpendicular to `n`, chosen deterministically: the world axis least
/// aligned with `n`, made perpendicular. For a wall normal along a world axis, `u` and `v`
/// are world axes too.
fn any_perpendicular(n: &Vector3<f64>) -> Vector3<f64> {
    let mut best = 0;
    for i in 1..3 {
        if n[i].abs() < n[best].abs() {
            best = i;
        }
    }
    let mut e = Vector3::zeros();
    e[(best + 1) % 3] = 1.0;
    if n.cross(&e).norm() < 1e-6 {
        e = Vector3::zeros();
        e[best] = 1.0;
    }
    let u = e - n.dot(&e) * n;
    u.normalize()
}

/// Order of the rotational symmetry of the object's 2D profile about its axis (1 when it
/// has none or no profile; a cylinder, exactly round, is given its polygon's order).
fn symmetry_order(shape: &Shape) -> u32 {
    let Some(p) = &shape.profile else { return 1 };
    let n = p.len() as u32;
    let scale = p
        .iter()
        .map(|q| libm::hypot(q[0], q[1]))
        .fold(0.0, f64::max)
        .max(1e-12);
    for k in (2..=n).rev() {
        if !n.is_multiple_of(k) {
            continue;
        }
        let a = std::f64::consts::TAU / f64::from(k);
        let (s, c) = libm::sincos(a);
        let maps = p.iter().all(|q| {
            let r = [c * q[0] - s * q[1], s * q[0] + c * q[1]];
            p.iter()
                .any(|w| (w[0] - r[0]).abs() + (w[1] - r[1]).abs() < 1e-9 * scale)
        });
        if maps {
            return k;
        }
    }
    1
}

/// [`passes_through_with`] with the default [`FitParams`] (0.5° steps, 5 × 5 offsets,
/// 8 positions per wall thickness).
pub fn passes_through(
    model: &EnvironmentModel,
    object: &ManipulatedObject,
    place: PlaceId,
) -> FitResult {
    passes_through_with(model, object, place, &FitParams::default())
}

/// Does `object` pass through the hole of `place`? See the module doc for the method.
pub fn passes_through_with(
    model: &EnvironmentModel,
    object: &ManipulatedObject,
    place: PlaceId,
    params: &FitParams,
) -> FitResult {
    let Some(frame) = hole_frame(model, place) else {
        return FitResult::fail(None);
    };
    let n = frame.normal;
    let axis = Some([n.x, n.y, n.z]);
    let shape = &object.shape;
    if shape.parts.is_empty() {
        return FitResult::fail(axis);
    }
    let step = if params.rotation_step_deg.is_finite() && params.rotation_step_deg > 0.0 {
        params.rotation_step_deg
    } else {
        FitParams::default().rotation_step_deg
    };
    let period = 360.0 / f64::from(symmetry_order(shape));
    let rotations = ((period / step).ceil() as usize).clamp(1, 100_000);
    let align = UnitQuaternion::rotation_between(&Vector3::z(), &n).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    });
    let n_axis = Unit::new_normalize(n);
    let points: Vec<Point3<f64>> = shape
        .parts
        .iter()
        .flat_map(|p| p.points.iter().copied())
        .collect();
    let radius = shape.bounding_radius();

    // Offsets, nearest the centre first.
    let k = params.offset_steps.min(50) as i32;
    let mut offsets: Vec<[f64; 2]> = Vec::new();
    for i in -k..=k {
        for j in -k..=k {
            let f = |m: i32, h: f64| {
                if k == 0 {
                    0.0
                } else {
                    params.offset_fraction * h * f64::from(m) / f64::from(k)
                }
            };
            offsets.push([f(i, frame.half_size[0]), f(j, frame.half_size[1])]);
        }
    }
    offsets.sort_by(|a, b| {
        libm::hypot(a[0], a[1])
            .total_cmp(&libm::hypot(b[0], b[1]))
            .then(a[0].total_cmp(&b[0]))
            .then(a[1].total_cmp(&b[1]))
    });
    let max_off = offsets
        .iter()
        .map(|o| libm::hypot(o[0], o[1]))
        .fold(0.0, f64::max);

    // The object's extent along the axis once aligned (independent of θ).
    let along: Vec<f64> = points.iter().map(|p| (align * p).coords.dot(&n)).collect();
    let (a_lo, a_hi) = along
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
    let half_len = 0.5 * (a_hi - a_lo);
    let a_mid = 0.5 * (a_hi + a_lo);
    let reach = 0.5 * frame.thickness + half_len;

    // Wall parts near the hole, placed in the world once (the bounds of every part are
    // computed here, not per test), and the walls' surface meshes if any.
    let corridor = {
        let lat = radius + max_off + 1e-6;
        let e = n.abs() * (reach + 1e-6) + Vector3::repeat(lat);
        Aabb::new(frame.center - e, frame.center + e)
    };
    let wall_obstacles = || {
        model
            .scene
            .obstacles
            .iter()
            .filter(|o| frame.walls.contains(&o.id))
    };
    let near: Vec<(&ConvexPart, PlacedPart)> = wall_obstacles()
        .flat_map(|o| o.parts_at(0.0))
        .filter(|(_, b)| aabb_overlap(&b.aabb, &corridor))
        .collect();
    let near_aabb = near
        .iter()
        .fold(Aabb::new_invalid(), |a, (_, b)| a.merged(&b.aabb));
    let surfaces: Vec<(&SurfaceMesh, Isometry3<f64>)> = wall_obstacles()
        .filter_map(|o| o.shape.surface.as_ref().map(|s| (s, o.pose)))
        .collect();
    let hits = |pose: &Isometry3<f64>| {
        shape.intersects_placed(pose, &near_aabb, || near.iter().copied())
            || surfaces
                .iter()
                .any(|(s, sp)| shape.intersects_surface(pose, sp, s))
    };

    let positions = (params.positions_per_thickness.max(1) as f64 * 2.0 * reach
        / frame.thickness.max(1e-9))
    .ceil()
    .clamp(2.0, 10_000.0) as usize;
    for r in 0..rotations {
        let theta = (r as f64 * step).min(period);
        let rot = UnitQuaternion::from_axis_angle(&n_axis, theta.to_radians()) * align;
        // Centre of the rotated cross-section's bounds, in (u, v).
        let (mut ulo, mut uhi, mut vlo, mut vhi) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for p in &points {
            let q = rot * p;
            let (pu, pv) = (q.coords.dot(&frame.u), q.coords.dot(&frame.v));
            ulo = ulo.min(pu);
            uhi = uhi.max(pu);
            vlo = vlo.min(pv);
            vhi = vhi.max(pv);
        }
        let (cu, cv) = (0.5 * (ulo + uhi), 0.5 * (vlo + vhi));
        for off in &offsets {
            let lateral = frame.center.coords + (off[0] - cu) * frame.u + (off[1] - cv) * frame.v;
            let at =
                |s: f64| Isometry3::from_parts(Translation3::from(lateral + (s - a_mid) * n), rot);
            if hits(&at(0.0)) {
                continue;
            }
            let clear = (0..=positions).all(|i| {
                let s = -reach + 2.0 * reach * i as f64 / positions as f64;
                !hits(&at(s))
            });
            if clear {
                return FitResult {
                    passes: true,
                    rotation_deg: Some(theta),
                    offset: Some(*off),
                    axis,
                    pose: Some(at(0.0)),
                };
            }
        }
    }
    FitResult::fail(axis)
}

/// Geometric compatibility of `object` with every shape-tagged place (the holes), sorted by
/// place id: the planner's fit-aware mode uses it to skip holes the object cannot cross.
pub fn compatibility(model: &EnvironmentModel, object: &ManipulatedObject) -> Vec<(PlaceId, bool)> {
    model
        .places
        .iter()
        .filter(|p| p.shape.is_some())
        .map(|p| (p.id, passes_through(model, object, p.id).passes))
        .collect()
}
