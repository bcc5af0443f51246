//! The per-design certificate (`design::certificate`, SPEC section 15), each piece by the
//! property it promises:
//!
//! - the **sampled-data maps** ([`zoh_matrix`], [`cascade_zoh_matrix`]): the exact
//!   zero-order-hold discretization of the hover linearization, checked against RK4 of
//!   the continuous-time model the docs state (input held over one erg_step) and that
//!   model against the controller and plant themselves (finite differences);
//! - the **spectral radius** ([`zoh_radius`]): the largest over the yaw, horizontal and
//!   vertical axes' maps, recomputed from the test's own matrices; the paper's design
//!   below 1, the documented ringing and slow-inner-loop cases at or above 1 and refused
//!   by `Design::new`; [`erg_step_limit`] the step where it crosses 1;
//! - the **certificate's words** ([`Certificate::to_array`] / `from_array`, the design
//!   blob's): read back equal, each number once, every word read;
//! - the **guarantee table** ([`guarantees`], SPEC section 15, docs/guarantees.md): one
//!   row per constraint in force and margin kind in use, each row's status by its
//!   documented rule (proved, sampled, not covered) at both sides of its boundary, the
//!   numbers it quotes, the rows the small-gain condition and an unfitting noise reserve
//!   uncover, the verified jump's annotation, [`not_covered`], [`margins_label`] and
//!   [`Status::as_str`].
//!
//! Four designs are built, once (`Design::new` flies the certificate's flights, ~40 ms
//! each): the tests vary the parameters and certificates of clones and call the
//! functions directly.

use nalgebra::{Complex, Matrix2, Matrix3, Matrix4, UnitQuaternion, Vector3};
use std::sync::OnceLock;
use uav_erg::control::cascade_yaw;
use uav_erg::design::certificate::{
    annotate_verified_jump, cascade_zoh_matrix, erg_step_limit, guarantees, margins_label,
    not_covered, zoh_matrix, zoh_radius, Certificate, Guarantee, Held, Status, Tightening,
    CERTIFICATE_WORDS, HELD_SECONDS, SEED,
};
use uav_erg::design::noise::{NoiseReserve, NOISE_QUANTILE};
use uav_erg::design::Design;
use uav_erg::model::{Command, IdealPlant, Plant, State};
use uav_erg::params::{Dsm, Gains, MeasurementNoise, Params, Sphere, StepRule, Wall};
use uav_erg::rng::SplitMix64;

/// The designs built here, once each: the paper's (Lyapunov margins), with the
/// trajectory margins, with the robust margin (d_max = 1 m/s^2) and with a declared
/// sensing noise small enough for its reserves to fit.
struct Designs {
    paper: Design,
    trajectory: Design,
    robust: Design,
    noise: Design,
}

fn designs() -> &'static Designs {
    static D: OnceLock<Designs> = OnceLock::new();
    D.get_or_init(|| {
        let p = Params::paper();
        let mut t = p.clone();
        t.erg = t.erg.for_margins(Dsm::Trajectory, StepRule::Field);
        let mut r = p.clone();
        r.erg.disturbance_accel_max = 1.0;
        let mut n = p.clone();
        n.noise = small_noise();
        Designs {
            paper: Design::new(&p).unwrap(),
            trajectory: Design::new(&t).unwrap(),
            robust: Design::new(&r).unwrap(),
            noise: Design::new(&n).unwrap(),
        }
    })
}

/// A declared sensing noise whose reserves fit the paper's limits.
fn small_noise() -> MeasurementNoise {
    MeasurementNoise {
        sigma_p: 0.002,
        sigma_v: 0.002,
        sigma_attitude: 1e-4,
        sigma_omega: 1e-4,
    }
}

/// The paper's design (`Params::paper()`).
fn paper() -> &'static Design {
    &designs().paper
}

