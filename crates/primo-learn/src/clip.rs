//! Clip preparation, shared by training, `primo decompose` and anything that analyses a clip.
//!
//! 1. A converter's T-pose first frame is dropped (frame 0 much farther from frame 1 than any
//!    other consecutive pair; [`has_tpose_first_frame`]).
//! 2. Z-up clips are converted to Y-up; the up axis comes from the legs
//!    ([`primo_bvh::Bvh::detect_up_axis`]), never from where the root is placed.
//! 3. The heading is taken out. The pelvis's yaw `psi(t)` (its world rotation's twist about
//!    +Y, unwrapped) mixes the gait's own pelvis rotation with the direction the actor walks
//!    or turns to. The heading is `h(t) = mean of psi over one window centred on t + c`: a
//!    window of one period removes a periodic oscillation exactly and keeps turning and
//!    standing drift. `c` turns the mean direction of travel (the pelvis's ground velocity,
//!    rotated by `-h`) onto +Z when the clip travels, so a primitive always walks along +Z.
//!    The pelvis's rotation becomes `R_y(-h(t)) R(t)`, its ground track is re-integrated
//!    from velocities rotated by `-h(t)` (height kept), and the heading rate stays as root
//!    motion. Turning therefore no longer looks like joint variance.
//! 4. The floor is levelled. Some takes are walked on a floor that is not level to the
//!    capture (the CMU walk's standing toes rise 5 cm over two metres): every step's footfall
//!    is then higher than the last, and a primitive learned from it cannot stand both feet on
//!    a level floor. The lowest point of the body in the frames where it stands still gives
//!    floor heights against the forward position; their least-squares slope `b` (outliers
//!    beyond three median deviations dropped) turns the whole clip about the lateral axis by
//!    `atan b`, so the floor is level. Slopes below 0.2 degrees, or spans under 50 cm, are
//!    left alone.
//! 5. Joints near gimbal lock are re-expressed. A Tait-Bryan order `R = R_a R_b R_c` is
//!    singular where the middle angle reaches +-90 degrees: the first and last axes align, and
//!    near it the two outer angles swing by about `1 / cos b` times the rotation, in opposite
//!    directions (the Bandai Spine, ZXY with X at 83-87 degrees, swings Z and Y by 70 degrees
//!    while the spine turns a few). Learned channel by channel, their errors no longer cancel
//!    and the joint jitters. A joint whose own order's middle angle exceeds
//!    `90 - gimbal_margin` degrees somewhere in the clip is re-expressed in the order whose
//!    largest middle angle is smallest (when that is at least half the margin better;
//!    [`primo_bvh::gimbal_free_orders`]); `source_orders` keeps its own order, which BVH
//!    output is written in again. Forward kinematics is unchanged.
//! 6. Rotation curves of every channel (radians, unwrapped) and the moving ones (standard
//!    deviation at least `min_std_rad`).

use crate::error::{LearnError, clip_error};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use ndarray::Array2;
use primo_bvh::{Bvh, EulerOrder, JointCurves, UpAxis};

/// How a clip's joints get their Euler orders (module docs, step 5).
#[derive(Debug, Clone, PartialEq, Default)]
pub enum JointOrders {
    /// Joints near gimbal lock are re-expressed in the order farthest from it.
    #[default]
    GimbalFree,
    /// Per joint: re-express it in this order (`None`: keep its own). For clips that must
    /// share a model's or another clip's orders.
    Given(Vec<Option<EulerOrder>>),
}

/// A joint's own order is re-expressed when its middle angle comes within this of gimbal
/// lock (30 degrees: the outer angles then move twice as much as the rotation).
pub const GIMBAL_MARGIN_RAD: f64 = std::f64::consts::FRAC_PI_6;

