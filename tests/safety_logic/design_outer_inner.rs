//! The offline design's outer- and inner-loop equations (`design::outer`,
//! `design::inner`) and the design's own bookkeeping (`design::mod`: the chi table,
//! the theory report, Theorem 2's refusal, the enforced Delta-alpha), each tested by the
//! property the equation promises, derived here independently (E1's operator norm from
//! the rotation's parts, the admissible set from eigenvalues, chi_Out as a maximum over
//! the ISS set, eta_bar from the inequality of Q_In-bar, the torque rate from the
//! integrated closed loop, ...), on seeded random gains, inertias and angles over the
//! range `Params::validated` accepts, not only the paper's.

use nalgebra::{Matrix2, Matrix3, Quaternion, Rotation3, SymmetricEigen, Unit, Vector2, Vector3};
use uav_erg::control::{attitude_pd, v_in, v_out};
use uav_erg::design::data::DesignData;
use uav_erg::design::inner::{
    choose_eta, eig_extremes, eta_bar, eta_bar_paper, gamma_tau, mu_j, phi_in, phi_in_gain,
    torque_norm_rate, BoundaryPoint,
};
use uav_erg::design::outer::{
    best_epsilon, chi_out, d_bound, d_paper, dalpha_max, eq19_paper_bound, p_out, q_out,
    q_out_paper,
};
use uav_erg::design::Design;
use uav_erg::error::ParamError;
use uav_erg::params::{Gains, Params, Sphere};
use uav_erg::rng::SplitMix64;

use std::f64::consts::{FRAC_PI_2, PI};

/// Log-uniform in [lo, hi).
fn log_range(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    lo * (hi / lo).powf(rng.uniform())
}

/// Outer-loop gains kp, kd (log-uniform over two decades around the paper's) and an
/// epsilon in (0, 1).
fn random_outer(rng: &mut SplitMix64) -> (f64, f64, f64) {
    (
        log_range(rng, 0.1, 10.0),
        log_range(rng, 0.1, 10.0),
        rng.range(0.01, 0.99),
    )
}

fn unit(rng: &mut SplitMix64) -> Vector3<f64> {
    Vector3::from(rng.unit3())
}

/// The rotation matrix by angle a about the unit axis n.
fn rotation_about(n: &Vector3<f64>, a: f64) -> Matrix3<f64> {
    Rotation3::from_axis_angle(&Unit::new_normalize(*n), a).into_inner()
}

fn largest_singular_value(m: &Matrix3<f64>) -> f64 {
    m.svd(false, false).singular_values.max()
}

fn smallest_eigenvalue(q: &Matrix2<f64>) -> f64 {
    SymmetricEigen::new(*q).eigenvalues.min()
}

/// Eq. 19 (E1) by eigenvalues: cos a > eps and Q_Out(a) positive definite.
fn admissible(kp: f64, kd: f64, eps: f64, a: f64) -> bool {
    a.cos() > eps && smallest_eigenvalue(&q_out(kp, kd, eps, a)) > 0.0
}

/// E1: Q_Out(a)'s off-diagonal is minus half the operator norm of
/// Q21 = (kp + eps kd^2) sym(R - I) + (kp - eps kd^2) skew(R - I), R a rotation by a
/// about any axis n (sym(R - I) = (cos a - 1)(I - n n^T), skew(R - I) = sin a \[n\]x);
/// the diagonal is [eps kp kd cos a, kd (cos a - eps)] (the smallest eigenvalue of
/// R + R^T being 2 cos a). Q21 is built here from R's parts and its norm is the largest
/// singular value, for random axes, angles in [0, pi] and gains.
#[test]
fn q_out_is_e1s_matrix_with_the_operator_norm_of_the_rotations_coupling() {
    let mut rng = SplitMix64::new(0xE1_0001);
    for k in 0..3000 {
        let (kp, kd, eps) = random_outer(&mut rng);
        let a = if k % 10 == 0 {
            rng.range(0.0, 1e-3)
        } else {
            rng.range(0.0, PI)
        };
        let r = rotation_about(&unit(&mut rng), a);
        let sym = 0.5 * (r + r.transpose()) - Matrix3::identity();
        let skew = 0.5 * (r - r.transpose());
        let (k1, k2) = (kp + eps * kd * kd, kp - eps * kd * kd);
        let s = largest_singular_value(&(k1 * sym + k2 * skew));
        let want = Matrix2::new(
            eps * kp * kd * a.cos(),
            -0.5 * s,
            -0.5 * s,
            kd * (a.cos() - eps),
        );
        let got = q_out(kp, kd, eps, a);
        let tol = 1e-12 * (1.0 + k1 + k2.abs() + kp * kd + kd);
        assert!(
            (got - want).abs().max() <= tol,
            "{k}: kp {kp} kd {kd} eps {eps} a {a}: {got} vs {want}"
        );
        // as printed (eq. 27): the skew part dropped, the off-diagonal minus half the
        // norm of (kp + eps kd^2) sym(R - I)
        let s_sym = largest_singular_value(&(k1 * sym));
        let want_paper = Matrix2::new(want[(0, 0)], -0.5 * s_sym, -0.5 * s_sym, want[(1, 1)]);
        let got_paper = q_out_paper(kp, kd, eps, a);
        assert!(
            (got_paper - want_paper).abs().max() <= tol,
            "{k}: kp {kp} kd {kd} eps {eps} a {a}: {got_paper} vs {want_paper}"
        );
    }
}

/// E1: d(a) = max over rotations R by a of g |(I - R) e3|, reached for an axis
/// perpendicular to e3; eq. 22 as printed, (1 - cos a) g, is the largest vertical
/// component g e3^T (I - R) e3 instead. Random axes never exceed them, horizontal axes
/// reach them.
#[test]
fn d_is_the_largest_tilt_of_gravity_over_rotations_by_the_angle() {
    let mut rng = SplitMix64::new(0xE1_0002);
    let e3 = Vector3::z();
    for k in 0..2000 {
        let g = log_range(&mut rng, 0.1, 100.0);
        let a = rng.range(0.0, PI);
        let (d, dp) = (d_bound(g, a), d_paper(g, a));
        for _ in 0..8 {
            let lost = (Matrix3::identity() - rotation_about(&unit(&mut rng), a)) * e3;
            assert!(
                g * lost.norm() <= d * (1.0 + 1e-12) + 1e-300,
                "{k}: g {g} a {a}"
            );
            assert!(
                g * lost.z <= dp * (1.0 + 1e-12) + 1e-15 * g,
                "{k}: g {g} a {a}"
            );
        }
        let t = rng.range(0.0, 2.0 * PI);
        let n = Vector3::new(t.cos(), t.sin(), 0.0);
        let lost = (Matrix3::identity() - rotation_about(&n, a)) * e3;
        assert!(
            (g * lost.norm() - d).abs() <= 1e-12 * g,
            "{k}: g {g} a {a}: {} vs d {d}",
            g * lost.norm()
        );
        assert!(
            (g * lost.z - dp).abs() <= 1e-12 * g,
            "{k}: g {g} a {a}: {} vs d_paper {dp}",
            g * lost.z
        );
    }
}

