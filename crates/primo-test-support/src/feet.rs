//! Feet measured in a clip by forward kinematics, independently of the runtime's own
//! bookkeeping: the ankles are found by name here, the points each stands on are the ones
//! training tracks (`primo_learn::locomotion::contact_points`), and the supporting point of a
//! frame is simply the lowest of them.

use nalgebra::Vector3;
use primo_bvh::Bvh;

/// A point of a foot: a joint and an offset in its frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootPoint {
    /// The joint.
    pub joint: usize,
    /// The offset in its frame (zero for the joint itself).
    pub offset: Vector3<f64>,
}

fn side(name: &str) -> Option<bool> {
    let l = name.to_ascii_lowercase();
    let b = name.as_bytes();
    let prefixed =
        |c: u8| b.len() > 1 && b[0].eq_ignore_ascii_case(&c) && b[1].is_ascii_uppercase();
    if l.contains("left") || l.ends_with("_l") || l.starts_with("l_") || prefixed(b'l') {
        Some(true)
    } else if l.contains("right") || l.ends_with("_r") || l.starts_with("r_") || prefixed(b'r') {
        Some(false)
    } else {
        None
    }
}

/// Heel (the foot or ankle joint), toe and toe end of both feet: the points training tracks
/// on each ankle ([`primo_learn::locomotion::contact_points`]).
pub fn foot_points(bvh: &Bvh) -> Vec<FootPoint> {
    let joints = &bvh.skeleton.joints;
    let children = bvh.skeleton.child_lists();
    let mut out = Vec::new();
    for left in [true, false] {
        let Some(ankle) = joints.iter().position(|j| {
            let l = j.name.to_ascii_lowercase();
            (l.contains("foot") || l.contains("ankle"))
                && !l.contains("toe")
                && side(&j.name) == Some(left)
        }) else {
            continue;
        };
        out.extend(
            primo_learn::locomotion::contact_points(bvh, &children, ankle)
                .into_iter()
                .map(|(_, joint, offset)| FootPoint { joint, offset }),
        );
    }
    out
}

/// What [`measure`] found, in centimetres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootMetrics {
    /// Mean ground distance the supporting point (the lowest foot point) moves per 60 Hz
    /// frame, over the frames where it stays the supporting point.
    pub mean_slide_per_60hz_frame_cm: f64,
    /// The most one point moves in total while it stays the supporting point.
    pub max_total_slide_cm: f64,
    /// The lowest any foot point goes.
    pub min_height_cm: f64,
    /// Frames in which the pelvis does not move over the ground at all.
    pub frames_without_root_motion: usize,
    /// The pelvis's mean ground speed, cm/s.
    pub speed_cm_per_sec: f64,
}

/// World positions (cm) of `points` and of the `pelvis` joint in every frame from `first`.
fn positions(
    bvh: &Bvh,
    points: &[FootPoint],
    pelvis: usize,
    first: usize,
) -> (Vec<Vec<Vector3<f64>>>, Vec<Vector3<f64>>) {
    let cm = bvh.unit.metres_per_unit() * 100.0;
    let mut world = Vec::new();
    let mut pos: Vec<Vec<Vector3<f64>>> = Vec::new();
    let mut hips = Vec::new();
    for f in first..bvh.frames() {
        bvh.world_from_joint_into(f, &mut world).unwrap();
        pos.push(points_in(&world, points, cm));
        hips.push(world[pelvis].translation.vector * cm);
    }
    (pos, hips)
}

/// `points` in the world transforms `world`, scaled by `cm` per unit.
fn points_in(
    world: &[nalgebra::Isometry3<f64>],
    points: &[FootPoint],
    cm: f64,
) -> Vec<Vector3<f64>> {
    points
        .iter()
        .map(|p| (world[p.joint] * nalgebra::Point3::from(p.offset)).coords * cm)
        .collect()
}

fn ground(v: Vector3<f64>) -> f64 {
    (v.x * v.x + v.z * v.z).sqrt()
}

/// Per frame (from the second), how far the supporting point (the lowest foot point) moved
/// over the ground since the frame before, in cm, or `None` where the support changed.
fn support_slides(pos: &[Vec<Vector3<f64>>]) -> Vec<Option<f64>> {
    let lowest = |f: usize| {
        (0..pos[f].len())
            .min_by(|&a, &b| pos[f][a].y.total_cmp(&pos[f][b].y))
            .unwrap_or(0)
    };
    (1..pos.len())
        .map(|f| {
            let (s, prev) = (lowest(f), lowest(f - 1));
            (s == prev).then(|| ground(pos[f][s] - pos[f - 1][s]))
        })
        .collect()
}

/// Per frame `f >= 1` of `bvh` (entry `f - 1`), the supporting point's ground slide since
/// frame `f - 1` in cm, `None` where the support changed hands.
pub fn slides_cm(bvh: &Bvh, points: &[FootPoint]) -> Vec<Option<f64>> {
    support_slides(&positions(bvh, points, 0, 0).0)
}

