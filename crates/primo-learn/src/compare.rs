//! What an animator sees: simulated clips judged against the source clip on the same
//! skeleton (`primo compare`).
//!
//! # Preparation
//!
//! Every clip, the source and the simulated ones, is prepared alike by
//! [`world_motion`](crate::clip::world_motion): a converter's T-pose first frame dropped and
//! Z-up turned to Y-up, as [`Clip`](crate::Clip) does, but the heading is **not** taken out
//! and the floor is not levelled: the figures judge the motion in the world. Lengths are
//! converted to centimetres with the clip's [`LengthUnit`](primo_bvh::LengthUnit) (BVH stores
//! no unit; primo assumes centimetres). The simulated clips must have the source's skeleton:
//! the same joints, in the same order, with the same parents and End Site counts (channels
//! and offsets may differ: primo writes its output in the portable layout).
//!
//! The **pelvis** is the source's [`Bvh::pelvis_joint`] (the joint training uses), the same
//! joint in every clip. The **body** is the pelvis and every joint and End Site below it
//! (a static root above the pelvis, which in some rigs sits at the world origin, is no part
//! of the body). The **feet** are [`find_feet`]'s and their points are the ones training
//! stands on (heel, toe, toe end; `contact_points`). A foot's lowest point at frame `f` is
//! the lowest of its points, height `y_foot(f)`.
//!
//! # Definitions
//!
//! With `N` frames `f = 0..N-1` of `dt` seconds, `p(f)` the pelvis's world position (cm) and
//! `g(v) = (v_x, v_z)` the ground part of a vector:
//!
//! * **Floor** `y_0`: the `floor_percentile` (1 %) quantile over frames of
//!   `min(y_left(f), y_right(f))`, so a source whose floor is not at height 0 works.
//! * **On the ground**: a foot is on the ground at `f` when `y_foot(f) - y_0 <=
//!   contact_height_cm` (3 cm). `airborne_fraction` is the fraction of frames with neither
//!   foot on the ground.
//! * **Gait cycle** `W` (frames): the period [`prepare_and_locate`]
//!   finds, as `primo train` does, in the clip's first `cycle_search_secs` (10 s: the
//!   search costs more than linear time in the length, 0.5 s for 40 s at 30 fps); when it
//!   finds none, `fallback_cycle_secs` (1 s) and a warning. A clip must hold at least `min_cycles` cycles and `min_frames` frames.
//! * **Travel direction** `u(f)`: the ground velocity `v(f) = g(p(f+1) - p(f-1)) / (2 dt)`
//!   (one-sided at the ends) averaged over one cycle, `V(f) = mean of v over [c - W/2, c +
//!   W/2]` with the centre `c = f` kept `W/2` from the ends (so the first and last cycles'
//!   windows are whole: a truncated window over part of a step can point backwards), and
//!   `u = V / |V|`; while `|V| < min_travel_speed_cm_per_sec` the last direction is held
//!   (the first one before it). Its angle `theta(f) = atan2(u_x, u_z)` is unwrapped.
//! * **Forward speed** `s(f) = v(f) . u(f)`. `speed_cm_per_sec` is its mean `S`,
//!   `speed_variation` is `std(s) / S` (none when `|S| < min_travel_speed_cm_per_sec`),
//!   `backwards_fraction` the fraction of frames with `s(f) < 0`, and `speed_ratio` is
//!   `S_simulated / S_source` (none when the source does not travel).
//! * **Pelvis jerk** (cm/s^3): `sqrt(mean over f of |p(f+3) - 3 p(f+2) + 3 p(f+1) - p(f)|^2)
//!   / dt^3`. Finite differences of noise grow with the frame rate, so compare clips written
//!   at the same rate: a warning says when two clips' frame times differ by more than
//!   `frame_time_tolerance` (1 %).
//! * **Heading drift** (degrees): `theta(N-1) - theta(0)`, the change of the travel
//!   direction from the first whole cycle to the last (signed, positive turning from +Z
//!   towards +X, i.e. counter-clockwise seen from above; unwrapped, so two turns are 720).
//! * **Yaw acceleration** (rad/s^2): the pelvis's world yaw `psi(f)` (the twist of its world
//!   rotation about +Y, `2 atan2(q_y, q_w)`, unwrapped); `yaw_accel_rms` is
//!   `sqrt(mean of ((psi(f+1) - 2 psi(f) + psi(f-1)) / dt^2)^2)`.
//! * **Stance slide** (cm per 60 Hz frame): for every frame `f < N-1` and foot on the ground
//!   at `f`, the ground speed of the point that is the foot's lowest at `f`,
//!   `|g(q(f+1) - q(f))| / dt`, times `slide_frame_secs` (1/60 s); the mean over those
//!   (frame, foot) pairs (none when no foot is ever on the ground).
//! * **Lowest point** (cm): the lowest height any joint or End Site of the body reaches,
//!   relative to the floor: for the source its estimate `y_0`, for simulated clips height
//!   `simulated_floor_cm` (0: primo writes its floor there), so a simulated body that sinks
//!   into the floor or floats above it shows here (their own `y_0` is reported as
//!   `floor_cm`).
//! * **Closest approach** (cm, several simulated clips: characters of one simulation in one
//!   world frame): the minimum over the frames they share and over pairs of clips of the
//!   distance between the bodies' bone segments (each joint of the body to its parent, each
//!   End Site to its joint; segment-to-segment distance). Per frame the bodies' bounding
//!   boxes are swept along x, a pair's segments are only measured when its boxes are closer
//!   than that pair's best so far, and then only the segment pairs whose own boxes are: the
//!   result is exact, and the cost per frame is a box test per pair plus the segments of the
//!   pairs coming closer than ever before.
//! * **Speed over the cycle**: `s` over the cycles from one touch-down of the left foot (a
//!   frame it is on the ground after a frame off it) to the next, those lasting within 25 %
//!   of the period `W`, each resampled on its own length at phases `i / n`, `i = 0..=n`
//!   (`phase_samples`), and averaged (so a take whose cycles vary, or that starts from rest,
//!   stays aligned at every touch-down); without two such touch-downs, whole cycles of `W`
//!   frames from the first touch-down (or frame 0).
//!
//! * **Trunk turn rate** (degrees/s): the trunk is the chain of joints from the pelvis's
//!   child up to the head, the joint of the body's highest End Site in the first frame (the
//!   Bandai Spine, Chest, Neck, Head; CMU's LowerBack up to Head). Per trunk joint, the
//!   angular speed of its local rotation between frames, `angle(R(f)^-1 R(f+1)) / dt`, and
//!   its 99th percentile over the frames (`trunk_turn_rate_p99_deg_per_sec`, per joint by
//!   name); `trunk_turn_rate_ratio` is the largest ratio over the trunk's joints of the
//!   simulated clip's to the source's. A joint near gimbal lock whose angles are learned
//!   apart turns much faster than the source's.
//! * **Head jitter** (cm): `sqrt(mean over f of |h(f) - (h(f-1) + h(f+1)) / 2|^2)` of the
//!   head's (the trunk's last joint's) position `h` in the pelvis's frame,
//!   `R_pelvis^-1 (p_head - p_pelvis)`: the deviation from the straight line through its
//!   neighbours (smooth motion gives `dt^2 |h''| / 2`), so the trunk's own jitter, apart from
//!   the root motion (judged by the pelvis jerk); `head_world_jitter_cm` is the same of the
//!   head's world position. Compare clips at the same frame rate.
//!
//! With several simulated clips the comparison's own figures are the means over the clips
//! (those a clip has), and its closest approach the minimum.

use crate::error::{LearnError, clip_error, param};
use crate::locomotion::{contact_points, find_feet};
use crate::{TrainParams, prepare_and_locate};
use nalgebra::{Point3, UnitQuaternion, Vector3};
use primo_bvh::Bvh;
use serde_json::{Map, Value, json};
use std::f64::consts::TAU;

