//! Behaviours in sequence for one character standing in place: standing, moves played once
//! and gestures, chosen by commands through the arbitration ([`crate::arbiter`]), each
//! transition blended, the feet planted ([`crate::plant`]).
//!
//! **What plays.** One behaviour at a time, each an *instance* with its own clock `tau`
//! from when it began:
//!
//! * standing: the standing pose of a gait's model ([`CharacterModel::standing_pose`]);
//! * a move played once: its arc from rest to rest ([`crate::once`]), then its last pose held;
//! * a gesture: its entry, its loop for as long as it stays selected, its exit
//!   ([`GesturePlayer`]).
//!
//! **When it changes.** The commands go through an [`Arbiter`]: a command must lead the
//! active one's by the margin in the filtered command, at most one transition starts per
//! `min_interval_secs`, and none while the playing behaviour cannot be left (a move not yet
//! at its end, a gesture's entry or exit: [`Arbiter::step_holding`]). When the arbiter
//! switches from `A` to `B`: a gesture `A` finishes the loop cycle it is in and plays its
//! exit (to rest, as the actor did); a move or standing ends at once. Then `B` begins.
//!
//! **How it blends.** Every behaviour starts and ends near rest, but not at one rest pose:
//! over `blend_secs` every joint's rotation turns (slerp) from `A`'s last pose to `B`'s
//! first by a smoothstep weight, and the root moves the same way; then `B` plays from its
//! start (its clock starts after the blend: a blend into a motion already under way adds
//! the two, and a joint would turn faster than in either). `B`'s root is
//! carried on from where `A` left it on the ground (its first ground position put on `A`'s
//! last). Then the feet are planted on the blended pose ([`PlantedFeet`], through the legs
//! of the first behaviour's model, every row read back into its pose:
//! [`crate::pose::pose_from_row`]): they stay where they stood through a transition, and a
//! foot the new behaviour's pose puts more than 6 cm away takes a settling step there (two
//! takes rarely stand alike; [`crate::plant::PLANTED_SETTLE_METRES`]).
//!
//! This is a job over the behaviours' immutable runtime models and a command timeline; the
//! crowd does not run it yet (a crowd plays gaits).

use crate::arbiter::{Arbiter, ArbiterEvent, ArbiterParams};
use crate::error::{RuntimeError, param};
use crate::gesture::{GesturePlayer, GestureScratch, MAX_LOOP_CYCLES};
use crate::layer::layer_row;
use crate::model::CharacterModel;
use crate::once::{check_fps, once_duration_secs, once_pose};
use crate::plant::PlantedFeet;
use crate::pose::{Pose, bvh_row};
use primo_bvh::{Bvh, Channel, Motion, Skeleton};

/// Two behaviours' bones are one when they differ by at most this fraction of the longest
/// bone (2 mm on a 90 cm pelvis height; the Bandai takes differ by up to 0.4 mm).
const SAME_BONE_FRACTION: f64 = 2e-3;

/// Most seconds [`record_sequence`] records.
pub const MAX_SEQUENCE_SECS: f64 = 3600.0;

/// What a behaviour of a sequence is.
#[derive(Debug, Clone)]
pub enum SequenceBehaviour {
    /// Standing in a gait's standing pose.
    Stand(CharacterModel),
    /// A move played once.
    Once(CharacterModel),
    /// A gesture that enters, loops and leaves.
    Gesture(Box<GesturePlayer>),
}

impl SequenceBehaviour {
    /// The runtime model whose skeleton and output its poses use.
    fn model(&self) -> &CharacterModel {
        match self {
            SequenceBehaviour::Stand(m) | SequenceBehaviour::Once(m) => m,
            SequenceBehaviour::Gesture(g) => g.looped(),
        }
    }
}

/// A behaviour with its name.
#[derive(Debug, Clone)]
pub struct NamedBehaviour {
    /// The name commands use.
    pub name: String,
    /// What it plays.
    pub behaviour: SequenceBehaviour,
}

/// The name of the standing behaviour of a set with a gait ([`set_behaviours`]).
pub const STAND: &str = "stand";

