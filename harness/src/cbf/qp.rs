//! The safety filter's quadratic program in clarabel's form
//! min 1/2 z^T P z + q^T z  s.t.  A z + s = b, s in K, with z = (a_x, a_y, a_z, sigma):
//!
//!   minimize |a_xy - a_nom,xy|^2 + w_z (a_z - a_nom,z)^2 + SLACK_PENALTY sigma + sigma^2 / 2
//!   (w_z = `vertical_weight`, 1 by default: the plain |a - a_nom|^2)
//!   s.t. g_i^T a + sigma >= beta_i     (every wall and sphere barrier, [`super::barrier`])
//!        sigma >= 0
//!        |g e3 - a| <= T_max / m (1 - THRUST_TIGHTENING)   (thrust, second-order cone)
//!        |a_xy| <= tan(tilt_max) (g - a_z)                  (tilt cone, second-order cone)
//!
//! Thrust: the cascade's thrust vector is u = m (g e3 - a) (eq. 10 with
//! a = -kp (p - w) - kd p', z down), so T = |u| <= T_max is the 4-dimensional cone
//! (T_max/m, g e3 - a), exact (no polytope). The tilt of b3_C = u/|u| from e3 is at
//! most tilt_max iff |u_xy| <= tan(tilt_max) u_z: the 3-dimensional cone
//! ((g - a_z) tan(tilt_max), -a_x, -a_y). a = 0 (hover) satisfies both (T_max > m g is a
//! design condition), so with the slack the problem is always feasible: a positive
//! sigma means the hard barrier conditions could not all be met within the thrust and
//! tilt limits (counted as an infeasibility, `CbfStats::infeasible`), and the solution
//! is then the acceleration of least largest barrier violation (exact L1 penalty).
//!
//! Built once with every barrier row's three entries kept (zeros too) and no presolve;
//! each solve overwrites q, b and the barrier rows of A (clarabel's data updating).

use super::barrier::Halfspace;
use super::CbfError;
use crate::mpc::qp::{update_and_solve, Triplets};
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, SolverStatus, SupportedConeT};
use nalgebra::Vector3;

/// L1 penalty on the barrier slack [cost per m/s^2]: above the barrier rows'
/// multipliers, 2 |a - a_nom| (at most 2 (|a_nom| + T_max/m + g), a few hundred here).
pub const SLACK_PENALTY: f64 = 1e5;

/// The thrust cone's radius is T_max/m shrunk by this fraction, so that the solver's
/// tolerance (1e-8) cannot put T a rounding above T_max.
pub const THRUST_TIGHTENING: f64 = 1e-6;

/// A solve's outcome.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpStats {
    pub iterations: u32,
    /// Solved (or almost) with a finite solution.
    pub solved: bool,
    /// The barrier slack sigma \[m/s^2\] (0 when the hard conditions hold).
    pub slack: f64,
    pub status: SolverStatus,
}

/// The filter's QP, built for a fixed number of barrier rows.
pub struct Qp {
    n_barriers: usize,
    solver: DefaultSolver<f64>,
    b: Vec<f64>,
    q: Vec<f64>,
    vertical_weight: f64,
    /// nzval indices of the barrier rows' a entries (row-major: 3 per row) and their values.
    barrier_nz: Vec<usize>,
    barrier_val: Vec<f64>,
}

