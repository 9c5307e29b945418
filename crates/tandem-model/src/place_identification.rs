//! Automatic place identification from the octree (paper §4.2 mentions such a procedure; this
//! is Tandem's own design). It sees only the fixed obstacles (through the octree), never the
//! declared places, and ignores moving obstacles, as the paper's static mapping does.
//!
//! # Why this algorithm
//! Floor-plan segmentation in robotics is done by morphology, distance-transform/watershed or
//! Voronoi methods (Bormann et al., *Room segmentation: survey, implementation, and analysis*,
//! ICRA 2016). They label *cells*; Tandem's places must be axis-aligned boxes (the paper's
//! places are boxes, and borders are box overlaps), so what is needed is a **cover of the
//! free cells by few large boxes whose contacts are exactly the free-space connections**.
//! Maximal empty boxes grown from seeds give rooms (a room is the largest box of free space
//! around its seeds, as the distance-transform maxima are); what rooms leave uncovered —
//! doorways, holes, hatches, gaps around furniture — is decomposed into boxes of free cells
//! only, so that no place, and so no border, ever reaches through an obstacle. Everything is
//! done on the raster with prefix sums, in time linear in the cells plus the boxes' surfaces.
//!
//! # Algorithm
//! 1. Rasterise the octree onto the grid of minimum cells (per-axis dimensions: a flat floor
//!    gets near-cubic cells); a cell is *open* unless a fixed obstacle touches it.
//!    **Structure and clutter** (issue 39). *Structure* is what reaches a ceiling: walking down
//!    each column from the workspace's top, a blocked cell is structure while its blocked run
//!    started at the top or at a *plate* (a layer at least half blocked: a slab). Walls and
//!    lintels are structure; cabinets and shelves against a wall, desks, chairs, boxes, bumps
//!    on walls and specks of a scan end under open air and are not, whatever they touch. A
//!    blocked component that is not structure is *clutter*, opened for identification (it
//!    stays an obstacle for planning, and makes the places it stands in `cluttered`), unless
//!    it touches the structure on two opposite sides (the wall under a window), spans the
//!    workspace from side to side (a wall open above), or is an *enclosure*: it closes, above
//!    and on all four sides, free space holding a cube of the smallest object's width (a box,
//!    a housing), whose inside is then a room of its own, its holes and slots passages.
//!    Blocked components of fewer than [`NOISE_CELLS`] cells are opened whatever they are;
//!    open components whose bounds cannot hold a `min_extent` cube are closed (voids inside
//!    walls). A 3D prefix sum answers "is this box all open?" in O(1).
//! 2. **Rooms, from a lattice.** From seed cells on a regular lattice (16 per axis), grow boxes
//!    of open cells greedily along the axes in each of the six axis orders; each growth gives a
//!    maximal open box. Boxes whose smallest side is under `min_extent` are dropped, and so
//!    are boxes that run through an opening into another room: along an axis, a stretch of
//!    slices closed all round (jambs, lintel, floor) between open ones, or — for a box
//!    narrower than the opening, whose sides see the opening itself — a slice whose free
//!    cross-section is under half the largest ones on both sides (two doors in a line). The rest,
//!    largest volume first (ties by coordinates), become rooms when at least half of their
//!    cells are not yet covered by an earlier room.
//! 3. **Rooms, from what is left.** Every open cell still uncovered (in index order) seeds the
//!    six growths once more, through uncovered cells only; the largest box is a room when its
//!    smallest side is at least `min_extent` and the object's diameter (a doorway's depth is
//!    only the wall's thickness). Cells of a rejected box seed nothing again. This
//!    finds the rooms the lattice missed (small rooms of a large floor, the second arm of an
//!    L-shaped room, which *touches* the first) without seeding every cell, and never makes a
//!    box that runs through a doorway into a room already found.
//! 4. **Passages.** First, the open cells just outside a room's faces that end against an
//!    obstacle within [`RECESS_CELLS`] (the recesses of a ragged wall) count as covered by
//!    the room. Open cells covered by no room are grouped into 6-connected components
//!    (smaller than [`MIN_PASSAGE_CELLS`] cells are noise). A component whose bounding box is
//!    thinner than a room and holds no open cell outside the component but recesses (a hole,
//!    a doorway, a hatch: the box lies inside the wall) is one passage, its bounding box. Any
//!    other component (free cells around furniture joined to a doorway, strips left on both
//!    sides of a doorway, say) is cut into boxes of its own cells only, largest first. Each
//!    passage box is extended through each face by up to `margin` while the extension is
//!    open, which makes it overlap the places it joins. A box the smallest object cannot pass
//!    (less a cell) is dropped: across an axis it was extended along, both other sides must
//!    hold the object's width (a slit where a wall piece is missing, a gap under a wall or at
//!    a joint is narrower, however thick the wall); a box extended along no axis, its middle
//!    side. A passage meeting fewer than two places (a dead end) that cannot hold the
//!    smallest object is dropped too (a sliver along a wall).
//! 5. **Complexity.** From the clearance (a room's smallest side; a passage's smallest side
//!    across the directions it was extended in) relative to the largest object's diameter `d`:
//!    `≥ 3d` low, `≥ 2d` average, `≥ 1.2d` high, otherwise very high.
//! 6. **One place per room** ([`fragments`]): the boxes of one room (the arms of an L, the
//!    leaves of an open plan, the space over a low enclosure and the ring around it, the
//!    pockets beside a cabinet) are grouped into one place, a union of disjoint boxes, when no
//!    real doorway separates them (a lintel, a sill, a door-width gap, a slab). A group's
//!    clearance is that of its largest box.
//!
//! **Which criterion decides a border.** Two places get a border when their boxes overlap or
//! share a face of free space ([`crate::border::compute_borders`]). So what decides whether
//! two rooms are joined is whether a passage box is made between them, and that is: free
//! cells, once clutter is seen through (step 1), left by the rooms, through which the
//! smallest object fits (step 4). A doorway is such a passage; a wall with a gap narrower
//! than every object, a recess, a cabinet, a speck are not. A full-height opening at least
//! [`fragments::DOOR_ASPECT`] of its height wide is no doorway either: it joins the boxes on
//! its two sides into one place (step 6).
//!
//! Borders come from [`crate::border::compute_borders`]: boxes that overlap, or that share a
//! face of free space. Results are sorted (rooms then passages, each by coordinates), so ids
//! are stable.

pub mod fragments;

use crate::free_space::FreeSpace;
use crate::place::{Complexity, Region};
use crate::scene::IdentificationSpec;
use fragments::Fragment;

/// Components with fewer cells than this are ignored.
pub const MIN_PASSAGE_CELLS: usize = 8;
/// Blocked components with fewer cells than this are treated as free (noise).
pub const NOISE_CELLS: usize = 8;
/// Largest identification grid, in cells (2^25: about 400 MB of working memory).
pub const MAX_IDENTIFICATION_CELLS: usize = 1 << 25;

