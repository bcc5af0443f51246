//! Disturbances and imperfections (SPEC sections 11-12), the physics behind the core's
//! scenario data ([`uav_erg::disturbance`]):
//! - [`wind`]: the [`wind::Wind`] trait (`update(t, position)`, as RotorPy's) and
//!   constant wind; [`dryden`]: the Dryden wind (MIL-F-8785C shaping filters, exact
//!   discretization); [`AnyWind`]: the scenario's wind, one of the two;
//! - [`sensing`]: noise and transport delay between the plant and the controller
//!   (a [`uav_erg::sim::Sensor`]);
//! - [`mismatch`]: the plant's scenario with mass, inertia, arm length and k_f scaled
//!   (the controller keeps the nominal one);
//! - [`fault`]: rotor efficiencies over time;
//! - [`DisturbedPlant`]: any plant with the wind and the faults applied before each step.
//!
//! Wind and faults need the quadrotor plant (the ideal and rapier plants have no
//! aerodynamics and no rotors); asking for them on another plant is an error.

pub mod dryden;
pub mod fault;
pub mod mismatch;
pub mod sensing;
pub mod wind;

use crate::plant::{AnyPlant, PlantKind};
use crate::HarnessError;
use dryden::DrydenWind;
use nalgebra::Vector3;
use uav_erg::design::Design;
use uav_erg::disturbance::WindSpec;
use uav_erg::erg::{Direct, Governor, Navigator};
use uav_erg::model::{Command, Plant, State};
use uav_erg::observer::Observed;
use uav_erg::scenario::Scenario;
use uav_erg::sim::{self, Geometry, Sample, Summary};
use wind::{ConstantWind, Wind};

/// No wind, exact sensing, no mismatch, no faults, no observer: the core's nominal
/// closed loop (`sim::fly`).
pub fn is_nominal(s: &Scenario) -> bool {
    s.wind.is_none()
        && s.sensing.is_exact()
        && s.mismatch.is_none()
        && s.faults.is_empty()
        && s.erg.observer_bandwidth == 0.0
}

/// Wind, faults and the rotor mismatch factors need the quadrotor plant.
pub fn check_plant(s: &Scenario, plant: PlantKind) -> Result<(), HarnessError> {
    if plant == PlantKind::Quadrotor {
        return Ok(());
    }
    let reason = if s.wind.is_some() {
        "[wind] needs --plant quadrotor (the other plants have no aerodynamics)"
    } else if !s.faults.is_empty() {
        "[[faults]] needs --plant quadrotor (the other plants have no rotors)"
    } else if s.mismatch.arm_length != 1.0 || s.mismatch.k_f != 1.0 {
        "mismatch.arm_length and mismatch.k_f need --plant quadrotor"
    } else {
        return Ok(());
    };
    Err(HarnessError::Plant {
        plant: plant.name(),
        reason: reason.into(),
    })
}

/// Fly with the scenario's disturbances: the plant (already built from
/// [`mismatch::plant_scenario`]) wrapped in [`DisturbedPlant`], the controller fed by
/// [`sensing::NoisyDelayed`]. Returns the summary and the plant back.
pub fn fly_disturbed<G: Geometry>(
    scenario: &Scenario,
    design: &Design,
    plant: AnyPlant,
    geometry: &mut G,
    erg: bool,
    plant_name: &str,
    on_sample: impl FnMut(&Sample),
) -> Result<(Summary, AnyPlant), HarnessError> {
    let wind = scenario.wind.as_ref().map(AnyWind::from_spec);
    let mut dp = DisturbedPlant::new(plant, wind, fault::Faults(scenario.faults.clone()));
    let mut sensor = sensing::NoisyDelayed::new(&scenario.sensing);
    let mut gov = Governor::new(design, &dp.state(), None)?;
    let bandwidth = design.params.erg.observer_bandwidth;
    let fly = |mut nav: &mut dyn Navigator| {
        sim::fly_sensed(
            scenario,
            design,
            &mut dp,
            geometry,
            &mut nav,
            &mut sensor,
            plant_name,
            on_sample,
        )
    };
    let summary = if erg && bandwidth > 0.0 {
        fly(&mut Observed::new(gov, bandwidth))?
    } else if erg {
        fly(&mut gov)?
    } else {
        fly(&mut Direct)?
    };
    Ok((summary, dp.inner))
}

/// The scenario's wind: constant, or constant plus Dryden turbulence.
#[derive(Debug, Clone)]
pub enum AnyWind {
    Constant(ConstantWind),
    Dryden(Box<DrydenWind>),
}

impl AnyWind {
    pub fn from_spec(spec: &WindSpec) -> AnyWind {
        let mean = Vector3::from(spec.mean);
        match &spec.turbulence {
            None => AnyWind::Constant(ConstantWind(mean)),
            Some(t) => AnyWind::Dryden(Box::new(DrydenWind::new(mean, t, spec.seed))),
        }
    }
}

impl Wind for AnyWind {
    fn update(&mut self, t: f64, position: &Vector3<f64>) -> Vector3<f64> {
        match self {
            AnyWind::Constant(w) => w.update(t, position),
            AnyWind::Dryden(w) => w.update(t, position),
        }
    }
}

/// A plant with the scenario's wind and rotor faults (quadrotor plant).
pub struct DisturbedPlant {
    pub inner: AnyPlant,
    pub wind: Option<AnyWind>,
    pub faults: fault::Faults,
    t: f64,
}

impl DisturbedPlant {
    pub fn new(inner: AnyPlant, wind: Option<AnyWind>, faults: fault::Faults) -> Self {
        DisturbedPlant {
            inner,
            wind,
            faults,
            t: 0.0,
        }
    }
}

impl Plant for DisturbedPlant {
    fn state(&self) -> State {
        self.inner.state()
    }

    /// The wind at the current time and position and the rotor efficiencies are held
    /// over the controller sample (turbulence bandwidth << the 1 kHz sample rate).
    fn advance(&mut self, cmd: &Command, dt: f64) {
        if let AnyPlant::Quadrotor(q) = &mut self.inner {
            if let Some(w) = &mut self.wind {
                let p = q.state().p;
                q.wind = Wind::update(w, self.t, &p);
            }
            q.efficiency = self.faults.at(self.t);
        }
        self.inner.advance(cmd, dt);
        self.t += dt;
    }

    fn models_actuators(&self) -> bool {
        self.inner.models_actuators()
    }
}
