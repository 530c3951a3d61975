//! Measured synchrony: Kuramoto dispersion, averaged over seeded random starts, and the
//! exponential rate and offset time read off it (paper section 5.3, Fig. 4).
//!
//! * Dispersion: `R = (1 - |mean_j exp(i phi_j)|)^(1/2)`, computed as
//!   `sqrt((1 - |z|^2) / (1 + |z|))` with `1 - |z|^2 = mean_j |exp(i phi_j) - z|^2`, which keeps
//!   full relative precision down to `R ~ 1e-14` (the naive form floors at `1e-8`).
//! * With leaders the dispersion is taken over the followers; the mean absolute phase error
//!   of the followers to the (first) leader is recorded too.
//! * Averaging ([`Averaging`]): by default as in the paper, `ln(mean_trials R(t))` (the
//!   dispersion averaged over the simulations, then its logarithm). The alternative
//!   [`Averaging::MeanLogR`], `mean_trials ln R(t)`, is the geometric mean: it weights a
//!   trial that starts close to synchrony (very negative `ln R`) as much as a slow one, so its
//!   curve falls from the first sample on and shows little of the offset plateau. Both curves
//!   are always recorded; the fit uses the chosen one.
//! * Fit window (exponential regime): from the first sample where the fitted log-curve has
//!   fallen [`WINDOW_START_DROP`] below its initial level `L0` (the offset plateau and the
//!   nonlinear phase-locking transient are over) to the first sample where it has fallen
//!   [`WINDOW_END_DROP`] below `L0` or reached `ln 1e-9` (before round-off), or the end of the
//!   record. A straight line is fitted by least squares: the rate is minus its slope.
//! * Offset time (the paper's Fig. 4b): where that line crosses `R = 1` (log-level 0), in
//!   [`RateFit::offset_secs`]. Where it crosses the initial level `L0` is kept as
//!   [`RateFit::initial_level_offset_secs`] (primo's earlier definition; with
//!   [`Averaging::MeanLogR`] it reproduces earlier results).
//! * When the record never reaches the window, the second half of the record is fitted and
//!   `converged` is false.

use crate::error::{DynamicsError, finite};
use crate::graph::Graph;
use crate::integrate::Integrator;
use crate::network::{Leader, Network};
use crate::simulation::Simulation;

/// How far below the initial level the fit window starts (natural-log units).
pub const WINDOW_START_DROP: f64 = 2.0;
/// How far below the initial level the fit window ends.
pub const WINDOW_END_DROP: f64 = 12.0;
/// The lowest log-dispersion used (round-off starts a few decades lower).
pub const LOG_FLOOR: f64 = -20.723_265_836_946_41; // ln 1e-9

/// Kuramoto dispersion `(1 - |mean exp(i phi)|)^(1/2)` of a set of phases (0 for fewer than
/// two phases).
///
/// ```
/// let r = primo_dynamics::kuramoto_dispersion(&[0.3, 0.3, 0.3]);
/// assert!(r < 1e-12);
/// let r = primo_dynamics::kuramoto_dispersion(&[0.0, std::f64::consts::PI]);
/// assert!((r - 1.0).abs() < 1e-12);
/// ```
pub fn kuramoto_dispersion(phases: &[f64]) -> f64 {
    let n = phases.len();
    if n < 2 {
        return 0.0;
    }
    let (mut zx, mut zy) = (0.0, 0.0);
    for p in phases {
        let (s, c) = p.sin_cos();
        zx += c;
        zy += s;
    }
    zx /= n as f64;
    zy /= n as f64;
    let mut var = 0.0;
    for p in phases {
        let (s, c) = p.sin_cos();
        var += (c - zx) * (c - zx) + (s - zy) * (s - zy);
    }
    var /= n as f64;
    let z = (zx * zx + zy * zy).sqrt();
    (var.max(0.0) / (1.0 + z)).sqrt()
}

/// Wrap an angle to `(-pi, pi]`.
pub fn wrap_angle(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let w = a - t * (a / t).round();
    if w <= -std::f64::consts::PI { w + t } else { w }
}

