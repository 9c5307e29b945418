//! `tandem info` and `tandem recover`.

use anyhow::{Context, Result};
use std::path::Path;
use tandem_export::{Damage, ExportError};
use tandem_mcap::{RecordingError, info, recover};
use tandem_recording::{SessionInfo, SessionReader};
use tandem_replay::DoctorError;
use tandem_replay::ReplayError;
use tandem_runner::RunError;

/// What `tandem info --json` prints.
#[derive(serde::Serialize)]
pub struct InfoOut {
    /// Generic MCAP facts.
    pub file: tandem_mcap::RecordingInfo,
    /// The session header, when the file is a Tandem session recording.
    pub session: Option<SessionInfo>,
}

/// `tandem info FILE [--json]`.
pub fn info_cmd(path: &Path, json: bool) -> Result<String> {
    let file = match info(path) {
        Ok(i) => i,
        Err(e @ RecordingError::Damaged { .. }) => {
            return Err(anyhow::anyhow!(
                "{e}\nthe file is damaged (was the recorder killed?); {}",
                recover_hint(path)
            ));
        }
        Err(e) => return Err(e.into()),
    };
    let session = SessionReader::open(path).ok().map(|r| r.info().clone());
    if json {
        return Ok(serde_json::to_string_pretty(&InfoOut { file, session })?);
    }
    let mut s = format!("{file}");
    if let Some(si) = session {
        s.push_str(&format!(
            "session:     scene {} (digest {}), object {}, seed {}, device {}, {} Hz\n             Tandem {} ({}), schema v{}\n",
            si.scene_name,
            &si.scene_digest[..12.min(si.scene_digest.len())],
            si.object,
            si.seed,
            si.device,
            si.rate_hz,
            si.tandem_version,
            si.git_revision,
            si.schema_version
        ));
        for (k, v) in &si.labels {
            s.push_str(&format!("             {k} = {v}\n"));
        }
    } else {
        s.push_str("session:     (not a Tandem session recording: no /session/info)\n");
    }
    Ok(s)
}

/// What a message about the damaged recording `path` ends with: the command that salvages
/// what is readable (the MCAP layer's message says only that it can be salvaged).
pub fn recover_hint(path: &Path) -> String {
    format!(
        "rebuild a valid file with: tandem recover {} FIXED.mcap",
        path.display()
    )
}

/// The damaged recording an error is about: a [`RecordingError::Damaged`] among its causes
/// (an export's damaged file too), or inside the replay, doctor and run errors that show it
/// as their own.
pub fn damaged_file(e: &anyhow::Error) -> Option<&Path> {
    e.chain().find_map(|cause| {
        let recording = cause.downcast_ref::<RecordingError>().or_else(|| {
            match (
                cause.downcast_ref::<ReplayError>(),
                cause.downcast_ref::<DoctorError>(),
                cause.downcast_ref::<RunError>(),
            ) {
                (Some(ReplayError::Recording(r)), _, _)
                | (_, Some(DoctorError::Recording(r)), _)
                | (_, _, Some(RunError::Recording(r))) => Some(r),
                _ => None,
            }
        });
        match (recording, cause.downcast_ref::<ExportError>()) {
            (Some(RecordingError::Damaged { path, .. }), _) => Some(path.as_path()),
            (_, Some(ExportError::Damaged { path, damage, .. }))
                if matches!(**damage, Damage::Recording(RecordingError::Damaged { .. })) =>
            {
                Some(path.as_path())
            }
            _ => None,
        }
    })
}

/// `tandem recover IN OUT`: the summary, and how many messages were kept.
pub fn recover_cmd(input: &Path, output: &Path) -> Result<(String, u64)> {
    let r = recover(input, output)
        .with_context(|| format!("recovering {} into {}", input.display(), output.display()))?;
    let text = format!(
        "recovered {} messages up to session time {} into {} ({} attachments, {} metadata records){}\n",
        r.messages_kept,
        r.last_log_time_ns
            .map_or("-".to_string(), |t| format!("{:.3} s", t as f64 * 1e-9)),
        output.display(),
        r.attachments_kept,
        r.metadata_kept,
        r.damage
            .as_ref()
            .map_or(String::new(), |d| format!("\ndamage found: {d}"))
    );
    Ok((text, r.messages_kept))
}
