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
//! - **The cascade's excursion beyond the level sets of (43)** ([`held`](super::certify::held)): P_W and P_T
//!   are Lyapunov matrices of the inclusion (43), which drops the gravity term
//!   g (I - R~) e3 and the skew part of R~ of the cascade (B.1) (erratum E11). From
//!   states sampled on the boundary of the Lyapunov margins' safe set (every margin of
//!   eq. 33-45 zero or positive, the largest such scale; 16 with the attitude near q_C
//!   and small rates, 16 in random directions, 16 with the outer error near zero and the
//!   inner loop on its boundary, where sqrt(V_W) and sqrt(V_T) grow the most), the true
//!   closed loop (the
//!   ideal plant, RK4, the cascade held over erg_step, w held) is flown and the growth
//!   of sqrt(V_W) and sqrt(V_T) beyond their initial value measured. Walls and spheres
//!   are tightened by that growth in metres, T_max by it in newtons (times
//!   [`SAFETY_FACTOR`]). The same flights give the worst thrust, torque and attitude
//!   usage (Lemma 1, Prop. 2 and Theorem 1's coupling, sampled) and, with the robust
//!   margin, a second set under a constant disturbance of norm d_max.
//! - **The trajectory margins' tightening** ([`predicted`](super::certify::predicted)): from states on the boundary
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
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use crate::params::Dsm;
use alloc::collections::BTreeMap;
use nalgebra::Matrix2;
use serde::Serialize;

/// Seed of every sample drawn here.
pub const SEED: u64 = 0x5eed_0018;
/// Initial states sampled on the Lyapunov safe set's boundary: the first
/// `HELD_SAMPLES_DRAWN` alternate the governed-flight stratum and random directions, the
/// rest are of the settled-outer-loop stratum (`design::certify::held_starts`).
pub const HELD_SAMPLES: usize = 48;
/// Of [`HELD_SAMPLES`], those drawn in the two strata of the first certificates (the
/// settled-outer-loop stratum follows them, so they are the same states as before it).
pub const HELD_SAMPLES_DRAWN: usize = 32;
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

/// How much each limit is tightened along the prediction: the largest amount by
/// which the true sampled-data closed loop exceeds the prediction's grid values between
/// two grid points, measured for each design (`design::certify::predicted`, times
/// its safety factor) and carried in [`Design::certificate`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tightening {
    /// Thrust \[N\].
    pub thrust: f64,
    /// Torque norm [N m].
    pub torque: f64,
    /// Attitude error \[rad\].
    pub alpha: f64,
    /// Position (walls, spheres) \[m\].
    pub position: f64,
    /// Normalized Lyapunov margin at a checked grid point [-].
    pub terminal: f64,
}

/// What the rotor model showed over one flight (zero on the ideal body).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RotorFigures {
    /// The largest drag acceleration [m/s^2].
    pub drag_accel: f64,
    /// The largest |tau demanded - tau achieved| of the allocation [N m].
    pub torque_shortfall: f64,
    /// The largest |T demanded - T achieved| \[N\].
    pub thrust_shortfall: f64,
}

