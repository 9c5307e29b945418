//! Exact nearest-neighbour search over 6-DoF configurations for the RRT trees of the
//! [`crate::geometric_planner`].
//!
//! The metric is the planner's configuration distance `d = |Δp| + w·θ`
//! ([`config_distance`](crate::geometric_planner::config_distance)), with `θ` the angle of the
//! relative rotation. Its rotational term is not a coordinate distance, so a position-only index
//! must search as far as `w·θ` reaches (a whole place once the tree holds many orientations). This
//! index searches in 7D instead: each configuration is the point `(p, 2w·q)` of its position and
//! unit quaternion, and a region of that space is pruned with the lower bound
//!
//! ```text
//! d(a, b) ≥ |p_a − p_b| + 2w · min(|q_a − q_b|, |q_a + q_b|)
//! ```
//!
//! (for unit quaternions at angle `φ ≤ π/2` apart, sign chosen, the chord is `2 sin(φ/2) ≤ φ`
//! and `θ = 2φ`). Both signs of the query quaternion are bounded, so no canonical sign is
//! needed.
//!
//! # Structure
//! A logarithmic forest (Bentley–Saxe): a buffer of up to [`BUFFER`] points scanned linearly,
//! and balanced static k-d trees of `BUFFER · 2^k` points; when the buffer fills, it and the
//! full trees below the first empty level are rebuilt into that level. Insertion is
//! amortised `O(log² n)`, a query visits each tree by branch and bound.
//!
//! # Determinism
//! The answer is the exact minimiser of `(d, index)` in lexicographic order — the smallest
//! index among equally near points — whatever the forest's shape or the visiting order:
//! a region is skipped only when its bound, shrunk by a margin far above rounding,
//! is *greater* than the best distance found, so no point at the best distance is skipped.

use crate::geometric_planner::with_rotation_term;
use nalgebra::Isometry3;

/// Points kept in the linear buffer before they go into a tree (the trees of a plan in a
/// paper scene hold a few dozen configurations: a scan is cheaper than a tree's search).
pub const BUFFER: usize = 128;

/// Points of the largest tree built: a carry reaching it becomes a tree of its own that is
/// never merged again, so no insertion rebuilds more than this many points (a rebuild of a
/// 4096-point tree took over a millisecond, longer than a whole planning slice). The
/// answer does not depend on the forest's shape.
pub const MAX_TREE: usize = 8 * BUFFER;

/// Relative slack on the lower bound, far larger than the rounding of either side.
const MARGIN: f64 = 1e-9;
/// Absolute slack on the lower bound, metres (the rounding of a relative rotation's angle is
/// absolute, not relative, near zero).
const ABS_MARGIN: f64 = 1e-12;

type Key = [f64; 7];

/// One static balanced k-d tree over a set of point indices.
#[derive(Clone, Debug, Default)]
struct KdTree {
    /// Point indices in implicit tree order: the root of `[lo, hi)` is at `(lo + hi) / 2`.
    items: Vec<u32>,
    /// Split dimension of the subtree rooted at each position.
    split: Vec<u8>,
}

/// An incremental exact nearest-neighbour index over configurations (see the module doc).
#[derive(Clone, Debug)]
pub struct NearestIndex {
    w: f64,
    poses: Vec<Isometry3<f64>>,
    keys: Vec<Key>,
    buffer: Vec<u32>,
    trees: Vec<KdTree>,
    /// Trees of [`MAX_TREE`] points, never merged.
    full: Vec<KdTree>,
}

fn key(pose: &Isometry3<f64>, w: f64) -> Key {
    let p = pose.translation.vector;
    let q = pose.rotation.coords;
    let s = 2.0 * w;
    [p.x, p.y, p.z, s * q.x, s * q.y, s * q.z, s * q.w]
}

/// Lower bound of the configuration distance from the query (`qp`, its sign-flipped twin
/// `qn`) to any point of the box `[lo, hi]`. Gaps that are zero stay exactly zero, so a box
/// holding a point at distance zero is never skipped.
#[inline]
fn box_bound(qp: &Key, qn: &Key, lo: &Key, hi: &Key) -> f64 {
    let gap = |v: f64, k: usize| (lo[k] - v).max(v - hi[k]).max(0.0);
    let mut dp = 0.0;
    for k in 0..3 {
        let g = gap(qp[k], k);
        dp += g * g;
    }
    let (mut dqp, mut dqn) = (0.0, 0.0);
    for k in 3..7 {
        let (a, b) = (gap(qp[k], k), gap(qn[k], k));
        dqp += a * a;
        dqn += b * b;
    }
    dp.sqrt() + dqp.min(dqn).sqrt()
}

