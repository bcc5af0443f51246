//! The offline design's common Lyapunov matrices (`design::lmi`: eq. 42, 47 with E2's
//! signs, and their decaying variant), the robust margin (`design::robust`, README
//! "Robust margin") and the sensing-noise reserves (`design::noise`, SPEC section 15),
//! each tested by the property its equation promises, recomputed independently in the
//! test: the LMIs' feasibility and optimality (a KKT certificate), the decay rate as the
//! largest one the inequality allows, the bound against a worst-case disturbed loop, the
//! sampled loop against its ODE, the covariance against its Lyapunov equation, the
//! observer's noise against its impulse response. Seeded random inputs over the range
//! the validator accepts, and the paper's values. Fast (no `Design::new`).

use nalgebra::{DMatrix, DVector, Matrix2, SymmetricEigen, UnitQuaternion, Vector2, Vector3};
use uav_erg::control::{attitude_error, attitude_pd};
use uav_erg::design::noise::{self, NOISE_QUANTILE};
use uav_erg::design::{lmi, robust};
use uav_erg::params::{MeasurementNoise, Params, OBSERVER_FILTER_RATIO};
use uav_erg::rng::SplitMix64;
use uav_erg::ParamError;

/// The paper's gains and Delta-alpha (section 6).
const PAPER: (f64, f64, f64) = (1.0966, 1.4661, 35.0 * std::f64::consts::PI / 180.0);

fn sym_eigs(m: &Matrix2<f64>) -> (f64, f64) {
    let e = SymmetricEigen::new(0.5 * (m + m.transpose())).eigenvalues;
    (e.min(), e.max())
}

/// A(a) written from the closed loop x'' = -kp cos(a) x - kd cos(a) x' (E2).
fn closed_loop(kp: f64, kd: f64, a: f64) -> Matrix2<f64> {
    Matrix2::new(0.0, 1.0, -kp * a.cos(), -kd * a.cos())
}

/// The slowest vertex's stability abscissa: min over a in {0, Delta-alpha} of minus the
/// largest real part of the roots of s^2 + kd cos(a) s + kp cos(a).
fn abscissa(kp: f64, kd: f64, dalpha: f64) -> f64 {
    [0.0, dalpha]
        .iter()
        .map(|&a| {
            let (k, c) = (kp * a.cos(), kd * a.cos());
            let disc = c * c - 4.0 * k;
            let re = if disc < 0.0 {
                -0.5 * c
            } else {
                0.5 * (-c + disc.sqrt())
            };
            -re
        })
        .fold(f64::INFINITY, f64::min)
}

/// Whether two Hurwitz 2x2 matrices have a common quadratic Lyapunov function
/// (Shorten and Narendra: iff A1 A2 and A1 A2^-1 have no negative real eigenvalue), with
/// a margin: Some(true/false) away from the boundary, None near it.
fn cqlf_exists(a1: &Matrix2<f64>, a2: &Matrix2<f64>) -> Option<bool> {
    let neg_real = |m: Matrix2<f64>| {
        let (t, d) = (m.trace(), m.determinant());
        let disc = t * t - 4.0 * d;
        let scale = t * t + d.abs();
        if disc.abs() < 1e-6 * scale {
            return None;
        }
        Some(disc > 0.0 && (t - disc.sqrt()) < -1e-6 * scale.sqrt())
    };
    let (x, y) = (neg_real(a1 * a2)?, neg_real(a1 * a2.try_inverse()?)?);
    Some(!(x || y))
}

/// Checks that `lm` solves max log det Q s.t. N_a = -(A(a) Q + Q A(a)^T + 2 lambda Q) >= 0
/// at a in {0, Delta-alpha}, c^T Q c <= 1, with P = Q^-1: feasibility (also between the
/// vertices), the constraint c^T Q c <= 1 active, and optimality by a KKT certificate:
/// P = sum_a (A^T Z_a + Z_a A + 2 lambda Z_a) + mu c c^T with Z_a = z_a v_a v_a^T >= 0 on
/// N_a's null vector v_a (complementary slackness) and mu >= 0 (the problem is convex,
/// so KKT suffices), mu = 2 (<P, Q> = tr I). The solver stops at a duality gap of 1e-10,
/// so its Q is optimal to ~1e-5 along the active constraints' face (the objective is flat
/// there to second order): the stationarity residual is checked to 5e-5 of |P|, c^T Q c
/// = 1 to 1e-8.
fn check_lmi(
    what: &str,
    (kp, kd, dalpha): (f64, f64, f64),
    c: Vector2<f64>,
    lambda: f64,
    lm: &lmi::LyapunovMatrix,
) {
    let (p, q) = (lm.p, lm.q);
    assert!(lm.iterations > 0, "{what}: {lm:?}");
    assert_eq!(q[(0, 1)], q[(1, 0)], "{what}: Q symmetric");
    assert_eq!(p[(0, 1)], p[(1, 0)], "{what}: P symmetric");
    assert!(
        (p * q - Matrix2::identity()).norm() <= 1e-13 * p.norm() * q.norm(),
        "{what}: P Q = {}",
        p * q
    );
    assert!(sym_eigs(&q).0 > 0.0, "{what}: Q {q} not positive definite");
    // c^T Q c <= 1, i.e. P >= c c^T, active at the optimum
    let cqc = c.dot(&(q * c));
    assert!(
        (1.0 - 1e-8..=1.0 + 1e-12).contains(&cqc),
        "{what}: c^T Q c = {cqc} (must be 1: the constraint is active at the max-det optimum)"
    );
    assert!(
        sym_eigs(&(p - c * c.transpose())).0 >= -1e-9 * p.norm(),
        "{what}: P >= c c^T"
    );
    // the Lyapunov inequalities at the vertices and between them (A is affine in cos a,
    // so the vertices cover the interval)
    for k in 0..=8 {
        let a = dalpha * k as f64 / 8.0;
        let am = closed_loop(kp, kd, a);
        let in_q = am * q + q * am.transpose() + 2.0 * lambda * q;
        let in_p = am.transpose() * p + p * am + 2.0 * lambda * p;
        assert!(
            sym_eigs(&in_q).1 <= 1e-9 * q.norm() && sym_eigs(&in_p).1 <= 1e-8 * p.norm(),
            "{what}: A Q + Q A^T + 2 lambda Q <= 0 fails at a = {a}: {in_q}, in P {in_p}"
        );
    }
    // the KKT certificate: the active constraints' multipliers
    let vec3 = |m: &Matrix2<f64>| [m[(0, 0)], 2f64.sqrt() * m[(0, 1)], m[(1, 1)]];
    let mut cols: Vec<[f64; 3]> = Vec::new();
    for a in [0.0, dalpha] {
        let am = closed_loop(kp, kd, a);
        let n = -(am * q + q * am.transpose() + 2.0 * lambda * q);
        let e = SymmetricEigen::new(n);
        let i = e.eigenvalues.imin();
        if e.eigenvalues[i].abs() <= 1e-6 * e.eigenvalues.amax() {
            let v = e.eigenvectors.column(i).into_owned();
            let z = v * v.transpose();
            cols.push(vec3(&(am.transpose() * z + z * am + 2.0 * lambda * z)));
        }
    }
    assert!(
        !cols.is_empty(),
        "{what}: no Lyapunov inequality active: Q is not the max-det one"
    );
    cols.push(vec3(&(c * c.transpose())));
    let m = DMatrix::from_fn(3, cols.len(), |r, k| cols[k][r]);
    let rhs = DVector::from_row_slice(&vec3(&p));
    let x = m.clone().svd(true, true).solve(&rhs, 1e-14).unwrap();
    let residual = (&m * &x - &rhs).norm();
    assert!(
        residual <= 5e-5 * p.norm(),
        "{what}: no KKT multipliers (residual {residual:e} for P {p}): Q is not optimal"
    );
    assert!(
        x.iter().all(|&z| z >= 0.0),
        "{what}: a negative KKT multiplier {x}: Q is not optimal"
    );
    // and mu = 2: <P, Q> = tr(I) = 2 = mu c^T Q c (the Lyapunov terms vanish by
    // complementary slackness)
    let mu = x[x.len() - 1];
    assert!((mu - 2.0).abs() <= 1e-4, "{what}: mu = {mu}, not 2");
}

