//! Typed RON configuration files: reading their text, parsing it with the place of
//! every error, and the value checks that `validate` methods share. The one error type
//! of every configuration file (scenario, stack, robot) is [`ConfigError`].
//!
//! This module sits at the bottom of the crate: every algorithm's config may use its
//! checks, and it imports nothing of the crate but the text reader.

use std::path::Path;

/// Checks that every named value is finite and > 0; the error names the first that
/// is not.
pub fn require_positive(fields: &[(&str, f64)]) -> Result<(), String> {
    match fields.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
        Some((name, v)) => Err(format!("{name} must be finite and > 0 (got {v})")),
        None => Ok(()),
    }
}

/// Checks that every named value is finite and >= 0; the error names the first that
/// is not.
pub fn require_non_negative(fields: &[(&str, f64)]) -> Result<(), String> {
    match fields.iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
        Some((name, v)) => Err(format!("{name} must be finite and >= 0 (got {v})")),
        None => Ok(()),
    }
}

/// A configuration file (scenario, stack, robot) that failed to load, with the file and
/// the place: line and column, or the field path.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{file}: {err}")]
    Io {
        /// The file.
        file: String,
        /// What failed.
        err: std::io::Error,
    },
    /// RON syntax, an unknown or missing field, a wrong type.
    #[error("{file}:{line}:{col}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// Line (from 1).
        line: usize,
        /// Column (from 1).
        col: usize,
        /// What was wrong.
        message: String,
    },
    /// A value out of range.
    #[error("{file}: {field}: {message}")]
    Invalid {
        /// The file.
        file: String,
        /// The field path.
        field: String,
        /// What was wrong.
        message: String,
    },
}

/// Reads a config file's text; the error names the file.
pub fn read_config_text(path: &Path) -> Result<String, ConfigError> {
    super::text_file::read_to_string(path).map_err(|source| ConfigError::Io {
        file: path.display().to_string(),
        err: source,
    })
}

/// Parses RON text; the error names `file`, the line and the column.
pub fn parse_ron<T: serde::de::DeserializeOwned>(text: &str, file: &str) -> Result<T, ConfigError> {
    ron::from_str(text).map_err(|e| ConfigError::Parse {
        file: file.to_string(),
        line: e.span.start.line,
        col: e.span.start.col,
        message: e.code.to_string(),
    })
}
