//! Joint-angle (and foot-position) tables over the oscillator's polar state.

use primo_model::{CircleCache, Primitive};
use std::f64::consts::TAU;

/// Bytes of the table [`BakedPrimitive::with_layout`] allocates for `width` values per cell
/// (for estimating memory before baking).
pub fn table_bytes(width: usize) -> u64 {
    (N_R * N_PHI) as u64 * width as u64 * 4 + width as u64 * 24
}

/// Radii covered by the tables.
pub const R_MIN: f64 = 0.5;
/// Radii covered by the tables.
pub const R_MAX: f64 = 1.5;
/// 21 radii put r = 1 exactly on a grid row.
const N_R: usize = 21;
const N_PHI: usize = 512;

/// A primitive baked onto an `r x phi` grid of the oscillator state (21 x 512): by default
/// every channel's angle; with [`BakedPrimitive::with_layout`] any values computed from the
/// angles (the crowd bakes every rotation channel in BVH row order and the feet's positions).
/// Each value is stored as an `f32` difference from its value at `(r, phi) = (1, 0)` (kept in
/// `f64`; `CellGrid`), interleaved by grid cell so that one lookup of all values reads four
/// short contiguous runs of memory; a value that is the same in every cell (an offset, a
/// static channel) therefore comes out with exactly its bits.
#[derive(Debug, Clone)]
pub struct BakedPrimitive {
    /// The exact primitive.
    pub primitive: Primitive,
    grid: CellGrid,
    /// Per channel: allowed range in radians (training range plus a margin).
    limits: Vec<(f64, f64)>,
}

/// Values on the `r x phi` grid (21 x 512), the storage of a [`BakedPrimitive`] and of any
/// other table over the oscillator state: each value an `f32` difference from its value at
/// `(r, phi) = (1, 0)` (kept in `f64`), interleaved by cell.
#[derive(Debug, Clone)]
pub(crate) struct CellGrid {
    /// Values per grid cell.
    width: usize,
    /// Per value: its value at `(r, phi) = (1, 0)`.
    base: Vec<f64>,
    /// `[(ir * N_PHI + iphi) * width + k]`: differences from `base`.
    table: Vec<f32>,
}

/// The radius of grid row `ir`.
pub(crate) fn grid_radius(ir: usize) -> f64 {
    R_MIN + (R_MAX - R_MIN) * ir as f64 / (N_R - 1) as f64
}

impl CellGrid {
    /// `width` values per cell from `cell_fn(ir, ip, cell)`: cell `(N_R / 2, 0)` (radius 1,
    /// phase 0) first (the base), then every cell straight into `f32` differences.
    pub(crate) fn bake(
        width: usize,
        cell_fn: &mut dyn FnMut(usize, usize, &mut [f64]),
    ) -> CellGrid {
        let mut cell = vec![0.0; width];
        cell_fn(N_R / 2, 0, &mut cell);
        let base = cell.clone();
        let mut table = Vec::with_capacity(N_R * N_PHI * width);
        for ir in 0..N_R {
            for ip in 0..N_PHI {
                cell_fn(ir, ip, &mut cell);
                table.extend(cell.iter().zip(&base).map(|(v, b)| (v - b) as f32));
            }
        }
        CellGrid { width, base, table }
    }

    /// Values per cell.
    #[inline]
    pub(crate) fn width(&self) -> usize {
        self.width
    }

    /// The values stored at cell `(ir, ip)` into `out` (`width()` long).
    pub(crate) fn cell_values(&self, ir: usize, ip: usize, out: &mut [f64]) {
        let at = (ir * N_PHI + ip) * self.width;
        for ((o, d), b) in out
            .iter_mut()
            .zip(&self.table[at..at + self.width])
            .zip(&self.base)
        {
            *o = b + *d as f64;
        }
    }
}

