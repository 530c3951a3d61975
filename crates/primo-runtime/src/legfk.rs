//! Contact points from a pose: forward kinematics of the legs only.
//!
//! A model of one style reads its contact points (relative to the pelvis) from the same baked
//! table as its angles. A blend of styles cannot: its angles are the weighted sums of the
//! styles' angles, and the forward kinematics of a weighted sum of Euler angles is not the
//! weighted sum of the styles' points (the difference reaches a few centimetres between two
//! distant styles, which a pinned foot would show as slide). [`LegFk::points_into`] walks
//! the joints above the contact points, pelvis first:
//!
//! `R_j = R_parent(j) · R_a1(θ1) R_a2(θ2) R_a3(θ3)`, `t_j = t_parent(j) + R_parent(j) · o_j`,
//!
//! with `o_j` the joint's translation from its parent (the pelvis at the origin, heading not
//! applied), and each point is `R_j · p + t_j` for its offset `p` in its joint's frame: the
//! same transform the baking uses. Rotations are 3 x 3 matrices right-multiplied one axis at a
//! time (an elementary rotation changes two columns), and the sines and cosines come from
//! [`sin_cos_lanes`], branch-free polynomials within about 1.5e-16 of the true values,
//! [`LANES`] angles at a time. It runs with no allocation: at most [`MAX_LEG_JOINTS`] joints,
//! on the stack. The runtime walks the legs of blends of more than three styles; blends of
//! two or three read pair corrections baked with this walk (`style` module docs).

use crate::contact::ContactPointInfo;
use nalgebra::Vector3;
use primo_bvh::{Axis, Joint};
use std::ops::Range;

/// The most joints [`LegFk::points_into`] walks (the pelvis and every joint above a contact
/// point; rigs with twist and roll bones in the legs have 15-25); a model with more keeps
/// the weighted sums of its styles' points.
pub(crate) const MAX_LEG_JOINTS: usize = 64;

/// Legs of at most this many joints (most skeletons) are walked with buffers of this size:
/// less stack to clear per walk than [`MAX_LEG_JOINTS`] needs.
const SMALL_LEG_JOINTS: usize = 16;

/// One joint of the walk.
#[derive(Debug, Clone)]
struct LegJoint {
    /// Slot of its parent in the walk (0 for the pelvis itself).
    parent: usize,
    /// Its translation from the parent (zero for the pelvis).
    offset: Vector3<f64>,
    /// Its rotation channels in `Pose::rotations_rad`, and their axes in channel order.
    rotations: Range<usize>,
    axes: [Axis; 3],
}

/// The joints above the contact points, in hierarchy order with the pelvis first, and per
/// contact point the slot of its joint and its offset there.
#[derive(Debug, Clone, Default)]
pub(crate) struct LegFk {
    joints: Vec<LegJoint>,
    points: Vec<(usize, Vector3<f64>)>,
    /// Every walked rotation channel's index in `Pose::rotations_rad`, in walk order.
    angles: Vec<usize>,
}

impl LegFk {
    /// The walk for `chain` (the pelvis and every joint above a point, in hierarchy order);
    /// empty (so [`LegFk::points_into`] declines) when it cannot be walked.
    pub(crate) fn new(
        chain: &[usize],
        joints: &[Joint],
        pelvis: usize,
        rotation_range: &[Range<usize>],
        parent_from_joint_translation: &[Vector3<f64>],
        points: &[ContactPointInfo],
    ) -> LegFk {
        let slot = |j: usize| chain.iter().position(|&c| c == j);
        let mut walk = Vec::with_capacity(chain.len());
        for (s, &j) in chain.iter().enumerate() {
            let axes: Vec<Axis> = joints[j].rotation_axes().collect();
            let parent = if j == pelvis {
                Some(0)
            } else {
                joints[j].parent.and_then(slot).filter(|&p| p < s)
            };
            let (Some(parent), true) = (parent, axes.len() <= 3 && (s == 0) == (j == pelvis))
            else {
                return LegFk::default();
            };
            let mut a = [Axis::X; 3];
            a[..axes.len()].copy_from_slice(&axes);
            walk.push(LegJoint {
                parent,
                offset: if j == pelvis {
                    Vector3::zeros()
                } else {
                    parent_from_joint_translation[j]
                },
                rotations: rotation_range[j].clone(),
                axes: a,
            });
        }
        let mut pts = Vec::with_capacity(points.len());
        for p in points {
            let Some(s) = slot(p.joint) else {
                return LegFk::default();
            };
            pts.push((s, p.offset));
        }
        if walk.is_empty() || walk.len() > MAX_LEG_JOINTS {
            return LegFk::default();
        }
        let angles = walk.iter().flat_map(|j| j.rotations.clone()).collect();
        LegFk {
            joints: walk,
            points: pts,
            angles,
        }
    }

