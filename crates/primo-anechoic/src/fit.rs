//! The anechoic mixture fit.
//!
//! Model (after removing the channel means `m_i`):
//! `x_i(t) = sum_j w_ij s_j(t - tau_ij)`, or in the Fourier domain, for every frequency
//! `X_i(f) = sum_j w_ij exp(-i w_f tau_ij) S_j(f)`.
//!
//! The fit minimises the squared error `sum_i sum_f |X_i(f) - model_i(f)|^2` over the positive
//! frequencies (DC is the means; the Nyquist bin, negligible for motion capture, is left out),
//! which by Parseval equals the time-domain squared error. It alternates:
//!
//! 1. **Weights and delays, per channel.** For each source `j` in turn, with the other sources'
//!    contributions removed, the best single delayed copy of `s_j` is found: the
//!    cross-correlation `c(tau) = <R, shift(s_j, tau)>` at every integer lag by one inverse FFT,
//!    its best lag refined to sub-frame accuracy by Newton steps on the trigonometric
//!    interpolant, and the weight `c(tau) / |s_j|^2`. The move is kept only if it is no worse
//!    than the current delay, so each pass never increases the error. Every few iterations the
//!    delays of a channel are then refined jointly with L-BFGS (argmin) on the variable-projection
//!    objective (weights re-solved by least squares for every trial set of delays).
//! 2. **Sources, per frequency.** With weights and delays fixed the model is linear in the
//!    sources: a small complex least-squares problem `(A^H A) S(f) = A^H X(f)` per frequency,
//!    `A_ij = w_ij exp(-i w_f tau_ij)`.
//! 3. **Ambiguities.** Each source is scaled to unit variance (the scale moves into the
//!    weights); at the end sources are ordered by variance explained, shifted so that their
//!    delays have a weighted (circular) mean of zero, and signed so that their largest weight is
//!    positive. Results are bit-for-bit reproducible for the same input and seed.
//!
//! The iteration stops when the relative change of the error falls below `tolerance`.
//! Initialisation is PCA (the fit then starts at PCA's error and can only improve on it);
//! seeded restarts start from PCA with random delays and a random rotation of the sources.
//! This is a local method: with delays up to a third of the period it can stop in a local
//! minimum. [`Init::ChannelStarts`] is the thorough (and much slower) search for that case:
//! starts from ranked channel sets, an exact joint grid search over each channel's delays, and
//! source hops (module `starts` explains it).
//!
//! *Periodic* mode treats the signals as one period of a periodic signal (an integer number of
//! cycles: circular shifts). *Linear* mode zero-pads to at least `frames + 2 max_delay` and
//! bounds the delays, so shifts are linear within the clip (an approximation: the padding's
//! zeros are fitted too).

use crate::error::{AnechoicError, check_finite, param};
use crate::fourier::Fourier;
use crate::pca::covariance_eigen;
use crate::starts::{ChannelSimilarity, binomial, for_each_combination};
use argmin::core::{Executor, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use ndarray::{Array1, Array2, ArrayView2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rustfft::num_complex::Complex64;
use std::f64::consts::TAU;

/// Periodic (circular shifts) or linear (zero-padded, bounded delays).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The signals span whole cycles; shifts wrap around.
    Periodic,
    /// Non-periodic signals; shifts are linear, bounded by `max_delay_secs`.
    Linear,
}

/// How to start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Init {
    /// PCA components, zero delays (the default; the fit never ends below PCA).
    Pca,
    /// Channel medoids: the `n_sources` channels that best explain all others as single
    /// delayed copies (max-over-lag correlation); each source starts as the delay-aligned
    /// average of the channels its medoid explains best.
    Medoids,
    /// Both a PCA start and a greedy start, raced for 20 iterations; the better one is run
    /// to the end (the default).
    Auto,
    /// One source at a time: fit one source from PCA, then add each next source from the
    /// first principal component of the residual and refit all of them.
    Greedy,
    /// Power spectra: `|X_i(f)|^2 ~ sum_j w_ij^2 |S_j(f)|^2` factorised by non-negative matrix
    /// factorisation gives `|w_ij|` and `|S_j(f)|`; phases and signs are taken from PCA.
    PowerSpectrum,
    /// The thorough search for large delays (source file `starts.rs` explains it): the
    /// `candidates` best-ranked sets of `n_sources` channels each start a fit whose sources
    /// are those channels; each fit alternates an exact grid search over all delays of every
    /// channel jointly with the joint L-BFGS refinement, then hops by re-seeding sources from
    /// the residual. The default fit ([`Init::Auto`]) runs too and the better one is kept, so
    /// the result is never worse than the default. Slow: 8-75 s on the shared clips where
    /// the default takes 0.03-0.2 s (BENCHMARKS.md). The delay grid covers one period
    /// ([`AnechoicParams::period_secs`], or detected).
    ChannelStarts {
        /// How many channel sets to start from (at least 1).
        candidates: usize,
    },
}

/// Hyper-parameters, checked by [`AnechoicParams::validate`] before fitting.
#[derive(Debug, Clone, PartialEq)]
pub struct AnechoicParams {
    /// Number of sources.
    pub n_sources: usize,
    /// Most alternating iterations per start.
    pub max_iterations: usize,
    /// Stop when the relative change of the error is below this.
    pub tolerance: f64,
    /// Largest delay magnitude, seconds (`None`: half the span in periodic mode, a quarter of
    /// the span in linear mode).
    pub max_delay_secs: Option<f64>,
    /// Periodic or linear.
    pub mode: Mode,
    /// Seed of the restarts.
    pub seed: u64,
    /// Initialisation of the first start.
    pub init: Init,
    /// Additional seeded starts (the best fit is kept): a random rotation of the PCA sources.
    pub restarts: usize,
    /// Random initial delays of the restarts, as a fraction of half the largest delay (0: none).
    pub restart_delay_spread: f64,
    /// After the first 20 iterations (which all search), search each delay over all lags every
    /// this many iterations (local Newton refinement in between).
    pub search_every: usize,
    /// Alternating iterations before the joint optimisation of all weights and delays.
    pub warm_iterations: usize,
    /// L-BFGS iterations of the joint optimisation (0: alternation only).
    pub global_iterations: usize,
    /// Fraction of the signal energy the analysed frequency band must keep (bins above it are
    /// left out of the fit; their energy counts as unexplained).
    pub band_energy: f64,
    /// The signals' period, seconds, when known (periodic mode over several whole cycles).
    /// Used by [`Init::ChannelStarts`]: delays repeat every period, so its delay grid need
    /// only cover one period. `None`: in periodic mode the period is detected
    /// ([`detect_period`](crate::detect_period)) and used when the span is close to two or
    /// more whole cycles, else the grid covers the whole span; `+-max_delay_secs` in linear
    /// mode.
    pub period_secs: Option<f64>,
}