/// Parameters of identification, in grid cells where it matters.
#[derive(Clone, Debug, PartialEq)]
pub struct IdentificationParams {
    /// Passage extension, metres.
    pub margin: f64,
    /// Smallest side of a room, metres.
    pub min_extent: f64,
    /// Largest object diameter, metres (for complexity).
    pub object_size: f64,
    /// Smallest object width, metres: the smallest side of the smallest object's bounds. An
    /// opening narrower than this joins nothing (no object passes it): it makes no passage.
    pub min_width: f64,
}

impl IdentificationParams {
    /// Defaults from the scene's `[identification]` table: margin 4 cells, minimum extent
    /// 3 cells.
    pub fn from_scene(
        spec: &IdentificationSpec,
        fs: &FreeSpace,
        object_size: f64,
        min_width: f64,
    ) -> Self {
        let cell = fs.min_cell_size().max();
        IdentificationParams {
            margin: spec.margin.unwrap_or(4.0 * cell),
            min_extent: spec.min_extent.unwrap_or(3.0 * cell),
            object_size: object_size.max(cell),
            min_width: min_width.max(0.0),
        }
    }
}

/// An identified place (region and complexity; the model adds id, name and clutter).
#[derive(Clone, Debug, PartialEq)]
pub struct IdentifiedPlace {
    /// Region: the bounding box of its parts when it has several.
    pub region: Region,
    /// The disjoint boxes whose union it is, when it is more than one box (an L-shaped or
    /// open-plan room, a room and its pockets); empty otherwise.
    pub parts: Vec<Region>,
    /// Complexity from clearance.
    pub complexity: Complexity,
    /// True for a room, false for a passage.
    pub room: bool,
    /// The clearance the complexity was judged from, metres.
    pub clearance: f64,
    /// Clutter (see [`IdentificationParams`] and the module documentation) stands in it.
    pub cluttered: bool,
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

    fn cell(p: [usize; 3]) -> Self {
        GBox {
            lo: p,
            hi: p.map(|v| v + 1),
        }
    }

    /// The layer of cells just outside face (`axis`, `upper`), if inside the grid.
    fn layer(&self, axis: usize, upper: bool, n: &[usize; 3]) -> Option<GBox> {
        let mut t = *self;
        if upper {
            if self.hi[axis] >= n[axis] {
                return None;
            }
            t.lo[axis] = self.hi[axis];
            t.hi[axis] = self.hi[axis] + 1;
        } else {
            if self.lo[axis] == 0 {
                return None;
            }
            t.lo[axis] = self.lo[axis] - 1;
            t.hi[axis] = self.lo[axis];
        }
        Some(t)
    }

    /// Grows the face (`axis`, `upper`) by one layer.
    fn push(&mut self, axis: usize, upper: bool) {
        if upper {
            self.hi[axis] += 1;
        } else {
            self.lo[axis] -= 1;
        }
    }
}

/// The open/blocked raster with a prefix sum of blocked cells.
struct Grid {
    n: [usize; 3],
    open: Vec<bool>,
    prefix: Vec<u32>, // blocked counts, (nx+1)(ny+1)(nz+1)
}

impl Grid {
    fn new(n: [usize; 3], open: Vec<bool>) -> Self {
        let prefix = blocked_prefix(n, &open, Vec::new());
        Grid { n, open, prefix }
    }

    /// The raster alone, without the prefix sum (for labelling components).
    fn unsummed(n: [usize; 3], open: Vec<bool>) -> Self {
        Grid {
            n,
            open,
            prefix: Vec::new(),
        }
    }

    fn blocked(&self, b: &GBox) -> u32 {
        let m = self.n.map(|v| v + 1);
        let at = |x: usize, y: usize, z: usize| i64::from(self.prefix[(z * m[1] + y) * m[0] + x]);
        let [x0, y0, z0] = b.lo;
        let [x1, y1, z1] = b.hi;
        // Inclusion–exclusion; evaluated in i64 to stay exact.
        let s = at(x1, y1, z1) - at(x0, y1, z1) - at(x1, y0, z1) - at(x1, y1, z0)
            + at(x0, y0, z1)
            + at(x0, y1, z0)
            + at(x1, y0, z0)
            - at(x0, y0, z0);
        s as u32
    }

    fn is_open(&self, b: &GBox) -> bool {
        self.blocked(b) == 0
    }

    fn len(&self) -> usize {
        self.open.len()
    }

    fn idx(&self, p: [usize; 3]) -> usize {
        (p[2] * self.n[1] + p[1]) * self.n[0] + p[0]
    }

    fn coords(&self, i: usize) -> [usize; 3] {
        let [nx, ny, _] = self.n;
        if nx.is_power_of_two() && ny.is_power_of_two() {
            // The octree's grids are: shifts instead of divisions in the flood fills.
            let (sx, sy) = (nx.trailing_zeros(), ny.trailing_zeros());
            return [i & (nx - 1), (i >> sx) & (ny - 1), i >> (sx + sy)];
        }
        [i % nx, (i / nx) % ny, i / (nx * ny)]
    }

    /// The cell index ranges of the x-rows of box `b`.
    fn rows(&self, b: GBox) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
        (b.lo[2]..b.hi[2]).flat_map(move |z| {
            (b.lo[1]..b.hi[1]).map(move |y| {
                let row = (z * self.n[1] + y) * self.n[0];
                (row + b.lo[0])..(row + b.hi[0])
            })
        })
    }

    /// Every cell index of box `b`.
    fn cells(&self, b: GBox) -> impl Iterator<Item = usize> + '_ {
        self.rows(b).flatten()
    }
}

/// The 3D prefix sum of blocked cells of raster `open` (dimensions `n`), written into `prefix`
/// (its memory reused): entry `(x, y, z)` of the `(n + 1)³` array counts the blocked cells
/// of the box from the origin to `(x, y, z)`. Each layer is summed in 2D, then the layer
/// below is added to it.
fn blocked_prefix(n: [usize; 3], open: &[bool], mut prefix: Vec<u32>) -> Vec<u32> {
    let m = n.map(|v| v + 1);
    let layer_len = m[0] * m[1];
    prefix.clear();
    prefix.resize(layer_len * m[2], 0);
    for z in 0..n[2] {
        let (below, rest) = prefix.split_at_mut((z + 1) * layer_len);
        let (below, layer) = (&below[z * layer_len..], &mut rest[..layer_len]);
        for y in 0..n[1] {
            let cells = &open[(z * n[1] + y) * n[0]..][..n[0]];
            let (before, after) = layer.split_at_mut((y + 1) * m[0]);
            let (prev, cur) = (&before[y * m[0] + 1..], &mut after[1..m[0]]);
            let mut row = 0u32;
            for ((c, p), &o) in cur.iter_mut().zip(prev).zip(cells) {
                row += u32::from(!o);
                *c = row + p;
            }
        }
        for (c, b) in layer.iter_mut().zip(below) {
            *c += b;
        }
    }
    prefix
}

const ORDERS: [[usize; 3]; 6] = [
    [0, 1, 2],
    [0, 2, 1],
    [1, 0, 2],
    [1, 2, 0],
    [2, 0, 1],
    [2, 1, 0],
];

