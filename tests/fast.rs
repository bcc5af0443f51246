//! The verified jump (`erg.step_rule = "verified_jump"`, `src/erg/fast.rs`), tested by
//! the property its safety argument rests on, on the paper's vehicle with
//! `scenarios/paper_trajectory.toml`'s margins and the nominal model (the ideal plant,
//! RK4 at 1 ms, the cascade at 1 ms with zero-order hold):
//!
//! - every reference the governor applies is verified (every slack of its prediction
//!   from the state where it is first applied non-negative, recomputed here), and held
//!   until the next change;
//! - the true closed loop from that state with that reference held keeps every
//!   constraint (thrust, torque, attitude error, walls, spheres) well past the horizon:
//!   the claim "a verified reference is safe for all time" sampled on the (x, w) pairs
//!   the jump produces (its tightening is sampled on other pairs, see the module docs);
//! - the governed flights themselves keep every constraint.

use nalgebra::Vector3;
use uav_erg::control::cascade_yaw;
use uav_erg::design::Design;
use uav_erg::erg::trajectory::{margins, slacks};
use uav_erg::erg::{Governor, Reference};
use uav_erg::model::{yaw_quaternion, IdealPlant, Plant, State};
use uav_erg::params::{Params, Sphere, StepRule, Wall};
use uav_erg::rng::SplitMix64;
use uav_erg::scenario::Scenario;
use uav_erg::sim::saturate;

mod common;
use common::{broken, held_loop_violation, DT};

/// `scenarios/paper_trajectory.toml`'s parameters with the verified jump.
fn fast_params() -> Params {
    let mut p = Scenario::paper_trajectory().params();
    p.erg.step_rule = StepRule::VerifiedJump;
    p
}

#[derive(Debug, Default)]
struct Tally {
    flights: usize,
    jumps: usize,
    held_checked: usize,
    unverified_applied: Vec<String>,
    held_violations: Vec<String>,
    flight_violations: Vec<String>,
    reached_near: usize,
}

/// One governed flight of `seconds` from x0 towards r; every `check_every`-th jump's
/// held loop is flown for `held_s`.
fn fly(d: &Design, x0: State, r: &Reference, seconds: f64, check_every: usize, t: &mut Tally) {
    let p = &d.params;
    let mut gov = Governor::new(d, &x0, None).expect("the start is verified");
    let mut plant = IdealPlant::new(&p.vehicle, x0, DT);
    let held_s = p.erg.horizon_s + 6.0;
    t.flights += 1;
    let mut prev = (gov.w, gov.theta);
    for k in 0..(seconds / DT).round() as usize {
        let x = plant.state();
        let out = gov.step(d, &x, r);
        let now = (out.w, out.theta);
        if now != prev {
            t.jumps += 1;
            let q = yaw_quaternion(now.1);
            let c0 = cascade_yaw(&p.vehicle, &p.gains, &x, &now.0, &q);
            if !margins(d, &slacks(d, &x, &now.0, &q, &c0)).1 && t.unverified_applied.len() < 5 {
                t.unverified_applied.push(format!(
                    "t = {:.3}: {now:?} applied unverified",
                    k as f64 * DT
                ));
            }
            if t.jumps % check_every == 0 {
                t.held_checked += 1;
                if let Some(at) = held_loop_violation(d, &x, &now.0, &q, held_s) {
                    if t.held_violations.len() < 5 {
                        t.held_violations.push(format!(
                            "x = {x:?}, held {now:?}: a constraint breaks after {at:.3} s"
                        ));
                    }
                }
            }
        }
        prev = now;
        if broken(d, &x, &out.w, &yaw_quaternion(out.theta)) && t.flight_violations.len() < 5 {
            t.flight_violations
                .push(format!("t = {:.3}: x = {x:?}", k as f64 * DT));
        }
        plant.advance(
            &saturate(out.thrust, out.torque, p.limits.t_max, p.limits.tau_max),
            DT,
        );
    }
    if (plant.state().p - gov.w).norm() < 0.5 {
        t.reached_near += 1;
    }
}

