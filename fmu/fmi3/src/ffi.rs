//! The FMI 3.0 entry points as generic functions over a [`Model`];
//! [`export_fmi3!`](crate::export_fmi3) instantiates every function of the FMI 3.0
//! API (common, Co-Simulation, and the Model Exchange / Scheduled Execution ones,
//! which fail with a logged reason) as `#[no_mangle]` symbols.
//!
//! As in the FMI 2.0 layer: every entry point checks the instance pointer (NULL or
//! not an instance of this model: fmi3Error, nothing to log to), converts the C
//! arrays (NULL with a non-zero count: fmi3Error) and runs inside `catch_unwind`,
//! so a panic becomes fmi3Error and a log message. `resourcePath` is not used (NULL
//! is fine); instances and FMU states are Rust allocations.

use crate::types::*;
use crate::xml::token;
use std::ffi::{c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use uav_erg_fmu_common::entry::{self, slice, slice_mut};
use uav_erg_fmu_common::logger::{c_string, Logger, Severity, Sink, EVENTS};
use uav_erg_fmu_common::state;
use uav_erg_fmu_common::Model;

/// # Safety
/// `c` must be NULL or a pointer returned by `instantiate_co_simulation::<M>` and not yet freed.
unsafe fn instance<'a, M: Model>(c: Instance) -> Option<&'a mut crate::instance::Instance<M>> {
    entry::instance::<crate::instance::Instance<M>>(c)
}

/// Run `f` on the instance behind `c` with panics caught.
///
/// # Safety
/// As [`instance`].
unsafe fn guarded<M: Model>(
    c: Instance,
    function: &str,
    f: impl FnOnce(&mut crate::instance::Instance<M>) -> Status,
) -> Status {
    entry::guarded::<crate::instance::Instance<M>>(c, function, f)
}

/// # Safety
/// `s` must be NULL or a NUL-terminated string.
unsafe fn string(s: FmiString) -> Option<String> {
    if s.is_null() {
        None
    } else {
        Some(CStr::from_ptr(s).to_string_lossy().into_owned())
    }
}

/// The FMI 3.0 log sink: `fmi3LogMessageCallback(env, status, category, message)`,
/// the message as plain text (no printf formatting in FMI 3.0).
///
/// # Safety
/// `sink.callback` must be an `fmi3LogMessageCallback`.
unsafe fn emit_fmi3(
    sink: &Sink,
    _instance: &CString,
    severity: Severity,
    category: &str,
    message: &str,
) {
    // SAFETY: made from an fmi3LogMessageCallback in `instantiate_co_simulation`.
    let cb: unsafe extern "C" fn(InstanceEnvironment, Status, FmiString, FmiString) =
        std::mem::transmute(sink.callback);
    let status = match severity {
        Severity::Ok => Status::Ok,
        Severity::Warning => Status::Warning,
        Severity::Error => Status::Error,
    };
    let cat = c_string(category);
    let msg = c_string(message);
    cb(sink.env, status, cat.as_ptr(), msg.as_ptr());
}

fn logger(log: LogMessageCallback, env: InstanceEnvironment, name: &str, on: bool) -> Logger {
    let sink = log.map(|l| Sink {
        emit: emit_fmi3,
        callback: l as *const c_void,
        env,
    });
    Logger::new(sink, name, on)
}

pub extern "C" fn get_version() -> FmiString {
    c"3.0".as_ptr()
}

/// `fmi3InstantiateCoSimulation`: NULL on a wrong token, a missing instance name or
/// `eventModeUsed` (each logged when a logger was given).
///
/// # Safety
/// Pointers as the FMI standard says; `resource` and `log` may be NULL.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_co_simulation<M: Model>(
    name: FmiString,
    tok: FmiString,
    _resource: FmiString,
    _visible: Boolean,
    logging_on: Boolean,
    event_mode_used: Boolean,
    _early_return_allowed: Boolean,
    _required: *const ValueReference,
    _n_required: usize,
    env: InstanceEnvironment,
    log: LogMessageCallback,
    _intermediate: IntermediateUpdateCallback,
) -> Instance {
    let r = catch_unwind(AssertUnwindSafe(|| {
        let inst_name = string(name);
        let log = logger(log, env, inst_name.as_deref().unwrap_or(""), logging_on);
        if inst_name.is_none() {
            log.error("fmi3InstantiateCoSimulation: instanceName is NULL");
            return std::ptr::null_mut();
        }
        if event_mode_used {
            log.error(
                "fmi3InstantiateCoSimulation: eventModeUsed = true, but hasEventMode is false",
            );
            return std::ptr::null_mut();
        }
        let want = token::<M>();
        match string(tok) {
            Some(g) if g == want => {}
            g => {
                log.error(&format!(
                    "fmi3InstantiateCoSimulation: instantiationToken = {g:?} does not match this binary's {want}"
                ));
                return std::ptr::null_mut();
            }
        }
        log.debug(
            EVENTS,
            &format!(
                "instantiated {} {} (FMI 3.0)",
                M::INFO.identifier,
                M::INFO.version
            ),
        );
        Box::into_raw(Box::new(crate::instance::Instance::<M>::new(log))) as Instance
    }));
    r.unwrap_or(std::ptr::null_mut())
}

