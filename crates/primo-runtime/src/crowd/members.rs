//! Characters joining and leaving a running crowd ([`Crowd::add_character`],
//! [`Crowd::remove_character`]), and the handles ([`CharacterId`]) that name them across it.
//!
//! A character's index (its place in every per-character slice and flat output) moves when
//! others join or leave; its [`CharacterId`] does not: [`Crowd::index_of`] finds it. The
//! group's members keep their order (a chain or ring is coupled in index order) and the
//! leader, if any, stays last: a joining member is inserted before the leader, a leaving one
//! is taken out and the ones after it move down one index.
//!
//! The coupling graph follows ([`primo_dynamics::Graph::add_member`]): all-to-all couples
//! the newcomer to everyone, a chain appends it after its last member, a ring splices it
//! between the last and the first, a star makes it a leaf of the centre, an edge list gives
//! it no edges (it runs at its own frequency; a leader driving every member drives it too).
//! A leaving member's neighbours are joined (chain, ring: a ring of three becomes a chain of
//! two), a star's centre is replaced by the next member, an edge list loses its edges. The
//! leader can leave too (the group then runs without one); the group's last member cannot
//! (free the crowd instead). Everything pending for a character follows its index or goes
//! with it: oscillator events and perturbations, style and play events.
//!
//! Navigation ([`crate::Navigation`]) keeps its own per-character state: call
//! [`crate::Navigation::sync`] after characters join or leave.

use super::{Crowd, ground_place};
use crate::error::{RuntimeError, param};
use crate::locomotion::Locomotion;
use crate::pose::Pose;
use crate::stages::{Chunk, update_chunk};
use crate::style::{StyleMix, StyleState};
use nalgebra::Vector3;

/// A character's handle: stays the same while others join and leave (its index does not),
/// and is never given to another character of the crowd.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct CharacterId(pub u64);

/// A character to add to a running crowd ([`Crowd::add_character`]).
#[derive(Debug, Clone, PartialEq)]
pub struct NewCharacter {
    /// Which of the crowd's models it plays (an index into the models it was built with).
    pub model: usize,
    /// Where its root stands on the ground, `(x, z)`, model units.
    pub position_xz: [f64; 2],
    /// Its heading about +Y, radians (0 faces +Z).
    pub heading_rad: f64,
    /// Its style weights (`None`: its model's first style).
    pub style: Option<StyleMix>,
    /// Its oscillator's phase, radians (`None`: drawn from the crowd's seed and the
    /// character's handle, so runs repeat).
    pub phase_rad: Option<f64>,
    /// Multiplier of its model's eigenfrequency (as [`crate::CrowdParams::omega_scale`]).
    pub omega_scale: f64,
    /// A behaviour to command at once ([`Crowd::command`]: `gait` or an overlay's name).
    pub behaviour: Option<String>,
}

impl NewCharacter {
    /// A character of model `model` at `position_xz` facing `heading_rad`, of the model's
    /// first style, at a seeded phase, at the model's own frequency, with no behaviour.
    pub fn new(model: usize, position_xz: [f64; 2], heading_rad: f64) -> NewCharacter {
        NewCharacter {
            model,
            position_xz,
            heading_rad,
            style: None,
            phase_rad: None,
            omega_scale: 1.0,
            behaviour: None,
        }
    }
}

/// A phase in `[0, 2 pi)` from a seed and a handle (SplitMix64).
fn seeded_phase_rad(seed: u64, id: u64) -> f64 {
    let mut z = seed ^ id.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64 * std::f64::consts::TAU
}

/// An event's character after a character joined at `at`.
fn shift_up(c: &mut Option<usize>, at: usize) {
    if let Some(i) = c.as_mut()
        && *i >= at
    {
        *i += 1;
    }
}

/// An event's character after character `gone` left; `false` when it was that character's.
fn shift_down(c: &mut Option<usize>, gone: usize) -> bool {
    match c.as_mut() {
        Some(i) if *i == gone => false,
        Some(i) => {
            if *i > gone {
                *i -= 1;
            }
            true
        }
        None => true,
    }
}

impl Crowd {
    /// Every character's handle, in index order.
    pub fn ids(&self) -> &[CharacterId] {
        &self.ids
    }

    /// Character `i`'s handle (panics when `i >= len()`, as slice indexing does).
    pub fn character_id(&self, i: usize) -> CharacterId {
        self.ids[i]
    }

    /// The index of the character with handle `id` now, or `None` once it left.
    pub fn index_of(&self, id: CharacterId) -> Option<usize> {
        let group = &self.ids[..self.followers];
        match group.binary_search(&id) {
            Ok(i) => Some(i),
            Err(_) => (self.ids.len() > self.followers && self.ids[self.followers] == id)
                .then_some(self.followers),
        }
    }

    /// The number of models the crowd's characters may play ([`NewCharacter::model`]).
    pub fn model_count(&self) -> usize {
        self.models.len()
    }

    /// The crowd's model `k` (`None` beyond [`Crowd::model_count`]).
    pub fn model(&self, k: usize) -> Option<&crate::model::CharacterModel> {
        self.models.get(k).map(|m| &**m)
    }

