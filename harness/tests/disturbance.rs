//! Disturbances and imperfections (issue 10): the Dryden filter's variance,
//! autocorrelation and spectrum (statistical, tolerances stated), the sensing noise and
//! delay as specified, mismatch reaching the plant and not the controller, faults.

use nalgebra::Vector3;
use std::f64::consts::PI;
use uav_erg::design::Design;
use uav_erg::disturbance::{DrydenSpec, FaultSpec, MismatchSpec, SensingSpec};
use uav_erg::erg::Governor;
use uav_erg::model::{IdealPlant, Plant, State};
use uav_erg::scenario::Scenario;
use uav_erg::sim::{fly_sensed, BallGeometry, Sensor};
use uav_erg_harness::disturbance::dryden::{Dryden, DrydenWind};
use uav_erg_harness::disturbance::sensing::{angle_between, NoisyDelayed};
use uav_erg_harness::disturbance::wind::Wind;
use uav_erg_harness::flight::{fly_scenario, FlyOptions};
use uav_erg_harness::plant::PlantKind;

/// Samples of the three channels at step h.
fn dryden_samples(sigma: [f64; 3], t: [f64; 3], h: f64, n: usize, seed: u64) -> [Vec<f64>; 3] {
    let mut d = Dryden::new(sigma, t, seed);
    let mut out = [
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    ];
    for _ in 0..n {
        let y = d.advance(h);
        for k in 0..3 {
            out[k].push(y[k]);
        }
    }
    out
}

fn autocorr(x: &[f64], lag: usize) -> f64 {
    let n = x.len() - lag;
    (0..n).map(|i| x[i] * x[i + lag]).sum::<f64>() / n as f64
}

/// Welch estimate of the one-sided PSD [units^2 / (rad/s)] at angular frequency omega:
/// Hann-windowed segments of m samples, half overlap, the DFT at omega by a direct sum.
fn welch(x: &[f64], h: f64, m: usize, omega: f64) -> f64 {
    let w: Vec<f64> = (0..m)
        .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / m as f64).cos())
        .collect();
    let u: f64 = w.iter().map(|a| a * a).sum();
    let (mut acc, mut segs) = (0.0, 0);
    let mut start = 0;
    while start + m <= x.len() {
        let (mut re, mut im) = (0.0, 0.0);
        for i in 0..m {
            let ph = omega * h * i as f64;
            re += w[i] * x[start + i] * ph.cos();
            im -= w[i] * x[start + i] * ph.sin();
        }
        acc += re * re + im * im;
        segs += 1;
        start += m / 2;
    }
    2.0 * h * acc / (segs as f64 * 2.0 * PI * u)
}

fn phi_u(sigma: f64, t: f64, w: f64) -> f64 {
    sigma * sigma * (2.0 * t / PI) / (1.0 + (t * w).powi(2))
}

fn phi_v(sigma: f64, t: f64, w: f64) -> f64 {
    let x2 = (t * w).powi(2);
    sigma * sigma * (t / PI) * (1.0 + 3.0 * x2) / (1.0 + x2).powi(2)
}

#[test]
fn dryden_has_the_specified_variance_autocorrelation_and_spectrum() {
    // T = 1 s (e.g. L = 10 m at V = 10 m/s), h = 0.02 s, 10^6 samples = 20 000 s:
    // about 10 000 correlation times, so the variance estimate's relative standard
    // deviation is about sqrt(2 T / (N h)) = 1 %: tolerance 5 % (5 sigma).
    let (sigma, t, h, n) = ([1.5, 1.0, 0.7], [1.0, 1.0, 0.5], 0.02, 1_000_000);
    let y = dryden_samples(sigma, t, h, n, 42);
    for k in 0..3 {
        let mean = y[k].iter().sum::<f64>() / n as f64;
        let var = autocorr(&y[k], 0);
        eprintln!(
            "channel {k}: mean {mean:.4}, sigma {:.4} (specified {})",
            var.sqrt(),
            sigma[k]
        );
        assert!(mean.abs() < 0.05 * sigma[k], "channel {k}: mean {mean}");
        assert!(
            (var / (sigma[k] * sigma[k]) - 1.0).abs() < 0.05,
            "channel {k}: variance {var} vs {}",
            sigma[k] * sigma[k]
        );
        // autocorrelation at lags T/2, T, 2T: u: e^{-tau/T}; v, w: (1 - tau/2T) e^{-tau/T}
        // (absolute tolerance 0.04 sigma^2, about 4 standard errors)
        for frac in [0.5, 1.0, 2.0] {
            let lag = (frac * t[k] / h).round() as usize;
            let tau = lag as f64 * h;
            let r = autocorr(&y[k], lag) / (sigma[k] * sigma[k]);
            let expect = if k == 0 {
                (-tau / t[k]).exp()
            } else {
                (1.0 - tau / (2.0 * t[k])) * (-tau / t[k]).exp()
            };
            assert!(
                (r - expect).abs() < 0.04,
                "channel {k}: R({tau}) / sigma^2 = {r:.4}, Dryden {expect:.4}"
            );
        }
        // spectrum at 0.3/T, 1/T, 3/T rad/s: Welch with 1024-sample segments (~1950
        // half-overlapping segments: relative standard error ~3 %; Hann leakage and
        // aliasing below 1 % here): tolerance 12 %.
        for wt in [0.3, 1.0, 3.0] {
            let w = wt / t[k];
            let est = welch(&y[k], h, 1024, w);
            let exact = if k == 0 {
                phi_u(sigma[k], t[k], w)
            } else {
                phi_v(sigma[k], t[k], w)
            };
            eprintln!("channel {k}: PSD at {w:.2} rad/s {est:.4e}, Dryden {exact:.4e}");
            assert!(
                (est / exact - 1.0).abs() < 0.12,
                "channel {k}: PSD at {w} rad/s {est} vs {exact}"
            );
        }
    }
    // deterministic for a seed, different for another
    let a = dryden_samples(sigma, t, h, 100, 42);
    assert_eq!(a[1], y[1][..100].to_vec());
    let b = dryden_samples(sigma, t, h, 100, 43);
    assert_ne!(a[1], b[1]);
}

