//! The validation corpus of the participant fit and the closed-loop replay (issue 36): hands
//! of several model families, simulated through the session loop, fitted back, and replayed
//! closed loop with no change, against the recorded trial.
//!
//! [`generate`] draws `n` hands from a seed, round-robin over the [`HandKind`]s, the scenes
//! given and the input rates 90 Hz and 1 kHz; [`evaluate`] runs one hand (the "recording":
//! a trial of the simulated hand), fits it, replays the fitted participant on the same stack
//! and compares; [`table`] summarises the results against the targets of the issue.
//!
//! The corpus is not tuned to the fit: its parameter ranges are the (tremor and
//! tracker noise 0–2 mm, delays 0.03–0.3 s, 90 Hz and 1 kHz), drawn uniformly.

use serde::Serialize;
use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::sync::Arc;
use tandem_model::{EnvironmentModel, SeededRng};
use tandem_session::hand_fit::ParamInterval;
use tandem_session::{FitOptions, FitSample, ParticipantFit, fit_participant, route};
use tandem_session::{HandOrder, IntentProfile, IntentSpec, OperatorParams, Response};
use tandem_session::{OperatorScript, SessionConfig};
use tandem_session::{TrialSpec, TrialSummary, run_trial};

/// The hand-model families of the corpus.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum HandKind {
    /// Tandem's simulated operator as it was (first order, linear, constant-speed intents).
    Operator,
    /// Mass and muscle lag: second order.
    SecondOrder,
    /// A response that saturates with the felt force.
    Saturating,
    /// Own movements with minimum-jerk speed profiles.
    MinimumJerk,
    /// Tandem's operator with physiological tremor and tracker noise.
    Tremor,
}

impl HandKind {
    /// Every kind, in table order.
    pub const ALL: [HandKind; 5] = [
        HandKind::Operator,
        HandKind::SecondOrder,
        HandKind::Saturating,
        HandKind::MinimumJerk,
        HandKind::Tremor,
    ];

    /// The kind's name.
    pub fn name(self) -> &'static str {
        match self {
            HandKind::Operator => "operator",
            HandKind::SecondOrder => "second-order",
            HandKind::Saturating => "saturating",
            HandKind::MinimumJerk => "minimum-jerk",
            HandKind::Tremor => "tremor+tracker",
        }
    }
}

/// A scene of the corpus.
#[derive(Clone)]
pub struct CorpusScene {
    /// Its name.
    pub name: String,
    /// The model.
    pub model: Arc<EnvironmentModel>,
    /// The manipulated object.
    pub object: String,
}

/// One hand of the corpus.
#[derive(Clone, Debug, Serialize)]
pub struct CorpusHand {
    /// Index in the corpus.
    pub id: usize,
    /// Its family.
    pub kind: HandKind,
    /// Index of its scene.
    pub scene: usize,
    /// Input rate, Hz.
    pub rate_hz: f64,
    /// The simulated hand.
    pub script: OperatorScript,
    /// Session seed.
    pub seed: u64,
}

/// Settings of a corpus run.
#[derive(Clone, Copy, Debug)]
pub struct CorpusOptions {
    /// Longest trial, s.
    pub max_duration_s: f64,
}

impl Default for CorpusOptions {
    fn default() -> Self {
        CorpusOptions {
            max_duration_s: 60.0,
        }
    }
}

/// Draws `n` hands from `seed` over `scenes` (round-robin over kinds, scenes and rates).
pub fn generate(n: usize, seed: u64, scenes: &[CorpusScene]) -> Vec<CorpusHand> {
    let mut rng = SeededRng::new(seed);
    (0..n)
        .map(|id| {
            let kind = HandKind::ALL[id % HandKind::ALL.len()];
            let scene = (id / HandKind::ALL.len()) % scenes.len().max(1);
            let rate_hz = if (id / (HandKind::ALL.len() * scenes.len().max(1))).is_multiple_of(2) {
                1000.0
            } else {
                90.0
            };
            let model = scenes.get(scene).map(|s| Arc::clone(&s.model));
            let script = hand_script(&mut rng, kind, model.as_deref());
            CorpusHand {
                id,
                kind,
                scene,
                rate_hz,
                script,
                seed: rng.next_u64() % 1_000_000,
            }
        })
        .collect()
}

