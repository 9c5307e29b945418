#![allow(clippy::unwrap_used, missing_docs)]
#![allow(
    clippy::disallowed_methods,
    reason = "test inputs and expected values with tolerances (issue 37)"
)]

use tandem_control::{
    Candidate, ControlError, IntentConfig, IntentDecision, IntentEstimate, IntentPredictor,
    MAX_CANDIDATES,
};
use tandem_model::{BorderId, Region, SeededRng};

const DT: f64 = 1e-3;

/// A place [0, 2]³ with one border in the middle of each side face of x and y:
/// 10 → +x, 11 → −x, 12 → +y, 13 → −y. Given out of id order on purpose.
fn borders() -> Vec<Candidate> {
    let b = |id: u32, min: [f64; 3], max: [f64; 3]| {
        let region = Region { min, max };
        Candidate::from((BorderId(id), region.center(), region))
    };
    vec![
        b(12, [0.8, 1.9, 0.8], [1.2, 2.1, 1.2]),
        b(10, [1.9, 0.8, 0.8], [2.1, 1.2, 1.2]),
        b(13, [0.8, -0.1, 0.8], [1.2, 0.1, 1.2]),
        b(11, [-0.1, 0.8, 0.8], [0.1, 1.2, 1.2]),
    ]
}

const CENTRE: [f64; 3] = [1.0, 1.0, 1.0];
const PLUS_X: BorderId = BorderId(10);
const PLUS_Y: BorderId = BorderId(12);

fn check_probabilities(e: &IntentEstimate) {
    let sum: f64 = e.probabilities.iter().map(|p| p.probability).sum();
    assert!((sum - 1.0).abs() < 1e-9, "sum {sum}");
    assert!(
        e.probabilities
            .iter()
            .all(|p| p.probability.is_finite() && (0.0..=1.0).contains(&p.probability))
    );
    assert!(
        e.probabilities
            .windows(2)
            .all(|w| w[0].border < w[1].border)
    );
}

/// Moves from `from` with constant velocity `v` for `secs`, returning every estimate.
fn drive(
    ip: &mut IntentPredictor,
    t0: f64,
    from: [f64; 3],
    v: [f64; 3],
    secs: f64,
) -> Vec<IntentEstimate> {
    let n = (secs / DT).round() as usize;
    (1..=n)
        .map(|k| {
            let dt = k as f64 * DT;
            let e = ip.update(t0 + dt, [0, 1, 2].map(|i| from[i] + v[i] * dt));
            check_probabilities(&e);
            e
        })
        .collect()
}

fn replans(es: &[IntentEstimate]) -> Vec<(f64, BorderId)> {
    es.iter()
        .filter_map(|e| match e.decision {
            IntentDecision::Replan { via, .. } => Some((e.t, via)),
            _ => None,
        })
        .collect()
}

