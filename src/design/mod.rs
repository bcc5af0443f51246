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
pub mod certify;
pub mod data;
pub mod inner;
pub mod lmi;
pub mod noise;
pub mod outer;
pub mod robust;
// `Design::new` and `Design::with_constraints`: above the certificate's flights
// (`certify`), which fly the ERG's margins, so that the ERG can use `Design`
#[cfg(feature = "std")]
mod run;

use crate::error::ParamError;
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use crate::params::Params;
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
