//! Model mismatch: the plant is built from a copy of the scenario whose vehicle mass and
//! inertia and whose `[rotors]` arm length and k_f are scaled by `[mismatch]`; the
//! controller's design keeps the scenario's nominal values.

use uav_erg::scenario::Scenario;

/// The scenario the plant is built from (the scenario itself when there is no mismatch).
pub fn plant_scenario(scenario: &Scenario) -> Scenario {
    let f = scenario.mismatch;
    let mut s = scenario.clone();
    if f.is_none() {
        return s;
    }
    s.vehicle.m *= f.mass;
    for row in &mut s.vehicle.j {
        for x in row {
            *x *= f.inertia;
        }
    }
    if f.arm_length != 1.0 || f.k_f != 1.0 {
        let mut r = scenario.rotors_flown();
        r.arm_m *= f.arm_length;
        r.k_f *= f.k_f;
        s.rotors = Some(r);
    }
    s
}

/// The flight controller keeps the nominal `[rotors]` (mixer, thrust-to-speed map) when
/// the plant's differ.
pub fn keep_nominal_mixer(
    plant: &mut crate::quad::QuadrotorPlant,
    scenario: &Scenario,
) -> Result<(), crate::HarnessError> {
    let f = scenario.mismatch;
    if f.arm_length != 1.0 || f.k_f != 1.0 {
        let nominal = crate::quad::params::Rotors::from_spec(&scenario.rotors_flown())?;
        plant.set_controller_rotors(nominal)?;
    }
    Ok(())
}
