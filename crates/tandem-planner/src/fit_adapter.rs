//! Adapter to the geometric object/hole compatibility (paper Table 3) used by the fit-aware
//! mode of the semantic planner.
//!
//! The real test is to be `tandem_model::fit::compatibility(model, object) ->
//! Vec<(PlaceId, bool)>` (being written in `tandem-model`). Until it lands, this module
//! provides the same signature with a simple geometric stand-in: a place carrying a shape tag
//! (a hole) is passable when the object, at its start orientation turned about its own local
//! `z` axis (the extrusion axis of prisms) by a multiple of 5°, placed at the centre of the
//! place region, touches no fixed obstacle. Places without a shape tag are passable.
//! Swap the body of [`compatibility`] for the model's function once it exists.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use tandem_model::scene::ManipulatedObject;
use tandem_model::{EnvironmentModel, PlaceId};

/// Rotation steps tried about the object's local z axis.
const ROTATION_STEPS: usize = 72;

/// For every place: can `object` pass through it? (Table 3 geometric fit.)
pub fn compatibility(model: &EnvironmentModel, object: &ManipulatedObject) -> Vec<(PlaceId, bool)> {
    model
        .places
        .iter()
        .map(|p| {
            if p.shape.is_none() {
                return (p.id, true);
            }
            let c = Vector3::from(p.region.center());
            let ok = (0..ROTATION_STEPS).any(|k| {
                let spin = UnitQuaternion::from_axis_angle(
                    &Vector3::z_axis(),
                    std::f64::consts::TAU * k as f64 / ROTATION_STEPS as f64,
                );
                let pose = Isometry3::from_parts(Translation3::from(c), object.start.rotation * spin);
                !model.collides_fixed(&object.shape, &pose)
            });
            (p.id, ok)
        })
        .collect()
}

/// The places `object` cannot pass, sorted by id.
pub fn incompatible_places(model: &EnvironmentModel, object: &ManipulatedObject) -> Vec<PlaceId> {
    compatibility(model, object)
        .into_iter()
        .filter(|(_, ok)| !ok)
        .map(|(p, _)| p)
        .collect()
}
