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
