//! The bind skeleton and what an engine uploads each frame.
//!
//! **One bind skeleton.** Every output of a character is expressed on its model's *bind
//! skeleton*, [`CharacterModel::bind_skeleton`]: the model's joints in BVH hierarchy order
//! (same names, parents and indices as the model file's skeleton), in the portable layout of
//! [`primo_bvh::PortableLayout`]: the root joint (index [`ROOT_JOINT`]) carries the
//! character's translation, its OFFSET is zero, every other joint's bind local transform is its
//! OFFSET with no rotation (BVH's rest pose). BVH rows ([`crate::pose::bvh_row`]), glTF files,
//! the browser engine, Python and the C API all use it; the pelvis is
//! [`CharacterModel::pelvis_joint`].
//!
//! **Local transforms.** For joint `j`, `L_j = T(t_j) R(q_j)` maps the joint's frame to its
//! parent's (the root's: to the model space). Written as 7 `f32` per joint
//! ([`TRANSFORM_FLOATS`]): translation `x y z`, then the unit quaternion `x y z w`. The
//! model-space transform of a joint is the product of its chain, `M_j = M_parent(j) L_j`,
//! written as a column-major 4x4 matrix of 16 `f32` ([`MATRIX_FLOATS`]), as OpenGL, Vulkan,
//! glTF, Godot and Unity's `Matrix4x4` memory layout take it.
//!
//! **Root motion.** A character's *character frame* `C = T(x, 0, z) R_y(heading)` stands on
//! the ground under its pelvis track, facing its heading ([`character_frame`]). With
//! [`RootMotion::Integrated`] (primo moves the character, the default) the model space is the
//! world: `C` is already inside the root's local transform. With [`RootMotion::Reported`] (the
//! engine moves the character, as engines apply animation root motion) the root's local
//! transform is `C^-1 L_root`: the pose is relative to the character frame, and each frame
//! primo reports the move `C_prev^-1 C` (a displacement in the previous frame's heading frame
//! and a turn about +Y; [`ROOT_MOTION_FLOATS`]) that the engine applies to its own transform.
//!
//! Lengths are written in model units times a caller's `length_scale` (1 for model units,
//! [`primo_bvh::LengthUnit::metres_per_unit`] for metres).

use crate::error::{RuntimeError, param};
use crate::locomotion::Locomotion;
use crate::model::CharacterModel;
use crate::pose::{Pose, bvh_row};
use nalgebra::{Isometry3, Matrix4, Translation3, UnitQuaternion, Vector3};
use primo_bvh::{Axis, parent_from_joint};

/// Floats per joint of a local transform: translation `x y z`, quaternion `x y z w`.
pub const TRANSFORM_FLOATS: usize = 7;
/// Floats per joint of a model-space matrix (column-major 4x4).
pub const MATRIX_FLOATS: usize = 16;
/// Floats per character of a root motion: displacement `x y z` in the previous character
/// frame, then the turn about +Y in radians.
pub const ROOT_MOTION_FLOATS: usize = 4;
/// The bind skeleton's root joint: the first joint (BVH hierarchy order).
pub const ROOT_JOINT: usize = 0;

/// Who moves a character in the world (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RootMotion {
    /// primo integrates the root motion: outputs are in the world.
    #[default]
    Integrated,
    /// primo reports the root motion and the engine applies it: outputs are relative to
    /// the character frame.
    Reported,
}

/// Buffers the output jobs reuse (allocation-free once they fit a skeleton).
#[derive(Debug, Clone, Default)]
pub struct BindScratch {
    row: Vec<f64>,
    model_from_joint: Vec<Isometry3<f64>>,
}

/// The character frame of a character at `loco`: on the ground under its pelvis track,
/// turned by its heading.
pub fn character_frame(loco: &Locomotion) -> Isometry3<f64> {
    ground_frame(loco.root_xz, loco.heading_rad)
}

/// The frame on the ground at `(x, z)` turned by `heading_rad` about +Y.
pub(crate) fn ground_frame(xz: [f64; 2], heading_rad: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xz[0], 0.0, xz[1]),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), heading_rad),
    )
}

/// Write `iso` as 7 floats (translation scaled by `length_scale`, quaternion `x y z w`).
pub fn write_transform(iso: &Isometry3<f64>, length_scale: f64, out: &mut [f32]) {
    let t = iso.translation.vector * length_scale;
    let q = iso.rotation.coords;
    for (o, v) in out.iter_mut().zip([t.x, t.y, t.z, q.x, q.y, q.z, q.w]) {
        *o = v as f32;
    }
}

