//! Certifying a design by flying it (SPEC section 15): the held-reference flights
//! ([`held`]) and the trajectory margins' predicted flights ([`predicted`]) that
//! measure a design's [`Certificate`] ([`certify`]), as the module docs of
//! [`super::certificate`] describe. These fly the ERG's own margins
//! ([`crate::erg::lyapunov`], [`crate::erg::trajectory`]), so they sit above the ERG;
//! the certificate's data, constants and guarantee table sit below it.

use super::certificate::{
    zoh_radius, Certificate, Held, RotorFigures, Tightening, HELD_SAMPLES, HELD_SAMPLES_DRAWN,
    HELD_SECONDS, MAX_SAMPLES_PER_FLIGHT, PREDICTED_SAMPLES, PREDICTED_SECONDS, SAFETY_FACTOR,
    SEED,
};
use super::noise::NoiseReserve;
use super::Design;
use crate::control::{cascade_yaw, error_angle_of};
use crate::erg::lyapunov::{self, quad};
use crate::erg::trajectory::{self, PREDICTION_STEP_S};
use crate::model::{Command, Dynamics, Plant, State};
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use crate::params::{Dsm, Params};
use crate::rng::SplitMix64;
use crate::rotors::body::RotorBody;
use nalgebra::{Matrix2, UnitQuaternion, Vector2, Vector3};

/// A random direction of the state space (see [`state_at`]): e, v and omega a unit
/// vector times a uniform draw in [0, 1), a unit rotation axis, a fraction `angle` in
/// [0, 1) of Delta-alpha, a yaw in [-pi, pi).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Direction {
    pub e: Vector3<f64>,
    pub v: Vector3<f64>,
    pub axis: Vector3<f64>,
    pub angle: f64,
    pub omega: Vector3<f64>,
    pub yaw: f64,
}

impl Direction {
    /// One draw (the order of the draws is part of the certificate's seed).
    pub fn draw(rng: &mut SplitMix64) -> Direction {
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

    /// The governed-flight stratum (every second start of the certificate's flights):
    /// the attitude near q_C and small rates, as in a governed flight, where the outer
    /// loop's levels bound the states and move q_C the fastest.
    fn governed(mut self) -> Direction {
        self.angle *= 0.02;
        self.omega *= 0.02;
        self
    }

    /// The settled-outer-loop stratum (the last third of the held flights' starts): the
    /// position and velocity errors near zero, the attitude and rates as drawn, so the
    /// state lies on the inner loop's boundary. The inner loop's push from there bounds
    /// how far sqrt(V_W) and sqrt(V_T) grow from any start (they are norms and the level
    /// sets of (43) are invariant), and one scale along random directions rarely lands
    /// there (docs/guarantees.md, "The held flights' sample").
    fn settled_outer(mut self) -> Direction {
        self.e *= 0.02;
        self.v *= 0.02;
        self
    }
}

/// The state at scale s along a direction, w = 0: e = s E d_e, v = s V d_v, the
/// attitude q_C rotated by s Delta-alpha d_angle about d_axis (body frame), omega =
/// s Omega d_omega, with E = a / kp and V = a / kd, a = (T_max - m g) / m, the errors
/// whose thrust along e3 is T_max, and Omega = tau_max / hd the rate whose damping
/// torque is tau_max.
/// Returns the state and the held yaw reference q_theta(yaw).
pub fn state_at(d: &Design, dir: &Direction, s: f64) -> (State, UnitQuaternion<f64>) {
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

/// One start of the certificate's flights: the state at the largest `scale` along
/// `direction` inside the margin's safe set (bisection: within s_max / 2^14 of its
/// boundary, or s_max), its held yaw reference and, for the held flights, a constant
/// disturbance acceleration.
#[derive(Debug, Clone, Copy)]
pub struct Start {
    pub direction: Direction,
    pub scale: f64,
    pub x: State,
    pub q_theta: UnitQuaternion<f64>,
    /// \[m/s^2\], added to p'' (0 for the nominal flights).
    pub disturbance: Vector3<f64>,
}

impl Start {
    fn at(d: &Design, direction: Direction, scale: f64, disturbance: Vector3<f64>) -> Start {
        let (x, q_theta) = state_at(d, &direction, scale);
        Start {
            direction,
            scale,
            x,
            q_theta,
            disturbance,
        }
    }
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

/// The design without walls and spheres (the sampled quantities do not depend on them),
/// its thrust limit the one the rotors produce ([`rotor_thrust`]: the prediction flights
/// start inside what the trajectory margins accept with it, as Gamma_T of the held
/// flights' Lyapunov set is computed with it by `Design::new`).
fn free(design: &Design) -> Design {
    let mut d = design.clone();
    d.params.walls.clear();
    d.params.spheres.clear();
    d.certificate.tightening = Tightening {
        thrust: rotor_thrust(&d.params),
        ..Tightening::default()
    };
    d
}

/// How far T_max lies above the thrust T_cap up to which the declared rotors produce the
/// torque ball (`rotors::capacity`) \[N\]: 0 without rotors or when T_cap >= T_max.
pub fn rotor_thrust(p: &Params) -> f64 {
    p.rotors
        .and_then(|r| crate::rotors::capacity::capacity(&r, p.limits.tau_max).ok())
        .map_or(0.0, |c| (p.limits.t_max - c.t_cap).max(0.0))
}

/// The plant model a certificate flight flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    /// The ideal rigid body of eq. 2 (RK4), the commands as the cascade gives them.
    Ideal,
    /// The declared rotors' model ([`crate::rotors::body`]: allocation, saturation,
    /// motor lag, rotor and parasitic drag), when `Params::rotors` is given.
    Rotors,
}

/// The models a design's certificate flies: the declared rotor model when the design
/// declares rotors (the plant flown is the plant certified: the trajectory margins then
/// predict with the rotors' drag, which the ideal body does not have), else the ideal
/// body.
pub fn models(d: &Design) -> &'static [Model] {
    if d.params.rotors.is_some() {
        &[Model::Rotors]
    } else {
        &[Model::Ideal]
    }
}

/// One sample of the true closed loop: (t, x, cascade output).
struct Flight<'a> {
    d: &'a Design,
    dynamics: Dynamics,
    /// RK4 sub-steps per controller sample (at most 1 ms each).
    sub: usize,
    /// A constant external acceleration.
    dist: Vector3<f64>,
    model: Model,
}

