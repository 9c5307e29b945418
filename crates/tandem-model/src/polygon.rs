//! 2D polygons: the profile form of scene files ([`ProfileSpec`]) and the plane geometry the
//! shape builder needs (orientation, convexity, ear-clipping triangulation, a rectangle
//! minus a convex hole as convex pieces).
//!
//! Polygons are `Vec<[f64; 2]>` rings (metres), counter-clockwise once normalised.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Most vertices a generated profile (regular polygon, star, circle) may have.
pub const MAX_PROFILE_VERTICES: u32 = 1024;

/// A 2D polygon profile as written in scene files. Exactly one of the forms is given.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileSpec {
    /// Explicit vertices `[x, y]` (metres), counter-clockwise or clockwise.
    #[serde(default, deserialize_with = "crate::fixed_array::exact_vec_opt")]
    pub points: Option<Vec<[f64; 2]>>,
    /// A regular polygon with this many sides (3 = triangle, 4 = square, 5 = pentagon…).
    pub regular: Option<u32>,
    /// A star with this many branches.
    pub star: Option<u32>,
    /// A circle, approximated by a regular polygon with `segments` sides (default 48).
    pub circle: Option<bool>,
    /// Circumradius of a regular polygon, outer radius of a star, radius of a circle.
    pub radius: Option<f64>,
    /// Inner radius of a star.
    pub inner_radius: Option<f64>,
    /// Number of sides used to approximate a circle.
    pub segments: Option<u32>,
    /// Rotation of the profile about its centre, degrees.
    #[serde(default)]
    pub rotation_deg: f64,
}

/// Why a profile or polygon is not usable.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum PolygonError {
    /// None or several of the profile forms are given.
    #[error("a profile needs exactly one of `points`, `regular`, `star`, `circle = true`")]
    Forms,
    /// A length the profile form needs is absent.
    #[error("{form} needs `{field}`")]
    Missing {
        /// The profile form (`regular polygon`, `star`, `circle`).
        form: &'static str,
        /// The missing key.
        field: &'static str,
    },
    /// A length is zero, negative or not finite.
    #[error("{form}: `{field}` must be a positive number, got {value}")]
    NotPositive {
        /// The profile form.
        form: &'static str,
        /// The key.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// `regular` out of range.
    #[error("a regular polygon needs 3 to {MAX_PROFILE_VERTICES} sides, got {0}")]
    RegularSides(u32),
    /// `star` out of range.
    #[error("a star needs 3 to {max} branches, got {0}", max = MAX_PROFILE_VERTICES / 2)]
    StarBranches(u32),
    /// A star whose inner radius is not smaller than its outer radius.
    #[error("star inner_radius {inner} must be smaller than radius {outer}")]
    StarRadii {
        /// `inner_radius`.
        inner: f64,
        /// `radius`.
        outer: f64,
    },
    /// `segments` of a circle out of range.
    #[error("a circle needs 8 to {MAX_PROFILE_VERTICES} segments, got {0}")]
    CircleSegments(u32),
    /// Fewer than 3 vertices.
    #[error("a polygon needs at least 3 vertices, got {0}")]
    TooFewVertices(usize),
    /// More than [`MAX_PROFILE_VERTICES`] vertices.
    #[error("a polygon may have at most {MAX_PROFILE_VERTICES} vertices, got {0}")]
    TooManyVertices(usize),
    /// A vertex with a NaN or infinite coordinate.
    #[error("polygon has a non-finite vertex")]
    NonFinite,
    /// Zero area.
    #[error("polygon is degenerate (zero area)")]
    ZeroArea,
    /// Ear clipping ran out of its iteration budget.
    #[error("polygon is not simple (self-intersecting)")]
    SelfIntersecting,
    /// Ear clipping found no ear.
    #[error("polygon is not simple (no ear found)")]
    NoEar,
}

/// `v` if it is given, finite and positive.
fn positive(form: &'static str, v: Option<f64>, field: &'static str) -> Result<f64, PolygonError> {
    match v {
        None => Err(PolygonError::Missing { form, field }),
        Some(value) if !value.is_finite() || value <= 0.0 => {
            Err(PolygonError::NotPositive { form, field, value })
        }
        Some(x) => Ok(x),
    }
}