/// Eq. 11: V_Out = 1/2 z^T P_Out z in z = (|p - w|, |p'|) when the velocity is along
/// the position error (and an upper bound otherwise, by Cauchy-Schwarz).
#[test]
fn p_out_is_v_outs_matrix_in_the_norms() {
    let mut rng = SplitMix64::new(0xE1_0003);
    for k in 0..2000 {
        let (kp, kd, eps) = random_outer(&mut rng);
        let gains = Gains {
            kp,
            kd,
            hp: 1.0,
            hd: 1.0,
        };
        let p = p_out(kp, kd, eps);
        let n = unit(&mut rng);
        let (re, rv) = (rng.range(0.0, 20.0), rng.range(0.0, 10.0));
        let z = Vector2::new(re, rv);
        let want = 0.5 * z.dot(&(p * z));
        let got = v_out(&gains, eps, &(re * n), &(rv * n));
        assert!((got - want).abs() <= 1e-12 * want, "{k}: {got} vs {want}");
        let v_any = unit(&mut rng) * rv;
        assert!(v_out(&gains, eps, &(re * n), &v_any) <= want * (1.0 + 1e-12));
    }
}

/// SPEC 4.2 / eq. 19 (E1): dalpha_max is the first a where Q_Out(a) stops being
/// positive definite (eigenvalues) or cos a <= eps: every a below it is admissible, the
/// point 1e-9 rad above is not (it returns pi/2 only if all of [0, pi/2) is).
#[test]
fn dalpha_max_is_the_end_of_the_admissible_interval() {
    let mut rng = SplitMix64::new(0xE1_0004);
    let mut ends = 0;
    for k in 0..300 {
        let (kp, kd, eps) = random_outer(&mut rng);
        let m = dalpha_max(kp, kd, eps);
        assert!(m > 0.0 && m <= FRAC_PI_2, "{k}: {m}");
        for i in 0..100 {
            let a = (m - 1e-11) * i as f64 / 99.0;
            assert!(
                admissible(kp, kd, eps, a),
                "{k}: kp {kp} kd {kd} eps {eps}: {a} below dalpha_max {m} is not admissible"
            );
        }
        if m < FRAC_PI_2 {
            assert!(
                !admissible(kp, kd, eps, m + 1e-9),
                "{k}: kp {kp} kd {kd} eps {eps}: dalpha_max {m} + 1e-9 is admissible"
            );
        } else {
            ends += 1;
        }
    }
    assert_eq!(ends, 0, "cos a > eps > 0 fails before pi/2");
}

/// Appendix B: best_epsilon maximizes dalpha_max over epsilon in (0, 1): no epsilon of
/// an independent fine grid (and a finer one around its best) gives a larger one, and
/// the returned Delta-alpha max is dalpha_max of the returned epsilon.
#[test]
fn best_epsilon_maximizes_the_admissible_delta_alpha() {
    let mut rng = SplitMix64::new(0xE1_0005);
    let mut cases = vec![(1.0966, 1.4661)];
    for _ in 0..2 {
        let (kp, kd, _) = random_outer(&mut rng);
        cases.push((kp, kd));
    }
    for (kp, kd) in cases {
        let (eps, m) = best_epsilon(kp, kd);
        assert!(eps > 0.0 && eps < 1.0, "kp {kp} kd {kd}: eps {eps}");
        assert_eq!(m, dalpha_max(kp, kd, eps), "kp {kp} kd {kd}");
        let n = 201;
        let (mut best_e, mut best) = (0.0, 0.0);
        for i in 0..n {
            let e = (i as f64 + 0.5) / n as f64;
            let v = dalpha_max(kp, kd, e);
            if v > best {
                (best_e, best) = (e, v);
            }
        }
        for i in 0..=100 {
            let e = best_e + (i as f64 - 50.0) / (50.0 * n as f64);
            let v = dalpha_max(kp, kd, e);
            assert!(
                v <= m + 1e-11,
                "kp {kp} kd {kd}: eps {e} gives {v} > {m} of best_epsilon's {eps}"
            );
            best = best.max(v);
        }
        assert!(
            best > m - 1e-6,
            "kp {kp} kd {kd}: the grid's best {best}, best_epsilon's {m}"
        );
    }
}

/// best_epsilon over the whole range the validator accepts (kp, kd > 0: here 1e-3..1e3,
/// log-uniform): no epsilon of an independent log-spaced grid over [1e-14, 0.999] (and
/// a finer one around its best) gives a larger Delta-alpha max. A third of these
/// designs (kd^2 >> kp) have their best epsilon below 0.005, where a linear grid over
/// (0, 1) does not look (kp 0.2, kd 33: 60 deg at 2e-4 against 22 deg at 0.005).
#[test]
fn best_epsilon_maximizes_the_admissible_delta_alpha_for_any_gains() {
    let mut rng = SplitMix64::new(0xE1_0015);
    let mut small = 0;
    for k in 0..40 {
        let (kp, kd) = (
            log_range(&mut rng, 1e-3, 1e3),
            log_range(&mut rng, 1e-3, 1e3),
        );
        let (eps, m) = best_epsilon(kp, kd);
        assert!(eps > 0.0 && eps < 1.0, "{k}: kp {kp} kd {kd}: eps {eps}");
        assert_eq!(m, dalpha_max(kp, kd, eps), "{k}: kp {kp} kd {kd}");
        let at = |i: f64| 1e-14 * (0.999f64 / 1e-14).powf(i / 199.0);
        let (mut bi, mut best) = (0.0, 0.0);
        let grid: Vec<f64> = (0..200).map(|i| dalpha_max(kp, kd, at(i as f64))).collect();
        for (i, &v) in grid.iter().enumerate() {
            if v > best {
                (bi, best) = (i as f64, v);
            }
        }
        // unimodal (best_epsilon's golden section relies on it): rising to the best
        // point, falling after it, to the scan's bisection tolerance
        for i in 0..199 {
            let (a, b) = (grid[i], grid[i + 1]);
            let rising = (i as f64) < bi;
            assert!(
                if rising {
                    b >= a - 1e-11
                } else {
                    b <= a + 1e-11
                },
                "{k}: kp {kp} kd {kd}: dalpha_max not unimodal at eps {} ({a} -> {b})",
                at(i as f64)
            );
        }
        for j in 0..=40 {
            let e = at(bi + (j as f64 - 20.0) / 20.0);
            let v = dalpha_max(kp, kd, e);
            assert!(
                v <= m + 1e-11,
                "{k}: kp {kp} kd {kd}: eps {e} gives {v} > {m} of best_epsilon's {eps}"
            );
        }
        small += usize::from(eps < 0.005);
    }
    assert!(
        small >= 5,
        "{small} designs with the best epsilon below the grid"
    );
}