/// The behaviours of a character set that play in place, for [`record_sequence`]: `stand`
/// (the standing pose of the set's first gait, unless the set has a behaviour of that name;
/// first), then its moves played once and gestures in the set's order; with the names of its
/// gaits, which travel and so do not play in place.
pub fn set_behaviours(
    set: &primo_model::CharacterSet,
) -> Result<(Vec<NamedBehaviour>, Vec<String>), RuntimeError> {
    use primo_model::MotionKind;
    let runtime = |file: &primo_model::ModelFile| -> Result<CharacterModel, RuntimeError> {
        CharacterModel::new(primo_model::Primitive::new(file.clone())?)
    };
    let mut out = Vec::new();
    let mut gaits = Vec::new();
    if set.behaviour(STAND).is_none()
        && let Some(gait) = set.first_gait()
    {
        out.push(NamedBehaviour {
            name: STAND.into(),
            behaviour: SequenceBehaviour::Stand(runtime(&gait.model)?),
        });
    }
    for b in &set.behaviours {
        let behaviour = match b.model.kind {
            MotionKind::Periodic if b.name == STAND => SequenceBehaviour::Stand(runtime(&b.model)?),
            MotionKind::Periodic => {
                gaits.push(b.name.clone());
                continue;
            }
            MotionKind::Once => SequenceBehaviour::Once(runtime(&b.model)?),
            MotionKind::EnterLoopLeave => {
                SequenceBehaviour::Gesture(Box::new(GesturePlayer::new(&b.model)?))
            }
        };
        out.push(NamedBehaviour {
            name: b.name.clone(),
            behaviour,
        });
    }
    Ok((out, gaits))
}

/// A command: from `at_secs` on, play behaviour `behaviour` (an index into the behaviours).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// When it is given, seconds from the start.
    pub at_secs: f64,
    /// The behaviour asked for.
    pub behaviour: usize,
}

/// What happened in a sequence, for reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SequenceTransition {
    /// The behaviour left.
    pub from: usize,
    /// The behaviour that followed.
    pub to: usize,
    /// When the arbiter chose `to`, seconds.
    pub chosen_secs: f64,
    /// When `to` began playing (after `from` finished), seconds.
    pub began_secs: f64,
}

/// A sequence recorded: the clip and its transitions.
#[derive(Debug, Clone)]
pub struct RecordedSequence {
    /// The character's clip, on the behaviours' portable skeleton.
    pub clip: Bvh,
    /// Every transition, in order.
    pub transitions: Vec<SequenceTransition>,
    /// The arbiter's behaviour weights at every frame (one row of `behaviours` values each).
    pub weights: Vec<f64>,
}

/// One behaviour playing.
struct Instance {
    behaviour: usize,
    /// When it began, seconds.
    began_secs: f64,
    /// A gesture's loop cycles once it has been told to leave (`None`: loop on).
    loop_cycles: Option<usize>,
    /// Added to the root's ground position (x, z) so it carries on from the instance before.
    ground_offset: [f64; 2],
    /// The row the instance before ended on, blended out over `blend_secs`.
    from_row: Option<Vec<f64>>,
    /// How long the behaviour holds its first pose while the blend turns to it, seconds.
    held_secs: f64,
}

impl Instance {
    /// The behaviour's own clock at `t`: from when it began, less the blend it is held at
    /// its first pose for (negative during it).
    fn clock(&self, t: f64) -> f64 {
        t - self.began_secs - self.held_secs
    }
}

/// Check the behaviours: at least one, names unique and non-empty, all on the skeleton of
/// behaviour `start` (checked to be one).
fn check_behaviours(behaviours: &[NamedBehaviour], start: usize) -> Result<(), RuntimeError> {
    if behaviours.is_empty() {
        return Err(param("behaviours", "none given"));
    }
    let Some(first) = behaviours.get(start) else {
        return Err(param(
            "start",
            format!("is behaviour {start}; there are {}", behaviours.len()),
        ));
    };
    let skeleton = first.behaviour.model().bind_skeleton();
    for (i, b) in behaviours.iter().enumerate() {
        if b.name.is_empty() || behaviours[..i].iter().any(|o| o.name == b.name) {
            return Err(param(
                "behaviours",
                format!("name `{}` is empty or given twice", b.name),
            ));
        }
        if rebase(b.behaviour.model().bind_skeleton(), skeleton).is_none() {
            return Err(param(
                "behaviours",
                format!(
                    "`{}` is on another skeleton than `{}` (joints, channels or bones differ)",
                    b.name, first.name
                ),
            ));
        }
    }
    Ok(())
}

