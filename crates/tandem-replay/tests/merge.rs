//! `merge_reports` refusals on synthetic shard reports (no replay needed), and the shard a
//! Slurm job array task takes.
#![allow(clippy::unwrap_used, missing_docs)]

use tandem_replay::{MergeError, Shard, ShardReport, SummaryRow, merge_reports};

fn row(index: usize) -> SummaryRow {
    SummaryRow {
        index,
        recording: format!("recs/r{index}.mcap"),
        status: "ok".into(),
        ticks: 100 + index as u64,
        bit_identical: true,
        first_divergence_tick: None,
        goal_recorded: true,
        goal_replayed: true,
        time_to_goal_recorded_s: Some(1.5),
        time_to_goal_replayed_s: Some(1.5),
        replans_recorded: 1,
        replans_replayed: 1,
        random_configurations_recorded: 0,
        random_configurations_replayed: 0,
        max_force_difference_n: 0.0,
        digest: format!("d{index}"),
        error: String::new(),
        closed_loop: None,
    }
}

const LEN: usize = 7;

/// Shard `k` of `n` over a list of `LEN` recordings, as `replay_batch` would report it.
fn shard(k: u32, n: u32) -> (String, ShardReport) {
    let s = Shard::new(k, n).unwrap();
    let rows = s
        .select(&(0..LEN).collect::<Vec<_>>())
        .into_iter()
        .map(|(i, _)| row(i))
        .collect();
    (
        format!("out/summary.shard-{k}-of-{n}.json"),
        ShardReport {
            format: "tandem-shard-report/1".into(),
            tandem_version: "0.1.0".into(),
            list_digest: "list-a".into(),
            list_len: LEN,
            config_digest: "config-a".into(),
            shard: s,
            mode: "open-loop".into(),
            replays: 0,
            rows,
        },
    )
}

fn all(n: u32) -> Vec<(String, ShardReport)> {
    (1..=n).map(|k| shard(k, n)).collect()
}

#[test]
fn complete_shards_in_any_order_merge_into_the_single_machine_rows() {
    let single: Vec<SummaryRow> = (0..LEN).map(row).collect();
    for n in [1, 2, 4, 7, 9] {
        let mut reports = all(n);
        reports.reverse();
        let rows = merge_reports(reports).unwrap();
        assert_eq!(rows, single, "N = {n}");
    }
}

#[test]
fn a_duplicated_shard_is_refused_naming_both_files() {
    let mut reports = all(4);
    let mut copy = shard(3, 4);
    copy.0 = "out/copy-of-summary.shard-3-of-4.json".into();
    reports.push(copy);
    let e = merge_reports(reports).unwrap_err();
    assert!(
        matches!(e, MergeError::Duplicate { k: 3, n: 4, .. }),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(msg.contains("shard 3/4 appears twice"), "{msg}");
    assert!(
        msg.contains("out/summary.shard-3-of-4.json")
            && msg.contains("out/copy-of-summary.shard-3-of-4.json"),
        "{msg}"
    );
}

#[test]
fn a_shard_from_another_tandem_version_is_refused_naming_it() {
    let mut reports = all(4);
    reports[2].1.tandem_version = "0.2.0".into();
    let e = merge_reports(reports).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(e, MergeError::Mismatch { ref what, .. } if what == "Tandem version"),
        "{e:?}"
    );
    assert!(
        msg.contains("out/summary.shard-3-of-4.json") && msg.contains("Tandem version"),
        "{msg}"
    );
    assert!(msg.contains("0.2.0") && msg.contains("0.1.0"), "{msg}");
}

#[test]
fn an_open_loop_shard_does_not_merge_with_closed_loop_ones() {
    let mut reports = all(3);
    for r in &mut reports[1..] {
        r.1.mode = "closed-loop".into();
    }
    let e = merge_reports(reports).unwrap_err();
    assert!(
        matches!(e, MergeError::Mismatch { ref what, .. } if what == "mode"),
        "{e:?}"
    );
    // A shard report written before the mode existed reads as open loop.
    let json = serde_json::to_value(&all(1)[0].1).unwrap();
    let mut old = json.as_object().unwrap().clone();
    old.remove("mode");
    let back: ShardReport = serde_json::from_value(old.into()).unwrap();
    assert_eq!(back.mode, "open-loop");
}

#[test]
fn a_shard_from_another_recording_list_or_config_is_refused_naming_it() {
    let mut reports = all(3);
    reports[1].1.list_digest = "list-b".into();
    let msg = merge_reports(reports).unwrap_err().to_string();
    assert!(
        msg.contains("out/summary.shard-2-of-3.json (recording list)"),
        "{msg}"
    );
    let mut reports = all(3);
    reports[2].1.config_digest = "config-b".into();
    let msg = merge_reports(reports).unwrap_err().to_string();
    assert!(
        msg.contains("out/summary.shard-3-of-3.json (config)"),
        "{msg}"
    );
}

#[test]
fn a_missing_shard_or_another_shard_count_is_refused() {
    let mut reports = all(4);
    reports.remove(1);
    let msg = merge_reports(reports).unwrap_err().to_string();
    assert!(
        msg.contains("shard 2/4 is missing (have 1/4, 3/4, 4/4)"),
        "{msg}"
    );
    let mut reports = all(4);
    reports.push(shard(1, 2));
    let msg = merge_reports(reports).unwrap_err().to_string();
    assert!(
        msg.contains("shard counts differ") && msg.contains("out/summary.shard-1-of-2.json"),
        "{msg}"
    );
    assert!(matches!(
        merge_reports(Vec::new()),
        Err(MergeError::Empty(_))
    ));
}

fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
    move |k| {
        vars.iter()
            .find(|(n, _)| *n == k)
            .map(|(_, v)| v.to_string())
    }
}

#[test]
fn the_slurm_task_environment_gives_the_shard() {
    let s = |vars: &[(&str, &str)]| Shard::from_slurm_env(&env(vars));
    // --array=0-3 and --array=1-4: K is relative to the minimum.
    let zero = [
        ("SLURM_ARRAY_TASK_ID", "0"),
        ("SLURM_ARRAY_TASK_COUNT", "4"),
        ("SLURM_ARRAY_TASK_MIN", "0"),
    ];
    assert_eq!(s(&zero), Ok(Shard { k: 1, n: 4 }));
    let last = [
        ("SLURM_ARRAY_TASK_ID", "4"),
        ("SLURM_ARRAY_TASK_COUNT", "4"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
    ];
    assert_eq!(s(&last), Ok(Shard { k: 4, n: 4 }));
    assert!(
        s(&[])
            .unwrap_err()
            .to_string()
            .contains("SLURM_ARRAY_TASK_ID is not set (is this a Slurm job array task?)")
    );
    // slurm/N: K is the task id itself, so a re-submitted task (--array=3: count 1, min 3)
    // still takes shard 3/4.
    let rerun = [
        ("SLURM_ARRAY_TASK_ID", "3"),
        ("SLURM_ARRAY_TASK_COUNT", "1"),
        ("SLURM_ARRAY_TASK_MIN", "3"),
    ];
    assert_eq!(
        Shard::from_slurm_array_id(&env(&rerun), 4),
        Ok(Shard { k: 3, n: 4 })
    );
    let e = Shard::from_slurm_array_id(&env(&zero), 4)
        .unwrap_err()
        .to_string();
    assert!(e.contains("--array=1-4"), "{e}");
    let e = Shard::from_slurm_array_id(&env(&[("SLURM_ARRAY_TASK_ID", "5")]), 4)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a shard of 1..4"), "{e}");
}
