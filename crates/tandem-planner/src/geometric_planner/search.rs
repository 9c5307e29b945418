//! The searches of the fine planning in slices: each is a state kept between calls and a
//! `run` that iterates while the [`Work`] budget has the units its next iteration may need,
//! then returns, to be called again with a new budget. The iterations, their order and their
//! draws from the random generator are those of the one-go functions
//! ([`super::border_milestone`], [`super::rrt`], [`super::rrt_connect`], [`super::shortcut`],
//! which are these searches run with an unbounded budget), so a search cut into slices
//! computes bit for bit what it computes in one go. Each collision query is one unit (a
//! local-path test's advancement charged after it, see [`crate::work`]).

use super::{
    BorderMilestone, CollisionChecker, Extend, OrientationSampling, RrtOutcome, SampleSpace, Tree,
    config_distance, extend, steer,
};
use crate::config::RrtConfig;
use crate::work::{Work, nearest_units};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use tandem_model::Border;
use tandem_model::{Region, SeededRng};

/// A border milestone being looked for (see [`super::border_milestone`]).
#[derive(Clone, Debug)]
pub struct MilestoneSearch {
    centre: Isometry3<f64>,
    orientation: UnitQuaternion<f64>,
    region: Region,
    budget: u32,
    centre_tested: bool,
    drawn: u32,
    found: Option<BorderMilestone>,
}

impl MilestoneSearch {
    /// A search inside `border` keeping `orientation`, at most `budget` random draws.
    pub fn new(border: &Border, orientation: UnitQuaternion<f64>, budget: u32) -> Self {
        Self {
            centre: Isometry3::from_parts(
                Translation3::from(Vector3::from(border.center)),
                orientation,
            ),
            orientation,
            region: border.region,
            budget,
            centre_tested: false,
            drawn: 0,
            found: None,
        }
    }

    /// Tests candidates (one unit each) while `work` allows; the milestone once found or
    /// relaxed, `None` while the search goes on.
    pub fn run(
        &mut self,
        checker: &CollisionChecker<'_>,
        work: &mut Work,
        rng: &mut SeededRng,
    ) -> Option<BorderMilestone> {
        loop {
            if let Some(found) = self.found {
                return Some(found);
            }
            if self.centre_tested && self.drawn >= self.budget {
                self.found = Some(self.relaxed());
                continue;
            }
            if !work.has(1) {
                return None;
            }
            work.charge(1);
            if !self.centre_tested {
                self.centre_tested = true;
                if checker.valid(&self.centre) {
                    self.found = Some(self.at(self.centre));
                }
                continue;
            }
            let orientation = if self.drawn < self.budget.div_ceil(2) {
                OrientationSampling::Fixed(self.orientation)
            } else {
                OrientationSampling::Uniform
            };
            let space = SampleSpace {
                region: self.region,
                parts: Vec::new(),
                orientation,
            };
            let q = space.sample(rng);
            self.drawn += 1;
            if checker.valid(&q) {
                self.found = Some(self.at(q));
            }
        }
    }

    fn at(&self, pose: Isometry3<f64>) -> BorderMilestone {
        BorderMilestone {
            pose,
            colliding: false,
            samples: u64::from(self.drawn),
        }
    }

    fn relaxed(&self) -> BorderMilestone {
        BorderMilestone {
            pose: self.centre,
            colliding: true,
            samples: u64::from(self.budget),
        }
    }
}

/// A goal-biased RRT being grown (see [`super::rrt`]).
pub struct RrtSearch {
    tree: Tree,
    goal: Isometry3<f64>,
    samples: u64,
    max_samples: u64,
    path: Option<Vec<Isometry3<f64>>>,
}

impl RrtSearch {
    /// Units one iteration may need besides its nearest-neighbour query
    /// ([`crate::work::nearest_units`]) and its insertion's index rebuild
    /// ([`crate::work::rebuild_units`]): the extension and the test of the path to the goal
    /// (their advancement is charged after them).
    pub const ITERATION_UNITS: u64 = 2;