/// The maximal box grown from `seed` along `order`, each face pushed while `ok` holds for the
/// next layer.
fn grow_while<F: Fn(&GBox) -> bool + ?Sized>(
    n: &[usize; 3],
    seed: [usize; 3],
    order: [usize; 3],
    ok: &F,
) -> GBox {
    let mut b = GBox::cell(seed);
    for &axis in &order {
        for upper in [false, true] {
            while let Some(t) = b.layer(axis, upper, n) {
                if !ok(&t) {
                    break;
                }
                b.push(axis, upper);
            }
        }
    }
    b
}

/// The maximal open box grown from `seed` along `order`: the same box as
/// `grow_while(…, is_open)`, found with O(log n) prefix-sum queries per face instead of one
/// per layer. A slab of k layers beyond a face is open only if every thinner one is, so the
/// thickest open slab is found by doubling k, then bisecting.
fn grow(grid: &Grid, seed: [usize; 3], order: [usize; 3]) -> GBox {
    let mut b = GBox::cell(seed);
    for &axis in &order {
        for upper in [false, true] {
            let room = if upper {
                grid.n[axis] - b.hi[axis]
            } else {
                b.lo[axis]
            };
            let k = thickest_open_slab(grid, &b, axis, upper, room);
            if upper {
                b.hi[axis] += k;
            } else {
                b.lo[axis] -= k;
            }
        }
    }
    b
}

/// The most layers (at most `room`) beyond face (`axis`, `upper`) of `b` that are all open.
fn thickest_open_slab(grid: &Grid, b: &GBox, axis: usize, upper: bool, room: usize) -> usize {
    let open = |k: usize| {
        let mut t = *b;
        if upper {
            t.lo[axis] = b.hi[axis];
            t.hi[axis] = b.hi[axis] + k;
        } else {
            t.hi[axis] = b.lo[axis];
            t.lo[axis] = b.lo[axis] - k;
        }
        grid.is_open(&t)
    };
    // Invariant: `good` layers are open; `bad` layers are not (or `bad` > room).
    let (mut good, mut bad) = (0, 1);
    while bad <= room && open(bad) {
        good = bad;
        bad *= 2;
    }
    bad = bad.min(room + 1);
    while bad - good > 1 {
        let mid = good + (bad - good) / 2;
        if open(mid) {
            good = mid;
        } else {
            bad = mid;
        }
    }
    good
}

/// Labels the 6-connected components of the cells where `member` holds; returns the label of
/// every cell (`u32::MAX` outside) and each component's cell count and bounds. Components are
/// numbered in the order of their first cell. Works on runs of member cells along x, joined
/// by a union–find with the overlapping runs of the row below in y and in z (time linear in
/// the cells, but a few operations per run instead of a stack push per cell).
fn components(grid: &Grid, member: impl Fn(usize) -> bool) -> (Vec<u32>, Vec<(usize, GBox)>) {
    components_in(grid, member, Vec::new())
}

/// [`components`], the labels written into `label` (its memory reused: a grid of 2^24 cells
/// has 64 MB of labels, whose fresh pages cost more than the labelling).
fn components_in(
    grid: &Grid,
    member: impl Fn(usize) -> bool,
    mut label: Vec<u32>,
) -> (Vec<u32>, Vec<(usize, GBox)>) {
    let [nx, ny, nz] = grid.n;
    // Runs as (first cell, end cell), in cell order; `row_start[r]` indexes the first run of
    // row r = z * ny + y.
    let mut runs: Vec<(usize, usize)> = Vec::new();
    let mut row_start = Vec::with_capacity(ny * nz + 1);
    for row in 0..ny * nz {
        row_start.push(runs.len());
        let base = row * nx;
        let mut x = 0;
        while x < nx {
            if !member(base + x) {
                x += 1;
                continue;
            }
            let s = x;
            while x < nx && member(base + x) {
                x += 1;
            }
            runs.push((base + s, base + x));
        }
    }
    row_start.push(runs.len());
    let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
    fn find(parent: &mut [u32], mut i: u32) -> u32 {
        while parent[i as usize] != i {
            parent[i as usize] = parent[parent[i as usize] as usize];
            i = parent[i as usize];
        }
        i
    }
    let join = |parent: &mut [u32], a: usize, b: usize| {
        let (x, y) = (find(parent, a as u32), find(parent, b as u32));
        let (lo, hi) = (x.min(y), x.max(y));
        parent[hi as usize] = lo;
    };
    for row in 0..ny * nz {
        let (y, z) = (row % ny, row / ny);
        let below = [(y > 0).then(|| row - 1), (z > 0).then(|| row - ny)];
        for other in below.into_iter().flatten() {
            let (mut i, mut j) = (row_start[row], row_start[other]);
            let shift = (row - other) * nx;
            while i < row_start[row + 1] && j < row_start[other + 1] {
                let (a0, a1) = runs[i];
                let (b0, b1) = (runs[j].0 + shift, runs[j].1 + shift);
                if a0 < b1 && b0 < a1 {
                    join(&mut parent, i, j);
                }
                if a1 <= b1 {
                    i += 1;
                } else {
                    j += 1;
                }
            }
        }
    }
    label.clear();
    label.resize(grid.len(), u32::MAX);
    let mut id_of_root = vec![u32::MAX; runs.len()];
    let mut comps: Vec<(usize, GBox)> = Vec::new();
    for row in 0..ny * nz {
        let (y, z) = (row % ny, row / ny);
        for r in row_start[row]..row_start[row + 1] {
            let root = find(&mut parent, r as u32) as usize;
            if id_of_root[root] == u32::MAX {
                id_of_root[root] = comps.len() as u32;
                comps.push((
                    0,
                    GBox {
                        lo: [usize::MAX; 3],
                        hi: [0; 3],
                    },
                ));
            }
            let id = id_of_root[root];
            let (s, e) = runs[r];
            label[s..e].fill(id);
            let (count, bb) = &mut comps[id as usize];
            *count += e - s;
            let (x0, x1) = (s - row * nx, e - row * nx);
            for (k, (lo, hi)) in [(x0, x1), (y, y + 1), (z, z + 1)].into_iter().enumerate() {
                bb.lo[k] = bb.lo[k].min(lo);
                bb.hi[k] = bb.hi[k].max(hi);
            }
        }
    }
    (label, comps)
}

/// The *structure* of the raster: blocked cells that reach a ceiling. Walking down each
/// column from the workspace's top, a blocked cell is structure while the blocked run it is
/// in started at the top or at a *plate* (a layer at least half blocked: a slab between
/// storeys, which is structure itself). Walls and lintels reach the ceiling; cabinets,
/// shelves, tables, boxes, bumps and specks end under open air, whether or not they touch a
/// wall, and so does everything standing on a slab.
fn structure_cells(n: [usize; 3], open: &[bool]) -> Vec<bool> {
    let layer = n[0] * n[1];
    let mut structure = vec![false; open.len()];
    let mut from_ceiling = vec![true; layer];
    for z in (0..n[2]).rev() {
        let cells = &open[z * layer..(z + 1) * layer];
        let plate = 2 * cells.iter().filter(|o| !**o).count() >= layer;
        for (j, &o) in cells.iter().enumerate() {
            if o {
                from_ceiling[j] = false;
            } else {
                from_ceiling[j] |= plate;
                structure[z * layer + j] = from_ceiling[j];
            }
        }
    }
    structure
}

