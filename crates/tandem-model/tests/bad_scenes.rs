//! The bad-scene corpus (`tests/bad_scenes/`): every file is rejected with the expected error
//! kind, at the line marked `# <- error` in the file, with the message fragment given in the
//! file's `# expect: Kind | fragment` header. Plus: no input makes the parser or the model
//! builder panic (every truncated prefix of a paper scene, every corpus file).
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use std::path::{Path, PathBuf};
use tandem_model::{BuildOptions, EnvironmentModel};
use tandem_model::{ModelError, Scene};

/// Every file of the corpus: a new bad scene must be listed here, a listed one must exist.
const CORPUS: &[&str] = &[
    "unknown_key",
    "wrong_type",
    "bad_complexity",
    "degenerate_box",
    "degenerate_polygon",
    "missing_mesh",
    "malformed_mesh",
    "start_in_collision",
    "goal_outside_places",
    "goal_outside_workspace",
    "duplicate_name",
    "bad_motion_period",
    "nonconvex_hole",
    "empty",
    "garbage",
    "goal_inside_mesh",
    "mesh_empty",
    "mesh_nan",
    "mesh_tiny_scale",
    "mesh_degenerate",
    "mesh_garbage",
    "shape_missing_field",
    "shape_foreign_field",
    "shape_unknown_kind",
    "position_extra_element",
    "huge_box",
    "name_control_chars",
    "name_too_long",
    "place_region_nan",
    "octree_min_cell_negative",
    "identification_margin_negative",
];

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_scenes")
}

fn parse_and_build(path: &Path, text: &str) -> Result<EnvironmentModel, ModelError> {
    let scene = common::parse_at(path, text)?;
    EnvironmentModel::build(scene, &BuildOptions::default())
}

fn kind(e: &ModelError) -> &'static str {
    match e {
        ModelError::Syntax { .. } => "Syntax",
        ModelError::Invalid { .. } => "Invalid",
        ModelError::Mesh { .. } => "Mesh",
        ModelError::Model { .. } => "Model",
    }
}

/// (kind, fragment, line) expected for a corpus file.
fn expectation(name: &str, text: &str) -> (String, String, usize) {
    if name == "empty" {
        return ("Syntax".into(), "missing field `name`".into(), 1);
    }
    let header = text
        .lines()
        .find_map(|l| l.strip_prefix("# expect: "))
        .unwrap_or_else(|| panic!("{name}: no `# expect:` header"));
    let (k, frag) = header.split_once('|').unwrap();
    let marked: Vec<usize> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| l.contains("# <- error"))
        .map(|(i, _)| i + 1)
        .collect();
    assert_eq!(
        marked.len(),
        1,
        "{name}: exactly one line must be marked `# <- error`"
    );
    (k.trim().to_string(), frag.trim().to_string(), marked[0])
}

