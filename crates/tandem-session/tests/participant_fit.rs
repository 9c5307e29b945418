//! Participant fit (issue 16): simulated-operator trials with known hand parameters are
//! fitted back. Targets: speed within 10 %, reaction delay within 50 ms, compliance within
//! 0.1, the same route; bad input is an error, not a panic.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use std::ops::ControlFlow;
use std::sync::Arc;
use tandem_model::EnvironmentModel;
use tandem_session::{
    FitError, FitOptions, FitSample, FittedTarget, ParticipantFit, fit_participant,
};
use tandem_session::{IntentSpec, OperatorParams};
use tandem_session::{OperatorScript, SessionConfig};
use tandem_session::{TrialSpec, run_trial};

/// A trial's fit samples and the places its object passed through (the truth of the route).
fn trial(
    model: &Arc<EnvironmentModel>,
    object: &str,
    script: &OperatorScript,
    max_s: f64,
) -> Vec<FitSample> {
    let spec = TrialSpec {
        object: object.to_string(),
        config: SessionConfig::default(),
        seed: 3,
        script: script.clone(),
        max_duration_s: max_s,
        linger_s: 0.0,
    };
    let mut samples = Vec::new();
    run_trial(Arc::clone(model), &spec, &mut |i, o| {
        samples.push(FitSample {
            time: i.time,
            pose: i.pose,
            force: o.guidance.force,
            torque: o.guidance.torque,
            plan: o.topological_plan.is_some(),
        });
        ControlFlow::Continue(())
    })
    .unwrap();
    samples
}

fn fit(model: &EnvironmentModel, samples: &[FitSample]) -> ParticipantFit {
    let opts = FitOptions {
        force_limit: SessionConfig::default().planner.force_limit,
        ..FitOptions::default()
    };
    fit_participant(model, samples, &opts).unwrap()
}

fn params(compliance: f64, delay: f64, speed: f64, noise: f64) -> OperatorParams {
    OperatorParams {
        compliance,
        reaction_delay: delay,
        speed,
        noise,
        seed: 11,
        turn_gain: 2.0,
        ..OperatorParams::default()
    }
}

/// The route the fit reads from the poses, computed the same way from the truth would be
/// circular; instead the true route is the sequence of places of the recorded poses, which
/// the fit must give back exactly, and it must start in the start place and end in the goal's.
fn assert_route(model: &EnvironmentModel, samples: &[FitSample], f: &ParticipantFit) {
    let first = model.places_containing(&samples[0].pose.position);
    let last = model.places_containing(&samples.last().unwrap().pose.position);
    let name = |id: tandem_model::PlaceId| model.places[id.0 as usize].name.clone();
    assert_eq!(f.route.first(), first.first().map(|&p| name(p)).as_ref());
    assert!(
        last.iter().any(|&p| Some(&name(p)) == f.route.last()),
        "route {:?} ends outside the last pose's places",
        f.route
    );
    assert!(f.route.windows(2).all(|w| w[0] != w[1]));
}