impl ProfileSpec {
    /// The polygon (counter-clockwise) this profile denotes.
    pub fn polygon(&self) -> Result<Vec<[f64; 2]>, PolygonError> {
        let forms = [
            self.points.is_some(),
            self.regular.is_some(),
            self.star.is_some(),
            self.circle == Some(true),
        ]
        .iter()
        .filter(|b| **b)
        .count();
        if forms != 1 {
            return Err(PolygonError::Forms);
        }
        let poly = if let Some(p) = &self.points {
            p.clone()
        } else if let Some(n) = self.regular {
            self.regular_polygon(n)?
        } else if let Some(n) = self.star {
            self.star_polygon(n)?
        } else {
            self.circle_polygon()?
        };
        normalize_polygon(poly)
    }

    /// `n` points on a circle of radius `r`, the first at angle `phase` plus the rotation.
    fn ring(&self, n: u32, r: f64, phase: f64) -> Vec<[f64; 2]> {
        let rot = self.rotation_deg.to_radians();
        (0..n)
            .map(|k| {
                let a = phase + rot + std::f64::consts::TAU * k as f64 / n as f64;
                [r * libm::cos(a), r * libm::sin(a)]
            })
            .collect()
    }

    /// `regular = n`: a vertex on top.
    fn regular_polygon(&self, n: u32) -> Result<Vec<[f64; 2]>, PolygonError> {
        if !(3..=MAX_PROFILE_VERTICES).contains(&n) {
            return Err(PolygonError::RegularSides(n));
        }
        let r = positive("regular polygon", self.radius, "radius")?;
        Ok(self.ring(n, r, std::f64::consts::FRAC_PI_2))
    }

    /// `star = n`: a branch on top, inner vertices half-way between branches.
    fn star_polygon(&self, n: u32) -> Result<Vec<[f64; 2]>, PolygonError> {
        if !(3..=MAX_PROFILE_VERTICES / 2).contains(&n) {
            return Err(PolygonError::StarBranches(n));
        }
        let r = positive("star", self.radius, "radius")?;
        let ri = positive("star", self.inner_radius, "inner_radius")?;
        if ri >= r {
            return Err(PolygonError::StarRadii {
                inner: ri,
                outer: r,
            });
        }
        let outer = self.ring(n, r, std::f64::consts::FRAC_PI_2);
        let inner = self.ring(
            n,
            ri,
            std::f64::consts::FRAC_PI_2 + std::f64::consts::PI / n as f64,
        );
        Ok(outer
            .into_iter()
            .zip(inner)
            .flat_map(|(a, b)| [a, b])
            .collect())
    }

    /// `circle = true`: `segments` sides (default 48), a vertex at angle 0.
    fn circle_polygon(&self) -> Result<Vec<[f64; 2]>, PolygonError> {
        let r = positive("circle", self.radius, "radius")?;
        let n = self.segments.unwrap_or(48);
        if !(8..=MAX_PROFILE_VERTICES).contains(&n) {
            return Err(PolygonError::CircleSegments(n));
        }
        Ok(self.ring(n, r, 0.0))
    }
}

/// Checks a polygon (finite, ≥ 3 vertices, non-zero area, simple enough) and makes it
/// counter-clockwise.
pub fn normalize_polygon(mut poly: Vec<[f64; 2]>) -> Result<Vec<[f64; 2]>, PolygonError> {
    if poly.len() < 3 {
        return Err(PolygonError::TooFewVertices(poly.len()));
    }
    if poly.len() > MAX_PROFILE_VERTICES as usize {
        return Err(PolygonError::TooManyVertices(poly.len()));
    }
    if poly.iter().any(|p| !p[0].is_finite() || !p[1].is_finite()) {
        return Err(PolygonError::NonFinite);
    }
    let a = signed_area(&poly);
    if a.abs() < 1e-12 {
        return Err(PolygonError::ZeroArea);
    }
    if a < 0.0 {
        poly.reverse();
    }
    Ok(poly)
}

/// Signed area (positive for counter-clockwise).
pub fn signed_area(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let a = poly[i];
            let b = poly[(i + 1) % n];
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        * 0.5
}

/// z of `(a - o) × (b - o)`: positive when `o → a → b` turns left.
fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// True for a convex counter-clockwise polygon.
pub fn is_convex(poly: &[[f64; 2]]) -> bool {
    let n = poly.len();
    (0..n).all(|i| cross(poly[i], poly[(i + 1) % n], poly[(i + 2) % n]) >= -1e-12)
}

