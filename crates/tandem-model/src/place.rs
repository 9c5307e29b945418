//! The semantic layer's *Place*: a region of the workspace with semantic attributes.

use crate::ids::PlaceId;
use nalgebra::Point3;
use parry3d_f64::bounding_volume::Aabb;
use serde::{Deserialize, Serialize};
use std::fmt;

/// An axis-aligned box region (metres), as plain data.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Lower corner.
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub min: [f64; 3],
    /// Upper corner.
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub max: [f64; 3],
}

impl Region {
    /// As a parry box.
    pub fn aabb(&self) -> Aabb {
        Aabb::new(Point3::from(self.min), Point3::from(self.max))
    }

    /// From a parry box.
    pub fn from_aabb(a: &Aabb) -> Self {
        Region {
            min: [a.mins.x, a.mins.y, a.mins.z],
            max: [a.maxs.x, a.maxs.y, a.maxs.z],
        }
    }

    /// Centre point.
    pub fn center(&self) -> [f64; 3] {
        [0, 1, 2].map(|i| 0.5 * (self.min[i] + self.max[i]))
    }

    /// Side lengths.
    pub fn extents(&self) -> [f64; 3] {
        [0, 1, 2].map(|i| self.max[i] - self.min[i])
    }

    /// Volume (0 when empty).
    pub fn volume(&self) -> f64 {
        self.extents().iter().map(|e| e.max(0.0)).product()
    }

    /// The overlap of two regions when it has positive volume.
    pub fn intersection(&self, other: &Region) -> Option<Region> {
        let min = [0, 1, 2].map(|i| self.min[i].max(other.min[i]));
        let max = [0, 1, 2].map(|i| self.max[i].min(other.max[i]));
        if (0..3).all(|i| max[i] - min[i] > 1e-9) {
            Some(Region { min, max })
        } else {
            None
        }
    }

    /// True if `p` is inside (closed box).
    pub fn contains(&self, p: &[f64; 3]) -> bool {
        (0..3).all(|i| self.min[i] <= p[i] && p[i] <= self.max[i])
    }

    /// True if `p` is inside, shrunk by `margin` on each side.
    pub fn contains_with_margin(&self, p: &[f64; 3], margin: f64) -> bool {
        (0..3).all(|i| self.min[i] + margin <= p[i] && p[i] <= self.max[i] - margin)
    }

    /// True if all values are finite and `min < max` on every axis.
    pub fn is_valid(&self) -> bool {
        (0..3).all(|i| {
            self.min[i].is_finite() && self.max[i].is_finite() && self.min[i] < self.max[i]
        })
    }
}

/// How hard a place is to cross (the paper's complexity attribute).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Complexity {
    /// Wide open.
    Low,
    /// Some care needed.
    Average,
    /// A passage that needs attention.
    High,
    /// A narrow passage.
    VeryHigh,
}

impl Complexity {
    /// All levels, lowest first.
    pub const ALL: [Complexity; 4] = [
        Complexity::Low,
        Complexity::Average,
        Complexity::High,
        Complexity::VeryHigh,
    ];

    /// Index 0..4, lowest first.
    pub fn index(self) -> usize {
        self as usize
    }
}

impl fmt::Display for Complexity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Complexity::Low => "low",
            Complexity::Average => "average",
            Complexity::High => "high",
            Complexity::VeryHigh => "very_high",
        })
    }
}

/// A *Place* of the semantic layer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Place {
    /// Its id.
    pub id: PlaceId,
    /// Its name (declared) or a generated one (`A1`, `A2`… for identified places).
    pub name: String,
    /// The region it covers: for a place made of several boxes (see [`Place::parts`]), their
    /// bounding box.
    pub region: Region,
    /// The boxes whose union is the place, when it is not one box (an identified L-shaped or
    /// open-plan room); empty for a place that is its `region`. Borders, containment and the
    /// places of a point use the parts; `region` bounds them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub parts: Vec<Region>,
    /// Complexity attribute.
    pub complexity: Complexity,
    /// Shape tag (`square`, `triangular`, `round`, `pentagonal`…), if any.
    pub shape: Option<String>,
    /// Free tags.
    pub tags: Vec<String>,
    /// Set automatically when the region meets a moving obstacle's sweep.
    pub cluttered: bool,
    /// True when declared in the scene file, false when found by place identification.
    pub declared: bool,
    /// For an identified place, the free width its complexity was judged from, metres
    /// (declared places state their complexity and have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clearance: Option<f64>,
}

impl Place {
    /// The boxes whose union is the place: its parts, or its region alone.
    pub fn boxes(&self) -> &[Region] {
        if self.parts.is_empty() {
            std::slice::from_ref(&self.region)
        } else {
            &self.parts
        }
    }

    /// True if `p` is inside one of the place's boxes (closed boxes).
    pub fn contains(&self, p: &[f64; 3]) -> bool {
        self.boxes().iter().any(|b| b.contains(p))
    }

    /// The place's volume (its boxes are disjoint), cubic metres.
    pub fn volume(&self) -> f64 {
        self.boxes().iter().map(Region::volume).sum()
    }
}
