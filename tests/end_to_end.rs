//! primo's end-to-end tests in one binary: one link and one test harness, so the tests of every
//! file run in parallel (README "Build time"). Each file is a module; run one with `cargo test
//! --release -p primo-cli --test end_to_end FILE::`.
#![allow(missing_docs)]

mod blender;
mod cli;
mod compare;
mod gltf;
mod robustness;
mod threejs;
mod viewer;

/// A file of `tests/` that is not declared above would never run.
#[test]
fn every_file_of_tests_is_a_module() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests");
    primo_test_support::assert_every_test_file_is_a_module(&dir, "end_to_end.rs");
}
