//! The two pieces the trajectory margins' safety argument rests on (README "Trajectory
//! margins", issue 23), each tested by the property it provides, on the paper's vehicle
//! (`Params::paper()`, `erg.dsm = "trajectory"`) and the nominal model (the ideal
//! plant, RK4 at 1 ms, the cascade at 1 ms with zero-order hold):
//!
//! - the **terminal condition** (`trajectory::slacks`' `terminal`): a finite horizon
//!   only says "safe until T"; a state whose held reference keeps every constraint over
//!   the horizon but crosses one later must not be verified;
//! - the **verified-reference fallback** (`Governor::step` with the trajectory
//!   margins): a sample whose Euler-moved reference is unverified applies the last
//!   verified (w, theta) with zero margins, so a governed flight only ever flies
//!   verified references and keeps every constraint.
//!
//! Fast (a few seconds in release): the core's safety test target that
//! `scripts/mutants.sh` runs against every mutant (docs/mutants.md).

use nalgebra::{UnitQuaternion, Vector3};
use uav_erg::control::{cascade_yaw, thrust_vector, thrust_vectoring_yaw};
use uav_erg::design::Design;
use uav_erg::erg::trajectory::{margins, slacks, Slacks};
use uav_erg::erg::{Governor, Reference, StepOutput};
use uav_erg::model::{yaw_quaternion, IdealPlant, Plant, State};
use uav_erg::params::{Dsm, Params, Sphere, Wall};
use uav_erg::rng::SplitMix64;
use uav_erg::sim::saturate;

mod common;
use common::{held_loop_violation, DT};

// the offline design's equations, each by its property (issue 23)
#[path = "safety_logic/design_certificate.rs"]
mod design_certificate;
#[path = "safety_logic/design_certify.rs"]
mod design_certify;
#[path = "safety_logic/design_certify_flights.rs"]
mod design_certify_flights;
#[path = "safety_logic/design_lmi_robust_noise.rs"]
mod design_lmi_robust_noise;
#[path = "safety_logic/design_outer_inner.rs"]
mod design_outer_inner;

/// The paper's vehicle, gains and limits with the trajectory margins over `horizon_s`.
fn trajectory_params(horizon_s: f64) -> Params {
    let mut p = Params::paper();
    p.erg.dsm = Dsm::Trajectory;
    p.erg.horizon_s = horizon_s;
    p
}

/// Every slack but the terminal one non-negative: what the horizon alone sees.
fn horizon_clear(s: &Slacks) -> bool {
    s.thrust >= 0.0 && s.torque >= 0.0 && s.alpha >= 0.0 && s.wall.0 >= 0.0 && s.sphere.0 >= 0.0
}

/// x at p with velocity v, its attitude on the cascade's commanded one (q_C) for (w, q_theta).
fn moving_state(
    d: &Design,
    p: Vector3<f64>,
    v: Vector3<f64>,
    w: &Vector3<f64>,
    q_theta: &UnitQuaternion<f64>,
) -> State {
    let pr = &d.params;
    let mut x = State::at_rest(p, 0.0);
    x.v = v;
    x.q = thrust_vectoring_yaw(&thrust_vector(&pr.vehicle, &pr.gains, &x, w), q_theta).1;
    x
}

fn slacks_at(d: &Design, x: &State, w: &Vector3<f64>, q_theta: &UnitQuaternion<f64>) -> Slacks {
    let p = &d.params;
    let c0 = cascade_yaw(&p.vehicle, &p.gains, x, w, q_theta);
    slacks(d, x, w, q_theta, &c0)
}

/// Terminal condition, one constructed state. A 0.5 s horizon, the reference w held at
/// the vehicle's position 1.5 m from a wall, the vehicle moving towards the wall at
/// 4 m/s: the held loop keeps every constraint for the whole horizon (the prediction's
/// thrust, torque, attitude and wall slacks are all non-negative, and so is the true
/// loop over the horizon), then overshoots through the wall at ~0.7 s. Such a state must
/// not be verified, and the governor must not move w from it (zero margins) nor start
/// from it (eq. 56's counterpart names the terminal condition).
///
/// Catches break (a), the terminal condition switched off (the terminal slack replaced
/// by +infinity in `trajectory::slacks`): the state is then verified.
#[test]
fn a_state_safe_for_the_horizon_but_crossing_a_wall_later_is_not_verified() {
    let horizon = 0.5;
    let mut p = trajectory_params(horizon);
    p.spheres.clear();
    p.walls = vec![Wall {
        c: Vector3::new(0.0, -1.0, 0.0),
        d: 1.5, // y <= 1.5
    }];
    let d = Design::new(&p).unwrap();
    let w = Vector3::zeros();
    let q_theta = yaw_quaternion(0.0);
    let x = moving_state(&d, w, Vector3::new(0.0, 4.0, 0.0), &w, &q_theta);

    // the truth: safe over the horizon, a crossing after it
    let crossing = held_loop_violation(&d, &x, &w, &q_theta, 12.0)
        .expect("the held loop must cross the wall (the state is built to)");
    assert!(
        crossing > horizon,
        "the crossing at {crossing} s must come after the {horizon} s horizon"
    );
    // the horizon alone sees nothing wrong
    let s = slacks_at(&d, &x, &w, &q_theta);
    assert!(
        horizon_clear(&s),
        "every slack over the horizon is >= 0: {s:?}"
    );
    // the terminal condition is what rejects it
    assert!(
        s.terminal < 0.0,
        "the terminal slack must be negative for a state that crosses after the horizon: {s:?}"
    );
    let (m, verified) = margins(&d, &s);
    assert!(
        !verified,
        "a state whose held reference crosses the wall at {crossing} s (after the horizon) must not be verified: {s:?}"
    );
    assert_eq!((m.delta_w, m.delta_theta), (0.0, 0.0), "{m:?}");
    let gov = Governor::at(w, 0.0);
    let out = gov.output(&d, &x);
    assert_eq!((out.delta_w, out.delta_theta), (0.0, 0.0), "{out:?}");
    let err = gov
        .check_initial(&d, &x)
        .expect_err("a flight must not start from a state that is not verified");
    assert!(err.to_string().contains("terminal"), "{err}");
}

/// Terminal condition, sampled: with a 0.5 s horizon, every state (moving towards a wall
/// or a sphere, deterministic seed) whose prediction `trajectory::margins` verifies
/// keeps every constraint along the held loop for 12 s (4 times the 3 s the loop needs
/// to settle), and the sample is not vacuous: some states clear every slack over the
/// horizon and still cross later (those the terminal condition must reject), and many
/// states are verified.
///
/// Catches break (a) (the terminal slack +infinity): the states that cross after the
/// horizon are then verified.
#[test]
fn every_verified_state_keeps_every_constraint_after_a_short_horizon() {
    let horizon = 0.5;
    let base = Design::new(&trajectory_params(horizon)).unwrap();
    let mut rng = SplitMix64::new(23);
    let (mut verified, mut blind, mut unsafe_verified) = (0, 0, Vec::new());
    for i in 0..400 {
        let mut p = trajectory_params(horizon);
        let w = Vector3::new(rng.range(-10.0, 10.0), rng.range(-10.0, 10.0), 0.0);
        let dir = Vector3::from(rng.unit3());
        let gap = rng.range(0.5, 6.0);
        if i % 2 == 0 {
            // a wall `gap` ahead of w along dir
            p.walls = vec![Wall {
                c: -dir,
                d: gap + dir.dot(&w),
            }];
            p.spheres = vec![];
        } else {
            let radius = rng.range(0.5, 10.0);
            p.walls = vec![];
            p.spheres = vec![Sphere {
                center: w + dir * (radius + gap),
                radius,
            }];
        }
        let d = base.with_constraints(&p).unwrap();
        let q_theta = yaw_quaternion(rng.range(-3.0, 3.0));
        let x = moving_state(
            &d,
            w + Vector3::from(rng.unit3()) * rng.range(0.0, 0.5),
            dir * rng.range(0.0, 10.0) + Vector3::from(rng.unit3()) * rng.range(0.0, 1.0),
            &w,
            &q_theta,
        );
        let s = slacks_at(&d, &x, &w, &q_theta);
        let ok = margins(&d, &s).1;
        if !ok && !horizon_clear(&s) {
            continue; // rejected by the horizon itself: nothing to fly
        }
        let violation = held_loop_violation(&d, &x, &w, &q_theta, 12.0);
        if ok {
            verified += 1;
            if let Some(t) = violation {
                unsafe_verified.push((i, t, s));
            }
        } else if violation.is_some_and(|t| t > horizon) {
            blind += 1;
        }
    }
    println!(
        "0.5 s horizon: {verified} verified, {blind} clear over the horizon but crossing later"
    );
    assert!(
        unsafe_verified.is_empty(),
        "verified states that break a constraint later (sample, time [s], slacks): {unsafe_verified:?}"
    );
    assert!(verified >= 100, "too few verified states: {verified}");
    assert!(
        blind >= 5,
        "too few states that the horizon alone would pass: {blind}"
    );
}

