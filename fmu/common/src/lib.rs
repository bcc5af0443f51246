//! # uav-erg-fmu-common
//!
//! What the FMI 2.0 layer (`uav-erg-fmi2`) and the FMI 3.0 layer (`uav-erg-fmi3`)
//! share, in the spirit of the Reference-FMUs' `model.h`: the small [`Model`] trait a
//! model implements, the variable table ([`variable`], [`variables!`]) that generates
//! both `modelDescription.xml` files, the little-endian bytes of serialized FMU states
//! ([`bytes`]), the logger with categories ([`logger`]), whose sink each FMI layer
//! provides, what an instance of either layer is ([`instance`]: its phase, flavor and
//! core), what every entry point does first ([`entry`]: the instance check, the C
//! arrays, the panic guard) and the FMU state with its six entry points' bodies
//! ([`state`]). A model does not know which standard drives it.

pub mod bytes;
pub mod entry;
pub mod instance;
pub mod logger;
pub mod model;
pub mod state;
pub mod variable;
pub mod xml;

pub use logger::{Logger, Severity, Sink};
pub use model::{Experiment, Model, ModelInfo};
pub use variable::{Array, Causality, Kind, Standard, Values, Variability, Variable};