/// Ear-clipping triangulation of a simple counter-clockwise polygon.
pub fn triangulate(poly: &[[f64; 2]]) -> Result<Vec<[[f64; 2]; 3]>, PolygonError> {
    let mut idx: Vec<usize> = (0..poly.len()).collect();
    let mut out = Vec::new();
    let mut guard = 0;
    while idx.len() > 3 {
        guard += 1;
        if guard > 10 * poly.len() * poly.len() + 10 {
            return Err(PolygonError::SelfIntersecting);
        }
        let n = idx.len();
        let ear = (0..n).find(|&i| {
            let (a, b, c) = (
                poly[idx[(i + n - 1) % n]],
                poly[idx[i]],
                poly[idx[(i + 1) % n]],
            );
            cross(a, b, c) > 1e-15 && !idx.iter().any(|&k| in_ear(poly[k], a, b, c))
        });
        let Some(i) = ear else {
            return Err(PolygonError::NoEar);
        };
        out.push([
            poly[idx[(i + n - 1) % n]],
            poly[idx[i]],
            poly[idx[(i + 1) % n]],
        ]);
        idx.remove(i);
    }
    out.push([poly[idx[0]], poly[idx[1]], poly[idx[2]]]);
    Ok(out)
}

/// True if `p`, not a corner of the ear `a b c`, lies in it or on its edges.
fn in_ear(p: [f64; 2], a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> bool {
    p != a
        && p != b
        && p != c
        && cross(a, b, p) >= 0.0
        && cross(b, c, p) >= 0.0
        && cross(c, a, p) >= 0.0
}

/// Clips a convex polygon by the half-plane `n · p <= d`.
fn clip(poly: &[[f64; 2]], n: [f64; 2], d: f64) -> Vec<[f64; 2]> {
    let side = |p: [f64; 2]| n[0] * p[0] + n[1] * p[1] - d;
    let mut out = Vec::new();
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        let (sa, sb) = (side(a), side(b));
        if sa <= 0.0 {
            out.push(a);
        }
        if (sa < 0.0 && sb > 0.0) || (sa > 0.0 && sb < 0.0) {
            let t = sa / (sa - sb);
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    out
}

/// Convex decomposition of `rect \ hole` for a convex counter-clockwise `hole` inside
/// the rectangle: piece *i* holds the points outside edge *i* but inside every earlier edge.
pub fn rect_minus_convex(rect: [[f64; 2]; 2], hole: &[[f64; 2]]) -> Vec<Vec<[f64; 2]>> {
    let [lo, hi] = rect;
    let mut remaining = vec![
        [lo[0], lo[1]],
        [hi[0], lo[1]],
        [hi[0], hi[1]],
        [lo[0], hi[1]],
    ];
    let mut pieces = Vec::new();
    let n = hole.len();
    for i in 0..n {
        let a = hole[i];
        let b = hole[(i + 1) % n];
        // Outward normal of a CCW edge a->b is (dy, -dx).
        let nrm = [b[1] - a[1], -(b[0] - a[0])];
        let d = nrm[0] * a[0] + nrm[1] * a[1];
        let outside = clip(&remaining, [-nrm[0], -nrm[1]], -d);
        if outside.len() >= 3 && signed_area(&outside).abs() > 1e-12 {
            pieces.push(outside);
        }
        remaining = clip(&remaining, nrm, d);
        if remaining.len() < 3 {
            break;
        }
    }
    pieces
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_are_counter_clockwise_and_errors_carry_values() {
        let square = ProfileSpec {
            points: Some(vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]]),
            ..Default::default()
        };
        let p = square.polygon().expect("square");
        assert!(signed_area(&p) > 0.0 && is_convex(&p));
        let star = ProfileSpec {
            star: Some(5),
            radius: Some(0.4),
            inner_radius: Some(0.5),
            ..Default::default()
        };
        assert_eq!(
            star.polygon(),
            Err(PolygonError::StarRadii {
                inner: 0.5,
                outer: 0.4
            })
        );
        let circle = ProfileSpec {
            circle: Some(true),
            ..Default::default()
        };
        let e = circle.polygon().expect_err("no radius");
        assert_eq!(e.to_string(), "circle needs `radius`");
        assert_eq!(ProfileSpec::default().polygon(), Err(PolygonError::Forms));
    }
}
