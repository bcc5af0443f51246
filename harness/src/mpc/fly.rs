//! The closed loop with the MPC governor in place of the ERG: the core's own loop
//! (`uav_erg::sim::fly_with`, through the [`Navigator`] trait), so that the metrics,
//! the actuator saturation and the "reached" rule are exactly those of the ERG's flights.

use super::{MpcConfig, MpcError, MpcGovernor, MpcStats};
use uav_erg::design::Design;
use uav_erg::erg::{Navigator, Reference, StepOutput};
use uav_erg::model::{Plant, State};
use uav_erg::scenario::Scenario;
use uav_erg::sim::{fly_with, Geometry, Sample, Summary};

/// The MPC governor as a [`Navigator`]. The trait's step cannot fail; a solver error
/// (clarabel refusing a data update) is kept, the previous plan flown on, and the
/// error returned by [`MpcNav::finish`] after the flight.
pub struct MpcNav {
    pub gov: MpcGovernor,
    /// Whether the last step ran a QP solve (a knot; failed solves included).
    pub last_planned: bool,
    error: Option<MpcError>,
}

impl MpcNav {
    pub fn new(design: &Design, x0: &State, cfg: MpcConfig) -> Result<MpcNav, MpcError> {
        Ok(MpcNav {
            gov: MpcGovernor::new(design, x0, cfg)?,
            last_planned: false,
            error: None,
        })
    }

    /// The flight's counters, or the first solver error.
    pub fn finish(self) -> Result<MpcStats, MpcError> {
        match self.error {
            Some(e) => Err(e),
            None => Ok(self.gov.stats),
        }
    }
}

impl Navigator for MpcNav {
    fn step(&mut self, design: &Design, x: &State, reference: &Reference) -> StepOutput {
        let solves = self.gov.stats.solves;
        let out = match self.gov.step(x, reference) {
            Ok(s) => s.out,
            Err(e) => {
                self.error.get_or_insert(e);
                self.gov.hold(design, x)
            }
        };
        self.last_planned = self.gov.stats.solves != solves;
        out
    }
}

/// Fly `scenario` with the MPC reference governor. Wall clock 0 (the caller times it).
pub fn fly_mpc<P: Plant, G: Geometry>(
    scenario: &Scenario,
    design: &Design,
    cfg: MpcConfig,
    plant: &mut P,
    geometry: &mut G,
    plant_name: &str,
    on_sample: impl FnMut(&Sample),
) -> Result<(Summary, MpcStats), MpcError> {
    let mut nav = MpcNav::new(design, &plant.state(), cfg)?;
    let summary = fly_with(
        scenario, design, plant, geometry, &mut nav, plant_name, on_sample,
    )?;
    Ok((summary, nav.finish()?))
}
