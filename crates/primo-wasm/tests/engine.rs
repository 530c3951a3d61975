//! The page's engine, natively: models, crowds, points, stability numbers and measured rates
//! as the exported functions give them to the page.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_dynamics::{Graph, GraphKind, SyncParams, analyse, measure_sync};
use primo_wasm::App;
use serde_json::Value;

fn model_text() -> String {
    std::fs::read_to_string(primo_test_support::repo_root().join("data/sample_walk.primo.json"))
        .unwrap()
}

fn app_with_crowd(setup: &str) -> (App, Value) {
    let mut app = App::default();
    app.load_model(&model_text()).unwrap();
    let info = app.crowd_new(setup).unwrap();
    (app, info)
}

/// The live crowd's measured decay rate is within 10 % of `primo sync-rate`'s (100 trials,
/// 20 s) for all-to-all N = 5 at half and three times k_min.
#[test]
fn live_rates_match_sync_rate() {
    let graph = Graph::standard(GraphKind::AllToAll, 5).unwrap();
    let k_min = analyse(&graph, 1.0, None, None).unwrap().k_min;
    for factor in [0.5, 3.0] {
        let k = factor * k_min;
        let reference = measure_sync(&SyncParams::new(graph.clone(), k))
            .unwrap()
            .fit
            .unwrap()
            .rate_per_sec;
        let mut app = App::default();
        app.load_model(&model_text()).unwrap();
        for seed in 1..=5 {
            app.crowd_new(&format!(
                r#"{{"models":[0],"graph":"all","n":5,"k":{k},"seed":{seed}}}"#
            ))
            .unwrap();
            app.step(1.0 / 60.0, 60 * 40).unwrap();
            let rate = app.rate();
            let live = rate["fit"]["rate_per_sec"].as_f64().unwrap();
            eprintln!(
                "k = {factor} k_min, seed {seed}: live {live:.4} /s, sync-rate {reference:.4} /s, {rate}"
            );
            assert!(
                (live - reference).abs() <= 0.1 * reference,
                "k = {factor} k_min, seed {seed}: live {live} against {reference}"
            );
        }
    }
}

