//! The one error type of this crate.

/// Everything that can go wrong in period detection and source separation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnechoicError {
    /// A hyper-parameter is out of its domain.
    #[error("invalid parameter {name}: {message}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Why.
        message: String,
    },
    /// The input signals are unusable.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// A value is NaN or infinite.
    #[error("non-finite value {value} in channel {channel}, frame {frame}")]
    NonFinite {
        /// Channel (column) index.
        channel: usize,
        /// Frame (row) index.
        frame: usize,
        /// The value.
        value: f64,
    },
    /// No clear period was found.
    #[error(
        "no clear period: the best autocorrelation peak is {strength:.2} of the zero-lag value{}, below {threshold:.2}; give the period (--period SECS, with --start/--end to pick the cycles) or use linear mode",
        .best_period_secs.map(|p| format!(" (at {p:.3} s)")).unwrap_or_default()
    )]
    NoClearPeriod {
        /// Normalised autocorrelation at the best candidate.
        strength: f64,
        /// The best candidate period, if any local maximum was found.
        best_period_secs: Option<f64>,
        /// The threshold it missed.
        threshold: f64,
    },
}

/// The sampling intervals the analysis accepts, seconds: a Frame Time outside is a broken
/// file (lags and spans in frames would overflow), not motion capture.
pub const FRAME_TIME_RANGE_SECS: (f64, f64) = (1e-5, 10.0);

/// Check a sampling interval against [`FRAME_TIME_RANGE_SECS`]; the error names
/// `frame_time_secs` and the value.
pub fn check_frame_time(frame_time_secs: f64) -> Result<(), AnechoicError> {
    let (lo, hi) = FRAME_TIME_RANGE_SECS;
    if frame_time_secs.is_finite() && (lo..=hi).contains(&frame_time_secs) {
        return Ok(());
    }
    Err(param(
        "frame_time_secs",
        format!(
            "{} s is outside {lo:e} .. {hi} s (a Frame Time of 1e-5 s is 100 kHz)",
            if (1e-4..1e9).contains(&frame_time_secs.abs()) {
                format!("{frame_time_secs}")
            } else {
                format!("{frame_time_secs:e}")
            }
        ),
    ))
}

pub(crate) fn param(name: &'static str, message: impl Into<String>) -> AnechoicError {
    AnechoicError::InvalidParameter {
        name,
        message: message.into(),
    }
}

/// Check every value of a `frames x channels` array.
pub(crate) fn check_finite(signals: &ndarray::ArrayView2<f64>) -> Result<(), AnechoicError> {
    for ((frame, channel), &value) in signals.indexed_iter() {
        if !value.is_finite() {
            return Err(AnechoicError::NonFinite {
                channel,
                frame,
                value,
            });
        }
    }
    Ok(())
}
