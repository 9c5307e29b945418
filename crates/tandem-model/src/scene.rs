//! Scene files: the human-editable TOML format, and the validated [`Scene`] built from it.
//! Every key, with its unit, range and default: `docs/scene-format.md`.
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

use crate::error::ShapeBuildError;
use crate::error::{Location, MeshLoadError, ModelError, Result};
use crate::ids::{ObjectId, ObstacleId};
use crate::mesh::{TriangleMesh, parse_mesh};
use crate::obstacle::{Motion, Obstacle, sweep_volume};
use crate::place::{Complexity, Region};
use crate::pose::PoseSpec;
use crate::shape::{Shape, ShapeSpec, build_shape};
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
    pub identification: Option<IdentificationTable>,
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OctreeSpec {
    /// Smallest cell side, metres: cells are split until they are no larger (its span
    /// locates errors about it).
    pub min_cell: Spanned<f64>,
}

/// `[identification]` as written: each value with its span (errors point at it).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IdentificationTable {
    /// See [`IdentificationSpec::margin`].
    pub margin: Option<Spanned<f64>>,
    /// See [`IdentificationSpec::min_extent`].
    pub min_extent: Option<Spanned<f64>>,
}

/// `[identification]`: automatic place identification parameters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IdentificationSpec {
    /// How far an identified passage place reaches into its neighbours, metres
    /// (default: 4 octree cells).
    pub margin: Option<f64>,
    /// Smallest side of an identified room, metres (default: 3 octree cells; rooms found
    /// in what the lattice left also need the largest object's diameter).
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
    /// The region (its span locates errors about it).
    pub region: Spanned<Region>,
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

/// How far, metres, a box may reach past the workspace bounds and still count as inside it
/// (absorbs the rounding of bounds and poses written as decimals).
pub const WORKSPACE_TOLERANCE: f64 = 1e-9;

/// True if the box `b` lies inside the `workspace` bounds, up to [`WORKSPACE_TOLERANCE`] on
/// every side. The one workspace-containment test: an object's start and goal (its bounds at
/// the pose), a declared place's region, a pose the planner checks
/// ([`crate::environment::EnvironmentModel::inside_workspace`] and the planner's collision
/// checker) and an operator's position (the session; a point is a box of zero size) all go
/// through it. False when a bound is NaN.
pub fn inside_workspace(workspace: &Aabb, b: &Aabb) -> bool {
    (0..3).all(|k| {
        b.mins[k] >= workspace.mins[k] - WORKSPACE_TOLERANCE
            && b.maxs[k] <= workspace.maxs[k] + WORKSPACE_TOLERANCE
    })
}

impl Scene {
    /// Parses and validates a scene from its text. `file` names it in errors; `resolve`
    /// returns the bytes of a mesh file given its path as written in the scene.
    ///
    /// The steps, one function or type each: the TOML is read (`parse_toml`: syntax, and
    /// each shape kind's fields, by serde), the scene-wide settings validated (`Settings`),
    /// every mesh file resolved once (`MeshFiles`), the entries built and checked in scene
    /// order (`EntryBuilder`: the first faulty entry is the one reported), and the scene
    /// digested (`digest`: the source text and the mesh bytes).
    pub fn parse(
        file: &str,
        text: &str,
        resolve: &mut dyn FnMut(&str) -> std::result::Result<Vec<u8>, String>,
    ) -> Result<Scene> {
        let raw = parse_toml(file, text)?;
        let at = Locator::new(file, text);
        let settings = Settings::validate(&raw, &at)?;
        let mut entries = EntryBuilder {
            at,
            workspace: settings.workspace,
            meshes: MeshFiles::resolve(&raw, resolve),
            names: Vec::new(),
        };
        let mut obstacles = Vec::new();
        let mut obstacle_locations = Vec::new();
        let mut warnings = Vec::new();
        for (i, o) in raw.obstacles.iter().enumerate() {
            let (obstacle, warning) = entries.obstacle(i, o)?;
            obstacles.push(obstacle);
            obstacle_locations.push(entries.at.at(o.span()));
            warnings.extend(warning);
        }
        let objects = (raw.objects.iter().enumerate())
            .map(|(i, o)| entries.object(i, o, &obstacles, &raw.obstacles))
            .collect::<Result<Vec<_>>>()?;
        if objects.is_empty() {
            return Err(ModelError::Invalid {
                location: Location::file_only(file),
                message: "a scene needs at least one [[objects]] entry".to_string(),
            });
        }
        let places = (raw.places.iter())
            .map(|p| entries.place(p))
            .collect::<Result<Vec<_>>>()?;
        let meshes = entries.meshes.into_used();
        Ok(Scene {
            name: raw.name,
            description: raw.description,
            file: file.to_string(),
            source: text.to_string(),
            digest: digest(text, &meshes),
            meshes,
            workspace: settings.workspace,
            min_cell: settings.min_cell,
            identification: settings.identification,
            obstacles,
            obstacle_locations,
            objects,
            places,
            workspace_location: settings.workspace_location,
            warnings,
        })
    }

