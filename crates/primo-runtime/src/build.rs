//! Build: a model's immutable runtime form, [`CharacterModel`], made once from a
//! [`Primitive`] and shared by every character that plays it.
//!
//! * **Tables.** Every rotation channel's angle and every contact point's position relative
//!   to the pelvis (pelvis rotation included, heading and translation excluded) are baked onto
//!   one polar grid of the oscillator state ([`BakedPrimitive`]): per frame a character reads
//!   one table cell and does no forward kinematics.
//! * **Gait.** Over one cycle (512 phase bins) the feet on the ground at each phase are known
//!   (a foot is when any of its points' learned contact phases holds); the runtime stands the
//!   body on the lowest of their points (heel, toe or toe end) as the pose puts them, and the
//!   pelvis height is the one that puts that point on the ground (height 0). Where no point is in contact (the flight of a run) the pelvis follows the
//!   learned bob, shifted by a correction that is interpolated between the contact phases so
//!   the height is continuous.
//! * **Output.** The BVH skeleton written for the model is its portable form
//!   ([`PortableLayout`]): position channels on the root only, root OFFSET 0, in the model's
//!   own length unit. A joint the model learned in another Euler order than its source's
//!   (format version 4, `output_rotation_order`: away from gimbal lock) is written in its
//!   source's order again, re-expressed per row; tables, blends and IK work in the learned
//!   order.
//!
//! * **Styles.** A model of several styles (format version 2) is built as its first style
//!   (the top level of the file) plus one `CharacterModel` per other style
//!   ([`CharacterModel::style`]): each with its own tables, gait, speed and frequency, all on
//!   the one skeleton. A model of one style has no others and plays exactly as before.
//!
//! Only this module reads the model file's fields; the per-frame stages read the
//! `CharacterModel`.

use crate::baked::BakedPrimitive;
use crate::contact::MAX_POINTS;
use crate::error::{RuntimeError, param};
use crate::model::{CharacterModel, ContactPointInfo, MAX_PAIR_STYLES, StandPose};
use crate::root::GAIT_BINS;
use nalgebra::{Isometry3, Translation3, Vector3};
use primo_bvh::{Channel, LengthUnit, PortableLayout, Skeleton};
use primo_model::Primitive;
use std::f64::consts::TAU;
use std::ops::Range;

/// Per pair of styles `k < l` of `model`, on the tables' grid: `C_kl = P((a_k + a_l) / 2) -
/// (P(a_k) + P(a_l)) / 2`, with `a_k` style `k`'s angles in the cell and `P` the contact
/// points' forward kinematics ([`LegFk`](crate::legfk::LegFk)). Empty when the model has
/// one style or more than [`MAX_PAIR_STYLES`], or its legs cannot be walked.
fn pair_corrections(model: &CharacterModel) -> Vec<crate::baked::CellGrid> {
    let count = model.style_count();
    if !(2..=MAX_PAIR_STYLES).contains(&count) || !model.leg_fk.can_walk() {
        return Vec::new();
    }
    let (nc, np) = (model.rotation_channels(), model.points.len());
    let width = model.baked.width();
    let mut out = Vec::with_capacity(count * (count - 1) / 2);
    let (mut ca, mut cb) = (vec![0.0; width], vec![0.0; width]);
    let mut mid = vec![0.0; nc];
    let (mut pa, mut pb, mut pm) = (vec![0.0; 3 * np], vec![0.0; 3 * np], vec![0.0; 3 * np]);
    for k in 0..count {
        for l in k + 1..count {
            let (Some(sk), Some(sl)) = (model.style(k), model.style(l)) else {
                return Vec::new();
            };
            out.push(crate::baked::CellGrid::bake(3 * np, &mut |ir, ip, cell| {
                sk.baked.grid().cell_values(ir, ip, &mut ca);
                sl.baked.grid().cell_values(ir, ip, &mut cb);
                for ((m, a), b) in mid.iter_mut().zip(&ca[..nc]).zip(&cb[..nc]) {
                    *m = 0.5 * (a + b);
                }
                model.leg_fk.points_into(&ca[..nc], &mut pa);
                model.leg_fk.points_into(&cb[..nc], &mut pb);
                model.leg_fk.points_into(&mid, &mut pm);
                for (((c, m), a), b) in cell.iter_mut().zip(&pm).zip(&pa).zip(&pb) {
                    *c = m - 0.5 * (a + b);
                }
            }));
        }
    }
    out
}

