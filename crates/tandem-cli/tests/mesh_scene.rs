//! The shipped mesh scene (`experiments/scenes/housing.toml`: a part extracted from a closed
//! CAD housing) through the whole chain, as a user runs it: check, plan, run and record,
//! replay bit-identical, view (an .rrd the Rerun CLI verifies).
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;

const SCENE: &str = "experiments/scenes/housing.toml";

#[test]
fn the_housing_mesh_scene_checks_plans_runs_replays_bit_identical_and_views() {
    let d = tmp("mesh-scene");
    let check: serde_json::Value = serde_json::from_str(&ok(&tandem()
        .args(["scene", "check", "--json", SCENE])
        .output()
        .unwrap()))
    .unwrap();
    assert!(
        check["octree"]["leaves"]["fixed"].as_u64().unwrap() > 0,
        "the closed housing fills its cells: {}",
        check["octree"]
    );

    let plan: serde_json::Value = serde_json::from_str(&ok(&tandem()
        .args(["plan", "--json", "--object", "part", "--scene", SCENE])
        .output()
        .unwrap()))
    .unwrap();
    assert_eq!(plan["success"], true, "{plan}");

    let rec = d.join("housing.mcap");
    let run = sim_run(&rec, &["--scene", SCENE, "--object", "part"]);
    assert!(run.contains("goal reached"), "{run}");

    let replay = ok(&tandem()
        .args(["replay", "--require-identical"])
        .arg(&rec)
        .output()
        .unwrap());
    assert!(replay.contains("Bit-identical"), "{replay}");

    let rrd = d.join("housing.rrd");
    ok(&tandem()
        .arg("view")
        .arg(&rec)
        .arg("--save")
        .arg(&rrd)
        .output()
        .unwrap());
    assert!(std::fs::metadata(&rrd).unwrap().len() > 0);
    if have(
        "the Rerun CLI",
        std::process::Command::new("rerun").arg("--version"),
    ) {
        let v = std::process::Command::new("rerun")
            .args(["rrd", "verify"])
            .arg(&rrd)
            .output()
            .unwrap();
        assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));
    }
}
