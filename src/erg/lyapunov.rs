//! The paper's dynamic safety margins (section 5): the Lyapunov level sets of the
//! pre-stabilized loop for the applied reference (w, theta), against each constraint's
//! threshold (eq. 33, 34, 38, 45, 49, 52), and eq. 56's initial check.
//!
//! # Example
//!
//! Gamma_W (eq. 48) is zero on a wall and grows with the squared distance from it:
//! ```
//! use uav_erg::{design::Design, erg::gamma_wall, params::Params};
//! let d = Design::new(&Params::paper()).unwrap();
//! let wall = d.params.walls[0];
//! let on = -wall.d * wall.c; // the point of the plane nearest the origin
//! assert!(gamma_wall(&d, &wall, &on).abs() < 1e-9);
//! let off = on + 2.0 * wall.c;
//! assert!((gamma_wall(&d, &wall, &off) - 4.0 / d.cw_pinv_cw).abs() < 1e-9);
//! ```

use super::{Active, Margins};
use crate::control::{cascade_yaw, cascade_yaw_ff, v_in, v_out, CascadeOutput};
use crate::design::{inner::phi_in, Design};
use crate::error::ParamError;
use crate::model::State;
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use crate::params::{Sphere, Wall};
use nalgebra::{Matrix2, UnitQuaternion, Vector3};

/// Raw (unclamped) Lyapunov quantities of one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lyapunov {
    pub v_out: f64,
    pub v_in: f64,
    /// phi_In(V_In) \[rad\] (eq. 20).
    pub phi_in: f64,
    pub v_t: f64,
    pub v_w: f64,
}

#[inline]
pub(crate) fn quad(p: &Matrix2<f64>, e: &Vector3<f64>, v: &Vector3<f64>) -> f64 {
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

/// The raw margins of one sample, before clamping, in the order of `Active`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Raw {
    pub out: f64,    // Gamma_dalpha - V_Out
    pub inn: f64,    // Delta-alpha - phi_In(V_In)
    pub tau: f64,    // tau_max - |tau|
    pub thrust: f64, // Gamma_T - V_T
}

/// The cascade's output and the Lyapunov functions of state `x` for the applied
/// reference (w, q_theta).
#[inline(always)]
pub fn evaluate(
    design: &Design,
    x: &State,
    w: &Vector3<f64>,
    q_theta: &UnitQuaternion<f64>,
) -> (CascadeOutput, Lyapunov) {
    let p = &design.params;
    let c = cascade_yaw(&p.vehicle, &p.gains, x, w, q_theta);
    let lyap = lyapunov_of(design, x, w, &c);
    (c, lyap)
}

/// [`evaluate`] with the acceleration `a_ff` fed forward in u (`crate::observer`): the
/// Lyapunov functions are those of the true state, the cascade's output that of the
/// compensated u.
#[inline(always)]
pub(crate) fn evaluate_ff(
    design: &Design,
    x: &State,
    w: &Vector3<f64>,
    q_theta: &UnitQuaternion<f64>,
    a_ff: &Vector3<f64>,
) -> (CascadeOutput, Lyapunov) {
    let p = &design.params;
    let c = cascade_yaw_ff(&p.vehicle, &p.gains, x, w, q_theta, a_ff);
    let lyap = lyapunov_of(design, x, w, &c);
    (c, lyap)
}

/// The Lyapunov functions of state x for the applied reference w and the cascade's c.
#[inline(always)]
fn lyapunov_of(design: &Design, x: &State, w: &Vector3<f64>, c: &CascadeOutput) -> Lyapunov {
    let p = &design.params;
    let e = x.p - w;
    let vi = v_in(&p.gains, design.eta, &p.vehicle.j, &c.q_err, &x.omega);
    Lyapunov {
        v_out: v_out(&p.gains, design.epsilon, &e, &x.v),
        v_in: vi,
        phi_in: phi_in(vi, design.phi_in_gain),
        v_t: quad(&design.p_t, &e, &x.v),
        v_w: quad(&design.p_w, &e, &x.v),
    }
}

#[inline]
pub(crate) fn raw(design: &Design, c: &CascadeOutput, l: &Lyapunov) -> Raw {
    let lim = &design.params.limits;
    Raw {
        out: design.gamma_dalpha - l.v_out,
        inn: design.dalpha_enforced() - l.phi_in,
        tau: lim.tau_max - c.torque.norm(),
        thrust: design.gamma_t - l.v_t,
    }
}

/// Eq. 56 with the margins unclamped and geometric distances signed.
pub(crate) fn check_initial(
    design: &Design,
    w: &Vector3<f64>,
    c: &CascadeOutput,
    lyap: &Lyapunov,
) -> Result<(), ParamError> {
    let raw = raw(design, c, lyap);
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
        let dist = wall.distance(w);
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
        let dist = s.distance(w);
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

/// Delta_w, Delta_theta (eq. 30) from the Lyapunov margins and which one is the minimum.
#[inline(always)]
pub(crate) fn margins(
    design: &Design,
    w: &Vector3<f64>,
    c: &CascadeOutput,
    lyap: &Lyapunov,
) -> Margins {
    let p = &design.params;
    let e = &p.erg;
    let raw = raw(design, c, lyap);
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
        let m = e.kappa_wall * (gamma_wall(design, wall, w) - lyap.v_w).max(0.0); // eq. 49
        if m < delta_w {
            delta_w = m;
            active = Active::Wall(i);
        }
    }
    for (j, s) in p.spheres.iter().enumerate() {
        let m = e.kappa_obs * (gamma_obs(design, s, w) - lyap.v_w).max(0.0); // eq. 52
        if m < delta_w {
            delta_w = m;
            active = Active::Sphere(j);
        }
    }
    let delta_theta = d_alpha_theta.min(d_tau);
    Margins {
        delta_w,
        delta_theta,
        active,
    }
}
