//! `tandem run`: the files its arguments name, loaded into a [`RunSpec`]; the session itself
//! is run by `tandem-runner` (the loop, the devices, the recording), with the live viewer as
//! an extra sink when asked.

use crate::args::{DeviceArgs, DeviceKind, SetupArgs, parse_labels};
use crate::scene_io;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use tandem_device::{ControlPose, TrialStart};
use tandem_device::{Coupling, DEFAULT_INPUT_RATE_HZ, SceneView, ServerMsg, TrialInfo, WebStation};
use tandem_model::{EnvironmentModel, Scene};
use tandem_recording::BuildStamp;
use tandem_recording::EndReason;
use tandem_runner::{DeviceSpec, RunReport, RunSpec, SessionRun};
#[cfg(feature = "viewer")]
use tandem_session::TickSink;
use tandem_session::{OperatorScript, SessionConfig};

/// Arguments of `tandem run`.
#[derive(Clone, Debug, clap::Args)]
pub struct RunCmd {
    #[command(flatten)]
    pub setup: SetupArgs,
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Operator script (simulated device).
    #[arg(long)]
    pub script: Option<PathBuf>,
    /// Stop after this much session time, seconds.
    #[arg(long, default_value_t = 120.0)]
    pub duration: f64,
    /// Tick rate, Hz (default 1000).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Session configuration override (TOML, same shape as the recorded config).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The recording to write.
    #[arg(long)]
    pub record: PathBuf,
    /// Pace the simulated operator at real time.
    #[arg(long)]
    pub realtime: bool,
    /// No live status line.
    #[arg(long)]
    pub quiet: bool,
    /// A label `KEY=VALUE` stored in the recording (repeatable).
    #[arg(long = "label")]
    pub labels: Vec<String>,
    /// Also stream the live session to Rerun: `--view` spawns a viewer, `--view URL`
    /// connects to a running one (e.g. rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, num_args = 0..=1, default_missing_value = "spawn")]
    pub view: Option<String>,
}

/// The scene file (or the built-in default scene) and its model.
pub fn load_scene(path: Option<&Path>) -> Result<(Scene, Arc<EnvironmentModel>)> {
    let scene = match path {
        Some(p) => scene_io::load_scene(p)?,
        None => scene_io::default_scene()?,
    };
    let model = Arc::new(scene_io::build_model(scene.clone())?);
    Ok((scene, model))
}

/// The default configuration with a TOML override (`name` says where it comes from in
/// errors) and a rate, validated.
pub fn config_with(over: Option<(&str, &str)>, rate: Option<f64>) -> Result<SessionConfig> {
    let mut cfg = SessionConfig::default();
    if let Some((name, text)) = over {
        cfg = cfg.with_override(&tandem_session::ConfigOverride::new(name, text))?;
    }
    if let Some(r) = rate {
        cfg.rate_hz = r;
    }
    cfg.validate()
        .map_err(|e| anyhow::anyhow!("invalid configuration: {e}"))?;
    Ok(cfg)
}

/// The configuration override file `path` applied to the defaults.
pub fn load_config(path: Option<&Path>, rate: Option<f64>) -> Result<SessionConfig> {
    let text = path
        .map(|p| {
            tandem_recording::read_text(p)
                .with_context(|| format!("cannot read config {}", p.display()))
        })
        .transpose()?;
    let name = path.map(|p| p.display().to_string()).unwrap_or_default();
    config_with(text.as_deref().map(|t| (name.as_str(), t)), rate)
}

/// The operator script file `path` (the default script without one).
pub fn load_script(path: Option<&Path>) -> Result<OperatorScript> {
    Ok(match path {
        Some(p) => {
            let text = tandem_recording::read_text(p)
                .with_context(|| format!("cannot read script {}", p.display()))?;
            OperatorScript::parse(&p.display().to_string(), &text)?
        }
        None => OperatorScript::default(),
    })
}

/// The operator script file `path` (the default script without one), checked against the
/// scene: an intent naming a border or place the scene does not have is an error naming the
/// script file.
pub fn load_script_for(
    path: Option<&Path>,
    model: &EnvironmentModel,
    object: &str,
    config: &SessionConfig,
) -> Result<OperatorScript> {
    let script = load_script(path)?;
    let checked = tandem_session::SimulatedOperator::new(
        model,
        object,
        &script,
        0,
        config.rate_hz,
        config.planner.force_limit,
    );
    match (checked, path) {
        (Err(tandem_session::OperatorError::UnknownObject(_)), _) | (Ok(_), _) => Ok(script),
        (Err(e), Some(p)) => Err(anyhow::Error::new(e).context(p.display().to_string())),
        (Err(e), None) => Err(e.into()),
    }
}

/// This build's version and git revision.
pub fn build_stamp() -> BuildStamp {
    BuildStamp {
        tandem_version: env!("CARGO_PKG_VERSION").to_string(),
        git_revision: env!("TANDEM_GIT_REVISION").to_string(),
    }
}

