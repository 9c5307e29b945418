//! What goes into and comes out of one tick of the session stack. These types are also the
//! messages of the recording topics (JSON with a JSON Schema per channel): the field names are
//! a contract other tools rely on. Every message carries its `tick` and session `time`.
//! Inputs keep non-finite values losslessly ([`crate::lossless`]).
//!
//! Ids are typed ([`PlaceId`], [`BorderId`], [`ObstacleId`]) and enums stay enums
//! ([`Strategy`], [`MilestoneKind`]); on the wire they are the plain integers and strings they
//! always were (`serde(transparent)`, `rename_all`, and a JSON Schema written for the wire
//! type). Which message goes on which topic is [`crate::channel`].

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
pub(crate) use tandem_model::{BorderId, ObstacleId, PlaceId};
use tandem_planner::{MilestoneKind, Strategy};

/// A device pose as plain data: position (m) and quaternion `[x, y, z, w]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PoseMsg {
    /// Position, metres.
    #[serde(with = "crate::lossless::array3")]
    #[schemars(with = "[crate::lossless::JsonF64; 3]")]
    pub position: [f64; 3],
    /// Orientation quaternion `[x, y, z, w]`.
    #[serde(with = "crate::lossless::array4")]
    #[schemars(with = "[crate::lossless::JsonF64; 4]")]
    pub orientation: [f64; 4],
}

impl From<tandem_model::Pose> for PoseMsg {
    fn from(p: tandem_model::Pose) -> Self {
        PoseMsg {
            position: p.position,
            orientation: p.orientation,
        }
    }
}

impl From<PoseMsg> for tandem_model::Pose {
    fn from(p: PoseMsg) -> Self {
        tandem_model::Pose {
            position: p.position,
            orientation: p.orientation,
        }
    }
}

/// One input of the stack (`/device/pose`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TickInput {
    /// Tick index (0, 1, 2… as fed).
    pub tick: u64,
    /// Session time, seconds (from the device or the simulator, never from a clock).
    #[serde(with = "crate::lossless::scalar")]
    #[schemars(with = "crate::lossless::JsonF64")]
    pub time: f64,
    /// Pose of the manipulated object as held by the device.
    pub pose: PoseMsg,
    /// Linear and angular velocity `[vx, vy, vz, wx, wy, wz]` if the device measures it.
    #[serde(default, with = "crate::lossless::opt_array6")]
    #[schemars(with = "Option<[crate::lossless::JsonF64; 6]>")]
    pub velocity: Option<[f64; 6]>,
    /// Force the user applies, N, if the device measures it.
    #[serde(default, with = "crate::lossless::opt_array3")]
    #[schemars(with = "Option<[crate::lossless::JsonF64; 3]>")]
    pub user_force: Option<[f64; 3]>,
    /// Button bit mask.
    #[serde(default)]
    pub buttons: u32,
}

/// `/guidance/torsor`: the guidance sent to the device.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct GuidanceMsg {
    /// Tick.
    pub tick: u64,
    /// Session time, s.
    pub time: f64,
    /// Force applied, N (= α · raw force).
    pub force: [f64; 3],
    /// Torque applied, N·m (= α · raw torque).
    pub torque: [f64; 3],
    /// Force from the local planner before authority scaling, N.
    pub raw_force: [f64; 3],
    /// Torque before authority scaling, N·m.
    pub raw_torque: [f64; 3],
    /// Index of the milestone guided to (in the current plan), if any.
    pub milestone: Option<u32>,
}

/// Who leads, as estimated by the authority controller.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// The user follows the guidance.
    #[default]
    Following,
    /// The user explores elsewhere.
    Exploring,
}

/// `/authority/weight`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct AuthorityMsg {
    /// Tick.
    pub tick: u64,
    /// Session time, s.
    pub time: f64,
    /// Authority weight α ∈ [α_min, 1].
    pub alpha: f64,
    /// Filtered disagreement ∈ [0, 1].
    pub disagreement: f64,
    /// Hysteresis mode.
    pub mode: Mode,
}

/// One candidate border of the intent estimate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct IntentCandidate {
    /// Border id.
    #[schemars(with = "u32")]
    pub border: BorderId,
    /// Probability.
    pub probability: f64,
}

