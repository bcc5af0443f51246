//! One test per erratum of SPEC section 7 (E1-E9): each would fail if the paper's
//! printed form were used, or if our correction were wrong.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector2, Vector3};
use uav_erg::control::{attitude_error, attitude_pd};
use uav_erg::design::{lmi, outer, Design};
use uav_erg::erg::{gamma_obs, gamma_wall, rho_w};
use uav_erg::model::{rotation, E3};
use uav_erg::params::{Gains, Params, Sphere, Wall};
use uav_erg::rng::SplitMix64;

fn paper() -> (Gains, f64, f64) {
    let p = Params::paper();
    let (eps, _) = outer::best_epsilon(p.gains.kp, p.gains.kd);
    (p.gains, eps, p.vehicle.g)
}

/// V_Out' along (B.1) for a given attitude error rotation R (world frame) and constant w.
fn v_out_dot(
    g: &Gains,
    eps: f64,
    grav: f64,
    r: &nalgebra::Matrix3<f64>,
    e: &Vector3<f64>,
    v: &Vector3<f64>,
) -> f64 {
    let (kp, kd) = (g.kp, g.kd);
    let acc = -kp * (r * e) - kd * (r * v) + grav * (Matrix3::identity() - r) * E3; // (B.1)
    (kp + eps * kd * kd) * e.dot(v) + eps * kd * (v.norm_squared() + e.dot(&acc)) + v.dot(&acc)
}

fn random_rotation(rng: &mut SplitMix64, max_angle: f64) -> (f64, Matrix3<f64>) {
    let a = max_angle * rng.uniform();
    let q = UnitQuaternion::from_axis_angle(
        &nalgebra::Unit::new_normalize(Vector3::from(rng.unit3())),
        a,
    );
    (a, q.to_rotation_matrix().into_inner())
}

fn bound(q: &nalgebra::Matrix2<f64>, d: f64, eps: f64, kd: f64, e: f64, v: f64) -> f64 {
    let z = Vector2::new(e, v);
    -z.dot(&(q * z)) + z.dot(&Vector2::new(eps * kd, 1.0)) * d
}

#[test]
fn e1_paper_bound_fails_corrected_bound_holds() {
    let (g, eps, grav) = paper();
    let mut rng = SplitMix64::new(11);
    let max_angle = 35f64.to_radians();
    let (mut paper_fails, mut corrected_fails, n) = (0u32, 0u32, 200_000);
    let mut worst = f64::NEG_INFINITY;
    for _ in 0..n {
        let (a, r) = random_rotation(&mut rng, max_angle);
        let e = Vector3::from(rng.unit3()) * rng.range(0.0, 5.0);
        let v = Vector3::from(rng.unit3()) * rng.range(0.0, 5.0);
        let actual = v_out_dot(&g, eps, grav, &r, &e, &v);
        // both bounds are evaluated at the sample's own angle (they grow with it)
        let bp = bound(
            &outer::q_out_paper(g.kp, g.kd, eps, a),
            outer::d_paper(grav, a),
            eps,
            g.kd,
            e.norm(),
            v.norm(),
        );
        let bc = bound(
            &outer::q_out(g.kp, g.kd, eps, a),
            outer::d_bound(grav, a),
            eps,
            g.kd,
            e.norm(),
            v.norm(),
        );
        paper_fails += u32::from(actual > bp + 1e-9);
        corrected_fails += u32::from(actual > bc + 1e-9);
        worst = worst.max(actual - bc);
    }
    eprintln!("E1: paper bound exceeded in {paper_fails}/{n} samples; corrected in {corrected_fails} (worst excess {worst:e})");
    assert!(
        paper_fails > n / 100,
        "the printed bound should fail often, failed {paper_fails}"
    );
    assert_eq!(corrected_fails, 0);
}

#[test]
fn e2_a_matrix_signs_make_it_hurwitz() {
    let (g, _, _) = paper();
    for a in [0.0, 0.3, 35f64.to_radians()] {
        let m = lmi::a_matrix(g.kp, g.kd, a);
        // 2x2 Hurwitz iff trace < 0 and det > 0
        assert!(m.trace() < 0.0 && m.determinant() > 0.0);
        let printed = nalgebra::Matrix2::new(0.0, 1.0, g.kp * a.cos(), g.kd * a.cos());
        assert!(
            !(printed.trace() < 0.0 && printed.determinant() > 0.0),
            "the printed A is not Hurwitz"
        );
    }
}

#[test]
fn e3_true_torque_norm_has_the_cross_term() {
    let (g, _, _) = paper();
    let mut rng = SplitMix64::new(3);
    let mut max_gap: f64 = 0.0;
    for _ in 0..1000 {
        let qi = Vector3::from(rng.unit3()) * rng.range(0.0, 0.5);
        let q = Quaternion::from_parts((1.0 - qi.norm_squared()).sqrt(), qi);
        let w = Vector3::from(rng.unit3()) * rng.range(0.0, 2.0);
        let tau = attitude_pd(&g, &q, &w);
        let printed = g.hp * g.hp * qi.norm_squared() + g.hd * g.hd * w.norm_squared();
        let cross = 2.0 * g.hp * g.hd * qi.dot(&w);
        assert!((tau.norm_squared() - (printed + cross)).abs() < 1e-9);
        max_gap = max_gap.max((tau.norm_squared() - printed).abs());
    }
    assert!(
        max_gap > 1.0,
        "the printed c(q, w) differs from |tau|^2 by the cross term"
    );
}

