//! Root motion and feet: what the runtime needs to move a character over the ground.
//!
//! From the prepared clip (heading taken out, so the body travels along +Z):
//! * the pelvis's mean ground speed over the span, its mean height and its vertical bob over
//!   the time-normalised cycle, and the heading's rate per cycle (turning; below a degree per
//!   cycle it is drift and a straight walk; kept only with [`TrainParams::keep_turn`]);
//! * the pelvis's ground track over the time-normalised cycle, in the heading frame: with
//!   cycles `[b_c, b_{c+1}]` and the pelvis ground position `p(f)` at (fractional) frame `f`,
//!   the mean displacement `D(s) = mean_c p(b_c + s (b_{c+1} - b_c)) - p(b_c)` for phases
//!   `s = t / n`, the stride `S = mean_c p(b_{c+1}) - p(b_c)` and the sway `D(s) - s S`
//!   (periodic, 0 at `s = 0`). The runtime moves the pelvis by `S` per cycle plus the change
//!   of the sway, so the speed over the cycle (faster at mid-stance, slower at heel strike)
//!   and the lateral sway are the actor's. Unless the turn is kept, the stride's lateral
//!   part (the drift of a span that turns a little) is dropped: the primitive walks
//!   straight along +Z;
//! * the two feet (named on each side like a foot or ankle, else the two lowest leaf joints)
//!   and the points each stands on: the heel (the ankle joint), the toe (the ankle's child
//!   named like a toe, or its only child) and the toe's end (that joint's End Site). A point
//!   is in contact at the phases of the time-normalised mean cycle where it is within the
//!   lowest fifth of its own height range and within the slowest quarter of its own
//!   horizontal speed range (relative to the clip, so any unit and any floor height work);
//!   the foot is in contact when any of its points is;
//! * the clip's floor: the lowest any point stands over the mean cycle (reported; the runtime
//!   puts the supporting point at height 0);
//! * the clip's planted speed: the ground speed its pelvis would have if the lowest point of
//!   the feet on the ground never slid. A take whose feet skate moves its pelvis faster than
//!   its strides do; playback with planted feet reproduces the planted speed.

use crate::clip::Clip;
use crate::error::{LearnError, clip_error, param};
use crate::hyperparams::TrainParams;
use primo_bvh::Bvh;
use primo_model::{FootData, RootMotion};

fn side_of(name: &str) -> Option<&'static str> {
    let l = name.to_ascii_lowercase();
    let b = name.as_bytes();
    let prefixed =
        |c: u8| b.len() > 1 && b[0].eq_ignore_ascii_case(&c) && b[1].is_ascii_uppercase();
    if l.contains("left") || l.ends_with("_l") || l.starts_with("l_") || prefixed(b'l') {
        Some("left")
    } else if l.contains("right") || l.ends_with("_r") || l.starts_with("r_") || prefixed(b'r') {
        Some("right")
    } else {
        None
    }
}

