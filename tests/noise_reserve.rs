//! The sensing-noise reserves (`uav_erg::design::noise`), sampled as an adversary would:
//! every bound against the quantity it bounds, over the gains and noise the validator
//! accepts (kept where the reserve leaves a design: 7 sigma of attitude noise under
//! 20 deg), at random and at the worst directions, and the bounds' tightness checked so
//! that a vacuous bound (a factor too large) fails as well as one too small.

use nalgebra::{Matrix2, UnitQuaternion, Vector2, Vector3};
use uav_erg::control::{attitude_error, attitude_pd, error_angle};
use uav_erg::design::noise::{self, NOISE_QUANTILE, PER_SAMPLE_EXCEEDANCE};
use uav_erg::design::Design;
use uav_erg::params::{Gains, MeasurementNoise, Params};
use uav_erg::rng::SplitMix64;

fn unit(rng: &mut SplitMix64) -> Vector3<f64> {
    Vector3::from(rng.unit3())
}

fn random_rotation(rng: &mut SplitMix64, max_angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(unit(rng) * (rng.uniform() * max_angle))
}

/// |tau(x_meas) - tau(x)| <= hp k sigma_att / 2 + hd k sigma_omega (eq. 14), the attitude
/// noise a body rotation of norm up to k sigma_att and the rate noise up to k sigma_omega.
#[test]
fn the_torque_reserve_bounds_the_noise_torque() {
    let mut rng = SplitMix64::new(21);
    let k = NOISE_QUANTILE;
    let mut worst: f64 = 0.0;
    for i in 0..40_000 {
        let gains = Gains {
            kp: 1.0,
            kd: 1.0,
            hp: rng.range(0.05, 60.0),
            hd: rng.range(0.01, 12.0),
        };
        let mut p = Params::paper();
        p.gains = gains;
        p.noise = MeasurementNoise {
            sigma_attitude: rng.range(0.0, 20f64.to_radians() / k),
            sigma_omega: rng.range(0.0, 0.5),
            ..MeasurementNoise::default()
        };
        let reserve = noise::torque_reserve(&p);
        let q_c = random_rotation(&mut rng, std::f64::consts::PI);
        let q = q_c * random_rotation(&mut rng, 120f64.to_radians());
        let omega = unit(&mut rng) * rng.range(0.0, 20.0);
        // half the draws at the quantile exactly (the worst norm), half inside it
        let scale = if i % 2 == 0 { 1.0 } else { rng.uniform() };
        let n_q = unit(&mut rng) * (scale * k * p.noise.sigma_attitude);
        let n_w = unit(&mut rng) * (scale * k * p.noise.sigma_omega);
        let q_meas = q * UnitQuaternion::from_scaled_axis(n_q);
        let tau = attitude_pd(&gains, &attitude_error(&q_c, &q), &omega);
        let tau_meas = attitude_pd(&gains, &attitude_error(&q_c, &q_meas), &(omega + n_w));
        let diff = (tau_meas - tau).norm();
        assert!(
            diff <= reserve * (1.0 + 1e-12) + 1e-15,
            "hp {} hd {}: |d tau| = {diff} > reserve {reserve}",
            gains.hp,
            gains.hd
        );
        if reserve > 0.0 {
            worst = worst.max(diff / reserve);
        }
    }
    // the bound is nearly reached (aligned noise), not a factor too large
    assert!(worst > 0.9, "worst ratio {worst}");
}