/// A blocked component that is not structure is *clutter* (furniture, a machine, scan
/// noise), seen through by identification (it stays an obstacle for planning, and makes the
/// place it stands in cluttered), unless it spans the workspace from side to side (a wall
/// open above) or is an *enclosure*: it closes, above and on all four sides, free space that
/// holds at least `fit`³ cells (a box, a housing: its inside is a place of its own).
fn is_clutter(grid: &Grid, label: &[u32], id: u32, bb: &GBox, fit: usize) -> bool {
    let n = grid.n;
    let spans = (0..2).any(|k| bb.lo[k] == 0 && bb.hi[k] == n[k]);
    !spans && enclosed_cells(grid, label, id, bb) < fit.max(2).pow(3)
}

/// Per component: whether it touches the structure on two opposite sides along x or along y
/// (the wall under a window, between the wall on its left and on its right, is structure
/// too; a cabinet against a wall touches it on one side, in a corner on two adjacent ones).
fn between_structure(grid: &Grid, label: &[u32], structure: &[bool], count: usize) -> Vec<bool> {
    let mut sides = vec![0u8; count];
    let n = grid.n;
    let step = [1, n[0]];
    for (i, &l) in label.iter().enumerate() {
        if l == u32::MAX {
            continue;
        }
        let p = grid.coords(i);
        for k in 0..2 {
            if p[k] > 0 && structure[i - step[k]] {
                sides[l as usize] |= 1 << (2 * k);
            }
            if p[k] + 1 < n[k] && structure[i + step[k]] {
                sides[l as usize] |= 2 << (2 * k);
            }
        }
    }
    sides.iter().map(|&m| m & 3 == 3 || m & 12 == 12).collect()
}

/// The open cells of `bb` that component `id` closes above and on the four sides (each way
/// along x and y within the box).
fn enclosed_cells(grid: &Grid, label: &[u32], id: u32, bb: &GBox) -> usize {
    let e = [0, 1, 2].map(|k| bb.hi[k] - bb.lo[k]);
    let local = |p: [usize; 3]| (p[2] * e[1] + p[1]) * e[0] + p[0];
    let at = |p: [usize; 3]| grid.idx([0, 1, 2].map(|k| bb.lo[k] + p[k]));
    let mut seen = vec![0u8; e[0] * e[1] * e[2]];
    // Walk every line of the box along `axis` one way; mark the open cells met after a cell
    // of the component with `bit`.
    let mut sweep = |axis: usize, down: bool, bit: u8| {
        let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
        for u in 0..e[a] {
            for v in 0..e[b] {
                let mut closed = false;
                for w in 0..e[axis] {
                    let t = if down { e[axis] - 1 - w } else { w };
                    let mut p = [0; 3];
                    p[axis] = t;
                    p[a] = u;
                    p[b] = v;
                    let i = at(p);
                    if label[i] == id {
                        closed = true;
                    } else if closed && grid.open[i] {
                        seen[local(p)] |= bit;
                    }
                }
            }
        }
    };
    sweep(2, true, 1);
    sweep(0, false, 2);
    sweep(0, true, 4);
    sweep(1, false, 8);
    sweep(1, true, 16);
    seen.iter().filter(|&&m| m == 31).count()
}

/// Step 1: the open raster, with noise and clutter removed; the cells of clutter seen
/// through; and a buffer of labels to reuse.
fn open_cells(fs: &FreeSpace, min_cells: [usize; 3], fit: usize) -> (Grid, Vec<bool>, Vec<u32>) {
    let (n, open) = fs.rasterize_open();
    let structure = structure_cells(n, &open);
    let mut probe = Grid::unsummed(n, open);
    let (label, comps) = components(&probe, |i| !probe.open[i] && !structure[i]);
    let between = between_structure(&probe, &label, &structure, comps.len());
    drop(structure);
    let clutter: Vec<bool> = comps
        .iter()
        .enumerate()
        .map(|(id, (count, bb))| {
            *count < NOISE_CELLS || (!between[id] && is_clutter(&probe, &label, id as u32, bb, fit))
        })
        .collect();
    let mut seen_through = vec![false; probe.len()];
    for (i, o) in probe.open.iter_mut().enumerate() {
        if !*o && label[i] != u32::MAX && clutter[label[i] as usize] {
            *o = true;
            seen_through[i] = true;
        }
    }
    let (label, comps) = components_in(&probe, |i| probe.open[i], label);
    let void: Vec<bool> = comps
        .iter()
        .map(|(_, bb)| (0..3).any(|k| bb.hi[k] - bb.lo[k] < min_cells[k]))
        .collect();
    let mut open = probe.open;
    for (o, &l) in open.iter_mut().zip(&label) {
        *o = *o && !void[l as usize];
    }
    (Grid::new(n, open), seen_through, label)
}

/// Rooms accepted so far and the cells they cover.
struct Rooms {
    boxes: Vec<GBox>,
    covered: Vec<bool>,
    min_cells: [usize; 3],
    /// Smallest sides of a room found in what the lattice left: `min_extent`, and at least
    /// the object's diameter (a doorway's depth is the wall's thickness: a passage, not a room).
    leftover_cells: [usize; 3],
}

impl Rooms {
    fn big_enough(&self, b: &GBox) -> bool {
        (0..3).all(|i| b.hi[i] - b.lo[i] >= self.min_cells[i])
    }

    fn big_enough_leftover(&self, b: &GBox) -> bool {
        (0..3).all(|i| b.hi[i] - b.lo[i] >= self.leftover_cells[i])
    }

    /// Accepts `b` when at least half of its cells are uncovered.
    fn offer(&mut self, grid: &Grid, b: GBox) -> bool {
        let vol = b.volume();
        let mut covered = 0usize;
        for r in grid.rows(b) {
            covered += self.covered[r].iter().filter(|&&c| c).count();
            if 2 * covered > vol {
                return false;
            }
        }
        for r in grid.rows(b) {
            self.covered[r].fill(true);
        }
        self.boxes.push(b);
        true
    }
}

/// True if box `b` runs through a doorway: along some axis, its sides are fully blocked over
/// a stretch (the jambs, lintel and floor of an opening) with mostly open sides before and
/// after it (the two rooms the opening joins). Such a box would make one place of two rooms.
fn through_an_opening(grid: &Grid, b: &GBox) -> bool {
    closed_stretch(grid, b) || (0..3).any(|axis| constriction(grid, b, axis))
}

/// The first test of [`through_an_opening`]: a stretch of slices whose sides are all
/// blocked, between slices whose sides are mostly open (a box as wide as the opening).
fn closed_stretch(grid: &Grid, b: &GBox) -> bool {
    (0..3).any(|axis| {
        let mut state = 0; // 0: nothing yet, 1: open seen, 2: then closed seen
        for t in b.lo[axis]..b.hi[axis] {
            let mut slice = *b;
            slice.lo[axis] = t;
            slice.hi[axis] = t + 1;
            let (open, total) = side_cells(grid, &slice, axis);
            match (state, open) {
                (_, o) if 2 * o >= total && state == 2 => return true,
                (_, o) if 2 * o >= total => state = 1,
                (1, 0) => state = 2,
                _ => {}
            }
        }
        false
    })
}

