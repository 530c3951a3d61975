//! The body drawn around a skeleton: one capsule per bone, so that any viewer shows a person
//! and not a stick figure. The viewer of `primo demo` draws these capsules, and
//! [`crate::build`] writes them as a skinned mesh, each capsule bound rigidly to one joint.
//!
//! Points are numbered as the viewer numbers them: every joint (hierarchy order), then every
//! End Site (joints in order, each joint's End Sites in order). A capsule is the set of points
//! within `radius_m` of the segment from `a + t[0] (b - a)` to `a + t[1] (b - a)`, where `a`
//! and `b` are points and `b` is a child of `a` (`t = [0, 1]` for a bone; a head whose bone
//! is too short to see is continued past its joint, `t[1] > 1`). The capsule moves with point
//! `a`'s joint.
//!
//! Radii come from the joints' names (the conventions of CMU, Daz, Character Studio,
//! Biovision, Meta FAIR, Bandai Namco and primo's own sample: `LeftUpLeg`, `rThigh`,
//! `UpperLeg_L`, `LeftHip` below a root are thighs, and so on), falling back to 15 % of the
//! bone's length; fingers and eyes get no capsule (the hand's covers them), nor does a
//! placement root that only carries the pelvis (a root with one child more than 30 cm away,
//! as in the Bandai rigs).

use nalgebra::{Isometry3, Point3, Vector3};
use primo_bvh::{Bvh, Skeleton};

/// One capsule of a body (see the module docs for the point numbering).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// The point the segment is measured from (a joint).
    pub a: usize,
    /// The point towards which it runs (a child joint or an End Site of `a`).
    pub b: usize,
    /// The segment: from `a + t[0] (b - a)` to `a + t[1] (b - a)`.
    pub t: [f64; 2],
    /// Radius, metres.
    pub radius_m: f64,
    /// The joint the capsule moves with (`a`).
    pub joint: usize,
}

/// Bones shorter than this carry no capsule of their own (metres).
const MIN_BONE_M: f64 = 0.01;
/// A head whose bone to its End Site is shorter than this is continued past its joint.
const MIN_HEAD_M: f64 = 0.05;
/// How far a head is continued past its joint, metres.
const HEAD_LENGTH_M: f64 = 0.12;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Part {
    Eye,
    Finger,
    Toe,
    Foot,
    Hand,
    Forearm,
    Shin,
    Thigh,
    PelvisSide,
    Clavicle,
    Shoulder,
    UpperArm,
    Neck,
    Head,
    Hips,
    Torso,
    Unknown,
}

fn part(name: &str, is_root: bool) -> Part {
    let n = name.to_ascii_lowercase();
    let has = |words: &[&str]| words.iter().any(|w| n.contains(w));
    if has(&["eye"]) {
        Part::Eye
    } else if has(&[
        "finger", "thumb", "index", "middle", "mid", "ring", "pinky", "little",
    ]) {
        Part::Finger
    } else if has(&["toe"]) {
        Part::Toe
    } else if has(&["foot", "ankle"]) {
        Part::Foot
    } else if has(&["hand", "wrist"]) {
        Part::Hand
    } else if has(&["forearm", "lowerarm", "elbow"]) {
        Part::Forearm
    } else if has(&["shin", "knee", "lowerleg", "calf"]) {
        Part::Shin
    } else if has(&["upleg", "upperleg", "thigh"]) {
        Part::Thigh
    } else if has(&["hipjoint", "buttock"]) {
        Part::PelvisSide
    } else if has(&["collar", "clavicle"]) {
        Part::Clavicle
    } else if has(&["shoulder"]) {
        Part::Shoulder
    } else if has(&["upperarm", "shldr", "arm"]) {
        Part::UpperArm
    } else if has(&["leg"]) {
        Part::Shin
    } else if has(&["neck"]) {
        Part::Neck
    } else if has(&["head"]) {
        Part::Head
    } else if n == "hip" || has(&["hips", "pelvis"]) {
        Part::Hips
    } else if has(&["hip"]) {
        if is_root { Part::Hips } else { Part::Thigh }
    } else if n == "ab"
        || has(&[
            "spine", "chest", "abdomen", "back", "torso", "waist", "cs_bvh",
        ])
    {
        Part::Torso
    } else if is_root {
        Part::Hips
    } else {
        Part::Unknown
    }
}

