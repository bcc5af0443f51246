//! A CBF-QP safety filter: the peer a control engineer would try beside the ERG and the
//! MPC reference governor (as PX4's CBF work and composite-CBF filters do on real
//! vehicles), on the same pre-stabilized system and constraint set.
//!
//! Each controller sample (every erg_step, i.e. at the position loop's rate):
//! 1. the nominal acceleration is the position PD's own (eq. 10):
//!    a_nom = -kp (p - r_c) - kd p', with r_c the goal r, or r turned about a sphere that
//!    blocks the straight path ([`crate::mpc::circulation_target`], the MPC's rule, the
//!    counterpart of eq. 54-55; without it a CBF-QP stops in front of a sphere whose
//!    centre lies on the line to the goal, the known CBF-QP deadlock, e.g. the paper's
//!    scenario);
//! 2. it is filtered by the QP of [`qp`]: min |a - a_nom|^2 subject to one
//!    exponential/high-order CBF condition per wall and per sphere ([`barrier`]), the
//!    thrust bound m |g e3 - a| <= T_max (a second-order cone, exact) and a tilt cone
//!    (the angle of g e3 - a from e3 at most `tilt_max`), solved by clarabel;
//! 3. the cascade is the core's, unchanged: the filtered a is the outer loop's output
//!    for the equivalent applied reference w_eq = p + (a + kd p')/kp (eq. 10 gives
//!    -kp (p - w_eq) - kd p' = a), so `uav_erg::erg::Governor::output` at w_eq computes
//!    u = m (g e3 - a), T = |u|, q_C (App. A) and the torque (eq. 14) with the core's
//!    functions. Yaw follows phi by the ERG's own yaw rule (eq. 29, 31b, 34, 38), as the
//!    MPC's does. w_eq is what the flight records as w (at rest w_eq = p, so the core's
//!    "reached" rule applies unchanged).
//!
//! Tuning ([`CbfConfig::for_design`]):
//! - class-K gains k1 = k2 = sqrt(kp) (1.047 1/s for the paper's kp = 1.0966): the
//!   barrier's worst-case approach h'' + (k1 + k2) h' + k1 k2 h = 0 is a critically damped
//!   loop with the position loop's stiffness k1 k2 = kp (natural frequency 1.05 rad/s, the
//!   PD's own), never crossing h = 0; equal real roots are the fastest approach without
//!   overshoot for that stiffness. Slower gains brake earlier; faster ones ask for more
//!   deceleration than the thrust and tilt cones allow (then the slack is used, counted).
//! - tilt_max = Delta-alpha (35 deg on the three compared scenarios): a commanded tilt
//!   jump from hover is at most the attitude-error limit.
//! - cost weight of the vertical deviation `vertical_weight` = 1: the plain
//!   |a - a_nom|^2 asked for. Measured consequence: far from the goal a_nom is far
//!   outside the cones (kp |p - r| = 88 m/s^2 at the paper's start), and the tilt cone
//!   |a_xy| <= tan(tilt_max) (g - a_z) lets an upward a_z buy horizontal acceleration, so
//!   the filter climbs (17-23 m on the compared scenarios, and it passes the paper's
//!   sphere over the top). `uav-erg compare --cbf-vertical-weight 100` keeps the
//!   altitude (climb < 1 m), the counterpart of PX4's vertical thrust priority.
//! - the margin delta of the scenario on every wall and sphere (as the ERG's r* and the
//!   MPC's rows), on the constraint set of `Scenario::params` (inflated by the vehicle's
//!   bounding radius).
//!
//! What it does not enforce: the attitude-error limit Delta-alpha and the torque limit
//! tau_max (the barrier acts on the commanded acceleration, whose changes the inner loop
//! follows with its own lag: tau_h = 2 hd/hp = 0.34 s, `crate::mpc::model`); nor does its
//! guarantee cover that lag: the conditions are exact for p'' = a, and delta is the only
//! margin for the achieved acceleration's lag. The flights count every violation with
//! the core's metrics (`uav_erg::sim::fly_with`, the same as the ERG's and the MPC's).
//!
//! Infeasibility: the barrier rows share one slack with an exact L1 penalty, so the QP
//! always has a solution (a = 0 satisfies the cones); a solve whose slack exceeds
//! [`INFEASIBLE_SLACK`] is counted as an infeasibility of the hard CBF-QP
//! ([`CbfStats::infeasible`]) and its least-violation acceleration is used. If clarabel
//! fails (status not solved, non-finite solution), the previous sample's filtered
//! acceleration is held (hover at the first sample), counted in [`CbfStats::fallbacks`].
//! Nothing panics.

