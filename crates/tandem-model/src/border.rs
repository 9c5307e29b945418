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

/// Computes every border of `places`: each pair with an overlap of positive volume, in
/// (lower id, higher id) order, so ids are stable.
pub fn compute_borders(places: &[Place]) -> Vec<Border> {
    let mut out = Vec::new();
    for (i, a) in places.iter().enumerate() {
        for b in &places[i + 1..] {
            if let Some(region) = a.region.intersection(&b.region) {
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
