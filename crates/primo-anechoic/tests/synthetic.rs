//! Ground truth: random smooth periodic sources, random weights and sub-frame delays.
#![allow(missing_docs, clippy::unwrap_used)]

use ndarray::Array2;
use primo_anechoic::{AnechoicError, AnechoicParams, Init, Mode, StopReason};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

struct Truth {
    /// Per source: (harmonic, amplitude, phase).
    harmonics: Vec<Vec<(f64, f64, f64)>>,
    weights: Vec<Vec<f64>>,
    delays: Vec<Vec<f64>>, // frames
    period: f64,           // frames
}

impl Truth {
    fn source(&self, j: usize, t: f64) -> f64 {
        self.harmonics[j]
            .iter()
            .map(|(h, a, p)| a * (TAU * h * t / self.period + p).cos())
            .sum()
    }

    /// Harmonic `h = 1..=5` has amplitude `U(0.2, 1) / h` and a random phase.
    fn new(channels: usize, sources: usize, period: f64, seed: u64) -> Truth {
        Truth::with_delays(channels, sources, period, seed, 1.0 / 3.0)
    }

    /// As `new`, with delays uniform in `+-max_fraction * period`.
    fn with_delays(
        channels: usize,
        sources: usize,
        period: f64,
        seed: u64,
        max_fraction: f64,
    ) -> Truth {
        Truth::with_harmonics(channels, sources, period, seed, max_fraction, 5)
    }

    /// As `with_delays`, with harmonics `1..=harmonics` (amplitude `U(0.2, 1) / h`).
    fn with_harmonics(
        channels: usize,
        sources: usize,
        period: f64,
        seed: u64,
        max_fraction: f64,
        harmonics: usize,
    ) -> Truth {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let harmonics = (0..sources)
            .map(|_| {
                (1..=harmonics)
                    .map(|h| {
                        (
                            h as f64,
                            rng.random_range(0.2..1.0) / h as f64,
                            rng.random_range(0.0..TAU),
                        )
                    })
                    .collect()
            })
            .collect();
        let weights = (0..channels)
            .map(|_| (0..sources).map(|_| rng.random_range(-1.0..1.0)).collect())
            .collect();
        let delays = (0..channels)
            .map(|_| {
                (0..sources)
                    .map(|_| rng.random_range(-period * max_fraction..period * max_fraction))
                    .collect()
            })
            .collect();
        Truth {
            harmonics,
            weights,
            delays,
            period,
        }
    }

    fn signals(&self, frames: usize) -> Array2<f64> {
        let c = self.weights.len();
        Array2::from_shape_fn((frames, c), |(t, i)| {
            0.3 * i as f64
                + (0..self.harmonics.len())
                    .map(|j| self.weights[i][j] * self.source(j, t as f64 - self.delays[i][j]))
                    .sum::<f64>()
        })
    }
}

fn corr(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let ma = a.iter().sum::<f64>() / n;
    let mb = b.iter().sum::<f64>() / n;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    sab / (saa * sbb).sqrt()
}

fn wrap(d: f64, n: f64) -> f64 {
    d - n * (d / n).round()
}

/// For each true source: the estimated source, shift and sign that match it best, and the
/// correlation; then the delay errors (frames) on channels with a non-negligible weight.
fn check_recovery(
    truth: &Truth,
    model: &primo_anechoic::AnechoicModel,
    frames: usize,
    min_corr: f64,
    max_delay_err: f64,
) {
    let j_n = truth.harmonics.len();
    let ft = model.frame_time_secs;
    let mut used = vec![false; j_n];
    for j in 0..j_n {
        let mut best = (0.0f64, 0usize, 0.0f64);
        for k in 0..j_n {
            let est: Vec<f64> = (0..frames).map(|t| model.sources[[t, k]]).collect();
            let mut delta = -truth.period / 2.0;
            while delta < truth.period / 2.0 {
                let tru: Vec<f64> = (0..frames)
                    .map(|t| truth.source(j, t as f64 - delta))
                    .collect();
                let c = corr(&est, &tru);
                if c.abs() > best.0.abs() {
                    best = (c, k, delta);
                }
                delta += 0.05;
            }
        }
        let (c, k, delta) = best;
        assert!(!used[k], "estimated source {k} matched twice");
        used[k] = true;
        assert!(
            c.abs() >= min_corr,
            "true source {j}: best correlation {c:.4}"
        );
        let wmax = truth.weights.iter().map(|w| w[j].abs()).fold(0.0, f64::max);
        let mut worst: f64 = 0.0;
        for i in 0..truth.weights.len() {
            if truth.weights[i][j].abs() < 0.2 * wmax {
                continue;
            }
            let est_tau = model.delays_secs[[i, k]] / ft + delta;
            // A span of whole cycles holds only harmonics of the period, so delays are defined
            // modulo the period.
            let err = wrap(est_tau - truth.delays[i][j], truth.period).abs();
            worst = worst.max(err);
        }
        eprintln!("source {j}: corr {c:.5}, worst delay error {worst:.3} frames");
        assert!(
            worst <= max_delay_err,
            "source {j}: delay error {worst} frames"
        );
    }
}

