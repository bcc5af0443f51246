//! The forces on the body from its rotors and the air (SPEC section 12), body frame, as
//! RotorPy's `Multirotor.compute_body_wrench` with k_z = k_h = k_flap = 0:
//! - rotor i's thrust -eta_i k_f w_i^2 b3 at its hub r_i;
//! - its reaction torque eta_i s_i k_m w_i^2 about b3;
//! - its rotor drag (H-force) -k_d w_i v_i,plane at the hub, v_i = v_air + omega x r_i the
//!   hub's airspeed and v_i,plane its part in the rotor plane (RotorPy's `rotor_drag_matrix`
//!   diag(k_d, k_d, k_z) with k_z = 0);
//! - the frame's parasitic drag -diag(c_D) |v_air| v_air at the centre of mass.
//!
//! v_air = v - v_wind is the airspeed in the body frame; eta_i is rotor i's efficiency
//! (1 = healthy). Both are the hooks for wind and faults.

use super::Rotors;
use crate::model::E3;
use nalgebra::Vector3;

/// What the plant applies for one physics step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyForces {
    /// Force of rotor i at its hub r_i (thrust + H-force), body frame \[N\].
    pub rotor: [Vector3<f64>; 4],
    /// Reaction torques, body frame [N m].
    pub torque: Vector3<f64>,
    /// Parasitic drag at the centre of mass, body frame \[N\].
    pub drag: Vector3<f64>,
}

impl BodyForces {
    /// The total force and torque about the centre of mass (body frame).
    pub fn wrench(&self, rotors: &Rotors) -> (Vector3<f64>, Vector3<f64>) {
        let mut f = self.drag;
        let mut tau = self.torque;
        for (fi, ri) in self.rotor.iter().zip(&rotors.r) {
            f += fi;
            tau += ri.cross(fi);
        }
        (f, tau)
    }
}

/// The body forces for rotor speeds with means `w_mean` and mean squares `w_sq_mean`
/// over the step, body rate `omega`, body airspeed `v_air`, rotor efficiencies `eta`.
pub fn body_forces(
    rotors: &Rotors,
    omega: &Vector3<f64>,
    v_air: &Vector3<f64>,
    w_mean: &[f64; 4],
    w_sq_mean: &[f64; 4],
    eta: &[f64; 4],
) -> BodyForces {
    let mut rotor = [Vector3::zeros(); 4];
    let mut yaw = 0.0;
    let drag_on = rotors.k_d != 0.0;
    for i in 0..4 {
        let w2 = eta[i] * w_sq_mean[i];
        let mut f = -(rotors.k_f * w2) * E3;
        if drag_on {
            let v = v_air + omega.cross(&rotors.r[i]);
            let plane = Vector3::new(v.x, v.y, 0.0);
            f -= (rotors.k_d * w_mean[i]) * plane;
        }
        rotor[i] = f;
        yaw += rotors.spin[i] * rotors.k_m * w2;
    }
    let drag = -(v_air.norm()) * rotors.c_d.component_mul(v_air);
    BodyForces {
        rotor,
        torque: yaw * E3,
        drag,
    }
}

/// One physics step of the rotors: the motors advanced exactly towards `w_cmd` over the
/// step (`motor`, the speeds `w` updated) and the body forces of their mean speeds at
/// the start-of-step rate `omega` and body airspeed `v_air`, efficiencies `eta` (what
/// every plant driven by these rotors does each physics step).
pub fn rotor_step(
    rotors: &Rotors,
    motor: &super::motor::MotorStep,
    w: &mut [f64; 4],
    w_cmd: &[f64; 4],
    omega: &Vector3<f64>,
    v_air: &Vector3<f64>,
    eta: &[f64; 4],
) -> BodyForces {
    let mut w_mean = [0.0; 4];
    let mut w_sq_mean = [0.0; 4];
    for i in 0..4 {
        let m = motor.advance(w[i], w_cmd[i]);
        w[i] = m.w;
        w_mean[i] = m.w_mean;
        w_sq_mean[i] = m.w_sq_mean;
    }
    body_forces(rotors, omega, v_air, &w_mean, &w_sq_mean, eta)
}
