//! The closed loop (guidance schedule -> ERG -> cascade -> plant) over any
//! [`Plant`], with the per-sample metrics of SPEC section 8. No I/O: samples go to a
//! callback; the harness writes them out.
//!
//! # Example
//!
//! The first 2 s of the paper's flight on the ideal plant:
//! ```
//! use uav_erg::{design::Design, model::IdealPlant, scenario::Scenario};
//! use uav_erg::sim::{fly, BallGeometry};
//! let mut s = Scenario::paper();
//! s.duration_s = 2.0;
//! let d = Design::new(&s.params()).unwrap();
//! let mut plant = IdealPlant::new(&d.params.vehicle, s.initial_state(), s.sim.plant_step_s);
//! let mut geo = BallGeometry::for_scenario(&s);
//! let sum = fly(&s, &d, &mut plant, &mut geo, true, "ideal", |_sample| {}).unwrap();
//! assert_eq!(sum.samples, 2001);
//! assert_eq!(sum.violations.safety(), 0);
//! ```

use crate::control::{attitude_error, error_angle_of};
use crate::design::Design;
use crate::erg::{Direct, Governor, Navigator, Reference, StepOutput};
use crate::error::ParamError;
use crate::model::{wrap_angle, yaw_of, Command, Plant, State, YawBand};
use crate::params::{Sphere, Wall};
use crate::scenario::Scenario;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// One controller sample.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    pub t: f64,
    pub x: State,
    pub reference: Reference,
    pub out: StepOutput,
    /// Smallest signed distance of the vehicle shape to any wall / sphere \[m\] (+inf if none).
    pub wall_dist_min: f64,
    pub obstacle_dist_min: f64,
}

/// Signed distances of the vehicle's shape to the scenario's geometry.
pub trait Geometry {
    /// (min over walls, min over spheres) at time t for state x; +inf where there are none.
    fn distances(&mut self, t: f64, x: &State) -> (f64, f64);
    /// The first time the shape touched anything, if it did.
    fn first_contact(&self) -> Option<f64>;
}

/// What the controller measures of the plant's state (noise, delay: the harness's
/// `disturbance::sensing`). The closed loop feeds the true state to the geometry and the
/// metrics and the measured one to the navigator only.
pub trait Sensor {
    /// Whether `measure` returns its input unchanged (then the loop skips the work of
    /// telling the measured from the true state: [`Exact`] costs nothing).
    const EXACT: bool = false;
    /// The measurement the controller gets at controller sample time t.
    fn measure(&mut self, t: f64, x: &State) -> State;
}

/// Perfect sensing: the measured state is the true state ([`fly_with`]'s).
#[derive(Debug, Clone, Copy, Default)]
pub struct Exact;

impl Sensor for Exact {
    const EXACT: bool = true;
    #[inline(always)]
    fn measure(&mut self, _t: f64, x: &State) -> State {
        *x
    }
}

/// The analytic geometry of a ball of radius `radius` around p, with the first contact
/// time interpolated linearly between samples.
#[derive(Debug, Clone)]
pub struct BallGeometry {
    pub walls: Vec<Wall>,
    pub spheres: Vec<Sphere>,
    pub radius: f64,
    last: Option<(f64, f64)>,
    contact: Option<f64>,
}

impl BallGeometry {
    pub fn new(walls: Vec<Wall>, spheres: Vec<Sphere>, radius: f64) -> Self {
        BallGeometry {
            walls,
            spheres,
            radius,
            last: None,
            contact: None,
        }
    }

    pub fn for_scenario(s: &Scenario) -> Self {
        let (w, sp) = s.geometry();
        BallGeometry::new(w, sp, s.vehicle.shape.bounding_radius())
    }
}

impl Geometry for BallGeometry {
    fn distances(&mut self, t: f64, x: &State) -> (f64, f64) {
        let dw = self
            .walls
            .iter()
            .map(|w| w.distance(&x.p) - self.radius)
            .fold(f64::INFINITY, f64::min);
        let ds = self
            .spheres
            .iter()
            .map(|s| s.distance(&x.p) - self.radius)
            .fold(f64::INFINITY, f64::min);
        let d = dw.min(ds);
        if self.contact.is_none() && d <= 0.0 {
            self.contact = Some(match self.last {
                Some((t0, d0)) if d0 > 0.0 => t0 + (t - t0) * d0 / (d0 - d),
                _ => t,
            });
        }
        self.last = Some((t, d));
        (dw, ds)
    }

