//! The margins reserved for the declared sensing noise (SPEC section 15, README
//! "Where the guarantees end"): what a measurement `x + n` the controller is fed costs
//! each constraint, per design.
//!
//! The controller and the margins see the measured state; the constraints are on the
//! true one. Gaussian noise is unbounded, so every reserve holds at a stated quantile:
//! each 3-axis noise vector (position, velocity, attitude, rate) is bounded by
//! [`NOISE_QUANTILE`] standard deviations in norm (the chi(3) survival at 7 is 1.3e-10
//! per sample and vector), the outer loop's noise-driven deviation by the same quantile
//! on its stationary covariance (chi(6) survival at 49: 7.5e-9).
//!
//! - **Walls, spheres and thrust** (outer loop, linear (43)): the margins keep
//!   sqrt(V(x_meas)) <= sqrt(Gamma); the true state differs by the measurement error n and
//!   by the deviation delta the noise drives through the loop, so
//!   sqrt(V(x_true)) <= sqrt(V(x_meas)) + |n|_P + |delta|_P (triangle inequality in the
//!   P-norm, |.|_P <= sqrt(lambda_max(P)) |.|). A wall is tightened by
//!   sqrt(c^T P_W^-1 c) times that (Gamma_W is the squared distance over c^T P_W^-1 c,
//!   eq. 48); T_max by m sqrt(c_T^T P_T^-1 c_T) times it (eq. 44), plus the observer's
//!   fed-forward noise m |n_d| (d^_f, `observer`: the first-order d^ = z + L v_meas
//!   through the output filter, [`estimate_std`]).
//! - **Torque and attitude** (inner loop): the command tau = -hp q~_I - hd omega (eq. 14)
//!   of the measured state differs from the true state's by at most hp |n_q| / 2 + hd
//!   |n_omega| (|q~_I' - q~_I| <= |q' - q| = 2 sin(|n_q| / 4) <= |n_q| / 2 for a body
//!   rotation n_q), and the measured attitude error from the true one by at most |n_q|.
//!   The commanded attitude q_C is the direction of u of eq. 10, computed from the
//!   measured position and velocity (and d^_f): the noise's acceleration |a_n| <= k sigma_a
//!   turns it by at most delta_C = asin(m |a_n| / T_min), T_min the smallest thrust of
//!   the held-reference flights (sampled), which moves q~_I by 2 sin(delta_C / 4) more
//!   and the attitude error by delta_C. tau_max and Delta-alpha are reduced by these.
//! - **Reserves that do not fit** (nothing left of tau_max or Delta-alpha, or no thrust
//!   above m g, once every tightening is subtracted): the design is flown without them
//!   and every constraint row is not covered (a noise this large needs filtering or gains
//!   that suit it). Reserves that leave little make a slow flight, not an unsafe one: the
//!   margins shrink with the limits.
//! - **The deviation delta**: per axis, the outer loop sampled at erg_step with the
//!   noise's white acceleration a_n = kp n_p + kd n_v held over a sample (exact for the
//!   double integrator) is x+ = M x + G a_n; its stationary covariance solves
//!   S = M S M^T + sigma_a^2 G G^T ([`stationary_covariance`]). The observer's d^_f noise
//!   is colored (low-passed): its deviation is bounded by the l1 norm of the loop's
//!   impulse response in the P-norm times its std ([`impulse_l1`]), whatever its
//!   spectrum.
//!
//! Not covered here: a sensing delay (`[sensing] delay_samples`), and the inner loop's
//! own noise-driven deviation (the torque noise is white and the inner loop is fast: a
//! second-order effect, measured in the campaigns).

#[cfg(not(feature = "std"))]
use crate::nostd::*;
use crate::params::{Params, OBSERVER_FILTER_RATIO};
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

/// Standard deviations per noise vector at which every reserve is computed.
pub const NOISE_QUANTILE: f64 = 7.0;
/// chi(3) survival at [`NOISE_QUANTILE`]: the probability, per sample and noise vector,
/// that its norm exceeds the quantile (erfc(7 / sqrt 2) + sqrt(2 / pi) 7 e^-24.5).
pub const PER_SAMPLE_EXCEEDANCE: f64 = 1.3e-10;