#[test]
fn dryden_wind_adds_turbulence_along_the_mean_wind_axes() {
    let spec = DrydenSpec {
        sigma: [1.0, 0.0, 0.0],
        length: [30.0, 30.0, 10.0],
        airspeed: None,
    };
    // mean along +y: only the longitudinal channel is on, so the gust is along y
    let mut w = DrydenWind::new(Vector3::new(0.0, 5.0, 0.0), &spec, 3);
    let mut dev = 0.0f64;
    for k in 0..2000 {
        let v = w.update(k as f64 * 1e-3, &Vector3::zeros());
        assert!(v.x.abs() < 1e-12 && v.z.abs() < 1e-12, "{v}");
        dev = dev.max((v.y - 5.0).abs());
    }
    assert!(dev > 0.0);
}

#[test]
fn sensing_noise_has_the_specified_sigma_per_channel() {
    let spec = SensingSpec {
        sigma_p: 0.05,
        sigma_v: 0.1,
        sigma_attitude_deg: 1.0,
        sigma_omega: 0.02,
        delay_samples: 0,
        seed: 9,
    };
    let mut s = NoisyDelayed::new(&spec);
    let x = State::at_rest(Vector3::new(1.0, 2.0, 3.0), 0.3);
    let n = 40_000;
    let (mut sp, mut sv, mut sa, mut so) = (0.0, 0.0, 0.0, 0.0);
    for k in 0..n {
        let m = s.measure(k as f64 * 1e-3, &x);
        sp += (m.p - x.p).norm_squared();
        sv += (m.v - x.v).norm_squared();
        sa += angle_between(&x.q, &m.q).powi(2);
        so += (m.omega - x.omega).norm_squared();
    }
    // per-axis sigma from 3 n squared deviations: relative standard error 0.2 %; 2 %
    let per_axis = |s: f64| (s / (3.0 * n as f64)).sqrt();
    for (name, got, want) in [
        ("p", per_axis(sp), spec.sigma_p),
        ("v", per_axis(sv), spec.sigma_v),
        (
            "attitude",
            per_axis(sa),
            spec.sigma_attitude_deg.to_radians(),
        ),
        ("omega", per_axis(so), spec.sigma_omega),
    ] {
        assert!(
            (got / want - 1.0).abs() < 0.02,
            "{name}: sigma {got} vs {want}"
        );
    }
}

/// A sensor that keeps what it was given and what it returned.
struct Recording<S: Sensor> {
    inner: S,
    truth: Vec<State>,
    measured: Vec<State>,
}

impl<S: Sensor> Sensor for Recording<S> {
    fn measure(&mut self, t: f64, x: &State) -> State {
        let m = self.inner.measure(t, x);
        self.truth.push(*x);
        self.measured.push(m);
        m
    }
}

/// A geometry that records the states it was asked about.
struct Seen(BallGeometry, Vec<State>);
impl uav_erg::sim::Geometry for Seen {
    fn distances(&mut self, t: f64, x: &State) -> (f64, f64) {
        self.1.push(*x);
        self.0.distances(t, x)
    }
    fn first_contact(&self) -> Option<f64> {
        self.0.first_contact()
    }
}

#[test]
fn a_delayed_flight_feeds_the_controller_the_true_state_shifted_and_the_geometry_the_true_state() {
    let mut s = Scenario::paper();
    s.duration_s = 6.0;
    for delay in [1u32, 7, 20] {
        let design = Design::new(&s.params()).unwrap();
        let mut plant = IdealPlant::new(&design.params.vehicle, s.initial_state(), 1e-3);
        let mut geo = Seen(BallGeometry::for_scenario(&s), Vec::new());
        let mut gov = Governor::new(&design, &plant.state(), None).unwrap();
        let spec = SensingSpec {
            delay_samples: delay,
            ..Default::default()
        };
        let mut sensor = Recording {
            inner: NoisyDelayed::new(&spec),
            truth: vec![],
            measured: vec![],
        };
        let mut samples = Vec::new();
        fly_sensed(
            &s,
            &design,
            &mut plant,
            &mut geo,
            &mut gov,
            &mut sensor,
            "",
            |x| samples.push(x.x),
        )
        .unwrap();
        let d = delay as usize;
        assert_eq!(sensor.truth.len(), samples.len());
        for (k, m) in sensor.measured.iter().enumerate() {
            // the controller's state at sample k is the true state at k - D (the first before D)
            assert_eq!(
                *m,
                samples[k.saturating_sub(d)],
                "delay {delay}, sample {k}"
            );
        }
        // the collision check and the recorded samples see the true state
        assert_eq!(geo.1, samples);
        assert_eq!(sensor.truth, samples);
    }
}