    fn first_contact(&self) -> Option<f64> {
        self.contact
    }
}

/// Sample counts of constraint violations.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Violations {
    pub thrust: u64,
    pub torque: u64,
    pub wall: u64,
    pub obstacle: u64,
    pub attitude: u64,
}

impl Violations {
    /// Violations of the constraints the ERG guarantees whatever restriction (37) says.
    pub fn safety(&self) -> u64 {
        self.thrust + self.wall + self.obstacle + self.attitude
    }
}

/// `summary.json` (SPEC section 8).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub plant: String,
    pub duration_s: f64,
    pub reached: bool,
    pub time_to_goal_s: Option<f64>,
    pub final_position: [f64; 3],
    pub r_star: [f64; 3],
    pub min_wall_distance_m: f64,
    pub min_obstacle_distance_m: f64,
    #[serde(rename = "max_thrust_N")]
    pub max_thrust_n: f64,
    #[serde(rename = "max_torque_Nm")]
    pub max_torque_nm: f64,
    pub max_attitude_error_deg: f64,
    pub violations: Violations,
    pub first_contact_s: Option<f64>,
    pub wall_clock_s: f64,
    /// Samples flown.
    pub samples: u64,
}

/// The steady state the ERG converges to for a constant reference r: eq. 5's r*
/// pushed `delta` inside the (inflated) admissible set and, where r lies within the
/// influence distance zeta of a wall or sphere, moved to where the navigation field's
/// attraction and repulsion balance (eq. 31a, 50, 53: the field pushes w away from a
/// constraint within zeta even when r itself is admissible).
///
/// Computed as alternating projections on {c^T w + d >= delta} and
/// {|w - p0| - R >= delta} from r, then the flow w' = rho_w(w, r) of the field itself
/// (scaled by max(|r - w|, eta_w), 30 000 steps of 1e-3, averaged over the last 2000,
/// which absorbs the sign chattering of the circulation term, eq. 54).
pub fn r_star(design: &Design, r: &Vector3<f64>) -> Vector3<f64> {
    let p = &design.params;
    let delta = p.erg.delta;
    let mut w = *r;
    for _ in 0..500 {
        let prev = w;
        for wall in &p.walls {
            let d = wall.distance(&w);
            if d < delta {
                w += (delta - d) * wall.c;
            }
        }
        for s in &p.spheres {
            let v = w - s.center;
            let n = v.norm();
            if n - s.radius < delta {
                let dir = if n > 1e-12 { v / n } else { -Vector3::x() };
                w = s.center + (s.radius + delta) * dir;
            }
        }
        if (w - prev).norm() < 1e-12 {
            break;
        }
    }
    let (steps, avg_last) = (30_000, 2_000);
    let mut acc = Vector3::zeros();
    for k in 0..steps {
        // scaling by max(|r - w|, eta_w) keeps the equilibria and makes the attraction
        // linear, so the flow converges at unit rate however far r is
        let scale = (r - w).norm().max(p.erg.eta_w);
        let dw = 1e-3 * scale * crate::erg::rho_w(design, &w, r);
        if dw.norm() < 1e-13 {
            return w; // at rest: no chattering to average
        }
        w += dw;
        if k >= steps - avg_last {
            acc += w;
        }
    }
    acc / avg_last as f64
}

/// Actuator saturation: the plant receives T clamped to [0, T_max] and tau scaled to
/// |tau| <= tau_max (motors cannot do more). Violations are counted on the controller's
/// commands, before saturation; with the ERG the commands stay inside the limits.
#[inline]
pub fn saturate(thrust: f64, torque: Vector3<f64>, t_max: f64, tau_max: f64) -> Command {
    let n = torque.norm();
    Command {
        thrust: thrust.clamp(0.0, t_max),
        torque: if n > tau_max {
            torque * (tau_max / n)
        } else {
            torque
        },
    }
}