/// How to prepare a clip.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipParams {
    /// Channels that move less than this (standard deviation, radians) count as static.
    pub min_std_rad: f64,
    /// Window of the heading's moving average, seconds: one period when it is known.
    pub heading_window_secs: f64,
    /// The joints' Euler orders (module docs, step 5).
    pub orders: JointOrders,
    /// Take out one heading, the pelvis's yaw on the first frame, instead of the smoothed
    /// one: a move played once keeps its own turns (a kick that turns round) in the pelvis.
    pub first_frame_heading: bool,
}

impl Default for ClipParams {
    fn default() -> Self {
        ClipParams {
            min_std_rad: 1e-3,
            heading_window_secs: 1.0,
            orders: JointOrders::GimbalFree,
            first_frame_heading: false,
        }
    }
}

/// A clip ready for analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    /// The clip's name (file name), used in messages.
    pub name: String,
    /// The prepared motion: T-pose frame dropped, Y-up, heading taken out of the pelvis.
    pub bvh: Bvh,
    /// Every rotation channel of `bvh`, radians, unwrapped.
    pub curves: JointCurves,
    /// Indices into `curves.channels` of the channels that move.
    pub moving: Vec<usize>,
    /// The joint that carries the body's translation.
    pub pelvis: usize,
    /// The heading taken out, per frame, radians about +Y.
    pub heading_rad: Vec<f64>,
    /// Whether a converter's T-pose first frame was dropped.
    pub dropped_tpose_frame: bool,
    /// Whether the clip was converted from Z-up.
    pub converted_from_z_up: bool,
    /// The slope of the floor the clip was taken on, along the walking direction (radians,
    /// positive uphill); the clip is levelled by it.
    pub floor_slope_rad: f64,
    /// Per joint: its own Euler order when it was re-expressed in another (step 5), else
    /// `None`.
    pub source_orders: Vec<Option<EulerOrder>>,
}

impl Clip {
    /// Prepare `bvh` (see the module docs).
    pub fn prepare(bvh: &Bvh, name: &str, params: &ClipParams) -> Result<Clip, LearnError> {
        primo_anechoic::check_frame_time(bvh.frame_time_secs())
            .map_err(|e| clip_error(name, e.to_string()))?;
        if !(params.heading_window_secs.is_finite() && params.heading_window_secs > 0.0) {
            return Err(crate::error::param(
                "heading_window_secs",
                format!("must be > 0, got {}", params.heading_window_secs),
            ));
        }
        let WorldMotion {
            mut bvh,
            dropped_tpose_frame,
            converted_from_z_up,
        } = world_motion(bvh, name)?;
        let pelvis = bvh.pelvis_joint();
        let window = (params.heading_window_secs / bvh.frame_time_secs()).max(1.0);
        let window = if params.first_frame_heading {
            None
        } else {
            Some(window)
        };
        let heading_rad = take_out_heading(&mut bvh, pelvis, window)
            .map_err(|e| clip_error(name, e.to_string()))?;
        let floor_slope_rad =
            level_floor(&mut bvh, pelvis).map_err(|e| clip_error(name, e.to_string()))?;
        let orders = match &params.orders {
            JointOrders::GimbalFree => primo_bvh::gimbal_free_orders(
                &bvh,
                &primo_bvh::gimbal_margins(&bvh),
                GIMBAL_MARGIN_RAD,
            ),
            JointOrders::Given(o) if o.len() == bvh.skeleton.joints.len() => o.clone(),
            JointOrders::Given(o) => {
                return Err(crate::error::param(
                    "orders",
                    format!(
                        "{} joint orders for {} joints of {name}",
                        o.len(),
                        bvh.skeleton.joints.len()
                    ),
                ));
            }
        };
        let source_orders: Vec<Option<EulerOrder>> = bvh
            .skeleton
            .joints
            .iter()
            .zip(&orders)
            .map(|(j, o)| match (j.euler_order(), o) {
                (Some(own), Some(new)) if own != *new => Some(own),
                _ => None,
            })
            .collect();
        if source_orders.iter().any(Option::is_some) {
            // Only the joints that change: re-writing a joint in its own order would put its
            // angles in principal ranges.
            let changed: Vec<Option<EulerOrder>> = orders
                .iter()
                .zip(&source_orders)
                .map(|(o, s)| s.and(*o))
                .collect();
            bvh.set_joint_rotation_orders(&changed);
        }
        let curves = bvh.rotation_curves();
        if curves.values.iter().any(|v| !v.is_finite()) {
            return Err(clip_error(name, "a rotation value is not finite"));
        }
        let moving = (0..curves.channels.len())
            .filter(|&c| curves.std_dev(c) >= params.min_std_rad)
            .collect();
        Ok(Clip {
            name: name.to_string(),
            bvh,
            curves,
            moving,
            pelvis,
            heading_rad,
            dropped_tpose_frame,
            converted_from_z_up,
            floor_slope_rad,
            source_orders,
        })
    }