/// The reserves of one design (all zero without noise).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NoiseReserve {
    /// The commanded attitude's jitter bound delta_C \[rad\] (module docs).
    pub commanded_attitude: f64,
    /// Whether the reserves fit the limits and are applied (else every constraint row
    /// is not covered: `Design::new` flies the design without them, with the warning).
    pub applied: bool,
    /// Subtracted from T_max in Gamma_T \[N\].
    pub thrust: f64,
    /// Subtracted from tau_max in Gamma_tau \[N m\].
    pub torque: f64,
    /// Subtracted from Delta-alpha in the enforced bound \[rad\].
    pub alpha: f64,
    /// Walls moved and spheres grown by this \[m\].
    pub position: f64,
}

impl NoiseReserve {
    pub const WORDS: usize = 6;
    pub fn to_array(self) -> [f64; Self::WORDS] {
        [
            self.thrust,
            self.torque,
            self.alpha,
            self.position,
            self.commanded_attitude,
            if self.applied { 1.0 } else { 0.0 },
        ]
    }
    pub fn from_array(a: &[f64]) -> NoiseReserve {
        NoiseReserve {
            thrust: a[0],
            torque: a[1],
            alpha: a[2],
            position: a[3],
            commanded_attitude: a[4],
            applied: a[5] != 0.0,
        }
    }

    /// The reserves in force (zero when not applied).
    pub fn in_force(&self) -> NoiseReserve {
        if self.applied {
            *self
        } else {
            NoiseReserve::default()
        }
    }
}

/// The outer loop (43) at alpha~ = 0 sampled at h with the command held: per axis
/// x+ = M x + G a (exact for the double integrator p'' = -kp e - kd v + a).
pub fn outer_sampled(kp: f64, kd: f64, h: f64) -> (Matrix2<f64>, Vector2<f64>) {
    let m = Matrix2::new(
        1.0 - 0.5 * h * h * kp,
        h - 0.5 * h * h * kd,
        -h * kp,
        1.0 - h * kd,
    );
    (m, Vector2::new(0.5 * h * h, h))
}