/// Eq. 19 as printed (E7's sign): the printed Q_Out (eq. 27) has determinant
/// (-A x^2 + 2 B x - C) / 4 in x = cos a, with A = (kp - eps kd^2)^2,
/// B = kp^2 + 2 eps kp kd^2 (1 - eps) + eps^2 kd^4, C = (kp + eps kd^2)^2; it is
/// positive at x = 1 (eps kp kd^2 (1 - eps)), so the restriction is
/// cos(Delta-alpha) > the smaller root (B - sqrt(B^2 - A C)) / A. The bound is where the
/// printed Q_Out's determinant vanishes: positive just below, negative just above; no
/// value (None) where A = 0 (eps kd^2 = kp: the determinant is linear in x).
#[test]
fn eq19_as_printed_is_where_the_printed_q_outs_determinant_vanishes() {
    let mut rng = SplitMix64::new(0xE1_0006);
    for k in 0..3000 {
        let (kp, kd, eps) = random_outer(&mut rng);
        let b = eq19_paper_bound(kp, kd, eps)
            .unwrap_or_else(|| panic!("{k}: kp {kp} kd {kd} eps {eps}: no bound"));
        assert!(b > 0.0 && b < PI, "{k}: {b}");
        let det = |a: f64| q_out_paper(kp, kd, eps, a).determinant();
        // the root's rounding grows as B / A (A small: eps kd^2 near kp)
        let a2 = (kp - eps * kd * kd).powi(2);
        let scale = (eps * kp * kd * kd + (kp + eps * kd * kd).powi(2))
            * (1.0 + 1e-3 * (kp + kd * kd).powi(2) / a2);
        assert!(
            det(b).abs() <= 1e-12 * scale,
            "{k}: kp {kp} kd {kd} eps {eps}: det {} at the bound {b}",
            det(b)
        );
        let h = 1e-6 * b.min(PI - b);
        assert!(
            det(b - h) > 0.0,
            "{k}: kp {kp} kd {kd} eps {eps}: det below {b}"
        );
        assert!(
            det(b + h) < 0.0,
            "{k}: kp {kp} kd {kd} eps {eps}: det above {b}"
        );
        // and it holds on [0, b)
        for i in 0..20 {
            assert!(det(b * i as f64 / 20.0) > 0.0, "{k}: {i}");
        }
    }
    // eps kd^2 = kp exactly (all three values exact in binary): no bound
    assert_eq!(eq19_paper_bound(1.0, 2.0, 0.25), None);
    assert_eq!(eq19_paper_bound(0.5, 2.0, 0.125), None);
}

/// The largest V_Out over the ISS set of eq. 21 by rays: along the unit direction u of
/// the quarter plane the set z^T Q z <= d b^T z is the segment up to
/// r(u) = d b^T u / u^T Q u, and V_Out is 1/2 r^2 u^T P u there; a 2001-ray scan of
/// [0, pi/2] (axes included), then a golden-section search around its best ray.
fn chi_by_rays(kp: f64, kd: f64, eps: f64, g: f64, a: f64) -> (f64, f64) {
    let (q, p, d) = (q_out(kp, kd, eps, a), p_out(kp, kd, eps), d_bound(g, a));
    let b = Vector2::new(eps * kd, 1.0);
    let v = |t: f64| {
        let t = t.clamp(0.0, FRAC_PI_2);
        let u = Vector2::new(t.cos(), t.sin());
        let r = d * b.dot(&u) / u.dot(&(q * u));
        0.5 * r * r * u.dot(&(p * u))
    };
    let n = 2000;
    let dt = FRAC_PI_2 / n as f64;
    let (mut bt, mut bv) = (0.0, f64::NEG_INFINITY);
    for i in 0..=n {
        let t = i as f64 * dt;
        if v(t) > bv {
            (bt, bv) = (t, v(t));
        }
    }
    let (mut lo, mut hi) = ((bt - dt).max(0.0), (bt + dt).min(FRAC_PI_2));
    for _ in 0..100 {
        let (x1, x2) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
        if v(x1) >= v(x2) {
            hi = x2;
        } else {
            lo = x1;
        }
    }
    let tm = 0.5 * (lo + hi);
    (bv.max(v(tm)), if bv >= v(tm) { bt } else { tm })
}

/// Eq. 21 (corrected, E1): chi_Out(a) is the largest V_Out = 1/2 z^T P_Out z over the
/// part of the quarter plane z >= 0 where -z^T Q_Out z + d b^T z >= 0,
/// b = (eps kd, 1): no point of the set (rejection-sampled in its bounding box
/// |z| <= d |b| / lambda_min(Q)) exceeds it, and the ray scan attains it to 1e-10;
/// None exactly where Q_Out(a) is not positive definite; 0 at a = 0 (d = 0).
#[test]
fn chi_out_is_the_largest_v_out_over_the_iss_set() {
    let mut rng = SplitMix64::new(0xE1_0007);
    let (mut inside, mut none) = (0, 0);
    for k in 0..200 {
        let (kp, kd, eps) = random_outer(&mut rng);
        let g = log_range(&mut rng, 1.0, 30.0);
        assert_eq!(chi_out(kp, kd, eps, g, 0.0), Some(0.0), "{k}");
        let a = if k % 4 == 0 {
            rng.range(0.0, FRAC_PI_2)
        } else {
            rng.range(0.0, dalpha_max(kp, kd, eps))
        };
        let q = q_out(kp, kd, eps, a);
        let lmin = smallest_eigenvalue(&q);
        if lmin.abs() < 1e-9 * q.abs().max() {
            continue;
        }
        let chi = chi_out(kp, kd, eps, g, a);
        if lmin < 0.0 {
            assert_eq!(chi, None, "{k}: Q_Out not positive definite");
            none += 1;
            continue;
        }
        let chi = chi.unwrap_or_else(|| panic!("{k}: Q_Out {q} positive definite"));
        let (want, t) = chi_by_rays(kp, kd, eps, g, a);
        assert!(
            (chi - want).abs() <= 1e-10 * want,
            "{k}: kp {kp} kd {kd} eps {eps} g {g} a {a}: chi {chi} vs {want} (ray {t})"
        );
        // never on an axis: dV/dt > 0 at t = 0 and < 0 at t = pi/2 (b > 0, P_12 > 0,
        // Q_12 < 0), so the axis crossings never decide
        assert!(
            t > 0.0 && t < FRAC_PI_2,
            "{k}: the largest ray {t} on an axis"
        );
        inside += 1;
        // rejection sampling of the set
        let (p, d, b) = (
            p_out(kp, kd, eps),
            d_bound(g, a),
            Vector2::new(eps * kd, 1.0),
        );
        let r = d * b.norm() / lmin;
        // (bounded: a set the box misses fails here rather than hangs)
        let (mut n, mut tries) = (0, 0);
        while n < 100 {
            tries += 1;
            assert!(
                tries <= 1_000_000,
                "{k}: {n} points of the set in {tries} tries"
            );
            let z = Vector2::new(rng.range(0.0, r), rng.range(0.0, r));
            if z.dot(&(q * z)) <= d * b.dot(&z) {
                n += 1;
                let v = 0.5 * z.dot(&(p * z));
                assert!(v <= chi * (1.0 + 1e-9), "{k}: V_Out {v} at {z} > chi {chi}");
            }
        }
    }
    assert!(inside > 120 && none > 20, "{inside} {none}");
}

