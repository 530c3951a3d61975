//! Forward kinematics and joint-angle curves.
//!
//! A joint's local transform is `parent_from_joint = T(offset or position channels) * R`,
//! with `R` the product of its rotation channels in file order. Position channels, where a
//! joint has them, replace the matching OFFSET component (the convention of three.js and
//! Blender). World transforms compose down the hierarchy:
//! `world_from_joint = world_from_parent * parent_from_joint`.

use crate::channel::{Axis, Channel};
use crate::error::BvhError;
use crate::skeleton::{Bvh, Joint, UpAxis};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// The local transform of one joint from one motion row.
pub fn parent_from_joint(joint: &Joint, row: &[f64]) -> Isometry3<f64> {
    if row.len() < joint.first_channel + joint.channels.len() {
        return Isometry3::from_parts(Translation3::from(joint.offset), UnitQuaternion::identity());
    }
    parent_from_joint_with(joint, |i| row[i])
}

/// [`parent_from_joint`] with the row's values given by `value(index)` (for callers that
/// assemble a row's values on the fly instead of storing the row).
#[inline]
pub fn parent_from_joint_with(joint: &Joint, value: impl Fn(usize) -> f64) -> Isometry3<f64> {
    let mut t = joint.offset;
    let base = joint.first_channel;
    for (k, c) in joint.channels.iter().enumerate() {
        if let Channel::Position(a) = c {
            t[a.index()] = value(base + k);
        }
    }
    let q =
        crate::channel::channel_rotation(joint.channels.iter().enumerate().filter_map(|(k, c)| {
            match c {
                Channel::Rotation(a) => Some((*a, value(base + k).to_radians())),
                Channel::Position(_) => None,
            }
        }));
    Isometry3::from_parts(Translation3::from(t), q)
}

/// The inverse of [`parent_from_joint`]: write a joint's rotation `q` and translation `t` into
/// its channels in `row`. Rotations with three distinct channels are decomposed exactly
/// (returns `true`); joints with fewer rotation channels keep their rotation values (returns
/// `false`: such joints cannot express every rotation). Position channels take `t`'s
/// components.
pub fn write_joint_channels(
    joint: &Joint,
    row: &mut [f64],
    q: &UnitQuaternion<f64>,
    t: &Vector3<f64>,
) -> bool {
    let base = joint.first_channel;
    let exact = match joint.euler_order() {
        Some(order) => {
            let angles = order.from_quaternion(q);
            let mut k = 0;
            for (i, c) in joint.channels.iter().enumerate() {
                if c.is_rotation() {
                    row[base + i] = angles[k].to_degrees();
                    k += 1;
                }
            }
            true
        }
        None => !joint.channels.iter().any(|c| c.is_rotation()),
    };
    for (i, c) in joint.channels.iter().enumerate() {
        if let Channel::Position(a) = c {
            row[base + i] = t[a.index()];
        }
    }
    exact
}

impl Bvh {
    /// World transforms of every joint at `frame`, written into `out` (resized to the joint
    /// count). Allocation-free when `out` already has the right length.
    pub fn world_from_joint_into(
        &self,
        frame: usize,
        out: &mut Vec<Isometry3<f64>>,
    ) -> Result<(), BvhError> {
        if frame >= self.frames() {
            return Err(BvhError::InvalidParameter {
                name: "frame",
                message: format!(
                    "{frame} is out of range: the clip has {} frames",
                    self.frames()
                ),
            });
        }
        let row = self.motion.row(frame);
        out.resize(self.skeleton.joints.len(), Isometry3::identity());
        for (i, j) in self.skeleton.joints.iter().enumerate() {
            let local = parent_from_joint(j, row);
            out[i] = match j.parent {
                Some(p) => out[p] * local,
                None => local,
            };
        }
        Ok(())
    }

    /// World transforms of every joint at `frame`.
    pub fn world_from_joint(&self, frame: usize) -> Result<Vec<Isometry3<f64>>, BvhError> {
        let mut out = Vec::new();
        self.world_from_joint_into(frame, &mut out)?;
        Ok(out)
    }