    /// Parses a scene that references no mesh files.
    pub fn parse_str(file: &str, text: &str) -> Result<Scene> {
        Self::parse(file, text, &mut |name| {
            Err(format!("no mesh resolver given, cannot load '{name}'"))
        })
    }

    /// True if the point `p` lies inside the workspace ([`inside_workspace`] of a box of
    /// zero size).
    pub fn workspace_contains_point(&self, p: [f64; 3]) -> bool {
        let p = nalgebra::Point3::from(p);
        inside_workspace(&self.workspace, &Aabb::new(p, p))
    }

    /// The object named `name`.
    pub fn object(&self, name: &str) -> Option<&crate::scene::ManipulatedObject> {
        self.objects.iter().find(|o| o.name == name)
    }
}

/// Step 1: the scene file as deserialized; a TOML or format error (unknown key, wrong type,
/// a field missing or foreign to a shape's kind) is a [`ModelError::Syntax`] at its place.
fn parse_toml(file: &str, text: &str) -> Result<SceneFile> {
    toml::from_str(text).map_err(|e| ModelError::Syntax {
        location: Location::from_offset(file, text, e.span().map(|s| s.start).unwrap_or(0)),
        message: crate::error::sanitized(e.message().trim(), crate::error::MAX_MESSAGE_CHARS),
    })
}

/// Turns byte spans of the scene text into [`Location`]s.
struct Locator<'a> {
    file: &'a str,
    text: &'a str,
    lines: crate::error::LineIndex,
}

impl<'a> Locator<'a> {
    fn new(file: &'a str, text: &'a str) -> Self {
        Locator {
            file,
            text,
            lines: crate::error::LineIndex::new(text),
        }
    }

    /// Where `span` starts.
    fn at(&self, span: std::ops::Range<usize>) -> Location {
        Location::from_index(self.file, self.text, &self.lines, span.start)
    }
}

/// Most obstacles a scene may hold (a whole generated building floor has a few thousand).
pub const MAX_OBSTACLES: usize = 100_000;

/// Most manipulated objects a scene may hold.
pub const MAX_OBJECTS: usize = 1_000;

/// Most declared places a scene may hold.
pub const MAX_PLACES: usize = 10_000;

/// Longest name of an obstacle, object or place, in characters.
pub const MAX_NAME_CHARS: usize = 128;

/// An [`ModelError::Invalid`] error (its message [`crate::sanitized`]).
fn invalid(location: Location, message: String) -> ModelError {
    let message = crate::error::sanitized(&message, crate::error::MAX_MESSAGE_CHARS);
    ModelError::Invalid { location, message }
}

/// Step 2: the scene-wide settings, validated.
struct Settings {
    workspace: Aabb,
    workspace_location: Location,
    min_cell: f64,
    identification: IdentificationSpec,
}

