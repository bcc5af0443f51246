//! Bad input: every validation rule returns a typed error naming the field; nothing panics.

use nalgebra::Vector3;
use uav_erg::design::Design;
use uav_erg::erg::Governor;
use uav_erg::model::State;
use uav_erg::params::{Params, Sphere, Wall};
use uav_erg::scenario::Scenario;
use uav_erg::ParamError;

fn field_of(p: &Params) -> String {
    match Design::new(p) {
        Ok(_) => panic!("expected an error"),
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains(e.field()),
                "message {msg:?} must name the field"
            );
            e.field().to_string()
        }
    }
}

#[test]
fn every_parameter_rule_names_its_field() {
    type Edit = fn(&mut Params);
    let cases: Vec<(&str, Edit)> = vec![
        ("m", |p| p.vehicle.m = 0.0),
        ("m", |p| p.vehicle.m = f64::NAN),
        ("g", |p| p.vehicle.g = -1.0),
        ("J", |p| p.vehicle.j[(2, 2)] = -0.1),
        ("J_xy", |p| p.vehicle.j[(0, 1)] = 0.001),
        ("J_xz", |p| p.vehicle.j[(2, 0)] = f64::INFINITY),
        ("kp", |p| p.gains.kp = 0.0),
        ("kd", |p| p.gains.kd = -1.0),
        ("hp", |p| p.gains.hp = f64::NAN),
        ("hd", |p| p.gains.hd = 0.0),
        ("T_max", |p| p.limits.t_max = 19.0),
        ("T_max", |p| p.limits.t_max = f64::NAN),
        ("tau_max", |p| p.limits.tau_max = 0.0),
        ("dalpha_deg", |p| p.limits.dalpha = 0.0),
        ("dalpha_deg", |p| p.limits.dalpha = 60f64.to_radians()),
        ("dalpha_deg", |p| p.limits.dalpha = 100f64.to_radians()),
        ("epsilon", |p| p.choices.epsilon = Some(1.0)),
        ("eta", |p| p.choices.eta = Some(-1.0)),
        ("eta", |p| p.choices.eta = Some(1e3)),
        ("kappa_w", |p| p.erg.kappa_w = 0.0),
        ("kappa_theta", |p| p.erg.kappa_theta = -1.0),
        ("kappa_tau", |p| p.erg.kappa_tau = f64::NAN),
        ("kappa_T", |p| p.erg.kappa_t = 0.0),
        ("kappa_wall", |p| p.erg.kappa_wall = 0.0),
        ("kappa_obs", |p| p.erg.kappa_obs = 0.0),
        ("dGamma_in", |p| p.erg.dgamma_in = 0.0),
        ("dGamma_out", |p| p.erg.dgamma_out = 0.0),
        ("eta_w", |p| p.erg.eta_w = 0.0),
        ("eta_theta", |p| p.erg.eta_theta = 0.0),
        ("zeta", |p| p.erg.zeta = 0.0),
        ("delta", |p| p.erg.delta = 10.0),
        ("circulation_a", |p| p.erg.circulation_a = 1.5),
        ("erg_step", |p| p.erg.erg_step = 0.0),
        ("erg_step", |p| p.erg.erg_step = 1.0),
        ("wall1_c", |p| p.walls[0].c = Vector3::zeros()),
        ("wall1_d", |p| p.walls[0].d = f64::NAN),
        ("wall1_c_y", |p| p.walls[0].c.y = f64::INFINITY),
        ("sphere1_R", |p| p.spheres[0].radius = 0.0),
        ("sphere1_x", |p| p.spheres[0].center.x = f64::NAN),
        (
            "Theorem 2: sphere1 and sphere2 influence regions apart",
            |p| {
                p.spheres.push(Sphere {
                    center: Vector3::new(0.0, 40.0, 0.0),
                    radius: 8.0,
                })
            },
        ),
        (
            "Theorem 2: sphere1 and wall2 influence regions apart",
            |p| {
                p.walls.push(Wall {
                    c: Vector3::new(0.0, -1.0, 0.0),
                    d: 33.0,
                })
            },
        ),
    ];
    for (field, edit) in cases {
        let mut p = Params::paper();
        edit(&mut p);
        assert_eq!(field_of(&p), field);
    }
}

