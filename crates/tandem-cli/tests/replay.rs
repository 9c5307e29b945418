//! `tandem replay`: identical replays, a changed cost model, batches and damaged files.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;
use tandem_replay::{ReplayOptions, replay_file};

fn record(d: &std::path::Path, name: &str, seed: &str) -> std::path::PathBuf {
    let rec = d.join(name);
    sim_run(&rec, &["--seed", seed, "--duration", "30"]);
    rec
}

#[test]
fn same_code_and_config_replays_bit_identical_and_record_twice_is_identical() {
    let d = tmp("replay-identical");
    let a = record(&d, "a.mcap", "7");
    let b = record(&d, "b.mcap", "7");
    let ra = replay_file(&a, &ReplayOptions::default()).unwrap();
    let rb = replay_file(&b, &ReplayOptions::default()).unwrap();
    assert!(ra.bit_identical, "{}", ra.to_markdown());
    assert_eq!(ra.recorded_digest, ra.replayed_digest);
    assert_eq!(
        ra.recorded_digest, rb.recorded_digest,
        "record A == record B (same seed)"
    );
    // replay(A) written out replays identically too.
    let out = d.join("a-replayed.mcap");
    let text = ok(&tandem()
        .args(["replay", "--require-identical", "--out"])
        .arg(&out)
        .arg("--report")
        .arg(d.join("r.json"))
        .arg(&a)
        .output()
        .unwrap());
    assert!(text.contains("Bit-identical"), "{text}");
    let rr = replay_file(&out, &ReplayOptions::default()).unwrap();
    assert_eq!(rr.recorded_digest, ra.recorded_digest);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("r.json")).unwrap()).unwrap();
    assert_eq!(json["bit_identical"], true);
}

#[test]
fn a_changed_cost_model_diverges_at_the_first_plan_with_another_topological_path() {
    let d = tmp("replay-cost");
    let a = record(&d, "a.mcap", "3");
    // Average places now cost as much as very high ones: the holes P4/P7 lose to P5/P8.
    let over = "[planner.cost_model]\ncomplexity = [0.0, 5.0, 1.0, 5.0]\n";
    let rep = replay_file(
        &a,
        &ReplayOptions {
            config_override: Some(tandem_session::ConfigOverride::new("v.toml", over)),
            out: None,
        },
    )
    .unwrap();
    assert!(!rep.bit_identical);
    let (tick, _, topic) = rep.first_divergence().unwrap();
    assert_eq!(
        (tick, topic),
        (0, "/guidance/torsor"),
        "{}",
        rep.to_markdown()
    );
    let topo = rep
        .channels
        .iter()
        .find(|c| c.topic == "/plan/topological")
        .unwrap();
    assert_eq!(topo.first_divergence_tick, Some(0));
    assert_eq!(
        rep.recorded_metrics.topological_paths[0],
        ["P1", "P4", "P3", "P7", "P2"]
    );
    assert_eq!(
        rep.replayed_metrics.topological_paths[0],
        ["P1", "P5", "P3", "P8", "P2"]
    );
    let g = rep
        .channels
        .iter()
        .find(|c| c.topic == "/guidance/torsor")
        .unwrap();
    assert!(g.max_difference.unwrap() > 0.0 && g.rms_difference.unwrap() > 0.0);
    let md = rep.to_markdown();
    assert!(
        md.contains("Diverges") && md.contains("P1→P5→P3→P8→P2"),
        "{md}"
    );
}

