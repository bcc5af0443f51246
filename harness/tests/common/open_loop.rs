//! The open-loop fixture shared by the rapier and quadrotor validation tests: an initial
//! state, a command schedule held over steps of HOLD, its runner and an order fit.
#![allow(dead_code)]

use nalgebra::Vector3;
use uav_erg::model::{Command, Plant, State};
use uav_erg::params::Vehicle;

pub fn initial() -> State {
    let mut x = State::at_rest(Vector3::new(0.5, -1.0, -2.0), 0.3);
    x.v = Vector3::new(0.6, -0.3, 0.2);
    x.omega = Vector3::new(0.5, -0.4, 0.9);
    x
}

/// Hover thrust +-15 % and sinusoidal torques: inside every rotor's range.
pub fn schedule(v: &Vehicle, t: f64) -> Command {
    use std::f64::consts::TAU;
    Command {
        thrust: v.m * v.g * (1.0 + 0.15 * (TAU * 0.9 * t).sin()),
        torque: Vector3::new(
            4e-3 * (TAU * 0.6 * t).sin(),
            3e-3 * (TAU * 0.8 * t).cos(),
            2e-3 * (TAU * 0.4 * t + 0.5).sin(),
        ),
    }
}

pub const HOLD: f64 = 8e-3;
pub const HOLDS: usize = 200; // 1.6 s

pub fn run_open_loop<P: Plant>(plant: &mut P, v: &Vehicle) -> State {
    for k in 0..HOLDS {
        plant.advance(&schedule(v, k as f64 * HOLD), HOLD);
    }
    plant.state()
}

/// Least-squares slope of log(e) against log(h).
pub fn order(h: &[f64], e: &[f64]) -> f64 {
    let n = h.len() as f64;
    let (x, y): (Vec<f64>, Vec<f64>) = h.iter().zip(e).map(|(h, e)| (h.ln(), e.ln())).unzip();
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}