impl AnechoicParams {
    /// Defaults: 200 iterations, tolerance 1e-7, periodic, PCA start, 2 restarts, seed 1,
    /// joint refinement every 5 iterations.
    ///
    /// ```
    /// let p = primo_anechoic::AnechoicParams::new(3);
    /// assert!(p.validate().is_ok());
    /// assert!(primo_anechoic::AnechoicParams::new(0).validate().is_err());
    /// ```
    pub fn new(n_sources: usize) -> AnechoicParams {
        AnechoicParams {
            n_sources,
            max_iterations: 100,
            tolerance: 1e-7,
            max_delay_secs: None,
            mode: Mode::Periodic,
            seed: 1,
            init: Init::Auto,
            restarts: 0,
            restart_delay_spread: 0.0,
            warm_iterations: 30,
            search_every: 2,
            global_iterations: 0,
            band_energy: 0.9999,
            period_secs: None,
        }
    }

    /// Check the hyper-parameters on their own.
    pub fn validate(&self) -> Result<(), AnechoicError> {
        if self.n_sources == 0 {
            return Err(param("n_sources", "must be at least 1"));
        }
        if self.max_iterations == 0 {
            return Err(param("max_iterations", "must be at least 1"));
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(param(
                "tolerance",
                format!("must be > 0, got {}", self.tolerance),
            ));
        }
        if !(self.band_energy > 0.0 && self.band_energy <= 1.0) {
            return Err(param(
                "band_energy",
                format!("must be in (0, 1], got {}", self.band_energy),
            ));
        }
        if let Some(d) = self.max_delay_secs
            && !(d.is_finite() && d >= 0.0)
        {
            return Err(param(
                "max_delay_secs",
                format!("must be finite and >= 0, got {d}"),
            ));
        }
        if let Some(p) = self.period_secs
            && !(p.is_finite() && p > 0.0)
        {
            return Err(param(
                "period_secs",
                format!("must be finite and > 0, got {p}"),
            ));
        }
        if let Init::ChannelStarts { candidates: 0 } = self.init {
            return Err(param("init", "ChannelStarts needs at least 1 candidate"));
        }
        Ok(())
    }

    /// Fit the model to `signals` (`frames x channels`) sampled every `frame_time_secs`.
    pub fn fit(
        &self,
        signals: ArrayView2<f64>,
        frame_time_secs: f64,
    ) -> Result<AnechoicModel, AnechoicError> {
        fit(self, signals, frame_time_secs)
    }
}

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
    /// Whether the best start met the tolerance (else it hit `max_iterations`).
    pub converged: bool,
    /// Internal length of the circular model (frames; > frames in linear mode).
    pub(crate) model_len: usize,
    /// Source spectra, bins 1..=half of `model_len`.
    pub(crate) source_spectra: Vec<Vec<Complex64>>,
    pub(crate) frames: usize,
}

impl AnechoicModel {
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

/// `spec += w * exp(-i w_f tau) * s` for bins 1..=half.
pub(crate) fn add_shifted(spec: &mut [Complex64], s: &[Complex64], w: f64, tau: f64, len: usize) {
    let rot = Complex64::from_polar(1.0, -TAU * tau / len as f64);
    // Four interleaved phasor chains (bins f, f+1, f+2, f+3 advance by rot^4): the products
    // no longer wait on each other.
    let (r2, r4) = (rot * rot, rot * rot * rot * rot);
    let mut z = [rot * w, r2 * w, r2 * rot * w, r4 * w];
    let n = spec.len().min(s.len());
    let mut ochunks = spec[..n].chunks_exact_mut(4);
    let mut schunks = s[..n].chunks_exact(4);
    for (o, v) in (&mut ochunks).zip(&mut schunks) {
        for k in 0..4 {
            o[k] += z[k] * v[k];
            z[k] *= r4;
        }
    }
    for (k, (o, v)) in ochunks
        .into_remainder()
        .iter_mut()
        .zip(schunks.remainder())
        .enumerate()
    {
        *o += z[k] * v;
    }
}

/// `<a, b> = sum_f 2 Re(a_f conj(b_f))`.
pub(crate) fn inner(a: &[Complex64], b: &[Complex64]) -> f64 {
    2.0 * a
        .iter()
        .zip(b)
        .map(|(x, y)| x.re * y.re + x.im * y.im)
        .sum::<f64>()
}

#[derive(Clone)]
pub(crate) struct State2 {
    pub w: Vec<Vec<f64>>,       // [channel][source]
    pub tau: Vec<Vec<f64>>,     // [channel][source], samples
    pub s: Vec<Vec<Complex64>>, // [source][bin]
}

/// Work buffers of [`Problem::update_channel_coordinates`], sized once per run.
struct ChannelScratch {
    /// One channel's model (bins 1..=half).
    model: Vec<Complex64>,
    /// Its residual with one source's term added back.
    partial: Vec<Complex64>,
    /// `partial * conj(source)`, whose inverse FFT is the cross-correlation.
    p: Vec<Complex64>,
    /// The cross-correlation on the search grid.
    corr: Vec<f64>,
    /// Each source's term in the model.
    terms: Vec<Vec<Complex64>>,
    /// A source's new term.
    fresh: Vec<Complex64>,
}

impl ChannelScratch {
    fn new(half: usize, n_sources: usize, corr_len: usize) -> ChannelScratch {
        let zero = vec![Complex64::new(0.0, 0.0); half];
        ChannelScratch {
            model: zero.clone(),
            partial: zero.clone(),
            p: zero.clone(),
            corr: vec![0.0; corr_len],
            terms: vec![zero.clone(); n_sources],
            fresh: zero,
        }
    }
}

pub(crate) struct Problem<'a> {
    pub x: &'a [Vec<Complex64>],
    pub len: usize,
    pub half: usize,
    pub n_sources: usize,
    pub max_delay: f64,
    pub periodic: bool,
    /// omega_f = 2 pi f / len for bins 1..=half.
    pub omega: Vec<f64>,
    /// Delay scaling for the joint optimiser (energy-weighted mean frequency).
    pub tau_scale: f64,
    /// `2 sum_i sum_f |x_if|^2`: the residual energy of a zero model.
    pub x_energy: f64,
}

/// `2 sum_i sum_f |x_if|^2` (the convention of [`Problem::residual_energy`]).
pub(crate) fn spectral_energy(x: &[Vec<Complex64>]) -> f64 {
    2.0 * x.iter().flatten().map(|v| v.norm_sqr()).sum::<f64>()
}

