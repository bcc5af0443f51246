//! An MPC reference governor: the baseline a control engineer would pick instead of
//! the ERG, on the same pre-stabilized system and the same constraints.
//!
//! Horizon decision (the issue suggests 20-40 steps at the controller's rate): at
//! erg_step = 1 ms that is a 20-40 ms look-ahead, while the pre-stabilized outer loop
//! has its poles at -0.73 +- 0.75i rad/s (kp = 1.0966, kd = 1.4661: natural frequency
//! 1.05 rad/s, time constant 1.4 s) and needs seconds to stop: a governor that cannot see a wall until it is 40 ms away cannot stop before
//! it. So the prediction is *move-blocked*: N = 25 knots of 0.2 s (a 5 s horizon, about
//! 3.6 outer-loop time constants), the reference first-order-held between knots, the
//! constraints imposed at the knots. This is the standard move-blocking choice; the
//! model is still the exact discretization of the closed loop, and the controller
//! still applies a new reference every 1 ms. In flight the QP is solved once per knot
//! (receding horizon in steps of 0.2 s). The benchmark (`uav-erg bench`) times one
//! complete solve on the ERG's states, i.e. the per-step cost of an MPC governor that
//! re-solves at every controller sample; that is the number compared with the ERG step.
//!
//! Decisions (each documented where it is implemented):
//! - Prediction model ([`model`]): the closed outer loop p'' = -kp (p - w) - kd p'
//!   (linear, 3 decoupled axes, 6 states), discretized exactly over knots `knot_s`
//!   apart. The reference is a SEQUENCE of knots w_1..w_N (not a single held w), piecewise
//!   linear in time (first-order hold) so that the commanded attitude never jumps; a
//!   zero-order hold would step the thrust direction by kp |dw| / g at every knot and
//!   the torque by about hp/2 times that (measured: well above tau_max).
//!   Default horizon: N = 25 knots of 0.2 s = 5 s. The QP is solved once per knot
//!   (every 0.2 s); in between, the applied w follows the planned line at the
//!   controller rate. Receding horizon: the next solve starts at the knot reached.
//! - Constraints ([`qp`]): thrust as eq. 39-40's conservative ball
//!   |kp (p - w) + kd p'| <= (T_max - m g) / m, inner 14-facet polytope; walls as
//!   half-spaces on the predicted p with margin delta; spheres as eq. 51's tangent
//!   virtual wall, refreshed at every solve at each knot's previously predicted
//!   position (a plane tangent to the sphere at any point lies outside it, so safety
//!   does not depend on the choice; taking it at the previous plan's positions keeps
//!   the shifted plan feasible, which a single plane at w_prev does not while p lags w);
//!   a terminal steady state p_N = w_N, v_N = 0 (w_N admissible by the constraints
//!   on p_N). All constraint sets are the configuration-space ones of
//!   `Scenario::params` (inflated by the vehicle's bounding radius).
//! - Attitude and torque: not linear in the prediction, so bounded through linear
//!   surrogates ([`Limits`]): the change of y = kp (p - w) + kd p' between knots (the
//!   commanded tilt rate, which sets the inner loop's attitude error 2 hd beta'/hp), and
//!   the change of the reference's slope between segments (a kink in w kicks the
//!   inner loop's torque by about hd kp |dw'| / g).
//! - Yaw: theta follows phi through the ERG's own yaw rule (eq. 29, 31b, 34, 38):
//!   an [`uav_erg::erg::Governor`] whose w is overwritten by the MPC's at every sample.
//!   The same call produces the cascade's (T, tau), exactly like the ERG path.
//! - Deadlock: a goal straight behind a sphere leaves the tangent plane's optimum on the
//!   line through the centre. As the ERG's circulation term (eq. 54-55), the cost's
//!   target is turned about the sphere when the previous plan's last knot is within
//!   zeta of it and the straight path to r crosses it (same kernel basis and sign rule).
//! - Infeasible or failed solve (plant/model mismatch): the previous plan, shifted by one
//!   knot, is applied (the standard recursive-feasibility fallback); counted in [`MpcStats`].

pub mod compare;
pub mod fly;
pub mod model;
pub mod qp;

pub use fly::fly_mpc;

use model::AxisModel;
use nalgebra::Vector3;
use qp::{Qp, QpInput};
use thiserror::Error;
use uav_erg::design::Design;
use uav_erg::erg::{kernel_basis, Governor, Reference, StepOutput};
use uav_erg::model::{State, E3};
use uav_erg::ParamError;