/// The governor's record of one flight.
#[derive(Debug)]
struct Flight {
    /// Samples whose applied reference (before the step) was verified / unverified and
    /// not the last verified (the fallback) / unverified and the last verified (held).
    verified: usize,
    fallbacks: usize,
    held: usize,
    /// Samples that break a constraint (the controller's commands, the position), and
    /// the first 5 of them.
    violation_count: usize,
    violations: Vec<(f64, &'static str)>,
    /// Samples (the first 5) where the applied reference is not the one the fallback
    /// rule names.
    rule_breaks: Vec<String>,
    min_distance: f64,
    end: State,
}

/// A governed flight with the trajectory margins from rest at the origin towards r,
/// checking at every sample, independently of the governor's bookkeeping, that the
/// reference it applies is the one the fallback rule names: the reference it holds when
/// that is verified (the prediction from x recomputed here), else the last verified one
/// with zero margins.
fn governed(d: &Design, r: &Reference, seconds: f64) -> Flight {
    let p = &d.params;
    let x0 = State::at_rest(Vector3::zeros(), 0.0);
    let mut gov = Governor::new(d, &x0, None).unwrap();
    let mut plant = IdealPlant::new(&p.vehicle, x0, DT);
    let mut last = (gov.w, gov.theta);
    let mut f = Flight {
        verified: 0,
        fallbacks: 0,
        held: 0,
        violation_count: 0,
        violations: Vec::new(),
        rule_breaks: Vec::new(),
        min_distance: f64::INFINITY,
        end: x0,
    };
    for k in 0..(seconds / DT).round() as usize {
        let t = k as f64 * DT;
        let x = plant.state();
        let pre = (gov.w, gov.theta);
        let ok = margins(d, &slacks_at(d, &x, &pre.0, &yaw_quaternion(pre.1))).1;
        let out: StepOutput = gov.step(d, &x, r);
        // the fallback rule, recorded (the flight goes on: its constraints are checked too)
        let mut rule = |broken: bool, what: String| {
            if broken && f.rule_breaks.len() < 5 {
                f.rule_breaks.push(format!("t = {t:.3}: {what}"));
            }
        };
        if ok {
            f.verified += 1;
            rule(
                (out.w, out.theta) != pre,
                format!(
                    "the verified reference {pre:?} was not applied as it is: {:?}",
                    (out.w, out.theta)
                ),
            );
            last = pre;
        } else if pre != last {
            f.fallbacks += 1;
            rule(
                (out.w, out.theta) != last,
                format!(
                    "the Euler-moved reference {pre:?} is unverified, the last verified {last:?} must be applied, not {:?}",
                    (out.w, out.theta)
                ),
            );
            rule(
                (out.delta_w, out.delta_theta) != (0.0, 0.0),
                format!(
                    "the fallback sample must have zero margins: {} {}",
                    out.delta_w, out.delta_theta
                ),
            );
            rule(
                (gov.w, gov.theta) != last,
                format!(
                    "the governor must stay on the last verified reference: {:?}",
                    (gov.w, gov.theta)
                ),
            );
        } else {
            f.held += 1;
            rule(
                (out.w, out.theta) != pre || out.delta_w != 0.0,
                format!(
                    "an unverified reference with nothing verified to go back to is held: {out:?}"
                ),
            );
        }
        let dist = p
            .walls
            .iter()
            .map(|wl| wl.distance(&x.p))
            .chain(p.spheres.iter().map(|s| s.distance(&x.p)))
            .fold(f64::INFINITY, f64::min);
        f.min_distance = f.min_distance.min(dist);
        for (bad, what) in [
            (out.thrust > p.limits.t_max, "thrust"),
            (out.torque.norm() > p.limits.tau_max, "torque"),
            (out.alpha_err > p.limits.dalpha, "attitude"),
            (dist < 0.0, "wall or sphere"),
        ] {
            if bad {
                f.violation_count += 1;
                if f.violations.len() < 5 {
                    f.violations.push((t, what));
                }
            }
        }
        let cmd = saturate(out.thrust, out.torque, p.limits.t_max, p.limits.tau_max);
        plant.advance(&cmd, DT);
    }
    f.end = plant.state();
    f
}

/// paper_trajectory's kappas (README "Trajectory margins") times `scale`.
fn scaled_kappas(p: &mut Params, scale: f64) {
    let e = &mut p.erg;
    e.kappa_w = 30.0 * scale;
    e.kappa_theta = 2.0 * scale;
    e.kappa_tau = 100.0 * scale;
    e.kappa_t = 0.5 * scale;
    e.kappa_wall = 5.0 * scale;
    e.kappa_obs = 5.0 * scale;
    e.kappa_terminal = 10.0 * scale;
    e.zeta = 5.0;
    e.delta = 1.0;
}

/// Verified-reference fallback in a manoeuvre: the paper's flight (wall, sphere,
/// r = (0, 80, 0), phi = 3 rad) with paper_trajectory's kappas ten times larger, so
/// that some Euler steps of w move it past what its prediction verifies (here while
/// passing the sphere). At every such sample the last verified (w, theta) is applied
/// with zero margins; the flight keeps every constraint and still gets past the sphere.
///
/// Catches break (b), every reference treated as verified in `Governor`'s trajectory
/// path (`output_verified`): the unverified moved reference is then applied.
#[test]
fn an_unverified_euler_move_applies_the_last_verified_reference_and_keeps_every_constraint() {
    let mut p = trajectory_params(3.0);
    scaled_kappas(&mut p, 10.0);
    let d = Design::new(&p).unwrap();
    let f = governed(&d, &Reference::new([0.0, 80.0, 0.0], 3.0), 10.0);
    println!(
        "kappas x10: {} verified samples, {} fallbacks, {} held; min distance {:.3} m",
        f.verified, f.fallbacks, f.held, f.min_distance
    );
    assert!(
        f.violation_count == 0,
        "{} samples break a constraint, the first (t [s], which): {:?}",
        f.violation_count,
        f.violations
    );
    assert!(f.rule_breaks.is_empty(), "{:#?}", f.rule_breaks);
    assert!(f.fallbacks >= 10, "the flight must hit the fallback: {f:?}");
    assert!(f.end.p.y > 40.0, "past the sphere: {:?}", f.end.p);
}

/// Verified-reference fallback when every move overshoots: with kappas 100 times
/// paper_trajectory's, one Euler step from hover moves the reference so far that its
/// prediction breaks the torque limit; the fallback puts it back every time, and the
/// vehicle, which only ever flies verified references, keeps every constraint. Three
/// references: w and theta moving, w alone (phi = the start yaw), theta alone (r = the
/// start position): the fallback is taken whichever of the two moved.
///
/// Catches break (b): the moved reference is applied and the torque limit is broken.
#[test]
fn a_governor_whose_every_move_overshoots_only_flies_verified_references() {
    let mut p = trajectory_params(3.0);
    scaled_kappas(&mut p, 100.0);
    let d = Design::new(&p).unwrap();
    for (r, phi) in [
        ([0.0, 80.0, 0.0], 3.0),
        ([0.0, 80.0, 0.0], 0.0),
        ([0.0; 3], 3.0),
    ] {
        let f = governed(&d, &Reference::new(r, phi), 1.0);
        println!(
            "kappas x100, r {r:?}, phi {phi}: {} verified samples, {} fallbacks, {} held",
            f.verified, f.fallbacks, f.held
        );
        assert!(
            f.violation_count == 0,
            "r {r:?} phi {phi}: {} samples break a constraint, the first (t [s], which): {:?}",
            f.violation_count,
            f.violations
        );
        assert!(
            f.rule_breaks.is_empty(),
            "r {r:?} phi {phi}: {:#?}",
            f.rule_breaks
        );
        assert!(f.fallbacks >= 100, "r {r:?} phi {phi}: {f:?}");
    }
}

/// The yaw quaternion the governor uses follows theta also when theta is written
/// directly (the cache is keyed on theta's bits: README, `Governor`'s docs).
#[test]
fn writing_theta_directly_changes_the_yaw_the_governor_uses() {
    for dsm in [Dsm::Lyapunov, Dsm::Trajectory] {
        let mut p = Params::paper();
        p.erg.dsm = dsm;
        let d = Design::new(&p).unwrap();
        let x = State::at_rest(Vector3::zeros(), 0.0);
        let mut gov = Governor::at(Vector3::zeros(), 0.0);
        gov.theta = 1.0;
        let want = Governor::at(Vector3::zeros(), 1.0).output(&d, &x);
        assert_eq!(gov.output(&d, &x), want, "{dsm:?}");
        if dsm == Dsm::Lyapunov {
            // (the trajectory margins' step goes back to the verified theta = 0 instead)
            assert_eq!(gov.step(&d, &x, &Reference::new([0.0; 3], 1.0)), want);
        }
    }
}

// ---------------------------------------------------------------------------------------
// The rest of what the safety argument uses, each by the property the README and SPEC
// give it (written for the mutants scripts/mutants.sh found missed, docs/mutants.md).

mod margins_and_slacks {
    use super::*;
    use uav_erg::control::error_angle;
    use uav_erg::erg::trajectory::{predict, steps, terminal_fraction};
    use uav_erg::erg::{lyapunov, Active};

    /// Trajectory margins (README "Trajectory margins"): Delta_w is the smallest of
    /// kappa_w alpha, kappa_tau tau, kappa_T T, kappa_wall wall, kappa_obs obs,
    /// kappa_terminal terminal, clamped at zero, and names that constraint; Delta_theta =
    /// min(kappa_theta min(alpha, terminal), kappa_tau tau), clamped; verified exactly
    /// when every slack is >= 0. Each slack in turn is made the smallest scaled one.
    #[test]
    fn delta_w_is_the_smallest_scaled_slack_and_names_it() {
        let mut p = trajectory_params(3.0);
        // distinct kappas, none 1, so that each scaled slack is told from its slack
        p.erg.kappa_w = 3.0;
        p.erg.kappa_theta = 7.0;
        p.erg.kappa_tau = 11.0;
        p.erg.kappa_t = 0.25;
        p.erg.kappa_wall = 5.0;
        p.erg.kappa_obs = 0.5;
        p.erg.kappa_terminal = 13.0;
        let d = Design::new(&p).unwrap();
        let e = d.params.erg;
        let base = Slacks {
            thrust: 40.0,
            torque: 1.0,
            alpha: 2.0,
            wall: (7.0, 0),
            sphere: (9.0, 0),
            terminal: 0.9,
        };
        let scaled = |s: &Slacks| {
            [
                (e.kappa_w * s.alpha, Active::Attitude),
                (e.kappa_tau * s.torque, Active::Torque),
                (e.kappa_t * s.thrust, Active::Thrust),
                (e.kappa_terminal * s.terminal, Active::Terminal),
                (e.kappa_wall * s.wall.0, Active::Wall(s.wall.1)),
                (e.kappa_obs * s.sphere.0, Active::Sphere(s.sphere.1)),
            ]
        };
        for which in 0..6 {
            for sign in [1.0, -1.0] {
                let mut s = base;
                let v = 0.01 * sign; // the smallest scaled slack, positive or negative
                match which {
                    0 => s.alpha = v / e.kappa_w,
                    1 => s.torque = v / e.kappa_tau,
                    2 => s.thrust = v / e.kappa_t,
                    3 => s.terminal = v / e.kappa_terminal,
                    4 => s.wall = (v / e.kappa_wall, 0),
                    _ => s.sphere = (v / e.kappa_obs, 0),
                }
                let (m, verified) = margins(&d, &s);
                let (min, active) =
                    scaled(&s)
                        .into_iter()
                        .fold((f64::INFINITY, Active::Attitude), |a, b| {
                            if b.0 < a.0 {
                                b
                            } else {
                                a
                            }
                        });
                assert!((min - v).abs() < 1e-12, "{which}: {min} {v}");
                assert_eq!(m.active, active, "{which} {sign}: {s:?}");
                assert!(
                    (m.delta_w - min.max(0.0)).abs() < 1e-12,
                    "{which} {sign}: {m:?}"
                );
                let dt = (e.kappa_theta * s.alpha.min(s.terminal)).min(e.kappa_tau * s.torque);
                assert!(
                    (m.delta_theta - dt.max(0.0)).abs() < 1e-12,
                    "{which} {sign}: {m:?}"
                );
                assert_eq!(
                    verified,
                    sign > 0.0,
                    "{which}: verified iff every slack >= 0"
                );
            }
        }
    }

    /// A state moving fast towards a wall and a sphere (0.5 s horizon: the prediction
    /// never reaches the Lyapunov set, so it runs to its end).
    fn fast_state() -> (Design, State, Vector3<f64>, UnitQuaternion<f64>) {
        let mut p = trajectory_params(0.55);
        p.walls = vec![Wall {
            c: Vector3::new(0.0, -1.0, 0.0),
            d: 3.0,
        }];
        p.spheres = vec![Sphere {
            center: Vector3::new(-12.0, -10.0, 0.0),
            radius: 2.0,
        }];
        let d = Design::new(&p).unwrap();
        let w = Vector3::new(0.5, 0.0, 0.0);
        let q_theta = yaw_quaternion(0.3);
        let mut x = moving_state(
            &d,
            Vector3::zeros(),
            Vector3::new(-2.0, 5.0, 0.5),
            &w,
            &q_theta,
        );
        x.omega = Vector3::new(0.3, -0.2, 0.4);
        (d, x, w, q_theta)
    }

    /// Every slack is the prediction's worst grid value against its limit, tightened by
    /// the design's certificate (README: "each minus the prediction's error bound"),
    /// never loosened: T_max - max T, tau_max - max |tau|, Delta-alpha - max alpha~,
    /// the smallest wall and sphere distance (and which), each minus its tightening; the
    /// terminal slack is the best normalized Lyapunov margin over the checked grid points
    /// (every 10th and the last: "inside the invariant set at any checked point is
    /// enough") minus its tightening.
    #[test]
    fn every_slack_is_the_grids_worst_value_tightened_by_the_certificate() {
        let (d, x0, w, q_theta) = fast_state();
        // one state closing on the wall (its margin grows towards the end), one leaving
        // w (its margin shrinks)
        let mut away = State::at_rest(w, 0.0);
        away.v = Vector3::new(0.0, -2.0, 0.0);
        away.q = moving_state(&d, w, away.v, &w, &q_theta).q;
        for (x, leaving) in [(x0, false), (away, true)] {
            let p = &d.params;
            let tg = d.certificate.tightening;
            assert!(tg.thrust > 0.0 && tg.torque > 0.0 && tg.alpha > 0.0 && tg.position > 0.0);
            let c0 = cascade_yaw(&p.vehicle, &p.gains, &x, &w, &q_theta);
            let (mut t, mut tau, mut alpha) = (0.0f64, 0.0f64, 0.0f64);
            let (mut wall, mut sphere) = (f64::INFINITY, f64::INFINITY);
            let mut best_terminal = f64::NEG_INFINITY;
            let (n, mut checked, mut end) = (steps(&d), f64::NEG_INFINITY, f64::NAN);
            predict(&d, &x, &w, &q_theta, &c0, |k, xk, c| {
                t = t.max(c.thrust);
                tau = tau.max(c.torque.norm());
                alpha = alpha.max(error_angle(&c.q_err));
                wall = wall.min(p.walls[0].distance(&xk.p));
                sphere = sphere.min(p.spheres[0].distance(&xk.p));
                let (c, l) = lyapunov::evaluate(&d, xk, &w, &q_theta);
                let frac = terminal_fraction(&d, &w, &c, &l);
                best_terminal = best_terminal.max(frac);
                if k % 10 == 0 || k == n {
                    checked = checked.max(frac);
                }
                if k == n {
                    end = frac;
                }
                false
            });
            if leaving {
                // its best checked point is not its end (the end alone is not enough)
                assert!(checked > end + 0.01, "checked {checked}, end {end}");
            }
            assert!(
                best_terminal < 0.9,
                "the prediction must not stop early: {best_terminal}"
            );
            let s = slacks(&d, &x, &w, &q_theta, &c0);
            let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
            assert!(close(s.thrust, p.limits.t_max - t - tg.thrust), "{s:?}");
            // (the torque tightening is ~1e-13 N m: compared to rounding)
            let torque = p.limits.tau_max - tau - tg.torque;
            assert!((s.torque - torque).abs() < 1e-15, "{s:?}");
            assert!(close(s.alpha, p.limits.dalpha - alpha - tg.alpha), "{s:?}");
            assert!(
                close(s.wall.0, wall - tg.position) && s.wall.1 == 0,
                "{s:?}"
            );
            assert!(
                close(s.sphere.0, sphere - tg.position) && s.sphere.1 == 0,
                "{s:?}"
            );
            assert!(
                close(s.terminal, checked - tg.terminal),
                "{s:?} checked {checked}"
            );
            assert!(s.terminal <= best_terminal - tg.terminal + 1e-12, "{s:?}");
        }
    }

