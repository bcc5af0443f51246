//! `uav-erg design`: the offline design and the theory report, as text or JSON.
//!
//! The eq. 56 initial-condition check (`Governor::new` on the scenario's initial
//! state) is part of the report, not an error of the `design` command: the design
//! itself is fine, and the report says which margin fails (`fly` then refuses to start).

use nalgebra::Matrix2;
use serde_json::{json, Value};
use std::fmt::Write as _;
use uav_erg::design::{Design, CHI_TABLE_STEP_DEG};
use uav_erg::erg::Governor;
use uav_erg::scenario::Scenario;
use uav_erg::ParamError;

/// The design of a scenario and its initial-condition check.
pub struct DesignReport {
    pub scenario: Scenario,
    pub design: Design,
    /// Governor::new on the initial state: Ok or the failing margin.
    pub initial: Result<(), ParamError>,
}

impl DesignReport {
    /// The design of the ideal rigid body (`Scenario::params`).
    pub fn new(scenario: Scenario) -> Result<DesignReport, ParamError> {
        let params = scenario.params();
        DesignReport::with_params(scenario, &params)
    }

    /// The design for a flight on `plant` (`crate::plant::params_for`: the quadrotor
    /// declares its rotors).
    pub fn for_plant(
        scenario: Scenario,
        plant: crate::plant::PlantKind,
    ) -> Result<DesignReport, ParamError> {
        let scenario = crate::plant::as_flown(&scenario, plant).into_owned();
        let params = crate::plant::params_for(&scenario, plant);
        DesignReport::with_params(scenario, &params)
    }

    fn with_params(
        scenario: Scenario,
        params: &uav_erg::params::Params,
    ) -> Result<DesignReport, ParamError> {
        let design = Design::new(params)?;
        let initial = Governor::new(&design, &scenario.initial_state(), None).map(|_| ());
        Ok(DesignReport {
            scenario,
            design,
            initial,
        })
    }

    /// The report as JSON (keys of issue 2 item 3 plus extras).
    pub fn json(&self) -> Value {
        let d = &self.design;
        let finite = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
        let conditions: Vec<Value> = d
            .conditions
            .iter()
            .map(|c| json!({"name": c.name, "value": finite(c.value), "holds": c.holds, "rule": c.rule}))
            .collect();
        let (ic_holds, ic_margin, ic_value, ic_message) = match &self.initial {
            Ok(()) => (true, Value::Null, Value::Null, Value::Null),
            Err(e) => {
                let value = match e {
                    ParamError::InitialCondition { value, .. } => finite(*value),
                    _ => Value::Null,
                };
                (false, json!(e.field()), value, json!(e.to_string()))
            }
        };
        let mut v = json!({
            "scenario": self.scenario.name,
            "bounding_radius_m": self.scenario.vehicle.shape.bounding_radius(),
            "epsilon": d.epsilon,
            "dalpha_deg": d.params.limits.dalpha.to_degrees(),
            "dalpha_max_deg": d.dalpha_max.to_degrees(),
            "gamma_dalpha": d.gamma_dalpha,
            "eta": d.eta,
            "eta_bar": d.eta_bar,
            "phi_in_gain": d.phi_in_gain,
            "gamma_tau": finite(d.gamma_tau),
            "gamma_tau_level": finite(d.gamma_tau_level),
            "phi_in_gamma_tau_deg": finite(d.phi_in_gamma_tau.to_degrees()),
            "P_W": matrix(&d.p_w),
            "P_T": matrix(&d.p_t),
            "cw_pinv_cw": d.cw_pinv_cw,
            "gamma_T": d.gamma_t,
            "chi_table_step_deg": CHI_TABLE_STEP_DEG,
            "chi_table": d.chi_table.iter().map(|(a, c)| json!([a.to_degrees(), c])).collect::<Vec<_>>(),
            "conditions": conditions,
            "all_conditions_hold": d.all_hold(),
            "initial_condition": {
                "holds": ic_holds, "margin": ic_margin, "value": ic_value, "message": ic_message
            },
        });
        v["margins"] = json!(uav_erg::design::certificate::margins_label(d));
        v["guarantees"] = serde_json::to_value(self.guarantees()).unwrap_or(Value::Null);
        v["quadrotor"] = match crate::quad::analysis::QuadAnalysis::new(&self.scenario) {
            Ok(q) => serde_json::to_value(q).unwrap_or(Value::Null),
            Err(e) => json!({"error": e.to_string()}),
        };
        if !d.gamma_tau.is_finite() {
            v["gamma_tau_note"] = json!(
                "no boundary point of |tau| = tau_max points outward with the true torque norm: Gamma_tau is infinite and Delta_tau never limits"
            );
        }
        v
    }

    /// The scenario's guarantee table (`crate::coverage`).
    pub fn guarantees(&self) -> Vec<uav_erg::design::certificate::Guarantee> {
        crate::coverage::scenario_guarantees(&self.scenario, &self.design)
    }

