//! Sampling tests of the paper's Lyapunov results: Prop. 1, Prop. 2, Lemma 5, Lemma 1
//! (Gamma_tau), Lemma 2 (chi_Out, with the corrected bound), and eq. 19's admissible set.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use uav_erg::control::{attitude_pd, error_angle, v_in, v_out};
use uav_erg::design::inner::{self, phi_in, torque_norm_rate, BoundaryPoint};
use uav_erg::design::{outer, Design};
use uav_erg::model::E3;
use uav_erg::params::{Gains, Params};
use uav_erg::rng::SplitMix64;

fn random_error(rng: &mut SplitMix64, max_angle: f64) -> Quaternion<f64> {
    let a = max_angle * rng.uniform();
    let axis = Vector3::from(rng.unit3());
    Quaternion::from_parts((0.5 * a).cos(), axis * (0.5 * a).sin())
}

/// V_In' along (13)-(14) with q_C constant.
fn v_in_dot(g: &Gains, eta: f64, j: &Matrix3<f64>, q: &Quaternion<f64>, w: &Vector3<f64>) -> f64 {
    let j_inv = j.try_inverse().unwrap();
    let tau = attitude_pd(g, q, w);
    let qi = q.imag();
    let qr_dot = -0.5 * qi.dot(w);
    let qi_dot = 0.5 * (q.w * w + qi.cross(w));
    let w_dot = j_inv * (tau - w.cross(&(j * w)));
    -2.0 * g.hp * qr_dot
        + 4.0 * eta * g.hd * qi.dot(&qi_dot)
        + 2.0 * eta * (qi_dot.dot(&(j * w)) + qi.dot(&(j * w_dot)))
        + w.dot(&(j * w_dot))
}

#[test]
fn prop1_v_out_decreases_with_perfect_attitude() {
    let p = Params::paper();
    let mut rng = SplitMix64::new(1);
    for eps in [0.05, 0.3124, 0.9] {
        for _ in 0..20_000 {
            let e = Vector3::from(rng.unit3()) * rng.range(1e-3, 50.0);
            let v = Vector3::from(rng.unit3()) * rng.range(0.0, 20.0);
            let (kp, kd) = (p.gains.kp, p.gains.kd);
            let acc = -kp * e - kd * v;
            let vd = (kp + eps * kd * kd) * e.dot(&v)
                + eps * kd * (v.norm_squared() + e.dot(&acc))
                + v.dot(&acc);
            let claimed = -(eps * kp * kd * e.norm_squared() + (1.0 - eps) * kd * v.norm_squared());
            assert!((vd - claimed).abs() < 1e-9 * (1.0 + claimed.abs()));
            assert!(vd < 0.0);
            assert!(v_out(&p.gains, eps, &e, &v) > 0.0);
        }
    }
}

#[test]
fn prop2_v_in_decreases_for_eta_below_eta_bar() {
    let p = Params::paper();
    let j = p.vehicle.j;
    let eta_bar = inner::eta_bar(&p.gains, &j);
    let mut rng = SplitMix64::new(2);
    for frac in [0.1, 0.5, 0.9, 0.999] {
        let eta = frac * eta_bar;
        for _ in 0..50_000 {
            let q = random_error(&mut rng, std::f64::consts::PI);
            let w = Vector3::from(rng.unit3()) * rng.range(0.0, 10.0) * rng.uniform();
            if q.imag().norm() + w.norm() < 1e-9 {
                continue;
            }
            let vd = v_in_dot(&p.gains, eta, &j, &q, &w);
            assert!(
                vd < 0.0,
                "V_In' = {vd} >= 0 at eta = {eta}, q = {q:?}, w = {w}"
            );
            assert!(v_in(&p.gains, eta, &j, &q, &w) > 0.0);
        }
    }
}

#[test]
fn e10_printed_eta_bar_is_too_large() {
    // Between the corrected and the printed eta_bar, V_In' > 0 somewhere.
    let p = Params::paper();
    let j = p.vehicle.j;
    let (lo, hi) = (
        inner::eta_bar(&p.gains, &j),
        inner::eta_bar_paper(&p.gains, &j),
    );
    assert!(hi > lo * 1.5, "printed {hi} vs corrected {lo}");
    let eta = 0.5 * (lo + hi);
    let mut rng = SplitMix64::new(10);
    let found = (0..200_000).any(|_| {
        let q = random_error(&mut rng, std::f64::consts::PI);
        let w = Vector3::from(rng.unit3()) * rng.range(0.0, 10.0) * rng.uniform();
        v_in_dot(&p.gains, eta, &j, &q, &w) > 0.0
    });
    assert!(
        found,
        "expected V_In' > 0 for eta = {eta} above the corrected eta_bar"
    );
}

#[test]
fn lemma5_phi_in_bounds_the_attitude_error() {
    let p = Params::paper();
    let j = p.vehicle.j;
    let d = Design::new(&p).unwrap();
    let mut rng = SplitMix64::new(5);
    let mut tightest = f64::INFINITY;
    for _ in 0..200_000 {
        let q = random_error(&mut rng, std::f64::consts::PI);
        let w = Vector3::from(rng.unit3()) * rng.range(0.0, 5.0) * rng.uniform().powi(2);
        let v = v_in(&p.gains, d.eta, &j, &q, &w);
        let bound = phi_in(v, d.phi_in_gain);
        let a = error_angle(&q);
        assert!(a <= bound + 1e-9, "alpha = {a} > phi_In = {bound}");
        tightest = tightest.min(bound - a);
    }
    assert!(
        tightest < 1e-2,
        "the bound should be nearly tight somewhere ({tightest})"
    );
}

