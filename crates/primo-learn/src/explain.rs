//! Explaining a new clip with a model's shared sources: style recognition and a
//! generalisation check in one.
//!
//! The clip is prepared, its period and span found and its cycles time-normalised as in
//! training, on the channels the model drives; each channel is moved by whole turns to the
//! model's first style, and the mean cycle is put in phase with the first style's primitive.
//! Then, with the model's sources held fixed (sampled from its SVRs on the limit cycle), only
//! means, weights and delays are fitted ([`primo_anechoic::fit_with_given_sources`]):
//!
//! * `vaf`: that fit against every cycle of the clip;
//! * the distance to each style in mean, weight and delay space: each channel's mean (its
//!   posture, radians; the difference wrapped to half a turn) and each weight and delay of a
//!   channel and source as the complex number `w exp(-i 2 pi tau / period)` (a delay as a
//!   phase; the sources have unit variance, so a weight is radians too), and the distance is
//!   the Euclidean distance between those sets. The means matter: without them exhausted
//!   walks (a stooped posture, similar swing) came out nearest to normal on a later part of
//!   the same take and on another take (BENCHMARKS.md, Styles);
//! * the best convex blend: the weights on the simplex whose blend of the styles' primitives
//!   (the blend the runtime plays: the weighted sum at each phase) comes closest to the mean
//!   cycle, by projected gradient descent, and its VAF against every cycle.

use crate::cycles::align;
use crate::error::{LearnError, clip_error};
use crate::hyperparams::TrainParams;
use crate::sources::phases;
use crate::styles::{best_shift, rotate_rows, union_curves};
use crate::train::prepare_and_locate_with;
use ndarray::Array2;
use primo_bvh::Bvh;
use primo_model::{ModelFile, Primitive};
use std::f64::consts::TAU;

/// What [`explain`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Explanation {
    /// VAF of the fit with the model's sources against every cycle of the clip.
    pub vaf: f64,
    /// The same against the mean cycle.
    pub vaf_mean_cycle: f64,
    /// The clip's period, seconds.
    pub period_secs: f64,
    /// Whole cycles used.
    pub cycles: usize,
    /// Every style and its distance in mean, weight and delay space, nearest first.
    pub nearest_styles: Vec<(String, f64)>,
    /// The best convex blend of the styles (weights summing to 1, every style listed).
    pub best_blend: Vec<(String, f64)>,
    /// Its VAF against every cycle.
    pub best_blend_vaf: f64,
}

/// The least [`Explanation::vaf`] of a clip the model's sources explain: every style clip
/// of the shared walks and runs reaches 0.93-0.97 against a model of its own kind.
pub const FIT_MIN_VAF: f64 = 0.9;

/// The least [`Explanation::best_blend_vaf`] of a clip among or between the model's styles,
/// midway in the gap measured on the shared Bandai clips: later cycles of each walk take,
/// against the seven-style model of the earlier ones, give 0.80-0.92 (a style's own clip
/// 0.93-0.97); a run against the walks' model -0.29-0.46, a walk against the runs' model
/// -1.28-0.32, and a walk style left out of a four-style walk model 0.34-0.55 (the four
/// styles' blends do not reach it).
pub const FIT_MIN_BLEND_VAF: f64 = 0.65;

impl Explanation {
    /// `None` when the clip fits the model (its sources explain at least [`FIT_MIN_VAF`] and
    /// a blend of its styles at least [`FIT_MIN_BLEND_VAF`]); else why not, in a sentence.
    /// A clip that does not fit still has a nearest style: it is a guess then, not a
    /// recognition.
    pub fn misfit(&self) -> Option<String> {
        if self.vaf < FIT_MIN_VAF {
            return Some(format!(
                "the model's sources explain {:.1} % of it (a movement the model learned \
                 gives {:.0} % or more): it is not a movement of this model",
                100.0 * self.vaf,
                100.0 * FIT_MIN_VAF
            ));
        }
        if self.best_blend_vaf < FIT_MIN_BLEND_VAF {
            return Some(format!(
                "the best blend of the model's styles explains {:.1} % of it (a clip among or \
                 between them gives {:.0} % or more): it is not one of the model's styles, and \
                 the nearest style is a guess",
                100.0 * self.best_blend_vaf,
                100.0 * FIT_MIN_BLEND_VAF
            ));
        }
        None
    }
}

