//! Feet planted while a character plays a move or a gesture in place: the foot lock of a
//! walking character ([`crate::footlock`]) run over a clip that is not a gait.
//!
//! A move played once ([`crate::once`]) or a gesture ([`crate::gesture`]) poses the joints
//! from the primitive and moves the pelvis by the learned root motion; the feet land where
//! that pose puts them. The primitive is a degree or two off the actor at each joint, so
//! feet that stood still in the take would creep by a few millimetres a frame (a wave's
//! 0.25 cm, a bow's 0.12 cm per 60 Hz frame before this job) and dip below the floor (a
//! bow's toe 6.8 mm). This job holds them:
//!
//! * every contact point may support the body (a move has no gait cycle saying when a foot
//!   may be down): a foot comes down when its lowest point is within
//!   `FootLockParams::touch_height` of the floor and is let go when the pose lifts it above
//!   `FootLockParams::lift_height` (a kick's foot, a dash's steps), exactly as in a gait;
//! * a foot that is down keeps its lowest point (its pivot: heel, flat or toe) where it came
//!   down, settled into the floor band, through the leg's IK, the pelvis lowered when a
//!   held foot is beyond reach;
//! * a foot in the air is kept `FootLockParams::clearance` above the floor and its
//!   correction blends out;
//! * with [`PlantedFeet::with_settling_steps`], as for a standing character
//!   ([`crate::stand`]), a held foot the pose puts more than [`PLANTED_SETTLE_METRES`] away
//!   takes a settling step there (a behaviour that follows another from a different stance:
//!   [`crate::sequence`]).
//!
//! The heading is the pose's (`Pose::heading_rad`). This is a job over one model and the
//! caller's pose, frame after frame; its state is the two feet's locks and the pelvis drop.
//! It allocates only in [`PlantedFeet::new`].

use crate::error::{RuntimeError, param};
use crate::footlock::{FootInput, FootLock, FootLockParams, FrameDecay, GroundMove, lock_feet};
use crate::model::CharacterModel;
use crate::pose::Pose;

/// The feet of one character playing a clip in place, held frame after frame (module docs).
#[derive(Debug, Clone)]
pub struct PlantedFeet {
    params: FootLockParams,
    decay: FrameDecay,
    feet: [FootLock; 2],
    pelvis_drop: f64,
    rel: Vec<f64>,
    channels: usize,
    /// Whether a held foot far from its pose takes a settling step.
    settling_steps: bool,
}

/// How far (metres) the pose must put a held foot from where it stands before it takes a
/// settling step ([`PlantedFeet::with_settling_steps`]): twice a standing crowd's
/// ([`crate::stand::SETTLE_METRES`]), since a move's own pose wanders (a call's primitive puts
/// a foot 3 cm off within 0.3 s) where a standing pose does not.
pub const PLANTED_SETTLE_METRES: f64 = 0.06;

impl PlantedFeet {
    /// The held feet moved with their character (a teleport).
    pub(crate) fn moved(&mut self, m: &GroundMove) {
        for f in &mut self.feet {
            f.moved(m);
        }
    }

    /// Feet for poses of `model` played at `frame_time_secs` a frame (finite, positive).
    pub fn new(model: &CharacterModel, frame_time_secs: f64) -> Result<PlantedFeet, RuntimeError> {
        if !(frame_time_secs.is_finite() && frame_time_secs > 0.0) {
            return Err(param(
                "frame_time_secs",
                format!("must be finite and positive, got {frame_time_secs}"),
            ));
        }
        let params = FootLockParams::for_unit(model.unit().metres_per_unit());
        Ok(PlantedFeet {
            params,
            decay: params.decay(frame_time_secs),
            feet: [FootLock::default(); 2],
            pelvis_drop: 0.0,
            rel: vec![0.0; 3 * model.points.len()],
            channels: model.row_of_rotation.len(),
            settling_steps: false,
        })
    }

    /// These feet, a held foot the pose puts more than [`PLANTED_SETTLE_METRES`] away taking
    /// a settling step there (one foot at a time, as a standing character's:
    /// [`crate::stand`]): for clips that follow one another from different stances
    /// ([`crate::sequence`]).
    pub fn with_settling_steps(mut self, model: &CharacterModel) -> PlantedFeet {
        self.settling_steps = true;
        self.params.settle_distance = PLANTED_SETTLE_METRES / model.unit().metres_per_unit();
        self
    }

    /// Whether each foot (left, right) is held this frame.
    pub fn locked(&self) -> [bool; 2] {
        [self.feet[0].locked, self.feet[1].locked]
    }