/// chi_Out over the whole range the validator accepts: gains 1e-3..1e3 (log-uniform),
/// epsilon in (1e-4, 0.9999), g 1..30, a in [0, dalpha_max): the ray scan attains it to
/// 1e-10 (the boundary scan's golden section must start from a bracket around its best
/// point; in ~0.2 % of these designs a wrong bracket lands 1e-7 low).
#[test]
fn chi_out_is_the_largest_v_out_over_the_iss_set_for_any_gains() {
    let mut rng = SplitMix64::new(0xE1_0017);
    for k in 0..4000 {
        let (kp, kd) = (
            log_range(&mut rng, 1e-3, 1e3),
            log_range(&mut rng, 1e-3, 1e3),
        );
        let eps = rng.range(1e-4, 0.9999);
        let g = log_range(&mut rng, 1.0, 30.0);
        let a = rng.range(0.0, dalpha_max(kp, kd, eps));
        let chi = chi_out(kp, kd, eps, g, a)
            .unwrap_or_else(|| panic!("{k}: kp {kp} kd {kd} eps {eps} a {a}: admissible"));
        let (want, _) = chi_by_rays(kp, kd, eps, g, a);
        assert!(
            (chi - want).abs() <= 1e-10 * want,
            "{k}: kp {kp} kd {kd} eps {eps} g {g} a {a}: chi {chi} vs {want}"
        );
    }
}

/// A random symmetric positive definite J = R diag(l) R^T (eigenvalues log-uniform over
/// [0.002, 0.2] kg m^2, around the paper's 0.0082-0.0164) and its sorted eigenvalues.
fn random_j(rng: &mut SplitMix64) -> (Matrix3<f64>, [f64; 3]) {
    let mut l = [0.0; 3].map(|_: f64| log_range(rng, 0.002, 0.2));
    if rng.uniform() < 0.1 {
        l[1] = l[0]; // a repeated eigenvalue
    }
    let r = rotation_about(&unit(rng), rng.range(0.0, PI));
    let j = r * Matrix3::from_diagonal(&Vector3::from(l)) * r.transpose();
    let j = 0.5 * (j + j.transpose());
    l.sort_by(f64::total_cmp);
    (j, l)
}

/// Gains over the range of the paper's (kp 1.1, kd 1.5, hp 22.5, hd 3.8) and two
/// decades around it.
fn random_gains(rng: &mut SplitMix64) -> Gains {
    Gains {
        kp: log_range(rng, 0.1, 10.0),
        kd: log_range(rng, 0.1, 10.0),
        hp: log_range(rng, 0.5, 100.0),
        hd: log_range(rng, 0.05, 10.0),
    }
}

/// Prop. 2: eig_extremes are J's smallest and largest eigenvalues and
/// mu(J) = l3 cos atan(dl / l3) + dl sin atan(dl / l3) = sqrt(l3^2 + dl^2),
/// dl = l3 - l1 (cos atan x = 1 / sqrt(1 + x^2), sin atan x = x / sqrt(1 + x^2)), for
/// random J = R diag(l) R^T with known l.
#[test]
fn eig_extremes_and_mu_are_js_eigenvalues_and_the_closed_form() {
    let mut rng = SplitMix64::new(0x1A_0001);
    for k in 0..2000 {
        let (j, l) = if k == 0 {
            let p = Params::paper().vehicle.j;
            (p, [0.0082, 0.0082, 0.0164])
        } else {
            random_j(&mut rng)
        };
        let (l1, l3) = eig_extremes(&j);
        assert!((l1 - l[0]).abs() <= 1e-12 * l[2], "{k}: {l1} vs {l:?}");
        assert!((l3 - l[2]).abs() <= 1e-12 * l[2], "{k}: {l3} vs {l:?}");
        let want = (l[2] * l[2] + (l[2] - l[0]).powi(2)).sqrt();
        let mu = mu_j(&j);
        assert!((mu - want).abs() <= 1e-12 * want, "{k}: mu {mu} vs {want}");
    }
}

/// Prop. 2 with E10: Q_In-bar of eq. 17 is positive definite iff
/// f(eta) = 2 eta hp (hd - eta mu) - (eta hd)^2 > 0, i.e. below the root
/// eta = 2 hp hd / (2 hp mu + hd^2); mu >= l3 makes it the smaller of the two bounds
/// (hd / l3). Just below eta_bar f > 0, just above f < 0; the printed bound
/// hd / (mu + hd / (2 hp)) as printed.
#[test]
fn eta_bar_is_the_root_of_q_in_bars_definiteness() {
    let mut rng = SplitMix64::new(0x1A_0002);
    for k in 0..3000 {
        let g = random_gains(&mut rng);
        let (j, l) = random_j(&mut rng);
        let mu = (l[2] * l[2] + (l[2] - l[0]).powi(2)).sqrt();
        let f = |eta: f64| 2.0 * eta * g.hp * (g.hd - eta * mu) - (eta * g.hd).powi(2);
        let eb = eta_bar(&g, &j);
        assert!(
            eb > 0.0 && eb <= g.hd / l[2],
            "{k}: {eb} vs hd / l3 {}",
            g.hd / l[2]
        );
        assert!(f(eb * (1.0 - 1e-9)) > 0.0, "{k}: {g:?} eta_bar {eb}");
        assert!(f(eb * (1.0 + 1e-9)) < 0.0, "{k}: {g:?} eta_bar {eb}");
        let root = 2.0 * g.hp * g.hd / (2.0 * g.hp * mu + g.hd * g.hd);
        assert!((eb - root).abs() <= 1e-12 * root, "{k}: {eb} vs {root}");
        let printed = g.hd / (mu + g.hd / (2.0 * g.hp));
        let ebp = eta_bar_paper(&g, &j);
        assert!(
            (ebp - printed).abs() <= 1e-12 * printed && ebp <= g.hd / l[2],
            "{k}: {ebp} vs {printed}"
        );
    }
}

