//! The quadrotor plant: the rapier body of [`crate::rapier_plant`] (same world, sensor
//! collider, gravity, sub-steps and mid-step attitude) driven by four rotors.
//!
//! Each controller sample (`advance(cmd, dt)`): the mixer turns the held (T, tau) into
//! rotor speed commands (the mixer runs at the controller rate, as on a flight
//! controller). Each physics step h inside it: the motors move towards their commands
//! exactly ([`super::motor`]), the rotor and drag forces follow from the step's mean rotor
//! speeds and the start-of-step airspeed and rates ([`super::aero`]); each rotor's force
//! is a rapier force AT ITS HUB (`add_force_at_point`), the reaction torques a body torque,
//! the parasitic drag a force at the centre of mass, all rotated to the world with the
//! mid-step attitude.
//!
//! The rotors start at the hover speed sqrt(m g / (4 k_f)) (the flight starts trimmed).
//! Hooks for disturbances: [`QuadrotorPlant::wind`] (world frame, zero here; the
//! aerodynamics see v - wind) and [`QuadrotorPlant::efficiency`] (per rotor, 1 = healthy).

use super::aero::{rotor_step, BodyForces};
use super::mixer::{Allocation, Mixer};
use super::motor::MotorStep;
use super::params::Rotors;
use crate::error::HarnessError;
use crate::rapier_plant::{to_glam, RapierPlant};
use nalgebra::{Vector3, Vector4};
use uav_erg::model::{Command, Plant, State};
use uav_erg::params::Vehicle;
use uav_erg::scenario::Scenario;

/// Rotor figures over a flight (`summary.json`'s `rotor_saturated_samples`,
/// `max_rotor_command_ratio`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RotorStats {
    /// Controller samples (mixer calls).
    pub samples: u64,
    /// Samples where some rotor's demanded thrust A^-1 (T, tau) was outside
    /// [k_f w_min^2, k_f w_max^2] (the priority then decided).
    pub saturated_samples: u64,
    /// The largest demanded rotor speed sqrt(f_demanded / k_f) over w_max (> 1: the
    /// rotors could not deliver the demand).
    pub max_command_ratio: f64,
}

/// One controller sample of the rotors (recorded when asked, for the figures).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorSample {
    pub t: f64,
    /// Rotor speeds at the sample [rad/s].
    pub w: [f64; 4],
    /// The speed commands the mixer gave [rad/s].
    pub w_cmd: [f64; 4],
    /// Demanded and achieved (T, tau).
    pub demanded: Vector4<f64>,
    pub achieved: Vector4<f64>,
}

/// The motor-level quadrotor (see the module doc).
pub struct QuadrotorPlant {
    body: RapierPlant,
    rotors: Rotors,
    mixer: Mixer,
    /// Rotor speeds [rad/s].
    w: [f64; 4],
    motor: MotorStep,
    /// Wind velocity, world frame [m/s] (zero unless a disturbance sets it).
    pub wind: Vector3<f64>,
    /// Rotor efficiencies (thrust and reaction torque factor, 1 = healthy).
    pub efficiency: [f64; 4],
    /// The health the flight controller's allocation assumes (1 = healthy: the mixer
    /// of healthy rotors, bit for bit; `crate::fault_tolerant` sets it).
    pub health: [f64; 4],
    /// The last allocation's rotor commands \[N\] and whether it saturated.
    last_command: ([f64; 4], bool),
    stats: RotorStats,
    log: Option<Vec<RotorSample>>,
    /// The last physics step's forces (for tests).
    last_forces: Option<BodyForces>,
    /// The flight controller's rotor data when it differs from the plant's (model
    /// mismatch: the mixer and the thrust-to-speed map use these nominal values).
    controller_rotors: Option<Rotors>,
}

impl QuadrotorPlant {
    /// The scenario's vehicle, start, geometry and `[rotors]` (or the paper's, see
    /// `Scenario::rotors_flown`).
    pub fn new(scenario: &Scenario) -> Result<QuadrotorPlant, HarnessError> {
        let rotors = Rotors::from_spec(&scenario.rotors_flown())?;
        let body = RapierPlant::new(scenario)?;
        QuadrotorPlant::with_body(body, rotors, &scenario.params().vehicle)
    }

    /// A quadrotor in empty space (open-loop tests and the RotorPy cross-check).
    pub fn free(
        vehicle: &Vehicle,
        rotors: Rotors,
        initial: State,
        dt: f64,
        substeps: usize,
    ) -> Result<QuadrotorPlant, HarnessError> {
        let body = RapierPlant::free(vehicle, initial, dt, substeps)?;
        QuadrotorPlant::with_body(body, rotors, vehicle)
    }

    fn with_body(
        body: RapierPlant,
        rotors: Rotors,
        vehicle: &Vehicle,
    ) -> Result<QuadrotorPlant, HarnessError> {
        let mixer = Mixer::new(&rotors)?;
        let w0 = rotors.hover_speed(vehicle.m, vehicle.g)?;
        let motor = MotorStep::new(body.dt(), rotors.tau_m);
        Ok(QuadrotorPlant {
            body,
            mixer,
            w: [w0; 4],
            motor,
            wind: Vector3::zeros(),
            efficiency: [1.0; 4],
            health: [1.0; 4],
            last_command: ([0.0; 4], false),
            stats: RotorStats::default(),
            log: None,
            last_forces: None,
            controller_rotors: None,
            rotors,
        })
    }

