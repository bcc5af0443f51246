//! The offline design (SPEC section 4): everything that depends only on the
//! parameters, computed once into an immutable [`Design`] that the per-sample code
//! borrows. Deterministic: the same parameters give the same design, bit for bit.
//!
//! # Example
//! ```
//! use uav_erg::{design::Design, params::Params};
//! let d = Design::new(&Params::paper()).unwrap();
//! assert!(d.epsilon > 0.0 && d.epsilon < 1.0);
//! assert!(d.params.limits.dalpha < d.dalpha_max); // eq. 19 (E1)
//! for c in &d.conditions {
//!     println!("{}: {} ({})", c.name, c.value, if c.holds { "holds" } else { "fails" });
//! }
//! ```

pub mod certificate;
pub mod data;
pub mod inner;
pub mod lmi;
pub mod noise;
pub mod outer;
pub mod robust;

use crate::error::ParamError;
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use crate::params::Params;
#[cfg(feature = "std")]
use nalgebra::Vector2;
use nalgebra::{Matrix2, Matrix3};
use serde::Serialize;

/// One condition of the paper's theorems, evaluated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Condition {
    pub name: String,
    /// The measured quantity (its meaning is in `rule`).
    pub value: f64,
    pub holds: bool,
    pub rule: String,
}

/// The offline design: thresholds, Lyapunov matrices and the theory report.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// The validated parameters (wall normals normalized).
    pub params: Params,
    /// J^-1.
    pub j_inv: Matrix3<f64>,
    /// epsilon of eq. 11.
    pub epsilon: f64,
    /// The admissible Delta-alpha for this epsilon (corrected Q_Out, E1) \[rad\].
    pub dalpha_max: f64,
    /// Gamma_dalpha = chi_Out(Delta-alpha) (eq. 32).
    pub gamma_dalpha: f64,
    /// eta of eq. 15 and its bound eta_bar (Prop. 2).
    pub eta: f64,
    pub eta_bar: f64,
    /// K = hp + eta (hd - eta l3), the denominator of phi_In over 2 (eq. 20).
    pub phi_in_gain: f64,
    /// Gamma_tau (eq. 35) and the largest level set inside |tau| <= tau_max.
    pub gamma_tau: f64,
    pub gamma_tau_level: f64,
    /// phi_In(Gamma_tau) \[rad\]: restriction (37) asks Delta-alpha below it.
    pub phi_in_gamma_tau: f64,
    /// P_W (eq. 47) and P_T (eq. 42), 2x2 (the 6x6 forms are these (x) I3).
    pub p_w: Matrix2<f64>,
    pub p_t: Matrix2<f64>,
    /// c_W^T P_W^-1 c_W, the denominator of Gamma_W and Gamma_obs (eq. 48, 51-52).
    pub cw_pinv_cw: f64,
    /// Gamma_T (eq. 44).
    pub gamma_t: f64,
    /// chi_Out(alpha) at 0.5 deg steps from 0 to Delta-alpha: (alpha \[rad\], chi).
    pub chi_table: Vec<(f64, f64)>,
    /// The theory report.
    pub conditions: Vec<Condition>,
    /// The robust margin when `erg.disturbance_accel_max` > 0: then `p_w` and
    /// `cw_pinv_cw` are its decaying P, and `params`' walls and spheres are tightened
    /// by its bound (the constraints the ERG enforces).
    pub robust: Option<robust::RobustMargin>,
    /// The certificate: the sampled-data check, the cascade's sampled excursion beyond
    /// the level sets of (43) and the trajectory margins' tightening, all for this
    /// design ([`certificate`]); walls, spheres and Gamma_T are tightened by it.
    pub certificate: certificate::Certificate,
    /// The guarantee table ([`certificate::guarantees`]).
    pub guarantees: Vec<certificate::Guarantee>,
}

/// Resolution of [`Design::chi_table`].
pub const CHI_TABLE_STEP_DEG: f64 = 0.5;