/// The random geometry of the sampled tests: a wall 4-20 m away (admissible where
/// n . p + d >= 0: the start, the origin, at distance d), a sphere of radius 1-6 m 3-25 m
/// away.
fn random_geometry(rng: &mut SplitMix64, p: &mut Params) {
    let n = Vector3::from(rng.unit3());
    let n = Vector3::new(n.x, n.y, 0.3 * n.z).normalize();
    p.walls = vec![Wall {
        c: n,
        d: rng.range(4.0, 20.0),
    }];
    let dir = Vector3::from(rng.unit3());
    let radius = rng.range(1.0, 6.0);
    p.spheres = vec![Sphere {
        center: dir * (radius + rng.range(3.0, 25.0)),
        radius,
    }];
}

fn assert_clean(t: &Tally) {
    assert!(t.unverified_applied.is_empty(), "{t:#?}");
    assert!(t.held_violations.is_empty(), "{t:#?}");
    assert!(t.flight_violations.is_empty(), "{t:#?}");
}

/// The paper's geometry (a wall and a sphere across the straight path): the flight to
/// r = (0, 80, 0) with the yaw turned by pi, every jump's held loop flown.
#[test]
fn the_paper_flight_applies_only_verified_jumps_whose_held_loops_keep_every_constraint() {
    let d = Design::new(&fast_params()).unwrap();
    let mut t = Tally::default();
    let r = Reference::new([0.0, 80.0, 0.0], core::f64::consts::PI);
    fly(
        &d,
        State::at_rest(Vector3::zeros(), 0.0),
        &r,
        14.0,
        3,
        &mut t,
    );
    assert_clean(&t);
    assert!(t.jumps > 100 && t.held_checked > 30, "{t:#?}");
    assert_eq!(t.reached_near, 1, "{t:#?}");
}

/// Sampled: 200 random geometries (a wall 4-20 m away, a sphere of radius 1-6 m
/// 3-25 m away), starts at rest and goals (some behind the wall or inside the sphere),
/// flights of 6 s; every 25th jump's held loop flown for horizon + 6 s. Zero
/// unverified jumps, zero violations of either kind.
#[test]
fn two_hundred_random_cases_apply_only_verified_jumps_with_safe_held_loops() {
    let mut rng = SplitMix64::new(21);
    let mut t = Tally::default();
    let mut refused = 0;
    while t.flights < 200 {
        let mut p = fast_params();
        random_geometry(&mut rng, &mut p);
        let Ok(d) = Design::new(&p) else {
            refused += 1;
            assert!(refused < 2000, "the draws are mostly refused");
            continue;
        };
        let goal = Vector3::from(rng.unit3()) * rng.range(5.0, 40.0);
        let r = Reference::new(goal.into(), rng.range(-3.0, 3.0));
        let x0 = State::at_rest(Vector3::zeros(), rng.range(-3.0, 3.0));
        if Governor::new(&d, &x0, None).is_err() {
            refused += 1;
            continue;
        }
        fly(&d, x0, &r, 6.0, 25, &mut t);
    }
    assert_clean(&t);
    assert!(t.jumps > 20_000 && t.held_checked > 800, "{t:#?}");
}

