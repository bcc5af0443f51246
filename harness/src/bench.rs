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
//!   `mpc_step_ns_*` is the cost of one complete solve, i.e. of one controller step of
//!   an MPC governor that re-solves at every 1 ms sample (the MPC of this harness
//!   re-plans once per 0.2 s knot, which makes it affordable in flight, not cheaper per
//!   solve). The MPC's solve times along its own paper flight (receding horizon, its
//!   own slope history) are reported beside them (`mpc_flight_solve_ns_*`).
//! - Real-time factors: simulated seconds per wall-clock second of `sim::fly`
//!   (controller, ERG and plant at 1 kHz, no trajectory output: a no-op sample callback
//!   and a no-op geometry), median of `RTF_RUNS` runs of the 60 s paper flight.
//! - Design: `Design::new` of the paper's parameters, median of `DESIGN_RUNS`.
//!   All timing runs single-threaded.

use crate::mpc::{MpcConfig, MpcError, MpcGovernor};
use crate::quad::QuadrotorPlant;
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

/// Every how many controller samples a state is recorded (60 s at 1 kHz: 2001 states;
/// `--quick`: every 120th, 501 states).
pub const RECORD_EVERY: u64 = 30;
pub const RECORD_EVERY_QUICK: u64 = 120;
pub const ERG_BATCH: usize = 64;
pub const ERG_PASSES: usize = 8;
/// Runs of each real-time-factor measurement (`--quick`: 1); the median is reported
/// (on a shared machine single runs of the 10-20 ms ideal flight scatter by +-20 %).
pub const RTF_RUNS: usize = 7;
pub const DESIGN_RUNS: usize = 7;

/// What to run.
#[derive(Debug, Clone, Copy, Default)]
pub struct BenchOptions {
    /// Fewer states and one run per real-time factor (a smoke run of a few seconds).
    pub quick: bool,
}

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
    /// The motor-level quadrotor plant (`--plant quadrotor`, paper rotors); null when it
    /// could not be built (the reason is in `quadrotor_note`).
    pub quadrotor_rtf: Option<f64>,
    pub quadrotor_note: String,
    pub design_ms: f64,
    pub nproc: usize,
    pub horizon: Horizon,
    pub states: usize,
    /// Fraction of the MPC solves that clarabel solved (the rest count as failed solves;
    /// their time is included).
    pub mpc_solved_fraction: f64,
    pub mpc_iterations_mean: f64,
    /// One QP solve along the MPC's own paper flight (every knot, receding horizon).
    pub mpc_flight_solve_ns_median: f64,
    pub mpc_flight_solve_ns_p99: f64,
    pub mpc_flight_solves: usize,
    pub rtf_runs: usize,
    pub quick: bool,
    pub erg_batch: usize,
    pub flight_s: f64,
    /// Instructions, code size and stack of one step (harness/src/footprint.rs); null
    /// when valgrind, nm or objdump is missing (the reason is in `footprint_note`).
    pub footprint: Option<crate::footprint::Footprint>,
    pub footprint_note: String,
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

