//! The control layer (Problem 1): outer PD loop with thrust vectoring (eq. 10,
//! App. A), body-frame quaternion PD inner loop (eq. 12-14, E8), and the Lyapunov
//! functions V_Out (eq. 11) and V_In (eq. 15).
//!
//! # Example
//!
//! At hover (w = p, at rest) the cascade asks for T = m g and no torque:
//! ```
//! use uav_erg::{control::cascade, model::State, params::Params};
//! let p = Params::paper();
//! let x = State::at_rest(nalgebra::Vector3::new(1.0, 2.0, -3.0), 0.0);
//! let c = cascade(&p.vehicle, &p.gains, &x, &x.p, 0.0);
//! assert!((c.thrust - p.vehicle.m * p.vehicle.g).abs() < 1e-12);
//! assert!(c.torque.norm() < 1e-12 && c.alpha_err == 0.0);
//! ```

use crate::model::{yaw_quaternion, State};
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use crate::params::{Gains, Vehicle};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// What the cascade computes in one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CascadeOutput {
    /// T = |u| \[N\] (eq. 10, A.1).
    pub thrust: f64,
    /// tau = -hp q~_I - hd omega [N m] (eq. 14).
    pub torque: Vector3<f64>,
    /// The control attitude q_C = q_beta (x) q_theta (App. A).
    pub q_c: UnitQuaternion<f64>,
    /// Body-frame attitude error q~ = q_C^* (x) q with q~_R >= 0 (E8).
    pub q_err: Quaternion<f64>,
    /// alpha~ = 2 acos(q~_R) \[rad\].
    pub alpha_err: f64,
}

/// u = m (kp (p - w) + kd p' + g e3), the thrust vector T R(q_C) e3 (eq. 10).
#[inline]
pub fn thrust_vector(veh: &Vehicle, gains: &Gains, x: &State, w: &Vector3<f64>) -> Vector3<f64> {
    let a = gains.kp * (x.p - w) + gains.kd * x.v;
    veh.m * Vector3::new(a.x, a.y, a.z + veh.g) // + g e3, without the products by e3's zeros
}

/// Thrust vectoring (App. A): T = |u|, q_C = q_beta (x) q_theta, q_beta the minimal
/// rotation from e3 to u/|u| (axis e3 x b3_C, angle atan2(|b_xy|, b_z)).
/// For u = 0 (a commanded free fall) b3_C is undefined; q_beta = identity.
#[inline]
pub fn thrust_vectoring(u: &Vector3<f64>, theta: f64) -> (f64, UnitQuaternion<f64>) {
    thrust_vectoring_yaw(u, &yaw_quaternion(theta))
}

/// [`thrust_vectoring`] with q_theta = [`yaw_quaternion`]`(theta)` given (a caller that
/// holds theta constant over many samples computes it once).
#[inline(always)]
pub fn thrust_vectoring_yaw(
    u: &Vector3<f64>,
    q_theta: &UnitQuaternion<f64>,
) -> (f64, UnitQuaternion<f64>) {
    let (t, q_c, s) = thrust_vectoring_parts(u, q_theta);
    (t, UnitQuaternion::new_unchecked(q_c * s))
}

