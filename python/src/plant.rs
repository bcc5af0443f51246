//! The plants by name (`uav-erg fly --plant`'s values), for every function that flies.

use crate::error;
use clap::ValueEnum;
use pyo3::prelude::*;
use uav_erg_harness::plant::PlantKind;

/// The plant of a name (`uav-erg fly --plant`'s values).
pub fn plant_kind(name: &str) -> PyResult<PlantKind> {
    PlantKind::from_str(name, false).map_err(|_| {
        error::invalid(
            "plant",
            format!("{name:?} (known: {})", plant_names().join(", ")),
            "must be one of the plants of `uav-erg fly --plant`",
        )
    })
}

/// The plants `uav-erg fly --plant` offers.
#[pyfunction]
pub fn plant_names() -> Vec<&'static str> {
    PlantKind::value_variants()
        .iter()
        .map(|k| k.name())
        .collect()
}
