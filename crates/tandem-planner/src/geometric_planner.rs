//! The *Geometric planner* (§3.2.2): milestone configurations inside borders, collision-checked
//! local paths, and RRT / RRT-Connect inside a region (a cluttered place, or the whole
//! workspace for the [`crate::rrt_only`] baseline).
//!
//! The manipulated object is a rigid body with 6 DoF; a configuration is an
//! [`Isometry3`]. The configuration distance is `|Δp| + w·|Δθ|` with `w =
//! rotation_weight` (metres per radian). Local paths interpolate linearly in position and
//! spherically in orientation ([`tandem_model::interpolate`]) and are certified
//! collision-free by conservative advancement on distance queries
//! ([`CollisionChecker::segment_free`]), not by a fixed sampling step.
//! Collisions are tested against fixed obstacles and against the moving obstacles at their
//! pose at the planning time `t` ([`EnvironmentModel::collides_at`]); a configuration must
//! also keep the object inside the workspace.
//!
//! Every configuration drawn from a sampler counts as one *random configuration*, accepted or
//! not (goal-biased samples included).

use crate::config::RrtConfig;
use crate::nearest_neighbour::NearestIndex;
use crate::plan::RrtTree;
use crate::work::Work;
use nalgebra::{Isometry3, Quaternion, Translation3, Unit, UnitQuaternion, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::query::gjk::{self, CSOPoint, GJKResult, VoronoiSimplex};
use parry3d_f64::shape::SupportMap;
use serde::{Deserialize, Serialize};
use sweep::Sweep;
use tandem_model::Border;
use tandem_model::Obstacle;
use tandem_model::aabb_gap;
use tandem_model::inside_workspace;
use tandem_model::interpolate;
use tandem_model::{ConvexPart, PlacedPart, Shape, axis_aligned};
use tandem_model::{EnvironmentModel, Region, SeededRng};

mod search;
mod sweep;

pub use search::{ConnectSearch, MilestoneSearch, RrtSearch, ShortcutSearch};

/// Collision checking of one object in one model at one session time.
#[derive(Clone, Copy, Debug)]
pub struct CollisionChecker<'a> {
    /// The model.
    pub model: &'a EnvironmentModel,
    /// The object's geometry.
    pub shape: &'a Shape,
    /// Session time for moving obstacles, seconds.
    pub time: f64,
    /// Clearance at or below which a configuration counts as colliding, metres.
    pub epsilon: f64,
    /// Radius of an origin-centred sphere holding the object (motion bound), metres.
    pub radius: f64,
}

/// The parts of an object placed at one pose, for [`CollisionChecker::clearance`].
struct PlacedObject {
    /// World isometry of each part.
    isos: [Isometry3<f64>; PLACED_OBJECT_PARTS],
    /// World bounds of each part.
    aabbs: [Aabb; PLACED_OBJECT_PARTS],
    /// Their union (what [`CollisionChecker::world_aabb`] gives).
    bounds: Aabb,
    /// Which parts fill their bounds (see [`PlacedPart::fills_aabb`]).
    fills: [bool; PLACED_OBJECT_PARTS],
}

/// A GJK simplex for two support maps, `b` placed at `pos12` in `a`'s frame, started as
/// parry's distance query starts it: on the direction from `b`'s origin to `a`'s.
fn gjk_start(pos12: &Isometry3<f64>, sa: &dyn SupportMap, sb: &dyn SupportMap) -> VoronoiSimplex {
    let dir = Unit::try_new(
        -pos12.translation.vector,
        parry3d_f64::math::DEFAULT_EPSILON,
    )
    .unwrap_or(Vector3::x_axis());
    let mut simplex = VoronoiSimplex::new();
    simplex.reset(CSOPoint::from_shapes(pos12, sa, sb, &dir));
    simplex
}

