//! The alternating fit from one start: coordinate passes over every channel's weights and
//! delays, least-squares sources, until the relative change of the error is below the
//! tolerance or the iteration limit is reached; optionally the joint L-BFGS refinement after.

use crate::joint::polish;
use crate::params::{AnechoicParams, StopReason};
use crate::problem::{ChannelScratch, Problem, State2, energies, normalise_scale};
use primo_fourier::{Fourier, good_fft_len};

/// The outcome of one start.
pub(crate) struct RunResult {
    pub(crate) st: State2,
    pub(crate) energy: f64,
    pub(crate) iterations: usize,
    pub(crate) stop: StopReason,
    /// Relative change of the error over the last alternating iteration (`None` when the run
    /// ended in L-BFGS or made no alternating iteration).
    pub(crate) last_change: Option<f64>,
}

pub(crate) fn run(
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
    let mut stop = StopReason::MaxIterations;
    let mut last_change = None;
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
        last_change = Some(change);
        if change < params.tolerance {
            stop = StopReason::Converged;
            break;
        }
    }
    // Joint L-BFGS over every weight and delay (sources by variable projection).
    if params.global_iterations > 0
        && let Some((n, done)) = polish(prob, &mut st, params.global_iterations, params.tolerance)
    {
        iterations += n;
        stop = done;
        last_change = None;
    }
    energy = energy.min(prob.residual_energy(&st, &mut scratch.model));
    RunResult {
        st,
        energy,
        iterations,
        stop,
        last_change,
    }
}

/// Size of the coarse correlation FFT for a model of `len` samples analysed up to bin `half`.
pub(crate) fn coarse_len(len: usize, half: usize) -> usize {
    good_fft_len(4 * half + 8).min(len)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::fixtures::{periodic_problem, spectra};
    use ndarray::Array2;
    use primo_fourier::Complex64;
    use std::f64::consts::TAU;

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
