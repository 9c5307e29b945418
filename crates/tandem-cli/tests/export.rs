//! `tandem export` through the binary: a recorded trial to CSV and Parquet (one row per
//! tick of `tandem info`), a folder as one dataset, a damaged recording (exit 1, the rows
//! before the damage kept), bad input.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;
use common::*;

/// The ticks of a recording, read back by the session reader.
fn ticks(rec: &std::path::Path) -> u64 {
    let mut r = tandem_recording::SessionReader::open(rec).unwrap();
    let mut n = 0;
    while r.next_tick().unwrap().is_some() {
        n += 1;
    }
    n
}

#[test]
fn export_writes_one_row_per_tick_and_reports_damage() {
    let d = tmp("export");
    let rec = d.join("study/P01/trial.mcap");
    std::fs::create_dir_all(rec.parent().unwrap()).unwrap();
    sim_run(&rec, &["--duration", "0.5", "--label", "participant=P01"]);
    let n = ticks(&rec);
    assert_eq!(n, 501);

    let text = ok(&tandem()
        .args(["export", "--format", "csv", "--out"])
        .arg(&d)
        .arg(&rec)
        .output()
        .unwrap());
    assert!(text.contains(&format!("({n} rows)")), "{text}");
    let csv = std::fs::read_to_string(d.join("trial.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("recording,status,device,participant,tick,time,rejected"),
        "{header}"
    );
    assert_eq!(lines.count() as u64, n);

    // A folder: the mirrored layout under DIR/export by default.
    let text = ok(&tandem()
        .args(["export", "--format", "parquet"])
        .arg(d.join("study"))
        .output()
        .unwrap());
    assert!(text.contains("1 of 1 recordings exported"), "{text}");
    assert!(d.join("study/export/P01/trial.parquet").is_file());

    // Cut in the middle: the readable rows are written, the exit code says it failed.
    let bytes = std::fs::read(&rec).unwrap();
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let o = tandem()
        .args(["export", "--format", "csv"])
        .arg(&cut)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("cut.mcap: damaged after"), "{err}");
    let rows = std::fs::read_to_string(d.join("cut.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert!(rows > 0 && (rows as u64) < n, "{rows}");
    assert!(err.contains(&format!("{rows} rows")), "{err}");

    let o = tandem()
        .args(["export", "--format", "xlsx"])
        .arg(&rec)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(2),
        "an unknown format is a usage error"
    );
    let o = tandem()
        .args(["export", "--format", "csv"])
        .arg(d.join("missing.mcap"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.mcap"));
}
