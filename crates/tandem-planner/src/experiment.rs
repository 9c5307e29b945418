//! Repeated planning runs and their aggregation (paper Fig. 10 and Fig. 14), as pure
//! computation: no IO and no clock. Planning time is measured by the caller through a timer
//! callback wrapping each run ([`run_case_timed`]); [`run_case`] records no time.
//! Renderings (CSV, Markdown, SVG bar chart with error bars on a log axis) are returned as
//! strings; the CLI writes the files.

use crate::Result;
use crate::config::PlannerConfig;
use crate::error::PlannerError;
use crate::plan::Plan;
use crate::semantic_planner::{PlanRequest, SemanticPlanner};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::time::Duration;
use tandem_model::{EnvironmentModel, SeededRng};

/// Which planner a case runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlannerKind {
    /// The multilayer planner (semantic + topological + geometric).
    Multilayer,
    /// The RRT-only baseline.
    Rrt,
}

impl PlannerKind {
    /// `multilayer` or `rrt`.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Multilayer => "multilayer",
            PlannerKind::Rrt => "rrt",
        }
    }
}

/// One experimental case: a scene, an object, a planner, N runs.
#[derive(Clone, Debug)]
pub struct ExperimentCase<'a> {
    /// Group label (bars of the same label are drawn side by side), e.g. `env1` or `star`.
    pub label: String,
    /// The scene model.
    pub model: &'a EnvironmentModel,
    /// Name of the object to move.
    pub object: String,
    /// Planner.
    pub kind: PlannerKind,
    /// Number of runs.
    pub runs: u32,
    /// Run `i` uses seed `base_seed + i`.
    pub base_seed: u64,
}

/// One run's outcome.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Run index.
    pub run: u32,
    /// Seed used.
    pub seed: u64,
    /// Plan success.
    pub success: bool,
    /// Random configurations drawn.
    pub random_configurations: u64,
    /// Geometric path length, metres.
    pub path_length: f64,
    /// Planning time measured by the caller, milliseconds.
    pub time_ms: Option<f64>,
}

/// Mean and (sample) standard deviation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Number of values.
    pub n: usize,
    /// Mean (0 when empty).
    pub mean: f64,
    /// Sample standard deviation (n − 1; 0 with fewer than two values).
    pub std: f64,
}

