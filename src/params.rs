//! Parameters of the vehicle, the cascade controller, the constraints and the ERG,
//! with their validation. Defaults are the paper's section 6 example, plus the ERG
//! tuning this project chose for it (the paper gives none; see `ErgTuning::paper`).
//!
//! # Example
//! ```
//! use uav_erg::params::{Params, Wall};
//! let mut p = Params::paper();
//! p.walls.push(Wall { c: nalgebra::Vector3::new(0.0, 3.0, 4.0), d: 10.0 });
//! let v = p.validated().unwrap(); // normals normalized (eq. 50)
//! assert!((v.walls[1].c.norm() - 1.0).abs() < 1e-15 && v.walls[1].d == 2.0);
//! ```

use crate::error::ParamError;
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

/// Rigid-body parameters of eq. 2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Vehicle {
    /// Mass m \[kg\].
    pub m: f64,
    /// Inertia J [kg m^2], body frame, symmetric positive definite.
    pub j: Matrix3<f64>,
    /// Gravity g [m/s^2], along +e3 (z down).
    pub g: f64,
}

/// Gains of the outer (eq. 10) and inner (eq. 14) loops.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    pub kp: f64,
    pub kd: f64,
    pub hp: f64,
    pub hd: f64,
}

/// Input and attitude-error limits (eq. 4a, 4b, 19).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    /// T_max \[N\] (> m g).
    pub t_max: f64,
    /// tau_max [N m].
    pub tau_max: f64,
    /// Delta-alpha \[rad\]: the largest attitude error the ERG allows.
    pub dalpha: f64,
}

/// A planar no-fly constraint c^T p + d >= 0 (eq. 4c); `c` is normalized on validation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    pub c: Vector3<f64>,
    pub d: f64,
}

impl Wall {
    /// Signed distance of the point p to the wall plane (positive on the admissible side).
    #[inline]
    pub fn distance(&self, p: &Vector3<f64>) -> f64 {
        self.c.dot(p) + self.d
    }
}

/// A spherical no-fly zone |p - p0| >= R (eq. 4d).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sphere {
    pub center: Vector3<f64>,
    pub radius: f64,
}

impl Sphere {
    /// Signed distance of the point p to the sphere surface (positive outside).
    #[inline]
    pub fn distance(&self, p: &Vector3<f64>) -> f64 {
        (p - self.center).norm() - self.radius
    }
}

/// ERG tuning: gains of the dynamic safety margins, navigation field shape and the
/// governor's integration step. The paper leaves all of these free.
///
/// Deserialized (scenario `[erg]`, Python `Scenario.from_dict`) through
/// [`ErgTuningSpec`]: the kappas, `horizon_s` and `kappa_terminal` may be omitted and
/// then take the chosen margin kind's defaults ([`MarginKappas`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "ErgTuningSpec")]
pub struct ErgTuning {
    /// kappa_w of eq. 33 [1/s per unit of V_Out].
    pub kappa_w: f64,
    /// kappa_theta of eq. 34.
    pub kappa_theta: f64,
    /// kappa_tau of eq. 38.
    pub kappa_tau: f64,
    /// kappa_T of eq. 45.
    pub kappa_t: f64,
    /// kappa_wall of eq. 49.
    pub kappa_wall: f64,
    /// kappa_obs of eq. 52.
    pub kappa_obs: f64,
    /// Delta Gamma_In of eq. 33 \[rad\].
    pub dgamma_in: f64,
    /// Delta Gamma_Out of eq. 34.
    pub dgamma_out: f64,
    /// eta_w of eq. 31a \[m\].
    pub eta_w: f64,
    /// eta_theta of eq. 31b \[rad\].
    pub eta_theta: f64,
    /// zeta: influence distance of walls and spheres, eq. 50, 53 \[m\].
    pub zeta: f64,
    /// delta: static safety margin, eq. 50, 53 \[m\] (0 < delta < zeta).
    pub delta: f64,
    /// a in [0, 1] of eq. 55: mix of the two kernel vectors in the circulation term.
    pub circulation_a: f64,
    /// Sample period of the controller and the ERG integration \[s\].
    pub erg_step: f64,
    /// Which dynamic safety margins the ERG uses (`crate::erg::lyapunov` or
    /// `crate::erg::trajectory`); the paper's Lyapunov margins by default.
    pub dsm: Dsm,
    /// Horizon of the trajectory margins' prediction \[s\] (unused by the Lyapunov ones).
    pub horizon_s: f64,
    /// kappa of the trajectory margins' terminal condition [m/s per unit of the
    /// normalized Lyapunov margin at the horizon's end] (unused by the Lyapunov ones).
    pub kappa_terminal: f64,
    /// Robust margin: the bound d_max on an external acceleration [m/s^2] the walls and
    /// spheres are tightened for (`design::robust`; 0: off, the paper's ERG).
    pub disturbance_accel_max: f64,
    /// Disturbance observer bandwidth L [rad/s] (`observer`; 0: off). Its estimate of the
    /// external acceleration is fed forward in u of eq. 10.
    pub observer_bandwidth: f64,
    /// How the governor moves (w, theta) (`erg.step_rule`): the paper's Euler step of the
    /// navigation field scaled by Delta_w (default), or the verified jump
    /// (`crate::erg::fast`, trajectory margins only).
    pub step_rule: StepRule,
}

