//! Configuration of a session: every parameter of the planner stack, as data.

use serde::{Deserialize, Serialize};
use tandem_control::authority_controller::AuthorityConfig;
use tandem_control::intent_predictor::IntentConfig;
use tandem_control::trajectory::TrajectoryConfig;
use tandem_planner::PlannerConfig;

/// Everything a session stack is configured with. Recorded in `/session/info`; a replay can
/// override any part of it with a TOML file of the same shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SessionConfig {
    /// Tick rate, Hz (1 kHz = the haptic loop).
    pub rate_hz: f64,
    /// Planner parameters (cost model, RRT, thresholds, gains, device limits).
    pub planner: PlannerConfig,
    /// Authority controller (H-mode).
    pub authority: AuthorityConfig,
    /// Intent predictor.
    pub intent: IntentConfig,
    /// Trajectory buffers.
    pub trajectory: TrajectoryConfig,
    /// Send guidance to the device (off: the torsor is computed and recorded but zero is sent).
    pub guidance: bool,
    /// Re-plan on predicted intent.
    pub intent_replanning: bool,
    /// Re-plan when the user leaves the planned places.
    pub leave_replanning: bool,
    /// Largest accepted forward time step between two inputs, seconds; larger jumps are
    /// rejected (the input is held).
    pub max_time_jump_s: f64,
    /// Minimum session time between two re-plans, seconds.
    pub replan_cooldown_s: f64,
}

impl Default for SessionConfig {
    fn default() -> Self {
        SessionConfig {
            rate_hz: 1000.0,
            planner: PlannerConfig::default(),
            authority: AuthorityConfig::default(),
            intent: IntentConfig::default(),
            trajectory: TrajectoryConfig::default(),
            guidance: true,
            intent_replanning: true,
            leave_replanning: true,
            max_time_jump_s: 0.25,
            replan_cooldown_s: 0.25,
        }
    }
}

impl SessionConfig {
    /// Checks every part, naming the offending value.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= 100_000.0) {
            return Err(format!(
                "rate_hz must be in (0, 100000], got {}",
                self.rate_hz
            ));
        }
        if !(self.max_time_jump_s.is_finite() && self.max_time_jump_s > 0.0) {
            return Err(format!(
                "max_time_jump_s must be positive, got {}",
                self.max_time_jump_s
            ));
        }
        if !(self.replan_cooldown_s.is_finite() && self.replan_cooldown_s >= 0.0) {
            return Err(format!(
                "replan_cooldown_s must be >= 0, got {}",
                self.replan_cooldown_s
            ));
        }
        self.planner
            .validate()
            .map_err(|e| format!("planner: {e}"))?;
        self.authority
            .validate()
            .map_err(|e| format!("authority: {e}"))?;
        self.intent.validate().map_err(|e| format!("intent: {e}"))?;
        self.trajectory
            .validate()
            .map_err(|e| format!("trajectory: {e}"))?;
        Ok(())
    }

    /// Applies a TOML override (any subset of the fields, same shape) on top of `self`.
    pub fn with_override(&self, toml_text: &str) -> Result<SessionConfig, String> {
        let base = toml::Value::try_from(self).map_err(|e| e.to_string())?;
        let over: toml::Value = toml::from_str(toml_text).map_err(|e| e.to_string())?;
        let merged = merge(base, over);
        let cfg: SessionConfig = merged
            .try_into()
            .map_err(|e: toml::de::Error| e.to_string())?;
        cfg.validate()?;
        Ok(cfg)
    }
}

fn merge(base: toml::Value, over: toml::Value) -> toml::Value {
    match (base, over) {
        (toml::Value::Table(mut b), toml::Value::Table(o)) => {
            for (k, v) in o {
                let merged = match b.remove(&k) {
                    Some(bv) => merge(bv, v),
                    None => v,
                };
                b.insert(k, merged);
            }
            toml::Value::Table(b)
        }
        (_, o) => o,
    }
}