/// How `compare` measures (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct CompareParams {
    /// A foot within this height of the floor is on the ground, cm.
    pub contact_height_cm: f64,
    /// The floor is this quantile (0..1) of the feet's lowest point over frames.
    pub floor_percentile: f64,
    /// Where primo puts the floor of simulated clips, cm.
    pub simulated_floor_cm: f64,
    /// The travel direction's window when no gait cycle is found, seconds.
    pub fallback_cycle_secs: f64,
    /// The gait cycle is looked for in the clip's first this many seconds.
    pub cycle_search_secs: f64,
    /// A clip must hold at least this many gait cycles.
    pub min_cycles: f64,
    /// A clip must hold at least this many frames.
    pub min_frames: usize,
    /// Stance slide is given per frame of this length, seconds (1/60: a 60 Hz frame).
    pub slide_frame_secs: f64,
    /// Frame times differing by more than this fraction get a warning.
    pub frame_time_tolerance: f64,
    /// Below this smoothed ground speed the travel direction is held, cm/s.
    pub min_travel_speed_cm_per_sec: f64,
    /// Samples of the speed over the cycle (`phase_samples + 1` phases 0..=1).
    pub phase_samples: usize,
}

impl Default for CompareParams {
    fn default() -> Self {
        CompareParams {
            contact_height_cm: 3.0,
            floor_percentile: 0.01,
            simulated_floor_cm: 0.0,
            fallback_cycle_secs: 1.0,
            cycle_search_secs: 10.0,
            min_cycles: 1.0,
            min_frames: 8,
            slide_frame_secs: 1.0 / 60.0,
            frame_time_tolerance: 0.01,
            min_travel_speed_cm_per_sec: 1.0,
            phase_samples: 100,
        }
    }
}

impl CompareParams {
    /// Check every value; the error names the field.
    pub fn validate(&self) -> Result<(), LearnError> {
        let positive = [
            ("contact_height_cm", self.contact_height_cm),
            ("fallback_cycle_secs", self.fallback_cycle_secs),
            ("cycle_search_secs", self.cycle_search_secs),
            ("min_cycles", self.min_cycles),
            ("slide_frame_secs", self.slide_frame_secs),
            ("frame_time_tolerance", self.frame_time_tolerance),
            (
                "min_travel_speed_cm_per_sec",
                self.min_travel_speed_cm_per_sec,
            ),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(param(name, format!("must be finite and > 0, got {v}")));
            }
        }
        if !(0.0..=1.0).contains(&self.floor_percentile) {
            return Err(param(
                "floor_percentile",
                format!("must be 0..1, got {}", self.floor_percentile),
            ));
        }
        if !self.simulated_floor_cm.is_finite() {
            return Err(param("simulated_floor_cm", "must be finite"));
        }
        if self.min_frames < 4 {
            return Err(param(
                "min_frames",
                format!(
                    "must be at least 4 (jerk needs them), got {}",
                    self.min_frames
                ),
            ));
        }
        if !(2..=10_000).contains(&self.phase_samples) {
            return Err(param(
                "phase_samples",
                format!("must be 2..10000, got {}", self.phase_samples),
            ));
        }
        Ok(())
    }
}

/// One clip's figures (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct MotionFigures {
    /// The clip's name.
    pub name: String,
    /// Frames compared (after a T-pose frame).
    pub frames: usize,
    /// Seconds between frames.
    pub frame_time_secs: f64,
    /// The gait cycle, seconds.
    pub cycle_secs: f64,
    /// Whether the cycle was found (else it is `fallback_cycle_secs`).
    pub cycle_detected: bool,
    /// The floor estimate `y_0`, cm.
    pub floor_cm: f64,
    /// Mean forward speed of the pelvis, cm/s.
    pub speed_cm_per_sec: f64,
    /// Standard deviation of the forward speed over its mean (none when it does not travel).
    pub speed_variation: Option<f64>,
    /// Fraction of frames with neither foot on the ground.
    pub airborne_fraction: f64,
    /// Fraction of frames with a negative forward speed.
    pub backwards_fraction: f64,
    /// RMS third derivative of the pelvis position, cm/s^3.
    pub pelvis_jerk_cm_per_sec3: f64,
    /// Change of the travel direction from the first whole cycle to the last, degrees.
    pub heading_drift_deg: f64,
    /// RMS second derivative of the pelvis's world yaw, rad/s^2.
    pub yaw_accel_rms_rad_per_sec2: f64,
    /// Mean ground speed of grounded feet's lowest points, cm per `slide_frame_secs`.
    pub stance_slide_cm_per_frame: Option<f64>,
    /// Lowest height of the body relative to its floor, cm.
    pub lowest_point_cm: f64,
    /// Mean forward speed over the gait cycle at phases `i / n`, `i = 0..=n`, cm/s.
    pub speed_over_cycle_cm_per_sec: Vec<f64>,
    /// Per trunk joint (name, 99th percentile of its local turn rate in degrees/s), pelvis
    /// side first.
    pub trunk_turn_rate_p99_deg_per_sec: Vec<(String, f64)>,
    /// RMS deviation of the head's position in the pelvis's frame from its neighbours' mean,
    /// cm: the trunk's own jitter.
    pub head_jitter_cm: f64,
    /// The same of the head's world position (the root motion's included), cm.
    pub head_world_jitter_cm: f64,
}

/// One simulated clip against the source.
#[derive(Debug, Clone, PartialEq)]
pub struct FileComparison {
    /// Its figures.
    pub figures: MotionFigures,
    /// Its mean forward speed over the source's (none when the source does not travel).
    pub speed_ratio: Option<f64>,
    /// Its body's closest approach to another simulated clip's, cm (none with one clip).
    pub closest_approach_cm: Option<f64>,
}

/// Where two simulated bodies came closest.
#[derive(Debug, Clone, PartialEq)]
pub struct Approach {
    /// Distance between their bone segments, cm.
    pub distance_cm: f64,
    /// The two clips (indices into [`Comparison::files`]).
    pub files: (usize, usize),
    /// Frame.
    pub frame: usize,
    /// Time of that frame, seconds.
    pub time_secs: f64,
}

/// Simulated clips against their source.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The source's figures.
    pub source: MotionFigures,
    /// Each simulated clip.
    pub files: Vec<FileComparison>,
    /// The means over the simulated clips (name `mean`), closest approach the minimum.
    pub mean: FileComparison,
    /// The closest approach of two simulated bodies (none with one clip).
    pub closest_approach: Option<Approach>,
    /// Things to know: no gait cycle found, frame rates that differ.
    pub warnings: Vec<String>,
}

/// Which joints and End Sites make the body, and its bone segments.
struct Body {
    pelvis: usize,
    /// Points: `(joint, None)` is the joint, `(joint, Some(k))` its `k`-th End Site.
    points: Vec<(usize, Option<usize>)>,
    /// Bone segments as pairs of indices into `points`.
    segments: Vec<(usize, usize)>,
}

impl Body {
    fn of(bvh: &Bvh, pelvis: usize) -> Body {
        let joints = &bvh.skeleton.joints;
        let below = |j: usize| j == pelvis || bvh.skeleton.descends_from(j, pelvis);
        let mut index = vec![None; joints.len()];
        let mut points = Vec::new();
        for (i, _) in joints.iter().enumerate().filter(|(i, _)| below(*i)) {
            index[i] = Some(points.len());
            points.push((i, None));
        }
        let mut segments = Vec::new();
        for (i, j) in joints.iter().enumerate() {
            let Some(me) = index[i] else { continue };
            if let Some(parent) = j.parent.and_then(|p| index[p]) {
                segments.push((parent, me));
            }
            for k in 0..j.end_sites.len() {
                segments.push((me, points.len()));
                points.push((i, Some(k)));
            }
        }
        Body {
            pelvis,
            points,
            segments,
        }
    }
}

/// One clip's world motion, centimetres.
struct Track {
    name: String,
    dt: f64,
    frames: usize,
    pelvis: Vec<Vector3<f64>>,
    pelvis_yaw_rad: Vec<f64>,
    /// Per foot, per contact point, per frame.
    feet: [Vec<Vec<Vector3<f64>>>; 2],
    /// `frames x body points`.
    body: Vec<Vector3<f64>>,
    n_body: usize,
    cycle_frames: f64,
    cycle_detected: bool,
    /// Trunk joint names, pelvis side first (module docs).
    trunk: Vec<String>,
    /// `frames x trunk joints`: their local rotations.
    trunk_rotations: Vec<UnitQuaternion<f64>>,
    /// The head's position in the pelvis's frame per frame, cm.
    head: Vec<Vector3<f64>>,
    /// The head's world position per frame, cm.
    head_world: Vec<Vector3<f64>>,
}

