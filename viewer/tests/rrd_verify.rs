//! The saved `.rrd` passes `rerun rrd verify` of the same Rerun version (when the Rerun CLI is
//! on the PATH; required when `CI=true`).
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use std::process::Command;
use tandem_viewer::{Align, Sink, ViewOptions, convert, convert_to_rrd};

#[test]
fn saved_rrd_passes_rerun_rrd_verify() {
    let version = Command::new("rerun").arg("--version").output().ok();
    let Some(version) = version.filter(|o| o.status.success()) else {
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("CI=true but the Rerun CLI is not on the PATH (pip install rerun-sdk==0.36.3)");
        }
        println!("SKIPPED: the Rerun CLI is not on the PATH (pip install rerun-sdk==0.36.3)");
        return;
    };
    let v = String::from_utf8_lossy(&version.stdout);
    assert!(
        v.contains("0.36."),
        "the Rerun CLI must be 0.36.x like the SDK, got {v}"
    );
    let dir = common::tmp_dir("verify");
    let rec = dir.join("fresh.mcap");
    common::record_trial(&rec, 1.5, 3);
    let rrd = dir.join("fresh.rrd");
    let stats = convert_to_rrd(&rec, &rrd, &ViewOptions::default()).unwrap();
    assert!(stats.is_clean(), "{}", stats.summary());
    verify(&rrd);
    // A comparison of two trials, aligned on their first border entry.
    let other = dir.join("other.mcap");
    common::record_labelled(&other, 1.5, 4, &[("condition", "free")]);
    let both = dir.join("both.rrd");
    let opts = ViewOptions {
        align: Align::FirstBorder,
        ..Default::default()
    };
    let stats = convert(&[rec, other], &Sink::Save(both.clone()), &opts).unwrap();
    assert_eq!(stats.sessions.len(), 2);
    verify(&both);
}

fn verify(rrd: &std::path::Path) {
    let out = Command::new("rerun")
        .args(["rrd", "verify"])
        .arg(rrd)
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{text}");
    assert!(
        out.status.success(),
        "rerun rrd verify failed on {}: {text}",
        rrd.display()
    );
}
