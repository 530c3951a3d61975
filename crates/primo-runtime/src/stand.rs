//! Standing: a gait taken to rest, a standing pose with a little sway, and the start again.
//!
//! Every character has a *gait level* `g` in `[0, 1]`: 1 walks (or runs) as the primitive
//! plays, 0 stands. Asked to stand ([`crate::ControlInput::stand`]), `g` goes from 1 to 0
//! along a smoothstep `g = 3u^2 - 2u^3` of a ramp `u` that moves at a constant rate, one
//! learned gait cycle from end to end (two steps: "slows down within about two steps");
//! asked to walk again it goes back up the same way. What `g` scales:
//!
//! * **the root motion**: the pelvis covers `g` times the learned step of each frame, so a
//!   stop from speed `v` covers `v T / 2` (the smoothstep's mean is one half; `T` the
//!   ramp's time): [`stopping_distance`], which the navigation starts its stop by;
//! * **the pose**: every rotation channel is `s + g (a - s)` between the gait's angles `a`
//!   and the standing pose's `s`, and the contact points are where that pose puts them
//!   (the legs' forward kinematics), so the feet the IK holds are where the legs are;
//! * **the pelvis height**: between the gait's learned height and the standing height.
//!
//! **The standing pose** (`StandPose::of`) is built from the gait itself, not from a
//! frame of it: the mean over the cycle of every channel (the upper body at rest, the arms
//! hanging as they swing about), with each leg (hip down) as it is in its own stance where its
//! foot is flattest (nearest the middle of the stance among equals); the leg IK then puts both
//! ankles below the hips, level forward, and both feet's lowest points at one height, and
//! the pelvis stands at the height that puts them on the floor. Standing, the pelvis sways sideways by
//! [`SWAY_METRES`] over [`SWAY_PERIOD_SECS`] (at most 2.4 cm/s; the feet stay held by the
//! IK), each character from its own phase, so a crowd at rest is not a still picture.
//!
//! **The feet.** While `g` is at or below [`HOLD_BELOW`] on the way down, and while it is 0,
//! both feet count as supporting: a foot on the ground stays held where it is, a foot in
//! the air is held where the pose sets it down. Once standing, a held foot more than
//! [`SETTLE_METRES`] from where the standing pose puts it is picked up and put there (one
//! foot at a time, over at least [`crate::footlock::SETTLE_STEP_SECS`], lifted along a squared
//! half sine and moved over the ground only while it is up; [`crate::footlock`]): the last steps of a stop
//! end with the feet side by side under the pelvis. On the way up the gait's own contact
//! phases apply at once (the feet step off as the root starts to move).
//!
//! **The oscillator keeps running.** The gait is taken to rest at its output, not by the
//! Hopf oscillator's bifurcation (`mu -> 0`, amplitude to zero): the coupled network, its
//! contraction rate and bounds are unchanged by who stands, so a group that stops together
//! stays in step while it stands and starts again in step, and a single character's restart
//! needs no transient of its oscillator.

use crate::model::{CharacterModel, StandPose};
use std::f64::consts::TAU;

/// Below this gait level, on the way to standing, both feet count as supporting.
pub const HOLD_BELOW: f64 = 0.5;
/// A standing foot further than this from where the standing pose puts it steps there,
/// metres.
pub const SETTLE_METRES: f64 = 0.03;
/// How high a settling step lifts the foot, metres.
pub const SETTLE_LIFT_METRES: f64 = 0.04;
/// The sideways sway of a standing pelvis, metres (amplitude).
pub const SWAY_METRES: f64 = 0.015;
/// The period of the standing sway, seconds.
pub const SWAY_PERIOD_SECS: f64 = 4.0;

/// Phases the standing pose is averaged over.
const SAMPLES: usize = 256;

