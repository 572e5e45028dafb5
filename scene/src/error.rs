//! Errors of loading and validating a scene.

use std::path::PathBuf;

/// Why a scene was refused. Every variant says what to change.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SceneError {
    /// The file could not be read.
    #[error("cannot read scene file {path}: {message}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        message: String,
    },
    /// The TOML is malformed, a key is unknown, a value has the wrong type or is missing.
    #[error("scene file {path} is not a valid scene: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message, with line, column and key.
        message: String,
    },
    /// A value parses but is not allowed.
    #[error("scene key `{key}` = {value}: {allowed}; fix: {fix}")]
    Invalid {
        /// The dotted key, e.g. `fluid.viscosity_m2_s`.
        key: String,
        /// The offending value as written.
        value: String,
        /// What is allowed.
        allowed: String,
        /// How to fix it.
        fix: String,
    },
}

impl SceneError {
    /// Shorthand for [`SceneError::Invalid`].
    pub fn invalid(
        key: impl Into<String>,
        value: impl ToString,
        allowed: impl Into<String>,
        fix: impl Into<String>,
    ) -> Self {
        SceneError::Invalid {
            key: key.into(),
            value: shortened(value.to_string(), MAX_QUOTED),
            allowed: allowed.into(),
            fix: fix.into(),
        }
    }
}

/// Longest value quoted in an error, in characters.
const MAX_QUOTED: usize = 120;

/// Longest line of a parser's message kept, in characters: long enough for the list of the
/// keys a table accepts, short of the megabytes of a huge array quoted whole.
pub(crate) const MAX_PARSE_LINE: usize = 1000;

/// `value`, cut to `limit` characters with the count of the rest, so that a long array in a
/// scene gives a readable message.
pub(crate) fn shortened(value: String, limit: usize) -> String {
    let n = value.chars().count();
    if n <= limit {
        return value;
    }
    let head: String = value.chars().take(limit).collect();
    format!("{head}… ({} more characters)", n - limit)
}

/// Refuses a value that is not finite and strictly positive.
pub fn positive(key: &str, value: f64) -> Result<(), SceneError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SceneError::invalid(
            key,
            value,
            "must be a finite number greater than zero",
            format!("set `{key}` to a positive value"),
        ))
    }
}

/// Refuses a value that is not finite.
pub fn finite(key: &str, value: f64) -> Result<(), SceneError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(SceneError::invalid(
            key,
            value,
            "must be a finite number",
            format!("set `{key}` to a finite value"),
        ))
    }
}
