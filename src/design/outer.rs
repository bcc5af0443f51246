//! Outer-loop offline design: Q_Out and d of the ISS bound (eq. 27, 22 as corrected
//! by E1), the admissible Delta-alpha (eq. 19), epsilon, and chi_Out (eq. 21).
//!
//! # Example
//! ```
//! use uav_erg::design::outer::best_epsilon;
//! let (eps, dalpha_max) = best_epsilon(1.0966, 1.4661);
//! assert!(eps > 0.0 && eps < 1.0);
//! assert!(dalpha_max > 35f64.to_radians()); // the paper's 35 deg is admissible
//! ```

#[cfg(not(feature = "std"))]
use crate::nostd::*;
use nalgebra::{Matrix2, Vector2};

/// The corrected Q_Out(a) of E1:
/// [[eps kp kd cos a, -s/2], [-s/2, kd (cos a - eps)]],
/// s = sqrt(((kp + eps kd^2)(1 - cos a))^2 + ((kp - eps kd^2) sin a)^2).
///
/// Derivation (from B.1-B.2): with R = R(q~) a rotation by a about n,
/// Q21 = (kp + eps kd^2)(cos a - 1)(I - n n^T) + (kp - eps kd^2) sin a \[n\]x, whose
/// operator norm is s; R + R^T has smallest eigenvalue 2 cos a.
pub fn q_out(kp: f64, kd: f64, eps: f64, a: f64) -> Matrix2<f64> {
    let (sa, ca) = a.sin_cos();
    let s =
        (((kp + eps * kd * kd) * (1.0 - ca)).powi(2) + ((kp - eps * kd * kd) * sa).powi(2)).sqrt();
    Matrix2::new(eps * kp * kd * ca, -0.5 * s, -0.5 * s, kd * (ca - eps))
}

/// Q_Out(a) as printed (eq. 27): it drops the skew part of R(q~) - I (wrong, E1).
pub fn q_out_paper(kp: f64, kd: f64, eps: f64, a: f64) -> Matrix2<f64> {
    let ca = a.cos();
    let off = 0.5 * (kp + eps * kd * kd) * (ca - 1.0);
    Matrix2::new(eps * kp * kd * ca, off, off, kd * (ca - eps))
}

/// d(a) = 2 g sin(a/2) = max |(I - R(q~)) e3| g over rotations by a (E1).
pub fn d_bound(g: f64, a: f64) -> f64 {
    2.0 * g * (0.5 * a).sin()
}

/// d(a) = (1 - cos a) g as printed (eq. 22, wrong: E1).
pub fn d_paper(g: f64, a: f64) -> f64 {
    (1.0 - a.cos()) * g
}

/// The matrix of V_Out in (|p - w|, |p'|) (eq. 11 without the 1/2).
pub fn p_out(kp: f64, kd: f64, eps: f64) -> Matrix2<f64> {
    Matrix2::new(kp + eps * kd * kd, eps * kd, eps * kd, 1.0)
}

fn admissible_at(kp: f64, kd: f64, eps: f64, a: f64) -> bool {
    let q = q_out(kp, kd, eps, a);
    a.cos() > eps && q[(0, 0)] > 0.0 && q.determinant() > 0.0
}

