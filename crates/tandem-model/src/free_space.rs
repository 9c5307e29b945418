//! The *Free space* of the geometric layer: an octree decomposition of the workspace whose
//! leaves (*Geometric cells*) are classified free, occupied by a fixed obstacle, or occupied
//! only by moving obstacles over their whole sweep (paper §4.2).
//!
//! A cell is split while it is mixed (touches an obstacle or a sweep without being wholly
//! inside one convex part or closed mesh) and larger than the minimum cell; a minimum-size
//! cell that touches an obstacle is occupied. Cells wholly inside a fixed obstacle's convex
//! part or closed mesh stop early.
//!
//! A closed mesh is a solid: a cell that its surface does not cross is wholly inside or
//! wholly outside it, and one point-in-mesh query on the cell's centre decides; so only the
//! cells crossing the surface are split, which keeps meshes of 10⁵–10⁶ triangles fast. An
//! open mesh is a surface: only the cells it crosses are occupied.
//!
//! Obstacles are split once into world-placed convex parts with their bounds; a cell tests
//! only the parts that touched its parent, bounds first, and parts that are axis-aligned
//! boxes (walls, sweeps of boxes) are tested box against box without parry.

use crate::obstacle::Obstacle;
use crate::shape::{Shape, SurfaceMesh, aabb_overlap, aabb_overlap_strict};
use nalgebra::{Isometry3, Point3, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::shape::{Cuboid, SharedShape};
use serde::{Deserialize, Serialize};
use std::cell::Cell;
use std::ops::Range;

/// Class of a geometric cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CellClass {
    /// No obstacle, moving or fixed, ever touches it.
    Free,
    /// Touches a fixed obstacle.
    Fixed,
    /// Touches only the sweep of moving obstacles.
    Moving,
}

/// A leaf of the octree.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeometricCell {
    /// Bounds.
    pub aabb: Aabb,
    /// Class.
    pub class: CellClass,
    /// Depth in the tree (root = 0).
    pub depth: u8,
}

#[derive(Clone, Debug)]
enum Node {
    Leaf(u32),
    Inner(u32), // index of the first of 8 children in `nodes`
}

/// Leaf counts per class.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CellCounts {
    /// Free leaves.
    pub free: usize,
    /// Leaves touching a fixed obstacle.
    pub fixed: usize,
    /// Leaves touching only moving sweeps.
    pub moving: usize,
}

/// The octree.
#[derive(Clone, Debug)]
pub struct FreeSpace {
    root: Aabb,
    max_depth: u8,
    /// Depth at which each axis reaches the minimum cell size.
    depths: [u8; 3],
    /// The tree; a node's box is not stored but derived from the root on the way down
    /// ([`child_box`]), which halves the memory a build touches.
    nodes: Vec<Node>,
    leaves: Vec<GeometricCell>,
}

/// Index of a leaf in [`FreeSpace::leaves`].
pub type CellIndex = usize;

/// Most halvings of one axis (1024 cells a side).
pub const MAX_DEPTH: u8 = 10;

impl FreeSpace {
    /// Decomposes `workspace` against `obstacles` down to cells no larger than `min_cell`.
    ///
    /// Each axis is halved only until its cells are no larger than `min_cell` (at most
    /// [`MAX_DEPTH`] times), so a flat workspace (a building floor, 60 × 40 × 3 m) gets
    /// near-cubic cells instead of cells 20 times thinner in z than in x. A node is split
    /// along the axes still above their depth: 8 children in a cubic workspace (the classic
    /// octree), 4 or 2 once an axis is done.
    pub fn build(workspace: &Aabb, obstacles: &[Obstacle], min_cell: f64) -> Self {
        let ext = workspace.extents();
        let depths = [0, 1, 2].map(|i| {
            let mut d = 0u8;
            while ext[i] / f64::from(1u32 << d) > min_cell + 1e-12 && d < MAX_DEPTH {
                d += 1;
            }
            d
        });
        let max_depth = depths.iter().copied().max().unwrap_or(0);
        let mut fs = FreeSpace {
            root: *workspace,
            max_depth,
            depths,
            nodes: vec![Node::Leaf(0)],
            leaves: Vec::new(),
        };
        let mut fixed = Vec::new();
        let mut moving = Vec::new();
        for o in obstacles {
            match (&o.motion, &o.sweep) {
                (None, _) => prepare(&o.shape, &o.pose, &mut fixed),
                (Some(_), Some(sweep)) => prepare(sweep, &Isometry3::identity(), &mut moving),
                (Some(_), None) => {}
            }
        }
        let mut stack = Candidates {
            fixed: (0..fixed.len()).collect(),
            moving: (0..moving.len()).collect(),
        };
        let parts = Parts {
            fixed: &fixed,
            moving: &moving,
        };
        let all = (0..fixed.len(), 0..moving.len());
        fs.split(0, *workspace, 0, &parts, &mut stack, all);
        fs
    }

