//! The training driver: clip -> period and span -> cycles -> sources and SVRs -> locomotion
//! -> metrics and the quality gate.

use crate::clip::{Clip, ClipParams, JointOrders};
use crate::cycles::{Cycles, align, locate_span};
use crate::error::{LearnError, clip_error, param};
use crate::hyperparams::TrainParams;
use crate::report::ClipFigures;
use crate::sources::{SvrChoice, learn_sources, phases};
use ndarray::Array2;
use primo_bvh::{Bvh, Channel};
use primo_model::{
    ChannelData, ClipInfo, FORMAT_NAME, FORMAT_VERSION_ORDERS, FootData, JointData, Metrics,
    ModelFile, Primitive, RootMotion, SkeletonData, SourceSvr,
};
use std::f64::consts::TAU;

/// What training measured and chose.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainReport {
    /// The model.
    pub model: ModelFile,
    /// Chosen kernel eps, C and epsilon per source.
    pub svr_choice: Vec<SvrChoice>,
    /// Moving channels used.
    pub channels_used: usize,
    /// The clip's figures (period, span, cycles, preparation).
    pub figures: ClipFigures,
}

/// Train a primitive from a clip. `name` is the clip's file name (stored in the model and
/// used in messages); `progress` receives short stage names. A primitive that explains less
/// than `params.min_vaf` of its training cycles is an error
/// ([`LearnError::BelowQualityGate`]): no model is made.
pub fn train(
    bvh: &Bvh,
    name: &str,
    params: &TrainParams,
    progress: &dyn Fn(&str),
) -> Result<TrainReport, LearnError> {
    params.validate()?;
    check_joints(bvh, name)?;
    let (clip, located) = prepare_and_locate(bvh, name, params, progress)?;
    let dt = clip.frame_time_secs();
    let x = clip.moving_curves();
    progress("aligning cycles");
    let n = params.samples_per_cycle;
    let cycles = align(x.view(), &located.span, n, params.max_cycle_stretch);
    let k_cycles = cycles.len();
    let period_secs = cycles.period_frames() * dt;
    progress("separating sources");
    let learned = learn_sources(&cycles.mean, period_secs, params)?;
    let an = &learned.anechoic;
    let channels = channel_data(&clip, &clip.moving, an, params.n_sources);
    progress("root motion and feet");
    let (root_motion, feet) =
        crate::locomotion::learn_root_and_feet(&clip, &cycles.bounds, n, params)?;
    let mut model = unmeasured_model(
        name,
        &clip,
        &cycles,
        skeleton_data(&clip),
        channels,
        learned.svrs.clone(),
        (root_motion, feet),
    );
    progress("measuring");
    model.metrics = measure(&model, &clip.moving, &cycles, an)?;
    let vaf_primitive = model.metrics.vaf_primitive;
    if vaf_primitive.is_nan() || vaf_primitive < params.min_vaf {
        return Err(LearnError::BelowQualityGate {
            clip: name.to_string(),
            vaf_primitive,
            min_vaf: params.min_vaf,
            ceiling: cycles.ceiling,
            start_secs: model.clip.start_secs,
            end_secs: model.clip.end_secs,
            cycles: k_cycles,
            period_secs,
        });
    }
    model.validate()?;
    Ok(TrainReport {
        model,
        svr_choice: learned.choices,
        channels_used: clip.moving.len(),
        figures: ClipFigures {
            vaf_mean_cycle: cycles.ceiling,
            vaf_mean_cycle_fixed: cycles.ceiling_fixed,
            cycle_vaf: cycles.cycle_vaf,
            span_score: located.span.score,
            detected_period_secs: located.span.period_frames * dt,
            period_strength: located.strength,
            period_candidates: located.candidates,
            converted_from_z_up: clip.converted_from_z_up,
            floor_slope_rad: clip.floor_slope_rad,
        },
    })
}

