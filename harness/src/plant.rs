//! Choosing a plant and a geometry checker (flying a scenario on them:
//! [`crate::flight`]).
//!
//! Both plants are checked with the same geometry so that their distances, violations
//! and first-contact times compare like with like. Static dispatch through two small
//! enums ([`AnyPlant`], [`AnyGeometry`]) keeps `uav_erg::sim::fly` generic and
//! monomorphic; adding a plant is one variant and one match arm.

use crate::error::HarnessError;
use uav_erg::model::{Command, IdealPlant, Plant, State};
use uav_erg::scenario::Scenario;
use uav_erg::sim::{BallGeometry, Geometry};

/// The plants the command line offers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlantKind {
    /// Eq. 2 integrated by RK4 (the core's `IdealPlant`).
    Ideal,
    /// A rapier3d-f64 rigid body.
    Rapier,
    /// The rapier body driven by four rotors: mixer, motor lag, drag (SPEC section 12).
    Quadrotor,
}

impl PlantKind {
    pub fn name(self) -> &'static str {
        match self {
            PlantKind::Ideal => "ideal",
            PlantKind::Rapier => "rapier",
            PlantKind::Quadrotor => "quadrotor",
        }
    }
}

/// The scenario as flown on `kind`: on the quadrotor plant, a scenario without
/// `[rotors]` declares the rotors the plant flies (`Scenario::rotors_flown`, the
/// paper's), so that its design certifies them and no row about them vanishes (issue
/// 32); otherwise the scenario as it is.
pub fn as_flown(scenario: &Scenario, kind: PlantKind) -> std::borrow::Cow<'_, Scenario> {
    if kind == PlantKind::Quadrotor && scenario.rotors.is_none() {
        let mut s = scenario.clone();
        s.rotors = Some(scenario.rotors_flown());
        std::borrow::Cow::Owned(s)
    } else {
        std::borrow::Cow::Borrowed(scenario)
    }
}

/// The design parameters for a flight on `kind`: the quadrotor plant declares its
/// rotors (`Scenario::params_with_rotors`: the certificate is measured on them), the
/// ideal and rapier bodies do not (`Scenario::params`). The plant flown is the plant
/// the certificate covers.
pub fn params_for(scenario: &Scenario, kind: PlantKind) -> uav_erg::params::Params {
    if kind == PlantKind::Quadrotor {
        scenario.params_with_rotors()
    } else {
        scenario.params()
    }
}

/// One of the plants, behind the core's [`Plant`] trait.
pub enum AnyPlant {
    Ideal(Box<IdealPlant>),
    Rapier(Box<crate::rapier_plant::RapierPlant>),
    Quadrotor(Box<crate::quad::QuadrotorPlant>),
}

impl AnyPlant {
    /// Build `kind` for the scenario, starting at `scenario.initial_state()`.
    pub fn new(kind: PlantKind, scenario: &Scenario) -> Result<AnyPlant, HarnessError> {
        match kind {
            PlantKind::Ideal => {
                let vehicle = scenario.params().vehicle;
                Ok(AnyPlant::Ideal(Box::new(IdealPlant::new(
                    &vehicle,
                    scenario.initial_state(),
                    scenario.sim.plant_step_s,
                ))))
            }
            PlantKind::Rapier => Ok(AnyPlant::Rapier(Box::new(
                crate::rapier_plant::RapierPlant::new(scenario)?,
            ))),
            PlantKind::Quadrotor => Ok(AnyPlant::Quadrotor(Box::new(
                crate::quad::QuadrotorPlant::new(scenario)?,
            ))),
        }
    }
}

impl Plant for AnyPlant {
    fn state(&self) -> State {
        match self {
            AnyPlant::Ideal(p) => p.state(),
            AnyPlant::Rapier(p) => p.state(),
            AnyPlant::Quadrotor(p) => p.state(),
        }
    }

    fn advance(&mut self, cmd: &Command, dt: f64) {
        match self {
            AnyPlant::Ideal(p) => p.advance(cmd, dt),
            AnyPlant::Rapier(p) => p.advance(cmd, dt),
            AnyPlant::Quadrotor(p) => p.advance(cmd, dt),
        }
    }

    fn models_actuators(&self) -> bool {
        matches!(self, AnyPlant::Quadrotor(_))
    }
}

/// The geometry checker: parry's, for both plants.
pub enum AnyGeometry {
    /// The core's analytic ball geometry (kept for comparison and as a fallback).
    Ball(BallGeometry),
    Parry(Box<crate::collision::ParryGeometry>),
}

impl AnyGeometry {
    /// The geometry every `fly` run uses: parry's, on the scenario's walls, spheres and
    /// vehicle shape.
    pub fn for_scenario(scenario: &Scenario) -> AnyGeometry {
        AnyGeometry::Parry(Box::new(crate::collision::ParryGeometry::for_scenario(
            scenario,
        )))
    }
}

impl Geometry for AnyGeometry {
    fn distances(&mut self, t: f64, x: &State) -> (f64, f64) {
        match self {
            AnyGeometry::Ball(g) => g.distances(t, x),
            AnyGeometry::Parry(g) => g.distances(t, x),
        }
    }

    fn first_contact(&self) -> Option<f64> {
        match self {
            AnyGeometry::Ball(g) => g.first_contact(),
            AnyGeometry::Parry(g) => g.first_contact(),
        }
    }
}
