//! The C types of `fmi3PlatformTypes.h` and `fmi3FunctionTypes.h` (FMI 3.0).

use std::ffi::{c_char, c_void};

pub type Instance = *mut c_void;
pub type InstanceEnvironment = *mut c_void;
pub type FmuState = *mut c_void;
pub type ValueReference = u32;
pub type Float32 = f32;
pub type Float64 = f64;
pub type Int8 = i8;
pub type UInt8 = u8;
pub type Int16 = i16;
pub type UInt16 = u16;
pub type Int32 = i32;
pub type UInt32 = u32;
pub type Int64 = i64;
pub type UInt64 = u64;
/// `fmi3Boolean` is C `bool`.
pub type Boolean = bool;
pub type Char = c_char;
pub type FmiString = *const c_char;
pub type Byte = u8;
pub type Binary = *const u8;
/// `fmi3Clock` is C `bool`.
pub type Clock = bool;
/// `fmi3IntervalQualifier` and `fmi3DependencyKind` are C enums.
pub type IntervalQualifier = i32;
pub type DependencyKind = i32;

/// `fmi3Status`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
}

/// `fmi3LogMessageCallback` (not variadic: the message is plain text).
pub type LogMessageCallback =
    Option<unsafe extern "C" fn(InstanceEnvironment, Status, FmiString, FmiString)>;
/// `fmi3IntermediateUpdateCallback` (never called: no intermediate update).
pub type IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        InstanceEnvironment,
        Float64,
        Boolean,
        Boolean,
        Boolean,
        Boolean,
        *mut Boolean,
        *mut Float64,
    ),
>;
pub type ClockUpdateCallback = Option<unsafe extern "C" fn(InstanceEnvironment)>;
pub type LockPreemptionCallback = Option<unsafe extern "C" fn()>;
pub type UnlockPreemptionCallback = Option<unsafe extern "C" fn()>;

/// Keep `c_void` in scope for users of the aliases.
pub type Void = c_void;