/// How the dispersion of the trials is averaged before the rate is fitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Averaging {
    /// `ln(mean_trials R(t))`: the dispersion averaged over trials, then its logarithm (the
    /// paper's Fig. 4a; the default).
    #[default]
    MeanR,
    /// `mean_trials ln R(t)`: the mean of the log-dispersion (geometric mean of `R`).
    MeanLogR,
}

impl Averaging {
    /// Both, default first.
    pub const ALL: [Averaging; 2] = [Averaging::MeanR, Averaging::MeanLogR];

    /// `"r"` or `"log-r"` (what is averaged).
    pub fn name(self) -> &'static str {
        match self {
            Averaging::MeanR => "r",
            Averaging::MeanLogR => "log-r",
        }
    }

    /// Parse [`Averaging::name`].
    pub fn parse(text: &str) -> Result<Averaging, DynamicsError> {
        Averaging::ALL
            .into_iter()
            .find(|a| a.name() == text)
            .ok_or_else(|| {
                DynamicsError::param("averaging", format!("expected r or log-r, got `{text}`"))
            })
    }
}

/// A sync-rate experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct SyncParams {
    /// The follower graph.
    pub graph: Graph,
    /// Group coupling gain.
    pub k: f64,
    /// Hopf `mu` of every oscillator.
    pub mu: f64,
    /// Eigenfrequency of every oscillator, rad/s.
    pub omega_rad_per_sec: f64,
    /// An optional leader driving every follower with this alpha.
    pub leader_alpha: Option<f64>,
    /// Number of random starts.
    pub trials: usize,
    /// Simulated time per trial.
    pub seconds: f64,
    /// Time between dispersion samples.
    pub sample_interval_secs: f64,
    /// The integrator.
    pub integrator: Integrator,
    /// Seed of the random initial phases (trial `t` uses a stream derived from it).
    pub seed: u64,
    /// Worker threads (results do not depend on it). `1` runs every trial in the calling
    /// thread and spawns none, as on `wasm32-unknown-unknown`, which has no threads (the
    /// browser engine's `sync-rate`).
    pub threads: usize,
    /// Which averaged log-curve is fitted.
    pub averaging: Averaging,
}

/// The most memory [`SyncParams::validate`] accepts for one measurement (4 GB).
pub const MAX_SYNC_BYTES: u64 = 4_000_000_000;
/// The longest a sync measurement runs, seconds (a day).
pub const MAX_SYNC_SECONDS: f64 = 86_400.0;
/// Most dispersion samples one trial records (`seconds / sample_interval_secs`).
pub const MAX_SAMPLES_PER_TRIAL: f64 = 1e8;

