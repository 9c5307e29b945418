//! `tandem run`: a live session (simulated operator or UDP device) recorded to MCAP.

use crate::scene_io;
use anyhow::{Context, Result, bail};
use std::collections::BTreeMap;
use std::io::Write as _;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use tandem_device::udp::Received;
use tandem_device::{GuidancePacket, UdpBridge};
use tandem_model::{EnvironmentModel, Scene};
use tandem_recording::RecorderOptions;
use tandem_recording::session::{SCHEMA_VERSION, SessionInfo, SessionRecorder};
use tandem_session::io::PoseMsg;
use tandem_session::{
    OperatorScript, SessionConfig, SessionStack, SimulatedOperator, TickInput, TickOutput,
};

/// Which device drives the session.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Device {
    /// The simulated operator.
    Sim,
    /// An external device over UDP.
    Udp,
}

/// Everything `tandem run` needs.
#[derive(Clone, Debug)]
pub struct RunArgs {
    /// Scene file (None = built-in default).
    pub scene: Option<PathBuf>,
    /// Object.
    pub object: String,
    /// Device.
    pub device: Device,
    /// Operator script (sim).
    pub script: Option<PathBuf>,
    /// Max session time, s.
    pub duration: f64,
    /// Seed.
    pub seed: u64,
    /// Tick rate override.
    pub rate: Option<f64>,
    /// Config override file.
    pub config: Option<PathBuf>,
    /// Output recording.
    pub record: PathBuf,
    /// Pace the simulation at real time.
    pub realtime: bool,
    /// UDP bind address.
    pub bind: SocketAddr,
    /// Print the live status line.
    pub status: bool,
    /// Labels stored in the recording.
    pub labels: BTreeMap<String, String>,
    /// Stream the live session to a Rerun viewer: `spawn` or a viewer URL.
    pub view: Option<String>,
}

/// What a finished run reports.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RunReport {
    /// Recording written.
    pub recording: PathBuf,
    /// Ticks recorded.
    pub ticks: u64,
    /// Session time at the end, s.
    pub duration_s: f64,
    /// Goal reached.
    pub goal_reached: bool,
    /// Plans made.
    pub plans: u64,
    /// Inputs rejected by the stack.
    pub rejected: u64,
    /// How it ended: `goal`, `duration`, `interrupted`, `device-silent`.
    pub ended_by: String,
    /// Bridge counters (UDP only).
    pub bridge: Option<BTreeMap<String, u64>>,
}

/// The loaded session setup.
pub struct Setup {
    /// The model.
    pub model: Arc<EnvironmentModel>,
    /// The scene (source, meshes).
    pub scene: Scene,
    /// Configuration.
    pub config: SessionConfig,
    /// Script.
    pub script: OperatorScript,
}

/// Loads scene, config and script.
pub fn setup(
    scene: Option<&Path>,
    config: Option<&Path>,
    script: Option<&Path>,
    rate: Option<f64>,
) -> Result<Setup> {
    let scene = match scene {
        Some(p) => scene_io::load_scene(p)?,
        None => scene_io::default_scene()?,
    };
    let model = Arc::new(scene_io::build_model(scene.clone())?);
    let mut cfg = SessionConfig::default();
    if let Some(p) = config {
        let text = std::fs::read_to_string(p)
            .with_context(|| format!("cannot read config {}", p.display()))?;
        cfg = cfg
            .with_override(&text)
            .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
    }
    if let Some(r) = rate {
        cfg.rate_hz = r;
    }
    cfg.validate()
        .map_err(|e| anyhow::anyhow!("invalid configuration: {e}"))?;
    let script = match script {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read script {}", p.display()))?;
            OperatorScript::parse(&p.display().to_string(), &text)?
        }
        None => OperatorScript::default(),
    };
    Ok(Setup {
        model,
        scene,
        config: cfg,
        script,
    })
}

