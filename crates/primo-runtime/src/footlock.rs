//! Foot locking: a foot on the ground stays where it landed while the root moves as captured.
//!
//! The root follows the learned root motion (`crate::root`), so the feet the pose puts
//! below it are where the actor's were, up to the primitive's error (a degree or two at each
//! joint, a centimetre or two at the toes) and the actor's own foot slide. This job corrects
//! each foot by a world offset `o` applied through the leg's inverse kinematics
//! (`crate::footik::reach_from`: every point of the foot moves by `o`, its orientation kept):
//!
//! * **Stance**: the learned contact phases say the foot may be down, and the pose says it
//!   is: it comes down once the pose brings its lowest point below
//!   `FootLockParams::touch_height` and is let go when the pose lifts it above
//!   `FootLockParams::lift_height` (a run's toe-off comes before its learned contact
//!   ends). While it is down the foot's *pivot*, its
//!   lowest point (heel at heel strike, toe at toe-off; a new pivot is taken only when it is
//!   `FootLockParams::pivot_hysteresis` lower than the current one), is held at a target in
//!   the world. When the stance starts the target is where the pivot is now (offset kept, so
//!   nothing jumps) and the hold blends in over `FootLockParams::blend_in_secs` (a
//!   smoothstep from the correction the foot came down with to the full hold: at heel strike
//!   the knee is nearly straight, and a few millimetres would turn it by degrees at once), its height then settles into a band of `FootLockParams::floor_band`
//!   about the floor (height 0) with time constant `FootLockParams::settle_secs`, and
//!   within the band it keeps the pose's height; when the pivot changes the new pivot's target is where
//!   it is now. The offset is `target - pivot as posed`: the pivot does not slide, unless
//!   the pose walks more than `FootLockParams::max_offset` away from it (a take whose feet
//!   skate, a phase pulled fast by strong coupling): the hold is then dragged along at that
//!   distance. When a held foot is beyond the leg's reach, the pelvis comes down (at most
//!   `FootLockParams::max_pelvis_drop`; the drop relaxes with time constant
//!   `FootLockParams::drop_release_secs`).
//! * **Swing**: the offset goes to zero along a smoothstep over `FootLockParams::release_secs`,
//!   longer for a large one (at most `FootLockParams::max_release_per_sec`): the IK blends
//!   out instead of snapping the foot back, and the foot's
//!   lowest point is kept at least `FootLockParams::clearance` above the floor (the toe of
//!   a trailing foot never drags).
//!
//! A foot whose leg the IK cannot bend (no three-channel hip, knee and ankle) is left as
//! posed. This is a job over one character's buffers: the pose's rotation channels, its
//! contact points as the tables give them, its root and heading, and its two [`FootLock`]s.

use crate::heading::rotate_xz;
use crate::model::CharacterModel;
use nalgebra::Vector3;

/// A rigid move of a character on the ground plane (a teleport): every world point turns by
/// the heading change about the old place and lands relative to the new one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GroundMove {
    pub(crate) from_xz: [f64; 2],
    pub(crate) to_xz: [f64; 2],
    /// `(sin, cos)` of the heading change.
    pub(crate) turn_sin_cos: (f64, f64),
}

impl GroundMove {
    /// Where the world point `p` goes.
    pub(crate) fn point(&self, p: [f64; 3]) -> [f64; 3] {
        let (s, c) = self.turn_sin_cos;
        let r = rotate_xz(c, s, p[0] - self.from_xz[0], p[2] - self.from_xz[1]);
        [self.to_xz[0] + r[0], p[1], self.to_xz[1] + r[1]]
    }

    /// Where the world direction `v` goes (turned only).
    pub(crate) fn vector(&self, v: [f64; 3]) -> [f64; 3] {
        let (s, c) = self.turn_sin_cos;
        let r = rotate_xz(c, s, v[0], v[2]);
        [r[0], v[1], r[1]]
    }
}

impl FootLock {
    /// This foot moved with its character (a held foot stays held, where the character now
    /// puts it).
    pub(crate) fn moved(&mut self, m: &GroundMove) {
        self.target = m.point(self.target);
        self.offset = m.vector(self.offset);
        self.carry = m.vector(self.carry);
    }
}

