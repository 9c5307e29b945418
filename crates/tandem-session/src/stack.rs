//! The session stack: the semantic, topological, geometric and local planners, the process
//! monitor, the authority controller and the intent predictor joined into one deterministic
//! state machine advanced by [`SessionStack::tick`].
//!
//! Each tick:
//! 1. **validate** the input (finite values, unit-able quaternion, inside the workspace, time
//!    strictly increasing and not jumping more than `max_time_jump_s`); a bad input is held:
//!    the previous outputs are repeated with an `input_rejected` event and a counter;
//! 2. record it in the *Trajectory* / *Step trajectory*;
//! 3. **plan**: a plan in progress goes on (see *Bounded planning*), or the first plan is asked
//!    for on the first tick (from the device pose at that time);
//! 4. feed the pose to the **process monitor** (milestones, borders, goal; a new step resets
//!    the intent predictor's candidates to the new place's borders);
//! 5. **re-plan** when the intent predictor decides the user heads for another border of the
//!    place (the new topological path goes through that border, from the current
//!    configuration), or when the user left the planned places (not while a plan is in
//!    progress);
//! 6. compute the guidance **torsor** toward the next milestone (local planner), and the
//!    **authority** weight α from the user's motion against it; the output is α · torsor.
//!
//! **Bounded planning.** A tick does at most [`SessionConfig::plan_work_per_tick`] work units
//! of planning (a unit: one collision query of the fine planning, [`tandem_planner::work`]),
//! steps 3 and 5 together (only an RRT iteration in a tree of more than 64 · (budget − 2)
//! configurations, beyond the default caps, runs alone in a tick and overruns it). A plan is a [`PlanJob`]: asked for in step 3 or 5, it runs in that
//! tick with the units left and, if it is not done, goes on in step 3 of the next ticks,
//! resumed where it stopped and drawing from the same generator, so the plan is the one made
//! in one go and only the tick it arrives in depends on the budget (a count, not a clock: a
//! replay is the same on any machine). Until it is ready the guidance follows the previous
//! plan — a continuous force, which the authority controller weighs against the user's motion
//! as usual — or, before the first plan, is zero (free motion); no other re-plan is asked for;
//! a goal reached meanwhile drops it. The ready plan is taken on in the tick it is done: its
//! messages and `replan` event carry that tick, the cooldown counts from it, the intent
//! predictor restarts from the pose of that tick. The default budget makes every plan of the
//! paper scenes in the tick that asks for it, as before bounding (the goldens are unchanged).
//!
//! Planning allocates (on the ticks that work on a plan only); a steady tick does not: the
//! output buffers are reused.

use crate::config::{ConfigError, SessionConfig};
use crate::io::*;
use std::sync::Arc;
use tandem_control::Trajectory;
use tandem_control::{AuthorityController, AuthorityMode};
use tandem_control::{Candidate, IntentDecision, IntentPredictor};
use tandem_model::{BorderId, EnvironmentModel, PlaceId, Pose, SeededRng};
use tandem_planner::work::Work;
use tandem_planner::{
    FitCache, LocalPlanner, MonitorEvent, Plan, PlanJob, PlanRequest, ProcessMonitor, Progress,
    SemanticPlanner,
};
use thiserror::Error;

