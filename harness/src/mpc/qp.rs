//! The MPC reference governor's quadratic program, in clarabel's form
//! min 1/2 z^T P z + q^T z  s.t.  A z + s = b, s in K (K = zero cone x nonnegative cone).
//!
//! Decision vector, knot-major (banded KKT): for k = 1..N, z = [w_k (3), p_k (3), v_k (3), a_k (3)],
//! then one slack sigma >= 0 shared by all wall and sphere rows (exact L1 penalty
//! `SLACK_PENALTY` sigma): the plant is not the model, and a measured state a few mm past
//! the delta margin must not make the QP infeasible (the margin itself is the robustness;
//! the flights report the true distances).
//! w_0 (the reference applied now) and the measured (p_0, v_0, a_0) are data.
//!
//! Rows (in this order):
//! 1. dynamics (zero cone), k = 1..N, per axis, s = (p, v, a): s_k = Phi s_{k-1} + Gamma0 w_{k-1} + Gamma1 w_k;
//! 2. terminal steady state (zero cone): p_N = w_N, v_N = 0, a_N = 0 (recursive feasibility: the
//!    shifted plan with w held at w_N stays feasible for the nominal model);
//! 3. thrust (eq. 39-40, conservative ball |kp (p - w) + kd v| <= (T_max - m g)/m),
//!    14-facet inner polytope, at knots 1..N-1 (knot N is at rest);
//! 4. attitude surrogate: |y_{k+1} - y_k|_inf <= jerk step (y = kp (p - w) + kd v),
//!    k = 0..N-1 (see [`super::Limits`]);
//! 5. torque surrogate: |w_{k+1} - 2 w_k + w_{k-1}|_inf <= slope step, k = 0..N-1, and
//!    |w_N - w_{N-1}|_inf <= slope step (the hold after the horizon); w_{-1} is the
//!    previous knot;
//! 6. walls (inflated by the vehicle's bounding radius): c^T p_k + d >= delta, k = 1..N;
//! 7. spheres (inflated): the tangent virtual wall of eq. 51 per knot,
//!    n_k^T (p_k - p0) >= R + delta, n_k refreshed every solve (updated A entries).
//!
//! Cost: sum_k q_track |w_k - r|^2 + q_terminal |w_N - r|^2 + q_smooth sum_k |w_k - w_{k-1}|^2
//! + SLACK_PENALTY sigma + sigma^2 / 2.

use super::model::{AxisModel, BallPolytope};
use super::{Limits, MpcConfig, MpcError};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::Vector3;
use uav_erg::params::{Params, Sphere};

/// L1 penalty on the wall/sphere slack [cost per m]: above the constraints' multipliers
/// for the distances flown here (cost gradients of order 2 (N q_track + q_terminal) |r - w|).
pub const SLACK_PENALTY: f64 = 1e5;

/// Data that changes from one solve to the next.
#[derive(Debug, Clone)]
pub struct QpInput<'a> {
    pub p0: Vector3<f64>,
    pub v0: Vector3<f64>,
    /// Achieved acceleration now (g e3 - T/m b3).
    pub a0: Vector3<f64>,
    /// Applied reference now (knot 0) and the knot before it.
    pub w0: Vector3<f64>,
    pub w_prev: Vector3<f64>,
    /// Target of the cost (the reference, possibly shifted by the circulation rule).
    pub target: Vector3<f64>,
    /// Unit normals of the spheres' virtual walls, knot-major: normals[(k-1) * n_spheres + j].
    pub sphere_normals: &'a [Vector3<f64>],
}

/// A solution: knots w_1..w_N and predicted positions p_1..p_N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpStats {
    pub iterations: u32,
    pub solved: bool,
    /// The wall/sphere slack sigma of the solution \[m\] (0 when the hard problem is feasible).
    pub slack: f64,
    pub status: SolverStatus,
}

/// A sparse matrix as (row, column, value) triplets, turned into clarabel's CSC form
/// (shared with the CBF filter's QP, `crate::cbf::qp`).
#[derive(Debug, Default)]
pub(crate) struct Triplets {
    r: Vec<usize>,
    c: Vec<usize>,
    v: Vec<f64>,
}

impl Triplets {
    /// Add an entry (kept even if zero); returns its triplet index.
    pub(crate) fn push(&mut self, r: usize, c: usize, v: f64) -> usize {
        self.r.push(r);
        self.c.push(c);
        self.v.push(v);
        self.v.len() - 1
    }