/// E2: A(a) = [[0, 1], [-kp cos a, -kd cos a]] is the closed loop
/// x'' = -kp cos(a) x - kd cos(a) x', for random gains, angles and states, exactly.
#[test]
fn a_matrix_is_the_closed_loop_with_e2s_signs() {
    let mut rng = SplitMix64::new(601);
    for _ in 0..200 {
        let (kp, kd) = (rng.range(0.05, 20.0), rng.range(0.05, 20.0));
        let a = rng.range(0.0, std::f64::consts::FRAC_PI_2);
        let (x, xd) = (rng.normal(), rng.normal());
        let f = lmi::a_matrix(kp, kd, a) * Vector2::new(x, xd);
        assert_eq!(f.x, xd, "x' = x_dot");
        assert_eq!(f.y, -kp * a.cos() * x - kd * a.cos() * xd, "x''");
    }
}

/// Eq. 47 (c = (1, 0)), eq. 42 (c = (kp, kd)) and random unit c, without and with a decay
/// rate lambda (a quarter of the slowest vertex's abscissa): the solution is feasible, its
/// constraint c^T Q c <= 1 active, and it is the max-det one (KKT); `solve` is
/// `solve_with_decay` at lambda = 0.
#[test]
fn the_lmi_solution_is_feasible_and_has_the_largest_det_q() {
    let (kp, kd, _) = PAPER;
    let mut cases = vec![
        (PAPER, Vector2::new(1.0, 0.0)),
        (PAPER, Vector2::new(kp, kd)),
    ];
    let mut rng = SplitMix64::new(602);
    while cases.len() < 12 {
        let g = (
            rng.range(0.2, 6.0),
            rng.range(0.3, 6.0),
            rng.range(5.0, 75.0f64).to_radians(),
        );
        let th = rng.range(0.0, std::f64::consts::PI);
        // with a common Lyapunov function, also for the decay's shifted A(a) + lambda I
        let shifted = |a: f64| {
            closed_loop(g.0, g.1, a) + Matrix2::identity() * 0.25 * abscissa(g.0, g.1, g.2)
        };
        if cqlf_exists(&closed_loop(g.0, g.1, 0.0), &closed_loop(g.0, g.1, g.2)) == Some(true)
            && cqlf_exists(&shifted(0.0), &shifted(g.2)) == Some(true)
        {
            cases.push((g, Vector2::new(th.cos(), th.sin())));
        }
    }
    for (i, &(g, c)) in cases.iter().enumerate() {
        let what = format!("case {i} (kp, kd, dalpha) = {g:?}, c = {c:?}");
        let lm = lmi::solve_with_decay("P", g.0, g.1, g.2, c, 0.0).unwrap();
        assert_eq!(lm, lmi::solve("P", g.0, g.1, g.2, c).unwrap(), "{what}");
        check_lmi(&what, g, c, 0.0, &lm);
        let lambda = 0.25 * abscissa(g.0, g.1, g.2);
        let lm = lmi::solve_with_decay("P", g.0, g.1, g.2, c, lambda).unwrap();
        check_lmi(&format!("{what}, lambda {lambda}"), g, c, lambda, &lm);
    }
}

