//! `tandem plan` and `tandem experiment`.

use crate::scene_io;
use anyhow::{Context, Result, bail};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};
use std::time::Instant;
use tandem_model::{EnvironmentModel, SeededRng};
use tandem_planner::experiment::{self, ExperimentCase, PlannerKind};
use tandem_planner::{Plan, PlanRequest, PlannerConfig, PlannerError, SemanticPlanner};

/// What `tandem plan --json` prints.
#[derive(serde::Serialize)]
pub struct PlanOut<'a> {
    /// Planner used.
    pub planner: &'a str,
    /// Topological path: alternating place and border names.
    pub topological_path: Vec<String>,
    /// Steps with strategies and reasons.
    pub steps: &'a [tandem_planner::PlannedStep],
    /// Milestones.
    pub milestones: &'a [tandem_planner::Milestone],
    /// Random configurations drawn.
    pub random_configurations: u64,
    /// Wall-clock planning time, ms.
    pub planning_time_ms: f64,
    /// Complete and collision-free.
    pub success: bool,
    /// Path cost (eq. 2).
    pub cost: f64,
    /// Geometric path length, m.
    pub path_length_m: f64,
}

/// `tandem plan`: the text, and whether a path was found.
pub fn plan_cmd(
    scene: Option<&Path>,
    object: &str,
    seed: u64,
    planner: PlannerKind,
    fit_aware: bool,
    json: bool,
) -> Result<(String, bool)> {
    let scene = match scene {
        Some(p) => scene_io::load_scene(p)?,
        None => scene_io::default_scene()?,
    };
    let model = scene_io::build_model(scene)?;
    let obj = model.object(object).ok_or_else(|| {
        anyhow::anyhow!(
            "scene '{}' has no object '{object}' (objects: {})",
            model.scene.name,
            model
                .scene
                .objects
                .iter()
                .map(|o| o.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )
    })?;
    let cfg = PlannerConfig {
        fit_aware,
        ..PlannerConfig::default()
    };
    let mut rng = SeededRng::new(seed);
    let t0 = Instant::now();
    let planned = match planner {
        PlannerKind::Multilayer => {
            SemanticPlanner::new(&model, cfg.clone())?.plan(&PlanRequest::new(obj), &mut rng)
        }
        PlannerKind::Rrt => {
            tandem_planner::rrt_only::plan(&model, &cfg, &PlanRequest::new(obj), &mut rng)
        }
    };
    let plan: Plan = match planned {
        Ok(plan) => plan,
        // No path is a result of planning, not a failure to run it.
        Err(e @ PlannerError::NoTopologicalPath { .. }) => return Ok((no_path(&e, json)?, false)),
        Err(e) => return Err(e.into()),
    };
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    let mut path = Vec::new();
    for s in &plan.steps {
        path.push(s.place_name.clone());
        if let Some(b) = &s.border_label {
            path.push(b.clone());
        }
    }
    if json {
        let text = serde_json::to_string_pretty(&PlanOut {
            planner: planner.name(),
            topological_path: path,
            steps: &plan.steps,
            milestones: &plan.milestones,
            random_configurations: plan.random_configurations,
            planning_time_ms: ms,
            success: plan.success,
            cost: plan.topological_path.cost,
            path_length_m: plan.path_length(),
        })? + "\n";
        return Ok((text, plan.success));
    }
    let mut s = format!(
        "{} plan for '{object}' in scene '{}' (seed {seed}{})\ntopological path: {}  (cost {:.3})\n",
        planner.name(),
        model.scene.name,
        if fit_aware { ", fit-aware" } else { "" },
        path.join(" -> "),
        plan.topological_path.cost
    );
    for st in &plan.steps {
        s.push_str(&format!(
            "  step {}: cross {:<4} to {:<8} {:?}: {}\n",
            st.index + 1,
            st.place_name,
            st.border_label.clone().unwrap_or_else(|| "goal".into()),
            st.choice.strategy,
            st.choice.reason
        ));
    }
    s.push_str(&format!("milestones ({}):\n", plan.milestones.len()));
    for m in &plan.milestones {
        let p = m.pose.position;
        s.push_str(&format!(
            "  step {} {:?} [{:.3}, {:.3}, {:.3}]{}\n",
            m.step + 1,
            m.kind,
            p[0],
            p[1],
            p[2],
            if m.colliding {
                "  (relaxed: in collision)"
            } else {
                ""
            }
        ));
    }
    s.push_str(&format!(
        "random configurations: {}\nplanning time: {ms:.3} ms\npath length: {:.3} m\nsuccess: {}\n",
        plan.random_configurations,
        plan.path_length(),
        plan.success
    ));
    Ok((s, plan.success))
}

/// What `plan` prints when there is no path at all: the reason and `success: false`.
fn no_path(e: &PlannerError, json: bool) -> Result<String> {
    Ok(if json {
        serde_json::to_string_pretty(
            &serde_json::json!({ "success": false, "reason": e.to_string() }),
        )? + "\n"
    } else {
        format!("{e}\nsuccess: false\n")
    })
}

/// An experiment file (`experiments/*.toml`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentFile {
    /// Name (output files are `<output>/<name>.{csv,md,svg,json}`).
    pub name: String,
    /// Chart title.
    pub title: String,
    /// Runs per case and planner.
    pub runs: u32,
    /// Seed of run 0 (run i uses base_seed + i).
    #[serde(default = "one")]
    pub base_seed: u64,
    /// Planners to compare.
    pub planners: Vec<PlannerKind>,
    /// Output folder, relative to the experiment file.
    #[serde(default = "results")]
    pub output: String,
    /// Planner configuration override (same shape as `PlannerConfig`).
    #[serde(default)]
    pub planner: Option<toml::Value>,
    /// Runs of the RRT-only planner when different (it is slow when it fails).
    #[serde(default)]
    pub rrt_runs: Option<u32>,
    /// Cases.
    pub case: Vec<CaseSpec>,
}

