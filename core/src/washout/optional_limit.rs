//! Serde for an optional limit written in a configuration file: a number, or `"none"` for no
//! limit.
//!
//! `Option<f64>` alone cannot say "none" in TOML (it has no null), and a missing key means
//! "the preset's value" (the configuration layers a file over its preset). So the tilt-rate
//! limit of the default preset could not be switched off from a file, and a full parameter
//! set written by `motiond tune` from `table-v` (no limit) would have read back with the
//! default preset's 3°/s. Serde has no derive for this; the visitor below is the whole of it.

use std::fmt;

use serde::de::{self, Visitor};
use serde::{Deserializer, Serializer};

/// The word that means "no limit".
pub const NONE: &str = "none";

/// Writes `Some(v)` as the number `v` and `None` as `"none"`.
pub fn serialize<S: Serializer>(value: &Option<f64>, serializer: S) -> Result<S::Ok, S::Error> {
    match value {
        Some(v) => serializer.serialize_f64(*v),
        None => serializer.serialize_str(NONE),
    }
}

/// Reads a number (integer or float), a numeric string (an environment variable), or
/// `"none"` (any case).
pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Option<f64>, D::Error> {
    deserializer.deserialize_any(LimitVisitor)
}

struct LimitVisitor;

impl<'de> Visitor<'de> for LimitVisitor {
    type Value = Option<f64>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "a number or \"{NONE}\"")
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        Ok(Some(v))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        Ok(Some(v as f64))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        Ok(Some(v as f64))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        let word = v.trim();
        if word.eq_ignore_ascii_case(NONE) {
            return Ok(None);
        }
        word.parse::<f64>()
            .map(Some)
            .map_err(|_| E::invalid_value(de::Unexpected::Str(v), &self))
    }

    fn visit_none<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }

    fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
        Ok(None)
    }

    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_any(LimitVisitor)
    }
}

#[cfg(test)]
mod tests {
    use serde::{Deserialize, Serialize};

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Holder {
        #[serde(default, with = "super")]
        limit: Option<f64>,
    }

    fn read(text: &str) -> Result<Holder, toml::de::Error> {
        toml::from_str(text)
    }

    #[test]
    fn numbers_and_none_read_back() -> Result<(), Box<dyn std::error::Error>> {
        assert_eq!(read("limit = 0.05")?.limit, Some(0.05));
        assert_eq!(read("limit = 2")?.limit, Some(2.0));
        assert_eq!(read("limit = \"none\"")?.limit, None);
        assert_eq!(read("limit = \"NONE\"")?.limit, None);
        assert_eq!(read("limit = \"0.25\"")?.limit, Some(0.25));
        assert_eq!(read("")?.limit, None);
        Ok(())
    }

    #[test]
    fn anything_else_is_refused_with_what_was_expected() {
        let err = match read("limit = \"off\"") {
            Ok(h) => panic!("`off` was read as {h:?}"),
            Err(e) => e.to_string(),
        };
        assert!(err.contains("a number or \"none\""), "{err}");
        assert!(read("limit = true").is_err());
    }

    #[test]
    fn both_states_round_trip() -> Result<(), Box<dyn std::error::Error>> {
        for limit in [Some(0.052_359_877_559_829_89), None] {
            let text = toml::to_string(&Holder { limit })?;
            assert_eq!(read(&text)?.limit, limit, "{text}");
        }
        assert_eq!(
            toml::to_string(&Holder { limit: None })?.trim(),
            "limit = \"none\""
        );
        Ok(())
    }
}
