//! Trajectory-based dynamic safety margins: predict the nominal closed loop from the
//! current state with the applied reference (w, theta) held, take each constraint's
//! smallest slack along the prediction, and require the predicted state at the
//! horizon's end to be inside the set where every Lyapunov margin of
//! [`super::lyapunov`] is non-negative (the terminal condition).
//!
//! The prediction (README "Trajectory margins" gives the safety argument):
//! - grid step [`PREDICTION_STEP_S`], N = ceil(horizon_s / step) steps; at every grid
//!   point the cascade (eq. 10, 14, App. A) is evaluated at the predicted state, as the
//!   controller would;
//! - outer loop: with the attitude error zero, m p'' = m g e3 - T R(q) e3 is exactly
//!   e'' = -kp e - kd e' (e = p - w, section 4.1), so (e, e') is advanced by the exact
//!   discretization of that linear loop (Phi = exp(A h), Gamma = int_0^h exp(A s) ds B),
//!   and the attitude error's effect d = g e3 - T/m R(q) e3 + kp e + kd e' (|d| <=
//!   T/m 2 sin(alpha~/2)) enters as an input held over the step;
//! - inner loop: J omega' = -omega x J omega - hp q~_I - hd omega (eq. 2, 14) with the
//!   stiff damping implicit, (J + h hd I) omega+ = J omega + h (-hp q~_I - omega x J omega),
//!   and q+ = q (x) (1, h omega+ / 2) normalized (eq. 3). hd / J ~ 460 1/s on the paper's
//!   vehicle: an explicit step would need h < 4 ms, this one is stable for any h.
//! - the grid values are compared with the limits tightened by the prediction's error
//!   bound ([`Tightening`]), sampled for each design against the true closed loop (the
//!   ideal plant, RK4, the cascade held over erg_step) by `design::certificate`, and
//!   checked again by `tests/prediction.rs`.

use super::lyapunov::{self, Lyapunov};
use super::{Active, Margins};
use crate::control::{
    attitude_error, attitude_pd, cascade_yaw, error_angle_of, thrust_vector, thrust_vectoring_yaw,
    CascadeOutput,
};
pub use crate::design::certificate::Tightening;
use crate::design::Design;
use crate::error::ParamError;
use crate::model::{third_column, State};
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use nalgebra::{Matrix2, Matrix3, Quaternion, UnitQuaternion, Vector2, Vector3};

/// The prediction's grid step \[s\].
pub const PREDICTION_STEP_S: f64 = 0.01;

/// The prediction stops early at a checked grid point whose normalized Lyapunov
/// margin ([`terminal_fraction`]) is at least this: from there on the state stays in
/// the Lyapunov margins' invariant set, where every constraint holds (section 5).
pub const EARLY_STOP_FRACTION: f64 = 0.9;

/// Grid points between two checks of the early stop (the check costs a cascade and
/// the Lyapunov functions).
pub const EARLY_STOP_EVERY: usize = 10;

/// What the controller computes at one predicted state: the cascade (eq. 10, 14,
/// App. A) without the angle alpha~ (its acos is taken once, on the smallest q~_R).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    pub thrust: f64,
    pub torque: Vector3<f64>,
    /// q~ = q_C^* (x) q, q~_R >= 0 (E8).
    pub q_err: Quaternion<f64>,
}

impl Point {
    #[inline(always)]
    fn at(design: &Design, x: &State, w: &Vector3<f64>, q_theta: &UnitQuaternion<f64>) -> Point {
        let p = &design.params;
        let u = thrust_vector(&p.vehicle, &p.gains, x, w);
        let (thrust, q_c) = thrust_vectoring_yaw(&u, q_theta);
        let q_err = attitude_error(&q_c, &x.q);
        Point {
            thrust,
            torque: attitude_pd(&p.gains, &q_err, &x.omega),
            q_err,
        }
    }

    #[inline(always)]
    fn of(c: &CascadeOutput) -> Point {
        Point {
            thrust: c.thrust,
            torque: c.torque,
            q_err: c.q_err,
        }
    }
}

/// The per-call constants of the prediction.
#[derive(Debug, Clone, Copy)]
struct Predictor {
    h: f64,
    steps: usize,
    /// exp(A h) and int_0^h exp(A s) ds [0; 1] of e'' = -kp e - kd e'.
    phi: Matrix2<f64>,
    gam: Vector2<f64>,
    /// (J + h hd I)^-1 J and h (J + h hd I)^-1.
    wj: Matrix3<f64>,
    wh: Matrix3<f64>,
    /// The declared rotors' drag ([`Drag`]; None for the ideal body).
    drag: Option<Drag>,
}

