//! The verified jump (`erg.step_rule = "verified_jump"`, trajectory margins only): a
//! governor that moves the applied reference (w, theta) as far along the navigation
//! field as the trajectory margins verify, instead of the Euler step Delta_w rho_w.
//!
//! The governor keeps a *carrot* c on the flow of the navigation field rho_w (eq. 31a,
//! 50, 53-55, unchanged; [`flow`]) and, every [`JUMP_EVERY`] samples (the first one
//! included), tries candidates (w', theta') in this order, each *verified* at the
//! current state x if every slack of its trajectory-margin prediction from x
//! ([`super::trajectory::slacks`]: the design's per-design tightening and the Lyapunov
//! terminal set) is non-negative, exactly the test the trajectory margins apply to
//! their own moved reference:
//! 1. c_hi = the flow from c for the pseudo-time tau_hi, theta + psi_hi toward phi, and
//!    w' = [`placed`]: the reference for which the PD's acceleration is that of a
//!    slightly stiffer, critically damped virtual loop toward c_hi
//!    ([`VIRTUAL_STIFFNESS`], [`VIRTUAL_DAMPING`]; it brakes before the goal instead of
//!    the PD's overshoot and slow tail);
//! 2. w' = c_hi with the yaw step, then w' = c_hi with theta held;
//! 3. [`BISECTIONS`] bisection steps over lambda in (0, 1) with w' = c(lambda tau_hi),
//!    theta held, keeping the largest verified lambda.
//!
//! If none is verified, the held reference is re-verified from x: kept if it is, else the
//! governor retreats (`retreat`: midway to the brake reference, then the brake
//! reference); the carrot is reset to the applied reference (a carrot that ran ahead of
//! what verifies would otherwise stall the governor). At rest (nothing new to try) the
//! held reference is re-verified every jump sample all the same. So no reference is held
//! for more than [`JUMP_EVERY`] samples without being verified from the measured state.
//!
//! The first verified candidate is applied from this sample on (c moves to its carrot)
//! and held until the next jump sample; if none is verified, the current reference is
//! kept. tau_hi and psi_hi grow by [`GROWTH`] from the last accepted step (from
//! [`FLOW_MIN`], [`YAW_MIN`]), capped at [`FLOW_MAX`] and at the remaining yaw; the yaw
//! moves only where it costs the translation nothing (candidates 1-2).
//!
//! Safety (nominal model, the trajectory margins' argument): every reference applied is
//! verified at the state where it was first applied (the initial one by
//! [`Governor::new`]'s check, each jump by its prediction), and the closed loop with a
//! verified reference held keeps every constraint for all time: on the horizon by the
//! prediction within its tightening, after it inside the Lyapunov margins' invariant
//! set (Theorem 1, eq. 45-52). On the nominal model holding it between jumps needs no
//! check: the state stays on that verified prediction. On the vehicle (drag, motor lag,
//! wind: issue 32) it does not: the path bends away from the prediction, so the held
//! reference is re-verified from the measured state every [`JUMP_EVERY`] samples and
//! replaced by a verified retreat when it fails; the [`JUMP_EVERY`] samples between two
//! checks are covered by the tightening, measured on the plant model the design declares
//! (`design::certify`, `Params::rotors`). A failed candidate is never applied. What the jump adds
//! to the trajectory margins' own use of the predictor is the kind of (x, w) pairs
//! predicted: any accepted error state, not only those the Euler step reaches; the
//! tightening is sampled for this design on boundary states of the accepted set in
//! random directions (`design::certificate::predicted`), which covers these pairs as a
//! sample, not as a theorem; `tests/fast.rs` flies the true closed loop from sampled
//! accepted jumps with the reference held and finds no violation.
//!
//! Cost: the samples between jumps evaluate the cascade and the Lyapunov functions only
//! (as the Lyapunov ERG); a jump sample costs one prediction (lambda = 1 verified) or
//! 1 + [`BISECTIONS`], each early-stopped as the trajectory margins' are. Once the flow
//! from w moves it less than [`SETTLED_M`] and theta is at phi, no prediction is made.

use super::{lyapunov, rho_w, trajectory, Active, Governor, Margins, Reference, StepOutput};
use crate::control::cascade_yaw;
use crate::design::Design;
use crate::model::{wrap_angle, yaw_quaternion, State};
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use nalgebra::Vector3;

