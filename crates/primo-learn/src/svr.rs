//! Epsilon-SVR with a Gaussian kernel, solved by sequential minimal optimisation over a
//! kernel matrix computed once per kernel width.
//!
//! # The problem
//!
//! For training points `x_k` with targets `z_k` (`k < n`), the epsilon-SVR is the dual
//! (libsvm's formulation, Chang and Lin 2011, section 2.3)
//!
//! ```text
//! min_a  1/2 a^T Q a + p^T a     subject to  y^T a = 0,  0 <= a_t <= C   (t < 2n)
//! ```
//!
//! over `2n` variables: `a_k = alpha_k` with `y_k = +1`, `p_k = eps_loss - z_k`, and
//! `a_{n+k} = alpha*_k` with `y_{n+k} = -1`, `p_{n+k} = eps_loss + z_k`;
//! `Q_st = y_s y_t K(x_{s mod n}, x_{t mod n})` and `K(u, v) = exp(-|u - v|^2 / eps_kernel)`.
//! The learned map is `f(x) = sum_k b_k K(x_k, x) - rho` with `b_k = alpha_k - alpha*_k`.
//!
//! # The solver
//!
//! SMO as in libsvm (Fan, Chen and Lin 2005): each iteration picks the pair `(i, j)` by the
//! second-order working-set selection (`i` the most violating index, `j` the one whose
//! two-variable step lowers the objective most), solves the two-variable problem in closed
//! form with the box clipped, and updates the gradient `G = Q a + p` by two kernel rows. It
//! stops when the largest violation of the optimality conditions, `m(a) - M(a)`, is below
//! the tolerance. `rho` is the mean of `y_t G_t` over the free variables (the middle of the
//! feasible interval when none is free).
//!
//! # Why not linfa-svm
//!
//! linfa-svm solves the same problem with the same selection rule, but it builds a new
//! kernel column (an allocated `Vec`) on every iteration and the grid search paid for each
//! of its 48 fits from scratch. Here the kernel matrix is computed once per kernel width and
//! shared by every source, `C` and loss width of the grid search; the rows are slices of it.
//! `tools/bench/tests/svr_linfa.rs` checks this solver against linfa-svm's on the same data
//! (predictions within the solvers' tolerance; outside the workspace, so `cargo test` does not
//! compile linfa).

use crate::error::LearnError;

/// A symmetric kernel matrix over `n` points, row-major.
#[derive(Debug, Clone)]
pub struct KernelMatrix {
    n: usize,
    values: Vec<f64>,
}

impl KernelMatrix {
    /// The Gaussian kernel `exp(-|u - v|^2 / kernel_eps)` over `points`.
    pub fn gaussian(points: &[[f64; 2]], kernel_eps: f64) -> KernelMatrix {
        let n = points.len();
        let mut values = vec![0.0; n * n];
        for (a, pa) in points.iter().enumerate() {
            values[a * n + a] = 1.0;
            for (b, pb) in points.iter().enumerate().skip(a + 1) {
                let v = gaussian(pa, pb, kernel_eps);
                values[a * n + b] = v;
                values[b * n + a] = v;
            }
        }
        KernelMatrix { n, values }
    }

    /// Row `i` (`K(x_i, x_k)` for every `k`).
    #[inline]
    fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.n..(i + 1) * self.n]
    }

    /// The number of points.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether it is over no points.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }
}

/// `exp(-|u - v|^2 / kernel_eps)`.
#[inline]
pub fn gaussian(u: &[f64; 2], v: &[f64; 2], kernel_eps: f64) -> f64 {
    let (dx, dy) = (u[0] - v[0], u[1] - v[1]);
    (-(dx * dx + dy * dy) / kernel_eps).exp()
}

/// What the solver settles on.
#[derive(Debug, Clone)]
pub struct SvrFit {
    /// `b_k = alpha_k - alpha*_k`, one per training point.
    pub coefficients: Vec<f64>,
    /// `-rho`.
    pub bias: f64,
    /// SMO iterations taken.
    pub iterations: usize,
    /// Whether the optimality gap fell below the tolerance before the iteration cap.
    pub converged: bool,
}

