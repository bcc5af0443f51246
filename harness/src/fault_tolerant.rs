//! The fault-tolerant flight controller on the quadrotor plant (issue 20; the options are
//! the scenario's `[fault_tolerance]`, `uav_erg::fault_tolerance`):
//!
//! - [`Tolerant`], a navigator around the ERG (with or without the observer): each
//!   sample it feeds the *measured* state and the rotor forces the allocation commanded
//!   to `uav_erg::health::HealthEstimator`, and hands the allocation the handled health
//!   (relative to the healthiest rotor, [`HealthEstimator::handled_relative`]); a
//!   `reported` fault gives the true efficiency instead. With a sensing delay of D
//!   samples (`[sensing] delay_samples`, which the controller's design knows) the
//!   measurement of sample k is matched with the command of sample k - 1 - D.
//! - the integral action of the attitude loop (`uav_erg::fault_tolerance::AttitudeIntegral`,
//!   frozen while the last allocation saturated);
//! - adaptive limits ([`LimitGrid`]): designs precomputed for the grid [`LEVELS`] of the
//!   worst rotor's health; once the handled health of the worst rotor is below 1, the ERG
//!   flies the design of the healthiest level at or below it (within [`LEVEL_SLACK`], the
//!   estimate's settling accuracy; the lowest level when the health is below them all)
//!   from then on (latched: only ever down, so the limits do not chatter with the
//!   estimate).
//!
//! The allocation itself stays in the plant's mixer (the flight controller's mixer, run at
//! the controller rate), reading the health from the shared [`Link`] through
//! [`LinkedPlant`].
//!
//! # Limits at a health level
//!
//! From the allocation (delivered force d_i = row i of A^-1 times (T, tau) in
//! [eta_i f_min, eta_i f_max]): T0(eta) = the largest thrust producible with zero torque
//! (min_i eta_i f_max / a_iT) and R(eta) = the radius of the torque ball producible in
//! every direction at hover thrust m g (min_i of the room left to rotor i over |a_i,tau|).
//! The paper's box [0, T_max] x {|tau| <= tau_max} is itself not inside the healthy rotors'
//! range at its corners (T_max = 4 f_max; the design report's allocation check), so the
//! degraded limits keep the healthy ones' proportion to what is producible:
//! T_max(eta) = T_max T0(eta) / T0(1), tau_max(eta) = tau_max R(eta) / R(1), for one rotor
//! at eta (any rotor: the X frame is symmetric; the minimum over the four is taken).
//! The paper's rotors: R(0.5) = 0 (rotor 1 at half can just hover, nothing left for
//! torque), so the grid stops at 0.6.

use crate::disturbance::{fault::Faults, sensing, DisturbedPlant};
use crate::plant::AnyPlant;
use crate::quad::params::Rotors;
use crate::HarnessError;
use nalgebra::{Vector3, Vector4};
use serde::Serialize;
use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use uav_erg::allocation::Allocator;
use uav_erg::design::certificate::{Guarantee, Status};
use uav_erg::design::Design;
use uav_erg::erg::{Governor, Navigator, Reference, StepOutput};
use uav_erg::fault_tolerance::{AttitudeIntegral, FaultToleranceSpec};
use uav_erg::health::{HealthConfig, HealthEstimator};
use uav_erg::model::{Command, Plant, State};
use uav_erg::observer::Observed;
use uav_erg::params::{Limits, Params};
use uav_erg::scenario::Scenario;
use uav_erg::sim::{self, Geometry, Sample, Summary};

/// Unallocated yaw torque above which the yaw reference is limited \[N m\] (a
/// thousandth of the paper's tau_max: the allocation's rounding is ~1e-15).
pub const YAW_RELEASE_NM: f64 = 2e-4;

/// Seconds of theta coming no closer to phi (by [`YAW_PROGRESS_RAD`]), the yaw limit
/// acting in a tenth of them, before the yaw turns the long way round. Chosen on the
/// robustness campaign's "all together, fault-tolerant" (200 cases, margin off / on,
/// reached): 1 s 82 % / 80 %, 2 s 82 % / 79 %, 4 s 80 % / 78 %, 8 s 79 % / 77 %, no
/// detour 78 % / 77 % (the sooner, the more time is left to turn; docs/robustness.md).
pub const YAW_DETOUR_S: f64 = 1.0;

