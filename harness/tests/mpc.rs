//! The MPC reference governor is correct in its own right: on the scenarios it flies it
//! keeps thrust, walls, spheres (vehicle shape) and attitude within their limits,
//! reaches r*, and its plans satisfy the constraints it states.

use std::path::Path;
use uav_erg::design::Design;
use uav_erg::model::{Command, IdealPlant, Plant};
use uav_erg::scenario::{ReferenceSpec, Scenario};
use uav_erg::sim::{r_star, BallGeometry, Summary};
use uav_erg_harness::mpc::{fly_mpc, MpcConfig, MpcError, MpcGovernor, MpcStats};

/// `scenarios/NAME.toml` if the repository has it, else the paper's example with
/// the goal `r` (phi = 180 deg).
fn scenario(name: &str, r: [f64; 3]) -> Scenario {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios")
        .join(format!("{name}.toml"));
    if file.exists() {
        return Scenario::from_file(&file).expect("scenario file parses");
    }
    let mut s = Scenario::paper();
    s.name = name.into();
    s.references = vec![ReferenceSpec {
        t: 0.0,
        r,
        phi_deg: 180.0,
    }];
    s
}

fn fly(s: &Scenario) -> (Summary, MpcStats) {
    let design = Design::new(&s.params()).expect("design");
    let mut plant = IdealPlant::new(
        &design.params.vehicle,
        s.initial_state(),
        s.sim.plant_step_s,
    );
    let mut geometry = BallGeometry::for_scenario(s);
    fly_mpc(
        s,
        &design,
        MpcConfig::default(),
        &mut plant,
        &mut geometry,
        "ideal",
        |_| {},
    )
    .expect("MPC flight")
}

fn assert_safe_and_reached(s: &Scenario) {
    let (sum, stats) = fly(s);
    let v = sum.violations;
    assert_eq!(
        (v.thrust, v.wall, v.obstacle, v.attitude),
        (0, 0, 0, 0),
        "{}: {sum:?}",
        s.name
    );
    assert!(sum.first_contact_s.is_none(), "{}: contact", s.name);
    assert!(sum.min_wall_distance_m > 0.0 && sum.min_obstacle_distance_m > 0.0);
    assert!(sum.max_thrust_n <= s.limits.t_max);
    assert!(sum.reached, "{}: not reached: {sum:?}", s.name);
    let design = Design::new(&s.params()).unwrap();
    let target = r_star(&design, &s.reference_at(s.duration_s).r);
    let fin = nalgebra::Vector3::from(sum.final_position);
    assert!(
        (fin - target).norm() < s.tolerance_m,
        "{}: {fin} vs r* {target}",
        s.name
    );
    assert_eq!(stats.fallbacks, 0, "{}: {stats:?}", s.name);
    assert!(stats.solves > 0);
}

#[test]
fn paper_flight_respects_constraints_and_reaches_the_goal() {
    assert_safe_and_reached(&scenario("paper", [0.0, 80.0, 0.0]));
}

#[test]
fn goal_behind_wall_stops_at_r_star_without_violations() {
    // x + y = -100 is behind the wall x + y >= -60
    assert_safe_and_reached(&scenario("goal_behind_wall", [-50.0, -50.0, 0.0]));
}

#[test]
fn walls_and_spheres_weaves_through_without_violations() {
    assert_safe_and_reached(&scenario("walls_and_spheres", [70.0, 0.0, 0.0]));
}

/// Every solve's plan on the three compared scenarios keeps its predicted positions
/// on the admissible side of every wall and outside every sphere with the margin delta
/// (up to the solve's slack, itself below the certificate's position tightening: the
/// cascade's excursion from the plan's model (43)), ends at an admissible steady state
/// and respects its slope bound.
#[test]
fn every_plan_respects_its_constraints_on_the_compared_scenarios() {
    for (name, r) in [
        ("paper", [0.0, 80.0, 0.0]),
        ("goal_behind_wall", [-50.0, -50.0, 0.0]),
        ("walls_and_spheres", [70.0, 0.0, 0.0]),
    ] {
        let s = scenario(name, r);
        check_plans(&s);
    }
}

fn check_plans(s: &Scenario) {
    let design = Design::new(&s.params()).unwrap();
    let p = &design.params;
    let mut plant = IdealPlant::new(&p.vehicle, s.initial_state(), s.sim.plant_step_s);
    let mut gov = MpcGovernor::new(&design, &plant.state(), MpcConfig::default()).unwrap();
    let slope = gov.limits().slope_step;
    let delta = p.erg.delta;
    let mut checked = 0;
    for k in 0..30_000 {
        let x = plant.state();
        let out = gov.step(&x, &s.reference_at(k as f64 * 1e-3)).unwrap();
        if out.solved {
            let slack = gov.last.expect("solve statistics").slack;
            // the plan's model is the outer loop (43); the true cascade's excursion from
            // it is what the certificate's position tightening bounds (walls and spheres
            // here are the tightened ones), so a plan may start that far inside its
            // margin, never further
            let bound = design.certificate.position_tightening;
            assert!(
                slack < bound,
                "{}: slack {slack} beyond the position tightening {bound}",
                s.name
            );
            for q in &gov.predicted()[1..] {
                for w in &p.walls {
                    assert!(
                        w.distance(q) >= delta - slack - 1e-6,
                        "{}: wall at {q}",
                        s.name
                    );
                }
                for sp in &p.spheres {
                    assert!(
                        sp.distance(q) >= delta - slack - 1e-6,
                        "{}: sphere at {q}",
                        s.name
                    );
                }
            }
            let plan = gov.plan();
            let last = plan[plan.len() - 1];
            // the terminal steady state w_N = p_N lies in the admissible set with margin delta
            for w in &p.walls {
                assert!(w.distance(&last) >= delta - 1e-4, "wall: {last}");
            }
            for sp in &p.spheres {
                assert!(sp.distance(&last) >= delta - 1e-4, "sphere: {last}");
            }
            for j in 1..plan.len() - 1 {
                let d2 = plan[j + 1] - 2.0 * plan[j] + plan[j - 1];
                assert!(
                    d2.amax() <= slope * (1.0 + 1e-6) + 1e-9,
                    "slope {d2} > {slope}"
                );
            }
            checked += 1;
        }
        plant.advance(
            &Command {
                thrust: out.thrust,
                torque: out.torque,
            },
            1e-3,
        );
    }
    assert!(checked >= 100, "{}: {checked}", s.name);
}

#[test]
fn bad_settings_are_typed_errors() {
    let s = Scenario::paper();
    let design = Design::new(&s.params()).unwrap();
    let x = s.initial_state();
    let short = MpcConfig {
        horizon: 2,
        ..MpcConfig::default()
    };
    assert!(matches!(
        MpcGovernor::new(&design, &x, short),
        Err(MpcError::Config {
            field: "horizon",
            ..
        })
    ));
    let odd = MpcConfig {
        knot_s: 0.0105,
        ..MpcConfig::default()
    };
    assert!(matches!(
        MpcGovernor::new(&design, &x, odd),
        Err(MpcError::Config {
            field: "knot_s",
            ..
        })
    ));
}