/// The measured attitude error differs from the true one by at most the noise's angle.
#[test]
fn the_attitude_reserve_bounds_the_measured_error_angle() {
    let mut rng = SplitMix64::new(22);
    let mut worst: f64 = 0.0;
    for _ in 0..40_000 {
        let sigma = rng.range(1e-4, 20f64.to_radians() / NOISE_QUANTILE);
        let mut p = Params::paper();
        p.noise.sigma_attitude = sigma;
        let q_c = random_rotation(&mut rng, std::f64::consts::PI);
        let q = q_c * random_rotation(&mut rng, 120f64.to_radians());
        let n = unit(&mut rng) * (NOISE_QUANTILE * sigma);
        let q_meas = q * UnitQuaternion::from_scaled_axis(n);
        let d = (error_angle(&attitude_error(&q_c, &q_meas))
            - error_angle(&attitude_error(&q_c, &q)))
        .abs();
        let reserve = NOISE_QUANTILE * sigma;
        assert!(d <= reserve * (1.0 + 1e-9), "{d} > {reserve}");
        worst = worst.max(d / reserve);
    }
    assert!(worst > 0.99, "worst ratio {worst}");
}

/// sqrt of [e; v]^T (P (x) I3) [e; v].
fn p_norm(p: &Matrix2<f64>, e: &Vector3<f64>, v: &Vector3<f64>) -> f64 {
    (p[(0, 0)] * e.norm_squared() + 2.0 * p[(0, 1)] * e.dot(v) + p[(1, 1)] * v.norm_squared())
        .max(0.0)
        .sqrt()
}

/// The walls' and the thrust's reserves bound what the measurement error moves
/// sqrt(V_W) and sqrt(V_T) by (the margins' levels, in metres and newtons), for designs
/// with random gains, noise, erg_step and observer; the worst direction (P's largest
/// eigenvector) nearly reaches the measurement part of the bound.
#[test]
fn the_outer_reserves_bound_the_measured_lyapunov_levels() {
    let mut rng = SplitMix64::new(23);
    let k = NOISE_QUANTILE;
    let (mut designs, mut worst_w, mut worst_t) = (0, 0.0f64, 0.0f64);
    while designs < 24 {
        let mut p = Params::paper();
        p.gains.kp = rng.range(0.3, 4.0);
        p.gains.kd = rng.range(0.5, 4.0);
        p.erg.erg_step = rng.range(5e-4, 4e-3);
        p.erg.observer_bandwidth = if rng.uniform() < 0.5 {
            0.0
        } else {
            rng.range(0.5, 5.0)
        };
        p.noise = MeasurementNoise {
            sigma_p: rng.range(0.0, 0.05),
            sigma_v: rng.range(0.0, 0.1),
            sigma_attitude: rng.range(0.0, 0.3f64.to_radians()),
            sigma_omega: rng.range(0.0, 0.01),
        };
        let Ok(d) = Design::new(&p) else { continue };
        designs += 1;
        let r = d.certificate.noise;
        let c_t = Vector2::new(p.gains.kp, p.gains.kd);
        let ct_pinv_ct = c_t.dot(&(d.p_t.try_inverse().unwrap() * c_t));
        // the reserves' measurement parts, per unit of P-norm
        let (ew, et) = (
            r.position / d.cw_pinv_cw.sqrt(),
            (r.thrust - p.vehicle.m * k * noise::estimate_std(&p))
                / (p.vehicle.m * ct_pinv_ct.sqrt()),
        );
        let np = k * p.noise.sigma_p;
        let nv = k * p.noise.sigma_v;
        for (pm, bound, worst) in [(&d.p_w, ew, &mut worst_w), (&d.p_t, et, &mut worst_t)] {
            let eig = pm.symmetric_eigen();
            let imax = if eig.eigenvalues[0] > eig.eigenvalues[1] {
                0
            } else {
                1
            };
            let top = eig.eigenvectors.column(imax).into_owned();
            for j in 0..400 {
                let e = unit(&mut rng) * rng.range(0.0, 20.0);
                let v = unit(&mut rng) * rng.range(0.0, 10.0);
                let (dp, dv) = if j == 0 {
                    // the worst direction: (n_p, n_v) along P's top eigenvector
                    let dir = unit(&mut rng);
                    let s = (np * np + nv * nv).sqrt();
                    (dir * (s * top[0]), dir * (s * top[1]))
                } else {
                    (unit(&mut rng) * np, unit(&mut rng) * nv)
                };
                let moved = (p_norm(pm, &(e + dp), &(v + dv)) - p_norm(pm, &e, &v)).abs();
                assert!(
                    moved <= bound * (1.0 + 1e-9) + 1e-12,
                    "kp {} kd {}: level moved {moved} > reserve {bound}",
                    p.gains.kp,
                    p.gains.kd
                );
                if bound > 0.0 {
                    *worst = worst.max(moved / bound);
                }
            }
        }
    }
    // the deviation part is small at these noise levels: the worst direction nearly
    // reaches the whole bound
    assert!(
        worst_w > 0.5 && worst_t > 0.5,
        "worst ratios {worst_w} {worst_t}"
    );
}