impl SyncParams {
    /// Defaults: `mu = 1`, `omega = 2 pi` (1 s cycle), 100 trials of 20 s sampled every
    /// 10 ms, RK4 with 5 ms steps, seed 1, the paper's averaging ([`Averaging::MeanR`]).
    pub fn new(graph: Graph, k: f64) -> SyncParams {
        SyncParams {
            graph,
            k,
            mu: 1.0,
            omega_rad_per_sec: std::f64::consts::TAU,
            leader_alpha: None,
            trials: 100,
            seconds: 20.0,
            sample_interval_secs: 0.01,
            integrator: Integrator::Rk4 {
                max_step_secs: 0.005,
            },
            seed: 1,
            threads: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1),
            averaging: Averaging::MeanR,
        }
    }

    /// Check every parameter.
    pub fn validate(&self) -> Result<(), DynamicsError> {
        finite("k", self.k)?;
        if !(self.mu.is_finite() && self.mu > 0.0) {
            return Err(DynamicsError::param(
                "mu",
                format!("must be a finite number > 0, got {}", self.mu),
            ));
        }
        finite("omega", self.omega_rad_per_sec)?;
        if let Some(a) = self.leader_alpha
            && !(a.is_finite() && a >= 0.0)
        {
            return Err(DynamicsError::param(
                "leader_alpha",
                format!("must be finite and >= 0, got {a}"),
            ));
        }
        if self.trials == 0 {
            return Err(DynamicsError::param("trials", "must be at least 1"));
        }
        if !(self.seconds.is_finite() && self.seconds > 0.0 && self.seconds <= MAX_SYNC_SECONDS) {
            return Err(DynamicsError::param(
                "seconds",
                format!(
                    "must be in (0, {MAX_SYNC_SECONDS:e}] s (synchrony sets in within seconds), got {:e}",
                    self.seconds
                ),
            ));
        }
        if !(self.sample_interval_secs.is_finite()
            && self.sample_interval_secs > 0.0
            && self.sample_interval_secs <= self.seconds)
        {
            return Err(DynamicsError::param(
                "sample_interval_secs",
                format!("must be in (0, seconds], got {}", self.sample_interval_secs),
            ));
        }
        if self.graph.len() < 2 {
            return Err(DynamicsError::param(
                "n",
                "a sync measurement needs at least 2 followers",
            ));
        }
        let samples = self.seconds / self.sample_interval_secs;
        if samples > MAX_SAMPLES_PER_TRIAL {
            return Err(DynamicsError::param(
                "sample_interval_secs",
                format!(
                    "{:e} s over {} s is more than {MAX_SAMPLES_PER_TRIAL:.0e} samples a trial (give a longer interval)",
                    self.sample_interval_secs, self.seconds
                ),
            ));
        }
        let bytes = self.estimate_bytes();
        if bytes > MAX_SYNC_BYTES {
            return Err(DynamicsError::param(
                "trials",
                format!(
                    "{} trials of {} oscillators over {} s would need about {:.1e} bytes; at most {:.1e} are allowed (fewer trials, oscillators or a longer sample interval)",
                    self.trials,
                    self.graph.len(),
                    self.seconds,
                    bytes as f64,
                    MAX_SYNC_BYTES as f64
                ),
            ));
        }
        self.integrator.validate()
    }

    /// Memory a measurement needs, bytes: the recorded curves of every trial, and the states
    /// and RK4 stages of one network per thread.
    pub fn estimate_bytes(&self) -> u64 {
        let samples = (self.seconds / self.sample_interval_secs).min(1e15) + 2.0;
        let curves = self.trials as f64 * samples * 3.0 * 8.0;
        let threads = std::thread::available_parallelism().map_or(1, |t| t.get()) as f64;
        let networks = threads * (self.graph.len() as f64 + 1.0) * 16.0 * 8.0;
        (curves + networks).min(u64::MAX as f64) as u64
    }

    fn network(&self) -> Result<Network, DynamicsError> {
        let mut net = Network::new(self.graph.clone(), self.k)?;
        net.set_mu_all(self.mu)?;
        net.set_omega_all(self.omega_rad_per_sec)?;
        if let Some(alpha) = self.leader_alpha {
            net.add_leader(Leader {
                alpha,
                targets: None,
            })?;
            net.set_mu_all(self.mu)?;
            net.set_omega_all(self.omega_rad_per_sec)?;
        }
        Ok(net)
    }
}

/// A straight-line fit of a log-curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateFit {
    /// Minus the slope, 1/s.
    pub rate_per_sec: f64,
    /// Where the line crosses log-level 0 (`R = 1`, the paper's end of the offset time),
    /// seconds; infinite when the line does not fall.
    pub offset_secs: f64,
    /// Where the line crosses the curve's initial level, seconds (infinite when it does not
    /// fall).
    pub initial_level_offset_secs: f64,
    /// Window start, seconds.
    pub window_start_secs: f64,
    /// Window end, seconds.
    pub window_end_secs: f64,
    /// Coefficient of determination of the fit.
    pub r_squared: f64,
    /// Whether the standard window was reached (else the record's second half was fitted).
    pub converged: bool,
}

