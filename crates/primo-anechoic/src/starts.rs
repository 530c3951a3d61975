//! Channel starts: the thorough search for mixtures with large delays ([`Init::ChannelStarts`](crate::Init::ChannelStarts)).
//!
//! With delays up to a third of the period the error surface has many local minima, some
//! explaining more than 99.5 % of the variance with sources quite unlike the true ones, and a
//! local method returns to the truth only from within a few per cent of it
//! (`tools/anechoic-landscape` measures this). Random starts almost never land that close.
//! Three things help:
//!
//! 1. **Starts from the data.** In a mixture with few sources many channels are dominated by
//!    one source, so some set of `n` channels is close to the sources themselves (up to a
//!    delay and a scale each). Channel sets are ranked by how much of every channel's energy
//!    its best single delayed copy of one member explains,
//!    `score(M) = sum_i E_i max_{m in M} rho(m, i)^2`, where `rho(m, i)` is the correlation of
//!    `x_i` with `x_m` at the best lag (one inverse FFT per pair); the best `candidates` sets
//!    each start a fit with the members' spectra as the sources.
//! 2. **An exact delay step.** Given the sources, the best delays of one channel are a joint
//!    problem over all sources (a channel seeing two similar sources at different delays has
//!    no good one-source-at-a-time path). On a grid `t_g` of delays, with
//!    `v_jg = shift(s_j, t_g)`, the Gram entries `<v_ja, v_lb>` and the projections
//!    `<x_i, v_jg>` are computed once; then every tuple `(g_1 .. g_n)` is tried for every
//!    channel, weights by least squares, keeping the tuple that explains most
//!    (`b^T G^-1 b`). The grid has 48 points per source for 3 sources (`points^n <= 110592`
//!    tuples and at most 256 points in general, no finer than a frame) over one period when
//!    the period is known, else over the span (or `+-max_delay` in linear mode).
//! 3. **Source hops.** A local minimum often has all sources but one (or two) right. With
//!    the right ones' contributions removed, the residual's channels are again close to the
//!    missing source, so the wrong source is re-seeded from the residual's best-ranked
//!    channels (two sources from channel pairs when no single re-seed helps); a hop that
//!    lowers the error by at least 5 % is taken, and hopping repeats from there.
//!
//! Each start alternates the exact delay step, least-squares sources and the joint L-BFGS
//! refinement (variable projection) for up to 6 rounds, until a round gains less than 0.1 %;
//! the 3 best distinct minima then hop, and the best state found is kept. Measured on the
//! synthetic test's mixtures (BENCHMARKS.md): starts and the exact step alone recover 4 of 9
//! seeds, with hops 20 of 20.

use crate::joint::polish;
use crate::problem::{Problem, State2, add_shifted, inner, normalise_scale};
use primo_fourier::Complex64;
use primo_fourier::Fourier;

/// Exact-delay / refinement rounds per start.
const ROUNDS: usize = 6;
/// Least relative error reduction of a round for the next round to run.
const ROUND_GAIN: f64 = 1e-3;
/// L-BFGS iterations after each exact delay step.
const ROUND_POLISH: usize = 60;
/// How many of the best distinct start fits hop.
const HOP_STARTS: usize = 3;
/// Most source-hop passes.
const MAX_HOPS: usize = 10;
/// Residual channels tried per source and hop.
const HOP_CHANNELS: usize = 6;
/// Start fits whose errors differ by less than this (relative) count as the same minimum.
const DISTINCT: f64 = 1e-3;
/// Least relative error reduction for a hop to count.
const HOP_GAIN: f64 = 0.05;
/// Most delay tuples the exact step tries per channel (48 per source for 3 sources).
const TUPLE_BUDGET: usize = 48 * 48 * 48;
/// Most grid points per source (the Gram table holds `(n_sources * points)^2` entries).
const MAX_POINTS: usize = 256;
/// Most channel sets ranked exhaustively; beyond it the pool is cut to the best channels.
const SET_BUDGET: f64 = 200_000.0;

