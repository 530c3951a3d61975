//! Channels, axes and Euler-angle conventions.
//!
//! BVH rotation channels are applied in the order they are listed: a joint with
//! `Zrotation Xrotation Yrotation` has the local rotation `Rz(z) * Rx(x) * Ry(y)`, so that a
//! point in the joint's frame maps to its parent's frame as `p_parent = T * Rz * Rx * Ry * p`.
//! Angles are degrees in the file and radians everywhere in primo's API.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use std::fmt;

/// A coordinate axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    /// The x axis.
    X,
    /// The y axis.
    Y,
    /// The z axis.
    Z,
}

impl Axis {
    /// 0, 1 or 2.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// The unit vector along this axis.
    pub fn unit(self) -> nalgebra::Unit<Vector3<f64>> {
        match self {
            Axis::X => Vector3::x_axis(),
            Axis::Y => Vector3::y_axis(),
            Axis::Z => Vector3::z_axis(),
        }
    }

    /// The letter, upper case.
    pub fn letter(self) -> char {
        match self {
            Axis::X => 'X',
            Axis::Y => 'Y',
            Axis::Z => 'Z',
        }
    }

    fn from_letter(c: u8) -> Option<Axis> {
        match c.to_ascii_uppercase() {
            b'X' => Some(Axis::X),
            b'Y' => Some(Axis::Y),
            b'Z' => Some(Axis::Z),
            _ => None,
        }
    }
}

/// One animated degree of freedom of a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Translation along an axis, in the file's length unit.
    Position(Axis),
    /// Rotation about an axis; degrees in the file, radians in primo's curves.
    Rotation(Axis),
}

impl Channel {
    /// Parse a BVH channel name such as `Xposition` or `Zrotation` (case-insensitive).
    pub fn from_name(name: &[u8]) -> Option<Channel> {
        if name.len() != 9 {
            return None;
        }
        let axis = Axis::from_letter(name[0])?;
        let rest = &name[1..];
        if rest.eq_ignore_ascii_case(b"position") {
            Some(Channel::Position(axis))
        } else if rest.eq_ignore_ascii_case(b"rotation") {
            Some(Channel::Rotation(axis))
        } else {
            None
        }
    }

    /// The canonical BVH name (`Xposition`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Channel::Position(Axis::X) => "Xposition",
            Channel::Position(Axis::Y) => "Yposition",
            Channel::Position(Axis::Z) => "Zposition",
            Channel::Rotation(Axis::X) => "Xrotation",
            Channel::Rotation(Axis::Y) => "Yrotation",
            Channel::Rotation(Axis::Z) => "Zrotation",
        }
    }

    /// True for rotation channels.
    pub fn is_rotation(self) -> bool {
        matches!(self, Channel::Rotation(_))
    }

    /// The axis.
    pub fn axis(self) -> Axis {
        match self {
            Channel::Position(a) | Channel::Rotation(a) => a,
        }
    }
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A Tait-Bryan rotation order: `EulerOrder([Z, X, Y])` means `R = Rz * Rx * Ry`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct EulerOrder(pub [Axis; 3]);

impl EulerOrder {
    /// The six Tait-Bryan orders.
    pub const ALL: [EulerOrder; 6] = [
        EulerOrder([Axis::X, Axis::Y, Axis::Z]),
        EulerOrder([Axis::X, Axis::Z, Axis::Y]),
        EulerOrder([Axis::Y, Axis::X, Axis::Z]),
        EulerOrder([Axis::Y, Axis::Z, Axis::X]),
        EulerOrder([Axis::Z, Axis::X, Axis::Y]),
        EulerOrder([Axis::Z, Axis::Y, Axis::X]),
    ];

    /// The middle angle (radians, in `[-pi/2, pi/2]`) of rotation matrix `m` in this order:
    /// the one that is +-pi/2 at gimbal lock.
    pub fn middle_angle(self, m: &Matrix3<f64>) -> f64 {
        let [a, b, c] = self.0;
        let (i, j, k) = (a.index(), b.index(), c.index());
        let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
        (s * m[(i, k)]).clamp(-1.0, 1.0).asin()
    }

    /// Parse `"ZXY"` and the like (case-insensitive; the three axes must differ).
    ///
    /// ```
    /// use primo_bvh::{Axis, EulerOrder};
    /// let order: EulerOrder = "zxy".parse().unwrap();
    /// assert_eq!(order, EulerOrder([Axis::Z, Axis::X, Axis::Y]));
    /// let e = "XXY".parse::<EulerOrder>().unwrap_err();
    /// assert!(e.starts_with("`XXY` is not a rotation order"), "{e}");
    /// ```
    pub fn parse(text: &str) -> Option<EulerOrder> {
        let b = text.as_bytes();
        if b.len() != 3 {
            return None;
        }
        let a = [
            Axis::from_letter(b[0])?,
            Axis::from_letter(b[1])?,
            Axis::from_letter(b[2])?,
        ];
        if a[0] == a[1] || a[1] == a[2] || a[0] == a[2] {
            return None;
        }
        Some(EulerOrder(a))
    }

