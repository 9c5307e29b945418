//! The `Office` kinds (issue 39): the `Rooms` and `Floor` layouts as a laser scan of a used
//! office would give them. On top of the plain layout (open-plan and L-shaped rooms of up to
//! four leaves for `Office`):
//! * **clutter**: 3–20 pieces a room — cabinets and shelves flush against a wall (so that
//!   they touch the structure), desks, chairs, boxes — each 0.6 m from the others and 0.5 m
//!   from the other walls, as far from doors as it is large;
//! * **enclosures**: in one room in three (at least one a scene when a room can take it), a
//!   box of four walls standing on the floor and a lid, the lid pierced by one hole (round,
//!   square, triangular or pentagonal, large enough for the object) and one side by a slot
//!   the object fits through: its inside is a room of the truth, the hole a vertical door
//!   and the slot a door, both to the room around it;
//! * **scan noise**: ragged walls (each wall panel of 0.3–0.9 m loses 0–30 % of its thickness
//!   on each face independently: thickness variation and small gaps at joints), bumps on wall
//!   faces (2–6 cm deep), speckle (1–5 cm specks anywhere in the air or on the floor) and
//!   missing wall pieces (full-height slits, or gaps under a wall, both narrower than the
//!   object: not doors).
//!
//! The truth rooms are the nominal interiors (a room around an enclosure less the enclosure);
//! clutter and noise are not cut out. Every piece keeps the guarantees of the module: doors
//! free, rooms reachable (pieces leave at least 0.5 m, more than the object, between them and
//! to the walls), axis-aligned faces off the 1024-per-axis grid.

use super::{
    ATTEMPTS, Building, GeneratedKind, GroundTruth, PIECE_GAP, Placement, Rect, Solid, SolidShape,
    TruthDoor, TruthRoom, WALL_GAP, box_solid, chance, even_mm, mm, num,
};
use crate::place::Region;
use crate::rng::SeededRng;

/// An enclosure: a box on the floor with a hole in its lid and a slot in a side.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Enclosure {
    /// The room it stands in (storey, room).
    host: (usize, usize),
    /// Outer footprint and the storey's floor height.
    outer: Rect,
    z0: f64,
    /// Inside footprint and height (floor to the lid's underside).
    inner: Rect,
    height: f64,
    /// Wall and lid thickness.
    t: f64,
    /// The lid hole's free square (the truth door) and its shape tag.
    hole: Rect,
    hole_shape: &'static str,
    /// The slot through a side: footprint through the wall, bottom and top heights.
    slot: (Rect, f64, f64),
}

/// Panels of office walls: 0.3–0.9 m, each ragged on its own.
pub(super) fn panel_length(rng: &mut SeededRng) -> f64 {
    mm(rng.range(0.3, 0.9))
}

/// Everything the `Office` kinds add to a placed building; returns the enclosures.
pub(super) fn add_office(place: &mut Placement, rng: &mut SeededRng) -> Vec<Enclosure> {
    let enclosures = add_enclosures(place, rng);
    add_clutter(place, rng);
    roughen_walls(place, rng);
    add_speckle(place, rng);
    enclosures
}

/// The object's side (the smallest opening it passes is wider than this).
fn object_side(place: &Placement) -> f64 {
    place.object.map_or(0.2, |o| 2.0 * o.half)
}

/// The finest octree cell `choose_min_cell` may pick (`max_cells` on the longest side): an
/// opening of 4.5 of these can always be made 4 cells wide.
fn finest_cell(b: &Building, max_cells: f64) -> f64 {
    b.size.iter().copied().fold(0.0, f64::max) / max_cells
}

/// `v` moved up by whole millimetres until it is off the grid on `axis`.
fn off_grid(b: &Building, axis: usize, v: f64) -> f64 {
    let mut v = mm(v);
    for _ in 0..16 {
        if b.grid.off(axis, v) {
            break;
        }
        v = mm(v + 0.001);
    }
    v
}

fn rect_off_grid(b: &Building, r: Rect) -> Rect {
    Rect {
        min: [off_grid(b, 0, r.min[0]), off_grid(b, 1, r.min[1])],
        max: [off_grid(b, 0, r.max[0]), off_grid(b, 1, r.max[1])],
    }
}