/// [`Design::chi_table`] for validated `params` and epsilon (eq. 21).
fn chi_table(params: &Params, epsilon: f64) -> Vec<(f64, f64)> {
    let (kp, kd, g, dalpha) = (
        params.gains.kp,
        params.gains.kd,
        params.vehicle.g,
        params.limits.dalpha,
    );
    let n = (dalpha.to_degrees() / CHI_TABLE_STEP_DEG).floor() as usize;
    (0..=n)
        .map(|i| (i as f64 * CHI_TABLE_STEP_DEG).to_radians())
        .chain(std::iter::once(dalpha))
        .filter_map(|a| outer::chi_out(kp, kd, epsilon, g, a).map(|c| (a, c)))
        .collect()
}

impl Design {
    /// Run the offline design. Errors name the field and the rule; theory conditions
    /// that fail but still let the controller run are reported in `conditions`.
    #[cfg(feature = "std")]
    pub fn new(params: &Params) -> Result<Design, ParamError> {
        let params = params.validated()?;
        let (g, veh, lim) = (params.gains, params.vehicle.clone(), params.limits);
        let (kp, kd) = (g.kp, g.kd);

        // 1-2. epsilon and the admissible Delta-alpha (E1)
        let (epsilon, dalpha_max) = match params.choices.epsilon {
            Some(e) => (e, outer::dalpha_max(kp, kd, e)),
            None => outer::best_epsilon(kp, kd),
        };
        if lim.dalpha >= dalpha_max {
            return Err(ParamError::invalid(
                "dalpha_deg",
                format!(
                    "{:.4} (admissible < {:.4} for epsilon = {:.4})",
                    lim.dalpha.to_degrees(),
                    dalpha_max.to_degrees(),
                    epsilon
                ),
                "Delta-alpha must keep Q_Out positive definite and cos > epsilon (eq. 19, E1)",
            ));
        }
        // 3. chi_Out and Gamma_dalpha (eq. 21, 32)
        let gamma_dalpha = outer::chi_out(kp, kd, epsilon, veh.g, lim.dalpha).ok_or_else(|| {
            ParamError::invalid(
                "dalpha_deg",
                lim.dalpha.to_degrees(),
                "Q_Out(Delta-alpha) is not positive definite",
            )
        })?;
        let chi_table = chi_table(&params, epsilon);

        // 4. eta, phi_In (eq. 15, 20)
        let eta_bar = inner::eta_bar(&g, &veh.j);
        let eta = params
            .choices
            .eta
            .unwrap_or_else(|| inner::choose_eta(&g, &veh.j));
        if eta >= eta_bar {
            return Err(ParamError::invalid(
                "eta",
                format!("{eta} (eta_bar = {eta_bar})"),
                "eta must lie in (0, eta_bar) (Prop. 2)",
            ));
        }
        let phi_in_gain = inner::phi_in_gain(&g, eta, &veh.j);

        // 5. Gamma_tau (eq. 35, E3) and restriction (37); redone below with tau_max
        // less the sensing noise's reserve (design::noise) when there is one
        let gt = inner::gamma_tau(&g, eta, &veh.j, lim.tau_max);
        let phi_in_gamma_tau = inner::phi_in(gt.gamma_tau, phi_in_gain);

        // 6. P_W, P_T (eq. 47, 42) and Gamma_T (eq. 44)
        let pw = lmi::solve("P_W", kp, kd, lim.dalpha, Vector2::new(1.0, 0.0))?;
        let c_t = Vector2::new(kp, kd);
        let pt = lmi::solve("P_T", kp, kd, lim.dalpha, c_t)?;
        let rm = match params.erg.disturbance_accel_max {
            d if d > 0.0 => Some(robust::design(kp, kd, lim.dalpha, d)?),
            _ => None,
        };
        let pw = rm.map_or(pw, |r| r.lyap);
        let cw_pinv_cw = pw.q[(0, 0)];
        let gamma_t_of =
            |t_max: f64| (t_max - veh.m * veh.g).powi(2) / (veh.m * veh.m * c_t.dot(&(pt.q * c_t)));
        let gamma_t = gamma_t_of(lim.t_max);

        let d = Design {
            j_inv: veh.j.try_inverse().unwrap_or_else(Matrix3::zeros),
            epsilon,
            dalpha_max,
            gamma_dalpha,
            eta,
            eta_bar,
            phi_in_gain,
            gamma_tau: gt.gamma_tau,
            gamma_tau_level: gt.gamma_level,
            phi_in_gamma_tau,
            p_w: pw.p,
            p_t: pt.p,
            cw_pinv_cw,
            gamma_t,
            chi_table,
            conditions: Vec::new(),
            robust: rm,
            certificate: certificate::Certificate::default(),
            guarantees: Vec::new(),
            params,
        };
        // 7. the certificate (SPEC section 15): the sampled-data inner loop, then the
        // sampled bounds of the paper's design, and the thresholds tightened by them
        let zoh = certificate::zoh_radius(&d);
        if zoh >= certificate::ZOH_RADIUS_MAX {
            let limit = certificate::erg_step_limit(&d);
            let value = if limit > 0.0 {
                format!(
                    "{} s (spectral radius {zoh:.6}; it is < 1 below erg_step = {limit:.6} s)",
                    d.params.erg.erg_step
                )
            } else {
                format!(
                    "{} s (spectral radius {zoh:.6} for every erg_step: the inner loop is too slow for the outer one, raise hp or lower kp, kd)",
                    d.params.erg.erg_step
                )
            };
            return Err(ParamError::invalid(
                "erg_step",
                value,
                "hover must be stable for the cascade sampled at erg_step (the linearization's spectral radius certificate::zoh_radius < 1)",
            ));
        }
        let cert = certificate::certify(&d);
        let noise = cert.noise.in_force();
        // the sampled overshoot must leave half (else the inner loop is too slow for the
        // outer one); the noise's reserve only something (a slow flight, not an unsafe one)
        if cert.alpha_tightening >= 0.5 * lim.dalpha
            || cert.alpha_tightening + noise.alpha >= lim.dalpha
        {
            return Err(ParamError::invalid(
                "dalpha_deg",
                format!(
                    "{:.4} (the held-reference flights overshoot it by {:.4} deg and the attitude noise takes {:.4} deg: the margins would enforce {:.4} deg)",
                    lim.dalpha.to_degrees(),
                    (cert.alpha_tightening / certificate::SAFETY_FACTOR).to_degrees(),
                    noise.alpha.to_degrees(),
                    (lim.dalpha - cert.alpha_tightening - noise.alpha).to_degrees()
                ),
                "the attitude's sampled overshoot must leave at least half of Delta-alpha, and with the noise reserve some of it, to enforce (an inner loop too slow for the outer one: raise hp, or lower kp, kd; or less attitude noise)",
            ));
        }
        let t_eff = lim.t_max - cert.thrust_tightening - cert.robust_thrust - noise.thrust;
        if t_eff <= veh.m * veh.g {
            return Err(ParamError::invalid(
                "T_max",
                format!(
                    "{} N (minus {:.4} N for the cascade's excursion, {:.4} N for d_max = {} and {:.4} N for the sensing noise leaves {:.4} N <= m g = {:.4} N)",
                    lim.t_max,
                    cert.thrust_tightening,
                    cert.robust_thrust,
                    d.params.erg.disturbance_accel_max,
                    noise.thrust,
                    t_eff,
                    veh.m * veh.g
                ),
                "T_max must exceed m g plus the thrust the certified margins reserve (robust margin: |kp e + kd v| under d_max)",
            ));
        }
        // Gamma_tau with the noise's torque reserved (a smaller set than the one the
        // held-reference flights started from: what they measured stays an upper bound)
        let gt = if noise.torque > 0.0 {
            inner::gamma_tau(&g, eta, &veh.j, lim.tau_max - noise.torque)
        } else {
            gt
        };
        let d = Design {
            gamma_tau: gt.gamma_tau,
            gamma_tau_level: gt.gamma_level,
            phi_in_gamma_tau: inner::phi_in(gt.gamma_tau, phi_in_gain),
            gamma_t: gamma_t_of(t_eff),
            gamma_dalpha: d.gamma_dalpha * cert.gamma_dalpha_scale,
            certificate: cert,
            ..d
        };
        d.tightened().report_and_check()
    }

