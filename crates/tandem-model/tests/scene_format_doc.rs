//! `docs/scene-format.md` checked against the scene types, so that the page cannot drift from
//! the parser.
//!
//! Each key table of the page follows a `<!-- keys: ID -->` marker. For every table id the
//! test has a *fixture*: a valid scene whose last TOML table is the one documented, so a key
//! can be set, replaced or removed there. Against it:
//!
//! * the keys the page lists are exactly those the type accepts (the type's own list, read
//!   from serde's "unknown field, expected one of …" error for a key it does not know);
//! * a key documented as *required* is refused when absent, and any other key of the
//!   fixture is not;
//! * a default written as a TOML literal gives the same scene as the key left out;
//! * a number key whose range is an interval is refused just outside it (and NaN, infinity);
//! * the shape kinds and complexity levels documented are the ones the types accept;
//! * the worked example parses and builds into the model it describes.
#![allow(clippy::unwrap_used, missing_docs)]

use std::collections::{BTreeMap, BTreeSet};
use tandem_model::{BuildOptions, EnvironmentModel, PlaceSource};
use tandem_model::{Complexity, Scene};

/// The page, read from the workspace.
fn doc() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/scene-format.md");
    std::fs::read_to_string(path).unwrap()
}

/// One row of a key table.
#[derive(Clone, Debug)]
struct Row {
    key: String,
    ty: String,
    range: String,
    default: String,
}

/// The key tables of a page: table id → rows, in page order.
fn key_tables(doc: &str) -> BTreeMap<String, Vec<Row>> {
    let mut tables: BTreeMap<String, Vec<Row>> = BTreeMap::new();
    let mut current: Option<String> = None;
    let mut in_table = false;
    for line in doc.lines() {
        if let Some(id) = line
            .strip_prefix("<!-- keys: ")
            .and_then(|l| l.strip_suffix(" -->"))
        {
            assert!(!tables.contains_key(id), "table {id} appears twice");
            tables.insert(id.to_string(), Vec::new());
            current = Some(id.to_string());
            in_table = false;
            continue;
        }
        let Some(id) = current.clone() else { continue };
        if !line.starts_with('|') {
            if in_table {
                current = None;
            }
            continue;
        }
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        let header = !in_table;
        in_table = true;
        if header || cells[0].starts_with("---") {
            continue;
        }
        assert_eq!(
            cells.len(),
            6,
            "table {id}: row of {} cells: {line}",
            cells.len()
        );
        tables.get_mut(&id).unwrap().push(Row {
            key: cells[0].trim_matches('`').to_string(),
            ty: cells[1].to_string(),
            range: cells[3].to_string(),
            default: cells[4].to_string(),
        });
    }
    tables
}

/// The TOML literal of a default cell written as one backticked value (`` `0.0` ``), if it
/// is one; any other cell is prose (`required`, `none`, `4 octree cells`).
fn literal_default(cell: &str) -> Option<String> {
    let inner = cell.strip_prefix('`')?.strip_suffix('`')?;
    if inner.contains('`') {
        return None;
    }
    let parsed: Result<toml::Table, _> = toml::from_str(&format!("v = {inner}"));
    assert!(parsed.is_ok(), "default `{inner}` is not a TOML value");
    Some(inner.to_string())
}

