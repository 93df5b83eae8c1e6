//! Errors of training and loading, naming the field or the file.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum RlError {
    #[error("{field}: {why}")]
    Config { field: String, why: String },
    #[error(transparent)]
    Env(#[from] weave_env::EnvError),
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {why}")]
    Format { path: PathBuf, why: String },
    #[error("{path}: weights do not match the card (sha256 {found}, card says {expected})")]
    Checksum { path: PathBuf, expected: String, found: String },
}