pub mod barrier;
pub mod fly;
pub mod qp;

pub use fly::fly_cbf;

use barrier::{Gains, Halfspace};
use nalgebra::Vector3;
use qp::Qp;
use thiserror::Error;
use uav_erg::design::Design;
use uav_erg::erg::{Governor, Reference, StepOutput};
use uav_erg::model::State;
use uav_erg::ParamError;

/// Slack \[m/s^2\] above which a solve counts as an infeasible hard CBF-QP.
pub const INFEASIBLE_SLACK: f64 = 1e-6;

/// Errors of the CBF filter.
#[derive(Debug, Error)]
pub enum CbfError {
    #[error("invalid CBF setting `{field}` = {value}: {rule}")]
    Config {
        field: &'static str,
        value: String,
        rule: &'static str,
    },
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error("CBF solver: {0}")]
    Solver(String),
}

/// Tuning of the filter.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CbfConfig {
    /// Class-K gains k1, k2 [1/s] (module docs).
    pub gains: Gains,
    /// Largest commanded tilt of the thrust axis from vertical \[rad\], in (0, pi/2).
    pub tilt_max: f64,
    /// Weight w_z of the vertical deviation in the cost |a_xy - a_nom,xy|^2 +
    /// w_z (a_z - a_nom,z)^2 (> 0; 1 = the plain |a - a_nom|^2, module docs).
    pub vertical_weight: f64,
    /// Turn the nominal's goal about blocking spheres (module docs).
    pub circulation: bool,
    /// clarabel iteration cap.
    pub max_iter: u32,
}

impl CbfConfig {
    /// The documented default for a design: k1 = k2 = sqrt(kp), tilt_max = Delta-alpha.
    pub fn for_design(design: &Design) -> CbfConfig {
        let k = design.params.gains.kp.sqrt();
        CbfConfig {
            gains: Gains { k1: k, k2: k },
            tilt_max: design.params.limits.dalpha,
            vertical_weight: 1.0,
            circulation: true,
            max_iter: 50,
        }
    }

    fn validate(&self) -> Result<(), CbfError> {
        for (field, x) in [
            ("k1", self.gains.k1),
            ("k2", self.gains.k2),
            ("vertical_weight", self.vertical_weight),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return Err(CbfError::Config {
                    field,
                    value: x.to_string(),
                    rule: "must be finite and > 0",
                });
            }
        }
        let t = self.tilt_max;
        if !(t.is_finite() && t > 0.0 && t < std::f64::consts::FRAC_PI_2) {
            return Err(CbfError::Config {
                field: "tilt_max",
                value: t.to_string(),
                rule: "must be in (0, pi/2) rad",
            });
        }
        if self.max_iter == 0 {
            return Err(CbfError::Config {
                field: "max_iter",
                value: "0".into(),
                rule: "must be >= 1",
            });
        }
        Ok(())
    }
}

/// Counters of one flight.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct CbfStats {
    pub solves: u64,
    /// Solves whose hard barrier conditions could not all hold within the thrust and
    /// tilt cones (slack > [`INFEASIBLE_SLACK`]): the least-violation acceleration flew.
    pub infeasible: u64,
    /// The largest slack \[m/s^2\].
    pub max_slack: f64,
    /// Failed solves (clarabel status): the previous filtered acceleration was held.
    pub fallbacks: u64,
    /// Samples where the filter changed a_nom by more than 1e-6 m/s^2.
    pub interventions: u64,
    pub iterations: u64,
}

/// What one sample of the filter produces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CbfStep {
    /// The PD's nominal acceleration and the filtered one \[m/s^2\].
    pub a_nom: Vector3<f64>,
    pub a: Vector3<f64>,
    /// The equivalent applied reference p + (a + kd p')/kp.
    pub w_eq: Vector3<f64>,
    /// The cascade's output for (w_eq, theta).
    pub out: StepOutput,
    /// The solve's slack (0 after a fallback).
    pub slack: f64,
    /// Whether clarabel solved this sample's QP.
    pub solved: bool,
}

