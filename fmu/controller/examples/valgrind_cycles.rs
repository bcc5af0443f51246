//! Driver for a valgrind leak check of both FMU binaries through their C symbols:
//! N instantiate ... free cycles each (FMU state get/serialize/deserialize/free, one
//! logged error), a few with the controller's offline design and a step, every plant
//! cycle initialized and stepped.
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
    println!("{n} controller and {n} plant instantiate/free cycles done");
    Ok(())
}
