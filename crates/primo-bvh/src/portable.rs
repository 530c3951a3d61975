//! BVH that every reader places alike.
//!
//! Readers disagree about position channels: three.js's `BVHLoader` adds a joint's position
//! channels to its OFFSET, Blender replaces the OFFSET with them, and Blender builds its rest
//! bones from the OFFSETs (a zero-length bone breaks it). A file is read the same way by all
//! of them when only the root has position channels and the root's OFFSET is `0 0 0`: then
//! "offset + channels" and "channels instead of the offset" are the same numbers.
//!
//! [`PortableLayout`] re-expresses a skeleton that way, with forward kinematics unchanged for
//! the pelvis and everything below it (a static root above the pelvis is a placeholder that
//! now carries the translation):
//! * position channels that never change fold into the joint's OFFSET;
//! * the translation of the moving joint (the pelvis, [`Bvh::pelvis_joint`]) moves up to the
//!   root's position channels, when the pelvis hangs below a static root (as in the Bandai
//!   Namco rigs); the pelvis keeps a rest OFFSET along the up axis (its mean height), so that
//!   Blender's bone from the root to the pelvis has a length;
//! * the root gets `Xposition Yposition Zposition` and its rotation channels, OFFSET `0 0 0`;
//! * position channels of other joints that do move are kept (no common rig has them).
//!
//! The root's position is solved per frame so that the pelvis lands where the source put
//! it: with the chain from the root to the pelvis written as rotations and the new offsets,
//! `T_root = p_pelvis - t(R_root * chain * T(offset_pelvis))`.

use crate::channel::{Axis, Channel, EulerOrder};
use crate::error::BvhError;
use crate::kinematics::parent_from_joint;
use crate::skeleton::{Bvh, Joint, Skeleton};
use nalgebra::{Isometry3, Translation3, Vector3};

/// A map from a skeleton's motion rows to the rows of its portable form (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct PortableLayout {
    source: Skeleton,
    skeleton: Skeleton,
    /// Joints from the root down to the moving joint, root first.
    chain: Vec<usize>,
    /// Per joint: the translation it has in the portable skeleton.
    offsets: Vec<Vector3<f64>>,
    /// Per joint: the source row index of each output channel.
    sources: Vec<Vec<usize>>,
    /// Joints written in another Euler order than the source's ([`PortableLayout::with_output_orders`]).
    reorders: Vec<Reorder>,
}

/// A joint whose rotation channels are written in another Euler order than the source row's.
#[derive(Debug, Clone, PartialEq)]
struct Reorder {
    /// Source row indices of the joint's rotation channels, in the source's order.
    from: [usize; 3],
    /// The source's order.
    from_order: EulerOrder,
    /// Output row index of the joint's first rotation channel (the three are contiguous).
    to: usize,
    /// The output's order.
    to_order: EulerOrder,
    /// Angles (radians) the output stays within half a turn of: the static row's rotation in
    /// the output order.
    near_rad: [f64; 3],
}

