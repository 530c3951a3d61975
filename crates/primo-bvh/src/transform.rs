//! Whole-clip transforms: up-axis change, scaling, re-expression in another Euler order.
//! Each keeps forward kinematics unchanged (up to the stated change of frame or scale).

use crate::channel::{Channel, EulerOrder};
use crate::error::BvhError;
use crate::kinematics::{parent_from_joint, write_joint_channels};
use crate::skeleton::{Bvh, UpAxis};
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

impl Bvh {
    /// Scale every offset and position channel by `factor` (finite, > 0).
    pub fn scale(&mut self, factor: f64) -> Result<(), BvhError> {
        if !(factor.is_finite() && factor > 0.0) {
            return Err(BvhError::InvalidParameter {
                name: "scale",
                message: format!("must be a finite number > 0, got {factor}"),
            });
        }
        for j in &mut self.skeleton.joints {
            j.offset *= factor;
            for e in &mut j.end_sites {
                *e *= factor;
            }
        }
        let cols: Vec<usize> = self
            .skeleton
            .joints
            .iter()
            .flat_map(|j| {
                j.channels
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| !c.is_rotation())
                    .map(move |(k, _)| j.first_channel + k)
            })
            .collect();
        for f in 0..self.frames() {
            let row = self.motion.row_mut(f);
            for &c in &cols {
                row[c] *= factor;
            }
        }
        Ok(())
    }

    /// Re-express the clip with `to` as the up axis. `Z -> Y` maps `(x, y, z)` to
    /// `(x, z, -y)`: every joint frame is conjugated by that rotation, so world positions are
    /// rotated and nothing else changes. Channel orders are kept.
    pub fn convert_up_axis(&mut self, from: UpAxis, to: UpAxis) {
        if from == to {
            return;
        }
        let c = match (from, to) {
            (UpAxis::Z, UpAxis::Y) => {
                Rotation3::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2)
            }
            _ => Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
        };
        self.change_basis(UnitQuaternion::from_rotation_matrix(&c));
    }

    /// Apply a constant change of basis `c` to every joint frame: offsets `c * o`, positions
    /// `c * p`, rotations `c * R * c^-1`, re-expressed in each joint's own channel order.
    pub fn change_basis(&mut self, c: UnitQuaternion<f64>) {
        let ci = c.inverse();
        let joints = self.skeleton.joints.clone();
        for j in &mut self.skeleton.joints {
            j.offset = c * j.offset;
            for e in &mut j.end_sites {
                *e = c * *e;
            }
        }
        for f in 0..self.frames() {
            let row = self.motion.row_mut(f);
            for j in &joints {
                let local = parent_from_joint(j, row);
                let q = c * local.rotation * ci;
                let t = c * local.translation.vector;
                write_joint_channels(j, row, &q, &t);
            }
        }
    }

    /// Re-express every joint that has rotation channels in the Euler order `order` (three
    /// rotation channels after the joint's position channels). Forward kinematics is unchanged.
    pub fn set_rotation_order(&mut self, order: EulerOrder) {
        let orders = vec![Some(order); self.skeleton.joints.len()];
        self.set_joint_rotation_orders(&orders);
    }

    /// Re-express joint `j` in the Euler order `orders[j]` where it is `Some` (three rotation
    /// channels after the joint's position channels), leaving the other joints' channels and
    /// values as they are (also those past the end of `orders`). Forward kinematics is unchanged. Angles are written in principal ranges (the
    /// middle one in `[-90, 90]` degrees); [`Bvh::rotation_curves`] unwraps them.
    pub fn set_joint_rotation_orders(&mut self, orders: &[Option<EulerOrder>]) {
        let old = self.skeleton.clone();
        let mut new_sk = old.clone();
        for (j, order) in new_sk.joints.iter_mut().zip(orders) {
            let Some(order) = order else { continue };
            if j.channels.iter().any(|c| c.is_rotation()) {
                let mut ch: Vec<Channel> = j
                    .channels
                    .iter()
                    .copied()
                    .filter(|c| !c.is_rotation())
                    .collect();
                ch.extend(order.channels());
                j.channels = ch;
            }
        }
        new_sk.renumber_channels();
        let n = new_sk.channel_count();
        let frames = self.frames();
        let mut values = vec![0.0; frames * n];
        for f in 0..frames {
            let row = self.motion.row(f);
            let out = &mut values[f * n..(f + 1) * n];
            for (i, (oj, nj)) in old.joints.iter().zip(&new_sk.joints).enumerate() {
                if orders.get(i).is_none_or(Option::is_none) {
                    // Untouched: the same values, bit for bit.
                    let (a, b) = (oj.first_channel, nj.first_channel);
                    out[b..b + oj.channels.len()].copy_from_slice(&row[a..a + oj.channels.len()]);
                    continue;
                }
                let local = parent_from_joint(oj, row);
                write_joint_channels(nj, out, &local.rotation, &local.translation.vector);
            }
        }
        self.skeleton = new_sk;
        self.motion.channels = n;
        self.motion.values = values;
    }
}

