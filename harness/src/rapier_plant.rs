//! The quadrotor as a rapier3d-f64 rigid body: the plant the harness checks the
//! controller on, against the core's ideal RK4 model.
//!
//! Decisions:
//! - One dynamic body with the scenario's mass and full inertia tensor given as
//!   additional mass properties (centre of mass at the body origin); its collider has
//!   density 0, so the collider adds no mass. Sleeping is off, gyroscopic forces on,
//!   fast rotation allowed (rapier otherwise caps |omega| at (pi/4)/dt), no damping,
//!   no linear-speed cap, CCD off (`max_ccd_substeps = 0`: CCD could clamp the motion
//!   against the walls).
//! - Gravity is the world setting (0, 0, +g): z down, as the paper.
//! - Each physics step: reset forces and torques, then add the held thrust -T b3 and
//!   torque tau, both rotated to the WORLD frame (rapier's `add_force`/`add_torque`
//!   take world vectors and hold them over the whole step). The rotation used is the
//!   attitude half a step ahead, predicted from the current body rate: a body-fixed
//!   wrench held in the world frame with the start-of-step attitude adds an O(dt)
//!   error that sub-steps cannot remove (measured: open-loop position error 2.2 mm
//!   at dt = 1 ms whatever the sub-steps, 1.1 mm on the paper flight); with the
//!   mid-step attitude the error left is the integrator's, O(dt / substeps).
//! - Physics step dt = `scenario.sim.plant_step_s`; `advance(cmd, h)` takes
//!   ceil(h / dt) equal steps. Rapier integrates each step with semi-implicit Euler
//!   over `substeps` sub-steps (`IntegrationParameters::num_solver_iterations`, rapier's
//!   default 4) plus its explicit gyroscopic correction: a first-order method, whose
//!   error to RK4 is set by dt and substeps (see `tests/rapier_vs_ideal.rs` for the
//!   measured order and errors; 4 sub-steps: the paper flight stays within about a
//!   millimetre of the ideal plant, see the test output).
//! - Collisions never push the vehicle: the vehicle collider is a SENSOR (walls are
//!   `HalfSpace`, spheres `Ball`, both fixed). Rapier still reports sensor
//!   intersections; they are counted and the first one is timed ([`RapierPlant::first_event_time`])
//!   as a cross-check of the parry distance queries in [`crate::collision`]. Rapier's
//!   narrow phase runs at the start of a step, on the pose reached by the previous
//!   one, so an event reported during the step starting at t_k is timed t_k.
//! - glam (rapier's public math) <-> nalgebra (the core's) conversions happen only
//!   here, through nalgebra's `convert-glam033` feature.

use crate::error::HarnessError;
use nalgebra::{Matrix3, Unit, UnitQuaternion, Vector3};
use rapier3d_f64::math::{Matrix as DMat3, Pose, Real, Rotation as DQuat, Vector as DVec3};
use rapier3d_f64::prelude::{
    ActiveEvents, ColliderBuilder, ColliderSet, CollisionEvent, ContactPair, EventHandler,
    MassProperties, PhysicsWorld, RigidBody, RigidBodyBuilder, RigidBodyHandle, RigidBodySet,
    SharedShape, SoftBodySet, SoftBodyTearEvent,
};
use std::sync::atomic::{AtomicU64, Ordering};
use uav_erg::model::{Command, Plant, State, E3};
use uav_erg::params::{Sphere, Vehicle, Wall};
use uav_erg::scenario::{Scenario, ShapeSpec};
use uav_erg::ParamError;

/// Rapier's default number of solver iterations = integration sub-steps per physics step.
pub const DEFAULT_SUBSTEPS: usize = 4;

/// Counts rapier collision events (allocation-free; rapier wants a `Sync` handler).
#[derive(Debug, Default)]
struct EventCounter {
    started: AtomicU64,
    stopped: AtomicU64,
}

impl EventHandler for EventCounter {
    fn handle_collision_event(
        &self,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        event: CollisionEvent,
        _contact_pair: Option<&ContactPair>,
    ) {
        let n = if event.started() {
            &self.started
        } else {
            &self.stopped
        };
        n.fetch_add(1, Ordering::Relaxed);
    }

    fn handle_contact_force_event(
        &self,
        _dt: Real,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        _contact_pair: &ContactPair,
        _total_force_magnitude: Real,
    ) {
    }

    fn handle_soft_body_tear_event(&self, _soft_bodies: &SoftBodySet, _event: &SoftBodyTearEvent) {}
}

