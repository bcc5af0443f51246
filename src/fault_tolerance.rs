//! Fault tolerance options of the flight controller (issue 20, SPEC section 16): the
//! scenario's `[fault_tolerance]` section and the attitude loop's integral action.
//!
//! - `health_estimation = true`: the controller runs [`crate::health::HealthEstimator`]
//!   on what it measures (the sensed state) and on the rotor forces it commanded, and
//!   the allocation ([`crate::allocation`]) uses the *handled* health (the estimate of
//!   the rotors whose fault was detected); a fault with `reported = true` gives the
//!   controller the true efficiency from its time on instead.
//! - `integral = { hi, tau_max }`: integral action in the attitude loop (below).
//! - `health_memory_s`, `health_confirm_s`: the estimator's forgetting time and detection
//!   confirmation (defaults: [`crate::health::HealthConfig`]'s 0.25 s and 0.1 s; shorter
//!   detects sooner and is noisier);
//! - `adaptive_limits = true`: the ERG's T_max and tau_max follow the authority the
//!   handled health leaves (designs precomputed for a grid of health levels, the harness's
//!   `fault_tolerant` module).
//! - `yaw_detour_s`: with a degraded rotor the harness's fault-tolerant controller limits
//!   the yaw reference to the yaw torque the rotors have left, and turns the yaw the long
//!   way round to phi when the short way stalls this long (default 1 s; 0: never).
//!
//! Every option defaults to off, and off is the controller without this module, bit for
//! bit.
//!
//! # Integral action
//!
//! tau = -hp q~_I - hd omega - hi z, z' = q~_I (forward Euler per controller sample,
//! the sample's torque uses z before the update: no direct feed-through), with
//! anti-windup:
//! - clamp: |hi z| <= `tau_max` (z projected back onto that ball);
//! - conditional integration: z is not updated on a sample after which the allocation
//!   saturated (the rotors did not deliver the demand: integrating then winds up).
//!
//! Per axis, with q~_I ~ alpha/2, the loop becomes L(s) = (hd s + hp/2 + hi/(2 s))
//! e^{-s T_d} / (J s^2 (tau_m s + 1)): a zero at about hi/hp, which costs the phase
//! margin about atan(hi / (hp w_c)) at the crossover w_c ([`phase_cost_deg`]).
//!
//! What it does to the guarantees: the paper's inner-loop Lyapunov function V_In
//! (eq. 15) and its decrease (App. A) are for the PD law; the integral torque is an extra
//! input of norm up to `tau_max` that the argument does not contain, and the torque bound
//! |tau| <= Gamma_tau behind the ERG's tau margin no longer bounds the commanded torque
//! (it bounds the PD part). With the integral on, the torque and attitude rows of the
//! guarantee table are therefore not "proved" (see `design::certificate`).

#[cfg(not(feature = "std"))]
use crate::nostd::*;
use nalgebra::{Quaternion, Vector3};
use serde::{Deserialize, Serialize};

/// `integral = { hi, tau_max }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegralSpec {
    /// Integral gain hi [N m / s per unit of q~_I].
    pub hi: f64,
    /// Bound on the integral torque |hi z| [N m] (anti-windup clamp).
    pub tau_max: f64,
}

/// The scenario's `[fault_tolerance]` section (default: everything off).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultToleranceSpec {
    /// Online rotor-health estimate feeding the allocation.
    #[serde(default)]
    pub health_estimation: bool,
    /// Integral action in the attitude loop.
    #[serde(default)]
    pub integral: Option<IntegralSpec>,
    /// ERG limits that follow the authority the handled health leaves.
    #[serde(default)]
    pub adaptive_limits: bool,
    /// The estimator's forgetting time T_f \[s\] (default: `HealthConfig`'s, 0.25 s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub health_memory_s: Option<f64>,
    /// How long the relative health must stay below the band before a detection \[s\]
    /// (default: `HealthConfig`'s, 0.1 s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub health_confirm_s: Option<f64>,
    /// Seconds of the yaw reference coming no closer to phi, held back by the degraded
    /// rotors' yaw authority, before the yaw turns the long way round (the harness's
    /// `fault_tolerant::YAW_DETOUR_S` by default, 1 s; 0: never).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw_detour_s: Option<f64>,
}

