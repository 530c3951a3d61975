//! Moves played once ([`primo_model::MotionKind::Once`]): the pose a move's model gives at a
//! time from its start, and the move recorded as a clip.
//!
//! The move's state runs the arc `phi = omega t`, `0 <= t <= duration_secs`, of its limit
//! cycle and stops: before the start the pose is the move's first, after the end its last.
//! The joints are the primitive at that state (exactly, not from the gait tables); the
//! pelvis moves by the learned root motion over the move's phase `u = t / duration_secs`:
//! the ground track `u * stride + sway(u)` and the height above the floor. A move does not
//! travel by its legs: its feet are planted where they come down ([`crate::plant`]) when it
//! is recorded ([`record_once`]); [`once_pose`] gives the primitive's pose alone.
//!
//! This is a job over one model and caller buffers; it reads nothing of a crowd (a crowd
//! plays gaits; it refuses a move played once).

use crate::error::{RuntimeError, param};
use crate::model::CharacterModel;
use crate::plant::PlantedFeet;
use crate::pose::{Pose, bvh_row};
use crate::root::GAIT_BINS;
use nalgebra::Vector3;
use primo_bvh::{Bvh, Channel, Motion};

/// How long `model`'s move takes, seconds; an error naming `kind` for a periodic model.
pub fn once_duration_secs(model: &CharacterModel) -> Result<f64, RuntimeError> {
    let file = &model.primitive().file;
    match (file.is_once(), file.duration_secs) {
        (true, Some(d)) => Ok(d),
        _ => Err(param(
            "kind",
            format!(
                "the model of {} is a {} primitive, not a move played once",
                file.clip.name,
                file.kind.as_str()
            ),
        )),
    }
}

/// The pose of `model`'s move at `t_secs` from its start (clamped to the move) into `pose`
/// (its rotations resized to the model's; allocation-free when they fit); `angles_rad` is
/// scratch for the primitive's channels.
pub fn once_pose(
    model: &CharacterModel,
    t_secs: f64,
    angles_rad: &mut Vec<f64>,
    pose: &mut Pose,
) -> Result<(), RuntimeError> {
    let duration = once_duration_secs(model)?;
    if !t_secs.is_finite() {
        return Err(param("t_secs", format!("must be finite, got {t_secs}")));
    }
    let t = t_secs.clamp(0.0, duration);
    // The last bin holds the end: the tracks are sampled over [0, 1) of the move.
    let u = (t / duration).min(1.0 - 1.0 / GAIT_BINS as f64);
    primitive_pose(
        model,
        model.primitive().file.omega_rad_per_sec * t,
        u,
        angles_rad,
        pose,
    );
    Ok(())
}

/// How far along a move of `duration_secs` the time `t_secs` (within it) is, for its root
/// tracks: they are sampled over `[0, 1)` of the move, so the end reads the last bin.
pub(crate) fn move_fraction(t_secs: f64, duration_secs: f64) -> f64 {
    (t_secs / duration_secs).min(1.0 - 1.0 / GAIT_BINS as f64)
}

/// The pose of `model`'s primitive at the state `(cos phi_rad, sin phi_rad)` with the root
/// `root_cycles` cycles of its track along (`floor` of it whole strides, then the stride and
/// sway of its fraction), heading 0, into `pose` (its rotations resized to the model's).
pub(crate) fn primitive_pose(
    model: &CharacterModel,
    phi_rad: f64,
    root_cycles: f64,
    angles_rad: &mut Vec<f64>,
    pose: &mut Pose,
) {
    let prim = model.primitive();
    angles_rad.resize(prim.n_channels(), 0.0);
    prim.joint_angles([phi_rad.cos(), phi_rad.sin()], angles_rad);
    pose.rotations_rad.resize(model.row_of_rotation.len(), 0.0);
    for (&(joint, axis), &a) in prim.channel_ids().iter().zip(angles_rad.iter()) {
        let j = &model.joints[joint];
        let Some(k) = j
            .channels
            .iter()
            .position(|c| *c == Channel::Rotation(axis))
        else {
            continue;
        };
        let slot = model.slot_of_row[j.first_channel + k];
        if slot != u32::MAX {
            pose.rotations_rad[slot as usize] = a;
        }
    }
    pose.root_position = Vector3::from(model.root.position_at(root_cycles));
    pose.heading_rad = 0.0;
}

/// The rotation channels of `model`'s primitive at the state `(cos phi_rad, sin phi_rad)`
/// from its baked tables (as a crowd reads a gait's: within the tables' interpolation error
/// of [`primitive_pose`], at a small part of its cost), into `pose` (its rotations resized to
/// the model's); the root is left as it is. `rel` is scratch for the contact points.
pub(crate) fn table_pose(
    model: &CharacterModel,
    phi_rad: f64,
    rel: &mut Vec<f64>,
    pose: &mut Pose,
) {
    let n = model.row_of_rotation.len();
    pose.rotations_rad.resize(n, 0.0);
    rel.resize(model.baked.width().saturating_sub(n), 0.0);
    model
        .baked
        .lookup_polar_into(1.0, phi_rad, &mut pose.rotations_rad, rel);
}

/// `model`'s move played once at `fps` frames per second as a clip of its portable
/// skeleton ([`CharacterModel::bind_skeleton`]), from its first frame to its last, with
/// `hold_secs` of its end pose after it (0 for none).
pub fn record_once(model: &CharacterModel, fps: f64, hold_secs: f64) -> Result<Bvh, RuntimeError> {
    check_fps(fps)?;
    if !(hold_secs.is_finite() && (0.0..=3600.0).contains(&hold_secs)) {
        return Err(param(
            "hold_secs",
            format!("must be between 0 and 3600, got {hold_secs}"),
        ));
    }
    let duration = once_duration_secs(model)?;
    let mut angles = Vec::new();
    record_poses(model, fps, duration + hold_secs, |t, pose| {
        once_pose(model, t, &mut angles, pose)
    })
}