/// What counts as progress towards phi \[rad\] (0.5 deg).
pub const YAW_PROGRESS_RAD: f64 = 0.0087;

/// No detour for a phi closer than this to theta \[rad\] (10 deg: held a few degrees
/// short of phi by a gust, the short way is still the way).
pub const YAW_DETOUR_MIN_RAD: f64 = 0.1745;

/// The health levels of the adaptive limits' grid (the worst rotor's health).
pub const LEVELS: [f64; 4] = [0.9, 0.8, 0.7, 0.6];

/// A level applies once the worst handled health is below it plus this slack (the
/// estimate settles within 0.02 of a step fault, `uav_erg::health`).
pub const LEVEL_SLACK: f64 = 0.02;

/// What the controller's navigator and its mixer share.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// The health the allocation assumes.
    pub health: [f64; 4],
    /// The last sample's rotor commands \[N\] and whether that allocation saturated.
    pub f_cmd: [f64; 4],
    pub saturated: bool,
    /// Samples the plant has advanced.
    pub samples: u64,
}

impl Default for Link {
    fn default() -> Self {
        Link {
            health: [1.0; 4],
            f_cmd: [0.0; 4],
            saturated: false,
            samples: 0,
        }
    }
}

pub type Shared = Rc<RefCell<Link>>;

/// The disturbed plant whose mixer takes the health from the link and reports its
/// commands back.
pub struct LinkedPlant {
    pub inner: DisturbedPlant,
    pub link: Shared,
}

impl Plant for LinkedPlant {
    fn state(&self) -> State {
        self.inner.state()
    }

    fn advance(&mut self, cmd: &Command, dt: f64) {
        if let AnyPlant::Quadrotor(q) = &mut self.inner.inner {
            q.health = self.link.borrow().health;
        }
        self.inner.advance(cmd, dt);
        if let AnyPlant::Quadrotor(q) = &self.inner.inner {
            let mut l = self.link.borrow_mut();
            (l.f_cmd, l.saturated) = q.last_command();
            l.samples += 1;
        }
    }

    fn models_actuators(&self) -> bool {
        self.inner.models_actuators()
    }
}

/// The limits (T_max, tau_max) at health `eta` (module doc).
pub fn limits_at(alloc: &Allocator, params: &Params, eta: &[f64; 4]) -> (f64, f64) {
    let mg = params.vehicle.m * params.vehicle.g;
    let (t0, r) = producible(alloc, mg, eta);
    let (t1, r1) = producible(alloc, mg, &[1.0; 4]);
    let lim = &params.limits;
    (lim.t_max * t0 / t1, lim.tau_max * r / r1)
}

/// (T0, R) of the module doc.
fn producible(alloc: &Allocator, mg: f64, eta: &[f64; 4]) -> (f64, f64) {
    let (mut t0, mut r) = (f64::INFINITY, f64::INFINITY);
    for (i, e) in eta.iter().enumerate() {
        let a_t = alloc.a_inv[(i, 0)];
        let n = Vector4::new(
            0.0,
            alloc.a_inv[(i, 1)],
            alloc.a_inv[(i, 2)],
            alloc.a_inv[(i, 3)],
        )
        .norm();
        if a_t > 0.0 {
            t0 = t0.min(e * alloc.f_max / a_t);
        }
        let room = (e * alloc.f_max - a_t * mg).min(a_t * mg - e * alloc.f_min);
        if n > 0.0 {
            r = r.min(room.max(0.0) / n);
        }
    }
    (t0, r)
}

/// The limits for one rotor at `level` (the minimum over the four rotors).
pub fn level_limits(alloc: &Allocator, params: &Params, level: f64) -> Limits {
    let (mut t, mut tau) = (f64::INFINITY, f64::INFINITY);
    for i in 0..4 {
        let mut eta = [1.0; 4];
        eta[i] = level;
        let (a, b) = limits_at(alloc, params, &eta);
        t = t.min(a);
        tau = tau.min(b);
    }
    Limits {
        t_max: t,
        tau_max: tau,
        dalpha: params.limits.dalpha,
    }
}

