//! The guarantee table of a scenario (SPEC section 15): the design's rows
//! (`uav_erg::design::certificate::guarantees`) and the scenario's own declared
//! disturbances (`[wind]`, `[mismatch]`, `[sensing]`, `[[faults]]`), each checked
//! against the margins in force.
//!
//! The rule (README "Where the guarantees end"):
//! - a disturbance acting on the **outer loop** (wind, mass and thrust-coefficient
//!   mismatch, position, velocity and attitude noise) is covered only by the robust
//!   margin: its residual acceleration |d - d^| must stay within d_max. The residual is
//!   estimated from the section ([`outer_residual`]): the wind's drag on the hovering
//!   rotors at the mean wind plus 3 sigma of turbulence, the mass error at T_max, and
//!   (only when the design was not told of it) the noise at 5 sigma per axis through
//!   the gains and the observer; with the observer
//!   on, a constant part counts by the deviation its initial jump causes before the
//!   observer has converged (d0 lambda / (L - lambda) max_t (e^-lambda t - e^-L t), times
//!   the output filter's factor), turbulence by the observer's high-pass at the
//!   turbulence's corner frequency (`uav_erg::observer::residual_gain`). The
//!   residuals of all declared disturbances add up against the one d_max.
//!   Residual > d_max, or no robust margin: the rows of thrust, attitude, walls and
//!   spheres become not covered;
//! - a disturbance acting on the **inner loop** (rotor faults, inertia or arm mismatch,
//!   a sensing delay, attitude and rate noise the design was not told of) is covered by
//!   no margin: the torque and attitude rows become not covered;
//! - the declared `[sensing]` noise is the design's own (`Scenario::params` passes it as
//!   `Params::noise`): its reserves (`uav_erg::design::noise`) cover it, and the design's
//!   `sensing_noise` row says at which quantile.
//!
//! - with `[rotors]` (the motor-level plant), the inner loop's phase margin with the motor
//!   lag and the zero-order hold (the design report's analysis) must reach its 45 deg
//!   threshold: the held-reference flights fly the ideal plant, so below it every row
//!   becomes not covered (row `rotors_inner_loop`).
//!
//! An estimate, not a proof: the rows it leaves standing keep their own status.

use crate::quad::analysis::QuadAnalysis;
use uav_erg::design::certificate::{Guarantee, Status};
use uav_erg::design::Design;
use uav_erg::observer;
use uav_erg::scenario::Scenario;

/// The outer-loop rows a residual beyond d_max takes down.
const OUTER: [&str; 2] = ["thrust", "attitude"];
/// The inner-loop rows an inner-loop disturbance takes down.
const INNER: [&str; 2] = ["torque", "attitude"];

/// One declared disturbance and what it does.
struct Declared {
    section: &'static str,
    /// Residual acceleration estimate [m/s^2] (outer loop), with its constant part.
    outer: Option<(f64, f64)>,
    /// Why the inner loop is disturbed (none if not).
    inner: Option<String>,
}