/// A hand of `kind` with parameters drawn from the ranges.
fn hand_script(
    rng: &mut SeededRng,
    kind: HandKind,
    model: Option<&EnvironmentModel>,
) -> OperatorScript {
    let mut p = OperatorParams {
        compliance: rng.range(0.6, 1.0),
        reaction_delay: rng.range(0.03, 0.3),
        speed: rng.range(0.3, 0.6),
        noise: rng.range(0.002, 0.02),
        seed: rng.next_u64() % 1000,
        turn_gain: rng.range(1.0, 3.0),
        ..OperatorParams::default()
    };
    let jitter = |rng: &mut SeededRng, p: &mut OperatorParams| {
        p.tremor = rng.range(0.0, 0.002);
        p.tremor_hz = rng.range(8.0, 12.0);
        p.tracker_noise = rng.range(0.0, 0.0005);
    };
    match kind {
        HandKind::Operator => {}
        HandKind::SecondOrder => {
            p.model = HandOrder::SecondOrder;
            p.lag = rng.range(0.04, 0.25);
        }
        HandKind::Saturating => {
            p.response = Response::Saturating;
            p.saturation_force = rng.range(1.5, 5.0);
        }
        HandKind::MinimumJerk => p.intent_profile = IntentProfile::MinimumJerk,
        HandKind::Tremor => jitter(rng, &mut p),
    }
    if matches!(
        kind,
        HandKind::SecondOrder | HandKind::Saturating | HandKind::MinimumJerk
    ) && rng.next_f64() < 0.5
    {
        jitter(rng, &mut p);
    }
    let intent = model
        .filter(|m| !m.borders.is_empty())
        .filter(|_| kind == HandKind::MinimumJerk || rng.next_f64() < 0.6)
        .map(|m| {
            let b = &m.borders[rng.index(m.borders.len())];
            IntentSpec {
                from_time: Some(rng.range(0.3, 1.5)),
                in_step: None,
                until_time: None,
                head_for_border: Some(b.label.clone()),
                head_for_place: None,
                ignore_guidance: rng.next_f64() < 0.5,
            }
        });
    OperatorScript {
        operator: p,
        intent: intent.into_iter().collect(),
    }
}

/// What one hand gave.
#[derive(Clone, Debug, Serialize)]
pub struct HandResult {
    /// The hand.
    pub hand: CorpusHand,
    /// Its scene's name.
    pub scene: String,
    /// The recorded trial.
    pub recorded: TrialSummary,
    /// The fit's error, if it failed.
    pub fit_error: Option<String>,
    /// The fit.
    pub fit: Option<ParticipantFit>,
    /// The closed-loop replay with no change.
    pub replayed: Option<TrialSummary>,
    /// Route of the recorded trial.
    pub recorded_route: Vec<String>,
    /// Route of the replay.
    pub replayed_route: Vec<String>,
}

impl HandResult {
    /// Relative time-to-goal error of the replay (`None`: the recording or replay did not
    /// reach the goal).
    pub fn time_error(&self) -> Option<f64> {
        let a = self.recorded.time_to_goal_s?;
        let b = self.replayed.as_ref()?.time_to_goal_s?;
        Some((b - a) / a.max(1e-9))
    }

    /// The replay reached the goal within 10 % of the recorded time, or neither reached it.
    pub fn time_ok(&self) -> bool {
        match (&self.replayed, self.recorded.time_to_goal_s) {
            (Some(r), None) => r.time_to_goal_s.is_none(),
            (Some(_), Some(_)) => self.time_error().is_some_and(|e| e.abs() <= 0.1),
            (None, _) => false,
        }
    }

    /// Same route (the places passed through, in order).
    pub fn route_ok(&self) -> bool {
        self.replayed.is_some() && self.recorded_route == self.replayed_route
    }

