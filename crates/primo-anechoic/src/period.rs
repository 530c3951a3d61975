//! The fundamental period of a set of curves, and the span of whole cycles to analyse.
//!
//! * Period: each channel is detrended (mean and linear trend removed); the autocorrelation
//!   summed over channels, `r(lag) = sum_i sum_t x_i(t) x_i(t + lag) / (T - lag)`, is computed
//!   by FFT and normalised by `r(0)`. Among its local maxima with lags in
//!   `[min_period, T/2]`, the first one reaching 85 % of the highest is the fundamental
//!   (avoiding its multiples), refined to sub-frame accuracy by a parabola through three lags.
//!   Summing over channels picks the full gait cycle, not the half cycle: a left knee at a half
//!   cycle's lag is anti-correlated with itself. A peak below `min_strength` means no clear
//!   period.
//! * Span: the largest whole number of cycles `K` that fits, over `round(K P)` frames, starting
//!   where the seam between the span's first frame and the frame one span later (the circular
//!   model's wrap-around) is smallest.

use crate::error::{AnechoicError, check_finite, param};
use crate::fourier::Fourier;
use ndarray::ArrayView2;
use rustfft::num_complex::Complex64;

/// Hyper-parameters of [`detect_period`].
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodParams {
    /// Shortest period considered, seconds.
    pub min_period_secs: f64,
    /// Longest period considered, seconds (`None`: half the clip).
    pub max_period_secs: Option<f64>,
    /// Normalised autocorrelation a peak must reach.
    pub min_strength: f64,
}

impl Default for PeriodParams {
    fn default() -> Self {
        PeriodParams {
            min_period_secs: 0.25,
            max_period_secs: None,
            min_strength: 0.4,
        }
    }
}

/// A detected period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Period {
    /// Seconds per cycle.
    pub period_secs: f64,
    /// Frames per cycle (sub-frame).
    pub period_frames: f64,
    /// Normalised autocorrelation at the period (1 = perfectly periodic).
    pub strength: f64,
}

/// A span of whole cycles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CycleSpan {
    /// First frame.
    pub start_frame: usize,
    /// Number of frames.
    pub frames: usize,
    /// Number of whole cycles in it.
    pub cycles: usize,
}

fn detrended(signals: &ArrayView2<f64>) -> Vec<Vec<f64>> {
    let (t, c) = signals.dim();
    let tm = (t as f64 - 1.0) / 2.0;
    let stt: f64 = (0..t).map(|k| (k as f64 - tm).powi(2)).sum();
    (0..c)
        .map(|j| {
            let col = signals.column(j);
            let mean = col.sum() / t as f64;
            let slope = if stt > 0.0 {
                col.iter()
                    .enumerate()
                    .map(|(k, v)| (k as f64 - tm) * (v - mean))
                    .sum::<f64>()
                    / stt
            } else {
                0.0
            };
            col.iter()
                .enumerate()
                .map(|(k, v)| v - mean - slope * (k as f64 - tm))
                .collect()
        })
        .collect()
}

/// Normalised summed autocorrelation for lags `0..t`.
pub fn autocorrelation(signals: ArrayView2<f64>) -> Vec<f64> {
    let (t, _) = signals.dim();
    let x = detrended(&signals);
    let n = (2 * t).next_power_of_two();
    let mut fft = Fourier::new(n);
    let mut power = vec![0.0; n];
    let mut buf = vec![Complex64::new(0.0, 0.0); n];
    for ch in &x {
        for (i, b) in buf.iter_mut().enumerate() {
            *b = Complex64::new(ch.get(i).copied().unwrap_or(0.0), 0.0);
        }
        fft.forward_full(&mut buf);
        for (p, b) in power.iter_mut().zip(&buf) {
            *p += b.norm_sqr();
        }
    }
    for (b, p) in buf.iter_mut().zip(&power) {
        *b = Complex64::new(*p, 0.0);
    }
    fft.inverse_full(&mut buf);
    let r0 = buf[0].re;
    (0..t)
        .map(|lag| {
            if r0 > 0.0 {
                buf[lag].re / r0 * t as f64 / (t - lag) as f64
            } else {
                0.0
            }
        })
        .collect()
}