    /// Per joint: the Euler order it is learned in when that is not its own (step 5), for
    /// preparing other clips alike ([`JointOrders::Given`]).
    pub fn learned_orders(&self) -> Vec<Option<EulerOrder>> {
        self.bvh
            .skeleton
            .joints
            .iter()
            .zip(&self.source_orders)
            .map(|(j, s)| s.and(j.euler_order()))
            .collect()
    }

    /// Seconds between frames.
    pub fn frame_time_secs(&self) -> f64 {
        self.bvh.frame_time_secs()
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.curves.frames
    }

    /// The moving channels as a `frames x moving` matrix (radians).
    pub fn moving_curves(&self) -> Array2<f64> {
        let n = self.curves.channels.len();
        Array2::from_shape_fn((self.curves.frames, self.moving.len()), |(f, c)| {
            self.curves.values[f * n + self.moving[c]]
        })
    }

    /// The heading's mean rate over `start..end` frames, radians per second.
    pub fn heading_rate_rad_per_sec(&self, start: f64, end: f64) -> f64 {
        let at = |f: f64| {
            let f = f.clamp(0.0, (self.heading_rad.len() - 1) as f64);
            let i = (f.floor() as usize).min(self.heading_rad.len().saturating_sub(2));
            let a = f - i as f64;
            self.heading_rad[i] * (1.0 - a)
                + self.heading_rad[(i + 1).min(self.heading_rad.len() - 1)] * a
        };
        let secs = (end - start) * self.frame_time_secs();
        if secs > 0.0 {
            (at(end) - at(start)) / secs
        } else {
            0.0
        }
    }
}

/// A clip after steps 1 and 2 of the preparation only (module docs): the T-pose frame
/// dropped and Y-up, the heading and the floor left as they are, so that it still moves as
/// it does in the world (what `primo compare` judges).
#[derive(Debug, Clone, PartialEq)]
pub struct WorldMotion {
    /// The motion: T-pose frame dropped, Y-up.
    pub bvh: Bvh,
    /// Whether a converter's T-pose first frame was dropped.
    pub dropped_tpose_frame: bool,
    /// Whether the clip was converted from Z-up.
    pub converted_from_z_up: bool,
}

/// Steps 1 and 2 of the preparation (module docs): check the frame time, drop a converter's
/// T-pose first frame, convert Z-up to Y-up. [`Clip::prepare`] goes on from here.
pub fn world_motion(bvh: &Bvh, name: &str) -> Result<WorldMotion, LearnError> {
    primo_anechoic::check_frame_time(bvh.frame_time_secs())
        .map_err(|e| clip_error(name, e.to_string()))?;
    let mut bvh = bvh.clone();
    let dropped_tpose_frame = has_tpose_first_frame(&bvh);
    if dropped_tpose_frame {
        let c = bvh.motion.channels;
        bvh.motion.values.drain(..c);
    }
    if bvh.frames() < 2 {
        return Err(clip_error(
            name,
            format!("{} frames: at least 2 are needed", bvh.frames()),
        ));
    }
    let converted_from_z_up = bvh.detect_up_axis() == UpAxis::Z;
    if converted_from_z_up {
        bvh.convert_up_axis(UpAxis::Z, UpAxis::Y);
    }
    Ok(WorldMotion {
        bvh,
        dropped_tpose_frame,
        converted_from_z_up,
    })
}