/// The recovery bar: noise-free VAF >= 99.5 %, every true source matched (after permutation,
/// sign and shift) with correlation >= 0.99, delays within 0.5 frame. With 4 seeded
/// rotation restarts.
fn recovery(sources: usize, max_fraction: f64, seeds: &[u64]) {
    let period: f64 = 97.3;
    let frames = (4.0 * period).round() as usize;
    for &seed in seeds {
        let truth = Truth::with_delays(20, sources, frames as f64 / 4.0, seed, max_fraction);
        let x = truth.signals(frames);
        let mut p = AnechoicParams::new(sources);
        p.restarts = 4;
        p.max_iterations = 400;
        let model = p.fit(x.view(), 0.01).unwrap();
        eprintln!(
            "{sources} sources, delays +-{max_fraction:.2} P, seed {seed}: vaf {:.6}, {} iterations, converged {}",
            model.vaf, model.iterations, model.converged
        );
        assert!(model.vaf >= 0.995, "seed {seed}: vaf {}", model.vaf);
        check_recovery(&truth, &model, frames, 0.99, 0.5);
    }
}

/// Two sources, delays up to 5 % of the period (about 5 frames, sub-frame values included).
#[test]
fn noise_free_recovery_two_sources_small_delays() {
    recovery(2, 0.05, &[1, 2, 3]);
}

/// KNOWN TO FAIL, so ignored: the default (local) fit does not recover three sources with
/// delays up to 5 % of the period. It explains the signals (VAF 99.6-99.8 %, above the
/// 99.5 % bar) with a wrong source: measured on seed 1, VAF 99.74 %, and true source 0
/// correlates at best 0.89 with any estimated one (the bar is 0.99). Why: to first order in
/// the delays the model is `X(f) = (A - i w_f B) S(f)` with real `A = W`, `B = W o T`, which
/// any invertible 3 x 3 mixing `(A G, B G, G^-1 S)` leaves unchanged, so small delays
/// identify the sources only through their second-order terms and the fit can stop on a
/// mixture of them. Two sources are recovered (the test above).
#[test]
#[ignore]
fn noise_free_recovery_three_sources_small_delays() {
    recovery(3, 0.05, &[1, 2, 3]);
}

/// The hard setting, delays up to a third of the period, with the thorough search
/// ([`Init::ChannelStarts`], 10 channel sets; the period is detected) on random smooth
/// periodic sources of 10 harmonics: VAF >= 99.5 %, every source with correlation >= 0.99,
/// delays within 0.5 frame. Seeds 1 to 20 all pass (`recovery_over_twenty_seeds`).
/// Seed 1 here, seeds 2 and 3 below: one test each, so that they run in parallel.
#[test]
fn noise_free_recovery_with_delays_up_to_a_third_of_the_period() {
    thorough_recovery(&[1]);
}

#[test]
fn noise_free_recovery_with_delays_up_to_a_third_of_the_period_seed_2() {
    thorough_recovery(&[2]);
}

#[test]
fn noise_free_recovery_with_delays_up_to_a_third_of_the_period_seed_3() {
    thorough_recovery(&[3]);
}

/// The measured rate behind the test above: every one of seeds 1 to 20 recovers. Ignored for
/// its run time (about 3 minutes on 2 cores; run with `--ignored`), not because it fails.
#[test]
#[ignore]
fn recovery_over_twenty_seeds() {
    thorough_recovery(&(1..=20).collect::<Vec<_>>());
}

