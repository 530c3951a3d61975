//! Foot clearance: a foot that is not on the ground never reaches below the one that is.
//!
//! A learned primitive reproduces its clip's legs to a degree or two, which is a centimetre or
//! two at the toes: at toe-off a trailing toe can end up below the foot that now carries the
//! body, and would drag along the floor. After the body is placed, each foot whose points are
//! not in contact at this phase is checked; if its lowest point is below `clearance`, the leg
//! is bent to lift the foot by the difference, with two-bone inverse kinematics on the hip
//! (the knee's parent) and the knee (the ankle's parent): the knee bends in its own plane so
//! the hip-to-ankle distance fits, the thigh turns so the ankle reaches the lifted target, and
//! the ankle turns back so the foot keeps its orientation in the world. The three joints'
//! Euler channels are rewritten. This runs only on the frames that need it.

use crate::build::CharacterModel;
use crate::pose::joint_rotation;
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

/// A leg the clearance job can bend: the foot, and the joints from the pelvis down to its
/// ankle (pelvis first).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Leg {
    pub foot: usize,
    pub chain: Vec<usize>,
}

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
        let ok = chain.len() >= 4
            && chain[0] == model.pelvis
            && chain[chain.len() - 3..]
                .iter()
                .all(|&j| model.joints[j].euler_order().is_some());
        if ok {
            out.push(Leg { foot, chain });
        }
    }
    out
}

/// Lift every leg of `legs` whose foot is off the ground at this phase (`mask`: the points
/// that may support) and whose lowest point, at pelvis height `pelvis_y`, is below
/// `clearance`. `rel` holds the contact points' pelvis-relative positions (3 values each),
/// `rotations` the pose's rotation channels (radians, heading not yet applied).
pub(crate) fn clear_feet(
    model: &CharacterModel,
    legs: &[Leg],
    mask: u8,
    rel: &[f64],
    pelvis_y: f64,
    clearance: f64,
    rotations: &mut [f64],
) {
    for leg in legs {
        let mut low = f64::INFINITY;
        let mut in_contact = false;
        for (k, p) in model.points.iter().enumerate() {
            if p.foot == leg.foot {
                low = low.min(pelvis_y + rel[3 * k + 1]);
                in_contact |= mask & (1 << k) != 0;
            }
        }
        if in_contact || low.is_nan() || low >= clearance {
            continue;
        }
        lift(model, leg, clearance - low, rotations);
    }
}

/// Lift the leg's ankle by `dy` (two-bone inverse kinematics, module docs).
fn lift(model: &CharacterModel, leg: &Leg, dy: f64, rotations: &mut [f64]) {
    let n = leg.chain.len();
    let Some(world) = chain_world(model, &leg.chain, rotations) else {
        return;
    };
    let (ih, ik, ia) = (n - 3, n - 2, n - 1);
    let (h, kn, a) = (
        world[ih].translation.vector,
        world[ik].translation.vector,
        world[ia].translation.vector,
    );
    let target = a + Vector3::new(0.0, dy, 0.0);
    let (l1, l2) = ((kn - h).norm(), (a - kn).norm());
    if l1 < 1e-9 || l2 < 1e-9 {
        return;
    }
    let reach = |d: f64| d.clamp((l1 - l2).abs() + 1e-6, l1 + l2 - 1e-6);
    let interior = |d: f64| {
        ((l1 * l1 + l2 * l2 - d * d) / (2.0 * l1 * l2))
            .clamp(-1.0, 1.0)
            .acos()
    };
    let bend = interior(reach((a - h).norm())) - interior(reach((target - h).norm()));
    let Some(hinge) = Unit::try_new((kn - h).cross(&(a - kn)), 1e-9) else {
        return; // a straight leg has no plane to bend in
    };
    // The knee turn that gives the new hip-to-ankle distance (either sense; take the one that
    // fits), then the hip turn that puts the ankle on the target.
    let want = reach((target - h).norm());
    let knee_turn = [bend, -bend]
        .into_iter()
        .map(|b| UnitQuaternion::from_axis_angle(&hinge, b))
        .min_by(|x, y| {
            let dx = ((kn + *x * (a - kn)) - h).norm() - want;
            let dy_ = ((kn + *y * (a - kn)) - h).norm() - want;
            dx.abs().total_cmp(&dy_.abs())
        })
        .unwrap_or_else(UnitQuaternion::identity);
    let bent = kn + knee_turn * (a - kn);
    let hip_turn = UnitQuaternion::rotation_between(&(bent - h), &(target - h))
        .unwrap_or_else(UnitQuaternion::identity);
    let thigh = hip_turn * world[ih].rotation;
    let shin = hip_turn * knee_turn * world[ik].rotation;
    let parent = world[ih - 1].rotation;
    let locals = [
        (leg.chain[ih], parent.inverse() * thigh),
        (leg.chain[ik], thigh.inverse() * shin),
        (leg.chain[ia], shin.inverse() * world[ia].rotation),
    ];
    for (j, q) in locals {
        if let Some(order) = model.joints[j].euler_order() {
            let range = model.rotation_range[j].clone();
            let near = [
                rotations[range.start],
                rotations[range.start + 1],
                rotations[range.start + 2],
            ];
            rotations[range].copy_from_slice(&order.from_quaternion_near(&q, near));
        }
    }
}

/// Pelvis-relative world transforms (heading excluded) of the joints of `chain` (the pelvis
/// first, each the parent of the next), from the pose's rotation channels; `None` for chains
/// longer than 16 joints.
pub(crate) fn chain_world(
    model: &CharacterModel,
    chain: &[usize],
    rotations: &[f64],
) -> Option<[Isometry3<f64>; 16]> {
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