/// Detect the fundamental period of `signals` (`frames x channels`).
pub fn detect_period(
    signals: ArrayView2<f64>,
    frame_time_secs: f64,
    params: &PeriodParams,
) -> Result<Period, AnechoicError> {
    check_finite(&signals)?;
    crate::error::check_frame_time(frame_time_secs)?;
    if !(params.min_period_secs.is_finite() && params.min_period_secs > 0.0) {
        return Err(param("min_period_secs", "must be > 0"));
    }
    if let Some(max) = params.max_period_secs
        && !(max.is_finite() && max > 0.0)
    {
        return Err(param("max_period_secs", "must be finite and > 0"));
    }
    let (t, _) = signals.dim();
    if t < 8 {
        return Err(AnechoicError::InvalidInput(format!(
            "need at least 8 frames, got {t}"
        )));
    }
    let r = autocorrelation(signals);
    let min_lag = ((params.min_period_secs / frame_time_secs).ceil() as usize).max(2);
    let max_lag = match params.max_period_secs {
        Some(p) => ((p / frame_time_secs).floor() as usize).min(t / 2),
        None => t / 2,
    };
    if min_lag + 1 >= max_lag {
        return Err(AnechoicError::InvalidInput(format!(
            "{t} frames ({:.3} s) are too short to find a period: detection needs at least two cycles of at least {} s",
            t as f64 * frame_time_secs,
            params.min_period_secs
        )));
    }
    let peaks: Vec<usize> = (min_lag.max(1)..max_lag.min(t - 1))
        .filter(|&l| r[l] > r[l - 1] && r[l] >= r[l + 1])
        .collect();
    let best = peaks
        .iter()
        .map(|&l| r[l])
        .fold(f64::NEG_INFINITY, f64::max);
    let Some(&lag) = peaks.iter().find(|&&l| r[l] >= 0.85 * best) else {
        return Err(AnechoicError::NoClearPeriod {
            strength: r[min_lag..max_lag]
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max),
            best_period_secs: None,
            threshold: params.min_strength,
        });
    };
    // Parabolic refinement.
    let (a, b, c) = (r[lag - 1], r[lag], r[lag + 1]);
    let denom = a - 2.0 * b + c;
    let delta = if denom < 0.0 {
        (0.5 * (a - c) / denom).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    let period_frames = lag as f64 + delta;
    let strength = b - 0.25 * (a - c) * delta;
    if strength < params.min_strength {
        return Err(AnechoicError::NoClearPeriod {
            strength,
            best_period_secs: Some(period_frames * frame_time_secs),
            threshold: params.min_strength,
        });
    }
    Ok(Period {
        period_secs: period_frames * frame_time_secs,
        period_frames,
        strength,
    })
}

/// The longest span of whole cycles, starting where the wrap-around seam is smallest.
pub fn whole_cycle_span(
    signals: ArrayView2<f64>,
    period_frames: f64,
) -> Result<CycleSpan, AnechoicError> {
    check_finite(&signals)?;
    let (t, c) = signals.dim();
    if !(period_frames.is_finite() && period_frames >= 2.0) {
        return Err(param(
            "period",
            format!("must be at least 2 frames, got {period_frames}"),
        ));
    }
    let cycles = ((t as f64 - 1.0) / period_frames).floor() as usize;
    if cycles == 0 {
        return Err(AnechoicError::InvalidInput(format!(
            "the span ({t} frames) is shorter than one cycle ({period_frames:.1} frames)"
        )));
    }
    let frames = (cycles as f64 * period_frames).round() as usize;
    // Scale each channel by its spread so that no channel dominates the seam measure.
    let scale: Vec<f64> = (0..c)
        .map(|j| {
            let col = signals.column(j);
            let m = col.sum() / t as f64;
            let v = col.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / t as f64;
            if v > 0.0 { 1.0 / v } else { 0.0 }
        })
        .collect();
    let mut best = (f64::INFINITY, 0usize);
    for s in 0..t - frames {
        let mut e = 0.0;
        for j in 0..c {
            // Value and slope mismatch across the seam.
            let d0 = signals[[s, j]] - signals[[s + frames, j]];
            let d1 = if s + frames + 1 < t {
                (signals[[s + 1, j]] - signals[[s, j]])
                    - (signals[[s + frames + 1, j]] - signals[[s + frames, j]])
            } else {
                0.0
            };
            e += scale[j] * (d0 * d0 + 4.0 * d1 * d1);
        }
        if e < best.0 {
            best = (e, s);
        }
    }
    Ok(CycleSpan {
        start_frame: best.1,
        frames,
        cycles,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    #[test]
    fn finds_a_sub_frame_period() {
        let p = 37.3;
        let x = Array2::from_shape_fn((400, 3), |(t, c)| {
            let ph = std::f64::consts::TAU * t as f64 / p;
            (ph + c as f64).sin() + 0.3 * (2.0 * ph).cos() + 0.01 * t as f64
        });
        let per = detect_period(x.view(), 0.01, &PeriodParams::default()).unwrap();
        assert!((per.period_frames - p).abs() < 0.1, "{per:?}");
        assert!(per.strength > 0.9);
        let span = whole_cycle_span(x.view(), per.period_frames).unwrap();
        assert_eq!(span.cycles, 10);
        assert!(span.frames == 373 || span.frames == 372 || span.frames == 374);
    }

    #[test]
    fn noise_has_no_clear_period() {
        let mut s: u64 = 1;
        let x = Array2::from_shape_fn((500, 4), |_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % 1000) as f64 / 1000.0
        });
        let e = detect_period(x.view(), 0.01, &PeriodParams::default()).unwrap_err();
        assert!(matches!(e, AnechoicError::NoClearPeriod { .. }), "{e}");
    }
}