/// A free cross-section this many times smaller than the largest ones on both sides of it
/// along the box is an opening between two rooms.
const CONSTRICTION: usize = 2;

/// The second test of [`through_an_opening`], for a box narrower than the opening it runs
/// through (its sides see the opening's free cells, not the jambs): along `axis`, a slice
/// whose free cross-section (see [`free_section`]) is under `1 /` [`CONSTRICTION`] of the
/// largest one before it and of the largest one after it.
fn constriction(grid: &Grid, b: &GBox, axis: usize) -> bool {
    let sections: Vec<usize> = (b.lo[axis]..b.hi[axis])
        .map(|t| {
            let mut slice = *b;
            slice.lo[axis] = t;
            slice.hi[axis] = t + 1;
            free_section(grid, &slice, axis)
        })
        .collect();
    let mut before = vec![0; sections.len()];
    let mut best = 0;
    for (i, &a) in sections.iter().enumerate() {
        before[i] = best;
        best = best.max(a);
    }
    let mut after = 0;
    for (i, &a) in sections.iter().enumerate().rev() {
        if CONSTRICTION * a < before[i].min(after) {
            return true;
        }
        after = after.max(a);
    }
    false
}

/// The area, in cells, of the free rectangle grown from `slice` (one cell thick across
/// `axis`) in its own plane, each way up to as far again as the slice is wide (so that the
/// cost stays proportional to the box's surface).
fn free_section(grid: &Grid, slice: &GBox, axis: usize) -> usize {
    let mut s = *slice;
    for k in (0..3).filter(|&k| k != axis) {
        let reach = slice.hi[k] - slice.lo[k];
        for upper in [false, true] {
            for _ in 0..reach {
                match s.layer(k, upper, &grid.n) {
                    Some(l) if grid.is_open(&l) => s.push(k, upper),
                    _ => break,
                }
            }
        }
    }
    s.volume()
}

/// Open cells and all cells in the layers just outside the four sides of `slice` across
/// `axis` (outside the grid counts as blocked).
fn side_cells(grid: &Grid, slice: &GBox, axis: usize) -> (usize, usize) {
    let (mut open, mut total) = (0, 0);
    for k in (0..3).filter(|&k| k != axis) {
        // One layer of cells against the side: the slice's cells less its extent along `k`.
        let v = slice.volume() / (slice.hi[k] - slice.lo[k]);
        for upper in [false, true] {
            total += v;
            if let Some(layer) = slice.layer(k, upper, &grid.n) {
                open += v - grid.blocked(&layer) as usize;
            }
        }
    }
    (open, total)
}

/// Step 2: rooms grown from a lattice of seeds, largest first.
fn lattice_rooms(grid: &Grid, rooms: &mut Rooms) {
    let n = grid.n;
    let stride = n.map(|v| (v / 16).max(1));
    let axis_seeds = |i: usize| (stride[i] / 2..n[i]).step_by(stride[i]);
    let mut candidates: Vec<GBox> = Vec::new();
    for z in axis_seeds(2) {
        for y in axis_seeds(1) {
            for x in axis_seeds(0) {
                if grid.open[grid.idx([x, y, z])] {
                    candidates.extend(ORDERS.iter().map(|&o| grow(grid, [x, y, z], o)));
                }
            }
        }
    }
    candidates.sort();
    candidates.dedup();
    candidates.retain(|b| rooms.big_enough(b) && !through_an_opening(grid, b));
    candidates.sort_by(|a, b| b.volume().cmp(&a.volume()).then(a.cmp(b)));
    for c in candidates {
        rooms.offer(grid, c);
    }
}

/// Step 3: rooms grown from every cell the lattice rooms left uncovered, through uncovered
/// cells only (so that a box never runs from an uncovered corner through a doorway into a
/// room already found: an L-shaped room's second arm touches its first, it does not cross
/// it). The prefix sum of the uncovered cells is written into `scratch`, returned for reuse.
fn leftover_rooms(grid: &Grid, rooms: &mut Rooms, scratch: Vec<u32>) -> Vec<u32> {
    let open: Vec<bool> = (0..grid.len())
        .map(|i| grid.open[i] && !rooms.covered[i])
        .collect();
    let prefix = blocked_prefix(grid.n, &open, scratch);
    let free = Grid {
        n: grid.n,
        open,
        prefix,
    };
    let mut tried = vec![false; grid.len()];
    let mut accepted: Vec<GBox> = Vec::new();
    for i in 0..grid.len() {
        if !free.open[i] || rooms.covered[i] || tried[i] {
            continue;
        }
        let seed = grid.coords(i);
        let largest = |ok: &dyn Fn(&GBox) -> bool| {
            ORDERS
                .iter()
                .map(|&o| grow_while(&grid.n, seed, o, ok))
                .fold(GBox::cell(seed), |a, b| {
                    if b.volume() > a.volume() { b } else { a }
                })
        };
        // The prefix sum predates this step's rooms: grow on it, and again with them in view
        // only when the box ran into one.
        let mut best = largest(&|t| free.is_open(t));
        if accepted.iter().any(|a| overlaps(a, &best)) {
            best = largest(&|t| free.is_open(t) && !accepted.iter().any(|a| overlaps(a, t)));
        }
        if rooms.big_enough_leftover(&best)
            && !through_an_opening(grid, &best)
            && rooms.offer(grid, best)
        {
            accepted.push(best);
            continue;
        }
        for r in grid.rows(best) {
            tried[r].fill(true);
        }
    }
    free.prefix
}

/// True if two boxes share a cell.
fn overlaps(a: &GBox, b: &GBox) -> bool {
    (0..3).all(|k| a.lo[k] < b.hi[k] && b.lo[k] < a.hi[k])
}

