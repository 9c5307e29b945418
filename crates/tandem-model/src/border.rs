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

/// Computes every border of `places`, in (lower id, higher id) order, so ids are stable:
///
/// * two places that **overlap** (positive volume) get the overlap as their border;
/// * two places that **touch**, sharing a face rectangle at least `contact.min_side` wide on
///   both of its axes, get a slab `contact.thickness` thick centred on that rectangle, when
///   `contact.free` says the slab is free space (so that no border crosses an obstacle: two
///   rooms drawn up to the two faces of a wall touch nothing but the wall).
pub fn compute_borders(places: &[Place], contact: &Contact<'_>) -> Vec<Border> {
    let mut out = Vec::new();
    for (i, a) in places.iter().enumerate() {
        for b in &places[i + 1..] {
            let region = a
                .region
                .intersection(&b.region)
                .or_else(|| touching_slab(&a.region, &b.region, contact))
                .filter(|r| (contact.keep)(a, b, r));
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
    (contact.free)(&slab).then_some(slab)
}