/// The declared disturbances of a scenario.
fn declared(s: &Scenario, d: &Design) -> Vec<Declared> {
    let p = &d.params;
    let (m, g, t_max) = (p.vehicle.m, p.vehicle.g, p.limits.t_max);
    let mut out = Vec::new();
    if let Some(w) = &s.wind {
        let v = nalgebra::Vector3::from(w.mean).norm();
        let (rotor, cd) = s.rotors.as_ref().map_or((0.0, 0.0), |r| {
            let w_h = (m * g / (4.0 * r.k_f)).sqrt();
            (
                4.0 * r.k_d * w_h / m,
                r.c_d.iter().cloned().fold(0.0, f64::max) / m,
            )
        });
        let mean = rotor * v + cd * v * v;
        let (turb, corner) = w.turbulence.map_or((0.0, 0.0), |t| {
            let sig = t.sigma.iter().cloned().fold(0.0, f64::max);
            let len = t.length.iter().cloned().fold(f64::INFINITY, f64::min);
            let speed = t.airspeed.unwrap_or(v.max(1.0));
            ((rotor + 2.0 * cd * v) * 3.0 * sig, speed / len)
        });
        let turb = turb * observer::residual_gain(p.erg.observer_bandwidth, corner);
        out.push(Declared {
            section: "wind",
            outer: Some((turb, mean)),
            inner: None,
        });
    }
    let mm = &s.mismatch;
    if !mm.is_none() {
        let thrust = ((1.0 / mm.mass - 1.0).abs() + (mm.k_f - 1.0).abs()) * t_max / m;
        let inner = (mm.inertia != 1.0 || mm.arm_length != 1.0 || mm.k_f != 1.0).then(|| {
            format!(
                "inertia x{}, arm x{}, k_f x{}",
                mm.inertia, mm.arm_length, mm.k_f
            )
        });
        out.push(Declared {
            section: "mismatch",
            outer: (thrust > 0.0).then_some((0.0, thrust)),
            inner,
        });
    }
    let sn = &s.sensing;
    if !sn.is_exact() {
        // the noise is the design's own when it was declared to it (Scenario::params):
        // then its reserves cover it (uav_erg::design::noise) and only a delay is left
        let declared = d.params.noise == s.params().noise;
        let k = 5.0 * 3f64.sqrt(); // 5 sigma on each of three axes
        let gains = &p.gains;
        let mut told = p.clone();
        told.noise = s.params().noise;
        let noise = k
            * (gains.kp * sn.sigma_p
                + gains.kd * sn.sigma_v
                + uav_erg::design::noise::estimate_std(&told)
                + g * sn.sigma_attitude_deg.to_radians());
        let noisy_inner = !declared && (sn.sigma_attitude_deg > 0.0 || sn.sigma_omega > 0.0);
        let inner = (noisy_inner || sn.delay_samples > 0).then(|| {
            if declared {
                format!(
                    "a delay of {} samples (the noise is covered by the design's reserves)",
                    sn.delay_samples
                )
            } else {
                format!(
                    "attitude noise {} deg, rate noise {} rad/s, delay {} samples",
                    sn.sigma_attitude_deg, sn.sigma_omega, sn.delay_samples
                )
            }
        });
        out.push(Declared {
            section: "sensing",
            outer: (!declared && noise > 0.0).then_some((noise, 0.0)),
            inner,
        });
    }
    if !s.faults.is_empty() {
        out.push(Declared {
            section: "faults",
            outer: None,
            inner: Some(format!("{} rotor fault(s)", s.faults.len())),
        });
    }
    out
}

/// The residual |d - d^| a (varying, constant) pair of accelerations amounts to for the
/// robust margin's ISS bound: the constant part through the observer's convergence
/// (module docs), or in full without the observer.
pub fn outer_residual(d: &Design, varying: f64, constant: f64) -> f64 {
    let l = d.params.erg.observer_bandwidth;
    let lambda = d.robust.map_or(0.0, |r| r.lambda);
    if l <= 0.0 || lambda <= 0.0 || l <= lambda {
        return varying + constant;
    }
    let r = lambda / l;
    let peak = r.powf(lambda / (l - lambda)) - r.powf(l / (l - lambda));
    // the output filter's error is at most STEP_RESIDUAL_FACTOR e^(-L t) (observer)
    varying + constant * observer::STEP_RESIDUAL_FACTOR * lambda / (l - lambda) * peak
}

