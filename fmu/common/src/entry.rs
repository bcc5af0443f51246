//! What every entry point of either FMI layer does before its body: find the instance
//! behind the importer's pointer (NULL or not an instance of this model: an error
//! status with nothing to log to), convert C arrays (NULL with a non-zero count is an
//! error), and run the body inside `catch_unwind`, so that a panic becomes an error
//! status and a log message instead of aborting the importer.

use crate::instance::{magic_of, FmiInstance};
use std::ffi::c_void;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// The instance behind `c`, if it is one of this layer and model.
///
/// # Safety
/// `c` must be NULL or a pointer made by the layer's instantiate and not yet freed.
pub unsafe fn instance<'a, I: FmiInstance>(c: *mut c_void) -> Option<&'a mut I> {
    let p = c as *mut I;
    if p.is_null() || (*p).magic() != magic_of::<I::Model>(I::FLAVOR.instance_tag) {
        return None;
    }
    Some(&mut *p)
}

/// The message of a caught panic.
pub fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Run `f` on the instance behind `c` with panics caught.
///
/// # Safety
/// As [`instance`].
pub unsafe fn guarded<I: FmiInstance>(
    c: *mut c_void,
    function: &str,
    f: impl FnOnce(&mut I) -> I::Status,
) -> I::Status {
    let Some(inst) = instance::<I>(c) else {
        return I::ERROR;
    };
    let p: *mut I = inst;
    match catch_unwind(AssertUnwindSafe(|| f(&mut *p))) {
        Ok(s) => s,
        Err(e) => {
            let msg = format!("{function}: internal error (panic): {}", panic_message(&*e));
            (*p).fail(&msg)
        }
    }
}

/// A C array that is NULL with a non-zero length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NullArray;

/// A C array as a slice; `Err` if it is NULL with a non-zero length.
///
/// # Safety
/// A non-NULL `ptr` must point to `n` valid elements.
pub unsafe fn slice<'a, T>(ptr: *const T, n: usize) -> Result<&'a [T], NullArray> {
    if n == 0 {
        Ok(&[])
    } else if ptr.is_null() {
        Err(NullArray)
    } else {
        Ok(std::slice::from_raw_parts(ptr, n))
    }
}

/// # Safety
/// As [`slice()`], writable.
pub unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize) -> Result<&'a mut [T], NullArray> {
    if n == 0 {
        Ok(&mut [])
    } else if ptr.is_null() {
        Err(NullArray)
    } else {
        Ok(std::slice::from_raw_parts_mut(ptr, n))
    }
}
