//! The closed-loop batch summary (`tandem replay DIR --closed-loop --report summary.csv`): one
//! CSV row per recording (recorded and counterfactual metrics side by side), and a Markdown
//! summary with, per condition, the mean change of each metric (counterfactual − recorded)
//! and its 95 % confidence interval.
//!
//! The interval is Student's t: `mean ± t(0.975, n − 1) · sd / √n` over the recordings of a
//! condition that have the metric on both sides (time to goal only when both reached it).
//! The t quantiles are `statrs`'s Student-t inverse CDF ([`crate::stats::t975`]).

use crate::ReportError;
use crate::stats::Stats;
use crate::table::{CsvTable, Fixed};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use tandem_replay::{ClosedLoopRow, RowMetrics, SummaryRow};
use tandem_replay::{Intervals, Range};

/// One recording's CSV row.
#[derive(Serialize)]
struct Row<'a> {
    recording: &'a str,
    condition: &'a str,
    participant: &'a str,
    status: &'a str,
    reliable: Option<bool>,
    unreliable_because: String,
    fit_r2: Option<Fixed<4>>,
    goal_recorded: Option<bool>,
    goal_counterfactual: Option<bool>,
    time_to_goal_recorded_s: Option<Fixed<4>>,
    time_to_goal_counterfactual_s: Option<Fixed<4>>,
    path_length_recorded_m: Option<Fixed<4>>,
    path_length_counterfactual_m: Option<Fixed<4>>,
    replans_recorded: Option<u64>,
    replans_counterfactual: Option<u64>,
    mean_alpha_recorded: Option<Fixed<4>>,
    mean_alpha_counterfactual: Option<Fixed<4>>,
    time_exploring_recorded_s: Option<Fixed<4>>,
    time_exploring_counterfactual_s: Option<Fixed<4>>,
    peak_force_recorded_n: Option<Fixed<4>>,
    peak_force_counterfactual_n: Option<Fixed<4>>,
    parted_at_s: Option<Fixed<4>>,
    seeded_runs: Option<usize>,
    seeded_goal_reached: Option<usize>,
    time_to_goal_counterfactual_lo_s: Option<Fixed<4>>,
    time_to_goal_counterfactual_hi_s: Option<Fixed<4>>,
    path_length_counterfactual_lo_m: Option<Fixed<4>>,
    path_length_counterfactual_hi_m: Option<Fixed<4>>,
    time_exploring_counterfactual_lo_s: Option<Fixed<4>>,
    time_exploring_counterfactual_hi_s: Option<Fixed<4>>,
    error: &'a str,
}

