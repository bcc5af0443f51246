//! # uav-erg-fmi2
//!
//! A generic FMI 2.0 co-simulation layer in the spirit of the Modelica
//! Reference-FMUs: the phase state machine ([`instance`]), value references and
//! start values from one variable table ([`variable`], [`variables!`]), logging with
//! categories ([`logger`]), FMU state get/set/serialize (`uav_erg_fmu_common::state`),
//! error statuses, `catch_unwind` around every entry point ([`ffi`]) and the
//! generator of `modelDescription.xml` ([`xml`]). A model implements the small
//! [`Model`] trait of `uav-erg-fmu-common` (re-exported here with the table, the
//! bytes and the logger); a cdylib exports it with [`export_fmi2!`].

pub mod ffi;
#[cfg(feature = "host")]
pub mod host;
pub mod instance;
pub mod types;
pub mod xml;

pub use types::Status;
pub use uav_erg_fmu_common::{bytes, logger, model, variable, variables};
pub use uav_erg_fmu_common::{
    Causality, Experiment, Kind, Logger, Model, ModelInfo, Standard, Values, Variability, Variable,
};