    /// World positions of every joint and then every End Site (in joint order) in the rest
    /// pose (all channels zero, offsets only).
    pub fn rest_positions(&self) -> Vec<Vector3<f64>> {
        let mut world: Vec<Isometry3<f64>> = Vec::with_capacity(self.skeleton.joints.len());
        let mut ends = Vec::new();
        for j in &self.skeleton.joints {
            let local = Isometry3::translation(j.offset.x, j.offset.y, j.offset.z);
            let w = match j.parent {
                Some(p) => world[p] * local,
                None => local,
            };
            for e in &j.end_sites {
                ends.push(w * nalgebra::Point3::from(*e));
            }
            world.push(w);
        }
        world
            .iter()
            .map(|w| w.translation.vector)
            .chain(ends.iter().map(|p| p.coords))
            .collect()
    }

    /// The vertical axis, judged from the limbs of the rest skeleton, never from where the
    /// root is placed: at the first joint below the root that branches (the pelvis), the two
    /// child chains that run most nearly parallel are the legs, and the axis along which
    /// their hip-to-foot direction mostly runs is the up axis. Without such a pair (no
    /// branching joint, or no two parallel chains), the axis with the largest summed absolute
    /// bone offsets below the pelvis is taken: legs and spine run along it. The offsets of the
    /// pelvis and its ancestors are left out in both cases, because rigs such as the Bandai
    /// Namco one store the actor's start position there.
    pub fn detect_up_axis(&self) -> UpAxis {
        let axis = match self.leg_direction() {
            Some(down) if down.x.abs() < down.y.abs().max(down.z.abs()) => down,
            _ => self.summed_offsets_below_pelvis(),
        };
        if axis.z.abs() > axis.y.abs() {
            UpAxis::Z
        } else {
            UpAxis::Y
        }
    }

    /// The first joint, going down from the root through joints with one child, that has at
    /// least two child joints, and the children of every joint.
    fn branch_joint(&self) -> (Option<usize>, Vec<Vec<usize>>) {
        let joints = &self.skeleton.joints;
        let mut children = vec![Vec::new(); joints.len()];
        for (i, j) in joints.iter().enumerate() {
            if let Some(p) = j.parent
                && p < i
            {
                children[p].push(i);
            }
        }
        let mut at = if joints.is_empty() { None } else { Some(0) };
        while let Some(i) = at {
            match children[i].len() {
                0 => return (None, children),
                1 => at = Some(children[i][0]),
                _ => break,
            }
        }
        (at, children)
    }

    /// The mean hip-to-foot direction of the two most nearly parallel chains below the
    /// branching joint (rest pose, offsets only), when two such chains exist.
    fn leg_direction(&self) -> Option<Vector3<f64>> {
        let joints = &self.skeleton.joints;
        let (branch, children) = self.branch_joint();
        let branch = branch?;
        // Per child chain: the point farthest along the bones (the longest path to a leaf or
        // End Site), relative to the branching joint.
        let far: Vec<Vector3<f64>> = children[branch]
            .iter()
            .map(|&c| {
                let mut best = (0.0, joints[c].offset);
                let mut stack = vec![(c, joints[c].offset, joints[c].offset.norm())];
                while let Some((j, pos, len)) = stack.pop() {
                    if len > best.0 {
                        best = (len, pos);
                    }
                    for e in &joints[j].end_sites {
                        let l = len + e.norm();
                        if l > best.0 {
                            best = (l, pos + e);
                        }
                    }
                    for &k in &children[j] {
                        let o = joints[k].offset;
                        stack.push((k, pos + o, len + o.norm()));
                    }
                }
                best.1
            })
            .collect();
        let mut best: Option<(f64, Vector3<f64>)> = None;
        for a in 0..far.len() {
            for b in a + 1..far.len() {
                let (na, nb) = (far[a].norm(), far[b].norm());
                if na <= 0.0 || nb <= 0.0 || na.min(nb) < 0.7 * na.max(nb) {
                    continue;
                }
                let cos = far[a].dot(&far[b]) / (na * nb);
                if cos > 0.7 && best.is_none_or(|(c, _)| cos > c) {
                    best = Some((cos, (far[a] + far[b]) / 2.0));
                }
            }
        }
        best.map(|(_, down)| down)
    }

