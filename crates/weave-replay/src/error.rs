//! Errors of reading, building and writing replays.

use std::path::PathBuf;

/// What can go wrong with a replay.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// A setting or a header field out of its range; names the field.
    #[error("replay field `{field}`: {reason}")]
    Field { field: &'static str, reason: String },
    /// The frame data does not match its index (a truncated or hand-edited file).
    #[error("replay data: {0}")]
    Data(String),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Json {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    /// A trajectories.csv that cannot be read; names the row.
    #[error("{path}: {reason}")]
    Trajectories { path: PathBuf, reason: String },
}

impl ReplayError {
    pub(crate) fn field(field: &'static str, reason: impl Into<String>) -> Self {
        ReplayError::Field { field, reason: reason.into() }
    }
}
