//! Sampling tests of the wall and sphere thresholds, eq. 48 and 52 (with E5, E9):
//! for a fixed applied reference w, every state with V_W(x, w) <= Gamma(w) stays on the
//! admissible side along the outer loop p'' = cos(a(t)) (-kp (p - w) - kd p'), for any
//! attitude-error angle a(t) in [0, Delta-alpha] (the polytope of eq. 46-47, E2).
//!
//! Each test also shows that it can fail: with the threshold 1.5 times larger, some of
//! the same samples cross; and it is tight: the closest approach over the samples comes
//! within a few percent of the constraint.

use nalgebra::Vector3;
use uav_erg::design::Design;
use uav_erg::erg::{gamma_obs, gamma_wall};
use uav_erg::params::{Params, Sphere, Wall};
use uav_erg::rng::SplitMix64;

const SAMPLES: usize = 3000;
const H: f64 = 0.005;
const HORIZON_S: f64 = 12.0;

fn v_w(d: &Design, e: &Vector3<f64>, v: &Vector3<f64>) -> f64 {
    let p = &d.p_w;
    p[(0, 0)] * e.norm_squared() + 2.0 * p[(0, 1)] * e.dot(v) + p[(1, 1)] * v.norm_squared()
}

/// A random (e, v) with V_W = level: a random direction of R^6 scaled onto the level set.
fn on_level_set(d: &Design, rng: &mut SplitMix64, level: f64) -> (Vector3<f64>, Vector3<f64>) {
    let e = Vector3::new(rng.normal(), rng.normal(), rng.normal());
    let v = Vector3::new(rng.normal(), rng.normal(), rng.normal());
    let s = (level / v_w(d, &e, &v)).sqrt();
    (e * s, v * s)
}

/// The closed outer loop from (e, v) about a fixed w, with a(t) piecewise constant
/// (a new random value in [0, Delta-alpha], or one of the two vertices, every 0.5 s);
/// `on_step` sees the error e = p - w at every RK4 step. Returns max V_W(t) / V_W(0).
fn fly(
    d: &Design,
    rng: &mut SplitMix64,
    mut e: Vector3<f64>,
    mut v: Vector3<f64>,
    mut on_step: impl FnMut(&Vector3<f64>),
) -> f64 {
    let (kp, kd, da) = (d.params.gains.kp, d.params.gains.kd, d.params.limits.dalpha);
    let v0 = v_w(d, &e, &v);
    let mut growth: f64 = 1.0;
    let hold = (0.5 / H).round() as usize;
    let mut ca = 1.0;
    for k in 0..(HORIZON_S / H).round() as usize {
        if k % hold == 0 {
            ca = match rng.next_u64() % 3 {
                0 => 1.0,
                1 => da.cos(),
                _ => rng.range(0.0, da).cos(),
            };
        }
        let f = |e: &Vector3<f64>, v: &Vector3<f64>| (*v, -(kp * e + kd * v) * ca);
        let (k1e, k1v) = f(&e, &v);
        let (k2e, k2v) = f(&(e + k1e * (H / 2.0)), &(v + k1v * (H / 2.0)));
        let (k3e, k3v) = f(&(e + k2e * (H / 2.0)), &(v + k2v * (H / 2.0)));
        let (k4e, k4v) = f(&(e + k3e * H), &(v + k3v * H));
        e += (k1e + 2.0 * k2e + 2.0 * k3e + k4e) * (H / 6.0);
        v += (k1v + 2.0 * k2v + 2.0 * k3v + k4v) * (H / 6.0);
        on_step(&e);
        growth = growth.max(v_w(d, &e, &v) / v0);
    }
    growth
}

/// A threshold Gamma(w) and the signed distance to its constraint.
type Threshold = (f64, Box<dyn Fn(&Vector3<f64>) -> f64>);

fn random_wall(rng: &mut SplitMix64) -> Wall {
    let c = Vector3::from(rng.unit3());
    Wall {
        c,
        d: rng.range(-5.0, 5.0),
    }
}