/// The designs of the adaptive limits, one per [`LEVELS`] entry the design accepts
/// (a level whose design fails is left out and reported).
#[derive(Debug, Clone)]
pub struct LimitGrid {
    pub levels: Vec<(f64, Design)>,
    /// Levels without a design (the error's text).
    pub refused: Vec<(f64, String)>,
}

impl LimitGrid {
    /// `design(params)` builds a level's design (Design::new, or a campaign's cache).
    pub fn new(
        alloc: &Allocator,
        params: &Params,
        mut design: impl FnMut(&Params) -> Result<Design, HarnessError>,
    ) -> LimitGrid {
        let mut levels = Vec::new();
        let mut refused = Vec::new();
        for level in LEVELS {
            let mut p = params.clone();
            p.limits = level_limits(alloc, params, level);
            match design(&p) {
                Ok(d) => levels.push((level, d)),
                Err(e) => refused.push((level, e.to_string())),
            }
        }
        LimitGrid { levels, refused }
    }
}

/// What the fault-tolerant controller did over a flight (`summary.json` additions).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct ToleranceReport {
    /// The first time any rotor's fault was detected or reported \[s\].
    pub fault_detected_s: Option<f64>,
    /// Per rotor, the detection time \[s\].
    pub detected_s: [Option<f64>; 4],
    /// (t, T_max, tau_max) each time the ERG's limits changed (the first at t = 0).
    pub limits_in_force: Vec<(f64, f64, f64)>,
    /// The health the allocation assumed at the end.
    pub final_health: [f64; 4],
    /// The estimate at the end (None: no estimation).
    pub final_estimate: Option<[f64; 4]>,
    /// Samples whose yaw torque the degraded rotors could not produce, where the yaw
    /// reference was limited towards the measured yaw ([`Tolerant`]'s `limit_yaw`).
    pub yaw_limited_samples: u64,
    /// Yaw detours taken (the long way round to phi, [`Tolerant`]'s `limit_yaw`).
    pub yaw_detours: u64,
}

/// A navigator's estimate of the external acceleration (world frame [m/s^2]), if it has
/// one: the disturbance observer's.
pub trait AccelEstimate {
    fn accel_estimate(&self) -> Option<Vector3<f64>>;
    /// The ERG inside (for the yaw limit of [`Tolerant`]).
    fn governor_mut(&mut self) -> &mut Governor;
}

impl AccelEstimate for Governor {
    fn accel_estimate(&self) -> Option<Vector3<f64>> {
        None
    }
    fn governor_mut(&mut self) -> &mut Governor {
        self
    }
}

impl AccelEstimate for Observed {
    fn accel_estimate(&self) -> Option<Vector3<f64>> {
        Some(self.obs.estimate())
    }
    fn governor_mut(&mut self) -> &mut Governor {
        &mut self.gov
    }
}

/// The navigator of the module doc around `N` (the ERG, with or without the observer).
pub struct Tolerant<'a, N> {
    pub inner: N,
    link: Shared,
    spec: FaultToleranceSpec,
    config: HealthConfig,
    vehicle: uav_erg::params::Vehicle,
    alloc: Allocator,
    est: Option<HealthEstimator>,
    faults: Faults,
    delay: usize,
    history: VecDeque<[f64; 4]>,
    integral: Option<AttitudeIntegral>,
    grid: Option<&'a LimitGrid>,
    /// Index into the grid's levels of the design in force (None: the flight's own).
    level: Option<usize>,
    k: u64,
    /// The wind the estimator's drag model assumes (world frame [m/s]).
    wind: Vector3<f64>,
    /// The yaw's progress towards phi: the closest theta has come (the short way
    /// \[rad\]), the seconds since it last came 0.5 deg closer and the seconds of those the
    /// yaw limit acted; the way round of a yaw detour (+-1; 0: none).
    yaw_closest: f64,
    yaw_stalled_s: f64,
    yaw_limited_s: f64,
    yaw_detour: f64,
    /// The phi these figures are about, and whether it has had its detour.
    yaw_phi: f64,
    yaw_detoured: bool,
    pub report: ToleranceReport,
}

