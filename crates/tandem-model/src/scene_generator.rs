//! Generated scenes with ground truth: a seeded corpus of building layouts on which place
//! identification can be checked (issue 13).
//!
//! [`generate`] turns a [`GeneratorConfig`] into scene TOML without `[[places]]` (so that
//! identification must find them), the bytes of the mesh files the scene refers to, and its
//! [`GroundTruth`]: which rooms exist (their free interior as boxes) and which pairs of rooms a
//! door or a stairwell joins. The truth is also written at the top of the TOML as a comment.
//!
//! # Layouts
//! * [`GeneratedKind::Rooms`]: a floor of 4–20 m a side, 2.5–3.5 m high per storey, laid out
//!   either as a grid of 2×2 up to 4×3 rooms or by recursive binary splits (rooms of
//!   different sizes, corridors). Sometimes two neighbouring rooms become one L-shaped or
//!   partitioned room through a wide opening that leaves a stub of wall. A random spanning
//!   tree of the room adjacency graph gets doors, plus up to two extra doors (loops).
//!   Walls are 0.1–0.3 m thick at random offsets; doors are 0.6–1.2 m wide, 1.9–2.2 m high,
//!   anywhere along the shared wall, sometimes 0.05–0.12 m from a corner. Rooms get 0–3
//!   pieces of furniture (tables on legs, solid blocks), one seed in four a closed OBJ mesh
//!   (a box or a prism), one in two a moving obstacle; none of them near a door.
//! * [`GeneratedKind::Floor`]: the large variant, a 60 × 40 × 3 m building floor: a grid of
//!   corridors between blocks of rooms, each room with a 0.8 m door to a corridor (some with
//!   two, some with one to a neighbour), thousands of wall panels, freestanding partitions at
//!   an angle in some rooms.
//!
//! With several floors, a slab (boxes around one rectangular hatch of at least 1.2 × 1.2 m)
//! separates consecutive storeys; the hatch joins one room below to one room above and is a
//! `vertical` door of the truth.
//!
//! # Guarantees
//! Every room is reachable; a door's region (the opening through the wall or slab) is free of
//! obstacles, moving ones included; the manipulated object ([`OBJECT_NAME`], a cube of
//! 0.1–0.2 m half extent) starts and ends in two different rooms, clear of every obstacle.
//! `octree.min_cell` is at most a quarter of the narrowest door (so doors are at least four
//! cells wide), and a power-of-two fraction of the longest side: at most 256 cells on it for
//! `Rooms`. No face of a wall, slab, door or piece of furniture lies on a boundary of the
//! workspace divided into 1024 parts per axis, hence on no octree cell boundary at any
//! resolution the scene format allows.
//!
//! Pure: no IO, no clock; all randomness from [`SeededRng`]; coordinates are rounded to the
//! millimetre (half-millimetre for faces and centres) and written with four decimals, so the
//! same configuration gives the same bytes on every machine.

use crate::place::Region;
use crate::rng::SeededRng;
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

mod office;

/// Name of the manipulated object of every generated scene.
pub const OBJECT_NAME: &str = "cube";

/// Smallest room side between wall centre lines, metres.
const MIN_ROOM: f64 = 2.0;
/// Shortest shared wall (between the two rooms' interiors) that can take a door.
const MIN_SPAN: f64 = 0.8;
/// Widths of doors in `Rooms` scenes.
const DOOR_WIDTH: (f64, f64) = (0.6, 1.2);
/// Heights of doors in `Rooms` scenes.
const DOOR_HEIGHT: (f64, f64) = (1.9, 2.2);
/// Closest a door comes to a corner.
const CORNER_GAP: f64 = 0.05;
/// Smallest side of a hatch.
const HATCH_MIN: f64 = 1.2;
/// Doors are at least this many octree cells wide.
const CELLS_ACROSS_DOOR: f64 = 4.0;
/// Faces keep off the boundaries of the workspace divided into this many parts per axis.
const GRID_CHECK_CELLS: f64 = 1024.0;
/// Gap between furniture and walls.
const WALL_GAP: f64 = 0.5;
/// Gap between two pieces of furniture.
const PIECE_GAP: f64 = 0.6;
/// Attempts of a rejection loop before it gives up or takes a fallback.
const ATTEMPTS: usize = 64;

/// Which kind of layout to generate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GeneratedKind {
    /// Rooms on a 4–20 m floor: grids and recursive splits (at most 256 octree cells a side).
    Rooms,
    /// The large variant: a 60 × 40 × 3 m building floor with thousands of wall boxes.
    Floor,
    /// `Rooms` as a scan of a used office: open-plan and L-shaped rooms, clutter, enclosures
    /// with a pierced lid and a slot, ragged walls, bumps, speckle and missing wall pieces.
    Office,
    /// `Floor` with the clutter, enclosures and scan noise of `Office`.
    OfficeFloor,
}

impl GeneratedKind {
    /// The kind as written on the command line and in scene names (`office_floor`).
    pub fn word(self) -> &'static str {
        match self {
            GeneratedKind::Rooms => "rooms",
            GeneratedKind::Floor => "floor",
            GeneratedKind::Office => "office",
            GeneratedKind::OfficeFloor => "office_floor",
        }
    }
}

/// What to generate. Everything else comes from the seed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GeneratorConfig {
    /// Layout kind.
    pub kind: GeneratedKind,
    /// The seed.
    pub seed: u64,
    /// Storeys (at least 1), joined by one hatch per slab.
    pub floors: u32,
}

impl Default for GeneratorConfig {
    fn default() -> Self {
        Self {
            kind: GeneratedKind::Rooms,
            seed: 0,
            floors: 1,
        }
    }
}

impl GeneratorConfig {
    /// A `Rooms` scene.
    pub fn rooms(seed: u64, floors: u32) -> Self {
        Self {
            kind: GeneratedKind::Rooms,
            seed,
            floors,
        }
    }

    /// The large building floor.
    pub fn floor(seed: u64) -> Self {
        Self {
            kind: GeneratedKind::Floor,
            seed,
            floors: 1,
        }
    }

    /// Corpus member `seed`: a `Rooms` scene with 1 floor (6 seeds in 10), 2 (3 in 10) or 3.
    pub fn corpus(seed: u64) -> Self {
        let floors = match seed % 10 {
            3 | 6 | 8 => 2,
            9 => 3,
            _ => 1,
        };
        Self::rooms(seed, floors)
    }

    /// Office corpus member `seed`: an `Office` scene with 1 floor (7 seeds in 10) or 2.
    pub fn office(seed: u64) -> Self {
        let floors = match seed % 10 {
            3 | 6 | 8 => 2,
            _ => 1,
        };
        Self {
            kind: GeneratedKind::Office,
            seed,
            floors,
        }
    }

    /// The large floor as a cluttered, scanned office (one storey).
    pub fn office_floor(seed: u64) -> Self {
        Self {
            kind: GeneratedKind::OfficeFloor,
            seed,
            floors: 1,
        }
    }

    /// The scene name, e.g. `gen_rooms_s7_f2`.
    pub fn scene_name(&self) -> String {
        let kind = self.kind.word();
        format!("gen_{kind}_s{}_f{}", self.seed, self.floors.max(1))
    }
}

/// A generated scene: its TOML, the mesh files it refers to, and its ground truth.
#[derive(Clone, Debug, PartialEq)]
pub struct GeneratedScene {
    /// Scene name (also the stem of its mesh files).
    pub name: String,
    /// The scene file.
    pub toml: String,
    /// Mesh files (name as written in the scene, bytes), sorted by name.
    pub meshes: Vec<(String, Vec<u8>)>,
    /// Rooms and doors.
    pub truth: GroundTruth,
}

impl GeneratedScene {
    /// Parses the scene, serving its meshes from [`GeneratedScene::meshes`].
    pub fn parse(&self) -> crate::error::Result<Scene> {
        Scene::parse(&format!("{}.toml", self.name), &self.toml, &mut |name| {
            self.meshes
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, b)| b.clone())
                .ok_or_else(|| format!("the generated scene has no mesh '{name}'"))
        })
    }
}

/// The ground truth of a generated scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// Rooms (corridors included).
    pub rooms: Vec<TruthRoom>,
    /// Doors and hatches.
    pub doors: Vec<TruthDoor>,
    /// The manipulated object's start and goal.
    pub object: TruthObject,
}

/// A room of the ground truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthRoom {
    /// Name, e.g. `f0_room3`, `f1_corridor2`, `f0_corridors`.
    pub name: String,
    /// Its free interior as disjoint boxes (an L-shaped room has several), floor to ceiling.
    /// Furniture inside is not cut out.
    pub boxes: Vec<Region>,
    /// Storey, 0 at the bottom.
    pub floor: u32,
}

/// A door (or hatch) of the ground truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthDoor {
    /// The two rooms it joins (indices into [`GroundTruth::rooms`]), lower first.
    pub rooms: (usize, usize),
    /// The opening: through the wall (or slab), door width, floor to door height.
    pub region: Region,
    /// True for a hatch through a slab between storeys.
    pub vertical: bool,
}

/// The manipulated object of the ground truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthObject {
    /// Its name ([`OBJECT_NAME`]).
    pub name: String,
    /// Start position.
    pub start: [f64; 3],
    /// Goal position.
    pub goal: [f64; 3],
    /// Room of the start.
    pub start_room: usize,
    /// Room of the goal (another room).
    pub goal_room: usize,
}

impl GroundTruth {
    /// The room whose boxes contain `p`, if any.
    pub fn room_at(&self, p: &[f64; 3]) -> Option<usize> {
        self.rooms
            .iter()
            .position(|r| r.boxes.iter().any(|b| b.contains(p)))
    }

    /// Volume of `region` inside room `room`.
    pub fn volume_in_room(&self, room: usize, region: &Region) -> f64 {
        self.rooms[room]
            .boxes
            .iter()
            .filter_map(|b| b.intersection(region))
            .map(|r| r.volume())
            .sum()
    }

