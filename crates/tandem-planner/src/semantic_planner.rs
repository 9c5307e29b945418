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
use crate::plan::{Plan, StrategyChoice};
use crate::plan_job::{PlanJob, Progress};
use crate::topological_planner::{TopologicalPlanner, TopologicalQuery};
use crate::work::Work;
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;
use tandem_model::ManipulatedObject;
use tandem_model::{BorderId, EnvironmentModel, SeededRng, SemanticInterpreter};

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
        let n_obj = model.scene.objects.len();
        if cache.crossing.len() != n_obj * model.places.len() || cache.excluded.len() != n_obj {
            return Self::new(model, config);
        }
        config.validate()?;
        Ok(Self {
            topological: TopologicalPlanner::new(
                model,
                SemanticInterpreter::new(config.cost_model.clone()),
            ),
            model,
            config,
            crossing_cache: cache.crossing,
            excluded_cache: cache.excluded,
        })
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

    /// The model planned in.
    pub fn model(&self) -> &'m EnvironmentModel {
        self.model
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
    pub(crate) fn crossing(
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
        self.plan_topological_avoiding(req, &[])
    }

    /// Coarse planning that also avoids the places `avoid` (besides those excluded in
    /// fit-aware mode); places holding the start or the goal are never avoided.
    pub fn plan_topological_avoiding(
        &self,
        req: &PlanRequest<'_>,
        avoid: &[tandem_model::PlaceId],
    ) -> Result<crate::topological_planner::TopologicalPath> {
        let mut excluded = self.excluded_places(req.object);
        excluded.extend_from_slice(avoid);
        excluded.sort();
        excluded.dedup();
        self.topological.plan(&TopologicalQuery {
            start: pos(&req.from),
            goal: pos(&req.goal),
            object_shape: req.object.shape_tag.as_deref(),
            through: req.through,
            excluded: &excluded,
            reach: req.object.shape.bounding_radius(),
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

    /// Full planning: coarse, then fine, in one go ([`PlanJob`] with an unbounded budget).
    pub fn plan(&self, req: &PlanRequest<'_>, rng: &mut SeededRng) -> Result<Plan> {
        let mut job = PlanJob::new(req);
        loop {
            if let Progress::Ready(plan) =
                job.advance(self, req.object, &mut Work::unbounded(), rng)
            {
                return plan;
            }
        }
    }

    /// A plan for `req` to be made in slices of bounded work ([`PlanJob::advance`]).
    pub fn start(&self, req: &PlanRequest<'_>) -> PlanJob {
        PlanJob::new(req)
    }
}
