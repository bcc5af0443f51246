//! The rotor table and the scenario's `[rotors]` resolved into body-frame vectors.

use crate::error::HarnessError;
use nalgebra::Vector3;
use uav_erg::rotors::{MixerPriority, RotorsSpec};
use uav_erg::scenario::Scenario;
use uav_erg::ParamError;

pub use uav_erg::rotors::{RotorGeometry, QUAD_X};

/// The rotor table as a markdown table (for the README and `uav-erg design`).
pub fn table_markdown(arm_m: f64) -> String {
    let mut s = String::from(
        "| rotor | position | r_i (FRD) [m] | spin (seen from above) | reaction torque about b3 |\n|---|---|---|---|---|\n",
    );
    for g in QUAD_X {
        s += &format!(
            "| {} | {} | ({:+.4}, {:+.4}, {:+.4}) | {} | {}k_m w^2 |\n",
            g.number,
            g.name,
            arm_m * g.dir[0],
            arm_m * g.dir[1],
            arm_m * g.dir[2],
            if g.spin > 0 {
                "counter-clockwise"
            } else {
                "clockwise"
            },
            if g.spin > 0 { "+" } else { "-" },
        );
    }
    s
}

/// The `[rotors]` data as the physics uses it.
#[derive(Debug, Clone, PartialEq)]
pub struct Rotors {
    /// Hub positions r_i, body frame \[m\].
    pub r: [Vector3<f64>; 4],
    /// Spin senses s_i (+-1).
    pub spin: [f64; 4],
    pub k_f: f64,
    pub k_m: f64,
    pub w_min: f64,
    pub w_max: f64,
    pub tau_m: f64,
    pub k_d: f64,
    pub c_d: Vector3<f64>,
    pub priority: MixerPriority,
}

impl Rotors {
    /// From a checked spec (the scenario parser checks it; this checks again for
    /// specs built in code).
    pub fn from_spec(spec: &RotorsSpec) -> Result<Rotors, HarnessError> {
        spec.check()?;
        let spin = spec.spin.unwrap_or(QUAD_X.map(|g| g.spin));
        Ok(Rotors {
            r: QUAD_X.map(|g| spec.arm_m * Vector3::from(g.dir)),
            spin: spin.map(f64::from),
            k_f: spec.k_f,
            k_m: spec.k_m,
            w_min: spec.w_min,
            w_max: spec.w_max,
            tau_m: spec.tau_m,
            k_d: spec.k_d,
            c_d: Vector3::from(spec.c_d),
            priority: spec.priority,
        })
    }

    /// The scenario's `[rotors]`, or `scenarios/paper.toml`'s when the scenario has none
    /// (every shipped scenario flies the paper's vehicle).
    pub fn spec_of(scenario: &Scenario) -> RotorsSpec {
        scenario.rotors.unwrap_or_else(|| {
            Scenario::paper()
                .rotors
                .expect("scenarios/paper.toml has a [rotors] section")
        })
    }

    /// Lowest and highest rotor thrust \[N\].
    pub fn f_min(&self) -> f64 {
        self.k_f * self.w_min * self.w_min
    }

    pub fn f_max(&self) -> f64 {
        self.k_f * self.w_max * self.w_max
    }

    /// The rotor speed that gives thrust f (f clamped at 0).
    pub fn speed_of(&self, f: f64) -> f64 {
        (f.max(0.0) / self.k_f).sqrt()
    }

    /// Speed of every rotor in hover at mass m, gravity g, or a typed error if the
    /// rotors cannot hover the vehicle.
    pub fn hover_speed(&self, m: f64, g: f64) -> Result<f64, HarnessError> {
        let w = self.speed_of(m * g / 4.0);
        if !(self.w_min..=self.w_max).contains(&w) {
            return Err(HarnessError::Param(ParamError::Invalid {
                field: "rotors.w_max".into(),
                value: format!("{} (hover needs {w:.3} rad/s per rotor)", self.w_max),
                rule: "the rotors must hover the vehicle: w_min <= sqrt(m g / (4 k_f)) <= w_max",
            }));
        }
        Ok(w)
    }
}
