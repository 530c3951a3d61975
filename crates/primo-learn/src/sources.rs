//! The mean cycle's anechoic sources, each learned as a Gaussian-kernel SVR of the
//! oscillator's state.
//!
//! Source `j` is a function of the phase on the limit cycle. It is learned as an
//! epsilon-SVR `s_j(z) = b + sum_k c_k exp(-|z - v_k|^2 / eps)` of the state
//! `z = r (cos phi, sin phi)`, trained at `r` in {0.8, 1.0, 1.2} (the same value at each
//! radius) so that the map stays sensible off the limit cycle. Kernel width, C and the
//! insensitive-loss width come from a grid search that holds out every fourth phase, then a
//! refit on all phases.

use crate::error::LearnError;
use crate::hyperparams::TrainParams;
use linfa::prelude::*;
use linfa_svm::Svm;
use ndarray::{Array1, Array2};
use primo_anechoic::{AnechoicModel, AnechoicParams};
use primo_model::SourceSvr;
use std::f64::consts::TAU;

/// What the grid search chose for one source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SvrChoice {
    /// Kernel width `eps`.
    pub kernel_eps: f64,
    /// C.
    pub c: f64,
    /// Insensitive-loss width.
    pub loss_eps: f64,
}

/// The sources of a mean cycle and their SVRs.
#[derive(Debug, Clone)]
pub struct LearnedSources {
    /// The anechoic fit of the mean cycle.
    pub anechoic: AnechoicModel,
    /// One SVR per source.
    pub svrs: Vec<SourceSvr>,
    /// The grid search's choice per source.
    pub choices: Vec<SvrChoice>,
}

/// Phases `2 pi s / n` of the `n` samples of a cycle.
pub fn phases(n: usize) -> Vec<f64> {
    (0..n).map(|s| TAU * s as f64 / n as f64).collect()
}

/// Separate the mean cycle (`n x channels`, one period of `period_secs`) into sources and
/// learn an SVR per source.
pub fn learn_sources(
    mean_cycle: &Array2<f64>,
    period_secs: f64,
    params: &TrainParams,
) -> Result<LearnedSources, LearnError> {
    let n = mean_cycle.nrows();
    let cycle_dt = period_secs / n as f64;
    let anechoic = AnechoicParams::new(params.n_sources)
        .fit(mean_cycle.view(), cycle_dt)
        .map_err(|error| LearnError::Anechoic {
            clip: "the mean cycle".into(),
            error,
        })?;
    let (svrs, choices) = learn_svrs(&anechoic, params)?;
    Ok(LearnedSources {
        anechoic,
        svrs,
        choices,
    })
}

/// One SVR per source of `anechoic` (sources sampled at `n` phases of one cycle), with the
/// grid search of [`learn_sources`]; `params.n_sources` must be the model's source count.
pub fn learn_svrs(
    anechoic: &AnechoicModel,
    params: &TrainParams,
) -> Result<(Vec<SourceSvr>, Vec<SvrChoice>), LearnError> {
    learn_svrs_on_circle(&anechoic.sources, params)
}