/// Errors of the MPC governor.
#[derive(Debug, Error)]
pub enum MpcError {
    #[error("invalid MPC setting `{field}` = {value}: {rule}")]
    Config {
        field: &'static str,
        value: String,
        rule: &'static str,
    },
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error("MPC solver: {0}")]
    Solver(String),
}

/// Tuning of the MPC governor.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MpcConfig {
    /// Number of knots N (>= 3).
    pub horizon: usize,
    /// Knot spacing \[s\], a whole multiple of the controller period.
    pub knot_s: f64,
    /// Weights of |w_k - r|^2, of the terminal |w_N - r|^2 and of |w_k - w_{k-1}|^2.
    pub weight_track: f64,
    pub weight_terminal: f64,
    pub weight_smooth: f64,
    /// clarabel iteration cap.
    pub max_iter: u32,
}

impl Default for MpcConfig {
    fn default() -> Self {
        MpcConfig {
            horizon: 25,
            knot_s: 0.2,
            weight_track: 1.0,
            weight_terminal: 10.0,
            weight_smooth: 1.0,
            max_iter: 100,
        }
    }
}

impl MpcConfig {
    /// Horizon length \[s\].
    pub fn horizon_s(&self) -> f64 {
        self.horizon as f64 * self.knot_s
    }
}

/// The per-knot bounds derived from the design's parameters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Limits {
    /// Radius of the acceleration ball, (T_max - m g) / m [m/s^2] (eq. 39-40).
    pub accel: f64,
    /// Bound on |y_{k+1} - y_k|_inf [m/s^2]: knot_s g beta'_max / sqrt 3 with
    /// beta'_max = Delta-alpha hp / (4 hd), the tilt rate whose ramp-tracking attitude
    /// error 2 hd beta' / hp is half of Delta-alpha (half left for transients).
    pub jerk_step: f64,
    /// Bound on |w_{k+1} - 2 w_k + w_{k-1}|_inf \[m\]: knot_s dw'_max / sqrt 3 with
    /// dw'_max = tau_max g / (hd kp), the reference-slope change whose torque kick
    /// hd kp dw' / g (hover, small tilt) is tau_max.
    pub slope_step: f64,
}

impl Limits {
    pub fn new(design: &Design, cfg: &MpcConfig) -> Limits {
        let p = &design.params;
        let (veh, g, lim) = (&p.vehicle, &p.gains, &p.limits);
        let s3 = 3f64.sqrt();
        let beta_rate = lim.dalpha * g.hp / (4.0 * g.hd);
        let slope = lim.tau_max * veh.g / (g.hd * g.kp);
        Limits {
            accel: (lim.t_max - veh.m * veh.g) / veh.m,
            jerk_step: cfg.knot_s * veh.g * beta_rate / s3,
            slope_step: cfg.knot_s * slope / s3,
        }
    }
}

/// Counters of one flight.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct MpcStats {
    pub solves: u64,
    /// Solves that failed (infeasible, iteration cap): the shifted previous plan was used.
    pub fallbacks: u64,
    pub iterations: u64,
    /// Solves whose wall/sphere slack was above 1 mm, and the largest slack \[m\].
    pub softened: u64,
    pub max_slack: f64,
}

/// What one controller sample of the MPC path produces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcStep {
    pub w: Vector3<f64>,
    pub theta: f64,
    pub thrust: f64,
    pub torque: Vector3<f64>,
    /// The cascade's full output for (w, theta) (same type as the ERG path's).
    pub out: StepOutput,
    /// Whether a QP was solved at this sample.
    pub solved: bool,
}

/// The MPC reference governor.
pub struct MpcGovernor {
    design: Design,
    cfg: MpcConfig,
    limits: Limits,
    qp: Qp,
    /// Samples per knot and the phase within the current segment.
    per_knot: usize,
    phase: usize,
    /// Current plan: knots w_0..w_N and predicted p_0..p_N.
    plan_w: Vec<Vector3<f64>>,
    plan_p: Vec<Vector3<f64>>,
    /// The knot before w_0.
    w_prev: Vector3<f64>,
    yaw: Governor,
    normals: Vec<Vector3<f64>>,
    buf_w: Vec<Vector3<f64>>,
    buf_p: Vec<Vector3<f64>>,
    pub stats: MpcStats,
    /// The last solve's statistics.
    pub last: Option<qp::QpStats>,
}

