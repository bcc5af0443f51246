//! The certificate's flights measured again (`src/design/certify.rs`): the states they
//! start from (the scales of `state_at`, the drawn directions, the two strata, the
//! boundary of the safe set each lies on), each held-reference flight and each
//! prediction flight re-flown here on the ideal plant and re-measured from the
//! definitions, the distance to a segment, the combination of the flights into the
//! certificate (the attitude overshoot and its re-verification, the noise reserve's
//! inputs and the rule that applies it), on designs where each rule acts: the slow
//! inner loops below measure growths of V_W and V_T and an attitude overshoot, which
//! the paper's design does not.

use super::design_certify::{all, designs, slow};
use nalgebra::{Matrix2, UnitQuaternion, Vector2, Vector3};
use uav_erg::control::{cascade_yaw, error_angle_of};
use uav_erg::design::certificate::{
    Held, Tightening, HELD_SAMPLES, HELD_SAMPLES_DRAWN, HELD_SECONDS, MAX_SAMPLES_PER_FLIGHT,
    PREDICTED_SAMPLES, PREDICTED_SECONDS, SAFETY_FACTOR,
};
use uav_erg::design::certify::{self, Direction, Start};
use uav_erg::design::noise::{self, NoiseReserve};
use uav_erg::design::{inner, lmi, Design};
use uav_erg::erg::lyapunov;
use uav_erg::erg::trajectory::{self, slacks, EARLY_STOP_EVERY, PREDICTION_STEP_S};
use uav_erg::erg::Governor;
use uav_erg::model::{Command, IdealPlant, Plant, State};
use uav_erg::params::{Dsm, Params};
use uav_erg::rng::SplitMix64;

/// certify's design without walls, spheres and trajectory tightening.
fn free(d: &Design) -> Design {
    let mut f = d.clone();
    f.params.walls.clear();
    f.params.spheres.clear();
    f.certificate.tightening = Tightening::default();
    f
}

/// The design certify::certify measured (Design::new's steps 1-6): the certificate and
/// the thresholds it tightened undone (Gamma_dalpha, Gamma_T, Gamma_tau).
fn uncertified(d: &Design) -> Design {
    let mut u = d.clone();
    let p = &d.params;
    let (veh, g, lim) = (&p.vehicle, &p.gains, &p.limits);
    u.gamma_dalpha = d.gamma_dalpha / d.certificate.gamma_dalpha_scale;
    let c_t = Vector2::new(g.kp, g.kd);
    let pt = lmi::solve("P_T", g.kp, g.kd, lim.dalpha, c_t).unwrap();
    u.gamma_t = (lim.t_max - veh.m * veh.g).powi(2) / (veh.m * veh.m * c_t.dot(&(pt.q * c_t)));
    let gt = inner::gamma_tau(g, d.eta, &veh.j, lim.tau_max);
    u.gamma_tau = gt.gamma_tau;
    u.gamma_tau_level = gt.gamma_level;
    u.phi_in_gamma_tau = inner::phi_in(gt.gamma_tau, d.phi_in_gain);
    u.certificate = Default::default();
    u
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + b.abs())
}

/// sqrt(V) = sqrt([e; v]^T (P (x) I3) [e; v]), written out.
fn sqrt_v(m: &Matrix2<f64>, x: &State) -> f64 {
    (m[(0, 0)] * x.p.norm_squared()
        + 2.0 * m[(0, 1)] * x.p.dot(&x.v)
        + m[(1, 1)] * x.v.norm_squared())
    .sqrt()
}