/// Explain `bvh` (file name `name`) with `model` (module docs). The clip must have the
/// model's skeleton (joint names and parents; errors name the first joint that differs).
pub fn explain(
    bvh: &Bvh,
    name: &str,
    model: &ModelFile,
    params: &TrainParams,
) -> Result<Explanation, LearnError> {
    params.validate()?;
    let mj = &model.skeleton.joints;
    let bj = &bvh.skeleton.joints;
    for i in 0..mj.len().max(bj.len()) {
        let same = match (mj.get(i), bj.get(i)) {
            (Some(a), Some(b)) => a.name == b.name && a.parent == b.parent,
            _ => false,
        };
        if !same {
            let jname = bj.get(i).or(None).map_or_else(
                || mj.get(i).map_or("?".to_string(), |j| j.name.clone()),
                |j| j.name.clone(),
            );
            return Err(clip_error(
                name,
                format!(
                    "the skeleton differs from the model's at joint {i} `{jname}`; explain needs the model's skeleton"
                ),
            ));
        }
    }
    let mut p1 = params.clone();
    p1.n_sources = 1;
    // The clip's joints in the orders the model learned them in.
    let orders = crate::JointOrders::Given(
        model
            .bvh_skeleton()
            .joints
            .iter()
            .zip(model.output_rotation_orders())
            .map(|(j, out)| out.and(j.euler_order()))
            .collect(),
    );
    let (clip, located) = prepare_and_locate_with(bvh, name, &p1, &orders, &|_| {})?;
    let styles: Vec<ModelFile> = (0..model.style_count())
        .filter_map(|k| model.style_model(k))
        .collect();
    let names = model.style_names();
    // The channels the model drives (any style), in the model's (= the clip's) order.
    let union: Vec<usize> = (0..model.channels.len())
        .filter(|&c| {
            styles
                .iter()
                .any(|s| s.channels[c].weights.iter().any(|w| *w != 0.0))
        })
        .collect();
    if union.is_empty() || clip.curves.channels.len() != model.channels.len() {
        return Err(clip_error(
            name,
            "the clip's rotation channels do not match the model's",
        ));
    }
    let n = params.samples_per_cycle;
    let x = union_curves(&clip, &union);
    let mut cycles = align(x.view(), &located.span, n, params.max_cycle_stretch);
    let period_secs = cycles.period_frames() * clip.frame_time_secs();
    // Whole turns to the model's first style.
    for (ci, &c) in union.iter().enumerate() {
        let m = cycles.mean.column(ci).mean().unwrap_or(0.0);
        let d = ((model.channels[c].mean_rad - m) / TAU).round() * TAU;
        if d != 0.0 {
            cycles.mean.column_mut(ci).mapv_inplace(|v| v + d);
            for smp in &mut cycles.samples {
                smp.column_mut(ci).mapv_inplace(|v| v + d);
            }
        }
    }
    // Each style's primitive over one cycle, on the union channels.
    let ph = phases(n);
    let prims: Vec<Primitive> = styles
        .iter()
        .map(|s| Primitive::new(s.clone()))
        .collect::<Result<_, _>>()?;
    let mut angles = vec![0.0; model.channels.len()];
    let synth: Vec<Array2<f64>> = prims
        .iter()
        .map(|p| {
            let mut y = Array2::zeros((n, union.len()));
            for (s, phi) in ph.iter().enumerate() {
                p.joint_angles([phi.cos(), phi.sin()], &mut angles);
                for (ci, &c) in union.iter().enumerate() {
                    y[[s, ci]] = angles[c];
                }
            }
            y
        })
        .collect();
    let shift = best_shift(synth[0].view(), cycles.mean.view());
    cycles.mean = rotate_rows(&cycles.mean, shift);
    cycles.samples = cycles
        .samples
        .iter()
        .map(|a| rotate_rows(a, shift))
        .collect();
    // The shared sources on the limit cycle.
    let j_n = model.sources.len();
    let mut src = Array2::zeros((n, j_n));
    let mut out = vec![0.0; j_n];
    for (s, phi) in ph.iter().enumerate() {
        prims[0].sources_at([phi.cos(), phi.sin()], &mut out);
        for j in 0..j_n {
            src[[s, j]] = out[j];
        }
    }
    let fit =
        primo_anechoic::fit_with_given_sources(src.view(), cycles.mean.view(), period_secs, 60)
            .map_err(|error| LearnError::Anechoic {
                clip: name.to_string(),
                error,
            })?;
    let vaf = crate::metrics::vaf(&cycles.samples, &fit.reconstruct());
    // Distances in mean, weight and delay space. The fit's sources are the model's sampled
    // SVR values, as in the file: means, weights and delays are comparable directly.
    let mut nearest: Vec<(String, f64)> = styles
        .iter()
        .zip(&names)
        .map(|(s, nm)| {
            let mut d2 = 0.0;
            for (ci, &c) in union.iter().enumerate() {
                // Posture: the channel's mean (radians, wrapped to a half turn).
                let dm = fit.means[ci] - s.channels[c].mean_rad;
                d2 += (dm - (dm / TAU).round() * TAU).powi(2);
                for j in 0..j_n {
                    let a = complex(fit.weights[[ci, j]], fit.delays_secs[[ci, j]] / period_secs);
                    let ch = &s.channels[c];
                    let b = complex(ch.weights[j], ch.delays_secs[j] / s.period_secs);
                    d2 += (a.0 - b.0).powi(2) + (a.1 - b.1).powi(2);
                }
            }
            (nm.clone(), d2.sqrt())
        })
        .collect();
    nearest.sort_by(|a, b| a.1.total_cmp(&b.1));
    let blend = best_convex_blend(&synth, &cycles.mean);
    let mut y = Array2::zeros((n, union.len()));
    for (b, s) in blend.iter().zip(&synth) {
        y = y + s * *b;
    }
    let best_blend_vaf = crate::metrics::vaf(&cycles.samples, &y);
    Ok(Explanation {
        vaf,
        vaf_mean_cycle: fit.vaf,
        period_secs,
        cycles: cycles.len(),
        nearest_styles: nearest,
        best_blend: names.into_iter().zip(blend).collect(),
        best_blend_vaf,
    })
}

