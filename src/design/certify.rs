//! Certifying a design by flying it (SPEC section 15): the held-reference flights
//! ([`held`]) and the trajectory margins' predicted flights ([`predicted`]) that
//! measure a design's [`Certificate`] ([`certify`]), as the module docs of
//! [`super::certificate`] describe. These fly the ERG's own margins
//! ([`crate::erg::lyapunov`], [`crate::erg::trajectory`]), so they sit above the ERG;
//! the certificate's data, constants and guarantee table sit below it.

use super::certificate::{
    zoh_radius, Certificate, Held, Tightening, HELD_SAMPLES, HELD_SECONDS, MAX_SAMPLES_PER_FLIGHT,
    PREDICTED_SAMPLES, PREDICTED_SECONDS, SAFETY_FACTOR, SEED,
};
use super::noise::NoiseReserve;
use super::Design;
use crate::control::{cascade_yaw, error_angle_of};
use crate::erg::lyapunov::{self, quad};
use crate::erg::trajectory::{self, PREDICTION_STEP_S};
use crate::model::{Command, Dynamics, State};
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use crate::params::Dsm;
use crate::rng::SplitMix64;
use nalgebra::{Matrix2, UnitQuaternion, Vector2, Vector3};

/// A random direction of the state space (see [`state_at`]).
#[derive(Debug, Clone, Copy)]
struct Direction {
    e: Vector3<f64>,
    v: Vector3<f64>,
    axis: Vector3<f64>,
    angle: f64,
    omega: Vector3<f64>,
    yaw: f64,
}

impl Direction {
    fn draw(rng: &mut SplitMix64) -> Direction {
        let unit = |rng: &mut SplitMix64| Vector3::from(rng.unit3()) * rng.uniform();
        let e = unit(rng);
        let v = unit(rng);
        let axis = Vector3::from(rng.unit3());
        let angle = rng.uniform();
        let omega = unit(rng);
        let yaw = rng.range(-core::f64::consts::PI, core::f64::consts::PI);
        Direction {
            e,
            v,
            axis,
            angle,
            omega,
            yaw,
        }
    }
}

/// The state at scale s along a direction, w = 0: e = s E d_e, v = s V d_v, the
/// attitude q_C rotated by s Delta-alpha d_angle about d_axis (body frame), omega =
/// s Omega d_omega, with E, V the errors at which the thrust reaches T_max and Omega
/// the rate at which the damping torque reaches tau_max.
fn state_at(d: &Design, dir: &Direction, s: f64) -> (State, UnitQuaternion<f64>) {
    let p = &d.params;
    let (veh, g, lim) = (&p.vehicle, &p.gains, &p.limits);
    let a = (lim.t_max - veh.m * veh.g) / veh.m;
    let q_theta = crate::model::yaw_quaternion(dir.yaw);
    let mut x = State::at_rest(s * (a / g.kp) * dir.e, dir.yaw);
    x.v = s * (a / g.kd) * dir.v;
    let c = cascade_yaw(veh, g, &x, &Vector3::zeros(), &q_theta);
    let tilt = UnitQuaternion::from_scaled_axis(dir.axis * (s * lim.dalpha * dir.angle));
    x.q = c.q_c * tilt;
    x.omega = s * (lim.tau_max / g.hd) * dir.omega;
    (x, q_theta)
}