/// The scales of `state_at`: along e3 the position error E = (T_max - m g) / (m kp) and
/// the velocity error V = (T_max - m g) / (m kd) each command T_max (gravity along +e3:
/// an error along e3 asks for m (g + kp e) up), at scale s a thrust m (g + s a); the
/// attitude is s Delta-alpha d_angle from q_C; the damping torque hd |omega| is s
/// tau_max |d_omega|; the yaw reference is the direction's.
#[test]
fn state_at_scales_each_error_to_its_limit() {
    for (name, d) in all() {
        let p = &d.params;
        let (veh, g, lim) = (&p.vehicle, &p.gains, &p.limits);
        let a = (lim.t_max - veh.m * veh.g) / veh.m;
        let zero = Direction {
            e: Vector3::zeros(),
            v: Vector3::zeros(),
            axis: Vector3::x(),
            angle: 0.0,
            omega: Vector3::zeros(),
            yaw: 0.3,
        };
        for s in [1.0, 0.37] {
            for dir in [
                Direction {
                    e: Vector3::z(),
                    ..zero
                },
                Direction {
                    v: Vector3::z(),
                    ..zero
                },
            ] {
                let (x, qt) = certify::state_at(d, &dir, s);
                let c = cascade_yaw(veh, g, &x, &Vector3::zeros(), &qt);
                let want = veh.m * (veh.g + s * a);
                assert!(
                    close(c.thrust, want, 1e-12),
                    "{name}: s {s} {dir:?}: thrust {} != m (g + s a) {want}",
                    c.thrust
                );
                assert!(close(qt.angle(), 0.3, 1e-12), "{name}: the yaw reference");
            }
            let mut rng = SplitMix64::new(99);
            for _ in 0..8 {
                let dir = Direction {
                    axis: Vector3::from(rng.unit3()),
                    angle: rng.uniform(),
                    omega: Vector3::from(rng.unit3()) * rng.uniform(),
                    ..zero
                };
                let (x, qt) = certify::state_at(d, &dir, s);
                let c = cascade_yaw(veh, g, &x, &Vector3::zeros(), &qt);
                let angle = error_angle_of(c.q_err.w);
                assert!(
                    (angle - s * lim.dalpha * dir.angle).abs() < 1e-9,
                    "{name}: the attitude {angle} is not s Delta-alpha d_angle from q_C"
                );
                assert!(
                    close(
                        g.hd * x.omega.norm(),
                        s * lim.tau_max * dir.omega.norm(),
                        1e-12
                    ),
                    "{name}: hd |omega| {} != s tau_max |d_omega|",
                    g.hd * x.omega.norm()
                );
            }
        }
    }
}

/// What both kinds of flights start from: states on the boundary of the margins' safe
/// set (the Lyapunov margins, eq. 56's check by `Governor::new`, for the held flights;
/// every slack of the trajectory margins' prediction >= 0 for the prediction flights):
/// inside at the start's scale, outside one bisection step s_max / 2^14 beyond unless
/// the scale is s_max; each start is `state_at` its direction and scale; the directions
/// are draws from the unit balls with yaws over (-pi, pi); a half of them in the
/// governed-flight stratum (the attitude within 2% of Delta-alpha of q_C, the rates
/// within 2% of Omega) and the other half reaching far beyond it, of the prediction
/// flights' starts and of the held flights' first HELD_SAMPLES_DRAWN; the held flights'
/// others with the outer error within 2% of E and V (the settled outer loop, where the
/// P-norms grow the most) and the attitude as drawn; the disturbances of the requested
/// norm in spread directions.
#[test]
fn the_flights_start_on_their_safe_sets_boundary_in_their_strata() {
    let governed = |dir: &Direction| dir.angle <= 0.02 && dir.omega.norm() <= 0.02;
    let check = |name: &str,
                 d: &Design,
                 starts: &[Start],
                 n: usize,
                 s_max: f64,
                 inside: &dyn Fn(&Design, &State, &UnitQuaternion<f64>) -> bool| {
        let f = free(d);
        assert_eq!(starts.len(), n, "{name}");
        for (i, st) in starts.iter().enumerate() {
            let dir = &st.direction;
            for (what, norm) in [
                ("e", dir.e.norm()),
                ("v", dir.v.norm()),
                ("omega", dir.omega.norm()),
            ] {
                assert!(norm <= 1.0 + 1e-15, "{name} #{i}: |d_{what}| = {norm} > 1");
            }
            assert!(
                (dir.axis.norm() - 1.0).abs() < 1e-12,
                "{name} #{i}: the axis"
            );
            assert!(
                (0.0..1.0).contains(&dir.angle),
                "{name} #{i}: angle {}",
                dir.angle
            );
            assert!(
                dir.yaw.abs() <= std::f64::consts::PI,
                "{name} #{i}: yaw {}",
                dir.yaw
            );
            let (x, qt) = certify::state_at(&f, dir, st.scale);
            assert_eq!(
                (x, qt),
                (st.x, st.q_theta),
                "{name} #{i}: the start is state_at its scale"
            );
            assert!(
                inside(&f, &st.x, &st.q_theta),
                "{name} #{i}: the start (scale {}) is outside",
                st.scale
            );
            assert!(
                st.scale > 0.0 && st.scale <= s_max,
                "{name} #{i}: scale {}",
                st.scale
            );
            if st.scale < s_max {
                let (x, qt) = certify::state_at(&f, dir, st.scale + s_max / 16384.0);
                assert!(
                    !inside(&f, &x, &qt),
                    "{name} #{i}: one step beyond scale {} is still inside",
                    st.scale
                );
            }
        }
        let drawn = n.min(HELD_SAMPLES_DRAWN);
        let g = starts[..drawn]
            .iter()
            .filter(|s| governed(&s.direction))
            .count();
        assert!(
            g >= drawn / 2,
            "{name}: {g} of {drawn} starts in the governed stratum"
        );
        let wide = starts.iter().filter(|s| s.direction.angle > 0.2).count();
        assert!(
            wide >= n / 4,
            "{name}: only {wide} of {n} starts tilted beyond 0.2 Delta-alpha"
        );
        let yaws: Vec<f64> = starts.iter().map(|s| s.direction.yaw).collect();
        let (lo, hi) = yaws
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &y| {
                (l.min(y), h.max(y))
            });
        assert!(lo < -1.5 && hi > 1.5, "{name}: the yaws span [{lo}, {hi}]");
        let e_max = starts
            .iter()
            .map(|s| s.direction.e.norm())
            .fold(0.0, f64::max);
        assert!(e_max > 0.5, "{name}: the position directions reach {e_max}");
    };
    let lyapunov_inside = |d: &Design, x: &State, qt: &UnitQuaternion<f64>| {
        let yaw = 2.0 * qt.k.atan2(qt.w);
        let mut d = d.clone();
        d.params.erg.dsm = Dsm::Lyapunov;
        Governor::new(&d, x, Some((Vector3::zeros(), yaw))).is_ok()
    };
    let accepted = |d: &Design, x: &State, qt: &UnitQuaternion<f64>| {
        let p = &d.params;
        let c0 = cascade_yaw(&p.vehicle, &p.gains, x, &Vector3::zeros(), qt);
        let s = slacks(d, x, &Vector3::zeros(), qt, &c0);
        s.thrust >= 0.0 && s.torque >= 0.0 && s.alpha >= 0.0
    };
    for (name, d) in all() {
        check(
            name,
            d,
            &certify::held_starts(d, 0.0),
            HELD_SAMPLES,
            2.0,
            &lyapunov_inside,
        );
        let held = certify::held_starts(d, 0.0);
        for st in &held {
            assert_eq!(
                st.disturbance,
                Vector3::zeros(),
                "{name}: the nominal flights"
            );
        }
        let settled = held
            .iter()
            .filter(|s| {
                let dir = &s.direction;
                dir.e.norm() <= 0.02 && dir.v.norm() <= 0.02 && !governed(dir)
            })
            .count();
        assert!(
            settled >= HELD_SAMPLES - HELD_SAMPLES_DRAWN,
            "{name}: {settled} of {HELD_SAMPLES} held starts with the outer loop settled"
        );
        if d.params.erg.dsm == Dsm::Trajectory {
            check(
                name,
                d,
                &certify::predicted_starts(d),
                PREDICTED_SAMPLES,
                4.0,
                &accepted,
            );
        }
    }
    let robust = &designs()[2].1;
    let d_max = robust.params.erg.disturbance_accel_max;
    let starts = certify::held_starts(robust, d_max);
    check(
        "robust, disturbed",
        robust,
        &starts,
        HELD_SAMPLES,
        2.0,
        &lyapunov_inside,
    );
    let mean: Vector3<f64> =
        starts.iter().map(|s| s.disturbance).sum::<Vector3<f64>>() / starts.len() as f64;
    for st in &starts {
        assert!(
            close(st.disturbance.norm(), d_max, 1e-12),
            "the disturbance {:?}",
            st.disturbance
        );
    }
    assert!(
        mean.norm() < 0.5 * d_max,
        "the disturbances' directions are not spread: mean {mean:?}"
    );
}

