//! Command-line arguments shared by several subcommands (flattened into each).

use anyhow::Result;
use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::PathBuf;

/// Which device drives a session.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DeviceKind {
    /// The simulated operator.
    Sim,
    /// An external device over UDP.
    Udp,
    /// A person at the operator page in a browser or a WebXR headset.
    Web,
}

impl DeviceKind {
    /// The name recorded in `/session/info` and study manifests.
    pub fn name(self) -> &'static str {
        match self {
            DeviceKind::Sim => "sim",
            DeviceKind::Udp => "udp",
            DeviceKind::Web => "web",
        }
    }
}

/// Scene, object and seed (`plan`, `run`).
#[derive(Clone, Debug, clap::Args)]
pub struct SetupArgs {
    /// Scene file (default: the built-in environment 1).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Manipulated object.
    #[arg(long, default_value = "cube")]
    pub object: String,
    /// Seed (of the planner, and of the simulated operator).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// The device of a session (`run`, `study run`).
#[derive(Clone, Debug, clap::Args)]
pub struct DeviceArgs {
    /// Device: the simulated operator, a UDP device, or a person at the operator page
    /// (web: docs/operator-station.md).
    #[arg(long, value_enum, default_value = "sim")]
    pub device: DeviceKind,
    /// Address to listen on [default: 127.0.0.1:47800 for udp, 127.0.0.1:47900 for web].
    /// Loopback unless you name another address.
    #[arg(long)]
    pub bind: Option<SocketAddr>,
    /// How the operator page applies the guidance without a haptic arm (device web; a
    /// study condition's `coupling` overrides it).
    #[arg(long, value_enum, default_value = "pseudo-haptic")]
    pub coupling: CouplingArg,
    /// Pseudo-haptic gain, (m/s)/N (device web).
    #[arg(long, default_value_t = tandem_device::DEFAULT_COUPLING_GAIN)]
    pub coupling_gain: f64,
    /// Rotational pseudo-haptic gain, (rad/s)/(N·m) (device web).
    #[arg(long, default_value_t = tandem_device::DEFAULT_COUPLING_GAIN_ROT)]
    pub coupling_gain_rot: f64,
    /// Hide the places and the planned path on the page by default (device web; the
    /// experimenter can still switch them on there).
    #[arg(long)]
    pub no_overlay: bool,
}

/// `--coupling`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CouplingArg {
    /// The guidance moves the object as a hand following it would.
    PseudoHaptic,
    /// The guidance is only shown and felt (rumble, controller pulses).
    None,
}

impl From<CouplingArg> for tandem_device::Coupling {
    fn from(c: CouplingArg) -> Self {
        match c {
            CouplingArg::PseudoHaptic => tandem_device::Coupling::PseudoHaptic,
            CouplingArg::None => tandem_device::Coupling::None,
        }
    }
}

impl DeviceArgs {
    /// The address to listen on: `--bind`, or the device's default on loopback.
    pub fn bind_addr(&self) -> SocketAddr {
        self.bind.unwrap_or_else(|| {
            let port = if self.device == DeviceKind::Web {
                47900
            } else {
                47800
            };
            SocketAddr::from(([127, 0, 0, 1], port))
        })
    }
}

/// Worker threads by default: the available parallelism.
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// `KEY=VALUE` labels.
pub fn parse_labels(labels: &[String]) -> Result<BTreeMap<String, String>> {
    labels
        .iter()
        .map(|l| {
            l.split_once('=')
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .ok_or_else(|| anyhow::anyhow!("label '{l}' is not KEY=VALUE"))
        })
        .collect()
}