/// Thrust vectoring with q_C returned as (q, s), q_C = s q: the normalizing factor s
/// (a square root and a division) apart, so that a caller can apply it after its own
/// products with q instead of before them (see [`cascade_yaw`]).
#[inline(always)]
fn thrust_vectoring_parts(
    u: &Vector3<f64>,
    q_theta: &UnitQuaternion<f64>,
) -> (f64, Quaternion<f64>, f64) {
    let t = u.norm();
    if t == 0.0 {
        return (0.0, *q_theta.quaternion(), 1.0);
    }
    let (q_beta, scale) = if u.z > -0.9 * t {
        // b_z > -0.9. The same rotation without trigonometry: the half-way quaternion
        // (1 + e3.b, e3 x b) / sqrt(2 (1 + b_z)) has cos(beta/2) and sin(beta/2) axis;
        // with b = u / t it is (t + u_z, -u_y, u_x, 0) / sqrt(2 t (t + u_z)), no 1/t.
        let tz = t + u.z;
        (
            Quaternion::new(tz, -u.y, u.x, 0.0),
            1.0 / (2.0 * t * tz).sqrt(),
        )
    } else {
        let b = u * (1.0 / t);
        let bxy = (b.x * b.x + b.y * b.y).sqrt();
        let q = if bxy == 0.0 {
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
        (q, 1.0)
    };
    // q_beta (x) q_theta with q_theta = (c, 0, 0, s): the Hamilton product written out
    let (c, s) = (q_theta.w, q_theta.k);
    let q_c = Quaternion::new(
        q_beta.w * c - q_beta.k * s,
        q_beta.i * c + q_beta.j * s,
        q_beta.j * c - q_beta.i * s,
        q_beta.w * s + q_beta.k * c,
    );
    (t, q_c, scale)
}

/// q~ = q_C^* (x) q, sign chosen so that q~_R >= 0 (eq. 12 with E8: body frame).
#[inline]
pub fn attitude_error(q_c: &UnitQuaternion<f64>, q: &UnitQuaternion<f64>) -> Quaternion<f64> {
    attitude_error_scaled(q_c.quaternion(), 1.0, q)
}

/// [`attitude_error`] of q_C = s q_c: s (q_c^* (x) q), the product first.
#[inline(always)]
fn attitude_error_scaled(
    q_c: &Quaternion<f64>,
    s: f64,
    q: &UnitQuaternion<f64>,
) -> Quaternion<f64> {
    let e = (q_c.conjugate() * q.quaternion()) * s;
    if e.w < 0.0 {
        -e
    } else {
        e
    }
}

/// alpha~ = 2 acos(q~_R), for q~_R >= 0 in [0, pi].
#[inline]
pub fn error_angle(q_err: &Quaternion<f64>) -> f64 {
    error_angle_of(q_err.w)
}

/// alpha~ = 2 acos(q~_R) from q~_R alone: decreasing in q~_R, so the largest alpha~ of
/// a flight is that of its smallest q~_R, and alpha~ > a <=> q~_R < cos(a/2).
#[inline]
pub fn error_angle_of(q_r: f64) -> f64 {
    2.0 * acos(q_r.clamp(-1.0, 1.0))
}

/// acos(x) for x in [-1, 1] (NaN outside), the FreeBSD/fdlibm e_acos.c algorithm and
/// coefficients (given by their bits)
/// (error below 1 ulp): a rational approximation on |x| < 1/2 and the half-angle
/// form 2 asin(sqrt((1 - |x|)/2)) beyond; its two polynomials are evaluated in
/// Estrin's form (a dependency chain of three products instead of Horner's six: phi_In
/// is on the governor's per-sample chain). The per-sample path calls it once or twice;
/// the platform's acos spends about four times as many instructions (it rounds
/// correctly). Same function, results equal to the last bit or one ulp apart (tested).
#[inline(always)]
pub fn acos(x: f64) -> f64 {
    const PIO2_HI: f64 = std::f64::consts::FRAC_PI_2;
    const PIO2_LO: f64 = f64::from_bits(0x3c91_a626_3314_5c07); // 6.12323399573676604e-17
    #[inline(always)]
    fn r(z: f64) -> f64 {
        const PS0: f64 = f64::from_bits(0x3fc5_5555_5555_5555); // 1.66666666666666657e-01
        const PS1: f64 = f64::from_bits(0xbfd4_d612_03eb_6f7d); // -3.25565818622400915e-01
        const PS2: f64 = f64::from_bits(0x3fc9_c155_0e88_4455); // 2.01212532134862926e-01
        const PS3: f64 = f64::from_bits(0xbfa4_8228_b568_8f3b); // -4.00555345006794114e-02
        const PS4: f64 = f64::from_bits(0x3f49_efe0_7501_b288); // 7.91534994289814532e-04
        const PS5: f64 = f64::from_bits(0x3f02_3de1_0dfd_f709); // 3.47933107596021168e-05
        const QS1: f64 = f64::from_bits(0xc003_3a27_1c8a_2d4b); // -2.40339491173441422e+00
        const QS2: f64 = f64::from_bits(0x4000_2ae5_9c59_8ac8); // 2.02094576023350569e+00
        const QS3: f64 = f64::from_bits(0xbfe6_066c_1b8d_0159); // -6.88283971605453293e-01
        const QS4: f64 = f64::from_bits(0x3fb3_b8c5_b12e_9282); // 7.70381505559019353e-02
        let (z2, z4) = (z * z, (z * z) * (z * z));
        let p = z * ((PS0 + z * PS1) + z2 * (PS2 + z * PS3) + z4 * (PS4 + z * PS5));
        let q = (1.0 + z * QS1) + z2 * (QS2 + z * QS3) + z4 * QS4;
        p / q
    }
    let ax = x.abs();
    if ax >= 1.0 {
        return if x == 1.0 {
            0.0
        } else if x == -1.0 {
            std::f64::consts::PI
        } else {
            f64::NAN
        };
    }
    if ax < 0.5 {
        if ax <= f64::from_bits(0x3c60_0000_0000_0000) {
            return PIO2_HI + PIO2_LO; // |x| <= 2^-57
        }
        return PIO2_HI - (x - (PIO2_LO - x * r(x * x)));
    }
    if x < 0.0 {
        let z = (1.0 + x) * 0.5;
        let s = z.sqrt();
        let w = r(z) * s - PIO2_LO;
        return 2.0 * (PIO2_HI - (s + w));
    }
    let z = (1.0 - x) * 0.5;
    let s = z.sqrt();
    let df = f64::from_bits(s.to_bits() & 0xffff_ffff_0000_0000);
    let c = (z - df * df) / (s + df);
    let w = r(z) * s + c;
    2.0 * (df + w)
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
    cascade_yaw(veh, gains, x, w, &yaw_quaternion(theta))
}

/// [`cascade`] with q_theta = [`yaw_quaternion`]`(theta)` given.
#[inline(always)]
pub fn cascade_yaw(
    veh: &Vehicle,
    gains: &Gains,
    x: &State,
    w: &Vector3<f64>,
    q_theta: &UnitQuaternion<f64>,
) -> CascadeOutput {
    cascade_of_u(gains, x, &thrust_vector(veh, gains, x, w), q_theta)
}

/// [`cascade_yaw`] with an acceleration `a_ff` fed forward in u of eq. 10:
/// u = m (kp (p - w) + kd p' + g e3 + a_ff) (the disturbance observer's estimate of the
/// external acceleration, `crate::observer`; with a_ff the true disturbance d,
/// p'' = g e3 - u/m + d is the nominal outer loop again).
#[inline(always)]
pub fn cascade_yaw_ff(
    veh: &Vehicle,
    gains: &Gains,
    x: &State,
    w: &Vector3<f64>,
    q_theta: &UnitQuaternion<f64>,
    a_ff: &Vector3<f64>,
) -> CascadeOutput {
    let u = thrust_vector(veh, gains, x, w) + veh.m * a_ff;
    cascade_of_u(gains, x, &u, q_theta)
}

/// Thrust vectoring and the inner loop for the thrust vector u.
#[inline(always)]
fn cascade_of_u(
    gains: &Gains,
    x: &State,
    u: &Vector3<f64>,
    q_theta: &UnitQuaternion<f64>,
) -> CascadeOutput {
    let (thrust, q_c, s) = thrust_vectoring_parts(u, q_theta);
    // q~ with q_C's normalization applied after the products (a shorter dependency chain)
    let q_err = attitude_error_scaled(&q_c, s, &x.q);
    let q_c = UnitQuaternion::new_unchecked(q_c * s);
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
    use crate::model::{rotation, E3};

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

    // acos against the platform's: tests/safety_logic.rs, `cascade_laws` (the target
    // scripts/mutants.sh runs against every mutant of this file)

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
