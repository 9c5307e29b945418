//! # tandem-report — tables, statistics and charts of Tandem's reports
//!
//! One place for what the experiment runner (`tandem experiment`), the study report
//! (`tandem study report`) and the batch replayer (`tandem replay DIR --report`) write:
//!
//! - [`CsvTable`]: CSV on the `csv` crate, serde rows under an explicit header, numbers as
//!   [`Fixed`] decimals or shortest round-trip [`Num`]s;
//! - [`Stats`]: mean and sample standard deviation; [`MeanCi`] adds the median and the
//!   Student-t 95 % interval, [`Paired`] compares two conditions over the same participants
//!   (paired t-test, Cohen's d_z, Wilcoxon signed-rank; distributions from `statrs`);
//! - [`sig`], [`sig_fixed`], [`Sig`]: numbers with a fixed count of significant digits;
//! - [`BarChart`]: grouped bar charts with ±sd whiskers, dots, units and a legend, as SVG
//!   (plotters' SVG backend, no fonts);
//! - [`experiment_csv`], [`experiment_markdown`], [`experiment_svg`]: the tables and the figure of planning experiments (paper Fig. 10 / 14)
//!   from the planner's results; [`summary_csv`]: the batch replay summary;
//! - [`ompl_logs`]: an experiment's runs as OMPL benchmark logs (for `ompl_benchmark_statistics`
//!   and Planner Arena).
//!
//! Renderings are returned as strings (or a [`ReportError`]); callers write the files.
#![allow(
    clippy::disallowed_methods,
    reason = "report-only statistics and chart layout: nothing here reaches a tick, a plan or a digest (issue 37)"
)]

mod batch;
mod chart;
mod counterfactual;
mod error;
mod experiment;
mod ompl_log;
mod stats;
mod table;

pub use batch::{CSV_HEADER as SUMMARY_CSV_HEADER, summary_csv};
pub use chart::{Bar, BarChart, GroupMean, PairedChart, Subject, YAxis, YScale};
pub use counterfactual::{counterfactual_csv, counterfactual_markdown};
pub use experiment::{
    CSV_HEADER as EXPERIMENT_CSV_HEADER, CaseStats, experiment_csv, experiment_markdown,
    experiment_svg,
};
pub use ompl_log::{
    DATE as OMPL_LOG_DATE, HOST as OMPL_LOG_HOST, OmplExperiment, OmplLog,
    RUN_PROPERTIES as OMPL_RUN_PROPERTIES, ompl_logs, slug as ompl_slug,
};
pub use stats::{
    Interval, MeanCi, Paired, SD_NOISE, Stats, WILCOXON_EXACT_MAX, Wilcoxon, median, t_quantile,
    t_two_sided_p, t975,
};
pub use table::{CsvTable, Fixed, Num, Sig, header_of, p_value, sig, sig_fixed};

pub use error::ReportError;
