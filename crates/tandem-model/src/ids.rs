//! Typed handles for the entities of the environment model.
//!
//! Every id is a dense index assigned in a stable, sorted order when the model is built
//! (see [`crate::environment`]), so that building the same scene twice gives the same ids.

use serde::{Deserialize, Serialize};
use std::fmt;

macro_rules! typed_id {
    ($(#[$doc:meta])* $name:ident, $prefix:literal) => {
        $(#[$doc])*
        #[derive(
            Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
        )]
        #[serde(transparent)]
        pub struct $name(pub u32);

        impl $name {
            /// The dense index behind this id.
            #[inline]
            pub fn index(self) -> usize {
                self.0 as usize
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, concat!($prefix, "{}"), self.0)
            }
        }
    };
}

typed_id!(
    /// A semantic [`crate::Place`].
    PlaceId,
    "place#"
);
typed_id!(
    /// A topological [`crate::Border`] (overlap of two places).
    BorderId,
    "border#"
);
typed_id!(
    /// An obstacle of the geometric layer (fixed or moving).
    ObstacleId,
    "obstacle#"
);
typed_id!(
    /// A manipulated object of the scene.
    ObjectId,
    "object#"
);
