//! A minimal FMI 2.0 CS importer over `libloading`, for the FFI tests of the FMU
//! crates (feature `host`): it calls the `.so` through its C symbols exactly as an
//! importer does, and collects log messages.
//!
//! The logger callback is a plain (non-variadic) `extern "C"` function passed where
//! the variadic `fmi2CallbackLogger` is expected, as ctypes importers do: on x86_64
//! and aarch64 Linux a variadic call into a function that reads only its named
//! arguments is well defined at the ABI level. These FMUs never pass variadic
//! arguments.

use crate::types::*;
use std::ffi::{c_int, c_void, CStr, CString};
use std::sync::Mutex;

type FInstantiate = unsafe extern "C" fn(
    FmiString,
    c_int,
    FmiString,
    FmiString,
    *const CallbackFunctions,
    Boolean,
    Boolean,
) -> Component;
type FComp = unsafe extern "C" fn(Component) -> Status;
type FFree = unsafe extern "C" fn(Component);
type FSetup = unsafe extern "C" fn(Component, Boolean, Real, Real, Boolean, Real) -> Status;
type FGetReal = unsafe extern "C" fn(Component, *const ValueReference, usize, *mut Real) -> Status;
type FSetReal =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *const Real) -> Status;
type FGetInt =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *mut Integer) -> Status;
type FSetInt =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *const Integer) -> Status;
type FDoStep = unsafe extern "C" fn(Component, Real, Real, Boolean) -> Status;
type FGetState = unsafe extern "C" fn(Component, *mut FmuState) -> Status;
type FSetState = unsafe extern "C" fn(Component, FmuState) -> Status;
type FStateSize = unsafe extern "C" fn(Component, FmuState, *mut usize) -> Status;
type FSerialize = unsafe extern "C" fn(Component, FmuState, *mut Byte, usize) -> Status;
type FDeserialize = unsafe extern "C" fn(Component, *const Byte, usize, *mut FmuState) -> Status;

/// A loaded FMU binary.
pub struct Fmu {
    lib: libloading::Library,
    instantiate: FInstantiate,
    free_instance: FFree,
    setup: FSetup,
    enter_init: FComp,
    exit_init: FComp,
    terminate: FComp,
    reset: FComp,
    get_real: FGetReal,
    set_real: FSetReal,
    get_integer: FGetInt,
    set_integer: FSetInt,
    do_step: FDoStep,
    get_state: FGetState,
    set_state: FSetState,
    free_state: FGetState,
    state_size: FStateSize,
    serialize: FSerialize,
    deserialize: FDeserialize,
}

/// The messages an instance logged: (status, category, message).
pub type Log = Mutex<Vec<(Status, String, String)>>;

unsafe extern "C" fn collect(
    env: ComponentEnvironment,
    _name: FmiString,
    status: Status,
    category: FmiString,
    message: FmiString,
) {
    let log = &*(env as *const Log);
    let s = |p: FmiString| {
        if p.is_null() {
            String::new()
        } else {
            CStr::from_ptr(p).to_string_lossy().into_owned()
        }
    };
    if let Ok(mut l) = log.lock() {
        l.push((status, s(category), s(message)));
    }
}

impl Fmu {
    /// Load the binary and resolve the functions the tests call.
    ///
    /// # Safety
    /// `path` must be an FMI 2.0 binary (its initializers run).
    pub unsafe fn load(path: &std::path::Path) -> Result<Fmu, libloading::Error> {
        let lib = libloading::Library::new(path)?;
        macro_rules! f {
            ($n:literal) => {
                *lib.get(concat!($n, "\0").as_bytes())?
            };
        }
        Ok(Fmu {
            instantiate: f!("fmi2Instantiate"),
            free_instance: f!("fmi2FreeInstance"),
            setup: f!("fmi2SetupExperiment"),
            enter_init: f!("fmi2EnterInitializationMode"),
            exit_init: f!("fmi2ExitInitializationMode"),
            terminate: f!("fmi2Terminate"),
            reset: f!("fmi2Reset"),
            get_real: f!("fmi2GetReal"),
            set_real: f!("fmi2SetReal"),
            get_integer: f!("fmi2GetInteger"),
            set_integer: f!("fmi2SetInteger"),
            do_step: f!("fmi2DoStep"),
            get_state: f!("fmi2GetFMUstate"),
            set_state: f!("fmi2SetFMUstate"),
            free_state: f!("fmi2FreeFMUstate"),
            state_size: f!("fmi2SerializedFMUstateSize"),
            serialize: f!("fmi2SerializeFMUstate"),
            deserialize: f!("fmi2DeSerializeFMUstate"),
            lib,
        })
    }

