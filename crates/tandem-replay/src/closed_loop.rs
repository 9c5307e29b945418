//! Closed-loop counterfactual replay: what would this participant have done with the changed
//! planner?
//!
//! The recording's participant is fitted ([`tandem_session::fit_participant`]); the fitted
//! participant (a [`SimulatedOperator`] running the fitted script: its hand parameters and its
//! own intents, at the times it had them) then drives a new session on the current stack with
//! the variant configuration, through the same session loop as live trials
//! ([`run_session`]). The report sets the recorded trial's metrics beside the
//! counterfactual's, with the first plan where the two sessions part.
//!
//! The counterfactual is deterministic: the session seed is the recording's, and so is the
//! fitted participant's noise seed.
//!
//! **Fidelity first** (issue 36): every report carries the fit's self-consistency — the fitted
//! participant replayed against the *unchanged* recorded stack, compared with the recording
//! (time to goal, path length, route, time exploring; [`Fidelity`]). Beyond the documented
//! thresholds ([`fidelity_limits`]) the counterfactual is marked unreliable: the report says
//! so above its table and `reliable` is false in its JSON (`docs/counterfactual.md`).
//!
//! **Uncertainty**: with [`ClosedLoopOptions::replays`] = K > 0, K more counterfactual runs
//! each draw another noise seed and take the delay and gain of one draw of the fit's block
//! bootstrap ([`tandem_session::hand_fit::bootstrap()`], in draw order); the report gives
//! each metric's range over the K + 1 runs, and the fit's 95 % bootstrap intervals of the
//! delay and gain.

use crate::fit::{FitReport, fit_samples, open, read_ticks};
use crate::replay::{ReplayError, attachments, replay_config};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tandem_recording::{EndReason, RecorderOptions, SessionEnd};
use tandem_recording::{SessionInfo, SessionReader, SessionRecorder};
use tandem_session::EventKind;
use tandem_session::{ConfigOverride, SessionStack, SimulatedOperator, TickOutput};
use tandem_session::{EndConditions, FnSink, TickSink, run_session};
use tandem_session::{FitSample, ParticipantFit, route};
use tandem_session::{SummaryBuilder, TrialSummary};

/// Options of a closed-loop replay.
#[derive(Clone, Debug, Default)]
pub struct ClosedLoopOptions {
    /// The variant: a TOML override of the recorded configuration.
    pub config_override: Option<ConfigOverride>,
    /// Write the counterfactual session to this recording.
    pub out: Option<PathBuf>,
    /// Extra seeded counterfactual runs over the fit's noise and parameter uncertainty.
    pub replays: usize,
}

/// The documented thresholds of self-consistency beyond which a counterfactual is unreliable.
pub mod fidelity_limits {
    /// Largest relative time-to-goal error.
    pub const TIME_TO_GOAL: f64 = 0.10;
    /// Largest relative path-length error.
    pub const PATH_LENGTH: f64 = 0.15;
    /// Largest time-exploring error, s, or relative to the recording's, whichever is larger.
    pub const EXPLORING_S: f64 = 1.0;
    /// Relative part of the time-exploring threshold.
    pub const EXPLORING_REL: f64 = 0.5;
}

/// The fit's self-consistency: the fitted participant on the unchanged stack against the
/// recording.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fidelity {
    /// Relative time-to-goal error (`None`: one of the two did not reach the goal).
    pub time_to_goal_error: Option<f64>,
    /// Both reached the goal, or neither did.
    pub same_outcome: bool,
    /// Relative path-length error.
    pub path_length_error: f64,
    /// The same places in the same order.
    pub same_route: bool,
    /// Replayed minus recorded time exploring, s.
    pub exploring_error_s: f64,
    /// Within every threshold of [`fidelity_limits`].
    pub reliable: bool,
    /// The thresholds exceeded.
    pub reasons: Vec<String>,
}

/// A metric's range over the seeded runs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Range {
    /// Smallest value.
    pub lo: f64,
    /// Largest value.
    pub hi: f64,
}

/// Counterfactual metrics over K seeded runs (noise seeds and bootstrap draws of the fit).
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Intervals {
    /// Runs (the main one included).
    pub runs: usize,
    /// Runs that reached the goal.
    pub goal_reached: usize,
    /// Time to goal over the runs that reached it, s.
    pub time_to_goal_s: Option<Range>,
    /// Path length, m.
    pub path_length_m: Range,
    /// Time exploring, s.
    pub time_exploring_s: Range,
}