/// [`ErgTuning`] as a scenario's `[erg]` table gives it: the kappas, `horizon_s` and
/// `kappa_terminal` optional (omitted: [`Dsm::default_kappas`] of `dsm`; given: as
/// given), `dsm`, the robust margin, the observer and `step_rule` with their defaults,
/// the field's parameters required. Unknown keys are errors.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErgTuningSpec {
    #[serde(default)]
    pub kappa_w: Option<f64>,
    #[serde(default)]
    pub kappa_theta: Option<f64>,
    #[serde(default)]
    pub kappa_tau: Option<f64>,
    #[serde(default)]
    pub kappa_t: Option<f64>,
    #[serde(default)]
    pub kappa_wall: Option<f64>,
    #[serde(default)]
    pub kappa_obs: Option<f64>,
    pub dgamma_in: f64,
    pub dgamma_out: f64,
    pub eta_w: f64,
    pub eta_theta: f64,
    pub zeta: f64,
    pub delta: f64,
    pub circulation_a: f64,
    pub erg_step: f64,
    #[serde(default)]
    pub dsm: Dsm,
    #[serde(default)]
    pub horizon_s: Option<f64>,
    #[serde(default)]
    pub kappa_terminal: Option<f64>,
    #[serde(default)]
    pub disturbance_accel_max: f64,
    #[serde(default)]
    pub observer_bandwidth: f64,
    #[serde(default)]
    pub step_rule: StepRule,
}

impl From<ErgTuningSpec> for ErgTuning {
    fn from(s: ErgTuningSpec) -> ErgTuning {
        let k = s.dsm.default_kappas().with_given(&GivenKappas {
            kappa_w: s.kappa_w,
            kappa_theta: s.kappa_theta,
            kappa_tau: s.kappa_tau,
            kappa_t: s.kappa_t,
            kappa_wall: s.kappa_wall,
            kappa_obs: s.kappa_obs,
            horizon_s: s.horizon_s,
            kappa_terminal: s.kappa_terminal,
        });
        ErgTuning {
            dgamma_in: s.dgamma_in,
            dgamma_out: s.dgamma_out,
            eta_w: s.eta_w,
            eta_theta: s.eta_theta,
            zeta: s.zeta,
            delta: s.delta,
            circulation_a: s.circulation_a,
            erg_step: s.erg_step,
            dsm: s.dsm,
            disturbance_accel_max: s.disturbance_accel_max,
            observer_bandwidth: s.observer_bandwidth,
            step_rule: s.step_rule,
            ..ErgTuning::paper().with_kappas(k)
        }
    }
}