/// x(h) of x' = f(x) from x0 by `n` classical RK4 steps.
fn rk4<const N: usize>(
    f: impl Fn(&[f64; N]) -> [f64; N],
    x0: [f64; N],
    h: f64,
    n: usize,
) -> [f64; N] {
    let dt = h / n as f64;
    let axpy = |x: &[f64; N], k: &[f64; N], c: f64| -> [f64; N] {
        let mut y = *x;
        for i in 0..N {
            y[i] += c * k[i];
        }
        y
    };
    let mut x = x0;
    for _ in 0..n {
        let k1 = f(&x);
        let k2 = f(&axpy(&x, &k1, 0.5 * dt));
        let k3 = f(&axpy(&x, &k2, 0.5 * dt));
        let k4 = f(&axpy(&x, &k3, dt));
        for i in 0..N {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    x
}

/// The yaw axis' sampled map by RK4: J omega' = tau, q' = omega / 2, with
/// tau = -hp q0 - hd omega0 held over h; state (q, omega), column k from the k-th unit state.
fn yaw_map_rk4(j: f64, hp: f64, hd: f64, h: f64) -> Matrix2<f64> {
    let mut m = Matrix2::zeros();
    for k in 0..2 {
        let mut x0 = [0.0; 2];
        x0[k] = 1.0;
        let tau = -hp * x0[0] - hd * x0[1];
        let x = rk4(|x: &[f64; 2]| [0.5 * x[1], tau / j], x0, h, 16);
        m.set_column(k, &nalgebra::Vector2::from(x));
    }
    m
}

/// One horizontal axis' sampled map by RK4, from the hover linearization of the module
/// docs: e' = v, v' = -g phi, phi' = omega, J omega' = tau, with the outer loop's
/// commanded tilt phi_C = (kp e + kd v) / g, the inner loop's q~_I = (phi - phi_C) / 2 and
/// tau = -hp q~_I - hd omega computed at the sample and held over h.
fn cascade_map_rk4(j: f64, g: &Gains, grav: f64, h: f64) -> Matrix4<f64> {
    let mut m = Matrix4::zeros();
    for k in 0..4 {
        let mut x0 = [0.0; 4];
        x0[k] = 1.0;
        let phi_c = (g.kp * x0[0] + g.kd * x0[1]) / grav;
        let tau = -g.hp * (x0[2] - phi_c) / 2.0 - g.hd * x0[3];
        let x = rk4(
            |x: &[f64; 4]| [x[1], -grav * x[2], x[3], tau / j],
            x0,
            h,
            16,
        );
        m.set_column(k, &nalgebra::Vector4::from(x));
    }
    m
}

/// The vertical loop's sampled map by RK4: e'' = u, u = -kp e0 - kd v0 held over h.
fn vertical_map_rk4(kp: f64, kd: f64, h: f64) -> Matrix2<f64> {
    let mut m = Matrix2::zeros();
    for k in 0..2 {
        let mut x0 = [0.0; 2];
        x0[k] = 1.0;
        let u = -kp * x0[0] - kd * x0[1];
        let x = rk4(|x: &[f64; 2]| [x[1], u], x0, h, 16);
        m.set_column(k, &nalgebra::Vector2::from(x));
    }
    m
}

/// Entry by entry, |a - b| <= rel (|a| + |b|) / 2 (+ 1e-300).
fn assert_close<const R: usize, const C: usize>(
    a: &nalgebra::SMatrix<f64, R, C>,
    b: &nalgebra::SMatrix<f64, R, C>,
    rel: f64,
    what: &str,
) {
    for i in 0..R {
        for k in 0..C {
            let (x, y) = (a[(i, k)], b[(i, k)]);
            assert!(
                (x - y).abs() <= rel * 0.5 * (x.abs() + y.abs()) + 1e-300,
                "{what}: entry ({i}, {k}) {x:e} vs {y:e}\n{a}{b}"
            );
        }
    }
}

/// The eigenvalues of a real 2x2 matrix: the roots of z^2 - tr z + det.
fn eig2(m: &Matrix2<f64>) -> [Complex<f64>; 2] {
    let (tr, det) = (m.trace(), m.determinant());
    let disc = Complex::new(tr * tr - 4.0 * det, 0.0).sqrt();
    let t = Complex::new(tr, 0.0);
    [(t + disc) * 0.5, (t - disc) * 0.5]
}

fn rho2(m: &Matrix2<f64>) -> f64 {
    eig2(m).iter().map(|z| z.norm()).fold(0.0, f64::max)
}

fn rho4(m: &Matrix4<f64>) -> f64 {
    m.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

/// zoh_matrix: the yaw axis' map is the exact discretization of J omega' = tau,
/// q' = omega / 2 with the PD torque tau = -hp q - hd omega held over h, on random
/// inertias, gains and steps (RK4 of a quadratic-in-time trajectory: exact to rounding).
#[test]
fn the_yaw_map_is_the_exact_zero_order_hold_discretization() {
    let mut rng = SplitMix64::new(0x2a15);
    for k in 0..300 {
        let j = 10f64.powf(rng.range(-3.5, 0.0));
        let (hp, hd) = (
            10f64.powf(rng.range(-1.0, 2.0)),
            10f64.powf(rng.range(-1.5, 1.0)),
        );
        let h = 10f64.powf(rng.range(-4.0, -1.3));
        let m = zoh_matrix(j, hp, hd, h);
        let r = yaw_map_rk4(j, hp, hd, h);
        assert_close(
            &m,
            &r,
            1e-11,
            &format!("sample {k}: j {j}, hp {hp}, hd {hd}, h {h}"),
        );
    }
}

/// cascade_zoh_matrix: each horizontal axis' 4x4 map is the exact discretization of the
/// hover cascade (outer PD, thrust vectoring's tilt phi_C = (kp e + kd v) / g, inner PD
/// on q~_I = (phi - phi_C) / 2) with (T, tau) held over h, on random inertias, gains,
/// gravities and steps.
#[test]
fn each_horizontal_axis_map_is_the_exact_zero_order_hold_discretization_of_the_cascade() {
    let mut rng = SplitMix64::new(0xca5c);
    for k in 0..300 {
        let j = 10f64.powf(rng.range(-3.5, 0.0));
        let g = Gains {
            kp: 10f64.powf(rng.range(-1.0, 1.5)),
            kd: 10f64.powf(rng.range(-1.0, 1.5)),
            hp: 10f64.powf(rng.range(-1.0, 2.0)),
            hd: 10f64.powf(rng.range(-1.5, 1.0)),
        };
        let grav = rng.range(1.0, 25.0);
        let h = 10f64.powf(rng.range(-4.0, -1.3));
        let m = cascade_zoh_matrix(j, &g, grav, h);
        let r = cascade_map_rk4(j, &g, grav, h);
        assert_close(
            &m,
            &r,
            1e-10,
            &format!("sample {k}: j {j}, {g:?}, g {grav}, h {h}"),
        );
    }
}

/// The hover state of the paper's vehicle at the origin (w = 0) perturbed along x by
/// (e, v) and about the body y axis by (phi, omega): the x axis' coordinates of
/// [`cascade_map_rk4`] (a pitch phi tilts -b3 towards -x: v' = -g phi).
fn x_axis_state(c: &[f64; 4]) -> State {
    let mut x = State::at_rest(Vector3::new(c[0], 0.0, 0.0), 0.0);
    x.v.x = c[1];
    x.q = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), c[2]);
    x.omega.y = c[3];
    x
}

/// Yaw perturbation (psi, omega_z) of the hover state; q_z = sin(psi / 2).
fn yaw_state(c: &[f64; 2]) -> State {
    let mut x = State::at_rest(Vector3::zeros(), 2.0 * c[0].asin());
    x.omega.z = c[1];
    x
}

/// One controller sample of the true cascade (`control::cascade_yaw`, w = 0, yaw
/// reference 0) held over h on the ideal plant.
fn sampled_step(p: &Params, x: &State, h: f64) -> State {
    let c = cascade_yaw(
        &p.vehicle,
        &p.gains,
        x,
        &Vector3::zeros(),
        &UnitQuaternion::identity(),
    );
    let mut plant = IdealPlant::new(&p.vehicle, *x, h / 8.0);
    plant.advance(
        &Command {
            thrust: c.thrust,
            torque: c.torque,
        },
        h,
    );
    plant.state()
}

/// The models of [`cascade_map_rk4`] and [`yaw_map_rk4`] are the controller and the
/// plant linearized at hover: central differences of one sample of the true cascade
/// (thrust vectoring, the quaternion PD, the rigid body) held over h agree with
/// cascade_zoh_matrix (x axis: e, v, pitch, omega_y) and zoh_matrix (q_z, omega_z) on
/// the paper's vehicle, at 1 ms and at 4 ms.
#[test]
fn the_documented_hover_model_is_the_true_cascade_linearized() {
    let p = Params::paper();
    let (jyy, jzz) = (p.vehicle.j[(1, 1)], p.vehicle.j[(2, 2)]);
    for h in [1e-3, 4e-3] {
        let m = cascade_zoh_matrix(jyy, &p.gains, p.vehicle.g, h);
        let y = zoh_matrix(jzz, p.gains.hp, p.gains.hd, h);
        let coords4 = |x: &State| {
            let q = x.q.quaternion();
            [x.p.x, x.v.x, 2.0 * q.j.atan2(q.w), x.omega.y]
        };
        let coords2 = |x: &State| [x.q.quaternion().k, x.omega.z];
        let d = 1e-6;
        for k in 0..4 {
            let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
            a[k] = d;
            b[k] = -d;
            let (xa, xb) = (
                coords4(&sampled_step(&p, &x_axis_state(&a), h)),
                coords4(&sampled_step(&p, &x_axis_state(&b), h)),
            );
            let scale = m.column(k).norm();
            for i in 0..4 {
                let fd = (xa[i] - xb[i]) / (2.0 * d);
                assert!(
                    (fd - m[(i, k)]).abs() <= 1e-7 * scale,
                    "h {h}: cascade entry ({i}, {k}) {} vs the true loop's {fd}",
                    m[(i, k)]
                );
            }
        }
        for k in 0..2 {
            let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
            a[k] = d;
            b[k] = -d;
            let (xa, xb) = (
                coords2(&sampled_step(&p, &yaw_state(&a), h)),
                coords2(&sampled_step(&p, &yaw_state(&b), h)),
            );
            let scale = y.column(k).norm();
            for i in 0..2 {
                let fd = (xa[i] - xb[i]) / (2.0 * d);
                assert!(
                    (fd - y[(i, k)]).abs() <= 1e-7 * scale,
                    "h {h}: yaw entry ({i}, {k}) {} vs the true loop's {fd}",
                    y[(i, k)]
                );
            }
        }
    }
}

/// Which axis' map sets the radius, and the shape of a 2x2 map's spectrum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Dominant {
    Horizontal,
    /// The yaw map of a principal moment; the spectrum's shape.
    Yaw(Shape),
    Vertical(Shape),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Shape {
    Complex,
    /// Real, the positive root the larger in magnitude.
    RealPositive,
    RealNegative,
}

fn shape(m: &Matrix2<f64>) -> Shape {
    let [a, b] = eig2(m);
    if a.im != 0.0 {
        Shape::Complex
    } else if a.re.abs().max(b.re.abs()) == a.re.max(b.re) {
        Shape::RealPositive
    } else {
        Shape::RealNegative
    }
}

/// The radius recomputed from the test's own maps, and which axis sets it (by a
/// relative margin of at least 1e-6 over the others; None for a near tie).
fn expected_radius(j: [f64; 3], g: &Gains, grav: f64, h: f64) -> (f64, Option<Dominant>) {
    let mut axes: Vec<(f64, Dominant)> = Vec::new();
    for &jk in &j {
        axes.push((rho4(&cascade_map_rk4(jk, g, grav, h)), Dominant::Horizontal));
        let y = yaw_map_rk4(jk, g.hp, g.hd, h);
        axes.push((rho2(&y), Dominant::Yaw(shape(&y))));
    }
    let v = vertical_map_rk4(g.kp, g.kd, h);
    axes.push((rho2(&v), Dominant::Vertical(shape(&v))));
    axes.sort_by(|a, b| b.0.total_cmp(&a.0));
    let top = axes[0];
    // the same axis kind with the same radius (e.g. two equal moments) is no tie
    let runner = axes
        .iter()
        .find(|a| a.1 != top.1 || (a.0 - top.0).abs() > 1e-6 * top.0);
    let clear = runner.is_none_or(|r| r.0 < top.0 * (1.0 - 1e-6));
    (top.0, clear.then_some(top.1))
}

/// A random symmetric positive definite J with principal moments `j`.
fn inertia(rng: &mut SplitMix64, j: [f64; 3]) -> Matrix3<f64> {
    let axis = nalgebra::Unit::new_normalize(Vector3::from(rng.unit3()));
    let r = nalgebra::Rotation3::from_axis_angle(&axis, rng.range(0.0, 3.0));
    let m = r.matrix() * Matrix3::from_diagonal(&Vector3::from(j)) * r.matrix().transpose();
    0.5 * (m + m.transpose())
}

/// zoh_radius: the largest spectral radius of the horizontal axes' 4x4 maps and the yaw
/// 2x2 maps over J's principal moments and of the vertical loop's map, all recomputed
/// here (eigenvalues of the RK4 maps), on random vehicles (J rotated off its principal
/// axes), gains, gravities and steps; every axis kind and every spectral shape of the
/// 2x2 maps sets the radius in some sample.
#[test]
fn the_radius_is_the_largest_spectral_radius_of_every_axis_map() {
    let mut rng = SplitMix64::new(0x5ad1);
    let mut d = paper().clone();
    let mut seen = std::collections::BTreeMap::new();
    for k in 0..800 {
        // log10 ranges of J's moments, kp, kd, hp, hd and h; every fourth sample a lightly
        // damped inner loop on a stiff outer one, sampled slowly: there the yaw map's
        // complex pair sets the radius
        let [lj, lkp, lkd, lhp, lhd, lh] = if k % 4 == 1 {
            [
                [-3.0, -2.0],
                [1.0, 2.5],
                [-2.0, -1.0],
                [0.0, 1.5],
                [-3.0, -1.5],
                [-2.0, -1.3],
            ]
        } else {
            [
                [-3.0, -1.0],
                [-1.0, 2.5],
                [-1.0, 2.5],
                [-1.0, 2.0],
                [-1.5, 1.0],
                [-3.5, -1.5],
            ]
        };
        let mut log = |[a, b]: [f64; 2]| 10f64.powf(rng.range(a, b));
        let j = [log(lj), log(lj), log(lj)];
        let g = Gains {
            kp: log(lkp),
            kd: log(lkd),
            hp: log(lhp),
            hd: log(lhd),
        };
        let h = log(lh);
        let grav = rng.range(1.0, 25.0);
        d.params.gains = g;
        d.params.vehicle.g = grav;
        d.params.vehicle.j = inertia(&mut rng, j);
        d.params.erg.erg_step = h;
        let (want, dom) = expected_radius(j, &g, grav, h);
        let got = zoh_radius(&d);
        assert!(
            (got - want).abs() <= 1e-9 * want,
            "sample {k}: zoh_radius {got} vs {want} ({dom:?}), J moments {j:?}, {g:?}, g {grav}, h {h}"
        );
        if let Some(dom) = dom {
            *seen.entry(dom).or_insert(0) += 1;
        }
    }
    for dom in [
        Dominant::Horizontal,
        Dominant::Yaw(Shape::Complex),
        Dominant::Yaw(Shape::RealNegative),
        Dominant::Vertical(Shape::Complex),
        Dominant::Vertical(Shape::RealNegative),
    ] {
        assert!(
            seen.get(&dom).is_some_and(|&n| n >= 3),
            "{dom:?} set the radius too rarely: {seen:?}"
        );
    }
    // a 2x2 map's real positive root (an overdamped loop's slow pole) never sets it: the
    // horizontal map holds the same inner and outer loops coupled, and the coupling's lag
    // makes that pole slower still (scripts/mutants-equivalent.txt: radius2)
    for dom in [
        Dominant::Yaw(Shape::RealPositive),
        Dominant::Vertical(Shape::RealPositive),
    ] {
        assert!(!seen.contains_key(&dom), "{dom:?} set the radius: {seen:?}");
    }
}

/// The falsifier's slow-inner-loop counterexample (docs/guarantees.md): hp / (2 hd)
/// ~ 1.1 rad/s, an inner loop too slow for the outer one.
fn slow_inner_loop() -> Params {
    let mut p = Params::paper();
    p.gains = Gains {
        kp: 1.1920746820587427,
        kd: 0.9637449005190165,
        hp: 12.23109282675551,
        hd: 5.493394193575596,
    };
    p.limits.dalpha = 22.10380040749007f64.to_radians();
    p
}

/// The documented cases (docs/guarantees.md, module docs): the paper's design at
/// erg_step 1 ms has a radius below 1 (the one recomputed here, 0.9993) and carries it in
/// its certificate; at 4.5 ms its inner loop rings (h hd / J = 2.07, radius ~1.073) and
/// `Design::new` refuses it naming erg_step, the rule and the step limit; the slow inner
/// loop's radius is >= 1 at every step (erg_step_limit 0) and is refused as such.
#[test]
fn the_papers_design_is_stable_as_sampled_and_a_ringing_or_slow_inner_loop_is_refused() {
    let d = paper();
    let p = &d.params;
    let j = [
        p.vehicle.j[(0, 0)],
        p.vehicle.j[(1, 1)],
        p.vehicle.j[(2, 2)],
    ];
    let (want, _) = expected_radius(j, &p.gains, p.vehicle.g, 1e-3);
    assert!(want < 1.0 && (want - 0.9993).abs() < 1e-4, "{want}");
    assert!((zoh_radius(d) - want).abs() <= 1e-9 * want);
    assert_eq!(d.certificate.zoh_radius, zoh_radius(d));

    let mut ringing = d.clone();
    ringing.params.erg.erg_step = 4.5e-3;
    let r = zoh_radius(&ringing);
    assert!(
        r >= 1.0 && (r - 1.073).abs() < 2e-3,
        "radius at 4.5 ms: {r}"
    );
    let limit = erg_step_limit(&ringing);
    let mut p45 = Params::paper();
    p45.erg.erg_step = 4.5e-3;
    let err = Design::new(&p45).unwrap_err().to_string();
    assert!(
        err.contains("erg_step")
            && err.contains("spectral radius")
            && err.contains(&format!("{r:.6}"))
            && err.contains(&format!("{limit:.6}")),
        "{err}"
    );

    let slow = slow_inner_loop();
    let mut s = d.clone();
    s.params.gains = slow.gains;
    for h in [1e-4, 1e-3, 4e-3] {
        s.params.erg.erg_step = h;
        assert!(
            zoh_radius(&s) >= 1.0,
            "slow inner loop at {h}: {}",
            zoh_radius(&s)
        );
    }
    assert_eq!(erg_step_limit(&s), 0.0);
    let err = Design::new(&slow).unwrap_err().to_string();
    assert!(
        err.contains("erg_step")
            && err.contains("spectral radius")
            && err.contains("every erg_step"),
        "{err}"
    );
}

/// erg_step_limit: the largest erg_step whose radius is below 1 (bisection over
/// (0, 0.2] s): the radius is < 1 at the limit and >= 1 just above it (1e-13 s, above
/// the bisection's resolution), < 1 on a grid below it and >= 1 on a grid above it, on
/// the paper's vehicle (4.34 ms, docs/guarantees.md) and on random gains and inertias
/// around it; the design's own erg_step plays no part.
#[test]
fn the_erg_step_limit_is_the_largest_step_with_a_radius_below_one() {
    let mut rng = SplitMix64::new(0x1717);
    let mut d = paper().clone();
    for k in 0..8 {
        if k > 0 {
            let mut f = || 2f64.powf(rng.range(-1.0, 1.0));
            let g = Gains::paper();
            d.params.gains = Gains {
                kp: g.kp * f(),
                kd: g.kd * f(),
                hp: g.hp * f(),
                hd: g.hd * f(),
            };
            let jj = 0.0082 * f();
            d.params.vehicle.j = Matrix3::from_diagonal(&Vector3::new(jj, jj * f(), jj * f()));
        }
        d.params.erg.erg_step = 1e-3;
        let limit = erg_step_limit(&d);
        d.params.erg.erg_step = 0.05;
        assert_eq!(erg_step_limit(&d), limit, "sample {k}: depends on erg_step");
        if k == 0 {
            assert!((limit - 4.34e-3).abs() < 0.01e-3, "paper: {limit}");
        }
        assert!(limit > 0.0 && limit < 0.2, "sample {k}: {limit}");
        let radius_at = |h: f64| {
            let mut e = d.clone();
            e.params.erg.erg_step = h;
            zoh_radius(&e)
        };
        assert!(radius_at(limit) < 1.0, "sample {k}: {}", radius_at(limit));
        assert!(
            radius_at(limit + 1e-13) >= 1.0,
            "sample {k}: {}",
            radius_at(limit + 1e-13)
        );
        for i in 1..40 {
            let below = limit * i as f64 / 40.0;
            assert!(
                radius_at(below) < 1.0,
                "sample {k}: radius {} at {below}",
                radius_at(below)
            );
            let above = limit + (0.2 - limit) * i as f64 / 40.0;
            assert!(
                radius_at(above) >= 1.0,
                "sample {k}: radius {} at {above}",
                radius_at(above)
            );
        }
    }
}

/// A certificate whose every number is a distinct random value (the flag random).
fn random_certificate(rng: &mut SplitMix64) -> Certificate {
    let applied = rng.uniform() < 0.5;
    let mut x = || rng.range(0.1, 100.0);
    let mut held = || Held {
        samples: x(),
        growth_w: x(),
        growth_t: x(),
        thrust_ratio: x(),
        torque_ratio: x(),
        alpha_ratio: x(),
        final_fraction: x(),
        thrust_min: x(),
    };
    let (h, dh) = (held(), held());
    Certificate {
        zoh_radius: x(),
        held: h,
        disturbed: dh,
        position_tightening: x(),
        thrust_tightening: x(),
        robust_thrust: x(),
        predicted_samples: x(),
        tightening: Tightening {
            thrust: x(),
            torque: x(),
            alpha: x(),
            position: x(),
            terminal: x(),
        },
        alpha_tightening: x(),
        gamma_dalpha_scale: x(),
        noise: NoiseReserve {
            commanded_attitude: x(),
            applied,
            thrust: x(),
            torque: x(),
            alpha: x(),
            position: x(),
        },
        rotor_thrust: x(),
        rotors: uav_erg::design::certificate::RotorFigures {
            drag_accel: x(),
            torque_shortfall: x(),
            thrust_shortfall: x(),
        },
    }
}

/// Every number of a certificate, the flag as 0 or 1.
fn certificate_numbers(c: &Certificate) -> Vec<f64> {
    let held = |h: &Held| {
        [
            h.samples,
            h.growth_w,
            h.growth_t,
            h.thrust_ratio,
            h.torque_ratio,
            h.alpha_ratio,
            h.final_fraction,
            h.thrust_min,
        ]
    };
    let t = &c.tightening;
    let n = &c.noise;
    let mut v = vec![
        c.zoh_radius,
        c.position_tightening,
        c.thrust_tightening,
        c.robust_thrust,
        c.predicted_samples,
        t.thrust,
        t.torque,
        t.alpha,
        t.position,
        t.terminal,
        c.alpha_tightening,
        c.gamma_dalpha_scale,
        n.commanded_attitude,
        n.thrust,
        n.torque,
        n.alpha,
        n.position,
        f64::from(u8::from(n.applied)),
        c.rotor_thrust,
        c.rotors.drag_accel,
        c.rotors.torque_shortfall,
        c.rotors.thrust_shortfall,
    ];
    v.extend(held(&c.held));
    v.extend(held(&c.disturbed));
    v
}

/// Certificate::to_array / from_array (the design blob's words): the built designs'
/// certificates (Lyapunov, trajectory, robust margin, sensing noise) read back equal;
/// on random certificates the words are the certificate's numbers, each once (the flag
/// as 0 / 1), read back equal, and changing any one word changes the certificate read.
#[test]
fn a_certificate_read_back_from_its_words_is_the_same_and_every_word_counts() {
    let ds = designs();
    for (name, d) in [
        ("paper", &ds.paper),
        ("trajectory", &ds.trajectory),
        ("robust", &ds.robust),
        ("noise", &ds.noise),
    ] {
        let c = d.certificate;
        assert_eq!(Certificate::from_array(&c.to_array()), c, "{name}");
    }
    // the four certificates carry what they are about (so that the above is no trivial case)
    assert!(ds.trajectory.certificate.predicted_samples > 0.0);
    assert!(
        ds.robust.certificate.robust_thrust > 0.0 && ds.robust.certificate.disturbed.samples > 0.0
    );
    assert!(ds.noise.certificate.noise.applied && ds.noise.certificate.noise.thrust > 0.0);

    let mut rng = SplitMix64::new(0xce27);
    for k in 0..50 {
        let c = random_certificate(&mut rng);
        let a = c.to_array();
        assert_eq!(a.len(), CERTIFICATE_WORDS);
        let (mut words, mut numbers) = (a.to_vec(), certificate_numbers(&c));
        words.sort_by(f64::total_cmp);
        numbers.sort_by(f64::total_cmp);
        assert_eq!(
            words, numbers,
            "sample {k}: the words are not the certificate's numbers"
        );
        assert_eq!(Certificate::from_array(&a), c, "sample {k}");
        for i in 0..CERTIFICATE_WORDS {
            let mut b = a;
            b[i] = if b[i] == 0.0 { 1.0 } else { 0.0 };
            assert_ne!(
                Certificate::from_array(&b),
                c,
                "sample {k}: word {i} is not read"
            );
        }
    }
}

/// The rows of a table as (constraint, margin, status), sorted.
fn shape_of(rows: &[Guarantee]) -> Vec<(String, String, Status)> {
    let mut v: Vec<_> = rows
        .iter()
        .map(|g| (g.constraint.clone(), g.margin.clone(), g.status))
        .collect();
    v.sort_by(|a, b| (&a.0, &a.1).cmp(&(&b.0, &b.1)));
    v
}

fn rows_of(spec: &[(&str, &str, Status)]) -> Vec<(String, String, Status)> {
    let mut v: Vec<_> = spec
        .iter()
        .map(|&(c, m, s)| (c.to_string(), m.to_string(), s))
        .collect();
    v.sort_by(|a, b| (&a.0, &a.1).cmp(&(&b.0, &b.1)));
    v
}

/// The one row of `constraint` under `margin`.
fn row<'a>(rows: &'a [Guarantee], constraint: &str, margin: &str) -> &'a Guarantee {
    let mut it = rows
        .iter()
        .filter(|g| g.constraint == constraint && g.margin == margin);
    let g = it
        .next()
        .unwrap_or_else(|| panic!("no row {constraint} / {margin} in {:?}", shape_of(rows)));
    assert!(it.next().is_none(), "two rows {constraint} / {margin}");
    g
}