impl StandPose {
    /// The standing pose of `model` (module docs). Needs the model's tables, contact
    /// points, support phases and legs.
    pub(crate) fn of(model: &CharacterModel) -> StandPose {
        let nc = model.rotation_channels();
        let np = model.points.len();
        let mut mean = vec![0.0; nc];
        let mut rot = vec![0.0; nc];
        let mut rel = vec![0.0; 3 * np];
        for k in 0..SAMPLES {
            let phase = TAU * k as f64 / SAMPLES as f64;
            model
                .baked
                .lookup_polar_into(1.0, phase, &mut rot, &mut rel);
            for (m, v) in mean.iter_mut().zip(&rot) {
                *m += v / SAMPLES as f64;
            }
        }
        // Each leg from its hip down as in its stance where its foot is flattest (nearest
        // the middle of the stance among equals).
        for leg in &model.legs {
            let Some(at) = flattest_stance(model, leg.foot) else {
                continue;
            };
            model
                .baked
                .lookup_polar_into(1.0, at * TAU, &mut rot, &mut rel);
            let hip = leg.chain[1];
            for j in 0..model.joints.len() {
                if descends_from(model, j, hip) {
                    for c in model.rotation_range[j].clone() {
                        mean[c] = rot[c];
                    }
                }
            }
        }
        // The feet side by side under the hips: each ankle moved (by the leg's IK, the foot's
        // orientation kept) to below its hip sideways, to the two ankles' mean forward, and to
        // the height of the lower ankle.
        let ankles: Vec<Option<(nalgebra::Vector3<f64>, nalgebra::Vector3<f64>)>> = model
            .legs
            .iter()
            .map(|leg| {
                let w = crate::footik::chain_world(model, &leg.chain, &mean)?;
                let n = leg.chain.len();
                Some((w[1].translation.vector, w[n - 1].translation.vector))
            })
            .collect();
        let placed: Vec<_> = ankles.iter().flatten().collect();
        if placed.len() == 2 {
            let forward = 0.5 * (placed[0].1.z + placed[1].1.z);
            let low = placed[0].1.y.min(placed[1].1.y);
            for (leg, a) in model.legs.iter().zip(&ankles) {
                let Some((hip, ankle)) = a else { continue };
                let target = nalgebra::Vector3::new(hip.x, low, forward);
                if let Some(world) = crate::footik::leg_world(model, leg, &mean) {
                    crate::footik::reach_from(model, leg, &world, target - ankle, &mut mean);
                }
            }
        }
        // Both feet's lowest points at one height (the feet's orientations differ a little).
        let mut points = vec![0.0; 3 * np];
        model.contact_points_of(&mean, &mut points);
        let foot_low = |points: &[f64], foot: usize| {
            model
                .points
                .iter()
                .zip(points.chunks_exact(3))
                .filter(|(p, _)| p.foot == foot)
                .map(|(_, q)| q[1])
                .fold(f64::INFINITY, f64::min)
        };
        let floor = (0..2)
            .map(|f| foot_low(&points, f))
            .fold(f64::INFINITY, f64::min);
        for leg in &model.legs {
            let up = foot_low(&points, leg.foot) - floor;
            if up.is_finite()
                && up > 0.0
                && let Some(world) = crate::footik::leg_world(model, leg, &mean)
            {
                let down = nalgebra::Vector3::new(0.0, -up, 0.0);
                crate::footik::reach_from(model, leg, &world, down, &mut mean);
            }
        }
        model.contact_points_of(&mean, &mut points);
        let lowest = points
            .chunks_exact(3)
            .map(|p| p[1])
            .fold(f64::INFINITY, f64::min);
        let height = if lowest.is_finite() {
            -lowest
        } else {
            model.root.height_at(0.0, 1.0)
        };
        StandPose {
            rotations_rad: mean,
            rel: points,
            height,
        }
    }
}

/// Whether joint `j` is `ancestor` or below it.
fn descends_from(model: &CharacterModel, j: usize, ancestor: usize) -> bool {
    let mut at = Some(j);
    while let Some(i) = at {
        if i == ancestor {
            return true;
        }
        at = model.joints[i].parent;
    }
    false
}

