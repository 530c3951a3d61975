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
    fn pelvis_world(&self, model: &CharacterModel) -> UnitQuaternion<f64> {
        let j = model.pelvis;
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), self.heading_rad)
            * joint_rotation(
                &model.joints[j],
                &self.rotations_rad[model.rotation_range[j].clone()],
            )
    }
}

/// A joint's rotation from its rotation channels' angles (radians, in channel order).
#[inline]
pub(crate) fn joint_rotation(joint: &Joint, angles_rad: &[f64]) -> UnitQuaternion<f64> {
    primo_bvh::channel_rotation(joint.rotation_axes().zip(angles_rad.iter().copied()))
}

/// Local rotations (parent from joint) of every joint, written into `out` (resized to the
/// joint count; allocation-free when it already fits); the pelvis's includes the heading.
pub fn local_rotations(model: &CharacterModel, pose: &Pose, out: &mut Vec<UnitQuaternion<f64>>) {
    out.resize(model.joints.len(), UnitQuaternion::identity());
    for ((o, j), range) in out.iter_mut().zip(&model.joints).zip(&model.rotation_range) {
        *o = joint_rotation(j, &pose.rotations_rad[range.clone()]);
    }
    if let Some(o) = out.get_mut(model.pelvis) {
        *o = pose.pelvis_world(model);
    }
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
/// ([`CharacterModel::output_skeleton`]: position channels on the root only): angles in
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
