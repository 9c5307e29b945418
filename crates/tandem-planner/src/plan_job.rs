//! A plan in progress: the semantic planner's whole planning (coarse, then fine, step by
//! step) as a state that advances by slices of bounded [`Work`], so that a session can plan
//! inside its 1 kHz tick without stalling it (an *anytime* plan: the tick does a slice and
//! goes on; the plan is ready some ticks later).
//!
//! [`SemanticPlanner::plan`] is this job run with an unbounded budget: there is one planning
//! code path. The slices do the same iterations in the same order with the same random
//! generator whatever the budget ([`crate::work`]), so the plan a job returns does not
//! depend on how it was sliced; only the slice it is ready in does.
//!
//! Per step of the topological path: the step's end (the fit test's pose in a hole, else a
//! border milestone search, or the goal), then its start and direct segment, then when
//! needed an RRT / RRT-Connect in the place and the shortcut of its path, then the step is
//! assembled (no unit) and the next one starts.
//!
//! **When a tree search fails in an identified place.** Identified places are approximate
//! (clutter is seen through; a speck the identification ignored can block a slot), declared
//! places are their author's: in a declared place a failed search fails the step, as in the
//! paper (the star in the triangular hole, §5.2.2), and plans in scenes that declare their
//! places are unchanged. In an identified place, a goal-biased RRT that runs out of samples
//! although both ends of the step are free is followed by RRT-Connect between the same ends
//! in the same space. **Re-routing around a blocked place.** When that fails too (the place or its border cannot be
//! crossed: a speck in an enclosure's slot, say), the place is avoided and the topological
//! path planned again, at most [`MAX_REROUTES`] times a plan: if the new path differs, the fine
//! planning restarts on it from the request's start, with the same random generator (so the
//! plan stays a function of the request and the seed, whatever the slices); otherwise the
//! step stays failed and the plan goes on as before. A place holding the start or the goal is
//! never avoided.

use crate::Result;
use crate::fit_adapter::HoleCrossing;
use crate::geometric_planner::{
    CollisionChecker, ConnectSearch, MilestoneSearch, OrientationSampling, RrtSearch, SampleSpace,
    ShortcutSearch,
};
use crate::plan::{Milestone, MilestoneKind, Plan, PlannedStep, RrtTree, StrategyChoice};
use crate::semantic_planner::{PlanRequest, SemanticPlanner, Strategy};
use crate::topological_planner::TopologicalPath;
use crate::work::{COARSE_UNITS, Work, coarse_units};
use nalgebra::Isometry3;
use tandem_model::ManipulatedObject;
use tandem_model::{BorderId, PlaceId, Pose, SeededRng};

/// Most re-routes of one plan around places whose tree search failed (see the module
/// documentation).
pub const MAX_REROUTES: usize = 2;

/// What one slice of a [`PlanJob`] gave.
#[derive(Debug)]
pub enum Progress {
    /// The budget ran out first: call [`PlanJob::advance`] again.
    Pending,
    /// The plan (or why there is none). The job is spent.
    Ready(Result<Plan>),
}

/// A plan being made (see the module documentation).
#[derive(Debug)]
pub struct PlanJob {
    from: Isometry3<f64>,
    goal: Isometry3<f64>,
    through: Option<BorderId>,
    time: f64,
    stage: Stage,
    spent: u64,
    slices: u32,
    /// Places avoided after their tree search failed (re-routes so far).
    avoid: Vec<PlaceId>,
}

#[derive(Debug)]
enum Stage {
    Coarse,
    Fine(Box<Fine>),
    Finished,
}

/// The fine planning so far: steps done, and the one in progress.
#[derive(Debug)]
struct Fine {
    topo: TopologicalPath,
    /// Ways through the shaped holes of the path (fit test), by step.
    crossings: Vec<Option<HoleCrossing>>,
    /// The configuration the step in progress starts from.
    current: Isometry3<f64>,
    steps: Vec<PlannedStep>,
    milestones: Vec<Milestone>,
    trees: Vec<RrtTree>,
    total: u64,
    success: bool,
    step: Option<StepState>,
    /// The place of a step whose tree search failed with both ends free, once the step is
    /// finished (a re-route may avoid it).
    blocked: Option<PlaceId>,
}

/// The end configuration of a step, and whether it was relaxed into collision.
#[derive(Clone, Copy, Debug)]
struct End {
    pose: Isometry3<f64>,
    colliding: bool,
}

