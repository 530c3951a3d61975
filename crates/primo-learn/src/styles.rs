//! Styles of one movement with shared sources (Park, Mukovskiy, Omlor & Giese 2008): several
//! clips of one skeleton (a walk in seven styles) learned as one set of anechoic sources, one
//! SVR per source, and per style its own means, weights, delays, period, root motion and
//! contact phases (a format-version-2 model).
//!
//! Each clip is prepared, its period and span found and its cycles time-normalised as
//! [`train`](crate::train) does, on the union of the clips' moving channels. The mean cycles
//! are then put in phase with the first clip's (the circular shift that correlates best), so
//! that phase 0 is the same moment of the gait in every style and delays and contact phases
//! can be interpolated between styles; the shift moves each style's contact phases and bob
//! with it. The aligned mean cycles are fitted with shared sources
//! ([`primo_anechoic::AnechoicParams::fit_shared`]), the sources learned as SVRs once, and each
//! style measured through the shared model against its own cycles. For comparison, each clip
//! is also trained on its own ([`train`](crate::train), same settings).

use crate::clip::Clip;
use crate::cycles::{Cycles, align};
use crate::error::{LearnError, clip_error, param};
use crate::hyperparams::TrainParams;
use crate::sources::{SvrChoice, learn_svrs};
use crate::train::{
    channel_data, measure, prepare_and_locate, prepare_and_locate_with, skeleton_data, train,
    unmeasured_model,
};
use ndarray::{Array2, ArrayView2};
use primo_anechoic::AnechoicParams;
use primo_bvh::Bvh;
use primo_model::{Metrics, ModelFile};
use std::f64::consts::TAU;

/// How many shared sources to use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SourceCount {
    /// Exactly this many.
    Fixed(usize),
    /// The smallest count (1 ..= `max`) whose every style's mean cycle reaches `target_vaf`
    /// with the shared sources (the largest when none does).
    Auto {
        /// The VAF every style must reach (fraction).
        target_vaf: f64,
        /// The most sources to try.
        max: usize,
    },
}

/// One style's figures.
#[derive(Debug, Clone, PartialEq)]
pub struct StyleReport {
    /// The style's name.
    pub name: String,
    /// Its clip's file name.
    pub clip: String,
    /// Seconds per cycle.
    pub period_secs: f64,
    /// Whole cycles in its span.
    pub cycles: usize,
    /// The shift that put its mean cycle in phase with the first style's, cycles (0 .. 1).
    pub phase_shift_cycles: f64,
    /// VAF of its mean cycle by the shared sources (the anechoic fit).
    pub vaf_mean_cycle_shared: f64,
    /// VAF of its mean cycle by a fit of its own with the same number of sources.
    pub vaf_mean_cycle_separate: f64,
    /// The shared model's metrics against this style's cycles.
    pub metrics: Metrics,
    /// `vaf_primitive` of the clip trained on its own with the same settings (`None` when
    /// that training failed, e.g. the quality gate).
    pub vaf_primitive_separate: Option<f64>,
    /// Its clip's figures (period, span, cycles, preparation), as a clip trained on its own
    /// reports them.
    pub figures: crate::ClipFigures,
}

/// What [`train_styles`] made and measured.
#[derive(Debug, Clone, PartialEq)]
pub struct StylesReport {
    /// The format-version-2 model.
    pub model: ModelFile,
    /// Per style, in input order.
    pub styles: Vec<StyleReport>,
    /// The number of shared sources used.
    pub n_sources: usize,
    /// With [`SourceCount::Auto`]: the lowest style VAF for each count tried, and whether the
    /// target was reached.
    pub auto: Option<(Vec<f64>, bool)>,
    /// The SVR grid search's choice per source.
    pub svr_choice: Vec<SvrChoice>,
    /// The channels the sources were fitted to (the union of the clips' moving channels).
    pub channels_used: usize,
}

