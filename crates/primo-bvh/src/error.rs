//! The one error type of this crate.

use std::path::PathBuf;

/// Everything that can go wrong while reading, writing or transforming BVH data.
#[derive(Debug, thiserror::Error)]
pub enum BvhError {
    /// The text is not valid BVH. `line` and `column` are 1-based.
    #[error("{}line {line}, column {column}: {message}", path_prefix(.path))]
    Parse {
        /// The file, when the text came from one.
        path: Option<PathBuf>,
        /// 1-based line of the offending token.
        line: usize,
        /// 1-based column (in bytes) of the offending token.
        column: usize,
        /// What was found and what was expected.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A clip that BVH cannot hold, or that the reader could not read back.
    #[error("cannot write BVH: {0}")]
    Unwritable(String),
    /// A motion value that is not a finite number.
    #[error(
        "cannot write BVH: frame {frame}, channel {channel} is {value}: BVH holds finite numbers only"
    )]
    NonFinite {
        /// 0-based frame.
        frame: usize,
        /// 0-based channel index in the row.
        channel: usize,
        /// The value.
        value: f64,
    },
    /// A parameter given to a function is out of its domain.
    #[error("invalid {name}: {message}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// Why it is rejected.
        message: String,
    },
}

fn path_prefix(path: &Option<PathBuf>) -> String {
    match path {
        Some(p) => format!("{}: ", p.display()),
        None => String::new(),
    }
}

impl BvhError {
    /// Attach the file name to a parse error (other variants are returned unchanged).
    pub fn with_path(self, file: impl Into<PathBuf>) -> Self {
        match self {
            BvhError::Parse {
                line,
                column,
                message,
                ..
            } => BvhError::Parse {
                path: Some(file.into()),
                line,
                column,
                message,
            },
            other => other,
        }
    }

    /// The 1-based line of a parse error.
    pub fn line(&self) -> Option<usize> {
        match self {
            BvhError::Parse { line, .. } => Some(*line),
            _ => None,
        }
    }
}
