#![allow(clippy::unwrap_used, missing_docs)]
//! The certified local-path test (`CollisionChecker::segment_free`, pair by pair) against the
//! whole-object conservative advancement it replaced and against dense sampling, on random
//! 6-DoF segments in the shapes scene (the pierced wall), env1, the corridors scene (a
//! moving obstacle) and the housing (a closed mesh).

mod common;

use common::*;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use tandem_model::interpolate;
use tandem_model::{EnvironmentModel, SeededRng};
use tandem_planner::PlannerConfig;
use tandem_planner::{CollisionChecker, uniform_rotation};

/// The whole-object conservative advancement (before the pair-by-pair test): step by the
/// clearance of the whole object until the path is certified or a configuration is within
/// epsilon.
fn whole_object(c: &CollisionChecker<'_>, a: &Isometry3<f64>, b: &Isometry3<f64>) -> bool {
    if !c.valid(b) {
        return false;
    }
    let len = (b.translation.vector - a.translation.vector).norm()
        + c.radius * a.rotation.angle_to(&b.rotation);
    let mut s = 0.0_f64;
    loop {
        let q = if s >= 1.0 { *b } else { interpolate(a, b, s) };
        let remaining = len * (1.0 - s);
        let clear = c.clearance(&q, remaining + 2.0 * c.epsilon);
        if clear <= c.epsilon {
            return false;
        }
        if s >= 1.0 || clear > remaining {
            return true;
        }
        s = (s + (clear - 0.5 * c.epsilon) / len).min(1.0);
    }
}

/// The smallest clearance of `n + 1` evenly spaced configurations of the path.
fn sampled_clearance(
    c: &CollisionChecker<'_>,
    a: &Isometry3<f64>,
    b: &Isometry3<f64>,
    n: u32,
) -> f64 {
    (0..=n)
        .map(|i| c.clearance(&interpolate(a, b, f64::from(i) / f64::from(n)), 1.0))
        .fold(f64::INFINITY, f64::min)
}

/// A random segment: a uniform start in the workspace, an end up to `reach` away with a turn
/// of up to about a radian (a third of the segments keep the orientation).
fn random_segment(
    m: &EnvironmentModel,
    rng: &mut SeededRng,
    reach: f64,
) -> (Isometry3<f64>, Isometry3<f64>) {
    let w = &m.scene.workspace;
    let p = Vector3::from_fn(|k, _| rng.range(w.mins[k], w.maxs[k]));
    let d = Vector3::from_fn(|_, _| rng.range(-reach, reach));
    let q = uniform_rotation(rng);
    let turn = if rng.next_f64() < 1.0 / 3.0 {
        UnitQuaternion::identity()
    } else {
        UnitQuaternion::identity().slerp(&uniform_rotation(rng), 0.3)
    };
    let a = Isometry3::from_parts(Translation3::from(p), q);
    (
        a,
        Isometry3::from_parts(Translation3::from(p + d), turn * q),
    )
}

/// Checks `trials` random segments of `object` in `m`: the two tests agree except on paths
/// that graze an obstacle (sampled clearance within a few epsilon), an accepted path collides
/// nowhere along 400 samples, and both answers occur often among at least 100 valid starts.
fn check(m: &EnvironmentModel, object: &str, time: f64, trials: u32, seed: u64) {
    let shape = &m.object(object).unwrap().shape;
    let cfg = PlannerConfig::default();
    let c = CollisionChecker::new(m, shape, time, &cfg.rrt);
    let mut rng = SeededRng::new(seed);
    let (mut free, mut blocked, mut disagree) = (0, 0, 0);
    for _ in 0..trials {
        let (a, b) = random_segment(m, &mut rng, 0.8);
        if !c.valid(&a) {
            continue;
        }
        let new = c.segment_free(&a, &b);
        if new {
            free += 1;
            for i in 0..=400 {
                let q = interpolate(&a, &b, f64::from(i) / 400.0);
                assert!(
                    c.valid(&q),
                    "{object}: accepted path collides at {i}/400: {a} → {b}"
                );
            }
        } else {
            blocked += 1;
        }
        if new != whole_object(&c, &a, &b) {
            disagree += 1;
            let low = sampled_clearance(&c, &a, &b, 20_000);
            assert!(
                low <= 4.0 * c.epsilon,
                "{object}: tests disagree on a path {low} m clear"
            );
        }
    }
    let n = free + blocked;
    eprintln!("{object}: {free} free, {blocked} blocked, {disagree} disagreements");
    assert!(n >= 100, "{object}: only {n} valid starts");
    assert!(
        free > n / 5 && blocked > n / 5,
        "{object}: {free} free, {blocked} blocked"
    );
    assert!(disagree <= n / 50, "{object}: {disagree} disagreements");
}

#[test]
fn pair_by_pair_agrees_with_whole_object_in_shapes() {
    let m = paper_scene("shapes").unwrap();
    for (k, object) in ["triangle", "star", "circle"].into_iter().enumerate() {
        check(&m, object, 1.3, 600, 11 + k as u64);
    }
}

#[test]
fn pair_by_pair_agrees_with_whole_object_around_a_closed_mesh() {
    // The housing is a solid mesh: its surface is one more pair of the advancement.
    let m = paper_scene("housing").unwrap();
    let object = m.scene.objects[0].name.clone();
    check(&m, &object, 0.0, 600, 9);
}

#[test]
fn pair_by_pair_agrees_with_whole_object_in_env1_and_corridors() {
    check(&paper_scene("env1").unwrap(), "cube", 0.0, 400, 3);
    check(&build(CORRIDORS), "cube", 1.7, 400, 5);
}