/// Detect a converter's T-pose first frame: frame 0 much farther from frame 1 than any other
/// consecutive pair is from each other.
pub fn has_tpose_first_frame(bvh: &Bvh) -> bool {
    let n = bvh.frames();
    if n < 10 {
        return false;
    }
    let dist = |a: usize, b: usize| -> f64 {
        let (ra, rb) = (bvh.motion.row(a), bvh.motion.row(b));
        let mut d = 0.0;
        for j in &bvh.skeleton.joints {
            for (k, c) in j.channels.iter().enumerate() {
                if c.is_rotation() {
                    let i = j.first_channel + k;
                    let x = (ra[i] - rb[i] + 180.0).rem_euclid(360.0) - 180.0;
                    d += x * x;
                }
            }
        }
        d.sqrt()
    };
    let first = dist(0, 1);
    let mut steps: Vec<f64> = (1..n - 1).map(|f| dist(f, f + 1)).collect();
    steps.sort_by(f64::total_cmp);
    let p99 = steps[(steps.len() * 99 / 100).min(steps.len() - 1)];
    first > 10.0 * p99.max(1e-6) && first > 20.0
}

/// The twist angle of `q` about +Y (radians).
fn yaw_of(q: &UnitQuaternion<f64>) -> f64 {
    2.0 * q.j.atan2(q.w)
}

/// Centred moving average of `x` over `window` samples (sub-sample: each sample is the mean
/// of the linear interpolant of `x` over `[t - window/2, t + window/2]`, the window cut at
/// the ends).
fn moving_average(x: &[f64], window: f64) -> Vec<f64> {
    let n = x.len();
    // Integral of the linear interpolant from 0 to `f`.
    let mut cum = vec![0.0; n];
    for i in 1..n {
        cum[i] = cum[i - 1] + 0.5 * (x[i - 1] + x[i]);
    }
    let integral = |f: f64| -> f64 {
        let f = f.clamp(0.0, (n - 1) as f64);
        let i = (f.floor() as usize).min(n.saturating_sub(2));
        if n < 2 {
            return 0.0;
        }
        let a = f - i as f64;
        let xi = x[i] + a * (x[i + 1] - x[i]);
        cum[i] + 0.5 * a * (x[i] + xi)
    };
    (0..n)
        .map(|t| {
            let lo = (t as f64 - window / 2.0).max(0.0);
            let hi = (t as f64 + window / 2.0).min((n - 1) as f64);
            if hi - lo < 1e-9 {
                x[t]
            } else {
                (integral(hi) - integral(lo)) / (hi - lo)
            }
        })
        .collect()
}