/// The trunk (module docs): the joints from `pelvis`'s child to the joint of the highest
/// End Site below `pelvis` in the pose `world` (world transforms of one frame, +Y up),
/// pelvis side first.
fn trunk_chain(bvh: &Bvh, pelvis: usize, world: &[nalgebra::Isometry3<f64>]) -> Vec<usize> {
    let joints = &bvh.skeleton.joints;
    let mut top: Option<(usize, f64)> = None;
    for (i, j) in joints.iter().enumerate() {
        if !bvh.skeleton.descends_from(i, pelvis) {
            continue;
        }
        for e in &j.end_sites {
            let y = (world[i] * Point3::from(*e)).y;
            if top.is_none_or(|(_, best)| y > best) {
                top = Some((i, y));
            }
        }
    }
    let Some((mut i, _)) = top else {
        return Vec::new();
    };
    let mut chain = Vec::new();
    while i != pelvis {
        chain.push(i);
        match joints[i].parent {
            Some(p) => i = p,
            None => break,
        }
    }
    chain.reverse();
    chain
}

/// The skeleton check: `bvh` has `source`'s joints, parents and End Site counts.
fn check_skeleton(
    source: &Bvh,
    source_name: &str,
    bvh: &Bvh,
    name: &str,
) -> Result<(), LearnError> {
    let (a, b) = (&source.skeleton.joints, &bvh.skeleton.joints);
    if a.len() != b.len() {
        return Err(clip_error(
            name,
            format!(
                "{} joints, the source {source_name} has {}: not the source's skeleton",
                b.len(),
                a.len()
            ),
        ));
    }
    for (ja, jb) in a.iter().zip(b) {
        let why = if ja.name != jb.name {
            format!(
                "is `{}`, the source {source_name} has `{}`",
                jb.name, ja.name
            )
        } else if ja.parent != jb.parent {
            format!("has another parent than in the source {source_name}")
        } else if ja.end_sites.len() != jb.end_sites.len() {
            format!("has other End Sites than in the source {source_name}")
        } else {
            continue;
        };
        return Err(clip_error(
            name,
            format!("joint `{}` {why}: not the source's skeleton", jb.name),
        ));
    }
    Ok(())
}

/// The gait cycle in frames, as training finds it, or the fallback with a warning.
fn gait_cycle(
    bvh: &Bvh,
    name: &str,
    params: &CompareParams,
    warnings: &mut Vec<String>,
) -> (f64, bool) {
    // The period does not depend on the number of sources; one lets clips with few moving
    // channels through. The search is limited to the first `cycle_search_secs` (its cost
    // grows faster than the clip's length).
    let duration = bvh.frames().saturating_sub(1) as f64 * bvh.frame_time_secs();
    let train = TrainParams {
        n_sources: 1,
        end_secs: (duration > params.cycle_search_secs).then_some(params.cycle_search_secs),
        ..TrainParams::new()
    };
    match prepare_and_locate(bvh, name, &train, &|_| {}) {
        Ok((_, located)) => (located.span.period_frames, true),
        Err(e) => {
            warnings.push(format!(
                "{name}: no gait cycle found, so the travel direction is smoothed over {} s ({e})",
                params.fallback_cycle_secs
            ));
            (params.fallback_cycle_secs / bvh.frame_time_secs(), false)
        }
    }
}

/// Prepare one clip (module docs) and follow its pelvis, feet and body over every frame.
fn track(
    raw: &Bvh,
    name: &str,
    body: &Body,
    params: &CompareParams,
    warnings: &mut Vec<String>,
) -> Result<Track, LearnError> {
    if let Some(i) = raw.motion.values.iter().position(|v| !v.is_finite()) {
        let c = raw.motion.channels.max(1);
        return Err(clip_error(
            name,
            format!("frame {} channel {} is not finite", i / c, i % c),
        ));
    }
    let bvh = crate::clip::world_motion(raw, name)?.bvh;
    let dt = bvh.frame_time_secs();
    let frames = bvh.frames();
    let (cycle_frames, cycle_detected) = gait_cycle(raw, name, params, warnings);
    let needed = (params.min_cycles * cycle_frames).ceil() as usize + 1;
    if frames < params.min_frames.max(needed) {
        return Err(clip_error(
            name,
            format!(
                "{frames} frames ({:.2} s): too short to compare; at least {} frames are needed ({} gait cycles of {:.2} s, min_cycles, and at least {} frames, min_frames)",
                frames as f64 * dt,
                params.min_frames.max(needed),
                params.min_cycles,
                cycle_frames * dt,
                params.min_frames
            ),
        ));
    }
    let cm = 100.0 * bvh.unit.metres_per_unit();
    let feet_joints = find_feet(&bvh, &TrainParams::new())?;
    let children = bvh.skeleton.child_lists();
    let foot_points: Vec<_> = feet_joints
        .iter()
        .map(|&ankle| contact_points(&bvh, &children, ankle))
        .collect();
    let mut t = Track {
        name: name.to_string(),
        dt,
        frames,
        pelvis: Vec::with_capacity(frames),
        pelvis_yaw_rad: Vec::with_capacity(frames),
        feet: [
            vec![Vec::with_capacity(frames); foot_points[0].len()],
            vec![Vec::with_capacity(frames); foot_points[1].len()],
        ],
        body: Vec::with_capacity(frames * body.points.len()),
        n_body: body.points.len(),
        cycle_frames,
        cycle_detected,
        trunk: Vec::new(),
        trunk_rotations: Vec::new(),
        head: Vec::with_capacity(frames),
        head_world: Vec::with_capacity(frames),
    };
    let mut world = Vec::new();
    bvh.world_from_joint_into(0, &mut world)
        .map_err(|e| clip_error(name, e.to_string()))?;
    let trunk = trunk_chain(&bvh, body.pelvis, &world);
    t.trunk = trunk
        .iter()
        .map(|&j| bvh.skeleton.joints[j].name.clone())
        .collect();
    t.trunk_rotations.reserve(frames * trunk.len());
    let joints = &bvh.skeleton.joints;
    for f in 0..frames {
        bvh.world_from_joint_into(f, &mut world)
            .map_err(|e| clip_error(name, e.to_string()))?;
        let w = &world[body.pelvis];
        t.pelvis.push(cm * w.translation.vector);
        t.pelvis_yaw_rad
            .push(2.0 * w.rotation.j.atan2(w.rotation.w));
        for (foot, pts) in foot_points.iter().enumerate() {
            for (q, (_, joint, offset)) in pts.iter().enumerate() {
                t.feet[foot][q].push(cm * (world[*joint] * Point3::from(*offset)).coords);
            }
        }
        for &(j, site) in &body.points {
            let local = site.map_or(Vector3::zeros(), |k| joints[j].end_sites[k]);
            t.body.push(cm * (world[j] * Point3::from(local)).coords);
        }
        for &j in &trunk {
            let parent = joints[j]
                .parent
                .map_or(world[j].rotation, |p| world[p].rotation);
            t.trunk_rotations.push(parent.inverse() * world[j].rotation);
        }
        if let Some(&h) = trunk.last() {
            let pelvis = &world[body.pelvis];
            t.head.push(
                cm * (pelvis.rotation.inverse()
                    * (world[h].translation.vector - pelvis.translation.vector)),
            );
            t.head_world.push(cm * world[h].translation.vector);
        }
    }
    unwrap(&mut t.pelvis_yaw_rad);
    Ok(t)
}

/// Unwrap angles in place (steps of more than half a turn are taken as wraps).
fn unwrap(x: &mut [f64]) {
    for f in 1..x.len() {
        let d = x[f] - x[f - 1];
        x[f] -= (d / TAU).round() * TAU;
    }
}

/// The `q` quantile (0..1) of `x`, linearly interpolated.
fn quantile(x: &[f64], q: f64) -> f64 {
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    let at = q * (v.len() - 1) as f64;
    let i = (at.floor() as usize).min(v.len() - 1);
    let j = (i + 1).min(v.len() - 1);
    v[i] + (at - i as f64) * (v[j] - v[i])
}

fn rms(x: impl Iterator<Item = f64>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in x {
        sum += v * v;
        n += 1;
    }
    if n == 0 { 0.0 } else { (sum / n as f64).sqrt() }
}

/// Linear interpolation of `x` at a sub-frame, clamped to the ends.
fn at(x: &[f64], f: f64) -> f64 {
    let f = f.clamp(0.0, (x.len() - 1) as f64);
    let i = (f.floor() as usize).min(x.len().saturating_sub(2));
    let j = (i + 1).min(x.len() - 1);
    x[i] + (f - i as f64) * (x[j] - x[i])
}