impl MpcGovernor {
    /// Start at rest on w_0 = p(0) (as the ERG), with the yaw governor checking eq. 56.
    pub fn new(design: &Design, x0: &State, cfg: MpcConfig) -> Result<MpcGovernor, MpcError> {
        if cfg.horizon < 3 {
            return Err(MpcError::Config {
                field: "horizon",
                value: cfg.horizon.to_string(),
                rule: "at least 3 knots",
            });
        }
        let dt = design.params.erg.erg_step;
        let ratio = cfg.knot_s / dt;
        if !(ratio.is_finite() && ratio >= 1.0 && (ratio - ratio.round()).abs() < 1e-9) {
            return Err(MpcError::Config {
                field: "knot_s",
                value: cfg.knot_s.to_string(),
                rule: "must be a whole multiple (>= 1) of erg_step",
            });
        }
        for (field, x) in [
            ("weight_track", cfg.weight_track),
            ("weight_terminal", cfg.weight_terminal),
            ("weight_smooth", cfg.weight_smooth),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(MpcError::Config {
                    field,
                    value: x.to_string(),
                    rule: "must be finite and >= 0",
                });
            }
        }
        if cfg.weight_track + cfg.weight_terminal <= 0.0 {
            return Err(MpcError::Config {
                field: "weight_track",
                value: cfg.weight_track.to_string(),
                rule: "weight_track + weight_terminal must be > 0",
            });
        }
        let p = &design.params;
        let limits = Limits::new(design, &cfg);
        let (kp, kd) = (p.gains.kp, p.gains.kd);
        let tau_h = 2.0 * p.gains.hd / p.gains.hp;
        let horizontal = AxisModel::new(kp, kd, tau_h, cfg.knot_s);
        let axis = [
            horizontal,
            horizontal,
            AxisModel::new(kp, kd, dt, cfg.knot_s),
        ];
        let qp = Qp::new(&cfg, axis, limits, p)?;
        let yaw = Governor::new(design, x0, None)?;
        let n = cfg.horizon;
        Ok(MpcGovernor {
            design: design.clone(),
            cfg,
            limits,
            qp,
            per_knot: ratio.round() as usize,
            phase: 0,
            plan_w: vec![x0.p; n + 1],
            plan_p: vec![x0.p; n + 1],
            w_prev: x0.p,
            yaw,
            normals: vec![Vector3::zeros(); n * p.spheres.len()],
            buf_w: vec![Vector3::zeros(); n],
            buf_p: vec![Vector3::zeros(); n],
            stats: MpcStats::default(),
            last: None,
        })
    }

    pub fn config(&self) -> &MpcConfig {
        &self.cfg
    }

    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The current plan's knots w_0..w_N.
    pub fn plan(&self) -> &[Vector3<f64>] {
        &self.plan_w
    }

    /// The current plan's predicted positions p_0..p_N (p_0: the state at the solve).
    pub fn predicted(&self) -> &[Vector3<f64>] {
        &self.plan_p
    }

    /// Set the governor's memory as if it had flown to `x` with applied reference `w0`
    /// moving at `w_rate` [m/s] (the bench uses it to solve on states of an ERG flight).
    pub fn reset_at(&mut self, x: &State, w0: Vector3<f64>, w_rate: Vector3<f64>) {
        self.phase = 0;
        self.w_prev = w0 - w_rate * self.cfg.knot_s;
        for k in 0..=self.cfg.horizon {
            self.plan_w[k] = w0;
            self.plan_p[k] = x.p;
        }
    }

    /// The cost's target: [`circulation_target`] from the previous plan's last knot.
    fn target(&self, r: &Vector3<f64>) -> Vector3<f64> {
        circulation_target(&self.design.params, &self.plan_w[self.cfg.horizon], r)
    }

    /// Solve the QP for the state `x` at a knot (w_0 = the current plan's first knot);
    /// on failure shift the previous plan. Returns whether the QP was solved.
    pub fn solve(&mut self, x: &State, reference: &Reference) -> Result<bool, MpcError> {
        let n = self.cfg.horizon;
        let ns = self.design.params.spheres.len();
        for k in 1..=n {
            // after the shift, plan_p[k] is the previous plan's prediction for this knot
            let q = self.plan_p[k];
            for (j, s) in self.design.params.spheres.iter().enumerate() {
                let d = q - s.center;
                let nd = d.norm();
                // centre reached (cannot happen on a feasible plan): any unit normal is safe
                self.normals[(k - 1) * ns + j] = if nd > 1e-12 { d / nd } else { -Vector3::x() };
            }
        }
        let target = self.target(&reference.r);
        // the acceleration the cascade's thrust produces now: g e3 - |u|/m b3
        let prm = &self.design.params;
        let (veh, gains) = (&prm.vehicle, &prm.gains);
        let u = gains.kp * (x.p - self.plan_w[0]) + gains.kd * x.v + veh.g * E3;
        let a0 = veh.g * E3 - u.norm() * (x.q * E3);
        let inp = QpInput {
            p0: x.p,
            v0: x.v,
            a0,
            w0: self.plan_w[0],
            w_prev: self.w_prev,
            target,
            sphere_normals: &self.normals,
        };
        let st = self.qp.solve(&inp, &mut self.buf_w, &mut self.buf_p)?;
        self.stats.solves += 1;
        self.last = Some(st);
        self.stats.iterations += u64::from(st.iterations);
        self.stats.softened += u64::from(st.slack > 1e-3);
        self.stats.max_slack = self.stats.max_slack.max(st.slack);
        if st.solved {
            self.plan_p[0] = x.p;
            for k in 1..=n {
                self.plan_w[k] = self.buf_w[k - 1];
                self.plan_p[k] = self.buf_p[k - 1];
            }
        } else {
            self.stats.fallbacks += 1;
        }
        Ok(st.solved)
    }

    /// Move to the next knot: w_prev <- w_0, plan shifted by one, last knot held.
    fn advance_knot(&mut self) {
        let n = self.cfg.horizon;
        self.w_prev = self.plan_w[0];
        for k in 0..n {
            self.plan_w[k] = self.plan_w[k + 1];
            self.plan_p[k] = self.plan_p[k + 1];
        }
    }

    /// The cascade's output for the current applied reference, without moving it
    /// (after a solver error).
    pub fn hold(&self, design: &Design, x: &State) -> StepOutput {
        self.yaw.output(design, x)
    }

    /// One controller sample: solve at each knot, apply w on the planned line, yaw by
    /// the ERG's rule, and the cascade's (T, tau).
    pub fn step(&mut self, x: &State, reference: &Reference) -> Result<MpcStep, MpcError> {
        let solved = if self.phase == 0 {
            self.solve(x, reference)?
        } else {
            false
        };
        let a = self.phase as f64 / self.per_knot as f64;
        let w = self.plan_w[0] + a * (self.plan_w[1] - self.plan_w[0]);
        self.yaw.w = w;
        let out = self.yaw.step(&self.design, x, reference);
        self.phase += 1;
        if self.phase == self.per_knot {
            self.phase = 0;
            self.advance_knot();
        }
        Ok(MpcStep {
            w,
            theta: out.theta,
            thrust: out.thrust,
            torque: out.torque,
            out,
            solved,
        })
    }
}

