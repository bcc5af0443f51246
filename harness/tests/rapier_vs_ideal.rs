//! The rapier plant against the core's ideal RK4 plant: open-loop convergence order,
//! closed-loop agreement and safety, and the first contact time with the ERG off.
//!
//! Run with `cargo test -p uav-erg-harness --test rapier_vs_ideal -- --nocapture` to
//! see the measured figures.

use nalgebra::{Matrix3, Vector3};
use std::path::PathBuf;
use std::time::Instant;
use uav_erg::design::Design;
use uav_erg::model::{IdealPlant, Plant};
use uav_erg::params::Vehicle;
use uav_erg::scenario::{ReferenceSpec, Scenario, ShapeSpec, SphereSpec, WallSpec};
use uav_erg::sim::{self, Summary};
use uav_erg_harness::collision::ParryGeometry;
use uav_erg_harness::rapier_plant::{RapierPlant, DEFAULT_SUBSTEPS};

#[path = "common/open_loop.rs"]
mod open_loop;
use open_loop::{initial, order, run_open_loop, HOLD, HOLDS};

// ---------------------------------------------------------------- open loop

/// A vehicle with a full (non-diagonal) inertia tensor, so that rapier's principal
/// frame and gyroscopic terms are exercised.
fn vehicle() -> Vehicle {
    Vehicle {
        m: 2.0,
        j: Matrix3::new(
            0.0082, 0.0004, -0.0002, //
            0.0004, 0.0087, 0.0003, //
            -0.0002, 0.0003, 0.0164,
        ),
        g: 9.81,
    }
}

#[test]
fn open_loop_difference_shrinks_at_first_order() {
    let v = vehicle();
    let reference = run_open_loop(&mut IdealPlant::new(&v, initial(), 1e-5), &v);
    // RK4 at 1e-5 s is itself converged: the 2e-5 s run agrees to far below the errors measured.
    let check = run_open_loop(&mut IdealPlant::new(&v, initial(), 2e-5), &v);
    assert!((check.p - reference.p).norm() < 1e-10);

    let dts = [8e-3, 4e-3, 2e-3, 1e-3];
    let (mut ep, mut eq) = (Vec::new(), Vec::new());
    for &dt in &dts {
        let mut plant = RapierPlant::free(&v, initial(), dt, DEFAULT_SUBSTEPS).unwrap();
        let x = run_open_loop(&mut plant, &v);
        assert_eq!(plant.steps(), (HOLDS as f64 * HOLD / dt).round() as u64);
        ep.push((x.p - reference.p).norm());
        eq.push(x.q.angle_to(&reference.q));
        println!(
            "open loop, {DEFAULT_SUBSTEPS} substeps, dt = {:.0} ms: |dp| = {:.3e} m, attitude error = {:.3e} rad, |dv| = {:.3e} m/s",
            dt * 1e3,
            ep.last().unwrap(),
            eq.last().unwrap(),
            (x.v - reference.v).norm()
        );
    }
    let (op, oq) = (order(&dts, &ep), order(&dts, &eq));
    println!("observed order: position {op:.3}, attitude {oq:.3}");
    assert!(ep.windows(2).all(|w| w[1] < w[0]) && eq.windows(2).all(|w| w[1] < w[0]));
    assert!((0.7..=1.5).contains(&op), "position order {op}");
    assert!((0.7..=1.5).contains(&oq), "attitude order {oq}");
}

