//! The crowd: N characters on coupled oscillators, stepped in stages.
//!
//! [`Crowd::step`] runs, every frame: control (inputs from a [`Controller`], which sees a
//! read-only [`CrowdView`], or as set), style events, the dynamics step (primo-dynamics),
//! then the per-character stages over chunks of the crowd's buffers (`stages.rs`: the pose
//! from one table lookup or the blend of styles, the heading, the root motion, the feet).
//! The crowd owns the buffers and chains the stages; nothing is allocated per step.

use crate::arbiter::ArbiterParams;
use crate::bind::{
    BindScratch, MATRIX_FLOATS, ROOT_MOTION_FLOATS, RootMotion, TRANSFORM_FLOATS, character_frame,
};
use crate::commands::{Commands, GAIT_COMMAND};
use crate::contact::MAX_CONTACT_POINTS;
use crate::control::{CADENCE_RANGE, ControlInput, Controller, CrowdView};
use crate::error::{RuntimeError, param};
use crate::footlock::{FootLockParams, FrameDecay, GroundMove};
use crate::heading::HeadingParams;
use crate::locomotion::Locomotion;
use crate::model::CharacterModel;
use crate::overlay::{Overlays, PlayEvent, PlayKind};
use crate::pose::Pose;
use crate::stages::{Chunk, Context, update_chunk};
use crate::style::{MAX_EFFECTIVE, StyleEvent, StyleMix, StyleState};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use primo_bvh::Skeleton;
use primo_dynamics::{Event, Graph, Integrator, Leader, Network, Simulation, kuramoto_dispersion};
use primo_model::{ModelFile, Primitive};
use std::sync::Arc;

mod members;
pub use members::{CharacterId, NewCharacter};

/// How characters are placed at the start (unless [`CrowdParams::positions`] are given).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Formation {
    /// Side by side along x.
    Line,
    /// A square-ish grid.
    Grid,
}

/// How to build a crowd.
#[derive(Debug, Clone, PartialEq)]
pub struct CrowdParams {
    /// The group graph (its size is the number of group members).
    pub graph: Graph,
    /// Group coupling gain.
    pub k: f64,
    /// A leader (one more character, driving every member) with this gain.
    pub leader_alpha: Option<f64>,
    /// Per-character multiplier of the model's eigenfrequency (empty: all 1).
    pub omega_scale: Vec<f64>,
    /// Initial phases in radians (empty: random from `seed`).
    pub initial_phases_rad: Vec<f64>,
    /// Distance between neighbours in the formation, model units.
    pub spacing: f64,
    /// Formation.
    pub formation: Formation,
    /// Start positions `(x, z)` of every character, model units (empty: the formation).
    pub positions: Vec<[f64; 2]>,
    /// Heading of every character about +Y, radians.
    pub heading_rad: f64,
    /// Start headings of every character (empty: all `heading_rad`).
    pub headings_rad: Vec<f64>,
    /// The fastest a character turns towards its input heading, radians per second.
    pub max_turn_rate_rad_per_sec: f64,
    /// Natural frequency of the heading dynamics ([`crate::heading`]), rad/s: how quickly
    /// a turn settles.
    pub turn_freq_rad_per_sec: f64,
    /// Hold the feet on the ground by leg IK (default `true`, [`crate::footlock`]). Off, the
    /// legs are posed as the primitive poses them and the root still moves as captured: the
    /// feet then slide by what the clip's own feet did and the primitive's error, a level of
    /// detail for characters far from the camera that steps several times faster (BENCHMARKS
    /// "Root motion and foot IK").
    pub foot_ik: bool,
    /// Seed of the random initial phases.
    pub seed: u64,
    /// Events on the timeline.
    pub events: Vec<Event>,
}

impl CrowdParams {
    /// Defaults for a graph and gain: no leader, random phases (seed 1), a line 100 units
    /// apart, all facing +Z, turning at most 90 degrees per second.
    pub fn new(graph: Graph, k: f64) -> CrowdParams {
        CrowdParams {
            graph,
            k,
            leader_alpha: None,
            omega_scale: Vec::new(),
            initial_phases_rad: Vec::new(),
            spacing: 100.0,
            formation: Formation::Line,
            positions: Vec::new(),
            heading_rad: 0.0,
            headings_rad: Vec::new(),
            max_turn_rate_rad_per_sec: std::f64::consts::FRAC_PI_2,
            turn_freq_rad_per_sec: crate::heading::DEFAULT_HEADING_FREQ_RAD_PER_SEC,
            foot_ik: true,
            seed: 1,
            events: Vec::new(),
        }
    }

    /// Characters of the crowd: the group's members and the leader, if any.
    pub fn characters(&self) -> usize {
        self.graph.len() + usize::from(self.leader_alpha.is_some())
    }

    /// The heading dynamics these parameters ask for.
    fn heading(&self) -> HeadingParams {
        HeadingParams {
            natural_freq_rad_per_sec: self.turn_freq_rad_per_sec,
            max_turn_rate_rad_per_sec: self.max_turn_rate_rad_per_sec,
        }
    }

    /// Check every parameter (the graph's size, the formation, per-character lists and
    /// their values, the heading dynamics) before a crowd is built; the error names the
    /// field. The coupling gain and the events are checked by the network they build.
    pub fn validate(&self) -> Result<(), RuntimeError> {
        if self.graph.is_empty() {
            return Err(param("graph", "must have at least 1 character"));
        }
        if !(self.spacing.is_finite() && self.spacing >= 0.0) {
            return Err(param(
                "spacing",
                format!("must be finite and >= 0, got {}", self.spacing),
            ));
        }
        if !self.heading_rad.is_finite() {
            return Err(param(
                "heading_rad",
                format!("must be finite, got {}", self.heading_rad),
            ));
        }
        self.heading().validate()?;
        let n = self.characters();
        if self.spacing * n as f64 > MAX_EXTENT {
            return Err(param(
                "spacing",
                format!(
                    "{:e} for {n} characters puts them {:e} units apart; the formation must fit in {MAX_EXTENT:e}",
                    self.spacing,
                    self.spacing * n as f64
                ),
            ));
        }
        check_len("omega_scale", &self.omega_scale, n)?;
        check_len("initial_phases_rad", &self.initial_phases_rad, n)?;
        check_len("positions", &self.positions, n)?;
        check_len("headings_rad", &self.headings_rad, n)?;
        if self
            .omega_scale
            .iter()
            .any(|s| !(s.is_finite() && *s > 0.0))
        {
            return Err(param("omega_scale", "values must be finite and > 0"));
        }
        if self.initial_phases_rad.iter().any(|p| !p.is_finite()) {
            return Err(param("initial_phases_rad", "must be finite"));
        }
        if let Some(i) = self.positions.iter().position(|p| {
            !(p[0].is_finite() && p[1].is_finite() && p[0].abs().max(p[1].abs()) <= MAX_EXTENT)
        }) {
            return Err(param(
                "positions",
                format!(
                    "character {i} starts at [{:e}, {:e}]: positions must be finite and within {MAX_EXTENT:e}",
                    self.positions[i][0], self.positions[i][1]
                ),
            ));
        }
        if self.headings_rad.iter().any(|h| !h.is_finite()) {
            return Err(param("headings_rad", "must be finite"));
        }
        Ok(())
    }
}

