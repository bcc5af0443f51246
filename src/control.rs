//! The control layer (Problem 1): outer PD loop with thrust vectoring (eq. 10,
//! App. A), body-frame quaternion PD inner loop (eq. 12-14, E8), and the Lyapunov
//! functions V_Out (eq. 11) and V_In (eq. 15).

use crate::model::{yaw_quaternion, State, E3};
use crate::params::{Gains, Vehicle};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// What the cascade computes in one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CascadeOutput {
    /// T = |u| [N] (eq. 10, A.1).
    pub thrust: f64,
    /// tau = -hp q~_I - hd omega [N m] (eq. 14).
    pub torque: Vector3<f64>,
    /// The control attitude q_C = q_beta (x) q_theta (App. A).
    pub q_c: UnitQuaternion<f64>,
    /// Body-frame attitude error q~ = q_C^* (x) q with q~_R >= 0 (E8).
    pub q_err: Quaternion<f64>,
    /// alpha~ = 2 acos(q~_R) [rad].
    pub alpha_err: f64,
}

/// u = m (kp (p - w) + kd p' + g e3), the thrust vector T R(q_C) e3 (eq. 10).
#[inline]
pub fn thrust_vector(veh: &Vehicle, gains: &Gains, x: &State, w: &Vector3<f64>) -> Vector3<f64> {
    veh.m * (gains.kp * (x.p - w) + gains.kd * x.v + veh.g * E3)
}

/// Thrust vectoring (App. A): T = |u|, q_C = q_beta (x) q_theta, q_beta the minimal
/// rotation from e3 to u/|u| (axis e3 x b3_C, angle atan2(|b_xy|, b_z)).
/// For u = 0 (a commanded free fall) b3_C is undefined; q_beta = identity.
#[inline]
pub fn thrust_vectoring(u: &Vector3<f64>, theta: f64) -> (f64, UnitQuaternion<f64>) {
    let t = u.norm();
    let q_theta = yaw_quaternion(theta);
    if t == 0.0 {
        return (0.0, q_theta);
    }
    let b = u / t;
    let bxy = (b.x * b.x + b.y * b.y).sqrt();
    let q_beta = if b.z > -0.9 {
        // The same rotation without trigonometry: the half-way quaternion
        // (1 + e3.b, e3 x b) / sqrt(2 (1 + b_z)) has cos(beta/2) and sin(beta/2) axis.
        let h = Quaternion::new(1.0 + b.z, -b.y, b.x, 0.0);
        h / (2.0 * (1.0 + b.z)).sqrt()
    } else if bxy == 0.0 {
        if b.z >= 0.0 {
            Quaternion::identity()
        } else {
            // b3_C = -e3: half turn about x (any horizontal axis; x is our choice).
            Quaternion::new(0.0, 1.0, 0.0, 0.0)
        }
    } else {
        let beta = bxy.atan2(b.z);
        let (s, c) = (0.5 * beta).sin_cos();
        // axis e3 x b / |e3 x b| = (-b_y, b_x, 0) / |b_xy|
        Quaternion::new(c, -s * b.y / bxy, s * b.x / bxy, 0.0)
    };
    (
        t,
        UnitQuaternion::new_unchecked(q_beta * q_theta.into_inner()),
    )
}

/// q~ = q_C^* (x) q, sign chosen so that q~_R >= 0 (eq. 12 with E8: body frame).
#[inline]
pub fn attitude_error(q_c: &UnitQuaternion<f64>, q: &UnitQuaternion<f64>) -> Quaternion<f64> {
    let e = q_c.quaternion().conjugate() * q.quaternion();
    if e.w < 0.0 {
        -e
    } else {
        e
    }
}

/// alpha~ = 2 acos(q~_R), for q~_R >= 0 in [0, pi].
#[inline]
pub fn error_angle(q_err: &Quaternion<f64>) -> f64 {
    2.0 * q_err.w.clamp(-1.0, 1.0).acos()
}

/// tau = -hp q~_I - hd omega (eq. 14).
#[inline]
pub fn attitude_pd(gains: &Gains, q_err: &Quaternion<f64>, omega: &Vector3<f64>) -> Vector3<f64> {
    -gains.hp * q_err.imag() - gains.hd * omega
}

/// The cascade u = h(x, w, theta) of eq. 6.
#[inline]
pub fn cascade(
    veh: &Vehicle,
    gains: &Gains,
    x: &State,
    w: &Vector3<f64>,
    theta: f64,
) -> CascadeOutput {
    let u = thrust_vector(veh, gains, x, w);
    let (thrust, q_c) = thrust_vectoring(&u, theta);
    let q_err = attitude_error(&q_c, &x.q);
    CascadeOutput {
        thrust,
        torque: attitude_pd(gains, &q_err, &x.omega),
        q_c,
        q_err,
        alpha_err: error_angle(&q_err),
    }
}

/// V_Out = 1/2 [e; v]^T [[(kp + eps kd^2) I, eps kd I], [eps kd I, I]] [e; v] (eq. 11), e = p - w.
#[inline]
pub fn v_out(gains: &Gains, eps: f64, e: &Vector3<f64>, v: &Vector3<f64>) -> f64 {
    let (kp, kd) = (gains.kp, gains.kd);
    0.5 * ((kp + eps * kd * kd) * e.norm_squared() + 2.0 * eps * kd * e.dot(v) + v.norm_squared())
}

/// V_In = 2 hp (1 - q~_R) + 1/2 [q~_I; w]^T [[4 eta hd I, 2 eta J], [2 eta J, J]] [q~_I; w] (eq. 15).
#[inline]
pub fn v_in(
    gains: &Gains,
    eta: f64,
    j: &Matrix3<f64>,
    q_err: &Quaternion<f64>,
    omega: &Vector3<f64>,
) -> f64 {
    let qi = q_err.imag();
    let jw = j * omega;
    2.0 * gains.hp * (1.0 - q_err.w)
        + 2.0 * eta * gains.hd * qi.norm_squared()
        + 2.0 * eta * qi.dot(&jw)
        + 0.5 * omega.dot(&jw)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::rotation;

    #[test]
    fn thrust_vectoring_aligns_b3_with_u_and_keeps_yaw() {
        let mut rng = crate::rng::SplitMix64::new(7);
        for _ in 0..1000 {
            let u = Vector3::from(rng.unit3()) * rng.range(0.1, 50.0);
            let theta = rng.range(-std::f64::consts::PI, std::f64::consts::PI);
            let (t, qc) = thrust_vectoring(&u, theta);
            let b3 = rotation(qc.quaternion()) * E3;
            assert!((t - u.norm()).abs() < 1e-12);
            assert!((b3 - u / t).norm() < 1e-12, "{b3} vs {}", u / t);
        }
        // level: q_C is the pure yaw
        let (_, qc) = thrust_vectoring(&Vector3::new(0.0, 0.0, 19.62), 0.7);
        assert!((crate::model::yaw_of(&qc) - 0.7).abs() < 1e-12);
    }

    #[test]
    fn attitude_error_is_body_frame_and_short() {
        let qc = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        let q = UnitQuaternion::from_euler_angles(0.15, 0.1, 0.5);
        let e = attitude_error(&qc, &q);
        // q = q_C (x) q~  (body-frame error)
        assert!(
            ((qc.quaternion() * e) - q.quaternion()).norm() < 1e-12
                || ((qc.quaternion() * e) + q.quaternion()).norm() < 1e-12
        );
        assert!(e.w >= 0.0);
        let neg = UnitQuaternion::new_unchecked(-q.into_inner());
        assert_eq!(attitude_error(&qc, &neg), e);
    }
}
