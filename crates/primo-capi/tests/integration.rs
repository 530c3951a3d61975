//! primo-capi's integration tests in one binary: one link and one test harness for the crate, so the
//! tests of every file run in parallel (README "Build time"). Each file is a module; run one
//! with `cargo test --release -p primo-capi --test integration FILE::`.
#![allow(missing_docs)]

mod api;
mod c_example;