/// Channel-to-channel similarity at the best lag.
pub(crate) struct ChannelSimilarity {
    /// `rho[a][b]`: correlation of `x_b` with `x_a` shifted by `lag[a][b]`.
    pub rho: Vec<Vec<f64>>,
    /// Best lag, frames, within the delay bound.
    pub lag: Vec<Vec<f64>>,
    /// `<x_i, x_i>` per channel.
    pub energy: Vec<f64>,
}

impl ChannelSimilarity {
    /// Of the problem's channels; one inverse FFT per channel pair (`fourier` has the
    /// problem's length).
    pub fn new(prob: &Problem, fourier: &mut Fourier) -> ChannelSimilarity {
        ChannelSimilarity::of(prob.x, prob, fourier)
    }

    /// Of the spectra `x` (the problem's bins), with the problem's delay bound.
    pub fn of(x: &[Vec<Complex64>], prob: &Problem, fourier: &mut Fourier) -> ChannelSimilarity {
        let c = x.len();
        let n = prob.len;
        let maxd = prob.max_delay.min((n / 2) as f64);
        let energy: Vec<f64> = x.iter().map(|v| inner(v, v)).collect();
        let mut rho = vec![vec![0.0; c]; c];
        let mut lag = vec![vec![0.0; c]; c];
        let mut p = vec![Complex64::new(0.0, 0.0); prob.half];
        let mut corr = vec![0.0; n];
        for a in 0..c {
            for b in 0..c {
                if energy[a] <= 0.0 || energy[b] <= 0.0 {
                    continue;
                }
                for ((pf, xb), xa) in p.iter_mut().zip(&x[b]).zip(&x[a]) {
                    *pf = xb * xa.conj();
                }
                fourier.correlate(&p, &mut corr);
                let mut best = (0.0f64, 0.0f64);
                for (l, &v) in corr.iter().enumerate() {
                    let t = if l <= n / 2 {
                        l as f64
                    } else {
                        l as f64 - n as f64
                    };
                    if t.abs() <= maxd && v.abs() > best.0.abs() {
                        best = (v, t);
                    }
                }
                rho[a][b] = best.0 / (energy[a] * energy[b]).sqrt();
                lag[a][b] = best.1;
            }
        }
        ChannelSimilarity { rho, lag, energy }
    }

    /// `sum_i E_i max_{m in set} rho(m, i)^2`: the energy the set's members explain as single
    /// delayed copies.
    pub fn score(&self, set: &[usize]) -> f64 {
        (0..self.energy.len())
            .map(|i| {
                set.iter()
                    .map(|&m| self.rho[m][i] * self.rho[m][i])
                    .fold(0.0, f64::max)
                    * self.energy[i]
            })
            .sum()
    }

    /// The `count` best sets of `k` channels by [`score`](Self::score), best first. All sets
    /// are ranked when there are at most `SET_BUDGET`; otherwise only sets of the channels
    /// that explain most on their own.
    pub fn ranked_sets(&self, k: usize, count: usize) -> Vec<Vec<usize>> {
        let c = self.energy.len();
        let alone: Vec<f64> = (0..c).map(|m| self.score(&[m])).collect();
        let mut pool: Vec<usize> = (0..c).collect();
        pool.sort_by(|&a, &b| alone[b].total_cmp(&alone[a]).then(a.cmp(&b)));
        while pool.len() > k && binomial(pool.len(), k) > SET_BUDGET {
            pool.pop();
        }
        let mut scored: Vec<(f64, Vec<usize>)> = Vec::new();
        for_each_combination(pool.len(), k, |idx| {
            let mut set: Vec<usize> = idx.iter().map(|&i| pool[i]).collect();
            set.sort_unstable();
            scored.push((self.score(&set), set));
        });
        scored.sort_by(|a, b| b.0.total_cmp(&a.0).then_with(|| a.1.cmp(&b.1)));
        scored.into_iter().take(count).map(|(_, s)| s).collect()
    }
}