impl<'a> Row<'a> {
    fn of(r: &'a SummaryRow) -> Self {
        let c = r.closed_loop.as_ref();
        let (rec, cf) = (c.map(|c| &c.recorded), c.map(|c| &c.counterfactual));
        let f = |m: Option<&RowMetrics>, get: fn(&RowMetrics) -> f64| m.map(|m| Fixed(get(m)));
        let seeded = c.and_then(|c| c.seeded.as_ref());
        let ttg = seeded.and_then(|i| i.time_to_goal_s);
        Row {
            recording: &r.recording,
            condition: c.map_or("", |c| c.condition.as_str()),
            participant: c.map_or("", |c| c.participant.as_str()),
            status: &r.status,
            reliable: c.map(|c| c.reliable),
            unreliable_because: c.map_or(String::new(), |c| c.unreliable_because.join("; ")),
            fit_r2: c.map(|c| Fixed(c.fit_r2)),
            goal_recorded: rec.map(|m| m.goal_reached),
            goal_counterfactual: cf.map(|m| m.goal_reached),
            time_to_goal_recorded_s: rec.and_then(|m| m.time_to_goal_s).map(Fixed),
            time_to_goal_counterfactual_s: cf.and_then(|m| m.time_to_goal_s).map(Fixed),
            path_length_recorded_m: f(rec, |m| m.path_length_m),
            path_length_counterfactual_m: f(cf, |m| m.path_length_m),
            replans_recorded: rec.map(|m| m.replans),
            replans_counterfactual: cf.map(|m| m.replans),
            mean_alpha_recorded: f(rec, |m| m.mean_alpha),
            mean_alpha_counterfactual: f(cf, |m| m.mean_alpha),
            time_exploring_recorded_s: f(rec, |m| m.time_exploring_s),
            time_exploring_counterfactual_s: f(cf, |m| m.time_exploring_s),
            peak_force_recorded_n: f(rec, |m| m.peak_force_n),
            peak_force_counterfactual_n: f(cf, |m| m.peak_force_n),
            parted_at_s: c.and_then(|c| c.parted_at_s).map(Fixed),
            seeded_runs: seeded.map(|i| i.runs),
            seeded_goal_reached: seeded.map(|i| i.goal_reached),
            time_to_goal_counterfactual_lo_s: ttg.map(|r| Fixed(r.lo)),
            time_to_goal_counterfactual_hi_s: ttg.map(|r| Fixed(r.hi)),
            path_length_counterfactual_lo_m: seeded.map(|i| Fixed(i.path_length_m.lo)),
            path_length_counterfactual_hi_m: seeded.map(|i| Fixed(i.path_length_m.hi)),
            time_exploring_counterfactual_lo_s: seeded.map(|i| Fixed(i.time_exploring_s.lo)),
            time_exploring_counterfactual_hi_s: seeded.map(|i| Fixed(i.time_exploring_s.hi)),
            error: &r.error,
        }
    }
}

/// The CSV: one row per recording, by list index.
pub fn counterfactual_csv(rows: &[SummaryRow]) -> Result<String, ReportError> {
    let mut rows: Vec<&SummaryRow> = rows.iter().collect();
    rows.sort_by_key(|r| r.index);
    let header = crate::header_of(&Row::of(&SummaryRow::default()))?;
    let mut table = CsvTable::new(header.split(','))?;
    for r in rows {
        table.row(&Row::of(r))?;
    }
    table.finish()
}

/// Mean change and the half-width of its 95 % interval (`None` with fewer than two values).
fn change(values: &[f64]) -> (Stats, Option<f64>) {
    let s = Stats::of(values);
    let half = s.ci95_half_width();
    (s, half)
}

/// The metrics compared: name, unit, and the value of one side when it is defined.
type Metric = (&'static str, &'static str, fn(&RowMetrics) -> Option<f64>);

const METRICS: [Metric; 6] = [
    ("time to goal", "s", |m| m.time_to_goal_s),
    ("path length", "m", |m| Some(m.path_length_m)),
    ("re-plans", "", |m| Some(m.replans as f64)),
    ("mean α", "", |m| Some(m.mean_alpha)),
    ("time exploring", "s", |m| Some(m.time_exploring_s)),
    ("peak force", "N", |m| Some(m.peak_force_n)),
];