    /// Whether [`LegFk::points_into`] can walk this model's legs.
    #[inline]
    pub(crate) fn can_walk(&self) -> bool {
        !self.joints.is_empty()
    }

    /// Every contact point relative to the pelvis (3 values per point into `rel`) for the
    /// rotation channels `rotations_rad` (pose order, heading not applied). Returns `false`,
    /// leaving `rel` as it is, when the model's legs could not be laid out for the walk.
    #[inline(always)]
    pub(crate) fn points_into(&self, rotations_rad: &[f64], rel: &mut [f64]) -> bool {
        if self.joints.is_empty() {
            return false;
        }
        if self.joints.len() <= SMALL_LEG_JOINTS {
            self.walk::<SMALL_LEG_JOINTS>(rotations_rad, rel);
        } else {
            self.walk_long(rotations_rad, rel);
        }
        true
    }

    /// The walk of legs of more than [`SMALL_LEG_JOINTS`] joints: rare, so kept out of line
    /// (one copy, not one per caller of [`LegFk::points_into`]).
    #[inline(never)]
    fn walk_long(&self, rotations_rad: &[f64], rel: &mut [f64]) {
        self.walk::<MAX_LEG_JOINTS>(rotations_rad, rel);
    }

    /// [`LegFk::points_into`] with buffers for `N >= self.joints.len()` joints.
    #[inline(always)]
    fn walk<const N: usize>(&self, rotations_rad: &[f64], rel: &mut [f64]) {
        // Every sine and cosine first, [`LANES`] at a time: they do not depend on each other,
        // so they run side by side in vector registers instead of waiting on the chain of
        // matrix products. (At most 3 angles per joint, and 3 N is a multiple of LANES.)
        let mut a = [[0.0; 3]; N];
        let a = a.as_flattened_mut();
        for (v, &i) in a.iter_mut().zip(&self.angles) {
            *v = rotations_rad[i];
        }
        let (mut sin, mut cos) = ([[0.0; 3]; N], [[0.0; 3]; N]);
        let (sin, cos) = (sin.as_flattened_mut(), cos.as_flattened_mut());
        let used = self.angles.len().div_ceil(LANES) * LANES;
        for ((x, s), c) in a[..used]
            .chunks_exact(LANES)
            .zip(sin[..used].chunks_exact_mut(LANES))
            .zip(cos[..used].chunks_exact_mut(LANES))
        {
            sin_cos_lanes(x, s, c);
        }
        // Rotations as three columns each; positions.
        let mut rot = [[[0.0f64; 3]; 3]; N];
        let mut pos = [[0.0f64; 3]; N];
        let mut k = 0;
        for (s, j) in self.joints.iter().enumerate() {
            let (mut r, t) = if s == 0 {
                (
                    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                    [0.0; 3],
                )
            } else {
                let (pr, pt, o) = (&rot[j.parent], &pos[j.parent], &j.offset);
                let t = std::array::from_fn(|row| {
                    pt[row] + pr[0][row] * o.x + pr[1][row] * o.y + pr[2][row] * o.z
                });
                (*pr, t)
            };
            for &axis in &j.axes[..j.rotations.len()] {
                let (sn, cs) = (sin[k], cos[k]);
                k += 1;
                match axis {
                    Axis::X => rotate_columns::<1, 2>(&mut r, sn, cs),
                    Axis::Y => rotate_columns::<2, 0>(&mut r, sn, cs),
                    Axis::Z => rotate_columns::<0, 1>(&mut r, sn, cs),
                }
            }
            rot[s] = r;
            pos[s] = t;
        }
        for (&(s, o), out) in self.points.iter().zip(rel.chunks_exact_mut(3)) {
            let (r, t) = (&rot[s], &pos[s]);
            for (row, v) in out.iter_mut().enumerate() {
                *v = t[row] + r[0][row] * o.x + r[1][row] * o.y + r[2][row] * o.z;
            }
        }
    }
}

