//! The committed version-1 golden file loads, evaluates as the formula says, and every kind of
//! damage to it is reported with the field it concerns.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_model::{ModelError, ModelFile, Primitive};
use std::f64::consts::TAU;

fn golden_text() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/golden/model_v1.primo.json"
    ))
    .unwrap()
}

fn kernel_sum(eps: f64, bias: f64, sv: &[[f64; 2]], c: &[f64], z: [f64; 2]) -> f64 {
    bias + sv
        .iter()
        .zip(c)
        .map(|(v, c)| c * (-((z[0] - v[0]).powi(2) + (z[1] - v[1]).powi(2)) / eps).exp())
        .sum::<f64>()
}

#[test]
fn golden_v1_loads_and_evaluates() {
    let p = Primitive::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/golden/model_v1.primo.json"
    ))
    .unwrap();
    assert_eq!(p.n_sources(), 2);
    assert_eq!(p.n_channels(), 6);
    assert_eq!(p.file.skeleton.joints[1].name, "Knee");
    let s0 = |z| {
        kernel_sum(
            0.5,
            0.1,
            &[[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]],
            &[1.5, -0.5, -1.0],
            z,
        )
    };
    let s1 = |z| {
        kernel_sum(
            0.2,
            0.0,
            &[
                [0.0, -1.0],
                [
                    std::f64::consts::FRAC_1_SQRT_2,
                    std::f64::consts::FRAC_1_SQRT_2,
                ],
            ],
            &[0.8, 0.6],
            z,
        )
    };
    let rot = |z: [f64; 2], a: f64| {
        [
            a.cos() * z[0] - a.sin() * z[1],
            a.sin() * z[0] + a.cos() * z[1],
        ]
    };
    let mut out = vec![0.0; 6];
    for phi in [0.0f64, 0.7, 2.5, -1.2] {
        let z = [phi.cos(), phi.sin()];
        let mut s = [0.0; 2];
        p.sources_at(z, &mut s);
        assert!((s[0] - s0(z)).abs() < 1e-12 && (s[1] - s1(z)).abs() < 1e-12);
        p.joint_angles(z, &mut out);
        assert!((out[1] - (0.1 + 0.2 * s0(z))).abs() < 1e-12);
        // Knee X: delays 0.25 s and -0.1 s at omega = 2 pi: rotate the state back by omega*tau.
        let expect = 0.5 + 0.4 * s0(rot(z, -TAU * 0.25)) - 0.3 * s1(rot(z, TAU * 0.1));
        assert!((out[4] - expect).abs() < 1e-12, "{} vs {expect}", out[4]);
        assert_eq!(out[0], 0.0);
    }
    // Round trip through the writer keeps every value.
    let again = ModelFile::from_json(&p.file.to_json()).unwrap();
    assert_eq!(again, p.file);
}

fn expect_err(text: &str, needle: &str) {
    match ModelFile::from_json(text) {
        Ok(_) => panic!("accepted: {needle}"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains(needle), "`{msg}` does not mention `{needle}`");
        }
    }
}

