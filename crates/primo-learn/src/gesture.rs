//! Gestures that enter, loop and leave: a wave (the arm rises, waves for a while, comes
//! down).
//!
//! **The loop's period.** On a still body only a few channels wave, so the whole body's
//! summed autocorrelation is weak (0.11-0.20 on the shared waves). The channels are
//! high-passed (each minus its centred moving average over [`HIGH_PASS_SECS`], which takes
//! the arm's slow drift out and keeps the waving), weighted by their spread (each channel's
//! high-passed standard deviation while the gesture is up), and only those within [`CHANNEL_FRACTION`] of the
//! largest are kept: the waving arm and hand. Only the frames where the gesture is up count
//! (the pose averaged over [`RAISED_SECS`] at least [`RAISED_FRACTION`] of its largest
//! distance from the rest pose): there primo-anechoic's
//! [`detect_period`](primo_anechoic::detect_period) finds the period and the most regular
//! run of whole cycles: the loop. What comes before it is the entry, what
//! comes after it the exit.
//!
//! **Training** ([`train_gesture`]): the loop is a periodic primitive of that period, trained
//! on the most regular run of whole cycles where the gesture is up; the entry (the clip up to
//! the loop's first cycle) and the exit (from the end of its last) are moves played once
//! ([`crate::once`]). One format-version-6 model holds the three.

use crate::clip::{Clip, ClipParams};
use crate::error::{LearnError, clip_error};
use crate::hyperparams::TrainParams;
use crate::train::TrainReport;
use ndarray::Array2;
use primo_anechoic::CycleSpan;
use primo_bvh::Bvh;
use primo_model::{FORMAT_VERSION_GESTURE, ModelFile, MotionKind};

/// The high-pass window, seconds: longer than the slowest wave cycle (1.4 s in the shared
/// set), shorter than a gesture held up.
pub const HIGH_PASS_SECS: f64 = 2.0;
/// Channels whose high-passed spread is at least this fraction of the largest one wave.
pub const CHANNEL_FRACTION: f64 = 0.3;

/// The gesture is up where the pose, averaged over this many seconds, is at least
/// [`RAISED_FRACTION`] of its largest distance from the rest pose.
pub const RAISED_SECS: f64 = 0.5;
/// See [`RAISED_SECS`].
pub const RAISED_FRACTION: f64 = 0.5;

/// The summed autocorrelation a gesture's period needs (a gait's: 0.40): a hand waving
/// fast, a few frames per cycle, is less regular than a gait (the shared bye-bye: 0.35 at 8
/// frames a cycle).
pub const MIN_STRENGTH: f64 = 0.25;
/// Runs of whole cycles whose score is within this of the most regular one count as equally
/// regular when the loop is cut (a gait's: 0.02); the longest is taken.
pub const LOOP_SPAN_TOLERANCE: f64 = 0.05;
/// How far a loop cycle's length may move from the period in time normalisation (a gait's:
/// 0.15).
pub const LOOP_MAX_STRETCH: f64 = 0.03;
/// The span score a gesture's period needs (a gait's: 0.50).
pub const MIN_SCORE: f64 = 0.4;

/// Where a gesture loops.
#[derive(Debug, Clone, PartialEq)]
pub struct GestureLoop {
    /// The loop: its first frame, period (frames) and whole cycles.
    pub span: CycleSpan,
    /// The loop's period, seconds.
    pub period_secs: f64,
    /// The summed autocorrelation at the period over the waving channels.
    pub strength: f64,
    /// The waving channels (columns of the curves given).
    pub channels: Vec<usize>,
    /// The frames where the gesture is up, first and last: the loop lies in them.
    pub raised: (usize, usize),
}

/// Each column of `x` minus its centred moving average over `window` frames (shorter at
/// the ends).
pub fn high_pass(x: &Array2<f64>, window: usize) -> Array2<f64> {
    let (frames, channels) = x.dim();
    let half = window / 2;
    let mut out = x.clone();
    for c in 0..channels {
        let mut prefix = vec![0.0; frames + 1];
        for f in 0..frames {
            prefix[f + 1] = prefix[f] + x[[f, c]];
        }
        for f in 0..frames {
            let (a, b) = (f.saturating_sub(half), (f + half + 1).min(frames));
            out[[f, c]] -= (prefix[b] - prefix[a]) / (b - a) as f64;
        }
    }
    out
}

/// The loop of the gesture in `x` (`frames x channels`, radians, the clip's moving
/// channels) of the clip `clip` (for messages).
pub fn find_loop(
    x: &Array2<f64>,
    frame_time_secs: f64,
    params: &TrainParams,
    clip: &str,
) -> Result<GestureLoop, LearnError> {
    if x.nrows() < 16 {
        return Err(clip_error(
            clip,
            "too short for a gesture (16 frames at least)",
        ));
    }
    let (first, last) = raised_region(x, frame_time_secs);
    let window = ((HIGH_PASS_SECS / frame_time_secs).round() as usize).max(3);
    let hp = high_pass(x, window);
    let up = hp.slice(ndarray::s![first..=last, ..]);
    let frames = up.nrows() as f64;
    let spread: Vec<f64> = up
        .columns()
        .into_iter()
        .map(|c| (c.iter().map(|v| v * v).sum::<f64>() / frames).sqrt())
        .collect();
    let top = spread.iter().fold(0.0f64, |a, &v| a.max(v));
    if top.is_nan() || top <= 0.0 {
        return Err(clip_error(clip, "no channel waves"));
    }
    let channels: Vec<usize> = (0..spread.len())
        .filter(|&c| spread[c] >= CHANNEL_FRACTION * top)
        .collect();
    let region = Array2::from_shape_fn((up.nrows(), channels.len()), |(f, k)| up[[f, channels[k]]]);
    let period = primo_anechoic::PeriodParams {
        min_strength: MIN_STRENGTH,
        min_score: MIN_SCORE,
        ..params.period.clone()
    };
    let found = primo_anechoic::detect_period(region.view(), frame_time_secs, &period).map_err(
        |error| LearnError::Anechoic {
            clip: clip.to_string(),
            error,
        },
    )?;
    Ok(GestureLoop {
        span: CycleSpan {
            start_frame: found.span.start_frame + first as f64,
            ..found.span
        },
        period_secs: found.period_secs,
        strength: found.strength,
        channels,
        raised: (first, last),
    })
}