/// Step 4: the boxes of one uncovered component (see the module documentation): its
/// bounding box when that is a hole ([`hole_box`]), else boxes of its own cells only.
fn component_boxes(
    grid: &Grid,
    rooms: &Rooms,
    label: &[u32],
    (id, count): (u32, usize),
    bb: GBox,
) -> Vec<GBox> {
    if hole_box(grid, rooms, label, (id, count), &bb) {
        return vec![bb];
    }
    let e = [0, 1, 2].map(|k| bb.hi[k] - bb.lo[k]);
    // Row `(y, z)` of `bb` from x = `x0`, `len` cells long: in the grid, and in `taken`.
    let row = |y: usize, z: usize, x0: usize, len: usize| {
        let g = grid.idx([x0, y, z]);
        let l = ((z - bb.lo[2]) * e[1] + (y - bb.lo[1])) * e[0] + (x0 - bb.lo[0]);
        (g..g + len, l..l + len)
    };
    let mut taken = vec![false; bb.volume()];
    let mut out = Vec::new();
    for z in bb.lo[2]..bb.hi[2] {
        for y in bb.lo[1]..bb.hi[1] {
            for x in bb.lo[0]..bb.hi[0] {
                let (g, l) = row(y, z, x, 1);
                if label[g.start] != id || taken[l.start] {
                    continue;
                }
                let free = |t: &GBox| {
                    (0..3).all(|k| t.lo[k] >= bb.lo[k] && t.hi[k] <= bb.hi[k])
                        && (t.lo[2]..t.hi[2]).all(|z| {
                            (t.lo[1]..t.hi[1]).all(|y| {
                                let (g, l) = row(y, z, t.lo[0], t.hi[0] - t.lo[0]);
                                label[g].iter().all(|&c| c == id) && !taken[l].contains(&true)
                            })
                        })
                };
                let seed = [x, y, z];
                let best = ORDERS
                    .iter()
                    .map(|&o| grow_while(&grid.n, seed, o, &free))
                    .fold(GBox::cell(seed), |a, b| {
                        if b.volume() > a.volume() { b } else { a }
                    });
                for z in best.lo[2]..best.hi[2] {
                    for y in best.lo[1]..best.hi[1] {
                        taken[row(y, z, best.lo[0], best.hi[0] - best.lo[0]).1].fill(true);
                    }
                }
                out.push(best);
            }
        }
    }
    out
}

/// True when the bounding box `bb` of uncovered component `id` (`count` cells) is one passage
/// (a hole, a doorway, a hatch; or free cells against a ragged wall, a pocket). It meets no
/// room box, and either it holds no open cell but the component's, and it is thinner than a
/// room on some axis ([`Rooms::leftover_cells`]: it lies inside a wall, a lid or a slab) or no
/// layer of it mostly blocked has cells of the component on both sides ([`separated`]: a box
/// across a wall with strips of free space on its two sides, what rooms left beside a
/// doorway, would reach through the wall beside the opening); or it holds recesses besides
/// ([`mark_recesses`]: the cells beside a hole on a lid's face), and then on such a thin axis
/// every cell of the component lies on a line of the box open from side to side.
fn hole_box(
    grid: &Grid,
    rooms: &Rooms,
    label: &[u32],
    (id, count): (u32, usize),
    bb: &GBox,
) -> bool {
    let thin = |t: usize| bb.hi[t] - bb.lo[t] < rooms.leftover_cells[t];
    if rooms.boxes.iter().any(|r| overlaps(r, bb)) {
        return false;
    }
    if bb.volume() - grid.blocked(bb) as usize == count {
        return (0..3).any(thin) || !separated(grid, label, id, bb);
    }
    grid.cells(*bb)
        .all(|c| !grid.open[c] || label[c] == id || rooms.covered[c])
        && (0..3).any(|t| thin(t) && through_lines(grid, label, id, bb, t))
}

/// True when some layer of `bb` across an axis is at least three quarters blocked and has
/// cells of component `id` on both sides (a wall with a doorway between two strips of free
/// cells; not a cabinet under the free cells along a wall, which leaves half the layer open).
fn separated(grid: &Grid, label: &[u32], id: u32, bb: &GBox) -> bool {
    let e = [0, 1, 2].map(|k| bb.hi[k] - bb.lo[k]);
    let mut per_layer = [vec![0usize; e[0]], vec![0; e[1]], vec![0; e[2]]];
    for c in grid.cells(*bb).filter(|&c| label[c] == id) {
        let p = grid.coords(c);
        for k in 0..3 {
            per_layer[k][p[k] - bb.lo[k]] += 1;
        }
    }
    (0..3).any(|k| {
        (1..e[k].saturating_sub(1)).any(|l| {
            let mut layer = *bb;
            layer.lo[k] = bb.lo[k] + l;
            layer.hi[k] = bb.lo[k] + l + 1;
            4 * grid.blocked(&layer) as usize >= 3 * layer.volume()
                && per_layer[k][..l].iter().any(|&n| n > 0)
                && per_layer[k][l + 1..].iter().any(|&n| n > 0)
        })
    })
}

/// True when every cell of component `id` in `bb` lies on a line of `bb` along `axis` that is
/// open from one side of the box to the other.
fn through_lines(grid: &Grid, label: &[u32], id: u32, bb: &GBox, axis: usize) -> bool {
    let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
    (bb.lo[a]..bb.hi[a]).all(|u| {
        (bb.lo[b]..bb.hi[b]).all(|v| {
            let mut line = *bb;
            line.lo[a] = u;
            line.hi[a] = u + 1;
            line.lo[b] = v;
            line.hi[b] = v + 1;
            grid.is_open(&line) || grid.cells(line).all(|c| label[c] != id)
        })
    })
}

/// Extends each face of `b` while open, up to `margin` cells; says along which axes it grew.
fn extend(grid: &Grid, b: GBox, margin: [usize; 3]) -> (GBox, [bool; 3]) {
    let mut ext = b;
    let mut extended = [false; 3];
    for axis in 0..3 {
        for upper in [false, true] {
            for _ in 0..margin[axis] {
                match ext.layer(axis, upper, &grid.n) {
                    Some(t) if grid.is_open(&t) => {
                        ext.push(axis, upper);
                        extended[axis] = true;
                    }
                    _ => break,
                }
            }
        }
    }
    (ext, extended)
}

/// Recesses of a ragged wall are no passage: this deep, in cells, at most.
pub const RECESS_CELLS: usize = 2;

/// Step 4, first: the open cells just outside a room's faces that end against an obstacle
/// within [`RECESS_CELLS`] (the recesses of a ragged wall, the gaps behind a bump) count as
/// covered by the room, so that they make no sliver of a passage. A doorway goes through.
fn mark_recesses(grid: &Grid, rooms: &mut Rooms) {
    let n = grid.n;
    let step = [1, n[0], n[0] * n[1]];
    let boxes = rooms.boxes.clone();
    let mut walk = Vec::with_capacity(RECESS_CELLS);
    for b in &boxes {
        for axis in 0..3 {
            for upper in [false, true] {
                let Some(face) = b.layer(axis, upper, &n) else {
                    continue;
                };
                for start in grid.cells(face) {
                    walk.clear();
                    let mut at = start;
                    let mut t = if upper {
                        face.lo[axis]
                    } else {
                        face.hi[axis] - 1
                    };
                    let ends = loop {
                        if !grid.open[at] {
                            break true;
                        }
                        if rooms.covered[at] || walk.len() == RECESS_CELLS {
                            break false;
                        }
                        walk.push(at);
                        if upper && t + 1 < n[axis] {
                            t += 1;
                            at += step[axis];
                        } else if !upper && t > 0 {
                            t -= 1;
                            at -= step[axis];
                        } else {
                            break true; // the workspace's side
                        }
                    };
                    if ends {
                        for &c in &walk {
                            rooms.covered[c] = true;
                        }
                    }
                }
            }
        }
    }
}