    /// Classifies node `node` at `depth` against the candidate parts `cand` (ranges of
    /// `stack`: the parts that touched its parent) and splits it if it is mixed. The parts
    /// touching this node are pushed on `stack` for its children and popped after them, so the
    /// recursion allocates nothing per node.
    fn split(
        &mut self,
        node: usize,
        aabb: Aabb,
        depth: u8,
        parts: &Parts<'_, '_>,
        stack: &mut Candidates,
        cand: (Range<usize>, Range<usize>),
    ) {
        // Cells are tested slightly shrunk so that cells merely touching an obstacle's face
        // (sharing a boundary plane) count as free.
        let probe = shrink(&aabb, 1e-9);
        let marks = (stack.fixed.len(), stack.moving.len());
        let f_hit = push_hits(&mut stack.fixed, cand.0, parts.fixed, &probe);
        let mut m_hit = marks.1..marks.1;
        let class = if !f_hit.is_empty() {
            if depth >= self.max_depth
                || stack.fixed[f_hit.clone()]
                    .iter()
                    .any(|&i| parts.fixed[i].contains(&aabb))
            {
                Some(CellClass::Fixed)
            } else {
                m_hit = push_hits(&mut stack.moving, cand.1, parts.moving, &probe);
                None
            }
        } else {
            m_hit = push_hits(&mut stack.moving, cand.1, parts.moving, &probe);
            if m_hit.is_empty() {
                Some(CellClass::Free)
            } else if depth >= self.max_depth
                || stack.moving[m_hit.clone()]
                    .iter()
                    .any(|&i| parts.moving[i].contains(&aabb))
            {
                Some(CellClass::Moving)
            } else {
                None
            }
        };
        if let Some(class) = class {
            let li = self.leaves.len() as u32;
            self.leaves.push(GeometricCell { aabb, class, depth });
            self.nodes[node] = Node::Leaf(li);
        } else {
            self.split_children(node, &aabb, depth, parts, stack, (f_hit, m_hit));
        }
        stack.fixed.truncate(marks.0);
        stack.moving.truncate(marks.1);
    }

    /// Splits mixed node `node` into its children and classifies each.
    fn split_children(
        &mut self,
        node: usize,
        aabb: &Aabb,
        depth: u8,
        parts: &Parts<'_, '_>,
        stack: &mut Candidates,
        hits: (Range<usize>, Range<usize>),
    ) {
        let first = self.nodes.len() as u32;
        self.nodes[node] = Node::Inner(first);
        let (axes, count) = self.split_axes(depth);
        let axes = &axes[..count];
        let children = 1usize << count;
        self.nodes
            .resize(self.nodes.len() + children, Node::Leaf(0));
        for k in 0..children {
            let child = child_box(aabb, axes, k);
            self.split(
                first as usize + k,
                child,
                depth + 1,
                parts,
                stack,
                hits.clone(),
            );
        }
    }

    /// The axes a node at `depth` is split along (x, y, z order) and how many there are.
    fn split_axes(&self, depth: u8) -> ([usize; 3], usize) {
        let mut axes = [0; 3];
        let mut count = 0;
        for i in (0..3).filter(|&i| depth < self.depths[i]) {
            axes[count] = i;
            count += 1;
        }
        (axes, count)
    }

    /// The workspace box at the root.
    pub fn root(&self) -> &Aabb {
        &self.root
    }

    /// Deepest level; leaves at that depth have the minimum cell size.
    pub fn max_depth(&self) -> u8 {
        self.max_depth
    }

