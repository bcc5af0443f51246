//! The VTOL model of eq. 2 (z down, thrust along -b3) and the ideal RK4 plant.
//!
//! # Example
//!
//! The ideal plant holds a hover under T = m g:
//! ```
//! use uav_erg::model::{Command, IdealPlant, Plant, State};
//! use uav_erg::params::Vehicle;
//! let v = Vehicle::paper();
//! let x0 = State::at_rest(nalgebra::Vector3::new(0.0, 0.0, -5.0), 0.3);
//! let mut plant = IdealPlant::new(&v, x0, 1e-3);
//! let hover = Command { thrust: v.m * v.g, torque: nalgebra::Vector3::zeros() };
//! for _ in 0..1000 {
//!     plant.advance(&hover, 1e-3);
//! }
//! assert!((plant.state().p - x0.p).norm() < 1e-9);
//! ```

#[cfg(not(feature = "std"))]
use crate::nostd::*;
use crate::params::Vehicle;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// e3 = (0, 0, 1): down.
pub const E3: Vector3<f64> = Vector3::new(0.0, 0.0, 1.0);

/// The state x = [p, p', q, omega] of Problem 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Position p \[m\], world frame.
    pub p: Vector3<f64>,
    /// Velocity p' [m/s], world frame.
    pub v: Vector3<f64>,
    /// Attitude q: body to world, Hamilton, scalar first.
    pub q: UnitQuaternion<f64>,
    /// Body angular velocity omega [rad/s].
    pub omega: Vector3<f64>,
}

impl State {
    /// At rest at `p` with yaw `yaw` \[rad\] (rotation about e3).
    pub fn at_rest(p: Vector3<f64>, yaw: f64) -> Self {
        State {
            p,
            v: Vector3::zeros(),
            q: yaw_quaternion(yaw),
            omega: Vector3::zeros(),
        }
    }

    /// True if every component is finite.
    pub fn is_finite(&self) -> bool {
        self.p
            .iter()
            .chain(self.v.iter())
            .chain(self.omega.iter())
            .all(|x| x.is_finite())
            && self.q.coords.iter().all(|x| x.is_finite())
    }
}

/// q_theta = (cos theta/2, sin theta/2 e3) (App. A).
#[inline]
pub fn yaw_quaternion(theta: f64) -> UnitQuaternion<f64> {
    let (s, c) = sin_cos(0.5 * theta);
    UnitQuaternion::new_unchecked(Quaternion::new(c, 0.0, 0.0, s))
}

/// (sin x, cos x). On |x| <= 3 pi/4 (half of any wrapped yaw) the FreeBSD/fdlibm
/// k_sin.c / k_cos.c kernels (error below 1 ulp) with the one-step reduction
/// x = +-(pi/2 - y) beyond pi/4; elsewhere the platform's `sin_cos`. The per-sample
/// path calls it once; the platform's version spends about three times as many
/// instructions. Same function, results equal to the last bit or one ulp apart.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
    const PIO2_LO: f64 = f64::from_bits(0x3c91_a626_3314_5c07); // pi/2 - FRAC_PI_2
    let ax = x.abs();
    if ax <= FRAC_PI_4 {
        return (k_sin(x, 0.0, false), k_cos(x, 0.0));
    }
    if ax <= 3.0 * FRAC_PI_4 {
        // y = pi/2 - |x| as hi + lo: FRAC_PI_2 - |x| is exact (Sterbenz), then two-sum
        let a = FRAC_PI_2 - ax;
        let hi = a + PIO2_LO;
        let bb = hi - a;
        let lo = (a - (hi - bb)) + (PIO2_LO - bb);
        let s = k_cos(hi, lo);
        return (if x < 0.0 { -s } else { s }, k_sin(hi, lo, true));
    }
    x.sin_cos()
}

// Coefficients of k_sin.c (S) and k_cos.c (C), by their bits.
const S1: f64 = f64::from_bits(0xbfc5_5555_5555_5549);
const S2: f64 = f64::from_bits(0x3f81_1111_1110_f8a6);
const S3: f64 = f64::from_bits(0xbf2a_01a0_19c1_61d5);
const S4: f64 = f64::from_bits(0x3ec7_1de3_57b1_fe7d);
const S5: f64 = f64::from_bits(0xbe5a_e5e6_8a2b_9ceb);
const S6: f64 = f64::from_bits(0x3de5_d93a_5acf_d57c);
const C1: f64 = f64::from_bits(0x3fa5_5555_5555_554c);
const C2: f64 = f64::from_bits(0xbf56_c16c_16c1_5177);
const C3: f64 = f64::from_bits(0x3efa_01a0_19cb_1590);
const C4: f64 = f64::from_bits(0xbe92_7e4f_809c_52ad);
const C5: f64 = f64::from_bits(0x3e21_ee9e_bdb4_b1c4);
const C6: f64 = f64::from_bits(0xbda8_fae9_be88_38d4);