fn is_leg(p: Part) -> bool {
    matches!(
        p,
        Part::Thigh | Part::PelvisSide | Part::Shin | Part::Foot | Part::Toe
    )
}

fn is_arm(p: Part) -> bool {
    matches!(p, Part::Clavicle | Part::Shoulder | Part::UpperArm)
}

/// Radius of the bone from a joint of part `from` to a point of part `to` (`None`: no
/// capsule); `length_m` for the fallback.
fn radius(from: Part, to: Option<Part>, length_m: f64) -> Option<f64> {
    Some(match from {
        Part::Eye | Part::Finger => return None,
        Part::Toe => 0.028,
        Part::Foot => 0.04,
        Part::Hand => 0.035,
        Part::Forearm => 0.038,
        Part::Shin => 0.055,
        Part::Thigh => 0.075,
        Part::PelvisSide => 0.085,
        Part::Clavicle => 0.05,
        Part::Shoulder => {
            if to == Some(Part::Forearm) {
                0.048
            } else {
                0.05
            }
        }
        Part::UpperArm => 0.048,
        Part::Neck => 0.05,
        Part::Head => 0.095,
        Part::Hips | Part::Torso => match to {
            Some(p) if is_leg(p) => 0.085,
            Some(p) if is_arm(p) => 0.06,
            Some(Part::Neck) | Some(Part::Head) => 0.09,
            _ => 0.11,
        },
        Part::Unknown => (0.15 * length_m).clamp(0.02, 0.06),
    })
}

/// Rest positions of every point (joints, then End Sites) in the skeleton's length unit:
/// offsets added up with every rotation zero (the bind pose of [`crate::build`]'s skins).
pub fn rest_points(skeleton: &Skeleton) -> Vec<Vector3<f64>> {
    let mut out: Vec<Vector3<f64>> = Vec::with_capacity(point_count(skeleton));
    for j in &skeleton.joints {
        let p = match j.parent.and_then(|p| out.get(p)) {
            Some(parent) => parent + j.offset,
            None => j.offset,
        };
        out.push(p);
    }
    for (i, j) in skeleton.joints.iter().enumerate() {
        for e in &j.end_sites {
            out.push(out[i] + e);
        }
    }
    out
}

/// Whether `c` is a capsule of a foot or its toes (the capsules that stand on the floor).
pub fn is_sole(skeleton: &Skeleton, c: &Capsule) -> bool {
    skeleton
        .joints
        .get(c.joint)
        .is_some_and(|j| matches!(part(&j.name, j.parent.is_none()), Part::Foot | Part::Toe))
}

/// The viewer's description of `skeleton`'s capsules (the same ones the glTF skins): per
/// capsule `[a, b, t0, t1, radius_m, sole]`, `sole` 1 for a foot or toe capsule
/// ([`is_sole`]; the viewer lifts those off the floor, as [`sole_lifts`] does for the glTF)
/// and 0 for the rest.
pub fn viewer_capsules(skeleton: &Skeleton, metres_per_unit: f64) -> Vec<serde_json::Value> {
    capsules(skeleton, metres_per_unit)
        .iter()
        .map(|c| {
            let sole = u8::from(is_sole(skeleton, c));
            serde_json::json!([c.a, c.b, c.t[0], c.t[1], c.radius_m, sole])
        })
        .collect()
}