impl SvrFit {
    /// `f(x) = bias + sum_k b_k K(x_k, x)` over the training `points`.
    pub fn predict(&self, points: &[[f64; 2]], kernel_eps: f64, x: &[f64; 2]) -> f64 {
        self.bias
            + points
                .iter()
                .zip(&self.coefficients)
                .filter(|(_, b)| **b != 0.0)
                .map(|(p, b)| b * gaussian(p, x, kernel_eps))
                .sum::<f64>()
    }
}

/// The box settings of one fit.
#[derive(Debug, Clone, Copy)]
pub struct SvrSettings {
    /// The upper bound `C` of every dual variable.
    pub c: f64,
    /// The insensitive-loss width.
    pub loss_eps: f64,
    /// The stopping tolerance on the optimality gap.
    pub tolerance: f64,
}

/// Guards a quadratic coefficient that is not positive (libsvm's `TAU`).
const TAU: f64 = 1e-12;

/// Solve the epsilon-SVR of `targets` over `kernel` (module docs). `source_index` names the
/// source in errors ([`LearnError::Svr`]): a `targets` length other than the kernel's, a
/// non-finite target, `C` or tolerance not positive and finite, a negative loss width, or no
/// points.
pub fn fit(
    source_index: usize,
    kernel: &KernelMatrix,
    targets: &[f64],
    settings: SvrSettings,
) -> Result<SvrFit, LearnError> {
    let n = kernel.len();
    let refuse = |message: String| LearnError::Svr {
        source_index,
        message,
    };
    if targets.len() != n {
        return Err(refuse(format!(
            "{} targets for {} training points",
            targets.len(),
            n
        )));
    }
    let SvrSettings {
        c,
        loss_eps,
        tolerance,
    } = settings;
    for (name, v, ok) in [
        ("C", c, c > 0.0),
        ("the loss width", loss_eps, loss_eps >= 0.0),
        ("the tolerance", tolerance, tolerance > 0.0),
    ] {
        if !v.is_finite() || !ok {
            return Err(refuse(format!(
                "{name} must be positive and finite, not {v}"
            )));
        }
    }
    if let Some(k) = targets.iter().position(|z| !z.is_finite()) {
        return Err(refuse(format!("target {k} is {}", targets[k])));
    }
    if n == 0 {
        return Err(refuse("no training points".into()));
    }
    if kernel.values.iter().any(|v| !v.is_finite()) {
        return Err(refuse(
            "the kernel matrix has a non-finite entry (is the kernel width positive and finite?)"
                .into(),
        ));
    }
    // The variables in two halves: `plus[k] = alpha_k` (y = +1), `minus[k] = alpha*_k`
    // (y = -1); the gradient `G = Q a + p` likewise, starting from `a = 0`.
    let mut plus = vec![0.0; n];
    let mut minus = vec![0.0; n];
    let mut g_plus: Vec<f64> = targets.iter().map(|z| loss_eps - z).collect();
    let mut g_minus: Vec<f64> = targets.iter().map(|z| loss_eps + z).collect();
    let diag: Vec<f64> = (0..n).map(|k| kernel.values[k * (n + 1)]).collect();
    let max_iterations = 10_000_000usize.max(200 * n);
    let mut iterations = 0;
    let mut converged = false;
    let mut first = most_violating(&plus, &minus, &mut g_plus, &mut g_minus, c, None);
    loop {
        let Some(i) = first.index else {
            converged = true;
            break;
        };
        let (i_plus, ik) = (i < n, i % n);
        let ki = kernel.row(ik);
        let Some((j, g_max2)) = partner(
            ki,
            &diag,
            ik,
            first.value,
            &plus,
            &minus,
            &g_plus,
            &g_minus,
            c,
        ) else {
            converged = true;
            break;
        };
        if first.value + g_max2 < tolerance {
            converged = true;
            break;
        }
        if iterations == max_iterations {
            break;
        }
        iterations += 1;
        let (j_plus, jk) = (j < n, j % n);
        let (yi, yj) = (
            if i_plus { 1.0 } else { -1.0 },
            if j_plus { 1.0 } else { -1.0 },
        );
        let q_ij = yi * yj * ki[jk];
        let (old_i, old_j) = (
            if i_plus { plus[ik] } else { minus[ik] },
            if j_plus { plus[jk] } else { minus[jk] },
        );
        let g = |plus_side: bool, k: usize| if plus_side { g_plus[k] } else { g_minus[k] };
        let (ai, aj) = two_variable_step(
            (old_i, old_j),
            (g(i_plus, ik), g(j_plus, jk)),
            (diag[ik], diag[jk], q_ij),
            yi != yj,
            c,
        );
        if i_plus {
            plus[ik] = ai;
        } else {
            minus[ik] = ai;
        }
        if j_plus {
            plus[jk] = aj;
        } else {
            minus[jk] = aj;
        }
        // G_t += Q_it da_i + Q_jt da_j with Q_it = y_i y_t K(i mod n, t mod n), and the next
        // iteration's most violating index found in the same pass.
        let step = Step {
            row_i: ki,
            row_j: kernel.row(jk),
            di: yi * (ai - old_i),
            dj: yj * (aj - old_j),
        };
        first = most_violating(&plus, &minus, &mut g_plus, &mut g_minus, c, Some(step));
    }
    let rho = rho(&plus, &minus, &g_plus, &g_minus, c);
    let coefficients = plus.iter().zip(&minus).map(|(p, m)| p - m).collect();
    Ok(SvrFit {
        coefficients,
        bias: -rho,
        iterations,
        converged,
    })
}