    /// The volume of `place` (all of its boxes) inside room `room`.
    pub fn place_volume_in_room(&self, room: usize, place: &crate::place::Place) -> f64 {
        place
            .boxes()
            .iter()
            .map(|b| self.volume_in_room(room, b))
            .sum()
    }

    /// The pairs of rooms joined by at least one door or hatch, lower index first.
    pub fn door_pairs(&self) -> BTreeSet<(usize, usize)> {
        self.doors.iter().map(|d| d.rooms).collect()
    }

    /// The human-readable comment block written at the top of the scene file.
    pub fn comment(&self) -> String {
        let vertical = self.doors.iter().filter(|d| d.vertical).count();
        let mut s = format!(
            "# ground truth: {} rooms, {} doors ({vertical} vertical), {} room pairs joined\n",
            self.rooms.len(),
            self.doors.len(),
            self.door_pairs().len()
        );
        s.push_str("#   rooms (free interior boxes, floor to ceiling; furniture not cut out):\n");
        for (i, r) in self.rooms.iter().enumerate() {
            for (k, b) in r.boxes.iter().enumerate() {
                let head = if k == 0 {
                    format!("R{i} {} (floor {})", r.name, r.floor)
                } else {
                    "+".to_string()
                };
                s.push_str(&format!("#     {head:<28} {}\n", region_text(b)));
            }
        }
        s.push_str("#   doors (rooms joined: opening through the wall or slab):\n");
        for (i, d) in self.doors.iter().enumerate() {
            let what = if d.vertical { "hatch" } else { "door" };
            s.push_str(&format!(
                "#     D{i:<3} R{}-R{} {what:<5} {}\n",
                d.rooms.0,
                d.rooms.1,
                region_text(&d.region)
            ));
        }
        let o = &self.object;
        s.push_str(&format!(
            "#   object '{}': start {} in R{}, goal {} in R{}\n",
            o.name,
            point_text(&o.start),
            o.start_room,
            point_text(&o.goal),
            o.goal_room
        ));
        s
    }
}

/// Generates the scene of `config`.
pub fn generate(config: &GeneratorConfig) -> GeneratedScene {
    let floors = config.floors.max(1) as usize;
    let mut rng = SeededRng::new(config.seed);
    let mut building = match config.kind {
        GeneratedKind::Rooms => rooms_building(&mut rng, floors, false),
        GeneratedKind::Office => rooms_building(&mut rng, floors, true),
        GeneratedKind::Floor | GeneratedKind::OfficeFloor => floor_building(&mut rng, floors),
    };
    let is_office = office::is_office(config.kind);
    if is_office {
        for w in building
            .storeys
            .iter_mut()
            .flat_map(|s| s.plan.walls.iter_mut())
        {
            w.panel = office::panel_length(&mut rng);
        }
    }
    let name = config.scene_name();
    // A 60 x 40 x 3 m floor at 1024 cells on its longest side has a 1024 x 1024 x 64
    // identification grid, twice `MAX_IDENTIFICATION_CELLS`: its model could not be built.
    // Its openings are drawn at least 4.5 cells of 512 wide instead.
    let max_cells = match config.kind {
        GeneratedKind::Rooms | GeneratedKind::Office => 256,
        GeneratedKind::Floor | GeneratedKind::OfficeFloor => 512,
    };
    let mut place = Placement::new(&building);
    place.max_cells = f64::from(max_cells);
    place.add_moving(&mut rng);
    let object = place.place_object(&mut rng);
    place.object = Some(object);
    place.add_furniture(&mut rng, config.kind, &name);
    let enclosures = if is_office {
        office::add_office(&mut place, &mut rng)
    } else {
        Vec::new()
    };
    let mut truth = ground_truth(&building, &object);
    office::add_truth(&mut truth, &building, &enclosures);
    let min_cell = choose_min_cell(&building, &truth, max_cells);
    let toml = write_toml(config, &name, &building, &place, &truth, min_cell);
    let mut meshes = place.meshes;
    meshes.sort();
    GeneratedScene {
        name,
        toml,
        meshes,
        truth,
    }
}

// ---------------------------------------------------------------------------------------------
// Small helpers.

/// Rounds to the millimetre.
fn mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// Rounds to an even number of millimetres (a thickness whose half is whole millimetres, so
/// that faces are whole millimetres and box centres half millimetres: four decimals).
fn even_mm(v: f64) -> f64 {
    2.0 * mm(v / 2.0)
}

fn chance(rng: &mut SeededRng, p: f64) -> bool {
    rng.next_f64() < p
}

fn shuffle<T>(rng: &mut SeededRng, v: &mut [T]) {
    for i in (1..v.len()).rev() {
        let j = rng.index(i + 1);
        v.swap(i, j);
    }
}

fn num(v: f64) -> String {
    format!("{:.4}", v + 0.0)
}

fn point_text(p: &[f64; 3]) -> String {
    format!("[{}, {}, {}]", num(p[0]), num(p[1]), num(p[2]))
}

fn region_text(r: &Region) -> String {
    format!("{}..{}", point_text(&r.min), point_text(&r.max))
}

/// Disjoint-set forest over `0..n`.
struct Sets(Vec<usize>);

impl Sets {
    fn new(n: usize) -> Self {
        Sets((0..n).collect())
    }

    fn find(&mut self, mut a: usize) -> usize {
        while self.0[a] != a {
            self.0[a] = self.0[self.0[a]];
            a = self.0[a];
        }
        a
    }

    /// Joins the sets of `a` and `b`; false if they were one already.
    fn union(&mut self, a: usize, b: usize) -> bool {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return false;
        }
        self.0[ra.max(rb)] = ra.min(rb);
        true
    }

    fn count(&mut self) -> usize {
        (0..self.0.len()).filter(|&i| self.find(i) == i).count()
    }
}

/// An axis-aligned rectangle of the floor plan (x, y).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Rect {
    min: [f64; 2],
    max: [f64; 2],
}

impl Rect {
    fn size(&self, a: usize) -> f64 {
        self.max[a] - self.min[a]
    }

    fn area(&self) -> f64 {
        self.size(0) * self.size(1)
    }

    fn grow(&self, m: f64) -> Rect {
        Rect {
            min: [self.min[0] - m, self.min[1] - m],
            max: [self.max[0] + m, self.max[1] + m],
        }
    }

    fn around(c: [f64; 2], half: [f64; 2]) -> Rect {
        Rect {
            min: [c[0] - half[0], c[1] - half[1]],
            max: [c[0] + half[0], c[1] + half[1]],
        }
    }

    fn is_valid(&self) -> bool {
        self.size(0) > 1e-9 && self.size(1) > 1e-9
    }

    fn overlaps(&self, o: &Rect) -> bool {
        (0..2).all(|a| self.min[a] < o.max[a] - 1e-9 && o.min[a] < self.max[a] - 1e-9)
    }

    fn intersection(&self, o: &Rect) -> Option<Rect> {
        let r = Rect {
            min: [self.min[0].max(o.min[0]), self.min[1].max(o.min[1])],
            max: [self.max[0].min(o.max[0]), self.max[1].min(o.max[1])],
        };
        r.is_valid().then_some(r)
    }

    fn region(&self, z0: f64, z1: f64) -> Region {
        Region {
            min: [self.min[0], self.min[1], z0],
            max: [self.max[0], self.max[1], z1],
        }
    }
}

/// The check that keeps faces off every octree cell boundary.
#[derive(Clone, Copy, Debug)]
struct Grid {
    extent: [f64; 3],
}

impl Grid {
    /// True if coordinate `v` on `axis` keeps off the 1024-per-axis grid.
    fn off(&self, axis: usize, v: f64) -> bool {
        let g = self.extent[axis] / GRID_CHECK_CELLS;
        let tol = (g / 8.0).min(0.001);
        let r = v / g;
        (r - r.round()).abs() * g >= tol
    }

    fn off_all(&self, faces: &[(usize, f64)]) -> bool {
        faces.iter().all(|&(a, v)| self.off(a, v))
    }

    /// A millimetre value near `target` (± `jitter`) whose faces `v ± half` are off the grid.
    fn centre(&self, rng: &mut SeededRng, axis: usize, (lo, hi): (f64, f64), half: f64) -> f64 {
        let mut v = mm(0.5 * (lo + hi));
        for _ in 0..ATTEMPTS {
            v = mm(rng.range(lo, hi));
            if self.off(axis, v - half) && self.off(axis, v + half) {
                break;
            }
        }
        v
    }
}

// ---------------------------------------------------------------------------------------------
// Floor plans.

/// An opening in a wall: a door (`top` = its height above the floor) or a full-height gap.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Opening {
    lo: f64,
    hi: f64,
    top: Option<f64>,
}

/// A straight wall: `axis` is its normal (0: the wall runs along y), centred on `c`.
#[derive(Clone, Debug, PartialEq)]
struct Wall {
    axis: usize,
    c: f64,
    t: f64,
    lo: f64,
    hi: f64,
    openings: Vec<Opening>,
    /// Longest box the wall is cut into (panels); infinite for one box per piece.
    panel: f64,
}

impl Wall {
    /// Its footprint between `lo` and `hi` along it.
    fn footprint(&self, lo: f64, hi: f64) -> Rect {
        let (a, o) = (self.axis, 1 - self.axis);
        let mut r = Rect {
            min: [0.0; 2],
            max: [0.0; 2],
        };
        r.min[a] = self.c - self.t / 2.0;
        r.max[a] = self.c + self.t / 2.0;
        r.min[o] = lo;
        r.max[o] = hi;
        r
    }
}

/// Draws a wall of normal `axis` centred in `range`, thickness in `t`, spanning `along`.
fn draw_wall(
    rng: &mut SeededRng,
    grid: &Grid,
    axis: usize,
    range: (f64, f64),
    along: (f64, f64),
    t: (f64, f64),
) -> Wall {
    let t = even_mm(rng.range(t.0, t.1));
    let c = grid.centre(rng, axis, range, t / 2.0);
    Wall {
        axis,
        c,
        t,
        lo: along.0,
        hi: along.1,
        openings: Vec::new(),
        panel: f64::INFINITY,
    }
}

