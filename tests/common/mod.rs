//! Helpers shared by the core's test targets that fly the nominal closed loop with a
//! held reference (`tests/safety_logic.rs`, `tests/fast.rs`): what "a constraint is
//! broken" means at a state and how long a held loop keeps every constraint.
#![allow(dead_code)] // each target uses its part

use nalgebra::{UnitQuaternion, Vector3};
use uav_erg::control::cascade_yaw;
use uav_erg::design::Design;
use uav_erg::model::{IdealPlant, Plant, State};
use uav_erg::sim::saturate;

/// The controller's (and the plant's) sample period \[s\].
pub const DT: f64 = 1e-3;

/// Whether the controller's commands (thrust, torque, attitude error) or the position
/// (walls, spheres) break a constraint of the design at x with (w, q_theta) applied.
pub fn broken(d: &Design, x: &State, w: &Vector3<f64>, q_theta: &UnitQuaternion<f64>) -> bool {
    let p = &d.params;
    let c = cascade_yaw(&p.vehicle, &p.gains, x, w, q_theta);
    c.thrust > p.limits.t_max
        || c.torque.norm() > p.limits.tau_max
        || c.alpha_err > p.limits.dalpha
        || p.walls.iter().any(|wl| wl.distance(&x.p) < 0.0)
        || p.spheres.iter().any(|s| s.distance(&x.p) < 0.0)
}

/// The first time \[s\] at which the nominal closed loop from x with (w, q_theta) held
/// breaks a constraint of the design ([`broken`]), within `seconds`.
pub fn held_loop_violation(
    d: &Design,
    x: &State,
    w: &Vector3<f64>,
    q_theta: &UnitQuaternion<f64>,
    seconds: f64,
) -> Option<f64> {
    let p = &d.params;
    let mut plant = IdealPlant::new(&p.vehicle, *x, DT);
    for k in 0..(seconds / DT).round() as usize {
        let xs = plant.state();
        if broken(d, &xs, w, q_theta) {
            return Some(k as f64 * DT);
        }
        let c = cascade_yaw(&p.vehicle, &p.gains, &xs, w, q_theta);
        plant.advance(
            &saturate(c.thrust, c.torque, p.limits.t_max, p.limits.tau_max),
            DT,
        );
    }
    None
}
