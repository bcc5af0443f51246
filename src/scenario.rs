//! Scenarios: a TOML description of a flight (vehicle, gains, limits, ERG tuning,
//! walls, spheres, initial state, reference schedule). Unknown keys are errors.
//!
//! Configuration space: the vehicle's collision shape is bounded by a ball of radius
//! `vehicle.radius`; the constraints handed to the ERG are the scenario's walls moved
//! by that radius and its spheres grown by it, so that keeping the centre p admissible
//! keeps the whole shape clear.
//!
//! # Example
//! ```
//! use uav_erg::scenario::Scenario;
//! let s = Scenario::paper(); // scenarios/paper.toml
//! assert_eq!(s.reference_at(10.0).r, nalgebra::Vector3::new(0.0, 80.0, 0.0));
//! // the sphere handed to the ERG is grown by the vehicle's radius (0.25 m)
//! assert_eq!(s.params().spheres[0].radius, 8.25);
//! let e = Scenario::from_toml("name = 1").unwrap_err();
//! assert!(e.to_string().starts_with("scenario:"));
//! ```

use crate::disturbance::{FaultSpec, MismatchSpec, SensingSpec, WindSpec};
use crate::erg::Reference;
use crate::error::ParamError;
use crate::fault_tolerance::FaultToleranceSpec;
use crate::model::{yaw_quaternion, State};
use crate::params::{DesignChoices, ErgTuning, Gains, Limits, Params, Sphere, Vehicle, Wall};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    /// Simulated time \[s\].
    pub duration_s: f64,
    /// Position tolerance for "reached" \[m\].
    #[serde(default = "default_tol")]
    pub tolerance_m: f64,
    /// Yaw tolerance for "reached" \[deg\]: the yaw within it of theta and theta within it
    /// of the final phi (a yaw-only manoeuvre is not reached at t = 0).
    #[serde(default = "default_tol_yaw")]
    pub tolerance_yaw_deg: f64,
    pub vehicle: VehicleSpec,
    #[serde(default = "Gains::paper")]
    pub gains: Gains,
    pub limits: LimitsSpec,
    #[serde(default)]
    pub design: DesignChoices,
    #[serde(default)]
    pub erg: ErgTuning,
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    #[serde(default)]
    pub spheres: Vec<SphereSpec>,
    #[serde(default)]
    pub initial: InitialSpec,
    /// Piecewise-constant references: each holds from `t` until the next.
    pub references: Vec<ReferenceSpec>,
    #[serde(default)]
    pub sim: SimSpec,
    /// Motor-level rotor data for the harness's quadrotor plant (SPEC section 12).
    #[serde(default)]
    pub rotors: Option<crate::rotors::RotorsSpec>,
    /// `[wind]`: constant wind and Dryden turbulence (none by default).
    #[serde(default)]
    pub wind: Option<WindSpec>,
    /// `[sensing]`: measurement noise and delay (exact by default).
    #[serde(default)]
    pub sensing: SensingSpec,
    /// `[mismatch]`: plant parameters scaled against the controller's (none by default).
    #[serde(default)]
    pub mismatch: MismatchSpec,
    /// `[[faults]]`: rotor efficiency drops (none by default).
    #[serde(default)]
    pub faults: Vec<FaultSpec>,
    /// `[fault_tolerance]`: health estimation, integral action, adaptive limits (off).
    #[serde(default, skip_serializing_if = "FaultToleranceSpec::is_off")]
    pub fault_tolerance: FaultToleranceSpec,
}

fn default_tol() -> f64 {
    0.1
}

fn default_tol_yaw() -> f64 {
    1.0
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    pub m: f64,
    /// Full inertia tensor [kg m^2] (rows).
    #[serde(rename = "J")]
    pub j: [[f64; 3]; 3],
    #[serde(default = "default_g")]
    pub g: f64,
    /// Collision shape.
    #[serde(default)]
    pub shape: ShapeSpec,
}

fn default_g() -> f64 {
    9.81
}