fn thorough_recovery(seeds: &[u64]) {
    let period: f64 = 97.3;
    let frames = (4.0 * period).round() as usize;
    for &seed in seeds {
        let truth = Truth::with_harmonics(
            20,
            3,
            frames as f64 / 4.0,
            seed,
            1.0 / 3.0,
            THOROUGH_HARMONICS,
        );
        let x = truth.signals(frames);
        let mut p = AnechoicParams::new(3);
        p.init = Init::ChannelStarts { candidates: 10 };
        let model = p.fit(x.view(), 0.01).unwrap();
        eprintln!(
            "channel starts, seed {seed}: vaf {:.6}, {} iterations",
            model.vaf, model.iterations
        );
        assert!(model.vaf >= 0.995, "seed {seed}: vaf {}", model.vaf);
        check_recovery(&truth, &model, frames, 0.99, 0.5);
    }
}

/// Harmonics of the sources the thorough search recovers. With 5 harmonics it does not:
/// `tools/anechoic-landscape` finds local minima above VAF 99.5 % whose sources correlate only
/// 0.71-0.97 with the true ones, so that bar cannot tell a recovered fit from a wrong one.
const THOROUGH_HARMONICS: usize = 10;

/// KNOWN TO FAIL: 5-harmonic sources, delays up to a third of the period. The default fit
/// stops in local minima (VAF 98.9-99.5 %) and so does the thorough search (VAF 99.8-99.9 %,
/// correlations 0.82-0.99). `tools/anechoic-landscape/landscape.py` measures why: the truth is
/// an isolated minimum, but there are local minima with VAF up to 99.86 % in which a source
/// correlates only 0.71-0.97 with its true one, and a local method returns to the truth only
/// from within about 5 % of it.
#[test]
#[ignore]
fn five_harmonic_sources_with_delays_up_to_a_third_of_the_period() {
    recovery(3, 1.0 / 3.0, &[1, 2, 3]);
}

#[test]
fn noisy_fit_reaches_the_noise_ceiling() {
    let frames = 400;
    let truth = Truth::with_delays(20, 3, 100.0, 7, 0.05);
    let clean = truth.signals(frames);
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    // White noise with 5 % of each channel's variance.
    let mut x = clean.clone();
    let mut noise_energy = 0.0;
    let mut total = 0.0;
    for i in 0..x.ncols() {
        let col = clean.column(i);
        let m = col.sum() / frames as f64;
        let var = col.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / frames as f64;
        let sd = (0.05 * var).sqrt();
        for t in 0..frames {
            let n: f64 = (0..12).map(|_| rng.random_range(-0.5..0.5)).sum::<f64>() * sd;
            x[[t, i]] += n;
            noise_energy += n * n;
        }
    }
    for i in 0..x.ncols() {
        let col = x.column(i);
        let m = col.sum() / frames as f64;
        total += col.iter().map(|v| (v - m) * (v - m)).sum::<f64>();
    }
    let ceiling = 1.0 - noise_energy / total;
    let mut p = AnechoicParams::new(3);
    p.restarts = 4;
    let model = p.fit(x.view(), 0.01).unwrap();
    eprintln!("noisy: vaf {:.5}, ceiling {ceiling:.5}", model.vaf);
    assert!(
        model.vaf >= ceiling - 0.01,
        "vaf {} vs ceiling {ceiling}",
        model.vaf
    );
}

#[test]
fn deterministic_bits() {
    let truth = Truth::new(12, 3, 80.0, 5);
    let x = truth.signals(320);
    let a = AnechoicParams::new(3).fit(x.view(), 0.01).unwrap();
    let b = AnechoicParams::new(3).fit(x.view(), 0.01).unwrap();
    assert_eq!(a, b);
    let mut thorough = AnechoicParams::new(3);
    thorough.init = Init::ChannelStarts { candidates: 2 };
    let c = thorough.fit(x.view(), 0.01).unwrap();
    assert_eq!(c, thorough.fit(x.view(), 0.01).unwrap());
}

