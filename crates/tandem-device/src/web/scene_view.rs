//! The scene as the page draws it: every obstacle's mesh (obstacle frame) and pose at t = 0,
//! the manipulated object's mesh, start and goal, the places, the workspace. Built from the
//! environment model itself, so the page shows what the planner plans in.

use serde::Serialize;
use tandem_model::EnvironmentModel;
use tandem_model::TriangleMesh;

/// A triangle mesh for the page.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeshView {
    /// Vertex positions, m.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles as vertex indices.
    pub triangles: Vec<[u32; 3]>,
}

impl From<TriangleMesh> for MeshView {
    fn from(m: TriangleMesh) -> Self {
        MeshView {
            vertices: m.vertices,
            triangles: m.triangles,
        }
    }
}

/// A pose for the page: position (m) and quaternion `[x, y, z, w]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PoseView {
    /// Position, m.
    pub position: [f64; 3],
    /// Quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
}

impl From<&nalgebra::Isometry3<f64>> for PoseView {
    fn from(p: &nalgebra::Isometry3<f64>) -> Self {
        let t = p.translation.vector;
        let q = p.rotation.coords;
        PoseView {
            position: [t.x, t.y, t.z],
            orientation: [q.x, q.y, q.z, q.w],
        }
    }
}

/// An obstacle.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObstacleView {
    /// Name.
    pub name: String,
    /// Moves during the session (its pose comes in `state` messages).
    pub moving: bool,
    /// Pose at t = 0.
    #[serde(flatten)]
    pub pose: PoseView,
    /// Mesh in the obstacle frame.
    pub mesh: MeshView,
}

/// The manipulated object.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObjectView {
    /// Name.
    pub name: String,
    /// Mesh in the object frame.
    pub mesh: MeshView,
    /// Start pose.
    pub start: PoseView,
    /// Goal pose.
    pub goal: PoseView,
}

/// A place.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlaceView {
    /// Name.
    pub name: String,
    /// Complexity (`low`, `average`, `high`, `very_high`).
    pub kind: String,
    /// Crossed by a moving obstacle.
    pub cluttered: bool,
    /// Lower corner, m.
    pub min: [f64; 3],
    /// Upper corner, m.
    pub max: [f64; 3],
}

/// Workspace bounds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BoundsView {
    /// Lower corner, m.
    pub min: [f64; 3],
    /// Upper corner, m.
    pub max: [f64; 3],
}

/// The whole scene.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SceneView {
    /// Scene name.
    pub name: String,
    /// Workspace.
    pub workspace: BoundsView,
    /// Obstacles, scene order.
    pub obstacles: Vec<ObstacleView>,
    /// The object of the session.
    pub object: ObjectView,
    /// Places (declared or identified).
    pub places: Vec<PlaceView>,
}

impl SceneView {
    /// The scene of `model` with `object` as the manipulated object (`None` if the scene has
    /// no such object).
    pub fn new(model: &EnvironmentModel, object: &str) -> Option<SceneView> {
        let obj = model.object(object)?;
        let ws = &model.scene.workspace;
        Some(SceneView {
            name: model.scene.name.clone(),
            workspace: BoundsView {
                min: ws.mins.coords.into(),
                max: ws.maxs.coords.into(),
            },
            obstacles: model
                .scene
                .obstacles
                .iter()
                .map(|o| ObstacleView {
                    name: o.name.clone(),
                    moving: o.motion.is_some(),
                    pose: PoseView::from(&o.pose),
                    mesh: o.shape.render_mesh().into(),
                })
                .collect(),
            object: ObjectView {
                name: obj.name.clone(),
                mesh: obj.shape.render_mesh().into(),
                start: PoseView::from(&obj.start),
                goal: PoseView::from(&obj.goal),
            },
            places: model
                .places
                .iter()
                .map(|p| PlaceView {
                    name: p.name.clone(),
                    kind: p.complexity.to_string(),
                    cluttered: p.cluttered,
                    min: p.region.min,
                    max: p.region.max,
                })
                .collect(),
        })
    }
}