/// Eq. 15, 20 (Lemma 5): min over omega and the axis of V_In at a given q~_R is
/// 2 hp (1 - q~_R) + 2 eta (hd - eta l3)(1 - q~_R^2) (omega = -2 eta q~_I, q~_I along
/// l3's eigenvector) >= 2 K (1 - q~_R) for q~_R >= 0, with equality at the half turn
/// q~_R = 0: K = phi_in_gain. choose_eta maximizes K = hp + eta hd - eta^2 l3 over
/// (0, 0.9 eta_bar]: the stationary hd / (2 l3), or 0.9 eta_bar when that is smaller.
#[test]
fn phi_in_gain_is_v_ins_half_turn_minimum_and_choose_eta_maximizes_it() {
    let mut rng = SplitMix64::new(0x1A_0003);
    let (mut stationary, mut capped) = (0, 0);
    for k in 0..1000 {
        let g = random_gains(&mut rng);
        let (j, l) = random_j(&mut rng);
        let eb = eta_bar(&g, &j);
        let eta = choose_eta(&g, &j);
        let kk = |e: f64| g.hp + e * g.hd - e * e * l[2];
        assert!(
            eta > 0.0 && eta <= 0.9 * eb * (1.0 + 1e-15),
            "{k}: {eta} vs eta_bar {eb}"
        );
        for i in 1..=200 {
            let e = 0.9 * eb * i as f64 / 200.0;
            assert!(kk(e) <= kk(eta) * (1.0 + 1e-14), "{k}: K({e}) > K({eta})");
        }
        if (g.hd - 2.0 * eta * l[2]).abs() <= 1e-12 * g.hd {
            stationary += 1;
        } else {
            assert!((eta - 0.9 * eb).abs() <= 1e-15 * eb, "{k}: {eta} vs {eb}");
            capped += 1;
        }
        // K: V_In's minimum at the half turn, and the bound at other angles
        let e_test = rng.range(0.0, eb);
        let k_gain = phi_in_gain(&g, e_test, &j);
        let top = SymmetricEigen::new(j)
            .eigenvectors
            .column(SymmetricEigen::new(j).eigenvalues.imax())
            .into_owned();
        let q = Quaternion::from_parts(0.0, top);
        let v = v_in(&g, e_test, &j, &q, &(-2.0 * e_test * top));
        assert!(
            (v - 2.0 * k_gain).abs() <= 1e-12 * v,
            "{k}: V_In {v} vs 2 K {}",
            2.0 * k_gain
        );
        for _ in 0..20 {
            let ang = rng.range(0.0, PI);
            let q = Quaternion::from_parts((0.5 * ang).cos(), unit(&mut rng) * (0.5 * ang).sin());
            let w = unit(&mut rng) * log_range(&mut rng, 1e-3, 100.0);
            let v = v_in(&g, e_test, &j, &q, &w);
            assert!(
                v >= 2.0 * k_gain * (1.0 - q.w) * (1.0 - 1e-12),
                "{k}: V_In {v} below 2 K (1 - q_R)"
            );
        }
    }
    assert!(stationary > 100 && capped > 100, "{stationary} {capped}");
}

/// Eq. 20: phi_In(V) = 2 acos(1 - V / (2 K)) up to V = 2 K (the half turn), pi
/// beyond (no attitude error exceeds it): 0 at V = 0, non-decreasing,
/// cos(phi_In / 2) = 1 - V / (2 K) below the half turn.
#[test]
fn phi_in_is_eq_20_up_to_the_half_turn() {
    let mut rng = SplitMix64::new(0x1A_0004);
    for k in 0..2000 {
        let kg = log_range(&mut rng, 0.1, 100.0);
        assert_eq!(phi_in(0.0, kg), 0.0);
        assert_eq!(phi_in(2.0 * kg, kg), PI);
        assert_eq!(phi_in(2.0 * kg * rng.range(1.0, 1e3), kg), PI);
        let mut vs: Vec<f64> = (0..20).map(|_| 2.0 * kg * rng.uniform()).collect();
        vs.sort_by(f64::total_cmp);
        let mut last = 0.0;
        for v in vs {
            let phi = phi_in(v, kg);
            assert!(
                (0.0..=PI).contains(&phi) && phi >= last,
                "{k}: {v} {phi} {last}"
            );
            assert!(
                ((0.5 * phi).cos() - (1.0 - v / (2.0 * kg))).abs() <= 1e-14,
                "{k}: phi_In({v}, {kg}) = {phi}"
            );
            last = phi;
        }
    }
}

/// The boundary |tau| = tau_max (eq. 35) parametrized by q~ and the torque's direction:
/// the torque of eq. 14 at BoundaryPoint::new is tau_max u / |u|, q~ is the rotation by
/// min(|rv|, pi) about rv (q~_R >= 0), the identity at rv = 0.
#[test]
fn a_boundary_point_has_the_torque_tau_max_along_u_and_the_attitude_rv() {
    let mut rng = SplitMix64::new(0x1A_0005);
    for k in 0..5000 {
        let g = random_gains(&mut rng);
        let tau_max = log_range(&mut rng, 0.01, 10.0);
        let ang = match k % 10 {
            0 => 0.0,
            1 => rng.range(PI, 10.0),
            _ => rng.range(0.0, PI),
        };
        let rv = unit(&mut rng) * ang;
        let u = unit(&mut rng) * log_range(&mut rng, 1e-3, 1e3);
        let b = BoundaryPoint::new(&g, tau_max, &rv, &u);
        let tau = attitude_pd(&g, &b.q_err, &b.omega);
        let tol = 1e-13 * (tau_max + g.hp);
        assert!(
            (tau - tau_max * u.normalize()).norm() <= tol,
            "{k}: tau {tau} for tau_max {tau_max} along {u}"
        );
        assert!((tau.norm() - tau_max).abs() <= tol, "{k}");
        let q = b.q_err;
        assert!((q.norm() - 1.0).abs() <= 1e-15 && q.w >= 0.0, "{k}: {q:?}");
        if ang == 0.0 {
            assert_eq!(q, Quaternion::identity(), "{k}");
            continue;
        }
        let angle = 2.0 * q.imag().norm().atan2(q.w);
        assert!(
            (angle - ang.min(PI)).abs() <= 1e-12,
            "{k}: {angle} for {rv}"
        );
        let axis = q.imag().normalize();
        assert!(
            (axis - rv / ang).norm() <= 1e-12,
            "{k}: axis {axis} for {rv}"
        );
    }
}

/// The closed inner loop (13)-(14) with q_C constant, for the derivative test:
/// q~' = 1/2 q~ (x) (0, omega), J omega' = tau - omega x J omega, tau of eq. 14.
fn inner_flow(
    g: &Gains,
    j: &Matrix3<f64>,
    j_inv: &Matrix3<f64>,
    q: &Quaternion<f64>,
    w: &Vector3<f64>,
) -> (Quaternion<f64>, Vector3<f64>) {
    let tau = attitude_pd(g, q, w);
    (
        0.5 * q * Quaternion::from_parts(0.0, *w),
        j_inv * (tau - w.cross(&(j * w))),
    )
}

