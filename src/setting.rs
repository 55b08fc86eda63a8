//! One way to say that a setting is wrong (`SettingError`), and the deserializers that carry each
//! numeric key's range, so a value out of range is refused while the file is parsed and the typed
//! settings never hold one. Pure: no files, no environment.

use serde::de::{DeserializeOwned, Error as _, IntoDeserializer};
use serde::{Deserialize, Deserializer};
use std::fmt::Display;
use std::time::Duration;

/// A setting that cannot be used: the key, the value as written, and what was expected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key} = {value}: {expected}")]
pub struct SettingError {
    pub key: String,
    pub value: String,
    pub expected: String,
}

impl SettingError {
    pub fn new(key: impl Into<String>, value: impl Display, expected: impl Into<String>) -> Self {
        SettingError {
            key: key.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }

    /// A rule that involves `key` (and other keys, which `expected` names): `holds`, or the error.
    pub fn require(
        holds: bool,
        key: &str,
        value: impl Display,
        expected: impl Into<String>,
    ) -> Result<(), SettingError> {
        if holds {
            Ok(())
        } else {
            Err(SettingError::new(key, value, expected))
        }
    }

    /// `value` of `key` in `low..=high`, in the same words as the deserializers below.
    pub fn check_range<T: PartialOrd + Display>(
        key: &str,
        value: T,
        low: T,
        high: T,
    ) -> Result<(), SettingError> {
        let expected = expected_range("", &low, &high, "");
        SettingError::require(low <= value && value <= high, key, &value, expected)
    }

    /// A finite `value` of `key` in `low..=high` (an infinite `high`: at least `low`).
    pub fn check_finite(key: &str, value: f64, low: f64, high: f64) -> Result<(), SettingError> {
        float_in::<serde::de::value::Error>(value, low, high, "")
            .map(drop)
            .map_err(|e| SettingError::new(key, value, e.to_string()))
    }

    /// A TOML or range error of `text`, named by the key it points at (`[table]` header plus the
    /// key left of `=`) with the line number; an error without a place keeps only its message.
    pub fn from_toml(text: &str, error: &toml::de::Error) -> SettingError {
        let message = error.message().trim().to_string();
        let Some(span) = error.span() else {
            return SettingError::new("config", "", message);
        };
        // A span always falls on a character boundary of the text it came from; anything else
        // (a span of another text) names the whole text rather than panicking.
        let before = text.get(..span.start).unwrap_or(text);
        let line_number = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let line = text[line_start..].lines().next().unwrap_or("");
        let table = before[..line_start]
            .lines()
            .rev()
            .map(str::trim)
            .find(|l| l.starts_with('['))
            .map(|header| header.trim_matches(['[', ']']).trim().to_string());
        let (key, value) = match line.split_once('=') {
            Some((key, value)) => (key.trim(), value.split(" #").next().unwrap_or("").trim()),
            None => (line.trim().trim_matches(['[', ']']), ""),
        };
        let key = match table {
            Some(table) if line.contains('=') => format!("{table}.{key}"),
            _ => key.to_string(),
        };
        SettingError::new(key, value, format!("{message} (line {line_number})"))
    }
}

/// What every range error says: "expected [WHAT ]from LOW to HIGH[ UNIT]", or "expected a finite
/// number of at least LOW" when there is no upper bound.
fn expected_range(what: &str, low: impl Display, high: impl Display, unit: &str) -> String {
    let what = if what.is_empty() {
        String::new()
    } else {
        format!("{what} ")
    };
    match high.to_string().as_str() {
        "inf" => format!("expected {what}a finite number of at least {low}{unit}"),
        high => format!("expected {what}from {low} to {high}{unit}"),
    }
}

/// A word of a serde enum (`"sim"`, `"paper"`), for `FromStr` and command-line flags: the one
/// spelling of each word is the enum's.
pub fn parse_word<T: DeserializeOwned>(word: &str) -> Result<T, String> {
    T::deserialize(word.into_deserializer()).map_err(|e: serde::de::value::Error| e.to_string())
}

/// An integer in `LO..=HI`, as the `T` the key is held in.
pub fn int<'de, D, T, const LO: u64, const HI: u64>(d: D) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    T: TryFrom<u64>,
{
    let value = u64::deserialize(d)?;
    let error = || D::Error::custom(expected_range("", LO, HI, ""));
    if (LO..=HI).contains(&value) {
        T::try_from(value).map_err(|_| error())
    } else {
        Err(error())
    }
}

fn duration<'de, D: Deserializer<'de>>(
    d: D,
    (low, high, unit): (u64, u64, &str),
    from: fn(u64) -> Duration,
) -> Result<Duration, D::Error> {
    let value = u64::deserialize(d)?;
    if (low..=high).contains(&value) {
        Ok(from(value))
    } else {
        Err(D::Error::custom(expected_range("", low, high, unit)))
    }
}

/// Milliseconds in `LO..=HI`, as a duration.
pub fn millis<'de, D: Deserializer<'de>, const LO: u64, const HI: u64>(
    d: D,
) -> Result<Duration, D::Error> {
    duration(d, (LO, HI, " ms"), Duration::from_millis)
}

/// Microseconds in `LO..=HI`, as a duration.
pub fn micros<'de, D: Deserializer<'de>, const LO: u64, const HI: u64>(
    d: D,
) -> Result<Duration, D::Error> {
    duration(d, (LO, HI, " us"), Duration::from_micros)
}

/// A finite number in `low..=high`; `what` says what it measures.
pub fn float_in<E: serde::de::Error>(
    value: f64,
    low: f64,
    high: f64,
    what: &str,
) -> Result<f64, E> {
    if value.is_finite() && (low..=high).contains(&value) {
        Ok(value)
    } else {
        Err(E::custom(expected_range(what, low, high, "")))
    }
}

/// Defines a deserializer of `f64` for one key's range: `float_range!(name, low, high, "what")`.
#[macro_export]
macro_rules! float_range {
    ($(#[$doc:meta])* $name:ident, $low:expr, $high:expr, $what:literal) => {
        $(#[$doc])*
        pub fn $name<'de, D: ::serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
            let value = <f64 as ::serde::Deserialize>::deserialize(d)?;
            $crate::setting::float_in(value, $low, $high, $what)
        }
    };
}

/// A value of a type that parses itself (`FromStr`), whose error says what was expected.
pub fn parsed<'de, D, T>(d: D) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    T: std::str::FromStr,
    T::Err: Display,
{
    String::deserialize(d)?.parse().map_err(D::Error::custom)
}

/// A path where the empty string means "not set".
pub fn optional_path<'de, D: Deserializer<'de>>(
    d: D,
) -> Result<Option<std::path::PathBuf>, D::Error> {
    let path = std::path::PathBuf::deserialize(d)?;
    Ok((!path.as_os_str().is_empty()).then_some(path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Section {
        #[serde(deserialize_with = "millis::<_, 1, 100>")]
        period_ms: Duration,
    }

    #[derive(Deserialize, Debug)]
    #[allow(dead_code)]
    struct File {
        streamer: Section,
    }

    #[test]
    fn range_errors_name_key_value_and_line() {
        let text = "# comment\n[streamer]\nperiod_ms = 0 # too short\n";
        let error = toml::from_str::<File>(text).unwrap_err();
        assert_eq!(
            SettingError::from_toml(text, &error).to_string(),
            "streamer.period_ms = 0: expected from 1 to 100 ms (line 3)"
        );
        let text = "[streamer]\nperiod_ms = 5\nperiod = 3\n";
        let error = toml::from_str::<File>(text).unwrap_err();
        let error = SettingError::from_toml(text, &error);
        assert_eq!(
            (error.key.as_str(), error.value.as_str()),
            ("streamer.period", "3")
        );
    }

    #[test]
    fn checked_ranges_speak_as_parsed_ones() {
        assert!(SettingError::check_range("a", 3, 1, 3).is_ok());
        let error = SettingError::check_range("a", 4, 1, 3).unwrap_err();
        assert_eq!(error.to_string(), "a = 4: expected from 1 to 3");
        for bad in [f64::NAN, f64::INFINITY, -0.5] {
            assert!(SettingError::check_finite("t", bad, 0.0, f64::INFINITY).is_err());
        }
        assert!(SettingError::check_finite("t", 1e300, 0.0, f64::INFINITY).is_ok());
        assert_eq!(
            SettingError::check_finite("t", -1.0, 0.0, f64::INFINITY)
                .unwrap_err()
                .expected,
            "expected a finite number of at least 0"
        );
    }
}