/// The scenario's guarantee table: the design's rows, the declared disturbances' rows,
/// and the constraint rows they take down marked not covered.
pub fn scenario_guarantees(s: &Scenario, d: &Design) -> Vec<Guarantee> {
    let mut rows = d.guarantees.clone();
    let d_max = d.params.erg.disturbance_accel_max;
    let margin = if d_max > 0.0 { "robust" } else { "none" };
    let decs = declared(s, d);
    // the residuals add up: one d_max bounds them together
    let total: f64 = decs
        .iter()
        .filter_map(|x| x.outer)
        .map(|(v, c)| outer_residual(d, v, c))
        .sum();
    for dec in decs {
        let mut down: Vec<(&str, String)> = Vec::new();
        if let Some((varying, constant)) = dec.outer {
            let r = outer_residual(d, varying, constant);
            let ok = d_max > 0.0 && total <= d_max;
            let why = if d_max > 0.0 {
                format!(
                    "[{}] residual estimate {r:.3} m/s^2 (all declared disturbances {total:.3}) {} d_max = {d_max}",
                    dec.section,
                    if ok { "<=" } else { ">" }
                )
            } else {
                format!(
                    "[{}] acts on the outer loop (residual estimate {r:.3} m/s^2) and no robust margin is on (erg.disturbance_accel_max = 0)",
                    dec.section
                )
            };
            rows.push(
                Guarantee::new(
                    dec.section,
                    margin,
                    if ok {
                        Status::Sampled
                    } else {
                        Status::NotCovered
                    },
                    &format!("{why} (estimate of harness/src/coverage.rs)"),
                )
                .with("residual_estimate", r)
                .with("residual_estimate_total", total)
                .with("d_max", d_max),
            );
            if !ok {
                for c in OUTER {
                    down.push((c, why.clone()));
                }
                down.push(("wall", why.clone()));
                down.push(("sphere", why.clone()));
            }
        }
        if let Some(what) = &dec.inner {
            let why = format!(
                "[{}] disturbs the inner loop ({what}): no margin accounts for it",
                dec.section
            );
            rows.push(Guarantee::new(
                &format!("{}_inner_loop", dec.section),
                "none",
                Status::NotCovered,
                &why,
            ));
            for c in INNER {
                down.push((c, why.clone()));
            }
        }
        for (c, why) in down {
            take_down(&mut rows, c, &why);
        }
    }
    if let Some(il) = s
        .rotors
        .as_ref()
        .and_then(|_| QuadAnalysis::new(s).ok())
        .map(|q| q.inner_loop)
    {
        // the motor lag the held flights (ideal plant) do not fly: the inner loop's
        // linear phase margin with it and the zero-order hold (and a sensing delay)
        let worst = il
            .axes
            .iter()
            .map(|a| a.phase_margin_deg)
            .fold(f64::INFINITY, f64::min);
        let ok = worst >= il.threshold_deg;
        let why = format!(
            "[rotors] the inner loop with the {} s motor lag has a {worst:.2} deg phase margin ({} {} deg)",
            il.tau_m_s,
            if ok { ">=" } else { "<" },
            il.threshold_deg
        );
        rows.push(
            Guarantee::new(
                "rotors_inner_loop",
                "none",
                if ok { Status::Proved } else { Status::NotCovered },
                &format!("{why}: the linearized loop L(s) = (hd s + hp/2) e^(-s T_d) / (J s^2 (tau_m s + 1)) per axis (Nyquist); the held-reference flights fly the ideal plant, so a margin below the threshold takes every row down"),
            )
            .with("phase_margin_deg", worst)
            .with("threshold_deg", il.threshold_deg)
            .with("tau_m_s", il.tau_m_s),
        );
        if !ok {
            for c in ["thrust", "torque", "attitude", "wall", "sphere"] {
                take_down(&mut rows, c, &why);
            }
        }
    }
    crate::fault_tolerant::guarantee_rows(s, &mut rows);
    rows
}

/// Mark constraint `c`'s rows (every margin kind, `c[k]` included) not covered.
fn take_down(rows: &mut [Guarantee], c: &str, why: &str) {
    for g in rows.iter_mut().filter(|g| {
        g.margin != "none" && (g.constraint == c || g.constraint.starts_with(&format!("{c}[")))
    }) {
        if g.status != Status::NotCovered {
            g.status = Status::NotCovered;
            g.basis = format!("{why}; was: {}", g.basis);
        }
    }
}

/// The not-covered rows of a table, as one line ("" when none).
pub fn not_covered_line(rows: &[Guarantee]) -> String {
    let names: Vec<String> = rows
        .iter()
        .filter(|g| g.status == Status::NotCovered)
        .map(|g| format!("{} ({})", g.constraint, g.margin))
        .collect();
    names.join(", ")
}
