//! Shared sources: one set of anechoic sources for several clips (styles of one movement),
//! with weights, delays and means per clip (Omlor & Giese; Park, Mukovskiy, Omlor, Giese
//! 2008).
//!
//! Each clip is one mean cycle in periodic mode, resampled to the same number of samples over
//! its own period, so sample `s` of every clip is phase `s / n` of its cycle. With shared
//! sources `s_j(phase)` the model of clip `k` is
//!
//! ```text
//! x^k_i(phase) = m^k_i + sum_j w^k_ij s_j(phase - tau^k_ij)
//! ```
//!
//! which, in the Fourier domain over phase, is the single-clip model of the clips' channels
//! side by side: `X^k_i(f) = sum_j w^k_ij exp(-i 2 pi f tau^k_ij) S_j(f)`. The joint fit is
//! therefore the ordinary periodic fit of the stacked channels (every start, the alternation
//! and its guarantees), split back into one [`AnechoicModel`] per clip whose delays are in
//! that clip's seconds (`tau` in cycles times its period).

use crate::alternate::coarse_len;
use crate::error::{AnechoicError, param};
use crate::model::AnechoicModel;
use crate::params::{AnechoicParams, Mode};
use crate::problem::{ChannelScratch, Problem, State2, energies, spectral_energy};
use ndarray::{Array1, Array2, ArrayView2, s};
use primo_fourier::Complex64;
use primo_fourier::Fourier;
use std::f64::consts::TAU;

/// The result of [`AnechoicParams::fit_shared`].
#[derive(Debug, Clone, PartialEq)]
pub struct SharedFit {
    /// One model per clip, in input order: its means, weights and delays (seconds of its own
    /// period), the shared sources sampled at its frames, and its own VAF and channel VAFs.
    pub clips: Vec<AnechoicModel>,
    /// VAF over every channel of every clip.
    pub vaf: f64,
}

impl SharedFit {
    /// Number of shared sources.
    pub fn n_sources(&self) -> usize {
        self.clips.first().map_or(0, AnechoicModel::n_sources)
    }

    /// The lowest VAF of any clip.
    pub fn min_clip_vaf(&self) -> f64 {
        self.clips
            .iter()
            .map(|m| m.vaf)
            .fold(f64::INFINITY, f64::min)
    }
}

/// The shared fit with the smallest number of sources that reaches a target
/// ([`AnechoicParams::fit_shared_auto`]).
#[derive(Debug, Clone, PartialEq)]
pub struct AutoSources {
    /// The fit chosen: the first count whose every clip reaches the target, or the largest
    /// count tried when none does.
    pub fit: SharedFit,
    /// Whether the target was reached.
    pub reached: bool,
    /// The lowest clip VAF for each count tried, from 1 source up.
    pub tried: Vec<f64>,
}

