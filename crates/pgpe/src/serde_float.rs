//! Lossless serde for `f64` fields that may be NaN or infinite (`#[serde(with = …)]`).
//!
//! JSON has no NaN or infinity (serde_json writes them as `null`, which does not read
//! back as an `f64`); these helpers write a finite value as a number and a non-finite
//! one as the string `"NaN"`, `"inf"` or `"-inf"` (Rust's spelling, as in the CSV files),
//! and read both forms. With serde_json's `float_roundtrip` a finite value reads back
//! bit for bit.

use std::fmt;

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::ser::{SerializeSeq, Serializer};

fn put<S: Serializer>(x: f64, s: S) -> Result<S::Ok, S::Error> {
    if x.is_finite() {
        s.serialize_f64(x)
    } else if x.is_nan() {
        s.serialize_str("NaN")
    } else if x > 0.0 {
        s.serialize_str("inf")
    } else {
        s.serialize_str("-inf")
    }
}

/// One `f64`: a number, or `"NaN"`, `"inf"`, `"-inf"`.
struct Float(f64);

impl serde::Serialize for Float {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        put(self.0, s)
    }
}

struct FloatVisitor;

impl Visitor<'_> for FloatVisitor {
    type Value = f64;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number or \"NaN\", \"inf\", \"-inf\"")
    }
    fn visit_f64<E: de::Error>(self, x: f64) -> Result<f64, E> {
        Ok(x)
    }
    fn visit_i64<E: de::Error>(self, x: i64) -> Result<f64, E> {
        Ok(x as f64)
    }
    fn visit_u64<E: de::Error>(self, x: u64) -> Result<f64, E> {
        Ok(x as f64)
    }
    fn visit_str<E: de::Error>(self, s: &str) -> Result<f64, E> {
        match s {
            "NaN" => Ok(f64::NAN),
            "inf" => Ok(f64::INFINITY),
            "-inf" => Ok(f64::NEG_INFINITY),
            _ => Err(E::invalid_value(de::Unexpected::Str(s), &self)),
        }
    }
}

impl<'de> serde::Deserialize<'de> for Float {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(FloatVisitor).map(Float)
    }
}

/// `#[serde(with = "crate::serde_float")]` on an `f64`.
pub(crate) fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
    put(*x, s)
}

/// See [`serialize`].
pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    d.deserialize_any(FloatVisitor)
}

/// `#[serde(with = "crate::serde_float::vec")]` on a `Vec<f64>`.
pub(crate) mod vec {
    use super::*;

    /// Writes a sequence of [`Float`]s.
    pub(crate) fn serialize<S: Serializer>(xs: &[f64], s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(xs.len()))?;
        for &x in xs {
            seq.serialize_element(&Float(x))?;
        }
        seq.end()
    }

    struct VecVisitor;

    impl<'de> Visitor<'de> for VecVisitor {
        type Value = Vec<f64>;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a list of numbers")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<f64>, A::Error> {
            let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(1 << 16));
            while let Some(Float(x)) = seq.next_element()? {
                out.push(x);
            }
            Ok(out)
        }
    }

    /// See [`serialize`].
    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        d.deserialize_seq(VecVisitor)
    }
}

#[cfg(test)]
mod tests {
    use serde::{Deserialize, Serialize};

    #[derive(Debug, Serialize, Deserialize)]
    struct T {
        #[serde(with = "super")]
        x: f64,
        #[serde(with = "super::vec")]
        xs: Vec<f64>,
    }

    #[test]
    fn round_trips_every_value_bit_for_bit() {
        let xs = vec![
            0.1 + 0.2,
            -0.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            -1.0 / 3.0,
            1e300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            2.0,
        ];
        let t = T { x: f64::NAN, xs };
        let text = serde_json::to_string(&t).unwrap();
        assert!(
            text.contains("\"NaN\"") && text.contains("\"-inf\""),
            "{text}"
        );
        let back: T = serde_json::from_str(&text).unwrap();
        assert!(back.x.is_nan());
        let bits = |v: &[f64]| -> Vec<u64> {
            v.iter()
                .map(|x| if x.is_nan() { 0 } else { x.to_bits() })
                .collect()
        };
        assert_eq!(bits(&back.xs), bits(&t.xs));
        assert!(back.xs[7].is_nan());
    }

    #[test]
    fn reads_integers_and_rejects_other_strings() {
        let t: T = serde_json::from_str(r#"{"x": 3, "xs": [-2, 1.5, "inf"]}"#).unwrap();
        assert_eq!((t.x, t.xs), (3.0, vec![-2.0, 1.5, f64::INFINITY]));
        let e = serde_json::from_str::<T>(r#"{"x": "nan", "xs": []}"#).unwrap_err();
        assert!(e.to_string().contains("nan"), "{e}");
        assert!(serde_json::from_str::<T>(r#"{"x": null, "xs": []}"#).is_err());
    }
}
