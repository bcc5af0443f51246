//! The Rust reference flight the FMU tests compare against: `uav_erg::sim::fly` on
//! the core's ideal plant with the same point-vehicle parameters as the FMUs'
//! defaults, controller and plant steps 1 ms.

use uav_erg::design::Design;
use uav_erg::model::IdealPlant;
use uav_erg::scenario::{Scenario, ShapeSpec};
use uav_erg::sim::{fly, BallGeometry, Sample, Summary};
use uav_erg::ParamError;

/// `scenarios/paper.toml` with a point vehicle (no inflation of walls and spheres):
/// the scenario whose `params()` the FMU defaults equal.
pub fn paper_point_scenario() -> Scenario {
    let mut s = Scenario::paper();
    s.vehicle.shape = ShapeSpec::Ball { radius: 0.0 };
    s
}

/// The CSV header of [`row`].
pub const HEADER: &str = "t,p_x,p_y,p_z,v_x,v_y,v_z,q_w,q_x,q_y,q_z,omega_x,omega_y,omega_z,w_x,w_y,w_z,theta,T,tau_x,tau_y,tau_z,delta_w,delta_theta,alpha_err_deg,active_constraint";

/// One CSV row of a sample (values printed with full precision).
pub fn row(s: &Sample) -> String {
    let q = s.x.q.quaternion();
    let o = &s.out;
    let vals = [
        s.t,
        s.x.p.x,
        s.x.p.y,
        s.x.p.z,
        s.x.v.x,
        s.x.v.y,
        s.x.v.z,
        q.w,
        q.i,
        q.j,
        q.k,
        s.x.omega.x,
        s.x.omega.y,
        s.x.omega.z,
        o.w.x,
        o.w.y,
        o.w.z,
        o.theta,
        o.thrust,
        o.torque.x,
        o.torque.y,
        o.torque.z,
        o.delta_w,
        o.delta_theta,
        o.alpha_err.to_degrees(),
    ];
    let mut line: Vec<String> = vals.iter().map(|v| format!("{v:e}")).collect();
    line.push(o.active.code().to_string());
    line.join(",")
}

/// Fly the point-vehicle paper scenario for `duration_s` on the ideal plant (RK4,
/// 1 ms), calling `on_sample` at every controller sample.
pub fn fly_paper(duration_s: f64, on_sample: impl FnMut(&Sample)) -> Result<Summary, ParamError> {
    let mut s = paper_point_scenario();
    s.duration_s = duration_s;
    let params = s.params();
    let design = Design::new(&params)?;
    let mut plant = IdealPlant::new(&params.vehicle, s.initial_state(), s.sim.plant_step_s);
    let mut geometry = BallGeometry::for_scenario(&s);
    fly(
        &s,
        &design,
        &mut plant,
        &mut geometry,
        true,
        "ideal",
        on_sample,
    )
}
