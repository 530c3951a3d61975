//! End-to-end runs of `primo compare` on the shared clips.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_test_support as common;

use common::primo;

fn json(out: &std::process::Output, what: &str) -> serde_json::Value {
    common::assert_success(out, what);
    serde_json::from_slice(&out.stdout).unwrap()
}

const TWINS: [&str; 10] = [
    "head_jitter_cm",
    "head_world_jitter_cm",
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
    assert!(
        (v["trunk_turn_rate_ratio"].as_f64().unwrap() - 1.0).abs() < 1e-9,
        "{v}"
    );
    let trunk: Vec<&String> = v["trunk_turn_rate_p99_deg_per_sec"]
        .as_object()
        .unwrap()
        .keys()
        .collect();
    for joint in ["Spine", "Chest", "Neck", "Head"] {
        assert!(trunk.iter().any(|k| *k == joint), "{joint}: {trunk:?}");
    }
    assert_eq!(trunk.len(), 4, "{trunk:?}");
    assert_eq!(
        v["trunk_turn_rate_p99_deg_per_sec"],
        v["source_trunk_turn_rate_p99_deg_per_sec"]
    );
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
        "trunk turn rate",
        "head jitter",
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

/// The motion bars of issue 28 on the shared walks and runs, through the product: train with
/// defaults, simulate one free character for 20 s at the clip's 30 fps, and `compare` it with
/// its source. Runs leave the ground about as often as the source (within 5 points) and never
/// move backwards where the source does not; walks and runs keep the source's rhythm (forward
/// speed variation at most 1.3x the source's, pelvis jerk at most 1.5x); an unsteered
/// character turns at most 5 degrees; nothing goes below -0.5 cm. (Not yet held here: the
/// travel speed within 5 % of the source's, met by the normal run, 1.039, not by the masculine
/// run, 1.052, nor by the walk against its whole take, 1.09; README "What works now".)
#[test]
fn simulated_walks_and_runs_move_like_their_source() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let tmp = common::TempDir::new("compare-bars");
    for clip in [
        "bandai2_walk_normal_001.bvh",
        "styles/bandai2_walk_elderly_001.bvh",
        "styles/bandai2_walk_exhausted_001.bvh",
        "bandai2_run_normal_001.bvh",
        "styles/bandai2_run_masculine_001.bvh",
    ] {
        let src = dir.join(clip);
        let src = src.to_str().unwrap();
        let name = clip.rsplit('/').next().unwrap().trim_end_matches(".bvh");
        let model = tmp.0.join(format!("{name}.primo.json"));
        let out = primo(&["train", src, "-o", model.to_str().unwrap()]);
        common::assert_success(&out, &format!("train {clip}"));
        let sim = tmp.0.join(name);
        let out = primo(&[
            "simulate",
            model.to_str().unwrap(),
            "--characters",
            "1",
            "--seconds",
            "20",
            "--fps",
            "30",
            "--k",
            "0",
            "--out",
            sim.to_str().unwrap(),
        ]);
        common::assert_success(&out, &format!("simulate {clip}"));
        let bvh = sim.join("character_000.bvh");
        // The Spine (ZXY, X near 85 degrees) is learned in another order and written in
        // its own again.
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
        assert_eq!(m["format_version"], 4);
        let spine = m["skeleton"]["joints"]
            .as_array()
            .unwrap()
            .iter()
            .find(|j| j["name"] == "Spine")
            .unwrap();
        assert_eq!(spine["output_rotation_order"], "ZXY", "{name}: {spine}");
        assert_ne!(spine["channels"][0], "Zrotation", "{name}: {spine}");
        let text = std::fs::read_to_string(&bvh).unwrap();
        let after = &text[text.find("JOINT Spine").unwrap()..];
        let line = after.lines().find(|l| l.contains("CHANNELS")).unwrap();
        assert!(
            line.ends_with("Zrotation Xrotation Yrotation"),
            "{name}: {line}"
        );
        let v = json(
            &primo(&["compare", src, bvh.to_str().unwrap(), "--json"]),
            &format!("compare {clip}"),
        );
        let f = |k: &str| v[k].as_f64().unwrap();
        println!(
            "{name}: speed ratio {:.3}, airborne {:.3} (source {:.3}), backwards {:.3}, speed variation {:.3} ({:.3}), jerk {:.0} ({:.0}), heading drift {:.2} deg",
            f("speed_ratio"),
            f("airborne_fraction"),
            f("source_airborne_fraction"),
            f("backwards_fraction"),
            f("speed_variation"),
            f("source_speed_variation"),
            f("pelvis_jerk"),
            f("source_pelvis_jerk"),
            f("heading_drift_deg")
        );
        assert!(
            (f("airborne_fraction") - f("source_airborne_fraction")).abs() <= 0.05,
            "{name}: airborne {} against {}",
            f("airborne_fraction"),
            f("source_airborne_fraction")
        );
        assert!(
            f("backwards_fraction") <= f("source_backwards_fraction") + 0.01,
            "{name}: backwards {}",
            f("backwards_fraction")
        );
        assert!(
            f("speed_variation") <= 1.3 * f("source_speed_variation"),
            "{name}: speed variation {} against {}",
            f("speed_variation"),
            f("source_speed_variation")
        );
        assert!(
            f("pelvis_jerk") <= 1.5 * f("source_pelvis_jerk"),
            "{name}: jerk {} against {}",
            f("pelvis_jerk"),
            f("source_pelvis_jerk")
        );
        assert!(
            f("heading_drift_deg").abs() <= 5.0,
            "{name}: heading drift {} degrees",
            f("heading_drift_deg")
        );
        assert!(
            f("lowest_point_cm") >= -0.5,
            "{name}: lowest point {} cm",
            f("lowest_point_cm")
        );
        // No gimbal jitter (issue 28 item 9): every trunk joint turns at most 1.5 times as
        // fast as the source's (99th percentile; the Bandai Spine is ZXY near gimbal lock,
        // learned in another order), and the head on the pelvis jitters at most 1.5 times
        // as much.
        println!(
            "{name}: trunk turn rate ratio {:.2} ({} against {}), head jitter {:.3} cm ({:.3}), in the world {:.3} ({:.3})",
            f("trunk_turn_rate_ratio"),
            v["trunk_turn_rate_p99_deg_per_sec"],
            v["source_trunk_turn_rate_p99_deg_per_sec"],
            f("head_jitter_cm"),
            f("source_head_jitter_cm"),
            f("head_world_jitter_cm"),
            f("source_head_world_jitter_cm"),
        );
        let trunk = v["trunk_turn_rate_p99_deg_per_sec"].as_object().unwrap();
        assert!(
            trunk.contains_key("Spine") && trunk.contains_key("Head"),
            "{name}: {v}"
        );
        assert!(
            f("trunk_turn_rate_ratio") <= 1.5,
            "{name}: a trunk joint turns {:.2} times as fast as the source's",
            f("trunk_turn_rate_ratio")
        );
        assert!(
            f("head_jitter_cm") <= 1.5 * f("source_head_jitter_cm"),
            "{name}: head jitter {} against {}",
            f("head_jitter_cm"),
            f("source_head_jitter_cm")
        );
        circle_ends_standing_at_the_goals(&model, &tmp.0.join(format!("{name}-circle")), name);
    }
}