/// The inner loop integrated by one RK4 step of h (h < 0: backwards).
fn inner_rk4(
    g: &Gains,
    j: &Matrix3<f64>,
    j_inv: &Matrix3<f64>,
    q: &Quaternion<f64>,
    w: &Vector3<f64>,
    h: f64,
) -> (Quaternion<f64>, Vector3<f64>) {
    let (k1q, k1w) = inner_flow(g, j, j_inv, q, w);
    let (k2q, k2w) = inner_flow(g, j, j_inv, &(q + k1q * (0.5 * h)), &(w + k1w * (0.5 * h)));
    let (k3q, k3w) = inner_flow(g, j, j_inv, &(q + k2q * (0.5 * h)), &(w + k2w * (0.5 * h)));
    let (k4q, k4w) = inner_flow(g, j, j_inv, &(q + k3q * h), &(w + k3w * h));
    (
        q + (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (h / 6.0),
        w + (k1w + 2.0 * k2w + 2.0 * k3w + k4w) * (h / 6.0),
    )
}

/// E3 / eq. 35: torque_norm_rate is d/dt |tau|^2 / 2 along the closed inner loop: the
/// central difference of |tau|^2 / 2 over the loop integrated (RK4) a tiny step
/// forwards and backwards, for random attitudes (either sign of q_R), rates, J and
/// gains.
#[test]
fn torque_norm_rate_is_the_derivative_of_the_torque_norm_along_the_loop() {
    let mut rng = SplitMix64::new(0x1A_0006);
    for k in 0..3000 {
        let g = random_gains(&mut rng);
        let (j, l) = random_j(&mut rng);
        let j_inv = j.try_inverse().unwrap();
        let ang = rng.range(0.0, 2.0 * PI);
        let q = Quaternion::from_parts((0.5 * ang).cos(), unit(&mut rng) * (0.5 * ang).sin());
        let w = unit(&mut rng) * log_range(&mut rng, 1e-3, 30.0);
        let h = 1e-4
            * (l[0] / g.hd)
                .min(1.0 / (1.0 + w.norm()))
                .min((l[0] / g.hp).sqrt());
        let half_norm2 =
            |(q, w): (Quaternion<f64>, Vector3<f64>)| attitude_pd(&g, &q, &w).norm_squared() * 0.5;
        let tau_at = |(q, w): (Quaternion<f64>, Vector3<f64>)| attitude_pd(&g, &q, &w);
        let fwd = inner_rk4(&g, &j, &j_inv, &q, &w, h);
        let bwd = inner_rk4(&g, &j, &j_inv, &q, &w, -h);
        let fd = (half_norm2(fwd) - half_norm2(bwd)) / (2.0 * h);
        let tau_rate = (tau_at(fwd) - tau_at(bwd)) / (2.0 * h);
        let scale = attitude_pd(&g, &q, &w).norm() * tau_rate.norm();
        let got = torque_norm_rate(&g, &j, &j_inv, &q, &w);
        assert!(
            (got - fd).abs() <= 1e-6 * scale,
            "{k}: rate {got} vs the difference {fd} (scale {scale})"
        );
    }
}

/// V_In and the outward flow at the boundary point (rv, u).
fn boundary_eval(
    g: &Gains,
    eta: f64,
    j: &Matrix3<f64>,
    j_inv: &Matrix3<f64>,
    tau_max: f64,
    rv: &Vector3<f64>,
    u: &Vector3<f64>,
) -> (f64, bool) {
    let b = BoundaryPoint::new(g, tau_max, rv, u);
    let v = v_in(g, eta, j, &b.q_err, &b.omega);
    (v, torque_norm_rate(g, j, j_inv, &b.q_err, &b.omega) >= 0.0)
}

/// A (1+1) evolution strategy over boundary points (rv, u) that keeps to the outward
/// part: a step that lands inward is cut back (bisection on the segment) to the last
/// outward point, so that the search slides along the edge rate = 0 where the
/// constrained minimum lies. Returns the smallest V_In found.
fn outward_search<F>(
    eval: &F,
    start: (f64, Vector3<f64>, Vector3<f64>),
    rng: &mut SplitMix64,
    iters: usize,
) -> f64
where
    F: Fn(&Vector3<f64>, &Vector3<f64>) -> (f64, bool),
{
    let (mut v, mut rv, mut u) = start;
    let mut sigma = 0.1;
    for _ in 0..iters {
        let drv = sigma * Vector3::new(rng.normal(), rng.normal(), rng.normal());
        let du = sigma * Vector3::new(rng.normal(), rng.normal(), rng.normal());
        let at = |t: f64| (rv + t * drv, (u + t * du).normalize());
        let (mut rv1, mut u1) = at(1.0);
        let (mut v1, out1) = eval(&rv1, &u1);
        if !out1 {
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                let (r, w) = at(mid);
                if eval(&r, &w).1 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            (rv1, u1) = at(lo);
            v1 = eval(&rv1, &u1).0;
        }
        if v1 < v && eval(&rv1, &u1).1 {
            (v, rv, u) = (v1, rv1, u1);
            sigma *= 1.5;
        } else {
            sigma = (sigma * 0.9).max(1e-9);
        }
    }
    v
}

/// Lemma 1 / eq. 35 (E3): Gamma_tau is the smallest V_In over the points of the torque
/// boundary |tau| = tau_max where the closed loop's flow points outward
/// (torque_norm_rate >= 0), and gamma_level the smallest V_In over the whole boundary.
/// On the paper's design (no outward point: +inf) and two faster-torque designs
/// (hd in [0.2, 0.6] N m s, tau_max in [1, 3] N m: Gamma_tau finite), against 2000
/// boundary points drawn here (angle pi u^2, uniform axis and torque direction) and an
/// outward local search from the best of them:
/// - no drawn outward point has V_In below Gamma_tau, and the search finds none more
///   than 0.2 % below it (the safety direction: a lower one would let the torque leave
///   the limit from inside the level set); none at all where it is +inf. Gamma_tau is
///   itself a sampled minimum: for the second design a search seeded otherwise found an
///   outward point 0.095 % below it (1.36076 vs 1.36205), hence the 0.2 %;
/// - Gamma_tau is attained to 1 %: the search comes within 1 % of it (it is a minimum,
///   not merely a lower bound);
/// - gamma_level <= Gamma_tau and gamma_level <= V_In at every drawn point.
#[test]
fn gamma_tau_is_the_smallest_v_in_where_the_torque_leaves_its_limit() {
    let mut cases_rng = SplitMix64::new(0x1A_0007);
    let mut rng = SplitMix64::new(0x1A_0008);
    let p = Params::paper();
    let mut cases = vec![(p.gains, p.vehicle.j, p.limits.tau_max)];
    for _ in 0..2 {
        let mut g = random_gains(&mut cases_rng);
        g.hd = cases_rng.range(0.2, 0.6);
        let (j, _) = random_j(&mut cases_rng);
        cases.push((g, j, cases_rng.range(1.0, 3.0)));
    }
    for (k, (g, j, tau_max)) in cases.into_iter().enumerate() {
        let eta = choose_eta(&g, &j);
        let j_inv = j.try_inverse().unwrap();
        let gt = gamma_tau(&g, eta, &j, tau_max);
        let eval = |rv: &Vector3<f64>, u: &Vector3<f64>| {
            boundary_eval(&g, eta, &j, &j_inv, tau_max, rv, u)
        };
        let mut outward = Vec::new();
        for _ in 0..2000 {
            let rv = unit(&mut rng) * (PI * rng.uniform().powi(2));
            let u = unit(&mut rng);
            let (v, out) = eval(&rv, &u);
            assert!(
                gt.gamma_level <= v,
                "{k}: gamma_level {} > V_In {v} at {rv}, {u}",
                gt.gamma_level
            );
            if out {
                outward.push((v, rv, u));
            }
        }
        assert!(gt.gamma_level <= gt.gamma_tau, "{k}: {gt:?}");
        if k == 0 {
            assert_eq!(
                gt.gamma_tau,
                f64::INFINITY,
                "the paper's design has no outward point"
            );
            assert!(
                outward.is_empty(),
                "{k}: outward points {:?}",
                &outward[..1]
            );
            continue;
        }
        outward.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert!(outward.len() > 20, "{k}: {} outward points", outward.len());
        let mut best = f64::INFINITY;
        for &start in outward.iter().take(6) {
            best = best.min(outward_search(&eval, start, &mut rng, 300));
        }
        assert!(
            outward[0].0 >= gt.gamma_tau,
            "{k}: a drawn outward point with V_In {} < Gamma_tau {}",
            outward[0].0,
            gt.gamma_tau
        );
        let ratio = best / gt.gamma_tau;
        assert!(
            ratio >= 1.0 - 2e-3,
            "{k}: an outward point with V_In {best} < Gamma_tau {}",
            gt.gamma_tau
        );
        assert!(
            ratio <= 1.01,
            "{k}: the best outward V_In found {best} vs Gamma_tau {}",
            gt.gamma_tau
        );
    }
}

/// The paper's design, computed once for the tests below (Design::new flies the
/// certificate's flights: ~0.1 s).
fn paper_design() -> &'static Design {
    static D: std::sync::OnceLock<Design> = std::sync::OnceLock::new();
    D.get_or_init(|| Design::new(&Params::paper()).unwrap())
}

