//! Imperfect sensing between the plant and the controller (a [`Sensor`] of the core's
//! closed loop, which keeps feeding the true state to the collision check):
//! - Gaussian noise per channel: p + n_p, v + n_v, q (x) exp(n_a / 2) (a small body-frame
//!   rotation, n_a ~ N(0, sigma_a^2 I)), omega + n_omega, drawn each controller sample;
//! - a transport delay of D whole controller samples: the controller at sample k gets
//!   the (noisy) measurement taken at sample k - D; before sample D it gets the first.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::collections::VecDeque;
use uav_erg::disturbance::SensingSpec;
use uav_erg::model::State;
use uav_erg::rng::SplitMix64;
use uav_erg::sim::Sensor;

#[derive(Debug, Clone)]
pub struct NoisyDelayed {
    spec: SensingSpec,
    rng: SplitMix64,
    /// The last D + 1 measurements, oldest first.
    buffer: VecDeque<State>,
}

impl NoisyDelayed {
    pub fn new(spec: &SensingSpec) -> Self {
        NoisyDelayed {
            spec: *spec,
            rng: SplitMix64::new(spec.seed),
            buffer: VecDeque::with_capacity(spec.delay_samples as usize + 1),
        }
    }

    fn noise3(&mut self, sigma: f64) -> Vector3<f64> {
        if sigma == 0.0 {
            return Vector3::zeros();
        }
        Vector3::new(self.rng.normal(), self.rng.normal(), self.rng.normal()) * sigma
    }

    /// The noisy measurement of x (no delay).
    pub fn noisy(&mut self, x: &State) -> State {
        let s = self.spec;
        let p = x.p + self.noise3(s.sigma_p);
        let v = x.v + self.noise3(s.sigma_v);
        let a = self.noise3(s.sigma_attitude_deg.to_radians());
        let q = if a == Vector3::zeros() {
            x.q
        } else {
            x.q * UnitQuaternion::from_scaled_axis(a)
        };
        let omega = x.omega + self.noise3(s.sigma_omega);
        State { p, v, q, omega }
    }
}

impl Sensor for NoisyDelayed {
    fn measure(&mut self, _t: f64, x: &State) -> State {
        let m = self.noisy(x);
        let d = self.spec.delay_samples as usize;
        if self.buffer.is_empty() {
            for _ in 0..d {
                self.buffer.push_back(m);
            }
        }
        self.buffer.push_back(m);
        if self.buffer.len() > d + 1 {
            self.buffer.pop_front();
        }
        *self.buffer.front().unwrap_or(&m)
    }
}

/// The rotation angle between two attitudes \[rad\] (for tests and reports).
pub fn angle_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    let d: Quaternion<f64> = a.quaternion().conjugate() * b.quaternion();
    2.0 * d.imag().norm().atan2(d.w.abs())
}