impl Flight<'_> {
    fn new(d: &Design, dist: Vector3<f64>, model: Model) -> Flight<'_> {
        let h = d.params.erg.erg_step;
        Flight {
            d,
            dynamics: Dynamics::new(&d.params.vehicle),
            sub: (h / 1e-3).ceil().max(1.0) as usize,
            dist,
            model,
        }
    }

    /// Fly `samples` controller samples from x with (w = 0, q_theta) held, unsaturated
    /// commands (saturated by the rotors on the rotor model), calling `visit(i, x_i,
    /// c_i)`; returns what the rotor model showed.
    fn fly(
        &self,
        x0: &State,
        q_theta: &UnitQuaternion<f64>,
        samples: usize,
        mut visit: impl FnMut(usize, &State, &crate::control::CascadeOutput),
    ) -> RotorFigures {
        let p = &self.d.params;
        let h = p.erg.erg_step;
        let dt = h / self.sub as f64;
        let mut x = *x0;
        let w = Vector3::zeros();
        let mut body = match (self.model, &p.rotors) {
            (Model::Rotors, Some(r)) => RotorBody::new(&p.vehicle, r, x, dt).ok(),
            _ => None,
        };
        let mut figures = RotorFigures::default();
        for i in 0..=samples {
            let c = cascade_yaw(&p.vehicle, &p.gains, &x, &w, q_theta);
            visit(i, &x, &c);
            let cmd = Command {
                thrust: c.thrust.max(0.0),
                torque: c.torque,
            };
            if let Some(b) = &mut body {
                if i == 0 {
                    b.trim(&cmd);
                }
                b.state = x;
                b.advance(&cmd, h);
                // the constant disturbance as on the ideal body, over the whole sample
                x = b.state;
                x.p += (0.5 * h * h) * self.dist;
                x.v += h * self.dist;
                figures = figures.max(RotorFigures {
                    drag_accel: b.last.drag_accel,
                    torque_shortfall: b.last.torque_shortfall,
                    thrust_shortfall: b.last.thrust_shortfall,
                });
                continue;
            }
            for _ in 0..self.sub {
                x = self.dynamics.rk4(&x, &cmd, dt);
                // a constant acceleration adds exactly d t^2 / 2 and d t
                x.p += (0.5 * dt * dt) * self.dist;
                x.v += dt * self.dist;
            }
        }
        figures
    }
}