/// The drag of the declared rotors as the prediction models it (`Params::rotors`; the
/// rotor model `rotors::aero` without the rotors' own dynamics): with the rotor speeds
/// of an even split of the thrust, w_i = sqrt(T / (4 k_f)), the H-forces sum to
/// -k_d (sum w_i) v_plane = -k_d 2 sqrt(T / k_f) (v_b,x, v_b,y, 0) and the frame's drag
/// is -c_D |v_b| v_b, v_b = R^T v the body airspeed (no wind); held over a grid step as
/// the attitude error's effect is.
#[derive(Debug, Clone, Copy)]
struct Drag {
    /// 2 k_d / sqrt(k_f).
    rotor: f64,
    c_d: Vector3<f64>,
    inv_m: f64,
}

impl Drag {
    #[inline]
    fn of(design: &Design) -> Option<Drag> {
        let p = &design.params;
        p.rotors.map(|r| Drag {
            rotor: 2.0 * r.k_d / r.k_f.sqrt(),
            c_d: Vector3::from(r.c_d),
            inv_m: 1.0 / p.vehicle.m,
        })
    }

    /// The drag acceleration, world frame, at velocity v, attitude q and thrust T.
    #[inline(always)]
    fn accel(&self, x: &State, thrust: f64) -> Vector3<f64> {
        let vb = x.q.inverse_transform_vector(&x.v);
        let k = self.rotor * thrust.max(0.0).sqrt();
        let f = -(k * Vector3::new(vb.x, vb.y, 0.0)) - vb.norm() * self.c_d.component_mul(&vb);
        x.q.transform_vector(&(f * self.inv_m))
    }
}

impl Predictor {
    #[inline]
    fn new(design: &Design) -> Predictor {
        let p = &design.params;
        let h = PREDICTION_STEP_S;
        let steps = (p.erg.horizon_s / h).ceil().max(1.0) as usize;
        let (kp, kd) = (p.gains.kp, p.gains.kd);
        // Taylor series of exp(A h): |A h| < 0.1 for any sensible gains, 12 terms
        // reach the rounding error for |A h| up to ~1.
        let a = Matrix2::new(0.0, 1.0, -kp, -kd) * h;
        let (mut phi, mut term) = (Matrix2::identity(), Matrix2::identity());
        let mut int = Matrix2::identity(); // sum (A h)^k / (k + 1)!
        let mut iterm = Matrix2::identity();
        for k in 1..=12 {
            term = term * a * (1.0 / k as f64);
            phi += term;
            iterm = iterm * a * (1.0 / (k + 1) as f64);
            int += iterm;
        }
        let gam = (int * h) * Vector2::new(0.0, 1.0);
        let j = p.vehicle.j;
        let m = j + Matrix3::identity() * (h * p.gains.hd);
        let minv = m.try_inverse().unwrap_or_else(Matrix3::zeros);
        Predictor {
            h,
            steps,
            phi,
            gam,
            wj: minv * j,
            wh: minv * h,
            drag: Drag::of(design),
        }
    }

    /// One grid step from x, whose cascade output is c.
    #[inline(always)]
    fn advance(&self, design: &Design, x: &State, w: &Vector3<f64>, c: &Point) -> State {
        let p = &design.params;
        let (veh, g) = (&p.vehicle, &p.gains);
        // outer loop: exact for alpha~ = 0, the attitude error's effect d held
        let e = x.p - w;
        let mut a = veh.g * Vector3::z() - (c.thrust / veh.m) * third_column(x.q.quaternion());
        if let Some(drag) = &self.drag {
            a += drag.accel(x, c.thrust);
        }
        let d = a + g.kp * e + g.kd * x.v;
        let (f, gm) = (&self.phi, &self.gam);
        let e1 = f[(0, 0)] * e + f[(0, 1)] * x.v + gm.x * d;
        let v1 = f[(1, 0)] * e + f[(1, 1)] * x.v + gm.y * d;
        // inner loop: damping implicit, the rest explicit
        let jw = veh.j * x.omega;
        let om = self.wj * x.omega + self.wh * (-g.hp * c.q_err.imag() - x.omega.cross(&jw));
        let hw = 0.5 * self.h * om;
        let q = x.q.quaternion() * Quaternion::new(1.0, hw.x, hw.y, hw.z);
        State {
            p: w + e1,
            v: v1,
            q: UnitQuaternion::new_normalize(q),
            omega: om,
        }
    }
}