/// How the governor moves the applied reference (scenario `erg.step_rule`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepRule {
    /// w' = Delta_w rho_w, theta' = Delta_theta rho_theta (eq. 29), one Euler step per
    /// sample.
    #[default]
    Field,
    /// Every `crate::erg::fast::JUMP_EVERY` samples, (w, theta) jumps as far along the
    /// navigation field's flow as a trajectory-margin prediction verifies (bisection);
    /// held in between. Requires `dsm = "trajectory"`.
    VerifiedJump,
}

/// The kind of dynamic safety margin (scenario `erg.dsm`, FMU `dsm` 0/1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dsm {
    /// The paper's Lyapunov level-set margins (section 5): code 0.
    #[default]
    Lyapunov,
    /// Margins along the predicted closed loop with (w, theta) held, with the Lyapunov
    /// set as terminal condition (`crate::erg::trajectory`): code 1.
    Trajectory,
}

impl Dsm {
    /// The FMU's integer code of the margin kind alone: 0 Lyapunov, 1 trajectory (the
    /// field step rule; [`margins_code`] also names the verified jump).
    pub fn code(self) -> i32 {
        margins_code(self, StepRule::Field)
    }

    /// The margin kind of an integer code 0 or 1; an error names the value and the rule
    /// (code 2, the verified jump, is [`margins_from_code`]'s).
    pub fn from_code(code: i32) -> Result<Dsm, ParamError> {
        match margins_from_code(code)? {
            (dsm, StepRule::Field) => Ok(dsm),
            (_, StepRule::VerifiedJump) => Err(ParamError::invalid(
                "dsm",
                code,
                "a margin kind alone is 0 (lyapunov) or 1 (trajectory); 2 also sets the step rule",
            )),
        }
    }

    /// The kappas this kind flies well with when none are given ([`MarginKappas`]).
    pub fn default_kappas(self) -> MarginKappas {
        match self {
            Dsm::Lyapunov => MarginKappas::LYAPUNOV,
            Dsm::Trajectory => MarginKappas::TRAJECTORY,
        }
    }
}

/// The integer codes of the governor's margins (FMU `dsm`, C API `dsm`): the one table.
pub const MARGIN_CODES: [(i32, Dsm, StepRule); 3] = [
    (0, Dsm::Lyapunov, StepRule::Field),
    (1, Dsm::Trajectory, StepRule::Field),
    (2, Dsm::Trajectory, StepRule::VerifiedJump),
];

/// The code of a margin kind and step rule in [`MARGIN_CODES`] (the Lyapunov margins
/// have only the field step rule: 0 whatever `rule`).
pub fn margins_code(dsm: Dsm, rule: StepRule) -> i32 {
    match (dsm, rule) {
        (Dsm::Lyapunov, _) => 0,
        (Dsm::Trajectory, StepRule::Field) => 1,
        (Dsm::Trajectory, StepRule::VerifiedJump) => 2,
    }
}

/// The margin kind and step rule of a code of [`MARGIN_CODES`]: 0 Lyapunov, 1
/// trajectory, 2 trajectory with the verified jump; an error names the value.
pub fn margins_from_code(code: i32) -> Result<(Dsm, StepRule), ParamError> {
    MARGIN_CODES
        .iter()
        .find(|(c, _, _)| *c == code)
        .map(|&(_, dsm, rule)| (dsm, rule))
        .ok_or_else(|| {
            ParamError::invalid(
                "dsm",
                code,
                "dsm must be 0 (lyapunov), 1 (trajectory) or 2 (trajectory, verified jump)",
            )
        })
}

/// The margin gains, whose meaning depends on the margin kind, and the trajectory
/// margins' horizon and terminal kappa: the defaults a front end applies for the
/// chosen kind when the user gives none (scenario `[erg]` keys omitted, FMU start 0,
/// Python and CLI through the scenario). Given values always win.
///
/// Units differ by kind: the Lyapunov margins scale level-set differences of Lyapunov
/// functions (eq. 33-52: 1/s per unit of V, V in m^2/s^2 or rad^2), the trajectory
/// margins scale physical slacks along a prediction (per rad, N m, N, m;
/// `crate::erg::trajectory`). One set of numbers cannot serve both: the Lyapunov
/// kappas on the trajectory margins move w ~30x slower than they allow.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarginKappas {
    pub kappa_w: f64,
    pub kappa_theta: f64,
    pub kappa_tau: f64,
    pub kappa_t: f64,
    pub kappa_wall: f64,
    pub kappa_obs: f64,
    pub horizon_s: f64,
    pub kappa_terminal: f64,
}

