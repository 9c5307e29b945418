//! The whole environment model: the three layers built from a [`Scene`].

use crate::border::{Border, Contact, compute_borders};
use crate::error::{Location, ModelError, Result};
use crate::free_space::{CellClass, CellCounts, FreeSpace};
use crate::ids::{BorderId, PlaceId};
use crate::obstacle::{Obstacle, ObstacleIndex};
use crate::place::{Complexity, Place, Region};
use crate::place_identification::{
    IdentificationParams, MAX_IDENTIFICATION_CELLS, identify_places,
};
use crate::scene::{ManipulatedObject, Scene};
use crate::shape::Shape;
use crate::topological_graph::{GraphEdge, TopologicalGraph};
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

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
    /// Problems found while building that do not stop the model from being used (see
    /// [`ModelSummary::warnings`]).
    pub warnings: Vec<String>,
    /// The scene's obstacles indexed for queries near a box.
    pub obstacle_index: ObstacleIndex,
}

impl EnvironmentModel {
    /// Builds every layer of `scene`.
    pub fn build(scene: Scene, options: &BuildOptions) -> Result<Self> {
        let free_space = FreeSpace::build(&scene.workspace, &scene.obstacles, scene.min_cell);
        let use_declared = options.places == PlaceSource::Auto && !scene.places.is_empty();
        let mut places = if use_declared {
            declared_places(&scene)
        } else {
            identified_places(&scene, &free_space)?
        };
        if places.is_empty() {
            return Err(ModelError::Model {
                location: Location::file_only(&scene.file),
                message: "no place could be identified: the workspace has no free region".into(),
            });
        }
        for p in &mut places {
            // Declared places start uncluttered; identified ones are when clutter stands in
            // them. Either is when a moving obstacle sweeps through.
            p.cluttered |= p
                .boxes()
                .iter()
                .any(|r| region_meets_sweep(r, &scene.obstacles));
        }
        let borders = borders_through_free_space(&places, &free_space);
        let graph = TopologicalGraph::build(&places, &borders);
        let obstacle_index = ObstacleIndex::new(&scene.obstacles);
        let mut model = EnvironmentModel {
            scene,
            free_space,
            places,
            borders,
            graph,
            warnings: Vec::new(),
            obstacle_index,
        };
        model.warnings = model.scene.warnings.clone();
        model.warn_isolated_places(use_declared);
        model.check_objects_in_places()?;
        Ok(model)
    }

    /// A warning for every place with no border (planning between connected places still
    /// works; a start or goal in an isolated place can only be planned within it).
    fn warn_isolated_places(&mut self, declared: bool) {
        if self.places.len() < 2 {
            return;
        }
        for (i, p) in self.places.iter().enumerate() {
            if self.borders.iter().any(|b| b.touches(p.id)) {
                continue;
            }
            let location = if declared {
                self.scene.places[i].location.clone()
            } else {
                Location::file_only(&self.scene.file)
            };
            self.warnings.push(format!(
                "{location}: place '{}' has no border: it overlaps or touches no other place through free space (region min {:?} max {:?}); it is isolated from the topological graph",
                p.name, p.region.min, p.region.max
            ));
        }
    }

