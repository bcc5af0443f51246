//! The motors: w' = (w_cmd - w) / tau_m (SPEC section 12), integrated exactly over a
//! physics step of length h with w_cmd held:
//! w(t) = w_cmd + (w0 - w_cmd) e^{-t / tau_m}, so w(h) = w0 + (w_cmd - w0)(1 - e^{-h/tau_m}).
//! The thrust over the step uses the exact means of w and w^2 over it (the impulse of
//! k_f w^2 is then exact for the step); tau_m = 0 means w = w_cmd at once.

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