/// Fit the exponential regime of a log-curve (see the module docs for the window and the
/// offsets).
///
/// ```
/// // A plateau at ln 0.5 for 3 s, then a decay at 2 /s.
/// let times: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
/// let l0 = 0.5f64.ln();
/// let curve: Vec<f64> = times.iter().map(|&t| l0 - 2.0 * (t - 3.0).max(0.0)).collect();
/// let fit = primo_dynamics::fit_exponential(&times, &curve).unwrap();
/// assert!((fit.rate_per_sec - 2.0).abs() < 1e-9);
/// assert!((fit.offset_secs - (3.0 + l0 / 2.0)).abs() < 1e-9); // where ln R = 0
/// assert!((fit.initial_level_offset_secs - 3.0).abs() < 1e-9);
/// ```
pub fn fit_exponential(times: &[f64], log_values: &[f64]) -> Option<RateFit> {
    let n = times.len().min(log_values.len());
    if n < 8 {
        return None;
    }
    let l0 = log_values[0];
    let start_level = l0 - WINDOW_START_DROP;
    let end_level = (l0 - WINDOW_END_DROP).max(LOG_FLOOR);
    let start = log_values.iter().position(|&v| v <= start_level);
    let (lo, hi, converged) = match start {
        Some(s) => {
            let e = log_values[s..]
                .iter()
                .position(|&v| v <= end_level)
                .map(|p| s + p + 1)
                .unwrap_or(n);
            if e - s >= 8 {
                (s, e, true)
            } else {
                (n / 2, n, false)
            }
        }
        None => (n / 2, n, false),
    };
    let (t, y) = (&times[lo..hi], &log_values[lo..hi]);
    let m = t.len() as f64;
    let tm = t.iter().sum::<f64>() / m;
    let ym = y.iter().sum::<f64>() / m;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in t.iter().zip(y) {
        sxy += (a - tm) * (b - ym);
        sxx += (a - tm) * (a - tm);
        syy += (b - ym) * (b - ym);
    }
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let intercept = ym - slope * tm;
    let r_squared = if syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        1.0
    };
    let crossing = |level: f64| {
        if slope < 0.0 {
            (level - intercept) / slope
        } else {
            f64::INFINITY
        }
    };
    Some(RateFit {
        rate_per_sec: -slope,
        offset_secs: crossing(0.0),
        initial_level_offset_secs: crossing(l0),
        window_start_secs: t[0],
        window_end_secs: t[t.len() - 1],
        r_squared,
        converged,
    })
}

/// The result of a sync-rate experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct SyncMeasurement {
    /// Sample times, seconds (starting at 0).
    pub times_secs: Vec<f64>,
    /// Mean over trials of `ln R(t)` (followers only when a leader is present).
    pub mean_log_dispersion: Vec<f64>,
    /// `ln` of the mean over trials of `R(t)` (the paper's Fig. 4a curve).
    pub log_mean_dispersion: Vec<f64>,
    /// With a leader: mean over trials of `ln(mean_i |phi_i - phi_leader|)`.
    pub mean_log_leader_error: Option<Vec<f64>>,
    /// With a leader: `ln` of the mean over trials of `mean_i |phi_i - phi_leader|`.
    pub log_mean_leader_error: Option<Vec<f64>>,
    /// Which curves the fits were made on.
    pub averaging: Averaging,
    /// Fit of the dispersion's exponential regime.
    pub fit: Option<RateFit>,
    /// Fit of the leader error's exponential regime.
    pub leader_fit: Option<RateFit>,
}

impl SyncMeasurement {
    /// The keys and values `primo sync-rate --json` prints for this measurement of the
    /// set-up `p`, with `bound` the set-up's analysis at `p.k` (and its leader) and
    /// `graph_name` the graph's kind: the one builder the CLI and the Python binding use.
    pub fn to_json(
        &self,
        p: &SyncParams,
        bound: &crate::StabilityReport,
        graph_name: &str,
    ) -> serde_json::Value {
        use serde_json::json;
        let gk = bound.with_k.as_ref();
        let fit = self.fit;
        let mut v = json!({
            "graph": graph_name,
            "n": p.graph.len(),
            "k": p.k,
            "mu": p.mu,
            "trials": p.trials,
            "seconds": p.seconds,
            "seed": p.seed,
            "lambda2": bound.spectrum.lambda2,
            "rate_per_sec": fit.map(|f| f.rate_per_sec),
            "offset_secs": fit.map(|f| f.offset_secs),
            "offset_initial_level_secs": fit.map(|f| f.initial_level_offset_secs),
            "average": self.averaging.name(),
            "converged": fit.map(|f| f.converged).unwrap_or(false),
            "r_squared": fit.map(|f| f.r_squared),
            "fit_window_secs": fit.map(|f| [f.window_start_secs, f.window_end_secs]),
            "rate_bound_per_sec": gk.map(|g| g.rate_bound_per_sec),
            "contracting": gk.map(|g| g.contracting),
            "predicted_phase_rate_per_sec": gk.map(|g| g.coupling_min),
            "initial_log_dispersion": self.fitted_dispersion().first(),
            "final_log_dispersion": self.fitted_dispersion().last(),
        });
        if let Some(alpha) = p.leader_alpha {
            v["leader_alpha"] = json!(alpha);
            v["leader_rate_per_sec"] = json!(self.leader_fit.map(|f| f.rate_per_sec));
            v["leader_converged"] = json!(self.leader_fit.map(|f| f.converged).unwrap_or(false));
            v["tracks_leader"] = json!(gk.and_then(|g| g.leader.as_ref()).map(|l| l.tracks_leader));
        }
        v
    }