/// Running metrics over the samples.
#[derive(Debug, Clone)]
struct Metrics {
    min_wall: f64,
    min_obs: f64,
    max_t: f64,
    max_tau: f64,
    /// Smallest q~_R: the largest attitude error is [`error_angle_of`] it (no acos per
    /// sample; with the trajectory off, the per-sample alpha~ is then never computed).
    min_q_r: f64,
    viol: Violations,
    last_outside: Option<f64>,
}

/// Fly `scenario` on `plant` with the ERG (or with w = r, theta = phi if `erg` is false),
/// calling `on_sample` at each controller sample. Returns the summary (wall clock 0:
/// the caller times the run). The initial condition is checked (eq. 56) either way.
pub fn fly<P: Plant, G: Geometry>(
    scenario: &Scenario,
    design: &Design,
    plant: &mut P,
    geometry: &mut G,
    erg: bool,
    plant_name: &str,
    on_sample: impl FnMut(&Sample),
) -> Result<Summary, ParamError> {
    let mut gov = Governor::new(design, &plant.state(), None)?;
    if erg {
        fly_with(
            scenario, design, plant, geometry, &mut gov, plant_name, on_sample,
        )
    } else {
        fly_with(
            scenario,
            design,
            plant,
            geometry,
            &mut Direct,
            plant_name,
            on_sample,
        )
    }
}

/// The closed loop with any [`Navigator`]: the schedule's reference, the navigator's
/// (T, tau) saturated onto the plant ([`saturate`]: a no-op, bit for bit, while the
/// commands are inside the limits, as with the ERG on; not applied to a plant that
/// [models its actuators](Plant::models_actuators)), the metrics of SPEC section 8.
///
/// On an x86-64 CPU with AVX-512 (else AVX2) the loop runs as code compiled for it
/// (three-operand instructions and, with AVX-512, 32 registers: fewer copies and
/// spills, a faster closed loop); the arithmetic is the same IEEE operations in the
/// same order (Rust never fuses or reorders floating-point operations), so the flight
/// is the same bit for bit on every path (tested).
pub fn fly_with<P: Plant, G: Geometry, N: Navigator>(
    scenario: &Scenario,
    design: &Design,
    plant: &mut P,
    geometry: &mut G,
    nav: &mut N,
    plant_name: &str,
    on_sample: impl FnMut(&Sample),
) -> Result<Summary, ParamError> {
    fly_sensed(
        scenario, design, plant, geometry, nav, &mut Exact, plant_name, on_sample,
    )
}

/// [`fly_with`] with the navigator fed `sensor`'s measurement of the plant's state; the
/// geometry, the "reached" test and the attitude-error metric see the true state (the
/// attitude error against the true attitude). With [`Exact`] this is [`fly_with`].
///
/// A flight longer than the limits of [`crate::scenario::flight_size`] (controller
/// samples at the design's `erg_step`, plant steps) is refused before the first sample,
/// also for a scenario built in code rather than read ([`Scenario::from_toml`] checks
/// them too).
#[allow(clippy::too_many_arguments)]
pub fn fly_sensed<P: Plant, G: Geometry, N: Navigator, S: Sensor>(
    scenario: &Scenario,
    design: &Design,
    plant: &mut P,
    geometry: &mut G,
    nav: &mut N,
    sensor: &mut S,
    plant_name: &str,
    on_sample: impl FnMut(&Sample),
) -> Result<Summary, ParamError> {
    crate::scenario::flight_size(
        scenario.duration_s,
        design.params.erg.erg_step,
        scenario.sim.plant_step_s,
    )?;
    let build = LoopBuild::COMPILED
        .into_iter()
        .find(|b| b.available())
        .unwrap_or(LoopBuild::Portable);
    fly_with_build(
        build, scenario, design, plant, geometry, nav, sensor, plant_name, on_sample,
    )
}

/// The builds of [`fly_with`]'s loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LoopBuild {
    /// AVX-512 F and VL (with AVX2).
    Avx512,
    Avx2,
    Portable,
}

impl LoopBuild {
    /// The CPU-specific builds, fastest first.
    const COMPILED: [LoopBuild; 2] = [LoopBuild::Avx512, LoopBuild::Avx2];

