//! The navigation layer (Problem 2): the Explicit Reference Governor.
//!
//! w' = Delta_w rho_w, theta' = Delta_theta rho_theta (eq. 29), integrated by
//! explicit Euler at the controller's sample period. Every margin factor is clamped
//! at zero before it is used (E4), and thresholds use the clamped signed distance (E9).

use crate::control::{cascade_yaw, v_in, v_out, CascadeOutput};
use crate::design::{inner::phi_in, Design};
use crate::error::ParamError;
use crate::model::{wrap_angle, yaw_of, yaw_quaternion, State};
use crate::params::{Sphere, Wall};
use nalgebra::{Matrix2, UnitQuaternion, Vector3};

/// The guidance reference (r, phi).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    pub r: Vector3<f64>,
    /// Desired yaw [rad].
    pub phi: f64,
}

impl Reference {
    pub fn new(r: [f64; 3], phi: f64) -> Self {
        Reference {
            r: Vector3::from(r),
            phi,
        }
    }
}

/// Which dynamic safety margin is the minimum in Delta_w (the FMU's `active_constraint`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Active {
    /// Delta_alpha^w (eq. 33): code 1.
    Attitude,
    /// Delta_tau (eq. 38): code 2.
    Torque,
    /// Delta_T (eq. 45): code 3.
    Thrust,
    /// Delta_wall of wall i (0-based) (eq. 49): code 11 + i.
    Wall(usize),
    /// Delta_obs of sphere j (0-based) (eq. 52): code 21 + j.
    Sphere(usize),
}

impl Active {
    /// Integer code: 1 attitude, 2 torque, 3 thrust, 11.. walls, 21.. spheres.
    pub fn code(self) -> i32 {
        match self {
            Active::Attitude => 1,
            Active::Torque => 2,
            Active::Thrust => 3,
            Active::Wall(i) => 11 + i as i32,
            Active::Sphere(j) => 21 + j as i32,
        }
    }
}

/// Raw (unclamped) Lyapunov quantities of one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lyapunov {
    pub v_out: f64,
    pub v_in: f64,
    /// phi_In(V_In) [rad] (eq. 20).
    pub phi_in: f64,
    pub v_t: f64,
    pub v_w: f64,
}

/// Everything one step produces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutput {
    /// Thrust T [N] and body torque tau [N m] to apply now.
    pub thrust: f64,
    pub torque: Vector3<f64>,
    /// The applied reference used for this sample's control.
    pub w: Vector3<f64>,
    pub theta: f64,
    /// Delta_w, Delta_theta (eq. 30) of this sample (>= 0).
    pub delta_w: f64,
    pub delta_theta: f64,
    /// Attitude error alpha~ [rad].
    pub alpha_err: f64,
    pub active: Active,
    pub lyapunov: Lyapunov,
    pub cascade: CascadeOutput,
}

#[inline]
fn quad(p: &Matrix2<f64>, e: &Vector3<f64>, v: &Vector3<f64>) -> f64 {
    // [e; v]^T (P (x) I3) [e; v]
    p[(0, 0)] * e.norm_squared() + 2.0 * p[(0, 1)] * e.dot(v) + p[(1, 1)] * v.norm_squared()
}

/// Gamma_W(w) = max(c^T w + d, 0)^2 / (c_W^T P_W^-1 c_W) (eq. 48 with E9).
#[inline]
pub fn gamma_wall(design: &Design, wall: &Wall, w: &Vector3<f64>) -> f64 {
    wall.distance(w).max(0.0).powi(2) * (1.0 / design.cw_pinv_cw)
}

/// Gamma_obs(w) = max(|w - p0| - R, 0)^2 / (c_W^T P_W^-1 c_W) (eq. 51-52 with E5, E9).
#[inline]
pub fn gamma_obs(design: &Design, s: &Sphere, w: &Vector3<f64>) -> f64 {
    s.distance(w).max(0.0).powi(2) * (1.0 / design.cw_pinv_cw)
}