/// The largest s in (0, s_max] with `inside(s)` (bisection; `inside(0)` is assumed).
fn boundary(mut inside: impl FnMut(f64) -> bool, s_max: f64) -> f64 {
    if inside(s_max) {
        return s_max;
    }
    let (mut lo, mut hi) = (0.0, s_max);
    for _ in 0..14 {
        let mid = 0.5 * (lo + hi);
        if inside(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The design without walls and spheres (the sampled quantities do not depend on them).
fn free(design: &Design) -> Design {
    let mut d = design.clone();
    d.params.walls.clear();
    d.params.spheres.clear();
    d.certificate.tightening = Tightening::default();
    d
}

/// One sample of the true closed loop: (t, x, cascade output).
struct Flight<'a> {
    d: &'a Design,
    dynamics: Dynamics,
    /// RK4 sub-steps per controller sample (at most 1 ms each).
    sub: usize,
    /// A constant external acceleration.
    dist: Vector3<f64>,
}

impl Flight<'_> {
    fn new(d: &Design, dist: Vector3<f64>) -> Flight<'_> {
        let h = d.params.erg.erg_step;
        Flight {
            d,
            dynamics: Dynamics::new(&d.params.vehicle),
            sub: (h / 1e-3).ceil().max(1.0) as usize,
            dist,
        }
    }

    /// Fly `samples` controller samples from x with (w = 0, q_theta) held, unsaturated
    /// commands, calling `visit(i, x_i, c_i)`.
    fn fly(
        &self,
        x0: &State,
        q_theta: &UnitQuaternion<f64>,
        samples: usize,
        mut visit: impl FnMut(usize, &State, &crate::control::CascadeOutput),
    ) {
        let p = &self.d.params;
        let h = p.erg.erg_step;
        let dt = h / self.sub as f64;
        let mut x = *x0;
        let w = Vector3::zeros();
        for i in 0..=samples {
            let c = cascade_yaw(&p.vehicle, &p.gains, &x, &w, q_theta);
            visit(i, &x, &c);
            let cmd = Command {
                thrust: c.thrust.max(0.0),
                torque: c.torque,
            };
            for _ in 0..self.sub {
                x = self.dynamics.rk4(&x, &cmd, dt);
                // a constant acceleration adds exactly d t^2 / 2 and d t
                x.p += (0.5 * dt * dt) * self.dist;
                x.v += dt * self.dist;
            }
        }
    }
}

/// The Lyapunov margins' safe set, without walls and spheres: every raw margin >= 0.
fn lyapunov_inside(d: &Design, x: &State, q_theta: &UnitQuaternion<f64>) -> bool {
    let (c, l) = lyapunov::evaluate(d, x, &Vector3::zeros(), q_theta);
    let r = lyapunov::raw(d, &c, &l);
    r.out >= 0.0 && r.inn >= 0.0 && r.tau >= 0.0 && r.thrust >= 0.0
}

/// The held-reference flights (module docs), with a constant disturbance of norm
/// `d_norm` in a random direction per sample (0: nominal).
pub fn held(design: &Design, d_norm: f64) -> Held {
    let d = free(design);
    let p = &d.params;
    let lim = p.limits;
    let mut rng = SplitMix64::new(SEED ^ d_norm.to_bits());
    let samples = ((HELD_SECONDS / p.erg.erg_step).ceil() as usize).min(MAX_SAMPLES_PER_FLIGHT);
    let mut out = Held {
        samples: HELD_SAMPLES as f64,
        final_fraction: f64::INFINITY,
        thrust_min: f64::INFINITY,
        ..Held::default()
    };
    for n in 0..HELD_SAMPLES {
        let mut dir = Direction::draw(&mut rng);
        if n % 2 == 1 {
            // as in a governed flight: the attitude near q_C, small rates; the outer
            // loop's levels bound these states and move q_C the fastest
            dir.angle *= 0.02;
            dir.omega *= 0.02;
        }
        let dist = d_norm * Vector3::from(rng.unit3());
        let s = boundary(
            |s| {
                let (x, qt) = state_at(&d, &dir, s);
                lyapunov_inside(&d, &x, &qt)
            },
            2.0,
        );
        let (x0, qt) = state_at(&d, &dir, s);
        let flight = Flight::new(&d, dist);
        let (mut sw0, mut st0) = (0.0, 0.0);
        let mut last = x0;
        flight.fly(&x0, &qt, samples, |i, x, c| {
            let (sw, st) = (
                quad(&d.p_w, &x.p, &x.v).sqrt(),
                quad(&d.p_t, &x.p, &x.v).sqrt(),
            );
            if i == 0 {
                (sw0, st0) = (sw, st);
            }
            out.growth_w = out.growth_w.max(sw - sw0);
            out.growth_t = out.growth_t.max(st - st0);
            out.thrust_ratio = out.thrust_ratio.max(c.thrust / lim.t_max);
            out.thrust_min = out.thrust_min.min(c.thrust);
            out.torque_ratio = out.torque_ratio.max(c.torque.norm() / lim.tau_max);
            out.alpha_ratio = out.alpha_ratio.max(error_angle_of(c.q_err.w) / lim.dalpha);
            last = *x;
        });
        let (c, l) = lyapunov::evaluate(&d, &last, &Vector3::zeros(), &qt);
        let f = trajectory::terminal_fraction(&d, &Vector3::zeros(), &c, &l);
        out.final_fraction = out.final_fraction.min(f);
    }
    out
}

