//! `tandem study run|report` (owned by the studies work; wired here).

use anyhow::{Result, bail};
use std::path::PathBuf;

/// Arguments of `tandem study run`.
pub struct StudyRunArgs {
    /// Study file.
    pub study: PathBuf,
    /// Participant id.
    pub participant: String,
    /// Device.
    pub device: crate::run::Device,
    /// No pauses between trials.
    pub unattended: bool,
    /// Overwrite a finished participant.
    pub force: bool,
    /// Root folder of recordings.
    pub recordings: PathBuf,
}

/// Arguments of `tandem study report`.
pub struct StudyReportArgs {
    /// Study file.
    pub study: PathBuf,
    /// Replay with this configuration variant.
    pub replay_config: Option<PathBuf>,
    /// Root folder of recordings.
    pub recordings: PathBuf,
    /// Output folder of the report.
    pub out: Option<PathBuf>,
}

/// Runs `tandem study run`.
pub fn study_run(a: &StudyRunArgs) -> Result<String> {
    let _ = (&a.study, &a.participant, a.device, a.unattended, a.force, &a.recordings);
    bail!("tandem study run: being written")
}

/// Runs `tandem study report`.
pub fn study_report(a: &StudyReportArgs) -> Result<String> {
    let _ = (&a.study, &a.replay_config, &a.recordings, &a.out);
    bail!("tandem study report: being written")
}
