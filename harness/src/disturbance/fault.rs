//! Rotor faults: each `[[faults]]` entry sets a rotor's efficiency (the factor on its
//! thrust and reaction torque, the quadrotor's `efficiency` hook) from its time on, as a
//! step or a linear degradation (`ramp_s`).

use uav_erg::disturbance::{FaultSpec, ROTORS};

#[derive(Debug, Clone, Default, PartialEq)]
pub struct Faults(pub Vec<FaultSpec>);

impl Faults {
    /// Efficiencies at time t: 1 for a healthy rotor; a rotor with several faults takes
    /// the latest one that has happened.
    pub fn at(&self, t: f64) -> [f64; ROTORS] {
        self.select(t, |_| true)
    }

    /// What the flight controller is told at time t: the efficiency of the rotors whose
    /// latest fault is `reported`, 1 for the others (silent faults are not told).
    pub fn reported_at(&self, t: f64) -> [f64; ROTORS] {
        let latest = self.latest(t);
        core::array::from_fn(|i| match latest[i] {
            Some(f) if f.reported => f.efficiency_at(t),
            _ => 1.0,
        })
    }

    /// Whether any fault is reported.
    pub fn any_reported(&self) -> bool {
        self.0.iter().any(|f| f.reported)
    }

    /// The earliest fault time (None: no fault).
    pub fn first_time(&self) -> Option<f64> {
        self.0.iter().map(|f| f.t).reduce(f64::min)
    }

    fn latest(&self, t: f64) -> [Option<&FaultSpec>; ROTORS] {
        let mut latest: [Option<&FaultSpec>; ROTORS] = [None; ROTORS];
        for f in &self.0 {
            let i = f.rotor - 1;
            if f.t <= t && latest[i].is_none_or(|g| f.t >= g.t) {
                latest[i] = Some(f);
            }
        }
        latest
    }

    fn select(&self, t: f64, keep: impl Fn(&FaultSpec) -> bool) -> [f64; ROTORS] {
        let latest = self.latest(t);
        core::array::from_fn(|i| match latest[i] {
            Some(f) if keep(f) => f.efficiency_at(t),
            _ => 1.0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fault_acts_from_its_time_on() {
        let f = Faults(vec![FaultSpec::step(3, 0.7, 2.0)]);
        assert_eq!(f.at(1.999), [1.0; 4]);
        assert_eq!(f.at(2.0), [1.0, 1.0, 0.7, 1.0]);
        assert_eq!(f.at(50.0), [1.0, 1.0, 0.7, 1.0]);
        assert_eq!(f.reported_at(50.0), [1.0; 4], "silent");
    }

    #[test]
    fn a_ramp_degrades_linearly_and_a_reported_fault_is_told() {
        let f = Faults(vec![FaultSpec {
            ramp_s: 2.0,
            reported: true,
            ..FaultSpec::step(2, 0.6, 1.0)
        }]);
        assert_eq!(f.at(1.0), [1.0; 4]);
        assert!((f.at(2.0)[1] - 0.8).abs() < 1e-15);
        assert_eq!(f.at(3.0)[1], 0.6);
        assert_eq!(f.reported_at(2.0), f.at(2.0));
    }
}
