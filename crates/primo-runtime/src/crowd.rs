//! The crowd: oscillators, poses and root motion of N characters.

use crate::baked::BakedPrimitive;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use primo_bvh::{Channel, EulerOrder, Joint};
use primo_dynamics::{
    DynamicsError, Event, Graph, Integrator, Leader, Network, Simulation, kuramoto_dispersion,
};
use primo_model::Primitive;

/// Errors building or stepping a crowd.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// A parameter is impossible.
    #[error("invalid {name}: {message}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Why.
        message: String,
    },
    /// From the dynamics.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
}

fn param(name: &'static str, message: impl Into<String>) -> RuntimeError {
    RuntimeError::InvalidParameter {
        name,
        message: message.into(),
    }
}

/// How characters are placed at the start.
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
    /// Heading of every character about +Y, radians.
    pub heading_rad: f64,
    /// Seed of the random initial phases.
    pub seed: u64,
    /// Events on the timeline.
    pub events: Vec<Event>,
}

impl CrowdParams {
    /// Defaults for a graph and gain: no leader, random phases (seed 1), a line 100 units apart.
    pub fn new(graph: Graph, k: f64) -> CrowdParams {
        CrowdParams {
            graph,
            k,
            leader_alpha: None,
            omega_scale: Vec::new(),
            initial_phases_rad: Vec::new(),
            spacing: 100.0,
            formation: Formation::Line,
            heading_rad: 0.0,
            seed: 1,
            events: Vec::new(),
        }
    }
}

/// One character's pose this frame: every joint's Euler angles and the root position.
/// Quaternions, world transforms and whole BVH rows on request ([`Crowd::local_rotations`],
/// [`Crowd::world_from_joint`], [`Crowd::bvh_row`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    /// Which model it plays.
    pub model: usize,
    /// Every rotation channel of its skeleton in BVH row order (joint by joint, each joint's
    /// channels in its own Euler order), radians; the pelvis's include the heading.
    /// [`Crowd::rotation_range`] gives one joint's part.
    pub rotations_rad: Vec<f64>,
    /// World position of the pelvis joint.
    pub root_position: Vector3<f64>,
}

#[derive(Clone)]
struct ModelData {
    /// Per cell: every rotation channel in row order (radians), then the two feet's positions
    /// relative to the pelvis.
    baked: BakedPrimitive,
    joints: Vec<Joint>,
    /// Per joint: its rotation channels' range in `Pose::rotations_rad`.
    rotation_range: Vec<std::ops::Range<usize>>,
    /// Per rotation channel: its index in the BVH row.
    row_of_rotation: Vec<usize>,
    /// Per joint: its translation from the parent (offset, or its static position channels).
    parent_from_joint_translation: Vec<Vector3<f64>>,
    /// The static BVH row (offsets in position channels, means in rotation channels).
    base_row: Vec<f64>,
    pelvis: usize,
    pelvis_order: Option<EulerOrder>,
    contacts: [Vec<[f64; 2]>; 2],
    bob: Vec<f64>,
    height_mean: f64,
}

#[derive(Clone)]
struct CharacterState {
    root_xz: [f64; 2],
    stance: Option<usize>,
    anchor_xz: [f64; 2],
    feet_world: [Vector3<f64>; 2],
}

/// A group of characters on coupled oscillators. Cloning copies the whole state (a clone
/// steps exactly as the original would).
#[derive(Clone)]
pub struct Crowd {
    sim: Simulation,
    models: Vec<ModelData>,
    characters: Vec<CharacterState>,
    poses: Vec<Pose>,
    heading: UnitQuaternion<f64>,
    phases: Vec<f64>,
    followers: usize,
    #[cfg_attr(not(feature = "parallel"), allow(dead_code))]
    parallel: bool,
}