/// The phase (cycles) in foot `foot`'s longest stance where its points are closest to one
/// height (`None`: it never supports); among feet equally flat (within a millimetre's worth),
/// the one nearest the middle of the stance.
fn flattest_stance(model: &CharacterModel, foot: usize) -> Option<f64> {
    let bins = crate::root::GAIT_BINS as f64;
    let (start, len) = longest_stance(model, foot)?;
    let mid = ((start as f64 + len as f64 / 2.0) / bins).rem_euclid(1.0);
    let half = len as f64 / bins / 2.0;
    let np = model.points.len();
    let nc = model.rotation_channels();
    let (mut rot, mut rel) = (vec![0.0; nc], vec![0.0; 3 * np]);
    let tol = 0.001 / model.unit.metres_per_unit();
    let mut best: Option<(f64, f64, f64)> = None;
    for k in 0..=32 {
        let s = (mid - half * 0.8 + 1.6 * half * k as f64 / 32.0).rem_euclid(1.0);
        model
            .baked
            .lookup_polar_into(1.0, s * TAU, &mut rot, &mut rel);
        let ys = model
            .points
            .iter()
            .zip(rel.chunks_exact(3))
            .filter(|(p, _)| p.foot == foot)
            .map(|(_, q)| q[1]);
        let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
            (lo.min(y), hi.max(y))
        });
        let spread = hi - lo;
        let off = ((s - mid + 0.5).rem_euclid(1.0) - 0.5).abs();
        let better = match best {
            None => true,
            Some((_, bs, bo)) => spread < bs - tol || (spread < bs + tol && off < bo),
        };
        if better {
            best = Some((s, spread, off));
        }
    }
    best.map(|b| b.0)
}

/// The first bin and length of foot `foot`'s longest stance.
fn longest_stance(model: &CharacterModel, foot: usize) -> Option<(usize, usize)> {
    let bins = crate::root::GAIT_BINS;
    let bits: u8 = model
        .points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.foot == foot)
        .fold(0, |m, (k, _)| m | (1 << k));
    let down: Vec<bool> = (0..bins).map(|b| model.support[b] & bits != 0).collect();
    if !down.iter().any(|&d| d) {
        return None;
    }
    if down.iter().all(|&d| d) {
        return Some((0, bins));
    }
    // Start from a bin in the air so no run wraps.
    let start = down.iter().position(|&d| !d)?;
    let (mut best, mut best_len) = (0usize, 0usize);
    let (mut run_start, mut run_len) = (0usize, 0usize);
    for k in 1..=bins {
        let b = (start + k) % bins;
        if down[b] {
            if run_len == 0 {
                run_start = b;
            }
            run_len += 1;
            if run_len > best_len {
                best = run_start;
                best_len = run_len;
            }
        } else {
            run_len = 0;
        }
    }
    Some((best, best_len))
}

/// Move the gait ramp `ramp` (0 standing, 1 walking) one frame towards `stand`'s side at
/// one end-to-end per `ramp_secs`; returns the gait level (the ramp's smoothstep).
#[inline]
pub(crate) fn step_gait(ramp: &mut f64, stand: bool, ramp_secs: f64, frame_time_secs: f64) -> f64 {
    let rate = if ramp_secs > 0.0 {
        frame_time_secs / ramp_secs
    } else {
        1.0
    };
    *ramp = if stand {
        (*ramp - rate).max(0.0)
    } else {
        (*ramp + rate).min(1.0)
    };
    gait_level(*ramp)
}

