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
    /// No clear period was found: the best candidate's autocorrelation or span score (both
    /// reported) is below its threshold.
    #[error(
        "no clear period: {}",
        no_clear_period_text(*.best_period_secs, *.strength, *.min_strength, *.score, *.min_score, *.span_secs)
    )]
    NoClearPeriod {
        /// The best candidate period, if any was found.
        best_period_secs: Option<f64>,
        /// Summed normalised autocorrelation at that candidate (the highest in range when
        /// there is no candidate).
        strength: f64,
        /// The autocorrelation a period needs.
        min_strength: f64,
        /// The leave-one-out VAF of that candidate's most regular span, and its cycles.
        score: Option<(f64, usize)>,
        /// The score a period needs.
        min_score: f64,
        /// Where that span is, seconds from the start of the analysed signals.
        span_secs: Option<(f64, f64)>,
    },
}

/// The advice that ends a [`AnechoicError::NoClearPeriod`] message (front ends that have
/// their own words for these parameters replace it).
pub const NO_PERIOD_ADVICE: &str =
    "give the period and a span of whole cycles, or analyse the clip as non-periodic";

fn no_clear_period_text(
    period: Option<f64>,
    strength: f64,
    min_strength: f64,
    score: Option<(f64, usize)>,
    min_score: f64,
    span_secs: Option<(f64, f64)>,
) -> String {
    let Some(period) = period else {
        return format!(
            "the summed autocorrelation has no peak with room for two cycles (highest value {strength:.2}); {NO_PERIOD_ADVICE}"
        );
    };
    let mut t = format!(
        "the best candidate, {period:.3} s, has a summed autocorrelation of {strength:.2} (a period needs at least {min_strength:.2})"
    );
    if let Some((s, k)) = score {
        let at = span_secs
            .map(|(a, b)| format!(" ({a:.2}-{b:.2} s)"))
            .unwrap_or_default();
        t.push_str(&format!(
            ", and its most regular span, {k} cycles{at}, is explained by its own mean cycle at {:.1} % leave-one-out (a period needs at least {:.1} %)",
            100.0 * s,
            100.0 * min_score
        ));
    }
    t.push_str("; ");
    t.push_str(NO_PERIOD_ADVICE);
    t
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