    /// Summed absolute offsets (End Sites included) of the joints below the branching joint.
    fn summed_offsets_below_pelvis(&self) -> Vector3<f64> {
        let joints = &self.skeleton.joints;
        let (branch, _) = self.branch_joint();
        let mut above = vec![false; joints.len()];
        let mut at = branch;
        while let Some(i) = at {
            above[i] = true;
            at = joints[i].parent;
        }
        let mut sum = Vector3::zeros();
        for (i, j) in joints.iter().enumerate() {
            if !above[i] {
                sum += j.offset.abs();
            }
            for e in &j.end_sites {
                sum += e.abs();
            }
        }
        sum
    }

    /// The joint that carries the body's translation: the first joint (file order) whose
    /// position channels vary over the clip. Some rigs keep a static ROOT and move a child.
    pub fn pelvis_joint(&self) -> usize {
        for (i, j) in self.skeleton.joints.iter().enumerate() {
            for (k, c) in j.channels.iter().enumerate() {
                if c.is_rotation() {
                    continue;
                }
                let col = j.first_channel + k;
                let first = self.motion.values.get(col).copied().unwrap_or(0.0);
                let varies =
                    (0..self.frames()).any(|f| (self.motion.row(f)[col] - first).abs() > 1e-9);
                if varies {
                    return i;
                }
            }
        }
        0
    }

    /// World positions of one joint over all frames.
    pub fn joint_track(&self, joint: usize) -> Vec<Vector3<f64>> {
        let mut out = Vec::with_capacity(self.frames());
        let mut world = Vec::new();
        for f in 0..self.frames() {
            if self.world_from_joint_into(f, &mut world).is_ok()
                && let Some(w) = world.get(joint)
            {
                out.push(w.translation.vector);
            }
        }
        out
    }

    /// Joint-angle curves of every rotation channel, in radians, unwrapped over time.
    pub fn rotation_curves(&self) -> JointCurves {
        let mut channels = Vec::new();
        for (ji, j) in self.skeleton.joints.iter().enumerate() {
            for (k, c) in j.channels.iter().enumerate() {
                if let Channel::Rotation(axis) = c {
                    channels.push(CurveChannel {
                        joint: ji,
                        axis: *axis,
                        column: j.first_channel + k,
                    });
                }
            }
        }
        let frames = self.frames();
        let n = channels.len();
        let mut values = vec![0.0; frames * n];
        for (c, ch) in channels.iter().enumerate() {
            let mut prev = 0.0;
            let mut shift = 0.0;
            for f in 0..frames {
                let raw = self.motion.row(f)[ch.column].to_radians();
                if f > 0 {
                    let d = raw + shift - prev;
                    shift -= (d / std::f64::consts::TAU).round() * std::f64::consts::TAU;
                }
                let v = raw + shift;
                values[f * n + c] = v;
                prev = v;
            }
        }
        JointCurves {
            channels,
            frame_time_secs: self.motion.frame_time_secs,
            frames,
            values,
        }
    }
}

/// One rotation channel of a [`JointCurves`] set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CurveChannel {
    /// Joint index in the skeleton.
    pub joint: usize,
    /// The rotation axis.
    pub axis: Axis,
    /// Column in the BVH motion row.
    pub column: usize,
}

/// Continuous joint-angle curves: `frames x channels`, radians, row-major, each channel
/// unwrapped so that consecutive samples differ by at most pi (a 359 -> -1 degree step is +2
/// degrees).
#[derive(Debug, Clone, PartialEq)]
pub struct JointCurves {
    /// What each column is.
    pub channels: Vec<CurveChannel>,
    /// Seconds between samples.
    pub frame_time_secs: f64,
    /// Number of samples.
    pub frames: usize,
    /// `frames * channels.len()` values in radians.
    pub values: Vec<f64>,
}

