//! Configuration of a session: every parameter of the planner stack, as data. Every key,
//! with its unit, range and default: `docs/config.md`.

use serde::{Deserialize, Serialize};
use tandem_control::AuthorityConfig;
use tandem_control::ControlError;
use tandem_control::IntentConfig;
use tandem_control::TrajectoryConfig;
use tandem_planner::work::MAX_ITEM_UNITS;
use tandem_planner::{PlannerConfig, PlannerError};

/// Why a session configuration is refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// A value of the session itself is out of range.
    #[error("{field} must be {expected}, got {}", tandem_model::ErrNum(*.value))]
    Value {
        /// Field name.
        field: &'static str,
        /// The accepted range, in words.
        expected: &'static str,
        /// The value given.
        value: f64,
    },
    /// The planner's part.
    #[error("planner: {0}")]
    Planner(#[source] PlannerError),
    /// The authority controller's part (its message names the `authority.` key).
    #[error("{0}")]
    Authority(#[source] ControlError),
    /// The intent predictor's part (its message names the `intent.` key).
    #[error("{0}")]
    Intent(#[source] ControlError),
    /// The trajectory buffers' part (its message names the `trajectory.` key).
    #[error("{0}")]
    Trajectory(#[source] ControlError),
    /// An override is not TOML, or not of the configuration's shape.
    #[error("{0}")]
    Override(#[from] toml::de::Error),
    /// The configuration does not serialise to TOML (to apply an override on it).
    #[error("{0}")]
    Serialize(#[from] toml::ser::Error),
    /// An override is not of the configuration's shape (unknown key, wrong type, an array
    /// of tables for a table).
    #[error("{0}")]
    Shape(String),
    /// An error located in an override file (`file:line:column`, or the file alone).
    #[error("{location}: {error}")]
    At {
        /// Where.
        location: String,
        /// What.
        error: Box<ConfigError>,
    },
}

impl ConfigError {
    /// The error without its location in an override file (for callers that locate it
    /// themselves).
    pub fn unlocated(&self) -> &ConfigError {
        match self {
            ConfigError::At { error, .. } => error.unlocated(),
            e => e,
        }
    }
}

fn check(
    ok: bool,
    field: &'static str,
    expected: &'static str,
    value: f64,
) -> Result<(), ConfigError> {
    if ok {
        Ok(())
    } else {
        Err(ConfigError::Value {
            field,
            expected,
            value,
        })
    }
}

/// Default [`SessionConfig::plan_work_per_tick`]: large enough for every plan of the paper
/// scenes to be made in the tick that asks for it, small enough for the slowest slice on the
/// benchmarked floors to stay well under a millisecond (figures: `docs/config.md`).
pub const PLAN_WORK_PER_TICK: u64 = 200;

/// Largest [`SessionConfig::plan_work_per_tick`].
pub const MAX_PLAN_WORK_PER_TICK: u64 = 1_000_000_000;

// The range written in the error message of `plan_work_per_tick`.
const _: () = assert!(MAX_ITEM_UNITS == 8 && MAX_PLAN_WORK_PER_TICK == 1_000_000_000);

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
    /// Planning work one tick may do, in work units (one unit: one collision query of the
    /// fine planning; see `tandem_planner::work`). A plan that needs more goes on in the next
    /// ticks, the guidance following the previous plan meanwhile: a count, not a time, so
    /// that a replay is the same on any machine.
    pub plan_work_per_tick: u64,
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
            plan_work_per_tick: PLAN_WORK_PER_TICK,
        }
    }
}

impl SessionConfig {
    /// Checks every part, naming the offending value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let r = self.rate_hz;
        check(
            r.is_finite() && (1.0..=100_000.0).contains(&r),
            "rate_hz",
            "in [1, 100000]",
            r,
        )?;
        let j = self.max_time_jump_s;
        check(j.is_finite() && j > 0.0, "max_time_jump_s", "positive", j)?;
        let c = self.replan_cooldown_s;
        check(c.is_finite() && c >= 0.0, "replan_cooldown_s", ">= 0", c)?;
        let w = self.plan_work_per_tick;
        check(
            (MAX_ITEM_UNITS..=MAX_PLAN_WORK_PER_TICK).contains(&w),
            "plan_work_per_tick",
            "in [8, 1000000000]",
            w as f64,
        )?;
        self.planner.validate().map_err(ConfigError::Planner)?;
        self.authority.validate().map_err(ConfigError::Authority)?;
        self.intent.validate().map_err(ConfigError::Intent)?;
        self.trajectory
            .validate()
            .map_err(ConfigError::Trajectory)?;
        Ok(())
    }

    /// Applies an override (any subset of the fields, same shape) on top of `self`, validated;
    /// errors name the override's file, line and column.
    pub fn with_override(
        &self,
        over: &crate::config_override::ConfigOverride,
    ) -> Result<SessionConfig, ConfigError> {
        over.apply(self)
    }
}

/// `over`'s values on top of `base`'s, table by table.
pub(crate) fn merge(base: toml::Value, over: toml::Value) -> toml::Value {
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
