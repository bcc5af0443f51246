//! The high-order (exponential) control barrier function conditions of the filter: one
//! half-space g^T a >= beta in the commanded acceleration a per wall and per sphere.
//!
//! The filter treats the pre-stabilized position dynamics as the double integrator
//! p'' = a (a = the commanded acceleration of eq. 10, -kp (p - w) - kd p'), so a
//! position constraint h(p) >= 0 has relative degree 2. With the exponential CBF of
//! Nguyen and Sreenath (2016) / the HOCBF of Xiao and Belta (2019) with linear class-K
//! functions k1 s, k2 s:
//!
//!   psi_0 = h,  psi_1 = h' + k1 h,  psi_2 = psi_1' + k2 psi_1 = h'' + (k1 + k2) h' + k1 k2 h >= 0.
//!
//! If psi_0(0) >= 0 and psi_1(0) >= 0, keeping psi_2 >= 0 at every instant keeps
//! psi_1 >= 0 and then h >= 0 (each psi_i' >= -k_{i+1} psi_i, Gronwall): the set
//! {h >= 0} is forward invariant for the double integrator. The characteristic
//! polynomial of psi_2 = 0 is (s + k1)(s + k2): real negative roots, so h approaches
//! the boundary without crossing it.
//!
//! Constraint sets: those of `Scenario::params` as the design holds them (walls and
//! spheres inflated by the vehicle's bounding radius), with the margin delta of the ERG
//! and the MPC (the same configuration-space set as `crate::mpc::qp` rows 6-7).

use nalgebra::Vector3;
use uav_erg::params::{Sphere, Wall};

/// One barrier condition g^T a >= beta on the commanded acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Halfspace {
    pub g: Vector3<f64>,
    pub beta: f64,
    /// The barrier value h at the state \[m\] (diagnostics, tests).
    pub h: f64,
}

impl Halfspace {
    /// g^T a - beta (>= 0 when a satisfies the condition) [m/s^2].
    pub fn residual(&self, a: &Vector3<f64>) -> f64 {
        self.g.dot(a) - self.beta
    }
}

/// Class-K gains k1, k2 [1/s] of psi_1 = h' + k1 h and psi_2 = psi_1' + k2 psi_1.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Gains {
    pub k1: f64,
    pub k2: f64,
}

/// Wall c^T p + d >= delta (|c| = 1 after normalizing): h = c^T p + d - delta,
/// h' = c^T v, h'' = c^T a, so psi_2 >= 0 is
///   c^T a >= -(k1 + k2) c^T v - k1 k2 h.
pub fn wall(w: &Wall, delta: f64, k: &Gains, p: &Vector3<f64>, v: &Vector3<f64>) -> Halfspace {
    let n = w.c.norm().max(f64::MIN_POSITIVE);
    let c = w.c / n;
    let h = c.dot(p) + w.d / n - delta;
    Halfspace {
        g: c,
        beta: -(k.k1 + k.k2) * c.dot(v) - k.k1 * k.k2 * h,
        h,
    }
}

/// Sphere |p - p0| >= R + delta, with the distance form h = rho - R - delta,
/// rho = |p - p0|, n = (p - p0)/rho (the same units as the wall's h, so one pair of
/// gains serves both):
///   h'  = n^T v,
///   h'' = n^T a + (|v|^2 - (n^T v)^2) / rho   (n' = (v - n n^T v)/rho),
/// so psi_2 >= 0 is
///   n^T a >= -(|v|^2 - (n^T v)^2)/rho - (k1 + k2) n^T v - k1 k2 h.
/// The curvature term (the tangential speed's centripetal part, >= 0) relaxes the
/// condition: flying past a sphere curves away from it. At the centre (rho = 0, never on
/// an admissible state) n = -e1 and the curvature term is dropped, as the MPC's normals.
pub fn sphere(s: &Sphere, delta: f64, k: &Gains, p: &Vector3<f64>, v: &Vector3<f64>) -> Halfspace {
    let d = p - s.center;
    let rho = d.norm();
    let (n, curv) = if rho > 1e-12 {
        let n = d / rho;
        let nv = n.dot(v);
        (n, (v.norm_squared() - nv * nv).max(0.0) / rho)
    } else {
        (-Vector3::x(), 0.0)
    };
    let h = rho - s.radius - delta;
    Halfspace {
        g: n,
        beta: -curv - (k.k1 + k.k2) * n.dot(v) - k.k1 * k.k2 * h,
        h,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sphere's h'' formula against a finite difference of h along p'' = a.
    #[test]
    fn sphere_second_derivative_matches_finite_differences() {
        let s = Sphere {
            center: Vector3::new(1.0, -2.0, 0.5),
            radius: 3.0,
        };
        let (p, v, a) = (
            Vector3::new(6.0, 1.0, -1.0),
            Vector3::new(-1.5, 2.0, 0.3),
            Vector3::new(0.4, -0.7, 1.1),
        );
        let h = |t: f64| -> f64 { (p + v * t + a * (0.5 * t * t) - s.center).norm() };
        let dt = 1e-4;
        let fd = (h(dt) - 2.0 * h(0.0) + h(-dt)) / (dt * dt);
        let k = Gains { k1: 0.0, k2: 0.0 };
        // with k = 0: g^T a - beta = n^T a + curvature = h''
        let hs = sphere(&s, 0.0, &k, &p, &v);
        assert!(
            (hs.residual(&a) - fd).abs() < 1e-5,
            "{} vs {fd}",
            hs.residual(&a)
        );
    }

    #[test]
    fn wall_condition_is_the_second_order_barrier() {
        let w = Wall {
            c: Vector3::new(0.0, -2.0, 0.0), // not normalized on purpose
            d: 60.0,
        };
        let k = Gains { k1: 1.0, k2: 2.0 };
        let (p, v) = (Vector3::new(0.0, 20.0, 0.0), Vector3::new(0.0, 3.0, 0.0));
        let hs = wall(&w, 1.0, &k, &p, &v);
        // h = 30 - 20 - 1 = 9, h' = -3: c^T a >= 3 * 3 - 2 * 9 = -9
        assert!((hs.h - 9.0).abs() < 1e-12);
        assert!((hs.beta - (-9.0)).abs() < 1e-12);
        assert!((hs.g - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-15);
    }
}