    /// CSC matrix and, for each triplet, its index in nzval. Triplets must be unique.
    pub(crate) fn csc(&self, m: usize, n: usize) -> (CscMatrix<f64>, Vec<usize>) {
        let mut order: Vec<usize> = (0..self.v.len()).collect();
        order.sort_by_key(|&t| (self.c[t], self.r[t]));
        let mut colptr = vec![0usize; n + 1];
        let mut rowval = Vec::with_capacity(order.len());
        let mut nzval = Vec::with_capacity(order.len());
        let mut pos = vec![0usize; order.len()];
        for (k, &t) in order.iter().enumerate() {
            colptr[self.c[t] + 1] += 1;
            rowval.push(self.r[t]);
            nzval.push(self.v[t]);
            pos[t] = k;
        }
        for c in 0..n {
            colptr[c + 1] += colptr[c];
        }
        (CscMatrix::new(m, n, colptr, rowval, nzval), pos)
    }
}

/// Variable indices.
const PER_KNOT: usize = 12;
#[inline]
fn iw(k: usize, i: usize) -> usize {
    PER_KNOT * (k - 1) + i
}
#[inline]
fn ip(k: usize, i: usize) -> usize {
    PER_KNOT * (k - 1) + 3 + i
}
#[inline]
fn iv(k: usize, i: usize) -> usize {
    PER_KNOT * (k - 1) + 6 + i
}
#[inline]
fn ia(k: usize, i: usize) -> usize {
    PER_KNOT * (k - 1) + 9 + i
}
/// State variable c (0 p, 1 v, 2 a) of axis i at knot k.
#[inline]
fn is(k: usize, i: usize, c: usize) -> usize {
    PER_KNOT * (k - 1) + 3 + 3 * c + i
}

/// The QP with its clarabel solver, built once; each solve overwrites b, q and the
/// sphere rows of A (clarabel's data updating: no new allocation, same KKT pattern).
pub struct Qp {
    n: usize,
    n_spheres: usize,
    axis: [AxisModel; 3],
    kp: f64,
    kd: f64,
    limits: Limits,
    weights: (f64, f64, f64),
    spheres: Vec<Sphere>,
    delta: f64,
    solver: DefaultSolver<f64>,
    b: Vec<f64>,
    q: Vec<f64>,
    /// nzval indices of the sphere rows' p entries and their new values.
    sphere_nz: Vec<usize>,
    sphere_val: Vec<f64>,
    row_jerk: usize,
    row_slope: usize,
    row_sphere: usize,
}