#[test]
fn heading_for_another_border_replans_after_the_dwell_and_not_before() {
    let cfg = IntentConfig::default();
    let mut ip = IntentPredictor::new(cfg.clone()).unwrap();
    ip.reset(&borders(), Some(PLUS_X), 0.0, CENTRE).unwrap();
    // At S the estimate is the prior: planned border twice as likely as each other.
    let e0 = *ip.estimate();
    check_probabilities(&e0);
    assert!((e0.probability(PLUS_X) - 0.4).abs() < 1e-12);
    assert_eq!(e0.most_likely, Some(PLUS_X));

    let es = drive(&mut ip, 0.0, CENTRE, [0.0, 0.3, 0.0], 2.5);
    let dominates = es
        .iter()
        .find(|e| e.most_likely == Some(PLUS_Y) && e.probability(PLUS_Y) >= cfg.threshold)
        .unwrap()
        .t;
    let r = replans(&es);
    assert_eq!(r.len(), 1, "exactly one re-plan: {r:?}");
    let (t_replan, via) = r[0];
    eprintln!("P(+y) ≥ threshold at {dominates:.3} s, re-plan at {t_replan:.3} s");
    assert_eq!(via, PLUS_Y);
    assert!(
        t_replan - dominates >= cfg.dwell_s - 1e-9,
        "before the dwell"
    );
    assert!(
        t_replan - dominates <= cfg.dwell_s + 2.0 * DT,
        "late: {t_replan} vs {dominates}"
    );
    // In between it is being considered.
    for e in es.iter().filter(|e| e.t >= dominates && e.t < t_replan) {
        assert!(matches!(e.decision, IntentDecision::Considering { via, .. } if via == PLUS_Y));
    }
    // Before it, nothing is decided; at the end P(+y) dominates strongly.
    assert!(
        es.iter()
            .filter(|e| e.t < dominates)
            .all(|e| e.decision == IntentDecision::Keep)
    );
    assert!(es.last().unwrap().probability(PLUS_Y) > 0.9);
    assert!(ip.has_decided());

    // Re-armed only by a reset: a new step, planned +y, heading back toward +x.
    let q = [1.0, 1.75, 1.0];
    ip.reset(&borders(), Some(PLUS_Y), 2.5, q).unwrap();
    assert!(!ip.has_decided());
    let es = drive(&mut ip, 2.5, q, [0.3, -0.25, 0.0], 2.5);
    let r = replans(&es);
    assert_eq!(r.len(), 1, "{r:?}");
    assert_eq!(r[0].1, PLUS_X);
}

#[test]
fn heading_for_the_planned_border_never_replans() {
    for horizon_s in [Some(1.5), None] {
        let cfg = IntentConfig {
            horizon_s,
            ..IntentConfig::default()
        };
        let mut ip = IntentPredictor::new(cfg).unwrap();
        ip.reset(&borders(), Some(PLUS_X), 0.0, CENTRE).unwrap();
        let es = drive(&mut ip, 0.0, CENTRE, [0.3, 0.0, 0.0], 3.0);
        assert!(es.iter().all(|e| e.decision == IntentDecision::Keep));
        assert!(es.last().unwrap().probability(PLUS_X) > 0.9);
        assert_eq!(es.last().unwrap().most_likely, Some(PLUS_X));
        // Diagonal-ish toward the planned border, slightly off: still no re-plan.
        ip.reset(&borders(), Some(PLUS_X), 10.0, CENTRE).unwrap();
        let es = drive(&mut ip, 10.0, CENTRE, [0.3, 0.1, 0.05], 2.5);
        assert!(replans(&es).is_empty());
    }
}

#[test]
fn whole_step_variant_also_detects_a_straight_motion() {
    let cfg = IntentConfig {
        horizon_s: None,
        ..IntentConfig::default()
    };
    let mut ip = IntentPredictor::new(cfg).unwrap();
    ip.reset(&borders(), Some(PLUS_X), 0.0, CENTRE).unwrap();
    let es = drive(&mut ip, 0.0, CENTRE, [0.0, -0.3, 0.0], 2.5);
    let r = replans(&es);
    assert_eq!(r.len(), 1);
    assert_eq!(r[0].1, BorderId(13));
    // Path cost is the length from S.
    assert!((es.last().unwrap().path_cost - 0.75).abs() < 1e-9);
}

#[test]
fn a_late_change_of_mind_is_noticed_with_the_sliding_window() {
    let mut ip = IntentPredictor::new(IntentConfig::default()).unwrap();
    ip.reset(&borders(), Some(PLUS_X), 0.0, CENTRE).unwrap();
    // Two seconds along the plan (0.1 m/s), then turn toward +y.
    let es = drive(&mut ip, 0.0, CENTRE, [0.1, 0.0, 0.0], 2.0);
    assert!(replans(&es).is_empty());
    let q = [1.2, 1.0, 1.0];
    let es = drive(&mut ip, 2.0, q, [0.0, 0.3, 0.0], 2.5);
    let r = replans(&es);
    assert_eq!(r.len(), 1, "{r:?}");
    assert_eq!(r[0].1, PLUS_Y);
    eprintln!("late change noticed at {:.3} s (turn at 2 s)", r[0].0);
    assert!(r[0].0 < 2.0 + 2.0, "noticed at {}", r[0].0);
}