/// The model of `cycles` of `clip` (from the file `name`) in the current format, its metrics
/// not measured yet (zero): the one [`ModelFile`] of one style that training builds, for
/// [`train`] and each style of `train_styles`. The period is the cycles' mean
/// (`cycles.period_frames()` frames).
pub(crate) fn unmeasured_model(
    name: &str,
    clip: &Clip,
    cycles: &Cycles,
    skeleton: SkeletonData,
    channels: Vec<ChannelData>,
    sources: Vec<SourceSvr>,
    (root_motion, feet): (RootMotion, Vec<FootData>),
) -> ModelFile {
    let dt = clip.frame_time_secs();
    let period_secs = cycles.period_frames() * dt;
    ModelFile {
        format: FORMAT_NAME.into(),
        format_version: FORMAT_VERSION_ORDERS,
        producer: format!("primo {}", env!("CARGO_PKG_VERSION")),
        clip: ClipInfo {
            name: name.to_string(),
            start_secs: cycles.bounds[0] * dt,
            end_secs: cycles.bounds[cycles.len()] * dt,
            cycles: cycles.len(),
            dropped_tpose_frame: clip.dropped_tpose_frame,
        },
        skeleton,
        period_secs,
        omega_rad_per_sec: TAU / period_secs,
        channels,
        sources,
        root_motion,
        feet,
        metrics: Metrics {
            vaf_sources: 0.0,
            vaf_primitive: 0.0,
            rms_error_deg: 0.0,
            support_vectors: 0,
        },
        styles: Vec::new(),
        kind: primo_model::MotionKind::Periodic,
        duration_secs: None,
        enter: None,
        leave: None,
    }
}

/// Every rotation channel of the clip's skeleton: the channels `moving` (columns of `an`)
/// with their mixture, the others at their mean with zero weights.
pub(crate) fn channel_data(
    clip: &Clip,
    moving: &[usize],
    an: &primo_anechoic::AnechoicModel,
    ns: usize,
) -> Vec<ChannelData> {
    clip.curves
        .channels
        .iter()
        .enumerate()
        .map(|(c, cc)| {
            let channel = Channel::Rotation(cc.axis).name().to_string();
            match moving.iter().position(|&m| m == c) {
                Some(mi) => ChannelData {
                    joint: cc.joint,
                    channel,
                    mean_rad: an.means[mi],
                    weights: (0..ns).map(|j| an.weights[[mi, j]]).collect(),
                    delays_secs: (0..ns).map(|j| an.delays_secs[[mi, j]]).collect(),
                },
                None => {
                    let col = clip.curves.column(c);
                    ChannelData {
                        joint: cc.joint,
                        channel,
                        mean_rad: col.iter().sum::<f64>() / col.len().max(1) as f64,
                        weights: vec![0.0; ns],
                        delays_secs: vec![0.0; ns],
                    }
                }
            }
        })
        .collect()
}

/// The model's form of the prepared clip's skeleton.
pub(crate) fn skeleton_data(clip: &Clip) -> SkeletonData {
    SkeletonData {
        up_axis: "y".into(),
        unit: clip.bvh.unit.as_str().into(),
        joints: clip
            .bvh
            .skeleton
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| JointData {
                name: j.name.clone(),
                parent: j.parent,
                offset: [j.offset.x, j.offset.y, j.offset.z],
                channels: j.channels.iter().map(|c| c.name().to_string()).collect(),
                end_sites: j.end_sites.iter().map(|e| [e.x, e.y, e.z]).collect(),
                output_rotation_order: clip.source_orders[i].map(|o| o.to_string()),
            })
            .collect(),
    }
}

/// The metrics of `model` against the time-normalised `cycles` of the channels `moving`
/// (the primitive re-synthesised on a clean limit cycle, and the anechoic fit `an`).
pub(crate) fn measure(
    model: &ModelFile,
    moving: &[usize],
    cycles: &crate::cycles::Cycles,
    an: &primo_anechoic::AnechoicModel,
) -> Result<Metrics, LearnError> {
    let n = cycles.mean.nrows();
    let prim = Primitive::new(model.clone())?;
    let mut angles = vec![0.0; prim.n_channels()];
    let mut synth = Array2::<f64>::zeros((n, moving.len()));
    for (s, phi) in phases(n).iter().enumerate() {
        prim.joint_angles([phi.cos(), phi.sin()], &mut angles);
        for (mi, &c) in moving.iter().enumerate() {
            synth[[s, mi]] = angles[c];
        }
    }
    Ok(Metrics {
        vaf_sources: crate::metrics::vaf(&cycles.samples, &an.reconstruct()),
        vaf_primitive: crate::metrics::vaf(&cycles.samples, &synth),
        rms_error_deg: crate::metrics::rms(&cycles.samples, &synth).to_degrees(),
        support_vectors: model.sources.iter().map(|s| s.support_vectors.len()).sum(),
    })
}

