//! The closed loop with the MPC governor in place of the ERG, with the metrics of
//! `uav_erg::sim::fly` (same `Summary`, `Violations`, `Sample`).
//!
//! This replicates the loop of `sim::fly` (about 40 lines) because the core's loop
//! owns its `Governor`; a core hook taking the governor as a closure
//! `FnMut(t, &State, &Reference) -> StepOutput` would let both paths share one loop.

use super::{MpcConfig, MpcError, MpcGovernor, MpcStats};
use uav_erg::design::Design;
use uav_erg::model::{Command, Plant};
use uav_erg::scenario::Scenario;
use uav_erg::sim::{r_star, Geometry, Sample, Summary, Violations};

/// Fly `scenario` with the MPC reference governor. Wall clock 0 (the caller times it).
pub fn fly_mpc<P: Plant, G: Geometry>(
    scenario: &Scenario,
    design: &Design,
    cfg: MpcConfig,
    plant: &mut P,
    geometry: &mut G,
    plant_name: &str,
    mut on_sample: impl FnMut(&Sample),
) -> Result<(Summary, MpcStats), MpcError> {
    let x0 = plant.state();
    let mut gov = MpcGovernor::new(design, &x0, cfg)?;
    let lim = design.params.limits;
    let dt = design.params.erg.erg_step;
    let n = (scenario.duration_s / dt).round() as u64;
    let target = r_star(design, &scenario.reference_at(scenario.duration_s).r);
    let tol = scenario.tolerance_m;
    let (mut min_wall, mut min_obs) = (f64::INFINITY, f64::INFINITY);
    let (mut max_t, mut max_tau, mut max_alpha) = (0.0f64, 0.0f64, 0.0f64);
    let mut viol = Violations::default();
    let mut last_outside = None;
    let mut last = (x0, x0.p);
    for k in 0..=n {
        let t = k as f64 * dt;
        let x = plant.state();
        let reference = scenario.reference_at(t);
        let step = gov.step(&x, &reference)?;
        let out = step.out;
        let (dw, ds) = geometry.distances(t, &x);
        min_wall = min_wall.min(dw);
        min_obs = min_obs.min(ds);
        let tau = out.torque.norm();
        max_t = max_t.max(out.thrust);
        max_tau = max_tau.max(tau);
        max_alpha = max_alpha.max(out.alpha_err);
        viol.thrust += u64::from(out.thrust > lim.t_max);
        viol.torque += u64::from(tau > lim.tau_max);
        viol.attitude += u64::from(out.alpha_err > lim.dalpha);
        viol.wall += u64::from(dw < 0.0);
        viol.obstacle += u64::from(ds < 0.0);
        if (x.p - target).norm() >= tol {
            last_outside = Some(t);
        }
        on_sample(&Sample {
            t,
            x,
            reference,
            out,
            wall_dist_min: dw,
            obstacle_dist_min: ds,
        });
        last = (x, step.w);
        if k < n {
            plant.advance(
                &Command {
                    thrust: out.thrust,
                    torque: out.torque,
                },
                dt,
            );
        }
    }
    let (xf, wf) = last;
    let reached = (xf.p - wf).norm() < tol && (wf - target).norm() < tol && xf.v.norm() < tol;
    let time_to_goal_s = reached.then(|| last_outside.map_or(0.0, |t| t + dt));
    let summary = Summary {
        scenario: scenario.name.clone(),
        plant: plant_name.to_string(),
        duration_s: n as f64 * dt,
        reached,
        time_to_goal_s,
        final_position: xf.p.into(),
        r_star: target.into(),
        min_wall_distance_m: min_wall,
        min_obstacle_distance_m: min_obs,
        max_thrust_n: max_t,
        max_torque_nm: max_tau,
        max_attitude_error_deg: max_alpha.to_degrees(),
        violations: viol,
        first_contact_s: geometry.first_contact(),
        wall_clock_s: 0.0,
        samples: n + 1,
    };
    Ok((summary, gov.stats))
}
