//! `primo synth walk -o FILE.bvh`: a synthetic walking clip that primo makes itself.
//!
//! An 18-joint Y-up skeleton in centimetres (hips, spine, neck, head, shoulders, elbows,
//! wrists, hips, knees, ankles, toes) at 120 Hz, facing +Z, walking at about 1.2 m/s with a
//! 1.1 s gait cycle. The legs come from their feet: over the gait phase `p` in cycles (0 = the
//! left foot lands) each ankle follows a path relative to its hip (on the ground and moving
//! back at the walking speed for the 60 % of the cycle it stands, lifted and brought forward in
//! the swing), and the hip and knee angles that put it there are solved in the sagittal plane
//! (two-link inverse kinematics); the foot stays level while it stands, pushes off at the end of
//! the stance and lifts its toe in the swing. The trunk rotates and the pelvis bobs twice per
//! cycle, and the arms swing opposite the legs. Every cycle gets its own small amplitude and
//! duration change, and the upper body a little noise, all from a seeded generator: the same
//! seed writes the same bytes.
//!
//! The root's translation is not made up either: each frame the lowest point of the feet
//! (heels, toes, toe ends) is put on the floor (height 0), and while a point stays the lowest
//! it stays where it is on the ground, so the clip's own supporting foot never slides.

use anyhow::{Result, bail};
use primo_bvh::{Axis, Bvh, Channel, Joint, LengthUnit, Motion, Skeleton, WriteOptions};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;
use std::path::PathBuf;

/// Arguments of `primo synth`.
#[derive(clap::Args)]
pub struct Args {
    /// What to make: `walk`.
    kind: String,
    /// Output BVH file.
    #[arg(short = 'o', long = "out")]
    out: PathBuf,
    /// Seed of the cycle-to-cycle variation and noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Gait cycles (2 to 1,000: about 18 minutes of walking).
    #[arg(long, default_value_t = 6)]
    cycles: usize,
}

/// Most cycles `primo synth` writes (about 18 minutes, 132,000 frames, 73 MB of BVH).
pub const MAX_CYCLES: usize = 1_000;

/// Leg geometry: hip to knee, knee to ankle, ankle height above the sole (the toe joint's
/// drop), centimetres.
const THIGH: f64 = 42.0;
const SHANK: f64 = 41.0;
const ANKLE_HEIGHT: f64 = 7.0;
/// Hip-to-ankle distance of a standing leg at mid-stance (its knee about 30 degrees bent).
const STANCE_LEG: f64 = 80.0;
/// Fraction of the cycle a foot stands.
const STANCE: f64 = 0.6;
/// How far the ankle travels back relative to the hip while it stands.
const STANCE_TRAVEL: f64 = 56.0;

/// A foot's path at phase `p`: the ankle's forward position relative to its hip, whether it
/// stands, its lift above the ground (swing) and its pitch (degrees, toe down positive): level
/// in the stance, pushing off at its end, easing back in the swing.
fn foot_path(p: f64, scale: f64) -> (f64, bool, f64, f64) {
    let travel = STANCE_TRAVEL * scale;
    if p < STANCE {
        let s = p / STANCE;
        // Push-off: the heel rises over the last fifth of the stance (toe pinned).
        let push = ((s - 0.8) / 0.2).clamp(0.0, 1.0);
        (travel * (0.5 - s), true, 0.0, 25.0 * push * push)
    } else {
        // Forward again, leaving and meeting the ground at the stance's speed (a cubic
        // Hermite curve with the stance's slope at both ends), lifted on a half sine.
        let s = (p - STANCE) / (1.0 - STANCE);
        let slope = -travel * (1.0 - STANCE) / STANCE;
        let (h00, h10, h01, h11) = (
            2.0 * s * s * s - 3.0 * s * s + 1.0,
            s * s * s - 2.0 * s * s + s,
            -2.0 * s * s * s + 3.0 * s * s,
            s * s * s - s * s,
        );
        let forward = h00 * (-0.5 * travel) + h10 * slope + h01 * (0.5 * travel) + h11 * slope;
        let lift = 9.0 * (std::f64::consts::PI * s).sin();
        let back = (s / 0.5).min(1.0);
        let level = 0.5 + 0.5 * (std::f64::consts::PI * back).cos();
        let pitch = 25.0 * level - 8.0 * (std::f64::consts::PI * s).sin();
        (forward, false, lift, pitch)
    }
}

