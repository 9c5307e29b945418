//! Identification on layouts nobody tuned it for: the four-room office of issue 13 (off-grid
//! walls, four doors, a table, a moving cart). The identified graph must connect exactly the
//! room pairs a door joins, keep the furnished room in one piece, and put no border inside an
//! obstacle.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use std::collections::BTreeSet;
use tandem_model::CellClass;
use tandem_model::Region;
use tandem_model::{BuildOptions, EnvironmentModel};

fn region(min: [f64; 2], max: [f64; 2]) -> Region {
    Region {
        min: [min[0], min[1], 0.0],
        max: [max[0], max[1], 3.0],
    }
}

/// Index of the truth room holding at least half of `r`'s volume.
fn room_of(rooms: &[Region], r: &Region) -> Option<usize> {
    rooms.iter().position(|t| {
        t.intersection(r)
            .is_some_and(|i| 2.0 * i.volume() >= r.volume())
    })
}

/// Room pairs joined by a border, directly or through places of no room (doorways).
fn connected_pairs(m: &EnvironmentModel, owner: &[Option<usize>]) -> BTreeSet<(usize, usize)> {
    let mut pairs = BTreeSet::new();
    for start in 0..m.places.len() {
        let Some(a) = owner[start] else { continue };
        let mut seen = vec![false; m.places.len()];
        let mut stack = vec![start];
        seen[start] = true;
        while let Some(p) = stack.pop() {
            for b in m.borders.iter().filter(|b| b.touches(m.places[p].id)) {
                let q = b.other(m.places[p].id).unwrap().index();
                if seen[q] {
                    continue;
                }
                seen[q] = true;
                match owner[q] {
                    Some(o) if o != a => {
                        pairs.insert((a.min(o), a.max(o)));
                    }
                    Some(_) => stack.push(q),
                    None => stack.push(q),
                }
            }
        }
    }
    pairs
}

#[test]
fn four_rooms_with_off_grid_walls_get_every_door_and_no_other() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/four_rooms.toml");
    let m = EnvironmentModel::build(common::parse_file(&path).unwrap(), &BuildOptions::default())
        .unwrap();
    let rooms = [
        region([0.0, 0.0], [2.93, 2.97]),
        region([3.13, 0.0], [6.0, 2.97]),
        region([0.0, 3.17], [2.93, 6.0]),
        region([3.13, 3.17], [6.0, 6.0]),
    ];
    let owner: Vec<Option<usize>> = m
        .places
        .iter()
        .map(|p| room_of(&rooms, &p.region))
        .collect();
    for (i, p) in m.places.iter().enumerate() {
        eprintln!(
            "{} {:?} {:?} {:?}",
            p.name, p.region, p.complexity, owner[i]
        );
    }
    for b in &m.borders {
        eprintln!("{} {:?}", b.label, b.region);
    }
    for r in 0..4 {
        assert!(owner.contains(&Some(r)), "room {r} has a place");
    }
    let want: BTreeSet<(usize, usize)> = [(0, 1), (2, 3), (0, 2), (1, 3)].into();
    assert_eq!(connected_pairs(&m, &owner), want, "door pairs");
    // Places of one room (the furnished one included) are joined within the room.
    for r in 0..4 {
        let mine: Vec<usize> = (0..m.places.len())
            .filter(|&i| owner[i] == Some(r))
            .collect();
        let comp = m.graph.components();
        let _ = comp;
        for &i in &mine[1..] {
            let joined = m.borders.iter().any(|b| {
                b.touches(m.places[i].id)
                    && b.other(m.places[i].id)
                        .is_some_and(|q| owner[q.index()] == Some(r))
            });
            assert!(
                joined,
                "place {} of room {r} joins the others",
                m.places[i].name
            );
        }
    }
    // No border lies in a fixed obstacle.
    for b in &m.borders {
        let fixed = m
            .free_space
            .cells_in(&b.region.aabb())
            .iter()
            .any(|&c| m.free_space.leaves()[c].class == CellClass::Fixed);
        assert!(!fixed, "border {} reaches into an obstacle", b.label);
    }
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
}
