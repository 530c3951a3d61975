//! Contraction bounds for coupled Hopf networks (paper sections 3.4 and 4).
//!
//! For diffusive coupling `dx/dt = f(x) - k (L (x) I_2) x`, the synchronised solution is
//! globally exponentially stable when (eq. 11, 19)
//!
//! ```text
//! lambda_min(V (k L)_s V^T) > sup_x lambda_max(J_s(x)) = mu
//! ```
//!
//! where `V` projects onto the complement of the synchrony subspace. The symmetrised Jacobian
//! of a Hopf oscillator has eigenvalues `mu - r^2` and `mu - 3 r^2`, so the supremum is `mu`.
//! For a symmetric (or balanced) graph `lambda_min(V L_s V^T) = lambda_2(L)`, the algebraic
//! connectivity, so `k_min = mu / lambda_2` and the guaranteed rate is `k lambda_2 - mu`.
//!
//! Leaders (eq. 20-21) give two separate guarantees, reported separately:
//! 1. *group synchrony*: followers converge to each other when
//!    `lambda_min(V (k L_G + alpha I) V^T) = k lambda_2 + alpha > mu` (all followers driven
//!    with the same alpha; the paper's `k N + alpha > 1` for all-to-all groups);
//! 2. *tracking*: every follower converges onto the leader's trajectory when
//!    `lambda_min(k L_G + A) > mu`, `A = diag(alpha_i)`; with uniform alpha this is `alpha > mu`
//!    (`L_G` is singular, so the unprojected minimum is `alpha`).
//!
//! A third condition of section 4.5 concerns a *follower joining a group*: a newcomer coupled
//! with gain `k` to every member of a group that is already synchronised sees
//! `dx_0/dt = f(x_0) - k n (x_0 - x_1)`, which is contracting in `x_0` when `k n > mu`
//! ([`follower_condition`]; with links of total weight `W` it is `k W > mu`).
//!
//! A set-up can sit exactly at a bound (chain of three at `k = 1`: `k lambda2 = mu`). Values
//! within a few rounding errors of the bound ([`AT_BOUND_ULPS`], plus the eigenvalue's
//! residual bound for numeric spectra) are reported *at the bound*: margin exactly 0, the
//! strict condition not met, and `at_bound` set. Closed-form eigenvalues that are integers
//! (by Niven's theorem only `cos(pi r) = 0, +-1/2, +-1` are rational) are returned exactly.
//!
//! All are sufficient, not necessary. For Hopf oscillators near synchrony the phase
//! differences decay at exactly `k lambda_2` (the transverse Floquet exponent), so measured
//! rates sit `mu` above the bound.

use crate::error::DynamicsError;
use crate::graph::Graph;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Largest graph for which dense symmetric eigen-decomposition is used.
pub const DENSE_LIMIT: usize = 2000;

/// A condition `value > mu` counts as met with equality ("at the bound") when
/// `|value - mu| <= AT_BOUND_ULPS * EPSILON * max(|value|, mu)` (plus the eigenvalue's error
/// bound for numeric spectra).
pub const AT_BOUND_ULPS: f64 = 8.0;

/// `value - mu`, and whether it is within `slack` (absolute) plus [`AT_BOUND_ULPS`] of zero;
/// at the bound the margin is exactly 0.
fn margin(value: f64, mu: f64, slack: f64) -> (f64, bool) {
    let tol = AT_BOUND_ULPS * f64::EPSILON * value.abs().max(mu) + slack;
    let d = value - mu;
    if d.abs() <= tol {
        (0.0, true)
    } else {
        (d, false)
    }
}

/// A closed-form eigenvalue that is an integer up to rounding, made exact. Only non-zero
/// integers are snapped: `2 (1 - cos(pi r))` is rational only when it is an integer (Niven),
/// so a value this close to a non-zero integer is that integer; values near 0 (long chains)
/// are left alone.
fn exact(v: f64) -> f64 {
    let r = v.round();
    if r != 0.0 && (v - r).abs() <= 4.0 * f64::EPSILON * r.abs() {
        r
    } else {
        v
    }
}

/// How an eigenvalue was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// A closed form for the graph kind.
    ClosedForm,
    /// Dense symmetric eigen-decomposition.
    Dense,
    /// Lanczos iteration with full re-orthogonalisation.
    Lanczos,
}

