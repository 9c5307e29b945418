//! The tables and the figure of a planning experiment (paper Fig. 10 / 14) from the
//! planner's [`CaseResult`]s: `<name>.csv`, `<name>.md` and `<name>.svg` of `tandem experiment`.

use crate::chart::{Bar, BarChart, YScale};
use crate::table::{CsvTable, Fixed};
use crate::{ReportError, Stats};
use serde::Serialize;
use tandem_planner::experiment::{CaseResult, PlannerKind};

/// The statistics of one case.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CaseStats {
    /// Random configurations over all runs.
    pub random_configurations: Stats,
    /// Path length over the successful runs, metres.
    pub path_length: Stats,
    /// Planning time over all runs, ms (`None` when the runs were not timed).
    pub time_ms: Option<Stats>,
}

impl CaseStats {
    /// The statistics of `r`.
    pub fn of(r: &CaseResult) -> CaseStats {
        let times = r.times_ms();
        CaseStats {
            random_configurations: Stats::of(&r.random_configurations()),
            path_length: Stats::of(&r.path_lengths()),
            time_ms: (!times.is_empty()).then(|| Stats::of(&times)),
        }
    }
}

/// The CSV columns, in order.
pub const CSV_HEADER: [&str; 12] = [
    "label",
    "scene",
    "object",
    "planner",
    "runs",
    "success_rate",
    "random_configurations_mean",
    "random_configurations_std",
    "path_length_mean",
    "path_length_std",
    "planning_time_ms_mean",
    "planning_time_ms_std",
];

/// One CSV row (means and deviations are 0 when undefined; times are empty when untimed).
#[derive(Serialize)]
struct CaseRow<'a> {
    label: &'a str,
    scene: &'a str,
    object: &'a str,
    planner: &'static str,
    runs: u32,
    success_rate: Fixed<4>,
    random_configurations_mean: Fixed<2>,
    random_configurations_std: Fixed<2>,
    path_length_mean: Fixed<4>,
    path_length_std: Fixed<4>,
    planning_time_ms_mean: Option<Fixed<4>>,
    planning_time_ms_std: Option<Fixed<4>>,
}

impl<'a> CaseRow<'a> {
    fn of(r: &'a CaseResult) -> Self {
        let s = CaseStats::of(r);
        CaseRow {
            label: &r.label,
            scene: &r.scene,
            object: &r.object,
            planner: r.kind.name(),
            runs: r.runs,
            success_rate: Fixed(r.success_rate),
            random_configurations_mean: Fixed(s.random_configurations.mean_or_zero()),
            random_configurations_std: Fixed(s.random_configurations.sd_or_zero()),
            path_length_mean: Fixed(s.path_length.mean_or_zero()),
            path_length_std: Fixed(s.path_length.sd_or_zero()),
            planning_time_ms_mean: s.time_ms.map(|t| Fixed(t.mean_or_zero())),
            planning_time_ms_std: s.time_ms.map(|t| Fixed(t.sd_or_zero())),
        }
    }
}

/// CSV with one row per case.
pub fn experiment_csv(results: &[CaseResult]) -> Result<String, ReportError> {
    let mut table = CsvTable::new(CSV_HEADER)?;
    for r in results {
        table.row(&CaseRow::of(r))?;
    }
    table.finish()
}

/// A Markdown table with one row per case.
pub fn experiment_markdown(results: &[CaseResult]) -> String {
    let mut lines = vec![
        "| case | scene | object | planner | runs | success | random configurations (mean ± std) | path length m (mean ± std) | time ms (mean ± std) |".to_string(),
        "|---|---|---|---|---:|---:|---:|---:|---:|".to_string(),
    ];
    for r in results {
        let s = CaseStats::of(r);
        let time = match &s.time_ms {
            Some(t) => format!("{:.3} ± {:.3}", t.mean_or_zero(), t.sd_or_zero()),
            None => "–".to_string(),
        };
        let (rc, pl) = (s.random_configurations, s.path_length);
        lines.push(format!(
            "| {} | {} | {} | {} | {} | {:.0}% | {:.1} ± {:.1} | {:.3} ± {:.3} | {} |",
            r.label,
            r.scene,
            r.object,
            r.kind.name(),
            r.runs,
            100.0 * r.success_rate,
            rc.mean_or_zero(),
            rc.sd_or_zero(),
            pl.mean_or_zero(),
            pl.sd_or_zero(),
            time
        ));
    }
    lines.join("\n") + "\n"
}