impl<'a, N: Navigator + AccelEstimate> Tolerant<'a, N> {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        inner: N,
        link: Shared,
        scenario: &Scenario,
        design: &Design,
        alloc: Allocator,
        faults: Faults,
        grid: Option<&'a LimitGrid>,
    ) -> Self {
        let spec = scenario.fault_tolerance;
        let lim = design.params.limits;
        Tolerant {
            inner,
            link,
            spec,
            config: {
                let mut c = HealthConfig::for_rotors(&scenario.rotors_flown());
                if let Some(m) = spec.health_memory_s {
                    c.memory_s = m;
                }
                if let Some(t) = spec.health_confirm_s {
                    c.confirm_s = t;
                }
                c
            },
            vehicle: design.params.vehicle.clone(),
            alloc,
            est: None,
            faults,
            delay: scenario.sensing.delay_samples as usize,
            history: VecDeque::new(),
            integral: spec.integral.map(AttitudeIntegral::new),
            grid: grid.filter(|_| spec.adaptive_limits),
            level: None,
            k: 0,
            wind: Vector3::zeros(),
            yaw_closest: f64::INFINITY,
            yaw_stalled_s: 0.0,
            yaw_limited_s: 0.0,
            yaw_detour: 0.0,
            yaw_phi: f64::NAN,
            yaw_detoured: false,
            report: ToleranceReport {
                limits_in_force: vec![(0.0, lim.t_max, lim.tau_max)],
                final_health: [1.0; 4],
                ..Default::default()
            },
        }
    }

    /// The estimator's part of a sample: update with (x, the command x responds to).
    fn estimate(&mut self, x: &State, dt: f64) {
        if self.k > 0 {
            self.history.push_back(self.link.borrow().f_cmd);
        }
        if self.k as usize == self.delay {
            self.est = Some(HealthEstimator::new(
                &self.vehicle,
                &self.alloc,
                self.config,
                x,
            ));
        } else if self.history.len() > self.delay {
            let f = self.history.pop_front().unwrap_or([0.0; 4]);
            self.wind = self.wind_estimate(x, &f);
            if let Some(e) = &mut self.est {
                e.update_in_wind(x, &f, dt, &self.wind);
            }
        }
    }
}

impl<N: Navigator + AccelEstimate> Tolerant<'_, N> {
    /// The wind from the observer's estimate d^ of the external acceleration: its part in
    /// the rotor plane is the drag, -(k_d sum_i w_i + c_D,x |v_air|) v_air / m (rotor and
    /// frame drag; |v_air| of the last estimate), so v_air in the plane is
    /// -m d^_plane / (k_d sum w_i + c_D,x |v_air|) and the wind v - v_air (no vertical
    /// wind: the rotor drag has no vertical part). Zero without an observer or a drag
    /// model. Lag and error: the observer's (1/L + 1/L_f), and a mass mismatch scales it.
    fn wind_estimate(&self, x: &State, f: &[f64; 4]) -> Vector3<f64> {
        let c = &self.config;
        let Some(a) = self.inner.accel_estimate() else {
            return Vector3::zeros();
        };
        if c.k_d <= 0.0 || c.k_f <= 0.0 {
            return Vector3::zeros();
        }
        let w_sum: f64 = f.iter().map(|fi| (fi.max(0.0) / c.k_f).sqrt()).sum();
        let qi = x.q.inverse();
        let v_b = qi * x.v;
        let air_prev = (v_b - qi * self.wind).norm();
        let drag = c.k_d * w_sum + c.c_d[0] * air_prev;
        if drag.is_nan() || drag <= 0.0 {
            return Vector3::zeros();
        }
        let a_b = qi * a;
        let m = self.vehicle.m;
        let v_air = Vector3::new(-m * a_b.x / drag, -m * a_b.y / drag, v_b.z);
        let w = x.q * (v_b - v_air);
        if w.iter().all(|c| c.is_finite()) {
            w
        } else {
            Vector3::zeros()
        }
    }
}