/// The foot joints: `params.feet` names, else joints named like a foot or ankle on each side
/// (the lowest in the rest pose when several), else the two lowest leaf joints.
pub fn find_feet(bvh: &Bvh, params: &TrainParams) -> Result<[usize; 2], LearnError> {
    let sk = &bvh.skeleton;
    if let Some((l, r)) = &params.feet {
        let find = |n: &str| {
            sk.find(n).ok_or_else(|| {
                let names: Vec<&str> = sk.joints.iter().map(|j| j.name.as_str()).collect();
                param(
                    "feet",
                    format!("no joint `{n}` (joints: {})", names.join(", ")),
                )
            })
        };
        let feet = [find(l)?, find(r)?];
        if feet[0] == feet[1] {
            return Err(param("feet", format!("`{l}` and `{r}` are the same joint")));
        }
        // A foot is at the end of a leg: below the pelvis (in the skeleton) and lower than it
        // in the clip's first frame (the clip is Y-up here).
        let pelvis = bvh.pelvis_joint();
        if let Ok(world) = bvh.world_from_joint(0) {
            let hip_y = world[pelvis].translation.vector.y;
            for (&f, name) in feet.iter().zip([l, r]) {
                let below = sk.descends_from(f, pelvis);
                let y = world[f].translation.vector.y;
                if !below || y >= hip_y {
                    return Err(param(
                        "feet",
                        format!(
                            "`{name}` is not a foot: {}; feet are the ankle joints at the end of the legs (e.g. LeftAnkle,RightAnkle)",
                            if below {
                                format!(
                                    "it is not lower than the pelvis `{}` in the first frame ({y:.1} against {hip_y:.1})",
                                    sk.joints[pelvis].name
                                )
                            } else {
                                format!(
                                    "it is not below the pelvis `{}` in the skeleton",
                                    sk.joints[pelvis].name
                                )
                            }
                        ),
                    ));
                }
            }
        }
        return Ok(feet);
    }
    let rest = bvh.rest_positions();
    let height = |i: usize| rest[i].y;
    let pick = |side: &str| -> Option<usize> {
        sk.joints
            .iter()
            .enumerate()
            .filter(|(_, j)| {
                let l = j.name.to_ascii_lowercase();
                (l.contains("foot") || l.contains("ankle"))
                    && !l.contains("toe")
                    && side_of(&j.name) == Some(side)
            })
            .map(|(i, _)| i)
            .min_by(|&a, &b| height(a).total_cmp(&height(b)))
    };
    if let (Some(l), Some(r)) = (pick("left"), pick("right")) {
        return Ok([l, r]);
    }
    // Geometry: the two lowest joints without children, on opposite sides of the pelvis.
    let mut has_child = vec![false; sk.joints.len()];
    for j in &sk.joints {
        if let Some(p) = j.parent {
            has_child[p] = true;
        }
    }
    let mut leaves: Vec<usize> = (0..sk.joints.len()).filter(|&i| !has_child[i]).collect();
    leaves.sort_by(|&a, &b| height(a).total_cmp(&height(b)));
    if leaves.len() >= 2 {
        let (a, b) = (leaves[0], leaves[1]);
        return Ok(if rest[a].x >= rest[b].x {
            [a, b]
        } else {
            [b, a]
        });
    }
    Err(param(
        "feet",
        "could not find two feet: name them (left, right)",
    ))
}

