#![allow(clippy::unwrap_used, missing_docs)]
#![allow(
    clippy::disallowed_methods,
    reason = "test inputs and expected values with tolerances (issue 37)"
)]

use tandem_control::{AuthorityConfig, AuthorityController, AuthorityMode, ControlError};
use tandem_model::SeededRng;

const DT: f64 = 1e-3;

fn rotate_z(v: [f64; 3], angle: f64) -> [f64; 3] {
    let (s, c) = angle.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
}

fn scale(v: [f64; 3], k: f64) -> [f64; 3] {
    v.map(|x| x * k)
}

/// Runs `ticks` updates from `t0` with inputs from `f(t)`, checking that α never moves
/// faster than `r_max`; returns the time α first reached `alpha_min` (if it did) and the
/// last time.
fn run(
    ctl: &mut AuthorityController,
    t0: f64,
    ticks: usize,
    mut f: impl FnMut(f64) -> ([f64; 3], [f64; 3]),
    mut check: impl FnMut(f64, f64),
) -> f64 {
    let r_max = ctl.config().alpha_rate_max;
    let mut t = t0;
    for _ in 0..ticks {
        t += DT;
        let before = ctl.alpha();
        let (v, force) = f(t);
        let s = ctl.update(t, v, force);
        assert!(
            (s.alpha - before).abs() <= r_max * DT + 1e-12,
            "jump at t={t}"
        );
        check(t, s.alpha);
    }
    t
}

#[test]
fn a_user_following_the_guidance_keeps_authority_near_one() {
    let mut ctl = AuthorityController::new(AuthorityConfig::default()).unwrap();
    let mut rng = SeededRng::new(1);
    let mut min_alpha: f64 = 1.0;
    run(
        &mut ctl,
        0.0,
        5000,
        |t| {
            // Guidance slowly turning; the user follows within ±30° at varying speeds.
            let g = rotate_z([3.0, 0.0, 0.0], 0.5 * t);
            let v = rotate_z(scale(g, 1.0 / 3.0), rng.range(-0.52, 0.52));
            (scale(v, rng.range(0.0, 0.5)), g)
        },
        |_, a| min_alpha = min_alpha.min(a),
    );
    assert!(min_alpha >= 0.95, "α dropped to {min_alpha}");
    assert_eq!(ctl.state().mode, AuthorityMode::Following);
}

fn time_to_alpha_min(angle: f64) -> f64 {
    let cfg = AuthorityConfig::default();
    let mut ctl = AuthorityController::new(cfg.clone()).unwrap();
    let g = [2.0, 0.0, 0.0];
    let v = rotate_z([0.2, 0.0, 0.0], angle);
    let mut reached = None;
    run(
        &mut ctl,
        0.0,
        1000,
        |_| (v, g),
        |t, a| {
            if a <= cfg.alpha_min && reached.is_none() {
                reached = Some(t);
            }
        },
    );
    assert_eq!(ctl.state().mode, AuthorityMode::Exploring);
    assert_eq!(ctl.alpha(), cfg.alpha_min);
    reached.unwrap()
}

#[test]
fn pushing_elsewhere_drives_alpha_to_min_within_the_documented_time() {
    let cfg = AuthorityConfig::default();
    for (angle, d_raw) in [
        (std::f64::consts::FRAC_PI_2, 0.5),
        (-std::f64::consts::FRAC_PI_2, 0.5),
        (std::f64::consts::PI, 1.0),
        (2.0, 0.5 * (1.0 - 2.0f64.cos())),
    ] {
        let t = time_to_alpha_min(angle);
        eprintln!("angle {angle:.3} rad: α_min reached after {t:.3} s");
        let bound = cfg.time_to_alpha_min_bound(d_raw).unwrap();
        assert!(
            t <= bound + 2.0 * DT,
            "angle {angle}: {t} s > bound {bound} s"
        );
        assert!(t <= 0.5, "angle {angle}: {t} s > documented 0.5 s");
        let fastest = (1.0 - cfg.alpha_min) / cfg.alpha_rate_max;
        assert!(t >= fastest, "angle {angle}: {t} s faster than rate limit");
    }
    // The documented figure itself.
    assert!(cfg.time_to_alpha_min_bound(0.5).unwrap() <= 0.5);
    assert!(cfg.time_to_alpha_min_bound(0.29).is_none());
}

#[test]
fn alpha_recovers_when_the_user_follows_again() {
    let cfg = AuthorityConfig::default();
    let mut ctl = AuthorityController::new(cfg.clone()).unwrap();
    let g = [0.0, 1.0, 0.0];
    // Two seconds pushing against the guidance at high speed: d → 1.
    let t = run(&mut ctl, 0.0, 2000, |_| ([0.0, -0.5, 0.0], g), |_, _| {});
    assert_eq!(ctl.alpha(), cfg.alpha_min);
    assert!(ctl.state().disagreement > 0.99);
    let mut back = None;
    run(
        &mut ctl,
        t,
        1000,
        |_| ([0.0, 0.3, 0.0], g),
        |tt, a| {
            if a >= 0.95 && back.is_none() {
                back = Some(tt - t);
            }
        },
    );
    let back = back.unwrap();
    eprintln!("α ≥ 0.95 again after {back:.3} s");
    let bound = cfg.recovery_time_bound(0.95);
    assert!(back <= bound + 2.0 * DT, "{back} s > bound {bound} s");
    assert!(back <= 0.6, "{back} s > documented 0.6 s");
    assert_eq!(ctl.alpha(), 1.0);
    assert_eq!(ctl.state().mode, AuthorityMode::Following);
}

