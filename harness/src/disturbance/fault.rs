//! Rotor faults: each `[[faults]]` entry sets a rotor's efficiency (the factor on its
//! thrust and reaction torque, the quadrotor's `efficiency` hook) from its time on.

use uav_erg::disturbance::{FaultSpec, ROTORS};

#[derive(Debug, Clone, Default, PartialEq)]
pub struct Faults(pub Vec<FaultSpec>);

impl Faults {
    /// Efficiencies at time t: 1 for a healthy rotor; a rotor with several faults takes
    /// the latest one that has happened.
    pub fn at(&self, t: f64) -> [f64; ROTORS] {
        let mut eta = [1.0; ROTORS];
        let mut when = [f64::NEG_INFINITY; ROTORS];
        for f in &self.0 {
            let i = f.rotor - 1;
            if f.t <= t && f.t >= when[i] {
                eta[i] = f.efficiency;
                when[i] = f.t;
            }
        }
        eta
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fault_acts_from_its_time_on() {
        let f = Faults(vec![FaultSpec {
            rotor: 3,
            efficiency: 0.7,
            t: 2.0,
        }]);
        assert_eq!(f.at(1.999), [1.0; 4]);
        assert_eq!(f.at(2.0), [1.0, 1.0, 0.7, 1.0]);
        assert_eq!(f.at(50.0), [1.0, 1.0, 0.7, 1.0]);
    }
}
