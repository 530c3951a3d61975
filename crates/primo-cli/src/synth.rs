//! `primo synth walk -o FILE.bvh`: a synthetic walking clip that primo makes itself.
//!
//! An 18-joint Y-up skeleton in centimetres (hips, spine, neck, head, shoulders, elbows,
//! wrists, hips, knees, ankles, toes) at 120 Hz, facing +Z. Joint curves follow textbook gait
//! kinematics as functions of the gait phase `p` in cycles (0 = left heel strike): hip flexion
//! about 30 degrees peak to peak, a stance and a swing knee flexion peak (15 and 60 degrees),
//! ankle plantarflexion at toe-off, pelvis bob twice per cycle, arm swing opposite the legs.
//! Every cycle gets its own small amplitude and duration change, and every value a little noise,
//! all from a seeded generator: the same seed writes the same bytes.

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
    /// Gait cycles.
    #[arg(long, default_value_t = 6)]
    cycles: usize,
}

fn gauss(p: f64, centre: f64, width: f64) -> f64 {
    // Periodic Gaussian bump in phase.
    let d = (p - centre + 0.5).rem_euclid(1.0) - 0.5;
    (-(d * d) / (2.0 * width * width)).exp()
}

/// Sagittal leg angles (degrees) at phase `p` for one side: (hip flexion, knee flexion, ankle dorsiflexion).
fn leg(p: f64) -> (f64, f64, f64) {
    let hip = 10.0 + 18.0 * (TAU * p).cos() + 3.0 * (2.0 * TAU * p + 0.6).cos();
    let knee = 5.0 + 15.0 * gauss(p, 0.13, 0.06) + 58.0 * gauss(p, 0.72, 0.09);
    let ankle =
        4.0 + 8.0 * (TAU * (p - 0.3)).sin() * gauss(p, 0.3, 0.2) - 18.0 * gauss(p, 0.64, 0.05);
    (hip, knee, ankle)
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
        joint("Hips", None, [0.0, 95.0, 0.0], true, None), // 0
        joint("Spine", Some(0), [0.0, 10.0, 0.0], false, None), // 1
        joint("Neck", Some(1), [0.0, 45.0, 0.0], false, None), // 2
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
            [0.0, -7.0, 13.0],
            false,
            Some([0.0, 0.0, 5.0]),
        ), // 13
        joint("RightHip", Some(0), [-9.0, -5.0, 0.0], false, None), // 14
        joint("RightKnee", Some(14), [0.0, -42.0, 0.0], false, None), // 15
        joint("RightAnkle", Some(15), [0.0, -41.0, 0.0], false, None), // 16
        joint(
            "RightToe",
            Some(16),
            [0.0, -7.0, 13.0],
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
    let speed = 125.0; // cm/s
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
        // Root: forward travel, bob twice per cycle, a little yaw and roll.
        let bob = 1.6 * (2.0 * TAU * q).cos();
        set(
            &mut row,
            0,
            3.0 * amp * (TAU * q).sin(),
            2.0 * amp * (2.0 * TAU * q).cos(),
            4.0 * amp * (TAU * q + 0.5).sin(),
            &mut rng,
        );
        row[0] = 1.5 * (TAU * q).sin();
        row[1] = 95.0 + amp * bob;
        row[2] = speed * t;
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
        // Legs: left at phase q, right half a cycle later. Flexion moves the foot to +Z, which is
        // a negative X rotation for a leg pointing down -Y.
        for (side, (hip_j, knee_j, ankle_j, toe_j)) in
            [(0.0, (10, 11, 12, 13)), (0.5, (14, 15, 16, 17))]
        {
            let (h, kn, an) = leg((q + side).rem_euclid(1.0));
            let sign = if side == 0.0 { 1.0 } else { -1.0 };
            set(
                &mut row,
                hip_j,
                sign * 3.0 * amp * (TAU * q).cos(),
                -amp * h,
                sign * 4.0 * amp * (TAU * (q + side)).sin(),
                &mut rng,
            );
            set(&mut row, knee_j, 0.0, amp * kn, 0.0, &mut rng);
            set(&mut row, ankle_j, 0.0, -amp * an, 0.0, &mut rng);
            set(
                &mut row,
                toe_j,
                0.0,
                10.0 * gauss((q + side).rem_euclid(1.0), 0.58, 0.06),
                0.0,
                &mut rng,
            );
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
    Bvh {
        skeleton,
        motion: Motion {
            frame_time_secs: frame_time,
            channels,
            values,
        },
        warnings: Vec::new(),
        unit: LengthUnit::Centimetres,
    }
}

/// Run `primo synth`.
pub fn run(a: Args) -> Result<()> {
    if a.kind != "walk" {
        bail!("unknown kind `{}`: primo synth makes `walk`", a.kind);
    }
    if a.cycles < 2 {
        bail!("--cycles must be at least 2");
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