#[derive(Debug)]
struct StepState {
    choice: StrategyChoice,
    /// Random configurations drawn for the step.
    samples: u64,
    /// The step's RRT trees, when kept.
    trees: Vec<RrtTree>,
    phase: Phase,
    /// Its tree search ran out of samples with both ends free.
    exhausted: bool,
}

#[derive(Debug)]
enum Phase {
    /// Finding the end: the fit test's pose first (`None`), then a milestone search.
    End(Option<MilestoneSearch>),
    /// Testing the start and the direct segment.
    Local(End),
    /// Growing a tree in the place.
    Search(Box<Search>, SampleSpace, End),
    /// Shortcutting the tree's path.
    Shortcut(ShortcutSearch, End),
    /// The step's path (`None`: no collision-free one).
    Done(Option<Vec<Isometry3<f64>>>, End),
}

enum Search {
    Rrt(RrtSearch),
    Connect(ConnectSearch),
}

impl std::fmt::Debug for Search {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Search::Rrt(_) => "Rrt",
            Search::Connect(_) => "Connect",
        })
    }
}

/// Everything a slice works with.
struct Ctx<'a, 'm> {
    planner: &'a SemanticPlanner<'m>,
    checker: CollisionChecker<'a>,
    goal: Isometry3<f64>,
}

impl PlanJob {
    /// A job for `req` (the object is given again to each [`Self::advance`]); nothing is
    /// computed yet.
    pub fn new(req: &PlanRequest<'_>) -> Self {
        Self {
            from: req.from,
            goal: req.goal,
            through: req.through,
            time: req.time,
            stage: Stage::Coarse,
            spent: 0,
            slices: 0,
            avoid: Vec::new(),
        }
    }

    /// Work units spent so far over all slices.
    pub fn spent(&self) -> u64 {
        self.spent
    }

    /// Slices run so far.
    pub fn slices(&self) -> u32 {
        self.slices
    }

    /// The session time the plan is made for (moving obstacles at their pose then).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Runs one slice of at most `work`'s units left (a budget below
    /// [`crate::work::MAX_ITEM_UNITS`] may never progress). `planner` and `object` must be
    /// the same at every slice; `rng` is the generator the plan draws from, used by no one
    /// else between slices for the plan to be the one-go plan.
    pub fn advance(
        &mut self,
        planner: &SemanticPlanner<'_>,
        object: &ManipulatedObject,
        work: &mut Work,
        rng: &mut SeededRng,
    ) -> Progress {
        let before = work.spent();
        self.slices += 1;
        let progress = self.run(planner, object, work, rng);
        self.spent += work.spent() - before;
        progress
    }

    fn run(
        &mut self,
        planner: &SemanticPlanner<'_>,
        object: &ManipulatedObject,
        work: &mut Work,
        rng: &mut SeededRng,
    ) -> Progress {
        if let Stage::Coarse = self.stage {
            let model = planner.model();
            let units = coarse_units(model.places.len(), model.borders.len());
            if !work.has(COARSE_UNITS) || !work.affords(units) {
                return Progress::Pending;
            }
            work.charge(units);
            match self.coarse(planner, object) {
                Ok(fine) => self.stage = Stage::Fine(Box::new(fine)),
                Err(e) => {
                    self.stage = Stage::Finished;
                    return Progress::Ready(Err(e));
                }
            }
        }
        let Stage::Fine(mut fine) = std::mem::replace(&mut self.stage, Stage::Finished) else {
            return Progress::Pending;
        };
        let ctx = Ctx {
            planner,
            checker: CollisionChecker::new(
                planner.model(),
                &object.shape,
                self.time,
                &planner.config().rrt,
            ),
            goal: self.goal,
        };
        loop {
            if !fine.run(&ctx, work, rng) {
                self.stage = Stage::Fine(fine);
                return Progress::Pending;
            }
            let Some(place) = fine.blocked.take() else {
                break;
            };
            if let Some(next) = self.reroute(planner, object, &fine, place, work) {
                *fine = next;
            }
        }
        Progress::Ready(Ok(fine.into_plan(object, self.time)))
    }