fn model_data(p: Primitive) -> ModelData {
    let joints = p.file.bvh_skeleton().joints;
    let row_len: usize = joints.iter().map(|j| j.channels.len()).sum();
    let mut base_row = vec![0.0; row_len];
    for j in &joints {
        for (k, c) in j.channels.iter().enumerate() {
            if let Channel::Position(a) = c {
                base_row[j.first_channel + k] = j.offset[a.index()];
            }
        }
    }
    let row_of_channel: Vec<usize> = p
        .file
        .channels
        .iter()
        .map(|c| {
            let j = &joints[c.joint];
            let ch = Channel::from_name(c.channel.as_bytes());
            j.first_channel + j.channels.iter().position(|x| Some(*x) == ch).unwrap_or(0)
        })
        .collect();
    for (c, &r) in p.file.channels.iter().zip(&row_of_channel) {
        base_row[r] = c.mean_rad.to_degrees();
    }
    let mut row_of_rotation = Vec::new();
    let mut rotation_range = Vec::with_capacity(joints.len());
    for j in &joints {
        let start = row_of_rotation.len();
        for (k, c) in j.channels.iter().enumerate() {
            if c.is_rotation() {
                row_of_rotation.push(j.first_channel + k);
            }
        }
        rotation_range.push(start..row_of_rotation.len());
    }
    let n_rot = row_of_rotation.len();
    // Which model channel drives each rotation slot (the model file lists every one).
    let mut channel_of_slot: Vec<Option<usize>> = vec![None; n_rot];
    for (c, &r) in row_of_channel.iter().enumerate() {
        if let Ok(slot) = row_of_rotation.binary_search(&r) {
            channel_of_slot[slot] = Some(c);
        }
    }
    let pelvis = p.file.root_motion.pelvis_joint;
    let pelvis_order = joints[pelvis].euler_order();
    let feet = [
        p.file.feet.first().map(|f| f.joint).unwrap_or(pelvis),
        p.file.feet.get(1).map(|f| f.joint).unwrap_or(pelvis),
    ];
    let contacts = [
        p.file
            .feet
            .first()
            .map(|f| f.contact.clone())
            .unwrap_or_default(),
        p.file
            .feet
            .get(1)
            .map(|f| f.contact.clone())
            .unwrap_or_default(),
    ];
    let bob = p.file.root_motion.bob.clone();
    let height_mean = p.file.root_motion.height_mean;
    let mut on_chain = vec![false; joints.len()];
    on_chain[pelvis] = true;
    for &f in &feet {
        let mut j = Some(f);
        while let Some(i) = j {
            if i == pelvis {
                break;
            }
            on_chain[i] = true;
            j = joints[i].parent;
        }
    }
    let fk_chain: Vec<usize> = (0..joints.len()).filter(|&i| on_chain[i]).collect();
    // Bake each foot's position relative to the pelvis (pelvis rotation included, heading and
    // translation excluded) alongside the angles: a function of the oscillator state alone.
    let baked = {
        let joints = &joints;
        let row_of_channel = &row_of_channel;
        let base_row = &base_row;
        let fk_chain = &fk_chain;
        let mut world = vec![Isometry3::identity(); joints.len()];
        let row_of_rotation = &row_of_rotation;
        let channel_of_slot = &channel_of_slot;
        let mut row = base_row.clone();
        let mut cell_fn = move |angles: &[f64], cell: &mut [f64]| {
            let (rot, out) = cell.split_at_mut(n_rot);
            for ((v, c), &r) in rot.iter_mut().zip(channel_of_slot).zip(row_of_rotation) {
                *v = match c {
                    Some(c) => angles[*c],
                    None => base_row[r].to_radians(),
                };
            }
            row.copy_from_slice(base_row);
            for (c, &r) in row_of_channel.iter().enumerate() {
                row[r] = angles[c].to_degrees();
            }
            for &ji in fk_chain {
                let j = &joints[ji];
                let mut local = primo_bvh::parent_from_joint(j, &row);
                if ji == pelvis {
                    local.translation = Translation3::identity();
                }
                world[ji] = match j.parent {
                    Some(par) if ji != pelvis => world[par] * local,
                    _ => local,
                };
            }
            for (k, &f) in feet.iter().enumerate() {
                let v = world[f].translation.vector;
                out[3 * k..3 * k + 3].copy_from_slice(&[v.x, v.y, v.z]);
            }
        };
        BakedPrimitive::with_layout(p, n_rot + 6, &mut cell_fn)
    };
    let parent_from_joint_translation = joints
        .iter()
        .map(|j| {
            primo_bvh::parent_from_joint(j, &base_row)
                .translation
                .vector
        })
        .collect();
    ModelData {
        baked,
        joints,
        rotation_range,
        row_of_rotation,
        parent_from_joint_translation,
        base_row,
        pelvis,
        pelvis_order,
        contacts,
        bob,
        height_mean,
    }
}