#[test]
fn e4_product_of_negative_factors_gives_no_margin() {
    // A state beyond both Gamma_dalpha and Delta-alpha: both factors of eq. 33 negative.
    let params = Params::paper();
    let d = Design::new(&params).unwrap();
    let mut x = uav_erg::model::State::at_rest(Vector3::zeros(), 0.0);
    x.v = Vector3::new(0.0, 40.0, 0.0); // V_Out >> Gamma_dalpha
    x.q = UnitQuaternion::from_euler_angles(1.2, 0.0, 0.0); // far beyond Delta-alpha
    let gov = uav_erg::erg::Governor::at(Vector3::zeros(), 0.0);
    let mut g2 = gov;
    let out = g2.step(&d, &x, &uav_erg::erg::Reference::new([0.0, 80.0, 0.0], 0.0));
    assert!(out.lyapunov.v_out > d.gamma_dalpha && out.lyapunov.phi_in > params.limits.dalpha);
    assert_eq!(out.delta_w, 0.0);
    assert_eq!(out.delta_theta, 0.0);
    assert_eq!(g2.w, gov.w, "w must not move with no margin");
}

#[test]
fn e5_e9_thresholds_use_p_w_and_vanish_outside() {
    let d = Design::new(&Params::paper()).unwrap();
    let s = Sphere {
        center: Vector3::new(0.0, 23.0, 0.0),
        radius: 8.0,
    };
    let w_out = Vector3::new(0.0, 10.0, 0.0);
    // E5: built from P_W: (|w - p0| - R)^2 / (c_W^T P_W^-1 c_W)
    let expect = (13.0f64 - 8.0).powi(2) / d.p_w.try_inverse().unwrap()[(0, 0)];
    assert!((gamma_obs(&d, &s, &w_out) - expect).abs() < 1e-9);
    // E9: zero inside the sphere, and behind a wall
    assert_eq!(gamma_obs(&d, &s, &Vector3::new(0.0, 20.0, 0.0)), 0.0);
    let wall = Wall {
        c: Vector3::x(),
        d: 0.0,
    };
    assert_eq!(gamma_wall(&d, &wall, &Vector3::new(-3.0, 0.0, 0.0)), 0.0);
    assert!(gamma_wall(&d, &wall, &Vector3::new(3.0, 0.0, 0.0)) > 0.0);
}

#[test]
fn e6_sphere_repulsion_points_away() {
    let mut p = Params::paper();
    p.walls.clear();
    p.erg.circulation_a = 1.0;
    let d = Design::new(&p).unwrap();
    // w just outside the sphere's surface on the -y side, goal at w itself (no attraction)
    let s = d.params.spheres[0];
    let w = s.center - Vector3::new(0.3, s.radius + 0.5 * d.params.erg.delta, 0.0);
    let field = rho_w(&d, &w, &w);
    let away = (w - s.center).normalize();
    assert!(
        field.dot(&away) > 0.0,
        "radial part must point away from the centre"
    );
}

#[test]
fn e7_eq19_sign() {
    let (g, eps, _) = paper();
    let b19 = outer::eq19_paper_bound(g.kp, g.kd, eps).expect("(19) with '-' has a real value");
    assert!(b19 > 0.0 && b19 < std::f64::consts::FRAC_PI_2);
    // the appendix's "b + sqrt(b^2 + ac)" over a exceeds 1: no angle
    let a = (g.kp - eps * g.kd * g.kd).powi(2);
    let b = g.kp * g.kp + 2.0 * eps * g.kp * g.kd * g.kd * (1.0 - eps) + eps * eps * g.kd.powi(4);
    let c = (g.kp + eps * g.kd * g.kd).powi(2);
    assert!((b + (b * b + a * c).sqrt()) / a > 1.0);
}

#[test]
fn e8_body_frame_error_kinematics() {
    // With q_C constant, q~ = q_C^* q obeys q~' = 1/2 q~ (x) (0, omega) with BODY omega;
    // the world-frame q q_C^* does not.
    let qc = UnitQuaternion::from_euler_angles(0.2, -0.1, 0.7);
    let q = UnitQuaternion::from_euler_angles(0.3, 0.1, 0.4);
    let w = Vector3::new(0.5, -1.0, 2.0);
    let h = 1e-6;
    let qdot = q.quaternion() * Quaternion::from_imag(w) * 0.5;
    let q1 = UnitQuaternion::from_quaternion(q.quaternion() + qdot * h);
    let body = (attitude_error(&qc, &q1) - attitude_error(&qc, &q)) / h;
    let e = attitude_error(&qc, &q);
    let predicted = e * Quaternion::from_imag(w) * 0.5;
    assert!(
        (body - predicted).norm() < 1e-5,
        "{body:?} vs {predicted:?}"
    );
    let world = |q: &UnitQuaternion<f64>| q.quaternion() * qc.quaternion().conjugate();
    let wdot = (world(&q1) - world(&q)) / h;
    let wpred = world(&q) * Quaternion::from_imag(w) * 0.5;
    assert!((wdot - wpred).norm() > 1e-2);
    // R(q~) is the rotation of q~ (eq. 1)
    assert!(
        (rotation(&e)
            - UnitQuaternion::new_normalize(e)
                .to_rotation_matrix()
                .into_inner())
        .norm()
            < 1e-12
    );
}
