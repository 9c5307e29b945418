#![allow(clippy::unwrap_used, missing_docs)]
#![allow(
    clippy::disallowed_methods,
    reason = "test inputs and expected values with tolerances (issue 37)"
)]

use tandem_control::{ControlError, Ring, Trajectory, TrajectoryConfig};
use tandem_model::Pose;

fn small() -> TrajectoryConfig {
    TrajectoryConfig {
        session_period_s: 0.01,
        session_capacity: 50,
        step_period_s: 0.0,
        step_capacity: 1000,
        velocity_window_s: 0.05,
        recent_capacity: 256,
    }
}

#[test]
fn totals_decimation_and_velocity_of_a_straight_motion() {
    let mut tr = Trajectory::new(small()).unwrap();
    // 0.2 m/s along x at 1 kHz for 0.3 s.
    for k in 0..=300 {
        let t = k as f64 * 1e-3;
        tr.push(t, Pose::from_position([0.2 * t, 1.0, 0.0]))
            .unwrap();
    }
    assert!((tr.path_length() - 0.06).abs() < 1e-12);
    assert!((tr.duration() - 0.3).abs() < 1e-12);
    assert_eq!(tr.push_count(), 301);
    // One kept every 10 ms: 31 samples (capacity 50).
    assert_eq!(tr.samples().len(), 31);
    let v = tr.velocity();
    assert!((v[0] - 0.2).abs() < 1e-9 && v[1].abs() < 1e-12, "{v:?}");
    let s = tr.summary();
    assert_eq!(s.step_index, 0);
    assert!((s.step_cost_m - 0.06).abs() < 1e-12);
}

#[test]
fn session_ring_keeps_the_newest_samples() {
    let mut tr = Trajectory::new(small()).unwrap();
    for k in 0..=2000 {
        let t = k as f64 * 1e-3;
        tr.push(t, Pose::from_position([t, 0.0, 0.0])).unwrap();
    }
    let ring = tr.samples();
    assert_eq!(ring.len(), 50);
    assert!((ring.newest().unwrap().t - 2.0).abs() < 1e-9);
    assert!((ring.oldest().unwrap().t - 1.51).abs() < 1e-9);
    let ts: Vec<f64> = ring.iter().map(|s| s.t).collect();
    assert!(ts.windows(2).all(|w| w[1] > w[0]));
    // Totals are over the whole session, not only what the ring holds.
    assert!((tr.path_length() - 2.0).abs() < 1e-9);
}

#[test]
fn zero_dt_gives_zero_velocity_and_backwards_time_is_rejected() {
    let mut tr = Trajectory::new(small()).unwrap();
    assert_eq!(tr.velocity(), [0.0; 3]);
    tr.push(1.0, Pose::from_position([0.0; 3])).unwrap();
    assert_eq!(tr.velocity(), [0.0; 3]);
    tr.push(1.0, Pose::from_position([1.0, 0.0, 0.0])).unwrap();
    let v = tr.velocity();
    assert_eq!(v, [0.0; 3]);
    assert!(matches!(
        tr.push(0.5, Pose::IDENTITY),
        Err(ControlError::TimeWentBackwards { .. })
    ));
    assert!(matches!(
        tr.push(f64::NAN, Pose::IDENTITY),
        Err(ControlError::NonFinite { .. })
    ));
    assert!(matches!(
        tr.push(2.0, Pose::from_position([f64::INFINITY, 0.0, 0.0])),
        Err(ControlError::NonFinite { .. })
    ));
    assert_eq!(tr.push_count(), 2);
}

#[test]
fn velocity_uses_the_window_not_the_last_tick() {
    let mut tr = Trajectory::new(small()).unwrap();
    // Jittery timestamps: a sample every 1 ms, positions exactly on a 0.5 m/s line,
    // and one duplicated timestamp inside the window.
    let mut t = 0.0;
    for k in 0..100 {
        tr.push(t, Pose::from_position([0.0, 0.5 * t, 0.0]))
            .unwrap();
        if k != 80 {
            t += 1e-3;
        }
    }
    let v = tr.velocity();
    assert!((v[1] - 0.5).abs() < 1e-9, "{v:?}");
}