impl Stats {
    /// Stats of `values`.
    pub fn of(values: &[f64]) -> Self {
        let n = values.len();
        if n == 0 {
            return Stats::default();
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let std = if n > 1 {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Stats { n, mean, std }
    }
}

/// The aggregate of one case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    /// Group label.
    pub label: String,
    /// Scene name.
    pub scene: String,
    /// Object name.
    pub object: String,
    /// Planner.
    pub kind: PlannerKind,
    /// Runs.
    pub runs: u32,
    /// Fraction of successful runs.
    pub success_rate: f64,
    /// Random configurations over all runs.
    pub random_configurations: Stats,
    /// Path length over successful runs, metres.
    pub path_length: Stats,
    /// Planning time over all runs, ms (when the caller timed them).
    pub time_ms: Option<Stats>,
    /// Every run.
    pub per_run: Vec<RunResult>,
}

/// Plans once with the given planner and seed.
pub fn run_once(
    model: &EnvironmentModel,
    config: &PlannerConfig,
    object: &str,
    kind: PlannerKind,
    seed: u64,
) -> Result<Plan> {
    let obj = model
        .object(object)
        .ok_or_else(|| PlannerError::UnknownObject(object.to_string()))?;
    let mut rng = SeededRng::new(seed);
    let req = PlanRequest::new(obj);
    match kind {
        PlannerKind::Multilayer => {
            SemanticPlanner::new(model, config.clone())?.plan(&req, &mut rng)
        }
        PlannerKind::Rrt => crate::rrt_only::plan(model, config, &req, &mut rng),
    }
}

/// Runs a case without timing.
pub fn run_case(case: &ExperimentCase<'_>, config: &PlannerConfig) -> Result<CaseResult> {
    let mut untimed = |f: &mut dyn FnMut()| {
        f();
        None
    };
    run_case_inner(case, config, &mut untimed)
}

/// Runs a case; `timer` is called once per run with the run as a closure, must call it exactly
/// once, and returns how long it took (the caller owns the clock), e.g.
/// a closure that reads its own monotonic timer before and after calling `f`.
pub fn run_case_timed(
    case: &ExperimentCase<'_>,
    config: &PlannerConfig,
    timer: &mut dyn FnMut(&mut dyn FnMut()) -> Duration,
) -> Result<CaseResult> {
    let mut timed = |f: &mut dyn FnMut()| Some(timer(f));
    run_case_inner(case, config, &mut timed)
}

fn run_case_inner(
    case: &ExperimentCase<'_>,
    config: &PlannerConfig,
    timer: &mut dyn FnMut(&mut dyn FnMut()) -> Option<Duration>,
) -> Result<CaseResult> {
    let mut per_run = Vec::with_capacity(case.runs as usize);
    for run in 0..case.runs {
        per_run.push(run_one(case, config, run, timer)?);
    }
    Ok(aggregate(case, per_run))
}

/// Runs run number `run` of a case (seed `base_seed + run`); `timer` as in
/// [`run_case_timed`] (return `None` for an untimed run). Runs are independent: a caller may
/// run them on several threads and [`aggregate`] them in run order, which gives the same
/// [`CaseResult`] as [`run_case_timed`] (times aside).
pub fn run_one(
    case: &ExperimentCase<'_>,
    config: &PlannerConfig,
    run: u32,
    timer: &mut dyn FnMut(&mut dyn FnMut()) -> Option<Duration>,
) -> Result<RunResult> {
    let seed = case.base_seed.wrapping_add(u64::from(run));
    let mut out: Option<Result<Plan>> = None;
    let d = timer(&mut || {
        out = Some(run_once(case.model, config, &case.object, case.kind, seed));
    });
    let plan = match out {
        Some(r) => r?,
        None => run_once(case.model, config, &case.object, case.kind, seed)?,
    };
    Ok(RunResult {
        run,
        seed,
        success: plan.success,
        random_configurations: plan.random_configurations,
        path_length: plan.path_length(),
        time_ms: d.map(|d| d.as_secs_f64() * 1e3),
    })
}

/// The statistics of a case from its runs (in run order; `case.runs` is reported as given).
pub fn aggregate(case: &ExperimentCase<'_>, per_run: Vec<RunResult>) -> CaseResult {
    let n = per_run.len().max(1) as f64;
    let rc: Vec<f64> = per_run
        .iter()
        .map(|r| r.random_configurations as f64)
        .collect();
    let pl: Vec<f64> = per_run
        .iter()
        .filter(|r| r.success)
        .map(|r| r.path_length)
        .collect();
    let times: Vec<f64> = per_run.iter().filter_map(|r| r.time_ms).collect();
    CaseResult {
        label: case.label.clone(),
        scene: case.model.scene.name.clone(),
        object: case.object.clone(),
        kind: case.kind,
        runs: case.runs,
        success_rate: per_run.iter().filter(|r| r.success).count() as f64 / n,
        random_configurations: Stats::of(&rc),
        path_length: Stats::of(&pl),
        time_ms: (!times.is_empty()).then(|| Stats::of(&times)),
        per_run,
    }
}

fn time_cells(t: &Option<Stats>) -> (String, String) {
    match t {
        Some(s) => (format!("{:.4}", s.mean), format!("{:.4}", s.std)),
        None => (String::new(), String::new()),
    }
}

/// CSV with one row per case.
pub fn to_csv(results: &[CaseResult]) -> String {
    let mut s = String::from(
        "label,scene,object,planner,runs,success_rate,random_configurations_mean,random_configurations_std,path_length_mean,path_length_std,planning_time_ms_mean,planning_time_ms_std\n",
    );
    for r in results {
        let (tm, ts) = time_cells(&r.time_ms);
        let _ = writeln!(
            s,
            "{},{},{},{},{},{:.4},{:.2},{:.2},{:.4},{:.4},{},{}",
            r.label,
            r.scene,
            r.object,
            r.kind.name(),
            r.runs,
            r.success_rate,
            r.random_configurations.mean,
            r.random_configurations.std,
            r.path_length.mean,
            r.path_length.std,
            tm,
            ts
        );
    }
    s
}

/// A Markdown table with one row per case.
pub fn to_markdown(results: &[CaseResult]) -> String {
    let mut s = String::from(
        "| case | scene | object | planner | runs | success | random configurations (mean ± std) | path length m (mean ± std) | time ms (mean ± std) |\n|---|---|---|---|---:|---:|---:|---:|---:|\n",
    );
    for r in results {
        let time = match &r.time_ms {
            Some(t) => format!("{:.3} ± {:.3}", t.mean, t.std),
            None => "–".to_string(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {:.0}% | {:.1} ± {:.1} | {:.3} ± {:.3} | {} |",
            r.label,
            r.scene,
            r.object,
            r.kind.name(),
            r.runs,
            100.0 * r.success_rate,
            r.random_configurations.mean,
            r.random_configurations.std,
            r.path_length.mean,
            r.path_length.std,
            time
        );
    }
    s
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// An SVG bar chart of the mean number of random configurations per case with ±1 std error
/// bars, on a logarithmic y axis (so both planners fit, as paper Fig. 10 / 14). Cases are
/// grouped by label, one bar per planner kind.
pub fn to_svg(results: &[CaseResult], title: &str) -> String {
    let mut labels: Vec<&str> = Vec::new();
    for r in results {
        if !labels.contains(&r.label.as_str()) {
            labels.push(&r.label);
        }
    }
    let mut kinds: Vec<PlannerKind> = results.iter().map(|r| r.kind).collect();
    kinds.sort();
    kinds.dedup();
    let (w, h) = (120.0 + 110.0 * labels.len().max(1) as f64, 420.0);
    let (left, right, top, bottom) = (70.0, 20.0, 40.0, 70.0);
    let plot_h = h - top - bottom;
    let hi = results
        .iter()
        .map(|r| r.random_configurations.mean + r.random_configurations.std)
        .fold(1.0_f64, f64::max);
    let lo = results
        .iter()
        .map(|r| r.random_configurations.mean)
        .filter(|v| *v > 0.0)
        .fold(hi, f64::min);
    let d_lo = lo.log10().floor().min(0.0);
    let d_hi = hi.log10().ceil().max(d_lo + 1.0);
    let y = |v: f64| {
        let v = v.max(10f64.powf(d_lo));
        top + plot_h * (1.0 - (v.log10() - d_lo) / (d_hi - d_lo))
    };
    let colors = ["#d62728", "#1f77b4", "#2ca02c", "#9467bd"];
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="22" text-anchor="middle" font-size="14">{}</text>"#,
        w / 2.0,
        xml_escape(title)
    );
    let mut d = d_lo as i32;
    while d <= d_hi as i32 {
        let yy = y(10f64.powi(d));
        let _ = writeln!(
            s,
            r##"<line x1="{left}" y1="{yy:.1}" x2="{:.1}" y2="{yy:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" text-anchor="end">1e{d}</text>"##,
            w - right,
            left - 6.0,
            yy + 4.0
        );
        d += 1;
    }
    let _ = writeln!(
        s,
        r#"<line x1="{left}" y1="{top}" x2="{left}" y2="{:.1}" stroke="black"/><line x1="{left}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="black"/>"#,
        top + plot_h,
        top + plot_h,
        w - right,
        top + plot_h
    );
    let _ = writeln!(
        s,
        r#"<text transform="translate(16 {:.1}) rotate(-90)" text-anchor="middle">random configurations (log)</text>"#,
        top + plot_h / 2.0
    );
    let group_w = (w - left - right) / labels.len().max(1) as f64;
    let bar_w = (group_w * 0.7) / kinds.len().max(1) as f64;
    for (gi, label) in labels.iter().enumerate() {
        let gx = left + gi as f64 * group_w + group_w * 0.15;
        for (ki, kind) in kinds.iter().enumerate() {
            let Some(r) = results
                .iter()
                .find(|r| r.label == *label && r.kind == *kind)
            else {
                continue;
            };
            let st = &r.random_configurations;
            let x = gx + ki as f64 * bar_w;
            let yt = y(st.mean);
            let _ = writeln!(
                s,
                r#"<rect x="{x:.1}" y="{yt:.1}" width="{:.1}" height="{:.1}" fill="{}"><title>{} {}: {:.1} ± {:.1}</title></rect>"#,
                bar_w * 0.9,
                (top + plot_h - yt).max(0.0),
                colors[ki % colors.len()],
                xml_escape(label),
                kind.name(),
                st.mean,
                st.std
            );
            let cx = x + bar_w * 0.45;
            let (e1, e2) = (y(st.mean + st.std), y(st.mean - st.std));
            let _ = writeln!(
                s,
                r#"<line x1="{cx:.1}" y1="{e1:.1}" x2="{cx:.1}" y2="{e2:.1}" stroke="black"/><line x1="{:.1}" y1="{e1:.1}" x2="{:.1}" y2="{e1:.1}" stroke="black"/><line x1="{:.1}" y1="{e2:.1}" x2="{:.1}" y2="{e2:.1}" stroke="black"/>"#,
                cx - 4.0,
                cx + 4.0,
                cx - 4.0,
                cx + 4.0
            );
        }
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            gx + group_w * 0.35,
            top + plot_h + 18.0,
            xml_escape(label)
        );
    }
    for (ki, kind) in kinds.iter().enumerate() {
        let lx = left + 10.0 + 130.0 * ki as f64;
        let ly = h - 18.0;
        let _ = writeln!(
            s,
            r#"<rect x="{lx:.1}" y="{:.1}" width="12" height="12" fill="{}"/><text x="{:.1}" y="{ly:.1}">{}</text>"#,
            ly - 10.0,
            colors[ki % colors.len()],
            lx + 16.0,
            kind.name()
        );
    }
    s.push_str("</svg>\n");
    s
}