impl<N: Navigator + AccelEstimate> Navigator for Tolerant<'_, N> {
    fn step(&mut self, design: &Design, x: &State, reference: &Reference) -> StepOutput {
        let dt = design.params.erg.erg_step;
        let t = self.k as f64 * dt;
        if self.spec.health_estimation {
            self.estimate(x, dt);
        }
        let mut health = self.faults.reported_at(t);
        if let Some(e) = &self.est {
            let h = e.handled_relative();
            for i in 0..4 {
                health[i] = health[i].min(h[i]);
            }
            for (i, d) in e.detected().iter().enumerate() {
                if d.is_some() && self.report.detected_s[i].is_none() {
                    self.report.detected_s[i] = Some(t);
                }
            }
        }
        for (i, h) in health.iter().enumerate() {
            if *h < 1.0 && self.report.detected_s[i].is_none() {
                self.report.detected_s[i] = Some(t); // reported
            }
        }
        if self.report.fault_detected_s.is_none() {
            self.report.fault_detected_s = self
                .report
                .detected_s
                .iter()
                .flatten()
                .copied()
                .reduce(f64::min);
        }
        self.link.borrow_mut().health = health;
        self.report.final_health = health;
        self.report.final_estimate = self.est.as_ref().map(|e| e.estimate());
        if let Some(grid) = self.grid {
            let worst = health.iter().fold(1.0f64, |m, &h| m.min(h));
            // the healthiest level at or below the worst health (the lowest one when
            // the health is below every level)
            let fit = (worst < 1.0 && !grid.levels.is_empty()).then(|| {
                grid.levels
                    .iter()
                    .position(|(l, _)| *l <= worst + LEVEL_SLACK)
                    .unwrap_or(grid.levels.len() - 1)
            });
            let due = fit.filter(|&i| self.level.is_none_or(|j| i > j));
            if let Some(i) = due {
                self.level = Some(i);
                let lim = grid.levels[i].1.params.limits;
                self.report
                    .limits_in_force
                    .push((t, lim.t_max, lim.tau_max));
            }
        }
        let d = match (self.grid, self.level) {
            (Some(g), Some(i)) => &g.levels[i].1,
            _ => design,
        };
        let r = self.yaw_detour_reference(reference);
        let mut out = self.inner.step(d, x, &r);
        if let Some(i) = &mut self.integral {
            let frozen = self.link.borrow().saturated;
            out.torque += i.step(&out.cascade.q_err, dt, frozen);
        }
        if health.iter().any(|&h| h < 1.0) {
            self.limit_yaw(&out, x, &health, d.params.gains.hp, reference.phi, dt);
        }
        self.k += 1;
        out
    }
}