impl MarginKappas {
    /// The Lyapunov margins' kappas every scenario of `scenarios/` flies with (paper
    /// example: reached in 34.2 s): kappa_tau = 20 lets the yaw reference turn while the
    /// torque norm is well below tau_max, kappa_wall = kappa_obs = 5 let w approach the
    /// sphere's influence region at the attraction's pace. Horizon and terminal kappa
    /// are unused by these margins (the trajectory ones' values, so that switching
    /// `dsm` alone changes nothing else).
    pub const LYAPUNOV: MarginKappas = MarginKappas {
        kappa_w: 0.5,
        kappa_theta: 1.0,
        kappa_tau: 20.0,
        kappa_t: 0.5,
        kappa_wall: 5.0,
        kappa_obs: 5.0,
        horizon_s: 3.0,
        kappa_terminal: 10.0,
    };

    /// The trajectory margins' kappas (paper example: reached in 18.1 s with the field
    /// step, 11.8 s with the verified jump; docs/trajectory.md): kappa_w = 30 /rad,
    /// kappa_theta = 2, kappa_tau = 100 /(N m), kappa_T = 0.5 /N, kappa_wall = kappa_obs
    /// = 5 /m, a 3 s horizon (the outer loop settles in ~4 s; the terminal condition
    /// covers the rest) and kappa_terminal = 10 m/s.
    pub const TRAJECTORY: MarginKappas = MarginKappas {
        kappa_w: 30.0,
        kappa_theta: 2.0,
        kappa_tau: 100.0,
        kappa_t: 0.5,
        kappa_wall: 5.0,
        kappa_obs: 5.0,
        horizon_s: 3.0,
        kappa_terminal: 10.0,
    };

    /// The defaults of the margin kind `dsm` ([`Dsm::default_kappas`]).
    pub fn defaults_for(dsm: Dsm) -> MarginKappas {
        dsm.default_kappas()
    }

    /// These kappas with each of `given` that is `Some` in its place (given values win).
    pub fn with_given(self, given: &GivenKappas) -> MarginKappas {
        MarginKappas {
            kappa_w: given.kappa_w.unwrap_or(self.kappa_w),
            kappa_theta: given.kappa_theta.unwrap_or(self.kappa_theta),
            kappa_tau: given.kappa_tau.unwrap_or(self.kappa_tau),
            kappa_t: given.kappa_t.unwrap_or(self.kappa_t),
            kappa_wall: given.kappa_wall.unwrap_or(self.kappa_wall),
            kappa_obs: given.kappa_obs.unwrap_or(self.kappa_obs),
            horizon_s: given.horizon_s.unwrap_or(self.horizon_s),
            kappa_terminal: given.kappa_terminal.unwrap_or(self.kappa_terminal),
        }
    }
}

/// The kappas a user gave (None: the margin kind's default, [`MarginKappas`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GivenKappas {
    pub kappa_w: Option<f64>,
    pub kappa_theta: Option<f64>,
    pub kappa_tau: Option<f64>,
    pub kappa_t: Option<f64>,
    pub kappa_wall: Option<f64>,
    pub kappa_obs: Option<f64>,
    pub horizon_s: Option<f64>,
    pub kappa_terminal: Option<f64>,
}

/// Largest accepted `horizon_s` \[s\] (the prediction's cost grows with it).
pub const HORIZON_MAX_S: f64 = 20.0;

/// The disturbance observer's output filter bandwidth over its own, L_f / L
/// (`observer`): a decade, so that the estimate's lag grows by a tenth while the
/// velocity noise it feeds forward drops to ~sqrt(L_f h / 2) of L n_v.
pub const OBSERVER_FILTER_RATIO: f64 = 10.0;

