//! Two-bone leg inverse kinematics: move a foot by a given offset, keeping its orientation.
//!
//! [`reach_from`] moves the ankle by `delta` (pelvis frame, heading excluded) with two-bone
//! inverse kinematics on the hip (the knee's parent) and the knee (the ankle's parent): the
//! knee bends in its own plane (the plane of thigh and shin, so it never turns sideways) so
//! the hip-to-ankle distance fits, the thigh turns so the ankle reaches the target, and the
//! ankle turns back so the foot keeps its orientation in the world; every point of the foot
//! therefore moves by `delta`. Near full extension the reach is soft: a distance `d` beyond
//! `d_s` (97 % of `L = l1 + l2`, or the posed distance when the pose is straighter) is
//! mapped to `d_s + (L - d_s)(1 - exp(-(d - d_s) / (L - d_s)))`, so the knee straightens
//! smoothly instead of snapping, and a target out of reach leaves the foot short of it (by
//! less than the excess). The three joints'
//! Euler channels are rewritten (each the nearest solution to its previous angles). The
//! foot-lock job ([`crate::footlock`]) calls it.

use crate::model::{CharacterModel, Leg};
use crate::pose::joint_rotation;
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

/// The legs of a model whose hip, knee and ankle have three rotation channels each.
pub(crate) fn legs(model: &CharacterModel) -> Vec<Leg> {
    let mut out = Vec::new();
    for foot in 0..2 {
        let Some(ankle) = model.points.iter().find(|p| p.foot == foot).map(|p| {
            // The heel is the ankle joint; other points hang below it.
            let mut j = p.joint;
            if p.name != "heel"
                && let Some(h) = model
                    .points
                    .iter()
                    .find(|q| q.foot == foot && q.name == "heel")
            {
                j = h.joint;
            }
            j
        }) else {
            continue;
        };
        let mut chain = vec![ankle];
        while let Some(p) = model.joints[chain[chain.len() - 1]].parent {
            chain.push(p);
            if p == model.pelvis {
                break;
            }
        }
        chain.reverse();
        if chain.len() < 4 || chain[0] != model.pelvis {
            continue;
        }
        let n = chain.len();
        let (Some(hip), Some(knee), Some(ankle)) = (
            model.joints[chain[n - 3]].euler_order(),
            model.joints[chain[n - 2]].euler_order(),
            model.joints[chain[n - 1]].euler_order(),
        ) else {
            continue;
        };
        if let Some(knee_axis) = knee_axis(model, &chain) {
            out.push(Leg {
                foot,
                chain,
                knee_axis,
                orders: [hip, knee, ankle],
            });
        }
    }
    out
}

/// The knee's hinge in the thigh's frame (see [`Leg::knee_axis`]): over the cycle on the
/// limit cycle, the direction of `thigh x shin` where the knee bends most; `None` when it
/// never bends by more than a degree.
fn knee_axis(model: &CharacterModel, chain: &[usize]) -> Option<Vector3<f64>> {
    let n = chain.len();
    let mut cell = vec![0.0; model.baked.width()];
    let mut best: Option<(f64, Vector3<f64>)> = None;
    for b in 0..64 {
        let phase = std::f64::consts::TAU * b as f64 / 64.0;
        model.baked.lookup_polar(1.0, phase, &mut cell);
        let rotations = &cell[..model.rotation_channels()];
        let world = chain_world(model, chain, rotations)?;
        let (h, k, a) = (
            world[n - 3].translation.vector,
            world[n - 2].translation.vector,
            world[n - 1].translation.vector,
        );
        let (u, w) = ((k - h).normalize(), (a - k).normalize());
        let c = u.cross(&w);
        let sin = c.norm();
        if sin > 1f64.to_radians().sin() && best.is_none_or(|(s, _)| sin > s) {
            best = Some((sin, world[n - 3].rotation.inverse() * (c / sin)));
        }
    }
    best.map(|(_, axis)| axis)
}

/// Where the soft reach starts, as a fraction of the leg's length (module docs).
pub(crate) const SOFT_START: f64 = 0.97;

/// Where the soft reach starts for a leg of length `len` posed at hip-to-ankle distance
/// `posed`: at `SOFT_START` of the length, or where the pose already is when it is
/// straighter (a walk's stance leg is nearly straight; reaching as far as the pose does needs
/// no softening), at most a ten-thousandth short of straight.
#[inline]
pub(crate) fn soft_start(posed: f64, len: f64) -> f64 {
    (SOFT_START * len).max(posed).min(len * (1.0 - 1e-4))
}