/// A clip frame rate a recording takes: in (0, 1000].
pub(crate) fn check_fps(fps: f64) -> Result<(), RuntimeError> {
    if fps.is_finite() && fps > 0.0 && fps <= 1000.0 {
        Ok(())
    } else {
        Err(param("fps", format!("must be in (0, 1000], got {fps}")))
    }
}

/// A clip of `model`'s portable skeleton at `fps` (checked) from 0 to `secs` (the frame
/// nearest it last), each frame's pose from `pose_at(t_secs, pose)` with its feet planted
/// ([`PlantedFeet`]).
pub(crate) fn record_poses(
    model: &CharacterModel,
    fps: f64,
    secs: f64,
    mut pose_at: impl FnMut(f64, &mut Pose) -> Result<(), RuntimeError>,
) -> Result<Bvh, RuntimeError> {
    let frames = (secs * fps).round() as usize + 1;
    let skeleton = model.bind_skeleton().clone();
    let channels = skeleton.channel_count();
    let mut values = Vec::with_capacity(frames * channels);
    let mut pose = Pose {
        model: 0,
        rotations_rad: Vec::new(),
        root_position: Vector3::zeros(),
        heading_rad: 0.0,
    };
    let mut row = Vec::new();
    let mut feet = PlantedFeet::new(model, 1.0 / fps)?;
    for f in 0..frames {
        pose_at(f as f64 / fps, &mut pose)?;
        feet.apply(model, &mut pose)?;
        bvh_row(model, &pose, &mut row);
        values.extend_from_slice(&row);
    }
    Ok(Bvh {
        skeleton,
        motion: Motion {
            frame_time_secs: 1.0 / fps,
            channels,
            values,
        },
        warnings: Vec::new(),
        unit: model.unit(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::repository_model;

    /// The small golden model of one style, made into a move played once over 0.6 of its
    /// circle.
    fn once_model() -> CharacterModel {
        crate::model::repository_move("tests/golden/model_v1.primo.json")
    }

    fn empty_pose() -> Pose {
        Pose {
            model: 0,
            rotations_rad: Vec::new(),
            root_position: Vector3::zeros(),
            heading_rad: 0.0,
        }
    }

    #[test]
    fn a_gait_is_refused_naming_its_kind() {
        let gait = repository_model("tests/golden/model_v1.primo.json");
        let e = once_duration_secs(&gait).unwrap_err().to_string();
        assert!(e.contains("kind") && e.contains("periodic"), "{e}");
        let mut pose = empty_pose();
        assert!(once_pose(&gait, 0.0, &mut Vec::new(), &mut pose).is_err());
        assert!(record_once(&gait, 30.0, 0.0).is_err());
    }

    #[test]
    fn impossible_times_rates_and_holds_are_refused() {
        let m = once_model();
        let mut pose = empty_pose();
        let e = once_pose(&m, f64::NAN, &mut Vec::new(), &mut pose).unwrap_err();
        assert!(e.to_string().contains("t_secs"), "{e}");
        for fps in [0.0, -1.0, f64::NAN, 1e9] {
            let e = record_once(&m, fps, 0.0).unwrap_err().to_string();
            assert!(e.contains("fps"), "{e}");
        }
        for hold in [-1.0, f64::INFINITY, 1e7] {
            let e = record_once(&m, 30.0, hold).unwrap_err().to_string();
            assert!(e.contains("hold_secs"), "{e}");
        }
    }

    #[test]
    fn the_pose_follows_the_arc_and_holds_its_ends() {
        let m = once_model();
        let d = once_duration_secs(&m).unwrap();
        let prim = m.primitive();
        let (mut angles, mut pose) = (Vec::new(), empty_pose());
        let at = |t: f64, angles: &mut Vec<f64>, pose: &mut Pose| {
            once_pose(&m, t, angles, pose).unwrap();
            pose.clone()
        };
        // Mid-move: the primitive's angles at phi = omega t, slot for slot.
        let t = 0.37 * d;
        let p = at(t, &mut angles, &mut pose);
        let phi = prim.file.omega_rad_per_sec * t;
        let mut want = vec![0.0; prim.n_channels()];
        prim.joint_angles([phi.cos(), phi.sin()], &mut want);
        for (c, &(joint, axis)) in prim.channel_ids().iter().enumerate() {
            let j = &m.joints[joint];
            let k = j
                .channels
                .iter()
                .position(|ch| *ch == Channel::Rotation(axis))
                .unwrap();
            let slot = m.slot_of_row[j.first_channel + k] as usize;
            assert!((p.rotations_rad[slot] - want[c]).abs() < 1e-12);
        }
        // Before the start and after the end: the first and the last pose.
        assert_eq!(
            at(-5.0, &mut angles, &mut pose),
            at(0.0, &mut angles, &mut pose)
        );
        assert_eq!(
            at(d + 3.0, &mut angles, &mut pose),
            at(d, &mut angles, &mut pose)
        );
        assert_ne!(
            at(0.0, &mut angles, &mut pose),
            at(d, &mut angles, &mut pose)
        );
        // Recorded: one frame per 1/fps from 0 to the end, then the hold.
        let clip = record_once(&m, 50.0, 0.1).unwrap();
        assert_eq!(clip.frames(), (d * 50.0).round() as usize + 1 + 5);
        assert_eq!(clip.skeleton, *m.bind_skeleton());
    }
}