    /// A tree rooted at `start`, toward `goal`, at most `max_samples` random configurations.
    pub fn new(start: &Isometry3<f64>, goal: &Isometry3<f64>, cfg: &RrtConfig, max: u64) -> Self {
        Self {
            tree: Tree::new(*start, cfg.rotation_weight),
            goal: *goal,
            samples: 0,
            max_samples: max,
            path: None,
        }
    }

    /// True once a path is found or the cap reached.
    pub fn finished(&self) -> bool {
        self.path.is_some() || self.samples >= self.max_samples
    }

    /// Iterates while `work` affords an iteration; true once finished.
    pub fn run(
        &mut self,
        checker: &CollisionChecker<'_>,
        space: &SampleSpace,
        cfg: &RrtConfig,
        work: &mut Work,
        rng: &mut SeededRng,
    ) -> bool {
        let w = cfg.rotation_weight;
        loop {
            let nearest = nearest_units(self.tree.parents.len());
            let push = self.tree.push_units();
            if self.finished() || !work.affords(Self::ITERATION_UNITS + nearest + push) {
                break;
            }
            work.charge(nearest);
            self.samples += 1;
            let q_rand = if rng.next_f64() < cfg.goal_bias {
                self.goal
            } else {
                space.sample(rng)
            };
            let near = self.tree.nearest(&q_rand);
            let q_near = self.tree.pose(near);
            let q_new = steer(&q_near, &q_rand, cfg.step_size, w);
            work.charge(1);
            let (free, after) = checker.segment_cost(&q_near, &q_new);
            work.charge_after(after);
            if !free {
                continue;
            }
            work.charge(push);
            let id = self.tree.push(q_new, near);
            if config_distance(&q_new, &self.goal, w) <= cfg.step_size {
                work.charge(1);
                let (free, after) = checker.segment_cost(&q_new, &self.goal);
                work.charge_after(after);
                if free {
                    let mut p = self.tree.path_to_root(id);
                    p.reverse();
                    p.push(self.goal);
                    self.path = Some(p);
                }
            }
        }
        self.finished()
    }

    /// What the search found, its draws and (when `cfg.keep_trees`) its tree.
    pub fn into_outcome(self, cfg: &RrtConfig) -> RrtOutcome {
        RrtOutcome {
            trees: if cfg.keep_trees {
                vec![self.tree.display(None)]
            } else {
                Vec::new()
            },
            path: self.path,
            samples: self.samples,
        }
    }
}

/// RRT-Connect being grown (see [`super::rrt_connect`]); the greedy connection of the other
/// tree is cut into its extensions.
pub struct ConnectSearch {
    a: Tree,
    b: Tree,
    a_is_start: bool,
    samples: u64,
    max_samples: u64,
    /// The other tree is being extended toward this new vertex of `a` (its index, its pose).
    connecting: Option<(u32, Isometry3<f64>)>,
    path: Option<Vec<Isometry3<f64>>>,
}

impl ConnectSearch {
    /// Trees rooted at `start` and `goal`, at most `max_samples` random configurations.
    pub fn new(start: &Isometry3<f64>, goal: &Isometry3<f64>, cfg: &RrtConfig, max: u64) -> Self {
        let w = cfg.rotation_weight;
        Self {
            a: Tree::new(*start, w),
            b: Tree::new(*goal, w),
            a_is_start: true,
            samples: 0,
            max_samples: max,
            connecting: None,
            path: None,
        }
    }

    /// True once a path is found or the cap reached (and the last connection ended).
    pub fn finished(&self) -> bool {
        self.path.is_some() || (self.connecting.is_none() && self.samples >= self.max_samples)
    }