impl Method {
    /// `"closed-form"`, `"dense"` or `"lanczos"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::ClosedForm => "closed-form",
            Method::Dense => "dense",
            Method::Lanczos => "lanczos",
        }
    }
}

/// The extreme eigenvalues of the (symmetric part of the) Laplacian on the complement of the
/// synchrony subspace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spectrum {
    /// `lambda_min(V L_s V^T)`: the algebraic connectivity for symmetric graphs.
    pub lambda2: f64,
    /// `lambda_max(L_s)`.
    pub lambda_max: f64,
    /// How they were computed.
    pub method: Method,
    /// Residual norm `||L v - lambda v||` of the lambda2 eigenvector (0 for closed forms).
    pub residual: f64,
}

/// Closed-form `(lambda_2, lambda_max)` of the standard kinds (unit weights).
pub fn closed_form(graph: &Graph) -> Option<(f64, f64)> {
    use std::f64::consts::PI;
    let n = graph.len();
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    Some(match graph {
        Graph::AllToAll { .. } => (nf, nf),
        Graph::Chain { .. } => (
            exact(2.0 * (1.0 - (PI / nf).cos())),
            exact(2.0 * (1.0 + (PI / nf).cos())),
        ),
        Graph::Ring { .. } => {
            let half = (n / 2) as f64;
            (
                exact(2.0 * (1.0 - (2.0 * PI / nf).cos())),
                exact(2.0 * (1.0 - (2.0 * PI * half / nf).cos())),
            )
        }
        Graph::Star { .. } => (if n == 2 { 2.0 } else { 1.0 }, nf),
        Graph::Edges(_) => return None,
    })
}

/// Apply the projected symmetric Laplacian `P L_s P` (`P = I - 1 1^T / n`).
fn projected_apply(graph: &Graph, x: &[f64], y: &mut [f64], tmp: &mut [f64]) {
    let n = x.len();
    let mean = x.iter().sum::<f64>() / n as f64;
    for (t, v) in tmp.iter_mut().zip(x) {
        *t = v - mean;
    }
    graph.symmetric_laplacian_apply(tmp, y);
    let mean = y.iter().sum::<f64>() / n as f64;
    y.iter_mut().for_each(|v| *v -= mean);
}

/// The spectrum of a graph: closed form for the standard kinds, dense eigen up to
/// [`DENSE_LIMIT`] oscillators, Lanczos beyond.
pub fn spectrum(graph: &Graph) -> Result<Spectrum, DynamicsError> {
    let n = graph.len();
    if n < 2 {
        return Err(DynamicsError::param(
            "n",
            format!("synchrony needs at least 2 oscillators, got {n}"),
        ));
    }
    if let Some((l2, lmax)) = closed_form(graph) {
        return Ok(Spectrum {
            lambda2: l2,
            lambda_max: lmax,
            method: Method::ClosedForm,
            residual: 0.0,
        });
    }
    let mut s = if n <= DENSE_LIMIT {
        dense_spectrum(graph)
    } else {
        lanczos_spectrum(graph, 400)
    };
    // Below the eigensolvers' precision a lambda2 is zero (a disconnected graph's is exactly
    // zero; the solvers give +-1e-14), so it prints as 0, not -1.8e-14.
    if s.lambda2.abs() <= 1e-10 * s.lambda_max.abs().max(1.0) {
        s.lambda2 = 0.0;
    }
    Ok(s)
}

/// Dense computation (any graph with `n <= DENSE_LIMIT`; used to check the closed forms).
pub fn dense_spectrum(graph: &Graph) -> Spectrum {
    let n = graph.len();
    let l = graph.laplacian();
    let ls = (&l + l.transpose()) * 0.5;
    let p = DMatrix::<f64>::identity(n, n) - DMatrix::from_element(n, n, 1.0 / n as f64);
    let lmax_all = SymmetricEigen::new(ls.clone()).eigenvalues.max();
    // Lift the synchrony direction far above the spectrum so the minimum is on its complement.
    let lift = 2.0 * lmax_all.abs() + 1.0;
    let m = &p * &ls * &p + DMatrix::from_element(n, n, lift / n as f64);
    let eig = SymmetricEigen::new(m.clone());
    let imin = eig.eigenvalues.imin();
    let l2 = eig.eigenvalues[imin];
    let v: DVector<f64> = eig.eigenvectors.column(imin).into_owned();
    let residual = (&m * &v - &v * l2).norm();
    Spectrum {
        lambda2: l2,
        lambda_max: lmax_all,
        method: Method::Dense,
        residual,
    }
}