/// The pelvis's ground velocity (cm/s), central differences.
fn ground_velocity(t: &Track) -> Vec<[f64; 2]> {
    let n = t.frames;
    (0..n)
        .map(|f| {
            let (a, b) = (f.saturating_sub(1), (f + 1).min(n - 1));
            let d = (t.pelvis[b] - t.pelvis[a]) / ((b - a) as f64 * t.dt);
            [d.x, d.z]
        })
        .collect()
}

/// The mean of `x` over a window of `window` samples centred on each sample, the centre
/// kept `window / 2` from the ends (so the first and last windows are whole; the whole clip
/// when it is shorter than a window), of the linear interpolant.
fn cycle_average(x: &[f64], window: f64) -> Vec<f64> {
    let n = x.len();
    let last = (n - 1) as f64;
    let mut cum = vec![0.0; n];
    for i in 1..n {
        cum[i] = cum[i - 1] + 0.5 * (x[i - 1] + x[i]);
    }
    // Integral of the interpolant from 0 to `f`.
    let integral = |f: f64| -> f64 {
        let f = f.clamp(0.0, last);
        let i = (f.floor() as usize).min(n.saturating_sub(2));
        let a = f - i as f64;
        let xi = x[i] + a * (x[(i + 1).min(n - 1)] - x[i]);
        cum[i] + 0.5 * a * (x[i] + xi)
    };
    let half = (window / 2.0).min(last / 2.0);
    (0..n)
        .map(|f| {
            let c = (f as f64).clamp(half, last - half);
            if half <= 0.0 {
                x[f]
            } else {
                (integral(c + half) - integral(c - half)) / (2.0 * half)
            }
        })
        .collect()
}

/// The travel direction's unwrapped angle per frame (module docs).
fn travel_angle(v: &[[f64; 2]], window: f64, min_speed: f64) -> Vec<f64> {
    let vx: Vec<f64> = v.iter().map(|v| v[0]).collect();
    let vz: Vec<f64> = v.iter().map(|v| v[1]).collect();
    let (sx, sz) = (cycle_average(&vx, window), cycle_average(&vz, window));
    let theta: Vec<Option<f64>> = sx
        .iter()
        .zip(&sz)
        .map(|(x, z)| (x.hypot(*z) >= min_speed).then(|| x.atan2(*z)))
        .collect();
    // Hold the last direction; before the first, the first.
    let first = theta.iter().flatten().next().copied().unwrap_or(0.0);
    let mut last = first;
    let mut theta: Vec<f64> = theta
        .into_iter()
        .map(|t| {
            last = t.unwrap_or(last);
            last
        })
        .collect();
    unwrap(&mut theta);
    theta
}

/// Per foot and frame: the index of its lowest point and that point's height.
fn lowest_foot_points(t: &Track) -> [Vec<(usize, f64)>; 2] {
    let lowest = |pts: &[Vec<Vector3<f64>>]| -> Vec<(usize, f64)> {
        (0..t.frames)
            .map(|f| {
                pts.iter()
                    .enumerate()
                    .map(|(q, tr)| (q, tr[f].y))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap_or((0, f64::INFINITY))
            })
            .collect()
    };
    [lowest(&t.feet[0]), lowest(&t.feet[1])]
}

/// The figures of one clip (module docs); `floor_of_lowest_cm` is the height the lowest
/// point is measured from (none: the floor estimate).
fn figures(t: &Track, floor_of_lowest_cm: Option<f64>, params: &CompareParams) -> MotionFigures {
    let n = t.frames;
    let lowest = lowest_foot_points(t);
    let feet_min: Vec<f64> = (0..n).map(|f| lowest[0][f].1.min(lowest[1][f].1)).collect();
    let floor = quantile(&feet_min, params.floor_percentile);
    let grounded: [Vec<bool>; 2] = [0, 1].map(|k| {
        (0..n)
            .map(|f| lowest[k][f].1 - floor <= params.contact_height_cm)
            .collect()
    });
    let airborne = (0..n)
        .filter(|&f| !grounded[0][f] && !grounded[1][f])
        .count();
    let v = ground_velocity(t);
    let theta = travel_angle(&v, t.cycle_frames, params.min_travel_speed_cm_per_sec);
    let s: Vec<f64> = v
        .iter()
        .zip(&theta)
        .map(|(v, th)| v[0] * th.sin() + v[1] * th.cos())
        .collect();
    let mean = s.iter().sum::<f64>() / n as f64;
    let std = (s.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64).sqrt();
    let backwards = s.iter().filter(|x| **x < 0.0).count();
    // The first and last windows are whole cycles (cycle_average).
    let drift = theta[n - 1] - theta[0];
    let jerk = rms((0..n.saturating_sub(3)).map(|f| {
        let p = &t.pelvis;
        (p[f + 3] - 3.0 * p[f + 2] + 3.0 * p[f + 1] - p[f]).norm() / t.dt.powi(3)
    }));
    let yaw = &t.pelvis_yaw_rad;
    let yaw_accel =
        rms((1..n - 1).map(|f| (yaw[f + 1] - 2.0 * yaw[f] + yaw[f - 1]) / (t.dt * t.dt)));
    let mut slide = (0.0, 0usize);
    for f in 0..n - 1 {
        for k in 0..2 {
            if grounded[k][f] {
                let tr = &t.feet[k][lowest[k][f].0];
                let d = tr[f + 1] - tr[f];
                slide.0 += d.x.hypot(d.z) / t.dt * params.slide_frame_secs;
                slide.1 += 1;
            }
        }
    }
    let body_low = t.body.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    let travels = mean.abs() >= params.min_travel_speed_cm_per_sec;
    MotionFigures {
        name: t.name.clone(),
        frames: n,
        frame_time_secs: t.dt,
        cycle_secs: t.cycle_frames * t.dt,
        cycle_detected: t.cycle_detected,
        floor_cm: floor,
        speed_cm_per_sec: mean,
        speed_variation: travels.then(|| std / mean.abs()),
        airborne_fraction: airborne as f64 / n as f64,
        backwards_fraction: backwards as f64 / n as f64,
        pelvis_jerk_cm_per_sec3: jerk,
        heading_drift_deg: drift.to_degrees(),
        yaw_accel_rms_rad_per_sec2: yaw_accel,
        stance_slide_cm_per_frame: (slide.1 > 0).then(|| slide.0 / slide.1 as f64),
        lowest_point_cm: if body_low.is_finite() {
            body_low - floor_of_lowest_cm.unwrap_or(floor)
        } else {
            0.0
        },
        speed_over_cycle_cm_per_sec: speed_over_cycle(&s, &grounded[0], t.cycle_frames, params),
        trunk_turn_rate_p99_deg_per_sec: trunk_rates(t),
        head_jitter_cm: jitter(&t.head),
        head_world_jitter_cm: jitter(&t.head_world),
    }
}

/// `sqrt(mean over f of |x(f) - (x(f-1) + x(f+1)) / 2|^2)` (module docs, head jitter).
fn jitter(x: &[Vector3<f64>]) -> f64 {
    rms((1..x.len().saturating_sub(1)).map(|f| (x[f] - 0.5 * (x[f - 1] + x[f + 1])).norm()))
}

/// Per trunk joint, the 99th percentile of its local turn rate, degrees/s (module docs).
fn trunk_rates(t: &Track) -> Vec<(String, f64)> {
    let k = t.trunk.len();
    t.trunk
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let rates: Vec<f64> = (0..t.frames.saturating_sub(1))
                .map(|f| {
                    let a = t.trunk_rotations[f * k + i];
                    let b = t.trunk_rotations[(f + 1) * k + i];
                    a.angle_to(&b).to_degrees() / t.dt
                })
                .collect();
            let p99 = if rates.is_empty() {
                0.0
            } else {
                quantile(&rates, 0.99)
            };
            (name.clone(), p99)
        })
        .collect()
}

