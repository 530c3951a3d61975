//! Layering by body part: a gesture's arms over a gait's body ("wave while walking").
//!
//! The layer job takes two poses of one skeleton, a *base* (a gait) and an *over* (a
//! gesture or a move played once), a mask of the joints the over drives, and a weight
//! `w in [0, 1]`. Each masked joint's local rotation is the spherical interpolation
//! `q = slerp(q_base, q_over, w)` of the two poses' local rotations (quaternions, so the
//! joints' Euler orders may differ between the clips and no angle wraps); every other joint,
//! the root's translation and every position channel keep the base's values exactly. The
//! legs and pelvis of a layered walk are therefore the pure walk's, to the bit, and the root
//! moves as the walk's root moved.
//!
//! [`arm_joints`] is the usual mask, found from the hierarchy and its bone lengths rather than
//! from joint names or a rest pose (rigs such as the Bandai Namco one have no meaningful
//! rest pose: every bone runs along its local x axis): the head is the highest joint of the
//! clip's first frame; on the chain from the root to it, the first joint that branches is
//! the pelvis (the legs leave there); above it, every child of the chain that is not on it
//! starts a side branch, and the side branches longer than [`ARM_LENGTH_FRACTION`] of the
//! body (pelvis to head plus the longest leg) are the arms, from the clavicle or shoulder to
//! the fingers. An eye, a jaw or a prop bone is too short to count.
//!
//! [`layer_clips`] plays the layering over whole clips, in three parts as game engines
//! transition into a gesture: over `blend_secs` the arms turn from the gait's swing to the
//! over's first pose, held (weight rising 0 to 1 by a smoothstep, whose slope is zero at
//! both ends); then the over plays whole; then over `blend_secs` the arms turn from its last
//! pose, held, back to the gait's. The gesture's own motion (a wave's entry raises the arm
//! fast) never adds to a blend's, so no frame turns a joint faster than the gait or the
//! gesture alone does by more than the blend's own `1.5 |Δ| / blend_secs`.

use crate::error::{RuntimeError, param};
use nalgebra::UnitQuaternion;
use primo_bvh as kinematics;
use primo_bvh::{Bvh, Skeleton, UpAxis};

/// How long, as a fraction of the body's length (the chain from the pelvis to the head plus
/// the longest leg), a side branch of the head's chain must be to count as an arm (an arm
/// from the clavicle to the fingertips is about 0.4 of it; an eye or a jaw under 0.1).
pub const ARM_LENGTH_FRACTION: f64 = 0.2;

/// The joints of the arms of `bvh`'s skeleton (`true` per joint), found from its hierarchy
/// and bone lengths, with the head taken as the highest joint of the first frame (module
/// docs). Fails when the clip has no frame or the skeleton no arm.
pub fn arm_joints(bvh: &Bvh) -> Result<Vec<bool>, RuntimeError> {
    let skel = &bvh.skeleton;
    let n = skel.joints.len();
    if n == 0 || bvh.frames() == 0 {
        return Err(param("skeleton", "the clip has no joints or no frame"));
    }
    let up = match bvh.detect_up_axis() {
        UpAxis::Y => 1,
        UpAxis::Z => 2,
    };
    let world = bvh.world_from_joint(0)?;
    let head = (0..n)
        .max_by(|&a, &b| {
            world[a].translation.vector[up].total_cmp(&world[b].translation.vector[up])
        })
        .ok_or_else(|| param("skeleton", "it has no joints"))?;
    let children = skel.child_lists();
    // The longest chain of bone lengths below each joint (its End Sites included), from the
    // joint itself; joints come after their parents, so a reverse pass sees children first.
    let mut reach = vec![0.0f64; n];
    for i in (0..n).rev() {
        let ends = skel.joints[i].end_sites.iter().map(|e| e.norm());
        let kids = children[i]
            .iter()
            .map(|&c| skel.joints[c].offset.norm() + reach[c]);
        reach[i] = ends.chain(kids).fold(0.0, f64::max);
    }
    // The head's chain, root first.
    let mut path = Vec::new();
    let mut j = Some(head);
    while let Some(i) = j {
        path.push(i);
        j = skel.joints[i].parent;
    }
    path.reverse();
    let mut on_path = vec![false; n];
    for &i in &path {
        on_path[i] = true;
    }
    // The pelvis: the first joint of the chain that branches (the legs leave there).
    let Some(pelvis_at) = path.iter().position(|&i| children[i].len() >= 2) else {
        return Err(param(
            "skeleton",
            "no arm found: the head's chain never branches",
        ));
    };
    let pelvis = path[pelvis_at];
    let legs = children[pelvis]
        .iter()
        .filter(|c| !on_path[**c])
        .map(|&c| skel.joints[c].offset.norm() + reach[c])
        .fold(0.0, f64::max);
    let spine: f64 = path[pelvis_at + 1..]
        .iter()
        .map(|&i| skel.joints[i].offset.norm())
        .sum::<f64>()
        + reach[head];
    let body = legs + spine;
    if !(body.is_finite() && body > 0.0) {
        return Err(param("skeleton", "its bones have no length"));
    }
    let mut mask = vec![false; n];
    for &a in &path[pelvis_at + 1..] {
        for &c in children[a].iter().filter(|c| !on_path[**c]) {
            if skel.joints[c].offset.norm() + reach[c] > ARM_LENGTH_FRACTION * body {
                mark_below(c, &children, &mut mask);
            }
        }
    }
    if !mask.iter().any(|m| *m) {
        return Err(param(
            "skeleton",
            "no arm found: no side branch of the head's chain above the pelvis is long enough",
        ));
    }
    Ok(mask)
}

