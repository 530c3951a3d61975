//! Status codes, the thread-local last error, panics caught at the boundary, and the checks
//! of what a caller passes (null pointers, strings, buffer lengths).

use std::cell::RefCell;
use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// What a call did. `PRIMO_STATUS_OK` (0) is success; on any other value
/// `primo_last_error` says what went wrong.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PrimoStatus {
    /// Success.
    Ok = 0,
    /// A null pointer, a string that is not UTF-8, a buffer of the wrong length, an index out
    /// of range or a parameter out of its range.
    InvalidArgument = 1,
    /// A file could not be read.
    Io = 2,
    /// A model file or character set is malformed or of an unknown format version.
    Model = 3,
    /// The runtime refused (a crowd set-up, an event line, a style name, ...).
    Runtime = 4,
    /// primo panicked (a bug: please report the message); the handle may be inconsistent.
    Panic = 5,
}

/// A failure inside the library: its status and its message.
#[derive(Debug)]
pub(crate) struct Failure {
    pub(crate) status: PrimoStatus,
    pub(crate) message: String,
}

pub(crate) type Result<T> = std::result::Result<T, Failure>;

pub(crate) fn invalid(message: impl Into<String>) -> Failure {
    Failure {
        status: PrimoStatus::InvalidArgument,
        message: message.into(),
    }
}

impl From<primo_runtime::RuntimeError> for Failure {
    fn from(e: primo_runtime::RuntimeError) -> Failure {
        Failure {
            status: PrimoStatus::Runtime,
            message: e.to_string(),
        }
    }
}

impl From<primo_model::ModelError> for Failure {
    fn from(e: primo_model::ModelError) -> Failure {
        let status = match e {
            primo_model::ModelError::Io { .. } => PrimoStatus::Io,
            _ => PrimoStatus::Model,
        };
        Failure {
            status,
            message: e.to_string(),
        }
    }
}

impl From<primo_dynamics::DynamicsError> for Failure {
    fn from(e: primo_dynamics::DynamicsError) -> Failure {
        Failure {
            status: PrimoStatus::Runtime,
            message: e.to_string(),
        }
    }
}

thread_local! {
    static LAST_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Run `f` at the boundary: its failure or panic becomes a status and the last error.
pub(crate) fn guard(f: impl FnOnce() -> Result<()>) -> PrimoStatus {
    let outcome = catch_unwind(AssertUnwindSafe(f));
    let (status, message) = match outcome {
        Ok(Ok(())) => return PrimoStatus::Ok,
        Ok(Err(e)) => (e.status, e.message),
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            (PrimoStatus::Panic, format!("primo panicked: {what}"))
        }
    };
    LAST_ERROR.with(|e| *e.borrow_mut() = message);
    status
}

/// A value-returning call at the boundary: `fallback` on failure or panic (no message is
/// kept: these calls only read).
pub(crate) fn guard_value<T>(fallback: T, f: impl FnOnce() -> Option<T>) -> T {
    catch_unwind(AssertUnwindSafe(f))
        .ok()
        .flatten()
        .unwrap_or(fallback)
}

/// Copy the message of the last failure on this thread into `buf` (`len` bytes, NUL
/// terminated, cut to fit) and return the bytes the whole message needs with its NUL (0
/// when no call has failed on this thread). A success does not clear it: read it right
/// after the call that failed. `buf` may be null when `len` is 0, to ask for
/// the length.
///
/// # Safety
/// `buf` must be null or point to `len` writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn primo_last_error(buf: *mut c_char, len: usize) -> usize {
    LAST_ERROR.with(|e| {
        let e = e.borrow();
        if e.is_empty() {
            return 0;
        }
        // SAFETY: the caller gives `len` writable bytes at `buf` (or null).
        unsafe { copy_string(&e, buf, len) };
        e.len() + 1
    })
}

/// Copy `s` into `buf` (`len` bytes), NUL terminated, cut to fit.
///
/// # Safety
/// `buf` must be null or point to `len` writable bytes.
pub(crate) unsafe fn copy_string(s: &str, buf: *mut c_char, len: usize) {
    if buf.is_null() || len == 0 {
        return;
    }
    let n = s.len().min(len - 1);
    // SAFETY: `n + 1 <= len` bytes are writable at `buf`; `s` does not overlap it.
    unsafe {
        std::ptr::copy_nonoverlapping(s.as_ptr().cast::<c_char>(), buf, n);
        *buf.add(n) = 0;
    }
}