/// A problem without a common Lyapunov function (Shorten-Narendra: A(0) A(Delta-alpha)^-1
/// has a negative eigenvalue) has only Q = 0 meeting the LMIs: an error naming the
/// problem, with and without decay, for every such case: kp 1, kd 0.2 at 85 deg, the
/// two where the solver's Q ~ 1e-12 came back as a positive-definite P ~ 1e12 (kp
/// 3.6405, kd 1.0207, 71.8 deg) and as a negative-definite P (kp 7.9075, kd 1.1872,
/// 81.2 deg) before `solve` checked c^T Q c = 1, and 40 random ones. Conversely,
/// random cases near 90 deg that have one (the criterion true) are solved.
#[test]
fn a_problem_without_a_common_lyapunov_function_is_an_error_naming_it() {
    let mut cases = vec![
        (1.0, 0.2, 85f64.to_radians()),
        (3.6405, 1.0207, 71.8f64.to_radians()),
        (7.9075, 1.1872, 81.2f64.to_radians()),
    ];
    let mut rng = SplitMix64::new(601);
    while cases.len() < 43 {
        let (kp, kd) = (rng.range(0.2, 10.0), rng.range(0.05, 3.0));
        let da = rng.range(50.0, 89.0f64).to_radians();
        if cqlf_exists(&closed_loop(kp, kd, 0.0), &closed_loop(kp, kd, da)) == Some(false) {
            cases.push((kp, kd, da));
        }
    }
    for (kp, kd, da) in cases {
        assert_eq!(
            cqlf_exists(&closed_loop(kp, kd, 0.0), &closed_loop(kp, kd, da)),
            Some(false),
            "kp {kp} kd {kd} da {da}"
        );
        for (c, lambda) in [
            (Vector2::new(1.0, 0.0), 0.0),
            (Vector2::new(kp, kd), 0.0),
            (Vector2::new(1.0, 0.0), 0.01),
        ] {
            match lmi::solve_with_decay("P_W", kp, kd, da, c, lambda) {
                Err(ParamError::Solver { problem, .. }) => assert_eq!(problem, "P_W"),
                other => panic!("kp {kp} kd {kd} da {da} c {c:?} lambda {lambda}: {other:?}"),
            }
        }
    }
    let mut rng = SplitMix64::new(603);
    let mut solved = 0;
    while solved < 8 {
        let (kp, kd) = (rng.range(0.2, 10.0), rng.range(0.05, 3.0));
        let da = rng.range(60.0, 89.0f64).to_radians();
        if cqlf_exists(&closed_loop(kp, kd, 0.0), &closed_loop(kp, kd, da)) == Some(true) {
            solved += 1;
            let r = lmi::solve_with_decay("P_T", kp, kd, da, Vector2::new(kp, kd), 0.0);
            assert!(r.is_ok(), "kp {kp} kd {kd} da {da}: {r:?}");
        }
    }
}

/// The largest lambda with A(a)^T P + P A(a) + 2 lambda P <= 0 at one vertex: minus half
/// the largest eigenvalue of P^-1 (A^T P + P A) (from its trace and determinant).
fn vertex_decay(p: &Matrix2<f64>, am: &Matrix2<f64>) -> f64 {
    let s = am.transpose() * p + p * am;
    let m = p.try_inverse().unwrap() * s;
    let (t, d) = (m.trace(), m.determinant());
    let top = 0.5 * (t + (t * t - 4.0 * d).max(0.0).sqrt());
    -0.5 * top
}

fn random_pd(rng: &mut SplitMix64) -> Matrix2<f64> {
    let l = Matrix2::new(rng.range(0.1, 3.0), 0.0, rng.normal(), rng.range(0.1, 3.0));
    l * l.transpose() * 10f64.powf(rng.range(-2.0, 2.0))
}

/// `decay_rate`: the largest lambda with A(a)^T P + P A(a) <= -2 lambda P at a = 0 and
/// a = Delta-alpha. At the returned value the inequality holds at both vertices (and
/// between them), slightly above it fails at one; it is the smaller of the vertices'
/// generalized eigenvalue bounds; a P that is not positive definite has none (negative).
#[test]
fn decay_rate_is_the_largest_lambda_the_vertices_allow() {
    let mut rng = SplitMix64::new(611);
    for k in 0..300 {
        let (kp, kd) = (rng.range(0.2, 6.0), rng.range(0.3, 6.0));
        let da = rng.range(1.0, 80.0f64).to_radians();
        let p = if k % 3 == 0 {
            // a Lyapunov matrix of the problem, so that the decay is positive
            let th = rng.range(0.0, std::f64::consts::PI);
            match lmi::solve("P", kp, kd, da, Vector2::new(th.cos(), th.sin())) {
                Ok(l) if l.q[(0, 0)] > 0.0 && c_active(&l.q, th) => l.p,
                _ => random_pd(&mut rng),
            }
        } else {
            random_pd(&mut rng)
        };
        let lambda = robust::decay_rate(&p, kp, kd, da);
        let (v0, v1) = (
            vertex_decay(&p, &closed_loop(kp, kd, 0.0)),
            vertex_decay(&p, &closed_loop(kp, kd, da)),
        );
        let scale = (closed_loop(kp, kd, 0.0).norm()) + 1.0;
        assert!(
            (lambda - v0.min(v1)).abs() <= 1e-10 * scale,
            "{k}: decay_rate {lambda} vs the vertices' {v0}, {v1}"
        );
        let worst = |l: f64| {
            (0..=8)
                .map(|i| {
                    let am = closed_loop(kp, kd, da * i as f64 / 8.0);
                    sym_eigs(&(am.transpose() * p + p * am + 2.0 * l * p)).1
                })
                .fold(f64::NEG_INFINITY, f64::max)
        };
        assert!(
            worst(lambda) <= 1e-10 * p.norm() * scale,
            "{k}: the inequality fails at the returned decay {lambda}: {}",
            worst(lambda)
        );
        let above = lambda + 1e-6 * scale;
        assert!(
            worst(above) > 0.0,
            "{k}: the inequality still holds above the returned decay {lambda}"
        );
    }
    // not positive definite: no decay rate
    for p in [
        Matrix2::new(1.0, 0.0, 0.0, -1.0),
        Matrix2::new(-2.0, 0.3, 0.3, -1.0),
        Matrix2::new(1.0, 2.0, 2.0, 1.0),
    ] {
        let (kp, kd, da) = PAPER;
        let l = robust::decay_rate(&p, kp, kd, da);
        assert!(l < 0.0, "{p}: {l}");
    }
}

fn c_active(q: &Matrix2<f64>, th: f64) -> bool {
    let c = Vector2::new(th.cos(), th.sin());
    (c.dot(&(q * c)) - 1.0).abs() < 1e-6
}

/// README "Robust margin": s_d = sqrt(P_22) d_max / lambda and b = sqrt(c_W^T P^-1 c_W)
/// s_d, c_W = (1, 0), for random P, Q = P^-1, lambda and d_max.
#[test]
fn bound_of_is_the_readme_bound() {
    let mut rng = SplitMix64::new(612);
    for k in 0..200 {
        let p = random_pd(&mut rng);
        let q = p.try_inverse().unwrap();
        let lambda = 10f64.powf(rng.range(-2.0, 1.0));
        let d_max = 10f64.powf(rng.range(-2.0, 1.0));
        let (level, bound) = robust::bound_of(&p, &q, lambda, d_max);
        let want_level = p[(1, 1)].sqrt() * d_max / lambda;
        let cw_pinv_cw = p[(1, 1)] / p.determinant();
        assert!(
            (level - want_level).abs() <= 1e-14 * want_level,
            "{k}: level {level} vs {want_level}"
        );
        let want = cw_pinv_cw.sqrt() * want_level;
        assert!(
            (bound - want).abs() <= 1e-13 * want,
            "{k}: b {bound} vs {want}"
        );
    }
}