fn boxed(group: &str, name: String, r: &Rect, z0: f64, z1: f64) -> Solid {
    box_solid(group, name, r, z0, z1)
}

// ---------------------------------------------------------------------------------------------
// Enclosures.

/// Hole shapes: tag, profile form and circumradius per object side, and the cosine of
/// pi / sides (the inscribed circle's share of the circumradius).
const HOLES: [(&str, &str, f64, f64); 4] = [
    ("round", "circle = true", 0.9, 0.997_858),
    (
        "square",
        "regular = 4",
        1.0,
        std::f64::consts::FRAC_1_SQRT_2,
    ),
    ("triangular", "regular = 3", 1.7, 0.5),
    ("pentagonal", "regular = 5", 1.1, 0.809_017),
];

fn add_enclosures(place: &mut Placement, rng: &mut SeededRng) -> Vec<Enclosure> {
    let mut out = Vec::new();
    let rooms = place.all_rooms(true);
    if rooms.is_empty() {
        return out;
    }
    let first = rng.index(rooms.len());
    for i in 0..rooms.len() {
        let room = rooms[(first + i) % rooms.len()];
        if (i > 0 && !chance(rng, 0.33)) || out.len() >= 3 {
            continue;
        }
        if let Some(e) = try_enclosure(place, rng, room, out.len()) {
            out.push(e);
        }
    }
    out
}

/// The drawn sizes of an enclosure before it is placed.
struct EnclosureDims {
    inside: [f64; 2],
    height: f64,
    t: f64,
    hole: usize,
    r: f64,
    slot: (f64, f64, f64),
}

fn draw_enclosure(place: &Placement, rng: &mut SeededRng) -> EnclosureDims {
    let d = object_side(place);
    let c = finest_cell(place.b, place.max_cells);
    let hole = rng.index(HOLES.len());
    let (_, _, per_side, cos) = HOLES[hole];
    // The free square of the hole is at least 4.5 finest cells and the hole passes the object.
    let r = mm((per_side * d * 1.15).max(4.5 * c * std::f64::consts::SQRT_2 / cos));
    let slot_w = mm((1.7 * d).max(4.5 * c));
    let slot_h = mm((1.4 * d).max(4.5 * c));
    let sill = mm(rng.range(0.05, 0.2));
    let side = |rng: &mut SeededRng| mm(rng.range(0.9, 1.6).max(2.0 * r + 0.25).max(slot_w + 0.4));
    let inside = [side(rng), side(rng)];
    let height = mm(rng.range(0.6, 1.0).max(sill + slot_h + 0.15).max(2.5 * d));
    EnclosureDims {
        inside,
        height,
        t: even_mm(rng.range(0.04, 0.07)),
        hole,
        r,
        slot: (slot_w, slot_h, sill),
    }
}

fn try_enclosure(
    place: &mut Placement,
    rng: &mut SeededRng,
    (f, r): (usize, usize),
    k: usize,
) -> Option<Enclosure> {
    let b = place.b;
    let z0 = b.storeys[f].z0;
    let room = b.room((f, r)).clone();
    let dims = draw_enclosure(place, rng);
    if dims.height + dims.t > b.storeys[f].height - 0.6 {
        return None;
    }
    for _ in 0..ATTEMPTS {
        let rect = room.rects[rng.index(room.rects.len())];
        let half = [0, 1].map(|a| dims.inside[a] / 2.0 + dims.t);
        let inner = rect.grow(-1.0);
        if inner.size(0) < 2.0 * half[0] || inner.size(1) < 2.0 * half[1] {
            continue;
        }
        let c = [0, 1].map(|a| mm(rng.range(inner.min[a] + half[a], inner.max[a] - half[a])));
        let outer = rect_off_grid(b, Rect::around(c, half));
        if !Placement::clear(&place.keepouts, f, &outer.grow(1.0))
            || !Placement::clear(&place.pieces, f, &outer.grow(0.7))
            || !Placement::clear(&place.sweeps, f, &outer.grow(0.5))
            || !room.gaps.iter().all(|g| !g.overlaps(&outer.grow(0.7)))
        {
            continue;
        }
        let e = build_enclosure(place, rng, (f, r), outer, z0, &dims);
        write_enclosure(place, &e, f, k, &dims);
        place.pieces.push((f, outer));
        return Some(e);
    }
    None
}

