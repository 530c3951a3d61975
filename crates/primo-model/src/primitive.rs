//! The evaluation-ready form of a model.

use crate::file::{ModelError, ModelFile};
use primo_bvh::{Axis, Channel};
use std::f64::consts::TAU;

/// The largest kernel exponent `|z - v|^2 / eps` a source evaluation sums (`e^-40` is
/// about `4.2e-18`).
pub const KERNEL_CUTOFF: f64 = 40.0;

/// One source's SVR, ready to evaluate.
#[derive(Debug, Clone, PartialEq)]
struct Svr {
    inv_eps: f64,
    bias: f64,
    support_vectors: Vec<[f64; 2]>,
    coefficients: Vec<f64>,
}

/// A validated primitive: flat arrays for fast, allocation-free evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct Primitive {
    /// The file it came from.
    pub file: ModelFile,
    n_sources: usize,
    /// Per source.
    svr: Vec<Svr>,
    /// Per channel: mean.
    means: Vec<f64>,
    /// Per channel and source: weight.
    weights: Vec<f64>,
    /// Per channel and source: (cos, sin) of `-omega * tau`.
    rotations: Vec<[f64; 2]>,
    /// Per channel: (joint, axis).
    channel_ids: Vec<(usize, Axis)>,
}

impl Primitive {
    /// Validate a model file and build its primitive.
    pub fn new(file: ModelFile) -> Result<Primitive, ModelError> {
        file.validate()?;
        let n_sources = file.sources.len();
        let svr = file
            .sources
            .iter()
            .map(|s| Svr {
                inv_eps: 1.0 / s.kernel_eps,
                bias: s.bias,
                support_vectors: s.support_vectors.clone(),
                coefficients: s.coefficients.clone(),
            })
            .collect();
        let mut means = Vec::new();
        let mut weights = Vec::new();
        let mut rotations = Vec::new();
        let mut channel_ids = Vec::new();
        for ch in &file.channels {
            means.push(ch.mean_rad);
            for j in 0..n_sources {
                weights.push(ch.weights[j]);
                let a = -file.omega_rad_per_sec * ch.delays_secs[j];
                rotations.push([a.cos(), a.sin()]);
            }
            let axis = match Channel::from_name(ch.channel.as_bytes()) {
                Some(Channel::Rotation(a)) => a,
                _ => Axis::X,
            };
            channel_ids.push((ch.joint, axis));
        }
        Ok(Primitive {
            file,
            n_sources,
            svr,
            means,
            weights,
            rotations,
            channel_ids,
        })
    }

    /// Read a model file and build its primitive.
    pub fn read(path: impl AsRef<std::path::Path>) -> Result<Primitive, ModelError> {
        Primitive::new(ModelFile::read(path)?)
    }

    /// Number of sources.
    pub fn n_sources(&self) -> usize {
        self.n_sources
    }

    /// Number of rotation channels.
    pub fn n_channels(&self) -> usize {
        self.means.len()
    }

    /// (joint index, axis) of each channel.
    pub fn channel_ids(&self) -> &[(usize, Axis)] {
        &self.channel_ids
    }

    /// Source `j` at oscillator state `z`: `b + sum_k c_k exp(-|z - v_k|^2 / eps)`, leaving
    /// out the terms whose exponent is below `-KERNEL_CUTOFF` (each under `|c_k| e^-40`, about
    /// `4e-18 |c_k|`: a narrow kernel's far support vectors, most of them at `eps = 0.02`).
    #[inline]
    pub fn source(&self, j: usize, z: [f64; 2]) -> f64 {
        let svr = &self.svr[j];
        let inv = svr.inv_eps;
        let mut acc = svr.bias;
        for (v, c) in svr.support_vectors.iter().zip(&svr.coefficients) {
            let dx = z[0] - v[0];
            let dy = z[1] - v[1];
            let arg = (dx * dx + dy * dy) * inv;
            if arg < KERNEL_CUTOFF {
                acc += c * (-arg).exp();
            }
        }
        acc
    }

    /// Every source at state `z` (`out.len() == n_sources()`).
    pub fn sources_at(&self, z: [f64; 2], out: &mut [f64]) {
        for (j, o) in out.iter_mut().enumerate().take(self.n_sources) {
            *o = self.source(j, z);
        }
    }