impl<N: Navigator + AccelEstimate> Tolerant<'_, N> {
    /// Yaw last, to the end: with a degraded rotor the allocation gives up yaw first
    /// (`uav_erg::allocation`), and a yaw torque it cannot produce lets the yaw error grow
    /// without bound: the attitude error alpha~ (which includes yaw) then reaches
    /// Delta-alpha, the ERG's attitude margin holds w for good and the vehicle never gets
    /// to its goal (measured: most of the "all together" cases that did not arrive). When
    /// this sample's command leaves more than [`YAW_RELEASE_NM`] of yaw torque u
    /// unallocated at the handled health, in the direction in which the yaw error pulls,
    /// the governor's yaw reference theta is moved towards the measured yaw by the yaw
    /// error whose proportional torque the rotors cannot produce: 2 |u| / hp (eq. 14's
    /// tau_z = -hp q~_z with q~_z ~ sin(e/2), so d tau_z / d e ~ hp / 2), at most the
    /// whole error. The yaw reference is thus limited to what the degraded rotors can
    /// still turn the vehicle towards, as PX4 limits its yaw setpoint when yaw saturates;
    /// the rotors keep pushing towards phi at full authority (a first version moved theta
    /// to the measured yaw outright, leaving only the damping: 74 % of "all together"
    /// reached against 78 % with this limit, docs/robustness.md). It only shrinks the
    /// attitude error (q_C turns about e3 towards the vehicle; w and the translational
    /// loop are untouched); the ERG moves theta back towards phi at its own rate
    /// Delta_theta. A yaw torque unallocated against the error's pull (the damping
    /// braking a turn) leaves theta alone. Healthy rotors (every health 1) never limit it.
    ///
    /// When theta has come no closer to phi for [`YAW_DETOUR_S`], the limit acting in at
    /// least a tenth of it (the yaw torque towards phi is out of reach: in the wind the
    /// faulty rotor's drag turns the vehicle back harder than the degraded rotors can turn
    /// it on, ~1/3 of the headings in "all together", docs/robustness.md), the yaw turns
    /// the long way round instead ([`Self::yaw_detour_reference`]), once per reference:
    /// that way the drag helps, and the rotor that limits the short way only has to slow
    /// down. Measured on "all together, fault-tolerant": 78 % / 77 % reached with the
    /// limit alone, 82 % / 80 % with the detour ([`YAW_DETOUR_S`]).
    fn limit_yaw(
        &mut self,
        out: &StepOutput,
        x: &State,
        health: &[f64; 4],
        hp: f64,
        phi: f64,
        dt: f64,
    ) {
        use uav_erg::model::{wrap_angle, yaw_of};
        if phi.to_bits() != self.yaw_phi.to_bits() {
            // a new reference: its own progress, its own detour
            self.yaw_phi = phi;
            self.yaw_closest = f64::INFINITY;
            self.yaw_detoured = false;
        }
        let u = self
            .alloc
            .allocate(out.thrust, &out.torque, health)
            .unallocated[3];
        let gov = self.inner.governor_mut();
        // e = yaw - theta: the proportional term pushes yaw towards theta, tau_z ~ -e
        let e = wrap_angle(yaw_of(&x.q) - gov.theta);
        let short_way = wrap_angle(phi - gov.theta);
        let limited = u.abs() > YAW_RELEASE_NM && u * e < 0.0;
        if limited {
            gov.theta += e.signum() * (2.0 * u.abs() / hp).min(e.abs());
            self.report.yaw_limited_samples += 1;
        }
        // stalled: theta has come no closer to phi for YAW_DETOUR_S, the limit acting
        // in at least a tenth of it, with phi further than YAW_DETOUR_MIN_RAD
        if short_way.abs() < self.yaw_closest - YAW_PROGRESS_RAD {
            self.yaw_closest = short_way.abs();
            self.yaw_stalled_s = 0.0;
            self.yaw_limited_s = 0.0;
        } else {
            self.yaw_stalled_s += dt;
            if limited {
                self.yaw_limited_s += dt;
            }
        }
        let wait = self.spec.yaw_detour_s.unwrap_or(YAW_DETOUR_S);
        if wait > 0.0
            && self.yaw_stalled_s >= wait
            && self.yaw_limited_s >= 0.1 * wait
            && short_way.abs() > YAW_DETOUR_MIN_RAD
            && !self.yaw_detoured
        {
            self.yaw_detour = -short_way.signum();
            self.yaw_detoured = true;
            self.report.yaw_detours += 1;
        }
    }

    /// The reference the governor is given: the user's, or during a yaw detour the
    /// user's position with the yaw a quarter turn ahead of theta the long way round,
    /// until phi lies the short way in the detour's direction.
    fn yaw_detour_reference(&mut self, reference: &Reference) -> Reference {
        if self.yaw_detour == 0.0 {
            return *reference;
        }
        if reference.phi.to_bits() != self.yaw_phi.to_bits() {
            self.yaw_detour = 0.0; // a new reference ends the detour
            return *reference;
        }
        let theta = self.inner.governor_mut().theta;
        if uav_erg::model::wrap_angle(reference.phi - theta) * self.yaw_detour > 0.0 {
            self.yaw_detour = 0.0;
            return *reference;
        }
        Reference {
            r: reference.r,
            phi: uav_erg::model::wrap_angle(theta + self.yaw_detour * std::f64::consts::FRAC_PI_2),
        }
    }
}