/// The Lyapunov margins' safe set, without walls and spheres: every raw margin >= 0.
fn lyapunov_inside(d: &Design, x: &State, q_theta: &UnitQuaternion<f64>) -> bool {
    let (c, l) = lyapunov::evaluate(d, x, &Vector3::zeros(), q_theta);
    let r = lyapunov::raw(d, &c, &l);
    r.out >= 0.0 && r.inn >= 0.0 && r.tau >= 0.0 && r.thrust >= 0.0
}

/// The held-reference flights' starts (module docs): `HELD_SAMPLES` states on the
/// boundary of the Lyapunov margins' safe set (walls and spheres aside): of the first
/// `HELD_SAMPLES_DRAWN`, every second one of the governed-flight stratum, the others in
/// random directions; the rest of the settled-outer-loop stratum; each with a constant
/// disturbance of norm `d_norm` in a random direction (0: nominal).
pub fn held_starts(design: &Design, d_norm: f64) -> Vec<Start> {
    let d = free(design);
    let mut rng = SplitMix64::new(SEED ^ d_norm.to_bits());
    (0..HELD_SAMPLES)
        .map(|n| {
            let mut dir = Direction::draw(&mut rng);
            if n >= HELD_SAMPLES_DRAWN {
                dir = dir.settled_outer();
            } else if n % 2 == 1 {
                dir = dir.governed();
            }
            let dist = d_norm * Vector3::from(rng.unit3());
            let s = boundary(
                |s| {
                    let (x, qt) = state_at(&d, &dir, s);
                    lyapunov_inside(&d, &x, &qt)
                },
                2.0,
            );
            Start::at(&d, dir, s, dist)
        })
        .collect()
}

/// What one held-reference flight from `start` measures (`samples` 1): min(HELD_SECONDS
/// / erg_step, MAX_SAMPLES_PER_FLIGHT) controller samples of the true cascade, (w = 0,
/// q_theta) held, the disturbance added; the growths from the first sample, the ratios
/// and least thrust over all samples, the terminal fraction at the last; the worst over
/// the design's [`models`].
pub fn held_flight(design: &Design, start: &Start) -> Held {
    fly_held(&free(design), start).0
}

/// The worse of two measurements: the larger growths and ratios, the smaller least
/// thrust and terminal fraction.
fn worst(a: Held, b: &Held) -> Held {
    Held {
        samples: a.samples,
        growth_w: a.growth_w.max(b.growth_w),
        growth_t: a.growth_t.max(b.growth_t),
        thrust_ratio: a.thrust_ratio.max(b.thrust_ratio),
        thrust_min: a.thrust_min.min(b.thrust_min),
        torque_ratio: a.torque_ratio.max(b.torque_ratio),
        alpha_ratio: a.alpha_ratio.max(b.alpha_ratio),
        final_fraction: a.final_fraction.min(b.final_fraction),
    }
}

fn fly_held(d: &Design, start: &Start) -> (Held, RotorFigures) {
    let mut out = Held {
        samples: 1.0,
        thrust_min: f64::INFINITY,
        final_fraction: f64::INFINITY,
        ..Held::default()
    };
    let mut figures = RotorFigures::default();
    for &model in models(d) {
        let (h, f) = fly_held_on(d, start, model);
        out = worst(out, &h);
        figures = figures.max(f);
    }
    (out, figures)
}

