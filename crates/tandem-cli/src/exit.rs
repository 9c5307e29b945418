//! The exit codes of `tandem`, all in one place; the README's table lists the same.
//!
//! A script driving Tandem (a study pipeline, a Slurm job) must tell "worked" from "ran but
//! the result is not what was asked for" without parsing the output.

use tandem_recording::EndReason;

/// The command did what was asked.
pub const OK: u8 = 0;
/// An error stopped the command (bad input, IO, an unreadable recording); the message on
/// standard error says where and why.
pub const ERROR: u8 = 1;
/// The command line does not parse (clap exits with it itself: listed for the table).
#[allow(dead_code)]
pub const USAGE: u8 = 2;
/// `replay --require-identical`: the replayed outputs differ from the recorded ones (or
/// the recording is damaged).
pub const DIVERGED: u8 = 3;
/// `plan`: the planner found no path (`success: false`).
pub const NO_PATH: u8 = 4;
/// `recover`: nothing could be recovered (zero messages).
pub const NOTHING_RECOVERED: u8 = 5;
/// `run`: the session ended because the device failed (`device-silent`: no packet for too
/// long; `device-invalid`: only refused inputs). The recording up to then is kept.
pub const DEVICE_FAILED: u8 = 6;
/// `doctor`: a health threshold is violated (rate, jitter, gap, refused inputs, dropped
/// packets, an unclosed or damaged recording).
pub const UNHEALTHY: u8 = 7;
/// `replay --closed-loop --require-reliable`: the fit's self-consistency exceeds its
/// thresholds, so the counterfactual is not a result (docs/counterfactual.md).
pub const UNRELIABLE: u8 = 8;
/// `run`, `study run`: interrupted (Ctrl-C); what was recorded is kept and closed.
pub const INTERRUPTED: u8 = 130;

/// The exit code of a session that ended for `ended_by`.
pub fn for_session_end(ended_by: &EndReason) -> u8 {
    match ended_by {
        EndReason::Interrupted => INTERRUPTED,
        EndReason::DeviceSilent | EndReason::DeviceInvalid => DEVICE_FAILED,
        EndReason::Goal
        | EndReason::Duration
        | EndReason::Sink
        | EndReason::InputsExhausted
        | EndReason::ParticipantDone
        | EndReason::ParticipantGaveUp
        | EndReason::Other(_) => OK,
    }
}

/// An error and its causes as one line, `outer: cause: root`, each cause written once:
/// a cause whose text its parent already shows (errors that print their source *and* return
/// it from `source()`) is not repeated. An error about a damaged recording ends with the
/// `tandem recover` command that salvages it.
pub fn message(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    if let Some(path) = crate::record_tools::damaged_file(e) {
        line.push_str("; ");
        line.push_str(&crate::record_tools::recover_hint(path));
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An error that prints its source and also returns it, as `thiserror` makes them.
    #[derive(Debug)]
    struct Open {
        source: std::io::Error,
    }

    impl std::fmt::Display for Open {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "cannot open recording r.mcap: {}", self.source)
        }
    }

    impl std::error::Error for Open {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.source)
        }
    }

    #[test]
    fn a_cause_is_written_once() {
        let io = std::io::Error::other("not an MCAP file");
        let e = anyhow::Error::new(Open { source: io }).context("tandem view");
        assert_eq!(
            message(&e),
            "tandem view: cannot open recording r.mcap: not an MCAP file"
        );
        let plain = anyhow::anyhow!("root").context("middle").context("top");
        assert_eq!(message(&plain), "top: middle: root");
    }

    /// `cut.mcap`, cut off after 100 bytes.
    fn cut_recording() -> tandem_mcap::RecordingError {
        tandem_mcap::RecordingError::Damaged {
            path: "cut.mcap".into(),
            offset: 100,
            what: tandem_mcap::Damage::NoFooter { file_len: 100 },
            messages_before: 3,
            last_log_time_ns: None,
        }
    }

    #[test]
    fn a_damaged_recording_ends_with_the_recover_command() {
        let damaged = cut_recording();
        // The MCAP layer names no command; the CLI adds it, through the replay's error too.
        assert!(!damaged.to_string().contains("tandem"), "{damaged}");
        let e = anyhow::Error::new(tandem_replay::ReplayError::Recording(damaged))
            .context("replaying cut.mcap");
        let m = message(&e);
        assert!(m.starts_with("replaying cut.mcap: cut.mcap: damaged at byte offset 100"));
        assert!(
            m.ends_with("; rebuild a valid file with: tandem recover cut.mcap FIXED.mcap"),
            "{m}"
        );
        assert!(!message(&anyhow::anyhow!("root")).contains("recover"));
    }

    #[test]
    fn an_export_of_a_damaged_file_ends_with_the_recover_command() {
        let damaged = cut_recording();
        let e = anyhow::Error::new(tandem_export::ExportError::Damaged {
            path: "cut.mcap".into(),
            out: "cut.csv".into(),
            rows: 3,
            damage: Box::new(tandem_export::Damage::Recording(damaged)),
        });
        let m = message(&e);
        assert!(m.starts_with("cut.mcap: damaged after 3 rows"), "{m}");
        assert!(
            m.ends_with("; rebuild a valid file with: tandem recover cut.mcap FIXED.mcap"),
            "{m}"
        );
    }

    #[test]
    fn session_ends_map_to_codes() {
        let code = |r: EndReason| for_session_end(&r);
        assert_eq!(code(EndReason::Goal), OK);
        assert_eq!(code(EndReason::Duration), OK);
        assert_eq!(code(EndReason::ParticipantDone), OK);
        assert_eq!(code(EndReason::ParticipantGaveUp), OK);
        assert_eq!(code(EndReason::Interrupted), INTERRUPTED);
        assert_eq!(code(EndReason::DeviceSilent), DEVICE_FAILED);
        assert_eq!(code(EndReason::DeviceInvalid), DEVICE_FAILED);
        assert_eq!(code(EndReason::Other("later".into())), OK);
    }

    /// Exit code 6 of `run` and the study's device failures (a trial run again, excluded from
    /// the report) are the same ends.
    #[test]
    fn a_device_failure_fails_the_command() {
        let other = EndReason::Other("device-gone".into());
        for r in EndReason::KNOWN.into_iter().chain([other]) {
            let failed = for_session_end(&r) == DEVICE_FAILED;
            assert_eq!(failed, r.is_device_failure(), "{r}");
            let trial = tandem_study::TrialEnd::Ended(r.clone());
            assert_eq!(failed, trial.is_device_failure(), "{r}");
        }
        assert!(!tandem_study::TrialEnd::Error("device-silent".into()).is_device_failure());
    }

    #[test]
    fn codes_are_distinct() {
        let mut all = [
            OK,
            ERROR,
            USAGE,
            DIVERGED,
            NO_PATH,
            NOTHING_RECOVERED,
            DEVICE_FAILED,
            UNHEALTHY,
            INTERRUPTED,
        ];
        all.sort_unstable();
        assert!(all.windows(2).all(|w| w[0] != w[1]));
    }
}