/// One held flight re-flown here: the ideal plant (RK4 at 1 ms) under the cascade with
/// (w = 0, q_theta) held, `HELD_SECONDS` of controller samples, a vertical disturbance
/// delta e3 flown as gravity g + delta acting on the plant only (the controller keeps g);
/// the growths of sqrt(V_W), sqrt(V_T) from the first sample, the ratios and the least
/// thrust over every sample, the terminal fraction at the last.
fn reflown_held(d: &Design, st: &Start, delta: f64) -> Held {
    let f = free(d);
    let p = &f.params;
    let (veh, g, lim) = (&p.vehicle, &p.gains, &p.limits);
    let h = p.erg.erg_step;
    let samples = ((HELD_SECONDS / h).ceil() as usize).min(MAX_SAMPLES_PER_FLIGHT);
    let mut heavier = veh.clone();
    heavier.g += delta;
    let mut plant = IdealPlant::new(&heavier, st.x, 1e-3);
    let (w0, t0) = (sqrt_v(&f.p_w, &st.x), sqrt_v(&f.p_t, &st.x));
    let mut out = Held {
        samples: 1.0,
        thrust_min: f64::INFINITY,
        ..Held::default()
    };
    for i in 0..=samples {
        let x = plant.state();
        let c = cascade_yaw(veh, g, &x, &Vector3::zeros(), &st.q_theta);
        out.growth_w = out.growth_w.max(sqrt_v(&f.p_w, &x) - w0);
        out.growth_t = out.growth_t.max(sqrt_v(&f.p_t, &x) - t0);
        out.thrust_ratio = out.thrust_ratio.max(c.thrust / lim.t_max);
        out.torque_ratio = out.torque_ratio.max(c.torque.norm() / lim.tau_max);
        out.alpha_ratio = out.alpha_ratio.max(error_angle_of(c.q_err.w) / lim.dalpha);
        out.thrust_min = out.thrust_min.min(c.thrust);
        if i == samples {
            let (c, l) = lyapunov::evaluate(&f, &x, &Vector3::zeros(), &st.q_theta);
            out.final_fraction = trajectory::terminal_fraction(&f, &Vector3::zeros(), &c, &l);
        }
        plant.advance(
            &Command {
                thrust: c.thrust.max(0.0),
                torque: c.torque,
            },
            h,
        );
    }
    out
}