/// Distance between two convex parts, or `f64::INFINITY` once it is proven above `bound`.
/// GJK on their support maps: parry 0.25.3's dedicated cuboid–cuboid `query::distance`
/// returns wrong (too large) values for some separated configurations, which would break the
/// conservative advancement.
///
/// Below the bound the result is exactly `distance_support_map_support_map`'s: the same
/// initial simplex, and GJK's iterations do not depend on its `max_dist` except for the early
/// exit (its lower bound on the distance already exceeds `max_dist`). `max_dist` is the bound
/// plus a relative margin far above the rounding of GJK's bounds, so that a pair cut off early
/// never has a computed distance below `bound`.
fn convex_distance_below(
    ia: &Isometry3<f64>,
    a: &ConvexPart,
    ib: &Isometry3<f64>,
    b: &ConvexPart,
    bound: f64,
) -> f64 {
    let (Some(sa), Some(sb)) = (a.shape.as_support_map(), b.shape.as_support_map()) else {
        return parry3d_f64::query::distance(ia, &*a.shape, ib, &*b.shape).unwrap_or(0.0);
    };
    let pos12 = ia.inv_mul(ib);
    let exact = || parry3d_f64::query::details::distance_support_map_support_map(&pos12, sa, sb);
    if !bound.is_finite() {
        return exact();
    }
    let mut simplex = gjk_start(&pos12, sa, sb);
    let max_dist = bound * (1.0 + 1e-9) + 1e-12;
    match gjk::closest_points(&pos12, sa, sb, max_dist, true, &mut simplex) {
        GJKResult::Intersection => 0.0,
        GJKResult::ClosestPoints(p1, p2, _) => nalgebra::distance(&p1, &p2),
        // GJK gives up after 100 iterations with the x axis (a collision for the exact query):
        // ask the exact query, which then does the same.
        GJKResult::NoIntersection(d) if d == Vector3::x_axis() => exact(),
        GJKResult::NoIntersection(_) => f64::INFINITY,
        GJKResult::Proximity(_) => exact(),
    }
}

/// Most parts of an object whose placement [`CollisionChecker::clearance`] keeps on the stack
/// (an object with more is measured without per-part bounds).
const PLACED_OBJECT_PARTS: usize = 8;

impl<'a> CollisionChecker<'a> {
    /// A checker with the clearance epsilon of `cfg`.
    pub fn new(model: &'a EnvironmentModel, shape: &'a Shape, time: f64, cfg: &RrtConfig) -> Self {
        Self {
            model,
            shape,
            time,
            epsilon: cfg.clearance_epsilon,
            radius: shape.bounding_radius(),
        }
    }

    /// True if the object at `pose` is inside the workspace and touches no obstacle
    /// (an exact intersection test).
    #[inline]
    pub fn valid(&self, pose: &Isometry3<f64>) -> bool {
        inside_workspace(&self.model.scene.workspace, &self.world_aabb(pose))
            && !self.model.collides_at(self.shape, pose, self.time)
    }

    /// Tight world bounds of the object at `pose` (union of its convex parts' bounds).
    /// (`EnvironmentModel::inside_workspace` transforms the local box, which is loose for a
    /// rotated object and can wrongly forbid poses near the workspace bounds.)
    pub fn world_aabb(&self, pose: &Isometry3<f64>) -> Aabb {
        if self.shape.parts.is_empty() {
            return self.shape.local_aabb.transform_by(pose);
        }
        let mut a = Aabb::new_invalid();
        for p in &self.shape.parts {
            let pb = p.shape.compute_aabb(&(pose * p.offset));
            for k in 0..3 {
                a.mins[k] = a.mins[k].min(pb.mins[k]);
                a.maxs[k] = a.maxs[k].max(pb.maxs[k]);
            }
        }
        a
    }

    /// Clearance of the object at `pose`: its distance to the nearest obstacle (moving ones
    /// at the checker's time) and to the workspace bounds, or `cap` if that is smaller
    /// (obstacles farther than `cap` are not measured). 0 when colliding.
    pub fn clearance(&self, pose: &Isometry3<f64>, cap: f64) -> f64 {
        let placed = self.placed_parts(pose);
        let ob = placed
            .as_ref()
            .map_or_else(|| self.world_aabb(pose), |p| p.bounds);
        let w = &self.model.scene.workspace;
        let mut best = cap;
        for k in 0..3 {
            best = best.min(ob.mins[k] - w.mins[k]).min(w.maxs[k] - ob.maxs[k]);
        }
        if best <= 0.0 {
            return 0.0;
        }
        let obstacles = &self.model.scene.obstacles;
        let best = self
            .model
            .obstacle_index
            .nearest_first(&ob, best, |i, best| {
                self.obstacle_clearance(&obstacles[i], pose, placed.as_ref(), &ob, best)
            });
        best.max(0.0)
    }