    /// Whether this CPU can run the build.
    fn available(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            match self {
                LoopBuild::Avx512 => has!("avx512f") && has!("avx512vl") && has!("avx2"),
                LoopBuild::Avx2 => has!("avx2"),
                LoopBuild::Portable => true,
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self == LoopBuild::Portable
        }
    }
}

/// [`fly_with`] with the loop's build chosen (the portable one where the CPU cannot
/// run the one asked for).
#[allow(clippy::too_many_arguments)]
fn fly_with_build<P: Plant, G: Geometry, N: Navigator, S: Sensor>(
    build: LoopBuild,
    scenario: &Scenario,
    design: &Design,
    plant: &mut P,
    geometry: &mut G,
    nav: &mut N,
    sensor: &mut S,
    plant_name: &str,
    on_sample: impl FnMut(&Sample),
) -> Result<Summary, ParamError> {
    #[cfg(target_arch = "x86_64")]
    if build.available() {
        match build {
            // SAFETY: the CPU has the features each function is compiled for.
            LoopBuild::Avx512 => unsafe {
                return fly_with_avx512(
                    scenario, design, plant, geometry, nav, sensor, plant_name, on_sample,
                );
            },
            // SAFETY: as above.
            LoopBuild::Avx2 => unsafe {
                return fly_with_avx2(
                    scenario, design, plant, geometry, nav, sensor, plant_name, on_sample,
                );
            },
            LoopBuild::Portable => {}
        }
    }
    let _ = build;
    fly_with_portable(
        scenario, design, plant, geometry, nav, sensor, plant_name, on_sample,
    )
}

/// `$name`: [`fly_with`]'s loop compiled with the target features `$features`.
/// Safety: call only where the CPU has them.
macro_rules! fly_with_compiled_for {
    ($name:ident, $features:literal) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        #[allow(clippy::too_many_arguments)]
        unsafe fn $name<P: Plant, G: Geometry, N: Navigator, S: Sensor>(
            scenario: &Scenario,
            design: &Design,
            plant: &mut P,
            geometry: &mut G,
            nav: &mut N,
            sensor: &mut S,
            plant_name: &str,
            on_sample: impl FnMut(&Sample),
        ) -> Result<Summary, ParamError> {
            fly_with_portable(
                scenario, design, plant, geometry, nav, sensor, plant_name, on_sample,
            )
        }
    };
}
fly_with_compiled_for!(fly_with_avx512, "avx2,avx512f,avx512vl");
fly_with_compiled_for!(fly_with_avx2, "avx2");

