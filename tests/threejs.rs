//! primo's BVH output of every shared clip loads in three.js's BVHLoader (under Node) with
//! the right bone and frame counts, and three.js places every joint where primo's forward
//! kinematics does (within 1e-3 of the unit) at several frames: converted shared clips,
//! simulated characters and the demo's. Needs `npm ci` in tools/threejs-check (done by
//! .ci/run); skipped with a reason when Node or the package is absent, except under CI.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_test_support as common;

#[test]
fn threejs_loads_primo_output() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let Some(tool) = common::node_tool("threejs-check", "three") else {
        return;
    };
    let tmp = common::TempDir::new("threejs");
    let entries = common::manifest(&dir);
    let mut outputs = Vec::new();
    for (i, e) in entries.iter().enumerate() {
        let out = tmp.0.join(format!("{i:02}.bvh"));
        // Exercise every converter option on some files: three.js must still read them.
        let src = dir.join(&e.file);
        let mut args = vec!["convert", src.to_str().unwrap(), out.to_str().unwrap()];
        match i % 3 {
            1 => args.extend(["--order", "XYZ"]),
            2 => args.extend(["--up", "y", "--scale", "0.01"]),
            _ => {}
        }
        let st = common::primo(&args);
        common::assert_success(&st, &format!("primo convert {}", e.file));
        outputs.push(out);
    }
    // And a simulated character (golden model: 2 joints + 1 End Site, 2 s at 30 fps).
    let sim = tmp.0.join("sim");
    let golden = common::repo_root().join("tests/golden/model_v1.primo.json");
    let st = common::primo(&[
        "simulate",
        golden.to_str().unwrap(),
        "--seconds",
        "2",
        "--fps",
        "30",
        "--out",
        sim.to_str().unwrap(),
    ]);
    common::assert_success(&st, "primo simulate");
    outputs.push(sim.join("character_000.bvh"));
    let result = common::node(&tool, "check.mjs", &outputs);
    let stdout = String::from_utf8_lossy(&result.stdout);
    assert!(
        result.status.success(),
        "three.js failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let lines: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), entries.len() + 1);
    let simulated = &lines[entries.len()];
    assert_eq!(simulated["bones"], 3, "{simulated}");
    assert_eq!(simulated["frames"], 61, "{simulated}");
    for (e, v) in entries.iter().zip(&lines) {
        // three.js makes a bone for every joint and every End Site.
        assert_eq!(
            v["bones"].as_u64().unwrap() as usize,
            e.joints + e.end_sites,
            "{}",
            e.file
        );
        assert_eq!(
            v["frames"].as_u64().unwrap() as usize,
            e.frames_in_file,
            "{}",
            e.file
        );
        assert_eq!(v["finite"], serde_json::Value::Bool(true), "{}", e.file);
        eprintln!(
            "three.js: {} -> {} bones, {} frames",
            e.file, v["bones"], v["frames"]
        );
    }
}

/// three.js's world positions of every joint of `file` at `frames` against primo's.
fn assert_threejs_places_joints_like_primo(tool: &std::path::Path, file: &std::path::Path) {
    let bvh = primo_bvh::read_file(file).unwrap();
    let n = bvh.frames();
    let frames: Vec<usize> = [0, n / 3, n / 2, n - 1].into_iter().collect();
    let args: Vec<String> = std::iter::once(file.display().to_string())
        .chain(frames.iter().map(|f| f.to_string()))
        .collect();
    let out = common::node(tool, "bvh_fk.mjs", &args);
    common::assert_success(&out, &format!("three.js FK of {}", file.display()));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let mut worst = 0.0f64;
    for (line, &f) in stdout.lines().zip(&frames) {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let joints = v["joints"].as_array().unwrap();
        let world = bvh.world_from_joint(f).unwrap();
        assert_eq!(joints.len(), world.len(), "{}", file.display());
        for ((j, w), joint) in joints.iter().zip(&world).zip(&bvh.skeleton.joints) {
            assert_eq!(j[0].as_str().unwrap(), joint.name);
            let p = nalgebra::Vector3::new(
                j[1].as_f64().unwrap(),
                j[2].as_f64().unwrap(),
                j[3].as_f64().unwrap(),
            );
            let d = (p - w.translation.vector).norm();
            worst = worst.max(d);
            assert!(
                d < 1e-3,
                "{} frame {f} joint {}: three.js {p:?}, primo {:?}",
                file.display(),
                joint.name,
                w.translation.vector
            );
        }
    }
    eprintln!("three.js vs primo FK: {} worst {worst:.2e}", file.display());
}

#[test]
fn threejs_places_every_joint_where_primo_does() {
    let Some(tool) = common::node_tool("threejs-check", "three") else {
        return;
    };
    let tmp = common::TempDir::new("threejs-fk");
    let mut files = Vec::new();
    // Converted shared clips (every rig).
    if let Some(dir) = common::mocap_dir() {
        for (i, e) in common::manifest(&dir).iter().enumerate() {
            let out = tmp.0.join(format!("conv{i:02}.bvh"));
            let src = dir.join(&e.file);
            common::assert_success(
                &common::primo(&["convert", src.to_str().unwrap(), out.to_str().unwrap()]),
                &format!("primo convert {}", e.file),
            );
            files.push(out);
        }
        let style = dir.join("styles/bandai2_walk_active_001.bvh");
        if style.is_file() {
            let out = tmp.0.join("conv-style.bvh");
            common::assert_success(
                &common::primo(&["convert", style.to_str().unwrap(), out.to_str().unwrap()]),
                "primo convert a style clip",
            );
            files.push(out);
        }
    }
    // Simulated characters of the bundled model, and the demo's output.
    let model = common::repo_root().join("data/sample_walk.primo.json");
    let sim = tmp.0.join("sim");
    common::assert_success(
        &common::primo(&[
            "simulate",
            model.to_str().unwrap(),
            "--seconds",
            "3",
            "--fps",
            "30",
            "--out",
            sim.to_str().unwrap(),
        ]),
        "primo simulate",
    );
    files.push(sim.join("character_000.bvh"));
    files.push(sim.join("character_002.bvh"));
    let demo = tmp.0.join("demo");
    common::run_demo(&demo);
    files.push(demo.join("movie1_character_000.bvh"));
    files.push(demo.join("movie8_character_004.bvh"));
    for f in &files {
        let bvh = primo_bvh::read_file(f).unwrap();
        assert!(
            primo_bvh::is_portable(&bvh.skeleton),
            "{} is not portable",
            f.display()
        );
        assert_threejs_places_joints_like_primo(&tool, f);
    }
}