/// Largest extent of a formation (spacing times characters), model units: positions stay
/// far from overflow and BVH text stays readable.
pub const MAX_EXTENT: f64 = 1e12;

/// A group of characters on coupled oscillators. Cloning copies the whole state (a clone
/// steps exactly as the original would); the models' tables are shared.
#[derive(Clone)]
pub struct Crowd {
    sim: Simulation,
    models: Vec<Arc<CharacterModel>>,
    /// Per model: how its feet are locked and released (its unit).
    foot_params: Vec<FootLockParams>,
    /// Per model: its foot-lock decays over the last step's frame (recomputed when the frame
    /// time changes).
    foot_decay: Vec<FrameDecay>,
    foot_ik: bool,
    locomotion: Vec<Locomotion>,
    poses: Vec<Pose>,
    phases: Vec<f64>,
    /// Per character: the phase in cycles last frame (for the model's own turning).
    last_phase: Vec<f64>,
    inputs: Vec<ControlInput>,
    cadence: Vec<f64>,
    /// Per character: its style morph (every character of a model of one style plays style 0).
    styles: Vec<StyleState>,
    /// Per character: the mean of its styles' omega as last applied to its oscillator.
    style_omega: Vec<f64>,
    /// Scheduled style events, by time, and the next one to apply.
    style_events: Vec<StyleEvent>,
    next_style_event: usize,
    /// Whether any model has several styles, and whether some morph is under way.
    styled: bool,
    style_busy: bool,
    followers: usize,
    heading: HeadingParams,
    #[cfg_attr(not(feature = "parallel"), allow(dead_code))]
    parallel: bool,
    /// Gestures and moves played over the characters' arms ([`crate::overlay`]), and the
    /// scheduled `play` events with the next one to apply.
    overlays: Overlays,
    play_events: Vec<PlayEvent>,
    next_play_event: usize,
    /// Behaviour commands through each character's arbitration ([`crate::commands`]).
    commands: Commands,
    /// Per character: held standing ([`Crowd::hold_standing`]), and whether the hold set its
    /// input's `stand` (so letting go clears it).
    stand_hold: Vec<bool>,
    stand_forced: Vec<bool>,
    /// Who moves the characters ([`crate::bind`]), and each character's ground place
    /// `(x, z, heading)` before the last step (its root motion's start).
    root_motion: RootMotion,
    last_place: Vec<[f64; 3]>,
    /// Per character: its first joint in the flat outputs of all characters (and the total),
    /// and the joint count when every character has the same (the outputs' parallel chunks).
    joint_starts: Vec<usize>,
    uniform_joints: Option<usize>,
    /// Per character: its handle ([`CharacterId`]; the group's in increasing order, then the
    /// leader's), the next handle to give, and the seed of joining characters' phases.
    ids: Vec<CharacterId>,
    next_id: u64,
    seed: u64,
}

/// A character's ground place `(x, z, heading)`.
fn ground_place(l: &Locomotion) -> [f64; 3] {
    [l.root_xz[0], l.root_xz[1], l.heading_rad]
}

/// A per-character output job of [`crate::bind`].
type OutputJob = fn(
    &CharacterModel,
    &Pose,
    Option<&Isometry3<f64>>,
    f64,
    &mut BindScratch,
    &mut [f32],
) -> Result<(), RuntimeError>;

fn check_len<T>(name: &'static str, v: &[T], n: usize) -> Result<(), RuntimeError> {
    if !v.is_empty() && v.len() != n {
        return Err(param(
            name,
            format!("{} values for {n} characters", v.len()),
        ));
    }
    Ok(())
}

impl Crowd {
    /// Build a crowd: character `i` plays `models[i % models.len()]`; with a leader, the
    /// leader is the last character.
    pub fn new(models: Vec<Primitive>, params: CrowdParams) -> Result<Crowd, RuntimeError> {
        let models = models
            .into_iter()
            .map(|m| CharacterModel::new(m).map(Arc::new))
            .collect::<Result<Vec<_>, _>>()?;
        Crowd::with_models(models, params)
    }