/// The vehicle's collision shape (the harness checks it with parry).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum ShapeSpec {
    /// A ball of the given radius \[m\].
    Ball { radius: f64 },
    /// A box of the given half extents \[m\] (body frame), e.g. a quadrotor frame.
    Cuboid { half_extents: [f64; 3] },
}

impl Default for ShapeSpec {
    fn default() -> Self {
        ShapeSpec::Ball { radius: 0.25 }
    }
}

impl ShapeSpec {
    /// Radius of the smallest ball around the shape centred at p (used to inflate constraints).
    pub fn bounding_radius(&self) -> f64 {
        match *self {
            ShapeSpec::Ball { radius } => radius,
            ShapeSpec::Cuboid { half_extents: h } => {
                (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt()
            }
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsSpec {
    #[serde(rename = "T_max")]
    pub t_max: f64,
    pub tau_max: f64,
    pub dalpha_deg: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// Normal c (need not be unit) of c^T p + d >= 0.
    pub c: [f64; 3],
    pub d: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereSpec {
    pub center: [f64; 3],
    #[serde(rename = "R")]
    pub r: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    #[serde(default)]
    pub p: [f64; 3],
    #[serde(default)]
    pub v: [f64; 3],
    #[serde(default)]
    pub yaw_deg: f64,
    #[serde(default)]
    pub omega: [f64; 3],
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// Start time of this reference \[s\].
    pub t: f64,
    pub r: [f64; 3],
    #[serde(default)]
    pub phi_deg: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSpec {
    /// Step of the ideal plant's RK4 and of the rapier physics \[s\] (the controller
    /// runs at `erg.erg_step`, which must be a multiple of it).
    #[serde(default = "default_plant_step")]
    pub plant_step_s: f64,
    /// Integration sub-steps per rapier physics step (rapier's `num_solver_iterations`;
    /// its default, 4). Ignored by the ideal plant.
    #[serde(default = "default_rapier_substeps")]
    pub rapier_substeps: u32,
}

fn default_plant_step() -> f64 {
    1e-3
}

fn default_rapier_substeps() -> u32 {
    4
}

impl Default for SimSpec {
    fn default() -> Self {
        SimSpec {
            plant_step_s: default_plant_step(),
            rapier_substeps: default_rapier_substeps(),
        }
    }
}

/// At most this many controller steps per flight: `duration_s / erg.erg_step`, rounded
/// ([`crate::sim::fly`] flies one more sample, the one at t = 0).
///
/// `uav-erg fly` keeps every sample in memory for `trajectory.csv` and the figures:
/// measured at the peak (ideal plant, figures on), about 600 bytes per sample, 750 on
/// the quadrotor plant (the 408-byte `sim::Sample`, its 136-byte rotor sample, the
/// figures' series). The limit keeps a flight under about 0.75 GB whatever the
/// duration and step: 1000 s at the default 1 ms controller step, five times the
/// longest shipped scenario (200 s); `fly` of `scenarios/paper.toml` for 1000 s peaks
/// at 0.54 GB (ideal plant) and 0.67 GB (quadrotor), measured. README "Limits".
pub const MAX_CONTROLLER_STEPS: u64 = 1_000_000;

/// At most this many plant steps per flight: `duration_s / sim.plant_step_s`. The
/// plants keep nothing per step, so this bounds the run time, not the memory: 100
/// plant steps per controller step at [`MAX_CONTROLLER_STEPS`] (the ideal plant's
/// RK4 at about 0.1 us a step: seconds; rapier and the quadrotor: minutes).
pub const MAX_PLANT_STEPS: u64 = 100_000_000;

/// The rule [`flight_size`] names when the controller steps exceed the limit (the
/// number is [`MAX_CONTROLLER_STEPS`], tested).
const STEPS_RULE: &str =
    "a flight is at most 1000000 controller steps, duration_s / erg.erg_step (README \"Limits\")";

/// The rule [`flight_size`] names when the plant steps exceed the limit (the number is
/// [`MAX_PLANT_STEPS`], tested).
const PLANT_STEPS_RULE: &str =
    "a flight is at most 100000000 plant steps, duration_s / sim.plant_step_s (README \"Limits\")";

/// The size of a flight ([`flight_size`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FlightSize {
    /// Controller samples, the one at t = 0 included (at most [`MAX_CONTROLLER_STEPS`] + 1).
    pub samples: u64,
    /// Plant steps, rounded (at most [`MAX_PLANT_STEPS`]).
    pub plant_steps: u64,
}

/// The controller samples and plant steps of a flight of `duration_s` at controller step
/// `erg_step` and plant step `plant_step_s`, checked against [`MAX_CONTROLLER_STEPS`]
/// and [`MAX_PLANT_STEPS`] before anything is flown or allocated. Any input gives a
/// value or a typed error (NaN, infinities, zero and negative steps included), never a
/// panic. The error names `duration_s` where the duration alone is too long (it would
/// be at the default 1 ms steps too), else the step that is too fine (`erg.erg_step`,
/// `sim.plant_step_s`).
///
/// ```
/// use uav_erg::scenario::{flight_size, MAX_CONTROLLER_STEPS};
/// assert_eq!(flight_size(60.0, 1e-3, 1e-3).unwrap().samples, 60_001);
/// // 1000 s at 1 ms: the limit
/// assert_eq!(flight_size(1000.0, 1e-3, 1e-3).unwrap().samples, MAX_CONTROLLER_STEPS + 1);
/// let e = flight_size(1e15, 1e-3, 1e-3).unwrap_err();
/// assert_eq!(e.field(), "duration_s");
/// assert_eq!(flight_size(60.0, 1e-6, 1e-6).unwrap_err().field(), "erg.erg_step");
/// ```
pub fn flight_size(
    duration_s: f64,
    erg_step: f64,
    plant_step_s: f64,
) -> Result<FlightSize, ParamError> {
    let pos = |f: &str, x: f64| {
        if x.is_finite() && x > 0.0 {
            Ok(())
        } else {
            Err(ParamError::invalid(f, x, "must be finite and > 0"))
        }
    };
    pos("duration_s", duration_s)?;
    pos("erg.erg_step", erg_step)?;
    pos("sim.plant_step_s", plant_step_s)?;
    // counts as f64 first: a huge or infinite ratio is compared, never cast (the inputs
    // are finite and > 0, so the ratios are numbers, +inf at worst, never NaN)
    let steps = (duration_s / erg_step).round();
    if steps > MAX_CONTROLLER_STEPS as f64 {
        let at_default = (duration_s / DEFAULT_STEP_S).round();
        return Err(if at_default <= MAX_CONTROLLER_STEPS as f64 {
            ParamError::invalid(
                "erg.erg_step",
                format!(
                    "{erg_step} ({steps:.3e} controller steps over duration_s = {duration_s} s)"
                ),
                STEPS_RULE,
            )
        } else {
            ParamError::invalid(
                "duration_s",
                format!(
                    "{duration_s} ({steps:.3e} controller steps at erg.erg_step = {erg_step} s)"
                ),
                STEPS_RULE,
            )
        });
    }
    let plant_steps = (duration_s / plant_step_s).round();
    if plant_steps > MAX_PLANT_STEPS as f64 {
        let at_default = (duration_s / DEFAULT_STEP_S).round();
        return Err(if at_default <= MAX_PLANT_STEPS as f64 {
            ParamError::invalid(
                "sim.plant_step_s",
                format!(
                    "{plant_step_s} ({plant_steps:.3e} plant steps over duration_s = {duration_s} s)"
                ),
                PLANT_STEPS_RULE,
            )
        } else {
            ParamError::invalid(
                "duration_s",
                format!("{duration_s} ({plant_steps:.3e} plant steps at sim.plant_step_s = {plant_step_s} s)"),
                PLANT_STEPS_RULE,
            )
        });
    }
    // both are whole numbers in range now: the casts are exact
    Ok(FlightSize {
        samples: steps as u64 + 1,
        plant_steps: plant_steps as u64,
    })
}

/// The default controller and plant step \[s\] (`erg.erg_step`, `sim.plant_step_s`): the
/// step [`flight_size`] judges a duration by.
const DEFAULT_STEP_S: f64 = 1e-3;

/// A TOML error on one line: "line L, column C: message" (the parser's own text spans
/// several lines with the source excerpt).
pub fn one_line(text: &str, e: &toml::de::Error) -> String {
    let msg = e.message().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            format!("TOML line {line}, column {col}: {}", msg.trim())
        }
        None => msg.trim().to_string(),
    }
}

impl Scenario {
    /// Parse TOML text.
    pub fn from_toml(text: &str) -> Result<Scenario, ParamError> {
        let s: Scenario =
            toml::from_str(text).map_err(|e| ParamError::Scenario(one_line(text, &e)))?;
        s.check()?;
        Ok(s)
    }

    /// Read and parse a TOML file.
    pub fn from_file(path: &std::path::Path) -> Result<Scenario, ParamError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ParamError::Scenario(format!("{}: {e}", path.display())))?;
        Scenario::from_toml(&text)
    }

    /// The paper's section 6 flown with the trajectory margins (same as
    /// `scenarios/paper_trajectory.toml`).
    pub fn paper_trajectory() -> Scenario {
        Scenario::from_toml(include_str!("../scenarios/paper_trajectory.toml"))
            .expect("scenarios/paper_trajectory.toml is valid")
    }

    /// The paper's section 6 as a scenario (same as `scenarios/paper.toml`).
    pub fn paper() -> Scenario {
        Scenario::from_toml(include_str!("../scenarios/paper.toml"))
            .expect("scenarios/paper.toml is valid")
    }

    fn check(&self) -> Result<(), ParamError> {
        let pos = |f: &str, x: f64| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(ParamError::invalid(f, x, "must be finite and > 0"))
            }
        };
        pos("duration_s", self.duration_s)?;
        pos("tolerance_m", self.tolerance_m)?;
        pos("tolerance_yaw_deg", self.tolerance_yaw_deg)?;
        pos("sim.plant_step_s", self.sim.plant_step_s)?;
        match self.vehicle.shape {
            ShapeSpec::Ball { radius } => {
                if !(radius.is_finite() && radius >= 0.0) {
                    return Err(ParamError::invalid(
                        "vehicle.shape.radius",
                        radius,
                        "must be finite and >= 0",
                    ));
                }
            }
            ShapeSpec::Cuboid { half_extents } => {
                for (k, h) in half_extents.iter().enumerate() {
                    pos(&format!("vehicle.shape.half_extents[{k}]"), *h)?;
                }
            }
        }
        if self.references.is_empty() {
            return Err(ParamError::invalid(
                "references",
                0,
                "at least one reference is needed",
            ));
        }
        let mut last = f64::NEG_INFINITY;
        for (i, r) in self.references.iter().enumerate() {
            if !(r.t.is_finite() && r.t >= 0.0 && r.t > last) {
                return Err(ParamError::invalid(
                    format!("references[{i}].t"),
                    r.t,
                    "reference times must be >= 0 and increasing",
                ));
            }
            last = r.t;
            if !r.r.iter().chain([r.phi_deg].iter()).all(|x| x.is_finite()) {
                return Err(ParamError::invalid(
                    format!("references[{i}]"),
                    format!("{:?}", r.r),
                    "must be finite",
                ));
            }
        }
        if !(1..=64).contains(&self.sim.rapier_substeps) {
            return Err(ParamError::invalid(
                "sim.rapier_substeps",
                self.sim.rapier_substeps,
                "must be between 1 and 64",
            ));
        }
        let ratio = self.erg.erg_step / self.sim.plant_step_s;
        if (ratio - ratio.round()).abs() > 1e-9 || ratio.round() < 1.0 {
            return Err(ParamError::invalid(
                "sim.plant_step_s",
                self.sim.plant_step_s,
                "erg.erg_step must be a whole multiple of the plant step",
            ));
        }
        // the flight's memory and run time are bounded (README "Limits")
        self.flight_size()?;
        if let Some(r) = &self.rotors {
            r.check()?;
        }
        let ic = &self.initial;
        if !ic
            .p
            .iter()
            .chain(ic.v.iter())
            .chain(ic.omega.iter())
            .chain([ic.yaw_deg].iter())
            .all(|x| x.is_finite())
        {
            return Err(ParamError::invalid(
                "initial",
                format!("{ic:?}"),
                "must be finite",
            ));
        }
        crate::disturbance::validate(&self.wind, &self.sensing, &self.mismatch, &self.faults)?;
        self.fault_tolerance.validate()?;
        Ok(())
    }

    /// The flight's controller samples and plant steps, checked against the limits
    /// ([`flight_size`] of `duration_s`, `erg.erg_step`, `sim.plant_step_s`).
    pub fn flight_size(&self) -> Result<FlightSize, ParamError> {
        flight_size(self.duration_s, self.erg.erg_step, self.sim.plant_step_s)
    }

    /// The parameters handed to the design for the ideal rigid body (no rotors: see
    /// [`Scenario::params_with_rotors`]): constraints inflated by the shape's bounding
    /// radius.
    pub fn params(&self) -> Params {
        let rad = self.vehicle.shape.bounding_radius();
        Params {
            vehicle: Vehicle {
                m: self.vehicle.m,
                j: Matrix3::from_fn(|i, k| self.vehicle.j[i][k]),
                g: self.vehicle.g,
            },
            gains: self.gains,
            limits: Limits {
                t_max: self.limits.t_max,
                tau_max: self.limits.tau_max,
                dalpha: self.limits.dalpha_deg.to_radians(),
            },
            choices: self.design,
            erg: self.erg,
            walls: self
                .walls
                .iter()
                .map(|w| {
                    let c = Vector3::from(w.c);
                    // c^T p + d >= |c| rad
                    Wall {
                        c,
                        d: w.d - c.norm() * rad,
                    }
                })
                .collect(),
            spheres: self
                .spheres
                .iter()
                .map(|s| Sphere {
                    center: Vector3::from(s.center),
                    radius: s.r + rad,
                })
                .collect(),
            // the design reserves margin for the declared sensing noise (design::noise)
            noise: crate::params::MeasurementNoise {
                sigma_p: self.sensing.sigma_p,
                sigma_v: self.sensing.sigma_v,
                sigma_attitude: self.sensing.sigma_attitude_deg.to_radians(),
                sigma_omega: self.sensing.sigma_omega,
            },
            // the ideal rigid body: the rotors are declared by params_with_rotors
            rotors: None,
        }
    }

    /// [`Scenario::params`] for the motor-level vehicle: the rotors it flies
    /// ([`Scenario::rotors_flown`]) declared to the design (`Params::rotors`), whose
    /// certificate is then measured on that rotor model and whose T_max is capped at
    /// what the rotors produce (the quadrotor plant, `uav-erg design` of a scenario with
    /// `[rotors]`, the FMU told of its rotors).
    pub fn params_with_rotors(&self) -> Params {
        Params {
            rotors: Some(self.rotors_flown()),
            ..self.params()
        }
    }

    /// The rotors a motor-level flight of this scenario flies: its `[rotors]`, or
    /// `scenarios/paper.toml`'s when it has none (every shipped scenario flies the
    /// paper's vehicle). A flight on the quadrotor plant declares them to the design
    /// (`Params::rotors`), so no row about them vanishes for a missing section.
    pub fn rotors_flown(&self) -> crate::rotors::RotorsSpec {
        self.rotors.unwrap_or_else(|| {
            Scenario::paper()
                .rotors
                .expect("scenarios/paper.toml has a [rotors] section")
        })
    }

    /// The walls and spheres as given (not inflated), normals normalized.
    pub fn geometry(&self) -> (Vec<Wall>, Vec<Sphere>) {
        let walls = self
            .walls
            .iter()
            .map(|w| {
                let c = Vector3::from(w.c);
                let n = c.norm().max(f64::MIN_POSITIVE);
                Wall {
                    c: c / n,
                    d: w.d / n,
                }
            })
            .collect();
        let spheres = self
            .spheres
            .iter()
            .map(|s| Sphere {
                center: Vector3::from(s.center),
                radius: s.r,
            })
            .collect();
        (walls, spheres)
    }

    pub fn initial_state(&self) -> State {
        State {
            p: Vector3::from(self.initial.p),
            v: Vector3::from(self.initial.v),
            q: yaw_quaternion(self.initial.yaw_deg.to_radians()),
            omega: Vector3::from(self.initial.omega),
        }
    }

    /// The reference that holds at time t.
    pub fn reference_at(&self, t: f64) -> Reference {
        let mut cur = &self.references[0];
        for r in &self.references {
            if r.t <= t {
                cur = r;
            }
        }
        Reference::new(cur.r, cur.phi_deg.to_radians())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_limits_rules_state_the_limits_numbers() {
        assert!(STEPS_RULE.contains(&format!(" {MAX_CONTROLLER_STEPS} ")));
        assert!(PLANT_STEPS_RULE.contains(&format!(" {MAX_PLANT_STEPS} ")));
    }

    #[test]
    fn a_flight_size_is_a_value_or_a_typed_error_for_any_input() {
        let ok = flight_size(60.0, 1e-3, 1e-3).unwrap();
        assert_eq!(
            ok,
            FlightSize {
                samples: 60_001,
                plant_steps: 60_000
            }
        );
        let at_limit = MAX_CONTROLLER_STEPS as f64 * 1e-3;
        assert_eq!(
            flight_size(at_limit, 1e-3, 1e-3).unwrap().samples,
            MAX_CONTROLLER_STEPS + 1
        );
        assert!(flight_size(at_limit + 1e-3, 1e-3, 1e-3).is_err());
        let field = |d: f64, e: f64, p: f64| flight_size(d, e, p).unwrap_err().field().to_owned();
        for d in [1e5, 1e9, 1e15, f64::MAX, f64::INFINITY, f64::NAN, -1.0, 0.0] {
            assert_eq!(field(d, 1e-3, 1e-3), "duration_s", "{d}");
        }
        for e in [
            1e-6,
            1e-300,
            f64::MIN_POSITIVE,
            0.0,
            -1e-3,
            f64::NAN,
            f64::INFINITY,
        ] {
            assert_eq!(field(60.0, e, 1e-3), "erg.erg_step", "{e}");
        }
        // a fine plant step under a coarse controller step: the plant steps' limit
        assert_eq!(field(60.0, 0.1, 1e-9), "sim.plant_step_s");
        assert_eq!(field(60.0, 0.1, f64::NAN), "sim.plant_step_s");
        // long at any step: the duration is named
        assert_eq!(field(2e5, 0.1, 1e-3), "duration_s");
        let e = flight_size(1e15, 1e-3, 1e-3).unwrap_err().to_string();
        assert_eq!(e.lines().count(), 1);
        assert!(
            e.contains("`duration_s` = 1000000000000000") && e.contains("1000000 controller steps"),
            "{e}"
        );
    }

    #[test]
    fn a_scenario_too_long_or_too_finely_stepped_is_refused_when_read() {
        let text = include_str!("../scenarios/paper.toml");
        let long = text.replace("duration_s = 60.0", "duration_s = 1e15");
        assert_ne!(long, text);
        let e = Scenario::from_toml(&long).unwrap_err();
        assert_eq!(e.field(), "duration_s");
        let fine =
            text.replace("erg_step = 0.001", "erg_step = 1e-6") + "\n[sim]\nplant_step_s = 1e-6\n";
        let e = Scenario::from_toml(&fine).unwrap_err();
        assert_eq!(e.field(), "erg.erg_step", "{e}");
    }
}