/// Measure `points` of `bvh` from `skip_secs` on; `pelvis` is the joint whose ground motion
/// counts as the body's.
pub fn measure(bvh: &Bvh, points: &[FootPoint], pelvis: usize, skip_secs: f64) -> FootMetrics {
    let dt = bvh.frame_time_secs();
    let first = ((skip_secs / dt).round() as usize).min(bvh.frames().saturating_sub(2));
    let (pos, hips) = positions(bvh, points, pelvis, first);
    let (mut slides, mut totals, mut current) = (Vec::new(), Vec::new(), 0.0);
    for s in support_slides(&pos) {
        match s {
            Some(d) => {
                slides.push(d);
                current += d;
            }
            None => {
                totals.push(current);
                current = 0.0;
            }
        }
    }
    totals.push(current);
    let min_height = pos
        .iter()
        .flatten()
        .map(|p| p.y)
        .fold(f64::INFINITY, f64::min);
    let still = (1..hips.len())
        .filter(|&f| ground(hips[f] - hips[f - 1]) < 1e-9)
        .count();
    let secs = (pos.len().saturating_sub(1)) as f64 * dt;
    FootMetrics {
        mean_slide_per_60hz_frame_cm: slides.iter().sum::<f64>()
            / slides.len().max(1) as f64
            / dt
            / 60.0,
        max_total_slide_cm: totals.iter().copied().fold(0.0, f64::max),
        min_height_cm: min_height,
        frames_without_root_motion: still,
        speed_cm_per_sec: if secs > 0.0 {
            ground(hips[hips.len() - 1] - hips[0]) / secs
        } else {
            0.0
        },
    }
}

/// [`foot_points`] split by side: `[left, right]` (a point belongs to the side its joint's
/// name says).
pub fn foot_points_by_side(bvh: &Bvh) -> [Vec<FootPoint>; 2] {
    let mut out = [Vec::new(), Vec::new()];
    for p in foot_points(bvh) {
        match side(&bvh.skeleton.joints[p.joint].name) {
            Some(true) => out[0].push(p),
            Some(false) => out[1].push(p),
            None => {}
        }
    }
    out
}

/// World positions (cm) of `points` in frame `frame` of `bvh` (empty when the frame is out
/// of range).
pub fn world_points_cm(bvh: &Bvh, points: &[FootPoint], frame: usize) -> Vec<Vector3<f64>> {
    let cm = bvh.unit.metres_per_unit() * 100.0;
    let mut world = Vec::new();
    if frame >= bvh.frames() || bvh.world_from_joint_into(frame, &mut world).is_err() {
        return Vec::new();
    }
    points_in(&world, points, cm)
}

/// Feet of a clip played in place: the most a grounded foot's lowest point (below 2 cm in
/// both frames, the same point of [`foot_points_by_side`]) moves over the ground from one
/// frame to the next, and the lowest any foot point goes, in cm.
pub fn planted_feet_cm(bvh: &Bvh) -> (f64, f64) {
    let sides = foot_points_by_side(bvh);
    assert!(sides.iter().all(|s| !s.is_empty()), "no feet found");
    let (mut slide, mut lowest) = (0.0f64, f64::INFINITY);
    let mut prev: Vec<Vec<Vector3<f64>>> = Vec::new();
    let low = |pts: &[Vector3<f64>]| {
        (0..pts.len())
            .min_by(|&a, &b| pts[a].y.total_cmp(&pts[b].y))
            .unwrap_or(0)
    };
    for f in 0..bvh.frames() {
        let now: Vec<Vec<Vector3<f64>>> =
            sides.iter().map(|s| world_points_cm(bvh, s, f)).collect();
        for (k, side) in now.iter().enumerate() {
            let i = low(side);
            lowest = lowest.min(side[i].y);
            if let Some(before) = prev.get(k)
                && low(before) == i
                && side[i].y < 2.0
                && before[i].y < 2.0
            {
                let d = side[i] - before[i];
                slide = slide.max((d.x * d.x + d.z * d.z).sqrt());
            }
        }
        prev = now;
    }
    (slide, lowest)
}

/// The largest turn of any joint from one frame to the next, degrees (each joint's local
/// rotation from its rotation channels).
pub fn largest_turn_deg(bvh: &Bvh) -> f64 {
    turns_deg(bvh).into_iter().fold(0.0, f64::max)
}

/// Per frame `f >= 1` (entry `f - 1`): the largest turn of any joint's local rotation from
/// frame `f - 1` to `f`, degrees.
pub fn turns_deg(bvh: &Bvh) -> Vec<f64> {
    let rotations = |f: usize| -> Vec<nalgebra::UnitQuaternion<f64>> {
        let row = bvh.motion.row(f);
        bvh.skeleton
            .joints
            .iter()
            .map(|joint| {
                primo_bvh::channel_rotation(joint.channels.iter().enumerate().filter_map(
                    |(k, c)| match c {
                        primo_bvh::Channel::Rotation(axis) => {
                            Some((*axis, row[joint.first_channel + k].to_radians()))
                        }
                        primo_bvh::Channel::Position(_) => None,
                    },
                ))
            })
            .collect()
    };
    let mut out = Vec::with_capacity(bvh.frames().saturating_sub(1));
    if bvh.frames() == 0 {
        return out;
    }
    let mut prev = rotations(0);
    for f in 1..bvh.frames() {
        let now = rotations(f);
        out.push(
            prev.iter()
                .zip(&now)
                .map(|(a, b)| a.angle_to(b).to_degrees())
                .fold(0.0, f64::max),
        );
        prev = now;
    }
    out
}