impl Problem<'_> {
    /// The joint L-BFGS objective over every weight and delay.
    fn global_objective(&self) -> crate::joint::GlobalObjective<'_> {
        crate::joint::GlobalObjective::new(
            self.x,
            &self.omega,
            self.len,
            self.n_sources,
            self.tau_scale,
            if self.periodic {
                None
            } else {
                Some(self.max_delay)
            },
        )
    }

    pub(crate) fn residual_energy(&self, st: &State2, model: &mut [Complex64]) -> f64 {
        let mut e = 0.0;
        for (i, xi) in self.x.iter().enumerate() {
            model.iter_mut().for_each(|v| *v = Complex64::new(0.0, 0.0));
            for j in 0..self.n_sources {
                add_shifted(model, &st.s[j], st.w[i][j], st.tau[i][j], self.len);
            }
            e += 2.0
                * xi.iter()
                    .zip(model.iter())
                    .map(|(a, b)| (a - b).norm_sqr())
                    .sum::<f64>();
        }
        e
    }

    fn wrap(&self, tau: f64) -> f64 {
        if self.periodic {
            let n = self.len as f64;
            tau - n * (tau / n).round()
        } else {
            tau
        }
    }

    /// `c(tau)`, `c'(tau)`, `c''(tau)` for `p_f = R_f conj(S_f)`.
    fn corr_derivs(&self, p: &[Complex64], tau: f64) -> (f64, f64, f64) {
        let rot = Complex64::from_polar(1.0, TAU * tau / self.len as f64);
        // Four interleaved phasor chains and partial sums (see `add_shifted`).
        let (r2, r4) = (rot * rot, rot * rot * rot * rot);
        let mut z = [rot, r2, r2 * rot, r4];
        let (mut c0, mut c1, mut c2) = ([0.0; 4], [0.0; 4], [0.0; 4]);
        let n = p.len().min(self.omega.len());
        let mut pchunks = p[..n].chunks_exact(4);
        let mut wchunks = self.omega[..n].chunks_exact(4);
        for (pf, w) in (&mut pchunks).zip(&mut wchunks) {
            for k in 0..4 {
                let v = pf[k] * z[k];
                c0[k] += v.re;
                c1[k] -= w[k] * v.im;
                c2[k] -= w[k] * w[k] * v.re;
                z[k] *= r4;
            }
        }
        for (k, (pf, w)) in pchunks
            .remainder()
            .iter()
            .zip(wchunks.remainder())
            .enumerate()
        {
            let v = pf * z[k];
            c0[k] += v.re;
            c1[k] -= w * v.im;
            c2[k] -= w * w * v.re;
        }
        let sum = |a: [f64; 4]| (a[0] + a[1]) + (a[2] + a[3]);
        (2.0 * sum(c0), 2.0 * sum(c1), 2.0 * sum(c2))
    }

    /// Coordinate pass over the sources of channel `i` (`scratch.model` ends up holding
    /// channel i's model). With `global`, each delay is first searched over all lags (coarse
    /// FFT grid), else only refined locally.
    fn update_channel_coordinates(
        &self,
        global: bool,
        i: usize,
        st: &mut State2,
        fourier: &mut Fourier,
        energies: &[f64],
        scratch: &mut ChannelScratch,
    ) {
        let ChannelScratch {
            model,
            partial,
            p,
            corr,
            terms,
            fresh,
        } = scratch;
        let xi = &self.x[i];
        // Each source's term for this channel, and their sum.
        let zero = Complex64::new(0.0, 0.0);
        for (j, t) in terms.iter_mut().enumerate() {
            t.iter_mut().for_each(|v| *v = zero);
            add_shifted(t, &st.s[j], st.w[i][j], st.tau[i][j], self.len);
        }
        model.iter_mut().for_each(|v| *v = zero);
        for t in terms.iter() {
            for (m, v) in model.iter_mut().zip(t) {
                *m += v;
            }
        }
        for j in 0..self.n_sources {
            if energies[j] <= 0.0 {
                continue;
            }
            // Partial residual with source j's contribution added back.
            for (((r, x), m), t) in partial.iter_mut().zip(xi).zip(model.iter()).zip(&terms[j]) {
                *r = x - m + t;
            }
            for ((pf, r), s) in p.iter_mut().zip(partial.iter()).zip(&st.s[j]) {
                *pf = r * s.conj();
            }
            let n = self.len;
            let maxd = self.max_delay.min((n / 2) as f64);
            let mut tau = st.tau[i][j];
            if global {
                // c(tau) on a grid of `m` lags over the whole period: c is band-limited to
                // `half` bins, so a grid of >= 4 samples per period of the highest frequency
                // finds its peaks, and Newton steps refine them.
                fourier.correlate(p, corr);
                let m = fourier.len;
                let spacing = n as f64 / m as f64;
                let mut best = (f64::NEG_INFINITY, tau);
                for (k, &c) in corr.iter().take(m).enumerate() {
                    let t = if k <= m / 2 {
                        k as f64 * spacing
                    } else {
                        (k as f64 - m as f64) * spacing
                    };
                    if t.abs() <= maxd && c.abs() > best.0 {
                        best = (c.abs(), t);
                    }
                }
                tau = best.1;
            }
            // Newton steps on c(tau) towards the extremum of the sign of c at the start.
            let old_tau = st.tau[i][j];
            let (mut c, mut c1, mut c2) = self.corr_derivs(p, tau);
            let sign = c.signum();
            let max_step = (n as f64 / fourier.len as f64).max(1.0);
            for _ in 0..3 {
                if sign * c2 >= 0.0 {
                    break;
                }
                let step = (-c1 / c2).clamp(-max_step, max_step);
                if (tau + step).abs() > maxd || step.abs() < 1e-7 {
                    break;
                }
                tau += step;
                (c, c1, c2) = self.corr_derivs(p, tau);
            }
            let w_old = st.w[i][j];
            let c_old = if !(global || tau != old_tau) {
                c
            } else if w_old != 0.0 {
                // c(old tau) = <partial, old term> / old weight: no phasor sweep needed.
                inner(partial, &terms[j]) / w_old
            } else {
                self.corr_derivs(p, old_tau).0
            };
            let (tau, c) = if c.abs() >= c_old.abs() {
                (tau, c)
            } else {
                (old_tau, c_old)
            };
            let w = c / energies[j];
            st.w[i][j] = w;
            st.tau[i][j] = self.wrap(tau);
            // model += new term - old term.
            fresh.iter_mut().for_each(|v| *v = zero);
            add_shifted(fresh, &st.s[j], w, st.tau[i][j], self.len);
            for ((m, new), old) in model.iter_mut().zip(fresh.iter()).zip(&terms[j]) {
                *m += new - old;
            }
            std::mem::swap(&mut terms[j], fresh);
        }
    }

    /// Least-squares sources per frequency; returns the residual energy afterwards (as
    /// [`Problem::residual_energy`] would compute it, without rebuilding the model).
    pub(crate) fn update_sources(&self, st: &mut State2) -> f64 {
        let j_n = self.n_sources;
        let h = self.half;
        let mut aha = vec![Complex64::new(0.0, 0.0); h * j_n * j_n];
        let mut ahx = vec![Complex64::new(0.0, 0.0); h * j_n];
        let mut rot = vec![Complex64::new(0.0, 0.0); j_n];
        let mut z = vec![Complex64::new(0.0, 0.0); j_n];
        // A^H A is Hermitian and its diagonal, sum_i w_ij^2, is the same in every bin: only
        // the upper triangle is accumulated per bin.
        let mut diag = vec![0.0; j_n];
        for (i, xi) in self.x.iter().enumerate() {
            for j in 0..j_n {
                rot[j] = Complex64::from_polar(1.0, -TAU * st.tau[i][j] / self.len as f64);
                z[j] = rot[j] * st.w[i][j];
                diag[j] += st.w[i][j] * st.w[i][j];
            }
            for f in 0..h {
                let base = f * j_n * j_n;
                for a in 0..j_n {
                    let ca = z[a].conj();
                    ahx[f * j_n + a] += ca * xi[f];
                    for b in a + 1..j_n {
                        aha[base + a * j_n + b] += ca * z[b];
                    }
                }
                for j in 0..j_n {
                    z[j] *= rot[j];
                }
            }
        }
        for f in 0..h {
            let base = f * j_n * j_n;
            for a in 0..j_n {
                aha[base + a * j_n + a] = Complex64::new(diag[a], 0.0);
                for b in a + 1..j_n {
                    aha[base + b * j_n + a] = aha[base + a * j_n + b].conj();
                }
            }
        }
        let mut m = vec![Complex64::new(0.0, 0.0); j_n * j_n];
        let mut rhs = vec![Complex64::new(0.0, 0.0); j_n];
        for f in 0..h {
            m.copy_from_slice(&aha[f * j_n * j_n..(f + 1) * j_n * j_n]);
            rhs.copy_from_slice(&ahx[f * j_n..(f + 1) * j_n]);
            let trace: f64 = (0..j_n).map(|a| m[a * j_n + a].re).sum();
            let ridge = 1e-12 * trace.max(1e-300) / j_n as f64;
            for a in 0..j_n {
                m[a * j_n + a] += ridge;
            }
            if solve_complex(&mut m, &mut rhs, j_n) {
                for j in 0..j_n {
                    st.s[j][f] = rhs[j];
                }
            }
        }
        // Residual energy of the new sources from the same normal equations:
        // |x_f - A_f s_f|^2 = |x_f|^2 - 2 Re(s_f^H A_f^H x_f) + s_f^H A_f^H A_f s_f.
        let mut e = self.x_energy;
        for f in 0..h {
            let base = f * j_n * j_n;
            let mut quad = 0.0;
            let mut lin = 0.0;
            for a in 0..j_n {
                let sa = st.s[a][f];
                lin += (sa.conj() * ahx[f * j_n + a]).re;
                for b in 0..j_n {
                    quad += (sa.conj() * aha[base + a * j_n + b] * st.s[b][f]).re;
                }
            }
            e += 2.0 * (quad - 2.0 * lin);
        }
        e.max(0.0)
    }
}

