//! The certificate's flights (`src/design/certify.rs`, SPEC section 15): how each of a
//! design's sampled tightenings is made from its measurements (the safety factor times
//! the measured excursion, in the units of the threshold it tightens), that the
//! certificate reaches the thresholds the margins use, and that the held-reference
//! measurements cover an independent sample of flights from the Lyapunov margins' safe
//! set within the safety factor.

use nalgebra::{Matrix2, UnitQuaternion, Vector2, Vector3};
use std::sync::OnceLock;
use uav_erg::control::{cascade_yaw, error_angle_of};
use uav_erg::design::certificate::{
    Held, Tightening, HELD_SAMPLES, PREDICTED_SAMPLES, SAFETY_FACTOR,
};
use uav_erg::design::Design;
use uav_erg::erg::Governor;
use uav_erg::model::{yaw_quaternion, Command, IdealPlant, Plant, State};
use uav_erg::params::{Dsm, Params};
use uav_erg::rng::SplitMix64;

/// The designs the tests share (Design::new flies the certificate: built once): the
/// paper's (Lyapunov margins), its trajectory margins, its robust margin (d_max 0.5
/// m/s^2), and the trajectory margins with sensing noise declared.
pub fn designs() -> &'static [(&'static str, Design)] {
    static D: OnceLock<Vec<(&'static str, Design)>> = OnceLock::new();
    D.get_or_init(|| {
        let paper = Params::paper();
        let mut traj = paper.clone();
        traj.erg.dsm = Dsm::Trajectory;
        let mut robust = paper.clone();
        robust.erg.disturbance_accel_max = 0.5;
        let mut noisy = traj.clone();
        noisy.noise.sigma_p = 0.002;
        noisy.noise.sigma_v = 0.002;
        noisy.noise.sigma_attitude = 0.0005;
        noisy.noise.sigma_omega = 0.0005;
        [
            ("paper", paper),
            ("trajectory", traj),
            ("robust", robust),
            ("noisy trajectory", noisy),
        ]
        .into_iter()
        .map(|(n, p)| (n, Design::new(&p).unwrap_or_else(|e| panic!("{n}: {e}"))))
        .collect()
    })
}

/// Designs whose certificate each rule acts on, built once: two slow inner loops (the
/// held flights grow sqrt(V_W) and sqrt(V_T) and overshoot Delta-alpha: the first is
/// verified at Gamma_dalpha / 4, the second at no scale down to 1/16), the paper's
/// Lyapunov margins with sensing noise, and its robust margin (d_max 1 m/s^2, where the
/// disturbed flights need less thrust than the nominal ones) with sensing noise, and the
/// trajectory margins sampled at 2.5 ms (three RK4 sub-steps per controller sample).
pub fn slow() -> &'static [(&'static str, Design)] {
    static D: OnceLock<Vec<(&'static str, Design)>> = OnceLock::new();
    D.get_or_init(|| {
        let paper = Params::paper();
        let with = |kp: f64, kd: f64, hp: f64, hd: f64, dalpha_deg: f64| {
            let mut p = paper.clone();
            p.gains.kp = kp;
            p.gains.kd = kd;
            p.gains.hp = hp;
            p.gains.hd = hd;
            p.limits.dalpha = dalpha_deg.to_radians();
            p
        };
        let noisy = |mut p: Params| {
            p.noise.sigma_p = 0.002;
            p.noise.sigma_v = 0.002;
            p.noise.sigma_attitude = 0.0005;
            p.noise.sigma_omega = 0.0005;
            p
        };
        let mut slow_step = paper.clone();
        slow_step.erg.erg_step = 0.0025;
        slow_step.erg.dsm = Dsm::Trajectory;
        let mut robust = noisy(paper.clone());
        robust.erg.disturbance_accel_max = 1.0;
        [
            ("slow inner loop", with(0.2, 2.3, 14.5, 4.1, 41.5)),
            ("slower inner loop", with(0.3, 2.7, 12.4, 3.9, 44.2)),
            ("noisy paper", noisy(paper.clone())),
            ("noisy robust", robust),
            ("trajectory at 2.5 ms", slow_step),
        ]
        .into_iter()
        .map(|(n, p)| (n, Design::new(&p).unwrap_or_else(|e| panic!("{n}: {e}"))))
        .collect()
    })
}

pub fn all() -> impl Iterator<Item = &'static (&'static str, Design)> {
    designs().iter().chain(slow())
}

fn sqrt_ct(m: &Matrix2<f64>, c: &Vector2<f64>) -> f64 {
    c.dot(&(m * c)).sqrt()
}

