//! Blender as a reader: Blender (Debian's package, headless) imports primo's BVH and glTF and
//! puts every joint where primo's forward kinematics does, within 1 mm, at several frames:
//! the demo's output and a converted shared clip of each of the six rigs. The script is
//! tools/blender-check/joints.py. Skipped with a reason when Blender is absent, except under
//! CI.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_test_support as common;

use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// Within this many metres on every checked joint.
const TOLERANCE_M: f64 = 1e-3;

/// A file for Blender and what primo's FK says it holds.
struct Case {
    label: String,
    job: Value,
    /// The BVH whose FK is the truth (the glTF's source for glTF cases).
    bvh: PathBuf,
    /// glTF bone names are `PREFIX-JOINT`; BVH bone names are the joints'.
    gltf_character: Option<usize>,
}

fn frames_of(bvh: &primo_bvh::Bvh) -> Vec<usize> {
    let n = bvh.frames();
    let mut f = vec![0, n / 3, 2 * n / 3, n - 1];
    f.dedup();
    f
}

/// The cases of one BVH and its glTF (`character` in it); `lowest`: the glTF job also asks
/// for the body's lowest point at every frame.
fn cases_for(label: &str, bvh: &Path, gltf: Option<(&Path, usize)>, lowest: bool) -> Vec<Case> {
    let clip = primo_bvh::read_file(bvh).unwrap();
    let frames = frames_of(&clip);
    let fps = 1.0 / clip.frame_time_secs();
    let mut out = vec![Case {
        label: format!("{label} (BVH)"),
        job: json!({ "bvh": bvh, "frames": frames, "fps": fps }),
        bvh: bvh.to_path_buf(),
        gltf_character: None,
    }];
    if let Some((g, character)) = gltf {
        out.push(Case {
            label: format!("{label} (glTF)"),
            job: json!({
                "gltf": g,
                "frames": frames,
                "fps": fps,
                "all_frames": if lowest { clip.frames() } else { 0 },
            }),
            bvh: bvh.to_path_buf(),
            gltf_character: Some(character),
        });
    }
    out
}