/// A trial's metrics as the report compares them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrialMetrics {
    /// The trial summary (goal, time to goal, path length, re-plans, paths, α, exploring…).
    #[serde(flatten)]
    pub summary: TrialSummary,
    /// Largest guidance force felt, N.
    pub peak_force_n: f64,
    /// Plans that failed (`plan_failed` events): a variant that cannot plan shows here.
    pub failed_plans: u64,
}

/// The first plan where the counterfactual parts from the recording.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Parting {
    /// Index of the plan (0: the initial plan).
    pub plan: usize,
    /// Session time of the counterfactual's plan, s (`None`: it made fewer plans).
    pub time_s: Option<f64>,
    /// Why they part.
    pub why: String,
}

/// Recorded against counterfactual.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CounterfactualReport {
    /// The recording.
    pub recording: String,
    /// Whether a configuration override was applied.
    pub config_overridden: bool,
    /// The recording's labels (a study's participant, condition, …).
    pub labels: BTreeMap<String, String>,
    /// The fitted participant that drove the counterfactual.
    pub fit: FitReport,
    /// The recorded trial.
    pub recorded: TrialMetrics,
    /// The counterfactual trial.
    pub counterfactual: TrialMetrics,
    /// Why the counterfactual ended (serialized as its text: `goal`, `duration`, …).
    pub ended_by: EndReason,
    /// Where the two part (`None`: they made the same plans).
    pub parting: Option<Parting>,
    /// The fit's self-consistency (the fitted participant on the unchanged stack).
    pub fidelity: Fidelity,
    /// Metric ranges over seeded runs (`None` without `replays`).
    pub intervals: Option<Intervals>,
}

/// Plans of a trial: (session time, topological path).
type Plans = Vec<(f64, Vec<String>)>;

/// A trial's metrics and plans, from a stream of ticks.
struct Metrics {
    summary: SummaryBuilder,
    peak_force: f64,
    failed_plans: u64,
    plans: Plans,
}

impl Metrics {
    fn new(rate_hz: f64) -> Self {
        Metrics {
            summary: SummaryBuilder::new(rate_hz),
            peak_force: 0.0,
            failed_plans: 0,
            plans: Vec::new(),
        }
    }

    fn add(&mut self, input: &tandem_session::TickInput, out: &TickOutput) {
        self.summary.add(input, out);
        let f = out.guidance.force;
        let norm = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        if norm.is_finite() {
            self.peak_force = self.peak_force.max(norm);
        }
        self.failed_plans += out
            .events
            .iter()
            .filter(|e| matches!(e.event, EventKind::PlanFailed { .. }))
            .count() as u64;
        if let Some(p) = &out.topological_plan {
            let path = p.steps.iter().map(|s| s.place_name.clone()).collect();
            self.plans.push((out.time, path));
        }
    }

    fn finish(self) -> (TrialMetrics, Plans) {
        let metrics = TrialMetrics {
            summary: self.summary.finish(),
            peak_force_n: self.peak_force,
            failed_plans: self.failed_plans,
        };
        (metrics, self.plans)
    }
}

/// The first plan the two trials do not share.
fn parting(recorded: &Plans, counterfactual: &Plans) -> Option<Parting> {
    let n = recorded.len().max(counterfactual.len());
    (0..n).find_map(|i| match (recorded.get(i), counterfactual.get(i)) {
        (Some(r), Some(c)) if r.1 == c.1 => None,
        (Some(r), Some(c)) => Some(Parting {
            plan: i,
            time_s: Some(c.0),
            why: format!(
                "plan {i} goes {} (recorded at {:.3} s: {})",
                c.1.join(" "),
                r.0,
                r.1.join(" ")
            ),
        }),
        (None, Some(c)) => Some(Parting {
            plan: i,
            time_s: Some(c.0),
            why: format!("a plan the recording does not have: {}", c.1.join(" ")),
        }),
        (Some(r), None) => Some(Parting {
            plan: i,
            time_s: None,
            why: format!(
                "the recording re-planned at {:.3} s ({}), the counterfactual did not",
                r.0,
                r.1.join(" ")
            ),
        }),
        (None, None) => None,
    })
}