    /// Every channel's angle (radians) at the `n` states `r (cos phi_i, sin phi_i)`,
    /// `phi_i = 2 pi i / n`, into `out[i * n_channels() + c]`: what [`Primitive::joint_angles`]
    /// gives at each of them, many times faster for a whole table row.
    ///
    /// A channel reads each source at its own delay, so the `n` states need `n * channels *
    /// sources` evaluations of a source, each a sum over its support vectors. Here each
    /// source is evaluated once per point of a finer circle of `M` phases, and a channel's
    /// delayed source is the cubic (four-point Lagrange) interpolation of that circle, with
    /// an error of order `h^4 s^(4)`, `h = 2 pi / M`. A Gaussian kernel of width `eps`
    /// varies along a circle of radius `r` over about `sqrt(eps) / (r rho)` radians (`rho`:
    /// the farthest support vector's radius, about 1), and `M` puts 100 points in that
    /// span. Every source is then checked at the midpoints of 64 spans of its circle (where
    /// the error is largest) against its exact value: should one miss by more than `1e-9
    /// (1 + max |s|)`, the circle is sampled again at `2 M` phases, as long as all the
    /// sampling stays cheaper than evaluating every state exactly and `M` at most 2^15;
    /// past that every state is evaluated exactly instead.
    pub fn joint_angles_on_circle(&self, r: f64, n: usize, out: &mut [f64]) {
        self.joint_angles_on_circle_cached(r, n, &mut CircleCache::default(), out);
    }

    /// [`Primitive::joint_angles_on_circle`], with the sources' circles kept in `cache` for
    /// the next primitive with the same sources (the styles of one model share theirs, so
    /// a model's styles sample them once).
    pub fn joint_angles_on_circle_cached(
        &self,
        r: f64,
        n: usize,
        cache: &mut CircleCache,
        out: &mut [f64],
    ) {
        let nc = self.n_channels();
        assert_eq!(
            out.len(),
            n * nc,
            "joint_angles_on_circle: out must hold n x channels values"
        );
        let state = |phi: f64| [r * phi.cos(), r * phi.sin()];
        let exact = |out: &mut [f64]| {
            for (i, row) in out.chunks_mut(nc.max(1)).enumerate().take(n) {
                self.joint_angles(state(TAU * i as f64 / n as f64), row);
            }
        };
        let j_n = self.n_sources;
        let found = cache
            .circles
            .iter()
            .position(|c| c.r_bits == r.to_bits() && c.n == n && c.svr == self.svr);
        let at = match found {
            Some(at) => at,
            None => {
                cache.circles.push(self.sample_circle(r, n));
                cache.circles.len() - 1
            }
        };
        let Some((m, circle)) = &cache.circles[at].samples else {
            return exact(out);
        };
        let (m, circle) = (*m, circle.as_slice());
        let interp = |j: usize, phi: f64| circle_value(&circle[j * m..(j + 1) * m], phi);
        let delays: Vec<f64> = self
            .rotations
            .iter()
            .map(|&[co, si]| si.atan2(co))
            .collect();
        for (i, row) in out.chunks_mut(nc.max(1)).enumerate().take(n) {
            let phi = TAU * i as f64 / n as f64;
            for (c, o) in row.iter_mut().enumerate() {
                let mut v = self.means[c];
                for j in 0..j_n {
                    let w = self.weights[c * j_n + j];
                    if w == 0.0 {
                        continue;
                    }
                    v += w * interp(j, phi + delays[c * j_n + j]);
                }
                *o = v;
            }
        }
    }

    /// Every source on the circle of radius `r` at [`Primitive::circle_points`] phases,
    /// checked at the midpoints of 64 spans (where the interpolation errs most) against its
    /// exact value; a circle that misses is sampled again at twice the points while all the
    /// sampling stays cheaper than evaluating the `n` states exactly; no samples where the
    /// circle is not used or still misses.
    fn sample_circle(&self, r: f64, n: usize) -> SourceCircle {
        let exact_cost = n * self.n_channels();
        let samples = self.circle_points(r, n).and_then(|mut m| {
            // Source evaluations so far, per source: the samples and the 64 checks.
            let mut spent = 0;
            loop {
                spent += m + 64;
                if let Some(circle) = self.checked_circle(r, m) {
                    return Some((m, circle));
                }
                m *= 2;
                if m > 1 << 15 || spent + m + 64 >= exact_cost {
                    return None;
                }
            }
        });
        SourceCircle {
            svr: self.svr.clone(),
            r_bits: r.to_bits(),
            n,
            samples,
        }
    }