/// On the vehicle (issue 32): the core's rotor model (`uav_erg::rotors::body`, the plant
/// the harness's quadrotor is; drag, 1 ms motors, allocation and saturation) flown
/// with a design that does NOT declare the rotors (its predictions know no drag: model
/// error). At every jump sample the governor must apply a reference verified from the
/// measured state, unless none of the held one, the retreats and the new candidates is
/// (then it holds). The old governor held a failed jump's reference unchecked.
#[test]
fn under_model_error_every_jump_sample_applies_a_reference_verified_from_the_measured_state() {
    use uav_erg::erg::fast::{placed, verify, JUMP_EVERY};
    use uav_erg::rotors::body::RotorBody;
    let mut p = fast_params();
    // a sphere grazing the straight path to the goal: drag bends the path towards it
    p.spheres[0].center = Vector3::new(9.0, 40.0, 0.0);
    let d = Design::new(&p).unwrap(); // no rotors declared: the model error
                                      // three times the paper's rotor and frame drag
    let mut spec = Scenario::paper().rotors.unwrap();
    spec.k_d *= 3.0;
    spec.c_d = spec.c_d.map(|c| 3.0 * c);
    let x0 = State::at_rest(Vector3::zeros(), 0.0);
    let mut body = RotorBody::new(&p.vehicle, &spec, x0, DT).unwrap();
    let mut gov = Governor::new(&d, &x0, None).unwrap();
    let r = Reference::new([0.0, 80.0, 0.0], core::f64::consts::PI);
    let (mut checked, mut held_failed, mut retreats, mut unverified) = (0, 0, 0, Vec::new());
    for k in 0..(20.0 / DT) as u32 {
        let x = body.state();
        let before = (gov.w, gov.theta);
        let out = gov.step(&d, &x, &r);
        if k % JUMP_EVERY == 0 {
            checked += 1;
            let held_ok = verify(&d, &x, &before.0, before.1).0;
            held_failed += usize::from(!held_ok);
            let applied_ok = verify(&d, &x, &out.w, out.theta).0;
            let brake = placed(&d, &x, &x.p);
            let mid = brake + 0.5 * (before.0 - brake);
            let retreat_ok = verify(&d, &x, &mid, before.1).0 || verify(&d, &x, &brake, before.1).0;
            retreats += usize::from(!held_ok && retreat_ok);
            if !applied_ok && (held_ok || retreat_ok) && unverified.len() < 5 {
                unverified.push(format!(
                    "t = {:.3}: {:?} applied unverified",
                    k as f64 * DT,
                    out.w
                ));
            }
        }
        if k == 0 {
            body.trim(&uav_erg::model::Command {
                thrust: out.thrust,
                torque: out.torque,
            });
        }
        body.advance(
            &uav_erg::model::Command {
                thrust: out.thrust,
                torque: out.torque,
            },
            DT,
        );
    }
    assert!(unverified.is_empty(), "{unverified:#?}");
    // the model error is real: held references fail their re-verification
    println!("model error: {held_failed} held references failed re-verification, {retreats} could retreat, of {checked} jump samples");
    assert!(
        held_failed > 0 && checked > 1900,
        "{held_failed} failed of {checked}"
    );
}

/// Sampled on the vehicle: 60 random geometries of the test above, flown on the rotor
/// model with the design that declares the rotors (`Params::rotors`: the certificate
/// measured on that model, predictions with its drag, T_max capped): zero violations.
#[test]
fn sixty_random_cases_on_the_rotor_model_with_a_design_that_declares_it_keep_every_constraint() {
    use uav_erg::rotors::body::RotorBody;
    let spec = Scenario::paper().rotors.unwrap();
    let mut rng = SplitMix64::new(32);
    let (mut flown, mut refused, mut violations) = (0, 0, Vec::new());
    while flown < 60 {
        let mut p = fast_params();
        p.rotors = Some(spec);
        random_geometry(&mut rng, &mut p);
        let Ok(d) = Design::new(&p) else {
            refused += 1;
            assert!(refused < 600, "the draws are mostly refused");
            continue;
        };
        let goal = Vector3::from(rng.unit3()) * rng.range(5.0, 40.0);
        let r = Reference::new(goal.into(), rng.range(-3.0, 3.0));
        let x0 = State::at_rest(Vector3::zeros(), rng.range(-3.0, 3.0));
        let Ok(mut gov) = Governor::new(&d, &x0, None) else {
            refused += 1;
            continue;
        };
        flown += 1;
        let mut body = RotorBody::new(&p.vehicle, &spec, x0, DT).unwrap();
        for k in 0..(8.0 / DT) as usize {
            let x = body.state();
            let out = gov.step(&d, &x, &r);
            if broken(&d, &x, &out.w, &yaw_quaternion(out.theta)) && violations.len() < 5 {
                violations.push(format!("case {flown}, t = {:.3}: x = {x:?}", k as f64 * DT));
            }
            let cmd = uav_erg::model::Command {
                thrust: out.thrust,
                torque: out.torque,
            };
            if k == 0 {
                body.trim(&cmd);
            }
            body.advance(&cmd, DT);
        }
    }
    assert!(violations.is_empty(), "{violations:#?}");
}