#[test]
fn batch_replay_is_the_same_with_one_or_many_threads_and_shards_merge_back() {
    let d = tmp("replay-batch");
    let recs = d.join("recs");
    std::fs::create_dir_all(recs.join("sub")).unwrap();
    record(&recs, "r1.mcap", "1");
    record(&recs, "r2.mcap", "2");
    record(&recs.join("sub"), "r3.mcap", "3");
    let one = ok(&tandem()
        .args(["replay", "--threads", "1"])
        .arg(&recs)
        .output()
        .unwrap());
    let many = ok(&tandem()
        .args(["replay", "--threads", "3"])
        .arg(&recs)
        .output()
        .unwrap());
    assert_eq!(one, many);
    assert_eq!(
        one.lines().count(),
        1 + 3 + 1,
        "header, 3 rows, totals:\n{one}"
    );
    assert!(
        one.lines()
            .last()
            .unwrap()
            .starts_with("TOTAL (3 recordings),3 identical"),
        "{one}"
    );
    let single = d.join("single.csv");
    ok(&tandem()
        .args(["replay"])
        .arg(&recs)
        .arg("--report")
        .arg(&single)
        .output()
        .unwrap());
    let shards = d.join("shards");
    for k in 1..=2 {
        ok(&tandem()
            .args(["replay", "--shard", &format!("{k}/2")])
            .arg(&recs)
            .arg("--report")
            .arg(shards.join("summary.csv"))
            .output()
            .unwrap());
    }
    let merged = d.join("merged.csv");
    ok(&tandem()
        .args(["report", "merge"])
        .arg(&shards)
        .arg("--out")
        .arg(&merged)
        .output()
        .unwrap());
    assert_eq!(
        std::fs::read(&single).unwrap(),
        std::fs::read(&merged).unwrap()
    );
    // A missing shard, and a shard from another config, are refused by name.
    std::fs::remove_file(shards.join("summary.shard-2-of-2.json")).unwrap();
    let o = tandem()
        .args(["report", "merge"])
        .arg(&shards)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("shard 2/2 is missing"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let cfg = d.join("variant.toml");
    std::fs::write(&cfg, "[planner]\ntheta_d = 0.06\n").unwrap();
    ok(&tandem()
        .args(["replay", "--shard", "2/2", "--config"])
        .arg(&cfg)
        .arg(&recs)
        .arg("--report")
        .arg(shards.join("summary.csv"))
        .output()
        .unwrap());
    let o = tandem()
        .args(["report", "merge"])
        .arg(&shards)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("summary.shard-2-of-2.json") && e.contains("config"),
        "{e}"
    );
}

#[test]
fn truncated_bit_flipped_and_foreign_files_get_clear_errors_and_readable_parts_reported() {
    let d = tmp("replay-damaged");
    let a = record(&d, "a.mcap", "4");
    let bytes = std::fs::read(&a).unwrap();
    // Truncated: the readable prefix is replayed and the damage reported.
    let t = d.join("truncated.mcap");
    std::fs::write(&t, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let rep = replay_file(&t, &ReplayOptions::default()).unwrap();
    assert!(
        rep.damage.is_some() && rep.ticks > 0,
        "{}",
        rep.to_markdown()
    );
    assert!(
        rep.bit_identical,
        "what was readable must still replay identically"
    );
    // Bit flips at many places: never a panic; either an error or a report.
    for k in 1..40 {
        let mut b = bytes.clone();
        let at = b.len() * k / 40;
        b[at] ^= 0x5a;
        let f = d.join(format!("flip{k}.mcap"));
        std::fs::write(&f, &b).unwrap();
        match replay_file(&f, &ReplayOptions::default()) {
            Ok(r) => assert!(r.ticks > 0 || r.damage.is_some()),
            Err(e) => assert!(!e.to_string().is_empty()),
        }
    }
    // Foreign files: clear errors from the CLI.
    let png = d.join("image.mcap");
    std::fs::write(&png, b"\x89PNG\r\n\x1a\n0000000000000000").unwrap();
    let o = tandem().arg("replay").arg(&png).output().unwrap();
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("PNG"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let empty = d.join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    let o = tandem().arg("replay").arg(&empty).output().unwrap();
    assert!(!o.status.success() && !String::from_utf8_lossy(&o.stderr).is_empty());
}