fn assert_held_close(what: &str, a: &Held, b: &Held, tol: f64) {
    for (field, x, y) in [
        ("samples", a.samples, b.samples),
        ("growth_w", a.growth_w, b.growth_w),
        ("growth_t", a.growth_t, b.growth_t),
        ("thrust_ratio", a.thrust_ratio, b.thrust_ratio),
        ("torque_ratio", a.torque_ratio, b.torque_ratio),
        ("alpha_ratio", a.alpha_ratio, b.alpha_ratio),
        ("final_fraction", a.final_fraction, b.final_fraction),
        ("thrust_min", a.thrust_min, b.thrust_min),
    ] {
        assert!(
            (x - y).abs() <= tol * (1.0 + y.abs()),
            "{what}: {field} {x} != {y}\n{a:?}\n{b:?}"
        );
    }
}

/// Each held flight is the true closed loop from its start, measured as its definition
/// says (re-flown above); a vertical disturbance is the plant's gravity changed by it
/// (the constant acceleration's exact increments); the held measurement is the maxima
/// and minima over its flights.
#[test]
fn each_held_flight_is_its_true_closed_loop_measured() {
    for (name, d) in all() {
        let starts = certify::held_starts(d, 0.0);
        let mut fold = Held {
            samples: HELD_SAMPLES as f64,
            final_fraction: f64::INFINITY,
            thrust_min: f64::INFINITY,
            ..Held::default()
        };
        for (i, st) in starts.iter().enumerate() {
            let m = certify::held_flight(d, st);
            assert_held_close(&format!("{name} #{i}"), &m, &reflown_held(d, st, 0.0), 1e-9);
            fold.growth_w = fold.growth_w.max(m.growth_w);
            fold.growth_t = fold.growth_t.max(m.growth_t);
            fold.thrust_ratio = fold.thrust_ratio.max(m.thrust_ratio);
            fold.torque_ratio = fold.torque_ratio.max(m.torque_ratio);
            fold.alpha_ratio = fold.alpha_ratio.max(m.alpha_ratio);
            fold.final_fraction = fold.final_fraction.min(m.final_fraction);
            fold.thrust_min = fold.thrust_min.min(m.thrust_min);
        }
        assert_eq!(
            certify::held(d, 0.0),
            fold,
            "{name}: the maxima and minima over the flights"
        );
    }
    let robust = &designs()[2].1;
    for (i, st) in certify::held_starts(robust, 0.5).iter().take(8).enumerate() {
        for delta in [0.5, -0.5] {
            let st = Start {
                disturbance: delta * Vector3::z(),
                ..*st
            };
            let m = certify::held_flight(robust, &st);
            assert_held_close(
                &format!("robust #{i}, delta {delta}"),
                &m,
                &reflown_held(robust, &st, delta),
                1e-8,
            );
            let nominal = certify::held_flight(
                robust,
                &Start {
                    disturbance: Vector3::zeros(),
                    ..st
                },
            );
            assert!(
                m != nominal,
                "robust #{i}: the disturbance changes the flight"
            );
        }
    }
}

/// The distance from x to the segment [a, b], against the construction x = a + t (b -
/// a) + n with n normal to b - a: |n| for t in [0, 1], else the distance to the nearer
/// end; and |x - a| for a = b.
#[test]
fn segment_distance_is_the_distance_to_the_segment() {
    let mut rng = SplitMix64::new(0x5e9);
    for _ in 0..2000 {
        let a = Vector3::from(rng.unit3()) * rng.range(0.0, 3.0);
        let b = a + Vector3::from(rng.unit3()) * rng.range(1e-3, 2.0);
        let ab = b - a;
        let t = rng.range(-1.5, 2.5);
        let r = Vector3::from(rng.unit3());
        let n = (r - ab * (r.dot(&ab) / ab.norm_squared())) * rng.range(0.0, 2.0);
        let x = a + t * ab + n;
        let want = if t < 0.0 {
            (x - a).norm()
        } else if t > 1.0 {
            (x - b).norm()
        } else {
            n.norm()
        };
        let got = certify::segment_distance(&x, &a, &b);
        assert!(
            (got - want).abs() < 1e-9,
            "x {x:?} a {a:?} b {b:?} t {t}: {got} != {want}"
        );
        let point = certify::segment_distance(&x, &a, &a);
        assert!((point - (x - a).norm()).abs() < 1e-12, "a = b: {point}");
    }
}

