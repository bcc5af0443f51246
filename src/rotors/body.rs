//! The rotor model the certificate flies (SPEC section 12; issue 32): the rigid body of
//! eq. 2 driven by four rotors through the allocation, the motors and the aerodynamics
//! the harness's quadrotor plant uses, without rapier, so that the CLI, the FMU and
//! Python certify a design with rotors the same way.
//!
//! Each controller sample (`advance(cmd, dt)`): the healthy allocation
//! ([`crate::allocation::Allocator`], with the priority of `[rotors]`) turns the held
//! (T, tau) into rotor speed commands sqrt(f_i / k_f), clipped to [w_min, w_max] as an
//! ESC does. Each physics step h inside it: the motors move towards their commands
//! exactly ([`super::motor`]); the rotor forces, reaction torques, rotor drag and
//! parasitic drag follow from the step's mean rotor speeds and the start-of-step
//! airspeed and rates ([`super::aero`], no wind); the thrust along -b3 and the torque
//! are integrated by RK4 ([`crate::model::Dynamics::rk4`]), the rest of the force (the
//! rotors' H-forces and the frame's drag) as a constant acceleration over the step,
//! rotated to the world with the start-of-step attitude. Where the harness's plant
//! integrates with rapier, this integrates with RK4: the two agree to the integrators'
//! difference (`harness/tests/quadrotor.rs`).
//!
//! The rotors start at the steady state of the first command ([`RotorBody::trim`]), as
//! a flight that was trimmed for it.

use super::aero::rotor_step;
use super::motor::MotorStep;
use super::{Rotors, RotorsSpec};
use crate::allocation::Allocator;
use crate::error::ParamError;
use crate::model::{Command, Dynamics, Plant, State, E3};
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use crate::params::Vehicle;
use nalgebra::Vector3;

/// What one controller sample of the rotors did (for the certificate's rows).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RotorSample {
    /// |demanded tau - achieved tau| of the allocation [N m] (the yaw the priority gave
    /// away, or more when it saturated).
    pub torque_shortfall: f64,
    /// |demanded T - achieved T| of the allocation \[N\].
    pub thrust_shortfall: f64,
    /// The largest |aerodynamic drag force| / m over the sample's physics steps (rotor
    /// H-forces and parasitic drag) [m/s^2].
    pub drag_accel: f64,
}

/// The rigid body driven by its rotors (module docs).
#[derive(Debug, Clone)]
pub struct RotorBody {
    dynamics: Dynamics,
    rotors: Rotors,
    allocator: Allocator,
    motor: MotorStep,
    /// Rotor speeds [rad/s].
    w: [f64; 4],
    /// The body's state.
    pub state: State,
    /// Largest physics step \[s\]: `advance(dt)` takes ceil(dt / max_step) equal steps.
    pub max_step: f64,
    /// The last controller sample's figures.
    pub last: RotorSample,
}

impl RotorBody {
    /// A body of `vehicle` with the rotors of `spec` at `state`, physics steps of at
    /// most `max_step`; the rotors at the hover speed until [`RotorBody::trim`].
    pub fn new(
        vehicle: &Vehicle,
        spec: &RotorsSpec,
        state: State,
        max_step: f64,
    ) -> Result<RotorBody, ParamError> {
        let rotors = Rotors::from_spec(spec)?;
        let allocator = spec.allocator()?;
        if !(max_step.is_finite() && max_step > 0.0) {
            return Err(ParamError::invalid(
                "max_step",
                max_step,
                "must be finite and > 0",
            ));
        }
        let w0 = rotors
            .speed_of(vehicle.m * vehicle.g / 4.0)
            .clamp(rotors.w_min, rotors.w_max);
        Ok(RotorBody {
            dynamics: Dynamics::new(vehicle),
            motor: MotorStep::new(max_step, rotors.tau_m),
            rotors,
            allocator,
            w: [w0; 4],
            state,
            max_step,
            last: RotorSample::default(),
        })
    }

    /// The rotor speed commands of `cmd`'s allocation [rad/s] and the sample's
    /// allocation figures.
    fn commands(&self, cmd: &Command) -> ([f64; 4], RotorSample) {
        let a = self.allocator.allocate(cmd.thrust, &cmd.torque, &[1.0; 4]);
        let r = &self.rotors;
        let w_cmd = a.f.map(|f| r.speed_of(f).clamp(r.w_min, r.w_max));
        let shortfall = Vector3::new(
            cmd.torque.x - a.achieved[1],
            cmd.torque.y - a.achieved[2],
            cmd.torque.z - a.achieved[3],
        );
        let sample = RotorSample {
            torque_shortfall: shortfall.norm(),
            thrust_shortfall: (cmd.thrust - a.achieved[0]).abs(),
            drag_accel: 0.0,
        };
        (w_cmd, sample)
    }

