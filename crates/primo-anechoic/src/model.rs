//! The fitted model, [`AnechoicModel`]: reconstruction and source values.

use crate::params::{Mode, StopReason};
use crate::problem::add_shifted;
use ndarray::{Array1, Array2};
use primo_fourier::Complex64;
use primo_fourier::Fourier;
use std::f64::consts::TAU;

/// A fitted anechoic mixture.
#[derive(Debug, Clone, PartialEq)]
pub struct AnechoicModel {
    /// Channel means `m_i`.
    pub means: Array1<f64>,
    /// Weights `w_ij` (`channels x sources`).
    pub weights: Array2<f64>,
    /// Delays `tau_ij` in seconds (`channels x sources`).
    pub delays_secs: Array2<f64>,
    /// Sources `s_j(t)` (`frames x sources`), unit variance, one sample per input frame.
    pub sources: Array2<f64>,
    /// Seconds between samples.
    pub frame_time_secs: f64,
    /// The mode used.
    pub mode: Mode,
    /// Variance accounted for, over all channels, in [0, 1] (can be negative for a poor fit).
    pub vaf: f64,
    /// Variance accounted for, per channel.
    pub channel_vaf: Vec<f64>,
    /// Iterations of the best start.
    pub iterations: usize,
    /// Whether the best start met its convergence criterion (`stop_reason` is
    /// [`StopReason::Converged`]).
    pub converged: bool,
    /// What ended the best start's fit.
    pub stop_reason: StopReason,
    /// The relative change of the error over the last alternating iteration (`None` when the
    /// fit ended in the joint L-BFGS refinement).
    pub last_relative_change: Option<f64>,
    /// Internal length of the circular model (frames; > frames in linear mode).
    pub(crate) model_len: usize,
    /// Source spectra, bins 1..=half of `model_len`.
    pub(crate) source_spectra: Vec<Vec<Complex64>>,
    pub(crate) frames: usize,
}

impl AnechoicModel {
    /// One sentence on what ended the fit, e.g. "stopped at the 100-iteration limit while
    /// the error still fell by 2.7e-4 of itself per iteration (the VAF by 0.00008 points):
    /// the VAF is near its final value; raise max_iterations to fit on".
    pub fn stop_summary(&self) -> String {
        self.stop_summary_for("max_iterations")
    }

    /// [`AnechoicModel::stop_summary`] naming the iteration limit as the caller's user sets
    /// it (the CLI's `--max-iterations`, the library's `max_iterations`).
    pub fn stop_summary_for(&self, limit: &str) -> String {
        let last = self
            .last_relative_change
            .map(|c| format!("; relative error change {c:.1e} in the last one"))
            .unwrap_or_default();
        match self.stop_reason {
            StopReason::Converged => {
                format!("converged after {} iterations{last}", self.iterations)
            }
            StopReason::MaxIterations => match self.last_relative_change {
                // The error is 1 - VAF of the variance: its relative change times that is
                // the VAF's change, in points of 100 %.
                Some(c) => {
                    let points = c * (1.0 - self.vaf).max(0.0) * 100.0;
                    // On the shared clips, fits gaining under 1e-3 points per iteration
                    // gained 0.01-0.05 points in all when run to the 1e-7 tolerance.
                    let state = if points < 1e-3 {
                        "the VAF is near its final value"
                    } else {
                        "the fit is still improving"
                    };
                    format!(
                        "stopped at the {}-iteration limit while the error still fell by \
                         {c:.1e} of itself per iteration (the VAF by {points:.1e} points): \
                         {state}; raise {limit} to fit on",
                        self.iterations
                    )
                }
                None => format!(
                    "stopped at the {}-iteration limit before the tolerance was met",
                    self.iterations
                ),
            },
            StopReason::SolverStopped => format!(
                "the L-BFGS refinement stopped before its tolerance, not converged ({} iterations)",
                self.iterations
            ),
        }
    }

    /// The model's reconstruction of the signals (`frames x channels`).
    pub fn reconstruct(&self) -> Array2<f64> {
        let c = self.means.len();
        let mut fourier = Fourier::new(self.model_len);
        let h = fourier.half();
        let mut out = Array2::zeros((self.frames, c));
        let mut spec = vec![Complex64::new(0.0, 0.0); h];
        let mut x = vec![0.0; self.model_len];
        for i in 0..c {
            spec.iter_mut().for_each(|v| *v = Complex64::new(0.0, 0.0));
            for (j, s) in self.source_spectra.iter().enumerate() {
                let tau = self.delays_secs[[i, j]] / self.frame_time_secs;
                let w = self.weights[[i, j]];
                add_shifted(&mut spec, s, w, tau, self.model_len);
            }
            fourier.inverse_half(&spec, &mut x);
            for t in 0..self.frames {
                out[[t, i]] = x[t] + self.means[i];
            }
        }
        out
    }

    /// Variance accounted for (the fraction of the signals' variance the model explains).
    pub fn vaf(&self) -> f64 {
        self.vaf
    }

    /// Samples of the circle the sources live on: the span in periodic mode; in linear mode
    /// the span padded by at least twice the largest delay (what [`AnechoicModel::sources_at`]
    /// is periodic with).
    pub fn circle_frames(&self) -> usize {
        self.model_len
    }

    /// Number of sources.
    pub fn n_sources(&self) -> usize {
        self.source_spectra.len()
    }

    /// Value of every source at time `t_secs` from the first frame, by trigonometric
    /// interpolation (periodic with the model length). `out.len()` must be `n_sources()`.
    pub fn sources_at(&self, t_secs: f64, out: &mut [f64]) {
        let tau = t_secs / self.frame_time_secs;
        let n = self.model_len as f64;
        for (o, s) in out.iter_mut().zip(&self.source_spectra) {
            let mut acc = 0.0;
            let rot = Complex64::from_polar(1.0, TAU * tau / n);
            let mut z = rot;
            for v in s {
                acc += 2.0 * (v * z).re;
                z *= rot;
            }
            *o = acc / n;
        }
    }
}
