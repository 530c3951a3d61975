//! The training span and its cycles.
//!
//! * [`locate_span`]: the period and the most regular span of at least two whole cycles
//!   (primo-anechoic's [`detect_period`], or `regular_span` when the period is given),
//!   searched inside `start_secs..end_secs` when those are set.
//! * [`align`]: time normalisation. The span is cut into `K` contiguous cycles with
//!   boundaries `b_0 < b_1 < ... < b_K` (at first `b_k = b_0 + k P`), each resampled to `n`
//!   samples. The boundaries then move, one at a time in steps of `P/16 .. P/128`, whenever
//!   that raises the VAF of the cycles' mean cycle against the cycles (the ceiling of any
//!   one-cycle model), under three constraints: cycles stay contiguous and in order, each
//!   cycle's length stays within `max_stretch` of `P`, and the span's mean period within
//!   10 % of `P`. A move is taken only when it raises the VAF, and when the boundaries stop
//!   moving, the plain fixed-length cut of the span they ended on is scored too (and, should
//!   it be better, the search starts again from it), so the time-normalised ceiling is never
//!   below the plain cut of the span reported.

use crate::error::{LearnError, clip_error};
use crate::hyperparams::TrainParams;
use ndarray::{Array2, ArrayView2};
use primo_anechoic::{
    AnechoicError, CycleSpan, PeriodCandidate, detect_period, detect_period_where,
    regular_span_where,
};

/// Where the cycles are.
#[derive(Debug, Clone, PartialEq)]
pub struct LocatedSpan {
    /// The span, in frames of the whole clip.
    pub span: CycleSpan,
    /// Summed autocorrelation at the period (`None` when the period was given).
    pub strength: Option<f64>,
    /// The periods weighed (spans in frames of the whole clip); empty when given.
    pub candidates: Vec<PeriodCandidate>,
}

/// Each cycle's heading change over `span` (radians), from a per-frame heading.
pub fn heading_steps(heading_rad: &[f64], span: &CycleSpan) -> Vec<f64> {
    let at = |f: f64| -> f64 {
        let n = heading_rad.len();
        if n == 0 {
            return 0.0;
        }
        let f = f.clamp(0.0, (n - 1) as f64);
        let i = (f.floor() as usize).min(n.saturating_sub(2));
        let a = f - i as f64;
        heading_rad[i] * (1.0 - a) + heading_rad[(i + 1).min(n - 1)] * a
    };
    (0..span.cycles)
        .map(|k| {
            let b = span.start_frame + k as f64 * span.period_frames;
            at(b + span.period_frames) - at(b)
        })
        .collect()
}

/// Whether a span with these heading changes per cycle is a gait rather than a turn: it
/// turns by at most `max_turn` per cycle on average, and every cycle within `max_variation`
/// of that mean.
fn turns_steadily(steps: &[f64], max_turn: f64, max_variation: f64) -> bool {
    let mean = steps.iter().sum::<f64>() / steps.len().max(1) as f64;
    mean.abs() <= max_turn && steps.iter().all(|d| (d - mean).abs() <= max_variation)
}

/// The frames a decomposition reads (`primo decompose`, the Python `decompose`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameSpan {
    /// First frame.
    pub start_frame: usize,
    /// Number of frames.
    pub frames: usize,
    /// The cycle's length when the span is whole cycles, seconds.
    pub period_secs: Option<f64>,
    /// Whole cycles in it.
    pub cycles: Option<usize>,
}

/// The frames of a clip of `frames` frames to decompose: the located span's whole cycles
/// when there is one (periodic mode), else `start_secs..end_secs` (default: the whole clip),
/// which must hold at least 8 frames (an error naming `clip` otherwise).
pub fn frame_span(
    located: Option<&CycleSpan>,
    frames: usize,
    frame_time_secs: f64,
    start_secs: Option<f64>,
    end_secs: Option<f64>,
    clip: &str,
) -> Result<FrameSpan, LearnError> {
    let dt = frame_time_secs;
    if let Some(sp) = located {
        let r = sp.frame_range();
        let end = r.end.min(frames);
        let start = r.start.min(end);
        return Ok(FrameSpan {
            start_frame: start,
            frames: end - start,
            period_secs: Some(sp.period_frames * dt),
            cycles: Some(sp.cycles),
        });
    }
    let duration = frames as f64 * dt;
    let start = start_secs.unwrap_or(0.0);
    let end = end_secs.unwrap_or(duration).min(duration);
    let f0 = ((start / dt).round() as usize).min(frames);
    let f1 = ((end / dt).round() as usize).min(frames);
    if f1 < f0 + 8 {
        return Err(clip_error(
            clip,
            format!(
                "the span {start}..{end} s holds {} frames; at least 8 are needed",
                f1.saturating_sub(f0)
            ),
        ));
    }
    Ok(FrameSpan {
        start_frame: f0,
        frames: f1 - f0,
        period_secs: None,
        cycles: None,
    })
}

