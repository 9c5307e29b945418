//! Operator scripts: what a simulated operator does besides following the guidance.
//!
//! A script is a TOML file under `experiments/scripts/`:
//!
//! ```toml
//! [operator]            # all optional
//! compliance = 0.9      # 0..1: how much of the guidance the hand follows
//! reaction_delay = 0.08 # s: the guidance is felt this late
//! speed = 0.4           # m/s: hand speed at full guidance
//! noise = 0.02          # m/s: standard deviation of the hand's velocity noise
//! seed = 7              # noise seed (the session seed is mixed in)
//!
//! [[intent]]            # "from t = 1.5 s head for border B1-3"
//! from_time = 1.5
//! head_for_border = "B1-3"
//!
//! [[intent]]            # "ignore the guidance in step 3 and head for place P5"
//! in_step = 3
//! ignore_guidance = true
//! head_for_place = "P5"
//! ```
//!
//! An intent starts when its trigger holds (`from_time` reached, or the session's current
//! topological step is `in_step`, 1-based) and lasts until the hand reaches its target
//! (the border region, or the place region), or the session re-plans through that target,
//! or `until_time` passes. While it lasts the hand heads straight for the target centre,
//! blended with the guidance unless `ignore_guidance`.

use serde::{Deserialize, Serialize};
use std::ops::Range;
use thiserror::Error;

/// Hand model parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OperatorParams {
    /// Fraction of the guidance followed, in `[0, 1]`.
    pub compliance: f64,
    /// Seconds between the guidance being sent and the hand reacting to it.
    pub reaction_delay: f64,
    /// Hand speed at full guidance, m/s.
    pub speed: f64,
    /// Standard deviation of the hand velocity noise, m/s.
    pub noise: f64,
    /// Noise seed (mixed with the session seed).
    pub seed: u64,
    /// Rotation gain: rad/s per N·m of guidance torque.
    pub turn_gain: f64,
}

impl Default for OperatorParams {
    fn default() -> Self {
        OperatorParams {
            compliance: 1.0,
            reaction_delay: 0.05,
            speed: 0.5,
            noise: 0.01,
            seed: 0,
            turn_gain: 2.0,
        }
    }
}

/// One scripted intent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntentSpec {
    /// Starts at this session time, seconds.
    #[serde(default)]
    pub from_time: Option<f64>,
    /// Starts when the session's current step (1-based) is this one.
    #[serde(default)]
    pub in_step: Option<u32>,
    /// Ends at this session time at the latest.
    #[serde(default)]
    pub until_time: Option<f64>,
    /// Target: a border label such as `B1-3`.
    #[serde(default)]
    pub head_for_border: Option<String>,
    /// Target: a place name such as `P5`.
    #[serde(default)]
    pub head_for_place: Option<String>,
    /// Ignore the guidance entirely while the intent lasts.
    #[serde(default)]
    pub ignore_guidance: bool,
}

/// A whole operator script.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatorScript {
    /// Hand parameters.
    #[serde(default)]
    pub operator: OperatorParams,
    /// Scripted intents, in order.
    #[serde(default)]
    pub intent: Vec<IntentSpec>,
}

/// A script that could not be read.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{file}:{line}:{column}: {message}")]
pub struct ScriptError {
    /// File name.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// What is wrong.
    pub message: String,
}

fn loc(text: &str, span: Option<Range<usize>>) -> (usize, usize) {
    let off = span.map(|s| s.start).unwrap_or(0).min(text.len());
    let l = tandem_model::Location::from_offset("", text, off);
    (l.line, l.column)
}

impl OperatorScript {
    /// Parses and validates a script.
    pub fn parse(file: &str, text: &str) -> Result<Self, ScriptError> {
        let s: OperatorScript = toml::from_str(text).map_err(|e| {
            let (line, column) = loc(text, e.span());
            ScriptError {
                file: file.to_string(),
                line,
                column,
                message: e.message().trim().to_string(),
            }
        })?;
        let err = |message: String| ScriptError {
            file: file.to_string(),
            line: 1,
            column: 1,
            message,
        };
        let p = &s.operator;
        if !(0.0..=1.0).contains(&p.compliance) {
            return Err(err(format!(
                "operator.compliance must be in [0, 1], got {}",
                p.compliance
            )));
        }
        if !(p.reaction_delay.is_finite() && (0.0..=2.0).contains(&p.reaction_delay)) {
            return Err(err(format!(
                "operator.reaction_delay must be in [0, 2] s, got {}",
                p.reaction_delay
            )));
        }
        if !(p.speed.is_finite() && p.speed > 0.0) {
            return Err(err(format!(
                "operator.speed must be positive, got {}",
                p.speed
            )));
        }
        if !(p.noise.is_finite() && p.noise >= 0.0) {
            return Err(err(format!("operator.noise must be >= 0, got {}", p.noise)));
        }
        for (i, it) in s.intent.iter().enumerate() {
            let n = i + 1;
            if it.from_time.is_none() && it.in_step.is_none() {
                return Err(err(format!("intent {n}: needs `from_time` or `in_step`")));
            }
            if it.head_for_border.is_some() == it.head_for_place.is_some() {
                return Err(err(format!(
                    "intent {n}: needs exactly one of `head_for_border`, `head_for_place`"
                )));
            }
            if let Some(t) = it.from_time
                && !(t.is_finite() && t >= 0.0)
            {
                return Err(err(format!("intent {n}: from_time must be >= 0, got {t}")));
            }
            if it.in_step == Some(0) {
                return Err(err(format!("intent {n}: in_step is 1-based, got 0")));
            }
        }
        Ok(s)
    }
}
