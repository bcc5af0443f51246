//! Per-design certificates (SPEC section 15): every number a margin depends on beyond
//! the paper's formulas, computed for the design's own vehicle, gains, limits, sample
//! period and horizon, and the guarantee table that says, constraint by constraint,
//! what argument the margins in use rest on.
//!
//! What is computed here, and why (README "Where the guarantees end"):
//! - **The sampled-data cascade** ([`zoh_radius`]): the controller holds (T, tau)
//!   over erg_step. Linearized at hover, each horizontal axis of the whole cascade
//!   (outer PD, thrust vectoring, inner PD) is the 4x4 map [`cascade_zoh_matrix`], the
//!   yaw axis the 2x2 [`zoh_matrix`]; every spectral radius must be below 1, else hover
//!   is unstable as sampled: the inner loop rings at erg_step 4.5 ms on the paper's
//!   vehicle (h hd / J = 2.07, radius 1.07), and an inner loop too slow for the outer
//!   one (Theorem 1's "hp sufficiently large" failing, e.g. hp 12.2, hd 5.49: a pole at
//!   hp / (2 hd) ~ 1.1 rad/s) diverges. Rigorous for the linearization; a radius >= 1
//!   is refused by [`super::Design::new`].
//! - **The cascade's excursion beyond the level sets of (43)** ([`held`]): P_W and P_T
//!   are Lyapunov matrices of the inclusion (43), which drops the gravity term
//!   g (I - R~) e3 and the skew part of R~ of the cascade (B.1) (erratum E11). From
//!   states sampled on the boundary of the Lyapunov margins' safe set (every margin of
//!   eq. 33-45 zero or positive, the largest such scale), the true closed loop (the
//!   ideal plant, RK4, the cascade held over erg_step, w held) is flown and the growth
//!   of sqrt(V_W) and sqrt(V_T) beyond their initial value measured. Walls and spheres
//!   are tightened by that growth in metres, T_max by it in newtons (times
//!   [`SAFETY_FACTOR`]). The same flights give the worst thrust, torque and attitude
//!   usage (Lemma 1, Prop. 2 and Theorem 1's coupling, sampled) and, with the robust
//!   margin, a second set under a constant disturbance of norm d_max.
//! - **The trajectory margins' tightening** ([`predicted`]): from states on the boundary
//!   of the set the prediction accepts (untightened; half of them with the attitude near
//!   q_C and small rates, as a governed flight has them, half in random directions) and
//!   from states later on their own flights, the true sampled-data closed loop against
//!   the prediction's grid values, between grid points; the worst excess times
//!   [`SAFETY_FACTOR`] is this design's [`Tightening`] (no constant tuned on one
//!   scenario). The terminal condition's tightening is measured at every checked grid
//!   point, as the margins use the best of them.
//!
//! Everything is deterministic ([`SEED`], fixed counts) and carried by the design blob
//! ([`Certificate::to_array`]), so a design loaded from data has the same table.

use super::noise::NoiseReserve;
use super::Design;
use crate::control::{cascade_yaw, error_angle_of};
use crate::erg::lyapunov::{self, quad};
use crate::erg::trajectory::{self, Tightening, PREDICTION_STEP_S};
use crate::model::{Command, Dynamics, State};
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use crate::params::Dsm;
use crate::rng::SplitMix64;
use alloc::collections::BTreeMap;
use nalgebra::{Matrix2, UnitQuaternion, Vector2, Vector3};
use serde::Serialize;

/// Seed of every sample drawn here.
pub const SEED: u64 = 0x5eed_0018;
/// Initial states sampled on the Lyapunov safe set's boundary.
pub const HELD_SAMPLES: usize = 32;
/// Initial states sampled on the boundary of the set the prediction accepts.
pub const PREDICTED_SAMPLES: usize = 16;
/// How long each held-reference flight lasts \[s\].
pub const HELD_SECONDS: f64 = 2.0;
/// The longest stretch of a prediction compared with the true loop \[s\].
pub const PREDICTED_SECONDS: f64 = 3.0;
/// Controller samples one sampled flight may take (a bound on the design's cost).
pub const MAX_SAMPLES_PER_FLIGHT: usize = 4000;
/// Every sampled bound is applied times this factor.
pub const SAFETY_FACTOR: f64 = 1.5;
/// Largest accepted spectral radius of the sampled-data inner loop.
pub const ZOH_RADIUS_MAX: f64 = 1.0;

