//! The motor-level quadrotor (SPEC section 12): `--plant quadrotor`.
//!
//! One rapier3d-f64 body (the same world as [`crate::rapier_plant`]) driven by four
//! rotors in PX4's quad-X layout:
//! - [`params`]: the rotor table (position, spin sense; it exists once) and the
//!   scenario's `[rotors]` resolved into vectors;
//! - [`mixer`]: the allocation matrix A, (T, tau) = A f, its inverse, and the priority
//!   that decides when a rotor would leave [w_min, w_max];
//! - [`motor`], [`aero`]: the core's (`uav_erg::rotors`): the first-order motor lag and
//!   the rotor forces, reaction torques, rotor (H-force) and parasitic drag, as RotorPy's
//!   `Multirotor.compute_body_wrench` (the certificate's rotor model flies the same);
//! - [`plant`]: the rapier body with each rotor's force applied at its hub;
//! - [`analysis`]: the design report's allocation check and inner-loop phase margins.
//!
//! RotorPy is z-up/FLU; this project is z-down/FRD: the two are mapped by a rotation of
//! pi about x (x stays, y and z change sign), see `scripts/quad_rotorpy_check.py`.

pub mod analysis;
pub mod mixer;
pub mod params;
pub use uav_erg::rotors::{aero, motor};
pub mod plant;

pub use plant::QuadrotorPlant;