/// One run of a fitted participant: its metrics, plans, route and how it ended.
struct Run {
    metrics: TrialMetrics,
    plans: Plans,
    route: Vec<String>,
    ended_by: EndReason,
    ticks: u64,
}

/// What a fitted participant runs on.
struct RunSetup<'a> {
    model: &'a Arc<tandem_model::EnvironmentModel>,
    info: &'a SessionInfo,
    config: &'a tandem_session::SessionConfig,
    max_duration_s: f64,
    pstr: &'a str,
}

/// Runs `script` as the participant on `setup`'s stack; `extra` sees every tick too.
fn run_participant(
    setup: &RunSetup,
    script: &tandem_session::OperatorScript,
    extra: Option<&mut dyn TickSink>,
) -> Result<Run, ReplayError> {
    let (model, info, config) = (setup.model, setup.info, setup.config);
    let config_err = |detail: String| ReplayError::Config {
        path: setup.pstr.to_string(),
        detail,
    };
    let mut stack = SessionStack::new(Arc::clone(model), &info.object, config.clone(), info.seed)
        .map_err(|e| config_err(e.to_string()))?;
    let mut participant = SimulatedOperator::new(
        model,
        &info.object,
        script,
        info.seed,
        config.rate_hz,
        config.planner.force_limit,
    )
    .map_err(|e| {
        config_err(format!(
            "the fitted participant does not fit the scene: {e}"
        ))
    })?;
    let mut metrics = Metrics::new(config.rate_hz);
    let mut samples = Vec::new();
    let mut sink = FnSink(|i: &tandem_session::TickInput, o: &TickOutput| {
        metrics.add(i, o);
        if o.accepted {
            samples.push(FitSample {
                time: i.time,
                pose: i.pose,
                force: o.guidance.force,
                torque: o.guidance.torque,
                plan: false,
            });
        }
        ControlFlow::Continue(())
    });
    let end = EndConditions {
        goal_linger_s: Some(0.0),
        max_duration_s: setup.max_duration_s,
        interrupt: None,
    };
    let outcome = {
        let mut sinks: Vec<&mut dyn TickSink> = vec![&mut sink];
        if let Some(w) = extra {
            sinks.push(w);
        }
        run_session(&mut stack, &mut participant, &mut sinks, &end)
            .map_err(|e| config_err(format!("the counterfactual session failed: {e}")))?
    };
    let (metrics, plans) = metrics.finish();
    Ok(Run {
        metrics,
        plans,
        route: route(model, &samples),
        ended_by: EndReason::from(outcome.ended_by),
        ticks: outcome.ticks,
    })
}

/// The self-consistency of `run` (the fitted participant on the unchanged stack) against the
/// recorded trial.
fn fidelity(recorded: &TrialMetrics, recorded_route: &[String], run: &Run) -> Fidelity {
    use fidelity_limits::*;
    let (r, c) = (&recorded.summary, &run.metrics.summary);
    let time_to_goal_error = match (r.time_to_goal_s, c.time_to_goal_s) {
        (Some(a), Some(b)) => Some((b - a) / a.max(1e-9)),
        _ => None,
    };
    let same_outcome = r.goal_reached == c.goal_reached;
    let path_length_error = (c.path_length_m - r.path_length_m) / r.path_length_m.max(1e-9);
    let same_route = recorded_route == run.route.as_slice();
    let exploring_error_s = c.time_exploring_s - r.time_exploring_s;
    let mut reasons = Vec::new();
    if !same_outcome {
        reasons.push(format!(
            "goal reached {} by the recording, {} by the fitted participant",
            r.goal_reached, c.goal_reached
        ));
    }
    if let Some(e) = time_to_goal_error.filter(|e| e.abs() > TIME_TO_GOAL) {
        reasons.push(format!(
            "time to goal off by {:+.1} % (limit {:.0} %)",
            100.0 * e,
            100.0 * TIME_TO_GOAL
        ));
    }
    if path_length_error.abs() > PATH_LENGTH {
        reasons.push(format!(
            "path length off by {:+.1} % (limit {:.0} %)",
            100.0 * path_length_error,
            100.0 * PATH_LENGTH
        ));
    }
    if !same_route {
        reasons.push(format!(
            "route {} instead of {}",
            run.route.join(" "),
            recorded_route.join(" ")
        ));
    }
    let exploring_limit = EXPLORING_S.max(EXPLORING_REL * r.time_exploring_s);
    if exploring_error_s.abs() > exploring_limit {
        reasons.push(format!(
            "time exploring off by {exploring_error_s:+.2} s (limit {exploring_limit:.2} s)"
        ));
    }
    Fidelity {
        time_to_goal_error,
        same_outcome,
        path_length_error,
        same_route,
        exploring_error_s,
        reliable: reasons.is_empty(),
        reasons,
    }
}