/// One SVR per column of `sources` (`n x sources`: each source at the `n` phases
/// `2 pi s / n` of one turn of the limit cycle), with the grid search of [`learn_sources`].
pub fn learn_svrs_on_circle(
    sources: &Array2<f64>,
    params: &TrainParams,
) -> Result<(Vec<SourceSvr>, Vec<SvrChoice>), LearnError> {
    let n = sources.nrows();
    let ph = phases(n);
    let radii = [0.8, 1.0, 1.2];
    let targets: Vec<Vec<f64>> = (0..params.n_sources)
        .map(|j| (0..n).map(|s| sources[[s, j]]).collect())
        .collect();
    let grid: Vec<SvrChoice> = params
        .kernel_eps_grid
        .iter()
        .flat_map(|&kernel_eps| {
            params.c_grid.iter().flat_map(move |&c| {
                params.loss_eps_grid.iter().map(move |&loss_eps| SvrChoice {
                    kernel_eps,
                    c,
                    loss_eps,
                })
            })
        })
        .collect();
    // Grid search: every (source, setting) fit is independent, so they run on all cores;
    // the choice is made afterwards in grid order, so it does not depend on the machine.
    let held_out = |s: usize| s.is_multiple_of(4);
    let (xt, _) = training_set(&ph, &targets[0], &radii, &|s| !held_out(s));
    let errors = parallel_map(
        params.n_sources * grid.len(),
        |job| -> Result<f64, LearnError> {
            let (j, g) = (job / grid.len(), job % grid.len());
            let (_, yt) = training_set(&ph, &targets[j], &radii, &|s| !held_out(s));
            let m = fit_svr(j, &xt, &yt, grid[g], 1e-2)?;
            Ok(ph
                .iter()
                .enumerate()
                .filter(|(s, _)| held_out(*s))
                .map(|(s, phi)| {
                    (m.predict(ndarray::array![phi.cos(), phi.sin()]) - targets[j][s]).powi(2)
                })
                .sum::<f64>())
        },
    );
    let errors = errors
        .into_iter()
        .collect::<Result<Vec<f64>, LearnError>>()?;
    let mut choices = Vec::with_capacity(params.n_sources);
    for j in 0..params.n_sources {
        let mut best = (f64::INFINITY, grid[0]);
        for (g, choice) in grid.iter().enumerate() {
            let e = errors[j * grid.len() + g];
            // Prefer the earlier (simpler) setting on ties: strict improvement only.
            if e < best.0 * (1.0 - 1e-9) {
                best = (e, *choice);
            }
        }
        choices.push(best.1);
    }
    let (x, _) = training_set(&ph, &targets[0], &radii, &|_| true);
    let refits = parallel_map(params.n_sources, |j| -> Result<SourceSvr, LearnError> {
        let (_, y) = training_set(&ph, &targets[j], &radii, &|_| true);
        let m = fit_svr(j, &x, &y, choices[j], 1e-3)?;
        Ok(export_svr(&m, &x, choices[j].kernel_eps))
    });
    let mut svrs = Vec::with_capacity(params.n_sources);
    for r in refits {
        svrs.push(r?);
    }
    Ok((svrs, choices))
}

/// Training points `r (cos phi, sin phi)` at every radius for the phases `keep` accepts,
/// with the target's value at that phase.
fn training_set(
    phases: &[f64],
    target: &[f64],
    radii: &[f64],
    keep: &dyn Fn(usize) -> bool,
) -> (Array2<f64>, Array1<f64>) {
    let mut rows = Vec::new();
    let mut ys = Vec::new();
    for (s, phi) in phases.iter().enumerate() {
        if !keep(s) {
            continue;
        }
        for r in radii {
            rows.push([r * phi.cos(), r * phi.sin()]);
            ys.push(target[s]);
        }
    }
    let x = Array2::from_shape_fn((rows.len(), 2), |(i, k)| rows[i][k]);
    (x, Array1::from(ys))
}

/// One epsilon-SVR fit (linfa-svm, shrinking off, solver tolerance 1e-3).
fn fit_svr(
    j: usize,
    x: &Array2<f64>,
    y: &Array1<f64>,
    ch: SvrChoice,
    tol: f64,
) -> Result<Svm<f64, f64>, LearnError> {
    let ds = Dataset::new(x.clone(), y.clone());
    Svm::<f64, f64>::params()
        .c_svr(ch.c, Some(ch.loss_eps))
        .gaussian_kernel(ch.kernel_eps)
        .eps(tol)
        .shrinking(false)
        .fit(&ds)
        .map_err(|e| LearnError::Svr {
            source_index: j,
            message: e.to_string(),
        })
}

