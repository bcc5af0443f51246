//! Dryden turbulence (MIL-F-8785C), by its shaping filters discretized exactly.
//!
//! With T = L / V (scale length over the speed at which the frozen field passes the
//! vehicle), the one-sided power spectral densities in omega [rad/s] are
//!   longitudinal  Phi_u(omega) = sigma_u^2 (2 T / pi) / (1 + (T omega)^2),
//!   lateral, vertical  Phi_v(omega) = sigma_v^2 (T / pi) (1 + 3 (T omega)^2) / (1 + (T omega)^2)^2,
//! each integrating to sigma^2 over omega in [0, inf); their autocorrelations are
//! sigma_u^2 e^{-tau/T} and sigma_v^2 (1 - tau / (2 T)) e^{-tau/T}.
//!
//! Shaping filters driven by unit white noise: u is a first-order Gauss-Markov process;
//! v and w are H(s) = k (1 + sqrt(3) T s) / (1 + T s)^2 in companion form
//! x' = A x + B n, A = [[0, 1], [-1/T^2, -2/T]], B = [0; 1], y = k [1, sqrt(3) T] x,
//! whose stationary covariance is Sigma = diag(T^3 / 4, T / 4), so k = sigma / T^{3/2}
//! gives Var y = sigma^2. Exact discretization over a step h: x_{k+1} = Phi x_k + L n_k,
//! Phi = e^{A h} = e^{-h/T} (I + h (A + I / T)) (A + I/T is nilpotent), L L^T = Sigma -
//! Phi Sigma Phi^T, n_k standard normal: the samples have the continuous process's
//! statistics at the sample times whatever h. The state starts from its stationary
//! distribution (the turbulence is developed at t = 0).

use nalgebra::{Matrix2, Vector2, Vector3};
use uav_erg::disturbance::DrydenSpec;
use uav_erg::rng::SplitMix64;

/// One first-order (u) channel.
#[derive(Debug, Clone)]
struct FirstOrder {
    sigma: f64,
    t: f64,
    x: f64,
    /// (h, a = e^{-h/T}, sigma sqrt(1 - a^2)) of the last step length.
    step: (f64, f64, f64),
}

impl FirstOrder {
    fn new(sigma: f64, t: f64, rng: &mut SplitMix64) -> Self {
        FirstOrder {
            sigma,
            t,
            x: sigma * rng.normal(),
            step: (f64::NAN, 0.0, 0.0),
        }
    }

    fn advance(&mut self, h: f64, rng: &mut SplitMix64) -> f64 {
        if !same(self.step.0, h) {
            let a = (-h / self.t).exp();
            self.step = (h, a, self.sigma * (1.0 - a * a).max(0.0).sqrt());
        }
        self.x = self.step.1 * self.x + self.step.2 * rng.normal();
        self.x
    }
}

/// One second-order (v or w) channel.
#[derive(Debug, Clone)]
struct SecondOrder {
    t: f64,
    c: Vector2<f64>,
    sigma_x: Matrix2<f64>,
    x: Vector2<f64>,
    /// (h, Phi, L) of the last step length.
    step: (f64, Matrix2<f64>, Matrix2<f64>),
}

fn chol2(m: &Matrix2<f64>) -> Matrix2<f64> {
    // 2x2 Cholesky with the round-off of a near-singular matrix clamped
    let l11 = m[(0, 0)].max(0.0).sqrt();
    let l21 = if l11 > 0.0 { m[(1, 0)] / l11 } else { 0.0 };
    let l22 = (m[(1, 1)] - l21 * l21).max(0.0).sqrt();
    Matrix2::new(l11, 0.0, l21, l22)
}

impl SecondOrder {
    fn new(sigma: f64, t: f64, rng: &mut SplitMix64) -> Self {
        let sigma_x = Matrix2::new(t * t * t / 4.0, 0.0, 0.0, t / 4.0);
        let k = sigma / (t * t.sqrt());
        let c = Vector2::new(k, k * 3f64.sqrt() * t);
        let l = chol2(&sigma_x);
        SecondOrder {
            t,
            c,
            sigma_x,
            x: l * Vector2::new(rng.normal(), rng.normal()),
            step: (f64::NAN, Matrix2::zeros(), Matrix2::zeros()),
        }
    }

