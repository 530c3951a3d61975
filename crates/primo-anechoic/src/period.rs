//! The fundamental period of a set of curves, and the most regular span of whole cycles.
//!
//! * Candidates: each channel is detrended (mean and linear trend removed) and the
//!   autocorrelation summed over channels, `r(lag) = sum_i sum_t x_i(t) x_i(t + lag) / (T - lag)`,
//!   is computed by FFT and normalised by `r(0)`. Its highest local maxima with lags in
//!   `[min_period, T / min_cycles]` are refined to sub-frame accuracy by a parabola through
//!   three lags; half and twice each of them are candidates too (one step of a gait, two
//!   cycles).
//! * Span score: for a candidate period `P` the curves are resampled on a grid of `P / n`
//!   frames (`n` samples per cycle) and every run of `K >= min_cycles` consecutive cycles
//!   starting on the grid is scored by how well each of its cycles is explained by the mean
//!   of the *other* cycles of the run (leave-one-out VAF):
//!   `1 - (K / (K - 1))^2 * SSW / SST`, with `SSW` the squared deviations of the cycles from
//!   their mean cycle and `SST` those of the run from its channel means. Leaving each cycle
//!   out makes runs of different lengths comparable: the in-sample fit of the mean always
//!   favours the shortest run. Among the runs scoring within `span_tolerance` of the best,
//!   the one with the most cycles is taken (more cycles average out more variation).
//! * Choice: the candidate whose best run scores highest is the period; a candidate that is
//!   a whole fraction of it (within 5 %) and scores within `span_tolerance` of it replaces it,
//!   so a multiple of the cycle is never chosen. One step of a symmetric gait scores far
//!   below the full cycle, because the left and right limbs swap between steps.
//! * A clear period needs both a summed autocorrelation of at least `min_strength` at that
//!   lag and a span score of at least `min_score`; otherwise the error names both values.

use crate::error::{AnechoicError, check_finite, param};
use ndarray::ArrayView2;
use primo_fourier::Complex64;
use primo_fourier::Fourier;

/// Hyper-parameters of [`detect_period`].
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodParams {
    /// Shortest period considered, seconds.
    pub min_period_secs: f64,
    /// Longest period considered, seconds (`None`: the clip's length over `min_cycles`).
    pub max_period_secs: Option<f64>,
    /// Summed normalised autocorrelation the period's lag must reach.
    pub min_strength: f64,
    /// Leave-one-out VAF the period's most regular span must reach.
    pub min_score: f64,
    /// Fewest whole cycles in a span.
    pub min_cycles: usize,
    /// Samples per cycle when scoring spans.
    pub samples_per_cycle: usize,
    /// Spans (and whole fractions of a period) scoring within this of the best count as
    /// equally regular; the longer span (the shorter period) is taken.
    pub span_tolerance: f64,
}

impl Default for PeriodParams {
    fn default() -> Self {
        PeriodParams {
            min_period_secs: 0.25,
            max_period_secs: None,
            min_strength: 0.4,
            min_score: 0.5,
            min_cycles: 2,
            samples_per_cycle: 32,
            span_tolerance: 0.02,
        }
    }
}

impl PeriodParams {
    /// Check every field on its own.
    pub fn validate(&self) -> Result<(), AnechoicError> {
        if !(self.min_period_secs.is_finite() && self.min_period_secs > 0.0) {
            return Err(param(
                "min_period_secs",
                format!("must be > 0, got {}", self.min_period_secs),
            ));
        }
        if let Some(m) = self.max_period_secs
            && !(m.is_finite() && m > self.min_period_secs)
        {
            return Err(param(
                "max_period_secs",
                format!("must exceed min_period_secs, got {m}"),
            ));
        }
        for (name, v) in [
            ("min_strength", self.min_strength),
            ("min_score", self.min_score),
            ("span_tolerance", self.span_tolerance),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(param(name, format!("must be in 0..1, got {v}")));
            }
        }
        if self.min_cycles < 2 {
            return Err(param("min_cycles", "must be at least 2"));
        }
        if self.samples_per_cycle < 8 {
            return Err(param("samples_per_cycle", "must be at least 8"));
        }
        Ok(())
    }
}

/// A span of whole cycles: `cycles` periods of `period_frames` from `start_frame`
/// (sub-frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleSpan {
    /// First frame (sub-frame).
    pub start_frame: f64,
    /// Frames per cycle.
    pub period_frames: f64,
    /// Number of whole cycles.
    pub cycles: usize,
    /// Leave-one-out VAF of the span: how well each cycle is explained by the mean of the
    /// others (see the module docs).
    pub score: f64,
}

