//! What the design report adds for the motor-level quadrotor: the allocation check and
//! the inner loop's phase margins.
//!
//! Allocation check: the ERG keeps the commands in the box B = {T in [0, T_max],
//! |tau| <= tau_max}; the rotors produce the parallelepiped P = {A f : f_i in
//! [f_min, f_max]}. B is inside P iff for every rotor i, with a_i = (a_iT, a_itau) row i
//! of A^-1: max over B of a_i^T u = max(0, a_iT T_max) + |a_itau| tau_max <= f_max and
//! min over B = min(0, a_iT T_max) - |a_itau| tau_max >= f_min (exact: a linear function's
//! extremes over a segment times a ball). Each failing pair (rotor, limit) is reported
//! with its corner (the T end and the torque direction) and the excess in N. Also: the
//! thrust range over which the whole torque ball is producible, and the torque producible
//! in every direction at T = 0, m g and T_max.
//!
//! Phase margin: eq. 12-14 with q~_I ~ (alpha/2) e for a small rotation alpha about an
//! axis e gives, per body axis with inertia J, tau = -(hp/2) alpha - hd alpha'; with the
//! motors' first-order lag (torque ~ w^2 ~ linear in w about hover, so the same lag) and
//! a delay T_d, the loop is
//!   L(s) = (hd s + hp/2) e^{-s T_d} / (J s^2 (tau_m s + 1)).
//! |L(j w)| decreases strictly in w (numerator ~ w, denominator ~ w^2 or w^3), so the
//! crossover is the unique root of |L| = 1, found by bisection on log w (deterministic).
//! PM = 180 deg + atan2(hd w_c, hp/2) - 180 deg - atan(tau_m w_c) - w_c T_d. T_d is the
//! controller's zero-order hold, erg_step / 2, plus any sensing delay. Below
//! [`PHASE_MARGIN_WARN_DEG`] the report warns. J's diagonal is used per axis (the
//! coupling of a non-diagonal J is ignored).

use super::mixer::Mixer;
use super::params::{Rotors, QUAD_X};
use crate::error::HarnessError;
use serde::Serialize;
use uav_erg::params::Params;
use uav_erg::scenario::Scenario;

/// The report warns when an axis's phase margin is below this \[deg\].
pub const PHASE_MARGIN_WARN_DEG: f64 = 45.0;

/// One failing corner of the ERG's box.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CornerFailure {
    /// PX4 rotor number (1..4).
    pub rotor: u8,
    /// "f_max" or "f_min".
    pub limit: &'static str,
    /// The corner's thrust \[N\] (0 or T_max).
    #[serde(rename = "T_N")]
    pub t: f64,
    /// The corner's torque (|tau| = tau_max) [N m].
    pub tau_nm: [f64; 3],
    /// How far the rotor's thrust leaves its range there \[N\].
    pub excess_n: f64,
}

/// The allocation check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AllocationCheck {
    /// The whole box is inside what the rotors can produce (yaw included).
    pub holds: bool,
    /// T_cap of `uav_erg::rotors::capacity` \[N\]: up to it every torque of the ball
    /// (roll and pitch, yaw being the mixer's slack, with `yaw_last`) is producible; the
    /// design flies min(T_max, T_cap) (row `rotor_capacity`).
    pub t_cap_n: f64,
    pub f_min_n: f64,
    pub f_max_n: f64,
    /// 4 f_max vs the scenario's T_max \[N\].
    pub rotor_thrust_max_n: f64,
    #[serde(rename = "T_max_N")]
    pub t_max: f64,
    pub tau_max_nm: f64,
    /// Thrust range with the whole torque ball |tau| <= tau_max producible (None: none).
    pub full_torque_thrust_range_n: Option<[f64; 2]>,
    /// Torque producible in every direction at T = 0, m g, T_max [N m].
    pub torque_available_nm: [(f64, f64); 3],
    pub failures: Vec<CornerFailure>,
}

/// Crossover and phase margin of one axis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AxisMargin {
    pub axis: &'static str,
    #[serde(rename = "J")]
    pub j: f64,
    pub crossover_rad_s: f64,
    pub phase_margin_deg: f64,
    /// The extra delay that would bring the margin to 0: PM / w_c \[s\].
    pub delay_margin_s: f64,
    pub warning: bool,
}

/// The inner loop's margins.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InnerLoopMargins {
    pub hp: f64,
    pub hd: f64,
    pub tau_m_s: f64,
    /// Total delay T_d = zoh_delay_s + sensing_delay_s \[s\].
    pub delay_s: f64,
    pub zoh_delay_s: f64,
    pub sensing_delay_s: f64,
    pub threshold_deg: f64,
    pub axes: Vec<AxisMargin>,
}