/// What a guarantee rests on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Follows from a stated theorem whose assumptions the design checked.
    Proved,
    /// A bound measured for this design (seed, samples, worst ratio given).
    Sampled,
    /// No argument covers it (the basis says why).
    NotCovered,
}

impl Status {
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Proved => "proved",
            Status::Sampled => "sampled",
            Status::NotCovered => "not_covered",
        }
    }
}

/// One row of the guarantee table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Guarantee {
    /// `thrust`, `torque`, `attitude`, `wall[k]`, `sphere[k]` (1-based), `terminal`,
    /// `small_gain_theorem1`, `sampled_data_cascade`, or a declared disturbance.
    pub constraint: String,
    /// `lyapunov`, `trajectory` or `robust`.
    pub margin: String,
    pub status: Status,
    /// The theorem, lemma or equation and its assumptions, or why not covered.
    pub basis: String,
    /// The numbers the basis quotes.
    pub numbers: BTreeMap<String, f64>,
}

impl Guarantee {
    pub fn new(constraint: &str, margin: &str, status: Status, basis: &str) -> Guarantee {
        Guarantee {
            constraint: constraint.into(),
            margin: margin.into(),
            status,
            basis: basis.into(),
            numbers: BTreeMap::new(),
        }
    }

    /// This row with one more number.
    pub fn with(mut self, name: &str, value: f64) -> Guarantee {
        self.numbers.insert(name.into(), value);
        self
    }
}

/// The held-reference flights' measurements (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Held {
    /// Flights flown.
    pub samples: f64,
    /// Largest growth of sqrt(V_W) and sqrt(V_T) beyond their initial value.
    pub growth_w: f64,
    pub growth_t: f64,
    /// Largest T / T_max, |tau| / tau_max, alpha~ / Delta-alpha of any sample.
    pub thrust_ratio: f64,
    pub torque_ratio: f64,
    pub alpha_ratio: f64,
    /// The smallest normalized Lyapunov margin at a flight's end (> 0: every flight
    /// went inside the safe set: the coupling of Theorem 1, sampled).
    pub final_fraction: f64,
    /// The smallest commanded thrust of any sample \[N\] (the noise's turn of q_C,
    /// `design::noise`).
    pub thrust_min: f64,
}

impl Held {
    const WORDS: usize = 8;
    fn to_array(self) -> [f64; Self::WORDS] {
        [
            self.samples,
            self.growth_w,
            self.growth_t,
            self.thrust_ratio,
            self.torque_ratio,
            self.alpha_ratio,
            self.final_fraction,
            self.thrust_min,
        ]
    }
    fn from_array(a: &[f64]) -> Held {
        Held {
            samples: a[0],
            growth_w: a[1],
            growth_t: a[2],
            thrust_ratio: a[3],
            torque_ratio: a[4],
            alpha_ratio: a[5],
            final_fraction: a[6],
            thrust_min: a[7],
        }
    }
}