/// Lanczos with full re-orthogonalisation on `P L_s P`, started from a fixed
/// pseudo-random vector orthogonal to `1`; at most `max_iter` iterations.
pub fn lanczos_spectrum(graph: &Graph, max_iter: usize) -> Spectrum {
    let n = graph.len();
    let m = max_iter.min(n - 1).max(1);
    let mut q: Vec<Vec<f64>> = Vec::with_capacity(m + 1);
    let mut alpha = Vec::with_capacity(m);
    let mut beta: Vec<f64> = Vec::with_capacity(m);
    let mut v: Vec<f64> = (0..n)
        .map(|i| {
            let x = (i as u64)
                .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                .rotate_left(17);
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect();
    let mean = v.iter().sum::<f64>() / n as f64;
    v.iter_mut().for_each(|x| *x -= mean);
    let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    v.iter_mut().for_each(|x| *x /= norm);
    q.push(v);
    let mut w = vec![0.0; n];
    let mut tmp = vec![0.0; n];
    for j in 0..m {
        projected_apply(graph, &q[j], &mut w, &mut tmp);
        let a: f64 = w.iter().zip(&q[j]).map(|(x, y)| x * y).sum();
        alpha.push(a);
        // Full re-orthogonalisation (twice for stability), including against the
        // synchrony direction 1, which round-off would otherwise bring back.
        for _ in 0..2 {
            let mean = w.iter().sum::<f64>() / n as f64;
            w.iter_mut().for_each(|x| *x -= mean);
            for qi in &q {
                let c: f64 = w.iter().zip(qi).map(|(x, y)| x * y).sum();
                w.iter_mut().zip(qi).for_each(|(x, y)| *x -= c * y);
            }
        }
        let b = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        if j + 1 == m || b < 1e-12 {
            beta.push(b);
            break;
        }
        beta.push(b);
        q.push(w.iter().map(|x| x / b).collect());
    }
    let k = alpha.len();
    let mut t = DMatrix::zeros(k, k);
    for i in 0..k {
        t[(i, i)] = alpha[i];
        if i + 1 < k {
            t[(i, i + 1)] = beta[i];
            t[(i + 1, i)] = beta[i];
        }
    }
    let eig = SymmetricEigen::new(t);
    let imin = eig.eigenvalues.imin();
    let l2 = eig.eigenvalues[imin];
    let lmax = eig.eigenvalues.max();
    // Residual of the Ritz pair: |beta_k * s_k|.
    let residual = (beta[k - 1] * eig.eigenvectors[(k - 1, imin)]).abs();
    Spectrum {
        lambda2: l2,
        lambda_max: lmax,
        method: Method::Lanczos,
        residual,
    }
}

/// The leader's part of a stability question.
#[derive(Debug, Clone, PartialEq)]
pub struct LeaderSpec {
    /// Coupling from the leader into its targets.
    pub alpha: f64,
    /// The driven followers; `None` for all.
    pub targets: Option<Vec<usize>>,
}

/// What contraction theory guarantees for one network.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityReport {
    /// Number of followers (group members).
    pub n: usize,
    /// `sup lambda_max(J_s) = max mu`.
    pub mu: f64,
    /// The group graph's spectrum.
    pub spectrum: Spectrum,
    /// The symmetric-graph value checked against the numeric one (closed-form kinds with
    /// `n <= 500`): `(numeric lambda2, numeric lambda_max)`.
    pub numeric_check: Option<(f64, f64)>,
    /// Whether the graph is symmetric.
    pub symmetric: bool,
    /// Whether the graph is balanced (in-degree = out-degree everywhere).
    pub balanced: bool,
    /// Whether the synchrony test can hold for any k (false when lambda2 <= 0).
    pub applies: bool,
    /// A note when the test does not apply or is unusual.
    pub note: Option<String>,
    /// `mu / lambda2` (infinite when the test does not apply); the given k when it is at
    /// this bound.
    pub k_min: f64,
    /// `mu / n`: the smallest gain with which a newcomer coupled to every member joins the
    /// synchronised group (section 4.5, [`follower_condition`]).
    pub k_min_follower: f64,
    /// With a given k: the group-synchrony analysis.
    pub with_k: Option<GainReport>,
}

impl StabilityReport {
    /// The keys and values `primo stability --json` prints (without `graph`, which the
    /// caller names): the one builder the CLI, the Python binding and the browser engine use.
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::json;
        let mut v = json!({
            "n": self.n,
            "mu": self.mu,
            "lambda2": self.spectrum.lambda2,
            "lambda_max": self.spectrum.lambda_max,
            "method": self.spectrum.method.as_str(),
            "residual": self.spectrum.residual,
            "lambda2_numeric": self.numeric_check.map(|c| c.0),
            "symmetric": self.symmetric,
            "balanced": self.balanced,
            "applies": self.applies,
            "note": self.note,
            "k_min": self.k_min,
            "k_min_follower": self.k_min_follower,
        });
        if let Some(g) = &self.with_k {
            v["k"] = json!(g.k);
            v["contracting"] = json!(g.contracting);
            v["rate_bound_per_sec"] = json!(g.rate_bound_per_sec);
            v["at_bound"] = json!(g.at_bound);
            v["predicted_phase_rate_per_sec"] = json!(g.coupling_min);
            v["follower_joins"] = json!(g.follower.joins);
            v["follower_rate_bound_per_sec"] = json!(g.follower.rate_bound_per_sec);
            v["follower_at_bound"] = json!(g.follower.at_bound);
            if let Some(l) = &g.leader {
                v["leader_alpha"] = json!(l.alpha);
                v["tracks_leader"] = json!(l.tracks_leader);
                v["tracking_rate_bound_per_sec"] = json!(l.tracking_rate_bound_per_sec);
                v["tracking_at_bound"] = json!(l.tracking_at_bound);
                v["group_condition_applies"] = json!(l.group_condition_applies);
                v["k_min_with_leader"] = json!(l.k_min_with_leader);
            }
        }
        v
    }
}