/// `C(n, k)` as a float (no overflow).
pub(crate) fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Calls `f` with every `k`-subset of `0..n` (ascending indices, lexicographic order).
pub(crate) fn for_each_combination(n: usize, k: usize, mut f: impl FnMut(&[usize])) {
    if k > n {
        return;
    }
    let mut idx: Vec<usize> = (0..k).collect();
    loop {
        f(&idx);
        let mut p = k;
        while p > 0 && idx[p - 1] == n - k + p - 1 {
            p -= 1;
        }
        if p == 0 {
            return;
        }
        idx[p - 1] += 1;
        for m in p..k {
            idx[m] = idx[m - 1] + 1;
        }
    }
}

/// The delay grid of the exact step: `points` delays `first + g * step` (frames).
#[derive(Debug, Clone, Copy)]
pub(crate) struct DelayGrid {
    pub first: f64,
    pub step: f64,
    pub points: usize,
}

impl DelayGrid {
    /// Points per source so that `points^n_sources <= TUPLE_BUDGET` (and at most
    /// `MAX_POINTS`), spread over one period
    /// (`period_frames`) or the span in periodic mode, over `+-max_delay` in linear mode; no
    /// finer than one frame.
    pub fn new(prob: &Problem, period_frames: Option<f64>) -> DelayGrid {
        let mut g = 1usize;
        while g < MAX_POINTS
            && (g + 1)
                .checked_pow(prob.n_sources as u32)
                .unwrap_or(usize::MAX)
                <= TUPLE_BUDGET
        {
            g += 1;
        }
        if prob.periodic {
            let width = period_frames.map_or(prob.len as f64, |p| p.min(prob.len as f64));
            let points = g.min(width.floor().max(1.0) as usize);
            DelayGrid {
                first: 0.0,
                step: width / points as f64,
                points,
            }
        } else {
            let width = 2.0 * prob.max_delay;
            let points = g.min(width.floor() as usize + 1).max(1);
            DelayGrid {
                first: -prob.max_delay,
                step: if points > 1 {
                    width / (points - 1) as f64
                } else {
                    0.0
                },
                points,
            }
        }
    }
}

/// A Cholesky pivot `d` left of the diagonal entry `diag` is usable (false for NaN too).
fn pivot_ok(d: f64, diag: f64) -> bool {
    d > 1e-12 * diag.abs().max(1e-300)
}

/// In-place Cholesky factorisation of the symmetric `n x n` matrix `m` (row-major, upper
/// triangle read); `false` if it is not numerically positive definite.
fn cholesky(m: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = m[j * n + j];
        for k in 0..j {
            d -= m[k * n + j] * m[k * n + j];
        }
        if !pivot_ok(d, m[j * n + j]) {
            return false;
        }
        let d = d.sqrt();
        m[j * n + j] = d;
        for i in j + 1..n {
            let mut v = m[j * n + i];
            for k in 0..j {
                v -= m[k * n + j] * m[k * n + i];
            }
            m[j * n + i] = v / d;
        }
    }
    true
}

/// `b^T G^-1 b` with `G = U^T U` factorised by [`cholesky`] (`y = U^-T b`, `|y|^2`); the
/// weights `G^-1 b` go to `w`.
fn explained(u: &[f64], n: usize, b: &[f64], y: &mut [f64], w: &mut [f64]) -> f64 {
    let mut score = 0.0;
    for i in 0..n {
        let mut v = b[i];
        for k in 0..i {
            v -= u[k * n + i] * y[k];
        }
        y[i] = v / u[i * n + i];
        score += y[i] * y[i];
    }
    for i in (0..n).rev() {
        let mut v = y[i];
        for k in i + 1..n {
            v -= u[i * n + k] * w[k];
        }
        w[i] = v / u[i * n + i];
    }
    score
}