    /// After a step of `fine` whose tree search failed in `place`: the fine planning started
    /// again on the topological path that avoids it too (its coarse work charged), when a
    /// re-route is left, the place holds neither the start nor the goal and that path differs;
    /// `None` otherwise (the plan goes on). The samples drawn so far stay counted.
    fn reroute(
        &mut self,
        planner: &SemanticPlanner<'_>,
        object: &ManipulatedObject,
        fine: &Fine,
        place: PlaceId,
        work: &mut Work,
    ) -> Option<Fine> {
        let model = planner.model();
        let ends = [pos(&self.from), pos(&self.goal)];
        if self.avoid.len() >= MAX_REROUTES
            || self.avoid.contains(&place)
            || ends.iter().any(|p| model.place(place).contains(p))
        {
            return None;
        }
        work.charge(coarse_units(model.places.len(), model.borders.len()));
        self.avoid.push(place);
        let next = self.coarse(planner, object).ok()?;
        if next.topo.places() == fine.topo.places() {
            return None;
        }
        Some(Fine {
            total: fine.total,
            ..next
        })
    }

    /// The topological path and the fit test's ways through its holes.
    fn coarse(&self, planner: &SemanticPlanner<'_>, object: &ManipulatedObject) -> Result<Fine> {
        let req = PlanRequest {
            object,
            from: self.from,
            goal: self.goal,
            through: self.through,
            time: self.time,
        };
        let topo = if self.avoid.is_empty() {
            planner.plan_topological(&req)?
        } else {
            planner.plan_topological_avoiding(&req, &self.avoid)?
        };
        let crossings = topo
            .steps
            .iter()
            .map(|ts| planner.crossing(object, ts.place))
            .collect();
        let n = topo.steps.len();
        Ok(Fine {
            topo,
            crossings,
            current: self.from,
            steps: Vec::with_capacity(n),
            milestones: Vec::with_capacity(n + 4),
            trees: Vec::new(),
            total: 0,
            success: true,
            step: None,
            blocked: None,
        })
    }
}

fn pos(iso: &Isometry3<f64>) -> [f64; 3] {
    let v = iso.translation.vector;
    [v.x, v.y, v.z]
}

/// A phase after a slice: the next one, or the same one (its search state kept) when the
/// budget ran out first.
enum Next {
    Go(Phase),
    Wait(Phase),
}

impl Fine {
    /// Advances step by step while `work` allows; true once every step is done, or once a
    /// step's tree search failed (`blocked` set: the caller re-routes or calls again).
    fn run(&mut self, ctx: &Ctx<'_, '_>, work: &mut Work, rng: &mut SeededRng) -> bool {
        while self.steps.len() < self.topo.steps.len() {
            let i = self.steps.len();
            let mut st = self.step.take().unwrap_or_else(|| StepState {
                choice: ctx
                    .planner
                    .choose_strategy(i, ctx.planner.model().place(self.topo.steps[i].place)),
                samples: 0,
                trees: Vec::new(),
                phase: Phase::End(None),
                exhausted: false,
            });
            loop {
                match std::mem::replace(&mut st.phase, Phase::End(None)) {
                    Phase::Done(path, end) => {
                        let exhausted = st.exhausted;
                        self.finish_step(ctx, st, path, end);
                        if exhausted {
                            // The caller may re-route around the place (or go on).
                            self.blocked = Some(self.topo.steps[i].place);
                            return true;
                        }
                        break;
                    }
                    phase => match self.next_phase(ctx, &mut st, phase, work, rng) {
                        Next::Go(next) => st.phase = next,
                        Next::Wait(same) => {
                            st.phase = same;
                            self.step = Some(st);
                            return false;
                        }
                    },
                }
            }
        }
        true
    }

    /// One phase of step `st` run as far as `work` allows.
    fn next_phase(
        &self,
        ctx: &Ctx<'_, '_>,
        st: &mut StepState,
        phase: Phase,
        work: &mut Work,
        rng: &mut SeededRng,
    ) -> Next {
        let cfg = &ctx.planner.config().rrt;
        match phase {
            Phase::End(mut search) => {
                match self.find_end(ctx, &mut search, &mut st.samples, work, rng) {
                    Some(end) => Next::Go(Phase::Local(end)),
                    None => Next::Wait(Phase::End(search)),
                }
            }
            Phase::Local(end) => match self.local(ctx, &mut st.choice, end, work) {
                Some(next) => Next::Go(next),
                None => Next::Wait(Phase::Local(end)),
            },
            Phase::Search(mut search, space, end) => {
                let done = match search.as_mut() {
                    Search::Rrt(s) => s.run(&ctx.checker, &space, cfg, work, rng),
                    Search::Connect(s) => s.run(&ctx.checker, &space, cfg, work, rng),
                };
                if done {
                    Next::Go(self.searched(ctx, st, *search, space, end))
                } else {
                    Next::Wait(Phase::Search(search, space, end))
                }
            }
            Phase::Shortcut(mut search, end) => match search.run(&ctx.checker, work) {
                Some(path) => Next::Go(Phase::Done(Some(path), end)),
                None => Next::Wait(Phase::Shortcut(search, end)),
            },
            done @ Phase::Done(..) => Next::Go(done),
        }
    }

