//! `tandem view`: recordings to Rerun (owned by the viewer work; wired here).

use anyhow::{Result, bail};
use std::path::PathBuf;

/// Arguments of `tandem view`.
pub struct ViewArgs {
    /// Recordings (two or more are shown under separate roots on one timeline).
    pub inputs: Vec<PathBuf>,
    /// Save to an `.rrd` file.
    pub save: Option<PathBuf>,
    /// Spawn a viewer.
    pub spawn: bool,
    /// Connect to a running viewer.
    pub connect: Option<String>,
    /// Per-tick data rate in the viewer, Hz.
    pub view_rate: f64,
}

/// Runs `tandem view`.
pub fn view_cmd(a: &ViewArgs) -> Result<String> {
    let _ = (&a.inputs, &a.save, a.spawn, &a.connect, a.view_rate);
    bail!("tandem view: the Rerun converter is being written")
}