/// Largest extent of a formation (spacing times characters), model units: positions stay
/// far from overflow and BVH text stays readable.
pub const MAX_EXTENT: f64 = 1e12;

fn in_contact(intervals: &[[f64; 2]], phase_cycles: f64) -> bool {
    intervals.iter().any(|iv| {
        (phase_cycles >= iv[0] && phase_cycles < iv[1])
            || (phase_cycles + 1.0 >= iv[0] && phase_cycles + 1.0 < iv[1])
    })
}

impl Crowd {
    /// Build a crowd: character `i` plays `models[i % models.len()]`; with a leader, the
    /// leader is the last character.
    pub fn new(models: Vec<Primitive>, params: CrowdParams) -> Result<Crowd, RuntimeError> {
        if models.is_empty() {
            return Err(param("models", "at least one model is needed"));
        }
        let followers = params.graph.len();
        if followers == 0 {
            return Err(param("characters", "must be at least 1"));
        }
        if !(params.spacing.is_finite() && params.spacing >= 0.0) {
            return Err(param(
                "spacing",
                format!("must be finite and >= 0, got {}", params.spacing),
            ));
        }
        if !params.heading_rad.is_finite() {
            return Err(param("heading", "must be finite"));
        }
        let n = followers + usize::from(params.leader_alpha.is_some());
        if params.spacing * n as f64 > MAX_EXTENT {
            return Err(param(
                "spacing",
                format!(
                    "{:e} for {n} characters puts them {:e} units apart; the formation must fit in {MAX_EXTENT:e}",
                    params.spacing,
                    params.spacing * n as f64
                ),
            ));
        }
        if !params.omega_scale.is_empty() && params.omega_scale.len() != n {
            return Err(param(
                "omega scale",
                format!("{} values for {n} characters", params.omega_scale.len()),
            ));
        }
        if params
            .omega_scale
            .iter()
            .any(|s| !(s.is_finite() && *s > 0.0))
        {
            return Err(param("omega scale", "values must be finite and > 0"));
        }
        if !params.initial_phases_rad.is_empty() && params.initial_phases_rad.len() != n {
            return Err(param(
                "initial phases",
                format!(
                    "{} values for {n} characters",
                    params.initial_phases_rad.len()
                ),
            ));
        }
        if params.initial_phases_rad.iter().any(|p| !p.is_finite()) {
            return Err(param("initial phases", "must be finite"));
        }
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
            net.set_omega(i, m.file.omega_rad_per_sec * scale)?;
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
        let models: Vec<ModelData> = models.into_iter().map(model_data).collect();
        let cols = (n as f64).sqrt().ceil() as usize;
        let characters = (0..n)
            .map(|i| {
                let (x, z) = match params.formation {
                    Formation::Line => (i as f64 * params.spacing, 0.0),
                    Formation::Grid => (
                        (i % cols) as f64 * params.spacing,
                        (i / cols) as f64 * params.spacing,
                    ),
                };
                CharacterState {
                    root_xz: [x, z],
                    stance: None,
                    anchor_xz: [0.0, 0.0],
                    feet_world: [Vector3::zeros(); 2],
                }
            })
            .collect();
        let poses = (0..n)
            .map(|i| {
                let m = &models[i % models.len()];
                Pose {
                    model: i % models.len(),
                    rotations_rad: vec![0.0; m.row_of_rotation.len()],
                    root_position: Vector3::zeros(),
                }
            })
            .collect();
        let mut crowd = Crowd {
            sim,
            models,
            characters,
            poses,
            heading: UnitQuaternion::from_axis_angle(&Vector3::y_axis(), params.heading_rad),
            phases: vec![0.0; n],
            followers,
            parallel: false,
        };
        crowd.update_poses();
        Ok(crowd)
    }