fn in_contact(intervals: &[[f64; 2]], phase_cycles: f64) -> bool {
    intervals.iter().any(|iv| {
        (phase_cycles >= iv[0] && phase_cycles < iv[1])
            || (phase_cycles + 1.0 >= iv[0] && phase_cycles + 1.0 < iv[1])
    })
}

/// The model's contact points: each foot's `points`, or (files without them) the foot joint
/// during the foot's contact phases.
fn contact_points(p: &Primitive) -> Vec<ContactPointInfo> {
    let mut out = Vec::new();
    for (k, foot) in p.file.feet.iter().enumerate() {
        if foot.points.is_empty() {
            out.push(ContactPointInfo {
                foot: k,
                name: "heel".into(),
                joint: foot.joint,
                offset: Vector3::zeros(),
                contact: foot.contact.clone(),
            });
        }
        for pt in &foot.points {
            out.push(ContactPointInfo {
                foot: k,
                name: pt.name.clone(),
                joint: pt.joint,
                offset: Vector3::from(pt.offset),
                contact: pt.contact.clone(),
            });
        }
    }
    out
}

/// [`CharacterModel::body_radius`] of one style.
fn body_sweep(model: &CharacterModel) -> f64 {
    const PHASES: usize = 64;
    let nc = model.rotation_channels();
    let np = model.points.len();
    let (mut rot, mut rel) = (vec![0.0; nc], vec![0.0; 3 * np]);
    let mut world = Vec::new();
    let mut widest = 0.0f64;
    for k in 0..PHASES {
        let phase = TAU * k as f64 / PHASES as f64;
        model
            .baked
            .lookup_polar_into(1.0, phase, &mut rot, &mut rel);
        let pose = crate::pose::Pose {
            model: 0,
            rotations_rad: rot.clone(),
            root_position: Vector3::zeros(),
            heading_rad: 0.0,
        };
        crate::pose::world_from_joint(model, &pose, &mut world);
        for (j, w) in model.joints.iter().zip(&world) {
            let mut reach = |p: Vector3<f64>| widest = widest.max(p.x.hypot(p.z));
            reach(w.translation.vector);
            for e in &j.end_sites {
                reach((w * nalgebra::Point3::from(*e)).coords);
            }
        }
    }
    widest
}

/// The length unit of a model's skeleton (what its positions and the navigation's distances
/// are in).
pub fn length_unit(primitive: &Primitive) -> LengthUnit {
    match primitive.file.skeleton.unit.as_str() {
        "m" => LengthUnit::Metres,
        "in" => LengthUnit::Inches,
        _ => LengthUnit::Centimetres,
    }
}

/// What a model file or a character set gives a crowd ([`load_document`]).
#[derive(Debug, Clone)]
pub struct LoadedModel {
    /// The gait the characters walk: the file's model, or a set's first gait.
    pub model: CharacterModel,
    /// The gestures and moves a set's characters can play over it (its non-periodic
    /// behaviours, by name; [`crate::Crowd::add_overlay`]); empty for one model's file.
    pub overlays: Vec<(String, primo_model::ModelFile)>,
}

/// A model file or a character set made ready for a crowd: a set plays its first gait and
/// its gestures and moves become overlays. The one loader the browser engine and the C API
/// share.
pub fn load_document(doc: primo_model::Document) -> Result<LoadedModel, RuntimeError> {
    let (file, overlays) = match doc {
        primo_model::Document::Model(m) => (*m, Vec::new()),
        primo_model::Document::Set(set) => {
            let overlays = set
                .behaviours
                .iter()
                .filter(|b| !b.model.kind.is_periodic())
                .map(|b| (b.name.clone(), b.model.clone()))
                .collect();
            (set.pick(None)?, overlays)
        }
    };
    Ok(LoadedModel {
        model: CharacterModel::new(Primitive::new(file)?)?,
        overlays,
    })
}