/// The bound per unit d_max for the decay rate lambda: the max-det P of the decaying
/// LMI (when it has one: c^T Q c = 1), its own decay rate, the README formula.
fn unit_bound(g: (f64, f64, f64), lambda: f64) -> Option<f64> {
    let lm = lmi::solve_with_decay("P_W", g.0, g.1, g.2, Vector2::new(1.0, 0.0), lambda).ok()?;
    if (lm.q[(0, 0)] - 1.0).abs() > 1e-6 {
        return None; // no P with this decay (the solver's Q is ~0)
    }
    let p = lm.p;
    let lam = vertex_decay(&p, &closed_loop(g.0, g.1, 0.0))
        .min(vertex_decay(&p, &closed_loop(g.0, g.1, g.2)))
        .min(lambda);
    (lam > 0.0).then(|| (p[(1, 1)] / p.determinant()).sqrt() * p[(1, 1)].sqrt() / lam)
}

/// The smallest bound over lambda in (0, abscissa): a grid, then a golden-section
/// refinement around its best point (ln lambda to 1e-7).
fn smallest_unit_bound(g: (f64, f64, f64)) -> f64 {
    let hi = abscissa(g.0, g.1, g.2);
    let f = |x: f64| unit_bound(g, hi * x.exp()).unwrap_or(f64::INFINITY);
    let (lo, top) = ((1e-3f64).ln(), (0.999f64).ln());
    let n = 16;
    let xs: Vec<f64> = (0..=n)
        .map(|i| lo + (top - lo) * i as f64 / n as f64)
        .collect();
    let fs: Vec<f64> = xs.iter().map(|&x| f(x)).collect();
    let i = (0..=n).min_by(|&i, &j| fs[i].total_cmp(&fs[j])).unwrap();
    let (mut a, mut b) = (xs[i.saturating_sub(1)], xs[(i + 1).min(n)]);
    let r = 0.5 * (5f64.sqrt() - 1.0);
    while b - a > 1e-7 {
        let (x1, x2) = (b - r * (b - a), a + r * (b - a));
        if f(x1) <= f(x2) {
            b = x2;
        } else {
            a = x1;
        }
    }
    f(0.5 * (a + b)).min(fs[i])
}

/// The largest |x| and sqrt(x^T P x) the worst case reaches: the outer loop's error
/// x' = A(a(t)) x + (0, 1) d(t) from x = 0, a(t) in {0, Delta-alpha} and
/// |d(t)| <= d_max chosen each 1 ms to make V = x^T P x grow fastest (bang-bang:
/// d = d_max sign(B^T P x)), RK4 with the choice held.
fn worst_case_excursion(g: (f64, f64, f64), p: &Matrix2<f64>, d_max: f64, t: f64) -> (f64, f64) {
    let (a0, a1) = (closed_loop(g.0, g.1, 0.0), closed_loop(g.0, g.1, g.2));
    let h = 1e-3;
    let mut x = Vector2::zeros();
    let (mut pos, mut lev): (f64, f64) = (0.0, 0.0);
    for _ in 0..(t / h) as usize {
        let px = p * x;
        let am = if x.dot(&((a0.transpose() * p + p * a0) * x))
            >= x.dot(&((a1.transpose() * p + p * a1) * x))
        {
            a0
        } else {
            a1
        };
        let d = if px.y >= 0.0 { d_max } else { -d_max };
        let f = |x: Vector2<f64>| am * x + Vector2::new(0.0, d);
        let k1 = f(x);
        let k2 = f(x + 0.5 * h * k1);
        let k3 = f(x + 0.5 * h * k2);
        let k4 = f(x + h * k3);
        x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        pos = pos.max(x.x.abs());
        lev = lev.max(x.dot(&(p * x)).sqrt());
    }
    (pos, lev)
}

/// README "Robust margin", `robust::design`: the returned P has the decay rate lambda
/// (it meets A^T P + P A <= -2 lambda P at the vertices) and P >= c_W c_W^T, the level
/// and the bound are the README's s_d = sqrt(P_22) d_max / lambda and
/// b = sqrt(c_W^T P^-1 c_W) s_d, b is the smallest such bound over lambda (to the
/// search's tolerance), and the worst-case disturbed loop from 0 stays within it:
/// sqrt(V) <= s_d and |p - w| <= b. The paper's gains, two overdamped loops (the
/// abscissa's real-root branch, where the optimal lambda is near it) and two random ones.
#[test]
fn the_robust_bound_is_the_smallest_and_holds_for_a_worst_case_disturbance() {
    let mut rng = SplitMix64::new(613);
    // the paper's (underdamped), two overdamped loops (real roots at both vertices, with
    // kd cos(a) below and above 2), and two random ones
    let mut cases = vec![
        (PAPER, 1.0),
        ((0.5, 1.6, 20f64.to_radians()), 0.7),
        ((18.75, 10.0, 10f64.to_radians()), 2.0),
    ];
    while cases.len() < 5 {
        let g = (
            rng.range(0.5, 6.0),
            rng.range(1.0, 6.0),
            rng.range(5.0, 50.0f64).to_radians(),
        );
        if cqlf_exists(&closed_loop(g.0, g.1, 0.0), &closed_loop(g.0, g.1, g.2)) == Some(true) {
            cases.push((g, rng.range(0.05, 3.0)));
        }
    }
    for (g, d_max) in cases {
        let r = robust::design(g.0, g.1, g.2, d_max).unwrap();
        let (p, q) = (r.lyap.p, r.lyap.q);
        assert_eq!(r.d_max, d_max);
        assert!((p * q - Matrix2::identity()).norm() <= 1e-12 * p.norm() * q.norm());
        assert!(
            q[(0, 0)] <= 1.0 + 1e-12,
            "{g:?}: c_W^T Q c_W = {}",
            q[(0, 0)]
        );
        let decay = vertex_decay(&p, &closed_loop(g.0, g.1, 0.0))
            .min(vertex_decay(&p, &closed_loop(g.0, g.1, g.2)));
        assert!(
            r.lambda > 0.0 && r.lambda <= decay * (1.0 + 1e-12),
            "{g:?}: lambda {} but P's decay rate is {decay}",
            r.lambda
        );
        let level = p[(1, 1)].sqrt() * d_max / r.lambda;
        assert!((r.level - level).abs() <= 1e-14 * level, "{g:?}: {r:?}");
        let bound = (p[(1, 1)] / p.determinant()).sqrt() * level;
        assert!((r.bound - bound).abs() <= 1e-13 * bound, "{g:?}: {r:?}");
        let best = smallest_unit_bound(g) * d_max;
        assert!(
            r.bound <= best * (1.0 + 1e-6),
            "{g:?}: b = {} but lambda's search finds {best}",
            r.bound
        );
        let (pos, lev) = worst_case_excursion(g, &p, d_max, (8.0 / r.lambda).min(40.0));
        assert!(
            lev <= r.level * (1.0 + 1e-9) && pos <= r.bound * (1.0 + 1e-9),
            "{g:?}: the worst case reaches |x| = {pos}, sqrt(V) = {lev}: beyond {r:?}"
        );
    }
}

