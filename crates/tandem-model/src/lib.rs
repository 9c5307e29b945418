//! # tandem-model — the three-layer environment model
//!
//! The environment representation of Cailhol et al. (IJIDeM 2015, §3.1, §4.2, Fig. 3–5):
//!
//! * **geometric layer** — [`Obstacle`] (the paper's *Obstacle* / *Environment obstacle*),
//!   [`Shape`] (parry3d collision geometry, built from the 2D profiles of [`ProfileSpec`]),
//!   [`FreeSpace`] (the octree *Free space* and its *Geometric cells*, [`GeometricCell`]);
//! * **semantic layer** — [`Place`] (*Place* and its attributes) and
//!   [`SemanticInterpreter`] (*Semantic interpreter*: semantics → costs, eq. 1–3);
//! * **topological layer** — [`Border`] (*Border*) and [`TopologicalGraph`]
//!   (*Topological graph*: borders as nodes, places as edges);
//! * [`identify_places`] finds places from the octree when a scene declares none;
//! * [`Scene`] reads the TOML scene format; [`EnvironmentModel::build`] builds all layers.
//!
//! [`scene_generator`] stays a module: the generator of test scenes and their ground truth
//! (`scene_generator::generate`, `scene_generator::GeneratorConfig`), apart from the model
//! itself; its items are not also at the crate root.
//!
//! **Units** are SI throughout Tandem: metres, seconds, newtons, newton-metres, radians
//! (scene files write angles in degrees, and say so in the key: `rotation_deg`).
//!
//! This crate does no IO and reads no clock: mesh files reach the parser as bytes through a
//! resolver closure given by the caller.

mod border;
mod environment;
mod error;
mod fit;
mod fixed_array;
mod free_space;
mod ids;
mod mesh;
mod obstacle;
mod part_tree;
mod place;
mod place_identification;
mod polygon;
mod pose;
mod rng;
mod scene;
pub mod scene_generator;
mod semantic_interpreter;
mod shape;
mod topological_graph;

pub use border::{Border, Contact, compute_borders};
pub use environment::{
    BorderSummary, BuildOptions, EnvironmentModel, ModelSummary, OctreeSummary, PlaceSource,
    PlaceSummary,
};
pub use error::{
    ErrNum, LineIndex, Location, MAX_MESSAGE_CHARS, MeshLoadError, ModelError, Result,
    ShapeBuildError, sanitized,
};
pub use fit::{
    FitParams, FitResult, HoleFrame, compatibility, hole_frame, passes_through, passes_through_with,
};
pub use free_space::{CellClass, CellCounts, CellIndex, FreeSpace, GeometricCell, MAX_DEPTH};
pub use ids::{BorderId, ObjectId, ObstacleId, PlaceId};
pub use mesh::{
    MAX_MESH_COORDINATE, MAX_MESH_FILE_BYTES, MAX_MESH_TRIANGLES, MAX_MESH_VERTICES,
    MIN_MESH_EXTENT, MeshError, MeshTopology, TriangleMesh, parse_mesh, parse_obj, parse_stl,
    prepare_mesh,
};
pub use obstacle::{Motion, Obstacle, ObstacleIndex, ObstacleKind, sweep_volume};
pub use part_tree::{LEAF_PARTS, PartTree, aabb_gap};
pub use place::{Complexity, Place, Region};
pub use place_identification::{
    IdentificationParams, IdentifiedPlace, MAX_IDENTIFICATION_CELLS, MIN_PASSAGE_CELLS,
    NOISE_CELLS, RECESS_CELLS, identify_places,
};
pub use polygon::{
    MAX_PROFILE_VERTICES, PolygonError, ProfileSpec, is_convex, normalize_polygon,
    rect_minus_convex, signed_area, triangulate,
};
pub use pose::{Pose, PoseSpec, distance, interpolate};
pub use rng::SeededRng;
pub use scene::{
    DeclaredPlace, IdentificationSpec, IdentificationTable, MAX_NAME_CHARS, MAX_OBJECTS,
    MAX_OBSTACLES, MAX_PLACES, ManipulatedObject, MotionSpec, ObjectSpec, ObstacleSpec, OctreeSpec,
    PlaceSpec, Scene, SceneFile, WORKSPACE_TOLERANCE, inside_workspace,
};
pub use semantic_interpreter::{
    CostFormula, CostModel, SemanticInterpreter, paper_complexity_cost,
};
pub use shape::{
    ConvexPart, HoleSpec, MAX_SHAPE_LENGTH, MeshLoader, PlacedPart, Shape, ShapeHole, ShapeSpec,
    SurfaceMesh, aabb_overlap, aabb_overlap_strict, axis_aligned, build_shape,
};
pub use topological_graph::{GraphEdge, PlaceEdge, TopologicalGraph};
