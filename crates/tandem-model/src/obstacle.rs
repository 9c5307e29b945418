//! Obstacles of the geometric layer (the paper's *Obstacle* / *Environment obstacle*): a shape,
//! a base pose, and for moving obstacles a deterministic motion driven by session time.

use crate::ids::ObstacleId;
use crate::part_tree::PartTree;
use crate::pose::interpolate;
use crate::shape::{ConvexPart, PlacedPart, Shape, aabb_overlap};
use nalgebra::Isometry3;
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::shape::SharedShape;
use serde::{Deserialize, Serialize};

/// A deterministic motion of a moving obstacle.
#[derive(Clone, Debug, PartialEq)]
pub enum Motion {
    /// Back and forth between `from` and `to`, a full cycle every `period` seconds, with a
    /// smooth (cosine) profile: `s(t) = (1 - cos(2π (t/period + phase))) / 2`.
    BackAndForth {
        /// Pose at `s = 0` (the obstacle's scene pose).
        from: Isometry3<f64>,
        /// Pose at `s = 1`.
        to: Isometry3<f64>,
        /// Seconds per full cycle (> 0).
        period: f64,
        /// Phase offset as a fraction of the period, in `[0, 1)`.
        phase: f64,
    },
}

impl Motion {
    /// Pose at session time `t` (seconds).
    pub fn pose_at(&self, t: f64) -> Isometry3<f64> {
        match self {
            Motion::BackAndForth {
                from,
                to,
                period,
                phase,
            } => {
                let s = 0.5 * (1.0 - libm::cos(std::f64::consts::TAU * (t / period + phase)));
                interpolate(from, to, s)
            }
        }
    }
}

/// Whether an obstacle is part of the static map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleKind {
    /// Never moves; used to identify places.
    Fixed,
    /// Moves with a [`Motion`]; excluded from place identification, marks places cluttered.
    Moving,
}

/// An obstacle of the scene.
#[derive(Clone, Debug)]
pub struct Obstacle {
    /// Its id (scene order).
    pub id: ObstacleId,
    /// Its name in the scene file.
    pub name: String,
    /// Collision geometry in the obstacle frame.
    pub shape: Shape,
    /// Pose of a fixed obstacle, or pose at `s = 0` of a moving one.
    pub pose: Isometry3<f64>,
    /// Motion of a moving obstacle.
    pub motion: Option<Motion>,
    /// Swept volume over the whole motion (moving obstacles), world frame.
    pub sweep: Option<Shape>,
    /// World placement of every convex part of a fixed obstacle, computed once by
    /// [`Obstacle::new`] (empty for a moving obstacle, whose parts are placed per query).
    placed: Vec<PlacedPart>,
    /// World bounds of a fixed obstacle (the local bounds transformed by its pose), computed
    /// once; unused for a moving one.
    fixed_aabb: Aabb,
    /// The tree over `placed` (empty for a moving obstacle).
    part_tree: PartTree,
}

impl Obstacle {
    /// An obstacle; the world bounds of a fixed obstacle's parts are computed here once, so
    /// that collision queries against it never recompute them (a pierced wall has dozens of
    /// parts, and computing a convex part's bounds walks all its vertices).
    pub fn new(
        id: ObstacleId,
        name: String,
        shape: Shape,
        pose: Isometry3<f64>,
        motion: Option<Motion>,
        sweep: Option<Shape>,
    ) -> Self {
        let placed = if motion.is_none() {
            shape
                .parts
                .iter()
                .map(|p| PlacedPart::new(p, &pose))
                .collect()
        } else {
            Vec::new()
        };
        let fixed_aabb = shape.local_aabb.transform_by(&pose);
        let boxes: Vec<Aabb> = placed.iter().map(|p: &PlacedPart| p.aabb).collect();
        let part_tree = PartTree::new(&boxes);
        Self {
            id,
            name,
            shape,
            pose,
            motion,
            sweep,
            placed,
            fixed_aabb,
            part_tree,
        }
    }

    /// The obstacle's convex parts with their world placement at session time `t`: the
    /// cached placement for a fixed obstacle, computed on the fly for a moving one. No
    /// allocation.
    #[inline]
    pub fn parts_at(&self, t: f64) -> impl Iterator<Item = (&ConvexPart, PlacedPart)> + '_ {
        self.parts_at_pose(self.pose_at(t))
    }

    /// A fixed obstacle's parts with their world placement, and the tree over them (`None`
    /// for a moving obstacle, whose parts move).
    pub fn fixed_parts(&self) -> Option<(&[PlacedPart], &PartTree)> {
        (self.motion.is_none()).then_some((self.placed.as_slice(), &self.part_tree))
    }

    /// [`Self::parts_at`] with the obstacle's pose at that time ([`Self::pose_at`]) already
    /// computed.
    pub fn parts_at_pose(
        &self,
        pose: Isometry3<f64>,
    ) -> impl Iterator<Item = (&ConvexPart, PlacedPart)> + '_ {
        self.shape
            .parts
            .iter()
            .enumerate()
            .map(move |(i, p)| match self.placed.get(i) {
                Some(pp) => (p, *pp),
                None => (p, PlacedPart::new(p, &pose)),
            })
    }

    /// True if `shape` at `pose` intersects the obstacle at session time `t` (exact test on
    /// convex parts whose world bounds overlap, and on the surface mesh if any). Same answer
    /// as [`Shape::intersects`], without allocation and with the fixed parts' bounds cached.
    pub fn intersects_at(&self, t: f64, shape: &Shape, pose: &Isometry3<f64>) -> bool {
        let op = self.pose_at(t);
        let wo = self.aabb_at_pose(&op);
        let ws = shape.local_aabb.transform_by(pose);
        if !aabb_overlap(&wo, &ws) {
            return false;
        }
        shape.intersects_placed(pose, &wo, || self.parts_at_pose(op))
            || self
                .shape
                .surface
                .as_ref()
                .is_some_and(|s| shape.intersects_surface(pose, &op, s))
    }

    /// Fixed or moving.
    pub fn kind(&self) -> ObstacleKind {
        if self.motion.is_some() {
            ObstacleKind::Moving
        } else {
            ObstacleKind::Fixed
        }
    }

    /// Pose at session time `t`.
    pub fn pose_at(&self, t: f64) -> Isometry3<f64> {
        match &self.motion {
            Some(m) => m.pose_at(t),
            None => self.pose,
        }
    }

    /// World bounds at time `t`.
    pub fn aabb_at(&self, t: f64) -> Aabb {
        match &self.motion {
            Some(m) => self.shape.local_aabb.transform_by(&m.pose_at(t)),
            None => self.fixed_aabb,
        }
    }

    /// [`Self::aabb_at`] with the obstacle's pose at that time ([`Self::pose_at`]) already
    /// computed.
    pub fn aabb_at_pose(&self, pose: &Isometry3<f64>) -> Aabb {
        match &self.motion {
            Some(_) => self.shape.local_aabb.transform_by(pose),
            None => self.fixed_aabb,
        }
    }
}

