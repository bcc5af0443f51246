//! Disturbances and imperfections as scenario data (SPEC section 11-12): the
//! scenario sections `[wind]`, `[sensing]`, `[mismatch]` and `[[faults]]`. Each
//! defaults to none; they are plain data with their validation. Their physics lives
//! in the harness (`harness/src/disturbance/`): the wind and the mismatch and faults
//! act in the plant, the sensing between the plant and the controller, never inside
//! the core's controller.
//!
//! # Example
//! ```
//! use uav_erg::disturbance::SensingSpec;
//! let exact = SensingSpec::default();
//! assert!(exact.is_exact() && exact.validate().is_ok());
//! let bad = SensingSpec { sigma_v: -1.0, ..exact };
//! assert!(bad.validate().unwrap_err().to_string().contains("sensing.sigma_v"));
//! ```

use crate::error::ParamError;
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use serde::{Deserialize, Serialize};

/// Number of rotors of the quadrotor plant (faults name rotors 1..=ROTORS, PX4 quad-X).
pub const ROTORS: usize = 4;

/// `[wind]`: a constant wind plus optional Dryden turbulence (MIL-F-8785C).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindSpec {
    /// Mean wind velocity in the world frame (z down) [m/s].
    #[serde(default)]
    pub mean: [f64; 3],
    /// Dryden turbulence on top of the mean (none if absent).
    #[serde(default)]
    pub turbulence: Option<DrydenSpec>,
    /// Seed of the turbulence's white noise.
    #[serde(default = "default_seed")]
    pub seed: u64,
}

/// Dryden turbulence: intensities and scale lengths of the longitudinal (u, along the
/// mean wind's horizontal direction, or world x if there is none), lateral (v,
/// horizontal, perpendicular to u) and vertical (w, world z) components.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DrydenSpec {
    /// sigma_u, sigma_v, sigma_w [m/s] (>= 0).
    pub sigma: [f64; 3],
    /// L_u, L_v, L_w \[m\] (> 0).
    pub length: [f64; 3],
    /// The speed V at which the frozen turbulence field is carried past the vehicle
    /// [m/s] (Taylor's hypothesis); default: |mean wind|, at least 1 m/s.
    #[serde(default)]
    pub airspeed: Option<f64>,
}

/// `[sensing]`: Gaussian noise on the measured state and a transport delay.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SensingSpec {
    /// Standard deviation of the position noise, per axis \[m\].
    #[serde(default)]
    pub sigma_p: f64,
    /// Standard deviation of the velocity noise, per axis [m/s].
    #[serde(default)]
    pub sigma_v: f64,
    /// Standard deviation of the attitude noise, per axis of a small body rotation \[deg\].
    #[serde(default)]
    pub sigma_attitude_deg: f64,
    /// Standard deviation of the angular-rate noise, per axis [rad/s].
    #[serde(default)]
    pub sigma_omega: f64,
    /// Transport delay in whole controller samples (erg.erg_step each).
    #[serde(default)]
    pub delay_samples: u32,
    /// Seed of the noise.
    #[serde(default = "default_seed")]
    pub seed: u64,
}

/// `[mismatch]`: the plant's parameters scaled by these factors; the controller keeps
/// the nominal values of `[vehicle]` and `[rotors]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MismatchSpec {
    /// Plant mass = mass x m.
    #[serde(default = "one")]
    pub mass: f64,
    /// Plant inertia = inertia x J.
    #[serde(default = "one")]
    pub inertia: f64,
    /// Plant rotor arm length = arm_length x nominal (quadrotor plant only).
    #[serde(default = "one")]
    pub arm_length: f64,
    /// Plant thrust coefficient = k_f x nominal (quadrotor plant only).
    #[serde(default = "one")]
    pub k_f: f64,
}

impl Default for MismatchSpec {
    fn default() -> Self {
        MismatchSpec {
            mass: 1.0,
            inertia: 1.0,
            arm_length: 1.0,
            k_f: 1.0,
        }
    }
}