    /// Add a character to the group between frames, coupled as the graph's kind says (module
    /// docs); its pose is computed at once. Returns its handle. Errors name the field: the
    /// model index, a position or heading that is not finite or outside
    /// [`crate::MAX_EXTENT`], a phase or frequency scale that is not finite, a style the
    /// model lacks, a behaviour the crowd does not know.
    pub fn add_character(&mut self, c: &NewCharacter) -> Result<CharacterId, RuntimeError> {
        let model = self.models.get(c.model).ok_or_else(|| {
            param(
                "model",
                format!(
                    "{} is not one of the crowd's {} models",
                    c.model,
                    self.models.len()
                ),
            )
        })?;
        if !(c
            .position_xz
            .iter()
            .all(|v| v.is_finite() && v.abs() <= super::MAX_EXTENT)
            && c.heading_rad.is_finite())
        {
            return Err(param(
                "position",
                format!(
                    "({}, {}) heading {} rad must be finite and within {:e}",
                    c.position_xz[0],
                    c.position_xz[1],
                    c.heading_rad,
                    super::MAX_EXTENT
                ),
            ));
        }
        if !(c.omega_scale.is_finite() && c.omega_scale > 0.0) {
            return Err(param(
                "omega_scale",
                format!("must be finite and > 0, got {}", c.omega_scale),
            ));
        }
        let id = CharacterId(self.next_id);
        let phase = c
            .phase_rad
            .unwrap_or_else(|| seeded_phase_rad(self.seed, id.0));
        if !phase.is_finite() {
            return Err(param("phase_rad", format!("must be finite, got {phase}")));
        }
        if let Some(mix) = &c.style
            && mix.max_style() >= model.style_count()
        {
            return Err(param(
                "style",
                format!(
                    "style {} of a model with {} styles",
                    mix.max_style(),
                    model.style_count()
                ),
            ));
        }
        if let Some(b) = &c.behaviour {
            self.commands.check(&self.overlays, b)?;
        }
        let omega = model.omega_rad_per_sec;
        let mu = self.sim.network().mu().first().copied().unwrap_or(1.0);
        let r = mu.sqrt();
        let at = self.sim.add_member(
            mu,
            omega * c.omega_scale,
            [r * phase.cos(), r * phase.sin()],
        )?;
        self.followers += 1;
        self.next_id += 1;
        self.ids.insert(at, id);
        self.locomotion
            .insert(at, Locomotion::new(c.position_xz, c.heading_rad));
        self.poses.insert(
            at,
            Pose {
                model: c.model,
                rotations_rad: vec![0.0; model.rotation_channels()],
                root_position: Vector3::zeros(),
                heading_rad: 0.0,
            },
        );
        self.phases.insert(at, 0.0);
        self.last_phase.insert(at, f64::NAN);
        self.inputs.insert(at, Default::default());
        self.cadence.insert(at, 1.0);
        self.styles.insert(at, StyleState::pure(0));
        self.style_omega.insert(at, omega);
        self.stand_hold.insert(at, false);
        self.stand_forced.insert(at, false);
        self.overlays.insert_character(at);
        self.commands.insert_character(at);
        for e in &mut self.style_events[self.next_style_event..] {
            shift_up(&mut e.character, at);
        }
        for e in &mut self.play_events[self.next_play_event..] {
            shift_up(&mut e.character, at);
        }
        self.pose_one(at);
        self.last_place
            .insert(at, ground_place(&self.locomotion[at]));
        self.index_joints();
        if let Some(mix) = c.style {
            self.set_style(at, mix)?;
        }
        if let Some(b) = &c.behaviour {
            self.command(at, b)?;
        }
        Ok(id)
    }

    /// Remove the character with handle `id` between frames (module docs: how the graph
    /// closes over the gap). Refuses a handle no longer in the crowd and the group's last
    /// member.
    pub fn remove_character(&mut self, id: CharacterId) -> Result<(), RuntimeError> {
        let i = self.index_of(id).ok_or_else(|| {
            param(
                "character",
                format!(
                    "handle {} is not in the crowd (it left, or never joined)",
                    id.0
                ),
            )
        })?;
        let leader = i >= self.followers;
        if !leader && self.followers == 1 {
            return Err(param(
                "character",
                "the group's last member cannot be removed (free the crowd instead)",
            ));
        }
        self.sim.remove_oscillator(i)?;
        if !leader {
            self.followers -= 1;
        }
        self.ids.remove(i);
        self.locomotion.remove(i);
        self.poses.remove(i);
        self.phases.remove(i);
        self.last_phase.remove(i);
        self.inputs.remove(i);
        self.cadence.remove(i);
        self.styles.remove(i);
        self.style_omega.remove(i);
        self.stand_hold.remove(i);
        self.stand_forced.remove(i);
        self.last_place.remove(i);
        self.overlays.remove_character(i);
        self.commands.remove_character(i);
        let pending = self.style_events.split_off(self.next_style_event);
        self.style_events.extend(
            pending
                .into_iter()
                .filter_map(|mut e| shift_down(&mut e.character, i).then_some(e)),
        );
        let pending = self.play_events.split_off(self.next_play_event);
        self.play_events.extend(
            pending
                .into_iter()
                .filter_map(|mut e| shift_down(&mut e.character, i).then_some(e)),
        );
        self.index_joints();
        Ok(())
    }

    /// Character `i`'s pose, phase and place from its oscillator state now, as a frame of no
    /// time computes them (for a character that just joined).
    fn pose_one(&mut self, i: usize) {
        let decay: Vec<_> = self.foot_params.iter().map(|p| p.decay(0.0)).collect();
        let ctx = super::context(
            &self.models,
            &self.foot_params,
            &decay,
            self.foot_ik,
            self.heading,
            0.0,
            self.sim.time_secs(),
        );
        let r = i..i + 1;
        let mut chunk = Chunk {
            loco: &mut self.locomotion[r.clone()],
            pose: &mut self.poses[r.clone()],
            phase: &mut self.phases[r.clone()],
            last: &mut self.last_phase[r.clone()],
            state: &self.sim.state()[r.clone()],
            input: &self.inputs[r.clone()],
            style: &self.styles[r],
        };
        update_chunk(&ctx, &mut chunk);
    }
}