/// Write `iso` as a column-major 4x4 matrix of 16 floats (translation scaled).
fn write_matrix(iso: &Isometry3<f64>, length_scale: f64, out: &mut [f32]) {
    let mut m: Matrix4<f64> = iso.to_homogeneous();
    for k in 0..3 {
        m[(k, 3)] *= length_scale;
    }
    for (o, v) in out.iter_mut().zip(m.as_slice()) {
        *o = *v as f32;
    }
}

/// Check that `out` holds `floats` per joint of `model`'s bind skeleton.
fn check_out(model: &CharacterModel, out: &[f32], floats: usize) -> Result<(), RuntimeError> {
    let n = model.bind_skeleton().joints.len() * floats;
    if out.len() != n {
        return Err(param(
            "out",
            format!(
                "holds {} floats; {} joints need {n} ({floats} each)",
                out.len(),
                model.bind_skeleton().joints.len()
            ),
        ));
    }
    Ok(())
}

/// The local transforms (parent from joint) of `pose` on the bind skeleton, into
/// `scratch.model_from_joint`; the root's relative to `frame` when one is given.
///
/// They are what forward kinematics of the pose's BVH row ([`bvh_row`]) on the bind skeleton
/// gives, computed without the row: each joint's rotation from its channels (the pelvis's
/// with the heading), each joint's translation its bind OFFSET, and the root's translation
/// solved so that the pelvis lands at the pose's root position (the portable layout's
/// `T_root = p_pelvis - t(R_root * chain * T(offset_pelvis))`). A bind skeleton with moving
/// position channels below the root (no common rig) goes through the row.
fn locals(
    model: &CharacterModel,
    pose: &Pose,
    frame: Option<&Isometry3<f64>>,
    scratch: &mut BindScratch,
) {
    bind_locals(
        model,
        pose,
        frame,
        &mut scratch.row,
        &mut scratch.model_from_joint,
    );
}

/// [`locals`] into `out` (resized), `row` for a rig that goes through its BVH row.
fn bind_locals(
    model: &CharacterModel,
    pose: &Pose,
    frame: Option<&Isometry3<f64>>,
    row: &mut Vec<f64>,
    out: &mut Vec<Isometry3<f64>>,
) {
    let joints = &model.bind_skeleton().joints;
    out.resize(joints.len(), Isometry3::identity());
    if model.bind_by_row {
        bvh_row(model, pose, row);
        for (o, j) in out.iter_mut().zip(joints) {
            *o = parent_from_joint(j, row);
        }
    } else {
        let pelvis = model.pelvis;
        for (ji, (o, j)) in out.iter_mut().zip(joints).enumerate() {
            let q = if ji == pelvis {
                pose.pelvis_world(model)
            } else {
                match model.joints.get(ji) {
                    Some(mj) => {
                        output_rotation(mj, &pose.rotations_rad[model.rotation_range[ji].clone()])
                    }
                    None => UnitQuaternion::identity(),
                }
            };
            *o = Isometry3::from_parts(Translation3::from(j.offset), q);
        }
        // The root's translation: the pelvis where the pose puts it.
        let root = pose.root_position;
        if pelvis == ROOT_JOINT || pelvis >= out.len() {
            if let Some(o) = out.get_mut(ROOT_JOINT) {
                o.translation = Translation3::from(root);
            }
        } else {
            let mut chain = out[pelvis];
            let mut k = joints[pelvis].parent;
            while let Some(p) = k {
                let mut local = out[p];
                if p == ROOT_JOINT {
                    local.translation = Translation3::identity();
                }
                chain = local * chain;
                k = joints[p].parent;
            }
            out[ROOT_JOINT].translation = Translation3::from(root - chain.translation.vector);
        }
    }
    if let (Some(c), Some(o)) = (frame, out.get_mut(ROOT_JOINT)) {
        *o = c.inverse() * *o;
    }
}

