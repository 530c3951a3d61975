//! The problem kernel: the Fourier-domain mixture problem ([`Problem`]) and its state, the
//! coordinate update of one channel's weights and delays, the least-squares sources per
//! frequency, and the spectral helpers they share (module `fit` gives the maths).

use primo_fourier::Complex64;
use primo_fourier::Fourier;
use std::f64::consts::TAU;

/// `spec += w * exp(-i w_f tau) * s` for bins 1..=half.
pub(crate) fn add_shifted(spec: &mut [Complex64], s: &[Complex64], w: f64, tau: f64, len: usize) {
    let rot = Complex64::from_polar(1.0, -TAU * tau / len as f64);
    // Four interleaved phasor chains (bins f, f+1, f+2, f+3 advance by rot^4): the products
    // no longer wait on each other.
    let (r2, r4) = (rot * rot, rot * rot * rot * rot);
    let mut z = [rot * w, r2 * w, r2 * rot * w, r4 * w];
    let n = spec.len().min(s.len());
    let mut ochunks = spec[..n].chunks_exact_mut(4);
    let mut schunks = s[..n].chunks_exact(4);
    for (o, v) in (&mut ochunks).zip(&mut schunks) {
        for k in 0..4 {
            o[k] += z[k] * v[k];
            z[k] *= r4;
        }
    }
    for (k, (o, v)) in ochunks
        .into_remainder()
        .iter_mut()
        .zip(schunks.remainder())
        .enumerate()
    {
        *o += z[k] * v;
    }
}

/// `<a, b> = sum_f 2 Re(a_f conj(b_f))`.
pub(crate) fn inner(a: &[Complex64], b: &[Complex64]) -> f64 {
    2.0 * a
        .iter()
        .zip(b)
        .map(|(x, y)| x.re * y.re + x.im * y.im)
        .sum::<f64>()
}

#[derive(Clone)]
pub(crate) struct State2 {
    pub w: Vec<Vec<f64>>,       // [channel][source]
    pub tau: Vec<Vec<f64>>,     // [channel][source], samples
    pub s: Vec<Vec<Complex64>>, // [source][bin]
}

/// Work buffers of [`Problem::update_channel_coordinates`], sized once per run.
pub(crate) struct ChannelScratch {
    /// One channel's model (bins 1..=half).
    pub(crate) model: Vec<Complex64>,
    /// Its residual with one source's term added back.
    partial: Vec<Complex64>,
    /// `partial * conj(source)`, whose inverse FFT is the cross-correlation.
    p: Vec<Complex64>,
    /// The cross-correlation on the search grid.
    corr: Vec<f64>,
    /// Each source's term in the model.
    terms: Vec<Vec<Complex64>>,
    /// A source's new term.
    fresh: Vec<Complex64>,
}

impl ChannelScratch {
    pub(crate) fn new(half: usize, n_sources: usize, corr_len: usize) -> ChannelScratch {
        let zero = vec![Complex64::new(0.0, 0.0); half];
        ChannelScratch {
            model: zero.clone(),
            partial: zero.clone(),
            p: zero.clone(),
            corr: vec![0.0; corr_len],
            terms: vec![zero.clone(); n_sources],
            fresh: zero,
        }
    }
}

pub(crate) struct Problem<'a> {
    pub x: &'a [Vec<Complex64>],
    pub len: usize,
    pub half: usize,
    pub n_sources: usize,
    pub max_delay: f64,
    pub periodic: bool,
    /// omega_f = 2 pi f / len for bins 1..=half.
    pub omega: Vec<f64>,
    /// Delay scaling for the joint optimiser (energy-weighted mean frequency).
    pub tau_scale: f64,
    /// `2 sum_i sum_f |x_if|^2`: the residual energy of a zero model.
    pub x_energy: f64,
}

/// `2 sum_i sum_f |x_if|^2` (the convention of [`Problem::residual_energy`]).
pub(crate) fn spectral_energy(x: &[Vec<Complex64>]) -> f64 {
    2.0 * x.iter().flatten().map(|v| v.norm_sqr()).sum::<f64>()
}