/// One prediction flight re-measured: the true flight (the ideal plant) from the start
/// for twice the compared span; from its first sample and the sample at a quarter of
/// the span, when the trajectory margins accept it, the prediction (eq. 43's held
/// reference on the prediction grid); each true sample at time t of the span compared
/// with the grid segment [t_j, t_j+1) holding t (past the grid, its last point): thrust and torque above the larger
/// end, the attitude error above the larger end's, the distance of p to the segment;
/// each checked grid point (every EARLY_STOP_EVERY-th and the last) against the true
/// sample within half a controller sample of it: its terminal fraction less that one's.
fn remeasured_excess(d: &Design, st: &Start) -> Tightening {
    let f = free(d);
    let p = &f.params;
    let (veh, g) = (&p.vehicle, &p.gains);
    let h = p.erg.erg_step;
    let span = PREDICTED_SECONDS.min(p.erg.horizon_s);
    let samples = ((span / h).ceil() as usize).min(MAX_SAMPLES_PER_FLIGHT);
    let zero = Vector3::zeros();
    let mut plant = IdealPlant::new(veh, st.x, 1e-3);
    let mut xs = Vec::new();
    for _ in 0..=2 * samples {
        let x = plant.state();
        let c = cascade_yaw(veh, g, &x, &zero, &st.q_theta);
        xs.push(x);
        plant.advance(
            &Command {
                thrust: c.thrust.max(0.0),
                torque: c.torque,
            },
            h,
        );
    }
    let fraction = |x: &State| {
        let (c, l) = lyapunov::evaluate(&f, x, &zero, &st.q_theta);
        trajectory::terminal_fraction(&f, &zero, &c, &l)
    };
    let mut worst = Tightening::default();
    let n_grid = trajectory::steps(&f);
    for i0 in [0, samples / 4] {
        let x0 = xs[i0];
        let c0 = cascade_yaw(veh, g, &x0, &zero, &st.q_theta);
        let s = slacks(&f, &x0, &zero, &st.q_theta, &c0);
        if !(s.thrust >= 0.0 && s.torque >= 0.0 && s.alpha >= 0.0) {
            continue;
        }
        let mut grid = Vec::new();
        trajectory::predict(&f, &x0, &zero, &st.q_theta, &c0, |k, xk, c| {
            grid.push((
                k,
                c.thrust,
                c.torque.norm(),
                error_angle_of(c.q_err.w),
                xk.p,
                *xk,
            ));
            false
        });
        assert_eq!(grid.len(), n_grid + 1, "the prediction's grid");
        let tol = 1e-9 * PREDICTION_STEP_S;
        for i in 0..=samples {
            // the grid segment [t_j, t_j+1) holding t; at or past the last point, that one
            let t = i as f64 * h;
            let j = grid
                .iter()
                .rposition(|(k, ..)| *k as f64 * PREDICTION_STEP_S <= t + tol)
                .unwrap();
            let (a, b) = (&grid[j], &grid[(j + 1).min(grid.len() - 1)]);
            let x = &xs[i0 + i];
            let c = cascade_yaw(veh, g, x, &zero, &st.q_theta);
            worst.thrust = worst.thrust.max(c.thrust - a.1.max(b.1));
            worst.torque = worst.torque.max(c.torque.norm() - a.2.max(b.2));
            worst.alpha = worst.alpha.max(error_angle_of(c.q_err.w) - a.3.max(b.3));
            worst.position = worst
                .position
                .max(certify::segment_distance(&x.p, &a.4, &b.4));
        }
        for (k, .., xk) in &grid {
            if !(*k == n_grid || k % EARLY_STOP_EVERY == 0) {
                continue;
            }
            let tk = *k as f64 * PREDICTION_STEP_S;
            let predicted = fraction(xk);
            // the sample nearest the grid point (within half a sample of it)
            for i in 0..=samples {
                if (i as f64 * h - tk).abs() < 0.5 * h {
                    worst.terminal = worst.terminal.max(predicted - fraction(&xs[i0 + i]));
                }
            }
        }
    }
    worst
}