/// A design's certificate: the numbers its margins use beyond the paper's formulas and
/// the measurements the guarantee table quotes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Certificate {
    /// Spectral radius of the sampled-data inner loop ([`zoh_radius`]).
    pub zoh_radius: f64,
    /// Nominal held-reference flights.
    pub held: Held,
    /// The same under a constant disturbance of norm d_max (robust margin; zero otherwise).
    pub disturbed: Held,
    /// Walls and spheres are tightened by this \[m\] (SAFETY_FACTOR sqrt(c_W^T P_W^-1 c_W)
    /// growth_w), on top of the robust margin's bound.
    pub position_tightening: f64,
    /// T_max is reduced by this in Gamma_T \[N\] (the excursion of V_T, times SAFETY_FACTOR).
    pub thrust_tightening: f64,
    /// The robust margin's share of the thrust: m sqrt(c_T^T Q c_T) s_d \[N\] (0 without).
    pub robust_thrust: f64,
    /// Prediction flights compared (trajectory margins; 0 otherwise).
    pub predicted_samples: f64,
    /// The trajectory margins' tightening (zero with the Lyapunov margins).
    pub tightening: Tightening,
    /// The Lyapunov margins enforce phi_In(V_In) <= Delta-alpha minus this \[rad\]:
    /// SAFETY_FACTOR times the attitude overshoot the held-reference flights showed
    /// beyond Delta-alpha (0 when none), verified by a second set of flights.
    pub alpha_tightening: f64,
    /// Gamma_dalpha (eq. 32) is chi_Out(Delta-alpha) times this (1, or halved until the
    /// held-reference flights keep alpha~ <= Delta-alpha: a slow inner loop lets q_C
    /// move faster than Theorem 1's 'hp sufficiently large' allows; at most 4 halvings).
    pub gamma_dalpha_scale: f64,
    /// The margins reserved for the declared sensing noise ([`super::noise`]).
    pub noise: NoiseReserve,
}

/// Words of [`Certificate::to_array`].
pub const CERTIFICATE_WORDS: usize = 7 + 2 * Held::WORDS + 5 + NoiseReserve::WORDS;
/// Where the last words start: alpha_tightening, gamma_dalpha_scale, the noise reserve.
const TAIL: usize = 10 + 2 * Held::WORDS;

impl Certificate {
    /// The certificate as words, in a fixed order (the design blob's `certificate`).
    pub fn to_array(&self) -> [f64; CERTIFICATE_WORDS] {
        let mut a = [0.0; CERTIFICATE_WORDS];
        a[0] = self.zoh_radius;
        a[1] = self.position_tightening;
        a[2] = self.thrust_tightening;
        a[3] = self.robust_thrust;
        a[4] = self.predicted_samples;
        let t = &self.tightening;
        a[5..10].copy_from_slice(&[t.thrust, t.torque, t.alpha, t.position, t.terminal]);
        a[10..10 + Held::WORDS].copy_from_slice(&self.held.to_array());
        a[10 + Held::WORDS..10 + 2 * Held::WORDS].copy_from_slice(&self.disturbed.to_array());
        a[TAIL] = self.alpha_tightening;
        a[TAIL + 1] = self.gamma_dalpha_scale;
        a[TAIL + 2..].copy_from_slice(&self.noise.to_array());
        a
    }

    /// [`Certificate::to_array`] read back.
    pub fn from_array(a: &[f64; CERTIFICATE_WORDS]) -> Certificate {
        Certificate {
            zoh_radius: a[0],
            position_tightening: a[1],
            thrust_tightening: a[2],
            robust_thrust: a[3],
            predicted_samples: a[4],
            tightening: Tightening {
                thrust: a[5],
                torque: a[6],
                alpha: a[7],
                position: a[8],
                terminal: a[9],
            },
            held: Held::from_array(&a[10..10 + Held::WORDS]),
            disturbed: Held::from_array(&a[10 + Held::WORDS..10 + 2 * Held::WORDS]),
            alpha_tightening: a[TAIL],
            gamma_dalpha_scale: a[TAIL + 1],
            noise: NoiseReserve::from_array(&a[TAIL + 2..]),
        }
    }
}

/// The map x+ = M x of one axis of the inner loop linearized at hover, the PD torque
/// held over h: J omega' = tau, q' = omega / 2, tau = -hp q - hd omega at the sample.
pub fn zoh_matrix(j: f64, hp: f64, hd: f64, h: f64) -> Matrix2<f64> {
    let (a, b) = (h * hd / j, h * h * hp / (4.0 * j));
    Matrix2::new(1.0 - b, 0.5 * h - 0.25 * h * a, -h * hp / j, 1.0 - a)
}

