//! Prints a simulated trial's events and a sparse trace (a debugging aid):
//! `cargo run -p tandem-session --example trace_trial -- SCENE OBJECT [SCRIPT] [SEED]`.
#![allow(clippy::unwrap_used)]

use std::ops::ControlFlow;
use std::sync::Arc;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_session::{OperatorScript, SessionConfig};
use tandem_session::{TrialSpec, run_trial};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = std::path::PathBuf::from(&args[1]);
    let text = std::fs::read_to_string(&path).unwrap();
    let dir = path.parent().unwrap().to_path_buf();
    let scene = Scene::parse(&args[1], &text, &mut |m| {
        std::fs::read(dir.join(m)).map_err(|e| e.to_string())
    })
    .unwrap();
    let model = Arc::new(EnvironmentModel::build(scene, &BuildOptions::default()).unwrap());
    let script = match args.get(3) {
        Some(s) if !s.is_empty() => {
            OperatorScript::parse(s, &std::fs::read_to_string(s).unwrap()).unwrap()
        }
        _ => OperatorScript::default(),
    };
    let seed = args.get(4).map(|s| s.parse().unwrap()).unwrap_or(1);
    let spec = TrialSpec {
        object: args[2].clone(),
        config: SessionConfig::default(),
        seed,
        script,
        max_duration_s: 60.0,
        linger_s: 0.0,
    };
    let s = run_trial(Arc::clone(&model), &spec, &mut |i, o| {
        for e in &o.events {
            println!("{:8.3} {:?}", e.time, e.event);
        }
        if let Some(p) = &o.topological_plan {
            let names: Vec<_> = p.steps.iter().map(|s| s.place_name.clone()).collect();
            println!("         path {names:?} cost {}", p.cost);
        }
        if o.tick % 500 == 0 {
            println!(
                "{:8.3} pos {:.3?} step {} place {:?} F {:.2?} alpha {:.2} mode {:?} ml {:?}",
                o.time,
                i.pose.position,
                o.step,
                o.place,
                o.guidance.force,
                o.authority.alpha,
                o.authority.mode,
                o.intent.most_likely
            );
        }
        ControlFlow::Continue(())
    })
    .unwrap();
    println!("{}", serde_json::to_string_pretty(&s).unwrap());
}
