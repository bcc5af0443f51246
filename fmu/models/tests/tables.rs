//! The variable tables: defaults, names of SPEC section 9, generated XML.

use uav_erg_fmi2::xml::guid;
use uav_erg_fmu_common::{Causality, Model, Standard, Values};
use uav_erg_fmu_models::controller::{active_code, params_from, Controller, I, MAX_CONSTRAINTS};
use uav_erg_fmu_models::package::{documentation_of, model_description3_of, model_description_of};
use uav_erg_fmu_models::plant::Plant;
use uav_erg_fmu_models::reference::paper_point_scenario;

#[test]
fn controller_defaults_are_the_paper_scenario_with_a_point_vehicle() {
    for std in [Standard::Fmi2, Standard::Fmi3] {
        let v = Values::start(Controller::REALS, Controller::INTEGERS, std);
        // rotors_declared = 0 by default: the rigid body
        assert_eq!(params_from(&v), paper_point_scenario().params(), "{std:?}");
    }
}

#[test]
fn fmi2_scalar_views_start_at_their_array_elements() {
    // wall1_c_x .. sphere4_R start where the FMI 3.0 arrays do (0 beyond them)
    let mut seen = 0;
    for v in Controller::REALS {
        if let Some((a, i)) = v.element_of {
            let arr = &Controller::REALS[a as usize];
            assert!(arr.array.is_some(), "{} views a scalar row", v.name);
            let want = arr.array_start.get(i as usize).copied().unwrap_or(0.0);
            assert_eq!(v.start, Some(want), "{}", v.name);
            assert_eq!(v.unit, arr.unit, "{}", v.name);
            seen += 1;
        }
    }
    assert_eq!(seen, 32);
}

#[test]
fn setting_a_scalar_view_writes_the_array_the_model_reads() {
    let mut v = Values::start(Controller::REALS, Controller::INTEGERS, Standard::Fmi2);
    let by = |n: &str| Controller::REALS.iter().find(|x| x.name == n).unwrap();
    v.set_real(by("sphere1_R"), 9.5);
    v.set_real(by("wall2_d"), 7.0);
    assert_eq!(v.get_real(by("sphere1_R")), 9.5);
    assert_eq!(params_from(&v).spheres[0].radius, 9.5);
    v[I::N_WALLS] = 2;
    let p = params_from(&v);
    assert_eq!(p.walls.len(), 2);
    assert_eq!(p.walls[1].d, 7.0);
}

#[test]
fn plant_defaults_are_the_paper_vehicle_at_rest() {
    let s = paper_point_scenario();
    let v = Values::start(Plant::REALS, Plant::INTEGERS, Standard::Fmi2);
    let by_name = |n: &str| {
        let var = Plant::REALS.iter().find(|x| x.name == n).unwrap();
        v.real[var.vr as usize]
    };
    assert_eq!(by_name("m"), s.vehicle.m);
    assert_eq!(by_name("J_xx"), s.vehicle.j[0][0]);
    assert_eq!(by_name("J_zz"), s.vehicle.j[2][2]);
    assert_eq!(by_name("g"), s.vehicle.g);
    assert_eq!(by_name("q0_w"), 1.0);
    assert_eq!(by_name("T"), s.vehicle.m * s.vehicle.g);
}

fn names<M: Model>(c: Causality) -> Vec<&'static str> {
    names_in::<M>(c, Standard::Fmi2)
}

fn names_in<M: Model>(c: Causality, std: Standard) -> Vec<&'static str> {
    M::REALS
        .iter()
        .chain(M::INTEGERS)
        .filter(|v| v.causality == c && v.in_standard(std))
        .map(|v| v.name)
        .collect()
}

/// The rotor level of issue 20 (SPEC section 16), appended to the tables.
const ROTOR_OUTPUTS: &str = "w_cmd_1 w_cmd_2 w_cmd_3 w_cmd_4 rotor_health_1 rotor_health_2 rotor_health_3 rotor_health_4 unallocated_T unallocated_tau_x unallocated_tau_y unallocated_tau_z";
const ROTOR_FAULTS: &str = "rotor_fault_1 rotor_fault_2 rotor_fault_3 rotor_fault_4";
const ROTOR_PARAMS: &str =
    "arm_m k_f k_m w_min w_max tau_m k_d c_d_z health_memory_s health_confirm_s";