/// The soft reach (module docs): distance `d` to the target for a chain of length `len`
/// whose soft part starts at `ds` ([`soft_start`]).
#[inline]
pub(crate) fn soft_reach(d: f64, ds: f64, len: f64) -> f64 {
    if d <= ds || len <= ds {
        return d;
    }
    ds + (len - ds) * (1.0 - (-(d - ds) / (len - ds)).exp())
}

/// The leg's hip and ankle positions relative to the pelvis (heading excluded) as posed, and
/// where its soft reach starts ([`soft_start`]), from the leg's transforms ([`LegWorld`]).
pub(crate) fn hip_ankle_of(world: &LegWorld) -> (Vector3<f64>, Vector3<f64>, f64) {
    let (h, k, a) = (
        world[HIP].translation.vector,
        world[KNEE].translation.vector,
        world[ANKLE].translation.vector,
    );
    (
        h,
        a,
        soft_start((a - h).norm(), (k - h).norm() + (a - k).norm()),
    )
}

/// How far the pelvis must come down (>= 0, at most `max_drop`) so that a hip at `hip`
/// reaches `target` before the soft part of its reach starts (`reach`, [`soft_start`];
/// pelvis frame, +Y up).
pub(crate) fn pelvis_drop_for(
    hip: Vector3<f64>,
    target: Vector3<f64>,
    reach: f64,
    max_drop: f64,
) -> f64 {
    let v = target - hip;
    if v.norm() <= reach {
        return 0.0;
    }
    // |v + d Y| = reach: d^2 + 2 v_y d + |v|^2 - reach^2 = 0, the smaller root.
    let disc = v.y * v.y - v.norm_squared() + reach * reach;
    if disc < 0.0 || v.y >= 0.0 {
        return max_drop.min((-v.y).max(0.0));
    }
    (-v.y - disc.sqrt()).clamp(0.0, max_drop)
}

/// Move the leg's ankle by `delta` (pelvis frame), keeping the foot's orientation (module
/// docs), from the leg's transforms as posed (`world`: [`LegWorld`] of `leg.chain` for
/// `rotations`, which the caller computes once a frame). Returns false when the leg cannot
/// bend (a straight or degenerate leg): the pose is then unchanged.
pub(crate) fn reach_from(
    model: &CharacterModel,
    leg: &Leg,
    world: &LegWorld,
    delta: Vector3<f64>,
    rotations: &mut [f64],
) -> bool {
    let (h, kn, a) = (
        world[HIP].translation.vector,
        world[KNEE].translation.vector,
        world[ANKLE].translation.vector,
    );
    let (l1, l2) = ((kn - h).norm(), (a - kn).norm());
    if l1 < 1e-9 || l2 < 1e-9 {
        return false;
    }
    // The target, pulled in along the hip-to-target line by the soft reach.
    let to = a + delta - h;
    let d = to.norm();
    let ds = soft_start((a - h).norm(), l1 + l2);
    let target = if d > 1e-12 {
        h + to * (soft_reach(d, ds, l1 + l2) / d)
    } else {
        a + delta
    };
    let reach = |d: f64| d.clamp((l1 - l2).abs() + 1e-6, l1 + l2 - 1e-6);
    // The knee turns about its own hinge (the model's, in the thigh's frame) from its signed
    // bend now to the bend that gives the new hip-to-ankle distance; then the hip turns so
    // the ankle is on the target. Both turns are made from cosines and sines (no angle is
    // taken out and put back through trigonometry).
    let Some(hinge) = Unit::try_new(world[HIP].rotation * leg.knee_axis, 1e-9) else {
        return false;
    };
    let (u, w) = ((kn - h) / l1, (a - kn) / l2);
    // The bend now, `atan2(s_now, c_now)`, and the bend wanted, `pi - interior` where the
    // law of cosines gives the interior angle: `cos = -cos(interior)`, `sin = sin(interior)`.
    let (s_now, c_now) = (u.cross(&w).dot(&hinge), u.dot(&w));
    let r_now = (s_now * s_now + c_now * c_now).sqrt();
    let (s_now, c_now) = if r_now > 1e-300 {
        (s_now / r_now, c_now / r_now)
    } else {
        (0.0, 1.0)
    };
    let d = reach((target - h).norm());
    let c_int = ((l1 * l1 + l2 * l2 - d * d) / (2.0 * l1 * l2)).clamp(-1.0, 1.0);
    let (c_to, s_to) = (-c_int, (1.0 - c_int * c_int).max(0.0).sqrt());
    // The turn by `to - now`, from its cosine and sine.
    let knee_turn = half_angle_turn(
        &hinge,
        c_to * c_now + s_to * s_now,
        s_to * c_now - c_to * s_now,
    );
    let bent = kn + knee_turn * (a - kn);
    let hip_turn = turn_between(&(bent - h), &(target - h));
    let thigh = hip_turn * world[HIP].rotation;
    let shin = hip_turn * knee_turn * world[KNEE].rotation;
    let parent = world[PARENT].rotation;
    // The joints' places in the chain (the leg's transforms are its last four).
    let n = leg.chain.len();
    let locals = [
        (leg.chain[n - 3], parent.inverse() * thigh),
        (leg.chain[n - 2], thigh.inverse() * shin),
        (leg.chain[n - 1], shin.inverse() * world[ANKLE].rotation),
    ];
    for ((j, q), order) in locals.into_iter().zip(leg.orders) {
        let range = model.rotation_range[j].clone();
        let near = [
            rotations[range.start],
            rotations[range.start + 1],
            rotations[range.start + 2],
        ];
        rotations[range].copy_from_slice(&order.from_quaternion_near(&q, near));
    }
    true
}

