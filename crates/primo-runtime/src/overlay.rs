//! Gestures over a crowd's characters by body part: a walker (or a standing character) waves
//! with its arms while its legs, pelvis and root go on as the crowd moves them.
//!
//! A crowd is given named *overlays*, gestures ([`GesturePlayer`]) or moves played once, of
//! its models' skeleton ([`crate::Crowd::add_overlay`]); [`crate::Crowd::play`] starts one on
//! a character. Each frame after the crowd's stages, a playing character's arms ([`crate::layer::arm_joints`]
//! of its model) for a gesture, its upper body (every joint but the legs, the pelvis and
//! what is above it) for a move played once (a bow bends the spine and neck), take the
//! overlay's local rotations by the three-part timeline of
//! [`crate::layer::layer_clips`]: over `blend_secs` they turn (slerp) from the gait's to the
//! overlay's first pose, held; the overlay plays (a gesture's loop for as many cycles as
//! asked); over `blend_secs` they turn from its last pose back to the gait's. Every other
//! joint, the root and the feet are the crowd's, untouched. A move played once by a character
//! that stands (gait level 0: stopped by navigation or `ControlInput::stand`) takes its whole
//! body: the legs and the pelvis turn to the move's too, the pelvis moves by the move's root
//! track from its first frame (turned by the heading), and [`PlantedFeet`] bends the legs to
//! hold the feet where the crowd held them (a bow bends at the hips, as its actor did). The
//! whole body's share ramps over `blend_secs`: up while the character stands, down if it
//! starts to walk during the move (the feet are then the crowd's walking feet, blended from the
//! move's legs over the ramp: they may slide for that time). The planted feet are made on a
//! character's first such play (the one allocation of a step). Each arm joint's local rotation is
//! slerped as a quaternion, read and written in each model's own Euler order: models learned
//! in other orders layer alike.
//!
//! The overlay's rotations come from its parts' baked tables, as a crowd reads a gait's
//! (`GestureScratch::from_tables`); a crowd where every tenth character gestures is measured
//! in BENCHMARKS.md.

use crate::error::{RuntimeError, param};
use crate::footlock::GroundMove;
use crate::gesture::{GesturePlayer, GestureScratch, MAX_LOOP_CYCLES};
use crate::heading::rotate_xz;
use crate::layer::slerp;
use crate::locomotion::Locomotion;
use crate::model::CharacterModel;
use crate::once::{move_fraction, once_duration_secs, table_pose};
use crate::plant::PlantedFeet;
use crate::pose::{Pose, bvh_row, joint_rotation, set_joint_rotation};
use primo_bvh::{Bvh, Motion};
use primo_model::{ModelFile, MotionKind, Primitive};
use std::sync::Arc;

/// What an overlay plays.
#[derive(Debug, Clone)]
enum Clip {
    Gesture(Arc<GesturePlayer>),
    Once(Arc<CharacterModel>),
}

impl Clip {
    fn model(&self) -> &CharacterModel {
        match self {
            Clip::Gesture(g) => g.looped(),
            Clip::Once(m) => m,
        }
    }
}

/// One character's overlay under way.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Playing {
    overlay: usize,
    started_secs: f64,
    loop_cycles: usize,
    /// How long the overlay itself takes (without the blends), seconds.
    duration_secs: f64,
    /// A move played once: how far the whole body (legs, pelvis, root) takes part, 0..1 on
    /// a ramp of `blend_secs` up while the character stands and down while it walks.
    whole_body: f64,
}

/// The overlays given to a crowd: what every character's play reads (module docs).
#[derive(Debug, Clone, Default)]
struct Library {
    names: Vec<String>,
    clips: Vec<Clip>,
    /// Per crowd model: its arms, and its upper body (everything but the legs, the pelvis
    /// and the joints above it).
    masks: Vec<Vec<bool>>,
    upper: Vec<Vec<bool>>,
    blend_secs: f64,
}

/// One character's overlay state: what it plays, what it plays next, and the feet held
/// while a move played once bends its whole body (made on its first such play) with
/// whether they are under way (reset when it stops standing).
#[derive(Debug, Clone, Default)]
struct Slot {
    playing: Option<Playing>,
    next: Option<(usize, f64)>,
    planted: Option<PlantedFeet>,
    planting: bool,
}

