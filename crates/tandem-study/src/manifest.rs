//! `study.json`: a participant's planned sequence and the state of every trial.
//!
//! The manifest is rewritten atomically (temporary file, `fsync`, rename, `fsync` of the
//! folder) before a trial starts (status `running`) and after it ends (`finished` or
//! `interrupted`), so after a crash or power loss it describes either the old or the new
//! state, never a torn one, and a trial is `finished` only once its recording is on disk.

use crate::sequence::PlannedTrial;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::path::{Path, PathBuf};
use tandem_recording::{EndReason, write_atomic};

/// The manifest format tag.
pub const MANIFEST_FORMAT: &str = "tandem-study-manifest/1";
/// The manifest's file name in the participant folder.
pub const MANIFEST_FILE_NAME: &str = "study.json";

/// State of a trial.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrialStatus {
    /// Started; if found on resume, the runner died during it.
    Running,
    /// Ended (goal, duration or device silence) and the recording is closed and synced.
    Finished,
    /// Stopped by Ctrl-C; the recording is closed but the trial will be run again.
    Interrupted,
}

/// How a trial ended, as its record holds it (`ended_by`): the session's [`EndReason`], or
/// the error that kept the trial from running.
///
/// Written as the text manifests have always held (`goal`, `device-silent`, …, or
/// `error: <message>`), so that a manifest reads and writes back to the same bytes; a reason
/// this version does not know is kept as [`EndReason::Other`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TrialEnd {
    /// The session ran and ended for this reason.
    Ended(EndReason),
    /// The trial could not be run: the runner's error message.
    Error(String),
}

impl TrialEnd {
    /// What precedes an error's message in the text.
    pub const ERROR_PREFIX: &'static str = "error: ";

    /// The end recorded as `text`: `error: <message>` is an error, any other text a reason.
    pub fn parse(text: &str) -> TrialEnd {
        match text.strip_prefix(Self::ERROR_PREFIX) {
            Some(message) => TrialEnd::Error(message.to_string()),
            None => TrialEnd::Ended(EndReason::parse(text)),
        }
    }

    /// The session's end reason (`None`: the trial did not run).
    pub fn reason(&self) -> Option<&EndReason> {
        match self {
            TrialEnd::Ended(r) => Some(r),
            TrialEnd::Error(_) => None,
        }
    }

    /// The device failed ([`EndReason::is_device_failure`]): the trial is not a result. An
    /// error is not a device failure.
    pub fn is_device_failure(&self) -> bool {
        self.reason().is_some_and(EndReason::is_device_failure)
    }
}

impl From<EndReason> for TrialEnd {
    fn from(r: EndReason) -> TrialEnd {
        TrialEnd::Ended(r)
    }
}

impl fmt::Display for TrialEnd {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TrialEnd::Ended(r) => f.write_str(r.as_str()),
            TrialEnd::Error(message) => write!(f, "{}{message}", Self::ERROR_PREFIX),
        }
    }
}

impl Serialize for TrialEnd {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for TrialEnd {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<TrialEnd, D::Error> {
        Ok(TrialEnd::parse(&String::deserialize(d)?))
    }
}

/// What happened to one trial of the sequence.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// Index in the sequence (1-based).
    pub index: u32,
    /// Recording file name (in the participant folder).
    pub file: String,
    /// Seed.
    pub seed: u64,
    /// Condition.
    pub condition: String,
    /// Practice trial.
    pub practice: bool,
    /// State.
    pub status: TrialStatus,
    /// How the trial ended (a session's reason, or the error that stopped it), once ended.
    #[serde(default)]
    pub ended_by: Option<TrialEnd>,
    /// Goal reached.
    #[serde(default)]
    pub goal_reached: bool,
    /// Ticks recorded.
    #[serde(default)]
    pub ticks: u64,
    /// Session time at the end, s.
    #[serde(default)]
    pub duration_s: f64,
    /// SHA-256 of the finished recording, hex.
    #[serde(default)]
    pub sha256: Option<String>,
    /// Wall-clock start, seconds since the Unix epoch.
    pub started_unix_s: u64,
    /// Wall-clock end, seconds since the Unix epoch.
    #[serde(default)]
    pub ended_unix_s: Option<u64>,
}

/// A recording set aside (an interrupted attempt, or a trial the operator chose to redo).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Discarded {
    /// Index of the trial in the sequence.
    pub index: u32,
    /// The file it was moved to (in the participant folder).
    pub file: String,
    /// `crashed`, `interrupted` or `redo`.
    pub reason: String,
    /// The trial record at the time, if there was one.
    #[serde(default)]
    pub record: Option<TrialRecord>,
}

/// A participant's `study.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`].
    pub format: String,
    /// Study id.
    pub study: String,
    /// The study file as given to `tandem study run`.
    pub study_file: String,
    /// SHA-256 of the study file when the participant started.
    pub study_digest: String,
    /// Participant id.
    pub participant: String,
    /// Device (`sim` or `udp`) of the last run.
    pub device: String,
    /// The planned sequence.
    pub sequence: Vec<PlannedTrial>,
    /// Trials started so far, by index (at most one record per index).
    pub trials: Vec<TrialRecord>,
    /// Recordings set aside.
    #[serde(default)]
    pub discarded: Vec<Discarded>,
    /// Every planned trial is finished.
    pub complete: bool,
    /// Wall-clock creation, seconds since the Unix epoch.
    pub created_unix_s: u64,
    /// Wall-clock last update, seconds since the Unix epoch.
    pub updated_unix_s: u64,
}