/// The admissible Delta-alpha for a given epsilon: the supremum of a such that
/// Q_Out(a') > 0 and cos a' > eps for all a' <= a (SPEC 4.2). Scan at 0.1 deg,
/// then bisection on the first failure to 1e-12 rad.
pub fn dalpha_max(kp: f64, kd: f64, eps: f64) -> f64 {
    let step = 0.1f64.to_radians();
    let top = std::f64::consts::FRAC_PI_2;
    let mut a = 0.0;
    while a < top {
        let next = (a + step).min(top);
        if !admissible_at(kp, kd, eps, next) {
            let (mut lo, mut hi) = (a, next);
            while hi - lo > 1e-12 {
                let mid = 0.5 * (lo + hi);
                if admissible_at(kp, kd, eps, mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return lo;
        }
        a = next;
    }
    top
}

/// epsilon in (0,1) maximizing the admissible Delta-alpha (Appendix B remark):
/// a grid of 199 values, then golden-section refinement. Returns (eps, Delta-alpha max).
///
/// Where the grid's best is its first point (0.005: an outer loop damped far more than
/// it is stiff, kd^2 >> kp), the maximum can lie far below it (kp 0.2, kd 33: 60 deg at
/// eps 2e-4, 22 deg at 0.005; kp 1e-3, kd 1e3: at 1e-9): the bracket is then (0, 0.01).
/// dalpha_max is unimodal in eps (the smaller of acos(eps), decreasing, and the end of
/// Q_Out's definiteness), so the golden section finds the maximum in its bracket.
pub fn best_epsilon(kp: f64, kd: f64) -> (f64, f64) {
    let n = 199;
    let grid = |i: usize| (i as f64 + 1.0) / (n as f64 + 1.0);
    let (mut bi, mut bv) = (0, f64::NEG_INFINITY);
    for i in 0..n {
        let v = dalpha_max(kp, kd, grid(i));
        if v > bv {
            bi = i;
            bv = v;
        }
    }
    // the grid's neighbours, 0 below the first (grid(n) = 1; the golden section
    // evaluates only inside)
    let lo = if bi > 0 { grid(bi - 1) } else { 0.0 };
    let (mut lo, mut hi) = (lo, grid(bi + 1));
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..80 {
        let x1 = hi - phi * (hi - lo);
        let x2 = lo + phi * (hi - lo);
        if dalpha_max(kp, kd, x1) >= dalpha_max(kp, kd, x2) {
            hi = x2;
        } else {
            lo = x1;
        }
    }
    let e = 0.5 * (lo + hi);
    let v = dalpha_max(kp, kd, e);
    if v >= bv {
        (e, v)
    } else {
        (grid(bi), bv)
    }
}

/// The paper's restriction (19) with E7's sign: cos(Delta-alpha) > (b - sqrt(b^2 - ac))/a.
/// Returns the bound on Delta-alpha \[rad\], or None where the formula has no real value.
pub fn eq19_paper_bound(kp: f64, kd: f64, eps: f64) -> Option<f64> {
    let a = (kp - eps * kd * kd).powi(2);
    let b = kp * kp + 2.0 * eps * kp * kd * kd * (1.0 - eps) + eps * eps * kd.powi(4);
    let c = (kp + eps * kd * kd).powi(2);
    let disc = b * b - a * c;
    if a <= 0.0 || disc < 0.0 {
        return None;
    }
    let x = (b - disc.sqrt()) / a;
    (-1.0..=1.0).contains(&x).then(|| x.acos())
}

/// chi_Out(a) (eq. 21 with the corrected Q_Out and d, E1): the largest V_Out over the
/// part of the quarter plane z = (|p - w|, |p'|) >= 0 where the bound
/// -z^T Q z + d b^T z, b = (eps kd, 1), is non-negative.
///
/// That set is an ellipse through the origin, z^T Q z <= d b^T z; V_Out is convex, so
/// its maximum is on the ellipse's boundary inside the quadrant: a 4096-point scan of
/// the boundary, golden-section refinement, and the two axis crossings.
/// Returns None if Q_Out(a) is not positive definite.
pub fn chi_out(kp: f64, kd: f64, eps: f64, g: f64, a: f64) -> Option<f64> {
    let q = q_out(kp, kd, eps, a);
    let chol = q.cholesky()?;
    let d = d_bound(g, a);
    if d == 0.0 {
        return Some(0.0);
    }
    let b = Vector2::new(eps * kd, 1.0);
    let p = p_out(kp, kd, eps);
    let zc = 0.5 * d * chol.solve(&b);
    let rho = zc.dot(&(q * zc));
    let l_inv_t = chol.l().transpose().try_inverse()?;
    let point = |t: f64| zc + rho.sqrt() * (l_inv_t * Vector2::new(t.cos(), t.sin()));
    let value = |z: &Vector2<f64>| {
        if z.x >= -1e-12 && z.y >= -1e-12 {
            0.5 * z.dot(&(p * z))
        } else {
            f64::NEG_INFINITY
        }
    };
    let n = 4096;
    let dt = std::f64::consts::TAU / n as f64;
    let (mut best_t, mut best) = (0.0, f64::NEG_INFINITY);
    for i in 0..n {
        let t = i as f64 * dt;
        let v = value(&point(t));
        if v > best {
            best = v;
            best_t = t;
        }
    }
    let (mut lo, mut hi) = (best_t - dt, best_t + dt);
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let x1 = hi - phi * (hi - lo);
        let x2 = lo + phi * (hi - lo);
        if value(&point(x1)) >= value(&point(x2)) {
            hi = x2;
        } else {
            lo = x1;
        }
    }
    best = best.max(value(&point(0.5 * (lo + hi))));
    // axis crossings: z = (d b1 / Q11, 0) and (0, d b2 / Q22)
    let z1 = Vector2::new(d * b.x / q[(0, 0)], 0.0);
    let z2 = Vector2::new(0.0, d * b.y / q[(1, 1)]);
    Some(best.max(value(&z1)).max(value(&z2)))
}