/// The trajectory margins' tightening for this design (module docs) and the flights
/// compared.
pub fn predicted(design: &Design) -> (Tightening, f64) {
    let d = free(design);
    let p = &d.params;
    let h = p.erg.erg_step;
    let mut rng = SplitMix64::new(SEED ^ 0x7472_616a);
    let n_grid = trajectory::steps(&d);
    let span = PREDICTED_SECONDS.min(p.erg.horizon_s);
    let samples = ((span / h).ceil() as usize).min(MAX_SAMPLES_PER_FLIGHT);
    let mut worst = Tightening::default();
    let accepted = |x: &State, qt: &UnitQuaternion<f64>| {
        let c0 = cascade_yaw(&p.vehicle, &p.gains, x, &Vector3::zeros(), qt);
        let s = trajectory::slacks(&d, x, &Vector3::zeros(), qt, &c0);
        s.thrust >= 0.0 && s.torque >= 0.0 && s.alpha >= 0.0
    };
    // grid values of one prediction: (T, |tau|, q~_R, p, terminal fraction or NaN)
    let mut grid: Vec<(f64, f64, f64, Vector3<f64>, f64)> = Vec::with_capacity(n_grid + 1);
    // the true flight: (x, T, |tau|, alpha~) at every controller sample
    let mut truth: Vec<(State, f64, f64, f64)> = Vec::with_capacity(2 * samples + 1);
    for n in 0..PREDICTED_SAMPLES {
        let mut dir = Direction::draw(&mut rng);
        if n % 2 == 1 {
            // a governed flight's states: the attitude near q_C, the rates small (large
            // position and velocity errors bound these boundary states, not the torque)
            dir.angle *= 0.02;
            dir.omega *= 0.02;
        }
        let s = boundary(
            |s| {
                let (x, qt) = state_at(&d, &dir, s);
                accepted(&x, &qt)
            },
            4.0,
        );
        let (x0, qt) = state_at(&d, &dir, s);
        truth.clear();
        Flight::new(&d, Vector3::zeros()).fly(&x0, &qt, 2 * samples, |_, x, c| {
            truth.push((*x, c.thrust, c.torque.norm(), error_angle_of(c.q_err.w)));
        });
        // predictions from the boundary state and from states of its own flight (the
        // inner loop settled: states as a governed flight has them)
        for frac in [0.0, 0.25] {
            let i0 = (frac * samples as f64) as usize;
            let x0 = truth[i0].0;
            if !accepted(&x0, &qt) {
                continue;
            }
            let c0 = cascade_yaw(&p.vehicle, &p.gains, &x0, &Vector3::zeros(), &qt);
            grid.clear();
            trajectory::predict(&d, &x0, &Vector3::zeros(), &qt, &c0, |k, xk, c| {
                let frac = if k == n_grid || k % trajectory::EARLY_STOP_EVERY == 0 {
                    let (cc, l) = lyapunov::evaluate(&d, xk, &Vector3::zeros(), &qt);
                    trajectory::terminal_fraction(&d, &Vector3::zeros(), &cc, &l)
                } else {
                    f64::NAN
                };
                grid.push((c.thrust, c.torque.norm(), c.q_err.w, xk.p, frac));
                false
            });
            let last = grid.len() - 1;
            for (i, (x, thrust, torque, alpha)) in truth[i0..=i0 + samples].iter().enumerate() {
                let t = i as f64 * h;
                let j = ((t / PREDICTION_STEP_S + 1e-9).floor() as usize).min(last);
                let k = (j + 1).min(last);
                let (a, b) = (&grid[j], &grid[k]);
                worst.thrust = worst.thrust.max(thrust - a.0.max(b.0));
                worst.torque = worst.torque.max(torque - a.1.max(b.1));
                worst.alpha = worst.alpha.max(alpha - error_angle_of(a.2.min(b.2)));
                worst.position = worst.position.max(segment_distance(&x.p, &a.3, &b.3));
                // the terminal condition at the checked grid point nearest this sample
                let near = ((t / PREDICTION_STEP_S + 0.5).floor() as usize).min(last);
                if !grid[near].4.is_nan()
                    && (near as f64 * PREDICTION_STEP_S - t).abs() < 0.5 * h + 1e-12
                {
                    let (cc, l) = lyapunov::evaluate(&d, x, &Vector3::zeros(), &qt);
                    let f = trajectory::terminal_fraction(&d, &Vector3::zeros(), &cc, &l);
                    worst.terminal = worst.terminal.max(grid[near].4 - f);
                }
            }
        }
    }
    // SAFETY_FACTOR times the worst excess, plus the rounding of the compared values
    let (f, lim) = (SAFETY_FACTOR, &p.limits);
    let round = 1e-12;
    (
        Tightening {
            thrust: f * worst.thrust + round * lim.t_max,
            torque: f * worst.torque + round * lim.tau_max,
            alpha: f * worst.alpha + round * lim.dalpha,
            position: f * worst.position + round,
            terminal: f * worst.terminal + round,
        },
        PREDICTED_SAMPLES as f64,
    )
}

