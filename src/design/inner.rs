//! Inner-loop offline design: eta_bar (Prop. 2), eta, phi_In (eq. 20) and Gamma_tau
//! (eq. 35, Lemma 1, with the true torque norm of E3).
//!
//! # Example
//!
//! phi_In (eq. 20) is 0 at V_In = 0 and grows with V_In up to pi:
//! ```
//! use uav_erg::design::inner::phi_in;
//! let k = 59.0;
//! assert_eq!(phi_in(0.0, k), 0.0);
//! assert!(phi_in(1.0, k) > 0.0 && phi_in(1.0, k) < phi_in(2.0, k));
//! assert_eq!(phi_in(1e9, k), std::f64::consts::PI);
//! ```

use crate::control::{attitude_pd, v_in};
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use crate::params::Gains;
use crate::rng::SplitMix64;
use nalgebra::{Matrix3, Quaternion, SymmetricEigen, Vector3};

/// Smallest and largest eigenvalue of J.
pub fn eig_extremes(j: &Matrix3<f64>) -> (f64, f64) {
    let e = SymmetricEigen::new(*j).eigenvalues;
    (e.min(), e.max())
}

/// mu(J) = l3 cos atan(dl/l3) + dl sin atan(dl/l3), dl = l3 - l1 (Prop. 2).
pub fn mu_j(j: &Matrix3<f64>) -> f64 {
    let (l1, l3) = eig_extremes(j);
    let dl = l3 - l1;
    let t = (dl / l3).atan();
    l3 * t.cos() + dl * t.sin()
}

/// eta_bar = min{hd / (mu(J) + hd^2 / (2 hp)), hd / l3} (Prop. 2, corrected).
///
/// Erratum found here (E10): the printed hd / (mu(J) + hd / (2 hp)) drops a square.
/// Q_In-bar of eq. 17 is positive definite iff 2 eta hp (hd - eta mu) > (eta hd)^2, i.e.
/// eta < hd / (mu + hd^2 / (2 hp)). With the paper's gains the printed bound is 36.9
/// and the true one 11.3; `tests/lyapunov.rs` samples V_In' > 0 between the two.
pub fn eta_bar(gains: &Gains, j: &Matrix3<f64>) -> f64 {
    let (_, l3) = eig_extremes(j);
    (gains.hd / (mu_j(j) + gains.hd * gains.hd / (2.0 * gains.hp))).min(gains.hd / l3)
}

/// eta_bar as printed in Prop. 2 (wrong, E10): min{hd / (mu(J) + hd / (2 hp)), hd / l3}.
pub fn eta_bar_paper(gains: &Gains, j: &Matrix3<f64>) -> f64 {
    let (_, l3) = eig_extremes(j);
    (gains.hd / (mu_j(j) + gains.hd / (2.0 * gains.hp))).min(gains.hd / l3)
}

/// Automatic eta: the value that maximizes the denominator of phi_In,
/// hp + eta (hd - eta l3), i.e. eta = hd / (2 l3), kept at most 0.9 eta_bar so that
/// Prop. 2 holds with margin. A larger denominator makes phi_In (eq. 20) tighter.
pub fn choose_eta(gains: &Gains, j: &Matrix3<f64>) -> f64 {
    let (_, l3) = eig_extremes(j);
    (gains.hd / (2.0 * l3)).min(0.9 * eta_bar(gains, j))
}

/// The denominator of eq. 20 over 2: K = hp + eta (hd - eta l3).
pub fn phi_in_gain(gains: &Gains, eta: f64, j: &Matrix3<f64>) -> f64 {
    let (_, l3) = eig_extremes(j);
    gains.hp + eta * (gains.hd - eta * l3)
}

/// phi_In(V_In) = 2 acos(1 - V_In / (2 K)) clamped to [0, pi] (eq. 20, Lemma 5).
#[inline]
pub fn phi_in(v_in: f64, k: f64) -> f64 {
    // (times 1/(2K), not over 2K: K is constant, so the division leaves the control loop)
    let x = (1.0 - v_in * (0.5 / k)).clamp(-1.0, 1.0);
    (2.0 * crate::control::acos(x)).min(std::f64::consts::PI)
}

/// A point of the torque-constraint boundary |tau| = tau_max, parametrized by the
/// attitude error q~ (q~_R >= 0) and the torque direction u: omega = -(tau_max u + hp q~_I)/hd.
#[derive(Debug, Clone, Copy)]
pub struct BoundaryPoint {
    pub q_err: Quaternion<f64>,
    pub omega: Vector3<f64>,
}