#[test]
fn lemma1_no_boundary_point_below_gamma_tau_points_outward() {
    // Independent of the design's search: another generator, uniform angles, 2M points.
    let p = Params::paper();
    let j = p.vehicle.j;
    let j_inv = j.try_inverse().unwrap();
    let d = Design::new(&p).unwrap();
    let mut rng = SplitMix64::new(0xDEAD_BEEF);
    let mut outward_below = 0;
    let mut checked = 0;
    for _ in 0..2_000_000 {
        let ang = std::f64::consts::PI * rng.uniform();
        let rv = Vector3::from(rng.unit3()) * ang;
        let u = Vector3::from(rng.unit3());
        let b = BoundaryPoint::new(&p.gains, p.limits.tau_max, &rv, &u);
        assert!(
            (attitude_pd(&p.gains, &b.q_err, &b.omega).norm() - p.limits.tau_max).abs() < 1e-12
        );
        let v = v_in(&p.gains, d.eta, &j, &b.q_err, &b.omega);
        if v < d.gamma_tau {
            checked += 1;
            if torque_norm_rate(&p.gains, &j, &j_inv, &b.q_err, &b.omega) >= 0.0 {
                outward_below += 1;
            }
        }
        // the level-set bound is below every boundary point
        assert!(v >= d.gamma_tau_level * (1.0 - 1e-9));
    }
    assert!(checked > 0);
    assert_eq!(outward_below, 0, "Gamma_tau = {} is too large", d.gamma_tau);
}

#[test]
fn lemma1_gamma_tau_search_finds_outward_points_when_they_exist() {
    // With a slow attitude loop (small hd) the boundary does have outward points:
    // the search must return a finite Gamma_tau, and sampling must agree with it.
    let mut p = Params::paper();
    p.gains.hd = 0.3;
    p.gains.hp = 2.0;
    let j = p.vehicle.j;
    let j_inv = j.try_inverse().unwrap();
    let eta = inner::choose_eta(&p.gains, &j);
    let gt = inner::gamma_tau(&p.gains, eta, &j, p.limits.tau_max);
    assert!(gt.gamma_tau.is_finite(), "expected outward boundary points");
    let mut rng = SplitMix64::new(99);
    let mut min_outward = f64::INFINITY;
    for _ in 0..1_000_000 {
        let rv = Vector3::from(rng.unit3()) * std::f64::consts::PI * rng.uniform();
        let u = Vector3::from(rng.unit3());
        let b = BoundaryPoint::new(&p.gains, p.limits.tau_max, &rv, &u);
        if torque_norm_rate(&p.gains, &j, &j_inv, &b.q_err, &b.omega) >= 0.0 {
            min_outward = min_outward.min(v_in(&p.gains, eta, &j, &b.q_err, &b.omega));
        }
    }
    assert!(
        min_outward >= gt.gamma_tau * (1.0 - 1e-6),
        "sampled {min_outward} < Gamma_tau {}",
        gt.gamma_tau
    );
    assert!(
        min_outward <= gt.gamma_tau * 1.5,
        "search is far from the sampled minimum: {min_outward} vs {}",
        gt.gamma_tau
    );
}

#[test]
fn lemma2_v_out_decreases_beyond_chi_out() {
    // Along (B.1) with attitude error <= a, V_Out >= chi_Out(a) implies V_Out' <= 0.
    let p = Params::paper();
    let d = Design::new(&p).unwrap();
    let (kp, kd, eps, g) = (p.gains.kp, p.gains.kd, d.epsilon, p.vehicle.g);
    let mut rng = SplitMix64::new(8);
    let mut hits = 0;
    for &(a, chi) in d.chi_table.iter().skip(1) {
        for _ in 0..20_000 {
            let ang = a * rng.uniform();
            let rot = UnitQuaternion::from_axis_angle(
                &nalgebra::Unit::new_normalize(Vector3::from(rng.unit3())),
                ang,
            )
            .to_rotation_matrix()
            .into_inner();
            let e = Vector3::from(rng.unit3()) * rng.range(0.0, 3.0 * chi.sqrt());
            let v = Vector3::from(rng.unit3()) * rng.range(0.0, 3.0 * chi.sqrt());
            if v_out(&p.gains, eps, &e, &v) < chi {
                continue;
            }
            hits += 1;
            let acc = -kp * (rot * e) - kd * (rot * v) + g * (Matrix3::identity() - rot) * E3;
            let vd = (kp + eps * kd * kd) * e.dot(&v)
                + eps * kd * (v.norm_squared() + e.dot(&acc))
                + v.dot(&acc);
            assert!(
                vd <= 1e-9,
                "V_Out' = {vd} > 0 beyond chi_Out({:.2} deg) = {chi}",
                a.to_degrees()
            );
        }
    }
    assert!(hits > 100_000);
    // chi_Out is increasing in the attitude error
    assert!(d.chi_table.windows(2).all(|w| w[1].1 >= w[0].1));
}

#[test]
fn eq19_corrected_admissible_set() {
    let p = Params::paper();
    let (kp, kd) = (p.gains.kp, p.gains.kd);
    let (eps, amax) = outer::best_epsilon(kp, kd);
    let mut rng = SplitMix64::new(4);
    for _ in 0..10_000 {
        let a = amax * rng.uniform();
        let q = outer::q_out(kp, kd, eps, a);
        assert!(q[(0, 0)] > 0.0 && q.determinant() > 0.0 && a.cos() > eps);
    }
    let q = outer::q_out(kp, kd, eps, amax + 1e-6);
    assert!(!(q[(0, 0)] > 0.0 && q.determinant() > 0.0 && (amax + 1e-6).cos() > eps));
    // no other epsilon on a fine grid does better
    for i in 1..1000 {
        assert!(outer::dalpha_max(kp, kd, i as f64 / 1000.0) <= amax + 1e-9);
    }
}
