//! Wind models behind one trait, as RotorPy's `wind_template.py`: `update(t, position)`
//! returns the wind velocity (world frame, z down) [m/s]. The plant's aerodynamics see
//! the airspeed v - wind.

use nalgebra::Vector3;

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
