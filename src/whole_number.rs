//! Whole numbers as JSON clients write them: `5` or `5.0`. JSON has one number type, and JSON
//! Schema's `integer` is any number with no fraction, so a client that computes a count in
//! floating point (Python's `json.dumps(5.0)`) sends a valid document. Fields counted in whole
//! units take these with `#[serde(deserialize_with = "crate::whole_number::u32")]`; a fraction, a
//! negative or an out-of-range number is refused with the field named, as before.

use serde::Deserializer;
use serde::de::{Error, Unexpected, Visitor};
use std::fmt;

struct Whole(u64);

impl Visitor<'_> for Whole {
    type Value = u64;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "a whole number from 0 to {}", self.0)
    }
    fn visit_u64<E: Error>(self, v: u64) -> Result<u64, E> {
        if v <= self.0 { Ok(v) } else { Err(E::invalid_value(Unexpected::Unsigned(v), &self)) }
    }
    fn visit_i64<E: Error>(self, v: i64) -> Result<u64, E> {
        u64::try_from(v).map_err(|_| E::invalid_value(Unexpected::Signed(v), &self)).and_then(|v| self.visit_u64(v))
    }
    fn visit_f64<E: Error>(self, v: f64) -> Result<u64, E> {
        // 2^64 is the first float past u64::MAX; below it every whole float converts exactly.
        if v.fract() == 0.0 && (0.0..18_446_744_073_709_551_616.0).contains(&v) {
            self.visit_u64(v as u64)
        } else {
            Err(E::invalid_value(Unexpected::Float(v), &self))
        }
    }
}

pub fn u32<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    d.deserialize_any(Whole(u64::from(u32::MAX))).map(|v| v as u32)
}

/// Up to 2^63 − 1: the document declares these fields `int64`, so a larger number is a
/// schema-violating request (and would not fit SQLite's INTEGER either).
pub fn u64<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
    d.deserialize_any(Whole(i64::MAX as u64))
}

pub fn option_u32<'de, D: Deserializer<'de>>(d: D) -> Result<Option<u32>, D::Error> {
    struct Maybe;
    impl<'de> Visitor<'de> for Maybe {
        type Value = Option<u32>;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            write!(f, "null or a whole number from 0 to {}", u32::MAX)
        }
        fn visit_none<E: Error>(self) -> Result<Self::Value, E> {
            Ok(None)
        }
        fn visit_unit<E: Error>(self) -> Result<Self::Value, E> {
            Ok(None)
        }
        fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
            u32(d).map(Some)
        }
    }
    d.deserialize_option(Maybe)
}

#[cfg(test)]
mod tests {
    #[derive(serde::Deserialize, Debug)]
    struct Counts {
        #[serde(deserialize_with = "super::u32")]
        n: u32,
        #[serde(default, deserialize_with = "super::option_u32")]
        cap: Option<u32>,
        #[serde(default, deserialize_with = "super::u64")]
        seed: u64,
    }

    fn parse(s: &str) -> Result<Counts, String> {
        serde_json::from_str(s).map_err(|e| e.to_string())
    }

    #[test]
    fn whole_floats_are_counts_and_fractions_are_not() {
        let c = parse(r#"{"n": 1025.0, "cap": 7.0, "seed": 9223372036854775807}"#).unwrap();
        assert_eq!((c.n, c.cap, c.seed), (1025, Some(7), i64::MAX as u64));
        let c = parse(r#"{"n": 3, "cap": null}"#).unwrap();
        assert_eq!((c.n, c.cap, c.seed), (3, None, 0));
        for bad in [
            r#"{"n": 2.5}"#,
            r#"{"n": -1}"#,
            r#"{"n": -1.0}"#,
            r#"{"n": 4294967296}"#,
            r#"{"n": 1e300}"#,
            r#"{"n": "3"}"#,
            r#"{"n": 1, "cap": 0.5}"#,
            r#"{"n": 1, "seed": 9223372036854775808}"#,
            r#"{"n": 1, "seed": 18446744073709551615}"#,
        ] {
            let e = parse(bad).unwrap_err();
            assert!(e.contains("whole number"), "{bad}: {e}");
        }
    }
}