/// The deterministic orthonormal basis (Ker_1, Ker_2) of the plane orthogonal to n
/// (eq. 55): Ker_1 = e3 x n / |e3 x n| (horizontal) unless n is within 1e-9 of
/// vertical, where Ker_1 = e1; Ker_2 = n x Ker_1.
#[inline]
pub fn kernel_basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let h = Vector3::new(-n.y, n.x, 0.0); // e3 x n, without the products by e3's zeros
    let n_h = h.norm();
    let k1 = if n_h > 1e-9 {
        h * (1.0 / n_h)
    } else {
        Vector3::x()
    };
    (k1, n.cross(&k1))
}

/// The navigation field rho_w (eq. 31a, 50, 53-55).
///
/// (Here and in the margins, a division by a constant parameter is written as a product
/// with its reciprocal: inlined into a control loop, the reciprocal is computed once.)
#[inline(always)]
pub fn rho_w(design: &Design, w: &Vector3<f64>, r: &Vector3<f64>) -> Vector3<f64> {
    let e = &design.params.erg;
    let diff = r - w;
    let attraction = diff * (1.0 / diff.norm().max(e.eta_w));
    let mut rho_wall = Vector3::zeros();
    for wall in &design.params.walls {
        // eq. 50
        let s = ((e.zeta - wall.distance(w)) * (1.0 / (e.zeta - e.delta))).max(0.0);
        rho_wall += s * wall.c;
    }
    let mut field = attraction + rho_wall;
    let base = field; // rho_{w,W}: attraction + walls, for the circulation sign (eq. 54)
    for s in &design.params.spheres {
        let to_c = s.center - w;
        let dist = to_c.norm();
        let gain = ((e.zeta - (dist - s.radius)) * (1.0 / (e.zeta - e.delta))).max(0.0);
        if gain == 0.0 || dist == 0.0 {
            continue;
        }
        let n = to_c * (1.0 / dist);
        let (k1, k2) = kernel_basis(&n);
        let a = e.circulation_a;
        let perp = a * k1 + (1.0 - a * a).sqrt() * k2; // eq. 55
        let sgn = if base.dot(&perp) >= 0.0 { 1.0 } else { -1.0 }; // sgn^ of eq. 54
                                                                   // eq. 53 with E6: radial repulsion points away from the centre
        field += gain * (-n + sgn * perp);
    }
    field
}

/// rho_theta (eq. 31b), phi - theta wrapped to (-pi, pi].
#[inline]
pub fn rho_theta(design: &Design, theta: f64, phi: f64) -> f64 {
    let d = wrap_angle(phi - theta);
    d / d.abs().max(design.params.erg.eta_theta)
}

/// The raw margins of one sample, before clamping, in the order of `Active`.
#[derive(Debug, Clone, Copy)]
struct Raw {
    out: f64,    // Gamma_dalpha - V_Out
    inn: f64,    // Delta-alpha - phi_In(V_In)
    tau: f64,    // tau_max - |tau|
    thrust: f64, // Gamma_T - V_T
}

/// The governor's state: the applied reference (w, theta).
///
/// It also keeps q_theta = yaw_quaternion(theta) of the last theta it moved to (theta
/// is constant most of a flight: its sine and cosine are then not recomputed each
/// sample); the cache is keyed on theta's bits, so writing `theta` directly is safe.
#[derive(Debug, Clone, Copy)]
pub struct Governor {
    pub w: Vector3<f64>,
    pub theta: f64,
    yaw: (f64, UnitQuaternion<f64>),
}

/// Equal applied references (the yaw cache is not part of the state).
impl PartialEq for Governor {
    fn eq(&self, other: &Self) -> bool {
        self.w == other.w && self.theta == other.theta
    }
}

impl Governor {
    /// The governor at (w, theta) as it is, without eq. 56's check (for restoring a
    /// saved state; [`Governor::new`] starts a flight).
    pub fn at(w: Vector3<f64>, theta: f64) -> Governor {
        Governor {
            w,
            theta,
            yaw: (theta, yaw_quaternion(theta)),
        }
    }

    /// q_theta for the current theta: the cached one when theta has not been changed.
    #[inline(always)]
    fn q_theta(&self) -> UnitQuaternion<f64> {
        if self.yaw.0.to_bits() == self.theta.to_bits() {
            self.yaw.1
        } else {
            yaw_quaternion(self.theta)
        }
    }