/// Samples between two jump attempts (the reference is held in between).
pub const JUMP_EVERY: u32 = 10;

/// Bisection steps after a failed lambda = 1 (resolution 2^-BISECTIONS of the try).
pub const BISECTIONS: usize = 3;

/// Growth of the tried flow length and yaw step over the last accepted ones.
pub const GROWTH: f64 = 1.5;

/// Largest Euler step of the field's flow [pseudo-s] (also at most half of eta_w).
pub const FLOW_STEP: f64 = 0.05;

/// Smallest and largest flow length tried per jump [pseudo-s]; away from r* and the
/// obstacles |rho_w| = 1, so this is the jump length in metres.
pub const FLOW_MIN: f64 = 0.01;
pub const FLOW_MAX: f64 = 16.0;

/// Smallest yaw step tried \[rad\].
pub const YAW_MIN: f64 = 0.005;

/// A candidate that moves w less than this \[m\] (with theta at phi) is not tried.
pub const SETTLED_M: f64 = 1e-9;

/// The virtual outer loop the applied reference is placed for: the acceleration
/// K' (c - p) - D' v toward the carrot c (the field's flow point), K' = VIRTUAL_STIFFNESS
/// kp, D' = 2 VIRTUAL_DAMPING sqrt(K'): w = c + (K'/kp - 1)(c - p) - (D' - kd)/kp v. 1 and
/// the paper's damping ratio would give w = c.
pub const VIRTUAL_STIFFNESS: f64 = 1.5;
pub const VIRTUAL_DAMPING: f64 = 1.0;

/// The verified jump's own state in the [`Governor`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Jump {
    /// The carrot c: the point of the navigation field's flow the reference is placed
    /// for (None before the first jump: c = w).
    carrot: Option<Vector3<f64>>,
    /// Samples since the start (the jump samples are k % JUMP_EVERY == 0).
    k: u32,
    /// The last accepted flow length [pseudo-s] and |yaw step| \[rad\].
    tau: f64,
    yaw: f64,
    /// The minimum margin of the last tried candidate (reported as `active`).
    active: Option<Active>,
}

impl Jump {
    /// Words of [`Jump::to_words`].
    pub const WORDS: usize = 9;

    /// The state as f64 words (FMU state serialization): carrot present (0/1) and
    /// its x, y, z; k; tau; yaw; the active margin's kind (0 none, 1 attitude, 2
    /// torque, 3 thrust, 4 terminal, 5 wall, 6 sphere) and index. Every value is exact.
    pub fn to_words(&self) -> [f64; Jump::WORDS] {
        let c = self.carrot.unwrap_or_else(Vector3::zeros);
        let (kind, index) = match self.active {
            None => (0.0, 0.0),
            Some(Active::Attitude) => (1.0, 0.0),
            Some(Active::Torque) => (2.0, 0.0),
            Some(Active::Thrust) => (3.0, 0.0),
            Some(Active::Terminal) => (4.0, 0.0),
            Some(Active::Wall(i)) => (5.0, i as f64),
            Some(Active::Sphere(j)) => (6.0, j as f64),
        };
        [
            self.carrot.is_some() as u8 as f64,
            c.x,
            c.y,
            c.z,
            self.k as f64,
            self.tau,
            self.yaw,
            kind,
            index,
        ]
    }

    /// The state of [`Jump::to_words`]; words no state has are an error naming them.
    pub fn from_words(a: &[f64; Jump::WORDS]) -> Result<Jump, crate::error::ParamError> {
        let whole = |x: f64, max: f64| x.fract() == 0.0 && (0.0..=max).contains(&x);
        let bad = |what: &'static str, x: f64| {
            Err(crate::error::ParamError::invalid(
                "verified jump state",
                x,
                what,
            ))
        };
        if !whole(a[0], 1.0) {
            return bad("the carrot flag must be 0 or 1", a[0]);
        }
        if !whole(a[4], u32::MAX as f64) {
            return bad("the sample count must be a whole number in u32", a[4]);
        }
        if !whole(a[8], u32::MAX as f64) {
            return bad("the active margin's index must be a whole number", a[8]);
        }
        if !whole(a[7], 6.0) {
            return bad("the active margin's kind must be 0..=6", a[7]);
        }
        let i = a[8] as usize;
        let active = match a[7] as u8 {
            0 => None,
            1 => Some(Active::Attitude),
            2 => Some(Active::Torque),
            3 => Some(Active::Thrust),
            4 => Some(Active::Terminal),
            5 => Some(Active::Wall(i)),
            _ => Some(Active::Sphere(i)),
        };
        Ok(Jump {
            carrot: (a[0] == 1.0).then(|| Vector3::new(a[1], a[2], a[3])),
            k: a[4] as u32,
            tau: a[5],
            yaw: a[6],
            active,
        })
    }
}