impl MismatchSpec {
    /// All factors 1 (no mismatch).
    pub fn is_none(&self) -> bool {
        *self == MismatchSpec::default()
    }
}

/// One `[[faults]]` entry: rotor `rotor`'s efficiency (thrust and reaction torque)
/// drops to `efficiency` at time `t` (linearly from 1 over `ramp_s` when that is > 0).
/// `reported`: the flight controller is told the true efficiency from `t` on (a
/// reported failure, PX4's failure injection with a report); silent otherwise (the
/// default: only an online health estimate can find it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// Rotor number, 1..=4 (PX4 quad-X numbering).
    pub rotor: usize,
    /// The fraction of its nominal thrust the rotor delivers from `t` on, in [0, 1].
    pub efficiency: f64,
    /// Time of the fault \[s\] (>= 0).
    #[serde(default)]
    pub t: f64,
    /// Duration of a linear degradation from 1 to `efficiency` starting at `t` \[s\]
    /// (0: a step).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub ramp_s: f64,
    /// The controller is told the rotor's true efficiency.
    #[serde(default, skip_serializing_if = "is_false")]
    pub reported: bool,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

fn is_false(b: &bool) -> bool {
    !*b
}

impl FaultSpec {
    /// A silent step fault.
    pub fn step(rotor: usize, efficiency: f64, t: f64) -> Self {
        FaultSpec {
            rotor,
            efficiency,
            t,
            ramp_s: 0.0,
            reported: false,
        }
    }

    /// The efficiency this fault gives its rotor at time t (1 before `t`).
    pub fn efficiency_at(&self, t: f64) -> f64 {
        if t < self.t {
            1.0
        } else if self.ramp_s > 0.0 && t < self.t + self.ramp_s {
            1.0 + (self.efficiency - 1.0) * ((t - self.t) / self.ramp_s)
        } else {
            self.efficiency
        }
    }
}

fn default_seed() -> u64 {
    1
}

fn one() -> f64 {
    1.0
}

fn finite(field: String, x: f64) -> Result<(), ParamError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(ParamError::invalid(field, x, "must be finite"))
    }
}

fn non_negative(field: String, x: f64) -> Result<(), ParamError> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(ParamError::invalid(field, x, "must be finite and >= 0"))
    }
}

fn positive(field: String, x: f64) -> Result<(), ParamError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(ParamError::invalid(field, x, "must be finite and > 0"))
    }
}

const AXES: [&str; 3] = ["x", "y", "z"];
const UVW: [&str; 3] = ["u", "v", "w"];

impl WindSpec {
    pub fn validate(&self) -> Result<(), ParamError> {
        for (k, x) in self.mean.iter().enumerate() {
            finite(format!("wind.mean[{}] ({})", k, AXES[k]), *x)?;
        }
        if let Some(t) = &self.turbulence {
            for (k, axis) in UVW.iter().enumerate() {
                non_negative(
                    format!("wind.turbulence.sigma[{k}] (sigma_{axis})"),
                    t.sigma[k],
                )?;
                positive(
                    format!("wind.turbulence.length[{k}] (L_{axis})"),
                    t.length[k],
                )?;
            }
            if let Some(v) = t.airspeed {
                positive("wind.turbulence.airspeed".into(), v)?;
            }
        }
        Ok(())
    }
}

impl SensingSpec {
    pub fn validate(&self) -> Result<(), ParamError> {
        non_negative("sensing.sigma_p".into(), self.sigma_p)?;
        non_negative("sensing.sigma_v".into(), self.sigma_v)?;
        non_negative("sensing.sigma_attitude_deg".into(), self.sigma_attitude_deg)?;
        non_negative("sensing.sigma_omega".into(), self.sigma_omega)?;
        if self.sigma_attitude_deg > 30.0 {
            return Err(ParamError::invalid(
                "sensing.sigma_attitude_deg",
                self.sigma_attitude_deg,
                "must be at most 30 deg (a small-rotation noise model)",
            ));
        }
        if self.delay_samples > 10_000 {
            return Err(ParamError::invalid(
                "sensing.delay_samples",
                self.delay_samples,
                "must be at most 10000 samples",
            ));
        }
        Ok(())
    }

