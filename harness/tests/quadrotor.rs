//! The motor-level quadrotor plant (SPEC section 12) against the ideal model: convergence
//! as the physics step and the motor time constant shrink (orders measured), exact
//! wrench reproduction by the mixer and the rotor forces, exact hover trim, the mixer's
//! priorities when a rotor saturates, and bit-identical repeated flights.
//!
//! `cargo test --release -p uav-erg-harness --test quadrotor -- --nocapture` prints the
//! measured figures.

use nalgebra::{Vector3, Vector4};
use uav_erg::design::Design;
use uav_erg::model::{Command, IdealPlant, Plant, State, E3};
use uav_erg::params::Vehicle;
use uav_erg::rotors::{MixerPriority, RotorsSpec};
use uav_erg::scenario::Scenario;
use uav_erg::sim::{self, BallGeometry};
use uav_erg_harness::quad::aero::body_forces;
use uav_erg_harness::quad::mixer::Mixer;
use uav_erg_harness::quad::params::Rotors;
use uav_erg_harness::quad::QuadrotorPlant;
use uav_erg_harness::rapier_plant::{RapierPlant, DEFAULT_SUBSTEPS};

#[path = "common/open_loop.rs"]
mod open_loop;
use open_loop::{initial, order, run_open_loop};

fn paper_spec() -> RotorsSpec {
    Scenario::paper().rotors.expect("paper.toml has [rotors]")
}

/// The paper's rotors with ideal motors (tau_m) and no drag.
fn ideal_rotors(tau_m: f64) -> Rotors {
    let mut s = paper_spec();
    s.tau_m = tau_m;
    s.k_d = 0.0;
    s.c_d = [0.0; 3];
    Rotors::from_spec(&s).unwrap()
}

fn state_error(a: &State, b: &State) -> (f64, f64) {
    ((a.p - b.p).norm(), a.q.angle_to(&b.q))
}

#[test]
fn converges_to_the_ideal_model_as_the_physics_step_shrinks() {
    let v = Vehicle::paper();
    let reference = run_open_loop(&mut IdealPlant::new(&v, initial(), 1e-5), &v);
    let dts = [8e-3, 4e-3, 2e-3, 1e-3];
    let (mut ep, mut eq) = (Vec::new(), Vec::new());
    for &dt in &dts {
        let mut quad =
            QuadrotorPlant::free(&v, ideal_rotors(0.0), initial(), dt, DEFAULT_SUBSTEPS).unwrap();
        let x = run_open_loop(&mut quad, &v);
        assert_eq!(
            quad.stats().saturated_samples,
            0,
            "the schedule saturates nothing"
        );
        let (p, q) = state_error(&x, &reference);
        // the same body with the wrench applied at the centre of mass: forces at the hubs
        // change nothing but rounding
        let mut body = RapierPlant::free(&v, initial(), dt, DEFAULT_SUBSTEPS).unwrap();
        let xb = run_open_loop(&mut body, &v);
        let (pb, qb) = state_error(&x, &xb);
        println!(
            "tau_m = 0, no drag, dt = {:.0} ms: |dp| = {p:.3e} m, attitude {q:.3e} rad vs ideal RK4; vs the rapier plant |dp| = {pb:.1e} m, {qb:.1e} rad",
            dt * 1e3
        );
        assert!(
            pb < 1e-9 && qb < 1e-9,
            "rotor forces at the hubs = the body wrench"
        );
        ep.push(p);
        eq.push(q);
    }
    let (op, oq) = (order(&dts, &ep), order(&dts, &eq));
    println!("observed order in the physics step: position {op:.3}, attitude {oq:.3}");
    assert!(ep.windows(2).all(|w| w[1] < w[0]) && eq.windows(2).all(|w| w[1] < w[0]));
    assert!((0.7..=1.5).contains(&op), "position order {op}");
    assert!((0.7..=1.5).contains(&oq), "attitude order {oq}");
    assert!(ep[3] < 5e-3, "1 ms: within 5 mm of the ideal model");
}

#[test]
fn converges_to_the_ideal_model_as_the_motor_time_constant_shrinks() {
    // The lag's effect, at a physics step small enough that rapier's own error (about
    // 1e-5 m here) is far below it: first order in tau_m.
    let v = Vehicle::paper();
    let dt = 1e-4;
    let mut base = QuadrotorPlant::free(&v, ideal_rotors(0.0), initial(), dt, 4).unwrap();
    let reference = run_open_loop(&mut base, &v);
    let taus = [8e-3, 4e-3, 2e-3, 1e-3];
    let (mut ep, mut eq) = (Vec::new(), Vec::new());
    for &tau in &taus {
        let mut quad = QuadrotorPlant::free(&v, ideal_rotors(tau), initial(), dt, 4).unwrap();
        let x = run_open_loop(&mut quad, &v);
        let (p, q) = state_error(&x, &reference);
        println!(
            "dt = 0.1 ms, no drag, tau_m = {:.0} ms: |dp| = {p:.3e} m, attitude {q:.3e} rad vs tau_m = 0",
            tau * 1e3
        );
        ep.push(p);
        eq.push(q);
    }
    let (op, oq) = (order(&taus, &ep), order(&taus, &eq));
    println!("observed order in tau_m: position {op:.3}, attitude {oq:.3}");
    assert!(ep.windows(2).all(|w| w[1] < w[0]) && eq.windows(2).all(|w| w[1] < w[0]));
    assert!((0.8..=1.2).contains(&op), "position order {op}");
    assert!((0.8..=1.2).contains(&oq), "attitude order {oq}");
}

