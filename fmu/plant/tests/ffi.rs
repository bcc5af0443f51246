//! The plant FMU through its C symbols (libloading), as an importer sees it.

use uav_erg_fmi2::ffi::FUNCTIONS;
use uav_erg_fmi2::host::{cdylib_beside_test, Fmu};
use uav_erg_fmi2::xml::guid;
use uav_erg_fmi2::Status;
use uav_erg_fmu_models::plant::{Plant, R};

fn load() -> Fmu {
    let path = cdylib_beside_test("uav_plant", env!("CARGO_PKG_NAME"));
    // SAFETY: our own FMU binary.
    unsafe { Fmu::load(&path) }.unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn exports_all_34_functions() {
    let fmu = load();
    let missing: Vec<_> = FUNCTIONS.iter().filter(|f| !fmu.has_symbol(f)).collect();
    assert!(missing.is_empty(), "missing symbols: {missing:?}");
}

#[test]
fn free_fall_from_rest_follows_g_t2_over_2() {
    let fmu = load();
    let inst = fmu.instantiate("p", &guid::<Plant>(), true).unwrap();
    assert_eq!(inst.setup(0.0), Status::Ok);
    assert_eq!(inst.enter_init(), Status::Ok);
    assert_eq!(inst.set_real(&[R::P0_Y as u32], &[5.0]), Status::Ok);
    assert_eq!(inst.exit_init(), Status::Ok);
    assert_eq!(inst.set_real(&[R::T as u32], &[0.0]), Status::Ok);
    // variable communication steps adding up to 1 s
    let mut t = 0.0;
    for h in [0.1, 0.25, 0.005, 0.145, 0.5] {
        assert_eq!(inst.do_step(t, h), Status::Ok);
        t += h;
    }
    let (s, p) = inst.get_real(&[R::P_X as u32, R::P_Y as u32, R::P_Z as u32, R::V_Z as u32]);
    assert_eq!(s, Status::Ok);
    assert!((p[2] - 0.5 * 9.81).abs() < 1e-9, "z = {}", p[2]);
    assert!((p[3] - 9.81).abs() < 1e-9, "v_z = {}", p[3]);
    assert_eq!((p[0], p[1]), (0.0, 5.0));
    assert_eq!(inst.terminate(), Status::Ok);
    // set after terminate: error + log
    assert_eq!(inst.set_real(&[R::T as u32], &[1.0]), Status::Error);
    assert!(inst
        .logs()
        .iter()
        .any(|(s, _, m)| *s == Status::Error && m.contains("illegal call sequence")));
}

#[test]
fn bad_inertia_and_nan_input_give_error() {
    let fmu = load();
    let inst = fmu.instantiate("j", &guid::<Plant>(), false).unwrap();
    inst.setup(0.0);
    inst.enter_init();
    assert_eq!(inst.set_real(&[R::J_XY as u32], &[0.05]), Status::Ok);
    assert_eq!(inst.exit_init(), Status::Error);
    let inst = fmu.instantiate("n", &guid::<Plant>(), true).unwrap();
    inst.setup(0.0);
    inst.enter_init();
    assert_eq!(inst.exit_init(), Status::Ok);
    assert_eq!(
        inst.set_real(&[R::TAU_X as u32], &[f64::NAN]),
        Status::Error
    );
    assert!(inst.logs().iter().any(|(_, _, m)| m.contains("`tau_x`")));
}

#[test]
fn outputs_read_in_initialization_mode_are_the_initial_state() {
    let fmu = load();
    let inst = fmu.instantiate("i", &guid::<Plant>(), true).unwrap();
    assert_eq!(inst.setup(0.0), Status::Ok);
    assert_eq!(inst.enter_init(), Status::Ok);
    let set = inst.set_real(&[R::P0_Y as u32, R::Q0_W as u32], &[4.0, 2.0]);
    assert_eq!(set, Status::Ok);
    let (s, x) = inst.get_real(&[R::P_Y as u32, R::Q_W as u32]);
    assert_eq!((s, x), (Status::Ok, vec![4.0, 1.0])); // q0 normalized
                                                      // not calculable (J not positive definite): a warning, still in initialization mode
    assert_eq!(inst.set_real(&[R::J_XX as u32], &[-1.0]), Status::Ok);
    assert_eq!(inst.get_real(&[R::P_Y as u32]).0, Status::Warning);
    assert!(inst
        .logs()
        .iter()
        .any(|(s, _, m)| *s == Status::Warning && m.contains("cannot be calculated yet")));
    assert_eq!(inst.set_real(&[R::J_XX as u32], &[0.0082]), Status::Ok);
    assert_eq!(inst.exit_init(), Status::Ok);
    assert_eq!(inst.get_real(&[R::P_Y as u32]), (Status::Ok, vec![4.0]));
}
