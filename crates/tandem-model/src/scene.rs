//! Scene files: the human-editable TOML format, and the validated [`Scene`] built from it.
//!
//! A scene file looks like this (all lengths in metres, angles in degrees, times in seconds):
//!
//! ```toml
//! name = "env1"
//! description = "…"
//!
//! [workspace]
//! min = [0.0, 0.0, 0.0]
//! max = [4.0, 4.0, 4.0]
//!
//! [octree]              # optional
//! min_cell = 0.0625
//!
//! [[obstacles]]
//! name = "O1"
//! shape = { kind = "box", half_extents = [0.2, 2.0, 1.2] }
//! pose = { position = [1.0, 2.0, 1.2] }
//!
//! [[obstacles]]
//! name = "O4"
//! shape = { kind = "box", half_extents = [0.2, 0.2, 0.2] }
//! pose = { position = [3.0, 1.0, 2.0] }
//! motion = { kind = "back_and_forth", to = { position = [3.0, 3.0, 2.0] }, period = 6.0 }
//!
//! [[objects]]
//! name = "cube"
//! shape = { kind = "box", half_extents = [0.1, 0.1, 0.1] }
//! start = { position = [0.5, 0.5, 0.5] }
//! goal = { position = [3.5, 3.5, 3.5] }
//!
//! [[places]]            # optional: without places, they are identified automatically
//! name = "P1"
//! region = { min = [0, 0, 0], max = [1, 4, 4] }
//! complexity = "low"    # low | average | high | very_high
//! shape = "square"      # optional shape tag
//! tags = ["room"]       # optional free tags
//! ```
//!
//! Meshes are referenced by a path relative to the scene file; the parser asks the caller
//! for their bytes through a resolver closure, so this crate does no IO. A closed mesh
//! obstacle is a solid (a start or goal inside it is an error); an open one is a surface, and
//! the scene gets a warning for it ([`Scene::warnings`]). Mesh problems (unreadable, not a
//! mesh, non-finite, too many triangles, degenerate, bad `scale`…) are [`ModelError::Mesh`]
//! errors located at the obstacle's `shape = {…}` value.

use crate::error::{Location, ModelError, Result};
use crate::ids::{ObjectId, ObstacleId};
use crate::mesh::{TriangleMesh, parse_mesh};
use crate::obstacle::{Motion, Obstacle, sweep_volume};
use crate::place::{Complexity, Region};
use crate::pose::PoseSpec;
use crate::shape::{Shape, ShapeBuildError, ShapeSpec, build_shape};
use nalgebra::Isometry3;
use parry3d_f64::bounding_volume::Aabb;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use toml::Spanned;

/// The file format, as deserialized.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Scene name.
    pub name: String,
    /// Free description.
    #[serde(default)]
    pub description: String,
    /// Workspace bounds.
    pub workspace: Spanned<Region>,
    /// Octree parameters.
    #[serde(default)]
    pub octree: Option<Spanned<OctreeSpec>>,
    /// Place identification parameters.
    #[serde(default)]
    pub identification: Option<Spanned<IdentificationSpec>>,
    /// Obstacles.
    #[serde(default)]
    pub obstacles: Vec<Spanned<ObstacleSpec>>,
    /// Manipulated objects.
    #[serde(default)]
    pub objects: Vec<Spanned<ObjectSpec>>,
    /// Declared places (when empty, places are identified automatically).
    #[serde(default)]
    pub places: Vec<Spanned<PlaceSpec>>,
}

/// `[octree]`: free-space decomposition parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OctreeSpec {
    /// Smallest cell side, metres: cells are split until they are no larger.
    pub min_cell: f64,
}

/// `[identification]`: automatic place identification parameters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IdentificationSpec {
    /// How far an identified passage place reaches into its neighbours, metres
    /// (default: 4 octree cells).
    pub margin: Option<f64>,
    /// Smallest side of a place, metres (default: the largest object's diameter).
    pub min_extent: Option<f64>,
}

