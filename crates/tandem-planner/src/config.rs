//! Planner configuration (serde; every field has a default, unknown keys are rejected).

use crate::error::PlannerError;
use serde::{Deserialize, Serialize};
use tandem_model::CostModel;

/// Parameters of the RRT / RRT-Connect geometric planners (also used by [`crate::rrt_only`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RrtConfig {
    /// Extension step (metres of the configuration metric, see `rotation_weight`).
    pub step_size: f64,
    /// Probability of sampling the goal instead of a uniform configuration (RRT only:
    /// RRT-Connect's second tree, grown from the goal, takes the place of a goal bias).
    pub goal_bias: f64,
    /// Cap on random configurations for one RRT run inside a place.
    pub max_samples: u64,
    /// Use RRT-Connect (two trees) instead of a single goal-biased RRT.
    pub connect: bool,
    /// Local paths are certified by conservative advancement; a clearance at or below this
    /// many metres counts as a collision.
    pub clearance_epsilon: f64,
    /// Metres per radian in the configuration distance `|Δp| + w·|Δθ|`.
    pub rotation_weight: f64,
    /// Greedy deterministic shortcutting of the RRT path (fewer intermediate milestones).
    pub shortcut: bool,
    /// Keep the RRT trees in the plan for display.
    pub keep_trees: bool,
}

impl Default for RrtConfig {
    fn default() -> Self {
        Self {
            step_size: 0.25,
            goal_bias: 0.1,
            max_samples: 5_000,
            connect: false,
            clearance_epsilon: 1e-4,
            rotation_weight: 0.1,
            shortcut: true,
            keep_trees: false,
        }
    }
}

/// Gains of the local planner's guidance torsor.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Gains {
    /// Force per metre of position error, N/m.
    pub k_p: f64,
    /// Torque per radian of orientation error, N·m/rad.
    pub k_r: f64,
    /// Linear damping, N·s/m (applied to the given linear velocity).
    pub d_p: f64,
    /// Angular damping, N·m·s/rad (applied to the given angular velocity).
    pub d_r: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Self {
            k_p: 40.0,
            k_r: 2.0,
            d_p: 2.0,
            d_r: 0.1,
        }
    }
}

/// How the RRT-only baseline samples the object's orientation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RrtOnlyOrientation {
    /// Spherical interpolation between the start and goal orientations (a single
    /// orientation when they are equal, as in every paper scene: then an object that must
    /// turn to fit a hole, like the pentagon and the star in the shapes scene, can never pass).
    Between,
    /// Uniform over SO(3): the object's full six degrees of freedom, as the paper's RRT
    /// baseline plans for a rigid body (the default).
    #[default]
    Uniform,
}

/// Everything the planners can be tuned with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// Semantic interpreter cost model (eq. 1–3).
    pub cost_model: CostModel,
    /// Fit-aware mode: places the object geometrically cannot pass (Table 3) are excluded from
    /// the topological graph. Off by default (the paper's behaviour: shape tags only).
    pub fit_aware: bool,
    /// RRT parameters of the fine planning in cluttered places.
    pub rrt: RrtConfig,
    /// Cap on random configurations of the RRT-only baseline (paper: one million).
    pub rrt_only_max_samples: u64,
    /// Orientation sampling of the RRT-only baseline.
    pub rrt_only_orientation: RrtOnlyOrientation,
    /// Random configurations drawn per border milestone before relaxing to the border centre.
    pub milestone_budget: u32,
    /// θ_d: a geometric milestone / the goal is reached within this distance, metres.
    pub theta_d: f64,
    /// A geometric milestone also needs its orientation within this angle, radians.
    pub angular_threshold: f64,
    /// Guidance gains.
    pub gains: Gains,
    /// Device force limit, N (norm clamp).
    pub force_limit: f64,
    /// Device torque limit, N·m (norm clamp).
    pub torque_limit: f64,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            cost_model: CostModel::default(),
            fit_aware: false,
            rrt: RrtConfig::default(),
            rrt_only_max_samples: 1_000_000,
            rrt_only_orientation: RrtOnlyOrientation::Uniform,
            milestone_budget: 200,
            theta_d: 0.05,
            angular_threshold: 0.35,
            gains: Gains::default(),
            force_limit: 10.0,
            torque_limit: 0.5,
        }
    }
}