/// The turn by the angle whose cosine and sine are `c` and `s` (`c^2 + s^2 = 1`) about
/// `axis`: `cos(t/2) = sqrt((1 + c) / 2)`, `sin(t/2) = sign(s) sqrt((1 - c) / 2)`.
#[inline]
fn half_angle_turn(axis: &Unit<Vector3<f64>>, c: f64, s: f64) -> UnitQuaternion<f64> {
    let ch = (0.5 * (1.0 + c)).max(0.0).sqrt();
    let sh = (0.5 * (1.0 - c)).max(0.0).sqrt().copysign(s);
    UnitQuaternion::new_normalize(nalgebra::Quaternion::from_parts(ch, axis.into_inner() * sh))
}

/// The shortest turn taking the direction of `from` onto that of `to`: the unit quaternion
/// `(1 + a.b, a x b)` normalised (for unit `a`, `b`), the identity for a zero vector or
/// opposite directions (as `UnitQuaternion::rotation_between` gives, without its `acos` and
/// `sincos`).
#[inline]
fn turn_between(from: &Vector3<f64>, to: &Vector3<f64>) -> UnitQuaternion<f64> {
    let (Some(a), Some(b)) = (from.try_normalize(0.0), to.try_normalize(0.0)) else {
        return UnitQuaternion::identity();
    };
    let axis = a.cross(&b);
    let w = 1.0 + a.dot(&b);
    if axis.norm_squared() <= f64::EPSILON * f64::EPSILON || w <= 0.0 {
        return UnitQuaternion::identity();
    }
    UnitQuaternion::new_normalize(nalgebra::Quaternion::from_parts(w, axis))
}

/// The pelvis-relative transforms of a chain's joints, in chain order (at most 16).
pub(crate) type ChainWorld = [Isometry3<f64>; 16];

/// The last four transforms of a leg's chain ([`ChainWorld`]): the hip's parent, the hip,
/// the knee and the ankle; what the IK reads.
pub(crate) type LegWorld = [Isometry3<f64>; 4];

/// Indices into a [`LegWorld`].
pub(crate) const PARENT: usize = 0;
/// The hip (the knee's parent).
pub(crate) const HIP: usize = 1;
/// The knee (the ankle's parent).
pub(crate) const KNEE: usize = 2;
/// The ankle.
pub(crate) const ANKLE: usize = 3;

/// The [`LegWorld`] of a chain of `n >= 4` joints.
#[inline]
pub(crate) fn leg_of(world: &ChainWorld, n: usize) -> LegWorld {
    [world[n - 4], world[n - 3], world[n - 2], world[n - 1]]
}

/// A leg's [`LegWorld`] as `rotations` pose it (its chain walked).
pub(crate) fn leg_world(model: &CharacterModel, leg: &Leg, rotations: &[f64]) -> Option<LegWorld> {
    chain_world(model, &leg.chain, rotations).map(|w| leg_of(&w, leg.chain.len()))
}

/// Values per leg in [`CharacterModel::leg_table`]: four transforms (the hip's parent, hip,
/// knee, ankle), each a translation (3) and a unit quaternion (4: i, j, k, w).
pub(crate) const LEG_TABLE_WIDTH: usize = 4 * 7;