/// The session header of a recording.
pub fn session_info(
    setup: &Setup,
    object: &str,
    seed: u64,
    device: &str,
    labels: &BTreeMap<String, String>,
) -> Result<(SessionInfo, Vec<(String, Vec<u8>)>)> {
    let scene_file = if setup.scene.file.starts_with("<built-in") {
        scene_io::DEFAULT_SCENE_NAME.to_string()
    } else {
        Path::new(&setup.scene.file)
            .file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "scene.toml".to_string())
    };
    let scene_attachment = format!("scene/{scene_file}");
    let mut attachments = vec![(
        scene_attachment.clone(),
        setup.scene.source.as_bytes().to_vec(),
    )];
    for (name, bytes) in &setup.scene.meshes {
        attachments.push((format!("scene/{name}"), bytes.clone()));
    }
    let info = SessionInfo {
        schema_version: SCHEMA_VERSION,
        tandem_version: env!("CARGO_PKG_VERSION").to_string(),
        git_revision: env!("TANDEM_GIT_REVISION").to_string(),
        scene_name: setup.scene.name.clone(),
        scene_attachment,
        scene_digest: setup.scene.digest.clone(),
        object: object.to_string(),
        seed,
        rate_hz: setup.config.rate_hz,
        device: device.to_string(),
        config: serde_json::to_value(&setup.config)?,
        script: if device == "sim" {
            Some(serde_json::to_value(&setup.script)?)
        } else {
            None
        },
        labels: labels.clone(),
    };
    Ok((info, attachments))
}

fn status_line(out: &TickOutput, model: &EnvironmentModel, plans: u64) -> String {
    let place = out
        .place
        .map(|p| model.place(tandem_model::PlaceId(p)).name.clone())
        .unwrap_or_else(|| "-".into());
    format!(
        "\rt={:8.3} s  place {:<5} step {:>2}  alpha {:.2}  re-plans {:>2}{}",
        out.time,
        place,
        out.step + 1,
        out.authority.alpha,
        plans.saturating_sub(1),
        if out.goal_reached { "  GOAL" } else { "" }
    )
}

/// Where every tick goes: the recording, the live viewer, the status line.
struct Sinks<'a> {
    rec: SessionRecorder<std::io::BufWriter<std::fs::File>>,
    live: Option<tandem_viewer::LiveView>,
    status: bool,
    last_status: f64,
    model: &'a EnvironmentModel,
    duration: f64,
}

/// Records a tick, shows it, and says whether the session ends (`goal`, `duration`).
fn after_tick(
    s: &mut Sinks<'_>,
    input: &TickInput,
    out: &TickOutput,
    plans: u64,
) -> Result<Option<&'static str>> {
    s.rec.record_tick(input, out)?;
    if let Some(l) = s.live.as_mut() {
        l.on_tick(input, out);
    }
    if s.status && out.time - s.last_status >= 0.1 {
        s.last_status = out.time;
        let _ = write!(std::io::stderr(), "{}", status_line(out, s.model, plans));
    }
    Ok(if out.goal_reached {
        Some("goal")
    } else if out.time >= s.duration {
        Some("duration")
    } else {
        None
    })
}