impl Qp {
    /// The QP for the (validated, inflated) parameters `params`: gains kp, kd, walls,
    /// spheres and the margin delta are read from it.
    pub fn new(
        cfg: &MpcConfig,
        axis: [AxisModel; 3],
        limits: Limits,
        params: &Params,
    ) -> Result<Qp, MpcError> {
        let (kp, kd) = (params.gains.kp, params.gains.kd);
        let (walls, spheres, delta) = (&params.walls[..], &params.spheres[..], params.erg.delta);
        let n = cfg.horizon;
        let nv = PER_KNOT * n + 1;
        let isl = PER_KNOT * n;
        let poly = BallPolytope::new(limits.accel);
        let nf = poly.normals.len();
        let row_term = 9 * n;
        let row_thrust = row_term + 9;
        let row_jerk = row_thrust + nf * (n - 1);
        let row_slope = row_jerk + 6 * n;
        let row_wall = row_slope + 6 * (n + 1);
        let row_sphere = row_wall + walls.len() * n;
        let row_slack = row_sphere + spheres.len() * n;
        let m = row_slack + 1;
        let mut t = Triplets::default();
        let mut b = vec![0.0; m];

        // 1. dynamics
        for k in 1..=n {
            for (i, ax) in axis.iter().enumerate() {
                for c in 0..3 {
                    let r = 9 * (k - 1) + 3 * i + c;
                    t.push(r, is(k, i, c), 1.0);
                    t.push(r, iw(k, i), -ax.gamma1[c]);
                    if k > 1 {
                        for c2 in 0..3 {
                            t.push(r, is(k - 1, i, c2), -ax.phi[(c, c2)]);
                        }
                        t.push(r, iw(k - 1, i), -ax.gamma0[c]);
                    }
                }
            }
        }
        // 2. terminal steady state
        for i in 0..3 {
            t.push(row_term + i, ip(n, i), 1.0);
            t.push(row_term + i, iw(n, i), -1.0);
            t.push(row_term + 3 + i, iv(n, i), 1.0);
            t.push(row_term + 6 + i, ia(n, i), 1.0);
        }
        // 3. thrust polytope on y_k = kp p_k + kd v_k - kp w_k
        for k in 1..n {
            for (f, h) in poly.normals.iter().enumerate() {
                let r = row_thrust + (k - 1) * nf + f;
                for i in 0..3 {
                    if h[i] != 0.0 {
                        t.push(r, ip(k, i), kp * h[i]);
                        t.push(r, iv(k, i), kd * h[i]);
                        t.push(r, iw(k, i), -kp * h[i]);
                    }
                }
                b[r] = poly.offset;
            }
        }
        // 4. jerk box: +-(y_{k+1} - y_k) <= jerk_step
        for k in 0..n {
            for i in 0..3 {
                for (s, sg) in [(0, 1.0), (1, -1.0)] {
                    let r = row_jerk + 6 * k + 2 * i + s;
                    t.push(r, ip(k + 1, i), sg * kp);
                    t.push(r, iv(k + 1, i), sg * kd);
                    t.push(r, iw(k + 1, i), -sg * kp);
                    if k >= 1 {
                        t.push(r, ip(k, i), -sg * kp);
                        t.push(r, iv(k, i), -sg * kd);
                        t.push(r, iw(k, i), sg * kp);
                    }
                    b[r] = limits.jerk_step;
                }
            }
        }
        // 5. reference-slope changes: +-(w_{k+1} - 2 w_k + w_{k-1}) <= slope_step, and the final hold
        for k in 0..=n {
            for i in 0..3 {
                for (s, sg) in [(0, 1.0), (1, -1.0)] {
                    let r = row_slope + 6 * k + 2 * i + s;
                    if k < n {
                        t.push(r, iw(k + 1, i), sg);
                        if k >= 1 {
                            t.push(r, iw(k, i), -2.0 * sg);
                        }
                        if k >= 2 {
                            t.push(r, iw(k - 1, i), sg);
                        }
                    } else {
                        t.push(r, iw(n, i), sg);
                        t.push(r, iw(n - 1, i), -sg);
                    }
                    b[r] = limits.slope_step;
                }
            }
        }
        // 6. walls: -c^T p_k <= d - delta
        for k in 1..=n {
            for (j, w) in walls.iter().enumerate() {
                let r = row_wall + (k - 1) * walls.len() + j;
                for i in 0..3 {
                    t.push(r, ip(k, i), -w.c[i]);
                }
                t.push(r, isl, -1.0);
                b[r] = w.d - delta;
            }
        }
        // 7. spheres: -n^T p_k <= -n^T p0 - R - delta (all three entries kept, even zeros)
        let mut sphere_t = Vec::with_capacity(3 * n * spheres.len());
        for k in 1..=n {
            for j in 0..spheres.len() {
                let r = row_sphere + (k - 1) * spheres.len() + j;
                for i in 0..3 {
                    sphere_t.push(t.push(r, ip(k, i), if i == 0 { -1.0 } else { 0.0 }));
                }
                t.push(r, isl, -1.0);
            }
        }
        // sigma >= 0
        t.push(row_slack, isl, -1.0);
        let (a, pos) = t.csc(m, nv);
        let sphere_nz: Vec<usize> = sphere_t.iter().map(|&k| pos[k]).collect();

        // cost Hessian (upper triangle) on the w's
        let (qt, qn, qs) = (cfg.weight_track, cfg.weight_terminal, cfg.weight_smooth);
        let mut tp = Triplets::default();
        for k in 1..=n {
            for i in 0..3 {
                let mut d = 2.0 * qt + 2.0 * qs;
                if k < n {
                    d += 2.0 * qs;
                } else {
                    d += 2.0 * qn;
                }
                tp.push(iw(k, i), iw(k, i), d);
                if k > 1 {
                    tp.push(iw(k - 1, i), iw(k, i), -2.0 * qs);
                }
            }
        }
        tp.push(isl, isl, 1.0);
        let (p, _) = tp.csc(nv, nv);
        let mut q = vec![0.0; nv];
        q[isl] = SLACK_PENALTY;
        let cones = [
            SupportedConeT::ZeroConeT(row_thrust),
            SupportedConeT::NonnegativeConeT(m - row_thrust),
        ];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(cfg.max_iter)
            .build()
            .map_err(|e| MpcError::Solver(format!("settings: {e:?}")))?;
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
            .map_err(|e| MpcError::Solver(format!("{e:?}")))?;
        if !solver.is_data_update_allowed() {
            return Err(MpcError::Solver(
                "clarabel refuses data updates (presolve or dropped zeros)".into(),
            ));
        }
        Ok(Qp {
            n,
            n_spheres: spheres.len(),
            axis,
            kp,
            kd,
            limits,
            weights: (qt, qn, qs),
            spheres: spheres.to_vec(),
            delta,
            solver,
            sphere_val: vec![0.0; sphere_nz.len()],
            sphere_nz,
            b,
            q,
            row_jerk,
            row_slope,
            row_sphere,
        })
    }

