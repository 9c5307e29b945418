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
//! - [`experiment`]: the tables and the figure of planning experiments (paper Fig. 10 / 14)
//!   from the planner's results; [`batch`]: the batch replay summary;
//! - [`ompl_log`]: an experiment's runs as OMPL benchmark logs (for `ompl_benchmark_statistics`
//!   and Planner Arena).
//!
//! Renderings are returned as strings (or a [`ReportError`]); callers write the files.
#![allow(
    clippy::disallowed_methods,
    reason = "report-only statistics and chart layout: nothing here reaches a tick, a plan or a digest (issue 37)"
)]

pub mod batch;
pub mod chart;
pub mod counterfactual;
mod error;
pub mod experiment;
pub mod ompl_log;
pub mod stats;
pub mod table;

pub use batch::summary_csv;
pub use chart::{Bar, BarChart, GroupMean, PairedChart, Subject, YAxis, YScale};
pub use counterfactual::{counterfactual_csv, counterfactual_markdown};
pub use error::ReportError;
pub use experiment::{CaseStats, experiment_csv, experiment_markdown, experiment_svg};
pub use ompl_log::{OmplExperiment, OmplLog, ompl_logs};
pub use stats::{Interval, MeanCi, Paired, Stats, Wilcoxon};
pub use table::{CsvTable, Fixed, Num, Sig, header_of, p_value, sig, sig_fixed};