/// How far each capsule is moved, in its joint's frame (metres; zero for all but the feet),
/// so that the feet stand on the floor (`y = 0`) instead of sinking into it: a foot's joints
/// (ankle, toe, toe tip) are inside the foot, so a capsule around them reaches a radius
/// below them. For each foot and toe capsule, the frame of `bvh` (Y-up) where the lower end
/// of its segment is lowest is found (the foot planted), and the capsule is lifted there by
/// what its bottom lies below the floor, at most its radius (a joint below the floor is the
/// clip's own floor, not the body's), as a vector in its joint's frame: it moves with the
/// joint, so at every planted frame the sole rests on the floor.
pub fn sole_lifts(bvh: &Bvh, capsules: &[Capsule], metres_per_unit: f64) -> Vec<Vector3<f64>> {
    let sk = &bvh.skeleton;
    let mut lifts = vec![Vector3::zeros(); capsules.len()];
    let soles: Vec<usize> = (0..capsules.len())
        .filter(|&k| is_sole(sk, &capsules[k]))
        .collect();
    if soles.is_empty() {
        return lifts;
    }
    let parents = point_parents(sk);
    let ends: Vec<Vector3<f64>> = sk
        .joints
        .iter()
        .flat_map(|j| j.end_sites.iter().copied())
        .collect();
    // Per sole capsule: its lowest end's lowest height (metres) and the joint's rotation there.
    let mut lowest: Vec<Option<(f64, nalgebra::UnitQuaternion<f64>)>> = vec![None; capsules.len()];
    let mut world: Vec<Isometry3<f64>> = Vec::new();
    let joints = sk.joints.len();
    let point = |world: &[Isometry3<f64>], i: usize| -> Option<Vector3<f64>> {
        if i < joints {
            Some(world[i].translation.vector)
        } else {
            let owner = parents.get(i).copied().flatten()?;
            Some((world[owner] * Point3::from(*ends.get(i - joints)?)).coords)
        }
    };
    for f in 0..bvh.frames() {
        if bvh.world_from_joint_into(f, &mut world).is_err() {
            break;
        }
        for &k in &soles {
            let c = &capsules[k];
            let (Some(a), Some(b)) = (point(&world, c.a), point(&world, c.b)) else {
                continue;
            };
            let d = b - a;
            let y = (a + d * c.t[0]).y.min((a + d * c.t[1]).y) * metres_per_unit;
            if y.is_finite() && lowest[k].is_none_or(|(low, _)| y < low) {
                lowest[k] = Some((y, world[c.joint].rotation));
            }
        }
    }
    for &k in &soles {
        if let Some((y, rotation)) = lowest[k] {
            let lift = (capsules[k].radius_m - y.max(0.0)).clamp(0.0, capsules[k].radius_m);
            lifts[k] = rotation.inverse() * Vector3::new(0.0, lift, 0.0);
        }
    }
    lifts
}

/// Joints plus End Sites.
pub fn point_count(skeleton: &Skeleton) -> usize {
    skeleton.joints.len() + skeleton.end_site_count()
}

/// The joint each point hangs from: a joint's parent (`None` for roots), an End Site's joint.
pub fn point_parents(skeleton: &Skeleton) -> Vec<Option<usize>> {
    let mut out: Vec<Option<usize>> = skeleton.joints.iter().map(|j| j.parent).collect();
    for (i, j) in skeleton.joints.iter().enumerate() {
        out.extend(j.end_sites.iter().map(|_| Some(i)));
    }
    out
}

/// The capsules of a body for `skeleton`, whose lengths are `metres_per_unit` metres each.
pub fn capsules(skeleton: &Skeleton, metres_per_unit: f64) -> Vec<Capsule> {
    let rest = rest_points(skeleton);
    let parents = point_parents(skeleton);
    let joints = skeleton.joints.len();
    let parts: Vec<Part> = skeleton
        .joints
        .iter()
        .map(|j| part(&j.name, j.parent.is_none()))
        .collect();
    let children = skeleton.child_lists();
    let length = |a: usize, b: usize| (rest[b] - rest[a]).norm() * metres_per_unit;
    let mut out = Vec::new();
    for (b, parent) in parents.iter().enumerate() {
        let Some(a) = *parent else { continue };
        let len = length(a, b);
        // A placement root carrying only the pelvis is not a body part.
        if skeleton.joints[a].parent.is_none() && children[a].len() == 1 && len > 0.3 {
            continue;
        }
        let to = (b < joints).then(|| parts[b]);
        let Some(r) = radius(parts[a], to, len) else {
            continue;
        };
        if parts[a] == Part::Head && b >= joints && len < MIN_HEAD_M {
            continue; // the head's own rule below
        }
        if len < MIN_BONE_M {
            continue;
        }
        out.push(Capsule {
            a,
            b,
            t: [0.0, 1.0],
            radius_m: r,
            joint: a,
        });
    }
    // A head with no visible bone of its own: continue its neck past it.
    for (h, p) in parts.iter().enumerate() {
        if *p != Part::Head || out.iter().any(|c| c.a == h) {
            continue;
        }
        let Some(neck) = skeleton.joints[h].parent else {
            continue;
        };
        let len = length(neck, h);
        if len < MIN_BONE_M {
            continue;
        }
        out.push(Capsule {
            a: neck,
            b: h,
            t: [1.0, 1.0 + HEAD_LENGTH_M / len],
            radius_m: 0.095,
            joint: neck,
        });
    }
    out
}

