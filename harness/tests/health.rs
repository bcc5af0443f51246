//! The rotor health estimator (`uav_erg::health`, issue 20) on the motor-level quadrotor:
//! the paper flight with rotor 1 at 70 % from t = 2 s (convergence and detection times),
//! and nominal flights (no detection, with and without sensor noise on what the
//! estimator reads).
//!
//! The estimator runs beside the flight controller: after each controller sample it reads
//! the state and the rotor commands the mixer gave for that sample. Its decisions are not
//! fed back (the allocation still assumes healthy rotors): this measures the estimate.
//!
//! `cargo test --release -p uav-erg-harness --test health -- --nocapture` prints the
//! measured figures.

use nalgebra::{UnitQuaternion, Vector3};
use uav_erg::design::Design;
use uav_erg::disturbance::FaultSpec;
use uav_erg::health::{HealthConfig, HealthEstimator};
use uav_erg::model::{Command, Plant, State};
use uav_erg::rng::SplitMix64;
use uav_erg::scenario::Scenario;
use uav_erg::sim::{self, BallGeometry};
use uav_erg_harness::disturbance::fault::Faults;
use uav_erg_harness::disturbance::DisturbedPlant;
use uav_erg_harness::plant::AnyPlant;
use uav_erg_harness::quad::QuadrotorPlant;

/// Sensor noise on what the estimator reads (the robustness campaign's "sensor noise"
/// class: sigma_v = 0.05 m/s, sigma_attitude = 0.3 deg, sigma_omega = 0.005 rad/s).
struct Noise {
    rng: SplitMix64,
    sigma_v: f64,
    sigma_att: f64,
    sigma_omega: f64,
}

impl Noise {
    fn campaign(seed: u64) -> Noise {
        Noise {
            rng: SplitMix64::new(seed),
            sigma_v: 0.05,
            sigma_att: 0.3f64.to_radians(),
            sigma_omega: 0.005,
        }
    }

    fn measure(&mut self, x: &State) -> State {
        let mut n = |s: f64| {
            Vector3::new(
                s * self.rng.normal(),
                s * self.rng.normal(),
                s * self.rng.normal(),
            )
        };
        let (dv, da, dw) = (n(self.sigma_v), n(self.sigma_att), n(self.sigma_omega));
        State {
            p: x.p,
            v: x.v + dv,
            q: UnitQuaternion::from_scaled_axis(da) * x.q,
            omega: x.omega + dw,
        }
    }
}

/// The disturbed quadrotor with the estimator watching it.
struct Watched {
    plant: DisturbedPlant,
    est: HealthEstimator,
    noise: Option<Noise>,
    /// (t, estimate) per sample.
    log: Vec<(f64, [f64; 4])>,
}

impl Plant for Watched {
    fn state(&self) -> State {
        self.plant.state()
    }

    fn advance(&mut self, cmd: &Command, dt: f64) {
        let f = match &self.plant.inner {
            AnyPlant::Quadrotor(q) => q.allocate(cmd).f,
            _ => unreachable!("the quadrotor plant"),
        };
        self.plant.advance(cmd, dt);
        let x = self.plant.state();
        let x = match &mut self.noise {
            Some(n) => n.measure(&x),
            None => x,
        };
        self.est.update(&x, &f, dt);
        self.log.push((self.est.time(), self.est.estimate()));
    }

    fn models_actuators(&self) -> bool {
        true
    }
}

struct Flight {
    log: Vec<(f64, [f64; 4])>,
    detected: [Option<f64>; 4],
    reached: bool,
}

fn fly(duration_s: f64, faults: Vec<FaultSpec>, noise: Option<Noise>) -> Flight {
    let mut s = Scenario::paper();
    s.duration_s = duration_s;
    let design = Design::new(&s.params()).unwrap();
    let quad = QuadrotorPlant::new(&s).unwrap();
    let mixer = quad.mixer().allocator.clone();
    let config = HealthConfig::for_rotors(&s.rotors.unwrap());
    let x0 = quad.state();
    let plant = DisturbedPlant::new(AnyPlant::Quadrotor(Box::new(quad)), None, Faults(faults));
    let mut w = Watched {
        plant,
        est: HealthEstimator::new(&s.params().vehicle, &mixer, config, &x0),
        noise,
        log: Vec::new(),
    };
    let mut geo = BallGeometry::for_scenario(&s);
    let sum = sim::fly(&s, &design, &mut w, &mut geo, true, "quadrotor", |_| {}).unwrap();
    Flight {
        detected: w.est.detected(),
        log: w.log,
        reached: sum.reached,
    }
}

