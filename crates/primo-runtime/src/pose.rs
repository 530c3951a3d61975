//! Poses and the outputs computed from them on request.
//!
//! A [`Pose`] holds every rotation channel of the skeleton (radians, BVH row order, each
//! joint's channels in its own Euler order, the pelvis's without the heading), the pelvis's
//! world position and the heading: the root transform an engine keeps apart from the local
//! pose. Quaternions, world transforms and BVH rows are jobs over a pose and its
//! [`CharacterModel`], writing into caller buffers; each rotation comes from
//! [`primo_bvh::channel_rotation`], the one Euler-to-rotation function primo has.

use crate::model::CharacterModel;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use primo_bvh::{Channel, Joint};

/// One character's pose this frame: every joint's Euler angles and the pelvis position.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    /// Which model it plays.
    pub model: usize,
    /// Every rotation channel of its skeleton in BVH row order (joint by joint, each joint's
    /// channels in its own Euler order), radians; the pelvis's without the heading.
    /// [`crate::Crowd::rotation_range`] gives one joint's part.
    pub rotations_rad: Vec<f64>,
    /// World position of the pelvis joint, model units.
    pub root_position: Vector3<f64>,
    /// The heading, radians about +Y (0: the model's forward, +Z): the pelvis's world rotation
    /// is `R_y(heading_rad)` times its channels' rotation.
    pub heading_rad: f64,
}

impl Pose {
    /// The pelvis's world rotation: the heading times its channels' rotation.
    pub(crate) fn pelvis_world(&self, model: &CharacterModel) -> UnitQuaternion<f64> {
        let j = model.pelvis;
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), self.heading_rad)
            * joint_rotation(
                &model.joints[j],
                &self.rotations_rad[model.rotation_range[j].clone()],
            )
    }
}

impl CharacterModel {
    /// The standing pose ([`crate::stand`]): the pelvis at its standing height above the
    /// origin, heading 0.
    pub fn standing_pose(&self) -> Pose {
        let (rotations_rad, root_position) = self.standing_pose_ref();
        Pose {
            model: 0,
            rotations_rad: rotations_rad.clone(),
            root_position,
            heading_rad: 0.0,
        }
    }

    /// [`CharacterModel::standing_pose`]'s rotations (borrowed) and pelvis position, for
    /// copying into a pose's own buffers.
    pub(crate) fn standing_pose_ref(&self) -> (&Vec<f64>, Vector3<f64>) {
        (
            &self.stand.rotations_rad,
            Vector3::new(0.0, self.stand.height, 0.0),
        )
    }
}

/// A joint's rotation from its rotation channels' angles (radians, in channel order).
#[inline]
pub(crate) fn joint_rotation(joint: &Joint, angles_rad: &[f64]) -> UnitQuaternion<f64> {
    primo_bvh::channel_rotation(joint.rotation_axes().zip(angles_rad.iter().copied()))
}

/// World transforms of every joint (heading and translation included), written into `out`
/// (resized to the joint count).
pub fn world_from_joint(model: &CharacterModel, pose: &Pose, out: &mut Vec<Isometry3<f64>>) {
    out.resize(model.joints.len(), Isometry3::identity());
    for (ji, j) in model.joints.iter().enumerate() {
        let (q, t) = if ji == model.pelvis {
            (pose.pelvis_world(model), pose.root_position)
        } else {
            (
                joint_rotation(j, &pose.rotations_rad[model.rotation_range[ji].clone()]),
                model.parent_from_joint_translation[ji],
            )
        };
        let local = Isometry3::from_parts(Translation3::from(t), q);
        out[ji] = match j.parent {
            Some(p) if ji != model.pelvis => out[p] * local,
            _ => local,
        };
    }
}

/// The pelvis's Euler angles with the heading (radians), for BVH rows.
fn pelvis_angles(model: &CharacterModel, pose: &Pose) -> Option<[f64; 3]> {
    let order = model.pelvis_order?;
    let r = &pose.rotations_rad[model.rotation_range[model.pelvis].clone()];
    Some(order.from_quaternion_near(&pose.pelvis_world(model), [r[0], r[1], r[2]]))
}

