//! The robust margin (README "Robust margin"): walls and spheres tightened by a bound
//! on the outer loop's deviation under an acceleration disturbance |d| <= d_max.
//!
//! The outer loop as the paper treats it (section 4.1, eq. 43 with E2) is the linear
//! differential inclusion x' = A(a(t)) x (x) I3, x = [p - w; p'], a(t) in [0, Delta-alpha]
//! the attitude error; an external acceleration d enters as x' = A(a) x + B d, B = [0; 1].
//! With a common P satisfying A(a)^T P + P A(a) <= -2 lambda P at a = 0 and a =
//! Delta-alpha (hence on the whole interval: A(a) is affine in cos a), s = sqrt(x^T P x)
//! obeys s' <= -lambda s + sqrt(P_22) |d| (Cauchy-Schwarz in the P inner product), so
//! every level s <= s_d = sqrt(P_22) d_max / lambda is invariant and a deviation that
//! starts at 0 stays below s_d. Any position direction n (|n| = 1) then has
//! |n^T (p - w)| <= sqrt(c_W^T P^-1 c_W) s, so the position deviation is at most
//!   b = sqrt(c_W^T P^-1 c_W) sqrt(P_22) d_max / lambda.
//! With c_W^T P^-1 c_W = q11 <= 1 active and P_22 = q11 / det Q, b / d_max =
//! q11 / (lambda sqrt(det Q)): for a given lambda the best P is the max log det Q of
//! eq. 47 with the decay (`lmi::solve_with_decay`); the search over lambda is 1-D.
//!
//! # Example
//! ```
//! use uav_erg::design::robust::design;
//! let (kp, kd, dalpha) = (1.0966, 1.4661, 35f64.to_radians());
//! let small = design(kp, kd, dalpha, 0.1).unwrap();
//! let large = design(kp, kd, dalpha, 0.5).unwrap();
//! assert!(small.lambda > 0.0 && small.bound > 0.0);
//! assert!(large.bound > small.bound); // a larger disturbance, a larger margin
//! ```

use super::lmi::{self, LyapunovMatrix};
#[cfg(feature = "std")]
use crate::error::ParamError;
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use nalgebra::Matrix2;
#[cfg(feature = "std")]
use nalgebra::Vector2;

/// The robust design for a disturbance bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustMargin {
    /// d_max [m/s^2].
    pub d_max: f64,
    /// The decay rate lambda [1/s] of V_W the bound uses.
    pub lambda: f64,
    /// The Lyapunov matrix P (the ERG's P_W when the margin is on) and Q = P^-1.
    pub lyap: LyapunovMatrix,
    /// s_d = sqrt(P_22) d_max / lambda: the invariant level of sqrt(V_W).
    pub level: f64,
    /// b = sqrt(c_W^T P^-1 c_W) s_d \[m\]: walls move by it, spheres grow by it.
    pub bound: f64,
}

/// The decay rate of V = x^T P x at both vertices: the largest lambda with
/// A(a)^T P + P A(a) <= -2 lambda P for a in {0, Delta-alpha} (negative if P is no
/// Lyapunov matrix there). For 2x2 matrices, the generalized eigenvalues of
/// (A^T P + P A, P).
pub fn decay_rate(p: &Matrix2<f64>, kp: f64, kd: f64, dalpha: f64) -> f64 {
    let l = match p.cholesky() {
        Some(c) => c.l(),
        None => return f64::NEG_INFINITY,
    };
    let li = match l.try_inverse() {
        Some(m) => m,
        None => return f64::NEG_INFINITY,
    };
    [0.0, dalpha]
        .iter()
        .map(|&a| {
            let am = lmi::a_matrix(kp, kd, a);
            let m = li * (am.transpose() * p + p * am) * li.transpose();
            let m = 0.5 * (m + m.transpose());
            -0.5 * m.symmetric_eigenvalues().max()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The bound b for a given P and decay rate (see the module text).
pub fn bound_of(p: &Matrix2<f64>, q: &Matrix2<f64>, lambda: f64, d_max: f64) -> (f64, f64) {
    let level = p[(1, 1)].sqrt() * d_max / lambda;
    (level, q[(0, 0)].sqrt() * level)
}

#[cfg(feature = "std")]
/// The smallest bound over lambda in (0, lambda_hi), lambda_hi the slowest vertex's
/// stability abscissa: golden-section search on log lambda (the bound is +inf where the
/// decay LMIs are infeasible). Deterministic.
pub fn design(kp: f64, kd: f64, dalpha: f64, d_max: f64) -> Result<RobustMargin, ParamError> {
    let abscissa = |a: f64| {
        let am = lmi::a_matrix(kp, kd, a);
        // eigenvalues of [[0, 1], [-k, -c]]: real part -c/2 (complex) or the larger root
        let (k, c) = (-am[(1, 0)], -am[(1, 1)]);
        let disc = c * c - 4.0 * k;
        if disc < 0.0 {
            0.5 * c
        } else {
            0.5 * (c - disc.sqrt())
        }
    };
    let hi = abscissa(0.0).min(abscissa(dalpha));
    if hi.is_nan() || hi <= 0.0 {
        return Err(ParamError::Solver {
            problem: "robust margin",
            reason: format!("A(a) has no positive decay rate (abscissa {hi})"),
        });
    }
    let cw = Vector2::new(1.0, 0.0);
    let eval = |lambda: f64| -> Option<(f64, LyapunovMatrix)> {
        let lm = lmi::solve_with_decay("P_W (robust)", kp, kd, dalpha, cw, lambda).ok()?;
        // the solver's P meets its LMIs to its tolerance: use the decay P really has
        let lam = decay_rate(&lm.p, kp, kd, dalpha).min(lambda);
        if lam.is_nan() || lam <= 0.0 {
            return None;
        }
        let (_, b) = bound_of(&lm.p, &lm.q, lam, 1.0);
        b.is_finite().then_some((b, lm))
    };
    let f = |x: f64| eval(hi * x.exp()).map_or(f64::INFINITY, |r| r.0);
    // search x = ln(lambda / hi) in [ln 1e-3, ln 0.999]
    let (mut a, mut b) = ((1e-3f64).ln(), (0.999f64).ln());
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..40 {
        if f1 <= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = f(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = f(x2);
        }
        if (b - a).abs() < 1e-4 {
            break;
        }
    }
    let x = if f1 <= f2 { x1 } else { x2 };
    let lambda_req = hi * x.exp();
    let (_, lyap) = eval(lambda_req).ok_or_else(|| ParamError::Solver {
        problem: "robust margin",
        reason: "no decay rate gives a finite bound".into(),
    })?;
    let lambda = decay_rate(&lyap.p, kp, kd, dalpha).min(lambda_req);
    let (level, bound) = bound_of(&lyap.p, &lyap.q, lambda, d_max);
    Ok(RobustMargin {
        d_max,
        lambda,
        lyap,
        level,
        bound,
    })
}
