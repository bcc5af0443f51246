//! The disturbance observer (optional, `erg.observer_bandwidth` > 0): an estimate d^ of
//! the external acceleration on the translational dynamics p'' = g e3 - (T/m) R(q) e3 + d
//! from the measured velocity and the commanded thrust, fed forward in u of eq. 10
//! (`control::cascade_yaw_ff`: u = m (kp (p - w) + kd p' + g e3 + d^)).
//!
//! First-order observer of bandwidth L [rad/s] without differentiating the velocity:
//! d^ = z + L v, z' = -L z - L (L v + a_m), a_m = g e3 - (T/m) R(q) e3 the modelled
//! acceleration, so that d^' = L (d - d^) (a first-order filter of d). z is integrated
//! exactly over a controller sample with (v, a_m) held (zero-order hold); a_m uses the
//! previous sample's thrust (clamped to [0, T_max] as the plant gets it) and attitude.
//!
//! Guarantees (README "Disturbance observer"): with d^ = d the outer loop is the
//! nominal one, so the paper's margins hold again; what is left is the estimation error
//! d - d^ (transients of the filter, sensor noise L n_v, motor lag), which is what the
//! robust margin must cover (`disturbance_accel_max` bounds |d - d^|).
//!
//! # Example
//!
//! Without a command yet, the estimate starts at zero:
//! ```
//! use uav_erg::observer::DisturbanceObserver;
//! let obs = DisturbanceObserver::new(5.0);
//! assert_eq!(obs.estimate(), nalgebra::Vector3::zeros());
//! assert_eq!(DisturbanceObserver::from_array(5.0, &obs.to_array()), obs);
//! ```

use crate::design::Design;
use crate::erg::{Governor, Navigator, Reference, StepOutput};
use crate::model::{third_column, State};
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use nalgebra::Vector3;

/// The observer's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisturbanceObserver {
    /// L [rad/s].
    pub bandwidth: f64,
    z: Vector3<f64>,
    estimate: Vector3<f64>,
    /// The modelled acceleration of the last command (None before the first).
    a_model: Option<Vector3<f64>>,
    v_prev: Vector3<f64>,
}

impl DisturbanceObserver {
    pub fn new(bandwidth: f64) -> Self {
        DisturbanceObserver {
            bandwidth,
            z: Vector3::zeros(),
            estimate: Vector3::zeros(),
            a_model: None,
            v_prev: Vector3::zeros(),
        }
    }

    /// The state as numbers (for saving): z, d^, v_prev, a_model (NaN before the first
    /// command).
    pub fn to_array(&self) -> [f64; 12] {
        let a = self.a_model.unwrap_or(Vector3::repeat(f64::NAN));
        let mut o = [0.0; 12];
        for (k, v) in [self.z, self.estimate, self.v_prev, a].iter().enumerate() {
            o[3 * k..3 * k + 3].copy_from_slice(v.as_slice());
        }
        o
    }

    /// The observer of bandwidth L in the state [`Self::to_array`] gave.
    pub fn from_array(bandwidth: f64, s: &[f64; 12]) -> Self {
        let v = |k: usize| Vector3::new(s[3 * k], s[3 * k + 1], s[3 * k + 2]);
        let a = v(3);
        DisturbanceObserver {
            bandwidth,
            z: v(0),
            estimate: v(1),
            v_prev: v(2),
            a_model: a.x.is_finite().then_some(a),
        }
    }

    /// The current estimate d^ [m/s^2].
    pub fn estimate(&self) -> Vector3<f64> {
        self.estimate
    }

    /// Advance over one sample of length dt to the measured velocity v (the modelled
    /// acceleration of the previous command held over the sample).
    pub fn update(&mut self, v: &Vector3<f64>, dt: f64) {
        let l = self.bandwidth;
        match self.a_model {
            None => self.z = -l * v, // d^ = 0 at the start
            Some(a) => {
                let beta = (-l * dt).exp();
                self.z = beta * self.z - (1.0 - beta) * (l * self.v_prev + a);
            }
        }
        self.v_prev = *v;
        self.estimate = self.z + l * v;
    }

    /// Remember the command the plant gets now: thrust T (clamped to [0, T_max]) along
    /// -b3 of the attitude q.
    pub fn commanded(&mut self, design: &Design, thrust: f64, x: &State) {
        let v = &design.params.vehicle;
        let t = thrust.clamp(0.0, design.params.limits.t_max);
        let b3 = third_column(x.q.quaternion());
        self.a_model = Some(Vector3::new(0.0, 0.0, v.g) - (t / v.m) * b3);
    }
}

/// The ERG with the disturbance observer's estimate fed forward.
#[derive(Debug, Clone, Copy)]
pub struct Observed {
    pub gov: Governor,
    pub obs: DisturbanceObserver,
}

impl Observed {
    pub fn new(gov: Governor, bandwidth: f64) -> Self {
        Observed {
            gov,
            obs: DisturbanceObserver::new(bandwidth),
        }
    }
}

impl Navigator for Observed {
    fn step(&mut self, design: &Design, x: &State, reference: &Reference) -> StepOutput {
        let e = &design.params.erg;
        self.obs.update(&x.v, e.erg_step);
        let out = self.gov.step_ff(design, x, reference, &self.obs.estimate());
        self.obs.commanded(design, out.thrust, x);
        out
    }
}
