//! The scenario's `[rotors]` section (SPEC section 12): the motor-level data of a
//! quadrotor in PX4's quad-X layout, the rotor table [`QUAD_X`], and the rotor physics
//! every plant that flies them shares:
//! - [`RotorsSpec`]: the section as given, checked; [`Rotors`]: resolved into vectors;
//! - [`motor`]: the first-order motor lag, integrated exactly over a physics step;
//! - [`aero`]: the rotor forces, reaction torques, rotor (H-force) and parasitic drag;
//! - [`body`]: the ideal rigid body (eq. 2) driven by the allocation, the motors and the
//!   aerodynamics: the plant model the certificate's flights fly when the design
//!   declares rotors (`Params::rotors`, `design::certify`);
//! - [`capacity`]: what the rotors can produce, against the limits the ERG enforces.
//!
//! The allocation is [`crate::allocation`] ([`RotorsSpec::allocator`]); the harness's
//! quadrotor plant (`harness/src/quad/`) is the rapier body driven by the same [`motor`]
//! and [`aero`].
//!
//! RotorPy's `Multirotor` parameter names are given beside each field.
//!
//! # Example
//! ```
//! use uav_erg::rotors::{MixerPriority, RotorsSpec};
//! let r = RotorsSpec {
//!     arm_m: 0.17, k_f: 5.57e-6, k_m: 1.36e-7, w_min: 0.0, w_max: 1500.0, tau_m: 0.005,
//!     k_d: 0.0, c_d: [0.0; 3], spin: None, priority: MixerPriority::default(),
//! };
//! assert!(r.check().is_ok());
//! let e = RotorsSpec { w_max: -1.0, ..r }.check().unwrap_err();
//! assert_eq!(e.field(), "rotors.w_max");
//! ```

pub mod aero;
pub mod body;
pub mod capacity;
pub mod motor;

use crate::allocation::Allocator;
pub use crate::allocation::MixerPriority;
use crate::error::ParamError;
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// One row of the rotor table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorGeometry {
    /// PX4's motor number.
    pub number: u8,
    pub name: &'static str,
    /// Unit vector from the centre of mass to the hub, FRD body frame.
    pub dir: [f64; 3],
    /// Spin sense: +1 counter-clockwise seen from above (reaction torque +k_m w^2 about
    /// +b3, i.e. yaw to the right in FRD), -1 clockwise.
    pub spin: i32,
}

const H: f64 = core::f64::consts::FRAC_1_SQRT_2;

/// PX4's quad-X (FRD): 1 front-right and 2 rear-left spin counter-clockwise seen from
/// above, 3 front-left and 4 rear-right clockwise. The only rotor table in the code
/// (the harness's plant and mixer and the controller FMU's allocation read it).
pub const QUAD_X: [RotorGeometry; 4] = [
    RotorGeometry {
        number: 1,
        name: "front-right",
        dir: [H, H, 0.0],
        spin: 1,
    },
    RotorGeometry {
        number: 2,
        name: "rear-left",
        dir: [-H, -H, 0.0],
        spin: 1,
    },
    RotorGeometry {
        number: 3,
        name: "front-left",
        dir: [H, -H, 0.0],
        spin: -1,
    },
    RotorGeometry {
        number: 4,
        name: "rear-right",
        dir: [-H, H, 0.0],
        spin: -1,
    },
];

/// `[rotors]`: four rotors on an X frame (FRD body, PX4 numbering; the table of
/// positions and spin senses is [`QUAD_X`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotorsSpec {
    /// Distance from the centre of mass to each rotor hub \[m\] (RotorPy: `|rotor_pos[i]|`).
    pub arm_m: f64,
    /// Thrust coefficient k_f, f_i = k_f w_i^2 [N/(rad/s)^2] (RotorPy: k_eta).
    pub k_f: f64,
    /// Yaw-moment coefficient k_m, |reaction torque| = k_m w_i^2 [N m/(rad/s)^2] (RotorPy: k_m).
    pub k_m: f64,
    /// Lowest rotor speed [rad/s] (RotorPy: rotor_speed_min).
    pub w_min: f64,
    /// Highest rotor speed [rad/s] (RotorPy: rotor_speed_max).
    pub w_max: f64,
    /// Motor time constant \[s\], w' = (w_cmd - w) / tau_m; 0 = ideal motors (RotorPy: tau_m).
    pub tau_m: f64,
    /// Rotor drag (H-force) coefficient: -k_d w_i times the airspeed in the rotor plane
    /// [N/(rad/s * m/s)] (RotorPy: k_d, with k_z = 0).
    #[serde(default)]
    pub k_d: f64,
    /// Parasitic drag of the frame per body axis, -c_D |v| v [N/(m/s)^2] (RotorPy: c_Dx, c_Dy, c_Dz).
    #[serde(default)]
    pub c_d: [f64; 3],
    /// Spin senses s_i (+1 counter-clockwise seen from above, -1 clockwise) of rotors
    /// 1..4; default PX4 quad-X: [1, 1, -1, -1] (RotorPy: -rotor_directions, frames mapped).
    #[serde(default)]
    pub spin: Option<[i32; 4]>,
    /// What gives way when a rotor would leave [w_min, w_max].
    #[serde(default)]
    pub priority: MixerPriority,
}