/// The largest |eta_i - 1| over rotors `rotors` from t_from on.
fn worst_deviation(f: &Flight, rotors: &[usize], target: f64, t_from: f64) -> f64 {
    f.log
        .iter()
        .filter(|(t, _)| *t >= t_from)
        .flat_map(|(_, e)| rotors.iter().map(move |&i| (e[i] - target).abs()))
        .fold(0.0, f64::max)
}

/// The first time from which rotor i's estimate stays within tol of target.
fn settled(f: &Flight, i: usize, target: f64, tol: f64) -> Option<f64> {
    let mut t_in = None;
    for (t, e) in &f.log {
        if (e[i] - target).abs() <= tol {
            t_in.get_or_insert(*t);
        } else {
            t_in = None;
        }
    }
    t_in
}

#[test]
fn rotor_1_at_70_percent_is_estimated_and_detected() {
    let t_fault = 2.0;
    let f = fly(12.0, vec![FaultSpec::step(1, 0.7, t_fault)], None);
    let t_conv = settled(&f, 0, 0.7, 0.05).expect("rotor 1 settles at 0.7") - t_fault;
    let t_conv_02 = settled(&f, 0, 0.7, 0.02).expect("rotor 1 settles at 0.7") - t_fault;
    let dev_others = worst_deviation(&f, &[1, 2, 3], 1.0, 0.0);
    let dev_before = worst_deviation(&f, &[0], 1.0, 0.0).min(
        f.log
            .iter()
            .filter(|(t, _)| *t < t_fault)
            .map(|(_, e)| (e[0] - 1.0).abs())
            .fold(0.0, f64::max),
    );
    let final_est = f.log.last().unwrap().1;
    let detection = f.detected[0].map(|t| t - t_fault);
    println!(
        "rotor 1 at 70 % from t = {t_fault} s: estimate within 0.05 of 0.7 after {t_conv:.3} s, within 0.02 after {t_conv_02:.3} s; final {final_est:.4?}; rotors 2-4 within {dev_others:.4} of 1, rotor 1 before the fault within {dev_before:.2e}; detected {detection:.3?} s after the fault; detections {:?}; reached {}",
        f.detected, f.reached
    );
    assert!(
        t_conv < 0.5,
        "stated: within 0.05 of 0.7 in 0.5 s ({t_conv} s)"
    );
    assert!(
        dev_others < 0.05,
        "the healthy rotors stay within 0.05 of 1 ({dev_others})"
    );
    assert!(dev_before < 0.01);
    let detection = detection.expect("rotor 1's fault detected");
    assert!(
        (0.0..0.4).contains(&detection),
        "stated: detected within 0.4 s ({detection} s)"
    );
    assert_eq!(f.detected[1..], [None; 3], "no other rotor detected");
}

#[test]
fn the_nominal_paper_flight_detects_nothing() {
    let f = fly(60.0, Vec::new(), None);
    let dev = worst_deviation(&f, &[0, 1, 2, 3], 1.0, 0.0);
    println!(
        "nominal paper flight, 60 s: largest |eta - 1| = {dev:.2e}, detections {:?}, reached {}",
        f.detected, f.reached
    );
    assert!(f.reached);
    assert_eq!(f.detected, [None; 4]);
    assert!(dev < 0.05, "{dev}");
}

#[test]
fn sensor_noise_on_the_estimator_detects_nothing() {
    let mut worst: f64 = 0.0;
    for seed in 1..=3 {
        let f = fly(60.0, Vec::new(), Some(Noise::campaign(seed)));
        let dev = worst_deviation(&f, &[0, 1, 2, 3], 1.0, 0.25);
        println!("nominal paper flight with the estimator's sensor noise (seed {seed}): largest |eta - 1| after the warm-up = {dev:.3}, detections {:?}", f.detected);
        assert_eq!(f.detected, [None; 4], "seed {seed}");
        worst = worst.max(dev);
    }
    assert!(worst < 0.15);
}