/// The backticked words of `text`.
fn backticked(text: &str) -> BTreeSet<String> {
    text.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

/// A number interval `(a, b]` written at the start of a range cell.
#[derive(Clone, Copy, Debug)]
struct Interval {
    lo: f64,
    lo_closed: bool,
    hi: f64,
    hi_closed: bool,
    /// The interval is the whole range cell.
    pure: bool,
}

impl Interval {
    /// The interval a range cell starts with (`∞` as the upper bound), if it starts with one.
    fn parse(cell: &str) -> Option<Interval> {
        let lo_closed = match cell.chars().next()? {
            '[' => true,
            '(' => false,
            _ => return None,
        };
        let end = cell.find([']', ')'])?;
        let (a, b) = cell[1..end].split_once(',')?;
        let hi = match b.trim() {
            "∞" => f64::INFINITY,
            b => b.parse().ok()?,
        };
        Some(Interval {
            lo: a.trim().parse().ok()?,
            lo_closed,
            hi,
            hi_closed: cell[end..].starts_with(']'),
            pure: cell.len() == end + 1,
        })
    }

    /// True if `v` lies in the interval (∞ excluded).
    fn contains(&self, v: f64) -> bool {
        let above = if self.lo_closed {
            v >= self.lo
        } else {
            v > self.lo
        };
        let below = if self.hi_closed {
            v <= self.hi
        } else {
            v < self.hi
        };
        v.is_finite() && above && below
    }

    /// The values at the closed bounds, just inside the open ones (finite bounds only), as
    /// TOML: the lower one first.
    fn inside(&self, integer: bool) -> Vec<String> {
        let step = |v: f64| {
            if integer {
                1.0
            } else {
                v.abs().max(1.0) * 1e-6
            }
        };
        let num = |v: f64| {
            if integer {
                format!("{}", v as i64)
            } else {
                format!("{v:?}")
            }
        };
        let mut out = vec![num(if self.lo_closed {
            self.lo
        } else {
            self.lo + step(self.lo)
        })];
        if self.hi.is_finite() {
            out.push(num(if self.hi_closed {
                self.hi
            } else {
                self.hi - step(self.hi)
            }));
        }
        out
    }

    /// Values just outside the interval, as TOML (`integer`: whole numbers only).
    fn outside(&self, integer: bool) -> Vec<String> {
        let num = |v: f64| {
            if integer {
                format!("{}", v as i64)
            } else {
                format!("{v:?}")
            }
        };
        let step = |v: f64| {
            if integer {
                1.0
            } else {
                v.abs().max(1.0) * 1e-6
            }
        };
        let mut out = vec![num(if self.lo_closed {
            self.lo - step(self.lo)
        } else {
            self.lo
        })];
        if self.hi.is_finite() {
            out.push(num(if self.hi_closed {
                self.hi + step(self.hi)
            } else {
                self.hi
            }));
        }
        if !integer {
            out.extend(["inf".to_string(), "nan".to_string()]);
        }
        out
    }
}

/// The workspace of every fixture.
const WORKSPACE: &str = "[workspace]\nmin = [0.0, 0.0, 0.0]\nmax = [4.0, 4.0, 4.0]\n";

/// The object of every fixture (its table comes last in the objects fixture).
const OBJECT: &str = r#"name = "cube"
shape = { kind = "box", half_extents = [0.1, 0.1, 0.1] }
start = { position = [0.5, 0.5, 0.5] }
goal = { position = [3.5, 3.5, 3.5] }
"#;

/// The start of every fixture: a name, the workspace and one object.
fn base() -> String {
    format!("name = \"probe\"\n{WORKSPACE}[[objects]]\n{OBJECT}")
}

/// A fixed obstacle whose `[obstacles.shape]` table comes next.
const SHAPED_OBSTACLE: &str =
    "[[obstacles]]\nname = \"o\"\npose = { position = [2.0, 2.0, 2.0] }\n[obstacles.shape]\n";

/// A closed tetrahedron, the mesh every fixture's `file` resolves to.
const TETRAHEDRON: &str =
    "v 0 0 0\nv 0.2 0 0\nv 0 0.2 0\nv 0 0 0.2\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

/// A valid scene whose last table (after `head`) is the one a key table documents.
struct Fixture {
    head: String,
    body: Vec<(&'static str, &'static str)>,
}

impl Fixture {
    fn new(head: impl Into<String>, body: &[(&'static str, &'static str)]) -> Self {
        Fixture {
            head: head.into(),
            body: body.to_vec(),
        }
    }

    /// The scene with `key` set to `value` (replaced or appended), or removed (`None`).
    fn with(&self, key: &str, value: Option<&str>) -> String {
        let mut body: Vec<(&str, &str)> = self
            .body
            .iter()
            .filter(|(k, _)| *k != key)
            .copied()
            .collect();
        if let Some(v) = value {
            match self.body.iter().position(|(k, _)| *k == key) {
                Some(i) => body.insert(i, (key, v)),
                None => body.push((key, v)),
            }
        }
        let lines: String = body.iter().map(|(k, v)| format!("{k} = {v}\n")).collect();
        format!("{}{lines}", self.head)
    }

    /// The fixture's own value of `key`.
    fn value(&self, key: &str) -> Option<&'static str> {
        self.body.iter().find(|(k, _)| *k == key).map(|(_, v)| *v)
    }
}

/// Parses a scene, every mesh file being [`TETRAHEDRON`].
fn parse(text: &str) -> Result<Scene, String> {
    Scene::parse("probe.toml", text, &mut |_| {
        Ok(TETRAHEDRON.as_bytes().to_vec())
    })
    .map_err(|e| e.to_string())
}

