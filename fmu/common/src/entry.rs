//! What every entry point of either FMI layer does before its body: find the instance
//! behind the importer's pointer (NULL or not an instance of this model: an error
//! status with nothing to log to), convert C arrays (NULL with a non-zero count is an
//! error), and run the body inside `catch_unwind`, so that a panic becomes an error
//! status and a log message instead of aborting the importer.

use crate::state::Core;
use crate::{Logger, Model};
use std::ffi::c_void;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// A layer's instance phase (FMI 2.0 and 3.0 have different state machines).
pub trait Phase: Copy + std::fmt::Debug + 'static {
    /// The phase's code in a serialized FMU state.
    fn code(self) -> u8;
    fn from_code(code: u8) -> Option<Self>;
}

/// What differs between the layers where their instances and FMU states are alike.
#[derive(Debug)]
pub struct Flavor {
    /// Tags xor-ed into [`magic_of`] for an instance and for an FMU state.
    pub instance_tag: u64,
    pub snapshot_tag: u64,
    /// The first 8 bytes of a serialized FMU state.
    pub serial_magic: &'static [u8; 8],
    /// What the model's identity string is called: "GUID", "instantiation token".
    pub token_word: &'static str,
    /// How the standard spells the state: "FMUstate" (2.0), "FMUState" (3.0).
    pub state_word: &'static str,
    /// The name of the serialized-size function, for the buffer-size message.
    pub size_function: &'static str,
}

/// An instance as handed to the importer, of one layer: `#[repr(C)]`, `magic` first.
pub trait FmiInstance: Sized {
    type Model: Model;
    type Phase: Phase;
    /// The layer's `fmi2Status` / `fmi3Status`.
    type Status: Copy;
    const OK: Self::Status;
    const ERROR: Self::Status;
    const FLAVOR: Flavor;
    fn magic(&self) -> u64;
    fn core(&self) -> &Core<Self::Model, Self::Phase>;
    fn core_mut(&mut self) -> &mut Core<Self::Model, Self::Phase>;
    fn log(&self) -> &Logger;
    /// The model's identity (GUID, instantiation token) that a serialized state carries.
    fn token() -> String;
    /// Log `msg` as an error, enter the error phase, return the error status.
    fn fail(&mut self, msg: &str) -> Self::Status;
}

/// `impl FmiInstance for $instance<M>` and `impl Phase for $phase` for a layer whose
/// `$instance<M>` has the fields `magic`, `log`, `core` and an inherent `fail`, whose
/// `$phase` (a `#[repr(u8)]`-like enum) has `from_u8`, whose `$status` has `Ok` and
/// `Error`, and whose `$token::<M>()` is the model's identity string.
#[macro_export]
macro_rules! fmi_instance {
    ($instance:ident, $phase:ty, $status:ty, $flavor:expr, $token:ident) => {
        impl $crate::entry::Phase for $phase {
            fn code(self) -> u8 {
                self as u8
            }
            fn from_code(code: u8) -> Option<Self> {
                <$phase>::from_u8(code)
            }
        }

        impl<M: $crate::Model> $crate::entry::FmiInstance for $instance<M> {
            type Model = M;
            type Phase = $phase;
            type Status = $status;
            const OK: $status = <$status>::Ok;
            const ERROR: $status = <$status>::Error;
            const FLAVOR: $crate::entry::Flavor = $flavor;
            fn magic(&self) -> u64 {
                self.magic
            }
            fn core(&self) -> &$crate::state::Core<M, $phase> {
                &self.core
            }
            fn core_mut(&mut self) -> &mut $crate::state::Core<M, $phase> {
                &mut self.core
            }
            fn log(&self) -> &$crate::Logger {
                &self.log
            }
            fn token() -> String {
                $token::<M>()
            }
            fn fail(&mut self, msg: &str) -> $status {
                $instance::fail(self, msg)
            }
        }
    };
}

/// A per-model tag: FNV-1a of the identifier, xor a tag for the kind of object (each
/// layer has its own tags: an fmi2Component is not an fmi3Instance).
pub fn magic_of<M: Model>(kind: u64) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in M::INFO.identifier.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h ^ kind
}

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