/// A capsule tessellated once, to be placed along any segment: per vertex a unit direction in
/// the capsule's frame (`y` along the segment, `x` and `z` across) and which end's hemisphere
/// it belongs to (0: `t[0]`, 1: `t[1]`); triangles wind counter-clockwise seen from outside.
/// A vertex sits at `end_point + radius * (x e1 + y u + z e2)` with `u` the unit axis and
/// `(e1, u, e2)` a right-handed frame ([`frame`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CapsuleTemplate {
    /// Unit directions.
    pub directions: Vec<[f64; 3]>,
    /// The end each vertex belongs to.
    pub ends: Vec<u8>,
    /// Vertex indices, three per triangle.
    pub triangles: Vec<[u32; 3]>,
}

/// A capsule with `segments` vertices around (at least 3) and `rings` latitude steps per
/// hemisphere (at least 1): one pole vertex per end, the equator ring twice (once per end,
/// joined by the cylinder).
pub fn capsule_template(segments: usize, rings: usize) -> CapsuleTemplate {
    let (segments, rings) = (segments.max(3), rings.max(1));
    let mut directions = vec![[0.0, -1.0, 0.0]];
    let mut ends = vec![0u8];
    // Latitude rings from the bottom pole up: end 0 from -pi/2 (exclusive) to 0, end 1 from 0
    // to pi/2 (exclusive).
    let mut lat = Vec::new();
    for k in 1..=rings {
        lat.push((k as f64 / rings as f64 - 1.0) * std::f64::consts::FRAC_PI_2);
    }
    for k in 0..rings {
        lat.push(k as f64 / rings as f64 * std::f64::consts::FRAC_PI_2);
    }
    for (i, theta) in lat.iter().enumerate() {
        for j in 0..segments {
            let phi = std::f64::consts::TAU * j as f64 / segments as f64;
            directions.push([
                theta.cos() * phi.cos(),
                theta.sin(),
                theta.cos() * phi.sin(),
            ]);
            ends.push(u8::from(i >= rings));
        }
    }
    directions.push([0.0, 1.0, 0.0]);
    ends.push(1);
    let ring = |i: usize, j: usize| (1 + i * segments + j % segments) as u32;
    let top = (directions.len() - 1) as u32;
    let mut triangles = Vec::new();
    for j in 0..segments {
        triangles.push([0, ring(0, j), ring(0, j + 1)]);
    }
    for i in 0..lat.len() - 1 {
        for j in 0..segments {
            triangles.push([ring(i, j), ring(i + 1, j), ring(i, j + 1)]);
            triangles.push([ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)]);
        }
    }
    let last = lat.len() - 1;
    for j in 0..segments {
        triangles.push([top, ring(last, j + 1), ring(last, j)]);
    }
    CapsuleTemplate {
        directions,
        ends,
        triangles,
    }
}