/// A crowd's overlays and which character plays which (module docs).
#[derive(Debug, Clone, Default)]
pub(crate) struct Overlays {
    lib: Library,
    /// Per character.
    slots: Vec<Slot>,
    /// Scratch of each chunk of characters layered at once (one without `parallel`).
    scratch: Vec<Scratch>,
}

/// Characters a thread layers at once.
#[cfg(feature = "parallel")]
const CHUNK: usize = 512;

#[derive(Debug, Clone)]
struct Scratch {
    gesture: GestureScratch,
    angles: Vec<f64>,
    pose: Option<Pose>,
}

impl Default for Scratch {
    fn default() -> Scratch {
        Scratch {
            gesture: GestureScratch::from_tables(),
            angles: Vec::new(),
            pose: None,
        }
    }
}

/// The name of the behaviour "the crowd's gait alone" in commands ([`crate::commands`]).
pub const GAIT_COMMAND: &str = "gait";

/// The default blend of an overlay in and out, seconds (`primo play --over`'s).
pub const OVERLAY_BLEND_SECS: f64 = 0.4;

impl Library {
    /// A play of `overlay` from `now_secs`, a gesture's loop held for `hold_secs`.
    fn begin(
        &self,
        overlay: usize,
        hold_secs: f64,
        now_secs: f64,
    ) -> Result<Playing, RuntimeError> {
        let (loop_cycles, duration_secs) = match &self.clips[overlay] {
            Clip::Gesture(g) => {
                let n = ((hold_secs / g.period_secs()).round() as usize).clamp(1, MAX_LOOP_CYCLES);
                (n, g.duration_secs(n)?)
            }
            Clip::Once(m) => (1, once_duration_secs(m)?),
        };
        Ok(Playing {
            overlay,
            started_secs: now_secs,
            loop_cycles,
            duration_secs,
            // Ramps up from the first frame while the character stands (`apply_one`).
            whole_body: 0.0,
        })
    }
}

impl Overlays {
    /// Overlays for `characters` characters of `models`, none given yet.
    pub(crate) fn new(characters: usize) -> Overlays {
        Overlays {
            lib: Library {
                blend_secs: OVERLAY_BLEND_SECS,
                ..Library::default()
            },
            slots: vec![Slot::default(); characters],
            scratch: vec![Scratch::default()],
        }
    }

    /// The overlays' names.
    pub(crate) fn names(&self) -> &[String] {
        &self.lib.names
    }

    /// Whether overlay `name` is a gesture (`Some(false)`: a move played once).
    pub(crate) fn is_gesture(&self, name: &str) -> Option<bool> {
        let k = self.lib.names.iter().position(|n| n == name)?;
        Some(matches!(self.lib.clips[k], Clip::Gesture(_)))
    }

    /// Character `i`'s held feet moved with it (a teleport).
    pub(crate) fn moved(&mut self, i: usize, m: &GroundMove) {
        if let Some(feet) = self.slots.get_mut(i).and_then(|s| s.planted.as_mut()) {
            feet.moved(m);
        }
    }

    /// A character joined at index `at`, playing nothing.
    pub(crate) fn insert_character(&mut self, at: usize) {
        self.slots.insert(at, Slot::default());
    }

    /// Character `i` left (with whatever it played).
    pub(crate) fn remove_character(&mut self, i: usize) {
        self.slots.remove(i);
    }

    /// Whether any character plays an overlay.
    pub(crate) fn any(&self) -> bool {
        self.slots.iter().any(|s| s.playing.is_some())
    }

