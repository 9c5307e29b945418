//! The paper scenes (`experiments/scenes/`): their topology follows from their geometry, their
//! documented least-cost paths hold, and building is deterministic.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use common::{PAPER_SCENES, all_paths, box_shape, build};
use nalgebra::Isometry3;
use std::collections::BTreeSet;
use tandem_model::Region;
use tandem_model::hole_frame;
use tandem_model::{Complexity, PlaceId};
use tandem_model::{EnvironmentModel, PlaceSource};

fn is_room(m: &EnvironmentModel, p: PlaceId) -> bool {
    m.place(p).tags.iter().any(|t| t == "room")
}

fn pair(m: &EnvironmentModel, a: PlaceId, b: PlaceId) -> (String, String) {
    let (x, y) = (m.place(a).name.clone(), m.place(b).name.clone());
    if x < y { (x, y) } else { (y, x) }
}

fn region_is_free(m: &EnvironmentModel, r: &Region, shrink: f64) -> bool {
    let c = r.center();
    let he = r.extents().map(|e| 0.5 * e - shrink);
    !m.collides_fixed(&box_shape(he), &Isometry3::translation(c[0], c[1], c[2]))
}

/// Rooms are free boxes that cannot grow by one octree cell on any side that is not the
/// workspace boundary; passages are holes: their centre is free, a wall crosses them, and
/// the two points just beyond the wall on either side are in two different rooms. The
/// borders are then exactly (passage, room on each side) — nothing else.
#[test]
fn topology_follows_from_geometry() {
    for name in PAPER_SCENES {
        let m = build(name, PlaceSource::Auto);
        let cell = m.free_space.min_cell_size().max();
        let ws = Region::from_aabb(&m.scene.workspace);
        let rooms: Vec<PlaceId> = m
            .places
            .iter()
            .map(|p| p.id)
            .filter(|&p| is_room(&m, p))
            .collect();
        assert_eq!(rooms.len(), 3, "{name}: three rooms");
        for &r in &rooms {
            let reg = m.place(r).region;
            assert!(
                region_is_free(&m, &reg, 1e-6),
                "{name}: room {} is not free",
                m.place(r).name
            );
            assert_eq!(
                m.place(r).complexity,
                Complexity::Low,
                "{name}: rooms are low"
            );
            for axis in 0..3 {
                for up in [false, true] {
                    let mut g = reg;
                    if up {
                        if reg.max[axis] >= ws.max[axis] - 1e-9 {
                            continue;
                        }
                        g.max[axis] += cell;
                    } else {
                        if reg.min[axis] <= ws.min[axis] + 1e-9 {
                            continue;
                        }
                        g.min[axis] -= cell;
                    }
                    assert!(
                        !region_is_free(&m, &g, 1e-6),
                        "{name}: room {} could grow along axis {axis}",
                        m.place(r).name
                    );
                }
            }
        }
        let mut expected: BTreeSet<(String, String)> = BTreeSet::new();
        for p in m.places.iter().filter(|p| !is_room(&m, p.id)) {
            let f = hole_frame(&m, p.id)
                .unwrap_or_else(|| panic!("{name}: {} is not a hole through a wall", p.name));
            let small = box_shape([0.02; 3]);
            let at = |q: nalgebra::Point3<f64>| Isometry3::translation(q.x, q.y, q.z);
            assert!(
                !m.collides_fixed(&small, &at(f.center)),
                "{name}: {} centre is not free",
                p.name
            );
            let beyond = 0.5 * f.thickness + 0.5 * cell;
            let sides: Vec<PlaceId> = [-1.0, 1.0]
                .iter()
                .map(|s| {
                    let q = f.center + *s * beyond * f.normal;
                    let inside: Vec<PlaceId> = rooms
                        .iter()
                        .copied()
                        .filter(|&r| m.place(r).region.contains(&[q.x, q.y, q.z]))
                        .collect();
                    assert_eq!(
                        inside.len(),
                        1,
                        "{name}: beyond {} lies in one room",
                        p.name
                    );
                    inside[0]
                })
                .collect();
            assert_ne!(
                sides[0], sides[1],
                "{name}: {} joins two different rooms",
                p.name
            );
            for r in sides {
                expected.insert(pair(&m, p.id, r));
            }
        }
        let got: BTreeSet<(String, String)> = m
            .borders
            .iter()
            .map(|b| pair(&m, b.places.0, b.places.1))
            .collect();
        assert_eq!(got, expected, "{name}: borders");
        assert_eq!(got.len(), m.borders.len(), "{name}: one border per pair");

        // Graph: borders are nodes, each place joins every pair of its borders.
        assert_eq!(m.graph.node_count(), m.borders.len());
        let want_edges: usize = m
            .places
            .iter()
            .map(|p| {
                let k = m.borders_of(p.id).len();
                k * (k - 1) / 2
            })
            .sum();
        assert_eq!(m.graph.edge_count(), want_edges, "{name}: edges");
        assert_eq!(m.graph.components().len(), 1, "{name}: connected");
    }
}

