//! Joint-angle (and foot-position) tables over the oscillator's polar state.

use primo_model::Primitive;
use std::f64::consts::TAU;

/// Radii covered by the tables.
pub const R_MIN: f64 = 0.5;
/// Radii covered by the tables.
pub const R_MAX: f64 = 1.5;
/// 21 radii put r = 1 exactly on a grid row.
const N_R: usize = 21;
const N_PHI: usize = 512;

/// A primitive with every channel baked onto an `r x phi` grid (21 x 512), stored interleaved
/// by grid cell so that one lookup of all values reads contiguous memory.
#[derive(Debug, Clone)]
pub struct BakedPrimitive {
    /// The exact primitive.
    pub primitive: Primitive,
    /// Values per grid cell: the channels, then any extra baked values.
    width: usize,
    channels: usize,
    /// `[(ir * N_PHI + iphi) * width + k]`.
    table: Vec<f64>,
    /// Per channel: allowed range (training range plus a margin).
    limits: Vec<(f64, f64)>,
}

impl BakedPrimitive {
    /// Bake every channel (cost: channels x 10752 exact evaluations).
    pub fn new(primitive: Primitive) -> BakedPrimitive {
        BakedPrimitive::with_extra(primitive, 0, &mut |_, _| {})
    }

    /// Bake every channel plus `extra` more values per state, computed by
    /// `extra_fn(angles, out)` from the exact channel angles (used for foot positions).
    pub fn with_extra(
        primitive: Primitive,
        extra: usize,
        extra_fn: &mut dyn FnMut(&[f64], &mut [f64]),
    ) -> BakedPrimitive {
        let nc = primitive.n_channels();
        let width = nc + extra;
        let mut table = vec![0.0; N_R * N_PHI * width];
        let mut out = vec![0.0; nc];
        for ir in 0..N_R {
            let r = R_MIN + (R_MAX - R_MIN) * ir as f64 / (N_R - 1) as f64;
            for ip in 0..N_PHI {
                let phi = TAU * ip as f64 / N_PHI as f64;
                primitive.joint_angles([r * phi.cos(), r * phi.sin()], &mut out);
                let cell = &mut table[(ir * N_PHI + ip) * width..(ir * N_PHI + ip + 1) * width];
                cell[..nc].copy_from_slice(&out);
                extra_fn(&out, &mut cell[nc..]);
            }
        }
        // Training range: the limit cycle's range, widened by 25 % on each side (and 5 degrees).
        let row = N_R / 2;
        let limits = (0..nc)
            .map(|c| {
                let vals = (0..N_PHI).map(|ip| table[(row * N_PHI + ip) * width + c]);
                let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(v), b.max(v))
                });
                let margin = 0.25 * (hi - lo) + 5f64.to_radians();
                (lo - margin, hi + margin)
            })
            .collect();
        BakedPrimitive {
            primitive,
            width,
            channels: nc,
            table,
            limits,
        }
    }

    /// Number of channels.
    pub fn n_channels(&self) -> usize {
        self.channels
    }

    /// Number of values per lookup (channels and extras).
    pub fn width(&self) -> usize {
        self.width
    }

    /// All baked values at state `z` (bilinear in `r` and `phi`, `r` clamped to the grid);
    /// channel angles are clamped to their allowed range. `out.len() >= width()`.
    #[inline]
    pub fn lookup(&self, z: [f64; 2], out: &mut [f64]) {
        let w = self.width;
        let r = (z[0] * z[0] + z[1] * z[1]).sqrt();
        let phi = z[1].atan2(z[0]).rem_euclid(TAU);
        let fr = ((r.clamp(R_MIN, R_MAX) - R_MIN) / (R_MAX - R_MIN)) * (N_R - 1) as f64;
        let ir = (fr.floor() as usize).min(N_R - 2);
        let ar = fr - ir as f64;
        let fp = phi / TAU * N_PHI as f64;
        let ip = (fp.floor() as usize) % N_PHI;
        let ap = fp - fp.floor();
        let ip1 = (ip + 1) % N_PHI;
        let t = &self.table;
        let (a, b, c, d) = (
            (ir * N_PHI + ip) * w,
            (ir * N_PHI + ip1) * w,
            ((ir + 1) * N_PHI + ip) * w,
            ((ir + 1) * N_PHI + ip1) * w,
        );
        let (wa, wb, wc, wd) = (
            (1.0 - ar) * (1.0 - ap),
            (1.0 - ar) * ap,
            ar * (1.0 - ap),
            ar * ap,
        );
        for (k, o) in out.iter_mut().enumerate().take(w) {
            *o = wa * t[a + k] + wb * t[b + k] + wc * t[c + k] + wd * t[d + k];
        }
        for (o, (lo, hi)) in out.iter_mut().zip(&self.limits) {
            *o = o.clamp(*lo, *hi);
        }
    }
}