impl AnechoicParams {
    /// Fit `cycles` (each `n x channels`: one mean cycle over its own period, every clip with
    /// the same `n` and the same channels) with `n_sources` sources shared by all, and
    /// weights, delays and means per clip. `period_secs[k]` is clip `k`'s period (its delays
    /// are reported in its seconds). Periodic mode only. Errors name the clip by index.
    pub fn fit_shared(
        &self,
        cycles: &[ArrayView2<f64>],
        period_secs: &[f64],
    ) -> Result<SharedFit, AnechoicError> {
        self.validate()?;
        if self.mode != Mode::Periodic {
            return Err(param(
                "mode",
                "shared sources are fitted to mean cycles: periodic mode only",
            ));
        }
        let Some(first) = cycles.first() else {
            return Err(AnechoicError::InvalidInput("no clips to fit".into()));
        };
        if period_secs.len() != cycles.len() {
            return Err(param(
                "period_secs",
                format!("{} periods for {} clips", period_secs.len(), cycles.len()),
            ));
        }
        let (n, c) = first.dim();
        for (k, x) in cycles.iter().enumerate() {
            if x.dim() != (n, c) {
                return Err(AnechoicError::InvalidInput(format!(
                    "clip {k} is {} samples x {} channels, clip 0 is {n} x {c}: every clip needs the same samples per cycle and channels",
                    x.nrows(),
                    x.ncols()
                )));
            }
            let p = period_secs[k];
            if !(p.is_finite() && p > 0.0) {
                return Err(param(
                    "period_secs",
                    format!("clip {k}'s period must be finite and > 0, got {p}"),
                ));
            }
        }
        let kn = cycles.len();
        let mut stacked = Array2::<f64>::zeros((n, kn * c));
        for (k, x) in cycles.iter().enumerate() {
            stacked.slice_mut(s![.., k * c..(k + 1) * c]).assign(x);
        }
        // One sample is 1/n of a cycle: delays come out in cycles.
        let mut params = self.clone();
        params.period_secs = Some(1.0);
        params.max_delay_secs = None;
        let joint = params.fit(stacked.view(), 1.0 / n as f64)?;
        let mut clips = Vec::with_capacity(kn);
        let (mut resid_all, mut var_all) = (0.0, 0.0);
        for (k, x) in cycles.iter().enumerate() {
            let cols = k * c..(k + 1) * c;
            let period = period_secs[k];
            let mut resid = 0.0;
            let mut var = 0.0;
            for (ci, i) in cols.clone().enumerate() {
                let col = x.column(ci);
                let v: f64 = col.iter().map(|a| (a - joint.means[i]).powi(2)).sum();
                resid += (1.0 - joint.channel_vaf[i]) * v;
                var += v;
            }
            resid_all += resid;
            var_all += var;
            clips.push(AnechoicModel {
                means: Array1::from(joint.means.slice(s![cols.clone()]).to_vec()),
                weights: joint.weights.slice(s![cols.clone(), ..]).to_owned(),
                delays_secs: joint
                    .delays_secs
                    .slice(s![cols.clone(), ..])
                    .mapv(|t| t * period),
                sources: joint.sources.clone(),
                frame_time_secs: period / n as f64,
                mode: Mode::Periodic,
                vaf: if var > 0.0 { 1.0 - resid / var } else { 1.0 },
                channel_vaf: joint.channel_vaf[cols].to_vec(),
                iterations: joint.iterations,
                converged: joint.converged,
                stop_reason: joint.stop_reason,
                last_relative_change: joint.last_relative_change,
                model_len: joint.model_len,
                source_spectra: joint.source_spectra.clone(),
                frames: n,
            });
        }
        Ok(SharedFit {
            clips,
            vaf: if var_all > 0.0 {
                1.0 - resid_all / var_all
            } else {
                1.0
            },
        })
    }

    /// [`fit_shared`](Self::fit_shared) with 1, 2, ... sources (at most `max_sources`, and
    /// no more than the channels) until every clip's VAF reaches `target_vaf`; `n_sources`
    /// of `self` is ignored.
    pub fn fit_shared_auto(
        &self,
        cycles: &[ArrayView2<f64>],
        period_secs: &[f64],
        target_vaf: f64,
        max_sources: usize,
    ) -> Result<AutoSources, AnechoicError> {
        if !(target_vaf.is_finite() && target_vaf > 0.0 && target_vaf <= 1.0) {
            return Err(param(
                "target_vaf",
                format!("must be in (0, 1], got {target_vaf}"),
            ));
        }
        if max_sources == 0 {
            return Err(param("max_sources", "must be at least 1"));
        }
        let channels = cycles.first().map_or(0, |x| x.ncols());
        let top = max_sources.min(channels.max(1));
        let mut tried = Vec::new();
        let mut params = self.clone();
        let mut last = None;
        for j in 1..=top {
            params.n_sources = j;
            let fit = params.fit_shared(cycles, period_secs)?;
            let low = fit.min_clip_vaf();
            tried.push(low);
            if low >= target_vaf {
                return Ok(AutoSources {
                    fit,
                    reached: true,
                    tried,
                });
            }
            last = Some(fit);
        }
        match last {
            Some(fit) => Ok(AutoSources {
                fit,
                reached: false,
                tried,
            }),
            None => Err(AnechoicError::InvalidInput("no clips to fit".into())),
        }
    }
}