    /// The design for `params` reusing this one's offline part: when `params` has the
    /// same vehicle, gains, limits and design choices (the inputs of steps 1-6), only
    /// the walls, spheres and ERG tuning change, and only the theory report and
    /// Theorem 2's check are redone. The result equals `Design::new(params)` bit for bit
    /// (`tests/validation.rs`); otherwise this is `Design::new(params)`. For campaigns
    /// of many geometries around one vehicle.
    #[cfg(feature = "std")]
    pub fn with_constraints(&self, params: &Params) -> Result<Design, ParamError> {
        let p = &self.params;
        if params.vehicle != p.vehicle
            || params.gains != p.gains
            || params.limits != p.limits
            || params.choices != p.choices
            || params.erg.disturbance_accel_max != p.erg.disturbance_accel_max
            // the certificate's inputs
            || params.erg.erg_step != p.erg.erg_step
            || params.erg.dsm != p.erg.dsm
            || params.erg.horizon_s != p.erg.horizon_s
            || params.noise != p.noise
        {
            return Design::new(params);
        }
        let mut d = self.clone();
        d.params = params.validated()?;
        d.tightened().report_and_check()
    }

    /// Walls moved and spheres grown by the certificate's position tightening plus the
    /// robust margin's bound (when on).
    #[cfg(feature = "std")]
    fn tightened(mut self) -> Design {
        let b = self.certificate.position_tightening
            + self.certificate.noise.in_force().position
            + self.robust.map_or(0.0, |r| r.bound);
        if b > 0.0 {
            for w in &mut self.params.walls {
                w.d -= b; // c^T p + d >= b, |c| = 1 after validation
            }
            for s in &mut self.params.spheres {
                s.radius += b;
            }
        }
        self
    }