/// Optional overrides of the offline design's automatic choices.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DesignChoices {
    /// epsilon of eq. 11 in (0, 1); None: maximize the admissible Delta-alpha.
    pub epsilon: Option<f64>,
    /// eta of eq. 15 in (0, eta_bar); None: see `design::inner::choose_eta`.
    pub eta: Option<f64>,
}

/// The measurement noise the controller is fed (zero: exact sensing), per axis, as the
/// scenario's `[sensing]` declares it: the design reserves margin for it
/// (`design::noise`, SPEC section 15).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MeasurementNoise {
    /// Standard deviations of the position \[m\], velocity \[m/s\], attitude (a small body
    /// rotation) \[rad\] and angular-rate \[rad/s\] noise, per axis.
    pub sigma_p: f64,
    pub sigma_v: f64,
    pub sigma_attitude: f64,
    pub sigma_omega: f64,
}

impl MeasurementNoise {
    /// Whether every standard deviation is zero.
    pub fn is_zero(&self) -> bool {
        self.sigma_p == 0.0
            && self.sigma_v == 0.0
            && self.sigma_attitude == 0.0
            && self.sigma_omega == 0.0
    }
}

/// Everything the offline design and the per-sample step need.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Params {
    pub vehicle: Vehicle,
    pub gains: Gains,
    pub limits: Limits,
    pub choices: DesignChoices,
    pub erg: ErgTuning,
    pub walls: Vec<Wall>,
    pub spheres: Vec<Sphere>,
    /// The sensing noise the margins reserve for (zero by default).
    #[serde(default)]
    pub noise: MeasurementNoise,
    /// The vehicle's rotors, when it declares them (a scenario's `[rotors]`, a flight on
    /// the quadrotor plant, the FMU's rotor parameters): the certificate is then measured
    /// on the ideal body and on this rotor model (motor lag, allocation and saturation,
    /// rotor and parasitic drag: `rotors::body`), and T_max is capped at what the rotors
    /// produce with tau_max (`rotors::capacity`). None: the ideal rigid body of eq. 2.
    #[serde(default)]
    pub rotors: Option<crate::rotors::RotorsSpec>,
}

impl Vehicle {
    /// Section 6: m = 2 kg, J = diag(0.0082, 0.0082, 0.0164) kg m^2, g = 9.81.
    pub fn paper() -> Self {
        Vehicle {
            m: 2.0,
            j: Matrix3::from_diagonal(&Vector3::new(0.0082, 0.0082, 0.0164)),
            g: 9.81,
        }
    }
}

impl Gains {
    /// Section 6: kp = 1.0966, kd = 1.4661, hp = 22.4808, hd = 3.7768.
    pub fn paper() -> Self {
        Gains {
            kp: 1.0966,
            kd: 1.4661,
            hp: 22.4808,
            hd: 3.7768,
        }
    }
}

impl Limits {
    /// Section 6: T_max = 39.24 N, tau_max = 0.2 N m, Delta-alpha = 35 deg.
    pub fn paper() -> Self {
        Limits {
            t_max: 39.24,
            tau_max: 0.2,
            dalpha: 35f64.to_radians(),
        }
    }
}