fn number(g: &Guarantee, name: &str) -> f64 {
    *g.numbers.get(name).unwrap_or_else(|| {
        panic!(
            "row {} / {}: no number {name}: {:?}",
            g.constraint, g.margin, g.numbers
        )
    })
}

/// What every row of every table has: a constraint, a margin kind of the three, a basis,
/// numbers; not_covered lists exactly the rows whose status is not covered, in order.
fn check_table(rows: &[Guarantee]) {
    assert!(!rows.is_empty());
    for g in rows {
        assert!(
            !g.constraint.is_empty() && !g.basis.is_empty() && !g.numbers.is_empty(),
            "{g:?}"
        );
        assert!(
            ["lyapunov", "trajectory", "robust"].contains(&g.margin.as_str()),
            "{g:?}"
        );
    }
    let listed: Vec<&Guarantee> = not_covered(rows).collect();
    let want: Vec<&Guarantee> = rows
        .iter()
        .filter(|g| g.status == Status::NotCovered)
        .collect();
    assert_eq!(listed, want);
}

use Status::{NotCovered, Proved, Sampled};

/// The margin kind of the nominal rows: `erg.dsm`'s name.
fn kind(d: &Design) -> &'static str {
    match d.params.erg.dsm {
        Dsm::Lyapunov => "lyapunov",
        Dsm::Trajectory => "trajectory",
    }
}

