//! The one error type of this crate.

/// Everything that can go wrong when building or analysing a network.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynamicsError {
    /// A parameter is outside its domain.
    #[error("invalid {name}: {message}")]
    InvalidParameter {
        /// The parameter's name as the user knows it (`mu`, `k`, `--n`, ...).
        name: String,
        /// Why it is rejected.
        message: String,
    },
    /// An edge-list or events file is malformed.
    #[error("{}line {line}: {message}", .source_name.as_ref().map(|s| format!("{s}: ")).unwrap_or_default())]
    Syntax {
        /// The file, when known.
        source_name: Option<String>,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The state became non-finite (should not happen with the automatic step subdivision).
    #[error("the state became non-finite at t = {time_secs} s")]
    NonFinite {
        /// Simulation time.
        time_secs: f64,
    },
}

impl DynamicsError {
    pub(crate) fn param(name: impl Into<String>, message: impl Into<String>) -> Self {
        DynamicsError::InvalidParameter {
            name: name.into(),
            message: message.into(),
        }
    }

    /// Attach a file name to a syntax error.
    pub fn in_file(self, name: impl Into<String>) -> Self {
        match self {
            DynamicsError::Syntax { line, message, .. } => DynamicsError::Syntax {
                source_name: Some(name.into()),
                line,
                message,
            },
            other => other,
        }
    }
}

/// Check that a value is finite.
pub(crate) fn finite(name: &str, v: f64) -> Result<f64, DynamicsError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(DynamicsError::param(
            name,
            format!("must be finite, got {v}"),
        ))
    }
}