/// One foot's lock state (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FootLock {
    /// Whether the foot is on the ground and held.
    pub locked: bool,
    /// The held point (index into [`CharacterModel::contact_points`]).
    pub pivot: usize,
    /// Where the pivot is held in the world, model units.
    pub target: [f64; 3],
    /// The correction applied to the foot this frame, world, model units.
    pub offset: [f64; 3],
    /// How far the hold has blended in since the foot came down (0 to 1).
    pub weight: f64,
    /// The correction the foot had when it came down (blended out as the hold blends in) or
    /// when it was let go (blended out over the release).
    pub carry: [f64; 3],
    /// How long this release takes, seconds (longer for a larger correction).
    pub release_secs: f64,
    /// Whether the foot is taking a settling step (a standing character puts it where the
    /// standing pose has it; [`crate::stand`]).
    pub settling: bool,
    /// How high the settling step lifts the foot this frame, model units.
    pub lift: f64,
}

/// How feet are locked and released, in a model's units (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FootLockParams {
    /// The shortest time the offset takes to go to zero in swing (a smoothstep), seconds.
    pub release_secs: f64,
    /// The smallest correction the leg IK makes (a smaller one is invisible), model units.
    pub min_correction: f64,
    /// The fastest the offset goes to zero in swing (a larger one takes longer than
    /// `release_secs`), model units per second.
    pub max_release_per_sec: f64,
    /// Time constant of the pelvis drop's return, seconds.
    pub drop_release_secs: f64,
    /// How long a hold takes to blend in when a foot comes down, seconds.
    pub blend_in_secs: f64,
    /// Time constant of a held point's settling onto the floor, seconds.
    pub settle_secs: f64,
    /// Half-width of the band about the floor within which a held point keeps the pose's
    /// height, model units.
    pub floor_band: f64,
    /// Least height of a swinging foot's lowest point, model units.
    pub clearance: f64,
    /// The fastest a swinging foot is lifted to clear the floor, model units per second.
    pub max_lift_per_sec: f64,
    /// How much lower another point must be to become the pivot, model units.
    pub pivot_hysteresis: f64,
    /// A foot comes down only when the pose puts its lowest point below this height, model
    /// units.
    pub touch_height: f64,
    /// A held foot is let go when the pose lifts its lowest point above this height, model
    /// units.
    pub lift_height: f64,
    /// The most the pelvis is lowered to keep held feet in reach, model units.
    pub max_pelvis_drop: f64,
    /// Time constant of the pelvis's coming down, seconds.
    pub drop_attack_secs: f64,
    /// The farthest (on the ground) a held foot is kept from where the pose puts it, model
    /// units.
    pub max_offset: f64,
    /// A standing foot further than this from where the pose puts it takes a settling step,
    /// model units.
    pub settle_distance: f64,
    /// How high a settling step lifts the foot, model units.
    pub settle_lift: f64,
}

impl FootLockParams {
    /// The defaults for a model whose unit is `metres_per_unit` metres: release over at least 0.15 s and at most 0.6 m/s,
    /// blend in over 0.05 s,
    /// settle over 0.05 s into a band of 3 mm about the floor, clearance 4 mm (above the
    /// floor band, so a swinging foot never passes below a held one) reached at
    /// up to 0.6 m/s, hysteresis 2 mm, down below 2 cm
    /// and let go above 3 cm (as posed), pelvis lowered by
    /// at most 4 cm (over 0.03 s: with 0.06 s a leg that stretched fast late in stance held
    /// its foot up to 0.8 mm short of where it landed while the pelvis came down), a held
    /// foot at most 15 cm from its pose.
    pub fn for_unit(metres_per_unit: f64) -> FootLockParams {
        FootLockParams {
            release_secs: 0.15,
            max_release_per_sec: 0.6 / metres_per_unit,
            min_correction: 1e-4 / metres_per_unit,
            drop_release_secs: 0.1,
            blend_in_secs: 0.05,
            settle_secs: 0.05,
            floor_band: 0.003 / metres_per_unit,
            clearance: 0.004 / metres_per_unit,
            max_lift_per_sec: 0.6 / metres_per_unit,
            pivot_hysteresis: 0.002 / metres_per_unit,
            touch_height: 0.02 / metres_per_unit,
            lift_height: 0.03 / metres_per_unit,
            max_pelvis_drop: 0.04 / metres_per_unit,
            drop_attack_secs: 0.03,
            max_offset: 0.15 / metres_per_unit,
            settle_distance: crate::stand::SETTLE_METRES / metres_per_unit,
            settle_lift: crate::stand::SETTLE_LIFT_METRES / metres_per_unit,
        }
    }
}