/// Root motion and the feet's contact phases over the cycles bounded by `bounds` (frames of
/// `clip`), each cycle resampled to `n` phases.
pub fn learn_root_and_feet(
    clip: &Clip,
    bounds: &[f64],
    n: usize,
    params: &TrainParams,
) -> Result<(RootMotion, Vec<FootData>), LearnError> {
    let bvh = &clip.bvh;
    let pelvis = clip.pelvis;
    let feet = find_feet(bvh, params)?;
    let frames = bvh.frames();
    let first = (bounds[0].floor().max(0.0) as usize).min(frames - 1);
    let last = (bounds[bounds.len() - 1].ceil() as usize).min(frames - 1);
    let mut world = Vec::new();
    let mut pelvis_track = Vec::with_capacity(last - first + 1);
    let mut foot_tracks = [Vec::new(), Vec::new()];
    for f in first..=last {
        bvh.world_from_joint_into(f, &mut world)
            .map_err(|e| clip_error(&clip.name, e.to_string()))?;
        pelvis_track.push(world[pelvis].translation.vector);
        for (k, &ft) in feet.iter().enumerate() {
            foot_tracks[k].push(world[ft].translation.vector);
        }
    }
    let at = |track: &[nalgebra::Vector3<f64>], frame: f64| -> nalgebra::Vector3<f64> {
        let f = (frame - first as f64).clamp(0.0, (track.len() - 1) as f64);
        let i = (f.floor() as usize).min(track.len().saturating_sub(2));
        let a = f - i as f64;
        let j = (i + 1).min(track.len() - 1);
        track[i] * (1.0 - a) + track[j] * a
    };
    let k = bounds.len() - 1;
    let (b0, bk) = (bounds[0], bounds[k]);
    let start = at(&pelvis_track, b0);
    let end = at(&pelvis_track, bk);
    let ground = nalgebra::Vector2::new(end.x - start.x, end.z - start.z).norm();
    let secs = (bk - b0) * bvh.frame_time_secs();
    // Height over the time-normalised cycle.
    let cycle_mean = |track: &[nalgebra::Vector3<f64>]| -> Vec<f64> {
        (0..n)
            .map(|s| {
                let mut acc = 0.0;
                for c in 0..k {
                    let f = bounds[c] + (bounds[c + 1] - bounds[c]) * s as f64 / n as f64;
                    acc += at(track, f).y;
                }
                acc / k as f64
            })
            .collect()
    };
    let heights = cycle_mean(&pelvis_track);
    let height_mean = heights.iter().sum::<f64>() / n as f64;
    let bob: Vec<f64> = heights.iter().map(|h| h - height_mean).collect();
    let (ground_sway, mut stride) = ground_track(&|f| at(&pelvis_track, f), bounds, n);
    if !params.keep_turn {
        stride[0] = 0.0;
    }
    // Contact points: heel, toe and toe end of each foot, tracked over the span.
    let children = bvh.skeleton.child_lists();
    let points: Vec<Vec<(&'static str, usize, nalgebra::Vector3<f64>)>> = feet
        .iter()
        .map(|&ankle| contact_points(bvh, &children, ankle))
        .collect();
    let dt = bvh.frame_time_secs();
    let mut point_tracks: Vec<Vec<Vec<nalgebra::Vector3<f64>>>> = points
        .iter()
        .map(|p| vec![Vec::with_capacity(last - first + 1); p.len()])
        .collect();
    for f in first..=last {
        bvh.world_from_joint_into(f, &mut world)
            .map_err(|e| clip_error(&clip.name, e.to_string()))?;
        for (foot, pts) in points.iter().enumerate() {
            for (q, (_, joint, offset)) in pts.iter().enumerate() {
                point_tracks[foot][q]
                    .push((world[*joint] * nalgebra::Point3::from(*offset)).coords);
            }
        }
    }
    // Per point: mean height and mean horizontal speed over the cycle.
    let speed_track = |track: &[nalgebra::Vector3<f64>]| -> Vec<nalgebra::Vector3<f64>> {
        (0..track.len())
            .map(|i| {
                let (a, b) = (i.saturating_sub(1), (i + 1).min(track.len() - 1));
                let d = track[b] - track[a];
                let span = (b - a).max(1) as f64 * dt;
                nalgebra::Vector3::new(0.0, nalgebra::Vector2::new(d.x, d.z).norm() / span, 0.0)
            })
            .collect()
    };
    let profiles: Vec<Vec<(Vec<f64>, Vec<f64>)>> = point_tracks
        .iter()
        .map(|pts| {
            pts.iter()
                .map(|t| (cycle_mean(t), cycle_mean(&speed_track(t))))
                .collect()
        })
        .collect();
    let floor_height = profiles
        .iter()
        .flatten()
        .flat_map(|(h, _)| h.iter().copied())
        .fold(f64::INFINITY, f64::min);
    let lowest_band = |v: &[f64], fraction: f64| -> Vec<bool> {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let threshold = lo + fraction * (hi - lo);
        v.iter().map(|x| *x <= threshold).collect()
    };
    let mut foot_data = Vec::new();
    for (i, side) in ["left", "right"].iter().enumerate() {
        let mut any = vec![false; n];
        let mut contact_points = Vec::new();
        for ((name, joint, offset), (h, v)) in points[i].iter().zip(&profiles[i]) {
            let low = lowest_band(h, 0.2);
            let slow = lowest_band(v, 0.25);
            let mut down: Vec<bool> = low.iter().zip(&slow).map(|(a, b)| *a && *b).collect();
            clean_contact(&mut down, n / 20, n / 32);
            for (a, d) in any.iter_mut().zip(&down) {
                *a |= *d;
            }
            contact_points.push(primo_model::ContactPoint {
                name: name.to_string(),
                joint: *joint,
                offset: [offset.x, offset.y, offset.z],
                contact: intervals(&down),
            });
        }
        foot_data.push(FootData {
            joint: feet[i],
            side: side.to_string(),
            contact: intervals(&any),
            points: contact_points,
        });
    }
    let period_secs = secs / k as f64;
    // The speed the clip's own feet give: frame by frame, the pelvis moves against the lowest
    // point of the feet on the ground (as if that point stood still), or with its own motion
    // when no foot is on the ground.
    let phase_of = |frame: f64| -> f64 {
        let c = (0..k).rfind(|&c| bounds[c] <= frame).unwrap_or(0);
        ((frame - bounds[c]) / (bounds[c + 1] - bounds[c])).clamp(0.0, 1.0)
    };
    let on_ground = |intervals: &[[f64; 2]], p: f64| {
        intervals
            .iter()
            .any(|iv| (p >= iv[0] && p < iv[1]) || (p + 1.0 >= iv[0] && p + 1.0 < iv[1]))
    };
    let (f_start, f_end) = (b0.ceil() as usize, (bk.floor() as usize).min(last));
    let mut planted = nalgebra::Vector2::zeros();
    for f in f_start.max(first)..f_end {
        let p = phase_of(f as f64);
        let (i0, i1) = (f - first, f + 1 - first);
        let mut lowest: Option<(f64, nalgebra::Vector3<f64>)> = None;
        for (foot, pts) in point_tracks.iter().enumerate() {
            if !on_ground(&foot_data[foot].contact, p) {
                continue;
            }
            for t in pts {
                let rel0 = t[i0] - pelvis_track[i0];
                let rel1 = t[i1] - pelvis_track[i1];
                if lowest.is_none_or(|(y, _)| t[i0].y < y) {
                    lowest = Some((t[i0].y, rel1 - rel0));
                }
            }
        }
        let step = match lowest {
            Some((_, d)) => -d,
            None => pelvis_track[i1] - pelvis_track[i0],
        };
        planted += nalgebra::Vector2::new(step.x, step.z);
    }
    let planted_secs = (f_end.saturating_sub(f_start)) as f64 * bvh.frame_time_secs();
    Ok((
        RootMotion {
            pelvis_joint: pelvis,
            forward_speed_per_sec: if secs > 0.0 { ground / secs } else { 0.0 },
            planted_speed_per_sec: if planted_secs > 0.0 {
                planted.norm() / planted_secs
            } else {
                0.0
            },
            height_mean,
            bob,
            heading_rate_rad_per_cycle: {
                // Drift below a degree per cycle is a straight walk; a turn is kept only on
                // request.
                let rate = clip.heading_rate_rad_per_sec(b0, bk) * period_secs;
                if rate.abs() < 1f64.to_radians() || !params.keep_turn {
                    0.0
                } else {
                    rate
                }
            },
            ground_sway,
            stride_per_cycle: Some(stride),
            floor_height: if floor_height.is_finite() {
                floor_height
            } else {
                0.0
            },
        },
        foot_data,
    ))
}

/// The pelvis's ground track over the cycles bounded by `bounds` (module docs): the sway
/// `D(s) - s S` at `n` phases and the stride `S`, both `[x, z]`. `at(f)` is the pelvis's
/// position at (fractional) frame `f`.
pub(crate) fn ground_track(
    at: &dyn Fn(f64) -> nalgebra::Vector3<f64>,
    bounds: &[f64],
    n: usize,
) -> (Vec<[f64; 2]>, [f64; 2]) {
    let k = bounds.len().saturating_sub(1);
    if k == 0 || n == 0 {
        return (vec![[0.0; 2]; n], [0.0; 2]);
    }
    let mut stride = nalgebra::Vector3::zeros();
    let mut mean = vec![nalgebra::Vector3::zeros(); n];
    for c in 0..k {
        let start = at(bounds[c]);
        stride += at(bounds[c + 1]) - start;
        for (t, m) in mean.iter_mut().enumerate() {
            let f = bounds[c] + (bounds[c + 1] - bounds[c]) * t as f64 / n as f64;
            *m += at(f) - start;
        }
    }
    stride /= k as f64;
    let sway = mean
        .iter()
        .enumerate()
        .map(|(t, m)| {
            let d = m / k as f64 - stride * (t as f64 / n as f64);
            [d.x, d.z]
        })
        .collect();
    (sway, [stride.x, stride.z])
}

/// The points a foot stands on: the heel (the ankle itself), the toe (the ankle's child named
/// like a toe, else its only child) and the toe's end (the toe's, else the ankle's, first End
/// Site, unless it sits at the joint), as `(name, joint, offset in that joint's frame)`, the
/// names those of the model file's foot points (`heel`, `toe`, `toe_end`). `children` is
/// `bvh.skeleton.child_lists()`. Training tracks these points; tests measure the feet of
/// written clips on the same ones.
pub fn contact_points(
    bvh: &Bvh,
    children: &[Vec<usize>],
    ankle: usize,
) -> Vec<(&'static str, usize, nalgebra::Vector3<f64>)> {
    let joints = &bvh.skeleton.joints;
    let mut points = vec![("heel", ankle, nalgebra::Vector3::zeros())];
    let kids = &children[ankle];
    let toe = kids
        .iter()
        .copied()
        .find(|&c| joints[c].name.to_ascii_lowercase().contains("toe"))
        .or_else(|| (kids.len() == 1).then(|| kids[0]));
    if let Some(t) = toe {
        points.push(("toe", t, nalgebra::Vector3::zeros()));
    }
    let end_joint = toe.unwrap_or(ankle);
    // An End Site at the joint itself (some rigs have them) is no separate point.
    if let Some(e) = joints[end_joint].end_sites.first()
        && e.norm() > 1e-9
    {
        points.push(("toe_end", end_joint, *e));
    }
    points
}

/// Contact phases without flicker: gaps shorter than `gap` samples are filled, then contacts
/// shorter than `blip` samples are dropped (circularly). Short clips with noisy feet otherwise
/// show a foot leaving the ground for a sample or two mid-stance.
fn clean_contact(down: &mut [bool], gap: usize, blip: usize) {
    let n = down.len();
    if n == 0 || down.iter().all(|d| *d) || !down.iter().any(|d| *d) {
        return;
    }
    for (value, shortest) in [(false, gap), (true, blip)] {
        // Runs of `value`, starting after a run of the other value.
        let start = (0..n).find(|&i| down[i] != value && down[(i + 1) % n] == value);
        let Some(start) = start else { continue };
        let mut i = (start + 1) % n;
        let mut visited = 0;
        while visited < n {
            if down[i] == value {
                let mut len = 0;
                while len < n && down[(i + len) % n] == value {
                    len += 1;
                }
                if len < shortest {
                    for k in 0..len {
                        down[(i + k) % n] = !value;
                    }
                }
                visited += len;
                i = (i + len) % n;
            } else {
                visited += 1;
                i = (i + 1) % n;
            }
        }
    }
}

/// Runs of `true` in a circular sequence, as `[start, end]` phases.
pub fn intervals(down: &[bool]) -> Vec<[f64; 2]> {
    let n = down.len();
    if down.iter().all(|d| *d) {
        return vec![[0.0, 1.0]];
    }
    let Some(up) = down.iter().position(|d| !*d) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut s = 0;
    while s < n {
        let i = (up + s) % n;
        if down[i] {
            let start = i;
            let mut len = 0;
            while len < n && down[(start + len) % n] {
                len += 1;
            }
            out.push([start as f64 / n as f64, (start + len) as f64 / n as f64]);
            s += len;
        } else {
            s += 1;
        }
    }
    out.sort_by(|a, b| a[0].total_cmp(&b[0]));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contact_intervals_wrap_around_the_cycle() {
        let down = [true, true, false, false, false, true];
        assert_eq!(intervals(&down), vec![[5.0 / 6.0, 8.0 / 6.0]]);
        let down = [false, true, true, false, true, false];
        assert_eq!(
            intervals(&down),
            vec![[1.0 / 6.0, 3.0 / 6.0], [4.0 / 6.0, 5.0 / 6.0]]
        );
        assert_eq!(intervals(&[true; 4]), vec![[0.0, 1.0]]);
        assert!(intervals(&[false; 4]).is_empty());
    }

    #[test]
    fn contact_flicker_is_cleaned() {
        let mut d = vec![true; 64];
        for i in [
            10, 11, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59,
        ] {
            d[i] = false;
        }
        d[50] = true; // a one-sample blip in the swing
        clean_contact(&mut d, 3, 2);
        assert!(d[10] && d[11], "a two-sample gap in the stance is filled");
        assert!(!d[50], "a one-sample contact in the swing is dropped");
        assert!(!d[45] && d[39] && d[60]);
    }

    #[test]
    fn sides_are_read_from_common_naming_schemes() {
        for (name, side) in [
            ("LeftFoot", Some("left")),
            ("lFoot", Some("left")),
            ("Foot_L", Some("left")),
            ("r_ankle", Some("right")),
            ("RightToeBase", Some("right")),
            ("Hips", None),
        ] {
            assert_eq!(side_of(name), side, "{name}");
        }
    }
}