#[test]
fn wiggling_noise_does_not_trigger() {
    let mut ip = IntentPredictor::new(IntentConfig::default()).unwrap();
    let mut rng = SeededRng::new(11);
    for planned in [Some(PLUS_X), None] {
        ip.reset(&borders(), planned, 0.0, CENTRE).unwrap();
        let mut max_other: f64 = 0.0;
        for k in 1..=10_000 {
            let t = k as f64 * DT;
            // Hand tremor: ±1 cm around the start, 8 Hz wobble plus white noise.
            let w = (std::f64::consts::TAU * 8.0 * t).sin() * 0.008;
            let q = [0, 1, 2].map(|i| CENTRE[i] + w + rng.range(-0.002, 0.002));
            let e = ip.update(t, q);
            check_probabilities(&e);
            assert_eq!(e.decision, IntentDecision::Keep, "t = {t}");
            for p in e.probabilities.iter().filter(|p| Some(p.border) != planned) {
                max_other = max_other.max(p.probability);
            }
        }
        assert!(max_other < 0.5, "{max_other}");
    }
}

#[test]
fn probabilities_are_finite_and_normalised_for_random_scenes() {
    let mut rng = SeededRng::new(5);
    let mut ip = IntentPredictor::new(IntentConfig {
        rationality: 50.0,
        ..IntentConfig::default()
    })
    .unwrap();
    for round in 0..50 {
        let n = 1 + rng.index(MAX_CANDIDATES);
        // Scale up to 1e6 m: exp(−β·V) alone would underflow.
        let scale = if round % 5 == 0 { 1e6 } else { 5.0 };
        let cands: Vec<Candidate> = (0..n)
            .map(|i| {
                let c = [0, 1, 2].map(|_| rng.range(-scale, scale));
                let h = rng.range(0.01, 0.5);
                let region = Region {
                    min: c.map(|x| x - h),
                    max: c.map(|x| x + h),
                };
                Candidate::from((BorderId((n - i) as u32 * 3), c, region))
            })
            .collect();
        let planned = (rng.index(2) == 0).then(|| cands[rng.index(n)].border);
        let mut q = [0.0; 3];
        let mut t = round as f64 * 100.0;
        ip.reset(&cands, planned, t, q).unwrap();
        for _ in 0..500 {
            t += if rng.index(5) == 0 { 0.0 } else { DT };
            for x in &mut q {
                *x += rng.range(-0.01, 0.01) * if round % 5 == 0 { 1e4 } else { 1.0 };
            }
            let e = ip.update(t, q);
            assert_eq!(e.probabilities.len(), n);
            check_probabilities(&e);
            assert!(e.most_likely.is_some());
        }
    }
}