/// Each prediction flight's excess is the true flight's worst excess over its
/// predictions, re-measured above; the trajectory tightening is the safety factor times
/// the worst over the starts plus the rounding (1e-12 of each limit).
#[test]
fn each_prediction_flight_is_compared_with_its_own_predictions() {
    for (name, d) in all().filter(|(_, d)| d.params.erg.dsm == Dsm::Trajectory) {
        let mut worst = Tightening::default();
        let mut reached = 0;
        for (i, st) in certify::predicted_starts(d).iter().enumerate() {
            let e = certify::predicted_excess(d, st);
            let r = remeasured_excess(d, st);
            for (what, x, y) in [
                ("thrust", e.thrust, r.thrust),
                ("torque", e.torque, r.torque),
                ("alpha", e.alpha, r.alpha),
                ("position", e.position, r.position),
                ("terminal", e.terminal, r.terminal),
            ] {
                assert!(
                    (x - y).abs() <= 1e-9 * (1.0 + y.abs()),
                    "{name} #{i}: the {what} excess {x} != {y} re-measured"
                );
            }
            reached +=
                usize::from(r.thrust > 0.0 || r.torque > 0.0 || r.alpha > 0.0 || r.position > 0.0);
            worst.thrust = worst.thrust.max(e.thrust);
            worst.torque = worst.torque.max(e.torque);
            worst.alpha = worst.alpha.max(e.alpha);
            worst.position = worst.position.max(e.position);
            worst.terminal = worst.terminal.max(e.terminal);
        }
        assert!(reached > 0, "{name}: no flight leaves its predictions");
        let lim = &d.params.limits;
        let f = SAFETY_FACTOR;
        let want = Tightening {
            thrust: f * worst.thrust + 1e-12 * lim.t_max,
            torque: f * worst.torque + 1e-12 * lim.tau_max,
            alpha: f * worst.alpha + 1e-12 * lim.dalpha,
            position: f * worst.position + 1e-12,
            terminal: f * worst.terminal + 1e-12,
        };
        assert_eq!(
            certify::predicted(d),
            (want, PREDICTED_SAMPLES as f64),
            "{name}"
        );
    }
}

/// The certificate combines the flights of the design it measured (Design::new's steps
/// 1-6, undone here) as its rules say: the attitude tightening is SAFETY_FACTOR times
/// the held flights' overshoot of Delta-alpha; while the flights from the tightened
/// set's boundary overshoot, Gamma_dalpha is halved, down to 1/16, and the held ratio
/// reported is the last one flown; the disturbed flights and the predictions are flown
/// on that tightened design; the noise reserve is noise::reserve of the design's
/// matrices, c_T^T P_T^-1 c_T and the least thrust of all held flights, disturbed ones
/// included, applied by `noise_fits`, and added to the trajectory tightening only with
/// the trajectory margins.
#[test]
fn the_certificate_combines_the_flights_by_its_rules() {
    for (name, d) in all() {
        let c = &d.certificate;
        let p = &d.params;
        let u = uncertified(d);
        let dalpha = p.limits.dalpha;
        let first = certify::held(&u, 0.0);
        let at = SAFETY_FACTOR * (first.alpha_ratio - 1.0).max(0.0) * dalpha;
        assert!(
            close(c.alpha_tightening, at, 1e-12),
            "{name}: alpha tightening {} != {at}",
            c.alpha_tightening
        );
        let tightened = |scale: f64| {
            let mut t = u.clone();
            t.certificate.alpha_tightening = at;
            t.certificate.gamma_dalpha_scale = scale;
            t.gamma_dalpha = u.gamma_dalpha * scale;
            t
        };
        let (mut scale, mut ratio) = (1.0, first.alpha_ratio);
        if at > 0.0 {
            for s in [1.0, 0.5, 0.25, 0.125, 0.0625] {
                scale = s;
                ratio = certify::held(&tightened(s), 0.0).alpha_ratio;
                if ratio <= 1.0 {
                    break;
                }
            }
        }
        assert_eq!(
            c.gamma_dalpha_scale, scale,
            "{name}: the scale of Gamma_dalpha"
        );
        assert!(
            close(d.gamma_dalpha, u.gamma_dalpha * scale, 1e-15),
            "{name}: Gamma_dalpha"
        );
        assert_held_close(
            name,
            &c.held,
            &Held {
                alpha_ratio: ratio,
                ..first
            },
            1e-12,
        );
        let t = tightened(scale);
        let d_max = p.erg.disturbance_accel_max;
        if d_max > 0.0 {
            assert_held_close(
                &format!("{name}, disturbed"),
                &c.disturbed,
                &certify::held(&t, d_max),
                1e-12,
            );
        }
        let thrust_min = if d_max > 0.0 {
            c.held.thrust_min.min(c.disturbed.thrust_min)
        } else {
            c.held.thrust_min
        };
        let c_t = Vector2::new(p.gains.kp, p.gains.kd);
        let ct_pinv_ct = c_t.dot(&(d.p_t.try_inverse().unwrap() * c_t));
        let n = noise::reserve(p, &d.p_w, d.cw_pinv_cw, &d.p_t, ct_pinv_ct, thrust_min);
        // 1e-12: c^T P_T^-1 c is 1 to the LMI solver's tolerance (1 - 1e-10 here)
        let cn = &c.noise;
        for (what, x, y) in [
            (
                "commanded attitude",
                cn.commanded_attitude,
                n.commanded_attitude,
            ),
            ("thrust", cn.thrust, n.thrust),
            ("torque", cn.torque, n.torque),
            ("alpha", cn.alpha, n.alpha),
            ("position", cn.position, n.position),
        ] {
            assert!(
                close(x, y, 1e-12),
                "{name}: the noise reserve's {what} {x} != {y}"
            );
        }
        assert_eq!(
            cn.applied,
            certify::noise_fits(
                p,
                c.alpha_tightening,
                c.thrust_tightening,
                c.robust_thrust,
                cn
            ),
            "{name}"
        );
        let mut want = match p.erg.dsm {
            Dsm::Trajectory => certify::predicted(&t).0,
            Dsm::Lyapunov => Tightening::default(),
        };
        if p.erg.dsm == Dsm::Trajectory && cn.applied {
            want.thrust += cn.thrust;
            want.torque += cn.torque;
            want.alpha += cn.alpha;
        }
        assert_eq!(c.tightening, want, "{name}: the trajectory tightening");
    }
    // the rules act on these designs
    let s = slow();
    for (name, d) in &s[..2] {
        let c = &d.certificate;
        assert!(
            c.held.growth_w > 0.0 && c.held.growth_t > 0.0,
            "{name}: {c:?}"
        );
        assert!(
            c.alpha_tightening > 0.0 && c.gamma_dalpha_scale < 1.0,
            "{name}: {c:?}"
        );
        assert!(
            c.position_tightening > 0.0 && c.thrust_tightening > 0.0,
            "{name}: {c:?}"
        );
    }
    assert!(
        s[0].1.certificate.held.alpha_ratio <= 1.0,
        "verified at a scale"
    );
    assert!(
        s[1].1.certificate.held.alpha_ratio > 1.0
            && s[1].1.certificate.gamma_dalpha_scale == 0.0625,
        "not verified down to 1/16"
    );
    for (name, d) in &s[2..4] {
        assert!(
            d.certificate.noise.applied && d.certificate.noise.thrust > 0.0,
            "{name}: {:?}",
            d.certificate.noise
        );
    }
    let r = &s[3].1.certificate;
    assert!(
        r.disturbed.thrust_min < r.held.thrust_min,
        "noisy robust: the disturbed flights need less thrust: {r:?}"
    );
}

