//! Rotor health: an online estimate of each rotor's effectiveness eta_i in (0, 1] (the
//! fraction of its commanded thrust and reaction torque it delivers, SPEC section 16) from
//! what the flight controller knows: the commanded rotor forces c_i, the measured angular
//! rate, attitude and velocity, the vehicle (m, J, g) and the allocation matrix A.
//!
//! Model, per controller sample of length dt (the command c held over it):
//! - the rotor speed lags its command, w' = (w_cmd - w) / tau_m: in sqrt-force units
//!   u = sqrt(c) (k_f cancels), the mean of u^2 over the sample is the exact solution's
//!   (as the plant's motors), giving the modelled forces c^_i;
//! - the measured wrench over the sample: tau = J (omega_1 - omega_0) / dt +
//!   omega_m x J omega_m (omega_m the mean rate; the rotational dynamics
//!   J omega' + omega x J omega = tau) and T = b3_m . m (g e3 - (v_1 - v_0) / dt) (eq. 2
//!   along b3: the rotor-plane drag drops out), b3_m the mean thrust axis; minus the
//!   modelled drag (SPEC section 12, without wind): the rotor drag's moment at the hubs
//!   (a yaw damping -4 k_d w l^2 omega_z: 6 % of the yaw torque while the paper flight
//!   turns, if left out) and the frame drag along b3;
//! - (T, tau) = A diag(eta) c^, with A square and known: the delivered forces
//!   d = A^-1 (T, tau) give one equation per rotor, d_i = eta_i c^_i.
//!
//! Estimate: least squares with exponential forgetting, rotor by rotor (the equations
//! decouple through A^-1): eta_i = S_cd,i / S_cc,i with S_cd <- lambda S_cd + c^ d,
//! S_cc <- lambda S_cc + c^2, lambda = e^{-dt / T_f} (T_f = [`HealthConfig::memory_s`]).
//! That is recursive least squares with forgetting for a diagonal regressor. The finite
//! differences of omega and v are not differentiated noise in the estimate: their
//! forgetting-weighted sums telescope, so a rate noise sigma enters as ~ sigma / T_f.
//!
//! Convergence: after a step fault eta_i -> eta_f at constant command the error decays as
//! (1 - eta_f) e^{-t / T_f} (faster when the command rises to compensate): within 0.05
//! of a 0.7 fault after T_f ln 6 = 0.45 s at the default T_f = 0.25 s. Measured on the
//! quadrotor plant (`harness/tests/health.rs`, the paper flight, rotor 1 at 70 % from
//! t = 2 s): within 0.05 of 0.7 after 0.37 s, within 0.02 after 0.58 s, detected after
//! 0.23 s; the nominal 60 s flight stays within 1.2e-4 of 1; with the campaign's sensor
//! noise on what the estimator reads, within 0.093 of 1 (3 seeds), no detection.
//!
//! Detection rule: rotor i's fault is *detected* when its relative health
//! eta_i / max_j eta_j stays below 1 - [`HealthConfig::band`] (default 0.85) for
//! [`HealthConfig::confirm_s`] (default 0.1 s), after a warm-up of T_f; then latched
//! ([`HealthEstimator::detected`] gives the time). Relative, since a uniform loss of
//! thrust on all four rotors is indistinguishable from a heavier vehicle (mass mismatch
//! is not a rotor fault). For a step to 0.7 the rule fires about T_f ln 2 + 0.1 s = 0.27 s
//! after the fault. [`HealthEstimator::handled`] is the health the allocation should use: the
//! estimate for detected rotors, 1 for the others (PX4's "reported" vs "handled").
//!
//! Not modelled (biases): sensing delay (the command and the response are then
//! misaligned), inertia and mass mismatch (the latter cancels in the relative health),
//! unmodelled torques (rotor-drag yaw moment at speed, wind).
//!
//! # Example
//!
//! A vehicle hovering exactly on its commands is healthy:
//! ```
//! use uav_erg::allocation::Allocator;
//! use uav_erg::health::{HealthConfig, HealthEstimator};
//! use uav_erg::{model::State, params::Vehicle, rotors::MixerPriority};
//! let h = 0.225 * std::f64::consts::FRAC_1_SQRT_2;
//! let r = [[h, h], [-h, -h], [h, -h], [-h, h]];
//! let a = Allocator::new(&r, &[1.0, 1.0, -1.0, -1.0], 1.5e-5, 2.5e-7, 0.15, 9.81, MixerPriority::YawLast).unwrap();
//! let v = Vehicle::paper();
//! let x = State::at_rest(nalgebra::Vector3::zeros(), 0.0);
//! let mut est = HealthEstimator::new(&v, &a, HealthConfig::default(), &x);
//! for _ in 0..1000 {
//!     est.update(&x, &[v.m * v.g / 4.0; 4], 1e-3);
//! }
//! assert!(est.estimate().iter().all(|e| (e - 1.0).abs() < 1e-12));
//! assert_eq!(est.detected(), [None; 4]);
//! ```

