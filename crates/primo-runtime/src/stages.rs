//! The per-character stages of a crowd's step, run over a chunk of consecutive characters
//! ([`update_chunk`]): for each, `sample_pose -> steer -> move_root -> lock_character_feet`.
//! Each stage calls its job ([`crate::baked`]/[`crate::blend`] for the pose,
//! [`crate::heading`], [`crate::root`], [`crate::footlock`]) on one character's numbers; the
//! crowd ([`crate::Crowd`]) owns the buffers and hands a chunk of them here, on one thread
//! or many. Nothing is allocated.

use crate::baked::{Cells, cycle_fraction, phase_rad};
use crate::blend::{BlendPlan, blend_styles};
use crate::contact::MAX_CONTACT_POINTS;
use crate::control::ControlInput;
use crate::footlock::{FootInput, FootLockParams, FrameDecay, lock_feet};
use crate::heading::HeadingParams;
use crate::heading::rotate_xz;
use crate::locomotion::Locomotion;
use crate::model::CharacterModel;
use crate::pose::Pose;
use crate::style::StyleState;
use nalgebra::Vector3;
use std::f64::consts::TAU;
use std::sync::Arc;

/// A run of consecutive characters' state, for [`update_chunk`].
pub(crate) struct Chunk<'a> {
    pub(crate) loco: &'a mut [Locomotion],
    pub(crate) pose: &'a mut [Pose],
    pub(crate) phase: &'a mut [f64],
    pub(crate) last: &'a mut [f64],
    pub(crate) state: &'a [[f64; 2]],
    pub(crate) input: &'a [ControlInput],
    pub(crate) style: &'a [StyleState],
}

/// How many characters ahead of the one being updated have their table cells fetched.
const LOOKAHEAD: usize = 4;

/// Every character of `c` in turn ([`update_one`]), with the table cells of the character
/// [`LOOKAHEAD`] places on asked for while this one is updated when it blends styles: the
/// characters' phases are scattered, so each of its tables' lookups would otherwise wait on
/// memory. What a blend reads ([`BlendPlan`]) is worked out once, for the request and for
/// the lookup.
pub(crate) fn update_chunk(ctx: &Context<'_>, c: &mut Chunk<'_>) {
    let n = c.loco.len();
    // The characters from the current one on, by index modulo the ring.
    let mut ring = [Ahead::default(); LOOKAHEAD + 1];
    let ahead = |j: usize, c: &Chunk<'_>, slot: &mut Ahead| {
        let z = c.state[j];
        let (r, phase) = ((z[0] * z[0] + z[1] * z[1]).sqrt(), phase_rad(z[1], z[0]));
        let model = &ctx.models[c.pose[j].model];
        slot.r = r;
        slot.phase = phase;
        // Only blends are prefetched: a model of one style reads one table and keeps the
        // path it was measured at.
        if model.styles.is_empty() {
            slot.plan = None;
            // The leg table the foot lock reads (its cells are as scattered as the pose's).
            slot.leg_cells = match &model.leg_table {
                Some(t) if ctx.foot_ik => {
                    let cells = t.cells_at(r, phase);
                    t.prefetch(&cells);
                    Some(cells)
                }
                _ => None,
            };
        } else {
            let plan = slot.plan.get_or_insert_with(BlendPlan::default);
            plan.set(model, &c.style[j], ctx.time_secs, r, phase);
            plan.prefetch(model);
        }
    };
    for j in 0..n.min(LOOKAHEAD) {
        ahead(j, c, &mut ring[j]);
    }
    for i in 0..n {
        if i + LOOKAHEAD < n {
            ahead(
                i + LOOKAHEAD,
                c,
                &mut ring[(i + LOOKAHEAD) % (LOOKAHEAD + 1)],
            );
        }
        let a = &ring[i % (LOOKAHEAD + 1)];
        update_one(
            ctx,
            &mut c.loco[i],
            &mut c.pose[i],
            &mut c.phase[i],
            &mut c.last[i],
            a,
            &c.input[i],
        );
    }
}

/// A character's polar state and, when its model has styles, what its blend reads.
#[derive(Clone, Copy, Default)]
struct Ahead {
    r: f64,
    phase: f64,
    plan: Option<BlendPlan>,
    /// The cells of the model's leg table (one style, feet locked).
    leg_cells: Option<Cells>,
}

/// What every character's update reads.
pub(crate) struct Context<'a> {
    pub(crate) models: &'a [Arc<CharacterModel>],
    pub(crate) foot_params: &'a [FootLockParams],
    pub(crate) foot_decay: &'a [FrameDecay],
    pub(crate) foot_ik: bool,
    pub(crate) heading: HeadingParams,
    /// The heading dynamics of a character turning on the spot: a third of the turn rate.
    pub(crate) standing_heading: HeadingParams,
    pub(crate) frame_time_secs: f64,
    /// Simulation time of the poses (style morphs).
    pub(crate) time_secs: f64,
}