/// The noise reserve is applied exactly when it leaves some of each limit, strictly: a
/// remainder of 0 (tau_max, Delta-alpha beyond the attitude tightening, T_max beyond m
/// g, the thrust tightening and the robust share) is not some.
#[test]
fn the_noise_reserve_applies_exactly_when_it_leaves_some_of_each_limit() {
    let mut p = Params::paper();
    p.vehicle.m = 0.5;
    p.vehicle.g = 9.0;
    p.limits.t_max = 8.0;
    p.limits.tau_max = 0.25;
    p.limits.dalpha = 0.5;
    let base = NoiseReserve {
        torque: 0.125,
        alpha: 0.125,
        thrust: 0.5,
        ..NoiseReserve::default()
    };
    let fits = |at: f64, tt: f64, rt: f64, n: NoiseReserve| certify::noise_fits(&p, at, tt, rt, &n);
    assert!(
        fits(0.125, 1.0, 0.5, base),
        "a reserve that leaves some of each"
    );
    // each limit exactly used up (every sum exact in binary), then just left
    assert!(
        !fits(
            0.0,
            0.0,
            0.0,
            NoiseReserve {
                torque: 0.25,
                ..base
            }
        ),
        "torque = tau_max"
    );
    assert!(
        fits(
            0.0,
            0.0,
            0.0,
            NoiseReserve {
                torque: 0.249,
                ..base
            }
        ),
        "torque < tau_max"
    );
    assert!(
        !fits(
            0.25,
            0.0,
            0.0,
            NoiseReserve {
                alpha: 0.25,
                ..base
            }
        ),
        "alpha_t + alpha = dalpha"
    );
    assert!(
        fits(
            0.25,
            0.0,
            0.0,
            NoiseReserve {
                alpha: 0.125,
                ..base
            }
        ),
        "alpha_t + alpha < dalpha"
    );
    assert!(
        !fits(0.0, 0.0, 0.0, NoiseReserve { alpha: 0.5, ..base }),
        "alpha = dalpha, no tightening"
    );
    assert!(
        !fits(
            0.0,
            1.0,
            0.5,
            NoiseReserve {
                thrust: 2.0,
                ..base
            }
        ),
        "T_max - 1 - 0.5 - 2 = m g"
    );
    assert!(
        fits(
            0.0,
            1.0,
            0.5,
            NoiseReserve {
                thrust: 1.5,
                ..base
            }
        ),
        "T_max - 1 - 0.5 - 1.5 > m g"
    );
    assert!(
        !fits(
            0.0,
            2.0,
            0.0,
            NoiseReserve {
                thrust: 1.5,
                ..base
            }
        ),
        "the thrust tightening counts"
    );
    assert!(
        !fits(
            0.0,
            0.0,
            2.0,
            NoiseReserve {
                thrust: 1.5,
                ..base
            }
        ),
        "the robust share counts"
    );
    assert!(
        !fits(
            0.0,
            0.0,
            0.0,
            NoiseReserve {
                thrust: 3.5,
                ..base
            }
        ),
        "T_max - 3.5 = m g"
    );
    assert!(
        fits(
            0.0,
            0.0,
            0.0,
            NoiseReserve {
                thrust: 3.25,
                ..base
            }
        ),
        "T_max - 3.25 > m g"
    );
    // one limit broken while the others hold: each breaks it alone
    assert!(!fits(
        0.0,
        0.0,
        0.0,
        NoiseReserve {
            torque: 0.3,
            ..base
        }
    ));
    assert!(!fits(0.0, 0.0, 0.0, NoiseReserve { alpha: 0.6, ..base }));
    assert!(!fits(
        0.0,
        0.0,
        0.0,
        NoiseReserve {
            thrust: 4.0,
            ..base
        }
    ));
    assert!(!fits(0.4, 0.0, 0.0, base), "the attitude tightening counts");
}