/// Explain a mean cycle (`n x channels`) with given periodic sources (`n x sources`, sampled
/// at the same `n` phases of one cycle) held fixed: as [`AnechoicModel::fit_with_sources`]
/// for sources that come from elsewhere (a model file's SVRs). Every frequency bin below the
/// Nyquist bin is analysed.
pub fn fit_with_given_sources(
    sources: ArrayView2<f64>,
    cycle: ArrayView2<f64>,
    period_secs: f64,
    max_iterations: usize,
) -> Result<AnechoicModel, AnechoicError> {
    crate::error::check_finite(&sources)?;
    let (n, j_n) = sources.dim();
    if n < 8 || j_n == 0 {
        return Err(AnechoicError::InvalidInput(format!(
            "need at least 8 samples and one source, got {n} x {j_n}"
        )));
    }
    let mut fourier = Fourier::new(n);
    let half = (fourier.half()).min(n.saturating_sub(1) / 2).max(1);
    let spectra: Vec<Vec<Complex64>> = (0..j_n)
        .map(|j| {
            let col = sources.column(j);
            let m = col.sum() / n as f64;
            let c: Vec<f64> = col.iter().map(|v| v - m).collect();
            let mut out = vec![Complex64::new(0.0, 0.0); fourier.half()];
            fourier.forward_half(&c, &mut out);
            out.truncate(half);
            out
        })
        .collect();
    let shell = AnechoicModel {
        means: Array1::zeros(0),
        weights: Array2::zeros((0, j_n)),
        delays_secs: Array2::zeros((0, j_n)),
        sources: sources.to_owned(),
        frame_time_secs: period_secs / n as f64,
        mode: Mode::Periodic,
        vaf: 0.0,
        channel_vaf: Vec::new(),
        iterations: 0,
        converged: false,
        stop_reason: crate::params::StopReason::MaxIterations,
        last_relative_change: None,
        model_len: n,
        source_spectra: spectra,
        frames: n,
    };
    shell.fit_with_sources(cycle, period_secs, max_iterations)
}

