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
        &g.replace("\"format_version\": 1", "\"format_version\": 2"),
        "unsupported format_version 2: this primo reads format_version 1",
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
    assert!(m.write(&out).is_err());
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
