//! `uav-erg falsify` (SPEC section 15): an adversarial search for counterexamples to a
//! design's guarantee table.
//!
//! # What it searches
//!
//! A box of scenario parameters (the *space*), normalized to [0, 1]^n and searched by
//! CMA-ES (the [`cmaes`] crate, seeded; one generation's candidates designed and flown
//! in parallel with rayon) for the flight whose deepest constraint violation is
//! largest. Every candidate is the scenario with the knobs set, then
//! - as flown on the plant ([`crate::plant::as_flown`]: on the quadrotor plant a
//!   scenario without `[rotors]` declares the paper's) and designed for it
//!   (`Design::new(&crate::plant::params_for(..))`: the quadrotor's design certifies its
//!   rotors); an `Err` is a *refused* trial (the validator or the certificate said no;
//!   recorded with the message, never flown);
//! - checked at its initial state (`Governor::new`, eq. 56): a failure is refused too;
//! - flown with the CLI's flight code ([`crate::flight::fly_designed`], ERG on, no
//!   figures).
//!
//! The plant: `FalsifyOptions::plant`; the CLI's `--plant`, by default the one the
//! scenario declares ([`default_plant`]: quadrotor when it has `[rotors]`, else ideal).
//!
//! The knobs (names of `[[param]] name = "...", lo = .., hi = ..` in a `--space` file;
//! values are absolute, in the scenario's own units, but for the two derived knobs
//! `rotors_c_d` and `margins_code`). [`default_space`] searches every row of the table
//! that applies to the scenario:
//!
//! | name | default range (around the scenario's value b) |
//! |---|---|
//! | `kp`, `kd`, `hp`, `hd` | b x0.5 .. b x2 |
//! | `T_max` | m g x1.05 .. m g x2.5 |
//! | `tau_max` | b x0.3 .. b x2 |
//! | `dalpha_deg` | 5 .. the design's admissible maximum for the scenario's kp, kd ([`admissible_dalpha_deg`], eq. 19: 51.67 deg for the paper's) minus [`DALPHA_CAP_MARGIN_DEG`] |
//! | `erg_step` | 0.0005 .. 0.005 s (the plant step is re-chosen to divide it) |
//! | `margins_code` | 0 .. 3, rounded down to the integer code of `uav_erg::params::MARGIN_CODES` (as the FMU's `dsm`): [0, 1) Lyapunov, [1, 2) trajectory, [2, 3] trajectory with the verified jump (sets `erg.dsm` and `erg.step_rule`; [`margins_of_knob`]). Searched only when the scenario has neither the robust margin nor the observer (the trajectory margins refuse both). A candidate whose kind differs from the scenario's has its kappas, horizon and terminal kappa carried over as the same multiple of its kind's defaults (`MarginKappas`: units differ by kind); with `observer_bandwidth > 0` or d_max > 0 the trajectory codes are refused trials |
//! | `horizon_s` | 1 .. 6 s (trajectory margins, or `margins_code` searched) |
//! | `kappa_w`, `kappa_theta`, `kappa_tau`, `kappa_T`, `kappa_wall`, `kappa_obs`, `kappa_terminal` | b x0.3 .. b x3 (`kappa_wall` with walls, `kappa_obs` with spheres, `kappa_terminal` with the trajectory margins or `margins_code` searched) |
//! | `disturbance_accel_max` | 0 .. 2 m/s^2 when the scenario has the robust margin, else not searched (0) |
//! | `mismatch_mass` | 0.9 .. 1.1 (the plant's mass factor, `[mismatch] mass`, which every plant supports), searched only with the robust margin: without it every row is not_covered for a mismatch, so no trial could be a counterexample |
//! | `p0_x`, `p0_y`, `p0_z` | b ± sqrt(3) m (the start moves by at most 3 m) |
//! | `wall<k>_d` (k = 1, 2, ...) | b ± 3 \|c\| (the wall moves by ± 3 m) |
//! | `sphere<k>_x`, `sphere<k>_y`, `sphere<k>_z` | b ± 3 m |
//! | `sphere<k>_R` | b x0.7 .. b x1.3 |
//! | `rotors_tau_m` | 0 .. 4 b, or 0 .. 0.05 s when b = 0 (ideal motors). Not up to real 50 ms motors whatever b: the certificate covers the motor lag only through the inner loop's phase margin (row `rotors_inner_loop`: 1.8 ms for the paper's gains, whose motors are 1 ms), beyond which every row is not covered and no trial can be a counterexample |
//! | `rotors_k_d` | 0 .. 3 b (not searched when b = 0) |
//! | `rotors_c_d` | 0 .. 3: a factor on all three `c_d` components (the scenario's drag is 1; not searched when it is 0); `rotors_c_d_x`, `rotors_c_d_y`, `rotors_c_d_z` set one component (absolute; not in the default space), the factor applies after them |
//! | `rotors_w_max` | b x0.8 .. b x1.2 (the rotors' capacity below and above T_max) |
//! | `rotors_k_m`, `rotors_arm_m` | b x0.7 .. b x1.3 (yaw and roll/pitch authority, the capacity's torque ball) |
//! | `m` | b x0.7 .. b x1.3 (the vehicle's mass, controller and plant alike) |
//! | `J_xx`, `J_yy`, `J_zz` | b x0.7 .. b x1.3 (the diagonal of the inertia; the off-diagonal terms are kept, so J stays symmetric) |
//! | `r_x`, `r_y`, `r_z`, `phi_deg` | the last reference (the goal): b ± 10 m, b ± 180 deg |
//! | `ref<k>_x`, `ref<k>_y`, `ref<k>_z`, `ref<k>_phi_deg` | reference k (1, 2, ...; not in the default space) |
//! | `wall<k>_cx`, `wall<k>_cy`, `wall<k>_cz` | b ± 0.2 \|c\| per component (the normal tilts; the design normalizes it, d is kept) |
//! | `zeta` | b x0.8 .. b x1.5 |
//! | `delta` | b x0.5 .. min(b x2, 0.95 x the least `zeta` searched): delta < zeta over the whole box (validation refuses otherwise) |
//! | `eta_w` | b x0.5 .. b x2 |
//! | `v0_x`, `v0_y`, `v0_z` | the initial velocity: b ± 1 m/s vertically; horizontally b ± min(1 m/s, 2 tau_max g / (hp kd)), the speed whose tilt command (~ kd v / g rad) takes the torque hp \|q~_I\| (eq. 14) to tau_max (0.12 m/s for the paper's gains): beyond it the start violates eq. 56 and the trial is refused |
//! | `yaw0_deg` | b ± 180 deg (the initial yaw) |
//!
//! The `rotors_*` knobs are searched by default on the quadrotor plant or when the
//! scenario has `[rotors]` (whose motor lag the table's `rotors_inner_loop` row judges on
//! every plant), around [`Scenario::rotors_flown`]; set on a scenario without `[rotors]`
//! they materialize it first (the paper's rotors). The plain knobs are set in the
//! space's order, then `rotors_c_d`, then `margins_code` ([`candidate`]).
//!
//! A name the scenario does not have (e.g. `wall2_d` with one wall), `lo > hi`, or a
//! non-finite bound is a [`HarnessError::Param`] naming the field, the value and the rule.
//!
//! # Score
//!
//! Per constraint kind the deepest excess, positive when violated, raw in
//! [`Deepest`] (m, N, N m, rad): walls and spheres the negative smallest distance of
//! the vehicle's shape, thrust `max T - T_max`, torque `max |tau| - tau_max`, attitude
//! `max alpha~ - Delta-alpha`. Normalized (metres as they are, thrust by T_max, torque
//! by tau_max, attitude by Delta-alpha), the score is the largest of them: the deepest
//! violation when there is one, else minus the smallest slack (so the search has a
//! gradient towards the boundary). Refused candidates get a fitness below any flight.
//!
//! # What counts as a counterexample
//!
//! A flown trial that violates a constraint (a violation sample count > 0) whose
//! guarantee row has status proved or sampled, for the margin kind in use or the robust
//! one: a wall violation against any `wall[k]` row (the flight reports the smallest
//! distance over all walls), an obstacle violation against any `sphere[k]` row,
//! thrust, torque and attitude against their rows. The trial's `verdict` is the table
//! per constraint (the strongest status of its rows), with the scenario's declared
//! disturbances counted exactly as the design report and `fly` count them
//! ([`crate::coverage::scenario_guarantees`]: wind and mass mismatch within d_max, the
//! declared sensing noise through the design's reserves, faults, inertia mismatch and a
//! sensing delay never, the motor lag through the inner loop's phase margin).
//! Violations of not_covered rows are reported, not counted as counterexamples.
//!
//! Deterministic for a seed: the CMA-ES samples are seeded, each candidate's flight is
//! deterministic, and a generation's trials are numbered in the order of their points
//! (not in the order the threads finish); only `wall_clock_s` varies.