    /// The log-dispersion curve the fit was made on ([`SyncMeasurement::averaging`]).
    pub fn fitted_dispersion(&self) -> &[f64] {
        match self.averaging {
            Averaging::MeanR => &self.log_mean_dispersion,
            Averaging::MeanLogR => &self.mean_log_dispersion,
        }
    }

    /// The leader-error curve the leader fit was made on (with a leader).
    pub fn fitted_leader_error(&self) -> Option<&[f64]> {
        match self.averaging {
            Averaging::MeanR => self.log_mean_leader_error.as_deref(),
            Averaging::MeanLogR => self.mean_log_leader_error.as_deref(),
        }
    }
}

/// The seed of trial `trial`'s random initial phases ([`Simulation::randomize_phases`]) in an
/// experiment seeded with `seed`.
pub fn trial_seed(seed: u64, trial: usize) -> u64 {
    // SplitMix64 of (seed, trial): independent streams, independent of thread count.
    let mut z = seed
        .wrapping_add((trial as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

type TrialSlot = Option<Result<Trial, DynamicsError>>;

struct Trial {
    r: Vec<f64>,
    err: Vec<f64>,
}

fn run_trial(
    params: &SyncParams,
    net: &Network,
    trial: usize,
    samples: usize,
) -> Result<Trial, DynamicsError> {
    let mut sim = Simulation::new(net.clone(), params.integrator)?;
    sim.randomize_phases(trial_seed(params.seed, trial));
    let n = net.followers();
    let has_leader = net.len() > n;
    let mut phases = Vec::with_capacity(net.len());
    let mut rs = Vec::with_capacity(samples);
    let mut errs = Vec::with_capacity(if has_leader { samples } else { 0 });
    for s in 0..samples {
        if s > 0 {
            sim.step(params.sample_interval_secs)?;
        }
        sim.phases_into(&mut phases);
        rs.push(kuramoto_dispersion(&phases[..n]));
        if has_leader {
            let lp = phases[n];
            let e = phases[..n]
                .iter()
                .map(|p| wrap_angle(p - lp).abs())
                .sum::<f64>()
                / n as f64;
            errs.push(e);
        }
    }
    Ok(Trial { r: rs, err: errs })
}

/// The trials split into `threads` runs of consecutive trials, one scoped thread each.
fn run_threads(
    params: &SyncParams,
    net: &Network,
    samples: usize,
    threads: usize,
    results: &mut [TrialSlot],
    progress: &(dyn Fn(usize) + Sync),
) {
    let done = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|scope| {
        let per = params.trials.div_ceil(threads);
        for (c, chunk) in results.chunks_mut(per).enumerate() {
            let first = c * per;
            let done = &done;
            scope.spawn(move || {
                for (i, slot) in chunk.iter_mut().enumerate() {
                    *slot = Some(run_trial(params, net, first + i, samples));
                    let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                    progress(d);
                }
            });
        }
    });
}

/// Run the experiment: `trials` random starts (seeded), dispersion sampled over time,
/// averaged, fitted. Deterministic for a given seed whatever the thread count
/// ([`SyncParams::threads`]; with 1, no thread is spawned).
pub fn measure_sync(params: &SyncParams) -> Result<SyncMeasurement, DynamicsError> {
    measure_sync_with_progress(params, &|_| {})
}

/// As [`measure_sync`], calling `progress(done_trials)` as trials finish.
pub fn measure_sync_with_progress(
    params: &SyncParams,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<SyncMeasurement, DynamicsError> {
    params.validate()?;
    let net = params.network()?;
    let samples = (params.seconds / params.sample_interval_secs).round() as usize + 1;
    let threads = params.threads.clamp(1, params.trials);
    let mut results: Vec<TrialSlot> = (0..params.trials).map(|_| None).collect();
    if threads == 1 {
        // In the calling thread: no thread is spawned (wasm32 has none).
        for (trial, slot) in results.iter_mut().enumerate() {
            let r = run_trial(params, &net, trial, samples);
            let failed = r.is_err();
            *slot = Some(r);
            progress(trial + 1);
            if failed {
                break;
            }
        }
    } else {
        run_threads(params, &net, samples, threads, &mut results, progress);
    }
    let has_leader = params.leader_alpha.is_some();
    let e_samples = if has_leader { samples } else { 0 };
    // Sums over trials (in trial order) of ln R and R, and of the leader errors.
    let (mut sum_log_r, mut sum_r) = (vec![0.0; samples], vec![0.0; samples]);
    let (mut sum_log_e, mut sum_e) = (vec![0.0; e_samples], vec![0.0; e_samples]);
    let add = |log_sum: &mut [f64], sum: &mut [f64], values: &[f64]| {
        for ((l, s), v) in log_sum.iter_mut().zip(sum.iter_mut()).zip(values) {
            *l += v.max(1e-300).ln();
            *s += v;
        }
    };
    for r in results {
        let t =
            r.ok_or_else(|| DynamicsError::param("trials", "a worker thread did not finish"))??;
        add(&mut sum_log_r, &mut sum_r, &t.r);
        add(&mut sum_log_e, &mut sum_e, &t.err);
    }
    let tn = params.trials as f64;
    let mean_of_log = |sums: Vec<f64>| -> Vec<f64> { sums.into_iter().map(|v| v / tn).collect() };
    let log_of_mean = |sums: Vec<f64>| -> Vec<f64> {
        sums.into_iter()
            .map(|v| (v / tn).max(1e-300).ln())
            .collect()
    };
    let times: Vec<f64> = (0..samples)
        .map(|s| s as f64 * params.sample_interval_secs)
        .collect();
    let leader_curve = |curve: Vec<f64>| has_leader.then_some(curve);
    let mut m = SyncMeasurement {
        times_secs: times,
        mean_log_dispersion: mean_of_log(sum_log_r),
        log_mean_dispersion: log_of_mean(sum_r),
        mean_log_leader_error: leader_curve(mean_of_log(sum_log_e)),
        log_mean_leader_error: leader_curve(log_of_mean(sum_e)),
        averaging: params.averaging,
        fit: None,
        leader_fit: None,
    };
    m.fit = fit_exponential(&m.times_secs, m.fitted_dispersion());
    m.leader_fit = m
        .fitted_leader_error()
        .and_then(|e| fit_exponential(&m.times_secs, e));
    Ok(m)
}

/// The measured slope `d rate / d k` for a graph: rates at `k = c / lambda2` for each `c` in
/// `rate_targets` (so each run decays at a measurable speed), then a least-squares line
/// through (k, rate). Returns `(slope, [(k, rate)])`.
pub fn measure_slope(
    graph: &Graph,
    lambda2: f64,
    rate_targets: &[f64],
    base: &SyncParams,
) -> Result<(f64, Vec<(f64, f64)>), DynamicsError> {
    let mut points = Vec::new();
    for &c in rate_targets {
        let k = c / lambda2;
        let mut p = base.clone();
        p.graph = graph.clone();
        p.k = k;
        // Long enough for the window: offset transient plus WINDOW_END_DROP at rate c.
        p.seconds = (4.0 + (WINDOW_END_DROP + 2.0) / c).max(base.seconds.min(60.0));
        let m = measure_sync(&p)?;
        let fit = m
            .fit
            .ok_or_else(|| DynamicsError::param("seconds", "too short a record to fit a rate"))?;
        points.push((k, fit.rate_per_sec));
    }
    let n = points.len() as f64;
    let km = points.iter().map(|p| p.0).sum::<f64>() / n;
    let rm = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = points.iter().map(|p| (p.0 - km) * (p.1 - rm)).sum();
    let sxx: f64 = points.iter().map(|p| (p.0 - km) * (p.0 - km)).sum();
    if sxx <= 0.0 {
        return Err(DynamicsError::param(
            "rate_targets",
            "need at least two different values",
        ));
    }
    Ok((sxy / sxx, points))
}
