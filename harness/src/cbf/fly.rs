//! The closed loop with the CBF filter: the core's own loop (`uav_erg::sim::fly_with`,
//! through the [`Navigator`] trait), so that the metrics (every violation kind), the
//! actuator saturation and the "reached" rule are exactly those of the ERG's and the
//! MPC's flights.

use super::{CbfConfig, CbfError, CbfFilter, CbfStats};
use uav_erg::design::Design;
use uav_erg::erg::{Navigator, Reference, StepOutput};
use uav_erg::model::{Plant, State};
use uav_erg::scenario::Scenario;
use uav_erg::sim::{fly_with, Geometry, Sample, Summary};

/// The filter as a [`Navigator`]. The trait's step cannot fail; a solver error
/// (clarabel refusing a data update) is kept, the previous filtered acceleration held,
/// and the error returned by [`CbfNav::finish`] after the flight.
pub struct CbfNav {
    pub filter: CbfFilter,
    error: Option<CbfError>,
}

impl CbfNav {
    pub fn new(design: &Design, x0: &State, cfg: CbfConfig) -> Result<CbfNav, CbfError> {
        Ok(CbfNav {
            filter: CbfFilter::new(design, x0, cfg)?,
            error: None,
        })
    }

    /// The flight's counters, or the first solver error.
    pub fn finish(self) -> Result<CbfStats, CbfError> {
        match self.error {
            Some(e) => Err(e),
            None => Ok(self.filter.stats),
        }
    }
}

impl Navigator for CbfNav {
    fn step(&mut self, _design: &Design, x: &State, reference: &Reference) -> StepOutput {
        match self.filter.step(x, reference) {
            Ok(s) => s.out,
            Err(e) => {
                self.error.get_or_insert(e);
                self.filter.hold(x)
            }
        }
    }
}

/// Fly `scenario` with the CBF filter. Wall clock 0 (the caller times it).
pub fn fly_cbf<P: Plant, G: Geometry>(
    scenario: &Scenario,
    design: &Design,
    cfg: CbfConfig,
    plant: &mut P,
    geometry: &mut G,
    plant_name: &str,
    on_sample: impl FnMut(&Sample),
) -> Result<(Summary, CbfStats), CbfError> {
    let mut nav = CbfNav::new(design, &plant.state(), cfg)?;
    let summary = fly_with(
        scenario, design, plant, geometry, &mut nav, plant_name, on_sample,
    )?;
    Ok((summary, nav.finish()?))
}