/// The exact delay step: for every channel, the tuple of grid delays (one per source) and the
/// least-squares weights that explain most of the channel, given the sources in `st`.
///
/// The explained energy of a tuple is `|y|^2` with `U^T y = b`, `G = U^T U` the Cholesky
/// factorisation of the tuple's Gram matrix and `b` the channel's projections. Tuples are
/// walked depth first, so row `k` of `U` and `y_k` of every channel are computed once per
/// prefix `(g_0 .. g_k)`: the innermost level costs a few operations per channel and tuple.
pub(crate) fn grid_delays(prob: &Problem, st: &mut State2, grid: DelayGrid) {
    let jn = prob.n_sources;
    let g_n = grid.points;
    let zero = Complex64::new(0.0, 0.0);
    // v[j * g_n + g] = shift(s_j, t_g)
    let v: Vec<Vec<Complex64>> = (0..jn * g_n)
        .map(|jg| {
            let mut out = vec![zero; prob.half];
            let t = grid.first + (jg % g_n) as f64 * grid.step;
            add_shifted(&mut out, &st.s[jg / g_n], 1.0, t, prob.len);
            out
        })
        .collect();
    // gram[((l * jn + k) * g_n + a) * g_n + b] = <v_la, v_kb> for l <= k.
    let mut gram = vec![0.0; jn * jn * g_n * g_n];
    for l in 0..jn {
        for k in l..jn {
            for a in 0..g_n {
                for b in 0..g_n {
                    gram[((l * jn + k) * g_n + a) * g_n + b] =
                        inner(&v[l * g_n + a], &v[k * g_n + b]);
                }
            }
        }
    }
    // proj[(k * g_n + g)][i] = <x_i, v_kg>, channels contiguous.
    let proj: Vec<Vec<f64>> = v
        .iter()
        .map(|vg| prob.x.iter().map(|xi| inner(xi, vg)).collect())
        .collect();
    let mut walk = Walk {
        jn,
        g_n,
        gram: &gram,
        proj: &proj,
        idx: vec![0; jn],
        u: vec![0.0; jn * jn],
        y: vec![vec![0.0; prob.x.len()]; jn],
        partial: vec![vec![0.0; prob.x.len()]; jn + 1],
        best: vec![f64::NEG_INFINITY; prob.x.len()],
        best_idx: vec![vec![0; jn]; prob.x.len()],
    };
    walk.level(0);
    // Weights of each channel's best tuple.
    let (mut g, mut b, mut y, mut w) = (
        vec![0.0; jn * jn],
        vec![0.0; jn],
        vec![0.0; jn],
        vec![0.0; jn],
    );
    for i in 0..prob.x.len() {
        if !walk.best[i].is_finite() {
            continue;
        }
        let idx = &walk.best_idx[i];
        for l in 0..jn {
            for k in l..jn {
                g[l * jn + k] = gram[((l * jn + k) * g_n + idx[l]) * g_n + idx[k]];
            }
            b[l] = proj[l * g_n + idx[l]][i];
        }
        if cholesky(&mut g, jn) {
            explained(&g, jn, &b, &mut y, &mut w);
            for j in 0..jn {
                st.w[i][j] = w[j];
                st.tau[i][j] = grid.first + idx[j] as f64 * grid.step;
            }
        }
    }
}

/// The depth-first walk of [`grid_delays`] over delay tuples.
struct Walk<'a> {
    jn: usize,
    g_n: usize,
    gram: &'a [f64],
    proj: &'a [Vec<f64>],
    /// The current tuple's prefix.
    idx: Vec<usize>,
    /// Rows `0..k` of the Cholesky factor of the prefix's Gram matrix (row-major, upper).
    u: Vec<f64>,
    /// `y[k][i]` of every channel.
    y: Vec<Vec<f64>>,
    /// `partial[k][i] = sum_{l < k} y[l][i]^2`.
    partial: Vec<Vec<f64>>,
    best: Vec<f64>,
    best_idx: Vec<Vec<usize>>,
}