/// `[[obstacles]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Unique name.
    pub name: String,
    /// Geometry.
    pub shape: Spanned<ShapeSpec>,
    /// Pose (of a moving obstacle: at the start of its motion).
    pub pose: PoseSpec,
    /// Motion; absent = fixed.
    #[serde(default)]
    pub motion: Option<Spanned<MotionSpec>>,
}

/// A motion as written in scene files.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionSpec {
    /// `back_and_forth` (the only kind so far).
    pub kind: String,
    /// The far pose.
    pub to: PoseSpec,
    /// Seconds per full cycle.
    pub period: f64,
    /// Phase offset as a fraction of the period.
    #[serde(default)]
    pub phase: f64,
}

/// `[[objects]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Unique name.
    pub name: String,
    /// Geometry.
    pub shape: Spanned<ShapeSpec>,
    /// Shape tag used by shape semantics (e.g. `triangular`).
    #[serde(default)]
    pub shape_tag: Option<String>,
    /// Start pose.
    pub start: Spanned<PoseSpec>,
    /// Goal pose.
    pub goal: Spanned<PoseSpec>,
}

/// `[[places]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaceSpec {
    /// Unique name (`P1`…).
    pub name: String,
    /// The region.
    pub region: Region,
    /// Complexity.
    pub complexity: Complexity,
    /// Optional shape tag.
    #[serde(default)]
    pub shape: Option<String>,
    /// Free tags.
    #[serde(default)]
    pub tags: Vec<String>,
}

/// A manipulated object.
#[derive(Clone, Debug)]
pub struct ManipulatedObject {
    /// Its id (scene order).
    pub id: ObjectId,
    /// Name.
    pub name: String,
    /// Geometry in the object frame.
    pub shape: Shape,
    /// Shape tag for shape semantics.
    pub shape_tag: Option<String>,
    /// Start pose.
    pub start: Isometry3<f64>,
    /// Goal pose.
    pub goal: Isometry3<f64>,
    /// Where it is declared.
    pub location: Location,
}

/// A declared place, validated, with where it was declared.
#[derive(Clone, Debug)]
pub struct DeclaredPlace {
    /// The spec.
    pub spec: PlaceSpec,
    /// Where.
    pub location: Location,
}

/// A validated scene: geometry built, names unique, values in range.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Scene name.
    pub name: String,
    /// Description.
    pub description: String,
    /// The file name given to the parser.
    pub file: String,
    /// The source text.
    pub source: String,
    /// SHA-256 of the source text and every mesh's bytes, hex.
    pub digest: String,
    /// Mesh files used (name as written, bytes), sorted by name.
    pub meshes: Vec<(String, Vec<u8>)>,
    /// Workspace bounds.
    pub workspace: Aabb,
    /// Octree minimum cell, metres.
    pub min_cell: f64,
    /// Identification parameters.
    pub identification: IdentificationSpec,
    /// Obstacles (scene order).
    pub obstacles: Vec<Obstacle>,
    /// Where each obstacle is declared.
    pub obstacle_locations: Vec<Location>,
    /// Objects (scene order).
    pub objects: Vec<ManipulatedObject>,
    /// Declared places (may be empty).
    pub places: Vec<DeclaredPlace>,
    /// Where the workspace is declared.
    pub workspace_location: Location,
    /// Problems that do not stop the scene from being used, one line each, location first
    /// (e.g. an open mesh obstacle, treated as a surface).
    pub warnings: Vec<String>,
}

