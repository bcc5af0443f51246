//! Driver for a valgrind leak check of both FMU binaries through their C symbols:
//! N instantiate ... free cycles each (FMU state get/serialize/deserialize/free, one
//! logged error), a few with the controller's offline design and a step, every plant
//! cycle initialized and stepped; the same through the FMI 3.0 symbols (the controller
//! with 6 walls allocated in Configuration Mode).
//!
//! `scripts/test-fmu.sh` runs it under
//! `valgrind --leak-check=full --errors-for-leak-kinds=definite,indirect --error-exitcode=1`.
//! Usage: `valgrind_cycles [N] [leak]` (default 1000); `leak` forgets to free one FMU
//! state per cycle, to show that the check sees a leak. The .so files are looked up
//! next to the example's directory (`target/release/lib*.so`).

use uav_erg_fmi2::host::{cdylib_beside_test, Fmu, Instance, State};
use uav_erg_fmi2::xml::guid;
use uav_erg_fmi2::Status;
use uav_erg_fmu_models::{controller, plant};

fn check(what: &str, got: Status, want: Status) -> Result<(), String> {
    if got == want {
        Ok(())
    } else {
        Err(format!("{what}: {got:?}, expected {want:?}"))
    }
}

/// Get, serialize, deserialize and free one FMU state; then one error (logged).
fn state_and_error(inst: &Instance<'_>, output_vr: u32, leak: bool) -> Result<(), String> {
    let mut s = State(std::ptr::null_mut());
    check("get state", inst.get_state(&mut s), Status::Ok)?;
    let (st, bytes) = inst.serialize(&s);
    check("serialize", st, Status::Ok)?;
    check("deserialize", inst.deserialize(&bytes, &mut s), Status::Ok)?;
    if !leak {
        check("free state", inst.free_state(&mut s), Status::Ok)?;
    }
    check(
        "set an output",
        inst.set_real(&[output_vr], &[1.0]),
        Status::Error,
    )
}

fn controller_cycle(fmu: &Fmu, full: bool, leak: bool) -> Result<(), String> {
    use controller::R;
    let inst = fmu
        .instantiate("vg", &guid::<controller::Controller>(), true)
        .ok_or("instantiate controller")?;
    check("setup", inst.setup(0.0), Status::Ok)?;
    check("enter", inst.enter_init(), Status::Ok)?;
    check("set", inst.set_real(&[R::R_X as u32], &[1.0]), Status::Ok)?;
    if full {
        check("exit", inst.exit_init(), Status::Ok)?;
        check("step", inst.do_step(0.0, 0.01), Status::Ok)?;
    }
    state_and_error(&inst, R::T as u32, leak)
}

fn plant_cycle(fmu: &Fmu, leak: bool) -> Result<(), String> {
    use plant::R;
    let inst = fmu
        .instantiate("vg", &guid::<plant::Plant>(), false) // NULL callbacks and resources
        .ok_or("instantiate plant")?;
    check("setup", inst.setup(0.0), Status::Ok)?;
    check("enter", inst.enter_init(), Status::Ok)?;
    check("exit", inst.exit_init(), Status::Ok)?;
    check("set", inst.set_real(&[R::T as u32], &[10.0]), Status::Ok)?;
    check("step", inst.do_step(0.0, 0.01), Status::Ok)?;
    state_and_error(&inst, R::P_X as u32, leak)
}

fn main() -> Result<(), String> {
    let n: usize = match std::env::args().nth(1) {
        Some(a) => a.parse().map_err(|e| format!("N `{a}`: {e}"))?,
        None => 1000,
    };
    let leak = std::env::args().nth(2).as_deref() == Some("leak");
    let load = |name: &str, package: &str| {
        let path = cdylib_beside_test(name, package);
        // SAFETY: our own FMU binaries.
        unsafe { Fmu::load(&path) }.map_err(|e| format!("{}: {e}", path.display()))
    };
    let c = load("uav_erg_controller", "uav-erg-controller-fmu")?;
    let p = load("uav_plant", "uav-plant-fmu")?;
    for k in 0..n {
        controller_cycle(&c, k < 3 && !leak, leak)?;
        plant_cycle(&p, leak)?;
    }
    let c3 = fmi3::Lib::load(&cdylib_beside_test(
        "uav_erg_controller",
        "uav-erg-controller-fmu",
    ))?;
    let p3 = fmi3::Lib::load(&cdylib_beside_test("uav_plant", "uav-plant-fmu"))?;
    // a tenth as many FMI 3.0 cycles (the same allocations through other symbols; a
    // per-cycle leak shows in 3): keeps the check's CI time down
    let n3 = (n / 10).max(3);
    for k in 0..n3 {
        fmi3::controller_cycle(&c3, k < 3 && !leak, leak)?;
        fmi3::plant_cycle(&p3, leak)?;
    }
    println!(
        "{n} controller and {n} plant instantiate/free cycles done (FMI 2.0), {n3} each (FMI 3.0)"
    );
    Ok(())
}