impl Walk<'_> {
    fn level(&mut self, k: usize) {
        let (jn, g_n) = (self.jn, self.g_n);
        for g in 0..g_n {
            self.idx[k] = g;
            // Column k of U: u_lk = (G_lk - sum_{m < l} u_ml u_mk) / u_ll, then u_kk.
            let diag = self.gram[((k * jn + k) * g_n + g) * g_n + g];
            let mut d = diag;
            for l in 0..k {
                let mut v = self.gram[((l * jn + k) * g_n + self.idx[l]) * g_n + g];
                for m in 0..l {
                    v -= self.u[m * jn + l] * self.u[m * jn + k];
                }
                let v = v / self.u[l * jn + l];
                self.u[l * jn + k] = v;
                d -= v * v;
            }
            if !pivot_ok(d, diag) {
                continue; // (numerically) dependent columns: no better than a shorter tuple
            }
            let ukk = d.sqrt();
            self.u[k * jn + k] = ukk;
            let inv = 1.0 / ukk;
            let (head, tail) = self.y.split_at_mut(k);
            let yk = &mut tail[0];
            let b = &self.proj[k * g_n + g];
            yk.copy_from_slice(b);
            for (l, yl) in head.iter().enumerate() {
                let ulk = self.u[l * jn + k];
                for (o, v) in yk.iter_mut().zip(yl) {
                    *o -= ulk * v;
                }
            }
            yk.iter_mut().for_each(|o| *o *= inv);
            let (done, next) = self.partial.split_at_mut(k + 1);
            for ((n, p), y) in next[0].iter_mut().zip(&done[k]).zip(yk.iter()) {
                *n = p + y * y;
            }
            if k + 1 == jn {
                for (i, &score) in next[0].iter().enumerate() {
                    if score > self.best[i] {
                        self.best[i] = score;
                        self.best_idx[i].copy_from_slice(&self.idx);
                    }
                }
            } else {
                self.level(k + 1);
            }
        }
    }
}

/// A fitted start: its best state, residual energy and L-BFGS iterations.
type Fitted = (State2, f64, usize);

/// From the sources in `st`: `ROUNDS` rounds of the exact delay step, least-squares sources
/// and the joint refinement; the best state of any round.
fn refine(prob: &Problem, mut st: State2, grid: DelayGrid, tolerance: f64) -> Option<Fitted> {
    let mut model = vec![Complex64::new(0.0, 0.0); prob.half];
    normalise_scale(&mut st, prob.len);
    let mut iterations = 0;
    let mut best: Option<Fitted> = None;
    for _ in 0..ROUNDS {
        grid_delays(prob, &mut st, grid);
        prob.update_sources(&mut st);
        normalise_scale(&mut st, prob.len);
        if let Some((n, _)) = polish(prob, &mut st, ROUND_POLISH, tolerance) {
            iterations += n;
        }
        let e = prob.residual_energy(&st, &mut model);
        if !e.is_finite() {
            break;
        }
        match best.as_ref() {
            // A round that gains little ends the start (the next would land here again).
            Some(b) if e >= b.1 * (1.0 - ROUND_GAIN) => {
                if e < b.1 {
                    best = Some((st, e, iterations));
                }
                break;
            }
            _ => best = Some((st.clone(), e, iterations)),
        }
    }
    best
}

/// Keeps the better of two fits (the first on ties).
fn better(a: Option<Fitted>, b: Option<Fitted>) -> Option<Fitted> {
    match (a, b) {
        (Some(a), Some(b)) => Some(if b.1 < a.1 { b } else { a }),
        (a, b) => a.or(b),
    }
}

/// The channel-start search: one fit per ranked channel set, then source hops from the
/// best few (see the module docs). Returns the best state, its residual energy and the
/// L-BFGS iterations of its fit.
pub(crate) fn channel_starts(
    prob: &Problem,
    fourier: &mut Fourier,
    candidates: usize,
    period_frames: Option<f64>,
    tolerance: f64,
) -> Option<Fitted> {
    let jn = prob.n_sources;
    let c = prob.x.len();
    let grid = DelayGrid::new(prob, period_frames);
    let sim = ChannelSimilarity::new(prob, fourier);
    let mut fits: Vec<Fitted> = sim
        .ranked_sets(jn, candidates)
        .into_iter()
        .filter_map(|set| {
            let st = State2 {
                w: vec![vec![0.0; jn]; c],
                tau: vec![vec![0.0; jn]; c],
                s: set.iter().map(|&m| prob.x[m].clone()).collect(),
            };
            refine(prob, st, grid, tolerance)
        })
        .collect();
    fits.sort_by(|a, b| a.1.total_cmp(&b.1));
    // Distinct minima only (starts often end in the same one).
    fits.dedup_by(|b, a| (b.1 - a.1).abs() <= DISTINCT * a.1);
    let mut best: Option<Fitted> = None;
    for fit in fits.into_iter().take(HOP_STARTS) {
        best = better(best, Some(hop(prob, fourier, fit, grid, tolerance)));
    }
    best
}