use crate::error::HarnessError;
use crate::flight::{fly_designed, FlyOptions};
use crate::plant::PlantKind;
use cmaes::{CMAESOptions, DVector, Mode};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Mutex;
use std::time::Instant;
use uav_erg::design::certificate::{Guarantee, Status};
use uav_erg::design::outer;
use uav_erg::design::Design;
use uav_erg::erg::Governor;
use uav_erg::params::{margins_code, margins_from_code, Dsm, StepRule};
use uav_erg::rng::SplitMix64;
use uav_erg::scenario::Scenario;
use uav_erg::sim::Summary;
use uav_erg::ParamError;

/// Initial CMA-ES step in the normalized box.
pub const SIGMA0: f64 = 0.25;
/// The fitness of a refused candidate (below any flight's score).
pub const REFUSED_FITNESS: f64 = -1.0e6;
/// Fitness lost per unit of distance of a CMA-ES sample outside the box (the flight is
/// of the clamped point).
pub const OUTSIDE_PENALTY: f64 = 10.0;
/// Trials reserved up front at most (`--budget` is any u64: a larger budget grows the
/// list as the trials run, never reserves from the unchecked number).
const MAX_RESERVED_TRIALS: usize = 4096;

/// One searched knob and its range (absolute values).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamRange {
    pub name: String,
    pub lo: f64,
    pub hi: f64,
}

/// A `--space` file: `[[param]]` entries.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpaceFile {
    #[serde(default)]
    param: Vec<ParamRange>,
}

/// How to falsify.
#[derive(Debug, Clone)]
pub struct FalsifyOptions {
    /// Trials (designs; the accepted ones are flown). At least 2.
    pub budget: usize,
    pub seed: u64,
    pub plant: PlantKind,
    /// The knobs; None: [`default_space`].
    pub space: Option<Vec<ParamRange>>,
    /// A progress bar on stderr (hidden when stderr is not a terminal).
    pub progress: bool,
    /// Independent searches the budget is split into ([`shard_options`]; 1: one
    /// search with `seed` itself). Each runs anywhere (`python -m uav_erg.distributed
    /// falsify` on Ray); [`merge`] puts them together, the same bytes as here.
    pub shards: usize,
}

/// The deepest excess per constraint kind, raw (positive: violated); None when the
/// scenario has no such constraint.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Deepest {
    pub wall_m: Option<f64>,
    pub sphere_m: Option<f64>,
    #[serde(rename = "thrust_N")]
    pub thrust_n: Option<f64>,
    #[serde(rename = "torque_Nm")]
    pub torque_nm: Option<f64>,
    pub attitude_rad: Option<f64>,
}

/// One candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    pub index: usize,
    /// The search it belongs to (0 .. shards) and its generation there.
    pub shard: usize,
    pub generation: usize,
    pub parameters: BTreeMap<String, f64>,
    pub refused: bool,
    pub refusal: Option<String>,
    /// The guarantee table per constraint (`proved`, `sampled`, `not_covered`).
    pub verdict: BTreeMap<String, String>,
    pub deepest_violation: Deepest,
    /// The normalized score (None for a refused trial).
    pub score: Option<f64>,
    /// The kinds violated (`wall`, `obstacle`, `thrust`, `torque`, `attitude`).
    pub violated: Vec<String>,
    /// The violated kinds whose rows are proved or sampled.
    pub counterexample_constraints: Vec<String>,
    pub counterexample: bool,
    /// A counterexample's scenario as TOML (None otherwise).
    pub counterexample_scenario: Option<String>,
}

/// `falsify.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FalsifyReport {
    pub scenario: String,
    pub seed: u64,
    pub budget: usize,
    pub shards: usize,
    pub plant: String,
    pub space: Vec<ParamRange>,
    pub trials: Vec<Trial>,
    pub refused_count: usize,
    pub counterexamples_count: usize,
    pub best_score: Option<f64>,
    pub wall_clock_s: f64,
}

impl FalsifyReport {
    /// The first counterexample, if any.
    pub fn first_counterexample(&self) -> Option<&Trial> {
        self.trials.iter().find(|t| t.counterexample)
    }