impl CharacterModel {
    /// Build the runtime form of `primitive` (cost: one bake per style, 21 table rows of 512
    /// states, each row from the sources sampled on a finer circle; and the pair tables).
    pub fn new(primitive: Primitive) -> Result<CharacterModel, RuntimeError> {
        let style_names = primitive.file.style_names();
        let mut others = Vec::with_capacity(style_names.len().saturating_sub(1));
        // The styles share their sources: each circle of them is sampled once.
        let mut circles = primo_model::CircleCache::default();
        for k in 1..primitive.file.style_count() {
            let one = primitive
                .file
                .style_model(k)
                .ok_or_else(|| param("styles", format!("style {k} is missing")))?;
            let p = Primitive::new(one).map_err(|e| param("styles", e.to_string()))?;
            others.push(CharacterModel::one_style(p, &mut circles)?);
        }
        let mut model = CharacterModel::one_style(primitive, &mut circles)?;
        model.styles = others;
        model.style_names = style_names;
        model.pair_points = pair_corrections(&model);
        Ok(model)
    }

    /// Each contact point relative to the pelvis (3 values per point into `points`; pelvis
    /// rotation included, heading and translation not) where the rotation channels
    /// `rotations_rad` (pose order) put it: forward kinematics of the joints above it, as the
    /// tables were baked (the general chain walk, not the runtime's `legfk`, so tests check
    /// the runtime against it).
    pub fn contact_points_of(&self, rotations_rad: &[f64], points: &mut [f64]) {
        for ((p, chain), out) in self
            .points
            .iter()
            .zip(&self.point_chains)
            .zip(points.chunks_exact_mut(3))
        {
            let w = crate::footik::chain_world(self, chain, rotations_rad)
                .map(|w| w[chain.len() - 1] * nalgebra::Point3::from(p.offset))
                .unwrap_or_else(nalgebra::Point3::origin);
            out.copy_from_slice(w.coords.as_slice());
        }
    }

    /// The runtime form of one style.
    fn one_style(
        primitive: Primitive,
        circles: &mut primo_model::CircleCache,
    ) -> Result<CharacterModel, RuntimeError> {
        let file = &primitive.file;
        let unit = length_unit(&primitive);
        let joints = file.bvh_skeleton().joints.clone();
        let layout = RowLayout::of(file, &joints);
        let pelvis = file.root_motion.pelvis_joint;
        let pelvis_order = joints[pelvis].euler_order();
        let points = contact_points(&primitive);
        if points.len() > MAX_POINTS {
            return Err(param(
                "feet",
                format!("{} contact points; at most {MAX_POINTS}", points.len()),
            ));
        }
        let fk_chain = fk_chain(&joints, pelvis, &points);
        let baked = bake_tables(
            &primitive, &joints, &layout, &fk_chain, pelvis, &points, circles,
        );
        let RowLayout {
            base_row,
            row_of_rotation,
            rotation_range,
            slot_of_row,
            ..
        } = layout;
        let parent_from_joint_translation: Vec<Vector3<f64>> = joints
            .iter()
            .map(|j| {
                primo_bvh::parent_from_joint(j, &base_row)
                    .translation
                    .vector
            })
            .collect();
        let rm = &file.root_motion;
        let gait = GaitTables::of(&baked, row_of_rotation.len(), &points, rm, unit);
        // The learned root motion (format version 3), or for older files the track the
        // pinned supporting points produce over one cycle (the root motion of versions 1
        // and 2) with the gait table's heights.
        let root = match rm.stride_per_cycle {
            Some(s) if rm.ground_sway.len() == rm.bob.len() && !rm.bob.is_empty() => {
                crate::root::RootTrack::new(s, &rm.ground_sway, gait.bob_height)
            }
            _ => pinned_track(&gait.support, &gait.rel_by_bin, gait.pelvis_height),
        };
        let stride_per_cycle = root.stride_length();
        let output = PortableLayout::new(
            &Skeleton {
                joints: joints.clone(),
            },
            pelvis,
            Vector3::new(0.0, (rm.height_mean - rm.floor_height).max(1e-3), 0.0),
            &vec![false; joints.len()],
            &base_row,
        )?
        .with_output_orders(&file.output_rotation_orders(), &base_row)?;
        let point_chains = points
            .iter()
            .map(|p| chain_from_pelvis(&joints, pelvis, p.joint))
            .collect();
        let leg_fk = crate::legfk::LegFk::new(
            &fk_chain,
            &joints,
            pelvis,
            &rotation_range,
            &parent_from_joint_translation,
            &points,
        );
        let mut model = CharacterModel {
            baked,
            joints,
            rotation_range,
            row_of_rotation,
            slot_of_row,
            parent_from_joint_translation,
            base_row,
            pelvis,
            pelvis_order,
            points,
            support: gait.support,
            forward_speed_per_sec: rm.forward_speed_per_sec,
            heading_rate_rad_per_cycle: rm.heading_rate_rad_per_cycle,
            omega_rad_per_sec: file.omega_rad_per_sec,
            bind_by_row: output
                .skeleton()
                .joints
                .iter()
                .skip(1)
                .any(|j| j.channels.iter().any(|c| !c.is_rotation())),
            output,
            unit,
            legs: Vec::new(),
            leg_table: None,
            point_chains,
            leg_fk,
            stride_per_cycle,
            root,
            styles: Vec::new(),
            style_names: Vec::new(),
            pair_points: Vec::new(),
            stand: StandPose {
                rotations_rad: Vec::new(),
                rel: Vec::new(),
                height: 0.0,
            },
            body_radius: 0.0,
        };
        model.legs = crate::footik::legs(&model);
        model.leg_table = crate::footik::bake_leg_table(&model);
        model.stand = StandPose::of(&model);
        model.body_radius = body_sweep(&model);
        Ok(model)
    }

