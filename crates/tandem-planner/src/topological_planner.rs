//! The *Topological planner* (§3.2.1): Dijkstra over the topological graph, with temporary
//! start and goal nodes, under the semantic costs of eq. (1)–(3).
//!
//! The shared [`tandem_model::TopologicalGraph`] is never mutated: every
//! query builds a small directed *query graph* (a copy of the border nodes plus the start
//! node `S` and the goal node `G`). Each undirected place edge `(a, b)` of the shared graph
//! becomes two arcs; the arc into border `n` carries the place's edge cost `C_e` plus the
//! border's node cost `C_n`, so the arc sum along a path is exactly eq. (2),
//! `C_path = Σ C_n + Σ C_e`. `S` joins every border of every place containing the start
//! position (or only the forced border, see [`TopologicalQuery::through`]: a copy of its node
//! that is left only into the place across it, so the path really crosses it), with the edge cost
//! of that place over the distance from the start to the border centre; every border of every
//! place containing the goal joins `G` likewise. `S` and `G` have no node cost. When a place
//! contains both positions, a direct arc `S → G` crosses it.
//!
//! The cost type [`PathCost`] is **lexicographic**: paths compare by eq. (2) cost first, then
//! by total geometric distance, so that zero-cost ties (low places cost nothing under the
//! paper's formula) are broken toward the shorter path. Remaining exact ties are broken by the
//! deterministic arc order of the query graph (borders by id, places by id), so a query always
//! yields the same path. Dijkstra is `petgraph::algo::astar` with a zero heuristic.

use crate::Result;
use crate::error::PlannerError;
use petgraph::algo::astar;
use petgraph::graph::{DiGraph, EdgeIndex, NodeIndex};
use petgraph::visit::EdgeRef;
use serde::{Deserialize, Serialize};
use std::cmp::Ordering;
use std::ops::Add;
use tandem_model::distance as dist;
use tandem_model::{BorderId, EnvironmentModel, PlaceId, SemanticInterpreter};

/// Lexicographic path cost: eq. (2) cost, then total distance (metres).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PathCost {
    /// Eq. (2) cost.
    pub cost: f64,
    /// Total geometric distance along the border centres, metres.
    pub distance: f64,
}

impl PartialOrd for PathCost {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        match self.cost.partial_cmp(&other.cost)? {
            Ordering::Equal => self.distance.partial_cmp(&other.distance),
            o => Some(o),
        }
    }
}

impl Add for PathCost {
    type Output = PathCost;
    fn add(self, o: PathCost) -> PathCost {
        PathCost {
            cost: self.cost + o.cost,
            distance: self.distance + o.distance,
        }
    }
}

/// One *Topological step*: a place to cross and the border to reach (`None` for the final
/// step, which ends at the goal).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TopologicalStep {
    /// Place crossed by the step.
    pub place: PlaceId,
    /// Border reached at the end of the step; `None` for the final step to the goal.
    pub border: Option<BorderId>,
}

/// A *Topological path*: its steps and its lexicographic cost.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TopologicalPath {
    /// Steps in order; the last one has `border: None`.
    pub steps: Vec<TopologicalStep>,
    /// Eq. (2) cost.
    pub cost: f64,
    /// Total distance start → border centres → goal, metres.
    pub distance: f64,
}

impl TopologicalPath {
    /// The borders of the path, in order.
    pub fn borders(&self) -> Vec<BorderId> {
        self.steps.iter().filter_map(|s| s.border).collect()
    }

    /// The places of the path, in order.
    pub fn places(&self) -> Vec<PlaceId> {
        self.steps.iter().map(|s| s.place).collect()
    }
}

/// A topological planning query.
#[derive(Clone, Copy, Debug)]
pub struct TopologicalQuery<'a> {
    /// Current (start) position, metres.
    pub start: [f64; 3],
    /// Goal position, metres.
    pub goal: [f64; 3],
    /// The manipulated object's shape tag (shape semantics of the cost model).
    pub object_shape: Option<&'a str>,
    /// Force the path through this border first ("plan from the current configuration
    /// through border B"). It must be a border of a place containing `start`.
    pub through: Option<BorderId>,
    /// Places that must not be crossed (fit-aware mode). Places containing the start or the
    /// goal are never excluded.
    pub excluded: &'a [PlaceId],
    /// A start or goal outside every place is taken to be in the place nearest to it when
    /// that is at most `reach` metres away (the object, of this bounding radius, overlaps it:
    /// free space along a ragged wall that no place covers). 0: containing places only.
    pub reach: f64,
}