    /// Start at w(0) = p(0), theta(0) = yaw(q(0)) unless `start` gives them, and check
    /// eq. 56 on the unclamped margins: an error names the failing margin.
    pub fn new(
        design: &Design,
        x: &State,
        start: Option<(Vector3<f64>, f64)>,
    ) -> Result<Governor, ParamError> {
        if !x.is_finite() {
            return Err(ParamError::invalid(
                "initial state",
                format!("{x:?}"),
                "must be finite",
            ));
        }
        let (w, theta) = start.unwrap_or((x.p, yaw_of(&x.q)));
        let gov = Governor::at(w, wrap_angle(theta));
        gov.check_initial(design, x)?;
        Ok(gov)
    }

    /// Eq. 56 with the margins unclamped and geometric distances signed.
    pub fn check_initial(&self, design: &Design, x: &State) -> Result<(), ParamError> {
        let (c, lyap) = self.evaluate(design, x);
        let raw = self.raw(design, &c, &lyap);
        let fail = |margin: String, value: f64, rule| {
            Err(ParamError::InitialCondition {
                margin,
                value,
                rule,
            })
        };
        if raw.out < 0.0 {
            return fail(
                "Delta_alpha^w (Gamma_dalpha - V_Out)".into(),
                raw.out,
                "V_Out must not exceed Gamma_dalpha (eq. 33)",
            );
        }
        if raw.inn < 0.0 {
            return fail(
                "Delta_alpha^theta (Delta-alpha - phi_In)".into(),
                raw.inn,
                "phi_In(V_In) must not exceed Delta-alpha (eq. 34)",
            );
        }
        if raw.tau < 0.0 {
            return fail(
                "Delta_tau (tau_max - |tau|)".into(),
                raw.tau,
                "|tau| must not exceed tau_max (eq. 38)",
            );
        }
        if raw.thrust < 0.0 {
            return fail(
                "Delta_T (Gamma_T - V_T)".into(),
                raw.thrust,
                "V_T must not exceed Gamma_T (eq. 45)",
            );
        }
        for (i, wall) in design.params.walls.iter().enumerate() {
            let dist = wall.distance(&self.w);
            let m = dist.signum() * dist * dist / design.cw_pinv_cw - lyap.v_w;
            if m < 0.0 {
                return fail(
                    format!("Delta_wall{} (Gamma_W - V_W)", i + 1),
                    m,
                    "w must be on the admissible side with V_W <= Gamma_W (eq. 49)",
                );
            }
        }
        for (j, s) in design.params.spheres.iter().enumerate() {
            let dist = s.distance(&self.w);
            let m = dist.signum() * dist * dist / design.cw_pinv_cw - lyap.v_w;
            if m < 0.0 {
                return fail(
                    format!("Delta_obs{} (Gamma_obs - V_W)", j + 1),
                    m,
                    "w must be outside the sphere with V_W <= Gamma_obs (eq. 52)",
                );
            }
        }
        Ok(())
    }

    #[inline(always)]
    fn evaluate(&self, design: &Design, x: &State) -> (CascadeOutput, Lyapunov) {
        let p = &design.params;
        let c = cascade_yaw(&p.vehicle, &p.gains, x, &self.w, &self.q_theta());
        let e = x.p - self.w;
        let vi = v_in(&p.gains, design.eta, &p.vehicle.j, &c.q_err, &x.omega);
        let lyap = Lyapunov {
            v_out: v_out(&p.gains, design.epsilon, &e, &x.v),
            v_in: vi,
            phi_in: phi_in(vi, design.phi_in_gain),
            v_t: quad(&design.p_t, &e, &x.v),
            v_w: quad(&design.p_w, &e, &x.v),
        };
        (c, lyap)
    }

    #[inline]
    fn raw(&self, design: &Design, c: &CascadeOutput, l: &Lyapunov) -> Raw {
        let lim = &design.params.limits;
        Raw {
            out: design.gamma_dalpha - l.v_out,
            inn: lim.dalpha - l.phi_in,
            tau: lim.tau_max - c.torque.norm(),
            thrust: design.gamma_t - l.v_t,
        }
    }

    /// One sample: the cascade's (T, tau) for the current (w, theta), the margins, and
    /// the Euler update of (w, theta) for the next sample. Allocation-free.
    #[inline(always)]
    pub fn step(&mut self, design: &Design, x: &State, reference: &Reference) -> StepOutput {
        let out = self.output(design, x);
        self.integrate(design, &out, reference);
        out
    }

