//! primo's errors as Python exceptions.

use pyo3::exceptions::{PyFileNotFoundError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    primo,
    PrimoError,
    PyValueError,
    "An error reported by primo: malformed input (BVH, model or events text), an impossible \
     parameter (named as in primo's library API), a clip without a clear period, a primitive \
     below the quality gate, ... The message is primo's own."
);

/// A primo error with its message: `FileNotFoundError` when an operating-system error in its
/// cause chain says the file does not exist, `PrimoError` otherwise.
pub fn to_py(e: &(dyn std::error::Error + 'static)) -> PyErr {
    let message = e.to_string();
    let mut cause: Option<&(dyn std::error::Error + 'static)> = Some(e);
    while let Some(c) = cause {
        if let Some(io) = c.downcast_ref::<std::io::Error>()
            && io.kind() == std::io::ErrorKind::NotFound
        {
            return PyFileNotFoundError::new_err(message);
        }
        cause = c.source();
    }
    PrimoError::new_err(message)
}

/// `PrimoError` with a message of the binding's own (parameter checks).
pub fn invalid(name: &str, message: impl std::fmt::Display) -> PyErr {
    PrimoError::new_err(format!("invalid {name}: {message}"))
}

/// Convert a primo `Result` into a `PyResult`.
pub trait OrRaise<T> {
    /// The error as a Python exception ([`to_py`]).
    fn or_raise(self) -> PyResult<T>;
}

impl<T, E: std::error::Error + 'static> OrRaise<T> for Result<T, E> {
    fn or_raise(self) -> PyResult<T> {
        self.map_err(|e| to_py(&e))
    }
}

/// Run `f` with the GIL released, and turn a panic in it into `PrimoError` (a panic must not
/// cross into Python).
pub fn detached<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    F: FnOnce() -> PyResult<T> + Send,
    T: Send,
{
    py.detach(|| {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|payload| {
            let text = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(PrimoError::new_err(format!(
                "internal error in primo (please report it): {text}"
            )))
        })
    })
}
