//! primo's criterion benchmarks (`benches/`) and its cross-checks against reference
//! implementations (`tests/`): linfa-svm's epsilon-SVR against primo's own SMO solver
//! (`primo_learn::svr`), bvh_anim's reader against `primo_bvh` on every shared clip it reads.
//!
//! Not a member of primo's workspace: `cargo test --workspace` would otherwise compile
//! criterion, linfa and bvh_anim for every newcomer's first test run. Run from this folder:
//! `cargo bench --bench svr`, `cargo test --release` (CI runs both: the benches are built, the
//! cross-checks run).
