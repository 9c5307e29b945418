//! Adapter to the geometric object/hole compatibility of `tandem_model::compatibility` (paper Table 3):
//! used by the fit-aware mode of the semantic planner to exclude holes, and by the fine
//! planning to orient and centre the object in the holes it crosses.

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use tandem_model::ManipulatedObject;
use tandem_model::{EnvironmentModel, PlaceId};
use tandem_model::{FitParams, hole_frame, passes_through_with};

/// For every shape-tagged place (hole): can `object` pass through it?
/// (`tandem_model::compatibility`.)
pub fn compatibility(model: &EnvironmentModel, object: &ManipulatedObject) -> Vec<(PlaceId, bool)> {
    tandem_model::compatibility(model, object)
}

/// The places `object` cannot pass, sorted by id.
pub fn incompatible_places(model: &EnvironmentModel, object: &ManipulatedObject) -> Vec<PlaceId> {
    tandem_model::compatibility(model, object)
        .into_iter()
        .filter(|(_, ok)| !ok)
        .map(|(p, _)| p)
        .collect()
}

/// A way through a hole found by the fit test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoleCrossing {
    /// The object's pose centred in the wall slab.
    pub pose: Isometry3<f64>,
    /// Unit hole axis (wall normal), world frame.
    pub normal: Vector3<f64>,
}

impl HoleCrossing {
    /// The crossing pose moved along the axis to the plane through `p` normal to the axis.
    pub fn at_plane_of(&self, p: &[f64; 3]) -> Isometry3<f64> {
        let t = self.pose.translation.vector;
        let d = (Vector3::from(*p) - t).dot(&self.normal);
        Isometry3::from_parts(Translation3::from(t + d * self.normal), self.pose.rotation)
    }
}

/// Fit parameters used to place the object in a hole during fine planning (coarser than the
/// compatibility table's: 1° steps).
pub fn crossing_params() -> FitParams {
    FitParams {
        rotation_step_deg: 1.0,
        ..FitParams::default()
    }
}

/// The pose with which `object` crosses the hole of `place`, when it fits. Rebuilds the pose
/// `tandem_model::passes_through_with` tested from its rotation and offset (the same
/// construction: local z onto the axis, turn θ about it, bounding-box centre of the
/// cross-section on the hole centre plus the offset, centred in the slab).
pub fn crossing(
    model: &EnvironmentModel,
    object: &ManipulatedObject,
    place: PlaceId,
) -> Option<HoleCrossing> {
    let r = passes_through_with(model, object, place, &crossing_params());
    let (theta, off) = (r.rotation_deg?, r.offset?);
    if !r.passes {
        return None;
    }
    let frame = hole_frame(model, place)?;
    let n = frame.normal;
    let align = UnitQuaternion::rotation_between(&Vector3::z(), &n).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    });
    let rot = UnitQuaternion::from_axis_angle(&Unit::new_normalize(n), theta.to_radians()) * align;
    let points: Vec<Point3<f64>> = object
        .shape
        .parts
        .iter()
        .flat_map(|p| p.points.iter().copied())
        .collect();
    let (mut ulo, mut uhi, mut vlo, mut vhi) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    let (mut alo, mut ahi) = (f64::MAX, f64::MIN);
    for p in &points {
        let q = rot * p;
        let (pu, pv) = (q.coords.dot(&frame.u), q.coords.dot(&frame.v));
        ulo = ulo.min(pu);
        uhi = uhi.max(pu);
        vlo = vlo.min(pv);
        vhi = vhi.max(pv);
        let a = (align * p).coords.dot(&n);
        alo = alo.min(a);
        ahi = ahi.max(a);
    }
    let (cu, cv) = (0.5 * (ulo + uhi), 0.5 * (vlo + vhi));
    let a_mid = 0.5 * (alo + ahi);
    let lateral = frame.center.coords + (off[0] - cu) * frame.u + (off[1] - cv) * frame.v;
    Some(HoleCrossing {
        pose: Isometry3::from_parts(Translation3::from(lateral - a_mid * n), rot),
        normal: n,
    })
}