/// The navigation field's flow from w for the pseudo-time `tau`: n = ceil(tau / step)
/// equal explicit Euler steps of w' = rho_w(w, r) (step <= FLOW_STEP, <= eta_w / 2, so
/// that the attraction's linear part near r* is integrated stably).
pub fn flow(design: &Design, w: &Vector3<f64>, r: &Vector3<f64>, tau: f64) -> Vector3<f64> {
    let step = FLOW_STEP.min(0.5 * design.params.erg.eta_w);
    let n = (tau / step).ceil().clamp(1.0, 1e6) as usize;
    let h = tau / n as f64;
    let mut w = *w;
    for _ in 0..n {
        let f = rho_w(design, &w, r);
        if !(f.x.is_finite() && f.y.is_finite() && f.z.is_finite()) {
            break;
        }
        w += h * f;
    }
    w
}

/// Is (w, theta) verified at x: every slack of its prediction non-negative? With the
/// margins (for `active`).
pub fn verify(design: &Design, x: &State, w: &Vector3<f64>, theta: f64) -> (bool, Margins) {
    let p = &design.params;
    let q_theta = yaw_quaternion(theta);
    let c0 = cascade_yaw(&p.vehicle, &p.gains, x, w, &q_theta);
    let s = trajectory::slacks(design, x, w, &q_theta, &c0);
    let (m, ok) = trajectory::margins(design, &s);
    (ok, m)
}

/// The applied reference that makes the PD's acceleration kp (w - p) - kd v equal the
/// virtual loop's K' (c - p) - D' v ([`VIRTUAL_STIFFNESS`]).
pub fn placed(design: &Design, x: &State, c: &Vector3<f64>) -> Vector3<f64> {
    let g = &design.params.gains;
    let k = VIRTUAL_STIFFNESS * g.kp;
    let d = 2.0 * VIRTUAL_DAMPING * k.sqrt();
    c + (VIRTUAL_STIFFNESS - 1.0) * (c - x.p) - ((d - g.kd) / g.kp) * x.v
}

/// The retreat when neither a candidate nor the held reference is verified at x (the
/// state has left the prediction the held reference was verified on: model error, a
/// disturbance): the first verified of the reference midway between the held one and the
/// brake reference, then the brake reference itself ([`placed`] for the carrot c = p:
/// the virtual loop's pure braking -D' v, w = p - (D' - kd)/kp v), theta held. If
/// neither is verified, no reference is verified from x (no guarantee holds from here):
/// the held one is kept, as the trajectory margins' field rule keeps its last verified
/// one (a jump to an unverified reference would add a transient of its own). The carrot
/// restarts from the applied reference.
fn retreat(gov: &mut Governor, design: &Design, x: &State) {
    let brake = placed(design, x, &x.p);
    let mid = brake + 0.5 * (gov.w - brake);
    let w = if verify(design, x, &mid, gov.theta).0 {
        mid
    } else if verify(design, x, &brake, gov.theta).0 {
        brake
    } else {
        gov.w // nothing is verified from here: hold (see above)
    };
    gov.verified = (w, gov.theta);
    gov.w = w;
    gov.jump.carrot = Some(w);
}