/// Bake [`CharacterModel::leg_table`] from the model's rotation table: at every grid cell the
/// last four transforms of each leg's [`chain_world`]. Quaternions keep the sign of the base
/// cell's (`q` and `-q` are one rotation; interpolation needs neighbours on one side).
pub(crate) fn bake_leg_table(model: &CharacterModel) -> Option<crate::baked::CellGrid> {
    if model.legs.is_empty() || model.legs.iter().any(|l| l.chain.len() > 16) {
        return None;
    }
    let nc = model.rotation_channels();
    let mut cell = vec![0.0; model.baked.width()];
    let mut base: Vec<Option<UnitQuaternion<f64>>> = vec![None; 4 * model.legs.len()];
    let grid =
        crate::baked::CellGrid::bake(LEG_TABLE_WIDTH * model.legs.len(), &mut |ir, ip, out| {
            model.baked.grid().cell_values(ir, ip, &mut cell);
            for (l, leg) in model.legs.iter().enumerate() {
                let n = leg.chain.len();
                let Some(world) = chain_world(model, &leg.chain, &cell[..nc]) else {
                    out.fill(0.0);
                    return;
                };
                for k in 0..4 {
                    let w = &world[n - 4 + k];
                    let mut q = w.rotation;
                    let slot = &mut base[4 * l + k];
                    match slot {
                        Some(b) if b.coords.dot(&q.coords) < 0.0 => {
                            q = UnitQuaternion::new_unchecked(-q.into_inner());
                        }
                        Some(_) => {}
                        None => *slot = Some(q),
                    }
                    let o = &mut out[l * LEG_TABLE_WIDTH + 7 * k..l * LEG_TABLE_WIDTH + 7 * k + 7];
                    o[..3].copy_from_slice(w.translation.vector.as_slice());
                    o[3..].copy_from_slice(q.coords.as_slice());
                }
            }
        });
    Some(grid)
}

/// A leg's transforms from the values of [`CharacterModel::leg_table`] for it (interpolated:
/// quaternions normalised).
pub(crate) fn leg_world_from_table(values: &[f64]) -> LegWorld {
    std::array::from_fn(|k| {
        let v = &values[7 * k..7 * k + 7];
        let q = nalgebra::Quaternion::new(v[6], v[3], v[4], v[5]);
        Isometry3::from_parts(
            Translation3::new(v[0], v[1], v[2]),
            UnitQuaternion::from_quaternion(q),
        )
    })
}

