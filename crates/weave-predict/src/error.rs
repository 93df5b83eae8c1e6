//! Errors of the predictor crate.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum PredictError {
    #[error("invalid `{field}`: {why}")]
    Config { field: String, why: String },
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: {why}", path.display())]
    Format { path: PathBuf, why: String },
    #[error("model record {}: {why}", path.display())]
    Record { path: PathBuf, why: String },
}