/// Run the prediction from x with (w, q_theta) held, calling `visit(k, x_k, point_k)`
/// at the grid points k = 0, 1, ..., N (`c0`: x's cascade output) until it returns
/// true (stop) or k = N. Returns the last k and x_k. Allocation-free.
#[inline]
pub fn predict(
    design: &Design,
    x: &State,
    w: &Vector3<f64>,
    q_theta: &UnitQuaternion<f64>,
    c0: &CascadeOutput,
    mut visit: impl FnMut(usize, &State, &Point) -> bool,
) -> (usize, State) {
    let pr = Predictor::new(design);
    let mut xk = *x;
    let mut c = Point::of(c0);
    if visit(0, &xk, &c) {
        return (0, xk);
    }
    for k in 1..=pr.steps {
        xk = pr.advance(design, &xk, w, &c);
        c = Point::at(design, &xk, w, q_theta);
        if visit(k, &xk, &c) {
            return (k, xk);
        }
    }
    (pr.steps, xk)
}

/// The number of grid steps N of the design's horizon.
pub fn steps(design: &Design) -> usize {
    Predictor::new(design).steps
}

/// The normalized Lyapunov margin of a state: the smallest of 1 - level / threshold
/// over eq. 33's V_Out, eq. 34's phi_In, eq. 38's |tau|, eq. 45's V_T and eq. 49, 52's
/// V_W (each walls' and sphere's); >= 0 exactly where every Lyapunov margin is, <= 1.
#[inline]
pub fn terminal_fraction(
    design: &Design,
    w: &Vector3<f64>,
    c: &CascadeOutput,
    l: &Lyapunov,
) -> f64 {
    let lim = &design.params.limits;
    let frac = |level: f64, threshold: f64| {
        if threshold > 0.0 {
            1.0 - level / threshold
        } else if level <= 0.0 {
            0.0
        } else {
            -1.0
        }
    };
    let mut m = frac(l.v_out, design.gamma_dalpha) // eq. 33
        .min(frac(l.phi_in, design.dalpha_enforced())) // eq. 34
        .min(frac(c.torque.norm(), lim.tau_max)) // eq. 38
        .min(frac(l.v_t, design.gamma_t)); // eq. 45
    for wall in &design.params.walls {
        m = m.min(frac(l.v_w, lyapunov::gamma_wall(design, wall, w))); // eq. 49
    }
    for s in &design.params.spheres {
        m = m.min(frac(l.v_w, lyapunov::gamma_obs(design, s, w))); // eq. 52
    }
    m
}

/// Each constraint's smallest slack along one prediction, tightened (unscaled, signed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slacks {
    /// T_max - max T \[N\].
    pub thrust: f64,
    /// tau_max - max |tau| [N m].
    pub torque: f64,
    /// Delta-alpha - max alpha~ \[rad\].
    pub alpha: f64,
    /// The smallest wall distance and its wall (walls are few: the index is enough).
    pub wall: (f64, usize),
    /// The smallest sphere distance and its sphere.
    pub sphere: (f64, usize),
    /// The terminal condition: the largest normalized Lyapunov margin over the checked
    /// grid points (every [`EARLY_STOP_EVERY`]-th and the last); a state inside the
    /// invariant set stays there, so one checked point inside is enough.
    pub terminal: f64,
}

/// The slacks of the prediction from x with (w, q_theta) held (c0: x's cascade output).
#[inline]
pub fn slacks(
    design: &Design,
    x: &State,
    w: &Vector3<f64>,
    q_theta: &UnitQuaternion<f64>,
    c0: &CascadeOutput,
) -> Slacks {
    let p = &design.params;
    let tg = &design.certificate.tightening;
    let (mut t_max, mut tau2_max, mut qr_min) = (0.0f64, 0.0f64, 1.0f64);
    let mut wall = (f64::INFINITY, 0usize);
    let mut sphere = (f64::INFINITY, 0usize);
    let n = steps(design);
    let mut terminal = f64::NEG_INFINITY;
    predict(design, x, w, q_theta, c0, |k, xk, c| {
        t_max = t_max.max(c.thrust);
        tau2_max = tau2_max.max(c.torque.norm_squared());
        qr_min = qr_min.min(c.q_err.w);
        for (i, wl) in p.walls.iter().enumerate() {
            let dist = wl.distance(&xk.p);
            if dist < wall.0 {
                wall = (dist, i);
            }
        }
        for (j, s) in p.spheres.iter().enumerate() {
            // |p - c| - R < best  <=>  |p - c|^2 < (best + R)^2 when best + R > 0:
            // the square root is taken only for a new minimum
            let d2 = (xk.p - s.center).norm_squared();
            let bound = sphere.0 + s.radius;
            if bound > 0.0 && d2 < bound * bound {
                let dist = d2.sqrt() - s.radius;
                if dist < sphere.0 {
                    sphere = (dist, j);
                }
            }
        }
        if k == n || k % EARLY_STOP_EVERY == 0 {
            let (c, lyap) = lyapunov::evaluate(design, xk, w, q_theta);
            // inside the invariant set at any checked point is enough: the best one
            terminal = terminal.max(terminal_fraction(design, w, &c, &lyap));
            return terminal >= EARLY_STOP_FRACTION;
        }
        false
    });
    Slacks {
        thrust: p.limits.t_max - t_max - tg.thrust,
        torque: p.limits.tau_max - tau2_max.sqrt() - tg.torque,
        alpha: p.limits.dalpha - error_angle_of(qr_min) - tg.alpha,
        wall: (wall.0 - tg.position, wall.1),
        sphere: (sphere.0 - tg.position, sphere.1),
        terminal: terminal - tg.terminal,
    }
}

