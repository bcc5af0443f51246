//! The motors: w' = (w_cmd - w) / tau_m (SPEC section 12), integrated exactly over a
//! physics step of length h with w_cmd held:
//! w(t) = w_cmd + (w0 - w_cmd) e^{-t / tau_m}, so w(h) = w0 + (w_cmd - w0)(1 - e^{-h/tau_m}).
//! The thrust over the step uses the exact means of w and w^2 over it (the impulse of
//! k_f w^2 is then exact for the step); tau_m = 0 means w = w_cmd at once.

#[cfg(not(feature = "std"))]
use crate::nostd::*;

/// The step-dependent constants of the exact solution for one (h, tau_m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorStep {
    pub h: f64,
    /// e^{-h / tau_m} (0 for tau_m = 0).
    e: f64,
    /// (tau_m / h)(1 - e^{-h/tau_m}): mean of e^{-t/tau_m} over the step.
    g1: f64,
    /// (tau_m / 2h)(1 - e^{-2h/tau_m}): mean of e^{-2t/tau_m}.
    g2: f64,
}

/// A motor's state after a step and the means over it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorOut {
    /// w(h).
    pub w: f64,
    /// Mean of w over the step.
    pub w_mean: f64,
    /// Mean of w^2 over the step.
    pub w_sq_mean: f64,
}

impl MotorStep {
    pub fn new(h: f64, tau_m: f64) -> MotorStep {
        if tau_m <= 0.0 {
            return MotorStep {
                h,
                e: 0.0,
                g1: 0.0,
                g2: 0.0,
            };
        }
        let x = h / tau_m;
        let e = (-x).exp();
        // 1 - e^{-x} without cancellation for small x
        let one_minus_e = -(-x).exp_m1();
        let one_minus_e2 = -(-2.0 * x).exp_m1();
        MotorStep {
            h,
            e,
            g1: one_minus_e / x,
            g2: one_minus_e2 / (2.0 * x),
        }
    }

    /// Advance a motor at speed w0 towards w_cmd over the step.
    #[inline]
    pub fn advance(&self, w0: f64, w_cmd: f64) -> MotorOut {
        let d = w0 - w_cmd;
        MotorOut {
            w: w_cmd + d * self.e,
            w_mean: w_cmd + d * self.g1,
            w_sq_mean: w_cmd * w_cmd + 2.0 * w_cmd * d * self.g1 + d * d * self.g2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_step_matches_a_fine_integration_and_its_means() {
        let (h, tau, w0, wc) = (1e-3, 0.03, 400.0, 650.0);
        let out = MotorStep::new(h, tau).advance(w0, wc);
        // w' = (wc - w) / tau by RK4 at h / 1000, with the means by the trapezoid rule
        let n = 1000;
        let k = h / n as f64;
        let f = |w: f64| (wc - w) / tau;
        let (mut w, mut sum, mut sum2) = (w0, 0.0, 0.0);
        for _ in 0..n {
            let w_prev = w;
            let (k1, k2) = (f(w), f(w + 0.5 * k * f(w)));
            let k3 = f(w + 0.5 * k * k2);
            let k4 = f(w + k * k3);
            w += k / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            sum += 0.5 * k * (w_prev + w);
            sum2 += 0.5 * k * (w_prev * w_prev + w * w);
        }
        assert!((out.w - w).abs() < 1e-9, "{} vs {w}", out.w);
        assert!((out.w_mean - sum / h).abs() < 1e-6);
        assert!(
            (out.w_sq_mean - sum2 / h).abs() < 1e-3,
            "{} vs {}",
            out.w_sq_mean,
            sum2 / h
        );
        // w += (w_cmd - w)(1 - e^{-h/tau}), the form of the brief
        assert!((out.w - (w0 + (wc - w0) * (1.0 - (-h / tau).exp()))).abs() < 1e-12);
    }

    #[test]
    fn zero_time_constant_is_an_ideal_motor() {
        let out = MotorStep::new(1e-3, 0.0).advance(400.0, 650.0);
        assert_eq!(out.w, 650.0);
        assert_eq!(out.w_mean, 650.0);
        assert_eq!(out.w_sq_mean, 650.0 * 650.0);
        // and the limit tau_m -> 0 is continuous (the mean square differs by ~ 2 w d tau_m / h)
        let small = MotorStep::new(1e-3, 1e-9).advance(400.0, 650.0);
        assert!((small.w - 650.0).abs() < 1e-9 && (small.w_sq_mean - 650.0 * 650.0).abs() < 1.0);
    }
}