impl BoundaryPoint {
    /// From a rotation vector (|rv| <= pi) and a torque direction.
    pub fn new(gains: &Gains, tau_max: f64, rv: &Vector3<f64>, u: &Vector3<f64>) -> Self {
        let ang = rv.norm().min(std::f64::consts::PI);
        let axis = if ang > 0.0 {
            rv / rv.norm()
        } else {
            Vector3::x()
        };
        let (s, c) = (0.5 * ang).sin_cos();
        let q_err = Quaternion::from_parts(c, axis * s);
        let un = u.normalize();
        let omega = -(tau_max * un + gains.hp * q_err.imag()) / gains.hd;
        BoundaryPoint { q_err, omega }
    }
}

/// d/dt |tau|^2 / 2 = tau^T tau' along the closed inner loop (13)-(14) with q_C constant:
/// positive means the trajectory leaves {|tau| <= tau_max} (the constraint of eq. 35).
pub fn torque_norm_rate(
    gains: &Gains,
    j: &Matrix3<f64>,
    j_inv: &Matrix3<f64>,
    q: &Quaternion<f64>,
    w: &Vector3<f64>,
) -> f64 {
    let tau = attitude_pd(gains, q, w);
    let qi = q.imag();
    let qi_dot = 0.5 * (q.w * w + qi.cross(w));
    let w_dot = j_inv * (tau - w.cross(&(j * w)));
    let tau_dot = -gains.hp * qi_dot - gains.hd * w_dot;
    tau.dot(&tau_dot)
}

/// Result of the Gamma_tau search.
#[derive(Debug, Clone, Copy)]
pub struct GammaTau {
    /// Gamma_tau: min V_In over boundary points where the flow points outward (eq. 35).
    pub gamma_tau: f64,
    /// min V_In over the whole boundary: the largest level set inside |tau| <= tau_max,
    /// a lower bound of Gamma_tau.
    pub gamma_level: f64,
}

/// Gamma_tau of Lemma 1 / eq. 35 with the true torque norm (E3), by a deterministic
/// sampling search over the 5-dimensional boundary (60,000 samples, attitude error
/// angles biased towards small values) followed by a (1+1) evolution strategy from the
/// 16 best points; the minimum is over (q~, omega), not over hp (E3).
pub fn gamma_tau(gains: &Gains, eta: f64, j: &Matrix3<f64>, tau_max: f64) -> GammaTau {
    let j_inv = j.try_inverse().unwrap_or_else(Matrix3::zeros);
    let eval = |rv: &Vector3<f64>, u: &Vector3<f64>| {
        let b = BoundaryPoint::new(gains, tau_max, rv, u);
        let v = v_in(gains, eta, j, &b.q_err, &b.omega);
        let out = torque_norm_rate(gains, j, &j_inv, &b.q_err, &b.omega) >= 0.0;
        (v, out)
    };
    let mut rng = SplitMix64::new(0x05EE_D7A0);
    let mut level = f64::INFINITY;
    let mut best: Vec<(f64, Vector3<f64>, Vector3<f64>)> = Vec::with_capacity(64);
    let keep = 16;
    for _ in 0..60_000 {
        let ang = std::f64::consts::PI * rng.uniform().powi(3);
        let rv = Vector3::from(rng.unit3()) * ang;
        let u = Vector3::from(rng.unit3());
        let (v, out) = eval(&rv, &u);
        level = level.min(v);
        if out && (best.len() < keep || v < best[best.len() - 1].0) {
            best.push((v, rv, u));
            best.sort_by(|a, b| a.0.total_cmp(&b.0));
            best.truncate(keep);
        }
    }
    let mut gamma = best.first().map_or(f64::INFINITY, |b| b.0);
    for &(v0, rv0, u0) in &best {
        let (mut v, mut rv, mut u) = (v0, rv0, u0);
        let mut sigma = 0.05;
        for _ in 0..600 {
            let rv1 = rv + sigma * Vector3::new(rng.normal(), rng.normal(), rng.normal());
            let u1 =
                (u + sigma * Vector3::new(rng.normal(), rng.normal(), rng.normal())).normalize();
            let (v1, out1) = eval(&rv1, &u1);
            level = level.min(v1);
            if out1 && v1 < v {
                v = v1;
                rv = rv1;
                u = u1;
                sigma *= 1.5;
            } else {
                sigma = (sigma * 0.93).max(1e-7);
            }
        }
        gamma = gamma.min(v);
    }
    // the level-set bound: refine the unconstrained minimum the same way
    GammaTau {
        gamma_tau: gamma,
        gamma_level: level.min(gamma),
    }
}
