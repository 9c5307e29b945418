//! # tandem-control — control sharing between the user and the planner
//!
//! The control-sharing classes of Cailhol et al. (IJIDeM 2015, §2.2, §3.3, §4.3.2,
//! Table 2), for the geometric and topological layers:
//!
//! * [`Trajectory`], [`StepTrajectory`] — *Trajectory* and *Step trajectory*: the recorded motion, its running
//!   totals, the step's start *S* and path cost *C(ξ_S→Q)*, the instantaneous velocity;
//! * [`AuthorityController`] — *Authority controller*: an H-mode (the paper's [13]) that
//!   turns the user's disagreement with the guidance into the weight α ∈ [α_min, 1] scaling
//!   the guidance torsor (geometric-layer authority sharing);
//! * [`IntentPredictor`] — *Intent predictor*: a probability over the current place's
//!   borders after Dragan & Srinivasa (the paper's [9]), and the decision to re-plan the
//!   topological path through another border (topological-layer authority sharing).
//!
//! Everything here is pure and deterministic: times are session times given by the
//! caller (no clock), there is no IO, no hash map, no thread, and the per-tick updates
//! ([`Trajectory::push`], [`AuthorityController::update`], [`IntentPredictor::update`]) do
//! not allocate — they run inside the 1 kHz haptic tick. Units are SI (m, s, N).

mod authority_controller;
mod error;
mod inline_vec;
mod intent_predictor;
mod trajectory;

pub use authority_controller::{
    AuthorityConfig, AuthorityController, AuthorityMode, AuthorityState,
};
pub use error::{ControlError, Result};
pub use inline_vec::InlineVec;
pub use intent_predictor::{
    BorderProbability, Candidate, IntentConfig, IntentDecision, IntentEstimate, IntentPredictor,
    MAX_CANDIDATES,
};
pub use trajectory::{
    MAX_RING_CAPACITY, MIN_DT, Ring, Sample, StepTrajectory, Trajectory, TrajectoryConfig,
    TrajectorySummary,
};