/// One SMO step's change of the gradient: `G += di K_i - ...` (see [`most_violating`]).
#[derive(Clone, Copy)]
struct Step<'a> {
    /// The kernel row of `i mod n`.
    row_i: &'a [f64],
    /// The kernel row of `j mod n`.
    row_j: &'a [f64],
    /// `y_i` times the change of `a_i`.
    di: f64,
    /// `y_j` times the change of `a_j`.
    dj: f64,
}

/// The most violating index of the first half of libsvm's selection.
struct Violating {
    /// `-y_t G_t` at it.
    value: f64,
    /// The index in `0..2n` (`n..2n` for the `alpha*` half); `None` when nothing may move.
    index: Option<usize>,
}

/// The gradient update of the last step (when given: `G_t += y_t (di K_it + dj K_jt)`)
/// and, in the same pass, the index maximising `-y_t G_t` among those that may move up
/// (`alpha_t < C` for `y = +1`, `alpha*_t > 0` for `y = -1`); on ties the later index, as
/// libsvm's loop over `t` takes it.
fn most_violating(
    plus: &[f64],
    minus: &[f64],
    g_plus: &mut [f64],
    g_minus: &mut [f64],
    c: f64,
    step: Option<Step<'_>>,
) -> Violating {
    let n = plus.len();
    let (mut best_p, mut at_p) = (f64::NEG_INFINITY, None);
    let (mut best_m, mut at_m) = (f64::NEG_INFINITY, None);
    for k in 0..n {
        if let Some(Step {
            row_i,
            row_j,
            di,
            dj,
        }) = step
        {
            let d = di * row_i[k] + dj * row_j[k];
            g_plus[k] += d;
            g_minus[k] -= d;
        }
        if plus[k] < c && -g_plus[k] >= best_p {
            best_p = -g_plus[k];
            at_p = Some(k);
        }
        if minus[k] > 0.0 && g_minus[k] >= best_m {
            best_m = g_minus[k];
            at_m = Some(n + k);
        }
    }
    match (at_p, at_m) {
        (_, Some(m)) if best_m >= best_p => Violating {
            value: best_m,
            index: Some(m),
        },
        (Some(p), _) => Violating {
            value: best_p,
            index: Some(p),
        },
        (None, m) => Violating {
            value: best_m,
            index: m,
        },
    }
}