    /// Add the overlay `name` from `file` (a gesture or a move played once of the crowd's
    /// skeleton: same joints and parents as every model's output skeleton). The crowd's
    /// models' arms are found on the first overlay.
    pub(crate) fn add(
        &mut self,
        models: &[Arc<CharacterModel>],
        name: &str,
        file: &ModelFile,
    ) -> Result<(), RuntimeError> {
        if name.is_empty() || self.lib.names.iter().any(|n| n == name) {
            return Err(param(
                "name",
                format!("overlay `{name}` is empty or given twice"),
            ));
        }
        let clip = match file.kind {
            MotionKind::EnterLoopLeave => Clip::Gesture(Arc::new(GesturePlayer::new(file)?)),
            MotionKind::Once => Clip::Once(Arc::new(CharacterModel::new(Primitive::new(
                file.clone(),
            )?)?)),
            MotionKind::Periodic => {
                return Err(param(
                    "kind",
                    format!(
                        "`{name}` is a gait: a gait cannot be played over a gait (give it as a crowd model)"
                    ),
                ));
            }
        };
        let over = clip.model().bind_skeleton();
        for m in models {
            let base = m.bind_skeleton();
            let over_joints = &clip.model().joints;
            let same = base.joints.len() == over.joints.len()
                && base
                    .joints
                    .iter()
                    .zip(&over.joints)
                    .all(|(a, b)| a.name == b.name && a.parent == b.parent)
                && m.joints.len() == over_joints.len()
                && m.joints
                    .iter()
                    .zip(over_joints)
                    .all(|(a, b)| a.name == b.name);
            if !same {
                return Err(param(
                    "skeleton",
                    format!(
                        "`{name}` is on another skeleton than the crowd's model of {} (joint names or parents differ)",
                        m.primitive().file.clip.name
                    ),
                ));
            }
        }
        if self.lib.masks.is_empty() {
            self.lib.masks = models
                .iter()
                .map(|m| arm_mask(m))
                .collect::<Result<_, _>>()?;
            self.lib.upper = models.iter().map(|m| upper_body_mask(m)).collect();
        }
        self.lib.names.push(name.to_string());
        self.lib.clips.push(clip);
        Ok(())
    }

    /// Character `character` plays overlay `name` from `now_secs`, a gesture's loop held for
    /// `hold_secs` (whole cycles, at least one); after the one it plays, if any.
    pub(crate) fn play(
        &mut self,
        character: usize,
        name: &str,
        hold_secs: f64,
        now_secs: f64,
    ) -> Result<(), RuntimeError> {
        if character >= self.slots.len() {
            return Err(param(
                "character",
                format!("{character} of {}", self.slots.len()),
            ));
        }
        if !(hold_secs.is_finite() && (0.0..=3600.0).contains(&hold_secs)) {
            return Err(param(
                "hold_secs",
                format!("must be between 0 and 3600, got {hold_secs}"),
            ));
        }
        let Some(overlay) = self.lib.names.iter().position(|n| n == name) else {
            return Err(param(
                "name",
                format!(
                    "no overlay `{name}`; there are {}",
                    if self.lib.names.is_empty() {
                        "none".to_string()
                    } else {
                        self.lib.names.join(", ")
                    }
                ),
            ));
        };
        self.start(character, overlay, hold_secs, now_secs)
    }

    /// [`Overlays::play`] of the overlay with index `overlay` (checked by the caller, as
    /// `character` and `hold_secs` are).
    pub(crate) fn start(
        &mut self,
        character: usize,
        overlay: usize,
        hold_secs: f64,
        now_secs: f64,
    ) -> Result<(), RuntimeError> {
        let playing = self.lib.begin(overlay, hold_secs, now_secs)?;
        let slot = &mut self.slots[character];
        if slot.playing.is_some() {
            slot.next = Some((overlay, hold_secs));
        } else {
            slot.playing = Some(playing);
            slot.planting = false;
        }
        Ok(())
    }

    /// Whether what character `i` plays may be left now: nothing plays, or a gesture is in
    /// its loop (a move plays whole; a gesture's blend in, entry, exit and blend out finish).
    pub(crate) fn can_leave(&self, i: usize, now_secs: f64) -> bool {
        let Some(p) = self.slots.get(i).and_then(|s| s.playing) else {
            return true;
        };
        let Clip::Gesture(g) = &self.lib.clips[p.overlay] else {
            return false;
        };
        let Ok((entry, leave)) = g.part_secs() else {
            return false;
        };
        let t = now_secs - p.started_secs - self.lib.blend_secs;
        t >= entry && t < p.duration_secs - leave
    }