impl Qp {
    /// The QP for `n_barriers` barrier rows, thrust bound `t_max / m` and gravity `g`
    /// [m/s^2], tilt limit `tilt_max` \[rad\] in (0, pi/2), weight `vertical_weight` > 0
    /// of the vertical deviation.
    pub fn new(
        n_barriers: usize,
        accel_max: f64,
        g: f64,
        tilt_max: f64,
        vertical_weight: f64,
        max_iter: u32,
    ) -> Result<Qp, CbfError> {
        let nb = n_barriers;
        let row_sigma = nb;
        let row_thrust = nb + 1;
        let row_tilt = row_thrust + 4;
        let m = row_tilt + 3;
        let mut t = Triplets::default();
        let mut b = vec![0.0; m];
        let mut barrier_t = Vec::with_capacity(3 * nb);
        // barrier i: -g^T a - sigma + s = -beta, s >= 0 (placeholder g = e1)
        for i in 0..nb {
            for j in 0..3 {
                barrier_t.push(t.push(i, j, if j == 0 { -1.0 } else { 0.0 }));
            }
            t.push(i, 3, -1.0);
        }
        // sigma >= 0
        t.push(row_sigma, 3, -1.0);
        // thrust: s = (T_max/m, -a_x, -a_y, g - a_z) in SOC(4)
        b[row_thrust] = accel_max * (1.0 - THRUST_TIGHTENING);
        for j in 0..3 {
            t.push(row_thrust + 1 + j, j, 1.0);
        }
        b[row_thrust + 3] = g;
        // tilt: s = ((g - a_z) tan, -a_x, -a_y) in SOC(3)
        let tan = tilt_max.tan();
        b[row_tilt] = g * tan;
        t.push(row_tilt, 2, tan);
        t.push(row_tilt + 1, 0, 1.0);
        t.push(row_tilt + 2, 1, 1.0);
        let (a, pos) = t.csc(m, 4);
        let barrier_nz: Vec<usize> = barrier_t.iter().map(|&k| pos[k]).collect();

        let mut tp = Triplets::default();
        for j in 0..3 {
            tp.push(j, j, if j == 2 { 2.0 * vertical_weight } else { 2.0 });
        }
        tp.push(3, 3, 1.0);
        let (p, _) = tp.csc(4, 4);
        let mut q = vec![0.0; 4];
        q[3] = SLACK_PENALTY;
        let cones = [
            SupportedConeT::NonnegativeConeT(nb + 1),
            SupportedConeT::SecondOrderConeT(4),
            SupportedConeT::SecondOrderConeT(3),
        ];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(max_iter)
            .build()
            .map_err(|e| CbfError::Solver(format!("settings: {e:?}")))?;
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
            .map_err(|e| CbfError::Solver(format!("{e:?}")))?;
        if !solver.is_data_update_allowed() {
            return Err(CbfError::Solver(
                "clarabel refuses data updates (presolve or dropped zeros)".into(),
            ));
        }
        Ok(Qp {
            n_barriers: nb,
            solver,
            b,
            q,
            vertical_weight,
            barrier_val: vec![0.0; barrier_nz.len()],
            barrier_nz,
        })
    }

    /// Minimize |a - a_nom|^2 under the barrier conditions `rows` (exactly
    /// `n_barriers` of them) and the thrust and tilt cones; on success the filtered
    /// acceleration is returned with the statistics.
    pub fn solve(
        &mut self,
        a_nom: &Vector3<f64>,
        rows: &[Halfspace],
    ) -> Result<(Vector3<f64>, QpStats), CbfError> {
        if rows.len() != self.n_barriers {
            return Err(CbfError::Solver(format!(
                "{} barrier rows given for a QP built with {}",
                rows.len(),
                self.n_barriers
            )));
        }
        for (i, r) in rows.iter().enumerate() {
            for j in 0..3 {
                self.barrier_val[3 * i + j] = -r.g[j];
            }
            self.b[i] = -r.beta;
        }
        for j in 0..2 {
            self.q[j] = -2.0 * a_nom[j];
        }
        self.q[2] = -2.0 * self.vertical_weight * a_nom[2];
        let solved = update_and_solve(
            &mut self.solver,
            &self.b,
            &self.q,
            &self.barrier_nz,
            &self.barrier_val,
        )
        .map_err(CbfError::Solver)?;
        let sol = &self.solver.solution;
        let a = Vector3::new(sol.x[0], sol.x[1], sol.x[2]);
        Ok((
            a,
            QpStats {
                iterations: sol.iterations,
                solved,
                slack: if solved { sol.x[3].max(0.0) } else { 0.0 },
                status: sol.status,
            },
        ))
    }
}