/// guarantees on the built designs (SPEC section 15, docs/guarantees.md: every row of
/// the paper's and paper_trajectory's tables sampled or proved): one row per constraint
/// in force (thrust, torque, attitude, wall[1], sphere[1]) and margin kind in use, the
/// small-gain row and the sampled-data row (proved: the radius is below 1); the
/// trajectory margins add the terminal row, the robust margin its own rows of the walls,
/// spheres, thrust, torque and attitude, a declared noise whose reserves fit the proved
/// sensing_noise row. The design carries this table, and margins_label names the
/// margins in use.
#[test]
fn the_built_designs_tables_have_a_covered_row_per_constraint_and_margin() {
    let ds = designs();
    let nominal = |kind: &'static str| {
        vec![
            ("sampled_data_cascade", kind, Proved),
            ("small_gain_theorem1", kind, Sampled),
            ("thrust", kind, Sampled),
            ("torque", kind, Sampled),
            ("attitude", kind, Sampled),
            ("wall[1]", kind, Sampled),
            ("sphere[1]", kind, Sampled),
        ]
    };
    let mut trajectory = nominal("trajectory");
    trajectory.push(("terminal", "trajectory", Sampled));
    let mut robust = nominal("lyapunov");
    for c in ["wall[1]", "sphere[1]", "thrust"] {
        robust.push((c, "robust", Sampled));
    }
    // the disturbed flights' worst ratios decide the robust torque and attitude rows (at
    // d_max = 1 on the paper's vehicle they overshoot Delta-alpha: attitude not covered)
    let dh = &ds.robust.certificate.disturbed;
    let kept = |ratio: f64| if ratio <= 1.0 { Sampled } else { NotCovered };
    robust.push(("torque", "robust", kept(dh.torque_ratio)));
    robust.push(("attitude", "robust", kept(dh.alpha_ratio)));
    let mut noise = nominal("lyapunov");
    noise.push(("sensing_noise", "lyapunov", Proved));
    for (d, want, label) in [
        (&ds.paper, nominal("lyapunov"), "lyapunov"),
        (&ds.trajectory, trajectory, "trajectory"),
        (&ds.robust, robust, "lyapunov+robust"),
        (&ds.noise, noise, "lyapunov"),
    ] {
        let rows = guarantees(d);
        check_table(&rows);
        assert_eq!(shape_of(&rows), rows_of(&want), "{label}");
        assert_eq!(d.guarantees, rows, "{label}: the design's own table");
        let open: Vec<_> = not_covered(&rows)
            .map(|g| (g.constraint.clone(), g.margin.clone()))
            .collect();
        let want_open: Vec<_> = want
            .iter()
            .filter(|r| r.2 == NotCovered)
            .map(|r| (r.0.to_string(), r.1.to_string()))
            .collect();
        assert_eq!(open.len(), want_open.len(), "{label}: {open:?}");
        assert!(
            open.iter().all(|r| want_open.contains(r)),
            "{label}: {open:?}"
        );
        assert_eq!(margins_label(d), label);
    }
}

