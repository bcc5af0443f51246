//! The robust margin's bound (README "Robust margin", `design::robust`) by sampling:
//! random bounded disturbances and worst-case bang-bang ones, on the outer loop as the
//! paper models it (the inclusion x' = A(a(t)) x + B d, a in [0, Delta-alpha]) and on
//! the full nonlinear cascade (thrust vectoring + quaternion inner loop + rigid body).
//! Each case starts on its nominal motion (the error state 0) and the test checks that
//! the position deviation never exceeds b, and reports the tightness (worst / b).

use nalgebra::{Matrix2, Quaternion, UnitQuaternion, Vector3};
use uav_erg::control::cascade;
use uav_erg::design::{lmi, robust, Design};
use uav_erg::model::State;
use uav_erg::params::Params;
use uav_erg::rng::SplitMix64;

fn robust_design(d_max: f64) -> Design {
    let mut p = Params::paper();
    p.erg.disturbance_accel_max = d_max;
    Design::new(&p).unwrap()
}

#[test]
fn margin_off_leaves_the_design_unchanged_and_on_tightens_walls_and_spheres() {
    let nominal = Design::new(&Params::paper()).unwrap();
    assert!(nominal.robust.is_none());
    let d = robust_design(1.0);
    let r = d.robust.unwrap();
    eprintln!(
        "d_max = 1 m/s^2: b = {:.4} m, lambda = {:.4} 1/s, s_d = {:.4}, P = {}",
        r.bound, r.lambda, r.level, r.lyap.p
    );
    assert!(r.bound > 0.0 && r.bound.is_finite() && r.lambda > 0.0);
    // the bound is linear in d_max (same P)
    let d2 = robust_design(2.0).robust.unwrap();
    assert!((d2.bound - 2.0 * r.bound).abs() < 1e-9 * r.bound);
    // walls moved by b, spheres grown by b (beyond each design's own certificate
    // tightening, design::certificate); the ERG's P_W is the decaying P
    let (t0, t1) = (
        nominal.certificate.position_tightening,
        d.certificate.position_tightening,
    );
    let (w0, w1) = (nominal.params.walls[0], d.params.walls[0]);
    assert!(((w0.d + t0) - (w1.d + t1) - r.bound).abs() < 1e-12);
    let (s0, s1) = (nominal.params.spheres[0], d.params.spheres[0]);
    assert!(((s1.radius - t1) - (s0.radius - t0) - r.bound).abs() < 1e-12);
    assert_eq!(d.p_w, r.lyap.p);
    assert!((d.cw_pinv_cw - r.lyap.q[(0, 0)]).abs() < 1e-15);
    // the decay rate the bound uses holds for P at both vertices
    let g = d.params.gains;
    assert!(robust::decay_rate(&r.lyap.p, g.kp, g.kd, d.params.limits.dalpha) >= r.lambda);
    // with_constraints keeps the tightening (and equals Design::new)
    let again = nominal.with_constraints(&{
        let mut p = Params::paper();
        p.erg.disturbance_accel_max = 1.0;
        p
    });
    assert_eq!(again.unwrap(), d);
    // the steady deviation under a constant d is d / kp: b can never be below it
    assert!(r.bound >= 1.0 / g.kp);
}

/// One run of the inclusion x' = A(a) x + B d in 3-D (x = (e, v), e, v in R^3), RK4 at
/// 1 ms, from x = 0; `pick` chooses (a, d) from the time and the state. Returns the
/// largest |e| and the largest sqrt(V) (V = x^T (P (x) I3) x).
fn run_ldi(
    kp: f64,
    kd: f64,
    p: &Matrix2<f64>,
    t_end: f64,
    mut pick: impl FnMut(f64, &Vector3<f64>, &Vector3<f64>) -> (f64, Vector3<f64>),
) -> (f64, f64) {
    let h = 1e-3;
    let (mut e, mut v) = (Vector3::zeros(), Vector3::zeros());
    let (mut max_e, mut max_s) = (0.0f64, 0.0f64);
    let n = (t_end / h) as usize;
    for k in 0..n {
        let (a, d) = pick(k as f64 * h, &e, &v); // held over the step
        let ca = a.cos();
        let f = |e: &Vector3<f64>, v: &Vector3<f64>| (*v, -kp * ca * e - kd * ca * v + d);
        let (k1e, k1v) = f(&e, &v);
        let (k2e, k2v) = f(&(e + 0.5 * h * k1e), &(v + 0.5 * h * k1v));
        let (k3e, k3v) = f(&(e + 0.5 * h * k2e), &(v + 0.5 * h * k2v));
        let (k4e, k4v) = f(&(e + h * k3e), &(v + h * k3v));
        e += h / 6.0 * (k1e + 2.0 * k2e + 2.0 * k3e + k4e);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        let vv = p[(0, 0)] * e.norm_squared()
            + 2.0 * p[(0, 1)] * e.dot(&v)
            + p[(1, 1)] * v.norm_squared();
        max_e = max_e.max(e.norm());
        max_s = max_s.max(vv.sqrt());
    }
    (max_e, max_s)
}