/// Find the period and the most regular span of whole cycles of `x` (`frames x channels`),
/// inside `params.start_secs..params.end_secs`, among the spans over which `heading_rad`
/// (per frame) turns at a steady rate (`params.max_heading_variation_rad`).
pub fn locate_span(
    x: ArrayView2<f64>,
    heading_rad: &[f64],
    frame_time_secs: f64,
    params: &TrainParams,
    clip: &str,
) -> Result<LocatedSpan, LearnError> {
    let frames = x.nrows();
    let dt = frame_time_secs;
    let duration = frames as f64 * dt;
    let start = params.start_secs.unwrap_or(0.0);
    let end = params.end_secs.unwrap_or(duration);
    if start >= duration || end > duration + dt {
        return Err(crate::error::param(
            if start >= duration {
                "start_secs"
            } else {
                "end_secs"
            },
            format!("the span {start}..{end} s is outside the clip {clip} (0..{duration:.3} s)"),
        ));
    }
    let end = end.min(duration);
    let f0 = ((start / dt).round() as usize).min(frames);
    let f1 = ((end / dt).round() as usize).min(frames);
    if f1 < f0 + 8 {
        return Err(clip_error(
            clip,
            format!(
                "the span {start:.3}..{end:.3} s holds {} frames: at least 8 are needed to find cycles",
                f1.saturating_sub(f0)
            ),
        ));
    }
    let region = x.slice(ndarray::s![f0..f1, ..]);
    let region_heading = &heading_rad[f0.min(heading_rad.len())..f1.min(heading_rad.len())];
    let steady = |s: &CycleSpan| {
        turns_steadily(
            &heading_steps(region_heading, s),
            params.max_turn_rad_per_cycle,
            params.max_heading_variation_rad,
        )
    };
    let shift = |s: CycleSpan| CycleSpan {
        start_frame: s.start_frame + f0 as f64,
        ..s
    };
    let anechoic = |error: AnechoicError| LearnError::Anechoic {
        clip: clip.to_string(),
        error: match error {
            AnechoicError::NoClearPeriod {
                best_period_secs,
                strength,
                min_strength,
                score,
                min_score,
                span_secs,
            } => AnechoicError::NoClearPeriod {
                best_period_secs,
                strength,
                min_strength,
                score,
                min_score,
                span_secs: span_secs.map(|(a, b)| (a + start, b + start)),
            },
            other => other,
        },
    };
    match params.period_secs {
        Some(p) => {
            let period_frames = p / dt;
            let span = regular_span_where(region, period_frames, &params.period, &steady).ok_or_else(|| {
                clip_error(
                    clip,
                    format!(
                        "the region {start:.3}..{end:.3} s is shorter than {} cycles of {p:.3} s (period_secs)",
                        params.period.min_cycles
                    ),
                )
            })?;
            Ok(LocatedSpan {
                span: shift(span),
                strength: None,
                candidates: Vec::new(),
            })
        }
        None => {
            let found = match detect_period_where(region, dt, &params.period, &steady) {
                Ok(found) => found,
                Err(e) => {
                    // Periodic but turning unevenly: say so rather than "no peak".
                    if let Ok(any) = detect_period(region, dt, &params.period) {
                        let steps: Vec<String> = heading_steps(region_heading, &any.span)
                            .iter()
                            .map(|d| format!("{:.0}", d.to_degrees()))
                            .collect();
                        return Err(clip_error(
                            clip,
                            format!(
                                "no clear period: its movements repeat every {:.3} s, but every span of {} or more cycles turns (the most regular one, {:.2}-{:.2} s, turns by {} degrees per cycle; a periodic span turns by at most {:.0} degrees per cycle on average, max_turn_rad_per_cycle, and each cycle within {:.0} degrees of that, max_heading_variation_rad): the clip is a turn, not a steady gait",
                                any.period_secs,
                                params.period.min_cycles,
                                (any.span.start_frame + f0 as f64) * dt,
                                (any.span.end_frame() + f0 as f64) * dt,
                                steps.join(", "),
                                params.max_turn_rad_per_cycle.to_degrees(),
                                params.max_heading_variation_rad.to_degrees()
                            ),
                        ));
                    }
                    return Err(anechoic(e));
                }
            };
            Ok(LocatedSpan {
                span: shift(found.span),
                strength: Some(found.strength),
                candidates: found
                    .candidates
                    .into_iter()
                    .map(|c| PeriodCandidate {
                        span: c.span.map(shift),
                        ..c
                    })
                    .collect(),
            })
        }
    }
}

