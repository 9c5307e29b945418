//! Rigid poses (6 degrees of freedom) and their plain-data forms.
//!
//! Inside the model a pose is an [`Isometry3`]. On the wire and in files it is a [`Pose`]:
//! a position in metres and a unit quaternion `[x, y, z, w]`. Scene files write poses as
//! [`PoseSpec`]: a position and optional roll/pitch/yaw angles in degrees, easier for people.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// A rigid pose as plain data: position (m) and unit quaternion `[x, y, z, w]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position of the frame origin, metres.
    pub position: [f64; 3],
    /// Orientation as a unit quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    /// The identity pose at the origin.
    pub const IDENTITY: Pose = Pose {
        position: [0.0; 3],
        orientation: [0.0, 0.0, 0.0, 1.0],
    };

    /// A pure translation.
    pub fn from_position(p: [f64; 3]) -> Self {
        Pose {
            position: p,
            orientation: [0.0, 0.0, 0.0, 1.0],
        }
    }

    /// Converts to an isometry, normalising the quaternion. `None` if any value is not
    /// finite or the quaternion has (near) zero norm.
    pub fn to_isometry(&self) -> Option<Isometry3<f64>> {
        if !self.is_finite() {
            return None;
        }
        let [x, y, z, w] = self.orientation;
        let q = Quaternion::new(w, x, y, z);
        if q.norm() < 1e-9 {
            return None;
        }
        Some(Isometry3::from_parts(
            Translation3::new(self.position[0], self.position[1], self.position[2]),
            UnitQuaternion::from_quaternion(q),
        ))
    }

    /// Converts from an isometry.
    pub fn from_isometry(iso: &Isometry3<f64>) -> Self {
        let t = iso.translation.vector;
        let q = iso.rotation.quaternion();
        Pose {
            position: [t.x, t.y, t.z],
            orientation: [q.i, q.j, q.k, q.w],
        }
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.position
            .iter()
            .chain(self.orientation.iter())
            .all(|v| v.is_finite())
    }
}

/// A pose as written in scene files.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// Position, metres.
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub position: [f64; 3],
    /// Roll, pitch, yaw in degrees (rotations about x, y, z, applied in that order).
    #[serde(default, deserialize_with = "crate::fixed_array::exact")]
    pub rotation_deg: [f64; 3],
}

impl PoseSpec {
    /// The isometry this spec denotes.
    pub fn to_isometry(&self) -> Isometry3<f64> {
        let [r, p, y] = self.rotation_deg;
        Isometry3::from_parts(
            Translation3::from(Vector3::from(self.position)),
            UnitQuaternion::from_euler_angles(r.to_radians(), p.to_radians(), y.to_radians()),
        )
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.position
            .iter()
            .chain(self.rotation_deg.iter())
            .all(|v| v.is_finite())
    }
}

/// Interpolates two poses: linear in position, spherical-linear in orientation.
pub fn interpolate(a: &Isometry3<f64>, b: &Isometry3<f64>, t: f64) -> Isometry3<f64> {
    let p = a.translation.vector.lerp(&b.translation.vector, t);
    let r = a
        .rotation
        .try_slerp(&b.rotation, t, 1e-9)
        .unwrap_or(if t < 0.5 { a.rotation } else { b.rotation });
    Isometry3::from_parts(Translation3::from(p), r)
}

/// Euclidean distance between two points, m (the one formula every layer uses).
pub fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_rejects_non_finite() {
        let spec = PoseSpec {
            position: [1.0, 2.0, 3.0],
            rotation_deg: [10.0, 20.0, 30.0],
        };
        let iso = spec.to_isometry();
        let pose = Pose::from_isometry(&iso);
        let back = pose.to_isometry().expect("finite");
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-12);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-12);
        let mut bad = pose;
        bad.position[1] = f64::NAN;
        assert!(bad.to_isometry().is_none());
        let zero_q = Pose {
            position: [0.0; 3],
            orientation: [0.0; 4],
        };
        assert!(zero_q.to_isometry().is_none());
    }

    #[test]
    fn interpolation_endpoints_and_midpoint() {
        let a = Isometry3::translation(0.0, 0.0, 0.0);
        let b = Isometry3::from_parts(
            Translation3::new(2.0, 0.0, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 1.0),
        );
        let m = interpolate(&a, &b, 0.5);
        assert!((m.translation.vector.x - 1.0).abs() < 1e-12);
        assert!((m.rotation.angle() - 0.5).abs() < 1e-12);
        assert_eq!(interpolate(&a, &b, 0.0).translation, a.translation);
    }
}
