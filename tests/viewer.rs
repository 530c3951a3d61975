//! The demo's index.html in headless Chromium (Debian's `chromium`, driven by playwright-core
//! from tools/browser-check; .ci/run installs both): it loads offline from file:// with no
//! console errors and no requests, draws bodies (thick silhouettes, not the stick lines of
//! the 2-D fallback) that move, runs the crowd live with the same k_min as `primo stability`
//! and decay rates within 10 % of `primo sync-rate`, perturbs characters, draws style labels,
//! goals and paths, opens a model file, shows the style mix of each character of a model of
//! several styles live through a morph and sets one from the controls, replays the paper's
//! scenarios and runs 1000 characters. Skipped with a reason when Chromium or the Node package is missing, except
//! under CI.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_test_support as common;

use std::path::{Path, PathBuf};

/// RGB pixels and size of a PNG.
fn rgb(path: &Path) -> (Vec<u8>, usize, usize) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    let stride = match info.color_type {
        png::ColorType::Rgba => 4,
        png::ColorType::Rgb => 3,
        other => panic!("unexpected PNG colour type {other:?}"),
    };
    let px = buf
        .chunks(stride)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    (px, info.width as usize, info.height as usize)
}

/// Character pixels (below the toolbar): saturated colours; the floor, its grid and the
/// contact shadows are greys.
fn body_mask(img: &(Vec<u8>, usize, usize)) -> Vec<bool> {
    let (px, w, h) = img;
    (0..w * h)
        .map(|i| {
            let y = i / w;
            let p = &px[3 * i..3 * i + 3];
            let (hi, lo) = (*p.iter().max().unwrap(), *p.iter().min().unwrap());
            y >= 92 && hi - lo > 30
        })
        .collect()
}

/// How thick a silhouette is: the share of its pixels that survive an erosion by 2 pixels
/// (a 5x5 square). Lines 3 pixels wide vanish; shaded capsules mostly stay.
fn thickness(mask: &[bool], w: usize, h: usize) -> (usize, f64) {
    let area = mask.iter().filter(|m| **m).count();
    let mut kept = 0;
    for y in 2..h - 2 {
        for x in 2..w - 2 {
            if (0..25).all(|k| mask[(y + k / 5 - 2) * w + x + k % 5 - 2]) {
                kept += 1;
            }
        }
    }
    (area, kept as f64 / area.max(1) as f64)
}

/// Pixels where either picture shows a character and the two differ.
fn changed(a: &Path, b: &Path) -> usize {
    let (ia, ib) = (rgb(a), rgb(b));
    let (ma, mb) = (body_mask(&ia), body_mask(&ib));
    (0..ma.len())
        .filter(|&i| {
            (ma[i] || mb[i])
                && (0..3).any(|c| (ia.0[3 * i + c] as i32 - ib.0[3 * i + c] as i32).abs() > 40)
        })
        .count()
}

fn overlaps(a: &[f64], b: &[f64]) -> bool {
    a[0] < b[0] + b[2] && b[0] < a[0] + a[2] && a[1] < b[1] + b[3] && b[1] < a[1] + a[3]
}

