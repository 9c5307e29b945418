//! The *Local planner* (§3.2.2, §3.3): the guidance *Torsor* toward the next milestone.
//!
//! The torsor is linear in the configuration error (the paper's "linear interpolation"):
//! `F = k_p · (p* − p) − d_p · v` and `τ = k_r · r − d_r · ω`, where `r` is the rotation vector
//! (axis · angle, world frame) of `R* · Rᵀ`, the rotation still to be done. Each part is then
//! saturated to the device limit by a norm clamp (direction kept). Everything is on the stack:
//! [`LocalPlanner::torsor`] allocates nothing and runs in the 1 kHz haptic tick.

use crate::config::{Gains, PlannerConfig};
use nalgebra::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};

/// A guidance wrench: force (N) and torque (N·m), world frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Torsor {
    /// Force, N.
    pub force: [f64; 3],
    /// Torque, N·m.
    pub torque: [f64; 3],
}

impl Torsor {
    /// Norm of the force, N.
    pub fn force_norm(&self) -> f64 {
        Vector3::from(self.force).norm()
    }

    /// Norm of the torque, N·m.
    pub fn torque_norm(&self) -> f64 {
        Vector3::from(self.torque).norm()
    }
}

/// Velocity of the manipulated object (for damping), world frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Velocity {
    /// Linear velocity, m/s.
    pub linear: [f64; 3],
    /// Angular velocity, rad/s.
    pub angular: [f64; 3],
}

/// The local planner: gains and device limits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LocalPlanner {
    /// Gains.
    pub gains: Gains,
    /// Force norm limit, N.
    pub force_limit: f64,
    /// Torque norm limit, N·m.
    pub torque_limit: f64,
}

#[inline]
fn clamp_norm(v: Vector3<f64>, limit: f64) -> Vector3<f64> {
    let n = v.norm();
    if n > limit && n > 0.0 {
        v * (limit / n)
    } else {
        v
    }
}

impl LocalPlanner {
    /// From the planner configuration.
    pub fn from_config(cfg: &PlannerConfig) -> Self {
        Self {
            gains: cfg.gains,
            force_limit: cfg.force_limit,
            torque_limit: cfg.torque_limit,
        }
    }

    /// The guidance torsor pulling `current` toward `target`, damped by `velocity` if given.
    #[inline]
    pub fn torsor(
        &self,
        current: &Isometry3<f64>,
        target: &Isometry3<f64>,
        velocity: Option<&Velocity>,
    ) -> Torsor {
        let g = &self.gains;
        let e_p = target.translation.vector - current.translation.vector;
        let e_r = (target.rotation * current.rotation.inverse()).scaled_axis();
        let mut f = e_p * g.k_p;
        let mut t = e_r * g.k_r;
        if let Some(v) = velocity {
            f -= Vector3::from(v.linear) * g.d_p;
            t -= Vector3::from(v.angular) * g.d_r;
        }
        let f = clamp_norm(f, self.force_limit);
        let t = clamp_norm(t, self.torque_limit);
        Torsor {
            force: [f.x, f.y, f.z],
            torque: [t.x, t.y, t.z],
        }
    }
}
