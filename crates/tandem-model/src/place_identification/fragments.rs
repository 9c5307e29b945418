//! Step 5 of identification: fragments separated by no real doorway are one place.
//!
//! Rooms and passages are boxes; an L-shaped or open-plan room is several. Two room boxes
//! that meet (overlap, or share a face: free space on both sides, no wall between) are one
//! room, unless their contact is a doorway: lower than the taller box (a lintel above it: a
//! box grown into a doorway), or a *door-width gap* (narrower than [`DOOR_ASPECT`] of its
//! height). A passage through a wall (extended along one horizontal axis only) joins the
//! rooms it meets into one when it is open from their floor to their ceiling and not a
//! door-width gap: a wide opening that leaves stubs of wall, not a doorway (a doorway has a
//! lintel, or a sill, or is a door-width gap; a hatch or a hole pierces a slab or a lid and
//! is always one). Last, a passage all of whose neighbours belong to one room (a pocket, an
//! alcove, the free cells beside a cabinet) becomes part of that room.
//!
//! The boxes of a group are made disjoint (later ones less earlier ones), so that the place
//! is their union and its volume their sum.

use super::{GBox, meets};

/// One box of the raw identification, before grouping.
pub(super) struct Fragment {
    /// The box, in cells.
    pub(super) b: GBox,
    /// A room (true) or a passage.
    pub(super) room: bool,
    /// For a passage, the axes it was extended along (see `extend`).
    pub(super) extended: [bool; 3],
    /// Every cell of the box is open (a passage that is the bounding box of its cells may
    /// hold the wall around them).
    pub(super) open: bool,
}

/// Union–find over fragment indices.
struct Sets(Vec<usize>);

impl Sets {
    fn find(&mut self, mut i: usize) -> usize {
        while self.0[i] != i {
            self.0[i] = self.0[self.0[i]];
            i = self.0[i];
        }
        i
    }

    /// Joins the sets of `a` and `b`, the lower root kept (so that results do not depend on
    /// the order of the unions).
    fn union(&mut self, a: usize, b: usize) {
        let (x, y) = (self.find(a), self.find(b));
        let (lo, hi) = (x.min(y), x.max(y));
        self.0[hi] = lo;
    }
}

/// An opening narrower than this share of its height is a door-width gap (a door is about
/// 0.9 m by 2.1 m in a storey of 2.5 m or more: under 0.4), a doorway even without a lintel.
pub const DOOR_ASPECT: f64 = 0.4;

/// True when a horizontal opening `width` metres wide, from cell `lo` to cell `hi` in z
/// (cells `dz` metres high), is not a door-width gap.
fn wide(width: f64, lo: usize, hi: usize, dz: f64) -> bool {
    width >= DOOR_ASPECT * (hi - lo) as f64 * dz
}

/// The contact of two meeting boxes: the extents of their overlap on each axis.
fn contact(a: &GBox, b: &GBox) -> GBox {
    GBox {
        lo: [0, 1, 2].map(|k| a.lo[k].max(b.lo[k])),
        hi: [0, 1, 2].map(|k| a.hi[k].min(b.hi[k])),
    }
}

/// True when two meeting room boxes are one room. Across a vertical face, or overlapping,
/// their contact must reach as high as the taller of the two (no lintel: a box grown into a
/// doorway is lower than the room it opens from) and, across a face, not be a door-width
/// gap. Across a horizontal face (a box over another: the room above a low enclosure, over
/// the free ring around it), they are one room unless a plate (`plates`: the layers at least
/// half blocked, slabs) lies against that face: a box grown into a hatch is not the room.
fn rooms_join(a: &GBox, b: &GBox, size: &[f64; 3], plates: &[bool]) -> bool {
    let c = contact(a, b);
    let e = [0, 1, 2].map(|k| c.hi[k] - c.lo[k]);
    let no_lintel = c.hi[2] >= a.hi[2].max(b.hi[2]);
    // The axis of a face contact is the one where the overlap is empty.
    match (0..3).find(|&k| e[k] == 0) {
        Some(2) => {
            let z = c.lo[2];
            let plate = |l: Option<usize>| l.and_then(|l| plates.get(l)).copied().unwrap_or(false);
            !plate(z.checked_sub(1)) && !plate(Some(z))
        }
        Some(k) => no_lintel && wide(e[1 - k] as f64 * size[1 - k], c.lo[2], c.hi[2], size[2]),
        None => no_lintel,
    }
}