/// The parsed scene, less what depends on the text itself (source, digest).
fn canonical(text: &str) -> String {
    let mut s = parse(text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    s.source.clear();
    s.digest.clear();
    format!("{s:?}")
}

/// The fixture of every documented table.
fn fixtures() -> BTreeMap<&'static str, Fixture> {
    let base = base();
    let obstacle = |rest: &str| format!("{base}{SHAPED_OBSTACLE}{rest}");
    let box_shape = "{ kind = \"box\", half_extents = [0.1, 0.1, 0.1] }";
    BTreeMap::from([
        (
            "scene",
            Fixture::new(
                "",
                &[
                    ("name", "\"probe\""),
                    (
                        "workspace",
                        "{ min = [0.0, 0.0, 0.0], max = [4.0, 4.0, 4.0] }",
                    ),
                    (
                        "objects",
                        "[{ name = \"cube\", shape = { kind = \"box\", half_extents = [0.1, 0.1, 0.1] }, start = { position = [0.5, 0.5, 0.5] }, goal = { position = [3.5, 3.5, 3.5] } }]",
                    ),
                ],
            ),
        ),
        (
            "workspace",
            Fixture::new(
                format!("name = \"probe\"\n[[objects]]\n{OBJECT}[workspace]\n"),
                &[("min", "[0.0, 0.0, 0.0]"), ("max", "[4.0, 4.0, 4.0]")],
            ),
        ),
        (
            "octree",
            Fixture::new(format!("{base}[octree]\n"), &[("min_cell", "0.25")]),
        ),
        (
            "identification",
            Fixture::new(
                format!("{base}[identification]\n"),
                &[("margin", "0.5"), ("min_extent", "0.375")],
            ),
        ),
        (
            "obstacles",
            Fixture::new(
                format!("{base}[[obstacles]]\n"),
                &[
                    ("name", "\"o\""),
                    ("shape", box_shape),
                    ("pose", "{ position = [2.0, 2.0, 2.0] }"),
                ],
            ),
        ),
        (
            "motion",
            Fixture::new(
                format!(
                    "{base}[[obstacles]]\nname = \"o\"\nshape = {box_shape}\npose = {{ position = [2.0, 2.0, 2.0] }}\n[obstacles.motion]\n"
                ),
                &[
                    ("kind", "\"back_and_forth\""),
                    ("to", "{ position = [2.0, 3.0, 2.0] }"),
                    ("period", "4.0"),
                    ("phase", "0.25"),
                ],
            ),
        ),
        (
            "objects",
            Fixture::new(
                format!("name = \"probe\"\n{WORKSPACE}[[objects]]\n"),
                &[
                    ("name", "\"cube\""),
                    ("shape", box_shape),
                    ("shape_tag", "\"square\""),
                    ("start", "{ position = [0.5, 0.5, 0.5] }"),
                    ("goal", "{ position = [3.5, 3.5, 3.5] }"),
                ],
            ),
        ),
        (
            "places",
            Fixture::new(
                format!("{base}[[places]]\n"),
                &[
                    ("name", "\"P1\""),
                    ("region", "{ min = [0.0, 0.0, 0.0], max = [4.0, 4.0, 4.0] }"),
                    ("complexity", "\"low\""),
                    ("shape", "\"square\""),
                ],
            ),
        ),
        (
            "pose",
            Fixture::new(
                format!(
                    "{base}[[obstacles]]\nname = \"o\"\nshape = {box_shape}\n[obstacles.pose]\n"
                ),
                &[
                    ("position", "[2.0, 2.0, 2.0]"),
                    ("rotation_deg", "[0.0, 0.0, 45.0]"),
                ],
            ),
        ),
        (
            "region",
            Fixture::new(
                format!("{base}[[places]]\nname = \"P1\"\ncomplexity = \"low\"\n[places.region]\n"),
                &[("min", "[0.0, 0.0, 0.0]"), ("max", "[4.0, 4.0, 4.0]")],
            ),
        ),
        (
            "shape(box)",
            Fixture::new(
                obstacle(""),
                &[("kind", "\"box\""), ("half_extents", "[0.1, 0.2, 0.3]")],
            ),
        ),
        (
            "shape(sphere)",
            Fixture::new(obstacle(""), &[("kind", "\"sphere\""), ("radius", "0.2")]),
        ),
        (
            "shape(cylinder)",
            Fixture::new(
                obstacle(""),
                &[
                    ("kind", "\"cylinder\""),
                    ("radius", "0.2"),
                    ("half_height", "0.3"),
                ],
            ),
        ),
        (
            "shape(prism)",
            Fixture::new(
                obstacle(""),
                &[
                    ("kind", "\"prism\""),
                    ("profile", "{ star = 5, radius = 0.3, inner_radius = 0.1 }"),
                    ("height", "0.2"),
                ],
            ),
        ),
        (
            "shape(convex)",
            Fixture::new(
                obstacle(""),
                &[
                    ("kind", "\"convex\""),
                    (
                        "points",
                        "[[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.2]]",
                    ),
                ],
            ),
        ),
        (
            "shape(mesh)",
            Fixture::new(
                obstacle(""),
                &[
                    ("kind", "\"mesh\""),
                    ("file", "\"tet.obj\""),
                    ("scale", "2.0"),
                ],
            ),
        ),
        (
            "shape(pierced_wall)",
            Fixture::new(
                obstacle(""),
                &[
                    ("kind", "\"pierced_wall\""),
                    ("size", "[1.0, 1.0]"),
                    ("thickness", "0.1"),
                    (
                        "holes",
                        "[{ center = [0.0, 0.0], profile = { regular = 4, radius = 0.2 } }]",
                    ),
                ],
            ),
        ),
        (
            "hole",
            Fixture::new(
                obstacle(
                    "kind = \"pierced_wall\"\nsize = [1.0, 1.0]\nthickness = 0.1\n[[obstacles.shape.holes]]\n",
                ),
                &[
                    ("name", "\"door\""),
                    ("center", "[0.1, 0.0]"),
                    ("profile", "{ regular = 4, radius = 0.2 }"),
                ],
            ),
        ),
        (
            "profile",
            Fixture::new(
                obstacle("kind = \"prism\"\nheight = 0.2\n[obstacles.shape.profile]\n"),
                &[
                    ("circle", "true"),
                    ("radius", "0.3"),
                    ("segments", "16"),
                    ("rotation_deg", "10.0"),
                ],
            ),
        ),
    ])
}