/// `robust::design` at d_max = 0: no margin (b = 0, s_d = 0) with the same P and lambda
/// as any other d_max (the search does not depend on it), and b linear in d_max.
#[test]
fn the_robust_bound_is_linear_in_d_max_and_zero_without_a_disturbance() {
    let (kp, kd, da) = PAPER;
    let zero = robust::design(kp, kd, da, 0.0).unwrap();
    let one = robust::design(kp, kd, da, 1.0).unwrap();
    let more = robust::design(kp, kd, da, 2.5).unwrap();
    assert_eq!((zero.bound, zero.level, zero.d_max), (0.0, 0.0, 0.0));
    assert!(zero.lambda > 0.0);
    assert_eq!((zero.lyap, zero.lambda), (one.lyap, one.lambda));
    assert_eq!((more.lyap, more.lambda), (one.lyap, one.lambda));
    assert!((more.bound - 2.5 * one.bound).abs() <= 1e-15 * more.bound);
    assert!((more.level - 2.5 * one.level).abs() <= 1e-15 * more.level);
}

/// `robust::design` refuses what has no decay rate: a vertex whose loop is unstable
/// (cos Delta-alpha < 0: beyond what the validator accepts; the abscissa is negative,
/// no LMI is solved) and a problem without a common Lyapunov function (kp = 1,
/// kd = 0.2, Delta-alpha = 85 deg, see above), each an error naming the robust margin.
#[test]
fn a_loop_without_a_decay_rate_has_no_robust_margin() {
    for (kp, kd, da, why) in [
        (
            1.0966,
            1.4661,
            100f64.to_radians(),
            "no positive decay rate",
        ),
        (2.0, 1.0, 95f64.to_radians(), "no positive decay rate"),
        (
            1.0,
            0.2,
            85f64.to_radians(),
            "no decay rate gives a finite bound",
        ),
    ] {
        match robust::design(kp, kd, da, 1.0) {
            Err(ParamError::Solver { problem, reason }) => {
                assert_eq!(problem, "robust margin");
                assert!(reason.contains(why), "{kp} {kd} {da}: {reason}");
            }
            other => panic!("{kp} {kd} {da}: {other:?}"),
        }
    }
}

/// Params with random gains, vehicle mass, T_max, controller period and sensing noise
/// (each sigma zero one time in five), with or without the observer, in the validator's
/// range (7 sigma of attitude noise below 20 deg, L h <= 0.5).
fn noisy_params(rng: &mut SplitMix64) -> Params {
    let mut p = Params::paper();
    p.gains.kp = rng.range(0.3, 5.0);
    p.gains.kd = rng.range(0.3, 5.0);
    p.gains.hp = rng.range(1.0, 40.0);
    p.gains.hd = rng.range(0.2, 8.0);
    p.vehicle.m = rng.range(0.3, 5.0);
    p.limits.t_max = p.vehicle.m * p.vehicle.g * rng.range(1.2, 4.0);
    p.erg.erg_step = [1e-3, 2e-3, 5e-3, 0.01][(rng.uniform() * 4.0) as usize];
    p.erg.observer_bandwidth = if rng.uniform() < 0.5 {
        0.0
    } else {
        rng.range(0.5, 0.5 / p.erg.erg_step).min(30.0)
    };
    let mut sigma = |hi: f64| {
        if rng.uniform() < 0.2 {
            0.0
        } else {
            rng.range(0.0, hi)
        }
    };
    p.noise = MeasurementNoise {
        sigma_p: sigma(0.05),
        sigma_v: sigma(0.1),
        sigma_attitude: sigma(20f64.to_radians() / NOISE_QUANTILE),
        sigma_omega: sigma(0.2),
    };
    p
}

/// `outer_sampled`: per axis, the double integrator e'' = u with the command
/// u = -kp e - kd v + a held over h is x+ = M x + G a, M and G against the ODE integrated
/// over the sample (RK4 in 4 steps: exact for a constant u up to rounding).
#[test]
fn outer_sampled_is_the_held_command_double_integrator_over_one_sample() {
    let mut rng = SplitMix64::new(621);
    for k in 0..300 {
        let (kp, kd) = (rng.range(0.05, 8.0), rng.range(0.05, 8.0));
        let h = 10f64.powf(rng.range(-4.0, -1.0));
        let (m, g) = noise::outer_sampled(kp, kd, h);
        let flown = |e: f64, v: f64, a: f64| {
            let u = -kp * e - kd * v + a;
            let f = |x: Vector2<f64>| Vector2::new(x.y, u);
            let mut x = Vector2::new(e, v);
            let dt = h / 4.0;
            for _ in 0..4 {
                let k1 = f(x);
                let k2 = f(x + 0.5 * dt * k1);
                let k3 = f(x + 0.5 * dt * k2);
                let k4 = f(x + dt * k3);
                x += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            }
            x
        };
        let (e, v, a) = (rng.normal(), rng.normal(), rng.normal());
        for (e, v, a) in [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (e, v, a)] {
            let want = flown(e, v, a);
            let got = m * Vector2::new(e, v) + g * a;
            assert!(
                (got - want).norm() <= 1e-13 * (want.norm() + 1.0),
                "{k}: kp {kp} kd {kd} h {h}, (e, v, a) = ({e}, {v}, {a}): {got} vs the ODE's {want}"
            );
        }
    }
}

