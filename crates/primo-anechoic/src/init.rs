//! Start strategies of the local fit ([`Init`](crate::Init)): medoids, greedy, the power
//! spectrum factorisation, and the PCA-greedy race of [`Init::Auto`](crate::Init::Auto).
//! (The thorough channel-start search is module `starts`.)

use crate::alternate::{RunResult, run};
use crate::params::{AnechoicParams, StopReason};
use crate::problem::{ChannelScratch, Problem, State2, add_shifted, energies, inner};
use crate::starts::{ChannelSimilarity, binomial, for_each_combination};
use primo_fourier::Complex64;
use primo_fourier::Fourier;

/// Iterations for which `Init::Auto` runs both starts before finishing the better one.
const AUTO_RACE_ITERATIONS: usize = 20;

/// Medoid start (see [`Init::Medoids`](crate::Init::Medoids)).
pub(crate) fn medoid_state(prob: &Problem, fourier: &mut Fourier) -> State2 {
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
pub(crate) fn greedy(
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
        stop: StopReason::MaxIterations,
        last_change: None,
    })
}

/// Non-negative factorisation `P ~ U V` (multiplicative updates), `P`: channels x bins.
pub(crate) fn nmf(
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

/// [`Init::Auto`](crate::Init::Auto): race the PCA start (`first`) and the greedy start for a few iterations,
/// then finish only the better one.
pub(crate) fn auto_start(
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
    if (win.stop == StopReason::Converged && params.global_iterations == 0) || left == 0 {
        win
    } else {
        let mut rest = params.clone();
        rest.max_iterations = left.max(1);
        let mut r = run(prob, win.st, &rest, fourier);
        r.iterations += win.iterations;
        r
    }
}