impl NearestIndex {
    /// An empty index for rotation weight `w` (metres per radian).
    pub fn new(w: f64) -> Self {
        Self {
            w,
            poses: Vec::new(),
            keys: Vec::new(),
            buffer: Vec::with_capacity(BUFFER),
            trees: Vec::new(),
            full: Vec::new(),
        }
    }

    /// Number of configurations held.
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// Adds `pose`; its index is the number of configurations added before it.
    pub fn push(&mut self, pose: Isometry3<f64>) -> u32 {
        let id = self.poses.len() as u32;
        self.keys.push(key(&pose, self.w));
        self.poses.push(pose);
        self.buffer.push(id);
        if self.buffer.len() == BUFFER {
            let mut carry = std::mem::take(&mut self.buffer);
            let mut level = 0;
            while level < self.trees.len()
                && !self.trees[level].items.is_empty()
                && carry.len() < MAX_TREE
            {
                carry.append(&mut self.trees[level].items);
                self.trees[level].split.clear();
                level += 1;
            }
            if carry.len() >= MAX_TREE {
                let t = self.build(carry);
                self.full.push(t);
            } else {
                if level == self.trees.len() {
                    self.trees.push(KdTree::default());
                }
                self.trees[level] = self.build(carry);
            }
            self.buffer = Vec::with_capacity(BUFFER);
        }
        id
    }

    fn build(&self, mut items: Vec<u32>) -> KdTree {
        let mut split = vec![0u8; items.len()];
        self.build_range(&mut items, &mut split);
        KdTree { items, split }
    }