/// True when passage `p` is a wide opening into every room box in `met`, all open and open
/// from their floor to their ceiling: through one horizontal axis (it was extended along that one
/// alone), no lintel, no sill, not a door-width gap.
fn wide_opening(p: &Fragment, met: &[&GBox], size: &[f64; 3]) -> bool {
    let through: Vec<usize> = (0..3).filter(|&k| p.extended[k]).collect();
    let &[t] = through.as_slice() else {
        return false;
    };
    if t == 2 || met.len() < 2 || !p.open {
        return false;
    }
    let width = (p.b.hi[1 - t] - p.b.lo[1 - t]) as f64 * size[1 - t];
    wide(width, p.b.lo[2], p.b.hi[2], size[2])
        && met
            .iter()
            .all(|r| p.b.lo[2] <= r.lo[2] && p.b.hi[2] >= r.hi[2])
}

/// The groups of fragments that are one place, each sorted, in order of their first member
/// (`size`: the cell's sides, metres; `plates`: per layer of cells, whether it is at least
/// half blocked).
pub(super) fn group(frags: &[Fragment], size: &[f64; 3], plates: &[bool]) -> Vec<Vec<usize>> {
    let n = frags.len();
    let mut sets = Sets((0..n).collect());
    let rooms: Vec<usize> = (0..n).filter(|&i| frags[i].room).collect();
    for (k, &i) in rooms.iter().enumerate() {
        for &j in &rooms[k + 1..] {
            if meets(&frags[i].b, &frags[j].b) && rooms_join(&frags[i].b, &frags[j].b, size, plates)
            {
                sets.union(i, j);
            }
        }
    }
    let neighbours: Vec<Vec<usize>> = (0..n)
        .map(|i| {
            (0..n)
                .filter(|&j| j != i && meets(&frags[i].b, &frags[j].b))
                .collect()
        })
        .collect();
    for i in (0..n).filter(|&i| !frags[i].room) {
        let met: Vec<&GBox> = neighbours[i]
            .iter()
            .filter(|&&j| frags[j].room)
            .map(|&j| &frags[j].b)
            .collect();
        if wide_opening(&frags[i], &met, size) {
            for &j in neighbours[i].iter().filter(|&&j| frags[j].room) {
                sets.union(i, j);
            }
        }
    }
    absorb_pockets(frags, &neighbours, &mut sets);
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut slot = vec![usize::MAX; n];
    for i in 0..n {
        let r = sets.find(i);
        if slot[r] == usize::MAX {
            slot[r] = groups.len();
            groups.push(Vec::new());
        }
        groups[slot[r]].push(i);
    }
    groups
}

/// A passage all of whose neighbours are in one group holding a room joins it (repeated:
/// a pocket behind a pocket).
fn absorb_pockets(frags: &[Fragment], neighbours: &[Vec<usize>], sets: &mut Sets) {
    loop {
        let mut changed = false;
        for i in (0..frags.len()).filter(|&i| !frags[i].room) {
            let own = sets.find(i);
            let mut others: Vec<usize> = neighbours[i]
                .iter()
                .map(|&j| sets.find(j))
                .filter(|&g| g != own)
                .collect();
            others.sort_unstable();
            others.dedup();
            let &[g] = others.as_slice() else {
                continue;
            };
            let has_room = (0..frags.len()).any(|j| frags[j].room && sets.find(j) == g);
            if has_room {
                sets.union(i, g);
                changed = true;
            }
        }
        if !changed {
            return;
        }
    }
}

/// `a` less `b`, as disjoint boxes (up to six).
fn subtract(a: &GBox, b: &GBox) -> Vec<GBox> {
    if !super::overlaps(a, b) {
        return vec![*a];
    }
    let mut out = Vec::new();
    let mut rest = *a;
    for k in 0..3 {
        if rest.lo[k] < b.lo[k] {
            let mut p = rest;
            p.hi[k] = b.lo[k];
            out.push(p);
            rest.lo[k] = b.lo[k];
        }
        if rest.hi[k] > b.hi[k] {
            let mut p = rest;
            p.lo[k] = b.hi[k];
            out.push(p);
            rest.hi[k] = b.hi[k];
        }
    }
    out
}

