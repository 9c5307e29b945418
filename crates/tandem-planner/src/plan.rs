//! The output of the multilayer planner: [`Plan`] (serde: recorded to MCAP as JSON and printed
//! by `tandem plan --json`).

use crate::semantic_planner::Strategy;
use crate::topological_planner::TopologicalPath;
use serde::{Deserialize, Serialize};
use tandem_model::{BorderId, PlaceId, Pose};

/// Which geometric strategy a step uses and why (chosen by the semantic planner).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StrategyChoice {
    /// Step index in the topological path.
    pub step: usize,
    /// The strategy.
    pub strategy: Strategy,
    /// Human-readable reason, from the place semantics.
    pub reason: String,
}

/// What kind of milestone a [`Milestone`] is (it decides how the process monitor tests it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MilestoneKind {
    /// An intermediate geometric milestone (RRT waypoint): reached within θ_d and the angular
    /// threshold.
    Geometric,
    /// The milestone configuration inside a border: reached as soon as the object enters the
    /// border region.
    Border,
    /// The goal: reached within θ_d.
    Goal,
}

/// A milestone configuration of the fine planning.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Milestone {
    /// Step it belongs to.
    pub step: usize,
    /// Kind.
    pub kind: MilestoneKind,
    /// The configuration (6-DoF pose).
    pub pose: Pose,
    /// The border, for border milestones.
    pub border: Option<BorderId>,
    /// True when no collision-free configuration was found and the border centre was taken
    /// (the paper's relaxation, §5.2.2): the milestone is in collision.
    pub colliding: bool,
}

/// One step of the plan: the topological step, its strategy and its geometric path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannedStep {
    /// Index.
    pub index: usize,
    /// Place crossed.
    pub place: PlaceId,
    /// Its name.
    pub place_name: String,
    /// Border reached (`None` for the final step).
    pub border: Option<BorderId>,
    /// Its label (`B1-3`…).
    pub border_label: Option<String>,
    /// Strategy used and why.
    pub choice: StrategyChoice,
    /// Geometric path of the step: waypoint poses from the step's start configuration to its
    /// end milestone (both included).
    pub path: Vec<Pose>,
    /// True when every local path of the step was checked collision-free.
    pub collision_free: bool,
    /// Random configurations drawn for this step (milestone sampling + RRT).
    pub random_configurations: u64,
}

/// An RRT tree, for display.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RrtTree {
    /// Step it was grown for (`None` for the RRT-only baseline).
    pub step: Option<usize>,
    /// Vertex positions, metres.
    pub vertices: Vec<[f64; 3]>,
    /// Edges as (parent, child) vertex indices.
    pub edges: Vec<(u32, u32)>,
}

/// The output of the multilayer planner (or of the RRT-only baseline, with an empty
/// topological path and a single step).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Object planned for.
    pub object: String,
    /// Session time at which moving obstacles were considered, seconds.
    pub at_time: f64,
    /// Coarse planning result.
    pub topological_path: TopologicalPath,
    /// Steps with strategies and geometric paths.
    pub steps: Vec<PlannedStep>,
    /// Milestones in the order they are to be reached.
    pub milestones: Vec<Milestone>,
    /// RRT trees (only when `rrt.keep_trees`).
    pub trees: Vec<RrtTree>,
    /// Random configurations drawn in total.
    pub random_configurations: u64,
    /// True when a complete path was found and every local path between milestones is
    /// collision-free (false with a relaxed, colliding milestone or an RRT hitting its cap).
    pub success: bool,
}

impl Plan {
    /// The whole geometric path as one waypoint sequence (step paths joined).
    pub fn waypoints(&self) -> Vec<Pose> {
        let mut out: Vec<Pose> = Vec::new();
        for s in &self.steps {
            for (i, p) in s.path.iter().enumerate() {
                if i == 0 && !out.is_empty() {
                    continue;
                }
                out.push(*p);
            }
        }
        out
    }

    /// Length of the geometric path (sum of waypoint position distances), metres.
    pub fn path_length(&self) -> f64 {
        path_length(&self.waypoints())
    }

    /// Number of milestones relaxed into collision.
    pub fn colliding_milestones(&self) -> usize {
        self.milestones.iter().filter(|m| m.colliding).count()
    }
}

/// Sum of position distances along `poses`, metres.
pub fn path_length(poses: &[Pose]) -> f64 {
    poses
        .windows(2)
        .map(|w| {
            let (a, b) = (w[0].position, w[1].position);
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        })
        .sum()
}