/// Spectral radius of a real 2x2 matrix.
fn radius2(m: &Matrix2<f64>) -> f64 {
    let (tr, det) = (m.trace(), m.determinant());
    let disc = 0.25 * tr * tr - det;
    if disc >= 0.0 {
        let s = disc.sqrt();
        (0.5 * tr + s).abs().max((0.5 * tr - s).abs())
    } else {
        det.abs().sqrt()
    }
}

/// The hover linearization of one horizontal axis of the whole cascade with the
/// controller's zero-order hold: states (e, v, phi, omega), e' = v, v' = -g phi,
/// phi' = omega, J omega' = tau, tau = -hp/2 (phi - (kp e + kd v)/g) - hd omega held
/// over h (the outer loop's commanded tilt phi_C = (kp e + kd v)/g at hover, the inner
/// loop's q~_I = (phi - phi_C)/2). The plant is a chain of integrators (A^4 = 0), so
/// the discretization below is exact.
pub fn cascade_zoh_matrix(
    j: f64,
    g: &crate::params::Gains,
    grav: f64,
    h: f64,
) -> nalgebra::Matrix4<f64> {
    use nalgebra::{Matrix4, RowVector4, Vector4};
    let a = Matrix4::new(
        0.0, 1.0, 0.0, 0.0, //
        0.0, 0.0, -grav, 0.0, //
        0.0, 0.0, 0.0, 1.0, //
        0.0, 0.0, 0.0, 0.0,
    );
    let b = Vector4::new(0.0, 0.0, 0.0, 1.0 / j);
    let (a2, i4) = (a * a, Matrix4::identity());
    let a3 = a2 * a;
    let phi = i4 + a * h + a2 * (h * h / 2.0) + a3 * (h * h * h / 6.0);
    let gam = (i4 * h + a * (h * h / 2.0) + a2 * (h * h * h / 6.0) + a3 * (h.powi(4) / 24.0)) * b;
    let k = RowVector4::new(
        0.5 * g.hp * g.kp / grav,
        0.5 * g.hp * g.kd / grav,
        -0.5 * g.hp,
        -g.hd,
    );
    phi + gam * k
}

/// Spectral radius of a real 4x4 matrix (its complex eigenvalues, by a Schur
/// decomposition with a bounded number of iterations: +inf if it does not converge,
/// which refuses the design rather than hang).
fn radius4(m: &nalgebra::Matrix4<f64>) -> f64 {
    match nalgebra::linalg::Schur::try_new(*m, 1e-15, 2000) {
        Some(schur) => schur
            .complex_eigenvalues()
            .iter()
            .map(|z| (z.re * z.re + z.im * z.im).sqrt())
            .fold(0.0, |a: f64, b| if b.is_nan() || b > a { b } else { a }),
        None => f64::INFINITY,
    }
}

/// The spectral radius of the sampled-data cascade linearized at hover: the largest of
/// the horizontal axes' [`cascade_zoh_matrix`] and the yaw axis' [`zoh_matrix`] over J's
/// principal moments, and of the vertical loop (e'' = -kp e - kd v, u held). Below 1:
/// hover is locally exponentially stable for the controller as sampled (Lyapunov's
/// indirect method); the paper's continuous-time analysis needs this and assumes it.
pub fn zoh_radius(design: &Design) -> f64 {
    let p = &design.params;
    let (g, h, grav) = (&p.gains, p.erg.erg_step, p.vehicle.g);
    let eig = nalgebra::SymmetricEigen::new(p.vehicle.j).eigenvalues;
    let vertical = Matrix2::new(
        1.0 - 0.5 * g.kp * h * h,
        h - 0.5 * g.kd * h * h,
        -g.kp * h,
        1.0 - g.kd * h,
    );
    eig.iter()
        .map(|&j| {
            let horizontal = radius4(&cascade_zoh_matrix(j, g, grav, h));
            horizontal.max(radius2(&zoh_matrix(j, g.hp, g.hd, h)))
        })
        .fold(
            radius2(&vertical),
            |a: f64, b| if b.is_nan() || b > a { b } else { a },
        )
}

