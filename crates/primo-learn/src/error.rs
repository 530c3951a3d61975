//! The one error type of primo-learn.

/// Everything that can go wrong in training. Messages name the clip and the parameter
/// ([`crate::TrainParams`] field names), never command-line flags.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// A parameter is impossible.
    #[error("invalid {name}: {message}")]
    InvalidParameter {
        /// The parameter ([`crate::TrainParams`] field name).
        name: &'static str,
        /// Why.
        message: String,
    },
    /// The clip cannot be learned from as asked.
    #[error("{clip}: {message}")]
    Clip {
        /// The clip's name.
        clip: String,
        /// What is wrong.
        message: String,
    },
    /// Period detection or source separation failed.
    #[error("{clip}: {error}")]
    Anechoic {
        /// The clip's name.
        clip: String,
        /// The error.
        error: primo_anechoic::AnechoicError,
    },
    /// The primitive explains too little of its training cycles: no model is made.
    #[error(
        "{clip}: the primitive explains {:.1} % of its training cycles, below the quality gate of {:.1} % (min_vaf); the span tried is {start_secs:.2}-{end_secs:.2} s, {cycles} cycles of {period_secs:.3} s, whose own mean cycle explains {:.1} % of them ({}); {GATE_ADVICE}",
        100.0 * .vaf_primitive,
        100.0 * .min_vaf,
        100.0 * .ceiling,
        if .ceiling < .min_vaf {
            "the cycles differ too much for one cycle to stand for them"
        } else {
            "more sources (n_sources) may help"
        }
    )]
    BelowQualityGate {
        /// The clip's name.
        clip: String,
        /// What the primitive explains.
        vaf_primitive: f64,
        /// The gate.
        min_vaf: f64,
        /// What the mean cycle explains (the ceiling of any one-cycle primitive).
        ceiling: f64,
        /// Start of the span tried, seconds.
        start_secs: f64,
        /// End of the span tried, seconds.
        end_secs: f64,
        /// Cycles in it.
        cycles: usize,
        /// The period, seconds.
        period_secs: f64,
    },
    /// The SVR solver failed.
    #[error("SVR training failed for source {source_index}: {message}")]
    Svr {
        /// Which source.
        source_index: usize,
        /// The solver's message.
        message: String,
    },
    /// The model failed validation (a bug if it happens).
    #[error(transparent)]
    Model(#[from] primo_model::ModelError),
}

/// The advice that ends a [`LearnError::BelowQualityGate`] message (front ends with their own
/// words for these parameters replace it).
pub const GATE_ADVICE: &str =
    "try a steadier span (start_secs, end_secs), the period (period_secs), or a cleaner take";

pub(crate) fn param(name: &'static str, message: impl Into<String>) -> LearnError {
    LearnError::InvalidParameter {
        name,
        message: message.into(),
    }
}

pub(crate) fn clip_error(clip: &str, message: impl Into<String>) -> LearnError {
    LearnError::Clip {
        clip: clip.to_string(),
        message: message.into(),
    }
}