impl BakedPrimitive {
    /// Bake every channel's angle, radians (cost: 21 rows of 512 states, each row from its
    /// sources sampled on a finer circle, `Primitive::joint_angles_on_circle`).
    ///
    /// ```
    /// # let golden = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/golden/model_v1.primo.json");
    /// let p = primo_model::Primitive::read(golden).unwrap();
    /// use primo_runtime::BakedPrimitive;
    /// let baked = BakedPrimitive::new(p.clone());
    /// let (mut exact, mut fast) = (vec![0.0; p.n_channels()], vec![0.0; baked.width()]);
    /// p.joint_angles([0.6, 0.8], &mut exact);
    /// baked.lookup([0.6, 0.8], &mut fast);
    /// assert!(exact.iter().zip(&fast).all(|(a, b)| (a - b).abs() < 1e-3));
    /// ```
    pub fn new(primitive: Primitive) -> BakedPrimitive {
        let nc = primitive.n_channels();
        BakedPrimitive::with_layout(primitive, nc, &mut |angles, cell| {
            cell.copy_from_slice(angles)
        })
    }

    /// Bake `width` values per state, computed by `cell_fn(angles, cell)` from the channel
    /// angles (radians, already clamped to [`BakedPrimitive::limits`]).
    pub fn with_layout(
        primitive: Primitive,
        width: usize,
        cell_fn: &mut dyn FnMut(&[f64], &mut [f64]),
    ) -> BakedPrimitive {
        BakedPrimitive::with_layout_cached(primitive, width, cell_fn, &mut CircleCache::default())
    }

    /// [`BakedPrimitive::with_layout`], with the sources sampled on circles kept in `cache`
    /// for the next primitive of the same sources (a model's other styles).
    pub fn with_layout_cached(
        primitive: Primitive,
        width: usize,
        cell_fn: &mut dyn FnMut(&[f64], &mut [f64]),
        cache: &mut CircleCache,
    ) -> BakedPrimitive {
        let nc = primitive.n_channels();
        // The angles of one radius row at a time, every phase (the sources on a finer circle,
        // `Primitive::joint_angles_on_circle`); the row of radius 1 first.
        let mut row = vec![0.0; N_PHI * nc];
        let mut row_of = N_R / 2;
        primitive.joint_angles_on_circle_cached(grid_radius(row_of), N_PHI, cache, &mut row);
        // Training range: the limit cycle's range, widened by 25 % on each side (and 5 degrees).
        let mut range = vec![(f64::INFINITY, f64::NEG_INFINITY); nc];
        for angles in row.chunks(nc.max(1)) {
            for (r, &a) in range.iter_mut().zip(angles) {
                *r = (r.0.min(a), r.1.max(a));
            }
        }
        let limits: Vec<(f64, f64)> = range
            .into_iter()
            .map(|(lo, hi)| {
                // Model validation bounds every value, so the range is finite; should it not
                // be, the channel keeps a fixed, ordered range instead of panicking in clamp.
                if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                    return (0.0, 0.0);
                }
                let margin = 0.25 * (hi - lo) + 5f64.to_radians();
                (lo - margin, hi + margin)
            })
            .collect();
        let mut angles = vec![0.0; nc];
        let grid = CellGrid::bake(width, &mut |ir, ip, cell| {
            if ir != row_of {
                row_of = ir;
                primitive.joint_angles_on_circle_cached(grid_radius(ir), N_PHI, cache, &mut row);
            }
            angles.copy_from_slice(&row[ip * nc..(ip + 1) * nc]);
            for (a, (lo, hi)) in angles.iter_mut().zip(&limits) {
                *a = a.max(*lo).min(*hi);
            }
            cell_fn(&angles, cell);
        });
        BakedPrimitive {
            primitive,
            grid,
            limits,
        }
    }

    /// Number of channels.
    pub fn n_channels(&self) -> usize {
        self.limits.len()
    }

    /// Number of values per lookup.
    pub fn width(&self) -> usize {
        self.grid.width
    }

    /// The table's storage (read by tables derived from it).
    pub(crate) fn grid(&self) -> &CellGrid {
        &self.grid
    }

    /// Each channel's allowed range in radians: its range on the limit cycle widened by a
    /// quarter on each side plus 5 degrees. Baked angles never leave it.
    pub fn limits(&self) -> &[(f64, f64)] {
        &self.limits
    }

    /// All baked values at state `z` (bilinear in `r` and `phi`, `r` clamped to the grid).
    /// `out.len() >= width()`.
    #[inline]
    pub fn lookup(&self, z: [f64; 2], out: &mut [f64]) {
        let r = (z[0] * z[0] + z[1] * z[1]).sqrt();
        self.lookup_polar(r, phase_rad(z[1], z[0]), out);
    }

    /// [`BakedPrimitive::lookup`] at radius `r` and phase `phi_rad` (any real value).
    #[inline]
    pub fn lookup_polar(&self, r: f64, phi_rad: f64, out: &mut [f64]) {
        let (head, tail) = out[..self.grid.width].split_at_mut(self.grid.width);
        self.lookup_polar_into(r, phi_rad, head, tail);
    }

    /// [`BakedPrimitive::lookup_polar`] with the values split between two outputs: the first
    /// `head.len()` go to `head`, the rest to `tail` (`head.len() + tail.len() == width()`).
    #[inline]
    pub fn lookup_polar_into(&self, r: f64, phi_rad: f64, head: &mut [f64], tail: &mut [f64]) {
        assert_eq!(
            head.len() + tail.len(),
            self.grid.width,
            "lookup outputs must hold width() values"
        );
        let cells = self.grid.cells(r, phi_rad);
        let h = head.len();
        self.grid.blend(&cells, 0, head);
        self.grid.blend(&cells, h, tail);
    }

    /// The four cells around `(r, phi)` and their weights: the same for every table of one
    /// width, so a blend of styles computes them once ([`CellGrid::weighted_into`]).
    #[inline]
    pub(crate) fn cells_at(&self, r: f64, phi_rad: f64) -> Cells {
        self.grid.cells_at(r, phi_rad)
    }

    /// The values `at .. at + out.len()` of [`BakedPrimitive::lookup_polar`] only.
    #[inline]
    pub fn lookup_polar_range(&self, r: f64, phi_rad: f64, at: usize, out: &mut [f64]) {
        assert!(
            at + out.len() <= self.grid.width,
            "lookup range past width()"
        );
        let cells = self.grid.cells(r, phi_rad);
        self.grid.blend(&cells, at, out);
    }
}