/// The forward speed's mean over the gait cycles, each from one touch-down of the left foot
/// to the next (module docs).
fn speed_over_cycle(s: &[f64], left_down: &[bool], w: f64, params: &CompareParams) -> Vec<f64> {
    let m = params.phase_samples;
    let touches: Vec<usize> = (1..s.len())
        .filter(|&f| left_down[f] && !left_down[f - 1])
        .collect();
    // Cycles between consecutive touch-downs that last about a period (a missed or doubled
    // touch-down is skipped), each resampled on its own length.
    let spans: Vec<(f64, f64)> = touches
        .windows(2)
        .filter_map(|p| {
            let len = (p[1] - p[0]) as f64;
            ((len - w).abs() <= 0.25 * w).then_some((p[0] as f64, len))
        })
        .collect();
    if !spans.is_empty() {
        return (0..=m)
            .map(|i| {
                let phase = i as f64 / m as f64;
                spans
                    .iter()
                    .map(|&(start, len)| at(s, start + phase * len))
                    .sum::<f64>()
                    / spans.len() as f64
            })
            .collect();
    }
    // No two touch-downs a period apart: whole periods from the first touch-down (or frame 0).
    let last = (s.len() - 1) as f64;
    let whole = |start: f64| ((last - start) / w).floor().max(0.0) as usize;
    let start = match touches.first() {
        Some(&f) if whole(f as f64) >= 1 => f as f64,
        _ => 0.0,
    };
    let cycles = whole(start).max(1);
    (0..=m)
        .map(|i| {
            let phase = i as f64 / m as f64;
            (0..cycles)
                .map(|c| at(s, start + (c as f64 + phase) * w))
                .sum::<f64>()
                / cycles as f64
        })
        .collect()
}

/// Simulated clips against the source clip (module docs). Each clip is `(bvh, name)`; the
/// name is used in messages.
pub fn compare(
    source: (&Bvh, &str),
    simulated: &[(&Bvh, &str)],
    params: &CompareParams,
) -> Result<Comparison, LearnError> {
    params.validate()?;
    if simulated.is_empty() {
        return Err(param("simulated", "at least one simulated clip is needed"));
    }
    let mut warnings = Vec::new();
    let (src_bvh, src_name) = source;
    for (bvh, name) in simulated {
        check_skeleton(src_bvh, src_name, bvh, name)?;
    }
    let pelvis = crate::clip::world_motion(src_bvh, src_name)?
        .bvh
        .pelvis_joint();
    let body = Body::of(src_bvh, pelvis);
    let src_track = track(src_bvh, src_name, &body, params, &mut warnings)?;
    let source_figures = figures(&src_track, None, params);
    drop(src_track);
    let mut tracks = Vec::with_capacity(simulated.len());
    for (bvh, name) in simulated {
        let t = track(bvh, name, &body, params, &mut warnings)?;
        let ratio = t.dt / source_figures.frame_time_secs;
        if (ratio - 1.0).abs() > params.frame_time_tolerance {
            warnings.push(format!(
                "{name} has frames of {:.5} s, the source {src_name} of {:.5} s: pelvis jerk and yaw acceleration depend on the frame rate, so compare clips written at the same rate",
                t.dt, source_figures.frame_time_secs
            ));
        }
        tracks.push(t);
    }
    let src_speed = source_figures.speed_cm_per_sec;
    let src_travels = src_speed.abs() >= params.min_travel_speed_cm_per_sec;
    let mut files: Vec<FileComparison> = tracks
        .iter()
        .map(|t| {
            let figures = figures(t, Some(params.simulated_floor_cm), params);
            FileComparison {
                speed_ratio: src_travels.then(|| figures.speed_cm_per_sec / src_speed),
                figures,
                closest_approach_cm: None,
            }
        })
        .collect();
    let closest_approach = if tracks.len() > 1 {
        let frames = tracks.iter().map(|t| t.frames).min().unwrap_or(0);
        if tracks.iter().any(|t| t.frames != frames) {
            warnings.push(format!(
                "the simulated clips have different frame counts: closest approach over the first {frames} frames"
            ));
        }
        let (pairs, best) = closest_approach(&tracks, &body.segments, frames);
        for (i, file) in files.iter_mut().enumerate() {
            file.closest_approach_cm = pairs
                .iter()
                .filter(|p| p.files.0 == i || p.files.1 == i)
                .map(|p| p.distance_cm)
                .reduce(f64::min);
        }
        best
    } else {
        None
    };
    let mean = mean_of(&files, closest_approach.as_ref());
    Ok(Comparison {
        source: source_figures,
        files,
        mean,
        closest_approach,
        warnings,
    })
}

/// The means over the files (options: over the files that have them).
fn mean_of(files: &[FileComparison], closest: Option<&Approach>) -> FileComparison {
    let n = files.len() as f64;
    let m = |f: &dyn Fn(&FileComparison) -> f64| files.iter().map(f).sum::<f64>() / n;
    let mo = |f: &dyn Fn(&FileComparison) -> Option<f64>| {
        let v: Vec<f64> = files.iter().filter_map(f).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    let first = &files[0].figures;
    let len = first.speed_over_cycle_cm_per_sec.len();
    let figures = MotionFigures {
        name: "mean".into(),
        frames: files.iter().map(|f| f.figures.frames).min().unwrap_or(0),
        frame_time_secs: m(&|f| f.figures.frame_time_secs),
        cycle_secs: m(&|f| f.figures.cycle_secs),
        cycle_detected: files.iter().all(|f| f.figures.cycle_detected),
        floor_cm: m(&|f| f.figures.floor_cm),
        speed_cm_per_sec: m(&|f| f.figures.speed_cm_per_sec),
        speed_variation: mo(&|f| f.figures.speed_variation),
        airborne_fraction: m(&|f| f.figures.airborne_fraction),
        backwards_fraction: m(&|f| f.figures.backwards_fraction),
        pelvis_jerk_cm_per_sec3: m(&|f| f.figures.pelvis_jerk_cm_per_sec3),
        heading_drift_deg: m(&|f| f.figures.heading_drift_deg),
        yaw_accel_rms_rad_per_sec2: m(&|f| f.figures.yaw_accel_rms_rad_per_sec2),
        stance_slide_cm_per_frame: mo(&|f| f.figures.stance_slide_cm_per_frame),
        lowest_point_cm: m(&|f| f.figures.lowest_point_cm),
        speed_over_cycle_cm_per_sec: (0..len)
            .map(|i| m(&|f| f.figures.speed_over_cycle_cm_per_sec[i]))
            .collect(),
        trunk_turn_rate_p99_deg_per_sec: first
            .trunk_turn_rate_p99_deg_per_sec
            .iter()
            .enumerate()
            .map(|(i, (name, _))| {
                (
                    name.clone(),
                    m(&|f| f.figures.trunk_turn_rate_p99_deg_per_sec[i].1),
                )
            })
            .collect(),
        head_jitter_cm: m(&|f| f.figures.head_jitter_cm),
        head_world_jitter_cm: m(&|f| f.figures.head_world_jitter_cm),
    };
    FileComparison {
        figures,
        speed_ratio: mo(&|f| f.speed_ratio),
        closest_approach_cm: closest.map(|c| c.distance_cm),
    }
}

/// An axis-aligned box.
#[derive(Clone, Copy)]
struct Aabb {
    lo: Vector3<f64>,
    hi: Vector3<f64>,
}

impl Aabb {
    fn of(points: impl Iterator<Item = Vector3<f64>>) -> Aabb {
        let mut b = Aabb {
            lo: Vector3::repeat(f64::INFINITY),
            hi: Vector3::repeat(f64::NEG_INFINITY),
        };
        for p in points {
            b.lo = b.lo.inf(&p);
            b.hi = b.hi.sup(&p);
        }
        b
    }

    /// The distance between two boxes (0 when they overlap): a lower bound of the distance
    /// between anything inside them.
    fn distance(&self, o: &Aabb) -> f64 {
        let gap = (o.lo - self.hi)
            .sup(&(self.lo - o.hi))
            .sup(&Vector3::zeros());
        gap.norm()
    }
}

/// The closest approach of every pair of bodies over the first `frames` frames, and the
/// closest of all (module docs: boxes swept along x, pruned by each pair's best so far).
fn closest_approach(
    tracks: &[Track],
    segments: &[(usize, usize)],
    frames: usize,
) -> (Vec<Approach>, Option<Approach>) {
    let n = tracks.len();
    let mut pairs: Vec<Approach> = Vec::with_capacity(n * (n - 1) / 2);
    for i in 0..n {
        for j in i + 1..n {
            pairs.push(Approach {
                distance_cm: f64::INFINITY,
                files: (i, j),
                frame: 0,
                time_secs: 0.0,
            });
        }
    }
    // Index of pair (i, j), i < j, in `pairs`.
    let pair_index = |i: usize, j: usize| i * n - i * (i + 1) / 2 + (j - i - 1);
    let mut boxes = Vec::with_capacity(n);
    let mut order: Vec<usize> = (0..n).collect();
    let mut seg_a = Vec::with_capacity(segments.len());
    let mut seg_b = Vec::with_capacity(segments.len());
    for f in 0..frames {
        let pts = |k: usize| &tracks[k].body[f * tracks[k].n_body..(f + 1) * tracks[k].n_body];
        boxes.clear();
        boxes.extend((0..n).map(|k| Aabb::of(pts(k).iter().copied())));
        order.sort_by(|&a, &b| boxes[a].lo.x.total_cmp(&boxes[b].lo.x));
        // The largest best of any pair bounds how far along x a partner can matter.
        let reach = pairs.iter().map(|p| p.distance_cm).fold(0.0, f64::max);
        for (oi, &a) in order.iter().enumerate() {
            for &b in &order[oi + 1..] {
                if boxes[b].lo.x - boxes[a].hi.x >= reach {
                    break;
                }
                let (i, j) = (a.min(b), a.max(b));
                let pair = &mut pairs[pair_index(i, j)];
                if boxes[i].distance(&boxes[j]) >= pair.distance_cm {
                    continue;
                }
                segment_boxes(pts(i), segments, &mut seg_a);
                segment_boxes(pts(j), segments, &mut seg_b);
                let d = bodies_distance(pts(i), pts(j), segments, &seg_a, &seg_b, pair.distance_cm);
                if d < pair.distance_cm {
                    pair.distance_cm = d;
                    pair.frame = f;
                    pair.time_secs = f as f64 * tracks[i].dt;
                }
            }
        }
    }
    let best = pairs
        .iter()
        .filter(|p| p.distance_cm.is_finite())
        .min_by(|a, b| a.distance_cm.total_cmp(&b.distance_cm))
        .cloned();
    (pairs, best)
}

fn segment_boxes(pts: &[Vector3<f64>], segments: &[(usize, usize)], out: &mut Vec<Aabb>) {
    out.clear();
    out.extend(segments.iter().map(|&(a, b)| Aabb {
        lo: pts[a].inf(&pts[b]),
        hi: pts[a].sup(&pts[b]),
    }));
}

/// The distance between two bodies' segments, or `bound` when none is closer than it.
fn bodies_distance(
    a: &[Vector3<f64>],
    b: &[Vector3<f64>],
    segments: &[(usize, usize)],
    boxes_a: &[Aabb],
    boxes_b: &[Aabb],
    bound: f64,
) -> f64 {
    let mut best = bound;
    for (sa, ba) in segments.iter().zip(boxes_a) {
        for (sb, bb) in segments.iter().zip(boxes_b) {
            if ba.distance(bb) >= best {
                continue;
            }
            best = best.min(segment_distance(a[sa.0], a[sa.1], b[sb.0], b[sb.1]));
        }
    }
    best
}

/// The distance between segments `p1 q1` and `p2 q2` (Ericson, "Real-Time Collision
/// Detection", 5.1.9).
pub fn segment_distance(
    p1: Vector3<f64>,
    q1: Vector3<f64>,
    p2: Vector3<f64>,
    q2: Vector3<f64>,
) -> f64 {
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.dot(&d1), d2.dot(&d2), d2.dot(&r));
    const EPS: f64 = 1e-18;
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let s = if denom > 1e-12 * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let t = (b * s + f) / e;
            if t < 0.0 {
                ((-c / a).clamp(0.0, 1.0), 0.0)
            } else if t > 1.0 {
                (((b - c) / a).clamp(0.0, 1.0), 1.0)
            } else {
                (s, t)
            }
        }
    };
    ((p1 + d1 * s) - (p2 + d2 * t)).norm()
}

