//! Wind models behind one trait, as RotorPy's `wind_template.py`: `update(t, position)`
//! returns the wind velocity (world frame, z down) [m/s]. The plant's aerodynamics see
//! the airspeed v - wind.

use super::dryden::DrydenWind;
use nalgebra::Vector3;
use uav_erg::disturbance::WindSpec;

pub trait Wind {
    /// The wind velocity at time t \[s\] at `position` (world) [m/s]; called with
    /// non-decreasing t.
    fn update(&mut self, t: f64, position: &Vector3<f64>) -> Vector3<f64>;
}

/// A constant, uniform wind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstantWind(pub Vector3<f64>);

impl Wind for ConstantWind {
    fn update(&mut self, _t: f64, _position: &Vector3<f64>) -> Vector3<f64> {
        self.0
    }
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