/// Take the heading out of the pelvis (module docs, step 3); returns the heading per frame.
fn take_out_heading(
    bvh: &mut Bvh,
    pelvis: usize,
    window_frames: Option<f64>,
) -> Result<Vec<f64>, primo_bvh::BvhError> {
    let frames = bvh.frames();
    let joint = bvh.skeleton.joints[pelvis].clone();
    if joint.euler_order().is_none() {
        // The pelvis cannot express an arbitrary rotation: leave the clip as it is.
        return Ok(vec![0.0; frames]);
    }
    let mut world = Vec::new();
    let mut parent_world = Vec::with_capacity(frames);
    let mut pelvis_world = Vec::with_capacity(frames);
    for f in 0..frames {
        bvh.world_from_joint_into(f, &mut world)?;
        parent_world.push(
            joint
                .parent
                .map(|p| world[p])
                .unwrap_or_else(Isometry3::identity),
        );
        pelvis_world.push(world[pelvis]);
    }
    let mut yaw: Vec<f64> = pelvis_world.iter().map(|w| yaw_of(&w.rotation)).collect();
    for f in 1..frames {
        let d = yaw[f] - yaw[f - 1];
        yaw[f] -= (d / std::f64::consts::TAU).round() * std::f64::consts::TAU;
    }
    let smooth = match window_frames {
        Some(w) => moving_average(&yaw, w),
        None => vec![yaw.first().copied().unwrap_or(0.0); frames],
    };
    let up = Vector3::y_axis();
    let ground = |v: Vector3<f64>| Vector3::new(v.x, 0.0, v.z);
    // Mean direction of travel after the smooth heading is out.
    let mut travel = Vector3::zeros();
    let mut path = 0.0;
    for f in 1..frames {
        let step =
            ground(pelvis_world[f].translation.vector - pelvis_world[f - 1].translation.vector);
        let h = 0.5 * (smooth[f] + smooth[f - 1]);
        travel += UnitQuaternion::from_axis_angle(&up, -h) * step;
        path += step.norm();
    }
    let offset = if window_frames.is_some() && path > 0.0 && travel.norm() > 0.5 * path {
        travel.x.atan2(travel.z)
    } else {
        0.0
    };
    let heading: Vec<f64> = smooth.iter().map(|h| h + offset).collect();
    // Rewrite the pelvis: rotation without the heading, ground track re-integrated.
    let mut track = Vector3::new(0.0, 0.0, 0.0);
    for f in 0..frames {
        let p = pelvis_world[f].translation.vector;
        if f > 0 {
            let step = ground(p - pelvis_world[f - 1].translation.vector);
            let h = 0.5 * (heading[f] + heading[f - 1]);
            track += UnitQuaternion::from_axis_angle(&up, -h) * step;
        }
        let yaw_out = UnitQuaternion::from_axis_angle(&up, -heading[f]);
        let new_world = Isometry3::from_parts(
            Vector3::new(track.x, p.y, track.z).into(),
            yaw_out * pelvis_world[f].rotation,
        );
        let local = parent_world[f].inverse() * new_world;
        let row = bvh.motion.row_mut(f);
        let mut t = local.translation.vector;
        if !joint.has_position_channels() {
            // Keep the offset: only the rotation changes.
            t = joint.offset;
        }
        primo_bvh::write_joint_channels(&joint, row, &local.rotation, &t);
    }
    Ok(heading)
}

