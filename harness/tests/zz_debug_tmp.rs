use uav_erg::design::Design;
use uav_erg::erg::{Direct, Navigator, Reference, StepOutput};
use uav_erg::model::{IdealPlant, State};
use uav_erg::scenario::Scenario;
use uav_erg::sim;
use uav_erg_harness::collision::ParryGeometry;
struct Sat;
impl Navigator for Sat {
    fn step(&mut self, d: &Design, x: &State, r: &Reference) -> StepOutput {
        let mut o = Direct.step(d, x, r);
        let c = sim::saturate(o.thrust, o.torque, d.params.limits.t_max, d.params.limits.tau_max);
        o.thrust = c.thrust; o.torque = c.torque; o
    }
}
#[test]
fn dbg() {
    let mut s = Scenario::paper(); s.references[0].phi_deg = 0.0;
    let design = Design::new(&s.params()).unwrap();
    let mut p = IdealPlant::new(&s.params().vehicle, s.initial_state(), 1e-3);
    let mut g = ParryGeometry::for_scenario(&s);
    let sum = sim::fly_with(&s, &design, &mut p, &mut g, &mut Sat, "ideal", |x| {
        if (x.t * 1000.0).round() as u64 % 250 == 0 && x.t < 12.0 {
            println!("t {:.1} p {:?} T {:.2} tau {:.3} alpha {:.1} obs {:.2}", x.t, x.x.p.as_slice(), x.out.thrust, x.out.torque.norm(), x.out.alpha_err.to_degrees(), x.obstacle_dist_min);
        }
    }).unwrap();
    println!("{sum:?}");
}