/// The status of every row but the named ones is the same in both tables.
fn others_unchanged(a: &[Guarantee], b: &[Guarantee], except: &[(&str, &str)], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (x, y) in a.iter().zip(b) {
        assert_eq!(
            (&x.constraint, &x.margin),
            (&y.constraint, &y.margin),
            "{what}"
        );
        if !except.contains(&(&x.constraint[..], &x.margin[..])) {
            assert_eq!(
                x.status, y.status,
                "{what}: row {} / {}",
                x.constraint, x.margin
            );
        }
    }
}

/// The sampled_data_cascade row: proved exactly when the certificate's radius is below 1
/// (a radius >= 1 is refused: 1.0 itself is not covered), quoting the radius, erg_step
/// and erg_step_limit; no other row depends on it.
#[test]
fn the_sampled_data_row_is_proved_exactly_when_the_radius_is_below_one() {
    let base = paper();
    let rows0 = guarantees(base);
    let limit = erg_step_limit(base);
    for (r, want) in [
        (0.5, Proved),
        (1.0 - 1e-12, Proved),
        (1.0, NotCovered),
        (1.073, NotCovered),
    ] {
        let mut d = base.clone();
        d.certificate.zoh_radius = r;
        let rows = guarantees(&d);
        check_table(&rows);
        let g = row(&rows, "sampled_data_cascade", "lyapunov");
        assert_eq!(g.status, want, "radius {r}");
        assert_eq!(number(g, "spectral_radius"), r);
        assert_eq!(number(g, "erg_step_s"), base.params.erg.erg_step);
        assert_eq!(number(g, "erg_step_limit_s"), limit);
        others_unchanged(
            &rows0,
            &rows,
            &[("sampled_data_cascade", "lyapunov")],
            "radius",
        );
    }
}

