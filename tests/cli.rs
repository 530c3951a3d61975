//! End-to-end runs of the `primo` binary.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_test_support as common;

use common::primo;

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
        // Issue 32: the frame rate as people say it (30, not 30.00003).
        assert_eq!(v["fps"].as_f64().unwrap(), e.fps, "{}", e.file);
        let warnings = v["warnings"].as_array().unwrap();
        assert_eq!(
            warnings.is_empty(),
            e.frames_declared == e.frames_in_file,
            "{}",
            e.file
        );
    }
}

/// Issue 32 papercuts: `convert` says what it wrote; one character is one character; a
/// missing graph file is named as missing.
#[test]
fn commands_say_what_they_did_in_plain_words() {
    let tmp = common::TempDir::new("papercuts");
    let sample = common::repo_root().join("data/sample_walk.bvh");
    let out = tmp.0.join("o.bvh");
    let r = primo(&["convert", sample.to_str().unwrap(), out.to_str().unwrap()]);
    common::assert_success(&r, "convert");
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(
        text.starts_with("wrote ") && text.contains("792 frames, 18 joints"),
        "{text}"
    );
    let model = common::repo_root().join("data/sample_walk.primo.json");
    let gltf = tmp.0.join("walk.gltf");
    let r = primo(&[
        "export",
        model.to_str().unwrap(),
        "--gltf",
        gltf.to_str().unwrap(),
    ]);
    common::assert_success(&r, "export");
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(text.contains("(1 character)"), "{text}");
    let missing = tmp.0.join("edges.txt");
    let r = primo(&["stability", "--graph", missing.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("no such file"), "{err}");
    // A fit stopped at its iteration limit names the flag that raises it.
    let r = primo(&[
        "decompose",
        sample.to_str().unwrap(),
        "--max-iterations",
        "2",
    ]);
    common::assert_success(&r, "decompose --max-iterations 2");
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(
        text.contains("2-iteration limit") && text.contains("raise --max-iterations"),
        "{text}"
    );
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

/// Every printing command ends quietly (exit 0, nothing on stderr) when its reader has closed
/// the pipe, as `primo inspect FILE | head` does: no panic, no exit 101.
#[test]
fn closed_stdout_ends_quietly() {
    let sample = common::repo_root().join("data/sample_walk.bvh");
    let sample = sample.to_str().unwrap();
    let runs: [&[&str]; 6] = [
        &["inspect", sample],
        &["inspect", "--json", sample],
        &["decompose", sample],
        &["decompose", "--json", sample],
        &["stability", "--graph", "chain", "--n", "3", "--k", "1"],
        &[
            "stability",
            "--graph",
            "ring",
            "--n",
            "5",
            "--k",
            "1",
            "--json",
        ],
    ];
    for args in runs {
        // The reading end is closed before primo starts: its first write fails.
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let out = std::process::Command::new(common::primo_exe())
            .args(args)
            .stdout(writer)
            .stderr(std::process::Stdio::piped())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?}: {err}");
    }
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

fn json_of(args: &[&str]) -> serde_json::Value {
    let out = primo(args);
    common::assert_success(&out, &format!("{args:?}"));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn stability_reports_the_heading_contraction_under_navigation() {
    let v = json_of(&[
        "stability",
        "--graph",
        "chain",
        "--n",
        "3",
        "--navigation",
        "--json",
    ]);
    let h = &v["heading"];
    let w = primo_runtime::heading::DEFAULT_HEADING_FREQ_RAD_PER_SEC;
    assert_eq!(h["natural_freq_rad_per_sec"].as_f64(), Some(w));
    assert!((h["contraction_rate_per_sec"].as_f64().unwrap() - 0.75 * w).abs() < 1e-12);
    let vmax = 90f64.to_radians();
    assert!((h["max_turn_accel_rad_per_sec2"].as_f64().unwrap() - 4.0 * w * vmax).abs() < 1e-9);
    assert!(h["metric_condition"].as_f64().unwrap() > 1.0);
    // Without --navigation there is no heading entry.
    let v = json_of(&["stability", "--graph", "chain", "--n", "3", "--json"]);
    assert!(v.get("heading").is_none(), "{v}");
    let out = primo(&["stability", "--graph", "chain", "--n", "3", "--navigation"]);
    common::assert_success(&out, "stability --navigation");
    assert!(String::from_utf8_lossy(&out.stdout).contains("heading dynamics"));
    let out = primo(&[
        "stability",
        "--graph",
        "chain",
        "--n",
        "3",
        "--navigation",
        "--turn-freq=0",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--turn-freq"), "{err}");
}

#[test]
fn stability_json_keys_and_values() {
    let v = json_of(&["stability", "--graph", "chain", "--n", "3", "--json"]);
    assert!((v["lambda2"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert!((v["k_min"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert!(v.get("contracting").is_none(), "no --k, no verdict");
    assert!((v["k_min_follower"].as_f64().unwrap() - 1.0 / 3.0).abs() < 1e-12);
    // Exactly at the chain's bound: rounded to it, and said so.
    let v = json_of(&[
        "stability",
        "--graph",
        "chain",
        "--n",
        "3",
        "--k",
        "1",
        "--json",
    ]);
    assert_eq!(v["at_bound"], true);
    assert_eq!(v["contracting"], false);
    assert_eq!(v["rate_bound_per_sec"].as_f64(), Some(0.0));
    assert_eq!(v["k_min"].as_f64(), Some(1.0));
    assert_eq!(v["follower_joins"], true);
    let out = primo(&["stability", "--graph", "chain", "--n", "3", "--k", "1"]);
    common::assert_success(&out, "stability at the bound");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("at the bound"), "{text}");
    assert!(text.contains("newcomer"), "{text}");
    let v = json_of(&[
        "stability",
        "--graph",
        "all",
        "--n",
        "3",
        "--k",
        "0.334",
        "--json",
    ]);
    assert_eq!(v["contracting"], true);
    assert_eq!(v["at_bound"], false);
    assert!((v["rate_bound_per_sec"].as_f64().unwrap() - 0.002).abs() < 1e-9);
    let v = json_of(&[
        "stability",
        "--graph",
        "all",
        "--n",
        "3",
        "--k",
        "0.111",
        "--json",
    ]);
    assert_eq!(v["contracting"], false);
    let v = json_of(&[
        "stability",
        "--graph",
        "all",
        "--n",
        "4",
        "--k",
        "0.2",
        "--leader-alpha",
        "1.5",
        "--json",
    ]);
    assert_eq!(v["contracting"], true);
    assert_eq!(v["tracks_leader"], true);
    let v = json_of(&[
        "stability",
        "--graph",
        "all",
        "--n",
        "4",
        "--k",
        "0.01",
        "--leader-alpha",
        "0",
        "--json",
    ]);
    assert_eq!(v["contracting"], false);
    assert_eq!(v["tracks_leader"], false);
    assert_eq!(v["tracking_at_bound"], false);
    // The paper's Movie 7: alpha = mu is exactly at the tracking bound.
    let v = json_of(&[
        "stability",
        "--graph",
        "all",
        "--n",
        "4",
        "--k",
        "0.01",
        "--leader-alpha",
        "1",
        "--json",
    ]);
    assert_eq!(v["tracking_at_bound"], true);
    assert_eq!(v["tracking_rate_bound_per_sec"].as_f64(), Some(0.0));
    assert_eq!(v["follower_joins"], false);
    // The text says why k = 0.01 contracts although k_min = 1: the leader's alpha is part of
    // lambda_min.
    let out = common::primo(&[
        "stability",
        "--graph",
        "chain",
        "--n",
        "3",
        "--k",
        "0.01",
        "--leader-alpha",
        "1",
    ]);
    common::assert_success(&out, "stability with a leader");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("without a leader, synchrony is guaranteed for k > k_min = mu / lambda2 = 1.000000")
            && text.contains("k = 0.01: contracting (lambda_min = k lambda2 + alpha = 0.010000 + 1 = 1.010000 vs mu = 1)"),
        "{text}"
    );
}

#[test]
fn stability_on_an_edge_list() {
    let tmp = common::TempDir::new("cli");
    let f = tmp.0.join("square.txt");
    std::fs::write(&f, "# a 4-cycle\n0 1\n1 2\n2 3\n3 0\n").unwrap();
    let v = json_of(&["stability", "--graph", f.to_str().unwrap(), "--json"]);
    assert!((v["lambda2"].as_f64().unwrap() - 2.0).abs() < 1e-9, "{v}");
    assert_eq!(v["n"], 4);
    std::fs::write(&f, "0 1\n1 7\n").unwrap();
    let out = primo(&["stability", "--graph", f.to_str().unwrap(), "--n", "4"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("square.txt") && err.contains("line 2") && err.contains("out of range"),
        "{err}"
    );
    std::fs::write(&f, "0 1 inf\n").unwrap();
    let out = primo(&["stability", "--graph", f.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("finite"));
}

#[test]
fn dynamics_commands_reject_bad_input() {
    for args in [
        vec!["stability", "--graph", "all", "--n", "-4"],
        vec!["stability", "--graph", "hexagon", "--n", "4"],
        vec!["stability", "--graph", "all", "--n", "4", "--mu", "0"],
        vec!["stability", "--graph", "all", "--n", "4", "--mu", "-1"],
        vec!["stability", "--graph", "all", "--n", "4", "--k", "nan"],
        vec![
            "stability",
            "--graph",
            "all",
            "--n",
            "4",
            "--k",
            "1",
            "--leader-alpha",
            "1",
            "--leader-targets",
            "9",
        ],
        vec!["stability", "--graph", "ring", "--n", "2"],
        vec!["stability", "--graph", "all"],
        vec![
            "sync-rate",
            "--graph",
            "all",
            "--n",
            "3",
            "--k",
            "1",
            "--trials",
            "0",
        ],
        vec![
            "sync-rate",
            "--graph",
            "all",
            "--n",
            "3",
            "--k",
            "1",
            "--seconds",
            "-1",
        ],
        vec!["sync-rate", "--graph", "all", "--n", "3", "--k", "inf"],
        vec![
            "sync-rate",
            "--graph",
            "all",
            "--n",
            "3",
            "--k",
            "1",
            "--average",
            "median",
        ],
        vec!["figure", "fig9", "--out", "/tmp/primo-never"],
    ] {
        let out = primo(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(out.stdout.is_empty(), "{args:?}");
        assert!(!out.stderr.is_empty(), "{args:?}");
    }
}

/// Library errors name parameters (`max_step_secs`); the command line names its flags.
#[test]
fn dynamics_errors_name_the_flags() {
    for (flag, value) in [
        ("--step-secs", "0"),
        ("--sample-secs", "0"),
        ("--leader-alpha", "-1"),
    ] {
        let arg = format!("{flag}={value}");
        let out = primo(&["sync-rate", "--graph", "ring", "--n", "4", "--k", "1", &arg]);
        assert_eq!(out.status.code(), Some(2), "{flag}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&format!("invalid {flag}:")), "{flag}: {err}");
    }
}

#[test]
fn arbitration_ignores_fast_flips_and_follows_slow_ones() {
    // Issue 29 item 5: commands alternating at 10 Hz for 5 s start at most one transition
    // per 0.5 s (here none: 10 Hz is above the flicker-free frequency), and every one
    // completes.
    let fast = json_of(&[
        "arbitrate",
        "--behaviours",
        "walk,wave",
        "--alternate",
        "walk,wave",
        "--hz",
        "10",
        "--seconds",
        "5",
        "--json",
    ]);
    for key in [
        "transitions",
        "transitions_started",
        "most_starts_in_half_second",
        "all_completed",
        "bounds",
        "params",
        "active",
        "weights",
    ] {
        assert!(fast.get(key).is_some(), "{key} missing: {fast}");
    }
    let bounds = &fast["bounds"];
    for key in [
        "command_rate_per_sec",
        "weight_rate_per_sec",
        "metric_condition",
        "flicker_free_above_hz",
        "latency_secs",
    ] {
        assert!(
            bounds[key].as_f64().is_some_and(|v| v > 0.0),
            "{key}: {bounds}"
        );
    }
    assert!(bounds["flicker_free_above_hz"].as_f64().unwrap() < 10.0);
    assert!(
        fast["most_starts_in_half_second"].as_u64().unwrap() <= 1,
        "{fast}"
    );
    assert_eq!(fast["all_completed"], true, "{fast}");
    assert_eq!(fast["active"], "walk", "{fast}");
    // Three behaviours at 10 Hz, then at 1 Hz: followed, orderly, each transition complete.
    let three = json_of(&[
        "arbitrate",
        "--behaviours",
        "walk,wave,bow",
        "--alternate",
        "walk,wave,bow",
        "--hz",
        "10",
        "--seconds",
        "5",
        "--json",
    ]);
    assert!(
        three["most_starts_in_half_second"].as_u64().unwrap() <= 1,
        "{three}"
    );
    assert_eq!(three["all_completed"], true, "{three}");
    let slow = json_of(&[
        "arbitrate",
        "--alternate",
        "walk,wave",
        "--hz",
        "1",
        "--seconds",
        "4.4",
        "--json",
    ]);
    let started = slow["transitions_started"].as_u64().unwrap();
    assert!(started >= 6, "{slow}");
    assert!(
        slow["most_starts_in_half_second"].as_u64().unwrap() <= 1,
        "{slow}"
    );
    for t in slow["transitions"].as_array().unwrap() {
        let (s, c) = (
            t["start_secs"].as_f64().unwrap(),
            t["complete_secs"].as_f64(),
        );
        if s > 4.4 - 0.55 {
            continue; // still blending when the run ends
        }
        let took = c.map(|c| c - s);
        assert!(took.is_some_and(|d| (0.45..=0.55).contains(&d)), "{t}");
    }
    // Bad input names the flag and exits 2.
    for (args, flag) in [
        (
            vec!["--margin", "1.5", "--alternate", "walk,wave"],
            "--margin",
        ),
        (
            vec!["--blend-secs", "0", "--alternate", "walk,wave"],
            "--blend-secs",
        ),
        (vec!["--alternate", "walk,run"], "--alternate"),
        (vec!["--commands", "0:walk,x:wave"], "--commands"),
        (vec!["--commands", "1:wave,0:walk"], "--commands"),
        (vec!["--alternate", "walk,wave", "--hz", "0"], "--hz"),
    ] {
        let mut all = vec!["arbitrate"];
        all.extend(args.iter().copied());
        let out = primo(&all);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(flag), "{args:?}: {err}");
    }
}

#[test]
fn sync_rate_json_keys() {
    let v = json_of(&[
        "sync-rate",
        "--graph",
        "star",
        "--n",
        "4",
        "--k",
        "1.5",
        "--trials",
        "10",
        "--seconds",
        "15",
        "--json",
    ]);
    for key in [
        "rate_per_sec",
        "offset_secs",
        "offset_initial_level_secs",
        "lambda2",
        "rate_bound_per_sec",
    ] {
        assert!(v[key].is_number(), "{key}: {v}");
    }
    // The paper's averaging by default; its offset (the line at R = 1) comes before the
    // line reaches the initial level, which is below R = 1.
    assert_eq!(v["average"], "r");
    assert!(v["offset_secs"].as_f64() < v["offset_initial_level_secs"].as_f64());
    let rate = v["rate_per_sec"].as_f64().unwrap();
    assert!(
        (rate / 1.5 - 1.0).abs() < 0.05,
        "star lambda2 = 1: rate {rate}"
    );
    assert!((v["rate_bound_per_sec"].as_f64().unwrap() - 0.5).abs() < 1e-12);
    // Same seed, same bits.
    let w = json_of(&[
        "sync-rate",
        "--graph",
        "star",
        "--n",
        "4",
        "--k",
        "1.5",
        "--trials",
        "10",
        "--seconds",
        "15",
        "--json",
    ]);
    assert_eq!(v, w);
    let g = json_of(&[
        "sync-rate",
        "--graph",
        "star",
        "--n",
        "4",
        "--k",
        "1.5",
        "--trials",
        "10",
        "--seconds",
        "15",
        "--average",
        "log-r",
        "--json",
    ]);
    assert_eq!(g["average"], "log-r");
    assert!(g["initial_log_dispersion"].as_f64() < v["initial_log_dispersion"].as_f64());
    let v = json_of(&[
        "sync-rate",
        "--graph",
        "all",
        "--n",
        "4",
        "--k",
        "0.01",
        "--leader-alpha",
        "1",
        "--trials",
        "10",
        "--json",
    ]);
    assert!(v["leader_rate_per_sec"].is_number());
    assert_eq!(v["converged"], true);
}

#[test]
fn figures_write_svg_and_csv() {
    let tmp = common::TempDir::new("cli");
    let out = primo(&[
        "figure",
        "fig4",
        "--out",
        tmp.0.to_str().unwrap(),
        "--trials",
        "6",
    ]);
    common::assert_success(&out, "primo figure fig4");
    for f in ["fig4a.svg", "fig4a.csv", "fig4b.svg", "fig4b.csv"] {
        let text = std::fs::read_to_string(tmp.0.join(f)).unwrap();
        assert!(text.len() > 200, "{f}");
        if f.ends_with(".svg") {
            assert!(text.starts_with("<svg") && text.contains("polyline"), "{f}");
        }
    }
    let csv = std::fs::read_to_string(tmp.0.join("fig4b.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4 * 6);
}

#[test]
fn decompose_json_on_a_walk() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let tmp = common::TempDir::new("cli");
    let svg = tmp.0.join("sources.svg");
    let f = dir.join("cmu_02_02_walk_daz.bvh");
    let v = json_of(&[
        "decompose",
        f.to_str().unwrap(),
        "--json",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    for key in ["vaf", "pca_vaf", "period_secs"] {
        assert!(v[key].is_number(), "{key}: {v}");
    }
    assert_eq!(v["sources"], 3);
    // The stopping rule is reported; `converged` is true exactly when it was convergence.
    let stop = v["stop_reason"].as_str().unwrap();
    assert!(
        ["converged", "max_iterations", "solver_stopped"].contains(&stop),
        "{v}"
    );
    assert_eq!(v["converged"], stop == "converged");
    assert!(v["last_relative_change"].is_number(), "{v}");
    assert_eq!(v["pca_vaf_by_components"].as_array().unwrap().len(), 8);
    let vaf = v["vaf"].as_f64().unwrap();
    let pca4 = v["pca_vaf_by_components"][3].as_f64().unwrap();
    assert!(vaf > pca4, "3 anechoic sources {vaf} vs PCA-4 {pca4}");
    assert!((v["period_secs"].as_f64().unwrap() - 0.97).abs() < 0.05);
    assert!(v["channels_used"].as_u64().unwrap() > 20);
    assert!(v["frames_used"].as_u64().unwrap() > 200);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert_eq!(text.matches("<polyline").count(), 3);
    // Joints filter and source count.
    let legs = [
        "decompose",
        f.to_str().unwrap(),
        "--json",
        "--sources",
        "2",
        "--joints",
        "lThigh,lShin,rThigh,rShin",
    ];
    let v = json_of(&legs);
    assert_eq!(v["sources"], 2);
    assert!(v["channels_used"].as_u64().unwrap() <= 12);
    // The thorough search on the same channels: a complete fit, as good as the default.
    let thorough = json_of(&[&legs[..], &["--channel-starts", "1"]].concat());
    assert_eq!(thorough["channels_used"], v["channels_used"]);
    let (a, b) = (
        v["vaf"].as_f64().unwrap(),
        thorough["vaf"].as_f64().unwrap(),
    );
    assert!(b >= a - 1e-3, "channel starts {b} vs default {a}");
}

#[test]
fn decompose_rejects_bad_input() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let walk = dir.join("cmu_02_02_walk_daz.bvh");
    let kick = dir.join("cmu_10_01_kick_crlf.bvh");
    let w = walk.to_str().unwrap();
    for (args, needle) in [
        (vec!["decompose", kick.to_str().unwrap()], "no clear period"),
        (vec!["decompose", w, "--joints", "tail"], "no joint `tail`"),
        (vec!["decompose", w, "--sources", "0"], "--sources"),
        (vec!["decompose", w, "--sources", "999"], "more than"),
        (
            vec!["decompose", w, "--start", "2.0", "--end", "9.0"],
            "outside the clip",
        ),
        (
            vec!["decompose", w, "--start", "1.0", "--end", "0.5"],
            "after --start",
        ),
        (
            vec!["decompose", w, "--start", "1.0", "--end", "1.03"],
            "at least 8",
        ),
        (
            vec!["decompose", w, "--mode", "circular"],
            "periodic or linear",
        ),
        (vec!["decompose", w, "--period", "0"], "--period"),
        (
            vec!["decompose", w, "--channel-starts", "0"],
            "--channel-starts",
        ),
    ] {
        let out = primo(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(out.stdout.is_empty(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    // A non-periodic clip in linear mode works.
    let v = json_of(&[
        "decompose",
        kick.to_str().unwrap(),
        "--mode",
        "linear",
        "--json",
    ]);
    assert!(v["vaf"].as_f64().unwrap() > v["pca_vaf"].as_f64().unwrap() - 1e-9);
    assert!(v["period_secs"].is_null());
}

#[test]
fn train_json_and_model_file() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let tmp = common::TempDir::new("cli");
    let model = tmp.0.join("walk.primo.json");
    let f = dir.join("bandai2_walk_normal_001.bvh");
    let v = json_of(&[
        "train",
        f.to_str().unwrap(),
        "-o",
        model.to_str().unwrap(),
        "--json",
    ]);
    for key in [
        "period_secs",
        "vaf_sources",
        "vaf_primitive",
        "support_vectors",
        "rms_error_deg",
    ] {
        assert!(v[key].is_number(), "{key}: {v}");
    }
    assert!(v["vaf_primitive"].as_f64().unwrap() >= 0.94);
    // The periods weighed: one chosen, at the reported period before time normalisation.
    let cands = v["period_candidates"].as_array().unwrap();
    let chosen: Vec<_> = cands.iter().filter(|c| c["chosen"] == true).collect();
    assert_eq!(chosen.len(), 1, "{v}");
    assert_eq!(chosen[0]["period_secs"], v["detected_period_secs"]);
    assert!(v["span_score"].as_f64().unwrap() > 0.5);
    assert!(v["vaf_mean_cycle"].as_f64().unwrap() >= v["vaf_mean_cycle_fixed"].as_f64().unwrap());
    let text = std::fs::read_to_string(&model).unwrap();
    let m: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(m["format"], "primo-model");
    assert_eq!(m["format_version"], 4);
    assert_eq!(m["metrics"]["support_vectors"], v["support_vectors"]);
    // Same seed, same bytes, through the CLI too.
    let model2 = tmp.0.join("again.primo.json");
    json_of(&[
        "train",
        f.to_str().unwrap(),
        "-o",
        model2.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        std::fs::read(&model).unwrap(),
        std::fs::read(&model2).unwrap()
    );
}

/// A move with no period trains as a move played once by itself, a wave as a gesture;
/// `primo play` plays them and a crowd refuses them.
/// The hand raise (a move played once), the left-hand wave (a gesture) and a character set
/// of a walk with both, trained once for the tests of this binary that need them (the first
/// to ask trains them; the others wait, then run in parallel). Kept in cargo's per-target
/// temporary folder.
struct Behaviours {
    raise: std::path::PathBuf,
    wave: std::path::PathBuf,
    set: std::path::PathBuf,
    /// `train RAISE --json` (stdout) and its stderr.
    raise_train: (serde_json::Value, String),
    /// `train WAVE --json`.
    wave_train: serde_json::Value,
    /// `train --behaviours MANIFEST --json`.
    set_train: serde_json::Value,
}

fn behaviours() -> Option<&'static Behaviours> {
    static TRAINED: std::sync::OnceLock<Option<Behaviours>> = std::sync::OnceLock::new();
    TRAINED
        .get_or_init(|| {
            let dir = common::behaviours_dir()?;
            // One folder per process; those of earlier runs go.
            let base = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
            for old in std::fs::read_dir(base).into_iter().flatten().flatten() {
                if old.file_name().to_string_lossy().starts_with("behaviours-") {
                    let _ = std::fs::remove_dir_all(old.path());
                }
            }
            let tmp = base.join(format!("behaviours-{}", std::process::id()));
            std::fs::create_dir_all(&tmp).unwrap();
            let raise = tmp.join("raise.primo.json");
            let f = dir.join("bandai2_raise-up-both-hands_normal_001.bvh");
            let out = primo(&[
                "train",
                f.to_str().unwrap(),
                "-o",
                raise.to_str().unwrap(),
                "--json",
            ]);
            common::assert_success(&out, "train without --once");
            let raise_train = (
                serde_json::from_slice(&out.stdout).unwrap(),
                String::from_utf8_lossy(&out.stderr).into_owned(),
            );
            let wave_clip = dir.join("bandai2_wave-left-hand_normal_001.bvh");
            let wave = tmp.join("wave.primo.json");
            let out = primo(&[
                "train",
                wave_clip.to_str().unwrap(),
                "-o",
                wave.to_str().unwrap(),
                "--json",
            ]);
            common::assert_success(&out, "train a wave");
            let wave_train = serde_json::from_slice(&out.stdout).unwrap();
            let styles = common::styles_dir().expect("the styles set is beside the behaviours");
            let set = tmp.join("set.primo.json");
            let manifest = tmp.join("behaviours.json");
            std::fs::write(
                &manifest,
                serde_json::json!({"behaviours": [
                    {"name": "walk", "file": styles.join("bandai2_walk_normal_001.bvh"), "kind": "periodic"},
                    {"name": "raise", "file": raise},
                    {"name": "wave", "file": wave, "kind": "enter_loop_leave"},
                ]})
                .to_string(),
            )
            .unwrap();
            let set_train = json_of(&[
                "train",
                "--behaviours",
                manifest.to_str().unwrap(),
                "-o",
                set.to_str().unwrap(),
                "--json",
            ]);
            Some(Behaviours {
                raise,
                wave,
                set,
                raise_train,
                wave_train,
                set_train,
            })
        })
        .as_ref()
}

#[test]
fn a_move_with_no_period_trains_once_and_plays_alone() {
    let Some(b) = behaviours() else {
        return;
    };
    let tmp = common::TempDir::new("once");
    let model = &b.raise;
    let f = common::behaviours_dir()
        .unwrap()
        .join("bandai2_raise-up-both-hands_normal_001.bvh");
    let (v, stderr) = &b.raise_train;
    assert!(
        stderr.contains("learning it as a move played once"),
        "{stderr}"
    );
    assert_eq!(v["kind"], "once", "{v}");
    let d = v["duration_secs"].as_f64().unwrap();
    assert!((1.0..=1.8).contains(&d), "{v}");
    assert!(v["vaf_primitive"].as_f64().unwrap() >= 0.9, "{v}");
    assert!(v["span_score"].is_null() && v["detected_period_secs"].is_null());
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(model).unwrap()).unwrap();
    assert_eq!(m["format_version"], 5);
    assert_eq!(m["kind"], "once");
    let clip = tmp.0.join("raise.bvh");
    let p = json_of(&[
        "play",
        model.to_str().unwrap(),
        "-o",
        clip.to_str().unwrap(),
        "--hold",
        "1",
        "--json",
    ]);
    assert_eq!(p["kind"], "once");
    assert_eq!(
        p["frames"].as_u64().unwrap(),
        ((d + 1.0) * 30.0).round() as u64 + 1
    );
    primo_bvh::read_file(&clip).expect("the played clip reads back");
    let sim = primo(&[
        "simulate",
        model.to_str().unwrap(),
        "--out",
        tmp.0.join("sim").to_str().unwrap(),
    ]);
    assert_eq!(sim.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&sim.stderr).contains("a move played once"));
    // --once with a period is refused by name, and nothing is written.
    let again = tmp.0.join("again.primo.json");
    let bad = primo(&[
        "train",
        f.to_str().unwrap(),
        "--once",
        "--period",
        "1",
        "-o",
        again.to_str().unwrap(),
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--period"));
    assert!(!again.exists());
    let bad = primo(&["play", model.to_str().unwrap(), "-o", "x.txt"]);
    assert_eq!(bad.status.code(), Some(2));
    // A wave has a period only on the channels that wave: it trains as a gesture by itself.
    let gesture = &b.wave;
    let v = &b.wave_train;
    assert_eq!(v["kind"], "enter_loop_leave", "{v}");
    let period = v["loop_period_secs"].as_f64().unwrap();
    assert!((period / 0.6333 - 1.0).abs() <= 0.05, "{v}");
    for part in ["enter", "leave"] {
        assert!(v[part]["vaf_primitive"].as_f64().unwrap() >= 0.9, "{v}");
        assert!(v[part]["duration_secs"].as_f64().unwrap() > 0.2, "{v}");
    }
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(gesture).unwrap()).unwrap();
    assert_eq!(m["format_version"], 6);
    let frames = |cycles: &str| {
        let clip = tmp.0.join(format!("wave{cycles}.bvh"));
        json_of(&[
            "play",
            gesture.to_str().unwrap(),
            "-o",
            clip.to_str().unwrap(),
            "--loop-cycles",
            cycles,
            "--json",
        ])["frames"]
            .as_f64()
            .unwrap()
    };
    let extra = frames("9") - frames("1");
    assert!((extra - 8.0 * period * 30.0).abs() <= 1.0, "{extra}");
    let bad = primo(&[
        "play",
        gesture.to_str().unwrap(),
        "-o",
        tmp.0.join("w0.bvh").to_str().unwrap(),
        "--loop-cycles",
        "0",
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("loop_cycles"));
}

/// A character set of a walk (trained from its clip by a manifest), the hand raise and the
/// wave (models trained above, taken as they are): inspected, played by name, refused when
/// a skeleton differs.
/// `play SET --behaviour walk --over wave`: the wave's arms over the walk. Every joint but the
/// arms (legs, pelvis, spine, head, the root's position) is the pure walk's at every frame; at
/// the middle of the wave the arms are the wave's; the clip is as long as the wave.
/// `simulate SET --events` with `play` lines (issue 29 items 4 and 6): a walker of a crowd
/// waves while walking, another raises its hands, a third walks on; everything but the arms
/// (the wave) or the upper body (the raise, a move) is the crowd's as it would be without the
/// events.
fn gestures_in_a_crowd(tmp: &std::path::Path, set: &str) {
    let layered: Vec<String> = json_of(&[
        "play",
        set,
        "--behaviour",
        "walk",
        "--over",
        "wave",
        "-o",
        tmp.join("over.bvh").to_str().unwrap(),
        "--json",
    ])["layered_joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap().to_string())
        .collect();
    let events = tmp.join("plays.txt");
    std::fs::write(
        &events,
        "0.0 coupling on\n1.0 play 0 wave for 2\nat 1.5 character 2 play raise\n",
    )
    .unwrap();
    let run = |out: &std::path::Path, with_events: bool| {
        let mut args = vec![
            "simulate",
            set,
            "--characters",
            "3",
            "--k",
            "0.5",
            "--seconds",
            "8",
            "--fps",
            "30",
            "--out",
        ];
        args.push(out.to_str().unwrap());
        if with_events {
            args.extend(["--events", events.to_str().unwrap()]);
        }
        common::assert_success(&primo(&args), "simulate");
    };
    let (with, without) = (tmp.join("crowd_plays"), tmp.join("crowd_plain"));
    run(&with, true);
    run(&without, false);
    // Character 0 waves (a gesture: its arms), 2 raises a hand (a move: its upper body, all but
    // the legs and the pelvis), 1 plays nothing.
    let legs_or_root = |j: &primo_bvh::Joint, index: usize| {
        index < 2 || ["Leg", "Foot", "Toe"].iter().any(|p| j.name.contains(p))
    };
    for (c, plays) in [(0, true), (1, false), (2, true)] {
        let name = format!("character_{c:03}.bvh");
        let a = primo_bvh::read_file(with.join(&name)).unwrap();
        let b = primo_bvh::read_file(without.join(&name)).unwrap();
        assert_eq!(a.frames(), b.frames());
        let mut arms_moved = 0.0f64;
        for f in 0..a.frames() {
            let (ra, rb) = (a.motion.row(f), b.motion.row(f));
            for (index, j) in a.skeleton.joints.iter().enumerate() {
                for k in 0..j.channels.len() {
                    let i = j.first_channel + k;
                    let d = (ra[i] - rb[i]).abs();
                    let free = if c == 2 {
                        !legs_or_root(j, index)
                    } else {
                        layered.contains(&j.name)
                    };
                    if layered.contains(&j.name) {
                        arms_moved = arms_moved.max(d);
                    } else if free {
                        continue;
                    } else {
                        assert!(
                            d < 1e-9,
                            "character {c}: {} channel {k} differs by {d} at frame {f}",
                            j.name
                        );
                    }
                }
            }
        }
        if plays {
            assert!(
                arms_moved > 10.0,
                "character {c}: the arms moved at most {arms_moved} degrees"
            );
        } else {
            assert!(
                arms_moved < 1e-9,
                "character {c} played nothing: {arms_moved}"
            );
        }
    }
    // `command` lines go through each character's arbitration: switching between the wave
    // and the gait ten times a second (every third 30 fps frame) never starts the wave (the
    // crowd is the plain one to the bit); held, it does.
    let mut lines = String::new();
    for k in 0..50 {
        let what = if k % 2 == 0 { "wave" } else { "gait" };
        lines.push_str(&format!("{:.1} command 1 {what}\n", k as f64 * 0.1));
    }
    lines.push_str("5.0 command 1 gait\nat 5.0 character 0 command wave\n");
    std::fs::write(&events, lines).unwrap();
    let commanded = tmp.join("crowd_commands");
    run(&commanded, true);
    for (c, same) in [(0, false), (1, true), (2, true)] {
        let name = format!("character_{c:03}.bvh");
        let a = primo_bvh::read_file(commanded.join(&name)).unwrap();
        let b = primo_bvh::read_file(without.join(&name)).unwrap();
        let most = a
            .motion
            .values
            .iter()
            .zip(&b.motion.values)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f64, f64::max);
        assert_eq!(most < 1e-9, same, "character {c}: differs by {most}");
    }
    // `--scenario greeting`: pairs meet, one waves, the other plays the set's move (the
    // raise: the first move played once), both walk on to where the other started.
    let g = json_of(&[
        "simulate",
        set,
        "--scenario",
        "greeting",
        "--fps",
        "30",
        "--out",
        tmp.join("greeting").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(g["greeting"]["pairs"], 2, "{g}");
    assert_eq!(g["greeting"]["greeted"], 2, "{g}");
    assert_eq!(g["greeting"]["walked_on"], 2, "{g}");
    assert_eq!(g["goals_reached"], g["goals"], "{g}");
    let sample = common::repo_root().join("data/sample_walk.primo.json");
    let no_gesture = primo(&[
        "simulate",
        sample.to_str().unwrap(),
        "--scenario",
        "greeting",
        "--seconds",
        "1",
        "--out",
        tmp.join("greeting_bad").to_str().unwrap(),
    ]);
    assert_eq!(no_gesture.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&no_gesture.stderr)
            .contains("needs a character set with a gesture"),
        "{}",
        String::from_utf8_lossy(&no_gesture.stderr)
    );
    // A paths file's `at_goal`: each named plays its gesture or move once it stands at its
    // goal; a name the set lacks is refused naming the character.
    let paths = tmp.join("at_goal.json");
    std::fs::write(
        &paths,
        r#"{"characters": [
            {"start": [0, 0], "waypoints": [[0, 300]], "at_goal": "wave"},
            {"start": [200, 0], "waypoints": [[200, 300]], "at_goal": "raise"},
            {"start": [400, 0], "waypoints": [[400, 300]]}]}"#,
    )
    .unwrap();
    let v = json_of(&[
        "simulate",
        set,
        "--paths",
        paths.to_str().unwrap(),
        "--fps",
        "30",
        "--out",
        tmp.join("at_goal").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["at_goal"]["characters"], 2, "{v}");
    assert_eq!(v["at_goal"]["played"], 2, "{v}");
    assert_eq!(v["goals_reached"], 3, "{v}");
    std::fs::write(
        &paths,
        r#"{"characters": [{"start": [0, 0], "waypoints": [[0, 300]], "at_goal": "bow"}]}"#,
    )
    .unwrap();
    let bad = primo(&[
        "simulate",
        set,
        "--paths",
        paths.to_str().unwrap(),
        "--out",
        tmp.join("at_goal_bad").to_str().unwrap(),
    ]);
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("character 0: at_goal: no gesture or move `bow`"),
        "{err}"
    );
    // `bench --behaviours`: every tenth character waving (the figure is BENCHMARKS.md's).
    let b = json_of(&[
        "bench",
        "--model",
        set,
        "--characters",
        "40",
        "--seconds",
        "0.2",
        "--behaviours",
        "--json",
    ]);
    assert_eq!(b["behaviours"]["overlay"], "wave", "{b}");
    assert!(b["character_frames_per_sec"].as_f64().unwrap() > 0.0);
    let bad = primo(&[
        "bench",
        "--behaviours",
        "--characters",
        "10",
        "--seconds",
        "0.1",
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--model"));
    // A name the set does not hold is refused, naming it and the line.
    std::fs::write(&events, "1.0 play 0 kick\n").unwrap();
    let bad = primo(&[
        "simulate",
        set,
        "--characters",
        "2",
        "--seconds",
        "2",
        "--events",
        events.to_str().unwrap(),
        "--out",
        tmp.join("crowd_bad").to_str().unwrap(),
    ]);
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("no gesture or move `kick`") && err.contains("line 1"),
        "{err}"
    );
}

/// `play SET --commands`: stand, wave, raise a hand, stand (issue 29 items 4, 5 and 7): the
/// arbitration picks each in turn, the raise waits for the wave's exit, no joint turns
/// faster in a frame than in either behaviour alone, the feet stay planted.
fn behaviours_in_sequence(tmp: &std::path::Path, set: &str) {
    let out = tmp.join("sequence.bvh");
    let v = json_of(&[
        "play",
        set,
        "--commands",
        "0:stand,0.5:wave,4:raise,4.5:stand",
        "--seconds",
        "12",
        "--fps",
        "60",
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["kind"], "sequence", "{v}");
    let steps: Vec<(String, String, f64, f64)> = v["transitions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| {
            (
                t["from"].as_str().unwrap().to_string(),
                t["to"].as_str().unwrap().to_string(),
                t["chosen_secs"].as_f64().unwrap(),
                t["began_secs"].as_f64().unwrap(),
            )
        })
        .collect();
    let names: Vec<(&str, &str)> = steps.iter().map(|s| (s.0.as_str(), s.1.as_str())).collect();
    assert_eq!(
        names,
        [("stand", "wave"), ("wave", "raise"), ("raise", "stand")],
        "{v}"
    );
    // The wave is chosen after the arbiter's latency and begins at once; the raise is chosen
    // at 4 s plus the latency but begins only once the wave has left (its loop cycle and its
    // exit); standing follows the raise once it has played whole.
    assert!(
        steps[0].2 > 0.5 && steps[0].2 < 1.0 && steps[0].3 == steps[0].2,
        "{v}"
    );
    assert!(steps[1].2 > 4.0 && steps[1].3 > steps[1].2 + 0.5, "{v}");
    assert!(steps[2].3 > steps[1].3 + 0.5, "{v}");
    let clip = primo_bvh::read_file(&out).unwrap();
    assert_eq!(clip.frames(), 12 * 60 + 1);
    let (slide, lowest) = common::feet::planted_feet_cm(&clip);
    // The behaviours alone, at the same rate.
    let mut own = 0.0f64;
    for (name, extra) in [("wave", vec![]), ("raise", vec!["--hold", "0"])] {
        let alone = tmp.join(format!("{name}_alone.bvh"));
        let mut args = vec!["play", set, "--behaviour", name, "--fps", "60", "-o"];
        args.push(alone.to_str().unwrap());
        args.extend(extra);
        common::assert_success(&primo(&args), name);
        own = own.max(common::feet::largest_turn_deg(
            &primo_bvh::read_file(&alone).unwrap(),
        ));
    }
    let turn = common::feet::largest_turn_deg(&clip);
    eprintln!(
        "sequence: feet slide {slide:.3} cm per 60 Hz frame at most, lowest {lowest:.2} cm; largest joint turn {turn:.2} deg a frame (behaviours alone {own:.2})"
    );
    assert!(
        turn <= own,
        "a joint turns {turn:.2} deg in a frame; alone at most {own:.2}"
    );
    assert!(
        slide <= 0.1 && lowest >= -0.5,
        "a grounded foot slides {slide:.3} cm in a 60 Hz frame, the lowest foot point is at {lowest:.2} cm"
    );
}

fn wave_while_walking(tmp: &std::path::Path, set: &str, wave_clip: &std::path::Path) {
    let out = tmp.join("wave_walk.bvh");
    let v = json_of(&[
        "play",
        set,
        "--behaviour",
        "walk",
        "--over",
        "wave",
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["over"], "wave", "{v}");
    assert_eq!(v["over_kind"], "enter_loop_leave");
    let layered: Vec<String> = v["layered_joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap().to_string())
        .collect();
    assert!(
        layered.iter().any(|n| n.contains("Hand")) && !layered.iter().any(|n| n.contains("Leg")),
        "{layered:?}"
    );
    let pure = tmp.join("walk_only.bvh");
    common::assert_success(
        &primo(&[
            "play",
            set,
            "--behaviour",
            "walk",
            "--cycles",
            "40",
            "-o",
            pure.to_str().unwrap(),
        ]),
        "the pure walk",
    );
    let got = primo_bvh::read_file(&out).unwrap();
    let walk = primo_bvh::read_file(&pure).unwrap();
    let wave = primo_bvh::read_file(wave_clip).unwrap();
    // The wave whole, with 0.4 s (12 frames at 30 fps) of blend before and after it.
    assert_eq!(got.frames(), wave.frames() + 24);
    assert!(walk.frames() > got.frames());
    let names: Vec<&str> = got
        .skeleton
        .joints
        .iter()
        .map(|j| j.name.as_str())
        .collect();
    let mut leg_diff_deg = 0.0f64;
    for (j, joint) in got.skeleton.joints.iter().enumerate() {
        let arm = layered.iter().any(|n| n == &joint.name);
        let cols = joint.first_channel..joint.first_channel + joint.channels.len();
        for f in 0..got.frames() {
            if !arm {
                for c in cols.clone() {
                    leg_diff_deg =
                        leg_diff_deg.max((got.motion.row(f)[c] - walk.motion.row(f)[c]).abs());
                }
            }
        }
        if arm {
            // Mid-wave the arm turns as the wave's does (both clips' own Euler orders).
            let f = wave.frames() / 2;
            let wj = &wave.skeleton.joints[wave.skeleton.find(names[j]).unwrap()];
            let a = primo_bvh::parent_from_joint(joint, got.motion.row(f + 12)).rotation;
            let b = primo_bvh::parent_from_joint(wj, wave.motion.row(f)).rotation;
            assert!(
                a.angle_to(&b).to_degrees() < 0.01,
                "{} mid-wave",
                joint.name
            );
        }
    }
    assert!(
        leg_diff_deg < 1e-9,
        "the walk's body moved by {leg_diff_deg}"
    );
    // No arm joint turns faster in a frame than it does in the walk or the wave alone.
    let fastest = |clip: &primo_bvh::Bvh| {
        let mut most = 0.0f64;
        for joint in clip
            .skeleton
            .joints
            .iter()
            .filter(|j| layered.contains(&j.name))
        {
            for f in 1..clip.frames() {
                let a = primo_bvh::parent_from_joint(joint, clip.motion.row(f - 1)).rotation;
                let b = primo_bvh::parent_from_joint(joint, clip.motion.row(f)).rotation;
                most = most.max(a.angle_to(&b).to_degrees());
            }
        }
        most
    };
    let (layered_deg, walk_deg, wave_deg) = (fastest(&got), fastest(&walk), fastest(&wave));
    assert!(
        layered_deg <= walk_deg.max(wave_deg) + 1e-6,
        "an arm turns {layered_deg} degrees in a frame; the walk {walk_deg}, the wave {wave_deg}"
    );
    // The gait named as `SET#walk` takes the wave from the same set.
    let hashed = tmp.join("wave_walk_hashed.bvh");
    common::assert_success(
        &primo(&[
            "play",
            &format!("{set}#walk"),
            "--over",
            "wave",
            "-o",
            hashed.to_str().unwrap(),
        ]),
        "play SET#walk --over wave",
    );
    assert_eq!(
        std::fs::read(&hashed).unwrap(),
        std::fs::read(&out).unwrap()
    );
    // A gait over a gait, and an over of a model that is not a gesture, are refused.
    let bad = primo(&[
        "play",
        set,
        "--behaviour",
        "walk",
        "--over",
        "walk",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("a gait cannot be layered over a gait"));
    let bad = primo(&[
        "play",
        set,
        "--behaviour",
        "wave",
        "--over",
        "raise",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--over plays a gesture over a gait"));
}

/// The set through the C API: its gestures and moves are the crowd's behaviours, by name, and
/// a character joins commanded to wave.
#[allow(unsafe_code)]
fn the_c_api_lists_and_commands_the_sets_behaviours(set: &std::path::Path) {
    use primo_capi::*;
    use std::ffi::{CStr, CString, c_char};
    use std::ptr::null_mut;
    let path = CString::new(set.to_str().unwrap()).unwrap();
    let mut model = null_mut();
    assert_eq!(
        unsafe { primo_model_load(path.as_ptr(), &mut model) },
        PrimoStatus::Ok
    );
    let mut p = std::mem::MaybeUninit::<PrimoCrowdParams>::uninit();
    unsafe { primo_crowd_params_default(p.as_mut_ptr()) };
    let mut p = unsafe { p.assume_init() };
    p.characters = 3;
    let models = [model as *const PrimoModel];
    let mut crowd = null_mut();
    assert_eq!(
        unsafe { primo_crowd_new(models.as_ptr(), 1, &p, &mut crowd) },
        PrimoStatus::Ok
    );
    assert_eq!(unsafe { primo_crowd_behaviour_count(crowd) }, 2);
    let name = |k: usize| {
        let mut needed = 0usize;
        assert_eq!(
            unsafe { primo_crowd_behaviour_name(crowd, k, null_mut(), 0, &mut needed) },
            PrimoStatus::Ok
        );
        let mut buf = vec![0 as c_char; needed + 1];
        assert_eq!(
            unsafe {
                primo_crowd_behaviour_name(crowd, k, buf.as_mut_ptr(), buf.len(), null_mut())
            },
            PrimoStatus::Ok
        );
        unsafe { CStr::from_ptr(buf.as_ptr()) }
            .to_string_lossy()
            .into_owned()
    };
    assert_eq!((name(0).as_str(), name(1).as_str()), ("raise", "wave"));
    assert_eq!(
        unsafe { primo_crowd_behaviour_name(crowd, 2, null_mut(), 0, null_mut()) },
        PrimoStatus::InvalidArgument
    );
    let wave = CString::new("wave").unwrap();
    assert_eq!(
        unsafe { primo_crowd_command(crowd, 0, wave.as_ptr()) },
        PrimoStatus::Ok
    );
    let mut d = std::mem::MaybeUninit::<PrimoCharacterDesc>::uninit();
    unsafe { primo_character_desc_default(d.as_mut_ptr()) };
    let mut d = unsafe { d.assume_init() };
    d.z_m = -3.0;
    d.behaviour = wave.as_ptr();
    let mut id = 0u64;
    assert_eq!(
        unsafe { primo_crowd_add_character(crowd, &d, &mut id) },
        PrimoStatus::Ok
    );
    for _ in 0..60 {
        assert_eq!(
            unsafe { primo_crowd_step(crowd, 1.0 / 60.0) },
            PrimoStatus::Ok
        );
    }
    unsafe { primo_crowd_free(crowd) };
    unsafe { primo_model_free(model) };
}

#[test]
fn a_character_set_holds_them() {
    let Some(fixture) = behaviours() else {
        return;
    };
    let dir = common::TempDir::new("set");
    let tmp = dir.0.as_path();
    let (raise, wave, set) = (&fixture.raise, &fixture.wave, &fixture.set);
    let v = &fixture.set_train;
    assert_eq!(v["kind"], "character_set", "{v}");
    let listed = json_of(&["inspect-model", set.to_str().unwrap(), "--json"]);
    assert_eq!(listed["kind"], "character_set");
    assert_eq!(listed["format_version"], 7);
    let b = listed["behaviours"].as_array().unwrap();
    let kinds: Vec<(&str, &str)> = b
        .iter()
        .map(|b| (b["name"].as_str().unwrap(), b["kind"].as_str().unwrap()))
        .collect();
    assert_eq!(
        kinds,
        [
            ("walk", "periodic"),
            ("raise", "once"),
            ("wave", "enter_loop_leave")
        ]
    );
    assert_eq!(b[0]["stands"], true);
    assert!(b[0]["period_secs"].as_f64().unwrap() > 0.8 && b[0]["duration_secs"].is_null());
    assert!(b[1]["period_secs"].is_null() && b[1]["duration_secs"].as_f64().unwrap() > 1.0);
    assert!(
        b[2]["loop_cycles"].as_u64().unwrap() >= 2 && b[2]["enter_secs"].as_f64().unwrap() > 0.2
    );
    for x in b {
        assert!(x["vaf_primitive"].as_f64().unwrap() >= 0.9, "{x}");
    }
    assert_eq!(
        v["behaviours"],
        listed["behaviours"]
            .clone()
            .as_array()
            .unwrap()
            .iter()
            .zip(v["behaviours"].as_array().unwrap())
            .map(|(l, t)| {
                let mut l = l.clone();
                l["files"] = t["files"].clone();
                l
            })
            .collect::<serde_json::Value>()
    );
    // The set's behaviours play as the models they were made from, by --behaviour or FILE#NAME.
    let play = |model: &str, extra: &[&str], out: &str| {
        let clip = tmp.join(out);
        let mut args = vec!["play", model, "-o", clip.to_str().unwrap()];
        args.extend_from_slice(extra);
        common::assert_success(&primo(&args), &format!("{args:?}"));
        std::fs::read(&clip).unwrap()
    };
    let s = set.to_str().unwrap();
    assert_eq!(
        play(s, &["--behaviour", "wave"], "a.bvh"),
        play(wave.to_str().unwrap(), &[], "b.bvh")
    );
    assert_eq!(
        play(&format!("{s}#raise"), &[], "c.bvh"),
        play(raise.to_str().unwrap(), &[], "d.bvh")
    );
    // A crowd walks the set's first gait.
    let sim = primo(&[
        "simulate",
        s,
        "--characters",
        "2",
        "--seconds",
        "1",
        "--out",
        tmp.join("sim").to_str().unwrap(),
    ]);
    common::assert_success(&sim, "simulate a character set");
    let bad = primo(&[
        "play",
        s,
        "--behaviour",
        "run",
        "-o",
        tmp.join("e.bvh").to_str().unwrap(),
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&bad.stderr)
            .contains("`run` is not in the set; it holds walk, raise, wave")
    );
    // Another skeleton is refused by name, before anything is written.
    let other = tmp.join("other.primo.json");
    let sample = common::repo_root().join("data/sample_walk.primo.json");
    let bad = primo(&[
        "train",
        "--behaviour",
        &format!("raise={}", raise.display()),
        "--behaviour",
        &format!("walk={}", sample.display()),
        "-o",
        other.to_str().unwrap(),
    ]);
    assert_eq!(bad.status.code(), Some(2));
    let e = String::from_utf8_lossy(&bad.stderr);
    assert!(e.contains("behaviours[1] (walk).model.skeleton"), "{e}");
    assert!(!other.exists());
}

/// The set's wave over its walk, against the wave model played alone.
#[test]
fn a_set_waves_while_walking() {
    let Some(b) = behaviours() else {
        return;
    };
    let dir = common::TempDir::new("wave-walk");
    let clip = dir.0.join("b.bvh");
    common::assert_success(
        &primo(&[
            "play",
            b.wave.to_str().unwrap(),
            "-o",
            clip.to_str().unwrap(),
        ]),
        "play the wave",
    );
    wave_while_walking(&dir.0, b.set.to_str().unwrap(), &clip);
}

#[test]
fn the_c_api_commands_a_sets_behaviours() {
    let Some(b) = behaviours() else {
        return;
    };
    the_c_api_lists_and_commands_the_sets_behaviours(&b.set);
}

#[test]
fn a_sets_behaviours_play_in_sequence() {
    let Some(b) = behaviours() else {
        return;
    };
    let dir = common::TempDir::new("sequence");
    behaviours_in_sequence(&dir.0, b.set.to_str().unwrap());
}

#[test]
fn a_sets_gestures_play_in_a_crowd() {
    let Some(b) = behaviours() else {
        return;
    };
    let dir = common::TempDir::new("crowd-gestures");
    gestures_in_a_crowd(&dir.0, b.set.to_str().unwrap());
}

#[test]
fn train_rejects_bad_input_without_writing() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let tmp = common::TempDir::new("cli");
    let out = tmp.0.join("m.primo.json");
    let o = out.to_str().unwrap();
    // A clip with no period (the kick) is no error any more: it trains as a move played once
    // (a_move_with_no_period_trains_once_and_plays_alone).
    let walk = dir.join("cmu_02_02_walk_daz.bvh");
    let bad = tmp.0.join("bad.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT x\n{\n").unwrap();
    for (args, needle) in [
        (
            vec!["train", walk.to_str().unwrap(), "-o", o, "--feet", "lFoot"],
            "--feet",
        ),
        (
            vec![
                "train",
                walk.to_str().unwrap(),
                "-o",
                o,
                "--feet",
                "lFoot,hoof",
            ],
            "hoof",
        ),
        (
            vec![
                "train",
                walk.to_str().unwrap(),
                "-o",
                o,
                "--start",
                "0.5",
                "--end",
                "1.0",
            ],
            "cycle",
        ),
        (
            vec!["train", walk.to_str().unwrap(), "-o", o, "--sources", "0"],
            "--sources",
        ),
        (
            vec!["train", walk.to_str().unwrap(), "-o", o, "--min-vaf", "1.5"],
            "--min-vaf",
        ),
        (
            vec![
                "train",
                walk.to_str().unwrap(),
                "-o",
                o,
                "--min-vaf",
                "0.99",
            ],
            "quality gate",
        ),
        (vec!["train", bad.to_str().unwrap(), "-o", o], "bad.bvh"),
    ] {
        let r = primo(&args);
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} wrote a model");
    }
    assert_eq!(
        std::fs::read_dir(&tmp.0).unwrap().count(),
        1,
        "no temporary files left"
    );
}

#[test]
fn simulate_scenarios_write_bvh_and_phases() {
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let tmp = common::TempDir::new("cli");
    let model = tmp.0.join("walk.primo.json");
    json_of(&[
        "train",
        dir.join("bandai2_walk_normal_001.bvh").to_str().unwrap(),
        "-o",
        model.to_str().unwrap(),
        "--json",
    ]);
    let m = model.to_str().unwrap();
    let out = tmp.0.join("movie7");
    let v = json_of(&[
        "simulate",
        m,
        "--scenario",
        "movie7",
        "--seconds",
        "10",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["characters"], 5);
    let files = v["files"].as_array().unwrap();
    assert_eq!(files.len(), 6);
    assert!(
        v["final_dispersion"].as_f64().unwrap() < 0.01,
        "leader with alpha = 1 synchronises: {v}"
    );
    let csv = std::fs::read_to_string(out.join("phases.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "time_secs,phase_0,phase_1,phase_2,phase_3,phase_4,dispersion"
    );
    assert_eq!(csv.lines().count(), 1 + 601);
    for i in 0..5 {
        let bvh = primo_bvh_like_inspect(&out.join(format!("character_{i:03}.bvh")));
        assert_eq!(bvh["frames"], 601);
    }
    // movie6 (alpha = 0, k = 0.01) stays unsynchronised over the same time.
    let out6 = tmp.0.join("movie6");
    let v6 = json_of(&[
        "simulate",
        m,
        "--scenario",
        "movie6",
        "--seconds",
        "10",
        "--out",
        out6.to_str().unwrap(),
        "--json",
    ]);
    assert!(v6["final_dispersion"].as_f64().unwrap() > 0.1, "{v6}");
    // Re-running into the same directory replaces it; a foreign directory is refused.
    json_of(&[
        "simulate",
        m,
        "--scenario",
        "movie1",
        "--seconds",
        "2",
        "--out",
        out6.to_str().unwrap(),
        "--json",
    ]);
    let foreign = tmp.0.join("mine");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "keep me").unwrap();
    let r = primo(&["simulate", m, "--out", foreign.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2));
    assert_eq!(
        std::fs::read_to_string(foreign.join("notes.txt")).unwrap(),
        "keep me"
    );
}

/// The example events file under data/ (README "Events") parses, has every action, and
/// drives the command its comment gives.
#[test]
fn events_example_parses_and_runs() {
    use primo_dynamics::EventKind;
    let path = common::repo_root().join("data/events_example.txt");
    let text = std::fs::read_to_string(&path).unwrap();
    let events = primo_dynamics::parse_events(&text, 5).unwrap();
    assert_eq!(events.len(), 10);
    let has = |f: &dyn Fn(&EventKind) -> bool| events.iter().any(|e| f(&e.kind));
    assert!(has(&|k| matches!(k, EventKind::Coupling(false))));
    assert!(has(&|k| matches!(k, EventKind::Coupling(true))));
    assert!(has(&|k| matches!(k, EventKind::SetK(v) if *v == 0.5)));
    assert!(has(&|k| matches!(k, EventKind::SetAlpha(v) if *v == 1.0)));
    assert!(has(&|k| matches!(
        k,
        EventKind::SetState { oscillator: 1, .. }
    )));
    assert!(has(&|k| matches!(
        k,
        EventKind::SetOmega {
            oscillator: None,
            ..
        }
    )));
    assert!(has(&|k| matches!(
        k,
        EventKind::SetOmega {
            oscillator: Some(3),
            ..
        }
    )));
    let perturbs: Vec<(usize, f64, f64)> = events
        .iter()
        .filter_map(|e| match e.kind {
            EventKind::PerturbPhase {
                oscillator,
                angle_rad,
                duration_secs,
            } => Some((oscillator, angle_rad, duration_secs)),
            _ => None,
        })
        .collect();
    assert_eq!(perturbs.len(), 3);
    assert_eq!(perturbs[0].0, 0);
    assert!((perturbs[0].1 - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    assert_eq!(perturbs[0].2, 0.5, "the documented default spread");
    assert_eq!(
        (perturbs[1].0, perturbs[1].1, perturbs[1].2),
        (4, -1.0, 2.0)
    );
    assert_eq!(perturbs[2].2, 0.0);
    // Every time lies inside the run the comment suggests (--seconds 30).
    assert!(events.iter().all(|e| e.time_secs < 30.0));
    let tmp = common::TempDir::new("cli");
    let out = tmp.0.join("events");
    let model = common::repo_root().join("data/sample_walk.primo.json");
    let run = primo(&[
        "simulate",
        model.to_str().unwrap(),
        "--characters",
        "5",
        "--k",
        "0.2",
        "--leader-alpha",
        "0.25",
        "--seconds",
        "30",
        "--fps",
        "10",
        "--events",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    common::assert_success(&run, "simulate with data/events_example.txt");
    assert!(out.join("phases.csv").is_file());
    // The documentation names the format where a user looks: `--help` lists the actions.
    let help = primo(&["simulate", "--help"]);
    let help = String::from_utf8_lossy(&help.stdout);
    for action in [
        "coupling on|off",
        "perturb",
        "omega",
        "state",
        "events_example.txt",
    ] {
        assert!(help.contains(action), "--help lacks {action}: {help}");
    }
}

/// `simulate`'s summary counts in words (`1 member`, `1 character`, `1 BVH file`) and names
/// the graph kind.
#[test]
fn simulate_summary_counts_in_words() {
    let tmp = common::TempDir::new("cli");
    let out = tmp.0.join("one");
    let model = common::repo_root().join("data/sample_walk.primo.json");
    let run = primo(&[
        "simulate",
        model.to_str().unwrap(),
        "--characters",
        "1",
        "--seconds",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    common::assert_success(&run, "simulate --characters 1");
    let text = String::from_utf8_lossy(&run.stdout);
    for words in ["1 member,", "1 character,", "all graph", "1 BVH file "] {
        assert!(text.contains(words), "{words}: {text}");
    }
    for wrong in ["1 members", "1 characters", "1 BVH files"] {
        assert!(!text.contains(wrong), "{wrong}: {text}");
    }
}

#[test]
fn simulate_rejects_bad_input_without_output() {
    let tmp = common::TempDir::new("cli");
    let golden = common::repo_root().join("tests/golden/model_v1.primo.json");
    let g = golden.to_str().unwrap();
    let out = tmp.0.join("o");
    let o = out.to_str().unwrap();
    let ev = tmp.0.join("events.txt");
    std::fs::write(&ev, "1 coupling on\n2 perturb 9 0.5\n").unwrap();
    let bad_model = tmp.0.join("bad.primo.json");
    std::fs::write(
        &bad_model,
        std::fs::read_to_string(&golden)
            .unwrap()
            .replace("\"format_version\": 1", "\"format_version\": 3"),
    )
    .unwrap();
    for (args, needle) in [
        (
            vec!["simulate", g, "--characters", "0", "--out", o],
            "--characters",
        ),
        (
            vec!["simulate", g, "--characters", "-3", "--out", o],
            "--characters",
        ),
        (
            vec![
                "simulate",
                g,
                "--graph",
                "ring",
                "--characters",
                "2",
                "--out",
                o,
            ],
            "ring",
        ),
        (vec!["simulate", g, "--k", "nan", "--out", o], "--k"),
        (
            vec!["simulate", g, "--events", ev.to_str().unwrap(), "--out", o],
            "line 2",
        ),
        (
            vec!["simulate", g, "--scenario", "movie10", "--out", o],
            "movie10",
        ),
        (
            vec!["simulate", bad_model.to_str().unwrap(), "--out", o],
            "format_version 3",
        ),
        (vec!["simulate", g, "--fps", "0", "--out", o], "--fps"),
    ] {
        let r = primo(&args);
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} left output");
    }
    let v = json_of(&[
        "bench",
        "--model",
        g,
        "--characters",
        "50",
        "--seconds",
        "0.5",
        "--json",
    ]);
    assert!(v["character_frames_per_sec"].as_f64().unwrap() > 0.0);
    // Without --model: the bundled sample model.
    let v = json_of(&["bench", "--characters", "20", "--seconds", "0.2", "--json"]);
    assert!(v["character_frames_per_sec"].as_f64().unwrap() > 0.0);
    assert_eq!(v["joints"], 18, "{v}");
    assert!(v["model"].as_str().unwrap().contains("bundled"), "{v}");
    assert_eq!(v["in_step"], false, "{v}");
    let v = json_of(&[
        "bench",
        "--characters",
        "20",
        "--seconds",
        "0.2",
        "--in-step",
        "--json",
    ]);
    assert!(v["character_frames_per_sec"].as_f64().unwrap() > 0.0);
    assert_eq!(v["in_step"], true, "{v}");
    // A scenario places and phases its own characters.
    let r = primo(&["bench", "--in-step", "--scenario", "circle"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--in-step"));
}

#[test]
fn bundled_sample_regenerates_byte_for_byte_and_trains_well() {
    let tmp = common::TempDir::new("cli");
    let fresh = tmp.0.join("walk.bvh");
    let out = primo(&[
        "synth",
        "walk",
        "--seed",
        "1",
        "-o",
        fresh.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let committed = common::repo_root().join("data/sample_walk.bvh");
    assert!(
        std::fs::read(&fresh).unwrap() == std::fs::read(&committed).unwrap(),
        "data/sample_walk.bvh differs from `primo synth walk --seed 1` output"
    );
    // The same quality bars as the real walks.
    let model = tmp.0.join("m.primo.json");
    let v = json_of(&[
        "train",
        committed.to_str().unwrap(),
        "-o",
        model.to_str().unwrap(),
        "--json",
    ]);
    assert!(v["vaf_primitive"].as_f64().unwrap() >= 0.94, "{v}");
    assert!(v["rms_error_deg"].as_f64().unwrap() <= 3.0, "{v}");
    // The bundled model (what `primo bench` plays without --model) is this training's output.
    assert!(
        std::fs::read(&model).unwrap()
            == std::fs::read(common::repo_root().join("data/sample_walk.primo.json")).unwrap(),
        "data/sample_walk.primo.json differs from `primo train data/sample_walk.bvh` output; \
         regenerate it with `primo train data/sample_walk.bvh -o data/sample_walk.primo.json`"
    );
    assert!(
        (v["period_secs"].as_f64().unwrap() - 1.1).abs() < 0.03,
        "{v}"
    );
    assert_eq!(v["feet"], serde_json::json!(["LeftAnkle", "RightAnkle"]));
}

/// `demo`'s refusals name only what `demo` accepts: a clip without a period gets `--bvh`
/// advice (not train's --start/--end/--period), a directory primo did not write gets `--out`.
#[test]
fn demo_refusals_name_its_own_flags() {
    let tmp = common::TempDir::new("cli");
    let mine = tmp.0.join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "keep").unwrap();
    let out = primo(&["demo", "--out", mine.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--out") && !err.contains("primo simulate"),
        "{err}"
    );
    assert!(mine.join("notes.txt").is_file());
    let Some(dir) = common::mocap_dir() else {
        return;
    };
    let kick = dir.join("cmu_10_01_kick_crlf.bvh");
    let out = primo(&[
        "demo",
        "--bvh",
        kick.to_str().unwrap(),
        "--out",
        tmp.0.join("d").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no clear period") && err.contains("--bvh"),
        "{err}"
    );
    for flag in ["--start", "--end", "--period", "--mode"] {
        assert!(!err.contains(flag), "demo does not take {flag}: {err}");
    }
    assert!(!tmp.0.join("d").exists());
}

#[test]
fn demo_writes_models_motion_figures_and_report() {
    let tmp = common::TempDir::new("cli");
    let out_dir = tmp.0.join("demo");
    let stdout = common::run_demo(&out_dir);
    assert!(stdout.contains("report.md"));
    for f in [
        "model.primo.json",
        "report.md",
        "dispersion.svg",
        "sources.svg",
        "stability.svg",
        "index.html",
        "movie1_phases.csv",
        "movie9_character_004.bvh",
        "movie8.glb",
    ] {
        assert!(out_dir.join(f).is_file(), "{f}");
    }
    let report = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert_eq!(report.matches("| movie").count(), 9);
    assert!(!report.contains("-0.000"), "{report}");
    let bvh = primo_bvh_like_inspect(&out_dir.join("movie7_character_000.bvh"));
    assert_eq!(bvh["frames"], 91);
    assert_eq!(bvh["joints"], 18);
}

/// Without `--seconds`, every navigation scenario lasts long enough for its goals with every
/// walk primo ships or the shared set has (the bundled sample and the seven Bandai walk
/// styles): all goals reached at the default duration (follow-path ran out at the old 20 s).
#[test]
fn navigation_scenarios_last_long_enough_by_default() {
    let tmp = common::TempDir::new("cli");
    let mut models = vec![common::repo_root().join("data/sample_walk.primo.json")];
    if let Some(dir) = common::styles_dir() {
        for style in common::WALK_STYLES {
            let model = tmp.0.join(format!("{style}.primo.json"));
            let clip = dir.join(format!("bandai2_walk_{style}_001.bvh"));
            common::assert_success(
                &primo(&[
                    "train",
                    clip.to_str().unwrap(),
                    "-o",
                    model.to_str().unwrap(),
                ]),
                "train",
            );
            models.push(model);
        }
    }
    for model in &models {
        for scenario in ["circle", "crossing", "follow-path"] {
            let out = tmp.0.join(format!("{scenario}-run"));
            let v = json_of(&[
                "simulate",
                model.to_str().unwrap(),
                "--scenario",
                scenario,
                "--fps",
                "10",
                "--out",
                out.to_str().unwrap(),
                "--json",
            ]);
            eprintln!(
                "{} {scenario}: {} s, {} of {} goals",
                model.display(),
                v["seconds"],
                v["goals_reached"],
                v["goals"]
            );
            assert!(v["goals"].as_u64().unwrap() > 0, "{v}");
            assert_eq!(
                v["goals_reached"],
                v["goals"],
                "{}: {scenario}",
                model.display()
            );
            std::fs::remove_dir_all(&out).unwrap();
        }
    }
}

#[test]
fn simulate_navigation_scenarios_and_paths_files() {
    let tmp = common::TempDir::new("cli");
    let sample = common::repo_root().join("data/sample_walk.primo.json");
    let m = sample.to_str().unwrap();
    // The circle: every character reaches the antipodal point without walking through another.
    let out = tmp.0.join("circle");
    let v = json_of(&[
        "simulate",
        m,
        "--scenario",
        "circle",
        "--characters",
        "8",
        "--seconds",
        "25",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["scenario"], "circle");
    assert_eq!(v["characters"], 8);
    assert_eq!(v["goals"], 8, "{v}");
    assert_eq!(v["goals_reached"], 8, "{v}");
    // The sample is in centimetres: the default radius is 0.3 m.
    assert_eq!(v["radius"], 30.0, "{v}");
    assert!(v["min_distance"].as_f64().unwrap() >= 0.95 * 60.0, "{v}");
    assert_eq!(v["files"].as_array().unwrap().len(), 9);
    // --radius is reported as given.
    let v = json_of(&[
        "simulate",
        m,
        "--scenario",
        "crossing",
        "--characters",
        "8",
        "--seconds",
        "4",
        "--radius",
        "40",
        "--out",
        tmp.0.join("crossing").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["radius"], 40.0, "{v}");
    assert_eq!(v["goals"], 8, "{v}");

    // A paths file: two characters sent to goals, one following.
    let paths = tmp.0.join("paths.json");
    std::fs::write(
        &paths,
        r#"{"format": "primo-paths", "version": 1, "characters": [
            {"start": [0, 0], "waypoints": [[0, 300], [200, 500]]},
            {"start": [300, 0], "heading_deg": 0, "waypoints": [[300, 400]], "speed_scale": 1.1},
            {"start": [-100, -150], "follow": {"leader": 0, "offset": [-100, -150]}}]}"#,
    )
    .unwrap();
    let out = tmp.0.join("paths");
    let v = json_of(&[
        "simulate",
        m,
        "--paths",
        paths.to_str().unwrap(),
        "--seconds",
        "12",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["characters"], 3, "{v}");
    assert_eq!(v["goals"], 2, "{v}");
    assert_eq!(v["goals_reached"], 2, "{v}");
    for i in 0..3 {
        assert!(out.join(format!("character_{i:03}.bvh")).exists());
    }

    // Bad paths files: the error names the character and the field, nothing is written.
    let bad = tmp.0.join("bad.json");
    let o = tmp.0.join("never");
    for (text, needles) in [
        (
            r#"{"characters": [{"start": [0, 0]}, {"start": [300, 0], "sped": 1}]}"#,
            &["character 1", "sped", "unknown key"][..],
        ),
        (
            r#"{"characters": [{"start": [0, 0]}, {"start": [300, NaN]}]}"#,
            &["character 1", "start", "not finite"][..],
        ),
        (
            r#"{"characters": [{"start": [0, 0], "waypoints": [[1, Infinity]]}]}"#,
            &["character 0", "waypoints", "not finite"][..],
        ),
        (
            r#"{"characters": [{"start": [0, 0]}, {"heading_deg": 90}]}"#,
            &["character 1", "start", "missing"][..],
        ),
        (
            r#"{"characters": [{"start": [0, 0]}, {"start": [10, 0]}]}"#,
            &["character 1", "start"][..],
        ),
        (
            r#"{"characters": [{"start": [0, 0], "speed": 1000}]}"#,
            &["character 0", "speed"][..],
        ),
        (
            r#"{"characters": [{"start": [0, 0], "speed_scale": 1.5}]}"#,
            &["character 0: speed_scale: 1.5 is outside 0.75 to 1.25"][..],
        ),
        (
            r#"{"characters": [{"start": [0, 0], "follow": {"leader": 0}}]}"#,
            &["character 0", "follow"][..],
        ),
        (
            r#"{"characters": [{"start": [0, 0]}], "radiuss": 3}"#,
            &["radiuss"][..],
        ),
        (
            r#"{"characters": [{"start": [0, 0]}"#,
            &["bad.json", "line 1"][..],
        ),
    ] {
        std::fs::write(&bad, text).unwrap();
        let r = primo(&[
            "simulate",
            m,
            "--paths",
            bad.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{text}: {err}");
        for n in needles {
            assert!(err.contains(n), "{text}: `{n}` not in {err}");
        }
        assert!(!err.contains("panicked"), "{err}");
        assert!(!o.exists(), "{text} left output");
    }
    // Flags that a paths file or a navigation scenario decides are refused, named.
    for (args, needle) in [
        (
            vec![
                "simulate",
                m,
                "--paths",
                paths.to_str().unwrap(),
                "--characters",
                "3",
            ],
            "--characters",
        ),
        (
            vec!["simulate", m, "--scenario", "circle", "--radius=-1"],
            "--radius",
        ),
        (
            vec!["simulate", m, "--scenario", "movie1", "--radius", "30"],
            "--radius",
        ),
    ] {
        let r = primo(&[&args[..], &["--out", o.to_str().unwrap()]].concat());
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!o.exists());
    }
}
