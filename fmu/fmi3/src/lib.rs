//! # uav-erg-fmi3
//!
//! A generic FMI 3.0 co-simulation layer beside `uav-erg-fmi2`, over the same
//! [`Model`](uav_erg_fmu_common::Model) trait and variable table
//! (`uav-erg-fmu-common`): the phase state machine with Configuration Mode and
//! structural parameters ([`instance`]), value references ([`view`]), array
//! variables, the log sink of `fmi3LogMessageCallback`, FMU state get/set/serialize,
//! `catch_unwind` around every entry point ([`ffi`]) and the FMI 3.0
//! `modelDescription.xml` ([`xml`]). A cdylib
//! exports a model with [`export_fmi3!`] (beside `export_fmi2!`).
//!
//! After the Modelica Reference-FMUs' `src/fmi3Functions.c` (nothing copied).

pub mod ffi;
pub mod instance;
pub mod types;
pub mod view;
pub mod xml;

pub use types::Status;