    /// The cascade's (T, tau) and all dynamic safety margins for the current (w, theta),
    /// without moving them (for monitoring, or for navigators other than the ERG).
    #[inline(always)]
    pub fn output(&self, design: &Design, x: &State) -> StepOutput {
        let p = &design.params;
        let e = &p.erg;
        let (c, lyap) = self.evaluate(design, x);
        let raw = self.raw(design, &c, &lyap);
        let (out, inn) = (raw.out.max(0.0), raw.inn.max(0.0));
        // eq. 33, 34 with E4
        let d_alpha_w = e.kappa_w * out * (inn * (1.0 / e.dgamma_in)).min(1.0);
        let d_alpha_theta = e.kappa_theta * inn * (out * (1.0 / e.dgamma_out)).min(1.0);
        let d_tau = e.kappa_tau * raw.tau.max(0.0); // eq. 38
        let d_thrust = e.kappa_t * raw.thrust.max(0.0); // eq. 45
                                                        // eq. 30: Delta_w = min over all margins (one place)
        let mut delta_w = d_alpha_w;
        let mut active = Active::Attitude;
        for (m, a) in [(d_tau, Active::Torque), (d_thrust, Active::Thrust)] {
            if m < delta_w {
                delta_w = m;
                active = a;
            }
        }
        for (i, wall) in p.walls.iter().enumerate() {
            let m = e.kappa_wall * (gamma_wall(design, wall, &self.w) - lyap.v_w).max(0.0); // eq. 49
            if m < delta_w {
                delta_w = m;
                active = Active::Wall(i);
            }
        }
        for (j, s) in p.spheres.iter().enumerate() {
            let m = e.kappa_obs * (gamma_obs(design, s, &self.w) - lyap.v_w).max(0.0); // eq. 52
            if m < delta_w {
                delta_w = m;
                active = Active::Sphere(j);
            }
        }
        let delta_theta = d_alpha_theta.min(d_tau);
        StepOutput {
            thrust: c.thrust,
            torque: c.torque,
            w: self.w,
            theta: self.theta,
            delta_w,
            delta_theta,
            alpha_err: c.alpha_err,
            active,
            lyapunov: lyap,
            cascade: c,
        }
    }

    /// w' = Delta_w rho_w, theta' = Delta_theta rho_theta (eq. 29), one Euler step.
    #[inline(always)]
    pub fn integrate(&mut self, design: &Design, out: &StepOutput, reference: &Reference) {
        let (delta_w, delta_theta) = (out.delta_w, out.delta_theta);
        let h = design.params.erg.erg_step;
        let rw = rho_w(design, &self.w, &reference.r);
        let rt = rho_theta(design, self.theta, reference.phi);
        // (a zero step leaves w as it is; |rw|^2 > 0 is |rw| > 0 without the sqrt)
        if delta_w * h > 0.0
            && rw.norm_squared() > 0.0
            && rw.x.is_finite()
            && rw.y.is_finite()
            && rw.z.is_finite()
        {
            self.w += (h * delta_w) * rw;
        }
        if rt.is_finite() {
            self.theta = wrap_angle(self.theta + h * delta_theta * rt);
            if self.theta.to_bits() != self.yaw.0.to_bits() {
                self.yaw = (self.theta, yaw_quaternion(self.theta));
            }
        }
    }
}

/// What chooses the applied reference each sample: the ERG, or an alternative
/// (w = r with the ERG off, or another governor such as an MPC). The closed loop
/// [`crate::sim::fly_with`] runs any of them.
pub trait Navigator {
    /// This sample's output (T, tau, the applied reference and margins), advancing
    /// the navigator's own state to the next sample.
    fn step(&mut self, design: &Design, x: &State, reference: &Reference) -> StepOutput;
}

impl Navigator for Governor {
    #[inline(always)]
    fn step(&mut self, design: &Design, x: &State, reference: &Reference) -> StepOutput {
        Governor::step(self, design, x, reference)
    }
}

/// The ERG off: w = r and theta = phi at once (margins still reported).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Direct;

impl Navigator for Direct {
    #[inline(always)]
    fn step(&mut self, design: &Design, x: &State, reference: &Reference) -> StepOutput {
        Governor::at(reference.r, wrap_angle(reference.phi)).output(design, x)
    }
}