/// One jump attempt from the governor's (w, theta) at x: the accepted reference is
/// written into the governor (unchanged if no candidate is verified).
fn jump(gov: &mut Governor, design: &Design, x: &State, reference: &Reference) {
    let r = &reference.r;
    let c0 = gov.jump.carrot.unwrap_or(gov.w);
    let dyaw = wrap_angle(reference.phi - gov.theta);
    let tau_hi = (GROWTH * gov.jump.tau).clamp(FLOW_MIN, FLOW_MAX);
    let yaw_hi = (GROWTH * gov.jump.yaw).max(YAW_MIN).min(dyaw.abs()) * dyaw.signum();
    let c_hi = flow(design, &c0, r, tau_hi);
    let (w0, theta0) = (gov.w, gov.theta);
    let at = |lam: f64| {
        if lam == 1.0 {
            c_hi
        } else {
            flow(design, &c0, r, lam * tau_hi)
        }
    };
    let yaw_at = |lam: f64| wrap_angle(theta0 + lam * yaw_hi);
    let w_hi = placed(design, x, &c_hi);
    if (w_hi - w0).norm() < SETTLED_M && (c_hi - w0).norm() < SETTLED_M && yaw_hi == 0.0 {
        // at rest at the field's equilibrium: nothing new to try, but the held reference
        // is re-verified from here (cheap: the prediction stops at its first point inside
        // the terminal set)
        let (ok, m) = verify(design, x, &w0, theta0);
        gov.jump.active = Some(m.active);
        if !ok {
            retreat(gov, design, x);
        }
        return;
    }
    // first the reference placed for the virtual loop toward the farthest carrot
    let (ok, m) = verify(design, x, &w_hi, yaw_at(1.0));
    gov.jump.active = Some(m.active);
    let mut best = ok.then_some((1.0, (c_hi, w_hi, yaw_at(1.0))));
    if !ok {
        // then the carrot itself (w = c): the full step with the yaw, the full step with
        // the yaw held, then the largest verified step by bisection (yaw held)
        let (mut lo, mut hi) = (0.0, 1.0);
        let mut lam = 1.0;
        if verify(design, x, &c_hi, yaw_at(1.0)).0 {
            best = Some((1.0, (c_hi, c_hi, yaw_at(1.0))));
        } else {
            for _ in 0..=BISECTIONS {
                let c = at(lam);
                if verify(design, x, &c, theta0).0 {
                    best = Some((lam, (c, c, theta0)));
                    if lam == 1.0 {
                        break;
                    }
                    lo = lam;
                } else {
                    hi = lam;
                }
                lam = 0.5 * (lo + hi);
            }
        }
    }
    match best {
        Some((lam, (c, w, theta))) => {
            gov.jump.carrot = Some(c);
            gov.w = w;
            gov.theta = theta;
            if theta.to_bits() != gov.yaw.0.to_bits() {
                gov.yaw = (theta, yaw_quaternion(theta));
            }
            gov.verified = (w, theta);
            let shrink = if lam > 0.0 {
                lam
            } else {
                0.5f64.powi(BISECTIONS as i32 + 1)
            };
            gov.jump.tau = shrink * tau_hi;
            gov.jump.yaw = if theta.to_bits() == theta0.to_bits() {
                0.5 * gov.jump.yaw
            } else {
                (shrink * yaw_hi).abs()
            };
        }
        None => {
            // nothing new verified: keep the reference if it is still verified from here,
            // else retreat; restart the carrot from it, try a shorter step next time
            if verify(design, x, &w0, theta0).0 {
                gov.jump.carrot = Some(gov.w);
            } else {
                retreat(gov, design, x);
            }
            let shrink = 0.5f64.powi(BISECTIONS as i32 + 1);
            gov.jump.tau = shrink * tau_hi;
            gov.jump.yaw = shrink * yaw_hi.abs();
        }
    }
}

/// One sample of the verified jump: a jump attempt on jump samples, then the cascade
/// for the (held or new) reference. `delta_w` reports the distance w moved this sample
/// over erg_step, `delta_theta` the same for theta (0 when held).
pub(super) fn step(
    gov: &mut Governor,
    design: &Design,
    x: &State,
    reference: &Reference,
) -> StepOutput {
    let (w0, theta0) = (gov.w, gov.theta);
    if gov.jump.k % JUMP_EVERY == 0 {
        jump(gov, design, x, reference);
    }
    gov.jump.k = gov.jump.k.wrapping_add(1);
    let (c, lyap) = lyapunov::evaluate(design, x, &gov.w, &gov.q_theta());
    let h = design.params.erg.erg_step;
    let m = Margins {
        delta_w: (gov.w - w0).norm() / h,
        delta_theta: wrap_angle(gov.theta - theta0).abs() / h,
        active: gov.jump.active.unwrap_or(Active::Terminal),
    };
    gov.assemble(c, lyap, m)
}
