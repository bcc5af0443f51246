//! `fly`: the harness's `fly_scenario` (what `uav-erg fly` runs), with the GIL
//! released, returning the trajectory columns of SPEC section 8 (plus the CLI's extra
//! columns) as numpy arrays and the `summary.json` / `design.json` contents as dicts.

use crate::classes::{dict_of, Scenario};
use crate::error;
use crate::plant::plant_kind;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use uav_erg_harness::flight::{fly_scenario, FlyOptions};
use uav_erg_harness::record;
use uav_erg_harness::report::DesignReport;

/// The trajectory's column names, in order (SPEC section 8, then the extras).
#[pyfunction]
pub fn trajectory_columns() -> Vec<&'static str> {
    record::SPEC_COLUMNS
        .iter()
        .chain(record::EXTRA_COLUMNS.iter())
        .copied()
        .collect()
}

/// Fly `scenario` on `plant` as `uav-erg fly` does. Returns a dict:
/// `columns` (names), `data` (float64 array, one row per controller sample, the rows of
/// trajectory.csv), `trajectory` ({column: 1-D array}), `summary` (summary.json),
/// `design` (design.json), `rotors` (the quadrotor plant's rotors.csv as {column: 1-D
/// array}; None on the other plants), `rerun` (the recording's path, or None).
///
/// `rerun`: also write the flight's Rerun recording there (the CLI's `--rerun`: the
/// harness's writer, `uav_erg_harness::output::rerun`); needs `record` and an
/// extension module built with the `rerun` feature ([`HAS_RERUN`]).
#[pyfunction]
#[pyo3(signature = (scenario, plant="ideal", erg=true, record=true, progress=false, rerun=None))]
pub fn fly<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    plant: &str,
    erg: bool,
    record: bool,
    progress: bool,
    rerun: Option<std::path::PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    if rerun.is_some() {
        rerun_available(record)?;
    }
    let kind = plant_kind(plant)?;
    let s = scenario.inner.clone();
    let opts = FlyOptions {
        plant: kind,
        erg,
        record,
        progress,
    };
    let (flight, s) = py
        .detach(move || fly_scenario(&s, &opts).map(|f| (f, s)))
        .map_err(error::harness)?;
    if let Some(path) = &rerun {
        let (f, sc) = (&flight, &s);
        py.detach(|| write_rerun(path, sc, f))
            .map_err(error::harness)?;
    }
    let columns = trajectory_columns();
    let (data, traj) = table(py, &columns, flight.samples.iter().map(record::row))?;
    // the quadrotor's rotors.csv, as {column: array}; None on the other plants
    let rotors = match &flight.rotors {
        Some(r) => {
            let rows = r.samples.iter().map(record::rotor_row);
            Some(table(py, &record::ROTOR_COLUMNS, rows)?.1)
        }
        None => None,
    };
    let summary = record::summary_json(&flight, &s).map_err(error::harness)?;
    let rep = DesignReport {
        scenario: s,
        design: flight.design.clone(),
        initial: Ok(()),
    };
    let out = PyDict::new(py);
    out.set_item("columns", columns)?;
    out.set_item("data", data)?;
    out.set_item("trajectory", traj)?;
    out.set_item("rotors", rotors)?;
    out.set_item("rerun", rerun)?;
    out.set_item("summary", dict_of(py, &summary)?)?;
    out.set_item("design", dict_of(py, &rep.json())?)?;
    Ok(out)
}

/// Whether this extension module was built with the `rerun` feature.
pub const HAS_RERUN: bool = cfg!(feature = "rerun");

/// How to build the extension module with the `rerun` feature.
const RERUN_HOW: &str = "MATURIN_PEP517_ARGS=\"--features rerun\" pip install ./python";

/// `fly(..., rerun=...)`'s preconditions: the feature, and recorded samples.
fn rerun_available(record: bool) -> PyResult<()> {
    if !HAS_RERUN {
        return Err(error::harness(
            uav_erg_harness::HarnessError::FeatureMissing {
                flag: "fly(rerun=...)",
                feature: "rerun",
                how: RERUN_HOW,
            },
        ));
    }
    if !record {
        return Err(error::invalid(
            "rerun",
            "record=False",
            "a recording needs the flight's samples: record=True",
        ));
    }
    Ok(())
}

#[cfg(feature = "rerun")]
fn write_rerun(
    path: &std::path::Path,
    scenario: &uav_erg::scenario::Scenario,
    flight: &uav_erg_harness::flight::Flight,
) -> Result<(), uav_erg_harness::HarnessError> {
    uav_erg_harness::output::rerun::write(path, scenario, flight, Default::default()).map(|_| ())
}

#[cfg(not(feature = "rerun"))]
fn write_rerun(
    _path: &std::path::Path,
    _scenario: &uav_erg::scenario::Scenario,
    _flight: &uav_erg_harness::flight::Flight,
) -> Result<(), uav_erg_harness::HarnessError> {
    Ok(())
}

/// Rows of f64 as a float64 array (one row per entry) and as {column: 1-D array}.
fn table<'py, const N: usize>(
    py: Python<'py>,
    columns: &[&str],
    rows: impl Iterator<Item = [f64; N]>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
    let mut bytes = Vec::new();
    let mut n = 0usize;
    for r in rows {
        n += 1;
        for v in r {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    let np = py.import("numpy")?;
    let data = np
        .call_method1("frombuffer", (PyBytes::new(py, &bytes), "<f8"))?
        .call_method1("reshape", (n, N))?
        .call_method0("copy")?;
    let by_name = PyDict::new(py);
    for (i, c) in columns.iter().enumerate() {
        let col = data
            .get_item((pyo3::types::PySlice::full(py), i))?
            .call_method0("copy")?;
        by_name.set_item(*c, col)?;
    }
    Ok((data, by_name))
}