/// What the rapier world is built from: the vehicle, its start, the physics step and the geometry.
#[derive(Debug, Clone)]
pub struct RapierSetup {
    pub vehicle: Vehicle,
    pub initial: State,
    /// Physics step \[s\].
    pub dt: f64,
    /// Integration sub-steps per physics step (rapier's `num_solver_iterations`).
    pub substeps: usize,
    /// The vehicle's collision shape (a sensor).
    pub shape: ShapeSpec,
    /// Walls with unit normals (free side c^T p + d >= 0), as `Scenario::geometry`.
    pub walls: Vec<Wall>,
    pub spheres: Vec<Sphere>,
}

/// The vehicle as a rapier3d-f64 dynamic rigid body (see the module doc).
pub struct RapierPlant {
    world: PhysicsWorld,
    body: RigidBodyHandle,
    events: EventCounter,
    dt: f64,
    /// Simulated time \[s\].
    t: f64,
    steps: u64,
    first_event: Option<f64>,
}

fn invalid(field: &str, value: impl std::fmt::Display, rule: &'static str) -> HarnessError {
    HarnessError::Param(ParamError::Invalid {
        field: field.to_string(),
        value: value.to_string(),
        rule,
    })
}

pub(crate) fn to_glam(v: &Vector3<f64>) -> DVec3 {
    (*v).into()
}

pub(crate) fn to_na(v: DVec3) -> Vector3<f64> {
    v.into()
}

/// The collider of `shape`, in the body frame.
pub(crate) fn vehicle_shape(shape: &ShapeSpec) -> SharedShape {
    match *shape {
        ShapeSpec::Ball { radius } => SharedShape::ball(radius),
        ShapeSpec::Cuboid { half_extents: h } => SharedShape::cuboid(h[0], h[1], h[2]),
    }
}

/// A wall c^T p + d >= 0 (|c| = 1) as parry sees it: a half-space with outward normal
/// c through the point -d c (the solid is the side c^T p + d < 0).
pub(crate) fn wall_shape(w: &Wall) -> (SharedShape, Pose) {
    let n = Unit::new_normalize(w.c);
    let shape = SharedShape::halfspace(to_glam(&n));
    (
        shape,
        Pose::from_translation(to_glam(&(-w.d * n.into_inner()))),
    )
}

/// A sphere obstacle as a parry ball at its centre.
pub(crate) fn sphere_shape(s: &Sphere) -> (SharedShape, Pose) {
    (
        SharedShape::ball(s.radius),
        Pose::from_translation(to_glam(&s.center)),
    )
}

impl RapierPlant {
    /// The scenario's vehicle, initial state, geometry, plant step and sub-steps
    /// (`sim.rapier_substeps`, [`DEFAULT_SUBSTEPS`] unless set).
    pub fn new(scenario: &Scenario) -> Result<Self, HarnessError> {
        let (walls, spheres) = scenario.geometry();
        RapierPlant::with_setup(RapierSetup {
            vehicle: scenario.params().vehicle,
            initial: scenario.initial_state(),
            dt: scenario.sim.plant_step_s,
            substeps: scenario.sim.rapier_substeps as usize,
            shape: scenario.vehicle.shape,
            walls,
            spheres,
        })
    }

    /// A vehicle in empty space (for open-loop tests): explicit vehicle, start, step, sub-steps.
    pub fn free(
        vehicle: &Vehicle,
        initial: State,
        dt: f64,
        substeps: usize,
    ) -> Result<Self, HarnessError> {
        RapierPlant::with_setup(RapierSetup {
            vehicle: vehicle.clone(),
            initial,
            dt,
            substeps,
            shape: ShapeSpec::default(),
            walls: Vec::new(),
            spheres: Vec::new(),
        })
    }