/// A cell of a layout: its rectangle between wall centre lines, and the wall on each side
/// (-x, +x, -y, +y; `None` on the workspace boundary).
#[derive(Clone, Debug)]
struct Leaf {
    rect: Rect,
    sides: [Option<usize>; 4],
    corridor: bool,
}

/// The free interior of a leaf: its rectangle less half of each bounding wall.
fn interior(leaf: &Leaf, walls: &[Wall]) -> Rect {
    let mut r = leaf.rect;
    for a in 0..2 {
        if let Some(w) = leaf.sides[2 * a] {
            r.min[a] += walls[w].t / 2.0;
        }
        if let Some(w) = leaf.sides[2 * a + 1] {
            r.max[a] -= walls[w].t / 2.0;
        }
    }
    r
}

/// Two leaves on either side of one wall, and the stretch of it both interiors face.
#[derive(Clone, Copy, Debug)]
struct Adjacency {
    leaves: (usize, usize),
    wall: usize,
    span: (f64, f64),
}

fn adjacencies(leaves: &[Leaf], walls: &[Wall]) -> Vec<Adjacency> {
    let mut out = Vec::new();
    for a in 0..leaves.len() {
        for b in a + 1..leaves.len() {
            for axis in 0..2 {
                for (x, y) in [(a, b), (b, a)] {
                    let (lx, ly) = (&leaves[x], &leaves[y]);
                    let Some(w) = lx.sides[2 * axis + 1] else {
                        continue;
                    };
                    if ly.sides[2 * axis] != Some(w) || lx.rect.max[axis] != ly.rect.min[axis] {
                        continue;
                    }
                    let o = 1 - axis;
                    let (ix, iy) = (interior(lx, walls), interior(ly, walls));
                    let span = (ix.min[o].max(iy.min[o]), ix.max[o].min(iy.max[o]));
                    if span.1 - span.0 >= MIN_SPAN {
                        out.push(Adjacency {
                            leaves: (a, b),
                            wall: w,
                            span,
                        });
                    }
                }
            }
        }
    }
    out
}

/// A room of a floor plan: its interior rectangles, and the wall gaps joining them.
#[derive(Clone, Debug, Default, PartialEq)]
struct PlanRoom {
    rects: Vec<Rect>,
    gaps: Vec<Rect>,
    corridor: bool,
}

/// A door of a floor plan (`height` above the storey's floor).
#[derive(Clone, Copy, Debug, PartialEq)]
struct PlanDoor {
    rooms: (usize, usize),
    wall: usize,
    lo: f64,
    hi: f64,
    height: f64,
}

/// A freestanding partition at an angle.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Partition {
    center: [f64; 2],
    half: [f64; 2],
    height: f64,
    yaw_deg: f64,
}

impl Partition {
    /// Its bounds at any angle (the square around its circumscribed circle): no sine or
    /// cosine, whose last bit may differ between platforms, takes part in a decision.
    fn bounds(&self) -> Rect {
        let r = (self.half[0] * self.half[0] + self.half[1] * self.half[1]).sqrt();
        Rect::around(self.center, [r, r])
    }
}

/// One storey's layout.
#[derive(Clone, Debug, Default, PartialEq)]
struct Plan {
    rooms: Vec<PlanRoom>,
    walls: Vec<Wall>,
    doors: Vec<PlanDoor>,
    partitions: Vec<Partition>,
}

/// A storey: its floor height, its clear height and its plan.
#[derive(Clone, Debug)]
struct Storey {
    z0: f64,
    height: f64,
    plan: Plan,
}

/// A slab above storey `below`, and its hatch joining a room below to a room above.
#[derive(Clone, Copy, Debug)]
struct Slab {
    below: usize,
    z0: f64,
    t: f64,
    hatch: Option<(Rect, usize, usize)>,
}

/// The whole building.
#[derive(Clone, Debug)]
struct Building {
    size: [f64; 3],
    grid: Grid,
    storeys: Vec<Storey>,
    slabs: Vec<Slab>,
}

impl Building {
    fn room_offset(&self, storey: usize) -> usize {
        self.storeys[..storey]
            .iter()
            .map(|s| s.plan.rooms.len())
            .sum()
    }

    fn room(&self, (f, r): (usize, usize)) -> &PlanRoom {
        &self.storeys[f].plan.rooms[r]
    }
}

/// Storey heights and slab thicknesses with every slab face off the grid.
fn storey_heights(
    rng: &mut SeededRng,
    floors: usize,
    size: [f64; 2],
    height: (f64, f64),
) -> (Vec<(f64, f64)>, Vec<f64>, f64) {
    let mut out = (Vec::new(), Vec::new(), 0.0);
    for _ in 0..ATTEMPTS {
        let hs: Vec<f64> = (0..floors)
            .map(|_| mm(rng.range(height.0, height.1)))
            .collect();
        let ts: Vec<f64> = (1..floors).map(|_| mm(rng.range(0.15, 0.3))).collect();
        let total = hs.iter().sum::<f64>() + ts.iter().sum::<f64>();
        let grid = Grid {
            extent: [size[0], size[1], total],
        };
        let mut z = 0.0;
        let mut storeys = Vec::new();
        let mut ok = true;
        for (f, h) in hs.iter().enumerate() {
            storeys.push((z, *h));
            z += h;
            if let Some(t) = ts.get(f) {
                ok &= grid.off(2, z) && grid.off(2, z + t);
                z += t;
            }
        }
        out = (storeys, ts, total);
        if ok {
            break;
        }
    }
    out
}

/// A `Rooms` building: storeys of grid or split layouts, joined by hatches.
fn rooms_building(rng: &mut SeededRng, floors: usize, open_plan: bool) -> Building {
    let size2 = [mm(rng.range(4.0, 20.0)), mm(rng.range(4.0, 20.0))];
    let (levels, slabs_t, total) = storey_heights(rng, floors, size2, (2.5, 3.5));
    let grid = Grid {
        extent: [size2[0], size2[1], total],
    };
    let storeys: Vec<Storey> = levels
        .iter()
        .map(|&(z0, height)| Storey {
            z0,
            height,
            plan: storey_plan(rng, &grid, size2, z0, open_plan),
        })
        .collect();
    let mut b = Building {
        size: [size2[0], size2[1], total],
        grid,
        storeys,
        slabs: Vec::new(),
    };
    join_storeys(rng, &mut b, &slabs_t, &mut |rng, grid, z0| {
        storey_plan(rng, grid, size2, z0, open_plan)
    });
    b
}

/// Adds the slabs between storeys, each with a hatch; redraws the upper storey's plan (and in
/// the end copies the lower one) when no room above overlaps a room below enough.
fn join_storeys(
    rng: &mut SeededRng,
    b: &mut Building,
    slabs_t: &[f64],
    redraw: &mut dyn FnMut(&mut SeededRng, &Grid, f64) -> Plan,
) {
    for (f, &t) in slabs_t.iter().enumerate() {
        let z0 = b.storeys[f].z0 + b.storeys[f].height;
        let mut hatch = None;
        for attempt in 0..=20 {
            hatch = choose_hatch(rng, &b.grid, &b.storeys[f].plan, &b.storeys[f + 1].plan);
            if hatch.is_some() {
                break;
            }
            let upper_z0 = b.storeys[f + 1].z0;
            b.storeys[f + 1].plan = if attempt < 20 {
                redraw(rng, &b.grid, upper_z0)
            } else {
                b.storeys[f].plan.clone()
            };
        }
        if hatch.is_none() {
            hatch = choose_hatch(rng, &b.grid, &b.storeys[f].plan, &b.storeys[f + 1].plan);
        }
        b.slabs.push(Slab {
            below: f,
            z0,
            t,
            hatch,
        });
    }
}

/// A hatch inside a room of `lower` and a room of `upper`, 0.15 m from their walls.
fn choose_hatch(
    rng: &mut SeededRng,
    grid: &Grid,
    lower: &Plan,
    upper: &Plan,
) -> Option<(Rect, usize, usize)> {
    let mut cands = Vec::new();
    for (ra, a) in lower.rooms.iter().enumerate() {
        for (rb, b) in upper.rooms.iter().enumerate() {
            for x in &a.rects {
                for y in &b.rects {
                    if let Some(o) = x.intersection(y).map(|o| o.grow(-0.15))
                        && o.size(0) >= HATCH_MIN
                        && o.size(1) >= HATCH_MIN
                    {
                        cands.push((o, ra, rb));
                    }
                }
            }
        }
    }
    if cands.is_empty() {
        return None;
    }
    let (o, ra, rb) = cands[rng.index(cands.len())];
    let mut best = None;
    for _ in 0..ATTEMPTS {
        let s = [0, 1].map(|a| mm(rng.range(HATCH_MIN, o.size(a).min(1.8))));
        let lo = [0, 1].map(|a| mm(rng.range(o.min[a], o.max[a] - s[a])));
        let r = Rect {
            min: lo,
            max: [lo[0] + s[0], lo[1] + s[1]],
        };
        if (0..2).any(|a| r.min[a] < o.min[a] || r.max[a] > o.max[a]) {
            continue;
        }
        best = Some((r, ra, rb));
        if grid.off_all(&[(0, r.min[0]), (0, r.max[0]), (1, r.min[1]), (1, r.max[1])]) {
            break;
        }
    }
    best
}

/// A storey plan of a `Rooms` building: a random layout whose rooms all connect; a grid
/// layout (always connected) after repeated failures.
/// `open_plan` (the `Office` kinds) merges more neighbouring leaves: L-shaped and open-plan
/// rooms of up to four leaves.
fn storey_plan(rng: &mut SeededRng, grid: &Grid, size: [f64; 2], z0: f64, open_plan: bool) -> Plan {
    for _ in 0..16 {
        let (walls, leaves) = if chance(rng, 0.4) {
            grid_layout(rng, grid, size)
        } else {
            split_layout(rng, grid, size)
        };
        if let Some(plan) = plan_from_leaves(rng, grid, walls, &leaves, z0, open_plan) {
            return plan;
        }
    }
    let (walls, leaves) = grid_layout(rng, grid, size);
    plan_from_leaves(rng, grid, walls, &leaves, z0, open_plan).unwrap_or_default()
}

