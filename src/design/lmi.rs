//! The common Lyapunov matrices P_W (eq. 47) and P_T (eq. 42), solved as SOCPs.
//!
//! "min log det P" is not convex in P; with Q = P^-1 the problem is
//!   max log det Q  s.t.  A(a) Q + Q A(a)^T <= 0, a in {0, Delta-alpha},  c^T Q c <= 1,
//! A(a) = [[0, 1], [-kp cos a, -kd cos a]] (E2). With 2x2 matrices, a PSD constraint
//! N >= 0 is the cone (n11 + n22, n11 - n22, 2 n12) in SOC(3), and t <= sqrt(det Q) is
//! (q11 + q22, q11 - q22, 2 q12, 2 t) in SOC(4); maximizing t maximizes log det Q.
//!
//! # Example
//! ```
//! use nalgebra::Vector2;
//! use uav_erg::design::lmi::solve;
//! let (kp, kd, dalpha) = (1.0966, 1.4661, 35f64.to_radians());
//! let pw = solve("P_W", kp, kd, dalpha, Vector2::new(1.0, 0.0)).unwrap(); // eq. 47
//! assert!(pw.p[(0, 0)] > 0.0 && pw.p.determinant() > 0.0);
//! assert!(pw.q[(0, 0)] <= 1.0 + 1e-7); // c^T Q c <= 1
//! ```

#[cfg(feature = "std")]
use crate::error::ParamError;
#[cfg(not(feature = "std"))]
use crate::nostd::*;
#[cfg(feature = "std")]
use clarabel::algebra::CscMatrix;
#[cfg(feature = "std")]
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::Matrix2;
#[cfg(feature = "std")]
use nalgebra::Vector2;

/// A(a) of eq. 43 with the signs of E2.
pub fn a_matrix(kp: f64, kd: f64, a: f64) -> Matrix2<f64> {
    let ca = a.cos();
    Matrix2::new(0.0, 1.0, -kp * ca, -kd * ca)
}

/// The solution of one problem: Q = P^-1 and P.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LyapunovMatrix {
    pub p: Matrix2<f64>,
    pub q: Matrix2<f64>,
    pub iterations: u32,
}