    /// Character `i`'s gesture leaves its loop at the end of the cycle it is in (at least one
    /// cycle) and exits; what it would play next is dropped. A move plays on to its end.
    pub(crate) fn release(&mut self, i: usize, now_secs: f64) -> Result<(), RuntimeError> {
        let Some(slot) = self.slots.get_mut(i) else {
            return Ok(());
        };
        slot.next = None;
        let Some(mut p) = slot.playing else {
            return Ok(());
        };
        let Clip::Gesture(g) = &self.lib.clips[p.overlay] else {
            return Ok(());
        };
        let (entry, _) = g.part_secs()?;
        let in_loop = now_secs - p.started_secs - self.lib.blend_secs - entry;
        let cycles =
            ((in_loop / g.period_secs()).floor().max(0.0) as usize + 1).clamp(1, MAX_LOOP_CYCLES);
        if cycles < p.loop_cycles {
            p.loop_cycles = cycles;
            p.duration_secs = g.duration_secs(cycles)?;
            slot.playing = Some(p);
        }
        Ok(())
    }

    /// The overlay's index of `name`.
    pub(crate) fn index_of(&self, name: &str) -> Option<usize> {
        self.lib.names.iter().position(|n| n == name)
    }

    /// Which overlay character `i` plays now, if any.
    pub(crate) fn playing(&self, i: usize) -> Option<&str> {
        self.slots
            .get(i)
            .and_then(|s| s.playing)
            .map(|p| self.lib.names[p.overlay].as_str())
    }

    /// Layer every playing character's arms at `now_secs` (module docs) into `poses`; with
    /// `parallel` (and the `parallel` feature), chunks of characters on all cores.
    pub(crate) fn apply(
        &mut self,
        models: &[Arc<CharacterModel>],
        poses: &mut [Pose],
        locomotion: &[Locomotion],
        now_secs: f64,
        frame_time_secs: f64,
        parallel: bool,
    ) -> Result<(), RuntimeError> {
        let lib = &self.lib;
        #[cfg(feature = "parallel")]
        if parallel && self.slots.len() >= 4 * CHUNK {
            use rayon::prelude::*;
            let chunks = self.slots.len().div_ceil(CHUNK);
            if self.scratch.len() < chunks {
                self.scratch.resize_with(chunks, Scratch::default);
            }
            return self
                .slots
                .par_chunks_mut(CHUNK)
                .zip(poses.par_chunks_mut(CHUNK))
                .zip(locomotion.par_chunks(CHUNK))
                .zip(self.scratch.par_iter_mut())
                .try_for_each(|(((slots, poses), locos), scratch)| {
                    for ((slot, pose), loco) in slots.iter_mut().zip(poses).zip(locos) {
                        apply_one(
                            lib,
                            scratch,
                            slot,
                            models,
                            pose,
                            Some(loco),
                            now_secs,
                            frame_time_secs,
                        )?;
                    }
                    Ok(())
                });
        }
        let _ = parallel;
        let Some(scratch) = self.scratch.first_mut() else {
            return Ok(());
        };
        for (i, (slot, pose)) in self.slots.iter_mut().zip(poses).enumerate() {
            apply_one(
                lib,
                scratch,
                slot,
                models,
                pose,
                locomotion.get(i),
                now_secs,
                frame_time_secs,
            )?;
        }
        Ok(())
    }
}

/// One character's overlay this frame ([`Overlays::apply`]).
#[allow(clippy::too_many_arguments)]
fn apply_one(
    lib: &Library,
    scratch: &mut Scratch,
    slot: &mut Slot,
    models: &[Arc<CharacterModel>],
    pose: &mut Pose,
    loco: Option<&Locomotion>,
    now_secs: f64,
    frame_time_secs: f64,
) -> Result<(), RuntimeError> {
    let Some(mut p) = slot.playing else {
        return Ok(());
    };
    let blend = lib.blend_secs;
    let standing = loco.is_some_and(Locomotion::is_standing);
    if now_secs - p.started_secs >= p.duration_secs + 2.0 * blend {
        // Done: the next one, if any, starts now.
        slot.planting = false;
        let Some((o, hold)) = slot.next.take() else {
            slot.playing = None;
            return Ok(());
        };
        p = lib.begin(o, hold, now_secs)?;
    }
    if matches!(lib.clips[p.overlay], Clip::Once(_)) && blend > 0.0 {
        let step = frame_time_secs / blend;
        p.whole_body = if standing {
            (p.whole_body + step).min(1.0)
        } else {
            (p.whole_body - step).max(0.0)
        };
    }
    slot.playing = Some(p);
    let (tau, weight) = timeline(now_secs - p.started_secs, p.duration_secs, blend);
    let model = &models[pose.model];
    layer(lib, scratch, model, p, tau, weight, pose)?;
    if p.whole_body > 0.0 && standing {
        // The legs bent to hold the feet where they stand (made on the first frame of this
        // play that stands: they are where the crowd held them).
        if !slot.planting {
            slot.planted = Some(PlantedFeet::new(model, frame_time_secs)?);
            slot.planting = true;
        }
        if let Some(feet) = slot.planted.as_mut() {
            feet.apply(model, pose)?;
        }
    } else {
        slot.planting = false;
    }
    Ok(())
}