/// The obstacles of a scene for queries near a box: the moving ones, and a tree over the
/// fixed ones' world bounds, so that a query visits only the fixed obstacles near it (a
/// generated building floor has thousands).
#[derive(Clone, Debug, Default)]
pub struct ObstacleIndex {
    /// Scene indices of the fixed obstacles: the tree's part `i` is obstacle `fixed[i]`.
    fixed: Vec<u32>,
    /// Scene indices of the moving obstacles.
    moving: Vec<u32>,
    /// The tree over the fixed obstacles' world bounds.
    tree: PartTree,
}

impl ObstacleIndex {
    /// The index of `obstacles` (a scene's, in scene order).
    pub fn new(obstacles: &[Obstacle]) -> Self {
        let (mut fixed, mut moving) = (Vec::new(), Vec::new());
        for (i, o) in obstacles.iter().enumerate() {
            if o.motion.is_some() {
                moving.push(i as u32);
            } else {
                fixed.push(i as u32);
            }
        }
        let boxes: Vec<Aabb> = fixed
            .iter()
            .map(|&i| obstacles[i as usize].fixed_aabb)
            .collect();
        Self {
            tree: PartTree::new(&boxes),
            fixed,
            moving,
        }
    }

    /// Visits every moving obstacle, then, nearest first, every fixed obstacle whose bounds
    /// are less than `best` away from `target`: `visit(scene index, best)` returns the new
    /// `best` (never larger). Stops early when `best` reaches 0. Returns the final `best`.
    pub fn nearest_first(
        &self,
        target: &Aabb,
        mut best: f64,
        mut visit: impl FnMut(usize, f64) -> f64,
    ) -> f64 {
        for &i in &self.moving {
            best = visit(i as usize, best);
            if best <= 0.0 {
                return best;
            }
        }
        self.tree
            .nearest_first(target, best, |i, best| visit(self.fixed[i] as usize, best))
    }
}

/// Number of interpolation segments used to hull a rotating motion's sweep.
const SWEEP_SEGMENTS: usize = 8;

/// The volume swept by `shape` along `motion`, as a world-frame shape made of convex hulls of
/// consecutive placements of each convex part (exact for translations; for rotations a close
/// approximation from [`SWEEP_SEGMENTS`] segments).
pub fn sweep_volume(shape: &Shape, motion: &Motion) -> Option<Shape> {
    let Motion::BackAndForth { from, to, .. } = motion;
    let rotates = from.rotation.angle_to(&to.rotation) > 1e-12;
    let segs = if rotates { SWEEP_SEGMENTS } else { 1 };
    let poses: Vec<Isometry3<f64>> = (0..=segs)
        .map(|k| interpolate(from, to, k as f64 / segs as f64))
        .collect();
    let mut parts = Vec::new();
    let mut all_points = Vec::new();
    let mut sources: Vec<Vec<nalgebra::Point3<f64>>> =
        shape.parts.iter().map(|p| p.points.clone()).collect();
    if let Some(s) = &shape.surface {
        sources.push(
            s.mesh
                .vertices
                .iter()
                .map(|v| nalgebra::Point3::new(v[0], v[1], v[2]))
                .collect(),
        );
    }
    for pts in &sources {
        for w in poses.windows(2) {
            let hull_pts: Vec<_> = pts
                .iter()
                .map(|p| w[0] * p)
                .chain(pts.iter().map(|p| w[1] * p))
                .collect();
            let sh = SharedShape::convex_hull(&hull_pts)?;
            all_points.extend(hull_pts.iter().copied());
            parts.push(ConvexPart {
                shape: sh,
                offset: Isometry3::identity(),
                points: hull_pts,
                local_box: None,
                box_like: false,
            });
        }
    }
    let mut aabb = Aabb::new_invalid();
    for p in &all_points {
        aabb.take_point(*p);
    }
    Some(Shape {
        kind: format!("sweep of {}", shape.kind),
        parts,
        surface: None,
        local_aabb: aabb,
        profile: None,
        depth: None,
        holes: Vec::new(),
    })
}
