//! The Python exceptions: one class per kind of error of the core and the harness,
//! each carrying exactly the message the `uav-erg` command line prints after
//! `uav-erg: error: ` (the `Display` of the same Rust error).
//!
//! ```text
//! UavErgError
//! +-- ParamError            invalid value (names the field, value and rule)
//! |   +-- ScenarioError     a scenario that cannot be read or parsed
//! |   +-- InitialConditionError   eq. 56 fails at the start
//! |   +-- DesignError       the convex design problem failed
//! +-- PlantError            a plant could not be built
//! +-- HarnessIoError        reading or writing a file
//! ```

use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use uav_erg::ParamError as CoreParamError;
use uav_erg_harness::HarnessError;

pyo3::create_exception!(
    uav_erg,
    UavErgError,
    PyException,
    "Base class of every uav_erg error."
);
pyo3::create_exception!(
    uav_erg,
    ParamError,
    UavErgError,
    "A value breaks a rule (the message names the field, its value and the rule)."
);
pyo3::create_exception!(
    uav_erg,
    ScenarioError,
    ParamError,
    "A scenario that cannot be read or parsed."
);
pyo3::create_exception!(
    uav_erg,
    InitialConditionError,
    ParamError,
    "The initial condition violates eq. 56 (a dynamic safety margin is negative)."
);
pyo3::create_exception!(
    uav_erg,
    DesignError,
    ParamError,
    "The convex design problem (P_W / P_T) could not be solved."
);
pyo3::create_exception!(
    uav_erg,
    PlantError,
    UavErgError,
    "A plant could not be built or is not available."
);
pyo3::create_exception!(
    uav_erg,
    HarnessIoError,
    UavErgError,
    "Reading or writing a file failed."
);

/// The Python exception of a core error, with the CLI's message and the `field` it names.
pub fn param(e: CoreParamError) -> PyErr {
    let msg = e.to_string();
    let field = e.field().to_string();
    let err = match e {
        CoreParamError::Invalid { .. } => ParamError::new_err(msg),
        CoreParamError::InitialCondition { .. } => InitialConditionError::new_err(msg),
        CoreParamError::Solver { .. } => DesignError::new_err(msg),
        CoreParamError::Scenario(_) => ScenarioError::new_err(msg),
    };
    Python::attach(|py| {
        // the attribute is informative; failing to set it must not hide the error
        let _ = err.value(py).setattr("field", field);
    });
    err
}

/// The Python exception of a harness error, with the CLI's message.
pub fn harness(e: HarnessError) -> PyErr {
    match e {
        HarnessError::Param(p) => param(p),
        HarnessError::Plant { .. } => PlantError::new_err(e.to_string()),
        HarnessError::Io { .. } => HarnessIoError::new_err(e.to_string()),
        other => UavErgError::new_err(other.to_string()),
    }
}

/// A bad argument of the Python API, worded like the core's errors.
pub fn invalid(field: &str, value: impl std::fmt::Display, rule: &'static str) -> PyErr {
    param(CoreParamError::Invalid {
        field: field.into(),
        value: value.to_string(),
        rule,
    })
}

/// Register the exception classes in the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("UavErgError", py.get_type::<UavErgError>())?;
    m.add("ParamError", py.get_type::<ParamError>())?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add(
        "InitialConditionError",
        py.get_type::<InitialConditionError>(),
    )?;
    m.add("DesignError", py.get_type::<DesignError>())?;
    m.add("PlantError", py.get_type::<PlantError>())?;
    m.add("HarnessIoError", py.get_type::<HarnessIoError>())?;
    Ok(())
}