/// The script of seeded run `k` (1-based): noise seed `seed + k`, the delay and gain of
/// bootstrap draw `k − 1` (cycling) of the fit (its cross-validation folds if it has none).
fn seeded_script(fit: &ParticipantFit, seed: u64, k: usize) -> tandem_session::OperatorScript {
    let mut script = fit.to_script(seed.wrapping_add(k as u64));
    let q = &fit.quality;
    let draws = if q.bootstrap.samples.is_empty() {
        &q.folds
    } else {
        &q.bootstrap.samples
    };
    if let Some(&(delay, gain)) = draws.get((k - 1) % draws.len().max(1)) {
        let p = &mut script.operator;
        p.reaction_delay = delay.clamp(0.0, tandem_session::script_limits::MAX_REACTION_DELAY);
        if fit.quality.speed_identified && p.speed > 0.0 {
            p.compliance = (gain / p.speed).clamp(0.0, 1.0);
        } else if gain > 0.0 {
            p.speed = gain.min(tandem_session::script_limits::MAX_SPEED);
        }
    }
    script
}

/// The ranges of the main run and `runs`.
fn intervals(main: &Run, runs: &[Run]) -> Intervals {
    let all: Vec<&TrialSummary> = std::iter::once(main)
        .chain(runs)
        .map(|r| &r.metrics.summary)
        .collect();
    let range = |f: &dyn Fn(&TrialSummary) -> Option<f64>| {
        let v: Vec<f64> = all.iter().filter_map(|s| f(s)).collect();
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (!v.is_empty()).then_some(Range { lo, hi })
    };
    let zero = Range { lo: 0.0, hi: 0.0 };
    Intervals {
        runs: all.len(),
        goal_reached: all.iter().filter(|s| s.goal_reached).count(),
        time_to_goal_s: range(&|s| s.time_to_goal_s),
        path_length_m: range(&|s| Some(s.path_length_m)).unwrap_or(zero),
        time_exploring_s: range(&|s| Some(s.time_exploring_s)).unwrap_or(zero),
    }
}

/// Replays the recording at `path` closed loop: its fitted participant drives the current
/// stack (with the variant configuration), until the goal or the [`time_limit`].
/// The fit's self-consistency is measured on the unchanged stack (the same run when no
/// variant is given).
pub fn closed_loop_file(
    path: &Path,
    opts: &ClosedLoopOptions,
) -> Result<CounterfactualReport, ReplayError> {
    let pstr = path.display().to_string();
    let mut o = open(path, &pstr, opts.config_override.as_ref())?;
    // One pass: the recorded trial's metrics and the fit's samples (a damaged tail ends the
    // recorded trial where it is cut; the fit says so).
    let mut metrics = Metrics::new(o.info.rate_hz);
    let (samples, damage) = read_ticks(&mut o.reader, &pstr, None, &mut |i, out| {
        metrics.add(i, out)
    })?;
    let (recorded, recorded_plans) = metrics.finish();
    let recorded_route = route(&o.model, &samples);
    let fit = fit_samples(&o, &pstr, &samples, damage)?;
    let (reader, model, config, info) = (o.reader, o.model, o.config, o.info);
    let script = fit.fit.to_script(info.seed);
    let mut writer = match &opts.out {
        Some(out) => Some(counterfactual_writer(
            &reader, &info, &config, &script, &pstr, out,
        )?),
        None => None,
    };
    let setup = RunSetup {
        model: &model,
        info: &info,
        config: &config,
        max_duration_s: time_limit(&recorded.summary),
        pstr: &pstr,
    };
    // The fidelity run (on the unchanged stack, when a variant is given) is independent of
    // the counterfactual: it runs on another thread meanwhile, as do the seeded runs.
    let unchanged = match opts.config_override {
        Some(_) => Some(replay_config(&info, None, &pstr)?),
        None => None,
    };
    let (run, own) = std::thread::scope(|s| {
        let own = unchanged.as_ref().map(|config| {
            let base = RunSetup { config, ..setup };
            let script = &script;
            s.spawn(move || run_participant(&base, script, None))
        });
        let run = run_participant(
            &setup,
            &script,
            writer.as_mut().map(|w| w as &mut dyn TickSink),
        );
        (run, own.map(join))
    });
    let run = run?;
    if let Some(w) = writer {
        w.finish(&SessionEnd {
            ticks: Some(run.ticks),
            ended_by: Some(run.ended_by.clone()),
            counterfactual_of: Some(pstr.clone()),
            ..SessionEnd::default()
        })?;
    }
    let fidelity = match own {
        Some(own) => self::fidelity(&recorded, &recorded_route, &own?),
        None => self::fidelity(&recorded, &recorded_route, &run),
    };
    let intervals = if opts.replays > 0 {
        let seeds: Vec<usize> = (1..=opts.replays).collect();
        let runs = tandem_session::ordered_map(&seeds, 2, &|&k| {
            run_participant(&setup, &seeded_script(&fit.fit, info.seed, k), None)
        })
        .into_iter()
        .collect::<Result<Vec<_>, _>>()?;
        Some(intervals(&run, &runs))
    } else {
        None
    };
    Ok(CounterfactualReport {
        recording: pstr,
        config_overridden: opts.config_override.is_some(),
        labels: info.labels.clone(),
        fit,
        parting: parting(&recorded_plans, &run.plans),
        recorded,
        counterfactual: run.metrics,
        ended_by: run.ended_by,
        fidelity,
        intervals,
    })
}