    /// One line: trials, refused, counterexamples, best score, wall clock.
    pub fn line(&self) -> String {
        format!(
            "falsify {} ({}): {} trials, {} refused, {} counterexamples, best score {}, {:.1} s wall clock",
            self.scenario,
            self.plant,
            self.trials.len(),
            self.refused_count,
            self.counterexamples_count,
            self.best_score.map_or("none".into(), |s| format!("{s:.4}")),
            self.wall_clock_s
        )
    }
}

fn invalid(field: impl Into<String>, value: impl ToString, rule: &'static str) -> HarnessError {
    HarnessError::Param(ParamError::Invalid {
        field: field.into(),
        value: value.to_string(),
        rule,
    })
}

/// Parse a `--space` file's text (the knobs are checked against a scenario by
/// [`check_space`]).
pub fn parse_space(text: &str) -> Result<Vec<ParamRange>, HarnessError> {
    let f: SpaceFile = toml::from_str(text).map_err(|e| {
        HarnessError::Param(ParamError::Scenario(format!(
            "space file: {}",
            uav_erg::scenario::one_line(text, &e)
        )))
    })?;
    Ok(f.param)
}

/// Read a `--space` file.
pub fn read_space(path: &Path) -> Result<Vec<ParamRange>, HarnessError> {
    let text = std::fs::read_to_string(path).map_err(HarnessError::io(path))?;
    parse_space(&text)
}

/// The scenario's value of knob `name`, mutably; None if the scenario has no such knob
/// (or it is not one number: [`Derived`]). A `rotors_*` knob materializes `[rotors]`
/// (`Scenario::rotors_flown`, the paper's) on a scenario without it.
fn slot<'a>(s: &'a mut Scenario, name: &str) -> Option<&'a mut f64> {
    let axis = |a: &str| match a {
        "x" => Some(0),
        "y" => Some(1),
        "z" => Some(2),
        _ => None,
    };
    let indexed = |rest: &str| -> Option<(usize, String)> {
        let (k, field) = rest.split_once('_')?;
        let k: usize = k.parse().ok()?;
        (k >= 1).then(|| (k - 1, field.to_string()))
    };
    Some(match name {
        "kp" => &mut s.gains.kp,
        "kd" => &mut s.gains.kd,
        "hp" => &mut s.gains.hp,
        "hd" => &mut s.gains.hd,
        "T_max" => &mut s.limits.t_max,
        "tau_max" => &mut s.limits.tau_max,
        "dalpha_deg" => &mut s.limits.dalpha_deg,
        "erg_step" => &mut s.erg.erg_step,
        "horizon_s" => &mut s.erg.horizon_s,
        "kappa_w" => &mut s.erg.kappa_w,
        "kappa_theta" => &mut s.erg.kappa_theta,
        "kappa_tau" => &mut s.erg.kappa_tau,
        "kappa_T" => &mut s.erg.kappa_t,
        "kappa_wall" => &mut s.erg.kappa_wall,
        "kappa_obs" => &mut s.erg.kappa_obs,
        "kappa_terminal" => &mut s.erg.kappa_terminal,
        "disturbance_accel_max" => &mut s.erg.disturbance_accel_max,
        "zeta" => &mut s.erg.zeta,
        "delta" => &mut s.erg.delta,
        "eta_w" => &mut s.erg.eta_w,
        "mismatch_mass" => &mut s.mismatch.mass,
        "m" => &mut s.vehicle.m,
        "J_xx" => &mut s.vehicle.j[0][0],
        "J_yy" => &mut s.vehicle.j[1][1],
        "J_zz" => &mut s.vehicle.j[2][2],
        "phi_deg" => &mut s.references.last_mut()?.phi_deg,
        "yaw0_deg" => &mut s.initial.yaw_deg,
        _ => {
            if let Some(a) = name.strip_prefix("p0_") {
                &mut s.initial.p[axis(a)?]
            } else if let Some(a) = name.strip_prefix("v0_") {
                &mut s.initial.v[axis(a)?]
            } else if let Some(a) = name.strip_prefix("r_") {
                &mut s.references.last_mut()?.r[axis(a)?]
            } else if let Some(rest) = name.strip_prefix("ref") {
                let (k, field) = indexed(rest)?;
                let r = s.references.get_mut(k)?;
                match field.as_str() {
                    "phi_deg" => &mut r.phi_deg,
                    f => &mut r.r[axis(f)?],
                }
            } else if let Some(rest) = name.strip_prefix("wall") {
                let (k, field) = indexed(rest)?;
                let w = s.walls.get_mut(k)?;
                match field.as_str() {
                    "d" => &mut w.d,
                    f => &mut w.c[axis(f.strip_prefix('c')?)?],
                }
            } else if let Some(rest) = name.strip_prefix("sphere") {
                let (k, field) = indexed(rest)?;
                let sp = s.spheres.get_mut(k)?;
                match field.as_str() {
                    "R" => &mut sp.r,
                    f => &mut sp.center[axis(f)?],
                }
            } else if let Some(field) = name.strip_prefix("rotors_") {
                // the field first: an unknown name materializes nothing
                let known = matches!(
                    field,
                    "tau_m" | "k_d" | "w_max" | "k_m" | "arm_m" | "c_d_x" | "c_d_y" | "c_d_z"
                );
                if !known {
                    return None;
                }
                if s.rotors.is_none() {
                    s.rotors = Some(s.rotors_flown());
                }
                let r = s.rotors.as_mut()?;
                match field {
                    "tau_m" => &mut r.tau_m,
                    "k_d" => &mut r.k_d,
                    "w_max" => &mut r.w_max,
                    "k_m" => &mut r.k_m,
                    "arm_m" => &mut r.arm_m,
                    f => &mut r.c_d[axis(f.strip_prefix("c_d_")?)?],
                }
            } else {
                return None;
            }
        }
    })
}

/// The knobs that are not one number of the scenario, applied by [`candidate`] after
/// the plain ones, in this order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Derived {
    /// `rotors_c_d`: a factor on all three `[rotors] c_d` components (the scenario's
    /// own drag is 1; materializes `[rotors]` as the `rotors_*` slots do).
    CdScale,
    /// `margins_code`: the governor's margins, [`uav_erg::params::MARGIN_CODES`] (module docs).
    MarginsCode,
}

fn derived(name: &str) -> Option<Derived> {
    match name {
        "rotors_c_d" => Some(Derived::CdScale),
        "margins_code" => Some(Derived::MarginsCode),
        _ => None,
    }
}

/// The margin kind and step rule of a `margins_code` knob value: rounded down to the
/// integer code of [`uav_erg::params::MARGIN_CODES`] (0 Lyapunov, 1 trajectory, 2 trajectory with the
/// verified jump), below 0 counting as 0 and 3 and above as 2.
pub fn margins_of_knob(v: f64) -> (Dsm, StepRule) {
    let code = if v >= 2.0 {
        2
    } else if v >= 1.0 {
        1
    } else {
        0
    };
    margins_from_code(code).unwrap_or((Dsm::Lyapunov, StepRule::Field))
}