/// Mark `j` and every joint below it.
fn mark_below(j: usize, children: &[Vec<usize>], mask: &mut [bool]) {
    mask[j] = true;
    for &c in &children[j] {
        mark_below(c, children, mask);
    }
}

/// The names of the joints of `mask`.
pub fn joint_names<'a>(skeleton: &'a Skeleton, mask: &[bool]) -> Vec<&'a str> {
    skeleton
        .joints
        .iter()
        .zip(mask)
        .filter(|(_, m)| **m)
        .map(|(j, _)| j.name.as_str())
        .collect()
}

/// Check that `over` has `base`'s joints (names and parents, in order) and `mask` one entry
/// per joint.
fn check_same_joints(base: &Skeleton, over: &Skeleton, mask: &[bool]) -> Result<(), RuntimeError> {
    if mask.len() != base.joints.len() {
        return Err(param(
            "mask",
            format!(
                "it has {} entries for {} joints",
                mask.len(),
                base.joints.len()
            ),
        ));
    }
    if base.joints.len() != over.joints.len()
        || base
            .joints
            .iter()
            .zip(&over.joints)
            .any(|(a, b)| a.name != b.name || a.parent != b.parent)
    {
        return Err(param(
            "over",
            "its skeleton is not the base's (joint names and parents differ)",
        ));
    }
    Ok(())
}

/// One frame of the layer job (module docs): `out` starts as `base_row` and each masked
/// joint's rotation becomes `slerp(base, over, weight)` (at weight 0, `out` is `base_row`). `base_row` and `out` have
/// `base`'s channel count, `over_row` `over`'s. Allocation-free.
pub fn layer_row(
    base: &Skeleton,
    base_row: &[f64],
    over: &Skeleton,
    over_row: &[f64],
    mask: &[bool],
    weight: f64,
    out: &mut [f64],
) -> Result<(), RuntimeError> {
    check_same_joints(base, over, mask)?;
    if !(weight.is_finite() && (0.0..=1.0).contains(&weight)) {
        return Err(param(
            "weight",
            format!("must be between 0 and 1, got {weight}"),
        ));
    }
    let nb = base.channel_count();
    let no = over.channel_count();
    for (name, len, want) in [
        ("base_row", base_row.len(), nb),
        ("over_row", over_row.len(), no),
        ("out", out.len(), nb),
    ] {
        if len != want {
            return Err(param(
                name,
                format!("it has {len} values for {want} channels"),
            ));
        }
    }
    if let Some(i) = base_row.iter().chain(over_row).position(|v| !v.is_finite()) {
        let (row, c) = if i < nb {
            ("base_row", i)
        } else {
            ("over_row", i - nb)
        };
        return Err(param(row, format!("channel {c} is not finite")));
    }
    blend_row(base, base_row, over, over_row, mask, weight, out);
    Ok(())
}