/// Prepare a clip and find its period and most regular span, as training does: the clip is
/// prepared with the heading averaged over one second, the period and span are found on its
/// moving channels, and the clip is prepared again with the heading averaged over exactly
/// one period. Joints near gimbal lock are learned in the order farthest from it
/// ([`JointOrders::GimbalFree`]). `primo decompose` uses this too, so both see the same cycles.
pub fn prepare_and_locate(
    bvh: &Bvh,
    name: &str,
    params: &TrainParams,
    progress: &dyn Fn(&str),
) -> Result<(Clip, crate::cycles::LocatedSpan), LearnError> {
    prepare_and_locate_with(bvh, name, params, &JointOrders::GimbalFree, progress)
}

/// [`prepare_and_locate`] with the joints' Euler orders given by `orders` (the second
/// preparation keeps the first's).
pub fn prepare_and_locate_with(
    bvh: &Bvh,
    name: &str,
    params: &TrainParams,
    orders: &JointOrders,
    progress: &dyn Fn(&str),
) -> Result<(Clip, crate::cycles::LocatedSpan), LearnError> {
    progress("preparing the clip");
    let mut clip_params = ClipParams {
        min_std_rad: params.min_std_rad,
        orders: orders.clone(),
        ..ClipParams::default()
    };
    let first = Clip::prepare(bvh, name, &clip_params)?;
    check_channels(&first, params)?;
    progress("finding the period");
    let dt = first.frame_time_secs();
    let located = locate_span(
        first.moving_curves().view(),
        &first.heading_rad,
        dt,
        params,
        name,
    )?;
    clip_params.heading_window_secs = located.span.period_frames * dt;
    clip_params.orders = JointOrders::Given(first.learned_orders());
    let clip = Clip::prepare(bvh, name, &clip_params)?;
    check_channels(&clip, params)?;
    Ok((clip, located))
}

/// A skeleton a model may have: at most [`primo_model::MAX_JOINTS`] joints.
pub(crate) fn check_joints(bvh: &Bvh, name: &str) -> Result<(), LearnError> {
    if bvh.skeleton.joints.len() > primo_model::MAX_JOINTS {
        return Err(clip_error(
            name,
            format!(
                "{} joints; a model may have at most {}",
                bvh.skeleton.joints.len(),
                primo_model::MAX_JOINTS
            ),
        ));
    }
    Ok(())
}

/// A prepared clip that can be learned with `params`: some channel moves, and no more
/// sources than moving channels.
pub(crate) fn check_channels(clip: &Clip, params: &TrainParams) -> Result<(), LearnError> {
    if clip.moving.is_empty() {
        return Err(clip_error(&clip.name, "no rotation channel moves"));
    }
    if params.n_sources > clip.moving.len() {
        return Err(param(
            "n_sources",
            format!(
                "{} sources for {} moving channels in {}",
                params.n_sources,
                clip.moving.len(),
                clip.name
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Walk straight, turn round in one second, walk back: the span keeps to one straight
    /// stretch, and the primitive walks along +Z without the turn.
    #[test]
    fn a_walk_turn_walk_back_take_trains_on_one_straight_stretch() {
        let dt = 0.02;
        let heading = |t: f64| {
            if t < 5.0 {
                0.0
            } else if t < 6.0 {
                PI * (t - 5.0)
            } else {
                PI
            }
        };
        let bvh = crate::clip::test_walker(550, dt, &heading, 0.1);
        let mut p = TrainParams::new();
        p.n_sources = 2;
        let r = train(&bvh, "walk-turn-walk", &p, &|_| {}).expect("trains");
        let c = &r.model.clip;
        let straight = c.end_secs <= 5.0 + 0.05 || c.start_secs >= 6.0 - 0.05;
        assert!(
            straight,
            "span {}-{} s crosses the turn",
            c.start_secs, c.end_secs
        );
        assert!(c.cycles >= 4, "{}", c.cycles);
        assert!((r.model.period_secs - 1.0).abs() < 0.02);
        assert!(r.model.root_motion.heading_rate_rad_per_cycle.abs() < 0.02);
        assert!(r.model.metrics.vaf_primitive > 0.95);
    }
}