impl PortableLayout {
    /// The layout for `source`, whose joint `moving` carries the body's translation. Joints
    /// listed in `moving_positions` keep their position channels; the others' position
    /// channels are taken as static, with the values in `static_row` (a motion row of
    /// `source`). `moving_offset` is the OFFSET the moving joint gets when it is not the root.
    pub fn new(
        source: &Skeleton,
        moving: usize,
        moving_offset: Vector3<f64>,
        moving_positions: &[bool],
        static_row: &[f64],
    ) -> Result<PortableLayout, BvhError> {
        let n = source.joints.len();
        if moving >= n || moving_positions.len() != n || static_row.len() != source.channel_count()
        {
            return Err(BvhError::InvalidParameter {
                name: "portable layout",
                message: format!(
                    "joint {moving} of {n}, {} flags, a row of {} for {} channels",
                    moving_positions.len(),
                    static_row.len(),
                    source.channel_count()
                ),
            });
        }
        let mut chain = vec![moving];
        while let Some(p) = source.joints[chain[chain.len() - 1]].parent {
            chain.push(p);
        }
        chain.reverse();
        let root = chain[0];
        let mut skeleton = source.clone();
        let mut offsets = Vec::with_capacity(n);
        let mut sources = Vec::with_capacity(n);
        for (i, j) in source.joints.iter().enumerate() {
            let static_t = parent_from_joint(j, static_row).translation.vector;
            let out = &mut skeleton.joints[i];
            let mut channels = Vec::new();
            let mut from = Vec::new();
            if i == root {
                for a in [Axis::X, Axis::Y, Axis::Z] {
                    channels.push(Channel::Position(a));
                    from.push(usize::MAX);
                }
            }
            for (k, c) in j.channels.iter().enumerate() {
                let keep = c.is_rotation() || (moving_positions[i] && i != moving && i != root);
                if keep {
                    channels.push(*c);
                    from.push(j.first_channel + k);
                }
            }
            let offset = if i == root {
                Vector3::zeros()
            } else if i == moving {
                moving_offset
            } else {
                static_t
            };
            out.offset = offset;
            out.channels = channels;
            offsets.push(offset);
            sources.push(from);
        }
        skeleton.renumber_channels();
        Ok(PortableLayout {
            source: source.clone(),
            skeleton,
            chain,
            offsets,
            sources,
            reorders: Vec::new(),
        })
    }

    /// This layout with joint `j`'s rotation channels written in the Euler order `orders[j]`
    /// where it is `Some` (the rotation re-expressed per row, forward kinematics unchanged):
    /// how a model learned in a gimbal-free order writes each joint in its source's order.
    /// Output angles stay within half a turn of `static_row`'s rotation in that order (a
    /// source row; degrees), so a joint that moves less than that never jumps by a turn.
    /// Errors when `orders` is not one entry per joint or a joint given an order does not
    /// have exactly three rotation channels.
    pub fn with_output_orders(
        mut self,
        orders: &[Option<EulerOrder>],
        static_row: &[f64],
    ) -> Result<PortableLayout, BvhError> {
        let n = self.source.joints.len();
        if orders.len() != n || static_row.len() != self.source.channel_count() {
            return Err(BvhError::InvalidParameter {
                name: "output orders",
                message: format!(
                    "{} orders for {n} joints, a row of {} for {} channels",
                    orders.len(),
                    static_row.len(),
                    self.source.channel_count()
                ),
            });
        }
        for (j, order) in orders.iter().enumerate() {
            let Some(to_order) = *order else { continue };
            let sj = &self.source.joints[j];
            let rot: Vec<usize> = (0..sj.channels.len())
                .filter(|&k| sj.channels[k].is_rotation())
                .collect();
            let Some(from_order) = sj.euler_order().filter(|_| rot.len() == 3) else {
                return Err(BvhError::InvalidParameter {
                    name: "output orders",
                    message: format!(
                        "joint `{}` has no three rotation channels to write in {to_order}",
                        sj.name
                    ),
                });
            };
            let out_j = &mut self.skeleton.joints[j];
            let first_rot = out_j
                .channels
                .iter()
                .position(|c| c.is_rotation())
                .unwrap_or(out_j.channels.len());
            for (k, c) in to_order.channels().into_iter().enumerate() {
                out_j.channels[first_rot + k] = c;
            }
            let q = crate::channel_rotation(
                from_order.0.into_iter().zip(
                    rot.iter()
                        .map(|&k| static_row[sj.first_channel + k].to_radians()),
                ),
            );
            self.reorders.push(Reorder {
                from: [0, 1, 2].map(|k| sj.first_channel + rot[k]),
                from_order,
                to: first_rot,
                to_order,
                near_rad: to_order.from_quaternion(&q),
            });
        }
        self.skeleton.renumber_channels();
        for r in &mut self.reorders {
            let j = self.sources.iter().position(|f| f.contains(&r.from[0]));
            if let Some(j) = j {
                r.to += self.skeleton.joints[j].first_channel;
            }
        }
        Ok(self)
    }