/// The value of channel `index` of the model skeleton's BVH row for `pose` (degrees for
/// rotations, model units for positions); `pelvis` holds the pelvis's angles with the heading.
#[inline]
fn model_row_value(
    model: &CharacterModel,
    pose: &Pose,
    pelvis: &Option<[f64; 3]>,
    index: usize,
) -> f64 {
    let slot = model.slot_of_row[index];
    if slot != u32::MAX {
        let slot = slot as usize;
        let range = &model.rotation_range[model.pelvis];
        if let Some(a) = pelvis
            && range.contains(&slot)
        {
            return a[slot - range.start].to_degrees();
        }
        return pose.rotations_rad[slot].to_degrees();
    }
    let pj = &model.joints[model.pelvis];
    let k = index.wrapping_sub(pj.first_channel);
    if let Some(Channel::Position(a)) = pj.channels.get(k) {
        return pose.root_position[a.index()];
    }
    model.base_row[index]
}

/// The BVH motion row of `pose` for the model's portable skeleton
/// ([`CharacterModel::bind_skeleton`]: position channels on the root only): angles in
/// degrees, positions in model units. `out` is resized to the row length (allocation-free when
/// it already fits).
pub fn bvh_row(model: &CharacterModel, pose: &Pose, out: &mut Vec<f64>) {
    out.resize(model.output.skeleton().channel_count(), 0.0);
    let pelvis = pelvis_angles(model, pose);
    model
        .output
        .write_row_with(|i| model_row_value(model, pose, &pelvis, i), out);
}

/// The BVH motion row of `pose` for the model's own skeleton (as in the model file, with
/// every joint's channels), into `out` (resized).
pub fn model_row(model: &CharacterModel, pose: &Pose, out: &mut Vec<f64>) {
    out.clear();
    let pelvis = pelvis_angles(model, pose);
    out.extend((0..model.base_row.len()).map(|i| model_row_value(model, pose, &pelvis, i)));
}

/// Joint `p`'s rotation in a BVH row (its rotation channels, degrees).
fn row_rotation(p: &Joint, row: &[f64]) -> UnitQuaternion<f64> {
    primo_bvh::channel_rotation(p.channels.iter().enumerate().filter_map(|(k, c)| match c {
        Channel::Rotation(axis) => Some((*axis, row[p.first_channel + k].to_radians())),
        Channel::Position(_) => None,
    }))
}

/// Model joint `j`'s rotation channels in `pose` set from the portable joint `p`'s in `row`
/// (re-expressed in the model's order, nearest the pose's angles; a joint of fewer than
/// three channels takes the row's angles when its axes are the portable joint's).
fn joint_from_row(model: &CharacterModel, j: usize, p: &Joint, row: &[f64], pose: &mut Pose) {
    if set_joint_rotation(model, j, &row_rotation(p, row), pose) {
        return;
    }
    let joint = &model.joints[j];
    if p.rotation_axes().eq(joint.rotation_axes()) {
        let values = &mut pose.rotations_rad[model.rotation_range[j].clone()];
        let mut k = 0;
        for (c, ch) in p.channels.iter().enumerate() {
            if matches!(ch, Channel::Rotation(_)) {
                values[k] = row[p.first_channel + c].to_radians();
                k += 1;
            }
        }
    }
}

/// Model joint `j`'s rotation channels in `pose` set to the rotation `q`, in the joint's
/// Euler order, the angles nearest the pose's (no turn jumps); `false`, the pose unchanged,
/// for a joint without three distinct rotation axes.
pub(crate) fn set_joint_rotation(
    model: &CharacterModel,
    j: usize,
    q: &UnitQuaternion<f64>,
    pose: &mut Pose,
) -> bool {
    let mut axes = [primo_bvh::Axis::X; 3];
    let mut n = 0;
    for a in model.joints[j].rotation_axes() {
        if n < 3 {
            axes[n] = a;
        }
        n += 1;
    }
    if !(n == 3 && axes[0] != axes[1] && axes[1] != axes[2] && axes[0] != axes[2]) {
        return false;
    }
    let values = &mut pose.rotations_rad[model.rotation_range[j].clone()];
    let a = primo_bvh::EulerOrder(axes).from_quaternion_near(q, [values[0], values[1], values[2]]);
    values.copy_from_slice(&a);
    true
}