    /// Build a crowd from models already built (shared between crowds).
    pub fn with_models(
        models: Vec<Arc<CharacterModel>>,
        params: CrowdParams,
    ) -> Result<Crowd, RuntimeError> {
        check_models(&models)?;
        params.validate()?;
        let followers = params.graph.len();
        let heading = params.heading();
        let n = params.characters();
        let mut net = Network::new(params.graph.clone(), params.k)?;
        if let Some(alpha) = params.leader_alpha {
            net.add_leader(Leader {
                alpha,
                targets: None,
            })?;
        }
        for i in 0..n {
            let m = &models[i % models.len()];
            let scale = params.omega_scale.get(i).copied().unwrap_or(1.0);
            net.set_omega(i, m.omega_rad_per_sec * scale)?;
        }
        let mut sim = Simulation::new(
            net,
            Integrator::Rk4 {
                max_step_secs: 1.0 / 60.0,
            },
        )?;
        if params.initial_phases_rad.is_empty() {
            sim.randomize_phases(params.seed);
        } else {
            let st: Vec<[f64; 2]> = params
                .initial_phases_rad
                .iter()
                .map(|p| [p.cos(), p.sin()])
                .collect();
            sim.set_state(&st)?;
        }
        sim.schedule(&params.events)?;
        let cols = (n as f64).sqrt().ceil() as usize;
        let locomotion = (0..n)
            .map(|i| {
                let xz = match params.positions.get(i) {
                    Some(p) => *p,
                    None => match params.formation {
                        Formation::Line => [i as f64 * params.spacing, 0.0],
                        Formation::Grid => [
                            (i % cols) as f64 * params.spacing,
                            (i / cols) as f64 * params.spacing,
                        ],
                    },
                };
                let h = params
                    .headings_rad
                    .get(i)
                    .copied()
                    .unwrap_or(params.heading_rad);
                Locomotion::new(xz, h)
            })
            .collect();
        let poses = (0..n)
            .map(|i| Pose {
                model: i % models.len(),
                rotations_rad: vec![0.0; models[i % models.len()].rotation_channels()],
                root_position: Vector3::zeros(),
                heading_rad: 0.0,
            })
            .collect();
        let foot_params: Vec<FootLockParams> = models
            .iter()
            .map(|m| FootLockParams::for_unit(m.unit().metres_per_unit()))
            .collect();
        // For no frame yet (NaN equals no frame time, so the first step computes them).
        let foot_decay = foot_params.iter().map(|p| p.decay(f64::NAN)).collect();
        let style_omega = (0..n)
            .map(|i| models[i % models.len()].omega_rad_per_sec)
            .collect();
        let styled = models.iter().any(|m| m.style_count() > 1);
        let mut crowd = Crowd {
            sim,
            models,
            foot_params,
            foot_decay,
            foot_ik: params.foot_ik,
            locomotion,
            poses,
            phases: vec![0.0; n],
            last_phase: vec![f64::NAN; n],
            inputs: vec![ControlInput::default(); n],
            cadence: vec![1.0; n],
            styles: vec![StyleState::pure(0); n],
            style_omega,
            style_events: Vec::new(),
            next_style_event: 0,
            styled,
            style_busy: false,
            followers,
            heading,
            parallel: false,
            overlays: Overlays::new(n),
            play_events: Vec::new(),
            next_play_event: 0,
            commands: Commands::new(n),
            stand_hold: vec![false; n],
            stand_forced: vec![false; n],
            root_motion: RootMotion::default(),
            last_place: Vec::new(),
            joint_starts: Vec::new(),
            uniform_joints: None,
            ids: (0..n as u64).map(CharacterId).collect(),
            next_id: n as u64,
            seed: params.seed,
        };
        crowd.update_poses(0.0);
        crowd.last_place = crowd.locomotion.iter().map(ground_place).collect();
        crowd.index_joints();
        Ok(crowd)
    }

    /// Each character's first joint in the flat outputs, and the joint count when all have
    /// the same.
    fn index_joints(&mut self) {
        let mut start = 0;
        self.joint_starts = std::iter::once(0)
            .chain(self.poses.iter().map(|p| {
                start += self.models[p.model].bind_skeleton().joints.len();
                start
            }))
            .collect();
        let first = self.joint_starts.get(1).copied().unwrap_or(0);
        self.uniform_joints = self
            .joint_starts
            .windows(2)
            .all(|w| w[1] - w[0] == first)
            .then_some(first);
    }

    /// Bytes a crowd of `characters` playing `models` (in turn) allocates, estimated from its
    /// layout: each model's baked table plus, per character, its pose, locomotion, oscillator
    /// and integrator buffers. For refusing a crowd that would not fit before building it.
    pub fn estimate_bytes(models: &[Primitive], characters: usize) -> u64 {
        let tables: u64 = models.iter().map(CharacterModel::estimate_bytes).sum();
        let per_character: u64 = models
            .iter()
            .map(|m| 8 * m.file.channels.len().max(m.file.skeleton.joints.len() * 3) as u64)
            .max()
            .unwrap_or(0)
            + 480;
        tables.saturating_add((characters as u64).saturating_mul(per_character))
    }

    /// Step characters on all cores (with the `parallel` feature; otherwise ignored): the
    /// oscillators' RK4 stages and the poses are split between threads once there are a few
    /// thousand characters. The results are bit-identical to sequential stepping.
    pub fn set_parallel(&mut self, on: bool) {
        self.parallel = on;
        self.sim.set_parallel(on);
    }

    /// Number of characters (group members and leader).
    pub fn len(&self) -> usize {
        self.locomotion.len()
    }

    /// Never true.
    pub fn is_empty(&self) -> bool {
        self.locomotion.is_empty()
    }

    /// Advance by `frame_time_secs` with the inputs as they are set
    /// ([`Crowd::inputs_mut`]), and update every pose.
    pub fn step(&mut self, frame_time_secs: f64) -> Result<(), RuntimeError> {
        if self.styled {
            self.apply_styles()?;
        }
        self.apply_cadence()?;
        for ((input, &hold), forced) in self
            .inputs
            .iter_mut()
            .zip(&self.stand_hold)
            .zip(&mut self.stand_forced)
        {
            if hold && !input.stand {
                input.stand = true;
                *forced = true;
            }
        }
        self.sim.step(frame_time_secs)?;
        for (p, l) in self.last_place.iter_mut().zip(&self.locomotion) {
            *p = ground_place(l);
        }
        self.update_poses(frame_time_secs);
        self.apply_plays()?;
        let now = self.sim.time_secs();
        self.commands
            .step(&mut self.overlays, now, frame_time_secs)?;
        if self.overlays.any() {
            self.overlays.apply(
                &self.models,
                &mut self.poses,
                &self.locomotion,
                now,
                frame_time_secs,
                self.parallel,
            )?;
        }
        Ok(())
    }

    /// Give the crowd a gesture or a move played once, `name`, that its characters can play
    /// over their arms ([`Crowd::play`]): a model of the crowd's skeleton ([`crate::overlay`]).
    pub fn add_overlay(&mut self, name: &str, file: &ModelFile) -> Result<(), RuntimeError> {
        self.overlays.add(&self.models, name, file)
    }

    /// The overlays the crowd's characters can play ([`Crowd::add_overlay`]).
    pub fn overlay_names(&self) -> &[String] {
        self.overlays.names()
    }

    /// Character `i` plays overlay `name` over its arms from now, a gesture's loop held for
    /// `hold_secs` (whole cycles, at least one); it goes on walking or standing as the crowd
    /// moves it. After the overlay it plays, if one is under way.
    pub fn play(&mut self, i: usize, name: &str, hold_secs: f64) -> Result<(), RuntimeError> {
        let now = self.sim.time_secs();
        self.overlays.play(i, name, hold_secs, now)
    }