/// The allocation the controller's mixer uses (nominal rotors).
pub fn controller_allocator(scenario: &Scenario) -> Result<Allocator, HarnessError> {
    let rotors = Rotors::from_spec(&scenario.rotors_flown())?;
    Ok(crate::quad::mixer::Mixer::new(&rotors)?.allocator)
}

/// [`crate::disturbance::fly_disturbed`] with the fault-tolerant controller (the ERG on;
/// the plant built from the plant scenario, the quadrotor). Returns the summary, the
/// plant back and what the controller did.
pub fn fly_tolerant<G: Geometry>(
    scenario: &Scenario,
    design: &Design,
    plant: AnyPlant,
    geometry: &mut G,
    grid: Option<&LimitGrid>,
    plant_name: &str,
    on_sample: impl FnMut(&Sample),
) -> Result<(Summary, AnyPlant, ToleranceReport), HarnessError> {
    let wind = scenario
        .wind
        .as_ref()
        .map(crate::disturbance::AnyWind::from_spec);
    let faults = Faults(scenario.faults.clone());
    let link: Shared = Rc::default();
    let mut dp = LinkedPlant {
        inner: DisturbedPlant::new(plant, wind, faults.clone()),
        link: link.clone(),
    };
    let mut sensor = sensing::NoisyDelayed::new(&scenario.sensing);
    let gov = Governor::new(design, &dp.state(), None)?;
    let alloc = controller_allocator(scenario)?;
    let bandwidth = design.params.erg.observer_bandwidth;
    let fly = |mut nav: &mut dyn Navigator| {
        sim::fly_sensed(
            scenario,
            design,
            &mut dp,
            geometry,
            &mut nav,
            &mut sensor,
            plant_name,
            on_sample,
        )
    };
    let (summary, report) = if bandwidth > 0.0 {
        let inner = Observed::new(gov, bandwidth);
        let mut nav = Tolerant::new(inner, link, scenario, design, alloc, faults, grid);
        (fly(&mut nav)?, nav.report)
    } else {
        let mut nav = Tolerant::new(gov, link, scenario, design, alloc, faults, grid);
        (fly(&mut nav)?, nav.report)
    };
    Ok((summary, dp.inner.inner, report))
}

/// Crossover [rad/s] and phase margin \[deg\] of the attitude loop with the integral,
/// L(s) = (hd s + hp/2 + hi/(2 s)) e^{-s T_d} / (J s^2 (tau_m s + 1)) (`uav_erg::fault_tolerance`);
/// |L(j w)| decreases strictly in w, so the crossover is found by bisection on log w.
pub fn crossover_and_margin_pid(
    j: f64,
    hp: f64,
    hd: f64,
    hi: f64,
    tau_m: f64,
    delay: f64,
) -> (f64, f64) {
    let gain = |w: f64| {
        let im = hd * w - 0.5 * hi / w;
        (0.25 * hp * hp + im * im).sqrt() / (j * w * w * (1.0 + tau_m * tau_m * w * w).sqrt())
    };
    let (mut lo, mut hi_w) = (1e-6f64.ln(), 1e9f64.ln());
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi_w);
        if gain(mid.exp()) > 1.0 {
            lo = mid;
        } else {
            hi_w = mid;
        }
    }
    let w = (0.5 * (lo + hi_w)).exp();
    let pm = (hd * w - 0.5 * hi / w).atan2(0.5 * hp) - (tau_m * w).atan() - w * delay;
    (w, pm.to_degrees())
}

