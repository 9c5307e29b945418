//! Fixed-length number arrays in scene files, read strictly.
//!
//! serde reads `[f64; 3]` by taking three elements and stopping: the TOML deserializer does
//! not check that the array ended, so `position = [1, 2, 3, 99]` (or a million extra
//! elements) was silently accepted as `[1, 2, 3]`. The scene specs read their coordinate
//! arrays through these functions (`#[serde(deserialize_with = "...")]`), which refuse any
//! length but the declared one with serde's "invalid length" error, located by the parser
//! at the array.

use serde::de::{Error, IgnoredAny, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer};
use std::fmt;

/// `[f64; N]` with exactly `N` elements.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Exact<const N: usize>([f64; N]);

impl<'de, const N: usize> Deserialize<'de> for Exact<N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_seq(ExactVisitor::<N>).map(Exact)
    }
}

struct ExactVisitor<const N: usize>;

impl<'de, const N: usize> Visitor<'de> for ExactVisitor<N> {
    type Value = [f64; N];

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "an array of exactly {N} numbers")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut out = [0.0; N];
        for (i, slot) in out.iter_mut().enumerate() {
            *slot = seq
                .next_element()?
                .ok_or_else(|| Error::invalid_length(i, &self))?;
        }
        let mut len = N;
        // Count the extra elements only up to a bound: the message needs no exact figure.
        while len < N + 1000 && seq.next_element::<IgnoredAny>()?.is_some() {
            len += 1;
        }
        if len > N {
            return Err(Error::invalid_length(len, &self));
        }
        Ok(out)
    }
}

/// Reads `[f64; N]`, refusing arrays of any other length.
pub fn exact<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
    Exact::<N>::deserialize(d).map(|e| e.0)
}

/// Reads `Vec<[f64; N]>`, refusing inner arrays of any other length.
pub fn exact_vec<'de, D: Deserializer<'de>, const N: usize>(
    d: D,
) -> Result<Vec<[f64; N]>, D::Error> {
    Vec::<Exact<N>>::deserialize(d).map(|v| v.into_iter().map(|e| e.0).collect())
}

/// Reads `Option<Vec<[f64; N]>>` (the field must also carry `#[serde(default)]`).
pub fn exact_vec_opt<'de, D: Deserializer<'de>, const N: usize>(
    d: D,
) -> Result<Option<Vec<[f64; N]>>, D::Error> {
    exact_vec(d).map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    struct P {
        #[serde(deserialize_with = "exact")]
        p: [f64; 3],
        #[serde(default, deserialize_with = "exact_vec_opt")]
        v: Option<Vec<[f64; 2]>>,
    }

    #[test]
    fn exact_lengths_are_read() {
        let p: P = toml::from_str("p = [1, 2.5, 3]\nv = [[1, 2], [3, 4]]").expect("reads");
        assert_eq!(p.p, [1.0, 2.5, 3.0]);
        assert_eq!(p.v, Some(vec![[1.0, 2.0], [3.0, 4.0]]));
        let p: P = toml::from_str("p = [0, 0, 0]").expect("reads");
        assert_eq!(p.v, None);
    }

    #[test]
    fn other_lengths_are_refused() {
        for text in [
            "p = [1, 2, 3, 99]",
            "p = [1, 2]",
            "p = []",
            "p = [1, 2, 3]\nv = [[1, 2, 3]]",
            "p = [1, 2, 3]\nv = [[1]]",
        ] {
            let e = toml::from_str::<P>(text).expect_err("refused").to_string();
            assert!(e.contains("invalid length"), "{text}: {e}");
            assert!(e.contains("exactly"), "{text}: {e}");
        }
    }
}
