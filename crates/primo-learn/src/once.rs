//! Moves played once, from rest to rest: a bow, a call, a kick, a hand raised.
//!
//! A periodic primitive's state runs round the limit cycle forever. A move played once has
//! no period, so its state runs once along an arc of a limit cycle and stops
//! ([`primo_model::MotionKind::Once`]):
//!
//! 1. **The move.** The clip is prepared as for a gait (Y-up, gimbal-free orders), with one
//!    heading taken out, the pelvis's yaw on the first frame, so a move keeps its own turns. The move is the span between the first and the last frame where the body
//!    moves: the joints' speed (root mean square of the moving channels' rates, radians per
//!    second, so the channels that move most weigh most; smoothed over 0.2 s) above a tenth
//!    of its peak, widened by 0.3 s of rest on each side. `start_secs`/`end_secs` give the span instead.
//! 2. **Time normalisation.** The span is resampled to `n` samples (12 per second of the
//!    move, between `samples_per_cycle` and twice that), its first and last frame included: `x(s)`, `s = 0 .. n - 1`, `dt = T / (n - 1)` for a move of `T` seconds.
//! 3. **Sources, non-periodic.** The move, between holds of its first and last pose (a tenth
//!    of its samples each side, so that its ends lie inside the fit and the sources there are
//!    not left to the padding), goes to the anechoic fit in linear mode: the centred signals
//!    are padded to a circle of `L >= n + 2 d` samples (`d`, the largest delay: a quarter of the
//!    move), so every shift `s_j(t - tau_ij)` is linear within the move. The sources then
//!    live on that circle of `L dt` seconds: the limit cycle of period `L dt` whose arc
//!    `0 <= phi <= omega T` is the move (`omega = 2 pi / (L dt)`; the circle is turned so
//!    that phase 0 is the move's first sample, and the arc is at most `2 pi n / (1.2 n + 2
//!    d)`, about 200 degrees).
//! 4. **SVRs.** Each source, sampled at the circle's `L` phases, is learned as the same
//!    Gaussian-kernel SVR of the state `r (cos phi, sin phi)` as a gait's
//!    ([`crate::sources`]); a delay rotates the state back by `omega tau`, which stays within
//!    the circle the sources were fitted on.
//! 5. **Root and feet** over the move, as over one cycle of a gait: the pelvis height and
//!    ground track, and when each foot is on the ground, at the move's phase (0 at its
//!    start, 1 at its end).
//! 6. **Measure.** The primitive is played along the arc at the `n` sample times and its
//!    joint angles compared with the time-normalised move (`vaf_primitive`); the quality
//!    gate is a gait's.

use crate::clip::{Clip, ClipParams, JointOrders};
use crate::cycles::{Cycles, resample};
use crate::error::{LearnError, clip_error, param};
use crate::hyperparams::TrainParams;
use crate::report::ClipFigures;
use crate::train::{
    TrainReport, channel_data, check_channels, check_joints, skeleton_data, unmeasured_model,
};
use ndarray::Array2;
use primo_anechoic::{AnechoicParams, Mode};
use primo_bvh::Bvh;
use primo_model::{FORMAT_VERSION_ONCE, Metrics, ModelFile, MotionKind, Primitive};
use std::f64::consts::TAU;

/// The rest on each side of the moving span, seconds.
const REST_MARGIN_SECS: f64 = 0.3;
/// The body moves where its speed is above this fraction of its peak.
const MOVING_FRACTION: f64 = 0.1;
/// The speed's smoothing window, seconds.
const SPEED_WINDOW_SECS: f64 = 0.2;
/// Samples per second of the move in its time normalisation (mocap of the body holds
/// little above 4 Hz), between `samples_per_cycle` and twice that.
const SAMPLES_PER_SEC: f64 = 12.0;
/// The holds of the first and last pose around the move in the anechoic fit, as a fraction
/// of its samples on each side.
const HOLD_FRACTION: f64 = 0.1;
/// The fewest samples a move is normalised to.
const MIN_SAMPLES: usize = 16;

