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
        simulate_one(&model, &sim, 30, &["--k", "0"], &format!("simulate {clip}"));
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

/// `primo simulate MODEL` of one character for 20 s at `fps` into `out`, with `extra` args.
fn simulate_one(
    model: &std::path::Path,
    out: &std::path::Path,
    fps: u32,
    extra: &[&str],
    what: &str,
) {
    let fps = fps.to_string();
    let mut args = vec![
        "simulate",
        model.to_str().unwrap(),
        "--characters",
        "1",
        "--seconds",
        "20",
        "--fps",
        &fps,
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    common::assert_success(&primo(&args), what);
}

/// Per gait cycle of a simulated character (from its phase in `phases.csv`): when it ends
/// (seconds), its cadence (cycles per second) and the stride (cm the pelvis travelled over
/// the ground in it).
fn cycles(bvh: &primo_bvh::Bvh, phases_csv: &str) -> Vec<(f64, f64, f64)> {
    let phase: Vec<f64> = phases_csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert_eq!(phase.len(), bvh.frames(), "one phase per frame");
    let pelvis = common::feet::FootPoint {
        joint: bvh
            .skeleton
            .joints
            .iter()
            .position(|j| {
                let n = j.name.to_ascii_lowercase();
                n.contains("hips") || n.contains("pelvis")
            })
            .unwrap_or(0),
        offset: nalgebra::Vector3::zeros(),
    };
    let at = |f: usize| common::feet::world_points_cm(bvh, &[pelvis], f)[0];
    let dt = bvh.frame_time_secs();
    let (mut out, mut start) = (Vec::new(), None::<usize>);
    for f in 1..phase.len() {
        // A new cycle where the wrapped phase passes 0.
        let wrapped = phase[f].rem_euclid(std::f64::consts::TAU)
            < phase[f - 1].rem_euclid(std::f64::consts::TAU);
        if !wrapped {
            continue;
        }
        if let Some(s) = start {
            let mut stride = 0.0;
            for g in s + 1..=f {
                let d = at(g) - at(g - 1);
                stride += (d.x * d.x + d.z * d.z).sqrt();
            }
            out.push((f as f64 * dt, 1.0 / ((f - s) as f64 * dt), stride));
        }
        start = Some(f);
    }
    out
}

#[test]
fn a_walk_turns_into_a_run_and_back_through_the_gaits_between() {
    let Some(dir) = common::styles_dir() else {
        return;
    };
    let tmp = common::TempDir::new("walk-run");
    let (walk, run) = (
        dir.join("bandai2_walk_normal_001.bvh"),
        dir.join("bandai2_run_normal_001.bvh"),
    );
    let model = tmp.0.join("gaits.primo.json");
    let out = primo(&[
        "train",
        walk.to_str().unwrap(),
        run.to_str().unwrap(),
        "-o",
        model.to_str().unwrap(),
        "--json",
    ]);
    let v = json(&out, "train walk and run");
    // Clashing style names (`normal` twice) fall back to the movements.
    assert_eq!(v["styles"][0]["style"], "walk", "{v}");
    assert_eq!(v["styles"][1]["style"], "run", "{v}");
    let events = tmp.0.join("events.txt");
    std::fs::write(&events, "at 4.0 all run\nat 12.0 all walk\n").unwrap();
    let sim = tmp.0.join("sim");
    simulate_one(
        &model,
        &sim,
        60,
        &["--events", events.to_str().unwrap()],
        "simulate walk -> run -> walk",
    );
    let bvh = primo_bvh::read_file(sim.join("character_000.bvh")).unwrap();
    let csv = std::fs::read_to_string(sim.join("phases.csv")).unwrap();
    let cycles = cycles(&bvh, &csv);
    let mean = |from: f64, to: f64, k: usize| {
        let v: Vec<f64> = cycles
            .iter()
            .filter(|c| c.0 > from && c.0 - 1.0 / c.1 >= from && c.0 <= to)
            .map(|c| if k == 1 { c.1 } else { c.2 })
            .collect();
        assert!(!v.is_empty(), "no cycle in {from}-{to} s: {cycles:?}");
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (walk_cadence, walk_stride) = (mean(1.0, 4.0, 1), mean(1.0, 4.0, 2));
    let (run_cadence, run_stride) = (mean(6.0, 12.0, 1), mean(6.0, 12.0, 2));
    let (back_cadence, back_stride) = (mean(14.0, 20.0, 1), mean(14.0, 20.0, 2));
    println!("cycles (end s, cadence /s, stride cm): {cycles:.3?}");
    println!(
        "walk {walk_cadence:.3}/s {walk_stride:.1} cm, run {run_cadence:.3}/s {run_stride:.1} cm, walk again {back_cadence:.3}/s {back_stride:.1} cm"
    );
    assert!(
        run_cadence > 1.3 * walk_cadence,
        "{run_cadence} {walk_cadence}"
    );
    assert!(run_stride > 1.1 * walk_stride, "{run_stride} {walk_stride}");
    assert!(
        (back_cadence / walk_cadence - 1.0).abs() < 0.02,
        "{back_cadence}"
    );
    assert!(
        (back_stride / walk_stride - 1.0).abs() < 0.05,
        "{back_stride}"
    );
    // Through each switch, cycle by cycle, cadence and stride pass through the values
    // between the two gaits' (never beyond either by more than 5 %) and move one way.
    for (from, to, a, b) in [
        (
            3.0,
            7.0,
            (walk_cadence, walk_stride),
            (run_cadence, run_stride),
        ),
        (
            11.0,
            15.5,
            (run_cadence, run_stride),
            (walk_cadence, walk_stride),
        ),
    ] {
        let window: Vec<&(f64, f64, f64)> =
            cycles.iter().filter(|c| c.0 > from && c.0 <= to).collect();
        assert!(window.len() >= 3, "{window:?}");
        for (k, (lo, hi)) in [(1, (a.0, b.0)), (2, (a.1, b.1))] {
            let (lo, hi) = (lo.min(hi), lo.max(hi));
            let values: Vec<f64> = window
                .iter()
                .map(|c| if k == 1 { c.1 } else { c.2 })
                .collect();
            for &x in &values {
                assert!(
                    x > 0.95 * lo && x < 1.05 * hi,
                    "{k}: {x} outside {lo}-{hi}: {values:?}"
                );
            }
            let (start, end) = if k == 1 { (a.0, b.0) } else { (a.1, b.1) };
            let direction = (end - start).signum();
            for w in values.windows(2) {
                assert!(
                    direction * (w[1] - w[0]) > -0.05 * hi,
                    "{k}: {values:?} turns back"
                );
            }
        }
    }
    // Continuity: no joint turns faster in a frame than in either source clip.
    let turns = common::feet::turns_deg(&bvh);
    let dt = bvh.frame_time_secs();
    let source_rate = [&walk, &run]
        .iter()
        .map(|p| {
            let b = primo_bvh::read_file(p).unwrap();
            common::feet::largest_turn_deg(&b) / b.frame_time_secs()
        })
        .fold(0.0, f64::max);
    let in_window = |lo: f64, hi: f64| {
        turns
            .iter()
            .enumerate()
            .filter(|(f, _)| (lo..hi).contains(&((*f + 1) as f64 * dt)))
            .map(|(_, t)| *t / dt)
            .fold(0.0, f64::max)
    };
    let switching = in_window(4.0, 5.5).max(in_window(12.0, 13.5));
    println!(
        "largest turn rate: switching {switching:.0} deg/s, walking {:.0}, running {:.0}, sources {source_rate:.0}",
        in_window(1.0, 4.0),
        in_window(6.0, 12.0)
    );
    assert!(switching <= source_rate, "{switching} > {source_rate}");
    // Feet: the support slides no more while switching than while walking or running, and
    // the run leaves the ground.
    let points = common::feet::foot_points(&bvh);
    // The supporting point (the lowest) on the ground (below 2 cm) in two frames running.
    let world: Vec<Vec<nalgebra::Vector3<f64>>> = (0..bvh.frames())
        .map(|f| common::feet::world_points_cm(&bvh, &points, f))
        .collect();
    let lowest = |f: usize| {
        (0..points.len())
            .min_by(|&a, &b| world[f][a].y.total_cmp(&world[f][b].y))
            .unwrap()
    };
    let slide = |lo: f64, hi: f64| {
        let v: Vec<f64> = (1..bvh.frames())
            .filter(|f| (lo..hi).contains(&(*f as f64 * dt)))
            .filter_map(|f| {
                let (i, j) = (lowest(f), lowest(f - 1));
                let d = world[f][i] - world[f - 1][i];
                (i == j && world[f][i].y < 2.0 && world[f - 1][i].y < 2.0)
                    .then(|| (d.x * d.x + d.z * d.z).sqrt())
            })
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64 * (1.0 / 60.0) / dt
    };
    let airborne = |lo: f64, hi: f64| {
        let frames: Vec<usize> = (0..bvh.frames())
            .filter(|f| (lo..hi).contains(&(*f as f64 * dt)))
            .collect();
        let up = frames
            .iter()
            .filter(|&&f| world[f].iter().all(|p| p.y > 2.0))
            .count();
        up as f64 / frames.len() as f64
    };
    let (walk_slide, run_slide, switch_slide) = (
        slide(1.0, 4.0),
        slide(6.0, 12.0),
        slide(4.0, 5.5).max(slide(12.0, 13.5)),
    );
    let (walk_air, run_air) = (airborne(1.0, 4.0), airborne(6.0, 12.0));
    println!(
        "support slide per 60 Hz frame: walk {walk_slide:.4} cm, run {run_slide:.4}, switching {switch_slide:.4}; airborne: walk {walk_air:.2}, run {run_air:.2}"
    );
    assert!(switch_slide <= 0.1, "{switch_slide}");
    assert!(walk_air < 0.02 && run_air > 0.2, "{walk_air} {run_air}");
}
