//! One haptic tick of the control-sharing layer: a trajectory push, an authority update
//! and an intent update (the three run together at 1 kHz).
#![allow(missing_docs)]
#![allow(
    clippy::disallowed_methods,
    reason = "synthetic input data: any values do (issue 37)"
)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tandem_control::{
    AuthorityConfig, AuthorityController, Candidate, IntentConfig, IntentPredictor, Trajectory,
    TrajectoryConfig,
};
use tandem_model::{BorderId, Pose, Region};

fn candidates(n: u32) -> Vec<Candidate> {
    (0..n)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / n as f64;
            let c = [2.0 * a.cos(), 2.0 * a.sin(), 0.0];
            let region = Region {
                min: c.map(|x| x - 0.2),
                max: c.map(|x| x + 0.2),
            };
            Candidate::from((BorderId(i), c, region))
        })
        .collect()
}

fn tick(c: &mut Criterion) {
    let mut tr = Trajectory::new(TrajectoryConfig::default()).expect("config");
    let mut ac = AuthorityController::new(AuthorityConfig::default()).expect("config");
    let mut ip = IntentPredictor::new(IntentConfig::default()).expect("config");
    let cands = candidates(8);
    ip.reset(&cands, Some(BorderId(0)), 0.0, [0.0; 3])
        .expect("reset");
    let mut k: u64 = 0;
    c.bench_function("control_tick_8_borders", |b| {
        b.iter(|| {
            k += 1;
            let t = k as f64 * 1e-3;
            // A slow circle of radius 0.5 m: every border gets its turn.
            let (s, co) = (0.3 * t).sin_cos();
            let p = [0.5 * co, 0.5 * s, 0.0];
            tr.push(t, Pose::from_position(p)).expect("push");
            let v = tr.velocity();
            let a = ac.update(t, v, [1.0, 0.0, 0.0]);
            let e = ip.update(t, p);
            black_box((a, e))
        })
    });
}

criterion_group!(benches, tick);
criterion_main!(benches);