#[test]
fn controller_names_are_those_of_spec_section_9() {
    let state = "p_x p_y p_z v_x v_y v_z q_w q_x q_y q_z omega_x omega_y omega_z";
    let inputs = format!("{state} r_x r_y r_z phi");
    assert_eq!(names::<Controller>(Causality::Input).join(" "), inputs);
    assert_eq!(
        names::<Controller>(Causality::Output).join(" "),
        format!("T tau_x tau_y tau_z w_x w_y w_z theta delta_w delta_theta alpha_err_deg {ROTOR_OUTPUTS} active_constraint {ROTOR_FAULTS}")
    );
    let mut params = String::from("m J_xx J_yy J_zz J_xy J_xz J_yz g kp kd hp hd T_max tau_max dalpha_deg epsilon eta kappa_w kappa_theta kappa_tau kappa_T kappa_wall kappa_obs dGamma_in dGamma_out eta_w eta_theta zeta delta circulation_a erg_step");
    for i in 1..=4 {
        params += &format!(" wall{i}_c_x wall{i}_c_y wall{i}_c_z wall{i}_d");
    }
    for i in 1..=4 {
        params += &format!(" sphere{i}_x sphere{i}_y sphere{i}_z sphere{i}_R");
    }
    params += " disturbance_accel_max observer_bandwidth"; // issue 10, appended
    params += " horizon_s kappa_terminal"; // issue 11, appended
    params += &format!(" {ROTOR_PARAMS}"); // issue 20, appended
    params += " c_d_x c_d_y"; // issue 32, appended
    params += " n_walls n_spheres hold_until_measured dsm strict"; // strict: issue 18
    params += " health_estimation mixer_priority"; // issue 20, appended
    params += " rotors_declared"; // issue 32, appended
    assert_eq!(names::<Controller>(Causality::Parameter).join(" "), params);
    // FMI 3.0: the same, with arrays for the walls and spheres
    let fmi3 = names_in::<Controller>(Causality::Parameter, Standard::Fmi3).join(" ");
    let (head, _) = params.split_once(" wall1_c_x").unwrap();
    assert_eq!(
        fmi3,
        format!("{head} wall_c wall_d sphere_center sphere_R disturbance_accel_max observer_bandwidth horizon_s kappa_terminal {ROTOR_PARAMS} c_d_x c_d_y n_walls n_spheres hold_until_measured dsm strict health_estimation mixer_priority rotors_declared")
    );
    assert_eq!(names::<Plant>(Causality::Output).join(" "), state);
    assert_eq!(
        names::<Plant>(Causality::Input).join(" "),
        "T tau_x tau_y tau_z"
    );
}