/// Source hops from a fit: re-seed one source (or, when no single one helps, two) from the
/// channels of what the other sources leave, refine, and keep the result if it is better;
/// until no hop helps or `MAX_HOPS` passes.
fn hop(
    prob: &Problem,
    fourier: &mut Fourier,
    mut best: Fitted,
    grid: DelayGrid,
    tolerance: f64,
) -> Fitted {
    let jn = prob.n_sources;
    let max_size = jn.saturating_sub(1).clamp(1, 2);
    let mut size = 1;
    for _ in 0..MAX_HOPS {
        if size > max_size {
            break;
        }
        // The first hop (in rank order) that gains enough is taken.
        let mut next: Option<Fitted> = None;
        for_each_combination(jn, size, |reseed| {
            if next.is_some() {
                return;
            }
            let residual: Vec<Vec<Complex64>> = prob
                .x
                .iter()
                .enumerate()
                .map(|(i, xi)| {
                    let mut r = xi.clone();
                    let st = &best.0;
                    for l in (0..jn).filter(|l| !reseed.contains(l)) {
                        add_shifted(&mut r, &st.s[l], -st.w[i][l], st.tau[i][l], prob.len);
                    }
                    r
                })
                .collect();
            let sim = ChannelSimilarity::of(&residual, prob, fourier);
            for set in sim.ranked_sets(size, HOP_CHANNELS) {
                let mut st = best.0.clone();
                for (&j, &m) in reseed.iter().zip(&set) {
                    st.s[j] = residual[m].clone();
                }
                if let Some(h) = refine(prob, st, grid, tolerance)
                    && h.1 < best.1 * (1.0 - HOP_GAIN)
                {
                    next = Some(h);
                    return;
                }
            }
        });
        match next {
            Some(h) => {
                best = h;
                size = 1;
            }
            None => size += 1,
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::fixtures::{periodic_problem as problem, spectra};
    use std::f64::consts::TAU;

    #[test]
    fn combinations_are_every_k_subset_once() {
        let mut seen = Vec::new();
        for_each_combination(6, 3, |idx| seen.push(idx.to_vec()));
        assert_eq!(seen.len() as f64, binomial(6, 3));
        assert!(seen.iter().all(|s| s.windows(2).all(|w| w[0] < w[1])));
        let mut dedup = seen.clone();
        dedup.dedup();
        assert_eq!(dedup.len(), seen.len());
        let mut none = 0;
        for_each_combination(2, 3, |_| none += 1);
        assert_eq!(none, 0);
    }

    #[test]
    fn cholesky_scores_and_weights_match_a_direct_solve() {
        // G = A^T A for a fixed A; b arbitrary.
        let a = [
            [1.0, 0.2, -0.3],
            [0.4, 1.5, 0.1],
            [-0.2, 0.3, 0.9],
            [0.5, -0.1, 0.2],
        ];
        let mut g = vec![0.0; 9];
        for r in 0..3 {
            for c in 0..3 {
                g[r * 3 + c] = (0..4).map(|k| a[k][r] * a[k][c]).sum();
            }
        }
        let g0 = g.clone();
        let b = [0.7, -1.1, 0.4];
        assert!(cholesky(&mut g, 3));
        let (mut y, mut w) = (vec![0.0; 3], vec![0.0; 3]);
        let score = explained(&g, 3, &b, &mut y, &mut w);
        for r in 0..3 {
            let gw: f64 = (0..3).map(|c| g0[r * 3 + c] * w[c]).sum();
            assert!((gw - b[r]).abs() < 1e-12, "row {r}: {gw} vs {}", b[r]);
        }
        let bw: f64 = (0..3).map(|k| b[k] * w[k]).sum();
        assert!((score - bw).abs() < 1e-12);
        // A singular matrix is refused.
        let mut singular = vec![1.0, 2.0, 2.0, 4.0];
        assert!(!cholesky(&mut singular, 2));
    }

    /// With the true sources and delays on the grid, the exact step finds every channel's
    /// delays (modulo the period) and weights.
    #[test]
    fn exact_step_finds_on_grid_delays_of_every_channel() {
        let (len, cycles, c) = (240usize, 4usize, 7usize);
        let period = (len / cycles) as f64;
        let src = |j: usize, t: f64| -> f64 {
            let ph = TAU * t / period;
            if j == 0 {
                ph.cos() + 0.5 * (2.0 * ph + 0.3).cos() + 0.2 * (4.0 * ph).sin()
            } else {
                (ph + 1.0).sin() + 0.3 * (2.0 * ph).cos() + 0.4 * (3.0 * ph).sin()
            }
        };
        let mut fourier = Fourier::new(len);
        let sources: Vec<Vec<f64>> = (0..2)
            .map(|j| (0..len).map(|t| src(j, t as f64)).collect())
            .collect();
        let s = spectra(&sources, &mut fourier);
        let probe = problem(&s, len, 2);
        // (Both sources hold an even harmonic: no half-period shift flips a sign.)
        let grid = DelayGrid::new(&probe, Some(period));
        assert_eq!(
            grid.points, period as usize,
            "one frame apart over one period"
        );
        let w = [
            [1.0, 0.5],
            [-0.7, 0.9],
            [0.3, -1.2],
            [0.8, 0.1],
            [-0.2, 0.6],
            [1.1, -0.4],
            [0.6, 0.6],
        ];
        let steps = [
            [0, 7],
            [13, 2],
            [41, 59],
            [30, 30],
            [5, 50],
            [22, 11],
            [58, 1],
        ];
        let signals: Vec<Vec<f64>> = (0..c)
            .map(|i| {
                (0..len)
                    .map(|t| {
                        (0..2)
                            .map(|j| w[i][j] * src(j, t as f64 - steps[i][j] as f64 * grid.step))
                            .sum()
                    })
                    .collect()
            })
            .collect();
        let x = spectra(&signals, &mut fourier);
        let prob = problem(&x, len, 2);
        let mut st = State2 {
            w: vec![vec![0.0; 2]; c],
            tau: vec![vec![0.0; 2]; c],
            s,
        };
        grid_delays(&prob, &mut st, grid);
        for i in 0..c {
            for j in 0..2 {
                let want = steps[i][j] as f64 * grid.step;
                assert!(
                    (st.tau[i][j] - want).abs() < 1e-9,
                    "channel {i} source {j}: {} vs {want}",
                    st.tau[i][j]
                );
                assert!(
                    (st.w[i][j] - w[i][j]).abs() < 1e-9,
                    "channel {i} source {j}: weight {}",
                    st.w[i][j]
                );
            }
        }
    }

    #[test]
    fn delay_grid_sizes() {
        let x = vec![vec![Complex64::new(1.0, 0.0); 10]; 4];
        let mut prob = problem(&x, 400, 3);
        let g = DelayGrid::new(&prob, Some(100.0));
        assert_eq!((g.points, g.first), (48, 0.0));
        assert!((g.step * 48.0 - 100.0).abs() < 1e-12);
        let g = DelayGrid::new(&prob, None);
        assert!((g.step * g.points as f64 - 400.0).abs() < 1e-9);
        prob.n_sources = 1;
        assert_eq!(
            DelayGrid::new(&prob, Some(100.0)).points,
            100,
            "one frame apart"
        );
        assert_eq!(
            DelayGrid::new(&prob, None).points,
            MAX_POINTS,
            "bounded table"
        );
        prob.periodic = false;
        prob.max_delay = 10.0;
        let g = DelayGrid::new(&prob, None);
        assert_eq!((g.points, g.first, g.step), (21, -10.0, 1.0));
    }
}
