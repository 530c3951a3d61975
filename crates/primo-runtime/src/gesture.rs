//! Gestures that enter, loop and leave ([`primo_model::MotionKind::EnterLoopLeave`]): a wave
//! played with its loop held for as long as asked.
//!
//! A [`GesturePlayer`] is built once from a gesture's model: its loop (a periodic primitive)
//! and its entry and exit (moves played once), each a [`CharacterModel`] of the one skeleton.
//! The timeline for `n` loop cycles is the entry (`D_e` seconds), `n` whole cycles of the loop
//! (`n P`), then the exit (`D_l`). The entry ends where the loop's phase 0 was cut from the
//! clip and the exit starts where its whole cycles ended, so the parts meet; what is left at a
//! junction (the loop's mean cycle against the one take, the parts' own headings) is blended
//! away over [`JUNCTION_SECS`] centred on it: each rotation channel and the root move from
//! the part before to the part after by a smoothstep weight. The root carries on across a
//! junction from where the part before left it.

use crate::error::{RuntimeError, param};
use crate::model::CharacterModel;
use crate::once::{
    check_fps, move_fraction, once_duration_secs, primitive_pose, record_poses, table_pose,
};
use crate::pose::Pose;
use nalgebra::Vector3;
use primo_bvh::Bvh;
use primo_model::{ModelFile, MotionKind, Primitive};

/// How long the blend at each junction of a gesture's parts takes, seconds.
pub const JUNCTION_SECS: f64 = 0.2;
/// Most loop cycles [`GesturePlayer`] plays.
pub const MAX_LOOP_CYCLES: usize = 100_000;

/// A gesture's three parts, ready to play.
#[derive(Debug, Clone)]
pub struct GesturePlayer {
    looped: CharacterModel,
    enter: CharacterModel,
    leave: CharacterModel,
}

/// Scratch of [`GesturePlayer::pose`]: reused, so a frame allocates nothing once it fits.
#[derive(Debug, Clone, Default)]
pub struct GestureScratch {
    angles_rad: Vec<f64>,
    other: Option<Pose>,
    /// Read the parts' baked tables instead of evaluating their primitives (rotations only).
    tables: bool,
}

impl GestureScratch {
    /// Scratch with which [`GesturePlayer::pose`] reads the parts' baked tables (as a crowd
    /// reads a gait's) instead of evaluating the primitives exactly: the rotations within the
    /// tables' interpolation error, at a small part of the cost; the root is not moved (a
    /// layer over a body part reads rotations only, `crate::overlay`).
    pub fn from_tables() -> GestureScratch {
        GestureScratch {
            tables: true,
            ..GestureScratch::default()
        }
    }
}

impl GesturePlayer {
    /// The player of a gesture's model (kind `enter_loop_leave`); an error naming `kind` for
    /// any other.
    pub fn new(file: &ModelFile) -> Result<GesturePlayer, RuntimeError> {
        if file.kind != MotionKind::EnterLoopLeave {
            return Err(param(
                "kind",
                format!(
                    "the model of {} is a {} primitive, not a gesture",
                    file.clip.name,
                    file.kind.as_str()
                ),
            ));
        }
        let part =
            |p: &Option<Box<ModelFile>>, field: &str| -> Result<CharacterModel, RuntimeError> {
                let p = p
                    .as_deref()
                    .ok_or_else(|| param("models", format!("the gesture has no {field}")))?;
                let prim = Primitive::new(p.clone()).map_err(|e| param("models", e.to_string()))?;
                CharacterModel::new(prim)
            };
        let mut looped = file.clone();
        looped.kind = MotionKind::Periodic;
        looped.format_version = primo_model::FORMAT_VERSION_ORDERS;
        looped.enter = None;
        looped.leave = None;
        let prim = Primitive::new(looped).map_err(|e| param("models", e.to_string()))?;
        Ok(GesturePlayer {
            looped: CharacterModel::new(prim)?,
            enter: part(&file.enter, "enter")?,
            leave: part(&file.leave, "leave")?,
        })
    }

    /// The loop's model (its skeleton is the gesture's).
    pub fn looped(&self) -> &CharacterModel {
        &self.looped
    }

    /// The loop's period, seconds.
    pub fn period_secs(&self) -> f64 {
        std::f64::consts::TAU / self.looped.omega_rad_per_sec()
    }

    /// The entry's and the exit's durations, seconds.
    pub fn part_secs(&self) -> Result<(f64, f64), RuntimeError> {
        Ok((
            once_duration_secs(&self.enter)?,
            once_duration_secs(&self.leave)?,
        ))
    }

    /// How long the gesture takes with `loop_cycles` cycles of its loop, seconds.
    pub fn duration_secs(&self, loop_cycles: usize) -> Result<f64, RuntimeError> {
        let (e, l) = self.part_secs()?;
        Ok(e + loop_cycles as f64 * self.period_secs() + l)
    }