/// How a row of the portable skeleton `from` is written on `to`: `None` when they differ in
/// joints, parents, channels or any bone (end sites aside) but the root's children (`Some(None)`: rows are
/// the same; `Some(Some((joint, delta)))`: the one child of a root with position channels
/// whose OFFSET differs, by `delta = from - to`). Portable skeletons of different takes of
/// one actor differ only there: the moving pelvis's rest OFFSET is its take's mean height
/// (`primo_bvh::PortableLayout::of_clip`).
fn rebase(from: &Skeleton, to: &Skeleton) -> Option<Option<(usize, nalgebra::Vector3<f64>)>> {
    if from.joints.len() != to.joints.len() {
        return None;
    }
    // Bones may differ by a fraction of a millimetre: takes of one rig store the static
    // position channels of their joints, which become the portable skeleton's bones.
    let longest = to
        .joints
        .iter()
        .map(|j| j.offset.norm())
        .fold(0.0f64, f64::max);
    let tolerance = SAME_BONE_FRACTION * longest;
    let mut moved = None;
    for (j, (x, y)) in from.joints.iter().zip(&to.joints).enumerate() {
        // End sites do not move anything (takes of one rig write them differently).
        if x.name != y.name || x.parent != y.parent || x.channels != y.channels {
            return None;
        }
        let delta = x.offset - y.offset;
        if delta.norm() <= tolerance {
            continue;
        }
        let under_moving_root = x.parent.is_some_and(|p| {
            p == 0
                && from.joints[0]
                    .channels
                    .iter()
                    .any(|c| matches!(c, Channel::Position(_)))
        });
        if !under_moving_root || moved.is_some() {
            return None;
        }
        moved = Some((j, delta));
    }
    Some(moved)
}

/// `row` of a skeleton whose root's child differs by `delta` (from [`rebase`]) rewritten so
/// every joint stays where it was on the other skeleton: the root moves by `R_root delta`.
fn rebase_row(skeleton: &Skeleton, delta: nalgebra::Vector3<f64>, row: &mut [f64]) {
    let Some(root) = skeleton.joints.first() else {
        return;
    };
    let rotation = primo_bvh::channel_rotation(root.channels.iter().enumerate().filter_map(
        |(k, c)| match c {
            Channel::Rotation(axis) => Some((*axis, row[root.first_channel + k].to_radians())),
            Channel::Position(_) => None,
        },
    ));
    let shift = rotation * delta;
    for (k, c) in root.channels.iter().enumerate() {
        if let Channel::Position(axis) = c {
            row[root.first_channel + k] += shift[axis.index()];
        }
    }
}

/// Check the commands: times finite, >= 0 and in order; behaviours in range.
fn check_commands(commands: &[Command], behaviours: usize) -> Result<(), RuntimeError> {
    let mut last = 0.0;
    for (i, c) in commands.iter().enumerate() {
        if !(c.at_secs.is_finite() && c.at_secs >= last) {
            return Err(param(
                "commands",
                format!(
                    "command {i} is at {} s: times must be finite, >= 0 and in order",
                    c.at_secs
                ),
            ));
        }
        if c.behaviour >= behaviours {
            return Err(param(
                "commands",
                format!(
                    "command {i} asks for behaviour {}; there are {behaviours}",
                    c.behaviour
                ),
            ));
        }
        last = c.at_secs;
    }
    Ok(())
}

