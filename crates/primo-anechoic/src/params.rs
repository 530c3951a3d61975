//! The fit's hyper-parameters: the mode, how to start, and [`AnechoicParams`].

use crate::error::{AnechoicError, param};

/// What ended a fit ([`AnechoicModel::stop_reason`](crate::AnechoicModel::stop_reason)).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The convergence criterion was met: the relative change of the error over one
    /// alternating iteration fell below `tolerance` (for the joint L-BFGS refinement: its
    /// change of the error fell below `tolerance * 1e-3` of the starting error).
    Converged,
    /// The iteration limit came first (`max_iterations` for the alternation,
    /// `global_iterations` for the L-BFGS refinement).
    MaxIterations,
    /// The L-BFGS refinement ended for another reason (its solver gave up).
    SolverStopped,
}

impl StopReason {
    /// `"converged"`, `"max_iterations"` or `"solver_stopped"`.
    pub fn as_str(self) -> &'static str {
        match self {
            StopReason::Converged => "converged",
            StopReason::MaxIterations => "max_iterations",
            StopReason::SolverStopped => "solver_stopped",
        }
    }
}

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
    /// PCA components, zero delays (the fit never ends below PCA).
    Pca,
    /// Channel medoids: the `n_sources` channels that best explain all others as single
    /// delayed copies (max-over-lag correlation); each source starts as the delay-aligned
    /// average of the channels its medoid explains best.
    Medoids,
    /// Both a PCA start and a greedy start, raced for 20 iterations; the better one is run
    /// to the end (the default; never below PCA either).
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
    /// Search each delay over all lags (coarse cross-correlation) on every this-many-th
    /// alternating iteration, starting with the first; the iterations in between only refine
    /// the delays locally (Newton steps). 0 counts as 1.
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

/// The most alternating iterations a fit may be asked for (hours on a long clip; every
/// shared clip meets the 1e-7 tolerance within 3,000).
pub const MAX_ITERATIONS: usize = 1_000_000;

impl AnechoicParams {
    /// Defaults: at most 100 alternating iterations, tolerance 1e-7 (relative change of the
    /// error per iteration), periodic, [`Init::Auto`] (PCA and greedy starts raced), no
    /// restarts (seed 1), a full delay search every 2nd iteration, no joint L-BFGS refinement
    /// (`global_iterations = 0`; 30 warm iterations before it when enabled), the band holding
    /// 99.99 % of the energy, delays up to half the span (a quarter in linear mode), the
    /// period detected when needed.
    ///
    /// ```
    /// let p = primo_anechoic::AnechoicParams::new(3);
    /// assert!(p.validate().is_ok());
    /// let e = primo_anechoic::AnechoicParams::new(0).validate().unwrap_err();
    /// assert_eq!(e.to_string(), "invalid parameter n_sources: must be at least 1");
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
        if !(1..=MAX_ITERATIONS).contains(&self.max_iterations) {
            return Err(param(
                "max_iterations",
                format!(
                    "must be 1 to {MAX_ITERATIONS}, got {} (each takes 1-5 ms on a shared clip)",
                    self.max_iterations
                ),
            ));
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
}