/// Hip flexion and knee flexion (degrees) that put the ankle at `(forward, up)` from the hip
/// (two-link inverse kinematics in the sagittal plane, the knee bending backwards).
fn leg_ik(forward: f64, up: f64) -> (f64, f64) {
    let d = (forward * forward + up * up)
        .sqrt()
        .clamp(1.0, THIGH + SHANK - 0.5);
    let knee = std::f64::consts::PI
        - ((THIGH * THIGH + SHANK * SHANK - d * d) / (2.0 * THIGH * SHANK))
            .clamp(-1.0, 1.0)
            .acos();
    let to_ankle = forward.atan2(-up);
    let inner = ((THIGH * THIGH + d * d - SHANK * SHANK) / (2.0 * THIGH * d))
        .clamp(-1.0, 1.0)
        .acos();
    ((to_ankle + inner).to_degrees(), knee.to_degrees())
}

fn joint(
    name: &str,
    parent: Option<usize>,
    offset: [f64; 3],
    root: bool,
    end: Option<[f64; 3]>,
) -> Joint {
    let rot = [
        Channel::Rotation(Axis::Z),
        Channel::Rotation(Axis::X),
        Channel::Rotation(Axis::Y),
    ];
    let mut channels = Vec::new();
    if root {
        channels.extend([
            Channel::Position(Axis::X),
            Channel::Position(Axis::Y),
            Channel::Position(Axis::Z),
        ]);
    }
    channels.extend(rot);
    Joint {
        name: name.into(),
        parent,
        offset: offset.into(),
        channels,
        end_sites: end.into_iter().map(Into::into).collect(),
        first_channel: 0,
    }
}