impl RotorsSpec {
    /// The hub positions (x_i, y_i) in the FRD body frame \[m\]: `arm_m` times
    /// [`QUAD_X`]'s directions.
    pub fn hubs(&self) -> [[f64; 2]; 4] {
        QUAD_X.map(|g| [self.arm_m * g.dir[0], self.arm_m * g.dir[1]])
    }

    /// The spin senses s_i: `spin`, or [`QUAD_X`]'s.
    pub fn spin_senses(&self) -> [f64; 4] {
        self.spin.unwrap_or(QUAD_X.map(|g| g.spin)).map(f64::from)
    }

    /// The health-aware allocation of these rotors (checked first): forces in
    /// [k_f w_min^2, k_f w_max^2].
    pub fn allocator(&self) -> Result<Allocator, ParamError> {
        self.check()?;
        Allocator::new(
            &self.hubs(),
            &self.spin_senses(),
            self.k_f,
            self.k_m,
            self.k_f * self.w_min * self.w_min,
            self.k_f * self.w_max * self.w_max,
            self.priority,
        )
    }

    /// Check every value (field, value and rule on failure).
    pub fn check(&self) -> Result<(), ParamError> {
        let pos = |f: &str, x: f64| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(ParamError::invalid(f, x, "must be finite and > 0"))
            }
        };
        let nonneg = |f: &str, x: f64| {
            if x.is_finite() && x >= 0.0 {
                Ok(())
            } else {
                Err(ParamError::invalid(f, x, "must be finite and >= 0"))
            }
        };
        pos("rotors.arm_m", self.arm_m)?;
        pos("rotors.k_f", self.k_f)?;
        pos("rotors.k_m", self.k_m)?;
        nonneg("rotors.w_min", self.w_min)?;
        if !(self.w_max.is_finite() && self.w_max > self.w_min) {
            return Err(ParamError::invalid(
                "rotors.w_max",
                format!("{} (w_min = {})", self.w_max, self.w_min),
                "must be finite and > rotors.w_min",
            ));
        }
        nonneg("rotors.tau_m", self.tau_m)?;
        nonneg("rotors.k_d", self.k_d)?;
        for (k, c) in self.c_d.iter().enumerate() {
            nonneg(&format!("rotors.c_d[{k}]"), *c)?;
        }
        if let Some(s) = self.spin {
            if s.iter().any(|x| x.abs() != 1) || s.iter().sum::<i32>() != 0 {
                return Err(ParamError::invalid(
                    "rotors.spin",
                    format!("{s:?}"),
                    "each must be +1 or -1, two of each",
                ));
            }
        }
        Ok(())
    }
}

/// The `[rotors]` data as the physics uses it (body-frame vectors).
#[derive(Debug, Clone, PartialEq)]
pub struct Rotors {
    /// Hub positions r_i, body frame \[m\].
    pub r: [Vector3<f64>; 4],
    /// Spin senses s_i (+-1).
    pub spin: [f64; 4],
    pub k_f: f64,
    pub k_m: f64,
    pub w_min: f64,
    pub w_max: f64,
    pub tau_m: f64,
    pub k_d: f64,
    pub c_d: Vector3<f64>,
    pub priority: MixerPriority,
}

impl Rotors {
    /// From a spec, checked first.
    pub fn from_spec(spec: &RotorsSpec) -> Result<Rotors, ParamError> {
        spec.check()?;
        let spin = spec.spin.unwrap_or(QUAD_X.map(|g| g.spin));
        Ok(Rotors {
            r: QUAD_X.map(|g| spec.arm_m * Vector3::from(g.dir)),
            spin: spin.map(f64::from),
            k_f: spec.k_f,
            k_m: spec.k_m,
            w_min: spec.w_min,
            w_max: spec.w_max,
            tau_m: spec.tau_m,
            k_d: spec.k_d,
            c_d: Vector3::from(spec.c_d),
            priority: spec.priority,
        })
    }

    /// Lowest and highest rotor thrust \[N\].
    pub fn f_min(&self) -> f64 {
        self.k_f * self.w_min * self.w_min
    }

    pub fn f_max(&self) -> f64 {
        self.k_f * self.w_max * self.w_max
    }

    /// The rotor speed that gives thrust f (f clamped at 0).
    pub fn speed_of(&self, f: f64) -> f64 {
        (f.max(0.0) / self.k_f).sqrt()
    }

    /// Speed of every rotor in hover at mass m, gravity g, or a typed error if the
    /// rotors cannot hover the vehicle.
    pub fn hover_speed(&self, m: f64, g: f64) -> Result<f64, ParamError> {
        let w = self.speed_of(m * g / 4.0);
        if !(self.w_min..=self.w_max).contains(&w) {
            return Err(ParamError::invalid(
                "rotors.w_max",
                format!("{} (hover needs {w:.3} rad/s per rotor)", self.w_max),
                "the rotors must hover the vehicle: w_min <= sqrt(m g / (4 k_f)) <= w_max",
            ));
        }
        Ok(w)
    }
}