    /// The pose at `t_secs` from the gesture's start with `loop_cycles` cycles of its loop
    /// (module docs), into `pose`; before the start the entry's first pose, after the end the
    /// exit's last.
    pub fn pose(
        &self,
        t_secs: f64,
        loop_cycles: usize,
        scratch: &mut GestureScratch,
        pose: &mut Pose,
    ) -> Result<(), RuntimeError> {
        if !t_secs.is_finite() {
            return Err(param("t_secs", format!("must be finite, got {t_secs}")));
        }
        if loop_cycles == 0 || loop_cycles > MAX_LOOP_CYCLES {
            return Err(param(
                "loop_cycles",
                format!("must be 1 to {MAX_LOOP_CYCLES}, got {loop_cycles}"),
            ));
        }
        let (de, _) = self.part_secs()?;
        let looped_secs = loop_cycles as f64 * self.period_secs();
        let junctions = [de, de + looped_secs];
        let half = 0.5 * JUNCTION_SECS;
        let part = if t_secs < junctions[0] {
            0
        } else if t_secs < junctions[1] {
            1
        } else {
            2
        };
        self.part_pose(part, t_secs, loop_cycles, scratch, pose)?;
        // Near a junction: blend with the part on its other side.
        for (k, &at) in junctions.iter().enumerate() {
            let d = t_secs - at;
            if d.abs() >= half {
                continue;
            }
            let other_part = if part == k { k + 1 } else { k };
            let mut other = scratch.other.take().unwrap_or_else(|| pose.clone());
            self.part_pose(other_part, t_secs, loop_cycles, scratch, &mut other)?;
            let x = (d + half) / JUNCTION_SECS;
            let w_after = x * x * (3.0 - 2.0 * x);
            // `pose` is the part before the junction when `part == k`, else the part after;
            // it becomes the blend, in place.
            let w_other = if part == k { w_after } else { 1.0 - w_after };
            for (p, &o) in pose.rotations_rad.iter_mut().zip(&other.rotations_rad) {
                let turn = (o - *p + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                *p += w_other * turn;
            }
            pose.root_position += w_other * (other.root_position - pose.root_position);
            scratch.other = Some(other);
        }
        Ok(())
    }

    /// Part `part` (0 entry, 1 loop, 2 exit) at `t_secs` of the gesture's timeline, its root
    /// carried on from the parts before.
    fn part_pose(
        &self,
        part: usize,
        t_secs: f64,
        loop_cycles: usize,
        scratch: &mut GestureScratch,
        pose: &mut Pose,
    ) -> Result<(), RuntimeError> {
        let (de, dl) = self.part_secs()?;
        let period = self.period_secs();
        let looped_secs = loop_cycles as f64 * period;
        let end_of = |m: &CharacterModel| {
            let r = &m.root;
            Vector3::new(r.stride[0], 0.0, r.stride[1])
        };
        let angles = &mut scratch.angles_rad;
        let (model, phi, root_cycles, carried) = match part {
            0 => {
                let t = t_secs.clamp(0.0, de);
                let omega = self.enter.omega_rad_per_sec();
                (
                    &self.enter,
                    omega * t,
                    move_fraction(t, de),
                    Vector3::zeros(),
                )
            }
            1 => {
                let tau = t_secs - de;
                let omega = self.looped.omega_rad_per_sec();
                (&self.looped, omega * tau, tau / period, end_of(&self.enter))
            }
            _ => {
                let t = (t_secs - de - looped_secs).clamp(0.0, dl);
                let omega = self.leave.omega_rad_per_sec();
                (
                    &self.leave,
                    omega * t,
                    move_fraction(t, dl),
                    end_of(&self.enter) + loop_cycles as f64 * end_of(&self.looped),
                )
            }
        };
        if scratch.tables {
            table_pose(model, phi, angles, pose);
        } else {
            primitive_pose(model, phi, root_cycles, angles, pose);
            pose.root_position += carried;
        }
        Ok(())
    }
}

/// The gesture played with `loop_cycles` cycles of its loop at `fps` frames per second, as a
/// clip of its portable skeleton, its feet planted where they stand ([`crate::plant`]).
pub fn record_gesture(
    player: &GesturePlayer,
    fps: f64,
    loop_cycles: usize,
) -> Result<Bvh, RuntimeError> {
    check_fps(fps)?;
    let duration = player.duration_secs(loop_cycles)?;
    let mut scratch = GestureScratch::default();
    record_poses(player.looped(), fps, duration, |t, pose| {
        player.pose(t, loop_cycles, &mut scratch, pose)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::repository_model;

    /// The small golden model as a gesture: its gait as the loop, and the same primitive as
    /// a move played once over 0.6 of its circle for the entry and the exit.
    fn gesture_file() -> ModelFile {
        let gait = repository_model("tests/golden/model_v1.primo.json");
        let mut file = gait.primitive().file.clone();
        let n = file.root_motion.bob.len();
        file.root_motion.stride_per_cycle = Some([0.0, 0.0]);
        file.root_motion.ground_sway = vec![[0.0, 0.0]; n];
        let mut part = file.clone();
        part.format_version = primo_model::FORMAT_VERSION_ONCE;
        part.kind = MotionKind::Once;
        part.duration_secs = Some(0.6 * part.period_secs);
        file.format_version = primo_model::FORMAT_VERSION_GESTURE;
        file.kind = MotionKind::EnterLoopLeave;
        file.enter = Some(Box::new(part.clone()));
        file.leave = Some(Box::new(part));
        file.validate().unwrap();
        file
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
    fn only_a_gesture_makes_a_player() {
        let gait = repository_model("tests/golden/model_v1.primo.json");
        let e = GesturePlayer::new(&gait.primitive().file)
            .unwrap_err()
            .to_string();
        assert!(e.contains("kind") && e.contains("periodic"), "{e}");
    }

    #[test]
    fn impossible_times_cycles_and_rates_are_refused() {
        let player = GesturePlayer::new(&gesture_file()).unwrap();
        let (mut s, mut p) = (GestureScratch::default(), empty_pose());
        let e = player.pose(f64::NAN, 2, &mut s, &mut p).unwrap_err();
        assert!(e.to_string().contains("t_secs"), "{e}");
        for n in [0, MAX_LOOP_CYCLES + 1] {
            let e = player.pose(0.0, n, &mut s, &mut p).unwrap_err();
            assert!(e.to_string().contains("loop_cycles"), "{e}");
        }
        for fps in [0.0, f64::NAN, 1e9] {
            let e = record_gesture(&player, fps, 2).unwrap_err();
            assert!(e.to_string().contains("fps"), "{e}");
        }
    }

    #[test]
    fn the_tables_give_the_primitives_rotations() {
        let player = GesturePlayer::new(&gesture_file()).unwrap();
        let end = player.duration_secs(2).unwrap();
        let (mut exact, mut tables) = (GestureScratch::default(), GestureScratch::from_tables());
        let (mut a, mut b) = (empty_pose(), empty_pose());
        let mut worst = 0.0f64;
        let mut t = 0.0;
        while t <= end {
            player.pose(t, 2, &mut exact, &mut a).unwrap();
            player.pose(t, 2, &mut tables, &mut b).unwrap();
            assert_eq!(a.rotations_rad.len(), b.rotations_rad.len());
            for (x, y) in a.rotations_rad.iter().zip(&b.rotations_rad) {
                worst = worst.max((x - y).abs());
            }
            t += 0.01;
        }
        // The tables' interpolation error (a tenth of a degree on the golden model).
        assert!(
            worst < 0.1f64.to_radians(),
            "{} degrees apart",
            worst.to_degrees()
        );
        assert!(worst > 0.0, "the tables were not read");
    }

    #[test]
    fn the_timeline_is_entry_loop_exit_and_blends_at_the_junctions() {
        let player = GesturePlayer::new(&gesture_file()).unwrap();
        let (de, dl) = player.part_secs().unwrap();
        let p = player.period_secs();
        assert!((player.duration_secs(3).unwrap() - (de + 3.0 * p + dl)).abs() < 1e-12);
        let (mut s, mut pose) = (GestureScratch::default(), empty_pose());
        let mut at = |t: f64| {
            player.pose(t, 3, &mut s, &mut pose).unwrap();
            pose.clone()
        };
        // Mid-loop: the loop's primitive at its phase (no junction near).
        let t = de + 1.25 * p;
        let got = at(t);
        let mut want = empty_pose();
        primitive_pose(
            player.looped(),
            player.looped().omega_rad_per_sec() * (t - de),
            1.25,
            &mut Vec::new(),
            &mut want,
        );
        assert_eq!(got.rotations_rad, want.rotations_rad);
        // Across a junction the pose changes by small steps, however the parts differ.
        let step = 0.005;
        let mut worst: f64 = 0.0;
        let mut prev = at(de - JUNCTION_SECS);
        let mut u = de - JUNCTION_SECS + step;
        while u < de + JUNCTION_SECS {
            let next = at(u);
            for (a, b) in prev.rotations_rad.iter().zip(&next.rotations_rad) {
                worst = worst.max((a - b).abs());
            }
            prev = next;
            u += step;
        }
        assert!(worst < 0.05, "a jump of {worst} rad at the entry's end");
        // Before the start and after the end: the parts' first and last poses.
        assert_eq!(at(-1.0), at(0.0));
        let end = player.duration_secs(3).unwrap();
        assert_eq!(at(end + 1.0), at(end));
        let clip = record_gesture(&player, 40.0, 3).unwrap();
        assert_eq!(clip.frames(), (end * 40.0).round() as usize + 1);
    }
}