    /// Parameter recovery, every parameter the fit estimates (see [`Recovery`]).
    pub fn recovery(&self) -> Vec<Recovery> {
        let Some(f) = &self.fit else {
            return Vec::new();
        };
        let p = &self.hand.script.operator;
        let q = &f.params;
        let b = &f.quality.bootstrap;
        let tick = 1.0 / self.hand.rate_hz;
        let within = |a: f64, b: f64, floor: f64| (a - b).abs() <= (0.1 * b.abs()).max(floor);
        // Identifiable to 10 %: the bootstrap's 95 % interval is no wider than that.
        let tight = |iv: &ParamInterval, est: f64, floor: f64| {
            b.draws > 0 && (0.5 * (iv.hi - iv.lo) <= (0.1 * est.abs()).max(floor))
        };
        let mut out = Vec::new();
        // The gain (compliance · speed) moves the hand in every family; in a saturating one
        // it is the gain at the force limit.
        let true_gain = p.compliance * p.speed;
        out.push(Recovery {
            name: "gain",
            identifiable: tight(&b.gain, f.gain, 0.0),
            ok: within(f.gain, true_gain, 0.0),
            covered: (b.draws > 0).then(|| b.gain.contains(true_gain)),
        });
        // A pure delay and a short lag trade off (either family may be chosen for either
        // hand); their sum, the response's mean delay, is what the data tell.
        let (fitted, truth) = (q.reaction_delay + q.lag, p.reaction_delay + p.lag);
        let shifted = ParamInterval {
            lo: b.delay_s.lo + q.lag,
            hi: b.delay_s.hi + q.lag,
        };
        out.push(Recovery {
            name: "response delay",
            identifiable: tight(&shifted, fitted, tick) && b.at_edge == 0,
            ok: within(fitted, truth, tick),
            covered: (b.draws > 0)
                .then(|| (shifted.lo - tick..=shifted.hi + tick).contains(&truth)),
        });
        if !self.hand.script.intent.is_empty() {
            let agree = b.speed.is_some_and(|iv| tight(&iv, q.speed, 0.0));
            out.push(Recovery {
                name: "speed",
                identifiable: f.quality.speed_identified && agree,
                ok: within(q.speed, p.speed, 0.0),
                // The intents' disagreement, not a sampling interval (zero-wide for one intent).
                covered: None,
            });
        }
        if p.tremor >= 0.0005 {
            out.push(Recovery {
                name: "tremor",
                identifiable: true,
                ok: within(q.tremor, p.tremor, 0.0),
                covered: None,
            });
        }
        out
    }
}

/// One parameter's recovery.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Recovery {
    /// The parameter.
    pub name: &'static str,
    /// The data tell it to within 10 %: the fit's bootstrap 95 % interval is at most ±10 %
    /// of the estimate (a delay: or one tick) for the delay and gain; for the speed, an own
    /// intent gave it and the intents resampled agree on it to ±10 %; a tremor of at least
    /// 0.5 mm.
    pub identifiable: bool,
    /// The estimate is within 10 % of the truth (a delay: or one tick).
    pub ok: bool,
    /// The truth lies in the bootstrap's 95 % interval (`None`: no interval).
    pub covered: Option<bool>,
}

/// Runs a trial of `script`; returns its summary and fit samples.
fn trial(
    scene: &CorpusScene,
    hand: &CorpusHand,
    script: &OperatorScript,
    opts: &CorpusOptions,
) -> Result<(TrialSummary, Vec<FitSample>), String> {
    let config = SessionConfig {
        rate_hz: hand.rate_hz,
        ..SessionConfig::default()
    };
    let spec = TrialSpec {
        object: scene.object.clone(),
        config,
        seed: hand.seed,
        script: script.clone(),
        max_duration_s: opts.max_duration_s,
        linger_s: 0.0,
    };
    let mut samples = Vec::new();
    let summary = run_trial(Arc::clone(&scene.model), &spec, &mut |i, o| {
        if o.accepted {
            samples.push(FitSample {
                time: i.time,
                pose: i.pose,
                force: o.guidance.force,
                torque: o.guidance.torque,
                plan: o.topological_plan.is_some(),
            });
        }
        ControlFlow::Continue(())
    })
    .map_err(|e| e.to_string())?;
    Ok((summary, samples))
}