/// Time-normalised cycles of a span.
#[derive(Debug, Clone, PartialEq)]
pub struct Cycles {
    /// `K + 1` cycle boundaries, frames (sub-frame), increasing.
    pub bounds: Vec<f64>,
    /// Each cycle resampled to `n` samples: `n x channels`.
    pub samples: Vec<Array2<f64>>,
    /// Their mean cycle.
    pub mean: Array2<f64>,
    /// VAF of the mean cycle against the plain fixed-length cut of the final span
    /// (`bounds[0]..bounds[K]` in `K` equal cycles).
    pub ceiling_fixed: f64,
    /// VAF of the mean cycle against the time-normalised cycles (`>= ceiling_fixed`).
    pub ceiling: f64,
    /// VAF of the mean cycle against each cycle on its own.
    pub cycle_vaf: Vec<f64>,
}

impl Cycles {
    /// Number of cycles.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Never true.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The span's mean period, frames.
    pub fn period_frames(&self) -> f64 {
        (self.bounds[self.bounds.len() - 1] - self.bounds[0]) / self.len() as f64
    }
}

/// `n` samples of `x` from frame `start` over `len` frames (linear interpolation).
pub fn resample(x: ArrayView2<f64>, start: f64, len: f64, n: usize) -> Array2<f64> {
    let frames = x.nrows();
    let sample = |col: usize, frame: f64| -> f64 {
        if frames < 2 {
            return x[[0, col]];
        }
        let f = frame.clamp(0.0, (frames - 1) as f64);
        let i = (f.floor() as usize).min(frames - 2);
        let a = f - i as f64;
        x[[i, col]] * (1.0 - a) + x[[i + 1, col]] * a
    };
    Array2::from_shape_fn((n, x.ncols()), |(s, c)| {
        sample(c, start + len * s as f64 / n as f64)
    })
}

/// The mean of equally shaped cycles.
pub fn mean_cycle(cycles: &[Array2<f64>]) -> Array2<f64> {
    let mut m = Array2::<f64>::zeros(cycles[0].dim());
    for c in cycles {
        m += c;
    }
    m / cycles.len() as f64
}

