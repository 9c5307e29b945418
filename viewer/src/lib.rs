//! Rerun views of Tandem sessions: every layer of the planner over time, offline (a recording
//! converted to an `.rrd` file, a spawned viewer or a running one) and live (a session streamed
//! while it runs).
//!
//! The entity trees of a lone session (docs/viewer.md has every entity):
//!
//! | entity | content |
//! |---|---|
//! | `world/geometry` | obstacle meshes, opaque with their edges (moving ones follow their recorded poses), workspace, octree leaves by class (hidden by default) |
//! | `world/semantic` | places as outlines coloured by complexity and named on their floor; fills (hidden by default); cluttered places marked |
//! | `world/topology` | borders, graph edges between border centres (their distances hidden by default), the current topological path |
//! | `world/plan` | milestones and step paths of the current plan, the RRT tree of the current step, reached milestones |
//! | `world/device` | the object's pose and mesh, its trail, the guidance force and torque arrows |
//! | `legend`, `world` (annotation context) | what the colours mean |
//! | `series/...` | authority weight, intent probability per candidate border, guidance force norm, random configurations per plan (points) |
//! | `events` | re-plans with their reason, milestones, borders entered, … as a text log |
//!
//! Several recordings are trials compared in one view: the scene once (per distinct scene),
//! each trial's own entities under `world/trials/<label>/`, one series per trial on shared
//! plots (`series/<group>/<label>`), events under `events/<label>`, coloured by study
//! condition (else participant, else trial) and aligned on [`ViewOptions::align`].
//!
//! Timelines: `time` (session time, a duration in seconds) and `tick` (sequence). Per-tick data
//! is decimated to [`ViewOptions::view_rate_hz`] (default [`DEFAULT_VIEW_RATE_HZ`]); plans and
//! events are logged at their own tick, never dropped.

// The viewer's errors carry the recording reader's damage report (a large enum); they are
// returned once per file, not per tick, so their size costs nothing.
#![allow(clippy::result_large_err)]
#![allow(
    clippy::disallowed_methods,
    reason = "drawing only (feature edges, the camera): nothing here reaches a tick, a plan or a digest (issue 37)"
)]

mod blueprint;
mod compare;
mod convert;
mod live;
mod logger;
mod scene_layers;

pub use convert::{convert, convert_into, convert_to_rrd};
pub use live::LiveView;

use std::collections::BTreeSet;
use std::path::PathBuf;

/// Default rate of per-tick data in the viewer, Hz (the recording keeps every tick).
pub const DEFAULT_VIEW_RATE_HZ: f64 = 50.0;

/// The session-time timeline (a duration, seconds).
pub const TIMELINE_TIME: &str = "time";

/// The tick timeline (a sequence).
pub const TIMELINE_TICK: &str = "tick";

/// The Rerun application id of every Tandem recording.
pub const APPLICATION_ID: &str = "tandem";

/// How a session is turned into Rerun data.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewOptions {
    /// Rate of per-tick data (device pose, guidance, authority, intent, obstacles), Hz.
    pub view_rate_hz: f64,
    /// Length of the device trail, seconds of session time.
    pub trail_s: f64,
    /// Rate at which the trail is refreshed, Hz (at most the view rate).
    pub trail_rate_hz: f64,
    /// Arrow length per newton of guidance force, m/N.
    pub force_scale: f64,
    /// Arrow length per newton-metre of guidance torque, m/(N·m).
    pub torque_scale: f64,
    /// Log the octree leaves (hidden by default in the layout).
    pub octree: bool,
    /// What several trials are aligned on (time 0 of each).
    pub align: Align,
    /// Top of the guidance-force plot, N: the device's force limit. `None`: the recording's
    /// (offline), the default configuration's 10 N (live).
    pub force_limit_n: Option<f64>,
}

/// What the trials of a comparison are aligned on: time 0 of each trial is its start or its
/// first such event (earlier data is at negative times).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Align {
    /// The session start.
    #[default]
    Start,
    /// The first re-plan that is not the initial plan.
    FirstReplan,
    /// The first border entered.
    FirstBorder,
}

impl Align {
    /// What a trial aligned this way is aligned on, in words.
    pub fn describe(self) -> &'static str {
        match self {
            Align::Start => "session start",
            Align::FirstReplan => "re-plan",
            Align::FirstBorder => "border entry",
        }
    }
}

impl Default for ViewOptions {
    fn default() -> Self {
        ViewOptions {
            view_rate_hz: DEFAULT_VIEW_RATE_HZ,
            trail_s: 10.0,
            trail_rate_hz: 10.0,
            force_scale: 0.05,
            torque_scale: 0.5,
            octree: true,
            align: Align::Start,
            force_limit_n: None,
        }
    }
}

impl ViewOptions {
    /// Checks the rates and scales.
    pub fn validate(&self) -> Result<(), ViewerError> {
        if !(self.view_rate_hz.is_finite() && self.view_rate_hz > 0.0) {
            return Err(ViewerError::Options(format!(
                "view rate must be a positive number of Hz, got {}",
                self.view_rate_hz
            )));
        }
        if !(self.trail_rate_hz.is_finite() && self.trail_rate_hz > 0.0) {
            return Err(ViewerError::Options(format!(
                "trail rate must be a positive number of Hz, got {}",
                self.trail_rate_hz
            )));
        }
        if !(self.trail_s.is_finite() && self.trail_s >= 0.0) {
            return Err(ViewerError::Options(format!(
                "trail length must be a non-negative number of seconds, got {}",
                self.trail_s
            )));
        }
        if !(self.force_scale.is_finite() && self.torque_scale.is_finite()) {
            return Err(ViewerError::Options("arrow scales must be finite".into()));
        }
        Ok(())
    }
}