/// The quadrotor part of the design report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QuadAnalysis {
    /// The scenario's own `[rotors]` table (false: scenarios/paper.toml's).
    pub rotors_from_scenario: bool,
    pub allocation: AllocationCheck,
    pub inner_loop: InnerLoopMargins,
}

/// The sensing delay of the scenario's controller \[s\]: `[sensing] delay_samples`
/// whole controller samples of `erg.erg_step` each (the loop-side transport delay of
/// `harness::disturbance`; 0 without a `[sensing]` section).
pub fn sensing_delay_s(scenario: &Scenario) -> f64 {
    f64::from(scenario.sensing.delay_samples) * scenario.erg.erg_step
}

impl QuadAnalysis {
    pub fn new(scenario: &Scenario) -> Result<QuadAnalysis, HarnessError> {
        let rotors = Rotors::from_spec(&scenario.rotors_flown())?;
        let params = scenario.params();
        let zoh = 0.5 * params.erg.erg_step;
        Ok(QuadAnalysis {
            rotors_from_scenario: scenario.rotors.is_some(),
            allocation: allocation_check(&rotors, &params)?,
            inner_loop: inner_loop_margins(&params, rotors.tau_m, zoh, sensing_delay_s(scenario)),
        })
    }

    /// Any warning (a margin below the threshold; the allocation is the design's row
    /// `rotor_capacity`: T_max above T_cap is capped there, not warned of).
    pub fn warnings(&self) -> bool {
        self.inner_loop.axes.iter().any(|a| a.warning)
    }
}