/// The shortest settling step, seconds: a standing person's weight-shift step (a faster one,
/// 0.15 s, turned a knee 14 degrees in a 60 Hz frame).
pub const SETTLE_STEP_SECS: f64 = 0.4;
/// The part of a settling step spent lifting the foot before it moves over the ground, and
/// setting it down after.
const SETTLE_LIFT_FRACTION: f64 = 0.2;

/// What the time constants of [`FootLockParams`] decay by over one frame, computed once a
/// step rather than once a character-frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FrameDecay {
    /// The frame these are for, seconds.
    pub frame_time_secs: f64,
    /// `exp(-frame / drop_release_secs)`: what is left of the pelvis drop and the clearance.
    pub release: f64,
    /// `1 - exp(-frame / settle_secs)`: how far a held point settles onto the floor band.
    pub settle: f64,
    /// `1 - exp(-frame / drop_attack_secs)`: how far the pelvis comes down towards the need.
    pub attack: f64,
}

impl FootLockParams {
    /// The decays over a frame of `frame_time_secs`.
    pub(crate) fn decay(&self, frame_time_secs: f64) -> FrameDecay {
        FrameDecay {
            frame_time_secs,
            release: (-frame_time_secs / self.drop_release_secs).exp(),
            settle: 1.0 - (-frame_time_secs / self.settle_secs).exp(),
            attack: 1.0 - (-frame_time_secs / self.drop_attack_secs).exp(),
        }
    }
}

/// What the job reads of one character this frame.
pub(crate) struct FootInput<'a> {
    /// Contact points relative to the pelvis as posed (3 values each; heading excluded).
    pub rel: &'a [f64],
    /// The points that may support the body at this phase (bit `k`: point `k`).
    pub mask: u8,
    /// The pelvis's world position.
    pub root: Vector3<f64>,
    /// `(sin, cos)` of the heading.
    pub heading_sin_cos: (f64, f64),
    /// The frame's length.
    pub frame_time_secs: f64,
    /// The time constants' decays over this frame ([`FootLockParams::decay`]).
    pub decay: FrameDecay,
    /// The legs' transforms as the pose puts them, from the model's leg table
    /// ([`crate::footik::LEG_TABLE_WIDTH`] values per leg, in the order of the model's legs);
    /// `None`: walk each leg's chain (a blend of styles).
    pub leg_values: Option<&'a [f64]>,
    /// The character stands (or is coming to rest): both feet support it, and a held foot
    /// far from where the pose puts it takes a settling step ([`crate::stand`]).
    pub standing: bool,
    /// The character is at rest (gait level 0): a foot the pose holds above the floor is
    /// held all the same and brought down onto it.
    pub at_rest: bool,
}