/// The theory report a design must carry, recomputed from its fields: the first eight
/// conditions as SPEC section 4 lists them (value, and holds by the rule), the robust
/// margin's when it is on, and Theorem 2's for every pair of spheres and every sphere
/// and wall (in that order, sphere by sphere): the influence regions are the balls of
/// radius R + zeta and the wall's slab 0 <= c^T p + d <= zeta; they are apart iff the
/// sphere's distance interval [s - R - zeta, s + R + zeta] (s = c^T p0 + d) misses
/// [0, zeta]; the value is the gap to the slab's far side (s - R - 2 zeta) for a centre
/// on the admissible side, the gap behind the plane (-s - R - zeta) otherwise.
fn expected_report(d: &Design) -> Vec<(String, f64, bool)> {
    let p = &d.params;
    let da = p.limits.dalpha;
    let printed = eq19_paper_bound(p.gains.kp, p.gains.kd, d.epsilon);
    let level_phi = phi_in(d.gamma_tau_level, d.phi_in_gain);
    let mut c: Vec<(String, f64, bool)> = vec![
        (
            "eq19 Delta-alpha admissible (corrected Q_Out, E1)".into(),
            d.dalpha_max.to_degrees(),
            da < d.dalpha_max,
        ),
        (
            "eq19 as printed (uncorrected Q_Out, E7 sign)".into(),
            printed.map_or(f64::NAN, f64::to_degrees),
            printed.is_some_and(|b| da < b),
        ),
        (
            "epsilon in (0,1)".into(),
            d.epsilon,
            d.epsilon > 0.0 && d.epsilon < 1.0,
        ),
        (
            "eta in (0, eta_bar) (Prop. 2)".into(),
            d.eta,
            d.eta > 0.0 && d.eta < d.eta_bar,
        ),
        (
            "Gamma_tau > 0 (Lemma 1)".into(),
            d.gamma_tau,
            d.gamma_tau > 0.0,
        ),
        (
            "eq37 Delta-alpha < phi_In(Gamma_tau)".into(),
            d.phi_in_gamma_tau.to_degrees(),
            da < d.phi_in_gamma_tau,
        ),
        (
            "eq37 with the level-set bound (largest V_In level set inside |tau| <= tau_max)".into(),
            level_phi.to_degrees(),
            da < level_phi,
        ),
        ("Gamma_T > 0 (eq. 44)".into(), d.gamma_t, d.gamma_t > 0.0),
    ];
    if let Some(r) = &d.robust {
        c.push((
            "robust margin: walls and spheres tightened by b [m]".into(),
            r.bound,
            r.bound.is_finite() && r.lambda > 0.0,
        ));
    }
    let zeta = p.erg.zeta;
    for (i, s) in p.spheres.iter().enumerate() {
        for (k, t) in p.spheres.iter().enumerate().filter(|(k, _)| *k > i) {
            let gap = (s.center - t.center).norm() - (s.radius + zeta) - (t.radius + zeta);
            c.push((
                format!(
                    "Theorem 2: sphere{} and sphere{} influence regions apart",
                    i + 1,
                    k + 1
                ),
                gap,
                gap > 0.0,
            ));
        }
        for (k, w) in p.walls.iter().enumerate() {
            let sd = w.c.dot(&s.center) + w.d;
            let (lo, hi) = (sd - s.radius - zeta, sd + s.radius + zeta);
            let apart = hi < 0.0 || lo > zeta;
            let value = if sd >= 0.0 { lo - zeta } else { -hi };
            c.push((
                format!(
                    "Theorem 2: sphere{} and wall{} influence regions apart",
                    i + 1,
                    k + 1
                ),
                value,
                apart,
            ));
        }
    }
    c
}

fn assert_report(what: &str, d: &Design) {
    let want = expected_report(d);
    let got: Vec<_> = d
        .conditions
        .iter()
        .map(|c| (&c.name, c.value, c.holds))
        .collect();
    assert_eq!(got.len(), want.len(), "{what}: {got:#?} vs {want:#?}");
    for ((name, value, holds), (wname, wvalue, wholds)) in got.into_iter().zip(&want) {
        assert_eq!(name, wname, "{what}");
        assert!(
            (value.is_nan() && wvalue.is_nan())
                || value == *wvalue
                || (value - wvalue).abs() <= 1e-12 * (1.0 + wvalue.abs()),
            "{what}: {name}: value {value} vs {wvalue}"
        );
        assert_eq!(holds, *wholds, "{what}: {name} (value {value})");
    }
    assert_eq!(d.all_hold(), want.iter().all(|c| c.2), "{what}: all_hold");
}