/// The device of a session, told about `trial` (the operator page; a UDP device that says
/// hello); `station` is the operator station of `--device web`.
pub fn device_spec(
    d: &DeviceArgs,
    script: OperatorScript,
    realtime: bool,
    station: Option<&Arc<WebStation>>,
    trial: &TrialContext<'_>,
) -> Result<DeviceSpec> {
    Ok(match (d.device, station) {
        (DeviceKind::Sim, _) => DeviceSpec::Sim { script, realtime },
        (DeviceKind::Udp, _) => DeviceSpec::Udp {
            bind: d.bind_addr(),
            trial: Some(Box::new(udp_trial(trial)?)),
        },
        (DeviceKind::Web, Some(station)) => DeviceSpec::Web {
            station: Arc::clone(station),
            trial: Box::new(trial_info(d, trial)?),
        },
        (DeviceKind::Web, None) => anyhow::bail!("--device web needs an operator station"),
    })
}

/// Opens the operator station of `--device web` and says where to point the browser.
pub fn open_station(d: &DeviceArgs) -> Result<Arc<WebStation>> {
    let addr = d.bind_addr();
    let station = WebStation::bind(addr)
        .with_context(|| format!("cannot open the operator station on {addr}"))?;
    eprintln!(
        "operator station: {} (open it in a browser; setup: docs/operator-station.md)",
        station.url()
    );
    Ok(station)
}

/// Where a trial stands in its sequence, for the operator page.
#[derive(Clone, Debug, Default)]
pub struct TrialPlace {
    /// Study id.
    pub study: Option<String>,
    /// Participant.
    pub participant: Option<String>,
    /// Index, 1-based.
    pub index: u32,
    /// Trials in all.
    pub total: u32,
    /// Condition.
    pub condition: Option<String>,
    /// Practice trial.
    pub practice: bool,
    /// Instructions.
    pub instructions: String,
    /// The condition's coupling, if it sets one.
    pub coupling: Option<Coupling>,
}

/// A trial as its device is told it: the scene, the session's settings and its place in
/// the sequence.
pub struct TrialContext<'a> {
    /// The scene's model.
    pub model: &'a EnvironmentModel,
    /// Manipulated object.
    pub object: &'a str,
    /// Session configuration.
    pub config: &'a SessionConfig,
    /// Time limit, s.
    pub duration_s: f64,
    /// Where it stands in its sequence.
    pub at: TrialPlace,
}

/// The trial as a UDP device that says hello is told it (`docs/device-protocol.md`).
pub fn udp_trial(t: &TrialContext<'_>) -> Result<TrialStart> {
    let obj = t.model.object(t.object).with_context(|| {
        format!(
            "the scene '{}' has no object '{}'",
            t.model.scene.name, t.object
        )
    })?;
    let at = &t.at;
    Ok(TrialStart {
        protocol: tandem_device::CONTROL_VERSION,
        study: at.study.clone(),
        participant: at.participant.clone(),
        trial: at.index,
        trials: at.total,
        condition: at.condition.clone(),
        practice: at.practice,
        instructions: at.instructions.clone(),
        scene: t.model.scene.name.clone(),
        object: t.object.to_string(),
        start: ControlPose::from(&obj.start),
        goal: ControlPose::from(&obj.goal),
        duration_s: t.duration_s,
        rate_hz: t.config.rate_hz,
    })
}

/// The trial as the operator page is told it.
pub fn trial_info(d: &DeviceArgs, t: &TrialContext<'_>) -> Result<TrialInfo> {
    let (model, object, config) = (t.model, t.object, t.config);
    let at = t.at.clone();
    let duration_s = t.duration_s;
    let scene = SceneView::new(model, object)
        .with_context(|| format!("the scene '{}' has no object '{object}'", model.scene.name))?;
    for (name, v) in [
        ("--coupling-gain", d.coupling_gain),
        ("--coupling-gain-rot", d.coupling_gain_rot),
    ] {
        anyhow::ensure!(
            v.is_finite() && v >= 0.0,
            "{name} {v}: must be a finite number >= 0"
        );
    }
    Ok(TrialInfo {
        study: at.study,
        participant: at.participant,
        index: at.index,
        total: at.total,
        condition: at.condition,
        practice: at.practice,
        instructions: at.instructions,
        coupling: at.coupling.unwrap_or_else(|| d.coupling.into()),
        coupling_gain: d.coupling_gain,
        coupling_gain_rot: d.coupling_gain_rot,
        input_rate_hz: config.rate_hz,
        duration_s,
        force_limit_n: config.planner.force_limit,
        torque_limit_nm: config.planner.torque_limit,
        overlay: !d.no_overlay,
        scene,
    })
}

/// Tells the operator page how the trial of `rep` ended; `more`: another trial follows.
pub fn tell_ended(station: &WebStation, rep: &RunReport, more: bool) {
    station.trial_ended(&ServerMsg::Ended {
        reason: rep.ended_by.as_str(),
        goal_reached: rep.goal_reached,
        ticks: rep.ticks,
        duration_s: rep.duration_s,
        more,
    });
}

/// Tells the operator page the session is over, and gives its writer a moment to send it
/// before the process exits.
pub fn tell_done(station: &WebStation, message: &str) {
    station.done(message);
    std::thread::sleep(std::time::Duration::from_millis(300));
}

