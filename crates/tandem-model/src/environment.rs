//! The whole environment model: the three layers built from a [`Scene`].

use crate::border::{Border, compute_borders};
use crate::error::{Location, ModelError, Result};
use crate::free_space::{CellCounts, FreeSpace};
use crate::ids::{BorderId, PlaceId};
use crate::obstacle::Obstacle;
use crate::place::{Complexity, Place, Region};
use crate::place_identification::{IdentificationParams, identify_places};
use crate::scene::{ManipulatedObject, Scene};
use crate::shape::Shape;
use crate::topological_graph::{GraphEdge, TopologicalGraph};
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

/// Deepest octree on which places are identified automatically (256 cells per side).
pub const MAX_IDENTIFICATION_DEPTH: u8 = 8;

/// Where the places of a model came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlaceSource {
    /// Use the scene's declared places; identify automatically when it declares none.
    Auto,
    /// Always identify places from the octree, ignoring declared ones.
    Identify,
}

/// Options of [`EnvironmentModel::build`].
#[derive(Clone, Debug)]
pub struct BuildOptions {
    /// Where places come from.
    pub places: PlaceSource,
}

impl Default for BuildOptions {
    fn default() -> Self {
        Self {
            places: PlaceSource::Auto,
        }
    }
}

/// The environment model: geometric, semantic and topological layers.
#[derive(Clone, Debug)]
pub struct EnvironmentModel {
    /// The validated scene (geometric layer: obstacles and objects).
    pub scene: Scene,
    /// Octree decomposition of the free space.
    pub free_space: FreeSpace,
    /// Places, by id.
    pub places: Vec<Place>,
    /// Borders, by id.
    pub borders: Vec<Border>,
    /// Borders → places graph.
    pub graph: TopologicalGraph,
}

impl EnvironmentModel {
    /// Builds every layer of `scene`.
    pub fn build(scene: Scene, options: &BuildOptions) -> Result<Self> {
        let free_space = FreeSpace::build(&scene.workspace, &scene.obstacles, scene.min_cell);
        let use_declared = options.places == PlaceSource::Auto && !scene.places.is_empty();
        let mut places: Vec<Place> = if use_declared {
            scene
                .places
                .iter()
                .enumerate()
                .map(|(i, d)| Place {
                    id: PlaceId(i as u32),
                    name: d.spec.name.clone(),
                    region: d.spec.region,
                    complexity: d.spec.complexity,
                    shape: d.spec.shape.clone(),
                    tags: d.spec.tags.clone(),
                    cluttered: false,
                    declared: true,
                })
                .collect()
        } else {
            if free_space.max_depth() > MAX_IDENTIFICATION_DEPTH {
                return Err(ModelError::Model {
                    location: scene.workspace_location.clone(),
                    message: format!(
                        "place identification needs octree.min_cell of at least 1/{} of the workspace (the grid it rasterises has n^3 cells); declare [[places]] or use a coarser octree",
                        1u32 << MAX_IDENTIFICATION_DEPTH
                    ),
                });
            }
            let object_size = scene
                .objects
                .iter()
                .map(|o| 2.0 * o.shape.bounding_radius())
                .fold(0.0, f64::max);
            let params =
                IdentificationParams::from_scene(&scene.identification, &free_space, object_size);
            identify_places(&free_space, &params)
                .into_iter()
                .enumerate()
                .map(|(i, p)| Place {
                    id: PlaceId(i as u32),
                    name: format!("A{}", i + 1),
                    region: p.region,
                    complexity: p.complexity,
                    shape: None,
                    tags: vec!["identified".to_string()],
                    cluttered: false,
                    declared: false,
                })
                .collect()
        };
        if places.is_empty() {
            return Err(ModelError::Model {
                location: Location::file_only(&scene.file),
                message: "no place could be identified: the workspace has no free region".into(),
            });
        }
        for p in &mut places {
            p.cluttered = region_meets_sweep(&p.region, &scene.obstacles);
        }
        let borders = compute_borders(&places);
        if places.len() > 1 {
            for (i, p) in places.iter().enumerate() {
                if !borders.iter().any(|b| b.touches(p.id)) {
                    let location = if use_declared {
                        scene.places[i].location.clone()
                    } else {
                        Location::file_only(&scene.file)
                    };
                    return Err(ModelError::Model {
                        location,
                        message: format!(
                            "place '{}' has no border: it overlaps no other place (region min {:?} max {:?})",
                            p.name, p.region.min, p.region.max
                        ),
                    });
                }
            }
        }
        let graph = TopologicalGraph::build(&places, &borders);
        let model = EnvironmentModel {
            scene,
            free_space,
            places,
            borders,
            graph,
        };
        for o in &model.scene.objects {
            for (what, pose) in [("start", &o.start), ("goal", &o.goal)] {
                let p = pose.translation.vector;
                if model.places_containing(&[p.x, p.y, p.z]).is_empty() {
                    return Err(ModelError::Model {
                        location: o.location.clone(),
                        message: format!(
                            "object '{}': {what} [{}, {}, {}] is outside every place",
                            o.name, p.x, p.y, p.z
                        ),
                    });
                }
            }
        }
        Ok(model)
    }

    /// Places whose region contains `p`, sorted by id.
    pub fn places_containing(&self, p: &[f64; 3]) -> Vec<PlaceId> {
        self.places
            .iter()
            .filter(|pl| pl.region.contains(p))
            .map(|pl| pl.id)
            .collect()
    }

