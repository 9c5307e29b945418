//! The *Semantic planner* (§3.2.3, §4.3.1): coordinates the whole planning. It asks the
//! [`TopologicalPlanner`] for the topological path, chooses per step the geometric strategy
//! from the semantics of the step's place (cluttered → RRT or RRT-Connect in the place's
//! region; otherwise a direct segment), asks the geometric planner for the border milestones
//! and the local paths, and assembles the [`Plan`].
//!
//! **Shape semantics.** By default (as in the paper) holes whose shape tag matches the
//! object's tag are preferred through the cost model's `shape_mismatch`: the star, which has
//! no matching hole, crosses the wall where the costs say (the triangular hole in §5.2.2).
//! In **fit-aware** mode ([`PlannerConfig::fit_aware`]) places the object geometrically cannot
//! pass ([`crate::fit_adapter::compatibility`]) are excluded from the graph, so the star goes
//! through the pentagonal hole.
//!
//! **Blocked direct segments.** When the direct segment of a non-cluttered step collides while
//! both of its ends are free, an RRT is run in the place instead (capped by
//! `rrt.max_samples`), and the reason says so. When an end itself collides (a relaxed
//! milestone), the segment is kept as is and flagged, as the paper did.

use crate::Result;
use crate::config::PlannerConfig;
use crate::error::PlannerError;
use crate::fit_adapter;
use crate::geometric_planner::{
    CollisionChecker, OrientationSampling, RrtOutcome, SampleSpace, border_milestone, rrt,
    rrt_connect, shortcut,
};
use crate::plan::{Milestone, MilestoneKind, Plan, PlannedStep, RrtTree, StrategyChoice};
use crate::topological_planner::{TopologicalPlanner, TopologicalQuery};
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;
use tandem_model::scene::ManipulatedObject;
use tandem_model::{BorderId, EnvironmentModel, Pose, SeededRng, SemanticInterpreter};

/// The geometric strategy of a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// A straight local path to the step's milestone.
    DirectSegment,
    /// A goal-biased RRT in the place's region.
    Rrt,
    /// RRT-Connect in the place's region.
    RrtConnect,
}

/// A planning request: which object, from where, to where, when.
#[derive(Clone, Copy, Debug)]
pub struct PlanRequest<'a> {
    /// The manipulated object.
    pub object: &'a ManipulatedObject,
    /// Current configuration (the object's start for an initial plan).
    pub from: Isometry3<f64>,
    /// Goal configuration.
    pub goal: Isometry3<f64>,
    /// Go through this border first (intent-driven re-planning).
    pub through: Option<BorderId>,
    /// Session time: moving obstacles are taken at their pose at this time, seconds.
    pub time: f64,
}

impl<'a> PlanRequest<'a> {
    /// The object's own query (start → goal) at time 0.
    pub fn new(object: &'a ManipulatedObject) -> Self {
        Self {
            object,
            from: object.start,
            goal: object.goal,
            through: None,
            time: 0.0,
        }
    }
}

fn pos(iso: &Isometry3<f64>) -> [f64; 3] {
    let v = iso.translation.vector;
    [v.x, v.y, v.z]
}

/// The semantic planner (coordinator of the multilayer planning).
///
/// Fit results (hole crossings and, in fit-aware mode, the excluded places) depend only on
/// the static geometry and the object, so they are computed once per scene object and place
/// and cached (`OnceLock` slots indexed by object and place id: deterministic, no hash map).
#[derive(Clone, Debug)]
pub struct SemanticPlanner<'m> {
    model: &'m EnvironmentModel,
    config: PlannerConfig,
    topological: TopologicalPlanner<'m>,
    crossing_cache: Vec<OnceLock<Option<fit_adapter::HoleCrossing>>>,
    excluded_cache: Vec<OnceLock<Vec<tandem_model::PlaceId>>>,
}

/// The fit results a [`SemanticPlanner`] has computed, kept by a caller that builds a new
/// planner for each plan (the session stack) so that re-plans do not redo the fit tests.
/// Valid only for the model it was computed on.
#[derive(Clone, Debug, Default)]
pub struct FitCache {
    crossing: Vec<OnceLock<Option<fit_adapter::HoleCrossing>>>,
    excluded: Vec<OnceLock<Vec<tandem_model::PlaceId>>>,
}

impl<'m> SemanticPlanner<'m> {
    /// A planner over `model` with `config` (validated).
    pub fn new(model: &'m EnvironmentModel, config: PlannerConfig) -> Result<Self> {
        config.validate()?;
        let topological =
            TopologicalPlanner::new(model, SemanticInterpreter::new(config.cost_model.clone()));
        let n_obj = model.scene.objects.len();
        Ok(Self {
            model,
            config,
            topological,
            crossing_cache: (0..n_obj * model.places.len())
                .map(|_| OnceLock::new())
                .collect(),
            excluded_cache: (0..n_obj).map(|_| OnceLock::new()).collect(),
        })
    }