/// One character's pose, phase and place from its oscillator state: the stages in turn (the
/// pose from the tables, the heading, the root motion, the feet), each a function of its own.
#[allow(clippy::too_many_arguments)]
#[inline]
fn update_one(
    ctx: &Context<'_>,
    loco: &mut Locomotion,
    pose: &mut Pose,
    phase_rad: &mut f64,
    last_phase: &mut f64,
    ahead: &Ahead,
    input: &ControlInput,
) {
    let model: &CharacterModel = &ctx.models[pose.model];
    *phase_rad = ahead.phase;
    let mut rel = [0.0; 3 * MAX_CONTACT_POINTS];
    let rel = &mut rel[..3 * model.points.len()];
    let sampled = sample_pose(ctx, model, ahead, loco, pose, input, rel);
    steer(ctx, loco, input, &sampled, *last_phase);
    move_root(ctx, model, ahead, loco, pose, input, &sampled, last_phase);
    // Feet on the ground held where they landed; feet in the air clear the floor.
    if ctx.foot_ik {
        lock_character_feet(ctx, model, ahead, loco, pose, &sampled, rel);
    }
    pose.heading_rad = loco.heading_rad;
}

/// What the pose stage ([`sample_pose`]) gives the later stages of a character's update.
#[derive(Clone, Copy)]
struct Sampled<'m> {
    /// The style that decides the gait (the model itself for a model of one style).
    gait_model: &'m CharacterModel,
    /// The heading rate of the model's own turn, radians per cycle (weighted over a blend).
    heading_rate: f64,
    /// The contact points that may support the body (bit `k`: point `k`).
    mask: u8,
    /// The gait level: 1 walking, 0 at rest (`crate::stand`).
    gait: f64,
    /// The feet stand (both support the body).
    standing_feet: bool,
    /// The phase as a fraction of the cycle.
    phase_cycles: f64,
}

/// The pose stage: every rotation channel and contact point (`rel`, relative to the pelvis)
/// from one table lookup (or the blend of styles), blended towards the standing pose by the
/// gait level.
#[inline]
fn sample_pose<'m>(
    ctx: &Context<'_>,
    model: &'m CharacterModel,
    ahead: &Ahead,
    loco: &mut Locomotion,
    pose: &mut Pose,
    input: &ControlInput,
    rel: &mut [f64],
) -> Sampled<'m> {
    let (r, phase) = (ahead.r, ahead.phase);
    let np = model.points.len();
    // `m`: the style that decides the gait (the only one for a model of one style).
    let phase_cycles = cycle_fraction(phase);
    let (m, heading_rate, mask) = if let Some(plan) = &ahead.plan {
        blend_styles(model, plan, phase, &mut pose.rotations_rad, &mut *rel)
    } else {
        model
            .baked
            .lookup_polar_into(r, phase, &mut pose.rotations_rad, &mut *rel);
        (
            model,
            model.heading_rate_rad_per_cycle,
            model.support_mask(phase_cycles),
        )
    };
    // Standing: the gait level scales the root motion and blends the pose to the standing
    // pose; the contact points are then where the blended angles put them.
    let gait = crate::stand::step_gait(
        &mut loco.gait_ramp,
        input.stand,
        TAU / m.omega_rad_per_sec.max(1e-9),
        ctx.frame_time_secs,
    );
    let standing_feet = (input.stand && gait <= crate::stand::HOLD_BELOW) || gait == 0.0;
    if gait < 1.0 {
        let stand = &m.stand;
        for (v, s) in pose.rotations_rad.iter_mut().zip(&stand.rotations_rad) {
            *v = s + gait * (*v - s);
        }
        if !model.leg_fk.points_into(&pose.rotations_rad, &mut *rel) {
            for (v, s) in rel.iter_mut().zip(&stand.rel) {
                *v = s + gait * (*v - s);
            }
        }
    }
    let mask = if standing_feet && np > 0 {
        u8::MAX >> (8 - np.min(8))
    } else {
        mask
    };
    Sampled {
        gait_model: m,
        heading_rate,
        mask,
        gait,
        standing_feet,
        phase_cycles,
    }
}

/// The heading stage: towards the input's heading through the heading dynamics (`crate::heading`).
#[inline]
fn steer(
    ctx: &Context<'_>,
    loco: &mut Locomotion,
    input: &ControlInput,
    sampled: &Sampled<'_>,
    last_phase: f64,
) {
    let Sampled {
        heading_rate,
        gait,
        phase_cycles,
        ..
    } = *sampled;
    // Heading: towards the input through the heading dynamics; unsteered, the turn rate
    // settles to zero (critically damped) and the model's own turn (a primitive trained with
    // `--keep-turn`) is added.
    let target = match input.heading_rad {
        Some(target) if target.is_finite() => target,
        _ => loco.heading_rad,
    };
    let mut h = loco.heading_rad;
    // Standing, a character turns on the spot at a third of the rate, so that its settling
    // steps keep up with the turn.
    crate::heading::step(
        if gait < 1.0 && input.stand {
            &ctx.standing_heading
        } else {
            &ctx.heading
        },
        &mut h,
        &mut loco.turn_rate_rad_per_sec,
        target,
        ctx.frame_time_secs,
    );
    if input.heading_rad.is_none() && heading_rate != 0.0 && last_phase.is_finite() {
        let d = (phase_cycles - last_phase + 0.5).rem_euclid(1.0) - 0.5;
        h += heading_rate * d;
    }
    loco.set_heading(h);
}

