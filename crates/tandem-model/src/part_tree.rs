//! A bounding-box tree over the placed convex parts of a fixed obstacle, for distance queries
//! that visit only the parts near a box, nearest first.
//!
//! A pierced wall is made of dozens of convex parts; the planner's clearance query used to
//! measure the gap to every part's bounds. The tree is built once with the obstacle (median
//! split on the longest axis of the parts' centres, at most [`LEAF_PARTS`] parts a leaf) and
//! is walked with a fixed-size stack: a query allocates nothing. The walk order depends only
//! on the geometry, so queries are deterministic.

use parry3d_f64::bounding_volume::Aabb;

/// Most parts in a leaf.
pub const LEAF_PARTS: usize = 4;

/// Deepest walk stack a query needs: the tree of `n` parts has depth `log2(n / LEAF_PARTS)`,
/// far below this for any part count that fits in memory.
const STACK: usize = 64;

/// A node: its bounds, and either two children or a range of [`PartTree::order`].
#[derive(Clone, Copy, Debug)]
struct Node {
    aabb: Aabb,
    /// Inner node: index of the first child (the second follows it); leaf: start in `order`.
    first: u32,
    /// Leaf: number of parts; inner node: 0.
    count: u32,
}

/// The tree over a list of part bounds (see the module documentation).
#[derive(Clone, Debug, Default)]
pub struct PartTree {
    nodes: Vec<Node>,
    /// Part indices, leaf by leaf.
    order: Vec<u32>,
}

/// The gap between two boxes (0 when they overlap), as the clearance query measures it.
#[inline]
pub fn aabb_gap(a: &Aabb, b: &Aabb) -> f64 {
    let mut s = 0.0;
    for k in 0..3 {
        let g = (a.mins[k] - b.maxs[k]).max(b.mins[k] - a.maxs[k]).max(0.0);
        s += g * g;
    }
    s.sqrt()
}

fn union(boxes: &[Aabb], items: &[u32]) -> Aabb {
    let mut a = Aabb::new_invalid();
    for &i in items {
        let b = &boxes[i as usize];
        for k in 0..3 {
            a.mins[k] = a.mins[k].min(b.mins[k]);
            a.maxs[k] = a.maxs[k].max(b.maxs[k]);
        }
    }
    a
}

impl PartTree {
    /// The tree over parts with these world bounds (part `i` has `boxes[i]`).
    pub fn new(boxes: &[Aabb]) -> PartTree {
        let mut tree = PartTree {
            nodes: Vec::with_capacity(2 * boxes.len() / LEAF_PARTS + 1),
            order: (0..boxes.len() as u32).collect(),
        };
        if !boxes.is_empty() {
            tree.nodes.push(Node {
                aabb: union(boxes, &tree.order),
                first: 0,
                count: 0,
            });
            tree.split(boxes, 0, 0, boxes.len());
        }
        tree
    }

    /// Makes node `n` (over `order[start..end]`) a leaf or splits it in two.
    fn split(&mut self, boxes: &[Aabb], n: usize, start: usize, end: usize) {
        if end - start <= LEAF_PARTS {
            self.nodes[n].first = start as u32;
            self.nodes[n].count = (end - start) as u32;
            return;
        }
        let centre = |i: u32, k: usize| boxes[i as usize].mins[k] + boxes[i as usize].maxs[k];
        let items = &mut self.order[start..end];
        let c = union(boxes, items);
        let axis = (0..3)
            .max_by(|&a, &b| (c.maxs[a] - c.mins[a]).total_cmp(&(c.maxs[b] - c.mins[b])))
            .unwrap_or(0);
        // Sorted by centre then index: a total order, so the tree does not depend on the sort.
        items.sort_by(|&a, &b| centre(a, axis).total_cmp(&centre(b, axis)).then(a.cmp(&b)));
        let mid = start + (end - start) / 2;
        let first = self.nodes.len();
        for (s, e) in [(start, mid), (mid, end)] {
            let aabb = union(boxes, &self.order[s..e]);
            self.nodes.push(Node {
                aabb,
                first: 0,
                count: 0,
            });
        }
        self.nodes[n].first = first as u32;
        self.split(boxes, first, start, mid);
        self.split(boxes, first + 1, mid, end);
    }

    /// Visits, nearest subtree first, every part whose subtree's bounds are less than `best`
    /// away from `target`: `visit(part, best)` returns the new `best` (never larger). Stops
    /// early when `best` reaches 0. Returns the final `best`.
    pub fn nearest_first(
        &self,
        target: &Aabb,
        mut best: f64,
        mut visit: impl FnMut(usize, f64) -> f64,
    ) -> f64 {
        let Some(root) = self.nodes.first() else {
            return best;
        };
        if aabb_gap(target, &root.aabb) >= best {
            return best;
        }
        let mut stack = [(0u32, 0.0f64); STACK];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (n, gap) = stack[top];
            if gap >= best {
                continue;
            }
            let node = self.nodes[n as usize];
            if node.count > 0 {
                let s = node.first as usize;
                for &i in &self.order[s..s + node.count as usize] {
                    best = visit(i as usize, best);
                    if best <= 0.0 {
                        return best;
                    }
                }
                continue;
            }
            let (a, b) = (node.first, node.first + 1);
            let ga = aabb_gap(target, &self.nodes[a as usize].aabb);
            let gb = aabb_gap(target, &self.nodes[b as usize].aabb);
            // The nearer child is pushed last, so it is walked first.
            let (near, far) = if ga <= gb {
                ((a, ga), (b, gb))
            } else {
                ((b, gb), (a, ga))
            };
            for e in [far, near] {
                if e.1 < best && top < STACK {
                    stack[top] = e;
                    top += 1;
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SeededRng;
    use nalgebra::Point3;

    fn random_boxes(rng: &mut SeededRng, n: usize) -> Vec<Aabb> {
        (0..n)
            .map(|_| {
                let c = [
                    rng.range(0.0, 10.0),
                    rng.range(0.0, 10.0),
                    rng.range(0.0, 3.0),
                ];
                let h = [
                    rng.range(0.01, 0.5),
                    rng.range(0.01, 0.5),
                    rng.range(0.01, 0.5),
                ];
                Aabb::new(
                    Point3::new(c[0] - h[0], c[1] - h[1], c[2] - h[2]),
                    Point3::new(c[0] + h[0], c[1] + h[1], c[2] + h[2]),
                )
            })
            .collect()
    }

    /// The tree finds the same minimum as a scan over every part, with a cap.
    #[test]
    fn nearest_first_finds_the_minimum_of_a_scan() {
        let mut rng = SeededRng::new(7);
        for n in [0, 1, 3, 4, 5, 17, 100, 333] {
            let boxes = random_boxes(&mut rng, n);
            let tree = PartTree::new(&boxes);
            for _ in 0..50 {
                let target = random_boxes(&mut rng, 1)[0];
                let cap = rng.range(0.1, 5.0);
                let scan = boxes
                    .iter()
                    .map(|b| aabb_gap(&target, b))
                    .fold(cap, f64::min);
                let found = tree.nearest_first(&target, cap, |i, best| {
                    best.min(aabb_gap(&target, &boxes[i]))
                });
                assert_eq!(found.to_bits(), scan.to_bits(), "n = {n}");
            }
        }
    }
}