    /// Every source at `m` equally spaced phases of the circle of radius `r`, or `None` when
    /// the interpolation misses a source's exact value by more than `1e-9 (1 + max |s|)` at
    /// one of 64 span midpoints (or a source overflows).
    fn checked_circle(&self, r: f64, m: usize) -> Option<Vec<f64>> {
        let state = |phi: f64| [r * phi.cos(), r * phi.sin()];
        let circle: Vec<f64> = (0..self.n_sources)
            .flat_map(|j| (0..m).map(move |k| (j, k)))
            .map(|(j, k)| self.source(j, state(TAU * k as f64 / m as f64)))
            .collect();
        for (j, ring) in circle.chunks(m).enumerate() {
            let peak = ring.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            for p in 0..64 {
                let phi = TAU * ((p * m / 64) as f64 + 0.5) / m as f64;
                let miss = (circle_value(ring, phi) - self.source(j, state(phi))).abs();
                // A NaN miss (a source that overflows) falls back too.
                if miss.is_nan() || miss > 1e-9 * (1.0 + peak) {
                    return None;
                }
            }
        }
        Some(circle)
    }

    /// Points of the circle of radius `r` that [`Primitive::joint_angles_on_circle`]
    /// samples its sources on (a power of two, at least `n`); `None` when evaluating the
    /// `n` states exactly is cheaper or the kernels are too narrow.
    fn circle_points(&self, r: f64, n: usize) -> Option<usize> {
        let eps = self
            .svr
            .iter()
            .map(|s| 1.0 / s.inv_eps)
            .fold(f64::INFINITY, f64::min);
        let reach = self
            .svr
            .iter()
            .flat_map(|s| s.support_vectors.iter())
            .fold(1.0f64, |a, v| a.max(v[0].hypot(v[1])));
        let span = eps.sqrt() / (r.max(1e-3) * reach);
        let want = (100.0 * TAU / span).max(n as f64);
        if !want.is_finite() || want > (1u64 << 15) as f64 {
            return None;
        }
        let m = (want as usize).next_power_of_two();
        // Exact: n * channels * sources evaluations; on the circle: (m + 128) * sources.
        (m + 128 < n * self.n_channels()).then_some(m)
    }

    /// Every channel's angle (radians) at state `z`, with each source evaluated at the state
    /// rotated back by its delay (`out.len() == n_channels()`).
    pub fn joint_angles(&self, z: [f64; 2], out: &mut [f64]) {
        let j_n = self.n_sources;
        for (c, o) in out.iter_mut().enumerate().take(self.means.len()) {
            let mut v = self.means[c];
            for j in 0..j_n {
                let w = self.weights[c * j_n + j];
                if w == 0.0 {
                    continue;
                }
                let [co, si] = self.rotations[c * j_n + j];
                let zr = [co * z[0] - si * z[1], si * z[0] + co * z[1]];
                v += w * self.source(j, zr);
            }
            *o = v;
        }
    }
}

/// A source sampled at `ring.len()` equally spaced phases, at phase `phi_rad`: cubic
/// (four-point Lagrange) interpolation.
fn circle_value(ring: &[f64], phi_rad: f64) -> f64 {
    let m = ring.len();
    let u = (phi_rad / TAU * m as f64).rem_euclid(m as f64);
    let k = (u as usize).min(m - 1);
    let t = u - k as f64;
    let at = |d: usize| ring[(k + m + d - 1) % m];
    let (p, q, s) = (t + 1.0, t - 1.0, t - 2.0);
    -t * q * s / 6.0 * at(0) + p * q * s / 2.0 * at(1) - p * t * s / 2.0 * at(2)
        + p * t * q / 6.0 * at(3)
}

/// Sources sampled on circles by [`Primitive::joint_angles_on_circle_cached`], for other
/// primitives with the same sources.
#[derive(Debug, Clone, Default)]
pub struct CircleCache {
    circles: Vec<SourceCircle>,
}

/// One circle of every source of one set of sources.
#[derive(Debug, Clone)]
struct SourceCircle {
    svr: Vec<Svr>,
    r_bits: u64,
    n: usize,
    /// `(M, samples)`: source `j` at phase `2 pi k / M` at `[j * M + k]`; `None` when the
    /// states are evaluated exactly.
    samples: Option<(usize, Vec<f64>)>,
}
