//! The one error type of primo-runtime.

use primo_dynamics::DynamicsError;

/// Errors building or stepping a crowd.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// A parameter is impossible.
    #[error("invalid {name}: {message}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Why.
        message: String,
    },
    /// One character's set-up is impossible.
    #[error("character {index}: {field}: {message}")]
    Character {
        /// The character.
        index: usize,
        /// The field of its set-up.
        field: String,
        /// Why.
        message: String,
    },
    /// A paths file that cannot be read (beyond one character's entry).
    #[error("{0}")]
    PathsFile(String),
    /// From the dynamics.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// A model the runtime cannot play.
    #[error(transparent)]
    Model(#[from] primo_model::ModelError),
    /// A skeleton the BVH writer cannot express.
    #[error(transparent)]
    Bvh(#[from] primo_bvh::BvhError),
}

pub(crate) fn param(name: &'static str, message: impl Into<String>) -> RuntimeError {
    RuntimeError::InvalidParameter {
        name,
        message: message.into(),
    }
}