/// The FMI 3.0 cycles, through the `fmi3*` symbols of the same binaries.
mod fmi3 {
    use libloading::{Library, Symbol};
    use std::ffi::{c_char, c_void, CString};
    use std::path::Path;
    use uav_erg_fmi3::types::{LogMessageCallback, Status};
    use uav_erg_fmi3::view::vr_of;
    use uav_erg_fmi3::xml::token;
    use uav_erg_fmu_common::Model;
    use uav_erg_fmu_models::{controller, plant};

    type Inst = *mut c_void;
    type Instantiate = unsafe extern "C" fn(
        *const c_char,
        *const c_char,
        *const c_char,
        bool,
        bool,
        bool,
        bool,
        *const u32,
        usize,
        *mut c_void,
        LogMessageCallback,
        *const c_void,
    ) -> Inst;

    pub struct Lib(Library);

    unsafe extern "C" fn log(_: *mut c_void, _: Status, _: *const c_char, _: *const c_char) {}

    impl Lib {
        pub fn load(path: &Path) -> Result<Lib, String> {
            // SAFETY: our own FMU binaries.
            unsafe { Library::new(path) }
                .map(Lib)
                .map_err(|e| format!("{}: {e}", path.display()))
        }

        fn sym<T>(&self, name: &str) -> Result<Symbol<'_, T>, String> {
            // SAFETY: the FMI 3.0 signatures of fmi3FunctionTypes.h.
            unsafe { self.0.get(name.as_bytes()) }.map_err(|e| format!("{name}: {e}"))
        }

        fn call(&self, name: &str, i: Inst) -> Result<Status, String> {
            let f = self.sym::<unsafe extern "C" fn(Inst) -> Status>(name)?;
            // SAFETY: a live instance.
            Ok(unsafe { f(i) })
        }