/// PER_SAMPLE_EXCEEDANCE is the chi(3) survival at the quantile (the norm of a 3-axis
/// standard Gaussian beyond 7), integrated numerically here.
#[test]
fn the_stated_exceedance_is_the_chi3_survival_at_the_quantile() {
    let k = NOISE_QUANTILE;
    let (n, top) = (200_000, k + 10.0);
    let h = (top - k) / n as f64;
    let f = |r: f64| (2.0 / std::f64::consts::PI).sqrt() * r * r * (-0.5 * r * r).exp();
    let mut s = 0.5 * (f(k) + f(top));
    for i in 1..n {
        s += f(k + i as f64 * h);
    }
    let survival = s * h;
    assert!(
        (survival / PER_SAMPLE_EXCEEDANCE - 1.0).abs() < 0.05,
        "chi(3) survival at {k}: {survival:e} vs stated {PER_SAMPLE_EXCEEDANCE:e}"
    );
}

/// The commanded attitude's jitter: u + m a_n is turned from u by at most
/// asin(m |a_n| / |u|) for |u| >= T_min, and the torque of eq. 14 moves by at most
/// hp 2 sin(delta_C / 4) when q_C turns by delta_C (the bound nearly reached).
#[test]
fn the_commanded_attitude_jitter_bounds_the_turn_of_q_c_and_its_torque() {
    use uav_erg::control::{attitude_pd, thrust_vectoring_yaw};
    let mut rng = SplitMix64::new(24);
    let (mut worst_angle, mut worst_tau) = (0.0f64, 0.0f64);
    for _ in 0..20_000 {
        let mut p = Params::paper();
        p.gains.hp = rng.range(0.1, 30.0);
        p.noise = MeasurementNoise {
            sigma_p: rng.range(0.0, 0.05),
            sigma_v: rng.range(0.0, 0.1),
            ..MeasurementNoise::default()
        };
        let t_min = rng.range(2.0, 40.0);
        let jitter = noise::commanded_attitude_jitter(&p, t_min);
        let u = unit(&mut rng) * rng.range(t_min, 3.0 * t_min);
        let a_n = unit(&mut rng) * noise::command_noise(&p);
        let un = u + p.vehicle.m * a_n;
        let angle = u.angle(&un);
        assert!(angle <= jitter * (1.0 + 1e-9) + 1e-12, "{angle} > {jitter}");
        if jitter > 0.0 && jitter < 1.5 {
            worst_angle = worst_angle.max(angle / jitter);
        }
        let q_theta = UnitQuaternion::from_scaled_axis(Vector3::z() * rng.range(-3.0, 3.0));
        let (qa, qb) = (
            thrust_vectoring_yaw(&u, &q_theta).1,
            thrust_vectoring_yaw(&un, &q_theta).1,
        );
        let delta = qa.angle_to(&qb);
        let q = qa * random_rotation(&mut rng, 60f64.to_radians());
        let omega = unit(&mut rng);
        let d_tau = (attitude_pd(&p.gains, &attitude_error(&qb, &q), &omega)
            - attitude_pd(&p.gains, &attitude_error(&qa, &q), &omega))
        .norm();
        let bound = p.gains.hp * 2.0 * (0.25 * delta).sin();
        assert!(d_tau <= bound * (1.0 + 1e-9) + 1e-12, "{d_tau} > {bound}");
        if bound > 0.0 {
            worst_tau = worst_tau.max(d_tau / bound);
        }
    }
    assert!(
        worst_angle > 0.9 && worst_tau > 0.9,
        "worst ratios {worst_angle} {worst_tau}"
    );
}