/// The Markdown summary: per condition, goals reached on each side and the mean change of
/// every metric with its 95 % confidence interval.
pub fn counterfactual_markdown(rows: &[SummaryRow]) -> String {
    let mut by_condition: BTreeMap<&str, Vec<&SummaryRow>> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.closed_loop.is_some()) {
        let c = r.closed_loop.as_ref().map_or("", |c| c.condition.as_str());
        by_condition.entry(c).or_default().push(r);
    }
    let failed = rows.iter().filter(|r| r.closed_loop.is_none()).count();
    let mut s = String::from("# Closed-loop counterfactual summary\n\n");
    let _ = writeln!(
        s,
        "{} recordings replayed closed loop, {failed} could not be (see the CSV's error column). Changes are counterfactual − recorded, mean ± 95 % confidence interval (Student's t), over the reliable counterfactuals only: one whose fitted participant does not reproduce its own recording (the CSV's `reliable` column, docs/counterfactual.md) is counted but not a result.\n",
        rows.len() - failed
    );
    for (condition, rs) in by_condition {
        let name = if condition.is_empty() {
            "(no condition label)"
        } else {
            condition
        };
        let all: Vec<_> = rs.iter().filter_map(|r| r.closed_loop.as_ref()).collect();
        let unreliable = all.iter().filter(|c| !c.reliable).count();
        let cl: Vec<_> = all.iter().copied().filter(|c| c.reliable).collect();
        let goals =
            |side: fn(&tandem_replay::ClosedLoopRow) -> bool| cl.iter().filter(|c| side(c)).count();
        let _ = writeln!(
            s,
            "## {name}: {} recordings, goal reached {} recorded / {} counterfactual\n",
            cl.len(),
            goals(|c| c.recorded.goal_reached),
            goals(|c| c.counterfactual.goal_reached)
        );
        if unreliable > 0 {
            let _ = writeln!(
                s,
                "**{unreliable} more UNRELIABLE** (the fit does not reproduce its own recording): left out of this table.\n"
            );
        }
        seeded_line(&mut s, &cl);
        let _ = writeln!(
            s,
            "| metric | n | recorded mean | counterfactual mean | change | 95 % CI |\n|---|---|---|---|---|---|"
        );
        for (metric, unit, get) in METRICS {
            let pairs: Vec<(f64, f64)> = cl
                .iter()
                .filter_map(|c| Some((get(&c.recorded)?, get(&c.counterfactual)?)))
                .collect();
            let diffs: Vec<f64> = pairs.iter().map(|(a, b)| b - a).collect();
            let mean = |v: Vec<f64>| Stats::of(&v).mean;
            let fmt = |x: Option<f64>| {
                x.map_or("-".to_string(), |x| {
                    format!("{x:.3} {unit}").trim_end().to_string()
                })
            };
            let (d, half) = change(&diffs);
            let ci = match (d.mean, half) {
                (Some(m), Some(h)) => format!("[{:.3}, {:.3}]", m - h, m + h),
                _ => "-".to_string(),
            };
            let _ = writeln!(
                s,
                "| {metric} | {} | {} | {} | {} | {ci} |",
                d.n,
                fmt(mean(pairs.iter().map(|p| p.0).collect())),
                fmt(mean(pairs.iter().map(|p| p.1).collect())),
                fmt(d.mean)
            );
        }
        s.push('\n');
    }
    s
}