/// The bar chart of the mean number of random configurations per case with ±1 sd whiskers,
/// on a logarithmic y axis (so both planners fit, as paper Fig. 10 / 14): cases grouped by
/// label, one bar per planner kind, a legend of the planners.
pub fn experiment_svg(results: &[CaseResult], title: &str) -> Result<String, ReportError> {
    let mut groups: Vec<String> = Vec::new();
    for r in results {
        if !groups.contains(&r.label) {
            groups.push(r.label.clone());
        }
    }
    let mut kinds: Vec<PlannerKind> = results.iter().map(|r| r.kind).collect();
    kinds.sort();
    kinds.dedup();
    let bars = results
        .iter()
        .map(|r| {
            let rc = CaseStats::of(r).random_configurations;
            Bar {
                group: groups.iter().position(|g| *g == r.label).unwrap_or(0),
                series: kinds.iter().position(|k| *k == r.kind).unwrap_or(0),
                mean: Some(rc.mean_or_zero()),
                sd: Some(rc.sd_or_zero()),
                points: Vec::new(),
            }
        })
        .collect();
    let width = (160 + 110 * groups.len().max(1)).max(480) as u32;
    BarChart {
        title: title.to_string(),
        x_label: "case".into(),
        y_label: "random configurations per plan (log)".into(),
        scale: YScale::Log,
        groups,
        series: kinds.iter().map(|k| k.name().to_string()).collect(),
        bars,
        points_label: None,
        size: (width, 420),
    }
    .to_svg()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::header_of;
    use tandem_planner::experiment::RunResult;

    fn case(label: &str, kind: PlannerKind, rc: &[u64], timed: bool) -> CaseResult {
        let per_run: Vec<RunResult> = rc
            .iter()
            .enumerate()
            .map(|(i, &n)| RunResult {
                run: i as u32,
                seed: 100 + i as u64,
                success: n < 1000,
                random_configurations: n,
                path_length: 1.5 + i as f64,
                time_ms: timed.then_some(2.0),
            })
            .collect();
        CaseResult {
            label: label.into(),
            scene: label.into(),
            object: "cube".into(),
            kind,
            runs: rc.len() as u32,
            success_rate: per_run.iter().filter(|r| r.success).count() as f64 / rc.len() as f64,
            per_run,
        }
    }

    fn results() -> Vec<CaseResult> {
        vec![
            case(
                "corridors",
                PlannerKind::Multilayer,
                &[10, 20, 30, 40, 50],
                true,
            ),
            case("corridors", PlannerKind::Rrt, &[900, 5000], false),
        ]
    }

    #[test]
    fn csv_rows_keep_their_columns_and_formats() {
        let csv = experiment_csv(&results()).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], CSV_HEADER.join(","));
        assert_eq!(
            lines[0],
            header_of(&CaseRow::of(&results()[0])).unwrap(),
            "header and row type agree"
        );
        assert_eq!(
            lines[1],
            "corridors,corridors,cube,multilayer,5,1.0000,30.00,15.81,3.5000,1.5811,2.0000,0.0000"
        );
        // One successful run: its length, sd 0; untimed: empty time cells.
        assert_eq!(
            lines[2],
            "corridors,corridors,cube,rrt,2,0.5000,2950.00,2899.14,1.5000,0.0000,,"
        );
        assert_eq!(experiment_csv(&[]).unwrap(), CSV_HEADER.join(",") + "\n");
    }

    #[test]
    fn markdown_has_one_row_per_case() {
        let md = experiment_markdown(&results());
        assert!(md.contains("| corridors | corridors | cube | rrt | 2 | 50% | 2950.0 ± 2899.1 |"));
        assert!(
            md.contains("| 2.000 ± 0.000 |") && md.contains("| – |"),
            "{md}"
        );
    }

    #[test]
    fn the_figure_has_bars_whiskers_a_log_axis_and_a_legend() {
        let svg = experiment_svg(&results(), "Random configurations <test>").unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("Random configurations &lt;test&gt;"), "{svg}");
        for text in [
            "corridors",
            "multilayer",
            "rrt",
            "1e1",
            "1e3",
            "random configurations per plan (log)",
        ] {
            assert!(
                svg.contains(&format!("\n{text}\n</text>")),
                "{text} in {svg}"
            );
        }
        // 2 whiskers of 3 strokes each.
        assert!(svg.matches("<polyline").count() >= 6, "{svg}");
    }
}