#[test]
fn rotor_forces_reproduce_the_commanded_wrench_exactly_when_unsaturated() {
    let rotors = Rotors::from_spec(&paper_spec()).unwrap();
    let mixer = Mixer::new(&rotors).unwrap();
    let v = Vehicle::paper();
    let mut rng = uav_erg::rng::SplitMix64::new(7);
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for _ in 0..20_000 {
        let t = v.m * v.g * (0.3 + 1.4 * rng.uniform());
        let tau = 0.2
            * Vector3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            );
        let a = mixer.allocate(t, &tau);
        if a.saturated {
            continue;
        }
        n += 1;
        // the rotor forces and torques the plant applies, from w^2 = f / k_f
        let w_sq = a.f.map(|f| f / rotors.k_f);
        let w = w_sq.map(f64::sqrt);
        let zero = Vector3::zeros();
        let forces = body_forces(&rotors, &zero, &zero, &w, &w_sq, &[1.0; 4]);
        let (force, torque) = forces.wrench(&rotors);
        let e = (force + t * E3).norm() / t + (torque - tau).norm() / 0.2;
        let e_mix = (a.achieved - Vector4::new(t, tau.x, tau.y, tau.z)).norm() / t;
        worst = worst.max(e).max(e_mix);
        assert_eq!(a.f, a.f_demanded, "unsaturated: the plain inverse");
    }
    println!("{n} unsaturated demands: largest relative wrench error {worst:.2e}");
    assert!(n > 15_000);
    assert!(worst < 1e-14, "exact to rounding: {worst:e}");
}

#[test]
fn hover_trim_is_exact() {
    let v = Vehicle::paper();
    let rotors = Rotors::from_spec(&paper_spec()).unwrap(); // with motor lag and drag
    let x0 = State::at_rest(Vector3::new(1.0, 2.0, -3.0), 0.7);
    let mut quad = QuadrotorPlant::free(&v, rotors.clone(), x0, 1e-3, DEFAULT_SUBSTEPS).unwrap();
    let w_h = rotors.hover_speed(v.m, v.g).unwrap();
    assert_eq!(quad.rotor_speeds(), [w_h; 4], "starts trimmed");
    let hover = Command {
        thrust: v.m * v.g,
        torque: Vector3::zeros(),
    };
    for _ in 0..5000 {
        quad.advance(&hover, 1e-3);
    }
    let x = quad.state();
    let f = quad.last_forces().unwrap();
    let (force, torque) = f.wrench(&rotors);
    println!(
        "hover 5 s: drift {:.2e} m, |v| {:.2e}, |omega| {:.2e}, rotor speeds {:?} (w_h = {w_h}), net force {:?}, torque {:?}",
        (x.p - x0.p).norm(),
        x.v.norm(),
        x.omega.norm(),
        quad.rotor_speeds(),
        force + v.m * v.g * E3,
        torque
    );
    // the trim itself is exact (identical rotor shares, zero body torque); what is left
    // is rapier's rounding of the hub points (com + q r_i) - com in add_force_at_point
    assert_eq!(torque, Vector3::zeros(), "hover torque exactly zero");
    assert!((x.p - x0.p).norm() < 1e-9 && x.v.norm() < 1e-9);
    assert!(x.omega.norm() < 1e-10 && x.q.angle_to(&x0.q) < 1e-10);
    assert!((force.z + v.m * v.g).abs() < 1e-13 * v.m * v.g);
    assert_eq!(
        quad.rotor_speeds(),
        [w_h; 4],
        "rotors stay at the trim, bit for bit"
    );
}