/// A grid of 2×2 up to 4×3 cells (4 along the longer side), walls at jittered offsets.
fn grid_layout(rng: &mut SeededRng, grid: &Grid, size: [f64; 2]) -> (Vec<Wall>, Vec<Leaf>) {
    let long = usize::from(size[1] > size[0]);
    let mut walls = Vec::new();
    let mut lines: [Vec<(f64, Option<usize>)>; 2] = [Vec::new(), Vec::new()];
    for a in 0..2 {
        let cap = if a == long { 4 } else { 3 };
        let fit = ((size[a] - 0.1) / MIN_ROOM).floor() as usize;
        let n = 2 + rng.index(cap.min(fit).max(2) - 1);
        let weights: Vec<f64> = (0..n).map(|_| rng.range(0.2, 1.0)).collect();
        let sum: f64 = weights.iter().sum();
        let extra = (size[a] - n as f64 * MIN_ROOM).max(0.0);
        lines[a].push((0.0, None));
        let mut pos = 0.0;
        for w in &weights[..n - 1] {
            pos += MIN_ROOM + extra * w / sum;
            let wall = draw_wall(
                rng,
                grid,
                a,
                (pos - 0.04, pos + 0.04),
                (0.0, size[1 - a]),
                (0.1, 0.3),
            );
            lines[a].push((wall.c, Some(walls.len())));
            walls.push(wall);
        }
        lines[a].push((size[a], None));
    }
    let mut leaves = Vec::new();
    for j in 0..lines[1].len() - 1 {
        for i in 0..lines[0].len() - 1 {
            let (x0, x1) = (lines[0][i], lines[0][i + 1]);
            let (y0, y1) = (lines[1][j], lines[1][j + 1]);
            leaves.push(Leaf {
                rect: Rect {
                    min: [x0.0, y0.0],
                    max: [x1.0, y1.0],
                },
                sides: [x0.1, x1.1, y0.1, y1.1],
                corridor: false,
            });
        }
    }
    (walls, leaves)
}

/// Recursive binary splits of the floor, sometimes with a corridor between the two halves.
fn split_layout(rng: &mut SeededRng, grid: &Grid, size: [f64; 2]) -> (Vec<Wall>, Vec<Leaf>) {
    let mut s = Splitter {
        rng,
        grid: *grid,
        walls: Vec::new(),
        leaves: Vec::new(),
    };
    let root = Rect {
        min: [0.0, 0.0],
        max: size,
    };
    s.split(root, [None; 4], 0);
    (s.walls, s.leaves)
}

struct Splitter<'a> {
    rng: &'a mut SeededRng,
    grid: Grid,
    walls: Vec<Wall>,
    leaves: Vec<Leaf>,
}

impl Splitter<'_> {
    fn split(&mut self, rect: Rect, sides: [Option<usize>; 4], depth: u32) {
        let Some(axis) = self.split_axis(&rect, depth) else {
            self.leaves.push(Leaf {
                rect,
                sides,
                corridor: false,
            });
            return;
        };
        let len = rect.size(axis);
        let along = (rect.min[1 - axis], rect.max[1 - axis]);
        let cw = mm(self.rng.range(1.4, 2.0));
        if depth <= 1 && len >= 2.0 * MIN_ROOM + cw + 0.2 && chance(self.rng, 0.3) {
            let range = (rect.min[axis] + MIN_ROOM, rect.max[axis] - MIN_ROOM - cw);
            let w1 = self.wall(axis, range, along);
            let c1 = self.walls[w1].c;
            let w2 = self.wall(axis, (c1 + cw - 0.05, c1 + cw + 0.05), along);
            let c2 = self.walls[w2].c;
            let (a, mid, b) = cut3(&rect, axis, c1, c2);
            let mut sa = sides;
            sa[2 * axis + 1] = Some(w1);
            let mut sm = sides;
            sm[2 * axis] = Some(w1);
            sm[2 * axis + 1] = Some(w2);
            let mut sb = sides;
            sb[2 * axis] = Some(w2);
            self.split(a, sa, depth + 1);
            self.leaves.push(Leaf {
                rect: mid,
                sides: sm,
                corridor: true,
            });
            self.split(b, sb, depth + 1);
        } else {
            let margin = MIN_ROOM.max(0.3 * len);
            let w = self.wall(
                axis,
                (rect.min[axis] + margin, rect.max[axis] - margin),
                along,
            );
            let c = self.walls[w].c;
            let (a, _, b) = cut3(&rect, axis, c, c);
            let mut sa = sides;
            sa[2 * axis + 1] = Some(w);
            let mut sb = sides;
            sb[2 * axis] = Some(w);
            self.split(a, sa, depth + 1);
            self.split(b, sb, depth + 1);
        }
    }

    /// The axis to split along (the normal of the new wall), or `None` for a leaf.
    fn split_axis(&mut self, rect: &Rect, depth: u32) -> Option<usize> {
        let can: Vec<usize> = (0..2).filter(|&a| rect.size(a) >= 2.0 * MIN_ROOM).collect();
        if can.is_empty() {
            return None;
        }
        if depth > 0 && (depth >= 4 || rect.area() < self.rng.range(6.0, 30.0)) {
            return None;
        }
        if can.len() == 1 {
            return Some(can[0]);
        }
        let (w, d) = (rect.size(0), rect.size(1));
        Some(if w > 1.3 * d {
            0
        } else if d > 1.3 * w {
            1
        } else {
            self.rng.index(2)
        })
    }

    fn wall(&mut self, axis: usize, range: (f64, f64), along: (f64, f64)) -> usize {
        let w = draw_wall(self.rng, &self.grid, axis, range, along, (0.1, 0.3));
        self.walls.push(w);
        self.walls.len() - 1
    }
}

/// Cuts `rect` across `axis` at `c1` and `c2` (`c1 <= c2`) into three parts.
fn cut3(rect: &Rect, axis: usize, c1: f64, c2: f64) -> (Rect, Rect, Rect) {
    let mut a = *rect;
    a.max[axis] = c1;
    let mut m = *rect;
    m.min[axis] = c1;
    m.max[axis] = c2;
    let mut b = *rect;
    b.min[axis] = c2;
    (a, m, b)
}

/// Rooms from leaves (some pairs merged through a wide opening), then doors along a random
/// spanning tree of the room graph plus up to two extra doors. `None` if the rooms do not
/// all connect or a door cannot be placed.
fn plan_from_leaves(
    rng: &mut SeededRng,
    grid: &Grid,
    mut walls: Vec<Wall>,
    leaves: &[Leaf],
    z0: f64,
    open_plan: bool,
) -> Option<Plan> {
    let adj = adjacencies(leaves, &walls);
    let (room_of, rooms) = merge_leaves(rng, grid, &mut walls, leaves, &adj, open_plan);
    let mut plan = Plan {
        rooms,
        walls,
        doors: Vec::new(),
        partitions: Vec::new(),
    };
    let mut pairs: BTreeMap<(usize, usize), Vec<usize>> = BTreeMap::new();
    for (i, a) in adj.iter().enumerate() {
        let (ra, rb) = (room_of[a.leaves.0], room_of[a.leaves.1]);
        if ra != rb {
            pairs.entry((ra.min(rb), ra.max(rb))).or_default().push(i);
        }
    }
    let mut keys: Vec<(usize, usize)> = pairs.keys().copied().collect();
    shuffle(rng, &mut keys);
    let mut sets = Sets::new(plan.rooms.len());
    let (tree, rest): (Vec<_>, Vec<_>) = keys.iter().partition(|k| sets.union(k.0, k.1));
    if sets.count() > 1 {
        return None;
    }
    let extra = [0, 0, 1, 1, 2][rng.index(5)].min(rest.len());
    for &&pair in tree.iter().chain(&rest[..extra]) {
        let cands = &pairs[&pair];
        let a = adj[cands[rng.index(cands.len())]];
        let width = (mm(rng.range(DOOR_WIDTH.0, DOOR_WIDTH.1)), DOOR_HEIGHT);
        let door = place_door(rng, grid, &plan.walls[a.wall], a.span, z0, width)?;
        plan.walls[a.wall].openings.push(Opening {
            lo: door.0,
            hi: door.1,
            top: Some(door.2),
        });
        plan.doors.push(PlanDoor {
            rooms: pair,
            wall: a.wall,
            lo: door.0,
            hi: door.1,
            height: door.2,
        });
    }
    Some(plan)
}

/// Merges up to two pairs of neighbouring leaves into one room each through a wide opening
/// (a partial wall remains); returns each leaf's room and the rooms.
fn merge_leaves(
    rng: &mut SeededRng,
    grid: &Grid,
    walls: &mut [Wall],
    leaves: &[Leaf],
    adj: &[Adjacency],
    open_plan: bool,
) -> (Vec<usize>, Vec<PlanRoom>) {
    let mut sets = Sets::new(leaves.len());
    let mut gaps: Vec<(usize, Rect)> = Vec::new();
    let wanted = if open_plan {
        1 + rng.index(3)
    } else if chance(rng, 0.4) {
        1 + usize::from(chance(rng, 0.3))
    } else {
        0
    };
    let mut cands: Vec<&Adjacency> = adj
        .iter()
        .filter(|a| {
            a.span.1 - a.span.0 >= 2.2
                && !leaves[a.leaves.0].corridor
                && !leaves[a.leaves.1].corridor
        })
        .collect();
    shuffle(rng, &mut cands);
    for a in cands {
        if gaps.len() >= wanted || sets.count() <= 2 {
            break;
        }
        if sets.find(a.leaves.0) == sets.find(a.leaves.1) {
            continue;
        }
        let along = 1 - walls[a.wall].axis;
        if let Some(op) = wide_opening(rng, grid, along, a.span) {
            walls[a.wall].openings.push(op);
            gaps.push((a.leaves.0, walls[a.wall].footprint(op.lo, op.hi)));
            sets.union(a.leaves.0, a.leaves.1);
        }
    }
    let mut room_of = vec![usize::MAX; leaves.len()];
    let mut rooms: Vec<PlanRoom> = Vec::new();
    let mut root_room: BTreeMap<usize, usize> = BTreeMap::new();
    for (i, leaf) in leaves.iter().enumerate() {
        let root = sets.find(i);
        let r = *root_room.entry(root).or_insert_with(|| {
            rooms.push(PlanRoom {
                corridor: leaf.corridor,
                ..PlanRoom::default()
            });
            rooms.len() - 1
        });
        room_of[i] = r;
        rooms[r].rects.push(interior(leaf, walls));
    }
    for (leaf, gap) in gaps {
        rooms[room_of[leaf]].gaps.push(gap);
    }
    (room_of, rooms)
}