    /// Every object's start and goal must lie in a place.
    fn check_objects_in_places(&self) -> Result<()> {
        for o in &self.scene.objects {
            for (what, pose) in [("start", &o.start), ("goal", &o.goal)] {
                let p = pose.translation.vector;
                if self.places_containing(&[p.x, p.y, p.z]).is_empty() {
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
        Ok(())
    }

    /// Places that contain `p` (in one of their boxes), sorted by id.
    pub fn places_containing(&self, p: &[f64; 3]) -> Vec<PlaceId> {
        self.places
            .iter()
            .filter(|pl| pl.contains(p))
            .map(|pl| pl.id)
            .collect()
    }

    /// The place a point is "in" for planning: the containing place of lowest complexity,
    /// ties by lowest id. `None` outside every place.
    pub fn place_at(&self, p: &[f64; 3]) -> Option<PlaceId> {
        self.places
            .iter()
            .filter(|pl| pl.contains(p))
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
        // Only obstacles whose bounds touch the shape's can intersect it (`intersects_at`
        // tests these same bounds first).
        let target = shape.local_aabb.transform_by(pose);
        let clear = self
            .obstacle_index
            .nearest_first(&target, f64::MIN_POSITIVE, |i, bound| {
                if self.scene.obstacles[i].intersects_at(t, shape, pose) {
                    0.0
                } else {
                    bound
                }
            });
        clear <= 0.0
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
        crate::scene::inside_workspace(&self.scene.workspace, &shape.local_aabb.transform_by(pose))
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
                    clearance: p.clearance,
                    clearance_ratios: self
                        .scene
                        .objects
                        .iter()
                        .filter_map(|o| {
                            let c = p.clearance?;
                            Some((o.name.clone(), c / (2.0 * o.shape.bounding_radius())))
                        })
                        .collect(),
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
            warnings: self.warnings.clone(),
        }
    }
}

fn declared_places(scene: &Scene) -> Vec<Place> {
    scene
        .places
        .iter()
        .enumerate()
        .map(|(i, d)| Place {
            id: PlaceId(i as u32),
            name: d.spec.name.clone(),
            region: *d.spec.region.get_ref(),
            parts: Vec::new(),
            complexity: d.spec.complexity,
            shape: d.spec.shape.clone(),
            tags: d.spec.tags.clone(),
            cluttered: false,
            declared: true,
            clearance: None,
        })
        .collect()
}

fn identified_places(scene: &Scene, free_space: &FreeSpace) -> Result<Vec<Place>> {
    let dims = free_space.grid_dims();
    let cells = dims.iter().product::<usize>();
    if cells > MAX_IDENTIFICATION_CELLS {
        return Err(ModelError::Model {
            location: scene.workspace_location.clone(),
            message: format!(
                "place identification rasterises the workspace onto its smallest octree cells: {} x {} x {} = {cells} cells is over the limit of {MAX_IDENTIFICATION_CELLS}; declare [[places]] or use a coarser octree.min_cell",
                dims[0], dims[1], dims[2]
            ),
        });
    }
    let object_size = scene
        .objects
        .iter()
        .map(|o| 2.0 * o.shape.bounding_radius())
        .fold(0.0, f64::max);
    let min_width = scene
        .objects
        .iter()
        .map(|o| o.shape.local_aabb.extents().min())
        .fold(f64::INFINITY, f64::min);
    let min_width = if min_width.is_finite() {
        min_width
    } else {
        0.0
    };
    let params =
        IdentificationParams::from_scene(&scene.identification, free_space, object_size, min_width);
    Ok(identify_places(free_space, &params)
        .into_iter()
        .enumerate()
        .map(|(i, p)| Place {
            id: PlaceId(i as u32),
            name: format!("A{}", i + 1),
            region: p.region,
            parts: p.parts,
            complexity: p.complexity,
            shape: (!p.room)
                .then(|| hole_shape(&scene.obstacles, &p.region))
                .flatten(),
            tags: vec![
                if p.room { "room" } else { "passage" }.to_string(),
                "identified".to_string(),
            ],
            cluttered: p.cluttered,
            declared: false,
            clearance: Some(p.clearance),
        })
        .collect())
}

/// The shape tag of the hole an identified passage goes through (the paper's Table 3
/// semantics): the passage's centre is inside a hole of a fixed pierced wall, in the wall's
/// plane, and the passage crosses the wall's slab.
fn hole_shape(obstacles: &[Obstacle], region: &Region) -> Option<String> {
    let c = nalgebra::Point3::from(region.center());
    obstacles
        .iter()
        .filter(|o| o.motion.is_none() && !o.shape.holes.is_empty())
        .find_map(|o| {
            let local = o.pose.inverse_transform_point(&c);
            let t = o.shape.depth.unwrap_or(0.0);
            let n = o.pose.rotation * nalgebra::Vector3::z();
            let e = region.extents();
            let reach = 0.5 * (e[0] * n.x.abs() + e[1] * n.y.abs() + e[2] * n.z.abs());
            if local.z.abs() > 0.5 * t + 1e-9 || reach < 0.5 * t - 1e-9 {
                return None;
            }
            o.shape
                .holes
                .iter()
                .find(|h| h.contains(local.x, local.y))
                .and_then(|h| h.tag.clone())
        })
}

/// Borders of places that overlap, or share a face of free space at least two cells wide
/// (a slab one cell thick, checked against the octree: no fixed cell in it). Two identified
/// passages that meet inside a room (two doorways of one room, each reaching in by the
/// margin) get no border of their own: the room joins them, as it does in the building.
fn borders_through_free_space(places: &[Place], fs: &FreeSpace) -> Vec<Border> {
    let cell = fs.min_cell_size().max();
    // Shrunk by a hair: identified regions end on cell boundaries, and a fixed cell that only
    // shares a boundary plane with the slab (up to rounding) is not in it.
    let free = |r: &Region| {
        let e = 1e-7 * (1.0 + fs.root().extents().max());
        let probe = Region {
            min: r.min.map(|v| v + e),
            max: r.max.map(|v| v - e),
        };
        fs.cells_in(&probe.aabb())
            .iter()
            .all(|&c| fs.leaves()[c].class != CellClass::Fixed)
    };
    let is_passage = |p: &Place| !p.declared && p.tags.iter().any(|t| t == "passage");
    let inside_a_room = |r: &Region| {
        places.iter().any(|room| {
            !room.declared
                && !is_passage(room)
                && room
                    .boxes()
                    .iter()
                    .any(|b| b.intersection(r).is_some_and(|i| i == *r))
        })
    };
    let keep = |a: &Place, b: &Place, r: &Region| {
        let both_passages = is_passage(a) && is_passage(b);
        !both_passages || !inside_a_room(r)
    };
    compute_borders(
        places,
        &Contact {
            min_side: 2.0 * cell,
            thickness: fs.min_cell_size().min(),
            free: &free,
            keep: &keep,
        },
    )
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
    /// Identified places: the free width the complexity was judged from, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clearance: Option<f64>,
    /// Identified places: that clearance over each object's diameter, by object name (the
    /// complexity thresholds are 3, 2 and 1.2 times the largest object's diameter).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub clearance_ratios: Vec<(String, f64)>,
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
    /// Problems that do not stop the model from being used (an open mesh treated as a
    /// surface, an isolated place…), one line each, location first where there is one.
    pub warnings: Vec<String>,
}