#[test]
fn damaged_files_name_the_problem() {
    let g = golden_text();
    expect_err(
        &g.replace("\"format_version\": 1", "\"format_version\": 8"),
        "unsupported format_version 8: this primo reads format_version 1 (one style), 2 (styles), 3 (root motion tracks, one style or several), 4 (3 with joints learned in a gimbal-free Euler order), 5 (4 for a move played once), 6 (4 for a gesture that enters, loops and leaves) and 7 (a character set of several behaviours, read as a `Document`)",
    );
    // Version 3 needs the root's ground track.
    expect_err(
        &g.replace("\"format_version\": 1", "\"format_version\": 3"),
        "format_version 3 needs root_motion.ground_sway and root_motion.stride_per_cycle",
    );
    // Version 2 needs styles.
    expect_err(
        &g.replace("\"format_version\": 1", "\"format_version\": 2"),
        "styles",
    );
    expect_err(
        &g.replace("\"format_version\": 1,", ""),
        "unsupported format_version missing",
    );
    expect_err(
        &g.replace("\"primo-model\"", "\"other-model\""),
        "not a primo model",
    );
    expect_err(&g[..g.len() / 2], "line");
    expect_err("", "line 1");
    expect_err(
        "{\"format\": \"primo-model\", \"format_version\": 1}",
        "missing field",
    );
    expect_err(&g.replace("\"mean_rad\": 0.5", "\"mean_rad\": NaN"), "line");
    expect_err(
        &g.replace("\"mean_rad\": 0.5", "\"mean_rad\": 1e999"),
        "line",
    );
    expect_err(
        &g.replace("\"weights\": [0.4, -0.3]", "\"weights\": [0.4]"),
        "channels[4].weights",
    );
    expect_err(
        &g.replace("\"delays_secs\": [0.25, -0.1]", "\"delays_secs\": [0.25]"),
        "channels[4].delays_secs",
    );
    expect_err(
        &g.replace(
            "{ \"joint\": 1, \"channel\": \"Xrotation\"",
            "{ \"joint\": 7, \"channel\": \"Xrotation\"",
        ),
        "channels[4].joint",
    );
    expect_err(
        &g.replace(
            "\"Knee\",\n        \"parent\": 0",
            "\"Knee\",\n        \"parent\": 1",
        ),
        "skeleton.joints[1].parent",
    );
    expect_err(
        &g.replace("\"coefficients\": [0.8, 0.6]", "\"coefficients\": [0.8]"),
        "sources[1].coefficients",
    );
    expect_err(
        &g.replace("\"kernel_eps\": 0.2", "\"kernel_eps\": -0.2"),
        "sources[1].kernel_eps",
    );
    expect_err(
        &g.replace(
            "\"omega_rad_per_sec\": 6.283185307179586",
            "\"omega_rad_per_sec\": 5.0",
        ),
        "omega_rad_per_sec",
    );
    expect_err(
        &g.replace("\"side\": \"left\"", "\"side\": \"middle\""),
        "feet[0].side",
    );
    expect_err(
        &g.replace("[[0.5, 1.0]]", "[[0.9, 0.2]]"),
        "feet[1].contact[0]",
    );
    expect_err(
        &g.replace("\"unit\": \"cm\"", "\"unit\": \"furlong\""),
        "skeleton.unit",
    );
    expect_err(
        &g.replace("\"producer\"", "\"extra\": 1, \"producer\""),
        "unknown field",
    );
}