/// Solve `m x = rhs` in place (Gaussian elimination with partial pivoting); false if singular.
pub(crate) fn solve_complex(m: &mut [Complex64], rhs: &mut [Complex64], n: usize) -> bool {
    for col in 0..n {
        let (piv, mag) = (col..n)
            .map(|r| (r, m[r * n + col].norm()))
            .fold((col, -1.0), |a, b| if b.1 > a.1 { b } else { a });
        if mag <= 1e-300 {
            return false;
        }
        if piv != col {
            for k in 0..n {
                m.swap(col * n + k, piv * n + k);
            }
            rhs.swap(col, piv);
        }
        let d = m[col * n + col];
        for r in col + 1..n {
            let factor = m[r * n + col] / d;
            if factor.norm() == 0.0 {
                continue;
            }
            for k in col..n {
                let v = m[col * n + k];
                m[r * n + k] -= factor * v;
            }
            let v = rhs[col];
            rhs[r] -= factor * v;
        }
    }
    for col in (0..n).rev() {
        let mut acc = rhs[col];
        for k in col + 1..n {
            acc -= m[col * n + k] * rhs[k];
        }
        rhs[col] = acc / m[col * n + col];
    }
    rhs.iter().all(|v| v.re.is_finite() && v.im.is_finite())
}

fn energies(st: &State2) -> Vec<f64> {
    st.s.iter().map(|s| inner(s, s)).collect()
}

/// Scale each source to unit variance (time domain), moving the scale into the weights.
pub(crate) fn normalise_scale(st: &mut State2, len: usize) {
    for (j, e) in energies(st).iter().enumerate() {
        let var = e / (len as f64 * len as f64);
        if var > 0.0 {
            let sd = var.sqrt();
            st.s[j].iter_mut().for_each(|v| *v /= sd);
            st.w.iter_mut().for_each(|w| w[j] *= sd);
        }
    }
}

struct RunResult {
    st: State2,
    energy: f64,
    iterations: usize,
    converged: bool,
}

/// Least L-BFGS iterations that finish the best of [`Init::ChannelStarts`].
const CHANNEL_START_FINISH: usize = 300;

/// Iterations for which `Init::Auto` runs both starts before finishing the better one.
const AUTO_RACE_ITERATIONS: usize = 20;

fn run(
    prob: &Problem,
    mut st: State2,
    params: &AnechoicParams,
    fourier: &mut Fourier,
) -> RunResult {
    // Coarse correlation grid: >= 4 samples per period of the highest analysed frequency.
    let m = coarse_len(prob.len, prob.half);
    let mut coarse_owned = if m < prob.len {
        Some(Fourier::new(m))
    } else {
        None
    };
    let coarse: &mut Fourier = match coarse_owned.as_mut() {
        Some(c) => c,
        None => fourier,
    };
    let mut scratch = ChannelScratch::new(prob.half, prob.n_sources, coarse.len);
    normalise_scale(&mut st, prob.len);
    let mut energy = prob.residual_energy(&st, &mut scratch.model);
    let mut iterations = 0;
    let mut converged = false;
    let als_iterations = if params.global_iterations > 0 {
        params.warm_iterations.min(params.max_iterations)
    } else {
        params.max_iterations
    };
    for it in 0..als_iterations {
        iterations = it + 1;
        let e = energies(&st);
        let global = it % params.search_every.max(1) == 0;
        for i in 0..prob.x.len() {
            prob.update_channel_coordinates(global, i, &mut st, coarse, &e, &mut scratch);
        }
        // (The scale normalisation leaves the model, so the residual, unchanged.)
        let next = prob.update_sources(&mut st);
        normalise_scale(&mut st, prob.len);
        let change = (energy - next).abs() / energy.max(1e-300);
        energy = next;
        if change < params.tolerance {
            converged = true;
            break;
        }
    }
    // Joint L-BFGS over every weight and delay (sources by variable projection).
    if params.global_iterations > 0
        && let Some((n, done)) = polish(prob, &mut st, params.global_iterations, params.tolerance)
    {
        iterations += n;
        converged = done;
    }
    energy = energy.min(prob.residual_energy(&st, &mut scratch.model));
    RunResult {
        st,
        energy,
        iterations,
        converged,
    }
}

