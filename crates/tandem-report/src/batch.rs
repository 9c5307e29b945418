//! The batch replay summary (`tandem replay DIR --report summary.csv`, `tandem report merge`).

use crate::ReportError;
use crate::table::{CsvTable, Fixed};
use serde::Serialize;
use tandem_replay::SummaryRow;

/// The CSV columns, in order.
pub const CSV_HEADER: [&str; 16] = [
    "recording",
    "status",
    "ticks",
    "bit_identical",
    "first_divergence_tick",
    "goal_recorded",
    "goal_replayed",
    "time_to_goal_recorded_s",
    "time_to_goal_replayed_s",
    "replans_recorded",
    "replans_replayed",
    "random_configurations_recorded",
    "random_configurations_replayed",
    "max_force_difference_n",
    "digest",
    "error",
];

/// One recording's CSV row.
#[derive(Serialize)]
struct Row<'a> {
    recording: &'a str,
    status: &'a str,
    ticks: u64,
    bit_identical: bool,
    first_divergence_tick: Option<u64>,
    goal_recorded: bool,
    goal_replayed: bool,
    time_to_goal_recorded_s: Option<Fixed<6>>,
    time_to_goal_replayed_s: Option<Fixed<6>>,
    replans_recorded: u64,
    replans_replayed: u64,
    random_configurations_recorded: u64,
    random_configurations_replayed: u64,
    max_force_difference_n: Fixed<6>,
    digest: &'a str,
    error: &'a str,
}

impl<'a> Row<'a> {
    fn of(r: &'a SummaryRow) -> Self {
        Row {
            recording: &r.recording,
            status: &r.status,
            ticks: r.ticks,
            bit_identical: r.bit_identical,
            first_divergence_tick: r.first_divergence_tick,
            goal_recorded: r.goal_recorded,
            goal_replayed: r.goal_replayed,
            time_to_goal_recorded_s: r.time_to_goal_recorded_s.map(Fixed),
            time_to_goal_replayed_s: r.time_to_goal_replayed_s.map(Fixed),
            replans_recorded: r.replans_recorded,
            replans_replayed: r.replans_replayed,
            random_configurations_recorded: r.random_configurations_recorded,
            random_configurations_replayed: r.random_configurations_replayed,
            max_force_difference_n: Fixed(r.max_force_difference_n),
            digest: &r.digest,
            error: &r.error,
        }
    }
}

/// The totals row: counts, sums and the largest force difference.
fn totals(rows: &[&SummaryRow]) -> [String; 16] {
    let count = |f: &dyn Fn(&SummaryRow) -> bool| rows.iter().filter(|r| f(r)).count();
    let sum = |f: &dyn Fn(&SummaryRow) -> u64| rows.iter().map(|r| f(r)).sum::<u64>();
    let identical = count(&|r| r.bit_identical);
    let force = rows
        .iter()
        .map(|r| r.max_force_difference_n)
        .fold(0.0, f64::max);
    [
        format!("TOTAL ({} recordings)", rows.len()),
        format!(
            "{identical} identical / {} diverged / {} errors",
            count(&|r| r.status == "diverged"),
            count(&|r| r.status == "error")
        ),
        sum(&|r| r.ticks).to_string(),
        identical.to_string(),
        String::new(),
        count(&|r| r.goal_recorded).to_string(),
        count(&|r| r.goal_replayed).to_string(),
        String::new(),
        String::new(),
        sum(&|r| r.replans_recorded).to_string(),
        sum(&|r| r.replans_replayed).to_string(),
        sum(&|r| r.random_configurations_recorded).to_string(),
        sum(&|r| r.random_configurations_replayed).to_string(),
        format!("{force:.6}"),
        String::new(),
        String::new(),
    ]
}

/// The summary CSV: one row per recording (by list index) plus a totals row.
pub fn summary_csv(rows: &[SummaryRow]) -> Result<String, ReportError> {
    let mut rows: Vec<&SummaryRow> = rows.iter().collect();
    rows.sort_by_key(|r| r.index);
    let mut table = CsvTable::new(CSV_HEADER)?;
    for r in &rows {
        table.row(&Row::of(r))?;
    }
    table.record(totals(&rows))?;
    table.finish()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::header_of;

    fn row(index: usize, status: &str) -> SummaryRow {
        SummaryRow {
            index,
            recording: format!("rec, {index}.mcap"),
            status: status.into(),
            ticks: 1000,
            bit_identical: status == "ok",
            first_divergence_tick: (status == "diverged").then_some(17),
            goal_recorded: true,
            goal_replayed: status == "ok",
            time_to_goal_recorded_s: Some(1.25),
            time_to_goal_replayed_s: None,
            replans_recorded: 2,
            replans_replayed: 3,
            random_configurations_recorded: 40,
            random_configurations_replayed: 41,
            max_force_difference_n: 0.5,
            digest: "abc".into(),
            error: if status == "error" {
                "bad \"file\"".into()
            } else {
                String::new()
            },
            closed_loop: None,
        }
    }

    #[test]
    fn rows_by_index_then_the_totals() {
        let csv = summary_csv(&[row(1, "diverged"), row(0, "ok"), row(2, "error")]).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], CSV_HEADER.join(","));
        assert_eq!(lines[0], header_of(&Row::of(&row(0, "ok"))).unwrap());
        assert_eq!(
            lines[1],
            "\"rec, 0.mcap\",ok,1000,true,,true,true,1.250000,,2,3,40,41,0.500000,abc,"
        );
        assert_eq!(
            lines[2],
            "\"rec, 1.mcap\",diverged,1000,false,17,true,false,1.250000,,2,3,40,41,0.500000,abc,"
        );
        assert!(
            lines[3].ends_with(",abc,\"bad \"\"file\"\"\""),
            "{}",
            lines[3]
        );
        assert_eq!(
            lines[4],
            "TOTAL (3 recordings),1 identical / 1 diverged / 1 errors,3000,1,,3,1,,,6,9,120,123,0.500000,,"
        );
    }
}