/// Set a derived knob (`s` already has the plain knobs set).
fn apply_derived(s: &mut Scenario, d: Derived, v: f64) {
    match d {
        Derived::CdScale => {
            if s.rotors.is_none() {
                s.rotors = Some(s.rotors_flown());
            }
            if let Some(r) = s.rotors.as_mut() {
                for c in &mut r.c_d {
                    *c *= v;
                }
            }
        }
        Derived::MarginsCode => {
            let (dsm, rule) = margins_of_knob(v);
            let e = &mut s.erg;
            if dsm != e.dsm {
                // the kappas' units are the margin kind's (MarginKappas): each is carried
                // over as the same multiple of its kind's default
                let (from, to) = (e.dsm.default_kappas(), dsm.default_kappas());
                for (x, a, b) in [
                    (&mut e.kappa_w, from.kappa_w, to.kappa_w),
                    (&mut e.kappa_theta, from.kappa_theta, to.kappa_theta),
                    (&mut e.kappa_tau, from.kappa_tau, to.kappa_tau),
                    (&mut e.kappa_t, from.kappa_t, to.kappa_t),
                    (&mut e.kappa_wall, from.kappa_wall, to.kappa_wall),
                    (&mut e.kappa_obs, from.kappa_obs, to.kappa_obs),
                    (&mut e.horizon_s, from.horizon_s, to.horizon_s),
                    (
                        &mut e.kappa_terminal,
                        from.kappa_terminal,
                        to.kappa_terminal,
                    ),
                ] {
                    *x *= b / a;
                }
            }
            e.dsm = dsm;
            e.step_rule = rule;
        }
    }
}

/// The scenario's value of knob `name` (`rotors_c_d`: 1, `margins_code`: the integer
/// code of its margins); None if the scenario has no such knob.
pub fn knob(s: &Scenario, name: &str) -> Option<f64> {
    match derived(name) {
        Some(Derived::CdScale) => Some(1.0),
        Some(Derived::MarginsCode) => Some(f64::from(margins_code(s.erg.dsm, s.erg.step_rule))),
        None => {
            let mut c = s.clone();
            slot(&mut c, name).map(|v| *v)
        }
    }
}

/// The margin kept below the design's admissible Delta-alpha by `dalpha_deg`'s default
/// range \[deg\].
pub const DALPHA_CAP_MARGIN_DEG: f64 = 0.1;

/// The design's admissible Delta-alpha for the scenario's gains \[deg\] (eq. 19: the
/// maximum over epsilon, `design::outer::best_epsilon`, or at the scenario's own
/// `[design] epsilon`).
pub fn admissible_dalpha_deg(s: &Scenario) -> f64 {
    let (kp, kd) = (s.gains.kp, s.gains.kd);
    match s.design.epsilon {
        Some(eps) => outer::dalpha_max(kp, kd, eps),
        None => outer::best_epsilon(kp, kd).1,
    }
    .to_degrees()
}

/// The plant a search of `s` flies when none is given: the one the scenario declares,
/// quadrotor when it has `[rotors]`, else ideal (as `uav-erg design`).
pub fn default_plant(s: &Scenario) -> PlantKind {
    if s.rotors.is_some() {
        PlantKind::Quadrotor
    } else {
        PlantKind::Ideal
    }
}