/// [`layer_row`] once its inputs are checked.
fn blend_row(
    base: &Skeleton,
    base_row: &[f64],
    over: &Skeleton,
    over_row: &[f64],
    mask: &[bool],
    weight: f64,
    out: &mut [f64],
) {
    out.copy_from_slice(base_row);
    if weight == 0.0 {
        // The base exactly (no round trip through the rotations).
        return;
    }
    for ((jb, jo), _) in base
        .joints
        .iter()
        .zip(&over.joints)
        .zip(mask)
        .filter(|(_, m)| **m)
    {
        let b = kinematics::parent_from_joint(jb, base_row);
        let o = kinematics::parent_from_joint(jo, over_row);
        let q = slerp(&b.rotation, &o.rotation, weight);
        kinematics::write_joint_channels(jb, out, &q, &b.translation.vector);
    }
}

/// Spherical interpolation by the shorter arc; at exactly opposite rotations (no unique arc)
/// the normalised linear interpolation of the aligned quaternions.
pub(crate) fn slerp(
    a: &UnitQuaternion<f64>,
    b: &UnitQuaternion<f64>,
    t: f64,
) -> UnitQuaternion<f64> {
    if t <= 0.0 {
        return *a;
    }
    if t >= 1.0 {
        return *b;
    }
    a.try_slerp(b, t, 1e-9).unwrap_or_else(|| {
        let qa = a.into_inner();
        let mut qb = b.into_inner();
        if qa.dot(&qb) < 0.0 {
            qb = -qb;
        }
        let q = qa * (1.0 - t) + qb * t;
        if q.norm() > 1e-12 {
            UnitQuaternion::from_quaternion(q)
        } else {
            *a
        }
    })
}