fn boxes(v: &serde_json::Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|t| {
            t["box"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn json_of(args: &[&str]) -> serde_json::Value {
    let out = common::primo(args);
    common::assert_success(&out, &args.join(" "));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The browser tool, or `None` with a reason (under CI a missing tool fails).
fn browser_tool() -> Option<PathBuf> {
    if !common::chromium_available() {
        return None;
    }
    common::node_tool("browser-check", "playwright-core")
}

#[test]
fn viewer_runs_the_crowd_live_in_headless_chromium() {
    let Some(tool) = browser_tool() else {
        return;
    };
    let tmp = common::TempDir::new("viewer");
    let demo = tmp.0.join("demo");
    assert!(common::run_demo(&demo).contains("index.html"));
    let page = demo.join("index.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(
        !html.contains("src=\"http") && !html.contains("import "),
        "the page loads nothing"
    );
    // A model of two styles from the demo's: `normal` (it) and `slow` (its frequency times
    // 0.75, every mean 0.05 rad off), sharing the skeleton and sources.
    let normal = primo_model::ModelFile::from_json(
        &std::fs::read_to_string(demo.join("model.primo.json")).unwrap(),
    )
    .unwrap();
    let mut slow = normal.clone();
    slow.omega_rad_per_sec *= 0.75;
    slow.period_secs /= 0.75;
    for c in &mut slow.channels {
        c.mean_rad += 0.05;
    }
    let styles = tmp.0.join("two_styles.primo.json");
    std::fs::write(
        &styles,
        primo_model::ModelFile::from_styles(
            &[normal.clone(), slow],
            &["normal".into(), "slow".into()],
        )
        .unwrap()
        .to_json(),
    )
    .unwrap();
    // A character set of the demo's walk and a move played once on its skeleton (the walk's
    // first 90 % of a cycle, enough to drive the page's behaviour buttons).
    let mut swing = normal.clone();
    swing.kind = primo_model::MotionKind::Once;
    swing.format_version = primo_model::FORMAT_VERSION_ONCE;
    swing.duration_secs = Some(0.9 * swing.period_secs);
    let set = tmp.0.join("set.primo.json");
    std::fs::write(
        &set,
        primo_model::CharacterSet::new(
            "test",
            vec![
                primo_model::Behaviour {
                    name: "walk".into(),
                    model: normal.clone(),
                },
                primo_model::Behaviour {
                    name: "swing".into(),
                    model: swing,
                },
            ],
        )
        .unwrap()
        .to_json(),
    )
    .unwrap();
    let shots = tmp.0.join("shots");
    std::fs::create_dir_all(&shots).unwrap();
    let run = common::node(
        &tool,
        "viewer.mjs",
        &[
            page.display().to_string(),
            shots.display().to_string(),
            demo.join("model.primo.json").display().to_string(),
            styles.display().to_string(),
            set.display().to_string(),
        ],
    );
    common::assert_success(&run, "viewer.mjs");
    let r: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    eprintln!("{}", serde_json::to_string(&r).unwrap());
    // Offline, no errors, WebGL (software rendering here).
    assert_eq!(r["requests"], serde_json::json!([]), "requests");
    assert_eq!(r["errors"], serde_json::json!([]), "console or page errors");
    assert_eq!(r["renderer"], "webgl");

    // Bodies: thick silhouettes, where the 2-D fallback draws lines.
    let body = rgb(&shots.join("body.png"));
    let (area, thick) = thickness(&body_mask(&body), body.1, body.2);
    let sticks = rgb(&shots.join("sticks.png"));
    let (stick_area, stick_thick) = thickness(&body_mask(&sticks), sticks.1, sticks.2);
    eprintln!(
        "silhouettes: bodies {area} px, {:.0} % left after a 2 px erosion; sticks {stick_area} px, {:.0} %",
        100.0 * thick,
        100.0 * stick_thick
    );
    assert!(area > 20_000, "the close-up shows a body: {area} px");
    assert!(thick > 0.6, "bodies are thick: {thick}");
    assert!(
        stick_area > 500 && stick_thick < 0.2,
        "the stick figures are lines: {stick_thick}"
    );
    assert_eq!(r["fallback_renderer"], "2d");
    assert_eq!(r["fallback_errors"], serde_json::json!([]));

    // They move: live, and in the replay of movie7.
    let live = changed(&shots.join("live_a.png"), &shots.join("live_b.png"));
    let replay = changed(&shots.join("replay_a.png"), &shots.join("replay_b.png"));
    eprintln!("pixels changed: live over 1 s {live}, replay between 1 s and 4 s {replay}");
    assert!(
        live > 2000 && replay > 2000,
        "characters moved: {live}, {replay}"
    );

    // The feet stand on the floor: the foot capsules are lifted off their joints (which are
    // inside the foot), so no drawn body sinks more than 0.5 cm below it (before: 4 cm).
    let lowest = r["lowest"].as_f64().unwrap();
    eprintln!(
        "lowest drawn point over two cycles: {:.2} cm",
        100.0 * lowest
    );
    assert!(
        (-0.005..0.05).contains(&lowest),
        "lowest drawn point {lowest} m"
    );

    // The panel's k_min is primo stability's, and so is lambda_2.
    let st = json_of(&["stability", "--graph", "all", "--n", "5", "--json"]);
    assert_eq!(r["panel"]["k_min"].as_f64(), st["k_min"].as_f64());
    assert_eq!(r["panel"]["lambda2"].as_f64(), st["lambda2"].as_f64());
    assert_eq!(r["panel"]["contracting"], true);

    // Decay rates in the page within 10 % of primo sync-rate's for the same set-up.
    let rates = r["rates"].as_array().unwrap();
    assert_eq!(rates.len(), 2);
    for m in rates {
        let k = m["k"].as_f64().unwrap();
        let page_rate = m["rate"].as_f64().unwrap();
        let cli = json_of(&[
            "sync-rate",
            "--graph",
            "all",
            "--n",
            "5",
            "--k",
            &k.to_string(),
            "--json",
        ]);
        let cli_rate = cli["rate_per_sec"].as_f64().unwrap();
        eprintln!(
            "k = {} k_min: page {page_rate:.4} /s, sync-rate {cli_rate:.4} /s",
            m["factor"]
        );
        assert!(
            (page_rate - cli_rate).abs() <= 0.1 * cli_rate,
            "k = {k}: the page measured {page_rate}, sync-rate {cli_rate}"
        );
        assert!(
            m["shown"]
                .as_str()
                .unwrap()
                .contains(&format!("{page_rate:.3} /s"))
        );
    }

    // The dispersion plot: a log axis with labelled decades, no label over another.
    let plot = &r["plot"];
    let y = boxes(&plot["yTicks"]);
    let x = boxes(&plot["xTicks"]);
    let title = numbers(&plot["title"]);
    let x_title = numbers(&plot["xTitle"]);
    assert!(y.len() >= 3 && x.len() >= 3, "{plot}");
    let labels: Vec<&str> = plot["yTicks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["label"].as_str().unwrap())
        .collect();
    assert!(
        labels.contains(&"1") && labels.iter().any(|l| l.starts_with("10\u{207b}")),
        "{labels:?}"
    );
    for (i, a) in y.iter().chain(&x).enumerate() {
        assert!(
            !overlaps(a, &title),
            "tick label {i} under the axis title: {plot}"
        );
        assert!(
            !overlaps(a, &x_title),
            "tick label {i} under the time label: {plot}"
        );
        for b in y.iter().chain(&x).skip(i + 1) {
            assert!(!overlaps(a, b), "tick labels overlap: {a:?} {b:?}");
        }
    }

    // A perturbation breaks the synchrony of a synchronised group.
    let (before, after) = (
        r["perturb"]["before"].as_f64().unwrap(),
        r["perturb"]["after"].as_f64().unwrap(),
    );
    assert!(
        before < 1e-6 && after > 0.01,
        "perturbation: {before} -> {after}"
    );
    // Per-character extras: style labels drawn, goals and paths carried.
    assert_eq!(r["labels"], serde_json::json!(["brisk", "elderly"]));
    assert_eq!(numbers(&r["extras"][0]["path"][2]), [3.0, 8.0]);
    assert_eq!(numbers(&r["extras"][0]["goal"]), [3.0, 8.0]);
    assert!(r["extras"][1].get("style").is_none());
    // Navigation: the circle scenario runs live; each character's path (start to the
    // antipodal goal) and goal are drawn, and the way to its waypoint; after 30 s the panel's
    // goals reached and closest approach are primo simulate's for the same set-up.
    let nav = &r["nav"];
    assert_eq!(nav["navigation"]["scenario"], "circle");
    assert_eq!(nav["navigation"]["goals"], 12);
    let chars = nav["characters"].as_array().unwrap();
    assert_eq!(chars.len(), 12);
    for c in chars {
        let (start, goal) = (numbers(&c["path"][0]), numbers(&c["goal"]));
        assert_eq!(numbers(&c["path"][1]), goal);
        assert!((start[0] + goal[0]).abs() < 1e-9 && (start[1] + goal[1]).abs() < 1e-9);
        assert!((goal[0].hypot(goal[1]) - 8.0).abs() < 1e-9, "{c}");
    }
    assert_eq!(
        nav["drawn"],
        serde_json::json!({"paths": 12, "goals": 12, "aims": 12, "visible": true, "draw_calls": 3})
    );
    let drawn = changed(&shots.join("nav_paths.png"), &shots.join("nav_bare.png"));
    eprintln!(
        "navigation: paths and goals cover {drawn} px; after 30 s {}",
        nav["after"]
    );
    assert!(drawn > 1500, "paths and goals are drawn: {drawn} px");
    let sim = json_of(&[
        "simulate",
        demo.join("model.primo.json").to_str().unwrap(),
        "--scenario",
        "circle",
        "--characters",
        "12",
        "--seconds",
        "30",
        "--fps",
        "60",
        "--json",
        "--out",
        tmp.0.join("circle").to_str().unwrap(),
    ]);
    assert_eq!(nav["after"]["goals_reached"], sim["goals_reached"]);
    let metres_per_unit = 0.3 / sim["radius"].as_f64().unwrap();
    let closest = nav["after"]["min_distance_m"].as_f64().unwrap();
    let cli_closest = sim["min_distance"].as_f64().unwrap() * metres_per_unit;
    assert!(
        (closest - cli_closest).abs() < 1e-6,
        "closest approach: page {closest} m, simulate {cli_closest} m"
    );
    // A click on the floor sends the selected character there: the goal is the floor point
    // under the cursor, its arrival is cleared, and 30 s later it stands there.
    let send = &r["send"];
    eprintln!("sent by a click: {send}");
    let goal = numbers(&send["goal"]);
    assert!(
        (goal[0] - 2.0).abs() < 0.05 && (goal[1] - 3.0).abs() < 0.05,
        "{send}"
    );
    assert!(send["arrival"].is_null(), "{send}");
    assert!(
        send["status"].as_str().unwrap().contains("walking to"),
        "{send}"
    );
    assert!(send["after"]["arrival"].as_f64().unwrap() > 30.0, "{send}");
    let pelvis = numbers(&send["after"]["pelvis"]);
    assert!((pelvis[0] - 2.0).hypot(pelvis[1] - 3.0) < 0.6, "{send}");
    // A model opened on the page is loaded and played.
    assert_eq!(r["opened"]["models"], 2);
    assert_eq!(r["opened"]["built"], 1);
    // A character set: its first gait walks, a button per behaviour; a click asks the
    // selected character's arbitration, which starts the move after its latency; the others
    // play nothing.
    let b = &r["behaviours"];
    assert_eq!(b["buttons"], serde_json::json!(["gait", "swing"]), "{b}");
    assert_eq!(b["before"], serde_json::json!([null, null, null]), "{b}");
    assert_eq!(b["after"], serde_json::json!(["swing", null, null]), "{b}");
    assert_eq!(
        b["selected"],
        serde_json::json!(["swing", null, null]),
        "{b}"
    );
    assert!(
        b["state"].as_str().unwrap().starts_with("plays swing"),
        "{b}"
    );
    assert_eq!(b["hidden_without"], true, "{b}");
    assert_eq!(b["stopped"], serde_json::json!([false, true, false]), "{b}");
    assert_eq!(
        b["walked_on"],
        serde_json::json!([false, false, false]),
        "{b}"
    );
    // A model of several styles: the controls appear with its style names; every label is
    // its character's mix: the first style as built, half and half in the middle of a 1 s
    // morph (smoothstep), the target after it; the controls set the selected character's
    // mix at once; an unknown name is refused, naming the styles, and changes nothing.
    let st = &r["styles"];
    eprintln!("styles: {st}");
    assert_eq!(st["controls"], true);
    assert_eq!(st["names"], serde_json::json!(["normal", "slow"]));
    let all = |text: &str| serde_json::json!([text, text, text, text]);
    assert_eq!(st["built"], all("normal"));
    assert_eq!(st["set"]["characters"], 4);
    assert_eq!(st["half"], all("normal 50% \u{b7} slow 50%"));
    // The labels of the four characters standing close together are all drawn, inside the
    // view and not over one another (they were stacked and one cut off at the edge).
    let boxes = &st["halfBoxes"];
    let view = numbers(&boxes["view"]);
    let labels: Vec<Vec<f64>> = boxes["labels"]
        .as_array()
        .unwrap()
        .iter()
        .map(numbers)
        .collect();
    assert_eq!(labels.len(), 4, "{boxes}");
    for (i, a) in labels.iter().enumerate() {
        assert!(
            a[0] >= view[0] && a[1] >= view[1] && a[2] <= view[2] && a[3] <= view[3],
            "label {i} outside the view: {boxes}"
        );
        for b in &labels[..i] {
            let apart = a[2] <= b[0] || b[2] <= a[0] || a[3] <= b[1] || b[3] <= a[1];
            assert!(apart, "labels overlap: {a:?} {b:?}");
        }
    }
    assert_eq!(st["after"], all("slow"));
    assert_eq!(
        st["clicked"],
        serde_json::json!(["slow", "normal 70% \u{b7} slow 30%", "slow", "slow"])
    );
    assert!(
        st["status"].as_str().unwrap().contains("character 1"),
        "{st}"
    );
    let unknown = st["unknown"]["error"].as_str().unwrap();
    assert!(
        unknown.contains("no style `brisk`") && unknown.contains("normal, slow"),
        "{unknown}"
    );
    assert_eq!(st["unchanged"], st["clicked"]);
    // 1000 characters run (the frame rate is a benchmark: BENCHMARKS.md).
    assert_eq!(r["crowd1000"]["characters"], 1000);
}