impl CycleSpan {
    /// The frame one span after `start_frame`.
    pub fn end_frame(&self) -> f64 {
        self.start_frame + self.cycles as f64 * self.period_frames
    }

    /// Whole frames `start..end` covering the span (rounded to the nearest frames).
    pub fn frame_range(&self) -> std::ops::Range<usize> {
        let start = self.start_frame.round().max(0.0) as usize;
        start..self.end_frame().round().max(start as f64) as usize
    }
}

/// One period that [`detect_period`] weighed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodCandidate {
    /// Frames per cycle (sub-frame).
    pub period_frames: f64,
    /// Seconds per cycle.
    pub period_secs: f64,
    /// Summed normalised autocorrelation at that lag.
    pub autocorrelation: f64,
    /// Its most regular span (`None` when fewer than `min_cycles` cycles fit).
    pub span: Option<CycleSpan>,
}

impl PeriodCandidate {
    /// The span's score, or minus infinity without a span.
    pub fn score(&self) -> f64 {
        self.span.map(|s| s.score).unwrap_or(f64::NEG_INFINITY)
    }
}

/// A detected period.
#[derive(Debug, Clone, PartialEq)]
pub struct Period {
    /// Seconds per cycle.
    pub period_secs: f64,
    /// Frames per cycle (sub-frame).
    pub period_frames: f64,
    /// Summed normalised autocorrelation at the period (1 = perfectly periodic).
    pub strength: f64,
    /// The most regular span of whole cycles at this period.
    pub span: CycleSpan,
    /// Every candidate weighed, the chosen one included, by increasing period.
    pub candidates: Vec<PeriodCandidate>,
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

/// Local maxima of `r` with lags in `lo..hi`, highest first, refined by a parabola: `(lag, r)`.
fn refined_peaks(r: &[f64], lo: usize, hi: usize) -> Vec<(f64, f64)> {
    let mut peaks: Vec<(f64, f64)> = (lo.max(1)..hi.min(r.len().saturating_sub(1)))
        .filter(|&l| r[l] > r[l - 1] && r[l] >= r[l + 1])
        .map(|l| {
            let (a, b, c) = (r[l - 1], r[l], r[l + 1]);
            let denom = a - 2.0 * b + c;
            let delta = if denom < 0.0 {
                (0.5 * (a - c) / denom).clamp(-0.5, 0.5)
            } else {
                0.0
            };
            (l as f64 + delta, b - 0.25 * (a - c) * delta)
        })
        .collect();
    peaks.sort_by(|x, y| y.1.total_cmp(&x.1));
    peaks
}

/// `r` at a sub-frame lag (linear interpolation; 0 outside).
fn r_at(r: &[f64], lag: f64) -> f64 {
    let i = lag.floor();
    if i.is_nan() || i < 0.0 || i as usize + 1 >= r.len() {
        return 0.0;
    }
    let (i, a) = (i as usize, lag - i);
    r[i] * (1.0 - a) + r[i + 1] * a
}

/// Detect the fundamental period of `signals` (`frames x channels`) and its most regular
/// span of whole cycles (see the module docs).
pub fn detect_period(
    signals: ArrayView2<f64>,
    frame_time_secs: f64,
    params: &PeriodParams,
) -> Result<Period, AnechoicError> {
    detect_period_where(signals, frame_time_secs, params, &|_| true)
}

/// [`detect_period`] with spans limited to those `admissible` accepts (a caller's own
/// condition on a span, e.g. that the body turns at a steady rate over it).
pub fn detect_period_where(
    signals: ArrayView2<f64>,
    frame_time_secs: f64,
    params: &PeriodParams,
    admissible: &dyn Fn(&CycleSpan) -> bool,
) -> Result<Period, AnechoicError> {
    check_finite(&signals)?;
    crate::error::check_frame_time(frame_time_secs)?;
    params.validate()?;
    let (t, _) = signals.dim();
    let min_lag = (params.min_period_secs / frame_time_secs).ceil().max(2.0);
    let mut max_lag = (t as f64 - 1.0) / params.min_cycles as f64;
    if let Some(p) = params.max_period_secs {
        max_lag = max_lag.min(p / frame_time_secs);
    }
    if t < 8 || min_lag + 1.0 >= max_lag {
        return Err(AnechoicError::InvalidInput(format!(
            "{t} frames ({:.3} s) are too short to find a period: detection needs at least {} cycles of at least {} s",
            t as f64 * frame_time_secs,
            params.min_cycles,
            params.min_period_secs
        )));
    }
    let r = autocorrelation(signals);
    // The highest peaks, and half and twice each.
    let mut lags: Vec<(f64, f64)> = Vec::new();
    for (lag, strength) in refined_peaks(&r, min_lag as usize, max_lag.floor() as usize + 1)
        .into_iter()
        .take(4)
    {
        for l in [lag, lag / 2.0, 2.0 * lag] {
            if l >= min_lag && l <= max_lag && !lags.iter().any(|(m, _)| (l - m).abs() < 0.03 * m) {
                let s = if l == lag { strength } else { r_at(&r, l) };
                lags.push((l, s));
            }
        }
    }
    lags.sort_by(|a, b| a.0.total_cmp(&b.0));
    let candidates: Vec<PeriodCandidate> = lags
        .iter()
        .map(|&(lag, strength)| PeriodCandidate {
            period_frames: lag,
            period_secs: lag * frame_time_secs,
            autocorrelation: strength,
            span: regular_span_where(signals, lag, params, admissible),
        })
        .collect();
    let Some(mut best) = candidates
        .iter()
        .copied()
        .filter(|c| c.span.is_some())
        .max_by(|a, b| a.score().total_cmp(&b.score()))
    else {
        return Err(AnechoicError::NoClearPeriod {
            best_period_secs: None,
            strength: r[min_lag as usize..=(max_lag as usize).min(t - 1)]
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max),
            min_strength: params.min_strength,
            score: None,
            min_score: params.min_score,
            span_secs: None,
        });
    };
    // Never a multiple of the cycle: a whole fraction that is about as regular wins.
    let top = best.score();
    for c in &candidates {
        let ratio = best.period_frames / c.period_frames;
        if ratio > 1.5
            && (ratio - ratio.round()).abs() < 0.05 * ratio.round()
            && c.score() >= top - params.span_tolerance
            && c.period_frames < best.period_frames
        {
            best = *c;
        }
    }
    let span = best
        .span
        .ok_or_else(|| AnechoicError::InvalidInput("no span".into()))?;
    if best.autocorrelation < params.min_strength || span.score < params.min_score {
        return Err(AnechoicError::NoClearPeriod {
            best_period_secs: Some(best.period_secs),
            strength: best.autocorrelation,
            min_strength: params.min_strength,
            score: Some((span.score, span.cycles)),
            min_score: params.min_score,
            span_secs: Some((
                span.start_frame * frame_time_secs,
                span.end_frame() * frame_time_secs,
            )),
        });
    }
    Ok(Period {
        period_secs: best.period_secs,
        period_frames: best.period_frames,
        strength: best.autocorrelation,
        span,
        candidates,
    })
}