/// The CBF-QP safety filter with its yaw governor.
pub struct CbfFilter {
    design: Design,
    cfg: CbfConfig,
    qp: Qp,
    rows: Vec<Halfspace>,
    yaw: Governor,
    last_a: Vector3<f64>,
    pub stats: CbfStats,
}

impl CbfFilter {
    /// The filter for `design` (its inflated walls and spheres, delta, gains and
    /// limits), starting at `x0` (the yaw governor checks eq. 56 as the ERG's).
    pub fn new(design: &Design, x0: &State, cfg: CbfConfig) -> Result<CbfFilter, CbfError> {
        cfg.validate()?;
        let p = &design.params;
        let n = p.walls.len() + p.spheres.len();
        let qp = Qp::new(
            n,
            p.limits.t_max / p.vehicle.m,
            p.vehicle.g,
            cfg.tilt_max,
            cfg.vertical_weight,
            cfg.max_iter,
        )?;
        let yaw = Governor::new(design, x0, None)?;
        Ok(CbfFilter {
            design: design.clone(),
            cfg,
            qp,
            rows: Vec::with_capacity(n),
            yaw,
            last_a: Vector3::zeros(),
            stats: CbfStats::default(),
        })
    }

    pub fn config(&self) -> &CbfConfig {
        &self.cfg
    }

    /// The barrier rows of the last [`CbfFilter::filter`] call.
    pub fn rows(&self) -> &[Halfspace] {
        &self.rows
    }

    /// The PD's nominal acceleration (eq. 10) toward the goal, turned about blocking
    /// spheres if `circulation` is on.
    pub fn nominal(&self, x: &State, r: &Vector3<f64>) -> Vector3<f64> {
        let p = &self.design.params;
        let goal = if self.cfg.circulation {
            crate::mpc::circulation_target(p, &x.p, r)
        } else {
            *r
        };
        -p.gains.kp * (x.p - goal) - p.gains.kd * x.v
    }

    /// The filtered acceleration for the state `x` and nominal `a_nom`, with the slack
    /// and whether clarabel solved (else the previous filtered acceleration, counted).
    pub fn filter(
        &mut self,
        x: &State,
        a_nom: &Vector3<f64>,
    ) -> Result<(Vector3<f64>, f64, bool), CbfError> {
        let p = &self.design.params;
        let (k, delta) = (self.cfg.gains, p.erg.delta);
        self.rows.clear();
        for w in &p.walls {
            self.rows.push(barrier::wall(w, delta, &k, &x.p, &x.v));
        }
        for s in &p.spheres {
            self.rows.push(barrier::sphere(s, delta, &k, &x.p, &x.v));
        }
        let (a, st) = self.qp.solve(a_nom, &self.rows)?;
        self.stats.solves += 1;
        self.stats.iterations += u64::from(st.iterations);
        if !st.solved {
            self.stats.fallbacks += 1;
            return Ok((self.last_a, 0.0, false));
        }
        self.stats.infeasible += u64::from(st.slack > INFEASIBLE_SLACK);
        self.stats.max_slack = self.stats.max_slack.max(st.slack);
        self.stats.interventions += u64::from((a - a_nom).amax() > 1e-6);
        self.last_a = a;
        Ok((a, st.slack, true))
    }

    /// The cascade's output at the equivalent reference of `a`, without moving the yaw.
    fn output_for(&mut self, x: &State, a: &Vector3<f64>) -> (Vector3<f64>, StepOutput) {
        let g = &self.design.params.gains;
        let w_eq = x.p + (a + g.kd * x.v) / g.kp;
        self.yaw.w = w_eq;
        (w_eq, self.yaw.output(&self.design, x))
    }

    /// One controller sample: nominal, filter, the core's cascade at w_eq, the yaw step.
    pub fn step(&mut self, x: &State, reference: &Reference) -> Result<CbfStep, CbfError> {
        let a_nom = self.nominal(x, &reference.r);
        let (a, slack, solved) = self.filter(x, &a_nom)?;
        let (w_eq, out) = self.output_for(x, &a);
        self.yaw.integrate(&self.design, &out, reference);
        Ok(CbfStep {
            a_nom,
            a,
            w_eq,
            out,
            slack,
            solved,
        })
    }

    /// The cascade's output holding the previous filtered acceleration (after a
    /// solver error).
    pub fn hold(&mut self, x: &State) -> StepOutput {
        let a = self.last_a;
        self.output_for(x, &a).1
    }
}
