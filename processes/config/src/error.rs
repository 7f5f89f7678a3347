//! The config's error type and the range checks every section uses.
//!
//! An [`ConfigError::Invalid`] names the dotted path of the field (`system.payload.mass`,
//! `obstacles[2].radius`), the offending value as written, and why it is rejected.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read {}: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The TOML does not parse or does not match the schema (unknown key, wrong type, unknown
    /// choice); `line` is 1-based where toml gives a position.
    #[error("{message}{}", line.map(|l| format!(" (config line {l})")).unwrap_or_default())]
    Parse {
        line: Option<usize>,
        message: String,
    },
    /// A field parses but its value is out of range or inconsistent with another field.
    #[error("config field `{field}` = {value}: {reason}")]
    Invalid {
        /// Dotted path of the offending field, e.g. `system.payload.mass`.
        field: String,
        value: String,
        reason: String,
    },
    /// An error of the file at `path`.
    #[error("{}: {source}", path.display())]
    InFile {
        path: PathBuf,
        source: Box<ConfigError>,
    },
}

impl ConfigError {
    /// The offending field of an [`ConfigError::Invalid`] (also inside `InFile`).
    pub fn field(&self) -> Option<&str> {
        match self {
            ConfigError::Invalid { field, .. } => Some(field),
            ConfigError::InFile { source, .. } => source.field(),
            _ => None,
        }
    }

    /// The offending value of an [`ConfigError::Invalid`] (also inside `InFile`).
    pub fn value(&self) -> Option<&str> {
        match self {
            ConfigError::Invalid { value, .. } => Some(value),
            ConfigError::InFile { source, .. } => source.value(),
            _ => None,
        }
    }
}

/// An [`ConfigError::Invalid`].
pub(crate) fn invalid(
    field: impl Into<String>,
    value: impl ToString,
    reason: impl Into<String>,
) -> ConfigError {
    ConfigError::Invalid {
        field: field.into(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

pub(crate) type Check = Result<(), ConfigError>;

pub(crate) fn finite(field: &str, v: f64) -> Check {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, v, "is not a finite number"))
    }
}

pub(crate) fn positive(field: &str, v: f64) -> Check {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, v, "must be positive"))
    }
}

pub(crate) fn non_negative(field: &str, v: f64) -> Check {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(field, v, "must not be negative"))
    }
}

/// Positive and at most `max` (`unit` is printed after the bound).
pub(crate) fn positive_at_most(field: &str, v: f64, max: f64, unit: &str) -> Check {
    positive(field, v)?;
    if v <= max {
        Ok(())
    } else {
        Err(invalid(field, v, format!("must not exceed {max}{unit}")))
    }
}

pub(crate) fn all_finite(field: &str, v: &[f64]) -> Check {
    for (i, x) in v.iter().enumerate() {
        finite(&format!("{field}[{i}]"), *x)?;
    }
    Ok(())
}

pub(crate) fn all_positive(field: &str, v: &[f64]) -> Check {
    for (i, x) in v.iter().enumerate() {
        positive(&format!("{field}[{i}]"), *x)?;
    }
    Ok(())
}

/// A list holds at most `max` entries; the value reported is its length.
pub(crate) fn count_at_most(field: &str, n: usize, max: usize, what: &str) -> Check {
    if n <= max {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("{n} {what}"),
            format!("more than the {max} allowed"),
        ))
    }
}