/// sin(x + y) for |x| <= pi/4, y the tail of x (k_sin.c).
#[inline(always)]
fn k_sin(x: f64, y: f64, tail: bool) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    if tail {
        x - ((z * (0.5 * y - v * r) - y) - v * S1)
    } else {
        x + v * (S1 + z * r)
    }
}

/// cos(x + y) for |x| <= pi/4, y the tail of x (k_cos.c).
#[inline(always)]
fn k_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

/// Yaw of q: the rotation about e3 of the body x axis projected on the horizontal plane.
pub fn yaw_of(q: &UnitQuaternion<f64>) -> f64 {
    let (bx_x, bx_y) = heading(q);
    bx_y.atan2(bx_x)
}

/// The horizontal components (x, y) of b_x = R(q) e1, the first column of eq. 1.
#[inline]
fn heading(q: &UnitQuaternion<f64>) -> (f64, f64) {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z))
}

/// The attitudes whose yaw ([`yaw_of`]) is within `tol` of `phi`, tested without the
/// atan2: |wrap(yaw - phi)| < tol <=> cos(yaw - phi) > cos(tol) for tol in (0, pi), and
/// cos(yaw - phi) |h| = h . (cos phi, sin phi) for the horizontal heading h = R(q) e1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct YawBand {
    cos_phi: f64,
    sin_phi: f64,
    cos_tol: f64,
}

impl YawBand {
    pub fn new(phi: f64, tol: f64) -> Self {
        let (sin_phi, cos_phi) = phi.sin_cos();
        YawBand {
            cos_phi,
            sin_phi,
            cos_tol: tol.cos(),
        }
    }

    /// |wrap(yaw_of(q) - phi)| < tol (false for a vertical body x axis, where the yaw
    /// is undefined).
    #[inline]
    pub fn contains(&self, q: &UnitQuaternion<f64>) -> bool {
        let (hx, hy) = heading(q);
        hx * self.cos_phi + hy * self.sin_phi > self.cos_tol * (hx * hx + hy * hy).sqrt()
    }
}

/// \[v\]x, the cross-product matrix.
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// R(q) = I + 2 q_R \[q_I\]x + 2 \[q_I\]x^2 (eq. 1).
#[inline]
pub fn rotation(q: &Quaternion<f64>) -> Matrix3<f64> {
    let s = skew(&q.imag());
    Matrix3::identity() + 2.0 * q.w * s + 2.0 * s * s
}

/// b3 = R(q) e3, the third column of eq. 1: (2 h_x, 2 h_y, 1 - 2 h_z) with
/// h = [`third_column_parts`]`(q)`.
#[inline]
pub fn third_column(q: &Quaternion<f64>) -> Vector3<f64> {
    let h = third_column_parts(q);
    Vector3::new(2.0 * h.x, 2.0 * h.y, 1.0 - 2.0 * h.z)
}

/// (x z + w y, y z - w x, x^2 + y^2): the products [`third_column`] is made of (for a
/// caller that folds its factor 2 into its own constants).
#[inline(always)]
pub fn third_column_parts(q: &Quaternion<f64>) -> Vector3<f64> {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    Vector3::new(x * z + w * y, y * z - w * x, x * x + y * y)
}

/// Wrap an angle to (-pi, pi].
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if a > -PI && a <= PI {
        return a; // the usual case on the per-sample path: no fmod
    }
    let mut x = (a + PI).rem_euclid(TAU) - PI;
    if x <= -PI {
        x += TAU;
    }
    x
}

/// Actuator command: thrust T >= 0 along -b3 \[N\] and body torque tau [N m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    pub thrust: f64,
    pub torque: Vector3<f64>,
}

/// A plant the closed loop can fly: the ideal model here, rapier in the harness.
pub trait Plant {
    /// The current state.
    fn state(&self) -> State;
    /// Hold `cmd` for `dt` seconds (zero-order hold) and advance.
    fn advance(&mut self, cmd: &Command, dt: f64);
    /// Whether this plant models its own actuators. false (the default: the ideal model,
    /// rapier's rigid body): the design limits are the actuators, and the closed loop
    /// saturates the commands at T_max and tau_max before the plant
    /// ([`crate::sim::saturate`]). true (the harness's quadrotor: mixer and rotors): the
    /// plant receives the controller's commands as they are and saturates where its
    /// actuators do; tau_max is then a design limit below what the rotors can do, not a
    /// clamp.
    fn models_actuators(&self) -> bool {
        false
    }
}

