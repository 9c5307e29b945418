//! # tandem-runner — run a live session, recorded
//!
//! [`SessionRun`] is what `tandem run`, `tandem study run` and the demo share: from a
//! [`RunSpec`] (scene and model, object, seed, configuration, device, end conditions, labels)
//! it builds the stack and the device, opens the recording with its header
//! ([`tandem_recording::SessionHeader`]), runs the session loop of
//! [`tandem_session::run_session`] with the recorder, the caller's extra sinks (e.g. a live viewer)
//! and the [`StatusLine`], and closes the recording with the `session_end` counters. The
//! recorder times the loop on the wall clock ([`LoopTimer`], [`TimedRecorder`]) and records
//! it to `/session/loop` once per second of session time, for `tandem doctor`.
//!
//! The loop and the devices that need no IO are in `tandem-session`; this crate adds what
//! does IO: files, the UDP device and the operator station of `tandem-device`, wall-clock pacing ([`Paced`]) and the
//! status line on standard error.

mod loop_timing;
mod pace;
mod status;

pub use loop_timing::{LATE_FACTOR, LoopTimer, TimedRecorder, WINDOW_S};
pub use pace::Paced;
pub use status::StatusLine;

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use tandem_device::{RoundTrips, TrialInfo, WebDevice, WebStation};
use tandem_device::{TrialStart, UdpDevice};
use tandem_model::{EnvironmentModel, Scene};
use tandem_recording::{BridgeCounters, EndReason, RecorderOptions, RecordingError, SessionEnd};
use tandem_recording::{BuildStamp, SessionHeader, SessionRecorder, SessionSetup};
use tandem_session::OperatorError;
use tandem_session::{Device, EndConditions, TickSink, run_session};
use tandem_session::{
    OperatorScript, SessionConfig, SessionError, SessionStack, SimulatedOperator,
};

/// Which device drives the session.
#[derive(Clone, Debug)]
pub enum DeviceSpec {
    /// The simulated operator following `script`; `realtime` paces it at wall-clock time.
    Sim {
        /// Its script.
        script: OperatorScript,
        /// Pace at real time.
        realtime: bool,
    },
    /// A VR engine or haptic driver over UDP, served on `bind`.
    Udp {
        /// Address to listen on.
        bind: SocketAddr,
        /// The trial told to a device that says hello (trial control, protocol version 2).
        trial: Option<Box<TrialStart>>,
    },
    /// A person at the operator page of `station` (a browser or a WebXR headset).
    Web {
        /// The station serving the page (one for a whole study).
        station: Arc<WebStation>,
        /// The trial as the page is told it (coupling, rate, instructions, scene).
        trial: Box<TrialInfo>,
    },
}

/// Everything a recorded live session needs.
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// The scene (attached to the recording).
    pub scene: Scene,
    /// Its model.
    pub model: Arc<EnvironmentModel>,
    /// Manipulated object.
    pub object: String,
    /// Seed of the session (and of the simulated operator).
    pub seed: u64,
    /// Session configuration.
    pub config: SessionConfig,
    /// Device.
    pub device: DeviceSpec,
    /// Stop after this much session time, s (the goal stops it at once).
    pub duration_s: f64,
    /// The recording to write (its folder is created).
    pub record: PathBuf,
    /// Labels stored in the recording.
    pub labels: BTreeMap<String, String>,
    /// Who records (version, git revision).
    pub build: BuildStamp,
    /// Show the live status line on standard error.
    pub status: bool,
}

impl RunSpec {
    /// True when the inputs come at wall-clock time: a UDP device, or a simulation paced at
    /// real time.
    pub fn paced(&self) -> bool {
        match &self.device {
            DeviceSpec::Sim { realtime, .. } => *realtime,
            DeviceSpec::Udp { .. } | DeviceSpec::Web { .. } => true,
        }
    }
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
    /// How it ended (serialized as its text: `goal`, `duration`, `device-silent`, …).
    pub ended_by: EndReason,
    /// The bridge's counters (a UDP or web device; serialized as a map of counter names, as
    /// [`BridgeCounters::all`]).
    pub bridge: Option<BridgeCounters>,
    /// The address the device was served on (UDP, operator station).
    pub device_address: Option<SocketAddr>,
}