/// A random 2x2 with spectral radius `rho`.
fn with_radius(rng: &mut SplitMix64, rho: f64) -> Matrix2<f64> {
    let m = Matrix2::new(rng.normal(), rng.normal(), rng.normal(), rng.normal());
    let r = m
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    m * (rho / r)
}

/// `stationary_covariance`: S = M S M^T + q g g^T (residual to 1e-13 of |S|), symmetric
/// positive semidefinite, for Schur-stable M (random ones up to spectral radius 0.999 and
/// the sampled outer loop), q over eight decades; the sum of the series
/// sum_j M^j q g g^T M^jT for the faster ones; rank one along an invariant direction
/// (g an eigenvector, eigenvalue mu: S = q g g^T / (1 - mu^2), singular but returned);
/// None for M with spectral radius > 1 (no stationary covariance).
#[test]
fn stationary_covariance_solves_the_discrete_lyapunov_equation() {
    let mut rng = SplitMix64::new(622);
    for k in 0..400 {
        let rho = if k % 2 == 0 {
            rng.range(0.0, 0.9)
        } else {
            rng.range(0.9, 0.999)
        };
        let m = if k % 4 == 3 {
            let h = 10f64.powf(rng.range(-3.0, -1.0));
            noise::outer_sampled(rng.range(0.3, 5.0), rng.range(0.3, 5.0), h).0
        } else {
            with_radius(&mut rng, rho)
        };
        let g = Vector2::new(rng.normal(), rng.normal());
        let q = 10f64.powf(rng.range(-4.0, 4.0));
        let s = noise::stationary_covariance(&m, &g, q)
            .unwrap_or_else(|| panic!("{k}: None for a stable M = {m}"));
        assert_eq!(s[(0, 1)], s[(1, 0)]);
        let residual = s - m * s * m.transpose() - q * g * g.transpose();
        assert!(
            residual.norm() <= 1e-13 * s.norm(),
            "{k}: residual {residual} for S = {s}"
        );
        assert!(sym_eigs(&s).0 >= -1e-12 * s.norm(), "{k}: S = {s}");
        if k % 2 == 0 && k % 4 != 3 {
            let (mut sum, mut x) = (Matrix2::zeros(), q * g * g.transpose());
            for _ in 0..2000 {
                sum += x;
                x = m * x * m.transpose();
            }
            assert!((sum - s).norm() <= 1e-11 * s.norm(), "{k}: {s} vs {sum}");
        }
    }
    let mut rank_one = 0;
    while rank_one < 200 {
        // g = (1, 1) an eigenvector of M (M g = mu g), the other eigenvalue
        // nu = mu - b - c stable too
        let (mu, b, c) = (
            rng.range(-0.99, 0.99),
            rng.range(-0.5, 0.5),
            rng.range(-0.5, 0.5),
        );
        if (mu - b - c).abs() >= 0.99 {
            continue;
        }
        rank_one += 1;
        let m = Matrix2::new(mu - b, b, c, mu - c);
        let g = Vector2::new(1.0, 1.0) * rng.range(0.1, 10.0);
        let q = 10f64.powf(rng.range(-3.0, 3.0));
        let want = q / (1.0 - mu * mu) * g * g.transpose();
        let s = noise::stationary_covariance(&m, &g, q)
            .unwrap_or_else(|| panic!("M = {m}: None for the rank-one covariance {want}"));
        assert!(
            (s - want).norm() <= 1e-9 * want.norm(),
            "M = {m}: {s} vs {want}"
        );
        let det = s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(0, 1)];
        assert!(
            det.abs() <= 1e-12 * s.norm_squared(),
            "M = {m}: S = {s} singular"
        );
    }
    let mut unstable = [0; 3];
    for k in 0..600 {
        let rho = rng.range(1.001, 3.0);
        let m = with_radius(&mut rng, rho);
        let g = Vector2::new(rng.normal(), rng.normal());
        let q = 10f64.powf(rng.range(-4.0, 4.0));
        let s = noise::stationary_covariance(&m, &g, q);
        assert!(s.is_none(), "{k}: M = {m} (not Schur stable) has {s:?}");
        // one eigenvalue outside the unit circle (an indefinite solution) or both (a
        // negative definite one): both kinds sampled
        let e = m.complex_eigenvalues();
        unstable[usize::from(e[0].norm() > 1.0) + usize::from(e[1].norm() > 1.0)] += 1;
    }
    assert!(unstable[1] > 100 && unstable[2] > 100, "{unstable:?}");
}

/// `impulse_l1`: sum_j |M^j G|_P, the l1 norm of the impulse response in the P-norm,
/// against the sum taken to convergence in the test, for the sampled outer loop (and P
/// scaled over six decades, so that the sum's stopping rule is relative); infinite when
/// M is not Schur stable.
#[test]
fn impulse_l1_is_the_sum_of_the_impulse_responses_p_norms() {
    let mut rng = SplitMix64::new(623);
    for k in 0..60 {
        let h = 10f64.powf(rng.range(-2.3, -1.0));
        let (m, g) = noise::outer_sampled(rng.range(0.3, 5.0), rng.range(0.5, 5.0), h);
        let p = random_pd(&mut rng) * 10f64.powf(rng.range(-4.0, 2.0));
        let (mut x, mut want) = (g, 0.0);
        for _ in 0..200_000 {
            want += x.dot(&(p * x)).sqrt();
            x = m * x;
        }
        let got = noise::impulse_l1(&m, &g, &p);
        assert!(
            (got - want).abs() <= 1e-10 * want,
            "{k}: h {h}: {got} vs the sum {want} ({:e})",
            got / want - 1.0
        );
    }
    for m in [
        Matrix2::new(1.01, 0.1, 0.0, 0.5),
        Matrix2::new(-1.5, 0.1, 0.0, 0.5),
    ] {
        let l1 = noise::impulse_l1(&m, &Vector2::new(1.0, 1.0), &Matrix2::identity());
        assert_eq!(l1, f64::INFINITY, "{m}");
    }
}