    /// The layout of a clip: the pelvis moves, position channels that vary over the clip
    /// (other than the pelvis's) are kept, and the pelvis's rest OFFSET is its mean
    /// translation along `up` (its other components zero).
    pub fn of_clip(bvh: &Bvh, up: crate::UpAxis) -> Result<PortableLayout, BvhError> {
        let sk = &bvh.skeleton;
        let moving = bvh.pelvis_joint();
        let frames = bvh.frames();
        let first = bvh.motion.row(0);
        let varies =
            |col: usize| (1..frames).any(|f| (bvh.motion.row(f)[col] - first[col]).abs() > 1e-9);
        let moving_positions: Vec<bool> = sk
            .joints
            .iter()
            .map(|j| {
                j.channels
                    .iter()
                    .enumerate()
                    .any(|(k, c)| !c.is_rotation() && varies(j.first_channel + k))
            })
            .collect();
        let axis = match up {
            crate::UpAxis::Y => 1,
            crate::UpAxis::Z => 2,
        };
        let mut mean = 0.0;
        for f in 0..frames {
            mean += parent_from_joint(&sk.joints[moving], bvh.motion.row(f))
                .translation
                .vector[axis];
        }
        let mut offset = Vector3::zeros();
        offset[axis] = if frames > 0 {
            mean / frames as f64
        } else {
            0.0
        };
        PortableLayout::new(sk, moving, offset, &moving_positions, first)
    }

    /// The portable skeleton.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// Write the portable row for the source row `src` into `out` (`out.len()` is the
    /// portable skeleton's channel count). Allocation-free.
    pub fn write_row(&self, src: &[f64], out: &mut [f64]) {
        self.write_row_with(|i| src[i], out);
    }

    /// [`PortableLayout::write_row`] with the source row's values given by `src(index)`.
    pub fn write_row_with(&self, src: impl Fn(usize) -> f64, out: &mut [f64]) {
        let joints = &self.source.joints;
        // Where the source puts the moving joint, and the chain's translation under the new
        // offsets (the root's translation left out).
        let mut world = Isometry3::identity();
        let mut placed = Isometry3::identity();
        for (k, &j) in self.chain.iter().enumerate() {
            let local = crate::kinematics::parent_from_joint_with(&joints[j], &src);
            world *= local;
            let t = if k == 0 {
                Vector3::zeros()
            } else {
                self.offsets[j]
            };
            placed *= Isometry3::from_parts(Translation3::from(t), local.rotation);
        }
        let root_t = world.translation.vector - placed.translation.vector;
        for (out_j, from) in self.skeleton.joints.iter().zip(&self.sources) {
            let base = out_j.first_channel;
            for (k, &s) in from.iter().enumerate() {
                out[base + k] = if s == usize::MAX { root_t[k] } else { src(s) };
            }
        }
        for r in &self.reorders {
            let q = crate::channel_rotation(
                r.from_order
                    .0
                    .into_iter()
                    .zip(r.from.map(|i| src(i).to_radians())),
            );
            let a = r.to_order.from_quaternion_near(&q, r.near_rad);
            for (k, v) in a.iter().enumerate() {
                out[r.to + k] = v.to_degrees();
            }
        }
    }
}

impl Bvh {
    /// The clip in its portable form (module [`crate::portable`]): position channels on the
    /// root only, root OFFSET `0 0 0`, forward kinematics unchanged.
    pub fn to_portable(&self) -> Result<Bvh, BvhError> {
        if self.frames() == 0 || self.skeleton.joints.is_empty() {
            return Ok(self.clone());
        }
        let layout = PortableLayout::of_clip(self, self.detect_up_axis())?;
        let channels = layout.skeleton().channel_count();
        let mut values = vec![0.0; self.frames() * channels];
        for (f, out) in values.chunks_exact_mut(channels).enumerate() {
            layout.write_row(self.motion.row(f), out);
        }
        let mut bvh = self.clone();
        bvh.skeleton = layout.skeleton().clone();
        bvh.motion.channels = channels;
        bvh.motion.values = values;
        Ok(bvh)
    }
}

