//! Benchmark: converting a 10-minute 1 kHz recording (600 000 ticks) to `.rrd` at the default
//! view rate. Target: under 10 s. Run with `cargo bench -p tandem-viewer --bench convert`.
//!
//! The recording is synthesized: the first plan comes from a real simulated trial in
//! environment 1, then 600 000 ticks of device motion, guidance, authority, intent over three
//! candidate borders and the moving obstacle are recorded, with a re-plan (the real plan again)
//! every 30 s and milestone events.
#![allow(clippy::unwrap_used, missing_docs)]
#![allow(
    clippy::disallowed_methods,
    reason = "synthetic input data: any values do (issue 37)"
)]

#[path = "../tests/common/mod.rs"]
mod common;

use std::ops::ControlFlow;
use std::time::Instant;
use tandem_model::{BorderId, ObstacleId};
use tandem_recording::RecorderOptions;
use tandem_recording::SessionRecorder;
use tandem_session::{EventKind, EventMsg, IntentCandidate, ObstaclePose, PlanReason, PoseMsg};
use tandem_session::{OperatorScript, SessionConfig, TickInput, TickOutput};
use tandem_session::{TrialSpec, run_trial};
use tandem_viewer::{ViewOptions, convert_to_rrd};

const TICKS: u64 = 600_000;

fn main() {
    let dir = std::env::temp_dir().join("tandem-viewer-bench");
    std::fs::create_dir_all(&dir).unwrap();
    let mcap = dir.join("ten-minutes.mcap");
    let (scene, model) = common::env1();
    let config = SessionConfig::default();
    let script = OperatorScript::parse("fig11a.toml", common::FIG11A).unwrap();

    // A real first plan.
    let mut first: Option<TickOutput> = None;
    run_trial(
        model.clone(),
        &TrialSpec {
            object: "cube".into(),
            config: config.clone(),
            seed: 1,
            script: script.clone(),
            max_duration_s: 0.01,
            linger_s: 0.0,
        },
        &mut |_, o| {
            if o.geometric_plan.is_some() && first.is_none() {
                first = Some(o.clone());
            }
            ControlFlow::Continue(())
        },
    )
    .unwrap();
    let first = first.expect("the first tick plans");

    let t0 = Instant::now();
    let (info, atts) = common::session_header(&scene, &config, &script, 1);
    let mut rec = SessionRecorder::create(&mcap, RecorderOptions::new(), &info, &atts).unwrap();
    let mut out = first.clone();
    let start = [0.6, 3.2, 1.0];
    for tick in 0..TICKS {
        let t = tick as f64 * 1e-3;
        let a = t * 0.2;
        let pos = [
            start[0] + 0.5 * a.sin().abs(),
            start[1] - 0.3 * (a * 0.7).sin().abs(),
            start[2] + 0.2 * (a * 1.3).sin(),
        ];
        let input = TickInput {
            tick,
            time: t,
            pose: PoseMsg {
                position: pos,
                orientation: [0.0, 0.0, (a * 0.1).sin(), (a * 0.1).cos()],
            },
            ..Default::default()
        };
        out.tick = tick;
        out.time = t;
        out.events.clear();
        let replan = tick % 30_000 == 0;
        if replan {
            let mut tp = first.topological_plan.clone().unwrap();
            let mut gp = first.geometric_plan.clone().unwrap();
            let n = (tick / 30_000) as u32;
            tp.tick = tick;
            tp.time = t;
            tp.plan = n;
            gp.tick = tick;
            gp.time = t;
            gp.plan = n;
            out.topological_plan = Some(tp);
            out.geometric_plan = Some(gp);
            out.events.push(EventMsg {
                tick,
                time: t,
                event: EventKind::Replan {
                    reason: if n == 0 {
                        PlanReason::Initial
                    } else {
                        PlanReason::Intent {
                            border: BorderId(0),
                            probability: 0.8,
                        }
                    },
                    plan: n,
                },
            });
        } else {
            out.topological_plan = None;
            out.geometric_plan = None;
        }
        if tick % 5_000 == 2_500 {
            out.events.push(EventMsg {
                tick,
                time: t,
                event: EventKind::MilestoneReached {
                    milestone: 1,
                    step: 0,
                },
            });
        }
        out.guidance.tick = tick;
        out.guidance.time = t;
        out.guidance.force = [3.0 * a.cos(), 2.0 * a.sin(), 0.5];
        out.guidance.torque = [0.0, 0.0, 0.1 * a.sin()];
        out.authority.tick = tick;
        out.authority.time = t;
        out.authority.alpha = 0.6 + 0.4 * (a * 0.5).sin();
        out.intent.tick = tick;
        out.intent.time = t;
        let p = 0.5 + 0.4 * (a * 0.3).sin();
        out.intent.candidates = vec![
            IntentCandidate {
                border: BorderId(0),
                probability: p * 0.6,
            },
            IntentCandidate {
                border: BorderId(1),
                probability: p * 0.4,
            },
            IntentCandidate {
                border: BorderId(2),
                probability: 1.0 - p,
            },
        ];
        out.obstacles.tick = tick;
        out.obstacles.time = t;
        out.obstacles.obstacles = vec![ObstaclePose {
            id: ObstacleId(3),
            pose: PoseMsg {
                position: [2.0 + (t * 0.785).sin(), 0.9, 2.0],
                orientation: [0.0, 0.0, 0.0, 1.0],
            },
        }];
        rec.record_tick(&input, &out).unwrap();
    }
    rec.finish(&Default::default()).unwrap();
    let size = std::fs::metadata(&mcap).unwrap().len();
    println!(
        "synthesized {TICKS} ticks (10 min at 1 kHz) in {:.2} s: {} ({:.1} MB)",
        t0.elapsed().as_secs_f64(),
        mcap.display(),
        size as f64 / 1e6
    );

    let rrd = dir.join("ten-minutes.rrd");
    let t1 = Instant::now();
    let stats = convert_to_rrd(&mcap, &rrd, &ViewOptions::default()).unwrap();
    let dt = t1.elapsed().as_secs_f64();
    let s = &stats.sessions[0];
    println!(
        "converted {} ticks ({} logged at {} Hz, {} plans, {} events) to {} ({:.1} MB) in {dt:.2} s (target < 10 s): {}",
        s.ticks_read,
        s.ticks_logged,
        tandem_viewer::DEFAULT_VIEW_RATE_HZ,
        s.plans,
        s.events,
        rrd.display(),
        std::fs::metadata(&rrd).unwrap().len() as f64 / 1e6,
        if dt < 10.0 { "PASS" } else { "FAIL" }
    );
    assert!(stats.is_clean(), "{}", stats.summary());
}