fn one() -> u64 {
    1
}

fn results() -> String {
    "results".into()
}

/// One case.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseSpec {
    /// Bar group label.
    pub label: String,
    /// Scene file, relative to the experiment file.
    pub scene: String,
    /// Object.
    pub object: String,
}

/// Where `tandem experiment` writes besides its defaults.
#[derive(Clone, Copy, Debug, Default)]
pub struct ExperimentOutputs<'a> {
    /// Output folder (default: the file's `output`).
    pub out: Option<&'a Path>,
    /// OMPL benchmark log(s) (`--ompl-log`).
    pub ompl_log: Option<&'a Path>,
}

/// `tandem experiment FILE`.
pub fn experiment_cmd(
    file: &Path,
    runs_override: Option<u32>,
    outputs: ExperimentOutputs<'_>,
    threads: usize,
) -> Result<String> {
    let (spec, cfg) = read_experiment(file)?;
    let dir = file.parent().unwrap_or(Path::new("."));
    let models = case_models(file, dir, &spec)?;
    let cases = experiment_cases(&spec, &models, runs_override);
    let per_case = run_cases(&cases, &cfg, threads)?;
    let results: Vec<_> = cases
        .iter()
        .zip(per_case)
        .map(|(c, runs)| experiment::aggregate(c, runs))
        .collect();
    let out: PathBuf = match outputs.out {
        Some(o) => o.to_path_buf(),
        None => dir.join(&spec.output),
    };
    let ompl = match outputs.ompl_log {
        Some(base) => ompl_files(base, &spec, &cfg, &results)?,
        None => Vec::new(),
    };
    write_experiment(&out, &spec, &results, ompl)
}