impl Settings {
    /// The workspace (finite, min < max), the octree cell (default: 1/64 of the largest
    /// side) and the identification parameters (positive) of `raw`.
    fn validate(raw: &SceneFile, at: &Locator) -> Result<Settings> {
        Self::counts(raw, at)?;
        let workspace_location = at.at(raw.workspace.span());
        let ws = *raw.workspace.get_ref();
        if !ws.is_valid() {
            return Err(invalid(
                workspace_location,
                format!(
                    "workspace needs finite min < max on every axis, got min {:?} max {:?}",
                    ws.min, ws.max
                ),
            ));
        }
        // A workspace of ±1e308 m gives an octree of depth 0 and plans that "succeed" at any
        // scale: every coordinate is held to the bound of shape lengths and meshes.
        let limit = crate::shape::MAX_SHAPE_LENGTH;
        if ws.min.iter().chain(ws.max.iter()).any(|v| v.abs() > limit) {
            return Err(invalid(
                workspace_location,
                format!(
                    "workspace corners must lie within ±{limit:e} m of the origin, got min {:?} max {:?}",
                    ws.min, ws.max
                ),
            ));
        }
        let max_extent = ws.extents().iter().cloned().fold(0.0, f64::max);
        let min_cell = match &raw.octree {
            Some(o) => Self::min_cell(o, at, max_extent)?,
            None => max_extent / 64.0,
        };
        let identification = match &raw.identification {
            Some(idf) => Self::identification(idf, at)?,
            None => IdentificationSpec::default(),
        };
        Ok(Settings {
            workspace: ws.aabb(),
            workspace_location,
            min_cell,
            identification,
        })
    }

    /// At most [`MAX_OBSTACLES`] obstacles, [`MAX_OBJECTS`] objects, [`MAX_PLACES`] places;
    /// a scene name of at most [`MAX_NAME_CHARS`] characters.
    fn counts(raw: &SceneFile, at: &Locator) -> Result<()> {
        for (what, n, max, first_over) in [
            (
                "obstacles",
                raw.obstacles.len(),
                MAX_OBSTACLES,
                raw.obstacles.get(MAX_OBSTACLES).map(|o| o.span()),
            ),
            (
                "objects",
                raw.objects.len(),
                MAX_OBJECTS,
                raw.objects.get(MAX_OBJECTS).map(|o| o.span()),
            ),
            (
                "places",
                raw.places.len(),
                MAX_PLACES,
                raw.places.get(MAX_PLACES).map(|o| o.span()),
            ),
        ] {
            if let Some(span) = first_over {
                return Err(invalid(
                    at.at(span),
                    format!("a scene may hold at most {max} {what}, this one has {n}"),
                ));
            }
        }
        let len = raw.name.chars().count();
        if len > MAX_NAME_CHARS || raw.name.chars().any(char::is_control) {
            return Err(invalid(
                Location::file_only(at.file),
                format!(
                    "scene name '{}' must be at most {MAX_NAME_CHARS} characters without \
                     control characters (it has {len})",
                    crate::error::sanitized(&raw.name, 40)
                ),
            ));
        }
        Ok(())
    }

    /// `octree.min_cell`: in `(0, max_extent]`, at most 1024 cells per side.
    fn min_cell(o: &Spanned<OctreeSpec>, at: &Locator, max_extent: f64) -> Result<f64> {
        let c = *o.get_ref().min_cell.get_ref();
        let span = o.get_ref().min_cell.span();
        if !c.is_finite() || c <= 0.0 || c > max_extent {
            return Err(invalid(
                at.at(span.clone()),
                format!("octree.min_cell must be in (0, {max_extent}], got {c}"),
            ));
        }
        if max_extent / c > 1024.0 {
            return Err(invalid(
                at.at(span),
                format!(
                    "octree.min_cell {c} is too fine for a {max_extent} m workspace (more than 1024 cells per side)"
                ),
            ));
        }
        Ok(c)
    }