use crate::allocation::Allocator;
use crate::model::{third_column, State};
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use crate::params::Vehicle;
use crate::rotors::RotorsSpec;
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

/// The estimator's tuning (the defaults are the ones the module doc states).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HealthConfig {
    /// Forgetting time constant T_f \[s\].
    pub memory_s: f64,
    /// Detection band: a fault when eta_i / max_j eta_j < 1 - band.
    pub band: f64,
    /// How long the relative health must stay below the band \[s\].
    pub confirm_s: f64,
    /// The motor time constant the controller assumes \[s\] (0: ideal motors).
    pub tau_m: f64,
    /// The rotors' k_f, rotor drag k_d and frame drag c_D (`[rotors]`), for the drag the
    /// rotors' wrench is measured without (k_d = 0 and c_D = 0: no drag model).
    pub k_f: f64,
    pub k_d: f64,
    pub c_d: [f64; 3],
}

impl HealthConfig {
    /// The defaults with the scenario's rotors (motor lag and drag).
    pub fn for_rotors(spec: &RotorsSpec) -> Self {
        HealthConfig {
            tau_m: spec.tau_m,
            k_f: spec.k_f,
            k_d: spec.k_d,
            c_d: spec.c_d,
            ..HealthConfig::default()
        }
    }
}

impl Default for HealthConfig {
    fn default() -> Self {
        HealthConfig {
            memory_s: 0.25,
            band: 0.15,
            confirm_s: 0.1,
            tau_m: 0.0,
            k_f: 1.0,
            k_d: 0.0,
            c_d: [0.0; 3],
        }
    }
}

/// Lowest estimate reported (the estimate is in (0, 1]).
pub const ETA_FLOOR: f64 = 1e-3;

/// The estimator's state.
#[derive(Debug, Clone, PartialEq)]
pub struct HealthEstimator {
    pub config: HealthConfig,
    m: f64,
    g: f64,
    j: Matrix3<f64>,
    a_inv: Matrix4<f64>,
    /// Hub positions (x_i, y_i), body frame.
    r: [[f64; 2]; 4],
    s_cd: [f64; 4],
    s_cc: [f64; 4],
    /// Modelled rotor speeds in sqrt-force units (None before the first command).
    u: Option<[f64; 4]>,
    prev: State,
    t: f64,
    below: [f64; 4],
    detected: [Option<f64>; 4],
    eta: [f64; 4],
}

impl HealthEstimator {
    /// Start at the measured state x0 (time 0), every rotor healthy.
    pub fn new(vehicle: &Vehicle, alloc: &Allocator, config: HealthConfig, x0: &State) -> Self {
        HealthEstimator {
            config,
            m: vehicle.m,
            g: vehicle.g,
            j: vehicle.j,
            a_inv: alloc.a_inv,
            r: core::array::from_fn(|i| [alloc.a[(2, i)], -alloc.a[(1, i)]]),
            s_cd: [0.0; 4],
            s_cc: [0.0; 4],
            u: None,
            prev: *x0,
            t: 0.0,
            below: [0.0; 4],
            detected: [None; 4],
            eta: [1.0; 4],
        }
    }

    /// The measured state x at the end of a sample of length dt over which the rotors
    /// were commanded the forces `f_cmd` \[N\] (the allocation's output).
    pub fn update(&mut self, x: &State, f_cmd: &[f64; 4], dt: f64) {
        self.update_in_wind(x, f_cmd, dt, &Vector3::zeros());
    }