fn record(s: &Scenario, design: &Design, every: u64) -> Result<Vec<Recorded>, ParamError> {
    let mut plant = IdealPlant::new(
        &design.params.vehicle,
        s.initial_state(),
        s.sim.plant_step_s,
    );
    let mut geo = BallGeometry::for_scenario(s);
    let mut out = Vec::new();
    let mut k = 0u64;
    sim::fly(s, design, &mut plant, &mut geo, true, "ideal", |smp| {
        if k % every == 0 {
            out.push(Recorded {
                x: smp.x,
                reference: smp.reference,
                gov: Governor::at(smp.out.w, smp.out.theta),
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

/// Time every QP solve of the MPC's own flight of `s` on the ideal plant.
fn time_mpc_flight(s: &Scenario, design: &Design, cfg: MpcConfig) -> Result<Vec<f64>, MpcError> {
    let mut plant = IdealPlant::new(
        &design.params.vehicle,
        s.initial_state(),
        s.sim.plant_step_s,
    );
    let mut gov = MpcGovernor::new(design, &plant.state(), cfg)?;
    let dt = design.params.erg.erg_step;
    let n = (s.duration_s / dt).round() as u64;
    let mut times = Vec::new();
    for k in 0..n {
        let x = plant.state();
        let reference = s.reference_at(k as f64 * dt);
        let t0 = Instant::now();
        let step = gov.step(&x, &reference)?;
        let ns = t0.elapsed().as_nanos() as f64;
        if step.solved {
            times.push(ns);
        }
        plant.advance(
            &uav_erg::model::Command {
                thrust: step.thrust,
                torque: step.torque,
            },
            dt,
        );
    }
    Ok(times)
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
    runs: usize,
    mut make: impl FnMut() -> Result<P, BenchError>,
) -> Result<f64, BenchError> {
    let mut v = Vec::with_capacity(runs);
    for _ in 0..runs {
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
pub fn run(out: &Path, opts: BenchOptions) -> Result<Report, BenchError> {
    let s = Scenario::paper();
    let params = s.params();
    let design = Design::new(&params)?;
    let every = if opts.quick {
        RECORD_EVERY_QUICK
    } else {
        RECORD_EVERY
    };
    let runs = if opts.quick { 1 } else { RTF_RUNS };
    let states = record(&s, &design, every)?;

    let erg = sorted(time_erg(&design, &states));
    let cfg = MpcConfig::default();
    let (mpc, solved_fraction, iters) = time_mpc(&design, &states, cfg)?;
    let mpc = sorted(mpc);
    let mpc_flight = sorted(time_mpc_flight(&s, &design, cfg)?);

    let ideal_rtf = rtf(&s, &design, runs, || {
        Ok(IdealPlant::new(
            &design.params.vehicle,
            s.initial_state(),
            s.sim.plant_step_s,
        ))
    })?;
    let (rapier_rtf, rapier_note) = match RapierPlant::new(&s) {
        Ok(_) => {
            let r = rtf(&s, &design, runs, || {
                RapierPlant::new(&s).map_err(|e| BenchError::Plant(e.to_string()))
            })?;
            (
                Some(r),
                format!("RapierPlant, plant step {} s", s.sim.plant_step_s),
            )
        }
        Err(e) => (None, format!("rapier plant unavailable: {e}")),
    };
    let (quadrotor_rtf, quadrotor_note) = match QuadrotorPlant::new(&s) {
        Ok(_) => {
            let r = rtf(&s, &design, runs, || {
                QuadrotorPlant::new(&s).map_err(|e| BenchError::Plant(e.to_string()))
            })?;
            (
                Some(r),
                format!(
                    "QuadrotorPlant (paper rotors), plant step {} s",
                    s.sim.plant_step_s
                ),
            )
        }
        Err(e) => (None, format!("quadrotor plant unavailable: {e}")),
    };

    let mut design_ms = Vec::with_capacity(DESIGN_RUNS);
    for _ in 0..DESIGN_RUNS {
        let t0 = Instant::now();
        black_box(Design::new(black_box(&params))?);
        design_ms.push(t0.elapsed().as_secs_f64() * 1e3);
    }

    let (footprint, footprint_note) = match std::env::current_exe()
        .map_err(|e| e.to_string())
        .and_then(|exe| crate::footprint::measure(&exe))
    {
        Ok(f) => (
            Some(f),
            "callgrind --toggle-collect, nm, objdump, painted stack".into(),
        ),
        Err(e) => (None, e),
    };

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
        quadrotor_rtf,
        quadrotor_note,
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
        mpc_flight_solve_ns_median: quantile(&mpc_flight, 0.5),
        mpc_flight_solve_ns_p99: quantile(&mpc_flight, 0.99),
        mpc_flight_solves: mpc_flight.len(),
        rtf_runs: runs,
        quick: opts.quick,
        erg_batch: ERG_BATCH,
        flight_s: s.duration_s,
        footprint,
        footprint_note,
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

/// The CLI's error type has no bench variant (harness/src/error.rs): the MPC and
/// rapier failures are reported as plant errors naming which one failed.
impl From<BenchError> for crate::HarnessError {
    fn from(e: BenchError) -> Self {
        use crate::HarnessError as H;
        match e {
            BenchError::Param(p) => H::Param(p),
            BenchError::Io { path, source } => H::Io { path, source },
            BenchError::Json(j) => H::Json(j),
            BenchError::Mpc(m) => m.into(),
            BenchError::Plant(reason) => H::Plant {
                plant: "rapier",
                reason,
            },
        }
    }
}

impl Report {
    /// The keys, one `key = value` line each.
    pub fn lines(&self) -> String {
        let r = |x: Option<f64>| x.map_or("null".to_string(), |v| format!("{v:.1}"));
        format!(
            "erg_step_ns_median   = {:.1}\nerg_step_ns_p99      = {:.1}\nmpc_step_ns_median   = {:.0}\nmpc_step_ns_p99      = {:.0}\nerg_over_mpc_speedup = {:.0}\nideal_rtf            = {:.0}\nrapier_rtf           = {}\nquadrotor_rtf        = {}\ndesign_ms            = {:.2}\n(MPC: {} knots x {} s = {} s horizon, {} QP variables, solved {:.1} % of the ERG states, {:.1} iterations; own flight: median {:.0} ns, p99 {:.0} ns over {} solves)\n",
            self.erg_step_ns_median,
            self.erg_step_ns_p99,
            self.mpc_step_ns_median,
            self.mpc_step_ns_p99,
            self.erg_over_mpc_speedup,
            self.ideal_rtf,
            r(self.rapier_rtf),
            r(self.quadrotor_rtf),
            self.design_ms,
            self.horizon.knots,
            self.horizon.knot_s,
            self.horizon.horizon_s,
            self.horizon.qp_variables,
            100.0 * self.mpc_solved_fraction,
            self.mpc_iterations_mean,
            self.mpc_flight_solve_ns_median,
            self.mpc_flight_solve_ns_p99,
            self.mpc_flight_solves,
        ) + &match &self.footprint {
            Some(f) => format!(
                "step_instructions    = {:.0}  (callgrind, mean over {} steps of the paper flight)\nstep_code_bytes      = {} ({} with the callees in the executable: {})\nstep_stack_bytes     = {}\n",
                f.step_instructions,
                f.steps,
                f.step_code_bytes,
                f.step_code_bytes_with_callees,
                f.step_callees.iter().map(|(n, s)| match s { Some(s) => format!("{n} {s}"), None => n.clone() }).collect::<Vec<_>>().join(", "),
                f.step_stack_bytes.map_or("null".into(), |b| b.to_string()),
            ),
            None => format!("footprint            = null ({})\n", self.footprint_note),
        }
    }
}