/// The goal r turned about each sphere that blocks the straight path from `from` to r
/// (circulation, the counterpart of eq. 54-55): for a sphere within zeta of `from`
/// (gain (zeta - dist)/(zeta - delta) clamped to [0, 1], as eq. 53) whose grown ball
/// (R + delta) the segment crosses, r is moved by gain |r - from| along
/// p_perp = a Ker_1 + sqrt(1 - a^2) Ker_2 ([`kernel_basis`] of the unit vector towards
/// the centre), with the sign of (r - from) . p_perp (sgn^(0) = +1). Shared by the MPC
/// (from = the previous plan's last knot) and the CBF filter (from = p).
pub fn circulation_target(
    params: &uav_erg::params::Params,
    from: &Vector3<f64>,
    r: &Vector3<f64>,
) -> Vector3<f64> {
    let e = &params.erg;
    let mut t = *r;
    for s in &params.spheres {
        let to_c = s.center - from;
        let dist = to_c.norm();
        let gain = ((e.zeta - (dist - s.radius)) / (e.zeta - e.delta)).clamp(0.0, 1.0);
        if gain == 0.0 || dist == 0.0 || !blocks(s, from, r, e.delta) {
            continue;
        }
        let n = to_c / dist;
        let (k1, k2) = kernel_basis(&n);
        let a = e.circulation_a;
        let perp = a * k1 + (1.0 - a * a).sqrt() * k2;
        let sgn = if (r - from).dot(&perp) >= 0.0 {
            1.0
        } else {
            -1.0
        };
        t += gain * (r - from).norm() * sgn * perp;
    }
    t
}

/// Whether the segment from `a` to `r` passes through the sphere grown by `margin`
/// (and r itself is outside it: a goal inside the sphere is not "behind" it).
fn blocks(s: &uav_erg::params::Sphere, a: &Vector3<f64>, r: &Vector3<f64>, margin: f64) -> bool {
    let rad = s.radius + margin;
    if (r - s.center).norm() <= rad {
        return false;
    }
    let d = r - a;
    let len2 = d.norm_squared();
    if len2 == 0.0 {
        return false;
    }
    let t = ((s.center - a).dot(&d) / len2).clamp(0.0, 1.0);
    (a + t * d - s.center).norm() < rad
}