/// The small_gain_theorem1 row: sampled exactly when every held flight ends strictly
/// inside the safe set (smallest final fraction > 0); when not, every sampled row rests
/// on it and becomes not covered, naming it and keeping its basis, while the proved rows
/// (the sampled-data cascade, the sensing noise) stay proved.
#[test]
fn without_the_small_gain_condition_no_sampled_row_stands() {
    for base in [
        &designs().paper,
        &designs().noise,
        &designs().robust,
        &designs().trajectory,
    ] {
        let rows0 = guarantees(base);
        for ff in [0.3, 1e-300, 0.0, -0.2] {
            let mut d = base.clone();
            d.certificate.held.final_fraction = ff;
            let rows = guarantees(&d);
            check_table(&rows);
            let g = row(&rows, "small_gain_theorem1", kind(&d));
            assert_eq!(number(g, "smallest_final_fraction"), ff);
            assert_eq!(number(g, "samples"), d.certificate.held.samples);
            assert_eq!(number(g, "flight_s"), HELD_SECONDS);
            assert_eq!(number(g, "seed"), SEED as f64);
            assert_eq!(g.status, if ff > 0.0 { Sampled } else { NotCovered });
            for (a, b) in rows0.iter().zip(&rows) {
                let want = if ff > 0.0 || a.status != Sampled {
                    a.status
                } else {
                    NotCovered
                };
                assert_eq!(
                    b.status, want,
                    "final fraction {ff}: row {} / {}",
                    a.constraint, a.margin
                );
                // the small-gain row is not covered by its own test, with its own basis
                if ff > 0.0 || a.status != Sampled || a.constraint == "small_gain_theorem1" {
                    assert_eq!(a.basis, b.basis);
                } else {
                    assert!(
                        b.basis.contains("small_gain_theorem1") && b.basis.ends_with(&a.basis),
                        "{}",
                        b.basis
                    );
                }
            }
        }
    }
}

/// The thrust rows (nominal and robust): the effective T_max is T_max less the cascade's
/// sampled excursion, the robust margin's share and the noise's reserve when applied;
/// sampled exactly when it exceeds m g (T_max_effective = m g is not covered, nor is
/// 15 N < m g = 19.62 N); the numbers quoted are the certificate's.
#[test]
fn the_thrust_rows_are_sampled_exactly_when_the_reduced_t_max_exceeds_m_g() {
    for base in [&designs().paper, &designs().robust, &designs().trajectory] {
        let p = &base.params;
        let (t_max, mg) = (p.limits.t_max, p.vehicle.m * p.vehicle.g);
        let robust = base.robust.is_some();
        for applied in [true, false] {
            let mut d = base.clone();
            let c = &mut d.certificate;
            (c.thrust_tightening, c.robust_thrust) = (1.5, 0.7);
            c.noise = NoiseReserve {
                thrust: 0.4,
                applied,
                ..NoiseReserve::default()
            };
            c.tightening.thrust = 0.05;
            let rows = guarantees(&d);
            let noise = if applied { 0.4 } else { 0.0 };
            let t_eff = t_max - 1.5 - 0.7 - noise;
            let g = row(&rows, "thrust", kind(&d));
            assert_eq!(g.status, Sampled);
            assert!(
                (number(g, "T_max_effective_N") - t_eff).abs() < 1e-12,
                "{:?}",
                g.numbers
            );
            assert_eq!(number(g, "T_max_N"), t_max);
            assert_eq!(number(g, "thrust_tightening_N"), 1.5);
            assert_eq!(number(g, "trajectory_tightening_N"), 0.05);
            assert_eq!(number(g, "noise_reserve_N"), noise);
            assert_eq!(number(g, "samples"), d.certificate.held.samples);
            assert_eq!(number(g, "seed"), SEED as f64);
            assert_eq!(number(g, "worst_ratio"), d.certificate.held.thrust_ratio);
            if robust {
                let r = row(&rows, "thrust", "robust");
                assert_eq!(r.status, Sampled);
                assert!((number(r, "T_max_effective_N") - t_eff).abs() < 1e-12);
                assert_eq!(number(r, "robust_thrust_N"), 0.7);
                assert_eq!(number(r, "d_max"), base.robust.unwrap().d_max);
            }
        }
        // the boundary: what is left is exactly m g, or less
        for (left, want) in [(mg + 1e-9, Sampled), (mg, NotCovered), (15.0, NotCovered)] {
            let mut d = base.clone();
            let c = &mut d.certificate;
            (c.thrust_tightening, c.robust_thrust) = (t_max - left, 0.0);
            c.noise = NoiseReserve::default();
            assert_eq!(t_max - c.thrust_tightening, left);
            let rows = guarantees(&d);
            assert_eq!(row(&rows, "thrust", kind(&d)).status, want, "{left} N left");
            if robust {
                assert_eq!(row(&rows, "thrust", "robust").status, want, "{left} N left");
            }
        }
    }
}

/// The torque and attitude rows: sampled exactly when the held flights' worst ratio is
/// at most 1 (reaching the limit, ratio 1, keeps it; 1.001 does not) and the trajectory
/// margins' tightening leaves some of tau_max (Delta-alpha); the robust rows the same for
/// the disturbed flights' ratios. The numbers quoted are the certificate's and limits'.
#[test]
fn the_torque_and_attitude_rows_are_sampled_exactly_when_the_limits_are_kept() {
    for base in [&designs().paper, &designs().trajectory, &designs().robust] {
        let lim = base.params.limits;
        let k = kind(base);
        let status = |d: &Design, c: &str, m: &str| row(&guarantees(d), c, m).status;
        for (ratio, want) in [(0.5, Sampled), (1.0, Sampled), (1.001, NotCovered)] {
            let mut d = base.clone();
            d.certificate.held.torque_ratio = ratio;
            assert_eq!(status(&d, "torque", k), want, "torque ratio {ratio}");
            assert_eq!(status(&d, "attitude", k), Sampled);
            let mut d = base.clone();
            d.certificate.held.alpha_ratio = ratio;
            assert_eq!(status(&d, "attitude", k), want, "attitude ratio {ratio}");
            assert_eq!(status(&d, "torque", k), Sampled);
            if base.robust.is_some() {
                let mut d = base.clone();
                d.certificate.disturbed.torque_ratio = ratio;
                d.certificate.disturbed.alpha_ratio = 0.5;
                assert_eq!(
                    status(&d, "torque", "robust"),
                    want,
                    "disturbed torque {ratio}"
                );
                assert_eq!(status(&d, "attitude", "robust"), Sampled);
                d.certificate.disturbed.torque_ratio = 0.5;
                d.certificate.disturbed.alpha_ratio = ratio;
                assert_eq!(
                    status(&d, "attitude", "robust"),
                    want,
                    "disturbed attitude {ratio}"
                );
                assert_eq!(status(&d, "torque", "robust"), Sampled);
            }
        }
        for (share, want) in [(0.5, Sampled), (1.0, NotCovered), (2.0, NotCovered)] {
            let mut d = base.clone();
            d.certificate.tightening.torque = share * lim.tau_max;
            assert_eq!(
                status(&d, "torque", k),
                want,
                "torque tightening {share} tau_max"
            );
            let mut d = base.clone();
            d.certificate.tightening.alpha = share * lim.dalpha;
            assert_eq!(
                status(&d, "attitude", k),
                want,
                "attitude tightening {share} dalpha"
            );
        }
        let mut d = base.clone();
        let c = &mut d.certificate;
        c.tightening.torque = 0.01;
        c.tightening.alpha = 0.02;
        c.alpha_tightening = 0.03;
        c.gamma_dalpha_scale = 0.5;
        c.noise = NoiseReserve {
            torque: 0.004,
            alpha: 0.005,
            applied: true,
            ..NoiseReserve::default()
        };
        let rows = guarantees(&d);
        let t = row(&rows, "torque", k);
        assert_eq!(number(t, "tau_max_Nm"), lim.tau_max);
        assert_eq!(number(t, "gamma_tau"), d.gamma_tau);
        assert_eq!(number(t, "trajectory_tightening_Nm"), 0.01);
        assert_eq!(number(t, "noise_reserve_Nm"), 0.004);
        assert_eq!(number(t, "worst_ratio"), d.certificate.held.torque_ratio);
        assert_eq!(
            t.basis.contains("prediction's maximum"),
            k == "trajectory",
            "{}",
            t.basis
        );
        let a = row(&rows, "attitude", k);
        assert_eq!(number(a, "dalpha_deg"), lim.dalpha.to_degrees());
        assert_eq!(number(a, "alpha_tightening_deg"), 0.03f64.to_degrees());
        assert_eq!(number(a, "gamma_dalpha_scale"), 0.5);
        assert_eq!(number(a, "trajectory_tightening_deg"), 0.02f64.to_degrees());
        assert_eq!(number(a, "noise_reserve_deg"), 0.005f64.to_degrees());
        assert_eq!(number(a, "worst_ratio"), d.certificate.held.alpha_ratio);
        for g in [t, a] {
            assert_eq!(number(g, "samples"), d.certificate.held.samples);
            assert_eq!(number(g, "seed"), SEED as f64);
        }
        if let Some(r) = &base.robust {
            for c in ["torque", "attitude"] {
                let g = row(&rows, c, "robust");
                assert_eq!(number(g, "d_max"), r.d_max);
                assert_eq!(number(g, "samples"), d.certificate.disturbed.samples);
                let w = number(g, "worst_ratio");
                let dh = &d.certificate.disturbed;
                assert_eq!(
                    w,
                    if c == "torque" {
                        dh.torque_ratio
                    } else {
                        dh.alpha_ratio
                    }
                );
            }
        }
    }
}

