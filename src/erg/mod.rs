//! The navigation layer (Problem 2): the Explicit Reference Governor.
//!
//! w' = Delta_w rho_w, theta' = Delta_theta rho_theta (eq. 29), integrated by
//! explicit Euler at the controller's sample period. Every margin factor is clamped
//! at zero before it is used (E4), and thresholds use the clamped signed distance (E9).
//!
//! # Example
//!
//! From rest, the applied reference w moves toward r = (0, 80, 0) at the rate the
//! margins allow:
//! ```
//! use uav_erg::{design::Design, erg::{Governor, Reference}, model::State, params::Params};
//! let d = Design::new(&Params::paper()).unwrap();
//! let x = State::at_rest(nalgebra::Vector3::zeros(), 0.0);
//! let mut gov = Governor::new(&d, &x, None).unwrap(); // eq. 56 checked
//! let out = gov.step(&d, &x, &Reference::new([0.0, 80.0, 0.0], 0.0));
//! assert!(out.delta_w > 0.0 && gov.w.y > 0.0 && gov.w.y < 0.01);
//! assert!((out.thrust - 2.0 * 9.81).abs() < 1e-9); // this sample's control used w = p
//! ```

//! The margins are computed in their own modules: [`lyapunov`] (the paper's, section 5)
//! and [`trajectory`] (along the predicted closed loop, with the Lyapunov set as
//! terminal condition), selected by `erg.dsm` ([`Dsm`]).

pub mod fast;
pub mod lyapunov;
pub mod trajectory;

pub use lyapunov::{gamma_obs, gamma_wall, Lyapunov};

use crate::control::CascadeOutput;
use crate::design::Design;
use crate::error::ParamError;
use crate::model::{wrap_angle, yaw_of, yaw_quaternion, State};
#[cfg(not(feature = "std"))]
use crate::nostd::*;
pub use crate::params::Dsm;
use crate::params::StepRule;
use nalgebra::{UnitQuaternion, Vector3};

/// The guidance reference (r, phi).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    pub r: Vector3<f64>,
    /// Desired yaw \[rad\].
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
    /// The trajectory margins' terminal condition (the predicted end state's
    /// normalized Lyapunov margin, [`trajectory::terminal_fraction`]): code 4.
    Terminal,
    /// Delta_wall of wall i (0-based) (eq. 49): code 11 + i.
    Wall(usize),
    /// Delta_obs of sphere j (0-based) (eq. 52): code 21 + j.
    Sphere(usize),
}

impl Active {
    /// Integer code: 1 attitude, 2 torque, 3 thrust, 4 terminal condition (trajectory
    /// margins only), 11.. walls, 21.. spheres.
    pub fn code(self) -> i32 {
        match self {
            Active::Attitude => 1,
            Active::Torque => 2,
            Active::Thrust => 3,
            Active::Terminal => 4,
            Active::Wall(i) => 11 + i as i32,
            Active::Sphere(j) => 21 + j as i32,
        }
    }
}

/// Delta_w, Delta_theta (eq. 30) of one sample (>= 0) and the margin that is the
/// minimum in Delta_w: what a margin kind returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margins {
    pub delta_w: f64,
    pub delta_theta: f64,
    pub active: Active,
}

/// Everything one step produces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutput {
    /// Thrust T \[N\] and body torque tau [N m] to apply now.
    pub thrust: f64,
    pub torque: Vector3<f64>,
    /// The applied reference used for this sample's control.
    pub w: Vector3<f64>,
    pub theta: f64,
    /// Delta_w, Delta_theta (eq. 30) of this sample (>= 0).
    pub delta_w: f64,
    pub delta_theta: f64,
    /// Attitude error alpha~ \[rad\].
    pub alpha_err: f64,
    pub active: Active,
    pub lyapunov: Lyapunov,
    pub cascade: CascadeOutput,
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

