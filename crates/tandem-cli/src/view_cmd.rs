//! `tandem view`: recordings to Rerun (the converter is the `tandem-viewer` crate).

use anyhow::{Result, bail};
use std::path::PathBuf;
use tandem_viewer::{Sink, ViewOptions};

/// Arguments of `tandem view`.
#[derive(Clone, Debug, clap::Args)]
pub struct ViewArgs {
    /// One recording, or several to compare on one timeline under separate roots.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Save to this .rrd file.
    #[arg(long)]
    pub save: Option<PathBuf>,
    /// Spawn a Rerun viewer (`rerun` on the PATH).
    #[arg(long)]
    pub spawn: bool,
    /// Stream to a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy.
    #[arg(long)]
    pub connect: Option<String>,
    /// Rate of per-tick data in the viewer, Hz (the recording keeps every tick).
    #[arg(long, default_value_t = 50.0)]
    pub view_rate: f64,
}

/// Runs `tandem view`; returns the report to print. Without `--save` or `--connect` a viewer
/// is spawned.
pub fn view_cmd(a: &ViewArgs) -> Result<String> {
    let chosen =
        usize::from(a.save.is_some()) + usize::from(a.spawn) + usize::from(a.connect.is_some());
    if chosen > 1 {
        bail!("tandem view: give only one of --save, --spawn and --connect");
    }
    let sink = match (&a.save, &a.connect) {
        (Some(p), _) => Sink::Save(p.clone()),
        (None, Some(url)) => Sink::Connect(url.clone()),
        (None, None) => Sink::Spawn,
    };
    let opts = ViewOptions {
        view_rate_hz: a.view_rate,
        ..Default::default()
    };
    let stats = tandem_viewer::convert(&a.inputs, &sink, &opts)?;
    let mut s = stats.summary();
    s.push_str(&match &sink {
        Sink::Save(p) => format!(
            "saved {} (open it with `rerun {}`)\n",
            p.display(),
            p.display()
        ),
        Sink::Spawn => "sent to a spawned Rerun viewer\n".to_string(),
        Sink::Connect(url) => format!("sent to the Rerun viewer at {url}\n"),
    });
    Ok(s)
}