/// Layer the overlay `p` at its time `tau` with the layer weight `weight` over `pose` (a pose
/// of `model`), reading the overlay's pose into `s`.
fn layer(
    lib: &Library,
    s: &mut Scratch,
    model: &CharacterModel,
    p: Playing,
    tau: f64,
    weight: f64,
    pose: &mut Pose,
) -> Result<(), RuntimeError> {
    let clip = &lib.clips[p.overlay];
    let over_pose = s.pose.get_or_insert_with(|| pose.clone());
    match clip {
        Clip::Gesture(g) => g.pose(tau, p.loop_cycles, &mut s.gesture, over_pose)?,
        Clip::Once(m) => {
            let d = once_duration_secs(m)?;
            let phi = m.primitive().file.omega_rad_per_sec * tau.clamp(0.0, d);
            table_pose(m, phi, &mut s.angles, over_pose);
        }
    }
    // Each arm joint's local rotation, slerped from the gait's to the overlay's (each in
    // its own model's Euler order) and written back in the crowd model's.
    let over_model = clip.model();
    let mask = match clip {
        Clip::Gesture(_) => &lib.masks[pose.model],
        Clip::Once(_) => &lib.upper[pose.model],
    };
    // The rest of the body (legs, pelvis) of a move played once by a standing character.
    let lower = weight * smooth(p.whole_body);
    for (j, &upper) in mask.iter().enumerate() {
        let w = if upper && j != model.pelvis {
            weight
        } else {
            lower
        };
        if w <= 0.0 {
            continue;
        }
        let (Some(a), Some(b)) = (model.joints.get(j), over_model.joints.get(j)) else {
            continue;
        };
        let qa = joint_rotation(a, &pose.rotations_rad[model.rotation_range[j].clone()]);
        let qb = joint_rotation(
            b,
            &over_pose.rotations_rad[over_model.rotation_range[j].clone()],
        );
        set_joint_rotation(model, j, &slerp(&qa, &qb, w), pose);
    }
    if let (Clip::Once(m), true) = (clip, lower > 0.0) {
        // The pelvis moves as it moved in the move, from where it stands: the move's root
        // track from its first frame, turned by the heading.
        let d = once_duration_secs(m)?;
        let a = m.root.position_at(0.0);
        let b = m.root.position_at(move_fraction(tau.clamp(0.0, d), d));
        let (sin_h, cos_h) = pose.heading_rad.sin_cos();
        let ground = rotate_xz(cos_h, sin_h, b[0] - a[0], b[2] - a[2]);
        pose.root_position.x += lower * ground[0];
        pose.root_position.z += lower * ground[1];
        pose.root_position.y += lower * (b[1] - a[1]);
    }
    Ok(())
}

/// A scheduled `play` line of an events file ([`parse_play_events`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PlayEvent {
    /// When it applies, seconds.
    pub time_secs: f64,
    /// The character (`None`: every character).
    pub character: Option<usize>,
    /// The overlay's name.
    pub name: String,
    /// How long a gesture's loop is held, seconds ([`crate::Crowd::play`]).
    pub hold_secs: f64,
    /// What the line does.
    pub kind: PlayKind,
}