    /// `[identification]`: the lengths given are positive.
    fn identification(idf: &IdentificationTable, at: &Locator) -> Result<IdentificationSpec> {
        for (k, v) in [("margin", &idf.margin), ("min_extent", &idf.min_extent)] {
            if let Some(v) = v
                && (!v.get_ref().is_finite() || *v.get_ref() <= 0.0)
            {
                return Err(invalid(
                    at.at(v.span()),
                    format!("identification.{k} must be positive, got {}", v.get_ref()),
                ));
            }
        }
        Ok(IdentificationSpec {
            margin: idf.margin.as_ref().map(|v| *v.get_ref()),
            min_extent: idf.min_extent.as_ref().map(|v| *v.get_ref()),
        })
    }
}

/// Step 3: every mesh file the scene's shapes name, resolved and parsed once, in scene
/// order. A failure is kept and reported by the first shape that uses the file, so that the
/// first faulty entry in scene order is the one reported.
struct MeshFiles {
    files: Vec<(
        String,
        std::result::Result<(Vec<u8>, TriangleMesh), MeshLoadError>,
    )>,
}

impl MeshFiles {
    /// Resolves the mesh files of `raw`'s obstacles and objects through `resolve`.
    fn resolve(
        raw: &SceneFile,
        resolve: &mut dyn FnMut(&str) -> std::result::Result<Vec<u8>, String>,
    ) -> Self {
        let shapes = (raw.obstacles.iter().map(|o| &o.get_ref().shape))
            .chain(raw.objects.iter().map(|o| &o.get_ref().shape));
        let mut files: Vec<(String, _)> = Vec::new();
        for name in shapes.filter_map(|s| s.get_ref().mesh_file()) {
            if files.iter().any(|(n, _)| n == name) {
                continue;
            }
            let loaded = resolve(name)
                .map_err(MeshLoadError::Unavailable)
                .and_then(|bytes| {
                    let mesh = parse_mesh(name, &bytes)?;
                    Ok((bytes, mesh))
                });
            files.push((name.to_string(), loaded));
        }
        MeshFiles { files }
    }

    /// The mesh of file `name` (as written in the scene), or why there is none.
    fn load(&self, name: &str) -> std::result::Result<TriangleMesh, MeshLoadError> {
        match self.files.iter().find(|(n, _)| n == name) {
            Some((_, Ok((_, mesh)))) => Ok(mesh.clone()),
            Some((_, Err(e))) => Err(e.clone()),
            None => Err(MeshLoadError::Unavailable(format!(
                "'{name}' was not resolved"
            ))),
        }
    }

    /// The files loaded (name as written, bytes), sorted by name.
    fn into_used(self) -> Vec<(String, Vec<u8>)> {
        let mut used: Vec<(String, Vec<u8>)> = (self.files.into_iter())
            .filter_map(|(n, r)| r.ok().map(|(bytes, _)| (n, bytes)))
            .collect();
        used.sort_by(|a, b| a.0.cmp(&b.0));
        used
    }
}

/// Step 4: builds and checks the entries (obstacles, objects, places) one by one.
struct EntryBuilder<'a> {
    at: Locator<'a>,
    workspace: Aabb,
    meshes: MeshFiles,
    /// Every name declared so far, with where.
    names: Vec<(String, Location)>,
}

