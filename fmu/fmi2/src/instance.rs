//! One FMU instance: the FMI 2.0 co-simulation state machine over a [`Model`].
//!
//! Decisions (after the Reference-FMUs):
//! - The phases are those of the FMI 2.0 CS state machine that a synchronous FMU
//!   can reach: Instantiated, InitializationMode, StepComplete, Terminated, Error.
//!   (No StepInProgress/StepCanceled: `fmi2DoStep` never returns fmi2Pending.)
//! - Every fmi2Error moves the instance to Error, whatever caused it (a call in the
//!   wrong phase, a bad argument, a model error): the standard says the simulation
//!   cannot continue then, except through `fmi2SetFMUstate`, `fmi2Reset` or
//!   `fmi2FreeInstance`, which stay allowed (and the getters, to inspect it).
//! - Real values set through `fmi2SetReal` must be finite (every variable of these
//!   FMUs is a physical quantity) and inside the variable's [min, max] if it has one;
//!   everything else about parameters is the model's check in
//!   `fmi2ExitInitializationMode`.
//! - `fmi2DoStep` checks that `currentCommunicationPoint` is the end of the previous
//!   step (relative tolerance 1e-9) and that the step is finite and positive; any
//!   positive step is accepted (variable communication steps).
//! - Outputs read in Initialization Mode are calculated on the spot from the current
//!   parameters and inputs (they are InitialUnknowns); a master that propagates
//!   initial values between FMUs sees the real ones, not 0 (see `initial_outputs`).

use crate::logger::{Logger, EVENTS};
use crate::model::Model;
use crate::types::Status;
use crate::variable::{Causality, Kind, Standard, Values, Variable};
use crate::xml::guid;
use uav_erg_fmu_common::instance::{magic_of, Flavor};

/// The FMI 2.0 CS phases this FMU can be in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Instantiated = 1,
    InitializationMode = 2,
    StepComplete = 4,
    Terminated = 8,
    Error = 16,
}

impl Phase {
    fn from_u8(x: u8) -> Option<Phase> {
        [
            Phase::Instantiated,
            Phase::InitializationMode,
            Phase::StepComplete,
            Phase::Terminated,
            Phase::Error,
        ]
        .into_iter()
        .find(|p| *p as u8 == x)
    }
}

/// Phase masks of the calls (FMI 2.0.4 section 4.2.4).
pub mod mask {
    use super::Phase::*;
    pub const ANY: u8 = Instantiated as u8
        | InitializationMode as u8
        | StepComplete as u8
        | Terminated as u8
        | Error as u8;
    pub const SETUP: u8 = Instantiated as u8;
    pub const ENTER_INIT: u8 = Instantiated as u8;
    pub const EXIT_INIT: u8 = InitializationMode as u8;
    pub const TERMINATE: u8 = StepComplete as u8;
    pub const GET: u8 =
        InitializationMode as u8 | StepComplete as u8 | Terminated as u8 | Error as u8;
    pub const SET: u8 = Instantiated as u8 | InitializationMode as u8 | StepComplete as u8;
    pub const SET_PARAMETER: u8 = Instantiated as u8 | InitializationMode as u8;
    pub const DO_STEP: u8 = StepComplete as u8;
    pub const STATUS: u8 = StepComplete as u8 | Terminated as u8 | Error as u8;
}

/// Everything an FMU state (`fmi2GetFMUstate`) must restore.
pub type Core<M> = uav_erg_fmu_common::instance::Core<M, Phase>;

/// An instance as handed to the importer (`fmi2Component`).
#[repr(C)]
pub struct Instance<M> {
    pub magic: u64,
    pub log: Logger,
    pub core: Core<M>,
}

/// The FMI 2.0 instance and FMU state: tags, serial magic and words.
pub const FLAVOR: Flavor = Flavor {
    instance_tag: 0x494e_5354_414e_4345,
    snapshot_tag: 0x534e_4150_5348_4f54,
    serial_magic: b"UAVFMI2T",
    token_word: "GUID",
    state_word: "FMUstate",
    size_function: "fmi2SerializedFMUstateSize",
};

uav_erg_fmu_common::fmi_instance!(Instance, Phase, Status, FLAVOR, guid);