    /// `best` lowered to the distance between the object at `pose` (its `placed` parts, its
    /// world bounds `ob`) and obstacle `o`, if that is nearer (0 when colliding).
    fn obstacle_clearance(
        &self,
        o: &Obstacle,
        pose: &Isometry3<f64>,
        placed: Option<&PlacedObject>,
        ob: &Aabb,
        mut best: f64,
    ) -> f64 {
        let op = o.pose_at(self.time);
        if aabb_gap(ob, &o.aabb_at_pose(&op)) >= best {
            return best;
        }
        if let Some((parts, tree)) = o.fixed_parts() {
            best = tree.nearest_first(ob, best, |i, best| {
                if aabb_gap(ob, &parts[i].aabb) >= best {
                    return best;
                }
                self.parts_distance(pose, placed, &o.shape.parts[i], &parts[i], best)
            });
        } else {
            for (pb, b) in o.parts_at_pose(op) {
                if aabb_gap(ob, &b.aabb) >= best {
                    continue;
                }
                best = self.parts_distance(pose, placed, pb, &b, best);
                if best <= 0.0 {
                    break;
                }
            }
        }
        if best <= 0.0 {
            return 0.0;
        }
        if let Some(s) = &o.shape.surface {
            for pa in &self.shape.parts {
                let ia = pose * pa.offset;
                let d =
                    parry3d_f64::query::distance(&ia, &*pa.shape, &op, &*s.shape).unwrap_or(0.0);
                best = best.min(d);
            }
        }
        best
    }

    /// `best` lowered to the distance between the object's parts at `pose` and one obstacle
    /// part, if any is nearer. Parts whose bounds are `best` or more away are not measured.
    fn parts_distance(
        &self,
        pose: &Isometry3<f64>,
        placed: Option<&PlacedObject>,
        pb: &ConvexPart,
        b: &PlacedPart,
        mut best: f64,
    ) -> f64 {
        for (k, pa) in self.shape.parts.iter().enumerate() {
            let ia = match placed {
                Some(p) => {
                    let gap = aabb_gap(&p.aabbs[k], &b.aabb);
                    if gap >= best {
                        continue;
                    }
                    // Two parts that fill their bounds are as far apart as the bounds.
                    if p.fills[k] && b.fills_aabb {
                        best = gap;
                        continue;
                    }
                    p.isos[k]
                }
                None => pose * pa.offset,
            };
            best = best.min(convex_distance_below(&ia, pa, &b.iso, pb, best));
        }
        best
    }

    /// The object's parts placed at `pose` (isometries and bounds), when it has at most
    /// [`PLACED_OBJECT_PARTS`] of them and at least one.
    fn placed_parts(&self, pose: &Isometry3<f64>) -> Option<PlacedObject> {
        let n = self.shape.parts.len();
        if n == 0 || n > PLACED_OBJECT_PARTS {
            return None;
        }
        let mut p = PlacedObject {
            isos: [Isometry3::identity(); PLACED_OBJECT_PARTS],
            aabbs: [Aabb::new_invalid(); PLACED_OBJECT_PARTS],
            bounds: Aabb::new_invalid(),
            fills: [false; PLACED_OBJECT_PARTS],
        };
        for (k, part) in self.shape.parts.iter().enumerate() {
            p.isos[k] = pose * part.offset;
            let pb = part.shape.compute_aabb(&p.isos[k]);
            for j in 0..3 {
                p.bounds.mins[j] = p.bounds.mins[j].min(pb.mins[j]);
                p.bounds.maxs[j] = p.bounds.maxs[j].max(pb.maxs[j]);
            }
            p.aabbs[k] = pb;
            p.fills[k] = part.box_like && axis_aligned(&p.isos[k].rotation);
        }
        Some(p)
    }

