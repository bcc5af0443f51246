//! P_W (eq. 47) and P_T (eq. 42): the clarabel solutions satisfy their LMIs and are
//! optimal (no feasible perturbation improves log det Q = -log det P).

use nalgebra::{Matrix2, SymmetricEigen, Vector2};
use uav_erg::design::{lmi, Design};
use uav_erg::params::Params;
use uav_erg::rng::SplitMix64;

fn min_eig(m: &Matrix2<f64>) -> f64 {
    SymmetricEigen::new(*m).eigenvalues.min()
}

fn feasible(q: &Matrix2<f64>, kp: f64, kd: f64, dalpha: f64, c: &Vector2<f64>, tol: f64) -> bool {
    let lyap_ok = [0.0, dalpha].iter().all(|&a| {
        let am = lmi::a_matrix(kp, kd, a);
        min_eig(&-(am * q + q * am.transpose())) >= -tol
    });
    lyap_ok && c.dot(&(q * c)) <= 1.0 + tol && min_eig(q) > 0.0
}

fn check(name: &str, p: &Matrix2<f64>, c: Vector2<f64>, params: &Params) {
    let (kp, kd, da) = (params.gains.kp, params.gains.kd, params.limits.dalpha);
    // LMIs in P: A^T P + P A <= 0 at 0 and Delta-alpha, P >= c c^T
    for a in [0.0, da] {
        let am = lmi::a_matrix(kp, kd, a);
        let l = am.transpose() * p + p * am;
        assert!(
            min_eig(&-l) >= -1e-7 * p.norm(),
            "{name}: Lyapunov LMI violated at a = {a}: {l}"
        );
    }
    assert!(
        min_eig(&(p - c * c.transpose())) >= -1e-7,
        "{name}: P >= c c^T violated"
    );
    // Optimality: random feasible perturbations of Q do not increase log det Q.
    let q = p.try_inverse().unwrap();
    let best = q.determinant().ln();
    let mut rng = SplitMix64::new(21);
    let mut tried = 0;
    for k in 0..200_000 {
        let s = 10f64.powf(-1.0 - 4.0 * (k % 5) as f64 / 4.0);
        let dq = Matrix2::new(rng.normal(), 0.0, 0.0, rng.normal()) + {
            let o = rng.normal();
            Matrix2::new(0.0, o, o, 0.0)
        };
        let q1 = q + s * q.norm() * dq;
        if feasible(&q1, kp, kd, da, &c, 0.0) {
            tried += 1;
            assert!(
                q1.determinant().ln() <= best + 1e-6,
                "{name}: a feasible Q improves log det by {}",
                q1.determinant().ln() - best
            );
        }
    }
    assert!(
        tried > 100,
        "{name}: too few feasible perturbations ({tried})"
    );
}

#[test]
fn p_w_and_p_t_satisfy_their_lmis_and_are_optimal() {
    let params = Params::paper();
    let d = Design::new(&params).unwrap();
    check("P_W", &d.p_w, Vector2::new(1.0, 0.0), &params);
    check(
        "P_T",
        &d.p_t,
        Vector2::new(params.gains.kp, params.gains.kd),
        &params,
    );
}

#[test]
fn paper_example_matches_an_independent_solution() {
    // NOTES-deps.md: two independent solvers agree to ~1e-4 in Q.
    let d = Design::new(&Params::paper()).unwrap();
    let pw = Matrix2::new(1.150446, 0.250523, 0.250523, 0.417171);
    let pt = Matrix2::new(1.383434, 1.548333, 1.548333, 2.168949);
    assert!(
        (d.p_w.try_inverse().unwrap() - pw.try_inverse().unwrap()).norm() < 1e-3,
        "{}",
        d.p_w
    );
    assert!(
        (d.p_t.try_inverse().unwrap() - pt.try_inverse().unwrap()).norm() < 1e-3,
        "{}",
        d.p_t
    );
}

#[test]
fn gamma_t_bounds_the_thrust() {
    // V_T <= Gamma_T implies |kp e + kd v| <= (T_max - m g)/m (eq. 39-44)
    let p = Params::paper();
    let d = Design::new(&p).unwrap();
    let (kp, kd) = (p.gains.kp, p.gains.kd);
    let lim = (p.limits.t_max - p.vehicle.m * p.vehicle.g) / p.vehicle.m;
    let mut rng = SplitMix64::new(31);
    let mut tight: f64 = 0.0;
    for _ in 0..100_000 {
        let e = nalgebra::Vector3::from(rng.unit3()) * rng.range(0.0, 20.0);
        let v = nalgebra::Vector3::from(rng.unit3()) * rng.range(0.0, 20.0);
        let vt = d.p_t[(0, 0)] * e.norm_squared()
            + 2.0 * d.p_t[(0, 1)] * e.dot(&v)
            + d.p_t[(1, 1)] * v.norm_squared();
        if vt <= d.gamma_t {
            let f = (kp * e + kd * v).norm();
            assert!(f <= lim * (1.0 + 1e-9));
            tight = tight.max(f / lim);
        }
    }
    assert!(tight > 0.9, "bound should be nearly tight ({tight})");
}