/// A synthetic walker for tests: a pelvis (6 channels) and two legs at 1 Hz, `frames` frames of
/// `dt` seconds, heading `heading(t)` (radians), a gait yaw sway of `sway_rad`.
/// Level the floor (module docs, step 4); returns the slope taken out, radians.
fn level_floor(bvh: &mut Bvh, pelvis: usize) -> Result<f64, primo_bvh::BvhError> {
    let frames = bvh.frames();
    if frames < 3 {
        return Ok(0.0);
    }
    // The lowest point of the body (joints and End Sites) per frame.
    let mut world = Vec::new();
    let mut lowest: Vec<(usize, Vector3<f64>)> = Vec::with_capacity(frames);
    for f in 0..frames {
        bvh.world_from_joint_into(f, &mut world)?;
        let mut best = (0usize, Vector3::new(0.0, f64::INFINITY, 0.0));
        let mut k = 0;
        for (i, j) in bvh.skeleton.joints.iter().enumerate() {
            let p = world[i].translation.vector;
            if p.y < best.1.y {
                best = (k, p);
            }
            k += 1;
            for e in &j.end_sites {
                let q = (world[i] * nalgebra::Point3::from(*e)).coords;
                if q.y < best.1.y {
                    best = (k, q);
                }
                k += 1;
            }
        }
        lowest.push(best);
    }
    // Standing samples: the same point lowest on both sides of a frame, barely moving.
    let dt = bvh.frame_time_secs();
    let mut samples = Vec::new();
    for f in 1..frames - 1 {
        let (a, b, c) = (lowest[f - 1], lowest[f], lowest[f + 1]);
        if a.0 == b.0 && b.0 == c.0 {
            let v = (c.1 - a.1) / (2.0 * dt);
            if (v.x * v.x + v.z * v.z).sqrt() < 20.0 * 0.01 / bvh.unit.metres_per_unit() {
                samples.push((b.1.z, b.1.y));
            }
        }
    }
    let fit = |pts: &[(f64, f64)]| -> Option<(f64, f64)> {
        let n = pts.len() as f64;
        let (mz, my) = pts
            .iter()
            .fold((0.0, 0.0), |(a, b), (z, y)| (a + z / n, b + y / n));
        let szz: f64 = pts.iter().map(|(z, _)| (z - mz) * (z - mz)).sum();
        let szy: f64 = pts.iter().map(|(z, y)| (z - mz) * (y - my)).sum();
        (szz > 0.0).then(|| (szy / szz, my - szy / szz * mz))
    };
    let span_min = 0.5 / bvh.unit.metres_per_unit();
    let zs = samples.iter().map(|s| s.0);
    let span = zs.clone().fold(f64::NEG_INFINITY, f64::max) - zs.fold(f64::INFINITY, f64::min);
    if samples.len() < 10 || span.is_nan() || span < span_min {
        return Ok(0.0);
    }
    let Some((b0, a0)) = fit(&samples) else {
        return Ok(0.0);
    };
    let mut res: Vec<f64> = samples
        .iter()
        .map(|(z, y)| (y - a0 - b0 * z).abs())
        .collect();
    res.sort_by(f64::total_cmp);
    let mad = res[res.len() / 2].max(1e-9);
    let kept: Vec<(f64, f64)> = samples
        .iter()
        .copied()
        .filter(|(z, y)| (y - a0 - b0 * z).abs() <= 3.0 * mad)
        .collect();
    let slope = fit(&kept).map_or(b0, |(b, _)| b);
    let angle = slope.atan();
    if angle.abs() < 0.2f64.to_radians() {
        return Ok(0.0);
    }
    // Turn the world about the lateral axis so the floor's forward direction is level.
    let level = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), angle);
    let joint = bvh.skeleton.joints[pelvis].clone();
    for f in 0..frames {
        bvh.world_from_joint_into(f, &mut world)?;
        let parent = joint
            .parent
            .map(|p| world[p])
            .unwrap_or_else(Isometry3::identity);
        let new_world = Isometry3::from_parts(
            (level * world[pelvis].translation.vector).into(),
            level * world[pelvis].rotation,
        );
        let local = parent.inverse() * new_world;
        let t = if joint.has_position_channels() {
            local.translation.vector
        } else {
            joint.offset
        };
        primo_bvh::write_joint_channels(&joint, bvh.motion.row_mut(f), &local.rotation, &t);
    }
    Ok(angle)
}