    /// The next frame: `pose` (a pose of the model this was made for, as the primitive gives
    /// it) with its feet held and its legs bent to hold them, its pelvis lowered as far as
    /// held feet need. An error names `rotations_rad` when the pose has another model's
    /// channel count and `pose` when a value is not finite (the pose is left as it was).
    pub fn apply(&mut self, model: &CharacterModel, pose: &mut Pose) -> Result<(), RuntimeError> {
        if pose.rotations_rad.len() != self.channels || model.row_of_rotation.len() != self.channels
        {
            return Err(param(
                "rotations_rad",
                format!(
                    "has {} channels; the model these feet were made for has {}",
                    pose.rotations_rad.len(),
                    self.channels
                ),
            ));
        }
        let finite = pose.rotations_rad.iter().all(|v| v.is_finite())
            && pose.root_position.iter().all(|v| v.is_finite())
            && pose.heading_rad.is_finite();
        if !finite {
            return Err(param("pose", "holds a value that is not finite"));
        }
        if self.rel.len() != 3 * model.points.len() {
            return Err(param(
                "model",
                "has other contact points than the model these feet were made for",
            ));
        }
        if !model.leg_fk.points_into(&pose.rotations_rad, &mut self.rel) {
            model.contact_points_of(&pose.rotations_rad, &mut self.rel);
        }
        let np = model.points.len().min(8);
        let mask = if np == 0 { 0 } else { u8::MAX >> (8 - np) };
        let (sin_h, cos_h) = pose.heading_rad.sin_cos();
        let drop = lock_feet(
            model,
            &self.params,
            &FootInput {
                rel: &self.rel,
                mask,
                root: pose.root_position,
                heading_sin_cos: (sin_h, cos_h),
                frame_time_secs: self.decay.frame_time_secs,
                decay: self.decay,
                leg_values: None,
                standing: self.settling_steps,
                at_rest: false,
            },
            &mut self.feet,
            &mut self.pelvis_drop,
            &mut pose.rotations_rad,
        );
        pose.root_position.y -= drop;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::repository_model;
    use nalgebra::Vector3;

    /// The bundled sample: a walker whose legs the IK bends.
    fn model() -> CharacterModel {
        repository_model("data/sample_walk.primo.json")
    }

    fn pose_of(m: &CharacterModel) -> Pose {
        Pose {
            model: 0,
            rotations_rad: m.stand.rotations_rad.clone(),
            root_position: Vector3::new(0.0, m.stand.height, 0.0),
            heading_rad: 0.0,
        }
    }

    #[test]
    fn impossible_frame_times_are_refused() {
        let m = model();
        for ft in [0.0, -0.1, f64::NAN, f64::INFINITY] {
            let e = PlantedFeet::new(&m, ft).unwrap_err().to_string();
            assert!(e.contains("frame_time_secs"), "{ft}: {e}");
        }
    }

    #[test]
    fn another_models_pose_and_non_finite_values_are_refused() {
        let m = model();
        let mut feet = PlantedFeet::new(&m, 1.0 / 60.0).unwrap();
        let mut short = pose_of(&m);
        short.rotations_rad.pop();
        let e = feet.apply(&m, &mut short).unwrap_err().to_string();
        assert!(e.contains("rotations_rad"), "{e}");
        for bad in 0..3 {
            let mut p = pose_of(&m);
            match bad {
                0 => p.rotations_rad[0] = f64::NAN,
                1 => p.root_position.x = f64::INFINITY,
                _ => p.heading_rad = f64::NAN,
            }
            let before = p.clone();
            let e = feet.apply(&m, &mut p).unwrap_err().to_string();
            assert!(e.contains("pose"), "{e}");
            assert_eq!(p.rotations_rad.len(), before.rotations_rad.len());
            assert_eq!(p.root_position, before.root_position);
        }
    }

    /// A standing pose whose pelvis creeps sideways and bobs: the feet stay where they came
    /// down (within the IK's tolerance), a lifted pelvis lets them go.
    #[test]
    fn feet_stay_where_they_came_down_while_the_pelvis_creeps() {
        let m = model();
        let mut feet = PlantedFeet::new(&m, 1.0 / 60.0).unwrap();
        let mut first: Option<Vec<f64>> = None;
        let mut worst = 0.0f64;
        for f in 0..120 {
            let mut p = pose_of(&m);
            let t = f as f64 / 60.0;
            // 1.5 cm of creep a second and a 5 mm bob: what a primitive's error looks like.
            p.root_position.x += 0.015 / m.unit().metres_per_unit() * t;
            p.root_position.y += 0.005 / m.unit().metres_per_unit() * (7.0 * t).sin();
            feet.apply(&m, &mut p).unwrap();
            assert_eq!(feet.locked(), [true, true], "frame {f}");
            let mut rel = vec![0.0; 3 * m.points.len()];
            m.contact_points_of(&p.rotations_rad, &mut rel);
            let world: Vec<f64> = rel
                .chunks_exact(3)
                .flat_map(|r| [r[0] + p.root_position.x, r[2] + p.root_position.z])
                .collect();
            match &first {
                None => first = Some(world),
                Some(w0) if f > 10 => {
                    for (a, b) in world.iter().zip(w0) {
                        worst = worst.max((a - b).abs());
                    }
                }
                Some(_) => {}
            }
        }
        let mm = worst * m.unit().metres_per_unit() * 1000.0;
        // The pose alone moves 30 mm; held feet stay within a millimetre (the pivot is held
        // exactly; the other points of a foot turn by the IK's leftover).
        assert!(mm < 1.0, "a held foot moved {mm:.2} mm");
        // Lifted 10 cm: both feet let go.
        let mut p = pose_of(&m);
        p.root_position.y += 0.1 / m.unit().metres_per_unit();
        feet.apply(&m, &mut p).unwrap();
        assert_eq!(feet.locked(), [false, false]);
    }
}