/// The allocation check of the module doc.
pub fn allocation_check(rotors: &Rotors, params: &Params) -> Result<AllocationCheck, HarnessError> {
    let mixer = Mixer::new(rotors)?;
    let lim = &params.limits;
    let (lo, hi) = (mixer.f_min, mixer.f_max);
    let mut failures = Vec::new();
    let (mut t_lo, mut t_hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let mg = params.vehicle.m * params.vehicle.g;
    let mut avail = [
        (0.0, f64::INFINITY),
        (mg, f64::INFINITY),
        (lim.t_max, f64::INFINITY),
    ];
    for (i, g) in QUAD_X.iter().enumerate() {
        let a_t = mixer.a_inv[(i, 0)];
        let a_tau = nalgebra::Vector3::new(
            mixer.a_inv[(i, 1)],
            mixer.a_inv[(i, 2)],
            mixer.a_inv[(i, 3)],
        );
        let n = a_tau.norm();
        let dir = if n > 0.0 { a_tau / n } else { a_tau };
        // the T end of the box where a_t T is largest / smallest
        let (t_up, t_down) = if a_t >= 0.0 {
            (lim.t_max, 0.0)
        } else {
            (0.0, lim.t_max)
        };
        let up = a_t * t_up + n * lim.tau_max;
        if up > hi {
            failures.push(CornerFailure {
                rotor: g.number,
                limit: "f_max",
                t: t_up,
                tau_nm: (lim.tau_max * dir).into(),
                excess_n: up - hi,
            });
        }
        let down = a_t * t_down - n * lim.tau_max;
        if down < lo {
            failures.push(CornerFailure {
                rotor: g.number,
                limit: "f_min",
                t: t_down,
                tau_nm: (-lim.tau_max * dir).into(),
                excess_n: lo - down,
            });
        }
        if a_t > 0.0 {
            t_hi = t_hi.min((hi - n * lim.tau_max) / a_t);
            t_lo = t_lo.max((lo + n * lim.tau_max) / a_t);
        }
        for (t, a) in &mut avail {
            let room = (hi - a_t * *t).min(a_t * *t - lo).max(0.0);
            *a = a.min(if n > 0.0 { room / n } else { f64::INFINITY });
        }
    }
    let range = (t_lo <= t_hi).then_some([t_lo.max(0.0), t_hi]);
    let spec = uav_erg::rotors::RotorsSpec {
        arm_m: rotors.r[0].norm(),
        k_f: rotors.k_f,
        k_m: rotors.k_m,
        w_min: rotors.w_min,
        w_max: rotors.w_max,
        tau_m: rotors.tau_m,
        k_d: rotors.k_d,
        c_d: rotors.c_d.into(),
        spin: Some(rotors.spin.map(|s| s as i32)),
        priority: rotors.priority,
    };
    let t_cap = uav_erg::rotors::capacity::capacity(&spec, lim.tau_max)?.t_cap;
    Ok(AllocationCheck {
        holds: failures.is_empty(),
        t_cap_n: t_cap,
        f_min_n: lo,
        f_max_n: hi,
        rotor_thrust_max_n: 4.0 * hi,
        t_max: lim.t_max,
        tau_max_nm: lim.tau_max,
        full_torque_thrust_range_n: range,
        torque_available_nm: avail,
        failures,
    })
}

/// |L(j w)| of the module doc.
fn loop_gain(j: f64, hp: f64, hd: f64, tau_m: f64, w: f64) -> f64 {
    (hd * hd * w * w + 0.25 * hp * hp).sqrt() / (j * w * w * (1.0 + tau_m * tau_m * w * w).sqrt())
}

/// Crossover [rad/s] and phase margin \[deg\] of L(s) (module doc).
pub fn crossover_and_margin(j: f64, hp: f64, hd: f64, tau_m: f64, delay: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (1e-6f64.ln(), 1e9f64.ln());
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if loop_gain(j, hp, hd, tau_m, mid.exp()) > 1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let w = (0.5 * (lo + hi)).exp();
    let pm = (hd * w).atan2(0.5 * hp) - (tau_m * w).atan() - w * delay;
    (w, pm.to_degrees())
}

/// The margins of the three axes.
pub fn inner_loop_margins(params: &Params, tau_m: f64, zoh: f64, sensing: f64) -> InnerLoopMargins {
    let (hp, hd) = (params.gains.hp, params.gains.hd);
    let delay = zoh + sensing;
    let axes = ["roll", "pitch", "yaw"]
        .iter()
        .enumerate()
        .map(|(k, &axis)| {
            let j = params.vehicle.j[(k, k)];
            let (w, pm) = crossover_and_margin(j, hp, hd, tau_m, delay);
            AxisMargin {
                axis,
                j,
                crossover_rad_s: w,
                phase_margin_deg: pm,
                delay_margin_s: (pm.to_radians() / w).max(0.0),
                warning: pm < PHASE_MARGIN_WARN_DEG,
            }
        })
        .collect();
    InnerLoopMargins {
        hp,
        hd,
        tau_m_s: tau_m,
        delay_s: delay,
        zoh_delay_s: zoh,
        sensing_delay_s: sensing,
        threshold_deg: PHASE_MARGIN_WARN_DEG,
        axes,
    }
}

impl QuadAnalysis {
    /// The readable report section.
    pub fn text(&self) -> String {
        use std::fmt::Write as _;
        let mut o = String::new();
        let a = &self.allocation;
        let _ = writeln!(
            o,
            "\nquadrotor plant (--plant quadrotor; rotors from {})",
            if self.rotors_from_scenario {
                "the scenario's [rotors]"
            } else {
                "scenarios/paper.toml: the scenario has no [rotors]"
            }
        );
        let _ = writeln!(
            o,
            "  allocation check: the ERG's box T in [0, {}] N, |tau| <= {} N m inside what the rotors produce (f_i in [{:.4}, {:.4}] N, 4 f_max = {:.4} N)",
            a.t_max, a.tau_max_nm, a.f_min_n, a.f_max_n, a.rotor_thrust_max_n
        );
        if a.holds {
            let _ = writeln!(o, "  [holds] every corner of the box is producible");
        } else {
            let _ = writeln!(
                o,
                "  {} T_cap = {:.4} N (row rotor_capacity): the margins fly T_max = {:.4} N; {} corner(s) of the scenario's box are not producible:",
                if a.t_max <= a.t_cap_n { "[holds]" } else { "[capped]" },
                a.t_cap_n,
                a.t_max.min(a.t_cap_n),
                a.failures.len()
            );
            for f in &a.failures {
                let _ = writeln!(
                    o,
                    "    T = {:.4} N, tau = ({:+.4}, {:+.4}, {:+.4}) N m: rotor {} beyond {} by {:.4} N",
                    f.t, f.tau_nm[0], f.tau_nm[1], f.tau_nm[2], f.rotor, f.limit, f.excess_n
                );
            }
        }
        match a.full_torque_thrust_range_n {
            Some([lo, hi]) => {
                let _ = writeln!(o, "  the whole torque ball |tau| <= tau_max is producible for T in [{lo:.4}, {hi:.4}] N");
            }
            None => {
                let _ = writeln!(
                    o,
                    "  the whole torque ball |tau| <= tau_max is producible at no thrust"
                );
            }
        }
        for (t, tau) in a.torque_available_nm {
            let _ = writeln!(
                o,
                "  torque producible in every direction at T = {t:.4} N: {tau:.4} N m"
            );
        }
        let m = &self.inner_loop;
        let _ = writeln!(
            o,
            "\ninner loop margins: L(s) = (hd s + hp/2) e^(-s T_d) / (J s^2 (tau_m s + 1)), hp = {}, hd = {}, tau_m = {} s, T_d = {} s (zero-order hold {} s + sensing {} s)",
            m.hp, m.hd, m.tau_m_s, m.delay_s, m.zoh_delay_s, m.sensing_delay_s
        );
        for ax in &m.axes {
            let _ = writeln!(
                o,
                "  [{}] {:<5} J = {:.6}: crossover {:.2} rad/s, phase margin {:.2} deg (threshold {} deg), delay margin {:.3} ms",
                if ax.warning { "WARNING" } else { "holds" },
                ax.axis,
                ax.j,
                ax.crossover_rad_s,
                ax.phase_margin_deg,
                m.threshold_deg,
                1e3 * ax.delay_margin_s
            );
        }
        if m.axes.iter().any(|a| a.warning) {
            let _ = writeln!(
                o,
                "  WARNING: phase margin below {} deg: slower motors or delay need softer inner-loop gains hp, hd (see scenarios/paper_motors30.toml)",
                m.threshold_deg
            );
        }
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Complex;

    const J: f64 = 0.0082;
    const HP: f64 = 22.4808;
    const HD: f64 = 3.7768;

    #[test]
    fn no_lag_no_delay_matches_the_closed_form() {
        // J^2 w^4 = hd^2 w^2 + hp^2 / 4  =>  w^2 = (hd^2 + sqrt(hd^4 + J^2 hp^2)) / (2 J^2)
        let w2 = (HD.powi(2) + (HD.powi(4) + J * J * HP * HP).sqrt()) / (2.0 * J * J);
        let (w, pm) = crossover_and_margin(J, HP, HD, 0.0, 0.0);
        assert!((w - w2.sqrt()).abs() < 1e-9 * w, "{w} vs {}", w2.sqrt());
        assert!((pm - (2.0 * HD * w / HP).atan().to_degrees()).abs() < 1e-9);
        assert!(
            (w - 460.0).abs() < 1.0,
            "the paper's crossover, about 460 rad/s: {w}"
        );
    }

    #[test]
    fn the_margin_is_where_the_complex_loop_gain_meets_minus_one() {
        for (tau, delay) in [(0.001, 0.0005), (0.005, 0.0), (0.03, 0.0005)] {
            let (w, pm) = crossover_and_margin(J, HP, HD, tau, delay);
            let s = Complex::new(0.0, w);
            let l = (s * HD + HP / 2.0) * (-s * delay).exp() / (s * s * J * (s * tau + 1.0));
            assert!((l.norm() - 1.0).abs() < 1e-9, "|L| = {}", l.norm());
            let arg = l.arg().to_degrees(); // in (-180, 180]; the margin is arg + 180
            let expected = if pm > 0.0 { pm - 180.0 } else { pm + 180.0 };
            assert!((arg - expected).abs() < 1e-6, "arg {arg} vs pm {pm}");
        }
    }

    /// The linear loop J a'' = tau_applied, tau_applied' = (tau_cmd(t - T) - tau_applied) / tau_m,
    /// tau_cmd = -(hp/2) a - hd a', simulated (RK4 on the lag, exact delay buffer): the
    /// largest |a| over the last second of 3 s from a = 0.01.
    fn simulate(tau_m: f64, delay: f64) -> f64 {
        let h = 1e-5;
        let n_delay = (delay / h).round() as usize;
        let mut buf = std::collections::VecDeque::from(vec![0.0; n_delay + 1]);
        let (mut a, mut ad, mut tq) = (0.01f64, 0.0f64, 0.0f64);
        let mut peak: f64 = 0.0;
        let steps = (3.0 / h) as usize;
        for k in 0..steps {
            buf.push_back(-(HP / 2.0) * a - HD * ad);
            let cmd = buf.pop_front().unwrap();
            // semi-implicit Euler at 10 us: far below every time constant here
            tq += h * (cmd - tq) / tau_m;
            ad += h * tq / J;
            a += h * ad;
            if k > steps * 2 / 3 {
                peak = peak.max(a.abs());
            }
        }
        peak
    }

    #[test]
    fn the_delay_margin_separates_decaying_from_growing_oscillations() {
        let tau = 0.005;
        let (w, pm) = crossover_and_margin(J, HP, HD, tau, 0.0);
        let dm = pm.to_radians() / w;
        let (below, above) = (simulate(tau, 0.85 * dm), simulate(tau, 1.15 * dm));
        assert!(
            below < 1e-4,
            "below the delay margin the loop settles: {below}"
        );
        assert!(above > 0.01, "above it the oscillation grows: {above}");
    }
}
