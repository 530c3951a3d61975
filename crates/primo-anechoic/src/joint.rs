//! Joint refinement of every weight and delay by L-BFGS on the variable-projection objective.
//!
//! For fixed weights and delays the sources are linear least-squares solutions per frequency,
//! so the error can be written as a function of the weights and delays alone:
//! `phi(w, tau) = min_S sum_f |X(f) - A(f; w, tau) S(f)|^2`. By the envelope theorem its
//! gradient is the partial derivative at the optimal sources:
//!
//! ```text
//! d phi / d w_ij   = -2 <r_i, exp(-i w_f tau_ij) S_j>
//! d phi / d tau_ij = -2 <r_i, -i w_f w_ij exp(-i w_f tau_ij) S_j>
//! ```
//!
//! with `r = X - A S` and `<a, b> = sum_f 2 Re(a conj(b))`. Optimising all parameters together
//! escapes the slow "swamps" of plain alternation, where sources and delays can only move
//! together.

use crate::params::StopReason;
use crate::problem::{Problem, State2, normalise_scale, solve_complex};
use argmin::core::{CostFunction, Error, Executor, Gradient, State, TerminationReason};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use primo_fourier::Complex64;
use std::cell::RefCell;
use std::f64::consts::TAU;

/// The last evaluation: parameters, error, gradient.
type Evaluation = Option<(Vec<f64>, f64, Vec<f64>)>;

pub(crate) struct GlobalObjective<'a> {
    pub x: &'a [Vec<Complex64>],
    pub omega: &'a [f64],
    pub len: usize,
    pub n_sources: usize,
    /// Delay parameters are `tau * tau_scale` (dimensionless), for conditioning.
    pub tau_scale: f64,
    /// Soft bound on |tau| (frames) for linear mode; `None` in periodic mode.
    pub max_delay: Option<f64>,
    cache: RefCell<Evaluation>,
}

impl<'a> GlobalObjective<'a> {
    pub fn new(
        x: &'a [Vec<Complex64>],
        omega: &'a [f64],
        len: usize,
        n_sources: usize,
        tau_scale: f64,
        max_delay: Option<f64>,
    ) -> Self {
        GlobalObjective {
            x,
            omega,
            len,
            n_sources,
            tau_scale,
            max_delay,
            cache: RefCell::new(None),
        }
    }

    /// Pack weights and delays (frames) into a parameter vector.
    pub fn pack(&self, w: &[Vec<f64>], tau: &[Vec<f64>]) -> Vec<f64> {
        let mut p = Vec::with_capacity(2 * w.len() * self.n_sources);
        for row in w {
            p.extend_from_slice(row);
        }
        for row in tau {
            p.extend(row.iter().map(|t| t * self.tau_scale));
        }
        p
    }

    /// Unpack into weights and delays (frames).
    pub fn unpack(&self, p: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let c = self.x.len();
        let j = self.n_sources;
        let w = (0..c).map(|i| p[i * j..(i + 1) * j].to_vec()).collect();
        let tau = (0..c)
            .map(|i| {
                p[c * j + i * j..c * j + (i + 1) * j]
                    .iter()
                    .map(|v| v / self.tau_scale)
                    .collect()
            })
            .collect();
        (w, tau)
    }

    /// The optimal sources for these weights and delays, the error and its gradient.
    pub fn evaluate(&self, p: &[f64]) -> (f64, Vec<f64>, Vec<Vec<Complex64>>) {
        let c = self.x.len();
        let jn = self.n_sources;
        let h = self.omega.len();
        let (w, tau) = self.unpack(p);
        // Rotors exp(-i w_f tau_ij) by recurrence.
        let step: Vec<Vec<Complex64>> = tau
            .iter()
            .map(|row| {
                row.iter()
                    .map(|t| Complex64::from_polar(1.0, -TAU * t / self.len as f64))
                    .collect()
            })
            .collect();
        let mut aha = vec![Complex64::new(0.0, 0.0); jn * jn];
        let mut ahx = vec![Complex64::new(0.0, 0.0); jn];
        let mut sources = vec![vec![Complex64::new(0.0, 0.0); h]; jn];
        let mut z: Vec<Vec<Complex64>> = step.clone();
        // Pass 1: sources per frequency.
        let mut zf = vec![vec![Complex64::new(0.0, 0.0); jn]; c];
        let mut a_all = vec![Complex64::new(0.0, 0.0); c * jn * h];
        for f in 0..h {
            aha.iter_mut().for_each(|v| *v = Complex64::new(0.0, 0.0));
            ahx.iter_mut().for_each(|v| *v = Complex64::new(0.0, 0.0));
            for i in 0..c {
                for j in 0..jn {
                    zf[i][j] = z[i][j];
                    let a = z[i][j] * w[i][j];
                    a_all[(f * c + i) * jn + j] = a;
                }
                for a in 0..jn {
                    let ca = a_all[(f * c + i) * jn + a].conj();
                    ahx[a] += ca * self.x[i][f];
                    for b in 0..jn {
                        aha[a * jn + b] += ca * a_all[(f * c + i) * jn + b];
                    }
                }
                for j in 0..jn {
                    z[i][j] *= step[i][j];
                }
            }
            let trace: f64 = (0..jn).map(|a| aha[a * jn + a].re).sum();
            let ridge = 1e-12 * trace.max(1e-300) / jn as f64;
            for a in 0..jn {
                aha[a * jn + a] += ridge;
            }
            if solve_complex(&mut aha, &mut ahx, jn) {
                for j in 0..jn {
                    sources[j][f] = ahx[j];
                }
            }
        }
        // Pass 2: residuals, error and gradient.
        let mut err = 0.0;
        let mut grad = vec![0.0; 2 * c * jn];
        for f in 0..h {
            for i in 0..c {
                let base = (f * c + i) * jn;
                let mut r = self.x[i][f];
                for j in 0..jn {
                    r -= a_all[base + j] * sources[j][f];
                }
                err += 2.0 * r.norm_sqr();
                for j in 0..jn {
                    // z * S_j (the rotor is a / w; recompute from a to avoid dividing by w).
                    let zs = if w[i][j] != 0.0 {
                        a_all[base + j] / w[i][j] * sources[j][f]
                    } else {
                        Complex64::from_polar(1.0, -self.omega[f] * tau[i][j]) * sources[j][f]
                    };
                    // <r, zs> and <r, -i w_f w zs>
                    grad[i * jn + j] -= 4.0 * (r.re * zs.re + r.im * zs.im);
                    let d = Complex64::new(0.0, -self.omega[f]) * zs * w[i][j];
                    grad[c * jn + i * jn + j] -= 4.0 * (r.re * d.re + r.im * d.im) / self.tau_scale;
                }
            }
        }
        if let Some(maxd) = self.max_delay {
            // Quadratic penalty outside the delay bound.
            // A constant weight (the data energy), so the penalty's gradient is exact.
            let data: f64 = self.x.iter().flatten().map(|v| 2.0 * v.norm_sqr()).sum();
            let lam = 1e3 * data.max(1e-12) / (maxd * maxd).max(1.0);
            for i in 0..c {
                for j in 0..jn {
                    let t = tau[i][j];
                    let over = t.abs() - maxd;
                    if over > 0.0 {
                        err += lam * over * over;
                        grad[c * jn + i * jn + j] += 2.0 * lam * over * t.signum() / self.tau_scale;
                    }
                }
            }
        }
        (err, grad, sources)
    }