/// What the BVH writer could not write, and values whose evaluation would overflow, are
/// refused naming the field (issue 20).
#[test]
fn unwritable_and_unbounded_models_are_refused() {
    let g = golden_text();
    let knee = "\"name\": \"Knee\"";
    for (text, needle) in [
        (g.replace(knee, "\"name\": \"Hips\""), "skeleton.joints[1].name"),
        (g.replace(knee, "\"name\": \"\""), "is empty"),
        (g.replace(knee, "\"name\": \"Knee\\nROOT x\""), "control characters"),
        (g.replace(knee, "\"name\": \"Knee  L\""), "double spaces"),
        (g.replace(knee, "\"name\": \"Knee{\""), "`{`"),
        (
            g.replace(
                "\"channels\": [\"Zrotation\", \"Xrotation\", \"Yrotation\"]",
                "\"channels\": [\"Zrotation\", \"Xrotation\", \"Yrotation\", \"Xposition\", \"Yposition\", \"Zposition\", \"Xrotation\"]",
            ),
            "at most 6",
        ),
        (
            g.replace(
                "\"channels\": [\"Zrotation\", \"Xrotation\", \"Yrotation\"]",
                "\"channels\": [\"Zrotation\", \"Xrotation\", \"xrotation\"]",
            ),
            "skeleton.joints[1].channels[2]",
        ),
        (
            g.replace("\"Knee\",\n        \"parent\": 0,", "\"Knee\","),
            "missing field `parent`",
        ),
        (
            {
                let start = g.find("\"channels\": [\n").unwrap();
                let end = start + g[start..].find("],\n  \"sources\"").unwrap();
                format!("{}\"channels\": [{}", &g[..start], &g[end..])
            },
            "channels: is empty",
        ),
        (
            g.replace(
                "{ \"joint\": 1, \"channel\": \"Yrotation\"",
                "{ \"joint\": 1, \"channel\": \"Xrotation\"",
            ),
            "listed twice",
        ),
        (
            g.replace("\"vaf_sources\": 0.97", "\"vaf_sources\": -0.5"),
            "metrics.vaf_sources",
        ),
        (g.replace("\"cycles\": 2", "\"cycles\": 0"), "clip.cycles"),
        (
            g.replace("\"end_secs\": 2.0", "\"end_secs\": -1.0"),
            "clip.end_secs",
        ),
        (
            g.replace(
                "{ \"joint\": 0, \"side\": \"right\", \"contact\": [[0.5, 1.0]] }",
                "{ \"joint\": 0, \"side\": \"right\", \"contact\": [[0.5, 1.0]] }, { \"joint\": 1, \"side\": \"left\", \"contact\": [] }",
            ),
            "feet: has 3 feet",
        ),
        (
            g.replace(
                "{ \"joint\": 0, \"side\": \"right\"",
                "{ \"joint\": 1, \"side\": \"right\"",
            ),
            "the two feet must differ",
        ),
        (
            g.replace("\"delays_secs\": [0.25, -0.1]", "\"delays_secs\": [1e308, -0.1]"),
            "channels[4].delays_secs[0]",
        ),
        (
            g.replace("\"coefficients\": [0.8, 0.6]", "\"coefficients\": [1e308, 0.6]"),
            "sources[1].coefficients[0]",
        ),
        (
            g.replace("\"weights\": [0.4, -0.3]", "\"weights\": [1e300, -0.3]"),
            "channels[4].weights[0]",
        ),
        (
            g.replace("\"bias\": 0.1", "\"bias\": 1e300"),
            "sources[0].bias",
        ),
        (
            g.replace("\"period_secs\": 1.0", "\"period_secs\": 1e-10"),
            "period_secs",
        ),
        (
            g.replace("\"height_mean\": 90.0", "\"height_mean\": 1e300"),
            "root_motion.height_mean",
        ),
        (
            g.replace("\"offset\": [10.0, -45.0, 0.0]", "\"offset\": [1e300, -45.0, 0.0]"),
            "skeleton.joints[1].offset[0]",
        ),
    ] {
        expect_err(&text, needle);
    }
    // Sizes: support vectors, joints, nesting depth.
    let base = ModelFile::from_json(&g).unwrap();
    let mut m = base.clone();
    m.sources[0].support_vectors = vec![[1.0, 0.0]; primo_model::MAX_SUPPORT_VECTORS + 1];
    m.sources[0].coefficients = vec![0.0; primo_model::MAX_SUPPORT_VECTORS + 1];
    let e = m.validate().unwrap_err().to_string();
    assert!(
        e.contains("sources[0].support_vectors") && e.contains("at most"),
        "{e}"
    );
    let mut m = base.clone();
    let knee = m.skeleton.joints[1].clone();
    for i in 0..primo_model::MAX_JOINTS {
        let mut j = knee.clone();
        j.name = format!("j{i}");
        j.parent = Some(0);
        m.skeleton.joints.push(j);
    }
    let e = m.validate().unwrap_err().to_string();
    assert!(e.contains("skeleton.joints: has 1026 joints"), "{e}");
    let mut m = base.clone();
    for i in 0..primo_bvh::MAX_DEPTH {
        let mut j = knee.clone();
        j.name = format!("j{i}");
        j.parent = Some(m.skeleton.joints.len() - 1);
        j.channels.clear();
        m.skeleton.joints.push(j);
    }
    m.skeleton.joints.truncate(primo_model::MAX_JOINTS);
    // MAX_JOINTS keeps every chain within the reader's depth: the deepest model writes as
    // BVH that reads back.
    m.validate().unwrap();
    let sk = m.bvh_skeleton();
    let bvh = primo_bvh::Bvh {
        motion: primo_bvh::Motion {
            frame_time_secs: 0.1,
            channels: sk.channel_count(),
            values: vec![0.0; sk.channel_count()],
        },
        skeleton: sk,
        warnings: vec![],
        unit: primo_bvh::LengthUnit::Centimetres,
    };
    let text = primo_bvh::write_string(&bvh, Default::default()).unwrap();
    let back = primo_bvh::parse(text.as_bytes()).unwrap();
    assert_eq!(back.skeleton.joints.len(), primo_model::MAX_JOINTS);
    // Every accepted model's skeleton is writable BVH.
    let sk = base.bvh_skeleton();
    primo_bvh::check_writable(&sk).unwrap();
}