#[test]
fn bound_holds_on_the_outer_loop_inclusion_under_sampled_and_worst_case_disturbances() {
    let d_max = 1.0;
    let des = robust_design(d_max);
    let r = des.robust.unwrap();
    let (kp, kd, da) = (
        des.params.gains.kp,
        des.params.gains.kd,
        des.params.limits.dalpha,
    );
    let p = r.lyap.p;
    let mut rng = SplitMix64::new(2024);
    let mut worst: f64 = 0.0;
    let mut worst_kind = "";
    let mut check = |kind: &'static str, (me, ms): (f64, f64)| {
        assert!(
            me <= r.bound * (1.0 + 1e-9),
            "{kind}: deviation {me} exceeds the bound {}",
            r.bound
        );
        assert!(
            ms <= r.level * (1.0 + 1e-9),
            "{kind}: sqrt(V) {ms} > {}",
            r.level
        );
        if me > worst {
            worst = me;
            worst_kind = kind;
        }
    };
    // constant disturbances along random directions, constant attitude errors
    for _ in 0..20 {
        let dir = Vector3::from(rng.unit3());
        let a = rng.range(0.0, da);
        check(
            "constant",
            run_ldi(kp, kd, &p, 20.0, |_, _, _| (a, d_max * dir)),
        );
    }
    // random piecewise-constant disturbances (|d| <= d_max) and attitude errors
    for _ in 0..20 {
        let mut seq = SplitMix64::new(rng.next_u64());
        let hold = rng.range(0.05, 2.0);
        let (mut a, mut d, mut next) = (0.0, Vector3::zeros(), 0.0);
        check(
            "random",
            run_ldi(kp, kd, &p, 20.0, |t, _, _| {
                if t >= next {
                    next = t + hold;
                    a = seq.range(0.0, da);
                    d = Vector3::from(seq.unit3()) * d_max * seq.uniform().sqrt();
                }
                (a, d)
            }),
        );
    }
    // bang-bang along a fixed direction n: d = d_max sgn(...) n switched at the
    // velocity's sign along n (drives the position error along n as far as it goes),
    // with the attitude error at either vertex
    for a in [0.0, da] {
        for _ in 0..5 {
            let n = Vector3::from(rng.unit3());
            let mut sgn = 1.0;
            check(
                "bang-bang along n",
                run_ldi(kp, kd, &p, 30.0, |_, e, v| {
                    // push the way the position error already goes, flip when it turns
                    let (pe, pv) = (n.dot(e), n.dot(v));
                    if pe * pv < 0.0 && pe.abs() > 1e-6 {
                        sgn = pe.signum();
                    }
                    (a, d_max * sgn * n)
                }),
            );
        }
    }
    // the worst case for V: d = d_max (P_21 e + P_22 v)/|...| (maximizes V'), and the
    // attitude vertex that maximizes V' at the state
    check(
        "bang-bang max V'",
        run_ldi(kp, kd, &p, 30.0, |_, e, v| {
            let g = p[(1, 0)] * e + p[(1, 1)] * v;
            let d = if g.norm() > 1e-12 {
                g * (d_max / g.norm())
            } else {
                Vector3::new(d_max, 0.0, 0.0)
            };
            let vdot = |a: f64| {
                let am = lmi::a_matrix(kp, kd, a);
                let l = am.transpose() * p + p * am;
                l[(0, 0)] * e.norm_squared()
                    + 2.0 * l[(0, 1)] * e.dot(v)
                    + l[(1, 1)] * v.norm_squared()
            };
            (if vdot(0.0) >= vdot(da) { 0.0 } else { da }, d)
        }),
    );
    // and the worst for the position: d = d_max e/|e| once moving (resonant push)
    check(
        "bang-bang along e",
        run_ldi(kp, kd, &p, 30.0, |_, e, v| {
            let dir = if e.norm() > 1e-9 {
                e / e.norm()
            } else if v.norm() > 1e-9 {
                v / v.norm()
            } else {
                Vector3::x()
            };
            (da, d_max * dir)
        }),
    );
    eprintln!(
        "inclusion: worst deviation {worst:.4} m ({worst_kind}) of the bound {:.4} m: tightness {:.3}",
        r.bound,
        worst / r.bound
    );
    assert!(
        worst > 0.3 * r.bound,
        "a bound far above every sample is suspect"
    );
}

