//! The mean cycle's anechoic sources, each learned as a Gaussian-kernel SVR of the
//! oscillator's state.
//!
//! Source `j` is a function of the phase on the limit cycle. It is learned as an
//! epsilon-SVR `s_j(z) = b + sum_k c_k exp(-|z - v_k|^2 / eps)` of the state
//! `z = r (cos phi, sin phi)`, trained at `r` in {0.8, 1.0, 1.2} (the same value at each
//! radius) so that the map stays sensible off the limit cycle. Kernel width, C and the
//! insensitive-loss width come from a grid search that holds out every fourth phase, then a
//! refit on all phases; each fit is [`crate::svr`]'s SMO over a kernel matrix computed once
//! per kernel width.

use crate::error::LearnError;
use crate::hyperparams::TrainParams;
use crate::svr::{self, KernelMatrix, SvrFit, SvrSettings};
use ndarray::Array2;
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
    // The kernel matrix of the held-in points is computed once per kernel width and shared
    // by every source, C and loss width.
    let held_out = |s: usize| s.is_multiple_of(4);
    let xt = training_points(&ph, &radii, &|s| !held_out(s));
    let widths = &params.kernel_eps_grid;
    let kernels = parallel_map(widths.len(), |w| KernelMatrix::gaussian(&xt, widths[w]));
    let errors = parallel_map(
        params.n_sources * grid.len(),
        |job| -> Result<f64, LearnError> {
            let (j, g) = (job / grid.len(), job % grid.len());
            let yt = training_targets(&targets[j], radii.len(), &|s| !held_out(s));
            let w = g / (params.c_grid.len() * params.loss_eps_grid.len());
            let m = svr::fit(j, &kernels[w], &yt, settings(grid[g], 1e-2))?;
            if !m.converged {
                // A setting the solver cannot settle within its iteration cap is not chosen.
                return Ok(f64::INFINITY);
            }
            Ok(ph
                .iter()
                .enumerate()
                .filter(|(s, _)| held_out(*s))
                .map(|(s, phi)| {
                    let z = [phi.cos(), phi.sin()];
                    (m.predict(&xt, grid[g].kernel_eps, &z) - targets[j][s]).powi(2)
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
    let x = training_points(&ph, &radii, &|_| true);
    // The refits' kernel matrices, once per kernel width chosen (sources often share one).
    let mut chosen: Vec<f64> = Vec::new();
    for ch in &choices {
        if !chosen.contains(&ch.kernel_eps) {
            chosen.push(ch.kernel_eps);
        }
    }
    let full = parallel_map(chosen.len(), |w| KernelMatrix::gaussian(&x, chosen[w]));
    let refits = parallel_map(params.n_sources, |j| -> Result<SourceSvr, LearnError> {
        let y = training_targets(&targets[j], radii.len(), &|_| true);
        let w = chosen
            .iter()
            .position(|e| *e == choices[j].kernel_eps)
            .unwrap_or_default();
        let m = svr::fit(j, &full[w], &y, settings(choices[j], 1e-3))?;
        if !m.converged {
            return Err(LearnError::Svr {
                source_index: j,
                message: format!(
                    "the solver did not converge in {} iterations (kernel width {}, C {}, loss width {})",
                    m.iterations, choices[j].kernel_eps, choices[j].c, choices[j].loss_eps
                ),
            });
        }
        Ok(export_svr(&m, &x, choices[j].kernel_eps))
    });
    let mut svrs = Vec::with_capacity(params.n_sources);
    for r in refits {
        svrs.push(r?);
    }
    Ok((svrs, choices))
}

/// The solver's settings of a grid point, stopping at `tolerance`.
fn settings(choice: SvrChoice, tolerance: f64) -> SvrSettings {
    SvrSettings {
        c: choice.c,
        loss_eps: choice.loss_eps,
        tolerance,
    }
}

/// Training points `r (cos phi, sin phi)` at every radius for the phases `keep` accepts.
fn training_points(phases: &[f64], radii: &[f64], keep: &dyn Fn(usize) -> bool) -> Vec<[f64; 2]> {
    phases
        .iter()
        .enumerate()
        .filter(|(s, _)| keep(*s))
        .flat_map(|(_, phi)| radii.iter().map(move |r| [r * phi.cos(), r * phi.sin()]))
        .collect()
}

/// The targets of [`training_points`]: the value at each kept phase, once per radius.
fn training_targets(target: &[f64], radii: usize, keep: &dyn Fn(usize) -> bool) -> Vec<f64> {
    target
        .iter()
        .enumerate()
        .filter(|(s, _)| keep(*s))
        .flat_map(|(_, v)| std::iter::repeat_n(*v, radii))
        .collect()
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

/// The model file's form of a fit: the training points with a non-zero coefficient (above
/// `100 f64::EPSILON`, linfa-svm's threshold), their coefficients and the bias.
fn export_svr(m: &SvrFit, x: &[[f64; 2]], kernel_eps: f64) -> SourceSvr {
    let mut support_vectors = Vec::new();
    let mut coefficients = Vec::new();
    for (p, a) in x.iter().zip(&m.coefficients) {
        if a.abs() > 100.0 * f64::EPSILON {
            support_vectors.push(*p);
            coefficients.push(*a);
        }
    }
    SourceSvr {
        kernel_eps,
        bias: m.bias,
        support_vectors,
        coefficients,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exported_svr_predicts_as_the_fit() {
        let ph = phases(48);
        let x = training_points(&ph, &[0.8, 1.0, 1.2], &|_| true);
        let target: Vec<f64> = ph.iter().map(|a| (2.0 * a).sin() + 0.3 * a.cos()).collect();
        let y = training_targets(&target, 3, &|_| true);
        let choice = SvrChoice {
            kernel_eps: 0.1,
            c: 10.0,
            loss_eps: 0.01,
        };
        let m = svr::fit(
            0,
            &KernelMatrix::gaussian(&x, 0.1),
            &y,
            settings(choice, 1e-3),
        )
        .expect("fits");
        let exported = export_svr(&m, &x, 0.1);
        assert!(exported.support_vectors.len() > 5);
        assert!(exported.support_vectors.len() < x.len());
        for k in 0..40 {
            let (phi, r) = (0.37 * k as f64, 0.7 + 0.015 * k as f64);
            let z = [r * phi.cos(), r * phi.sin()];
            let ours = exported.bias
                + exported
                    .support_vectors
                    .iter()
                    .zip(&exported.coefficients)
                    .map(|(v, c)| c * svr::gaussian(v, &z, 0.1))
                    .sum::<f64>();
            let fit = m.predict(&x, 0.1, &z);
            assert!((ours - fit).abs() < 1e-10, "{ours} vs {fit}");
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
