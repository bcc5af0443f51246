//! Control allocation: (T, tau) = A f with f the four rotor thrusts (SPEC section 12),
//! and the mixer f = A^-1 (T, tau) with a priority for demands the rotors cannot meet.
//!
//! A's columns are rotor i's contribution: thrust 1, torque r_i x (-e3) (the thrust acts
//! along -b3 at r_i: tau_x = -y_i f_i, tau_y = x_i f_i) and the reaction s_i k_m/k_f
//! about b3 (RotorPy's `f_to_TM`, PX4's `computeEffectivenessMatrix`, in FRD).
//!
//! The allocation itself is the core's [`uav_erg::allocation::Allocator`] (the flight
//! controller's, so that the FMU can use it too); this module builds it from the rotor
//! table and the scenario's `[rotors]`. With healthy rotors its priority
//! [`MixerPriority::YawLast`] is PX4's `ControlAllocationSequentialDesaturation` with
//! air-mode off, in rotor thrust (N) instead of normalized thrust:
//! 1. thrust + roll/pitch mixed; if a rotor leaves [f_min, f_max], slide along the
//!    thrust column, downwards only (thrust is never raised to unsaturate);
//! 2. then slide along the roll column, then the pitch column (attitude reduced only if
//!    thrust could not make room, e.g. at low thrust);
//! 3. yaw added, and slid back along the yaw column, with 15 % headroom above f_max
//!    (PX4's "allow some yaw response at maximum thrust");
//! 4. thrust reduced again if that headroom was used; finally each rotor clipped.
//!
//! Each slide is PX4's `desaturateActuators`: the gain k_min + k_max that brings the
//! worst rotors to their limits, then half the remaining gain once more. When no rotor
//! leaves its range every gain is 0 and f = A^-1 (T, tau) exactly. With degraded rotors
//! (a health estimate eta < 1, [`Mixer::allocate_with_health`]) see the core module.

use super::params::Rotors;
use crate::error::HarnessError;
use nalgebra::{Matrix4, Vector3, Vector4};
pub use uav_erg::allocation::Allocation;
use uav_erg::allocation::Allocator;
use uav_erg::rotors::MixerPriority;

/// The allocation matrix, its inverse and the thrust limits.
#[derive(Debug, Clone, PartialEq)]
pub struct Mixer {
    /// (T, tau_x, tau_y, tau_z) = a f.
    pub a: Matrix4<f64>,
    pub a_inv: Matrix4<f64>,
    pub f_min: f64,
    pub f_max: f64,
    pub priority: MixerPriority,
    /// The core allocation (the same matrices and limits).
    pub allocator: Allocator,
}

impl Mixer {
    pub fn new(rotors: &Rotors) -> Result<Mixer, HarnessError> {
        let r = rotors.r.map(|r| [r.x, r.y]);
        let allocator = Allocator::new(
            &r,
            &rotors.spin,
            rotors.k_f,
            rotors.k_m,
            rotors.f_min(),
            rotors.f_max(),
            rotors.priority,
        )?;
        Ok(Mixer {
            a: allocator.a,
            a_inv: allocator.a_inv,
            f_min: allocator.f_min,
            f_max: allocator.f_max,
            priority: allocator.priority,
            allocator,
        })
    }

    /// The wrench A f of rotor thrusts f.
    pub fn wrench(&self, f: &[f64; 4]) -> Vector4<f64> {
        self.a * Vector4::from(*f)
    }

    /// Rotor thrusts for the demanded thrust and torque (healthy rotors).
    pub fn allocate(&self, thrust: f64, torque: &Vector3<f64>) -> Allocation {
        self.allocator.allocate(thrust, torque, &[1.0; 4])
    }

    /// Rotor thrust commands when rotor i delivers the fraction eta_i of its command.
    pub fn allocate_with_health(
        &self,
        thrust: f64,
        torque: &Vector3<f64>,
        eta: &[f64; 4],
    ) -> Allocation {
        self.allocator.allocate(thrust, torque, eta)
    }
}
