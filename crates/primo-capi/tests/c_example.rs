//! `examples/c`: the C program, compiled against the library this test run built, prints
//! the head of character 0 once a second; the Rust runtime, stepped alike, puts it within
//! 1e-4 m of the same place.
#![allow(missing_docs, clippy::unwrap_used)]

use primo_runtime::{
    BindScratch, CharacterModel, Crowd, CrowdParams, Formation, Graph, GraphKind, MATRIX_FLOATS,
    Primitive,
};
use primo_test_support::{TempDir, repo_root, skip};
use std::path::PathBuf;
use std::process::Command;

/// The static library `cargo test` built next to this test.
fn static_lib() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let lib = exe.parent()?.join("libprimo_capi.a");
    lib.is_file().then_some(lib)
}

/// The static library, when it and the compiler `compiler` are there; else `None` with a
/// [`skip`] line (a failure under CI).
fn library_and(compiler: &str) -> Option<PathBuf> {
    let Some(lib) = static_lib() else {
        skip("the static library libprimo_capi.a is not next to this test");
        return None;
    };
    let found = Command::new(compiler)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        skip(&format!("no compiler `{compiler}` to build examples/c"));
        return None;
    }
    Some(lib)
}

/// Build `examples/c/SOURCE` with `compiler` and `flags` against `lib` into `exe`, failing
/// the test with the compiler's messages.
fn build(
    compiler: &str,
    flags: &[&str],
    source: &str,
    lib: &std::path::Path,
    exe: &std::path::Path,
) {
    let root = repo_root();
    let built = Command::new(compiler)
        .args(flags)
        .arg("-I")
        .arg(root.join("crates/primo-capi/include"))
        .arg(root.join("examples/c").join(source))
        .arg("-o")
        .arg(exe)
        .arg(lib)
        .args(["-lpthread", "-ldl", "-lm"])
        .output()
        .unwrap();
    assert!(
        built.status.success(),
        "{}",
        String::from_utf8_lossy(&built.stderr)
    );
}

/// What the Rust runtime puts where the C program prints: `(t, x, y, z)` once a second.
fn rust_heads(model: &str, characters: usize, seconds: usize) -> Vec<[f64; 4]> {
    let primitive = Primitive::read(model).unwrap();
    let cm = CharacterModel::new(primitive).unwrap();
    let metres = cm.unit().metres_per_unit();
    let head = cm
        .bind_skeleton()
        .joints
        .iter()
        .position(|j| j.name == "Head")
        .unwrap();
    let graph = Graph::standard(GraphKind::AllToAll, characters).unwrap();
    let mut p = CrowdParams::new(graph, 10.0 / characters as f64);
    p.formation = Formation::Grid;
    p.spacing = 1.5 / metres;
    let mut crowd = Crowd::with_models(vec![std::sync::Arc::new(cm)], p).unwrap();
    crowd.set_parallel(true);
    let mut scratch = BindScratch::default();
    let mut m = vec![0f32; crowd.joint_start(characters) * MATRIX_FLOATS];
    let mut out = Vec::new();
    for frame in 1..=seconds * 60 {
        crowd.step(1.0 / 60.0).unwrap();
        if frame % 60 == 0 {
            crowd
                .write_model_matrices(metres, &mut scratch, &mut m)
                .unwrap();
            let h = &m[MATRIX_FLOATS * head..MATRIX_FLOATS * (head + 1)];
            out.push([crowd.time_secs(), h[12] as f64, h[13] as f64, h[14] as f64]);
        }
    }
    out
}

#[test]
fn the_c_example_prints_what_the_rust_runtime_computes() {
    let Some(lib) = library_and("cc") else {
        return;
    };
    let root = repo_root();
    let dir = TempDir::new("capi");
    let exe = dir.0.join("example");
    build(
        "cc",
        &["-O2", "-Wall", "-Wextra", "-Werror", "-std=c11"],
        "main.c",
        &lib,
        &exe,
    );
    let model = root.join("data/sample_walk.primo.json");
    let run = Command::new(&exe).arg(&model).output().unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = String::from_utf8(run.stdout).unwrap();
    let printed: Vec<Vec<f64>> = text
        .lines()
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(printed.len(), 10, "one line per second for 10 s:\n{text}");
    let want = rust_heads(model.to_str().unwrap(), 1000, 10);
    let mut worst: f64 = 0.0;
    for (p, w) in printed.iter().zip(&want) {
        assert_eq!(p.len(), 4, "t x y z: {p:?}");
        assert!((p[0] - w[0]).abs() < 1e-9, "{p:?} {w:?}");
        for a in 1..4 {
            worst = worst.max((p[a] - w[a]).abs());
        }
    }
    eprintln!("C example against the Rust runtime: worst {worst:e} m\n{text}");
    assert!(worst < 1e-4, "{worst} m");
    // It walked: the head moved forward and stayed at a head's height.
    let last = &printed[9];
    assert!(last[3] - printed[0][3] > 2.0, "{text}");
    assert!((1.3..1.8).contains(&last[2]), "{text}");
}

/// The program refuses a broken model with primo's message and a non-zero exit.
#[test]
fn the_c_example_reports_a_broken_model() {
    let Some(lib) = library_and("cc") else {
        return;
    };
    let dir = TempDir::new("capi-bad");
    let exe = dir.0.join("example");
    build("cc", &["-O2", "-std=c11"], "main.c", &lib, &exe);
    let bad = dir.0.join("bad.primo.json");
    std::fs::write(
        &bad,
        "{\"format\": \"primo-model\", \"format_version\": 99}",
    )
    .unwrap();
    let run = Command::new(&exe).arg(&bad).output().unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{err}");
    assert!(
        err.contains("bad.primo.json") && err.contains("99"),
        "{err}"
    );
}

/// `primo.hpp`, the C++ wrapper, builds with warnings as errors, prints the C example's first
/// line, adds and removes a character, and turns a refusal into `primo::Error` with primo's
/// message.
#[test]
fn the_cpp_wrapper_builds_runs_and_throws() {
    let Some(lib) = library_and("c++") else {
        return;
    };
    let root = repo_root();
    let dir = TempDir::new("capi-cpp");
    let exe = dir.0.join("wrapper");
    build(
        "c++",
        &["-O2", "-std=c++17", "-Wall", "-Wextra", "-Werror"],
        "wrapper.cpp",
        &lib,
        &exe,
    );
    let model = root.join("data/sample_walk.primo.json");
    let run = Command::new(&exe).arg(&model).output().unwrap();
    let text = String::from_utf8_lossy(&run.stdout).into_owned();
    assert!(
        run.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let first: Vec<f64> = text
        .lines()
        .next()
        .unwrap()
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect();
    let want = rust_heads(model.to_str().unwrap(), 1000, 1);
    for a in 0..4 {
        assert!((first[a] - want[0][a]).abs() < 1e-4, "{text} {want:?}");
    }
    assert!(
        text.contains("characters 1000, joined at 999, second at 0"),
        "{text}"
    );
    assert!(text.contains("refused: cadence must be within"), "{text}");
    assert!(text.contains("(status 1)"), "{text}");
}