    /// The rotation `R_a(angles[0]) * R_b(angles[1]) * R_c(angles[2])`, angles in radians.
    pub fn to_quaternion(self, angles_rad: [f64; 3]) -> UnitQuaternion<f64> {
        channel_rotation(self.0.into_iter().zip(angles_rad))
    }

    /// Angles (radians) such that `to_quaternion(angles)` equals `q`. The middle angle lies
    /// in `[-pi/2, pi/2]`; at gimbal lock the last angle is set to zero.
    #[inline]
    pub fn from_quaternion(self, q: &UnitQuaternion<f64>) -> [f64; 3] {
        self.from_matrix(q.to_rotation_matrix().matrix())
    }

    /// Angles (radians) of `q` in this order closest to `near` (per channel, modulo 2 pi): of
    /// the two decompositions of a rotation (`(a, b, c)` and `(a + pi, pi - b, c + pi)`), the
    /// one nearer to `near`, each angle shifted by whole turns to be within pi of `near`'s.
    /// For rewriting a joint's channels without jumps against the frames around it.
    #[inline]
    pub fn from_quaternion_near(self, q: &UnitQuaternion<f64>, near: [f64; 3]) -> [f64; 3] {
        let [a, b, c] = self.from_quaternion(q);
        let pi = std::f64::consts::PI;
        let (d1, w1) = fit_near([a, b, c], near);
        let (d2, w2) = fit_near([a + pi, pi - b, c + pi], near);
        if d2 < d1 { w2 } else { w1 }
    }

    /// As [`EulerOrder::from_quaternion`], from a rotation matrix.
    #[inline]
    pub fn from_matrix(self, m: &Matrix3<f64>) -> [f64; 3] {
        let [a, b, c] = self.0;
        let (i, j, k) = (a.index(), b.index(), c.index());
        // +1 for the cyclic orders XYZ, YZX, ZXY; -1 for the others.
        let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
        let sin_b = (s * m[(i, k)]).clamp(-1.0, 1.0);
        if sin_b.abs() < 1.0 - 1e-12 {
            let beta = sin_b.asin();
            let alpha = (-s * m[(j, k)]).atan2(m[(k, k)]);
            let gamma = (-s * m[(i, j)]).atan2(m[(i, i)]);
            [alpha, beta, gamma]
        } else {
            // Gimbal lock: only alpha + gamma (or alpha - gamma) is defined; put it all in alpha.
            let alpha = (s * m[(k, j)]).atan2(m[(j, j)]);
            [alpha, std::f64::consts::FRAC_PI_2.copysign(sin_b), 0.0]
        }
    }

    /// The three channels of this order.
    pub fn channels(self) -> [Channel; 3] {
        self.0.map(Channel::Rotation)
    }
}

impl std::str::FromStr for EulerOrder {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        EulerOrder::parse(s).ok_or_else(|| {
            format!("`{s}` is not a rotation order (three different axes, e.g. ZXY)")
        })
    }
}

/// `s` with each angle shifted by whole turns to within pi of `near`'s ([`wrap_near`]), and
/// its summed distance from `near` (inlined: an out-of-line call of this showed as 7 % of
/// the IK-bound crowd step).
#[inline(always)]
fn fit_near(s: [f64; 3], near: [f64; 3]) -> (f64, [f64; 3]) {
    let w = [
        wrap_near(s[0], near[0]),
        wrap_near(s[1], near[1]),
        wrap_near(s[2], near[2]),
    ];
    let d: f64 = w.iter().zip(&near).map(|(x, y)| (x - y).abs()).sum();
    (d, w)
}

/// `v` shifted by whole turns to within pi of `r`: `r + (v - r + pi).rem_euclid(2 pi) - pi`.
/// `rem_euclid` is a software `fmod`; within a turn either side of `[0, 2 pi)` (nearly always)
/// one addition or subtraction of 2 pi gives the same bits: the remainder `t - 2 pi` is exact
/// there (Sterbenz), and `rem_euclid` adds 2 pi to a negative one.
#[inline(always)]
fn wrap_near(v: f64, r: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let t = v - r + PI;
    let t = if (0.0..TAU).contains(&t) {
        t
    } else if (TAU..2.0 * TAU).contains(&t) {
        t - TAU
    } else if (-TAU..0.0).contains(&t) {
        t + TAU
    } else {
        t.rem_euclid(TAU)
    };
    r + t - PI
}

impl fmt::Display for EulerOrder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for a in self.0 {
            write!(f, "{}", a.letter())?;
        }
        Ok(())
    }
}