    /// True if the whole local path `a → b` is collision-free, **certified** by conservative
    /// advancement: at each checked configuration with clearance `c`, no point of the object
    /// can move more than `c` before the next one (the motion bound of the interpolation is
    /// `|Δp| + r·|Δθ|` per unit of the path parameter, `r` the object's bounding radius).
    /// A clearance at or below `epsilon` counts as a collision. The whole object's clearance
    /// at `a` comes first: when it exceeds the path's motion bound by more than `epsilon`,
    /// the path (`b` included) is free. Otherwise `b` is tested, and a path that this first
    /// step cannot certify advances pair by pair (see [`sweep`]).
    pub fn segment_free(&self, a: &Isometry3<f64>, b: &Isometry3<f64>) -> bool {
        self.segment_cost(a, b).0
    }

    /// [`Self::segment_free`], and the work units its advancement costs beyond its first
    /// ([`crate::work::SWEEP_QUERIES_PER_UNIT`] distance queries a unit).
    pub fn segment_cost(&self, a: &Isometry3<f64>, b: &Isometry3<f64>) -> (bool, u64) {
        let queries = std::cell::Cell::new(0);
        let free = self.segment_free_counted(a, b, &queries);
        (free, queries.get() / crate::work::SWEEP_QUERIES_PER_UNIT)
    }

    fn segment_free_counted(
        &self,
        a: &Isometry3<f64>,
        b: &Isometry3<f64>,
        queries: &std::cell::Cell<u64>,
    ) -> bool {
        let sweep = Sweep::new(a, b, self.radius);
        let c = self.clearance(a, sweep.len + 2.0 * self.epsilon);
        if c <= self.epsilon {
            return false;
        }
        if c > sweep.len + self.epsilon {
            return true;
        }
        self.valid(b) && (c > sweep.len || self.pairs_free(&sweep, queries))
    }
}

/// Configuration distance `|Δp| + w·|Δθ|`.
#[inline]
pub fn config_distance(a: &Isometry3<f64>, b: &Isometry3<f64>, rotation_weight: f64) -> f64 {
    let dp = (b.translation.vector - a.translation.vector).norm();
    with_rotation_term(dp, a, b, rotation_weight)
}

/// [`config_distance`] of `a` and `b` from its position term `dp` (`|Δp|`, already computed).
#[inline]
pub(crate) fn with_rotation_term(
    dp: f64,
    a: &Isometry3<f64>,
    b: &Isometry3<f64>,
    rotation_weight: f64,
) -> f64 {
    if rotation_weight == 0.0 {
        return dp;
    }
    dp + rotation_weight * a.rotation.angle_to(&b.rotation)
}

/// How orientations are sampled.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum OrientationSampling {
    /// Always this orientation.
    Fixed(UnitQuaternion<f64>),
    /// Spherical interpolation between two orientations at a uniform random fraction (one
    /// draw; the fixed orientation when both are equal).
    Between(UnitQuaternion<f64>, UnitQuaternion<f64>),
    /// A uniform turn about a world axis applied to a base orientation (for blocked
    /// segments: turning about the direction of motion, as through a passage).
    Spin {
        /// Base orientation.
        base: UnitQuaternion<f64>,
        /// Unit world axis.
        axis: nalgebra::Unit<Vector3<f64>>,
    },
    /// Uniform over SO(3).
    Uniform,
}

/// The space sampled by a planner: a position region and an orientation law.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleSpace {
    /// Positions are uniform in this box, unless `parts` is given.
    pub region: Region,
    /// The boxes of a place that is a union of boxes (an L-shaped room, a corridor network):
    /// positions are uniform in their union, each box drawn in proportion to its volume, so
    /// that a search in a long, thin place does not spend its samples in the rooms its
    /// bounding box takes in. Empty: `region` alone (one draw fewer).
    pub parts: Vec<Region>,
    /// Orientation law.
    pub orientation: OrientationSampling,
}

/// A uniformly random rotation (Shoemake's method, three uniforms).
pub fn uniform_rotation(rng: &mut SeededRng) -> UnitQuaternion<f64> {
    let (u1, u2, u3) = (rng.next_f64(), rng.next_f64(), rng.next_f64());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    UnitQuaternion::new_normalize(Quaternion::new(
        b * libm::cos(tau * u3),
        a * libm::sin(tau * u2),
        a * libm::cos(tau * u2),
        b * libm::sin(tau * u3),
    ))
}

