//! The small trait a model implements; the glue does everything FMI-specific.

use crate::logger::Logger;
use crate::variable::{Values, Variable};

/// `DefaultExperiment` of `modelDescription.xml`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Experiment {
    pub start: f64,
    pub stop: f64,
    /// Suggested communication step \[s\].
    pub step: f64,
}

/// What `modelDescription.xml` says about the model besides its variables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelInfo {
    /// `modelIdentifier`: the binary is `binaries/linux64/<identifier>.so`.
    pub identifier: &'static str,
    pub description: &'static str,
    pub version: &'static str,
    pub experiment: Experiment,
}

/// A co-simulation model: parameters and inputs come in through [`Values`], outputs go
/// back through them. Errors are messages that name the offending variable; the glue
/// logs them and returns `fmi2Error`.
pub trait Model: Sized + Clone + 'static {
    const INFO: ModelInfo;
    /// The Real variables in value-reference order (a `variables!` table).
    const REALS: &'static [Variable];
    /// The Integer variables in value-reference order.
    const INTEGERS: &'static [Variable];

    /// `fmi2ExitInitializationMode`: validate the parameters and the initial inputs,
    /// build the model and write the initial outputs.
    fn initialize(values: &mut Values, start_time: f64, log: &Logger) -> Result<Self, String>;

    /// `fmi2DoStep` from `t` to `t + h` with the inputs in `values` held.
    fn do_step(&mut self, values: &mut Values, t: f64, h: f64, log: &Logger) -> Result<(), String>;

    /// Append the model's internal state (not the variable values: the glue saves
    /// those) for `fmi2SerializeFMUstate`.
    fn save(&self, out: &mut Vec<u8>);

    /// Rebuild the model from `values` (parameters, held inputs, outputs) and the
    /// bytes of [`Model::save`]. `current` is the instance's model, if initialized,
    /// which may be reused when it was built from the same parameters.
    fn load(
        values: &Values,
        bytes: &[u8],
        current: Option<&Self>,
        log: &Logger,
    ) -> Result<Self, String>;

    /// The body of `documentation/index.html` (HTML).
    fn documentation() -> String;
}