/// The keys the type behind `fixture`'s last table accepts, from serde's error for an
/// unknown one (a shape's `kind` tag is not in serde's list: it is added).
fn accepted_keys(id: &str, fixture: &Fixture) -> BTreeSet<String> {
    let text = fixture.with("zzz_unknown", Some("0"));
    let e = parse(&text).expect_err("an unknown key is refused");
    assert!(e.contains("unknown field `zzz_unknown`"), "{id}: {e}");
    let expected = e.split_once("expected").map(|(_, l)| l).unwrap_or("");
    let mut keys = backticked(expected);
    if id.starts_with("shape(") {
        keys.insert("kind".to_string());
    }
    keys
}

#[test]
fn every_fixture_parses_and_every_table_has_one() {
    let tables = key_tables(&doc());
    let fixtures = fixtures();
    let documented: BTreeSet<&str> = tables.keys().map(String::as_str).collect();
    let fixed: BTreeSet<&str> = fixtures.keys().copied().collect();
    assert_eq!(
        documented, fixed,
        "key tables of the page vs fixtures of this test"
    );
    for (id, f) in &fixtures {
        parse(&f.with("", None)).unwrap_or_else(|e| panic!("fixture {id}: {e}"));
    }
}

#[test]
fn each_table_lists_exactly_the_keys_its_type_accepts() {
    let tables = key_tables(&doc());
    for (id, fixture) in fixtures() {
        let documented: BTreeSet<String> = tables[id].iter().map(|r| r.key.clone()).collect();
        assert_eq!(
            documented,
            accepted_keys(id, &fixture),
            "docs/scene-format.md, table `{id}`: documented keys vs the keys the type accepts"
        );
    }
}

#[test]
fn required_keys_are_refused_when_absent_and_optional_ones_are_not() {
    let tables = key_tables(&doc());
    for (id, fixture) in fixtures() {
        for row in &tables[id] {
            let required = row.default == "required";
            let optional =
                row.default.starts_with("none") || literal_default(&row.default).is_some();
            if !required && !optional {
                continue; // prose: needed or not depending on other keys
            }
            if required {
                assert!(
                    fixture.value(&row.key).is_some(),
                    "fixture {id} lacks required `{}`",
                    row.key
                );
            } else if fixture.value(&row.key).is_none() {
                continue;
            }
            let without = parse(&fixture.with(&row.key, None));
            assert_eq!(
                without.is_err(),
                required,
                "table `{id}`, key `{}` documented as {}: {without:?}",
                row.key,
                if required { "required" } else { "optional" }
            );
        }
    }
}

