//! End-to-end runs of the `primo` binary.
#![allow(missing_docs, clippy::unwrap_used)]

mod common;

use std::process::Command;

fn primo(args: &[&str]) -> std::process::Output {
    Command::new(common::primo_exe())
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn inspect_json_on_every_clip() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    for e in common::manifest(&dir) {
        let path = dir.join(&e.file);
        let out = primo(&["inspect", "--json", path.to_str().unwrap()]);
        assert!(out.status.success(), "{}", e.file);
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["joints"].as_u64().unwrap() as usize, e.joints);
        assert_eq!(v["channels"].as_u64().unwrap() as usize, e.channels);
        assert_eq!(v["frames"].as_u64().unwrap() as usize, e.frames_in_file);
        let ft = v["frame_time_secs"].as_f64().unwrap();
        assert!((1.0 / ft - e.fps).abs() < 0.01);
        let dur = v["duration_secs"].as_f64().unwrap();
        assert!((dur - e.frames_in_file as f64 * ft).abs() < 1e-9);
        let up = if e.file.starts_with("fair_") {
            "z"
        } else {
            "y"
        };
        assert_eq!(v["up_axis"], up, "{}", e.file);
        let warnings = v["warnings"].as_array().unwrap();
        assert_eq!(
            warnings.is_empty(),
            e.frames_declared == e.frames_in_file,
            "{}",
            e.file
        );
    }
}

#[test]
fn inspect_bad_file_exits_2_with_line() {
    let tmp = common::TempDir::new("cli");
    let bad = tmp.0.join("bad.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 zero\n}\n").unwrap();
    let out = primo(&["inspect", "--json", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stdout.is_empty(), "nothing on stdout");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.bvh") && err.contains("line 4"), "{err}");
    let out = primo(&["inspect", tmp.0.join("absent.bvh").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn convert_rejects_bad_options_without_writing() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let tmp = common::TempDir::new("cli");
    let src = dir.join("cmu_10_01_kick_crlf.bvh");
    let out_path = tmp.0.join("out.bvh");
    for args in [
        vec!["--scale", "-1"],
        vec!["--scale", "nan"],
        vec!["--order", "XXY"],
        vec!["--up", "w"],
    ] {
        let mut all = vec!["convert", src.to_str().unwrap(), out_path.to_str().unwrap()];
        all.extend(args.iter().copied());
        let out = primo(&all);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(!out_path.exists(), "{args:?} left a file");
    }
    // A good conversion writes a file that parses, leaves no temporary behind.
    let out = primo(&[
        "convert",
        src.to_str().unwrap(),
        out_path.to_str().unwrap(),
        "--order",
        "YXZ",
    ]);
    assert!(out.status.success());
    let bvh = primo_bvh_like_inspect(&out_path);
    assert_eq!(bvh["frames"], 201);
    let leftovers: Vec<_> = std::fs::read_dir(&tmp.0).unwrap().collect();
    assert_eq!(leftovers.len(), 1);
}

fn primo_bvh_like_inspect(path: &std::path::Path) -> serde_json::Value {
    let out = primo(&["inspect", "--json", path.to_str().unwrap()]);
    assert!(out.status.success());
    serde_json::from_slice(&out.stdout).unwrap()
}
