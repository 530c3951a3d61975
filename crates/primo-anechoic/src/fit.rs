//! The anechoic mixture fit (the driver: validation, spectra and band, the starts, restarts,
//! canonical form and the time-domain model).
//!
//! Model (after removing the channel means `m_i`):
//! `x_i(t) = sum_j w_ij s_j(t - tau_ij)`, or in the Fourier domain, for every frequency
//! `X_i(f) = sum_j w_ij exp(-i w_f tau_ij) S_j(f)`.
//!
//! The fit minimises the squared error `sum_i sum_f |X_i(f) - model_i(f)|^2` over the positive
//! frequencies (DC is the means; the Nyquist bin, negligible for motion capture, is left out),
//! which by Parseval equals the time-domain squared error. It alternates (module `alternate`,
//! kernel in module `problem`):
//!
//! 1. **Weights and delays, per channel.** For each source `j` in turn, with the other sources'
//!    contributions removed, the best single delayed copy of `s_j` is found. On every
//!    [`search_every`](crate::AnechoicParams::search_every)-th iteration (the first included)
//!    the delay is searched over all lags: the cross-correlation `c(tau) = <R, shift(s_j, tau)>`
//!    by one inverse FFT on a grid of at least 4 lags per period of the highest analysed
//!    frequency (every integer lag for short clips). On every iteration the delay is then
//!    refined to sub-frame accuracy by Newton steps on the trigonometric interpolant, and the
//!    weight is `c(tau) / |s_j|^2`. The move is kept only if it is no worse than the current
//!    delay, so each pass never increases the error.
//! 2. **Sources, per frequency.** With weights and delays fixed the model is linear in the
//!    sources: a small complex least-squares problem `(A^H A) S(f) = A^H X(f)` per frequency,
//!    `A_ij = w_ij exp(-i w_f tau_ij)`.
//! 3. **Ambiguities.** Each source is scaled to unit variance (the scale moves into the
//!    weights); at the end sources are ordered by variance explained, shifted so that their
//!    delays have a weighted (circular) mean of zero, and signed so that their largest weight is
//!    positive. Results are bit-for-bit reproducible for the same input and seed.
//!
//! The alternation stops when the relative change of the error over one iteration falls
//! below `tolerance`, or after `max_iterations` ([`StopReason`] says which;
//! on the shared motion-capture clips the default 100 iterations end the fit while the error
//! still falls by about 1e-4 per iteration). Optionally (`global_iterations > 0`, off by
//! default) every weight and delay is then refined jointly by L-BFGS (argmin) on the
//! variable-projection objective (module `joint`).
//!
//! The default start ([`Init::Auto`]) races a PCA start (PCA's components, zero delays: the
//! fit starts at PCA's error and can only improve on it) and a greedy one-source-at-a-time
//! start for 20 iterations and finishes the better one (module `init`). Seeded restarts
//! start from a random rotation of the PCA sources (with random delays when
//! `restart_delay_spread > 0`). This is a local method: with delays up to a third of the
//! period it can stop in a local minimum. [`Init::ChannelStarts`] is the thorough (and much
//! slower) search for that case: starts from ranked channel sets, an exact joint grid search
//! over each channel's delays, and source hops (module `starts` explains it).
//!
//! *Periodic* mode treats the signals as one period of a periodic signal (an integer number of
//! cycles: circular shifts). *Linear* mode zero-pads to at least `frames + 2 max_delay` and
//! bounds the delays, so shifts are linear within the clip (an approximation: the padding's
//! zeros are fitted too).

use crate::alternate::{RunResult, run};
use crate::error::{AnechoicError, check_finite, param};
use crate::init::{auto_start, greedy, medoid_state, nmf};
use crate::joint::polish;
use crate::model::AnechoicModel;
use crate::params::{AnechoicParams, Init, Mode, StopReason};
use crate::pca::covariance_eigen;
use crate::period::detect_period;
use crate::problem::{Problem, State2, add_shifted, spectral_energy};
use crate::starts::channel_starts;
use ndarray::{Array1, Array2, ArrayView2};
use primo_fourier::Complex64;
use primo_fourier::{Fourier, good_fft_len};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

impl AnechoicParams {
    /// Fit the model to `signals` (`frames x channels`) sampled every `frame_time_secs`.
    pub fn fit(
        &self,
        signals: ArrayView2<f64>,
        frame_time_secs: f64,
    ) -> Result<AnechoicModel, AnechoicError> {
        fit(self, signals, frame_time_secs)
    }
}

/// Least L-BFGS iterations that finish the best of [`Init::ChannelStarts`].
const CHANNEL_START_FINISH: usize = 300;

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
            match channel_starts(
                &prob,
                &mut fourier,
                candidates,
                period_frames,
                params.tolerance,
            ) {
                Some((mut st, _, iterations)) => {
                    // Finish the best start.
                    let finish = params.global_iterations.max(CHANNEL_START_FINISH);
                    let (n, stop) = polish(&prob, &mut st, finish, params.tolerance)
                        .unwrap_or((0, StopReason::SolverStopped));
                    let energy =
                        prob.residual_energy(&st, &mut vec![Complex64::new(0.0, 0.0); half]);
                    if energy < auto.energy {
                        RunResult {
                            st,
                            energy,
                            iterations: iterations + n,
                            stop,
                            last_change: None,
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
        stop,
        last_change,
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
        converged: stop == StopReason::Converged,
        stop_reason: stop,
        last_relative_change: last_change,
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

/// The period (frames) of signals that span two or more whole cycles, by
/// [`detect_period`] made exact (`frames / cycles`); `None` when there is
/// no clear period or the span is not close to whole cycles.
fn whole_cycles_period(signals: &ArrayView2<f64>, frame_time_secs: f64) -> Option<f64> {
    let found = detect_period(signals.view(), frame_time_secs, &Default::default()).ok()?;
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