impl RotorFigures {
    /// Each figure the larger of the two.
    pub fn max(self, o: RotorFigures) -> RotorFigures {
        RotorFigures {
            drag_accel: self.drag_accel.max(o.drag_accel),
            torque_shortfall: self.torque_shortfall.max(o.torque_shortfall),
            thrust_shortfall: self.thrust_shortfall.max(o.thrust_shortfall),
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
    /// T_max is reduced by this \[N\] (in Gamma_T and the trajectory margins' thrust
    /// slack) to the thrust T_cap up to which the declared rotors produce the torque
    /// ball (`rotors::capacity`; 0 without rotors or when T_cap >= T_max).
    pub rotor_thrust: f64,
    /// What the rotor model showed over the held flights (zero without rotors).
    pub rotors: RotorFigures,
}

/// Words of [`Certificate::to_array`].
pub const CERTIFICATE_WORDS: usize = 7 + 2 * Held::WORDS + 5 + NoiseReserve::WORDS + 4;
/// Where the last words start: alpha_tightening, gamma_dalpha_scale, the noise reserve.
const TAIL: usize = 10 + 2 * Held::WORDS;
/// Where the rotor words start: rotor_thrust, then the rotor model's figures.
const ROTORS: usize = TAIL + 2 + NoiseReserve::WORDS;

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
        a[TAIL + 2..ROTORS].copy_from_slice(&self.noise.to_array());
        let r = &self.rotors;
        a[ROTORS..].copy_from_slice(&[
            self.rotor_thrust,
            r.drag_accel,
            r.torque_shortfall,
            r.thrust_shortfall,
        ]);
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
            noise: NoiseReserve::from_array(&a[TAIL + 2..ROTORS]),
            rotor_thrust: a[ROTORS],
            rotors: RotorFigures {
                drag_accel: a[ROTORS + 1],
                torque_shortfall: a[ROTORS + 2],
                thrust_shortfall: a[ROTORS + 3],
            },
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
    let held_note = if p.rotors.is_some() {
        "held-reference flights of the true cascade (B.1) on the declared rotor model (rigid body by RK4 driven by the allocation with its saturation, the motor lag, rotor and parasitic drag; the cascade held over erg_step) from the boundary of the Lyapunov margins' safe set"
    } else {
        "held-reference flights of the true cascade (B.1) (ideal plant, RK4, the cascade held over erg_step) from the boundary of the Lyapunov margins' safe set"
    };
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
    let t_eff = lim.t_max - c.thrust_tightening - c.robust_thrust - noise.thrust - c.rotor_thrust;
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
        .with("rotor_capacity_N", c.rotor_thrust)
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
    if let Some(r) = &p.rotors {
        rotor_rows(design, r, t_eff, &mut rows);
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
    annotate_verified_jump(p, &mut rows);
    rows
}

/// The rows of the declared rotors (issue 32): what they can produce (`rotor_capacity`,
/// proved; `rotor_thrust_floor`, sampled), and the effects the certificate's flights fly
/// on the rotor model (`motor_lag`, `drag`, sampled).
fn rotor_rows(
    design: &Design,
    r: &crate::rotors::RotorsSpec,
    t_eff: f64,
    rows: &mut Vec<Guarantee>,
) {
    let p = &design.params;
    let c = &design.certificate;
    let (h, fig) = (&c.held, &c.rotors);
    let kind = match p.erg.dsm {
        Dsm::Lyapunov => "lyapunov",
        Dsm::Trajectory => "trajectory",
    };
    let Ok(cap) = crate::rotors::capacity::capacity(r, p.limits.tau_max) else {
        return; // refused by Design::new before this table is made
    };
    let t_force = t_eff + c.rotor_thrust; // T_max less the other tightenings
    rows.push(
        Guarantee::new(
            "rotor_capacity",
            "none",
            if t_eff <= cap.t_cap * (1.0 + 1e-12) { Status::Proved } else { Status::NotCovered },
            &format!("rotors::capacity: rotor i's force is a_i0 T + a_i . tau (A^-1 of the allocation), so every (T, tau) with |tau| <= tau_max, yaw included (the attitude row binds the whole error angle, so no yaw is given away), is producible, f_i in [k_f w_min^2, k_f w_max^2], for T up to T_cap = min_i (f_max - tau_max |a_i|) / a_i0 (Cauchy-Schwarz, attained); the margins fly T_max_effective <= T_cap (T_max reduced by {:.4} N; roll and pitch alone would allow {:.4} N)", c.rotor_thrust, cap.t_cap_roll_pitch),
        )
        .with("T_cap_N", cap.t_cap)
        .with("T_cap_roll_pitch_N", cap.t_cap_roll_pitch)
        .with("T_max_N", p.limits.t_max)
        .with("T_max_in_force_N", t_force.min(cap.t_cap))
        .with("rotor_thrust_max_N", cap.thrust_max)
        .with("largest_torque_shortfall_Nm", fig.torque_shortfall)
        .with("largest_thrust_shortfall_N", fig.thrust_shortfall),
    );
    rows.push(
        Guarantee::new(
            "rotor_thrust_floor",
            "none",
            if h.thrust_min >= cap.t_floor { Status::Sampled } else { Status::NotCovered },
            &format!("below T_floor = max_i (f_min + tau_max |a_i|) / a_i0 = {:.4} N the rotors cannot give every torque (w_min); the ERG bounds T from above only, so the least thrust is the certificate's flights' on the rotor model: {:.4} N {} T_floor", cap.t_floor, h.thrust_min, if h.thrust_min >= cap.t_floor { ">=" } else { "<" }),
        )
        .with("T_floor_N", cap.t_floor)
        .with("thrust_min_N", h.thrust_min),
    );
    let rotor_model = "the certificate's held-reference and prediction flights are flown on the declared rotor model (rotors::body: the allocation with its priority and saturation, the motors' first-order lag, the rotor H-force and the frame's parasitic drag, no wind), the plant this design is for; every tightening and worst ratio is measured there";
    rows.push(
        Guarantee::new(
            "motor_lag",
            kind,
            Status::Sampled,
            &format!("{rotor_model}: the motor time constant tau_m = {} s (the motors start at the first command's steady state)", r.tau_m),
        )
        .with("tau_m_s", r.tau_m)
        .with("samples", h.samples)
        .with("seed", SEED as f64),
    );
    rows.push(
        Guarantee::new(
            "drag",
            kind,
            Status::Sampled,
            &format!("{rotor_model}: rotor drag k_d = {} and parasitic drag c_d = {:?}, the largest drag acceleration over the held flights {:.4} m/s^2, absorbed in the measured growths and tightenings (position {:.4} m, thrust {:.4} N; the trajectory margins' prediction tightening {:.4} m)", r.k_d, r.c_d, fig.drag_accel, c.position_tightening, c.thrust_tightening, c.tightening.position),
        )
        .with("k_d", r.k_d)
        .with("c_d_max", r.c_d.iter().cloned().fold(0.0, f64::max))
        .with("largest_drag_accel_mps2", fig.drag_accel)
        .with("samples", h.samples)
        .with("seed", SEED as f64),
    );
    if h.thrust_min < cap.t_floor {
        let why = "the certificate's flights command thrusts below the rotors' T_floor, where not every torque is producible (rotor_thrust_floor)";
        for g in rows.iter_mut().filter(|g| {
            g.margin != "none" && ["torque", "attitude"].contains(&g.constraint.as_str())
        }) {
            g.status = Status::NotCovered;
            g.basis = format!("{why}; was: {}", g.basis);
        }
    }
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

/// The guarantee table's rows under the verified jump (`erg::fast`): the margin kind is the
/// trajectory margins' and so is the argument; each `trajectory` row's basis says how
/// the jump uses the prediction (its status unchanged: the same prediction, tightening
/// and terminal set certify every applied reference).
pub fn annotate_verified_jump(p: &crate::params::Params, rows: &mut [Guarantee]) {
    if p.erg.step_rule != crate::params::StepRule::VerifiedJump {
        return;
    }
    for g in rows.iter_mut().filter(|g| g.margin == "trajectory") {
        g.basis = format!(
            "{}; step rule verified_jump (erg::fast): every applied (w, theta) is this prediction's verified reference at the state it is first applied from (the initial one by eq. 56's check), and a held one is re-verified from the measured state every JUMP_EVERY samples and replaced by a verified retreat when it fails (model error: the path leaves its prediction), so the argument is the trajectory margins' own; the jump's (x, w) pairs are any accepted ones, the tightening is sampled on the accepted set's boundary in random directions (tests/fast.rs flies the held loops of sampled jumps: no violation)",
            g.basis
        );
    }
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

    // (the slow inner loop's refusal: tests/safety_logic/design_certificate.rs,
    // the_papers_design_is_stable_as_sampled_and_a_ringing_or_slow_inner_loop_is_refused)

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
            rotor_thrust: 1.7,
            rotors: super::RotorFigures {
                drag_accel: 3.3,
                torque_shortfall: 0.08,
                thrust_shortfall: 4.6,
            },
        };
        assert_eq!(Certificate::from_array(&c.to_array()), c);
    }
}
