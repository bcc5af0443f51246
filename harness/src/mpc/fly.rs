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
/// error returned by [`fly_mpc`] after the flight.
struct Nav<'a> {
    gov: &'a mut MpcGovernor,
    error: Option<MpcError>,
}

impl Navigator for Nav<'_> {
    fn step(&mut self, design: &Design, x: &State, reference: &Reference) -> StepOutput {
        match self.gov.step(x, reference) {
            Ok(s) => s.out,
            Err(e) => {
                self.error.get_or_insert(e);
                self.gov.hold(design, x)
            }
        }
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
    let mut gov = MpcGovernor::new(design, &plant.state(), cfg)?;
    let mut nav = Nav {
        gov: &mut gov,
        error: None,
    };
    let summary = fly_with(
        scenario, design, plant, geometry, &mut nav, plant_name, on_sample,
    )?;
    if let Some(e) = nav.error {
        return Err(e);
    }
    Ok((summary, gov.stats))
}