/// Pelvis-relative world transforms (heading excluded) of the joints of `chain` (the pelvis
/// first, each the parent of the next), from the pose's rotation channels; `None` for chains
/// longer than 16 joints.
pub(crate) fn chain_world(
    model: &CharacterModel,
    chain: &[usize],
    rotations: &[f64],
) -> Option<ChainWorld> {
    let mut world: [Isometry3<f64>; 16] = [Isometry3::identity(); 16];
    if chain.len() > world.len() {
        return None;
    }
    for (k, &j) in chain.iter().enumerate() {
        let q = joint_rotation(
            &model.joints[j],
            &rotations[model.rotation_range[j].clone()],
        );
        let t = if k == 0 {
            Vector3::zeros()
        } else {
            model.parent_from_joint_translation[j]
        };
        let local = Isometry3::from_parts(Translation3::from(t), q);
        world[k] = if k == 0 { local } else { world[k - 1] * local };
    }
    Some(world)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The trigonometry-free turns are the turns nalgebra builds from angles.
    #[test]
    fn turns_from_cosines_are_the_turns_from_angles() {
        let mut worst = 0.0f64;
        for k in 0..200 {
            let t = k as f64 * 0.173 - 17.0;
            let axis = Unit::new_normalize(Vector3::new(t.sin(), 0.3 + t.cos(), 0.7 * t));
            let angle = (t * 1.37).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            let ours = half_angle_turn(&axis, angle.cos(), angle.sin());
            worst = worst.max(ours.angle_to(&UnitQuaternion::from_axis_angle(&axis, angle)));
            let (a, b) = (
                Vector3::new(t.cos(), 0.2 * t, t.sin()),
                Vector3::new(1.0, (2.0 * t).sin(), -t.cos()),
            );
            let want = UnitQuaternion::rotation_between(&a, &b).unwrap();
            worst = worst.max(turn_between(&a, &b).angle_to(&want));
            // The turn takes `a`'s direction onto `b`'s.
            let moved = turn_between(&a, &b) * a.normalize();
            assert!((moved - b.normalize()).norm() < 1e-12, "{moved} {b}");
        }
        assert!(worst < 1e-12, "{worst} rad");
        assert_eq!(
            turn_between(&Vector3::zeros(), &Vector3::x()),
            UnitQuaternion::identity()
        );
        assert_eq!(
            turn_between(&Vector3::x(), &-Vector3::x()),
            UnitQuaternion::identity()
        );
    }

    /// The leg table gives the transforms the chain walk gives from the table's angles (the
    /// one interpolated on the grid, the other computed from interpolated angles), anywhere
    /// on and off the limit cycle.
    #[test]
    fn the_leg_table_agrees_with_the_chain_walk() {
        let model = crate::model::repository_model("data/sample_walk.primo.json");
        let t = model
            .leg_table
            .as_ref()
            .expect("the sample's legs are tabulated");
        assert_eq!(model.legs.len(), 2);
        assert_eq!(t.width(), LEG_TABLE_WIDTH * model.legs.len());
        let nc = model.rotation_channels();
        let mut cell = vec![0.0; model.baked.width()];
        let mut v = vec![0.0; t.width()];
        let (mut worst_cm, mut worst_rad) = (0.0f64, 0.0f64);
        for k in 0..97 {
            let r = 0.8 + 0.4 * k as f64 / 97.0;
            let phase = std::f64::consts::TAU * (k as f64 * 0.377).fract();
            model.baked.lookup_polar(r, phase, &mut cell);
            t.blend(&t.cells(r, phase), 0, &mut v);
            for (l, leg) in model.legs.iter().enumerate() {
                let n = leg.chain.len();
                let exact = chain_world(&model, &leg.chain, &cell[..nc]).unwrap();
                let w = leg_world_from_table(&v[l * LEG_TABLE_WIDTH..(l + 1) * LEG_TABLE_WIDTH]);
                let exact = leg_of(&exact, n);
                for j in 0..4 {
                    worst_cm = worst_cm
                        .max((exact[j].translation.vector - w[j].translation.vector).norm());
                    worst_rad = worst_rad.max(exact[j].rotation.angle_to(&w[j].rotation));
                }
            }
        }
        println!("leg table against the chain walk: {worst_cm:.2e} cm, {worst_rad:.2e} rad");
        assert!(worst_cm < 0.01, "{worst_cm} cm");
        assert!(worst_rad < 1e-3, "{worst_rad} rad");
    }

    /// The IK puts the ankle where it was asked to go (within the soft reach) and keeps the
    /// foot's orientation, on the sample's legs over the cycle; a leg that cannot bend is
    /// left as it was.
    #[test]
    fn reach_moves_the_ankle_and_keeps_the_foot() {
        let model = crate::model::repository_model("data/sample_walk.primo.json");
        let nc = model.rotation_channels();
        let mut cell = vec![0.0; model.baked.width()];
        let (mut worst_cm, mut worst_rad) = (0.0f64, 0.0f64);
        for k in 0..64 {
            let phase = std::f64::consts::TAU * k as f64 / 64.0;
            model.baked.lookup_polar(1.0, phase, &mut cell);
            for leg in &model.legs {
                let n = leg.chain.len();
                let rotations = cell[..nc].to_vec();
                let world = leg_world(&model, leg, &rotations).unwrap();
                // A few centimetres up, forward and sideways: well inside the reach.
                let delta = Vector3::new(1.5 * (k as f64).sin(), 2.0, 3.0 * (k as f64).cos());
                let mut moved = rotations.clone();
                assert!(reach_from(&model, leg, &world, delta, &mut moved));
                let after = leg_of(&chain_world(&model, &leg.chain, &moved).unwrap(), n);
                let want = world[ANKLE].translation.vector + delta;
                worst_cm = worst_cm.max((after[ANKLE].translation.vector - want).norm());
                worst_rad = worst_rad.max(after[ANKLE].rotation.angle_to(&world[ANKLE].rotation));
                // Only the hip, knee and ankle channels change.
                for (c, (a, b)) in rotations.iter().zip(&moved).enumerate() {
                    let of_leg = leg.chain[n - 3..]
                        .iter()
                        .any(|&j| model.rotation_range[j].contains(&c));
                    assert!(of_leg || a == b, "channel {c} moved");
                }
            }
        }
        println!("reach: ankle {worst_cm:.2e} cm from its target, foot turned {worst_rad:.2e} rad");
        assert!(worst_cm < 1e-6, "{worst_cm} cm");
        assert!(worst_rad < 1e-9, "{worst_rad} rad");
        // A straight, degenerate leg (hip and knee at one point) cannot bend.
        let leg = &model.legs[0];
        let mut world = leg_world(&model, leg, &cell[..nc]).unwrap();
        world[KNEE].translation = world[HIP].translation;
        let mut untouched = cell[..nc].to_vec();
        assert!(!reach_from(
            &model,
            leg,
            &world,
            Vector3::y(),
            &mut untouched
        ));
        assert_eq!(untouched, cell[..nc].to_vec());
    }
}