    /// Ask character `i` to do `name` from now on: `gait` (the crowd's gait alone) or an
    /// overlay, chosen by the character's arbitration so that commands that flip fast never
    /// make it flicker ([`crate::commands`]).
    pub fn command(&mut self, i: usize, name: &str) -> Result<(), RuntimeError> {
        self.commands.command(&self.overlays, i, name)
    }

    /// Hold character `i` standing (`true`: it stops where it is over a cycle and stands,
    /// whatever its input or navigation asks) or let it go again (`false`: its input's
    /// `stand` as set by the app or the navigation, as before the hold). A move played once
    /// while it stands takes its whole body ([`crate::overlay`]).
    pub fn hold_standing(&mut self, i: usize, hold: bool) -> Result<(), RuntimeError> {
        let n = self.len();
        if i >= n {
            return Err(param("character", format!("{i} of {n}")));
        }
        self.stand_hold[i] = hold;
        if !hold && self.stand_forced[i] {
            self.inputs[i].stand = false;
            self.stand_forced[i] = false;
        }
        Ok(())
    }

    /// Whether character `i` is held standing ([`Crowd::hold_standing`]).
    pub fn is_held_standing(&self, i: usize) -> bool {
        self.stand_hold.get(i).copied().unwrap_or(false)
    }

    /// The arbitration's parameters for characters commanded from now on (checked;
    /// [`ArbiterParams::default`] unless set).
    pub fn set_arbitration(&mut self, params: ArbiterParams) -> Result<(), RuntimeError> {
        self.commands.set_params(params)
    }

    /// Character `i`'s behaviour weights, the state of its arbitration (`gait` first, then
    /// the overlays in the order added), or `None` when it was never commanded.
    pub fn behaviour_weights(&self, i: usize) -> Option<&[f64]> {
        self.commands.weights(i)
    }

    /// The behaviour character `i`'s arbitration has selected (`gait` or an overlay), or
    /// `None` when it was never commanded.
    pub fn selected_behaviour(&self, i: usize) -> Option<&str> {
        match self.commands.active(i)? {
            0 => Some(GAIT_COMMAND),
            k => self.overlays.names().get(k - 1).map(String::as_str),
        }
    }

    /// Whether the overlay `name` is a gesture (`Some(false)`: a move played once; `None`: no
    /// such overlay).
    pub fn overlay_is_gesture(&self, name: &str) -> Option<bool> {
        self.overlays.is_gesture(name)
    }

    /// The overlay character `i` plays now, if any.
    pub fn playing(&self, i: usize) -> Option<&str> {
        self.overlays.playing(i)
    }

    /// Schedule more `play` events ([`crate::overlay::parse_play_events`]), added to those
    /// still pending (as [`Crowd::schedule`] and [`Crowd::schedule_styles`] add theirs); each
    /// applies at the first step that ends at or after its time.
    pub fn schedule_plays(&mut self, events: &[PlayEvent]) -> Result<(), RuntimeError> {
        for e in events {
            if !(e.time_secs.is_finite() && e.time_secs >= 0.0) {
                return Err(param("play events", format!("time {} s", e.time_secs)));
            }
            if e.character.is_some_and(|c| c >= self.len()) {
                return Err(param(
                    "play events",
                    format!("character {:?} of {}", e.character, self.len()),
                ));
            }
            let known = match e.kind {
                PlayKind::Play => self.overlays.names().contains(&e.name),
                PlayKind::Command => {
                    e.name == GAIT_COMMAND || self.overlays.names().contains(&e.name)
                }
                PlayKind::Stop | PlayKind::Go => true,
            };
            if !known {
                return Err(param(
                    "play events",
                    format!("no overlay `{}` (add it with add_overlay)", e.name),
                ));
            }
        }
        let mut pending = self.play_events.split_off(self.next_play_event);
        pending.extend_from_slice(events);
        // Stable: events of one time keep the order they were given in.
        pending.sort_by(|a, b| a.time_secs.total_cmp(&b.time_secs));
        self.play_events = pending;
        self.next_play_event = 0;
        Ok(())
    }

    fn apply_plays(&mut self) -> Result<(), RuntimeError> {
        let now = self.sim.time_secs();
        while let Some(e) = self.play_events.get(self.next_play_event) {
            if e.time_secs > now + 1e-9 {
                break;
            }
            let e = e.clone();
            self.next_play_event += 1;
            let who = match e.character {
                Some(i) => i..i + 1,
                None => 0..self.len(),
            };
            for i in who {
                match e.kind {
                    PlayKind::Command => self.commands.command(&self.overlays, i, &e.name)?,
                    PlayKind::Play => self.overlays.play(i, &e.name, e.hold_secs, now)?,
                    PlayKind::Stop => self.hold_standing(i, true)?,
                    PlayKind::Go => self.hold_standing(i, false)?,
                }
            }
        }
        Ok(())
    }

    /// [`Crowd::step`] after `controller` has set every character's input.
    pub fn step_with(
        &mut self,
        frame_time_secs: f64,
        controller: &mut dyn Controller,
    ) -> Result<(), RuntimeError> {
        let mut inputs = std::mem::take(&mut self.inputs);
        controller.control(&self.view(), frame_time_secs, &mut inputs);
        self.inputs = inputs;
        self.step(frame_time_secs)
    }