/// A design with `walls` walls and `spheres` spheres (paper-like, away from the origin).
fn with_constraints(base: &Design, walls: usize, spheres: usize) -> Design {
    let mut d = base.clone();
    d.params.walls = (0..walls)
        .map(|i| Wall {
            c: Vector3::new(1.0, i as f64, 0.0).normalize(),
            d: 40.0 + i as f64,
        })
        .collect();
    d.params.spheres = (0..spheres)
        .map(|i| Sphere {
            center: Vector3::new(0.0, 23.0 + 30.0 * i as f64, 0.0),
            radius: 8.0,
        })
        .collect();
    d
}

/// The wall and sphere rows: one per constraint in force, named wall[k] and sphere[k]
/// (1-based, in order), sampled, for the margin kind in use and, with the robust margin,
/// for it too; the nominal rows quote the certificate's position tightening, the
/// trajectory tightening, the noise reserve in force and the held growth of sqrt(V_W),
/// the robust ones d_max, lambda and the bound b. No constraint, no row.
#[test]
fn every_wall_and_sphere_has_its_sampled_rows_named_in_order() {
    for base in [&designs().paper, &designs().trajectory, &designs().robust] {
        for (nw, ns) in [(0, 0), (1, 0), (0, 2), (3, 2)] {
            let mut d = with_constraints(base, nw, ns);
            let c = &mut d.certificate;
            c.position_tightening = 0.11;
            c.tightening.position = 0.022;
            c.noise = NoiseReserve {
                position: 0.3,
                applied: true,
                ..NoiseReserve::default()
            };
            let rows = guarantees(&d);
            check_table(&rows);
            let named = |prefix: &str, m: &str| -> Vec<String> {
                rows.iter()
                    .filter(|g| g.constraint.starts_with(prefix) && g.margin == m)
                    .map(|g| g.constraint.clone())
                    .collect()
            };
            let want = |prefix: &str, n: usize| -> Vec<String> {
                (1..=n).map(|i| format!("{prefix}[{i}]")).collect()
            };
            let margins: &[&str] = if base.robust.is_some() {
                &[kind(base), "robust"]
            } else {
                &[kind(base)]
            };
            for &m in margins {
                assert_eq!(named("wall", m), want("wall", nw), "{m}");
                assert_eq!(named("sphere", m), want("sphere", ns), "{m}");
            }
            assert!(rows.iter().all(|g| margins.contains(&&g.margin[..])));
            for g in rows
                .iter()
                .filter(|g| g.constraint.starts_with("wall") || g.constraint.starts_with("sphere"))
            {
                assert_eq!(g.status, Sampled, "{g:?}");
                if g.margin == "robust" {
                    let r = base.robust.unwrap();
                    assert_eq!(number(g, "d_max"), r.d_max);
                    assert_eq!(number(g, "lambda"), r.lambda);
                    assert_eq!(number(g, "bound_m"), r.bound);
                } else {
                    assert_eq!(number(g, "position_tightening_m"), 0.11);
                    assert_eq!(number(g, "trajectory_tightening_m"), 0.022);
                    assert_eq!(number(g, "noise_reserve_m"), 0.3);
                    assert_eq!(number(g, "samples"), d.certificate.held.samples);
                    assert_eq!(number(g, "seed"), SEED as f64);
                    assert_eq!(number(g, "growth_sqrt_v_w"), d.certificate.held.growth_w);
                }
            }
        }
    }
}

/// The margin kind's rows: every nominal row names `erg.dsm`'s kind; the terminal row
/// (sampled, quoting the terminal tightening and the prediction flights) exists exactly
/// with the trajectory margins; the thrust and position rows give the Lyapunov margins'
/// argument (eq. 44-45, eq. 47-49) or the prediction's. margins_label names the kind,
/// `+robust` with the robust margin.
#[test]
fn the_rows_follow_the_margin_kind_in_use() {
    let r = designs().robust.robust;
    for dsm in [Dsm::Lyapunov, Dsm::Trajectory] {
        for robust in [None, r] {
            let mut d = paper().clone();
            d.params.erg.dsm = dsm;
            d.robust = robust;
            d.certificate.tightening.terminal = 0.003;
            d.certificate.predicted_samples = 16.0;
            let rows = guarantees(&d);
            check_table(&rows);
            let k = kind(&d);
            assert!(rows
                .iter()
                .all(|g| g.margin == k || (robust.is_some() && g.margin == "robust")));
            assert_eq!(rows.iter().any(|g| g.margin == "robust"), robust.is_some());
            let terminal: Vec<_> = rows.iter().filter(|g| g.constraint == "terminal").collect();
            if dsm == Dsm::Trajectory {
                assert_eq!(terminal.len(), 1);
                let t = terminal[0];
                assert_eq!((t.margin.as_str(), t.status), ("trajectory", Sampled));
                assert_eq!(number(t, "tightening"), 0.003);
                assert_eq!(number(t, "samples"), 16.0);
                assert_eq!(number(t, "seed"), SEED as f64);
            } else {
                assert!(terminal.is_empty());
            }
            let (thrust, wall) = (
                &row(&rows, "thrust", k).basis,
                &row(&rows, "wall[1]", k).basis,
            );
            let lyapunov = dsm == Dsm::Lyapunov;
            assert_eq!(thrust.starts_with("eq. 44-45"), lyapunov, "{thrust}");
            assert_eq!(wall.starts_with("eq. 47-49"), lyapunov, "{wall}");
            assert_eq!(thrust.contains("predicted thrust"), !lyapunov, "{thrust}");
            assert_eq!(wall.contains("predicted path"), !lyapunov, "{wall}");
            let label = format!("{k}{}", if robust.is_some() { "+robust" } else { "" });
            assert_eq!(margins_label(&d), label);
        }
    }
}