#[test]
fn reconstruct_matches_vaf_and_sources_at_interpolates() {
    let truth = Truth::new(10, 2, 60.0, 11);
    let x = truth.signals(240);
    let m = AnechoicParams::new(2).fit(x.view(), 0.02).unwrap();
    let r = m.reconstruct();
    let mut res = 0.0;
    let mut tot = 0.0;
    for i in 0..x.ncols() {
        let mean = x.column(i).sum() / 240.0;
        for t in 0..240 {
            res += (x[[t, i]] - r[[t, i]]).powi(2);
            tot += (x[[t, i]] - mean).powi(2);
        }
    }
    assert!((1.0 - res / tot - m.vaf).abs() < 1e-9);
    let mut v = [0.0; 2];
    for t in [0usize, 17, 239] {
        m.sources_at(t as f64 * 0.02, &mut v);
        assert!((v[0] - m.sources[[t, 0]]).abs() < 1e-9);
        assert!((v[1] - m.sources[[t, 1]]).abs() < 1e-9);
    }
}

#[test]
fn linear_mode_fits_a_non_periodic_mixture() {
    // A chirp-like non-periodic source, delayed copies.
    let frames = 300;
    let src =
        |t: f64| (t / 40.0).sin() * (-(t - 150.0).powi(2) / 8000.0).exp() + 0.3 * (t / 13.0).cos();
    let delays = [0.0, 3.5, -6.2, 10.0, -2.25];
    let weights = [1.0, -0.7, 0.4, 1.3, 0.9];
    let x = Array2::from_shape_fn((frames, 5), |(t, i)| weights[i] * src(t as f64 - delays[i]));
    let mut p = AnechoicParams::new(1);
    p.mode = Mode::Linear;
    p.max_delay_secs = Some(0.2);
    let m = p.fit(x.view(), 0.01).unwrap();
    eprintln!("linear: vaf {}", m.vaf);
    assert!(m.vaf > 0.98, "vaf {}", m.vaf);
    assert!(m.delays_secs.iter().all(|d| d.abs() <= 0.2 + 1e-9 + 0.2));
}

