//! The *Semantic interpreter*: maps place semantics to the costs of the topological graph
//! (paper eq. 1–3). The cost model is data ([`CostModel`]) so that a replay can swap it.

use crate::place::{Complexity, Place};
use serde::{Deserialize, Serialize};

/// How node and edge costs are computed from semantics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CostFormula {
    /// The paper's eq. (3): `C_n = C_complexity / 2` (with `C_complexity` the sum of the two
    /// places' values, i.e. their mean), `C_e = d_k · C_complexity`.
    #[default]
    Paper,
    /// Like `Paper` but edges also pay their length: `C_e = d_k · (1 + C_complexity)`.
    /// Low places then cost their distance instead of nothing.
    DistanceWeighted,
}

/// The swappable cost model of the semantic interpreter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CostModel {
    /// Which formula.
    pub formula: CostFormula,
    /// `C_complexity` for low, average, high, very high (paper: 0, 0.5, 1, 5).
    pub complexity: [f64; 4],
    /// Extra `C_complexity` added to a cluttered place (paper: 0; clutter changes the
    /// geometric strategy, not the cost).
    pub cluttered: f64,
    /// Extra cost of crossing a place whose shape tag differs from the object's shape
    /// (paper semantics: holes of the object's shape are preferred).
    pub shape_mismatch: f64,
}

impl Default for CostModel {
    fn default() -> Self {
        CostModel {
            formula: CostFormula::Paper,
            complexity: [0.0, 0.5, 1.0, 5.0],
            cluttered: 0.0,
            shape_mismatch: 10.0,
        }
    }
}

/// Turns semantics into costs.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SemanticInterpreter {
    /// The model in use.
    pub model: CostModel,
}

impl SemanticInterpreter {
    /// An interpreter with the given model.
    pub fn new(model: CostModel) -> Self {
        Self { model }
    }

    /// `C_complexity` of one place, before shape semantics.
    pub fn complexity_cost(&self, place: &Place) -> f64 {
        let base = self.model.complexity[place.complexity.index()];
        if place.cluttered {
            base + self.model.cluttered
        } else {
            base
        }
    }

    /// `C_complexity` of a place for an object of shape `object_shape`: adds
    /// `shape_mismatch` when the place carries a shape tag different from the object's.
    pub fn place_cost(&self, place: &Place, object_shape: Option<&str>) -> f64 {
        let mut c = self.complexity_cost(place);
        if let Some(tag) = &place.shape
            && object_shape != Some(tag.as_str())
        {
            c += self.model.shape_mismatch;
        }
        c
    }

    /// Node cost of the border between `a` and `b` (eq. 3: `C_n = (C_a + C_b) / 2`).
    pub fn node_cost(&self, a: &Place, b: &Place, object_shape: Option<&str>) -> f64 {
        0.5 * (self.place_cost(a, object_shape) + self.place_cost(b, object_shape))
    }

    /// Edge cost of crossing `place` over `distance` metres (eq. 3: `C_e = d_k · C`).
    pub fn edge_cost(&self, place: &Place, distance: f64, object_shape: Option<&str>) -> f64 {
        let c = self.place_cost(place, object_shape);
        match self.model.formula {
            CostFormula::Paper => distance * c,
            CostFormula::DistanceWeighted => distance * (1.0 + c),
        }
    }
}

/// Shorthand used by tests and docs: the paper's `C_complexity` of a level.
pub fn paper_complexity_cost(c: Complexity) -> f64 {
    CostModel::default().complexity[c.index()]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ids::PlaceId;
    use crate::place::Region;

    fn place(c: Complexity, shape: Option<&str>) -> Place {
        Place {
            parts: Vec::new(),
            id: PlaceId(0),
            name: "p".into(),
            region: Region {
                min: [0.0; 3],
                max: [1.0; 3],
            },
            complexity: c,
            shape: shape.map(str::to_string),
            tags: vec![],
            cluttered: false,
            declared: true,
            clearance: None,
        }
    }

    #[test]
    fn eq3_by_hand() {
        let si = SemanticInterpreter::default();
        let low = place(Complexity::Low, None);
        let vh = place(Complexity::VeryHigh, None);
        let avg = place(Complexity::Average, None);
        assert_eq!(si.node_cost(&low, &vh, None), 2.5);
        assert_eq!(si.node_cost(&avg, &vh, None), 2.75);
        assert_eq!(si.edge_cost(&vh, 2.0, None), 10.0);
        assert_eq!(si.edge_cost(&low, 7.0, None), 0.0);
        assert_eq!(paper_complexity_cost(Complexity::High), 1.0);
    }

    #[test]
    fn shape_tags_prefer_matching_holes() {
        let si = SemanticInterpreter::default();
        let tri = place(Complexity::High, Some("triangular"));
        assert_eq!(si.place_cost(&tri, Some("triangular")), 1.0);
        assert_eq!(si.place_cost(&tri, Some("star")), 11.0);
        let dw = SemanticInterpreter::new(CostModel {
            formula: CostFormula::DistanceWeighted,
            ..CostModel::default()
        });
        assert_eq!(dw.edge_cost(&place(Complexity::Low, None), 3.0, None), 3.0);
    }
}