/// The analysis at one coupling gain.
#[derive(Debug, Clone, PartialEq)]
pub struct GainReport {
    /// The gain.
    pub k: f64,
    /// `lambda_min` on the synchrony complement of the coupling matrix (with leader alpha).
    pub coupling_min: f64,
    /// Whether the group-synchrony condition holds (`coupling_min > mu`).
    pub contracting: bool,
    /// `coupling_min - mu` (a guaranteed rate when positive, 1/s; exactly 0 at the bound).
    pub rate_bound_per_sec: f64,
    /// Whether `coupling_min = mu` up to rounding: exactly at the bound, the strict condition
    /// is not met and no rate is guaranteed.
    pub at_bound: bool,
    /// A newcomer coupled with this k to every member (section 4.5).
    pub follower: FollowerReport,
    /// With a leader: the tracking analysis.
    pub leader: Option<LeaderReport>,
}

/// Section 4.5's follower condition: a newcomer coupled with gain `k` to an already
/// synchronised group.
#[derive(Debug, Clone, PartialEq)]
pub struct FollowerReport {
    /// Total weight of the newcomer's links into the group (`n` when coupled to every member
    /// with weight 1).
    pub links: f64,
    /// `k * links`, the newcomer's contraction margin before `mu`.
    pub coupling: f64,
    /// Whether the newcomer is guaranteed to join (`k * links > mu`).
    pub joins: bool,
    /// `k * links - mu` (a guaranteed rate when positive, 1/s; exactly 0 at the bound).
    pub rate_bound_per_sec: f64,
    /// Whether `k * links = mu` up to rounding.
    pub at_bound: bool,
    /// `mu / links`: the smallest gain with which it joins.
    pub k_min: f64,
}