/// The gait level of ramp `u`: `3u^2 - 2u^3`.
#[inline]
pub(crate) fn gait_level(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

/// How far a character walking at `speed` (units per second) travels while it comes to
/// rest over a ramp of `ramp_secs`, from gait ramp `ramp` (1: walking): `v T / 2` from a
/// full walk (module docs).
pub fn stopping_distance(speed: f64, ramp_secs: f64, ramp: f64) -> f64 {
    // The integral of the smoothstep from 0 to u is u^3 - u^4 / 2.
    let u = ramp.clamp(0.0, 1.0);
    speed * ramp_secs * (u * u * u - 0.5 * u * u * u * u)
}

/// The sideways sway of a standing pelvis at `time_secs`, model units, for a character whose
/// sway starts at `phase_rad`, at `rest` (1 - gait level).
#[inline]
pub(crate) fn sway(time_secs: f64, phase_rad: f64, rest: f64, metres_per_unit: f64) -> f64 {
    rest * SWAY_METRES / metres_per_unit * (TAU * time_secs / SWAY_PERIOD_SECS + phase_rad).sin()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ramp_goes_to_rest_in_its_time_and_back() {
        let mut u = 1.0;
        let mut frames = 0;
        while step_gait(&mut u, true, 1.0, 0.01) > 0.0 {
            frames += 1;
            assert!(frames < 1000);
        }
        assert!((99..=101).contains(&frames), "{frames}");
        assert_eq!(u, 0.0);
        let g = step_gait(&mut u, false, 1.0, 0.25);
        assert!((g - gait_level(0.25)).abs() < 1e-12 && g > 0.0 && g < 0.25);
    }

    #[test]
    fn the_stopping_distance_is_the_integral_of_the_level() {
        // Integrate the level numerically from a full walk.
        let (speed, secs) = (1.3, 1.1);
        let (mut u, mut d) = (1.0, 0.0);
        let dt = 1e-4;
        while u > 0.0 {
            let g0 = gait_level(u);
            let g1 = step_gait(&mut u, true, secs, dt);
            d += speed * 0.5 * (g0 + g1) * dt;
        }
        let predicted = stopping_distance(speed, secs, 1.0);
        assert!((predicted - speed * secs / 2.0).abs() < 1e-12);
        assert!((d - predicted).abs() < 1e-3, "{d} vs {predicted}");
        assert_eq!(stopping_distance(speed, secs, 0.0), 0.0);
        assert!(stopping_distance(speed, secs, 0.5) < predicted / 4.0);
    }

    /// Per foot (left, right): its heel (first point) and its points' lowest and highest
    /// heights, relative to the floor the standing height puts them on.
    fn feet_of(model: &CharacterModel) -> Vec<([f64; 3], f64, f64)> {
        let s = &model.stand;
        (0..2)
            .map(|f| {
                let pts: Vec<[f64; 3]> = model
                    .points
                    .iter()
                    .zip(s.rel.chunks_exact(3))
                    .filter(|(p, _)| p.foot == f)
                    .map(|(_, q)| [q[0], q[1] + s.height, q[2]])
                    .collect();
                let lo = pts.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
                let hi = pts.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
                (pts[0], lo, hi)
            })
            .collect()
    }

    #[test]
    fn the_standing_pose_stands_on_two_flat_feet_side_by_side() {
        let mut paths = vec![
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../data/sample_walk.primo.json"
            )
            .to_string(),
        ];
        // Another model to look at (a debugging aid): PRIMO_STAND_MODEL=FILE.
        if let Ok(p) = std::env::var("PRIMO_STAND_MODEL") {
            paths.push(p);
        }
        for path in paths {
            let model = CharacterModel::new(primo_model::Primitive::read(&path).unwrap()).unwrap();
            let cm = model.unit.metres_per_unit() * 100.0;
            let feet = feet_of(&model);
            println!("{path}: body radius {:.1} cm", model.body_radius() * cm);
            println!(
                "{path}: height {:.1} cm, feet {feet:?}",
                model.stand.height * cm
            );
            let floor = feet.iter().map(|f| f.1).fold(f64::INFINITY, f64::min);
            assert!(
                floor.abs() * cm < 1e-6,
                "{path}: lowest point at {} cm",
                floor * cm
            );
            for (_, lo, _) in &feet {
                assert!(
                    lo * cm < 1.0,
                    "{path}: a foot's lowest point at {} cm",
                    lo * cm
                );
            }
            // Side by side: the heels level along the body's forward (+Z), apart sideways.
            let (l, r) = (feet[0].0, feet[1].0);
            assert!(
                ((l[2] - r[2]) * cm).abs() < 3.0,
                "{path}: heels {} cm apart forward",
                (l[2] - r[2]) * cm
            );
            assert!(
                (5.0..40.0).contains(&((l[0] - r[0]).abs() * cm)),
                "{path}: heels {} cm apart sideways",
                (l[0] - r[0]) * cm
            );
        }
    }

    #[test]
    fn a_standing_pelvis_sways_slowly() {
        // Peak speed: 2 pi A / T.
        let peak = TAU * SWAY_METRES / SWAY_PERIOD_SECS;
        assert!(peak < 0.05, "{peak} m/s");
        assert_eq!(sway(1.0, 0.3, 0.0, 0.01), 0.0);
        let s = sway(1.0, 0.0, 1.0, 0.01);
        assert!(s.abs() <= SWAY_METRES / 0.01 + 1e-12);
    }
}
