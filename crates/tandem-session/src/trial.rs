//! Running a whole simulated trial: a [`SimulatedOperator`] feeding a [`SessionStack`]
//! through the session loop of [`crate::runner`], and the trial metrics.

use crate::config::SessionConfig;
use crate::digest::OutputDigest;
use crate::io::{EventKind, TickInput, TickOutput};
use crate::operator::{OperatorError, SimulatedOperator};
use crate::runner::{EndConditions, FnSink, run_session};
use crate::script::OperatorScript;
use crate::stack::{SessionError, SessionStack};
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;
use std::sync::Arc;
use tandem_model::{BorderId, EnvironmentModel, PlaceId};

/// Why a trial could not start.
#[derive(Debug, thiserror::Error)]
pub enum TrialError {
    /// Session setup.
    #[error(transparent)]
    Session(#[from] SessionError),
    /// Operator setup.
    #[error(transparent)]
    Operator(#[from] OperatorError),
}

/// Metrics of a trial (also computed from recordings by the replayer).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrialSummary {
    /// Ticks run.
    pub ticks: u64,
    /// Session time of the last tick, s.
    pub duration_s: f64,
    /// Goal reached.
    pub goal_reached: bool,
    /// Session time when the goal was reached, s.
    pub time_to_goal_s: Option<f64>,
    /// Length travelled by the object, m.
    pub path_length_m: f64,
    /// Plans after the initial one.
    pub replans: u64,
    /// Each plan's topological path as place names.
    pub topological_paths: Vec<Vec<String>>,
    /// Random configurations drawn by all plans.
    pub random_configurations: u64,
    /// Inputs rejected.
    pub rejected_inputs: u64,
    /// Ticks with the authority controller in *Exploring* mode, as seconds.
    pub time_exploring_s: f64,
    /// Mean authority weight.
    pub mean_alpha: f64,
    /// Smallest authority weight.
    pub min_alpha: f64,
    /// Changes of the most likely intent border.
    pub intent_switches: u64,
    /// Output digest.
    pub digest: String,
}

/// Accumulates a [`TrialSummary`] from a stream of ticks.
#[derive(Clone, Debug, Default)]
pub struct SummaryBuilder {
    s: TrialSummary,
    alpha_sum: f64,
    last_pos: Option<[f64; 3]>,
    last_most_likely: Option<Option<BorderId>>,
    last_place: Option<PlaceId>,
    dt: f64,
    digest: Option<OutputDigest>,
}

impl SummaryBuilder {
    /// A builder for a session ticking at `rate_hz`.
    pub fn new(rate_hz: f64) -> Self {
        SummaryBuilder {
            dt: 1.0 / rate_hz,
            s: TrialSummary {
                min_alpha: 1.0,
                ..Default::default()
            },
            digest: Some(OutputDigest::new()),
            ..Default::default()
        }
    }

    /// A builder that does not digest the outputs (the caller digests them itself; the
    /// summary's `digest` stays empty).
    pub fn without_digest(rate_hz: f64) -> Self {
        SummaryBuilder {
            digest: None,
            ..Self::new(rate_hz)
        }
    }

    /// Adds one tick.
    pub fn add(&mut self, input: &TickInput, out: &TickOutput) {
        if let Some(d) = self.digest.as_mut() {
            d.add_tick(out);
        }
        self.s.ticks += 1;
        self.s.duration_s = out.time;
        if !out.accepted {
            self.s.rejected_inputs += 1;
        } else {
            let p = input.pose.position;
            if let Some(q) = self.last_pos {
                self.s.path_length_m +=
                    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
            }
            self.last_pos = Some(p);
        }
        self.alpha_sum += out.authority.alpha;
        self.s.min_alpha = self.s.min_alpha.min(out.authority.alpha);
        if out.authority.mode == crate::io::Mode::Exploring {
            self.s.time_exploring_s += self.dt;
        }
        if self.last_place != out.intent.place {
            self.last_place = out.intent.place;
            self.last_most_likely = None;
        }
        match self.last_most_likely {
            Some(prev) if prev != out.intent.most_likely => {
                self.s.intent_switches += 1;
                self.last_most_likely = Some(out.intent.most_likely);
            }
            None => self.last_most_likely = Some(out.intent.most_likely),
            _ => {}
        }
        if let Some(p) = &out.topological_plan {
            self.s
                .topological_paths
                .push(p.steps.iter().map(|s| s.place_name.clone()).collect());
            if p.plan > 0 {
                self.s.replans += 1;
            }
        }
        if let Some(g) = &out.geometric_plan {
            self.s.random_configurations += g.random_configurations;
        }
        for e in &out.events {
            if matches!(e.event, EventKind::GoalReached) && self.s.time_to_goal_s.is_none() {
                self.s.goal_reached = true;
                self.s.time_to_goal_s = Some(e.time);
            }
        }
    }

    /// The summary so far.
    pub fn finish(&self) -> TrialSummary {
        let mut s = self.s.clone();
        s.mean_alpha = if s.ticks > 0 {
            self.alpha_sum / s.ticks as f64
        } else {
            0.0
        };
        s.digest = self
            .digest
            .as_ref()
            .map(OutputDigest::hex)
            .unwrap_or_default();
        s
    }
}

/// A simulated trial's setup.
#[derive(Clone, Debug)]
pub struct TrialSpec {
    /// Object name.
    pub object: String,
    /// Session configuration.
    pub config: SessionConfig,
    /// Seed of the session (the planner) and of the operator.
    pub seed: u64,
    /// Operator script.
    pub script: OperatorScript,
    /// Stop after this much session time, s.
    pub max_duration_s: f64,
    /// Keep ticking this long after the goal is reached, s.
    pub linger_s: f64,
}

/// Runs a simulated trial as fast as possible. `sink` sees every tick (input and output) and
/// may stop the trial early.
pub fn run_trial(
    model: Arc<EnvironmentModel>,
    spec: &TrialSpec,
    sink: &mut dyn FnMut(&TickInput, &TickOutput) -> ControlFlow<()>,
) -> Result<TrialSummary, TrialError> {
    let mut stack = SessionStack::new(
        Arc::clone(&model),
        &spec.object,
        spec.config.clone(),
        spec.seed,
    )?;
    let mut op = SimulatedOperator::new(
        &model,
        &spec.object,
        &spec.script,
        spec.seed,
        spec.config.rate_hz,
        spec.config.planner.force_limit,
    )?;
    let mut summary = SummaryBuilder::new(spec.config.rate_hz);
    let mut sink = FnSink(sink);
    let end = EndConditions {
        goal_linger_s: Some(spec.linger_s),
        max_duration_s: spec.max_duration_s,
        interrupt: None,
    };
    run_session(&mut stack, &mut op, &mut [&mut summary, &mut sink], &end)?;
    Ok(summary.finish())
}