/// The disturbance observer's recursions (`observer`: z integrated exactly with (v, a_m)
/// held, d^ = z + L v, d^_f the output filter b_f d^_f + (1 - b_f) d^), their d^_f's
/// responses to a unit impulse of the velocity noise (at d^ and at z's next step) and of
/// the modelled acceleration's error (at z's next step).
fn observer_impulse_responses(l: f64, h: f64) -> (Vec<f64>, Vec<f64>) {
    let (b, b_f) = ((-l * h).exp(), (-OBSERVER_FILTER_RATIO * l * h).exp());
    let run = |z1: f64, raw0: f64| {
        let mut est = (1.0 - b_f) * raw0;
        let mut out = vec![est];
        let mut z = z1;
        while out.len() < 5_000_000 {
            est = b_f * est + (1.0 - b_f) * z; // d^ = z once the impulse has passed
            z *= b;
            out.push(est);
            if est.abs() < 1e-19 && z.abs() < 1e-19 {
                break;
            }
        }
        out
    };
    (run(-(1.0 - b) * l, l), run(-(1.0 - b), 0.0))
}

/// `estimate_std`: the std of d^_f under white velocity noise n_v and a white error n_a
/// = (T_max / m) n_q of the modelled acceleration is sqrt(sigma_v^2 sum h_v^2 +
/// sigma_a^2 sum h_a^2), h_v, h_a the observer's impulse responses; 0 without the
/// observer.
#[test]
fn estimate_std_is_the_observers_fed_forward_noise() {
    let mut rng = SplitMix64::new(624);
    let mut on = 0;
    for k in 0..200 {
        let p = noisy_params(&mut rng);
        let got = noise::estimate_std(&p);
        let l = p.erg.observer_bandwidth;
        if l == 0.0 {
            assert_eq!(got, 0.0, "{k}: no observer, no estimate noise");
            continue;
        }
        on += 1;
        let (hv, ha) = observer_impulse_responses(l, p.erg.erg_step);
        let n = &p.noise;
        let sigma_a = p.limits.t_max / p.vehicle.m * n.sigma_attitude;
        let sum2 = |x: &[f64]| x.iter().map(|y| y * y).sum::<f64>();
        let want = (n.sigma_v.powi(2) * sum2(&hv) + sigma_a.powi(2) * sum2(&ha)).sqrt();
        assert!(
            (got - want).abs() <= 1e-9 * want,
            "{k}: L {l} h {}: {got} vs {want}",
            p.erg.erg_step
        );
    }
    assert!(on > 50);
}

/// `command_noise`: u / m of eq. 10 carries kp n_p + kd n_v (independent per axis: std
/// sqrt((kp sigma_p)^2 + (kd sigma_v)^2)) plus d^_f's noise (correlated with n_v: added
/// by the triangle inequality), at the quantile k; zero without noise.
#[test]
fn command_noise_is_the_quantile_of_the_commands_acceleration_noise() {
    let mut rng = SplitMix64::new(625);
    for k in 0..200 {
        let p = noisy_params(&mut rng);
        let (n, g) = (&p.noise, &p.gains);
        let white =
            (g.kp * g.kp * n.sigma_p * n.sigma_p + g.kd * g.kd * n.sigma_v * n.sigma_v).sqrt();
        let want = NOISE_QUANTILE * (white + noise::estimate_std(&p));
        let got = noise::command_noise(&p);
        assert!((got - want).abs() <= 1e-14 * want, "{k}: {got} vs {want}");
    }
    assert_eq!(noise::command_noise(&Params::paper()), 0.0);
}

/// `torque_reserve`: |tau(x_meas) - tau(x)| <= hp k sigma_att / 2 + hd k sigma_omega
/// (eq. 14: |q~_I' - q~_I| <= |n_q| / 2), and the worst case reaches it: at zero error,
/// an attitude noise of angle k sigma_att and a rate noise of norm k sigma_omega about
/// one axis change tau by hp sin(k sigma_att / 2) + hd k sigma_omega.
#[test]
fn the_torque_reserve_is_the_worst_noise_torque() {
    let mut rng = SplitMix64::new(626);
    for k in 0..200 {
        let p = noisy_params(&mut rng);
        let got = noise::torque_reserve(&p);
        let (n, g) = (&p.noise, &p.gains);
        let (angle, rate) = (
            NOISE_QUANTILE * n.sigma_attitude,
            NOISE_QUANTILE * n.sigma_omega,
        );
        let axis = Vector3::from(rng.unit3());
        let q_c = UnitQuaternion::from_scaled_axis(Vector3::from(rng.unit3()) * rng.uniform());
        let q_meas = q_c * UnitQuaternion::from_scaled_axis(axis * angle);
        let tau = attitude_pd(g, &attitude_error(&q_c, &q_c), &Vector3::zeros());
        let tau_meas = attitude_pd(g, &attitude_error(&q_c, &q_meas), &(axis * rate));
        let worst = (tau_meas - tau).norm();
        let want = g.hp * angle / 2.0 + g.hd * rate;
        assert!((got - want).abs() <= 1e-14 * want, "{k}: {got} vs {want}");
        // reached up to sin(x) >= x - x^3 / 6
        assert!(
            worst <= got * (1.0 + 1e-12) && worst >= got - g.hp * angle.powi(3) / 48.0 - 1e-12,
            "{k}: the worst case's {worst} vs the reserve {got}"
        );
    }
    assert_eq!(noise::torque_reserve(&Params::paper()), 0.0);
}

/// `commanded_attitude_jitter`: the largest angle between a thrust u of norm T and
/// u + m a_n, |a_n| <= command_noise, is asin(m |a_n| / T) (the sum tangent to the
/// circle it can reach), pi / 2 once m |a_n| >= T (the noise can reverse it); sampled
/// over the circle's directions.
#[test]
fn the_commanded_attitude_jitter_is_the_largest_turn_of_the_thrust() {
    let mut rng = SplitMix64::new(627);
    for k in 0..100 {
        let p = noisy_params(&mut rng);
        let e = p.vehicle.m * noise::command_noise(&p);
        if e == 0.0 {
            continue;
        }
        // thrusts from just above the noise's m |a_n| to 50 times it
        for t in [e * rng.range(1.0 / 0.999, 50.0), e * 1.0001] {
            let got = noise::commanded_attitude_jitter(&p, t);
            let worst = (0..3600)
                .map(|i| {
                    let phi = std::f64::consts::PI * i as f64 / 3600.0;
                    let (x, y) = (t + e * phi.cos(), e * phi.sin());
                    y.atan2(x)
                })
                .fold(0.0, f64::max);
            assert!(
                worst <= got * (1.0 + 1e-12) && worst >= got * (1.0 - 1e-4),
                "{k}: T {t}, m |a_n| {e}: largest turn {worst} vs {got}"
            );
        }
        for t in [e, 0.5 * e, 1e-3 * e, 0.0] {
            assert_eq!(
                noise::commanded_attitude_jitter(&p, t),
                std::f64::consts::FRAC_PI_2,
                "{k}: T = {t} <= m |a_n| = {e}"
            );
        }
    }
}

