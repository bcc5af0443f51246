//! The robustness campaign in shards: `robustness_cases` flies one class's range of
//! cases (the harness's `robustness::run_range`, GIL released) as JSON lines that read
//! back bit for bit, and `robustness_merge` puts shards that ran anywhere together
//! (`robustness::merge`: checked complete) and writes what `uav-erg campaign
//! --robustness FILE --out DIR` writes. The file travels as its text, so that a Ray
//! worker on another node needs no copy of it.

use crate::classes::dict_of;
use crate::error;
use crate::plant::plant_kind;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::path::PathBuf;
use uav_erg_harness::robustness::{self, CaseResult, RobustnessFile};
use uav_erg_harness::HarnessError;

fn file(text: &str) -> PyResult<RobustnessFile> {
    RobustnessFile::from_toml(text, "robustness file").map_err(error::harness)
}

/// The names of the classes of a robustness file's text (checked as the CLI checks it).
#[pyfunction]
pub fn robustness_classes(file_text: &str) -> PyResult<Vec<String>> {
    Ok(file(file_text)?
        .classes
        .into_iter()
        .map(|c| c.name)
        .collect())
}

/// Cases `first_case .. first_case + cases` of class `class_index`, each flown without
/// and with the robust margin, as JSON lines (one per case, in case order).
#[pyfunction]
#[pyo3(signature = (file_text, class_index, first_case, cases, seed=1, plant="quadrotor", threads=1))]
#[allow(clippy::too_many_arguments)]
pub fn robustness_cases<'py>(
    py: Python<'py>,
    file_text: &str,
    class_index: usize,
    first_case: u64,
    cases: u64,
    seed: u64,
    plant: &str,
    threads: usize,
) -> PyResult<Bound<'py, PyBytes>> {
    let f = file(file_text)?;
    let kind = plant_kind(plant)?;
    let results = py
        .detach(move || {
            let hidden = indicatif::ProgressBar::hidden();
            robustness::run_range(
                &f,
                class_index,
                first_case,
                cases,
                seed,
                kind,
                threads,
                &hidden,
            )
        })
        .map_err(error::harness)?;
    let mut buf = Vec::with_capacity(results.len() * 700);
    for r in &results {
        serde_json::to_writer(&mut buf, r).map_err(|e| error::harness(HarnessError::Json(e)))?;
        buf.push(b'\n');
    }
    Ok(PyBytes::new(py, &buf))
}

/// Merge shards' JSON lines (in any order) into the report of the campaign of
/// `cases` cases per class with seed `seed`; with `out`, write robustness.json,
/// robustness.md and robustness.png there. Returns robustness.json as a dict.
#[pyfunction]
#[pyo3(signature = (file_text, parts, cases, seed=1, plant="quadrotor", wall_clock_s=0.0, out=None))]
#[allow(clippy::too_many_arguments)]
pub fn robustness_merge<'py>(
    py: Python<'py>,
    file_text: &str,
    parts: Vec<Vec<u8>>,
    cases: u64,
    seed: u64,
    plant: &str,
    wall_clock_s: f64,
    out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    let f = file(file_text)?;
    let kind = plant_kind(plant)?;
    let mut results = Vec::new();
    for part in &parts {
        for (k, raw) in part.split(|b| *b == b'\n').enumerate() {
            if raw.is_empty() {
                continue;
            }
            let r: CaseResult = serde_json::from_slice(raw).map_err(|e| {
                error::invalid(
                    "parts",
                    format!("line {}: {e}", k + 1),
                    "must be shard lines",
                )
            })?;
            results.push(r);
        }
    }
    let report = py
        .detach(move || -> Result<_, HarnessError> {
            let r = robustness::merge(&f, cases, seed, kind, results, wall_clock_s)?;
            if let Some(dir) = &out {
                robustness::write(dir, &r)?;
            }
            Ok(r)
        })
        .map_err(error::harness)?;
    let v = serde_json::to_value(&report).map_err(|e| error::harness(HarnessError::Json(e)))?;
    dict_of(py, &v).map(Bound::into_any)
}
