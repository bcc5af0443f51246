//! One FMU instance: the FMI 3.0 co-simulation state machine over a [`Model`].
//!
//! Decisions (after the Reference-FMUs' `fmi3Functions.c`, and as the FMI 2.0 layer):
//! - Phases: Instantiated, ConfigurationMode, InitializationMode, StepMode,
//!   Terminated, Error. No Event Mode (`hasEventMode="false"`: instantiating with
//!   `eventModeUsed = true` fails), no Reconfiguration Mode (the structural
//!   parameters are `fixed`), no intermediate update, `fmi3DoStep` never returns
//!   early. `fmi3ExitInitializationMode` enters Step Mode directly.
//! - Value references: 0 is the independent variable `time`; the Float64 rows follow
//!   from 1 in table order, then the Integer rows. FMI 2.0-only rows (the scalar
//!   views of the arrays) have a value reference that is unknown here.
//! - Structural parameters (`UInt64`, e.g. `n_walls`) can be set in Configuration
//!   Mode only; setting one resizes the arrays it dimensions (kept elements stay, new
//!   ones are 0: set them afterwards). Other variables cannot be set there.
//! - Every fmi3Error moves the instance to Error; `fmi3SetFMUState`, `fmi3Reset`,
//!   `fmi3FreeInstance` and the getters stay allowed there.
//! - The checks of the FMI 2.0 layer hold here too, with the same messages (after
//!   the function name): finite values inside [min, max], the communication point
//!   at the end of the previous step, positive finite steps, outputs in
//!   Initialization Mode calculated on the spot.

use crate::types::Status;
use crate::view::{resolve, type_name, Slot, TIME_VR};
use crate::xml::token;
use uav_erg_fmu_common::instance::{magic_of, Flavor};
use uav_erg_fmu_common::logger::{Logger, CATEGORIES, EVENTS};
use uav_erg_fmu_common::{Causality, Model, Standard, Values, Variable};

/// The FMI 3.0 CS phases this FMU can be in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Instantiated = 1,
    ConfigurationMode = 2,
    InitializationMode = 4,
    StepMode = 8,
    Terminated = 16,
    Error = 32,
}

const PHASES: [(Phase, &str); 6] = [
    (Phase::Instantiated, "Instantiated"),
    (Phase::ConfigurationMode, "ConfigurationMode"),
    (Phase::InitializationMode, "InitializationMode"),
    (Phase::StepMode, "StepMode"),
    (Phase::Terminated, "Terminated"),
    (Phase::Error, "Error"),
];

impl Phase {
    fn from_u8(x: u8) -> Option<Phase> {
        PHASES.iter().map(|p| p.0).find(|p| *p as u8 == x)
    }
}

/// Phase masks of the calls (FMI 3.0 section 4.3, the states this FMU has).
pub mod mask {
    use super::Phase::*;
    pub const ENTER_CONFIG: u8 = Instantiated as u8;
    pub const EXIT_CONFIG: u8 = ConfigurationMode as u8;
    pub const ENTER_INIT: u8 = Instantiated as u8;
    pub const EXIT_INIT: u8 = InitializationMode as u8;
    pub const TERMINATE: u8 = StepMode as u8;
    /// Getters also in Instantiated (start values; outputs read 0 there), as the
    /// Reference-FMUs allow, and in Error (to inspect the instance).
    pub const GET: u8 = Instantiated as u8
        | ConfigurationMode as u8
        | InitializationMode as u8
        | StepMode as u8
        | Terminated as u8
        | Error as u8;
    pub const SET: u8 =
        Instantiated as u8 | ConfigurationMode as u8 | InitializationMode as u8 | StepMode as u8;
    pub const SET_STRUCTURAL: u8 = ConfigurationMode as u8;
    pub const SET_PARAMETER: u8 = Instantiated as u8 | InitializationMode as u8;
    pub const SET_INPUT: u8 = Instantiated as u8 | InitializationMode as u8 | StepMode as u8;
    pub const DO_STEP: u8 = StepMode as u8;
}