    fn build_range(&self, items: &mut [u32], split: &mut [u8]) {
        if items.len() <= 1 {
            if let Some(s) = split.first_mut() {
                *s = 0;
            }
            return;
        }
        // Split on the dimension of largest spread (ties: the lowest dimension).
        let mut dim = 0;
        let mut spread = f64::NEG_INFINITY;
        for k in 0..7 {
            let (lo, hi) = items
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &i| {
                    let v = self.keys[i as usize][k];
                    (l.min(v), h.max(v))
                });
            if hi - lo > spread {
                spread = hi - lo;
                dim = k;
            }
        }
        let mid = items.len() / 2;
        let keys = &self.keys;
        items.select_nth_unstable_by(mid, |&a, &b| {
            keys[a as usize][dim]
                .total_cmp(&keys[b as usize][dim])
                .then(a.cmp(&b))
        });
        split[mid] = dim as u8;
        let (left, right) = items.split_at_mut(mid);
        let (sl, sr) = split.split_at_mut(mid);
        self.build_range(left, sl);
        self.build_range(&mut right[1..], &mut sr[1..]);
    }

    #[inline]
    fn consider(&self, i: u32, q: &Isometry3<f64>, best: &mut (f64, u32)) {
        let pose = &self.poses[i as usize];
        // Position alone is a lower bound: skip the rotation when it already loses, squared
        // first (with a margin far above rounding) so that a clear loser costs no root.
        let dsq = (pose.translation.vector - q.translation.vector).norm_squared();
        if dsq > best.0 * best.0 * (1.0 + MARGIN) {
            return;
        }
        let dp = dsq.sqrt();
        if dp > best.0 {
            return;
        }
        let d = with_rotation_term(dp, pose, q, self.w);
        if d < best.0 || (d == best.0 && i < best.1) {
            *best = (d, i);
        }
    }

    /// Branch and bound over the subtree `[a, b)` of `tree` whose box is `[lo, hi]`.
    fn search(
        &self,
        tree: &KdTree,
        (a, b): (usize, usize),
        (lo, hi): (&mut Key, &mut Key),
        q: &Isometry3<f64>,
        (qp, qn): (&Key, &Key),
        best: &mut (f64, u32),
    ) {
        if a >= b || box_bound(qp, qn, lo, hi) * (1.0 - MARGIN) - ABS_MARGIN > best.0 {
            return;
        }
        let mid = a + (b - a) / 2;
        let i = tree.items[mid];
        self.consider(i, q, best);
        let dim = tree.split[mid] as usize;
        let v = self.keys[i as usize][dim];
        let below_first = qp[dim] < v;
        for below in [below_first, !below_first] {
            if below {
                let keep = hi[dim];
                hi[dim] = v;
                self.search(tree, (a, mid), (lo, hi), q, (qp, qn), best);
                hi[dim] = keep;
            } else {
                let keep = lo[dim];
                lo[dim] = v;
                self.search(tree, (mid + 1, b), (lo, hi), q, (qp, qn), best);
                lo[dim] = keep;
            }
        }
    }

    /// Points the next [`Self::push`] rebuilds into a tree (0 when it only fills the buffer).
    pub fn rebuilt_by_next_push(&self) -> usize {
        if self.buffer.len() + 1 < BUFFER {
            return 0;
        }
        let mut carry = BUFFER;
        for t in &self.trees {
            if t.items.is_empty() || carry >= MAX_TREE {
                break;
            }
            carry += t.items.len();
        }
        carry
    }

    /// Index of the configuration nearest `q` (smallest index among equally near ones), or
    /// `None` when empty.
    pub fn nearest(&self, q: &Isometry3<f64>) -> Option<u32> {
        if self.poses.is_empty() {
            return None;
        }
        let mut best = (f64::INFINITY, 0u32);
        for &i in &self.buffer {
            self.consider(i, q, &mut best);
        }
        let qp = key(q, self.w);
        let mut qn = qp;
        for v in &mut qn[3..] {
            *v = -*v;
        }
        for tree in self.trees.iter().chain(&self.full) {
            let mut lo = [f64::NEG_INFINITY; 7];
            let mut hi = [f64::INFINITY; 7];
            self.search(
                tree,
                (0, tree.items.len()),
                (&mut lo, &mut hi),
                q,
                (&qp, &qn),
                &mut best,
            );
        }
        Some(best.1)
    }

    /// The configuration of index `i`.
    pub fn pose(&self, i: u32) -> &Isometry3<f64> {
        &self.poses[i as usize]
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::geometric_planner::{config_distance, uniform_rotation};
    use nalgebra::Translation3;
    use tandem_model::SeededRng;

    fn brute(poses: &[Isometry3<f64>], q: &Isometry3<f64>, w: f64) -> u32 {
        let mut best = (f64::INFINITY, 0u32);
        for (i, p) in poses.iter().enumerate() {
            let d = config_distance(p, q, w);
            if d < best.0 {
                best = (d, i as u32);
            }
        }
        best.1
    }

    /// The index returns the brute-force answer after every insertion, for random 6-DoF
    /// configurations, clustered ones (many equal orientations, many equal positions,
    /// exact duplicates: ties go to the smallest index) and a zero rotation weight; with
    /// more than two trees of [`MAX_TREE`] points for one weight.
    #[test]
    fn matches_brute_force_with_ties() {
        for (w, count) in [(0.0, 700), (0.3, 2 * MAX_TREE + 300), (2.0, 700)] {
            let mut rng = SeededRng::new(11);
            let mut idx = NearestIndex::new(w);
            let mut poses = Vec::new();
            let fixed_rot = uniform_rotation(&mut rng);
            for n in 0..count {
                let rebuilt = idx.rebuilt_by_next_push();
                assert!(rebuilt <= MAX_TREE);
                assert_eq!(rebuilt > 0, (n + 1) % BUFFER == 0, "n {n}");
                let t = Translation3::new(
                    rng.range(0.0, 4.0),
                    rng.range(0.0, 1.0),
                    rng.range(0.0, 4.0),
                );
                let pose = match n % 5 {
                    0 => Isometry3::from_parts(t, fixed_rot),
                    1 => Isometry3::from_parts(
                        Translation3::new(1.0, 0.5, 1.0),
                        uniform_rotation(&mut rng),
                    ),
                    2 if n > 10 => poses[rng.index(poses.len())],
                    _ => Isometry3::from_parts(t, uniform_rotation(&mut rng)),
                };
                assert_eq!(idx.push(pose) as usize, poses.len());
                poses.push(pose);
                for _ in 0..3 {
                    let q = if rng.next_f64() < 0.3 {
                        poses[rng.index(poses.len())]
                    } else {
                        Isometry3::from_parts(
                            Translation3::new(
                                rng.range(-1.0, 5.0),
                                rng.range(0.0, 1.0),
                                rng.range(0.0, 4.0),
                            ),
                            if rng.next_f64() < 0.5 {
                                fixed_rot
                            } else {
                                uniform_rotation(&mut rng)
                            },
                        )
                    };
                    assert_eq!(idx.nearest(&q), Some(brute(&poses, &q, w)), "w {w}, n {n}");
                }
            }
            assert_eq!(idx.len(), count);
            assert_eq!(idx.full.len(), count / MAX_TREE);
        }
        assert_eq!(NearestIndex::new(1.0).nearest(&Isometry3::identity()), None);
    }
}