    /// The report as readable text.
    pub fn text(&self) -> String {
        let d = &self.design;
        let s = &self.scenario;
        let lim = &d.params.limits;
        let mut o = String::new();
        let _ = writeln!(o, "offline design: scenario `{}`", s.name);
        let _ = writeln!(
            o,
            "  configuration space: walls and spheres inflated by the shape's bounding radius {:.4} m",
            s.vehicle.shape.bounding_radius()
        );
        let _ = writeln!(o, "\nouter loop (eq. 11, 19, 21, 32)");
        let _ = writeln!(o, "  epsilon                  {:.6}", d.epsilon);
        let _ = writeln!(
            o,
            "  Delta-alpha              {:.4} deg (admissible below {:.4} deg, corrected Q_Out E1)",
            lim.dalpha.to_degrees(),
            d.dalpha_max.to_degrees()
        );
        let _ = writeln!(o, "  Gamma_dalpha             {:.6}", d.gamma_dalpha);
        let (first, last) = (d.chi_table.first(), d.chi_table.last());
        let _ = writeln!(
            o,
            "  chi_Out table            {} entries, {CHI_TABLE_STEP_DEG} deg step{}",
            d.chi_table.len(),
            match (first, last) {
                (Some(a), Some(b)) => format!(
                    ", chi({:.1} deg) = {:.6} .. chi({:.3} deg) = {:.6}",
                    a.0.to_degrees(),
                    a.1,
                    b.0.to_degrees(),
                    b.1
                ),
                _ => String::new(),
            }
        );
        let _ = writeln!(o, "\ninner loop (eq. 15, 20, 35, 37)");
        let _ = writeln!(
            o,
            "  eta                      {:.6} (eta_bar = {:.6})",
            d.eta, d.eta_bar
        );
        let _ = writeln!(o, "  phi_In gain K            {:.6}", d.phi_in_gain);
        if d.gamma_tau.is_finite() {
            let _ = writeln!(
                o,
                "  Gamma_tau                {:.6e} (largest level set inside |tau| <= tau_max: {:.6e})",
                d.gamma_tau, d.gamma_tau_level
            );
        } else {
            let _ = writeln!(
                o,
                "  Gamma_tau                infinite (no outward boundary point with the true torque norm)"
            );
        }
        let _ = writeln!(
            o,
            "  phi_In(Gamma_tau)        {:.4} deg (restriction 37 asks Delta-alpha = {:.4} deg below it)",
            d.phi_in_gamma_tau.to_degrees(),
            lim.dalpha.to_degrees()
        );
        let _ = writeln!(o, "\nLyapunov matrices (eq. 42, 44, 47)");
        let _ = write!(o, "{}", matrix_text("P_W", &d.p_w));
        let _ = write!(o, "{}", matrix_text("P_T", &d.p_t));
        let _ = writeln!(o, "  c_W^T P_W^-1 c_W         {:.6}", d.cw_pinv_cw);
        let _ = writeln!(
            o,
            "  Gamma_T                  {:.6} (T_max = {} N, m g = {:.4} N)",
            d.gamma_t,
            lim.t_max,
            d.params.vehicle.m * d.params.vehicle.g
        );
        let _ = writeln!(o, "\ntheory conditions");
        for c in &d.conditions {
            let _ = writeln!(
                o,
                "  [{}] {}: value {} ({})",
                if c.holds { "holds" } else { "FAILS" },
                c.name,
                fmt_value(c.value),
                c.rule
            );
        }
        let _ = writeln!(
            o,
            "\nguarantees (margins {}; proved | sampled for this design | NOT COVERED)",
            uav_erg::design::certificate::margins_label(d)
        );
        for g in self.guarantees() {
            let nums: Vec<String> = g
                .numbers
                .iter()
                .map(|(k, v)| format!("{k} {}", fmt_value(*v)))
                .collect();
            let _ = writeln!(
                o,
                "  [{:<11}] {:<24} {:<10} {}\n                {}",
                match g.status {
                    uav_erg::design::certificate::Status::NotCovered => "NOT COVERED",
                    st => st.as_str(),
                },
                g.constraint,
                g.margin,
                nums.join(", "),
                g.basis
            );
        }
        let x0 = s.initial_state();
        let _ = writeln!(
            o,
            "\ninitial condition (eq. 56) at p = ({}, {}, {}), yaw = {} deg, w(0) = p(0)",
            x0.p.x, x0.p.y, x0.p.z, s.initial.yaw_deg
        );
        match &self.initial {
            Ok(()) => {
                let _ = writeln!(o, "  [holds] every dynamic safety margin >= 0");
            }
            Err(e) => {
                let _ = writeln!(o, "  [FAILS] {e}");
            }
        }
        match crate::quad::analysis::QuadAnalysis::new(s) {
            Ok(q) => o += &q.text(),
            Err(e) => {
                let _ = writeln!(o, "\nquadrotor plant: {e}");
            }
        }
        o
    }
}

fn matrix(m: &Matrix2<f64>) -> Value {
    json!([[m[(0, 0)], m[(0, 1)]], [m[(1, 0)], m[(1, 1)]]])
}

fn matrix_text(name: &str, m: &Matrix2<f64>) -> String {
    format!(
        "  {name:<24} [[{:>12.6}, {:>12.6}],\n  {:<24}  [{:>12.6}, {:>12.6}]]\n",
        m[(0, 0)],
        m[(0, 1)],
        "",
        m[(1, 0)],
        m[(1, 1)]
    )
}

fn fmt_value(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.6}")
    } else {
        format!("{x}")
    }
}