/// Most candidates an estimate carries (borders of one place).
pub const MAX_CANDIDATES: usize = 16;

/// `/intent/estimate`.
#[derive(Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct IntentMsg {
    /// Tick.
    pub tick: u64,
    /// Session time, s.
    pub time: f64,
    /// Place the candidates belong to.
    #[schemars(with = "Option<u32>")]
    pub place: Option<PlaceId>,
    /// The border the current plan leaves that place by.
    #[schemars(with = "Option<u32>")]
    pub planned: Option<BorderId>,
    /// Candidates sorted by border id (capacity reserved once; no allocation per tick).
    pub candidates: Vec<IntentCandidate>,
    /// The most likely border.
    #[schemars(with = "Option<u32>")]
    pub most_likely: Option<BorderId>,
}

/// `/scene/obstacles`: poses of the moving obstacles at this tick.
#[derive(Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ObstaclesMsg {
    /// Tick.
    pub tick: u64,
    /// Session time, s.
    pub time: f64,
    /// One entry per moving obstacle, in obstacle id order.
    pub obstacles: Vec<ObstaclePose>,
}

// `Clone` by hand for the two messages the stack copies every tick (what a rejected input
// repeats): the derived `clone_from` would replace the vectors, allocating each tick; these
// reuse their capacity (tests/tick_alloc.rs).
impl Clone for IntentMsg {
    fn clone(&self) -> Self {
        IntentMsg {
            tick: self.tick,
            time: self.time,
            place: self.place,
            planned: self.planned,
            candidates: self.candidates.clone(),
            most_likely: self.most_likely,
        }
    }

    fn clone_from(&mut self, from: &Self) {
        self.tick = from.tick;
        self.time = from.time;
        self.place = from.place;
        self.planned = from.planned;
        self.candidates.clone_from(&from.candidates);
        self.most_likely = from.most_likely;
    }
}

impl Clone for ObstaclesMsg {
    fn clone(&self) -> Self {
        ObstaclesMsg {
            tick: self.tick,
            time: self.time,
            obstacles: self.obstacles.clone(),
        }
    }

    fn clone_from(&mut self, from: &Self) {
        self.tick = from.tick;
        self.time = from.time;
        self.obstacles.clone_from(&from.obstacles);
    }
}

/// Pose of one moving obstacle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ObstaclePose {
    /// Obstacle id.
    #[schemars(with = "u32")]
    pub id: ObstacleId,
    /// Pose.
    pub pose: PoseMsg,
}

/// Why a plan was made.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum PlanReason {
    /// The first plan of the session.
    Initial,
    /// The intent predictor saw the user heading for another border.
    Intent {
        /// The border the user heads for.
        #[schemars(with = "u32")]
        border: BorderId,
        /// Its probability when decided.
        probability: f64,
    },
    /// The user left the planned places.
    LeftPlannedPlace {
        /// The place the user is now in.
        #[schemars(with = "u32")]
        place: PlaceId,
    },
}

/// Why an input was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RejectReason {
    /// A NaN or infinite value, or a zero quaternion.
    NonFinite,
    /// The position is outside the workspace.
    OutsideWorkspace,
    /// Time did not increase.
    TimeBackwards,
    /// Time jumped forward by more than the configured maximum.
    TimeJump,
}

/// What happened at a tick (`/monitor/events`, one message per event).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum EventKind {
    /// A geometric milestone was reached.
    MilestoneReached {
        /// Milestone index in the current plan.
        milestone: u32,
        /// Step index.
        step: u32,
    },
    /// The object entered the border ending a step.
    BorderEntered {
        /// Border id.
        #[schemars(with = "u32")]
        border: BorderId,
        /// Step that ended.
        step: u32,
    },
    /// A new step started.
    StepStarted {
        /// Step index.
        step: u32,
        /// Place of the step.
        #[schemars(with = "u32")]
        place: PlaceId,
    },
    /// A new plan was made.
    Replan {
        /// Why.
        reason: PlanReason,
        /// Index of the new plan in the session (0 = initial).
        plan: u32,
    },
    /// Planning failed; the previous guidance is kept.
    PlanFailed {
        /// The planner's message.
        message: String,
    },
    /// The goal was reached.
    GoalReached,
    /// The input was refused; the previous output is held.
    InputRejected {
        /// Why.
        reason: RejectReason,
        /// Rejections so far in the session.
        count: u64,
    },
}

