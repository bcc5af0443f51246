//! The prediction model of the MPC reference governor and the linear forms of its
//! constraints.
//!
//! Model: the pre-stabilized outer loop of eq. 10, p'' = -kp (p - w) - kd p', three
//! decoupled axes, extended per axis by the lag of the achieved acceleration a behind the
//! commanded one: a' = (-kp (p - w) - kd v - a) / tau. Reason (measured): with the
//! paper's gains the attitude loop is overdamped, its dominant pole is near
//! -(hp/2)/hd (about -3 rad/s), so the thrust direction lags the command by
//! tau_h = 2 hd / hp = 0.34 s; a 6-state model without it let the MPC overshoot its
//! wall margin by 0.36 m and limit-cycle at the wall. The vertical axis (thrust
//! magnitude, applied at once) uses tau_v = one controller period. Per axis the state
//! is (p, v, a): 9 states in all (6 of the outer loop, 3 of the lag).
//!
//! Input parametrization (a decision, see the module doc of [`super`]): w is
//! piecewise LINEAR between knots spaced `knot_s` apart (first-order hold), so the
//! commanded thrust direction never jumps. The discretization is exact for that
//! input: with the augmented state (p, v, a, w, d), w' = d / Ts, d' = 0,
//! exp(M Ts) gives s_{k+1} = Phi s_k + Gamma0 w_k + Gamma1 w_{k+1}.
//! At the controller rate the cascade sees the line sampled every `erg_step`
//! (zero-order hold of 1 ms samples), an O(erg_step) difference.

use nalgebra::{Matrix3, SMatrix, Vector3};

/// Exact discretization of one axis over one knot interval (first-order hold in w).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisModel {
    pub phi: Matrix3<f64>,
    pub gamma0: Vector3<f64>,
    pub gamma1: Vector3<f64>,
}

impl AxisModel {
    /// Discretize p'' = a, a' = (-kp (p - w) - kd p' - a) / tau over `ts` seconds with w
    /// linear in time.
    pub fn new(kp: f64, kd: f64, tau: f64, ts: f64) -> Self {
        let mut m = SMatrix::<f64, 5, 5>::zeros();
        m[(0, 1)] = 1.0;
        m[(1, 2)] = 1.0;
        m[(2, 0)] = -kp / tau;
        m[(2, 1)] = -kd / tau;
        m[(2, 2)] = -1.0 / tau;
        m[(2, 3)] = kp / tau;
        m[(3, 4)] = 1.0 / ts;
        let e = (m * ts).exp();
        let phi = Matrix3::from_fn(|i, k| e[(i, k)]);
        // s_{k+1} = Phi s_k + E[:,3] w_k + E[:,4] (w_{k+1} - w_k)
        let ea = Vector3::from_fn(|i, _| e[(i, 3)]);
        let eb = Vector3::from_fn(|i, _| e[(i, 4)]);
        AxisModel {
            phi,
            gamma0: ea - eb,
            gamma1: eb,
        }
    }

    /// One prediction step of one axis, s = (p, v, a).
    pub fn next(&self, s: Vector3<f64>, w0: f64, w1: f64) -> Vector3<f64> {
        self.phi * s + self.gamma0 * w0 + self.gamma1 * w1
    }
}

/// An inner polytopic approximation {y : h_f^T y <= offset} of the ball |y| <= radius:
/// 14 facets, the 6 axis directions and the 8 cube diagonals (a truncated octahedron
/// shape), with one offset scaled so that every vertex lies inside the ball.
#[derive(Debug, Clone, PartialEq)]
pub struct BallPolytope {
    /// Unit facet normals.
    pub normals: Vec<Vector3<f64>>,
    /// Common offset: every vertex has norm <= radius.
    pub offset: f64,
    /// The radius of the ball it approximates.
    pub radius: f64,
}

impl BallPolytope {
    pub fn new(radius: f64) -> Self {
        let mut normals = Vec::with_capacity(14);
        for i in 0..3 {
            for s in [1.0, -1.0] {
                let mut n = Vector3::zeros();
                n[i] = s;
                normals.push(n);
            }
        }
        for sx in [1.0, -1.0] {
            for sy in [1.0, -1.0] {
                for sz in [1.0, -1.0] {
                    normals.push(Vector3::new(sx, sy, sz) / 3f64.sqrt());
                }
            }
        }
        let reach = max_vertex_norm(&normals);
        BallPolytope {
            normals,
            offset: radius / reach,
            radius,
        }
    }

    /// The polytope's vertices (for tests and documentation).
    pub fn vertices(&self) -> Vec<Vector3<f64>> {
        vertices(&self.normals, self.offset)
    }
}

/// Vertices of {y : n_f^T y <= offset}: all feasible intersections of three facets.
fn vertices(normals: &[Vector3<f64>], offset: f64) -> Vec<Vector3<f64>> {
    let mut out = Vec::new();
    let n = normals.len();
    for a in 0..n {
        for b in a + 1..n {
            for c in b + 1..n {
                let m = nalgebra::Matrix3::from_rows(&[
                    normals[a].transpose(),
                    normals[b].transpose(),
                    normals[c].transpose(),
                ]);
                if m.determinant().abs() < 1e-9 {
                    continue;
                }
                if let Some(y) = m.lu().solve(&Vector3::repeat(offset)) {
                    if normals.iter().all(|h| h.dot(&y) <= offset * (1.0 + 1e-9)) {
                        out.push(y);
                    }
                }
            }
        }
    }
    out
}

fn max_vertex_norm(normals: &[Vector3<f64>]) -> f64 {
    vertices(normals, 1.0)
        .iter()
        .map(|v| v.norm())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn foh_discretization_matches_fine_integration() {
        let (kp, kd, tau, ts) = (1.0966, 1.4661, 0.34, 0.2);
        let m = AxisModel::new(kp, kd, tau, ts);
        let (s0, w0, w1) = (Vector3::new(0.3, -0.7, 0.4), 1.0, 2.5);
        // RK4 with 20000 steps of the continuous system, w linear in t
        let f = |s: Vector3<f64>, t: f64| {
            let w = w0 + (w1 - w0) * t / ts;
            Vector3::new(s.y, s.z, (-kp * (s.x - w) - kd * s.y - s.z) / tau)
        };
        let n = 20000;
        let h = ts / n as f64;
        let mut s = s0;
        for i in 0..n {
            let t = i as f64 * h;
            let k1 = f(s, t);
            let k2 = f(s + 0.5 * h * k1, t + 0.5 * h);
            let k3 = f(s + 0.5 * h * k2, t + 0.5 * h);
            let k4 = f(s + h * k3, t + h);
            s += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        assert!((m.next(s0, w0, w1) - s).norm() < 1e-10);
    }

    #[test]
    fn steady_state_is_an_equilibrium() {
        let m = AxisModel::new(1.0966, 1.4661, 1e-3, 0.2);
        let s = m.next(Vector3::new(2.0, 0.0, 0.0), 2.0, 2.0);
        assert!((s - Vector3::new(2.0, 0.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn polytope_is_inside_the_ball_and_touches_it() {
        let b = BallPolytope::new(9.81);
        let v = b.vertices();
        assert!(v.len() >= 14);
        let max = v.iter().map(|v| v.norm()).fold(0.0, f64::max);
        assert!((9.81 * (1.0 - 1e-9)..=9.81 * (1.0 + 1e-9)).contains(&max));
        // the inscribed radius is the offset: at least 80 % of the ball
        assert!(b.offset > 0.8 * 9.81, "{}", b.offset);
    }
}