    /// Bytes a crowd of `characters` playing `models` (in turn) allocates, estimated from its
    /// layout: each model's baked table plus, per character, its pose, oscillator and
    /// integrator buffers. For refusing a crowd that would not fit before building it.
    pub fn estimate_bytes(models: &[Primitive], characters: usize) -> u64 {
        let rotations = |m: &Primitive| -> u64 {
            m.file
                .skeleton
                .joints
                .iter()
                .map(|j| {
                    j.channels
                        .iter()
                        .filter(|c| c.to_ascii_lowercase().ends_with("rotation"))
                        .count() as u64
                })
                .sum()
        };
        let tables: u64 = models
            .iter()
            .map(|m| crate::baked::table_bytes(rotations(m) as usize + 6) + 4096)
            .sum();
        let per_character: u64 = if models.is_empty() {
            0
        } else {
            models.iter().map(|m| 8 * rotations(m)).max().unwrap_or(0) + 400
        };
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
        self.characters.len()
    }

    /// Never true.
    pub fn is_empty(&self) -> bool {
        self.characters.is_empty()
    }

    /// Advance by `frame_time_secs` and update every pose.
    pub fn step(&mut self, frame_time_secs: f64) -> Result<(), RuntimeError> {
        self.sim.step(frame_time_secs)?;
        self.update_poses();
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

    /// World positions of character `i`'s two feet (left, right) and the stance foot (0, 1).
    pub fn feet(&self, i: usize) -> ([Vector3<f64>; 2], Option<usize>) {
        let c = &self.characters[i];
        (c.feet_world, c.stance)
    }

    /// Local rotations (parent from joint) of every joint of character `i`, written into
    /// `out` (resized to the joint count; allocation-free when it already fits).
    pub fn local_rotations(&self, i: usize, out: &mut Vec<UnitQuaternion<f64>>) {
        let pose = &self.poses[i];
        let m = &self.models[pose.model];
        out.resize(m.joints.len(), UnitQuaternion::identity());
        for ((o, j), range) in out.iter_mut().zip(&m.joints).zip(&m.rotation_range) {
            *o = rotation_of(j, &pose.rotations_rad[range.clone()]);
        }
    }

    /// World transforms of every joint of character `i` (heading and translation included),
    /// written into `out` (resized to the joint count).
    pub fn world_from_joint(&self, i: usize, out: &mut Vec<Isometry3<f64>>) {
        let pose = &self.poses[i];
        let m = &self.models[pose.model];
        out.resize(m.joints.len(), Isometry3::identity());
        for (ji, j) in m.joints.iter().enumerate() {
            let q = rotation_of(j, &pose.rotations_rad[m.rotation_range[ji].clone()]);
            let t = if ji == m.pelvis {
                pose.root_position
            } else {
                m.parent_from_joint_translation[ji]
            };
            let local = Isometry3::from_parts(Translation3::from(t), q);
            out[ji] = match j.parent {
                Some(p) if ji != m.pelvis => out[p] * local,
                _ => local,
            };
        }
    }

    /// Character `i`'s BVH motion row for its model's skeleton ([`Crowd::skeleton`]): angles
    /// in degrees, positions in model units, heading and translation included. `out` is
    /// resized to the row length (allocation-free when it already fits).
    pub fn bvh_row(&self, i: usize, out: &mut Vec<f64>) {
        let pose = &self.poses[i];
        let m = &self.models[pose.model];
        out.clear();
        out.extend_from_slice(&m.base_row);
        for (&r, v) in m.row_of_rotation.iter().zip(&pose.rotations_rad) {
            out[r] = v.to_degrees();
        }
        let pj = &m.joints[m.pelvis];
        for (k, c) in pj.channels.iter().enumerate() {
            if let Channel::Position(a) = c {
                out[pj.first_channel + k] = pose.root_position[a.index()];
            }
        }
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

    /// The joints of the skeleton character `i` plays (BVH hierarchy order).
    pub fn skeleton(&self, i: usize) -> &[Joint] {
        &self.models[self.poses[i].model].joints
    }

    /// The model a character plays.
    pub fn model_of(&self, i: usize) -> &Primitive {
        &self.models[self.poses[i].model].baked.primitive
    }

    fn update_poses(&mut self) {
        let state = self.sim.state();
        let models = &self.models;
        let heading = self.heading;
        // Below a few thousand characters waking the other threads costs more than it saves.
        #[cfg(feature = "parallel")]
        if self.parallel && self.characters.len() >= 4096 {
            use rayon::prelude::*;
            self.characters
                .par_iter_mut()
                .zip(self.poses.par_iter_mut())
                .zip(self.phases.par_iter_mut())
                .zip(state.par_iter())
                .with_min_len(256)
                .for_each(|(((ch, pose), phase), z)| {
                    update_one(models, heading, ch, pose, phase, *z)
                });
            return;
        }
        for (((ch, pose), phase), z) in self
            .characters
            .iter_mut()
            .zip(self.poses.iter_mut())
            .zip(self.phases.iter_mut())
            .zip(state)
        {
            update_one(models, heading, ch, pose, phase, *z);
        }
    }
}

/// One character's pose (and phase) from its oscillator state `z`: every rotation channel
/// from one table lookup, then root motion from the baked feet.
fn update_one(
    models: &[ModelData],
    heading: UnitQuaternion<f64>,
    ch: &mut CharacterState,
    pose: &mut Pose,
    phase_rad: &mut f64,
    z: [f64; 2],
) {
    let m = &models[pose.model];
    let phase = z[1].atan2(z[0]);
    *phase_rad = phase;
    // Every rotation channel, and the feet relative to the pelvis.
    let mut feet_rel = [0.0; 6];
    m.baked.lookup_polar_into(
        (z[0] * z[0] + z[1] * z[1]).sqrt(),
        phase,
        &mut pose.rotations_rad,
        &mut feet_rel,
    );
    let phase_cycles = crate::baked::cycle_fraction(phase);
    let nb = m.bob.len();
    let bob = if nb == 0 {
        0.0
    } else {
        let f = phase_cycles * nb as f64;
        let k = (f as usize).min(nb - 1);
        let a = f - k as f64;
        let next = if k + 1 == nb { 0 } else { k + 1 };
        m.bob[k] * (1.0 - a) + m.bob[next] * a
    };
    let height = m.height_mean + bob;
    let rel = |k: usize| {
        heading * Vector3::new(feet_rel[3 * k], feet_rel[3 * k + 1], feet_rel[3 * k + 2])
    };
    let feet = [
        Vector3::new(ch.root_xz[0], height, ch.root_xz[1]) + rel(0),
        Vector3::new(ch.root_xz[0], height, ch.root_xz[1]) + rel(1),
    ];
    // Stance foot: learned contact phase, else the lower foot with hysteresis.
    let contact = [
        in_contact(&m.contacts[0], phase_cycles),
        in_contact(&m.contacts[1], phase_cycles),
    ];
    let stance = match (contact[0], contact[1], ch.stance) {
        (true, false, _) => 0,
        (false, true, _) => 1,
        (_, _, Some(s)) => {
            let other = 1 - s;
            if feet[other].y < feet[s].y - 0.5 {
                other
            } else {
                s
            }
        }
        (_, _, None) => usize::from(feet[1].y < feet[0].y),
    };
    if ch.stance == Some(stance) {
        // Keep the stance foot where it was: translate the root.
        let dx = ch.anchor_xz[0] - feet[stance].x;
        let dz = ch.anchor_xz[1] - feet[stance].z;
        ch.root_xz[0] += dx;
        ch.root_xz[1] += dz;
        for f in 0..2 {
            ch.feet_world[f] = feet[f] + Vector3::new(dx, 0.0, dz);
        }
    } else {
        ch.stance = Some(stance);
        ch.anchor_xz = [feet[stance].x, feet[stance].z];
        ch.feet_world = feet;
    }
    pose.root_position = Vector3::new(ch.root_xz[0], height, ch.root_xz[1]);
    // The pelvis's rotation with the heading (when there is one).
    if heading != UnitQuaternion::identity()
        && let Some(order) = m.pelvis_order
    {
        let range = m.rotation_range[m.pelvis].clone();
        let pj = &m.joints[m.pelvis];
        let q = heading * rotation_of(pj, &pose.rotations_rad[range.clone()]);
        pose.rotations_rad[range].copy_from_slice(&order.from_quaternion(&q));
    }
}

/// A joint's rotation from its rotation channels' angles (radians, in channel order).
fn rotation_of(joint: &Joint, angles_rad: &[f64]) -> UnitQuaternion<f64> {
    joint
        .rotation_axes()
        .zip(angles_rad)
        .fold(UnitQuaternion::identity(), |q, (a, &v)| {
            q * UnitQuaternion::from_axis_angle(&a.unit(), v)
        })
}