/// Train a move played once from the clip (`name`: its file name). The span is
/// `params.start_secs..params.end_secs` when given, else where the body moves (module
/// docs); `params.period_secs` must be unset. Below `params.min_vaf` no model is made
/// ([`LearnError::BelowQualityGate`], with one "cycle": the move).
pub fn train_once(
    bvh: &Bvh,
    name: &str,
    params: &TrainParams,
    progress: &dyn Fn(&str),
) -> Result<TrainReport, LearnError> {
    params.validate()?;
    check_joints(bvh, name)?;
    if params.period_secs.is_some() {
        return Err(param(
            "period_secs",
            "a move played once has no period; leave it unset",
        ));
    }
    progress("preparing the clip");
    let clip_params = ClipParams {
        min_std_rad: params.min_std_rad,
        orders: JointOrders::GimbalFree,
        first_frame_heading: true,
        ..ClipParams::default()
    };
    let clip = Clip::prepare(bvh, name, &clip_params)?;
    check_channels(&clip, params)?;
    let dt = clip.frame_time_secs();
    let x = clip.moving_curves();
    let (first, last) = match (params.start_secs, params.end_secs) {
        (None, None) => moving_span(&x, dt),
        (start, end) => given_span(&clip, start, end)?,
    };
    if last < first + 7 {
        return Err(clip_error(
            name,
            format!(
                "the move {:.3}..{:.3} s holds {} frames: at least 8 are needed",
                first as f64 * dt,
                last as f64 * dt,
                last + 1 - first
            ),
        ));
    }
    let span_frames = (last - first) as f64;
    let move_secs = span_frames * dt;
    let n = ((move_secs * SAMPLES_PER_SEC).ceil() as usize).clamp(
        MIN_SAMPLES.max(params.samples_per_cycle),
        2 * params.samples_per_cycle,
    );
    let sample_secs = move_secs / (n - 1) as f64;
    let samples = resample(
        x.view(),
        first as f64,
        span_frames * n as f64 / (n - 1) as f64,
        n,
    );
    progress("separating sources (non-periodic)");
    // The move between holds of its first and last pose, so its ends lie inside the fit.
    let hold = ((n as f64 * HOLD_FRACTION).round() as usize).max(1);
    let held = Array2::from_shape_fn((n + 2 * hold, samples.ncols()), |(s, c)| {
        samples[[s.saturating_sub(hold).min(n - 1), c]]
    });
    let mut ap = AnechoicParams::new(params.n_sources);
    ap.mode = Mode::Linear;
    let an = ap
        .fit(held.view(), sample_secs)
        .map_err(|error| LearnError::Anechoic {
            clip: name.to_string(),
            error,
        })?;
    let reconstruction = an
        .reconstruct()
        .slice(ndarray::s![hold..hold + n, ..])
        .to_owned();
    // The circle turned so that phase 0 is the move's first sample.
    let circle = an.circle_frames();
    let mut on_circle = Array2::<f64>::zeros((circle, params.n_sources));
    let mut row = vec![0.0; params.n_sources];
    for s in 0..circle {
        an.sources_at((s + hold) as f64 * sample_secs, &mut row);
        for (j, v) in row.iter().enumerate() {
            on_circle[[s, j]] = *v;
        }
    }
    progress("learning the SVRs");
    let (svrs, choices) = crate::sources::learn_svrs_on_circle(&on_circle, params)?;
    progress("root motion and feet");
    let bounds = [first as f64, last as f64];
    let root_and_feet = crate::locomotion::learn_root_and_feet(&clip, &bounds, n, params)?;
    let one = Cycles {
        bounds: bounds.to_vec(),
        samples: vec![samples.clone()],
        mean: samples.clone(),
        ceiling_fixed: 1.0,
        ceiling: 1.0,
        cycle_vaf: vec![1.0],
    };
    let channels = channel_data(&clip, &clip.moving, &an, params.n_sources);
    let mut model = unmeasured_model(
        name,
        &clip,
        &one,
        skeleton_data(&clip),
        channels,
        svrs,
        root_and_feet,
    );
    let period_secs = circle as f64 * sample_secs;
    model.format_version = FORMAT_VERSION_ONCE;
    model.kind = MotionKind::Once;
    model.duration_secs = Some(move_secs);
    model.period_secs = period_secs;
    model.omega_rad_per_sec = TAU / period_secs;
    progress("measuring");
    model.metrics = measure_once(&model, &clip.moving, &samples, &reconstruction)?;
    let vaf_primitive = model.metrics.vaf_primitive;
    if vaf_primitive.is_nan() || vaf_primitive < params.min_vaf {
        return Err(LearnError::BelowQualityGate {
            clip: name.to_string(),
            vaf_primitive,
            min_vaf: params.min_vaf,
            ceiling: 1.0,
            start_secs: model.clip.start_secs,
            end_secs: model.clip.end_secs,
            cycles: 1,
            period_secs: move_secs,
        });
    }
    model.validate()?;
    Ok(TrainReport {
        model,
        svr_choice: choices,
        channels_used: clip.moving.len(),
        figures: ClipFigures {
            vaf_mean_cycle: 1.0,
            vaf_mean_cycle_fixed: 1.0,
            cycle_vaf: vec![1.0],
            span_score: 1.0,
            detected_period_secs: move_secs,
            period_strength: None,
            period_candidates: Vec::new(),
            converted_from_z_up: clip.converted_from_z_up,
            floor_slope_rad: clip.floor_slope_rad,
        },
    })
}

