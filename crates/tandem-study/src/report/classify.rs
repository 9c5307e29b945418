//! What became of each recording of a participant, from the manifest: the one classification
//! the study report (which trials it summarises, which it lists as excluded) and the export
//! (its `status` column) share.

use crate::manifest::{Manifest, TrialEnd, TrialRecord, TrialStatus};
use serde::Serialize;
use tandem_recording::EndReason;

/// The fate of one recording of a study.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RecordingStatus {
    /// A finished trial, the one counted for its place in the sequence.
    Finished,
    /// Set aside by the operator's redo (`redo` or `redo: <reason>`); the trial was run again.
    Redo,
    /// Not run to its end: the runner died (`crashed`), Ctrl-C (`interrupted`), a recording
    /// without a finished record (`stale`), or a trial still `running`.
    Partial,
    /// Ended by a device failure (`ended_by` `device-silent`, `device-invalid`, …).
    DeviceFailure,
}

impl RecordingStatus {
    /// The name written in tables (`finished`, `redo`, `partial`, `device-failure`).
    pub fn as_str(self) -> &'static str {
        match self {
            RecordingStatus::Finished => "finished",
            RecordingStatus::Redo => "redo",
            RecordingStatus::Partial => "partial",
            RecordingStatus::DeviceFailure => "device-failure",
        }
    }

    /// The status of a discarded recording from its manifest reason (`redo…`, `crashed`,
    /// `interrupted`, `stale`, or the end reason of a device failure).
    pub fn of_discard_reason(reason: &str) -> RecordingStatus {
        if reason == "redo" || reason.starts_with("redo:") {
            RecordingStatus::Redo
        } else if EndReason::parse(reason).is_device_failure() {
            RecordingStatus::DeviceFailure
        } else {
            RecordingStatus::Partial
        }
    }
}

/// One recording of a participant's folder, classified.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StudyRecording {
    /// Index of the trial in the sequence.
    pub index: u32,
    /// File name in the participant folder.
    pub file: String,
    /// Condition.
    pub condition: String,
    /// A practice trial.
    pub practice: bool,
    /// Repetition of the condition (0 if the sequence does not have the trial).
    pub repetition: u32,
    /// Its fate.
    pub status: RecordingStatus,
    /// The detail: `ended_by` of a finished trial, the reason of a discarded one.
    pub detail: String,
    /// The trial record (absent for a stale recording found without one).
    pub record: Option<TrialRecord>,
}

/// Every recording a manifest knows of: its trial records (finished or not), then its
/// discarded recordings, in that order.
pub fn study_recordings(m: &Manifest) -> Vec<StudyRecording> {
    let planned = |index: u32| m.sequence.iter().find(|p| p.index == index);
    let mut out: Vec<StudyRecording> = m
        .trials
        .iter()
        .map(|t| {
            let failed = t.ended_by.as_ref().is_some_and(TrialEnd::is_device_failure);
            let ended_by = t.ended_by.as_ref().map(ToString::to_string);
            let ended_by = ended_by.unwrap_or_default();
            let status = match t.status {
                TrialStatus::Finished if failed => RecordingStatus::DeviceFailure,
                TrialStatus::Finished => RecordingStatus::Finished,
                TrialStatus::Running | TrialStatus::Interrupted => RecordingStatus::Partial,
            };
            let detail = match t.status {
                TrialStatus::Running => "running".to_string(),
                TrialStatus::Interrupted if ended_by.is_empty() => "interrupted".to_string(),
                _ => ended_by,
            };
            StudyRecording {
                index: t.index,
                file: t.file.clone(),
                condition: t.condition.clone(),
                practice: t.practice,
                repetition: planned(t.index).map_or(0, |p| p.repetition),
                status,
                detail,
                record: Some(t.clone()),
            }
        })
        .collect();
    for d in &m.discarded {
        let plan = planned(d.index);
        out.push(StudyRecording {
            index: d.index,
            file: d.file.clone(),
            condition: d
                .record
                .as_ref()
                .map(|r| r.condition.clone())
                .or_else(|| plan.map(|p| p.condition.clone()))
                .unwrap_or_default(),
            practice: d
                .record
                .as_ref()
                .map(|r| r.practice)
                .or_else(|| plan.map(|p| p.practice))
                .unwrap_or(false),
            repetition: plan.map_or(0, |p| p.repetition),
            status: RecordingStatus::of_discard_reason(&d.reason),
            detail: d.reason.clone(),
            record: d.record.clone(),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discard_reasons() {
        use RecordingStatus::*;
        for (reason, want) in [
            ("redo", Redo),
            ("redo: sneezed", Redo),
            ("crashed", Partial),
            ("interrupted", Partial),
            ("stale", Partial),
            ("device-silent", DeviceFailure),
            ("device-invalid", DeviceFailure),
            ("redone", Partial),
        ] {
            assert_eq!(RecordingStatus::of_discard_reason(reason), want, "{reason}");
        }
        assert_eq!(DeviceFailure.as_str(), "device-failure");
    }
}