/// The table of eq. 21 (Design::chi_table): chi_Out at k * 0.5 deg for
/// k = 0 ..= floor(Delta-alpha / 0.5 deg), then at Delta-alpha itself.
fn assert_chi_table(what: &str, d: &Design) {
    let p = &d.params;
    let n = (p.limits.dalpha.to_degrees() / 0.5).floor() as usize;
    let mut want: Vec<f64> = (0..=n).map(|k| (0.5 * k as f64).to_radians()).collect();
    want.push(p.limits.dalpha);
    assert_eq!(d.chi_table.len(), want.len(), "{what}: {:?}", d.chi_table);
    for (&(a, chi), &wa) in d.chi_table.iter().zip(&want) {
        assert!((a - wa).abs() <= 1e-15, "{what}: alpha {a} vs {wa}");
        let c = chi_out(p.gains.kp, p.gains.kd, d.epsilon, p.vehicle.g, a).unwrap();
        assert_eq!(chi, c, "{what}: chi at {a}");
    }
}

/// The paper's design: epsilon and dalpha_max from best_epsilon (no epsilon given),
/// the chi table of eq. 21, the theory report (its level-set row fails:
/// phi_In(gamma_level) = 0.05 deg < 35 deg, so not all hold), and the enforced
/// Delta-alpha = Delta-alpha - the certificate's attitude tightening - the attitude noise
/// reserve in force (zero when not applied).
#[test]
fn the_papers_design_reports_each_condition_by_its_rule() {
    let d = paper_design();
    let p = &d.params;
    assert_eq!(
        (d.epsilon, d.dalpha_max),
        best_epsilon(p.gains.kp, p.gains.kd)
    );
    assert_chi_table("paper", d);
    assert_report("paper", d);
    assert!(!d.all_hold(), "the level-set row fails for the paper");

    let mut e = d.clone();
    e.certificate.alpha_tightening = 0.0123;
    e.certificate.noise.alpha = 0.0456;
    e.certificate.noise.applied = true;
    let da = p.limits.dalpha;
    assert!((e.dalpha_enforced() - (da - 0.0123 - 0.0456)).abs() <= 1e-15);
    e.certificate.noise.applied = false;
    assert!((e.dalpha_enforced() - (da - 0.0123)).abs() <= 1e-15);
}

/// The paper's design as data with three spheres and two walls whose influence regions
/// are apart (centres on either side of the walls), the robust margin's row on, another
/// Delta-alpha (34.3 deg: the chi table ends off the 0.5 deg grid) and a large
/// gamma_level: Design::from_data recomputes the chi table and the report, every
/// Theorem 2 clearance is the geometric one, and every condition holds.
#[test]
fn theorem_2s_clearances_are_the_gaps_between_the_influence_regions() {
    let mut data = paper_design().data().unwrap();
    data.dalpha = 34.3f64.to_radians();
    data.gamma_tau_level = 1e3;
    data.disturbance_accel_max = 1.0;
    data.robust_d_max = 1.0;
    data.robust_lambda = 0.4;
    data.robust_bound = 0.25;
    data.robust_level = 0.1;
    data.robust_iterations = 3.0;
    data.robust_p = data.p_w;
    data.robust_q = [1.0, 0.0, 0.0, 1.0];
    data.zeta = 3.0;
    set_geometry(
        &mut data,
        &[
            [0.0, 0.0, 0.0, 1.0],
            [20.0, 0.0, 0.0, 2.0],
            [0.0, 15.0, 5.0, 1.5],
        ],
        // z >= -10 (every centre on the admissible side), x <= -30 (every centre behind)
        &[[0.0, 0.0, 1.0, 10.0], [-1.0, 0.0, 0.0, -30.0]],
    );
    let d = Design::from_data(&data).unwrap();
    assert_chi_table("apart", &d);
    assert_report("apart", &d);
    assert_eq!(d.conditions.len(), 8 + 1 + 3 + 6);
    assert!(d.all_hold(), "{:#?}", d.conditions);
}

fn set_geometry(data: &mut DesignData, spheres: &[[f64; 4]], walls: &[[f64; 4]]) {
    data.spheres = Default::default();
    data.walls = Default::default();
    data.n_spheres = spheres.len() as u32;
    data.n_walls = walls.len() as u32;
    data.spheres[..spheres.len()].copy_from_slice(spheres);
    data.walls[..walls.len()].copy_from_slice(walls);
}

/// Theorem 2's refusal: influence regions that touch (a clearance of exactly 0, all
/// values exact in binary) are refused by the design with an error naming the first
/// such pair in the report's order and its clearance: two spheres 10 m apart with
/// R = 1, 2 m and zeta = 3.5 m (10 - 3 - 7 = 0, after a third sphere and a wall that
/// are apart), and a sphere whose centre is R + 2 zeta above a wall's plane (after a
/// wall it is wholly behind).
#[test]
fn touching_influence_regions_are_refused_naming_the_pair() {
    let refused = |spheres: &[[f64; 4]], walls: &[[f64; 4]]| {
        let mut data = paper_design().data().unwrap();
        data.zeta = 3.5;
        set_geometry(&mut data, spheres, walls);
        match Design::from_data(&data) {
            Err(ParamError::Invalid { field, value, .. }) => (field, value.parse::<f64>().unwrap()),
            other => panic!("{spheres:?} {walls:?}: not refused: {other:?}"),
        }
    };
    let (field, value) = refused(
        &[
            [0.0, 0.0, -40.0, 1.0],
            [0.0, 0.0, 0.0, 1.0],
            [10.0, 0.0, 0.0, 2.0],
        ],
        &[[0.0, 0.0, 1.0, 100.0]],
    );
    assert_eq!(
        field,
        "Theorem 2: sphere2 and sphere3 influence regions apart"
    );
    assert_eq!(value, 0.0);
    let (field, value) = refused(
        &[[0.0, 0.0, 8.0, 1.0]],
        // z <= -20 (the sphere wholly behind it), then z >= 0
        &[[0.0, 0.0, -1.0, -20.0], [0.0, 0.0, 1.0, 0.0]],
    );
    assert_eq!(
        field,
        "Theorem 2: sphere1 and wall2 influence regions apart"
    );
    assert_eq!(value, 0.0);

    // the same rule on the way in (Design::with_constraints: Design::new's result for
    // new geometry): the paper's sphere and one 17 m further along y with R = 4 m,
    // both grown by the design's tightening b
    let d = paper_design();
    let b = d.params.spheres[0].radius - 8.0;
    let mut p = Params::paper();
    p.spheres.push(Sphere {
        center: Vector3::new(0.0, 40.0, 0.0),
        radius: 4.0,
    });
    match d.with_constraints(&p) {
        Err(ParamError::Invalid { field, value, .. }) => {
            assert_eq!(
                field,
                "Theorem 2: sphere1 and sphere2 influence regions apart"
            );
            let want = 17.0 - (8.0 + b) - (4.0 + b) - 2.0 * p.erg.zeta;
            let value: f64 = value.parse().unwrap();
            assert!((value - want).abs() <= 1e-12, "{value} vs {want}");
        }
        other => panic!("overlapping spheres not refused: {other:?}"),
    }
}