    /// The place a point is "in" for planning: the containing place of lowest complexity,
    /// ties by lowest id. `None` outside every place.
    pub fn place_at(&self, p: &[f64; 3]) -> Option<PlaceId> {
        self.places
            .iter()
            .filter(|pl| pl.region.contains(p))
            .min_by_key(|pl| (pl.complexity, pl.id))
            .map(|pl| pl.id)
    }

    /// Borders whose region contains `p`, sorted by id.
    pub fn borders_containing(&self, p: &[f64; 3]) -> Vec<BorderId> {
        self.borders
            .iter()
            .filter(|b| b.region.contains(p))
            .map(|b| b.id)
            .collect()
    }

    /// A place by id.
    pub fn place(&self, id: PlaceId) -> &Place {
        &self.places[id.index()]
    }

    /// A border by id.
    pub fn border(&self, id: BorderId) -> &Border {
        &self.borders[id.index()]
    }

    /// Borders of a place, sorted by id.
    pub fn borders_of(&self, place: PlaceId) -> Vec<BorderId> {
        self.borders
            .iter()
            .filter(|b| b.touches(place))
            .map(|b| b.id)
            .collect()
    }

    /// The border joining two places, if any.
    pub fn border_between(&self, a: PlaceId, b: PlaceId) -> Option<BorderId> {
        self.borders
            .iter()
            .find(|x| x.touches(a) && x.touches(b) && a != b)
            .map(|x| x.id)
    }

    /// A place by name.
    pub fn place_named(&self, name: &str) -> Option<&Place> {
        self.places.iter().find(|p| p.name == name)
    }

    /// The object named `name`.
    pub fn object(&self, name: &str) -> Option<&ManipulatedObject> {
        self.scene.object(name)
    }

    /// True if `shape` at `pose` collides with a fixed obstacle, or with a moving obstacle at
    /// its pose at session time `t`.
    pub fn collides_at(&self, shape: &Shape, pose: &Isometry3<f64>, t: f64) -> bool {
        self.scene
            .obstacles
            .iter()
            .any(|o| o.intersects_at(t, shape, pose))
    }

    /// True if `shape` at `pose` collides with a fixed obstacle.
    pub fn collides_fixed(&self, shape: &Shape, pose: &Isometry3<f64>) -> bool {
        self.scene
            .obstacles
            .iter()
            .filter(|o| o.motion.is_none())
            .any(|o| o.intersects_at(0.0, shape, pose))
    }

    /// True if `shape` at `pose` lies inside the workspace.
    pub fn inside_workspace(&self, shape: &Shape, pose: &Isometry3<f64>) -> bool {
        let b = shape.local_aabb.transform_by(pose);
        let w = &self.scene.workspace;
        (0..3).all(|k| b.mins[k] >= w.mins[k] - 1e-9 && b.maxs[k] <= w.maxs[k] + 1e-9)
    }

    /// The summary printed by `tandem scene check`.
    pub fn summary(&self) -> ModelSummary {
        ModelSummary {
            scene: self.scene.name.clone(),
            digest: self.scene.digest.clone(),
            places: self
                .places
                .iter()
                .map(|p| PlaceSummary {
                    id: p.id,
                    name: p.name.clone(),
                    complexity: p.complexity,
                    shape: p.shape.clone(),
                    cluttered: p.cluttered,
                    declared: p.declared,
                    region: p.region,
                })
                .collect(),
            borders: self
                .borders
                .iter()
                .map(|b| BorderSummary {
                    id: b.id,
                    label: b.label.clone(),
                    places: [b.places.0, b.places.1],
                    center: b.center,
                })
                .collect(),
            edges: self.graph.edges(),
            octree: OctreeSummary {
                max_depth: self.free_space.max_depth(),
                min_cell: self.free_space.min_cell_size().max(),
                leaves: self.free_space.counts(),
            },
        }
    }
}

fn region_meets_sweep(region: &Region, obstacles: &[Obstacle]) -> bool {
    let a = region.aabb();
    obstacles.iter().any(|o| {
        o.sweep
            .as_ref()
            .is_some_and(|s| s.intersects_aabb(&Isometry3::identity(), &a))
    })
}

/// One place in a [`ModelSummary`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlaceSummary {
    /// Id.
    pub id: PlaceId,
    /// Name.
    pub name: String,
    /// Complexity.
    pub complexity: Complexity,
    /// Shape tag.
    pub shape: Option<String>,
    /// Cluttered flag.
    pub cluttered: bool,
    /// Declared (true) or identified (false).
    pub declared: bool,
    /// Region.
    pub region: Region,
}

/// One border in a [`ModelSummary`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BorderSummary {
    /// Id.
    pub id: BorderId,
    /// Label such as `B1-3`.
    pub label: String,
    /// The two places.
    pub places: [PlaceId; 2],
    /// Centre.
    pub center: [f64; 3],
}

/// Octree part of a [`ModelSummary`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OctreeSummary {
    /// Depth of minimum cells.
    pub max_depth: u8,
    /// Largest side of a minimum cell, metres.
    pub min_cell: f64,
    /// Leaf counts per class.
    pub leaves: CellCounts,
}

/// What `tandem scene check` prints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelSummary {
    /// Scene name.
    pub scene: String,
    /// Scene digest.
    pub digest: String,
    /// Places by id.
    pub places: Vec<PlaceSummary>,
    /// Borders by id.
    pub borders: Vec<BorderSummary>,
    /// Graph edges sorted by (place, from, to).
    pub edges: Vec<GraphEdge>,
    /// Octree.
    pub octree: OctreeSummary,
}