/// Where the Rerun data goes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Sink {
    /// Save to an `.rrd` file.
    Save(PathBuf),
    /// Spawn a viewer (`rerun` from the PATH) and stream to it.
    Spawn,
    /// Stream to a running viewer, e.g. `rerun+http://127.0.0.1:9876/proxy`.
    Connect(String),
}

/// Errors of the viewer.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// Bad options.
    #[error("invalid viewer options: {0}")]
    Options(String),
    /// Nothing to show.
    #[error("no recording given")]
    NoInput,
    /// A recording could not be opened at all.
    #[error("cannot open the recording: {source}")]
    Open {
        /// The recording.
        path: String,
        /// Why.
        #[source]
        source: tandem_recording::RecordingError,
    },
    /// The Rerun SDK refused to create the stream or to log.
    #[error("rerun: {0}")]
    Rerun(#[from] rerun::RecordingStreamError),
    /// The data could not be flushed to the sink.
    #[error("rerun: cannot flush to the sink: {0}")]
    Flush(String),
    /// The output file could not be prepared.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// What one session contributed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SessionStats {
    /// The recording (empty for a live session).
    pub source: String,
    /// The trial's label and entity name in a comparison (empty when it is the only one).
    pub root: String,
    /// Session time shown as time 0 on the `time` timeline (the event a comparison is aligned
    /// on), s.
    pub time_offset_s: f64,
    /// Said about the conversion that is not damage (e.g. a trial without the event the
    /// comparison is aligned on).
    pub notes: Vec<String>,
    /// Scene name.
    pub scene: String,
    /// Ticks read.
    pub ticks_read: u64,
    /// Ticks whose per-tick data was logged (after decimation).
    pub ticks_logged: u64,
    /// Plans seen.
    pub plans: u64,
    /// Events seen.
    pub events: u64,
    /// Session time of the last tick, s.
    pub duration_s: f64,
    /// What could not be read (damaged tail, undecodable messages, missing scene…). The
    /// readable part was converted anyway.
    pub damage: Vec<String>,
    /// The file itself is damaged (a truncated or corrupt MCAP file: `tandem recover`
    /// rebuilds a valid one), not only some of its messages.
    pub damaged_file: bool,
}

/// What a conversion logged.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ConversionStats {
    /// One entry per session, in input order.
    pub sessions: Vec<SessionStats>,
    /// Every entity path logged to (without the leading `/`), sorted.
    pub entity_paths: BTreeSet<String>,
    /// Every timeline data was logged on, sorted.
    pub timelines: BTreeSet<String>,
    /// Log calls the SDK refused (the first few messages are in [`Self::log_errors`]).
    pub log_error_count: u64,
    /// The first log errors.
    pub log_errors: Vec<String>,
    /// In a comparison, what the trial colours stand for: `condition`, `participant` or
    /// `trial`.
    pub color_key: Option<String>,
}

impl ConversionStats {
    /// True when every recording was read to its end without damage.
    pub fn is_clean(&self) -> bool {
        self.log_error_count == 0 && self.sessions.iter().all(|s| s.damage.is_empty())
    }

    /// A short human summary (one line per session, then damage).
    pub fn summary(&self) -> String {
        let mut s = String::new();
        for x in &self.sessions {
            s.push_str(&format!(
                "{}{}: scene {}, {} ticks ({:.2} s), {} logged, {} plans, {} events\n",
                if x.source.is_empty() {
                    "live session"
                } else {
                    &x.source
                },
                if x.root.is_empty() {
                    String::new()
                } else {
                    format!(" (trial {})", x.root)
                },
                if x.scene.is_empty() { "?" } else { &x.scene },
                x.ticks_read,
                x.duration_s,
                x.ticks_logged,
                x.plans,
                x.events
            ));
            for n in &x.notes {
                s.push_str(&format!("  note: {n}\n"));
            }
            for d in &x.damage {
                s.push_str(&format!("  damage: {d}\n"));
            }
        }
        if let Some(k) = &self.color_key {
            s.push_str(&format!("trials coloured by {k}\n"));
        }
        if self.log_error_count > 0 {
            s.push_str(&format!("  {} log calls refused", self.log_error_count));
            if let Some(e) = self.log_errors.first() {
                s.push_str(&format!(" (first: {e})"));
            }
            s.push('\n');
        }
        s
    }
}

/// Opens a Rerun recording stream on a sink.
pub fn open_stream(
    sink: &Sink,
    recording_name: &str,
) -> Result<rerun::RecordingStream, ViewerError> {
    let b = rerun::RecordingStreamBuilder::new(APPLICATION_ID).recording_name(recording_name);
    let rec = match sink {
        Sink::Save(path) => {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|source| ViewerError::Io {
                    path: dir.display().to_string(),
                    source,
                })?;
            }
            b.save(path)?
        }
        Sink::Spawn => b.spawn()?,
        Sink::Connect(url) => b.connect_grpc_opts(url.clone())?,
    };
    // Only the session timelines: no wall-clock `log_time` / `log_tick`.
    rec.set_log_time_enabled(false);
    rec.set_log_tick_enabled(false);
    Ok(rec)
}
