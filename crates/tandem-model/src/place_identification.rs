//! Automatic place identification from the octree (paper §4.2 mentions such a procedure; this
//! is Tandem's own design). It sees only the fixed obstacles (through the octree), never the
//! declared places, and ignores moving obstacles, as the paper's static mapping does.
//!
//! # Algorithm
//! 1. Rasterise the octree onto the grid of minimum cells; a cell is *open* unless a fixed
//!    obstacle touches it. A 3D prefix sum answers "is this box all open?" in O(1).
//! 2. **Rooms.** From seed cells on a regular lattice, grow boxes of open cells greedily along
//!    the axes in each of the six axis orders; each growth gives a maximal open box. Boxes whose
//!    smallest side is under `min_extent` are dropped. The rest, largest volume first (ties by
//!    coordinates), become rooms when at least half of their cells are not yet covered by an
//!    earlier room.
//! 3. **Passages.** Open cells covered by no room are grouped into 6-connected components
//!    (smaller than [`MIN_PASSAGE_CELLS`] cells are noise). Each component's bounding box,
//!    extended through each face by up to `margin` as long as the extension is open, is a
//!    passage place; the extension makes it overlap the rooms it joins, which gives the borders.
//! 4. **Complexity.** From the clearance (a room's smallest side; a passage's smallest side
//!    across the direction it was extended in) relative to the largest object's diameter `d`:
//!    `≥ 3d` low, `≥ 2d` average, `≥ 1.2d` high, otherwise very high.
//!
//! Results are sorted (rooms then passages, each by coordinates), so ids are stable.

use crate::free_space::{CellClass, FreeSpace};
use crate::place::{Complexity, Region};
use crate::scene::IdentificationSpec;

/// Components with fewer cells than this are ignored.
pub const MIN_PASSAGE_CELLS: usize = 8;

/// Parameters of identification, in grid cells where it matters.
#[derive(Clone, Debug, PartialEq)]
pub struct IdentificationParams {
    /// Passage extension, metres.
    pub margin: f64,
    /// Smallest side of a room, metres.
    pub min_extent: f64,
    /// Largest object diameter, metres (for complexity).
    pub object_size: f64,
}

impl IdentificationParams {
    /// Defaults from the scene's `[identification]` table: margin 4 cells, minimum extent
    /// 3 cells (at least the largest object's diameter when smaller objects would fit).
    pub fn from_scene(spec: &IdentificationSpec, fs: &FreeSpace, object_size: f64) -> Self {
        let cell = fs.min_cell_size().max();
        IdentificationParams {
            margin: spec.margin.unwrap_or(4.0 * cell),
            min_extent: spec.min_extent.unwrap_or(3.0 * cell),
            object_size: object_size.max(cell),
        }
    }
}

/// An identified place (region and complexity; the model adds id, name and clutter).
#[derive(Clone, Debug, PartialEq)]
pub struct IdentifiedPlace {
    /// Region.
    pub region: Region,
    /// Complexity from clearance.
    pub complexity: Complexity,
    /// True for a room, false for a passage.
    pub room: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct GBox {
    lo: [usize; 3],
    hi: [usize; 3], // exclusive
}

impl GBox {
    fn volume(&self) -> usize {
        (0..3).map(|i| self.hi[i] - self.lo[i]).product()
    }
}

struct Grid {
    n: usize,
    open: Vec<bool>,
    prefix: Vec<u32>, // blocked counts, (n+1)^3
}

impl Grid {
    fn new(n: usize, classes: &[CellClass]) -> Self {
        let open: Vec<bool> = classes.iter().map(|c| *c != CellClass::Fixed).collect();
        let m = n + 1;
        let mut prefix = vec![0u32; m * m * m];
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    let b = u32::from(!open[(z * n + y) * n + x]);
                    let at = |x: usize, y: usize, z: usize| (z * m + y) * m + x;
                    let v = b
                        + prefix[at(x, y + 1, z + 1)]
                        + prefix[at(x + 1, y, z + 1)]
                        + prefix[at(x + 1, y + 1, z)]
                        - prefix[at(x, y, z + 1)]
                        - prefix[at(x, y + 1, z)]
                        - prefix[at(x + 1, y, z)]
                        + prefix[at(x, y, z)];
                    prefix[at(x + 1, y + 1, z + 1)] = v;
                }
            }
        }
        Grid { n, open, prefix }
    }

    fn blocked(&self, b: &GBox) -> u32 {
        let m = self.n + 1;
        let at = |x: usize, y: usize, z: usize| self.prefix[(z * m + y) * m + x];
        let [x0, y0, z0] = b.lo;
        let [x1, y1, z1] = b.hi;
        // Inclusion–exclusion; evaluated in i64 to stay exact.
        let s = i64::from(at(x1, y1, z1))
            - i64::from(at(x0, y1, z1))
            - i64::from(at(x1, y0, z1))
            - i64::from(at(x1, y1, z0))
            + i64::from(at(x0, y0, z1))
            + i64::from(at(x0, y1, z0))
            + i64::from(at(x1, y0, z0))
            - i64::from(at(x0, y0, z0));
        s as u32
    }

    fn is_open(&self, b: &GBox) -> bool {
        self.blocked(b) == 0
    }

    fn idx(&self, x: usize, y: usize, z: usize) -> usize {
        (z * self.n + y) * self.n + x
    }
}