#[test]
fn every_bad_scene_is_rejected_where_and_how_expected() {
    let mut on_disk: Vec<String> = std::fs::read_dir(dir())
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "toml").then(|| p.file_stem().unwrap().to_string_lossy().to_string())
        })
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = CORPUS.iter().map(|s| s.to_string()).collect();
    listed.sort();
    assert_eq!(
        on_disk, listed,
        "corpus list and tests/bad_scenes/*.toml differ"
    );

    let mut failures = Vec::new();
    for name in CORPUS {
        let path = dir().join(format!("{name}.toml"));
        let bytes = std::fs::read(&path).unwrap();
        let text = String::from_utf8_lossy(&bytes).to_string();
        let (want_kind, fragment, line) = expectation(name, &text);
        match parse_and_build(&path, &text) {
            Ok(_) => failures.push(format!("{name}: accepted")),
            Err(e) => {
                let msg = e.to_string();
                if kind(&e) != want_kind {
                    failures.push(format!(
                        "{name}: kind {} (want {want_kind}): {msg}",
                        kind(&e)
                    ));
                }
                if msg.chars().any(|c| c.is_control() && c != '\n') {
                    failures.push(format!("{name}: control character in {msg:?}"));
                }
                if msg.chars().count() > tandem_model::MAX_MESSAGE_CHARS + 200 {
                    failures.push(format!("{name}: message of {} chars", msg.len()));
                }
                if !msg.contains(&fragment) {
                    failures.push(format!("{name}: message lacks '{fragment}': {msg}"));
                }
                if e.location().line != line {
                    failures.push(format!(
                        "{name}: line {} (want {line}): {msg}",
                        e.location().line
                    ));
                }
                if e.location().file != format!("{name}.toml") {
                    failures.push(format!("{name}: file {}", e.location().file));
                }
                if !msg.starts_with(&format!("{name}.toml:{}:", e.location().line)) {
                    failures.push(format!(
                        "{name}: message does not start with file:line: {msg}"
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn shape_field_errors_point_at_the_shape_value() {
    // Each kind's fields are checked by serde: a missing or foreign field is a syntax error
    // at the shape's `{`, naming the field; an unknown kind is one at the kind's value.
    for (name, at) in [
        ("shape_missing_field", "{"),
        ("shape_foreign_field", "{"),
        ("shape_unknown_kind", "\"blob\""),
    ] {
        let path = dir().join(format!("{name}.toml"));
        let text = std::fs::read_to_string(&path).unwrap();
        let e = parse_and_build(&path, &text).unwrap_err();
        let (line, line_text) = text
            .lines()
            .enumerate()
            .find(|(_, l)| l.contains("# <- error"))
            .unwrap();
        let column = line_text.find(at).unwrap() + 1;
        assert!(matches!(e, ModelError::Syntax { .. }), "{name}: {e}");
        assert_eq!(
            (e.location().line, e.location().column),
            (line + 1, column),
            "{name}: {e}"
        );
    }
    // The base of these files is good: with the shape fixed, the scene builds.
    let path = dir().join("shape_foreign_field.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    parse_and_build(
        &path,
        &text.replace(", half_extents = [0.25, 0.25, 0.25]", ""),
    )
    .unwrap();
}

#[test]
fn the_corpus_base_is_good_without_its_fault() {
    // The corpus is built on a valid base: removing the fault makes the scene build, so each
    // file tests the one thing it claims to.
    let path = dir().join("duplicate_name.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let fixed = text.replacen(
        "[[obstacles]]  # <- error\nname = \"O1\"",
        "[[obstacles]]\nname = \"O2\"",
        1,
    );
    assert_ne!(fixed, text);
    parse_and_build(&path, &fixed).unwrap();
    let path = dir().join("bad_motion_period.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    parse_and_build(&path, &text.replace("period = -2.0", "period = 2.0")).unwrap();
    // The closed-mesh scene is good with its goal outside the mesh.
    let path = dir().join("goal_inside_mesh.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    parse_and_build(&path, &text.replace("[2.0, 2.5, 2.0]", "[3.5, 3.5, 3.5]")).unwrap();
}

#[test]
fn truncated_paper_scenes_never_panic() {
    for name in ["env1", "shapes"] {
        let path = common::scenes_dir().join(format!("{name}.toml"));
        let text = common::scene_text(name);
        let mut ok = 0usize;
        let mut built = 0usize;
        let mut offsets: Vec<usize> = (0..=text.len())
            .filter(|&i| text.is_char_boundary(i))
            .collect();
        offsets.dedup();
        for (k, &i) in offsets.iter().enumerate() {
            let prefix = &text[..i];
            let parsed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                common::parse_at(&path, prefix)
            }));
            let Ok(parsed) = parsed else {
                panic!("{name}: parser panicked on the first {i} bytes");
            };
            if let Ok(scene) = parsed {
                ok += 1;
                // Building is slower than parsing: build every 50th parsable prefix.
                if k % 50 == 0 || i == text.len() {
                    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        EnvironmentModel::build(scene, &BuildOptions::default())
                    }));
                    assert!(r.is_ok(), "{name}: builder panicked on the first {i} bytes");
                    built += 1;
                }
            }
        }
        assert!(
            ok > 0 && built > 0,
            "{name}: some prefixes (at least the whole file) parse"
        );
    }
}

#[test]
fn odd_inputs_never_panic() {
    let inputs: Vec<Vec<u8>> = vec![
        vec![],
        b"\xff\xfe\x00garbage".to_vec(),
        b"name = 1".to_vec(),
        b"[workspace]\nmin = [0,0,0]\nmax = [1e308, 1e308, 1e308]".to_vec(),
        b"name=\"x\"\n[workspace]\nmin=[0,0,0]\nmax=[1,1,1]\n[octree]\nmin_cell=1e-300".to_vec(),
        b"name=\"x\"\n[workspace]\nmin=[0,0,0]\nmax=[nan,1,1]".to_vec(),
        b"name=\"x\"\n[workspace]\nmin=[0,0,0]\nmax=[1,1,1]\n[[objects]]\nname=\"o\"\nshape={kind=\"prism\",height=0.1,profile={star=1000000000,radius=0.1,inner_radius=0.05}}\nstart={position=[0.5,0.5,0.5]}\ngoal={position=[0.5,0.5,0.5]}".to_vec(),
        b"name=\"x\"\n[workspace]\nmin=[0,0,0]\nmax=[1,1,1]\n[[objects]]\nname=\"o\"\nshape={kind=\"sphere\",radius=0.1}\nstart={position=[0.5,0.5,0.5],rotation_deg=[1e308,0,0]}\ngoal={position=[0.5,0.5,0.5]}".to_vec(),
    ];
    for bytes in inputs {
        let text = String::from_utf8_lossy(&bytes).to_string();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            Scene::parse_str("odd.toml", &text)
                .and_then(|s| EnvironmentModel::build(s, &BuildOptions::default()))
        }));
        assert!(r.is_ok(), "panicked on {text:?}");
    }
}