/// The rotation of a sequence of rotation channels applied in the listed order,
/// `R = R_a1(v1) R_a2(v2) ...` (radians): the one Euler-to-rotation function of primo (forward
/// kinematics, [`EulerOrder::to_quaternion`] and the runtime's poses all use it).
#[inline]
pub fn channel_rotation(
    axes_and_angles_rad: impl IntoIterator<Item = (Axis, f64)>,
) -> UnitQuaternion<f64> {
    let mut q = UnitQuaternion::identity();
    for (axis, angle) in axes_and_angles_rad {
        q *= UnitQuaternion::from_axis_angle(&axis.unit(), angle);
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALL: [[Axis; 3]; 6] = [
        [Axis::X, Axis::Y, Axis::Z],
        [Axis::X, Axis::Z, Axis::Y],
        [Axis::Y, Axis::X, Axis::Z],
        [Axis::Y, Axis::Z, Axis::X],
        [Axis::Z, Axis::X, Axis::Y],
        [Axis::Z, Axis::Y, Axis::X],
    ];

    /// The wrap of the nearest solution is `rem_euclid`'s, to the bit, near and far from the
    /// reference (its fast paths for an angle within a turn or two of it, and the slow one).
    #[test]
    fn the_wrap_matches_the_remainder_to_the_bit() {
        let pi = std::f64::consts::PI;
        let slow = |v: f64, r: f64| r + (v - r + pi).rem_euclid(std::f64::consts::TAU) - pi;
        for k in 0..4000 {
            let t = k as f64 * 0.731 - 1400.0;
            let (v, r) = ((1.3 * t).sin() * 3.1 + (k % 5) as f64 * 0.01, t * 0.05);
            for (v, r) in [
                (v, r),
                (v + 40.0, r),
                (r - 7.0, r),
                (v, -r),
                (pi, -pi),
                (-pi, pi),
            ] {
                assert_eq!(
                    wrap_near(v, r).to_bits(),
                    slow(v, r).to_bits(),
                    "{v} near {r}"
                );
            }
        }
    }

    /// The nearest solution is a decomposition of the same rotation, each angle within pi of
    /// the reference.
    #[test]
    fn the_nearest_solution_is_the_rotation_within_half_a_turn() {
        for order in ALL.map(EulerOrder) {
            for k in 0..400 {
                let t = k as f64 * 0.731 - 140.0;
                let angles = [t.sin() * 3.0, (0.7 * t).cos() * 1.4, (1.3 * t).sin() * 3.1];
                let near = [t * 0.05, -t * 0.11, (k % 7) as f64 * 4.0 - 12.0];
                let q = order.to_quaternion(angles);
                let got = order.from_quaternion_near(&q, near);
                assert!(q.angle_to(&order.to_quaternion(got)) < 1e-9, "{order} {k}");
                for (g, n) in got.iter().zip(&near) {
                    assert!((g - n).abs() <= std::f64::consts::PI + 1e-9, "{order} {k}");
                }
            }
        }
    }

    #[test]
    fn euler_round_trip_every_order() {
        let samples = [
            [0.3, -0.4, 1.2],
            [-2.9, 1.4, 0.1],
            [0.0, 0.0, 0.0],
            [3.0, -1.5, -3.0],
            [0.5, std::f64::consts::FRAC_PI_2, 0.7],
            [0.5, -std::f64::consts::FRAC_PI_2, -0.2],
        ];
        for axes in ALL {
            let order = EulerOrder(axes);
            for s in samples {
                let q = order.to_quaternion(s);
                let back = order.from_quaternion(&q);
                let q2 = order.to_quaternion(back);
                assert!(q.angle_to(&q2) < 1e-9, "{order} {s:?} -> {back:?}");
                assert!(back[1].abs() <= std::f64::consts::FRAC_PI_2 + 1e-12);
            }
        }
    }

    #[test]
    fn the_nearest_decomposition_is_the_same_rotation_without_jumps() {
        for axes in ALL {
            let order = EulerOrder(axes);
            for near in [[0.1, 2.9, -0.3], [3.5, -0.2, 6.0], [-7.0, 1.0, 0.5]] {
                let q = order.to_quaternion([near[0] + 0.01, near[1] - 0.02, near[2] + 0.015]);
                let got = order.from_quaternion_near(&q, near);
                assert!(order.to_quaternion(got).angle_to(&q) < 1e-9, "{order}");
                for (g, n) in got.iter().zip(&near) {
                    assert!((g - n).abs() < 0.1, "{order} {near:?} -> {got:?}");
                }
            }
        }
    }

    #[test]
    fn channel_names() {
        assert_eq!(
            Channel::from_name(b"Zrotation"),
            Some(Channel::Rotation(Axis::Z))
        );
        assert_eq!(
            Channel::from_name(b"xPOSITION"),
            Some(Channel::Position(Axis::X))
        );
        assert_eq!(Channel::from_name(b"Wrotation"), None);
        assert_eq!(Channel::from_name(b"Zrot"), None);
    }
}