#[test]
fn substeps_reduce_the_open_loop_error() {
    // Sub-steps are what rapier calls solver iterations: each is a semi-implicit Euler
    // step of dt / substeps, so more of them must reduce the error at fixed dt.
    let v = vehicle();
    let reference = run_open_loop(&mut IdealPlant::new(&v, initial(), 1e-5), &v);
    let mut errors = Vec::new();
    for substeps in [1, 2, 4, 8] {
        let mut plant = RapierPlant::free(&v, initial(), 1e-3, substeps).unwrap();
        let x = run_open_loop(&mut plant, &v);
        let e = ((x.p - reference.p).norm(), x.q.angle_to(&reference.q));
        println!(
            "open loop, dt = 1 ms, {substeps} substeps: |dp| = {:.3e} m, attitude error = {:.3e} rad",
            e.0, e.1
        );
        errors.push(e);
    }
    assert!(errors
        .windows(2)
        .all(|w| w[1].0 < w[0].0 && w[1].1 < w[0].1));
}

// ---------------------------------------------------------------- closed loop

fn scenario_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
}

/// A goal behind the paper's wall x + y >= -60: the flight must stop at the wall.
fn goal_behind_wall() -> Scenario {
    let mut s = Scenario::paper();
    s.name = "goal_behind_wall (in code)".into();
    s.references = vec![ReferenceSpec {
        t: 0.0,
        r: [-45.0, -45.0, 0.0],
        phi_deg: -90.0,
    }];
    s
}

/// A cuboid frame among several walls and spheres, with switching references.
fn cuboid_walls_and_spheres() -> Scenario {
    let mut s = Scenario::paper();
    s.name = "cuboid_walls_and_spheres (in code)".into();
    s.duration_s = 40.0;
    s.vehicle.shape = ShapeSpec::Cuboid {
        half_extents: [0.3, 0.3, 0.08],
    };
    s.walls.push(WallSpec {
        c: [0.0, 0.0, -1.0],
        d: 15.0, // ground 15 m below the start (z down): z <= 15
    });
    s.walls.push(WallSpec {
        c: [-1.0, 0.0, 0.0],
        d: 20.0, // x <= 20
    });
    s.spheres = vec![
        SphereSpec {
            center: [4.0, 10.0, 0.0],
            r: 3.0,
        },
        SphereSpec {
            center: [-6.0, 26.0, -1.0],
            r: 4.0,
        },
    ];
    s.references = vec![
        ReferenceSpec {
            t: 0.0,
            r: [14.0, 20.0, 3.0],
            phi_deg: 90.0,
        },
        ReferenceSpec {
            t: 20.0,
            r: [-6.0, 34.0, -1.0], // behind the second sphere
            phi_deg: -45.0,
        },
    ];
    s
}

/// A flight on one plant: summary and the position at every sample.
struct Flown {
    summary: Summary,
    positions: Vec<Vector3<f64>>,
    wall_s: f64,
}

fn fly<P: Plant>(s: &Scenario, design: &Design, plant: &mut P, erg: bool, name: &str) -> Flown {
    let mut geometry = ParryGeometry::for_scenario(s);
    let mut positions = Vec::new();
    let start = Instant::now();
    let summary = sim::fly(s, design, plant, &mut geometry, erg, name, |x| {
        positions.push(x.x.p)
    })
    .expect("fly");
    Flown {
        summary,
        positions,
        wall_s: start.elapsed().as_secs_f64(),
    }
}

fn ideal_plant(s: &Scenario) -> IdealPlant {
    IdealPlant::new(&s.params().vehicle, s.initial_state(), s.sim.plant_step_s)
}

/// Fly `s` on both plants; returns (ideal, rapier, max position difference).
fn fly_both(s: &Scenario) -> (Flown, Flown, f64) {
    let design = Design::new(&s.params()).expect("design");
    let ideal = fly(s, &design, &mut ideal_plant(s), true, "ideal");
    let mut rp = RapierPlant::new(s).expect("rapier plant");
    let rapier = fly(s, &design, &mut rp, true, "rapier");
    assert_eq!(ideal.positions.len(), rapier.positions.len());
    let dmax = ideal
        .positions
        .iter()
        .zip(&rapier.positions)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    for f in [&ideal, &rapier] {
        let m = &f.summary;
        println!(
            "  {:<6} reached {} (t = {:?} s), min wall {:.3} m, min obstacle {:.3} m, max T {:.2} N, max |tau| {:.4} N m, max alpha {:.2} deg, violations {:?}, first contact {:?}, RTF {:.0}",
            m.plant,
            m.reached,
            m.time_to_goal_s,
            m.min_wall_distance_m,
            m.min_obstacle_distance_m,
            m.max_thrust_n,
            m.max_torque_nm,
            m.max_attitude_error_deg,
            m.violations,
            m.first_contact_s,
            m.duration_s / f.wall_s
        );
    }
    (ideal, rapier, dmax)
}