/// Step 4: passages from the open cells no room covers. A box the smallest object cannot pass
/// (`fits`, given the axes it was extended along; see [`opening_fits`]) joins nothing and is
/// dropped.
fn passages(
    grid: &Grid,
    rooms: &Rooms,
    margin: [usize; 3],
    (fits, holds): (&dyn Fn(&GBox, &[bool; 3]) -> bool, &dyn Fn(&GBox) -> bool),
    labels: Vec<u32>,
) -> Vec<(GBox, [bool; 3])> {
    let (label, comps) = components_in(grid, |i| grid.open[i] && !rooms.covered[i], labels);
    let mut out = Vec::new();
    for (id, &(count, bb)) in comps.iter().enumerate() {
        if count < MIN_PASSAGE_CELLS {
            continue;
        }
        for b in component_boxes(grid, rooms, &label, (id as u32, count), bb) {
            let (e, extended) = extend(grid, b, margin);
            if fits(&b, &extended) && e.volume() >= MIN_PASSAGE_CELLS {
                out.push((e, extended));
            }
        }
    }
    out.sort();
    out.dedup();
    prune_dead_ends(&rooms.boxes, out, holds)
}

/// True when an object `width` wide passes a passage box of sides `e` (metres) that was
/// extended along the axes `through`: across one of those axes both other sides are at least
/// `width` (the depth through a wall is no opening: a slit where a wall piece is missing is
/// narrower than the object however thick the wall). A box extended along no axis (free cells
/// beside furniture) passes when its middle side is at least `width`.
fn opening_fits(e: &[f64; 3], through: &[bool; 3], width: f64) -> bool {
    if !through.iter().any(|t| *t) {
        let mut s = *e;
        s.sort_by(f64::total_cmp);
        return s[1] >= width;
    }
    (0..3).any(|t| through[t] && (0..3).all(|k| k == t || e[k] >= width))
}

/// True if two boxes overlap or share a face (of positive area).
fn meets(a: &GBox, b: &GBox) -> bool {
    let closed = (0..3).all(|k| a.lo[k] <= b.hi[k] && b.lo[k] <= a.hi[k]);
    let open = (0..3)
        .filter(|&k| a.lo[k] < b.hi[k] && b.lo[k] < a.hi[k])
        .count();
    closed && open >= 2
}

/// A passage joins places: one that meets fewer than two others (rooms or passages kept) and
/// cannot hold the smallest object (`holds` false: a sliver along a ragged wall, a pocket
/// behind a bump) is dropped, until every such passage joins two. An alcove the object fits
/// in stays a place of its own.
fn prune_dead_ends(
    rooms: &[GBox],
    mut ps: Vec<(GBox, [bool; 3])>,
    holds: &dyn Fn(&GBox) -> bool,
) -> Vec<(GBox, [bool; 3])> {
    loop {
        let keep: Vec<bool> = ps
            .iter()
            .enumerate()
            .map(|(i, (b, _))| {
                let r = rooms.iter().filter(|r| meets(r, b)).count();
                let p = ps
                    .iter()
                    .enumerate()
                    .filter(|(j, (o, _))| *j != i && meets(o, b))
                    .count();
                r + p >= 2 || holds(b)
            })
            .collect();
        if keep.iter().all(|k| *k) {
            return ps;
        }
        let mut k = keep.into_iter();
        ps.retain(|_| k.next().unwrap_or(true));
    }
}

fn complexity_of(clearance: f64, object_size: f64) -> Complexity {
    let r = clearance / object_size;
    if r >= 3.0 {
        Complexity::Low
    } else if r >= 2.0 {
        Complexity::Average
    } else if r >= 1.2 {
        Complexity::High
    } else {
        Complexity::VeryHigh
    }
}

/// Identifies the places of the free space.
pub fn identify_places(fs: &FreeSpace, params: &IdentificationParams) -> Vec<IdentifiedPlace> {
    let size = fs.min_cell_size();
    let root = *fs.root();
    let cells_of = |metres: f64, axis: usize| (metres / size[axis] - 1e-9).ceil().max(1.0) as usize;
    let to_region = |b: &GBox| Region {
        min: [0, 1, 2].map(|i| root.mins[i] + b.lo[i] as f64 * size[i]),
        max: [0, 1, 2].map(|i| root.mins[i] + b.hi[i] as f64 * size[i]),
    };
    let min_cells = [0, 1, 2].map(|i| cells_of(params.min_extent, i));
    let fit = (params.min_width / size.max()).floor() as usize;
    let (grid, seen_through, scratch) = open_cells(fs, min_cells, fit);
    let mut rooms = Rooms {
        boxes: Vec::new(),
        covered: vec![false; grid.len()],
        min_cells,
        leftover_cells: [0, 1, 2].map(|i| cells_of(params.min_extent.max(params.object_size), i)),
    };
    lattice_rooms(&grid, &mut rooms);
    let scratch = leftover_rooms(&grid, &mut rooms, scratch);
    mark_recesses(&grid, &mut rooms);
    let margin = [0, 1, 2].map(|i| (params.margin / size[i]).round() as usize);
    let fits = |b: &GBox, through: &[bool; 3]| {
        let e = [0, 1, 2].map(|k| (b.hi[k] - b.lo[k]) as f64 * size[k]);
        opening_fits(&e, through, params.min_width - size.max())
    };
    let holds = |b: &GBox| {
        (0..3).all(|k| (b.hi[k] - b.lo[k]) as f64 * size[k] >= params.min_width.max(size[k]))
    };
    let ps = passages(&grid, &rooms, margin, (&fits, &holds), scratch);
    let cluttered = |b: &GBox| grid.cells(*b).any(|c| seen_through[c]);
    let mut room_boxes = rooms.boxes;
    room_boxes.sort();
    let mut frags: Vec<Fragment> = room_boxes
        .into_iter()
        .map(|b| Fragment {
            b,
            room: true,
            extended: [false; 3],
            open: true,
        })
        .collect();
    frags.extend(ps.into_iter().map(|(b, extended)| Fragment {
        b,
        room: false,
        extended,
        open: grid.is_open(&b),
    }));
    let plates: Vec<bool> = (0..grid.n[2])
        .map(|z| {
            let layer = GBox {
                lo: [0, 0, z],
                hi: [grid.n[0], grid.n[1], z + 1],
            };
            2 * grid.blocked(&layer) as usize >= layer.volume()
        })
        .collect();
    let groups = fragments::group(&frags, &[size.x, size.y, size.z], &plates);
    groups
        .iter()
        .map(|g| {
            let clearance = |f: &Fragment| clearance_of(&to_region(&f.b), f.room, &f.extended);
            // A group's clearance is its largest box's (rooms before passages).
            let main = g
                .iter()
                .map(|&i| &frags[i])
                .max_by_key(|f| (f.room, f.b.volume()))
                .unwrap_or(&frags[g[0]]);
            let mut members: Vec<&Fragment> = g.iter().map(|&i| &frags[i]).collect();
            members.sort_by_key(|f| (!f.room, std::cmp::Reverse(f.b.volume()), f.b));
            let boxes: Vec<GBox> = members.iter().map(|f| f.b).collect();
            let parts = if boxes.len() > 1 {
                fragments::disjoint(&boxes).iter().map(&to_region).collect()
            } else {
                Vec::new()
            };
            let c = clearance(main);
            IdentifiedPlace {
                region: to_region(&bounds(&boxes)),
                parts,
                complexity: complexity_of(c, params.object_size),
                room: main.room,
                clearance: c,
                cluttered: boxes.iter().any(&cluttered),
            }
        })
        .collect()
}

