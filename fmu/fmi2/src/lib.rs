//! # uav-erg-fmi2
//!
//! A generic FMI 2.0 co-simulation layer in the spirit of the Modelica
//! Reference-FMUs: the phase state machine ([`instance`]), value references and
//! start values from one variable table ([`variable`], [`variables!`]), logging with
//! categories ([`logger`]), FMU state get/set/serialize ([`instance::Snapshot`]),
//! error statuses, `catch_unwind` around every entry point ([`ffi`]) and the
//! generator of `modelDescription.xml` ([`xml`]). A model implements the small
//! [`Model`] trait; a cdylib exports it with [`export_fmi2!`].

pub mod bytes;
pub mod ffi;
#[cfg(feature = "host")]
pub mod host;
pub mod instance;
pub mod logger;
pub mod model;
pub mod types;
pub mod variable;
pub mod xml;

pub use logger::Logger;
pub use model::{Experiment, Model, ModelInfo};
pub use types::Status;
pub use variable::{Causality, Kind, Values, Variability, Variable};