/// Each tightening is the safety factor times the measured excursion, in the units of
/// the threshold it tightens: walls and spheres by 1.5 sqrt(c_W^T P_W^-1 c_W) growth_w
/// [m] (the growth of sqrt(V_W) mapped to a distance), T_max by 1.5 m sqrt(c_T^T P_T^-1
/// c_T) growth_t [N], the robust margin's thrust share m sqrt(c_T^T Q c_T) s_d; the
/// disturbed flights exist exactly with the robust margin, the prediction flights
/// exactly with the trajectory margins, and the noise reserve is added to the
/// trajectory tightening exactly when it is applied.
#[test]
fn each_tightening_is_the_safety_factor_times_its_measured_excursion() {
    for (name, d) in all() {
        let (p, c) = (&d.params, &d.certificate);
        let m = p.vehicle.m;
        let c_t = Vector2::new(p.gains.kp, p.gains.kd);
        let pt_inv = d.p_t.try_inverse().unwrap();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
        assert!(
            close(
                c.position_tightening,
                SAFETY_FACTOR * d.cw_pinv_cw.sqrt() * c.held.growth_w
            ),
            "{name}: position {c:?}"
        );
        assert!(
            close(
                c.thrust_tightening,
                SAFETY_FACTOR * m * sqrt_ct(&pt_inv, &c_t) * c.held.growth_t
            ),
            "{name}: thrust {c:?}"
        );
        match &d.robust {
            Some(r) => {
                assert!(
                    close(c.robust_thrust, m * sqrt_ct(&r.lyap.q, &c_t) * r.level),
                    "{name}"
                );
                assert_eq!(
                    c.disturbed.samples, HELD_SAMPLES as f64,
                    "{name}: the disturbed flights"
                );
                assert!(
                    c.disturbed.growth_w > c.held.growth_w,
                    "{name}: a constant disturbance pushes V_W further: {c:?}"
                );
            }
            None => {
                assert_eq!(c.robust_thrust, 0.0, "{name}");
                assert_eq!(c.disturbed, Held::default(), "{name}: no disturbed flights");
            }
        }
        assert_eq!(c.held.samples, HELD_SAMPLES as f64, "{name}");
        assert!(
            c.held.growth_w >= 0.0 && c.held.growth_t >= 0.0,
            "{name}: the growths are maxima from 0: {c:?}"
        );
        match p.erg.dsm {
            Dsm::Lyapunov => {
                assert_eq!(c.predicted_samples, 0.0, "{name}");
                assert_eq!(c.tightening, Tightening::default(), "{name}");
            }
            Dsm::Trajectory => {
                assert_eq!(c.predicted_samples, PREDICTED_SAMPLES as f64, "{name}");
                let t = c.tightening;
                for (what, v, floor) in [
                    ("thrust", t.thrust, 1e-12 * p.limits.t_max),
                    ("torque", t.torque, 1e-12 * p.limits.tau_max),
                    ("alpha", t.alpha, 1e-12 * p.limits.dalpha),
                    ("position", t.position, 1e-12),
                    ("terminal", t.terminal, 1e-12),
                ] {
                    assert!(
                        v >= floor,
                        "{name}: the {what} tightening {v} is below its rounding {floor}"
                    );
                }
                let n = c.noise;
                if n.applied {
                    assert!(
                        t.thrust >= n.thrust && t.torque >= n.torque && t.alpha >= n.alpha,
                        "{name}: the noise reserve is part of the tightening: {t:?} {n:?}"
                    );
                }
            }
        }
        // the noise reserve is applied exactly when it leaves some of each limit
        let n = c.noise;
        let leaves = n.torque < p.limits.tau_max
            && c.alpha_tightening + n.alpha < p.limits.dalpha
            && p.limits.t_max - c.thrust_tightening - c.robust_thrust - n.thrust > m * p.vehicle.g;
        assert_eq!(n.applied, leaves, "{name}: {n:?}");
    }
    let noisy = &designs()[3].1;
    assert!(
        noisy.certificate.noise.applied && noisy.certificate.noise.thrust > 0.0,
        "{:?}",
        noisy.certificate.noise
    );
    let (traj, noisy) = (
        &designs()[1].1.certificate.tightening,
        &noisy.certificate.tightening,
    );
    assert!(
        noisy.thrust > traj.thrust && noisy.alpha > traj.alpha,
        "{traj:?} {noisy:?}"
    );
}