impl JointCurves {
    /// Value of channel `c` at `frame` (radians).
    pub fn get(&self, frame: usize, c: usize) -> f64 {
        self.values[frame * self.channels.len() + c]
    }

    /// One channel over time.
    pub fn column(&self, c: usize) -> Vec<f64> {
        (0..self.frames).map(|f| self.get(f, c)).collect()
    }

    /// Standard deviation of channel `c` over time (radians).
    pub fn std_dev(&self, c: usize) -> f64 {
        if self.frames == 0 {
            return 0.0;
        }
        let col = self.column(c);
        let m = col.iter().sum::<f64>() / self.frames as f64;
        (col.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / self.frames as f64).sqrt()
    }

    /// Only the channels whose index `keep` lists, in that order.
    pub fn select(&self, keep: &[usize]) -> JointCurves {
        let n = self.channels.len();
        let mut values = Vec::with_capacity(self.frames * keep.len());
        for f in 0..self.frames {
            for &c in keep {
                values.push(self.values[f * n + c]);
            }
        }
        JointCurves {
            channels: keep.iter().map(|&c| self.channels[c]).collect(),
            frame_time_secs: self.frame_time_secs,
            frames: self.frames,
            values,
        }
    }

    /// Drop channels that barely move (standard deviation below `min_std_rad`); returns the
    /// remaining curves and the indices (into `self`) of the dropped channels.
    pub fn without_static(&self, min_std_rad: f64) -> (JointCurves, Vec<usize>) {
        let (keep, dropped): (Vec<usize>, Vec<usize>) =
            (0..self.channels.len()).partition(|&c| self.std_dev(c) >= min_std_rad);
        (self.select(&keep), dropped)
    }

    /// A readable name for channel `c`, e.g. `LeftKnee.Xrotation`.
    pub fn name(&self, bvh: &Bvh, c: usize) -> String {
        let ch = self.channels[c];
        format!(
            "{}.{}rotation",
            bvh.skeleton.joints[ch.joint].name,
            ch.axis.letter()
        )
    }
}

#[cfg(test)]
mod tests {
    use crate::UpAxis;

    /// A pelvis with two legs and a spine; `down` and `up` are the leg and spine offsets,
    /// `place` the pelvis OFFSET (where the actor stands).
    fn rig(place: &str, leg: &str, spine: &str) -> crate::Bvh {
        let text = format!(
            "HIERARCHY\nROOT Root\n{{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n \
             JOINT Hips\n {{\n  OFFSET {place}\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  \
             JOINT LeftLeg\n  {{\n   OFFSET 10 0 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n   \
             JOINT LeftFoot\n   {{\n    OFFSET {leg}\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    \
             End Site\n    {{\n     OFFSET {leg}\n    }}\n   }}\n  }}\n  \
             JOINT RightLeg\n  {{\n   OFFSET -10 0 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n   \
             JOINT RightFoot\n   {{\n    OFFSET {leg}\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    \
             End Site\n    {{\n     OFFSET {leg}\n    }}\n   }}\n  }}\n  \
             JOINT Spine\n  {{\n   OFFSET {spine}\n   CHANNELS 3 Zrotation Xrotation Yrotation\n   \
             End Site\n   {{\n    OFFSET {spine}\n   }}\n  }}\n }}\n}}\n\
             MOTION\nFrames: 1\nFrame Time: 0.033333\n{}\n",
            ["0"; 18].join(" ")
        );
        crate::parse(text.as_bytes()).expect("test rig parses")
    }

    #[test]
    fn up_axis_comes_from_the_legs_not_the_placement() {
        // Y-up, standing 4 m along -Z: the placement must not make it Z-up.
        let y = rig("4.6 91.5 -427.2", "0 -45 0", "0 30 0");
        assert_eq!(y.detect_up_axis(), UpAxis::Y);
        // Z-up, standing far along Y.
        let z = rig("0 -800 95", "0 0 -45", "0 0 30");
        assert_eq!(z.detect_up_axis(), UpAxis::Z);
    }
}