fn opt(v: Option<f64>) -> Value {
    v.map_or(Value::Null, |v| json!(v))
}

/// The figure keys of `primo compare --json` (module docs), each with its `source_` twin.
fn figure_keys(file: &FileComparison, source: &MotionFigures) -> Map<String, Value> {
    let mut m = Map::new();
    let f = &file.figures;
    m.insert("speed_ratio".into(), opt(file.speed_ratio));
    let pairs: [(&str, Value, Value); 14] = [
        (
            "speed_cm_per_sec",
            json!(f.speed_cm_per_sec),
            json!(source.speed_cm_per_sec),
        ),
        (
            "airborne_fraction",
            json!(f.airborne_fraction),
            json!(source.airborne_fraction),
        ),
        (
            "backwards_fraction",
            json!(f.backwards_fraction),
            json!(source.backwards_fraction),
        ),
        (
            "speed_variation",
            opt(f.speed_variation),
            opt(source.speed_variation),
        ),
        (
            "pelvis_jerk",
            json!(f.pelvis_jerk_cm_per_sec3),
            json!(source.pelvis_jerk_cm_per_sec3),
        ),
        (
            "heading_drift_deg",
            json!(f.heading_drift_deg),
            json!(source.heading_drift_deg),
        ),
        (
            "yaw_accel_rms",
            json!(f.yaw_accel_rms_rad_per_sec2),
            json!(source.yaw_accel_rms_rad_per_sec2),
        ),
        (
            "stance_slide_cm_per_frame",
            opt(f.stance_slide_cm_per_frame),
            opt(source.stance_slide_cm_per_frame),
        ),
        (
            "lowest_point_cm",
            json!(f.lowest_point_cm),
            json!(source.lowest_point_cm),
        ),
        ("floor_cm", json!(f.floor_cm), json!(source.floor_cm)),
        ("cycle_secs", json!(f.cycle_secs), json!(source.cycle_secs)),
        (
            "trunk_turn_rate_p99_deg_per_sec",
            trunk_json(&f.trunk_turn_rate_p99_deg_per_sec),
            trunk_json(&source.trunk_turn_rate_p99_deg_per_sec),
        ),
        (
            "head_jitter_cm",
            json!(f.head_jitter_cm),
            json!(source.head_jitter_cm),
        ),
        (
            "head_world_jitter_cm",
            json!(f.head_world_jitter_cm),
            json!(source.head_world_jitter_cm),
        ),
    ];
    for (key, mine, theirs) in pairs {
        m.insert(key.into(), mine);
        m.insert(format!("source_{key}"), theirs);
    }
    m.insert(
        "trunk_turn_rate_ratio".into(),
        opt(f.trunk_turn_rate_ratio(source)),
    );
    m.insert("closest_approach_cm".into(), opt(file.closest_approach_cm));
    m
}

/// Trunk figures as a JSON object by joint name.
fn trunk_json(rates: &[(String, f64)]) -> Value {
    Value::Object(
        rates
            .iter()
            .map(|(name, v)| (name.clone(), json!(v)))
            .collect(),
    )
}

impl MotionFigures {
    /// The largest ratio over the trunk's joints of this clip's turn rate (99th percentile)
    /// to `source`'s (none without a trunk, or where the source's joint does not turn).
    pub fn trunk_turn_rate_ratio(&self, source: &MotionFigures) -> Option<f64> {
        self.trunk_turn_rate_p99_deg_per_sec
            .iter()
            .zip(&source.trunk_turn_rate_p99_deg_per_sec)
            .filter(|(_, s)| s.1 > 1e-9)
            .map(|(a, s)| a.1 / s.1)
            .reduce(f64::max)
    }
}