/// Points: every character's joints then End Sites, in metres, standing on the floor, moving.
#[test]
fn points_are_bodies_on_the_floor() {
    let (mut app, info) =
        app_with_crowd(r#"{"models":[0],"graph":"ring","n":4,"k":1,"leader_alpha":2}"#);
    let model = &info["models"][0];
    let points = model["points"].as_u64().unwrap() as usize;
    let chars = info["characters"].as_array().unwrap();
    assert_eq!(chars.len(), 5);
    assert_eq!(chars[4]["leader"], true);
    assert_eq!(chars[0]["leader"], false);
    assert_eq!(chars[3]["offset"].as_u64().unwrap() as usize, 3 * points);
    assert_eq!(app.positions().len(), 5 * points * 3);
    assert_eq!(model["parents"].as_array().unwrap().len(), points);
    assert!(model["capsules"].as_array().unwrap().len() >= 10);
    let before = app.positions().to_vec();
    app.step(1.0 / 60.0, 30).unwrap();
    let after = app.positions();
    assert!(after.iter().all(|v| v.is_finite()));
    let moved = before
        .iter()
        .zip(after)
        .filter(|(a, b)| (*a - *b).abs() > 1e-3)
        .count();
    assert!(
        moved > after.len() / 2,
        "{moved} of {} values moved",
        after.len()
    );
    for c in 0..5 {
        let ys: Vec<f32> = (0..points)
            .map(|p| after[3 * (c * points + p) + 1])
            .collect();
        let (lo, hi) = ys
            .iter()
            .fold((f32::MAX, f32::MIN), |(l, h), y| (l.min(*y), h.max(*y)));
        // Feet on the floor, the head well above it (metres).
        assert!(lo.abs() < 0.05, "character {c}: lowest point {lo} m");
        assert!(hi > 1.2 && hi < 2.5, "character {c}: highest point {hi} m");
    }
    assert_eq!(app.phases().len(), 5);
    assert_eq!(app.history().len(), 2 * 31);
}

/// The panel's numbers are `primo stability`'s: the same analysis, the same keys.
#[test]
fn stability_numbers_are_the_analysis() {
    let mut app = App::default();
    app.load_model(&model_text()).unwrap();
    for (graph, kind, n, k, alpha) in [
        ("all", GraphKind::AllToAll, 5, 0.1, None),
        ("chain", GraphKind::Chain, 7, 2.0, None),
        ("star", GraphKind::Star, 6, 0.5, Some(1.5)),
        ("ring", GraphKind::Ring, 1000, 3.0, None),
    ] {
        let alpha_json = alpha.map_or("null".to_string(), |a: f64| a.to_string());
        let info = app
            .crowd_new(&format!(
                r#"{{"models":[0],"graph":"{graph}","n":{n},"k":{k},"leader_alpha":{alpha_json}}}"#
            ))
            .unwrap();
        let g = Graph::standard(kind, n).unwrap();
        let leader = alpha.map(|alpha| primo_dynamics::LeaderSpec {
            alpha,
            targets: None,
        });
        let r = analyse(&g, 1.0, Some(k), leader.as_ref()).unwrap();
        let s = &info["stability"];
        assert_eq!(s["k_min"].as_f64().unwrap(), r.k_min, "{graph}");
        assert_eq!(
            s["lambda2"].as_f64().unwrap(),
            r.spectrum.lambda2,
            "{graph}"
        );
        let gk = r.with_k.as_ref().unwrap();
        assert_eq!(s["contracting"], gk.contracting, "{graph}");
        assert_eq!(
            s["rate_bound_per_sec"].as_f64().unwrap(),
            gk.rate_bound_per_sec
        );
        assert_eq!(s.get("tracks_leader").is_some(), alpha.is_some());
        // A new k: the numbers follow.
        let s2 = app.set_k(10.0 * k).unwrap();
        let r2 = analyse(&g, 1.0, Some(10.0 * k), leader.as_ref()).unwrap();
        assert_eq!(
            s2["rate_bound_per_sec"].as_f64().unwrap(),
            r2.with_k.unwrap().rate_bound_per_sec
        );
        assert_eq!(s2["k"].as_f64().unwrap(), 10.0 * k);
    }
}

/// The page's "sync-rate" button measures exactly what `primo sync-rate` measures.
#[test]
fn sync_rate_button_is_sync_rate() {
    let (app, _) = app_with_crowd(r#"{"models":[0],"graph":"all","n":5,"k":0.6}"#);
    let ours = app.sync_rate(100, 20.0).unwrap();
    let graph = Graph::standard(GraphKind::AllToAll, 5).unwrap();
    let theirs = measure_sync(&SyncParams::new(graph, 0.6))
        .unwrap()
        .fit
        .unwrap();
    assert_eq!(ours["rate_per_sec"].as_f64().unwrap(), theirs.rate_per_sec);
}

/// A perturbation raises the dispersion; the live record restarts when it is done, and a
/// contracting crowd brings the dispersion down again at the measured rate.
#[test]
fn perturbing_a_character() {
    let (mut app, _) = app_with_crowd(r#"{"models":[0],"graph":"all","n":5,"k":0.6}"#);
    app.step(1.0 / 60.0, 60 * 20).unwrap();
    let synced = app.dispersion();
    assert!(synced < 1e-6, "{synced}");
    app.perturb(2, std::f64::consts::FRAC_PI_2, 0.5).unwrap();
    app.step(1.0 / 60.0, 30).unwrap();
    let kicked = app.dispersion();
    assert!(kicked > 0.1, "{kicked}");
    let t = app.time_secs();
    let r = app.rate();
    assert!(
        (r["since_secs"].as_f64().unwrap() - 20.5).abs() < 1e-9,
        "{r}"
    );
    app.step(1.0 / 60.0, 60 * 10).unwrap();
    let r = app.rate();
    let rate = r["fit"]["rate_per_sec"].as_f64().unwrap();
    assert!((rate - 3.0).abs() < 0.3, "{r}");
    assert!(app.time_secs() > t);
    // Out of range.
    assert!(
        app.perturb(5, 1.0, 0.5)
            .unwrap_err()
            .to_string()
            .starts_with("character: ")
    );
    let e = app.perturb(0, f64::NAN, 0.5).unwrap_err().to_string();
    assert!(e.starts_with("angle: "), "{e}");
    let e = app.perturb(0, 1.0, -1.0).unwrap_err().to_string();
    assert!(e.starts_with("duration: "), "{e}");
}

/// Through the exported functions: JSON out, errors named, nothing panics.
#[test]
fn exports_report_errors_as_json() {
    use primo_wasm::*;
    assert_eq!(primo_api_version(), API_VERSION);
    write_input(b"{not json");
    assert_eq!(primo_load_model(), -1);
    let e: Value = serde_json::from_str(&output()).unwrap();
    assert!(e["error"].as_str().unwrap().starts_with("model: "), "{e}");
    write_input(&[0xff, 0xfe]);
    assert_eq!(primo_load_model(), -1);
    assert!(output().contains("UTF-8"));
    assert_eq!(primo_step(1.0 / 60.0, 1), -1);
    assert!(output().contains("no crowd"));
    write_input(model_text().as_bytes());
    assert_eq!(primo_load_model(), 0);
    let m: Value = serde_json::from_str(&output()).unwrap();
    assert_eq!(m["model"], 0);
    write_input(br#"{"models":[3],"graph":"all","n":5,"k":0.6}"#);
    assert_eq!(primo_crowd_new(), -1);
    assert!(output().contains("models: no model 3"));
    write_input(br#"{"models":[0],"graph":"all","n":5,"k":0.6,"characters":[{"style":"brisk","goal":[1,2],"path":[[0,0],[3,4]]}]}"#);
    assert_eq!(primo_crowd_new(), 0);
    let c: Value = serde_json::from_str(&output()).unwrap();
    assert_eq!(c["characters"][0]["style"], "brisk");
    assert_eq!(c["characters"][0]["path"][1][1], 4.0);
    assert!(c["characters"][1].get("style").is_none());
    assert_eq!(
        primo_positions_len(),
        c["positions_len"].as_u64().unwrap() as usize
    );
    assert_eq!(primo_step(f64::NAN, 1), -1);
    assert!(output().contains("frame_time_secs"));
    assert_eq!(primo_step(1.0 / 60.0, 2), 0);
    assert!(primo_time() > 0.0);
    assert_eq!(primo_set_k(-1.0), -1);
    assert_eq!(primo_set_alpha(1.0), -1);
    assert!(output().contains("no leader"));
    assert_eq!(primo_perturb(99, 1.0, 0.5), -1);
    assert_eq!(primo_rate(), 0);
    assert_eq!(primo_history_len(), 2 * 3);
}

/// A navigation scenario in the page is the runtime's: the same arrivals as
/// `Crowd::step_with(Navigation)` run directly, every character's path from its start to its
/// goal, and the waypoint each walks to.
#[test]
fn navigation_scenarios_run_as_the_runtime_runs_them() {
    use primo_runtime::{CharacterModel, Crowd, Navigation, Primitive, scenario};
    use std::sync::Arc;
    let mut app = App::default();
    app.load_model(&model_text()).unwrap();
    let d = app
        .nav_new(r#"{"models":[0],"scenario":"circle","characters":8}"#)
        .unwrap();
    assert_eq!(d["navigation"]["scenario"], "circle");
    assert_eq!(d["navigation"]["goals"], 8);
    let chars = d["characters"].as_array().unwrap();
    assert_eq!(chars.len(), 8);
    for c in chars {
        let path = c["path"].as_array().unwrap();
        assert_eq!(path.len(), 2);
        // The antipodal point, on a circle of radius 8 m.
        for a in 0..2 {
            let (s, g) = (path[0][a].as_f64().unwrap(), path[1][a].as_f64().unwrap());
            assert!((s + g).abs() < 1e-9, "{c}");
        }
        assert_eq!(c["goal"], path[1]);
        assert_eq!(c["waypoints"][0], path[1]);
    }
    let goal0 = [
        chars[0]["goal"][0].as_f64().unwrap(),
        chars[0]["goal"][1].as_f64().unwrap(),
    ];
    assert!((goal0[0].hypot(goal0[1]) - 8.0).abs() < 1e-9);
    let t = app.targets();
    assert_eq!(t.len(), 16);
    assert!((f64::from(t[0]) - goal0[0]).abs() < 1e-5 && (f64::from(t[1]) - goal0[1]).abs() < 1e-5);
    let frame = 1.0 / 60.0;
    app.step(frame, 60 * 30).unwrap();
    let seen = app.navigation().unwrap();

    // The same set-up, run with the runtime directly.
    let text = model_text();
    let primitive = Primitive::new(primo_runtime::ModelFile::from_json(&text).unwrap()).unwrap();
    let model = Arc::new(CharacterModel::new(primitive).unwrap());
    let mpu = model.unit().metres_per_unit();
    let s = scenario::navigation("circle", mpu, Some(8)).unwrap();
    let mut crowd = Crowd::with_models(vec![model], s.crowd).unwrap();
    let mut nav = Navigation::new(&crowd, s.nav, s.plans).unwrap();
    for _ in 0..60 * 30 {
        crowd.step_with(frame, &mut nav).unwrap();
    }
    nav.observe(&crowd);
    let arrivals: Vec<Option<f64>> = (0..8).map(|i| nav.arrival_secs(i)).collect();
    assert_eq!(seen["arrival_secs"], serde_json::json!(arrivals));
    assert_eq!(seen["goals_reached"], nav.goals_reached());
    assert!(nav.goals_reached() >= 6, "{seen}");
    let closest = seen["min_distance_m"].as_f64().unwrap();
    assert!(closest > 0.3, "{seen}");

    // follow-path: the leader has the S-shaped path, the members follow it.
    let d = app
        .nav_new(r#"{"models":[0],"scenario":"follow-path"}"#)
        .unwrap();
    let chars = d["characters"].as_array().unwrap();
    assert_eq!(chars.len(), 7);
    assert_eq!(chars[6]["leader"], true);
    assert_eq!(chars[6]["path"].as_array().unwrap().len(), 31);
    for c in &chars[..6] {
        assert_eq!(c["follow"], 6);
        assert!(c.get("path").is_none() && c["waypoints"].as_array().unwrap().is_empty());
    }
    assert!(app.targets()[..12].iter().all(|v| v.is_nan()));
    assert!(app.targets()[12..].iter().all(|v| v.is_finite()));
    assert_eq!(d["stability"]["leader_alpha"], 1.0);
    assert!(
        app.nav_new(r#"{"models":[0],"scenario":"maze"}"#)
            .unwrap_err()
            .to_string()
            .starts_with("scenario: ")
    );
    assert!(
        app.nav_new(r#"{"models":[0],"scenario":"circle","characters":1}"#)
            .unwrap_err()
            .to_string()
            .starts_with("characters: ")
    );
    assert!(
        app.nav_new(r#"{"models":[0],"scenario":"circle","k":-1}"#)
            .unwrap_err()
            .to_string()
            .starts_with("k: ")
    );
}

/// Goals and paths in the set-up's extras are walked to (uncoupled characters: a coupled
/// one keeps its group's cadence and can only turn to make way); a character without one
/// has no waypoint.
#[test]
fn goals_in_the_setup_are_walked_to() {
    let (mut app, d) = app_with_crowd(
        r#"{"models":[0],"graph":"all","n":3,"k":0,"characters":[{"goal":[3,8]},{},{"path":[[6,2]],"goal":[6,-6]}]}"#,
    );
    assert_eq!(
        d["characters"][0]["waypoints"],
        serde_json::json!([[3.0, 8.0]])
    );
    assert_eq!(
        d["characters"][2]["waypoints"],
        serde_json::json!([[6.0, 2.0], [6.0, -6.0]])
    );
    assert_eq!(d["navigation"]["goals"], 2);
    app.step(1.0 / 60.0, 60 * 25).unwrap();
    let n = app.navigation().unwrap();
    assert_eq!(n["goals_reached"], 2, "{n}");
    assert!(n["arrival_secs"][1].is_null());
    let t = app.targets();
    assert_eq!([t[0], t[1]], [3.0, 8.0]);
    assert!(t[2].is_nan());
    assert_eq!([t[4], t[5]], [6.0, -6.0]);
    // A new goal for a character standing at its own: it walks there from standing and
    // stands again; the one without a goal may be sent too.
    app.set_goal(0, 0.0, 12.0).unwrap();
    app.set_goal(1, -4.0, 4.0).unwrap();
    let n = app.navigation().unwrap();
    assert!(n["arrival_secs"][0].is_null(), "{n}");
    assert_eq!(n["goals"], 3, "{n}");
    app.step(1.0 / 60.0, 1).unwrap();
    assert_eq!([app.targets()[0], app.targets()[1]], [0.0, 12.0]);
    app.step(1.0 / 60.0, 60 * 25).unwrap();
    let n = app.navigation().unwrap();
    assert_eq!(n["goals_reached"], 3, "{n}");
    assert!(n["arrival_secs"][0].as_f64().unwrap() > 25.0, "{n}");
    // Bad goals are named.
    for (i, x) in [(7, 0.0), (0, f64::NAN)] {
        let e = app.set_goal(i, x, 0.0).unwrap_err().to_string();
        assert!(
            e.starts_with("character: ") || e.starts_with("goal: "),
            "{e}"
        );
    }
}

/// A model of two styles built from the sample walk: `normal` (the sample) and `slow` (its
/// frequency times 0.75 and every channel's mean 0.05 rad off), sharing skeleton and sources.
fn two_style_model_text() -> String {
    let normal = primo_model::ModelFile::from_json(&model_text()).unwrap();
    let mut slow = normal.clone();
    slow.omega_rad_per_sec *= 0.75;
    slow.period_secs /= 0.75;
    for c in &mut slow.channels {
        c.mean_rad += 0.05;
    }
    primo_model::ModelFile::from_styles(&[normal, slow], &["normal".into(), "slow".into()])
        .unwrap()
        .to_json()
}

/// Character `i`'s weights from the page's buffer: `(style index, weight)` pairs.
fn weights_of(app: &App, i: usize) -> Vec<(i64, f64)> {
    let s = primo_wasm::STYLE_SLOTS;
    app.style_weights()[2 * s * i..2 * s * (i + 1)]
        .chunks(2)
        .filter(|p| p[0] >= 0.0)
        .map(|p| (p[0] as i64, p[1] as f64))
        .collect()
}

fn weight(app: &App, i: usize, style: i64) -> f64 {
    weights_of(app, i)
        .iter()
        .find(|p| p.0 == style)
        .map_or(0.0, |p| p.1)
}

/// The model's style names come with it; a set-up's styles are mixes the characters start
/// with (their frequency the weighted one) when the model has several, an error naming
/// `characters[i].style` for a name it lacks, and a label with a model of one style.
#[test]
fn setup_styles_are_mixes_of_the_models_styles() {
    let mut app = App::default();
    let one = app.load_model(&model_text()).unwrap();
    assert_eq!(one["styles"].as_array().unwrap().len(), 1);
    let two = app.load_model(&two_style_model_text()).unwrap();
    assert_eq!(two["styles"], serde_json::json!(["normal", "slow"]));
    let info = app
        .crowd_new(r#"{"models":[1],"graph":"all","n":3,"k":0,"characters":[{"style":"normal=0.7,slow=0.3"},{"style":"slow"}]}"#)
        .unwrap();
    assert_eq!(info["models"][0]["styles"][1], "slow");
    assert_eq!(app.style_weights().len(), 3 * 2 * primo_wasm::STYLE_SLOTS);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-6;
    assert!(close(weight(&app, 0, 0), 0.7) && close(weight(&app, 0, 1), 0.3));
    assert_eq!(weights_of(&app, 1), vec![(1, 1.0)]);
    assert_eq!(weights_of(&app, 2), vec![(0, 1.0)]);
    // Uncoupled, each walks at its mix's frequency.
    let omega = primo_model::ModelFile::from_json(&model_text())
        .unwrap()
        .omega_rad_per_sec;
    let before: Vec<f64> = app.phases().iter().map(|&p| p as f64).collect();
    app.step(1.0 / 60.0, 30).unwrap();
    for (i, factor) in [(0, 0.7 + 0.3 * 0.75), (1, 0.75), (2, 1.0)] {
        let advance = (app.phases()[i] as f64 - before[i]).rem_euclid(std::f64::consts::TAU);
        let expected = 0.5 * omega * factor;
        eprintln!("character {i}: phase advance {advance:.4} rad in 0.5 s, expected {expected:.4}");
        assert!(
            (advance - expected).abs() < 0.02 * expected,
            "character {i}: {advance} against {expected}"
        );
    }
    let e = app
        .crowd_new(r#"{"models":[1],"graph":"all","n":3,"k":0,"characters":[{},{"style":"normal=0.5,brisk=0.5"}]}"#)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("characters[1].style: no style `brisk`"),
        "{e}"
    );
    assert!(e.contains("normal, slow"), "{e}");
    let e = app
        .crowd_new(
            r#"{"models":[1],"graph":"all","n":3,"k":0,"characters":[{"style":"normal=-1"}]}"#,
        )
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("characters[0].style: "), "{e}");
    // A model of one style: the style is a label (any text), weights are its one style.
    let c = app
        .crowd_new(r#"{"models":[0],"graph":"all","n":2,"k":0,"characters":[{"style":"brisk"}]}"#)
        .unwrap();
    assert_eq!(c["characters"][0]["style"], "brisk");
    assert_eq!(weights_of(&app, 0), vec![(0, 1.0)]);
}

/// Setting and morphing styles: at once, or smoothstep over the duration (half way at half
/// the time), for one character or all; refused calls name what is wrong and change nothing.
#[test]
fn styles_are_set_and_morphed() {
    let mut app = App::default();
    app.load_model(&two_style_model_text()).unwrap();
    app.crowd_new(r#"{"models":[0],"graph":"all","n":4,"k":0.6}"#)
        .unwrap();
    let r = app
        .set_style(Some(2), "slow=0.25,normal=0.75", 0.0)
        .unwrap();
    assert_eq!(r["characters"], 1);
    assert_eq!(
        r["mix"],
        serde_json::json!([["slow", 0.25], ["normal", 0.75]])
    );
    assert!((weight(&app, 2, 1) - 0.25).abs() < 1e-6);
    assert_eq!(weights_of(&app, 1), vec![(0, 1.0)]);
    let r = app.set_style(None, "slow", 2.0).unwrap();
    assert_eq!(r["characters"], 4);
    // The morph starts from the current weights, so nothing moved yet.
    assert_eq!(weights_of(&app, 1), vec![(0, 1.0)]);
    app.step(1.0 / 60.0, 60).unwrap();
    let half = weight(&app, 1, 1);
    assert!((half - 0.5).abs() < 0.01, "half way: {half}");
    let third = weight(&app, 2, 1);
    assert!(
        (third - (0.25 + 0.75 * 0.5)).abs() < 0.01,
        "from a mix: {third}"
    );
    app.step(1.0 / 60.0, 61).unwrap();
    for i in 0..4 {
        assert_eq!(weights_of(&app, i), vec![(1, 1.0)], "character {i}");
    }
    // Refused: nothing changes.
    for (i, text, secs, field) in [
        (Some(9), "slow", 0.0, "character: 9 is out of range"),
        (None, "slow", f64::NAN, "duration_secs: "),
        (None, "slow", -1.0, "duration_secs: "),
        (None, "normal=0.5,brisk=0.5", 1.0, "style: no style `brisk`"),
        (Some(0), "normal=nan", 0.0, "style: "),
        (Some(0), "", 0.0, "style: "),
    ] {
        let e = app.set_style(i, text, secs).unwrap_err().to_string();
        assert!(e.starts_with(field), "{text}: {e}");
        assert_eq!(weights_of(&app, 0), vec![(1, 1.0)], "after {text}: {e}");
    }
    // A model of one style has nothing to blend.
    let mut one = App::default();
    one.load_model(&model_text()).unwrap();
    one.crowd_new(r#"{"models":[0],"graph":"all","n":2,"k":0.6}"#)
        .unwrap();
    let e = one.set_style(Some(0), "x", 0.0).unwrap_err().to_string();
    assert!(e.contains("nothing to blend"), "{e}");
    let e = one.set_style(None, "x", 0.0).unwrap_err().to_string();
    assert!(e.contains("no character's model has several styles"), "{e}");
    // Without a crowd there is no one to restyle.
    let e = App::default().set_style(None, "slow", 0.0).unwrap_err();
    assert!(matches!(e, primo_wasm::WasmError::NoCrowd), "{e}");
}

/// The exports: the mix text through the input buffer, `-1` for all, the weights buffer.
#[test]
fn style_exports() {
    use primo_wasm::*;
    write_input(two_style_model_text().as_bytes());
    let id = primo_load_model();
    assert!(id >= 0, "{}", output());
    write_input(format!(r#"{{"models":[{id}],"graph":"all","n":3,"k":0.6}}"#).as_bytes());
    assert_eq!(primo_crowd_new(), 0, "{}", output());
    assert_eq!(primo_style_weights_len(), 3 * 2 * STYLE_SLOTS);
    write_input(b"normal=0.5,slow=0.5");
    assert_eq!(primo_set_style(-1, 0.0), 0, "{}", output());
    let r: Value = serde_json::from_str(&output()).unwrap();
    assert_eq!(r["characters"], 3);
    write_input(b"fast");
    assert_eq!(primo_set_style(1, 1.0), -1);
    assert!(output().contains("no style `fast`"), "{}", output());
}

/// A character set opened on the page: its first gait walks, its gestures and moves are the
/// crowd's overlays, and a command goes through the character's arbitration.
#[test]
fn a_sets_behaviours_are_commanded_through_the_arbitration() {
    let (Some(styles), Some(dir)) = (
        primo_test_support::styles_dir(),
        primo_test_support::behaviours_dir(),
    ) else {
        return;
    };
    let params = primo_learn::TrainParams::new();
    let walk = primo_bvh::read_file(styles.join("bandai2_walk_normal_001.bvh")).unwrap();
    let walk = primo_learn::train(&walk, "walk", &params, &|_| {})
        .unwrap()
        .model;
    let raise = dir.join("bandai2_raise-up-left-hand_normal_001.bvh");
    let raise = primo_bvh::read_file(raise).unwrap();
    let raise = primo_learn::train_once(&raise, "raise", &params, &|_| {})
        .unwrap()
        .model;
    let set = primo_model::CharacterSet::new(
        "test",
        vec![
            primo_model::Behaviour {
                name: "walk".into(),
                model: walk,
            },
            primo_model::Behaviour {
                name: "raise".into(),
                model: raise,
            },
        ],
    )
    .unwrap();
    let mut app = App::default();
    let info = app.load_model(&set.to_json()).unwrap();
    assert_eq!(info["behaviours"], serde_json::json!(["raise"]), "{info}");
    app.crowd_new(r#"{"models":[0],"graph":"all","n":2,"k":0.5}"#)
        .unwrap();
    let b = app.behaviours().unwrap();
    assert_eq!(b["behaviours"], serde_json::json!(["gait", "raise"]), "{b}");
    assert_eq!(b["selected"], serde_json::json!([null, null]), "{b}");
    // Flipped ten times a second for 2 s: nothing starts; held, the raise plays.
    for k in 0..20 {
        app.command(0, if k % 2 == 0 { "raise" } else { "gait" })
            .unwrap();
        app.step(1.0 / 60.0, 6).unwrap();
        assert_eq!(app.behaviours().unwrap()["playing"][0], Value::Null);
    }
    app.command(0, "raise").unwrap();
    app.step(1.0 / 60.0, 30).unwrap();
    let b = app.behaviours().unwrap();
    assert_eq!(b["playing"], serde_json::json!(["raise", null]), "{b}");
    assert_eq!(b["selected"], serde_json::json!(["raise", null]), "{b}");
    let e = app.command(1, "kick").unwrap_err().to_string();
    assert!(
        e.contains("no behaviour `kick`; there are gait, raise"),
        "{e}"
    );
    assert!(
        app.command(5, "gait")
            .unwrap_err()
            .to_string()
            .contains("5 of 2")
    );
    // Held standing, character 1 stops; let go, it walks on.
    app.hold_standing(1, true).unwrap();
    app.step(1.0 / 60.0, 180).unwrap();
    let b = app.behaviours().unwrap();
    assert_eq!(b["standing"][1], true, "{b}");
    assert_eq!(b["held"], serde_json::json!([false, true]), "{b}");
    app.hold_standing(1, false).unwrap();
    app.step(1.0 / 60.0, 60).unwrap();
    assert_eq!(app.behaviours().unwrap()["standing"][1], false);
    assert!(app.hold_standing(7, true).is_err());
}