/// A full-height opening over most of `span`, leaving a stub of wall at one or both ends.
fn wide_opening(
    rng: &mut SeededRng,
    grid: &Grid,
    along: usize,
    span: (f64, f64),
) -> Option<Opening> {
    for _ in 0..ATTEMPTS {
        let s0 = if chance(rng, 0.5) {
            mm(rng.range(0.3, 0.8))
        } else {
            0.0
        };
        let s1 = if s0 == 0.0 || chance(rng, 0.3) {
            mm(rng.range(0.3, 0.8))
        } else {
            0.0
        };
        let (lo, hi) = (span.0 + s0, span.1 - s1);
        if hi - lo < 1.5 {
            continue;
        }
        if (s0 == 0.0 || grid.off(along, lo)) && (s1 == 0.0 || grid.off(along, hi)) {
            return Some(Opening { lo, hi, top: None });
        }
    }
    None
}

/// A door in `wall` within `span`: `(lo, hi, height)`. `width.0` is the width wanted (clamped
/// to the span), `width.1` the range of heights.
fn place_door(
    rng: &mut SeededRng,
    grid: &Grid,
    wall: &Wall,
    span: (f64, f64),
    z0: f64,
    (width, heights): (f64, (f64, f64)),
) -> Option<(f64, f64, f64)> {
    let along = 1 - wall.axis;
    let (s0, s1) = (span.0 + CORNER_GAP, span.1 - CORNER_GAP);
    let width = width.min(((s1 - s0) * 1000.0).floor() / 1000.0);
    if width < DOOR_WIDTH.0 - 1e-9 {
        return None;
    }
    let mut best = None;
    for _ in 0..ATTEMPTS {
        let lo = match rng.index(4) {
            0 => mm(s0 + rng.range(0.0, 0.07)),
            1 => mm(s1 - width - rng.range(0.0, 0.07)),
            _ => mm(rng.range(s0, s1 - width)),
        };
        let hi = lo + width;
        let height = mm(rng.range(heights.0, heights.1));
        if lo < s0 - 1e-9 || hi > s1 + 1e-9 {
            continue;
        }
        best = Some((lo, hi, height));
        if grid.off_all(&[(along, lo), (along, hi), (2, z0 + height)]) {
            break;
        }
    }
    best
}

// ---------------------------------------------------------------------------------------------
// The large building floor.

/// A `Floor` building: 60 × 40 m storeys, 3 m high.
fn floor_building(rng: &mut SeededRng, floors: usize) -> Building {
    let size2 = [60.0, 40.0];
    let (levels, slabs_t, total) = storey_heights(rng, floors, size2, (3.0, 3.0));
    let grid = Grid {
        extent: [size2[0], size2[1], total],
    };
    let storeys: Vec<Storey> = levels
        .iter()
        .map(|&(z0, height)| Storey {
            z0,
            height,
            plan: floor_plan(rng, &grid, size2, z0),
        })
        .collect();
    let mut b = Building {
        size: [size2[0], size2[1], total],
        grid,
        storeys,
        slabs: Vec::new(),
    };
    join_storeys(rng, &mut b, &slabs_t, &mut |rng, grid, z0| {
        floor_plan(rng, grid, size2, z0)
    });
    b
}

/// A stretch between corridors (or a corridor and the boundary) along one axis; the flags
/// say which ends face a corridor.
#[derive(Clone, Copy, Debug)]
struct Interval {
    lo: f64,
    hi: f64,
    lo_corridor: bool,
    hi_corridor: bool,
}

/// `n` corridors across `axis`: their two edges (the centre lines of the walls along them).
fn corridor_bands(
    rng: &mut SeededRng,
    grid: &Grid,
    axis: usize,
    extent: f64,
    n: usize,
    tc: f64,
) -> Vec<(f64, f64)> {
    (1..=n)
        .map(|k| {
            let centre = extent * k as f64 / (n + 1) as f64 + rng.range(-1.0, 1.0);
            let cw = rng.range(1.8, 2.4);
            let lo = grid.centre(
                rng,
                axis,
                (centre - cw / 2.0 - 0.02, centre - cw / 2.0),
                tc / 2.0,
            );
            let hi = grid.centre(rng, axis, (lo + cw, lo + cw + 0.02), tc / 2.0);
            (lo, hi)
        })
        .collect()
}

fn intervals(extent: f64, bands: &[(f64, f64)]) -> Vec<Interval> {
    let mut out = Vec::new();
    let mut lo = (0.0, false);
    for &(a, b) in bands {
        out.push(Interval {
            lo: lo.0,
            hi: a,
            lo_corridor: lo.1,
            hi_corridor: true,
        });
        lo = (b, true);
    }
    out.push(Interval {
        lo: lo.0,
        hi: extent,
        lo_corridor: lo.1,
        hi_corridor: false,
    });
    out
}

/// The corridor network's free boxes: the full-length corridors along x, and the pieces of
/// the corridors along y between them.
fn corridor_rects(size: [f64; 2], hs: &[(f64, f64)], vs: &[(f64, f64)], tc: f64) -> Vec<Rect> {
    let h = tc / 2.0;
    let mut out: Vec<Rect> = hs
        .iter()
        .map(|&(lo, hi)| Rect {
            min: [0.0, lo + h],
            max: [size[0], hi - h],
        })
        .collect();
    for &(vlo, vhi) in vs {
        let mut y0 = 0.0;
        for &(lo, hi) in hs.iter().chain(std::iter::once(&(size[1] + h, 0.0))) {
            out.push(Rect {
                min: [vlo + h, y0],
                max: [vhi - h, (lo + h).min(size[1])],
            });
            y0 = hi - h;
        }
    }
    out
}

/// One storey of the large floor.
fn floor_plan(rng: &mut SeededRng, grid: &Grid, size: [f64; 2], z0: f64) -> Plan {
    let tc = even_mm(rng.range(0.15, 0.25));
    let hs = corridor_bands(rng, grid, 1, size[1], 3, tc);
    let vs = corridor_bands(rng, grid, 0, size[0], 3, tc);
    let mut plan = Plan::default();
    plan.rooms.push(PlanRoom {
        rects: corridor_rects(size, &hs, &vs, tc),
        gaps: Vec::new(),
        corridor: true,
    });
    let mut leaves = Vec::new();
    let mut corridor_walls = BTreeSet::new();
    for y in intervals(size[1], &hs) {
        for x in intervals(size[0], &vs) {
            block(
                rng,
                grid,
                &mut plan.walls,
                &mut leaves,
                &mut corridor_walls,
                (x, y),
                tc,
            );
        }
    }
    for leaf in &leaves {
        plan.rooms.push(PlanRoom {
            rects: vec![interior(leaf, &plan.walls)],
            gaps: Vec::new(),
            corridor: false,
        });
    }
    floor_doors(rng, grid, &mut plan, &leaves, &corridor_walls, z0);
    floor_partitions(rng, &mut plan);
    for w in &mut plan.walls {
        w.panel = mm(rng.range(0.3, 0.6));
    }
    plan
}

/// A block of rooms between corridors: walls on its corridor sides, one or two rows of
/// rooms 3–4.5 m wide.
fn block(
    rng: &mut SeededRng,
    grid: &Grid,
    walls: &mut Vec<Wall>,
    leaves: &mut Vec<Leaf>,
    corridor_walls: &mut BTreeSet<usize>,
    (x, y): (Interval, Interval),
    tc: f64,
) {
    let ext = |on: bool| if on { tc / 2.0 } else { 0.0 };
    let mut side = [None; 4];
    let mut push = |walls: &mut Vec<Wall>, axis: usize, c: f64, along: (f64, f64)| {
        walls.push(Wall {
            axis,
            c,
            t: tc,
            lo: along.0,
            hi: along.1,
            openings: Vec::new(),
            panel: f64::INFINITY,
        });
        corridor_walls.insert(walls.len() - 1);
        Some(walls.len() - 1)
    };
    let ys = (y.lo - ext(y.lo_corridor), y.hi + ext(y.hi_corridor));
    let xs = (x.lo - ext(x.lo_corridor), x.hi + ext(x.hi_corridor));
    if x.lo_corridor {
        side[0] = push(walls, 0, x.lo, ys);
    }
    if x.hi_corridor {
        side[1] = push(walls, 0, x.hi, ys);
    }
    if y.lo_corridor {
        side[2] = push(walls, 1, y.lo, xs);
    }
    if y.hi_corridor {
        side[3] = push(walls, 1, y.hi, xs);
    }
    let rows = if y.lo_corridor && y.hi_corridor && y.hi - y.lo > 8.0 {
        let mid = 0.5 * (y.lo + y.hi);
        let d = draw_wall(
            rng,
            grid,
            1,
            (mid - 0.5, mid + 0.5),
            (x.lo, x.hi),
            (0.1, 0.2),
        );
        let (c, id) = (d.c, walls.len());
        walls.push(d);
        vec![(y.lo, c, side[2], Some(id)), (c, y.hi, Some(id), side[3])]
    } else {
        vec![(y.lo, y.hi, side[2], side[3])]
    };
    for (y0, y1, s_lo, s_hi) in rows {
        let mut cuts = vec![(x.lo, side[0])];
        let mut pos = x.lo;
        loop {
            let w = rng.range(3.0, 4.5);
            if x.hi - (pos + w) < 3.0 {
                break;
            }
            let p = draw_wall(
                rng,
                grid,
                0,
                (pos + w - 0.05, pos + w + 0.05),
                (y0, y1),
                (0.1, 0.2),
            );
            pos = p.c;
            cuts.push((pos, Some(walls.len())));
            walls.push(p);
        }
        cuts.push((x.hi, side[1]));
        for c in cuts.windows(2) {
            leaves.push(Leaf {
                rect: Rect {
                    min: [c[0].0, y0],
                    max: [c[1].0, y1],
                },
                sides: [c[0].1, c[1].1, s_lo, s_hi],
                corridor: false,
            });
        }
    }
}