    /// Bytes a model's runtime form takes (its table dominates), for refusing a crowd that
    /// would not fit before building it.
    pub fn estimate_bytes(primitive: &Primitive) -> u64 {
        let rotations: usize = primitive
            .file
            .skeleton
            .joints
            .iter()
            .map(|j| {
                j.channels
                    .iter()
                    .filter(|c| c.to_ascii_lowercase().ends_with("rotation"))
                    .count()
            })
            .sum();
        let points: usize = primitive
            .file
            .feet
            .iter()
            .map(|f| f.points.len().max(1))
            .sum();
        let styles = primitive.file.style_count() as u64;
        let pairs = if (2..=MAX_PAIR_STYLES as u64).contains(&styles) {
            styles * (styles - 1) / 2 * crate::baked::table_bytes(3 * points)
        } else {
            0
        };
        (crate::baked::table_bytes(rotations + 3 * points) + 16 * GAIT_BINS as u64 + 4096) * styles
            + pairs
            + crate::baked::table_bytes(2 * crate::footik::LEG_TABLE_WIDTH)
    }

    /// What a character of this model with style weights `mix` shows at oscillator state
    /// `z`, before locomotion and foot clearance: every rotation channel (radians, pose
    /// order) into `rotations_rad` (`rotation_channels()` long) and each contact point
    /// relative to the pelvis into `points` (3 values per point). A mix naming a style the
    /// model lacks reads style 0 there.
    pub fn style_pose(
        &self,
        mix: &crate::style::StyleMix,
        z: [f64; 2],
        rotations_rad: &mut [f64],
        points: &mut [f64],
    ) {
        let st = crate::style::StyleState {
            from: *mix,
            to: *mix,
            start_secs: 0.0,
            duration_secs: 0.0,
        };
        let (r, phase) = ((z[0] * z[0] + z[1] * z[1]).sqrt(), z[1].atan2(z[0]));
        let plan = crate::blend::BlendPlan::new(self, &st, 0.0, r, phase);
        crate::blend::blend_styles(
            self,
            &plan,
            phase,
            rotations_rad,
            &mut points[..3 * self.points.len()],
        );
    }
}

/// Where a model's channels sit in its BVH row.
struct RowLayout {
    /// The static BVH row (offsets in position channels, means in rotation channels).
    base_row: Vec<f64>,
    /// Per model channel: its index in the row.
    row_of_channel: Vec<usize>,
    /// Per rotation slot (pose order): its index in the row.
    row_of_rotation: Vec<usize>,
    /// Per joint: its rotation slots.
    rotation_range: Vec<Range<usize>>,
    /// Per row index: its rotation slot (`u32::MAX` for position channels).
    slot_of_row: Vec<u32>,
    /// Per rotation slot: the model channel that drives it (the model file lists every one).
    channel_of_slot: Vec<Option<usize>>,
}