    /// With several walls and spheres, the wall and sphere slacks are the closest one's
    /// and name it.
    #[test]
    fn the_wall_and_sphere_slacks_name_the_closest_one() {
        let (d0, x, w, q_theta) = fast_state();
        let mut p = d0.params.clone();
        p.walls = vec![
            Wall {
                c: Vector3::new(0.0, 1.0, 0.0),
                d: 60.0,
            },
            Wall {
                c: Vector3::new(0.0, -1.0, 0.0),
                d: 3.0,
            },
            Wall {
                c: Vector3::new(0.0, 1.0, 0.0),
                d: 80.0,
            },
        ];
        p.spheres = vec![
            Sphere {
                center: Vector3::new(30.0, -25.0, 0.0),
                radius: 2.0,
            },
            Sphere {
                center: Vector3::new(-12.0, -10.0, 0.0),
                radius: 2.0,
            },
            Sphere {
                center: Vector3::new(0.0, -30.0, 15.0),
                radius: 1.0,
            },
        ];
        let d = Design::new(&p).unwrap();
        let s = slacks_at(&d, &x, &w, &q_theta);
        assert_eq!((s.wall.1, s.sphere.1), (1, 1), "{s:?}");
        let one = slacks_at(&d0, &x, &w, &q_theta);
        assert!((s.wall.0 - one.wall.0).abs() < 1e-9 && (s.sphere.0 - one.sphere.0).abs() < 1e-9);
        let (m, _) = margins(
            &d,
            &Slacks {
                wall: (-1e6, 1),
                ..s
            },
        );
        assert_eq!(m.active, Active::Wall(1));
        let (m, _) = margins(
            &d,
            &Slacks {
                sphere: (-1e6, 2),
                ..s
            },
        );
        assert_eq!(m.active, Active::Sphere(2));
    }

    /// The terminal condition is the predicted end state's: the terminal slack is at
    /// least the normalized Lyapunov margin at the horizon's end minus its tightening
    /// (README: "the predicted end state inside the Lyapunov set"), also when the
    /// horizon is not a whole number of early-stop checks.
    #[test]
    fn the_terminal_slack_covers_the_predicted_end_state() {
        let (d, x, w, q_theta) = fast_state();
        let n = steps(&d);
        assert!(
            n % 10 != 0,
            "{n}: the end is not one of the every-10th checks"
        );
        let p = &d.params;
        let c0 = cascade_yaw(&p.vehicle, &p.gains, &x, &w, &q_theta);
        let (k, x_end) = predict(&d, &x, &w, &q_theta, &c0, |_, _, _| false);
        assert_eq!(k, n);
        let (c, l) = lyapunov::evaluate(&d, &x_end, &w, &q_theta);
        let end = terminal_fraction(&d, &w, &c, &l);
        let s = slacks(&d, &x, &w, &q_theta, &c0);
        assert!(
            s.terminal >= end - d.certificate.tightening.terminal - 1e-12,
            "terminal slack {} below the end state's margin {end}",
            s.terminal
        );
    }
}

/// The navigation field and the governor's own state (eq. 29, 31, 50, 53-55 of SPEC
/// section 5): what moves w, so what the margins' Delta_w scales.
mod navigation {
    use super::*;
    use uav_erg::erg::{kernel_basis, rho_theta, rho_w};

    fn close(a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
        (a - b).norm() < 1e-12
    }

    /// Eq. 55's basis: Ker_1, Ker_2 orthonormal and orthogonal to n; Ker_1 horizontal
    /// unless n is vertical (then e1).
    #[test]
    fn kernel_basis_is_orthonormal_and_orthogonal_to_n() {
        let mut rng = SplitMix64::new(55);
        let mut ns: Vec<Vector3<f64>> = (0..200).map(|_| Vector3::from(rng.unit3())).collect();
        ns.extend([
            Vector3::z(),
            -Vector3::z(),
            Vector3::x(),
            Vector3::new(0.0, 0.6, 0.8),
        ]);
        for n in ns {
            let (k1, k2) = kernel_basis(&n);
            for (a, b, v) in [
                (k1, k1, 1.0),
                (k2, k2, 1.0),
                (k1, k2, 0.0),
                (k1, n, 0.0),
                (k2, n, 0.0),
            ] {
                assert!((a.dot(&b) - v).abs() < 1e-12, "n {n:?}: {k1:?} {k2:?}");
            }
            if n.z.abs() < 0.999 {
                assert!(k1.z.abs() < 1e-12, "Ker_1 horizontal: {k1:?}");
            }
        }
        assert_eq!(kernel_basis(&Vector3::z()).0, Vector3::x());
    }

    fn field_design(walls: Vec<Wall>, spheres: Vec<Sphere>, a: f64) -> Design {
        let mut p = Params::paper();
        p.walls = walls;
        p.spheres = spheres;
        p.erg.circulation_a = a;
        Design::new(&p).unwrap()
    }

    /// Eq. 31a: (r - w) / max(|r - w|, eta_w): unit towards r from afar, proportional
    /// within eta_w of it; zero at r.
    #[test]
    fn the_attraction_is_unit_far_from_r_and_proportional_near_it() {
        let d = field_design(vec![], vec![], 1.0);
        let eta = d.params.erg.eta_w;
        let w = Vector3::new(1.0, -2.0, 0.5);
        let dir = Vector3::new(2.0, 3.0, -6.0) / 7.0;
        for dist in [100.0, 3.0 * eta, eta, 0.5 * eta, 0.1 * eta] {
            let f = rho_w(&d, &w, &(w + dir * dist));
            assert!(close(&f, &(dir * dist.min(eta) / eta)), "{dist}: {f:?}");
        }
        assert_eq!(rho_w(&d, &w, &w), Vector3::zeros());
    }

    /// Eq. 50: a wall pushes w along its normal c with max((zeta - dist) / (zeta -
    /// delta), 0): nothing beyond zeta, 1 at delta, more closer in.
    #[test]
    fn the_wall_repulsion_grows_linearly_inside_zeta() {
        let c = Vector3::new(0.6, 0.0, 0.8);
        let d = field_design(vec![Wall { c, d: 10.0 }], vec![], 1.0);
        let (zeta, delta) = (d.params.erg.zeta, d.params.erg.delta);
        let wall = d.params.walls[0];
        for dist in [
            zeta + 2.0,
            zeta,
            0.5 * (zeta + delta),
            delta,
            0.5 * delta,
            0.0,
        ] {
            let w = Vector3::new(3.0, 1.0, 0.0);
            let w = w + c * (dist - wall.distance(&w)); // at `dist` from the design's wall
            let f = rho_w(&d, &w, &w);
            let s = ((zeta - dist) / (zeta - delta)).max(0.0);
            assert!(close(&f, &(c * s)), "{dist}: {f:?} expected {}", s);
        }
    }

    /// Eq. 53-55 with E6: a sphere pushes w radially away from its centre with the gain
    /// max((zeta - dist) / (zeta - delta), 0), plus a circulation of the same gain along
    /// a unit vector orthogonal to the radius, turned the way the attraction points
    /// (eq. 54's sign); the field is finite at the centre itself.
    #[test]
    fn the_sphere_repulsion_points_away_and_circulates_with_a_unit_tangent() {
        let center = Vector3::new(0.0, 20.0, 0.0);
        for a in [1.0, 0.6, 0.0] {
            let d = field_design(
                vec![],
                vec![Sphere {
                    center,
                    radius: 4.0,
                }],
                a,
            );
            let free = field_design(vec![], vec![], a);
            let (zeta, delta) = (d.params.erg.zeta, d.params.erg.delta);
            let s = d.params.spheres[0];
            let mut rng = SplitMix64::new(53);
            for _ in 0..50 {
                let n = Vector3::from(rng.unit3()); // centre -> w
                let dist = rng.range(0.0, zeta + 1.0);
                let w = center + n * (s.radius + dist);
                let r = w + Vector3::from(rng.unit3()) * rng.range(0.0, 30.0);
                let attraction = rho_w(&free, &w, &r);
                let f = rho_w(&d, &w, &r) - attraction;
                let gain = ((zeta - dist) / (zeta - delta)).max(0.0);
                // radial: away from the centre, the gain
                assert!(
                    (f.dot(&n) - gain).abs() < 1e-9,
                    "a {a}: {f:?} n {n:?} gain {gain}"
                );
                // tangential: orthogonal, of norm gain, with the attraction
                let t = f - n * f.dot(&n);
                assert!(
                    (t.norm() - gain).abs() < 1e-9,
                    "a {a}: |t| {} gain {gain}",
                    t.norm()
                );
                // eq. 55: along a Ker_1 + sqrt(1 - a^2) Ker_2 of the radius to the centre
                let (k1, k2) = kernel_basis(&-n);
                let perp = a * k1 + (1.0 - a * a).sqrt() * k2;
                assert!(
                    (t - perp * gain).norm().min((t + perp * gain).norm()) < 1e-9,
                    "a {a}: tangent {t:?}, eq. 55's {perp:?}"
                );
                assert!(
                    t.dot(&attraction) >= -1e-12,
                    "a {a}: circulation against the attraction"
                );
            }
            assert!(rho_w(&d, &center, &Vector3::zeros())
                .iter()
                .all(|v| v.is_finite()));
        }
    }

    /// Eq. 31b: (phi - theta) wrapped to (-pi, pi], over max(|.|, eta_theta): the short
    /// way round, unit from afar, proportional near phi.
    #[test]
    fn the_yaw_field_turns_the_short_way() {
        let d = field_design(vec![], vec![], 1.0);
        let eta = d.params.erg.eta_theta;
        let cases = [
            (0.0, 1.0, 1.0),
            (0.0, -1.0, -1.0),
            (0.0, 0.5 * eta, 0.5),
            (1.0, 1.0, 0.0),
            (3.0, -3.0, 1.0),  // -6 wrapped is +0.28: counter-clockwise
            (-3.0, 3.0, -1.0), // +6 wrapped is -0.28
        ];
        for (theta, phi, want) in cases {
            let got = rho_theta(&d, theta, phi);
            assert!((got - want).abs() < 1e-12, "theta {theta} phi {phi}: {got}");
        }
    }