    /// What a [`Controller`] sees of the crowd now.
    pub fn view(&self) -> CrowdView<'_> {
        CrowdView {
            time_secs: self.time_secs(),
            phases_rad: &self.phases,
            locomotion: &self.locomotion,
            network: self.network(),
        }
    }

    /// Every character's input for the next steps.
    pub fn inputs(&self) -> &[ControlInput] {
        &self.inputs
    }

    /// Every character's input, to change.
    pub fn inputs_mut(&mut self) -> &mut [ControlInput] {
        &mut self.inputs
    }

    /// Schedule more events on the timeline (times from the start, not before now).
    pub fn schedule(&mut self, events: &[Event]) -> Result<(), RuntimeError> {
        self.sim.schedule(events)?;
        Ok(())
    }

    /// The cadence inputs as oscillator frequencies: a change of cadence from `c0` to `c1`
    /// scales the oscillator's frequency by `c1 / c0` (so events that set a frequency keep
    /// their effect).
    /// Character `i`'s model's style count, or an error naming the parameter.
    fn check_mix(&self, i: usize, mix: &StyleMix) -> Result<(), RuntimeError> {
        if i >= self.len() {
            return Err(param(
                "character",
                format!("{i} of {} characters", self.len()),
            ));
        }
        let count = self.models[self.poses[i].model].style_count();
        if mix.max_style() >= count {
            return Err(param(
                "style weights",
                format!(
                    "style {} of character {i}'s model, which has {count}",
                    mix.max_style()
                ),
            ));
        }
        Ok(())
    }

    /// Set character `i`'s style weights at once (a point on the simplex over its model's
    /// styles; [`CharacterModel::style_names`] names them).
    pub fn set_style(&mut self, i: usize, mix: StyleMix) -> Result<(), RuntimeError> {
        self.check_mix(i, &mix)?;
        self.styles[i] = StyleState {
            from: mix,
            to: mix,
            start_secs: self.time_secs(),
            duration_secs: 0.0,
        };
        self.style_busy = true;
        Ok(())
    }

    /// Morph character `i` from its current weights to `mix` over `duration_secs`, starting
    /// now (crate docs of `style`: smoothstep in time).
    pub fn morph_style(
        &mut self,
        i: usize,
        mix: StyleMix,
        duration_secs: f64,
    ) -> Result<(), RuntimeError> {
        self.check_mix(i, &mix)?;
        if !(duration_secs.is_finite() && duration_secs >= 0.0) {
            return Err(param(
                "duration_secs",
                format!("must be finite and >= 0, got {duration_secs}"),
            ));
        }
        let t = self.time_secs();
        self.styles[i] = StyleState {
            from: self.styles[i].mix_at(t),
            to: mix,
            start_secs: t,
            duration_secs,
        };
        self.style_busy = true;
        Ok(())
    }

    /// Character `i`'s style weights now.
    pub fn style_weights(&self, i: usize) -> StyleMix {
        self.styles[i].mix_at(self.time_secs())
    }

    /// Schedule style events (each applied at the first step that starts at or after its
    /// time, as [`Crowd::morph_style`]).
    pub fn schedule_styles(&mut self, events: &[StyleEvent]) -> Result<(), RuntimeError> {
        for e in events {
            if !(e.time_secs.is_finite() && e.time_secs >= 0.0) {
                return Err(param("style event time", format!("{} s", e.time_secs)));
            }
            if !(e.duration_secs.is_finite() && e.duration_secs >= 0.0) {
                return Err(param(
                    "style event duration",
                    format!("{} s", e.duration_secs),
                ));
            }
            match e.character {
                Some(i) => self.check_mix(i, &e.mix)?,
                None => {
                    for i in 0..self.len() {
                        self.check_mix(i, &e.mix)?;
                    }
                }
            }
        }
        let mut pending = self.style_events.split_off(self.next_style_event);
        pending.extend_from_slice(events);
        pending.sort_by(|a, b| a.time_secs.total_cmp(&b.time_secs));
        self.style_events = pending;
        self.next_style_event = 0;
        Ok(())
    }

    /// Due style events, then each morphing character's oscillator frequency (the weighted
    /// mean of its styles' omega; cadence, scale and frequency events stay on top of it).
    fn apply_styles(&mut self) -> Result<(), RuntimeError> {
        let t = self.time_secs();
        while let Some(e) = self.style_events.get(self.next_style_event) {
            if e.time_secs > t + 1e-9 {
                break;
            }
            let e = e.clone();
            self.next_style_event += 1;
            match e.character {
                Some(i) => self.morph_style(i, e.mix, e.duration_secs)?,
                None => {
                    for i in 0..self.len() {
                        self.morph_style(i, e.mix, e.duration_secs)?;
                    }
                }
            }
        }
        if !self.style_busy {
            return Ok(());
        }
        let mut busy = false;
        let mut eff = [(0usize, 0.0f64); MAX_EFFECTIVE];
        for i in 0..self.len() {
            let st = &self.styles[i];
            busy |= !st.settled(t);
            let m = &self.models[self.poses[i].model];
            let n = st.effective(t, &mut eff);
            let omega: f64 = eff[..n]
                .iter()
                .map(|&(k, w)| {
                    w * m
                        .style(k)
                        .map_or(m.omega_rad_per_sec, |s| s.omega_rad_per_sec)
                })
                .sum();
            if omega != self.style_omega[i] {
                let net = self.sim.network_mut();
                let w = net.omega_rad_per_sec()[i] * omega / self.style_omega[i];
                net.set_omega(i, w)?;
                self.style_omega[i] = omega;
            }
        }
        self.style_busy = busy;
        Ok(())
    }

    fn apply_cadence(&mut self) -> Result<(), RuntimeError> {
        for (i, (input, applied)) in self.inputs.iter().zip(self.cadence.iter_mut()).enumerate() {
            let c = if input.cadence.is_finite() {
                input.cadence.clamp(CADENCE_RANGE.0, CADENCE_RANGE.1)
            } else {
                1.0
            };
            if c != *applied {
                let net = self.sim.network_mut();
                let w = net.omega_rad_per_sec()[i] * c / *applied;
                net.set_omega(i, w)?;
                *applied = c;
            }
        }
        Ok(())
    }

    /// Character `i`'s pose. Like the other per-character accessors, this panics when `i >=
    /// len()`, as slice indexing does.
    pub fn pose(&self, i: usize) -> &Pose {
        &self.poses[i]
    }

    /// Seconds since the start.
    pub fn time_secs(&self) -> f64 {
        self.sim.time_secs()
    }

    /// Phases of every character (radians, `(-pi, pi]`).
    pub fn phases(&self) -> &[f64] {
        &self.phases
    }

    /// Kuramoto dispersion of the group members (leader excluded).
    pub fn dispersion(&self) -> f64 {
        kuramoto_dispersion(&self.phases[..self.followers])
    }

    /// Whether character `i` is the leader.
    pub fn is_leader(&self, i: usize) -> bool {
        i >= self.followers
    }

    /// The oscillator network as it is now (parameters as changed by events).
    pub fn network(&self) -> &Network {
        self.sim.network()
    }

    /// Character `i`'s place: ground position, heading, supporting point.
    pub fn locomotion(&self, i: usize) -> &Locomotion {
        &self.locomotion[i]
    }

    /// The fastest a character turns, radians per second.
    pub fn max_turn_rate_rad_per_sec(&self) -> f64 {
        self.heading.max_turn_rate_rad_per_sec
    }

    /// The heading dynamics every character turns with ([`crate::heading`]).
    pub fn heading_params(&self) -> HeadingParams {
        self.heading
    }

    /// Character `i`'s heading, radians about +Y.
    pub fn heading_rad(&self, i: usize) -> f64 {
        self.locomotion[i].heading_rad
    }

    /// Character `i`'s held feet: per foot (left, right), the held contact point and where
    /// it is held in the world, when the foot is on the ground.
    pub fn foot_holds(&self, i: usize) -> [Option<(usize, Vector3<f64>)>; 2] {
        let l = &self.locomotion[i];
        l.feet
            .map(|f| f.locked.then(|| (f.pivot, Vector3::from(f.target))))
    }

    /// World positions of character `i`'s contact points (the model's
    /// [`CharacterModel::contact_points`] order) in its current pose, written into `out`
    /// (resized; allocation-free when it already fits).
    pub fn contact_points_world(&self, i: usize, out: &mut Vec<Vector3<f64>>) {
        let pose = &self.poses[i];
        let m = &self.models[pose.model];
        let heading = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pose.heading_rad);
        let mut rel = [0.0; 3 * MAX_CONTACT_POINTS];
        let rel = &mut rel[..3 * m.points.len()];
        m.contact_points_of(&pose.rotations_rad, rel);
        out.clear();
        out.extend(
            rel.chunks_exact(3)
                .map(|p| pose.root_position + heading * Vector3::new(p[0], p[1], p[2])),
        );
    }

    /// World transforms of every joint of character `i` on its bind skeleton (heading and
    /// translation included; [`Crowd::write_model_matrices`] in `f64`, one character),
    /// written into `out` (resized to the joint count; allocation-free when it fits).
    pub fn world_from_joint(&self, i: usize, out: &mut Vec<Isometry3<f64>>) {
        let pose = &self.poses[i];
        crate::bind::world_from_joint(&self.models[pose.model], pose, &mut Vec::new(), out);
    }

    /// Character `i`'s BVH motion row for its portable skeleton
    /// ([`Crowd::bind_skeleton`]: position channels on the root only, root OFFSET 0):
    /// angles in degrees, positions in model units, heading and translation included. `out` is
    /// resized to the row length (allocation-free when it already fits).
    pub fn bvh_row(&self, i: usize, out: &mut Vec<f64>) {
        let pose = &self.poses[i];
        crate::pose::bvh_row(&self.models[pose.model], pose, out);
    }

    /// The range of joint `joint`'s rotation channels in [`Pose::rotations_rad`] for
    /// character `i`'s skeleton (empty for a joint without rotation channels or past the last
    /// joint).
    pub fn rotation_range(&self, i: usize, joint: usize) -> std::ops::Range<usize> {
        self.models[self.poses[i].model]
            .rotation_range
            .get(joint)
            .cloned()
            .unwrap_or(0..0)
    }

    /// The bind skeleton every output of character `i` is expressed on ([`crate::bind`]:
    /// the model's joints, names and order; the root carries the translation).
    pub fn bind_skeleton(&self, i: usize) -> &Skeleton {
        self.models[self.poses[i].model].bind_skeleton()
    }

    /// Schedule the events of an events file's text (the CLI's `--events`): dynamics lines
    /// (`12.0 coupling off`, `15 k 0.2`, `perturb`, `omega`, `state`), style switches (`8.0
    /// all run`, `9 style 2 normal=0.5,tired=0.5 over 2`), `play` lines of the crowd's
    /// overlays and `command`/`stop`/`go` lines, added to what is pending. A line may start
    /// with `now` for the current time. Style names are those of character 0's model (a crowd
    /// of several models with different style names takes style lines in the long form per
    /// character). Returns how many events it scheduled; errors name the line (none is
    /// scheduled then), and a text without events is refused.
    pub fn apply_events(&mut self, text: &str) -> Result<usize, RuntimeError> {
        let now = self.time_secs();
        let text: String = text
            .lines()
            .map(|line| {
                let trimmed = line.trim_start();
                match trimmed.strip_prefix("now") {
                    Some(rest) if rest.is_empty() || rest.starts_with(char::is_whitespace) => {
                        format!("{now}{rest}\n")
                    }
                    _ => format!("{line}\n"),
                }
            })
            .collect();
        let n = self.len();
        let styles = self.models[self.poses[0].model].style_names().to_vec();
        let (style_events, rest) = crate::style::parse_style_events(&text, n, &styles)?;
        let (plays, rest) = crate::overlay::parse_play_events(&rest, n, self.overlays.names())?;
        let events = primo_dynamics::parse_events(&rest, n)?;
        let count = events.len() + style_events.len() + plays.len();
        if count == 0 {
            return Err(param("events", "no event in the text".to_string()));
        }
        // Each schedule checks all its events before it keeps any: the style mixes (which
        // can still be refused per character) first, so a refusal leaves nothing scheduled.
        self.schedule_styles(&style_events)?;
        self.schedule_plays(&plays)?;
        self.schedule(&events)?;
        Ok(count)
    }

    /// The contraction analysis of the crowd's network as it is now (gains as events left
    /// them; `mu` the largest of the oscillators'): `primo stability`'s numbers.
    pub fn stability(&self) -> Result<primo_dynamics::StabilityReport, RuntimeError> {
        let net = self.sim.network();
        let mu = net.mu().iter().copied().fold(f64::NAN, f64::max);
        let leader = net.leaders().first().map(|l| primo_dynamics::LeaderSpec {
            alpha: l.alpha,
            targets: l.targets.clone(),
        });
        Ok(primo_dynamics::analyse(
            net.graph(),
            mu,
            Some(net.k()),
            leader.as_ref(),
        )?)
    }

    /// Who moves the characters: primo ([`RootMotion::Integrated`], the default) or the
    /// engine ([`RootMotion::Reported`]; [`crate::bind`]).
    pub fn set_root_motion(&mut self, mode: RootMotion) {
        self.root_motion = mode;
    }

    /// Who moves the characters ([`Crowd::set_root_motion`]).
    pub fn root_motion(&self) -> RootMotion {
        self.root_motion
    }

    /// Character `i`'s pelvis, an index into its bind skeleton ([`Crowd::bind_skeleton`]).
    pub fn pelvis_joint(&self, i: usize) -> usize {
        self.models[self.poses[i].model].pelvis_joint()
    }

    /// Character `i`'s first joint in the flat per-joint outputs of every character
    /// ([`Crowd::write_local_transforms`], [`Crowd::write_model_matrices`]); `i == len()`
    /// gives the joints of all characters together.
    pub fn joint_start(&self, i: usize) -> usize {
        self.joint_starts[i]
    }

    /// The character frame of character `i` ([`crate::bind::character_frame`]): on the
    /// ground under its pelvis track, turned by its heading, model units.
    pub fn character_frame(&self, i: usize) -> Isometry3<f64> {
        character_frame(&self.locomotion[i])
    }

    fn output_frame(&self, i: usize) -> Option<Isometry3<f64>> {
        match self.root_motion {
            RootMotion::Integrated => None,
            RootMotion::Reported => Some(self.character_frame(i)),
        }
    }

    /// Check a flat output of `floats` per unit, `units` units.
    fn check_flat(
        out: &[f32],
        floats: usize,
        units: usize,
        what: &str,
    ) -> Result<(), RuntimeError> {
        if out.len() != floats * units {
            return Err(param(
                "out",
                format!(
                    "holds {} floats; {units} {what} need {} ({floats} each)",
                    out.len(),
                    floats * units
                ),
            ));
        }
        Ok(())
    }

    /// Run `job` for every character over its part of the flat per-joint output `out`
    /// (`per` floats a joint): in chunks on all cores when stepping in parallel and every
    /// character has the same joint count (each thread with its own scratch), else in turn.
    fn per_joint_output(
        &self,
        per: usize,
        length_scale: f64,
        scratch: &mut BindScratch,
        out: &mut [f32],
        job: OutputJob,
    ) -> Result<(), RuntimeError> {
        let n = self.len();
        Self::check_flat(out, per, self.joint_starts[n], "joints")?;
        let one = |i: usize, scratch: &mut BindScratch, o: &mut [f32]| {
            let pose = &self.poses[i];
            job(
                &self.models[pose.model],
                pose,
                self.output_frame(i).as_ref(),
                length_scale,
                scratch,
                o,
            )
        };
        #[cfg(feature = "parallel")]
        {
            if let (true, Some(joints @ 1..)) = (self.parallel, self.uniform_joints) {
                use rayon::prelude::*;
                thread_local! {
                    static SCRATCH: std::cell::RefCell<BindScratch> =
                        std::cell::RefCell::new(BindScratch::default());
                }
                const CHUNK: usize = 256;
                return out
                    .par_chunks_mut(CHUNK * joints * per)
                    .enumerate()
                    .try_for_each(|(c, o)| {
                        SCRATCH.with(|s| {
                            let s = &mut s.borrow_mut();
                            for (k, oo) in o.chunks_exact_mut(joints * per).enumerate() {
                                one(c * CHUNK + k, s, oo)?;
                            }
                            Ok(())
                        })
                    });
            }
        }
        for i in 0..n {
            let (a, b) = (self.joint_starts[i], self.joint_starts[i + 1]);
            one(i, scratch, &mut out[a * per..b * per])?;
        }
        Ok(())
    }

    /// Job: every character's local transforms on its bind skeleton into `out`
    /// ([`TRANSFORM_FLOATS`] per joint: translation, quaternion `x y z w`; character `i`'s
    /// joints from [`Crowd::joint_start`]), the roots' in the world or, with
    /// [`RootMotion::Reported`], relative to each character frame. Translations are in model
    /// units times `length_scale`. Errors name `out` when its length is not
    /// `joint_start(len()) * TRANSFORM_FLOATS`. On all cores with [`Crowd::set_parallel`].
    pub fn write_local_transforms(
        &self,
        length_scale: f64,
        scratch: &mut BindScratch,
        out: &mut [f32],
    ) -> Result<(), RuntimeError> {
        self.per_joint_output(
            TRANSFORM_FLOATS,
            length_scale,
            scratch,
            out,
            crate::bind::local_transforms,
        )
    }

    /// Job: every character's model-space matrices into `out` ([`MATRIX_FLOATS`] per joint,
    /// column-major; the world, or each character frame with [`RootMotion::Reported`]), laid
    /// out as [`Crowd::write_local_transforms`]'s.
    pub fn write_model_matrices(
        &self,
        length_scale: f64,
        scratch: &mut BindScratch,
        out: &mut [f32],
    ) -> Result<(), RuntimeError> {
        self.per_joint_output(
            MATRIX_FLOATS,
            length_scale,
            scratch,
            out,
            crate::bind::model_matrices,
        )
    }

    /// Job: every character's root transform in the world (its character frame:
    /// [`TRANSFORM_FLOATS`] per character) into `out`.
    pub fn write_root_transforms(
        &self,
        length_scale: f64,
        out: &mut [f32],
    ) -> Result<(), RuntimeError> {
        Self::check_flat(out, TRANSFORM_FLOATS, self.len(), "characters")?;
        for (o, l) in out.chunks_exact_mut(TRANSFORM_FLOATS).zip(&self.locomotion) {
            crate::bind::write_transform(&character_frame(l), length_scale, o);
        }
        Ok(())
    }

    /// Job: every character's root motion over the last step ([`ROOT_MOTION_FLOATS`] per
    /// character: the displacement in its character frame before the step, times
    /// `length_scale`, and its turn in radians) into `out`. A teleport
    /// ([`Crowd::set_position`], [`Crowd::set_heading`]) is not part of it.
    pub fn write_root_motion(
        &self,
        length_scale: f64,
        out: &mut [f32],
    ) -> Result<(), RuntimeError> {
        Self::check_flat(out, ROOT_MOTION_FLOATS, self.len(), "characters")?;
        for ((o, l), p) in out
            .chunks_exact_mut(ROOT_MOTION_FLOATS)
            .zip(&self.locomotion)
            .zip(&self.last_place)
        {
            let before = crate::bind::ground_frame([p[0], p[1]], p[2]);
            crate::bind::root_motion(&before, &character_frame(l), length_scale, o);
        }
        Ok(())
    }

    /// Teleport character `i` to the ground point `(x, z)` (model units), keeping its
    /// heading: its pose, its held feet and its last place move with it, so the feet stay
    /// held (where they now are) and the next root motion does not contain the jump. A
    /// controller that steers it (navigation) keeps its own goals. Errors name `i` or the
    /// position when it is not finite.
    pub fn set_position(&mut self, i: usize, x: f64, z: f64) -> Result<(), RuntimeError> {
        let h = self.character_at(i)?.heading_rad;
        self.teleport(i, [x, z], h)
    }

    /// Turn character `i` to face `heading_rad` about +Y on the spot (a teleport, as
    /// [`Crowd::set_position`]): its pose, held feet and asked heading turn with it.
    pub fn set_heading(&mut self, i: usize, heading_rad: f64) -> Result<(), RuntimeError> {
        let xz = self.character_at(i)?.root_xz;
        self.teleport(i, xz, heading_rad)
    }

    fn character_at(&self, i: usize) -> Result<&Locomotion, RuntimeError> {
        self.locomotion.get(i).ok_or_else(|| {
            param(
                "character",
                format!("{i} is not one of the {} characters", self.len()),
            )
        })
    }

    fn teleport(
        &mut self,
        i: usize,
        to_xz: [f64; 2],
        heading_rad: f64,
    ) -> Result<(), RuntimeError> {
        if !(to_xz.iter().all(|v| v.is_finite()) && heading_rad.is_finite()) {
            return Err(param(
                "position",
                format!(
                    "({}, {}) heading {heading_rad} rad must be finite",
                    to_xz[0], to_xz[1]
                ),
            ));
        }
        let l = &mut self.locomotion[i];
        let turn = heading_rad - l.heading_rad;
        let m = GroundMove {
            from_xz: l.root_xz,
            to_xz,
            turn_sin_cos: turn.sin_cos(),
        };
        l.root_xz = to_xz;
        l.heading_rad = heading_rad;
        l.heading_sin_cos = heading_rad.sin_cos();
        for f in &mut l.feet {
            f.moved(&m);
        }
        let pose = &mut self.poses[i];
        let p = m.point([
            pose.root_position.x,
            pose.root_position.y,
            pose.root_position.z,
        ]);
        pose.root_position = Vector3::from(p);
        pose.heading_rad += turn;
        let last = &mut self.last_place[i];
        let q = m.point([last[0], 0.0, last[1]]);
        *last = [q[0], q[2], last[2] + turn];
        if let Some(h) = self.inputs[i].heading_rad.as_mut() {
            *h += turn;
        }
        self.overlays.moved(i, &m);
        Ok(())
    }

    /// The model a character plays.
    pub fn model_of(&self, i: usize) -> &Primitive {
        self.models[self.poses[i].model].primitive()
    }

    /// The runtime form of the model a character plays.
    pub fn character_model(&self, i: usize) -> &CharacterModel {
        &self.models[self.poses[i].model]
    }

    fn update_poses(&mut self, frame_time_secs: f64) {
        for (d, p) in self.foot_decay.iter_mut().zip(&self.foot_params) {
            if d.frame_time_secs != frame_time_secs {
                *d = p.decay(frame_time_secs);
            }
        }
        let state = self.sim.state();
        let ctx = context(
            &self.models,
            &self.foot_params,
            &self.foot_decay,
            self.foot_ik,
            self.heading,
            frame_time_secs,
            self.sim.time_secs(),
        );
        // Below a few thousand characters waking the other threads costs more than it saves.
        #[cfg(feature = "parallel")]
        if self.parallel && self.locomotion.len() >= 4096 {
            use rayon::prelude::*;
            const CHUNK: usize = 512;
            self.locomotion
                .par_chunks_mut(CHUNK)
                .zip(self.poses.par_chunks_mut(CHUNK))
                .zip(self.phases.par_chunks_mut(CHUNK))
                .zip(self.last_phase.par_chunks_mut(CHUNK))
                .zip(state.par_chunks(CHUNK))
                .zip(
                    self.inputs
                        .par_chunks(CHUNK)
                        .zip(self.styles.par_chunks(CHUNK)),
                )
                .for_each(|(((((loco, pose), phase), last), z), (input, style))| {
                    let mut chunk = Chunk {
                        loco,
                        pose,
                        phase,
                        last,
                        state: z,
                        input,
                        style,
                    };
                    update_chunk(&ctx, &mut chunk);
                });
            return;
        }
        let mut chunk = Chunk {
            loco: &mut self.locomotion,
            pose: &mut self.poses,
            phase: &mut self.phases,
            last: &mut self.last_phase,
            state,
            input: &self.inputs,
            style: &self.styles,
        };
        update_chunk(&ctx, &mut chunk);
    }
}

