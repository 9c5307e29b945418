//! The cluttered, scanned office corpus (issue 39) on a subset of seeds: the generator is
//! deterministic and keeps its guarantees (doors free, the object clear, enclosures in the
//! truth), and identification finds every door and nearly every room. The full table over
//! 200 floors, with paths between pairs of rooms and times, is
//! `cargo run --release -p tandem-planner --example corpus_table -- --kind office`.
//!
//! Held here are the targets: room places per truth room <= 1.2, places of every
//! kind per truth room or door <= 1.3, room recall >= 0.95, every door found, with a border on
//! it (an L-shaped or open-plan room is one place of several boxes: ARCHITECTURE.md,
//! identification).
#![allow(clippy::unwrap_used, missing_docs)]

use parry3d_f64::bounding_volume::Aabb;
use std::collections::BTreeSet;
use tandem_model::scene_generator::{GeneratorConfig, GroundTruth, generate};
use tandem_model::{BuildOptions, EnvironmentModel, Region};

const SEEDS: u64 = 24;

fn shrink(r: &Region, m: f64) -> Aabb {
    Region {
        min: r.min.map(|v| v + m),
        max: r.max.map(|v| v - m),
    }
    .aabb()
}

/// Rooms recalled: one place covers half of the room and no other room by half.
fn rooms_recalled(m: &EnvironmentModel, t: &GroundTruth) -> usize {
    let vol = |r: usize| t.rooms[r].boxes.iter().map(Region::volume).sum::<f64>();
    (0..t.rooms.len())
        .filter(|&r| {
            m.places.iter().any(|p| {
                t.place_volume_in_room(r, p) >= 0.5 * vol(r)
                    && (0..t.rooms.len())
                        .all(|o| o == r || t.place_volume_in_room(o, p) < 0.5 * vol(o))
            })
        })
        .count()
}

/// Room pairs joined by a border between places holding half their volume in each, directly
/// or through connector places.
fn joined(m: &EnvironmentModel, t: &GroundTruth) -> BTreeSet<(usize, usize)> {
    let room_of: Vec<Option<usize>> = m
        .places
        .iter()
        .map(|p| {
            let v = p.volume();
            (0..t.rooms.len()).find(|&r| t.place_volume_in_room(r, p) >= 0.5 * v)
        })
        .collect();
    let n = m.places.len();
    let mut adj = vec![Vec::new(); n];
    for b in &m.borders {
        adj[b.places.0.index()].push(b.places.1.index());
        adj[b.places.1.index()].push(b.places.0.index());
    }
    let mut out = BTreeSet::new();
    for p in 0..n {
        let Some(rp) = room_of[p] else { continue };
        let mut seen = vec![false; n];
        let mut stack = vec![p];
        seen[p] = true;
        while let Some(u) = stack.pop() {
            for &v in &adj[u] {
                if !seen[v] {
                    seen[v] = true;
                    match room_of[v] {
                        Some(rv) if rv != rp => {
                            out.insert((rp.min(rv), rp.max(rv)));
                        }
                        _ => stack.push(v),
                    }
                }
            }
        }
    }
    out
}

#[test]
fn office_floors_are_valid_and_identified() {
    let (mut rooms, mut recalled, mut room_places, mut places, mut doors) = (0, 0, 0, 0, 0);
    let (mut enclosures, mut tagged) = (0, 0);
    for seed in 0..SEEDS {
        let cfg = GeneratorConfig::office(seed);
        let g = generate(&cfg);
        assert_eq!(g.toml, generate(&cfg).toml, "{}: same bytes", g.name);
        let scene = g.parse().unwrap_or_else(|e| panic!("{}: {e}", g.name));
        for (i, d) in g.truth.doors.iter().enumerate() {
            let blocked = scene.obstacles.iter().find(|o| match &o.sweep {
                Some(s) => {
                    s.intersects_aabb(&nalgebra::Isometry3::identity(), &shrink(&d.region, 1e-6))
                }
                None => o.shape.intersects_aabb(&o.pose, &shrink(&d.region, 1e-6)),
            });
            assert!(
                blocked.is_none(),
                "{}: D{i} blocked by {:?}",
                g.name,
                blocked.map(|o| &o.name)
            );
        }
        enclosures += g
            .truth
            .rooms
            .iter()
            .filter(|r| r.name.contains("enclosure"))
            .count();
        let m = EnvironmentModel::build(scene, &BuildOptions::default())
            .unwrap_or_else(|e| panic!("{}: {e}", g.name));
        // An enclosure's lid hole is a place with the hole's Table 3 shape tag.
        for r in g
            .truth
            .rooms
            .iter()
            .filter(|r| r.name.contains("enclosure"))
        {
            let shape = r.name.rsplit('_').next().unwrap();
            if m.places.iter().any(|p| p.shape.as_deref() == Some(shape)) {
                tagged += 1;
            } else {
                eprintln!("{}: no place tagged {shape} for {}", g.name, r.name);
            }
        }
        let want = g.truth.door_pairs();
        let got = joined(&m, &g.truth);
        let missed: Vec<_> = want.difference(&got).collect();
        assert!(missed.is_empty(), "{}: doors missed {missed:?}", g.name);
        // Every door has a border on it (within two cells of its opening), lid holes too.
        let cell = m.free_space.min_cell_size().max();
        for (i, d) in g.truth.doors.iter().enumerate() {
            let near = Region {
                min: d.region.min.map(|v| v - 2.0 * cell),
                max: d.region.max.map(|v| v + 2.0 * cell),
            };
            assert!(
                m.borders
                    .iter()
                    .any(|b| b.region.intersection(&near).is_some()),
                "{}: no border on door D{i} {:?}",
                g.name,
                d.region
            );
        }
        rooms += g.truth.rooms.len();
        doors += g.truth.doors.len();
        recalled += rooms_recalled(&m, &g.truth);
        room_places += m
            .places
            .iter()
            .filter(|p| p.tags.iter().any(|t| t == "room"))
            .count();
        places += m.places.len();
    }
    let recall = recalled as f64 / rooms as f64;
    let per_room = room_places as f64 / rooms as f64;
    let per_all = places as f64 / (rooms + doors) as f64;
    eprintln!(
        "office corpus, {SEEDS} seeds: room recall {recalled}/{rooms} = {recall:.3}; room places \
         per truth room {per_room:.3}; places per room or door {per_all:.3}; {enclosures} enclosures, \
         {tagged} holes tagged"
    );
    assert!(enclosures >= SEEDS as usize / 4, "{enclosures} enclosures");
    // Not yet every one: a hole whose inside is not identified as a room is a pocket of the
    // room around it (see the issue 39 report).
    assert!(
        4 * tagged >= 3 * enclosures,
        "{tagged} of {enclosures} enclosure holes tagged with their shape"
    );
    assert!(recall >= 0.95, "room recall {recall:.3}");
    assert!(per_room <= 1.2, "room places per truth room {per_room:.3}");
    assert!(per_all <= 1.3, "places per truth room or door {per_all:.3}");
}