fn build_enclosure(
    place: &Placement,
    rng: &mut SeededRng,
    host: (usize, usize),
    outer: Rect,
    z0: f64,
    dims: &EnclosureDims,
) -> Enclosure {
    let b = place.b;
    let t = dims.t;
    let inner = outer.grow(-t);
    let height = mm(off_grid(b, 2, z0 + dims.height) - z0);
    let (_, _, _, cos) = HOLES[dims.hole];
    let s = dims.r * cos * std::f64::consts::FRAC_1_SQRT_2;
    let hc = [0, 1].map(|a| {
        let (lo, hi) = (inner.min[a] + dims.r + 0.03, inner.max[a] - dims.r - 0.03);
        mm(if hi > lo {
            rng.range(lo, hi)
        } else {
            0.5 * (lo + hi)
        })
    });
    let hole = Rect::around(hc, [mm(s - 0.0005), mm(s - 0.0005)]);
    // The slot: in one of the four sides, centred along it within the inside.
    let side = rng.index(4);
    let (a, upper) = (side / 2, side % 2 == 1);
    let o = 1 - a;
    let (w, h, sill) = dims.slot;
    let mid = mm(rng.range(
        inner.min[o] + w / 2.0 + 0.05,
        (inner.max[o] - w / 2.0 - 0.05).max(inner.min[o] + w / 2.0 + 0.05),
    ));
    let mut fp = Rect {
        min: [0.0; 2],
        max: [0.0; 2],
    };
    fp.min[o] = off_grid(b, o, mid - w / 2.0);
    fp.max[o] = off_grid(b, o, mid + w / 2.0);
    if upper {
        fp.min[a] = inner.max[a];
        fp.max[a] = outer.max[a];
    } else {
        fp.min[a] = outer.min[a];
        fp.max[a] = inner.min[a];
    }
    let bottom = off_grid(b, 2, z0 + sill);
    let top = off_grid(b, 2, bottom + h);
    Enclosure {
        host,
        outer,
        z0,
        inner,
        height,
        t,
        hole,
        hole_shape: HOLES[dims.hole].0,
        slot: (fp, bottom, top),
    }
}

/// The enclosure's walls (the slotted one in four boxes around the slot) and its lid.
fn write_enclosure(place: &mut Placement, e: &Enclosure, f: usize, k: usize, dims: &EnclosureDims) {
    let group = "enclosures (four walls and a pierced lid: a hole and a slot)";
    let name = |s: &str| format!("f{f}_box{k}_{s}");
    let (o, i) = (e.outer, e.inner);
    let z1 = e.z0 + e.height;
    let (slot, s0, s1) = e.slot;
    // Sides -x, +x (full depth in y), -y, +y (between them).
    let sides = [
        Rect {
            min: o.min,
            max: [i.min[0], o.max[1]],
        },
        Rect {
            min: [i.max[0], o.min[1]],
            max: o.max,
        },
        Rect {
            min: [i.min[0], o.min[1]],
            max: [i.max[0], i.min[1]],
        },
        Rect {
            min: [i.min[0], i.max[1]],
            max: [i.max[0], o.max[1]],
        },
    ];
    for (n, side) in sides.iter().enumerate() {
        match side.intersection(&slot) {
            Some(_) => {
                let along = if n < 2 { 1 } else { 0 };
                let mut lo = *side;
                lo.max[along] = slot.min[along];
                let mut hi = *side;
                hi.min[along] = slot.max[along];
                let mut mid = *side;
                mid.min[along] = slot.min[along];
                mid.max[along] = slot.max[along];
                for (s, r, za, zb) in [
                    ("a", lo, e.z0, z1),
                    ("b", hi, e.z0, z1),
                    ("sill", mid, e.z0, s0),
                    ("over", mid, s1, z1),
                ] {
                    if r.is_valid() && zb - za > 1e-9 {
                        place
                            .solids
                            .push(boxed(group, name(&format!("side{n}{s}")), &r, za, zb));
                    }
                }
            }
            None => place
                .solids
                .push(boxed(group, name(&format!("side{n}")), side, e.z0, z1)),
        }
    }
    let (tag, form, _, _) = HOLES[dims.hole];
    let hc = [0, 1].map(|a| 0.5 * (e.hole.min[a] + e.hole.max[a]));
    let oc = [0, 1].map(|a| 0.5 * (o.min[a] + o.max[a]));
    let hole = format!(
        "{{ name = \"{tag}\", center = [{}, {}], profile = {{ {form}, radius = {} }} }}",
        num(hc[0] - oc[0]),
        num(hc[1] - oc[1]),
        num(dims.r)
    );
    place.solids.push(Solid {
        group: group.to_string(),
        name: name("lid"),
        shape: SolidShape::Pierced {
            size: [o.size(0), o.size(1)],
            thickness: e.t,
            holes: hole,
        },
        center: [oc[0], oc[1], z1 + e.t / 2.0],
        half: [o.size(0) / 2.0, o.size(1) / 2.0, e.t / 2.0],
        yaw_deg: 0.0,
        motion: None,
    });
}

