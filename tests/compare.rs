//! End-to-end runs of `primo compare` on the shared clips.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_test_support as common;

use common::primo;

fn json(out: &std::process::Output, what: &str) -> serde_json::Value {
    common::assert_success(out, what);
    serde_json::from_slice(&out.stdout).unwrap()
}

const TWINS: [&str; 8] = [
    "airborne_fraction",
    "backwards_fraction",
    "speed_variation",
    "pelvis_jerk",
    "heading_drift_deg",
    "yaw_accel_rms",
    "stance_slide_cm_per_frame",
    "speed_cm_per_sec",
];

#[test]
fn a_clip_compared_with_itself_has_speed_ratio_one_and_equal_twins() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let walk = dir.join("bandai2_walk_normal_001.bvh");
    let walk = walk.to_str().unwrap();
    let tmp = common::TempDir::new("compare");
    let svg = tmp.0.join("speed.svg");
    let out = primo(&[
        "compare",
        walk,
        walk,
        "--json",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    let v = json(&out, "compare walk walk");
    let ratio = v["speed_ratio"].as_f64().unwrap();
    assert!((ratio - 1.0).abs() < 1e-9, "{ratio}");
    for key in TWINS {
        assert!(v[key].is_number(), "{key}: {}", v[key]);
        assert_eq!(v[key], v[format!("source_{key}")], "{key}");
    }
    assert!(v["closest_approach_cm"].is_null());
    assert_eq!(v["files"].as_array().unwrap().len(), 1);
    assert_eq!(v["files"][0]["file"], walk);
    // A walk travels forwards at a walking pace and stands on a foot nearly always.
    let speed = v["speed_cm_per_sec"].as_f64().unwrap();
    assert!((50.0..200.0).contains(&speed), "{speed}");
    assert!(v["source_airborne_fraction"].as_f64().unwrap() < 0.1, "{v}");
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert_eq!(plot.matches("<polyline").count(), 2, "{plot}");
    // Text output names every figure.
    let out = primo(&["compare", walk, walk]);
    common::assert_success(&out, "compare text");
    let text = String::from_utf8_lossy(&out.stdout);
    for label in [
        "travel speed",
        "airborne",
        "backwards",
        "jerk",
        "heading drift",
        "yaw acceleration",
        "stance slide",
        "lowest point",
    ] {
        assert!(text.contains(label), "{label}: {text}");
    }
}

#[test]
fn a_run_is_airborne_more_often_than_a_walk() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let walk = dir.join("bandai2_walk_normal_001.bvh");
    let run = dir.join("bandai2_run_normal_001.bvh");
    let out = primo(&[
        "compare",
        walk.to_str().unwrap(),
        run.to_str().unwrap(),
        "--json",
    ]);
    let v = json(&out, "compare walk run");
    let (run_air, walk_air) = (
        v["airborne_fraction"].as_f64().unwrap(),
        v["source_airborne_fraction"].as_f64().unwrap(),
    );
    assert!(run_air > walk_air + 0.1, "run {run_air}, walk {walk_air}");
    assert!(v["speed_ratio"].as_f64().unwrap() > 1.2, "{v}");
}

#[test]
fn several_files_give_means_and_a_closest_approach() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let walk = dir.join("bandai2_walk_normal_001.bvh");
    let walk = walk.to_str().unwrap();
    // The same clip twice: the bodies coincide.
    let out = primo(&["compare", walk, walk, walk, "--json"]);
    let v = json(&out, "compare walk walk walk");
    assert_eq!(v["closest_approach_cm"].as_f64().unwrap(), 0.0, "{v}");
    assert_eq!(v["files"].as_array().unwrap().len(), 2);
    assert_eq!(v["files"][1]["closest_approach_cm"].as_f64().unwrap(), 0.0);
    assert_eq!(v["speed_ratio"], v["files"][0]["speed_ratio"]);
}

#[test]
fn bad_inputs_exit_2_naming_the_file() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let tmp = common::TempDir::new("compare");
    let walk = dir.join("bandai2_walk_normal_001.bvh");
    let text = std::fs::read_to_string(&walk).unwrap();
    // Too short: the header and ten frames.
    let motion = text.find("MOTION").unwrap();
    let rows: Vec<&str> = text[motion..].lines().skip(3).take(10).collect();
    let short = tmp.0.join("short.bvh");
    std::fs::write(
        &short,
        format!(
            "{}MOTION\nFrames: 10\nFrame Time: 0.033333\n{}\n",
            &text[..motion],
            rows.join("\n")
        ),
    )
    .unwrap();
    let malformed = tmp.0.join("malformed.bvh");
    std::fs::write(
        &malformed,
        "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 zero\n}\n",
    )
    .unwrap();
    let nan = tmp.0.join("nan.bvh");
    let first_row = text[motion..].lines().nth(3).unwrap();
    let mut nan_row: Vec<&str> = first_row.split_whitespace().collect();
    nan_row[4] = "nan";
    std::fs::write(&nan, text.replacen(first_row, &nan_row.join(" "), 1)).unwrap();
    let absent = tmp.0.join("absent.bvh");
    let other = dir.join("cmu_02_02_walk_daz.bvh");
    for (bad, what) in [
        (&absent, "absent.bvh"),
        (&malformed, "malformed.bvh"),
        (&other, "cmu_02_02_walk_daz.bvh"),
        (&short, "short.bvh"),
        (&nan, "nan.bvh"),
    ] {
        let out = primo(&[
            "compare",
            walk.to_str().unwrap(),
            bad.to_str().unwrap(),
            "--json",
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{what}: {err}");
        assert!(out.stdout.is_empty(), "{what}");
        assert!(err.contains(what), "{what}: {err}");
    }
    // A bad source is named too.
    let out = primo(&[
        "compare",
        malformed.to_str().unwrap(),
        walk.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("malformed.bvh"));
}