    /// Build the world from an explicit setup (checked: m, J, g, dt, sub-steps, state).
    pub fn with_setup(s: RapierSetup) -> Result<Self, HarnessError> {
        check(&s)?;
        let mut world = PhysicsWorld::new();
        world.gravity = DVec3::new(0.0, 0.0, s.vehicle.g);
        let ip = &mut world.integration_parameters;
        ip.dt = s.dt;
        ip.num_solver_iterations = s.substeps;
        ip.max_ccd_substeps = 0;
        ip.normalized_max_linear_velocity = Real::MAX;

        let x = &s.initial;
        let q: DQuat = x.q.into();
        let j: DMat3 = s.vehicle.j.into();
        let body = RigidBodyBuilder::dynamic()
            .pose(Pose::from_parts(to_glam(&x.p), q))
            .linvel(to_glam(&x.v))
            .angvel(to_glam(&(x.q * x.omega)))
            .additional_mass_properties(MassProperties::with_inertia_matrix(
                DVec3::ZERO,
                s.vehicle.m,
                j,
            ))
            .can_sleep(false)
            .gyroscopic_forces_enabled(true)
            .allow_fast_rotation(true)
            .linear_damping(0.0)
            .angular_damping(0.0);
        let collider = ColliderBuilder::new(vehicle_shape(&s.shape))
            .density(0.0)
            .sensor(true)
            .active_events(ActiveEvents::COLLISION_EVENTS);
        let (body, _) = world.insert(body, collider);
        let fixed = world.insert_body(RigidBodyBuilder::fixed());
        for (shape, pose) in s
            .walls
            .iter()
            .map(wall_shape)
            .chain(s.spheres.iter().map(sphere_shape))
        {
            world.insert_collider(
                ColliderBuilder::new(shape).position(pose).density(0.0),
                Some(fixed),
            );
        }
        Ok(RapierPlant {
            world,
            body,
            events: EventCounter::default(),
            dt: s.dt,
            t: 0.0,
            steps: 0,
            first_event: None,
        })
    }

    /// How `advance(_, dt)` splits dt: ceil(dt / step) equal steps (with a tolerance, so
    /// that a whole multiple of the step is not split) and their length.
    pub fn substeps_of(&self, dt: f64) -> (usize, f64) {
        let n = ((dt / self.dt) - 1e-9).ceil().max(1.0) as usize;
        (n, dt / n as f64)
    }

    /// Physics step \[s\].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Simulated time \[s\] since construction.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Physics steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Rapier intersection events (vehicle sensor vs a wall or sphere) that started.
    pub fn events_started(&self) -> u64 {
        self.events.started.load(Ordering::Relaxed)
    }

    /// Rapier intersection events that stopped.
    pub fn events_stopped(&self) -> u64 {
        self.events.stopped.load(Ordering::Relaxed)
    }

    /// Time of the pose at which rapier first reported an intersection (a cross-check
    /// of the parry first-contact time: it lies within one physics step after it).
    pub fn first_event_time(&self) -> Option<f64> {
        self.first_event
    }

    /// One physics step of length `h` with `cmd` held (wrench rotated to the world frame).
    fn step(&mut self, cmd: &Command, h: f64) {
        self.step_with(h, |body, q| {
            let force = q * (-cmd.thrust * E3);
            let torque = q * cmd.torque;
            body.add_force(to_glam(&force), true);
            body.add_torque(to_glam(&torque), true);
        });
    }

    /// One physics step of length `h`: forces and torques reset, then `apply(body, q)`
    /// adds this step's (world-frame) forces, with q the attitude half a step ahead
    /// (see the module doc) to rotate body-fixed vectors with.
    pub(crate) fn step_with(
        &mut self,
        h: f64,
        apply: impl FnOnce(&mut RigidBody, &UnitQuaternion<f64>),
    ) {
        let body = &mut self.world.bodies[self.body];
        let q0: UnitQuaternion<f64> = (*body.rotation()).into();
        // The attitude half a step ahead at the current rate (see the module doc).
        let omega_body = q0.inverse() * to_na(body.angvel());
        let q = q0 * UnitQuaternion::from_scaled_axis(omega_body * (0.5 * h));
        body.reset_forces(false);
        body.reset_torques(false);
        apply(body, &q);
        self.world.integration_parameters.dt = h;
        let before = self.events_started();
        self.world.step_with_events(&(), &self.events);
        if self.first_event.is_none() && self.events_started() > before {
            self.first_event = Some(self.t);
        }
        self.t += h;
        self.steps += 1;
    }
}

fn check(s: &RapierSetup) -> Result<(), HarnessError> {
    let v = &s.vehicle;
    if !(v.m.is_finite() && v.m > 0.0) {
        return Err(invalid("vehicle.m", v.m, "must be finite and > 0"));
    }
    if !v.g.is_finite() {
        return Err(invalid("vehicle.g", v.g, "must be finite"));
    }
    let j: Matrix3<f64> = v.j;
    let symmetric = (j - j.transpose()).abs().max() <= 1e-12 * j.abs().max();
    if !(j.iter().all(|x| x.is_finite()) && symmetric && j.cholesky().is_some()) {
        return Err(invalid(
            "vehicle.J",
            format!("{j:?}"),
            "must be finite, symmetric and positive definite",
        ));
    }
    if !(s.dt.is_finite() && s.dt > 0.0) {
        return Err(invalid("sim.plant_step_s", s.dt, "must be finite and > 0"));
    }
    if s.substeps == 0 {
        return Err(invalid("substeps", s.substeps, "must be >= 1"));
    }
    if !s.initial.is_finite() {
        return Err(invalid(
            "initial",
            format!("{:?}", s.initial),
            "must be finite",
        ));
    }
    Ok(())
}