#[cfg(test)]
pub(crate) fn test_walker(
    frames: usize,
    dt: f64,
    heading: &dyn Fn(f64) -> f64,
    sway_rad: f64,
) -> Bvh {
    use std::f64::consts::TAU;
    let mut text = String::from(
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 90 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n \
         JOINT LeftLeg\n {\n  OFFSET 10 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -90 0\n  }\n }\n \
         JOINT RightLeg\n {\n  OFFSET -10 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -90 0\n  }\n }\n}\n",
    );
    text.push_str(&format!("MOTION\nFrames: {frames}\nFrame Time: {dt}\n"));
    let mut pos = [0.0f64, 0.0];
    for f in 0..frames {
        let t = f as f64 * dt;
        let h = heading(t);
        let yaw = h + sway_rad * (TAU * t).sin();
        pos[0] += 100.0 * dt * h.sin();
        pos[1] += 100.0 * dt * h.cos();
        let leg = 30.0 * (TAU * t).sin();
        let knee = 10.0 * (2.0 * TAU * t).cos();
        text.push_str(&format!(
            "{} 90 {} 0 0 {} {knee} {leg} 0 {knee} {} 0\n",
            pos[0],
            pos[1],
            yaw.to_degrees(),
            -leg
        ));
    }
    primo_bvh::parse(text.as_bytes()).expect("test clip parses")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    /// A pelvis (6 channels) and two legs, walking along `direction_rad` while turning at
    /// `turn_rad_per_sec`, with a gait yaw oscillation of `sway_rad` at 1 Hz.
    fn walker(direction_rad: f64, turn_rad_per_sec: f64, sway_rad: f64) -> Bvh {
        test_walker(
            300,
            0.02,
            &|t| direction_rad + turn_rad_per_sec * t,
            sway_rad,
        )
    }

    fn pelvis_yaw(clip: &Clip, f: usize) -> f64 {
        let w = clip.bvh.world_from_joint(f).expect("frame");
        yaw_of(&w[clip.pelvis].rotation)
    }

    #[test]
    fn a_straight_walk_in_any_direction_walks_along_z_and_keeps_its_sway() {
        for direction in [0.0, 0.7, PI, -2.0] {
            let bvh = walker(direction, 0.0, 0.1);
            let params = ClipParams {
                heading_window_secs: 1.0,
                ..ClipParams::default()
            };
            let clip = Clip::prepare(&bvh, "walker", &params).expect("prepares");
            let last = clip.frames() - 1;
            let track = |f: usize| {
                clip.bvh.world_from_joint(f).expect("frame")[clip.pelvis]
                    .translation
                    .vector
            };
            let d = track(last) - track(0);
            assert!(
                d.x.abs() < 1e-6 * d.z.abs() + 1e-6 && d.z > 0.0,
                "{direction}: {d:?}"
            );
            // The sway stays in the pelvis, around zero yaw.
            let yaws: Vec<f64> = (50..250).map(|f| pelvis_yaw(&clip, f)).collect();
            let max = yaws.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let min = yaws.iter().copied().fold(f64::INFINITY, f64::min);
            assert!(
                (max - 0.1).abs() < 0.01 && (min + 0.1).abs() < 0.01,
                "{direction}: {min} {max}"
            );
            // Feet relative to the pelvis are unchanged in the pelvis frame (legs untouched).
            assert_eq!(clip.bvh.motion.row(10)[6..], bvh.motion.row(10)[6..]);
        }
    }

    #[test]
    fn turning_goes_into_the_heading_not_the_joints() {
        let bvh = walker(0.3, 0.5, 0.1);
        let clip = Clip::prepare(&bvh, "turner", &ClipParams::default()).expect("prepares");
        // The pelvis yaw curve is periodic again: no drift over the clip.
        let yaws: Vec<f64> = (50..250).map(|f| pelvis_yaw(&clip, f)).collect();
        let mean_first: f64 = yaws[..50].iter().sum::<f64>() / 50.0;
        let mean_last: f64 = yaws[150..].iter().sum::<f64>() / 50.0;
        assert!(
            (mean_first - mean_last).abs() < 0.01,
            "{mean_first} {mean_last}"
        );
        let rate = clip.heading_rate_rad_per_sec(50.0, 250.0);
        assert!((rate - 0.5).abs() < 0.01, "{rate}");
    }

    #[test]
    fn moving_average_of_a_periodic_signal_over_its_period_is_its_mean() {
        let x: Vec<f64> = (0..200)
            .map(|t| 2.0 + (TAU * t as f64 / 37.5).sin())
            .collect();
        let m = moving_average(&x, 37.5);
        for v in &m[20..180] {
            assert!((v - 2.0).abs() < 2e-3, "{v}");
        }
    }

    #[test]
    fn bad_frame_times_name_the_parameter() {
        let mut bvh = walker(0.0, 0.0, 0.0);
        bvh.motion.frame_time_secs = 1e-21;
        let e = Clip::prepare(&bvh, "tiny", &ClipParams::default()).unwrap_err();
        assert!(e.to_string().contains("frame_time_secs"), "{e}");
    }
}