#[test]
fn step_trajectory_resets_at_each_step() {
    let mut tr = Trajectory::new(small()).unwrap();
    tr.begin_step(); // before any sample: the step starts at the next one
    for k in 0..=100 {
        let t = k as f64 * 1e-2;
        tr.push(t, Pose::from_position([t, 0.0, 0.0])).unwrap();
    }
    assert!((tr.step().cost() - 1.0).abs() < 1e-12);
    assert_eq!(tr.step().start().unwrap().t, 0.0);
    tr.begin_step();
    let step = tr.step();
    assert_eq!(step.index(), 2);
    assert_eq!(step.cost(), 0.0);
    assert_eq!(step.start().unwrap().position(), [1.0, 0.0, 0.0]);
    assert_eq!(step.samples().len(), 1);
    for k in 1..=10 {
        let t = 1.0 + k as f64 * 1e-2;
        tr.push(t, Pose::from_position([1.0, 0.1 * k as f64, 0.0]))
            .unwrap();
    }
    let step = tr.step();
    assert!((step.cost() - 1.0).abs() < 1e-12);
    assert!((step.duration() - 0.1).abs() < 1e-12);
    assert_eq!(step.samples().len(), 11);
    assert!((tr.path_length() - 2.0).abs() < 1e-12);
}

#[test]
fn ring_push_pop_wraps() {
    let mut r: Ring<u32> = Ring::new(3);
    for i in 0..5 {
        r.push(i);
    }
    assert!(r.is_full());
    assert_eq!(r.iter().collect::<Vec<_>>(), vec![2, 3, 4]);
    assert_eq!(r.pop_oldest(), Some(2));
    r.push(5);
    assert_eq!(r.iter().collect::<Vec<_>>(), vec![3, 4, 5]);
    assert_eq!(r.newest(), Some(5));
    r.clear();
    assert!(r.is_empty() && r.pop_oldest().is_none());
}

#[test]
fn invalid_config_is_rejected_with_a_clear_message() {
    let cfg = TrajectoryConfig {
        velocity_window_s: 0.0,
        ..TrajectoryConfig::default()
    };
    let err = Trajectory::new(cfg).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("velocity_window_s") && msg.contains("> 0"),
        "{msg}"
    );
    let cfg: TrajectoryConfig = serde_json::from_str(r#"{"recent_capacity": 1}"#).unwrap();
    assert!(cfg.validate().is_err());
}

#[test]
fn ring_capacities_are_bounded_before_anything_is_allocated() {
    use tandem_control::MAX_RING_CAPACITY;
    let huge = 1usize << 62;
    for set in [
        |c: &mut TrajectoryConfig, v| c.session_capacity = v,
        |c: &mut TrajectoryConfig, v| c.step_capacity = v,
        |c: &mut TrajectoryConfig, v| c.recent_capacity = v,
    ] {
        let mut c = small();
        set(&mut c, huge);
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("4000000"), "{e}");
        set(&mut c, MAX_RING_CAPACITY);
        assert!(c.validate().is_ok());
    }
}

/// The velocity as first written: walk back from the newest sample until the window is
/// covered (the oldest sample held when it never is).
fn velocity_by_walking(tr: &Trajectory) -> [f64; 3] {
    let samples: Vec<_> = tr.recent().iter().collect();
    let Some(&n) = samples.last() else {
        return [0.0; 3];
    };
    let mut o = n;
    for &s in samples.iter().rev().skip(1) {
        o = s;
        if n.t - s.t >= tr.config().velocity_window_s {
            break;
        }
    }
    let dt = n.t - o.t;
    if dt <= tandem_control::MIN_DT {
        return [0.0; 3];
    }
    [0, 1, 2].map(|i| (n.pose.position[i] - o.pose.position[i]) / dt)
}

#[test]
fn velocity_is_bit_identical_to_walking_the_window() {
    // Jittered, sometimes repeated timestamps and rings that are not yet full, full, and
    // wrapped; the binary search must pick the same older sample as the walk, bit for bit.
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    // `step` 0 draws jittered steps; otherwise a fixed step exact in binary, so that the
    // window is sometimes covered exactly (the `>=` boundary).
    for (capacity, window, step) in [
        (2, 0.05, 0.0),
        (7, 0.003, 0.0),
        (256, 0.05, 0.0),
        (64, 1.0, 0.0),
        (32, 8.0 / 1024.0, 1.0 / 1024.0),
    ] {
        let config = TrajectoryConfig {
            recent_capacity: capacity,
            velocity_window_s: window,
            ..small()
        };
        let mut tr = Trajectory::new(config).unwrap();
        let mut t = 0.0;
        for _ in 0..1_000 {
            let r = next();
            t += match (r < 0.1, step > 0.0) {
                (true, _) => 0.0,
                (false, true) => step,
                (false, false) => 1e-3 * (0.5 + r),
            };
            tr.push(t, Pose::from_position([next(), t.sin(), -t]))
                .unwrap();
            let (a, b) = (tr.velocity(), velocity_by_walking(&tr));
            assert_eq!(
                a.map(f64::to_bits),
                b.map(f64::to_bits),
                "capacity {capacity} t {t}"
            );
        }
    }
}