fn assert_safe(f: &Flown) {
    let v = &f.summary.violations;
    assert_eq!(
        (v.thrust, v.wall, v.obstacle, v.attitude),
        (0, 0, 0, 0),
        "{} on {}: violations {v:?}",
        f.summary.scenario,
        f.summary.plant
    );
    assert_eq!(f.summary.first_contact_s, None);
    assert!(f.summary.min_wall_distance_m > 0.0 && f.summary.min_obstacle_distance_m > 0.0);
}

#[test]
fn paper_flight_agrees_within_5_cm_and_is_safe() {
    let s = Scenario::from_file(&scenario_dir().join("paper.toml")).expect("paper.toml");
    println!("scenario {}:", s.name);
    let (ideal, rapier, dmax) = fly_both(&s);
    println!("  max position difference rapier - ideal: {:.3e} m", dmax);
    assert_safe(&ideal);
    assert_safe(&rapier);
    assert!(ideal.summary.reached && rapier.summary.reached);
    assert!(dmax < 0.05, "max position difference {dmax} m");
}

#[test]
fn other_scenarios_agree_and_are_safe() {
    for s in [goal_behind_wall(), cuboid_walls_and_spheres()] {
        println!("scenario {}:", s.name);
        let (ideal, rapier, dmax) = fly_both(&s);
        println!("  max position difference rapier - ideal: {:.3e} m", dmax);
        assert_safe(&ideal);
        assert_safe(&rapier);
        assert!(dmax < 0.05, "{}: max position difference {dmax} m", s.name);
    }
}

// ---------------------------------------------------------------- collision, ERG off

fn scenario_file(name: &str) -> Scenario {
    Scenario::from_file(&scenario_dir().join(name)).expect("scenario")
}

/// The collision check against the analytic contact time, on a flight with the ERG off
/// that enters the sphere: parry's first contact on the ideal plant equals the analytic
/// one (the distance of the ideal trajectory's ball to the sphere, interpolated), on the
/// rapier plant within one physics step of it, and rapier's sensor event comes at the
/// step after.
fn contact_time_matches_the_analytic_one(s: &Scenario, label: &str) {
    let s = s.clone();
    let design = Design::new(&s.params()).expect("design");
    let ideal = fly(&s, &design, &mut ideal_plant(&s), false, "ideal");
    let mut rp = RapierPlant::new(&s).expect("rapier plant");
    let rapier = fly(&s, &design, &mut rp, false, "rapier");

    // Analytic: the ball of radius r around the ideal trajectory's p against the
    // sphere |p - c| >= R, interpolated linearly between samples.
    let r = s.vehicle.shape.bounding_radius();
    let (_, spheres) = s.geometry();
    let dt = s.erg.erg_step;
    let dist = |p: &Vector3<f64>| spheres[0].distance(p) - r;
    let k = ideal
        .positions
        .iter()
        .position(|p| dist(p) <= 0.0)
        .expect("the ideal flight with the ERG off enters the sphere");
    assert!(k > 0);
    let (d0, d1) = (dist(&ideal.positions[k - 1]), dist(&ideal.positions[k]));
    let t_analytic = (k - 1) as f64 * dt + dt * d0 / (d0 - d1);

    let t_parry = rapier.summary.first_contact_s.expect("parry first contact");
    let t_event = rp.first_event_time().expect("rapier intersection event");
    let physics_dt = rp.dt();
    println!(
        "ERG off, {label}: analytic (ideal trajectory) {t_analytic:.6} s, parry on rapier {t_parry:.6} s (diff {:.2e} s), parry on ideal {:?}, rapier event {t_event:.6} s, {} events started, min obstacle distance {:.3} m",
        t_parry - t_analytic,
        ideal.summary.first_contact_s,
        rp.events_started(),
        rapier.summary.min_obstacle_distance_m
    );
    assert!(rapier.summary.violations.obstacle > 0 && ideal.summary.violations.obstacle > 0);
    assert!(rapier.summary.min_obstacle_distance_m < -1.0);
    // The contact times.
    assert!(
        (t_parry - t_analytic).abs() <= physics_dt,
        "parry {t_parry} vs analytic {t_analytic}"
    );
    let t_ideal = ideal
        .summary
        .first_contact_s
        .expect("parry on the ideal plant");
    assert!(
        (t_ideal - t_analytic).abs() < 1e-9,
        "parry on ideal {t_ideal}"
    );
    // Rapier's sensor event is reported at the first physics step whose start pose overlaps.
    assert!(
        t_event >= t_parry - 1e-9 && t_event <= t_parry + physics_dt + 1e-9,
        "event {t_event} vs parry {t_parry}"
    );
}