/// The default space around `s` flown on `plant` (see the module docs).
pub fn default_space(s: &Scenario, plant: PlantKind) -> Vec<ParamRange> {
    let mut out = Vec::new();
    let mut add = |name: &str, lo: f64, hi: f64| {
        out.push(ParamRange {
            name: name.into(),
            lo,
            hi,
        })
    };
    let (g, e) = (&s.gains, &s.erg);
    for (n, b) in [("kp", g.kp), ("kd", g.kd), ("hp", g.hp), ("hd", g.hd)] {
        add(n, 0.5 * b, 2.0 * b);
    }
    let mg = s.vehicle.m * s.vehicle.g;
    add("T_max", 1.05 * mg, 2.5 * mg);
    add("tau_max", 0.3 * s.limits.tau_max, 2.0 * s.limits.tau_max);
    add(
        "dalpha_deg",
        5.0,
        (admissible_dalpha_deg(s) - DALPHA_CAP_MARGIN_DEG).max(5.0),
    );
    add("erg_step", 0.0005, 0.005);
    // both margin kinds only where both can be designed: the trajectory margins refuse
    // the robust margin and the observer (`Params::validate`)
    let both_kinds = e.disturbance_accel_max == 0.0 && e.observer_bandwidth == 0.0;
    if both_kinds {
        add("margins_code", 0.0, 3.0);
    }
    let trajectory = e.dsm == Dsm::Trajectory || both_kinds;
    if trajectory {
        add("horizon_s", 1.0, 6.0);
    }
    let mut kappas = vec![
        ("kappa_w", e.kappa_w),
        ("kappa_theta", e.kappa_theta),
        ("kappa_tau", e.kappa_tau),
        ("kappa_T", e.kappa_t),
    ];
    if !s.walls.is_empty() {
        kappas.push(("kappa_wall", e.kappa_wall));
    }
    if !s.spheres.is_empty() {
        kappas.push(("kappa_obs", e.kappa_obs));
    }
    if trajectory {
        kappas.push(("kappa_terminal", e.kappa_terminal));
    }
    for (n, b) in kappas {
        add(n, 0.3 * b, 3.0 * b);
    }
    if e.disturbance_accel_max > 0.0 {
        add("disturbance_accel_max", 0.0, 2.0);
        // a declared disturbance: only the robust rows can cover it (scenario_rows)
        add("mismatch_mass", 0.9, 1.1);
    }
    let r = 3f64.sqrt();
    for (k, a) in ["x", "y", "z"].iter().enumerate() {
        add(&format!("p0_{a}"), s.initial.p[k] - r, s.initial.p[k] + r);
    }
    for (i, w) in s.walls.iter().enumerate() {
        let c = (w.c[0].powi(2) + w.c[1].powi(2) + w.c[2].powi(2)).sqrt();
        add(&format!("wall{}_d", i + 1), w.d - 3.0 * c, w.d + 3.0 * c);
    }
    for (i, sp) in s.spheres.iter().enumerate() {
        for (k, a) in ["x", "y", "z"].iter().enumerate() {
            let b = sp.center[k];
            add(&format!("sphere{}_{a}", i + 1), b - 3.0, b + 3.0);
        }
        add(&format!("sphere{}_R", i + 1), 0.7 * sp.r, 1.3 * sp.r);
    }
    // issue 32: the vehicle, the rotors, the goal, the geometry's orientation, the
    // field's distances and the initial velocity and yaw
    if plant == PlantKind::Quadrotor || s.rotors.is_some() {
        let ro = s.rotors_flown();
        // x4, not up to real 20-50 ms motors: the certificate covers the lag only
        // through the inner loop's phase margin (row rotors_inner_loop; 1.8 ms for the
        // paper's gains), beyond which every row is not covered and no trial can be a
        // counterexample
        let tau_hi = if ro.tau_m > 0.0 { 4.0 * ro.tau_m } else { 0.05 };
        add("rotors_tau_m", 0.0, tau_hi);
        if ro.k_d > 0.0 {
            add("rotors_k_d", 0.0, 3.0 * ro.k_d);
        }
        if ro.c_d.iter().any(|c| *c > 0.0) {
            add("rotors_c_d", 0.0, 3.0);
        }
        add("rotors_w_max", 0.8 * ro.w_max, 1.2 * ro.w_max);
        add("rotors_k_m", 0.7 * ro.k_m, 1.3 * ro.k_m);
        add("rotors_arm_m", 0.7 * ro.arm_m, 1.3 * ro.arm_m);
    }
    let v = &s.vehicle;
    add("m", 0.7 * v.m, 1.3 * v.m);
    for (k, n) in ["J_xx", "J_yy", "J_zz"].iter().enumerate() {
        add(n, 0.7 * v.j[k][k], 1.3 * v.j[k][k]);
    }
    if let Some(goal) = s.references.last() {
        for (k, a) in ["x", "y", "z"].iter().enumerate() {
            add(&format!("r_{a}"), goal.r[k] - 10.0, goal.r[k] + 10.0);
        }
        add("phi_deg", goal.phi_deg - 180.0, goal.phi_deg + 180.0);
    }
    for (i, w) in s.walls.iter().enumerate() {
        let c = (w.c[0].powi(2) + w.c[1].powi(2) + w.c[2].powi(2)).sqrt();
        for (k, a) in ["x", "y", "z"].iter().enumerate() {
            add(
                &format!("wall{}_c{a}", i + 1),
                w.c[k] - 0.2 * c,
                w.c[k] + 0.2 * c,
            );
        }
    }
    add("zeta", 0.8 * e.zeta, 1.5 * e.zeta);
    // delta < zeta over the whole box: below 0.95 of the least zeta searched
    add(
        "delta",
        0.5 * e.delta,
        (2.0 * e.delta).min(0.95 * 0.8 * e.zeta),
    );
    add("eta_w", 0.5 * e.eta_w, 2.0 * e.eta_w);
    // horizontally no faster than the speed whose tilt command (~ kd v / g rad) takes
    // the torque hp |q~_I| ~ hp tilt / 2 (eq. 14) to tau_max: beyond it eq. 56 refuses
    // the start (0.12 m/s for the paper's gains)
    let v_tilt = (2.0 * s.limits.tau_max * s.vehicle.g / (g.hp * g.kd)).min(1.0);
    for (k, a) in ["x", "y", "z"].iter().enumerate() {
        let half = if k < 2 { v_tilt } else { 1.0 };
        add(
            &format!("v0_{a}"),
            s.initial.v[k] - half,
            s.initial.v[k] + half,
        );
    }
    add(
        "yaw0_deg",
        s.initial.yaw_deg - 180.0,
        s.initial.yaw_deg + 180.0,
    );
    out
}

/// Check a space against the scenario: every name a knob of it, bounds finite, lo <= hi,
/// no name twice, at least one knob.
pub fn check_space(s: &Scenario, space: &[ParamRange]) -> Result<(), HarnessError> {
    if space.is_empty() {
        return Err(invalid(
            "param",
            "[]",
            "the space needs at least one [[param]]",
        ));
    }
    for (i, p) in space.iter().enumerate() {
        if knob(s, &p.name).is_none() {
            return Err(invalid(
                format!("param[{i}].name"),
                &p.name,
                "must name a knob of the scenario (see `uav_erg_harness::experiments::falsify`: kp, kd, hp, hd, T_max, tau_max, dalpha_deg, erg_step, horizon_s, kappa_*, disturbance_accel_max, mismatch_mass, margins_code, zeta, delta, eta_w, m, J_xx|yy|zz, rotors_tau_m|k_d|c_d|c_d_x|c_d_y|c_d_z|w_max|k_m|arm_m, p0_x|y|z, v0_x|y|z, yaw0_deg, r_x|y|z, phi_deg, ref<k>_x|y|z|phi_deg, wall<k>_d|cx|cy|cz, sphere<k>_x|y|z|R)",
            ));
        }
        if !(p.lo.is_finite() && p.hi.is_finite()) {
            return Err(invalid(
                format!("param[{i}] ({})", p.name),
                format!("lo = {}, hi = {}", p.lo, p.hi),
                "bounds must be finite",
            ));
        }
        if p.lo > p.hi {
            return Err(invalid(
                format!("param[{i}] ({})", p.name),
                format!("lo = {} > hi = {}", p.lo, p.hi),
                "lo must be <= hi",
            ));
        }
        if space[..i].iter().any(|q| q.name == p.name) {
            return Err(invalid(
                format!("param[{i}].name"),
                &p.name,
                "each knob may appear once",
            ));
        }
    }
    Ok(())
}

/// The candidate at `u` in [0, 1]^n: the scenario with each knob set (the plain ones
/// in the space's order, then `rotors_c_d`, then `margins_code`), its plant step
/// re-chosen so that it divides erg_step (no coarser than the scenario's), and the
/// knob values.
pub fn candidate(
    base: &Scenario,
    space: &[ParamRange],
    u: &[f64],
) -> (Scenario, BTreeMap<String, f64>) {
    let mut s = base.clone();
    let mut values = BTreeMap::new();
    let mut later = Vec::new();
    for (p, &x) in space.iter().zip(u) {
        let v = p.lo + x.clamp(0.0, 1.0) * (p.hi - p.lo);
        if let Some(d) = derived(&p.name) {
            later.push((d, v));
        } else if let Some(slot) = slot(&mut s, &p.name) {
            *slot = v;
        }
        values.insert(p.name.clone(), v);
    }
    later.sort_by_key(|(d, _)| *d);
    for (d, v) in later {
        apply_derived(&mut s, d, v);
    }
    let n = (s.erg.erg_step / base.sim.plant_step_s).round().max(1.0);
    s.sim.plant_step_s = s.erg.erg_step / n;
    (s, values)
}

