//! The topological layer's *Border*: the overlap region of two places.

use crate::ids::{BorderId, PlaceId};
use crate::place::{Place, Region};
use serde::{Deserialize, Serialize};

/// A *Border* `B_{i,j}`: where places `P_i` and `P_j` overlap.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Border {
    /// Its id.
    pub id: BorderId,
    /// The two places, lower id first.
    pub places: (PlaceId, PlaceId),
    /// The overlap region.
    pub region: Region,
    /// The region's centre (used for graph distances and as default milestone).
    pub center: [f64; 3],
    /// A readable label such as `B1-3` built from the place names.
    pub label: String,
}

impl Border {
    /// The other place of this border, if `p` is one of its two places.
    pub fn other(&self, p: PlaceId) -> Option<PlaceId> {
        if self.places.0 == p {
            Some(self.places.1)
        } else if self.places.1 == p {
            Some(self.places.0)
        } else {
            None
        }
    }

    /// True if `p` is one of its places.
    pub fn touches(&self, p: PlaceId) -> bool {
        self.places.0 == p || self.places.1 == p
    }
}

/// Computes every border of `places`, in (lower id, higher id) order, so ids are stable
/// (for a place of several boxes, the largest border of any of its boxes):
///
/// * two places that **overlap** (positive volume) get the overlap as their border;
/// * two places that **touch**, sharing a face rectangle at least `contact.min_side` wide on
///   both of its axes, get a slab `contact.thickness` thick centred on that rectangle, when
///   `contact.free` says the slab is free space (so that no border crosses an obstacle: two
///   rooms drawn up to the two faces of a wall touch nothing but the wall); when an obstacle
///   stands on part of the face, the slab is the largest free rectangle of the face instead.
pub fn compute_borders(places: &[Place], contact: &Contact<'_>) -> Vec<Border> {
    let mut out = Vec::new();
    for (i, a) in places.iter().enumerate() {
        for b in &places[i + 1..] {
            let region = border_region(a, b, contact);
            if let Some(region) = region {
                let label = format!(
                    "B{}-{}",
                    a.name.trim_start_matches('P'),
                    b.name.trim_start_matches('P')
                );
                out.push(Border {
                    id: BorderId(out.len() as u32),
                    places: (a.id, b.id),
                    center: region.center(),
                    region,
                    label,
                });
            }
        }
    }
    out
}

/// The border region of two places. For two boxes, their overlap or touching slab. For a
/// place of several boxes (see [`Place::parts`]), the overlaps with each single box of the
/// other place are bounded together (they lie in that box, which is free space: a passage
/// reaching into a room made of several boxes overlaps the room, not one of its boxes); the
/// largest such region, or touching slab, kept by `contact.keep` is the border (the first
/// found on ties).
fn border_region(a: &Place, b: &Place, contact: &Contact<'_>) -> Option<Region> {
    let mut best: Option<Region> = None;
    let offer = |best: &mut Option<Region>, r: Option<Region>| {
        if let Some(r) = r.filter(|r| (contact.keep)(a, b, r))
            && best.is_none_or(|c| r.volume() > c.volume())
        {
            *best = Some(r);
        }
    };
    for (one, many) in [(a, b), (b, a)] {
        for x in one.boxes() {
            offer(
                &mut best,
                many.boxes()
                    .iter()
                    .filter_map(|y| x.intersection(y))
                    .reduce(|p, q| hull(&p, &q)),
            );
        }
    }
    if best.is_none() {
        for x in a.boxes() {
            for y in b.boxes() {
                offer(&mut best, touching_slab(x, y, contact));
            }
        }
    }
    best
}

/// The bounding box of two regions.
fn hull(p: &Region, q: &Region) -> Region {
    Region {
        min: [0, 1, 2].map(|k| p.min[k].min(q.min[k])),
        max: [0, 1, 2].map(|k| p.max[k].max(q.max[k])),
    }
}

/// How [`compute_borders`] joins places that touch without overlapping.
pub struct Contact<'a> {
    /// Smallest side of a shared face that counts as a contact, metres.
    pub min_side: f64,
    /// Thickness of the border slab across the shared face, metres.
    pub thickness: f64,
    /// True when a slab is free space.
    pub free: &'a dyn Fn(&Region) -> bool,
    /// True when the border of two places over a region is wanted (a filter over both kinds).
    pub keep: &'a dyn Fn(&Place, &Place, &Region) -> bool,
}