#[test]
fn an_idle_user_does_not_lose_authority() {
    let mut ctl = AuthorityController::new(AuthorityConfig::default()).unwrap();
    let mut rng = SeededRng::new(2);
    run(
        &mut ctl,
        0.0,
        5000,
        |t| {
            let g = [0.0, 0.0, 5.0];
            // Zero velocity half the time, otherwise tremor below idle_speed, any direction.
            let v = if t < 2.5 {
                [0.0; 3]
            } else {
                [0, 1, 2].map(|_| rng.range(-0.005, 0.005))
            };
            (v, g)
        },
        |_, a| assert_eq!(a, 1.0),
    );
}

#[test]
fn no_guidance_means_no_disagreement() {
    let mut ctl = AuthorityController::new(AuthorityConfig::default()).unwrap();
    run(
        &mut ctl,
        0.0,
        2000,
        |_| ([0.3, 0.0, 0.0], [0.0; 3]),
        |_, a| assert_eq!(a, 1.0),
    );
}

#[test]
fn alpha_stays_in_range_under_random_inputs() {
    let cfg = AuthorityConfig::default();
    let mut ctl = AuthorityController::new(cfg.clone()).unwrap();
    let mut rng = SeededRng::new(3);
    let mut t = 0.0;
    let mut explored = false;
    for _ in 0..200_000 {
        t += match rng.index(4) {
            0 => 0.0,
            1 => rng.range(0.0, 0.3),
            _ => DT,
        };
        let speed = rng.range(0.0, 2.0) * rng.range(0.0, 1.0);
        let v = [0, 1, 2].map(|_| rng.range(-1.0, 1.0) * speed);
        let f = if rng.index(10) == 0 {
            [0.0; 3]
        } else {
            [0, 1, 2].map(|_| rng.normal() * 3.0)
        };
        let s = ctl.update(t, v, f);
        assert!(s.alpha.is_finite() && (cfg.alpha_min..=1.0).contains(&s.alpha));
        assert!((0.0..=1.0).contains(&s.disagreement));
        assert!((0.0..=1.0).contains(&s.raw_disagreement));
        explored |= s.mode == AuthorityMode::Exploring;
    }
    assert!(explored);
}

#[test]
fn bad_inputs_change_nothing() {
    let mut ctl = AuthorityController::new(AuthorityConfig::default()).unwrap();
    let t = run(
        &mut ctl,
        0.0,
        100,
        |_| ([0.0, 0.5, 0.0], [1.0, 0.0, 0.0]),
        |_, _| {},
    );
    let before = ctl.state();
    assert_eq!(ctl.update(f64::NAN, [0.0; 3], [1.0, 0.0, 0.0]), before);
    assert_eq!(ctl.update(t - 1.0, [0.0; 3], [1.0, 0.0, 0.0]), before);
    let s = ctl.update(t + DT, [f64::NAN, 0.0, 0.0], [1.0, 0.0, 0.0]);
    assert_eq!(s.disagreement, before.disagreement);
    assert!(s.alpha.is_finite());
}

#[test]
fn config_validation_and_serde_defaults() {
    let cfg: AuthorityConfig = serde_json::from_str("{}").unwrap();
    assert_eq!(cfg, AuthorityConfig::default());
    cfg.validate().unwrap();
    let json = serde_json::to_string(&cfg).unwrap();
    assert_eq!(serde_json::from_str::<AuthorityConfig>(&json).unwrap(), cfg);
    assert!(serde_json::from_str::<AuthorityConfig>(r#"{"alpha": 1}"#).is_err());

    let bad = |c: AuthorityConfig, field: &str| {
        let e = AuthorityController::new(c).unwrap_err();
        match &e {
            ControlError::InvalidConfig { field: f, .. } => assert_eq!(*f, field, "{e}"),
            other => panic!("{other}"),
        }
        e.to_string()
    };
    let d = AuthorityConfig::default;
    let msg = bad(
        AuthorityConfig {
            alpha_min: 0.0,
            ..d()
        },
        "alpha_min",
    );
    assert!(msg.contains("(0, 1]"), "{msg}");
    bad(
        AuthorityConfig {
            alpha_min: 1.5,
            ..d()
        },
        "alpha_min",
    );
    bad(
        AuthorityConfig {
            disagreement_tau_s: 0.0,
            ..d()
        },
        "disagreement_tau_s",
    );
    bad(
        AuthorityConfig {
            disagreement_tau_s: f64::NAN,
            ..d()
        },
        "disagreement_tau_s",
    );
    let msg = bad(
        AuthorityConfig {
            enter_exploring: 0.1,
            leave_exploring: 0.2,
            ..d()
        },
        "enter_exploring",
    );
    assert!(msg.contains("leave_exploring"), "{msg}");
    bad(
        AuthorityConfig {
            full_speed: 0.005,
            ..d()
        },
        "full_speed",
    );
    bad(
        AuthorityConfig {
            alpha_rate_max: 1.0,
            ..d()
        },
        "alpha_rate_max",
    );
    // α_min = 1 is valid: guidance never scaled down.
    let mut ctl = AuthorityController::new(AuthorityConfig {
        alpha_min: 1.0,
        ..d()
    })
    .unwrap();
    for k in 1..1000 {
        assert_eq!(
            ctl.update(k as f64 * DT, [0.0, -1.0, 0.0], [0.0, 1.0, 0.0])
                .alpha,
            1.0
        );
    }
}

#[test]
fn state_serialises_small() {
    let mut ctl = AuthorityController::new(AuthorityConfig::default()).unwrap();
    let s = ctl.update(0.5, [0.0; 3], [0.0; 3]);
    let json = serde_json::to_string(&s).unwrap();
    assert!(json.contains("\"mode\":\"following\""), "{json}");
    assert!(json.len() < 120, "{json}");
    assert_eq!(
        serde_json::from_str::<tandem_control::AuthorityState>(&json).unwrap(),
        s
    );
}
