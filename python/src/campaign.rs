//! Campaigns: the harness's `campaign::run_range` (what `uav-erg campaign` runs, on a
//! range of case indices) with the GIL released, and the exact merge of shards that
//! ran elsewhere (the lines read back bit for bit, folded by the harness's
//! `campaign::aggregate`, written by `campaign::write`: the same bytes as the CLI's).

use crate::classes::{dict_of, json_loads};
use crate::error;
use crate::plant::plant_kind;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyList};
use std::path::PathBuf;
use uav_erg::params::ErgTuning;
use uav_erg_harness::campaign::{self, Aggregate, CampaignOptions, CaseLine};
use uav_erg_harness::HarnessError;

fn options(
    cases: u64,
    seed: u64,
    plant: &str,
    threads: usize,
    progress: bool,
) -> PyResult<CampaignOptions> {
    Ok(CampaignOptions {
        cases,
        plant: plant_kind(plant)?,
        seed,
        threads,
        out: PathBuf::new(),
        progress,
    })
}

fn json_err(e: serde_json::Error) -> PyErr {
    error::harness(HarnessError::Json(e))
}

/// A finished campaign (or shard): its case lines in case order and their aggregate.
#[pyclass(module = "uav_erg", frozen)]
pub struct Campaign {
    lines: Vec<CaseLine>,
    aggregate: Aggregate,
}

#[pymethods]
impl Campaign {
    /// `aggregate.json` as a dict.
    #[getter]
    fn aggregate<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        dict_of(
            py,
            &serde_json::to_value(&self.aggregate).map_err(json_err)?,
        )
        .map(Bound::into_any)
    }

    /// The case lines (`cases.jsonl`) as dicts.
    #[getter]
    fn cases<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for l in &self.lines {
            list.append(json_loads(
                py,
                &serde_json::to_string(l).map_err(json_err)?,
            )?)?;
        }
        Ok(list)
    }

    /// The exact bytes of `cases.jsonl` (one JSON line per case).
    fn jsonl<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let mut buf = Vec::with_capacity(self.lines.len() * 600);
        for l in &self.lines {
            serde_json::to_writer(&mut buf, l).map_err(json_err)?;
            buf.push(b'\n');
        }
        Ok(PyBytes::new(py, &buf))
    }

    /// Write `cases.jsonl` and `aggregate.json` into `out` (as `uav-erg campaign --out`).
    fn write(&self, out: PathBuf) -> PyResult<()> {
        campaign::write(&out, &self.lines, &self.aggregate).map_err(error::harness)
    }

    /// Merge shards' `cases.jsonl` bytes (in any order) into the campaign with seed
    /// `seed`: the lines sorted by case, checked to be cases `0..n` without gap or
    /// repeat, each with the seed `case_seed(seed, case)`, then aggregated as the CLI
    /// aggregates them. `threads` and `wall_clock_s` go into the aggregate as given.
    #[staticmethod]
    #[pyo3(signature = (parts, seed, plant="ideal", threads=1, wall_clock_s=0.0, first_case=0))]
    fn merge(
        py: Python<'_>,
        parts: Vec<Vec<u8>>,
        seed: u64,
        plant: &str,
        threads: usize,
        wall_clock_s: f64,
        first_case: u64,
    ) -> PyResult<Campaign> {
        let kind = plant_kind(plant)?;
        let lines = py.detach(move || -> Result<Vec<CaseLine>, String> {
            let mut lines = Vec::new();
            for part in &parts {
                for (k, raw) in part.split(|b| *b == b'\n').enumerate() {
                    if raw.is_empty() {
                        continue;
                    }
                    let l: CaseLine = serde_json::from_slice(raw)
                        .map_err(|e| format!("shard line {}: {e}", k + 1))?;
                    lines.push(l);
                }
            }
            lines.sort_by_key(|l| l.case);
            for (i, l) in lines.iter().enumerate() {
                let want = first_case + i as u64;
                if l.case != want {
                    return Err(format!(
                        "case {} where case {want} was expected (a shard is missing or repeated)",
                        l.case
                    ));
                }
                if l.seed != campaign::case_seed(seed, l.case) {
                    return Err(format!(
                        "case {} has seed {}, not case_seed({seed}, {})",
                        l.case, l.seed, l.case
                    ));
                }
            }
            Ok(lines)
        });
        let lines =
            lines.map_err(|m| error::invalid("parts", m, "must be the shards of one campaign"))?;
        let opts = options(lines.len() as u64, seed, kind.name(), threads, false)?;
        let aggregate = campaign::aggregate(&lines, &opts, threads, wall_clock_s);
        Ok(Campaign { lines, aggregate })
    }

    fn __len__(&self) -> usize {
        self.lines.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Campaign(cases={}, seed={}, plant={:?}, reached={})",
            self.aggregate.cases, self.aggregate.seed, self.aggregate.plant, self.aggregate.reached
        )
    }
}

/// An `[erg]` table (as in a scenario file) as the core's `ErgTuning`: the kappas,
/// `horizon_s` and `kappa_terminal` may be omitted (the margin kind's defaults,
/// `default_kappas`), every other key is required.
fn erg_tuning(py: Python<'_>, d: &Bound<'_, PyAny>) -> PyResult<ErgTuning> {
    let text: String = py.import("json")?.call_method1("dumps", (d,))?.extract()?;
    serde_json::from_str(&text).map_err(|e| {
        error::invalid(
            "erg",
            e,
            "must be an [erg] table (every key of ErgTuning; the kappas, horizon_s and kappa_terminal may be omitted: the margin kind's defaults)",
        )
    })
}

/// Run cases `first_case .. first_case + cases` of the campaign with seed `seed`, as
/// `uav-erg campaign` runs them (threads = 0: all cores), with the GIL released.
/// `erg`: an `[erg]` table (dict) used in every case instead of the paper's tuning (a
/// validation campaign of a tuning; `{..., "dsm": "trajectory"}` without kappas is the
/// tuning `uav-erg campaign --dsm trajectory` draws with).
#[pyfunction]
#[pyo3(name = "campaign", signature = (cases, seed=1, first_case=0, plant="ideal", threads=0, progress=false, erg=None))]
#[allow(clippy::too_many_arguments)]
pub fn run(
    py: Python<'_>,
    cases: u64,
    seed: u64,
    first_case: u64,
    plant: &str,
    threads: usize,
    progress: bool,
    erg: Option<&Bound<'_, PyAny>>,
) -> PyResult<Campaign> {
    if cases == 0 {
        return Err(error::invalid("cases", 0, "must be >= 1"));
    }
    let opts = options(cases, seed, plant, threads, progress)?;
    let tuning = match erg {
        None => None,
        Some(d) => Some(erg_tuning(py, d)?),
    };
    let (lines, aggregate) = py
        .detach(move || campaign::run_range_tuned(&opts, first_case, tuning.as_ref()))
        .map_err(error::harness)?;
    Ok(Campaign { lines, aggregate })
}

/// The seed of case `case` of the campaign with seed `seed` (the harness's `case_seed`).
#[pyfunction]
pub fn case_seed(seed: u64, case: u64) -> u64 {
    campaign::case_seed(seed, case)
}