    fn a(&self) -> Matrix2<f64> {
        let t = self.t;
        Matrix2::new(0.0, 1.0, -1.0 / (t * t), -2.0 / t)
    }

    /// Phi = e^{A h} for the double pole -1/T.
    fn phi(&self, h: f64) -> Matrix2<f64> {
        let n = self.a() + Matrix2::identity() / self.t;
        (Matrix2::identity() + n * h) * (-h / self.t).exp()
    }

    fn advance(&mut self, h: f64, rng: &mut SplitMix64) -> f64 {
        if !same(self.step.0, h) {
            let phi = self.phi(h);
            let q = self.sigma_x - phi * self.sigma_x * phi.transpose();
            let q = 0.5 * (q + q.transpose());
            self.step = (h, phi, chol2(&q));
        }
        self.x = self.step.1 * self.x + self.step.2 * Vector2::new(rng.normal(), rng.normal());
        self.c.dot(&self.x)
    }
}

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs()
}

/// Three Dryden channels (u, v, w).
#[derive(Debug, Clone)]
pub struct Dryden {
    u: FirstOrder,
    v: SecondOrder,
    w: SecondOrder,
    rng: SplitMix64,
}

impl Dryden {
    /// Channels with intensities `sigma` and time constants `t` = L / V \[s\].
    pub fn new(sigma: [f64; 3], t: [f64; 3], seed: u64) -> Dryden {
        let mut rng = SplitMix64::new(seed);
        Dryden {
            u: FirstOrder::new(sigma[0], t[0], &mut rng),
            v: SecondOrder::new(sigma[1], t[1], &mut rng),
            w: SecondOrder::new(sigma[2], t[2], &mut rng),
            rng,
        }
    }

    /// The current (u, v, w) without advancing.
    pub fn current(&self) -> [f64; 3] {
        [self.u.x, self.v.c.dot(&self.v.x), self.w.c.dot(&self.w.x)]
    }

    /// Advance by h > 0 seconds and return (u, v, w) [m/s].
    pub fn advance(&mut self, h: f64) -> [f64; 3] {
        let rng = &mut self.rng;
        [
            self.u.advance(h, rng),
            self.v.advance(h, rng),
            self.w.advance(h, rng),
        ]
    }
}

/// The Dryden wind: mean + turbulence with u along the mean wind's horizontal
/// direction (world x if it has none), v horizontal to its right (z down: e3 x u),
/// w along world z.
#[derive(Debug, Clone)]
pub struct DrydenWind {
    pub mean: Vector3<f64>,
    axes: [Vector3<f64>; 3],
    filter: Dryden,
    last_t: Option<f64>,
}

impl DrydenWind {
    pub fn new(mean: Vector3<f64>, spec: &DrydenSpec, seed: u64) -> DrydenWind {
        let airspeed = spec.airspeed.unwrap_or(mean.norm().max(1.0));
        let t = spec.length.map(|l| l / airspeed);
        let h = Vector3::new(mean.x, mean.y, 0.0);
        let u = if h.norm() > 1e-9 {
            h / h.norm()
        } else {
            Vector3::x()
        };
        let v = Vector3::z().cross(&u);
        DrydenWind {
            mean,
            axes: [u, v, Vector3::z()],
            filter: Dryden::new(spec.sigma, t, seed),
            last_t: None,
        }
    }
}

impl super::wind::Wind for DrydenWind {
    fn update(&mut self, t: f64, _position: &Vector3<f64>) -> Vector3<f64> {
        let g = match self.last_t {
            Some(t0) if t > t0 => self.filter.advance(t - t0),
            _ => self.filter.current(),
        };
        self.last_t = Some(self.last_t.map_or(t, |t0| t0.max(t)));
        self.mean + g[0] * self.axes[0] + g[1] * self.axes[1] + g[2] * self.axes[2]
    }
}