/// The clearance of one box: a room's smallest side; a passage's smallest side across the
/// directions it was extended in.
fn clearance_of(r: &Region, room: bool, extended: &[bool; 3]) -> f64 {
    let e = r.extents();
    let smallest = e.iter().cloned().fold(f64::MAX, f64::min);
    if room {
        return smallest;
    }
    (0..3)
        .filter(|&i| !extended[i])
        .map(|i| e[i])
        .reduce(f64::min)
        .unwrap_or(smallest)
}

/// The bounding box of boxes.
fn bounds(boxes: &[GBox]) -> GBox {
    GBox {
        lo: [0, 1, 2].map(|k| boxes.iter().map(|b| b.lo[k]).min().unwrap_or(0)),
        hi: [0, 1, 2].map(|k| boxes.iter().map(|b| b.hi[k]).max().unwrap_or(0)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: [usize; 3], blocked: &[[usize; 3]]) -> Grid {
        let mut open = vec![true; n[0] * n[1] * n[2]];
        for p in blocked {
            open[(p[2] * n[1] + p[1]) * n[0] + p[0]] = false;
        }
        Grid::new(n, open)
    }

    /// The cell-by-cell flood fill `components` replaced (kept as the reference).
    fn components_by_flood_fill(
        grid: &Grid,
        member: impl Fn(usize) -> bool,
    ) -> (Vec<u32>, Vec<(usize, GBox)>) {
        let mut label = vec![u32::MAX; grid.len()];
        let mut comps = Vec::new();
        let mut stack = Vec::new();
        for start in 0..grid.len() {
            if label[start] != u32::MAX || !member(start) {
                continue;
            }
            let id = comps.len() as u32;
            label[start] = id;
            stack.push(start);
            let mut count = 0usize;
            let mut bb = GBox {
                lo: [usize::MAX; 3],
                hi: [0; 3],
            };
            while let Some(c) = stack.pop() {
                count += 1;
                let p = grid.coords(c);
                for i in 0..3 {
                    bb.lo[i] = bb.lo[i].min(p[i]);
                    bb.hi[i] = bb.hi[i].max(p[i] + 1);
                }
                let step = [1, grid.n[0], grid.n[0] * grid.n[1]];
                for axis in 0..3 {
                    if p[axis] > 0 {
                        let q = c - step[axis];
                        if label[q] == u32::MAX && member(q) {
                            label[q] = id;
                            stack.push(q);
                        }
                    }
                    if p[axis] + 1 < grid.n[axis] {
                        let q = c + step[axis];
                        if label[q] == u32::MAX && member(q) {
                            label[q] = id;
                            stack.push(q);
                        }
                    }
                }
            }
            comps.push((count, bb));
        }
        (label, comps)
    }

    #[test]
    fn run_labelling_gives_the_components_of_the_flood_fill() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for round in 0..40 {
            let n = [
                1 + (next() % 12) as usize,
                1 + (next() % 9) as usize,
                1 + (next() % 7) as usize,
            ];
            let percent = 10 + (round % 8) * 10;
            let open: Vec<bool> = (0..n[0] * n[1] * n[2])
                .map(|_| next() % 100 >= percent)
                .collect();
            let g = Grid::new(n, open);
            assert_eq!(
                components(&g, |i| g.open[i]),
                components_by_flood_fill(&g, |i| g.open[i]),
                "grid {n:?}, {percent} % blocked"
            );
        }
    }

    #[test]
    fn prefix_sums_count_blocked_cells_of_any_box() {
        let g = grid([5, 4, 3], &[[1, 1, 1], [4, 3, 2], [0, 0, 0]]);
        let all = GBox {
            lo: [0; 3],
            hi: [5, 4, 3],
        };
        assert_eq!(g.blocked(&all), 3);
        let b = GBox {
            lo: [1, 1, 1],
            hi: [5, 4, 3],
        };
        assert_eq!(g.blocked(&b), 2);
        assert!(g.is_open(&GBox {
            lo: [2, 0, 0],
            hi: [4, 4, 3]
        }));
    }

    #[test]
    fn grow_by_bisection_finds_the_box_of_layer_by_layer_growth() {
        // Random grids from 0 to 60 % blocked, every open cell a seed, every order: the
        // doubling-and-bisection search must stop at the same face as one layer at a time.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for round in 0..24 {
            let n = [
                3 + (next() % 9) as usize,
                2 + (next() % 8) as usize,
                1 + (next() % 6) as usize,
            ];
            let len = n[0] * n[1] * n[2];
            let percent = (round % 4) * 20;
            let open: Vec<bool> = (0..len).map(|_| next() % 100 >= percent).collect();
            let g = Grid::new(n, open);
            for i in (0..len).filter(|&i| g.open[i]) {
                for o in ORDERS {
                    let slow = grow_while(&g.n, g.coords(i), o, &|t| g.is_open(t));
                    assert_eq!(
                        grow(&g, g.coords(i), o),
                        slow,
                        "grid {n:?}, seed {i}, order {o:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_component_whose_box_holds_other_free_cells_is_cut_into_its_own_boxes() {
        // All 4x4x1 cells free; the component is an L (row y = 0 and column x = 0), the other
        // cells belong to something else (a room): its bounding box may not be the passage.
        let n = [4, 4, 1];
        let g = grid(n, &[]);
        let label: Vec<u32> = (0..16)
            .map(|i| if i % 4 == 0 || i < 4 { 0 } else { 1 })
            .collect();
        let bb = GBox {
            lo: [0; 3],
            hi: [4, 4, 1],
        };
        // Thin (one cell high, rooms are two), in no room box.
        let rooms = Rooms {
            boxes: Vec::new(),
            covered: vec![false; 16],
            min_cells: [1; 3],
            leftover_cells: [2; 3],
        };
        let boxes = component_boxes(&g, &rooms, &label, (0, 7), bb);
        assert_eq!(boxes.iter().map(GBox::volume).sum::<usize>(), 7);
        assert!(boxes.len() == 2, "{boxes:?}");
        assert!(boxes.iter().all(|b| g.cells(*b).all(|c| label[c] == 0)));
        // Alone, the L is one passage: its box holds blocked cells but no other free cell.
        let blocked: Vec<[usize; 3]> = (1..4)
            .flat_map(|y| (1..4).map(move |x| [x, y, 0]))
            .collect();
        let g = grid(n, &blocked);
        let (label, comps) = components(&g, |i| g.open[i]);
        assert_eq!(comps.len(), 1);
        assert_eq!(comps[0].0, 7);
        assert_eq!(
            component_boxes(&g, &rooms, &label, (0, 7), comps[0].1),
            vec![bb]
        );
        // Not when it is as thick as a room: the box would reach through the wall.
        let thick = Rooms {
            leftover_cells: [1; 3],
            ..rooms
        };
        assert_eq!(
            component_boxes(&g, &thick, &label, (0, 7), comps[0].1).len(),
            2
        );
    }
}