/// Time derivative of eq. 2, with q' = 1/2 q (x) (0, omega) (eq. 3); p' = v is not
/// stored (RK4 combines it in closed form, see [`Dynamics::rk4`]).
#[derive(Debug, Clone, Copy)]
struct Deriv {
    a: Vector3<f64>,
    /// 2 q'.
    qd2: Quaternion<f64>,
    wd: Vector3<f64>,
}

/// The rigid-body dynamics of eq. 2, precomputed J^-1. Built by [`Dynamics::new`]
/// only: a diagonal J (the usual principal-axes inertia) is detected there and
/// omega' is then taken in Euler's form (fewer operations, a shorter dependency chain).
#[derive(Debug, Clone)]
pub struct Dynamics {
    pub m: f64,
    pub g: f64,
    pub j: Matrix3<f64>,
    pub j_inv: Matrix3<f64>,
    /// For a diagonal J: (1/J_i, ((J2 - J3)/J1, (J3 - J1)/J2, (J1 - J2)/J3)).
    euler: Option<(Vector3<f64>, Vector3<f64>)>,
}

impl Dynamics {
    pub fn new(v: &Vehicle) -> Self {
        let j_inv = v.j.try_inverse().unwrap_or_else(Matrix3::zeros);
        let off_zero =
            (0..3).all(|i| (0..3).all(|k| i == k || (v.j[(i, k)] == 0.0 && j_inv[(i, k)] == 0.0)));
        let (j1, j2, j3) = (v.j[(0, 0)], v.j[(1, 1)], v.j[(2, 2)]);
        Dynamics {
            m: v.m,
            g: v.g,
            j: v.j,
            j_inv,
            euler: off_zero.then(|| {
                (
                    j_inv.diagonal(),
                    Vector3::new((j2 - j3) / j1, (j3 - j1) / j2, (j1 - j2) / j3),
                )
            }),
        }
    }

    /// One classical RK4 step of length dt, command held; quaternion renormalized.
    #[inline(always)]
    pub fn rk4(&self, x: &State, cmd: &Command, dt: f64) -> State {
        // the inertia's form is chosen once per step, not in each of the four stages
        match &self.euler {
            Some((jid, e)) => {
                // Euler's equations: J_1 omega_1' = (J_2 - J_3) omega_2 omega_3 + tau_1, ...
                let tj = cmd.torque.component_mul(jid);
                let prod = |w: &Vector3<f64>| Vector3::new(w.y * w.z, w.z * w.x, w.x * w.y);
                self.rk4_with(
                    x,
                    cmd,
                    dt,
                    |w| tj + e.component_mul(&prod(w)),
                    // omega0 + c omega'(w) as (omega0 + c tj) + (c e) o prod(w): the sum
                    // in brackets waits for nothing, two products and one sum for w
                    |w0, c, w, _| (w0 + c * tj) + (c * e).component_mul(&prod(w)),
                )
            }
            None => self.rk4_with(
                x,
                cmd,
                dt,
                |w| self.j_inv * (cmd.torque - w.cross(&(self.j * w))),
                |w0, c, _, wd| w0 + c * wd,
            ),
        }
    }

