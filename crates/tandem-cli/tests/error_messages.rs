//! Error messages a user can act on (issue 15's examples), from the real binary: they name
//! the file the fault is in, at the line and column of the offending value, and write each
//! cause once.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use std::path::Path;

/// Runs `tandem args`, expects exit 1, returns standard error.
fn fails(args: &[&std::ffi::OsStr]) -> String {
    let o = tandem().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(1), "{err}");
    err
}

fn golden() -> std::path::PathBuf {
    repo().join("recordings/golden/env1-fig11a.mcap")
}

fn replay_with(d: &Path, name: &str, text: &str) -> String {
    let c = d.join(name);
    std::fs::write(&c, text).unwrap();
    fails(&[
        "replay".as_ref(),
        golden().as_os_str(),
        "--config".as_ref(),
        c.as_os_str(),
    ])
}

#[test]
fn replay_config_errors_name_the_config_file_at_the_value() {
    let d = tmp("errors-config");
    let e = replay_with(&d, "a.toml", "# variant\n[[planner]]\nfoo = 1\n");
    assert!(e.contains("a.toml:2:1: `planner` is a table"), "{e}");
    assert!(e.contains("not [[planner]]"), "{e}");
    assert!(!e.contains("formula"), "lists another table's fields: {e}");
    let e = replay_with(&d, "b.toml", "[planner]\ntheta_d = 0.1\nfoo = 1\n");
    assert!(e.contains("b.toml:3:1: unknown field `foo`"), "{e}");
    let e = replay_with(
        &d,
        "c.toml",
        "rate_hz = 500.0\n[planner.gains]\nd_p = -1.0\n",
    );
    assert!(e.contains("c.toml:3:7:") && e.contains("gains.d_p"), "{e}");
    let e = replay_with(
        &d,
        "d.toml",
        "[trajectory]\nsession_capacity = 4611686018427387904\n",
    );
    assert!(
        e.contains("d.toml:2:20:") && e.contains("session_capacity"),
        "{e}"
    );
    // The recording is named after the fault, as context, not as its place.
    assert!(
        !e.starts_with(&format!("error: {}", golden().display())),
        "{e}"
    );
}

#[test]
fn run_config_errors_point_at_the_value() {
    let d = tmp("errors-run-config");
    let c = d.join("v.toml");
    std::fs::write(&c, "\n[intent]\nfoo = 2\n").unwrap();
    let rec = d.join("r.mcap");
    let e = fails(&[
        "run".as_ref(),
        "--config".as_ref(),
        c.as_os_str(),
        "--duration".as_ref(),
        "0.1".as_ref(),
        "--record".as_ref(),
        rec.as_os_str(),
    ]);
    assert!(e.contains("v.toml:3:1: unknown field `foo`"), "{e}");
}

#[cfg(feature = "viewer")]
#[test]
fn view_writes_each_cause_once() {
    let d = tmp("errors-view");
    let bad = d.join("bad.mcap");
    std::fs::write(&bad, "foo\n").unwrap();
    let out = d.join("x.rrd");
    let e = fails(&[
        "view".as_ref(),
        bad.as_os_str(),
        "--save".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(e.matches("not an MCAP file").count(), 1, "{e}");
    assert_eq!(e.matches("bad.mcap").count(), 1, "{e}");
}

/// Built without Rerun, the commands that need it say so (an error, not a panic).
#[cfg(not(feature = "viewer"))]
#[test]
fn without_the_viewer_feature_view_and_run_view_say_so() {
    let d = tmp("errors-no-viewer");
    let out = d.join("x.rrd");
    let e = fails(&[
        "view".as_ref(),
        "recordings/golden/env1-fig11a.mcap".as_ref(),
        "--save".as_ref(),
        out.as_os_str(),
    ]);
    assert!(e.contains("tandem view needs the Rerun viewer"), "{e}");
    assert!(e.contains("`viewer` feature"), "{e}");
    let rec = d.join("r.mcap");
    let e = fails(&[
        "run".as_ref(),
        "--view".as_ref(),
        "--record".as_ref(),
        rec.as_os_str(),
    ]);
    assert!(
        e.contains("tandem run --view needs the Rerun viewer"),
        "{e}"
    );
    assert!(!rec.exists());
}

#[test]
fn huge_values_print_short_and_configuration_errors_name_the_key_not_a_rust_type() {
    let d = tmp("errors-numbers");
    let e = replay_with(&d, "alpha.toml", "[authority]\nalpha_min = 1e308\n");
    assert!(e.contains("alpha.toml:2:13"), "{e}");
    assert!(
        e.contains("authority.alpha_min must be in (0, 1], got 1e308"),
        "{e}"
    );
    assert!(
        !e.contains("AuthorityConfig") && !e.contains("00000000"),
        "{e}"
    );
    let rec = d.join("x.mcap");
    let e = fails(&[
        "run".as_ref(),
        "--quiet".as_ref(),
        "--rate".as_ref(),
        "1e308".as_ref(),
        "--record".as_ref(),
        rec.as_os_str(),
    ]);
    assert!(
        e.contains("rate_hz must be in [1, 100000], got 1e308"),
        "{e}"
    );
    assert!(e.len() < 200, "{e}");
}

#[test]
fn a_script_naming_an_unknown_border_is_an_error_naming_the_script() {
    let d = tmp("errors-script-border");
    let script = d.join("my-script.toml");
    std::fs::write(
        &script,
        "[[intent]]\nfrom_time = 0.0\nhead_for_border = \"ZZZ\"\n",
    )
    .unwrap();
    let rec = d.join("x.mcap");
    let e = fails(&[
        "run".as_ref(),
        "--quiet".as_ref(),
        "--script".as_ref(),
        script.as_os_str(),
        "--record".as_ref(),
        rec.as_os_str(),
    ]);
    assert!(
        e.contains("my-script.toml: intent 1: the scene has no border 'ZZZ'"),
        "{e}"
    );
}

#[test]
fn a_workspace_of_astronomical_size_is_refused_at_its_line() {
    let d = tmp("errors-huge-workspace");
    let scene = d.join("huge.toml");
    std::fs::write(
        &scene,
        "name = \"huge\"\n[workspace]\nmin = [-1e308, -1e308, -1e308]\nmax = [1e308, 1e308, 1e308]\n\
         [[objects]]\nname = \"cube\"\nshape = { kind = \"box\", half_extents = [0.1, 0.1, 0.1] }\n\
         start = { position = [0.0, 0.0, 0.0] }\ngoal = { position = [1.0, 0.0, 0.0] }\n",
    )
    .unwrap();
    let e = fails(&[
        "plan".as_ref(),
        "--scene".as_ref(),
        scene.as_os_str(),
        "--object".as_ref(),
        "cube".as_ref(),
    ]);
    assert!(e.contains("huge.toml:2:1"), "{e}");
    assert!(
        e.contains("workspace corners must lie within ±1e9 m"),
        "{e}"
    );
    assert!(!e.contains("00000000"), "{e}");
}