    fn cached(&self, p: &[f64]) -> (f64, Vec<f64>) {
        if let Some((q, e, g)) = self.cache.borrow().as_ref()
            && q.as_slice() == p
        {
            return (*e, g.clone());
        }
        let (e, g, _) = self.evaluate(p);
        *self.cache.borrow_mut() = Some((p.to_vec(), e, g.clone()));
        (e, g)
    }
}

impl CostFunction for GlobalObjective<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Vec<f64>) -> Result<f64, Error> {
        let (e, _) = self.cached(p);
        if e.is_finite() {
            Ok(e)
        } else {
            Err(Error::msg("non-finite error"))
        }
    }
}

impl Gradient for GlobalObjective<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, p: &Vec<f64>) -> Result<Vec<f64>, Error> {
        Ok(self.cached(p).1)
    }
}

impl Problem<'_> {
    /// The joint L-BFGS objective over every weight and delay.
    fn global_objective(&self) -> GlobalObjective<'_> {
        GlobalObjective::new(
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
}

/// Joint L-BFGS over every weight and delay (sources by variable projection) for at most
/// `max_iterations`; the result replaces `st` only if it is better (and within the delay
/// bound in linear mode). Returns the iterations taken and what stopped the solver (`None`
/// if it could not run).
pub(crate) fn polish(
    prob: &Problem,
    st: &mut State2,
    max_iterations: usize,
    tolerance: f64,
) -> Option<(usize, StopReason)> {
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
    let stop = match res.state.get_termination_reason() {
        Some(TerminationReason::SolverConverged | TerminationReason::TargetCostReached) => {
            StopReason::Converged
        }
        Some(TerminationReason::MaxItersReached) => StopReason::MaxIterations,
        _ => StopReason::SolverStopped,
    };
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
    Some((iterations, stop))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_matches_finite_differences() {
        let (c, jn, len) = (5, 2, 64);
        let h = 20;
        let mut s: u64 = 7;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % 10000) as f64 / 5000.0 - 1.0
        };
        let x: Vec<Vec<Complex64>> = (0..c)
            .map(|_| (0..h).map(|_| Complex64::new(rnd(), rnd())).collect())
            .collect();
        let omega: Vec<f64> = (1..=h).map(|f| TAU * f as f64 / len as f64).collect();
        for max_delay in [None, Some(1.0)] {
            let obj = GlobalObjective::new(&x, &omega, len, jn, 0.3, max_delay);
            let p: Vec<f64> = (0..2 * c * jn).map(|_| rnd() * 3.0).collect();
            let (cost, g, _) = obj.evaluate(&p);
            for k in 0..p.len() {
                let mut a = p.clone();
                let mut b = p.clone();
                let eps = 1e-6;
                a[k] += eps;
                b[k] -= eps;
                let fd = (obj.evaluate(&a).0 - obj.evaluate(&b).0) / (2.0 * eps);
                // Central differences lose about cost * 1e-16 / eps to round-off.
                let tol = 1e-6 * (1.0 + fd.abs()) + 1e-14 * cost / eps;
                assert!(
                    (fd - g[k]).abs() <= tol,
                    "{max_delay:?} param {k}: analytic {} vs numeric {fd}",
                    g[k]
                );
            }
        }
    }
}