    /// A planner that starts from the fit results of an earlier planner over the same model
    /// (a cache of another size — another model — is ignored).
    pub fn with_cache(
        model: &'m EnvironmentModel,
        config: PlannerConfig,
        cache: FitCache,
    ) -> Result<Self> {
        let mut p = Self::new(model, config)?;
        if cache.crossing.len() == p.crossing_cache.len()
            && cache.excluded.len() == p.excluded_cache.len()
        {
            p.crossing_cache = cache.crossing;
            p.excluded_cache = cache.excluded;
        }
        Ok(p)
    }

    /// The fit results computed so far, to seed the next planner ([`Self::with_cache`]).
    pub fn into_cache(self) -> FitCache {
        FitCache {
            crossing: self.crossing_cache,
            excluded: self.excluded_cache,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &PlannerConfig {
        &self.config
    }

    /// The topological planner it uses.
    pub fn topological(&self) -> &TopologicalPlanner<'m> {
        &self.topological
    }

    /// Plans the scene object named `name` from its start to its goal at time 0.
    pub fn plan_object(&self, name: &str, rng: &mut SeededRng) -> Result<Plan> {
        let object = self
            .model
            .object(name)
            .ok_or_else(|| PlannerError::UnknownObject(name.to_string()))?;
        self.plan(&PlanRequest::new(object), rng)
    }

    /// Runs now every fit test a plan for `object` may need: the crossing of each
    /// shape-tagged place (hole) and, in fit-aware mode, the excluded places. A caller that
    /// keeps the cache ([`Self::into_cache`], [`Self::with_cache`]) then never pays for them
    /// inside a plan; the session stack does this when it is built, so that no haptic tick
    /// runs a fit test. Plans are unchanged: the cache holds pure functions of the static
    /// scene, the same whether filled here or on first use.
    pub fn prepare(&self, object: &ManipulatedObject) {
        let _ = self.excluded_places(object);
        for p in &self.model.places {
            if p.shape.is_some() {
                let _ = self.crossing(object, p.id);
            }
        }
    }

    /// The cache slot index of a scene object (`None` for an object not of this scene).
    fn object_slot(&self, object: &ManipulatedObject) -> Option<usize> {
        let i = object.id.index();
        self.model
            .scene
            .objects
            .get(i)
            .filter(|o| o.name == object.name)
            .map(|_| i)
    }

    /// Places excluded for `object` in fit-aware mode (empty otherwise).
    pub fn excluded_places(&self, object: &ManipulatedObject) -> Vec<tandem_model::PlaceId> {
        if !self.config.fit_aware {
            return Vec::new();
        }
        match self.object_slot(object) {
            Some(i) => self.excluded_cache[i]
                .get_or_init(|| fit_adapter::incompatible_places(self.model, object))
                .clone(),
            None => fit_adapter::incompatible_places(self.model, object),
        }
    }

    /// The way `object` crosses the hole `place` (fit test), cached.
    fn crossing(
        &self,
        object: &ManipulatedObject,
        place: tandem_model::PlaceId,
    ) -> Option<fit_adapter::HoleCrossing> {
        self.model.place(place).shape.as_ref()?;
        match self.object_slot(object) {
            Some(i) => *self.crossing_cache[i * self.model.places.len() + place.index()]
                .get_or_init(|| fit_adapter::crossing(self.model, object, place)),
            None => fit_adapter::crossing(self.model, object, place),
        }
    }

    /// Coarse planning only.
    pub fn plan_topological(
        &self,
        req: &PlanRequest<'_>,
    ) -> Result<crate::topological_planner::TopologicalPath> {
        let excluded = self.excluded_places(req.object);
        self.topological.plan(&TopologicalQuery {
            start: pos(&req.from),
            goal: pos(&req.goal),
            object_shape: req.object.shape_tag.as_deref(),
            through: req.through,
            excluded: &excluded,
        })
    }

    /// The strategy of a place and the reason, from its semantics.
    pub fn choose_strategy(&self, step: usize, place: &tandem_model::Place) -> StrategyChoice {
        if place.cluttered {
            let strategy = if self.config.rrt.connect {
                Strategy::RrtConnect
            } else {
                Strategy::Rrt
            };
            StrategyChoice {
                step,
                strategy,
                reason: format!(
                    "place '{}' is cluttered (a moving obstacle crosses it): {} in its region",
                    place.name,
                    if self.config.rrt.connect {
                        "RRT-Connect"
                    } else {
                        "RRT"
                    }
                ),
            }
        } else {
            StrategyChoice {
                step,
                strategy: Strategy::DirectSegment,
                reason: format!(
                    "place '{}' is not cluttered (complexity {}): direct segment",
                    place.name, place.complexity
                ),
            }
        }
    }

    /// Full planning: coarse, then fine.
    pub fn plan(&self, req: &PlanRequest<'_>, rng: &mut SeededRng) -> Result<Plan> {
        let topo = self.plan_topological(req)?;
        let m = self.model;
        let cfg = &self.config;
        let checker = CollisionChecker::new(m, &req.object.shape, req.time, &cfg.rrt);
        let mut current = req.from;
        let mut steps = Vec::with_capacity(topo.steps.len());
        let mut milestones = Vec::with_capacity(topo.steps.len() + 4);
        let mut trees: Vec<RrtTree> = Vec::new();
        let mut total = 0u64;
        let mut success = true;
        // Ways through the shaped holes of the path (fit test), by step.
        let crossings: Vec<Option<fit_adapter::HoleCrossing>> = topo
            .steps
            .iter()
            .map(|ts| self.crossing(req.object, ts.place))
            .collect();
        for (i, ts) in topo.steps.iter().enumerate() {
            let place = m.place(ts.place);
            let mut choice = self.choose_strategy(i, place);
            let mut step_samples = 0u64;
            let (end, end_colliding) = match ts.border {
                Some(b) => {
                    let border = m.border(b);
                    // Entering or leaving a hole: take the fit test's pose, moved along the
                    // hole axis into the border, when it is free.
                    let guided = [crossings.get(i + 1), crossings.get(i)]
                        .into_iter()
                        .flatten()
                        .flatten()
                        .map(|c| c.at_plane_of(&border.center))
                        .find(|q| border.region.contains(&pos(q)) && checker.valid(q));
                    match guided {
                        Some(q) => (q, false),
                        None => {
                            let ms = border_milestone(
                                &checker,
                                border,
                                current.rotation,
                                cfg.milestone_budget,
                                rng,
                            );
                            step_samples += ms.samples;
                            (ms.pose, ms.colliding)
                        }
                    }
                }
                None => (req.goal, !checker.valid(&req.goal)),
            };
            let start_free = checker.valid(&current);
            let mut run_rrt = choice.strategy != Strategy::DirectSegment;
            let mut path: Option<Vec<Isometry3<f64>>> = None;
            let mut blocked = false;
            if !run_rrt {
                if checker.segment_free(&current, &end) && start_free {
                    path = Some(vec![current, end]);
                } else if start_free && !end_colliding {
                    run_rrt = true;
                    blocked = true;
                    choice.strategy = if cfg.rrt.connect {
                        Strategy::RrtConnect
                    } else {
                        Strategy::Rrt
                    };
                    choice
                        .reason
                        .push_str("; the direct segment is blocked: RRT in the place region");
                }
            }
            if run_rrt {
                if start_free && !end_colliding {
                    // Cluttered place: orientations between the two ends. Blocked segment:
                    // also turn about the direction of motion (passages, holes).
                    let dir = end.translation.vector - current.translation.vector;
                    let orientation = match nalgebra::Unit::try_new(dir, 1e-9) {
                        Some(axis) if blocked => OrientationSampling::Spin {
                            base: current.rotation,
                            axis,
                        },
                        _ => OrientationSampling::Between(current.rotation, end.rotation),
                    };
                    let space = SampleSpace {
                        region: place.region,
                        orientation,
                    };
                    let out: RrtOutcome = match choice.strategy {
                        Strategy::RrtConnect => rrt_connect(
                            &checker,
                            &space,
                            &current,
                            &end,
                            &cfg.rrt,
                            cfg.rrt.max_samples,
                            rng,
                        ),
                        _ => rrt(
                            &checker,
                            &space,
                            &current,
                            &end,
                            &cfg.rrt,
                            cfg.rrt.max_samples,
                            rng,
                        ),
                    };
                    step_samples += out.samples;
                    for mut t in out.trees {
                        t.step = Some(i);
                        trees.push(t);
                    }
                    path = out.path.map(|p| {
                        if cfg.rrt.shortcut {
                            shortcut(&checker, &p)
                        } else {
                            p
                        }
                    });
                    if path.is_none() {
                        choice.reason.push_str(&format!(
                            "; RRT found no path within {} random configurations",
                            cfg.rrt.max_samples
                        ));
                    }
                } else {
                    choice
                        .reason
                        .push_str("; an end of the step collides: no geometric search");
                }
            }
            let collision_free = path.is_some();
            let path = path.unwrap_or_else(|| vec![current, end]);
            success &= collision_free && !end_colliding;
            for (k, p) in path.iter().enumerate().skip(1) {
                let last = k + 1 == path.len();
                milestones.push(Milestone {
                    step: i,
                    kind: match (last, ts.border) {
                        (false, _) => MilestoneKind::Geometric,
                        (true, Some(_)) => MilestoneKind::Border,
                        (true, None) => MilestoneKind::Goal,
                    },
                    pose: Pose::from_isometry(p),
                    border: if last { ts.border } else { None },
                    colliding: last && end_colliding,
                });
            }
            total += step_samples;
            steps.push(PlannedStep {
                index: i,
                place: ts.place,
                place_name: place.name.clone(),
                border: ts.border,
                border_label: ts.border.map(|b| m.border(b).label.clone()),
                choice,
                path: path.iter().map(Pose::from_isometry).collect(),
                collision_free,
                random_configurations: step_samples,
            });
            current = end;
        }
        Ok(Plan {
            object: req.object.name.clone(),
            at_time: req.time,
            topological_path: topo,
            steps,
            milestones,
            trees,
            random_configurations: total,
            success,
        })
    }
}