/// The pose whose portable BVH row ([`bvh_row`]) is `row`, into `pose`: the inverse of
/// [`bvh_row`] (each joint's rotation re-expressed in the model's Euler order, the angles
/// nearest `pose`'s current ones; the pelvis's world position by forward kinematics of the
/// portable skeleton), heading 0 (the pelvis's channels carry its whole rotation). `pose`'s
/// rotations are resized to the model's. A joint of fewer than three rotation channels takes
/// the row's angles when its axes are the portable joint's, else keeps its own. Errors name
/// `row` (its length, a value that is not finite, a joint the portable skeleton lacks).
pub fn pose_from_row(
    model: &CharacterModel,
    row: &[f64],
    pose: &mut Pose,
) -> Result<(), crate::RuntimeError> {
    let out = model.bind_skeleton();
    if row.len() != out.channel_count() {
        return Err(crate::error::param(
            "row",
            format!(
                "has {} values; the portable skeleton has {} channels",
                row.len(),
                out.channel_count()
            ),
        ));
    }
    if row.iter().any(|v| !v.is_finite()) {
        return Err(crate::error::param(
            "row",
            "holds a value that is not finite",
        ));
    }
    pose.rotations_rad.resize(model.row_of_rotation.len(), 0.0);
    let portable = |j: usize| -> Result<usize, crate::RuntimeError> {
        let name = &model.joints[j].name;
        match out.joints.get(j) {
            Some(p) if &p.name == name => Ok(j),
            _ => out
                .joints
                .iter()
                .position(|p| &p.name == name)
                .ok_or_else(|| {
                    crate::error::param("row", format!("the portable skeleton has no joint {name}"))
                }),
        }
    };
    let rotation_of = |p: &Joint| row_rotation(p, row);
    for j in 0..model.joints.len() {
        joint_from_row(model, j, &out.joints[portable(j)?], row, pose);
    }
    // The pelvis's world position: the portable chain from the root down to it.
    let mut chain = Vec::new();
    let mut at = Some(portable(model.pelvis)?);
    while let Some(j) = at {
        chain.push(j);
        at = out.joints[j].parent;
    }
    let mut world = Isometry3::identity();
    for &j in chain.iter().rev() {
        let p = &out.joints[j];
        let mut t = p.offset;
        for (k, c) in p.channels.iter().enumerate() {
            if let Channel::Position(axis) = c {
                t[axis.index()] = row[p.first_channel + k];
            }
        }
        world *= Isometry3::from_parts(Translation3::from(t), rotation_of(p));
    }
    pose.root_position = world.translation.vector;
    pose.heading_rad = 0.0;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::repository_model;

    #[test]
    fn a_row_reads_back_into_the_pose_that_writes_it() {
        let m = repository_model("data/sample_walk.primo.json");
        let mut pose = m.standing_pose();
        let mut angles = Vec::new();
        crate::once::primitive_pose(&m, 1.3, 0.4, &mut angles, &mut pose);
        pose.heading_rad = 0.7;
        pose.root_position += Vector3::new(12.0, -1.5, -40.0);
        let mut row = Vec::new();
        bvh_row(&m, &pose, &mut row);
        let mut back = m.standing_pose();
        pose_from_row(&m, &row, &mut back).unwrap();
        assert_eq!(back.heading_rad, 0.0);
        assert!((back.root_position - pose.root_position).norm() < 1e-9);
        let mut again = Vec::new();
        bvh_row(&m, &back, &mut again);
        let worst = row
            .iter()
            .zip(&again)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f64, f64::max);
        assert!(worst < 1e-9, "the row came back {worst} off");
    }

    #[test]
    fn rows_of_another_length_or_not_finite_are_refused() {
        let m = repository_model("data/sample_walk.primo.json");
        let mut pose = m.standing_pose();
        let mut row = Vec::new();
        bvh_row(&m, &pose, &mut row);
        let e = pose_from_row(&m, &row[1..], &mut pose)
            .unwrap_err()
            .to_string();
        assert!(e.contains("row"), "{e}");
        row[3] = f64::NAN;
        let e = pose_from_row(&m, &row, &mut pose).unwrap_err().to_string();
        assert!(e.contains("row"), "{e}");
    }
}