/// The truth of the enclosures: each inside a room, its hole a vertical door and its slot a
/// door to the room around it, which loses the enclosure's volume.
pub(super) fn add_truth(truth: &mut GroundTruth, b: &Building, enclosures: &[Enclosure]) {
    for (k, e) in enclosures.iter().enumerate() {
        let host = b.room_offset(e.host.0) + e.host.1;
        let z1 = e.z0 + e.height;
        let cut = e.outer.region(e.z0, z1 + e.t);
        let boxes = std::mem::take(&mut truth.rooms[host].boxes);
        truth.rooms[host].boxes = boxes.iter().flat_map(|bx| subtract(bx, &cut)).collect();
        let inside = truth.rooms.len();
        truth.rooms.push(TruthRoom {
            name: format!("f{}_enclosure{k}_{}", e.host.0, e.hole_shape),
            boxes: vec![e.inner.region(e.z0, z1)],
            floor: e.host.0 as u32,
        });
        truth.doors.push(TruthDoor {
            rooms: (host, inside),
            region: e.hole.region(z1, z1 + e.t),
            vertical: true,
        });
        let (slot, s0, s1) = e.slot;
        truth.doors.push(TruthDoor {
            rooms: (host, inside),
            region: slot.region(s0, s1),
            vertical: false,
        });
    }
}