/// [`fly_with`]'s loop for any CPU (inlined into the dispatch targets).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn fly_with_portable<P: Plant, G: Geometry, N: Navigator, S: Sensor>(
    scenario: &Scenario,
    design: &Design,
    plant: &mut P,
    geometry: &mut G,
    nav: &mut N,
    sensor: &mut S,
    plant_name: &str,
    mut on_sample: impl FnMut(&Sample),
) -> Result<Summary, ParamError> {
    let x0 = plant.state();
    let lim = design.params.limits;
    let dt = design.params.erg.erg_step;
    let n = (scenario.duration_s / dt).round() as u64;
    let final_ref = scenario.reference_at(scenario.duration_s);
    let target = r_star(design, &final_ref.r);
    let tol = scenario.tolerance_m;
    let tol_yaw = scenario.tolerance_yaw_deg.to_radians();
    let yaw_band = YawBand::new(final_ref.phi, tol_yaw);
    let cos_half_dalpha = (0.5 * lim.dalpha).cos();
    let mut m = Metrics {
        min_wall: f64::INFINITY,
        min_obs: f64::INFINITY,
        max_t: 0.0,
        max_tau: 0.0,
        min_q_r: 1.0,
        viol: Violations::default(),
        last_outside: None,
    };
    let mut last = (x0, x0.p, 0.0);
    let own_actuators = plant.models_actuators();
    for k in 0..=n {
        let t = k as f64 * dt;
        let x = plant.state();
        let reference = scenario.reference_at(t);
        let out = if S::EXACT {
            nav.step(design, &x, &reference)
        } else {
            nav.step(design, &sensor.measure(t, &x), &reference)
        };
        let (dw, ds) = geometry.distances(t, &x);
        m.min_wall = m.min_wall.min(dw);
        m.min_obs = m.min_obs.min(ds);
        let tau = out.torque.norm();
        m.max_t = m.max_t.max(out.thrust);
        m.max_tau = m.max_tau.max(tau);
        // the attitude error of the true attitude against the commanded q_C
        let q_r = if S::EXACT {
            out.cascade.q_err.w
        } else {
            attitude_error(&out.cascade.q_c, &x.q).w
        };
        m.min_q_r = m.min_q_r.min(q_r);
        m.viol.thrust += u64::from(out.thrust > lim.t_max);
        m.viol.torque += u64::from(tau > lim.tau_max);
        m.viol.attitude += u64::from(q_r < cos_half_dalpha); // alpha~ > Delta-alpha
        m.viol.wall += u64::from(dw < 0.0);
        m.viol.obstacle += u64::from(ds < 0.0);
        // Reached: position at r*, at rest, yaw at the final phi (SPEC section 8, with the
        // yaw added so that a yaw-only manoeuvre is not "reached" at t = 0).
        if (x.p - target).norm() >= tol || x.v.norm() >= tol || !yaw_band.contains(&x.q) {
            m.last_outside = Some(t);
        }
        on_sample(&Sample {
            t,
            x,
            reference,
            out,
            wall_dist_min: dw,
            obstacle_dist_min: ds,
        });
        last = (x, out.w, out.theta);
        if k < n {
            let cmd = if own_actuators {
                Command {
                    thrust: out.thrust,
                    torque: out.torque,
                }
            } else {
                saturate(out.thrust, out.torque, lim.t_max, lim.tau_max)
            };
            plant.advance(&cmd, dt);
        }
    }
    let (xf, wf, thf) = last;
    let reached = (xf.p - wf).norm() < tol
        && (wf - target).norm() < tol
        && xf.v.norm() < tol
        && wrap_angle(yaw_of(&xf.q) - thf).abs() < tol_yaw
        && wrap_angle(thf - final_ref.phi).abs() < tol_yaw;
    let time_to_goal_s = if reached {
        Some(m.last_outside.map_or(0.0, |t| t + dt))
    } else {
        None
    };
    Ok(Summary {
        scenario: scenario.name.clone(),
        plant: plant_name.to_string(),
        duration_s: n as f64 * dt,
        reached,
        time_to_goal_s,
        final_position: xf.p.into(),
        r_star: target.into(),
        min_wall_distance_m: m.min_wall,
        min_obstacle_distance_m: m.min_obs,
        max_thrust_n: m.max_t,
        max_torque_nm: m.max_tau,
        max_attitude_error_deg: error_angle_of(m.min_q_r).to_degrees(),
        violations: m.viol,
        first_contact_s: geometry.first_contact(),
        wall_clock_s: 0.0,
        samples: n + 1,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::IdealPlant;

    /// Every sample of a flight, as text: Debug prints each f64 so that it reads back to
    /// the same bits (and tells -0 from 0).
    fn flight(scenario: &Scenario, erg: bool, build: LoopBuild) -> (Vec<String>, String) {
        let design = Design::new(&scenario.params()).unwrap();
        let mut plant = IdealPlant::new(
            &design.params.vehicle,
            scenario.initial_state(),
            scenario.sim.plant_step_s,
        );
        let mut geo = BallGeometry::for_scenario(scenario);
        let mut gov = Governor::new(&design, &plant.state(), None).unwrap();
        let mut samples = Vec::new();
        let rec = |s: &Sample| samples.push(format!("{s:?}"));
        let (s, d, p, g) = (scenario, &design, &mut plant, &mut geo);
        let sum = if erg {
            fly_with_build(build, s, d, p, g, &mut gov, &mut Exact, "", rec)
        } else {
            fly_with_build(build, s, d, p, g, &mut Direct, &mut Exact, "", rec)
        }
        .unwrap();
        (samples, format!("{sum:?}"))
    }

    /// Returns its input, but says it is not exact: the loop's sensed path.
    struct Identity;
    impl Sensor for Identity {
        fn measure(&mut self, _t: f64, x: &State) -> State {
            *x
        }
    }

    #[test]
    fn the_sensed_loop_with_an_identity_sensor_flies_the_ideal_flight() {
        let mut s = Scenario::paper();
        s.duration_s = 15.0;
        let (a, sa) = flight(&s, true, LoopBuild::Portable);
        let design = Design::new(&s.params()).unwrap();
        let mut plant = IdealPlant::new(
            &design.params.vehicle,
            s.initial_state(),
            s.sim.plant_step_s,
        );
        let mut geo = BallGeometry::for_scenario(&s);
        let mut gov = Governor::new(&design, &plant.state(), None).unwrap();
        let mut b = Vec::new();
        let sum = fly_sensed(
            &s,
            &design,
            &mut plant,
            &mut geo,
            &mut gov,
            &mut Identity,
            "",
            |x| b.push(format!("{x:?}")),
        )
        .unwrap();
        assert_eq!(a, b, "every sample bit for bit");
        // the attitude metric is recomputed from q_C and the true q: equal to rounding
        assert!(sa.contains(&format!("reached: {}", sum.reached)));
        let sa_deg: f64 = sa
            .split("max_attitude_error_deg: ")
            .nth(1)
            .and_then(|t| t.split(',').next())
            .unwrap()
            .parse()
            .unwrap();
        assert!((sa_deg - sum.max_attitude_error_deg).abs() < 1e-9);
    }

    #[test]
    fn every_compiled_loop_flies_the_portable_loop_bit_for_bit() {
        // (the loops this CPU cannot run are not compared: `paths` says which ran)
        let mut s = Scenario::paper();
        s.duration_s = 25.0; // past the sphere, the yaw turn and the saturated ERG-off flight
        let builds: Vec<LoopBuild> = LoopBuild::COMPILED
            .into_iter()
            .filter(|b| b.available())
            .collect();
        eprintln!("compared with the portable loop: {builds:?}");
        for erg in [true, false] {
            let (a, sa) = flight(&s, erg, LoopBuild::Portable);
            for &build in &builds {
                let (b, sb) = flight(&s, erg, build);
                assert_eq!(a.len(), b.len());
                for (k, (x, y)) in a.iter().zip(&b).enumerate() {
                    assert_eq!(x, y, "erg {erg}, {build:?}: sample {k} differs");
                }
                assert_eq!(sa, sb);
            }
        }
    }

    /// The ideal plant, recording the largest thrust and torque it received.
    struct Recording {
        inner: IdealPlant,
        own_actuators: bool,
        max_thrust: f64,
        max_torque: f64,
    }
    impl Plant for Recording {
        fn state(&self) -> State {
            self.inner.state()
        }
        fn advance(&mut self, cmd: &Command, dt: f64) {
            self.max_thrust = self.max_thrust.max(cmd.thrust);
            self.max_torque = self.max_torque.max(cmd.torque.norm());
            self.inner.advance(cmd, dt);
        }
        fn models_actuators(&self) -> bool {
            self.own_actuators
        }
    }

    #[test]
    fn commands_are_saturated_at_the_design_limits_unless_the_plant_models_its_actuators() {
        // ERG off: the cascade asks for far more than T_max and tau_max at once
        let mut s = Scenario::paper();
        s.duration_s = 2.0;
        let design = Design::new(&s.params()).unwrap();
        let lim = design.params.limits;
        let received = |own_actuators: bool| {
            let mut plant = Recording {
                inner: IdealPlant::new(
                    &design.params.vehicle,
                    s.initial_state(),
                    s.sim.plant_step_s,
                ),
                own_actuators,
                max_thrust: 0.0,
                max_torque: 0.0,
            };
            let mut geo = BallGeometry::for_scenario(&s);
            let sum = fly(&s, &design, &mut plant, &mut geo, false, "", |_| {}).unwrap();
            (plant.max_thrust, plant.max_torque, sum)
        };
        let (t, tau, sum) = received(false);
        assert!(sum.max_thrust_n > lim.t_max && sum.max_torque_nm > lim.tau_max);
        assert!(
            t <= lim.t_max && tau <= lim.tau_max * (1.0 + 1e-12),
            "{t} {tau}"
        );
        let (t, tau, sum) = received(true);
        assert_eq!(t, sum.max_thrust_n, "the plant got the controller's thrust");
        assert_eq!(tau, sum.max_torque_nm, "and its torque");
    }
}