/// What a [`PlayEvent`] does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlayKind {
    /// `play`: the overlay plays at once ([`crate::Crowd::play`]).
    Play,
    /// `command`: the name is asked of the character's arbitration ([`crate::Crowd::command`];
    /// `gait` or an overlay).
    Command,
    /// `stop`: the character stops and stands where it is until `go`
    /// ([`crate::Crowd::hold_standing`]); the name is empty.
    Stop,
    /// `go`: a stopped character walks on; the name is empty.
    Go,
}

/// Parse the `play` lines of an events file: `TIME play I|all NAME [for SECS]`, or as a
/// sentence, `at TIME character I play NAME [for SECS]` (`at TIME all play NAME ...`); `#`
/// comments; `for` defaults to 0 (one loop cycle). `names` are the overlays a crowd has.
/// `command` lines, `TIME command I|all NAME` or `at TIME character I command NAME`, ask the
/// character's arbitration for `NAME` (`gait` or an overlay) until the next command
/// ([`crate::commands`]).
/// Returns the events and the text without those lines (blank lines in their place, so the
/// other events' line numbers stay), for the style and dynamics parsers.
pub fn parse_play_events(
    text: &str,
    characters: usize,
    names: &[String],
) -> Result<(Vec<PlayEvent>, String), RuntimeError> {
    let mut events = Vec::new();
    let mut rest = String::with_capacity(text.len());
    for (ln, line) in text.lines().enumerate() {
        let body = line.split('#').next().unwrap_or("");
        let mut words: Vec<&str> = body.split_whitespace().collect();
        let verb = if words.contains(&"play") {
            "play"
        } else if words.contains(&"command") {
            "command"
        } else {
            ""
        };
        if let Some((t, v, who)) = halt_words(&words) {
            rest.push('\n');
            let at = |m: String| param("events", format!("line {}: {m}", ln + 1));
            events.push(PlayEvent {
                time_secs: crate::style::event_time(t).map_err(at)?,
                character: crate::style::event_character(who, characters).map_err(at)?,
                name: String::new(),
                hold_secs: 0.0,
                kind: if v == "stop" {
                    PlayKind::Stop
                } else {
                    PlayKind::Go
                },
            });
            continue;
        }
        if verb.is_empty() {
            rest.push_str(line);
            rest.push('\n');
            continue;
        }
        rest.push('\n');
        let at = |m: String| param("events", format!("line {}: {m}", ln + 1));
        // The sentence form: drop `at` and `character`.
        if words.first() == Some(&"at") {
            words.remove(0);
        }
        if words.get(1) == Some(&"character") {
            words.remove(1);
        }
        // TIME WHO play NAME [for SECS], or TIME play WHO NAME [for SECS] (and `command`).
        let (who, name, tail) = match words.as_slice() {
            [_, v, who, name, tail @ ..] if *v == verb => (*who, *name, tail),
            [_, who, v, name, tail @ ..] if *v == verb => (*who, *name, tail),
            _ if verb == "command" => {
                return Err(at(
                    "a command event is `TIME command I|all NAME` or `at TIME character I command NAME` (NAME: gait or a gesture or move)".into(),
                ));
            }
            _ => {
                return Err(at(
                    "a play event is `TIME play I|all NAME [for SECS]` or `at TIME character I play NAME [for SECS]`".into(),
                ));
            }
        };
        let time_secs = crate::style::event_time(words[0]).map_err(at)?;
        let character = crate::style::event_character(who, characters).map_err(at)?;
        let command = verb == "command";
        let kind = if command {
            PlayKind::Command
        } else {
            PlayKind::Play
        };
        if command && !tail.is_empty() {
            return Err(at(format!(
                "`{}` after the name: a command holds until the next (no `for`)",
                tail.join(" ")
            )));
        }
        let known = names.iter().any(|n| n == name) || (command && name == GAIT_COMMAND);
        if !known {
            return Err(at(format!(
                "no gesture or move `{name}`; there are {}",
                if names.is_empty() {
                    "none (play events need a character set's gestures or moves)".to_string()
                } else {
                    names.join(", ")
                }
            )));
        }
        let hold_secs = match tail {
            [] => 0.0,
            ["for", secs] => secs
                .parse()
                .ok()
                .filter(|s: &f64| s.is_finite() && (0.0..=3600.0).contains(s))
                .ok_or_else(|| at(format!("`for {secs}`: seconds between 0 and 3600")))?,
            other => {
                return Err(at(format!(
                    "`{}` after the name: `for SECS` or nothing",
                    other.join(" ")
                )));
            }
        };
        events.push(PlayEvent {
            time_secs,
            character,
            name: name.to_string(),
            hold_secs,
            kind,
        });
    }
    Ok((events, rest))
}