/// Runs, fits and replays one hand.
pub fn evaluate(
    scenes: &[CorpusScene],
    hand: &CorpusHand,
    opts: &CorpusOptions,
) -> Result<HandResult, String> {
    let scene = scenes.get(hand.scene).ok_or("no such scene")?;
    let (recorded, samples) = trial(scene, hand, &hand.script, opts)?;
    let recorded_route = route(&scene.model, &samples);
    let fit_opts = FitOptions {
        force_limit: SessionConfig::default().planner.force_limit,
        ..FitOptions::default()
    };
    let mut result = HandResult {
        hand: hand.clone(),
        scene: scene.name.clone(),
        recorded,
        fit_error: None,
        fit: None,
        replayed: None,
        recorded_route,
        replayed_route: Vec::new(),
    };
    match fit_participant(&scene.model, &samples, &fit_opts) {
        Err(e) => result.fit_error = Some(e.to_string()),
        Ok(fit) => {
            let script = fit.to_script(hand.seed);
            let (replayed, cf) = trial(scene, hand, &script, opts)?;
            result.replayed_route = route(&scene.model, &cf);
            result.replayed = Some(replayed);
            result.fit = Some(fit);
        }
    }
    Ok(result)
}

fn pct(k: usize, n: usize) -> String {
    if n == 0 {
        "-".to_string()
    } else {
        format!("{:.0} % ({k}/{n})", 100.0 * k as f64 / n as f64)
    }
}

/// One row of the table over `rows`.
fn row(name: &str, rows: &[&HandResult]) -> String {
    let n = rows.len();
    let fitted = rows.iter().filter(|r| r.fit.is_some()).count();
    let time = rows.iter().filter(|r| r.time_ok()).count();
    let route = rows.iter().filter(|r| r.route_ok()).count();
    let (mut rec_ok, mut rec_n) = (0, 0);
    for r in rows
        .iter()
        .flat_map(|r| r.recovery())
        .filter(|r| r.identifiable)
    {
        rec_n += 1;
        rec_ok += usize::from(r.ok);
    }
    let mut errs: Vec<f64> = rows.iter().filter_map(|r| r.time_error()).collect();
    errs.sort_by(f64::total_cmp);
    let median = errs
        .get(errs.len() / 2)
        .map_or("-".to_string(), |e| format!("{:+.1} %", 100.0 * e));
    format!(
        "| {name} | {n} | {} | {} | {median} | {} | {} |",
        pct(fitted, n),
        pct(time, n),
        pct(route, n),
        pct(rec_ok, rec_n)
    )
}

/// The table of results: all hands, then by family, by rate and by scene.
pub fn table(results: &[HandResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| hands | n | fit succeeds (≥ 95 %) | time to goal within 10 % (≥ 90 %) | median time error | same route (≥ 90 %) | parameters within 10 % |\n|---|---|---|---|---|---|---|"
    );
    let all: Vec<&HandResult> = results.iter().collect();
    let _ = writeln!(s, "{}", row("all", &all));
    for kind in HandKind::ALL {
        let rows: Vec<&HandResult> = results.iter().filter(|r| r.hand.kind == kind).collect();
        let _ = writeln!(s, "{}", row(kind.name(), &rows));
    }
    for rate in [1000.0, 90.0] {
        let rows: Vec<&HandResult> = results.iter().filter(|r| r.hand.rate_hz == rate).collect();
        let _ = writeln!(s, "{}", row(&format!("{rate} Hz"), &rows));
    }
    let mut scenes: Vec<&str> = results.iter().map(|r| r.scene.as_str()).collect();
    scenes.sort_unstable();
    scenes.dedup();
    for scene in scenes {
        let rows: Vec<&HandResult> = results.iter().filter(|r| r.scene == scene).collect();
        let _ = writeln!(s, "{}", row(scene, &rows));
    }
    let _ = writeln!(s, "\n{}", recovery_table(results));
    s
}