/// The most regular run of at least `params.min_cycles` whole cycles of `period_frames`
/// (see the module docs), or `None` when fewer cycles fit.
pub fn regular_span(
    signals: ArrayView2<f64>,
    period_frames: f64,
    params: &PeriodParams,
) -> Option<CycleSpan> {
    regular_span_where(signals, period_frames, params, &|_| true)
}

/// [`regular_span`] among the spans `admissible` accepts.
pub fn regular_span_where(
    signals: ArrayView2<f64>,
    period_frames: f64,
    params: &PeriodParams,
    admissible: &dyn Fn(&CycleSpan) -> bool,
) -> Option<CycleSpan> {
    let (t, c) = signals.dim();
    let n = params.samples_per_cycle;
    if !(period_frames.is_finite() && period_frames >= 2.0) || t < 2 || c == 0 {
        return None;
    }
    let step = period_frames / n as f64;
    let len = ((t - 1) as f64 / step).floor() as usize + 1;
    if len < params.min_cycles * n {
        return None;
    }
    // Grid samples, row-major `len x c`.
    let mut grid = vec![0.0; len * c];
    for g in 0..len {
        let f = (g as f64 * step).min((t - 1) as f64);
        let i = (f.floor() as usize).min(t - 2);
        let a = f - i as f64;
        for k in 0..c {
            grid[g * c + k] = signals[[i, k]] * (1.0 - a) + signals[[i + 1, k]] * a;
        }
    }
    let width = n * c;
    let mut best_per_k: Vec<(f64, usize)> = Vec::new();
    let mut sums = vec![0.0; width];
    for s in 0..=len - params.min_cycles * n {
        sums.iter_mut().for_each(|v| *v = 0.0);
        let mut sq = 0.0;
        let mut cycles = 0;
        while s + (cycles + 1) * n <= len {
            let block = &grid[(s + cycles * n) * c..(s + (cycles + 1) * n) * c];
            for (acc, v) in sums.iter_mut().zip(block) {
                *acc += v;
                sq += v * v;
            }
            cycles += 1;
            if cycles < params.min_cycles {
                continue;
            }
            let k = cycles as f64;
            let within: f64 = sq - sums.iter().map(|v| v * v).sum::<f64>() / k;
            let mut total = sq;
            for ch in 0..c {
                let col: f64 = (0..n).map(|p| sums[p * c + ch]).sum();
                total -= col * col / (k * n as f64);
            }
            let score = if total > 0.0 {
                1.0 - (k / (k - 1.0)).powi(2) * within.max(0.0) / total
            } else {
                f64::NEG_INFINITY
            };
            let slot = cycles - params.min_cycles;
            while best_per_k.len() <= slot {
                best_per_k.push((f64::NEG_INFINITY, 0));
            }
            if score > best_per_k[slot].0
                && admissible(&CycleSpan {
                    start_frame: s as f64 * step,
                    period_frames,
                    cycles,
                    score,
                })
            {
                best_per_k[slot] = (score, s);
            }
        }
    }
    let top = best_per_k
        .iter()
        .map(|b| b.0)
        .fold(f64::NEG_INFINITY, f64::max);
    if !top.is_finite() {
        return None;
    }
    let (slot, &(score, s)) = best_per_k
        .iter()
        .enumerate()
        .rev()
        .find(|(_, b)| b.0 >= top - params.span_tolerance)?;
    Some(CycleSpan {
        start_frame: s as f64 * step,
        period_frames,
        cycles: slot + params.min_cycles,
        score,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;
    use std::f64::consts::TAU;

    #[test]
    fn finds_a_sub_frame_period() {
        let p = 37.3;
        let x = Array2::from_shape_fn((400, 3), |(t, c)| {
            let ph = TAU * t as f64 / p;
            (ph + c as f64).sin() + 0.3 * (2.0 * ph).cos()
        });
        let per = detect_period(x.view(), 0.01, &PeriodParams::default()).unwrap();
        assert!((per.period_frames - p).abs() < 0.1, "{per:?}");
        assert!(per.strength > 0.9);
        assert_eq!(per.span.cycles, 10);
        assert!(per.span.score > 0.99);
        assert!(
            per.candidates
                .iter()
                .any(|c| c.period_frames == per.period_frames)
        );
    }

    /// A symmetric "gait": two limbs half a cycle apart, each with a second harmonic, and a
    /// trunk channel that repeats every step. The step (half the cycle) correlates well but
    /// its cycles do not explain each other; twice the cycle is a multiple.
    #[test]
    fn finds_the_full_cycle_not_a_step_or_a_multiple() {
        let p = 40.0;
        let x = Array2::from_shape_fn((400, 5), |(t, c)| {
            let ph = TAU * t as f64 / p;
            match c {
                0 => ph.sin() + 0.5 * (2.0 * ph).sin(),
                1 => (ph + TAU / 2.0).sin() + 0.5 * (2.0 * ph).sin(),
                _ => 2.0 * (2.0 * ph + c as f64).cos(),
            }
        });
        let per = detect_period(x.view(), 0.02, &PeriodParams::default()).unwrap();
        assert!((per.period_frames - p).abs() < 0.2, "{per:?}");
        let half = per
            .candidates
            .iter()
            .find(|c| (c.period_frames - p / 2.0).abs() < 1.0)
            .expect("the step is weighed");
        assert!(half.score() < per.span.score - 0.05, "{half:?}");
    }

    /// Standing still, a few cycles, standing still: the span is the moving stretch.
    #[test]
    fn span_skips_a_standing_start_and_stop() {
        let p = 30.0;
        let x = Array2::from_shape_fn((300, 3), |(t, c)| {
            let moving = (90..210).contains(&t);
            let ph = TAU * t as f64 / p;
            let jitter = 0.01 * ((t * 7 + c * 3) % 11) as f64 / 11.0;
            jitter + if moving { (ph + c as f64).sin() } else { 0.0 }
        });
        let per = detect_period(x.view(), 0.01, &PeriodParams::default()).unwrap();
        assert!((per.period_frames - p).abs() < 0.5, "{per:?}");
        let s = per.span;
        assert!(s.start_frame >= 89.0 && s.end_frame() <= 211.0, "{s:?}");
        assert!(s.cycles >= 3, "{s:?}");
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
        let text = e.to_string();
        assert!(text.contains("needs"), "{text}");
    }

    #[test]
    fn frame_times_out_of_range_are_errors() {
        let x = Array2::from_shape_fn((100, 2), |(t, c)| (t as f64 * 0.3 + c as f64).sin());
        for dt in [1e-21, 0.0, -1.0, 11.0, f64::NAN] {
            let e = detect_period(x.view(), dt, &PeriodParams::default()).unwrap_err();
            assert!(e.to_string().contains("frame_time_secs"), "{dt}: {e}");
        }
    }
}