/// The sequence of `behaviours` that `commands` ask for (module docs), from rest on
/// `start`, for `seconds` at `fps`, transitions chosen by an arbiter of `arbiter` and
/// blended over `blend_secs` (0 to 10).
pub fn record_sequence(
    behaviours: &[NamedBehaviour],
    commands: &[Command],
    start: usize,
    seconds: f64,
    fps: f64,
    arbiter: ArbiterParams,
    blend_secs: f64,
) -> Result<RecordedSequence, RuntimeError> {
    check_behaviours(behaviours, start)?;
    check_commands(commands, behaviours.len())?;
    check_fps(fps)?;
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= MAX_SEQUENCE_SECS) {
        return Err(param(
            "seconds",
            format!("must be in (0, {MAX_SEQUENCE_SECS}], got {seconds}"),
        ));
    }
    if !(blend_secs.is_finite() && (0.0..=10.0).contains(&blend_secs)) {
        return Err(param(
            "blend_secs",
            format!("must be between 0 and 10, got {blend_secs}"),
        ));
    }
    let mut arb = Arbiter::new(arbiter, behaviours.len(), start)?;
    let carrier = behaviours[start].behaviour.model();
    let skeleton = carrier.bind_skeleton().clone();
    let channels = skeleton.channel_count();
    let root_xz = root_ground_channels(&skeleton);
    let frame_time_secs = 1.0 / fps;
    let frames = (seconds * fps).round() as usize + 1;
    let mut player = Player {
        behaviours,
        scratch: GestureScratch::default(),
        angles: Vec::new(),
        pose: Pose {
            model: 0,
            rotations_rad: Vec::new(),
            root_position: nalgebra::Vector3::zeros(),
            heading_rad: 0.0,
        },
        row: Vec::with_capacity(channels),
        blended: vec![0.0; channels],
        mask: vec![true; skeleton.joints.len()],
        root_xz,
        blend_secs,
        rebases: behaviours
            .iter()
            .map(|b| rebase(b.behaviour.model().bind_skeleton(), &skeleton).flatten())
            .collect(),
        skeleton: skeleton.clone(),
        carrier,
        carrier_pose: carrier.standing_pose(),
        feet: PlantedFeet::new(carrier, frame_time_secs)?.with_settling_steps(carrier),
        planted: Vec::with_capacity(channels),
    };
    let mut current = player.begin(start, 0.0, None)?;
    let mut pending: Option<(usize, f64)> = None;
    let mut values = Vec::with_capacity(frames * channels);
    let mut weights = Vec::with_capacity(frames * behaviours.len());
    let mut transitions = Vec::new();
    let mut last_row: Vec<f64> = Vec::new();
    for f in 0..frames {
        let t = f as f64 * frame_time_secs;
        let command = commands
            .iter()
            .rev()
            .find(|c| c.at_secs <= t)
            .map_or(start, |c| c.behaviour);
        let busy = pending.is_some() || player.busy(&current, t)?;
        if f > 0
            && let Some(ArbiterEvent::Started { from, to }) =
                arb.step_holding(command, frame_time_secs, busy)?
        {
            debug_assert_eq!(from, current.behaviour);
            player.leave(&mut current, t)?;
            pending = Some((to, t));
        }
        if let Some((to, chosen)) = pending
            && player.ended(&current, t)?
        {
            transitions.push(SequenceTransition {
                from: current.behaviour,
                to,
                chosen_secs: chosen,
                began_secs: t,
            });
            current = player.begin(to, t, Some(&last_row))?;
            pending = None;
        }
        player.row_at(&current, t)?;
        last_row.clone_from(&player.row);
        player.plant()?;
        values.extend_from_slice(&player.planted);
        weights.extend_from_slice(arb.weights());
    }
    Ok(RecordedSequence {
        clip: Bvh {
            skeleton,
            motion: Motion {
                frame_time_secs,
                channels,
                values,
            },
            warnings: Vec::new(),
            unit: carrier.unit(),
        },
        transitions,
        weights,
    })
}

/// The root joint's X and Z position channels in a portable skeleton's row.
fn root_ground_channels(skeleton: &Skeleton) -> Option<[usize; 2]> {
    let root = skeleton.joints.first()?;
    let at = |axis: primo_bvh::Axis| {
        root.channels
            .iter()
            .position(|c| *c == Channel::Position(axis))
            .map(|k| root.first_channel + k)
    };
    Some([at(primo_bvh::Axis::X)?, at(primo_bvh::Axis::Z)?])
}

/// The sequence's scratch and fixed inputs.
struct Player<'a> {
    behaviours: &'a [NamedBehaviour],
    scratch: GestureScratch,
    angles: Vec<f64>,
    pose: Pose,
    row: Vec<f64>,
    blended: Vec<f64>,
    mask: Vec<bool>,
    root_xz: Option<[usize; 2]>,
    blend_secs: f64,
    /// Per behaviour, how its rows are written on the sequence's skeleton ([`rebase`]).
    rebases: Vec<Option<(usize, nalgebra::Vector3<f64>)>>,
    /// The sequence's skeleton (the starting behaviour's portable skeleton).
    skeleton: Skeleton,
    /// The model whose legs plant the feet (the starting behaviour's) and its pose.
    carrier: &'a CharacterModel,
    carrier_pose: Pose,
    feet: PlantedFeet,
    /// This frame's row with its feet planted.
    planted: Vec<f64>,
}

