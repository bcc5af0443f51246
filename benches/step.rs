//! One controller + ERG step (cascade, all margins, navigation field, Euler update) at
//! representative states of the paper flight (one wall, one sphere): the sample at
//! t = 10 s (circulating around the sphere, obstacle margin active) and t = 20 s
//! (free flight, torque margin active).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use uav_erg::design::Design;
use uav_erg::erg::Governor;
use uav_erg::model::IdealPlant;
use uav_erg::scenario::Scenario;
use uav_erg::sim::{fly, BallGeometry, Sample};

fn states() -> (Design, Vec<(Sample, Governor)>) {
    let s = Scenario::paper();
    let d = Design::new(&s.params()).unwrap();
    let mut plant = IdealPlant::new(&d.params.vehicle, s.initial_state(), s.sim.plant_step_s);
    let mut geo = BallGeometry::for_scenario(&s);
    let mut picked = Vec::new();
    fly(&s, &d, &mut plant, &mut geo, true, "ideal", |x| {
        if (x.t - 10.0).abs() < 1e-9 || (x.t - 20.0).abs() < 1e-9 {
            picked.push((*x, Governor::at(x.out.w, x.out.theta)));
        }
    })
    .unwrap();
    (d, picked)
}

fn bench(c: &mut Criterion) {
    let (d, picked) = states();
    for (name, (sample, gov)) in ["step_near_sphere_t10", "step_free_flight_t20"]
        .iter()
        .zip(&picked)
    {
        c.bench_function(name, |b| {
            b.iter(|| {
                let mut g = *gov;
                black_box(g.step(
                    black_box(&d),
                    black_box(&sample.x),
                    black_box(&sample.reference),
                ))
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
