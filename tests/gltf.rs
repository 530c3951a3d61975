//! glTF written by primo passes the Khronos glTF validator with no errors and no warnings, and
//! holds a body mesh per character (npm package
//! `gltf-validator`, installed by .ci/run in tools/gltf-check); skipped with a reason when it
//! is absent, except under CI.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_test_support as common;

#[test]
fn gltf_passes_the_khronos_validator() {
    let Some(tool) = common::node_tool("gltf-check", "gltf-validator") else {
        return;
    };
    let tmp = common::TempDir::new("gltf");
    let golden = common::repo_root().join("tests/golden/model_v1.primo.json");
    let sample = common::repo_root().join("data/sample_walk.bvh");
    let mut outputs = Vec::new();
    // The bundled sample and a model, as .gltf and .glb.
    for (i, ext) in ["gltf", "glb"].iter().enumerate() {
        let out = tmp.0.join(format!("sample{i}.{ext}"));
        let st = common::primo(&[
            "export",
            sample.to_str().unwrap(),
            golden.to_str().unwrap(),
            "--gltf",
            out.to_str().unwrap(),
        ]);
        common::assert_success(&st, "primo export");
        outputs.push(out);
    }
    // Every shared clip in one scene (Z-up clips converted).
    if let Some(dir) = common::mocap_dir() {
        let out = tmp.0.join("shared.glb");
        let mut args: Vec<String> = vec!["export".into()];
        args.extend(
            common::manifest(&dir)
                .iter()
                .map(|e| dir.join(&e.file).display().to_string()),
        );
        args.extend(["--gltf".into(), out.display().to_string()]);
        let st = common::primo(&args);
        common::assert_success(&st, "primo export");
        outputs.push(out);
    }
    let result = common::node(&tool, "check.mjs", &outputs);
    let stdout = String::from_utf8_lossy(&result.stdout);
    for line in stdout.lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        eprintln!("{line}");
        assert_eq!(v["errors"], 0, "{line}");
        assert_eq!(v["warnings"], 0, "{line}");
        assert_eq!(v["animations"], 1, "{line}");
        // A skinned body per character: one draw call each, capsules of 160 triangles.
        let draws = v["draw_calls"].as_u64().unwrap();
        assert!(draws >= 2, "{line}: every character has a body mesh");
        assert!(
            v["triangles"].as_u64().unwrap() >= draws * 10 * 160,
            "{line}"
        );
    }
    assert_eq!(stdout.lines().count(), outputs.len());
    assert!(result.status.success());
    // Bad requests.
    let bad = common::primo(&[
        "export",
        sample.to_str().unwrap(),
        "--gltf",
        tmp.0.join("x.obj").to_str().unwrap(),
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(!tmp.0.join("x.obj").exists());
}

/// Semantics, not just validity: three.js's GLTFLoader, posing the animation at a frame's
/// time, puts every joint where primo's forward kinematics does (metres, within 1 mm).
#[test]
fn gltf_pose_matches_forward_kinematics() {
    let Some(tool) = common::node_tool("threejs-check", "three") else {
        return;
    };
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let tmp = common::TempDir::new("gltf");
    for file in [
        "cmu_10_01_kick_crlf.bvh",
        "bandai2_run_normal_001.bvh",
        "cmu_131_01_walk_mjstyle_max.bvh",
    ] {
        let src = dir.join(file);
        let out = tmp.0.join("x.glb");
        let st = common::primo(&[
            "export",
            src.to_str().unwrap(),
            "--gltf",
            out.to_str().unwrap(),
        ]);
        common::assert_success(&st, "primo export");
        let bvh = primo_bvh::read_file(&src).unwrap();
        let frame = bvh.frames() / 2;
        let t = frame as f64 * bvh.frame_time_secs();
        let r = common::node(
            &tool,
            "gltf_fk.mjs",
            &[out.display().to_string(), format!("{t}")],
        );
        common::assert_success(&r, "gltf_fk.mjs");
        let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
        let world = bvh.world_from_joint(frame).unwrap();
        let stem = src.file_stem().unwrap().to_string_lossy().into_owned();
        let mut worst: f64 = 0.0;
        for (j, w) in bvh.skeleton.joints.iter().zip(&world) {
            let p = &v[format!("{stem}-{}", j.name)];
            let ours = w.translation.vector * 0.01;
            for k in 0..3 {
                worst = worst.max((p[k].as_f64().unwrap() - ours[k]).abs());
            }
        }
        eprintln!("{file}: worst joint position difference {worst:.2e} m");
        assert!(worst < 1e-3, "{file}: {worst} m");
    }
}

/// A navigating character's glTF carries its root motion: three.js, posing the exported
/// animation, puts the root where primo's BVH does at the start and after walking metres
/// along a curved path.
#[test]
fn gltf_carries_navigation_root_motion() {
    let Some(tool) = common::node_tool("threejs-check", "three") else {
        return;
    };
    let tmp = common::TempDir::new("gltf");
    let sample = common::repo_root().join("data/sample_walk.primo.json");
    let crowd = tmp.0.join("circle");
    let st = common::primo(&[
        "simulate",
        sample.to_str().unwrap(),
        "--scenario",
        "circle",
        "--characters",
        "4",
        "--seconds",
        "10",
        "--fps",
        "30",
        "--out",
        crowd.to_str().unwrap(),
    ]);
    common::assert_success(&st, "primo simulate --scenario circle");
    let src = crowd.join("character_001.bvh");
    let out = tmp.0.join("walker.glb");
    let st = common::primo(&[
        "export",
        src.to_str().unwrap(),
        "--gltf",
        out.to_str().unwrap(),
    ]);
    common::assert_success(&st, "primo export");
    let bvh = primo_bvh::read_file(&src).unwrap();
    let mpu = bvh.unit.metres_per_unit();
    let root = &bvh.skeleton.joints[0].name;
    let mut seen = Vec::new();
    // Not the last frame: at the clip's duration three.js's looping mixer wraps to time 0.
    for frame in [0, bvh.frames() - 2] {
        let t = frame as f64 * bvh.frame_time_secs();
        let r = common::node(
            &tool,
            "gltf_fk.mjs",
            &[out.display().to_string(), format!("{t}")],
        );
        common::assert_success(&r, "gltf_fk.mjs");
        let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
        let p = &v[format!("character_001-{root}")];
        let theirs: Vec<f64> = (0..3).map(|k| p[k].as_f64().unwrap()).collect();
        let ours = bvh.world_from_joint(frame).unwrap()[0].translation.vector * mpu;
        for k in 0..3 {
            assert!(
                (theirs[k] - ours[k]).abs() < 1e-3,
                "frame {frame}: three.js {theirs:?}, primo {ours:?}"
            );
        }
        seen.push(ours);
    }
    let walked = ((seen[1].x - seen[0].x).powi(2) + (seen[1].z - seen[0].z).powi(2)).sqrt();
    eprintln!("the root moved {walked:.2} m on the ground in the glTF");
    assert!(walked > 5.0, "{walked} m");
}