/// The synthetic walk.
pub fn walk(seed: u64, cycles: usize) -> Bvh {
    let j = vec![
        joint(
            "Hips",
            None,
            [0.0, STANCE_LEG + ANKLE_HEIGHT + 5.0, 0.0],
            true,
            None,
        ), // 0
        joint("Spine", Some(0), [0.0, 10.0, 0.0], false, None), // 1
        joint("Neck", Some(1), [0.0, 45.0, 0.0], false, None),  // 2
        joint(
            "Head",
            Some(2),
            [0.0, 10.0, 0.0],
            false,
            Some([0.0, 18.0, 0.0]),
        ), // 3
        joint("LeftShoulder", Some(1), [18.0, 40.0, 0.0], false, None), // 4
        joint("LeftElbow", Some(4), [0.0, -28.0, 0.0], false, None), // 5
        joint(
            "LeftWrist",
            Some(5),
            [0.0, -26.0, 0.0],
            false,
            Some([0.0, -8.0, 0.0]),
        ), // 6
        joint("RightShoulder", Some(1), [-18.0, 40.0, 0.0], false, None), // 7
        joint("RightElbow", Some(7), [0.0, -28.0, 0.0], false, None), // 8
        joint(
            "RightWrist",
            Some(8),
            [0.0, -26.0, 0.0],
            false,
            Some([0.0, -8.0, 0.0]),
        ), // 9
        joint("LeftHip", Some(0), [9.0, -5.0, 0.0], false, None), // 10
        joint("LeftKnee", Some(10), [0.0, -42.0, 0.0], false, None), // 11
        joint("LeftAnkle", Some(11), [0.0, -41.0, 0.0], false, None), // 12
        joint(
            "LeftToe",
            Some(12),
            [0.0, -ANKLE_HEIGHT, 13.0],
            false,
            Some([0.0, 0.0, 5.0]),
        ), // 13
        joint("RightHip", Some(0), [-9.0, -5.0, 0.0], false, None), // 14
        joint("RightKnee", Some(14), [0.0, -42.0, 0.0], false, None), // 15
        joint("RightAnkle", Some(15), [0.0, -41.0, 0.0], false, None), // 16
        joint(
            "RightToe",
            Some(16),
            [0.0, -ANKLE_HEIGHT, 13.0],
            false,
            Some([0.0, 0.0, 5.0]),
        ), // 17
    ];
    let mut skeleton = Skeleton { joints: j };
    let mut first = 0;
    for jt in &mut skeleton.joints {
        jt.first_channel = first;
        first += jt.channels.len();
    }
    let channels = first;
    let frame_time = 1.0 / 120.0;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Per-cycle duration and amplitude.
    let cycle: Vec<(f64, f64)> = (0..cycles)
        .map(|_| {
            (
                1.1 * (1.0 + rng.random_range(-0.02..0.02)),
                1.0 + rng.random_range(-0.03..0.03),
            )
        })
        .collect();
    let total: f64 = cycle.iter().map(|c| c.0).sum();
    let frames = (total / frame_time).floor() as usize;
    let mut values = Vec::with_capacity(frames * channels);
    let mut row = vec![0.0; channels];
    for f in 0..frames {
        let t = f as f64 * frame_time;
        // Phase: whole cycles passed plus the fraction of the current one.
        let (mut start, mut k) = (0.0, 0);
        while k + 1 < cycles && start + cycle[k].0 <= t {
            start += cycle[k].0;
            k += 1;
        }
        let (dur, amp) = cycle[k];
        let p = k as f64 + ((t - start) / dur).min(0.999_999);
        let q = p.rem_euclid(1.0);
        row.iter_mut().for_each(|v| *v = 0.0);
        let firsts: Vec<usize> = skeleton.joints.iter().map(|j| j.first_channel).collect();
        // Z, X and Y rotation (degrees) of a joint, plus noise.
        let set = |row: &mut [f64], joint: usize, z: f64, x: f64, y: f64, rng: &mut ChaCha8Rng| {
            let b = firsts[joint] + if joint == 0 { 3 } else { 0 };
            row[b] = z + rng.random_range(-0.3..0.3);
            row[b + 1] = x + rng.random_range(-0.3..0.3);
            row[b + 2] = y + rng.random_range(-0.3..0.3);
        };
        // Root: bob twice per cycle (lowest at mid-stance... the feet decide the height), a
        // little pitch, roll and yaw; its translation is set from the feet afterwards.
        let bob = 1.2 * (2.0 * TAU * q).cos();
        let _ = bob;
        set(
            &mut row,
            0,
            3.0 * amp * (TAU * q).sin(),
            2.0 * amp * (2.0 * TAU * q).cos(),
            4.0 * amp * (TAU * q + 0.5).sin(),
            &mut rng,
        );

        // Trunk counter-rotation, head steadying.
        set(
            &mut row,
            1,
            -1.5 * amp * (TAU * q).sin(),
            4.0 + 1.5 * (2.0 * TAU * q).cos(),
            -6.0 * amp * (TAU * q + 0.5).sin(),
            &mut rng,
        );
        set(
            &mut row,
            2,
            0.0,
            -3.0 - 1.0 * (2.0 * TAU * q).cos(),
            2.0 * amp * (TAU * q + 0.5).sin(),
            &mut rng,
        );
        set(&mut row, 3, 0.0, -2.0, 0.0, &mut rng);
        // Legs: left at phase q, right half a cycle later. The swinging ankle is lifted from
        // the ground under the pelvis, and the hip and knee angles that put each ankle there
        // are solved. Flexion moves the foot to +Z, which is a
        // negative X rotation for a leg pointing down -Y; the foot's pitch is the sum of the
        // three X rotations, so the ankle makes up the rest.
        let paths = [foot_path(q, amp), foot_path((q + 0.5).rem_euclid(1.0), amp)];
        // The pelvis vaults over each standing foot: as high as a standing leg of STANCE_LEG
        // allows at mid-stance, lowest when both feet stand (a smooth bob twice a cycle).
        let half = 0.5 * STANCE_TRAVEL * amp;
        let high = STANCE_LEG;
        let low = (STANCE_LEG * STANCE_LEG - half * half).sqrt();
        let height = 0.5 * (high + low) + 0.5 * (high - low) * (2.0 * TAU * (q - 0.3)).cos();
        for (k, (hip_j, knee_j, ankle_j, toe_j)) in
            [(10, 11, 12, 13), (14, 15, 16, 17)].into_iter().enumerate()
        {
            let (forward, _, lift, pitch) = paths[k];
            // A pitched foot raises its ankle so the toe stays where the flat foot's was (the
            // heel rises at push-off, the toe clears the ground as the swing begins).
            let p = pitch.to_radians();
            let rise = ANKLE_HEIGHT * p.cos() + 13.0 * p.sin() - ANKLE_HEIGHT;
            let (h, kn) = leg_ik(forward, -height + lift + rise);
            let sign = if k == 0 { 1.0 } else { -1.0 };
            let ps = (q + 0.5 * k as f64).rem_euclid(1.0);
            let b = firsts[hip_j];
            row[b] = sign * 3.0 * amp * (TAU * q).cos();
            row[b + 1] = -h;
            row[b + 2] = sign * 4.0 * amp * (TAU * ps).sin();
            let b = firsts[knee_j];
            row[b + 1] = kn;
            let b = firsts[ankle_j];
            row[b + 1] = pitch + h - kn;
            let b = firsts[toe_j];
            row[b + 1] = -pitch.max(0.0) * 0.8;
        }
        // Arms swing opposite to the leg on the same side; elbows flex a little more forward.
        for (side, (sh, el, wr), lat) in [(0.0, (4, 5, 6), 1.0), (0.5, (7, 8, 9), -1.0)] {
            let swing = 16.0 * amp * (TAU * (q + side)).cos();
            set(&mut row, sh, lat * 6.0, swing, 0.0, &mut rng);
            set(
                &mut row,
                el,
                0.0,
                -(18.0 + 8.0 * (TAU * (q + side)).cos()) * amp,
                0.0,
                &mut rng,
            );
            set(&mut row, wr, 0.0, -5.0, 0.0, &mut rng);
        }
        values.extend_from_slice(&row);
    }
    let mut bvh = Bvh {
        skeleton,
        motion: Motion {
            frame_time_secs: frame_time,
            channels,
            values,
        },
        warnings: Vec::new(),
        unit: LengthUnit::Centimetres,
    };
    plant_feet(&mut bvh);
    bvh
}

