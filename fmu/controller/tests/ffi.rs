//! The controller FMU through its C symbols (libloading), as an importer sees it.

use uav_erg_fmi2::ffi::FUNCTIONS;
use uav_erg_fmi2::host::{cdylib_beside_test, Fmu, State};
use uav_erg_fmi2::xml::guid;
use uav_erg_fmi2::Status;
use uav_erg_fmu_models::controller::{Controller, I, R};

fn load() -> Fmu {
    let path = cdylib_beside_test("uav_erg_controller", env!("CARGO_PKG_NAME"));
    // SAFETY: our own FMU binary.
    unsafe { Fmu::load(&path) }.unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

const OUTPUTS: [R; 11] = [
    R::T,
    R::TAU_X,
    R::TAU_Y,
    R::TAU_Z,
    R::W_X,
    R::W_Y,
    R::W_Z,
    R::THETA,
    R::DELTA_W,
    R::DELTA_THETA,
    R::ALPHA_ERR_DEG,
];

fn vrs(v: &[R]) -> Vec<u32> {
    v.iter().map(|r| *r as u32).collect()
}

#[test]
fn exports_all_34_functions() {
    let fmu = load();
    let missing: Vec<_> = FUNCTIONS.iter().filter(|f| !fmu.has_symbol(f)).collect();
    assert!(missing.is_empty(), "missing symbols: {missing:?}");
}

#[test]
fn instantiate_initialize_step_free_matches_the_core() {
    let fmu = load();
    let inst = fmu
        .instantiate("c1", &guid::<Controller>(), true)
        .expect("instantiate");
    assert_eq!(inst.setup(0.0), Status::Ok);
    assert_eq!(inst.enter_init(), Status::Ok);
    assert_eq!(inst.exit_init(), Status::Ok);
    // the same sample computed in-process by the core
    let params = uav_erg_fmu_models::reference::paper_point_scenario().params();
    let design = uav_erg::design::Design::new(&params).unwrap();
    let x = uav_erg::model::State::at_rest(nalgebra::Vector3::zeros(), 0.0);
    let mut gov = uav_erg::erg::Governor::new(&design, &x, None).unwrap();
    let r = uav_erg::erg::Reference::new([0.0, 80.0, 0.0], std::f64::consts::PI);
    for k in 0..5 {
        assert_eq!(inst.do_step(k as f64 * 1e-3, 1e-3), Status::Ok);
        let (s, out) = inst.get_real(&vrs(&OUTPUTS));
        assert_eq!(s, Status::Ok);
        let o = gov.step(&design, &x, &r);
        assert_eq!(out[0], o.thrust, "T at sample {k}");
        assert_eq!(out[5], o.w.y, "w_y at sample {k}");
        assert_eq!(out[8], o.delta_w, "delta_w at sample {k}");
        let (s, a) = inst.get_integer(&[I::ACTIVE as u32]);
        assert_eq!((s, a[0]), (Status::Ok, o.active.code()));
    }
    assert_eq!(inst.terminate(), Status::Ok);
}

#[test]
fn null_callbacks_and_null_resource_location_work() {
    let fmu = load();
    let inst = fmu
        .instantiate("nolog", &guid::<Controller>(), false)
        .expect("instantiate with NULL callbacks");
    assert_eq!(inst.setup(0.0), Status::Ok);
    assert_eq!(inst.enter_init(), Status::Ok);
    assert_eq!(inst.exit_init(), Status::Ok);
    assert_eq!(inst.do_step(0.0, 1e-3), Status::Ok);
    // an error without a logger is still just a status
    assert_eq!(inst.set_real(&[R::P_X as u32], &[f64::NAN]), Status::Error);
}

#[test]
fn wrong_guid_is_refused() {
    let fmu = load();
    assert!(fmu.instantiate("x", "{not-the-guid}", true).is_none());
}

#[test]
fn nan_input_and_wrong_order_give_error_and_log() {
    let fmu = load();
    let inst = fmu.instantiate("bad", &guid::<Controller>(), true).unwrap();
    assert_eq!(inst.do_step(0.0, 1e-3), Status::Error);
    let logs = inst.logs();
    assert!(
        logs.iter().any(|(s, c, m)| *s == Status::Error
            && c == "logStatusError"
            && m.contains("fmi2DoStep")),
        "{logs:?}"
    );
    let inst = fmu
        .instantiate("bad2", &guid::<Controller>(), true)
        .unwrap();
    assert_eq!(
        inst.set_real(&[R::V_Y as u32], &[f64::INFINITY]),
        Status::Error
    );
    assert!(inst.logs().iter().any(|(_, _, m)| m.contains("`v_y`")));
}

#[test]
fn serialized_state_restores_identical_outputs() {
    let fmu = load();
    let inst = fmu.instantiate("s", &guid::<Controller>(), true).unwrap();
    inst.setup(0.0);
    inst.enter_init();
    assert_eq!(inst.exit_init(), Status::Ok);
    let mut t = 0.0;
    let h = 1e-3;
    let run = |t: &mut f64, n: usize| {
        let mut outs = Vec::new();
        for _ in 0..n {
            // a moving measured state so that outputs change
            inst.set_real(&[R::P_Y as u32], &[0.5 * *t]);
            assert_eq!(inst.do_step(*t, h), Status::Ok);
            *t += h;
            outs.push(inst.get_real(&vrs(&OUTPUTS)).1);
        }
        outs
    };
    run(&mut t, 50);
    let mut saved = State(std::ptr::null_mut());
    assert_eq!(inst.get_state(&mut saved), Status::Ok);
    let (s, bytes) = inst.serialize(&saved);
    assert_eq!(s, Status::Ok);
    let t_saved = t;
    let first = run(&mut t, 50);
    let mut restored = State(std::ptr::null_mut());
    assert_eq!(inst.deserialize(&bytes, &mut restored), Status::Ok);
    assert_eq!(inst.set_state(&restored), Status::Ok);
    t = t_saved;
    let again = run(&mut t, 50);
    assert_eq!(first, again);
    assert_eq!(inst.free_state(&mut saved), Status::Ok);
    assert_eq!(inst.free_state(&mut restored), Status::Ok);
    assert!(saved.0.is_null() && restored.0.is_null());
    // a truncated buffer is an error, not a crash
    let mut bad = State(std::ptr::null_mut());
    assert_eq!(
        inst.deserialize(&bytes[..bytes.len() / 2], &mut bad),
        Status::Error
    );
}