impl SampleSpace {
    /// Draws one configuration (the caller counts it).
    pub fn sample(&self, rng: &mut SeededRng) -> Isometry3<f64> {
        let r = self.position_box(rng);
        let p = Vector3::new(
            rng.range(r.min[0], r.max[0]),
            rng.range(r.min[1], r.max[1]),
            rng.range(r.min[2], r.max[2]),
        );
        let q = match self.orientation {
            OrientationSampling::Fixed(q) => q,
            OrientationSampling::Between(a, b) => {
                let t = rng.next_f64();
                a.try_slerp(&b, t, 1e-9).unwrap_or(a)
            }
            OrientationSampling::Spin { base, axis } => {
                UnitQuaternion::from_axis_angle(
                    &axis,
                    rng.range(-std::f64::consts::PI, std::f64::consts::PI),
                ) * base
            }
            OrientationSampling::Uniform => uniform_rotation(rng),
        };
        Isometry3::from_parts(Translation3::from(p), q)
    }

    /// The box the next position is drawn in: `region`, or one of `parts` by volume.
    fn position_box(&self, rng: &mut SeededRng) -> &Region {
        let total: f64 = self.parts.iter().map(Region::volume).sum();
        if total.is_nan() || total <= 0.0 {
            return &self.region;
        }
        let mut t = rng.next_f64() * total;
        for p in &self.parts {
            if t < p.volume() {
                return p;
            }
            t -= p.volume();
        }
        self.parts.last().unwrap_or(&self.region)
    }
}

/// A milestone configuration inside a border.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BorderMilestone {
    /// The configuration.
    pub pose: Isometry3<f64>,
    /// True when the budget ran out and the border centre was taken although it collides.
    pub colliding: bool,
    /// Random configurations drawn.
    pub samples: u64,
}

/// Finds a collision-free milestone inside `border`, keeping `orientation`.
///
/// The border centre is tried first (a deterministic candidate, not a random one). Then up
/// to `budget` configurations are drawn uniformly in the border region: the first half keep
/// `orientation` (orientation matters for shaped holes), the second half also draw a uniform
/// orientation. When none is free the paper's relaxation applies: the centre is returned
/// with `colliding: true`.
pub fn border_milestone(
    checker: &CollisionChecker<'_>,
    border: &Border,
    orientation: UnitQuaternion<f64>,
    budget: u32,
    rng: &mut SeededRng,
) -> BorderMilestone {
    let mut search = MilestoneSearch::new(border, orientation, budget);
    let found = search.run(checker, &mut Work::unbounded(), rng);
    found.unwrap_or_else(|| unreachable!("an unbounded search ends"))
}

/// The result of an RRT run.
#[derive(Clone, Debug, PartialEq)]
pub struct RrtOutcome {
    /// The path from start to goal (both included), if one was found.
    pub path: Option<Vec<Isometry3<f64>>>,
    /// Random configurations drawn.
    pub samples: u64,
    /// The tree(s), when asked for.
    pub trees: Vec<RrtTree>,
}

/// A tree: its configurations live in an exact nearest-neighbour index
/// ([`crate::nearest_neighbour`]), node `i` being the index's configuration `i`.
struct Tree {
    parents: Vec<u32>,
    index: NearestIndex,
    w: f64,
}

impl Tree {
    fn new(root: Isometry3<f64>, w: f64) -> Self {
        let mut t = Tree {
            parents: Vec::new(),
            index: NearestIndex::new(w),
            w,
        };
        t.push(root, u32::MAX);
        t
    }

    fn push(&mut self, pose: Isometry3<f64>, parent: u32) -> u32 {
        self.parents.push(parent);
        self.index.push(pose)
    }

    /// Units of the index rebuild the next [`Self::push`] triggers.
    fn push_units(&self) -> u64 {
        crate::work::rebuild_units(self.index.rebuilt_by_next_push())
    }

    fn pose(&self, i: u32) -> Isometry3<f64> {
        *self.index.pose(i)
    }

    fn nearest(&self, q: &Isometry3<f64>) -> u32 {
        self.index.nearest(q).unwrap_or(0)
    }

    fn path_to_root(&self, mut i: u32) -> Vec<Isometry3<f64>> {
        let mut out = Vec::new();
        while i != u32::MAX {
            out.push(self.pose(i));
            i = self.parents[i as usize];
        }
        out
    }