    /// The flight controller's (nominal) rotor data for a plant whose rotors differ
    /// (`[mismatch]`): its mixer and thrust-to-speed map use `nominal`, the physics the
    /// plant's own.
    pub fn set_controller_rotors(&mut self, nominal: Rotors) -> Result<(), HarnessError> {
        self.mixer = Mixer::new(&nominal)?;
        self.controller_rotors = Some(nominal);
        Ok(())
    }

    /// Keep a [`RotorSample`] per controller sample (`capacity` reserved up front, at
    /// most `uav_erg::scenario::MAX_CONTROLLER_STEPS` + 1: a flight has no more samples).
    pub fn record(&mut self, capacity: usize) {
        let most =
            usize::try_from(uav_erg::scenario::MAX_CONTROLLER_STEPS + 1).unwrap_or(usize::MAX);
        self.log = Some(Vec::with_capacity(capacity.min(most)));
    }

    /// The recorded rotor samples (empty unless [`record`](Self::record) was called).
    pub fn take_log(&mut self) -> Vec<RotorSample> {
        self.log.take().unwrap_or_default()
    }

    pub fn stats(&self) -> RotorStats {
        self.stats
    }

    pub fn rotors(&self) -> &Rotors {
        &self.rotors
    }

    pub fn mixer(&self) -> &Mixer {
        &self.mixer
    }

    /// Rotor speeds [rad/s].
    pub fn rotor_speeds(&self) -> [f64; 4] {
        self.w
    }

    /// Set the rotor speeds (open-loop runs start where they like).
    pub fn set_rotor_speeds(&mut self, w: [f64; 4]) {
        self.w = w;
    }

    /// The forces of the last physics step (None before the first).
    pub fn last_forces(&self) -> Option<&BodyForces> {
        self.last_forces.as_ref()
    }

    /// The rapier body underneath.
    pub fn body(&self) -> &RapierPlant {
        &self.body
    }

    /// Hold rotor speed commands `w_cmd` (clipped to [w_min, w_max], as a real ESC)
    /// for dt seconds: the open-loop mode (no mixer).
    pub fn advance_rotors(&mut self, w_cmd: &[f64; 4], dt: f64) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let r = &self.rotors;
        let w_cmd = w_cmd.map(|w| w.clamp(r.w_min, r.w_max));
        let (n, h) = self.body.substeps_of(dt);
        if self.motor.h != h {
            self.motor = MotorStep::new(h, self.rotors.tau_m);
        }
        for _ in 0..n {
            self.physics_step(&w_cmd, h);
        }
    }

    fn physics_step(&mut self, w_cmd: &[f64; 4], h: f64) {
        let x = self.body.state();
        let v_air = x.q.inverse() * (x.v - self.wind);
        let forces = rotor_step(
            &self.rotors,
            &self.motor,
            &mut self.w,
            w_cmd,
            &x.omega,
            &v_air,
            &self.efficiency,
        );
        let r = &self.rotors.r;
        self.body.step_with(h, |body, q| {
            let com = body.center_of_mass();
            for (f, ri) in forces.rotor.iter().zip(r) {
                body.add_force_at_point(to_glam(&(q * f)), com + to_glam(&(q * ri)), true);
            }
            body.add_torque(to_glam(&(q * forces.torque)), true);
            body.add_force(to_glam(&(q * forces.drag)), true);
        });
        self.last_forces = Some(forces);
    }

    /// The mixer's allocation of a command at the assumed [`health`](Self::health)
    /// (what `advance` does first).
    pub fn allocate(&self, cmd: &Command) -> Allocation {
        self.mixer
            .allocate_with_health(cmd.thrust, &cmd.torque, &self.health)
    }

    /// The rotor thrusts the last controller sample commanded \[N\] and whether its
    /// allocation saturated (zeros before the first sample).
    pub fn last_command(&self) -> ([f64; 4], bool) {
        self.last_command
    }
}

impl Plant for QuadrotorPlant {
    fn state(&self) -> State {
        self.body.state()
    }

    fn advance(&mut self, cmd: &Command, dt: f64) {
        let a = self.allocate(cmd);
        self.last_command = (a.f, a.saturated);
        let r = self.controller_rotors.as_ref().unwrap_or(&self.rotors);
        let w_cmd = a.f.map(|f| r.speed_of(f));
        let ratio = a
            .f_demanded
            .iter()
            .fold(0.0f64, |m, &f| m.max(r.speed_of(f) / r.w_max));
        let s = &mut self.stats;
        s.samples += 1;
        s.saturated_samples += u64::from(a.saturated);
        s.max_command_ratio = s.max_command_ratio.max(ratio);
        if let Some(log) = &mut self.log {
            log.push(RotorSample {
                t: self.body.time(),
                w: self.w,
                w_cmd,
                demanded: Vector4::new(cmd.thrust, cmd.torque.x, cmd.torque.y, cmd.torque.z),
                achieved: a.achieved,
            });
        }
        self.advance_rotors(&w_cmd, dt);
    }

    /// The mixer and the rotors saturate (SPEC section 12); the loop does not clamp at
    /// the design's tau_max, which the rotors exceed (README "Allocation check").
    fn models_actuators(&self) -> bool {
        true
    }
}