/// Distance from x to the segment [a, b].
fn segment_distance(x: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let t = if l2 > 0.0 {
        ((x - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (x - (a + t * ab)).norm()
}

/// The certificate of a design whose thresholds are not yet tightened (called by
/// [`super::Design::new`] between the paper's design and the tightening).
pub fn certify(design: &Design) -> Certificate {
    let p = &design.params;
    let mut held_nominal = held(design, 0.0);
    let overshoot = (held_nominal.alpha_ratio - 1.0).max(0.0) * p.limits.dalpha;
    let alpha_tightening = SAFETY_FACTOR * overshoot;
    let mut gamma_dalpha_scale = 1.0;
    let tightened = |scale: f64| {
        let mut d = design.clone();
        d.certificate.alpha_tightening = alpha_tightening;
        d.certificate.gamma_dalpha_scale = scale;
        d.gamma_dalpha = design.gamma_dalpha * scale;
        d
    };
    if alpha_tightening > 0.0 {
        // verify from the tightened set's boundary; halve Gamma_dalpha while it fails
        for _ in 0..=4 {
            let ratio = held(&tightened(gamma_dalpha_scale), 0.0).alpha_ratio;
            held_nominal.alpha_ratio = ratio;
            if ratio <= 1.0 || gamma_dalpha_scale < 0.1 {
                break;
            }
            gamma_dalpha_scale *= 0.5;
        }
    }
    let design = &tightened(gamma_dalpha_scale);
    let d_max = p.erg.disturbance_accel_max;
    let disturbed = if d_max > 0.0 {
        held(design, d_max)
    } else {
        Held::default()
    };
    let cw = design.cw_pinv_cw.sqrt();
    let c_t = Vector2::new(p.gains.kp, p.gains.kd);
    let lt = design.p_t.try_inverse().unwrap_or_else(Matrix2::zeros);
    let ct_q_ct = c_t.dot(&(lt * c_t)).sqrt();
    let m = p.vehicle.m;
    let robust_thrust = design
        .robust
        .map_or(0.0, |r| m * c_t.dot(&(r.lyap.q * c_t)).sqrt() * r.level);
    let thrust_min = if d_max > 0.0 {
        held_nominal.thrust_min.min(disturbed.thrust_min)
    } else {
        held_nominal.thrust_min
    };
    let noise = super::noise::reserve(
        p,
        &design.p_w,
        design.cw_pinv_cw,
        &design.p_t,
        ct_q_ct * ct_q_ct,
        thrust_min,
    );
    let thrust_tightening = SAFETY_FACTOR * m * ct_q_ct * held_nominal.growth_t;
    let noise = NoiseReserve {
        // the reserves must leave some of tau_max and Delta-alpha and a thrust above m g
        // (design::noise: a small remainder is a slow flight, not an unsafe one)
        applied: noise.torque < p.limits.tau_max
            && alpha_tightening + noise.alpha < p.limits.dalpha
            && p.limits.t_max - thrust_tightening - robust_thrust - noise.thrust > m * p.vehicle.g,
        ..noise
    };
    let (mut tightening, predicted_samples) = match p.erg.dsm {
        Dsm::Trajectory => predicted(design),
        Dsm::Lyapunov => (Tightening::default(), 0.0),
    };
    if p.erg.dsm == Dsm::Trajectory && noise.applied {
        // the predictions start from the measured state: the same reserves (module docs
        // of design::noise; the outer loop's P-norm error does not grow along (43)); the
        // walls and spheres carry the position reserve already (Design::tightened)
        tightening.thrust += noise.thrust;
        tightening.torque += noise.torque;
        tightening.alpha += noise.alpha;
    }
    let growth_w = held_nominal.growth_w;
    Certificate {
        zoh_radius: zoh_radius(design),
        held: held_nominal,
        disturbed,
        position_tightening: SAFETY_FACTOR * cw * growth_w,
        thrust_tightening,
        robust_thrust,
        predicted_samples,
        tightening,
        alpha_tightening,
        gamma_dalpha_scale,
        noise,
    }
}