    /// Set the rotor speeds to the steady state of `cmd` (the motors have settled on it).
    pub fn trim(&mut self, cmd: &Command) {
        self.w = self.commands(cmd).0;
    }

    /// Rotor speeds [rad/s].
    pub fn rotor_speeds(&self) -> [f64; 4] {
        self.w
    }

    /// One physics step of length h with the speed commands held.
    fn physics_step(&mut self, w_cmd: &[f64; 4], h: f64) -> f64 {
        let x = self.state;
        let v_air = x.q.inverse() * x.v;
        let forces = rotor_step(
            &self.rotors,
            &self.motor,
            &mut self.w,
            w_cmd,
            &x.omega,
            &v_air,
            &[1.0; 4],
        );
        let (f, torque) = forces.wrench(&self.rotors);
        // the thrust along -b3 goes to RK4; the rest (H-forces, frame drag) is a
        // constant acceleration over the step, in the world frame
        let thrust = -f.z;
        let rest = x.q * (f + thrust * E3) * (1.0 / self.dynamics.m);
        let mut y = self.dynamics.rk4(&x, &Command { thrust, torque }, h);
        y.p += (0.5 * h * h) * rest;
        y.v += h * rest;
        self.state = y;
        rest.norm()
    }
}

impl Plant for RotorBody {
    fn state(&self) -> State {
        self.state
    }

    fn advance(&mut self, cmd: &Command, dt: f64) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let (w_cmd, mut sample) = self.commands(cmd);
        let n = (dt / self.max_step).ceil().clamp(1.0, 1e6) as usize;
        let h = dt / n as f64;
        if self.motor.h != h {
            self.motor = MotorStep::new(h, self.rotors.tau_m);
        }
        for _ in 0..n {
            sample.drag_accel = sample.drag_accel.max(self.physics_step(&w_cmd, h));
        }
        self.last = sample;
    }

    /// The allocation and the rotors saturate, as on the vehicle.
    fn models_actuators(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    fn paper_body(state: State) -> RotorBody {
        let s = Scenario::paper();
        RotorBody::new(&s.params().vehicle, &s.rotors.unwrap(), state, 1e-3).unwrap()
    }

    #[test]
    fn hover_is_an_equilibrium_and_a_climb_command_climbs() {
        let mut b = paper_body(State::at_rest(Vector3::zeros(), 0.0));
        let hover = Command {
            thrust: 2.0 * 9.81,
            torque: Vector3::zeros(),
        };
        b.trim(&hover);
        for _ in 0..1000 {
            b.advance(&hover, 1e-3);
        }
        assert!(
            b.state.p.norm() < 1e-9 && b.state.v.norm() < 1e-9,
            "{:?}",
            b.state
        );
        let climb = Command {
            thrust: 2.0 * 9.81 + 2.0,
            ..hover
        };
        for _ in 0..1000 {
            b.advance(&climb, 1e-3);
        }
        // 1 m/s^2 upwards (z down), less the drag of the climb: between 0.3 and 0.5 m
        assert!(b.state.p.z < -0.3 && b.state.p.z > -0.5, "{:?}", b.state.p);
    }

    #[test]
    fn drag_decelerates_a_moving_body_without_thrust_change() {
        let mut x = State::at_rest(Vector3::zeros(), 0.0);
        x.v = Vector3::new(5.0, 0.0, 0.0);
        let mut b = paper_body(x);
        let hover = Command {
            thrust: 2.0 * 9.81,
            torque: Vector3::zeros(),
        };
        b.trim(&hover);
        b.advance(&hover, 1e-3);
        // rotor drag 4 k_d w_h v / m + c_d v^2 / m at hover
        let s = Scenario::paper().rotors.unwrap();
        let w_h = (2.0 * 9.81 / (4.0 * s.k_f)).sqrt();
        let expect = 4.0 * s.k_d * w_h * 5.0 / 2.0 + s.c_d[0] * 25.0 / 2.0;
        assert!(
            (b.last.drag_accel - expect).abs() < 1e-3 * expect,
            "{} vs {expect}",
            b.last.drag_accel
        );
        assert!(b.state.v.x < 5.0 - 0.9e-3 * expect);
    }
}