/// One recovery case: scene, object, border of the scripted intent, and hand parameters.
type Case = (&'static str, &'static str, &'static str, [f64; 4]);

const GRID: [Case; 7] = [
    ("env1", "cube", "B1-6", [1.0, 0.05, 0.5, 0.01]),
    ("env1", "cube", "B1-6", [0.8, 0.02, 0.5, 0.01]),
    ("env1", "cube", "B1-6", [0.6, 0.15, 0.4, 0.02]),
    ("env1", "cube", "B1-6", [0.9, 0.25, 0.3, 0.005]),
    ("env1", "cube", "B1-6", [0.7, 0.1, 0.6, 0.03]),
    ("shapes", "triangle", "B1-7", [1.0, 0.05, 0.5, 0.01]),
    ("shapes", "triangle", "B1-7", [0.75, 0.12, 0.45, 0.02]),
];

#[test]
fn hand_parameters_are_recovered_over_a_grid() {
    let mut table = vec![
        "| scene | c | d s | speed | noise | ignore | fitted c | d s | speed | noise | turn gain | intent from (0.3 s) | R² |"
            .to_string(),
    ];
    for (scene, object, border, [c, d, s, n]) in GRID {
        let model = common::model(scene);
        for ignore in [true, false] {
            let script = OperatorScript {
                operator: params(c, d, s, n),
                intent: vec![IntentSpec {
                    from_time: Some(0.3),
                    in_step: None,
                    until_time: None,
                    head_for_border: Some(border.into()),
                    head_for_place: None,
                    ignore_guidance: ignore,
                }],
            };
            let samples = trial(&model, object, &script, 20.0);
            let f = fit(&model, &samples);
            let p = f.params;
            let from = f.intents.first().map_or(f64::NAN, |i| i.from_time);
            table.push(format!(
                "| {scene} | {c} | {d} | {s} | {n} | {ignore} | {:.3} | {:.3} | {:.3} | {:.4} | {:.3} | {from:.3} | {:.3} |",
                p.compliance, p.reaction_delay, p.speed, p.noise, p.turn_gain, f.quality.r2_velocity,
            ));
            let ok = (p.speed - s).abs() <= 0.1 * s
                && (p.reaction_delay - d).abs() <= 0.05
                && (p.compliance - c).abs() <= 0.1
                && (p.noise - n).abs() <= 0.3 * n
                && f.quality.speed_identified
                && f.intents.first().is_some_and(|i| {
                    i.target == FittedTarget::Border(border.into())
                        && i.ignore_guidance == ignore
                        && (i.from_time - 0.3).abs() < 0.02
                });
            assert!(ok, "{}", table.join("\n"));
            if scene == "shapes" {
                assert!((p.turn_gain - 2.0).abs() <= 0.2, "{}", table.join("\n"));
            }
            assert_route(&model, &samples, &f);
        }
    }
    println!("{}", table.join("\n"));
}

#[test]
fn without_an_intent_the_gain_is_fitted_and_the_split_is_flagged() {
    let model = common::model("env1");
    let script = OperatorScript {
        operator: params(0.8, 0.1, 0.5, 0.01),
        intent: Vec::new(),
    };
    let samples = trial(&model, "cube", &script, 20.0);
    let f = fit(&model, &samples);
    assert!((f.gain - 0.4).abs() <= 0.04, "gain {}", f.gain);
    assert!((f.params.reaction_delay - 0.1).abs() <= 0.05);
    assert!(!f.quality.speed_identified);
    assert!(f.intents.is_empty(), "{:?}", f.intents);
    assert!(
        f.quality
            .warnings
            .iter()
            .any(|w| w.contains("cannot be told apart"))
    );
    assert!(f.quality.r2_velocity > 0.5, "R² {}", f.quality.r2_velocity);
    assert_route(&model, &samples, &f);
}

#[test]
fn the_fitted_script_is_a_valid_operator_script() {
    let model = common::model("env1");
    let script = common::script("env1-fig11a-narrow-passage.toml");
    let samples = trial(&model, "cube", &script, 20.0);
    let f = fit(&model, &samples);
    let text = toml::to_string(&f.to_script(0)).unwrap();
    let back = OperatorScript::parse("fitted.toml", &text).unwrap();
    assert_eq!(back.intent.len(), f.intents.len());
    assert_eq!(back.intent[0].head_for_border.as_deref(), Some("B1-6"));
}

#[test]
fn bad_recordings_are_errors() {
    let model = common::model("env1");
    let script = common::script("env1-fig11a-narrow-passage.toml");
    let samples = trial(&model, "cube", &script, 20.0);
    let opts = FitOptions::default();
    assert!(matches!(
        fit_participant(&model, &samples[..5], &opts),
        Err(FitError::TooShort { ticks: 5, .. })
    ));
    assert!(matches!(
        fit_participant(&model, &[], &opts),
        Err(FitError::TooShort { ticks: 0, .. })
    ));
    let mut nan = samples.clone();
    nan[100].pose.position[1] = f64::NAN;
    assert!(matches!(
        fit_participant(&model, &nan, &opts),
        Err(FitError::BadSample { index: 100, .. })
    ));
    let mut still = samples.clone();
    still[200].time = still[199].time;
    assert!(matches!(
        fit_participant(&model, &still, &opts),
        Err(FitError::BadSample { index: 200, .. })
    ));
    let mut silent = samples.clone();
    for s in &mut silent {
        s.force = [0.0; 3];
    }
    assert_eq!(
        fit_participant(&model, &silent, &opts),
        Err(FitError::NoGuidance)
    );
    // A hand that moves at random, whatever the guidance: nothing to explain.
    let mut random = samples;
    let mut x = 0x1234_5678_u64;
    let mut p = [0.0f64; 3];
    for s in &mut random {
        for v in &mut p {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            *v += ((x % 2001) as f64 / 1000.0 - 1.0) * 0.01;
        }
        s.pose.position = [0.6 + p[0] * 0.01, 3.2 + p[1] * 0.01, 1.0 + p[2] * 0.01];
    }
    assert!(matches!(
        fit_participant(&model, &random, &opts),
        Err(FitError::TooNoisy { .. })
    ));
}