/// `fmi3InstantiateModelExchange` / `fmi3InstantiateScheduledExecution`: NULL, with
/// the reason logged.
///
/// # Safety
/// Pointers as the FMI standard says.
pub unsafe fn instantiate_other<M: Model>(
    function: &str,
    name: FmiString,
    env: InstanceEnvironment,
    log: LogMessageCallback,
) -> Instance {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let inst_name = string(name).unwrap_or_default();
        logger(log, env, &inst_name, false).error(&format!(
            "{function}: {} supports Co-Simulation only",
            M::INFO.identifier
        ));
    }));
    std::ptr::null_mut()
}

/// # Safety
/// `c` as `instance`; it must not be used afterwards.
pub unsafe fn free_instance<M: Model>(c: Instance) {
    if let Some(inst) = instance::<M>(c) {
        let _ = catch_unwind(AssertUnwindSafe(|| {
            inst.log.debug(EVENTS, "freeing the instance");
            inst.magic = 0;
            drop(Box::from_raw(inst as *mut crate::instance::Instance<M>));
        }));
    }
}

/// # Safety
/// FMI pointers.
pub unsafe fn set_debug_logging<M: Model>(
    c: Instance,
    on: Boolean,
    n: usize,
    categories: *const FmiString,
) -> Status {
    guarded::<M>(c, "fmi3SetDebugLogging", |inst| {
        let Ok(cats) = slice(categories, n) else {
            return inst.fail("fmi3SetDebugLogging: categories is NULL");
        };
        let mut names = Vec::with_capacity(n);
        for p in cats {
            match string(*p) {
                Some(s) => names.push(s),
                None => return inst.fail("fmi3SetDebugLogging: a category is NULL"),
            }
        }
        inst.set_debug_logging(on, &names)
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn enter_initialization_mode<M: Model>(
    c: Instance,
    _tolerance_defined: Boolean,
    _tolerance: Float64,
    start: Float64,
    stop_defined: Boolean,
    stop: Float64,
) -> Status {
    guarded::<M>(c, "fmi3EnterInitializationMode", |i| {
        i.enter_initialization_mode(start, stop_defined.then_some(stop))
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn simple<M: Model>(
    c: Instance,
    function: &str,
    f: impl FnOnce(&mut crate::instance::Instance<M>) -> Status,
) -> Status {
    guarded::<M>(c, function, f)
}

/// # Safety
/// FMI pointers.
pub unsafe fn get_float64<M: Model>(
    c: Instance,
    vr: *const ValueReference,
    nvr: usize,
    v: *mut Float64,
    n: usize,
) -> Status {
    guarded::<M>(c, "fmi3GetFloat64", |inst| {
        match (slice(vr, nvr), slice_mut(v, n)) {
            (Ok(vrs), Ok(out)) => inst.get_float64(vrs, out),
            _ => inst.fail("fmi3GetFloat64: a NULL array with a non-zero count"),
        }
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn set_float64<M: Model>(
    c: Instance,
    vr: *const ValueReference,
    nvr: usize,
    v: *const Float64,
    n: usize,
) -> Status {
    guarded::<M>(c, "fmi3SetFloat64", |inst| {
        match (slice(vr, nvr), slice(v, n)) {
            (Ok(vrs), Ok(vals)) => inst.set_float64(vrs, vals),
            _ => inst.fail("fmi3SetFloat64: a NULL array with a non-zero count"),
        }
    })
}

/// fmi3GetInt32 / fmi3GetUInt64.
///
/// # Safety
/// FMI pointers.
pub unsafe fn get_integers<M: Model, T: TryFrom<i32> + Default>(
    c: Instance,
    function: &str,
    ty: &str,
    vr: *const ValueReference,
    nvr: usize,
    v: *mut T,
    n: usize,
) -> Status {
    guarded::<M>(c, function, |inst| {
        match (slice(vr, nvr), slice_mut(v, n)) {
            (Ok(vrs), Ok(out)) => match inst.get_integers(function, ty, vrs, n) {
                Ok((vals, status)) => {
                    for (o, x) in out.iter_mut().zip(vals) {
                        *o = T::try_from(x).unwrap_or_default();
                    }
                    status
                }
                Err(s) => s,
            },
            _ => inst.fail(&format!("{function}: a NULL array with a non-zero count")),
        }
    })
}

/// fmi3SetInt32 / fmi3SetUInt64 (values converted to f64 exactly: |x| < 2^53 is
/// checked against the row's range).
///
/// # Safety
/// FMI pointers.
pub unsafe fn set_integers<M: Model, T: Copy + Into<i128>>(
    c: Instance,
    function: &str,
    ty: &str,
    vr: *const ValueReference,
    nvr: usize,
    v: *const T,
    n: usize,
) -> Status {
    guarded::<M>(c, function, |inst| match (slice(vr, nvr), slice(v, n)) {
        (Ok(vrs), Ok(vals)) => {
            let xs: Vec<f64> = vals
                .iter()
                .map(|x| {
                    let i: i128 = (*x).into();
                    i.clamp(-(1 << 53), 1 << 53) as f64
                })
                .collect();
            inst.set_integers(function, ty, vrs, &xs)
        }
        _ => inst.fail(&format!("{function}: a NULL array with a non-zero count")),
    })
}

/// Get/Set of a type these FMUs have no variable of.
///
/// # Safety
/// FMI pointers.
pub unsafe fn no_such<M: Model>(
    c: Instance,
    function: &str,
    vr: *const ValueReference,
    nvr: usize,
    mask: u8,
) -> Status {
    guarded::<M>(c, function, |inst| match slice(vr, nvr) {
        Ok(vrs) => inst.no_such_variables(function, vrs, mask),
        Err(_) => inst.fail(&format!("{function}: valueReferences is NULL")),
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn get_fmu_state<M: Model>(c: Instance, state: *mut FmuState) -> Status {
    let f = "fmi3GetFMUState";
    guarded::<M>(c, f, |inst| state::get(inst, f, state))
}

/// # Safety
/// FMI pointers.
pub unsafe fn set_fmu_state<M: Model>(c: Instance, s: FmuState) -> Status {
    let f = "fmi3SetFMUState";
    guarded::<M>(c, f, |inst| state::set(inst, f, s))
}

/// # Safety
/// FMI pointers.
pub unsafe fn free_fmu_state<M: Model>(c: Instance, state: *mut FmuState) -> Status {
    let f = "fmi3FreeFMUState";
    guarded::<M>(c, f, |inst| state::free(inst, f, state))
}

/// # Safety
/// FMI pointers.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: Instance,
    s: FmuState,
    size: *mut usize,
) -> Status {
    let f = "fmi3SerializedFMUStateSize";
    guarded::<M>(c, f, |inst| state::serialized_size(inst, f, s, size))
}

/// # Safety
/// FMI pointers.
pub unsafe fn serialize_fmu_state<M: Model>(
    c: Instance,
    s: FmuState,
    buf: *mut Byte,
    size: usize,
) -> Status {
    let f = "fmi3SerializeFMUState";
    guarded::<M>(c, f, |inst| state::serialize(inst, f, s, buf, size))
}

/// # Safety
/// FMI pointers.
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: Instance,
    buf: *const Byte,
    size: usize,
    state: *mut FmuState,
) -> Status {
    let f = "fmi3DeserializeFMUState";
    guarded::<M>(c, f, |inst| state::deserialize(inst, f, buf, size, state))
}

/// `fmi3DoStep`: eventHandlingNeeded, terminateSimulation and earlyReturn are
/// always false; lastSuccessfulTime is the end of the step (or the current time on
/// an error). The output pointers may be NULL.
///
/// # Safety
/// FMI pointers.
#[allow(clippy::too_many_arguments)]
pub unsafe fn do_step<M: Model>(
    c: Instance,
    t: Float64,
    h: Float64,
    _no_set_prior: Boolean,
    event_handling_needed: *mut Boolean,
    terminate_simulation: *mut Boolean,
    early_return: *mut Boolean,
    last_successful_time: *mut Float64,
) -> Status {
    guarded::<M>(c, "fmi3DoStep", |inst| {
        for p in [event_handling_needed, terminate_simulation, early_return] {
            if !p.is_null() {
                *p = false;
            }
        }
        let r = inst.do_step(t, h);
        if !last_successful_time.is_null() {
            *last_successful_time = inst.core.time;
        }
        match r {
            Ok(_) => Status::Ok,
            Err(s) => s,
        }
    })
}

/// A function this FMU does not support: fmi3Error and the reason logged.
///
/// # Safety
/// FMI pointers.
pub unsafe fn unsupported<M: Model>(c: Instance, function: &str, why: &str) -> Status {
    guarded::<M>(c, function, |inst| {
        inst.fail(&format!("{function} is not supported: {why}"))
    })
}

/// Export every FMI 3.0 function for model type `$model`. Use once per cdylib (it
/// may sit beside `export_fmi2!`: the symbol names differ).
#[macro_export]
macro_rules! export_fmi3 {
    ($model:ty) => {
        mod __fmi3_exports {
            #![allow(clippy::missing_safety_doc, non_snake_case, clippy::too_many_arguments)]
            use super::*;
            use $crate::ffi;
            use $crate::types::*;
            type M = $model;

            #[no_mangle]
            pub extern "C" fn fmi3GetVersion() -> FmiString {
                ffi::get_version()
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetDebugLogging(
                c: Instance,
                on: Boolean,
                n: usize,
                cats: *const FmiString,
            ) -> Status {
                ffi::set_debug_logging::<M>(c, on, n, cats)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
                name: FmiString,
                tok: FmiString,
                res: FmiString,
                visible: Boolean,
                logging: Boolean,
                event_mode: Boolean,
                early: Boolean,
                req: *const ValueReference,
                nreq: usize,
                env: InstanceEnvironment,
                log: LogMessageCallback,
                iu: IntermediateUpdateCallback,
            ) -> Instance {
                ffi::instantiate_co_simulation::<M>(
                    name, tok, res, visible, logging, event_mode, early, req, nreq, env, log, iu,
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3InstantiateModelExchange(
                name: FmiString,
                _tok: FmiString,
                _res: FmiString,
                _visible: Boolean,
                _logging: Boolean,
                env: InstanceEnvironment,
                log: LogMessageCallback,
            ) -> Instance {
                ffi::instantiate_other::<M>("fmi3InstantiateModelExchange", name, env, log)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
                name: FmiString,
                _tok: FmiString,
                _res: FmiString,
                _visible: Boolean,
                _logging: Boolean,
                env: InstanceEnvironment,
                log: LogMessageCallback,
                _cu: ClockUpdateCallback,
                _lp: LockPreemptionCallback,
                _up: UnlockPreemptionCallback,
            ) -> Instance {
                ffi::instantiate_other::<M>("fmi3InstantiateScheduledExecution", name, env, log)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3FreeInstance(c: Instance) {
                ffi::free_instance::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterInitializationMode(
                c: Instance,
                td: Boolean,
                tol: Float64,
                t0: Float64,
                sd: Boolean,
                t1: Float64,
            ) -> Status {
                ffi::enter_initialization_mode::<M>(c, td, tol, t0, sd, t1)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3ExitInitializationMode(c: Instance) -> Status {
                ffi::simple::<M>(c, "fmi3ExitInitializationMode", |i| i.exit_initialization_mode())
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterConfigurationMode(c: Instance) -> Status {
                ffi::simple::<M>(c, "fmi3EnterConfigurationMode", |i| i.enter_configuration_mode())
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3ExitConfigurationMode(c: Instance) -> Status {
                ffi::simple::<M>(c, "fmi3ExitConfigurationMode", |i| i.exit_configuration_mode())
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3Terminate(c: Instance) -> Status {
                ffi::simple::<M>(c, "fmi3Terminate", |i| i.terminate())
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3Reset(c: Instance) -> Status {
                ffi::simple::<M>(c, "fmi3Reset", |i| i.reset())
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetFloat64(
                c: Instance,
                vr: *const ValueReference,
                nvr: usize,
                v: *mut Float64,
                n: usize,
            ) -> Status {
                ffi::get_float64::<M>(c, vr, nvr, v, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetFloat64(
                c: Instance,
                vr: *const ValueReference,
                nvr: usize,
                v: *const Float64,
                n: usize,
            ) -> Status {
                ffi::set_float64::<M>(c, vr, nvr, v, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetInt32(
                c: Instance,
                vr: *const ValueReference,
                nvr: usize,
                v: *mut Int32,
                n: usize,
            ) -> Status {
                ffi::get_integers::<M, Int32>(c, "fmi3GetInt32", "Int32", vr, nvr, v, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetInt32(
                c: Instance,
                vr: *const ValueReference,
                nvr: usize,
                v: *const Int32,
                n: usize,
            ) -> Status {
                ffi::set_integers::<M, Int32>(c, "fmi3SetInt32", "Int32", vr, nvr, v, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetUInt64(
                c: Instance,
                vr: *const ValueReference,
                nvr: usize,
                v: *mut UInt64,
                n: usize,
            ) -> Status {
                ffi::get_integers::<M, UInt64>(c, "fmi3GetUInt64", "UInt64", vr, nvr, v, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetUInt64(
                c: Instance,
                vr: *const ValueReference,
                nvr: usize,
                v: *const UInt64,
                n: usize,
            ) -> Status {
                ffi::set_integers::<M, UInt64>(c, "fmi3SetUInt64", "UInt64", vr, nvr, v, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetFMUState(c: Instance, s: *mut FmuState) -> Status {
                ffi::get_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetFMUState(c: Instance, s: FmuState) -> Status {
                ffi::set_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3FreeFMUState(c: Instance, s: *mut FmuState) -> Status {
                ffi::free_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
                c: Instance,
                s: FmuState,
                size: *mut usize,
            ) -> Status {
                ffi::serialized_fmu_state_size::<M>(c, s, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SerializeFMUState(
                c: Instance,
                s: FmuState,
                buf: *mut Byte,
                size: usize,
            ) -> Status {
                ffi::serialize_fmu_state::<M>(c, s, buf, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3DeserializeFMUState(
                c: Instance,
                buf: *const Byte,
                size: usize,
                s: *mut FmuState,
            ) -> Status {
                ffi::deserialize_fmu_state::<M>(c, buf, size, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3DoStep(
                c: Instance,
                t: Float64,
                h: Float64,
                no_prior: Boolean,
                ehn: *mut Boolean,
                term: *mut Boolean,
                early: *mut Boolean,
                last: *mut Float64,
            ) -> Status {
                ffi::do_step::<M>(c, t, h, no_prior, ehn, term, early, last)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetFloat32(c: Instance, vr: *const ValueReference, nvr: usize, _v: *mut Float32, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3GetFloat32", vr, nvr, $crate::instance::mask::GET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetFloat32(c: Instance, vr: *const ValueReference, nvr: usize, _v: *const Float32, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3SetFloat32", vr, nvr, $crate::instance::mask::SET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetInt8(c: Instance, vr: *const ValueReference, nvr: usize, _v: *mut Int8, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3GetInt8", vr, nvr, $crate::instance::mask::GET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetInt8(c: Instance, vr: *const ValueReference, nvr: usize, _v: *const Int8, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3SetInt8", vr, nvr, $crate::instance::mask::SET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetUInt8(c: Instance, vr: *const ValueReference, nvr: usize, _v: *mut UInt8, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3GetUInt8", vr, nvr, $crate::instance::mask::GET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetUInt8(c: Instance, vr: *const ValueReference, nvr: usize, _v: *const UInt8, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3SetUInt8", vr, nvr, $crate::instance::mask::SET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetInt16(c: Instance, vr: *const ValueReference, nvr: usize, _v: *mut Int16, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3GetInt16", vr, nvr, $crate::instance::mask::GET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetInt16(c: Instance, vr: *const ValueReference, nvr: usize, _v: *const Int16, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3SetInt16", vr, nvr, $crate::instance::mask::SET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetUInt16(c: Instance, vr: *const ValueReference, nvr: usize, _v: *mut UInt16, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3GetUInt16", vr, nvr, $crate::instance::mask::GET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetUInt16(c: Instance, vr: *const ValueReference, nvr: usize, _v: *const UInt16, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3SetUInt16", vr, nvr, $crate::instance::mask::SET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetUInt32(c: Instance, vr: *const ValueReference, nvr: usize, _v: *mut UInt32, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3GetUInt32", vr, nvr, $crate::instance::mask::GET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetUInt32(c: Instance, vr: *const ValueReference, nvr: usize, _v: *const UInt32, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3SetUInt32", vr, nvr, $crate::instance::mask::SET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetInt64(c: Instance, vr: *const ValueReference, nvr: usize, _v: *mut Int64, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3GetInt64", vr, nvr, $crate::instance::mask::GET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetInt64(c: Instance, vr: *const ValueReference, nvr: usize, _v: *const Int64, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3SetInt64", vr, nvr, $crate::instance::mask::SET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetBoolean(c: Instance, vr: *const ValueReference, nvr: usize, _v: *mut Boolean, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3GetBoolean", vr, nvr, $crate::instance::mask::GET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetBoolean(c: Instance, vr: *const ValueReference, nvr: usize, _v: *const Boolean, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3SetBoolean", vr, nvr, $crate::instance::mask::SET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetString(c: Instance, vr: *const ValueReference, nvr: usize, _v: *mut FmiString, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3GetString", vr, nvr, $crate::instance::mask::GET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetString(c: Instance, vr: *const ValueReference, nvr: usize, _v: *const FmiString, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3SetString", vr, nvr, $crate::instance::mask::SET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetBinary(c: Instance, vr: *const ValueReference, nvr: usize, _s: *mut usize, _v: *mut Binary, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3GetBinary", vr, nvr, $crate::instance::mask::GET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetBinary(c: Instance, vr: *const ValueReference, nvr: usize, _s: *const usize, _v: *const Binary, _n: usize) -> Status {
                ffi::no_such::<M>(c, "fmi3SetBinary", vr, nvr, $crate::instance::mask::SET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetClock(c: Instance, vr: *const ValueReference, nvr: usize, _v: *mut Clock) -> Status {
                ffi::no_such::<M>(c, "fmi3GetClock", vr, nvr, $crate::instance::mask::GET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetClock(c: Instance, vr: *const ValueReference, nvr: usize, _v: *const Clock) -> Status {
                ffi::no_such::<M>(c, "fmi3SetClock", vr, nvr, $crate::instance::mask::SET)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterEventMode(c: Instance) -> Status {
                ffi::unsupported::<M>(c, "fmi3EnterEventMode", "hasEventMode is false: the FMU runs in Step Mode from fmi3ExitInitializationMode to fmi3Terminate")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterStepMode(c: Instance) -> Status {
                ffi::unsupported::<M>(c, "fmi3EnterStepMode", "hasEventMode is false: the FMU runs in Step Mode from fmi3ExitInitializationMode to fmi3Terminate (fmi3EnterStepMode leaves Event Mode, which this FMU never enters)")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(c: Instance, _vr: ValueReference, _n: *mut usize) -> Status {
                ffi::unsupported::<M>(c, "fmi3GetNumberOfVariableDependencies", "variable dependencies are given in modelDescription.xml (ModelStructure) only")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetVariableDependencies(c: Instance, _d: ValueReference, _ed: *mut usize, _i: *mut ValueReference, _ei: *mut usize, _k: *mut DependencyKind, _n: usize) -> Status {
                ffi::unsupported::<M>(c, "fmi3GetVariableDependencies", "variable dependencies are given in modelDescription.xml (ModelStructure) only")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetDirectionalDerivative(c: Instance, _u: *const ValueReference, _nu: usize, _k: *const ValueReference, _nk: usize, _s: *const Float64, _ns: usize, _o: *mut Float64, _no: usize) -> Status {
                ffi::unsupported::<M>(c, "fmi3GetDirectionalDerivative", "providesDirectionalDerivatives is false (a sampled controller / an RK4 plant has no useful partial derivatives here)")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetAdjointDerivative(c: Instance, _u: *const ValueReference, _nu: usize, _k: *const ValueReference, _nk: usize, _s: *const Float64, _ns: usize, _o: *mut Float64, _no: usize) -> Status {
                ffi::unsupported::<M>(c, "fmi3GetAdjointDerivative", "providesAdjointDerivatives is false")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetIntervalDecimal(c: Instance, _vr: *const ValueReference, _n: usize, _i: *mut Float64, _q: *mut IntervalQualifier) -> Status {
                ffi::unsupported::<M>(c, "fmi3GetIntervalDecimal", "the FMU has no clocks")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetIntervalFraction(c: Instance, _vr: *const ValueReference, _n: usize, _cn: *mut UInt64, _r: *mut UInt64, _q: *mut IntervalQualifier) -> Status {
                ffi::unsupported::<M>(c, "fmi3GetIntervalFraction", "the FMU has no clocks")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetShiftDecimal(c: Instance, _vr: *const ValueReference, _n: usize, _s: *mut Float64) -> Status {
                ffi::unsupported::<M>(c, "fmi3GetShiftDecimal", "the FMU has no clocks")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetShiftFraction(c: Instance, _vr: *const ValueReference, _n: usize, _cn: *mut UInt64, _r: *mut UInt64) -> Status {
                ffi::unsupported::<M>(c, "fmi3GetShiftFraction", "the FMU has no clocks")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetIntervalDecimal(c: Instance, _vr: *const ValueReference, _n: usize, _i: *const Float64) -> Status {
                ffi::unsupported::<M>(c, "fmi3SetIntervalDecimal", "the FMU has no clocks")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetIntervalFraction(c: Instance, _vr: *const ValueReference, _n: usize, _cn: *const UInt64, _r: *const UInt64) -> Status {
                ffi::unsupported::<M>(c, "fmi3SetIntervalFraction", "the FMU has no clocks")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetShiftDecimal(c: Instance, _vr: *const ValueReference, _n: usize, _s: *const Float64) -> Status {
                ffi::unsupported::<M>(c, "fmi3SetShiftDecimal", "the FMU has no clocks")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetShiftFraction(c: Instance, _vr: *const ValueReference, _n: usize, _cn: *const UInt64, _r: *const UInt64) -> Status {
                ffi::unsupported::<M>(c, "fmi3SetShiftFraction", "the FMU has no clocks")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(c: Instance) -> Status {
                ffi::unsupported::<M>(c, "fmi3EvaluateDiscreteStates", "providesEvaluateDiscreteStates is false")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3UpdateDiscreteStates(c: Instance, _a: *mut Boolean, _b: *mut Boolean, _cc: *mut Boolean, _d: *mut Boolean, _e: *mut Boolean, _f: *mut Float64) -> Status {
                ffi::unsupported::<M>(c, "fmi3UpdateDiscreteStates", "hasEventMode is false: the FMU runs in Step Mode from fmi3ExitInitializationMode to fmi3Terminate")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(c: Instance) -> Status {
                ffi::unsupported::<M>(c, "fmi3EnterContinuousTimeMode", "the FMU is Co-Simulation only (no ModelExchange element)")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3CompletedIntegratorStep(c: Instance, _a: Boolean, _b: *mut Boolean, _cc: *mut Boolean) -> Status {
                ffi::unsupported::<M>(c, "fmi3CompletedIntegratorStep", "the FMU is Co-Simulation only (no ModelExchange element)")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetTime(c: Instance, _t: Float64) -> Status {
                ffi::unsupported::<M>(c, "fmi3SetTime", "the FMU is Co-Simulation only (no ModelExchange element)")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetContinuousStates(c: Instance, _x: *const Float64, _n: usize) -> Status {
                ffi::unsupported::<M>(c, "fmi3SetContinuousStates", "the FMU is Co-Simulation only (no ModelExchange element)")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(c: Instance, _x: *mut Float64, _n: usize) -> Status {
                ffi::unsupported::<M>(c, "fmi3GetContinuousStateDerivatives", "the FMU is Co-Simulation only (no ModelExchange element)")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetEventIndicators(c: Instance, _x: *mut Float64, _n: usize) -> Status {
                ffi::unsupported::<M>(c, "fmi3GetEventIndicators", "the FMU is Co-Simulation only (no ModelExchange element)")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetContinuousStates(c: Instance, _x: *mut Float64, _n: usize) -> Status {
                ffi::unsupported::<M>(c, "fmi3GetContinuousStates", "the FMU is Co-Simulation only (no ModelExchange element)")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(c: Instance, _x: *mut Float64, _n: usize) -> Status {
                ffi::unsupported::<M>(c, "fmi3GetNominalsOfContinuousStates", "the FMU is Co-Simulation only (no ModelExchange element)")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(c: Instance, _n: *mut usize) -> Status {
                ffi::unsupported::<M>(c, "fmi3GetNumberOfEventIndicators", "the FMU is Co-Simulation only (no ModelExchange element)")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(c: Instance, _n: *mut usize) -> Status {
                ffi::unsupported::<M>(c, "fmi3GetNumberOfContinuousStates", "the FMU is Co-Simulation only (no ModelExchange element)")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetOutputDerivatives(c: Instance, _vr: *const ValueReference, _n: usize, _o: *const Int32, _v: *mut Float64, _nv: usize) -> Status {
                ffi::unsupported::<M>(c, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi3ActivateModelPartition(c: Instance, _k: ValueReference, _t: Float64) -> Status {
                ffi::unsupported::<M>(c, "fmi3ActivateModelPartition", "the FMU is Co-Simulation only (no ScheduledExecution element)")
            }
        }
    };
}

/// The names of the functions [`export_fmi3!`](crate::export_fmi3) exports: every function of the FMI 3.0 API.
pub const FUNCTIONS: &[&str] = &[
    "fmi3GetVersion",
    "fmi3SetDebugLogging",
    "fmi3InstantiateCoSimulation",
    "fmi3InstantiateModelExchange",
    "fmi3InstantiateScheduledExecution",
    "fmi3FreeInstance",
    "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode",
    "fmi3EnterConfigurationMode",
    "fmi3ExitConfigurationMode",
    "fmi3Terminate",
    "fmi3Reset",
    "fmi3GetFloat64",
    "fmi3SetFloat64",
    "fmi3GetInt32",
    "fmi3SetInt32",
    "fmi3GetUInt64",
    "fmi3SetUInt64",
    "fmi3GetFMUState",
    "fmi3SetFMUState",
    "fmi3FreeFMUState",
    "fmi3SerializedFMUStateSize",
    "fmi3SerializeFMUState",
    "fmi3DeserializeFMUState",
    "fmi3DoStep",
    "fmi3GetFloat32",
    "fmi3SetFloat32",
    "fmi3GetInt8",
    "fmi3SetInt8",
    "fmi3GetUInt8",
    "fmi3SetUInt8",
    "fmi3GetInt16",
    "fmi3SetInt16",
    "fmi3GetUInt16",
    "fmi3SetUInt16",
    "fmi3GetUInt32",
    "fmi3SetUInt32",
    "fmi3GetInt64",
    "fmi3SetInt64",
    "fmi3GetBoolean",
    "fmi3SetBoolean",
    "fmi3GetString",
    "fmi3SetString",
    "fmi3GetBinary",
    "fmi3SetBinary",
    "fmi3GetClock",
    "fmi3SetClock",
    "fmi3EnterEventMode",
    "fmi3EnterStepMode",
    "fmi3GetNumberOfVariableDependencies",
    "fmi3GetVariableDependencies",
    "fmi3GetDirectionalDerivative",
    "fmi3GetAdjointDerivative",
    "fmi3GetIntervalDecimal",
    "fmi3GetIntervalFraction",
    "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction",
    "fmi3SetIntervalDecimal",
    "fmi3SetIntervalFraction",
    "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction",
    "fmi3EvaluateDiscreteStates",
    "fmi3UpdateDiscreteStates",
    "fmi3EnterContinuousTimeMode",
    "fmi3CompletedIntegratorStep",
    "fmi3SetTime",
    "fmi3SetContinuousStates",
    "fmi3GetContinuousStateDerivatives",
    "fmi3GetEventIndicators",
    "fmi3GetContinuousStates",
    "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators",
    "fmi3GetNumberOfContinuousStates",
    "fmi3GetOutputDerivatives",
    "fmi3ActivateModelPartition",
];
