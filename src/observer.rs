//! The disturbance observer (optional, `erg.observer_bandwidth` > 0): an estimate d^ of
//! the external acceleration on the translational dynamics p'' = g e3 - (T/m) R(q) e3 + d
//! from the measured velocity and the commanded thrust, fed forward in u of eq. 10
//! (`control::cascade_yaw_ff`: u = m (kp (p - w) + kd p' + g e3 + d^_f), d^_f the filtered
//! estimate below).
//!
//! First-order observer of bandwidth L [rad/s] without differentiating the velocity:
//! d^ = z + L v, z' = -L z - L (L v + a_m), a_m = g e3 - (T/m) R(q) e3 the modelled
//! acceleration, so that d^' = L (d - d^) (a first-order filter of d). z is integrated
//! exactly over a controller sample with (v, a_m) held (zero-order hold); a_m uses the
//! previous sample's thrust (clamped to [0, T_max] as the plant gets it) and attitude.
//!
//! **Output filter.** d^ = z + L v passes the velocity noise through at gain L, white,
//! into u (every sample's q_C jitters by it: `design::noise`). What is fed forward is
//! d^_f, d^ through a first-order low-pass of bandwidth L_f =
//! [`crate::params::OBSERVER_FILTER_RATIO`] L
//! (exact over a sample): d -> d^_f is L L_f / ((s + L)(s + L_f)), two real poles, so
//! the step response is monotone and |d - d^_f| never exceeds the jump (the robust
//! margin's contract below); the estimate lags by 1/L + 1/L_f instead of 1/L (+10 %),
//! and its noise is about the velocity noise's L n_v times sqrt((1 - b_f) / (1 + b_f)),
//! b_f = exp(-L_f h) (~sqrt(L_f h / 2): 0.1 at L = 2 rad/s, h = 1 ms); exactly:
//! `design::noise::estimate_std`.
//!
//! Guarantees (README "Disturbance observer"): with d^ = d the outer loop is the
//! nominal one, so the paper's margins hold again; what is left is the estimation error
//! d - d^_f (transients of the filters, the sensor noise left by the output filter,
//! motor lag), which is what the robust margin must cover (`disturbance_accel_max`
//! bounds |d - d^_f|).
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

use crate::params::OBSERVER_FILTER_RATIO as FILTER_RATIO;

/// A bound on |1 - H(j w)|, H the transfer d -> d^_f (module docs), at the angular
/// frequency `w` \[rad/s\]: |1 - H_1 H_f| <= |1 - H_1| + |1 - H_f| for the two first-order
/// stages of bandwidths L and L_f; 1 without the observer (`l` = 0).
pub fn residual_gain(l: f64, w: f64) -> f64 {
    if l <= 0.0 {
        return 1.0;
    }
    let stage = |c: f64| w / (w * w + c * c).sqrt();
    stage(l) + stage(FILTER_RATIO * l)
}

/// The filtered estimate's error to a unit step of d, (L_f e^(-L t) - L e^(-L_f t)) /
/// (L_f - L), is at most this times the first-order e^(-L t) (module docs).
pub const STEP_RESIDUAL_FACTOR: f64 = FILTER_RATIO / (FILTER_RATIO - 1.0);

/// The observer's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisturbanceObserver {
    /// L [rad/s].
    pub bandwidth: f64,
    z: Vector3<f64>,
    /// The first-order estimate z + L v.
    raw: Vector3<f64>,
    /// The fed-forward estimate, `raw` through the output filter.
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
            raw: Vector3::zeros(),
            estimate: Vector3::zeros(),
            a_model: None,
            v_prev: Vector3::zeros(),
        }
    }

    /// The length of [`Self::to_array`].
    pub const WORDS: usize = 15;

    /// The state as numbers (for saving): z, d^, d^_f, v_prev, a_model (NaN before the
    /// first command).
    pub fn to_array(&self) -> [f64; Self::WORDS] {
        let a = self.a_model.unwrap_or(Vector3::repeat(f64::NAN));
        let mut o = [0.0; Self::WORDS];
        let parts = [self.z, self.raw, self.estimate, self.v_prev, a];
        for (k, v) in parts.iter().enumerate() {
            o[3 * k..3 * k + 3].copy_from_slice(v.as_slice());
        }
        o
    }

    /// The observer of bandwidth L in the state [`Self::to_array`] gave.
    pub fn from_array(bandwidth: f64, s: &[f64; Self::WORDS]) -> Self {
        let v = |k: usize| Vector3::new(s[3 * k], s[3 * k + 1], s[3 * k + 2]);
        let a = v(4);
        DisturbanceObserver {
            bandwidth,
            z: v(0),
            raw: v(1),
            estimate: v(2),
            v_prev: v(3),
            a_model: a.x.is_finite().then_some(a),
        }
    }

    /// The current estimate d^_f fed forward [m/s^2] (through the output filter).
    pub fn estimate(&self) -> Vector3<f64> {
        self.estimate
    }

    /// The first-order estimate d^ = z + L v before the output filter [m/s^2].
    pub fn raw_estimate(&self) -> Vector3<f64> {
        self.raw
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
        self.raw = self.z + l * v;
        self.estimate = match self.a_model {
            None => self.raw,
            Some(_) => {
                let beta_f = (-FILTER_RATIO * l * dt).exp();
                beta_f * self.estimate + (1.0 - beta_f) * self.raw
            }
        };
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