#[test]
fn literal_defaults_give_the_same_scene_as_the_key_left_out() {
    let tables = key_tables(&doc());
    let fixtures = fixtures();
    let mut checked = 0;
    for (id, rows) in &tables {
        for row in rows {
            let Some(default) = literal_default(&row.default) else {
                continue;
            };
            let f = &fixtures[id.as_str()];
            assert_eq!(
                canonical(&f.with(&row.key, Some(&default))),
                canonical(&f.with(&row.key, None)),
                "table `{id}`: `{} = {default}` is not the default",
                row.key
            );
            checked += 1;
        }
    }
    assert!(checked >= 8, "only {checked} literal defaults found");
}

#[test]
fn values_outside_a_documented_interval_are_refused() {
    let tables = key_tables(&doc());
    let mut checked = 0;
    for (id, fixture) in fixtures() {
        for row in &tables[id] {
            let (Some(range), Some(own)) = (Interval::parse(&row.range), fixture.value(&row.key))
            else {
                continue;
            };
            let integer = row.ty == "integer";
            assert!(
                integer || row.ty == "number",
                "table `{id}`, `{}`: an interval for a {}",
                row.key,
                row.ty
            );
            assert!(
                range.contains(own.parse().unwrap()),
                "fixture {id}: `{} = {own}` is outside {}",
                row.key,
                row.range
            );
            for v in range.outside(integer) {
                let r = parse(&fixture.with(&row.key, Some(&v)));
                assert!(
                    r.is_err(),
                    "table `{id}`: `{} = {v}` is accepted, outside {}",
                    row.key,
                    row.range
                );
                checked += 1;
            }
            if range.pure {
                // The lower bound only: a shape as large as the upper one meets the fixture's
                // object or loses the precision its hull needs, refused for another reason.
                let v = &range.inside(integer)[0];
                let r = parse(&fixture.with(&row.key, Some(v)));
                assert!(
                    r.is_ok(),
                    "table `{id}`: `{} = {v}` is refused, inside {}: {r:?}",
                    row.key,
                    row.range
                );
                checked += 1;
            }
            if let Some(d) = literal_default(&row.default) {
                assert!(
                    range.contains(d.parse().unwrap()),
                    "table `{id}`, `{}`: default outside {}",
                    row.key,
                    row.range
                );
            }
        }
    }
    assert!(checked >= 30, "only {checked} probes");
}

#[test]
fn shape_kinds_and_complexities_are_the_ones_the_types_accept() {
    let tables = key_tables(&doc());
    let fixtures = fixtures();
    let e = parse(&fixtures["shape(box)"].with("kind", Some("\"zzz\""))).unwrap_err();
    let kinds = backticked(e.split_once("expected").unwrap().1);
    let documented: BTreeSet<String> = (tables.keys())
        .filter_map(|id| id.strip_prefix("shape(")?.strip_suffix(')'))
        .map(str::to_string)
        .collect();
    assert_eq!(documented, kinds, "shape kinds: {e}");
    let row = tables["places"]
        .iter()
        .find(|r| r.key == "complexity")
        .unwrap();
    let levels: BTreeSet<String> = Complexity::ALL
        .iter()
        .map(|c| {
            serde_json::to_value(c)
                .unwrap()
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect();
    assert_eq!(backticked(&row.range), levels, "complexity levels");
}

/// The first TOML block after the heading `heading`.
fn toml_block_after(doc: &str, heading: &str) -> String {
    let rest = doc.split_once(heading).unwrap().1;
    let start = rest.split_once("```toml\n").unwrap().1;
    start.split_once("```").unwrap().0.to_string()
}

#[test]
fn the_worked_example_builds_the_model_it_describes() {
    let text = toml_block_after(&doc(), "## A worked example");
    let scene = Scene::parse_str("doorway.toml", &text).unwrap();
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let model = EnvironmentModel::build(scene.clone(), &BuildOptions::default()).unwrap();
    let names: Vec<&str> = model.places.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["P1", "P2", "P3"]);
    let cluttered: Vec<bool> = model.places.iter().map(|p| p.cluttered).collect();
    assert_eq!(cluttered, [false, false, true], "the cart clutters P3 only");
    assert_eq!(model.borders.len(), 2, "P1-P2 and P2-P3");
    let identified = EnvironmentModel::build(
        scene,
        &BuildOptions {
            places: PlaceSource::Identify,
        },
    )
    .unwrap();
    let door = identified.places_containing(&[2.0, 1.0, 0.5]);
    assert_eq!(door.len(), 1, "one identified place holds the doorway");
    let p = &identified.places[door[0].0 as usize];
    assert_eq!(
        p.complexity,
        Complexity::High,
        "the doorway, as the page says"
    );
    assert!(identified.places_containing(&[0.5, 1.0, 0.5]).len() == 1);
    assert!(identified.places_containing(&[3.5, 1.0, 0.5]).len() == 1);
}