impl AnechoicModel {
    /// Explain a new mean cycle (`n x channels`, the same `n` samples per cycle as this
    /// periodic model) with this model's sources held fixed: only means, weights and delays
    /// are fitted (the coordinate passes of the alternation, sources never updated), at most
    /// `max_iterations` passes. Delays are in seconds of `period_secs`.
    pub fn fit_with_sources(
        &self,
        cycle: ArrayView2<f64>,
        period_secs: f64,
        max_iterations: usize,
    ) -> Result<AnechoicModel, AnechoicError> {
        if self.mode != Mode::Periodic {
            return Err(param(
                "mode",
                "fixed sources are fitted in periodic mode only",
            ));
        }
        crate::error::check_finite(&cycle)?;
        let (n, channels) = cycle.dim();
        if n != self.model_len {
            return Err(AnechoicError::InvalidInput(format!(
                "the cycle has {n} samples; the sources have {}",
                self.model_len
            )));
        }
        if !(period_secs.is_finite() && period_secs > 0.0) {
            return Err(param(
                "period_secs",
                format!("must be finite and > 0, got {period_secs}"),
            ));
        }
        let j_n = self.n_sources();
        let half = self.source_spectra.first().map_or(0, Vec::len);
        let means: Vec<f64> = (0..channels)
            .map(|i| cycle.column(i).sum() / n as f64)
            .collect();
        let mut fourier = Fourier::new(n);
        let mut x: Vec<Vec<Complex64>> = (0..channels)
            .map(|i| {
                let c: Vec<f64> = cycle.column(i).iter().map(|v| v - means[i]).collect();
                let mut out = vec![Complex64::new(0.0, 0.0); fourier.half()];
                fourier.forward_half(&c, &mut out);
                out
            })
            .collect();
        x.iter_mut().for_each(|c| c.truncate(half));
        let prob = Problem {
            x: &x,
            len: n,
            half,
            n_sources: j_n,
            max_delay: (n / 2) as f64,
            periodic: true,
            omega: (1..=half).map(|f| TAU * f as f64 / n as f64).collect(),
            tau_scale: 1.0,
            x_energy: spectral_energy(&x),
        };
        let mut st = State2 {
            w: vec![vec![0.0; j_n]; channels],
            tau: vec![vec![0.0; j_n]; channels],
            s: self.source_spectra.clone(),
        };
        let m = coarse_len(n, half);
        let mut coarse = Fourier::new(m);
        let mut scratch = ChannelScratch::new(half, j_n, m);
        let e = energies(&st);
        let mut energy = prob.residual_energy(&st, &mut scratch.model);
        let mut iterations = 0;
        let mut stop = crate::params::StopReason::MaxIterations;
        let mut last_change = None;
        for it in 0..max_iterations.max(1) {
            iterations = it + 1;
            let global = it % 2 == 0;
            for i in 0..channels {
                let f = if m < n { &mut coarse } else { &mut fourier };
                prob.update_channel_coordinates(global, i, &mut st, f, &e, &mut scratch);
            }
            let next = prob.residual_energy(&st, &mut scratch.model);
            let change = (energy - next).abs() / energy.max(1e-300);
            energy = next;
            last_change = Some(change);
            if change < 1e-9 && !global {
                stop = crate::params::StopReason::Converged;
                break;
            }
        }
        let cycle_dt = period_secs / n as f64;
        let mut model = AnechoicModel {
            means: Array1::from(means),
            weights: Array2::from_shape_fn((channels, j_n), |(i, j)| st.w[i][j]),
            delays_secs: Array2::from_shape_fn((channels, j_n), |(i, j)| {
                prob.wrap(st.tau[i][j]) * cycle_dt
            }),
            sources: self.sources.clone(),
            frame_time_secs: cycle_dt,
            mode: Mode::Periodic,
            vaf: 0.0,
            channel_vaf: Vec::new(),
            iterations,
            converged: stop == crate::params::StopReason::Converged,
            stop_reason: stop,
            last_relative_change: last_change,
            model_len: n,
            source_spectra: st.s,
            frames: n,
        };
        let rec = model.reconstruct();
        let (mut resid, mut var) = (0.0, 0.0);
        for i in 0..channels {
            let (mut r, mut v) = (0.0, 0.0);
            for t in 0..n {
                r += (cycle[[t, i]] - rec[[t, i]]).powi(2);
                v += (cycle[[t, i]] - model.means[i]).powi(2);
            }
            model
                .channel_vaf
                .push(if v > 0.0 { 1.0 - r / v } else { 1.0 });
            resid += r;
            var += v;
        }
        model.vaf = if var > 0.0 { 1.0 - resid / var } else { 1.0 };
        Ok(model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two sources (a fundamental and a second harmonic); three "styles" mix them with their
    /// own weights, delays and means over their own periods.
    fn styles() -> (Vec<Array2<f64>>, Vec<f64>) {
        let n = 64;
        let src = |j: usize, p: f64| {
            if j == 0 {
                (TAU * p).sin() + 0.2 * (3.0 * TAU * p).cos()
            } else {
                (2.0 * TAU * p + 0.4).cos()
            }
        };
        let mut out = Vec::new();
        for k in 0..3 {
            let x = Array2::from_shape_fn((n, 8), |(t, i)| {
                let p = t as f64 / n as f64;
                let kf = k as f64;
                let w0 = 1.0 + 0.1 * i as f64 + 0.2 * kf;
                let w1 = 0.5 - 0.05 * i as f64 * (kf - 1.0);
                let d0 = 0.03 * i as f64 + 0.05 * kf;
                let d1 = 0.02 * (i as f64 - 3.0) - 0.04 * kf;
                0.1 * i as f64 + kf + w0 * src(0, p - d0) + w1 * src(1, p - d1)
            });
            out.push(x);
        }
        (out, vec![1.0, 1.1, 1.25])
    }

    #[test]
    fn shared_sources_explain_styles_made_from_them() {
        let (x, periods) = styles();
        let views: Vec<_> = x.iter().map(|a| a.view()).collect();
        let fit = AnechoicParams::new(2).fit_shared(&views, &periods).unwrap();
        assert_eq!(fit.clips.len(), 3);
        for (k, m) in fit.clips.iter().enumerate() {
            assert!(m.vaf > 0.995, "clip {k}: {}", m.vaf);
            // Means per clip, delays in the clip's seconds.
            assert!((m.means[0] - k as f64).abs() < 1e-9);
            assert!((m.frame_time_secs - periods[k] / 64.0).abs() < 1e-12);
            let rec = m.reconstruct();
            let err: f64 = (&rec - &x[k]).iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!(err < 0.2, "clip {k}: reconstruction error {err}");
        }
        assert_eq!(fit.n_sources(), 2);
    }

    #[test]
    fn fixed_sources_explain_a_new_style_of_the_same_sources() {
        let (x, periods) = styles();
        let views: Vec<_> = x[..2].iter().map(|a| a.view()).collect();
        let fit = AnechoicParams::new(2)
            .fit_shared(&views, &periods[..2])
            .unwrap();
        // The third style was not fitted; the shared sources still explain it.
        let m = fit.clips[0]
            .fit_with_sources(x[2].view(), periods[2], 50)
            .unwrap();
        assert!(m.vaf > 0.99, "{}", m.vaf);
        assert!((m.means[3] - (0.3 + 2.0)).abs() < 1e-9);
        // A cycle of another length is refused.
        let short = x[2].slice(s![..32, ..]).to_owned();
        let e = fit.clips[0]
            .fit_with_sources(short.view(), 1.0, 5)
            .unwrap_err();
        assert!(
            matches!(&e, AnechoicError::InvalidInput(m) if m.contains("the cycle has 32 samples")),
            "{e}"
        );
    }

    #[test]
    fn auto_picks_the_smallest_count_reaching_the_target() {
        let (x, periods) = styles();
        let views: Vec<_> = x.iter().map(|a| a.view()).collect();
        let auto = AnechoicParams::new(1)
            .fit_shared_auto(&views, &periods, 0.99, 6)
            .unwrap();
        assert!(auto.reached);
        assert_eq!(auto.fit.n_sources(), 2, "tried {:?}", auto.tried);
        assert!(auto.tried[0] < 0.99);
    }

    #[test]
    fn mismatched_clips_and_linear_mode_are_refused() {
        let (x, periods) = styles();
        let short = x[1].slice(s![..32, ..]).to_owned();
        let views = vec![x[0].view(), short.view()];
        let e = AnechoicParams::new(2)
            .fit_shared(&views, &periods[..2])
            .unwrap_err();
        assert!(e.to_string().contains("clip 1"), "{e}");
        let views: Vec<_> = x.iter().map(|a| a.view()).collect();
        let mut p = AnechoicParams::new(2);
        p.mode = Mode::Linear;
        let e = p.fit_shared(&views, &periods).unwrap_err();
        assert!(
            matches!(e, AnechoicError::InvalidParameter { name: "mode", .. }),
            "{e}"
        );
        let e = AnechoicParams::new(2)
            .fit_shared(&views, &[1.0, f64::NAN, 1.0])
            .unwrap_err();
        assert!(e.to_string().contains("clip 1"), "{e}");
    }
}