/// How close each joint's rotations come to gimbal lock in every Euler order: per joint with
/// exactly three rotation channels, the largest `|middle angle|` (radians) over the clip's
/// frames in each order of [`EulerOrder::ALL`]; `None` for the others. A Tait-Bryan order is
/// singular where its middle angle reaches +-90 degrees: there the first and last axes align,
/// and angles near it swing widely (by about `1 / cos(middle)` times the rotation) while the
/// rotation barely moves.
pub fn gimbal_margins(bvh: &Bvh) -> Vec<Option<[f64; 6]>> {
    let mut out: Vec<Option<[f64; 6]>> = bvh
        .skeleton
        .joints
        .iter()
        .map(|j| (j.channels.iter().filter(|c| c.is_rotation()).count() == 3).then_some([0.0; 6]))
        .collect();
    for f in 0..bvh.frames() {
        let row = bvh.motion.row(f);
        for (j, m) in bvh.skeleton.joints.iter().zip(out.iter_mut()) {
            let Some(m) = m else { continue };
            let r = parent_from_joint(j, row).rotation.to_rotation_matrix();
            for (k, order) in EulerOrder::ALL.iter().enumerate() {
                m[k] = m[k].max(order.middle_angle(r.matrix()).abs());
            }
        }
    }
    out
}

/// Per joint, the Euler order a clip is best learned in: `None` (keep the joint's own) unless
/// its own order comes within `threshold_rad` of gimbal lock somewhere in the clip
/// (`margins[j]`'s largest middle angle above `pi/2 - threshold_rad`) and another order stays
/// at least `threshold_rad / 2` farther away; then the order of [`EulerOrder::ALL`] whose
/// largest middle angle is smallest (the first of equals).
pub fn gimbal_free_orders(
    bvh: &Bvh,
    margins: &[Option<[f64; 6]>],
    threshold_rad: f64,
) -> Vec<Option<EulerOrder>> {
    bvh.skeleton
        .joints
        .iter()
        .zip(margins)
        .map(|(j, m)| {
            let m = m.as_ref()?;
            let own = j.euler_order()?;
            let own_k = EulerOrder::ALL.iter().position(|o| *o == own)?;
            let limit = std::f64::consts::FRAC_PI_2 - threshold_rad;
            if m[own_k] <= limit {
                return None;
            }
            let (best, best_m) =
                m.iter().enumerate().fold(
                    (own_k, m[own_k]),
                    |acc, (k, &v)| if v < acc.1 { (k, v) } else { acc },
                );
            (best != own_k && best_m <= m[own_k] - threshold_rad / 2.0)
                .then_some(EulerOrder::ALL[best])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::channel::Axis;

    /// Two joints in ZXY: `Spine` with X at 80-88 degrees (near gimbal lock), `Arm` with
    /// X at most 20 degrees.
    fn clip() -> Bvh {
        let mut text = String::from(
            "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Spine\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 10 0\n  }\n }\n JOINT Arm\n {\n  OFFSET 10 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 10 0 0\n  }\n }\n}\nMOTION\nFrames: 20\nFrame Time: 0.033333\n",
        );
        for f in 0..20 {
            let a = f as f64 * 0.3;
            text += &format!(
                "0 90 0 0 0 0 {} {} {} {} {} {}\n",
                90.0 + 30.0 * a.sin(),
                84.0 + 4.0 * a.cos(),
                -90.0 - 30.0 * a.sin(),
                10.0 * a.sin(),
                20.0 * a.cos(),
                5.0
            );
        }
        crate::parse(text.as_bytes()).unwrap()
    }

    #[test]
    fn a_joint_near_gimbal_lock_gets_the_order_farthest_from_it_and_fk_holds() {
        let bvh = clip();
        let margins = gimbal_margins(&bvh);
        let zxy = EulerOrder::ALL
            .iter()
            .position(|o| *o == EulerOrder([Axis::Z, Axis::X, Axis::Y]))
            .unwrap();
        let spine = margins[1].unwrap();
        assert!((spine[zxy].to_degrees() - 88.0).abs() < 0.1, "{spine:?}");
        let orders = gimbal_free_orders(&bvh, &margins, std::f64::consts::FRAC_PI_6);
        // The root and the arm keep their own order; the spine moves to one whose middle
        // angle stays small.
        assert_eq!(orders[0], None);
        assert_eq!(orders[2], None);
        let new = orders[1].expect("the spine is re-expressed");
        let k = EulerOrder::ALL.iter().position(|o| *o == new).unwrap();
        assert!(spine[k].to_degrees() < 30.0, "{new}: {spine:?}");
        let mut re = bvh.clone();
        re.set_joint_rotation_orders(&orders);
        assert_eq!(re.skeleton.joints[1].euler_order(), Some(new));
        assert_eq!(
            re.skeleton.joints[2].channels,
            bvh.skeleton.joints[2].channels
        );
        for f in 0..bvh.frames() {
            let (a, b) = (
                bvh.world_from_joint(f).unwrap(),
                re.world_from_joint(f).unwrap(),
            );
            for (a, b) in a.iter().zip(&b) {
                assert!(a.rotation.angle_to(&b.rotation) < 1e-9, "frame {f}");
            }
        }
        // The arm's channels are untouched, bit for bit.
        let arm = bvh.skeleton.joints[2].first_channel;
        let arm_re = re.skeleton.joints[2].first_channel;
        for f in 0..bvh.frames() {
            assert_eq!(
                bvh.motion.row(f)[arm..arm + 3],
                re.motion.row(f)[arm_re..arm_re + 3]
            );
        }
    }

    #[test]
    fn no_joint_is_re_expressed_when_every_one_is_far_from_gimbal_lock() {
        let mut bvh = clip();
        for f in 0..bvh.frames() {
            let s = bvh.skeleton.joints[1].first_channel;
            bvh.motion.row_mut(f)[s + 1] = 10.0;
        }
        let orders = gimbal_free_orders(&bvh, &gimbal_margins(&bvh), std::f64::consts::FRAC_PI_6);
        assert!(orders.iter().all(Option::is_none), "{orders:?}");
    }
}
