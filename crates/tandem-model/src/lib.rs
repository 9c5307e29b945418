//! # tandem-model — the three-layer environment model
//!
//! The environment representation of Cailhol et al. (IJIDeM 2015, §3.1, §4.2, Fig. 3–5):
//!
//! * **geometric layer** — [`obstacle`] (the paper's *Obstacle* / *Environment obstacle*),
//!   [`shape`] (parry3d collision geometry, built from the 2D profiles of [`polygon`]),
//!   [`free_space`] (the octree *Free space* and its
//!   *Geometric cells*);
//! * **semantic layer** — [`place`] (*Place* and its attributes) and
//!   [`semantic_interpreter`] (*Semantic interpreter*: semantics → costs, eq. 1–3);
//! * **topological layer** — [`border`] (*Border*) and [`topological_graph`]
//!   (*Topological graph*: borders as nodes, places as edges);
//! * [`place_identification`] finds places from the octree when a scene declares none;
//! * [`scene`] reads the TOML scene format; [`environment`] builds all layers.
//!
//! **Units** are SI throughout Tandem: metres, seconds, newtons, newton-metres, radians
//! (scene files write angles in degrees, and say so in the key: `rotation_deg`).
//!
//! This crate does no IO and reads no clock: mesh files reach the parser as bytes through a
//! resolver closure given by the caller.

pub mod border;
pub mod environment;
pub mod error;
pub mod fit;
pub mod fixed_array;
pub mod free_space;
pub mod ids;
pub mod mesh;
pub mod obstacle;
pub mod part_tree;
pub mod place;
pub mod place_identification;
pub mod polygon;
pub mod pose;
pub mod rng;
pub mod scene;
pub mod scene_generator;
pub mod semantic_interpreter;
pub mod shape;
pub mod topological_graph;

pub use environment::{BuildOptions, EnvironmentModel, ModelSummary, PlaceSource};
pub use error::{ErrNum, Location, ModelError};
pub use ids::{BorderId, ObjectId, ObstacleId, PlaceId};
pub use place::{Complexity, Place, Region};
pub use pose::{Pose, distance};
pub use rng::SeededRng;
pub use scene::Scene;
pub use semantic_interpreter::{CostFormula, CostModel, SemanticInterpreter};