    /// A governor saved mid-flight with `to_words` and restored with `from_words` (the
    /// FMU's serialized state) flies on bit for bit like the one never saved, with each
    /// kind of margins (the trajectory ones carry the last verified reference too).
    #[test]
    fn a_saved_and_restored_governor_flies_on_bit_for_bit() {
        for dsm in [Dsm::Lyapunov, Dsm::Trajectory] {
            let mut p = Params::paper();
            p.erg.dsm = dsm;
            let d = Design::new(&p).unwrap();
            let x0 = State::at_rest(Vector3::zeros(), 0.0);
            let r = Reference::new([30.0, 20.0, -3.0], 1.0);
            let mut gov = Governor::new(&d, &x0, None).unwrap();
            let mut plant = IdealPlant::new(&p.vehicle, x0, DT);
            let fly = |gov: &mut Governor, plant: &mut IdealPlant, n: usize| {
                (0..n)
                    .map(|_| {
                        let o = gov.step(&d, &plant.state(), &r);
                        plant.advance(
                            &saturate(o.thrust, o.torque, p.limits.t_max, p.limits.tau_max),
                            DT,
                        );
                        (o.w, o.theta, o.delta_w, o.thrust, o.torque)
                    })
                    .collect::<Vec<_>>()
            };
            fly(&mut gov, &mut plant, 700);
            let mut restored = Governor::from_words(&gov.to_words()).unwrap();
            let mut plant2 = plant.clone();
            let a = fly(&mut gov, &mut plant, 700);
            let b = fly(&mut restored, &mut plant2, 700);
            assert!(a[0].0 != Vector3::zeros(), "{dsm:?}: w has moved");
            assert_eq!(a, b, "{dsm:?}");
        }
    }

    /// Governors are equal exactly when their applied references (w, theta) are.
    #[test]
    fn governors_are_equal_when_their_references_are() {
        let w = Vector3::new(1.0, 2.0, 3.0);
        assert_eq!(Governor::at(w, 0.25), Governor::at(w, 0.25));
        assert_ne!(Governor::at(w, 0.25), Governor::at(w, 0.5));
        assert_ne!(Governor::at(w, 0.25), Governor::at(w + Vector3::x(), 0.25));
    }

    /// A non-finite guidance reference never moves w or theta (the field is not
    /// finite there); both kinds of margins.
    #[test]
    fn a_non_finite_reference_leaves_the_applied_reference_alone() {
        for dsm in [Dsm::Lyapunov, Dsm::Trajectory] {
            let mut p = Params::paper();
            p.erg.dsm = dsm;
            let d = Design::new(&p).unwrap();
            let x = State::at_rest(Vector3::zeros(), 0.0);
            let mut gov = Governor::new(&d, &x, None).unwrap();
            let out = gov.step(&d, &x, &Reference::new([f64::NAN, 1.0, 0.0], f64::NAN));
            assert!(
                out.delta_w > 0.0,
                "{dsm:?}: the margins are positive at rest"
            );
            assert_eq!((gov.w, gov.theta), (Vector3::zeros(), 0.0), "{dsm:?}");
        }
    }
}

/// The prediction itself (README "Trajectory margins", "Prediction") and the codes the
/// margins report.
mod prediction_step {
    use super::*;
    use nalgebra::{Matrix3, Quaternion};
    use uav_erg::erg::trajectory::{predict, PREDICTION_STEP_S};
    use uav_erg::erg::Active;

    /// One grid step of the prediction is the README's discretization: the outer loop
    /// e'' = -kp e - kd e' + d exactly over h with the attitude error's effect
    /// d = g e3 - T/m R(q) e3 + kp e + kd e' held (checked against a 2000-step RK4 of
    /// that linear ODE), the inner loop (J + h hd I) omega+ = J omega + h (-hp q~_I -
    /// omega x J omega) and q+ = q (x) (1, h omega+ / 2) normalized (solved here
    /// independently), from a state with large body rates (the gyroscopic term matters).
    #[test]
    fn one_grid_step_is_the_documented_discretization() {
        let d = Design::new(&trajectory_params(3.0)).unwrap();
        let p = &d.params;
        let (veh, g) = (&p.vehicle, &p.gains);
        let h = PREDICTION_STEP_S;
        let w = Vector3::new(1.0, -2.0, 0.5);
        let q_theta = yaw_quaternion(0.4);
        let mut x = State::at_rest(Vector3::new(0.0, 1.0, -1.0), 0.3);
        x.v = Vector3::new(2.0, -1.0, 0.5);
        x.q = UnitQuaternion::from_scaled_axis(Vector3::new(0.2, -0.1, 0.3)) * x.q;
        x.omega = Vector3::new(4.0, -1.0, 6.0);
        let c0 = cascade_yaw(&veh.clone(), g, &x, &w, &q_theta);
        let mut x1 = None;
        predict(&d, &x, &w, &q_theta, &c0, |k, xk, _| {
            if k == 1 {
                x1 = Some(*xk);
            }
            k == 1
        });
        let x1 = x1.unwrap();

        // outer loop: RK4 of e'' = -kp e - kd e' + d, d held
        let e3 = Vector3::z();
        let r3 = x.q.to_rotation_matrix() * e3;
        let dist = veh.g * e3 - (c0.thrust / veh.m) * r3 + g.kp * (x.p - w) + g.kd * x.v;
        let f = |e: &Vector3<f64>, v: &Vector3<f64>| (*v, -g.kp * e - g.kd * v + dist);
        let (mut e, mut v) = (x.p - w, x.v);
        let n = 2000;
        let dt = h / n as f64;
        for _ in 0..n {
            let (k1e, k1v) = f(&e, &v);
            let (k2e, k2v) = f(&(e + k1e * (dt / 2.0)), &(v + k1v * (dt / 2.0)));
            let (k3e, k3v) = f(&(e + k2e * (dt / 2.0)), &(v + k2v * (dt / 2.0)));
            let (k4e, k4v) = f(&(e + k3e * dt), &(v + k3v * dt));
            e += (k1e + 2.0 * k2e + 2.0 * k3e + k4e) * (dt / 6.0);
            v += (k1v + 2.0 * k2v + 2.0 * k3v + k4v) * (dt / 6.0);
        }
        assert!(
            (x1.p - (w + e)).norm() < 1e-10,
            "position {:?} vs {:?}",
            x1.p,
            w + e
        );
        assert!((x1.v - v).norm() < 1e-10, "velocity {:?} vs {v:?}", x1.v);

        // inner loop: the implicit damping step, solved by LU
        let j = veh.j;
        let lhs = j + Matrix3::identity() * (h * g.hd);
        let rhs = j * x.omega + h * (-g.hp * c0.q_err.imag() - x.omega.cross(&(j * x.omega)));
        let om = lhs.lu().solve(&rhs).unwrap();
        assert!(
            (x1.omega - om).norm() < 1e-12,
            "omega {:?} vs {om:?}",
            x1.omega
        );
        let q = UnitQuaternion::new_normalize(
            x.q.quaternion() * Quaternion::new(1.0, 0.5 * h * om.x, 0.5 * h * om.y, 0.5 * h * om.z),
        );
        assert!(x1.q.angle_to(&q) < 1e-12, "attitude {:?} vs {q:?}", x1.q);
    }

    /// The active-constraint codes (the FMU's `active_constraint`, README): 1 attitude,
    /// 2 torque, 3 thrust, 4 terminal condition, 11 + i wall i, 21 + j sphere j.
    #[test]
    fn the_active_codes_are_the_documented_ones() {
        let cases = [
            (Active::Attitude, 1),
            (Active::Torque, 2),
            (Active::Thrust, 3),
            (Active::Terminal, 4),
            (Active::Wall(0), 11),
            (Active::Wall(3), 14),
            (Active::Sphere(0), 21),
            (Active::Sphere(2), 23),
        ];
        for (a, code) in cases {
            assert_eq!(a.code(), code, "{a:?}");
        }
    }
}

/// The trajectory margins' start check and the terminal condition's edge cases.
mod start_and_boundary {
    use super::*;
    use uav_erg::erg::lyapunov;
    use uav_erg::erg::trajectory::terminal_fraction;

    /// A flight starts only from a verified state (eq. 56's counterpart): a start whose
    /// prediction breaks the thrust limit, the torque limit, a wall or a sphere within
    /// the horizon is refused, naming that constraint; a start at rest on w far from
    /// every constraint is accepted.
    #[test]
    fn a_start_whose_prediction_breaks_a_constraint_is_refused_naming_it() {
        let mut p = trajectory_params(0.5);
        p.walls = vec![Wall {
            c: Vector3::new(0.0, -1.0, 0.0),
            d: 0.5, // y <= 0.5
        }];
        p.spheres = vec![Sphere {
            center: Vector3::new(-20.0, -20.0, 0.0),
            radius: 3.0,
        }];
        let d = Design::new(&p).unwrap();
        let q0 = yaw_quaternion(0.0);
        let o = Vector3::zeros();
        let at = |w: Vector3<f64>, x: State| Governor::at(w, 0.0).check_initial(&d, &x);
        // accepted: at rest on w
        at(o, moving_state(&d, o, o, &o, &q0)).expect("at rest on w, far from everything");
        // thrust: w 30 m below (z down), the vehicle at rest
        let far = Vector3::new(0.0, 0.0, 30.0);
        let e = at(far, moving_state(&d, o, o, &far, &q0)).unwrap_err();
        assert!(e.to_string().contains("thrust"), "{e}");
        // torque: at rest on w, tilted 0.3 rad off the commanded attitude
        let mut x = moving_state(&d, o, o, &o, &q0);
        x.q = UnitQuaternion::from_scaled_axis(Vector3::new(0.3, 0.0, 0.0)) * x.q;
        let e = at(o, x).unwrap_err();
        assert!(e.to_string().contains("torque"), "{e}");
        // wall: moving towards it at 3 m/s from 0.5 m (crossing within the horizon)
        let e = at(o, moving_state(&d, o, Vector3::new(0.0, 3.0, 0.0), &o, &q0)).unwrap_err();
        assert!(e.to_string().contains("wall1"), "{e}");
        // sphere: 0.5 m from its surface, moving into it at 3 m/s
        let n = Vector3::new(1.0, 1.0, 0.0).normalize();
        let ws = Vector3::new(-20.0, -20.0, 0.0) + n * (d.params.spheres[0].radius + 0.5);
        let e = at(ws, moving_state(&d, ws, -n * 3.0, &ws, &q0)).unwrap_err();
        assert!(e.to_string().contains("sphere1"), "{e}");
        // attitude: at rest on w, tilted 0.8 rad (beyond Delta-alpha), on a design whose
        // tau_max = 100 N m leaves the torque row clear (the paper's 0.2 N m names the
        // torque first for any such tilt)
        let mut p = trajectory_params(0.5);
        p.limits.tau_max = 100.0;
        let d = Design::new(&p).unwrap();
        let mut x = moving_state(&d, o, o, &o, &q0);
        x.q = UnitQuaternion::from_scaled_axis(Vector3::new(0.8, 0.0, 0.0)) * x.q;
        assert!(0.8 > d.dalpha_enforced());
        let e = Governor::at(o, 0.0).check_initial(&d, &x).unwrap_err();
        assert!(e.to_string().contains("attitude"), "{e}");
    }

    /// E9: a reference on or beyond a wall or a sphere's surface leaves no Lyapunov set
    /// (its threshold is 0): any state other than at rest on w has a negative
    /// normalized margin, so it cannot satisfy the terminal condition.
    #[test]
    fn a_reference_on_a_constraint_leaves_no_terminal_set() {
        let mut p = trajectory_params(3.0);
        p.walls = vec![Wall {
            c: Vector3::new(0.0, -1.0, 0.0),
            d: 10.0,
        }];
        p.spheres = vec![Sphere {
            center: Vector3::new(-30.0, 0.0, 0.0),
            radius: 3.0,
        }];
        let d = Design::new(&p).unwrap();
        let q0 = yaw_quaternion(0.0);
        let wall_w = Vector3::new(0.0, d.params.walls[0].d, 0.0); // on the design's wall
        let sphere_w = d.params.spheres[0].center + Vector3::x() * d.params.spheres[0].radius;
        for (w, what) in [
            (wall_w, "wall"),
            (wall_w + Vector3::y(), "beyond the wall"),
            (sphere_w, "sphere"),
        ] {
            let x = moving_state(
                &d,
                w - Vector3::x() * 0.1,
                Vector3::new(0.0, 0.0, 0.1),
                &w,
                &q0,
            );
            let (c, l) = lyapunov::evaluate(&d, &x, &w, &q0);
            let f = terminal_fraction(&d, &w, &c, &l);
            assert!(f < -0.5, "{what}: normalized margin {f}");
        }
    }
}

/// Eq. 29's Euler step moves w towards r and theta towards phi (the short way), at the
/// rates h Delta_w |rho_w| and h Delta_theta |rho_theta|, for both kinds of margins.
#[test]
fn one_step_moves_w_towards_r_and_theta_towards_phi() {
    for dsm in [Dsm::Lyapunov, Dsm::Trajectory] {
        for phi in [0.5, -0.5] {
            let mut p = Params::paper();
            p.erg.dsm = dsm;
            let d = Design::new(&p).unwrap();
            let h = d.params.erg.erg_step;
            let x = State::at_rest(Vector3::zeros(), 0.0);
            let mut gov = Governor::new(&d, &x, None).unwrap();
            let r = Reference::new([3.0, 4.0, 0.0], phi);
            let out = gov.step(&d, &x, &r);
            assert!(
                out.delta_w > 0.0 && out.delta_theta > 0.0,
                "{dsm:?}: {out:?}"
            );
            let moved = gov.w - out.w;
            let rate = uav_erg::erg::rho_w(&d, &out.w, &r.r);
            assert!(
                (moved - h * out.delta_w * rate).norm() < 1e-15,
                "{dsm:?}: {moved:?}"
            );
            assert!(
                moved.dot(&(r.r - out.w)) > 0.0,
                "{dsm:?}: w moves towards r"
            );
            let turn = gov.theta - out.theta;
            let want = h * out.delta_theta * uav_erg::erg::rho_theta(&d, out.theta, phi);
            assert!(
                (turn - want).abs() < 1e-15,
                "{dsm:?} phi {phi}: {turn} {want}"
            );
            assert!(
                turn * phi > 0.0,
                "{dsm:?} phi {phi}: theta turns towards phi"
            );
        }
    }
}

/// The paper's Lyapunov margins (`src/erg/lyapunov.rs`, eq. 30-56) by their formulas:
/// Delta_w and Delta_theta recomputed from the design's thresholds and the sample's
/// Lyapunov values, the minimum named; and eq. 56's start check refusing exactly the
/// starts with a negative margin, naming the first.
mod lyapunov_margins {
    use super::*;
    use uav_erg::erg::{lyapunov, Active};
    use uav_erg::ParamError;