/// Runs a session; `stop` is raised by Ctrl-C.
pub fn run(args: &RunArgs, stop: &AtomicBool) -> Result<RunReport> {
    let setup = setup(
        args.scene.as_deref(),
        args.config.as_deref(),
        args.script.as_deref(),
        args.rate,
    )?;
    if setup.model.object(&args.object).is_none() {
        bail!(
            "scene '{}' has no object '{}' (objects: {})",
            setup.scene.name,
            args.object,
            setup
                .scene
                .objects
                .iter()
                .map(|o| o.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let device = match args.device {
        Device::Sim => "sim",
        Device::Udp => "udp",
    };
    let (info, attachments) = session_info(&setup, &args.object, args.seed, device, &args.labels)?;
    if let Some(dir) = args.record.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let rec = SessionRecorder::create(&args.record, RecorderOptions::new(), &info, &attachments)?;
    let mut stack = SessionStack::new(
        Arc::clone(&setup.model),
        &args.object,
        setup.config.clone(),
        args.seed,
    )?;
    let live = match args.view.as_deref() {
        None => None,
        Some(v) => {
            let sink = if v == "spawn" {
                tandem_viewer::Sink::Spawn
            } else {
                tandem_viewer::Sink::Connect(v.to_string())
            };
            Some(tandem_viewer::LiveView::new(
                &sink,
                &setup.model,
                &args.object,
                &tandem_viewer::ViewOptions::default(),
            )?)
        }
    };
    let mut out = TickOutput::default();
    let ended_by: String;
    let mut bridge_stats = None;
    let wall0 = Instant::now();
    let mut sinks = Sinks {
        rec,
        live,
        status: args.status,
        last_status: -1.0,
        model: &setup.model,
        duration: args.duration,
    };

    match args.device {
        Device::Sim => {
            let mut op = SimulatedOperator::new(
                &setup.model,
                &args.object,
                &setup.script,
                args.seed,
                setup.config.rate_hz,
                setup.config.planner.force_limit,
            )?;
            let mut input = op.first_input();
            loop {
                stack.tick(&input, &mut out);
                if let Some(why) = after_tick(&mut sinks, &input, &out, stack.counters().plans)? {
                    ended_by = why.into();
                    break;
                }
                if stop.load(Ordering::SeqCst) {
                    ended_by = "interrupted".into();
                    break;
                }
                if args.realtime {
                    let ahead = Duration::from_secs_f64(out.time).saturating_sub(wall0.elapsed());
                    if !ahead.is_zero() {
                        std::thread::sleep(ahead);
                    }
                }
                input = op.next_input(&out);
            }
        }
        Device::Udp => {
            let mut bridge = UdpBridge::bind(args.bind)
                .with_context(|| format!("cannot bind UDP {}", args.bind))?;
            eprintln!(
                "listening for device poses on udp://{} (protocol: docs/device-protocol.md)",
                bridge.local_addr()?
            );
            let mut tick = 0u64;
            let mut last_rx = Instant::now();
            loop {
                if stop.load(Ordering::SeqCst) {
                    ended_by = "interrupted".into();
                    break;
                }
                match bridge.recv(Duration::from_millis(50))? {
                    Received::Timeout => {
                        if tick > 0 && last_rx.elapsed() > Duration::from_secs(10) {
                            ended_by = "device-silent".into();
                            break;
                        }
                        continue;
                    }
                    Received::Dropped(_) => continue,
                    Received::Pose(p) => {
                        last_rx = Instant::now();
                        let input = TickInput {
                            tick,
                            time: p.timestamp_ns as f64 * 1e-9,
                            pose: PoseMsg {
                                position: p.position,
                                orientation: p.orientation,
                            },
                            velocity: None,
                            user_force: None,
                            buttons: p.buttons,
                        };
                        tick += 1;
                        stack.tick(&input, &mut out);
                        bridge.send(&GuidancePacket {
                            seq: p.seq,
                            timestamp_ns: p.timestamp_ns,
                            force: out.guidance.force,
                            torque: out.guidance.torque,
                            authority: out.authority.alpha,
                            goal_reached: out.goal_reached,
                            input_rejected: !out.accepted,
                        })?;
                        if let Some(why) =
                            after_tick(&mut sinks, &input, &out, stack.counters().plans)?
                        {
                            ended_by = why.into();
                            break;
                        }
                    }
                }
            }
            let s = bridge.stats();
            bridge_stats = Some(BTreeMap::from([
                ("accepted".to_string(), s.accepted),
                ("malformed".to_string(), s.malformed),
                ("oversized".to_string(), s.oversized),
                ("out_of_order".to_string(), s.out_of_order),
                ("duplicate".to_string(), s.duplicate),
                ("stale_time".to_string(), s.stale_time),
                ("foreign_peer".to_string(), s.foreign_peer),
                ("sent".to_string(), s.sent),
            ]));
        }
    }
    if args.status {
        let _ = writeln!(
            std::io::stderr(),
            "{}",
            status_line(&out, &setup.model, stack.counters().plans)
        );
    }
    let Sinks { rec, live, .. } = sinks;
    let c = stack.counters();
    let ticks = rec.ticks();
    let mut end = BTreeMap::new();
    end.insert("ended_by".into(), ended_by.clone());
    end.insert("ticks".into(), ticks.to_string());
    end.insert("accepted".into(), c.accepted.to_string());
    end.insert("rejected".into(), c.rejected.to_string());
    end.insert("plans".into(), c.plans.to_string());
    end.insert("goal_reached".into(), stack.goal_reached().to_string());
    if let Some(b) = &bridge_stats {
        for (k, v) in b {
            end.insert(format!("bridge.{k}"), v.to_string());
        }
    }
    rec.finish(end)?;
    if let Some(l) = live {
        l.finish()?;
    }
    Ok(RunReport {
        recording: args.record.clone(),
        ticks,
        duration_s: out.time,
        goal_reached: stack.goal_reached(),
        plans: c.plans,
        rejected: c.rejected,
        ended_by,
        bridge: bridge_stats,
    })
}