/// The guarantee table's rows for the scenario's `[fault_tolerance]` (added by
/// `coverage::scenario_guarantees`): with integral action the torque and attitude rows
/// are not covered (the paper's V_In argument is for the PD law); the health estimate and
/// the adaptive limits get a row each saying what no margin covers.
pub fn guarantee_rows(s: &Scenario, rows: &mut Vec<Guarantee>) {
    let ft = &s.fault_tolerance;
    if let Some(i) = ft.integral {
        let spec = s.rotors_flown();
        let p = s.params();
        let delay = 0.5 * p.erg.erg_step + crate::quad::analysis::sensing_delay_s(s);
        let (mut worst, mut cost) = (f64::INFINITY, 0.0f64);
        for k in 0..3 {
            let jk = p.vehicle.j[(k, k)];
            let (_, pm) =
                crossover_and_margin_pid(jk, p.gains.hp, p.gains.hd, i.hi, spec.tau_m, delay);
            let (_, pm0) = crate::quad::analysis::crossover_and_margin(
                jk, p.gains.hp, p.gains.hd, spec.tau_m, delay,
            );
            worst = worst.min(pm);
            cost = cost.max(pm0 - pm);
        }
        let why = format!(
            "[fault_tolerance] integral action in the attitude loop (hi = {}, |tau_I| <= {} N m) is outside the paper's inner-loop argument: V_In (eq. 15) and its decrease are for the PD law, so the ERG's torque margin bounds the PD part of tau only and the attitude margin's invariance is not shown with the integral state",
            i.hi, i.tau_max
        );
        rows.push(
            Guarantee::new(
                "attitude_integral",
                "none",
                Status::NotCovered,
                &format!("{why}; linear phase margin with it {worst:.2} deg (it costs up to {cost:.2} deg): L(s) = (hd s + hp/2 + hi/(2 s)) e^(-s T_d) / (J s^2 (tau_m s + 1))"),
            )
            .with("hi", i.hi)
            .with("tau_integral_max_nm", i.tau_max)
            .with("phase_margin_deg", worst)
            .with("phase_margin_cost_deg", cost),
        );
        for g in rows.iter_mut().filter(|g| {
            g.margin != "none" && (g.constraint == "torque" || g.constraint == "attitude")
        }) {
            if g.status != Status::NotCovered {
                g.status = Status::NotCovered;
                g.basis = format!("{why}; was: {}", g.basis);
            }
        }
    }
    if ft.health_estimation {
        rows.push(
            Guarantee::new(
                "health_estimation",
                "none",
                Status::NotCovered,
                "[fault_tolerance] the online rotor-health estimate hands the allocation a health that is right only after detection and convergence (uav_erg::health): until then a fault acts as an unbounded inner-loop disturbance, and no margin covers the estimate's error; with a degraded health the yaw limit moves theta towards the measured yaw whenever the yaw torque towards it is unallocated, and the yaw turns the long way round when held back for 1 s (the attitude margin then sees a smaller error than the unlimited flight would; no margin covers the switch); measured in the robustness campaign (detection time, false detections, attitude violations)",
            ),
        );
    }
    if ft.adaptive_limits {
        rows.push(
            Guarantee::new(
                "adaptive_limits",
                "none",
                Status::NotCovered,
                "[fault_tolerance] each grid level's design has its own table, but the switch between designs mid-flight is not covered: the state at the switch may lie outside the new design's threshold sets (the ERG then holds w until it is back inside)",
            ),
        );
    }
}

/// `uav-erg fly` with `[fault_tolerance]` on: [`fly_tolerant`] with the grid of the
/// adaptive limits built from the scenario's own parameters (`Design::new` per level).
pub fn fly_scenario_tolerant<G: Geometry>(
    scenario: &Scenario,
    design: &Design,
    plant: AnyPlant,
    geometry: &mut G,
    kind: crate::plant::PlantKind,
    on_sample: impl FnMut(&Sample),
) -> Result<(Summary, AnyPlant, ToleranceReport), HarnessError> {
    if kind != crate::plant::PlantKind::Quadrotor {
        return Err(HarnessError::Plant {
            plant: kind.name(),
            reason: "[fault_tolerance] needs --plant quadrotor (the other plants have no rotors)"
                .into(),
        });
    }
    let grid = if scenario.fault_tolerance.adaptive_limits {
        let alloc = controller_allocator(scenario)?;
        Some(LimitGrid::new(&alloc, &scenario.params(), |p| {
            Ok(Design::new(p)?)
        }))
    } else {
        None
    };
    fly_tolerant(
        scenario,
        design,
        plant,
        geometry,
        grid.as_ref(),
        kind.name(),
        on_sample,
    )
}