impl RowLayout {
    fn of(file: &primo_model::ModelFile, joints: &[primo_bvh::Joint]) -> RowLayout {
        let row_len: usize = joints.iter().map(|j| j.channels.len()).sum();
        let mut base_row = vec![0.0; row_len];
        for j in joints {
            for (k, c) in j.channels.iter().enumerate() {
                if let Channel::Position(a) = c {
                    base_row[j.first_channel + k] = j.offset[a.index()];
                }
            }
        }
        let row_of_channel: Vec<usize> = file
            .channels
            .iter()
            .map(|c| {
                let j = &joints[c.joint];
                let ch = Channel::from_name(c.channel.as_bytes());
                j.first_channel + j.channels.iter().position(|x| Some(*x) == ch).unwrap_or(0)
            })
            .collect();
        for (c, &r) in file.channels.iter().zip(&row_of_channel) {
            base_row[r] = c.mean_rad.to_degrees();
        }
        let mut row_of_rotation = Vec::new();
        let mut rotation_range = Vec::with_capacity(joints.len());
        for j in joints {
            let start = row_of_rotation.len();
            for (k, c) in j.channels.iter().enumerate() {
                if c.is_rotation() {
                    row_of_rotation.push(j.first_channel + k);
                }
            }
            rotation_range.push(start..row_of_rotation.len());
        }
        let mut slot_of_row = vec![u32::MAX; row_len];
        for (slot, &r) in row_of_rotation.iter().enumerate() {
            slot_of_row[r] = slot as u32;
        }
        let mut channel_of_slot: Vec<Option<usize>> = vec![None; row_of_rotation.len()];
        for (c, &r) in row_of_channel.iter().enumerate() {
            if let Ok(slot) = row_of_rotation.binary_search(&r) {
                channel_of_slot[slot] = Some(c);
            }
        }
        RowLayout {
            base_row,
            row_of_channel,
            row_of_rotation,
            rotation_range,
            slot_of_row,
            channel_of_slot,
        }
    }
}

/// The joints between the pelvis and the contact points (pelvis included), in skeleton
/// order: what the contact points' forward kinematics walks.
fn fk_chain(joints: &[primo_bvh::Joint], pelvis: usize, points: &[ContactPointInfo]) -> Vec<usize> {
    let mut on_chain = vec![false; joints.len()];
    on_chain[pelvis] = true;
    for p in points {
        let mut j = Some(p.joint);
        while let Some(i) = j {
            if i == pelvis {
                break;
            }
            on_chain[i] = true;
            j = joints[i].parent;
        }
    }
    (0..joints.len()).filter(|&i| on_chain[i]).collect()
}

/// The joints from the pelvis down to `joint` (pelvis first).
fn chain_from_pelvis(joints: &[primo_bvh::Joint], pelvis: usize, joint: usize) -> Vec<usize> {
    let mut chain = vec![joint];
    while chain[chain.len() - 1] != pelvis {
        match joints[chain[chain.len() - 1]].parent {
            Some(par) => chain.push(par),
            None => break,
        }
    }
    chain.reverse();
    chain
}