#[test]
fn saturated_demands_keep_thrust_and_roll_pitch_before_yaw() {
    let rotors = Rotors::from_spec(&paper_spec()).unwrap();
    let mixer = Mixer::new(&rotors).unwrap();
    let t_max = 4.0 * rotors.f_max();
    // near full thrust: roll/pitch kept exactly, thrust reduced to make room, yaw given up first
    let tau = Vector3::new(0.15, -0.1, 0.2);
    let a = mixer.allocate(0.98 * t_max, &tau);
    assert!(a.saturated);
    println!(
        "demand T = {:.3}, tau = {tau:?} -> achieved {:?}",
        0.98 * t_max,
        a.achieved
    );
    assert!((a.achieved[1] - tau.x).abs() < 1e-12 && (a.achieved[2] - tau.y).abs() < 1e-12);
    assert!(a.achieved[0] < 0.98 * t_max);
    assert!(a.achieved[3].abs() < tau.z, "yaw reduced");
    for f in a.f {
        assert!((rotors.f_min()..=rotors.f_max()).contains(&f));
    }
    // a yaw demand beyond the rotors at hover: thrust and roll/pitch kept, yaw reduced
    let (m, g) = (2.0, 9.81);
    let tau = Vector3::new(0.05, 0.05, 2.0);
    let a = mixer.allocate(m * g, &tau);
    assert!(a.saturated);
    assert!(
        (a.achieved[0] - m * g).abs() < 1e-12,
        "thrust kept: {:?}",
        a.achieved
    );
    assert!((a.achieved[1] - tau.x).abs() < 1e-12 && (a.achieved[2] - tau.y).abs() < 1e-12);
    assert!(a.achieved[3] > 0.0 && a.achieved[3] < tau.z);
    // plain clipping loses roll at full thrust: the priority is what keeps it
    let mut spec = paper_spec();
    spec.priority = MixerPriority::Clip;
    let clip = Mixer::new(&Rotors::from_spec(&spec).unwrap()).unwrap();
    let c = clip.allocate(0.98 * t_max, &Vector3::new(0.15, -0.1, 0.2));
    assert!(
        (c.achieved[1] - 0.15).abs() > 1e-3,
        "clipping distorts roll: {:?}",
        c.achieved
    );
}

fn flight_text(s: &Scenario) -> Vec<String> {
    let design = Design::new(&s.params()).unwrap();
    let mut quad = QuadrotorPlant::new(s).unwrap();
    let mut geo = BallGeometry::for_scenario(s);
    let mut out = Vec::new();
    let sum = sim::fly(s, &design, &mut quad, &mut geo, true, "quadrotor", |x| {
        out.push(format!("{x:?}"))
    })
    .unwrap();
    out.push(format!(
        "{sum:?} {:?} {:?}",
        quad.stats(),
        quad.rotor_speeds()
    ));
    out
}

#[test]
fn a_flight_is_bit_identical_when_repeated() {
    let mut s = Scenario::paper();
    s.duration_s = 8.0;
    let (a, b) = (flight_text(&s), flight_text(&s));
    assert_eq!(a.len(), b.len());
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(x, y, "sample {k} differs");
    }
}

#[test]
fn the_plants_chapter_prints_the_codes_rotor_table() {
    // the rotor table moved with "Quadrotor plant (motor level)" from the README to docs/
    let chapter =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/plants.md")).unwrap();
    let table = uav_erg_harness::quad::params::table_markdown(paper_spec().arm_m);
    println!("{table}");
    assert!(
        chapter.contains(&table),
        "docs/plants.md's rotor table differs from the code's:\n{table}"
    );
}

/// The core's rotor model (`uav_erg::rotors::body::RotorBody`, which the certificate of a
/// design with rotors flies) is this plant without rapier: the same allocation, motors
/// and aerodynamics (the paper's rotors: 1 ms lag, rotor and frame drag), the rigid body
/// by RK4 instead of rapier's integrator. Flown open loop on the same schedule, the
/// harness plant converges to the core model (a fine RK4 reference) at first order in its
/// physics step, within 5 mm at 1 ms: the certificate flies the plant the harness flies.
#[test]
fn the_cores_rotor_model_is_the_quadrotor_plant_without_rapier() {
    use uav_erg::rotors::body::RotorBody;
    let v = Vehicle::paper();
    let spec = paper_spec();
    let x0 = initial();
    let trim = open_loop::schedule(&v, 0.0);
    let fine = {
        let mut b = RotorBody::new(&v, &spec, x0, 1e-5).unwrap();
        b.trim(&trim);
        run_open_loop(&mut b, &v)
    };
    let dts = [8e-3, 4e-3, 2e-3, 1e-3];
    let mut ep = Vec::new();
    for &dt in &dts {
        let mut quad = QuadrotorPlant::free(
            &v,
            Rotors::from_spec(&spec).unwrap(),
            x0,
            dt,
            DEFAULT_SUBSTEPS,
        )
        .unwrap();
        // the same start: the rotors at the first command's steady state
        let a = Mixer::new(quad.rotors())
            .unwrap()
            .allocate(trim.thrust, &trim.torque);
        quad.set_rotor_speeds(a.f.map(|f| quad.rotors().speed_of(f)));
        let x = run_open_loop(&mut quad, &v);
        let (p, q) = state_error(&x, &fine);
        println!(
            "paper rotors, dt = {:.0} ms: harness plant vs the core's rotor model |dp| = {p:.3e} m, attitude {q:.3e} rad",
            dt * 1e3
        );
        ep.push(p);
    }
    let op = order(&dts, &ep);
    println!("observed order in the physics step: position {op:.3}");
    assert!(ep.windows(2).all(|w| w[1] < w[0]), "{ep:?}");
    assert!((0.7..=1.5).contains(&op), "position order {op}");
    assert!(
        ep[3] < 5e-3,
        "1 ms: within 5 mm of the core's rotor model: {ep:?}"
    );
}