/// Joint L-BFGS over every weight and delay (sources by variable projection) for at most
/// `max_iterations`; the result replaces `st` only if it is better (and within the delay
/// bound in linear mode). Returns the iterations taken and whether it converged (`None` if
/// the solver could not run).
pub(crate) fn polish(
    prob: &Problem,
    st: &mut State2,
    max_iterations: usize,
    tolerance: f64,
) -> Option<(usize, bool)> {
    let obj = prob.global_objective();
    let start = obj.pack(&st.w, &st.tau);
    let (e0, _, _) = obj.evaluate(&start);
    let solver = LBFGS::new(MoreThuenteLineSearch::new(), 10)
        .with_tolerance_cost(tolerance * 1e-3 * e0)
        .and_then(|s| s.with_tolerance_grad(0.0))
        .ok()?;
    let res = Executor::new(obj, solver)
        .configure(|s| s.param(start.clone()).max_iters(max_iterations as u64))
        .run()
        .ok()?;
    let best = res.state.get_best_param()?;
    let iterations = res.state.get_iter() as usize;
    let converged = !matches!(
        res.state.get_termination_reason(),
        Some(argmin::core::TerminationReason::MaxItersReached) | None
    );
    let obj = prob.global_objective();
    let (e1, _, s1) = obj.evaluate(best);
    let (w1, tau1) = obj.unpack(best);
    let in_bounds = prob.periodic
        || tau1
            .iter()
            .flatten()
            .all(|t| t.abs() <= prob.max_delay + 1e-6);
    if e1 < e0 && in_bounds && e1.is_finite() {
        st.w = w1;
        st.tau = tau1
            .iter()
            .map(|r| r.iter().map(|&t| prob.wrap(t)).collect())
            .collect();
        st.s = s1;
        normalise_scale(st, prob.len);
    }
    Some((iterations, converged))
}

/// Medoid start (see [`Init::Medoids`]).
fn medoid_state(prob: &Problem, fourier: &mut Fourier) -> State2 {
    let c = prob.x.len();
    let jn = prob.n_sources;
    let n = prob.len;
    let sim = ChannelSimilarity::new(prob, fourier);
    let (rho, lag, energy) = (&sim.rho, &sim.lag, &sim.energy);
    // Choose medoids maximising sum_i max_j rho(m_j, i)^2 * energy_i.
    let mut medoids: Vec<usize> = Vec::new();
    if binomial(c, jn) <= 50_000.0 {
        let mut best = (f64::NEG_INFINITY, Vec::new());
        for_each_combination(c, jn, |idx| {
            let sc = sim.score(idx);
            if sc > best.0 {
                best = (sc, idx.to_vec());
            }
        });
        medoids = best.1;
    } else {
        for _ in 0..jn {
            let next = (0..c)
                .filter(|i| !medoids.contains(i))
                .map(|i| {
                    let mut t = medoids.clone();
                    t.push(i);
                    (sim.score(&t), i)
                })
                .fold((f64::NEG_INFINITY, 0), |a, b| if b.0 > a.0 { b } else { a });
            medoids.push(next.1);
        }
    }
    // Sources: aligned averages of each medoid's members (weighted by signed correlation).
    let mut s = vec![vec![Complex64::new(0.0, 0.0); prob.half]; jn];
    for i in 0..c {
        let (j, _) = medoids
            .iter()
            .enumerate()
            .map(|(j, &m)| (j, rho[m][i].abs()))
            .fold((0, -1.0), |a, b| if b.1 > a.1 { b } else { a });
        let m = medoids[j];
        // x_i ~ r shift(x_m, lag) => shift(x_i, -lag) / r ~ x_m
        let r = rho[m][i];
        let scale = r.abs() * r.signum() / energy[i].sqrt();
        add_shifted(&mut s[j], &prob.x[i], scale, -lag[m][i], n);
    }
    let w = vec![vec![0.0; jn]; c];
    let tau = vec![vec![0.0; jn]; c];
    let mut st = State2 { w, tau, s };
    // Weights and delays for these sources by the coordinate search.
    let e = energies(&st);
    let mut scratch = ChannelScratch::new(prob.half, jn, n);
    for _ in 0..2 {
        for i in 0..c {
            prob.update_channel_coordinates(true, i, &mut st, fourier, &e, &mut scratch);
        }
    }
    st
}

/// Greedy start: one source, then one more from the residual's first principal component.
fn greedy(
    prob: &Problem,
    params: &AnechoicParams,
    fourier: &mut Fourier,
    pca_w: &[Vec<f64>],
    pca_s: &[Vec<Complex64>],
) -> RunResult {
    let c = prob.x.len();
    let h = prob.half;
    let mut st = State2 {
        w: pca_w.iter().map(|r| vec![r[0]]).collect(),
        tau: vec![vec![0.0]; c],
        s: vec![pca_s[0].clone()],
    };
    let mut result = None;
    for k in 1..=prob.n_sources {
        let sub = Problem {
            x: prob.x,
            len: prob.len,
            half: prob.half,
            n_sources: k,
            max_delay: prob.max_delay,
            periodic: prob.periodic,
            omega: prob.omega.clone(),
            tau_scale: prob.tau_scale,
            x_energy: prob.x_energy,
        };
        // Intermediate stages only make a starting point: a third of the iterations.
        let r = if k == prob.n_sources {
            run(&sub, st, params, fourier)
        } else {
            let mut quick = params.clone();
            quick.max_iterations = (params.max_iterations / 3).max(1);
            quick.global_iterations = 0;
            run(&sub, st, &quick, fourier)
        };
        if k == prob.n_sources {
            result = Some(r);
            break;
        }
        st = r.st;
        // Residual spectra and their first principal direction.
        let mut resid: Vec<Vec<Complex64>> = prob.x.to_vec();
        for (i, ri) in resid.iter_mut().enumerate() {
            for j in 0..k {
                add_shifted(ri, &st.s[j], -st.w[i][j], st.tau[i][j], prob.len);
            }
        }
        let mut cov = nalgebra::DMatrix::<f64>::zeros(c, c);
        for a in 0..c {
            for b in a..c {
                let v = inner(&resid[a], &resid[b]);
                cov[(a, b)] = v;
                cov[(b, a)] = v;
            }
        }
        let eig = nalgebra::SymmetricEigen::new(cov);
        let imax = eig.eigenvalues.imax();
        let v: Vec<f64> = eig.eigenvectors.column(imax).iter().copied().collect();
        let mut snew = vec![Complex64::new(0.0, 0.0); h];
        for (i, ri) in resid.iter().enumerate() {
            for (o, x) in snew.iter_mut().zip(ri) {
                *o += x * v[i];
            }
        }
        for i in 0..c {
            st.w[i].push(v[i]);
            st.tau[i].push(0.0);
        }
        st.s.push(snew);
    }
    result.unwrap_or_else(|| RunResult {
        st: State2 {
            w: Vec::new(),
            tau: Vec::new(),
            s: Vec::new(),
        },
        energy: f64::INFINITY,
        iterations: 0,
        converged: false,
    })
}