    /// The design carried as data (see [`data`]): the parameters and every offline
    /// result; the chi table and the theory report are recomputed from them (cheap and
    /// deterministic), so `Design::from_data(&d.data()) == d` for any design `d`.
    /// The values are checked as [`Design::new`] checks its own results; an error names
    /// the field and the rule.
    pub fn from_data(data: &data::DesignData) -> Result<Design, ParamError> {
        let d = data.design_unchecked()?;
        data::check_design(&d)?;
        let chi_table = chi_table(&d.params, d.epsilon);
        Design { chi_table, ..d }.report_and_check()
    }

    /// [`Design::from_data`] of a blob ([`data::DesignData::from_bytes`]): refused if
    /// it is corrupted, of another format or layout, or inconsistent.
    pub fn from_blob(blob: &[u8]) -> Result<Design, data::DesignDataError> {
        Ok(Design::from_data(&data::DesignData::from_bytes(blob)?)?)
    }

    /// This design as data (see [`data`]): errors if it has more walls or spheres than
    /// a [`data::DesignData`] holds.
    pub fn data(&self) -> Result<data::DesignData, ParamError> {
        data::DesignData::from_design(self)
    }

    /// Fill the theory report; Theorem 2's non-overlap is an error.
    fn report_and_check(mut self) -> Result<Design, ParamError> {
        self.conditions = self.theory_report();
        self.guarantees = certificate::guarantees(&self);
        if let Some(c) = self
            .conditions
            .iter()
            .find(|c| c.name.starts_with("Theorem 2") && !c.holds)
        {
            return Err(ParamError::invalid(
                c.name.clone(),
                c.value,
                "influence regions (zeta) must not overlap (Theorem 2)",
            ));
        }
        Ok(self)
    }

