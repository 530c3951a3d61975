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
//! Both are sufficient, not necessary. For Hopf oscillators near synchrony the phase
//! differences decay at exactly `k lambda_2` (the transverse Floquet exponent), so measured
//! rates sit `mu` above the bound.

use crate::error::DynamicsError;
use crate::graph::Graph;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Largest graph for which dense symmetric eigen-decomposition is used.
pub const DENSE_LIMIT: usize = 2000;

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
        Graph::Chain { .. } => (2.0 * (1.0 - (PI / nf).cos()), 2.0 * (1.0 + (PI / nf).cos())),
        Graph::Ring { .. } => {
            let half = (n / 2) as f64;
            (
                2.0 * (1.0 - (2.0 * PI / nf).cos()),
                2.0 * (1.0 - (2.0 * PI * half / nf).cos()),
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
    if n <= DENSE_LIMIT {
        Ok(dense_spectrum(graph))
    } else {
        Ok(lanczos_spectrum(graph, 400))
    }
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
    /// `mu / lambda2` (infinite when the test does not apply).
    pub k_min: f64,
    /// With a given k: the group-synchrony analysis.
    pub with_k: Option<GainReport>,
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
    /// `coupling_min - mu` (a guaranteed rate when positive, 1/s).
    pub rate_bound_per_sec: f64,
    /// With a leader: the tracking analysis.
    pub leader: Option<LeaderReport>,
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
    /// `tracking_min - mu`.
    pub tracking_rate_bound_per_sec: f64,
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
                            "leader alpha",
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
            Some(GainReport {
                k,
                coupling_min,
                contracting: applies && coupling_min > mu,
                rate_bound_per_sec: coupling_min - mu,
                leader: leader_report,
            })
        }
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
                    "leader target",
                    format!("follower {bad} is out of range (0..{})", n - 1),
                ));
            }
            if n > DENSE_LIMIT {
                return Err(DynamicsError::param(
                    "leader targets",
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
    Ok(LeaderReport {
        alpha: spec.alpha,
        group_condition_applies: spec.targets.is_none(),
        tracking_min,
        tracks_leader: tracking_min > mu,
        tracking_rate_bound_per_sec: tracking_min - mu,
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
