//! Error types of the simulator.

use thiserror::Error;

/// A scenario that cannot be read or is not physically meaningful. Every variant names the field.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ScenarioError {
    /// The TOML text does not match the schema (missing field, unknown key, wrong type).
    #[error("scenario field `{field}`{}: {message}", line.map(|l| format!(" (line {l})")).unwrap_or_default())]
    Parse { field: String, line: Option<usize>, message: String },
    /// A value is out of its valid range.
    #[error("scenario field `{field}`: {message}")]
    Invalid { field: String, message: String },
    /// The file could not be read.
    #[error("cannot read scenario `{path}`: {message}")]
    Io { path: String, message: String },
}

impl ScenarioError {
    pub(crate) fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        ScenarioError::Invalid { field: field.into(), message: message.into() }
    }

    /// The dotted path of the offending field (empty when the file itself is unreadable).
    pub fn field(&self) -> &str {
        match self {
            ScenarioError::Parse { field, .. } | ScenarioError::Invalid { field, .. } => field,
            ScenarioError::Io { .. } => "",
        }
    }
}
