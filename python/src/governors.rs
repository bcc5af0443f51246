//! `compare`: the governors of `uav-erg compare --governors` on one scenario (the
//! harness's `mpc::compare::row`, ideal plant), and the per-kind margin defaults
//! (`default_kappas`, the core's `MarginKappas`).

use crate::classes::{dsm_of, json_loads, Scenario};
use crate::error;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use uav_erg::params::MarginKappas;
use uav_erg_harness::mpc::compare::{self as harness, CompareConfig, GovernorKind, Governors};

/// The governor names `compare` accepts (those of `uav-erg compare --governors`).
#[pyfunction]
pub fn governor_names() -> Vec<&'static str> {
    GovernorKind::ALL.iter().map(|g| g.name()).collect()
}

/// The governors of `governors`: a comma list or a sequence of names; None: the CLI's
/// default rows.
fn governors_of(governors: Option<&Bound<'_, PyAny>>) -> PyResult<Governors> {
    let list = match governors {
        None => return Ok(Governors::default()),
        Some(g) if g.is_instance_of::<PyString>() => g.extract::<String>()?,
        Some(g) => g.extract::<Vec<String>>()?.join(","),
    };
    Governors::parse(&list).map_err(error::harness)
}

/// Fly `scenario` with each governor of `governors` (in order) on the ideal plant, as
/// `uav-erg compare SCENARIO --governors ... --cbf-vertical-weight ...` does: a list of
/// the rows of compare.json (dicts). The ERG kinds fly the scenario with its own
/// tuning if it is of that margin kind, else with that kind's tuning
/// (`scenarios/paper.toml` / `paper_trajectory.toml`, whose kappas are the kinds'
/// defaults); `erg-fast` is the trajectory margins with the verified jump.
#[pyfunction]
#[pyo3(signature = (scenario, governors=None, cbf_vertical_weight=1.0))]
pub fn compare<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    governors: Option<&Bound<'py, PyAny>>,
    cbf_vertical_weight: f64,
) -> PyResult<Bound<'py, PyList>> {
    let governors = governors_of(governors)?;
    let cfg = CompareConfig {
        cbf_vertical_weight,
        ..CompareConfig::default()
    };
    cfg.validate().map_err(error::harness)?;
    let s = scenario.inner.clone();
    let rows = py
        .detach(move || harness::compare(&s, &governors, &cfg))
        .map_err(error::harness)?;
    let text = serde_json::to_string(&rows).map_err(|e| error::harness(e.into()))?;
    Ok(json_loads(py, &text)?.cast_into::<PyList>()?)
}

/// The kappas, `horizon_s` and `kappa_terminal` the margin kind `dsm` ("lyapunov" or
/// "trajectory") takes when none are given (the core's `MarginKappas`; the keys of a
/// scenario's `[erg]`).
#[pyfunction]
pub fn default_kappas<'py>(py: Python<'py>, dsm: &str) -> PyResult<Bound<'py, PyDict>> {
    let k = MarginKappas::defaults_for(dsm_of(dsm)?);
    let d = PyDict::new(py);
    for (name, x) in [
        ("kappa_w", k.kappa_w),
        ("kappa_theta", k.kappa_theta),
        ("kappa_tau", k.kappa_tau),
        ("kappa_t", k.kappa_t),
        ("kappa_wall", k.kappa_wall),
        ("kappa_obs", k.kappa_obs),
        ("horizon_s", k.horizon_s),
        ("kappa_terminal", k.kappa_terminal),
    ] {
        d.set_item(name, x)?;
    }
    Ok(d)
}