impl Problem<'_> {
    pub(crate) fn residual_energy(&self, st: &State2, model: &mut [Complex64]) -> f64 {
        let mut e = 0.0;
        for (i, xi) in self.x.iter().enumerate() {
            model.iter_mut().for_each(|v| *v = Complex64::new(0.0, 0.0));
            for j in 0..self.n_sources {
                add_shifted(model, &st.s[j], st.w[i][j], st.tau[i][j], self.len);
            }
            e += 2.0
                * xi.iter()
                    .zip(model.iter())
                    .map(|(a, b)| (a - b).norm_sqr())
                    .sum::<f64>();
        }
        e
    }

    pub(crate) fn wrap(&self, tau: f64) -> f64 {
        if self.periodic {
            let n = self.len as f64;
            tau - n * (tau / n).round()
        } else {
            tau
        }
    }

    /// `c(tau)`, `c'(tau)`, `c''(tau)` for `p_f = R_f conj(S_f)`.
    fn corr_derivs(&self, p: &[Complex64], tau: f64) -> (f64, f64, f64) {
        let rot = Complex64::from_polar(1.0, TAU * tau / self.len as f64);
        // Four interleaved phasor chains and partial sums (see `add_shifted`).
        let (r2, r4) = (rot * rot, rot * rot * rot * rot);
        let mut z = [rot, r2, r2 * rot, r4];
        let (mut c0, mut c1, mut c2) = ([0.0; 4], [0.0; 4], [0.0; 4]);
        let n = p.len().min(self.omega.len());
        let mut pchunks = p[..n].chunks_exact(4);
        let mut wchunks = self.omega[..n].chunks_exact(4);
        for (pf, w) in (&mut pchunks).zip(&mut wchunks) {
            for k in 0..4 {
                let v = pf[k] * z[k];
                c0[k] += v.re;
                c1[k] -= w[k] * v.im;
                c2[k] -= w[k] * w[k] * v.re;
                z[k] *= r4;
            }
        }
        for (k, (pf, w)) in pchunks
            .remainder()
            .iter()
            .zip(wchunks.remainder())
            .enumerate()
        {
            let v = pf * z[k];
            c0[k] += v.re;
            c1[k] -= w * v.im;
            c2[k] -= w * w * v.re;
        }
        let sum = |a: [f64; 4]| (a[0] + a[1]) + (a[2] + a[3]);
        (2.0 * sum(c0), 2.0 * sum(c1), 2.0 * sum(c2))
    }

    /// Coordinate pass over the sources of channel `i` (`scratch.model` ends up holding
    /// channel i's model). With `global`, each delay is first searched over all lags (coarse
    /// FFT grid), else only refined locally.
    pub(crate) fn update_channel_coordinates(
        &self,
        global: bool,
        i: usize,
        st: &mut State2,
        fourier: &mut Fourier,
        energies: &[f64],
        scratch: &mut ChannelScratch,
    ) {
        let ChannelScratch {
            model,
            partial,
            p,
            corr,
            terms,
            fresh,
        } = scratch;
        let xi = &self.x[i];
        // Each source's term for this channel, and their sum.
        let zero = Complex64::new(0.0, 0.0);
        for (j, t) in terms.iter_mut().enumerate() {
            t.iter_mut().for_each(|v| *v = zero);
            add_shifted(t, &st.s[j], st.w[i][j], st.tau[i][j], self.len);
        }
        model.iter_mut().for_each(|v| *v = zero);
        for t in terms.iter() {
            for (m, v) in model.iter_mut().zip(t) {
                *m += v;
            }
        }
        for j in 0..self.n_sources {
            if energies[j] <= 0.0 {
                continue;
            }
            // Partial residual with source j's contribution added back.
            for (((r, x), m), t) in partial.iter_mut().zip(xi).zip(model.iter()).zip(&terms[j]) {
                *r = x - m + t;
            }
            for ((pf, r), s) in p.iter_mut().zip(partial.iter()).zip(&st.s[j]) {
                *pf = r * s.conj();
            }
            let n = self.len;
            let maxd = self.max_delay.min((n / 2) as f64);
            let mut tau = st.tau[i][j];
            if global {
                // c(tau) on a grid of `m` lags over the whole period: c is band-limited to
                // `half` bins, so a grid of >= 4 samples per period of the highest frequency
                // finds its peaks, and Newton steps refine them.
                fourier.correlate(p, corr);
                let m = fourier.len;
                let spacing = n as f64 / m as f64;
                let mut best = (f64::NEG_INFINITY, tau);
                for (k, &c) in corr.iter().take(m).enumerate() {
                    let t = if k <= m / 2 {
                        k as f64 * spacing
                    } else {
                        (k as f64 - m as f64) * spacing
                    };
                    if t.abs() <= maxd && c.abs() > best.0 {
                        best = (c.abs(), t);
                    }
                }
                tau = best.1;
            }
            // Newton steps on c(tau) towards the extremum of the sign of c at the start.
            let old_tau = st.tau[i][j];
            let (mut c, mut c1, mut c2) = self.corr_derivs(p, tau);
            let sign = c.signum();
            let max_step = (n as f64 / fourier.len as f64).max(1.0);
            for _ in 0..3 {
                if sign * c2 >= 0.0 {
                    break;
                }
                let step = (-c1 / c2).clamp(-max_step, max_step);
                if (tau + step).abs() > maxd || step.abs() < 1e-7 {
                    break;
                }
                tau += step;
                (c, c1, c2) = self.corr_derivs(p, tau);
            }
            let w_old = st.w[i][j];
            let c_old = if !(global || tau != old_tau) {
                c
            } else if w_old != 0.0 {
                // c(old tau) = <partial, old term> / old weight: no phasor sweep needed.
                inner(partial, &terms[j]) / w_old
            } else {
                self.corr_derivs(p, old_tau).0
            };
            let (tau, c) = if c.abs() >= c_old.abs() {
                (tau, c)
            } else {
                (old_tau, c_old)
            };
            let w = c / energies[j];
            st.w[i][j] = w;
            st.tau[i][j] = self.wrap(tau);
            // model += new term - old term.
            fresh.iter_mut().for_each(|v| *v = zero);
            add_shifted(fresh, &st.s[j], w, st.tau[i][j], self.len);
            for ((m, new), old) in model.iter_mut().zip(fresh.iter()).zip(&terms[j]) {
                *m += new - old;
            }
            std::mem::swap(&mut terms[j], fresh);
        }
    }

    /// Least-squares sources per frequency; returns the residual energy afterwards (as
    /// [`Problem::residual_energy`] would compute it, without rebuilding the model).
    pub(crate) fn update_sources(&self, st: &mut State2) -> f64 {
        let j_n = self.n_sources;
        let h = self.half;
        let mut aha = vec![Complex64::new(0.0, 0.0); h * j_n * j_n];
        let mut ahx = vec![Complex64::new(0.0, 0.0); h * j_n];
        let mut rot = vec![Complex64::new(0.0, 0.0); j_n];
        let mut z = vec![Complex64::new(0.0, 0.0); j_n];
        // A^H A is Hermitian and its diagonal, sum_i w_ij^2, is the same in every bin: only
        // the upper triangle is accumulated per bin.
        let mut diag = vec![0.0; j_n];
        for (i, xi) in self.x.iter().enumerate() {
            for j in 0..j_n {
                rot[j] = Complex64::from_polar(1.0, -TAU * st.tau[i][j] / self.len as f64);
                z[j] = rot[j] * st.w[i][j];
                diag[j] += st.w[i][j] * st.w[i][j];
            }
            for f in 0..h {
                let base = f * j_n * j_n;
                for a in 0..j_n {
                    let ca = z[a].conj();
                    ahx[f * j_n + a] += ca * xi[f];
                    for b in a + 1..j_n {
                        aha[base + a * j_n + b] += ca * z[b];
                    }
                }
                for j in 0..j_n {
                    z[j] *= rot[j];
                }
            }
        }
        for f in 0..h {
            let base = f * j_n * j_n;
            for a in 0..j_n {
                aha[base + a * j_n + a] = Complex64::new(diag[a], 0.0);
                for b in a + 1..j_n {
                    aha[base + b * j_n + a] = aha[base + a * j_n + b].conj();
                }
            }
        }
        let mut m = vec![Complex64::new(0.0, 0.0); j_n * j_n];
        let mut rhs = vec![Complex64::new(0.0, 0.0); j_n];
        for f in 0..h {
            m.copy_from_slice(&aha[f * j_n * j_n..(f + 1) * j_n * j_n]);
            rhs.copy_from_slice(&ahx[f * j_n..(f + 1) * j_n]);
            let trace: f64 = (0..j_n).map(|a| m[a * j_n + a].re).sum();
            let ridge = 1e-12 * trace.max(1e-300) / j_n as f64;
            for a in 0..j_n {
                m[a * j_n + a] += ridge;
            }
            if solve_complex(&mut m, &mut rhs, j_n) {
                for j in 0..j_n {
                    st.s[j][f] = rhs[j];
                }
            }
        }
        // Residual energy of the new sources from the same normal equations:
        // |x_f - A_f s_f|^2 = |x_f|^2 - 2 Re(s_f^H A_f^H x_f) + s_f^H A_f^H A_f s_f.
        let mut e = self.x_energy;
        for f in 0..h {
            let base = f * j_n * j_n;
            let mut quad = 0.0;
            let mut lin = 0.0;
            for a in 0..j_n {
                let sa = st.s[a][f];
                lin += (sa.conj() * ahx[f * j_n + a]).re;
                for b in 0..j_n {
                    quad += (sa.conj() * aha[base + a * j_n + b] * st.s[b][f]).re;
                }
            }
            e += 2.0 * (quad - 2.0 * lin);
        }
        e.max(0.0)
    }
}