const _: () = assert!(
    (3 * SMALL_LEG_JOINTS).is_multiple_of(LANES) && (3 * MAX_LEG_JOINTS).is_multiple_of(LANES)
);

/// `r = r · R_axis(angle)` for the rotation's sine and cosine, `r` by columns: an elementary
/// rotation mixes two columns, `A` and `B` (`R_x`: y and z; `R_y`: z and x; `R_z`: x and y):
/// `A' = c A + s B`, `B' = c B - s A`.
#[inline]
fn rotate_columns<const A: usize, const B: usize>(r: &mut [[f64; 3]; 3], s: f64, c: f64) {
    for row in 0..3 {
        let (u, v) = (r[A][row], r[B][row]);
        r[A][row] = c * u + s * v;
        r[B][row] = c * v - s * u;
    }
}

/// Values [`sin_cos_lanes`] takes at a time.
pub(crate) const LANES: usize = 4;

/// `(sin x, cos x)`: [`sin_cos_lanes`] of one value (for the tests).
#[cfg(test)]
fn sin_cos(x: f64) -> (f64, f64) {
    let (mut s, mut c) = ([0.0; LANES], [0.0; LANES]);
    sin_cos_lanes(&[x; LANES], &mut s, &mut c);
    (s[0], c[0])
}

