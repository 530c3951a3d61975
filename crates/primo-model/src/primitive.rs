//! The evaluation-ready form of a model.

use crate::file::{ModelError, ModelFile};
use primo_bvh::{Axis, Channel};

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

    /// Source `j` at oscillator state `z`.
    #[inline]
    pub fn source(&self, j: usize, z: [f64; 2]) -> f64 {
        let svr = &self.svr[j];
        let inv = svr.inv_eps;
        let mut acc = svr.bias;
        for (v, c) in svr.support_vectors.iter().zip(&svr.coefficients) {
            let dx = z[0] - v[0];
            let dy = z[1] - v[1];
            acc += c * (-(dx * dx + dy * dy) * inv).exp();
        }
        acc
    }

    /// Every source at state `z` (`out.len() == n_sources()`).
    pub fn sources_at(&self, z: [f64; 2], out: &mut [f64]) {
        for (j, o) in out.iter_mut().enumerate().take(self.n_sources) {
            *o = self.source(j, z);
        }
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