/// The held-reference flights (`certify::held`) measure how far the true cascade
/// leaves the level sets of (43) from the Lyapunov margins' safe set; the safety
/// factor covers what its 32 flights miss. An independent sample of 64 states on the
/// safe set's boundary (found here by bisection on eq. 56's check, `Governor::new`,
/// with w = 0 held; the strata of certify::held: a half with the attitude near q_C and
/// small rates; and a quarter with the outer error near zero, where the growth of the
/// P-norms is largest) stays within SAFETY_FACTOR times the certificate's growths and
/// ratios, and the certificate is attained: each of its maxima is at most
/// SAFETY_FACTOR times what this sample reaches.
///
/// It found a gap (docs/guarantees.md, "The held flights' sample"): certify::held drew
/// its 32 states by one scale along random directions, which rarely puts the outer
/// error near zero with the inner loop on its boundary, where the growth of the P-norms
/// is largest; the paper's certificate measured no growth while this sample grows
/// sqrt(V_W) by 0.035 and sqrt(V_T) by 0.068. certify::held now has that stratum.
#[test]
fn the_held_measurements_cover_an_independent_sample_within_the_safety_factor() {
    let d0 = &designs()[0].1;
    let mut d = d0.clone();
    d.params.walls.clear();
    d.params.spheres.clear();
    let p = &d.params;
    let (veh, g, lim) = (&p.vehicle, &p.gains, &p.limits);
    let held = d0.certificate.held;
    let mut rng = SplitMix64::new(0x5afe);
    let a = (lim.t_max - veh.m * veh.g) / veh.m;
    let sqrt_v = |m: &Matrix2<f64>, x: &State| {
        (m[(0, 0)] * x.p.norm_squared()
            + 2.0 * m[(0, 1)] * x.p.dot(&x.v)
            + m[(1, 1)] * x.v.norm_squared())
        .sqrt()
    };
    let (mut gw, mut gt, mut alpha, mut torque, mut thrust) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for n in 0..64 {
        // certify::held's strata and, a quarter, the outer error near zero
        let outer = if n % 4 == 2 { 0.02 } else { 1.0 };
        let e = Vector3::from(rng.unit3()) * rng.uniform() * outer;
        let v = Vector3::from(rng.unit3()) * rng.uniform() * outer;
        let axis = Vector3::from(rng.unit3());
        let small = if n % 2 == 1 { 0.02 } else { 1.0 };
        let angle = rng.uniform() * small;
        let om = Vector3::from(rng.unit3()) * rng.uniform() * small;
        let yaw = rng.range(-3.0, 3.0);
        let qt = yaw_quaternion(yaw);
        let state = |s: f64| {
            let mut x = State::at_rest(s * (a / g.kp) * e, yaw);
            x.v = s * (a / g.kd) * v;
            let c = cascade_yaw(veh, g, &x, &Vector3::zeros(), &qt);
            x.q = c.q_c * UnitQuaternion::from_scaled_axis(axis * (s * lim.dalpha * angle));
            x.omega = s * (lim.tau_max / g.hd) * om;
            x
        };
        let inside = |s: f64| Governor::new(&d, &state(s), Some((Vector3::zeros(), yaw))).is_ok();
        let (mut lo, mut hi) = (0.0, 2.0);
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            if inside(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let x0 = state(lo);
        let mut plant = IdealPlant::new(veh, x0, p.erg.erg_step);
        let (w0, t0) = (sqrt_v(&d.p_w, &x0), sqrt_v(&d.p_t, &x0));
        for _ in 0..2000 {
            let x = plant.state();
            let c = cascade_yaw(veh, g, &x, &Vector3::zeros(), &qt);
            gw = gw.max(sqrt_v(&d.p_w, &x) - w0);
            gt = gt.max(sqrt_v(&d.p_t, &x) - t0);
            alpha = alpha.max(error_angle_of(c.q_err.w) / lim.dalpha);
            torque = torque.max(c.torque.norm() / lim.tau_max);
            thrust = thrust.max(c.thrust / lim.t_max);
            plant.advance(
                &Command {
                    thrust: c.thrust.max(0.0),
                    torque: c.torque,
                },
                p.erg.erg_step,
            );
        }
    }
    println!("independent sample: growth_w {gw} growth_t {gt} alpha {alpha} torque {torque} thrust {thrust}; certificate {held:?}");
    let f = SAFETY_FACTOR;
    for (what, sample, cert) in [
        ("growth_w", gw, held.growth_w),
        ("growth_t", gt, held.growth_t),
        ("alpha ratio", alpha, held.alpha_ratio),
        ("torque ratio", torque, held.torque_ratio),
        ("thrust ratio", thrust, held.thrust_ratio),
    ] {
        assert!(
            sample <= f * cert,
            "{what}: the sample reaches {sample}, beyond {f} x the certificate's {cert}"
        );
        assert!(cert <= f * sample, "{what}: the certificate's {cert} is more than {f} x what flights of its kind reach ({sample})");
    }
}
