//! Table 3 of the paper (object/hole compatibility) computed from the shapes scene's geometry
//! by collision checking (`tandem_model::compatibility`), and its clearance margins.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use common::build;
use nalgebra::Point3;
use parry3d_f64::shape::SharedShape;
use tandem_model::ManipulatedObject;
use tandem_model::PlaceSource;
use tandem_model::Shape;
use tandem_model::{compatibility, passes_through};

/// Columns in the paper's order, by hole shape tag.
const HOLES: [&str; 4] = ["round", "square", "triangular", "pentagonal"];

/// The paper's Table 3: rows circle, square, triangle, pentagon, star.
const TABLE3: [(&str, [bool; 4]); 5] = [
    ("circle", [true, true, false, true]),
    ("square", [true, true, false, true]),
    ("triangle", [false, true, true, true]),
    ("pentagon", [false, false, false, true]),
    ("star", [false, false, false, true]),
];

/// The object scaled by `f` across its axis (local x, y); its length along the axis kept.
fn scaled(o: &ManipulatedObject, f: f64) -> ManipulatedObject {
    let mut s: Shape = o.shape.clone();
    for p in &mut s.parts {
        p.points = p
            .points
            .iter()
            .map(|q| Point3::new(q.x * f, q.y * f, q.z))
            .collect();
        p.shape = match p.shape.as_cylinder() {
            Some(c) => SharedShape::cylinder(c.half_height, c.radius * f),
            None => SharedShape::convex_hull(&p.points).unwrap(),
        };
    }
    s.local_aabb.mins.x *= f;
    s.local_aabb.mins.y *= f;
    s.local_aabb.maxs.x *= f;
    s.local_aabb.maxs.y *= f;
    if let Some(pr) = &mut s.profile {
        for v in pr.iter_mut() {
            v[0] *= f;
            v[1] *= f;
        }
    }
    ManipulatedObject {
        shape: s,
        ..o.clone()
    }
}

fn matrix(m: &tandem_model::EnvironmentModel, scale: f64) -> Vec<(String, [bool; 4])> {
    TABLE3
        .iter()
        .map(|(name, _)| {
            let o = scaled(m.object(name).unwrap(), scale);
            let row = HOLES.map(|h| {
                let p = m
                    .places
                    .iter()
                    .find(|p| p.shape.as_deref() == Some(h))
                    .unwrap();
                passes_through(m, &o, p.id).passes
            });
            (name.to_string(), row)
        })
        .collect()
}

#[test]
fn table3_from_geometry() {
    let m = build("shapes", PlaceSource::Auto);
    let t = std::time::Instant::now();
    let got = matrix(&m, 1.0);
    let want: Vec<(String, [bool; 4])> = TABLE3.iter().map(|(n, r)| (n.to_string(), *r)).collect();
    assert_eq!(got, want, "Table 3");
    // compatibility() lists every shape-tagged place, sorted by id, with the same answers.
    let circle = m.object("circle").unwrap();
    let c = compatibility(&m, circle);
    let tagged: Vec<_> = m
        .places
        .iter()
        .filter(|p| p.shape.is_some())
        .map(|p| p.id)
        .collect();
    assert_eq!(c.iter().map(|x| x.0).collect::<Vec<_>>(), tagged);
    // The reported pose really is free in the middle of the wall, and turned as reported.
    let r = passes_through(
        &m,
        m.object("triangle").unwrap(),
        m.place_named("P6").unwrap().id,
    );
    let pose = r.pose.unwrap();
    assert!(!m.collides_fixed(&m.object("triangle").unwrap().shape, &pose));
    assert!(
        r.rotation_deg.unwrap() > 0.0,
        "the triangle must turn to match the hole"
    );
    for (id, ok) in c {
        let col = HOLES
            .iter()
            .position(|h| m.place(id).shape.as_deref() == Some(*h))
            .unwrap();
        assert_eq!(ok, TABLE3[0].1[col]);
    }
    eprintln!("Table 3 in {:?}", t.elapsed());
}

/// Not knife-edge: every pass still passes with the object 5 % wider, every refusal is still
/// refused with the object 5 % narrower.
#[test]
fn table3_has_clearance_margins() {
    let m = build("shapes", PlaceSource::Auto);
    let wider = matrix(&m, 1.05);
    let narrower = matrix(&m, 0.95);
    for (k, (name, row)) in TABLE3.iter().enumerate() {
        for c in 0..4 {
            if row[c] {
                assert!(
                    wider[k].1[c],
                    "{name} 5 % wider no longer passes {}",
                    HOLES[c]
                );
            } else {
                assert!(!narrower[k].1[c], "{name} 5 % narrower passes {}", HOLES[c]);
            }
        }
    }
}

/// A room is no hole (no wall crosses it): nothing "passes through" it; the gap under the
/// background box wall (no pierced wall) gets its axis from the free line across it.
#[test]
fn rooms_and_free_passages_are_not_holes_of_a_pierced_wall() {
    let m = build("shapes", PlaceSource::Auto);
    let room = m.place_named("P1").unwrap().id;
    let r = passes_through(&m, m.object("circle").unwrap(), room);
    assert!(!r.passes && r.axis.is_none(), "{r:?}");
    // The large passage under the background wall: found by its free axis, and wide enough.
    let p8 = m.place_named("P8").unwrap().id;
    let f = tandem_model::hole_frame(&m, p8).unwrap();
    assert!((f.normal.x.abs() - 1.0).abs() < 1e-9, "{f:?}");
}