/// Why a run could not start or finish.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The stack could not be set up, or the loop failed (device, sink).
    #[error(transparent)]
    Session(#[from] SessionError),
    /// The simulated operator does not fit the scene.
    #[error(transparent)]
    Operator(#[from] OperatorError),
    /// The recording could not be written.
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// A folder could not be created.
    #[error("cannot create {path}: {source}")]
    CreateDir {
        /// The folder.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The trial message for the device cannot be made.
    #[error(transparent)]
    Trial(#[from] tandem_device::ControlError),
    /// The UDP address could not be bound.
    #[error("cannot bind UDP {addr}: {source}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// A session ready to run: stack, device and recording set up.
pub struct SessionRun {
    spec: RunSpec,
    stack: SessionStack,
    device: Box<dyn Device>,
    device_address: Option<SocketAddr>,
    round_trips: Option<RoundTrips>,
    recorder: SessionRecorder<std::io::BufWriter<std::fs::File>>,
}

impl SessionRun {
    /// Sets up the session of `spec`: checks the object, builds the stack and the device
    /// (binding the UDP address), creates the recording and writes its header.
    pub fn prepare(spec: RunSpec) -> Result<SessionRun, RunError> {
        let stack = SessionStack::new(
            Arc::clone(&spec.model),
            &spec.object,
            spec.config.clone(),
            spec.seed,
        )?;
        let made = make_device(&spec)?;
        let recorder = create_recorder(&spec, made.device.kind())?;
        Ok(SessionRun {
            spec,
            stack,
            device: made.device,
            device_address: made.address,
            round_trips: made.round_trips,
            recorder,
        })
    }

    /// The address a UDP device is served on.
    pub fn device_address(&self) -> Option<SocketAddr> {
        self.device_address
    }

    /// Runs the session until the goal, the duration, the device's end or `interrupt`;
    /// `extra` sinks (e.g. a live viewer) see every tick after the recorder.
    pub fn run(
        mut self,
        extra: &mut [&mut dyn TickSink],
        interrupt: &AtomicBool,
    ) -> Result<RunReport, RunError> {
        let mut status = self
            .spec
            .status
            .then(|| StatusLine::new(Arc::clone(&self.spec.model)));
        let timer = LoopTimer::new(self.spec.config.rate_hz, self.spec.paced());
        let mut recorder =
            TimedRecorder::new(self.recorder, timer)?.with_round_trips(self.round_trips.take());
        let outcome = {
            let mut sinks: Vec<&mut dyn TickSink> = vec![&mut recorder];
            sinks.extend(extra.iter_mut().map(|s| &mut **s));
            if let Some(s) = status.as_mut() {
                sinks.push(s);
            }
            let end = EndConditions {
                goal_linger_s: Some(0.0),
                max_duration_s: self.spec.duration_s,
                interrupt: Some(interrupt),
            };
            run_session(&mut self.stack, self.device.as_mut(), &mut sinks, &end)?
        };
        let recorder = recorder.finish()?;
        if let Some(s) = &status {
            s.finish(&outcome.last, outcome.counters.plans);
        }
        let bridge = self
            .device
            .counters()
            .as_ref()
            .map(BridgeCounters::from_device);
        let ended_by = EndReason::from(outcome.ended_by);
        let ticks = recorder.ticks();
        let c = outcome.counters;
        let goal = self.stack.goal_reached();
        recorder.finish(&session_end(&ended_by, ticks, &c, goal, bridge.clone()))?;
        Ok(RunReport {
            recording: self.spec.record,
            ticks,
            duration_s: outcome.last.time,
            goal_reached: self.stack.goal_reached(),
            plans: c.plans,
            rejected: c.rejected,
            ended_by,
            bridge,
            device_address: self.device_address,
        })
    }
}

/// The `session_end` record of a run.
fn session_end(
    ended_by: &EndReason,
    ticks: u64,
    c: &tandem_session::SessionCounters,
    goal_reached: bool,
    bridge: Option<BridgeCounters>,
) -> SessionEnd {
    SessionEnd {
        ended_by: Some(ended_by.clone()),
        ticks: Some(ticks),
        accepted: Some(c.accepted),
        rejected: Some(c.rejected),
        plans: Some(c.plans),
        goal_reached: Some(goal_reached),
        bridge,
        ..SessionEnd::default()
    }
}

/// Prepares and runs a session (no extra sinks).
pub fn run(spec: RunSpec, interrupt: &AtomicBool) -> Result<RunReport, RunError> {
    SessionRun::prepare(spec)?.run(&mut [], interrupt)
}

/// A session's device, the address it serves on (UDP) and the round trips it reports (web).
struct MadeDevice {
    device: Box<dyn Device>,
    address: Option<SocketAddr>,
    round_trips: Option<RoundTrips>,
}

/// The device of `spec`.
fn make_device(spec: &RunSpec) -> Result<MadeDevice, RunError> {
    let (device, address, round_trips): (Box<dyn Device>, _, _) = match &spec.device {
        DeviceSpec::Sim { script, realtime } => {
            let op = SimulatedOperator::new(
                &spec.model,
                &spec.object,
                script,
                spec.seed,
                spec.config.rate_hz,
                spec.config.planner.force_limit,
            )?;
            if *realtime {
                (Box::new(Paced::new(op)), None, None)
            } else {
                (Box::new(op), None, None)
            }
        }
        DeviceSpec::Udp { bind, trial } => {
            let bind_err = |source| RunError::Bind {
                addr: *bind,
                source,
            };
            let mut d = UdpDevice::bind(*bind).map_err(bind_err)?;
            if let Some(t) = trial {
                d = d.with_trial(t)?;
            }
            let addr = d.local_addr().map_err(bind_err)?;
            (Box::new(d), Some(addr), None)
        }
        DeviceSpec::Web { station, trial } => {
            let d = WebDevice::new(Arc::clone(station), Arc::clone(&spec.model), trial);
            let rt = d.round_trips();
            (Box::new(d), Some(station.local_addr()), Some(rt))
        }
    };
    Ok(MadeDevice {
        device,
        address,
        round_trips,
    })
}

/// Creates the recording (and its folder) and writes the header.
fn create_recorder(
    spec: &RunSpec,
    device: &str,
) -> Result<SessionRecorder<std::io::BufWriter<std::fs::File>>, RunError> {
    let script = match &spec.device {
        DeviceSpec::Sim { script, .. } => Some(script),
        DeviceSpec::Udp { .. } | DeviceSpec::Web { .. } => None,
    };
    let mut labels = spec.labels.clone();
    if let DeviceSpec::Web { trial, .. } = &spec.device {
        labels.extend(web_labels(trial));
    }
    let header = SessionHeader::new(&SessionSetup {
        scene: &spec.scene,
        object: &spec.object,
        seed: spec.seed,
        device,
        config: &spec.config,
        script,
        labels: &labels,
        build: &spec.build,
    })?;
    if let Some(dir) = spec.record.parent().filter(|d| !d.as_os_str().is_empty()) {
        create_dir(dir)?;
    }
    Ok(SessionRecorder::create(
        &spec.record,
        RecorderOptions::new(),
        &header.info,
        &header.attachments,
    )?)
}

/// What a recording says of the operator page's trial: the coupling and the input rate.
fn web_labels(t: &TrialInfo) -> BTreeMap<String, String> {
    BTreeMap::from([
        ("coupling".to_string(), t.coupling.name().to_string()),
        ("coupling_gain".to_string(), t.coupling_gain.to_string()),
        (
            "coupling_gain_rot".to_string(),
            t.coupling_gain_rot.to_string(),
        ),
        ("input_rate_hz".to_string(), t.input_rate_hz.to_string()),
    ])
}

fn create_dir(dir: &Path) -> Result<(), RunError> {
    std::fs::create_dir_all(dir).map_err(|source| RunError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })
}