/// How long the fitted participant may take: a recorded trial that reached the goal gets
/// twice its duration (at least 10 s), so a slower counterfactual still finishes; one that
/// ended without the goal (its duration limit, the participant's give up, an interruption)
/// gets exactly its duration, so the counterfactual has the time the participant had and
/// the self-consistency compares like with like.
pub fn time_limit(recorded: &TrialSummary) -> f64 {
    if recorded.goal_reached {
        (2.0 * recorded.duration_s).max(10.0)
    } else {
        recorded.duration_s
    }
}

/// The result of a scoped thread (its panic, if any, carried on to this thread).
fn join<T>(h: std::thread::ScopedJoinHandle<'_, T>) -> T {
    h.join()
        .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
}

/// The recorder of the counterfactual: the recording's header, marked as a counterfactual
/// naming its source, with the configuration it ran and the fitted participant as its script.
fn counterfactual_writer(
    reader: &SessionReader,
    info: &SessionInfo,
    config: &tandem_session::SessionConfig,
    script: &tandem_session::OperatorScript,
    pstr: &str,
    out: &Path,
) -> Result<SessionRecorder<std::io::BufWriter<std::fs::File>>, ReplayError> {
    let json = |what: &str, e: serde_json::Error| ReplayError::Config {
        path: pstr.to_string(),
        detail: format!("the {what} does not serialise: {e}"),
    };
    let mut out_info = info.clone();
    out_info.config = serde_json::to_value(config).map_err(|e| json("configuration", e))?;
    out_info.script = Some(serde_json::to_value(script).map_err(|e| json("fitted script", e))?);
    out_info.device = "fitted-participant".to_string();
    out_info.tandem_version = env!("CARGO_PKG_VERSION").to_string();
    out_info
        .labels
        .insert("counterfactual_of".into(), pstr.to_string());
    out_info
        .labels
        .insert("counterfactual".into(), "closed-loop".into());
    Ok(SessionRecorder::create(
        out,
        RecorderOptions::new(),
        &out_info,
        &attachments(reader),
    )?)
}