/// Largest RRT sample cap: about a minute of sampling in the worst scene.
pub const MAX_SAMPLES: u64 = 10_000_000;

/// Largest semantic cost a configuration may give (costs of the paper are 0–10).
pub const MAX_COST: f64 = 1e6;

impl PlannerConfig {
    /// Checks every value is in range.
    pub fn validate(&self) -> Result<(), PlannerError> {
        let bad = |m: String| Err(PlannerError::InvalidConfig(m));
        let r = &self.rrt;
        for (k, v) in [
            ("rrt.step_size", r.step_size),
            ("rrt.clearance_epsilon", r.clearance_epsilon),
            ("theta_d", self.theta_d),
            ("angular_threshold", self.angular_threshold),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("{k} must be positive, got {v}"));
            }
        }
        for (k, v) in [
            ("rrt.rotation_weight", r.rotation_weight),
            ("force_limit", self.force_limit),
            ("torque_limit", self.torque_limit),
            ("gains.k_p", self.gains.k_p),
            ("gains.k_r", self.gains.k_r),
            ("gains.d_p", self.gains.d_p),
            ("gains.d_r", self.gains.d_r),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(format!("{k} must be non-negative, got {v}"));
            }
        }
        if !(0.0..1.0).contains(&r.goal_bias) {
            return bad(format!(
                "rrt.goal_bias must be in [0, 1), got {}",
                r.goal_bias
            ));
        }
        if r.max_samples == 0 || self.rrt_only_max_samples == 0 {
            return bad("sample caps must be positive".into());
        }
        if r.max_samples > MAX_SAMPLES || self.rrt_only_max_samples > MAX_SAMPLES {
            return bad(format!(
                "sample caps must be at most {MAX_SAMPLES} (one plan must end in bounded time), \
                 got {} and {}",
                r.max_samples, self.rrt_only_max_samples
            ));
        }
        self.validate_costs()
    }

    /// Every cost finite, non-negative and at most [`MAX_COST`]: a NaN cost made every path
    /// compare unordered (the coarse search never settled), a negative one a cycle to
    /// exploit.
    fn validate_costs(&self) -> Result<(), PlannerError> {
        let c = &self.cost_model;
        for (k, v) in [
            ("complexity[0] (low)", c.complexity[0]),
            ("complexity[1] (average)", c.complexity[1]),
            ("complexity[2] (high)", c.complexity[2]),
            ("complexity[3] (very high)", c.complexity[3]),
            ("cluttered", c.cluttered),
            ("shape_mismatch", c.shape_mismatch),
        ] {
            if !(v.is_finite() && (0.0..=MAX_COST).contains(&v)) {
                return Err(PlannerError::InvalidConfig(format!(
                    "cost_model.{k} must be a number in [0, {MAX_COST:e}], got {v}"
                )));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid() {
        assert!(PlannerConfig::default().validate().is_ok());
    }

    #[test]
    fn costs_outside_their_range_are_refused_by_name() {
        let setters: [(&str, fn(&mut CostModel, f64)); 3] = [
            ("complexity[2]", |c, v| c.complexity[2] = v),
            ("cluttered", |c, v| c.cluttered = v),
            ("shape_mismatch", |c, v| c.shape_mismatch = v),
        ];
        for (name, set) in setters {
            for v in [f64::NAN, -1.0, -1e308, f64::INFINITY, 1e300] {
                let mut cfg = PlannerConfig::default();
                set(&mut cfg.cost_model, v);
                let e = cfg.validate().expect_err("refused").to_string();
                assert!(e.contains(name), "{name} = {v}: {e}");
            }
            let mut cfg = PlannerConfig::default();
            set(&mut cfg.cost_model, MAX_COST);
            assert!(cfg.validate().is_ok(), "{name} = MAX_COST is allowed");
        }
    }

    #[test]
    fn sample_caps_are_bounded() {
        let mut cfg = PlannerConfig::default();
        cfg.rrt.max_samples = MAX_SAMPLES + 1;
        assert!(cfg.validate().is_err());
        cfg.rrt.max_samples = MAX_SAMPLES;
        cfg.rrt_only_max_samples = u64::MAX;
        assert!(cfg.validate().is_err());
    }
}