    /// RK4 with omega' = `omega_dot(omega)` (J omega' = -omega x J omega + tau, eq. 2);
    /// `omega_stage(omega0, c, w, omega_dot(w))` is a stage's omega0 + c omega_dot(w).
    #[inline(always)]
    fn rk4_with(
        &self,
        x: &State,
        cmd: &Command,
        dt: f64,
        omega_dot: impl Fn(&Vector3<f64>) -> Vector3<f64>,
        omega_stage: impl Fn(&Vector3<f64>, f64, &Vector3<f64>, &Vector3<f64>) -> Vector3<f64>,
    ) -> State {
        let t_m = cmd.thrust / self.m;
        let (t2, g_t) = (2.0 * t_m, self.g - t_m);
        let deriv = |q: &Quaternion<f64>, w: &Vector3<f64>| {
            // eq. 2: m p'' = m g e3 - T R(q) e3, R(q) e3 the third column of eq. 1, with
            // its factor 2 in 2 T/m and g - T/m, both taken once per step
            let h = third_column_parts(q);
            let a = Vector3::new(-t2 * h.x, -t2 * h.y, g_t + t2 * h.z);
            // eq. 3: [q_R'; q_I'] = 1/2 E(q) omega = 1/2 q (x) (0, omega); qd2 is
            // q (x) (0, omega) = 2 q', written out (the 1/2 goes into the step lengths)
            let (h, x, y, z) = (q.w, q.i, q.j, q.k);
            let qd2 = Quaternion::new(
                -(x * w.x + y * w.y + z * w.z),
                h * w.x + y * w.z - z * w.y,
                h * w.y + z * w.x - x * w.z,
                h * w.z + x * w.y - y * w.x,
            );
            Deriv {
                a,
                qd2,
                wd: omega_dot(w),
            }
        };
        let (p, v, q, w) = (x.p, x.v, *x.q.quaternion(), x.omega);
        let (h2, h4) = (0.5 * dt, 0.25 * dt);
        let k1 = deriv(&q, &w);
        let w2 = omega_stage(&w, h2, &w, &k1.wd);
        let k2 = deriv(&(q + k1.qd2 * h4), &w2);
        let w3 = omega_stage(&w, h2, &w2, &k2.wd);
        let k3 = deriv(&(q + k2.qd2 * h4), &w3);
        let k4 = deriv(&(q + k3.qd2 * h2), &omega_stage(&w, dt, &w3, &k3.wd));
        let s = dt / 6.0;
        // p' = v is linear: with k1.v = v, k2.v = v + dt/2 k1.a, k3.v = v + dt/2 k2.a,
        // k4.v = v + dt k3.a, RK4's dt/6 (k1.v + 2 k2.v + 2 k3.v + k4.v) is exactly
        // dt v + dt^2/6 (k1.a + k2.a + k3.a)
        let p1 = p + dt * (v + s * (k1.a + k2.a + k3.a));
        let v1 = v + s * (k1.a + 2.0 * (k2.a + k3.a) + k4.a);
        let q1 = q + (k1.qd2 + (k2.qd2 + k3.qd2) * 2.0 + k4.qd2) * (0.5 * s);
        let w1 = w + s * (k1.wd + 2.0 * (k2.wd + k3.wd) + k4.wd);
        State {
            p: p1,
            v: v1,
            q: UnitQuaternion::new_unchecked(q1 * unit_scale(q1.norm_squared())),
            omega: w1,
        }
    }
}

/// 1/sqrt(n2), the factor that renormalizes a quaternion of squared norm n2. Within
/// 1e-8 of 1 (an RK4 step of the plant leaves |q|^2 - 1 near 1e-15) one Newton step
/// from 1, (3 - n2)/2, is exact to rounding (relative error 3/8 (n2 - 1)^2 < 4e-17)
/// and keeps a square root and a division off the plant's dependency chain; farther
/// from 1, the exact form.
#[inline(always)]
fn unit_scale(n2: f64) -> f64 {
    let e = n2 - 1.0;
    if e.abs() < 1e-8 {
        1.0 - 0.5 * e
    } else {
        1.0 / n2.sqrt()
    }
}

/// The ideal plant: eq. 2 integrated by RK4 with a fixed internal step.
#[derive(Debug, Clone)]
pub struct IdealPlant {
    pub dynamics: Dynamics,
    pub state: State,
    /// Internal RK4 step \[s\]; `advance(dt)` takes ceil(dt / max_step) equal sub-steps.
    pub max_step: f64,
}

impl IdealPlant {
    pub fn new(vehicle: &Vehicle, state: State, max_step: f64) -> Self {
        IdealPlant {
            dynamics: Dynamics::new(vehicle),
            state,
            max_step,
        }
    }
}

impl Plant for IdealPlant {
    #[inline]
    fn state(&self) -> State {
        self.state
    }