/// Whether a skeleton is portable: position channels on the root only (in the order X Y Z,
/// first), root OFFSET `0 0 0`, and no zero-length bone from a root to a child.
pub fn is_portable(skeleton: &Skeleton) -> bool {
    skeleton.joints.iter().all(|j: &Joint| match j.parent {
        None => {
            j.offset == Vector3::zeros()
                && j.channels.len() >= 3
                && j.channels[..3]
                    == [
                        Channel::Position(Axis::X),
                        Channel::Position(Axis::Y),
                        Channel::Position(Axis::Z),
                    ]
                && j.channels[3..].iter().all(|c| c.is_rotation())
        }
        Some(_) => j.channels.iter().all(|c| c.is_rotation()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A static ROOT with a moving pelvis below it, 6 channels on every joint (the Bandai
    /// layout), in a Y-up clip standing 4 m from the origin.
    const BANDAI_LIKE: &str = "HIERARCHY\nROOT Root\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Hips\n {\n  OFFSET 4.6 91.5 -427.2\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  JOINT LeftLeg\n  {\n   OFFSET 10 -5 0\n   CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n   End Site\n   {\n    OFFSET 0 -85 0\n   }\n  }\n  JOINT RightLeg\n  {\n   OFFSET -10 -5 0\n   CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n   End Site\n   {\n    OFFSET 0 -85 0\n   }\n  }\n }\n}\nMOTION\nFrames: 3\nFrame Time: 0.033333\n0 0 0 0 0 0 4.6 91.5 -427.2 5 10 20 10 -5 0 30 0 0 -10 -5 0 -30 0 0\n0 0 0 0 0 0 6.6 93.5 -417.2 -5 12 -170 10 -5 0 20 5 0 -10 -5 0 -20 0 0\n0 0 0 0 0 0 8.6 90.5 -407.2 15 -10 175 10 -5 0 10 5 2 -10 -5 0 -10 1 0\n";

    fn positions(bvh: &Bvh, f: usize) -> Vec<Vector3<f64>> {
        let w = bvh.world_from_joint(f).expect("frame");
        let mut out: Vec<Vector3<f64>> = w.iter().map(|w| w.translation.vector).collect();
        for (i, j) in bvh.skeleton.joints.iter().enumerate() {
            for e in &j.end_sites {
                out.push((w[i] * nalgebra::Point3::from(*e)).coords);
            }
        }
        out
    }

    #[test]
    fn a_moving_pelvis_under_a_static_root_moves_up_to_the_root() {
        let bvh = crate::parse(BANDAI_LIKE.as_bytes()).expect("parses");
        let p = bvh.to_portable().expect("portable");
        assert!(is_portable(&p.skeleton), "{:?}", p.skeleton);
        assert!(!is_portable(&bvh.skeleton));
        // The pelvis keeps a rest bone along +Y (its mean height), the legs their offsets.
        assert!((p.skeleton.joints[1].offset - Vector3::new(0.0, 91.833333333, 0.0)).norm() < 1e-6);
        assert_eq!(p.skeleton.joints[2].offset, Vector3::new(10.0, -5.0, 0.0));
        // Every joint from the pelvis down lands where it did (the static root above it is
        // a placeholder that now carries the translation).
        for f in 0..3 {
            let (a, b) = (positions(&bvh, f), positions(&p, f));
            for (x, y) in a.iter().zip(&b).skip(1) {
                assert!((x - y).norm() < 1e-9, "frame {f}: {x:?} vs {y:?}");
            }
        }
        // A round trip through text reads back the same.
        let text = crate::write_string(&p, crate::WriteOptions::default()).expect("writes");
        let back = crate::parse(text.as_bytes()).expect("reads back");
        for (x, y) in positions(&back, 2).iter().zip(&positions(&bvh, 2)).skip(1) {
            assert!((x - y).norm() < 1e-5);
        }
    }

    #[test]
    fn a_root_pelvis_keeps_its_channels_and_gets_a_zero_offset() {
        let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 1 2 3\n CHANNELS 6 Zposition Xposition Yposition Zrotation Xrotation Yrotation\n JOINT Leg\n {\n  OFFSET 0 -40 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -40 0\n  }\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n5 1 90 10 20 30 1 2 3\n7 2 91 11 21 31 4 5 6\n";
        let bvh = crate::parse(text.as_bytes()).expect("parses");
        let p = bvh.to_portable().expect("portable");
        assert!(is_portable(&p.skeleton));
        for f in 0..2 {
            for (x, y) in positions(&bvh, f).iter().zip(&positions(&p, f)) {
                assert!((x - y).norm() < 1e-9);
            }
        }
        // Z X Y position channels are rewritten as X Y Z.
        assert_eq!(&p.motion.row(0)[..3], &[1.0, 90.0, 5.0]);
    }

    #[test]
    fn output_orders_write_a_joint_in_another_order_with_fk_unchanged() {
        let bvh = crate::parse(BANDAI_LIKE.as_bytes()).expect("parses");
        let plain = PortableLayout::of_clip(&bvh, crate::UpAxis::Y).unwrap();
        let xyz = EulerOrder([Axis::X, Axis::Y, Axis::Z]);
        let mut orders = vec![None; bvh.skeleton.joints.len()];
        orders[2] = Some(xyz);
        let layout = plain
            .clone()
            .with_output_orders(&orders, bvh.motion.row(0))
            .unwrap();
        let lj = &layout.skeleton().joints[2];
        assert_eq!(lj.euler_order(), Some(xyz));
        assert_eq!(
            layout.skeleton().joints[1].channels,
            plain.skeleton().joints[1].channels
        );
        let n = layout.skeleton().channel_count();
        assert_eq!(n, plain.skeleton().channel_count());
        let mut a = Bvh {
            skeleton: plain.skeleton().clone(),
            ..bvh.clone()
        };
        let mut b = Bvh {
            skeleton: layout.skeleton().clone(),
            ..bvh.clone()
        };
        a.motion.values.clear();
        b.motion.values.clear();
        a.motion.channels = n;
        b.motion.channels = n;
        for f in 0..bvh.frames() {
            let mut row = vec![0.0; n];
            plain.write_row(bvh.motion.row(f), &mut row);
            a.motion.values.extend_from_slice(&row);
            layout.write_row(bvh.motion.row(f), &mut row);
            b.motion.values.extend_from_slice(&row);
        }
        for f in 0..bvh.frames() {
            for (pa, pb) in positions(&a, f).iter().zip(&positions(&b, f)) {
                assert!((pa - pb).norm() < 1e-9, "frame {f}: {pa} against {pb}");
            }
        }
    }

    #[test]
    fn output_orders_refuse_a_wrong_length_and_a_joint_without_rotations() {
        let bvh = crate::parse(BANDAI_LIKE.as_bytes()).expect("parses");
        let plain = PortableLayout::of_clip(&bvh, crate::UpAxis::Y).unwrap();
        let xyz = Some(EulerOrder([Axis::X, Axis::Y, Axis::Z]));
        let e = plain
            .clone()
            .with_output_orders(&[xyz], bvh.motion.row(0))
            .unwrap_err();
        assert!(e.to_string().contains("1 orders for 4 joints"), "{e}");
        let e = plain
            .clone()
            .with_output_orders(&[None; 4], &[0.0; 3])
            .unwrap_err();
        assert!(e.to_string().contains("a row of 3"), "{e}");
        let mut sk = bvh.skeleton.clone();
        sk.joints[2].channels.retain(|c| !c.is_rotation());
        sk.renumber_channels();
        let row = vec![0.0; sk.channel_count()];
        let layout = PortableLayout::new(&sk, 1, Vector3::zeros(), &[false; 4], &row).unwrap();
        let mut orders = [None; 4];
        orders[2] = xyz;
        let e = layout.with_output_orders(&orders, &row).unwrap_err();
        assert!(
            e.to_string()
                .contains("`LeftLeg` has no three rotation channels"),
            "{e}"
        );
    }
}