#[test]
fn counts_and_the_scene_name_are_bounded() {
    use tandem_model::{MAX_NAME_CHARS, MAX_OBJECTS};
    let head = "name = \"x\"\n[workspace]\nmin = [0, 0, 0]\nmax = [4, 4, 4]\n";
    let object = |i: usize| {
        format!(
            "[[objects]]\nname = \"o{i}\"\nshape = {{ kind = \"sphere\", radius = 0.1 }}\n\
             start = {{ position = [1, 1, 1] }}\ngoal = {{ position = [3, 3, 3] }}\n"
        )
    };
    let many: String = (0..=MAX_OBJECTS).map(object).collect();
    let e = Scene::parse_str("many.toml", &format!("{head}{many}")).unwrap_err();
    assert!(e.to_string().contains("at most 1000 objects"), "{e}");
    // Reported at the first entry over the limit.
    let first_over = 5 + 5 * MAX_OBJECTS;
    assert_eq!(e.location().line, first_over, "{e}");

    let long = "n".repeat(MAX_NAME_CHARS + 1);
    let text = format!(
        "{}{}",
        head.replace("\"x\"", &format!("\"{long}\"")),
        object(0)
    );
    let e = Scene::parse_str("long.toml", &text)
        .unwrap_err()
        .to_string();
    assert!(e.contains("at most 128 characters"), "{e}");
    assert!(e.len() < 300, "the long name is cut in the message: {e}");
    let text = format!("{}{}", head.replace("\"x\"", "\"a\\u001b[2Jb\""), object(0));
    let e = Scene::parse_str("ansi.toml", &text)
        .unwrap_err()
        .to_string();
    assert!(!e.contains('\u{1b}') && e.contains("\\u{1b}[2J"), "{e:?}");
}