/// Cut `span` into time-normalised cycles of `n` samples (see the module docs).
pub fn align(x: ArrayView2<f64>, span: &CycleSpan, n: usize, max_stretch: f64) -> Cycles {
    let k = span.cycles.max(1);
    let p = span.period_frames;
    let last_frame = (x.nrows().max(1) - 1) as f64;
    let mut bounds: Vec<f64> = (0..=k).map(|i| span.start_frame + i as f64 * p).collect();
    let cut = |b: &[f64], i: usize| resample(x, b[i], b[i + 1] - b[i], n);
    let mut samples: Vec<Array2<f64>> = (0..k).map(|i| cut(&bounds, i)).collect();
    let mut best = crate::metrics::vaf(&samples, &mean_cycle(&samples));
    let feasible = |b: &[f64]| -> bool {
        let total = (b[k] - b[0]) / k as f64;
        b[0] >= 0.0
            && b[k] <= last_frame
            && (total - p).abs() <= 0.1 * p
            && b.windows(2)
                .all(|w| (w[1] - w[0] - p).abs() <= max_stretch * p + 1e-12)
    };
    let steps = [p / 16.0, p / 32.0, p / 64.0, p / 128.0];
    let mut ceiling_fixed;
    loop {
        for _pass in 0..20 {
            let mut improved = false;
            for i in 0..=k {
                for &step in &steps {
                    for dir in [-1.0, 1.0] {
                        let mut trial = bounds.clone();
                        trial[i] += dir * step;
                        if !feasible(&trial) {
                            continue;
                        }
                        let mut trial_samples = samples.clone();
                        if i > 0 {
                            trial_samples[i - 1] = cut(&trial, i - 1);
                        }
                        if i < k {
                            trial_samples[i] = cut(&trial, i);
                        }
                        let v = crate::metrics::vaf(&trial_samples, &mean_cycle(&trial_samples));
                        if v > best + 1e-9 {
                            best = v;
                            bounds = trial;
                            samples = trial_samples;
                            improved = true;
                        }
                    }
                }
            }
            if !improved {
                break;
            }
        }
        // The plain cut of the span the boundaries ended on: the ceiling to beat. Should it
        // beat the time-normalised cycles, start again from it.
        let len = (bounds[k] - bounds[0]) / k as f64;
        let plain: Vec<f64> = (0..=k).map(|i| bounds[0] + i as f64 * len).collect();
        let plain_samples: Vec<Array2<f64>> = (0..k).map(|i| cut(&plain, i)).collect();
        ceiling_fixed = crate::metrics::vaf(&plain_samples, &mean_cycle(&plain_samples));
        if ceiling_fixed > best + 1e-9 {
            best = ceiling_fixed;
            bounds = plain;
            samples = plain_samples;
        } else {
            break;
        }
    }
    let mean = mean_cycle(&samples);
    let cycle_vaf = samples
        .iter()
        .map(|c| crate::metrics::vaf(std::slice::from_ref(c), &mean))
        .collect();
    Cycles {
        bounds,
        samples,
        mean,
        ceiling_fixed,
        ceiling: best,
        cycle_vaf,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    /// Cycles of different lengths (a drifting cadence): alignment must gain, stay contiguous
    /// and bounded, and never fall below the fixed cut.
    #[test]
    fn alignment_gains_and_keeps_cycles_contiguous() {
        let lengths = [30.0, 33.0, 28.0, 31.0, 29.5];
        let total: f64 = lengths.iter().sum();
        let frames = total.ceil() as usize + 2;
        let x = Array2::from_shape_fn((frames, 3), |(t, c)| {
            // Phase advances by one cycle per `lengths[i]` frames.
            let mut left = t as f64;
            let mut ph = 0.0;
            for l in lengths {
                if left >= l {
                    left -= l;
                    ph += 1.0;
                } else {
                    ph += left / l;
                    left = 0.0;
                    break;
                }
            }
            ph += left / lengths[lengths.len() - 1];
            let a = TAU * ph;
            (a + c as f64).sin() + 0.4 * (2.0 * a).sin()
        });
        let span = CycleSpan {
            start_frame: 0.0,
            period_frames: total / lengths.len() as f64,
            cycles: lengths.len(),
            score: 0.0,
        };
        let cycles = align(x.view(), &span, 32, 0.15);
        assert!(cycles.ceiling >= cycles.ceiling_fixed);
        assert!(
            cycles.ceiling > cycles.ceiling_fixed + 0.02,
            "{} vs {}",
            cycles.ceiling,
            cycles.ceiling_fixed
        );
        assert!(cycles.ceiling > 0.99, "{}", cycles.ceiling);
        for w in cycles.bounds.windows(2) {
            let len = w[1] - w[0];
            assert!(
                len > 0.0 && (len - span.period_frames).abs() <= 0.15 * span.period_frames + 1e-9
            );
        }
        assert!((cycles.period_frames() - span.period_frames).abs() <= 0.1 * span.period_frames);
        assert_eq!(cycles.len(), 5);
    }

    /// Identical cycles: nothing to gain, nothing moves far, the ceiling is 1.
    #[test]
    fn regular_cycles_stay_put() {
        let x = Array2::from_shape_fn((200, 2), |(t, c)| (TAU * t as f64 / 40.0 + c as f64).sin());
        let span = CycleSpan {
            start_frame: 10.0,
            period_frames: 40.0,
            cycles: 4,
            score: 1.0,
        };
        let cycles = align(x.view(), &span, 32, 0.15);
        assert!(cycles.ceiling_fixed > 0.9999);
        assert!(cycles.ceiling >= cycles.ceiling_fixed);
        assert!((cycles.period_frames() - 40.0).abs() < 0.5);
    }
}