    /// Side lengths of a minimum-size cell.
    pub fn min_cell_size(&self) -> Vector3<f64> {
        let e = self.root.extents();
        Vector3::from_fn(|i, _| e[i] / f64::from(1u32 << self.depths[i]))
    }

    /// Minimum cells per axis: the dimensions of [`FreeSpace::rasterize_open`]'s grid.
    pub fn grid_dims(&self) -> [usize; 3] {
        self.depths.map(|d| 1usize << d)
    }

    /// All leaves, in depth-first order (children in z-y-x bit order).
    pub fn leaves(&self) -> &[GeometricCell] {
        &self.leaves
    }

    /// Leaf counts per class.
    pub fn counts(&self) -> CellCounts {
        let mut c = CellCounts::default();
        for l in &self.leaves {
            match l.class {
                CellClass::Free => c.free += 1,
                CellClass::Fixed => c.fixed += 1,
                CellClass::Moving => c.moving += 1,
            }
        }
        c
    }

    /// The leaf containing `p`, or `None` outside the workspace. Points on a split plane go to
    /// the upper cell.
    pub fn locate(&self, p: &[f64; 3]) -> Option<CellIndex> {
        if (0..3).any(|i| !(self.root.mins[i] <= p[i] && p[i] <= self.root.maxs[i])) {
            return None;
        }
        let mut n = 0usize;
        let mut depth = 0u8;
        let mut b = self.root;
        loop {
            match self.nodes[n] {
                Node::Leaf(l) => return Some(l as usize),
                Node::Inner(first) => {
                    let c = b.center();
                    let (axes, count) = self.split_axes(depth);
                    let axes = &axes[..count];
                    let k = axes
                        .iter()
                        .enumerate()
                        .map(|(bit, &i)| usize::from(p[i] >= c[i]) << bit)
                        .sum::<usize>();
                    b = child_box(&b, axes, k);
                    n = first as usize + k;
                    depth += 1;
                }
            }
        }
    }

    /// The leaves sharing a face (of positive area) with leaf `cell`, sorted by index.
    pub fn neighbours(&self, cell: CellIndex) -> Vec<CellIndex> {
        let Some(c) = self.leaves.get(cell) else {
            return Vec::new();
        };
        let a = c.aabb;
        let eps = 1e-9;
        let mut out = Vec::new();
        for axis in 0..3 {
            for side in [false, true] {
                let mut slab = a;
                if side {
                    slab.mins[axis] = a.maxs[axis];
                    slab.maxs[axis] = a.maxs[axis] + eps;
                } else {
                    slab.maxs[axis] = a.mins[axis];
                    slab.mins[axis] = a.mins[axis] - eps;
                }
                for k in 0..3 {
                    if k != axis {
                        slab.mins[k] += eps;
                        slab.maxs[k] -= eps;
                    }
                }
                self.collect_overlapping(0, self.root, 0, &slab, &mut out);
            }
        }
        out.retain(|&l| l != cell);
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Pushes the leaves under node `n` (box `b`, at `depth`) that overlap `q`.
    fn collect_overlapping(
        &self,
        n: usize,
        b: Aabb,
        depth: u8,
        q: &Aabb,
        out: &mut Vec<CellIndex>,
    ) {
        if !aabb_overlap_strict(&b, q) {
            return;
        }
        match self.nodes[n] {
            Node::Leaf(l) => out.push(l as usize),
            Node::Inner(first) => {
                let (axes, count) = self.split_axes(depth);
                let axes = &axes[..count];
                for k in 0..1usize << count {
                    let child = child_box(&b, axes, k);
                    self.collect_overlapping(first as usize + k, child, depth + 1, q, out);
                }
            }
        }
    }

    /// Leaves overlapping box `q` (positive volume), sorted by index.
    pub fn cells_in(&self, q: &Aabb) -> Vec<CellIndex> {
        let mut out = Vec::new();
        self.collect_overlapping(0, self.root, 0, q, &mut out);
        out.sort_unstable();
        out
    }

    /// Rasterises the leaves onto the uniform grid of minimum cells: the grid's dimensions
    /// ([`FreeSpace::grid_dims`]) and, in x-fastest order, whether each grid cell is *open*
    /// (no fixed obstacle touches it: free, or touched only by a moving obstacle's sweep).
    pub fn rasterize_open(&self) -> ([usize; 3], Vec<bool>) {
        let n = self.grid_dims();
        let size = self.min_cell_size();
        let mut open = vec![true; n[0] * n[1] * n[2]];
        // Leaf bounds lie on the grid up to rounding: scaled by the inverse cell size, they
        // are within far less than half a cell of an integer, rounded by adding a half.
        let inv = size.map(|s| 1.0 / s);
        let cell_of = |v: f64, i: usize| {
            (((v - self.root.mins[i]) * inv[i] + 0.5).max(0.0) as usize).min(n[i])
        };
        for l in self.leaves.iter().filter(|l| l.class == CellClass::Fixed) {
            let lo = [0, 1, 2].map(|i| cell_of(l.aabb.mins[i], i));
            let hi = [0, 1, 2].map(|i| cell_of(l.aabb.maxs[i], i));
            for z in lo[2]..hi[2] {
                for y in lo[1]..hi[1] {
                    let row = (z * n[1] + y) * n[0];
                    open[row + lo[0]..row + hi[0]].fill(false);
                }
            }
        }
        (n, open)
    }
}

/// Child `k` of a node box split at its centre along `axes` (bit `b` of `k` picks the upper
/// half of `axes[b]`).
fn child_box(aabb: &Aabb, axes: &[usize], k: usize) -> Aabb {
    let c = aabb.center();
    let mut b = *aabb;
    for (bit, &i) in axes.iter().enumerate() {
        if k >> bit & 1 == 0 {
            b.maxs[i] = c[i];
        } else {
            b.mins[i] = c[i];
        }
    }
    b
}

/// The prepared parts of the fixed obstacles and of the moving obstacles' sweeps.
struct Parts<'p, 'a> {
    fixed: &'p [PreparedPart<'a>],
    moving: &'p [PreparedPart<'a>],
}