/// Bake one style's table: every rotation channel (radians, pose order) and every contact
/// point relative to the pelvis (pelvis rotation included, heading and translation not).
fn bake_tables(
    primitive: &Primitive,
    joints: &[primo_bvh::Joint],
    layout: &RowLayout,
    fk_chain: &[usize],
    pelvis: usize,
    points: &[ContactPointInfo],
    circles: &mut primo_model::CircleCache,
) -> BakedPrimitive {
    let n_rot = layout.row_of_rotation.len();
    let width = n_rot + 3 * points.len();
    let base_row = &layout.base_row;
    let mut world = vec![Isometry3::identity(); joints.len()];
    let mut row = base_row.clone();
    let mut cell_fn = |angles: &[f64], cell: &mut [f64]| {
        let (rot, out) = cell.split_at_mut(n_rot);
        for ((v, c), &r) in rot
            .iter_mut()
            .zip(&layout.channel_of_slot)
            .zip(&layout.row_of_rotation)
        {
            *v = match c {
                Some(c) => angles[*c],
                None => base_row[r].to_radians(),
            };
        }
        row.copy_from_slice(base_row);
        for (c, &r) in layout.row_of_channel.iter().enumerate() {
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
        for (k, p) in points.iter().enumerate() {
            let v = (world[p.joint] * nalgebra::Point3::from(p.offset)).coords;
            out[3 * k..3 * k + 3].copy_from_slice(&[v.x, v.y, v.z]);
        }
    };
    BakedPrimitive::with_layout_cached(primitive.clone(), width, &mut cell_fn, circles)
}

/// A style's gait over one cycle on the limit cycle, per phase bin.
struct GaitTables {
    /// Which contact points may support the body (bit `k`: point `k`).
    support: Vec<u8>,
    /// The pelvis height the supporting points (or the learned bob in flight) give.
    pelvis_height: Vec<f64>,
    /// The pelvis height of the learned bob.
    bob_height: Vec<f64>,
    /// The contact points relative to the pelvis.
    rel_by_bin: Vec<Vec<Vector3<f64>>>,
}

impl GaitTables {
    fn of(
        baked: &BakedPrimitive,
        n_rot: usize,
        points: &[ContactPointInfo],
        rm: &primo_model::RootMotion,
        unit: LengthUnit,
    ) -> GaitTables {
        let bob_at = |phase_cycles: f64| -> f64 {
            let nb = rm.bob.len();
            if nb == 0 {
                return 0.0;
            }
            let f = phase_cycles * nb as f64;
            let k = (f as usize).min(nb - 1);
            let a = f - k as f64;
            rm.bob[k] * (1.0 - a) + rm.bob[(k + 1) % nb] * a
        };
        let mut cell = vec![0.0; n_rot + 3 * points.len()];
        let mut rel = vec![Vector3::zeros(); points.len()];
        let mut support = vec![0u8; GAIT_BINS];
        let mut contact_height = vec![f64::NAN; GAIT_BINS];
        let mut bob_height = vec![0.0; GAIT_BINS];
        let mut rel_by_bin = Vec::with_capacity(GAIT_BINS);
        for b in 0..GAIT_BINS {
            let phase = b as f64 / GAIT_BINS as f64;
            baked.lookup_polar(1.0, TAU * phase, &mut cell);
            for (k, r) in rel.iter_mut().enumerate() {
                *r = Vector3::new(
                    cell[n_rot + 3 * k],
                    cell[n_rot + 3 * k + 1],
                    cell[n_rot + 3 * k + 2],
                );
            }
            // The points of the feet on the ground at this phase (a foot is on the ground
            // when any of its points is); the lowest of them supports the body.
            let foot_down = |f: usize| {
                points
                    .iter()
                    .any(|p| p.foot == f && in_contact(&p.contact, phase))
            };
            for (k, p) in points.iter().enumerate() {
                if foot_down(p.foot) {
                    support[b] |= 1 << k;
                }
            }
            if let Some(k) = lowest_of(support[b], &rel) {
                contact_height[b] = -rel[k].y;
            }
            bob_height[b] = rm.height_mean - rm.floor_height + bob_at(phase);
            rel_by_bin.push(rel.clone());
        }
        let mut pelvis_height = gait_heights(&contact_height, &bob_height);
        // A "flight" in which a foot is within a centimetre of the ground is a gap in the
        // learned contacts (noisy takes leave a few percent of a walk with neither foot
        // marked down): that foot is on the ground there.
        let touch = 0.01 / unit.metres_per_unit();
        let mut filled = false;
        for b in 0..GAIT_BINS {
            if support[b] != 0 {
                continue;
            }
            let all = u8::MAX >> (8 - points.len().min(8));
            if let Some(k) = lowest_of(all, &rel_by_bin[b])
                && pelvis_height[b] + rel_by_bin[b][k].y <= touch
            {
                let foot = points[k].foot;
                for (q, p) in points.iter().enumerate() {
                    if p.foot == foot {
                        support[b] |= 1 << q;
                    }
                }
                contact_height[b] = -rel_by_bin[b][k].y;
                filled = true;
            }
        }
        if filled {
            pelvis_height = gait_heights(&contact_height, &bob_height);
        }
        GaitTables {
            support,
            pelvis_height,
            bob_height,
            rel_by_bin,
        }
    }
}

/// The root track of a model without a learned one (format versions 1 and 2): per phase bin
/// the pelvis moves against the lowest supporting point as if it stood still (the step of a
/// bin whose support changes, or of a flight, is the mean step of the others), turned so the
/// stride is straight ahead along +Z.
fn pinned_track(
    support: &[u8],
    rel_by_bin: &[Vec<Vector3<f64>>],
    height: Vec<f64>,
) -> crate::root::RootTrack {
    let n = support.len();
    let steps: Vec<Option<Vector3<f64>>> = (0..n)
        .map(|b| {
            let next = (b + 1) % n;
            match (
                lowest_of(support[b], &rel_by_bin[b]),
                lowest_of(support[next], &rel_by_bin[next]),
            ) {
                (Some(k), Some(k2)) if k == k2 => Some(rel_by_bin[b][k] - rel_by_bin[next][k]),
                _ => None,
            }
        })
        .collect();
    let known: Vec<Vector3<f64>> = steps.iter().flatten().copied().collect();
    let fill = if known.is_empty() {
        Vector3::zeros()
    } else {
        known.iter().sum::<Vector3<f64>>() / known.len() as f64
    };
    let mut track = Vec::with_capacity(n);
    let mut at = Vector3::zeros();
    for s in &steps {
        track.push(at);
        at += s.unwrap_or(fill);
    }
    // `at` is now the stride; turn it onto +Z (the pinned walk of an older file may drift).
    let len = (at.x * at.x + at.z * at.z).sqrt();
    let (c, s) = if len > 0.0 {
        (at.z / len, at.x / len)
    } else {
        (1.0, 0.0)
    };
    let sway: Vec<[f64; 2]> = track
        .iter()
        .enumerate()
        .map(|(b, p)| {
            // Turned by -atan2(x, z): the stride becomes (0, len).
            let (x, z) = (c * p.x - s * p.z, s * p.x + c * p.z);
            [x, z - len * b as f64 / n as f64]
        })
        .collect();
    crate::root::RootTrack::new([0.0, len], &sway, height)
}

/// The lowest of the points in `mask` (bit `k` for point `k`), by their heights in `rel`.
pub(crate) fn lowest_of(mask: u8, rel: &[Vector3<f64>]) -> Option<usize> {
    (0..rel.len())
        .filter(|&k| mask & (1 << k) != 0)
        .min_by(|&a, &b| rel[a].y.total_cmp(&rel[b].y))
}

/// Pelvis heights per phase bin: `contact` where a point supports the body (NaN elsewhere);
/// elsewhere `bob` plus a correction interpolated linearly (around the cycle) between the
/// corrections `contact - bob` at the nearest supported bins on either side.
fn gait_heights(contact: &[f64], bob: &[f64]) -> Vec<f64> {
    let n = contact.len();
    let supported: Vec<usize> = (0..n).filter(|&b| contact[b].is_finite()).collect();
    if supported.is_empty() {
        return bob.to_vec();
    }
    let corr = |b: usize| contact[b] - bob[b];
    (0..n)
        .map(|b| {
            if contact[b].is_finite() {
                return contact[b];
            }
            // Nearest supported bins before and after (circularly).
            let after = supported
                .iter()
                .copied()
                .find(|&s| s > b)
                .unwrap_or(supported[0] + n);
            let before = supported
                .iter()
                .rev()
                .copied()
                .find(|&s| s < b)
                .map(|s| s as isize)
                .unwrap_or(supported[supported.len() - 1] as isize - n as isize);
            let (ca, cb) = (
                corr(after % n),
                corr(before.rem_euclid(n as isize) as usize),
            );
            let t = (b as isize - before) as f64 / (after as isize - before) as f64;
            bob[b] + cb + t * (ca - cb)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flight_heights_join_the_contact_heights() {
        let n = 8;
        let contact = [1.0, 1.0, f64::NAN, f64::NAN, 2.0, f64::NAN, f64::NAN, 1.0];
        let bob = [0.0; 8];
        let h = gait_heights(&contact, &bob);
        assert_eq!(h[0], 1.0);
        assert!((h[2] - (1.0 + 1.0 / 3.0)).abs() < 1e-12, "{h:?}");
        assert!((h[3] - (1.0 + 2.0 / 3.0)).abs() < 1e-12);
        assert!((h[5] - (2.0 - 1.0 / 3.0)).abs() < 1e-12);
        assert_eq!(h.len(), n);
    }

    #[test]
    fn contact_phases_wrap() {
        assert!(in_contact(&[[0.8, 1.1]], 0.05));
        assert!(in_contact(&[[0.8, 1.1]], 0.9));
        assert!(!in_contact(&[[0.8, 1.1]], 0.5));
    }
}
