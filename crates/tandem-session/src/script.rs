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
//! model = "second-order" # hand dynamics: "first-order" (default) or "second-order"
//! lag = 0.08            # s: second order: the hand's velocity follows with this lag
//! response = "saturating" # "linear" (default) or "saturating" in the felt force
//! saturation_force = 4.0 # N: where a saturating response bends
//! intent_profile = "minimum-jerk" # own movements: "constant" speed or bell-shaped
//! tremor = 0.001        # m: amplitude of a physiological tremor (0: none)
//! tremor_hz = 10.0      # Hz: its frequency
//! tracker_noise = 0.0003 # m: white noise of the tracked position (0: none)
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
use std::collections::BTreeMap;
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
    /// Hand dynamics ([`HandOrder`]).
    pub model: HandOrder,
    /// Second order: time constant of the hand's velocity following the command, s.
    pub lag: f64,
    /// How the hand's speed grows with the felt force ([`Response`]).
    pub response: Response,
    /// Saturating response: the force where the response bends, N.
    pub saturation_force: f64,
    /// Speed profile of the hand's own movements ([`IntentProfile`]).
    pub intent_profile: IntentProfile,
    /// Amplitude of the hand's tremor (per axis, peak), m; 0 for none.
    pub tremor: f64,
    /// Tremor frequency, Hz (each axis within ±0.5 Hz of it).
    pub tremor_hz: f64,
    /// Standard deviation of the tracker's white position noise per axis, m; 0 for none.
    pub tracker_noise: f64,
}

/// Hand dynamics of the simulated operator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HandOrder {
    /// The hand's velocity is the command (today's model).
    #[default]
    FirstOrder,
    /// The hand has mass and impedance: its velocity follows the command through a first-order
    /// lag of time constant `lag` (a second-order system in position).
    SecondOrder,
}

/// How the hand's speed answers the felt force's magnitude.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Response {
    /// Proportional to the force (full speed at the force limit).
    #[default]
    Linear,
    /// `tanh(|f| / saturation_force) / tanh(F / saturation_force)` of full speed: steep for
    /// small forces, flat near the limit `F`.
    Saturating,
}

/// Speed profile of the hand's own movements toward an intent's target.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum IntentProfile {
    /// Constant speed `speed` until the target is reached.
    #[default]
    Constant,
    /// Minimum-jerk: a bell-shaped speed `speed · 16 s²(1 − s)²` over the movement's
    /// duration `T = 1.875 · D / speed` (`D` the distance to the target when it starts, `s`
    /// the fraction of `T` elapsed); the intent ends at `T`.
    MinimumJerk,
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
            model: HandOrder::FirstOrder,
            lag: 0.0,
            response: Response::Linear,
            saturation_force: 5.0,
            intent_profile: IntentProfile::Constant,
            tremor: 0.0,
            tremor_hz: 10.0,
            tracker_noise: 0.0,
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

/// Where each value of a script is written (the spans of its `[operator]` keys and of each
/// `[[intent]]`'s keys), so that a value error points at the value itself.
#[derive(Default, Deserialize)]
struct ValueSpans {
    #[serde(default)]
    operator: BTreeMap<String, toml::Spanned<toml::Value>>,
    #[serde(default)]
    intent: Vec<BTreeMap<String, toml::Spanned<toml::Value>>>,
}

/// Documented ranges of the hand model (what a person's hand can do, with room to spare).
pub mod limits {
    /// Largest hand speed, m/s.
    pub const MAX_SPEED: f64 = 10.0;
    /// Largest velocity noise, m/s.
    pub const MAX_NOISE: f64 = 10.0;
    /// Largest reaction delay, s.
    pub const MAX_REACTION_DELAY: f64 = 2.0;
    /// Largest rotation gain, rad/s per N·m.
    pub const MAX_TURN_GAIN: f64 = 100.0;
    /// Largest second-order lag, s.
    pub const MAX_LAG: f64 = 2.0;
    /// Largest saturation force, N.
    pub const MAX_SATURATION_FORCE: f64 = 1000.0;
    /// Largest tremor amplitude and tracker noise, m.
    pub const MAX_TREMOR: f64 = 0.05;
    /// Tremor frequencies, Hz.
    pub const TREMOR_HZ: (f64, f64) = (1.0, 30.0);
    /// Latest intent time, s (a day).
    pub const MAX_TIME: f64 = 86_400.0;
    /// Most scripted intents.
    pub const MAX_INTENTS: usize = 10_000;
}

/// `Ok` if `v` is finite and in `[lo, hi]`.
fn in_range(name: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), String> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(format!(
            "{name} must be in [{lo}, {hi}]{unit}, got {}",
            tandem_model::ErrNum(v)
        ))
    }
}