/// The style part of a file name: `bandai2_walk_elderly_001.bvh` -> `elderly` (the
/// second-last `_` field when the last is a take number, else the last field; the stem when
/// there is no `_`).
pub fn style_from_file_name(name: &str) -> String {
    let stem = name.rsplit(['/', '\\']).next().unwrap_or(name);
    let stem = stem.split('.').next().unwrap_or(stem);
    let parts: Vec<&str> = stem.split('_').filter(|p| !p.is_empty()).collect();
    match parts.as_slice() {
        [] => stem.to_string(),
        [one] => one.to_string(),
        [.., style, last] if last.chars().all(|c| c.is_ascii_digit()) => style.to_string(),
        [.., last] => last.to_string(),
    }
}

/// Style names of several clips from their file names: each one's style part
/// ([`style_from_file_name`]) when those differ; else, when the clips are of different
/// movements of one style (`bandai2_walk_normal_001`, `bandai2_run_normal_001`), the movement
/// part (`walk`, `run`); else both (`walk_normal`); else the file stems.
pub fn style_names_from_file_names(names: &[&str]) -> Vec<String> {
    let distinct = |v: &[String]| {
        v.iter()
            .enumerate()
            .all(|(i, a)| !a.is_empty() && !v[..i].contains(a))
    };
    let styles: Vec<String> = names.iter().map(|n| style_from_file_name(n)).collect();
    if distinct(&styles) {
        return styles;
    }
    let fields = |name: &str| -> (String, Vec<String>) {
        let stem = name.rsplit(['/', '\\']).next().unwrap_or(name);
        let stem = stem.split('.').next().unwrap_or(stem).to_string();
        let mut parts: Vec<String> = stem
            .split('_')
            .filter(|p| !p.is_empty())
            .map(str::to_string)
            .collect();
        if parts.len() > 1 && parts[parts.len() - 1].chars().all(|c| c.is_ascii_digit()) {
            parts.pop();
        }
        (stem, parts)
    };
    let split: Vec<(String, Vec<String>)> = names.iter().map(|n| fields(n)).collect();
    let movements: Vec<String> = split
        .iter()
        .map(|(_, p)| match p.as_slice() {
            [.., movement, _style] => movement.clone(),
            _ => String::new(),
        })
        .collect();
    if distinct(&movements) {
        return movements;
    }
    let both: Vec<String> = movements
        .iter()
        .zip(&styles)
        .map(|(m, s)| format!("{m}_{s}"))
        .collect();
    if movements.iter().all(|m| !m.is_empty()) && distinct(&both) {
        return both;
    }
    split.into_iter().map(|(stem, _)| stem).collect()
}