/// A `stop` or `go` line's words (its `#` comment gone): `TIME stop|go WHO` or `[at] TIME
/// [character] WHO stop|go`, as `(time, verb, who)`.
fn halt_words<'a>(words: &[&'a str]) -> Option<(&'a str, &'a str, &'a str)> {
    let mut w = words.to_vec();
    if w.first() == Some(&"at") {
        w.remove(0);
    }
    if w.get(1) == Some(&"character") {
        w.remove(1);
    }
    match w.as_slice() {
        [t, v @ ("stop" | "go"), who] | [t, who, v @ ("stop" | "go")]
            if *who == "all" || who.parse::<usize>().is_ok() =>
        {
            Some((*t, *v, *who))
        }
        _ => None,
    }
}

/// Whether an events-file line is one [`parse_play_events`] reads (`play`, `command`, `stop`
/// or `go`), for readers that hand the other lines to another parser.
pub fn is_play_line(line: &str) -> bool {
    let body = line.split('#').next().unwrap_or("");
    let words: Vec<&str> = body.split_whitespace().collect();
    words.iter().any(|w| *w == "play" || *w == "command") || halt_words(&words).is_some()
}

/// At `t` seconds into an overlay of `duration_secs` blended over `blend_secs`: the overlay's
/// own time (held at its first pose through the blend in, at its last through the blend out)
/// and the layer's weight (a smoothstep in and out).
/// The smoothstep of `x` clamped to 0..1.
fn smooth(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

fn timeline(t: f64, duration_secs: f64, blend_secs: f64) -> (f64, f64) {
    if blend_secs <= 0.0 {
        return (t.clamp(0.0, duration_secs), 1.0);
    }
    if t < blend_secs {
        (0.0, smooth(t / blend_secs))
    } else if t < blend_secs + duration_secs {
        (t - blend_secs, 1.0)
    } else {
        (
            duration_secs,
            1.0 - smooth((t - blend_secs - duration_secs) / blend_secs),
        )
    }
}

/// A crowd model's upper body: every joint but its legs (from the hip down, as its leg IK
/// knows them), the pelvis and the joints above the pelvis.
fn upper_body_mask(model: &CharacterModel) -> Vec<bool> {
    let n = model.joints.len();
    let mut leg = vec![false; n];
    for l in &model.legs {
        for &j in l.chain.iter().skip(1) {
            leg[j] = true;
        }
    }
    let mut above = vec![false; n];
    let mut at = model.joints.get(model.pelvis).and_then(|j| j.parent);
    while let Some(j) = at {
        above[j] = true;
        at = model.joints[j].parent;
    }
    (0..n)
        .map(|j| {
            let mut k = Some(j);
            while let Some(i) = k {
                if leg[i] {
                    return false;
                }
                k = model.joints[i].parent;
            }
            j != model.pelvis && !above[j]
        })
        .collect()
}

/// A crowd model's arms: [`crate::layer::arm_joints`] of its standing pose.
fn arm_mask(model: &CharacterModel) -> Result<Vec<bool>, RuntimeError> {
    let mut row = Vec::new();
    bvh_row(model, &model.standing_pose(), &mut row);
    let skeleton = model.bind_skeleton().clone();
    let channels = skeleton.channel_count();
    let bvh = Bvh {
        skeleton,
        motion: Motion {
            frame_time_secs: 1.0 / 30.0,
            channels,
            values: row,
        },
        warnings: Vec::new(),
        unit: model.unit(),
    };
    crate::layer::arm_joints(&bvh)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn play_lines_parse_in_both_forms_and_bad_ones_name_the_line() {
        let names = vec!["wave".to_string(), "bow".to_string()];
        let text = "0.0 coupling off\n5.0 play 3 wave for 3.0\nat 8 character 1 play bow\nat 9 all play wave for 1 # all\n";
        let (events, rest) = parse_play_events(text, 4, &names).unwrap();
        assert_eq!(rest, "0.0 coupling off\n\n\n\n");
        let (commands, _) = parse_play_events(
            "2 command all wave\nat 3 character 1 command gait\n",
            4,
            &names,
        )
        .unwrap();
        assert_eq!(commands.len(), 2);
        assert!(
            commands
                .iter()
                .all(|c| c.kind == PlayKind::Command && c.hold_secs == 0.0)
        );
        let (halts, rest) = parse_play_events(
            "4 stop 2\nat 6 character 2 go\n7 all stop\n8 go\n",
            4,
            &names,
        )
        .unwrap();
        let kinds: Vec<(PlayKind, Option<usize>)> =
            halts.iter().map(|e| (e.kind, e.character)).collect();
        assert_eq!(
            kinds,
            [
                (PlayKind::Stop, Some(2)),
                (PlayKind::Go, Some(2)),
                (PlayKind::Stop, None)
            ]
        );
        assert_eq!(rest, "\n\n\n8 go\n");
        assert!(is_play_line("at 6 character 2 go # on") && is_play_line("1 play 0 wave"));
        assert!(!is_play_line("8 go") && !is_play_line("1.0 coupling off"));
        assert_eq!(
            (commands[1].character, commands[1].name.as_str()),
            (Some(1), "gait")
        );
        assert_eq!(
            events,
            vec![
                PlayEvent {
                    time_secs: 5.0,
                    character: Some(3),
                    name: "wave".into(),
                    hold_secs: 3.0,
                    kind: PlayKind::Play
                },
                PlayEvent {
                    time_secs: 8.0,
                    character: Some(1),
                    name: "bow".into(),
                    hold_secs: 0.0,
                    kind: PlayKind::Play
                },
                PlayEvent {
                    time_secs: 9.0,
                    character: None,
                    name: "wave".into(),
                    hold_secs: 1.0,
                    kind: PlayKind::Play
                },
            ]
        );
        for (bad, want) in [
            ("1 play 9 wave", "character 9 of 4"),
            (
                "1 play 0 kick",
                "no gesture or move `kick`; there are wave, bow",
            ),
            ("x play 0 wave", "`x` is not a time"),
            ("1 play 0 wave for -2", "for -2"),
            ("1 play 0 wave now", "after the name"),
            ("1 play", "a play event is"),
            ("1 command 0", "a command event is"),
            ("1 command 0 wave for 2", "no `for`"),
            ("1 command 0 kick", "no gesture or move `kick`"),
        ] {
            let e = parse_play_events(bad, 4, &names).unwrap_err().to_string();
            assert!(e.contains("line 1") && e.contains(want), "{bad}: {e}");
        }
    }

    #[test]
    fn the_stop_and_bow_example_parses() {
        let text = include_str!("../../../data/stop_and_bow.txt");
        let names = vec!["wave".to_string(), "bow".to_string()];
        let (events, rest) = parse_play_events(text, 2, &names).unwrap();
        let kinds: Vec<PlayKind> = events.iter().map(|e| e.kind).collect();
        assert_eq!(
            kinds,
            [
                PlayKind::Stop,
                PlayKind::Command,
                PlayKind::Command,
                PlayKind::Go,
                PlayKind::Command,
                PlayKind::Command
            ]
        );
        assert!(
            rest.lines()
                .all(|l| l.trim().is_empty() || l.starts_with('#'))
        );
    }

    #[test]
    fn the_timeline_turns_in_plays_and_turns_back() {
        assert_eq!(timeline(0.0, 2.0, 0.4), (0.0, 0.0));
        assert_eq!(timeline(0.2, 2.0, 0.4), (0.0, 0.5));
        assert_eq!(timeline(0.4, 2.0, 0.4), (0.0, 1.0));
        let (tau, w) = timeline(1.4, 2.0, 0.4);
        assert!((tau - 1.0).abs() < 1e-12 && w == 1.0);
        let (tau, w) = timeline(2.6, 2.0, 0.4);
        assert!((tau - 2.0).abs() < 1e-12 && (w - 0.5).abs() < 1e-12);
        assert_eq!(timeline(2.8, 2.0, 0.4).1, 0.0);
        assert_eq!(timeline(1.0, 2.0, 0.0), (1.0, 1.0));
    }
}