/// `a` less `b`, as disjoint boxes (up to six).
fn subtract(a: &Region, b: &Region) -> Vec<Region> {
    let Some(i) = a.intersection(b) else {
        return vec![*a];
    };
    let mut out = Vec::new();
    let mut rest = *a;
    for k in 0..3 {
        if rest.min[k] < i.min[k] {
            let mut p = rest;
            p.max[k] = i.min[k];
            out.push(p);
            rest.min[k] = i.min[k];
        }
        if rest.max[k] > i.max[k] {
            let mut p = rest;
            p.min[k] = i.max[k];
            out.push(p);
            rest.max[k] = i.max[k];
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Clutter.

/// A kind of clutter.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Clutter {
    /// Cabinet or shelf flush against a wall.
    Cabinet,
    /// A desk (a top on four legs).
    Desk,
    /// A chair-sized block.
    Chair,
    /// A box on the floor.
    Carton,
}

fn add_clutter(place: &mut Placement, rng: &mut SeededRng) {
    for (f, r) in place.all_rooms(true) {
        let n = 3 + rng.index(18);
        for k in 0..n {
            let kind = match rng.index(10) {
                0..=2 => Clutter::Cabinet,
                3 | 4 => Clutter::Desk,
                5..=7 => Clutter::Chair,
                _ => Clutter::Carton,
            };
            clutter_piece(place, rng, (f, r), kind, k);
        }
    }
}

/// Footprint half extents and height of a piece of clutter.
fn clutter_dims(rng: &mut SeededRng, kind: Clutter) -> ([f64; 2], f64) {
    let (a, b, h) = match kind {
        Clutter::Cabinet => (
            rng.range(0.2, 0.75),
            rng.range(0.15, 0.3),
            rng.range(0.8, 2.2),
        ),
        Clutter::Desk => (
            rng.range(0.5, 0.8),
            rng.range(0.3, 0.4),
            rng.range(0.7, 0.76),
        ),
        Clutter::Chair => (
            rng.range(0.2, 0.26),
            rng.range(0.2, 0.26),
            rng.range(0.45, 0.95),
        ),
        Clutter::Carton => (
            rng.range(0.1, 0.3),
            rng.range(0.1, 0.3),
            rng.range(0.2, 0.6),
        ),
    };
    ([mm(a), mm(b)], mm(h))
}

fn clutter_piece(
    place: &mut Placement,
    rng: &mut SeededRng,
    (f, r): (usize, usize),
    kind: Clutter,
    k: usize,
) {
    let b = place.b;
    let z0 = b.storeys[f].z0;
    let room = b.room((f, r)).clone();
    for _ in 0..8 {
        let rect = room.rects[rng.index(room.rects.len())];
        let (mut half, h) = clutter_dims(rng, kind);
        let fp = if kind == Clutter::Cabinet {
            let side = rng.index(4);
            let a = side / 2;
            if a == 0 {
                half = [half[1], half[0]]; // thin across the wall it stands against
            }
            let o = 1 - a;
            let (lo, hi) = (
                rect.min[o] + WALL_GAP + half[o],
                rect.max[o] - WALL_GAP - half[o],
            );
            if hi <= lo {
                continue;
            }
            let mut c = [0.0; 2];
            c[o] = mm(rng.range(lo, hi));
            c[a] = if side % 2 == 1 {
                rect.max[a] - half[a]
            } else {
                rect.min[a] + half[a]
            };
            let mut fp = Rect::around(c, half);
            // Flush against the wall's face; the other faces off the grid.
            for ax in 0..2 {
                if ax == a {
                    if side % 2 == 1 {
                        fp.min[ax] = off_grid(b, ax, fp.min[ax]);
                    } else {
                        fp.max[ax] = off_grid(b, ax, fp.max[ax]);
                    }
                } else {
                    fp.min[ax] = off_grid(b, ax, fp.min[ax]);
                    fp.max[ax] = off_grid(b, ax, fp.max[ax]);
                }
            }
            fp
        } else {
            let inner = rect.grow(-WALL_GAP);
            if inner.size(0) < 2.0 * half[0] || inner.size(1) < 2.0 * half[1] {
                continue;
            }
            let c = [0, 1].map(|a| mm(rng.range(inner.min[a] + half[a], inner.max[a] - half[a])));
            rect_off_grid(b, Rect::around(c, half))
        };
        let keep = (2.0 * half[0].max(half[1])).max(0.6);
        if !Placement::clear(&place.keepouts, f, &fp.grow(keep))
            || !Placement::clear(&place.pieces, f, &fp.grow(PIECE_GAP))
            || !Placement::clear(&place.sweeps, f, &fp.grow(0.3))
            || !room.gaps.iter().all(|g| !g.overlaps(&fp.grow(PIECE_GAP)))
        {
            continue;
        }
        let top = off_grid(b, 2, z0 + h);
        let name = format!("f{f}_r{r}_clutter{k}");
        let group = "clutter (cabinets against walls, desks, chairs, boxes)";
        if kind == Clutter::Desk {
            let t = off_grid(b, 2, top - 0.035);
            place
                .solids
                .push(boxed(group, format!("{name}_top"), &fp, t, top));
            for (i, (sx, sy)) in [(0, 0), (1, 0), (0, 1), (1, 1)].into_iter().enumerate() {
                let x = if sx == 0 {
                    fp.min[0] + 0.05
                } else {
                    fp.max[0] - 0.1
                };
                let y = if sy == 0 {
                    fp.min[1] + 0.05
                } else {
                    fp.max[1] - 0.1
                };
                let leg = rect_off_grid(
                    b,
                    Rect {
                        min: [x, y],
                        max: [x + 0.05, y + 0.05],
                    },
                );
                place
                    .solids
                    .push(boxed(group, format!("{name}_leg{i}"), &leg, z0, t));
            }
        } else {
            place.solids.push(boxed(group, name, &fp, z0, top));
        }
        place.pieces.push((f, fp));
        return;
    }
}

// ---------------------------------------------------------------------------------------------
// Scan noise.

/// The wall `(storey, wall)` a wall panel's name `f{f}_w{w}_{k}` belongs to.
fn wall_of(name: &str) -> Option<(usize, usize)> {
    let rest = name.strip_prefix('f')?;
    let (f, rest) = rest.split_once("_w")?;
    let (w, _) = rest.split_once('_')?;
    Some((f.parse().ok()?, w.parse().ok()?))
}

/// Ragged walls, bumps and missing pieces.
fn roughen_walls(place: &mut Placement, rng: &mut SeededRng) {
    let b = place.b;
    let d = object_side(place);
    let solids = std::mem::take(&mut place.solids);
    let mut bumps = Vec::new();
    for s in solids {
        let Some((f, w)) = wall_of(&s.name).filter(|_| s.group.contains(": walls")) else {
            place.solids.push(s);
            continue;
        };
        let axis = b.storeys[f].plan.walls[w].axis;
        let mut s = s;
        // Ragged: each face loses up to 30 % of the thickness.
        let (lo, hi) = (s.center[axis] - s.half[axis], s.center[axis] + s.half[axis]);
        let t = hi - lo;
        let nlo = off_grid(b, axis, lo + rng.range(0.0, 0.3) * t);
        let nhi = nlo.max(hi - rng.range(0.0, 0.3) * t);
        let nhi = (0..16)
            .map(|i| mm(nhi - 0.001 * i as f64))
            .find(|&v| b.grid.off(axis, v))
            .unwrap_or(hi);
        if nhi > nlo + 0.02 {
            s.center[axis] = 0.5 * (nlo + nhi);
            s.half[axis] = 0.5 * (nhi - nlo);
        }
        let full = (s.center[2] - s.half[2] - b.storeys[f].z0).abs() < 1e-9
            && 2.0 * s.half[2] > b.storeys[f].height - 1e-9;
        let o = 1 - axis;
        if full && 2.0 * s.half[o] > 0.8 && chance(rng, 0.12) {
            missing_piece(place, rng, s.clone(), (f, o, d));
        } else {
            place.solids.push(s.clone());
        }
        if chance(rng, 0.3) {
            bumps.push((s, f, axis));
        }
    }
    for (k, (s, f, axis)) in bumps.into_iter().enumerate() {
        wall_bump(place, rng, &s, (f, axis), k);
    }
}

/// A wall panel with a piece missing: a full-height slit or a gap under it, narrower than the
/// object.
fn missing_piece(
    place: &mut Placement,
    rng: &mut SeededRng,
    s: Solid,
    (f, o, d): (usize, usize, f64),
) {
    let b = place.b;
    let (lo, hi) = (s.center[o] - s.half[o], s.center[o] + s.half[o]);
    let g = rng.range(0.3, 0.7) * d;
    let a = off_grid(b, o, rng.range(lo + 0.3, hi - 0.3 - g));
    let z = b.storeys[f].z0;
    let mut parts = Vec::new();
    if chance(rng, 0.5) {
        let c = off_grid(b, o, a + g);
        parts.push((lo, a, z, z + 2.0 * s.half[2]));
        parts.push((c, hi, z, z + 2.0 * s.half[2]));
    } else {
        let c = off_grid(b, o, a + rng.range(0.3, 0.9).min(hi - 0.3 - a));
        let top = off_grid(b, 2, z + g);
        parts.push((lo, a, z, z + 2.0 * s.half[2]));
        parts.push((a, c, top, z + 2.0 * s.half[2]));
        parts.push((c, hi, z, z + 2.0 * s.half[2]));
    }
    for (i, (p0, p1, z0, z1)) in parts.into_iter().enumerate() {
        if p1 - p0 < 0.01 {
            continue;
        }
        let mut q = s.clone();
        q.name = format!("{}_m{i}", s.name);
        q.center[o] = 0.5 * (p0 + p1);
        q.half[o] = 0.5 * (p1 - p0);
        q.center[2] = 0.5 * (z0 + z1);
        q.half[2] = 0.5 * (z1 - z0);
        place.solids.push(q);
    }
}

/// A bump of 2–6 cm on a face of wall panel `s`, away from doors.
fn wall_bump(
    place: &mut Placement,
    rng: &mut SeededRng,
    s: &Solid,
    (f, axis): (usize, usize),
    k: usize,
) {
    let b = place.b;
    let o = 1 - axis;
    let (lo, hi) = (s.center[o] - s.half[o], s.center[o] + s.half[o]);
    let w = rng.range(0.05, 0.3).min(hi - lo);
    let depth = rng.range(0.02, 0.06);
    let at = rng.range(lo, hi - w);
    let mut fp = Rect {
        min: [0.0; 2],
        max: [0.0; 2],
    };
    fp.min[o] = off_grid(b, o, at);
    fp.max[o] = off_grid(b, o, at + w);
    if chance(rng, 0.5) {
        fp.min[axis] = s.center[axis] + s.half[axis];
        fp.max[axis] = off_grid(b, axis, fp.min[axis] + depth);
    } else {
        fp.max[axis] = s.center[axis] - s.half[axis];
        fp.min[axis] = off_grid(b, axis, fp.max[axis] - depth);
    }
    let z = s.center[2] - s.half[2];
    let z0 = off_grid(b, 2, z + rng.range(0.0, (2.0 * s.half[2] - 0.5).max(0.01)));
    let z1 = off_grid(b, 2, z0 + rng.range(0.05, 0.5));
    if !fp.is_valid() || !Placement::clear(&place.keepouts, f, &fp.grow(0.15)) {
        return;
    }
    let group = "scan noise: bumps on walls";
    place
        .solids
        .push(boxed(group, format!("f{f}_bump{k}"), &fp, z0, z1));
}

/// Specks of 1–5 cm in the rooms, in the air or on the floor, away from doors and the
/// object's start and goal.
fn add_speckle(place: &mut Placement, rng: &mut SeededRng) {
    let b = place.b;
    let group = "scan noise: speckle";
    let mut k = 0;
    for (f, r) in place.all_rooms(false) {
        let room = b.room((f, r)).clone();
        let st = &b.storeys[f];
        for rect in &room.rects {
            let n = (rect.area() * rng.range(0.2, 1.0)) as usize;
            for _ in 0..n {
                let h = rng.range(0.005, 0.025);
                let c = [0, 1].map(|a| rng.range(rect.min[a] + 0.05, rect.max[a] - 0.05));
                let fp = rect_off_grid(b, Rect::around(c, [h, h]));
                let on_floor = chance(rng, 0.3);
                let z0 = if on_floor {
                    st.z0
                } else {
                    off_grid(b, 2, st.z0 + rng.range(0.05, st.height - 0.1))
                };
                let z1 = off_grid(b, 2, z0 + 2.0 * h);
                let obj = place.object.map(|o| {
                    [o.start, o.goal]
                        .map(|p| Rect::around([p[0], p[1]], [o.half + 0.3, o.half + 0.3]))
                });
                let near_object = obj.is_some_and(|rs| rs.iter().any(|x| x.overlaps(&fp)));
                if near_object
                    || !Placement::clear(&place.keepouts, f, &fp.grow(0.3))
                    || !Placement::clear(&place.sweeps, f, &fp.grow(0.3))
                {
                    continue;
                }
                place
                    .solids
                    .push(boxed(group, format!("f{f}_speck{k}"), &fp, z0, z1));
                k += 1;
            }
        }
    }
}

/// True for the `Office` kinds.
pub(super) fn is_office(kind: GeneratedKind) -> bool {
    matches!(kind, GeneratedKind::Office | GeneratedKind::OfficeFloor)
}