/// The full cascade (eq. 10, App. A, eq. 14) on the rigid body of eq. 2-3 with an
/// external acceleration d, w fixed: RK4 at 1 ms with the controller at 1 ms.
fn run_nonlinear(
    des: &Design,
    t_end: f64,
    mut dist: impl FnMut(f64, &State) -> Vector3<f64>,
) -> (f64, f64) {
    let p = &des.params;
    let (m, j, g) = (p.vehicle.m, p.vehicle.j, p.vehicle.g);
    let j_inv = j.try_inverse().unwrap();
    let w = Vector3::zeros();
    let mut x = State::at_rest(w, 0.0);
    let (mut max_e, mut max_alpha) = (0.0f64, 0.0f64);
    let h = 1e-3;
    for k in 0..(t_end / h) as usize {
        let c = cascade(&p.vehicle, &p.gains, &x, &w, 0.0);
        max_alpha = max_alpha.max(c.alpha_err);
        let d = dist(k as f64 * h, &x);
        let (thrust, tau) = (c.thrust, c.torque);
        let f = |s: &State| -> (Vector3<f64>, Vector3<f64>, Quaternion<f64>, Vector3<f64>) {
            let b3 = uav_erg::model::rotation(s.q.quaternion()) * Vector3::z();
            let acc = Vector3::new(0.0, 0.0, g) - thrust / m * b3 + d;
            let qd = s.q.quaternion() * Quaternion::from_imag(s.omega) * 0.5;
            let wd = j_inv * (tau - s.omega.cross(&(j * s.omega)));
            (s.v, acc, qd, wd)
        };
        let add = |s: &State,
                   k: &(Vector3<f64>, Vector3<f64>, Quaternion<f64>, Vector3<f64>),
                   c: f64| State {
            p: s.p + c * k.0,
            v: s.v + c * k.1,
            q: UnitQuaternion::new_normalize(s.q.quaternion() + k.2 * c),
            omega: s.omega + c * k.3,
        };
        let k1 = f(&x);
        let k2 = f(&add(&x, &k1, 0.5 * h));
        let k3 = f(&add(&x, &k2, 0.5 * h));
        let k4 = f(&add(&x, &k3, h));
        x = State {
            p: x.p + h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0),
            v: x.v + h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1),
            q: UnitQuaternion::new_normalize(
                x.q.quaternion() + (k1.2 + k2.2 * 2.0 + k3.2 * 2.0 + k4.2) * (h / 6.0),
            ),
            omega: x.omega + h / 6.0 * (k1.3 + 2.0 * k2.3 + 2.0 * k3.3 + k4.3),
        };
        max_e = max_e.max((x.p - w).norm());
    }
    (max_e, max_alpha)
}

#[test]
fn bound_holds_on_the_nonlinear_cascade_under_bang_bang_disturbances() {
    let d_max = 2.0;
    let des = robust_design(d_max);
    let r = des.robust.unwrap();
    let mut rng = SplitMix64::new(77);
    let mut worst = 0.0f64;
    let mut max_alpha = 0.0f64;
    for case in 0..12 {
        let n = Vector3::from(rng.unit3());
        let hold = rng.range(0.2, 3.0);
        let (me, ma) = match case % 3 {
            // constant
            0 => run_nonlinear(&des, 15.0, |_, _| d_max * n),
            // square wave along n
            1 => run_nonlinear(&des, 15.0, |t, _| {
                d_max
                    * n
                    * if ((t / hold) as u64) % 2 == 0 {
                        1.0
                    } else {
                        -1.0
                    }
            }),
            // bang-bang: push along the position error's direction
            _ => run_nonlinear(&des, 15.0, |_, x| {
                let e = x.p;
                if e.norm() > 1e-9 {
                    e * (d_max / e.norm())
                } else {
                    d_max * n
                }
            }),
        };
        assert!(
            me <= r.bound,
            "case {case}: nonlinear deviation {me} exceeds the bound {}",
            r.bound
        );
        worst = worst.max(me);
        max_alpha = max_alpha.max(ma);
    }
    eprintln!(
        "nonlinear cascade, d_max = {d_max}: worst deviation {worst:.4} m of the bound {:.4} m: tightness {:.3}; largest attitude error {:.2} deg",
        r.bound,
        worst / r.bound,
        max_alpha.to_degrees()
    );
    assert!(
        max_alpha < des.params.limits.dalpha,
        "the inclusion's premise a <= Delta-alpha"
    );
}