    /// Whether the sensing is exact (no noise, no delay).
    pub fn is_exact(&self) -> bool {
        self.sigma_p == 0.0
            && self.sigma_v == 0.0
            && self.sigma_attitude_deg == 0.0
            && self.sigma_omega == 0.0
            && self.delay_samples == 0
    }
}

impl MismatchSpec {
    pub fn validate(&self) -> Result<(), ParamError> {
        for (name, x) in [
            ("mismatch.mass", self.mass),
            ("mismatch.inertia", self.inertia),
            ("mismatch.arm_length", self.arm_length),
            ("mismatch.k_f", self.k_f),
        ] {
            positive(name.into(), x)?;
            if !(0.1..=10.0).contains(&x) {
                return Err(ParamError::invalid(
                    name,
                    x,
                    "a mismatch factor must lie in [0.1, 10]",
                ));
            }
        }
        Ok(())
    }
}

impl FaultSpec {
    pub fn validate(&self, i: usize) -> Result<(), ParamError> {
        if !(1..=ROTORS).contains(&self.rotor) {
            return Err(ParamError::invalid(
                format!("faults[{i}].rotor"),
                self.rotor,
                "rotors are numbered 1 to 4 (PX4 quad-X)",
            ));
        }
        if !(self.efficiency.is_finite() && (0.0..=1.0).contains(&self.efficiency)) {
            return Err(ParamError::invalid(
                format!("faults[{i}].efficiency"),
                self.efficiency,
                "must lie in [0, 1]",
            ));
        }
        non_negative(format!("faults[{i}].t"), self.t)?;
        non_negative(format!("faults[{i}].ramp_s"), self.ramp_s)
    }
}

/// Validate all four sections (called by the scenario's check).
pub fn validate(
    wind: &Option<WindSpec>,
    sensing: &SensingSpec,
    mismatch: &MismatchSpec,
    faults: &[FaultSpec],
) -> Result<(), ParamError> {
    if let Some(w) = wind {
        w.validate()?;
    }
    sensing.validate()?;
    mismatch.validate()?;
    for (i, f) in faults.iter().enumerate() {
        f.validate(i)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_no_disturbance() {
        assert!(SensingSpec::default().is_exact());
        assert!(MismatchSpec::default().is_none());
        assert!(validate(
            &None,
            &SensingSpec::default(),
            &MismatchSpec::default(),
            &[]
        )
        .is_ok());
    }

    #[test]
    fn bad_values_name_field_value_and_rule() {
        let f = FaultSpec::step(5, 0.7, 1.0);
        let e = f.validate(0).unwrap_err().to_string();
        assert!(e.contains("faults[0].rotor") && e.contains("= 5") && e.contains("1 to 4"));
        let s = SensingSpec {
            sigma_v: -0.1,
            ..Default::default()
        };
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("sensing.sigma_v") && e.contains("-0.1") && e.contains(">= 0"));
        let w = WindSpec {
            mean: [1.0, 0.0, 0.0],
            turbulence: Some(DrydenSpec {
                sigma: [1.0, 1.0, 1.0],
                length: [10.0, 0.0, 5.0],
                airspeed: None,
            }),
            seed: 1,
        };
        let e = w.validate().unwrap_err().to_string();
        assert!(e.contains("L_v") && e.contains("> 0"), "{e}");
        let m = MismatchSpec {
            mass: 0.0,
            ..Default::default()
        };
        assert!(m
            .validate()
            .unwrap_err()
            .to_string()
            .contains("mismatch.mass"));
    }
}