/// `f(0..jobs)` on all cores, results in job order.
fn parallel_map<T: Send>(jobs: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let threads = std::thread::available_parallelism()
        .map(|t| t.get())
        .unwrap_or(1)
        .clamp(1, jobs.max(1));
    let mut out: Vec<T> = Vec::with_capacity(jobs);
    let mut slots: Vec<Option<T>> = (0..jobs).map(|_| None).collect();
    std::thread::scope(|scope| {
        let f = &f;
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                scope.spawn(move || {
                    (t..jobs)
                        .step_by(threads)
                        .map(|i| (i, f(i)))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        for h in handles {
            match h.join() {
                Ok(done) => {
                    for (i, v) in done {
                        slots[i] = Some(v);
                    }
                }
                // A job that panicked panics here, as it would have on one thread.
                Err(payload) => std::panic::resume_unwind(payload),
            }
        }
    });
    out.extend(slots.into_iter().flatten());
    out
}

/// The model file's form of a linfa SVR: the training points with a non-zero coefficient
/// (linfa's own threshold), their coefficients, and `-rho` as the bias. Evaluating
/// `bias + sum c_k exp(-|z - v_k|^2 / eps)` reproduces linfa's prediction.
fn export_svr(m: &Svm<f64, f64>, x: &Array2<f64>, kernel_eps: f64) -> SourceSvr {
    let mut support_vectors = Vec::new();
    let mut coefficients = Vec::new();
    for (i, a) in m.alpha.iter().enumerate() {
        if a.abs() > 100.0 * f64::EPSILON {
            support_vectors.push([x[[i, 0]], x[[i, 1]]]);
            coefficients.push(*a);
        }
    }
    SourceSvr {
        kernel_eps,
        bias: -m.rho,
        support_vectors,
        coefficients,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exported_svr_matches_linfa_prediction() {
        let n = 48;
        let rows: Vec<[f64; 2]> = (0..n)
            .flat_map(|s| {
                let phi = TAU * s as f64 / n as f64;
                [0.8, 1.0, 1.2].map(|r| [r * phi.cos(), r * phi.sin()])
            })
            .collect();
        let x = Array2::from_shape_fn((rows.len(), 2), |(i, k)| rows[i][k]);
        let y = Array1::from_iter(
            rows.iter()
                .map(|r| (r[1].atan2(r[0]) * 2.0).sin() + 0.3 * r[1].atan2(r[0]).cos()),
        );
        let m = Svm::<f64, f64>::params()
            .c_svr(10.0, Some(0.01))
            .gaussian_kernel(0.1)
            .eps(1e-3)
            .shrinking(false)
            .fit(&Dataset::new(x.clone(), y))
            .expect("linfa fits");
        let svr = export_svr(&m, &x, 0.1);
        assert!(svr.support_vectors.len() > 5);
        for k in 0..40 {
            let phi = 0.37 * k as f64;
            let r = 0.7 + 0.015 * k as f64;
            let z = [r * phi.cos(), r * phi.sin()];
            let ours = svr.bias
                + svr
                    .support_vectors
                    .iter()
                    .zip(&svr.coefficients)
                    .map(|(v, c)| {
                        c * (-((z[0] - v[0]).powi(2) + (z[1] - v[1]).powi(2)) / 0.1).exp()
                    })
                    .sum::<f64>();
            let theirs = m.predict(ndarray::array![z[0], z[1]]);
            assert!((ours - theirs).abs() < 1e-10, "{ours} vs {theirs}");
        }
    }

    #[test]
    fn a_two_harmonic_cycle_is_learned_closely() {
        let n = 64;
        let mean = Array2::from_shape_fn((n, 4), |(s, c)| {
            let a = TAU * s as f64 / n as f64;
            (a - 0.3 * c as f64).sin() + 0.3 * (2.0 * a + c as f64).cos()
        });
        let mut p = TrainParams::new();
        p.n_sources = 2;
        let learned = learn_sources(&mean, 1.0, &p).expect("learns");
        assert_eq!(learned.svrs.len(), 2);
        assert!(learned.anechoic.vaf > 0.99, "{}", learned.anechoic.vaf);
    }
}
