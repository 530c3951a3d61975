//! Read-only numpy views of arrays that a frozen Python object owns (no copies).
#![allow(unsafe_code)]

use numpy::ndarray::{ArrayBase, Data, Dimension};
use numpy::{Element, PyArray, PyArrayMethods};
use pyo3::prelude::*;

/// A read-only numpy array over `data`, whose base object is `owner`, the Python object that
/// holds `data`.
///
/// `owner` must be an instance of a `#[pyclass(frozen)]` type that owns the memory of `data`
/// (a field, never mutated or reallocated after construction: frozen classes give out no
/// `&mut` access). The view keeps `owner` alive as its base, so the memory outlives it, and
/// it is marked non-writeable, so Python does not write into memory Rust reads through `&`.
pub fn readonly<'py, T, S, D>(
    owner: &Bound<'py, PyAny>,
    data: &ArrayBase<S, D>,
) -> Bound<'py, PyArray<T, D>>
where
    T: Element,
    S: Data<Elem = T>,
    D: Dimension,
{
    // SAFETY: see above: `owner` owns `data`'s memory, is frozen (the data is never mutated or
    // reallocated while it lives) and becomes the array's base, which keeps it alive as long
    // as the array.
    let array = unsafe { PyArray::borrow_from_array(data, owner.clone()) };
    array.readwrite().make_nonwriteable();
    array
}