    /// A random state near w in the paper's arena (wall x + y = 60, sphere at (0, 23, 0)
    /// of radius 8; some w beyond them): position error and speed up to 8 m and 8 m/s,
    /// the attitude on the commanded q_C (`moving_state`) turned by up to 0.002 rad with
    /// body rates up to 0.005 rad/s in half of the samples, up to 0.5 rad and 1 rad/s in
    /// the others (the paper's hp = 22.5 makes every larger error a torque margin).
    fn sample(d: &Design, rng: &mut SplitMix64) -> (Vector3<f64>, f64, State) {
        let mut w = Vector3::new(
            rng.range(-12.0, 48.0),
            rng.range(-5.0, 62.0),
            rng.range(-4.0, 4.0),
        );
        if rng.uniform() < 0.3 {
            // onto the wall's plane, then up to 1 m behind it or 3 m in front
            let wl = &d.params.walls[0];
            w -= wl.c * (wl.distance(&w) - rng.range(-1.0, 3.0));
        }
        let theta = rng.range(-3.0, 3.0);
        let scale = rng.range(0.0, 1.0).powi(2) * if rng.uniform() < 0.2 { 5.0 } else { 1.0 };
        let e = Vector3::from(rng.unit3()) * 8.0 * scale * rng.uniform();
        let v = Vector3::from(rng.unit3()) * 8.0 * scale * rng.uniform();
        let mut x = moving_state(d, w + e, v, &w, &yaw_quaternion(theta));
        let (turn, rate) = if rng.uniform() < 0.5 {
            (0.002, 0.005)
        } else {
            (0.5, 1.0)
        };
        let axis = nalgebra::Unit::new_normalize(Vector3::from(rng.unit3()));
        x.q *= UnitQuaternion::from_axis_angle(&axis, turn * rng.uniform());
        x.omega = Vector3::from(rng.unit3()) * rate * rng.uniform();
        (w, theta, x)
    }

    /// (Delta_w, Delta_theta, the active margin) of eq. 30, 33, 34, 38, 45, 49, 52 (E4,
    /// E9), the ties resolved in the order attitude, torque, thrust, walls, spheres.
    fn expected(d: &Design, w: &Vector3<f64>, o: &StepOutput) -> (f64, f64, Active, bool) {
        let (p, e, l) = (&d.params, &d.params.erg, &o.lyapunov);
        let out = (d.gamma_dalpha - l.v_out).max(0.0);
        let inn = (d.dalpha_enforced() - l.phi_in).max(0.0);
        let a_w = e.kappa_w * out * (inn / e.dgamma_in).min(1.0);
        let a_theta = e.kappa_theta * inn * (out / e.dgamma_out).min(1.0);
        let tau = e.kappa_tau * (p.limits.tau_max - o.cascade.torque.norm()).max(0.0);
        let thrust = e.kappa_t * (d.gamma_t - l.v_t).max(0.0);
        let mut all = vec![
            (a_w, Active::Attitude),
            (tau, Active::Torque),
            (thrust, Active::Thrust),
        ];
        for (i, wl) in p.walls.iter().enumerate() {
            let g = wl.distance(w).max(0.0).powi(2) / d.cw_pinv_cw; // eq. 48
            all.push((e.kappa_wall * (g - l.v_w).max(0.0), Active::Wall(i)));
        }
        for (j, s) in p.spheres.iter().enumerate() {
            let g = s.distance(w).max(0.0).powi(2) / d.cw_pinv_cw; // eq. 51
            all.push((e.kappa_obs * (g - l.v_w).max(0.0), Active::Sphere(j)));
        }
        let mut best = all[0];
        for m in &all[1..] {
            if m.0 < best.0 {
                best = *m;
            }
        }
        (
            best.0,
            a_theta.min(tau),
            best.1,
            named_clearly(&all, best.0),
        )
    }

    /// Whether the smallest margin is named unambiguously: no other margin within 1e-9 of
    /// it, or the near ones exactly equal to it (an exact tie, e.g. two margins clamped to
    /// 0, which the documented order resolves).
    fn named_clearly(all: &[(f64, Active)], best: f64) -> bool {
        all.iter().all(|&(m, _)| m == best || !close(m, best))
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
    }

    /// Sample k's Delta_w and Delta_theta are the expected ones.
    fn assert_margins(k: usize, o: &StepOutput, dw: f64, dth: f64) {
        assert!(
            close(o.delta_w, dw),
            "sample {k}: Delta_w {} against {dw}",
            o.delta_w
        );
        assert!(
            close(o.delta_theta, dth),
            "sample {k}: Delta_theta {} against {dth}",
            o.delta_theta
        );
    }

    #[test]
    fn delta_w_and_delta_theta_are_the_papers_margins_and_name_the_smallest() {
        let d = Design::new(&Params::paper()).unwrap();
        let mut rng = SplitMix64::new(33);
        let (mut seen, mut ties) = (std::collections::BTreeSet::new(), 0);
        for k in 0..4000 {
            let (w, theta, x) = sample(&d, &mut rng);
            let o = Governor::at(w, theta).output(&d, &x);
            let (dw, dth, active, clear) = expected(&d, &w, &o);
            assert_margins(k, &o, dw, dth);
            if clear {
                assert_eq!(o.active, active, "sample {k}: {o:?}");
                ties += usize::from(dw == 0.0);
            }
            seen.insert(format!("{active:?}"));
        }
        // exact ties (margins clamped to 0 together) named in the documented order
        println!("exact ties: {ties}");
        assert!(ties > 100, "only {ties} exact ties");
        // every margin was the smallest somewhere, so each formula decided some samples
        for a in ["Attitude", "Torque", "Thrust", "Wall(0)", "Sphere(0)"] {
            assert!(seen.contains(a), "{a} never the smallest: {seen:?}");
        }
    }

    #[test]
    fn eq_56_refuses_exactly_the_starts_with_a_negative_margin_and_names_the_first() {
        let d = Design::new(&Params::paper()).unwrap();
        let mut rng = SplitMix64::new(34);
        let (mut refused, mut accepted) = (std::collections::BTreeMap::new(), 0);
        for k in 0..4000 {
            let (w, theta, x) = sample(&d, &mut rng);
            let o = Governor::at(w, theta).output(&d, &x);
            let (l, lim) = (&o.lyapunov, &d.params.limits);
            let mut raw = vec![
                ("Delta_alpha^w", d.gamma_dalpha - l.v_out),
                ("Delta_alpha^theta", d.dalpha_enforced() - l.phi_in),
                ("Delta_tau", lim.tau_max - o.cascade.torque.norm()),
                ("Delta_T", d.gamma_t - l.v_t),
            ];
            let signed = |dist: f64| dist.signum() * dist * dist / d.cw_pinv_cw - l.v_w;
            for wl in &d.params.walls {
                raw.push(("Delta_wall1", signed(wl.distance(&w))));
            }
            for s in &d.params.spheres {
                raw.push(("Delta_obs1", signed(s.distance(&w))));
            }
            let first = raw.iter().find(|(_, m)| *m < 0.0);
            match (Governor::new(&d, &x, Some((w, theta))), first) {
                (Ok(_), None) => accepted += 1,
                (Err(ParamError::InitialCondition { margin, value, .. }), Some((name, m))) => {
                    assert!(
                        margin.starts_with(name),
                        "sample {k}: {margin} where {name} was first"
                    );
                    assert!(close(value, *m), "sample {k}: {value} against {m}");
                    *refused.entry(*name).or_insert(0) += 1;
                }
                (r, f) => panic!("sample {k}: {r:?} where the first negative margin is {f:?}"),
            }
        }
        println!("accepted {accepted}, refused {refused:?}");
        assert!(accepted > 100, "accepted {accepted}");
        for name in [
            "Delta_alpha^w",
            "Delta_alpha^theta",
            "Delta_tau",
            "Delta_T",
            "Delta_wall1",
            "Delta_obs1",
        ] {
            assert!(
                refused.contains_key(name),
                "no start refused by {name}: {refused:?}"
            );
        }
    }

    /// Eq. 48 and 51 (E9): Gamma_W = max(c^T w + d, 0)^2 / (c_W^T P_W^-1 c_W) and
    /// Gamma_obs = max(|w - p0| - R, 0)^2 / (c_W^T P_W^-1 c_W), to the last bits (the
    /// LMI makes c_W^T P_W^-1 c_W = 1 - 1e-10 for the paper, so only a tight comparison
    /// tells dividing by it from multiplying), for the paper's design and the robust
    /// margin's (its own P_W).
    #[test]
    fn gamma_wall_and_gamma_obs_are_eq_48_and_51() {
        let mut robust = Params::paper();
        robust.erg.disturbance_accel_max = 1.0;
        let mut rng = SplitMix64::new(36);
        for p in [Params::paper(), robust] {
            let d = Design::new(&p).unwrap();
            assert!(d.cw_pinv_cw != 1.0, "{}", d.cw_pinv_cw);
            let (wl, s) = (&d.params.walls[0], &d.params.spheres[0]);
            for k in 0..500 {
                let w = Vector3::new(
                    rng.range(-20.0, 60.0),
                    rng.range(-20.0, 60.0),
                    rng.range(-5.0, 5.0),
                );
                let gw = wl.distance(&w).max(0.0).powi(2) / d.cw_pinv_cw;
                let gs = s.distance(&w).max(0.0).powi(2) / d.cw_pinv_cw;
                let (aw, as_) = (
                    lyapunov::gamma_wall(&d, wl, &w),
                    lyapunov::gamma_obs(&d, s, &w),
                );
                assert!(
                    (aw - gw).abs() <= 1e-14 * gw,
                    "sample {k}: Gamma_W {aw} against {gw}"
                );
                assert!(
                    (as_ - gs).abs() <= 1e-14 * gs,
                    "sample {k}: Gamma_obs {as_} against {gs}"
                );
            }
        }
    }