/// The OMPL benchmark logs of an experiment and where they go: `base` for a single case,
/// else `<base stem>-<case label>.<base extension>` per case, beside `base`.
fn ompl_files(
    base: &Path,
    spec: &ExperimentFile,
    cfg: &PlannerConfig,
    results: &[experiment::CaseResult],
) -> Result<Vec<(PathBuf, String)>> {
    let settings = planner_settings(cfg)?;
    let exp = tandem_report::OmplExperiment {
        name: &spec.name,
        title: &spec.title,
        base_seed: spec.base_seed,
        settings: &settings,
    };
    let logs = tandem_report::ompl_logs(&exp, results);
    if logs.len() == 1 {
        return Ok(logs
            .into_iter()
            .map(|l| (base.to_path_buf(), l.text))
            .collect());
    }
    let stem = base.file_stem().unwrap_or_default().to_string_lossy();
    let ext = base
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    let mut files: Vec<(PathBuf, String)> = Vec::new();
    for l in logs {
        let path = base.with_file_name(format!("{stem}-{}{ext}", l.slug));
        if files.iter().any(|(p, _)| *p == path) {
            bail!(
                "--ompl-log: two cases of the experiment would both be written to {} (their labels \
                 differ only in characters other than letters, digits, '-', '_' and '.')",
                path.display()
            );
        }
        files.push((path, l.text));
    }
    Ok(files)
}

/// The planner configuration as sorted `key = value` pairs, nested tables as dotted keys
/// (`rrt.step_size = 0.25`): the OMPL logs' planner settings.
fn planner_settings(cfg: &PlannerConfig) -> Result<Vec<(String, String)>> {
    fn flatten(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, String)>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, v) in m {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    flatten(&key, v, out);
                }
            }
            serde_json::Value::String(s) => out.push((prefix.to_string(), s.clone())),
            other => out.push((prefix.to_string(), other.to_string())),
        }
    }
    let mut out = Vec::new();
    flatten("", &serde_json::to_value(cfg)?, &mut out);
    out.sort();
    Ok(out)
}

/// The experiment file and its planner configuration, checked.
fn read_experiment(file: &Path) -> Result<(ExperimentFile, PlannerConfig)> {
    let text = tandem_recording::read_text(file)
        .with_context(|| format!("cannot read {}", file.display()))?;
    let spec: ExperimentFile = toml::from_str(&text).map_err(|e| {
        let off = e.span().map(|s| s.start).unwrap_or(0);
        let loc = tandem_model::Location::from_offset(&file.display().to_string(), &text, off);
        anyhow::anyhow!("{loc}: {}", e.message().trim())
    })?;
    if spec.case.is_empty() || spec.planners.is_empty() {
        bail!(
            "{}: an experiment needs at least one [[case]] and one planner",
            file.display()
        );
    }
    let cfg: PlannerConfig = match &spec.planner {
        Some(v) => v.clone().try_into().map_err(|e: toml::de::Error| {
            anyhow::anyhow!("{}: [planner]: {}", file.display(), e.message())
        })?,
        None => PlannerConfig::default(),
    };
    cfg.validate()?;
    Ok((spec, cfg))
}

/// The model of each case's scene (scenes relative to `dir`), its object checked.
fn case_models(file: &Path, dir: &Path, spec: &ExperimentFile) -> Result<Vec<EnvironmentModel>> {
    let mut models = Vec::new();
    for c in &spec.case {
        let m = scene_io::build_model(scene_io::load_scene(&dir.join(&c.scene))?)?;
        if m.object(&c.object).is_none() {
            bail!(
                "{}: case '{}': scene {} has no object '{}'",
                file.display(),
                c.label,
                c.scene,
                c.object
            );
        }
        models.push(m);
    }
    Ok(models)
}

/// Every (planner, case) pair, in that order, with its number of runs.
fn experiment_cases<'m>(
    spec: &ExperimentFile,
    models: &'m [EnvironmentModel],
    runs_override: Option<u32>,
) -> Vec<ExperimentCase<'m>> {
    let mut cases = Vec::new();
    for kind in &spec.planners {
        for (c, m) in spec.case.iter().zip(models) {
            let runs = runs_override.unwrap_or(match kind {
                PlannerKind::Rrt => spec.rrt_runs.unwrap_or(spec.runs),
                PlannerKind::Multilayer => spec.runs,
            });
            cases.push(ExperimentCase {
                label: c.label.clone(),
                model: m,
                object: c.object.clone(),
                kind: *kind,
                runs,
                base_seed: spec.base_seed,
            });
        }
    }
    cases
}