/// The second half of libsvm's selection: among the indices that may move down, the one
/// whose two-variable step with `i` lowers the objective most (ties: the later index), and
/// `M`'s side of the optimality gap (`max y_t G_t` over them). `ki`: the kernel row of `i`,
/// `ik = i mod n`, `g_max = -y_i G_i`.
#[allow(clippy::too_many_arguments)]
fn partner(
    ki: &[f64],
    diag: &[f64],
    ik: usize,
    g_max: f64,
    plus: &[f64],
    minus: &[f64],
    g_plus: &[f64],
    g_minus: &[f64],
    c: f64,
) -> Option<(usize, f64)> {
    let n = plus.len();
    let mut g_max2 = f64::NEG_INFINITY;
    let mut obj_min = f64::INFINITY;
    let mut best = None;
    // Q_ii + Q_tt - 2 y_i y_t Q_it = K_ii + K_tt - 2 K_it for either sign of y_t.
    let mut consider = |t: usize, k: usize, grad_diff: f64, best: &mut Option<usize>| {
        if grad_diff > 0.0 {
            let quad = diag[ik] + diag[k] - 2.0 * ki[k];
            let quad = if quad > 0.0 { quad } else { TAU };
            let obj = -(grad_diff * grad_diff) / quad;
            if obj <= obj_min {
                obj_min = obj;
                *best = Some(t);
            }
        }
    };
    for k in 0..n {
        if plus[k] > 0.0 {
            g_max2 = g_max2.max(g_plus[k]);
            consider(k, k, g_max + g_plus[k], &mut best);
        }
    }
    for k in 0..n {
        if minus[k] < c {
            g_max2 = g_max2.max(-g_minus[k]);
            consider(n + k, k, g_max - g_minus[k], &mut best);
        }
    }
    best.map(|j| (j, g_max2))
}

/// The two-variable subproblem of SMO solved in closed form and clipped to the box (libsvm's
/// update): `old` the variables, `grad` their gradients, `quad` `(Q_ii, Q_jj, Q_ij)`,
/// `opposite` whether `y_i != y_j`.
fn two_variable_step(
    old: (f64, f64),
    grad: (f64, f64),
    quad: (f64, f64, f64),
    opposite: bool,
    c: f64,
) -> (f64, f64) {
    let (mut ai, mut aj) = old;
    let (q_ii, q_jj, q_ij) = quad;
    if opposite {
        let delta = (-grad.0 - grad.1) / (q_ii + q_jj + 2.0 * q_ij).max(TAU);
        let diff = ai - aj;
        ai += delta;
        aj += delta;
        if diff > 0.0 {
            if aj < 0.0 {
                aj = 0.0;
                ai = diff;
            }
        } else if ai < 0.0 {
            ai = 0.0;
            aj = -diff;
        }
        if diff > 0.0 {
            if ai > c {
                ai = c;
                aj = c - diff;
            }
        } else if aj > c {
            aj = c;
            ai = c + diff;
        }
    } else {
        let delta = (grad.0 - grad.1) / (q_ii + q_jj - 2.0 * q_ij).max(TAU);
        let sum = ai + aj;
        ai -= delta;
        aj += delta;
        // Clipped to the segment `ai + aj = sum` inside the box, one variable then the other.
        clip_on_sum(&mut ai, &mut aj, sum, c);
        clip_on_sum(&mut aj, &mut ai, sum, c);
    }
    (ai, aj)
}

/// libsvm's clipping of a step along `x + y = sum`: `x` held at `C` when it passed it (if the
/// segment reaches that far), else `y` held at 0 when it passed it.
#[inline]
fn clip_on_sum(x: &mut f64, y: &mut f64, sum: f64, c: f64) {
    if sum > c {
        if *x > c {
            *x = c;
            *y = sum - c;
        }
    } else if *y < 0.0 {
        *y = 0.0;
        *x = sum;
    }
}