/// The P-norm bound of the outer loop's noise (module docs of `design::noise`): the
/// measurement error |(n_p, n_v)|_P <= sqrt(lambda_max(P)) k sqrt(sigma_p^2 + sigma_v^2),
/// the white deviation k sqrt(3 tr(P S)) (E|delta|_P^2 = 3 tr(P S), S per axis), and
/// with the observer d^_f's colored part k sqrt(3) l1 std(d^_f).
fn p_norm_bound(p: &Params, pm: &Matrix2<f64>, cov: &Matrix2<f64>, l1: f64) -> f64 {
    let (n, k) = (&p.noise, NOISE_QUANTILE);
    let measured = sym_eigs(pm).1.sqrt() * k * (n.sigma_p.powi(2) + n.sigma_v.powi(2)).sqrt();
    let deviation = k * (3.0 * (pm * cov).trace()).sqrt();
    let colored = k * 3f64.sqrt() * l1 * noise::estimate_std(p);
    measured + deviation + colored
}

/// `reserve` (SPEC section 15, `design::noise` module docs), for random gains, noise,
/// observer, vehicle and Lyapunov matrices: walls by sqrt(c_W^T P_W^-1 c_W) times the
/// P_W-norm bound; T_max by m sqrt(c_T^T P_T^-1 c_T) times the P_T-norm bound plus
/// m k std(d^_f); tau_max by the torque reserve plus hp 2 sin(delta_C / 4); Delta-alpha
/// by k sigma_att + delta_C; not yet applied. Zero noise reserves nothing; more noise
/// (every sigma doubled) reserves more in every row it enters.
#[test]
fn the_reserves_are_the_documented_bounds_and_grow_with_the_noise() {
    let mut rng = SplitMix64::new(628);
    for k in 0..200 {
        let p = noisy_params(&mut rng);
        let (p_w, p_t) = (random_pd(&mut rng), random_pd(&mut rng));
        let (cw, ct) = (rng.range(0.1, 2.0), rng.range(0.1, 2.0));
        // mostly a thrust that the noise turns by less than 90 deg
        let thrust_min = if k % 4 == 0 {
            p.vehicle.m * p.vehicle.g * rng.range(0.3, 1.5)
        } else {
            p.vehicle.m * noise::command_noise(&p) * rng.range(1.05, 20.0)
        };
        let r = noise::reserve(&p, &p_w, cw, &p_t, ct, thrust_min);
        if p.noise.is_zero() {
            assert_eq!(r, noise::NoiseReserve::default(), "{k}");
            continue;
        }
        let (n, g, kq, m) = (&p.noise, &p.gains, NOISE_QUANTILE, p.vehicle.m);
        let sigma_a2 = (g.kp * n.sigma_p).powi(2) + (g.kd * n.sigma_v).powi(2);
        let (ms, gs) = noise::outer_sampled(g.kp, g.kd, p.erg.erg_step);
        let cov = noise::stationary_covariance(&ms, &gs, sigma_a2).unwrap();
        let l1 = |pm: &Matrix2<f64>| {
            if p.erg.observer_bandwidth > 0.0 {
                noise::impulse_l1(&ms, &gs, pm)
            } else {
                0.0
            }
        };
        let jitter = noise::commanded_attitude_jitter(&p, thrust_min);
        let std_d = noise::estimate_std(&p);
        let want = noise::NoiseReserve {
            thrust: m * ct.sqrt() * p_norm_bound(&p, &p_t, &cov, l1(&p_t)) + m * kq * std_d,
            torque: noise::torque_reserve(&p) + g.hp * 2.0 * (jitter / 4.0).sin(),
            alpha: kq * n.sigma_attitude + jitter,
            position: cw.sqrt() * p_norm_bound(&p, &p_w, &cov, l1(&p_w)),
            commanded_attitude: jitter,
            applied: false,
        };
        let (a, b) = (r.to_array(), want.to_array());
        for i in 0..noise::NoiseReserve::WORDS {
            assert!(
                (a[i] - b[i]).abs() <= 1e-13 * b[i].abs(),
                "{k}: word {i}: {r:?} vs {want:?}"
            );
        }
        // more noise, more reserve
        let mut more = p.clone();
        more.noise.sigma_p *= 2.0;
        more.noise.sigma_v *= 2.0;
        more.noise.sigma_attitude *= 2.0;
        more.noise.sigma_omega *= 2.0;
        let r2 = noise::reserve(&more, &p_w, cw, &p_t, ct, thrust_min);
        let (a2, a) = (r2.to_array(), r.to_array());
        assert!(
            (0..5).all(|i| a2[i] >= a[i]) && (0..5).any(|i| a2[i] > a[i]),
            "{k}: {r2:?} with twice the noise of {r:?}"
        );
    }
    let p = Params::paper();
    assert!(p.noise.is_zero());
    let id = Matrix2::identity();
    assert_eq!(
        noise::reserve(&p, &id, 1.0, &id, 1.0, 10.0),
        noise::NoiseReserve::default()
    );
}

/// `NoiseReserve::to_array` / `from_array` round trip exactly (the flag too), and
/// `in_force` is the reserve when applied, nothing otherwise.
#[test]
fn a_noise_reserve_round_trips_and_is_in_force_only_when_applied() {
    let mut rng = SplitMix64::new(629);
    for k in 0..50 {
        let r = noise::NoiseReserve {
            commanded_attitude: rng.range(0.0, 1.5),
            applied: k % 2 == 0,
            thrust: rng.range(0.0, 10.0),
            torque: rng.range(0.0, 0.2),
            alpha: rng.range(0.0, 0.5),
            position: rng.range(0.0, 2.0),
        };
        let a = r.to_array();
        assert_eq!(a.len(), noise::NoiseReserve::WORDS);
        assert_eq!(noise::NoiseReserve::from_array(&a), r, "{k}");
        if r.applied {
            assert_eq!(r.in_force(), r);
        } else {
            assert_eq!(r.in_force(), noise::NoiseReserve::default());
        }
    }
}
