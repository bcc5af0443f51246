//! `uav-erg bench`: the ERG against the MPC reference governor on the same states,
//! the plants' real-time factors and the offline design time, in one run.
//!
//! Method (decisions):
//! - States: the paper flight on the ideal plant with the ERG, every 30th controller
//!   sample of 60 s (2001 states), each with the governor's (w, theta) before its step.
//! - ERG step: `Governor::step` on a copy of the recorded governor and state, in
//!   batches of `ERG_BATCH` steps timed by one `Instant` pair (the step is ~100 ns,
//!   below a single timer read's resolution); per-step time = batch time / batch;
//!   `ERG_PASSES` passes over all states. Median and p99 over the batches.
//! - MPC step: one QP solve (`MpcGovernor::solve`: data update + clarabel) on the same
//!   state, with the MPC's memory set to the ERG's applied reference at rest
//!   (`MpcGovernor::reset_at` with zero slope: the ERG's w moves at up to 4 m/s, a slope
//!   history the MPC's own bound never builds up; with it a quarter of the problems are
//!   infeasible); each solve timed alone, failed solves included (`mpc_solved_fraction`).
//!   The MPC solves once per knot (0.2 s), the ERG steps every 1 ms: the figures compare
//!   one step each.
//! - Real-time factors: simulated seconds per wall-clock second of `sim::fly` (controller
//!   + ERG + plant at 1 kHz, no trajectory output: a no-op sample callback and a no-op
//!   geometry), median of `RTF_RUNS` runs of the 60 s paper flight.
//! - Design: `Design::new` of the paper's parameters, median of `DESIGN_RUNS`.
//!   All timing runs single-threaded.

use crate::mpc::{MpcConfig, MpcError, MpcGovernor};
use crate::rapier_plant::RapierPlant;
use nalgebra::Vector3;
use serde::Serialize;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Instant;
use thiserror::Error;
use uav_erg::design::Design;
use uav_erg::erg::{Governor, Reference};
use uav_erg::model::{IdealPlant, Plant, State};
use uav_erg::scenario::Scenario;
use uav_erg::sim::{self, BallGeometry, Geometry};
use uav_erg::ParamError;

/// Every how many controller samples a state is recorded (60 s at 1 kHz: 2001 states).
pub const RECORD_EVERY: u64 = 30;
pub const ERG_BATCH: usize = 64;
pub const ERG_PASSES: usize = 8;
pub const RTF_RUNS: usize = 3;
pub const DESIGN_RUNS: usize = 7;

#[derive(Debug, Error)]
pub enum BenchError {
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error(transparent)]
    Mpc(#[from] MpcError),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("json: {0}")]
    Json(#[from] serde_json::Error),
    #[error("plant: {0}")]
    Plant(String),
}

/// The MPC's horizon as benchmarked.
#[derive(Debug, Clone, Serialize)]
pub struct Horizon {
    pub knots: usize,
    pub knot_s: f64,
    pub horizon_s: f64,
    pub qp_variables: usize,
}

/// `target/bench/report.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub erg_step_ns_median: f64,
    pub erg_step_ns_p99: f64,
    pub mpc_step_ns_median: f64,
    pub mpc_step_ns_p99: f64,
    /// mpc_step_ns_median / erg_step_ns_median.
    pub erg_over_mpc_speedup: f64,
    pub ideal_rtf: f64,
    /// null when the rapier plant could not be built (the reason is in `rapier_note`).
    pub rapier_rtf: Option<f64>,
    pub rapier_note: String,
    pub design_ms: f64,
    pub nproc: usize,
    pub horizon: Horizon,
    pub states: usize,
    /// Fraction of the MPC solves that clarabel solved (the rest count as failed solves;
    /// their time is included).
    pub mpc_solved_fraction: f64,
    pub mpc_iterations_mean: f64,
    pub erg_batch: usize,
    pub flight_s: f64,
}

/// One recorded sample of the ERG flight.
#[derive(Debug, Clone, Copy)]
struct Recorded {
    x: State,
    reference: Reference,
    gov: Governor,
}

/// Quantile q in [0, 1] of sorted data (nearest rank).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted[i]
}

fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v
}

fn record(s: &Scenario, design: &Design) -> Result<Vec<Recorded>, ParamError> {
    let mut plant = IdealPlant::new(&design.params.vehicle, s.initial_state(), s.sim.plant_step_s);
    let mut geo = BallGeometry::for_scenario(s);
    let mut out = Vec::new();
    let mut k = 0u64;
    sim::fly(s, design, &mut plant, &mut geo, true, "ideal", |smp| {
        if k % RECORD_EVERY == 0 {
            out.push(Recorded {
                x: smp.x,
                reference: smp.reference,
                gov: Governor {
                    w: smp.out.w,
                    theta: smp.out.theta,
                },
            });
        }
        k += 1;
    })?;
    Ok(out)
}