/// `rho` from the solution (module docs).
fn rho(plus: &[f64], minus: &[f64], g_plus: &[f64], g_minus: &[f64], c: f64) -> f64 {
    let (mut upper, mut lower) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut free, mut sum) = (0usize, 0.0);
    // y_t G_t with y = +1 (alpha) and y = -1 (alpha*); at the upper bound a +1 variable
    // bounds rho from below and a -1 variable from above, at the lower bound the reverse.
    let halves = [(plus, g_plus, 1.0), (minus, g_minus, -1.0)];
    for (alpha, grad, y) in halves {
        for (a, g) in alpha.iter().zip(grad) {
            let yg = y * g;
            let at_upper = *a >= c;
            if at_upper || *a <= 0.0 {
                if at_upper == (y < 0.0) {
                    upper = upper.min(yg);
                } else {
                    lower = lower.max(yg);
                }
            } else {
                free += 1;
                sum += yg;
            }
        }
    }
    if free > 0 {
        sum / free as f64
    } else {
        0.5 * (upper + lower)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on three rings and a two-harmonic target with a little deterministic noise.
    fn data(n: usize, seed: u64) -> (Vec<[f64; 2]>, Vec<f64>) {
        primo_test_support::svr_rings(n, Some(seed))
    }

    #[test]
    fn the_solution_keeps_the_box_and_the_balance() {
        let (x, y) = data(48, 7);
        let c = 10.0;
        let settings = SvrSettings {
            c,
            loss_eps: 0.01,
            tolerance: 1e-3,
        };
        let m = fit(3, &KernelMatrix::gaussian(&x, 0.1), &y, settings).expect("fits");
        // b_k = alpha_k - alpha*_k with both in [0, C], and sum_k b_k = y^T a = 0.
        assert!(m.coefficients.iter().all(|b| b.abs() <= c + 1e-12));
        let sum: f64 = m.coefficients.iter().sum();
        assert!(sum.abs() < 1e-9, "{sum}");
        // Inside the tube up to the tolerance: most training points are within the loss width.
        let within = x
            .iter()
            .zip(&y)
            .filter(|(p, t)| (m.predict(&x, 0.1, p) - **t).abs() <= 0.01 + 1e-3)
            .count();
        assert!(within * 2 > x.len(), "{within} of {}", x.len());
    }

    #[test]
    fn a_constant_target_is_its_own_bias() {
        let (x, _) = data(16, 1);
        let y = vec![0.7; x.len()];
        let settings = SvrSettings {
            c: 10.0,
            loss_eps: 0.01,
            tolerance: 1e-3,
        };
        let m = fit(0, &KernelMatrix::gaussian(&x, 0.1), &y, settings).expect("fits");
        assert!(m.coefficients.iter().all(|b| *b == 0.0));
        assert!((m.bias - 0.7).abs() <= 0.01 + 1e-12, "{}", m.bias);
    }

    #[test]
    fn bad_settings_and_targets_are_refused_by_name() {
        let (x, y) = data(8, 2);
        let kernel = KernelMatrix::gaussian(&x, 0.1);
        let ok = SvrSettings {
            c: 10.0,
            loss_eps: 0.01,
            tolerance: 1e-3,
        };
        let message = |r: Result<SvrFit, LearnError>| match r {
            Err(LearnError::Svr {
                source_index: 5,
                message,
            }) => message,
            other => panic!("expected an SVR error for source 5, got {other:?}"),
        };
        for (settings, needle) in [
            (SvrSettings { c: 0.0, ..ok }, "C must be"),
            (SvrSettings { c: f64::NAN, ..ok }, "C must be"),
            (
                SvrSettings {
                    loss_eps: -0.1,
                    ..ok
                },
                "the loss width",
            ),
            (
                SvrSettings {
                    tolerance: 0.0,
                    ..ok
                },
                "the tolerance",
            ),
            (
                SvrSettings {
                    tolerance: f64::INFINITY,
                    ..ok
                },
                "the tolerance",
            ),
        ] {
            let m = message(fit(5, &kernel, &y, settings));
            assert!(m.contains(needle), "{m}");
        }
        let mut bad = y.clone();
        bad[3] = f64::NAN;
        assert!(message(fit(5, &kernel, &bad, ok)).contains("target 3 is NaN"));
        assert!(message(fit(5, &kernel, &y[..4], ok)).contains("4 targets for 24"));
        let wide = KernelMatrix::gaussian(&x, f64::NAN);
        assert!(message(fit(5, &wide, &y, ok)).contains("kernel width"));
        let empty = KernelMatrix::gaussian(&[], 0.1);
        assert!(empty.is_empty());
        assert!(message(fit(5, &empty, &[], ok)).contains("no training points"));
    }
}