impl EntryBuilder<'_> {
    /// Checks that the `what` name `name` declared at `loc` is not empty and not taken.
    fn name(&mut self, name: &str, loc: &Location, what: &str) -> Result<()> {
        if name.trim().is_empty() {
            return Err(invalid(
                loc.clone(),
                format!("{what} name must not be empty"),
            ));
        }
        let len = name.chars().count();
        if len > MAX_NAME_CHARS || name.chars().any(char::is_control) {
            let shown = crate::error::sanitized(name, 40);
            return Err(invalid(
                loc.clone(),
                format!(
                    "{what} name '{shown}' must be at most {MAX_NAME_CHARS} characters \
                     without control characters (it has {len})"
                ),
            ));
        }
        if let Some((_, first)) = self.names.iter().find(|(n, _)| n == name) {
            return Err(invalid(
                loc.clone(),
                format!("duplicate name '{name}' (first declared at {first})"),
            ));
        }
        self.names.push((name.to_string(), loc.clone()));
        Ok(())
    }

    /// The geometry of `spec`, errors located at the spec and prefixed by `owner`.
    fn shape(&self, spec: &Spanned<ShapeSpec>, owner: &str) -> Result<Shape> {
        let location = self.at.at(spec.span());
        build_shape(spec.get_ref(), &mut |name| self.meshes.load(name)).map_err(|e| match e {
            ShapeBuildError::Mesh { file, error } => ModelError::Mesh {
                location,
                mesh: file,
                message: error.to_string(),
            },
            e => invalid(location, format!("{owner}: {e}")),
        })
    }

    /// Obstacle `i`: name, pose, shape, motion and swept volume checked; the warning for an
    /// open mesh.
    fn obstacle(
        &mut self,
        i: usize,
        o: &Spanned<ObstacleSpec>,
    ) -> Result<(Obstacle, Option<String>)> {
        let loc = self.at.at(o.span());
        let spec = o.get_ref();
        self.name(&spec.name, &loc, "obstacle")?;
        if !spec.pose.is_finite() {
            return Err(invalid(
                loc,
                format!("obstacle '{}': pose is not finite", spec.name),
            ));
        }
        let shape = self.shape(&spec.shape, &format!("obstacle '{}'", spec.name))?;
        let warning = open_mesh_warning(&self.at.at(spec.shape.span()), spec, &shape);
        let pose = spec.pose.to_isometry();
        let motion = match &spec.motion {
            None => None,
            Some(m) => Some(checked_motion(
                &spec.name,
                pose,
                m.get_ref(),
                self.at.at(m.span()),
            )?),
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
        let obstacle = Obstacle::new(
            ObstacleId(i as u32),
            spec.name.clone(),
            shape,
            pose,
            motion,
            sweep,
        );
        Ok((obstacle, warning))
    }

    /// Object `i`: name and shape checked (a solid), start and goal checked against the
    /// workspace and the `obstacles` (declared as `specs`).
    fn object(
        &mut self,
        i: usize,
        o: &Spanned<ObjectSpec>,
        obstacles: &[Obstacle],
        specs: &[Spanned<ObstacleSpec>],
    ) -> Result<ManipulatedObject> {
        let loc = self.at.at(o.span());
        let spec = o.get_ref();
        self.name(&spec.name, &loc, "object")?;
        let shape = self.shape(&spec.shape, &format!("object '{}'", spec.name))?;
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
            self.check_pose(&spec.name, what, p, &shape, obstacles, specs)?;
        }
        Ok(ManipulatedObject {
            id: ObjectId(i as u32),
            name: spec.name.clone(),
            shape,
            shape_tag: spec.shape_tag.clone(),
            start: spec.start.get_ref().to_isometry(),
            goal: spec.goal.get_ref().to_isometry(),
            location: loc,
        })
    }

    /// The `what` pose (start or goal) `p` of object `name` of shape `shape`: finite, inside
    /// the workspace, clear of every obstacle.
    fn check_pose(
        &self,
        name: &str,
        what: &str,
        p: &Spanned<PoseSpec>,
        shape: &Shape,
        obstacles: &[Obstacle],
        specs: &[Spanned<ObstacleSpec>],
    ) -> Result<()> {
        let ploc = self.at.at(p.span());
        let ps = p.get_ref();
        if !ps.is_finite() {
            return Err(invalid(
                ploc,
                format!("object '{name}': {what} pose is not finite"),
            ));
        }
        let iso = ps.to_isometry();
        if !inside_workspace(&self.workspace, &shape.local_aabb.transform_by(&iso)) {
            return Err(invalid(
                ploc,
                format!(
                    "object '{name}': {what} {:?} puts the object outside the workspace",
                    ps.position
                ),
            ));
        }
        for (ob, ospec) in obstacles.iter().zip(specs) {
            if let Some(why) = pose_conflict(ob, ospec.get_ref(), shape, &iso) {
                return Err(invalid(
                    ploc,
                    format!("object '{name}': {what} {:?} {why}", ps.position),
                ));
            }
        }
        Ok(())
    }

    /// A declared place: name checked, region valid and inside the workspace.
    fn place(&mut self, p: &Spanned<PlaceSpec>) -> Result<DeclaredPlace> {
        let loc = self.at.at(p.span());
        let spec = p.get_ref();
        self.name(&spec.name, &loc, "place")?;
        let region = spec.region.get_ref();
        let rloc = self.at.at(spec.region.span());
        if !region.is_valid() {
            return Err(invalid(
                rloc,
                format!(
                    "place '{}': region needs finite min < max, got min {:?} max {:?}",
                    spec.name, region.min, region.max
                ),
            ));
        }
        if !inside_workspace(&self.workspace, &region.aabb()) {
            return Err(invalid(
                rloc,
                format!(
                    "place '{}': region reaches outside the workspace",
                    spec.name
                ),
            ));
        }
        Ok(DeclaredPlace {
            spec: spec.clone(),
            location: loc,
        })
    }
}