    /// [`update`](Self::update) with the drag model's airspeed v - `wind` (world frame
    /// [m/s], an estimate the controller has, e.g. from its disturbance observer; zero
    /// wind is `update` bit for bit). The rotor drag's yaw moment -k_d sum_i w_i r_i x
    /// v_air depends on the airspeed once the rotor speeds differ (after a fault is
    /// handled): in 8 m/s wind ~0.08 N m, 1.2 N of a rotor's delivered force through
    /// A^-1's yaw row, if the wind is left out.
    pub fn update_in_wind(&mut self, x: &State, f_cmd: &[f64; 4], dt: f64, wind: &Vector3<f64>) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let u_cmd = f_cmd.map(|f| if f > 0.0 { f.sqrt() } else { 0.0 });
        let u0 = self.u.unwrap_or(u_cmd);
        // exact first-order lag over the sample: means of e^{-t/tau}, e^{-2t/tau}
        let (e, g1, g2) = if self.config.tau_m > 0.0 {
            let r = dt / self.config.tau_m;
            (
                (-r).exp(),
                -(-r).exp_m1() / r,
                -(-2.0 * r).exp_m1() / (2.0 * r),
            )
        } else {
            (0.0, 0.0, 0.0)
        };
        let mut c = [0.0; 4];
        let mut u_mean = [0.0; 4];
        let mut u1 = [0.0; 4];
        for i in 0..4 {
            let dev = u0[i] - u_cmd[i];
            c[i] = u_cmd[i] * u_cmd[i] + 2.0 * u_cmd[i] * dev * g1 + dev * dev * g2;
            u_mean[i] = u_cmd[i] + dev * g1;
            u1[i] = u_cmd[i] + dev * e;
        }
        self.u = Some(u1);
        // the wrench the rotors delivered over the sample
        let x0 = &self.prev;
        let w_m = 0.5 * (x0.omega + x.omega);
        let mut tau = self.j * (x.omega - x0.omega) / dt + w_m.cross(&(self.j * w_m));
        let b3 = third_column(x0.q.quaternion()) + third_column(x.q.quaternion());
        let b3 = b3 / b3.norm();
        let acc = (x.v - x0.v) / dt;
        let mut thrust = self.m * b3.dot(&(Vector3::new(0.0, 0.0, self.g) - acc));
        // the drag the rotors' wrench is measured without (no wind known): rotor drag
        // -k_d w_i (airspeed of hub i in the rotor plane) at the hubs, frame drag
        // -c_D |v| v along b3 (SPEC section 12)
        let cfg = &self.config;
        if cfg.k_d != 0.0 || cfg.c_d.iter().any(|&c| c != 0.0) {
            let v_mean = 0.5 * (x0.v + x.v);
            let v_body = if *wind == Vector3::zeros() {
                x0.q.inverse() * v_mean
            } else {
                x0.q.inverse() * (v_mean - wind)
            };
            let frame = -v_body.norm() * Vector3::from(cfg.c_d).component_mul(&v_body);
            thrust += frame.z;
            let w_per_u = 1.0 / cfg.k_f.sqrt();
            for (ri, ui) in self.r.iter().zip(&u_mean) {
                let r = Vector3::new(ri[0], ri[1], 0.0);
                let v = v_body + w_m.cross(&r);
                let h = -(cfg.k_d * ui * w_per_u) * Vector3::new(v.x, v.y, 0.0);
                tau -= r.cross(&h);
            }
        }
        let d = self.a_inv * Vector4::new(thrust, tau.x, tau.y, tau.z);
        let lambda = (-dt / self.config.memory_s).exp();
        let mut raw = [1.0; 4];
        for i in 0..4 {
            if d[i].is_finite() {
                self.s_cd[i] = lambda * self.s_cd[i] + c[i] * d[i];
                self.s_cc[i] = lambda * self.s_cc[i] + c[i] * c[i];
            }
            if self.s_cc[i] > 0.0 {
                raw[i] = self.s_cd[i] / self.s_cc[i];
            }
        }
        self.prev = *x;
        self.t += dt;
        self.eta = raw.map(|e| e.clamp(ETA_FLOOR, 1.0));
        // detection on the relative health
        let top = raw.iter().fold(0.0f64, |m, &e| m.max(e));
        let warm = self.t >= self.config.memory_s;
        for (i, e) in raw.iter().enumerate() {
            let low = top > 0.0 && e / top < 1.0 - self.config.band;
            self.below[i] = if warm && low { self.below[i] + dt } else { 0.0 };
            if self.detected[i].is_none() && self.below[i] >= self.config.confirm_s {
                self.detected[i] = Some(self.t);
            }
        }
    }

    /// The length of [`Self::to_array`].
    pub const WORDS: usize = 38;

    /// The state as numbers (for saving an FMU state): S_cd, S_cc (4 each), the modelled
    /// rotor speeds (4, NaN before the first command), the last measured state (p, v,
    /// q as w x y z, omega: 13), the time, the times below the band (4), the detection
    /// times (4, NaN: none), the estimate (4). The vehicle, the allocation and the
    /// configuration are not in it: [`Self::from_array`] takes them.
    pub fn to_array(&self) -> [f64; Self::WORDS] {
        let mut o = [0.0; Self::WORDS];
        let x = &self.prev;
        let q = x.q.quaternion();
        let u = self.u.unwrap_or([f64::NAN; 4]);
        let parts: [&[f64]; 10] = [
            &self.s_cd,
            &self.s_cc,
            &u,
            x.p.as_slice(),
            x.v.as_slice(),
            &[q.w, q.i, q.j, q.k],
            x.omega.as_slice(),
            &[self.t],
            &self.below,
            &self.detected.map(|d| d.unwrap_or(f64::NAN)),
        ];
        let mut k = 0;
        for part in parts {
            o[k..k + part.len()].copy_from_slice(part);
            k += part.len();
        }
        o[k..].copy_from_slice(&self.eta);
        o
    }

    /// The estimator in the state [`Self::to_array`] gave, for this vehicle, allocation
    /// and configuration (those [`Self::new`] was given).
    pub fn from_array(
        vehicle: &Vehicle,
        alloc: &Allocator,
        config: HealthConfig,
        s: &[f64; Self::WORDS],
    ) -> Self {
        let four = |k: usize| -> [f64; 4] { core::array::from_fn(|i| s[k + i]) };
        let v3 = |k: usize| Vector3::new(s[k], s[k + 1], s[k + 2]);
        let q = nalgebra::Quaternion::new(s[18], s[19], s[20], s[21]);
        let prev = State {
            p: v3(12),
            v: v3(15),
            // the saved quaternion is unit already: no renormalization
            q: nalgebra::UnitQuaternion::new_unchecked(q),
            omega: v3(22),
        };
        let mut e = HealthEstimator::new(vehicle, alloc, config, &prev);
        e.s_cd = four(0);
        e.s_cc = four(4);
        e.u = s[8].is_finite().then(|| four(8));
        e.t = s[25];
        e.below = four(26);
        e.detected = four(30).map(|d| d.is_finite().then_some(d));
        e.eta = four(34);
        e
    }

    /// The estimate eta_i in [[`ETA_FLOOR`], 1].
    pub fn estimate(&self) -> [f64; 4] {
        self.eta
    }

    /// The time since the start at which each rotor's fault was detected (None: none).
    pub fn detected(&self) -> [Option<f64>; 4] {
        self.detected
    }

    /// The health the allocation should use: the estimate for rotors whose fault was
    /// detected, 1 for the others.
    pub fn handled(&self) -> [f64; 4] {
        core::array::from_fn(|i| {
            if self.detected[i].is_some() {
                self.eta[i]
            } else {
                1.0
            }
        })
    }

    /// [`handled`](Self::handled) relative to the healthiest rotor: eta_i / max_j eta_j
    /// for detected rotors, 1 for the others. What a torque-balancing allocation needs
    /// when the estimate is biased by a factor common to every rotor (a mass mismatch
    /// scales every eta alike; the outer loop absorbs a uniform thrust loss).
    pub fn handled_relative(&self) -> [f64; 4] {
        let top = self.eta.iter().fold(0.0f64, |m, &e| m.max(e));
        core::array::from_fn(|i| {
            if self.detected[i].is_some() && top > 0.0 {
                (self.eta[i] / top).clamp(ETA_FLOOR, 1.0)
            } else {
                1.0
            }
        })
    }

    /// Time since the start \[s\].
    pub fn time(&self) -> f64 {
        self.t
    }
}
