use std::time::Instant;
use uav_erg::design::Design;
use uav_erg::erg::Governor;
use uav_erg::model::{Command, IdealPlant, Plant};
use uav_erg::scenario::Scenario;
fn main() {
    let s = Scenario::paper();
    let d = Design::new(&s.params()).unwrap();
    let r = s.reference_at(1.0);
    let n = 60000;
    let (mut ba, mut bb) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..15 {
        // one chain
        let mut p1 = IdealPlant::new(&d.params.vehicle, s.initial_state(), 1e-3);
        let mut g1 = Governor::new(&d, &p1.state(), None).unwrap();
        let t0 = Instant::now();
        for _ in 0..n {
            let o = g1.step(&d, &p1.state(), &r);
            p1.advance(
                &Command {
                    thrust: o.thrust,
                    torque: o.torque,
                },
                1e-3,
            );
        }
        let a = t0.elapsed().as_secs_f64() / n as f64 * 1e9;
        std::hint::black_box(&p1.state);
        // two interleaved chains
        let mut p1 = IdealPlant::new(&d.params.vehicle, s.initial_state(), 1e-3);
        let mut g1 = Governor::new(&d, &p1.state(), None).unwrap();
        let mut p2 = p1.clone();
        let mut g2 = g1;
        let t0 = Instant::now();
        for _ in 0..n {
            let o = g1.step(&d, &p1.state(), &r);
            let o2 = g2.step(&d, &p2.state(), &r);
            p1.advance(
                &Command {
                    thrust: o.thrust,
                    torque: o.torque,
                },
                1e-3,
            );
            p2.advance(
                &Command {
                    thrust: o2.thrust,
                    torque: o2.torque,
                },
                1e-3,
            );
        }
        let b = t0.elapsed().as_secs_f64() / n as f64 * 1e9;
        std::hint::black_box((&p1.state, &p2.state));
        ba = ba.min(a);
        bb = bb.min(b);
    }
    println!("best: one chain {ba:.0} ns/sample, two interleaved {bb:.0} ns per pair");
}