/// Why a manifest could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    /// IO.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Error.
        source: std::io::Error,
    },
    /// Not a valid manifest.
    #[error("{path}: not a valid study manifest: {detail}")]
    Invalid {
        /// File.
        path: String,
        /// What is wrong.
        detail: String,
    },
}

impl Manifest {
    /// A new manifest with nothing run yet, created at `now` (seconds since the Unix epoch,
    /// read by the caller: this crate reads no clock).
    pub fn new(
        study: &crate::Study,
        participant: &str,
        device: &str,
        sequence: Vec<PlannedTrial>,
        now: u64,
    ) -> Self {
        Manifest {
            format: MANIFEST_FORMAT.to_string(),
            study: study.id.clone(),
            study_file: study.file.display().to_string(),
            study_digest: study.digest.clone(),
            participant: participant.to_string(),
            device: device.to_string(),
            sequence,
            trials: Vec::new(),
            discarded: Vec::new(),
            complete: false,
            created_unix_s: now,
            updated_unix_s: now,
        }
    }

    /// Reads a manifest.
    pub fn load(path: &Path) -> Result<Manifest, ManifestError> {
        let bytes = std::fs::read(path).map_err(|source| ManifestError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let m: Manifest = serde_json::from_slice(&bytes).map_err(|e| ManifestError::Invalid {
            path: path.display().to_string(),
            detail: e.to_string(),
        })?;
        let invalid = |detail: String| ManifestError::Invalid {
            path: path.display().to_string(),
            detail,
        };
        if m.format != MANIFEST_FORMAT {
            return Err(invalid(format!(
                "format '{}', expected '{MANIFEST_FORMAT}'",
                m.format
            )));
        }
        if m.sequence.is_empty() {
            return Err(invalid("its sequence plans no trial".to_string()));
        }
        if let Some(f) = m.files().find(|f| !is_plain_file_name(f)) {
            return Err(invalid(format!(
                "the recording '{}' is not a file name of the participant's folder (a path \
                 that leaves it, or an absolute one)",
                tandem_model::sanitized(f, 120)
            )));
        }
        Ok(m)
    }

    /// Every file name the manifest holds (planned, started, set aside).
    fn files(&self) -> impl Iterator<Item = &str> {
        (self.sequence.iter().map(|p| p.file.as_str()))
            .chain(self.trials.iter().map(|t| t.file.as_str()))
            .chain(self.discarded.iter().map(|d| d.file.as_str()))
            .chain(
                (self.discarded.iter())
                    .filter_map(|d| d.record.as_ref())
                    .map(|r| r.file.as_str()),
            )
    }

    /// Writes the manifest atomically to `path`, stamped as updated at `now` (seconds since
    /// the Unix epoch, read by the caller).
    pub fn save(&mut self, path: &Path, now: u64) -> Result<(), ManifestError> {
        self.updated_unix_s = now;
        self.complete = self.next_unfinished().is_none();
        let mut bytes = serde_json::to_vec_pretty(self).map_err(|e| ManifestError::Invalid {
            path: path.display().to_string(),
            detail: e.to_string(),
        })?;
        bytes.push(b'\n');
        write_atomic(path, &bytes).map_err(|source| ManifestError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// The record of trial `index`.
    pub fn record(&self, index: u32) -> Option<&TrialRecord> {
        self.trials.iter().find(|t| t.index == index)
    }

    /// Sets (replaces) the record of a trial.
    pub fn set_record(&mut self, r: TrialRecord) {
        self.trials.retain(|t| t.index != r.index);
        self.trials.push(r);
        self.trials.sort_by_key(|t| t.index);
    }

    /// Removes and returns the record of trial `index`.
    pub fn take_record(&mut self, index: u32) -> Option<TrialRecord> {
        let i = self.trials.iter().position(|t| t.index == index)?;
        Some(self.trials.remove(i))
    }

    /// The first planned trial that is not finished.
    pub fn next_unfinished(&self) -> Option<&PlannedTrial> {
        self.sequence.iter().find(|p| {
            self.record(p.index)
                .is_none_or(|r| r.status != TrialStatus::Finished)
        })
    }

    /// The finished trial with the highest index.
    pub fn last_finished(&self) -> Option<&TrialRecord> {
        self.trials
            .iter()
            .rev()
            .find(|t| t.status == TrialStatus::Finished)
    }

    /// Number of finished trials.
    pub fn finished(&self) -> usize {
        self.trials
            .iter()
            .filter(|t| t.status == TrialStatus::Finished)
            .count()
    }
}

/// True for a name of a file directly in the participant's folder: not empty, no path
/// separator, not `.` or `..`. Everything a manifest names is read from that folder, so a
/// damaged or hostile `study.json` cannot make the report read a file elsewhere.
pub fn is_plain_file_name(name: &str) -> bool {
    !name.is_empty()
        && name != "."
        && name != ".."
        && !name.contains(['/', '\\', '\0'])
        && !Path::new(name).is_absolute()
}

/// Hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest as _;
    hex::encode(sha2::Sha256::digest(bytes))
}

/// A free name `<stem>.<tag>-N.mcap` next to `file` (N = 1, 2, …).
pub fn aside_name(dir: &Path, file: &str, tag: &str) -> PathBuf {
    let stem = file.strip_suffix(".mcap").unwrap_or(file);
    (1..)
        .map(|n| dir.join(format!("{stem}.{tag}-{n}.mcap")))
        .find(|p| !p.exists())
        .unwrap_or_else(|| dir.join(format!("{stem}.{tag}.mcap")))
}
