//! The trajectory margins' prediction error bound (each design's
//! `certificate.tightening`, measured by `design::certify::predicted` from states on
//! the boundary of what the prediction accepts), checked independently here: from states of governed flights (every scenario with the trajectory
//! margins), the nominal closed loop with (w, theta) held (the ideal plant, RK4 at
//! 1 ms, the cascade at 1 ms with zero-order hold, as `sim::fly` flies it) must stay
//! within the tightening of what the prediction's grid says: between two grid points
//! the true thrust, torque norm and attitude error at most the larger grid value plus
//! the tightening, the true distances at least the smaller minus it, and the true end
//! state's normalized Lyapunov margin at least the predicted one minus its tightening.

use nalgebra::{UnitQuaternion, Vector3};
use uav_erg::control::{cascade_yaw, error_angle};
use uav_erg::design::Design;
use uav_erg::erg::trajectory::{
    self, predict, terminal_fraction, Point, Tightening, PREDICTION_STEP_S,
};
use uav_erg::erg::{lyapunov, Dsm};
use uav_erg::model::{yaw_quaternion, IdealPlant, Plant, State};
use uav_erg::rng::SplitMix64;
use uav_erg::scenario::Scenario;
use uav_erg::sim::{fly, saturate, BallGeometry};

fn scenario(name: &str) -> Scenario {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    Scenario::from_file(&dir.join(format!("{name}.toml"))).unwrap()
}

/// Scenario `name` flown with the trajectory margins and paper_trajectory's kappas.
pub fn with_trajectory(name: &str) -> Scenario {
    let t = scenario("paper_trajectory").erg;
    let mut s = scenario(name);
    s.erg.dsm = Dsm::Trajectory;
    s.erg.horizon_s = t.horizon_s;
    s.erg.kappa_terminal = t.kappa_terminal;
    s.erg.kappa_w = t.kappa_w;
    s.erg.kappa_theta = t.kappa_theta;
    s.erg.kappa_tau = t.kappa_tau;
    s.erg.kappa_t = t.kappa_t;
    s.erg.kappa_wall = t.kappa_wall;
    s.erg.kappa_obs = t.kappa_obs;
    s
}

/// Outputs that the margins bound, at one instant.
#[derive(Debug, Clone, Copy)]
struct Out {
    thrust: f64,
    torque: f64,
    alpha: f64,
    dist: f64, // the smallest wall or sphere distance
}

fn outputs(d: &Design, x: &State, c: &Point) -> Out {
    let p = &d.params;
    let dist = p
        .walls
        .iter()
        .map(|w| w.distance(&x.p))
        .chain(p.spheres.iter().map(|s| s.distance(&x.p)))
        .fold(f64::INFINITY, f64::min);
    Out {
        thrust: c.thrust,
        torque: c.torque.norm(),
        alpha: error_angle(&c.q_err),
        dist,
    }
}

/// The largest errors of one state's prediction: (thrust, torque, alpha, distance,
/// terminal) by which the truth is worse than the grid allows.
fn errors(d: &Design, x: &State, w: &Vector3<f64>, theta: f64) -> [f64; 5] {
    let p = &d.params;
    let q_theta: UnitQuaternion<f64> = yaw_quaternion(theta);
    let c0 = cascade_yaw(&p.vehicle, &p.gains, x, w, &q_theta);
    let mut grid = Vec::new();
    let (_, x_end) = predict(d, x, w, &q_theta, &c0, |_, xk, c| {
        grid.push(outputs(d, xk, c));
        false
    });
    let (c_end, l_end) = lyapunov::evaluate(d, &x_end, w, &q_theta);
    let pred_terminal = terminal_fraction(d, w, &c_end, &l_end);
    let dt = p.erg.erg_step;
    let per = (PREDICTION_STEP_S / dt).round() as usize;
    assert!((per as f64 * dt - PREDICTION_STEP_S).abs() < 1e-12);
    let mut plant = IdealPlant::new(&p.vehicle, *x, dt);
    let mut err = [f64::NEG_INFINITY; 5];
    let n = grid.len() - 1;
    for k in 0..=n * per {
        let xs = plant.state();
        let c = cascade_yaw(&p.vehicle, &p.gains, &xs, w, &q_theta);
        let o = outputs(
            d,
            &xs,
            &Point {
                thrust: c.thrust,
                torque: c.torque,
                q_err: c.q_err,
            },
        );
        let (a, b) = (grid[k / per], grid[(k / per + 1).min(n)]);
        err[0] = err[0].max(o.thrust - a.thrust.max(b.thrust));
        err[1] = err[1].max(o.torque - a.torque.max(b.torque));
        err[2] = err[2].max(o.alpha - a.alpha.max(b.alpha));
        err[3] = err[3].max(a.dist.min(b.dist) - o.dist);
        if k == n * per {
            let (c, l) = lyapunov::evaluate(d, &xs, w, &q_theta);
            err[4] = pred_terminal - terminal_fraction(d, w, &c, &l);
        }
        let cmd = saturate(c.thrust, c.torque, p.limits.t_max, p.limits.tau_max);
        plant.advance(&cmd, dt);
    }
    err
}

