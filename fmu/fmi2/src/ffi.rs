//! The 34 FMI 2.0 co-simulation entry points as generic functions over a [`Model`];
//! [`export_fmi2!`](crate::export_fmi2) instantiates them as `#[no_mangle]` symbols.
//!
//! Every entry point: checks the instance pointer (NULL or not an instance of this
//! model: fmi2Error, nothing to log to), converts the C arrays (NULL with a
//! non-zero count: fmi2Error), and runs the body inside `catch_unwind`, so that a
//! panic becomes fmi2Error and a log message instead of aborting the importer.
//!
//! Memory: instances and FMU states are Rust allocations (`Box`); the importer's
//! allocateMemory/freeMemory are never used (`canNotUseMemoryManagementFunctions`),
//! so NULL callbacks are fine. `fmuResourceLocation` is not used either (NULL is fine).

use crate::instance::Instance;
use crate::logger::{printf_safe, Logger, Severity, Sink, EVENTS};
use crate::model::Model;
use crate::types::*;
use crate::xml::guid;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use uav_erg_fmu_common::entry::{self, slice, slice_mut};
use uav_erg_fmu_common::state;

/// The instance behind `c`, if it is one of model `M`.
///
/// # Safety
/// `c` must be NULL or a pointer returned by `instantiate::<M>` and not yet freed.
unsafe fn instance<'a, M: Model>(c: Component) -> Option<&'a mut Instance<M>> {
    entry::instance::<Instance<M>>(c)
}