/// A design told of no noise reserves nothing; a small noise's reserves are applied and
/// grow with it; reserves that do not fit leave every constraint row not covered.
#[test]
fn the_reserves_are_zero_without_noise_and_grow_with_it() {
    // the inner loop of scenarios/paper_motors30.toml
    let mut p = Params::paper();
    p.gains.hp = 0.96;
    p.gains.hd = 0.12;
    let exact = Design::new(&p).unwrap();
    let z = exact.certificate.noise;
    assert_eq!(
        (
            z.thrust,
            z.torque,
            z.alpha,
            z.position,
            z.commanded_attitude
        ),
        (0.0, 0.0, 0.0, 0.0, 0.0)
    );
    p.noise = MeasurementNoise {
        sigma_p: 0.002,
        sigma_v: 0.005,
        sigma_attitude: 0.05f64.to_radians(),
        sigma_omega: 0.001,
    };
    let a = Design::new(&p).unwrap();
    p.noise.sigma_v = 0.01;
    let b = Design::new(&p).unwrap();
    let (ra, rb) = (a.certificate.noise, b.certificate.noise);
    assert!(ra.applied && rb.applied, "{ra:?} {rb:?}");
    assert!(ra.position > 0.0 && ra.thrust > 0.0 && ra.torque > 0.0 && ra.alpha > 0.0);
    assert!(ra.commanded_attitude > 0.0 && rb.commanded_attitude > ra.commanded_attitude);
    assert!(rb.position > ra.position && rb.thrust > ra.thrust);
    // applied: the enforced attitude bound, the walls, Gamma_T and Gamma_tau
    assert!(a.dalpha_enforced() < exact.dalpha_enforced());
    assert!(a.params.walls[0].d < exact.params.walls[0].d);
    assert!(a.gamma_t < exact.gamma_t && a.gamma_tau < exact.gamma_tau);
    let status = |d: &Design, c: &str| {
        d.guarantees
            .iter()
            .find(|g| g.constraint == c)
            .map(|g| g.status)
    };
    use uav_erg::design::certificate::Status;
    assert_eq!(status(&a, "sensing_noise"), Some(Status::Proved));
    // four times scenarios/paper_wind.toml's noise: its reserves do not fit (the torque's
    // exceeds tau_max); flown without them, every constraint row not covered
    p.noise = MeasurementNoise {
        sigma_p: 0.08,
        sigma_v: 0.2,
        sigma_attitude: 1.2f64.to_radians(),
        sigma_omega: 0.02,
    };
    let c = Design::new(&p).unwrap();
    assert!(!c.certificate.noise.applied);
    assert!(
        c.certificate.noise.torque >= p.limits.tau_max,
        "{:?}",
        c.certificate.noise
    );
    assert_eq!(c.dalpha_enforced(), exact.dalpha_enforced());
    for k in [
        "sensing_noise",
        "thrust",
        "torque",
        "attitude",
        "wall[1]",
        "sphere[1]",
    ] {
        assert_eq!(status(&c, k), Some(Status::NotCovered), "{k}");
    }
}