    /// Is `name` an exported symbol?
    pub fn has_symbol(&self, name: &str) -> bool {
        let n = format!("{name}\0");
        // SAFETY: only the address is looked up, nothing is called.
        unsafe { self.lib.get::<*const c_void>(n.as_bytes()).is_ok() }
    }

    /// `fmi2Instantiate` (co-simulation). `with_logger = false` passes NULL callbacks
    /// and a NULL resource location.
    pub fn instantiate(&self, name: &str, guid: &str, with_logger: bool) -> Option<Instance<'_>> {
        let log: Box<Log> = Box::new(Mutex::new(Vec::new()));
        let callbacks = Box::new(CallbackFunctions {
            // SAFETY: see the module documentation (non-variadic callee).
            logger: Some(unsafe {
                std::mem::transmute::<
                    unsafe extern "C" fn(
                        ComponentEnvironment,
                        FmiString,
                        Status,
                        FmiString,
                        FmiString,
                    ),
                    unsafe extern "C" fn(
                        ComponentEnvironment,
                        FmiString,
                        Status,
                        FmiString,
                        FmiString,
                        ...
                    ),
                >(collect)
            }),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: &*log as *const Log as *mut c_void,
        });
        let name = CString::new(name).ok()?;
        let guid = CString::new(guid).ok()?;
        let (res, cb) = if with_logger {
            (
                c"file:///tmp".as_ptr(),
                &*callbacks as *const CallbackFunctions,
            )
        } else {
            (std::ptr::null(), std::ptr::null())
        };
        // SAFETY: valid strings and callbacks that outlive the instance.
        let c = unsafe {
            (self.instantiate)(
                name.as_ptr(),
                CO_SIMULATION,
                guid.as_ptr(),
                res,
                cb,
                FALSE,
                FALSE,
            )
        };
        if c.is_null() {
            return None;
        }
        Some(Instance {
            fmu: self,
            c,
            log,
            _callbacks: callbacks,
        })
    }
}

/// One instance; freed on drop.
pub struct Instance<'a> {
    fmu: &'a Fmu,
    c: Component,
    log: Box<Log>,
    _callbacks: Box<CallbackFunctions>,
}

/// An FMU state owned by the importer.
#[derive(Debug)]
pub struct State(pub FmuState);

