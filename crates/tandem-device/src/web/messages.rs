//! The JSON control messages of the station's WebSocket (text frames), typed: what the
//! server tells the page ([`ServerMsg`]) and what the page tells the server ([`PageMsg`]).
//! The wire format is `docs/operator-station.md`; binary frames are the UDP packets.

use serde::{Deserialize, Serialize};

/// How the page applies the guidance to the object when the participant has no haptic arm.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Coupling {
    /// The object moves by the guidance as a hand following it would (velocity += gain ·
    /// force): shared control without force feedback.
    #[default]
    PseudoHaptic,
    /// The guidance is only shown (and felt through rumble or controller pulses).
    None,
}

impl Coupling {
    /// The name written to the recording (`coupling` label).
    pub fn name(self) -> &'static str {
        match self {
            Coupling::PseudoHaptic => "pseudo-haptic",
            Coupling::None => "none",
        }
    }
}

/// Default pseudo-haptic gain, (m/s)/N: the default 10 N force limit moves the object at
/// 0.25 m/s, a calm hand speed.
pub const DEFAULT_COUPLING_GAIN: f64 = 0.025;
/// Default rotational pseudo-haptic gain, (rad/s)/(N·m): the default 0.5 N·m torque limit
/// turns the object at 1 rad/s.
pub const DEFAULT_COUPLING_GAIN_ROT: f64 = 2.0;
/// Default pose rate of the page, Hz (a headset's display rate).
pub const DEFAULT_INPUT_RATE_HZ: f64 = 90.0;

/// One trial as the page is told it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrialInfo {
    /// Study id (studies only).
    pub study: Option<String>,
    /// Participant id (studies only).
    pub participant: Option<String>,
    /// Trial index, 1-based.
    pub index: u32,
    /// Trials in the sequence (1 for `tandem run`).
    pub total: u32,
    /// Condition name (studies only).
    pub condition: Option<String>,
    /// A practice trial.
    pub practice: bool,
    /// Instructions to show (may be empty).
    pub instructions: String,
    /// How the guidance moves the object.
    pub coupling: Coupling,
    /// Pseudo-haptic gain, (m/s)/N.
    pub coupling_gain: f64,
    /// Rotational pseudo-haptic gain, (rad/s)/(N·m).
    pub coupling_gain_rot: f64,
    /// Poses per second the page sends.
    pub input_rate_hz: f64,
    /// Time limit, s.
    pub duration_s: f64,
    /// Device force limit, N.
    pub force_limit_n: f64,
    /// Device torque limit, N·m.
    pub torque_limit_nm: f64,
    /// Places and plan shown by default.
    pub overlay: bool,
    /// The scene to draw.
    pub scene: super::scene_view::SceneView,
}

/// A message of the server to the page.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ServerMsg<'a> {
    /// The page is the station's operator page.
    Welcome {
        /// Protocol version.
        protocol: u32,
    },
    /// Another page already drives the station; the socket closes after this.
    Refused {
        /// Text to show.
        reason: &'a str,
    },
    /// A trial is ready to start.
    Trial {
        /// The trial.
        trial: &'a TrialInfo,
    },
    /// The running trial's state (about 15 Hz).
    State(&'a StateMsg),
    /// The trial ended.
    Ended {
        /// Why (`goal`, `duration`, `device-silent`, …).
        reason: &'a str,
        /// Goal reached.
        goal_reached: bool,
        /// Ticks recorded.
        ticks: u64,
        /// Session time at the end, s.
        duration_s: f64,
        /// Another trial follows.
        more: bool,
    },
    /// The session or the study is over.
    Done {
        /// Text to show.
        message: &'a str,
    },
}

/// A moving obstacle's pose.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MovingPose {
    /// Obstacle name.
    pub name: String,
    /// Position, m.
    pub position: [f64; 3],
    /// Quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
}

/// The `state` message.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StateMsg {
    /// Session time, s.
    pub t: f64,
    /// Authority weight.
    pub alpha: f64,
    /// `following` or `exploring`.
    pub mode: &'static str,
    /// Place the object is in.
    pub place: Option<String>,
    /// Goal reached.
    pub goal_reached: bool,
    /// Moving obstacles at `t`.
    pub moving: Vec<MovingPose>,
    /// Milestone positions of a new plan (only in the first state after it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plan: Option<Vec<[f64; 3]>>,
}

/// A message of the page to the server.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum PageMsg {
    /// The page introduces itself.
    Hello {
        /// Its browser.
        #[serde(default)]
        user_agent: String,
        /// WebXR immersive-vr available.
        #[serde(default)]
        xr: bool,
    },
    /// The participant pressed Ready for trial `trial`.
    Ready {
        /// The trial index it answers.
        trial: u32,
    },
    /// Round trips measured since the last report, ms.
    Rtt {
        /// The samples (at most [`MAX_RTT_SAMPLES`] are kept).
        samples_ms: Vec<f64>,
    },
    /// The input in use changed.
    Input {
        /// `keyboard`, `mouse`, `gamepad` or `xr`.
        source: String,
    },
}

/// Most round-trip samples one report may carry.
pub const MAX_RTT_SAMPLES: usize = 500;

impl ServerMsg<'_> {
    /// The message as JSON text.
    pub fn to_json(&self) -> String {
        // Plain data of strings, numbers and finite floats: serialising cannot fail.
        serde_json::to_string(self)
            .unwrap_or_else(|e| format!("{{\"type\":\"error\",\"reason\":\"{e}\"}}"))
    }
}