impl CellGrid {
    /// The four cells around `(r, phi)` (their offsets into the table) and the weights.
    #[inline]
    pub(crate) fn cells(&self, r: f64, phi_rad: f64) -> ([usize; 4], f32, f32) {
        let w = self.width;
        // Truncating casts (cheap; `floor` is a library call without SSE4.1) on values that
        // are >= 0 by construction.
        let fr = ((r.clamp(R_MIN, R_MAX) - R_MIN) / (R_MAX - R_MIN)) * (N_R - 1) as f64;
        let ir = if fr.is_finite() {
            (fr as usize).min(N_R - 2)
        } else {
            N_R / 2
        };
        let ar = (fr - ir as f64).clamp(0.0, 1.0) as f32;
        let fp = cycle_fraction(phi_rad) * N_PHI as f64;
        let ip = (fp as usize).min(N_PHI - 1);
        let ap = (fp - ip as f64).clamp(0.0, 1.0) as f32;
        let ip1 = if ip + 1 == N_PHI { 0 } else { ip + 1 };
        let at = |i: usize, p: usize| (i * N_PHI + p) * w;
        (
            [at(ir, ip), at(ir, ip1), at(ir + 1, ip), at(ir + 1, ip1)],
            ar,
            ap,
        )
    }

    /// Values `at .. at + out.len()` interpolated from `cells`.
    #[inline]
    pub(crate) fn blend(&self, cells: &([usize; 4], f32, f32), at: usize, out: &mut [f64]) {
        let n = out.len();
        let ([a, b, c, d], ar, ap) = *cells;
        let t = &self.table;
        let (ta, tb, tc, td) = (
            &t[a + at..a + at + n],
            &t[b + at..b + at + n],
            &t[c + at..c + at + n],
            &t[d + at..d + at + n],
        );
        let base = &self.base[at..at + n];
        for k in 0..n {
            out[k] = base[k] + bilinear(ta[k], tb[k], tc[k], td[k], ar, ap) as f64;
        }
    }