impl Instance<'_> {
    pub fn logs(&self) -> Vec<(Status, String, String)> {
        self.log.lock().map(|l| l.clone()).unwrap_or_default()
    }

    // SAFETY (all methods): `self.c` is a live instance of `self.fmu`, arrays match counts.
    pub fn setup(&self, t0: f64) -> Status {
        unsafe { (self.fmu.setup)(self.c, FALSE, 0.0, t0, FALSE, 0.0) }
    }
    pub fn enter_init(&self) -> Status {
        unsafe { (self.fmu.enter_init)(self.c) }
    }
    pub fn exit_init(&self) -> Status {
        unsafe { (self.fmu.exit_init)(self.c) }
    }
    pub fn terminate(&self) -> Status {
        unsafe { (self.fmu.terminate)(self.c) }
    }
    pub fn reset(&self) -> Status {
        unsafe { (self.fmu.reset)(self.c) }
    }
    pub fn set_real(&self, vr: &[u32], v: &[f64]) -> Status {
        assert_eq!(vr.len(), v.len());
        unsafe { (self.fmu.set_real)(self.c, vr.as_ptr(), vr.len(), v.as_ptr()) }
    }
    pub fn get_real(&self, vr: &[u32]) -> (Status, Vec<f64>) {
        let mut v = vec![0.0; vr.len()];
        let s = unsafe { (self.fmu.get_real)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr()) };
        (s, v)
    }
    pub fn set_integer(&self, vr: &[u32], v: &[i32]) -> Status {
        assert_eq!(vr.len(), v.len());
        unsafe { (self.fmu.set_integer)(self.c, vr.as_ptr(), vr.len(), v.as_ptr()) }
    }
    pub fn get_integer(&self, vr: &[u32]) -> (Status, Vec<i32>) {
        let mut v = vec![0; vr.len()];
        let s = unsafe { (self.fmu.get_integer)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr()) };
        (s, v)
    }
    pub fn do_step(&self, t: f64, h: f64) -> Status {
        unsafe { (self.fmu.do_step)(self.c, t, h, TRUE) }
    }
    pub fn get_state(&self, s: &mut State) -> Status {
        unsafe { (self.fmu.get_state)(self.c, &mut s.0) }
    }
    pub fn set_state(&self, s: &State) -> Status {
        unsafe { (self.fmu.set_state)(self.c, s.0) }
    }
    pub fn free_state(&self, s: &mut State) -> Status {
        unsafe { (self.fmu.free_state)(self.c, &mut s.0) }
    }
    pub fn serialize(&self, s: &State) -> (Status, Vec<u8>) {
        let mut n = 0usize;
        let st = unsafe { (self.fmu.state_size)(self.c, s.0, &mut n) };
        if st != Status::Ok {
            return (st, Vec::new());
        }
        let mut buf = vec![0u8; n];
        let st = unsafe { (self.fmu.serialize)(self.c, s.0, buf.as_mut_ptr() as *mut Byte, n) };
        (st, buf)
    }
    pub fn deserialize(&self, data: &[u8], s: &mut State) -> Status {
        unsafe {
            (self.fmu.deserialize)(self.c, data.as_ptr() as *const Byte, data.len(), &mut s.0)
        }
    }
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        // SAFETY: freed once; the log and callbacks outlive this call.
        unsafe { (self.fmu.free_instance)(self.c) }
    }
}

/// The cdylib `lib<name>.so` of the package `package` that cargo built next to the
/// running test binary (`target/<profile>/deps/<test>` -> `target/<profile>/lib<name>.so`).
/// `cargo test` does not build cdylibs (and leaves an old one in place when the code
/// changed), so it is brought up to date here once per process with
/// `cargo build --lib -p <package>` for the same profile and target directory (a no-op
/// when it is current).
pub fn cdylib_beside_test(name: &str, package: &str) -> std::path::PathBuf {
    static BUILT: std::sync::Mutex<bool> = std::sync::Mutex::new(false);
    let exe = std::env::current_exe().unwrap_or_default();
    let profile_dir = exe
        .parent()
        .and_then(|d| d.parent())
        .map(|d| d.to_path_buf())
        .unwrap_or_default();
    let path = profile_dir.join(format!("lib{name}.so"));
    let mut built = BUILT.lock().unwrap_or_else(|e| e.into_inner());
    if !*built {
        *built = true;
        let profile = profile_dir
            .file_name()
            .and_then(|p| p.to_str())
            .map(|p| if p == "debug" { "dev" } else { p })
            .unwrap_or("dev")
            .to_string();
        let target_dir = profile_dir.parent().unwrap_or(&profile_dir);
        let status = std::process::Command::new(env!("CARGO"))
            .args(["build", "--lib", "-p", package, "--profile", &profile])
            .arg("--target-dir")
            .arg(target_dir)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .status();
        if !matches!(status, Ok(s) if s.success()) {
            eprintln!(
                "building the cdylibs for {} failed: {status:?}",
                path.display()
            );
        }
    }
    path
}

/// Bytes in use by malloc (all arenas plus mmapped chunks), from glibc's `mallinfo2`.
/// The FMU's allocations go through the same malloc, so a leak across the FFI shows.
pub fn malloc_in_use() -> usize {
    #[repr(C)]
    struct MallInfo2 {
        arena: usize,
        ordblks: usize,
        smblks: usize,
        hblks: usize,
        hblkhd: usize,
        usmblks: usize,
        fsmblks: usize,
        uordblks: usize,
        fordblks: usize,
        keepcost: usize,
    }
    extern "C" {
        fn mallinfo2() -> MallInfo2;
    }
    // SAFETY: glibc >= 2.33 function without arguments.
    let m = unsafe { mallinfo2() };
    m.uordblks + m.hblkhd
}