/// Lock, hold and release both feet (module docs), bending the legs in `rotations_rad`.
/// `pelvis_drop` is how far the pelvis is lowered so held feet stay within reach (kept
/// between frames: it follows the need down over [`FootLockParams::drop_attack_secs`] and
/// back up over [`FootLockParams::release_secs`]); returns it (subtract it from the pelvis height).
pub(crate) fn lock_feet(
    model: &CharacterModel,
    params: &FootLockParams,
    input: &FootInput<'_>,
    feet: &mut [FootLock; 2],
    pelvis_drop: &mut f64,
    rotations_rad: &mut [f64],
) -> f64 {
    let (sin_h, cos_h) = input.heading_sin_cos;
    let posed = |k: usize| -> [f64; 3] {
        let r = &input.rel[3 * k..3 * k + 3];
        let w = rotate_xz(cos_h, sin_h, r[0], r[2]);
        [
            input.root.x + w[0],
            input.root.y + r[1],
            input.root.z + w[1],
        ]
    };
    let FrameDecay {
        release, settle, ..
    } = input.decay;
    if input.standing {
        start_settling(model, params, &posed, feet);
    }
    for leg in &model.legs {
        let state = &mut feet[leg.foot.min(1)];
        let mut stance = false;
        let mut lowest: Option<(usize, f64)> = None;
        for (k, p) in model.points.iter().enumerate() {
            if p.foot != leg.foot {
                continue;
            }
            stance |= input.mask & (1 << k) != 0;
            // The height as `posed(k)` gives it, without turning the point by the heading.
            let y = input.root.y + input.rel[3 * k + 1];
            if lowest.is_none_or(|(_, ly)| y < ly) {
                lowest = Some((k, y));
            }
        }
        let Some((low_k, low_y)) = lowest else {
            continue;
        };
        // The learned contact phases say when a foot may be down; the pose says when it is:
        // it comes down only once the pose brings it near the floor, and it is let go as
        // soon as the pose lifts it (a run's toe-off comes before its contact phase ends).
        if input.standing {
            stance = !state.settling;
        }
        if !(input.at_rest && stance) {
            stance &= low_y
                < if state.locked {
                    params.lift_height
                } else {
                    params.touch_height
                };
        }
        if stance {
            hold(params, input, &posed, state, (low_k, low_y), settle);
        } else {
            let_go(params, input, state, low_y, release);
        }
    }
    bend_legs(
        model,
        params,
        input,
        feet,
        pelvis_drop,
        release,
        rotations_rad,
    )
}

/// The legs bent so every foot takes its offset this frame: the pelvis lowered (kept in
/// `pelvis_drop`, returned) as far as a held foot needs to stay within its leg's soft reach,
/// then each leg's IK. `release`: the drop's decay this frame.
fn bend_legs(
    model: &CharacterModel,
    params: &FootLockParams,
    input: &FootInput<'_>,
    feet: &[FootLock; 2],
    pelvis_drop: &mut f64,
    release: f64,
    rotations_rad: &mut [f64],
) -> f64 {
    let (sin_h, cos_h) = input.heading_sin_cos;
    // The pelvis comes down as far as a held foot needs to stay within the leg's soft reach.
    // Each leg's transforms are computed once, and only for a leg that is held or corrected.
    let mut need = 0.0f64;
    let mut deltas = [Vector3::zeros(); 2];
    let mut worlds: [Option<crate::footik::LegWorld>; 2] = [None, None];
    for (l, leg) in model.legs.iter().enumerate() {
        let f = leg.foot.min(1);
        let o = feet[f].offset;
        // The world offset in the pelvis frame (heading taken out).
        let d = rotate_xz(cos_h, -sin_h, o[0], o[2]);
        deltas[f] = Vector3::new(d[0], o[1], d[1]);
        if feet[f].locked || deltas[f].norm() >= params.min_correction {
            worlds[f] = posed_leg(model, l, leg, input.leg_values, rotations_rad);
        }
        if feet[f].locked
            && let Some(world) = &worlds[f]
        {
            let (hip, ankle, len) = crate::footik::hip_ankle_of(world);
            need = need.max(crate::footik::pelvis_drop_for(
                hip,
                ankle + deltas[f],
                len,
                params.max_pelvis_drop,
            ));
        }
    }
    // Down over the attack time (a near-straight leg turns its knee far for a small change of
    // height, so the drop never jumps), up over the release time.
    let attack = input.decay.attack;
    *pelvis_drop = if need > *pelvis_drop {
        *pelvis_drop + (need - *pelvis_drop) * attack
    } else {
        need.max(*pelvis_drop * release)
    };
    if *pelvis_drop < 1e-3 * params.min_correction {
        *pelvis_drop = 0.0;
    }
    let drop = *pelvis_drop;
    for (l, leg) in model.legs.iter().enumerate() {
        let f = leg.foot.min(1);
        // Relative to the lowered pelvis every foot is `drop` higher. A correction too small
        // to see (below `min_correction`) is not made.
        let delta = deltas[f] + Vector3::new(0.0, drop, 0.0);
        if delta.norm() < params.min_correction {
            continue;
        }
        if worlds[f].is_none() {
            worlds[f] = posed_leg(model, l, leg, input.leg_values, rotations_rad);
        }
        if let Some(world) = &worlds[f] {
            crate::footik::reach_from(model, leg, world, delta, rotations_rad);
        }
    }
    drop
}