/// The largest erg_step whose sampled-data cascade has a radius below 1 (bisection;
/// 0 if none).
pub fn erg_step_limit(design: &Design) -> f64 {
    let mut d = design.clone();
    let (mut lo, mut hi) = (0.0, 0.2);
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        d.params.erg.erg_step = mid;
        if zoh_radius(&d) < ZOH_RADIUS_MAX {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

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

/// The guarantee table of a (tightened) design: one row per constraint in force and
/// margin kind in use, the small-gain condition and the sampled-data inner loop.
pub fn guarantees(design: &Design) -> Vec<Guarantee> {
    let p = &design.params;
    let c = &design.certificate;
    let lim = &p.limits;
    let kind = match p.erg.dsm {
        Dsm::Lyapunov => "lyapunov",
        Dsm::Trajectory => "trajectory",
    };
    let h = &c.held;
    let held_note = "held-reference flights of the true cascade (B.1) (ideal plant, RK4, the cascade held over erg_step) from the boundary of the Lyapunov margins' safe set";
    let sampled_if = |ok: bool| {
        if ok {
            Status::Sampled
        } else {
            Status::NotCovered
        }
    };
    let tol = 1.0 + 1e-9;
    let mut rows = Vec::new();
    let seed = SEED as f64;
    rows.push(
        Guarantee::new(
            "sampled_data_cascade",
            kind,
            if c.zoh_radius < ZOH_RADIUS_MAX { Status::Proved } else { Status::NotCovered },
            "local exponential stability of hover for the cascade as sampled (Lyapunov's indirect method): the linearization with (T, tau) held over erg_step (exact discretization, zoh_radius) has spectral radius < 1 on every axis; a radius >= 1 is refused",
        )
        .with("spectral_radius", c.zoh_radius)
        .with("erg_step_s", p.erg.erg_step)
        .with("erg_step_limit_s", erg_step_limit(design)),
    );
    rows.push(
        Guarantee::new(
            "small_gain_theorem1",
            kind,
            sampled_if(h.final_fraction > 0.0),
            &format!("Theorem 1 asks hp 'sufficiently large'; no analytic small-gain bound is derived. Sampled: every {held_note} ends strictly inside the safe set (smallest normalized margin at the end > 0)"),
        )
        .with("samples", h.samples)
        .with("seed", seed)
        .with("flight_s", HELD_SECONDS)
        .with("smallest_final_fraction", h.final_fraction),
    );
    // thrust
    let noise = c.noise.in_force();
    let t_eff = lim.t_max - c.thrust_tightening - c.robust_thrust - noise.thrust;
    let thrust_basis = match p.erg.dsm {
        Dsm::Lyapunov => "eq. 44-45: V_T <= Gamma_T gives T <= T_max exactly (T = m |kp e + kd v + g e3|); the level sets of P_T are invariant for (43) (LMI, E2), the cascade's growth of sqrt(V_T) beyond them (gravity and skew of R~, E11) sampled and subtracted from T_max",
        Dsm::Trajectory => "the predicted thrust's maximum plus this design's sampled tightening (the true sampled-data loop between grid points) below T_max; the terminal set is the Lyapunov margins' (their thrust row)",
    };
    rows.push(
        Guarantee::new(
            "thrust",
            kind,
            sampled_if(t_eff > p.vehicle.m * p.vehicle.g),
            thrust_basis,
        )
        .with("T_max_N", lim.t_max)
        .with("T_max_effective_N", t_eff)
        .with("thrust_tightening_N", c.thrust_tightening)
        .with("trajectory_tightening_N", c.tightening.thrust)
        .with("noise_reserve_N", noise.thrust)
        .with("samples", h.samples)
        .with("seed", seed)
        .with("worst_ratio", h.thrust_ratio),
    );
    rows.push(
        Guarantee::new(
            "torque",
            kind,
            sampled_if(h.torque_ratio <= tol && c.tightening.torque < lim.tau_max),
            &format!("Lemma 1 (eq. 35-38, E3) with Gamma_tau found by sampling the boundary |tau| = tau_max; the {held_note} keep |tau| <= tau_max (worst ratio){}", if kind == "trajectory" { "; the prediction's maximum plus this design's sampled tightening below tau_max" } else { "" }),
        )
        .with("tau_max_Nm", lim.tau_max)
        .with("gamma_tau", design.gamma_tau)
        .with("trajectory_tightening_Nm", c.tightening.torque)
        .with("noise_reserve_Nm", noise.torque)
        .with("samples", h.samples)
        .with("seed", seed)
        .with("worst_ratio", h.torque_ratio),
    );
    rows.push(
        Guarantee::new(
            "attitude",
            kind,
            sampled_if(h.alpha_ratio <= tol && c.tightening.alpha < lim.dalpha),
            &format!("eq. 19-21, 32-34 with the corrected bound of E1 (gravity and skew included, proved for q_C constant, Prop. 2); q_C moves with the outer loop (Theorem 1's coupling): the {held_note} keep alpha~ <= Delta-alpha (worst ratio; the margins enforce phi_In <= Delta-alpha minus the sampled overshoot, alpha_tightening)"),
        )
        .with("dalpha_deg", lim.dalpha.to_degrees())
        .with("alpha_tightening_deg", c.alpha_tightening.to_degrees())
        .with("gamma_dalpha_scale", c.gamma_dalpha_scale)
        .with("trajectory_tightening_deg", c.tightening.alpha.to_degrees())
        .with("noise_reserve_deg", noise.alpha.to_degrees())
        .with("samples", h.samples)
        .with("seed", seed)
        .with("worst_ratio", h.alpha_ratio),
    );
    let pos_basis = match p.erg.dsm {
        Dsm::Lyapunov => "eq. 47-49 (52 for spheres, E5, E9): V_W <= Gamma_W(w) keeps p on the admissible side for (43); the cascade's growth of sqrt(V_W) beyond the level set (gravity and skew of R~, E11) sampled and the constraint tightened by it",
        Dsm::Trajectory => "the predicted path's smallest distance minus this design's sampled position tightening (true loop against the grid segments); the terminal set is the Lyapunov margins' (tightened as theirs)",
    };
    for (i, _) in p.walls.iter().enumerate() {
        rows.push(position_row(
            &format!("wall[{}]", i + 1),
            kind,
            pos_basis,
            c,
            seed,
        ));
    }
    for (j, _) in p.spheres.iter().enumerate() {
        rows.push(position_row(
            &format!("sphere[{}]", j + 1),
            kind,
            pos_basis,
            c,
            seed,
        ));
    }
    if !p.noise.is_zero() {
        let n = &p.noise;
        let k = super::noise::NOISE_QUANTILE;
        rows.push(
            Guarantee::new(
                "sensing_noise",
                kind,
                if c.noise.applied { Status::Proved } else { Status::NotCovered },
                &format!("{}the declared Gaussian measurement noise, each 3-axis vector bounded at {k} sigma in norm (probability {:.1e} per sample and vector of exceeding it; the outer loop's noise-driven deviation at {k} sigma of its stationary covariance): the margins see x + n, the constraints bind x; walls and spheres moved, T_max, tau_max and Delta-alpha reduced by the reserves (design::noise: P-norm triangle inequality for the outer loop (43), the Lipschitz bounds of eq. 14 for the inner loop, the commanded attitude turned by at most delta_C = asin(m |a_n| / T_min), T_min sampled); the thrust, torque, attitude, wall and sphere rows keep their own status", if c.noise.applied { "" } else { "the reserves do not fit (nothing of tau_max or Delta-alpha, or no thrust above m g, would be left): the design flies without them; " }, super::noise::PER_SAMPLE_EXCEEDANCE),
            )
            .with("commanded_attitude_jitter_deg", c.noise.commanded_attitude.to_degrees())
            .with("thrust_min_N", c.held.thrust_min)
            .with("quantile_sigma", k)
            .with("sigma_p_m", n.sigma_p)
            .with("sigma_v_mps", n.sigma_v)
            .with("sigma_attitude_deg", n.sigma_attitude.to_degrees())
            .with("sigma_omega_radps", n.sigma_omega)
            .with("thrust_reserve_N", c.noise.thrust)
            .with("torque_reserve_Nm", c.noise.torque)
            .with("attitude_reserve_deg", c.noise.alpha.to_degrees())
            .with("position_reserve_m", c.noise.position),
        );
    }
    if p.erg.dsm == Dsm::Trajectory {
        rows.push(
            Guarantee::new(
                "terminal",
                kind,
                Status::Sampled,
                "the best checked grid point's normalized Lyapunov margin minus this design's sampled terminal tightening (measured at every checked point, as used) >= 0; the set is the Lyapunov margins' invariant set (their rows)",
            )
            .with("tightening", c.tightening.terminal)
            .with("samples", c.predicted_samples)
            .with("seed", seed),
        );
    }
    if let Some(r) = &design.robust {
        let dh = &c.disturbed;
        let robust_basis = "the outer loop with an acceleration |d - d^| <= d_max (the observer's residual, jumps included: the observer starts at d^ = 0): s' <= -lambda s + sqrt(P_22) d_max on (43), the invariant level s_d";
        for (i, _) in p.walls.iter().enumerate() {
            rows.push(robust_position_row(
                &format!("wall[{}]", i + 1),
                robust_basis,
                r,
            ));
        }
        for (j, _) in p.spheres.iter().enumerate() {
            rows.push(robust_position_row(
                &format!("sphere[{}]", j + 1),
                robust_basis,
                r,
            ));
        }
        rows.push(
            Guarantee::new("thrust", "robust", sampled_if(t_eff > p.vehicle.m * p.vehicle.g), &format!("{robust_basis}: |kp e + kd v| grows by at most sqrt(c_T^T Q c_T) s_d, subtracted from T_max (refused when nothing is left above m g)"))
                .with("d_max", r.d_max)
                .with("robust_thrust_N", c.robust_thrust)
                .with("T_max_effective_N", t_eff),
        );
        rows.push(
            Guarantee::new("torque", "robust", sampled_if(dh.torque_ratio <= tol), "held-reference flights as the nominal rows, under a constant disturbance of norm d_max in a random direction per flight")
                .with("d_max", r.d_max)
                .with("samples", dh.samples)
                .with("seed", seed)
                .with("worst_ratio", dh.torque_ratio),
        );
        rows.push(
            Guarantee::new("attitude", "robust", sampled_if(dh.alpha_ratio <= tol), "held-reference flights as the nominal rows, under a constant disturbance of norm d_max in a random direction per flight")
                .with("d_max", r.d_max)
                .with("samples", dh.samples)
                .with("seed", seed)
                .with("worst_ratio", dh.alpha_ratio),
        );
    }
    if !c.noise.applied && !p.noise.is_zero() {
        for g in rows.iter_mut().filter(|g| {
            ["thrust", "torque", "attitude"].contains(&g.constraint.as_str())
                || g.constraint.starts_with("wall[")
                || g.constraint.starts_with("sphere[")
        }) {
            g.status = Status::NotCovered;
            g.basis = format!(
                "the sensing noise's reserves do not fit (row sensing_noise); was: {}",
                g.basis
            );
        }
    }
    if h.final_fraction <= 0.0 {
        // every sampled row rests on the held flights settling inside the safe set
        for g in rows.iter_mut().filter(|g| g.status == Status::Sampled) {
            g.status = Status::NotCovered;
            g.basis = format!(
                "the held-reference flights do not all end inside the safe set (small_gain_theorem1 not covered), so the sampled argument does not hold; was: {}",
                g.basis
            );
        }
    }
    crate::erg::fast::annotate(p, &mut rows);
    rows
}

fn position_row(name: &str, kind: &str, basis: &str, c: &Certificate, seed: f64) -> Guarantee {
    Guarantee::new(name, kind, Status::Sampled, basis)
        .with("position_tightening_m", c.position_tightening)
        .with("trajectory_tightening_m", c.tightening.position)
        .with("noise_reserve_m", c.noise.in_force().position)
        .with("samples", c.held.samples)
        .with("seed", seed)
        .with("growth_sqrt_v_w", c.held.growth_w)
}

fn robust_position_row(name: &str, basis: &str, r: &super::robust::RobustMargin) -> Guarantee {
    Guarantee::new(
        name,
        "robust",
        Status::Sampled,
        &format!("{basis}: the constraint tightened by b = sqrt(c_W^T P^-1 c_W) s_d; derived on (43), whose dropped terms are the nominal row's sampled tightening"),
    )
    .with("d_max", r.d_max)
    .with("lambda", r.lambda)
    .with("bound_m", r.bound)
}

/// Which margins fly: `lyapunov` or `trajectory`, plus `+robust` with the robust margin
/// (summary.json's `margins`, the FMU's log).
pub fn margins_label(design: &Design) -> String {
    let kind = match design.params.erg.dsm {
        Dsm::Lyapunov => "lyapunov",
        Dsm::Trajectory => "trajectory",
    };
    if design.robust.is_some() {
        format!("{kind}+robust")
    } else {
        kind.into()
    }
}

/// The rows that are not covered.
pub fn not_covered(rows: &[Guarantee]) -> impl Iterator<Item = &Guarantee> {
    rows.iter().filter(|g| g.status == Status::NotCovered)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zoh_radius_grows_past_one_as_h_hd_over_j_nears_two() {
        let (j, hp, hd) = (0.0082, 22.4808, 3.7768);
        assert!(radius2(&zoh_matrix(j, hp, hd, 0.001)) < 1.0);
        assert!(radius2(&zoh_matrix(j, hp, hd, 0.003)) < 1.0);
        assert!(radius2(&zoh_matrix(j, hp, hd, 0.0045)) > 1.0);
    }

    #[test]
    fn the_cascade_is_refused_where_the_inner_loop_is_too_slow_for_the_outer_one() {
        use crate::params::{Gains, Params};
        let mut p = Params::paper();
        let d = crate::design::Design::new(&p).unwrap();
        assert!(d.certificate.zoh_radius < 1.0);
        // the falsifier's counterexample (README "The falsifier"): hp / (2 hd) ~ 1.1 rad/s
        p.gains = Gains {
            kp: 1.1920746820587427,
            kd: 0.9637449005190165,
            hp: 12.23109282675551,
            hd: 5.493394193575596,
        };
        p.limits.dalpha = 22.10380040749007f64.to_radians();
        let err = crate::design::Design::new(&p).unwrap_err().to_string();
        assert!(
            err.contains("erg_step") && err.contains("spectral radius"),
            "{err}"
        );
        // the same cascade in continuous time: its 4x4 generator has a root in the RHP
        let m = cascade_zoh_matrix(0.0082, &p.gains, 9.81, 1e-4);
        assert!(radius4(&m) > 1.0);
    }

    #[test]
    fn the_certificate_round_trips_through_its_words() {
        let c = Certificate {
            zoh_radius: 0.5,
            position_tightening: 0.1,
            thrust_tightening: 0.2,
            robust_thrust: 0.3,
            predicted_samples: 16.0,
            tightening: Tightening {
                thrust: 1.0,
                torque: 2.0,
                alpha: 3.0,
                position: 4.0,
                terminal: 5.0,
            },
            held: Held {
                samples: 24.0,
                growth_w: 0.01,
                growth_t: 0.02,
                thrust_ratio: 0.5,
                torque_ratio: 0.6,
                alpha_ratio: 0.7,
                final_fraction: 0.1,
                thrust_min: 12.0,
            },
            disturbed: Held::default(),
            alpha_tightening: 0.01,
            gamma_dalpha_scale: 0.5,
            noise: NoiseReserve {
                thrust: 0.4,
                torque: 0.05,
                alpha: 0.02,
                position: 0.3,
                commanded_attitude: 0.05,
                applied: true,
            },
        };
        assert_eq!(Certificate::from_array(&c.to_array()), c);
    }
}
