//! The variable tables: defaults, names of SPEC section 9, generated XML.

use uav_erg_fmi2::xml::guid;
use uav_erg_fmi2::{Causality, Model, Values};
use uav_erg_fmu_models::controller::{params_from, Controller};
use uav_erg_fmu_models::package::{documentation_of, model_description_of};
use uav_erg_fmu_models::plant::Plant;
use uav_erg_fmu_models::reference::paper_point_scenario;

#[test]
fn controller_defaults_are_the_paper_scenario_with_a_point_vehicle() {
    let v = Values::start(Controller::REALS, Controller::INTEGERS);
    assert_eq!(params_from(&v), paper_point_scenario().params());
}

#[test]
fn plant_defaults_are_the_paper_vehicle_at_rest() {
    let s = paper_point_scenario();
    let v = Values::start(Plant::REALS, Plant::INTEGERS);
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
    M::REALS
        .iter()
        .chain(M::INTEGERS)
        .filter(|v| v.causality == c)
        .map(|v| v.name)
        .collect()
}

#[test]
fn controller_names_are_those_of_spec_section_9() {
    let state = "p_x p_y p_z v_x v_y v_z q_w q_x q_y q_z omega_x omega_y omega_z";
    let inputs = format!("{state} r_x r_y r_z phi");
    assert_eq!(names::<Controller>(Causality::Input).join(" "), inputs);
    assert_eq!(
        names::<Controller>(Causality::Output).join(" "),
        "T tau_x tau_y tau_z w_x w_y w_z theta delta_w delta_theta alpha_err_deg active_constraint"
    );
    let mut params = String::from("m J_xx J_yy J_zz J_xy J_xz J_yz g kp kd hp hd T_max tau_max dalpha_deg epsilon eta kappa_w kappa_theta kappa_tau kappa_T kappa_wall kappa_obs dGamma_in dGamma_out eta_w eta_theta zeta delta circulation_a erg_step");
    for i in 1..=4 {
        params += &format!(" wall{i}_c_x wall{i}_c_y wall{i}_c_z wall{i}_d");
    }
    for i in 1..=4 {
        params += &format!(" sphere{i}_x sphere{i}_y sphere{i}_z sphere{i}_R");
    }
    params += " disturbance_accel_max observer_bandwidth"; // issue 10, appended
    params += " n_walls n_spheres";
    assert_eq!(names::<Controller>(Causality::Parameter).join(" "), params);
    assert_eq!(names::<Plant>(Causality::Output).join(" "), state);
    assert_eq!(
        names::<Plant>(Causality::Input).join(" "),
        "T tau_x tau_y tau_z"
    );
}

#[test]
fn model_descriptions_list_every_output_without_direct_feedthrough() {
    for (xml, n_out) in [
        (model_description_of::<Controller>().unwrap(), 12),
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
fn guids_differ_between_models_and_documentation_names_them() {
    assert_ne!(guid::<Controller>(), guid::<Plant>());
    assert_eq!(guid::<Controller>().len(), 38);
    let doc = documentation_of::<Controller>();
    assert!(doc.contains(&guid::<Controller>()) && doc.contains("active_constraint"));
}

#[test]
fn the_robust_margin_and_the_observer_are_controller_parameters() {
    let mut v = Values::start(Controller::REALS, Controller::INTEGERS);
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