/// Runs `SAMPLES` flights from the level set `scale * Gamma(w)`; returns (the worst
/// signed distance relative to the initial distance of w, the largest V_W growth,
/// the number of flights that crossed).
fn campaign(
    scale: f64,
    seed: u64,
    gamma: impl Fn(&Design, &Vector3<f64>, &mut SplitMix64) -> Threshold,
) -> (f64, f64, usize) {
    let d = Design::new(&Params::paper()).unwrap();
    let mut rng = SplitMix64::new(seed);
    let (mut worst, mut growth, mut crossed) = (f64::INFINITY, 0.0f64, 0);
    for _ in 0..SAMPLES {
        let w = Vector3::new(
            rng.range(-10.0, 10.0),
            rng.range(-10.0, 10.0),
            rng.range(-10.0, 10.0),
        );
        let (g, dist) = gamma(&d, &w, &mut rng);
        let d0 = dist(&w);
        let level = scale * g * rng.range(0.98, 1.0);
        let (e, v) = on_level_set(&d, &mut rng, level);
        let mut min_rel = f64::INFINITY;
        growth = growth.max(fly(&d, &mut rng, e, v, |e| {
            min_rel = min_rel.min(dist(&(w + e)) / d0)
        }));
        if min_rel < 0.0 {
            crossed += 1;
        }
        worst = worst.min(min_rel);
    }
    (worst, growth, crossed)
}

fn wall_gamma(d: &Design, w: &Vector3<f64>, rng: &mut SplitMix64) -> Threshold {
    let mut wall = random_wall(rng);
    // put w on the admissible side, 0.5..20 m from the plane
    wall.d += rng.range(0.5, 20.0) - wall.distance(w);
    let g = gamma_wall(d, &wall, w);
    (g, Box::new(move |p| wall.distance(p)))
}

fn sphere_gamma(d: &Design, w: &Vector3<f64>, rng: &mut SplitMix64) -> Threshold {
    let radius = rng.range(0.5, 10.0);
    let gap = rng.range(0.5, 20.0);
    let center = w - Vector3::from(rng.unit3()) * (radius + gap);
    let s = Sphere { center, radius };
    let g = gamma_obs(d, &s, w);
    (g, Box::new(move |p| s.distance(p)))
}

#[test]
fn eq48_wall_threshold_keeps_every_sampled_trajectory_on_the_admissible_side() {
    let (worst, growth, crossed) = campaign(1.0, 48, wall_gamma);
    println!("eq. 48: worst distance / initial {worst:.4}, max V_W growth {growth:.3e}, crossed {crossed}");
    assert_eq!(crossed, 0);
    assert!(growth <= 1.0 + 1e-9, "V_W grew by {growth}");
    assert!(worst < 0.1, "the bound should be nearly tight: {worst}");
    let (_, _, crossed_big) = campaign(1.5, 48, wall_gamma);
    assert!(
        crossed_big > 0,
        "a 1.5x threshold must let some trajectory cross"
    );
}

#[test]
fn eq52_sphere_threshold_keeps_every_sampled_trajectory_outside() {
    let (worst, growth, crossed) = campaign(1.0, 52, sphere_gamma);
    println!("eq. 52: worst distance / initial {worst:.4}, max V_W growth {growth:.3e}, crossed {crossed}");
    assert_eq!(crossed, 0);
    assert!(growth <= 1.0 + 1e-9, "V_W grew by {growth}");
    assert!(worst < 0.1, "the bound should be nearly tight: {worst}");
    let (_, _, crossed_big) = campaign(1.5, 52, sphere_gamma);
    assert!(
        crossed_big > 0,
        "a 1.5x threshold must let some trajectory cross"
    );
}

/// The trajectory margins' counterpart (`erg.dsm = "trajectory"`): every sampled state
/// whose prediction is verified (every slack, the terminal condition included,
/// non-negative) keeps every constraint along the nominal closed loop with (w, theta)
/// held (ideal plant, cascade at 1 ms), for 4 horizons. With the terminal condition
/// dropped and a short horizon, some verified states do cross: the condition is what
/// makes the finite horizon safe for all time.
mod trajectory_margins {
    use super::*;
    use uav_erg::control::{cascade_yaw, thrust_vector, thrust_vectoring_yaw};
    use uav_erg::erg::trajectory::{slacks, Slacks};
    use uav_erg::model::{yaw_quaternion, IdealPlant, Plant, State};
    use uav_erg::params::Dsm;
    use uav_erg::sim::saturate;