/// Solve `m x = rhs` in place (Gaussian elimination with partial pivoting); false if singular.
pub(crate) fn solve_complex(m: &mut [Complex64], rhs: &mut [Complex64], n: usize) -> bool {
    for col in 0..n {
        let (piv, mag) = (col..n)
            .map(|r| (r, m[r * n + col].norm()))
            .fold((col, -1.0), |a, b| if b.1 > a.1 { b } else { a });
        if mag <= 1e-300 {
            return false;
        }
        if piv != col {
            for k in 0..n {
                m.swap(col * n + k, piv * n + k);
            }
            rhs.swap(col, piv);
        }
        let d = m[col * n + col];
        for r in col + 1..n {
            let factor = m[r * n + col] / d;
            if factor.norm() == 0.0 {
                continue;
            }
            for k in col..n {
                let v = m[col * n + k];
                m[r * n + k] -= factor * v;
            }
            let v = rhs[col];
            rhs[r] -= factor * v;
        }
    }
    for col in (0..n).rev() {
        let mut acc = rhs[col];
        for k in col + 1..n {
            acc -= m[col * n + k] * rhs[k];
        }
        rhs[col] = acc / m[col * n + col];
    }
    rhs.iter().all(|v| v.re.is_finite() && v.im.is_finite())
}