fn grow(grid: &Grid, seed: [usize; 3], order: [usize; 3]) -> GBox {
    let mut b = GBox {
        lo: seed,
        hi: seed.map(|v| v + 1),
    };
    for &axis in &order {
        while b.lo[axis] > 0 {
            let mut t = b;
            t.lo[axis] -= 1;
            t.hi[axis] = b.lo[axis];
            if !grid.is_open(&t) {
                break;
            }
            b.lo[axis] -= 1;
        }
        while b.hi[axis] < grid.n {
            let mut t = b;
            t.lo[axis] = b.hi[axis];
            t.hi[axis] += 1;
            if !grid.is_open(&t) {
                break;
            }
            b.hi[axis] += 1;
        }
    }
    b
}

/// Identifies the places of the free space.
pub fn identify_places(fs: &FreeSpace, params: &IdentificationParams) -> Vec<IdentifiedPlace> {
    let (n, classes) = fs.rasterize();
    let grid = Grid::new(n, &classes);
    let size = fs.min_cell_size();
    let root = *fs.root();
    let cells_of = |metres: f64, axis: usize| (metres / size[axis] - 1e-9).ceil().max(1.0) as usize;
    let to_region = |b: &GBox| Region {
        min: [0, 1, 2].map(|i| root.mins[i] + b.lo[i] as f64 * size[i]),
        max: [0, 1, 2].map(|i| root.mins[i] + b.hi[i] as f64 * size[i]),
    };

    // 2. Rooms.
    let stride = (n / 16).max(1);
    let orders = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let mut candidates: Vec<GBox> = Vec::new();
    let mut z = stride / 2;
    while z < n {
        let mut y = stride / 2;
        while y < n {
            let mut x = stride / 2;
            while x < n {
                if grid.open[grid.idx(x, y, z)] {
                    for o in orders {
                        candidates.push(grow(&grid, [x, y, z], o));
                    }
                }
                x += stride;
            }
            y += stride;
        }
        z += stride;
    }
    candidates.sort();
    candidates.dedup();
    candidates.retain(|b| (0..3).all(|i| b.hi[i] - b.lo[i] >= cells_of(params.min_extent, i)));
    candidates.sort_by(|a, b| b.volume().cmp(&a.volume()).then(a.cmp(b)));
    let mut covered = vec![false; n * n * n];
    // Covered-cell counts of any box in O(1) through a prefix sum rebuilt after each new room.
    let mut covered_sum = Grid::new(n, &vec![CellClass::Free; n * n * n]);
    let mut rooms: Vec<GBox> = Vec::new();
    for c in &candidates {
        let fresh = c.volume() - covered_sum.blocked(c) as usize;
        if 2 * fresh >= c.volume() {
            for z in c.lo[2]..c.hi[2] {
                for y in c.lo[1]..c.hi[1] {
                    for x in c.lo[0]..c.hi[0] {
                        covered[grid.idx(x, y, z)] = true;
                    }
                }
            }
            rooms.push(*c);
            let cls: Vec<CellClass> = covered
                .iter()
                .map(|&v| if v { CellClass::Fixed } else { CellClass::Free })
                .collect();
            covered_sum = Grid::new(n, &cls);
        }
    }

    // 3. Passages: components of open, uncovered cells.
    let mut comp = vec![u32::MAX; n * n * n];
    let mut passages: Vec<(GBox, [bool; 3])> = Vec::new();
    let margin_cells = [0, 1, 2].map(|i| (params.margin / size[i]).round() as usize);
    for start in 0..n * n * n {
        if !grid.open[start] || covered[start] || comp[start] != u32::MAX {
            continue;
        }
        let id = passages.len() as u32;
        let mut stack = vec![start];
        comp[start] = id;
        let mut count = 0usize;
        let mut bb = GBox {
            lo: [usize::MAX; 3],
            hi: [0; 3],
        };
        while let Some(c) = stack.pop() {
            count += 1;
            let p = [c % n, (c / n) % n, c / (n * n)];
            for i in 0..3 {
                bb.lo[i] = bb.lo[i].min(p[i]);
                bb.hi[i] = bb.hi[i].max(p[i] + 1);
            }
            for axis in 0..3 {
                for d in [-1i64, 1] {
                    let q = p[axis] as i64 + d;
                    if q < 0 || q >= n as i64 {
                        continue;
                    }
                    let mut pp = p;
                    pp[axis] = q as usize;
                    let qi = grid.idx(pp[0], pp[1], pp[2]);
                    if grid.open[qi] && !covered[qi] && comp[qi] == u32::MAX {
                        comp[qi] = id;
                        stack.push(qi);
                    }
                }
            }
        }
        if count < MIN_PASSAGE_CELLS {
            passages.push((
                GBox {
                    lo: [0; 3],
                    hi: [0; 3],
                },
                [false; 3],
            ));
            continue;
        }
        // Extend each face while open, up to the margin.
        let mut ext = bb;
        let mut extended = [false; 3];
        for axis in 0..3 {
            for _ in 0..margin_cells[axis] {
                if ext.lo[axis] == 0 {
                    break;
                }
                let mut t = ext;
                t.hi[axis] = ext.lo[axis];
                t.lo[axis] = ext.lo[axis] - 1;
                if !grid.is_open(&t) {
                    break;
                }
                ext.lo[axis] -= 1;
                extended[axis] = true;
            }
            for _ in 0..margin_cells[axis] {
                if ext.hi[axis] >= n {
                    break;
                }
                let mut t = ext;
                t.lo[axis] = ext.hi[axis];
                t.hi[axis] = ext.hi[axis] + 1;
                if !grid.is_open(&t) {
                    break;
                }
                ext.hi[axis] += 1;
                extended[axis] = true;
            }
        }
        passages.push((ext, extended));
    }

    let complexity_of = |clearance: f64| {
        let r = clearance / params.object_size;
        if r >= 3.0 {
            Complexity::Low
        } else if r >= 2.0 {
            Complexity::Average
        } else if r >= 1.2 {
            Complexity::High
        } else {
            Complexity::VeryHigh
        }
    };
    rooms.sort();
    let mut out: Vec<IdentifiedPlace> = rooms
        .iter()
        .map(|b| {
            let r = to_region(b);
            let clearance = r.extents().iter().cloned().fold(f64::MAX, f64::min);
            IdentifiedPlace {
                region: r,
                complexity: complexity_of(clearance),
                room: true,
            }
        })
        .collect();
    let mut ps: Vec<(GBox, [bool; 3])> = passages
        .into_iter()
        .filter(|(b, _)| b.volume() > 0)
        .collect();
    ps.sort();
    for (b, extended) in ps {
        let r = to_region(&b);
        let e = r.extents();
        let across: Vec<f64> = (0..3).filter(|&i| !extended[i]).map(|i| e[i]).collect();
        let clearance = if across.is_empty() {
            e.iter().cloned().fold(f64::MAX, f64::min)
        } else {
            across.iter().cloned().fold(f64::MAX, f64::min)
        };
        out.push(IdentifiedPlace {
            region: r,
            complexity: complexity_of(clearance),
            room: false,
        });
    }
    out
}
