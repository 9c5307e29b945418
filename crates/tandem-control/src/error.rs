//! The one error type of the control-sharing layer.

use tandem_model::BorderId;
use thiserror::Error;

/// Everything that can go wrong in `tandem-control`.
///
/// Configuration errors are reported once, at construction. Per-tick errors
/// ([`ControlError::NonFinite`], [`ControlError::TimeWentBackwards`]) carry no heap data, so
/// reporting them does not allocate inside the haptic loop.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum ControlError {
    /// A configuration value is out of its allowed range.
    #[error("{config}.{field} {reason}")]
    InvalidConfig {
        /// Which configuration, as its table is named in configuration files (`authority`,
        /// `intent`, `trajectory`).
        config: &'static str,
        /// The offending field.
        field: &'static str,
        /// What is wrong with it, including the value found.
        reason: String,
    },
    /// An input value (time, position, velocity…) is NaN or infinite.
    #[error("non-finite {what} given")]
    NonFinite {
        /// What was not finite.
        what: &'static str,
    },
    /// A sample's session time is earlier than the previous one.
    #[error("session time went backwards: t = {t} s after {last} s")]
    TimeWentBackwards {
        /// The time given.
        t: f64,
        /// The latest time seen before.
        last: f64,
    },
    /// More candidate borders than the predictor stores inline.
    #[error("too many candidate borders: {count} given, at most {max} supported")]
    TooManyCandidates {
        /// How many were given.
        count: usize,
        /// The inline capacity ([`crate::intent_predictor::MAX_CANDIDATES`]).
        max: usize,
    },
    /// The same border appears twice among the candidates.
    #[error("candidate {0} is given twice")]
    DuplicateCandidate(BorderId),
    /// A candidate's centre or region is not finite, or its region has `min > max`.
    #[error("candidate {0} has a non-finite centre or an invalid region")]
    InvalidCandidate(BorderId),
    /// The planned border is not one of the candidates of the current place.
    #[error("planned border {0} is not among the candidate borders")]
    PlannedNotACandidate(BorderId),
}

/// Shorthand for results of this crate.
pub type Result<T, E = ControlError> = std::result::Result<T, E>;

/// Checks `ok`, else builds an [`ControlError::InvalidConfig`].
pub(crate) fn check(
    ok: bool,
    config: &'static str,
    field: &'static str,
    reason: impl FnOnce() -> String,
) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(ControlError::InvalidConfig {
            config,
            field,
            reason: reason(),
        })
    }
}