/// `sin` and `cos` of `x` radians, within 1e-14 of the library's for `|x| < 1e5`
/// (quadrant ties at odd multiples of `pi/4` go to the even one: the same values): the
/// argument reduced by `pi/2` in two parts (Cody-Waite, fdlibm's constants: exact for
/// `|k| < 2^20`), then Taylor polynomials on `[-pi/4, pi/4]` (remainders below
/// `(pi/4)^17 / 17! < 1e-16` and `(pi/4)^16 / 16! < 1.1e-15`). The output jobs' Euler
/// rotations (54 of these per character of 18 joints) took a fifth of a step with outputs
/// in glibc's `sincos`; this is branch-free but for the quadrant and several times faster.
#[inline]
fn sin_cos(x: f64) -> (f64, f64) {
    const PIO2_HI: f64 = 1.570_796_326_734_125_6;
    const PIO2_LO: f64 = 6.077_100_506_506_192e-11;
    // Round to the nearest integer by the 1.5 * 2^52 trick (exact for |x| < 2^51; no libm
    // call, unlike `f64::round` on a target without SSE4.1).
    const ROUND: f64 = 6_755_399_441_055_744.0;
    let k = (x * std::f64::consts::FRAC_2_PI + ROUND) - ROUND;
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let r2 = r * r;
    let s = r
        * (1.0
            + r2 * (-1.0 / 6.0
                + r2 * (1.0 / 120.0
                    + r2 * (-1.0 / 5040.0
                        + r2 * (1.0 / 362_880.0
                            + r2 * (-1.0 / 39_916_800.0
                                + r2 * (1.0 / 6_227_020_800.0
                                    + r2 * (-1.0 / 1_307_674_368_000.0))))))));
    let c = 1.0
        + r2 * (-0.5
            + r2 * (1.0 / 24.0
                + r2 * (-1.0 / 720.0
                    + r2 * (1.0 / 40_320.0
                        + r2 * (-1.0 / 3_628_800.0
                            + r2 * (1.0 / 479_001_600.0 + r2 * (-1.0 / 87_178_291_200.0)))))));
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// A joint's rotation from its channels' angles (radians, channel order), as
/// [`primo_bvh::channel_rotation`] composes it (`R = R_a1 R_a2 ...`), for the output jobs:
/// half-angle sines by [`sin_cos`] and each factor multiplied in by its axis's three-term
/// product (within 1e-13 rad of it; the outputs are `f32`).
#[inline]
fn output_rotation(joint: &primo_bvh::Joint, angles_rad: &[f64]) -> UnitQuaternion<f64> {
    let (mut w, mut x, mut y, mut z) = (1.0, 0.0, 0.0, 0.0);
    for (axis, &a) in joint.rotation_axes().zip(angles_rad) {
        let (s, c) = sin_cos(0.5 * a);
        (w, x, y, z) = match axis {
            Axis::X => (w * c - x * s, w * s + x * c, y * c + z * s, z * c - y * s),
            Axis::Y => (w * c - y * s, x * c - z * s, w * s + y * c, z * c + x * s),
            Axis::Z => (w * c - z * s, x * c + y * s, y * c - x * s, w * s + z * c),
        };
    }
    UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(w, x, y, z))
}

/// Job: the world transforms of every joint of `pose` on `model`'s bind skeleton (`f64`),
/// into `out` (resized; allocation-free when it fits, `row` used only by a rig with moving
/// position channels below its root).
pub fn world_from_joint(
    model: &CharacterModel,
    pose: &Pose,
    row: &mut Vec<f64>,
    out: &mut Vec<Isometry3<f64>>,
) {
    bind_locals(model, pose, None, row, out);
    for (j, joint) in model.bind_skeleton().joints.iter().enumerate() {
        if let Some(p) = joint.parent {
            out[j] = out[p] * out[j];
        }
    }
}

/// Job: the local transforms of `pose` on `model`'s bind skeleton into `out`
/// ([`TRANSFORM_FLOATS`] per joint, joints in order); the root's relative to `frame` when one
/// is given ([`RootMotion::Reported`]), else in the world. Errors name `out` when its length
/// is not the joints' floats.
pub fn local_transforms(
    model: &CharacterModel,
    pose: &Pose,
    frame: Option<&Isometry3<f64>>,
    length_scale: f64,
    scratch: &mut BindScratch,
    out: &mut [f32],
) -> Result<(), RuntimeError> {
    check_out(model, out, TRANSFORM_FLOATS)?;
    locals(model, pose, frame, scratch);
    for (o, l) in out
        .chunks_exact_mut(TRANSFORM_FLOATS)
        .zip(&scratch.model_from_joint)
    {
        write_transform(l, length_scale, o);
    }
    Ok(())
}

/// Job: the model-space matrices of `pose` on `model`'s bind skeleton into `out`
/// ([`MATRIX_FLOATS`] per joint, column-major), the model space being the world, or the
/// character frame `frame` when one is given. Errors name `out` as
/// [`local_transforms`]'s do.
pub fn model_matrices(
    model: &CharacterModel,
    pose: &Pose,
    frame: Option<&Isometry3<f64>>,
    length_scale: f64,
    scratch: &mut BindScratch,
    out: &mut [f32],
) -> Result<(), RuntimeError> {
    check_out(model, out, MATRIX_FLOATS)?;
    locals(model, pose, frame, scratch);
    let joints = &model.bind_skeleton().joints;
    for (j, joint) in joints.iter().enumerate() {
        // Parents come before their children in BVH order.
        if let Some(p) = joint.parent {
            scratch.model_from_joint[j] = scratch.model_from_joint[p] * scratch.model_from_joint[j];
        }
    }
    for (o, m) in out
        .chunks_exact_mut(MATRIX_FLOATS)
        .zip(&scratch.model_from_joint)
    {
        write_matrix(m, length_scale, o);
    }
    Ok(())
}