/// A foot in stance this frame (module docs): lock it if it was not, take a new pivot when
/// another point is lower, and set its offset so that the pivot stays on its target (the
/// target settling onto the floor band, dragged at `max_offset`, the hold blending in).
/// `lowest`: the foot's lowest point as posed and its height; `settle`: the settling
/// fraction of this frame.
fn hold(
    params: &FootLockParams,
    input: &FootInput<'_>,
    posed: &impl Fn(usize) -> [f64; 3],
    state: &mut FootLock,
    lowest: (usize, f64),
    settle: f64,
) {
    let (low_k, low_y) = lowest;
    let o = &mut state.offset;
    let corrected = |k: usize| {
        let p = posed(k);
        [p[0] + o[0], p[1] + o[1], p[2] + o[2]]
    };
    if !state.locked {
        state.locked = true;
        state.pivot = low_k;
        state.target = corrected(low_k);
        state.weight = 0.0;
        state.carry = *o;
    } else if low_k != state.pivot && low_y + params.pivot_hysteresis < posed(state.pivot)[1] {
        state.pivot = low_k;
        state.target = corrected(low_k);
    }
    // Vertically the held point follows the pose within a band about the floor (a
    // near-straight leg turns its knee far for a small change of height, so what the
    // eye cannot see is not corrected), onto the band over the settling time, and
    // never below it.
    let p = posed(state.pivot);
    let want = p[1].clamp(-params.floor_band, params.floor_band);
    state.target[1] += (want - state.target[1]) * settle;
    state.target[1] = state.target[1].max(-params.floor_band);
    // A pose that walks away from its held foot (a take whose feet skate, a coupling
    // that pulls the phase fast) drags the hold along once the foot would be more
    // than `max_offset` from where the pose puts it: the foot gives a little rather
    // than the leg being wrenched (and released with a jump).
    let (dx, dz) = (state.target[0] - p[0], state.target[2] - p[2]);
    let far = (dx * dx + dz * dz).sqrt();
    if far > params.max_offset {
        let k = params.max_offset / far;
        state.target[0] = p[0] + dx * k;
        state.target[2] = p[2] + dz * k;
    }
    // The hold blends in over the blend-in time (smoothstep): at heel strike the knee
    // is nearly straight, and a correction of a few millimetres would turn it by
    // degrees in one frame.
    state.weight = (state.weight + input.frame_time_secs / params.blend_in_secs).min(1.0);
    let w = state.weight * state.weight * (3.0 - 2.0 * state.weight);
    let full = [
        state.target[0] - p[0],
        state.target[1] - p[1],
        state.target[2] - p[2],
    ];
    for q in 0..3 {
        o[q] = state.carry[q] + (full[q] - state.carry[q]) * w;
    }
    // No point of a held foot below the floor band (the correction it came down with
    // may have pushed it down).
    if low_y + o[1] < -params.floor_band {
        o[1] = -params.floor_band - low_y;
    }
}