/// The recursion's stacks of candidate part indices: each node's hits are pushed above its
/// parent's and popped when its subtree is done.
struct Candidates {
    fixed: Vec<usize>,
    moving: Vec<usize>,
}

/// Pushes the parts of `stack[cand]` that touch `probe` and returns where they now lie.
fn push_hits(
    stack: &mut Vec<usize>,
    cand: Range<usize>,
    parts: &[PreparedPart<'_>],
    probe: &Aabb,
) -> Range<usize> {
    let start = stack.len();
    for j in cand {
        let i = stack[j];
        if parts[i].intersects(probe) {
            stack.push(i);
        }
    }
    start..stack.len()
}

/// One convex part (or triangle-mesh surface) of an obstacle, placed in the world once, with
/// its world bounds, so that the recursion tests parts (not whole obstacles) and passes only
/// the parts touching a cell down to its children.
struct PreparedPart<'a> {
    shape: SharedShape,
    iso: Isometry3<f64>,
    aabb: Aabb,
    /// The part is exactly its world bounds (an axis-aligned box): tests are box-vs-box.
    is_box: bool,
    /// A triangle mesh (`None` for a convex part): a closed one holds the cells inside it,
    /// an open one none (same rule as [`crate::shape::Shape::contains_aabb`]).
    surface: Option<&'a SurfaceMesh>,
    /// The last cell tested against the mesh (probe, surface touched, centre inside), so
    /// that `contains` right after `intersects` on the same cell repeats no query.
    memo: Cell<Option<(Aabb, bool, Option<bool>)>>,
}