/// The point of the scenario itself in the normalized box (clamped into it).
fn centre(base: &Scenario, space: &[ParamRange]) -> Vec<f64> {
    space
        .iter()
        .map(|p| {
            let b = knob(base, &p.name).unwrap_or(p.lo);
            if p.hi > p.lo {
                ((b - p.lo) / (p.hi - p.lo)).clamp(0.0, 1.0)
            } else {
                0.5
            }
        })
        .collect()
}

/// The guarantee rows with the scenario's declared disturbances counted: the table the
/// design report and `fly` print ([`crate::coverage::scenario_guarantees`]), so that the
/// search tests exactly what the report claims.
pub fn scenario_rows(design: &Design, s: &Scenario) -> Vec<Guarantee> {
    crate::coverage::scenario_guarantees(s, design)
}

/// The table per constraint: the strongest status of each constraint's rows.
pub fn verdict(rows: &[Guarantee]) -> BTreeMap<String, Status> {
    let rank = |s: Status| match s {
        Status::Proved => 2,
        Status::Sampled => 1,
        Status::NotCovered => 0,
    };
    let mut v: BTreeMap<String, Status> = BTreeMap::new();
    for g in rows {
        let e = v.entry(g.constraint.clone()).or_insert(g.status);
        if rank(g.status) > rank(*e) {
            *e = g.status;
        }
    }
    v
}

/// The deepest excess per kind (module docs) against the candidate's own limits.
pub fn deepest(summary: &Summary, s: &Scenario) -> Deepest {
    let finite = |x: f64| x.is_finite().then_some(x);
    Deepest {
        wall_m: (!s.walls.is_empty())
            .then(|| finite(-summary.min_wall_distance_m))
            .flatten(),
        sphere_m: (!s.spheres.is_empty())
            .then(|| finite(-summary.min_obstacle_distance_m))
            .flatten(),
        thrust_n: Some(summary.max_thrust_n - s.limits.t_max),
        torque_nm: Some(summary.max_torque_nm - s.limits.tau_max),
        attitude_rad: Some(
            summary.max_attitude_error_deg.to_radians() - s.limits.dalpha_deg.to_radians(),
        ),
    }
}

/// The largest normalized excess (module docs).
pub fn score(d: &Deepest, s: &Scenario) -> f64 {
    let l = &s.limits;
    [
        d.wall_m,
        d.sphere_m,
        d.thrust_n.map(|x| x / l.t_max),
        d.torque_nm.map(|x| x / l.tau_max),
        d.attitude_rad.map(|x| x / l.dalpha_deg.to_radians()),
    ]
    .into_iter()
    .flatten()
    .fold(f64::NEG_INFINITY, f64::max)
}

/// The kinds a flight violated and, of them, those covered by a proved or sampled row.
fn violations(summary: &Summary, v: &BTreeMap<String, Status>) -> (Vec<String>, Vec<String>) {
    let n = &summary.violations;
    let covered = |prefix: &str, exact: bool| {
        v.iter().any(|(k, s)| {
            *s != Status::NotCovered
                && if exact {
                    k == prefix
                } else {
                    k.starts_with(prefix)
                }
        })
    };
    let kinds = [
        ("wall", n.wall, covered("wall[", false)),
        ("obstacle", n.obstacle, covered("sphere[", false)),
        ("thrust", n.thrust, covered("thrust", true)),
        ("torque", n.torque, covered("torque", true)),
        ("attitude", n.attitude, covered("attitude", true)),
    ];
    let violated = kinds.iter().filter(|k| k.1 > 0);
    (
        violated.clone().map(|k| k.0.to_string()).collect(),
        violated.filter(|k| k.2).map(|k| k.0.to_string()).collect(),
    )
}

/// Design, check and fly one candidate.
fn evaluate(
    base: &Scenario,
    space: &[ParamRange],
    u: &[f64],
    plant: PlantKind,
    weaken: &(dyn Fn(&mut Design) + Sync),
) -> Trial {
    let (s, parameters) = candidate(base, space, u);
    let s = &*crate::plant::as_flown(&s, plant);
    let mut t = Trial {
        index: 0,
        shard: 0,
        generation: 0,
        parameters,
        refused: true,
        refusal: None,
        verdict: BTreeMap::new(),
        deepest_violation: Deepest::default(),
        score: None,
        violated: Vec::new(),
        counterexample_constraints: Vec::new(),
        counterexample: false,
        counterexample_scenario: None,
    };
    let mut design = match Design::new(&crate::plant::params_for(s, plant)) {
        Ok(d) => d,
        Err(e) => {
            t.refusal = Some(format!("design: {e}"));
            return t;
        }
    };
    weaken(&mut design);
    if let Err(e) = Governor::new(&design, &s.initial_state(), None) {
        t.refusal = Some(format!("initial condition: {e}"));
        return t;
    }
    let rows = scenario_rows(&design, s);
    let v = verdict(&rows);
    let opts = FlyOptions {
        plant,
        erg: true,
        record: false,
        progress: false,
    };
    let flight = match fly_designed(s, design, &opts) {
        Ok(f) => f,
        Err(e) => {
            t.refusal = Some(format!("flight: {e}"));
            return t;
        }
    };
    let d = deepest(&flight.summary, s);
    let sc = score(&d, s);
    let (violated, covered) = violations(&flight.summary, &v);
    t.refused = false;
    t.deepest_violation = d;
    t.score = sc.is_finite().then_some(sc);
    t.counterexample = !covered.is_empty();
    if t.counterexample {
        t.counterexample_scenario = Some(
            toml::to_string(s)
                .unwrap_or_else(|e| format!("# the scenario did not serialize: {e}\n")),
        );
    }
    t.violated = violated;
    t.counterexample_constraints = covered;
    t.verdict = v
        .into_iter()
        .map(|(k, s)| (k, s.as_str().to_string()))
        .collect();
    t
}

/// Candidates per generation for `remaining` trials: the CMA-ES default (at least 6)
/// while two generations remain, then the rest split in two, so that the budget is
/// met exactly and no generation has fewer than 2 candidates.
fn generation_size(remaining: usize, lambda: usize) -> usize {
    if remaining >= 2 * lambda {
        lambda
    } else if remaining > lambda {
        remaining.div_ceil(2)
    } else {
        remaining
    }
}

/// Total order on points (their bits): a generation's trials are numbered in it.
fn cmp_points(a: &[f64], b: &[f64]) -> std::cmp::Ordering {
    a.iter()
        .map(|x| x.to_bits())
        .cmp(b.iter().map(|x| x.to_bits()))
}