/// A foot in swing this frame (module docs): unlock it if it was held, take its offset to
/// zero along the release's smoothstep, keep it clear of the floor, and lift a settling step.
/// `low_y`: the height of its lowest point as posed; `release`: the decay of this frame of
/// what the clearance added.
fn let_go(
    params: &FootLockParams,
    input: &FootInput<'_>,
    state: &mut FootLock,
    low_y: f64,
    release: f64,
) {
    let o = &mut state.offset;
    // Released: the offset goes to zero along a smoothstep over the release time
    // (its rate starts and ends at zero, where an exponential decay would move the
    // swing leg fastest in the first frame after toe-off).
    if state.locked {
        state.locked = false;
        state.carry = *o;
        state.weight = 0.0;
        // A smoothstep over `d` moves at most 1.5 |carry| / d.
        let size = (o[0] * o[0] + o[1] * o[1] + o[2] * o[2]).sqrt();
        state.release_secs = params
            .release_secs
            .max(1.5 * size / params.max_release_per_sec);
        if state.settling {
            state.release_secs = state.release_secs.max(SETTLE_STEP_SECS);
        }
    }
    // A settling step moves the foot over the ground only while it is up: over the middle
    // of the step, after the lift and before the set-down.
    let settling = state.settling;
    let smooth = |w: f64| {
        let w = if settling {
            ((w - SETTLE_LIFT_FRACTION) / (1.0 - 2.0 * SETTLE_LIFT_FRACTION)).clamp(0.0, 1.0)
        } else {
            w
        };
        w * w * (3.0 - 2.0 * w)
    };
    o[1] -= state.lift;
    let before = smooth(state.weight);
    let secs = state.release_secs.max(params.release_secs);
    state.weight = (state.weight + input.frame_time_secs / secs).min(1.0);
    let after = smooth(state.weight);
    // What the clearance added on top decays with the drop's time constant.
    for (v, c) in o.iter_mut().zip(state.carry) {
        let extra = *v - c * (1.0 - before);
        *v = c * (1.0 - after) + extra * release;
    }
    // Lifted clear of the floor, at most at the lift speed (a pose that sweeps a foot
    // through the floor in a transient, a phase pushed fast by repulsive coupling, is
    // followed within a few frames rather than with a jump of the knee).
    if low_y + o[1] < params.clearance {
        let lift = params.max_lift_per_sec * input.frame_time_secs;
        o[1] = (params.clearance - low_y).min(o[1] + lift);
    }
    // A settling step lifts the foot along a squared half sine over its release (it leaves
    // and meets the floor at rest: the knee does not jerk).
    state.lift = if state.settling {
        params.settle_lift * (std::f64::consts::PI * state.weight).sin().powi(2)
    } else {
        0.0
    };
    o[1] += state.lift;
    if state.weight >= 1.0 {
        state.settling = false;
        state.lift = 0.0;
    }
}

/// A standing character whose feet are both held and none stepping: the held foot furthest
/// (over the ground) from where the pose puts it, if further than
/// [`FootLockParams::settle_distance`], takes a settling step.
fn start_settling(
    model: &CharacterModel,
    params: &FootLockParams,
    posed: &dyn Fn(usize) -> [f64; 3],
    feet: &mut [FootLock; 2],
) {
    if model.legs.is_empty() || feet.iter().any(|f| f.settling) {
        return;
    }
    let mut worst: Option<(usize, f64)> = None;
    for leg in &model.legs {
        let f = leg.foot.min(1);
        let state = &feet[f];
        if !state.locked || state.weight < 1.0 {
            return;
        }
        let p = posed(state.pivot);
        let d = (state.target[0] - p[0]).hypot(state.target[2] - p[2]);
        if worst.is_none_or(|(_, w)| d > w) {
            worst = Some((f, d));
        }
    }
    if let Some((f, d)) = worst
        && d > params.settle_distance
    {
        feet[f].settling = true;
    }
}

/// Leg `l`'s transforms as posed: from the leg table's values when the frame has them, else
/// by walking its chain.
#[inline]
fn posed_leg(
    model: &CharacterModel,
    l: usize,
    leg: &crate::model::Leg,
    leg_values: Option<&[f64]>,
    rotations_rad: &[f64],
) -> Option<crate::footik::LegWorld> {
    const W: usize = crate::footik::LEG_TABLE_WIDTH;
    match leg_values {
        Some(v) if v.len() >= (l + 1) * W && leg.chain.len() <= 16 => {
            Some(crate::footik::leg_world_from_table(&v[l * W..(l + 1) * W]))
        }
        _ => crate::footik::leg_world(model, leg, rotations_rad),
    }
}