/// The goal inside the sphere with the ERG off: w = r drives the vehicle straight in.
#[test]
fn erg_off_flight_into_the_sphere_contact_time_matches_the_analytic_one() {
    contact_time_matches_the_analytic_one(&scenario_file("goal_in_sphere.toml"), "goal in sphere");
}

/// The paper's position manoeuvre with the yaw reference held at 0 and the ERG off: the
/// vehicle flies through the sphere (with the paper's phi = 180 deg it does not, below).
#[test]
fn erg_off_paper_flight_with_yaw_held_hits_the_sphere_at_the_analytic_time() {
    let mut s = Scenario::paper();
    s.references[0].phi_deg = 0.0;
    contact_time_matches_the_analytic_one(&s, "paper, yaw held");
}

/// Pinned behaviour: with the ERG off, the paper flight (r = (0, 80, 0) straight through
/// the sphere's centre, phi = 180 deg) breaks the thrust, torque and attitude limits; the
/// saturated attitude transient of the 180 deg yaw demand throws the vehicle about 10 m
/// sideways (x), so it passes BESIDE the sphere without touching it (measured miss
/// 1.6 m). The collision check is shown by the goal-in-sphere flight above.
#[test]
fn erg_off_paper_flight_breaks_the_limits_and_passes_beside_the_sphere() {
    let s = Scenario::paper();
    let design = Design::new(&s.params()).expect("design");
    let (_, spheres) = s.geometry();
    for (name, f) in [
        (
            "ideal",
            fly(&s, &design, &mut ideal_plant(&s), false, "ideal"),
        ),
        (
            "rapier",
            fly(
                &s,
                &design,
                &mut RapierPlant::new(&s).expect("rapier"),
                false,
                "rapier",
            ),
        ),
    ] {
        let v = &f.summary.violations;
        let xmax = f.positions.iter().map(|p| p.x.abs()).fold(0.0, f64::max);
        println!(
            "{name}: ERG off paper flight: min obstacle distance {:.3} m, max |x| {xmax:.2} m, violations {v:?}",
            f.summary.min_obstacle_distance_m
        );
        assert!(
            v.thrust > 0 && v.torque > 0 && v.attitude > 0,
            "{name}: {v:?}"
        );
        assert_eq!(f.summary.first_contact_s, None, "{name}");
        let d = f.summary.min_obstacle_distance_m;
        assert!((0.5..3.0).contains(&d), "{name}: min obstacle distance {d}");
        assert!(xmax > spheres[0].radius, "{name}: max |x| {xmax}");
    }
}