/// The follower condition of section 4.5: a newcomer `x_0` coupled with gain `k` to the
/// members of a synchronised group, links of total weight `links`, obeys
/// `dx_0/dt = f(x_0) - k links (x_0 - x_1)` and converges onto the group when
/// `k links > mu`.
///
/// ```
/// // Three members, the newcomer coupled to all of them: k n > mu.
/// let r = primo_dynamics::follower_condition(1.0, 0.5, 3.0).unwrap();
/// assert!(r.joins && (r.rate_bound_per_sec - 0.5).abs() < 1e-12);
/// let r = primo_dynamics::follower_condition(1.0, 1.0 / 3.0, 3.0).unwrap();
/// assert!(r.at_bound && !r.joins && r.rate_bound_per_sec == 0.0);
/// ```
pub fn follower_condition(mu: f64, k: f64, links: f64) -> Result<FollowerReport, DynamicsError> {
    if !(mu.is_finite() && mu > 0.0) {
        return Err(DynamicsError::param(
            "mu",
            format!("must be a finite number > 0, got {mu}"),
        ));
    }
    if !k.is_finite() {
        return Err(DynamicsError::param(
            "k",
            format!("must be finite, got {k}"),
        ));
    }
    if !(links.is_finite() && links > 0.0) {
        return Err(DynamicsError::param(
            "links",
            format!("the newcomer's link weight must be finite and > 0, got {links}"),
        ));
    }
    let (rate, at_bound) = margin(k * links, mu, 0.0);
    Ok(FollowerReport {
        links,
        coupling: if at_bound { mu } else { k * links },
        joins: !at_bound && k * links > mu,
        rate_bound_per_sec: rate,
        at_bound,
        k_min: if at_bound { k } else { mu / links },
    })
}

/// The tracking guarantee with a leader.
#[derive(Debug, Clone, PartialEq)]
pub struct LeaderReport {
    /// The leader gain.
    pub alpha: f64,
    /// Whether group synchrony condition (1) is meaningful (all followers driven equally).
    pub group_condition_applies: bool,
    /// `lambda_min(k L_s + A)`.
    pub tracking_min: f64,
    /// Whether every follower converges onto the leader (`tracking_min > mu`).
    pub tracks_leader: bool,
    /// `tracking_min - mu` (exactly 0 at the bound).
    pub tracking_rate_bound_per_sec: f64,
    /// Whether `tracking_min = mu` up to rounding (e.g. `alpha = mu`).
    pub tracking_at_bound: bool,
    /// The smallest k that makes condition (1) hold with this alpha: `max(0, (mu - alpha) / lambda2)`.
    pub k_min_with_leader: f64,
}

/// Analyse a network: `mu` is `max_i mu_i`; `k` optional; `leader` optional.
pub fn analyse(
    graph: &Graph,
    mu: f64,
    k: Option<f64>,
    leader: Option<&LeaderSpec>,
) -> Result<StabilityReport, DynamicsError> {
    if !(mu.is_finite() && mu > 0.0) {
        return Err(DynamicsError::param(
            "mu",
            format!("must be a finite number > 0, got {mu}"),
        ));
    }
    if let Some(k) = k
        && !k.is_finite()
    {
        return Err(DynamicsError::param(
            "k",
            format!("must be finite, got {k}"),
        ));
    }
    let n = graph.len();
    let spectrum = spectrum(graph)?;
    let numeric_check = if spectrum.method == Method::ClosedForm && n <= 500 {
        let d = dense_spectrum(graph);
        Some((d.lambda2, d.lambda_max))
    } else {
        None
    };
    let symmetric = graph.is_symmetric();
    let balanced = graph.is_balanced();
    let applies = spectrum.lambda2 > 1e-12;
    let mut note = None;
    if !applies {
        note = Some(if symmetric {
            "the graph is disconnected (lambda2 = 0): no coupling strength can synchronise it"
                .to_string()
        } else {
            format!(
                "the directed graph's projected symmetric part is not positive definite (lambda_min = {:.4}): the contraction test does not apply",
                spectrum.lambda2
            )
        });
    } else if !symmetric && !balanced {
        note = Some(
            "directed and unbalanced: lambda2 here is lambda_min(V L_s V^T), still a sufficient test but usually conservative"
                .to_string(),
        );
    } else if !symmetric {
        note = Some(
            "directed but balanced: L_s is the Laplacian of the symmetrised graph".to_string(),
        );
    }
    let k_min = if applies {
        mu / spectrum.lambda2
    } else {
        f64::INFINITY
    };
    let with_k = match k {
        None => None,
        Some(k) => {
            // Minimum of k L_s on the synchrony complement: k lambda2 for k >= 0, k lambda_max below.
            let kl = if k >= 0.0 {
                k * spectrum.lambda2
            } else {
                k * spectrum.lambda_max
            };
            let leader_report = match leader {
                None => None,
                Some(spec) => {
                    if !(spec.alpha.is_finite() && spec.alpha >= 0.0) {
                        return Err(DynamicsError::param(
                            "alpha",
                            format!("must be finite and >= 0, got {}", spec.alpha),
                        ));
                    }
                    Some(leader_report(graph, &spectrum, mu, k, spec)?)
                }
            };
            let alpha_uniform = leader
                .filter(|s| s.targets.is_none())
                .map(|s| s.alpha)
                .unwrap_or(0.0);
            let coupling_min = kl + alpha_uniform;
            let (rate, at_bound) = margin(coupling_min, mu, k.abs() * spectrum.residual);
            let leader_report = leader_report.map(|mut l| {
                if at_bound && l.group_condition_applies {
                    l.k_min_with_leader = k;
                }
                l
            });
            Some(GainReport {
                k,
                coupling_min: if at_bound { mu } else { coupling_min },
                contracting: applies && !at_bound && coupling_min > mu,
                rate_bound_per_sec: rate,
                at_bound,
                follower: follower_condition(mu, k, n as f64)?,
                leader: leader_report,
            })
        }
    };
    // At the bound of `k lambda2 > mu` (no uniform leader term), k is k_min up to rounding.
    let uniform_leader = leader.is_some_and(|s| s.targets.is_none());
    let k_min = match &with_k {
        Some(g) if g.at_bound && !uniform_leader => g.k,
        _ => k_min,
    };
    Ok(StabilityReport {
        n,
        mu,
        spectrum,
        numeric_check,
        symmetric,
        balanced,
        applies,
        note,
        k_min,
        k_min_follower: mu / n as f64,
        with_k,
    })
}