fn phase_names(m: u8) -> String {
    let names = [
        (Phase::Instantiated, "Instantiated"),
        (Phase::InitializationMode, "InitializationMode"),
        (Phase::StepComplete, "StepComplete"),
        (Phase::Terminated, "Terminated"),
        (Phase::Error, "Error"),
    ];
    names
        .iter()
        .filter(|(p, _)| m & (*p as u8) != 0)
        .map(|(_, n)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

impl<M: Model> Instance<M> {
    pub fn new(log: Logger) -> Instance<M> {
        Instance {
            magic: magic_of::<M>(FLAVOR.instance_tag),
            log,
            core: Core::new(Phase::Instantiated, Standard::Fmi2),
        }
    }

    pub fn phase(&self) -> Phase {
        self.core.phase
    }

    pub fn values(&self) -> &Values {
        &self.core.values
    }

    /// Log `msg` as an error, enter the Error phase, return fmi2Error.
    pub fn fail(&mut self, msg: &str) -> Status {
        self.log.error(msg);
        self.core.phase = Phase::Error;
        Status::Error
    }

    /// Fail unless the instance is in one of the phases of `allowed`.
    pub fn expect(&mut self, function: &str, allowed: u8) -> Result<(), Status> {
        if allowed & self.core.phase as u8 != 0 {
            Ok(())
        } else {
            let msg = format!(
                "{function}: illegal call sequence: the instance is in phase {} (allowed: {})",
                phase_names(self.core.phase as u8),
                phase_names(allowed)
            );
            Err(self.fail(&msg))
        }
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status {
        match self.log.set_debug(on, categories) {
            Ok(()) => Status::Ok,
            Err(c) => self.fail(&format!(
                "fmi2SetDebugLogging: unknown log category `{c}` (known: {})",
                crate::logger::CATEGORIES
                    .iter()
                    .map(|c| c.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        }
    }

    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Status {
        if let Err(s) = self.expect("fmi2SetupExperiment", mask::SETUP) {
            return s;
        }
        if !start.is_finite() {
            return self.fail(&format!(
                "fmi2SetupExperiment: startTime = {start} must be finite"
            ));
        }
        if let Some(t) = stop {
            if !(t.is_finite() && t >= start) {
                return self.fail(&format!(
                    "fmi2SetupExperiment: stopTime = {t} must be finite and >= startTime = {start}"
                ));
            }
        }
        self.core.start_time = start;
        self.core.time = start;
        self.core.stop_time = stop;
        Status::Ok
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.expect("fmi2EnterInitializationMode", mask::ENTER_INIT) {
            return s;
        }
        self.core.phase = Phase::InitializationMode;
        self.log.debug(EVENTS, "entered initialization mode");
        Status::Ok
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.expect("fmi2ExitInitializationMode", mask::EXIT_INIT) {
            return s;
        }
        let t0 = self.core.start_time;
        match M::initialize(&mut self.core.values, t0, &self.log) {
            Ok(m) => {
                self.core.model = Some(m);
                self.core.time = t0;
                self.core.phase = Phase::StepComplete;
                self.log.debug(EVENTS, "initialization done: step mode");
                Status::Ok
            }
            Err(e) => self.fail(&format!("fmi2ExitInitializationMode: {e}")),
        }
    }

    pub fn terminate(&mut self) -> Status {
        if let Err(s) = self.expect("fmi2Terminate", mask::TERMINATE) {
            return s;
        }
        self.core.phase = Phase::Terminated;
        self.log.debug(EVENTS, "terminated");
        Status::Ok
    }

    /// `fmi2Reset`: back to the state right after `fmi2Instantiate` (logging kept).
    pub fn reset(&mut self) -> Status {
        self.core = Core::new(Phase::Instantiated, Standard::Fmi2);
        self.log.debug(EVENTS, "reset");
        Status::Ok
    }

    fn table(kind: Kind) -> &'static [Variable] {
        match kind {
            Kind::Float64 => M::REALS,
            Kind::Int32 => M::INTEGERS,
        }
    }

    fn lookup(&mut self, function: &str, kind: Kind, vr: u32) -> Result<&'static Variable, Status> {
        match Self::table(kind)
            .get(vr as usize)
            .filter(|v| v.in_standard(Standard::Fmi2))
        {
            Some(v) => Ok(v),
            None => Err(self.fail(&format!(
                "{function}: unknown value reference {vr} (the FMU has {} {} variables)",
                Self::table(kind)
                    .iter()
                    .filter(|v| v.in_standard(Standard::Fmi2))
                    .count(),
                match kind {
                    Kind::Float64 => "Real",
                    Kind::Int32 => "Integer",
                }
            ))),
        }
    }

    /// In Initialization Mode the outputs are not stored yet (the model is built in
    /// `fmi2ExitInitializationMode`): when outputs are read there, calculate them as
    /// `fmi2ExitInitializationMode` would, from the current parameters and inputs, on a
    /// copy (nothing else changes; the model's own log messages are not repeated).
    /// If they cannot be calculated yet: fmi2Warning, a logged reason, and the values
    /// stay 0 (the instance stays in Initialization Mode, so the importer can fix it).
    fn initial_outputs(
        &mut self,
        function: &str,
        kind: Kind,
        vrs: &[u32],
    ) -> (Option<Values>, Status) {
        let wants_output = vrs
            .iter()
            .any(|vr| Self::table(kind)[*vr as usize].causality == Causality::Output);
        if self.core.phase != Phase::InitializationMode || !wants_output {
            return (None, Status::Ok);
        }
        let mut v = self.core.values.clone();
        let silent = Logger::silent(self.log.instance_name());
        match M::initialize(&mut v, self.core.start_time, &silent) {
            Ok(_) => (Some(v), Status::Ok),
            Err(e) => {
                self.log.warning(&format!(
                    "{function} in initialization mode: the outputs cannot be calculated yet (they read 0): {e}"
                ));
                (None, Status::Warning)
            }
        }
    }

    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        if let Err(s) = self.expect("fmi2GetReal", mask::GET) {
            return s;
        }
        for vr in vrs {
            if let Err(s) = self.lookup("fmi2GetReal", Kind::Float64, *vr) {
                return s;
            }
        }
        let (calc, status) = self.initial_outputs("fmi2GetReal", Kind::Float64, vrs);
        let values = calc.as_ref().unwrap_or(&self.core.values);
        for (vr, o) in vrs.iter().zip(out.iter_mut()) {
            *o = values.get_real(&M::REALS[*vr as usize]);
        }
        status
    }

    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        if let Err(s) = self.expect("fmi2GetInteger", mask::GET) {
            return s;
        }
        for vr in vrs {
            if let Err(s) = self.lookup("fmi2GetInteger", Kind::Int32, *vr) {
                return s;
            }
        }
        let (calc, status) = self.initial_outputs("fmi2GetInteger", Kind::Int32, vrs);
        let values = calc.as_ref().unwrap_or(&self.core.values);
        for (vr, o) in vrs.iter().zip(out.iter_mut()) {
            *o = values.integer[*vr as usize];
        }
        status
    }

    /// Boolean and String: these FMUs have none; any value reference is an error.
    pub fn no_such_variables(&mut self, function: &str, vrs: &[u32], mask: u8) -> Status {
        if let Err(s) = self.expect(function, mask) {
            return s;
        }
        match vrs.first() {
            None => Status::Ok,
            Some(vr) => self.fail(&format!(
                "{function}: unknown value reference {vr} (the FMU has no variables of this type)"
            )),
        }
    }

    fn check_set(&mut self, function: &str, v: &Variable, value: f64) -> Result<(), Status> {
        let allowed = match v.causality {
            Causality::Parameter => mask::SET_PARAMETER,
            Causality::Input => mask::SET,
            Causality::Output => {
                return Err(self.fail(&format!(
                    "{function}: `{}` is an output and cannot be set",
                    v.name
                )))
            }
        };
        if allowed & self.core.phase as u8 == 0 {
            let what = match v.causality {
                Causality::Parameter => "the parameter",
                _ => "the input",
            };
            return Err(self.fail(&format!(
                "{function}: illegal call sequence: {what} `{}` cannot be set in phase {} (allowed: {})",
                v.name,
                phase_names(self.core.phase as u8),
                phase_names(allowed)
            )));
        }
        if let Some(why) = v.reject(value, Standard::Fmi2) {
            return Err(self.fail(&format!("{function}: {why}")));
        }
        Ok(())
    }

    pub fn set_real(&mut self, vrs: &[u32], vals: &[f64]) -> Status {
        if let Err(s) = self.expect("fmi2SetReal", mask::SET) {
            return s;
        }
        for (vr, x) in vrs.iter().zip(vals) {
            let v = match self.lookup("fmi2SetReal", Kind::Float64, *vr) {
                Ok(v) => v,
                Err(s) => return s,
            };
            if let Err(s) = self.check_set("fmi2SetReal", v, *x) {
                return s;
            }
            self.core.values.set_real(v, *x);
        }
        Status::Ok
    }

    pub fn set_integer(&mut self, vrs: &[u32], vals: &[i32]) -> Status {
        if let Err(s) = self.expect("fmi2SetInteger", mask::SET) {
            return s;
        }
        for (vr, x) in vrs.iter().zip(vals) {
            let v = match self.lookup("fmi2SetInteger", Kind::Int32, *vr) {
                Ok(v) => v,
                Err(s) => return s,
            };
            if let Err(s) = self.check_set("fmi2SetInteger", v, f64::from(*x)) {
                return s;
            }
            self.core.values.integer[*vr as usize] = *x;
        }
        Status::Ok
    }

    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        if let Err(s) = self.expect("fmi2DoStep", mask::DO_STEP) {
            return s;
        }
        if !(h.is_finite() && h > 0.0) {
            return self.fail(&format!(
                "fmi2DoStep: communicationStepSize = {h} must be finite and > 0"
            ));
        }
        let now = self.core.time;
        if !t.is_finite() || (t - now).abs() > 1e-9 * now.abs().max(h).max(1.0) {
            return self.fail(&format!(
                "fmi2DoStep: currentCommunicationPoint = {t} but the FMU is at t = {now} (the end of the previous step)"
            ));
        }
        let Some(model) = self.core.model.as_mut() else {
            return self.fail("fmi2DoStep: the model is not initialized");
        };
        match model.do_step(&mut self.core.values, t, h, &self.log) {
            Ok(()) => {
                self.core.time = t + h;
                Status::Ok
            }
            Err(e) => self.fail(&format!("fmi2DoStep at t = {t}: {e}")),
        }
    }
}