/// With seeded runs: the mean width of the counterfactual's range over the recordings.
fn seeded_line(s: &mut String, cl: &[&ClosedLoopRow]) {
    let seeded: Vec<&Intervals> = cl.iter().filter_map(|c| c.seeded.as_ref()).collect();
    let Some(first) = seeded.first() else { return };
    let width = |get: fn(&Intervals) -> Option<Range>| {
        let w: Vec<f64> = seeded
            .iter()
            .filter_map(|i| get(i))
            .map(|r| r.hi - r.lo)
            .collect();
        Stats::of(&w)
            .mean
            .map_or("-".to_string(), |m| format!("{m:.3}"))
    };
    let _ = writeln!(
        s,
        "Seeded runs ({} per recording, over the fit's noise and fold parameters): the counterfactual's range is on average {} s wide in time to goal, {} m in path length, {} s in time exploring.\n",
        first.runs,
        width(|i| i.time_to_goal_s),
        width(|i| Some(i.path_length_m)),
        width(|i| Some(i.time_exploring_s)),
    );
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn row(index: usize, condition: &str, ttg: (f64, f64)) -> SummaryRow {
        let m = |t: f64| RowMetrics {
            goal_reached: true,
            time_to_goal_s: Some(t),
            path_length_m: 2.0 * t,
            replans: 1,
            ..RowMetrics::default()
        };
        SummaryRow {
            index,
            recording: format!("r{index}.mcap"),
            status: "ok".into(),
            closed_loop: Some(ClosedLoopRow {
                condition: condition.into(),
                recorded: m(ttg.0),
                counterfactual: m(ttg.1),
                reliable: true,
                ..ClosedLoopRow::default()
            }),
            ..SummaryRow::default()
        }
    }

    #[test]
    fn per_condition_mean_change_with_a_t_interval() {
        // Changes -1, -2, -3: mean -2, sd 1, n 3: half-width t(0.975, 2) / sqrt(3) = 2.484.
        let rows = [
            row(0, "a", (10.0, 9.0)),
            row(1, "a", (10.0, 8.0)),
            row(2, "a", (10.0, 7.0)),
            row(3, "b", (5.0, 6.0)),
        ];
        let md = counterfactual_markdown(&rows);
        assert!(md.contains("## a: 3 recordings"), "{md}");
        assert!(
            md.contains("| time to goal | 3 | 10.000 s | 8.000 s | -2.000 s | [-4.484, 0.484] |"),
            "{md}"
        );
        assert!(md.contains("## b: 1 recordings"), "{md}");
        assert!(
            md.contains("| time to goal | 1 | 5.000 s | 6.000 s | 1.000 s | - |"),
            "{md}"
        );
        let csv = counterfactual_csv(&rows).unwrap();
        assert_eq!(csv.lines().count(), 5);
        assert!(
            csv.lines()
                .nth(1)
                .unwrap()
                .starts_with("r0.mcap,a,,ok,true,,"),
            "{csv}"
        );
    }

    #[test]
    fn unreliable_counterfactuals_are_counted_but_left_out_of_the_changes() {
        let mut bad = row(2, "a", (10.0, 30.0));
        if let Some(c) = bad.closed_loop.as_mut() {
            c.reliable = false;
            c.unreliable_because = vec!["time to goal off by 40 %".into()];
        }
        let rows = [row(0, "a", (10.0, 9.0)), row(1, "a", (10.0, 8.0)), bad];
        let md = counterfactual_markdown(&rows);
        assert!(md.contains("## a: 2 recordings"), "{md}");
        assert!(md.contains("**1 more UNRELIABLE**"), "{md}");
        // The mean change is over the two reliable ones: -1.5 s, not +5.67 s.
        assert!(
            md.contains("| time to goal | 2 | 10.000 s | 8.500 s | -1.500 s |"),
            "{md}"
        );
        let csv = counterfactual_csv(&rows).unwrap();
        let line = csv.lines().nth(3).unwrap();
        assert!(
            line.starts_with("r2.mcap,a,,ok,false,time to goal off by 40 %,"),
            "{csv}"
        );
    }

    #[test]
    fn seeded_ranges_reach_the_csv_and_the_summary() {
        let mut r = row(0, "a", (10.0, 9.0));
        if let Some(c) = r.closed_loop.as_mut() {
            c.seeded = Some(Intervals {
                runs: 4,
                goal_reached: 3,
                time_to_goal_s: Some(Range { lo: 8.5, hi: 9.5 }),
                path_length_m: Range { lo: 17.0, hi: 19.5 },
                time_exploring_s: Range { lo: 0.0, hi: 0.25 },
            });
        }
        let md = counterfactual_markdown(std::slice::from_ref(&r));
        assert!(
            md.contains("Seeded runs (4 per recording")
                && md.contains("1.000 s wide in time to goal, 2.500 m in path length, 0.250 s"),
            "{md}"
        );
        let csv = counterfactual_csv(&[r]).unwrap();
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let values: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
        let get = |k: &str| values[header.iter().position(|h| *h == k).unwrap()];
        assert_eq!(get("seeded_runs"), "4");
        assert_eq!(get("seeded_goal_reached"), "3");
        assert_eq!(get("time_to_goal_counterfactual_lo_s"), "8.5000");
        assert_eq!(get("path_length_counterfactual_hi_m"), "19.5000");
    }
}