#[test]
fn reset_errors_and_bad_inputs() {
    let mut ip = IntentPredictor::new(IntentConfig::default()).unwrap();
    // Without candidates: empty estimate, no decision.
    let e = ip.update(0.1, CENTRE);
    assert!(e.probabilities.is_empty() && e.most_likely.is_none());
    assert_eq!(e.decision, IntentDecision::Keep);

    let many: Vec<Candidate> = (0..17)
        .map(|i| {
            let mut c = borders()[0];
            c.border = BorderId(i);
            c
        })
        .collect();
    assert!(matches!(
        ip.reset(&many, None, 0.0, CENTRE),
        Err(ControlError::TooManyCandidates { count: 17, max: 16 })
    ));
    let mut dup = borders();
    dup[1].border = dup[0].border;
    assert_eq!(
        ip.reset(&dup, None, 0.0, CENTRE),
        Err(ControlError::DuplicateCandidate(PLUS_Y))
    );
    assert_eq!(
        ip.reset(&borders(), Some(BorderId(99)), 0.0, CENTRE),
        Err(ControlError::PlannedNotACandidate(BorderId(99)))
    );
    let mut bad = borders();
    bad[2].region.min[0] = f64::NAN;
    assert_eq!(
        ip.reset(&bad, None, 0.0, CENTRE),
        Err(ControlError::InvalidCandidate(BorderId(13)))
    );
    assert!(ip.reset(&borders(), None, f64::NAN, CENTRE).is_err());
    assert!(ip.candidates().is_empty());

    // Non-finite or backwards inputs are ignored and never repeat a Replan.
    let cfg = IntentConfig {
        dwell_s: 0.0,
        ..IntentConfig::default()
    };
    let mut ip = IntentPredictor::new(cfg).unwrap();
    ip.reset(&borders(), Some(PLUS_X), 0.0, CENTRE).unwrap();
    let es = drive(&mut ip, 0.0, CENTRE, [0.0, 0.3, 0.0], 1.0);
    assert_eq!(replans(&es).len(), 1);
    let last = *ip.estimate();
    let e = ip.update(f64::NAN, CENTRE);
    assert_eq!(e.decision, IntentDecision::Keep);
    assert_eq!(e.probabilities, last.probabilities);
    assert_eq!(
        ip.update(0.5, [f64::INFINITY; 3]).decision,
        IntentDecision::Keep
    );
}

#[test]
fn config_validation_and_serde() {
    let cfg: IntentConfig = serde_json::from_str("{}").unwrap();
    assert_eq!(cfg, IntentConfig::default());
    let cfg: IntentConfig = serde_json::from_str(r#"{"horizon_s": null}"#).unwrap();
    assert_eq!(cfg.horizon_s, None);
    let bad = |c: IntentConfig, field: &str| match IntentPredictor::new(c).unwrap_err() {
        ControlError::InvalidConfig {
            field: f, reason, ..
        } => {
            assert_eq!(f, field, "{reason}")
        }
        other => panic!("{other}"),
    };
    let d = IntentConfig::default;
    bad(
        IntentConfig {
            rationality: 0.0,
            ..d()
        },
        "rationality",
    );
    bad(
        IntentConfig {
            threshold: 1.5,
            ..d()
        },
        "threshold",
    );
    bad(
        IntentConfig {
            threshold: f64::NAN,
            ..d()
        },
        "threshold",
    );
    bad(
        IntentConfig {
            dwell_s: -1.0,
            ..d()
        },
        "dwell_s",
    );
    bad(
        IntentConfig {
            horizon_s: Some(0.0),
            ..d()
        },
        "horizon_s",
    );
    bad(
        IntentConfig {
            horizon_s: Some(1e9),
            ..d()
        },
        "horizon_s",
    );
    bad(
        IntentConfig {
            planned_prior: 0.0,
            ..d()
        },
        "planned_prior",
    );

    // The estimate round-trips through JSON (it is recorded to MCAP).
    let mut ip = IntentPredictor::new(d()).unwrap();
    ip.reset(&borders(), Some(PLUS_X), 0.0, CENTRE).unwrap();
    let es = drive(&mut ip, 0.0, CENTRE, [0.0, 0.3, 0.0], 1.0);
    for e in [
        es[0],
        *es.iter()
            .find(|e| e.decision != IntentDecision::Keep)
            .unwrap(),
    ] {
        let json = serde_json::to_string(&e).unwrap();
        let back: IntentEstimate = serde_json::from_str(&json).unwrap();
        assert_eq!(back, e, "{json}");
    }
    let json = serde_json::to_string(&IntentDecision::Replan {
        via: PLUS_Y,
        probability: 0.8,
    })
    .unwrap();
    assert_eq!(json, r#"{"kind":"replan","via":12,"probability":0.8}"#);
}