#[test]
fn huge_and_binary_files_are_refused_quickly() {
    let dir = std::env::temp_dir().join(format!("primo-model-size-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    if std::path::Path::new("/dev/zero").exists() {
        // Refused from its first bytes ("binary"), not after reading up to the size cap.
        let e = ModelFile::read("/dev/zero").unwrap_err().to_string();
        assert!(e.contains("/dev/zero") && e.contains("binary"), "{e}");
    }
    let big = dir.join("big.primo.json");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(primo_model::MAX_FILE_BYTES + 1).unwrap();
    let e = ModelFile::read(&big).unwrap_err().to_string();
    assert!(e.contains("too large"), "{e}");
    let e = ModelFile::read(&dir).unwrap_err().to_string();
    assert!(e.contains("directory"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn file_errors_name_the_file_and_writes_are_atomic() {
    let dir = std::env::temp_dir().join(format!("primo-model-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.primo.json");
    std::fs::write(
        &bad,
        golden_text().replace("\"format_version\": 1", "\"format_version\": 9"),
    )
    .unwrap();
    let msg = ModelFile::read(&bad).unwrap_err().to_string();
    assert!(
        msg.starts_with(&bad.display().to_string())
            && msg.contains("9")
            && msg.contains("reads format_version 1"),
        "{msg}"
    );
    let missing = ModelFile::read(dir.join("none.json")).unwrap_err();
    assert!(matches!(missing, ModelError::Io { .. }));
    // An invalid model is not written at all.
    let mut m = ModelFile::from_json(&golden_text()).unwrap();
    m.period_secs = -1.0;
    let out = dir.join("out.primo.json");
    let e = m.write(&out).unwrap_err();
    assert!(
        matches!(&e, ModelError::Invalid { field, .. } if field == "period_secs"),
        "{e}"
    );
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

fn golden_v2_path() -> &'static str {
    concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/golden/model_v2.primo.json"
    )
}

/// The committed version-2 golden file: two styles sharing the sources; each style evaluates
/// as the formula says with its own means, weights, delays and omega.
#[test]
fn golden_v2_loads_and_each_style_evaluates() {
    let m = ModelFile::read(golden_v2_path()).unwrap();
    assert_eq!(m.format_version, 2);
    assert_eq!(m.style_count(), 2);
    assert_eq!(m.style_names(), vec!["normal", "elderly"]);
    assert_eq!(m.style_index("elderly"), Some(1));
    assert_eq!(m.style_index("exhausted"), None);
    // The first style is the top level: a reader of one style plays it.
    let top = Primitive::new(m.clone()).unwrap();
    let first = Primitive::new(m.style_model(0).unwrap()).unwrap();
    let elderly = Primitive::new(m.style_model(1).unwrap()).unwrap();
    assert!(m.style_model(2).is_none());
    assert_eq!(elderly.file.period_secs, 1.25);
    assert_eq!(elderly.file.root_motion.forward_speed_per_sec, 70.0);
    assert_eq!(elderly.file.feet[0].contact, vec![[0.1, 0.7]]);
    let s0 = |z| {
        kernel_sum(
            0.5,
            0.1,
            &[[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]],
            &[1.5, -0.5, -1.0],
            z,
        )
    };
    let s1 = |z| {
        kernel_sum(
            0.2,
            0.0,
            &[
                [0.0, -1.0],
                [
                    std::f64::consts::FRAC_1_SQRT_2,
                    std::f64::consts::FRAC_1_SQRT_2,
                ],
            ],
            &[0.8, 0.6],
            z,
        )
    };
    let rot = |z: [f64; 2], a: f64| {
        [
            a.cos() * z[0] - a.sin() * z[1],
            a.sin() * z[0] + a.cos() * z[1],
        ]
    };
    let omega = TAU / 1.25;
    let (mut a, mut b, mut c) = (vec![0.0; 6], vec![0.0; 6], vec![0.0; 6]);
    for phi in [0.0f64, 0.7, 2.5, -1.2] {
        let z = [phi.cos(), phi.sin()];
        top.joint_angles(z, &mut a);
        first.joint_angles(z, &mut b);
        assert_eq!(a, b);
        elderly.joint_angles(z, &mut c);
        let hips = 0.3 + 0.1 * s0(z) + 0.05 * s1(rot(z, -omega * 0.2));
        assert!((c[1] - hips).abs() < 1e-12, "{} vs {hips}", c[1]);
        let knee = 0.7 + 0.6 * s0(rot(z, omega * 0.5)) - 0.1 * s1(rot(z, -omega * 0.4));
        assert!((c[4] - knee).abs() < 1e-12, "{} vs {knee}", c[4]);
        assert!((c[4] - a[4]).abs() > 1e-3);
    }
    let again = ModelFile::from_json(&m.to_json()).unwrap();
    assert_eq!(again, m);
    // from_styles rebuilds the same file from its styles.
    let rebuilt = ModelFile::from_styles(
        &[m.style_model(0).unwrap(), m.style_model(1).unwrap()],
        &["normal".into(), "elderly".into()],
    )
    .unwrap();
    assert_eq!(rebuilt.styles, m.styles);
}

#[test]
fn damaged_v2_files_name_the_style_and_field() {
    let g = std::fs::read_to_string(golden_v2_path()).unwrap();
    expect_err(
        &g.replace("\"format_version\": 2", "\"format_version\": 8"),
        "unsupported format_version 8: this primo reads format_version 1 (one style), 2 (styles), 3 (root motion tracks, one style or several), 4 (3 with joints learned in a gimbal-free Euler order), 5 (4 for a move played once), 6 (4 for a gesture that enters, loops and leaves) and 7 (a character set of several behaviours, read as a `Document`)",
    );
    expect_err(
        &g.replace("\"format_version\": 2", "\"format_version\": 1"),
        "styles",
    );
    expect_err(
        &g.replace("\"name\": \"elderly\"", "\"name\": \"normal\""),
        "styles[1].name",
    );
    expect_err(
        &g.replace("\"name\": \"elderly\"", "\"name\": \"eld,erly\""),
        "styles[1].name",
    );
    expect_err(
        &g.replacen("\"mean_rad\": 0.7,", "\"mean_rad\": 0.7, \"bogus\": 1,", 1),
        "bogus",
    );
    let mut v: serde_json::Value = serde_json::from_str(&g).unwrap();
    v["styles"][1]["channels"][4]["weights"] = serde_json::json!([0.6]);
    expect_err(&v.to_string(), "styles[1].channels[4].weights");
    let mut v: serde_json::Value = serde_json::from_str(&g).unwrap();
    v["styles"][1]["period_secs"] = serde_json::json!(2.0);
    expect_err(&v.to_string(), "styles[1].omega_rad_per_sec");
    let mut v: serde_json::Value = serde_json::from_str(&g).unwrap();
    v["styles"][0]["channels"][4]["mean_rad"] = serde_json::json!(0.9);
    expect_err(&v.to_string(), "styles[0]");
    let mut v: serde_json::Value = serde_json::from_str(&g).unwrap();
    v["styles"][1]["feet"][0]["joint"] = serde_json::json!(0);
    expect_err(&v.to_string(), "styles[1].feet[0]");
    let mut v: serde_json::Value = serde_json::from_str(&g).unwrap();
    v["styles"][1]["channels"].as_array_mut().unwrap().pop();
    expect_err(&v.to_string(), "styles[1].channels");
    let mut v: serde_json::Value = serde_json::from_str(&g).unwrap();
    v["styles"] = serde_json::json!([]);
    expect_err(&v.to_string(), "styles");
}

/// The golden file as version 4 (root tracks added), with `output_rotation_order` on joint
/// `j` when given.
fn golden_v4(order: Option<&str>, j: usize) -> ModelFile {
    let mut m = ModelFile::from_json(&golden_text()).unwrap();
    m.format_version = primo_model::FORMAT_VERSION_ORDERS;
    m.root_motion.stride_per_cycle = Some([0.0, 100.0]);
    m.root_motion.ground_sway = vec![[0.0, 0.0]; m.root_motion.bob.len()];
    m.skeleton.joints[j].output_rotation_order = order.map(str::to_string);
    m
}

#[test]
fn a_move_played_once_needs_version_5_its_kind_and_a_duration_within_the_circle() {
    let once = |d: Option<f64>| {
        let mut m = golden_v4(None, 1);
        m.format_version = primo_model::FORMAT_VERSION_ONCE;
        m.kind = primo_model::MotionKind::Once;
        m.duration_secs = d;
        m
    };
    let good = once(Some(0.5));
    good.validate().expect("a move played once");
    let back = ModelFile::from_json(&good.to_json()).expect("reads back");
    assert_eq!(back, good);
    assert!(good.to_json().contains("\"kind\": \"once\""));
    // A gait writes no kind or duration.
    let gait = golden_v4(None, 1).to_json();
    assert!(!gait.contains("\"kind\"") && !gait.contains("duration_secs"));
    let err = |m: &ModelFile| m.validate().unwrap_err().to_string();
    assert!(err(&once(None)).contains("duration_secs"));
    let period = good.period_secs;
    for d in [0.0, -1.0, period, 2.0 * period, f64::NAN] {
        let e = err(&once(Some(d)));
        assert!(e.contains("duration_secs"), "{d}: {e}");
    }
    let mut v4 = once(Some(0.5));
    v4.format_version = primo_model::FORMAT_VERSION_ORDERS;
    let e = err(&v4);
    assert!(e.contains("kind") && e.contains("format_version 5"), "{e}");
    let mut periodic = once(Some(0.5));
    periodic.kind = primo_model::MotionKind::Periodic;
    let e = err(&periodic);
    assert!(e.contains("kind must be \"once\""), "{e}");
    let mut text = good.to_json().replace("\"once\"", "\"twice\"");
    assert!(ModelFile::from_json(&text).is_err());
    text = good.to_json();
    assert!(ModelFile::from_json(&text).is_ok());
}

#[test]
fn a_gesture_needs_version_6_both_parts_and_one_skeleton() {
    let part = {
        let mut m = golden_v4(None, 1);
        m.format_version = primo_model::FORMAT_VERSION_ONCE;
        m.kind = primo_model::MotionKind::Once;
        m.duration_secs = Some(0.5);
        m
    };
    let gesture = {
        let mut m = golden_v4(None, 1);
        m.format_version = primo_model::FORMAT_VERSION_GESTURE;
        m.kind = primo_model::MotionKind::EnterLoopLeave;
        m.enter = Some(Box::new(part.clone()));
        m.leave = Some(Box::new(part.clone()));
        m
    };
    gesture.validate().expect("a gesture");
    let text = gesture.to_json();
    assert!(text.contains("\"kind\": \"enter_loop_leave\""));
    ModelFile::from_json(&text).expect("reads back");
    let err = |m: &ModelFile| m.validate().unwrap_err().to_string();
    let mut no_exit = gesture.clone();
    no_exit.leave = None;
    assert!(err(&no_exit).contains("leave"), "{}", err(&no_exit));
    let mut other_skeleton = gesture.clone();
    if let Some(p) = other_skeleton.enter.as_mut() {
        p.skeleton.joints[1].offset[0] += 1.0;
    }
    let e = err(&other_skeleton);
    assert!(e.contains("enter.skeleton"), "{e}");
    let mut bad_part = gesture.clone();
    if let Some(p) = bad_part.leave.as_mut() {
        p.duration_secs = Some(-1.0);
    }
    let e = err(&bad_part);
    assert!(e.contains("leave.duration_secs"), "{e}");
    let mut periodic_part = gesture.clone();
    periodic_part.enter = Some(Box::new(golden_v4(None, 1)));
    assert!(err(&periodic_part).contains("enter.format_version"));
    let mut v4 = gesture.clone();
    v4.format_version = primo_model::FORMAT_VERSION_ORDERS;
    let e = err(&v4);
    assert!(e.contains("format_version 6"), "{e}");
    let mut wrong_kind = gesture;
    wrong_kind.kind = primo_model::MotionKind::Once;
    assert!(err(&wrong_kind).contains("enter_loop_leave"));
}

#[test]
fn version_4_reads_output_rotation_orders_and_refuses_bad_ones() {
    // The golden skeleton's joint 1 (`Knee`) has three rotation channels.
    let j = 1;
    let rotations = |m: &ModelFile| {
        m.skeleton.joints[j]
            .channels
            .iter()
            .filter(|c| c.ends_with("rotation"))
            .count()
    };
    let m = golden_v4(None, j);
    assert_eq!(rotations(&m), 3, "{:?}", m.skeleton.joints[j]);
    m.validate().unwrap();
    assert!(m.output_rotation_orders().iter().all(Option::is_none));
    let m = golden_v4(Some("ZXY"), j);
    m.validate().unwrap();
    let text = serde_json::to_string(&m).unwrap();
    let back = ModelFile::from_json(&text).unwrap();
    assert_eq!(back, m);
    assert_eq!(
        back.output_rotation_orders()[j].map(|o| o.to_string()),
        Some("ZXY".to_string())
    );
    let field = format!("skeleton.joints[{j}].output_rotation_order");
    let e = golden_v4(Some("ZZY"), j)
        .validate()
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&field) && e.contains("not a rotation order"),
        "{e}"
    );
    let mut m = golden_v4(Some("ZXY"), j);
    m.format_version = primo_model::FORMAT_VERSION_ROOT;
    let e = m.validate().unwrap_err().to_string();
    assert!(
        e.contains(&field) && e.contains("needs format_version 4, the file says 3"),
        "{e}"
    );
    let mut m = golden_v4(Some("ZXY"), j);
    m.skeleton.joints[j]
        .channels
        .retain(|c| !c.ends_with("rotation"));
    let e = m.validate().unwrap_err().to_string();
    assert!(e.contains(&field), "{e}");
}

#[test]
fn a_character_set_holds_named_behaviours_of_one_skeleton_and_refuses_what_is_not() {
    use primo_model::{Behaviour, CharacterSet, Document, FORMAT_VERSION_SET, MotionKind};
    let gait = golden_v4(None, 1);
    let once = {
        let mut m = golden_v4(None, 1);
        m.format_version = primo_model::FORMAT_VERSION_ONCE;
        m.kind = MotionKind::Once;
        m.duration_secs = Some(0.5);
        m
    };
    let gesture = {
        let mut m = golden_v4(None, 1);
        m.format_version = primo_model::FORMAT_VERSION_GESTURE;
        m.kind = MotionKind::EnterLoopLeave;
        m.enter = Some(Box::new(once.clone()));
        m.leave = Some(Box::new(once.clone()));
        m
    };
    let b = |name: &str, model: &ModelFile| Behaviour {
        name: name.to_string(),
        model: model.clone(),
    };
    let set = CharacterSet::new(
        "test",
        vec![b("bow", &once), b("walk", &gait), b("wave", &gesture)],
    )
    .expect("a set");
    let text = set.to_json();
    assert!(text.contains("\"format_version\": 7") && text.contains("\"kind\": \"character_set\""));
    let back = CharacterSet::from_json(&text).expect("reads back");
    assert_eq!(back, set);
    assert_eq!(back.names(), ["bow", "walk", "wave"]);
    assert_eq!(back.first_gait().map(|b| b.name.as_str()), Some("walk"));
    // A document picks a behaviour, the first gait by default; a single model is itself.
    let doc = || Document::from_json(&text).unwrap();
    assert_eq!(doc().pick(Some("wave")).unwrap(), gesture);
    assert_eq!(doc().pick(None).unwrap(), gait);
    let e = doc().pick(Some("run")).unwrap_err().to_string();
    assert!(
        e.contains("`run` is not in the set; it holds bow, walk, wave"),
        "{e}"
    );
    let single = Document::from_json(&gait.to_json()).unwrap();
    assert_eq!(single.clone().pick(None).unwrap(), gait);
    assert!(
        single
            .pick(Some("walk"))
            .unwrap_err()
            .to_string()
            .contains("one model")
    );
    // A set read as one model says what it is and what it holds.
    let e = ModelFile::from_json(&text).unwrap_err().to_string();
    assert!(
        e.contains("7 is a character set") && e.contains("(bow, walk, wave)"),
        "{e}"
    );
    assert!(
        CharacterSet::from_json(&gait.to_json())
            .unwrap_err()
            .to_string()
            .contains("not a character set")
    );
    // What a set refuses, each naming the behaviour and field.
    let err = |bs: Vec<Behaviour>| CharacterSet::new("test", bs).unwrap_err().to_string();
    assert!(err(vec![]).contains("1 to 64"));
    let e = err(vec![b("walk", &gait), b("walk", &once)]);
    assert!(
        e.contains("behaviours[1].name") && e.contains("also behaviours[0]"),
        "{e}"
    );
    for name in ["", "a b", "wave!", &"x".repeat(65)] {
        let e = err(vec![b(name, &gait)]);
        assert!(e.contains("behaviours[0].name"), "{name:?}: {e}");
    }
    let mut moved = once.clone();
    moved.skeleton.joints[1].offset[1] += 0.5;
    let e = err(vec![b("walk", &gait), b("bow", &moved)]);
    assert!(
        e.contains("behaviours[1] (bow).model.skeleton") && e.contains("offset"),
        "{e}"
    );
    // The root's offset under its position channels is where the actor started (Bandai
    // Namco rigs): the channels replace it, so it may differ.
    assert!(
        gait.skeleton.joints[0]
            .channels
            .iter()
            .any(|c| c == "Xposition")
    );
    let mut started_elsewhere = once.clone();
    started_elsewhere.skeleton.joints[0].offset = [3.0, 91.0, -2.0];
    CharacterSet::new("test", vec![b("walk", &gait), b("bow", &started_elsewhere)])
        .expect("a root offset under position channels is not compared");
    let mut renamed = once.clone();
    renamed.skeleton.joints[1].name = "Shin".into();
    let e = err(vec![b("walk", &gait), b("bow", &renamed)]);
    assert!(e.contains("`Shin`"), "{e}");
    let mut cm = once.clone();
    cm.skeleton.unit = "m".into();
    assert!(err(vec![b("walk", &gait), b("bow", &cm)]).contains("unit"));
    let mut broken = once.clone();
    broken.duration_secs = Some(-1.0);
    let e = err(vec![b("walk", &gait), b("bow", &broken)]);
    assert!(e.contains("behaviours[1] (bow).model.duration_secs"), "{e}");
    // The set's own fields.
    let mut v = set.clone();
    v.format_version = 6;
    assert!(
        v.validate()
            .unwrap_err()
            .to_string()
            .contains("format_version 7")
    );
    let mut k = set.clone();
    k.kind = "gait".into();
    assert!(
        k.validate()
            .unwrap_err()
            .to_string()
            .contains("character_set")
    );
    let e = CharacterSet::from_json(&text.replace("\"producer\"", "\"maker\""))
        .unwrap_err()
        .to_string();
    assert!(e.contains("line"), "{e}");
    assert_eq!(FORMAT_VERSION_SET, 7);
    // Written atomically, read back with the file named in errors.
    let dir = std::env::temp_dir().join(format!("primo-set-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("set.primo.json");
    set.write(&path).unwrap();
    assert_eq!(CharacterSet::read(&path).unwrap(), set);
    std::fs::write(&path, text.replace("\"wave\"", "\"walk\"")).unwrap();
    let e = Document::read(&path).unwrap_err().to_string();
    assert!(
        e.contains("set.primo.json") && e.contains("also behaviours"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_number_reads_back_to_the_bit() {
    // Values whose shortest decimal the default float parser reads one ulp off (found in a
    // trained model's padded circle: 0.8 sin(pi) and the like).
    let tricky = [
        4.898_587_196_589_412_5e-17,
        9.797_174_393_178_825e-17,
        1.194_221_672_006_636,
        -0.796_147_781_337_757_5,
        std::f64::consts::PI * 1e-300,
    ];
    for v in tricky {
        let mut m = golden_v4(None, 1);
        m.channels[0].mean_rad = v;
        let back = ModelFile::from_json(&m.to_json()).expect("reads back");
        assert_eq!(back.channels[0].mean_rad.to_bits(), v.to_bits(), "{v:e}");
        assert_eq!(back.to_json(), m.to_json());
    }
}