/// Non-negative factorisation `P ~ U V` (multiplicative updates), `P`: channels x bins.
fn nmf(
    p: &[Vec<f64>],
    k: usize,
    iters: usize,
    init_u: &[Vec<f64>],
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let c = p.len();
    let h = p[0].len();
    let mut u: Vec<Vec<f64>> = init_u.to_vec();
    let mut v = vec![vec![1.0; h]; k];
    for f in 0..h {
        for j in 0..k {
            v[j][f] = (0..c).map(|i| u[i][j] * p[i][f]).sum::<f64>().max(1e-12);
        }
    }
    let eps = 1e-300;
    for _ in 0..iters {
        // V <- V .* (U^T P) ./ (U^T U V)
        let utu: Vec<Vec<f64>> = (0..k)
            .map(|a| {
                (0..k)
                    .map(|b| (0..c).map(|i| u[i][a] * u[i][b]).sum())
                    .collect()
            })
            .collect();
        for f in 0..h {
            for j in 0..k {
                let num: f64 = (0..c).map(|i| u[i][j] * p[i][f]).sum();
                let den: f64 = (0..k).map(|b| utu[j][b] * v[b][f]).sum();
                v[j][f] *= num / (den + eps);
            }
        }
        // U <- U .* (P V^T) ./ (U V V^T)
        let vvt: Vec<Vec<f64>> = (0..k)
            .map(|a| {
                (0..k)
                    .map(|b| (0..h).map(|f| v[a][f] * v[b][f]).sum())
                    .collect()
            })
            .collect();
        for i in 0..c {
            for j in 0..k {
                let num: f64 = (0..h).map(|f| p[i][f] * v[j][f]).sum();
                let den: f64 = (0..k).map(|b| u[i][b] * vvt[b][j]).sum();
                u[i][j] *= num / (den + eps);
            }
        }
    }
    (u, v)
}

