//! The *Topological graph*: borders are nodes, places are edges (paper Fig. 4c, 5).
//!
//! Within each place, every pair of its borders is joined by an edge carrying the place and
//! the distance between the two border centres. The graph is shared and never mutated by a
//! query: planners add their temporary start and goal nodes to a copy or virtually.

use crate::border::Border;
use crate::ids::{BorderId, PlaceId};
use crate::place::Place;
use crate::pose::distance as dist;
use petgraph::graph::{NodeIndex, UnGraph};
use petgraph::visit::EdgeRef;
use serde::{Deserialize, Serialize};

/// The attribute of a graph edge: the place it crosses and the distance between the centres of
/// the two borders it joins.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlaceEdge {
    /// The place crossed.
    pub place: PlaceId,
    /// Distance between border centres, metres.
    pub distance: f64,
}

/// One edge of the graph as plain data (for printing and JSON).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraphEdge {
    /// The place crossed.
    pub place: PlaceId,
    /// Lower border id.
    pub from: BorderId,
    /// Higher border id.
    pub to: BorderId,
    /// Distance between border centres, metres.
    pub distance: f64,
}

/// The topological graph. Node index `i` is border `BorderId(i)`.
#[derive(Clone, Debug)]
pub struct TopologicalGraph {
    graph: UnGraph<BorderId, PlaceEdge>,
}

impl TopologicalGraph {
    /// Builds the graph from places and their borders (edges in place order, then border pairs).
    pub fn build(places: &[Place], borders: &[Border]) -> Self {
        let mut graph = UnGraph::with_capacity(borders.len(), borders.len() * 2);
        for b in borders {
            graph.add_node(b.id);
        }
        for p in places {
            let of_place: Vec<&Border> = borders.iter().filter(|b| b.touches(p.id)).collect();
            for (i, a) in of_place.iter().enumerate() {
                for b in &of_place[i + 1..] {
                    graph.add_edge(
                        NodeIndex::new(a.id.index()),
                        NodeIndex::new(b.id.index()),
                        PlaceEdge {
                            place: p.id,
                            distance: dist(&a.center, &b.center),
                        },
                    );
                }
            }
        }
        Self { graph }
    }

    /// The petgraph graph (read-only).
    pub fn graph(&self) -> &UnGraph<BorderId, PlaceEdge> {
        &self.graph
    }

    /// Every edge as plain data, sorted by (place, from, to).
    pub fn edges(&self) -> Vec<GraphEdge> {
        let mut v: Vec<GraphEdge> = self
            .graph
            .edge_references()
            .map(|e| {
                let a = *self.graph.node_weight(e.source()).unwrap_or(&BorderId(0));
                let b = *self.graph.node_weight(e.target()).unwrap_or(&BorderId(0));
                GraphEdge {
                    place: e.weight().place,
                    from: a.min(b),
                    to: a.max(b),
                    distance: e.weight().distance,
                }
            })
            .collect();
        v.sort_by_key(|x| (x.place, x.from, x.to));
        v
    }

    /// Number of border nodes.
    pub fn node_count(&self) -> usize {
        self.graph.node_count()
    }

    /// Number of place edges.
    pub fn edge_count(&self) -> usize {
        self.graph.edge_count()
    }

    /// Sorted list of connected components (each a sorted list of border ids).
    pub fn components(&self) -> Vec<Vec<BorderId>> {
        let n = self.graph.node_count();
        let mut comp = vec![usize::MAX; n];
        let mut out: Vec<Vec<BorderId>> = Vec::new();
        for s in 0..n {
            if comp[s] != usize::MAX {
                continue;
            }
            let c = out.len();
            let mut stack = vec![s];
            comp[s] = c;
            let mut members = Vec::new();
            while let Some(u) = stack.pop() {
                members.push(BorderId(u as u32));
                for v in self.graph.neighbors(NodeIndex::new(u)) {
                    if comp[v.index()] == usize::MAX {
                        comp[v.index()] = c;
                        stack.push(v.index());
                    }
                }
            }
            members.sort();
            out.push(members);
        }
        out.sort();
        out
    }
}
