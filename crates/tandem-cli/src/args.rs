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
}

impl DeviceKind {
    /// The name recorded in `/session/info` and study manifests.
    pub fn name(self) -> &'static str {
        match self {
            DeviceKind::Sim => "sim",
            DeviceKind::Udp => "udp",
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
    /// Device: the simulated operator or a UDP device.
    #[arg(long, value_enum, default_value = "sim")]
    pub device: DeviceKind,
    /// UDP address to listen on (device udp).
    #[arg(long, default_value = "127.0.0.1:47800")]
    pub bind: SocketAddr,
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