/// A run's result slot, filled by the worker that ran it.
type Slot = Mutex<Option<tandem_planner::Result<experiment::RunResult>>>;

/// Runs every run of every case as one job list on `threads` workers, timing each run. Runs
/// are independent and seeded, so threads only change the wall-clock time, not the results
/// (which are gathered per case, in run order).
fn run_cases(
    cases: &[ExperimentCase<'_>],
    cfg: &PlannerConfig,
    threads: usize,
) -> Result<Vec<Vec<experiment::RunResult>>> {
    let jobs: Vec<(usize, u32)> = cases
        .iter()
        .enumerate()
        .flat_map(|(i, c)| (0..c.runs).map(move |r| (i, r)))
        .collect();
    let slots: Vec<Slot> = jobs.iter().map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let threads = threads.clamp(1, jobs.len().max(1));
    eprintln!(
        "{} runs of {} cases on {threads} thread(s)",
        jobs.len(),
        cases.len()
    );
    let progress = crate::progress::Progress::new(jobs.len(), "run");
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                loop {
                    let j = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(ci, run)) = jobs.get(j) else { break };
                    let case = &cases[ci];
                    let r = experiment::run_one(case, cfg, run, &mut timed);
                    *slots[j].lock().unwrap_or_else(PoisonError::into_inner) = Some(r);
                    let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                    progress.done(n, || run_label(case, run));
                }
            });
        }
    });
    progress.finish();
    let mut per_case: Vec<Vec<experiment::RunResult>> = cases.iter().map(|_| Vec::new()).collect();
    for (&(ci, _), slot) in jobs.iter().zip(slots) {
        let r = slot
            .into_inner()
            .unwrap_or_else(PoisonError::into_inner)
            .ok_or_else(|| anyhow::anyhow!("an experiment run was not executed"))?;
        per_case[ci].push(r?);
    }
    Ok(per_case)
}

/// The wall-clock timer of one run.
fn timed(f: &mut dyn FnMut()) -> Option<std::time::Duration> {
    let t = Instant::now();
    f();
    Some(t.elapsed())
}

/// A run as the progress shows it.
fn run_label(case: &ExperimentCase<'_>, run: u32) -> String {
    format!(
        "{:<10} {:<10} {:<10} run {}/{}",
        case.kind.name(),
        case.label,
        case.object,
        run + 1,
        case.runs
    )
}

/// Writes `<name>.csv`, `.md` and `.svg` into `out`, and the `extra` files (the OMPL logs);
/// returns the Markdown table and the files written. Every rendering is made before anything
/// is written.
fn write_experiment(
    out: &Path,
    spec: &ExperimentFile,
    results: &[experiment::CaseResult],
    extra: Vec<(PathBuf, String)>,
) -> Result<String> {
    let csv = tandem_report::experiment_csv(results)?;
    let md = tandem_report::experiment_markdown(results);
    let svg = tandem_report::experiment_svg(results, &spec.title)?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut paths = vec![
        (out.join(format!("{}.csv", spec.name)), csv),
        (out.join(format!("{}.md", spec.name)), md.clone()),
        (out.join(format!("{}.svg", spec.name)), svg),
    ];
    paths.extend(extra);
    for (p, body) in &paths {
        if let Some(parent) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("cannot create {}", parent.display()))?;
        }
        std::fs::write(p, body).with_context(|| format!("cannot write {}", p.display()))?;
    }
    Ok(format!(
        "{md}\nwritten: {}\n",
        paths
            .iter()
            .map(|(p, _)| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    ))
}
