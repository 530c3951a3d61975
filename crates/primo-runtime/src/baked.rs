//! Joint-angle tables over the oscillator's polar state.

use primo_model::Primitive;
use std::f64::consts::TAU;

/// Radii covered by the tables.
pub const R_MIN: f64 = 0.5;
/// Radii covered by the tables.
pub const R_MAX: f64 = 1.5;
/// 21 radii put r = 1 exactly on a grid row.
const N_R: usize = 21;
const N_PHI: usize = 512;

/// A primitive with every channel baked onto an `r x phi` grid (21 x 512).
#[derive(Debug, Clone)]
pub struct BakedPrimitive {
    /// The exact primitive.
    pub primitive: Primitive,
    /// `[channel][ir * N_PHI + iphi]`.
    tables: Vec<Vec<f64>>,
    /// Per channel: allowed range (training range plus a margin).
    limits: Vec<(f64, f64)>,
}

impl BakedPrimitive {
    /// Bake every channel (cost: channels x 10752 exact evaluations).
    pub fn new(primitive: Primitive) -> BakedPrimitive {
        let nc = primitive.n_channels();
        let mut tables = vec![vec![0.0; N_R * N_PHI]; nc];
        let mut out = vec![0.0; nc];
        for ir in 0..N_R {
            let r = R_MIN + (R_MAX - R_MIN) * ir as f64 / (N_R - 1) as f64;
            for ip in 0..N_PHI {
                let phi = TAU * ip as f64 / N_PHI as f64;
                primitive.joint_angles([r * phi.cos(), r * phi.sin()], &mut out);
                for (t, v) in tables.iter_mut().zip(&out) {
                    t[ir * N_PHI + ip] = *v;
                }
            }
        }
        // Training range: the limit cycle's range, widened by 25 % on each side (and 5 degrees).
        let limits = (0..nc)
            .map(|c| {
                let row = &tables[c][(N_R / 2) * N_PHI..(N_R / 2 + 1) * N_PHI];
                let lo = row.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let margin = 0.25 * (hi - lo) + 5f64.to_radians();
                (lo - margin, hi + margin)
            })
            .collect();
        BakedPrimitive {
            primitive,
            tables,
            limits,
        }
    }

    /// Number of channels.
    pub fn n_channels(&self) -> usize {
        self.tables.len()
    }

    /// All channel angles at state `z` (bilinear in `r` and `phi`, clamped).
    #[inline]
    pub fn angles(&self, z: [f64; 2], out: &mut [f64]) {
        let r = (z[0] * z[0] + z[1] * z[1]).sqrt();
        let phi = z[1].atan2(z[0]).rem_euclid(TAU);
        let fr = ((r.clamp(R_MIN, R_MAX) - R_MIN) / (R_MAX - R_MIN)) * (N_R - 1) as f64;
        let ir = (fr.floor() as usize).min(N_R - 2);
        let ar = fr - ir as f64;
        let fp = phi / TAU * N_PHI as f64;
        let ip = (fp.floor() as usize) % N_PHI;
        let ap = fp - fp.floor();
        let ip1 = (ip + 1) % N_PHI;
        let (a, b, c, d) = (
            ir * N_PHI + ip,
            ir * N_PHI + ip1,
            (ir + 1) * N_PHI + ip,
            (ir + 1) * N_PHI + ip1,
        );
        for ((o, t), (lo, hi)) in out.iter_mut().zip(&self.tables).zip(&self.limits) {
            let v0 = t[a] + (t[b] - t[a]) * ap;
            let v1 = t[c] + (t[d] - t[c]) * ap;
            let v = v0 + (v1 - v0) * ar;
            *o = v.clamp(*lo, *hi);
        }
    }
}