/// Cluttered = the moving obstacle passes through the place at some time of its motion
/// (sampled poses, independent of the swept-volume code).
#[test]
fn cluttered_flags_follow_the_moving_obstacles() {
    for name in PAPER_SCENES {
        let m = build(name, PlaceSource::Auto);
        for p in &m.places {
            let a = p.region.aabb();
            let expected = m
                .scene
                .obstacles
                .iter()
                .filter(|o| o.motion.is_some())
                .any(|o| {
                    (0..=400).any(|k| {
                        let b = o.aabb_at(32.0 * k as f64 / 400.0);
                        (0..3).all(|i| b.mins[i] < a.maxs[i] && a.mins[i] < b.maxs[i])
                    })
                });
            assert_eq!(p.cluttered, expected, "{name}: {} cluttered", p.name);
        }
        let cluttered: Vec<&str> = m
            .places
            .iter()
            .filter(|p| p.cluttered)
            .map(|p| p.name.as_str())
            .collect();
        let middle = if name == "shapes" { "P2" } else { "P3" };
        assert_eq!(
            cluttered,
            vec![middle],
            "{name}: only the moving obstacle's room"
        );
    }
}

/// `# EXPECTED least-cost topological path: P1 -> P4 -> ..., cost 1.5` from a scene header.
fn documented_path(name: &str) -> (Vec<String>, f64) {
    let text = common::scene_text(name);
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("# EXPECTED least-cost topological path: "))
        .unwrap();
    let (path, cost) = line.split_once(", cost ").unwrap();
    (
        path.split(" -> ").map(str::to_string).collect(),
        cost.trim().parse().unwrap(),
    )
}

#[test]
fn documented_least_cost_paths_hold_and_differ() {
    let mut seen = BTreeSet::new();
    for name in ["env1", "env2", "env3", "env4"] {
        let m = build(name, PlaceSource::Auto);
        let paths = all_paths(&m, "cube");
        let best = &paths[0];
        let (want, cost) = documented_path(name);
        assert_eq!(best.places, want, "{name}: least-cost path");
        assert!(
            (best.cost - cost).abs() < 1e-9,
            "{name}: cost {} vs documented {cost}",
            best.cost
        );
        // Not a tie: the next different route costs clearly more.
        let next = paths.iter().find(|p| p.places != best.places).unwrap();
        assert!(
            next.cost > best.cost + 0.1,
            "{name}: {:?} costs {} too close",
            next.places,
            next.cost
        );
        seen.insert(best.places.clone());
    }
    assert!(
        seen.len() >= 3,
        "at least three different least-cost paths over env1..4: {seen:?}"
    );
}

#[test]
fn env1_supports_the_fig11_replanning_scenarios() {
    let m = build("env1", PlaceSource::Auto);
    let paths = all_paths(&m, "cube");
    let best = &paths[0].places;
    let named = |n: &str| m.place_named(n).unwrap().id;
    // (a) Leaving the start place there is a narrow (very high) passage off the planned route.
    let start = named(&best[0]);
    let narrow: Vec<String> = m
        .borders_of(start)
        .iter()
        .filter_map(|b| m.border(*b).other(start))
        .filter(|p| {
            m.place(*p).complexity == Complexity::VeryHigh && !best.contains(&m.place(*p).name)
        })
        .map(|p| m.place(p).name.clone())
        .collect();
    assert!(
        !narrow.is_empty(),
        "a narrow alternative leaves {}",
        best[0]
    );
    assert!(
        paths
            .iter()
            .any(|p| p.places.get(1) == Some(&narrow[0]) && p.places.last() == best.last()),
        "the narrow passage leads to the goal"
    );
    // (b) At least three steps; from the third step's place another route reaches the goal.
    assert!(
        best.len() >= 4,
        "at least three topological steps before the goal place: {best:?}"
    );
    let third = &best[2];
    let alternative = paths
        .iter()
        .find(|p| p.places[..3] == best[..3] && p.places[3] != best[3]);
    assert!(alternative.is_some(), "an alternative from {third}");
}