pub(crate) fn energies(st: &State2) -> Vec<f64> {
    st.s.iter().map(|s| inner(s, s)).collect()
}

/// Scale each source to unit variance (time domain), moving the scale into the weights.
pub(crate) fn normalise_scale(st: &mut State2, len: usize) {
    for (j, e) in energies(st).iter().enumerate() {
        let var = e / (len as f64 * len as f64);
        if var > 0.0 {
            let sd = var.sqrt();
            st.s[j].iter_mut().for_each(|v| *v /= sd);
            st.w.iter_mut().for_each(|w| w[j] *= sd);
        }
    }
}

/// Test fixtures shared by the fit's and the starts' unit tests.
#[cfg(test)]
pub(crate) mod fixtures {
    use super::*;

    /// Half spectra (bins `1..=half`) of real signals, means removed.
    pub fn spectra(signals: &[Vec<f64>], fourier: &mut Fourier) -> Vec<Vec<Complex64>> {
        signals
            .iter()
            .map(|v| {
                let m = v.iter().sum::<f64>() / v.len() as f64;
                let c: Vec<f64> = v.iter().map(|a| a - m).collect();
                let mut o = vec![Complex64::new(0.0, 0.0); fourier.half()];
                fourier.forward_half(&c, &mut o);
                o
            })
            .collect()
    }

    /// A periodic problem over spectra `x` of signals of length `len` (delays up to `len / 2`).
    pub fn periodic_problem(x: &[Vec<Complex64>], len: usize, n_sources: usize) -> Problem<'_> {
        let half = x[0].len();
        Problem {
            x,
            len,
            half,
            n_sources,
            max_delay: (len / 2) as f64,
            periodic: true,
            omega: (1..=half).map(|f| TAU * f as f64 / len as f64).collect(),
            tau_scale: 0.1,
            x_energy: spectral_energy(x),
        }
    }
}