    /// Eq. 33-34 with E4 inside their boundary layers: Delta_alpha^w = kappa_w
    /// (Gamma_dalpha - V_Out) min(1, (Delta-alpha - phi_In) / dgamma_in) and
    /// Delta_alpha^theta = kappa_theta (Delta-alpha - phi_In) min(1, (Gamma_dalpha -
    /// V_Out) / dgamma_out). States are built with V_Out within 2 dgamma_out of
    /// Gamma_dalpha and phi_In within 2 dgamma_in of Delta-alpha (the position error
    /// scaled and the attitude turned by bisection), on the paper's design with
    /// tau_max = 100 N m, no walls or spheres and kappa_tau = kappa_T = 1e6, so that the
    /// attitude margins are the smallest (the paper's own tau_max makes the torque margin
    /// 0 long before phi_In nears Delta-alpha), and dgamma_out = 2.5. Half the samples
    /// lie inside each layer, where the factor is below 1.
    #[test]
    fn the_attitude_margins_shrink_inside_their_e4_boundary_layers() {
        let mut p = Params::paper();
        p.limits.tau_max = 100.0;
        p.walls.clear();
        p.spheres.clear();
        p.erg.kappa_tau = 1e6;
        p.erg.kappa_t = 1e6;
        p.erg.dgamma_out = 2.5; // not the paper's 1, where dividing and multiplying agree
        let d = Design::new(&p).unwrap();
        let (dgi, dgo) = (d.params.erg.dgamma_in, d.params.erg.dgamma_out);
        let mut rng = SplitMix64::new(37);
        let (mut layer_in, mut layer_out, mut flown) = (0, 0, 0);
        let bisect = |f: &dyn Fn(f64) -> f64, target: f64, hi: f64| {
            let (mut a, mut b) = (0.0, hi);
            for _ in 0..80 {
                let m = 0.5 * (a + b);
                if f(m) < target {
                    a = m;
                } else {
                    b = m;
                }
            }
            0.5 * (a + b)
        };
        for k in 0..1500 {
            let w = Vector3::new(
                rng.range(-10.0, 10.0),
                rng.range(-10.0, 10.0),
                rng.range(-3.0, 3.0),
            );
            let theta = rng.range(-3.0, 3.0);
            let q_theta = yaw_quaternion(theta);
            let de = Vector3::from(rng.unit3());
            let dv = Vector3::from(rng.unit3()) * rng.uniform();
            let axis = nalgebra::Unit::new_normalize(Vector3::from(rng.unit3()));
            let (uo, ui) = (rng.range(0.0, 2.0), rng.range(0.0, 2.0));
            let at = |s: f64, a: f64| {
                let mut x = moving_state(&d, w + de * s, dv * s, &w, &q_theta);
                x.q *= UnitQuaternion::from_axis_angle(&axis, a);
                Governor::at(w, theta).output(&d, &x)
            };
            // V_Out = Gamma_dalpha - uo dgamma_out (V_Out grows with the scale s)
            let s = bisect(
                &|s| at(s, 0.0).lyapunov.v_out,
                d.gamma_dalpha - uo * dgo,
                1e3,
            );
            // phi_In = Delta-alpha - ui dgamma_in (phi_In grows with the turn a)
            let target = d.dalpha_enforced() - ui * dgi;
            if at(s, 3.1).lyapunov.phi_in < target {
                continue;
            }
            let a = bisect(&|a| at(s, a).lyapunov.phi_in, target, 3.1);
            let o = at(s, a);
            let (dw, dth, active, _) = expected(&d, &w, &o);
            assert_margins(k, &o, dw, dth);
            let l = &o.lyapunov;
            let (out, inn) = (d.gamma_dalpha - l.v_out, d.dalpha_enforced() - l.phi_in);
            flown += 1;
            if active == Active::Attitude && out > 0.0 && inn > 0.0 && inn < 0.9 * dgi {
                layer_in += 1;
            }
            let tau_left = d.params.limits.tau_max - o.cascade.torque.norm();
            if tau_left > 0.0 && out > 0.0 && inn > 0.0 && out < 0.9 * dgo {
                layer_out += 1;
            }
        }
        println!("inside the layers: {layer_in} (dgamma_in), {layer_out} (dgamma_out) of {flown}");
        assert!(
            layer_in > 200 && layer_out > 200,
            "in the layers: {layer_in}, {layer_out} of {flown}"
        );
    }

    /// Eq. 56 asks every margin to be non-negative: a start at rest on its reference w
    /// with w exactly on a wall's plane, or exactly on a sphere's surface (Gamma - V_W =
    /// 0 - 0), is admissible, and the governor holds w there (Delta_w = 0).
    #[test]
    fn a_start_at_rest_on_a_wall_or_a_sphere_is_admissible_and_held() {
        let mut p = Params::paper();
        p.walls = vec![Wall {
            c: Vector3::new(-1.0, 0.0, 0.0),
            d: 20.0,
        }];
        p.spheres = vec![Sphere {
            center: Vector3::new(0.0, 23.0, 0.0),
            radius: 8.0,
        }];
        let d = Design::new(&p).unwrap();
        // on the constraints the ERG enforces: the design's walls and spheres, tightened
        // by its certificate (x = d on the wall -x + d >= 0, the sphere's near pole)
        let (wall, sphere) = (&d.params.walls[0], &d.params.spheres[0]);
        for (what, w) in [
            ("wall", Vector3::new(wall.d, 0.0, 0.0)),
            (
                "sphere",
                sphere.center - Vector3::new(0.0, sphere.radius, 0.0),
            ),
        ] {
            let dist = if what == "wall" {
                d.params.walls[0].distance(&w)
            } else {
                d.params.spheres[0].distance(&w)
            };
            assert_eq!(dist, 0.0, "{what}");
            let x = State::at_rest(w, 0.4);
            let mut g = Governor::new(&d, &x, Some((w, 0.4))).unwrap_or_else(|e| {
                panic!("a start on the {what} must be admissible (eq. 56 >= 0): {e}")
            });
            let o = g.step(
                &d,
                &x,
                &Reference {
                    r: Vector3::new(-30.0, -30.0, 0.0),
                    phi: 0.0,
                },
            );
            assert_eq!(o.delta_w, 0.0, "{what}: {o:?}");
        }
    }
}

/// The cascade of Problem 1 (`src/control.rs`) by its equations: the thrust vector
/// (eq. 10), thrust vectoring (App. A), the body-frame attitude error (eq. 12, E8), the
/// attitude PD (eq. 14), V_Out (eq. 11) and V_In (eq. 15) recomputed from their matrix
/// forms, and the acos every attitude-error angle goes through. Every margin and slack
/// above is computed from these: a wrong one shifts every constraint the ERG checks.
mod cascade_laws {
    use super::*;
    use nalgebra::{Matrix3, Matrix6, Quaternion, Vector6};
    use uav_erg::control::{
        acos, attitude_error, attitude_pd, cascade, cascade_yaw_ff, error_angle, error_angle_of,
        thrust_vectoring, v_in, v_out,
    };
    use uav_erg::model::{rotation, E3};
    use uav_erg::params::Gains;

    fn random_q(rng: &mut SplitMix64) -> UnitQuaternion<f64> {
        let axis = nalgebra::Unit::new_normalize(Vector3::from(rng.unit3()));
        UnitQuaternion::from_axis_angle(&axis, rng.range(0.0, std::f64::consts::PI))
    }

    fn random_gains(rng: &mut SplitMix64) -> Gains {
        Gains {
            kp: rng.range(0.2, 5.0),
            kd: rng.range(0.2, 5.0),
            hp: rng.range(0.1, 30.0),
            hd: rng.range(0.05, 5.0),
        }
    }

    /// App. A: T = |u|, R(q_C) e3 = u / |u|, q_C = q_beta (x) q_theta with q_beta the
    /// minimal rotation from e3 (its axis horizontal, its angle in [0, pi]); u = 0 gives
    /// q_C = q_theta, u along -e3 the half turn about x. Directions over the whole
    /// sphere, so that both of the implementation's branches (b_z > -0.9 and below) and
    /// the vertical cases are flown.
    #[test]
    fn thrust_vectoring_points_b3_along_u_with_the_minimal_tilt_and_keeps_the_yaw() {
        let mut rng = SplitMix64::new(41);
        let mut below = 0;
        for k in 0..20_000 {
            let mut u = Vector3::from(rng.unit3()) * rng.range(0.01, 60.0);
            if k % 10 == 0 {
                u.x *= 1e-3; // near the vertical, up or down
                u.y *= 1e-3;
            } else if k % 10 == 1 {
                // within 1e-7 rad of it: below b_z = -0.9 the half-way formula would lose
                // ~eps / (1 + b_z) of its accuracy, which the branch avoids
                u.x *= 1e-7;
                u.y *= 1e-7;
            }
            let theta = rng.range(-std::f64::consts::PI, std::f64::consts::PI);
            let (t, q_c) = thrust_vectoring(&u, theta);
            assert!((t - u.norm()).abs() <= 1e-12 * t, "{k}: T {t} for {u}");
            assert!((q_c.quaternion().norm() - 1.0).abs() < 1e-12, "{k}");
            let b3 = rotation(q_c.quaternion()) * E3;
            assert!((b3 - u / t).norm() < 1e-9, "{k}: b3 {b3} for {u}");
            let q_beta = q_c.quaternion() * yaw_quaternion(theta).quaternion().conjugate();
            let q_beta = if q_beta.w < 0.0 { -q_beta } else { q_beta };
            assert!(
                q_beta.k.abs() < 1e-9,
                "{k}: q_beta {q_beta:?} not horizontal"
            );
            // its angle is the tilt between e3 and b3
            let tilt = (u.z / t).clamp(-1.0, 1.0).acos();
            assert!(
                (2.0 * q_beta.w.clamp(-1.0, 1.0).acos() - tilt).abs() < 1e-6,
                "{k}: {q_beta:?} for a tilt of {tilt}"
            );
            below += usize::from(u.z <= -0.9 * t);
        }
        assert!(below > 1500, "only {below} directions below b_z = -0.9");
        let (t, q) = thrust_vectoring(&Vector3::zeros(), 0.7);
        assert_eq!(t, 0.0);
        assert!((q.quaternion() - yaw_quaternion(0.7).quaternion()).norm() < 1e-15);
        for t in [9.0, 1.0, 0.5] {
            // straight down (|u| = 1 and 1/2 too: the direction, not the size, decides)
            let (_, q) = thrust_vectoring(&Vector3::new(0.0, 0.0, -t), 0.0);
            assert!(
                (q.quaternion() - Quaternion::new(0.0, 1.0, 0.0, 0.0)).norm() < 1e-15,
                "{t}: {q:?}"
            );
        }
        let (_, q) = thrust_vectoring(&Vector3::new(0.0, 0.0, 9.0), 0.0);
        assert!(
            (q.quaternion() - Quaternion::identity()).norm() < 1e-15,
            "{q:?}"
        );
    }

    /// Eq. 10, 12 (E8), 14 and alpha~ = 2 acos(q~_R): the cascade's thrust, q_C, error
    /// and torque for random states, references, gains and feed-forward accelerations,
    /// against the formulas composed from the public pieces.
    #[test]
    fn the_cascade_is_eq_10_12_14_composed() {
        let mut rng = SplitMix64::new(42);
        let p = Params::paper();
        for k in 0..5000 {
            let gains = random_gains(&mut rng);
            let mut veh = p.vehicle.clone();
            veh.m = rng.range(0.2, 5.0);
            let mut x = State::at_rest(Vector3::from(rng.unit3()) * rng.range(0.0, 20.0), 0.0);
            x.v = Vector3::from(rng.unit3()) * rng.range(0.0, 8.0);
            x.q = random_q(&mut rng);
            x.omega = Vector3::from(rng.unit3()) * rng.range(0.0, 3.0);
            let w = Vector3::from(rng.unit3()) * rng.range(0.0, 20.0);
            let theta = rng.range(-3.0, 3.0);
            let a_ff = Vector3::from(rng.unit3()) * rng.range(0.0, 3.0);
            let u = veh.m * (gains.kp * (x.p - w) + gains.kd * x.v + veh.g * E3); // eq. 10
            for (c, u) in [
                (cascade(&veh, &gains, &x, &w, theta), u),
                (
                    cascade_yaw_ff(&veh, &gains, &x, &w, &yaw_quaternion(theta), &a_ff),
                    u + veh.m * a_ff,
                ),
            ] {
                let (t, q_c) = thrust_vectoring(&u, theta);
                assert!(
                    (c.thrust - t).abs() <= 1e-12 * t,
                    "{k}: T {} against {t}",
                    c.thrust
                );
                assert!(
                    (c.q_c.quaternion() - q_c.quaternion()).norm() < 1e-12,
                    "{k}"
                );
                // q = q_C (x) q~ with q~_R >= 0 (body frame, the short way)
                let e = c.q_err;
                assert!(e.w >= 0.0, "{k}: {e:?}");
                let back = q_c.quaternion() * e;
                assert!(
                    (back - x.q.quaternion()).norm() < 1e-12
                        || (back + x.q.quaternion()).norm() < 1e-12,
                    "{k}: q_C (x) q~ is not q"
                );
                let tau = -gains.hp * e.imag() - gains.hd * x.omega; // eq. 14
                assert!((c.torque - tau).norm() < 1e-12 * (1.0 + tau.norm()), "{k}");
                assert!(
                    (c.alpha_err - 2.0 * e.w.min(1.0).acos()).abs() < 1e-12,
                    "{k}"
                );
            }
        }
    }

