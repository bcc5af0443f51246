//! No memory leak over 1000 instantiate/free cycles, measured with glibc's malloc
//! statistics across the FFI (one test per binary: no other test thread allocates).
//!
//! glibc's per-thread cache (tcache) keeps freed chunks counted as "in use", which
//! makes the statistics drift by a few KiB; the test therefore re-runs itself with
//! `GLIBC_TUNABLES=glibc.malloc.tcache_count=0`, under which the count is exact.

use uav_erg_fmi2::host::{cdylib_beside_test, malloc_in_use, Fmu, State};
use uav_erg_fmi2::xml::guid;
use uav_erg_fmi2::Status;
use uav_erg_fmu_models::controller::{Controller, R};

/// One instantiate ... free cycle; `full` also runs the offline design and a step;
/// `leak_a_state` forgets to free one FMU state (to show the measurement sees leaks).
fn cycle(fmu: &Fmu, full: bool, leak_a_state: bool) {
    let inst = fmu
        .instantiate("leak", &guid::<Controller>(), true)
        .unwrap();
    assert_eq!(inst.setup(0.0), Status::Ok);
    assert_eq!(inst.enter_init(), Status::Ok);
    assert_eq!(
        inst.set_real(&[R::R_X as u32, R::KP as u32], &[1.0, 1.0966]),
        Status::Ok
    );
    if full {
        assert_eq!(inst.exit_init(), Status::Ok);
        assert_eq!(inst.do_step(0.0, 0.01), Status::Ok);
    }
    let mut s = State(std::ptr::null_mut());
    assert_eq!(inst.get_state(&mut s), Status::Ok);
    let (st, bytes) = inst.serialize(&s);
    assert_eq!(st, Status::Ok);
    assert_eq!(inst.deserialize(&bytes, &mut s), Status::Ok);
    if !leak_a_state {
        assert_eq!(inst.free_state(&mut s), Status::Ok);
    }
    // an error path (logged) must not leak either
    assert_eq!(inst.set_real(&[R::T as u32], &[1.0]), Status::Error);
}

const TUNABLE: &str = "glibc.malloc.tcache_count=0";

#[test]
fn no_leak_over_1000_instantiate_free_cycles() {
    if !std::env::var("GLIBC_TUNABLES").is_ok_and(|v| v.contains(TUNABLE)) {
        let exe = std::env::current_exe().unwrap();
        let out = std::process::Command::new(exe)
            .args([
                "--exact",
                "no_leak_over_1000_instantiate_free_cycles",
                "--nocapture",
            ])
            .env("GLIBC_TUNABLES", TUNABLE)
            .output()
            .unwrap();
        eprintln!("{}", String::from_utf8_lossy(&out.stderr));
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stdout)
        );
        return;
    }
    let path = cdylib_beside_test("uav_erg_controller", env!("CARGO_PKG_NAME"));
    // SAFETY: our own FMU binary.
    let fmu = unsafe { Fmu::load(&path) }.unwrap();
    let mut report = Vec::new();
    let mut measure = |label: &str, n: usize, full: bool, leak: bool| {
        let before = malloc_in_use();
        for _ in 0..n {
            cycle(&fmu, full, leak);
        }
        let grown = malloc_in_use() as i64 - before as i64;
        report.push(format!("{label}: {grown} bytes"));
        grown
    };
    measure("warm-up", 3, true, false);
    let a = measure("3 full cycles (design, step)", 3, true, false);
    let b = measure("1000 instantiate/free cycles", 1000, false, false);
    let c = measure("3 more full cycles", 3, true, false);
    let d = measure("100 cycles leaking one FMU state each", 100, false, true);
    eprintln!("{}", report.join("\n"));
    assert!(a == 0 && c == 0, "full cycles leak: {report:?}");
    assert!(b == 0, "instantiate/free cycles leak: {report:?}");
    // the measurement sees a leak of 100 states (each holds every variable value)
    assert!(
        d > 100 * 8 * R::TABLE.len() as i64,
        "detector blind: {report:?}"
    );
}