impl ErgTuning {
    /// The tuning this project flies the paper example with (the paper gives no values).
    ///
    /// Reasons, measured on the ideal plant (`uav-erg fly scenarios/paper.toml`):
    /// - `kappa_tau` sets how fast the references may move while the torque norm is
    ///   below tau_max; with hd = 3.78 N m s, 0.2 N m allows only ~0.05 rad/s of
    ///   damping-limited rate, so the yaw reference must move slowly: kappa_tau = 1.
    /// - `kappa_w`, `kappa_t`, `kappa_wall`, `kappa_obs` scale Lyapunov margins of
    ///   order 1-100 (m^2/s^2); 0.2-0.5 keeps |w'| at a few m/s, which the outer loop
    ///   (natural frequency 1.05 rad/s) follows closely.
    /// - zeta = 3 m, delta = 0.5 m: the sphere's influence region starts 3 m from its
    ///   surface; w stays at least 0.5 m outside the (inflated) constraint.
    ///
    /// This is the core's fixture ([`Params::paper`], and a scenario without `[erg]`):
    /// `scenarios/*.toml` fly the Lyapunov margins with [`MarginKappas::LYAPUNOV`]
    /// (kappa_tau 20, kappa_wall = kappa_obs 5) and zeta 5 m, delta 1 m, and an `[erg]`
    /// table that omits the kappas gets [`MarginKappas`]'s of its `dsm`.
    pub fn paper() -> Self {
        ErgTuning {
            kappa_w: 0.5,
            kappa_theta: 1.0,
            kappa_tau: 1.0,
            kappa_t: 0.5,
            kappa_wall: 0.5,
            kappa_obs: 0.5,
            dgamma_in: 5f64.to_radians(),
            dgamma_out: 1.0,
            eta_w: 1.0,
            eta_theta: 0.2,
            zeta: 3.0,
            delta: 0.5,
            circulation_a: 1.0,
            erg_step: 1e-3,
            dsm: Dsm::Lyapunov,
            horizon_s: MarginKappas::LYAPUNOV.horizon_s,
            kappa_terminal: MarginKappas::LYAPUNOV.kappa_terminal,
            disturbance_accel_max: 0.0,
            observer_bandwidth: 0.0,
            step_rule: StepRule::Field,
        }
    }
}

impl ErgTuning {
    /// The kappas, horizon and terminal kappa of this tuning.
    pub fn kappas(&self) -> MarginKappas {
        MarginKappas {
            kappa_w: self.kappa_w,
            kappa_theta: self.kappa_theta,
            kappa_tau: self.kappa_tau,
            kappa_t: self.kappa_t,
            kappa_wall: self.kappa_wall,
            kappa_obs: self.kappa_obs,
            horizon_s: self.horizon_s,
            kappa_terminal: self.kappa_terminal,
        }
    }

    /// This tuning with the kappas, horizon and terminal kappa `k`.
    pub fn with_kappas(self, k: MarginKappas) -> ErgTuning {
        ErgTuning {
            kappa_w: k.kappa_w,
            kappa_theta: k.kappa_theta,
            kappa_tau: k.kappa_tau,
            kappa_t: k.kappa_t,
            kappa_wall: k.kappa_wall,
            kappa_obs: k.kappa_obs,
            horizon_s: k.horizon_s,
            kappa_terminal: k.kappa_terminal,
            ..self
        }
    }

    /// This tuning flown with the margins `dsm` and step rule `rule`, with the kappas
    /// (horizon, terminal kappa) of that kind's defaults ([`MarginKappas`]) unless this
    /// tuning is already of kind `dsm` (then its own). The field's parameters stay.
    pub fn for_margins(self, dsm: Dsm, rule: StepRule) -> ErgTuning {
        let k = if self.dsm == dsm {
            self.kappas()
        } else {
            dsm.default_kappas()
        };
        ErgTuning {
            dsm,
            step_rule: rule,
            ..self.with_kappas(k)
        }
    }
}

impl Default for ErgTuning {
    fn default() -> Self {
        ErgTuning::paper()
    }
}

impl Params {
    /// The paper's section 6 example with this project's ERG tuning.
    pub fn paper() -> Self {
        Params {
            vehicle: Vehicle::paper(),
            gains: Gains::paper(),
            limits: Limits::paper(),
            choices: DesignChoices::default(),
            erg: ErgTuning::paper(),
            walls: vec![Wall {
                c: Vector3::new(1.0, 1.0, 0.0) / 2f64.sqrt(),
                d: 60.0 / 2f64.sqrt(),
            }],
            spheres: vec![Sphere {
                center: Vector3::new(0.0, 23.0, 0.0),
                radius: 8.0,
            }],
            noise: MeasurementNoise::default(),
            rotors: None,
        }
    }