    fn display(&self, step: Option<usize>) -> RrtTree {
        RrtTree {
            step,
            vertices: (0..self.parents.len() as u32)
                .map(|i| {
                    let v = self.pose(i).translation.vector;
                    [v.x, v.y, v.z]
                })
                .collect(),
            edges: self
                .parents
                .iter()
                .enumerate()
                .filter(|(_, p)| **p != u32::MAX)
                .map(|(i, p)| (*p, i as u32))
                .collect(),
        }
    }
}

/// `from` moved toward `to` by at most `step` (configuration distance).
fn steer(from: &Isometry3<f64>, to: &Isometry3<f64>, step: f64, w: f64) -> Isometry3<f64> {
    let d = config_distance(from, to, w);
    if d <= step {
        *to
    } else {
        interpolate(from, to, step / d)
    }
}

/// Goal-biased RRT from `start` to `goal`, sampling `space`, at most `max_samples` random
/// configurations. Every iteration draws one sample (the goal with probability `goal_bias`).
pub fn rrt(
    checker: &CollisionChecker<'_>,
    space: &SampleSpace,
    start: &Isometry3<f64>,
    goal: &Isometry3<f64>,
    cfg: &RrtConfig,
    max_samples: u64,
    rng: &mut SeededRng,
) -> RrtOutcome {
    // No direct start–goal shortcut before sampling: like the paper's RRT, the tree grows
    // from the start by random (goal-biased) samples, so random configurations are counted
    // the same way in a cluttered place and in the RRT-only baseline.
    let mut search = RrtSearch::new(start, goal, cfg, max_samples);
    search.run(checker, space, cfg, &mut Work::unbounded(), rng);
    search.into_outcome(cfg)
}

enum Extend {
    Trapped,
    Advanced(u32),
    Reached(u32),
}

/// One step of `tree` toward `q`: its nearest-neighbour query and its insertion were charged
/// by the caller; its local-path test's advancement is charged here, after it.
fn extend(
    checker: &CollisionChecker<'_>,
    tree: &mut Tree,
    q: &Isometry3<f64>,
    step: f64,
    work: &mut Work,
) -> Extend {
    let near = tree.nearest(q);
    let q_near = tree.pose(near);
    let q_new = steer(&q_near, q, step, tree.w);
    let (free, after) = checker.segment_cost(&q_near, &q_new);
    work.charge_after(after);
    if !free {
        return Extend::Trapped;
    }
    let id = tree.push(q_new, near);
    if config_distance(&q_new, q, tree.w) < 1e-12 {
        Extend::Reached(id)
    } else {
        Extend::Advanced(id)
    }
}

/// RRT-Connect (Kuffner & LaValle 2000): two trees, one grown from the start and one from the
/// goal, take turns: the active tree is extended one step toward a uniform random
/// configuration (no goal bias: the other tree is the target), then the other tree is
/// extended greedily toward the new vertex until it reaches it (a path) or is trapped. Each
/// random configuration counts as one sample, at most `max_samples`.
pub fn rrt_connect(
    checker: &CollisionChecker<'_>,
    space: &SampleSpace,
    start: &Isometry3<f64>,
    goal: &Isometry3<f64>,
    cfg: &RrtConfig,
    max_samples: u64,
    rng: &mut SeededRng,
) -> RrtOutcome {
    // No direct start–goal shortcut before sampling: as in `rrt`, a path is only found by
    // growing the trees from random configurations (the connecting tree grows toward the
    // other tree's new vertex, which draws no sample), so random configurations are counted
    // the same way in a cluttered place and in the RRT-only baseline.
    let mut search = ConnectSearch::new(start, goal, cfg, max_samples);
    search.run(checker, space, cfg, &mut Work::unbounded(), rng);
    search.into_outcome(cfg)
}

/// Greedy deterministic shortcutting: from each kept waypoint, jump to the farthest later
/// waypoint reachable by a collision-free local path.
pub fn shortcut(checker: &CollisionChecker<'_>, path: &[Isometry3<f64>]) -> Vec<Isometry3<f64>> {
    let mut search = ShortcutSearch::new(path.to_vec());
    let out = search.run(checker, &mut Work::unbounded());
    out.unwrap_or_else(|| unreachable!("an unbounded shortcut ends"))
}