impl OperatorParams {
    /// Checks every parameter against its documented range ([`limits`]); the error names
    /// the key.
    fn check(&self) -> Result<(), (&'static str, String)> {
        use limits::*;
        let p = self;
        let checks: [(&'static str, f64, f64, f64, &str); 10] = [
            ("compliance", p.compliance, 0.0, 1.0, ""),
            (
                "reaction_delay",
                p.reaction_delay,
                0.0,
                MAX_REACTION_DELAY,
                " s",
            ),
            ("speed", p.speed, 0.0, MAX_SPEED, " m/s"),
            ("noise", p.noise, 0.0, MAX_NOISE, " m/s"),
            (
                "turn_gain",
                p.turn_gain,
                0.0,
                MAX_TURN_GAIN,
                " rad/s per N·m",
            ),
            ("lag", p.lag, 0.0, MAX_LAG, " s"),
            (
                "saturation_force",
                p.saturation_force,
                0.01,
                MAX_SATURATION_FORCE,
                " N",
            ),
            ("tremor", p.tremor, 0.0, MAX_TREMOR, " m"),
            ("tremor_hz", p.tremor_hz, TREMOR_HZ.0, TREMOR_HZ.1, " Hz"),
            ("tracker_noise", p.tracker_noise, 0.0, MAX_TREMOR, " m"),
        ];
        for (key, v, lo, hi, unit) in checks {
            in_range(&format!("operator.{key}"), v, lo, hi, unit).map_err(|m| (key, m))?;
        }
        if p.speed <= 0.0 {
            return Err((
                "speed",
                format!(
                    "operator.speed must be positive, got {}",
                    tandem_model::ErrNum(p.speed)
                ),
            ));
        }
        Ok(())
    }
}

impl IntentSpec {
    /// Checks the intent (`n` is its 1-based index); the error names the key.
    fn check(&self, n: usize) -> Result<(), (&'static str, String)> {
        use limits::MAX_TIME;
        if self.from_time.is_none() && self.in_step.is_none() {
            return Err(("", format!("intent {n}: needs `from_time` or `in_step`")));
        }
        if self.head_for_border.is_some() == self.head_for_place.is_some() {
            return Err((
                "",
                format!("intent {n}: needs exactly one of `head_for_border`, `head_for_place`"),
            ));
        }
        for (key, t) in [
            ("from_time", self.from_time),
            ("until_time", self.until_time),
        ] {
            if let Some(t) = t {
                in_range(&format!("intent {n}: {key}"), t, 0.0, MAX_TIME, " s")
                    .map_err(|m| (key, m))?;
            }
        }
        if let (Some(a), Some(b)) = (self.from_time, self.until_time)
            && b < a
        {
            return Err((
                "until_time",
                format!("intent {n}: until_time {b} is before from_time {a}"),
            ));
        }
        if self.in_step == Some(0) {
            return Err(("in_step", format!("intent {n}: in_step is 1-based, got 0")));
        }
        Ok(())
    }
}

impl OperatorScript {
    /// Parses and validates a script: every value finite and within its documented range
    /// ([`limits`]), errors at the line and column of the value at fault.
    pub fn parse(file: &str, text: &str) -> Result<Self, ScriptError> {
        let error = |span: Option<Range<usize>>, message: String| {
            let (line, column) = loc(text, span);
            ScriptError {
                file: file.to_string(),
                line,
                column,
                message,
            }
        };
        let s: OperatorScript =
            toml::from_str(text).map_err(|e| error(e.span(), e.message().trim().to_string()))?;
        let spans: ValueSpans = toml::from_str(text).unwrap_or_default();
        let at = |table: Option<&BTreeMap<String, toml::Spanned<toml::Value>>>, key: &str| {
            let t = table?;
            if key.is_empty() {
                // The intent as a whole: its first value.
                return t.values().map(|v| v.span()).min_by_key(|r| r.start);
            }
            t.get(key).map(|v| v.span())
        };
        s.operator
            .check()
            .map_err(|(key, m)| error(at(Some(&spans.operator), key), m))?;
        if s.intent.len() > limits::MAX_INTENTS {
            return Err(error(
                None,
                format!(
                    "{} intents (at most {})",
                    s.intent.len(),
                    limits::MAX_INTENTS
                ),
            ));
        }
        for (i, it) in s.intent.iter().enumerate() {
            it.check(i + 1)
                .map_err(|(key, m)| error(at(spans.intent.get(i), key), m))?;
        }
        Ok(s)
    }
}