/// The governor's state: the applied reference (w, theta).
///
/// It also keeps q_theta = yaw_quaternion(theta) of the last theta it moved to (theta
/// is constant most of a flight: its sine and cosine are then not recomputed each
/// sample); the cache is keyed on theta's bits, so writing `theta` directly is safe.
#[derive(Debug, Clone, Copy)]
///
/// With the trajectory margins it also keeps the last (w, theta) whose prediction was
/// verified (every slack non-negative): a moved reference whose prediction fails is
/// not applied, the verified one is held instead (see [`Governor::step`]).
pub struct Governor {
    pub w: Vector3<f64>,
    pub theta: f64,
    yaw: (f64, UnitQuaternion<f64>),
    verified: (Vector3<f64>, f64),
    /// The verified jump's state ([`fast`]; unused by the Euler step).
    jump: fast::Jump,
}

/// Equal applied references (the yaw cache and the verified reference are not part of
/// the state).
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
            verified: (w, theta),
            jump: fast::Jump::default(),
        }
    }

    /// Words of [`Governor::to_words`].
    pub const WORDS: usize = 8 + fast::Jump::WORDS;

    /// The whole governor state as f64 words, for saving and restoring it (the FMU's
    /// serialized state): w, theta, the last verified (w, theta) of the trajectory
    /// margins, the verified jump's state ([`fast::Jump::to_words`]). The yaw cache is
    /// recomputed on restore (a pure function of theta).
    pub fn to_words(&self) -> [f64; Governor::WORDS] {
        let mut a = [0.0; Governor::WORDS];
        let (vw, vt) = self.verified;
        a[..8].copy_from_slice(&[
            self.w.x, self.w.y, self.w.z, self.theta, vw.x, vw.y, vw.z, vt,
        ]);
        a[8..].copy_from_slice(&self.jump.to_words());
        a
    }

    /// The governor of [`Governor::to_words`]; an error names a word no state has.
    pub fn from_words(a: &[f64; Governor::WORDS]) -> Result<Governor, ParamError> {
        let mut jump = [0.0; fast::Jump::WORDS];
        jump.copy_from_slice(&a[8..]);
        let mut g = Governor::at(Vector3::new(a[0], a[1], a[2]), a[3]);
        g.verified = (Vector3::new(a[4], a[5], a[6]), a[7]);
        g.jump = fast::Jump::from_words(&jump)?;
        Ok(g)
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

    /// Eq. 56 with the margins unclamped and geometric distances signed (Lyapunov
    /// margins), or the prediction's slacks all non-negative (trajectory margins).
    pub fn check_initial(&self, design: &Design, x: &State) -> Result<(), ParamError> {
        match design.params.erg.dsm {
            Dsm::Lyapunov => {
                let (c, lyap) = lyapunov::evaluate(design, x, &self.w, &self.q_theta());
                lyapunov::check_initial(design, &self.w, &c, &lyap)
            }
            Dsm::Trajectory => trajectory::check_initial(design, x, &self.w, &self.q_theta()),
        }
    }

    /// One sample: the cascade's (T, tau) for the current (w, theta), the margins, and
    /// the Euler update of (w, theta) for the next sample. Allocation-free.
    ///
    /// Trajectory margins: if the prediction of the current (w, theta) fails (a slack
    /// is negative) and it is not the last verified one, the governor goes back to the
    /// last verified (w, theta) for this sample, with zero margins: on the nominal
    /// model x lies on that reference's verified prediction, whose tail is safe.
    #[inline(always)]
    pub fn step(&mut self, design: &Design, x: &State, reference: &Reference) -> StepOutput {
        self.step_with(design, x, reference, None)
    }

    /// [`Governor::step`] with the acceleration `a_ff` fed forward in u of eq. 10 (the
    /// disturbance observer's estimate, [`crate::observer::Observed`]); the margins are
    /// those of the compensated cascade. Lyapunov margins only: the trajectory margins
    /// predict the loop without a feed-forward, and `Params::validated` refuses them
    /// with the observer; a trajectory design given one here flies its verified
    /// predictions with the feed-forward left out (never the Lyapunov margins instead).
    #[inline(always)]
    pub fn step_ff(
        &mut self,
        design: &Design,
        x: &State,
        reference: &Reference,
        a_ff: &Vector3<f64>,
    ) -> StepOutput {
        self.step_with(design, x, reference, Some(a_ff))
    }

    /// The one step path: the margins of the design's kind, then eq. 29.
    #[inline(always)]
    fn step_with(
        &mut self,
        design: &Design,
        x: &State,
        reference: &Reference,
        a_ff: Option<&Vector3<f64>>,
    ) -> StepOutput {
        let out = match design.params.erg.dsm {
            Dsm::Lyapunov => self.output_with(design, x, a_ff),
            Dsm::Trajectory if design.params.erg.step_rule == StepRule::VerifiedJump => {
                return fast::step(self, design, x, reference); // moves (w, theta) itself
            }
            Dsm::Trajectory => self.output_verified(design, x),
        };
        self.integrate(design, &out, reference);
        out
    }

    /// The trajectory margins' sample: [`Governor::output`], or the last verified
    /// reference held with zero margins (see [`Governor::step`]).
    #[inline]
    fn output_verified(&mut self, design: &Design, x: &State) -> StepOutput {
        let q_theta = self.q_theta();
        let (c, lyap) = lyapunov::evaluate(design, x, &self.w, &q_theta);
        let s = trajectory::slacks(design, x, &self.w, &q_theta, &c);
        let (m, verified) = trajectory::margins(design, &s);
        if verified {
            self.verified = (self.w, self.theta);
            return self.assemble(c, lyap, m);
        }
        let (w, theta) = self.verified;
        if w == self.w && theta.to_bits() == self.theta.to_bits() {
            return self.assemble(c, lyap, m); // nothing safer is known: hold it
        }
        self.w = w;
        self.theta = theta;
        let (c, lyap) = lyapunov::evaluate(design, x, &self.w, &self.q_theta());
        let held = Margins {
            delta_w: 0.0,
            delta_theta: 0.0,
            active: m.active,
        };
        self.assemble(c, lyap, held)
    }

    #[inline(always)]
    fn assemble(&self, c: CascadeOutput, lyap: Lyapunov, m: Margins) -> StepOutput {
        StepOutput {
            thrust: c.thrust,
            torque: c.torque,
            w: self.w,
            theta: self.theta,
            delta_w: m.delta_w,
            delta_theta: m.delta_theta,
            alpha_err: c.alpha_err,
            active: m.active,
            lyapunov: lyap,
            cascade: c,
        }
    }

    /// The cascade's (T, tau) and all dynamic safety margins for the current (w, theta),
    /// without moving them (for monitoring, or for navigators other than the ERG).
    #[inline(always)]
    pub fn output(&self, design: &Design, x: &State) -> StepOutput {
        self.output_with(design, x, None)
    }

    /// [`Governor::output`] with an optional feed-forward (Lyapunov margins; see
    /// [`Governor::step_ff`]).
    #[inline(always)]
    fn output_with(&self, design: &Design, x: &State, a_ff: Option<&Vector3<f64>>) -> StepOutput {
        let q_theta = self.q_theta();
        let (c, lyap) = match a_ff {
            Some(a) => lyapunov::evaluate_ff(design, x, &self.w, &q_theta, a),
            None => lyapunov::evaluate(design, x, &self.w, &q_theta),
        };
        let Margins {
            delta_w,
            delta_theta,
            active,
        } = match design.params.erg.dsm {
            Dsm::Lyapunov => lyapunov::margins(design, &self.w, &c, &lyap),
            Dsm::Trajectory => {
                let s = trajectory::slacks(design, x, &self.w, &q_theta, &c);
                trajectory::margins(design, &s).0
            }
        };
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

/// A navigator behind a mutable reference, `&mut dyn Navigator` included: one flight
/// function can fly navigators of different types (the harness's flights with and
/// without the observer).
impl<N: Navigator + ?Sized> Navigator for &mut N {
    #[inline(always)]
    fn step(&mut self, design: &Design, x: &State, reference: &Reference) -> StepOutput {
        (**self).step(design, x, reference)
    }
}