    /// Check every rule that a step needs; normalize wall normals (eq. 50, footnote 4).
    /// Returns the validated copy.
    pub fn validated(&self) -> Result<Params, ParamError> {
        let mut p = self.clone();
        let v = &p.vehicle;
        positive("m", v.m)?;
        positive("g", v.g)?;
        let names = [
            ["J_xx", "J_xy", "J_xz"],
            ["J_xy", "J_yy", "J_yz"],
            ["J_xz", "J_yz", "J_zz"],
        ];
        for (i, row) in names.iter().enumerate() {
            for (k, name) in row.iter().enumerate() {
                finite(*name, v.j[(i, k)])?;
            }
        }
        for (i, k) in [(0, 1), (0, 2), (1, 2)] {
            let (a, b) = (v.j[(i, k)], v.j[(k, i)]);
            if (a - b).abs() > 1e-12 * (1.0 + a.abs().max(b.abs())) {
                return Err(ParamError::invalid(
                    names[i][k],
                    format!("{a} vs {b}"),
                    "J must be symmetric",
                ));
            }
        }
        let eig = SymmetricEigen::new(v.j).eigenvalues;
        let lmin = eig.min();
        if lmin <= 0.0 {
            return Err(ParamError::invalid(
                "J",
                format!("smallest eigenvalue {lmin:e}"),
                "J must be positive definite",
            ));
        }
        let g = &p.gains;
        positive("kp", g.kp)?;
        positive("kd", g.kd)?;
        positive("hp", g.hp)?;
        positive("hd", g.hd)?;
        let l = &p.limits;
        finite("T_max", l.t_max)?;
        if l.t_max <= v.m * v.g {
            return Err(ParamError::invalid(
                "T_max",
                l.t_max,
                "T_max must exceed m g (eq. 4a)",
            ));
        }
        positive("tau_max", l.tau_max)?;
        positive("dalpha_deg", l.dalpha)?;
        if l.dalpha >= std::f64::consts::FRAC_PI_2 {
            return Err(ParamError::invalid(
                "dalpha_deg",
                l.dalpha.to_degrees(),
                "Delta-alpha must be below 90 deg",
            ));
        }
        if let Some(e) = p.choices.epsilon {
            if !(e > 0.0 && e < 1.0) {
                return Err(ParamError::invalid(
                    "epsilon",
                    e,
                    "epsilon must lie in (0, 1) (eq. 11)",
                ));
            }
        }
        if let Some(e) = p.choices.eta {
            positive("eta", e)?;
        }
        let e = &p.erg;
        for (name, x) in [
            ("kappa_w", e.kappa_w),
            ("kappa_theta", e.kappa_theta),
            ("kappa_tau", e.kappa_tau),
            ("kappa_T", e.kappa_t),
            ("kappa_wall", e.kappa_wall),
            ("kappa_obs", e.kappa_obs),
            ("dGamma_in", e.dgamma_in),
            ("dGamma_out", e.dgamma_out),
            ("eta_w", e.eta_w),
            ("eta_theta", e.eta_theta),
            ("zeta", e.zeta),
            ("delta", e.delta),
            ("erg_step", e.erg_step),
            ("horizon_s", e.horizon_s),
            ("kappa_terminal", e.kappa_terminal),
        ] {
            positive(name, x)?;
        }
        if !(e.disturbance_accel_max.is_finite() && e.disturbance_accel_max >= 0.0) {
            return Err(ParamError::invalid(
                "disturbance_accel_max",
                e.disturbance_accel_max,
                "must be finite and >= 0 (0: no robust margin)",
            ));
        }
        if !(e.observer_bandwidth.is_finite() && e.observer_bandwidth >= 0.0) {
            return Err(ParamError::invalid(
                "observer_bandwidth",
                e.observer_bandwidth,
                "must be finite and >= 0 (0: no disturbance observer)",
            ));
        }
        if e.observer_bandwidth * e.erg_step > 0.5 {
            return Err(ParamError::invalid(
                "observer_bandwidth",
                e.observer_bandwidth,
                "L erg_step must be at most 0.5 (the observer must be slower than the sampling)",
            ));
        }
        if e.step_rule == StepRule::VerifiedJump && e.dsm != Dsm::Trajectory {
            return Err(ParamError::invalid(
                "step_rule",
                "verified_jump",
                "the verified jump verifies each jump with the trajectory margins' prediction: use dsm = \"trajectory\"",
            ));
        }
        if e.dsm == Dsm::Trajectory && e.disturbance_accel_max > 0.0 {
            return Err(ParamError::invalid(
                "disturbance_accel_max",
                e.disturbance_accel_max,
                "the trajectory margins predict the undisturbed loop: use dsm = \"lyapunov\" with the robust margin, or disturbance_accel_max = 0",
            ));
        }
        if e.dsm == Dsm::Trajectory && e.observer_bandwidth > 0.0 {
            return Err(ParamError::invalid(
                "observer_bandwidth",
                e.observer_bandwidth,
                "the trajectory margins predict the loop without the observer's feed-forward: use dsm = \"lyapunov\" with the observer, or observer_bandwidth = 0",
            ));
        }
        let n = &p.noise;
        for (name, x) in [
            ("noise.sigma_p", n.sigma_p),
            ("noise.sigma_v", n.sigma_v),
            ("noise.sigma_attitude", n.sigma_attitude),
            ("noise.sigma_omega", n.sigma_omega),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(ParamError::invalid(name, x, "must be finite and >= 0"));
            }
        }
        if let Some(r) = &p.rotors {
            r.check()?;
            crate::rotors::Rotors::from_spec(r)?.hover_speed(p.vehicle.m, p.vehicle.g)?;
        }
        if n.sigma_attitude > 30f64.to_radians() {
            return Err(ParamError::invalid(
                "noise.sigma_attitude",
                n.sigma_attitude,
                "the attitude noise must be a small rotation (at most 30 deg per axis)",
            ));
        }
        if e.delta >= e.zeta {
            return Err(ParamError::invalid(
                "delta",
                e.delta,
                "the static margin delta must be below zeta (eq. 50)",
            ));
        }
        if !(0.0..=1.0).contains(&e.circulation_a) {
            return Err(ParamError::invalid(
                "circulation_a",
                e.circulation_a,
                "a must lie in [0, 1] (eq. 55)",
            ));
        }
        if e.erg_step > 0.1 {
            return Err(ParamError::invalid(
                "erg_step",
                e.erg_step,
                "the controller period must be at most 0.1 s",
            ));
        }
        if e.horizon_s > HORIZON_MAX_S {
            return Err(ParamError::invalid(
                "horizon_s",
                e.horizon_s,
                "the prediction horizon must be at most 20 s",
            ));
        }
        for (i, w) in p.walls.iter_mut().enumerate() {
            for (k, x) in w.c.iter().enumerate() {
                finite(format!("wall{}_c_{}", i + 1, ["x", "y", "z"][k]), *x)?;
            }
            finite(format!("wall{}_d", i + 1), w.d)?;
            let n = w.c.norm();
            if n < 1e-9 {
                return Err(ParamError::invalid(
                    format!("wall{}_c", i + 1),
                    n,
                    "the wall normal c must be non-zero",
                ));
            }
            w.c /= n;
            w.d /= n;
        }
        for (i, s) in p.spheres.iter().enumerate() {
            for (k, x) in s.center.iter().enumerate() {
                finite(format!("sphere{}_{}", i + 1, ["x", "y", "z"][k]), *x)?;
            }
            positive(format!("sphere{}_R", i + 1), s.radius)?;
        }
        Ok(p)
    }
}

fn finite(field: impl Into<String>, x: f64) -> Result<(), ParamError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(ParamError::invalid(field, x, "must be finite"))
    }
}

fn positive(field: impl Into<String>, x: f64) -> Result<(), ParamError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(ParamError::invalid(field, x, "must be finite and > 0"))
    }
}