    /// Extends one tree by one step (one unit, its nearest-neighbour query and its insertion's
    /// index rebuild; the advancement of its local-path test after it) at a time
    /// while `work` affords it; true once finished.
    pub fn run(
        &mut self,
        checker: &CollisionChecker<'_>,
        space: &SampleSpace,
        cfg: &RrtConfig,
        work: &mut Work,
        rng: &mut SeededRng,
    ) -> bool {
        loop {
            let tree = if self.connecting.is_some() {
                &self.b
            } else {
                &self.a
            };
            let units = 1 + nearest_units(tree.parents.len()) + tree.push_units();
            if self.finished() || !work.affords(units) {
                break;
            }
            work.charge(units);
            match self.connecting {
                Some((ia, target)) => {
                    match extend(checker, &mut self.b, &target, cfg.step_size, work) {
                        Extend::Advanced(_) => {}
                        Extend::Trapped => {
                            self.connecting = None;
                            self.swap();
                        }
                        Extend::Reached(ib) => {
                            self.connecting = None;
                            self.join(ia, ib);
                        }
                    }
                }
                None => {
                    self.samples += 1;
                    let q_rand = space.sample(rng);
                    match extend(checker, &mut self.a, &q_rand, cfg.step_size, work) {
                        Extend::Advanced(ia) | Extend::Reached(ia) => {
                            self.connecting = Some((ia, self.a.pose(ia)));
                        }
                        Extend::Trapped => self.swap(),
                    }
                }
            }
        }
        self.finished()
    }

    fn swap(&mut self) {
        std::mem::swap(&mut self.a, &mut self.b);
        self.a_is_start = !self.a_is_start;
    }

    /// The path through `a`'s vertex `ia` and `b`'s vertex `ib` (the same configuration).
    fn join(&mut self, ia: u32, ib: u32) {
        let mut pa = self.a.path_to_root(ia);
        pa.reverse();
        let pb = self.b.path_to_root(ib);
        // pb starts with the shared configuration; skip it.
        pa.extend(pb.into_iter().skip(1));
        if !self.a_is_start {
            pa.reverse();
        }
        self.path = Some(pa);
    }

    /// What the search found, its draws and (when `cfg.keep_trees`) its trees.
    pub fn into_outcome(self, cfg: &RrtConfig) -> RrtOutcome {
        let trees = if cfg.keep_trees {
            let (s, g) = if self.a_is_start {
                (&self.a, &self.b)
            } else {
                (&self.b, &self.a)
            };
            vec![s.display(None), g.display(None)]
        } else {
            Vec::new()
        };
        RrtOutcome {
            path: self.path,
            samples: self.samples,
            trees,
        }
    }
}

/// A path being shortcut (see [`super::shortcut`]).
#[derive(Clone, Debug)]
pub struct ShortcutSearch {
    path: Vec<Isometry3<f64>>,
    out: Vec<Isometry3<f64>>,
    /// The last kept waypoint and the later one being tried from it.
    i: usize,
    j: usize,
}

impl ShortcutSearch {
    /// Shortcutting `path`.
    pub fn new(path: Vec<Isometry3<f64>>) -> Self {
        let last = path.len().saturating_sub(1);
        let out = path.first().copied().into_iter().collect();
        Self {
            path,
            out,
            i: 0,
            j: last,
        }
    }

    /// Tests jumps (one unit each) while `work` allows; the shortcut path once done.
    pub fn run(
        &mut self,
        checker: &CollisionChecker<'_>,
        work: &mut Work,
    ) -> Option<Vec<Isometry3<f64>>> {
        if self.path.len() <= 2 {
            return Some(std::mem::take(&mut self.path));
        }
        let last = self.path.len() - 1;
        while self.i < last {
            let (i, j) = (self.i, self.j);
            let jump = if j > i + 1 {
                if !work.has(1) {
                    return None;
                }
                work.charge(1);
                let (free, after) = checker.segment_cost(&self.path[i], &self.path[j]);
                work.charge_after(after);
                free
            } else {
                true
            };
            if jump {
                self.out.push(self.path[j]);
                self.i = j;
                self.j = last;
            } else {
                self.j -= 1;
            }
        }
        Some(std::mem::take(&mut self.out))
    }
}