impl<'a> TopologicalQuery<'a> {
    /// A query between two positions with no forced border and no exclusion.
    pub fn new(start: [f64; 3], goal: [f64; 3], object_shape: Option<&'a str>) -> Self {
        Self {
            start,
            goal,
            object_shape,
            through: None,
            excluded: &[],
            reach: 0.0,
        }
    }
}

/// The places containing `p`; outside every place, the place nearest to `p` if it is at most
/// `reach` away (ties by lowest id).
fn places_at(m: &EnvironmentModel, p: &[f64; 3], reach: f64) -> Vec<PlaceId> {
    let inside = m.places_containing(p);
    if !inside.is_empty() || reach <= 0.0 {
        return inside;
    }
    let gap = |r: &tandem_model::Region| {
        (0..3)
            .map(|k| (r.min[k] - p[k]).max(p[k] - r.max[k]).max(0.0))
            .map(|d| d * d)
            .sum::<f64>()
            .sqrt()
    };
    m.places
        .iter()
        .map(|pl| {
            (
                pl.boxes().iter().map(gap).fold(f64::INFINITY, f64::min),
                pl.id,
            )
        })
        .filter(|(d, _)| *d <= reach)
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(_, id)| vec![id])
        .unwrap_or_default()
}

#[derive(Clone, Copy, Debug)]
struct Arc {
    place: PlaceId,
    weight: PathCost,
}

/// The topological planner over one environment model.
#[derive(Clone, Debug)]
pub struct TopologicalPlanner<'m> {
    model: &'m EnvironmentModel,
    interpreter: SemanticInterpreter,
}

impl<'m> TopologicalPlanner<'m> {
    /// A planner using `interpreter` for the costs.
    pub fn new(model: &'m EnvironmentModel, interpreter: SemanticInterpreter) -> Self {
        Self { model, interpreter }
    }

    /// The semantic interpreter in use.
    pub fn interpreter(&self) -> &SemanticInterpreter {
        &self.interpreter
    }

    /// Eq. (3) node cost of a border for an object of shape `shape`.
    pub fn node_cost(&self, border: BorderId, shape: Option<&str>) -> f64 {
        let b = self.model.border(border);
        self.interpreter.node_cost(
            self.model.place(b.places.0),
            self.model.place(b.places.1),
            shape,
        )
    }

    fn names(&self, places: &[PlaceId]) -> String {
        places
            .iter()
            .map(|p| self.model.place(*p).name.as_str())
            .collect::<Vec<_>>()
            .join("/")
    }