impl Comparison {
    /// The one builder of `primo compare --json`'s object: the figures (means over the
    /// simulated clips) with their `source_` twins, `closest_approach_cm` (the minimum;
    /// null with one clip), `closest_approach` (which clips, when), `files` (per clip the
    /// same keys and `file`), `source` (its name) and `warnings`.
    pub fn to_json(&self) -> Value {
        let mut top = figure_keys(&self.mean, &self.source);
        top.insert("source".into(), json!(self.source.name));
        top.insert(
            "closest_approach".into(),
            self.closest_approach.as_ref().map_or(Value::Null, |c| {
                json!({
                    "distance_cm": c.distance_cm,
                    "files": [self.files[c.files.0].figures.name, self.files[c.files.1].figures.name],
                    "frame": c.frame,
                    "time_secs": c.time_secs,
                })
            }),
        );
        let files: Vec<Value> = self
            .files
            .iter()
            .map(|f| {
                let mut m = figure_keys(f, &self.source);
                m.insert("file".into(), json!(f.figures.name));
                Value::Object(m)
            })
            .collect();
        top.insert("files".into(), Value::Array(files));
        top.insert("warnings".into(), json!(self.warnings));
        Value::Object(top)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const DT: f64 = 0.02;

    /// Cycles of 26 and 34 frames (period 30) that start at a left touch-down each: the
    /// speed over the cycle keeps its peak and trough at their phases, where whole periods
    /// from the first touch-down would drift against them.
    #[test]
    fn the_speed_over_the_cycle_follows_each_touch_down() {
        let (mut s, mut down) = (Vec::new(), Vec::new());
        for c in 0..12 {
            let len = if c % 2 == 0 { 26 } else { 34 };
            for f in 0..len {
                let phase = f as f64 / len as f64;
                s.push(100.0 + 20.0 * (TAU * phase).sin());
                down.push(f < 5);
            }
        }
        let params = CompareParams::default();
        let curve = speed_over_cycle(&s, &down, 30.0, &params);
        let m = params.phase_samples;
        let quarter = curve[m / 4];
        let three_quarters = curve[3 * m / 4];
        assert!((quarter - 120.0).abs() < 1.0, "peak {quarter}");
        assert!(
            (three_quarters - 80.0).abs() < 1.0,
            "trough {three_quarters}"
        );
    }

    /// A pelvis (6 channels) with two legs (hips 10 cm to each side, 90 cm long, swinging
    /// `leg_deg` about the lateral axis at 1 Hz), its pelvis at `pelvis(t) = (x, y, z, yaw)`.
    fn body(frames: usize, pelvis: &dyn Fn(f64) -> [f64; 4], leg_deg: f64) -> Bvh {
        let mut text = String::from(
            "HIERARCHY\nROOT Hips\n{\n OFFSET 0 90 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n \
             JOINT LeftLeg\n {\n  OFFSET 10 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -90 0\n  }\n }\n \
             JOINT RightLeg\n {\n  OFFSET -10 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -90 0\n  }\n }\n}\n",
        );
        text.push_str(&format!("MOTION\nFrames: {frames}\nFrame Time: {DT}\n"));
        for f in 0..frames {
            let t = f as f64 * DT;
            let [x, y, z, yaw] = pelvis(t);
            let leg = leg_deg * (TAU * t).sin();
            text.push_str(&format!(
                "{x} {y} {z} 0 0 {} 0 {leg} 0 0 {} 0\n",
                yaw.to_degrees(),
                -leg
            ));
        }
        primo_bvh::parse(text.as_bytes()).expect("test clip parses")
    }

    fn straight(t: f64) -> [f64; 4] {
        [0.0, 90.0, 100.0 * t, 0.0]
    }

    fn one(source: &Bvh, simulated: &Bvh) -> Comparison {
        compare(
            (source, "source"),
            &[(simulated, "simulated")],
            &CompareParams::default(),
        )
        .expect("compares")
    }

    #[test]
    fn a_constant_velocity_pelvis_is_smooth_and_forwards() {
        let b = body(500, &straight, 30.0);
        let c = one(&b, &b);
        let s = &c.source;
        assert!(
            (s.speed_cm_per_sec - 100.0).abs() < 1e-6,
            "{}",
            s.speed_cm_per_sec
        );
        assert!(
            s.speed_variation.expect("travels") < 1e-9,
            "{:?}",
            s.speed_variation
        );
        assert!(
            s.pelvis_jerk_cm_per_sec3 < 1e-3,
            "{}",
            s.pelvis_jerk_cm_per_sec3
        );
        assert_eq!(s.backwards_fraction, 0.0);
        assert!(s.heading_drift_deg.abs() < 1e-9, "{}", s.heading_drift_deg);
        assert!(s.yaw_accel_rms_rad_per_sec2 < 1e-9);
        assert!(
            s.cycle_detected && (s.cycle_secs - 1.0).abs() < 0.02,
            "{}",
            s.cycle_secs
        );
    }

    #[test]
    fn a_pelvis_that_steps_back_goes_backwards_for_the_expected_fraction() {
        let src = body(500, &straight, 30.0);
        // v = 50 + 80 pi cos(2 pi t): negative where cos < -50 / (80 pi).
        let back = body(
            500,
            &|t| [0.0, 90.0, 50.0 * t + 40.0 * (TAU * t).sin(), 0.0],
            30.0,
        );
        let c = one(&src, &back);
        let f = &c.files[0].figures;
        let expected = 1.0 - (-50.0 / (80.0 * PI)).acos() / PI;
        assert!(
            (f.backwards_fraction - expected).abs() < 0.02,
            "{} against {expected}",
            f.backwards_fraction
        );
        assert_eq!(c.source.backwards_fraction, 0.0);
        let ratio = c.files[0].speed_ratio.expect("source travels");
        assert!((ratio - 0.5).abs() < 0.01, "{ratio}");
        assert!(f.speed_variation.expect("travels") > 1.0);
        assert!(f.pelvis_jerk_cm_per_sec3 > 1000.0);
    }

    /// Every figure key of the JSON object and its `source_` twin.
    const TWINS: [&str; 10] = [
        "speed_cm_per_sec",
        "airborne_fraction",
        "backwards_fraction",
        "speed_variation",
        "pelvis_jerk",
        "heading_drift_deg",
        "yaw_accel_rms",
        "stance_slide_cm_per_frame",
        "lowest_point_cm",
        "floor_cm",
    ];

    #[test]
    fn a_clip_compared_with_itself_equals_its_source_in_every_figure() {
        let b = body(
            400,
            &|t| {
                let h = 0.2 * t;
                [
                    300.0 * (1.0 - h.cos()),
                    90.0 + 2.0 * (2.0 * TAU * t).cos(),
                    300.0 * h.sin(),
                    h + 0.1 * (TAU * t).sin(),
                ]
            },
            25.0,
        );
        let v = one(&b, &b).to_json();
        assert_eq!(v["speed_ratio"], 1.0);
        assert!(v["closest_approach_cm"].is_null());
        for key in TWINS {
            assert!(!v[key].is_null(), "{key}");
            assert_eq!(v["files"][0][key], v[key], "{key}");
            if key == "lowest_point_cm" {
                // The one figure measured from another floor: the source's from its
                // estimate, a simulated clip's from primo's floor at 0.
                let (sim, src) = (
                    v[key].as_f64().unwrap_or(0.0),
                    v["source_lowest_point_cm"].as_f64().unwrap_or(0.0),
                );
                let floor = v["floor_cm"].as_f64().unwrap_or(f64::NAN);
                assert!((sim - src - floor).abs() < 1e-9, "{sim} {src} {floor}");
                continue;
            }
            assert_eq!(v[key], v[format!("source_{key}")], "{key}");
        }
        // The figures are not trivially equal: they are not zero.
        for key in [
            "airborne_fraction",
            "pelvis_jerk",
            "heading_drift_deg",
            "yaw_accel_rms",
        ] {
            assert!(
                v[key].as_f64().expect("number").abs() > 1e-3,
                "{key}: {}",
                v[key]
            );
        }
    }

    #[test]
    fn a_steady_turn_drifts_by_its_rate_times_the_time_between_the_first_and_last_cycle() {
        let (w, frames) = (0.25, 600);
        let turn = |t: f64| {
            let h = w * t;
            [400.0 * (1.0 - h.cos()), 90.0, 400.0 * h.sin(), h]
        };
        let b = body(frames, &turn, 30.0);
        let c = one(&b, &b);
        let s = &c.source;
        let expected = (w * ((frames - 1) as f64 * DT - s.cycle_secs)).to_degrees();
        assert!(
            (s.heading_drift_deg - expected).abs() < 0.5,
            "{} against {expected}",
            s.heading_drift_deg
        );
        assert!(expected > 100.0);
        // The other way round: negative.
        let back = body(
            frames,
            &|t| {
                let [x, y, z, h] = turn(t);
                [-x, y, z, -h]
            },
            30.0,
        );
        let d = one(&back, &back).source.heading_drift_deg;
        assert!((d + expected).abs() < 0.5, "{d}");
        // A steady turn has no yaw acceleration; a 0.1 rad sway at 1 Hz has
        // 0.1 (2 pi)^2 / sqrt 2.
        assert!(
            s.yaw_accel_rms_rad_per_sec2 < 1e-6,
            "{}",
            s.yaw_accel_rms_rad_per_sec2
        );
        let sway = body(
            500,
            &|t| [0.0, 90.0, 100.0 * t, 0.1 * (TAU * t).sin()],
            30.0,
        );
        let y = one(&sway, &sway).source.yaw_accel_rms_rad_per_sec2;
        let expected = 0.1 * TAU * TAU / 2f64.sqrt();
        assert!((y / expected - 1.0).abs() < 0.01, "{y} against {expected}");
    }

    #[test]
    fn standing_legs_slide_with_the_pelvis_and_never_leave_the_ground() {
        // Legs that do not move: no gait cycle (a warning), both feet always down and
        // sliding at the pelvis's 100 cm/s.
        let b = body(300, &straight, 0.0);
        let c = one(&b, &b);
        let s = &c.source;
        assert!(!s.cycle_detected && s.cycle_secs == 1.0);
        assert!(
            c.warnings.iter().any(|w| w.contains("no gait cycle")),
            "{:?}",
            c.warnings
        );
        assert_eq!(s.airborne_fraction, 0.0);
        let slide = s.stance_slide_cm_per_frame.expect("feet down");
        assert!((slide - 100.0 / 60.0).abs() < 1e-6, "{slide}");
    }

    #[test]
    fn a_floor_off_zero_is_found_and_the_lowest_point_is_measured_from_it() {
        let src = body(500, &|t| [0.0, 140.0, 100.0 * t, 0.0], 30.0);
        let sim = body(500, &straight, 30.0);
        let c = one(&src, &sim);
        assert!(
            (c.source.floor_cm - 50.0).abs() < 0.5,
            "{}",
            c.source.floor_cm
        );
        assert!(
            c.source.lowest_point_cm.abs() < 0.5,
            "{}",
            c.source.lowest_point_cm
        );
        let f = &c.files[0].figures;
        assert!((f.airborne_fraction - c.source.airborne_fraction).abs() < 1e-9);
        assert!(f.airborne_fraction > 0.1, "{}", f.airborne_fraction);
        // The simulated body hovers: measured from primo's floor at 0.
        let hover = body(500, &|t| [0.0, 95.0, 100.0 * t, 0.0], 30.0);
        let h = one(&src, &hover).files[0].figures.lowest_point_cm;
        assert!((h - 5.0).abs() < 1e-6, "{h}");
    }

    #[test]
    fn two_bodies_side_by_side_come_as_close_as_their_legs() {
        // Hips 100 cm apart: the inner legs (at x = 10 and x = 90) are 80 cm apart.
        let shifted = |dx: f64| move |t: f64| [dx, 90.0, 100.0 * t, 0.0];
        let a = body(300, &shifted(0.0), 30.0);
        let b = body(300, &shifted(100.0), 30.0);
        let far = body(300, &shifted(300.0), 30.0);
        let c = compare(
            (&a, "a"),
            &[(&a, "a"), (&b, "b"), (&far, "far")],
            &CompareParams::default(),
        )
        .expect("compares");
        let best = c.closest_approach.as_ref().expect("several");
        assert!(
            (best.distance_cm - 80.0).abs() < 1e-9,
            "{}",
            best.distance_cm
        );
        assert_eq!(best.files, (0, 1));
        assert!((c.files[2].closest_approach_cm.expect("several") - 180.0).abs() < 1e-9);
        assert_eq!(c.to_json()["closest_approach_cm"], best.distance_cm);
    }

    #[test]
    fn the_pruned_search_finds_what_every_pair_of_segments_finds() {
        // Walkers from a circle towards (a little beside) its centre.
        let bodies: Vec<Bvh> = (0..5)
            .map(|k| {
                let a = k as f64 * 1.3;
                let h = a + PI + 0.15;
                let start = [300.0 * a.sin(), 300.0 * a.cos()];
                body(
                    300,
                    &move |t| {
                        [
                            start[0] + 100.0 * t * h.sin(),
                            90.0,
                            start[1] + 100.0 * t * h.cos(),
                            h,
                        ]
                    },
                    30.0,
                )
            })
            .collect();
        let named: Vec<(&Bvh, &str)> = bodies.iter().map(|b| (b, "w")).collect();
        let c = compare(named[0], &named, &CompareParams::default()).expect("compares");
        let pelvis = bodies[0].pelvis_joint();
        let layout = Body::of(&bodies[0], pelvis);
        let tracks: Vec<Track> = bodies
            .iter()
            .map(|b| {
                track(b, "w", &layout, &CompareParams::default(), &mut Vec::new()).expect("tracks")
            })
            .collect();
        let mut brute = f64::INFINITY;
        for f in 0..300 {
            for i in 0..5 {
                for j in i + 1..5 {
                    let (pa, pb) = (
                        &tracks[i].body[f * tracks[i].n_body..],
                        &tracks[j].body[f * tracks[j].n_body..],
                    );
                    for sa in &layout.segments {
                        for sb in &layout.segments {
                            brute =
                                brute.min(segment_distance(pa[sa.0], pa[sa.1], pb[sb.0], pb[sb.1]));
                        }
                    }
                }
            }
        }
        let found = c.closest_approach.expect("several").distance_cm;
        assert!((found - brute).abs() < 1e-9, "{found} against {brute}");
        assert!(brute < 60.0, "the walkers meet: {brute}");
    }

    #[test]
    fn segment_distances_of_known_cases() {
        let v = |x: f64, y: f64, z: f64| Vector3::new(x, y, z);
        // Crossing at right angles 2 apart.
        assert!(
            (segment_distance(v(-1., 0., 0.), v(1., 0., 0.), v(0., -1., 2.), v(0., 1., 2.)) - 2.0)
                .abs()
                < 1e-12
        );
        // Parallel, overlapping.
        assert!(
            (segment_distance(v(0., 0., 0.), v(2., 0., 0.), v(1., 3., 0.), v(3., 3., 0.)) - 3.0)
                .abs()
                < 1e-12
        );
        // Collinear, apart end to end.
        assert!(
            (segment_distance(v(0., 0., 0.), v(1., 0., 0.), v(3., 0., 0.), v(5., 0., 0.)) - 2.0)
                .abs()
                < 1e-12
        );
        // A point and a segment.
        assert!(
            (segment_distance(v(1., 1., 0.), v(1., 1., 0.), v(0., 0., 0.), v(2., 0., 0.)) - 1.0)
                .abs()
                < 1e-12
        );
        // Skew, closest at the ends.
        let d = segment_distance(v(0., 0., 0.), v(1., 0., 0.), v(2., 1., 0.), v(2., 2., 0.));
        assert!((d - 2f64.sqrt()).abs() < 1e-12, "{d}");
    }

    #[test]
    fn bad_input_is_an_error_naming_the_clip() {
        let b = body(300, &straight, 30.0);
        let short = body(30, &straight, 30.0);
        let e = compare(
            (&b, "src.bvh"),
            &[(&short, "short.bvh")],
            &CompareParams::default(),
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("short.bvh") && e.to_string().contains("too short"),
            "{e}"
        );
        let mut other = b.clone();
        other.skeleton.joints[1].name = "LeftThigh".into();
        let e = compare(
            (&b, "src.bvh"),
            &[(&other, "other.bvh")],
            &CompareParams::default(),
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("other.bvh") && e.to_string().contains("LeftThigh"),
            "{e}"
        );
        let mut nan = b.clone();
        nan.motion.values[100] = f64::NAN;
        let e = compare(
            (&b, "src.bvh"),
            &[(&nan, "nan.bvh")],
            &CompareParams::default(),
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("nan.bvh") && e.to_string().contains("not finite"),
            "{e}"
        );
        let params = CompareParams {
            contact_height_cm: -1.0,
            ..CompareParams::default()
        };
        let e = compare((&b, "src.bvh"), &[(&b, "b")], &params).unwrap_err();
        assert!(e.to_string().contains("contact_height_cm"), "{e}");
    }

    #[test]
    fn frame_rates_that_differ_get_a_warning() {
        let b = body(300, &straight, 30.0);
        let mut slow = b.clone();
        slow.motion.frame_time_secs = 0.025;
        let c = one(&b, &slow);
        assert!(
            c.warnings.iter().any(|w| w.contains("frame rate")),
            "{:?}",
            c.warnings
        );
        assert!(one(&b, &b).warnings.is_empty());
    }
}