/// The boxes of a group made disjoint: each box less every earlier one.
pub(super) fn disjoint(boxes: &[GBox]) -> Vec<GBox> {
    let mut out: Vec<GBox> = Vec::new();
    for b in boxes {
        let mut pieces = vec![*b];
        for o in &out {
            pieces = pieces.iter().flat_map(|p| subtract(p, o)).collect();
        }
        out.extend(pieces);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const C: [f64; 3] = [0.1; 3];

    fn b(lo: [usize; 3], hi: [usize; 3]) -> GBox {
        GBox { lo, hi }
    }

    fn room(lo: [usize; 3], hi: [usize; 3]) -> Fragment {
        Fragment {
            b: b(lo, hi),
            room: true,
            extended: [false; 3],
            open: true,
        }
    }

    fn passage(lo: [usize; 3], hi: [usize; 3], along: usize) -> Fragment {
        let mut extended = [false; 3];
        extended[along] = true;
        Fragment {
            b: b(lo, hi),
            room: false,
            extended,
            open: true,
        }
    }

    #[test]
    fn an_l_shaped_room_is_one_place_two_rooms_through_a_door_are_two() {
        // Two arms sharing a face: one room.
        let l = [room([0, 0, 0], [10, 4, 8]), room([0, 4, 0], [4, 10, 8])];
        assert_eq!(group(&l, &C, &[]), vec![vec![0, 1]]);
        // Meeting through a contact narrower than 0.4 of its height: a door-width gap.
        let gap = [room([0, 0, 0], [10, 3, 10]), room([0, 3, 0], [3, 10, 10])];
        assert_eq!(group(&gap, &C, &[]).len(), 2);
        // A box grown into a doorway (lower than the room: a lintel) is not the room.
        let lintel = [room([0, 0, 0], [10, 10, 10]), room([10, 2, 0], [14, 8, 7])];
        assert_eq!(group(&lintel, &C, &[]).len(), 2);
        // Two rooms either side of a wall (x 10..11), a door 2 wide and 7 high (a lintel).
        let door = [
            room([0, 0, 0], [10, 10, 10]),
            room([11, 0, 0], [20, 10, 10]),
            passage([8, 4, 0], [13, 6, 7], 0),
        ];
        assert_eq!(group(&door, &C, &[]), vec![vec![0], vec![1], vec![2]]);
        // Full height but door-width: still a doorway.
        let slit = [
            room([0, 0, 0], [10, 10, 10]),
            room([11, 0, 0], [20, 10, 10]),
            passage([8, 4, 0], [13, 7, 10], 0),
        ];
        assert_eq!(group(&slit, &C, &[]).len(), 3);
        // A wide opening from floor to ceiling: one room.
        let wide = [
            room([0, 0, 0], [10, 10, 10]),
            room([11, 0, 0], [20, 10, 10]),
            passage([8, 2, 0], [13, 8, 10], 0),
        ];
        assert_eq!(group(&wide, &C, &[]), vec![vec![0, 1, 2]]);
        // A box over another is the same room (the free space over a low enclosure and the
        // ring around it), unless a slab lies against their contact (a box in a hatch).
        let stacked = [room([0, 0, 0], [10, 10, 10]), room([2, 2, 10], [6, 6, 20])];
        assert_eq!(group(&stacked, &C, &[false; 20]).len(), 1);
        let mut slab = [false; 20];
        slab[10] = true;
        assert_eq!(group(&stacked, &C, &slab).len(), 2);
        let into = [room([0, 0, 0], [10, 10, 10]), room([2, 2, 5], [6, 6, 14])];
        assert_eq!(group(&into, &C, &[]).len(), 2);
        // A hatch (extended along z) is always a doorway.
        let hatch = [
            room([0, 0, 0], [10, 10, 10]),
            room([0, 0, 11], [10, 10, 20]),
            passage([0, 0, 8], [10, 10, 13], 2),
        ];
        assert_eq!(group(&hatch, &C, &[]).len(), 3);
    }

    #[test]
    fn a_pocket_joins_its_only_room_and_boxes_are_made_disjoint() {
        let f = [
            room([0, 0, 0], [10, 10, 10]),
            passage([10, 2, 0], [12, 5, 10], 0),
        ];
        assert_eq!(group(&f, &C, &[]), vec![vec![0, 1]]);
        let d = disjoint(&[b([0, 0, 0], [4, 4, 4]), b([2, 2, 0], [6, 6, 4])]);
        assert_eq!(d.iter().map(GBox::volume).sum::<usize>(), 64 + 64 - 16);
        for (i, x) in d.iter().enumerate() {
            assert!(d[i + 1..].iter().all(|y| !super::super::overlaps(x, y)));
        }
    }
}
