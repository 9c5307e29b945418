//! The error types of the environment model: [`ModelError`], the one error of reading a scene
//! and building its model (every variant located in the scene file), and the typed errors
//! of the steps it is made from: [`ShapeBuildError`] (a shape spec's geometry) and
//! [`MeshLoadError`] (a mesh file as collision geometry). The errors of the leaf modules
//! live with them: [`MeshError`] in [`crate::mesh`], [`PolygonError`] in [`crate::polygon`].
//! The scene parser turns these into [`ModelError`]s at the line and column of the entry
//! they are about.

use crate::mesh::MeshError;
use crate::polygon::PolygonError;
use std::fmt;
use thiserror::Error;

/// Longest message an error built from a scene carries, in characters: a name or value
/// echoed from the file cannot make it longer (a 1 MB name is cut, with its length).
pub const MAX_MESSAGE_CHARS: usize = 1000;

/// `text` as it may appear in a message to a terminal: control characters (ANSI escapes,
/// carriage returns, NULs) escaped as `\u{1b}`, and cut after `max_chars` characters with
/// the number of characters left out.
pub fn sanitized(text: &str, max_chars: usize) -> String {
    let mut out = String::new();
    for (count, c) in text.chars().enumerate() {
        if count == max_chars {
            let rest = text.chars().count() - count;
            out.push_str(&format!("… ({rest} more characters)"));
            break;
        }
        if c.is_control() && c != '\n' {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// Where in a scene file something is: file name, 1-based line and column.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The scene file as it was named to the parser.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column (in characters).
    pub column: usize,
}

impl Location {
    /// The location of byte `offset` in `text`.
    pub fn from_offset(file: &str, text: &str, offset: usize) -> Self {
        let offset = offset.min(text.len());
        let before = &text[..text.floor_char_boundary(offset)];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
        let column = before[line_start..].chars().count() + 1;
        Location {
            file: file.to_string(),
            line,
            column,
        }
    }

    /// The location of byte `offset`, with the line starts of the text already known (a
    /// scene of thousands of entries locates each in O(log lines), not O(offset)).
    pub fn from_index(file: &str, text: &str, lines: &LineIndex, offset: usize) -> Self {
        let offset = text.floor_char_boundary(offset.min(text.len()));
        let line = lines.starts.partition_point(|&s| s <= offset);
        let start = lines.starts[line - 1];
        Location {
            file: file.to_string(),
            line,
            column: text[start..offset].chars().count() + 1,
        }
    }

    /// A location naming only the file (for whole-file problems).
    pub fn file_only(file: &str) -> Self {
        Location {
            file: file.to_string(),
            line: 1,
            column: 1,
        }
    }
}

/// Byte offsets where each line of a text starts (for [`Location::from_index`]).
#[derive(Clone, Debug)]
pub struct LineIndex {
    starts: Vec<usize>,
}

impl LineIndex {
    /// Indexes `text`.
    pub fn new(text: &str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        LineIndex { starts }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file, self.line, self.column)
    }
}

/// Everything that can go wrong while reading a scene or building its model.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    /// The text is not valid TOML, or does not match the scene format (unknown key, wrong type…).
    #[error("{location}: {message}")]
    Syntax {
        /// Where.
        location: Location,
        /// What the parser said.
        message: String,
    },
    /// A value is well-formed but wrong (degenerate shape, bad bounds, duplicate name…).
    #[error("{location}: {message}")]
    Invalid {
        /// Where.
        location: Location,
        /// What is wrong, with the offending values.
        message: String,
    },
    /// A mesh file referenced by the scene is missing or malformed.
    #[error("{location}: mesh '{mesh}': {message}")]
    Mesh {
        /// The entry that references the mesh.
        location: Location,
        /// The mesh file name as written in the scene.
        mesh: String,
        /// What is wrong with it.
        message: String,
    },
    /// The model could not be built from a valid scene (e.g. a place with no border).
    #[error("{location}: {message}")]
    Model {
        /// The scene entry the problem is about.
        location: Location,
        /// What is wrong.
        message: String,
    },
}

impl ModelError {
    /// The location the error points at.
    pub fn location(&self) -> &Location {
        match self {
            ModelError::Syntax { location, .. }
            | ModelError::Invalid { location, .. }
            | ModelError::Mesh { location, .. }
            | ModelError::Model { location, .. } => location,
        }
    }
}