impl PreparedPart<'_> {
    /// The surface test of a mesh part against `probe`, remembered.
    fn touches(&self, probe: &Aabb) -> bool {
        if let Some((p, t, _)) = self.memo.get()
            && p == *probe
        {
            return t;
        }
        let t = cuboid_test(&self.iso, &self.shape, probe);
        self.memo.set(Some((*probe, t, None)));
        t
    }

    /// Whether the centre of `probe` is inside the closed mesh `s`, remembered.
    fn centre_inside(&self, s: &SurfaceMesh, probe: &Aabb) -> bool {
        let memo = self.memo.get().filter(|m| m.0 == *probe);
        if let Some((_, _, Some(inside))) = memo {
            return inside;
        }
        let inside = s.contains_point(&self.iso, &probe.center());
        if let Some((p, t, _)) = memo {
            self.memo.set(Some((p, t, Some(inside))));
        }
        inside
    }

    /// Same answer as [`crate::shape::Shape::intersects_aabb`] for this part, except that an
    /// open mesh is tested against the probe grown back to slightly more than its cell: a
    /// zero-thickness surface lying on a cell boundary occupies the cells on both sides.
    fn intersects(&self, probe: &Aabb) -> bool {
        let grown;
        let probe = match self.surface {
            Some(s) if !s.closed => {
                grown = shrink(probe, -2e-9);
                &grown
            }
            _ => probe,
        };
        if !aabb_overlap(&self.aabb, probe) {
            return false;
        }
        if self.is_box {
            return aabb_overlap_strict(&self.aabb, probe);
        }
        match self.surface {
            None => cuboid_test(&self.iso, &self.shape, probe),
            Some(s) => self.touches(probe) || (s.closed && self.centre_inside(s, probe)),
        }
    }

    /// Same answer as [`crate::shape::Shape::contains_aabb`] for this part.
    fn contains(&self, cell: &Aabb) -> bool {
        if let Some(s) = self.surface {
            // The rule of `Shape::contains_aabb`, on the probe `intersects` just saw.
            let probe = shrink(cell, 1e-9);
            return s.closed && !self.touches(&probe) && self.centre_inside(s, &probe);
        }
        // Bounds are compared with the same tolerance parry's point tests allow.
        let e = 1e-9;
        let inside = (0..3).all(|i| {
            self.aabb.mins[i] - e <= cell.mins[i] && cell.maxs[i] <= self.aabb.maxs[i] + e
        });
        if self.is_box || !inside {
            return inside;
        }
        cell.vertices()
            .iter()
            .all(|c| self.shape.contains_point(&self.iso, c))
    }
}

/// Splits `shape` at `pose` into world-placed parts.
fn prepare<'a>(shape: &'a Shape, pose: &Isometry3<f64>, out: &mut Vec<PreparedPart<'a>>) {
    for p in &shape.parts {
        let iso = pose * p.offset;
        let world: Vec<Point3<f64>> = p.points.iter().map(|q| pose * q).collect();
        let aabb = p.shape.compute_aabb(&iso);
        // The hull of the points is the box iff all eight corners of its bounds are among them.
        let is_box = (p.shape.as_cuboid().is_some() || p.shape.as_convex_polyhedron().is_some())
            && {
                let b = {
                    let mut b = Aabb::new_invalid();
                    for q in &world {
                        b.take_point(*q);
                    }
                    b
                };
                let tol = 1e-9 * (1.0 + b.extents().norm());
                let close = |a: &Point3<f64>, c: &Point3<f64>| (a - c).abs().max() <= tol;
                (b.mins - aabb.mins).abs().max() <= tol
                    && (b.maxs - aabb.maxs).abs().max() <= tol
                    && b.vertices()
                        .iter()
                        .all(|c| world.iter().any(|q| close(q, c)))
            };
        out.push(PreparedPart {
            shape: p.shape.clone(),
            iso,
            aabb,
            is_box,
            surface: None,
            memo: Cell::new(None),
        });
    }
    if let Some(s) = &shape.surface {
        out.push(PreparedPart {
            shape: s.shape.clone(),
            iso: *pose,
            aabb: s.shape.compute_aabb(pose),
            is_box: false,
            surface: Some(s),
            memo: Cell::new(None),
        });
    }
}

/// Exact test of `shape` at `iso` against the box `probe`.
fn cuboid_test(iso: &Isometry3<f64>, shape: &SharedShape, probe: &Aabb) -> bool {
    let cub = Cuboid::new(probe.half_extents());
    let c = probe.center();
    let cpose = Isometry3::translation(c.x, c.y, c.z);
    parry3d_f64::query::intersection_test(iso, &**shape, &cpose, &cub).unwrap_or(true)
}

fn shrink(a: &Aabb, e: f64) -> Aabb {
    Aabb::new(a.mins + Vector3::repeat(e), a.maxs - Vector3::repeat(e))
}