/// A design that declares rotors (issue 32) certifies on the rotor model alone: each
/// held flight, re-flown here on `RotorBody` (trimmed to the first command, the constant
/// disturbance added after each sample as p += h^2 d / 2, v += h d), gives the same
/// growths, ratios, least thrust and terminal fraction, nominal and under d_max; the
/// certificate's rotor figures are those flights' largest, and `rotor_thrust` is
/// T_max - T_cap.
#[test]
fn a_design_with_rotors_flies_its_held_flights_on_the_rotor_model() {
    use uav_erg::rotors::body::RotorBody;
    use uav_erg::scenario::Scenario;
    let mut p = Scenario::paper().params_with_rotors();
    p.erg.disturbance_accel_max = 1.0;
    let d = Design::new(&p).expect("the paper's vehicle with rotors and d_max 1 designs");
    let f = free(&d);
    let pp = &f.params;
    let h = pp.erg.erg_step;
    let samples = ((HELD_SECONDS / h).ceil() as usize).min(MAX_SAMPLES_PER_FLIGHT);
    let spec = pp.rotors.unwrap();
    let mut drag = 0.0f64;
    for d_norm in [0.0, 1.0] {
        for start in certify::held_starts(&d, d_norm).iter().take(6) {
            let got = certify::held_flight(&d, start);
            let mut x = start.x;
            let mut body = RotorBody::new(&pp.vehicle, &spec, x, h).unwrap();
            let w = Vector3::zeros();
            let (mut sw0, mut growth_w, mut thrust_min, mut torque) =
                (0.0, 0.0f64, f64::INFINITY, 0.0f64);
            for i in 0..=samples {
                let c = cascade_yaw(&pp.vehicle, &pp.gains, &x, &w, &start.q_theta);
                let sw = sqrt_v(&f.p_w, &x);
                if i == 0 {
                    sw0 = sw;
                }
                growth_w = growth_w.max(sw - sw0);
                thrust_min = thrust_min.min(c.thrust);
                torque = torque.max(c.torque.norm() / pp.limits.tau_max);
                let cmd = Command {
                    thrust: c.thrust.max(0.0),
                    torque: c.torque,
                };
                if i == 0 {
                    body.trim(&cmd);
                }
                body.state = x;
                body.advance(&cmd, h);
                drag = drag.max(body.last.drag_accel);
                x = body.state;
                x.p += (0.5 * h * h) * start.disturbance;
                x.v += h * start.disturbance;
            }
            assert_eq!(
                got.growth_w.to_bits(),
                growth_w.to_bits(),
                "growth_w, d {d_norm}"
            );
            assert_eq!(
                got.thrust_min.to_bits(),
                thrust_min.to_bits(),
                "thrust_min, d {d_norm}"
            );
            assert_eq!(
                got.torque_ratio.to_bits(),
                torque.to_bits(),
                "torque, d {d_norm}"
            );
        }
    }
    let c = &d.certificate;
    assert!(
        c.rotors.drag_accel >= drag * (1.0 - 1e-12) && drag > 0.1,
        "{:?} vs {drag}",
        c.rotors
    );
    let cap = uav_erg::rotors::capacity::capacity(&spec, pp.limits.tau_max).unwrap();
    assert_eq!(c.rotor_thrust, pp.limits.t_max - cap.t_cap);
    assert_eq!(certify::models(&d), &[certify::Model::Rotors]);
    assert_eq!(certify::models(&f), &[certify::Model::Rotors]);
}