/// `/monitor/events`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct EventMsg {
    /// Tick.
    pub tick: u64,
    /// Session time, s.
    pub time: f64,
    /// The event.
    #[serde(flatten)]
    pub event: EventKind,
}

/// `/plan/topological`: a new topological path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TopologicalPlanMsg {
    /// Tick.
    pub tick: u64,
    /// Session time, s.
    pub time: f64,
    /// Plan index in the session.
    pub plan: u32,
    /// Why it was made.
    pub reason: PlanReason,
    /// Steps: place to cross and border to reach (`None` = the goal).
    pub steps: Vec<TopologicalStepMsg>,
    /// Path cost (eq. 2).
    pub cost: f64,
    /// Sum of distances, m.
    pub distance: f64,
}

/// One topological step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TopologicalStepMsg {
    /// Place id.
    #[schemars(with = "u32")]
    pub place: PlaceId,
    /// Place name.
    pub place_name: String,
    /// Border id to reach.
    #[schemars(with = "Option<u32>")]
    pub border: Option<BorderId>,
    /// Border label.
    pub border_label: Option<String>,
    /// Geometric strategy.
    #[schemars(with = "String")]
    pub strategy: Strategy,
    /// Why that strategy.
    pub reason: String,
}

/// `/plan/geometric`: the fine plan of a new plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct GeometricPlanMsg {
    /// Tick.
    pub tick: u64,
    /// Session time, s.
    pub time: f64,
    /// Plan index in the session.
    pub plan: u32,
    /// Milestones in order.
    pub milestones: Vec<MilestoneMsg>,
    /// Waypoints of each step's geometric path.
    pub step_paths: Vec<Vec<PoseMsg>>,
    /// RRT trees grown (vertex positions and parent→child edges).
    pub trees: Vec<TreeMsg>,
    /// Random configurations drawn for this plan.
    pub random_configurations: u64,
    /// True when the plan is complete and collision-free.
    pub success: bool,
}

/// A milestone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct MilestoneMsg {
    /// Step index.
    pub step: u32,
    /// `geometric`, `border` or `goal`.
    #[schemars(with = "String")]
    pub kind: MilestoneKind,
    /// Pose.
    pub pose: PoseMsg,
    /// Border id for border milestones.
    #[schemars(with = "Option<u32>")]
    pub border: Option<BorderId>,
    /// Relaxed into collision.
    pub colliding: bool,
}

/// An RRT tree.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TreeMsg {
    /// Step it was grown for.
    pub step: Option<u32>,
    /// Vertex positions.
    pub vertices: Vec<[f64; 3]>,
    /// (parent, child) index pairs.
    pub edges: Vec<[u32; 2]>,
}

/// Everything one tick produced. Reused across ticks: [`crate::SessionStack::tick`] clears
/// and refills it, so a steady-state tick allocates nothing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TickOutput {
    /// Tick.
    pub tick: u64,
    /// Session time, s.
    pub time: f64,
    /// False when the input was rejected (the rest is held from the last good tick).
    pub accepted: bool,
    /// Guidance.
    pub guidance: GuidanceMsg,
    /// Authority.
    pub authority: AuthorityMsg,
    /// Intent estimate.
    pub intent: IntentMsg,
    /// Moving obstacles.
    pub obstacles: ObstaclesMsg,
    /// Events of this tick.
    pub events: Vec<EventMsg>,
    /// A new topological plan, on plan ticks.
    pub topological_plan: Option<TopologicalPlanMsg>,
    /// A new geometric plan, on plan ticks.
    pub geometric_plan: Option<GeometricPlanMsg>,
    /// Place the object is in.
    pub place: Option<PlaceId>,
    /// Current step of the plan.
    pub step: u32,
    /// Goal reached (this tick or before).
    pub goal_reached: bool,
}