/// The stationary covariance S = M S M^T + q G G^T (a symmetric 2x2, solved as the 3x3
/// linear system of its entries); None when M is not Schur stable.
pub fn stationary_covariance(m: &Matrix2<f64>, g: &Vector2<f64>, q: f64) -> Option<Matrix2<f64>> {
    let (a, b, c, d) = (m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
    // unknowns (s11, s12, s22); (M S M^T)_11 = a^2 s11 + 2ab s12 + b^2 s22, etc.
    let lhs = Matrix3::new(
        1.0 - a * a,
        -2.0 * a * b,
        -b * b,
        -a * c,
        1.0 - (a * d + b * c),
        -b * d,
        -c * c,
        -2.0 * c * d,
        1.0 - d * d,
    );
    let rhs = q * Vector3::new(g[0] * g[0], g[0] * g[1], g[1] * g[1]);
    let s = lhs.lu().solve(&rhs)?;
    let cov = Matrix2::new(s[0], s[1], s[1], s[2]);
    (s[0] >= 0.0 && s[2] >= 0.0 && s[0] * s[2] >= s[1] * s[1] * (1.0 - 1e-9)).then_some(cov)
}

/// sqrt(lambda_max) of a symmetric positive semidefinite 2x2.
fn sqrt_lambda_max(p: &Matrix2<f64>) -> f64 {
    let (a, b, d) = (p[(0, 0)], p[(0, 1)], p[(1, 1)]);
    let half = 0.5 * (a + d);
    let r = (0.25 * (a - d) * (a - d) + b * b).sqrt();
    (half + r).max(0.0).sqrt()
}

/// |(n_p, n_v)|_P and |delta|_P at the quantile for P (per axis 2x2, the 6x6 form
/// P (x) I3): the measurement error's and the deviation's P-norm bounds; the deviation
/// has a white part (covariance `cov`) and the part d^_f's colored noise drives (at
/// most `l1` times its std per axis, [`impulse_l1`]).
fn p_norm_bound(params: &Params, p: &Matrix2<f64>, cov: &Matrix2<f64>, l1: f64) -> f64 {
    let n = &params.noise;
    let k = NOISE_QUANTILE;
    let measured = k * (n.sigma_p * n.sigma_p + n.sigma_v * n.sigma_v).sqrt();
    // E|delta|_P^2 = 3 tr(P S); chi(6)-type bound: k sqrt(3 tr(P S)) (see module docs)
    let deviation = k * (3.0 * (p * cov).trace()).max(0.0).sqrt();
    let colored = if params.erg.observer_bandwidth > 0.0 {
        k * 3f64.sqrt() * l1 * estimate_std(params)
    } else {
        0.0
    };
    sqrt_lambda_max(p) * measured + deviation + colored
}

/// The torque the measurement noise of the attitude and the rate adds directly,
/// hp k sigma_att / 2 + hd k sigma_omega \[N m\] (module docs).
pub fn torque_reserve(params: &Params) -> f64 {
    let (n, g, k) = (&params.noise, &params.gains, NOISE_QUANTILE);
    g.hp * k * n.sigma_attitude / 2.0 + g.hd * k * n.sigma_omega
}

/// The per-axis standard deviation of the disturbance observer's fed-forward estimate
/// d^_f under the declared noise (0 without the observer) \[m/s^2\], exact for white
/// velocity noise n_v and a white error n_a of the modelled acceleration (the attitude
/// noise turns b3: |n_a| <= (T_max / m) |n_q|; a smaller thrust only lowers it). Per
/// axis, with b = exp(-L h), b_f = exp(-L_f h) (`observer`), the state
/// X_k = (z_(k+1), d^_f_k) is X_k = A X_(k-1) + B (n_v, n_a)_k:
/// z_(k+1) = b z_k - (1 - b)(L n_v + n_a), d^_f_k = b_f d^_f_(k-1) + (1 - b_f)(z_k + L n_v),
/// and its stationary covariance is the sum of the two inputs' ([`stationary_covariance`]).
pub fn estimate_std(params: &Params) -> f64 {
    let l = params.erg.observer_bandwidth;
    if l <= 0.0 {
        return 0.0;
    }
    let n = &params.noise;
    let h = params.erg.erg_step;
    let sigma_a = params.limits.t_max / params.vehicle.m * n.sigma_attitude;
    let (b, b_f) = ((-l * h).exp(), (-OBSERVER_FILTER_RATIO * l * h).exp());
    let a = Matrix2::new(b, 0.0, 1.0 - b_f, b_f);
    let from_v = Vector2::new(-(1.0 - b) * l, (1.0 - b_f) * l);
    let from_a = Vector2::new(-(1.0 - b), 0.0);
    let s = |g: &Vector2<f64>, q: f64| {
        stationary_covariance(&a, g, q).map_or(f64::INFINITY, |c| c[(1, 1)])
    };
    (s(&from_v, n.sigma_v * n.sigma_v) + s(&from_a, sigma_a * sigma_a))
        .max(0.0)
        .sqrt()
}

/// The noise's acceleration in u/m of eq. 10 at the quantile: k sigma_a, sigma_a^2 =
/// (kp sigma_p)^2 + (kd sigma_v)^2 per axis, plus k times d^_f's std ([`estimate_std`];
/// the triangle inequality: d^_f's noise is correlated with n_v) \[m/s^2\].
pub fn command_noise(params: &Params) -> f64 {
    let (n, g) = (&params.noise, &params.gains);
    NOISE_QUANTILE
        * (((g.kp * n.sigma_p).powi(2) + (g.kd * n.sigma_v).powi(2)).sqrt() + estimate_std(params))
}

/// The l1 norm of the sampled outer loop's impulse response in the P-norm,
/// sum_j |M^j G|_P (a stationary input of std s moves the state by at most this times s
/// in the P-norm's root mean square, whatever its correlation: Minkowski); infinite when
/// the sum does not settle (a loop that is not Schur stable is refused before).
pub fn impulse_l1(m: &Matrix2<f64>, g: &Vector2<f64>, p: &Matrix2<f64>) -> f64 {
    let p_norm = |x: &Vector2<f64>| x.dot(&(p * x)).max(0.0).sqrt();
    let (mut x, mut sum) = (*g, 0.0);
    for _ in 0..10_000_000 {
        let term = p_norm(&x);
        sum += term;
        if term <= 1e-13 * sum {
            return sum;
        }
        x = m * x;
    }
    f64::INFINITY
}

/// delta_C: the angle by which the noise turns the commanded thrust direction (q_C) at
/// thrust `thrust_min` or more: asin(m |a_n| / T), pi / 2 when the noise can reverse it.
pub fn commanded_attitude_jitter(params: &Params, thrust_min: f64) -> f64 {
    let r = params.vehicle.m * command_noise(params) / thrust_min;
    if r.is_finite() && r < 1.0 {
        r.asin()
    } else {
        core::f64::consts::FRAC_PI_2
    }
}

/// The reserves for `params.noise` of a design with Lyapunov matrices `p_w`, `p_t`
/// (eq. 47, 42), c_W^T P_W^-1 c_W and c_T^T P_T^-1 c_T, whose flights command at least
/// `thrust_min` \[N\] (the held-reference flights' smallest T). Not yet `applied`.
pub fn reserve(
    params: &Params,
    p_w: &Matrix2<f64>,
    cw_pinv_cw: f64,
    p_t: &Matrix2<f64>,
    ct_pinv_ct: f64,
    thrust_min: f64,
) -> NoiseReserve {
    let n = &params.noise;
    if n.is_zero() {
        return NoiseReserve::default();
    }
    let k = NOISE_QUANTILE;
    let g = &params.gains;
    let h = params.erg.erg_step;
    let sigma_a2 = (g.kp * n.sigma_p).powi(2) + (g.kd * n.sigma_v).powi(2);
    let (m, gv) = outer_sampled(g.kp, g.kd, h);
    // a loop that is not Schur stable is refused before (certificate::zoh_radius); an
    // unbounded deviation here is reported as infinite, never as zero
    let cov = stationary_covariance(&m, &gv, sigma_a2)
        .unwrap_or_else(|| Matrix2::from_element(f64::INFINITY));
    let mass = params.vehicle.m;
    let jitter = commanded_attitude_jitter(params, thrust_min);
    let l1 = |p: &Matrix2<f64>| {
        if params.erg.observer_bandwidth > 0.0 {
            impulse_l1(&m, &gv, p)
        } else {
            0.0
        }
    };
    NoiseReserve {
        thrust: mass * ct_pinv_ct.sqrt() * p_norm_bound(params, p_t, &cov, l1(p_t))
            + mass * k * estimate_std(params),
        // |q~_I| moves by at most 2 sin(delta_C / 4) when q_C turns by delta_C
        torque: torque_reserve(params) + g.hp * 2.0 * (0.25 * jitter).sin(),
        alpha: k * n.sigma_attitude + jitter,
        position: cw_pinv_cw.sqrt() * p_norm_bound(params, p_w, &cov, l1(p_w)),
        commanded_attitude: jitter,
        applied: false,
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// The stationary covariance is what a long noisy run of the sampled loop shows.
    #[test]
    fn stationary_covariance_matches_a_simulated_loop() {
        let mut rng = SplitMix64::new(3);
        for (kp, kd, h) in [(1.0966, 1.4661, 1e-3), (4.0, 3.0, 0.01), (0.3, 0.5, 0.05)] {
            let (m, g) = outer_sampled(kp, kd, h);
            let s = stationary_covariance(&m, &g, 1.0).unwrap();
            let mut x = Vector2::zeros();
            let (mut acc, n) = (Matrix2::zeros(), 2_000_000);
            for i in 0..n + 10_000 {
                x = m * x + g * rng.normal();
                if i >= 10_000 {
                    acc += x * x.transpose();
                }
            }
            let emp = acc / n as f64;
            let scale = (s[(0, 0)] * s[(1, 1)]).sqrt();
            for (a, b, tol) in [
                (emp[(0, 0)], s[(0, 0)], 0.1 * s[(0, 0)]),
                (emp[(1, 1)], s[(1, 1)], 0.1 * s[(1, 1)]),
                (emp[(0, 1)], s[(0, 1)], 0.1 * scale),
            ] {
                assert!(
                    (a - b).abs() <= tol,
                    "kp {kp} kd {kd} h {h}: empirical {emp} vs {s}"
                );
            }
        }
    }
}