/// What the page says at the end of `tandem run`.
fn done_message(rep: &RunReport) -> String {
    match &rep.ended_by {
        EndReason::Goal => "Goal reached. The trial is over: thank you!".to_string(),
        EndReason::Duration => "Time is up. The trial is over: thank you!".to_string(),
        EndReason::Interrupted => "The experimenter stopped the trial.".to_string(),
        e => format!("The trial ended ({e}). Please tell the experimenter."),
    }
}

/// Runs a session: says where a UDP device should send, streams to Rerun when `view` is
/// `spawn` or a viewer URL, and stops when `stop` is raised.
pub fn execute(spec: RunSpec, view: Option<&str>, stop: &AtomicBool) -> Result<RunReport> {
    let model = Arc::clone(&spec.model);
    let object = spec.object.clone();
    let force_limit = spec.config.planner.force_limit;
    let udp = matches!(spec.device, DeviceSpec::Udp { .. });
    #[cfg(not(feature = "viewer"))]
    if view.is_some() {
        return Err(crate::view_cmd::no_viewer("tandem run --view"));
    }
    let run = SessionRun::prepare(spec)?;
    if let Some(addr) = run.device_address().filter(|_| udp) {
        eprintln!("listening for device poses on udp://{addr} (protocol: docs/device-protocol.md)");
    }
    let Some(v) = view else {
        return Ok(run.run(&mut [], stop)?);
    };
    live_run(run, v, &model, &object, force_limit, stop)
}

/// Runs the session streaming to Rerun (`spawn` or a viewer URL).
#[cfg(feature = "viewer")]
fn live_run(
    run: SessionRun,
    v: &str,
    model: &EnvironmentModel,
    object: &str,
    force_limit: f64,
    stop: &AtomicBool,
) -> Result<RunReport> {
    let sink = if v == "spawn" {
        tandem_viewer::Sink::Spawn
    } else {
        tandem_viewer::Sink::Connect(v.to_string())
    };
    let mut live = tandem_viewer::LiveView::new(
        &sink,
        model,
        object,
        &tandem_viewer::ViewOptions {
            force_limit_n: Some(force_limit),
            ..Default::default()
        },
    )?;
    let report = run.run(&mut [&mut live as &mut dyn TickSink], stop)?;
    live.finish()?;
    Ok(report)
}

/// Without the `viewer` feature (`execute` refuses `--view` before the session starts).
#[cfg(not(feature = "viewer"))]
fn live_run(
    _: SessionRun,
    _: &str,
    _: &EnvironmentModel,
    _: &str,
    _: f64,
    _: &AtomicBool,
) -> Result<RunReport> {
    Err(crate::view_cmd::no_viewer("tandem run --view"))
}

/// Runs `tandem run`.
pub fn run_cmd(c: &RunCmd, stop: &AtomicBool) -> Result<RunReport> {
    let (scene, model) = load_scene(c.setup.scene.as_deref())?;
    let web = c.device.device == DeviceKind::Web;
    // The page sends at the session's rate: 90 Hz by default, a headset's display rate.
    let rate = c.rate.or(web.then_some(DEFAULT_INPUT_RATE_HZ));
    let config = load_config(c.config.as_deref(), rate)?;
    let script = match c.device.device {
        DeviceKind::Sim => load_script_for(c.script.as_deref(), &model, &c.setup.object, &config)?,
        DeviceKind::Udp | DeviceKind::Web => load_script(c.script.as_deref())?,
    };
    let station = web.then(|| open_station(&c.device)).transpose()?;
    let trial = TrialContext {
        model: &model,
        object: &c.setup.object,
        config: &config,
        duration_s: c.duration,
        at: TrialPlace {
            index: 1,
            total: 1,
            ..TrialPlace::default()
        },
    };
    let device = device_spec(&c.device, script, c.realtime, station.as_ref(), &trial)?;
    let spec = RunSpec {
        scene,
        model,
        object: c.setup.object.clone(),
        seed: c.setup.seed,
        config,
        device,
        duration_s: c.duration,
        record: c.record.clone(),
        labels: parse_labels(&c.labels)?,
        build: build_stamp(),
        status: !c.quiet,
    };
    let report = execute(spec, c.view.as_deref(), stop)?;
    if let Some(st) = &station {
        tell_ended(st, &report, false);
        tell_done(st, &done_message(&report));
    }
    Ok(report)
}

/// What `tandem run` prints at the end.
pub fn report_text(rep: &RunReport) -> String {
    let mut s = format!(
        "recorded {} ticks ({:.3} s of session time) to {}; ended by {}; goal {}; {} plans; {} inputs rejected\n",
        rep.ticks,
        rep.duration_s,
        rep.recording.display(),
        rep.ended_by,
        if rep.goal_reached {
            "reached"
        } else {
            "not reached"
        },
        rep.plans,
        rep.rejected
    );
    if let Some(b) = &rep.bridge {
        s.push_str(&format!("device bridge: {:?}\n", b.all()));
    }
    s
}