/// The options of search `shard` of `opts.shards`: the budget split as evenly as
/// possible (the first `budget % shards` searches one trial more), the seed `seed`
/// itself for one search, else one drawn from (seed, shard).
pub fn shard_options(opts: &FalsifyOptions, shard: usize) -> FalsifyOptions {
    let n = opts.shards.max(1);
    let budget = opts.budget / n + usize::from(shard < opts.budget % n);
    let seed = if n == 1 {
        opts.seed
    } else {
        SplitMix64::new(opts.seed ^ (shard as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)).next_u64()
    };
    FalsifyOptions {
        budget,
        seed,
        shards: 1,
        ..opts.clone()
    }
}

/// Search `scenario`'s space (module docs), in `opts.shards` independent searches run
/// one after the other here and merged ([`merge`]). `weaken` is applied to every design
/// before its flight (tests weaken a certificate; the CLI passes a no-op).
pub fn falsify(
    scenario: &Scenario,
    opts: &FalsifyOptions,
    weaken: &(dyn Fn(&mut Design) + Sync),
) -> Result<FalsifyReport, HarnessError> {
    check_shards(opts)?;
    let start = Instant::now();
    let parts = (0..opts.shards)
        .map(|k| falsify_shard(scenario, opts, k, weaken))
        .collect::<Result<Vec<_>, _>>()?;
    let mut r = merge(parts, opts)?;
    r.wall_clock_s = start.elapsed().as_secs_f64();
    Ok(r)
}

fn check_shards(opts: &FalsifyOptions) -> Result<(), HarnessError> {
    if opts.shards == 0 || opts.budget < 2 * opts.shards {
        return Err(invalid(
            "--shards",
            opts.shards,
            "at least 1, and every search needs at least 2 trials (budget >= 2 shards)",
        ));
    }
    Ok(())
}

/// Search `shard` of `opts.shards` ([`shard_options`]): its trials carry `shard`.
pub fn falsify_shard(
    scenario: &Scenario,
    opts: &FalsifyOptions,
    shard: usize,
    weaken: &(dyn Fn(&mut Design) + Sync),
) -> Result<FalsifyReport, HarnessError> {
    check_shards(opts)?;
    if shard >= opts.shards {
        return Err(invalid(
            "shard",
            shard,
            "must be below the number of shards",
        ));
    }
    let mut r = search(scenario, &shard_options(opts, shard), weaken)?;
    for t in &mut r.trials {
        t.shard = shard;
    }
    Ok(r)
}

/// The searches of `opts` (every shard once, in any order) as one report: trials in
/// shard order, renumbered; counts summed; `seed`, `budget`, `shards` those of `opts`;
/// `wall_clock_s` the sum of the parts' (the caller may set the elapsed time instead).
pub fn merge(
    mut parts: Vec<FalsifyReport>,
    opts: &FalsifyOptions,
) -> Result<FalsifyReport, HarnessError> {
    parts.sort_by_key(|p| p.trials.first().map_or(usize::MAX, |t| t.shard));
    let shards: Vec<usize> = parts
        .iter()
        .map(|p| p.trials.first().map_or(usize::MAX, |t| t.shard))
        .collect();
    if shards != (0..opts.shards).collect::<Vec<_>>() {
        return Err(invalid(
            "shards",
            format!("{shards:?}"),
            "every search 0 .. shards exactly once",
        ));
    }
    let first = parts[0].clone();
    let mut trials = Vec::with_capacity(opts.budget.min(MAX_RESERVED_TRIALS));
    let mut wall = 0.0;
    for p in parts {
        if p.scenario != first.scenario || p.plant != first.plant || p.space != first.space {
            return Err(invalid(
                "shards",
                p.scenario,
                "every search must be of the same scenario, plant and space",
            ));
        }
        wall += p.wall_clock_s;
        trials.extend(p.trials);
    }
    for (i, t) in trials.iter_mut().enumerate() {
        t.index = i;
    }
    let best_score = trials
        .iter()
        .filter_map(|t| t.score)
        .fold(None, |m: Option<f64>, s| Some(m.map_or(s, |m| m.max(s))));
    Ok(FalsifyReport {
        scenario: first.scenario,
        seed: opts.seed,
        budget: opts.budget,
        shards: opts.shards,
        plant: first.plant,
        space: first.space,
        refused_count: trials.iter().filter(|t| t.refused).count(),
        counterexamples_count: trials.iter().filter(|t| t.counterexample).count(),
        trials,
        best_score,
        wall_clock_s: wall,
    })
}

/// One CMA-ES search with its restarts.
fn search(
    scenario: &Scenario,
    opts: &FalsifyOptions,
    weaken: &(dyn Fn(&mut Design) + Sync),
) -> Result<FalsifyReport, HarnessError> {
    if opts.budget < 2 {
        return Err(invalid(
            "--budget",
            opts.budget,
            "the search needs at least 2 trials",
        ));
    }
    crate::disturbance::check_plant(scenario, opts.plant)?;
    let space = opts
        .space
        .clone()
        .unwrap_or_else(|| default_space(scenario, opts.plant));
    check_space(scenario, &space)?;
    let bar = progress_bar(opts.progress, opts.budget as u64);
    let start = Instant::now();
    let record: Mutex<Vec<(Vec<f64>, Trial)>> = Mutex::new(Vec::new());
    let objective = |x: &DVector<f64>| -> f64 {
        let u: Vec<f64> = x.iter().map(|v| v.clamp(0.0, 1.0)).collect();
        let outside = x
            .iter()
            .zip(&u)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        let t = evaluate(scenario, &space, &u, opts.plant, weaken);
        let fitness = t.score.unwrap_or(REFUSED_FITNESS) - OUTSIDE_PENALTY * outside;
        bar.inc(1);
        record
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push((x.iter().copied().collect(), t));
        fitness
    };
    let n = space.len();
    let lambda = (4 + (3.0 * (n as f64).ln()).floor() as usize).max(6);
    let mut seeds = SplitMix64::new(opts.seed);
    let mut mean = centre(scenario, &space);
    let mut sigma = SIGMA0;
    let mut cma = None;
    let mut trials: Vec<Trial> = Vec::with_capacity(opts.budget.min(MAX_RESERVED_TRIALS));
    let mut generation = 0;
    while trials.len() < opts.budget {
        let size = generation_size(opts.budget - trials.len(), lambda);
        let (es, es_size) = match cma.take() {
            Some((es, l)) if l == size => (es, l),
            _ => {
                let es = CMAESOptions::new(mean.clone(), sigma)
                    .mode(Mode::Maximize)
                    .population_size(size)
                    .seed(seeds.next_u64())
                    .build(&objective)
                    .map_err(|e| {
                        invalid("cmaes", format!("{e:?}"), "CMA-ES options must be valid")
                    })?;
                (es, size)
            }
        };
        let mut es = es;
        let ended = es.next_parallel().is_some();
        let mut gen = std::mem::take(&mut *record.lock().unwrap_or_else(|e| e.into_inner()));
        gen.sort_by(|a, b| cmp_points(&a.0, &b.0));
        for (_, mut t) in gen {
            t.index = trials.len();
            t.generation = generation;
            trials.push(t);
        }
        generation += 1;
        if ended {
            // a restart from a fresh point of the box
            mean = (0..n).map(|_| seeds.uniform()).collect();
            sigma = SIGMA0;
        } else {
            mean = es.mean().iter().map(|v| v.clamp(0.0, 1.0)).collect();
            sigma = es.sigma().clamp(0.02, 0.5);
            cma = Some((es, es_size));
        }
    }
    bar.finish_and_clear();
    trials.truncate(opts.budget);
    let best_score = trials
        .iter()
        .filter_map(|t| t.score)
        .fold(None, |m: Option<f64>, s| Some(m.map_or(s, |m| m.max(s))));
    Ok(FalsifyReport {
        scenario: scenario.name.clone(),
        seed: opts.seed,
        budget: opts.budget,
        shards: 1,
        plant: opts.plant.name().into(),
        space,
        refused_count: trials.iter().filter(|t| t.refused).count(),
        counterexamples_count: trials.iter().filter(|t| t.counterexample).count(),
        trials,
        best_score,
        wall_clock_s: start.elapsed().as_secs_f64(),
    })
}