    /// The end of the step in progress: entering or leaving a hole, the fit test's pose
    /// moved along the hole axis into the border when it is free (up to two tests), else a
    /// border milestone; the goal in the last step.
    fn find_end(
        &self,
        ctx: &Ctx<'_, '_>,
        search: &mut Option<MilestoneSearch>,
        samples: &mut u64,
        work: &mut Work,
        rng: &mut SeededRng,
    ) -> Option<End> {
        let i = self.steps.len();
        let model = ctx.planner.model();
        let Some(b) = self.topo.steps[i].border else {
            if !work.has(1) {
                return None;
            }
            work.charge(1);
            let colliding = !ctx.checker.valid(&ctx.goal);
            return Some(End {
                pose: ctx.goal,
                colliding,
            });
        };
        let border = model.border(b);
        if search.is_none() {
            if !work.has(2) {
                return None;
            }
            let guided = [self.crossings.get(i + 1), self.crossings.get(i)]
                .into_iter()
                .flatten()
                .flatten()
                .map(|c| c.at_plane_of(&border.center))
                .find(|q| {
                    border.region.contains(&pos(q)) && {
                        work.charge(1);
                        ctx.checker.valid(q)
                    }
                });
            if let Some(pose) = guided {
                return Some(End {
                    pose,
                    colliding: false,
                });
            }
            let budget = ctx.planner.config().milestone_budget;
            *search = Some(MilestoneSearch::new(border, self.current.rotation, budget));
        }
        let ms = search.as_mut()?.run(&ctx.checker, work, rng)?;
        *samples += ms.samples;
        Some(End {
            pose: ms.pose,
            colliding: ms.colliding,
        })
    }

    /// Tests the step's start and, for a direct segment, the segment (two units): the path
    /// when it is free, else an RRT in the place when both ends are free (the segment is
    /// *blocked*), else no path. `None` when the two units are not left.
    fn local(
        &self,
        ctx: &Ctx<'_, '_>,
        choice: &mut StrategyChoice,
        end: End,
        work: &mut Work,
    ) -> Option<Phase> {
        if !work.has(2) {
            return None;
        }
        let current = self.current;
        let rrt = &ctx.planner.config().rrt;
        work.charge(1);
        let start_free = ctx.checker.valid(&current);
        let ends_free = start_free && !end.colliding;
        let mut blocked = false;
        if choice.strategy == Strategy::DirectSegment {
            work.charge(1);
            let (free, after) = ctx.checker.segment_cost(&current, &end.pose);
            work.charge_after(after);
            if free && start_free {
                return Some(Phase::Done(Some(vec![current, end.pose]), end));
            }
            if !ends_free {
                return Some(Phase::Done(None, end));
            }
            blocked = true;
            choice.strategy = if rrt.connect {
                Strategy::RrtConnect
            } else {
                Strategy::Rrt
            };
            choice
                .reason
                .push_str("; the direct segment is blocked: RRT in the place region");
        }
        if !ends_free {
            choice
                .reason
                .push_str("; an end of the step collides: no geometric search");
            return Some(Phase::Done(None, end));
        }
        Some(self.start_search(ctx, choice.strategy, blocked, end))
    }

