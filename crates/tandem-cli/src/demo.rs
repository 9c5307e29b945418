//! The demo the README's first command runs: a simulated trial in the built-in default scene
//! (the paper's environment 1, with the Fig. 11 a operator script), recorded to MCAP,
//! replayed bit-identical, and converted to a Rerun file.

use crate::run;
use anyhow::{Result, bail};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use tandem_replay::{ReplayOptions, replay_file};
use tandem_runner::{DeviceSpec, RunSpec};
use tandem_session::OperatorScript;

/// The built-in operator script of the demo (Fig. 11 a: the user prefers the narrow passage).
pub const DEMO_SCRIPT: &str =
    include_str!("../../../experiments/scripts/env1-fig11a-narrow-passage.toml");

/// Runs the demo, writing into `dir`.
pub fn demo(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let rec = dir.join("demo.mcap");
    let stop = AtomicBool::new(false);
    println!(
        "1/3 simulating a trial in the paper's environment 1 (operator heads for the narrow passage) …"
    );
    let (scene, model) = run::load_scene(None)?;
    let spec = RunSpec {
        scene,
        model,
        object: "cube".into(),
        seed: 1,
        config: run::config_with(None, None)?,
        device: DeviceSpec::Sim {
            script: OperatorScript::parse("env1-fig11a-narrow-passage.toml", DEMO_SCRIPT)?,
            realtime: false,
        },
        duration_s: 60.0,
        record: rec.clone(),
        labels: BTreeMap::from([("demo".to_string(), "true".to_string())]),
        build: run::build_stamp(),
        status: false,
    };
    let r = run::execute(spec, None, &stop)?;
    println!(
        "    recorded {} ticks, {:.2} s of session time, goal {}, {} plans -> {}",
        r.ticks,
        r.duration_s,
        if r.goal_reached {
            "reached"
        } else {
            "NOT reached"
        },
        r.plans,
        rec.display()
    );
    println!("2/3 replaying the recording against the planner stack …");
    let replayed = dir.join("demo-replayed.mcap");
    let report = replay_file(
        &rec,
        &ReplayOptions {
            config_override: None,
            out: Some(replayed.clone()),
        },
    )?;
    let md = dir.join("demo-replay-report.md");
    std::fs::write(&md, report.to_markdown())?;
    if !report.bit_identical {
        bail!(
            "the replay diverged from the recording: see {}",
            md.display()
        );
    }
    println!(
        "    bit-identical over {} ticks (digest {}) -> {}, report {}",
        report.ticks,
        &report.replayed_digest[..16],
        replayed.display(),
        md.display()
    );
    rerun_file(dir, &rec)
}

/// The demo's third step: the recording converted to a Rerun file.
#[cfg(feature = "viewer")]
fn rerun_file(dir: &Path, rec: &Path) -> Result<()> {
    println!("3/3 converting to a Rerun file …");
    let rrd = dir.join("demo.rrd");
    let stats = tandem_viewer::convert_to_rrd(rec, &rrd, &tandem_viewer::ViewOptions::default())?;
    println!(
        "    {} ticks, {} logged at {} Hz -> {} (open it with `rerun {}`; install: pip install rerun-sdk==0.36.3)",
        stats.sessions.iter().map(|s| s.ticks_read).sum::<u64>(),
        stats.sessions.iter().map(|s| s.ticks_logged).sum::<u64>(),
        tandem_viewer::DEFAULT_VIEW_RATE_HZ,
        rrd.display(),
        rrd.display()
    );
    Ok(())
}

/// Without the `viewer` feature the demo stops after the replay, saying why.
#[cfg(not(feature = "viewer"))]
fn rerun_file(_: &Path, _: &Path) -> Result<()> {
    println!("3/3 skipped: this tandem was built without the Rerun viewer (the `viewer` feature)");
    Ok(())
}