/// Delta_w, Delta_theta from the slacks, each scaled by its kappa (the Lyapunov
/// margins' kappas, here per unit of the constraint's own quantity), and whether every
/// slack is non-negative (the held reference is verified).
///
/// Delta_w = min(kappa_w alpha, kappa_tau tau, kappa_T T, kappa_wall wall,
/// kappa_obs obs, kappa_terminal terminal); Delta_theta = min(kappa_theta
/// min(alpha, terminal), kappa_tau tau); both clamped at zero.
#[inline]
pub fn margins(design: &Design, s: &Slacks) -> (Margins, bool) {
    let e = &design.params.erg;
    let mut delta_w = e.kappa_w * s.alpha;
    let mut active = Active::Attitude;
    let mut cands = [
        (e.kappa_tau * s.torque, Active::Torque),
        (e.kappa_t * s.thrust, Active::Thrust),
        (e.kappa_terminal * s.terminal, Active::Terminal),
        (f64::INFINITY, Active::Wall(0)),
        (f64::INFINITY, Active::Sphere(0)),
    ];
    if !design.params.walls.is_empty() {
        cands[3] = (e.kappa_wall * s.wall.0, Active::Wall(s.wall.1));
    }
    if !design.params.spheres.is_empty() {
        cands[4] = (e.kappa_obs * s.sphere.0, Active::Sphere(s.sphere.1));
    }
    for (m, a) in cands {
        if m < delta_w {
            delta_w = m;
            active = a;
        }
    }
    let verified = delta_w >= 0.0;
    let delta_theta = (e.kappa_theta * s.alpha.min(s.terminal)).min(e.kappa_tau * s.torque);
    (
        Margins {
            delta_w: delta_w.max(0.0),
            delta_theta: delta_theta.max(0.0),
            active,
        },
        verified,
    )
}

/// The trajectory margins' initial check: the prediction from x with (w, theta) held
/// must keep every slack non-negative; an error names the first that is not.
pub(crate) fn check_initial(
    design: &Design,
    x: &State,
    w: &Vector3<f64>,
    q_theta: &UnitQuaternion<f64>,
) -> Result<(), ParamError> {
    let p = &design.params;
    let c0 = cascade_yaw(&p.vehicle, &p.gains, x, w, q_theta);
    let s = slacks(design, x, w, q_theta, &c0);
    let fail = |margin: String, value: f64, rule| {
        Err(ParamError::InitialCondition {
            margin,
            value,
            rule,
        })
    };
    let rule = "the predicted closed loop with (w, theta) held must keep the constraint";
    if s.thrust < 0.0 {
        return fail("predicted thrust (T_max - T)".into(), s.thrust, rule);
    }
    if s.torque < 0.0 {
        return fail("predicted torque (tau_max - |tau|)".into(), s.torque, rule);
    }
    if s.alpha < 0.0 {
        return fail(
            "predicted attitude error (Delta-alpha - alpha~)".into(),
            s.alpha,
            rule,
        );
    }
    if !p.walls.is_empty() && s.wall.0 < 0.0 {
        return fail(
            format!("predicted distance to wall{}", s.wall.1 + 1),
            s.wall.0,
            rule,
        );
    }
    if !p.spheres.is_empty() && s.sphere.0 < 0.0 {
        return fail(
            format!("predicted distance to sphere{}", s.sphere.1 + 1),
            s.sphere.0,
            rule,
        );
    }
    if s.terminal < 0.0 {
        return fail(
            "terminal condition (normalized Lyapunov margin at the horizon's end)".into(),
            s.terminal,
            "the predicted end state must lie inside the Lyapunov margins' invariant set",
        );
    }
    Ok(())
}