impl Plant for RapierPlant {
    fn state(&self) -> State {
        let body = &self.world.bodies[self.body];
        let q: UnitQuaternion<f64> = (*body.rotation()).into();
        State {
            p: to_na(body.translation()),
            v: to_na(body.linvel()),
            q,
            omega: q.inverse() * to_na(body.angvel()),
        }
    }

    fn advance(&mut self, cmd: &Command, dt: f64) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let (n, h) = self.substeps_of(dt);
        for _ in 0..n {
            self.step(cmd, h);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hover_cmd(v: &Vehicle) -> Command {
        Command {
            thrust: v.m * v.g,
            torque: Vector3::zeros(),
        }
    }

    #[test]
    fn hover_is_an_equilibrium() {
        let v = Vehicle::paper();
        let x0 = State::at_rest(Vector3::new(1.0, 2.0, -3.0), 0.7);
        let mut p = RapierPlant::free(&v, x0, 1e-3, DEFAULT_SUBSTEPS).unwrap();
        p.advance(&hover_cmd(&v), 1.0);
        let x = p.state();
        assert_eq!(p.steps(), 1000);
        assert!((x.p - x0.p).norm() < 1e-9, "drift {}", (x.p - x0.p).norm());
        assert!(x.v.norm() < 1e-9 && x.omega.norm() < 1e-12);
        assert!(x.q.angle_to(&x0.q) < 1e-12);
    }

    #[test]
    fn free_fall_follows_gravity_down() {
        let v = Vehicle::paper();
        let mut p = RapierPlant::free(&v, State::at_rest(Vector3::zeros(), 0.0), 1e-3, 4).unwrap();
        let cmd = Command {
            thrust: 0.0,
            torque: Vector3::zeros(),
        };
        p.advance(&cmd, 0.5);
        let x = p.state();
        // z down: falls towards +z at g t.
        assert!((x.v.z - v.g * 0.5).abs() < 1e-9, "vz {}", x.v.z);
        assert!((x.p.z - 0.5 * v.g * 0.25).abs() < 0.01 * v.g * 0.5);
    }

    #[test]
    fn body_torque_is_applied_in_the_body_frame() {
        // Yawed by 90 deg, a body-x torque must spin the body about its own x axis
        // (world y).
        let v = Vehicle::paper();
        let x0 = State::at_rest(Vector3::zeros(), std::f64::consts::FRAC_PI_2);
        let mut p = RapierPlant::free(&v, x0, 1e-3, 4).unwrap();
        let cmd = Command {
            thrust: v.m * v.g,
            torque: Vector3::new(1e-3, 0.0, 0.0),
        };
        p.advance(&cmd, 0.01);
        let x = p.state();
        let expected = 1e-3 / v.j[(0, 0)] * 0.01;
        assert!(
            (x.omega.x - expected).abs() < 1e-3 * expected,
            "{:?}",
            x.omega
        );
        assert!(x.omega.y.abs() < 1e-9 * expected.max(1.0));
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let mut v = Vehicle::paper();
        v.m = -1.0;
        let x0 = State::at_rest(Vector3::zeros(), 0.0);
        let e = RapierPlant::free(&v, x0, 1e-3, 4).err().unwrap();
        assert!(e.to_string().contains("vehicle.m"), "{e}");
        let v = Vehicle::paper();
        let e = RapierPlant::free(&v, x0, 0.0, 4).err().unwrap();
        assert!(e.to_string().contains("plant_step"), "{e}");
        let e = RapierPlant::free(&v, x0, 1e-3, 0).err().unwrap();
        assert!(e.to_string().contains("substeps"), "{e}");
        let mut v2 = Vehicle::paper();
        v2.j[(0, 0)] = -1.0;
        let e = RapierPlant::free(&v2, x0, 1e-3, 4).err().unwrap();
        assert!(e.to_string().contains("vehicle.J"), "{e}");
    }
}