/// `sin x` and `cos x` of [`LANES`] values: Cody-Waite reduction by pi/2 and the fdlibm
/// kernels on `[-pi/4, pi/4]`, within about 1.5e-16 of the true values for `|x|` below 1e5
/// (an absolute bound: next to a multiple of pi/2 the one-step reduction loses relative
/// precision in the value that is near 0, which placing feet never sees); the standard
/// library's for every lane when one lane is beyond that or not finite. The lanes share no
/// branch, so the compiler keeps them side by side in vector registers.
// The constants are fdlibm's as published (`k_sin.c`, `k_cos.c`, `e_rem_pio2.c`).
#[allow(clippy::excessive_precision)]
#[inline(always)]
pub(crate) fn sin_cos_lanes(x: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    let (x, sin, cos) = (&x[..LANES], &mut sin[..LANES], &mut cos[..LANES]);
    // Any lane that is far or not finite (NaN is neither below nor at 1e5).
    if x.iter()
        .fold(false, |far, v| far | (v.abs() >= 1e5 || v.is_nan()))
    {
        for ((v, s), c) in x.iter().zip(sin.iter_mut()).zip(cos.iter_mut()) {
            (*s, *c) = v.sin_cos();
        }
        return;
    }
    const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
    // pi/2 split so that k * PIO2_HI is exact for the k this range gives.
    const PIO2_HI: f64 = 1.570_796_326_734_125_614_17;
    const PIO2_LO: f64 = 6.077_100_506_506_192_249_32e-11;
    // Adding and taking away 1.5 * 2^52 rounds to the nearest integer, whose low bits the
    // sum's mantissa holds: the quadrant, without a conversion.
    const ROUND: f64 = 6_755_399_441_055_744.0;
    for i in 0..LANES {
        let shifted = x[i] * FRAC_2_PI + ROUND;
        let kf = shifted - ROUND;
        let q = shifted.to_bits() & 3;
        let r = (x[i] - kf * PIO2_HI) - kf * PIO2_LO;
        let z = r * r;
        let s = r + r
            * z
            * (-1.666_666_666_666_663_243_48e-1
                + z * (8.333_333_333_322_489_461_24e-3
                    + z * (-1.984_126_982_985_794_931_34e-4
                        + z * (2.755_731_370_707_006_767_89e-6
                            + z * (-2.505_076_025_340_686_341_95e-8
                                + z * 1.589_690_995_211_550_102_21e-10)))));
        let c = 1.0 - 0.5 * z
            + z * z
                * (4.166_666_666_666_660_190_37e-2
                    + z * (-1.388_888_888_887_410_957_49e-3
                        + z * (2.480_158_728_947_672_941_78e-5
                            + z * (-2.755_731_435_139_066_330_35e-7
                                + z * (2.087_572_321_298_174_827_90e-9
                                    + z * -1.135_964_755_778_819_482_65e-11)))));
        // Odd quadrants swap sine and cosine, and the sign bits flip as the quadrant turns.
        let swap = 0u64.wrapping_sub(q & 1);
        let (sb, cb) = (s.to_bits(), c.to_bits());
        let sin_sign = (q >> 1) << 63;
        let cos_sign = (((q + 1) >> 1) & 1) << 63;
        sin[i] = f64::from_bits(((sb & !swap) | (cb & swap)) ^ sin_sign);
        cos[i] = f64::from_bits(((cb & !swap) | (sb & swap)) ^ cos_sign);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    #[test]
    fn sin_cos_agrees_with_the_standard_library() {
        let mut worst = 0.0f64;
        let mut x = -60.0;
        while x < 60.0 {
            let (s, c) = sin_cos(x);
            let (es, ec) = x.sin_cos();
            worst = worst.max((s - es).abs()).max((c - ec).abs());
            x += 0.000_731;
        }
        for x in [60.5, -1234.567, 31_415.9, 99_999.9, -99_999.9] {
            let (s, c) = sin_cos(x);
            let (es, ec) = x.sin_cos();
            worst = worst.max((s - es).abs()).max((c - ec).abs());
        }
        assert!(worst < 1e-15, "worst {worst:e}");
        for x in [0.0, -0.0, 1e5, -3e7, f64::NAN, f64::INFINITY] {
            let (s, c) = sin_cos(x);
            let (es, ec) = x.sin_cos();
            assert!(s.to_bits() == es.to_bits() || (s - es).abs() < 1e-15, "{x}");
            assert!(c.to_bits() == ec.to_bits() || (c - ec).abs() < 1e-15, "{x}");
        }
    }

    #[test]
    fn elementary_rotations_match_the_bvh_channel_rotation() {
        let angles = [0.3, -1.2, 2.5];
        for axes in [
            [Axis::Z, Axis::X, Axis::Y],
            [Axis::X, Axis::Y, Axis::Z],
            [Axis::Y, Axis::Z, Axis::X],
        ] {
            let mut r = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
            for (&a, &ax) in angles.iter().zip(&axes) {
                let (s, c) = sin_cos(a);
                match ax {
                    Axis::X => rotate_columns::<1, 2>(&mut r, s, c),
                    Axis::Y => rotate_columns::<2, 0>(&mut r, s, c),
                    Axis::Z => rotate_columns::<0, 1>(&mut r, s, c),
                }
            }
            let q = primo_bvh::channel_rotation(axes.iter().copied().zip(angles));
            let m = Matrix3::from_fn(|row, col| r[col][row]);
            let d = (m - *q.to_rotation_matrix().matrix()).abs().max();
            assert!(d < 1e-14, "{axes:?}: {d:e}");
        }
    }

    /// A pelvis (3 rotations) with one leg of `leg` joints (3 rotations each), 40 units per
    /// bone along -y, and a heel on the last joint: the chain, joints, pelvis, rotation
    /// ranges, translations and points `LegFk::new` takes.
    #[allow(clippy::type_complexity)]
    fn synthetic(
        leg: usize,
    ) -> (
        Vec<usize>,
        Vec<Joint>,
        Vec<Range<usize>>,
        Vec<Vector3<f64>>,
        Vec<ContactPointInfo>,
    ) {
        use primo_bvh::Channel;
        let rot = vec![
            Channel::Rotation(Axis::Z),
            Channel::Rotation(Axis::X),
            Channel::Rotation(Axis::Y),
        ];
        let joints: Vec<Joint> = (0..=leg)
            .map(|j| Joint {
                name: format!("j{j}"),
                parent: j.checked_sub(1),
                offset: if j == 0 {
                    Vector3::zeros()
                } else {
                    Vector3::new(0.0, -40.0, 0.0)
                },
                channels: rot.clone(),
                end_sites: Vec::new(),
                first_channel: 3 * j,
            })
            .collect();
        let ranges = (0..=leg).map(|j| 3 * j..3 * j + 3).collect();
        let translations = joints.iter().map(|j| j.offset).collect();
        let points = vec![ContactPointInfo {
            foot: 0,
            name: "heel".into(),
            joint: leg,
            offset: Vector3::new(0.0, -5.0, 3.0),
            contact: vec![[0.0, 0.5]],
        }];
        ((0..=leg).collect(), joints, ranges, translations, points)
    }

    #[test]
    fn a_synthetic_leg_is_walked_and_bad_layouts_are_declined() {
        let (chain, joints, ranges, tr, points) = synthetic(3);
        let fk = LegFk::new(&chain, &joints, 0, &ranges, &tr, &points);
        assert!(fk.can_walk());
        // Straight: the heel hangs 3 bones and its offset below the pelvis.
        let mut rel = [0.0; 3];
        assert!(fk.points_into(&[0.0; 12], &mut rel));
        assert!(
            (rel[1] + 125.0).abs() < 1e-12 && (rel[2] - 3.0).abs() < 1e-12,
            "{rel:?}"
        );
        // The pelvis turned by 90 degrees about x (`R_x` takes -y to -z) carries the whole leg
        // and the heel's offset with it.
        let mut angles = [0.0; 12];
        angles[1] = std::f64::consts::FRAC_PI_2;
        assert!(fk.points_into(&angles, &mut rel));
        assert!(
            (rel[2] + 125.0).abs() < 1e-9 && (rel[1] + 3.0).abs() < 1e-9,
            "{rel:?}"
        );
        // The knee (third joint) bent as much folds the shin and the foot only.
        let mut angles = [0.0; 12];
        angles[7] = std::f64::consts::FRAC_PI_2;
        assert!(fk.points_into(&angles, &mut rel));
        assert!(
            (rel[1] + 83.0).abs() < 1e-9 && (rel[2] + 45.0).abs() < 1e-9,
            "{rel:?}"
        );

        // Declined (the crowd then keeps the weighted sums), and nothing written:
        let declined = |fk: LegFk| {
            assert!(!fk.can_walk());
            let mut rel = [7.0; 3];
            assert!(!fk.points_into(&[0.0; 12], &mut rel));
            assert_eq!(rel, [7.0; 3]);
        };
        // a joint with four rotation channels;
        let mut four = joints.clone();
        four[2].channels.push(primo_bvh::Channel::Rotation(Axis::X));
        declined(LegFk::new(&chain, &four, 0, &ranges, &tr, &points));
        // a chain that does not start at the pelvis;
        declined(LegFk::new(&chain[1..], &joints, 0, &ranges, &tr, &points));
        // a joint whose parent comes after it;
        let swapped = [0, 2, 1, 3];
        declined(LegFk::new(&swapped, &joints, 0, &ranges, &tr, &points));
        // a point on a joint outside the chain;
        declined(LegFk::new(&chain[..3], &joints, 0, &ranges, &tr, &points));
        // more joints than the walk holds.
        let (chain, joints, ranges, tr, mut points) = synthetic(MAX_LEG_JOINTS);
        points[0].joint = MAX_LEG_JOINTS;
        declined(LegFk::new(&chain, &joints, 0, &ranges, &tr, &points));
        let (chain, joints, ranges, tr, points) = synthetic(MAX_LEG_JOINTS - 1);
        assert!(LegFk::new(&chain, &joints, 0, &ranges, &tr, &points).can_walk());
    }

    #[test]
    fn legs_of_more_joints_than_the_small_buffers_are_walked() {
        // Either side of the small buffers' size, and the most the walk holds: straight,
        // then every joint bent by 0.1 rad about x (a circle of chords, checked against the
        // closed form).
        for leg in [
            SMALL_LEG_JOINTS - 1,
            SMALL_LEG_JOINTS,
            24,
            MAX_LEG_JOINTS - 1,
        ] {
            let (chain, joints, ranges, tr, points) = synthetic(leg);
            let fk = LegFk::new(&chain, &joints, 0, &ranges, &tr, &points);
            assert!(fk.can_walk(), "{leg}");
            let n = 3 * (leg + 1);
            let mut rel = [0.0; 3];
            assert!(fk.points_into(&vec![0.0; n], &mut rel));
            let straight = -(40.0 * leg as f64 + 5.0);
            assert!((rel[1] - straight).abs() < 1e-9 && (rel[2] - 3.0).abs() < 1e-9);
            let mut angles = vec![0.0; n];
            for j in 0..=leg {
                angles[3 * j + 1] = 0.1;
            }
            assert!(fk.points_into(&angles, &mut rel));
            // Joint j's frame is turned by 0.1 (j + 1) about x; bone j + 1 hangs from it.
            let (mut y, mut z) = (0.0, 0.0);
            for j in 0..=leg {
                let (s, c) = (0.1 * (j + 1) as f64).sin_cos();
                let (dy, dz) = if j < leg { (-40.0, 0.0) } else { (-5.0, 3.0) };
                y += c * dy - s * dz;
                z += s * dy + c * dz;
            }
            assert!(
                (rel[1] - y).abs() < 1e-9 && (rel[2] - z).abs() < 1e-9,
                "{leg}: {rel:?} against {y} {z}"
            );
        }
    }

    #[test]
    fn the_walk_puts_the_points_where_the_baked_table_does() {
        // The golden model (two joints, heels at their joints) and the bundled sample (18
        // joints, heel, toe and toe-end points with their offsets, joints below moved joints).
        for file in [
            "/../../tests/golden/model_v1.primo.json",
            "/../../data/sample_walk.primo.json",
        ] {
            walk_matches_the_table(&format!("{}{file}", env!("CARGO_MANIFEST_DIR")));
        }
    }

    fn walk_matches_the_table(file: &str) {
        let p = primo_model::Primitive::read(file).unwrap();
        let m = crate::model::CharacterModel::new(p).unwrap();
        let np = m.points.len();
        assert!(np >= 2);
        assert!(m.leg_fk.can_walk(), "{file}");
        let mut rot = vec![0.0; m.rotation_channels()];
        let (mut baked, mut walked) = (vec![0.0; 3 * np], vec![0.0; 3 * np]);
        let mut worst = 0.0f64;
        for k in 0..64 {
            let phi = std::f64::consts::TAU * k as f64 / 64.0 + 0.01;
            for r in [0.8, 1.0, 1.2] {
                m.baked.lookup_polar_into(r, phi, &mut rot, &mut baked);
                assert!(m.leg_fk.points_into(&rot, &mut walked));
                for (a, b) in baked.iter().zip(&walked) {
                    worst = worst.max((a - b).abs());
                }
            }
        }
        // Bilinear interpolation of the baked points against the walk of interpolated angles:
        // the same to well under a millimetre (model units: centimetres here).
        assert!(worst < 0.02, "{file}: worst {worst}");
    }
}