/// Each shaped object's least-cost route crosses the hole of its own shape, then the large
/// passage (never the narrow one); the star, with no hole of its shape, still gets a route.
#[test]
fn shapes_routes_follow_shape_semantics() {
    let m = build("shapes", PlaceSource::Auto);
    for o in &m.scene.objects {
        let paths = all_paths(&m, &o.name);
        let best = &paths[0].places;
        let holes: Vec<&str> = best
            .iter()
            .filter(|n| m.place_named(n).unwrap().shape.is_some())
            .map(String::as_str)
            .collect();
        assert_eq!(holes.len(), 1, "{}: one hole in {best:?}", o.name);
        let hole = m.place_named(holes[0]).unwrap();
        if o.name != "star" {
            assert_eq!(hole.shape, o.shape_tag, "{}: crosses its own hole", o.name);
        }
        let p8 = m.place_named("P8").unwrap();
        assert!(best.contains(&p8.name), "{}: the large passage", o.name);
        assert_eq!(best.first().map(String::as_str), Some("P1"));
        assert_eq!(best.last().map(String::as_str), Some("P3"));
    }
}

#[test]
fn building_twice_gives_the_same_model() {
    for name in PAPER_SCENES {
        for src in [PlaceSource::Auto, PlaceSource::Identify] {
            let a = build(name, src);
            let b = build(name, src);
            let ja = serde_json::to_string(&a.summary()).unwrap();
            let jb = serde_json::to_string(&b.summary()).unwrap();
            assert_eq!(ja, jb, "{name}: summaries differ");
            assert_eq!(a.free_space.counts(), b.free_space.counts());
            assert_eq!(a.free_space.leaves().len(), b.free_space.leaves().len());
            assert!(
                a.free_space
                    .leaves()
                    .iter()
                    .zip(b.free_space.leaves())
                    .all(|(x, y)| x == y),
                "{name}: leaves differ"
            );
            assert!(
                a.free_space.counts().fixed > 0 && a.free_space.counts().moving > 0,
                "{name}: octree sees both obstacle kinds"
            );
        }
    }
}

/// The cached, allocation-free obstacle test (`Obstacle::intersects_at`, used by the planner)
/// gives the same answer as the reference `Shape::intersects` on every object of the shapes
/// scene, at seeded random poses and times spread over the whole workspace — moving obstacle
/// included — and both find collisions and free poses (so neither side is trivially constant).
#[test]
fn cached_obstacle_test_agrees_with_shape_test() {
    use nalgebra::{Translation3, UnitQuaternion, Vector3};
    use tandem_model::SeededRng;
    let m = build("shapes", PlaceSource::Auto);
    let mut rng = SeededRng::new(7);
    let (mut hits, mut misses) = (0, 0);
    for obj in &m.scene.objects {
        for _ in 0..400 {
            let p = Vector3::new(
                rng.range(0.3, 3.7),
                rng.range(0.3, 3.7),
                rng.range(0.3, 3.7),
            );
            let axis = Vector3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            );
            let rot = UnitQuaternion::from_scaled_axis(axis * 1.5);
            let pose = Isometry3::from_parts(Translation3::from(p), rot);
            let t = rng.range(0.0, 20.0);
            let mut any = false;
            for o in &m.scene.obstacles {
                let reference = o.shape.intersects(&o.pose_at(t), &obj.shape, &pose);
                any |= reference;
                assert_eq!(
                    o.intersects_at(t, &obj.shape, &pose),
                    reference,
                    "object {} at {p:?} vs obstacle {} at t = {t}",
                    obj.name,
                    o.name
                );
                if reference {
                    hits += 1;
                } else {
                    misses += 1;
                }
            }
            // The model's test through its obstacle index says the same as all of them.
            assert_eq!(
                m.collides_at(&obj.shape, &pose, t),
                any,
                "{} at {p:?}",
                obj.name
            );
        }
    }
    assert!(hits > 100 && misses > 100, "hits {hits}, misses {misses}");
}