/// Why a mesh file could not be turned into collision geometry.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum MeshLoadError {
    /// The caller could not give the file's bytes (its message, e.g. the IO error).
    #[error("{0}")]
    Unavailable(String),
    /// The bytes are not a usable mesh: parsing, scaling or checking it failed.
    #[error(transparent)]
    Invalid(#[from] MeshError),
    /// parry refused the triangles (its reason).
    #[error("cannot build the triangle mesh: {0}")]
    TriMesh(String),
}

/// A number as a message shows it: as written for everyday magnitudes (`0.25`, `1000`),
/// in exponent form beyond (`1e308`, `1.5e-7`) instead of Rust's full expansion (`1e308`
/// would print 309 digits).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrNum(pub f64);

impl std::fmt::Display for ErrNum {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if !self.0.is_finite() || a == 0.0 || (1e-4..1e9).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

/// Why the geometry of a [`crate::ShapeSpec`] could not be built. Fields a kind needs
/// are checked by serde when the scene is read; these are the values serde cannot judge.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum ShapeBuildError {
    /// A length is zero, negative, not finite or beyond [`crate::MAX_SHAPE_LENGTH`].
    #[error("{kind}: `{field}` must be a positive number of at most 1e9 m, got {}", ErrNum(*.value))]
    NotPositive {
        /// The shape kind as written in scene files.
        kind: &'static str,
        /// The key.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A box half extent is zero, negative, not finite or beyond the length bound.
    #[error("box half_extents must be positive and at most 1e9 m, got {0:?}")]
    BoxHalfExtents([f64; 3]),
    /// A pierced wall's `size` is zero, negative or not finite.
    #[error("pierced_wall size must be positive and at most 1e9 m, got {0:?}")]
    WallSize([f64; 2]),
    /// A mesh `scale` is zero, negative or not finite.
    #[error("mesh scale must be positive, got {0}")]
    MeshScale(f64),
    /// A convex shape with fewer than 4 points.
    #[error("convex needs at least 4 points, got {0}")]
    TooFewPoints(usize),
    /// A convex shape with a NaN or infinite coordinate.
    #[error("convex has a non-finite point")]
    NonFinitePoint,
    /// Convex points spanning no volume.
    #[error("convex points are flat (zero volume)")]
    Flat,
    /// parry could not hull a convex part.
    #[error("convex hull is degenerate (flat or too few points)")]
    DegenerateHull,
    /// A prism's profile is not usable.
    #[error(transparent)]
    Profile(#[from] PolygonError),
    /// A pierced wall hole's profile is not usable.
    #[error("{hole}: {error}")]
    HoleProfile {
        /// The hole's name, or `hole <n>` (1-based).
        hole: String,
        /// What is wrong with its profile.
        error: PolygonError,
    },
    /// A pierced wall hole that is not convex.
    #[error("{hole}: hole profiles must be convex")]
    HoleNotConvex {
        /// The hole's name, or `hole <n>`.
        hole: String,
    },
    /// A pierced wall hole touching or crossing the wall's edge.
    #[error("{hole}: hole reaches the edge of the wall")]
    HoleAtEdge {
        /// The hole's name, or `hole <n>`.
        hole: String,
    },
    /// Two pierced wall holes whose x ranges overlap.
    #[error("{left} and {right} overlap horizontally; holes must be side by side")]
    HolesOverlap {
        /// The hole further left.
        left: String,
        /// The hole it overlaps.
        right: String,
    },
    /// The built shape has no finite bounds.
    #[error("shape has no extent")]
    NoExtent,
    /// The mesh file could not be loaded or used.
    #[error("mesh '{file}': {error}")]
    Mesh {
        /// The file name as written in the scene.
        file: String,
        /// Why.
        error: MeshLoadError,
    },
}

/// Result alias of this crate.
pub type Result<T, E = ModelError> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_map_to_lines_and_columns() {
        let text = "a = 1\nbb = 2\n  c = é3\n";
        let l = Location::from_offset("s.toml", text, 0);
        assert_eq!((l.line, l.column), (1, 1));
        let l = Location::from_offset("s.toml", text, 6);
        assert_eq!((l.line, l.column), (2, 1));
        let off = text.find('3').expect("has 3");
        let l = Location::from_offset("s.toml", text, off);
        assert_eq!((l.line, l.column), (3, 8));
        assert_eq!(l.to_string(), "s.toml:3:8");
        let index = LineIndex::new(text);
        for o in [0, 6, off, off - 1, text.len(), 10_000] {
            assert_eq!(
                Location::from_index("s.toml", text, &index, o),
                Location::from_offset("s.toml", text, o)
            );
        }
        // Past the end and inside a multibyte char never panic.
        let _ = Location::from_offset("s.toml", text, 10_000);
        let _ = Location::from_offset("s.toml", text, off - 1);
    }
}