    /// Solve for the input; on success write w_1..w_N into `w` and p_1..p_N into `p`
    /// (both of length N).
    pub fn solve(
        &mut self,
        inp: &QpInput,
        w: &mut [Vector3<f64>],
        p: &mut [Vector3<f64>],
    ) -> Result<QpStats, MpcError> {
        let n = self.n;
        let (kp, kd) = (self.kp, self.kd);
        // b: dynamics of the first knot, jerk and slope rows involving data, spheres
        let y0 = kp * (inp.p0 - inp.w0) + kd * inp.v0;
        for i in 0..3 {
            let ax = &self.axis[i];
            let s1 = ax.phi * Vector3::new(inp.p0[i], inp.v0[i], inp.a0[i]) + ax.gamma0 * inp.w0[i];
            for c in 0..3 {
                self.b[3 * i + c] = s1[c];
            }
            for (s, sg) in [(0, 1.0), (1, -1.0)] {
                // jerk k = 0: +-y_1 <= J +- y_0
                self.b[self.row_jerk + 2 * i + s] = self.limits.jerk_step + sg * y0[i];
                // slope k = 0: +-w_1 <= S +- (2 w_0 - w_-1); k = 1: +-(w_2 - 2 w_1) <= S -+ w_0
                self.b[self.row_slope + 2 * i + s] =
                    self.limits.slope_step + sg * (2.0 * inp.w0[i] - inp.w_prev[i]);
                self.b[self.row_slope + 6 + 2 * i + s] = self.limits.slope_step - sg * inp.w0[i];
            }
        }
        for k in 1..=n {
            for (j, s) in self.spheres.iter().enumerate() {
                let idx = (k - 1) * self.n_spheres + j;
                let nrm = inp.sphere_normals[idx];
                for i in 0..3 {
                    self.sphere_val[3 * idx + i] = -nrm[i];
                }
                self.b[self.row_sphere + idx] = -nrm.dot(&s.center) - s.radius - self.delta;
            }
        }
        // q: gradient of the cost at z = 0
        let (qt, qn, qs) = self.weights;
        for k in 1..=n {
            for i in 0..3 {
                let mut g = -2.0 * qt * inp.target[i];
                if k == n {
                    g -= 2.0 * qn * inp.target[i];
                }
                if k == 1 {
                    g -= 2.0 * qs * inp.w0[i];
                }
                self.q[iw(k, i)] = g;
            }
        }
        let solved = update_and_solve(
            &mut self.solver,
            &self.b,
            &self.q,
            &self.sphere_nz,
            &self.sphere_val,
        )
        .map_err(MpcError::Solver)?;
        let sol = &self.solver.solution;
        if solved {
            for k in 1..=n {
                w[k - 1] = Vector3::new(sol.x[iw(k, 0)], sol.x[iw(k, 1)], sol.x[iw(k, 2)]);
                p[k - 1] = Vector3::new(sol.x[ip(k, 0)], sol.x[ip(k, 1)], sol.x[ip(k, 2)]);
            }
        }
        Ok(QpStats {
            iterations: sol.iterations,
            solved,
            slack: if solved {
                sol.x[PER_KNOT * n].max(0.0)
            } else {
                0.0
            },
            status: sol.status,
        })
    }
}

/// Update a built clarabel problem in place (b, q and the A entries at `nz`, CSC order)
/// and solve it: whether it solved to a finite point (`Err`: the update was refused).
/// Shared by this QP and the CBF filter's (`crate::cbf::qp`).
#[allow(clippy::ptr_arg)] // clarabel's updates take the Vec
pub(crate) fn update_and_solve(
    solver: &mut DefaultSolver<f64>,
    b: &Vec<f64>,
    q: &Vec<f64>,
    nz: &[usize],
    val: &[f64],
) -> Result<bool, String> {
    let err = |e| format!("data update: {e:?}");
    solver.update_b(b).map_err(err)?;
    solver.update_q(q).map_err(err)?;
    if !nz.is_empty() {
        solver
            .update_A(&std::iter::zip(nz.iter(), val.iter()))
            .map_err(err)?;
    }
    solver.solve();
    let sol = &solver.solution;
    Ok(matches!(
        sol.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    ) && sol.x.iter().all(|x| x.is_finite()))
}