/// The observer's fed-forward noise: d^_f of a DisturbanceObserver fed white velocity
/// noise and a noisy attitude at T_max (the largest turn of its modelled acceleration)
/// has the per-axis std `estimate_std` computes (exact: a linear recursion in white
/// noise), over random bandwidths, samples and noise, within the sampling error.
#[test]
fn the_estimate_noise_bound_covers_the_observers_fed_forward_noise() {
    use uav_erg::model::State;
    use uav_erg::observer::DisturbanceObserver;
    let mut rng = SplitMix64::new(25);
    let design = Design::new(&Params::paper()).unwrap();
    let t_max = design.params.limits.t_max;
    let (mut worst, mut least) = (0.0f64, f64::INFINITY);
    for _ in 0..16 {
        let l = rng.range(0.3, 8.0);
        let h = rng.range(5e-4, 5e-3);
        let (sv, sa) = (rng.range(0.01, 0.1), rng.range(0.0, 0.5f64.to_radians()));
        let mut p = design.params.clone();
        p.erg.observer_bandwidth = l;
        p.erg.erg_step = h;
        p.noise.sigma_v = sv;
        p.noise.sigma_attitude = sa;
        let bound = noise::estimate_std(&p);
        let mut obs = DisturbanceObserver::new(l);
        let (n, burn) = (80_000, 8_000);
        let mut sum2 = 0.0;
        for i in 0..n {
            let v = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * sv;
            obs.update(&v, h);
            let mut x = State::at_rest(Vector3::zeros(), 0.0);
            x.q = UnitQuaternion::from_scaled_axis(
                Vector3::new(rng.normal(), rng.normal(), rng.normal()) * sa,
            );
            obs.commanded(&design, t_max, &x);
            // the horizontal axes: zero mean (the vertical one carries the model's
            // offset at T_max)
            if i >= burn {
                let e = obs.estimate();
                sum2 += 0.5 * (e.x * e.x + e.y * e.y);
            }
        }
        let std = (sum2 / (n - burn) as f64).sqrt();
        let ratio = std / bound;
        worst = worst.max(ratio);
        least = least.min(ratio);
    }
    // sampling error of ~70 000 correlated samples: a few per cent
    println!("simulated / computed std in [{least}, {worst}]");
    assert!(
        worst < 1.05 && least > 0.9,
        "ratios simulated / computed in [{least}, {worst}]"
    );
}

/// impulse_l1 bounds the root-mean-square P-norm deviation that a stationary input of
/// std s drives through the sampled outer loop, whatever its correlation: a constant
/// input (the most correlated) and AR(1) inputs of the output filter's correlation,
/// over random gains and samples; the constant input nearly reaches the bound for
/// well-damped gains (so a bound a factor too large fails).
#[test]
fn the_impulse_l1_bounds_a_colored_inputs_deviation() {
    let mut rng = SplitMix64::new(26);
    let mut worst_constant: f64 = 0.0;
    for trial in 0..24 {
        let kp = rng.range(0.3, 4.0);
        let kd = rng.range(0.5, 4.0);
        let h = rng.range(5e-4, 5e-3);
        let (m, g) = noise::outer_sampled(kp, kd, h);
        let p = Matrix2::new(rng.range(0.5, 2.0), 0.3, 0.3, rng.range(0.5, 2.0));
        let l1 = noise::impulse_l1(&m, &g, &p);
        let p_norm = |x: &Vector2<f64>| x.dot(&(p * x)).sqrt();
        // the constant input: the steady state (I - M)^-1 G
        let x_inf = (Matrix2::identity() - m).try_inverse().unwrap() * g;
        let r = p_norm(&x_inf) / l1;
        assert!(r <= 1.0 + 1e-9, "kp {kp} kd {kd}: constant input {r}");
        if kd * kd >= 4.0 * kp {
            worst_constant = worst_constant.max(r);
        }
        // an AR(1) input of unit std, correlation exp(-L_f h)
        if trial < 6 {
            let rho = (-rng.range(1.0, 80.0) * h).exp();
            let (mut x, mut f, mut sum2) = (Vector2::zeros(), 0.0, 0.0);
            let n = 200_000;
            for i in 0..n {
                f = rho * f + (1.0 - rho * rho).sqrt() * rng.normal();
                x = m * x + g * f;
                if i >= n / 5 {
                    sum2 += x.dot(&(p * x));
                }
            }
            let rms = (sum2 / (n - n / 5) as f64).sqrt();
            assert!(rms <= l1, "kp {kp} kd {kd} rho {rho}: rms {rms} > l1 {l1}");
        }
    }
    assert!(
        worst_constant > 0.8,
        "worst constant-input ratio {worst_constant}"
    );
}
