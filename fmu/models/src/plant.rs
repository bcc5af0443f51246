//! `uav_plant`: the ideal VTOL model of eq. 2 (the core's `IdealPlant`, RK4) as an
//! FMI 2.0 co-simulation model, for closed-loop examples with the controller FMU.
//!
//! Decisions:
//! - `fmi2DoStep(t, h)` holds the inputs (T, tau) over the step and integrates with
//!   ceil(h / step) equal RK4 sub-steps (`step` is the largest internal step).
//! - The outputs are the state at the end of the step; they depend on no input at
//!   the same communication point (ModelStructure `dependencies=""`).
//! - The initial attitude `q0_*` is normalized; a zero quaternion is an error.

use crate::common::{inertia, reject_inertia};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use uav_erg::model::{Command, IdealPlant, Plant as _, State};
use uav_erg::params::Vehicle;
use uav_erg_fmu_common::bytes::{self, Reader};
use uav_erg_fmu_common::{variables, Experiment, Logger, Model, ModelInfo, Values, Variable as V};

variables! {
    /// The Real variables of the plant (value reference = discriminant).
    pub enum R: Float64 {
        T = V::input("T", "N", 19.62, "Thrust along -b3 (start: hover for the default m g)"),
        TAU_X = V::input("tau_x", "N.m", 0.0, "Body torque x"),
        TAU_Y = V::input("tau_y", "N.m", 0.0, "Body torque y"),
        TAU_Z = V::input("tau_z", "N.m", 0.0, "Body torque z"),

        P_X = V::output("p_x", "m", "Position x, world frame (z down)"),
        P_Y = V::output("p_y", "m", "Position y, world frame"),
        P_Z = V::output("p_z", "m", "Position z, world frame (down)"),
        V_X = V::output("v_x", "m/s", "Velocity x, world frame"),
        V_Y = V::output("v_y", "m/s", "Velocity y, world frame"),
        V_Z = V::output("v_z", "m/s", "Velocity z, world frame"),
        Q_W = V::output("q_w", "", "Attitude quaternion, scalar part (body to world, Hamilton)"),
        Q_X = V::output("q_x", "", "Attitude quaternion, x"),
        Q_Y = V::output("q_y", "", "Attitude quaternion, y"),
        Q_Z = V::output("q_z", "", "Attitude quaternion, z"),
        OMEGA_X = V::output("omega_x", "rad/s", "Angular velocity x, body frame"),
        OMEGA_Y = V::output("omega_y", "rad/s", "Angular velocity y, body frame"),
        OMEGA_Z = V::output("omega_z", "rad/s", "Angular velocity z, body frame"),

        M = V::param("m", "kg", 2.0, "Mass"),
        J_XX = V::param("J_xx", "kg.m2", 0.0082, "Inertia J, xx (body frame; J symmetric positive definite)"),
        J_YY = V::param("J_yy", "kg.m2", 0.0082, "Inertia J, yy"),
        J_ZZ = V::param("J_zz", "kg.m2", 0.0164, "Inertia J, zz"),
        J_XY = V::param("J_xy", "kg.m2", 0.0, "Inertia J, xy = yx"),
        J_XZ = V::param("J_xz", "kg.m2", 0.0, "Inertia J, xz = zx"),
        J_YZ = V::param("J_yz", "kg.m2", 0.0, "Inertia J, yz = zy"),
        G = V::param("g", "m/s2", 9.81, "Gravity along +e3 (z down)"),
        P0_X = V::param("p0_x", "m", 0.0, "Initial position x"),
        P0_Y = V::param("p0_y", "m", 0.0, "Initial position y"),
        P0_Z = V::param("p0_z", "m", 0.0, "Initial position z"),
        V0_X = V::param("v0_x", "m/s", 0.0, "Initial velocity x"),
        V0_Y = V::param("v0_y", "m/s", 0.0, "Initial velocity y"),
        V0_Z = V::param("v0_z", "m/s", 0.0, "Initial velocity z"),
        Q0_W = V::param("q0_w", "", 1.0, "Initial attitude quaternion, scalar part (normalized on use)"),
        Q0_X = V::param("q0_x", "", 0.0, "Initial attitude quaternion, x"),
        Q0_Y = V::param("q0_y", "", 0.0, "Initial attitude quaternion, y"),
        Q0_Z = V::param("q0_z", "", 0.0, "Initial attitude quaternion, z"),
        OMEGA0_X = V::param("omega0_x", "rad/s", 0.0, "Initial angular velocity x, body frame"),
        OMEGA0_Y = V::param("omega0_y", "rad/s", 0.0, "Initial angular velocity y, body frame"),
        OMEGA0_Z = V::param("omega0_z", "rad/s", 0.0, "Initial angular velocity z, body frame"),
        STEP = V::param("step", "s", 0.001, "Largest internal RK4 step"),
    }
}

fn positive(name: &str, x: f64) -> Result<f64, String> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(format!("invalid `{name}` = {x}: must be finite and > 0"))
    }
}

