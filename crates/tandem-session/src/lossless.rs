//! Lossless JSON for floats: a finite value is a JSON number, a non-finite one the string
//! `"NaN"`, `"Infinity"` or `"-Infinity"`. Inputs are recorded exactly as received — a NaN
//! pose included — so that a replay feeds the stack the very same bits and gets the very same
//! rejection.

use schemars::{JsonSchema, Schema, SchemaGenerator, json_schema};
use serde::de::{self, Deserializer, Visitor};
use serde::ser::{SerializeSeq, Serializer};
use std::borrow::Cow;
use std::fmt;

/// Schema stand-in for a lossless float: a number or one of the three non-finite strings.
pub struct JsonF64;

impl JsonSchema for JsonF64 {
    fn schema_name() -> Cow<'static, str> {
        "LosslessF64".into()
    }

    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "oneOf": [
                { "type": "number" },
                { "type": "string", "enum": ["NaN", "Infinity", "-Infinity"] }
            ]
        })
    }
}

fn ser_one<S: Serializer>(v: f64, s: S) -> Result<S::Ok, S::Error> {
    if v.is_finite() {
        s.serialize_f64(v)
    } else if v.is_nan() {
        s.serialize_str("NaN")
    } else if v > 0.0 {
        s.serialize_str("Infinity")
    } else {
        s.serialize_str("-Infinity")
    }
}

struct One;

impl Visitor<'_> for One {
    type Value = f64;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a number or \"NaN\", \"Infinity\", \"-Infinity\"")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<f64, E> {
        Ok(v)
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<f64, E> {
        match v {
            "NaN" => Ok(f64::NAN),
            "Infinity" => Ok(f64::INFINITY),
            "-Infinity" => Ok(f64::NEG_INFINITY),
            other => Err(E::custom(format!("'{other}' is not a lossless float"))),
        }
    }
}

/// `#[serde(with = "lossless::scalar")]` for `f64`.
pub mod scalar {
    use super::*;
    /// Serialises.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        ser_one(*v, s)
    }
    /// Deserialises.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        d.deserialize_any(One)
    }
}

struct Wrap(f64);

impl serde::Serialize for Wrap {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        ser_one(self.0, s)
    }
}

impl<'de> serde::Deserialize<'de> for Wrap {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(One).map(Wrap)
    }
}

fn ser_slice<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
    let mut seq = s.serialize_seq(Some(v.len()))?;
    for x in v {
        seq.serialize_element(&Wrap(*x))?;
    }
    seq.end()
}

fn de_array<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
    let v: Vec<Wrap> = serde::Deserialize::deserialize(d)?;
    if v.len() != N {
        return Err(de::Error::custom(format!(
            "expected {N} numbers, got {}",
            v.len()
        )));
    }
    let mut out = [0.0; N];
    for (o, w) in out.iter_mut().zip(v) {
        *o = w.0;
    }
    Ok(out)
}

/// `#[serde(with = "lossless::array3")]` for `[f64; 3]`.
pub mod array3 {
    use super::*;
    /// Serialises.
    pub fn serialize<S: Serializer>(v: &[f64; 3], s: S) -> Result<S::Ok, S::Error> {
        ser_slice(v, s)
    }
    /// Deserialises.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
        de_array::<D, 3>(d)
    }
}

/// `#[serde(with = "lossless::array4")]` for `[f64; 4]`.
pub mod array4 {
    use super::*;
    /// Serialises.
    pub fn serialize<S: Serializer>(v: &[f64; 4], s: S) -> Result<S::Ok, S::Error> {
        ser_slice(v, s)
    }
    /// Deserialises.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 4], D::Error> {
        de_array::<D, 4>(d)
    }
}

/// `#[serde(with = "lossless::opt_array3")]` for `Option<[f64; 3]>`.
pub mod opt_array3 {
    use super::*;
    /// Serialises.
    pub fn serialize<S: Serializer>(v: &Option<[f64; 3]>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(a) => ser_slice(a, s),
            None => s.serialize_none(),
        }
    }
    /// Deserialises.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 3]>, D::Error> {
        let v: Option<Vec<Wrap>> = serde::Deserialize::deserialize(d)?;
        match v {
            None => Ok(None),
            Some(v) if v.len() == 3 => Ok(Some([v[0].0, v[1].0, v[2].0])),
            Some(v) => Err(de::Error::custom(format!(
                "expected 3 numbers, got {}",
                v.len()
            ))),
        }
    }
}

/// `#[serde(with = "lossless::opt_array6")]` for `Option<[f64; 6]>`.
pub mod opt_array6 {
    use super::*;
    /// Serialises.
    pub fn serialize<S: Serializer>(v: &Option<[f64; 6]>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(a) => ser_slice(a, s),
            None => s.serialize_none(),
        }
    }
    /// Deserialises.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 6]>, D::Error> {
        let v: Option<Vec<Wrap>> = serde::Deserialize::deserialize(d)?;
        match v {
            None => Ok(None),
            Some(v) if v.len() == 6 => {
                let mut a = [0.0; 6];
                for (o, w) in a.iter_mut().zip(v) {
                    *o = w.0;
                }
                Ok(Some(a))
            }
            Some(v) => Err(de::Error::custom(format!(
                "expected 6 numbers, got {}",
                v.len()
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::io::{PoseMsg, TickInput};

    #[test]
    fn non_finite_inputs_round_trip_bit_for_bit() {
        let input = TickInput {
            tick: 3,
            time: f64::INFINITY,
            pose: PoseMsg {
                position: [f64::NAN, -0.0, 1.5e-300],
                orientation: [0.0, f64::NEG_INFINITY, 0.0, 1.0],
            },
            velocity: Some([1.0, f64::NAN, 0.0, 0.0, 0.0, 0.1]),
            user_force: None,
            buttons: 2,
        };
        let json = serde_json::to_string(&input).expect("serialises");
        assert!(
            json.contains("\"NaN\"") && json.contains("\"-Infinity\""),
            "{json}"
        );
        let back: TickInput = serde_json::from_str(&json).expect("parses");
        assert_eq!(back.time, f64::INFINITY);
        assert!(back.pose.position[0].is_nan());
        assert_eq!(back.pose.position[1].to_bits(), (-0.0f64).to_bits());
        assert_eq!(back.pose.position[2], 1.5e-300);
        assert_eq!(back.pose.orientation[1], f64::NEG_INFINITY);
        assert!(back.velocity.expect("some")[1].is_nan());
        assert_eq!(serde_json::to_string(&back).expect("again"), json);
    }
}
