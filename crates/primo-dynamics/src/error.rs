//! The one error type of this crate.

use std::path::PathBuf;

/// Everything that can go wrong when building or analysing a network.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynamicsError {
    /// A parameter is outside its domain.
    #[error("invalid {name}: {message}")]
    InvalidParameter {
        /// The parameter's name in this library (`mu`, `k`, `max_step_secs`, ...): front ends
        /// translate it into their own words (a command line into its flags).
        name: &'static str,
        /// Why it is rejected.
        message: String,
    },
    /// An edge-list or events file is malformed.
    #[error("{}line {line}: {message}", .path.as_ref().map(|p| format!("{}: ", p.display())).unwrap_or_default())]
    Syntax {
        /// The file, when known.
        path: Option<PathBuf>,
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
    pub(crate) fn param(name: &'static str, message: impl Into<String>) -> Self {
        DynamicsError::InvalidParameter {
            name,
            message: message.into(),
        }
    }

    /// Attach the file to a syntax error (other variants are returned unchanged).
    pub fn with_path(self, file: impl Into<PathBuf>) -> Self {
        match self {
            DynamicsError::Syntax { line, message, .. } => DynamicsError::Syntax {
                path: Some(file.into()),
                line,
                message,
            },
            other => other,
        }
    }
}

/// Check that a value is finite.
pub(crate) fn finite(name: &'static str, v: f64) -> Result<f64, DynamicsError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(DynamicsError::param(
            name,
            format!("must be finite, got {v}"),
        ))
    }
}