#[test]
fn initial_condition_inside_a_sphere_is_refused() {
    let p = Params::paper();
    let d = Design::new(&p).unwrap();
    let x = State::at_rest(Vector3::new(0.0, 20.0, 0.0), 0.0);
    match Governor::new(&d, &x, None) {
        Err(ParamError::InitialCondition { margin, value, .. }) => {
            assert!(margin.starts_with("Delta_obs1"), "{margin}");
            assert!(value < 0.0);
        }
        other => panic!("expected eq. 56 error, got {other:?}"),
    }
    let behind = State::at_rest(Vector3::new(-50.0, -50.0, 0.0), 0.0);
    assert!(
        matches!(Governor::new(&d, &behind, None), Err(ParamError::InitialCondition { ref margin, .. }) if margin.starts_with("Delta_wall1"))
    );
    let mut fast = State::at_rest(Vector3::zeros(), 0.0);
    fast.v = Vector3::new(30.0, 0.0, 0.0);
    assert!(matches!(
        Governor::new(&d, &fast, None),
        Err(ParamError::InitialCondition { .. })
    ));
    let mut nan = State::at_rest(Vector3::zeros(), 0.0);
    nan.p.x = f64::NAN;
    assert!(matches!(
        Governor::new(&d, &nan, None),
        Err(ParamError::Invalid { .. })
    ));
}

#[test]
fn scenario_errors_name_the_key() {
    let good = include_str!("../scenarios/paper.toml");
    assert!(Scenario::from_toml(good).is_ok());
    let cases = [
        (
            good.replace("duration_s = 60.0", "duration_s = -1.0"),
            "duration_s",
        ),
        (
            good.replace("tolerance_m = 0.1", "tolerance_m = 0.1\nbogus = 3"),
            "bogus",
        ),
        (good.replace("t = 0.0\n", "t = -2.0\n"), "references[0].t"),
        (good.replace("m = 2.0", "m = \"heavy\""), "m"),
        (
            good.replace("radius = 0.25", "radius = -0.25"),
            "vehicle.shape.radius",
        ),
        (
            good.replace("erg_step = 0.001", "erg_step = 0.0015"),
            "sim.plant_step_s",
        ),
        (
            good.replace(
                "tolerance_m = 0.1",
                "tolerance_m = 0.1\ntolerance_yaw_deg = 0.0",
            ),
            "tolerance_yaw_deg",
        ),
        (
            format!("{good}\n[sim]\nrapier_substeps = 0\n"),
            "sim.rapier_substeps",
        ),
        (
            format!("{good}\n[fault_tolerance]\nhealth_estimation = true\nyaw_detour_s = -1.0\n"),
            "fault_tolerance.yaw_detour_s",
        ),
    ];
    for (text, key) in cases {
        let e = Scenario::from_toml(&text).expect_err(key);
        assert!(e.to_string().contains(key), "{e} should name {key}");
    }
}

#[test]
fn a_design_reused_for_new_constraints_equals_a_fresh_one() {
    let base = Design::new(&Params::paper()).unwrap();
    let mut p = Params::paper();
    p.walls[0].d += 7.0;
    p.spheres[0].center.x += 3.0;
    p.spheres[0].radius = 5.0;
    p.erg.zeta = 4.0;
    assert_eq!(base.with_constraints(&p).unwrap(), Design::new(&p).unwrap());
    // overlapping influence regions stay an error naming Theorem 2
    p.spheres[0].center = nalgebra::Vector3::new(-30.0, -30.0, 0.0);
    let e = base.with_constraints(&p).unwrap_err();
    assert!(e.to_string().contains("Theorem 2"), "{e}");
    // another vehicle: a full design
    p = Params::paper();
    p.vehicle.m = 2.5;
    assert_eq!(base.with_constraints(&p).unwrap(), Design::new(&p).unwrap());
}
