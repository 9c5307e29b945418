//! The one error type of the planner crate.

use tandem_model::{BorderId, PlaceId};
use thiserror::Error;

/// Everything that can go wrong while planning.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum PlannerError {
    /// The topological graph has no path between the start and goal places.
    #[error("no topological path from place '{start_place}' to place '{goal_place}'")]
    NoTopologicalPath {
        /// Name of the start place (or places, joined by `/` when the start lies in a border).
        start_place: String,
        /// Name of the goal place (or places).
        goal_place: String,
    },
    /// A start or goal position lies outside every place.
    #[error("{what} position {position:?} is outside every place")]
    OutsidePlaces {
        /// `start` or `goal`.
        what: &'static str,
        /// The position, metres.
        position: [f64; 3],
    },
    /// A forced border does not exist.
    #[error("unknown border {0}")]
    UnknownBorder(BorderId),
    /// A forced border is not a border of the place the start position is in.
    #[error("border '{border}' is not a border of the current place(s) '{places}'")]
    BorderNotAdjacent {
        /// Label of the border.
        border: String,
        /// Names of the places containing the start position.
        places: String,
    },
    /// A place id does not exist.
    #[error("unknown place {0}")]
    UnknownPlace(PlaceId),
    /// The object named in a request does not exist in the scene.
    #[error("unknown object '{0}'")]
    UnknownObject(String),
    /// A configuration value is out of range.
    #[error("invalid planner configuration: {0}")]
    InvalidConfig(String),
}
