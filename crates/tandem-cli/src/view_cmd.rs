//! `tandem view`: recordings to Rerun (the converter is the `tandem-viewer` crate).

use anyhow::{Result, bail};
use std::path::PathBuf;
#[cfg(feature = "viewer")]
use {
    anyhow::Context,
    tandem_viewer::{Align, Sink, ViewOptions},
};

/// The error of a command that needs Rerun output in a `tandem` built without the `viewer`
/// feature (`cargo build -p tandem-cli --no-default-features`).
#[cfg(not(feature = "viewer"))]
pub fn no_viewer(what: &str) -> anyhow::Error {
    anyhow::anyhow!(
        "{what} needs the Rerun viewer, and this tandem was built without it \
         (the `viewer` feature is off); rebuild with `cargo build -p tandem-cli --features viewer`"
    )
}

/// Arguments of `tandem view`.
#[derive(Clone, Debug, clap::Args)]
pub struct ViewArgs {
    /// One recording, or several (files or folders of them, e.g. a study's output) to compare:
    /// the scene once, one trail and one series per trial, coloured by study condition (else
    /// participant, else trial).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// What the trials of a comparison are aligned on (their time 0).
    #[arg(long, value_enum, default_value = "start")]
    pub align: AlignArg,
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

/// `--align`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum AlignArg {
    /// The session start.
    Start,
    /// The first re-plan after the initial plan.
    Replan,
    /// The first border entered.
    Border,
}

#[cfg(feature = "viewer")]
impl From<AlignArg> for Align {
    fn from(a: AlignArg) -> Self {
        match a {
            AlignArg::Start => Align::Start,
            AlignArg::Replan => Align::FirstReplan,
            AlignArg::Border => Align::FirstBorder,
        }
    }
}

/// The recordings named: files as given, folders expanded to the `*.mcap` below them (sorted).
#[cfg(feature = "viewer")]
fn expand(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let found = tandem_replay::list_recordings(std::slice::from_ref(p))
                .with_context(|| format!("tandem view: cannot list {}", p.display()))?;
            if found.is_empty() {
                bail!("tandem view: no .mcap recording below {}", p.display());
            }
            out.extend(found);
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

/// Runs `tandem view`; returns the report to print. Without `--save` or `--connect` a viewer
/// is spawned. Without the `viewer` feature, an error saying so.
pub fn view_cmd(a: &ViewArgs) -> Result<String> {
    let chosen =
        usize::from(a.save.is_some()) + usize::from(a.spawn) + usize::from(a.connect.is_some());
    if chosen > 1 {
        bail!("tandem view: give only one of --save, --spawn and --connect");
    }
    convert(a)
}

#[cfg(not(feature = "viewer"))]
fn convert(_: &ViewArgs) -> Result<String> {
    Err(no_viewer("tandem view"))
}

#[cfg(feature = "viewer")]
fn convert(a: &ViewArgs) -> Result<String> {
    let sink = match (&a.save, &a.connect) {
        (Some(p), _) => Sink::Save(p.clone()),
        (None, Some(url)) => Sink::Connect(url.clone()),
        (None, None) => Sink::Spawn,
    };
    let opts = ViewOptions {
        view_rate_hz: a.view_rate,
        align: a.align.into(),
        ..Default::default()
    };
    let inputs = expand(&a.inputs)?;
    let stats = tandem_viewer::convert(&inputs, &sink, &opts)?;
    let mut s = stats.summary();
    for damaged in stats.sessions.iter().filter(|st| st.damaged_file) {
        s.push_str(&crate::record_tools::recover_hint(std::path::Path::new(
            &damaged.source,
        )));
        s.push('\n');
    }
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