impl Player<'_> {
    /// Behaviour `b` beginning at `t`, carried on from `from_row` (the row the one before
    /// ended on).
    fn begin(
        &mut self,
        b: usize,
        t: f64,
        from_row: Option<&Vec<f64>>,
    ) -> Result<Instance, RuntimeError> {
        let mut inst = Instance {
            behaviour: b,
            began_secs: t,
            loop_cycles: None,
            ground_offset: [0.0; 2],
            from_row: from_row.filter(|r| !r.is_empty()).cloned(),
            held_secs: 0.0,
        };
        if inst.from_row.is_some() {
            inst.held_secs = self.blend_secs;
        }
        // The root carried on: this behaviour's first ground position put on the last row's.
        if let (Some(prev), Some([x, z])) = (&inst.from_row, self.root_xz) {
            self.pose_at(&inst, t)?;
            self.output_row(b);
            inst.ground_offset = [prev[x] - self.row[x], prev[z] - self.row[z]];
        }
        Ok(inst)
    }

    /// `self.pose` of behaviour `b` as a row of the sequence's skeleton into `self.row`.
    fn output_row(&mut self, b: usize) {
        let model = self.behaviours[b].behaviour.model();
        bvh_row(model, &self.pose, &mut self.row);
        if let Some((_, delta)) = self.rebases[b] {
            rebase_row(model.bind_skeleton(), delta, &mut self.row);
        }
    }

    /// `self.row` (the sequence's row this frame, before its feet are planted) with the
    /// feet planted, into `self.planted`: read into the carrier's pose, the carrier's feet
    /// held ([`PlantedFeet`]), written back.
    fn plant(&mut self) -> Result<(), RuntimeError> {
        crate::pose::pose_from_row(self.carrier, &self.row, &mut self.carrier_pose)?;
        self.feet.apply(self.carrier, &mut self.carrier_pose)?;
        bvh_row(self.carrier, &self.carrier_pose, &mut self.planted);
        Ok(())
    }

    /// The pose of `inst` at `t` into `self.pose` (feet not planted).
    fn pose_at(&mut self, inst: &Instance, t: f64) -> Result<(), RuntimeError> {
        let tau = inst.clock(t).max(0.0);
        match &self.behaviours[inst.behaviour].behaviour {
            SequenceBehaviour::Stand(m) => {
                // Into the pose's own buffers: no allocation per frame.
                let stand = m.standing_pose_ref();
                self.pose.rotations_rad.clone_from(stand.0);
                self.pose.root_position = stand.1;
                self.pose.heading_rad = 0.0;
                Ok(())
            }
            SequenceBehaviour::Once(m) => once_pose(m, tau, &mut self.angles, &mut self.pose),
            SequenceBehaviour::Gesture(g) => g.pose(
                tau,
                inst.loop_cycles.unwrap_or(MAX_LOOP_CYCLES),
                &mut self.scratch,
                &mut self.pose,
            ),
        }
    }

    /// Whether `inst` cannot be left at `t`: a move before its end, a gesture outside its
    /// loop (its entry, or its exit once told to leave).
    fn busy(&self, inst: &Instance, t: f64) -> Result<bool, RuntimeError> {
        let tau = inst.clock(t);
        Ok(match &self.behaviours[inst.behaviour].behaviour {
            SequenceBehaviour::Stand(_) => false,
            SequenceBehaviour::Once(m) => tau < once_duration_secs(m)?,
            SequenceBehaviour::Gesture(g) => {
                let (entry, _) = g.part_secs()?;
                tau < entry || inst.loop_cycles.is_some()
            }
        })
    }

    /// `inst` told to leave at `t`: a gesture finishes the loop cycle it is in, then exits.
    fn leave(&self, inst: &mut Instance, t: f64) -> Result<(), RuntimeError> {
        if let SequenceBehaviour::Gesture(g) = &self.behaviours[inst.behaviour].behaviour {
            let (entry, _) = g.part_secs()?;
            let looped = (inst.clock(t) - entry).max(0.0);
            let cycles = (looped / g.period_secs()).ceil() as usize;
            inst.loop_cycles = Some(cycles.clamp(1, MAX_LOOP_CYCLES));
        }
        Ok(())
    }

    /// Whether `inst` (told to leave) has finished at `t`.
    fn ended(&self, inst: &Instance, t: f64) -> Result<bool, RuntimeError> {
        let tau = inst.clock(t);
        Ok(match &self.behaviours[inst.behaviour].behaviour {
            SequenceBehaviour::Stand(_) => true,
            SequenceBehaviour::Once(m) => tau >= once_duration_secs(m)?,
            SequenceBehaviour::Gesture(g) => match inst.loop_cycles {
                Some(n) => tau >= g.duration_secs(n)?,
                None => false,
            },
        })
    }

    /// The row of `inst` at `t` into `self.row`: its pose on the sequence's skeleton, root
    /// carried on, blended from the row before over the blend (feet not planted).
    fn row_at(&mut self, inst: &Instance, t: f64) -> Result<(), RuntimeError> {
        self.pose_at(inst, t)?;
        self.output_row(inst.behaviour);
        if let Some([x, z]) = self.root_xz {
            self.row[x] += inst.ground_offset[0];
            self.row[z] += inst.ground_offset[1];
        }
        let tau = t - inst.began_secs;
        if let Some(from) = &inst.from_row
            && tau < self.blend_secs
        {
            let u = tau / self.blend_secs;
            let keep = 1.0 - u * u * (3.0 - 2.0 * u);
            let skeleton = &self.skeleton;
            layer_row(
                skeleton,
                &self.row,
                skeleton,
                from,
                &self.mask,
                keep,
                &mut self.blended,
            )?;
            // Positions (the root's) move by the same weight.
            for joint in &skeleton.joints {
                for (k, c) in joint.channels.iter().enumerate() {
                    if matches!(c, Channel::Position(_)) {
                        let i = joint.first_channel + k;
                        self.blended[i] = self.row[i] + keep * (from[i] - self.row[i]);
                    }
                }
            }
            self.row.copy_from_slice(&self.blended);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::repository_model;

    /// The bundled walk's standing pose, and the golden move played once over 0.6 of its
    /// circle (as in `crate::once`'s tests) on the same skeleton.
    fn behaviours() -> Vec<NamedBehaviour> {
        let walk = repository_model("data/sample_walk.primo.json");
        let once = crate::model::repository_move("data/sample_walk.primo.json");
        vec![
            NamedBehaviour {
                name: "stand".into(),
                behaviour: SequenceBehaviour::Stand(walk),
            },
            NamedBehaviour {
                name: "move".into(),
                behaviour: SequenceBehaviour::Once(once),
            },
        ]
    }

    fn command(at_secs: f64, behaviour: usize) -> Command {
        Command { at_secs, behaviour }
    }

    #[test]
    fn impossible_inputs_are_refused_naming_them() {
        let b = behaviours();
        let p = ArbiterParams::default();
        let cases: Vec<(Result<RecordedSequence, RuntimeError>, &str)> = vec![
            (
                record_sequence(&[], &[], 0, 1.0, 30.0, p, 0.3),
                "behaviours",
            ),
            (
                record_sequence(&b, &[command(1.0, 2)], 0, 1.0, 30.0, p, 0.3),
                "commands",
            ),
            (
                record_sequence(
                    &b,
                    &[command(1.0, 1), command(0.5, 0)],
                    0,
                    1.0,
                    30.0,
                    p,
                    0.3,
                ),
                "commands",
            ),
            (
                record_sequence(&b, &[command(f64::NAN, 1)], 0, 1.0, 30.0, p, 0.3),
                "commands",
            ),
            (record_sequence(&b, &[], 2, 1.0, 30.0, p, 0.3), "start"),
            (record_sequence(&b, &[], 0, 0.0, 30.0, p, 0.3), "seconds"),
            (record_sequence(&b, &[], 0, 1.0, 0.0, p, 0.3), "fps"),
            (
                record_sequence(&b, &[], 0, 1.0, 30.0, p, -1.0),
                "blend_secs",
            ),
            (
                record_sequence(
                    &b,
                    &[],
                    0,
                    1.0,
                    30.0,
                    ArbiterParams { margin: 2.0, ..p },
                    0.3,
                ),
                "margin",
            ),
        ];
        for (r, name) in cases {
            let e = r.unwrap_err().to_string();
            assert!(e.contains(name), "{name}: {e}");
        }
        let mut twice = behaviours();
        twice[1].name = "stand".into();
        let e = record_sequence(&twice, &[], 0, 1.0, 30.0, p, 0.3)
            .unwrap_err()
            .to_string();
        assert!(e.contains("twice"), "{e}");
    }

    #[test]
    fn a_move_plays_whole_and_commands_during_it_wait() {
        let b = behaviours();
        let fps = 60.0;
        let duration = match &b[1].behaviour {
            SequenceBehaviour::Once(m) => once_duration_secs(m).unwrap(),
            _ => unreachable!(),
        };
        // The move asked for at 0.5 s, standing asked for again 0.1 s after it starts.
        let commands = [command(0.5, 1), command(0.9, 0)];
        let r = record_sequence(&b, &commands, 0, 4.0, fps, ArbiterParams::default(), 0.3).unwrap();
        assert_eq!(r.clip.frames(), (4.0 * fps) as usize + 1);
        assert_eq!(r.transitions.len(), 2, "{:?}", r.transitions);
        let (go, back) = (r.transitions[0], r.transitions[1]);
        assert_eq!((go.from, go.to, back.from, back.to), (0, 1, 1, 0));
        // Chosen after the arbiter's latency, begun at once (standing can be left).
        assert!(go.chosen_secs > 0.5 && go.chosen_secs < 0.5 + 0.5, "{go:?}");
        assert_eq!(go.began_secs, go.chosen_secs);
        // The move is not cut: standing begins only once it has played whole.
        assert!(
            back.began_secs >= go.began_secs + duration - 1.0 / fps,
            "{back:?} after {go:?} ({duration} s)"
        );
        // Weights sum to 1 every frame.
        for w in r.weights.chunks_exact(2) {
            assert!((w[0] + w[1] - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn no_channel_jumps_at_a_transition() {
        let b = behaviours();
        let fps = 60.0;
        let run = |blend_secs: f64| {
            record_sequence(
                &b,
                &[command(0.2, 1), command(1.0, 0)],
                0,
                3.0,
                fps,
                ArbiterParams::default(),
                blend_secs,
            )
            .unwrap()
        };
        let (r, cut) = (run(0.3), run(0.0));
        assert_eq!(r.transitions.len(), 2, "{:?}", r.transitions);
        // The largest turn of a joint in a frame, over the whole clip, against the move alone
        // played at the same rate; the legs' joints left out (the foot lock bends them, and
        // this move is a walk's arc played in place: its feet step and are held).
        let model = b[1].behaviour.model();
        let legs: Vec<usize> = model.legs.iter().flat_map(|l| l.chain.clone()).collect();
        let largest = |clip: &Bvh| {
            let mut upper = clip.clone();
            for f in 0..upper.frames() {
                let n = upper.motion.channels;
                let row = &mut upper.motion.values[f * n..(f + 1) * n];
                for &j in &legs {
                    let joint = &clip.skeleton.joints[j];
                    for v in
                        &mut row[joint.first_channel..joint.first_channel + joint.channels.len()]
                    {
                        *v = 0.0;
                    }
                }
            }
            primo_test_support::feet::largest_turn_deg(&upper)
        };
        let alone = match &b[1].behaviour {
            SequenceBehaviour::Once(m) => crate::once::record_once(m, fps, 0.0).unwrap(),
            _ => unreachable!(),
        };
        let (seq, own) = (largest(&r.clip), largest(&alone));
        // Issue 29 item 7: no joint turns faster in a frame than in either behaviour alone
        // (standing does not move at all).
        // (1e-9: the rows are read back into poses and written again.)
        assert!(seq <= own + 1e-9, "{seq} degrees a frame against {own}");
        // Without the blend the move's first pose (a walk's, far from standing) is a jump.
        let jump = largest(&cut.clip);
        assert!(jump > 2.0 * own, "{jump} against {own}");
        eprintln!("largest turn a frame: {seq:.2} blended, {jump:.2} cut, {own:.2} alone");
    }
}