#[test]
fn a_mass_mismatch_reaches_the_plant_and_not_the_controller() {
    // hover at the origin: with the plant heavier by f, the controller's thrust
    // m_nom (kp e_z + g) balances m_nom f g at e_z = g (f - 1) / kp (z down: sags)
    let mut s = Scenario::from_toml(include_str!("../../scenarios/paper.toml")).unwrap();
    s.walls.clear();
    s.spheres.clear();
    s.references[0].r = [0.0, 0.0, 0.0];
    s.references[0].phi_deg = 0.0;
    s.duration_s = 25.0;
    s.mismatch = MismatchSpec {
        mass: 1.2,
        ..Default::default()
    };
    let f = fly_scenario(
        &s,
        &FlyOptions {
            plant: PlantKind::Ideal,
            erg: true,
            record: false,
            progress: false,
        },
    )
    .unwrap();
    assert_eq!(
        f.design.params.vehicle.m, 2.0,
        "the controller keeps the nominal mass"
    );
    let sag = f.summary.final_position[2];
    let expect = 9.81 * 0.2 / s.gains.kp;
    eprintln!("mass x1.2: final z {sag:.4} m, predicted {expect:.4} m");
    assert!(
        (sag - expect).abs() < 0.01 * expect,
        "sag {sag} vs {expect}"
    );
}

#[test]
fn a_thrust_coefficient_mismatch_and_a_fault_reach_the_quadrotor_plant() {
    let mut s = Scenario::from_toml(include_str!("../../scenarios/paper.toml")).unwrap();
    s.walls.clear();
    s.spheres.clear();
    s.references[0].r = [0.0, 0.0, 0.0];
    s.references[0].phi_deg = 0.0;
    s.duration_s = 20.0;
    let opts = FlyOptions {
        plant: PlantKind::Quadrotor,
        erg: true,
        record: false,
        progress: false,
    };
    // k_f x 0.8: the rotors give 0.8 of the thrust the (nominal) mixer asks for
    s.mismatch.k_f = 0.8;
    let f = fly_scenario(&s, &opts).unwrap();
    let sag = f.summary.final_position[2];
    let expect = 9.81 * (1.0 / 0.8 - 1.0) / s.gains.kp;
    eprintln!("k_f x0.8: final z {sag:.4} m, predicted {expect:.4} m");
    assert!(
        (sag - expect).abs() < 0.03 * expect,
        "sag {sag} vs {expect}"
    );
    // a rotor at 70 % from t = 2 s: the vehicle no longer hovers level at the origin
    // as it did, and the design is untouched
    s.mismatch = MismatchSpec::default();
    let healthy = fly_scenario(&s, &opts).unwrap();
    s.faults = vec![FaultSpec::step(1, 0.7, 2.0)];
    let faulty = fly_scenario(&s, &opts).unwrap();
    assert_eq!(faulty.design, healthy.design);
    let (a, b) = (
        healthy.summary.final_position,
        faulty.summary.final_position,
    );
    eprintln!("rotor 1 at 70 %: final {b:?}, healthy {a:?}");
    assert!((Vector3::from(a) - Vector3::from(b)).norm() > 1e-3);
}

/// The design report's inner-loop phase margin includes the sensing delay:
/// `delay_samples` whole controller samples, each of `erg.erg_step`, added to the
/// zero-order hold's half sample, and a longer delay leaves less phase.
#[test]
fn phase_margin_includes_the_sensing_delay() {
    use uav_erg_harness::quad::analysis::QuadAnalysis;
    let mut s = Scenario::from_file(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/paper_wind.toml"
    )))
    .unwrap();
    s.sensing.delay_samples = 0;
    let none = QuadAnalysis::new(&s).unwrap().inner_loop;
    s.sensing.delay_samples = 10;
    let ten = QuadAnalysis::new(&s).unwrap().inner_loop;
    assert_eq!(none.sensing_delay_s, 0.0);
    assert_eq!(ten.sensing_delay_s, 10.0 * s.erg.erg_step);
    assert_eq!(ten.delay_s, ten.zoh_delay_s + ten.sensing_delay_s);
    for (a, b) in none.axes.iter().zip(&ten.axes) {
        assert!(
            b.phase_margin_deg < a.phase_margin_deg,
            "{}: {} deg with 10 samples of delay, {} deg without",
            a.axis,
            b.phase_margin_deg,
            a.phase_margin_deg
        );
    }
}