/// Copy the name `s` out as every `..._name` function does: into `buf` (`len` bytes, NUL
/// terminated, cut to fit), and the bytes it needs with its NUL into `*needed` (when not null).
///
/// # Safety
/// `buf` must be null or point to `len` writable bytes; `needed` null or writable.
pub(crate) unsafe fn write_name(s: &str, buf: *mut c_char, len: usize, needed: *mut usize) {
    // SAFETY: per the function's contract.
    unsafe { copy_string(s, buf, len) };
    if !needed.is_null() {
        // SAFETY: per the function's contract.
        unsafe { needed.write(s.len() + 1) };
    }
}

/// The UTF-8 string at `p`, named `name` in errors.
///
/// # Safety
/// `p` must be null or a NUL-terminated string that lives for `'a`.
pub(crate) unsafe fn str_arg<'a>(p: *const c_char, name: &str) -> Result<&'a str> {
    if p.is_null() {
        return Err(invalid(format!("{name} is null")));
    }
    // SAFETY: the caller gives a NUL-terminated string.
    unsafe { CStr::from_ptr(p) }
        .to_str()
        .map_err(|e| invalid(format!("{name} is not UTF-8: {e}")))
}

/// The `len` elements at `p` (null allowed when `len` is 0), named `name` in errors.
///
/// # Safety
/// `p` must be null or point to `len` readable elements that live for `'a`.
pub(crate) unsafe fn slice_arg<'a, T>(p: *const T, len: usize, name: &str) -> Result<&'a [T]> {
    if p.is_null() {
        if len == 0 {
            return Ok(&[]);
        }
        return Err(invalid(format!("{name} is null with a length of {len}")));
    }
    check_buffer::<T>(p.is_aligned(), len, name)?;
    // SAFETY: the caller gives `len` readable elements; alignment and size checked.
    Ok(unsafe { std::slice::from_raw_parts(p, len) })
}

/// The `len` writable elements at `p`, named `name` in errors.
///
/// # Safety
/// `p` must be null or point to `len` writable elements that live for `'a`, not aliased.
pub(crate) unsafe fn slice_out<'a, T>(p: *mut T, len: usize, name: &str) -> Result<&'a mut [T]> {
    if p.is_null() {
        if len == 0 {
            return Ok(&mut []);
        }
        return Err(invalid(format!("{name} is null with a length of {len}")));
    }
    check_buffer::<T>(p.is_aligned(), len, name)?;
    // SAFETY: the caller gives `len` writable elements; alignment and size checked.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, len) })
}

/// Refuse a buffer that is not aligned for its elements or larger than memory can be.
fn check_buffer<T>(aligned: bool, len: usize, name: &str) -> Result<()> {
    if !aligned {
        return Err(invalid(format!(
            "{name} is not aligned to {} bytes",
            std::mem::align_of::<T>()
        )));
    }
    if len.saturating_mul(std::mem::size_of::<T>()) > isize::MAX as usize {
        return Err(invalid(format!("{name}: a length of {len} is too large")));
    }
    Ok(())
}

/// The object behind a handle, named `name` in errors.
///
/// # Safety
/// `p` must be null or a live handle of this type.
pub(crate) unsafe fn handle<'a, T>(p: *const T, name: &str) -> Result<&'a T> {
    // SAFETY: the caller gives a live handle (or null).
    unsafe { p.as_ref() }.ok_or_else(|| invalid(format!("{name} is null")))
}

/// The object behind a handle, mutable.
///
/// # Safety
/// `p` must be null or a live handle of this type, not used elsewhere meanwhile.
pub(crate) unsafe fn handle_mut<'a, T>(p: *mut T, name: &str) -> Result<&'a mut T> {
    // SAFETY: the caller gives a live handle (or null) used from one thread.
    unsafe { p.as_mut() }.ok_or_else(|| invalid(format!("{name} is null")))
}

/// Write `value` to the out-pointer `out`, named `name` in errors.
///
/// # Safety
/// `out` must be null or point to a writable `T`.
pub(crate) unsafe fn write_out<T>(out: *mut T, name: &str, value: T) -> Result<()> {
    if out.is_null() {
        return Err(invalid(format!("{name} is null")));
    }
    // SAFETY: the caller gives a writable `T`.
    unsafe { out.write(value) };
    Ok(())
}