    /// [`CellGrid::blend`] at cells from [`CellGrid::cells_at`] of this table.
    #[inline]
    pub(crate) fn blend_at(&self, cells: &Cells, at: usize, out: &mut [f64]) {
        self.blend(&cells.0, at, out);
    }

    /// The four cells around `(r, phi)` and their weights: the same for every table of one
    /// width, so a blend of styles computes them once ([`CellGrid::weighted_into`]).
    #[inline]
    pub(crate) fn cells_at(&self, r: f64, phi_rad: f64) -> Cells {
        Cells(self.cells(r, phi_rad))
    }

    /// `head` and `tail` get (`add`: += ) `weight` times the values at `cells`: the first
    /// `head.len()` values, then the next `tail.len()` (at most `width()` in all; an empty
    /// `tail` skips the rest; `cells` from a table of this width).
    #[inline(always)]
    pub(crate) fn weighted_into(
        &self,
        cells: &Cells,
        weight: f64,
        add: bool,
        head: &mut [f64],
        tail: &mut [f64],
    ) {
        debug_assert!(
            (tail.is_empty() && head.len() <= self.width) || head.len() + tail.len() == self.width
        );
        let h = head.len();
        self.blend_weighted(&cells.0, 0, weight, add, head);
        if !tail.is_empty() {
            self.blend_weighted(&cells.0, h, weight, add, tail);
        }
    }

    /// `out (+)= weight * values at .. at + out.len()` interpolated from `cells`.
    #[inline(always)]
    fn blend_weighted(
        &self,
        cells: &([usize; 4], f32, f32),
        at: usize,
        weight: f64,
        add: bool,
        out: &mut [f64],
    ) {
        let n = out.len();
        let ([a, b, c, d], ar, ap) = *cells;
        let t = &self.table;
        let (ta, tb, tc, td) = (
            &t[a + at..a + at + n],
            &t[b + at..b + at + n],
            &t[c + at..c + at + n],
            &t[d + at..d + at + n],
        );
        let base = &self.base[at..at + n];
        if add {
            for k in 0..n {
                let v = bilinear(ta[k], tb[k], tc[k], td[k], ar, ap);
                out[k] += weight * (base[k] + v as f64);
            }
        } else {
            for k in 0..n {
                let v = bilinear(ta[k], tb[k], tc[k], td[k], ar, ap);
                out[k] = weight * (base[k] + v as f64);
            }
        }
    }

    /// Ask the memory system for the four cells of `cells` ahead of their lookup (a crowd
    /// reads its characters' cells at scattered phases, so each lookup would otherwise wait
    /// on memory): a hint, with no effect on any value.
    #[inline]
    pub(crate) fn prefetch(&self, cells: &Cells) {
        let ([a, _, c, _], _, _) = cells.0;
        // The two cells of a radius row are adjacent (but at the wrap of the phase).
        let run = 2 * self.width;
        if run == 0 {
            return;
        }
        for start in [a, c] {
            let end = (start + run).min(self.table.len());
            let mut i = start;
            while i < end {
                prefetch_read(&self.table[i]);
                i += 16; // 64-byte lines of f32
            }
            prefetch_read(&self.table[end - 1]);
        }
    }
}

/// The cells of one lookup (offsets and weights), shared by tables of one width.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Cells(([usize; 4], f32, f32));

/// Bilinear interpolation of four stored differences (`a`, `b` along the phase at the lower
/// radius, `c`, `d` at the upper).
#[inline(always)]
fn bilinear(a: f32, b: f32, c: f32, d: f32, ar: f32, ap: f32) -> f32 {
    let near = a + ap * (b - a);
    let far = c + ap * (d - c);
    near + ar * (far - near)
}

