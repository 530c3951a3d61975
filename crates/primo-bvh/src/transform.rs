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
        let old = self.skeleton.clone();
        let mut new_sk = old.clone();
        for j in &mut new_sk.joints {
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
            for (oj, nj) in old.joints.iter().zip(&new_sk.joints) {
                let local = parent_from_joint(oj, row);
                write_joint_channels(nj, out, &local.rotation, &local.translation.vector);
            }
        }
        self.skeleton = new_sk;
        self.motion.channels = n;
        self.motion.values = values;
    }
}