/// The sensing_noise row exists exactly when a noise is declared: proved when its
/// reserves fit and are applied, else not covered, and then every thrust, torque,
/// attitude, wall and sphere row (of every margin) is not covered, naming the row and
/// keeping its basis, while the sampled-data, small-gain and terminal rows keep their
/// status. Reserves not applied without a declared noise change nothing.
#[test]
fn a_declared_noise_whose_reserves_do_not_fit_uncovers_every_constraint_row() {
    let noise = small_noise();
    for base in [&designs().noise, &designs().robust, &designs().trajectory] {
        let mut quiet = base.clone();
        quiet.params.noise = MeasurementNoise::default();
        quiet.certificate.noise.applied = true;
        let rows0 = guarantees(&quiet);
        assert!(rows0.iter().all(|g| g.constraint != "sensing_noise"));
        // no noise declared, reserves "not applied": the same table
        quiet.certificate.noise.applied = false;
        let rows = guarantees(&quiet);
        assert_eq!(shape_of(&rows), shape_of(&rows0));
        for applied in [true, false] {
            let mut d = base.clone();
            d.params.noise = noise;
            d.certificate.noise = NoiseReserve {
                commanded_attitude: 0.04,
                applied,
                thrust: 0.38,
                torque: 0.05,
                alpha: 0.046,
                position: 0.11,
            };
            d.certificate.held.thrust_min = 12.5;
            let rows = guarantees(&d);
            check_table(&rows);
            let s = row(&rows, "sensing_noise", kind(&d));
            assert_eq!(s.status, if applied { Proved } else { NotCovered });
            for (name, value) in [
                ("commanded_attitude_jitter_deg", 0.04f64.to_degrees()),
                ("thrust_min_N", 12.5),
                ("quantile_sigma", NOISE_QUANTILE),
                ("sigma_p_m", noise.sigma_p),
                ("sigma_v_mps", noise.sigma_v),
                ("sigma_attitude_deg", noise.sigma_attitude.to_degrees()),
                ("sigma_omega_radps", noise.sigma_omega),
                ("thrust_reserve_N", 0.38),
                ("torque_reserve_Nm", 0.05),
                ("attitude_reserve_deg", 0.046f64.to_degrees()),
                ("position_reserve_m", 0.11),
            ] {
                assert_eq!(number(s, name), value, "{name}");
            }
            let others: Vec<_> = rows
                .iter()
                .filter(|g| g.constraint != "sensing_noise")
                .collect();
            assert_eq!(others.len(), rows0.len());
            for (a, b) in rows0.iter().zip(others) {
                assert_eq!((&a.constraint, &a.margin), (&b.constraint, &b.margin));
                let c = a.constraint.as_str();
                let constraint_row = ["thrust", "torque", "attitude"].contains(&c)
                    || c.starts_with("wall[")
                    || c.starts_with("sphere[");
                if applied || !constraint_row {
                    assert_eq!(b.status, a.status, "{c} / {}", a.margin);
                } else {
                    assert_eq!(b.status, NotCovered, "{c} / {}", a.margin);
                    assert!(
                        b.basis.contains("sensing_noise") && b.basis.ends_with(&a.basis),
                        "{}",
                        b.basis
                    );
                }
            }
        }
    }
}

/// annotate_verified_jump: with the verified jump every trajectory row's basis says how
/// the jump uses the prediction (its status and numbers unchanged); rows of other margins
/// and every row under the field step rule are untouched. guarantees applies it.
#[test]
fn the_verified_jump_annotates_exactly_the_trajectory_rows() {
    let base = &designs().trajectory;
    let mut jump = base.clone();
    jump.params.erg.step_rule = StepRule::VerifiedJump;
    let (field_rows, jump_rows) = (guarantees(base), guarantees(&jump));
    assert_eq!(field_rows.len(), jump_rows.len());
    for (a, b) in field_rows.iter().zip(&jump_rows) {
        assert_eq!(
            (&a.constraint, &a.margin, a.status, &a.numbers),
            (&b.constraint, &b.margin, b.status, &b.numbers)
        );
        assert!(b.basis.starts_with(&a.basis) && b.basis.len() > a.basis.len());
        assert!(b.basis.contains("verified_jump"), "{}", b.basis);
    }
    // a mixed table: only the trajectory rows change, and only under the verified jump
    let mixed: Vec<Guarantee> = ["lyapunov", "trajectory", "robust", "trajectory"]
        .iter()
        .enumerate()
        .map(|(i, m)| {
            Guarantee::new(&format!("wall[{}]", i + 1), m, Sampled, "basis").with("x", i as f64)
        })
        .collect();
    for rule in [StepRule::Field, StepRule::VerifiedJump] {
        let mut p = Params::paper();
        p.erg.step_rule = rule;
        let mut rows = mixed.clone();
        annotate_verified_jump(&p, &mut rows);
        for (a, b) in mixed.iter().zip(&rows) {
            let annotated = rule == StepRule::VerifiedJump && a.margin == "trajectory";
            assert_eq!(b.basis != a.basis, annotated, "{rule:?} {}", a.margin);
            assert_eq!(
                (&a.constraint, &a.margin, a.status, &a.numbers),
                (&b.constraint, &b.margin, b.status, &b.numbers)
            );
            if annotated {
                assert!(
                    b.basis.starts_with("basis; step rule verified_jump"),
                    "{}",
                    b.basis
                );
            }
        }
    }
}

/// Status::as_str: the three statuses' names of SPEC section 15 (`proved`, `sampled`,
/// `not_covered`), distinct and the ones the JSON table carries; Guarantee::new keeps
/// what it is given with no numbers, and `with` adds a number (the last value of a name
/// wins); not_covered lists exactly the not-covered rows, in order.
#[test]
fn statuses_rows_and_the_not_covered_list_are_what_the_table_says() {
    let names: Vec<_> = [Proved, Sampled, NotCovered]
        .iter()
        .map(|s| s.as_str())
        .collect();
    assert_eq!(names, ["proved", "sampled", "not_covered"]);
    for s in [Proved, Sampled, NotCovered] {
        assert_eq!(
            serde_json::to_string(&s).unwrap(),
            format!("\"{}\"", s.as_str())
        );
    }
    let g = Guarantee::new("torque", "robust", Sampled, "why");
    assert_eq!(
        (
            g.constraint.as_str(),
            g.margin.as_str(),
            g.status,
            g.basis.as_str(),
            g.numbers.len()
        ),
        ("torque", "robust", Sampled, "why", 0)
    );
    let g = g.with("a", 1.5).with("b", -2.0).with("a", 3.0);
    assert_eq!(g.numbers.len(), 2);
    assert_eq!((number(&g, "a"), number(&g, "b")), (3.0, -2.0));
    assert_eq!(
        (
            g.constraint.as_str(),
            g.margin.as_str(),
            g.status,
            g.basis.as_str()
        ),
        ("torque", "robust", Sampled, "why")
    );

    let mut rng = SplitMix64::new(0x0c0e);
    for _ in 0..20 {
        let rows: Vec<Guarantee> = (0..8)
            .map(|i| {
                let s = [Proved, Sampled, NotCovered][(rng.uniform() * 3.0) as usize % 3];
                Guarantee::new(&format!("sphere[{i}]"), "lyapunov", s, "b").with("i", i as f64)
            })
            .collect();
        let listed: Vec<f64> = not_covered(&rows).map(|g| number(g, "i")).collect();
        let want: Vec<f64> = rows
            .iter()
            .filter(|g| g.status == NotCovered)
            .map(|g| number(g, "i"))
            .collect();
        assert_eq!(listed, want);
    }
}
