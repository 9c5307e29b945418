//! Shared helpers of the session tests.
#![allow(dead_code, clippy::unwrap_used, missing_docs)]

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::Arc;
use tandem_model::{BuildOptions, EnvironmentModel, Scene};
use tandem_session::{OperatorScript, SessionConfig, TickInput, TickOutput};
use tandem_session::{TrialSpec, TrialSummary, run_trial};

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn model(name: &str) -> Arc<EnvironmentModel> {
    let path = repo()
        .join("experiments/scenes")
        .join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path).unwrap();
    let dir = path.parent().unwrap().to_path_buf();
    let scene = Scene::parse(&path.display().to_string(), &text, &mut |m| {
        std::fs::read(dir.join(m)).map_err(|e| e.to_string())
    })
    .unwrap();
    Arc::new(EnvironmentModel::build(scene, &BuildOptions::default()).unwrap())
}

pub fn script(name: &str) -> OperatorScript {
    let path = repo().join("experiments/scripts").join(name);
    OperatorScript::parse(
        &path.display().to_string(),
        &std::fs::read_to_string(&path).unwrap(),
    )
    .unwrap()
}

/// Everything a trial produced, kept for assertions.
#[derive(Default)]
pub struct Trace {
    pub inputs: Vec<TickInput>,
    pub outputs: Vec<TickOutput>,
}

impl Trace {
    pub fn alphas(&self) -> Vec<(f64, f64)> {
        self.outputs
            .iter()
            .map(|o| (o.time, o.authority.alpha))
            .collect()
    }
}

pub fn run(
    model: &Arc<EnvironmentModel>,
    object: &str,
    script: OperatorScript,
    seed: u64,
    max_s: f64,
) -> (TrialSummary, Trace) {
    let spec = TrialSpec {
        object: object.to_string(),
        config: SessionConfig::default(),
        seed,
        script,
        max_duration_s: max_s,
        linger_s: 0.0,
    };
    let mut trace = Trace::default();
    let summary = run_trial(Arc::clone(model), &spec, &mut |i, o| {
        trace.inputs.push(*i);
        trace.outputs.push(o.clone());
        ControlFlow::Continue(())
    })
    .unwrap();
    (summary, trace)
}