/// The segment of capsule `c` for points `p` (any unit): its two end points, and a
/// right-handed frame `(e1, u, e2)` with `u` along the segment (`+Y` for a segment of length
/// 0).
pub fn frame(c: &Capsule, p: &[Vector3<f64>]) -> ([Vector3<f64>; 2], [Vector3<f64>; 3]) {
    let d = p[c.b] - p[c.a];
    let ends = [p[c.a] + d * c.t[0], p[c.a] + d * c.t[1]];
    let u = (ends[1] - ends[0])
        .try_normalize(1e-12)
        .unwrap_or_else(Vector3::y);
    let helper = if u.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::z()
    };
    let e2 = helper.cross(&u).normalize();
    let e1 = u.cross(&e2);
    (ends, [e1, u, e2])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn skeleton(text: &str) -> Skeleton {
        primo_bvh::parse(text.as_bytes()).unwrap().skeleton
    }

    const SAMPLE: &str = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Spine\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  JOINT Head\n  {\n   OFFSET 0 50 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n   End Site\n   {\n    OFFSET 0 20 0\n   }\n  }\n }\n JOINT LeftHip\n {\n  OFFSET 10 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  JOINT LeftKnee\n  {\n   OFFSET 0 -45 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n   JOINT LeftIndex1\n   {\n    OFFSET 0 -5 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    End Site\n    {\n     OFFSET 0 -1 0\n    }\n   }\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n";

    #[test]
    fn bones_get_radii_by_name_and_fingers_none() {
        let sk = skeleton(SAMPLE);
        let c = capsules(&sk, 0.01);
        let find = |a: usize, b: usize| c.iter().find(|c| c.a == a && c.b == b).copied();
        // Points: Hips 0, Spine 1, Head 2, LeftHip 3, LeftKnee 4, LeftIndex1 5, Head end 6,
        // finger end 7.
        assert_eq!(point_count(&sk), 8);
        assert_eq!(find(0, 1).unwrap().radius_m, 0.11); // hips to spine: torso
        assert_eq!(find(0, 3).unwrap().radius_m, 0.085); // hips to a leg: pelvis
        assert_eq!(find(3, 4).unwrap().radius_m, 0.075); // LeftHip below a root: thigh
        assert_eq!(find(4, 5).unwrap().radius_m, 0.055); // knee: shin
        assert_eq!(find(2, 6).unwrap().radius_m, 0.095); // head to its End Site
        assert!(find(5, 7).is_none(), "fingers have no capsule");
        assert!(c.iter().all(|c| c.t == [0.0, 1.0] && c.joint == c.a));
    }

    /// Every triangle of the template, placed along a slanted segment, faces outwards.
    #[test]
    fn template_triangles_face_outwards() {
        let t = capsule_template(8, 3);
        assert_eq!(t.directions.len(), 2 + 8 * 6);
        let c = Capsule {
            a: 0,
            b: 1,
            t: [0.0, 1.0],
            radius_m: 0.5,
            joint: 0,
        };
        let p = [Vector3::new(1.0, 2.0, 3.0), Vector3::new(2.0, 4.0, 2.5)];
        let (ends, [e1, u, e2]) = frame(&c, &p);
        assert!((e1.cross(&u) - e2).norm() < 1e-12, "right-handed");
        let v: Vec<Vector3<f64>> = t
            .directions
            .iter()
            .zip(&t.ends)
            .map(|(d, &e)| ends[e as usize] + (e1 * d[0] + u * d[1] + e2 * d[2]) * 0.5)
            .collect();
        for tri in &t.triangles {
            let [a, b, c] = tri.map(|i| v[i as usize]);
            let n = (b - a).cross(&(c - a));
            let centre = (a + b + c) / 3.0;
            // Outward: away from the nearest point of the axis.
            let s = (centre - ends[0])
                .dot(&u)
                .clamp(0.0, (ends[1] - ends[0]).norm());
            let out = centre - (ends[0] + u * s);
            assert!(n.dot(&out) > 0.0, "triangle {tri:?} faces inwards");
        }
    }

    #[test]
    fn placement_roots_and_short_heads() {
        // A Bandai-like rig: a root on the floor carrying the pelvis 90 cm up; the head's End
        // Site has length 0.
        let text = "HIERARCHY\nROOT joint_Root\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Hips\n {\n  OFFSET 0 90 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  JOINT Neck\n  {\n   OFFSET 0 50 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n   JOINT Head\n   {\n    OFFSET 0 10 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    End Site\n    {\n     OFFSET 0 0 0\n    }\n   }\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n";
        let sk = skeleton(text);
        let c = capsules(&sk, 0.01);
        assert!(
            !c.iter().any(|c| c.a == 0),
            "no capsule from the placement root"
        );
        let head = c.iter().find(|c| c.t[0] == 1.0).unwrap();
        assert_eq!(head.b, 3);
        assert_eq!((head.a, head.joint), (2, 2));
        assert!((head.t[1] - (1.0 + HEAD_LENGTH_M / 0.1)).abs() < 1e-12);
        assert_eq!(head.t[0], 1.0);
        assert_eq!(rest_points(&sk)[3], Vector3::new(0.0, 150.0, 0.0));
    }
}
