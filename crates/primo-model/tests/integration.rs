//! primo-model's integration tests in one binary: one link and one test harness for the crate, so the
//! tests of every file run in parallel (README "Build time"). Each file is a module; run one
//! with `cargo test --release -p primo-model --test integration FILE::`.
#![allow(missing_docs)]

mod circle;
mod golden;

/// A file of `tests/` that is not declared above would never run.
#[test]
fn every_file_of_tests_is_a_module() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests");
    primo_test_support::assert_every_test_file_is_a_module(&dir, "integration.rs");
}