/// Frames `(first, last)` where the gesture is up: the pose, averaged over
/// [`RAISED_SECS`], at least [`RAISED_FRACTION`] of its largest distance (radians, over every
/// channel) from the rest pose (the mean of the first and last frames' averages).
fn raised_region(x: &Array2<f64>, frame_time_secs: f64) -> (usize, usize) {
    let frames = x.nrows();
    let window = ((RAISED_SECS / frame_time_secs).round() as usize).max(1);
    let lp = x - &high_pass(x, window);
    let rest: Vec<f64> = (0..x.ncols())
        .map(|c| 0.5 * (lp[[0, c]] + lp[[frames - 1, c]]))
        .collect();
    let distance: Vec<f64> = lp
        .rows()
        .into_iter()
        .map(|r| {
            r.iter()
                .zip(&rest)
                .map(|(v, m)| (v - m).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    let peak = distance.iter().fold(0.0f64, |a, &v| a.max(v));
    let up = |v: &f64| *v >= RAISED_FRACTION * peak;
    match (distance.iter().position(up), distance.iter().rposition(up)) {
        (Some(a), Some(b)) if b > a + 8 => (a, b),
        _ => (0, frames.saturating_sub(1)),
    }
}

/// What training a gesture made and measured.
#[derive(Debug, Clone, PartialEq)]
pub struct GestureReport {
    /// The gesture's model (format version 6): the loop, with `enter` and `leave`.
    pub model: ModelFile,
    /// Where the loop was found.
    pub found: GestureLoop,
    /// The loop's own training (its figures and SVR choices).
    pub looped: TrainReport,
    /// The entry's training.
    pub enter: TrainReport,
    /// The exit's training.
    pub leave: TrainReport,
}

/// Train a gesture that enters, loops and leaves from the clip (`name`: its file name): the
/// loop ([`find_loop`]) as a periodic primitive of its period over the frames where the
/// gesture is up (the most regular run of whole cycles there), the clip before the loop as
/// its entry and after it as its exit, both moves played once ([`crate::train_once`]).
/// `params.period_secs`, `start_secs` and `end_secs` must be unset; each part meets
/// `params.min_vaf`.
pub fn train_gesture(
    bvh: &Bvh,
    name: &str,
    params: &TrainParams,
    progress: &dyn Fn(&str),
) -> Result<GestureReport, LearnError> {
    params.validate()?;
    for (field, set) in [
        ("period_secs", params.period_secs.is_some()),
        ("start_secs", params.start_secs.is_some()),
        ("end_secs", params.end_secs.is_some()),
    ] {
        if set {
            return Err(crate::error::param(
                field,
                "a gesture finds its own loop; leave it unset",
            ));
        }
    }
    progress("finding the gesture's loop");
    let clip = Clip::prepare(
        bvh,
        name,
        &ClipParams {
            min_std_rad: params.min_std_rad,
            first_frame_heading: true,
            ..ClipParams::default()
        },
    )?;
    let dt = clip.frame_time_secs();
    let found = find_loop(&clip.moving_curves(), dt, params, name)?;
    let mut p = params.clone();
    p.period_secs = Some(found.period_secs);
    p.start_secs = Some(found.raised.0 as f64 * dt);
    p.end_secs = Some(found.raised.1 as f64 * dt);
    // The loop is held for as long as asked: of the runs of whole cycles while the gesture
    // is up, those within LOOP_SPAN_TOLERANCE of the most regular count as equal and the
    // longest is taken, so the loop is as many cycles as waved cleanly.
    p.period.span_tolerance = p.period.span_tolerance.max(LOOP_SPAN_TOLERANCE);
    // A fast wave is a few frames a cycle: its cycles may stretch less in time
    // normalisation than a gait's, so the loop keeps the period found.
    p.max_cycle_stretch = p.max_cycle_stretch.min(LOOP_MAX_STRETCH);
    let looped = crate::train(bvh, name, &p, progress)?;
    let (a, b) = (looped.model.clip.start_secs, looped.model.clip.end_secs);
    let part = |start: Option<f64>, end: Option<f64>, what: &str| {
        let mut p = params.clone();
        p.start_secs = start;
        p.end_secs = end;
        crate::train_once(bvh, name, &p, progress).map_err(|e| match e {
            LearnError::Clip { clip, message } => LearnError::Clip {
                clip,
                message: format!("the gesture's {what} ({message})"),
            },
            other => other,
        })
    };
    let enter = part(Some(0.0), Some(a), "entry")?;
    let leave = part(Some(b), None, "exit")?;
    let mut model = looped.model.clone();
    model.format_version = FORMAT_VERSION_GESTURE;
    model.kind = MotionKind::EnterLoopLeave;
    model.enter = Some(Box::new(enter.model.clone()));
    model.leave = Some(Box::new(leave.model.clone()));
    model.validate()?;
    Ok(GestureReport {
        model,
        found,
        looped,
        enter,
        leave,
    })
}