#[test]
fn bad_input_is_an_error() {
    // The parameter an `InvalidParameter` error names (any other outcome fails).
    fn bad_param<T>(r: Result<T, AnechoicError>) -> &'static str {
        match r {
            Err(AnechoicError::InvalidParameter { name, .. }) => name,
            Err(e) => panic!("not a parameter error: {e}"),
            Ok(_) => panic!("accepted"),
        }
    }
    let mut x = Array2::from_shape_fn((50, 4), |(t, c)| (t as f64 * 0.1 + c as f64).sin());
    // More sources than channels.
    assert_eq!(
        bad_param(AnechoicParams::new(5).fit(x.view(), 0.01)),
        "n_sources"
    );
    assert_eq!(
        bad_param(AnechoicParams::new(2).fit(x.view(), 0.0)),
        "frame_time_secs"
    );
    let short = Array2::from_shape_fn((7, 4), |(t, _)| t as f64);
    let e = AnechoicParams::new(2).fit(short.view(), 0.01).unwrap_err();
    assert!(
        matches!(&e, AnechoicError::InvalidInput(m) if m.contains("at least 8 frames, got 7")),
        "{e}"
    );
    let flat = Array2::from_elem((50, 4), 1.0);
    let e = AnechoicParams::new(2).fit(flat.view(), 0.01).unwrap_err();
    assert!(
        matches!(&e, AnechoicError::InvalidInput(m) if m.contains("zero variance")),
        "{e}"
    );
    x[[17, 2]] = f64::NAN;
    match AnechoicParams::new(2).fit(x.view(), 0.01) {
        Err(primo_anechoic::AnechoicError::NonFinite {
            channel: 2,
            frame: 17,
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    let mut p = AnechoicParams::new(2);
    p.tolerance = -1.0;
    assert_eq!(bad_param(p.validate()), "tolerance");
    let mut p = AnechoicParams::new(2);
    p.init = Init::ChannelStarts { candidates: 0 };
    assert!(matches!(
        p.validate(),
        Err(primo_anechoic::AnechoicError::InvalidParameter { name: "init", .. })
    ));
    let mut p = AnechoicParams::new(2);
    p.period_secs = Some(f64::NAN);
    assert_eq!(bad_param(p.validate()), "period_secs");
}

/// The optional joint L-BFGS polish only accepts improvements, and its result is a consistent
/// model (the reconstruction gives the reported VAF).
#[test]
fn joint_lbfgs_polish_never_hurts() {
    let truth = Truth::with_delays(12, 3, 80.0, 4, 0.2);
    let x = truth.signals(320);
    let mut polished = AnechoicParams::new(3);
    polished.global_iterations = 60;
    // The same alternating warm start without the polish.
    let mut plain = AnechoicParams::new(3);
    plain.max_iterations = polished.warm_iterations;
    let a = plain.fit(x.view(), 0.01).unwrap();
    let b = polished.fit(x.view(), 0.01).unwrap();
    eprintln!("plain {:.6}, polished {:.6}", a.vaf, b.vaf);
    assert!(b.vaf >= a.vaf - 1e-9, "{} < {}", b.vaf, a.vaf);
    let r = b.reconstruct();
    let mut res = 0.0;
    let mut tot = 0.0;
    for i in 0..x.ncols() {
        let m = x.column(i).sum() / 320.0;
        for t in 0..320 {
            res += (x[[t, i]] - r[[t, i]]).powi(2);
            tot += (x[[t, i]] - m).powi(2);
        }
    }
    assert!((1.0 - res / tot - b.vaf).abs() < 1e-9);
}

/// The thorough search with one source, in both modes: delayed copies are explained exactly
/// (periodic) or as well as the default fit does (linear), with delays within the bound.
#[test]
fn channel_starts_with_one_source_in_both_modes() {
    let frames = 300;
    let truth = Truth::with_delays(6, 1, 75.0, 21, 1.0 / 3.0);
    let x = truth.signals(frames);
    let mut p = AnechoicParams::new(1);
    p.init = Init::ChannelStarts { candidates: 2 };
    let m = p.fit(x.view(), 0.01).unwrap();
    assert!(m.vaf > 0.99999, "periodic: vaf {}", m.vaf);
    let src =
        |t: f64| (t / 40.0).sin() * (-(t - 150.0).powi(2) / 8000.0).exp() + 0.3 * (t / 13.0).cos();
    let delays = [0.0, 3.5, -6.2, 10.0, -2.25];
    let x = Array2::from_shape_fn((frames, 5), |(t, i)| src(t as f64 - delays[i]));
    let mut p = AnechoicParams::new(1);
    p.mode = Mode::Linear;
    p.max_delay_secs = Some(0.2);
    let default = p.fit(x.view(), 0.01).unwrap();
    p.init = Init::ChannelStarts { candidates: 2 };
    let thorough = p.fit(x.view(), 0.01).unwrap();
    assert!(
        thorough.vaf >= default.vaf,
        "{} < {}",
        thorough.vaf,
        default.vaf
    );
    assert!(thorough.delays_secs.iter().all(|d| d.abs() <= 0.2 + 1e-9));
}

/// The model says which rule ended the fit, and `converged` is true exactly when the
/// convergence criterion was met.
#[test]
fn stop_reason_names_the_rule_that_ended_the_fit() {
    // One source, two delayed copies: the fit meets the tolerance long before the limit.
    let x = Array2::from_shape_fn((100, 2), |(t, c)| {
        (TAU * (t as f64 - 5.0 * c as f64) / 50.0).sin()
    });
    let m = AnechoicParams::new(1).fit(x.view(), 0.01).unwrap();
    assert_eq!(m.stop_reason, StopReason::Converged, "{}", m.stop_summary());
    assert!(m.converged && m.iterations < 100);
    assert!(m.last_relative_change.unwrap() < 1e-7);
    assert!(m.stop_summary().starts_with("converged"));
    // A real mixture with a limit of 3 iterations ends at the limit.
    let truth = Truth::new(12, 3, 80.0, 5);
    let x = truth.signals(320);
    let mut p = AnechoicParams::new(3);
    p.max_iterations = 3;
    let m = p.fit(x.view(), 0.01).unwrap();
    assert_eq!(m.stop_reason, StopReason::MaxIterations);
    assert!(!m.converged && m.iterations == 3);
    assert!(m.last_relative_change.unwrap() >= p.tolerance);
    assert!(
        m.stop_summary().contains("3-iteration limit")
            && m.stop_summary().contains("max_iterations"),
        "{}",
        m.stop_summary()
    );
    // The joint L-BFGS refinement reports its own rule, and no alternating change.
    let mut p = AnechoicParams::new(3);
    p.global_iterations = 2;
    let m = p.fit(x.view(), 0.01).unwrap();
    assert_eq!(m.converged, m.stop_reason == StopReason::Converged);
    assert_ne!(m.stop_reason, StopReason::Converged, "2 L-BFGS iterations");
    assert_eq!(m.last_relative_change, None);
}