#[cfg(feature = "std")]
fn dense_to_csc(rows: &[[f64; 4]]) -> CscMatrix<f64> {
    let m = rows.len();
    let (mut colptr, mut rowval, mut nzval) = (vec![0usize], Vec::new(), Vec::new());
    for c in 0..4 {
        for (r, row) in rows.iter().enumerate() {
            if row[c] != 0.0 {
                rowval.push(r);
                nzval.push(row[c]);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, 4, colptr, rowval, nzval)
}

#[cfg(feature = "std")]
/// Solve max log det Q s.t. the Lyapunov inequalities at a in {0, dalpha} and
/// c^T Q c <= 1; return P = Q^-1 (so that P >= c c^T and A^T P + P A <= 0).
pub fn solve(
    problem: &'static str,
    kp: f64,
    kd: f64,
    dalpha: f64,
    c: Vector2<f64>,
) -> Result<LyapunovMatrix, ParamError> {
    solve_with_decay(problem, kp, kd, dalpha, c, 0.0)
}

#[cfg(feature = "std")]
/// [`solve`] with a guaranteed decay rate `lambda` >= 0: the Lyapunov inequalities
/// become A(a) Q + Q A(a)^T + 2 lambda Q <= 0 (in P: A^T P + P A <= -2 lambda P, so
/// V = x^T P x decays at least as e^{-2 lambda t}); `lambda` = 0 is [`solve`]'s problem,
/// with the same coefficients (the robust margin, `design::robust`, needs lambda > 0).
pub fn solve_with_decay(
    problem: &'static str,
    kp: f64,
    kd: f64,
    dalpha: f64,
    c: Vector2<f64>,
    lambda: f64,
) -> Result<LyapunovMatrix, ParamError> {
    // x = (q11, q12, q22, t); cones use s = b - A x.
    let mut rows: Vec<[f64; 4]> = vec![
        [-1.0, 0.0, -1.0, 0.0],
        [-1.0, 0.0, 1.0, 0.0],
        [0.0, -2.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, -2.0],
    ];
    for a in [0.0, dalpha] {
        let ca = a.cos();
        // N = -(A Q + Q A^T): n11 = -2 q12, n12 = kp ca q11 + kd ca q12 - q22,
        // n22 = 2 kp ca q12 + 2 kd ca q22
        // (with the decay: N = -(A Q + Q A^T) - 2 lambda Q)
        let l2 = 2.0 * lambda;
        let (n11, n12, n22) = if lambda == 0.0 {
            (
                [0.0, -2.0, 0.0, 0.0],
                [kp * ca, kd * ca, -1.0, 0.0],
                [0.0, 2.0 * kp * ca, 2.0 * kd * ca, 0.0],
            )
        } else {
            (
                [-l2, -2.0, 0.0, 0.0],
                [kp * ca, kd * ca - l2, -1.0, 0.0],
                [0.0, 2.0 * kp * ca, 2.0 * kd * ca - l2, 0.0],
            )
        };
        let mut r1 = [0.0; 4];
        let mut r2 = [0.0; 4];
        let mut r3 = [0.0; 4];
        for k in 0..4 {
            r1[k] = -(n11[k] + n22[k]);
            r2[k] = -(n11[k] - n22[k]);
            r3[k] = -2.0 * n12[k];
        }
        rows.extend([r1, r2, r3]);
    }
    rows.push([c.x * c.x, 2.0 * c.x * c.y, c.y * c.y, 0.0]);
    let mut b = vec![0.0; rows.len()];
    *b.last_mut().unwrap() = 1.0;
    let a = dense_to_csc(&rows);
    let p = CscMatrix::new(4, 4, vec![0; 5], vec![], vec![]);
    let qv = [0.0, 0.0, 0.0, -1.0];
    let cones = [
        SupportedConeT::SecondOrderConeT(4),
        SupportedConeT::SecondOrderConeT(3),
        SupportedConeT::SecondOrderConeT(3),
        SupportedConeT::NonnegativeConeT(1),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .map_err(|e| ParamError::Solver {
            problem,
            reason: format!("{e:?}"),
        })?;
    let mut solver =
        DefaultSolver::new(&p, &qv, &a, &b, &cones, settings).map_err(|e| ParamError::Solver {
            problem,
            reason: format!("{e:?}"),
        })?;
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        s => {
            return Err(ParamError::Solver {
                problem,
                reason: format!(
                "clarabel status {s:?} (no common Lyapunov function for Delta-alpha = {:.3} deg)",
                dalpha.to_degrees()
            ),
            })
        }
    }
    let x = &sol.x;
    let q = Matrix2::new(x[0], x[1], x[1], x[2]);
    // The LMIs are homogeneous in Q and det Q grows as its square, so at the optimum
    // c^T Q c = 1. Without a common Lyapunov function Q = 0 is the only feasible point
    // and the solver reports it solved, Q ~ 1e-12 with either sign of det Q: refused
    // unless Q is positive definite with c^T Q c near 1.
    let cqc = c.dot(&(q * c));
    if !(q[(0, 0)] > 0.0 && q.determinant() > 0.0 && cqc > 0.5) {
        return Err(ParamError::Solver {
            problem,
            reason: format!(
                "Q = {q:?} is not positive definite with c^T Q c = 1 (c^T Q c = {cqc:e}): no common Lyapunov function for Delta-alpha = {:.3} deg",
                dalpha.to_degrees()
            ),
        });
    }
    let p = q.try_inverse().ok_or_else(|| ParamError::Solver {
        problem,
        reason: format!("Q = {q:?} is singular"),
    })?;
    Ok(LyapunovMatrix {
        p,
        q,
        iterations: sol.iterations,
    })
}