/// Doors of the large floor: every room to a corridor (a second one sometimes), and some
/// rooms to a neighbour. All 0.8 m wide.
fn floor_doors(
    rng: &mut SeededRng,
    grid: &Grid,
    plan: &mut Plan,
    leaves: &[Leaf],
    corridor_walls: &BTreeSet<usize>,
    z0: f64,
) {
    let heights = (2.0, 2.1);
    let mut wanted: Vec<(usize, usize, usize, (f64, f64))> = Vec::new();
    for (i, leaf) in leaves.iter().enumerate() {
        let inner = interior(leaf, &plan.walls);
        let mut sides: Vec<usize> = (0..4)
            .filter(|&s| leaf.sides[s].is_some_and(|w| corridor_walls.contains(&w)))
            .collect();
        shuffle(rng, &mut sides);
        for (k, s) in sides.iter().enumerate() {
            if k > 0 && !chance(rng, 0.25) {
                continue;
            }
            let Some(w) = leaf.sides[*s] else { continue };
            let o = 1 - plan.walls[w].axis;
            wanted.push((0, i + 1, w, (inner.min[o], inner.max[o])));
        }
    }
    for a in adjacencies(leaves, &plan.walls) {
        if chance(rng, 0.12) {
            wanted.push((a.leaves.0 + 1, a.leaves.1 + 1, a.wall, a.span));
        }
    }
    for (ra, rb, w, span) in wanted {
        if let Some((lo, hi, height)) =
            place_door(rng, grid, &plan.walls[w], span, z0, (0.8, heights))
        {
            plan.walls[w].openings.push(Opening {
                lo,
                hi,
                top: Some(height),
            });
            plan.doors.push(PlanDoor {
                rooms: (ra, rb),
                wall: w,
                lo,
                hi,
                height,
            });
        }
    }
}