/// The stages' context of one frame.
fn context<'a>(
    models: &'a [Arc<CharacterModel>],
    foot_params: &'a [FootLockParams],
    foot_decay: &'a [FrameDecay],
    foot_ik: bool,
    heading: HeadingParams,
    frame_time_secs: f64,
    time_secs: f64,
) -> Context<'a> {
    Context {
        models,
        foot_params,
        foot_decay,
        foot_ik,
        heading,
        standing_heading: HeadingParams {
            max_turn_rate_rad_per_sec: heading.max_turn_rate_rad_per_sec / 3.0,
            ..heading
        },
        frame_time_secs,
        time_secs,
    }
}

/// The models a crowd can play: at least one, each a gait, with at most
/// [`MAX_CONTACT_POINTS`] contact points.
fn check_models(models: &[Arc<CharacterModel>]) -> Result<(), RuntimeError> {
    if models.is_empty() {
        return Err(param("models", "at least one model is needed"));
    }
    if let Some(m) = models
        .iter()
        .find(|m| !m.primitive().file.kind.is_periodic())
    {
        let f = &m.primitive().file;
        return Err(param(
            "models",
            format!(
                "the model of {} is {} (kind {}); a crowd plays gaits: play it with `primo play` (primo_runtime::record_once, record_gesture)",
                f.clip.name,
                if f.is_once() {
                    "a move played once"
                } else {
                    "a gesture"
                },
                f.kind.as_str()
            ),
        ));
    }
    if let Some(m) = models.iter().find(|m| m.points.len() > MAX_CONTACT_POINTS) {
        return Err(param(
            "models",
            format!(
                "a model has {} contact points; at most {MAX_CONTACT_POINTS}",
                m.points.len()
            ),
        ));
    }
    Ok(())
}
