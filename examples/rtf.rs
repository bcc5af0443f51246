//! Ideal-plant closed-loop real-time factor of the paper flight (no output).
use std::time::Instant;
use uav_erg::design::Design;
use uav_erg::model::IdealPlant;
use uav_erg::model::State;
use uav_erg::scenario::Scenario;
use uav_erg::sim::{self, Geometry};

struct NoGeo;
impl Geometry for NoGeo {
    fn distances(&mut self, _t: f64, _x: &State) -> (f64, f64) {
        (f64::INFINITY, f64::INFINITY)
    }
    fn first_contact(&self) -> Option<f64> {
        None
    }
}

fn main() {
    let s = Scenario::paper();
    let d = Design::new(&s.params()).unwrap();
    let n: usize = std::env::args().nth(1).map_or(7, |a| a.parse().unwrap());
    let mut v = vec![];
    for _ in 0..n {
        let mut plant = IdealPlant::new(&d.params.vehicle, s.initial_state(), s.sim.plant_step_s);
        let t0 = Instant::now();
        let sum = sim::fly(&s, &d, &mut plant, &mut NoGeo, true, "x", |_| {}).unwrap();
        let w = t0.elapsed().as_secs_f64();
        std::hint::black_box(&sum);
        v.push(sum.duration_s / w);
    }
    v.sort_by(f64::total_cmp);
    println!(
        "rtf median {:.0} min {:.0} max {:.0}",
        v[n / 2],
        v[0],
        v[n - 1]
    );
}