    /// E8's sign and eq. 14 on their own: the error of q and of -q (the same attitude) is
    /// the same quaternion, with q~_R >= 0, and the PD torque is -hp q~_I - hd omega.
    #[test]
    fn the_attitude_error_is_the_short_body_frame_one_and_the_pd_is_eq_14() {
        let mut rng = SplitMix64::new(43);
        for k in 0..5000 {
            let (q_c, q) = (random_q(&mut rng), random_q(&mut rng));
            let e = attitude_error(&q_c, &q);
            let neg = UnitQuaternion::new_unchecked(-q.into_inner());
            assert_eq!(attitude_error(&q_c, &neg), e, "{k}");
            assert!(e.w >= 0.0, "{k}");
            let want = q_c.quaternion().conjugate() * q.quaternion();
            let want = if want.w < 0.0 { -want } else { want };
            assert!((e - want).norm() < 1e-15, "{k}");
            let gains = random_gains(&mut rng);
            let omega = Vector3::from(rng.unit3()) * rng.range(0.0, 3.0);
            let tau = attitude_pd(&gains, &e, &omega);
            assert!(
                (tau - (-gains.hp * e.imag() - gains.hd * omega)).norm() < 1e-13,
                "{k}"
            );
            assert!((error_angle(&e) - 2.0 * e.w.acos()).abs() < 1e-12, "{k}");
        }
        // error_angle_of clamps: a q~_R a rounding above 1 is no error, below -1 a half turn
        assert_eq!(error_angle_of(1.0 + 1e-15), 0.0);
        assert_eq!(error_angle_of(-1.0 - 1e-15), 2.0 * std::f64::consts::PI);
    }

    /// Eq. 11 and 15 from their matrix forms: V_Out = 1/2 z^T M z with z = [e; v] and
    /// M = [[(kp + eps kd^2) I, eps kd I], [eps kd I, I]]; V_In = 2 hp (1 - q~_R) +
    /// 1/2 y^T N y with y = [q~_I; omega] and N = [[4 eta hd I, 2 eta J], [2 eta J, J]].
    #[test]
    fn v_out_and_v_in_are_eq_11_and_15() {
        let mut rng = SplitMix64::new(44);
        for k in 0..5000 {
            let g = random_gains(&mut rng);
            let (eps, eta) = (rng.range(0.0, 1.0), rng.range(0.0, 1.0));
            let e = Vector3::from(rng.unit3()) * rng.range(0.0, 10.0);
            let v = Vector3::from(rng.unit3()) * rng.range(0.0, 10.0);
            let i3 = Matrix3::identity();
            let mut m = Matrix6::zeros();
            m.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&(i3 * (g.kp + eps * g.kd * g.kd)));
            m.fixed_view_mut::<3, 3>(0, 3)
                .copy_from(&(i3 * (eps * g.kd)));
            m.fixed_view_mut::<3, 3>(3, 0)
                .copy_from(&(i3 * (eps * g.kd)));
            m.fixed_view_mut::<3, 3>(3, 3).copy_from(&i3);
            let z = Vector6::new(e.x, e.y, e.z, v.x, v.y, v.z);
            let want = 0.5 * z.dot(&(m * z));
            let got = v_out(&g, eps, &e, &v);
            assert!(
                (got - want).abs() <= 1e-12 * (1.0 + want),
                "{k}: V_Out {got} against {want}"
            );

            let a = Matrix3::from_fn(|_, _| rng.range(-0.01, 0.01));
            let j = a * a.transpose() + Matrix3::from_diagonal(&Vector3::new(0.01, 0.02, 0.03));
            let q = random_q(&mut rng);
            let q_err = if q.w < 0.0 {
                -*q.quaternion()
            } else {
                *q.quaternion()
            };
            let omega = Vector3::from(rng.unit3()) * rng.range(0.0, 3.0);
            let mut n = Matrix6::zeros();
            n.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&(i3 * (4.0 * eta * g.hd)));
            n.fixed_view_mut::<3, 3>(0, 3).copy_from(&(j * (2.0 * eta)));
            n.fixed_view_mut::<3, 3>(3, 0).copy_from(&(j * (2.0 * eta)));
            n.fixed_view_mut::<3, 3>(3, 3).copy_from(&j);
            let qi = q_err.imag();
            let y = Vector6::new(qi.x, qi.y, qi.z, omega.x, omega.y, omega.z);
            let want = 2.0 * g.hp * (1.0 - q_err.w) + 0.5 * y.dot(&(n * y));
            let got = v_in(&g, eta, &j, &q_err, &omega);
            assert!(
                (got - want).abs() <= 1e-12 * (1.0 + want),
                "{k}: V_In {got} against {want}"
            );
        }
    }

    /// The attitude error's acos (fdlibm's algorithm): within one ulp of the platform's
    /// over [-1, 1], densely near 1 (small errors) and near -1, at the branch points
    /// 1/2 and 2^-57, exact at -1, 0 and 1, NaN outside.
    #[test]
    fn acos_is_the_platforms_to_one_ulp() {
        let mut rng = SplitMix64::new(45);
        let ulp = |a: f64, b: f64| (a.to_bits() as i64 - b.to_bits() as i64).abs();
        let mut xs: Vec<f64> = (0..200_000).map(|_| rng.range(-1.0, 1.0)).collect();
        xs.extend((0..50_000).map(|_| 1.0 - rng.uniform() * 1e-6));
        xs.extend((0..50_000).map(|_| -1.0 + rng.uniform() * 1e-6));
        xs.extend((0..20_000).map(|_| rng.range(-1e-16, 1e-16)));
        xs.extend((0..20_000).map(|_| rng.range(0.49, 0.51)));
        xs.extend((0..20_000).map(|_| -rng.range(0.49, 0.51)));
        let tiny = f64::from_bits(0x3c60_0000_0000_0000);
        xs.extend([
            -1.0,
            -0.5,
            -0.0,
            0.0,
            0.5,
            1.0,
            tiny,
            -tiny,
            2.0 * tiny,
            0.999_999_999_999,
        ]);
        for x in xs {
            let (a, b) = (acos(x), x.acos());
            assert!(ulp(a, b) <= 1, "acos({x:e}) = {a:e}, platform {b:e}");
        }
        assert_eq!(acos(1.0), 0.0);
        assert_eq!(acos(-1.0), std::f64::consts::PI);
        assert!(acos(1.5).is_nan() && acos(-1.5).is_nan() && acos(f64::NAN).is_nan());
    }
}

/// The verified jump (`erg.step_rule = "verified_jump"`, `src/erg/fast.rs`) is the
/// step rule a design with it flies: the applied reference changes only on jump samples
/// (every `JUMP_EVERY`-th, the first included) and is held in between, every change is
/// verified at the state it is first applied from (its prediction recomputed here), the
/// flight keeps every constraint, and the reported margins are the distance moved this
/// sample over erg_step.
mod verified_jump {
    use super::*;
    use uav_erg::erg::fast::JUMP_EVERY;
    use uav_erg::model::wrap_angle;
    use uav_erg::params::StepRule;
    use uav_erg::scenario::Scenario;

    /// Flies the paper's flight (r = (0, 80, 0), phi = pi) for 3 s with the verified
    /// jump on paper_trajectory's margins.
    #[test]
    fn a_verified_jump_design_moves_its_reference_only_on_jump_samples_and_only_to_verified_ones() {
        let mut p = Scenario::paper_trajectory().params();
        p.erg.step_rule = StepRule::VerifiedJump;
        let d = Design::new(&p).unwrap();
        let r = Reference::new([0.0, 80.0, 0.0], std::f64::consts::PI);
        let x0 = State::at_rest(Vector3::zeros(), 0.0);
        let mut gov = Governor::new(&d, &x0, None).unwrap();
        let mut plant = IdealPlant::new(&p.vehicle, x0, DT);
        let h = p.erg.erg_step;
        let (mut jumps, mut breaks) = (0, Vec::new());
        for k in 0..3000u32 {
            let x = plant.state();
            let pre = (gov.w, gov.theta);
            let out = gov.step(&d, &x, &r);
            let now = (out.w, out.theta);
            assert_eq!(
                now,
                (gov.w, gov.theta),
                "the output is the governor's reference"
            );
            assert_eq!(
                (out.delta_w, out.delta_theta),
                (
                    (now.0 - pre.0).norm() / h,
                    wrap_angle(now.1 - pre.1).abs() / h
                ),
                "k = {k}: the margins report the move over erg_step"
            );
            if now != pre {
                jumps += 1;
                assert_eq!(
                    k % JUMP_EVERY,
                    0,
                    "k = {k}: the reference moved between jump samples: {pre:?} -> {now:?}"
                );
                assert!(
                    margins(&d, &slacks_at(&d, &x, &now.0, &yaw_quaternion(now.1))).1,
                    "k = {k}: {now:?} applied unverified at {x:?}"
                );
            }
            if common::broken(&d, &x, &out.w, &yaw_quaternion(out.theta)) && breaks.len() < 5 {
                breaks.push(k);
            }
            plant.advance(
                &saturate(out.thrust, out.torque, p.limits.t_max, p.limits.tau_max),
                DT,
            );
        }
        assert!(
            breaks.is_empty(),
            "samples that break a constraint: {breaks:?}"
        );
        assert!(
            jumps >= 100,
            "the reference must move on most jump samples: {jumps}"
        );
        assert!(gov.w.y > 2.0, "the reference must advance: {:?}", gov.w);
    }

    /// The jump's state from the governor's words (`Jump::to_words`): carrot, k, tau, yaw.
    fn jump_state(g: &Governor) -> (Option<Vector3<f64>>, f64, f64, f64) {
        let a = g.to_words();
        let c = (a[8] == 1.0).then(|| Vector3::new(a[9], a[10], a[11]));
        (c, a[12], a[13], a[14])
    }

    /// The field's flow for `tau` (`fast::flow`'s docs): n = ceil(tau / step) equal
    /// explicit Euler steps of w' = rho_w, step = min(FLOW_STEP, eta_w / 2).
    #[test]
    fn the_flow_is_equal_euler_steps_of_the_navigation_field() {
        use uav_erg::erg::fast::{flow, FLOW_STEP};
        use uav_erg::erg::rho_w;
        let base = Design::new(&Scenario::paper_trajectory().params()).unwrap();
        let r = Vector3::new(0.0, 80.0, 0.0);
        let mut rng = SplitMix64::new(23);
        for k in 0..60 {
            // eta_w 1 (FLOW_STEP decides the step), 0.04 and 0.01 (eta_w / 2 does)
            let mut d = base.clone();
            d.params.erg.eta_w = [1.0, 0.04, 0.01][k % 3];
            let w = Vector3::new(
                rng.range(-5.0, 5.0),
                rng.range(-5.0, 60.0),
                rng.range(-3.0, 3.0),
            );
            let tau = rng.range(0.001, 3.0);
            let step = FLOW_STEP.min(0.5 * d.params.erg.eta_w);
            let n = (tau / step).ceil() as usize;
            let mut want = w;
            for _ in 0..n {
                want += (tau / n as f64) * rho_w(&d, &want, &r);
            }
            let got = flow(&d, &w, &r, tau);
            assert!(
                (got - want).norm() <= 1e-12 * (1.0 + want.norm()),
                "eta_w {} tau {tau}: {got:?} != {want:?}",
                d.params.erg.eta_w
            );
        }
    }