        fn set_f64(&self, i: Inst, vr: u32, v: &[f64]) -> Result<Status, String> {
            let f = self.sym::<unsafe extern "C" fn(
                Inst,
                *const u32,
                usize,
                *const f64,
                usize,
            ) -> Status>("fmi3SetFloat64")?;
            // SAFETY: valid arrays.
            Ok(unsafe { f(i, &vr, 1, v.as_ptr(), v.len()) })
        }
    }

    fn ok(what: &str, s: Status) -> Result<(), String> {
        if s == Status::Ok {
            Ok(())
        } else {
            Err(format!("FMI 3.0 {what}: {s:?}"))
        }
    }

    fn run<M: Model>(
        lib: &Lib,
        logger: bool,
        body: impl Fn(Inst) -> Result<(), String>,
        output: u32,
        leak: bool,
    ) -> Result<(), String> {
        let inst: Symbol<Instantiate> = lib.sym("fmi3InstantiateCoSimulation")?;
        let name = CString::new("vg3").unwrap();
        let tok = CString::new(token::<M>()).unwrap();
        let cb: LogMessageCallback = if logger { Some(log) } else { None };
        // SAFETY: valid strings; NULL resource path, callbacks as the standard allows.
        let i = unsafe {
            inst(
                name.as_ptr(),
                tok.as_ptr(),
                std::ptr::null(),
                false,
                logger,
                false,
                false,
                std::ptr::null(),
                0,
                std::ptr::null_mut(),
                cb,
                std::ptr::null(),
            )
        };
        if i.is_null() {
            return Err("FMI 3.0 instantiate".into());
        }
        body(i)?;
        // FMU state get / serialize / deserialize / free, then one error
        let get =
            lib.sym::<unsafe extern "C" fn(Inst, *mut *mut c_void) -> Status>("fmi3GetFMUState")?;
        let free =
            lib.sym::<unsafe extern "C" fn(Inst, *mut *mut c_void) -> Status>("fmi3FreeFMUState")?;
        let size = lib.sym::<unsafe extern "C" fn(Inst, *mut c_void, *mut usize) -> Status>(
            "fmi3SerializedFMUStateSize",
        )?;
        let ser = lib.sym::<unsafe extern "C" fn(Inst, *mut c_void, *mut u8, usize) -> Status>(
            "fmi3SerializeFMUState",
        )?;
        let de = lib
            .sym::<unsafe extern "C" fn(Inst, *const u8, usize, *mut *mut c_void) -> Status>(
                "fmi3DeserializeFMUState",
            )?;
        let mut s: *mut c_void = std::ptr::null_mut();
        let mut n = 0usize;
        // SAFETY: a live instance, valid out-pointers and buffers.
        unsafe {
            ok("get state", get(i, &mut s))?;
            ok("state size", size(i, s, &mut n))?;
            let mut buf = vec![0u8; n];
            ok("serialize", ser(i, s, buf.as_mut_ptr(), n))?;
            ok("deserialize", de(i, buf.as_ptr(), n, &mut s))?;
            if !leak {
                ok("free state", free(i, &mut s))?;
            }
        }
        if lib.set_f64(i, output, &[1.0])? != Status::Error {
            return Err("FMI 3.0: setting an output did not fail".into());
        }
        let free_inst = lib.sym::<unsafe extern "C" fn(Inst)>("fmi3FreeInstance")?;
        // SAFETY: the instance is not used afterwards.
        unsafe { free_inst(i) };
        Ok(())
    }

    pub fn controller_cycle(lib: &Lib, full: bool, leak: bool) -> Result<(), String> {
        use controller::{Controller, I, R};
        type M = Controller;
        let v = |r: R| vr_of::<M>(&R::TABLE[r as usize]);
        let body = |i: Inst| -> Result<(), String> {
            ok("enter config", lib.call("fmi3EnterConfigurationMode", i)?)?;
            let set_u64 = lib.sym::<unsafe extern "C" fn(
                Inst,
                *const u32,
                usize,
                *const u64,
                usize,
            ) -> Status>("fmi3SetUInt64")?;
            let nw = vr_of::<M>(&I::TABLE[I::N_WALLS as usize]);
            // SAFETY: valid arrays.
            ok("n_walls", unsafe { set_u64(i, &nw, 1, &6, 1) })?;
            ok("exit config", lib.call("fmi3ExitConfigurationMode", i)?)?;
            let enter = lib
                .sym::<unsafe extern "C" fn(Inst, bool, f64, f64, bool, f64) -> Status>(
                    "fmi3EnterInitializationMode",
                )?;
            // SAFETY: a live instance.
            ok("enter init", unsafe {
                enter(i, false, 0.0, 0.0, false, 0.0)
            })?;
            let mut c = Vec::new();
            let mut d = Vec::new();
            for k in 0..6 {
                c.extend_from_slice(&[0.0, -1.0, 0.0]);
                d.push(100.0 + k as f64);
            }
            ok("wall_c", lib.set_f64(i, v(R::WALL_C), &c)?)?;
            ok("wall_d", lib.set_f64(i, v(R::WALL_D), &d)?)?;
            if full {
                ok("exit init", lib.call("fmi3ExitInitializationMode", i)?)?;
                let step = lib.sym::<unsafe extern "C" fn(
                    Inst,
                    f64,
                    f64,
                    bool,
                    *mut bool,
                    *mut bool,
                    *mut bool,
                    *mut f64,
                ) -> Status>("fmi3DoStep")?;
                let (mut a, mut b, mut e, mut t) = (true, true, true, 0.0);
                // SAFETY: valid out-pointers.
                ok("step", unsafe {
                    step(i, 0.0, 0.01, false, &mut a, &mut b, &mut e, &mut t)
                })?;
            }
            Ok(())
        };
        run::<M>(lib, true, body, v(R::T), leak)
    }

    pub fn plant_cycle(lib: &Lib, leak: bool) -> Result<(), String> {
        use plant::{Plant, R};
        type M = Plant;
        let v = |r: R| vr_of::<M>(&R::TABLE[r as usize]);
        let body = |i: Inst| -> Result<(), String> {
            let enter = lib
                .sym::<unsafe extern "C" fn(Inst, bool, f64, f64, bool, f64) -> Status>(
                    "fmi3EnterInitializationMode",
                )?;
            // SAFETY: a live instance.
            ok("enter init", unsafe {
                enter(i, false, 0.0, 0.0, false, 0.0)
            })?;
            ok("exit init", lib.call("fmi3ExitInitializationMode", i)?)?;
            ok("T", lib.set_f64(i, v(R::T), &[10.0])?)?;
            let step = lib.sym::<unsafe extern "C" fn(
                Inst,
                f64,
                f64,
                bool,
                *mut bool,
                *mut bool,
                *mut bool,
                *mut f64,
            ) -> Status>("fmi3DoStep")?;
            let (mut a, mut b, mut e, mut t) = (true, true, true, 0.0);
            // SAFETY: valid out-pointers.
            ok("step", unsafe {
                step(i, 0.0, 0.01, false, &mut a, &mut b, &mut e, &mut t)
            })?;
            Ok(())
        };
        run::<M>(lib, false, body, v(R::P_X), leak)
    }
}
