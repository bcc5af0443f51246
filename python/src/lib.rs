//! `uav_erg._native`: the Python extension module of uav-erg (PyO3).
//!
//! A thin layer over the core (`uav-erg`: `Scenario`,
//! `Design`, `Governor`) and the harness
//! (`uav-erg-harness`: `fly_scenario`, `mpc::compare`, `campaign::run_range`, `robustness::run_range`, `experiments::falsify`): no algorithm here,
//! only conversions. Errors become the Python exceptions of `error` with the CLI's
//! messages; no panic crosses into Python (PyO3 turns one into `PanicException`, and
//! nothing here unwraps user input). Flights and campaigns release the GIL.
//! The Python package `uav_erg` (python/uav_erg) re-exports this module.

mod campaign;
mod classes;
mod error;
mod falsify;
mod flight;
mod governors;
mod plant;
mod robustness;

use pyo3::prelude::*;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<classes::Scenario>()?;
    m.add_class::<classes::Design>()?;
    m.add_class::<classes::Governor>()?;
    m.add_class::<classes::StepOutput>()?;
    m.add_class::<campaign::Campaign>()?;
    m.add_function(wrap_pyfunction!(flight::fly, m)?)?;
    m.add_function(wrap_pyfunction!(plant::plant_names, m)?)?;
    m.add_function(wrap_pyfunction!(flight::trajectory_columns, m)?)?;
    m.add_function(wrap_pyfunction!(governors::compare, m)?)?;
    m.add_function(wrap_pyfunction!(governors::governor_names, m)?)?;
    m.add_function(wrap_pyfunction!(governors::default_kappas, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::run, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::case_seed, m)?)?;
    m.add_function(wrap_pyfunction!(robustness::robustness_classes, m)?)?;
    m.add_function(wrap_pyfunction!(robustness::robustness_cases, m)?)?;
    m.add_function(wrap_pyfunction!(robustness::robustness_merge, m)?)?;
    m.add_function(wrap_pyfunction!(falsify::falsify_shard, m)?)?;
    m.add_function(wrap_pyfunction!(falsify::falsify_merge, m)?)?;
    m.add("UNIT_QUATERNION_TOL", classes::UNIT_TOL)?;
    m.add("HAS_RERUN", flight::HAS_RERUN)?;
    error::register(m)?;
    Ok(())
}