fn fit(
    params: &AnechoicParams,
    signals: ArrayView2<f64>,
    frame_time_secs: f64,
) -> Result<AnechoicModel, AnechoicError> {
    params.validate()?;
    if !(frame_time_secs.is_finite() && frame_time_secs > 0.0) {
        return Err(param(
            "frame_time_secs",
            format!("must be > 0, got {frame_time_secs}"),
        ));
    }
    check_finite(&signals)?;
    let (frames, channels) = signals.dim();
    if frames < 8 {
        return Err(AnechoicError::InvalidInput(format!(
            "need at least 8 frames, got {frames}"
        )));
    }
    let j_n = params.n_sources;
    if j_n > channels {
        return Err(param(
            "n_sources",
            format!(
                "{j_n} sources for {channels} channels: there must be no more sources than channels"
            ),
        ));
    }
    let means: Vec<f64> = (0..channels)
        .map(|i| signals.column(i).sum() / frames as f64)
        .collect();
    let centred: Vec<Vec<f64>> = (0..channels)
        .map(|i| signals.column(i).iter().map(|v| v - means[i]).collect())
        .collect();
    let total_var: f64 = centred.iter().flat_map(|c| c.iter()).map(|v| v * v).sum();
    if total_var <= 1e-300 {
        return Err(AnechoicError::InvalidInput(
            "the signals have zero variance".into(),
        ));
    }
    let periodic = params.mode == Mode::Periodic;
    let max_delay_frames = match params.max_delay_secs {
        Some(d) => d / frame_time_secs,
        None => {
            if periodic {
                (frames / 2) as f64
            } else {
                frames as f64 / 4.0
            }
        }
    };
    let len = if periodic {
        frames
    } else {
        let min = frames + 2 * max_delay_frames.ceil() as usize;
        good_fft_len(min)
    };
    if len < 8 {
        return Err(AnechoicError::InvalidInput(format!(
            "need at least 8 frames, got {frames}"
        )));
    }
    let mut fourier = Fourier::new(len);
    let full_half = fourier.half();
    let mut x: Vec<Vec<Complex64>> = centred
        .iter()
        .map(|c| {
            let mut out = vec![Complex64::new(0.0, 0.0); full_half];
            fourier.forward_half(c, &mut out);
            out
        })
        .collect();
    // Keep the band that holds `band_energy` of the energy (mocap is smooth: most bins above
    // ~10 Hz hold noise only).
    let bin_energy: Vec<f64> = (0..full_half)
        .map(|f| x.iter().map(|c| c[f].norm_sqr()).sum())
        .collect();
    let total_energy: f64 = bin_energy.iter().sum();
    let mut acc = 0.0;
    let mut half = full_half;
    for (f, e) in bin_energy.iter().enumerate() {
        acc += e;
        if acc >= params.band_energy * total_energy {
            half = (f + 1).max(j_n.min(full_half));
            break;
        }
    }
    x.iter_mut().for_each(|c| c.truncate(half));
    let omega: Vec<f64> = (1..=half).map(|f| TAU * f as f64 / len as f64).collect();
    let band: f64 = bin_energy[..half].iter().sum::<f64>();
    let mean_w2: f64 = (0..half)
        .map(|f| omega[f] * omega[f] * bin_energy[f])
        .sum::<f64>()
        / band.max(1e-300);
    let tau_scale = mean_w2.sqrt().max(1e-6);
    let prob = Problem {
        x: &x,
        len,
        half,
        n_sources: j_n,
        max_delay: max_delay_frames,
        periodic,
        omega,
        tau_scale,
        x_energy: spectral_energy(&x),
    };
    // PCA start.
    let (_, vectors, _) = covariance_eigen(&signals);
    let pca_w: Vec<Vec<f64>> = (0..channels)
        .map(|i| (0..j_n).map(|j| vectors[(i, j)]).collect())
        .collect();
    let pca_s: Vec<Vec<Complex64>> = (0..j_n)
        .map(|j| {
            let mut s = vec![Complex64::new(0.0, 0.0); half];
            for i in 0..channels {
                for (o, v) in s.iter_mut().zip(&x[i]) {
                    *o += v * pca_w[i][j];
                }
            }
            s
        })
        .collect();
    let first = match params.init {
        Init::Pca | Init::Auto | Init::Medoids | Init::ChannelStarts { .. } => State2 {
            w: pca_w.clone(),
            tau: vec![vec![0.0; j_n]; channels],
            s: pca_s.clone(),
        },
        Init::Greedy => State2 {
            w: Vec::new(),
            tau: Vec::new(),
            s: Vec::new(),
        },
        Init::PowerSpectrum => {
            let power: Vec<Vec<f64>> = x
                .iter()
                .map(|c| c.iter().map(|v| v.norm_sqr()).collect())
                .collect();
            let u0: Vec<Vec<f64>> = pca_w
                .iter()
                .map(|r| r.iter().map(|w| w * w + 1e-6).collect())
                .collect();
            let (u, v) = nmf(&power, j_n, 200, &u0);
            let s = (0..j_n)
                .map(|j| {
                    pca_s[j]
                        .iter()
                        .zip(&v[j])
                        .map(|(p, mag)| {
                            let n = p.norm();
                            if n > 0.0 {
                                p / n * mag.sqrt()
                            } else {
                                Complex64::new(mag.sqrt(), 0.0)
                            }
                        })
                        .collect()
                })
                .collect();
            let w = (0..channels)
                .map(|i| {
                    (0..j_n)
                        .map(|j| u[i][j].sqrt() * pca_w[i][j].signum())
                        .collect()
                })
                .collect();
            State2 {
                w,
                tau: vec![vec![0.0; j_n]; channels],
                s,
            }
        }
    };
    let mut best = match params.init {
        Init::Greedy => greedy(&prob, params, &mut fourier, &pca_w, &pca_s),
        Init::Medoids => {
            let st = medoid_state(&prob, &mut fourier);
            run(&prob, st, params, &mut fourier)
        }
        Init::ChannelStarts { candidates } => {
            let period_frames = match params.period_secs {
                Some(p) => Some(p / frame_time_secs),
                None if periodic => whole_cycles_period(&signals, frame_time_secs),
                None => None,
            };
            // The default fit too: the thorough search is never worse than it.
            let auto = auto_start(&prob, params, &mut fourier, first, &pca_w, &pca_s);
            match crate::starts::channel_starts(
                &prob,
                &mut fourier,
                candidates,
                period_frames,
                params.tolerance,
            ) {
                Some((mut st, _, iterations)) => {
                    // Finish the best start.
                    let finish = params.global_iterations.max(CHANNEL_START_FINISH);
                    let (n, converged) =
                        polish(&prob, &mut st, finish, params.tolerance).unwrap_or((0, false));
                    let energy =
                        prob.residual_energy(&st, &mut vec![Complex64::new(0.0, 0.0); half]);
                    if energy < auto.energy {
                        RunResult {
                            st,
                            energy,
                            iterations: iterations + n,
                            converged,
                        }
                    } else {
                        auto
                    }
                }
                None => auto,
            }
        }
        Init::Auto => auto_start(&prob, params, &mut fourier, first, &pca_w, &pca_s),
        _ => run(&prob, first, params, &mut fourier),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    for _ in 0..params.restarts {
        // Random rotation of the PCA sources and random delays.
        let q = random_orthogonal(j_n, &mut rng);
        let spread = max_delay_frames.min(len as f64 / 2.0) * 0.5;
        let w: Vec<Vec<f64>> = pca_w
            .iter()
            .map(|r| {
                (0..j_n)
                    .map(|b| (0..j_n).map(|a| r[a] * q[a][b]).sum())
                    .collect()
            })
            .collect();
        let s: Vec<Vec<Complex64>> = (0..j_n)
            .map(|b| {
                let mut out = vec![Complex64::new(0.0, 0.0); half];
                for a in 0..j_n {
                    for (o, v) in out.iter_mut().zip(&pca_s[a]) {
                        *o += v * q[a][b];
                    }
                }
                out
            })
            .collect();
        let tau: Vec<Vec<f64>> = (0..channels)
            .map(|_| {
                (0..j_n)
                    .map(|_| params.restart_delay_spread * rng.random_range(-spread..=spread))
                    .collect()
            })
            .collect();
        let r = run(&prob, State2 { w, tau, s }, params, &mut fourier);
        if r.energy < best.energy {
            best = r;
        }
    }
    let RunResult {
        mut st,
        iterations,
        converged,
        ..
    } = best;
    canonicalise(&mut st, len, periodic);
    // Time-domain outputs.
    let mut sources = Array2::zeros((frames, j_n));
    let mut buf = vec![0.0; len];
    for j in 0..j_n {
        fourier.inverse_half(&st.s[j], &mut buf);
        for t in 0..frames {
            sources[[t, j]] = buf[t];
        }
    }
    let weights = Array2::from_shape_fn((channels, j_n), |(i, j)| st.w[i][j]);
    let delays_secs =
        Array2::from_shape_fn((channels, j_n), |(i, j)| st.tau[i][j] * frame_time_secs);
    let mut model = AnechoicModel {
        means: Array1::from(means),
        weights,
        delays_secs,
        sources,
        frame_time_secs,
        mode: params.mode,
        vaf: 0.0,
        channel_vaf: Vec::new(),
        iterations,
        converged,
        model_len: len,
        source_spectra: st.s,
        frames,
    };
    let recon = model.reconstruct();
    let mut resid_total = 0.0;
    let mut channel_vaf = Vec::with_capacity(channels);
    for i in 0..channels {
        let mut r = 0.0;
        let mut v = 0.0;
        for t in 0..frames {
            let d = signals[[t, i]] - recon[[t, i]];
            r += d * d;
            v += centred[i][t] * centred[i][t];
        }
        resid_total += r;
        channel_vaf.push(if v > 0.0 { 1.0 - r / v } else { 1.0 });
    }
    model.vaf = 1.0 - resid_total / total_var;
    model.channel_vaf = channel_vaf;
    Ok(model)
}

/// [`Init::Auto`]: race the PCA start (`first`) and the greedy start for a few iterations,
/// then finish only the better one.
fn auto_start(
    prob: &Problem,
    params: &AnechoicParams,
    fourier: &mut Fourier,
    first: State2,
    pca_w: &[Vec<f64>],
    pca_s: &[Vec<Complex64>],
) -> RunResult {
    let mut short = params.clone();
    short.max_iterations = params.max_iterations.min(AUTO_RACE_ITERATIONS);
    short.global_iterations = 0;
    let a = run(prob, first, &short, fourier);
    let b = greedy(prob, &short, fourier, pca_w, pca_s);
    let win = if b.energy < a.energy { b } else { a };
    let left = params.max_iterations.saturating_sub(win.iterations);
    if (win.converged && params.global_iterations == 0) || left == 0 {
        win
    } else {
        let mut rest = params.clone();
        rest.max_iterations = left.max(1);
        let mut r = run(prob, win.st, &rest, fourier);
        r.iterations += win.iterations;
        r
    }
}

/// The period (frames) of signals that span two or more whole cycles, by
/// [`detect_period`](crate::detect_period) made exact (`frames / cycles`); `None` when there is
/// no clear period or the span is not close to whole cycles.
fn whole_cycles_period(signals: &ArrayView2<f64>, frame_time_secs: f64) -> Option<f64> {
    let found = crate::detect_period(signals.view(), frame_time_secs, &Default::default()).ok()?;
    let frames = signals.nrows() as f64;
    let cycles = frames / found.period_frames;
    let whole = cycles.round();
    (whole >= 2.0 && (cycles - whole).abs() <= 0.05 * whole).then(|| frames / whole)
}

/// Sort by variance explained, zero the weighted mean delay of each source, fix signs.
fn canonicalise(st: &mut State2, len: usize, periodic: bool) {
    let j_n = st.s.len();
    let c = st.w.len();
    let n = len as f64;
    for j in 0..j_n {
        let wsum: f64 = (0..c).map(|i| st.w[i][j] * st.w[i][j]).sum();
        if wsum <= 0.0 {
            continue;
        }
        let delta = if periodic {
            let (mut sx, mut sy) = (0.0, 0.0);
            for i in 0..c {
                let a = TAU * st.tau[i][j] / n;
                let w2 = st.w[i][j] * st.w[i][j];
                sx += w2 * a.cos();
                sy += w2 * a.sin();
            }
            sy.atan2(sx) * n / TAU
        } else {
            (0..c)
                .map(|i| st.w[i][j] * st.w[i][j] * st.tau[i][j])
                .sum::<f64>()
                / wsum
        };
        // s'(t) = s(t - delta): S' = S exp(-i w delta); tau' = tau - delta.
        let mut shifted = vec![Complex64::new(0.0, 0.0); st.s[j].len()];
        add_shifted(&mut shifted, &st.s[j], 1.0, delta, len);
        st.s[j] = shifted;
        for i in 0..c {
            let t = st.tau[i][j] - delta;
            st.tau[i][j] = if periodic { t - n * (t / n).round() } else { t };
        }
        // Sign: the largest weight positive.
        let (imax, _) = (0..c).fold((0, 0.0), |a, i| {
            if st.w[i][j].abs() > a.1 {
                (i, st.w[i][j].abs())
            } else {
                a
            }
        });
        if st.w[imax][j] < 0.0 {
            st.s[j].iter_mut().for_each(|v| *v = -*v);
            (0..c).for_each(|i| st.w[i][j] = -st.w[i][j]);
        }
    }
    let mut order: Vec<usize> = (0..j_n).collect();
    let explained = |j: usize| -> f64 { (0..c).map(|i| st.w[i][j] * st.w[i][j]).sum() };
    order.sort_by(|&a, &b| explained(b).total_cmp(&explained(a)));
    st.s = order.iter().map(|&j| st.s[j].clone()).collect();
    st.w =
        st.w.iter()
            .map(|r| order.iter().map(|&j| r[j]).collect())
            .collect();
    st.tau = st
        .tau
        .iter()
        .map(|r| order.iter().map(|&j| r[j]).collect())
        .collect();
}

fn random_orthogonal(n: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
    let m = nalgebra::DMatrix::<f64>::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
    let q = m.qr().q();
    (0..n)
        .map(|a| (0..n).map(|b| q[(a, b)]).collect())
        .collect()
}

/// Size of the coarse correlation FFT for a model of `len` samples analysed up to bin `half`.
fn coarse_len(len: usize, half: usize) -> usize {
    good_fft_len(4 * half + 8).min(len)
}

/// The smallest length >= `min` whose prime factors are 2, 3 and 5.
fn good_fft_len(min: usize) -> usize {
    let mut n = min.max(8);
    loop {
        let mut m = n;
        for p in [2, 3, 5] {
            while m.is_multiple_of(p) {
                m /= p;
            }
        }
        if m == 1 {
            return n;
        }
        n += 1;
    }
}

/// Test fixtures shared by the fit's and the starts' unit tests.
#[cfg(test)]
pub(crate) mod fixtures {
    use super::*;

    /// Half spectra (bins `1..=half`) of real signals, means removed.
    pub fn spectra(signals: &[Vec<f64>], fourier: &mut Fourier) -> Vec<Vec<Complex64>> {
        signals
            .iter()
            .map(|v| {
                let m = v.iter().sum::<f64>() / v.len() as f64;
                let c: Vec<f64> = v.iter().map(|a| a - m).collect();
                let mut o = vec![Complex64::new(0.0, 0.0); fourier.half()];
                fourier.forward_half(&c, &mut o);
                o
            })
            .collect()
    }

    /// A periodic problem over spectra `x` of signals of length `len` (delays up to `len / 2`).
    pub fn periodic_problem(x: &[Vec<Complex64>], len: usize, n_sources: usize) -> Problem<'_> {
        let half = x[0].len();
        Problem {
            x,
            len,
            half,
            n_sources,
            max_delay: (len / 2) as f64,
            periodic: true,
            omega: (1..=half).map(|f| TAU * f as f64 / len as f64).collect(),
            tau_scale: 0.1,
            x_energy: spectral_energy(x),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::fixtures::{periodic_problem, spectra};
    use super::*;

    /// Started at the true parameters, the objective is (numerically) zero and stays there.
    #[test]
    fn truth_is_a_fixed_point() {
        let (frames, c, jn) = (200usize, 6usize, 2usize);
        let period = frames as f64 / 4.0;
        let src = |j: usize, t: f64| -> f64 {
            let ph = TAU * t / period;
            if j == 0 {
                ph.cos() + 0.4 * (2.0 * ph + 0.3).cos()
            } else {
                (ph + 1.0).sin() + 0.3 * (3.0 * ph).sin()
            }
        };
        let w = [
            [1.0, 0.5],
            [-0.7, 0.9],
            [0.3, -1.2],
            [0.8, 0.1],
            [-0.2, 0.6],
            [1.1, -0.4],
        ];
        let tau = [
            [0.0, 3.2],
            [-5.5, 1.0],
            [7.25, -2.0],
            [2.0, 9.5],
            [-8.0, 0.0],
            [4.4, -6.6],
        ];
        let x = Array2::from_shape_fn((frames, c), |(t, i)| {
            (0..jn)
                .map(|j| w[i][j] * src(j, t as f64 - tau[i][j]))
                .sum::<f64>()
        });
        let mut fourier = Fourier::new(frames);
        let half = fourier.half();
        let columns: Vec<Vec<f64>> = (0..c).map(|i| x.column(i).to_vec()).collect();
        let xs = spectra(&columns, &mut fourier);
        let sources: Vec<Vec<f64>> = (0..jn)
            .map(|j| (0..frames).map(|t| src(j, t as f64)).collect())
            .collect();
        let s = spectra(&sources, &mut fourier);
        let prob = periodic_problem(&xs, frames, jn);
        let st = State2 {
            w: w.iter().map(|r| r.to_vec()).collect(),
            tau: tau.iter().map(|r| r.to_vec()).collect(),
            s,
        };
        let mut model = vec![Complex64::new(0.0, 0.0); half];
        let total: f64 = xs.iter().flatten().map(|v| 2.0 * v.norm_sqr()).sum();
        let e0 = prob.residual_energy(&st, &mut model);
        assert!(e0 < 1e-18 * total + 1e-20, "truth residual {e0} of {total}");
        // The residual that `update_sources` reports is the one a rebuilt model gives, also
        // away from the truth.
        let mut off = State2 {
            w: st
                .w
                .iter()
                .map(|r| r.iter().map(|v| v * 0.7 + 0.1).collect())
                .collect(),
            tau: st
                .tau
                .iter()
                .map(|r| r.iter().map(|t| t + 3.3).collect())
                .collect(),
            s: st.s.clone(),
        };
        let reported = prob.update_sources(&mut off);
        let rebuilt = prob.residual_energy(&off, &mut model);
        assert!(
            (reported - rebuilt).abs() <= 1e-9 * total,
            "{reported} vs {rebuilt} of {total}"
        );
        assert!(rebuilt > 1e-6 * total);
        let mut params = AnechoicParams::new(jn);
        params.warm_iterations = 5;
        params.global_iterations = 50;
        let r = run(&prob, st, &params, &mut fourier);
        assert!(
            r.energy < 1e-10 * total,
            "after run: {} of {total}",
            r.energy
        );
    }
}