fn progress_bar(enabled: bool, len: u64) -> ProgressBar {
    let bar = if enabled {
        ProgressBar::new(len)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} trials ({per_sec}, eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar
}

/// A counterexample as a complete scenario TOML, after a one-line explanation.
pub fn counterexample_toml(t: &Trial) -> Result<String, HarnessError> {
    let toml = t.counterexample_scenario.clone().ok_or_else(|| {
        HarnessError::Param(ParamError::Scenario(format!(
            "trial {} is not a counterexample",
            t.index
        )))
    })?;
    Ok(format!(
        "# counterexample: trial {} (search {}, generation {}) violates {} although the guarantee table says proved/sampled (score {})\n{toml}",
        t.index,
        t.shard,
        t.generation,
        t.counterexample_constraints.join(", "),
        t.score.map_or("none".into(), |s| format!("{s:.6}")),
    ))
}

/// Write `falsify.json` and `falsify.png` into `dir`.
pub fn write(dir: &Path, r: &FalsifyReport) -> Result<(), HarnessError> {
    std::fs::create_dir_all(dir).map_err(HarnessError::io(dir))?;
    let json = dir.join("falsify.json");
    std::fs::write(&json, serde_json::to_string_pretty(r)? + "\n")
        .map_err(HarnessError::io(&json))?;
    let points: Vec<FigurePoint> = r
        .trials
        .iter()
        .map(|t| FigurePoint {
            index: t.index,
            score: t.score,
            counterexample: t.counterexample,
        })
        .collect();
    let png = dir.join("falsify.png");
    figure(
        &png,
        &format!("falsify {} ({}, seed {})", r.scenario, r.plant, r.seed),
        &points,
    )
}

/// One trial in [`figure`]: score None = refused.
#[derive(Debug, Clone, Copy)]
pub struct FigurePoint {
    pub index: usize,
    pub score: Option<f64>,
    pub counterexample: bool,
}

/// Score per trial (refused ones as grey crosses on the bottom edge), the line y = 0
/// (a violation above it) and the counterexamples in red.
pub fn figure(path: &Path, title: &str, points: &[FigurePoint]) -> Result<(), HarnessError> {
    crate::figures::fonts()?;
    draw(path, title, points).map_err(|e| HarnessError::Figure {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

fn draw(
    path: &Path,
    title: &str,
    points: &[FigurePoint],
) -> Result<(), Box<dyn std::error::Error>> {
    use plotters::prelude::*;
    const FONT: &str = "sans-serif";
    let scores: Vec<f64> = points.iter().filter_map(|p| p.score).collect();
    let lo = scores.iter().copied().fold(0.0f64, f64::min);
    let hi = scores.iter().copied().fold(0.0f64, f64::max);
    let pad = 0.08 * (hi - lo).max(1e-3);
    let (lo, hi) = (lo - pad, hi + pad);
    let x_end = points.len().max(1) as f64;
    let root = BitMapBackend::new(path, (1100, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 24))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(86)
        .build_cartesian_2d(-0.5..x_end - 0.5, lo..hi)?;
    chart
        .configure_mesh()
        .max_light_lines(0)
        .bold_line_style(RGBColor(225, 225, 225))
        .x_desc("trial")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|y| format!("{:.3}", if y.abs() < 1e-12 { 0.0 } else { *y }))
        .y_desc("score (normalized deepest violation; > 0 violated)")
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .draw()?;
    let red = RGBColor(200, 30, 30);
    chart
        .draw_series(LineSeries::new(
            [(-0.5, 0.0), (x_end - 0.5, 0.0)],
            red.stroke_width(2),
        ))?
        .label("y = 0 (violation above)")
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], red.stroke_width(2)));
    let blue = RGBColor(31, 119, 180);
    chart
        .draw_series(points.iter().filter(|p| !p.counterexample).filter_map(|p| {
            p.score
                .map(|s| Circle::new((p.index as f64, s), 3, blue.filled()))
        }))?
        .label("flown")
        .legend(move |(x, y)| Circle::new((x + 10, y), 3, blue.filled()));
    let grey = RGBColor(130, 130, 130);
    let bottom = lo + 0.3 * pad;
    chart
        .draw_series(
            points
                .iter()
                .filter(|p| p.score.is_none())
                .map(|p| Cross::new((p.index as f64, bottom), 4, grey.stroke_width(2))),
        )?
        .label("refused (design or eq. 56)")
        .legend(move |(x, y)| Cross::new((x + 10, y), 4, grey.stroke_width(2)));
    chart
        .draw_series(points.iter().filter(|p| p.counterexample).filter_map(|p| {
            p.score
                .map(|s| Circle::new((p.index as f64, s), 6, red.filled()))
        }))?
        .label("counterexample")
        .legend(move |(x, y)| Circle::new((x + 10, y), 6, red.filled()));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .label_font((FONT, 15))
        .draw()?;
    root.present()?;
    Ok(())
}