    /// Conditions the paper's theorems assume, each with its value.
    fn theory_report(&self) -> Vec<Condition> {
        let p = &self.params;
        let (kp, kd) = (p.gains.kp, p.gains.kd);
        let da = p.limits.dalpha;
        let mut c = vec![
            Condition {
                name: "eq19 Delta-alpha admissible (corrected Q_Out, E1)".into(),
                value: self.dalpha_max.to_degrees(),
                holds: da < self.dalpha_max,
                rule: format!("Delta-alpha = {:.3} deg < value [deg]", da.to_degrees()),
            },
            {
                let b = outer::eq19_paper_bound(kp, kd, self.epsilon);
                Condition {
                    name: "eq19 as printed (uncorrected Q_Out, E7 sign)".into(),
                    value: b.map_or(f64::NAN, f64::to_degrees),
                    holds: b.is_some_and(|b| da < b),
                    rule: "Delta-alpha < value [deg]; informative only, the corrected bound governs".into(),
                }
            },
            Condition {
                name: "epsilon in (0,1)".into(),
                value: self.epsilon,
                holds: self.epsilon > 0.0 && self.epsilon < 1.0,
                rule: "0 < value < 1 (eq. 11)".into(),
            },
            Condition {
                name: "eta in (0, eta_bar) (Prop. 2)".into(),
                value: self.eta,
                holds: self.eta > 0.0 && self.eta < self.eta_bar,
                rule: format!("0 < value < eta_bar = {:.6}", self.eta_bar),
            },
            Condition {
                name: "Gamma_tau > 0 (Lemma 1)".into(),
                value: self.gamma_tau,
                holds: self.gamma_tau > 0.0,
                rule: "value > 0; +inf means no sampled point of |tau| = tau_max has an outward flow".into(),
            },
            Condition {
                name: "eq37 Delta-alpha < phi_In(Gamma_tau)".into(),
                value: self.phi_in_gamma_tau.to_degrees(),
                holds: da < self.phi_in_gamma_tau,
                rule: format!("Delta-alpha = {:.3} deg < value [deg]; if it fails, torque may exceed tau_max in transients", da.to_degrees()),
            },
            Condition {
                name: "eq37 with the level-set bound (largest V_In level set inside |tau| <= tau_max)".into(),
                value: inner::phi_in(self.gamma_tau_level, self.phi_in_gain).to_degrees(),
                holds: da < inner::phi_in(self.gamma_tau_level, self.phi_in_gain),
                rule: "Delta-alpha < value [deg]; the conservative lower bound of Gamma_tau".into(),
            },
            Condition {
                name: "Gamma_T > 0 (eq. 44)".into(),
                value: self.gamma_t,
                holds: self.gamma_t > 0.0,
                rule: "value > 0".into(),
            },
        ];
        if let Some(r) = &self.robust {
            c.push(Condition {
                name: "robust margin: walls and spheres tightened by b [m]".into(),
                value: r.bound,
                holds: r.bound.is_finite() && r.lambda > 0.0,
                rule: format!(
                    "b = sqrt(c_W^T P^-1 c_W) sqrt(P_22) d_max / lambda, d_max = {} m/s^2, lambda = {:.4} 1/s (README \"Robust margin\")",
                    r.d_max, r.lambda
                ),
            });
        }
        let zeta = p.erg.zeta;
        for (i, s) in p.spheres.iter().enumerate() {
            for (k, t) in p.spheres.iter().enumerate().skip(i + 1) {
                let clearance = (s.center - t.center).norm() - s.radius - t.radius - 2.0 * zeta;
                c.push(Condition {
                    name: format!(
                        "Theorem 2: sphere{} and sphere{} influence regions apart",
                        i + 1,
                        k + 1
                    ),
                    value: clearance,
                    holds: clearance > 0.0,
                    rule: "|p0i - p0j| - Ri - Rj - 2 zeta > 0 [m]".into(),
                });
            }
            for (k, w) in p.walls.iter().enumerate() {
                let dist = w.distance(&s.center);
                // apart if the sphere's region lies beyond the wall's region, or wholly behind the wall
                let clearance = if dist >= 0.0 {
                    dist - s.radius - 2.0 * zeta
                } else {
                    -dist - s.radius - zeta
                };
                c.push(Condition {
                    name: format!(
                        "Theorem 2: sphere{} and wall{} influence regions apart",
                        i + 1,
                        k + 1
                    ),
                    value: clearance,
                    holds: clearance > 0.0,
                    rule: "c^T p0 + d - R - 2 zeta > 0 [m] (or the sphere wholly behind the wall)"
                        .into(),
                });
            }
        }
        c
    }

    /// The bound eq. 33-34 enforce on phi_In(V_In): Delta-alpha minus the certificate's
    /// sampled attitude overshoot ([`certificate::Certificate::alpha_tightening`]) and
    /// the attitude noise's reserve ([`noise`]).
    #[inline(always)]
    pub fn dalpha_enforced(&self) -> f64 {
        self.params.limits.dalpha
            - self.certificate.alpha_tightening
            - self.certificate.noise.in_force().alpha
    }

    /// All theory conditions hold.
    pub fn all_hold(&self) -> bool {
        self.conditions.iter().all(|c| c.holds)
    }
}