/// The motion `ms` (declared at `mloc`) of obstacle `name`, which starts at `pose`: a known
/// kind, a positive period, a phase in `[0, 1)`, a finite target.
fn checked_motion(
    name: &str,
    pose: Isometry3<f64>,
    ms: &MotionSpec,
    mloc: Location,
) -> Result<Motion> {
    if ms.kind != "back_and_forth" {
        return Err(invalid(
            mloc,
            format!(
                "obstacle '{name}': unknown motion kind '{}' (expected back_and_forth)",
                ms.kind
            ),
        ));
    }
    if !ms.period.is_finite() || ms.period <= 0.0 {
        return Err(invalid(
            mloc,
            format!(
                "obstacle '{name}': motion period must be positive, got {}",
                ms.period
            ),
        ));
    }
    if !ms.phase.is_finite() || !(0.0..1.0).contains(&ms.phase) {
        return Err(invalid(
            mloc,
            format!(
                "obstacle '{name}': motion phase must be in [0, 1), got {}",
                ms.phase
            ),
        ));
    }
    if !ms.to.is_finite() {
        return Err(invalid(
            mloc,
            format!("obstacle '{name}': motion target pose is not finite"),
        ));
    }
    Ok(Motion::BackAndForth {
        from: pose,
        to: ms.to.to_isometry(),
        period: ms.period,
        phase: ms.phase,
    })
}

/// Step 5: SHA-256 of the source text, then of every mesh file (name, length as u64 little
/// endian, bytes; `meshes` sorted by name), hex. The text, not a re-serialisation: a scene's
/// digest depends on its bytes only.
fn digest(text: &str, meshes: &[(String, Vec<u8>)]) -> String {
    let mut h = Sha256::new();
    h.update(text.as_bytes());
    for (n, b) in meshes {
        h.update(n.as_bytes());
        h.update((b.len() as u64).to_le_bytes());
        h.update(b);
    }
    hex::encode(h.finalize())
}

/// The warning for an obstacle whose mesh is open (not watertight or not consistently
/// oriented, or enclosing no volume), `None` for any other obstacle.
fn open_mesh_warning(loc: &Location, spec: &ObstacleSpec, shape: &Shape) -> Option<String> {
    let s = shape.surface.as_ref().filter(|s| !s.closed)?;
    let file = spec.shape.get_ref().mesh_file().unwrap_or("?");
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
            spec.shape.get_ref().mesh_file().unwrap_or("?"),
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