/// The border slab of two regions sharing a face, if they do and the slab is free.
fn touching_slab(a: &Region, b: &Region, contact: &Contact<'_>) -> Option<Region> {
    let tol = 1e-9;
    let axis = (0..3)
        .find(|&k| (a.max[k] - b.min[k]).abs() <= tol || (b.max[k] - a.min[k]).abs() <= tol)?;
    let plane = if (a.max[axis] - b.min[axis]).abs() <= tol {
        a.max[axis]
    } else {
        a.min[axis]
    };
    let mut slab = Region {
        min: [0, 1, 2].map(|k| a.min[k].max(b.min[k])),
        max: [0, 1, 2].map(|k| a.max[k].min(b.max[k])),
    };
    if (0..3).any(|k| k != axis && slab.max[k] - slab.min[k] < contact.min_side - tol) {
        return None;
    }
    slab.min[axis] = plane - contact.thickness / 2.0;
    slab.max[axis] = plane + contact.thickness / 2.0;
    if (contact.free)(&slab) {
        return Some(slab);
    }
    free_part_of_slab(&slab, axis, contact)
}

/// Most tiles per axis when a shared face is searched for its free part.
const MAX_FACE_TILES: usize = 32;

/// When an obstacle stands on part of a shared face (a cupboard against the line where two
/// places meet), the largest rectangle of free tiles of the face, tiles at least
/// `contact.min_side` wide: the two places still touch through the rest.
fn free_part_of_slab(slab: &Region, axis: usize, contact: &Contact<'_>) -> Option<Region> {
    let (u, v) = match axis {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    let tiles = |k: usize| {
        let n = ((slab.max[k] - slab.min[k]) / contact.min_side).floor() as usize;
        n.clamp(1, MAX_FACE_TILES)
    };
    let (nu, nv) = (tiles(u), tiles(v));
    let edge = |k: usize, n: usize, i: usize| {
        slab.min[k] + (slab.max[k] - slab.min[k]) * i as f64 / n as f64
    };
    let tile = |i: usize, j: usize, di: usize, dj: usize| {
        let mut t = *slab;
        (t.min[u], t.max[u]) = (edge(u, nu, i), edge(u, nu, i + di));
        (t.min[v], t.max[v]) = (edge(v, nv, j), edge(v, nv, j + dj));
        t
    };
    let free: Vec<bool> = (0..nv)
        .flat_map(|j| (0..nu).map(move |i| (i, j)))
        .map(|(i, j)| (contact.free)(&tile(i, j, 1, 1)))
        .collect();
    let (i, j, di, dj) = largest_rectangle(&free, nu, nv)?;
    Some(tile(i, j, di, dj))
}

/// The largest rectangle of `true` cells in a row-major `nu × nv` grid, as
/// `(first column, first row, columns, rows)`; ties go to the first found.
fn largest_rectangle(cells: &[bool], nu: usize, nv: usize) -> Option<(usize, usize, usize, usize)> {
    let mut height = vec![0usize; nu];
    let mut best: Option<(usize, (usize, usize, usize, usize))> = None;
    for j in 0..nv {
        for i in 0..nu {
            height[i] = if cells[j * nu + i] { height[i] + 1 } else { 0 };
        }
        for i in 0..nu {
            let mut h = usize::MAX;
            for k in i..nu {
                h = h.min(height[k]);
                if h == 0 {
                    break;
                }
                let area = h * (k - i + 1);
                if best.is_none_or(|(a, _)| area > a) {
                    best = Some((area, (i, j + 1 - h, k - i + 1, h)));
                }
            }
        }
    }
    best.map(|(_, r)| r)
}

#[cfg(test)]
mod tests {
    use super::largest_rectangle;

    #[test]
    fn largest_rectangle_of_free_tiles() {
        // 4 × 3, blocked tile at (1, 1):
        let f = [
            true, true, true, true, true, false, true, true, true, true, true, true,
        ];
        assert_eq!(largest_rectangle(&f, 4, 3), Some((2, 0, 2, 3)));
        assert_eq!(largest_rectangle(&[false; 6], 3, 2), None);
        assert_eq!(largest_rectangle(&[true; 6], 3, 2), Some((0, 0, 3, 2)));
    }
}