/// The move from the character frame `before` to `after`, expressed in `before`'s frame:
/// displacement `x y z` (times `length_scale`) and the turn about +Y (radians, `(-pi, pi]`),
/// into `out` ([`ROOT_MOTION_FLOATS`]).
pub fn root_motion(
    before: &Isometry3<f64>,
    after: &Isometry3<f64>,
    length_scale: f64,
    out: &mut [f32],
) {
    let d = before.inverse() * after;
    let t = d.translation.vector * length_scale;
    let turn = d.rotation.scaled_axis().y;
    for (o, v) in out.iter_mut().zip([t.x, t.y, t.z, turn]) {
        *o = v as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn root_motion_is_the_move_in_the_previous_frame() {
        let a = Isometry3::from_parts(
            Translation3::new(1.0, 0.0, 2.0),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
        );
        // One unit forward (+Z of the character) and a tenth of a radian to the left.
        let b = a * Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 1.0),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.1),
        );
        let mut out = [0.0f32; ROOT_MOTION_FLOATS];
        root_motion(&a, &b, 2.0, &mut out);
        assert!(
            out[0].abs() < 1e-6 && (out[2] - 2.0).abs() < 1e-6,
            "{out:?}"
        );
        assert!((out[3] - 0.1).abs() < 1e-6, "{out:?}");
        // In the world the character walked along +X (heading 90 degrees).
        assert!((b.translation.vector.x - 2.0).abs() < 1e-12);
    }

    #[test]
    fn fast_sines_and_rotations_agree_with_the_library() {
        let mut worst: f64 = 0.0;
        for k in -200_000..=200_000 {
            let x = k as f64 * 2.5e-4 + (k as f64 * 0.618).sin() * 1e-3; // [-50, 50] rad
            let (s, c) = sin_cos(x);
            worst = worst.max((s - x.sin()).abs()).max((c - x.cos()).abs());
        }
        for x in [
            1e3,
            -1e4 + 0.3,
            9.9e4,
            std::f64::consts::FRAC_PI_4,
            0.0,
            -0.0,
        ] {
            let (s, c) = sin_cos(x);
            worst = worst.max((s - x.sin()).abs()).max((c - x.cos()).abs());
        }
        assert!(worst < 1e-14, "{worst}");
        let orders = ["XYZ", "ZXY", "YZX", "ZYX", "XZY", "YXZ", "ZX", "Y"];
        let mut worst: f64 = 0.0;
        for (n, order) in orders.iter().enumerate() {
            let joint = primo_bvh::Joint {
                name: "j".into(),
                parent: None,
                offset: Vector3::zeros(),
                channels: order
                    .chars()
                    .map(|c| {
                        primo_bvh::Channel::Rotation(match c {
                            'X' => Axis::X,
                            'Y' => Axis::Y,
                            _ => Axis::Z,
                        })
                    })
                    .collect(),
                end_sites: Vec::new(),
                first_channel: 0,
            };
            for k in 0..2000 {
                let t = (k * 7 + n) as f64;
                let a = [
                    (t * 0.37).sin() * 7.0,
                    (t * 0.11).cos() * 3.2,
                    t * 0.013 - 12.0,
                ];
                let want = primo_bvh::channel_rotation(joint.rotation_axes().zip(a));
                let got = output_rotation(&joint, &a);
                worst = worst.max(got.angle_to(&want));
                assert!((got.quaternion().norm() - 1.0).abs() < 1e-13);
            }
        }
        assert!(worst < 1e-12, "{worst} rad");
    }

    #[test]
    fn matrices_are_column_major_with_scaled_translation() {
        let iso = Isometry3::from_parts(
            Translation3::new(1.0, 2.0, 3.0),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.3),
        );
        let mut m = [0.0f32; MATRIX_FLOATS];
        write_matrix(&iso, 0.01, &mut m);
        assert!((m[12] - 0.01).abs() < 1e-7 && (m[13] - 0.02).abs() < 1e-7);
        assert!((m[14] - 0.03).abs() < 1e-7 && m[15] == 1.0);
        // Column 0 is the image of +X: (cos, 0, -sin).
        assert!((m[0] - 0.3f32.cos()).abs() < 1e-6 && (m[2] + 0.3f32.sin()).abs() < 1e-6);
        let mut t = [0.0f32; TRANSFORM_FLOATS];
        write_transform(&iso, 0.01, &mut t);
        assert!((t[6] - 0.15f32.cos()).abs() < 1e-6 && (t[4] - 0.15f32.sin()).abs() < 1e-6);
    }
}