/// The root-motion stage: the pelvis moved by the learned root motion of this phase step
/// (`crate::root`), standing and swaying at rest; `last_phase` becomes this phase.
#[allow(clippy::too_many_arguments)]
#[inline]
fn move_root(
    ctx: &Context<'_>,
    model: &CharacterModel,
    ahead: &Ahead,
    loco: &mut Locomotion,
    pose: &mut Pose,
    input: &ControlInput,
    sampled: &Sampled<'_>,
    last_phase: &mut f64,
) {
    let Sampled {
        gait_model: m,
        gait,
        phase_cycles,
        ..
    } = *sampled;
    let (r, phase) = (ahead.r, ahead.phase);
    // Root motion: the learned stride and sway of this phase step, and the learned height
    // (weighted over the styles of a blend).
    let amplitude = r.clamp(0.0, crate::baked::R_MAX) * gait;
    let stride_scale = if input.stride_scale.is_finite() {
        input.stride_scale.clamp(
            crate::control::STRIDE_RANGE.0,
            crate::control::STRIDE_RANGE.1,
        )
    } else {
        1.0
    };
    let (step, height) = match &ahead.plan {
        Some(plan) => {
            let (mut step, mut height) = ([0.0; 2], 0.0);
            for &(k, w) in plan.effective() {
                let st = &model.style(k).unwrap_or(model).root;
                let d = st.step(*last_phase, phase_cycles, amplitude, stride_scale);
                step[0] += w * d[0];
                step[1] += w * d[1];
                height += w * st.height_at(phase_cycles, amplitude);
            }
            (step, height)
        }
        None => (
            model
                .root
                .step(*last_phase, phase_cycles, amplitude, stride_scale),
            model.root.height_at(phase_cycles, amplitude),
        ),
    };
    *last_phase = phase_cycles;
    let (sin_h, cos_h) = loco.heading_sin_cos;
    let w = rotate_xz(cos_h, sin_h, step[0], step[1]);
    loco.root_xz[0] += w[0];
    loco.root_xz[1] += w[1];
    pose.root_position = Vector3::new(loco.root_xz[0], height, loco.root_xz[1]);
    if gait < 1.0 {
        // At rest the pelvis stands at the standing height and sways a little sideways.
        pose.root_position.y = m.stand.height + gait * (height - m.stand.height);
        let sway_phase = *loco.sway_phase_rad.get_or_insert(phase);
        let side = crate::stand::sway(
            ctx.time_secs,
            sway_phase,
            1.0 - gait,
            m.unit.metres_per_unit(),
        );
        let d = rotate_xz(cos_h, sin_h, side, 0.0);
        pose.root_position.x += d[0];
        pose.root_position.z += d[1];
    } else {
        loco.sway_phase_rad = None;
    }
}

/// The feet stage: feet on the ground held where they landed, feet in the air clear of the
/// floor (`crate::footlock`); the pelvis lowered as far as held feet need.
#[inline]
fn lock_character_feet(
    ctx: &Context<'_>,
    model: &CharacterModel,
    ahead: &Ahead,
    loco: &mut Locomotion,
    pose: &mut Pose,
    sampled: &Sampled<'_>,
    rel: &[f64],
) {
    let Sampled {
        gait_model: m,
        mask,
        gait,
        standing_feet,
        ..
    } = *sampled;
    // The legs' transforms from the leg table (one style: the pose is the table's), else
    // walked by the foot lock.
    let mut leg_values = [0.0; 2 * crate::footik::LEG_TABLE_WIDTH];
    let leg_values = match (&ahead.plan, &model.leg_table, &ahead.leg_cells) {
        (None, Some(t), Some(cells)) if t.width() <= leg_values.len() && gait == 1.0 => {
            let out = &mut leg_values[..t.width()];
            t.blend_at(cells, 0, out);
            Some(&*out)
        }
        _ => None,
    };
    pose.root_position.y -= lock_feet(
        m,
        &ctx.foot_params[pose.model],
        &FootInput {
            rel,
            mask,
            root: pose.root_position,
            heading_sin_cos: loco.heading_sin_cos,
            frame_time_secs: ctx.frame_time_secs,
            decay: ctx.foot_decay[pose.model],
            leg_values,
            standing: standing_feet,
            at_rest: gait == 0.0,
        },
        &mut loco.feet,
        &mut loco.pelvis_drop,
        &mut pose.rotations_rad,
    );
}