fn leader_report(
    graph: &Graph,
    spectrum: &Spectrum,
    mu: f64,
    k: f64,
    spec: &LeaderSpec,
) -> Result<LeaderReport, DynamicsError> {
    let n = graph.len();
    let tracking_min = match &spec.targets {
        None => {
            if k >= 0.0 {
                spec.alpha
            } else {
                spec.alpha + k * spectrum.lambda_max
            }
        }
        Some(t) => {
            if let Some(bad) = t.iter().find(|&&i| i >= n) {
                return Err(DynamicsError::param(
                    "targets",
                    format!("follower {bad} is out of range (0..{})", n - 1),
                ));
            }
            if n > DENSE_LIMIT {
                return Err(DynamicsError::param(
                    "targets",
                    format!(
                        "a leader with listed targets is analysed densely, up to {DENSE_LIMIT} followers"
                    ),
                ));
            }
            let l = graph.laplacian();
            let mut m = (&l + l.transpose()) * (0.5 * k);
            for &i in t {
                m[(i, i)] += spec.alpha;
            }
            SymmetricEigen::new(m).eigenvalues.min()
        }
    };
    // Listed targets: a dense eigenvalue, accurate to a few ulps of the matrix's norm.
    let slack = match &spec.targets {
        None => 0.0,
        Some(_) => AT_BOUND_ULPS * f64::EPSILON * (k.abs() * spectrum.lambda_max + spec.alpha),
    };
    let (tracking_rate, tracking_at_bound) = margin(tracking_min, mu, slack);
    Ok(LeaderReport {
        alpha: spec.alpha,
        group_condition_applies: spec.targets.is_none(),
        tracking_min: if tracking_at_bound { mu } else { tracking_min },
        tracks_leader: !tracking_at_bound && tracking_min > mu,
        tracking_rate_bound_per_sec: tracking_rate,
        tracking_at_bound,
        k_min_with_leader: if spectrum.lambda2 > 0.0 {
            ((mu - spec.alpha) / spectrum.lambda2).max(0.0)
        } else {
            f64::INFINITY
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::GraphKind;

    #[test]
    fn closed_forms_match_dense_eigenvalues() {
        for kind in GraphKind::ALL {
            for n in 3..=40 {
                let g = Graph::standard(kind, n).unwrap();
                let (l2, lmax) = closed_form(&g).unwrap();
                let d = dense_spectrum(&g);
                assert!(
                    (d.lambda2 - l2).abs() < 1e-9,
                    "{} n={n}: {} vs {l2}",
                    kind.name(),
                    d.lambda2
                );
                assert!(
                    (d.lambda_max - lmax).abs() < 1e-9,
                    "{} n={n}: max {} vs {lmax}",
                    kind.name(),
                    d.lambda_max
                );
            }
        }
    }

    #[test]
    fn paper_bounds() {
        let all3 = Graph::standard(GraphKind::AllToAll, 3).unwrap();
        let r = analyse(&all3, 1.0, Some(0.334), None).unwrap();
        assert!((r.k_min - 1.0 / 3.0).abs() < 1e-12);
        assert!(r.with_k.as_ref().unwrap().contracting);
        let r = analyse(&all3, 1.0, Some(0.111), None).unwrap();
        assert!(!r.with_k.unwrap().contracting);
        let chain3 = Graph::standard(GraphKind::Chain, 3).unwrap();
        let r = analyse(&chain3, 1.0, None, None).unwrap();
        assert!((r.k_min - 1.0).abs() < 1e-12);
        let star = Graph::standard(GraphKind::Star, 6).unwrap();
        assert!((analyse(&star, 1.0, None, None).unwrap().k_min - 1.0).abs() < 1e-12);
        // Leader with a 4-member all-to-all group: k N + alpha > 1.
        let g4 = Graph::standard(GraphKind::AllToAll, 4).unwrap();
        let lead = LeaderSpec {
            alpha: 1.0,
            targets: None,
        };
        let r = analyse(&g4, 1.0, Some(0.01), Some(&lead)).unwrap();
        let wk = r.with_k.unwrap();
        assert!(wk.contracting);
        assert!((wk.coupling_min - 1.04).abs() < 1e-12);
        let lr = wk.leader.unwrap();
        assert!(!lr.tracks_leader, "alpha = mu is not > mu");
        let lead = LeaderSpec {
            alpha: 0.25,
            targets: None,
        };
        let r = analyse(&g4, 1.0, Some(0.2), Some(&lead)).unwrap();
        assert!(r.with_k.unwrap().contracting, "0.2*4 + 0.25 > 1");
    }

    /// Exactly at a bound: margins are 0, not -2.2e-16; the strict conditions are not met.
    #[test]
    fn set_ups_at_a_bound() {
        let chain3 = Graph::standard(GraphKind::Chain, 3).unwrap();
        // 2 (1 - cos(pi / 3)) is 1, not 0.9999999999999998.
        assert_eq!(closed_form(&chain3).unwrap(), (1.0, 3.0));
        let ring6 = Graph::standard(GraphKind::Ring, 6).unwrap();
        assert_eq!(closed_form(&ring6).unwrap().0, 1.0);
        let ring3 = Graph::standard(GraphKind::Ring, 3).unwrap();
        assert_eq!(closed_form(&ring3).unwrap(), (3.0, 3.0));
        // Long chains keep their small lambda2 (nothing is snapped to 0).
        let long = Graph::standard(GraphKind::Chain, 100_000).unwrap();
        let l2 = closed_form(&long).unwrap().0;
        assert!(l2 > 0.0 && (l2 / (std::f64::consts::PI / 1e5).powi(2) - 1.0).abs() < 1e-6);
        let r = analyse(&chain3, 1.0, Some(1.0), None).unwrap();
        assert_eq!(r.k_min, 1.0);
        let g = r.with_k.unwrap();
        assert!(g.at_bound && !g.contracting, "{g:?}");
        assert_eq!(g.rate_bound_per_sec, 0.0);
        assert_eq!(g.coupling_min, 1.0);
        // A hair above the bound is no longer "at" it.
        let g = analyse(&chain3, 1.0, Some(1.0 + 1e-9), None)
            .unwrap()
            .with_k
            .unwrap();
        assert!(!g.at_bound && g.contracting && g.rate_bound_per_sec > 0.0);
        // The same set-up as an edge list (dense eigenvalues): also at the bound.
        let edges = Graph::parse_edges("0 1\n1 2\n", None).unwrap();
        let g = analyse(&edges, 1.0, Some(1.0), None)
            .unwrap()
            .with_k
            .unwrap();
        assert!(g.at_bound && g.rate_bound_per_sec == 0.0, "{g:?}");
        // k = 1/3 with three all-to-all members: k n = 1 = mu, as typed.
        let all3 = Graph::standard(GraphKind::AllToAll, 3).unwrap();
        let g = analyse(&all3, 1.0, Some(1.0 / 3.0), None)
            .unwrap()
            .with_k
            .unwrap();
        assert!(g.at_bound && g.follower.at_bound && !g.follower.joins);
        // Tracking at alpha = mu (the paper's Movie 7 set-up): at the bound, not guaranteed.
        let g4 = Graph::standard(GraphKind::AllToAll, 4).unwrap();
        let lead = LeaderSpec {
            alpha: 1.0,
            targets: None,
        };
        let l = analyse(&g4, 1.0, Some(0.01), Some(&lead))
            .unwrap()
            .with_k
            .unwrap()
            .leader
            .unwrap();
        assert!(l.tracking_at_bound && !l.tracks_leader);
        assert_eq!(l.tracking_rate_bound_per_sec, 0.0);
        // Group condition at the bound with a leader: k lambda2 + alpha = mu.
        let lead = LeaderSpec {
            alpha: 0.2,
            targets: None,
        };
        let g = analyse(&g4, 1.0, Some(0.2), Some(&lead))
            .unwrap()
            .with_k
            .unwrap();
        assert!(g.at_bound && !g.contracting);
        assert_eq!(g.leader.unwrap().k_min_with_leader, 0.2);
    }

    /// Section 4.5: a newcomer coupled to all n members joins when k n > mu.
    #[test]
    fn follower_joins_group() {
        let all4 = Graph::standard(GraphKind::AllToAll, 4).unwrap();
        let r = analyse(&all4, 1.0, Some(0.3), None).unwrap();
        assert_eq!(r.k_min_follower, 0.25);
        let f = r.with_k.unwrap().follower;
        assert!(f.joins && !f.at_bound);
        assert_eq!(f.links, 4.0);
        assert!((f.rate_bound_per_sec - 0.2).abs() < 1e-12);
        assert_eq!(f.k_min, 0.25);
        // A chain of 5 does not synchronise at k = 0.5 (k lambda2 = 0.19), but a newcomer
        // coupled to all five members of a synchronised chain joins it (k n = 2.5).
        let chain5 = Graph::standard(GraphKind::Chain, 5).unwrap();
        let g = analyse(&chain5, 1.0, Some(0.5), None)
            .unwrap()
            .with_k
            .unwrap();
        assert!(!g.contracting && g.follower.joins);
        let f = follower_condition(2.0, 0.5, 3.0).unwrap();
        assert!(!f.joins && (f.rate_bound_per_sec + 0.5).abs() < 1e-12);
        for (mu, k, links, bad) in [
            (1.0, 1.0, 0.0, "links"),
            (0.0, 1.0, 1.0, "mu"),
            (1.0, f64::NAN, 1.0, "k"),
        ] {
            let e = follower_condition(mu, k, links).unwrap_err();
            assert!(
                matches!(e, DynamicsError::InvalidParameter { name, .. } if name == bad),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn lanczos_agrees_with_dense_on_a_random_graph() {
        // A ring with random chords: connected, irregular.
        let n = 600;
        let mut text = String::new();
        let mut x: u64 = 12345;
        for i in 0..n {
            text.push_str(&format!("{} {}\n", i, (i + 1) % n));
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let j = (x % n as u64) as usize;
            if j != i {
                text.push_str(&format!("{i} {j} 0.5\n"));
            }
        }
        let g = Graph::parse_edges(&text, Some(n)).unwrap();
        let d = dense_spectrum(&g);
        let l = lanczos_spectrum(&g, 300);
        assert!(
            (d.lambda2 - l.lambda2).abs() < 1e-6 * d.lambda2.max(1.0),
            "{} vs {}",
            d.lambda2,
            l.lambda2
        );
        assert!((d.lambda_max - l.lambda_max).abs() < 1e-6 * d.lambda_max);
    }

    #[test]
    fn directed_and_disconnected_graphs() {
        let cycle = Graph::parse_edges("directed\n0 1\n1 2\n2 3\n3 0\n", None).unwrap();
        let r = analyse(&cycle, 1.0, Some(1.0), None).unwrap();
        assert!(r.balanced && !r.symmetric && r.applies);
        // Symmetric part of a directed 4-cycle is half an undirected 4-ring: lambda2 = 1.
        assert!((r.spectrum.lambda2 - 1.0).abs() < 1e-9);
        let split = Graph::parse_edges("0 1\n2 3\n", None).unwrap();
        let r = analyse(&split, 1.0, Some(10.0), None).unwrap();
        assert!(!r.applies && r.k_min.is_infinite());
        assert!(!r.with_k.unwrap().contracting);
        assert!(r.note.unwrap().contains("disconnected"));
    }
}