/// The `circle` scenario for 45 s: every character ends within 1 m of its goal (the antipode
/// of where it started) and stands: its pelvis moves at most 5 cm/s over the last 2 s, both
/// feet on the ground side by side (heels at most 6 cm apart along the way the feet point), the held
/// feet still; `goals_reached` counts all of them.
fn circle_ends_standing_at_the_goals(model: &std::path::Path, sim: &std::path::Path, name: &str) {
    use primo_test_support::feet::{foot_points, foot_points_by_side, measure, world_points_cm};
    let v = json(
        &primo(&[
            "simulate",
            model.to_str().unwrap(),
            "--scenario",
            "circle",
            "--seconds",
            "45",
            "--fps",
            "30",
            "--json",
            "--out",
            sim.to_str().unwrap(),
        ]),
        &format!("circle {name}"),
    );
    let n = v["characters"].as_u64().unwrap() as usize;
    assert_eq!(
        v["goals_reached"].as_u64().unwrap() as usize,
        n,
        "{name}: {v}"
    );
    let (mut worst_goal, mut worst_speed, mut worst_apart, mut worst_slide) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..n {
        let bvh = primo_bvh::read_file(sim.join(format!("character_{i:03}.bvh"))).unwrap();
        let cm = bvh.unit.metres_per_unit() * 100.0;
        let last = bvh.frames() - 1;
        let (start, end) = (bvh.motion.row(0), bvh.motion.row(last));
        // Root position channels come first (x, y, z).
        let goal = (-start[0] * cm, -start[2] * cm);
        let d = (end[0] * cm - goal.0).hypot(end[2] * cm - goal.1);
        worst_goal = worst_goal.max(d);
        let m = measure(&bvh, &foot_points(&bvh), 0, 43.0);
        worst_speed = worst_speed.max(m.speed_cm_per_sec);
        worst_slide = worst_slide.max(m.mean_slide_per_60hz_frame_cm);
        assert!(
            m.min_height_cm >= -0.5,
            "{name} {i}: lowest {} cm",
            m.min_height_cm
        );
        // Both feet down, side by side: the heels' separation along the way the feet point
        // (the mean of the two heel-to-toe directions).
        let sides = foot_points_by_side(&bvh);
        let mut heels = Vec::new();
        let mut forward = (0.0, 0.0);
        for s in &sides {
            let p = world_points_cm(&bvh, s, last);
            let low = p.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
            assert!(
                low <= 1.5,
                "{name} {i}: a foot is {low:.1} cm above the floor"
            );
            let d = p[p.len() - 1] - p[0];
            let len = d.x.hypot(d.z);
            forward.0 += d.x / len;
            forward.1 += d.z / len;
            heels.push(p[0]);
        }
        let len = forward.0.hypot(forward.1);
        let along =
            ((heels[0].x - heels[1].x) * forward.0 + (heels[0].z - heels[1].z) * forward.1) / len;
        worst_apart = worst_apart.max(along.abs());
    }
    println!(
        "{name} circle: farthest from its goal {worst_goal:.1} cm, pelvis speed over the last 2 s at most {worst_speed:.2} cm/s, heels at most {worst_apart:.1} cm apart along the way, held feet slide {worst_slide:.3} cm per 60 Hz frame"
    );
    assert!(
        worst_goal <= 100.0,
        "{name}: {worst_goal:.1} cm from its goal"
    );
    assert!(
        worst_speed <= 5.0,
        "{name}: pelvis at {worst_speed:.2} cm/s"
    );
    assert!(
        worst_apart <= 6.0,
        "{name}: heels {worst_apart:.1} cm apart along the way"
    );
    assert!(
        worst_slide <= 0.1,
        "{name}: feet slide {worst_slide:.3} cm per frame"
    );
}