    /// The tree search of the step: orientations between the two ends in a cluttered place;
    /// for a blocked segment, turns about the direction of motion (passages, holes).
    fn start_search(
        &self,
        ctx: &Ctx<'_, '_>,
        strategy: Strategy,
        blocked: bool,
        end: End,
    ) -> Phase {
        let current = self.current;
        let rrt = &ctx.planner.config().rrt;
        let dir = end.pose.translation.vector - current.translation.vector;
        let orientation = match nalgebra::Unit::try_new(dir, 1e-9) {
            Some(axis) if blocked => OrientationSampling::Spin {
                base: current.rotation,
                axis,
            },
            _ => OrientationSampling::Between(current.rotation, end.pose.rotation),
        };
        let place = ctx
            .planner
            .model()
            .place(self.topo.steps[self.steps.len()].place);
        let space = SampleSpace {
            region: place.region,
            parts: place.parts.clone(),
            orientation,
        };
        let search = match strategy {
            Strategy::RrtConnect => Search::Connect(ConnectSearch::new(
                &current,
                &end.pose,
                rrt,
                rrt.max_samples,
            )),
            _ => Search::Rrt(RrtSearch::new(&current, &end.pose, rrt, rrt.max_samples)),
        };
        Phase::Search(Box::new(search), space, end)
    }

    /// After the tree search: its trees kept, its path shortcut when asked for.
    /// In an identified place, a goal-biased RRT that found no path is followed by RRT-Connect
    /// in the same space (two trees reach into a large cluttered room's corners where one tree
    /// grown from the start runs out of samples); the step is *exhausted* when that fails too.
    /// In a declared place the step fails (the paper's behaviour: the star in the triangular
    /// hole, §5.2.2).
    fn searched(
        &self,
        ctx: &Ctx<'_, '_>,
        st: &mut StepState,
        search: Search,
        space: SampleSpace,
        end: End,
    ) -> Phase {
        let rrt = &ctx.planner.config().rrt;
        let (out, connect) = match search {
            Search::Rrt(s) => (s.into_outcome(rrt), false),
            Search::Connect(s) => (s.into_outcome(rrt), true),
        };
        st.samples += out.samples;
        st.trees.extend(out.trees);
        match out.path {
            Some(p) if rrt.shortcut => Phase::Shortcut(ShortcutSearch::new(p), end),
            Some(p) => Phase::Done(Some(p), end),
            None => {
                let name = if connect { "RRT-Connect" } else { "RRT" };
                st.choice.reason.push_str(&format!(
                    "; {name} found no path within {} random configurations",
                    rrt.max_samples
                ));
                let place = ctx
                    .planner
                    .model()
                    .place(self.topo.steps[self.steps.len()].place);
                if connect || place.declared {
                    st.exhausted = !place.declared;
                    return Phase::Done(None, end);
                }
                st.choice
                    .reason
                    .push_str(": RRT-Connect in the place region");
                let search = ConnectSearch::new(&self.current, &end.pose, rrt, rrt.max_samples);
                Phase::Search(Box::new(Search::Connect(search)), space, end)
            }
        }
    }

    /// Adds the finished step in progress to the plan; the next starts from its end.
    fn finish_step(
        &mut self,
        ctx: &Ctx<'_, '_>,
        st: StepState,
        path: Option<Vec<Isometry3<f64>>>,
        end: End,
    ) {
        let i = self.steps.len();
        let model = ctx.planner.model();
        let ts = &self.topo.steps[i];
        let collision_free = path.is_some();
        let path = path.unwrap_or_else(|| vec![self.current, end.pose]);
        self.success &= collision_free && !end.colliding;
        for (k, p) in path.iter().enumerate().skip(1) {
            let last = k + 1 == path.len();
            self.milestones.push(Milestone {
                step: i,
                kind: match (last, ts.border) {
                    (false, _) => MilestoneKind::Geometric,
                    (true, Some(_)) => MilestoneKind::Border,
                    (true, None) => MilestoneKind::Goal,
                },
                pose: Pose::from_isometry(p),
                border: if last { ts.border } else { None },
                colliding: last && end.colliding,
            });
        }
        for mut t in st.trees {
            t.step = Some(i);
            self.trees.push(t);
        }
        self.total += st.samples;
        self.steps.push(PlannedStep {
            index: i,
            place: ts.place,
            place_name: model.place(ts.place).name.clone(),
            border: ts.border,
            border_label: ts.border.map(|b| model.border(b).label.clone()),
            choice: st.choice,
            path: path.iter().map(Pose::from_isometry).collect(),
            collision_free,
            random_configurations: st.samples,
        });
        self.current = end.pose;
    }

    fn into_plan(self, object: &ManipulatedObject, time: f64) -> Plan {
        Plan {
            object: object.name.clone(),
            at_time: time,
            topological_path: self.topo,
            steps: self.steps,
            milestones: self.milestones,
            trees: self.trees,
            random_configurations: self.total,
            success: self.success,
        }
    }
}