fn phase_names(m: u8) -> String {
    PHASES
        .iter()
        .filter(|(p, _)| m & (*p as u8) != 0)
        .map(|(_, n)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Everything an FMU state (`fmi3GetFMUState`) must restore.
pub type Core<M> = uav_erg_fmu_common::instance::Core<M, Phase>;

/// An instance as handed to the importer (`fmi3Instance`).
#[repr(C)]
pub struct Instance<M> {
    pub magic: u64,
    pub log: Logger,
    pub core: Core<M>,
}

/// The FMI 3.0 instance and FMU state: tags (not the FMI 2.0 layer's: an
/// fmi2Component is not an fmi3Instance), serial magic and words.
pub const FLAVOR: Flavor = Flavor {
    instance_tag: 0x494e_5354_3346_4d49,
    snapshot_tag: 0x534e_4150_3346_4d49,
    serial_magic: b"UAVFMI3S",
    token_word: "instantiation token",
    state_word: "FMUState",
    size_function: "fmi3SerializedFMUStateSize",
};

uav_erg_fmu_common::fmi_instance!(Instance, Phase, Status, FLAVOR, token);

/// The number of values a row holds now (1 for a scalar).
fn count(values: &Values, slot: Slot) -> usize {
    match slot {
        Slot::Real(v) if v.array.is_some() => values.array(v.vr as usize).len(),
        _ => 1,
    }
}

impl<M: Model> Instance<M> {
    pub fn new(log: Logger) -> Instance<M> {
        Instance {
            magic: magic_of::<M>(FLAVOR.instance_tag),
            log,
            core: Core::new(Phase::Instantiated, Standard::Fmi3),
        }
    }

    pub fn phase(&self) -> Phase {
        self.core.phase
    }

    pub fn values(&self) -> &Values {
        &self.core.values
    }

    /// Log `msg` as an error, enter the Error phase, return fmi3Error.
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
                "fmi3SetDebugLogging: unknown log category `{c}` (known: {})",
                CATEGORIES
                    .iter()
                    .map(|c| c.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        }
    }

    pub fn enter_configuration_mode(&mut self) -> Status {
        if self.core.phase == Phase::StepMode {
            return self.fail(
                "fmi3EnterConfigurationMode: Reconfiguration Mode is not supported: the structural parameters are fixed",
            );
        }
        if let Err(s) = self.expect("fmi3EnterConfigurationMode", mask::ENTER_CONFIG) {
            return s;
        }
        self.core.phase = Phase::ConfigurationMode;
        self.log.debug(EVENTS, "entered configuration mode");
        Status::Ok
    }

    pub fn exit_configuration_mode(&mut self) -> Status {
        if let Err(s) = self.expect("fmi3ExitConfigurationMode", mask::EXIT_CONFIG) {
            return s;
        }
        self.core.phase = Phase::Instantiated;
        self.log.debug(EVENTS, "left configuration mode");
        Status::Ok
    }

    pub fn enter_initialization_mode(&mut self, start: f64, stop: Option<f64>) -> Status {
        if let Err(s) = self.expect("fmi3EnterInitializationMode", mask::ENTER_INIT) {
            return s;
        }
        if !start.is_finite() {
            return self.fail(&format!(
                "fmi3EnterInitializationMode: startTime = {start} must be finite"
            ));
        }
        if let Some(t) = stop {
            if !(t.is_finite() && t >= start) {
                return self.fail(&format!(
                    "fmi3EnterInitializationMode: stopTime = {t} must be finite and >= startTime = {start}"
                ));
            }
        }
        self.core.start_time = start;
        self.core.time = start;
        self.core.stop_time = stop;
        self.core.phase = Phase::InitializationMode;
        self.log.debug(EVENTS, "entered initialization mode");
        Status::Ok
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.expect("fmi3ExitInitializationMode", mask::EXIT_INIT) {
            return s;
        }
        let t0 = self.core.start_time;
        match M::initialize(&mut self.core.values, t0, &self.log) {
            Ok(m) => {
                self.core.model = Some(m);
                self.core.time = t0;
                self.core.phase = Phase::StepMode;
                self.log.debug(EVENTS, "initialization done: step mode");
                Status::Ok
            }
            Err(e) => self.fail(&format!("fmi3ExitInitializationMode: {e}")),
        }
    }

    pub fn terminate(&mut self) -> Status {
        if let Err(s) = self.expect("fmi3Terminate", mask::TERMINATE) {
            return s;
        }
        self.core.phase = Phase::Terminated;
        self.log.debug(EVENTS, "terminated");
        Status::Ok
    }

    /// `fmi3Reset`: back to the state right after instantiation (logging kept).
    pub fn reset(&mut self) -> Status {
        self.core = Core::new(Phase::Instantiated, Standard::Fmi3);
        self.log.debug(EVENTS, "reset");
        Status::Ok
    }

    /// The rows behind `vrs`, each of FMI 3.0 type `ty` (or `time` for Float64).
    fn lookup(&mut self, function: &str, ty: &str, vrs: &[u32]) -> Result<Vec<Slot>, Status> {
        let mut out = Vec::with_capacity(vrs.len());
        for &vr in vrs {
            let slot = resolve::<M>(vr);
            let ok = match slot {
                Some(Slot::Time) => ty == "Float64",
                Some(Slot::Real(v)) | Some(Slot::Int(v)) => type_name(v) == ty,
                None => false,
            };
            match (slot, ok) {
                (Some(s), true) => out.push(s),
                (Some(Slot::Real(v)), false) | (Some(Slot::Int(v)), false) => {
                    return Err(self.fail(&format!(
                        "{function}: value reference {vr} is `{}` of type {}, not {ty}",
                        v.name,
                        type_name(v)
                    )))
                }
                _ => {
                    return Err(self.fail(&format!(
                        "{function}: unknown value reference {vr} (the FMU has no {ty} variable of this value reference)"
                    )))
                }
            }
        }
        Ok(out)
    }

    /// Fail unless `n` is the number of values the rows hold.
    fn check_count(&mut self, function: &str, slots: &[Slot], n: usize) -> Result<(), Status> {
        let want: usize = slots.iter().map(|s| count(&self.core.values, *s)).sum();
        if want == n {
            Ok(())
        } else {
            Err(self.fail(&format!(
                "{function}: nValues = {n} but the value references hold {want} values"
            )))
        }
    }

    /// Outputs read in Initialization Mode: calculated on a copy, as
    /// `fmi3ExitInitializationMode` would (see the FMI 2.0 layer).
    fn initial_outputs(&mut self, function: &str, slots: &[Slot]) -> (Option<Values>, Status) {
        let wants_output = slots
            .iter()
            .any(|s| matches!(s, Slot::Real(v) | Slot::Int(v) if v.causality == Causality::Output));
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

    pub fn get_float64(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        let f = "fmi3GetFloat64";
        if let Err(s) = self.expect(f, mask::GET) {
            return s;
        }
        let slots = match self.lookup(f, "Float64", vrs) {
            Ok(s) => s,
            Err(s) => return s,
        };
        if let Err(s) = self.check_count(f, &slots, out.len()) {
            return s;
        }
        let (calc, status) = self.initial_outputs(f, &slots);
        let values = calc.as_ref().unwrap_or(&self.core.values);
        let mut k = 0;
        for s in &slots {
            match s {
                Slot::Time => {
                    out[k] = self.core.time;
                    k += 1;
                }
                Slot::Real(v) if v.array.is_some() => {
                    let a = values.array(v.vr as usize);
                    out[k..k + a.len()].copy_from_slice(a);
                    k += a.len();
                }
                Slot::Real(v) => {
                    out[k] = values.real[v.vr as usize];
                    k += 1;
                }
                Slot::Int(_) => unreachable!("lookup returned Float64 rows only"),
            }
        }
        status
    }

    /// fmi3GetInt32 / fmi3GetUInt64: the Integer rows (scalars) of type `ty`.
    pub fn get_integers(
        &mut self,
        function: &str,
        ty: &str,
        vrs: &[u32],
        n: usize,
    ) -> Result<(Vec<i32>, Status), Status> {
        self.expect(function, mask::GET)?;
        let slots = self.lookup(function, ty, vrs)?;
        self.check_count(function, &slots, n)?;
        let (calc, status) = self.initial_outputs(function, &slots);
        let values = calc.as_ref().unwrap_or(&self.core.values);
        let out = slots
            .iter()
            .map(|s| match s {
                Slot::Int(v) => values.integer[v.vr as usize],
                _ => 0,
            })
            .collect();
        Ok((out, status))
    }

    /// Fail unless `v` may be set to `value` now.
    fn check_set(&mut self, function: &str, v: &Variable, value: f64) -> Result<(), Status> {
        if v.causality == Causality::Output {
            return Err(self.fail(&format!(
                "{function}: `{}` is an output and cannot be set",
                v.name
            )));
        }
        let (allowed, what) = match (v.structural_max.is_some(), v.causality) {
            (true, _) => (mask::SET_STRUCTURAL, "the structural parameter"),
            (false, Causality::Parameter) => (mask::SET_PARAMETER, "the parameter"),
            _ => (mask::SET_INPUT, "the input"),
        };
        if allowed & self.core.phase as u8 == 0 {
            return Err(self.fail(&format!(
                "{function}: illegal call sequence: {what} `{}` cannot be set in phase {} (allowed: {})",
                v.name,
                phase_names(self.core.phase as u8),
                phase_names(allowed)
            )));
        }
        if let Some(why) = v.reject(value, Standard::Fmi3) {
            return Err(self.fail(&format!("{function}: {why}")));
        }
        Ok(())
    }

    pub fn set_float64(&mut self, vrs: &[u32], vals: &[f64]) -> Status {
        let f = "fmi3SetFloat64";
        if let Err(s) = self.expect(f, mask::SET) {
            return s;
        }
        let slots = match self.lookup(f, "Float64", vrs) {
            Ok(s) => s,
            Err(s) => return s,
        };
        if let Err(s) = self.check_count(f, &slots, vals.len()) {
            return s;
        }
        let mut k = 0;
        for s in &slots {
            let Slot::Real(v) = s else {
                return self.fail(&format!(
                    "{f}: `time` (value reference {TIME_VR}) is the independent variable and cannot be set"
                ));
            };
            let n = count(&self.core.values, *s);
            for x in &vals[k..k + n] {
                if let Err(st) = self.check_set(f, v, *x) {
                    return st;
                }
            }
            if v.array.is_some() {
                self.core.values.arrays[v.vr as usize].copy_from_slice(&vals[k..k + n]);
            } else {
                self.core.values.real[v.vr as usize] = vals[k];
            }
            k += n;
        }
        Status::Ok
    }

    /// fmi3SetInt32 / fmi3SetUInt64 on the Integer rows of type `ty`.
    pub fn set_integers(&mut self, function: &str, ty: &str, vrs: &[u32], vals: &[f64]) -> Status {
        if let Err(s) = self.expect(function, mask::SET) {
            return s;
        }
        let slots = match self.lookup(function, ty, vrs) {
            Ok(s) => s,
            Err(s) => return s,
        };
        if let Err(s) = self.check_count(function, &slots, vals.len()) {
            return s;
        }
        for (s, x) in slots.iter().zip(vals) {
            let Slot::Int(v) = s else { continue };
            if let Err(st) = self.check_set(function, v, *x) {
                return st;
            }
            self.core.values.integer[v.vr as usize] = *x as i32;
            if v.structural_max.is_some() {
                self.core.values.resize_arrays(M::REALS);
            }
        }
        Status::Ok
    }

    /// A call on a type these FMUs have no variable of: any value reference is an error.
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

    /// `fmi3DoStep`: the end of the step on success.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<f64, Status> {
        self.expect("fmi3DoStep", mask::DO_STEP)?;
        if !(h.is_finite() && h > 0.0) {
            return Err(self.fail(&format!(
                "fmi3DoStep: communicationStepSize = {h} must be finite and > 0"
            )));
        }
        let now = self.core.time;
        if !t.is_finite() || (t - now).abs() > 1e-9 * now.abs().max(h).max(1.0) {
            return Err(self.fail(&format!(
                "fmi3DoStep: currentCommunicationPoint = {t} but the FMU is at t = {now} (the end of the previous step)"
            )));
        }
        let Some(model) = self.core.model.as_mut() else {
            return Err(self.fail("fmi3DoStep: the model is not initialized"));
        };
        match model.do_step(&mut self.core.values, t, h, &self.log) {
            Ok(()) => {
                self.core.time = t + h;
                Ok(t + h)
            }
            Err(e) => Err(self.fail(&format!("fmi3DoStep at t = {t}: {e}"))),
        }
    }
}