/// The joint angles of a move played once at time `t_secs` from its start (clamped to the
/// move: its first pose before, its last after), into `out` (`n_channels()` values): the
/// state on the arc at `phi = omega t`.
pub fn once_angles(prim: &Primitive, t_secs: f64, out: &mut [f64]) {
    let d = prim.file.duration_secs.unwrap_or(prim.file.period_secs);
    let phi = prim.file.omega_rad_per_sec * t_secs.clamp(0.0, d);
    prim.joint_angles([phi.cos(), phi.sin()], out);
}

/// The metrics of a move played once against its time-normalised samples (`n x moving`,
/// over the move, both ends included) and the anechoic fit's reconstruction of them.
fn measure_once(
    model: &ModelFile,
    moving: &[usize],
    samples: &Array2<f64>,
    reconstruction: &Array2<f64>,
) -> Result<Metrics, LearnError> {
    let n = samples.nrows();
    let prim = Primitive::new(model.clone())?;
    let d = model.duration_secs.unwrap_or(model.period_secs);
    let mut angles = vec![0.0; prim.n_channels()];
    let mut synth = Array2::<f64>::zeros((n, moving.len()));
    for s in 0..n {
        once_angles(&prim, d * s as f64 / (n - 1) as f64, &mut angles);
        for (mi, &c) in moving.iter().enumerate() {
            synth[[s, mi]] = angles[c];
        }
    }
    let samples = std::slice::from_ref(samples);
    Ok(Metrics {
        vaf_sources: crate::metrics::vaf(samples, reconstruction),
        vaf_primitive: crate::metrics::vaf(samples, &synth),
        rms_error_deg: crate::metrics::rms(samples, &synth).to_degrees(),
        support_vectors: model.sources.iter().map(|s| s.support_vectors.len()).sum(),
    })
}

/// Frames `(first, last)` of the span where the body moves (module docs, step 1) in `x`
/// (`frames x moving channels`, radians).
pub fn moving_span(x: &Array2<f64>, frame_time_secs: f64) -> (usize, usize) {
    let frames = x.nrows();
    if frames < 3 {
        return (0, frames.saturating_sub(1));
    }
    let speed: Vec<f64> = (0..frames - 1)
        .map(|f| {
            let sum: f64 = (0..x.ncols())
                .map(|c| (x[[f + 1, c]] - x[[f, c]]).powi(2))
                .sum();
            (sum / x.ncols().max(1) as f64).sqrt() / frame_time_secs
        })
        .collect();
    let half = ((SPEED_WINDOW_SECS / frame_time_secs / 2.0).round() as usize).max(1);
    let smooth: Vec<f64> = (0..speed.len())
        .map(|f| {
            let (a, b) = (f.saturating_sub(half), (f + half + 1).min(speed.len()));
            speed[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect();
    let peak = smooth.iter().fold(0.0f64, |a, &v| a.max(v));
    let above = |v: &f64| *v >= MOVING_FRACTION * peak;
    let (Some(a), Some(b)) = (
        smooth.iter().position(above),
        smooth.iter().rposition(above),
    ) else {
        return (0, frames - 1);
    };
    let margin = (REST_MARGIN_SECS / frame_time_secs).round() as usize;
    (a.saturating_sub(margin), (b + 1 + margin).min(frames - 1))
}

/// Frames of the span `start..end` seconds (either may be unset: the clip's start or end).
fn given_span(
    clip: &Clip,
    start: Option<f64>,
    end: Option<f64>,
) -> Result<(usize, usize), LearnError> {
    let dt = clip.frame_time_secs();
    let frames = clip.frames();
    let duration = (frames - 1) as f64 * dt;
    let (s, e) = (start.unwrap_or(0.0), end.unwrap_or(duration));
    if !(s >= 0.0 && s < e && e <= duration + dt) {
        return Err(param(
            if s >= 0.0 && s < duration {
                "end_secs"
            } else {
                "start_secs"
            },
            format!(
                "the span {s}..{e} s is not inside the clip {} (0..{duration:.3} s)",
                clip.name
            ),
        ));
    }
    let f = |t: f64| ((t / dt).round() as usize).min(frames - 1);
    Ok((f(s), f(e)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A still body that moves one arm between 1 and 2 s: the span is that second with
    /// 0.3 s of rest on each side.
    #[test]
    fn the_moving_span_is_where_the_body_moves_plus_the_rest_margin() {
        let dt = 0.02;
        let x = Array2::from_shape_fn((200, 3), |(f, c)| {
            let t = f as f64 * dt;
            let u = ((t - 1.0) / 1.0).clamp(0.0, 1.0);
            if c == 0 {
                (std::f64::consts::PI * u).sin()
            } else {
                0.001 * (c as f64 * t).sin()
            }
        });
        let (a, b) = moving_span(&x, dt);
        let (ta, tb) = (a as f64 * dt, b as f64 * dt);
        assert!((0.6..=0.8).contains(&ta), "start {ta}");
        assert!((2.2..=2.4).contains(&tb), "end {tb}");
    }
}