impl FaultToleranceSpec {
    /// Every option off (the controller without this module).
    pub fn is_off(&self) -> bool {
        !self.health_estimation && self.integral.is_none() && !self.adaptive_limits
    }

    pub fn validate(&self) -> Result<(), crate::ParamError> {
        for (field, x) in [
            ("fault_tolerance.health_memory_s", self.health_memory_s),
            ("fault_tolerance.health_confirm_s", self.health_confirm_s),
        ] {
            if let Some(x) = x.filter(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(crate::ParamError::invalid(
                    field,
                    x,
                    "must be finite and > 0 [s]",
                ));
            }
        }
        if let Some(x) = self.yaw_detour_s.filter(|x| !(x.is_finite() && *x >= 0.0)) {
            return Err(crate::ParamError::invalid(
                "fault_tolerance.yaw_detour_s",
                x,
                "must be finite and >= 0 [s] (0: never)",
            ));
        }
        if let Some(i) = &self.integral {
            for (field, x) in [
                ("fault_tolerance.integral.hi", i.hi),
                ("fault_tolerance.integral.tau_max", i.tau_max),
            ] {
                if !(x.is_finite() && x > 0.0) {
                    return Err(crate::ParamError::invalid(
                        field,
                        x,
                        "must be finite and > 0",
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The attitude loop's integral state (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeIntegral {
    pub spec: IntegralSpec,
    z: Vector3<f64>,
}

impl AttitudeIntegral {
    pub fn new(spec: IntegralSpec) -> Self {
        AttitudeIntegral {
            spec,
            z: Vector3::zeros(),
        }
    }

    /// The integral torque -hi z of this sample.
    pub fn torque(&self) -> Vector3<f64> {
        -self.spec.hi * self.z
    }

    /// The integral torque of this sample, then z advanced by dt q~_I unless `frozen`
    /// (the last allocation saturated), clamped to |hi z| <= tau_max.
    pub fn step(&mut self, q_err: &Quaternion<f64>, dt: f64, frozen: bool) -> Vector3<f64> {
        let tau = self.torque();
        if !frozen && dt.is_finite() && dt > 0.0 {
            let qi = q_err.imag();
            if qi.x.is_finite() && qi.y.is_finite() && qi.z.is_finite() {
                self.z += dt * qi;
                let n = self.spec.hi * self.z.norm();
                if n > self.spec.tau_max {
                    self.z *= self.spec.tau_max / n;
                }
            }
        }
        tau
    }
}

/// The phase the integral's zero costs at crossover w_c (hp, hi of the module doc)
/// \[deg\]: the argument of (hd s + hp/2 + hi/(2 s)) against (hd s + hp/2) at s = j w_c.
pub fn phase_cost_deg(hp: f64, hd: f64, hi: f64, w_c: f64) -> f64 {
    let with = (hd * w_c - 0.5 * hi / w_c).atan2(0.5 * hp);
    let without = (hd * w_c).atan2(0.5 * hp);
    (without - with).to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_integral_clamps_and_freezes() {
        let mut i = AttitudeIntegral::new(IntegralSpec {
            hi: 2.0,
            tau_max: 0.05,
        });
        let q = Quaternion::new(0.99, 0.1, 0.0, 0.0);
        assert_eq!(i.step(&q, 0.01, false), Vector3::zeros());
        assert!((i.torque().x + 2.0 * 0.001).abs() < 1e-15);
        for _ in 0..1000 {
            i.step(&q, 0.01, false);
        }
        assert!((i.torque().norm() - 0.05).abs() < 1e-12, "clamped");
        let before = i.torque();
        i.step(&Quaternion::new(0.99, -0.1, 0.0, 0.0), 0.01, true);
        assert_eq!(i.torque(), before, "frozen");
    }

    #[test]
    fn the_phase_cost_is_the_zero_s() {
        // hi/hp = w_c / 5: about atan(1/5)
        let c = phase_cost_deg(1.0, 0.0, 3.0, 15.0);
        assert!(
            (c - (3.0f64 / 15.0).atan().to_degrees()).abs() < 1e-9,
            "{c}"
        );
    }
}