    /// Finds the least expensive topological path for `q`.
    pub fn plan(&self, q: &TopologicalQuery<'_>) -> Result<TopologicalPath> {
        let m = self.model;
        let si = &self.interpreter;
        let shape = q.object_shape;
        let start_places = places_at(m, &q.start, q.reach);
        if start_places.is_empty() {
            return Err(PlannerError::OutsidePlaces {
                what: "start",
                position: q.start,
            });
        }
        let goal_places = places_at(m, &q.goal, q.reach);
        if goal_places.is_empty() {
            return Err(PlannerError::OutsidePlaces {
                what: "goal",
                position: q.goal,
            });
        }
        if let Some(b) = q.through {
            if b.index() >= m.borders.len() {
                return Err(PlannerError::UnknownBorder(b));
            }
            if !start_places.iter().any(|p| m.border(b).touches(*p)) {
                return Err(PlannerError::BorderNotAdjacent {
                    border: m.border(b).label.clone(),
                    places: self.names(&start_places),
                });
            }
        }
        let excluded = |p: PlaceId| {
            q.excluded.contains(&p) && !start_places.contains(&p) && !goal_places.contains(&p)
        };

        let nb = m.borders.len();
        let mut g: DiGraph<(), Arc> = DiGraph::with_capacity(nb + 2, 2 * m.graph.edge_count() + 16);
        for _ in 0..nb {
            g.add_node(());
        }
        let s = g.add_node(());
        let t = g.add_node(());
        let node_costs: Vec<f64> = (0..nb)
            .map(|i| self.node_cost(BorderId(i as u32), shape))
            .collect();
        // A forced border gets its own node `f`, reached only from `S` and left only into
        // the place across the border (so the path really crosses it).
        let forced = q.through.map(|b| {
            let f = g.add_node(());
            let border = m.border(b);
            let from_place = if start_places.contains(&border.places.0) {
                border.places.0
            } else {
                border.places.1
            };
            (
                b,
                f,
                from_place,
                border.other(from_place).unwrap_or(from_place),
            )
        });
        // Start arcs.
        for &p in &start_places {
            let place = m.place(p);
            for bid in m.borders_of(p) {
                let target = match forced {
                    Some((fb, f, fp, _)) if fb == bid && fp == p => f,
                    Some(_) => continue,
                    None => NodeIndex::new(bid.index()),
                };
                let d = dist(&q.start, &m.border(bid).center);
                g.add_edge(
                    s,
                    target,
                    Arc {
                        place: p,
                        weight: PathCost {
                            cost: si.edge_cost(place, d, shape) + node_costs[bid.index()],
                            distance: d,
                        },
                    },
                );
            }
        }
        // Border-to-border arcs of the shared graph, both directions.
        let shared = m.graph.graph();
        for e in shared.edge_references() {
            let w = e.weight();
            if excluded(w.place) {
                continue;
            }
            let place = m.place(w.place);
            let c = si.edge_cost(place, w.distance, shape);
            let (a, b) = (e.source().index(), e.target().index());
            if let Some((fb, f, _, across)) = forced
                && w.place == across
                && (a == fb.index() || b == fb.index())
            {
                let v = if a == fb.index() { b } else { a };
                g.add_edge(
                    f,
                    NodeIndex::new(v),
                    Arc {
                        place: w.place,
                        weight: PathCost {
                            cost: c + node_costs[v],
                            distance: w.distance,
                        },
                    },
                );
            }
            for (u, v) in [(a, b), (b, a)] {
                g.add_edge(
                    NodeIndex::new(u),
                    NodeIndex::new(v),
                    Arc {
                        place: w.place,
                        weight: PathCost {
                            cost: c + node_costs[v],
                            distance: w.distance,
                        },
                    },
                );
            }
        }
        // Goal arcs, and the direct arc when a place holds both positions.
        for &p in &goal_places {
            let place = m.place(p);
            for bid in m.borders_of(p) {
                let d = dist(&m.border(bid).center, &q.goal);
                if let Some((fb, f, _, across)) = forced
                    && fb == bid
                    && across == p
                {
                    g.add_edge(
                        f,
                        t,
                        Arc {
                            place: p,
                            weight: PathCost {
                                cost: si.edge_cost(place, d, shape),
                                distance: d,
                            },
                        },
                    );
                }
                g.add_edge(
                    NodeIndex::new(bid.index()),
                    t,
                    Arc {
                        place: p,
                        weight: PathCost {
                            cost: si.edge_cost(place, d, shape),
                            distance: d,
                        },
                    },
                );
            }
            if q.through.is_none() && start_places.contains(&p) {
                let d = dist(&q.start, &q.goal);
                g.add_edge(
                    s,
                    t,
                    Arc {
                        place: p,
                        weight: PathCost {
                            cost: si.edge_cost(place, d, shape),
                            distance: d,
                        },
                    },
                );
            }
        }

        let found = astar(
            &g,
            s,
            |n| n == t,
            |e| e.weight().weight,
            |_| PathCost::default(),
        );
        let Some((total, nodes)) = found else {
            return Err(PlannerError::NoTopologicalPath {
                start_place: self.names(&start_places),
                goal_place: self.names(&goal_places),
            });
        };
        let mut steps = Vec::with_capacity(nodes.len().saturating_sub(1));
        for w in nodes.windows(2) {
            let (u, v) = (w[0], w[1]);
            // The cheapest arc u → v (lowest index on ties) is the one Dijkstra relaxed.
            let mut best: Option<(EdgeIndex, PathCost)> = None;
            for e in g.edges_connecting(u, v) {
                let c = e.weight().weight;
                if best.is_none_or(|(_, bc)| c < bc) {
                    best = Some((e.id(), c));
                }
            }
            let Some((eid, _)) = best else {
                continue;
            };
            let place = g[eid].place;
            let border = match forced {
                _ if v == t => None,
                Some((fb, f, _, _)) if v == f => Some(fb),
                _ => Some(BorderId(v.index() as u32)),
            };
            steps.push(TopologicalStep { place, border });
        }
        Ok(TopologicalPath {
            steps,
            cost: total.cost,
            distance: total.distance,
        })
    }
}
