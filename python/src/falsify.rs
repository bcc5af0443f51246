//! The falsifier in shards: `falsify_shard` runs one of a search's independent CMA-ES
//! searches (the harness's `experiments::falsify::falsify_shard`, GIL released) and
//! returns its report as falsify.json's text; `falsify_merge` puts the searches that
//! ran anywhere together (`falsify::merge`: checked complete) and writes what
//! `uav-erg falsify --shards K --out DIR` writes. The scenario and the space travel as
//! their text, so that a Ray worker on another node needs no copy of them.

use crate::classes::dict_of;
use crate::error;
use crate::plant::plant_kind;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::path::PathBuf;
use uav_erg_harness::experiments::falsify::{self, FalsifyOptions, FalsifyReport};
use uav_erg_harness::HarnessError;

fn options(
    budget: usize,
    seed: u64,
    shards: usize,
    plant: &str,
    space_text: Option<&str>,
) -> PyResult<FalsifyOptions> {
    Ok(FalsifyOptions {
        budget,
        seed,
        plant: plant_kind(plant)?,
        space: space_text
            .map(falsify::parse_space)
            .transpose()
            .map_err(error::harness)?,
        progress: false,
        shards,
    })
}

fn json_err(e: serde_json::Error) -> PyErr {
    error::harness(HarnessError::Json(e))
}

/// Search `shard` of `shards` of the falsifier over the scenario `scenario_text`
/// (budget, seed and space of the whole search), as falsify.json's text.
#[pyfunction]
#[pyo3(signature = (scenario_text, budget, shard=0, shards=1, seed=1, plant="ideal", space_text=None))]
#[allow(clippy::too_many_arguments)]
pub fn falsify_shard<'py>(
    py: Python<'py>,
    scenario_text: &str,
    budget: usize,
    shard: usize,
    shards: usize,
    seed: u64,
    plant: &str,
    space_text: Option<&str>,
) -> PyResult<Bound<'py, PyBytes>> {
    let s = uav_erg::scenario::Scenario::from_toml(scenario_text).map_err(error::param)?;
    let opts = options(budget, seed, shards, plant, space_text)?;
    let r = py
        .detach(move || falsify::falsify_shard(&s, &opts, shard, &|_| {}))
        .map_err(error::harness)?;
    Ok(PyBytes::new(py, &serde_json::to_vec(&r).map_err(json_err)?))
}

/// Merge the searches' falsify.json texts (every shard once, any order) into the
/// report of the whole search; with `out`, write falsify.json and falsify.png there.
/// Returns (falsify.json as a dict, the first counterexample as a scenario TOML or None).
#[pyfunction]
#[pyo3(signature = (parts, budget, shards, seed=1, plant="ideal", wall_clock_s=None, out=None))]
#[allow(clippy::too_many_arguments)]
pub fn falsify_merge<'py>(
    py: Python<'py>,
    parts: Vec<Vec<u8>>,
    budget: usize,
    shards: usize,
    seed: u64,
    plant: &str,
    wall_clock_s: Option<f64>,
    out: Option<PathBuf>,
) -> PyResult<(Bound<'py, PyAny>, Option<String>)> {
    let opts = options(budget, seed, shards, plant, None)?;
    let parts = parts
        .iter()
        .map(|p| serde_json::from_slice::<FalsifyReport>(p))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| error::invalid("parts", e, "must be falsify_shard's outputs"))?;
    let (report, first) = py
        .detach(move || -> Result<_, HarnessError> {
            let mut r = falsify::merge(parts, &opts)?;
            if let Some(w) = wall_clock_s {
                r.wall_clock_s = w;
            }
            if let Some(dir) = &out {
                falsify::write(dir, &r)?;
            }
            let first = r
                .first_counterexample()
                .map(falsify::counterexample_toml)
                .transpose()?;
            Ok((r, first))
        })
        .map_err(error::harness)?;
    let v = serde_json::to_value(&report).map_err(json_err)?;
    Ok((dict_of(py, &v)?.into_any(), first))
}