#[test]
fn prediction_error_is_within_the_tightening() {
    let names = [
        "paper_trajectory",
        "walls_and_spheres",
        "switching",
        "goal_behind_wall",
        "yaw_only",
    ];
    let mut worst = [f64::NEG_INFINITY; 5];
    let mut states = 0;
    let mut tightening: Option<Tightening> = None;
    for name in names {
        let mut s = with_trajectory(name);
        s.duration_s = s.duration_s.min(25.0);
        let d = Design::new(&s.params()).unwrap();
        // one vehicle, gains, erg_step and horizon: one certificate for the five
        let t = d.certificate.tightening;
        assert_eq!(*tightening.get_or_insert(t), t, "{name}");
        let mut plant = IdealPlant::new(&d.params.vehicle, s.initial_state(), s.sim.plant_step_s);
        let mut geo = BallGeometry::for_scenario(&s);
        let mut picked = Vec::new();
        let every = (0.25 / d.params.erg.erg_step).round() as u64;
        let mut k = 0u64;
        fly(&s, &d, &mut plant, &mut geo, true, "ideal", |smp| {
            if k % every == 0 {
                picked.push((smp.x, smp.out.w, smp.out.theta));
            }
            k += 1;
        })
        .unwrap();
        // and each state perturbed (velocity, attitude, body rates), kept if its
        // prediction is verified (the states the margins let the governor use)
        let mut rng = SplitMix64::new(states as u64 + 1);
        let mut all = picked.clone();
        for &(x, w, theta) in &picked {
            let mut y = x;
            y.v += Vector3::from(rng.unit3()) * rng.range(0.0, 2.0);
            y.omega += Vector3::from(rng.unit3()) * rng.range(0.0, 0.02);
            let tilt = Vector3::from(rng.unit3()) * rng.range(0.0, 0.01);
            y.q = UnitQuaternion::from_scaled_axis(tilt) * y.q;
            let q_theta = yaw_quaternion(theta);
            let c0 = cascade_yaw(&d.params.vehicle, &d.params.gains, &y, &w, &q_theta);
            let sl = trajectory::slacks(&d, &y, &w, &q_theta, &c0);
            if trajectory::margins(&d, &sl).1 {
                all.push((y, w, theta));
            }
        }
        for (x, w, theta) in all {
            let e = errors(&d, &x, &w, theta);
            for i in 0..5 {
                worst[i] = worst[i].max(e[i]);
            }
            states += 1;
        }
    }
    let t = tightening.unwrap();
    eprintln!(
        "{states} states: worst excess thrust {:.3e} N (tightening {}), torque {:.3e} N m ({}), \
         alpha {:.3e} rad ({}), distance {:.3e} m ({}), terminal {:.3e} ({})",
        worst[0],
        t.thrust,
        worst[1],
        t.torque,
        worst[2],
        t.alpha,
        worst[3],
        t.position,
        worst[4],
        t.terminal
    );
    assert!(states > 500, "{states}");
    assert!(worst[0] <= t.thrust, "thrust {:e}", worst[0]);
    assert!(worst[1] <= t.torque, "torque {:e}", worst[1]);
    assert!(worst[2] <= t.alpha, "alpha {:e}", worst[2]);
    assert!(worst[3] <= t.position, "distance {:e}", worst[3]);
    assert!(worst[4] <= t.terminal, "terminal {:e}", worst[4]);
}
