//! The error of a settings check: which field, and why its value is refused.

/// A setting with a refused value: the dotted path of the field (`weights.exit_y`,
/// `structured.eps`) and the reason.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {why}")]
pub struct SettingError {
    pub field: String,
    pub why: String,
}

impl SettingError {
    pub fn new(field: impl Into<String>, why: impl Into<String>) -> Self {
        Self { field: field.into(), why: why.into() }
    }

    /// The same error for the field inside the table `prefix` (`prefix.field`).
    pub fn within(self, prefix: &str) -> Self {
        Self { field: format!("{prefix}.{}", self.field), why: self.why }
    }
}

/// `Ok` when `ok`, else the error for `field`.
pub fn check(ok: bool, field: &str, why: &str) -> Result<(), SettingError> {
    if ok {
        Ok(())
    } else {
        Err(SettingError::new(field, why))
    }
}
