//! # primo-python
//!
//! The `primo` Python extension module (`primo._primo`, re-exported by `primo/__init__.py`):
//! primo's BVH reader, anechoic decomposition, training, crowds and stability analysis with
//! numpy arrays in and out. Built by maturin (`pip install ./python`); not a member of the
//! cargo workspace, so `cargo test --workspace` needs no Python.
//!
//! Every error of the primo crates becomes a `primo.PrimoError` (a `ValueError`) carrying
//! primo's message, or a `FileNotFoundError` for a missing file; a panic in primo's code is
//! caught at the boundary and raised as `PrimoError` too.

use pyo3::prelude::*;

mod bvh;
mod crowd;
mod decompose;
mod dynamics;
mod error;
mod json;
mod sequence;
mod train;
mod views;

pub use error::PrimoError;

/// The `primo._primo` module.
#[pymodule]
fn _primo(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("PrimoError", m.py().get_type::<PrimoError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<bvh::Bvh>()?;
    m.add_class::<decompose::Decomposition>()?;
    m.add_class::<train::Model>()?;
    m.add_class::<crowd::Crowd>()?;
    m.add_function(wrap_pyfunction!(bvh::read_bvh, m)?)?;
    m.add_function(wrap_pyfunction!(bvh::parse_bvh, m)?)?;
    m.add_function(wrap_pyfunction!(decompose::decompose, m)?)?;
    m.add_function(wrap_pyfunction!(train::train, m)?)?;
    m.add_function(wrap_pyfunction!(train::load_model, m)?)?;
    m.add_function(wrap_pyfunction!(dynamics::stability, m)?)?;
    m.add_function(wrap_pyfunction!(dynamics::sync_rate, m)?)?;
    m.add_function(wrap_pyfunction!(sequence::play_sequence, m)?)?;
    m.add_function(wrap_pyfunction!(sequence::arbitration_bounds, m)?)?;
    Ok(())
}