/// Smoothstep of `x` clamped to [0, 1]: 0 and 1 with zero slope at both ends.
fn smoothstep(x: f64) -> f64 {
    let s = x.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// Most seconds [`layer_clips`] blends in or out over.
pub const MAX_BLEND_SECS: f64 = 10.0;

/// The frames a layering of `over_frames` frames blended over `blend_secs` at
/// `frame_time_secs` takes: the over's frames and `blend_frames` before and after it.
pub fn layered_frames(over_frames: usize, blend_secs: f64, frame_time_secs: f64) -> usize {
    over_frames + 2 * blend_frames(blend_secs, frame_time_secs)
}

/// Whole frames of a blend of `blend_secs`.
fn blend_frames(blend_secs: f64, frame_time_secs: f64) -> usize {
    (blend_secs / frame_time_secs).round().max(0.0) as usize
}

/// `over`'s joints of `mask` layered over `base` frame by frame (module docs), as a clip of
/// `base`'s skeleton. The timeline has three parts, so the over's own motion never adds to
/// a blend's: over the first `blend_secs` the arms turn from the base's pose to the over's
/// first pose (held), then the over plays whole with weight 1, then over the last
/// `blend_secs` the arms turn from its last pose (held) back to the base's. The clip has
/// [`layered_frames`] frames; both clips have one frame time, and `base` has at least as many
/// frames.
pub fn layer_clips(
    base: &Bvh,
    over: &Bvh,
    mask: &[bool],
    blend_secs: f64,
) -> Result<Bvh, RuntimeError> {
    check_same_joints(&base.skeleton, &over.skeleton, mask)?;
    if !(blend_secs.is_finite() && (0.0..=MAX_BLEND_SECS).contains(&blend_secs)) {
        return Err(param(
            "blend_secs",
            format!("must be between 0 and {MAX_BLEND_SECS} seconds, got {blend_secs}"),
        ));
    }
    let ft = base.frame_time_secs();
    if !(ft.is_finite() && ft > 0.0) || (over.frame_time_secs() - ft).abs() > 1e-9 * ft {
        return Err(param(
            "over",
            format!(
                "its frame time {} s is not the base's {} s",
                over.frame_time_secs(),
                ft
            ),
        ));
    }
    for (name, clip) in [("base", base), ("over", over)] {
        let n = clip.skeleton.channel_count();
        if clip.motion.channels != n {
            return Err(param(
                name,
                format!(
                    "its rows have {} values for {n} channels",
                    clip.motion.channels
                ),
            ));
        }
        if let Some(i) = clip.motion.values.iter().position(|v| !v.is_finite()) {
            return Err(param(
                name,
                format!(
                    "frame {} channel {} is not finite",
                    i / n.max(1),
                    i % n.max(1)
                ),
            ));
        }
    }
    let over_frames = over.frames();
    let blend = blend_frames(blend_secs, ft);
    let frames = layered_frames(over_frames, blend_secs, ft);
    if over_frames == 0 || base.frames() < frames {
        return Err(param(
            "base",
            format!(
                "it has {} frames; the over and its blends need {frames} (and the over at least one)",
                base.frames()
            ),
        ));
    }
    let nb = base.skeleton.channel_count();
    let mut out = base.clone();
    out.motion.values.truncate(frames * nb);
    out.warnings.clear();
    for f in 0..frames {
        let (over_frame, w) = if f < blend {
            (0, smoothstep(f as f64 / blend as f64))
        } else if f < blend + over_frames {
            (f - blend, 1.0)
        } else {
            let left = frames - 1 - f;
            (over_frames - 1, smoothstep(left as f64 / blend as f64))
        };
        let row = &mut out.motion.values[f * nb..(f + 1) * nb];
        // Skeletons, mask, row lengths and values are checked above, once; the weights lie
        // in [0, 1] by construction.
        blend_row(
            &base.skeleton,
            base.motion.row(f),
            &over.skeleton,
            over.motion.row(over_frame),
            mask,
            w,
            row,
        );
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A joint of [`body`]: name, parent, offset, End Site.
    type TestJoint = (String, Option<usize>, [i32; 3], Option<[i32; 3]>);

    /// A small T-pose: hips with two legs, a spine, a chest with a neck and head (with an
    /// eye), and two arms; every joint rotates in `order` (for example `"ZXY"`).
    fn body(order: &str) -> Bvh {
        // (name, parent, offset, end site)
        let mut joints: Vec<TestJoint> = vec![
            ("Hips".into(), None, [0, 100, 0], None),
            ("Spine".into(), Some(0), [0, 20, 0], None),
            ("Chest".into(), Some(1), [0, 25, 0], None),
            ("Neck".into(), Some(2), [0, 25, 0], None),
            ("Head".into(), Some(3), [0, 20, 0], Some([0, 20, 0])),
            ("Eye".into(), Some(4), [3, 5, 8], Some([0, 0, 1])),
        ];
        for (side, x) in [("L", 1), ("R", -1)] {
            let up = joints.len();
            joints.push((format!("{side}UpLeg"), Some(0), [10 * x, -5, 0], None));
            joints.push((format!("{side}Leg"), Some(up), [0, -45, 0], None));
            joints.push((
                format!("{side}Foot"),
                Some(up + 1),
                [0, -45, 0],
                Some([0, -5, 10]),
            ));
            let sh = joints.len();
            joints.push((format!("{side}Shoulder"), Some(2), [5 * x, 10, 0], None));
            joints.push((format!("{side}Arm"), Some(sh), [20 * x, 0, 0], None));
            joints.push((format!("{side}ForeArm"), Some(sh + 1), [20 * x, 0, 0], None));
            joints.push((
                format!("{side}Hand"),
                Some(sh + 2),
                [20 * x, 0, 0],
                Some([7 * x, 0, 0]),
            ));
        }
        let rot: String = order.chars().map(|c| format!(" {c}rotation")).collect();
        fn write(i: usize, joints: &[TestJoint], rot: &str, out: &mut String) {
            let (name, parent, o, end) = &joints[i];
            let channels = if parent.is_none() {
                format!("6 Xposition Yposition Zposition{rot}")
            } else {
                format!("3{rot}")
            };
            let kind = if parent.is_none() { "ROOT" } else { "JOINT" };
            out.push_str(&format!(
                "{kind} {name}\n{{\nOFFSET {} {} {}\nCHANNELS {channels}\n",
                o[0], o[1], o[2]
            ));
            for (c, j) in joints.iter().enumerate() {
                if j.1 == Some(i) {
                    write(c, joints, rot, out);
                }
            }
            if let Some(e) = end {
                out.push_str(&format!(
                    "End Site\n{{\nOFFSET {} {} {}\n}}\n",
                    e[0], e[1], e[2]
                ));
            }
            out.push_str("}\n");
        }
        let mut text = String::from("HIERARCHY\n");
        write(0, &joints, &rot, &mut text);
        let channels = 3 * joints.len() + 3;
        text.push_str("MOTION\nFrames: 1\nFrame Time: 0.1\n");
        text.push_str(&vec!["0"; channels].join(" "));
        text.push('\n');
        primo_bvh::parse(text.as_bytes()).unwrap()
    }

    fn with_frames(mut bvh: Bvh, frames: usize, value: impl Fn(usize, usize) -> f64) -> Bvh {
        let n = bvh.skeleton.channel_count();
        bvh.motion.channels = n;
        bvh.motion.values = (0..frames * n).map(|i| value(i / n, i % n)).collect();
        bvh
    }

    #[test]
    fn the_arms_are_found_from_the_rest_pose_not_from_names() {
        let bvh = with_frames(body("ZXY"), 2, |f, _| f as f64);
        let mask = arm_joints(&bvh).unwrap();
        let names = joint_names(&bvh.skeleton, &mask);
        assert_eq!(
            names,
            [
                "LShoulder",
                "LArm",
                "LForeArm",
                "LHand",
                "RShoulder",
                "RArm",
                "RForeArm",
                "RHand"
            ]
        );
    }

    #[test]
    fn a_skeleton_without_arms_is_refused() {
        let mut bvh = with_frames(body("ZXY"), 2, |f, _| f as f64);
        // Fold every arm joint's offset onto the spine: no branch reaches sideways.
        for j in bvh.skeleton.joints.iter_mut() {
            if j.name.contains("Shoulder") || j.name.contains("Arm") || j.name.contains("Hand") {
                j.offset = nalgebra::Vector3::new(0.0, 1.0, 0.0);
                for e in j.end_sites.iter_mut() {
                    *e = nalgebra::Vector3::new(0.0, 1.0, 0.0);
                }
            }
        }
        let e = arm_joints(&bvh).unwrap_err().to_string();
        assert!(e.contains("no arm found"), "{e}");
    }

    #[test]
    fn unmasked_joints_and_the_root_keep_the_base_exactly_and_masked_ones_take_the_over() {
        let base = with_frames(body("ZXY"), 1, |_, c| (c as f64 * 1.3).sin() * 8.0);
        // The over in another Euler order, so channels cannot be copied across.
        let over = with_frames(body("YXZ"), 1, |_, c| -20.0 + c as f64 * 0.7);
        let mask = arm_joints(&base).unwrap();
        let mut out = vec![0.0; base.skeleton.channel_count()];
        for w in [0.0, 0.3, 1.0] {
            layer_row(
                &base.skeleton,
                base.motion.row(0),
                &over.skeleton,
                over.motion.row(0),
                &mask,
                w,
                &mut out,
            )
            .unwrap();
            for (j, (jb, jo)) in base
                .skeleton
                .joints
                .iter()
                .zip(&over.skeleton.joints)
                .enumerate()
            {
                let range = jb.first_channel..jb.first_channel + jb.channels.len();
                if !mask[j] {
                    assert_eq!(&out[range.clone()], &base.motion.row(0)[range]);
                    continue;
                }
                let got = kinematics::parent_from_joint(jb, &out).rotation;
                let b = kinematics::parent_from_joint(jb, base.motion.row(0)).rotation;
                let o = kinematics::parent_from_joint(jo, over.motion.row(0)).rotation;
                let want = b.slerp(&o, w);
                assert!(got.angle_to(&want) < 1e-9, "{} at {w}", jb.name);
            }
        }
    }

    #[test]
    fn every_invalid_input_is_refused() {
        let base = with_frames(body("ZXY"), 3, |_, c| c as f64 * 0.1);
        let over = with_frames(body("ZXY"), 3, |_, c| -(c as f64));
        let mask = arm_joints(&base).unwrap();
        let n = base.skeleton.channel_count();
        let mut out = vec![0.0; n];
        let row = |w: f64, b: &[f64], o: &[f64], m: &[bool], out: &mut [f64]| {
            layer_row(&base.skeleton, b, &over.skeleton, o, m, w, out)
                .unwrap_err()
                .to_string()
        };
        let (b, o) = (base.motion.row(0), over.motion.row(0));
        for w in [f64::NAN, -0.1, 1.5] {
            assert!(row(w, b, o, &mask, &mut out).contains("weight"));
        }
        assert!(row(0.5, &b[1..], o, &mask, &mut out).contains("base_row"));
        assert!(row(0.5, b, &o[1..], &mask, &mut out).contains("over_row"));
        assert!(row(0.5, b, o, &mask, &mut out[1..]).contains("out"));
        assert!(row(0.5, b, o, &mask[1..], &mut out).contains("mask"));
        let mut bad = b.to_vec();
        bad[9] = f64::NAN;
        assert!(row(0.5, &bad, o, &mask, &mut out).contains("base_row: channel 9"));
        let mut renamed = over.clone();
        renamed.skeleton.joints[3].name = "Other".into();
        let e = layer_row(
            &base.skeleton,
            b,
            &renamed.skeleton,
            o,
            &mask,
            0.5,
            &mut out,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("not the base's"), "{e}");

        let clips = |base: &Bvh, over: &Bvh, blend: f64| {
            layer_clips(base, over, &mask, blend)
                .unwrap_err()
                .to_string()
        };
        for blend in [f64::NAN, -1.0, 11.0, f64::INFINITY] {
            assert!(clips(&base, &over, blend).contains("blend_secs"));
        }
        let mut slow = over.clone();
        slow.motion.frame_time_secs = 0.2;
        assert!(clips(&base, &slow, 0.1).contains("frame time"));
        let mut nan = over.clone();
        nan.motion.values[n + 4] = f64::NAN;
        assert!(clips(&base, &nan, 0.1).contains("over: frame 1 channel 4 is not finite"));
        let mut short = base.clone();
        short.motion.channels -= 1;
        assert!(clips(&short, &over, 0.1).contains("base: its rows have"));
        // The base must hold the over and both blends.
        assert!(clips(&base, &over, 0.1).contains("frames"));
    }

    #[test]
    fn a_layered_clip_starts_and_ends_on_the_base_and_holds_the_over_between() {
        let base = with_frames(body("ZXY"), 60, |f, c| {
            (f as f64 * 0.1 + c as f64).sin() * 8.0
        });
        let over = with_frames(body("ZXY"), 21, |f, c| {
            (f as f64 * 0.2 - c as f64).cos() * 40.0
        });
        let mask = arm_joints(&base).unwrap();
        // 0.5 s at 0.1 s per frame: 5 frames of blend before and after the over's 21.
        let out = layer_clips(&base, &over, &mask, 0.5).unwrap();
        assert_eq!(out.frames(), 31);
        assert_eq!(layered_frames(21, 0.5, 0.1), 31);
        let n = base.skeleton.channel_count();
        assert_eq!(out.motion.row(0), base.motion.row(0));
        assert_eq!(out.motion.row(30), base.motion.row(30));
        let arm = base.skeleton.find("LForeArm").unwrap();
        let j = &base.skeleton.joints[arm];
        let turn =
            |clip: &Bvh, f: usize| kinematics::parent_from_joint(j, clip.motion.row(f)).rotation;
        // The over plays whole between the blends, from its first frame to its last.
        for (got, want) in [(5, 0), (15, 10), (25, 20)] {
            assert!(
                turn(&out, got).angle_to(&turn(&over, want)) < 1e-9,
                "frame {got}"
            );
        }
        // Halfway through the blend in: halfway from the base to the over's first pose.
        let half = turn(&base, 2).slerp(&turn(&over, 0), smoothstep(0.4));
        assert!(turn(&out, 2).angle_to(&half) < 1e-9);
        let leg = base.skeleton.find("LLeg").unwrap();
        let c = base.skeleton.joints[leg].first_channel;
        for f in 0..31 {
            assert_eq!(out.motion.values[f * n + c], base.motion.row(f)[c]);
            assert_eq!(&out.motion.row(f)[..6], &base.motion.row(f)[..6]);
        }
        // Without a blend the over's first and last frames are the clip's.
        let cut = layer_clips(&base, &over, &mask, 0.0).unwrap();
        assert_eq!(cut.frames(), 21);
        assert!(turn(&cut, 0).angle_to(&turn(&over, 0)) < 1e-9);
        assert_eq!(smoothstep(-1.0), 0.0);
        assert_eq!(smoothstep(2.0), 1.0);
    }
}