#[test]
fn model_descriptions_list_every_output_without_direct_feedthrough() {
    for (xml, n_out) in [
        (model_description_of::<Controller>().unwrap(), 28),
        (model_description_of::<Plant>().unwrap(), 13),
    ] {
        let outputs = xml
            .split("<Outputs>")
            .nth(1)
            .unwrap()
            .split("</Outputs>")
            .next()
            .unwrap();
        assert_eq!(outputs.matches("<Unknown ").count(), n_out);
        assert_eq!(outputs.matches(r#"dependencies="""#).count(), n_out);
        assert_eq!(
            xml.matches("<ScalarVariable ").count(),
            xml.matches("</ScalarVariable>").count()
        );
    }
}

#[test]
fn fmi3_model_descriptions_have_arrays_sized_by_structural_parameters() {
    let xml = model_description3_of::<Controller>().unwrap();
    assert!(xml.contains(r#"fmiVersion="3.0""#));
    assert_eq!(xml.matches("<Output ").count(), 28);
    assert_eq!(xml.matches("<InitialUnknown ").count(), 28);
    assert_eq!(xml.matches(r#"causality="structuralParameter""#).count(), 2);
    assert_eq!(xml.matches("<Dimension valueReference=").count(), 4);
    assert_eq!(xml.matches(r#"<Dimension start="3"/>"#).count(), 2);
    assert!(xml.contains(r#"<UInt64 name="n_walls""#));
    assert!(xml.contains(r#"<DisplayUnit name="deg""#));
    assert!(xml.contains(r#"unit="rad" displayUnit="deg""#));
    assert!(!xml.contains("wall1_c_x"));
    let plant = model_description3_of::<Plant>().unwrap();
    assert_eq!(plant.matches("<Output ").count(), 13);
    assert_ne!(
        uav_erg_fmi3::xml::token::<Controller>(),
        guid::<Controller>()
    );
}

#[test]
fn guids_differ_between_models_and_documentation_names_them() {
    assert_ne!(guid::<Controller>(), guid::<Plant>());
    assert_eq!(guid::<Controller>().len(), 38);
    let doc = documentation_of::<Controller>(Standard::Fmi2);
    assert!(doc.contains(&guid::<Controller>()) && doc.contains("active_constraint"));
}

#[test]
fn the_robust_margin_and_the_observer_are_controller_parameters() {
    let mut v = Values::start(Controller::REALS, Controller::INTEGERS, Standard::Fmi2);
    let set = |v: &mut Values, n: &str, x: f64| {
        let var = Controller::REALS.iter().find(|r| r.name == n).unwrap();
        v.real[var.vr as usize] = x;
    };
    set(&mut v, "disturbance_accel_max", 0.5);
    set(&mut v, "observer_bandwidth", 2.0);
    let p = params_from(&v);
    assert_eq!(p.erg.disturbance_accel_max, 0.5);
    assert_eq!(p.erg.observer_bandwidth, 2.0);
    let d = uav_erg::design::Design::new(&p).unwrap();
    assert!(d.robust.is_some_and(|r| r.bound > 0.0));
}

#[test]
fn active_constraint_codes_are_unique_up_to_the_largest_arrays() {
    use uav_erg::erg::Active;
    let n = MAX_CONSTRAINTS as usize;
    let mut all: Vec<Active> = vec![Active::Attitude, Active::Torque, Active::Thrust];
    all.extend((0..n).map(Active::Wall));
    all.extend((0..n).map(Active::Sphere));
    let mut codes: Vec<i32> = all.iter().map(|a| active_code(*a)).collect();
    // the FMI 2.0 range keeps the core's codes
    assert!((0..4).all(|i| active_code(Active::Wall(i)) == Active::Wall(i).code()));
    assert_eq!(active_code(Active::Sphere(8)), 29);
    assert_eq!(active_code(Active::Wall(9)), 1010);
    codes.sort();
    codes.dedup();
    assert_eq!(codes.len(), all.len());
}

#[test]
fn controller_rotor_defaults_are_the_harness_quadrotor() {
    use uav_erg_fmu_models::controller::{health_config_from, rotors_from};
    // `--plant quadrotor` flies scenarios/paper.toml's [rotors] (harness Rotors::spec_of);
    // of its frame drag the FMU has c_D,z only (the one the health estimator uses)
    let full = uav_erg::scenario::Scenario::paper().rotors.unwrap();
    let paper = uav_erg::rotors::RotorsSpec {
        c_d: [0.0, 0.0, full.c_d[2]],
        ..full
    };
    for std in [Standard::Fmi2, Standard::Fmi3] {
        let v = Values::start(Controller::REALS, Controller::INTEGERS, std);
        assert_eq!(rotors_from(&v), paper, "{std:?}");
        assert_eq!(
            health_config_from(&v),
            uav_erg::health::HealthConfig::for_rotors(&paper),
            "{std:?}"
        );
        assert_eq!(v[I::HEALTH_ESTIMATION], 0);
    }
}

#[test]
fn rotor_parameters_are_validated_with_their_fmu_names() {
    use uav_erg_fmu_common::Logger;
    use uav_erg_fmu_models::controller::{rotor_layer, R};
    let log = Logger::silent("test");
    let ok = Values::start(Controller::REALS, Controller::INTEGERS, Standard::Fmi2);
    assert!(rotor_layer(&ok, &log).is_ok());
    for (r, x, name) in [
        (R::K_F, 0.0, "`k_f` = 0"),
        (R::W_MAX, 50.0, "`w_max` = 50 (w_min = 100)"),
        (R::C_D_Z, -1.0, "`c_d_z` = -1"),
        (R::ARM_M, -0.2, "`arm_m` = -0.2"),
        (R::HEALTH_MEMORY_S, 0.0, "`health_memory_s` = 0"),
    ] {
        let mut v = ok.clone();
        v[r] = x;
        let e = rotor_layer(&v, &log).unwrap_err();
        assert!(
            e.starts_with("rotor parameters: invalid ") && e.contains(name),
            "{e}"
        );
    }
}

#[test]
fn kappas_at_their_start_take_the_margin_kinds_defaults_and_a_set_one_wins() {
    use uav_erg::params::{Dsm, MarginKappas, StepRule};
    let by = |n: &str| Controller::REALS.iter().find(|x| x.name == n).unwrap();
    for std in [Standard::Fmi2, Standard::Fmi3] {
        for (code, dsm, rule) in uav_erg::params::MARGIN_CODES {
            let mut v = Values::start(Controller::REALS, Controller::INTEGERS, std);
            v[I::DSM] = code;
            let e = params_from(&v).erg;
            assert_eq!((e.dsm, e.step_rule), (dsm, rule), "{std:?} dsm = {code}");
            assert_eq!(
                e.kappas(),
                MarginKappas::defaults_for(dsm),
                "{std:?} dsm = {code}"
            );
            v.set_real(by("kappa_w"), 0.7);
            v.set_real(by("horizon_s"), 2.0);
            let k = params_from(&v).erg.kappas();
            assert_eq!((k.kappa_w, k.horizon_s), (0.7, 2.0), "{std:?} dsm = {code}");
            assert_eq!(k.kappa_tau, MarginKappas::defaults_for(dsm).kappa_tau);
        }
    }
    // the trajectory defaults are not the Lyapunov ones (their units differ)
    assert_ne!(MarginKappas::LYAPUNOV, MarginKappas::TRAJECTORY);
    assert_eq!(
        uav_erg::params::margins_from_code(2).unwrap(),
        (Dsm::Trajectory, StepRule::VerifiedJump)
    );
}

#[test]
fn kappa_descriptions_name_the_cores_defaults_of_both_kinds() {
    use uav_erg::params::MarginKappas;
    let (l, t) = (MarginKappas::LYAPUNOV, MarginKappas::TRAJECTORY);
    for (name, a, b) in [
        ("kappa_w", l.kappa_w, t.kappa_w),
        ("kappa_theta", l.kappa_theta, t.kappa_theta),
        ("kappa_tau", l.kappa_tau, t.kappa_tau),
        ("kappa_T", l.kappa_t, t.kappa_t),
        ("kappa_wall", l.kappa_wall, t.kappa_wall),
        ("kappa_obs", l.kappa_obs, t.kappa_obs),
    ] {
        let v = Controller::REALS.iter().find(|x| x.name == name).unwrap();
        assert_eq!(v.start, Some(0.0), "{name}");
        let want =
            format!("0 = the default of the chosen margin kind dsm (Lyapunov {a}, trajectory {b})");
        assert!(
            v.description.ends_with(&want),
            "{name}: {:?} lacks {want:?}",
            v.description
        );
    }
    for (name, x) in [
        ("horizon_s", format!("({} s)", t.horizon_s)),
        ("kappa_terminal", format!("({})", t.kappa_terminal)),
    ] {
        let v = Controller::REALS.iter().find(|r| r.name == name).unwrap();
        assert_eq!(v.start, Some(0.0), "{name}");
        assert!(
            v.description.ends_with(&format!("0 = the default {x}")),
            "{name}: {:?}",
            v.description
        );
        assert_eq!(l.horizon_s, t.horizon_s);
        assert_eq!(l.kappa_terminal, t.kappa_terminal);
    }
    let dsm = Controller::INTEGERS
        .iter()
        .find(|x| x.name == "dsm")
        .unwrap();
    assert!(
        dsm.description
            .contains("2 trajectory with the verified jump"),
        "{}",
        dsm.description
    );
}