    /// `fast::placed`: the reference for which the PD's acceleration kp (w - p) - kd v
    /// equals the virtual loop's K' (c - p) - D' v, K' = VIRTUAL_STIFFNESS kp,
    /// D' = 2 VIRTUAL_DAMPING sqrt(K').
    #[test]
    fn the_placed_reference_gives_the_virtual_loops_acceleration() {
        use uav_erg::erg::fast::{placed, VIRTUAL_DAMPING, VIRTUAL_STIFFNESS};
        let base = Design::new(&Scenario::paper_trajectory().params()).unwrap();
        let mut rng = SplitMix64::new(24);
        for _ in 0..50 {
            // (placed reads the gains only)
            let mut d = base.clone();
            d.params.gains.kp = rng.range(0.5, 4.0);
            d.params.gains.kd = rng.range(0.8, 4.0);
            let p = &d.params;
            let mut x = State::at_rest(Vector3::from(rng.unit3()) * 3.0, 0.0);
            x.v = Vector3::from(rng.unit3()) * rng.range(0.0, 4.0);
            let c = Vector3::from(rng.unit3()) * 5.0;
            let w = placed(&d, &x, &c);
            let (kp, kd) = (p.gains.kp, p.gains.kd);
            let k = VIRTUAL_STIFFNESS * kp;
            let dd = 2.0 * VIRTUAL_DAMPING * k.sqrt();
            let pd = kp * (w - x.p) - kd * x.v;
            let virt = k * (c - x.p) - dd * x.v;
            assert!(
                (pd - virt).norm() <= 1e-12 * (1.0 + virt.norm()),
                "{pd:?} != {virt:?}"
            );
        }
    }

    /// One jump (the module docs of `src/erg/fast.rs`): the first verified candidate in
    /// the documented order is applied: (placed(c_hi), theta + yaw_hi), (c_hi, theta +
    /// yaw_hi), then (c(lambda tau_hi), theta) for lambda = 1 and bisection, the largest
    /// verified; tau_hi = GROWTH tau clamped to [FLOW_MIN, FLOW_MAX], yaw_hi = GROWTH yaw
    /// at least YAW_MIN and at most the remaining yaw; the step lengths then shrink to
    /// what was accepted (or 2^-(BISECTIONS+1) of the try, with the carrot reset, when
    /// nothing is). Checked against that description, recomputed here, at every jump
    /// sample of the paper's flight and of a flight with 10 times the kappas (where the
    /// later candidates and the bisection are taken).
    #[test]
    fn each_jump_applies_the_first_verified_candidate_in_the_documented_order() {
        use uav_erg::erg::fast::*;
        let mut p = Scenario::paper_trajectory().params();
        p.erg.step_rule = StepRule::VerifiedJump;
        let d = Design::new(&p).unwrap();
        for (r, seconds) in [
            (Reference::new([0.0, 80.0, 0.0], std::f64::consts::PI), 2.0),
            (Reference::new([0.0, 0.5, 0.0], 0.2), 12.0),
        ] {
            let x0 = State::at_rest(Vector3::zeros(), 0.0);
            let mut gov = Governor::new(&d, &x0, None).unwrap();
            let mut plant = IdealPlant::new(&p.vehicle, x0, DT);
            let ok = |x: &State, w: &Vector3<f64>, th: f64| {
                margins(&d, &slacks_at(&d, x, w, &yaw_quaternion(th))).1
            };
            let mut taken = [0usize; 5];
            for k in 0..(seconds / DT) as u32 {
                let x = plant.state();
                let (w0, th0) = (gov.w, gov.theta);
                let (carrot, _, tau, yaw) = jump_state(&gov);
                let out = gov.step(&d, &x, &r);
                // (the checks below read x and the governor only)
                plant.advance(
                    &saturate(out.thrust, out.torque, p.limits.t_max, p.limits.tau_max),
                    DT,
                );
                if k % JUMP_EVERY != 0 {
                    continue;
                }
                let c0 = carrot.unwrap_or(w0);
                let dyaw = wrap_angle(r.phi - th0);
                let tau_hi = (GROWTH * tau).clamp(FLOW_MIN, FLOW_MAX);
                let yaw_hi = (GROWTH * yaw).max(YAW_MIN).min(dyaw.abs()) * dyaw.signum();
                let c_hi = flow(&d, &c0, &r.r, tau_hi);
                let w_hi = placed(&d, &x, &c_hi);
                let th_hi = wrap_angle(th0 + yaw_hi);
                // (lambda, carrot, w, theta, which) of the first verified candidate
                let mut want = None;
                if (w_hi - w0).norm() < SETTLED_M && (c_hi - w0).norm() < SETTLED_M && yaw_hi == 0.0
                {
                    taken[4] += 1;
                    assert_eq!(
                        (gov.w, gov.theta),
                        (w0, th0),
                        "k = {k}: settled, nothing moves"
                    );
                    continue;
                } else if ok(&x, &w_hi, th_hi) {
                    want = Some((1.0, c_hi, w_hi, th_hi, 0));
                } else if ok(&x, &c_hi, th_hi) {
                    want = Some((1.0, c_hi, c_hi, th_hi, 1));
                } else {
                    let (mut lo, mut hi, mut lam) = (0.0, 1.0, 1.0);
                    for _ in 0..=BISECTIONS {
                        let c = if lam == 1.0 {
                            c_hi
                        } else {
                            flow(&d, &c0, &r.r, lam * tau_hi)
                        };
                        if ok(&x, &c, th0) {
                            want = Some((lam, c, c, th0, 2));
                            if lam == 1.0 {
                                break;
                            }
                            lo = lam;
                        } else {
                            hi = lam;
                        }
                        lam = 0.5 * (lo + hi);
                    }
                }
                let (c2, _, tau2, yaw2) = jump_state(&gov);
                let none = 0.5f64.powi(BISECTIONS as i32 + 1);
                match want {
                    Some((lam, c, w, th, which)) => {
                        taken[which] += 1;
                        assert_eq!(
                            (gov.w, gov.theta),
                            (w, th),
                            "k = {k}: candidate {which}, lambda {lam}"
                        );
                        assert_eq!(c2, Some(c), "k = {k}: the carrot moves to the candidate's");
                        assert_eq!(
                            tau2,
                            lam * tau_hi,
                            "k = {k}: tau shrinks to the accepted step"
                        );
                        let yaw_want = if th.to_bits() == th0.to_bits() {
                            0.5 * yaw
                        } else {
                            (lam * yaw_hi).abs()
                        };
                        assert_eq!(yaw2, yaw_want, "k = {k}: the yaw step");
                    }
                    None => {
                        taken[3] += 1;
                        assert_eq!(
                            (gov.w, gov.theta),
                            (w0, th0),
                            "k = {k}: nothing verified, nothing moves"
                        );
                        assert_eq!(c2, Some(w0), "k = {k}: the carrot restarts from w");
                        assert_eq!(
                            (tau2, yaw2),
                            (none * tau_hi, none * yaw_hi.abs()),
                            "k = {k}"
                        );
                    }
                }
            }
            println!(
                "r {r:?}: candidates taken (placed, carrot, bisection, none, settled) {taken:?}"
            );
        }
    }

    /// A governor at (w, theta), verified there, with the jump's carrot c, sample count
    /// 0 (a jump sample) and last steps (tau, yaw).
    fn jumping_at(w: Vector3<f64>, theta: f64, c: Vector3<f64>, tau: f64, yaw: f64) -> Governor {
        let a = [
            w.x, w.y, w.z, theta, w.x, w.y, w.z, theta, 1.0, c.x, c.y, c.z, 0.0, tau, yaw, 0.0, 0.0,
        ];
        Governor::from_words(&a).unwrap()
    }

    /// The jump's two edge cases: at rest on the goal (the flow from w moves it less
    /// than SETTLED_M, theta at phi) nothing is tried and the jump's state is left as it
    /// is; and when no candidate is verified (a carrot beyond a wall) the reference is
    /// kept, the carrot restarts from it and the steps shrink to 2^-(BISECTIONS+1) of
    /// the try.
    #[test]
    fn at_rest_on_the_goal_nothing_is_tried_and_with_nothing_verified_nothing_moves() {
        use uav_erg::erg::fast::{BISECTIONS, GROWTH};
        let mut p = Scenario::paper_trajectory().params();
        p.erg.step_rule = StepRule::VerifiedJump;
        p.spheres.clear();
        p.walls = vec![Wall {
            c: Vector3::new(0.0, -1.0, 0.0),
            d: 2.0,
        }];
        let d = Design::new(&p).unwrap();
        let goal = Vector3::new(0.0, -6.0, 0.0); // beyond the wall's zeta = 5 m
        let x = State::at_rest(goal, 0.2);
        let mut gov = jumping_at(goal, 0.2, goal, 0.1, 0.1);
        let before = gov.to_words();
        gov.step(&d, &x, &Reference::new([0.0, -6.0, 0.0], 0.2));
        let after = gov.to_words();
        assert_eq!(
            after[..12],
            before[..12],
            "settled: w, theta and the carrot stay"
        );
        assert_eq!(after[12], 1.0, "the sample is counted");
        assert_eq!(after[13..15], before[13..15], "settled: the steps stay");
        // a carrot 3 m beyond the wall at y = 2: every candidate of the flow from it
        // crosses the wall
        let x = State::at_rest(Vector3::zeros(), 0.0);
        let beyond = Vector3::new(0.0, 5.0, 0.0);
        let mut gov = jumping_at(Vector3::zeros(), 0.0, beyond, 0.4, 0.0);
        gov.step(&d, &x, &Reference::new([0.0, 10.0, 0.0], 0.0));
        let a = gov.to_words();
        let none = 0.5f64.powi(BISECTIONS as i32 + 1);
        assert_eq!(
            (gov.w, gov.theta),
            (Vector3::zeros(), 0.0),
            "nothing verified: w stays"
        );
        assert_eq!(a[8..12], [1.0, 0.0, 0.0, 0.0], "the carrot restarts from w");
        assert_eq!(a[13], none * GROWTH * 0.4, "the flow step shrinks");
        assert_eq!(a[14], 0.0, "no yaw to turn");
    }

    /// `Jump::to_words` / `from_words` (inside `Governor::to_words`): every state round
    /// trips exactly, and words no state has are refused naming the rule.
    #[test]
    fn the_jump_state_round_trips_and_impossible_words_are_refused() {
        let mut p = Scenario::paper_trajectory().params();
        p.erg.step_rule = StepRule::VerifiedJump;
        let d = Design::new(&p).unwrap();
        let r = Reference::new([0.0, 80.0, 0.0], 2.0);
        let x0 = State::at_rest(Vector3::zeros(), 0.0);
        let mut gov = Governor::new(&d, &x0, None).unwrap();
        let fresh = gov.to_words();
        assert_eq!(
            fresh[8..],
            [0.0; 9],
            "a new governor: no carrot, k 0, no steps, no margin"
        );
        let x = State::at_rest(Vector3::zeros(), 0.0);
        for k in 0..25 {
            gov.step(&d, &x, &r);
            let a = gov.to_words();
            assert_eq!(a[8], 1.0, "k = {k}: a carrot after the first jump");
            assert_eq!(a[12], (k + 1) as f64, "k = {k}: the sample count");
            assert!(
                a[13] > 0.0 && a[15] >= 1.0,
                "k = {k}: a step length and a margin kind: {a:?}"
            );
            let back = Governor::from_words(&a).unwrap();
            assert_eq!(
                back.to_words().map(f64::to_bits),
                a.map(f64::to_bits),
                "k = {k}"
            );
        }
        let a = gov.to_words();
        for (i, bad) in [
            (8, 0.5),
            (8, 2.0),
            (12, -1.0),
            (12, 1.5),
            (15, 7.0),
            (15, 2.5),
            (16, -1.0),
            (16, 0.5),
        ] {
            let mut b = a;
            b[i] = bad;
            let e = Governor::from_words(&b).expect_err(&format!("word {i} = {bad}"));
            assert!(e.to_string().contains("verified jump state"), "{e}");
        }
        for kind in 0..=6 {
            let mut b = a;
            b[15] = kind as f64;
            b[16] = 3.0;
            let g = Governor::from_words(&b).unwrap();
            let back = g.to_words();
            assert_eq!(back[15], kind as f64, "kind {kind}");
            assert_eq!(
                back[16],
                if kind >= 5 { 3.0 } else { 0.0 },
                "kind {kind}: the index"
            );
        }
        let mut b = a;
        b[8] = 0.0;
        assert_eq!(
            Governor::from_words(&b).unwrap().to_words()[8..12],
            [0.0; 4],
            "no carrot"
        );
    }
}