/// Per parameter: how often it is identifiable, recovered where it is and everywhere, and
/// how often the bootstrap interval holds the truth.
fn recovery_table(results: &[HandResult]) -> String {
    let all: Vec<Recovery> = results.iter().flat_map(|r| r.recovery()).collect();
    let mut names: Vec<&'static str> = all.iter().map(|r| r.name).collect();
    names.sort_unstable();
    names.dedup();
    let mut s = String::from(
        "| parameter | identifiable | recovered within 10 % where identifiable | recovered within 10 %, all | truth in the 95 % bootstrap interval |\n|---|---|---|---|---|\n",
    );
    for name in names {
        let v: Vec<&Recovery> = all.iter().filter(|r| r.name == name).collect();
        let count = |f: &dyn Fn(&&Recovery) -> bool| v.iter().filter(|r| f(r)).count();
        let ident = count(&|r| r.identifiable);
        let ok_ident = count(&|r| r.identifiable && r.ok);
        let covered_n = count(&|r| r.covered.is_some());
        let covered = if covered_n == 0 {
            "-".to_string()
        } else {
            pct(count(&|r| r.covered == Some(true)), covered_n)
        };
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} | {covered} |",
            pct(ident, v.len()),
            pct(ok_ident, ident),
            pct(count(&|r| r.ok), v.len())
        );
    }
    s
}

/// One line per hand: what went wrong where.
pub fn details(results: &[HandResult]) -> String {
    let mut s = String::new();
    for r in results {
        let p = &r.hand.script.operator;
        let fit = match (&r.fit, &r.fit_error) {
            (Some(f), _) => format!(
                "{} (held-out R² {:.4}, first order {:.4}) d {:.3} [{:.3}, {:.3}] g {:.3} speed {:.3}{} R² {:.3} tremor {:.2} mm win {:.3} s",
                f.quality.family.name,
                f.quality.family.held_out_r2,
                f.quality.family.first_order_r2,
                f.params.reaction_delay,
                f.quality.bootstrap.delay_s.lo,
                f.quality.bootstrap.delay_s.hi,
                f.gain,
                f.params.speed,
                if f.params.minimum_jerk { " mj" } else { "" },
                f.quality.r2_velocity,
                1000.0 * f.params.tremor,
                f.quality.smoothing_s
            ),
            (None, Some(e)) => format!("FAILED: {e}"),
            (None, None) => String::new(),
        };
        let t = |s: Option<f64>| s.map_or("-".to_string(), |t| format!("{t:.2}"));
        let _ = writeln!(
            s,
            "{:>3} {:<14} {:<16} {:>4} Hz d {:.3} lag {:.3} g {:.3} speed {:.3} tremor {:.2} mm tracker {:.2} mm intents {} | ttg {} -> {} {} route {} | {}",
            r.hand.id,
            r.hand.kind.name(),
            r.scene,
            r.hand.rate_hz,
            p.reaction_delay,
            p.lag,
            p.compliance * p.speed,
            p.speed,
            1000.0 * p.tremor,
            1000.0 * p.tracker_noise,
            r.hand.script.intent.len(),
            t(r.recorded.time_to_goal_s),
            t(r.replayed.as_ref().and_then(|x| x.time_to_goal_s)),
            if r.time_ok() { "ok" } else { "MISS" },
            if r.route_ok() { "ok" } else { "MISS" },
            fit
        );
    }
    s
}

/// The corpus's scenes: env1 (cube) and shapes (triangle) from `scenes_dir`
/// (`experiments/scenes`), and a generated single-storey floor of rooms (seed 3).
pub fn corpus_scenes(scenes_dir: &std::path::Path) -> Result<Vec<CorpusScene>, String> {
    use tandem_model::{BuildOptions, Scene, scene_generator};
    let build = |name: &str, scene: Scene, object: &str| {
        EnvironmentModel::build(scene, &BuildOptions::default())
            .map(|m| CorpusScene {
                name: name.to_string(),
                model: Arc::new(m),
                object: object.to_string(),
            })
            .map_err(|e| format!("{name}: {e}"))
    };
    let mut out = Vec::new();
    for (name, object) in [("env1", "cube"), ("shapes", "triangle")] {
        let path = scenes_dir.join(format!("{name}.toml"));
        let text =
            std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let scene = Scene::parse(&path.display().to_string(), &text, &mut |m| {
            std::fs::read(scenes_dir.join(m)).map_err(|e| e.to_string())
        })
        .map_err(|e| e.to_string())?;
        out.push(build(name, scene, object)?);
    }
    let generated = scene_generator::generate(&scene_generator::GeneratorConfig::rooms(3, 1));
    let scene = generated.parse().map_err(|e| e.to_string())?;
    out.push(build(&generated.name, scene, scene_generator::OBJECT_NAME)?);
    Ok(out)
}