/// Freestanding partitions at 20–70° in one large room in four.
fn floor_partitions(rng: &mut SeededRng, plan: &mut Plan) {
    for r in 0..plan.rooms.len() {
        let room = &plan.rooms[r];
        if room.corridor {
            continue;
        }
        let inner = room.rects[0];
        let small = inner.size(0).min(inner.size(1));
        if small < 3.6 || !chance(rng, 0.25) {
            continue;
        }
        let len = mm(rng.range(1.2, (0.5 * small).min(2.5)));
        let sign = if chance(rng, 0.5) { 1.0 } else { -1.0 };
        let c = [0, 1].map(|a| mm(0.5 * (inner.min[a] + inner.max[a]) + rng.range(-0.3, 0.3)));
        let p = Partition {
            center: c,
            half: [mm(len / 2.0), 0.06],
            height: mm(rng.range(1.2, 2.0)),
            yaw_deg: sign * mm(rng.range(20.0, 70.0)),
        };
        let b = p.bounds();
        let keep = inner.grow(-0.9);
        if (0..2).all(|a| b.min[a] >= keep.min[a] && b.max[a] <= keep.max[a]) {
            plan.partitions.push(p);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Obstacles, the object, furniture.

/// The shape of an obstacle as written.
#[derive(Clone, Debug, PartialEq)]
enum SolidShape {
    Box,
    Mesh(String),
    /// A horizontal pierced wall (`size`, `thickness`, the `holes` array's TOML).
    Pierced {
        size: [f64; 2],
        thickness: f64,
        holes: String,
    },
}

/// A back-and-forth motion.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Sweep {
    to: [f64; 3],
    period: f64,
    phase: f64,
}

/// An obstacle to write.
#[derive(Clone, Debug, PartialEq)]
struct Solid {
    group: String,
    name: String,
    shape: SolidShape,
    center: [f64; 3],
    half: [f64; 3],
    yaw_deg: f64,
    motion: Option<Sweep>,
}

fn box_solid(group: &str, name: String, fp: &Rect, z0: f64, z1: f64) -> Solid {
    Solid {
        group: group.to_string(),
        name,
        shape: SolidShape::Box,
        center: [
            0.5 * (fp.min[0] + fp.max[0]),
            0.5 * (fp.min[1] + fp.max[1]),
            0.5 * (z0 + z1),
        ],
        half: [0.5 * fp.size(0), 0.5 * fp.size(1), 0.5 * (z1 - z0)],
        yaw_deg: 0.0,
        motion: None,
    }
}

/// Where the manipulated object starts and ends.
#[derive(Clone, Copy, Debug, PartialEq)]
struct ObjectPlacement {
    half: f64,
    start: [f64; 3],
    goal: [f64; 3],
    start_room: (usize, usize),
    goal_room: (usize, usize),
}

/// The obstacles of a building, and what furniture must keep away from.
struct Placement<'a> {
    b: &'a Building,
    solids: Vec<Solid>,
    meshes: Vec<(String, Vec<u8>)>,
    /// Door and hatch footprints, by storey.
    keepouts: Vec<(usize, Rect)>,
    /// Furniture and partition footprints, by storey.
    pieces: Vec<(usize, Rect)>,
    /// Moving obstacle sweeps, by storey.
    sweeps: Vec<(usize, Rect)>,
    object: Option<ObjectPlacement>,
    /// Most octree cells on the longest side (`choose_min_cell`'s limit).
    max_cells: f64,
}

impl<'a> Placement<'a> {
    /// Walls, slabs and partitions of the building.
    fn new(b: &'a Building) -> Self {
        let mut p = Placement {
            b,
            solids: Vec::new(),
            meshes: Vec::new(),
            keepouts: Vec::new(),
            pieces: Vec::new(),
            sweeps: Vec::new(),
            object: None,
            max_cells: 256.0,
        };
        for (f, s) in b.storeys.iter().enumerate() {
            p.storey_walls(f, s);
        }
        for slab in &b.slabs {
            p.slab(slab);
        }
        p
    }

    fn storey_walls(&mut self, f: usize, s: &Storey) {
        let group = format!("floor {f}: walls (a wall with a door: boxes beside and above it)");
        let (z0, z1) = (s.z0, s.z0 + s.height);
        for (w, wall) in s.plan.walls.iter().enumerate() {
            let mut k = 0;
            let mut name = || {
                k += 1;
                format!("f{f}_w{w}_{}", k - 1)
            };
            let mut ops = wall.openings.clone();
            ops.sort_by(|a, b| a.lo.total_cmp(&b.lo));
            let mut at = wall.lo;
            for op in &ops {
                for (lo, hi) in panels(&self.b.grid, 1 - wall.axis, (at, op.lo), wall.panel) {
                    self.solids
                        .push(box_solid(&group, name(), &wall.footprint(lo, hi), z0, z1));
                }
                if let Some(top) = op.top {
                    self.solids.push(box_solid(
                        &group,
                        name(),
                        &wall.footprint(op.lo, op.hi),
                        z0 + top,
                        z1,
                    ));
                }
                at = at.max(op.hi);
            }
            for (lo, hi) in panels(&self.b.grid, 1 - wall.axis, (at, wall.hi), wall.panel) {
                self.solids
                    .push(box_solid(&group, name(), &wall.footprint(lo, hi), z0, z1));
            }
        }
        for d in &s.plan.doors {
            self.keepouts
                .push((f, s.plan.walls[d.wall].footprint(d.lo, d.hi)));
        }
        for (k, p) in s.plan.partitions.iter().enumerate() {
            self.solids.push(Solid {
                group: format!("floor {f}: freestanding partitions at an angle"),
                name: format!("f{f}_partition{k}"),
                shape: SolidShape::Box,
                center: [p.center[0], p.center[1], z0 + p.height / 2.0],
                half: [p.half[0], p.half[1], p.height / 2.0],
                yaw_deg: p.yaw_deg,
                motion: None,
            });
            self.pieces.push((f, p.bounds()));
        }
    }

    fn slab(&mut self, slab: &Slab) {
        let f = slab.below;
        let group = format!("slab between floors {f} and {} (around its hatch)", f + 1);
        let (w, d) = (self.b.size[0], self.b.size[1]);
        let (z0, z1) = (slab.z0, slab.z0 + slab.t);
        let mut parts = Vec::new();
        match slab.hatch {
            None => parts.push(Rect {
                min: [0.0, 0.0],
                max: [w, d],
            }),
            Some((h, _, _)) => {
                parts.push(Rect {
                    min: [0.0, 0.0],
                    max: [h.min[0], d],
                });
                parts.push(Rect {
                    min: [h.max[0], 0.0],
                    max: [w, d],
                });
                parts.push(Rect {
                    min: [h.min[0], 0.0],
                    max: [h.max[0], h.min[1]],
                });
                parts.push(Rect {
                    min: [h.min[0], h.max[1]],
                    max: [h.max[0], d],
                });
                self.keepouts.push((f, h));
                self.keepouts.push((f + 1, h));
            }
        }
        for (k, r) in parts.iter().enumerate() {
            self.solids
                .push(box_solid(&group, format!("slab{f}_{k}"), r, z0, z1));
        }
    }

    fn all_rooms(&self, furnishable: bool) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for (f, s) in self.b.storeys.iter().enumerate() {
            for (r, room) in s.plan.rooms.iter().enumerate() {
                if !(furnishable && room.corridor) {
                    out.push((f, r));
                }
            }
        }
        out
    }

    fn clear(list: &[(usize, Rect)], f: usize, fp: &Rect) -> bool {
        !list.iter().any(|(g, r)| *g == f && r.overlaps(fp))
    }

    /// One seed in two: a box moving back and forth in a room, 0.6 m from its walls and
    /// clear of its doors and hatches.
    fn add_moving(&mut self, rng: &mut SeededRng) {
        if !chance(rng, 0.5) {
            return;
        }
        let rooms = self.all_rooms(true);
        if rooms.is_empty() {
            return;
        }
        for _ in 0..ATTEMPTS {
            let (f, r) = rooms[rng.index(rooms.len())];
            if let Some((solid, sweep)) = self.moving_in(rng, f, r)
                && Self::clear(&self.keepouts, f, &sweep.grow(0.6))
                && Self::clear(&self.pieces, f, &sweep.grow(0.6))
            {
                self.solids.push(solid);
                self.sweeps.push((f, sweep));
                return;
            }
        }
    }

    fn moving_in(&self, rng: &mut SeededRng, f: usize, r: usize) -> Option<(Solid, Rect)> {
        let room = self.b.room((f, r));
        let rect = *room
            .rects
            .iter()
            .max_by(|a, b| a.area().total_cmp(&b.area()))?;
        let half = [
            mm(rng.range(0.15, 0.25)),
            mm(rng.range(0.15, 0.25)),
            mm(rng.range(0.15, 0.3)),
        ];
        // Moving obstacles keep whole-millimetre half extents and centres: four decimals.
        let a = usize::from(rect.size(1) > rect.size(0));
        let o = 1 - a;
        let inner = rect.grow(-0.6);
        let room_a = inner.size(a) - 2.0 * half[a];
        if room_a < 0.4 || inner.size(o) < 2.0 * half[o] {
            return None;
        }
        let travel = mm(rng.range(0.4, room_a.min(0.5 * rect.size(a))));
        let mut c = [0.0; 2];
        c[a] = mm(rng.range(inner.min[a] + half[a], inner.max[a] - half[a] - travel));
        c[o] = mm(rng.range(inner.min[o] + half[o], inner.max[o] - half[o]));
        let z = mm(self.b.storeys[f].z0 + rng.range(0.3, 1.0) + half[2]);
        let mut to = [c[0], c[1], z];
        to[a] += travel;
        let mut sweep = Rect::around(c, [half[0], half[1]]);
        sweep.max[a] += travel;
        let solid = Solid {
            group: "moving obstacle".to_string(),
            name: format!("f{f}_r{r}_cart"),
            shape: SolidShape::Box,
            center: [c[0], c[1], z],
            half,
            yaw_deg: 0.0,
            motion: Some(Sweep {
                to,
                period: mm(rng.range(4.0, 10.0)),
                phase: (rng.next_f64() * 100.0).floor() / 100.0,
            }),
        };
        Some((solid, sweep))
    }

    /// The object's start and goal, in two different rooms (on another floor, one time in
    /// two, when there are several).
    fn place_object(&self, rng: &mut SeededRng) -> ObjectPlacement {
        let half = mm(rng.range(0.1, 0.2));
        let rooms = self.all_rooms(false);
        let start_room = rooms[rng.index(rooms.len())];
        let other_floor = self.b.storeys.len() > 1 && chance(rng, 0.5);
        let mut goals: Vec<(usize, usize)> = rooms
            .iter()
            .copied()
            .filter(|g| *g != start_room && (g.0 != start_room.0) == other_floor)
            .collect();
        if goals.is_empty() {
            goals = rooms.iter().copied().filter(|g| *g != start_room).collect();
        }
        let goal_room = goals[rng.index(goals.len())];
        ObjectPlacement {
            half,
            start: self.point_in_room(rng, start_room, half),
            goal: self.point_in_room(rng, goal_room, half),
            start_room,
            goal_room,
        }
    }

    /// A centre for the object in a room, 0.15 m from its walls, 0.2 m from moving sweeps and
    /// partitions; in a corner as the fallback (sweeps keep 0.6 m from walls).
    fn point_in_room(&self, rng: &mut SeededRng, (f, r): (usize, usize), half: f64) -> [f64; 3] {
        let room = self.b.room((f, r));
        let z0 = self.b.storeys[f].z0;
        for _ in 0..ATTEMPTS {
            let rect = room.rects[rng.index(room.rects.len())];
            let inner = rect.grow(-(half + 0.15));
            if !inner.is_valid() {
                continue;
            }
            let c = [0, 1].map(|a| mm(rng.range(inner.min[a], inner.max[a])));
            let z = mm(z0 + rng.range(half + 0.1, 1.4));
            let fp = Rect::around(c, [half, half]).grow(0.2);
            if Self::clear(&self.sweeps, f, &fp) && Self::clear(&self.pieces, f, &fp) {
                return [c[0], c[1], z];
            }
        }
        let rect = room.rects[0];
        [
            mm(rect.min[0] + half + 0.15),
            mm(rect.min[1] + half + 0.15),
            mm(z0 + half + 0.1),
        ]
    }

    /// Furniture: 0–3 pieces per room (0–1 on the large floor), and one seed in four a mesh.
    fn add_furniture(&mut self, rng: &mut SeededRng, kind: GeneratedKind, name: &str) {
        if let Some(o) = self.object {
            for (room, p) in [(o.start_room, o.start), (o.goal_room, o.goal)] {
                let fp = Rect::around([p[0], p[1]], [o.half, o.half]).grow(0.3);
                self.pieces.push((room.0, fp));
            }
        }
        let rooms = self.all_rooms(true);
        let most = match kind {
            GeneratedKind::Rooms | GeneratedKind::Office => 4,
            GeneratedKind::Floor | GeneratedKind::OfficeFloor => 2,
        };
        for &(f, r) in &rooms {
            for k in 0..rng.index(most) {
                let piece = if chance(rng, 0.4) {
                    Piece::Table
                } else {
                    Piece::Block
                };
                self.try_piece(rng, (f, r), piece, k);
            }
        }
        if !rooms.is_empty() && chance(rng, 0.25) {
            let first = rng.index(rooms.len());
            let file = format!("{name}_mesh0.obj");
            for i in 0..rooms.len() {
                let room = rooms[(first + i) % rooms.len()];
                if self.try_piece(rng, room, Piece::Mesh(file.clone()), 9) {
                    break;
                }
            }
        }
    }

    /// Places one piece in a room, 0.5 m from its walls, 0.6 m from other pieces, as far from
    /// doors and hatches as the piece is large. False if it did not fit.
    fn try_piece(
        &mut self,
        rng: &mut SeededRng,
        (f, r): (usize, usize),
        piece: Piece,
        k: usize,
    ) -> bool {
        let z0 = self.b.storeys[f].z0;
        let room = self.b.room((f, r)).clone();
        for _ in 0..ATTEMPTS {
            let rect = room.rects[rng.index(room.rects.len())];
            let dims = piece.draw(rng);
            let inner = rect.grow(-WALL_GAP);
            if inner.size(0) < 2.0 * dims.half[0] || inner.size(1) < 2.0 * dims.half[1] {
                continue;
            }
            let c = [0, 1]
                .map(|a| mm(rng.range(inner.min[a] + dims.half[a], inner.max[a] - dims.half[a])));
            let fp = Rect::around(c, dims.half);
            let keep = (2.0 * dims.half[0].max(dims.half[1])).max(0.6);
            if !Self::clear(&self.keepouts, f, &fp.grow(keep))
                || !Self::clear(&self.pieces, f, &fp.grow(PIECE_GAP))
                || !Self::clear(&self.sweeps, f, &fp.grow(0.3))
            {
                continue;
            }
            let solids = piece.solids(&dims, c, z0, &format!("f{f}_r{r}_{}{k}", piece.word()));
            if !self.faces_off_grid(&solids) {
                continue;
            }
            if let Piece::Mesh(file) = &piece {
                self.meshes.push((file.clone(), dims.mesh_obj(file)));
            }
            self.solids.extend(solids);
            self.pieces.push((f, fp));
            return true;
        }
        false
    }

    fn faces_off_grid(&self, solids: &[Solid]) -> bool {
        solids.iter().all(|s| {
            (0..3).all(|a| {
                let (lo, hi) = (s.center[a] - s.half[a], s.center[a] + s.half[a]);
                let on_floor = a == 2 && self.b.storeys.iter().any(|st| (st.z0 - lo).abs() < 1e-9);
                (on_floor || self.b.grid.off(a, lo)) && self.b.grid.off(a, hi)
            })
        })
    }
}

/// Cuts `[lo, hi]` along `axis` into pieces no longer than about `panel` (one piece when it
/// is infinite), joints off the grid.
fn panels(grid: &Grid, axis: usize, (lo, hi): (f64, f64), panel: f64) -> Vec<(f64, f64)> {
    if hi - lo <= 1e-9 {
        return Vec::new();
    }
    let n = if panel.is_finite() {
        ((hi - lo) / panel).ceil().max(1.0) as usize
    } else {
        1
    };
    let mut out = Vec::with_capacity(n);
    let mut a = lo;
    for i in 1..=n {
        let mut b = if i == n {
            hi
        } else {
            mm(lo + (hi - lo) * i as f64 / n as f64)
        };
        for _ in 0..8 {
            if i == n || grid.off(axis, b) {
                break;
            }
            b = mm(b + 0.001);
        }
        out.push((a, b));
        a = b;
    }
    out
}

/// A kind of furniture.
#[derive(Clone, Debug, PartialEq)]
enum Piece {
    /// A top on four legs.
    Table,
    /// A solid block (a cabinet).
    Block,
    /// A closed OBJ mesh (a box or a prism), written to this file.
    Mesh(String),
}

/// The drawn dimensions of a piece: footprint half extents and height.
#[derive(Clone, Copy, Debug)]
struct PieceDims {
    half: [f64; 2],
    height: f64,
    /// Table top thickness, table leg half side; mesh: prism instead of box.
    top: f64,
    leg: f64,
    prism: bool,
}