    #[inline(always)]
    fn advance(&mut self, cmd: &Command, dt: f64) {
        if dt <= self.max_step {
            // ceil(dt / max_step) = 1: the usual case (plant step = controller step)
            self.state = self.dynamics.rk4(&self.state, cmd, dt);
            return;
        }
        let n = (dt / self.max_step).ceil().max(1.0) as usize;
        let h = dt / n as f64;
        for _ in 0..n {
            self.state = self.dynamics.rk4(&self.state, cmd, h);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_matches_nalgebra() {
        let q = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
        let r = rotation(q.quaternion());
        assert!((r - q.to_rotation_matrix().into_inner()).norm() < 1e-12);
    }

    #[test]
    fn third_column_is_r_e3() {
        let q = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
        assert!((third_column(q.quaternion()) - rotation(q.quaternion()) * E3).norm() < 1e-14);
    }

    #[test]
    fn hover_is_an_equilibrium() {
        let v = Vehicle::paper();
        let d = Dynamics::new(&v);
        let x = State::at_rest(Vector3::new(1.0, 2.0, 3.0), 0.4);
        let cmd = Command {
            thrust: v.m * v.g,
            torque: Vector3::zeros(),
        };
        let y = d.rk4(&x, &cmd, 0.01);
        assert!((y.p - x.p).norm() < 1e-12 && y.v.norm() < 1e-12);
    }

    #[test]
    fn free_spin_conserves_energy_and_momentum() {
        let v = Vehicle::paper();
        let d = Dynamics::new(&v);
        let mut x = State::at_rest(Vector3::zeros(), 0.0);
        x.omega = Vector3::new(1.0, 2.0, 3.0);
        let e0 = 0.5 * x.omega.dot(&(v.j * x.omega));
        let h0 = x.q * (v.j * x.omega);
        let cmd = Command {
            thrust: 0.0,
            torque: Vector3::zeros(),
        };
        for _ in 0..1000 {
            x = d.rk4(&x, &cmd, 1e-3);
        }
        let e1 = 0.5 * x.omega.dot(&(v.j * x.omega));
        let h1 = x.q * (v.j * x.omega);
        assert!((e1 - e0).abs() < 1e-9 * e0);
        assert!((h1 - h0).norm() < 1e-9);
    }

    #[test]
    fn sin_cos_matches_the_platform_to_one_ulp() {
        use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
        let mut rng = crate::rng::SplitMix64::new(5);
        let ulp = |a: f64, b: f64| (a.to_bits() as i64 - b.to_bits() as i64).abs();
        let mut xs: Vec<f64> = (0..300_000).map(|_| rng.range(-2.5, 2.5)).collect();
        xs.extend((0..50_000).map(|_| FRAC_PI_2 - rng.uniform() * 1e-6));
        xs.extend([
            0.0, -0.0, 1e-300, FRAC_PI_4, -FRAC_PI_4, FRAC_PI_2, -FRAC_PI_2,
        ]);
        xs.extend([3.0 * FRAC_PI_4, PI, -PI, 10.0, -1e6]);
        for x in xs {
            let ((s, c), (s0, c0)) = (sin_cos(x), x.sin_cos());
            assert!(
                ulp(s, s0) <= 1 && ulp(c, c0) <= 1,
                "sin_cos({x:e}) = ({s:e}, {c:e}), platform ({s0:e}, {c0:e})"
            );
        }
        assert!(sin_cos(f64::NAN).0.is_nan());
    }

    #[test]
    fn yaw_band_is_the_wrapped_yaw_error_test() {
        let mut rng = crate::rng::SplitMix64::new(3);
        let (mut inside, mut outside) = (0, 0);
        for _ in 0..20_000 {
            let phi = rng.range(-4.0, 4.0);
            let tol = rng.range(1e-3, 3.0);
            let band = YawBand::new(phi, tol);
            // attitudes near the band's edge: yaw = phi +- tol (1 + small), tilted
            let yaw = phi + tol * rng.range(-1.1, 1.1);
            let q =
                UnitQuaternion::from_euler_angles(rng.range(-0.5, 0.5), rng.range(-0.5, 0.5), yaw);
            let err = wrap_angle(yaw_of(&q) - phi).abs();
            if (err - tol).abs() > 1e-9 {
                assert_eq!(
                    band.contains(&q),
                    err < tol,
                    "phi {phi} tol {tol} yaw {yaw}"
                );
                inside += usize::from(err < tol);
                outside += usize::from(err >= tol);
            }
        }
        assert!(inside > 1_000 && outside > 1_000, "{inside} {outside}");
    }

    #[test]
    fn unit_scale_is_the_inverse_norm() {
        for n2 in [
            1.0,
            1.0 + 1e-15,
            1.0 - 3e-12,
            1.0 + 9.9e-9,
            1.0 - 9.9e-9,
            1.5,
            0.25,
            4.0,
        ] {
            let exact = 1.0 / f64::sqrt(n2);
            assert!((unit_scale(n2) - exact).abs() <= 2.0 * f64::EPSILON, "{n2}");
        }
    }

    #[test]
    fn wrap() {
        use std::f64::consts::PI;
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
    }
}
