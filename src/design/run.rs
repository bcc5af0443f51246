//! Running the offline design ([`Design::new`], steps 1-7: the paper's design, the
//! certificate measured by [`super::certify`], the thresholds tightened by it) and
//! redoing only its constraint-dependent part ([`Design::with_constraints`]). Above
//! the certificate's flights, which fly the ERG's margins on the untightened design.

use super::{certificate, certify, chi_table, inner, lmi, outer, robust, Design};
use crate::error::ParamError;
use crate::params::Params;
use nalgebra::{Matrix3, Vector2};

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
        // the held flights' safe set already within what the rotors produce
        let gamma_t = gamma_t_of(lim.t_max - certify::rotor_thrust(&params));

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
        // the rotors must give the torque ball above hover (rotors::capacity): T_max is
        // capped at T_cap by the certificate; a cap at or below m g leaves no thrust
        if let Some(r) = &d.params.rotors {
            let c = crate::rotors::capacity::capacity(r, lim.tau_max)?;
            if c.t_cap <= veh.m * veh.g {
                // the largest tau_max these rotors give above hover, for the message
                let per_n = (c.thrust_max - c.t_cap) / lim.tau_max;
                let tau_fit = (c.thrust_max - veh.m * veh.g) / per_n;
                return Err(ParamError::invalid(
                    "rotors",
                    format!(
                        "4 k_f w_max^2 = {:.4} N: with every |tau| <= tau_max = {} N m (yaw included) they give at most T = {:.4} N <= m g = {:.4} N (tau_max <= {:.4} N m, or stronger rotors or more yaw authority k_m / k_f, would leave thrust above hover)",
                        c.thrust_max,
                        lim.tau_max,
                        c.t_cap,
                        veh.m * veh.g,
                        tau_fit.max(0.0)
                    ),
                    "the rotors must produce every torque |tau| <= tau_max at some thrust above m g (rotor_capacity)",
                ));
            }
        }
        let cert = certify::certify(&d);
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
        let t_eff = lim.t_max
            - cert.thrust_tightening
            - cert.robust_thrust
            - noise.thrust
            - cert.rotor_thrust;
        if t_eff <= veh.m * veh.g {
            return Err(ParamError::invalid(
                "T_max",
                format!(
                    "{} N (minus {:.4} N for the cascade's excursion, {:.4} N for d_max = {}, {:.4} N for the sensing noise and {:.4} N above the rotors' capacity leaves {:.4} N <= m g = {:.4} N)",
                    lim.t_max,
                    cert.thrust_tightening,
                    cert.robust_thrust,
                    d.params.erg.disturbance_accel_max,
                    noise.thrust,
                    cert.rotor_thrust,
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
            || params.rotors != p.rotors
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
}