/// A hint to load the cache line holding `v` (nothing on targets without one).
#[inline(always)]
fn prefetch_read(v: &f32) {
    // The one `unsafe` of the runtime: the intrinsic takes a raw pointer.
    #[cfg(target_arch = "x86_64")]
    #[allow(unsafe_code)]
    // SAFETY: `v` is a live reference, SSE is part of the x86_64 baseline, and a prefetch
    // reads nothing the program sees and never faults.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
            (v as *const f32).cast::<i8>(),
        );
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = v;
}

/// `atan2(y, x)` in `(-pi, pi]` within 5e-10 rad (tested), about twice as fast as the
/// library's: the oscillator's phase, read for every character every frame. The ratio of the
/// smaller to the larger of `|x|`, `|y|` is taken into `|u| <= tan(pi / 8)` (`atan t = pi / 4 +
/// atan((t - 1) / (t + 1))` above it), where the Taylor series of `atan` to `u^19` is within
/// `|u|^21 / 21 < 4.4e-10` of it; the octant is put back by symmetry. Not finite or both zero:
/// the library's `atan2`.
#[inline]
pub(crate) fn phase_rad(y: f64, x: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    let (ax, ay) = (x.abs(), y.abs());
    let (num, den) = if ay > ax { (ax, ay) } else { (ay, ax) };
    if !(den > 0.0 && den < f64::INFINITY) {
        return y.atan2(x);
    }
    let t = num / den;
    let (u, base) = if t > std::f64::consts::SQRT_2 - 1.0 {
        ((t - 1.0) / (t + 1.0), FRAC_PI_4)
    } else {
        (t, 0.0)
    };
    let z = u * u;
    let (z2, z4) = (z * z, z * z * z * z);
    // 1 - z/3 + z^2/5 - ... - z^9/19, by Estrin's scheme (short dependency chains).
    let p01 = 1.0 - z / 3.0;
    let p23 = 1.0 / 5.0 - z / 7.0;
    let p45 = 1.0 / 9.0 - z / 11.0;
    let p67 = 1.0 / 13.0 - z / 15.0;
    let p89 = 1.0 / 17.0 - z / 19.0;
    let p = (p01 + z2 * p23) + z4 * ((p45 + z2 * p67) + z4 * p89);
    let mut a = base + u * p;
    if ay > ax {
        a = FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = PI - a;
    }
    if y < 0.0 { -a } else { a }
}

/// `phi_rad / 2 pi` wrapped into `[0, 1)` (0 for a non-finite phase).
#[inline]
pub(crate) fn cycle_fraction(phi_rad: f64) -> f64 {
    let c = phi_rad / TAU;
    if !c.is_finite() {
        return 0.0;
    }
    let c = if c.abs() < 1e15 {
        c - (c as i64) as f64
    } else {
        c.rem_euclid(1.0)
    };
    let c = if c < 0.0 { c + 1.0 } else { c };
    if c >= 1.0 { 0.0 } else { c }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_fast_phase_is_within_its_bound_of_atan2() {
        let mut worst = 0.0f64;
        let mut z = 0x9E37_79B9_7F4A_7C15u64;
        for k in 0..200_000 {
            z ^= z << 13;
            z ^= z >> 7;
            z ^= z << 17;
            let a = (z >> 11) as f64 / (1u64 << 53) as f64 * std::f64::consts::TAU
                - std::f64::consts::PI;
            let r = 10f64.powi((k % 13) - 6);
            let (y, x) = (r * a.sin(), r * a.cos());
            worst = worst.max((super::phase_rad(y, x) - y.atan2(x)).abs());
        }
        for (y, x) in [
            (0.0, 1.0),
            (0.0, -1.0),
            (1.0, 0.0),
            (-1.0, 0.0),
            (1.0, 1.0),
            (-1.0, -1.0),
            (1e-300, -1.0),
            (-2.0, 2.0),
        ] {
            worst = worst.max((super::phase_rad(y, x) - f64::atan2(y, x)).abs());
        }
        assert!(worst < 5e-10, "{worst}");
        assert!(super::phase_rad(0.0, 0.0) == 0.0 && super::phase_rad(f64::NAN, 1.0).is_nan());
    }
}