/// Set the root's translation so that the lowest foot point stands on the floor and does not
/// slide while it stays the lowest (module docs).
fn plant_feet(bvh: &mut Bvh) {
    // Heel, toe and toe end of each foot: (joint, offset).
    let points: [(usize, [f64; 3]); 6] = [
        (12, [0.0, 0.0, 0.0]),
        (13, [0.0, 0.0, 0.0]),
        (13, [0.0, 0.0, 5.0]),
        (16, [0.0, 0.0, 0.0]),
        (17, [0.0, 0.0, 0.0]),
        (17, [0.0, 0.0, 5.0]),
    ];
    let mut world = Vec::new();
    let (mut root, mut anchor) = ([0.0f64; 2], [0.0f64; 2]);
    let mut support: Option<usize> = None;
    for f in 0..bvh.frames() {
        bvh.motion.row_mut(f)[..3].copy_from_slice(&[0.0, 0.0, 0.0]);
        if bvh.world_from_joint_into(f, &mut world).is_err() {
            return;
        }
        let rel: Vec<nalgebra::Vector3<f64>> = points
            .iter()
            .map(|(j, o)| (world[*j] * nalgebra::Point3::from(*o)).coords)
            .collect();
        if let Some(s) = support {
            root = [anchor[0] - rel[s].x, anchor[1] - rel[s].z];
        }
        let lowest = (0..points.len())
            .min_by(|&a, &b| rel[a].y.total_cmp(&rel[b].y))
            .unwrap_or(0);
        if support != Some(lowest) {
            anchor = [root[0] + rel[lowest].x, root[1] + rel[lowest].z];
            support = Some(lowest);
        }
        let row = bvh.motion.row_mut(f);
        row[0] = root[0];
        row[1] = -rel[lowest].y;
        row[2] = root[1];
    }
}

/// Run `primo synth`.
pub fn run(a: Args) -> Result<()> {
    if a.kind != "walk" {
        bail!("unknown kind `{}`: primo synth makes `walk`", a.kind);
    }
    if !(2..=MAX_CYCLES).contains(&a.cycles) {
        bail!(
            "invalid --cycles {}: primo synth writes 2 to {MAX_CYCLES} cycles (about {:.0} minutes of walking; each cycle is 1.1 s, 132 frames, 73 kB)",
            a.cycles,
            MAX_CYCLES as f64 * 1.1 / 60.0
        );
    }
    let bvh = walk(a.seed, a.cycles);
    primo_bvh::write_file(&bvh, &a.out, WriteOptions::default())?;
    println!(
        "wrote {} ({} frames, {} joints)",
        a.out.display(),
        bvh.frames(),
        bvh.skeleton.joints.len()
    );
    Ok(())
}