impl Scene {
    /// Parses and validates a scene from its text. `file` names it in errors; `resolve`
    /// returns the bytes of a mesh file given its path as written in the scene.
    pub fn parse(
        file: &str,
        text: &str,
        resolve: &mut dyn FnMut(&str) -> std::result::Result<Vec<u8>, String>,
    ) -> Result<Scene> {
        let raw: SceneFile = toml::from_str(text).map_err(|e| ModelError::Syntax {
            location: Location::from_offset(file, text, e.span().map(|s| s.start).unwrap_or(0)),
            message: e.message().trim().to_string(),
        })?;
        let lines = crate::error::LineIndex::new(text);
        let at =
            |span: std::ops::Range<usize>| Location::from_index(file, text, &lines, span.start);
        let invalid =
            |location: Location, message: String| ModelError::Invalid { location, message };

        let ws_loc = at(raw.workspace.span());
        let ws = *raw.workspace.get_ref();
        if !ws.is_valid() {
            return Err(invalid(
                ws_loc,
                format!(
                    "workspace needs finite min < max on every axis, got min {:?} max {:?}",
                    ws.min, ws.max
                ),
            ));
        }
        let workspace = ws.aabb();
        let max_extent = ws.extents().iter().cloned().fold(0.0, f64::max);
        let min_cell = match &raw.octree {
            Some(o) => {
                let c = o.get_ref().min_cell;
                if !c.is_finite() || c <= 0.0 || c > max_extent {
                    return Err(invalid(
                        at(o.span()),
                        format!("octree.min_cell must be in (0, {max_extent}], got {c}"),
                    ));
                }
                if max_extent / c > 1024.0 {
                    return Err(invalid(
                        at(o.span()),
                        format!(
                            "octree.min_cell {c} is too fine for a {max_extent} m workspace (more than 1024 cells per side)"
                        ),
                    ));
                }
                c
            }
            None => max_extent / 64.0,
        };
        let identification = raw
            .identification
            .as_ref()
            .map(|s| *s.get_ref())
            .unwrap_or_default();
        if let Some(idf) = &raw.identification {
            let s = idf.get_ref();
            for (k, v) in [("margin", s.margin), ("min_extent", s.min_extent)] {
                if let Some(v) = v
                    && (!v.is_finite() || v <= 0.0)
                {
                    return Err(invalid(
                        at(idf.span()),
                        format!("identification.{k} must be positive, got {v}"),
                    ));
                }
            }
        }

        let mut meshes: Vec<(String, Vec<u8>)> = Vec::new();
        let mut build = |spec: &Spanned<ShapeSpec>, owner: &str| -> Result<Shape> {
            let loc = at(spec.span());
            let mut loader = |name: &str| -> std::result::Result<TriangleMesh, String> {
                let bytes = resolve(name)?;
                let mesh = parse_mesh(name, &bytes).map_err(|e| e.to_string())?;
                if !meshes.iter().any(|(n, _)| n == name) {
                    meshes.push((name.to_string(), bytes));
                }
                Ok(mesh)
            };
            build_shape(spec.get_ref(), &mut loader).map_err(|e| match e {
                ShapeBuildError::Invalid(m) => ModelError::Invalid {
                    location: loc.clone(),
                    message: format!("{owner}: {m}"),
                },
                ShapeBuildError::Mesh(mesh, message) => ModelError::Mesh {
                    location: loc.clone(),
                    mesh,
                    message,
                },
            })
        };

        let mut names: Vec<(String, Location)> = Vec::new();
        let mut check_name = |name: &str, loc: &Location, what: &str| -> Result<()> {
            if name.trim().is_empty() {
                return Err(ModelError::Invalid {
                    location: loc.clone(),
                    message: format!("{what} name must not be empty"),
                });
            }
            if let Some((_, first)) = names.iter().find(|(n, _)| n == name) {
                return Err(ModelError::Invalid {
                    location: loc.clone(),
                    message: format!("duplicate name '{name}' (first declared at {first})"),
                });
            }
            names.push((name.to_string(), loc.clone()));
            Ok(())
        };

        let mut obstacles = Vec::new();
        let mut obstacle_locations = Vec::new();
        let mut warnings = Vec::new();
        for (i, o) in raw.obstacles.iter().enumerate() {
            let loc = at(o.span());
            let spec = o.get_ref();
            check_name(&spec.name, &loc, "obstacle")?;
            if !spec.pose.is_finite() {
                return Err(invalid(
                    loc,
                    format!("obstacle '{}': pose is not finite", spec.name),
                ));
            }
            let shape = build(&spec.shape, &format!("obstacle '{}'", spec.name))?;
            if let Some(w) = open_mesh_warning(&at(spec.shape.span()), spec, &shape) {
                warnings.push(w);
            }
            let pose = spec.pose.to_isometry();
            let motion = match &spec.motion {
                None => None,
                Some(m) => {
                    let mloc = at(m.span());
                    let ms = m.get_ref();
                    if ms.kind != "back_and_forth" {
                        return Err(invalid(
                            mloc,
                            format!(
                                "obstacle '{}': unknown motion kind '{}' (expected back_and_forth)",
                                spec.name, ms.kind
                            ),
                        ));
                    }
                    if !ms.period.is_finite() || ms.period <= 0.0 {
                        return Err(invalid(
                            mloc,
                            format!(
                                "obstacle '{}': motion period must be positive, got {}",
                                spec.name, ms.period
                            ),
                        ));
                    }
                    if !ms.phase.is_finite() || !(0.0..1.0).contains(&ms.phase) {
                        return Err(invalid(
                            mloc,
                            format!(
                                "obstacle '{}': motion phase must be in [0, 1), got {}",
                                spec.name, ms.phase
                            ),
                        ));
                    }
                    if !ms.to.is_finite() {
                        return Err(invalid(
                            mloc,
                            format!("obstacle '{}': motion target pose is not finite", spec.name),
                        ));
                    }
                    Some(Motion::BackAndForth {
                        from: pose,
                        to: ms.to.to_isometry(),
                        period: ms.period,
                        phase: ms.phase,
                    })
                }
            };
            let sweep = match &motion {
                Some(m) => Some(sweep_volume(&shape, m).ok_or_else(|| {
                    invalid(
                        loc.clone(),
                        format!("obstacle '{}': its swept volume is degenerate", spec.name),
                    )
                })?),
                None => None,
            };
            obstacles.push(Obstacle::new(
                ObstacleId(i as u32),
                spec.name.clone(),
                shape,
                pose,
                motion,
                sweep,
            ));
            obstacle_locations.push(loc);
        }

        let mut objects = Vec::new();
        for (i, o) in raw.objects.iter().enumerate() {
            let loc = at(o.span());
            let spec = o.get_ref();
            check_name(&spec.name, &loc, "object")?;
            let shape = build(&spec.shape, &format!("object '{}'", spec.name))?;
            if shape.surface.is_some() && shape.parts.is_empty() {
                return Err(invalid(
                    loc,
                    format!(
                        "object '{}': manipulated objects must be solids (box, prism, convex…), not surface meshes",
                        spec.name
                    ),
                ));
            }
            for (what, p) in [("start", &spec.start), ("goal", &spec.goal)] {
                let ploc = at(p.span());
                let ps = p.get_ref();
                if !ps.is_finite() {
                    return Err(invalid(
                        ploc,
                        format!("object '{}': {what} pose is not finite", spec.name),
                    ));
                }
                let iso = ps.to_isometry();
                let b = shape.local_aabb.transform_by(&iso);
                if (0..3).any(|k| b.mins[k] < workspace.mins[k] || b.maxs[k] > workspace.maxs[k]) {
                    return Err(invalid(
                        ploc,
                        format!(
                            "object '{}': {what} {:?} puts the object outside the workspace",
                            spec.name, ps.position
                        ),
                    ));
                }
                for (ob, ospec) in obstacles.iter().zip(&raw.obstacles) {
                    if let Some(why) = pose_conflict(ob, ospec.get_ref(), &shape, &iso) {
                        return Err(invalid(
                            ploc,
                            format!("object '{}': {what} {:?} {why}", spec.name, ps.position),
                        ));
                    }
                }
            }
            objects.push(ManipulatedObject {
                id: ObjectId(i as u32),
                name: spec.name.clone(),
                shape,
                shape_tag: spec.shape_tag.clone(),
                start: spec.start.get_ref().to_isometry(),
                goal: spec.goal.get_ref().to_isometry(),
                location: loc,
            });
        }
        if objects.is_empty() {
            return Err(invalid(
                Location::file_only(file),
                "a scene needs at least one [[objects]] entry".to_string(),
            ));
        }

        let mut places = Vec::new();
        for p in &raw.places {
            let loc = at(p.span());
            let spec = p.get_ref();
            check_name(&spec.name, &loc, "place")?;
            if !spec.region.is_valid() {
                return Err(invalid(
                    loc,
                    format!(
                        "place '{}': region needs finite min < max, got min {:?} max {:?}",
                        spec.name, spec.region.min, spec.region.max
                    ),
                ));
            }
            let r = &spec.region;
            if (0..3).any(|k| r.min[k] < ws.min[k] - 1e-9 || r.max[k] > ws.max[k] + 1e-9) {
                return Err(invalid(
                    loc,
                    format!(
                        "place '{}': region reaches outside the workspace",
                        spec.name
                    ),
                ));
            }
            places.push(DeclaredPlace {
                spec: spec.clone(),
                location: loc,
            });
        }

        meshes.sort_by(|a, b| a.0.cmp(&b.0));
        let mut h = Sha256::new();
        h.update(text.as_bytes());
        for (n, b) in &meshes {
            h.update(n.as_bytes());
            h.update((b.len() as u64).to_le_bytes());
            h.update(b);
        }
        let digest = h.finalize().iter().map(|b| format!("{b:02x}")).collect();

        Ok(Scene {
            name: raw.name,
            description: raw.description,
            file: file.to_string(),
            source: text.to_string(),
            digest,
            meshes,
            workspace,
            min_cell,
            identification,
            obstacles,
            obstacle_locations,
            objects,
            places,
            workspace_location: ws_loc,
            warnings,
        })
    }