fn time_erg(design: &Design, states: &[Recorded]) -> Vec<f64> {
    let mut per_step = Vec::with_capacity(states.len() * ERG_PASSES);
    for _ in 0..ERG_PASSES {
        for r in states {
            let t0 = Instant::now();
            for _ in 0..ERG_BATCH {
                let mut g = black_box(r.gov);
                black_box(g.step(design, black_box(&r.x), black_box(&r.reference)));
            }
            per_step.push(t0.elapsed().as_nanos() as f64 / ERG_BATCH as f64);
        }
    }
    per_step
}

fn time_mpc(
    design: &Design,
    states: &[Recorded],
    cfg: MpcConfig,
) -> Result<(Vec<f64>, f64, f64), MpcError> {
    let mut mpc = MpcGovernor::new(design, &states[0].x, cfg)?;
    let mut times = Vec::with_capacity(states.len());
    let mut solved = 0usize;
    for r in states {
        mpc.reset_at(&r.x, r.gov.w, Vector3::zeros());
        let t0 = Instant::now();
        let ok = black_box(mpc.solve(black_box(&r.x), black_box(&r.reference))?);
        times.push(t0.elapsed().as_nanos() as f64);
        solved += usize::from(ok);
    }
    let frac = solved as f64 / states.len() as f64;
    let iters = mpc.stats.iterations as f64 / mpc.stats.solves.max(1) as f64;
    Ok((times, frac, iters))
}

/// No geometry: the real-time factor measures controller, ERG and plant only.
struct NoGeometry;

impl Geometry for NoGeometry {
    fn distances(&mut self, _t: f64, _x: &State) -> (f64, f64) {
        (f64::INFINITY, f64::INFINITY)
    }
    fn first_contact(&self) -> Option<f64> {
        None
    }
}

/// Real-time factor of the closed loop on `plant`, median of `RTF_RUNS`.
fn rtf<P: Plant>(
    s: &Scenario,
    design: &Design,
    mut make: impl FnMut() -> Result<P, BenchError>,
) -> Result<f64, BenchError> {
    let mut v = Vec::with_capacity(RTF_RUNS);
    for _ in 0..RTF_RUNS {
        let mut plant = make()?;
        let mut geo = NoGeometry;
        let t0 = Instant::now();
        let sum = sim::fly(s, design, &mut plant, &mut geo, true, "bench", |_| {})?;
        let wall = t0.elapsed().as_secs_f64();
        black_box(&sum);
        v.push(sum.duration_s / wall);
    }
    Ok(quantile(&sorted(v), 0.5))
}

/// The default report path: `$CARGO_TARGET_DIR/bench/report.json`, else `target/bench/report.json`.
pub fn default_out() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("target"));
    target.join("bench").join("report.json")
}

/// Run every measurement on the paper scenario and write the report to `out`.
pub fn run(out: &Path) -> Result<Report, BenchError> {
    let s = Scenario::paper();
    let params = s.params();
    let design = Design::new(&params)?;
    let states = record(&s, &design)?;

    let erg = sorted(time_erg(&design, &states));
    let cfg = MpcConfig::default();
    let (mpc, solved_fraction, iters) = time_mpc(&design, &states, cfg)?;
    let mpc = sorted(mpc);

    let ideal_rtf = rtf(&s, &design, || {
        Ok(IdealPlant::new(&design.params.vehicle, s.initial_state(), s.sim.plant_step_s))
    })?;
    let (rapier_rtf, rapier_note) = match RapierPlant::new(&s) {
        Ok(_) => {
            let r = rtf(&s, &design, || {
                RapierPlant::new(&s).map_err(|e| BenchError::Plant(e.to_string()))
            })?;
            (Some(r), format!("RapierPlant, plant step {} s", s.sim.plant_step_s))
        }
        Err(e) => (None, format!("rapier plant unavailable: {e}")),
    };

    let mut design_ms = Vec::with_capacity(DESIGN_RUNS);
    for _ in 0..DESIGN_RUNS {
        let t0 = Instant::now();
        black_box(Design::new(black_box(&params))?);
        design_ms.push(t0.elapsed().as_secs_f64() * 1e3);
    }

    let erg_med = quantile(&erg, 0.5);
    let mpc_med = quantile(&mpc, 0.5);
    let report = Report {
        erg_step_ns_median: erg_med,
        erg_step_ns_p99: quantile(&erg, 0.99),
        mpc_step_ns_median: mpc_med,
        mpc_step_ns_p99: quantile(&mpc, 0.99),
        erg_over_mpc_speedup: mpc_med / erg_med,
        ideal_rtf,
        rapier_rtf,
        rapier_note,
        design_ms: quantile(&sorted(design_ms), 0.5),
        nproc: std::thread::available_parallelism().map_or(1, |n| n.get()),
        horizon: Horizon {
            knots: cfg.horizon,
            knot_s: cfg.knot_s,
            horizon_s: cfg.horizon_s(),
            qp_variables: 12 * cfg.horizon + 1,
        },
        states: states.len(),
        mpc_solved_fraction: solved_fraction,
        mpc_iterations_mean: iters,
        erg_batch: ERG_BATCH,
        flight_s: s.duration_s,
    };
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|source| BenchError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let text = serde_json::to_string_pretty(&report)?;
    std::fs::write(out, text + "\n").map_err(|source| BenchError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    Ok(report)
}
