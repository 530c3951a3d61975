//! primo's BVH output of every shared clip loads in three.js's BVHLoader (under Node) with
//! the right bone and frame counts. Needs `npm ci` in tools/threejs-check (done by .ci/run);
//! skipped with a reason when Node or the package is absent, except under CI.
#![allow(missing_docs, clippy::unwrap_used)]

mod common;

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