    /// Parses a scene that references no mesh files.
    pub fn parse_str(file: &str, text: &str) -> Result<Scene> {
        Self::parse(file, text, &mut |name| {
            Err(format!("no mesh resolver given, cannot load '{name}'"))
        })
    }

    /// The object named `name`.
    pub fn object(&self, name: &str) -> Option<&crate::scene::ManipulatedObject> {
        self.objects.iter().find(|o| o.name == name)
    }
}

/// The warning for an obstacle whose mesh is open (not watertight or not consistently
/// oriented, or enclosing no volume), `None` for any other obstacle.
fn open_mesh_warning(loc: &Location, spec: &ObstacleSpec, shape: &Shape) -> Option<String> {
    let s = shape.surface.as_ref().filter(|s| !s.closed)?;
    let file = spec.shape.get_ref().file.as_deref().unwrap_or("?");
    let what = if s.open_edges > 0 {
        format!(
            "is not closed ({} boundary or non-manifold edges)",
            s.open_edges
        )
    } else {
        "encloses no volume".to_string()
    };
    Some(format!(
        "{loc}: obstacle '{}': mesh '{file}' {what}: treated as a surface, its inside is free space",
        spec.name
    ))
}

/// Why `shape` at `iso` (an object's start or goal) is not allowed against obstacle `ob`
/// (declared as `spec`): inside its closed mesh, in collision with it or with its sweep.
fn pose_conflict(
    ob: &Obstacle,
    spec: &ObstacleSpec,
    shape: &Shape,
    iso: &Isometry3<f64>,
) -> Option<String> {
    let hit = match &ob.sweep {
        None => ob.shape.intersects(&ob.pose, shape, iso),
        Some(s) => s.intersects(&Isometry3::identity(), shape, iso),
    };
    if !hit {
        return None;
    }
    let inside = ob.sweep.is_none()
        && ob
            .shape
            .surface
            .as_ref()
            .is_some_and(|s| s.closed && !shape.crosses_surface(iso, &ob.pose, s));
    Some(if inside {
        format!(
            "is inside the closed mesh '{}' of obstacle '{}'",
            spec.shape.get_ref().file.as_deref().unwrap_or("?"),
            ob.name
        )
    } else {
        format!(
            "is in collision with obstacle '{}'{}",
            ob.name,
            if ob.sweep.is_some() {
                " (its swept volume)"
            } else {
                ""
            }
        )
    })
}