/// `w exp(-i 2 pi phase)` as `(re, im)`.
fn complex(w: f64, phase_cycles: f64) -> (f64, f64) {
    let a = -TAU * phase_cycles;
    (w * a.cos(), w * a.sin())
}

/// The weights on the simplex minimising `|target - sum_k b_k y_k|^2` (projected gradient
/// descent with the step from the Gram matrix's trace bound, 2000 iterations).
fn best_convex_blend(y: &[Array2<f64>], target: &Array2<f64>) -> Vec<f64> {
    let k = y.len();
    let gram: Vec<Vec<f64>> = (0..k)
        .map(|a| (0..k).map(|b| (&y[a] * &y[b]).sum()).collect())
        .collect();
    let lin: Vec<f64> = (0..k).map(|a| (&y[a] * target).sum()).collect();
    let lipschitz: f64 = (0..k).map(|a| gram[a][a]).sum::<f64>().max(1e-300);
    let mut b = vec![1.0 / k as f64; k];
    for _ in 0..2000 {
        let grad: Vec<f64> = (0..k)
            .map(|a| (0..k).map(|c| gram[a][c] * b[c]).sum::<f64>() - lin[a])
            .collect();
        let step: Vec<f64> = b
            .iter()
            .zip(&grad)
            .map(|(v, g)| v - g / lipschitz)
            .collect();
        b = project_to_simplex(&step);
    }
    b
}

/// Euclidean projection onto `{b >= 0, sum b = 1}` (sort-based).
fn project_to_simplex(v: &[f64]) -> Vec<f64> {
    let mut u = v.to_vec();
    u.sort_by(|a, b| b.total_cmp(a));
    let mut css = 0.0;
    let mut theta = 0.0;
    for (i, x) in u.iter().enumerate() {
        css += x;
        let t = (css - 1.0) / (i + 1) as f64;
        if x - t > 0.0 {
            theta = t;
        }
    }
    v.iter().map(|x| (x - theta).max(0.0)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_lands_on_the_simplex() {
        let p = project_to_simplex(&[0.5, 2.0, -1.0]);
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert_eq!(p, vec![0.0, 1.0, 0.0]);
        let p = project_to_simplex(&[0.3, 0.3, 0.3]);
        assert!(p.iter().all(|v| (v - 1.0 / 3.0).abs() < 1e-12));
    }

    #[test]
    fn the_best_blend_recovers_a_mixture() {
        let y: Vec<Array2<f64>> = (0..3)
            .map(|k| Array2::from_shape_fn((16, 2), |(t, c)| ((t * (k + 1) + c) as f64).sin()))
            .collect();
        let target = &y[0] * 0.25 + &y[2] * 0.75;
        let b = best_convex_blend(&y, &target);
        assert!(
            (b[0] - 0.25).abs() < 1e-3 && b[1] < 1e-3 && (b[2] - 0.75).abs() < 1e-3,
            "{b:?}"
        );
    }
}