fn vehicle_from(v: &Values) -> Result<Vehicle, String> {
    let j = inertia([
        v[R::J_XX],
        v[R::J_YY],
        v[R::J_ZZ],
        v[R::J_XY],
        v[R::J_XZ],
        v[R::J_YZ],
    ]);
    if let Some(e) = reject_inertia(&j) {
        return Err(e);
    }
    Ok(Vehicle {
        m: positive("m", v[R::M])?,
        j,
        g: positive("g", v[R::G])?,
    })
}

fn step_from(v: &Values) -> Result<f64, String> {
    let h = positive("step", v[R::STEP])?;
    if h > 1.0 {
        return Err(format!(
            "invalid `step` = {h}: the internal RK4 step must be at most 1 s"
        ));
    }
    Ok(h)
}

fn write_state(v: &mut Values, x: &State) {
    let q = x.q.quaternion();
    let outs = [
        (R::P_X, x.p.x),
        (R::P_Y, x.p.y),
        (R::P_Z, x.p.z),
        (R::V_X, x.v.x),
        (R::V_Y, x.v.y),
        (R::V_Z, x.v.z),
        (R::Q_W, q.w),
        (R::Q_X, q.i),
        (R::Q_Y, q.j),
        (R::Q_Z, q.k),
        (R::OMEGA_X, x.omega.x),
        (R::OMEGA_Y, x.omega.y),
        (R::OMEGA_Z, x.omega.z),
    ];
    for (r, val) in outs {
        v[r] = val;
    }
}

/// The plant model: the core's ideal RK4 plant.
#[derive(Debug, Clone)]
pub struct Plant {
    plant: IdealPlant,
}

impl Model for Plant {
    const INFO: ModelInfo = ModelInfo {
        identifier: "uav_plant",
        description: "Ideal VTOL rigid body of eq. 2 (thrust along -b3, z down, quaternion attitude), RK4: thrust and body torque in, state out",
        version: env!("CARGO_PKG_VERSION"),
        experiment: Experiment {
            start: 0.0,
            stop: 60.0,
            step: 0.001,
        },
    };
    const REALS: &'static [V] = R::TABLE;
    const INTEGERS: &'static [V] = &[];

    fn initialize(values: &mut Values, _t0: f64, _log: &Logger) -> Result<Self, String> {
        let vehicle = vehicle_from(values)?;
        let step = step_from(values)?;
        let q = Quaternion::new(
            values[R::Q0_W],
            values[R::Q0_X],
            values[R::Q0_Y],
            values[R::Q0_Z],
        );
        let n = q.norm();
        if !(n.is_finite() && n > 1e-9) {
            return Err(format!(
                "invalid initial attitude (q0_w, q0_x, q0_y, q0_z): norm {n}: must be a non-zero quaternion"
            ));
        }
        let x0 = State {
            p: Vector3::new(values[R::P0_X], values[R::P0_Y], values[R::P0_Z]),
            v: Vector3::new(values[R::V0_X], values[R::V0_Y], values[R::V0_Z]),
            q: UnitQuaternion::from_quaternion(q),
            omega: Vector3::new(
                values[R::OMEGA0_X],
                values[R::OMEGA0_Y],
                values[R::OMEGA0_Z],
            ),
        };
        write_state(values, &x0);
        Ok(Plant {
            plant: IdealPlant::new(&vehicle, x0, step),
        })
    }

    fn do_step(
        &mut self,
        values: &mut Values,
        _t: f64,
        h: f64,
        _log: &Logger,
    ) -> Result<(), String> {
        let cmd = Command {
            thrust: values[R::T],
            torque: Vector3::new(values[R::TAU_X], values[R::TAU_Y], values[R::TAU_Z]),
        };
        self.plant.advance(&cmd, h);
        let x = self.plant.state();
        if !x.is_finite() {
            return Err("the state became non-finite (inputs too large for the step?)".into());
        }
        write_state(values, &x);
        Ok(())
    }

    fn save(&self, out: &mut Vec<u8>) {
        let x = &self.plant.state;
        let q = x.q.quaternion();
        for v in [
            x.p.x, x.p.y, x.p.z, x.v.x, x.v.y, x.v.z, q.w, q.i, q.j, q.k, x.omega.x, x.omega.y,
            x.omega.z,
        ] {
            bytes::put_f64(out, v);
        }
    }

    fn load(
        values: &Values,
        data: &[u8],
        _current: Option<&Self>,
        _log: &Logger,
    ) -> Result<Self, String> {
        let mut r = Reader::new(data);
        let mut a = [0.0; 13];
        for x in a.iter_mut() {
            *x = r.f64()?;
        }
        r.finish()?;
        let x = State {
            p: Vector3::new(a[0], a[1], a[2]),
            v: Vector3::new(a[3], a[4], a[5]),
            q: UnitQuaternion::new_unchecked(Quaternion::new(a[6], a[7], a[8], a[9])),
            omega: Vector3::new(a[10], a[11], a[12]),
        };
        Ok(Plant {
            plant: IdealPlant::new(&vehicle_from(values)?, x, step_from(values)?),
        })
    }

    fn documentation() -> String {
        include_str!("../doc/plant.html").to_string()
    }
}
