//! # uav-erg-fmu-models
//!
//! The two FMI 2.0 co-simulation models over the `uav-erg` core, as
//! [`uav_erg_fmi2::Model`]s: [`controller::Controller`] (`uav_erg_controller`) and
//! [`plant::Plant`] (`uav_plant`). The cdylib crates `fmu/controller` and
//! `fmu/plant` export them; the `uav-erg-fmu` binary writes their
//! `modelDescription.xml` and documentation and the Rust reference flight.

pub mod common;
pub mod controller;
pub mod package;
pub mod plant;
pub mod reference;
pub mod ssp;