/// Refuse clips whose skeletons differ from the first: joint names, parents and channel lists,
/// and the offsets of joints without position channels (position channels replace them).
/// The error names the file and the first joint that differs.
pub fn check_same_skeleton(clips: &[(&Bvh, &str)]) -> Result<(), LearnError> {
    let Some((first, first_name)) = clips.first() else {
        return Ok(());
    };
    for (bvh, name) in &clips[1..] {
        let (a, b) = (&first.skeleton.joints, &bvh.skeleton.joints);
        for i in 0..a.len().max(b.len()) {
            let why = match (a.get(i), b.get(i)) {
                (Some(ja), Some(jb)) => {
                    let positioned = ja.channels.iter().any(|c| !c.is_rotation());
                    let scale = 1e-4 * (1.0 + ja.offset.norm());
                    if ja.name != jb.name {
                        Some(format!("is `{}`, {first_name} has `{}`", jb.name, ja.name))
                    } else if ja.parent != jb.parent {
                        Some("has another parent".to_string())
                    } else if ja.channels != jb.channels {
                        Some("has other channels".to_string())
                    } else if !positioned && (ja.offset - jb.offset).norm() > scale {
                        Some(format!(
                            "has OFFSET {:.4} {:.4} {:.4}, {first_name} has {:.4} {:.4} {:.4}",
                            jb.offset.x,
                            jb.offset.y,
                            jb.offset.z,
                            ja.offset.x,
                            ja.offset.y,
                            ja.offset.z
                        ))
                    } else if ja.end_sites.len() != jb.end_sites.len() {
                        Some("has other End Sites".to_string())
                    } else {
                        None
                    }
                }
                (Some(ja), None) => Some(format!("is missing (`{}` in {first_name})", ja.name)),
                (None, Some(jb)) => Some(format!("`{}` is not in {first_name}", jb.name)),
                (None, None) => None,
            };
            if let Some(why) = why {
                let jname = b.get(i).or(a.get(i)).map_or("?", |j| j.name.as_str());
                return Err(clip_error(
                    name,
                    format!(
                        "the skeleton differs from {first_name}'s at joint {i} `{jname}`: it {why}; styles must share one skeleton"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Rows rotated: `out[t] = a[(t + shift) % n]`.
pub(crate) fn rotate_rows(a: &Array2<f64>, shift: usize) -> Array2<f64> {
    let n = a.nrows();
    Array2::from_shape_fn(a.dim(), |(t, c)| a[[(t + shift) % n, c]])
}

/// The circular shift (samples) of `x` that correlates best with `reference` (both centred per
/// channel).
pub(crate) fn best_shift(reference: ArrayView2<f64>, x: ArrayView2<f64>) -> usize {
    let (n, c) = x.dim();
    let centred = |a: ArrayView2<f64>| {
        let mut a = a.to_owned();
        for mut col in a.columns_mut() {
            let m = col.sum() / n as f64;
            col.mapv_inplace(|v| v - m);
        }
        a
    };
    let (r, y) = (centred(reference), centred(x));
    let mut best = (f64::NEG_INFINITY, 0);
    for s in 0..n {
        let mut acc = 0.0;
        for t in 0..n {
            let u = (t + s) % n;
            for i in 0..c {
                acc += r[[t, i]] * y[[u, i]];
            }
        }
        if acc > best.0 {
            best = (acc, s);
        }
    }
    best.1
}

/// Contact intervals moved earlier by `shift` cycles, each start back in `0 .. 1`.
fn shift_intervals(iv: &mut [[f64; 2]], shift: f64) {
    for v in iv.iter_mut() {
        let len = v[1] - v[0];
        let mut start = (v[0] - shift).rem_euclid(1.0);
        if start >= 1.0 {
            start = 0.0;
        }
        *v = [start, start + len];
    }
    iv.sort_by(|a, b| a[0].total_cmp(&b[0]));
}

/// Train several styles of one movement with shared sources. `clips` are the BVH, its file
/// name and the style's name. Every clip must have the skeleton of the first
/// ([`check_same_skeleton`]); `params.n_sources` is replaced by `sources`. Each style must
/// pass the quality gate (`params.min_vaf`) through the shared model.
pub fn train_styles(
    clips: &[(&Bvh, &str, &str)],
    params: &TrainParams,
    sources: SourceCount,
    progress: &dyn Fn(&str),
) -> Result<StylesReport, LearnError> {
    params.validate()?;
    if clips.len() < 2 {
        return Err(param("clips", "styles need at least two clips"));
    }
    let pairs: Vec<(&Bvh, &str)> = clips.iter().map(|(b, n, _)| (*b, *n)).collect();
    check_same_skeleton(&pairs)?;
    for (k, (_, file, style)) in clips.iter().enumerate() {
        if let Some(j) = clips[..k].iter().position(|c| c.2 == *style) {
            return Err(clip_error(
                file,
                format!(
                    "its style name `{style}` is also {}'s; give distinct names",
                    clips[j].1
                ),
            ));
        }
    }
    let mut p1 = params.clone();
    p1.n_sources = 1;
    let mut prepared = Vec::with_capacity(clips.len());
    for (bvh, file, _) in clips {
        progress(&format!("preparing {file}"));
        prepared.push(prepare_and_locate(bvh, file, &p1, &|_| {})?);
    }
    // One Euler order per joint for every style (the same channels): the order farthest
    // from gimbal lock over all the clips; clips prepared in others are prepared again.
    let mut margins = primo_bvh::gimbal_margins(&prepared[0].0.bvh);
    for (clip, _) in &prepared[1..] {
        for (m, n) in margins.iter_mut().zip(primo_bvh::gimbal_margins(&clip.bvh)) {
            if let (Some(m), Some(n)) = (m.as_mut(), n) {
                for (a, b) in m.iter_mut().zip(n) {
                    *a = a.max(b);
                }
            }
        }
    }
    let shared = primo_bvh::gimbal_free_orders(clips[0].0, &margins, crate::GIMBAL_MARGIN_RAD);
    for ((bvh, file, _), p) in clips.iter().zip(prepared.iter_mut()) {
        if p.0.learned_orders() != shared {
            *p = prepare_and_locate_with(
                bvh,
                file,
                &p1,
                &crate::JointOrders::Given(shared.clone()),
                &|_| {},
            )?;
        }
    }
    // The union of the moving channels (the same skeleton: the same channel indices).
    let mut union: Vec<usize> = prepared
        .iter()
        .flat_map(|(c, _)| c.moving.iter().copied())
        .collect();
    union.sort_unstable();
    union.dedup();
    let n = params.samples_per_cycle;
    let mut cycles: Vec<Cycles> = Vec::with_capacity(clips.len());
    for (clip, located) in &prepared {
        let x = union_curves(clip, &union);
        cycles.push(align(x.view(), &located.span, n, params.max_cycle_stretch));
    }
    // An unwrapped Euler angle and the same angle plus a whole turn are one rotation, and
    // styles can sit a turn apart (the Bandai hips' Z channels at -3.1 and +3.2 rad): each
    // style's channels are moved by whole turns to the first style's, so blending never
    // spins a joint through half a turn.
    for k in 1..cycles.len() {
        for c in 0..union.len() {
            let m0 = cycles[0].mean.column(c).mean().unwrap_or(0.0);
            let mk = cycles[k].mean.column(c).mean().unwrap_or(0.0);
            let turns = ((m0 - mk) / TAU).round();
            if turns != 0.0 {
                let d = turns * TAU;
                cycles[k].mean.column_mut(c).mapv_inplace(|v| v + d);
                for smp in &mut cycles[k].samples {
                    smp.column_mut(c).mapv_inplace(|v| v + d);
                }
            }
        }
    }
    // Phase 0 of every style at the first style's phase 0.
    let shifts: Vec<usize> = cycles
        .iter()
        .map(|c| best_shift(cycles[0].mean.view(), c.mean.view()))
        .collect();
    for (c, &s) in cycles.iter_mut().zip(&shifts) {
        c.mean = rotate_rows(&c.mean, s);
        c.samples = c.samples.iter().map(|a| rotate_rows(a, s)).collect();
    }
    let periods: Vec<f64> = cycles
        .iter()
        .zip(&prepared)
        .map(|(c, (clip, _))| c.period_frames() * clip.frame_time_secs())
        .collect();
    progress("separating shared sources");
    let views: Vec<ArrayView2<f64>> = cycles.iter().map(|c| c.mean.view()).collect();
    let anechoic_error = |error| LearnError::Anechoic {
        clip: "the styles' mean cycles".into(),
        error,
    };
    let (fit, auto) = match sources {
        SourceCount::Fixed(j) => {
            if j == 0 || j > union.len() {
                return Err(param(
                    "n_sources",
                    format!("{j} sources for {} moving channels", union.len()),
                ));
            }
            let f = AnechoicParams::new(j)
                .fit_shared(&views, &periods)
                .map_err(anechoic_error)?;
            (f, None)
        }
        SourceCount::Auto { target_vaf, max } => {
            let a = AnechoicParams::new(1)
                .fit_shared_auto(&views, &periods, target_vaf, max)
                .map_err(|e| match e {
                    primo_anechoic::AnechoicError::InvalidParameter { name, message } => {
                        param(name, message)
                    }
                    other => anechoic_error(other),
                })?;
            (a.fit, Some((a.tried, a.reached)))
        }
    };
    let ns = fit.n_sources();
    let mut pj = params.clone();
    pj.n_sources = ns;
    progress("learning the sources' SVRs");
    let (svrs, choices) = learn_svrs(&fit.clips[0], &pj)?;
    let first_skeleton = skeleton_data(&prepared[0].0);
    let mut models = Vec::with_capacity(clips.len());
    let mut reports = Vec::with_capacity(clips.len());
    for (k, ((clip, located), cyc)) in prepared.iter().zip(&cycles).enumerate() {
        let (_, file, style) = clips[k];
        progress(&format!("style {style}"));
        let an = &fit.clips[k];
        let dt = clip.frame_time_secs();
        let (mut root_motion, mut feet) =
            crate::locomotion::learn_root_and_feet(clip, &cyc.bounds, n, &pj)?;
        let shift = shifts[k] as f64 / n as f64;
        if shifts[k] != 0 {
            let b = root_motion.bob.len();
            if b > 0 {
                let s = (shifts[k] * b / n) % b;
                root_motion.bob = (0..b).map(|t| root_motion.bob[(t + s) % b]).collect();
                // The track from the new cycle start: D'(s) = D(s + s0) - D(s0), so the sway
                // turns with the cycle and is taken relative to its new phase 0.
                let g = &root_motion.ground_sway;
                if g.len() == b {
                    let origin = g[s];
                    root_motion.ground_sway = (0..b)
                        .map(|t| {
                            let v = g[(t + s) % b];
                            [v[0] - origin[0], v[1] - origin[1]]
                        })
                        .collect();
                }
            }
            for f in &mut feet {
                shift_intervals(&mut f.contact, shift);
                for pt in &mut f.points {
                    shift_intervals(&mut pt.contact, shift);
                }
            }
        }
        let k_cycles = cyc.len();
        let mut model = unmeasured_model(
            file,
            clip,
            cyc,
            first_skeleton.clone(),
            channel_data(clip, &union, an, ns),
            svrs.clone(),
            (root_motion, feet),
        );
        // The contact points are fixed to the skeleton: the first clip's (the same geometry).
        // Static channels, too, sit within half a turn of the first style's.
        if let Some(m0) = models.first() {
            let m0: &ModelFile = m0;
            for (ch, c0) in model.channels.iter_mut().zip(&m0.channels) {
                ch.mean_rad += ((c0.mean_rad - ch.mean_rad) / TAU).round() * TAU;
            }
            for (f, f0) in model.feet.iter_mut().zip(&m0.feet) {
                for (pt, p0) in f.points.iter_mut().zip(&f0.points) {
                    pt.offset = p0.offset;
                }
            }
        }
        model.metrics = measure(&model, &union, cyc, an)?;
        let vaf_primitive = model.metrics.vaf_primitive;
        if vaf_primitive.is_nan() || vaf_primitive < params.min_vaf {
            return Err(LearnError::BelowQualityGate {
                clip: format!("{file} (style {style}, shared sources)"),
                vaf_primitive,
                min_vaf: params.min_vaf,
                ceiling: cyc.ceiling,
                start_secs: model.clip.start_secs,
                end_secs: model.clip.end_secs,
                cycles: k_cycles,
                period_secs: periods[k],
            });
        }
        progress(&format!("style {style} on its own"));
        let separate_an = AnechoicParams::new(ns)
            .fit(cyc.mean.view(), periods[k] / n as f64)
            .map_err(anechoic_error)?;
        let separate = train(clips[k].0, file, &pj, &|_| {})
            .ok()
            .map(|r| r.model.metrics.vaf_primitive);
        reports.push(StyleReport {
            name: style.to_string(),
            clip: file.to_string(),
            period_secs: periods[k],
            cycles: k_cycles,
            phase_shift_cycles: shift,
            vaf_mean_cycle_shared: an.vaf,
            vaf_mean_cycle_separate: separate_an.vaf,
            metrics: model.metrics.clone(),
            vaf_primitive_separate: separate,
            figures: crate::ClipFigures {
                vaf_mean_cycle: cyc.ceiling,
                vaf_mean_cycle_fixed: cyc.ceiling_fixed,
                cycle_vaf: cyc.cycle_vaf.clone(),
                span_score: located.span.score,
                detected_period_secs: located.span.period_frames * dt,
                period_strength: located.strength,
                period_candidates: located.candidates.clone(),
                converted_from_z_up: clip.converted_from_z_up,
                floor_slope_rad: clip.floor_slope_rad,
            },
        });
        models.push(model);
    }
    let names: Vec<String> = clips.iter().map(|c| c.2.to_string()).collect();
    let model = ModelFile::from_styles(&models, &names)?;
    Ok(StylesReport {
        model,
        styles: reports,
        n_sources: ns,
        auto,
        svr_choice: choices,
        channels_used: union.len(),
    })
}

/// The curves of channels `union` (columns), every frame.
pub(crate) fn union_curves(clip: &Clip, union: &[usize]) -> Array2<f64> {
    let n = clip.curves.channels.len();
    Array2::from_shape_fn((clip.curves.frames, union.len()), |(f, c)| {
        clip.curves.values[f * n + union[c]]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn style_names_come_from_file_names() {
        assert_eq!(
            style_from_file_name("bandai2_walk_elderly_001.bvh"),
            "elderly"
        );
        assert_eq!(style_from_file_name("/a/b/walk_normal.bvh"), "normal");
        assert_eq!(style_from_file_name("happy.bvh"), "happy");
        assert_eq!(style_from_file_name("x_y_12"), "y");
    }

    #[test]
    fn clashing_style_names_fall_back_to_the_movement() {
        let names = |v: &[&str]| style_names_from_file_names(v);
        assert_eq!(
            names(&[
                "a/bandai2_walk_elderly_001.bvh",
                "bandai2_walk_normal_001.bvh"
            ]),
            ["elderly", "normal"]
        );
        assert_eq!(
            names(&["bandai2_walk_normal_001.bvh", "bandai2_run_normal_001.bvh"]),
            ["walk", "run"]
        );
        assert_eq!(
            names(&["x/walk_normal_001.bvh", "y/walk_normal_002.bvh"]),
            ["walk_normal_001", "walk_normal_002"]
        );
        assert_eq!(names(&["happy.bvh", "sad.bvh"]), ["happy", "sad"]);
    }

    #[test]
    fn intervals_shift_and_wrap() {
        let mut iv = vec![[0.1, 0.6], [0.8, 1.1]];
        shift_intervals(&mut iv, 0.25);
        assert!((iv[0][0] - 0.55).abs() < 1e-12 && (iv[0][1] - 0.85).abs() < 1e-12);
        assert!((iv[1][0] - 0.85).abs() < 1e-12 && (iv[1][1] - 1.35).abs() < 1e-12);
    }

    #[test]
    fn the_best_shift_undoes_a_rotation() {
        let n = 32;
        let a = Array2::from_shape_fn((n, 3), |(t, c)| {
            (TAU * t as f64 / n as f64 + c as f64).sin()
                + 0.3 * (2.0 * TAU * t as f64 / n as f64).cos()
        });
        let b = rotate_rows(&a, 5);
        // b[t] = a[t + 5]: b shifted by n - 5 is a again.
        assert_eq!(best_shift(a.view(), b.view()), n - 5);
        assert_eq!(rotate_rows(&b, n - 5), a);
    }
}