    fn verified(s: &Slacks, terminal: bool) -> bool {
        s.thrust >= 0.0
            && s.torque >= 0.0
            && s.alpha >= 0.0
            && s.wall.0 >= 0.0
            && s.sphere.0 >= 0.0
            && (!terminal || s.terminal >= 0.0)
    }

    /// (verified states, of which crossed a constraint)
    fn campaign(horizon_s: f64, terminal: bool, seed: u64) -> (usize, usize) {
        let mut rng = SplitMix64::new(seed);
        let (mut n_ok, mut n_crossed) = (0, 0);
        let with_horizon = || {
            let mut p = Params::paper();
            p.erg.dsm = Dsm::Trajectory;
            p.erg.horizon_s = horizon_s;
            p
        };
        // designed once (the certificate depends on dsm and horizon, not on the geometry)
        let base = Design::new(&with_horizon()).unwrap();
        for i in 0..1200 {
            let mut p = with_horizon();
            let w = Vector3::new(rng.range(-10.0, 10.0), rng.range(-10.0, 10.0), 0.0);
            let dir = Vector3::from(rng.unit3());
            if i % 2 == 0 {
                let c = Vector3::from(rng.unit3());
                p.walls = vec![Wall {
                    c,
                    d: rng.range(0.5, 20.0) - c.dot(&w),
                }];
                p.spheres = vec![];
            } else {
                let radius = rng.range(0.5, 10.0);
                let center = w + dir * (radius + rng.range(0.5, 20.0));
                p.walls = vec![];
                p.spheres = vec![Sphere { center, radius }];
            }
            let d = base.with_constraints(&p).unwrap(); // the same design, bit for bit
            let p = &d.params;
            // a state moving towards the constraint, the attitude on q_C
            let e = -dir * rng.range(0.0, 15.0) + Vector3::from(rng.unit3()) * rng.range(0.0, 3.0);
            let v = dir * rng.range(0.0, 8.0) + Vector3::from(rng.unit3()) * rng.range(0.0, 2.0);
            let q_theta = yaw_quaternion(rng.range(-3.0, 3.0));
            let mut x = State::at_rest(w + e, 0.0);
            x.v = v;
            x.q = thrust_vectoring_yaw(&thrust_vector(&p.vehicle, &p.gains, &x, &w), &q_theta).1;
            let c0 = cascade_yaw(&p.vehicle, &p.gains, &x, &w, &q_theta);
            if !verified(&slacks(&d, &x, &w, &q_theta, &c0), terminal) {
                continue;
            }
            n_ok += 1;
            let dt = p.erg.erg_step;
            let mut plant = IdealPlant::new(&p.vehicle, x, dt);
            let mut bad = false;
            for _ in 0..(4.0 * 3.0f64.max(horizon_s) / dt) as usize {
                let xs = plant.state();
                let c = cascade_yaw(&p.vehicle, &p.gains, &xs, &w, &q_theta);
                bad |= c.thrust > p.limits.t_max
                    || c.torque.norm() > p.limits.tau_max
                    || c.alpha_err > p.limits.dalpha
                    || p.walls.iter().any(|wl| wl.distance(&xs.p) < 0.0)
                    || p.spheres.iter().any(|s| s.distance(&xs.p) < 0.0);
                let cmd = saturate(c.thrust, c.torque, p.limits.t_max, p.limits.tau_max);
                plant.advance(&cmd, dt);
            }
            n_crossed += usize::from(bad);
        }
        (n_ok, n_crossed)
    }

    #[test]
    fn verified_predictions_keep_every_constraint_for_all_time() {
        let (ok, crossed) = campaign(3.0, true, 11);
        println!("trajectory margins, 3 s horizon: {ok} verified states, {crossed} crossed");
        assert!(ok > 200, "too few verified samples: {ok}");
        assert_eq!(crossed, 0);
        let (ok_short, crossed_short) = campaign(0.5, false, 11);
        println!(
            "0.5 s horizon without the terminal condition: {ok_short} verified, {crossed_short} crossed"
        );
        assert!(
            crossed_short > 0,
            "without the terminal condition a short horizon must let some state cross"
        );
    }
}
