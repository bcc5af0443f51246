//! Flying a scenario: the design, the chosen plant ([`crate::plant`]) with the
//! scenario's disturbance layers ([`crate::disturbance`]) composed around it, parry
//! geometry and `uav_erg::sim::fly`; the flight's record for the outputs. The plants
//! never import their wrappers: they meet here.

use crate::disturbance;
use crate::error::HarnessError;
use crate::plant::{AnyGeometry, AnyPlant, PlantKind};
use std::time::Instant;
use uav_erg::design::Design;
use uav_erg::scenario::Scenario;
use uav_erg::sim::{self, Sample, Summary};

/// How to fly.
#[derive(Debug, Clone, Copy)]
pub struct FlyOptions {
    pub plant: PlantKind,
    /// The ERG on (false: w = r, theta = phi).
    pub erg: bool,
    /// Keep every sample (for trajectory.csv and the figures).
    pub record: bool,
    /// Progress lines on stderr (see `Progress`).
    pub progress: bool,
}

/// A finished flight.
pub struct Flight {
    pub design: Design,
    /// `wall_clock_s` is set: the time spent in `sim::fly`.
    pub summary: Summary,
    /// Every controller sample if `record` was set, else empty.
    pub samples: Vec<Sample>,
    pub erg: bool,
    /// The quadrotor plant's rotor figures and (if `record`) its rotor samples; None
    /// for the other plants.
    pub rotors: Option<RotorFlight>,
}

/// What a flight on the quadrotor plant adds.
#[derive(Debug, Clone, PartialEq)]
pub struct RotorFlight {
    pub stats: crate::quad::plant::RotorStats,
    /// One per controller sample that advanced the plant (all but the last).
    pub samples: Vec<crate::quad::plant::RotorSample>,
    pub w_min: f64,
    pub w_max: f64,
    /// The fault-tolerant controller's record (`[fault_tolerance]` on; None otherwise).
    pub tolerance: Option<crate::fault_tolerant::ToleranceReport>,
}

impl Flight {
    /// Simulated seconds per wall-clock second.
    pub fn real_time_factor(&self) -> f64 {
        self.summary.duration_s / self.summary.wall_clock_s.max(1e-12)
    }
}

/// Progress on stderr: one short line per 10 % of simulated time, and only once the
/// run has taken more than half a second of wall clock (fast runs stay silent; a
/// rapier flight or a debug build reports how far it is).
struct Progress {
    enabled: bool,
    start: Instant,
    duration: f64,
    next_decile: u32,
}

impl Progress {
    const QUIET_FOR_S: f64 = 0.5;

    fn new(enabled: bool, duration: f64) -> Self {
        Progress {
            enabled,
            start: Instant::now(),
            duration,
            next_decile: 1,
        }
    }

    fn sample(&mut self, t: f64) {
        if !self.enabled || self.next_decile > 9 {
            return;
        }
        if t >= self.duration * f64::from(self.next_decile) / 10.0 {
            let elapsed = self.start.elapsed().as_secs_f64();
            if elapsed > Self::QUIET_FOR_S {
                let eta = elapsed * (self.duration - t) / t.max(1e-9);
                eprintln!(
                    "  {:3}%  t = {t:.1} / {:.1} s  ({elapsed:.1} s elapsed, ~{eta:.1} s left)",
                    self.next_decile * 10,
                    self.duration
                );
            }
            self.next_decile += 1;
        }
    }
}

/// Design and fly `scenario`: the design from [`crate::plant::params_for`], the chosen plant
/// starting at the scenario's initial state, parry geometry, `uav_erg::sim::fly`.
pub fn fly_scenario(scenario: &Scenario, opts: &FlyOptions) -> Result<Flight, HarnessError> {
    let scenario = crate::plant::as_flown(scenario, opts.plant);
    let params = crate::plant::params_for(&scenario, opts.plant);
    fly_designed(&scenario, Design::new(&params)?, opts)
}

/// [`fly_scenario`] with the design already made (and possibly altered, e.g. by the
/// falsifier's tests, which weaken a certificate): `design` should be the one of
/// `scenario.params()` and the scenario that of [`crate::plant::as_flown`] (on the
/// quadrotor plant a scenario without `[rotors]` is refused: it would fly rotors its
/// design does not know); the flight is otherwise the same.
pub fn fly_designed(
    scenario: &Scenario,
    design: Design,
    opts: &FlyOptions,
) -> Result<Flight, HarnessError> {
    // the flight's size, checked before anything is built or allocated (README
    // "Limits"): at most MAX_CONTROLLER_STEPS + 1 samples are flown and recorded, whatever
    // the duration and the steps (`Scenario::from_toml` checks the same; a scenario
    // built in code is checked here)
    let size = uav_erg::scenario::flight_size(
        scenario.duration_s,
        design.params.erg.erg_step,
        scenario.sim.plant_step_s,
    )?;
    disturbance::check_plant(scenario, opts.plant)?;
    if opts.plant == crate::plant::PlantKind::Quadrotor && design.params.rotors.is_none() {
        return Err(HarnessError::Param(uav_erg::ParamError::Invalid {
            field: "rotors".into(),
            value: "none in the design".into(),
            rule: "a flight on the quadrotor plant needs a design that declares its rotors (crate::plant::as_flown)",
        }));
    }
    let plant_scenario = disturbance::mismatch::plant_scenario(scenario);
    let mut plant = AnyPlant::new(opts.plant, &plant_scenario)?;
    if let AnyPlant::Quadrotor(q) = &mut plant {
        disturbance::mismatch::keep_nominal_mixer(q, scenario)?;
    }
    let mut geometry = AnyGeometry::for_scenario(scenario);
    let mut samples = Vec::new();
    if opts.record {
        // at most MAX_CONTROLLER_STEPS + 1 (checked above)
        let n = size.samples as usize;
        samples.reserve_exact(n);
        if let AnyPlant::Quadrotor(q) = &mut plant {
            q.record(n);
        }
    }
    let mut progress = Progress::new(opts.progress, scenario.duration_s);
    let start = Instant::now();
    let on_sample = |s: &Sample| {
        progress.sample(s.t);
        if opts.record {
            samples.push(*s);
        }
    };
    let mut tolerance = None;
    let mut summary = if opts.erg && !scenario.fault_tolerance.is_off() {
        let (summary, inner, rep) = crate::fault_tolerant::fly_scenario_tolerant(
            scenario,
            &design,
            plant,
            &mut geometry,
            opts.plant,
            on_sample,
        )?;
        plant = inner;
        tolerance = Some(rep);
        summary
    } else if disturbance::is_nominal(scenario) {
        sim::fly(
            scenario,
            &design,
            &mut plant,
            &mut geometry,
            opts.erg,
            opts.plant.name(),
            on_sample,
        )?
    } else {
        let (summary, inner) = disturbance::fly_disturbed(
            scenario,
            &design,
            plant,
            &mut geometry,
            opts.erg,
            opts.plant.name(),
            on_sample,
        )?;
        plant = inner;
        summary
    };
    summary.wall_clock_s = start.elapsed().as_secs_f64();
    let rotors = match &mut plant {
        AnyPlant::Quadrotor(q) => Some(RotorFlight {
            stats: q.stats(),
            samples: q.take_log(),
            w_min: q.rotors().w_min,
            w_max: q.rotors().w_max,
            tolerance,
        }),
        _ => None,
    };
    Ok(Flight {
        design,
        summary,
        samples,
        erg: opts.erg,
        rotors,
    })
}
