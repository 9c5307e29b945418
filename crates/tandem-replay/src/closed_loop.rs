//! Closed-loop counterfactual replay: what would this participant have done with the changed
//! planner?
//!
//! The recording's participant is fitted ([`tandem_session::participant`]); the fitted
//! participant (a [`SimulatedOperator`] running the fitted script: its hand parameters and its
//! own intents, at the times it had them) then drives a new session on the current stack with
//! the variant configuration, through the same session loop as live trials
//! ([`run_session`]). The report sets the recorded trial's metrics beside the
//! counterfactual's, with the first plan where the two sessions part.
//!
//! The counterfactual is deterministic: the session seed is the recording's, and so is the
//! fitted participant's noise seed.

use crate::fit::{FitReport, fit_samples, open, read_ticks};
use crate::replay::{ReplayError, attachments};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tandem_recording::RecorderOptions;
use tandem_recording::session::{SessionInfo, SessionReader, SessionRecorder};
use tandem_session::io::EventKind;
use tandem_session::runner::{EndConditions, FnSink, TickSink, run_session};
use tandem_session::trial::{SummaryBuilder, TrialSummary};
use tandem_session::{ConfigOverride, SessionStack, SimulatedOperator, TickOutput};

/// Options of a closed-loop replay.
#[derive(Clone, Debug, Default)]
pub struct ClosedLoopOptions {
    /// The variant: a TOML override of the recorded configuration.
    pub config_override: Option<ConfigOverride>,
    /// Write the counterfactual session to this recording.
    pub out: Option<PathBuf>,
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
    /// Why the counterfactual ended (`goal`, `duration`, …).
    pub ended_by: String,
    /// Where the two part (`None`: they made the same plans).
    pub parting: Option<Parting>,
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

/// Replays the recording at `path` closed loop: its fitted participant drives the current
/// stack (with the variant configuration), until the goal or twice the recorded duration.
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
    let fit = fit_samples(&o, &pstr, &samples, damage)?;
    let (reader, model, config, info) = (o.reader, o.model, o.config, o.info);
    let config_err = |detail: String| ReplayError::Config {
        path: pstr.clone(),
        detail,
    };
    let script = fit.fit.to_script(info.seed);
    let mut stack = SessionStack::new(Arc::clone(&model), &info.object, config.clone(), info.seed)
        .map_err(|e| config_err(e.to_string()))?;
    let mut participant = SimulatedOperator::new(
        &model,
        &info.object,
        &script,
        info.seed,
        config.rate_hz,
        config.planner.force_limit,
    )
    .map_err(|e| {
        config_err(format!(
            "the fitted participant does not fit the scene: {e}"
        ))
    })?;
    let mut writer = match &opts.out {
        Some(out) => Some(counterfactual_writer(
            &reader, &info, &config, &script, &pstr, out,
        )?),
        None => None,
    };
    let mut metrics = Metrics::new(config.rate_hz);
    let mut sink = FnSink(|i: &tandem_session::TickInput, o: &TickOutput| {
        metrics.add(i, o);
        ControlFlow::Continue(())
    });
    let end = EndConditions {
        goal_linger_s: Some(0.0),
        max_duration_s: (2.0 * recorded.summary.duration_s).max(10.0),
        interrupt: None,
    };
    let outcome = {
        let mut sinks: Vec<&mut dyn TickSink> = vec![&mut sink];
        if let Some(w) = writer.as_mut() {
            sinks.push(w);
        }
        run_session(&mut stack, &mut participant, &mut sinks, &end)
            .map_err(|e| config_err(format!("the counterfactual session failed: {e}")))?
    };
    if let Some(w) = writer {
        let mut end = BTreeMap::new();
        end.insert("ticks".to_string(), outcome.ticks.to_string());
        end.insert(
            "ended_by".to_string(),
            outcome.ended_by.as_str().to_string(),
        );
        end.insert("counterfactual_of".to_string(), pstr.clone());
        w.finish(end)?;
    }
    let (counterfactual, cf_plans) = metrics.finish();
    Ok(CounterfactualReport {
        recording: pstr,
        config_overridden: opts.config_override.is_some(),
        labels: info.labels.clone(),
        fit,
        parting: parting(&recorded_plans, &cf_plans),
        recorded,
        counterfactual,
        ended_by: outcome.ended_by.as_str().to_string(),
    })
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
}