/// The worst distance between Blender's joints and primo's FK, metres; every joint of the
/// skeleton (and, in glTF, every End Site) must be there.
fn compare(case: &Case, seen: &Value) -> f64 {
    let clip = primo_bvh::read_file(&case.bvh).unwrap();
    let mpu = clip.unit.metres_per_unit();
    let joints = seen["joints"].as_object().unwrap();
    let frames: Vec<usize> = seen["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_u64().unwrap() as usize)
        .collect();
    let find = |name: &str| -> &Value {
        match case.gltf_character {
            None => joints
                .get(name)
                .unwrap_or_else(|| panic!("{}: Blender has no bone {name}", case.label)),
            Some(i) => {
                let suffix = format!("_{i:03}-{name}");
                let hits: Vec<&Value> = joints
                    .iter()
                    .filter(|(k, _)| {
                        k.ends_with(&suffix) || **k == format!("{}-{name}", stem(&case.bvh))
                    })
                    .map(|(_, v)| v)
                    .collect();
                assert_eq!(hits.len(), 1, "{}: bone for {name}", case.label);
                hits[0]
            }
        }
    };
    let scale = if case.gltf_character.is_some() {
        1.0
    } else {
        mpu
    };
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    for (k, &f) in frames.iter().enumerate() {
        let world = clip.world_from_joint(f).unwrap();
        let mut points: Vec<(String, nalgebra::Vector3<f64>)> = clip
            .skeleton
            .joints
            .iter()
            .zip(&world)
            .map(|(j, w)| (j.name.clone(), w.translation.vector))
            .collect();
        if case.gltf_character.is_some() {
            for (j, w) in clip.skeleton.joints.iter().zip(&world) {
                for (e, off) in j.end_sites.iter().enumerate() {
                    points.push((
                        format!("{}_end{e}", j.name),
                        (w * nalgebra::Point3::from(*off)).coords,
                    ));
                }
            }
        }
        for (name, ours) in points {
            let b = &find(&name)[k];
            for c in 0..3 {
                let theirs = b[c].as_f64().unwrap() * scale;
                worst = worst.max((theirs - ours[c] * mpu).abs());
            }
            checked += 1;
        }
    }
    assert!(
        checked >= 4 * 15,
        "{}: {checked} joint positions checked",
        case.label
    );
    worst
}

fn stem(p: &Path) -> String {
    p.file_stem().unwrap().to_string_lossy().into_owned()
}

#[test]
fn blender_reads_primo_bvh_and_gltf_as_primo_poses_them() {
    let Some(blender) = common::blender() else {
        return;
    };
    let tmp = common::TempDir::new("blender");
    let mut cases = Vec::new();
    // The demo's output: a member and the leader of movie8, and its glTF scene.
    let demo = tmp.0.join("demo");
    common::run_demo(&demo);
    for i in [0, 4] {
        let bvh = demo.join(format!("movie8_character_{i:03}.bvh"));
        let glb = demo.join("movie8.glb");
        cases.extend(cases_for(
            &format!("demo movie8 character {i}"),
            &bvh,
            Some((&glb, i)),
            i == 0,
        ));
    }
    // A shared clip of each rig, converted to primo's portable BVH (Y-up) and exported.
    if let Some(dir) = common::mocap_dir() {
        for file in [
            "cmu_01_01_forward_jumps_mb2008.bvh", // CMU MotionBuilder, 31 joints
            "cmu_02_02_walk_daz.bvh",             // Daz, 43
            "cmu_10_01_kick_crlf.bvh",            // Character Studio, 19
            "assimp_boxing_toes.bvh",             // Biovision boxing, 21
            "fair_dab.bvh",                       // Meta FAIR, 27, Z-up
            "bandai2_walk_normal_001.bvh",        // Bandai Namco, 22, six channels everywhere
        ] {
            let name = file.trim_end_matches(".bvh");
            let bvh = tmp.0.join(format!("{name}.bvh"));
            let glb = tmp.0.join(format!("{name}.glb"));
            let src = dir.join(file);
            common::assert_success(
                &common::primo(&[
                    "convert",
                    src.to_str().unwrap(),
                    bvh.to_str().unwrap(),
                    "--up",
                    "y",
                ]),
                "primo convert",
            );
            common::assert_success(
                &common::primo(&[
                    "export",
                    bvh.to_str().unwrap(),
                    "--gltf",
                    glb.to_str().unwrap(),
                ]),
                "primo export",
            );
            assert!(primo_bvh::is_portable(
                &primo_bvh::read_file(&bvh).unwrap().skeleton
            ));
            cases.extend(cases_for(name, &bvh, Some((&glb, 0)), false));
        }
    }
    let jobs = tmp.0.join("jobs.json");
    let out = tmp.0.join("blender.json");
    std::fs::write(
        &jobs,
        serde_json::to_string(&cases.iter().map(|c| &c.job).collect::<Vec<_>>()).unwrap(),
    )
    .unwrap();
    let script = common::repo_root().join("tools/blender-check/joints.py");
    let run = std::process::Command::new(&blender)
        .args(["-b", "--factory-startup", "--python"])
        .arg(&script)
        .arg("--")
        .args([&jobs, &out])
        .output()
        .unwrap();
    assert!(
        run.status.success() && out.is_file(),
        "blender: {}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    let seen: Vec<Value> = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(seen.len(), cases.len());
    for (case, seen) in cases.iter().zip(&seen) {
        let worst = compare(case, seen);
        eprintln!(
            "Blender {}: {}: worst joint {worst:.1e} m over frames {}",
            seen["blender"], case.label, seen["frames"]
        );
        assert!(worst <= TOLERANCE_M, "{}: {worst} m", case.label);
        if case.gltf_character.is_none() {
            continue;
        }
        // primo_import.py (the script the README gives users) sets the scene's frame range
        // to the animation's: frames 0 to n - 1 at the clip's fps, not Blender's 1-250.
        let n = primo_bvh::read_file(&case.bvh).unwrap().frames();
        assert_eq!(
            seen["frame_range"],
            json!([0, n - 1]),
            "{}: frame range",
            case.label
        );
        // The bodies stand on the floor: over the take (every character of movie8 walks on
        // primo's floor, y = 0), the lowest point of the skinned meshes is within 0.5 cm of
        // it, neither sunk into it (the foot capsules reached 4 cm below their joints) nor
        // floating.
        if let Some(lowest) = seen["lowest"].as_array().filter(|l| !l.is_empty()) {
            let low = lowest
                .iter()
                .map(|v| v.as_f64().unwrap())
                .fold(f64::INFINITY, f64::min);
            eprintln!(
                "  lowest point of the bodies over {} frames: {low:.4} m",
                lowest.len()
            );
            assert!(
                low.abs() <= 0.005,
                "{}: lowest body point {low} m",
                case.label
            );
        }
    }
}