/// Run `f` on the instance behind `c` with panics caught.
///
/// # Safety
/// As [`instance`].
unsafe fn guarded<M: Model>(
    c: Component,
    function: &str,
    f: impl FnOnce(&mut Instance<M>) -> Status,
) -> Status {
    entry::guarded::<Instance<M>>(c, function, f)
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

/// The FMI 2.0 log sink: the message as the printf format of `fmi2CallbackLogger`
/// ('%' doubled), no variadic arguments.
///
/// # Safety
/// `sink.callback` must be an `fmi2CallbackLogger`.
unsafe fn emit_fmi2(
    sink: &Sink,
    instance: &CString,
    severity: Severity,
    category: &str,
    message: &str,
) {
    // SAFETY: made from an fmi2CallbackLogger in `instantiate`.
    let cb: unsafe extern "C" fn(
        ComponentEnvironment,
        FmiString,
        Status,
        FmiString,
        FmiString,
        ...
    ) = std::mem::transmute(sink.callback);
    let status = match severity {
        Severity::Ok => Status::Ok,
        Severity::Warning => Status::Warning,
        Severity::Error => Status::Error,
    };
    let cat = CString::new(category).unwrap_or_default();
    let msg = printf_safe(message);
    cb(
        sink.env,
        instance.as_ptr(),
        status,
        cat.as_ptr(),
        msg.as_ptr() as *const c_char,
    );
}

pub extern "C" fn get_types_platform() -> FmiString {
    c"default".as_ptr()
}

pub extern "C" fn get_version() -> FmiString {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: NULL on a wrong GUID, a Model Exchange request or a missing
/// instance name (each logged when a logger was given).
///
/// # Safety
/// Pointers as the FMI standard says; `functions` and `resource` may be NULL.
pub unsafe fn instantiate<M: Model>(
    name: FmiString,
    fmu_type: c_int,
    fmu_guid: FmiString,
    _resource: FmiString,
    functions: *const CallbackFunctions,
    _visible: Boolean,
    logging_on: Boolean,
) -> Component {
    let r = catch_unwind(AssertUnwindSafe(|| {
        let cb = if functions.is_null() {
            None
        } else {
            Some(*functions)
        };
        let sink = cb.and_then(|f| {
            f.logger.map(|l| Sink {
                emit: emit_fmi2,
                callback: l as *const c_void,
                env: f.component_environment,
            })
        });
        let inst_name = string(name);
        let log = Logger::new(
            sink,
            inst_name.as_deref().unwrap_or(""),
            logging_on != FALSE,
        );
        if inst_name.is_none() {
            log.error("fmi2Instantiate: instanceName is NULL");
            return std::ptr::null_mut();
        }
        if fmu_type != CO_SIMULATION {
            log.error(&format!(
                "fmi2Instantiate: fmuType = {fmu_type}: {} supports Co-Simulation (1) only",
                M::INFO.identifier
            ));
            return std::ptr::null_mut();
        }
        let want = guid::<M>();
        match string(fmu_guid) {
            Some(g) if g == want => {}
            g => {
                log.error(&format!(
                    "fmi2Instantiate: fmuGUID = {g:?} does not match this binary's {want}"
                ));
                return std::ptr::null_mut();
            }
        }
        log.debug(
            EVENTS,
            &format!("instantiated {} {}", M::INFO.identifier, M::INFO.version),
        );
        Box::into_raw(Box::new(Instance::<M>::new(log))) as Component
    }));
    r.unwrap_or(std::ptr::null_mut())
}

/// # Safety
/// `c` as `instance`; it must not be used afterwards.
pub unsafe fn free_instance<M: Model>(c: Component) {
    if let Some(inst) = instance::<M>(c) {
        let _ = catch_unwind(AssertUnwindSafe(|| {
            inst.log.debug(EVENTS, "freeing the instance");
            inst.magic = 0;
            drop(Box::from_raw(inst as *mut Instance<M>));
        }));
    }
}

/// # Safety
/// FMI pointers.
pub unsafe fn set_debug_logging<M: Model>(
    c: Component,
    on: Boolean,
    n: usize,
    categories: *const FmiString,
) -> Status {
    guarded::<M>(c, "fmi2SetDebugLogging", |inst| {
        let Ok(cats) = slice(categories, n) else {
            return inst.fail("fmi2SetDebugLogging: categories is NULL");
        };
        let mut names = Vec::with_capacity(n);
        for p in cats {
            match string(*p) {
                Some(s) => names.push(s),
                None => return inst.fail("fmi2SetDebugLogging: a category is NULL"),
            }
        }
        inst.set_debug_logging(on != FALSE, &names)
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn setup_experiment<M: Model>(
    c: Component,
    _tolerance_defined: Boolean,
    _tolerance: Real,
    start: Real,
    stop_defined: Boolean,
    stop: Real,
) -> Status {
    guarded::<M>(c, "fmi2SetupExperiment", |inst| {
        inst.setup_experiment(start, (stop_defined != FALSE).then_some(stop))
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn enter_initialization_mode<M: Model>(c: Component) -> Status {
    guarded::<M>(c, "fmi2EnterInitializationMode", |i| {
        i.enter_initialization_mode()
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn exit_initialization_mode<M: Model>(c: Component) -> Status {
    guarded::<M>(c, "fmi2ExitInitializationMode", |i| {
        i.exit_initialization_mode()
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn terminate<M: Model>(c: Component) -> Status {
    guarded::<M>(c, "fmi2Terminate", |i| i.terminate())
}

/// # Safety
/// FMI pointers.
pub unsafe fn reset<M: Model>(c: Component) -> Status {
    guarded::<M>(c, "fmi2Reset", |i| i.reset())
}

macro_rules! arrays {
    ($inst:ident, $fname:literal, $vr:ident, $n:ident, $val:ident, $slice:ident) => {{
        match (slice($vr, $n), $slice($val, $n)) {
            (Ok(a), Ok(b)) => (a, b),
            _ => return $inst.fail(concat!($fname, ": a NULL array with nvr > 0")),
        }
    }};
}

/// # Safety
/// FMI pointers.
pub unsafe fn get_real<M: Model>(
    c: Component,
    vr: *const ValueReference,
    n: usize,
    value: *mut Real,
) -> Status {
    guarded::<M>(c, "fmi2GetReal", |inst| {
        let (vrs, out) = arrays!(inst, "fmi2GetReal", vr, n, value, slice_mut);
        inst.get_real(vrs, out)
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn get_integer<M: Model>(
    c: Component,
    vr: *const ValueReference,
    n: usize,
    value: *mut Integer,
) -> Status {
    guarded::<M>(c, "fmi2GetInteger", |inst| {
        let (vrs, out) = arrays!(inst, "fmi2GetInteger", vr, n, value, slice_mut);
        inst.get_integer(vrs, out)
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn get_boolean<M: Model>(
    c: Component,
    vr: *const ValueReference,
    n: usize,
    value: *mut Boolean,
) -> Status {
    guarded::<M>(c, "fmi2GetBoolean", |inst| {
        let (vrs, _) = arrays!(inst, "fmi2GetBoolean", vr, n, value, slice_mut);
        inst.no_such_variables("fmi2GetBoolean", vrs, crate::instance::mask::GET)
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn get_string<M: Model>(
    c: Component,
    vr: *const ValueReference,
    n: usize,
    value: *mut FmiString,
) -> Status {
    guarded::<M>(c, "fmi2GetString", |inst| {
        let (vrs, _) = arrays!(inst, "fmi2GetString", vr, n, value, slice_mut);
        inst.no_such_variables("fmi2GetString", vrs, crate::instance::mask::GET)
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn set_real<M: Model>(
    c: Component,
    vr: *const ValueReference,
    n: usize,
    value: *const Real,
) -> Status {
    guarded::<M>(c, "fmi2SetReal", |inst| {
        let (vrs, vals) = arrays!(inst, "fmi2SetReal", vr, n, value, slice);
        inst.set_real(vrs, vals)
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn set_integer<M: Model>(
    c: Component,
    vr: *const ValueReference,
    n: usize,
    value: *const Integer,
) -> Status {
    guarded::<M>(c, "fmi2SetInteger", |inst| {
        let (vrs, vals) = arrays!(inst, "fmi2SetInteger", vr, n, value, slice);
        inst.set_integer(vrs, vals)
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn set_boolean<M: Model>(
    c: Component,
    vr: *const ValueReference,
    n: usize,
    value: *const Boolean,
) -> Status {
    guarded::<M>(c, "fmi2SetBoolean", |inst| {
        let (vrs, _) = arrays!(inst, "fmi2SetBoolean", vr, n, value, slice);
        inst.no_such_variables("fmi2SetBoolean", vrs, crate::instance::mask::SET)
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn set_string<M: Model>(
    c: Component,
    vr: *const ValueReference,
    n: usize,
    value: *const FmiString,
) -> Status {
    guarded::<M>(c, "fmi2SetString", |inst| {
        let (vrs, _) = arrays!(inst, "fmi2SetString", vr, n, value, slice);
        inst.no_such_variables("fmi2SetString", vrs, crate::instance::mask::SET)
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn get_fmu_state<M: Model>(c: Component, state: *mut FmuState) -> Status {
    let f = "fmi2GetFMUstate";
    guarded::<M>(c, f, |inst| state::get(inst, f, state))
}

/// # Safety
/// FMI pointers.
pub unsafe fn set_fmu_state<M: Model>(c: Component, s: FmuState) -> Status {
    let f = "fmi2SetFMUstate";
    guarded::<M>(c, f, |inst| state::set(inst, f, s))
}

/// # Safety
/// FMI pointers.
pub unsafe fn free_fmu_state<M: Model>(c: Component, state: *mut FmuState) -> Status {
    let f = "fmi2FreeFMUstate";
    guarded::<M>(c, f, |inst| state::free(inst, f, state))
}

/// # Safety
/// FMI pointers.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: Component,
    s: FmuState,
    size: *mut usize,
) -> Status {
    let f = "fmi2SerializedFMUstateSize";
    guarded::<M>(c, f, |inst| state::serialized_size(inst, f, s, size))
}

/// # Safety
/// FMI pointers.
pub unsafe fn serialize_fmu_state<M: Model>(
    c: Component,
    s: FmuState,
    buf: *mut Byte,
    size: usize,
) -> Status {
    let f = "fmi2SerializeFMUstate";
    guarded::<M>(c, f, |inst| {
        state::serialize(inst, f, s, buf as *mut u8, size)
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: Component,
    buf: *const Byte,
    size: usize,
    state: *mut FmuState,
) -> Status {
    let f = "fmi2DeSerializeFMUstate";
    guarded::<M>(c, f, |inst| {
        state::deserialize(inst, f, buf as *const u8, size, state)
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn unsupported<M: Model>(c: Component, function: &str, why: &str) -> Status {
    guarded::<M>(c, function, |inst| {
        inst.fail(&format!("{function} is not supported: {why}"))
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn do_step<M: Model>(c: Component, t: Real, h: Real, _no_set_prior: Boolean) -> Status {
    guarded::<M>(c, "fmi2DoStep", |inst| inst.do_step(t, h))
}

/// `fmi2GetStatus`: `fmi2DoStepStatus` is fmi2OK (doStep is synchronous, so the last
/// one has completed); the other kinds do not apply (no asynchronous steps).
///
/// # Safety
/// FMI pointers.
pub unsafe fn get_status<M: Model>(c: Component, kind: c_int, value: *mut Status) -> Status {
    guarded::<M>(c, "fmi2GetStatus", |inst| {
        if let Err(s) = inst.expect("fmi2GetStatus", crate::instance::mask::STATUS) {
            return s;
        }
        if value.is_null() {
            return inst.fail("fmi2GetStatus: value pointer is NULL");
        }
        if kind == DO_STEP_STATUS {
            *value = Status::Ok;
            Status::Ok
        } else {
            inst.fail(&format!(
                "fmi2GetStatus: status kind {kind} does not apply (only fmi2DoStepStatus; doStep is synchronous)"
            ))
        }
    })
}

/// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`: the end of the last completed step.
///
/// # Safety
/// FMI pointers.
pub unsafe fn get_real_status<M: Model>(c: Component, kind: c_int, value: *mut Real) -> Status {
    guarded::<M>(c, "fmi2GetRealStatus", |inst| {
        if let Err(s) = inst.expect("fmi2GetRealStatus", crate::instance::mask::STATUS) {
            return s;
        }
        if value.is_null() {
            return inst.fail("fmi2GetRealStatus: value pointer is NULL");
        }
        if kind == LAST_SUCCESSFUL_TIME {
            *value = inst.core.time;
            Status::Ok
        } else {
            inst.fail(&format!(
                "fmi2GetRealStatus: status kind {kind} does not apply (only fmi2LastSuccessfulTime)"
            ))
        }
    })
}

/// `fmi2GetBooleanStatus(fmi2Terminated)`: always false (the model never asks to stop).
///
/// # Safety
/// FMI pointers.
pub unsafe fn get_boolean_status<M: Model>(
    c: Component,
    kind: c_int,
    value: *mut Boolean,
) -> Status {
    guarded::<M>(c, "fmi2GetBooleanStatus", |inst| {
        if let Err(s) = inst.expect("fmi2GetBooleanStatus", crate::instance::mask::STATUS) {
            return s;
        }
        if value.is_null() {
            return inst.fail("fmi2GetBooleanStatus: value pointer is NULL");
        }
        if kind == TERMINATED {
            *value = FALSE;
            Status::Ok
        } else {
            inst.fail(&format!(
                "fmi2GetBooleanStatus: status kind {kind} does not apply (only fmi2Terminated)"
            ))
        }
    })
}

/// # Safety
/// FMI pointers.
pub unsafe fn get_integer_status<M: Model>(
    c: Component,
    kind: c_int,
    _value: *mut Integer,
) -> Status {
    unsupported::<M>(
        c,
        "fmi2GetIntegerStatus",
        &format!("status kind {kind}: FMI 2.0 defines no Integer status"),
    )
}

/// # Safety
/// FMI pointers.
pub unsafe fn get_string_status<M: Model>(
    c: Component,
    kind: c_int,
    _value: *mut FmiString,
) -> Status {
    unsupported::<M>(
        c,
        "fmi2GetStringStatus",
        &format!(
            "status kind {kind}: there is no asynchronous step whose status it could describe"
        ),
    )
}

/// Export the 34 FMI 2.0 co-simulation functions for model type `$model`. Use once per
/// cdylib.
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty) => {
        mod __fmi2_exports {
            #![allow(clippy::missing_safety_doc, non_snake_case)]
            use super::*;
            use std::ffi::c_int;
            use $crate::ffi;
            use $crate::types::*;
            type M = $model;

            #[no_mangle]
            pub extern "C" fn fmi2GetTypesPlatform() -> FmiString {
                ffi::get_types_platform()
            }
            #[no_mangle]
            pub extern "C" fn fmi2GetVersion() -> FmiString {
                ffi::get_version()
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: Component,
                on: Boolean,
                n: usize,
                cats: *const FmiString,
            ) -> Status {
                ffi::set_debug_logging::<M>(c, on, n, cats)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: FmiString,
                ty: c_int,
                guid: FmiString,
                res: FmiString,
                f: *const CallbackFunctions,
                visible: Boolean,
                logging: Boolean,
            ) -> Component {
                ffi::instantiate::<M>(name, ty, guid, res, f, visible, logging)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeInstance(c: Component) {
                ffi::free_instance::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: Component,
                td: Boolean,
                tol: Real,
                t0: Real,
                sd: Boolean,
                t1: Real,
            ) -> Status {
                ffi::setup_experiment::<M>(c, td, tol, t0, sd, t1)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Component) -> Status {
                ffi::enter_initialization_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Component) -> Status {
                ffi::exit_initialization_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Terminate(c: Component) -> Status {
                ffi::terminate::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Reset(c: Component) -> Status {
                ffi::reset::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetReal(
                c: Component,
                vr: *const ValueReference,
                n: usize,
                v: *mut Real,
            ) -> Status {
                ffi::get_real::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: Component,
                vr: *const ValueReference,
                n: usize,
                v: *mut Integer,
            ) -> Status {
                ffi::get_integer::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: Component,
                vr: *const ValueReference,
                n: usize,
                v: *mut Boolean,
            ) -> Status {
                ffi::get_boolean::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetString(
                c: Component,
                vr: *const ValueReference,
                n: usize,
                v: *mut FmiString,
            ) -> Status {
                ffi::get_string::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetReal(
                c: Component,
                vr: *const ValueReference,
                n: usize,
                v: *const Real,
            ) -> Status {
                ffi::set_real::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: Component,
                vr: *const ValueReference,
                n: usize,
                v: *const Integer,
            ) -> Status {
                ffi::set_integer::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: Component,
                vr: *const ValueReference,
                n: usize,
                v: *const Boolean,
            ) -> Status {
                ffi::set_boolean::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetString(
                c: Component,
                vr: *const ValueReference,
                n: usize,
                v: *const FmiString,
            ) -> Status {
                ffi::set_string::<M>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetFMUstate(c: Component, s: *mut FmuState) -> Status {
                ffi::get_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetFMUstate(c: Component, s: FmuState) -> Status {
                ffi::set_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeFMUstate(c: Component, s: *mut FmuState) -> Status {
                ffi::free_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: Component,
                s: FmuState,
                size: *mut usize,
            ) -> Status {
                ffi::serialized_fmu_state_size::<M>(c, s, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: Component,
                s: FmuState,
                buf: *mut Byte,
                size: usize,
            ) -> Status {
                ffi::serialize_fmu_state::<M>(c, s, buf, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: Component,
                buf: *const Byte,
                size: usize,
                s: *mut FmuState,
            ) -> Status {
                ffi::deserialize_fmu_state::<M>(c, buf, size, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: Component,
                _u: *const ValueReference,
                _nu: usize,
                _k: *const ValueReference,
                _nk: usize,
                _dk: *const Real,
                _du: *mut Real,
            ) -> Status {
                ffi::unsupported::<M>(
                    c,
                    "fmi2GetDirectionalDerivative",
                    "providesDirectionalDerivative is false (a sampled controller / an RK4 plant has no useful partial derivatives here)",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: Component,
                _vr: *const ValueReference,
                _n: usize,
                _o: *const Integer,
                _v: *const Real,
            ) -> Status {
                ffi::unsupported::<M>(
                    c,
                    "fmi2SetRealInputDerivatives",
                    "canInterpolateInputs is false: inputs are held constant over a step",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: Component,
                _vr: *const ValueReference,
                _n: usize,
                _o: *const Integer,
                _v: *mut Real,
            ) -> Status {
                ffi::unsupported::<M>(
                    c,
                    "fmi2GetRealOutputDerivatives",
                    "maxOutputDerivativeOrder is 0",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DoStep(
                c: Component,
                t: Real,
                h: Real,
                no_prior: Boolean,
            ) -> Status {
                ffi::do_step::<M>(c, t, h, no_prior)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CancelStep(c: Component) -> Status {
                ffi::unsupported::<M>(
                    c,
                    "fmi2CancelStep",
                    "canRunAsynchronuously is false: fmi2DoStep never returns fmi2Pending",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: Component,
                k: c_int,
                v: *mut Status,
            ) -> Status {
                ffi::get_status::<M>(c, k, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: Component,
                k: c_int,
                v: *mut Real,
            ) -> Status {
                ffi::get_real_status::<M>(c, k, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: Component,
                k: c_int,
                v: *mut Integer,
            ) -> Status {
                ffi::get_integer_status::<M>(c, k, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: Component,
                k: c_int,
                v: *mut Boolean,
            ) -> Status {
                ffi::get_boolean_status::<M>(c, k, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: Component,
                k: c_int,
                v: *mut FmiString,
            ) -> Status {
                ffi::get_string_status::<M>(c, k, v)
            }
        }
    };
}

/// The names of the 34 functions [`export_fmi2!`](crate::export_fmi2) exports.
pub const FUNCTIONS: [&str; 34] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];