/// Why a session could not be set up, run, or a recorded one decoded.
#[derive(Debug, Error)]
pub enum SessionError {
    /// The object is not in the scene.
    #[error("scene '{scene}' has no object '{object}' (objects: {available})")]
    UnknownObject {
        /// Scene name.
        scene: String,
        /// Name asked for.
        object: String,
        /// Names available.
        available: String,
    },
    /// A configuration value is wrong.
    #[error("invalid session configuration: {0}")]
    Config(#[from] crate::config::ConfigError),
    /// The device of a running session failed ([`crate::run_session`]).
    #[error("device: {0}")]
    Device(#[source] crate::runner::BoxError),
    /// A sink of a running session failed (the recorder, the live viewer…).
    #[error("{0}")]
    Sink(#[source] crate::runner::BoxError),
    /// A recorded output message does not decode ([`crate::TickDecoder`]).
    #[error("tick {tick}: {topic}: {source}")]
    Decode {
        /// Its topic.
        topic: String,
        /// Its tick.
        tick: u64,
        /// What the JSON decoder says.
        #[source]
        source: serde_json::Error,
    },
}

/// Counters kept by the stack.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SessionCounters {
    /// Inputs accepted.
    pub accepted: u64,
    /// Inputs rejected.
    pub rejected: u64,
    /// Plans made (initial included).
    pub plans: u64,
    /// Planning failures.
    pub plan_failures: u64,
    /// Random configurations drawn by all plans.
    pub random_configurations: u64,
    /// Ticks that worked on a plan (a plan's slices: one for a plan that fits in a tick's
    /// budget, [`SessionConfig::plan_work_per_tick`]).
    #[serde(default)]
    pub plan_slices: u64,
    /// Work units spent by all plans ([`tandem_planner::work`]).
    #[serde(default)]
    pub plan_work: u64,
}

/// Inputs in a row refused for a time jump, each within the largest allowed step of the one
/// before, after which the device's new clock is taken (the first of them is refused, the
/// eighth accepted: 8 ms at 1 kHz). A device whose clock jumped ahead once is not locked out.
pub const TIME_RESYNC_INPUTS: u32 = 8;

/// Events one tick's output has room for before it would grow (a tick has a handful).
const EVENTS_RESERVED: usize = 16;

/// The deterministic session state machine.
pub struct SessionStack {
    model: Arc<EnvironmentModel>,
    object: usize,
    config: SessionConfig,
    rng: SeededRng,
    local: LocalPlanner,
    authority: AuthorityController,
    intent: IntentPredictor,
    trajectory: Trajectory,
    plan: Option<Plan>,
    plan_index: u32,
    monitor: Option<ProcessMonitor>,
    last_time: Option<f64>,
    /// Inputs refused in a row for a time jump, consistent among themselves: the last one's
    /// time and their count (see [`TIME_RESYNC_INPUTS`]).
    jumped: Option<(f64, u32)>,
    last_plan_time: f64,
    counters: SessionCounters,
    goal_reached: bool,
    candidates: Vec<Candidate>,
    moving: Vec<usize>,
    held: TickOutput,
    fit_cache: FitCache,
    /// The plan in progress, if any (see the module documentation).
    pending: Option<PendingPlan>,
    /// Work units the last accepted tick spent on planning.
    tick_work: u64,
    /// The largest charge of the last accepted tick made after its work.
    tick_work_after: u64,
}

/// A plan asked for and not ready yet: its job and why it was asked for.
struct PendingPlan {
    job: PlanJob,
    reason: PlanReason,
}

fn iso_pos(iso: &nalgebra::Isometry3<f64>) -> [f64; 3] {
    let v = iso.translation.vector;
    [v.x, v.y, v.z]
}

impl SessionStack {
    /// A stack for `object` of `model`, configured by `config`, with all randomness from `seed`.
    /// Runs the object's fit tests against every hole of the scene (a few ms in the shapes
    /// scene) so that no tick has to.
    pub fn new(
        model: Arc<EnvironmentModel>,
        object: &str,
        config: SessionConfig,
        seed: u64,
    ) -> Result<Self, SessionError> {
        config.validate()?;
        let Some(obj) = model.scene.objects.iter().position(|o| o.name == object) else {
            return Err(SessionError::UnknownObject {
                scene: model.scene.name.clone(),
                object: object.to_string(),
                available: model
                    .scene
                    .objects
                    .iter()
                    .map(|o| o.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        };
        let authority = AuthorityController::new(config.authority.clone())
            .map_err(|e| SessionError::Config(ConfigError::Authority(e)))?;
        let intent = IntentPredictor::new(config.intent.clone())
            .map_err(|e| SessionError::Config(ConfigError::Intent(e)))?;
        let trajectory = Trajectory::new(config.trajectory.clone())
            .map_err(|e| SessionError::Config(ConfigError::Trajectory(e)))?;
        let moving: Vec<usize> = model
            .scene
            .obstacles
            .iter()
            .enumerate()
            .filter(|(_, o)| o.motion.is_some())
            .map(|(i, _)| i)
            .collect();
        // The object/hole fit tests are static: run them here, not in the first tick's plan.
        let fit_cache = {
            let planner = SemanticPlanner::new(&model, config.planner.clone())
                .map_err(|e| SessionError::Config(ConfigError::Planner(e)))?;
            planner.prepare(&model.scene.objects[obj]);
            planner.into_cache()
        };
        let mut held = TickOutput::default();
        held.intent.candidates.reserve(MAX_CANDIDATES);
        held.obstacles.obstacles.reserve(moving.len());
        held.events.reserve(EVENTS_RESERVED);
        held.authority.alpha = 1.0;
        Ok(SessionStack {
            local: LocalPlanner::from_config(&config.planner),
            model,
            object: obj,
            rng: SeededRng::new(seed),
            authority,
            intent,
            trajectory,
            plan: None,
            plan_index: 0,
            monitor: None,
            last_time: None,
            jumped: None,
            last_plan_time: f64::NEG_INFINITY,
            counters: SessionCounters::default(),
            goal_reached: false,
            candidates: Vec::with_capacity(tandem_control::MAX_CANDIDATES),
            moving,
            held,
            fit_cache,
            pending: None,
            tick_work: 0,
            tick_work_after: 0,
            config,
        })
    }

    /// The model.
    pub fn model(&self) -> &Arc<EnvironmentModel> {
        &self.model
    }

    /// The configuration.
    pub fn config(&self) -> &SessionConfig {
        &self.config
    }

    /// The current plan.
    pub fn plan(&self) -> Option<&Plan> {
        self.plan.as_ref()
    }

    /// True while a plan asked for is not ready yet (it goes on in the next ticks).
    pub fn planning(&self) -> bool {
        self.pending.is_some()
    }

    /// Work units the last accepted tick spent on planning: at most
    /// [`SessionConfig::plan_work_per_tick`], but for an item larger than the whole budget
    /// (it runs alone in its tick) and the advancement of a local-path test, charged after it
    /// ([`Self::tick_work_after`]; see [`tandem_planner::work`]).
    pub fn tick_work(&self) -> u64 {
        self.tick_work
    }

    /// The largest charge of the last accepted tick made after its work
    /// ([`Work::largest_after`]).
    pub fn tick_work_after(&self) -> u64 {
        self.tick_work_after
    }

    /// Counters so far.
    pub fn counters(&self) -> SessionCounters {
        self.counters
    }

    /// True once the goal was reached.
    pub fn goal_reached(&self) -> bool {
        self.goal_reached
    }

    /// The session's *Trajectory*.
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    fn reject(&mut self, input: &TickInput, reason: RejectReason, out: &mut TickOutput) {
        self.counters.rejected += 1;
        out.clone_from(&self.held);
        out.tick = input.tick;
        out.time = self.last_time.unwrap_or(0.0);
        out.accepted = false;
        out.topological_plan = None;
        out.geometric_plan = None;
        out.events.clear();
        out.events.push(EventMsg {
            tick: input.tick,
            time: out.time,
            event: EventKind::InputRejected {
                reason,
                count: self.counters.rejected,
            },
        });
        for m in [
            &mut out.guidance.tick,
            &mut out.authority.tick,
            &mut out.intent.tick,
        ] {
            *m = input.tick;
        }
        out.obstacles.tick = input.tick;
    }

    /// Counts an input refused for a time jump into the run of such inputs; true once the
    /// run holds [`TIME_RESYNC_INPUTS`] inputs, each after the one before by no more than
    /// the largest allowed step: the device's clock jumped ahead and goes on from there.
    fn jumped_for_good(&mut self, t: f64) -> bool {
        let n = match self.jumped {
            Some((last, n)) if t > last && t - last <= self.config.max_time_jump_s => n + 1,
            _ => 1,
        };
        self.jumped = Some((t, n));
        n >= TIME_RESYNC_INPUTS
    }

    fn validate(&self, input: &TickInput) -> Result<nalgebra::Isometry3<f64>, RejectReason> {
        let pose: Pose = input.pose.into();
        let finite_extra = input
            .velocity
            .is_none_or(|v| v.iter().all(|x| x.is_finite()))
            && input
                .user_force
                .is_none_or(|v| v.iter().all(|x| x.is_finite()));
        if !input.time.is_finite() || !finite_extra {
            return Err(RejectReason::NonFinite);
        }
        let Some(iso) = pose.to_isometry() else {
            return Err(RejectReason::NonFinite);
        };
        if let Some(last) = self.last_time {
            if input.time <= last {
                return Err(RejectReason::TimeBackwards);
            }
            if input.time - last > self.config.max_time_jump_s
                && self.jumped.is_none_or(|(_, n)| n < TIME_RESYNC_INPUTS)
            {
                return Err(RejectReason::TimeJump);
            }
        }
        if !self.model.scene.workspace_contains_point(pose.position) {
            return Err(RejectReason::OutsideWorkspace);
        }
        Ok(iso)
    }

    /// Advances the stack by one input; fills `out` (cleared first; its buffers are reused).
    pub fn tick(&mut self, input: &TickInput, out: &mut TickOutput) {
        let mut checked = self.validate(input);
        if matches!(checked, Err(RejectReason::TimeJump)) && self.jumped_for_good(input.time) {
            checked = self.validate(input); // the run takes over: checked without the jump
        }
        let iso = match checked {
            Ok(iso) => iso,
            Err(reason) => {
                self.reject(input, reason, out);
                return;
            }
        };
        self.jumped = None;
        self.reserve(out);
        let t = input.time;
        self.last_time = Some(t);
        self.counters.accepted += 1;
        out.tick = input.tick;
        out.time = t;
        out.accepted = true;
        out.events.clear();
        out.topological_plan = None;
        out.geometric_plan = None;
        let _ = self.trajectory.push(t, input.pose.into());
        let position = iso_pos(&iso);

        // Moving obstacles at this time.
        out.obstacles.tick = input.tick;
        out.obstacles.time = t;
        out.obstacles.obstacles.clear();
        for &i in &self.moving {
            let o = &self.model.scene.obstacles[i];
            out.obstacles.obstacles.push(ObstaclePose {
                id: o.id,
                pose: Pose::from_isometry(&o.pose_at(t)).into(),
            });
        }

        // Planning: the plan in progress goes on, or the first plan starts.
        let mut work = Work::new(self.config.plan_work_per_tick);
        if self.pending.is_some() {
            self.work_on_plan(input.tick, t, &iso, &mut work, out);
        } else if self.plan.is_none()
            && !self.goal_reached
            && t - self.last_plan_time >= self.config.replan_cooldown_s
        {
            let initial = PlanReason::Initial;
            self.replan(input.tick, t, &iso, None, initial, &mut work, out);
        }

        // Process monitoring.
        let mut step_changed = false;
        if let Some(mon) = self.monitor.as_mut() {
            let evs = mon.update(&iso);
            for e in evs.iter() {
                let event = match e {
                    MonitorEvent::MilestoneReached { milestone, step } => {
                        EventKind::MilestoneReached {
                            milestone: milestone as u32,
                            step: step as u32,
                        }
                    }
                    MonitorEvent::BorderEntered { border, step, .. } => EventKind::BorderEntered {
                        border,
                        step: step as u32,
                    },
                    MonitorEvent::StepStarted { step } => {
                        step_changed = true;
                        let place = self
                            .plan
                            .as_ref()
                            .and_then(|p| p.steps.get(step))
                            .map_or(PlaceId(u32::MAX), |s| s.place);
                        EventKind::StepStarted {
                            step: step as u32,
                            place,
                        }
                    }
                    MonitorEvent::GoalReached { .. } => {
                        self.goal_reached = true;
                        EventKind::GoalReached
                    }
                };
                out.events.push(EventMsg {
                    tick: input.tick,
                    time: t,
                    event,
                });
            }
        }
        if step_changed {
            self.trajectory.begin_step();
            self.reset_intent(t, position);
        }
        if self.goal_reached {
            self.pending = None; // no plan is needed any more
        }

        // Re-planning on intent or on leaving the planned places (not while a plan is in
        // progress).
        if !self.goal_reached && self.plan.is_some() {
            let est = self.intent.update(t, position);
            let cooled =
                self.pending.is_none() && t - self.last_plan_time >= self.config.replan_cooldown_s;
            if let IntentDecision::Replan { via, probability } = est.decision
                && self.config.intent_replanning
                && cooled
            {
                self.replan(
                    input.tick,
                    t,
                    &iso,
                    Some(via),
                    PlanReason::Intent {
                        border: via,
                        probability,
                    },
                    &mut work,
                    out,
                );
            } else if self.config.leave_replanning
                && cooled
                && let Some(place) = self.left_planned_places(&position)
            {
                self.replan(
                    input.tick,
                    t,
                    &iso,
                    None,
                    PlanReason::LeftPlannedPlace { place },
                    &mut work,
                    out,
                );
            }
        }
        self.tick_work = work.spent();
        self.tick_work_after = work.largest_after();

        // Intent output.
        let est = self.intent.estimate();
        out.intent.tick = input.tick;
        out.intent.time = t;
        out.intent.candidates.clear();
        for p in est.probabilities.iter() {
            if out.intent.candidates.len() < MAX_CANDIDATES {
                out.intent.candidates.push(IntentCandidate {
                    border: p.border,
                    probability: p.probability,
                });
            }
        }
        out.intent.most_likely = est.most_likely;
        out.intent.planned = self.intent.planned();
        out.intent.place = self.current_step_place();

        // Guidance and authority.
        let (raw, milestone) = match self
            .monitor
            .as_ref()
            .and_then(|m| m.current_target().map(|tg| (*tg, m.next_milestone())))
        {
            Some((target, k)) if !self.goal_reached => {
                (self.local.torsor(&iso, &target, None), Some(k as u32))
            }
            _ => (tandem_planner::Torsor::default(), None),
        };
        let velocity = match input.velocity {
            Some(v) => [v[0], v[1], v[2]],
            None => self.trajectory.velocity(),
        };
        let a = self.authority.update(t, velocity, raw.force);
        let alpha = a.alpha;
        let scale = if self.config.guidance { alpha } else { 0.0 };
        out.guidance = GuidanceMsg {
            tick: input.tick,
            time: t,
            force: raw.force.map(|f| f * scale),
            torque: raw.torque.map(|f| f * scale),
            raw_force: raw.force,
            raw_torque: raw.torque,
            milestone,
        };
        out.authority = AuthorityMsg {
            tick: input.tick,
            time: t,
            alpha,
            disagreement: a.disagreement,
            mode: match a.mode {
                AuthorityMode::Following => Mode::Following,
                AuthorityMode::Exploring => Mode::Exploring,
            },
        };
        out.place = self.model.place_at(&position);
        out.step = self.monitor.as_ref().map_or(0, |m| m.current_step() as u32);
        out.goal_reached = self.goal_reached;

        // Keep what a rejected input repeats.
        self.held.guidance = out.guidance;
        self.held.authority = out.authority;
        self.held.intent.clone_from(&out.intent);
        self.held.obstacles.clone_from(&out.obstacles);
        self.held.place = out.place;
        self.held.step = out.step;
        self.held.goal_reached = out.goal_reached;
    }

    /// Gives the caller's output buffers the capacity a tick can use (events, intent
    /// candidates, moving obstacles), so that a tick with more events than any before does
    /// not grow them. Allocates only the first time (a plan tick), then checks capacities.
    fn reserve(&self, out: &mut TickOutput) {
        // `reserve(n - len)` makes the capacity at least n; a no-op once it is.
        let events = EVENTS_RESERVED.saturating_sub(out.events.len());
        out.events.reserve(events);
        let candidates = MAX_CANDIDATES.saturating_sub(out.intent.candidates.len());
        out.intent.candidates.reserve(candidates);
        let moving = self
            .moving
            .len()
            .saturating_sub(out.obstacles.obstacles.len());
        out.obstacles.obstacles.reserve(moving);
    }

    fn current_step_place(&self) -> Option<PlaceId> {
        let plan = self.plan.as_ref()?;
        let step = self.monitor.as_ref()?.current_step();
        plan.steps.get(step).map(|s| s.place)
    }

    /// The place the user is in when it is none of the current and next steps' places.
    fn left_planned_places(&self, p: &[f64; 3]) -> Option<PlaceId> {
        let plan = self.plan.as_ref()?;
        let step = self.monitor.as_ref()?.current_step();
        let inside = |k: usize| {
            plan.steps
                .get(k)
                .is_some_and(|s| self.model.place(s.place).contains(p))
        };
        if inside(step) || inside(step + 1) {
            return None;
        }
        self.model.place_at(p)
    }

    fn reset_intent(&mut self, t: f64, position: [f64; 3]) {
        self.candidates.clear();
        let (place, planned) = match (&self.plan, &self.monitor) {
            (Some(plan), Some(mon)) => match plan.steps.get(mon.current_step()) {
                Some(s) => (Some(s.place), s.border),
                None => (None, None),
            },
            _ => (None, None),
        };
        // In the last step the target is the goal, not a border: no border is a candidate
        // (the user heading elsewhere is caught by the left-the-planned-places rule).
        if let (Some(place), Some(_)) = (place, planned) {
            for b in &self.model.borders {
                if b.touches(place) && self.candidates.len() < tandem_control::MAX_CANDIDATES {
                    self.candidates.push(Candidate {
                        border: b.id,
                        centre: b.center,
                        region: b.region,
                    });
                }
            }
        }
        let _ = self.intent.reset(&self.candidates, planned, t, position);
    }

    /// Asks for a plan from `from` (through `through` first). Its job starts in this tick
    /// with the work left and, when that is not enough, goes on in the next ticks.
    fn replan(
        &mut self,
        tick: u64,
        t: f64,
        from: &nalgebra::Isometry3<f64>,
        through: Option<BorderId>,
        reason: PlanReason,
        work: &mut Work,
        out: &mut TickOutput,
    ) {
        self.last_plan_time = t;
        let object = &self.model.scene.objects[self.object];
        let req = PlanRequest {
            object,
            from: *from,
            goal: object.goal,
            through,
            time: t,
        };
        let job = PlanJob::new(&req);
        self.pending = Some(PendingPlan { job, reason });
        self.work_on_plan(tick, t, from, work, out);
    }

    /// Advances the plan in progress by the units left in `work`; takes it on when ready
    /// (`at` is the device's configuration now).
    fn work_on_plan(
        &mut self,
        tick: u64,
        t: f64,
        at: &nalgebra::Isometry3<f64>,
        work: &mut Work,
        out: &mut TickOutput,
    ) {
        let Some(mut pending) = self.pending.take() else {
            return;
        };
        let model = Arc::clone(&self.model);
        let object = &model.scene.objects[self.object];
        // Fit results depend only on the static scene: keep them from one plan to the next.
        let cache = std::mem::take(&mut self.fit_cache);
        let planner = match SemanticPlanner::with_cache(&model, self.config.planner.clone(), cache)
        {
            Ok(p) => p,
            Err(e) => {
                self.plan_failed(tick, t, e.to_string(), out);
                return;
            }
        };
        let before = work.spent();
        let progress = pending.job.advance(&planner, object, work, &mut self.rng);
        self.fit_cache = planner.into_cache();
        self.counters.plan_slices += 1;
        self.counters.plan_work += work.spent() - before;
        match progress {
            Progress::Pending => self.pending = Some(pending),
            Progress::Ready(Err(e)) => self.plan_failed(tick, t, e.to_string(), out),
            Progress::Ready(Ok(plan)) => self.take_plan(tick, t, at, plan, pending.reason, out),
        }
    }

    /// Makes `plan` the current plan: its messages and event in `out`, a new process
    /// monitor, the intent predictor reset at `at`.
    fn take_plan(
        &mut self,
        tick: u64,
        t: f64,
        at: &nalgebra::Isometry3<f64>,
        plan: Plan,
        reason: PlanReason,
        out: &mut TickOutput,
    ) {
        self.last_plan_time = t;
        let index = self.counters.plans as u32;
        self.counters.plans += 1;
        self.counters.random_configurations += plan.random_configurations;
        self.plan_index = index;
        plan_messages(tick, t, index, &reason, &plan, out);
        out.events.push(EventMsg {
            tick,
            time: t,
            event: EventKind::Replan {
                reason,
                plan: index,
            },
        });
        self.monitor = Some(ProcessMonitor::new(
            &plan,
            &self.model,
            &self.config.planner,
        ));
        self.plan = Some(plan);
        self.trajectory.begin_step();
        self.reset_intent(t, iso_pos(at));
    }

    fn plan_failed(&mut self, tick: u64, t: f64, message: String, out: &mut TickOutput) {
        self.counters.plan_failures += 1;
        out.events.push(EventMsg {
            tick,
            time: t,
            event: EventKind::PlanFailed { message },
        });
    }
}

/// The topological and geometric plan messages of `plan`, the session's plan `index`.
fn plan_messages(
    tick: u64,
    t: f64,
    index: u32,
    reason: &PlanReason,
    plan: &Plan,
    out: &mut TickOutput,
) {
    out.topological_plan = Some(TopologicalPlanMsg {
        tick,
        time: t,
        plan: index,
        reason: reason.clone(),
        steps: plan
            .steps
            .iter()
            .map(|s| TopologicalStepMsg {
                place: s.place,
                place_name: s.place_name.clone(),
                border: s.border,
                border_label: s.border_label.clone(),
                strategy: s.choice.strategy,
                reason: s.choice.reason.clone(),
            })
            .collect(),
        cost: plan.topological_path.cost,
        distance: plan.topological_path.distance,
    });
    out.geometric_plan = Some(GeometricPlanMsg {
        tick,
        time: t,
        plan: index,
        milestones: plan
            .milestones
            .iter()
            .map(|m| MilestoneMsg {
                step: m.step as u32,
                kind: m.kind,
                pose: m.pose.into(),
                border: m.border,
                colliding: m.colliding,
            })
            .collect(),
        step_paths: plan
            .steps
            .iter()
            .map(|s| s.path.iter().map(|p| PoseMsg::from(*p)).collect())
            .collect(),
        trees: plan
            .trees
            .iter()
            .map(|tr| TreeMsg {
                step: tr.step.map(|s| s as u32),
                vertices: tr.vertices.clone(),
                edges: tr.edges.iter().map(|&(a, b)| [a, b]).collect(),
            })
            .collect(),
        random_configurations: plan.random_configurations,
        success: plan.success,
    });
}