fn fly_held_on(d: &Design, start: &Start, model: Model) -> (Held, RotorFigures) {
    let p = &d.params;
    let lim = p.limits;
    let samples = ((HELD_SECONDS / p.erg.erg_step).ceil() as usize).min(MAX_SAMPLES_PER_FLIGHT);
    let mut out = Held {
        samples: 1.0,
        thrust_min: f64::INFINITY,
        ..Held::default()
    };
    let flight = Flight::new(d, start.disturbance, model);
    let (mut sw0, mut st0) = (0.0, 0.0);
    let mut last = start.x;
    let figures = flight.fly(&start.x, &start.q_theta, samples, |i, x, c| {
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
    let (c, l) = lyapunov::evaluate(d, &last, &Vector3::zeros(), &start.q_theta);
    out.final_fraction = trajectory::terminal_fraction(d, &Vector3::zeros(), &c, &l);
    (out, figures)
}

/// The held-reference flights (module docs), with a constant disturbance of norm
/// `d_norm` in a random direction per sample (0: nominal): the maxima (growths, ratios)
/// and minima (terminal fraction, thrust) of [`held_flight`] over [`held_starts`].
pub fn held(design: &Design, d_norm: f64) -> Held {
    held_with_figures(design, d_norm).0
}

/// [`held`] and what the rotor model showed over its flights.
fn held_with_figures(design: &Design, d_norm: f64) -> (Held, RotorFigures) {
    let d = free(design);
    let mut out = Held {
        samples: HELD_SAMPLES as f64,
        final_fraction: f64::INFINITY,
        thrust_min: f64::INFINITY,
        ..Held::default()
    };
    let mut figures = RotorFigures::default();
    for start in held_starts(&d, d_norm) {
        let (h, f) = fly_held(&d, &start);
        out = worst(out, &h);
        figures = figures.max(f);
    }
    (out, figures)
}

/// Whether the trajectory margins accept x: every slack of its prediction >= 0.
fn accepted(d: &Design, x: &State, qt: &UnitQuaternion<f64>) -> bool {
    let c0 = cascade_yaw(&d.params.vehicle, &d.params.gains, x, &Vector3::zeros(), qt);
    let s = trajectory::slacks(d, x, &Vector3::zeros(), qt, &c0);
    s.thrust >= 0.0 && s.torque >= 0.0 && s.alpha >= 0.0
}

/// The prediction flights' starts (module docs): `PREDICTED_SAMPLES` states on the
/// boundary of the set the trajectory margins accept (walls and spheres aside), every
/// second one of the governed-flight stratum.
pub fn predicted_starts(design: &Design) -> Vec<Start> {
    let d = free(design);
    let mut rng = SplitMix64::new(SEED ^ 0x7472_616a);
    (0..PREDICTED_SAMPLES)
        .map(|n| {
            let mut dir = Direction::draw(&mut rng);
            if n % 2 == 1 {
                // large position and velocity errors bound these boundary states, not
                // the torque
                dir = dir.governed();
            }
            let s = boundary(
                |s| {
                    let (x, qt) = state_at(&d, &dir, s);
                    accepted(&d, &x, &qt)
                },
                4.0,
            );
            Start::at(&d, dir, s, Vector3::zeros())
        })
        .collect()
}

/// The worst excess of one true flight over its predictions (not yet times the safety
/// factor): the flight from `start` (2 min(PREDICTED_SECONDS, horizon_s) long) against
/// the predictions from its first sample and from the sample at a quarter of the span
/// (the inner loop settled: states as a governed flight has them), each that the margins
/// accept; at each sample t of a prediction's span, the true T and |tau| above the
/// larger, the true alpha~ above the larger of the two grid points around t, the
/// distance of p from the segment between them, and the terminal fraction below the
/// checked grid point t is nearest to, when t is the sample nearest that point.
pub fn predicted_excess(design: &Design, start: &Start) -> Tightening {
    excess(&free(design), start)
}

fn excess(d: &Design, start: &Start) -> Tightening {
    let mut worst = Tightening::default();
    for &model in models(d) {
        worst = worse(worst, &excess_on(d, start, model));
    }
    worst
}

/// The larger of two tightenings, each quantity on its own.
fn worse(a: Tightening, b: &Tightening) -> Tightening {
    Tightening {
        thrust: a.thrust.max(b.thrust),
        torque: a.torque.max(b.torque),
        alpha: a.alpha.max(b.alpha),
        position: a.position.max(b.position),
        terminal: a.terminal.max(b.terminal),
    }
}

fn excess_on(d: &Design, start: &Start, model: Model) -> Tightening {
    let p = &d.params;
    let h = p.erg.erg_step;
    let n_grid = trajectory::steps(d);
    let span = PREDICTED_SECONDS.min(p.erg.horizon_s);
    let samples = ((span / h).ceil() as usize).min(MAX_SAMPLES_PER_FLIGHT);
    let qt = start.q_theta;
    let mut worst = Tightening::default();
    // grid values of one prediction: (T, |tau|, q~_R, p, terminal fraction or NaN)
    let mut grid: Vec<(f64, f64, f64, Vector3<f64>, f64)> = Vec::with_capacity(n_grid + 1);
    // the true flight: (x, T, |tau|, alpha~) at every controller sample
    let mut truth: Vec<(State, f64, f64, f64)> = Vec::with_capacity(2 * samples + 1);
    Flight::new(d, Vector3::zeros(), model).fly(&start.x, &qt, 2 * samples, |_, x, c| {
        truth.push((*x, c.thrust, c.torque.norm(), error_angle_of(c.q_err.w)));
    });
    for frac in [0.0, 0.25] {
        let i0 = (frac * samples as f64) as usize;
        let x0 = truth[i0].0;
        if !accepted(d, &x0, &qt) {
            continue;
        }
        let c0 = cascade_yaw(&p.vehicle, &p.gains, &x0, &Vector3::zeros(), &qt);
        grid.clear();
        trajectory::predict(d, &x0, &Vector3::zeros(), &qt, &c0, |k, xk, c| {
            let frac = if k == n_grid || k % trajectory::EARLY_STOP_EVERY == 0 {
                let (cc, l) = lyapunov::evaluate(d, xk, &Vector3::zeros(), &qt);
                trajectory::terminal_fraction(d, &Vector3::zeros(), &cc, &l)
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
            // the terminal condition at the checked grid point nearest this sample, when
            // this is the sample nearest that grid point
            let near = ((t / PREDICTION_STEP_S + 0.5).floor() as usize).min(last);
            if !grid[near].4.is_nan()
                && ((near as f64 * PREDICTION_STEP_S / h + 0.5).floor() as usize) == i
            {
                let (cc, l) = lyapunov::evaluate(d, x, &Vector3::zeros(), &qt);
                let f = trajectory::terminal_fraction(d, &Vector3::zeros(), &cc, &l);
                worst.terminal = worst.terminal.max(grid[near].4 - f);
            }
        }
    }
    worst
}

/// The trajectory margins' tightening for this design (module docs) and the flights
/// compared: SAFETY_FACTOR times the worst [`predicted_excess`] over
/// [`predicted_starts`], plus the rounding of the compared values (1e-12 of each limit).
pub fn predicted(design: &Design) -> (Tightening, f64) {
    let d = free(design);
    let mut worst = Tightening::default();
    for start in predicted_starts(&d) {
        worst = worse(worst, &excess(&d, &start));
    }
    let (f, lim) = (SAFETY_FACTOR, &d.params.limits);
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

/// Distance from x to the segment [a, b] (pub for its test).
pub fn segment_distance(x: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let t = if l2 > 0.0 {
        ((x - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (x - (a + t * ab)).norm()
}

/// Whether the noise reserve is applied: it must leave some of tau_max and
/// Delta-alpha (beyond the attitude tightening) and a thrust above m g (beyond the
/// thrust tightening and the robust margin's share), strictly (design::noise: a small
/// remainder is a slow flight, not an unsafe one).
pub fn noise_fits(
    p: &Params,
    alpha_tightening: f64,
    thrust_tightening: f64,
    robust_thrust: f64,
    noise: &NoiseReserve,
) -> bool {
    noise.torque < p.limits.tau_max
        && alpha_tightening + noise.alpha < p.limits.dalpha
        && p.limits.t_max - thrust_tightening - robust_thrust - noise.thrust
            > p.vehicle.m * p.vehicle.g
}

/// The certificate of a design whose thresholds are not yet tightened (called by
/// [`super::Design::new`] between the paper's design and the tightening).
pub fn certify(design: &Design) -> Certificate {
    let p = &design.params;
    let (mut held_nominal, figures) = held_with_figures(design, 0.0);
    // the thrust above which the rotors cannot give the torque ball (rotors::capacity;
    // Design::new refuses a cap at or below m g before the flights)
    let rotor_thrust = rotor_thrust(p);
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
        applied: noise_fits(
            p,
            alpha_tightening,
            thrust_tightening + rotor_thrust,
            robust_thrust,
            &noise,
        ),
        ..noise
    };
    let (mut tightening, predicted_samples) = match p.erg.dsm {
        Dsm::Trajectory => predicted(design),
        Dsm::Lyapunov => (Tightening::default(), 0.0),
    };
    if p.erg.dsm == Dsm::Trajectory {
        tightening.thrust += rotor_thrust;
    }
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
        rotor_thrust,
        rotors: figures,
    }
}
