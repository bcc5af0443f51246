//! # uav-erg
//!
//! Constrained flight control for multirotors after Tartaglione, Nicotra, Naldi and
//! Garone, "A constrained control framework for unmanned aerial vehicles based on
//! Explicit Reference Governor". Equation numbers in comments are the paper's; the
//! checked forms and errata (E1..E9) are those of `SPEC.md`.
//!
//! Layers, as the paper's GNC scheme:
//! - [`allocation`] and [`health`]: the rotor forces for (T, tau) at the rotors' health,
//!   and the online estimate of that health;
//! - [`control`]: the cascade controller of Problem 1 (eq. 10-15, App. A);
//! - [`design`]: the offline design (epsilon, Delta-alpha, chi_Out, eta, phi_In,
//!   Gamma_tau, P_W, P_T, Gamma_T) and the theory report;
//! - [`erg`]: the Explicit Reference Governor of Problem 2 (eq. 29-55);
//! - [`model`]: the VTOL model of eq. 2 and the ideal RK4 plant;
//! - [`sim`]: a closed loop over any [`model::Plant`], allocation-free per sample.
//!
//! The per-sample path ([`erg::Governor::step`]) borrows an immutable
//! [`design::Design`] and allocates nothing.
//!
//! ```
//! use uav_erg::{design::Design, erg::Governor, model::State, params::Params};
//! let params = Params::paper();
//! let design = Design::new(&params).unwrap();
//! let x = State::at_rest(nalgebra::Vector3::zeros(), 0.0);
//! let mut gov = Governor::new(&design, &x, None).unwrap();
//! let out = gov.step(&design, &x, &uav_erg::erg::Reference::new([0.0, 80.0, 0.0], std::f64::consts::PI));
//! assert!(out.thrust > 0.0);
//! ```

#![cfg_attr(not(feature = "std"), no_std)]

// Without std: `alloc` for the design's walls and spheres (the per-sample step allocates
// nothing), and `std::` paths (`std::f64::consts`, `std::fmt`) served by `core`.
extern crate alloc;
#[cfg(not(feature = "std"))]
extern crate core as std;

#[cfg(not(feature = "std"))]
mod nostd;

pub mod allocation;
pub mod control;
pub mod design;
pub mod disturbance;
pub mod erg;
pub mod error;
pub mod fault_tolerance;
pub mod health;
pub mod model;
pub mod observer;
pub mod params;
pub mod rng;
pub mod rotors;
#[cfg(feature = "std")]
pub mod scenario;
#[cfg(feature = "std")]
pub mod sim;

pub use error::ParamError;

/// The Rust examples of the README and of the manual's chapters (docs/; the core
/// library's example is in docs/core.md) compile and run (`cargo test --doc`).
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
#[doc = include_str!("../docs/README.md")]
#[doc = include_str!("../docs/core.md")]
#[doc = include_str!("../docs/decisions.md")]
#[doc = include_str!("../docs/theory.md")]
#[doc = include_str!("../docs/guarantees.md")]
#[doc = include_str!("../docs/plants.md")]
#[doc = include_str!("../docs/robustness.md")]
#[doc = include_str!("../docs/trajectory.md")]
#[doc = include_str!("../docs/performance.md")]
#[doc = include_str!("../docs/fmu.md")]
#[doc = include_str!("../docs/python.md")]
#[doc = include_str!("../docs/embedded.md")]
#[doc = include_str!("../docs/rerun.md")]
#[doc = include_str!("../docs/tests.md")]
#[doc = include_str!("../docs/mutants.md")]
pub struct ReadmeDoctests;