impl CounterfactualReport {
    /// The report as Markdown: recorded and counterfactual side by side.
    pub fn to_markdown(&self) -> String {
        let (r, c) = (&self.recorded, &self.counterfactual);
        let (rs, cs) = (&r.summary, &c.summary);
        let mut s = String::new();
        let _ = writeln!(s, "# Closed-loop counterfactual of {}\n", self.recording);
        let _ = writeln!(
            s,
            "Participant fitted from the recording (R² {:.3}): compliance {:.3}, reaction delay {:.3} s, speed {:.3} m/s, noise {:.4} m/s, {} own intent(s); configuration {}.\n",
            self.fit.fit.quality.r2_velocity,
            self.fit.fit.params.compliance,
            self.fit.fit.params.reaction_delay,
            self.fit.fit.params.speed,
            self.fit.fit.params.noise,
            self.fit.fit.intents.len(),
            if self.config_overridden {
                "overridden"
            } else {
                "as recorded"
            }
        );
        self.fidelity_markdown(&mut s);
        let _ = writeln!(s, "| metric | recorded | counterfactual |\n|---|---|---|");
        let time = |t: Option<f64>| t.map_or("-".to_string(), |t| format!("{t:.3} s"));
        let rows = [
            (
                "goal reached",
                rs.goal_reached.to_string(),
                cs.goal_reached.to_string(),
            ),
            (
                "time to goal",
                time(rs.time_to_goal_s),
                time(cs.time_to_goal_s),
            ),
            (
                "duration",
                format!("{:.3} s", rs.duration_s),
                format!("{:.3} s", cs.duration_s),
            ),
            (
                "path length",
                format!("{:.3} m", rs.path_length_m),
                format!("{:.3} m", cs.path_length_m),
            ),
            ("re-plans", rs.replans.to_string(), cs.replans.to_string()),
            (
                "failed plans",
                r.failed_plans.to_string(),
                c.failed_plans.to_string(),
            ),
            (
                "mean α",
                format!("{:.3}", rs.mean_alpha),
                format!("{:.3}", cs.mean_alpha),
            ),
            (
                "time exploring",
                format!("{:.3} s", rs.time_exploring_s),
                format!("{:.3} s", cs.time_exploring_s),
            ),
            (
                "peak force",
                format!("{:.3} N", r.peak_force_n),
                format!("{:.3} N", c.peak_force_n),
            ),
        ];
        for (name, a, b) in rows {
            let _ = writeln!(s, "| {name} | {a} | {b} |");
        }
        let paths =
            |p: &[Vec<String>]| p.iter().map(|x| x.join(" ")).collect::<Vec<_>>().join("; ");
        let _ = writeln!(
            s,
            "| topological paths | {} | {} |",
            paths(&rs.topological_paths),
            paths(&cs.topological_paths)
        );
        if let Some(iv) = &self.intervals {
            let tg = iv
                .time_to_goal_s
                .map_or("-".to_string(), |r| format!("{:.3}–{:.3} s", r.lo, r.hi));
            let _ = writeln!(
                s,
                "\nOver {} seeded runs (noise seeds and the fit's bootstrap draws of delay and gain): goal reached in {}, time to goal {tg}, path length {:.3}–{:.3} m, time exploring {:.3}–{:.3} s.",
                iv.runs,
                iv.goal_reached,
                iv.path_length_m.lo,
                iv.path_length_m.hi,
                iv.time_exploring_s.lo,
                iv.time_exploring_s.hi
            );
        }
        let _ = writeln!(s, "\nCounterfactual ended by: {}.", self.ended_by);
        match &self.parting {
            None => {
                let _ = writeln!(s, "The two sessions make the same plans.");
            }
            Some(p) => {
                let _ = writeln!(s, "They part at {}: {}.", time(p.time_s), p.why);
            }
        }
        s
    }

    /// The fidelity paragraph: reliable or not, and the self-consistency figures.
    fn fidelity_markdown(&self, s: &mut String) {
        let f = &self.fidelity;
        let q = &self.fit.fit.quality;
        let _ = writeln!(
            s,
            "Hand model: {} (held-out R² {:.3}; first order {:.3}), velocities over {:.3} s.\n",
            q.family.name, q.family.held_out_r2, q.family.first_order_r2, q.smoothing_s
        );
        if let Some(line) = crate::fit::bootstrap_line(&q.bootstrap) {
            let _ = writeln!(s, "{line}\n");
        }
        let tg = f
            .time_to_goal_error
            .map_or("-".to_string(), |e| format!("{:+.1} %", 100.0 * e));
        let _ = writeln!(
            s,
            "Self-consistency (the fitted participant on the unchanged stack against the recording): time to goal {tg}, path length {:+.1} %, route {}, time exploring {:+.2} s.\n",
            100.0 * f.path_length_error,
            if f.same_route {
                "the same"
            } else {
                "different"
            },
            f.exploring_error_s
        );
        if !f.reliable {
            let _ = writeln!(
                s,
                "**UNRELIABLE: the fitted participant does not reproduce its own recording ({}); the counterfactual below is not a result.**\n",
                f.reasons.join("; ")
            );
        }
    }
}