impl Piece {
    fn word(&self) -> &'static str {
        match self {
            Piece::Table => "table",
            Piece::Block => "block",
            Piece::Mesh(_) => "mesh",
        }
    }

    fn draw(&self, rng: &mut SeededRng) -> PieceDims {
        let (hx, hy, h) = match self {
            Piece::Table => (
                rng.range(0.35, 0.7),
                rng.range(0.3, 0.5),
                rng.range(0.7, 0.78),
            ),
            Piece::Block => (
                rng.range(0.2, 0.45),
                rng.range(0.2, 0.45),
                rng.range(0.6, 1.8),
            ),
            Piece::Mesh(_) => (
                rng.range(0.2, 0.4),
                rng.range(0.2, 0.4),
                rng.range(0.5, 1.2),
            ),
        };
        let swap = chance(rng, 0.5);
        let half = (if swap { [hy, hx] } else { [hx, hy] }).map(mm);
        PieceDims {
            half,
            height: mm(h),
            top: mm(rng.range(0.03, 0.04)),
            leg: mm(rng.range(0.02, 0.03)),
            prism: chance(rng, 0.5),
        }
    }

    fn solids(&self, d: &PieceDims, c: [f64; 2], z0: f64, name: &str) -> Vec<Solid> {
        let group = "furniture";
        let fp = Rect::around(c, d.half);
        match self {
            Piece::Block => vec![box_solid(group, name.to_string(), &fp, z0, z0 + d.height)],
            Piece::Table => {
                let top_z = z0 + d.height - d.top;
                let mut out = vec![box_solid(
                    group,
                    format!("{name}_top"),
                    &fp,
                    top_z,
                    z0 + d.height,
                )];
                let inset = 0.05 + d.leg;
                for (i, (sx, sy)) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)]
                    .iter()
                    .enumerate()
                {
                    let lc = [
                        c[0] + sx * (d.half[0] - inset),
                        c[1] + sy * (d.half[1] - inset),
                    ];
                    let leg = Rect::around(lc, [d.leg, d.leg]);
                    out.push(box_solid(group, format!("{name}_leg{i}"), &leg, z0, top_z));
                }
                out
            }
            Piece::Mesh(file) => {
                let mut s = box_solid(group, name.to_string(), &fp, z0, z0 + d.height);
                s.shape = SolidShape::Mesh(file.clone());
                vec![s]
            }
        }
    }
}

impl PieceDims {
    /// A closed, outward-oriented OBJ mesh centred on the origin: a box, or a right prism on a
    /// right triangle filling half of the footprint.
    fn mesh_obj(&self, file: &str) -> Vec<u8> {
        let [hx, hy] = self.half;
        let hz = self.height / 2.0;
        let mut s = format!("# {file}: a closed mesh written by tandem's scene generator\n");
        let (verts, faces): (Vec<[f64; 3]>, Vec<[usize; 3]>) = if self.prism {
            let base = [[-hx, -hy], [hx, -hy], [-hx, hy]];
            let v = base
                .iter()
                .map(|p| [p[0], p[1], -hz])
                .chain(base.iter().map(|p| [p[0], p[1], hz]))
                .collect();
            let f = vec![
                [1, 3, 2],
                [4, 5, 6],
                [1, 2, 5],
                [1, 5, 4],
                [2, 3, 6],
                [2, 6, 5],
                [3, 1, 4],
                [3, 4, 6],
            ];
            (v, f)
        } else {
            let v = (0..8)
                .map(|i| {
                    let x = if matches!(i % 4, 1 | 2) { hx } else { -hx };
                    let y = if i % 4 >= 2 { hy } else { -hy };
                    let z = if i >= 4 { hz } else { -hz };
                    [x, y, z]
                })
                .collect();
            let f = vec![
                [1, 4, 3],
                [1, 3, 2],
                [5, 6, 7],
                [5, 7, 8],
                [1, 2, 6],
                [1, 6, 5],
                [3, 4, 8],
                [3, 8, 7],
                [1, 5, 8],
                [1, 8, 4],
                [2, 3, 7],
                [2, 7, 6],
            ];
            (v, f)
        };
        for v in verts {
            s.push_str(&format!("v {} {} {}\n", num(v[0]), num(v[1]), num(v[2])));
        }
        for f in faces {
            s.push_str(&format!("f {} {} {}\n", f[0], f[1], f[2]));
        }
        s.into_bytes()
    }
}

// ---------------------------------------------------------------------------------------------
// Ground truth, resolution, TOML.

fn ground_truth(b: &Building, o: &ObjectPlacement) -> GroundTruth {
    let mut rooms = Vec::new();
    let mut doors = Vec::new();
    for (f, s) in b.storeys.iter().enumerate() {
        let off = b.room_offset(f);
        let (z0, z1) = (s.z0, s.z0 + s.height);
        let mut corridors = 0;
        for (r, room) in s.plan.rooms.iter().enumerate() {
            let name = match (room.corridor, room.rects.len() > 2) {
                (true, true) => format!("f{f}_corridors"),
                (true, false) => {
                    corridors += 1;
                    format!("f{f}_corridor{}", corridors - 1)
                }
                (false, _) => format!("f{f}_room{}", r - corridors),
            };
            rooms.push(TruthRoom {
                name,
                boxes: room
                    .rects
                    .iter()
                    .chain(&room.gaps)
                    .map(|x| x.region(z0, z1))
                    .collect(),
                floor: f as u32,
            });
        }
        for d in &s.plan.doors {
            let fp = s.plan.walls[d.wall].footprint(d.lo, d.hi);
            doors.push(TruthDoor {
                rooms: (off + d.rooms.0, off + d.rooms.1),
                region: fp.region(z0, z0 + d.height),
                vertical: false,
            });
        }
    }
    for slab in &b.slabs {
        if let Some((h, ra, rb)) = slab.hatch {
            doors.push(TruthDoor {
                rooms: (
                    b.room_offset(slab.below) + ra,
                    b.room_offset(slab.below + 1) + rb,
                ),
                region: h.region(slab.z0, slab.z0 + slab.t),
                vertical: true,
            });
        }
    }
    let global = |(f, r): (usize, usize)| b.room_offset(f) + r;
    GroundTruth {
        rooms,
        doors,
        object: TruthObject {
            name: OBJECT_NAME.to_string(),
            start: o.start,
            goal: o.goal,
            start_room: global(o.start_room),
            goal_room: global(o.goal_room),
        },
    }
}

/// `min_cell`: the longest side over a power of two, at most a quarter of the narrowest
/// opening, at most `max_cells` cells on the longest side; rounded up to four decimals.
fn choose_min_cell(b: &Building, truth: &GroundTruth, max_cells: u32) -> f64 {
    let narrowest = truth
        .doors
        .iter()
        .map(|d| {
            let e = d.region.extents();
            if d.vertical {
                e[0].min(e[1])
            } else {
                e[0].max(e[1])
            }
        })
        .fold(f64::INFINITY, f64::min);
    let longest = b.size.iter().copied().fold(0.0, f64::max);
    let limit = narrowest / CELLS_ACROSS_DOOR - 1e-4;
    let mut n = 1u32;
    while longest / f64::from(n) > limit && n < max_cells {
        n *= 2;
    }
    (longest / f64::from(n) * 1e4).ceil() / 1e4
}

fn write_toml(
    cfg: &GeneratorConfig,
    name: &str,
    b: &Building,
    p: &Placement,
    truth: &GroundTruth,
    min_cell: f64,
) -> String {
    let kind = cfg.kind.word();
    let mut s = format!(
        "# Generated by `tandem scene generate --kind {kind} --seed {} --floors {}` \
         (tandem_model::scene_generator).\n# No [[places]]: place identification must find them; \
         the ground truth below says which\n# rooms exist and which pairs of rooms a door or hatch \
         joins.\n#\n",
        cfg.seed,
        b.storeys.len()
    );
    s.push_str(&truth.comment());
    let vertical = truth.doors.iter().filter(|d| d.vertical).count();
    s.push_str(&format!(
        "\nname = \"{name}\"\ndescription = \"generated {kind} layout: {} floors, {} rooms, {} doors ({vertical} vertical), {} obstacles\"\n",
        b.storeys.len(),
        truth.rooms.len(),
        truth.doors.len(),
        p.solids.len()
    ));
    s.push_str(&format!(
        "\n[workspace]\nmin = [0.0, 0.0, 0.0]\nmax = {}\n\n[octree]\nmin_cell = {}\n",
        point_text(&b.size),
        num(min_cell)
    ));
    let mut group = "";
    for solid in &p.solids {
        if solid.group != group {
            group = &solid.group;
            s.push_str(&format!("\n# {group}\n"));
        }
        s.push_str(&solid_toml(solid));
    }
    if let Some(o) = &p.object {
        let h = num(o.half);
        s.push_str(&format!(
            "\n[[objects]]\nname = \"{OBJECT_NAME}\"\nshape = {{ kind = \"box\", half_extents = [{h}, {h}, {h}] }}\nstart = {{ position = {} }}\ngoal = {{ position = {} }}\n",
            point_text(&o.start),
            point_text(&o.goal)
        ));
    }
    s
}

fn solid_toml(solid: &Solid) -> String {
    let shape = match &solid.shape {
        SolidShape::Box => format!(
            "{{ kind = \"box\", half_extents = {} }}",
            point_text(&solid.half)
        ),
        SolidShape::Mesh(file) => format!("{{ kind = \"mesh\", file = \"{file}\" }}"),
        SolidShape::Pierced {
            size,
            thickness,
            holes,
        } => format!(
            "{{ kind = \"pierced_wall\", size = [{}, {}], thickness = {}, holes = [{holes}] }}",
            num(size[0]),
            num(size[1]),
            num(*thickness)
        ),
    };
    let pose = if solid.yaw_deg != 0.0 {
        format!(
            "{{ position = {}, rotation_deg = [0.0, 0.0, {}] }}",
            point_text(&solid.center),
            num(solid.yaw_deg)
        )
    } else {
        format!("{{ position = {} }}", point_text(&solid.center))
    };
    let mut s = format!(
        "[[obstacles]]\nname = \"{}\"\nshape = {shape}\npose = {pose}\n",
        solid.name
    );
    if let Some(m) = &solid.motion {
        s.push_str(&format!(
            "motion = {{ kind = \"back_and_forth\", to = {{ position = {} }}, period = {}, phase = {} }}\n",
            point_text(&m.to),
            num(m.period),
            num(m.phase)
        ));
    }
    s
}
