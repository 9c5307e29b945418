//! Automatic place identification finds the declared places of every paper scene.
//!
//! **Matching criterion.** An identified place `I` matches a declared place `D` when `I` lies
//! inside `D` grown by one octree cell on every side, and the centres of `I` and `D` are
//! within two cells of each other on every axis. (Identified regions are unions of whole
//! cells: for a triangular hole they are the box of the cells inside the triangle, up to two
//! cells short of the apex, so volume overlap alone would be too strict.) The matching must
//! be one-to-one and onto, then borders (as pairs of matched places), graph edges (place and
//! the two borders it joins) and cluttered flags must be the same.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use common::{PAPER_SCENES, build, parse_at, scenes_dir};
use std::collections::BTreeSet;
use tandem_model::Region;
use tandem_model::{BuildOptions, EnvironmentModel, PlaceSource};

fn matches(i: &Region, d: &Region, cell: f64) -> bool {
    let inside =
        (0..3).all(|k| i.min[k] >= d.min[k] - cell - 1e-9 && i.max[k] <= d.max[k] + cell + 1e-9);
    let (ci, cd) = (i.center(), d.center());
    inside && (0..3).all(|k| (ci[k] - cd[k]).abs() <= 2.0 * cell + 1e-9)
}

/// The name of the declared place each identified place matches (by identified id).
fn matching(
    declared: &EnvironmentModel,
    identified: &EnvironmentModel,
    scene: &str,
) -> Vec<String> {
    let cell = declared.free_space.min_cell_size().max();
    let map: Vec<String> = identified
        .places
        .iter()
        .map(|i| {
            let c: Vec<&str> = declared
                .places
                .iter()
                .filter(|d| matches(&i.region, &d.region, cell))
                .map(|d| d.name.as_str())
                .collect();
            assert_eq!(
                c.len(),
                1,
                "{scene}: identified {} {:?} matches {c:?}",
                i.name,
                i.region
            );
            c[0].to_string()
        })
        .collect();
    let distinct: BTreeSet<&String> = map.iter().collect();
    assert_eq!(distinct.len(), map.len(), "{scene}: one-to-one");
    assert_eq!(
        map.len(),
        declared.places.len(),
        "{scene}: same number of places"
    );
    map
}

fn borders(m: &EnvironmentModel, name: &dyn Fn(usize) -> String) -> BTreeSet<(String, String)> {
    m.borders
        .iter()
        .map(|b| {
            let (x, y) = (name(b.places.0.index()), name(b.places.1.index()));
            if x < y { (x, y) } else { (y, x) }
        })
        .collect()
}

fn edges(
    m: &EnvironmentModel,
    name: &dyn Fn(usize) -> String,
) -> BTreeSet<(String, (String, String), (String, String))> {
    let bp = |b: tandem_model::BorderId| {
        let (x, y) = m.border(b).places;
        let (x, y) = (name(x.index()), name(y.index()));
        if x < y { (x, y) } else { (y, x) }
    };
    m.graph
        .edges()
        .iter()
        .map(|e| {
            let (a, b) = (bp(e.from), bp(e.to));
            (name(e.place.index()), a.clone().min(b.clone()), a.max(b))
        })
        .collect()
}

fn agree(declared: &EnvironmentModel, identified: &EnvironmentModel, scene: &str) {
    let map = matching(declared, identified, scene);
    let dname = |i: usize| declared.places[i].name.clone();
    let iname = |i: usize| map[i].clone();
    assert_eq!(
        borders(identified, &iname),
        borders(declared, &dname),
        "{scene}: borders"
    );
    assert_eq!(
        edges(identified, &iname),
        edges(declared, &dname),
        "{scene}: graph edges"
    );
    assert_eq!(
        identified.graph.components().len(),
        declared.graph.components().len()
    );
    for (i, p) in identified.places.iter().enumerate() {
        let d = declared.place_named(&map[i]).unwrap();
        assert_eq!(p.cluttered, d.cluttered, "{scene}: cluttered {}", d.name);
        assert!(!p.declared && d.declared);
        if scene.starts_with("env") {
            // In env1..4 the declared complexities are the clearance rule's own answers.
            assert_eq!(
                p.complexity, d.complexity,
                "{scene}: complexity of {}",
                d.name
            );
        }
    }
}

#[test]
fn identification_agrees_with_declared_places() {
    for scene in PAPER_SCENES {
        let declared = build(scene, PlaceSource::Auto);
        assert!(
            declared.places.iter().all(|p| p.declared),
            "{scene}: uses its declared places"
        );
        let identified = build(scene, PlaceSource::Identify);
        agree(&declared, &identified, scene);
    }
}

/// A scene without `[[places]]` builds, with identified places, and gets the same topology:
/// here, every paper scene with its place declarations cut off.
#[test]
fn scenes_without_places_get_the_same_topology() {
    for scene in PAPER_SCENES {
        let text = common::scene_text(scene);
        let cut = text.find("\n[[places]]").unwrap();
        let bare = &text[..cut + 1];
        let value: toml::Table = toml::from_str(bare).unwrap();
        assert!(!value.contains_key("places"), "{scene}: places removed");
        let path = scenes_dir().join(format!("{scene}_no_places.toml"));
        let s = parse_at(&path, bare).unwrap();
        assert!(s.places.is_empty());
        let bare_model = EnvironmentModel::build(s, &BuildOptions::default()).unwrap();
        let declared = build(scene, PlaceSource::Auto);
        agree(&declared, &bare_model, scene);
    }
}

/// The written example of a scene without places (env1's geometry) builds the same topology.
#[test]
fn the_unlabelled_env1_file_matches_env1() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/env1_no_places.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let env1 = common::scene_text("env1");
    let geometry = |t: &str| {
        t[t.find("[workspace]").unwrap()..]
            .split("\n[[places]]")
            .next()
            .unwrap()
            .trim()
            .to_string()
    };
    assert_eq!(
        geometry(&text),
        geometry(&env1),
        "env1_no_places.toml has env1's geometry"
    );
    let s = common::parse_file(&path).unwrap();
    assert!(s.places.is_empty());
    let m = EnvironmentModel::build(s, &BuildOptions::default()).unwrap();
    assert!(
        m.places
            .iter()
            .all(|p| !p.declared && p.name.starts_with('A'))
    );
    agree(&build("env1", PlaceSource::Auto), &m, "env1");
}

/// A place that touches nothing does not make the scene unusable: it builds, and the model
/// warns about that place where it is declared.
#[test]
fn an_isolated_place_is_a_warning_not_an_error() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes/isolated_place.toml");
    let m = EnvironmentModel::build(common::parse_file(&path).unwrap(), &BuildOptions::default())
        .unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let line = text
        .lines()
        .position(|l| l.contains("# <- warning"))
        .unwrap()
        + 1;
    assert_eq!(m.borders.len(), 1, "P1-P2 only");
    assert_eq!(m.warnings.len(), 1, "{:?}", m.warnings);
    let w = &m.warnings[0];
    assert!(w.contains("place 'P3' has no border"), "{w}");
    assert!(w.contains(&format!("isolated_place.toml:{line}:")), "{w}");
    assert_eq!(m.summary().warnings, m.warnings);
}
