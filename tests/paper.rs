//! Paper reproduction (section 6) on the ideal plant.

use uav_erg::design::Design;
use uav_erg::model::IdealPlant;
use uav_erg::scenario::Scenario;
use uav_erg::sim::{fly, BallGeometry, Summary};

fn paper_flight() -> Summary {
    let s = Scenario::paper();
    let d = Design::new(&s.params()).unwrap();
    let mut plant = IdealPlant::new(&d.params.vehicle, s.initial_state(), s.sim.plant_step_s);
    let mut geo = BallGeometry::for_scenario(&s);
    let mut min_speed_at_end = f64::INFINITY;
    let sum = fly(&s, &d, &mut plant, &mut geo, true, "ideal", |x| {
        if x.t > s.duration_s - 1.0 {
            min_speed_at_end = min_speed_at_end.min(x.x.v.norm());
        }
    })
    .unwrap();
    assert!(min_speed_at_end < 0.01);
    sum
}

#[test]
fn paper_flight_reaches_r_star_safely_within_60_s() {
    let s = paper_flight();
    eprintln!("{s:#?}");
    assert!(s.reached, "not reached: final {:?}", s.final_position);
    let t = s.time_to_goal_s.unwrap();
    assert!(t < 60.0, "time to goal {t}");
    assert_eq!(s.r_star, [0.0, 80.0, 0.0]);
    let v = s.violations;
    assert_eq!(
        (v.thrust, v.wall, v.obstacle, v.attitude),
        (0, 0, 0, 0),
        "{v:?}"
    );
    assert!(s.min_obstacle_distance_m > 0.0 && s.min_wall_distance_m > 0.0);
    assert!(s.first_contact_s.is_none());
}

#[test]
fn paper_flight_torque_stays_below_tau_max() {
    // SPEC "Open": restriction (37) with the level-set bound fails for the paper's gains;
    // with the true torque norm Gamma_tau is unbounded (no outward boundary point), and the
    // measured peak is ~0.03 N m, 15 % of tau_max = 0.2 N m. Pin it.
    let s = paper_flight();
    assert_eq!(s.violations.torque, 0);
    assert!(
        s.max_torque_nm < 0.2 * 0.25,
        "torque peak {} N m",
        s.max_torque_nm
    );
    assert!(s.max_thrust_n < 39.24 && s.max_attitude_error_deg < 35.0);
}

#[test]
fn paper_flight_is_deterministic() {
    let a = paper_flight();
    let b = paper_flight();
    assert_eq!(a, b);
}

#[test]
fn without_erg_the_paper_flight_saturates_and_passes_beside_the_sphere() {
    // w = r, theta = phi at once: the cascade asks for 176 N and a 180 deg attitude
    // change; with saturated actuators the attitude transient throws the vehicle ~10 m
    // sideways, and it passes beside the sphere (measured miss 1.6 m). The ERG prevents
    // exactly these violations.
    let s = Scenario::paper();
    let d = Design::new(&s.params()).unwrap();
    let mut plant = IdealPlant::new(&d.params.vehicle, s.initial_state(), s.sim.plant_step_s);
    let mut geo = BallGeometry::for_scenario(&s);
    let mut max_x = 0.0f64;
    let sum = fly(&s, &d, &mut plant, &mut geo, false, "ideal", |x| {
        max_x = max_x.max(x.x.p.x.abs())
    })
    .unwrap();
    assert!(
        sum.violations.thrust > 1000 && sum.violations.attitude > 100 && sum.violations.torque > 0,
        "{sum:#?}"
    );
    assert!(sum.max_thrust_n > 4.0 * 39.24);
    assert!(max_x > 8.0, "thrown sideways: max |x| = {max_x}");
    assert!(sum.first_contact_s.is_none() && sum.min_obstacle_distance_m > 0.5);
}

#[test]
fn without_erg_a_goal_inside_the_sphere_is_hit() {
    let mut s = Scenario::paper();
    s.references[0].r = [0.0, 20.0, 0.0];
    s.references[0].phi_deg = 0.0;
    let d = Design::new(&s.params()).unwrap();
    let mut plant = IdealPlant::new(&d.params.vehicle, s.initial_state(), s.sim.plant_step_s);
    let mut geo = BallGeometry::for_scenario(&s);
    let sum = fly(&s, &d, &mut plant, &mut geo, false, "ideal", |_| {}).unwrap();
    assert!(
        sum.violations.obstacle > 0 && sum.first_contact_s.is_some(),
        "{sum:#?}"
    );
    assert!(sum.min_obstacle_distance_m < -1.0);
    // with the ERG the same goal is approached safely
    let mut plant = IdealPlant::new(&d.params.vehicle, s.initial_state(), s.sim.plant_step_s);
    let mut geo = BallGeometry::for_scenario(&s);
    let safe = fly(&s, &d, &mut plant, &mut geo, true, "ideal", |_| {}).unwrap();
    assert_eq!(safe.violations.safety(), 0);
    assert!(safe.reached && safe.first_contact_s.is_none(), "{safe:#?}");
}
