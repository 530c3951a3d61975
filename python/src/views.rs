//! Read-only numpy views of arrays that a frozen Python object owns (no copies).
#![allow(unsafe_code)]

use numpy::ndarray::{ArrayView, Dimension};
use numpy::{Element, PyArray, PyArrayMethods};
use pyo3::PyClass;
use pyo3::prelude::*;
use pyo3::pyclass::boolean_struct::True;

/// A read-only numpy array over the array that `field` picks out of `owner`, with `owner` as
/// its base object.
///
/// Sound for every caller, which is why this function is safe: `owner` is a
/// `#[pyclass(frozen)]` object (the bound `Frozen = True`: Python and Rust get only `&`
/// access to it, so its fields are never mutated or reallocated while it lives), `field`
/// borrows the data from `&C` (the view's lifetime is the borrow's) (so the memory is inside the object, or owned by it), the
/// view keeps `owner` alive as its base, and it is marked non-writeable, so Python does not
/// write into memory Rust reads through `&`.
pub fn readonly<'py, C, T, D>(
    owner: &Bound<'py, C>,
    field: impl for<'a> FnOnce(&'a C) -> PyResult<ArrayView<'a, T, D>>,
) -> PyResult<Bound<'py, PyArray<T, D>>>
where
    C: PyClass<Frozen = True> + Sync,
    T: Element,
    D: Dimension,
{
    let data = field(owner.get())?;
    // SAFETY: see above: `data` lives in memory `owner` owns, `owner` is frozen (the data is
    // never mutated or reallocated while it lives) and becomes the array's base, which keeps
    // it alive as long as the array.
    let array = unsafe { PyArray::borrow_from_array(&data, owner.clone().into_any()) };
    array.readwrite().make_nonwriteable();
    Ok(array)
}
