//! `uav-erg compare`: the ERG with the Lyapunov margins, the ERG with the trajectory
//! margins, the MPC reference governor and the CBF-QP safety filter (`crate::cbf`) on
//! the same scenarios (ideal plant, analytic ball geometry, all through the core's
//! `sim::fly_with`, so every violation kind is counted the same way): time to goal, path
//! length, constraint peaks, smallest distances, violations, the cost of each
//! controller step (median and p99, timed in the same flight) and the QP counters, as a
//! markdown table, JSON, a PNG top view of the paths per scenario and a Pareto figure
//! (time to goal against the median cost per governor update).
//!
//! `--governors` picks the rows ([`Governors::parse`]; default: the two ERG kinds and
//! the MPC, the table before the CBF existed).
//! The two ERG kinds fly each scenario with its own geometry, field and limits; the
//! margins' tuning is the scenario's for its own kind and, for the other kind, that of
//! `scenarios/paper.toml` (Lyapunov) or `scenarios/paper_trajectory.toml` (trajectory)
//! ([`with_dsm`]). The MPC and the CBF fly the scenario as given.
//!
//! Cost per step: the wall time of each call of the navigator's step (the governor's
//! work plus the cascade; the `Instant::now()` pair around it is included), median and
//! p99 over every sample of the flight; and, for the QP governors, over the samples
//! that ran a solve (the MPC's knots every 0.2 s; the CBF's every sample). The Pareto figure's x is the cost of a governor update: the ERG's and the
//! CBF's median step, the MPC's median solve (the per-step cost of an MPC that re-plans
//! at every sample, as `uav-erg bench` reports it).

use super::fly::MpcNav;
use super::{MpcConfig, MpcError, MpcStats};
use crate::cbf::fly::CbfNav;
use crate::cbf::{CbfConfig, CbfError, CbfStats};
use crate::HarnessError;
use plotters::prelude::*;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;
use uav_erg::design::Design;
use uav_erg::erg::{Governor as Erg, Navigator, Reference, StepOutput};
use uav_erg::model::State;
use uav_erg::params::{Dsm, ErgTuning, StepRule};
use uav_erg::scenario::Scenario;
use uav_erg::sim::{fly_with, BallGeometry, Sample, Summary};

/// A governor `compare` can fly.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum GovernorKind {
    ErgLyapunov,
    ErgTrajectory,
    /// The trajectory margins with the verified jump (`uav_erg::erg::fast`).
    ErgFast,
    Mpc,
    Cbf,
}

impl GovernorKind {
    pub const ALL: [GovernorKind; 5] = [
        GovernorKind::ErgLyapunov,
        GovernorKind::ErgTrajectory,
        GovernorKind::ErgFast,
        GovernorKind::Mpc,
        GovernorKind::Cbf,
    ];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            GovernorKind::ErgLyapunov => "erg-lyapunov",
            GovernorKind::ErgTrajectory => "erg-trajectory",
            GovernorKind::ErgFast => "erg-fast",
            GovernorKind::Mpc => "mpc",
            GovernorKind::Cbf => "cbf",
        }
    }

    /// The row's label in the table and figures.
    pub fn label(self) -> &'static str {
        match self {
            GovernorKind::ErgLyapunov => erg_name(Dsm::Lyapunov),
            GovernorKind::ErgTrajectory => erg_name(Dsm::Trajectory),
            GovernorKind::ErgFast => "ERG (verified jump)",
            GovernorKind::Mpc => "MPC-RG",
            GovernorKind::Cbf => "CBF-QP",
        }
    }

    /// The governor named `name` (one of [`ACCEPTED_GOVERNORS`]).
    pub fn from_name(name: &str) -> Result<GovernorKind, HarnessError> {
        let name = name.trim();
        GovernorKind::ALL
            .into_iter()
            .find(|g| g.name() == name)
            .ok_or_else(|| HarnessError::UnknownGovernor {
                value: name.to_string(),
                accepted: ACCEPTED_GOVERNORS,
            })
    }

    fn color(self) -> RGBColor {
        match self {
            GovernorKind::ErgLyapunov => ERG_C,
            GovernorKind::ErgTrajectory => TRAJ_C,
            GovernorKind::ErgFast => FAST_C,
            GovernorKind::Mpc => MPC_C,
            GovernorKind::Cbf => CBF_C,
        }
    }
}

/// The accepted `--governors` names, comma separated (for messages).
pub const ACCEPTED_GOVERNORS: &str = "erg-lyapunov, erg-trajectory, erg-fast, mpc, cbf";

/// An ordered list of governors without repeats.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Governors(pub Vec<GovernorKind>);

impl Default for Governors {
    /// The rows of `compare` before `--governors` existed.
    fn default() -> Self {
        Governors(vec![
            GovernorKind::ErgLyapunov,
            GovernorKind::ErgTrajectory,
            GovernorKind::Mpc,
        ])
    }
}

impl Governors {
    /// Parse a comma list of names (surrounding spaces ignored, repeats dropped); an
    /// unknown or empty name is [`HarnessError::UnknownGovernor`].
    pub fn parse(list: &str) -> Result<Governors, HarnessError> {
        let mut out = Vec::new();
        for item in list.split(',') {
            let g = GovernorKind::from_name(item)?;
            if !out.contains(&g) {
                out.push(g);
            }
        }
        Ok(Governors(out))
    }
}

/// Wall time of each navigator step, median and p99 \[us\].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StepCost {
    pub step_us_median: f64,
    /// The mean: the amortized cost per step (the MPC's solves spread over the samples
    /// between its knots).
    pub step_us_mean: f64,
    pub step_us_p99: f64,
    /// Over the steps that ran a QP solve (None for the ERG).
    pub solve_us_median: Option<f64>,
    pub solve_us_p99: Option<f64>,
}

impl StepCost {
    /// The cost of a governor update (the Pareto figure's x): the median solve where
    /// there are solves, else the median step.
    pub fn update_us(&self) -> f64 {
        self.solve_us_median.unwrap_or(self.step_us_median)
    }
}

/// One governor's flight of one scenario.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub scenario: String,
    pub governor: String,
    pub kind: GovernorKind,
    pub summary: Summary,
    /// Length of the path flown by p \[m\].
    pub path_length_m: f64,
    /// Largest |p_z - p_z(0)| \[m\] (the CBF may climb to gain horizontal acceleration).
    pub max_altitude_change_m: f64,
    /// Wall clock of the flight \[s\] (the MPC's and the CBF's include their QP solves).
    pub wall_clock_s: f64,
    pub cost: StepCost,
    /// The MPC's solver counters (None for the others).
    pub mpc: Option<MpcStats>,
    /// The CBF filter's counters, QP infeasibilities included (None for the others).
    pub cbf: Option<CbfStats>,
    /// p in the x-y plane, every 50th sample (for the figure).
    #[serde(skip)]
    pub path_xy: Vec<(f64, f64)>,
}

impl From<MpcError> for HarnessError {
    fn from(e: MpcError) -> Self {
        match e {
            MpcError::Param(p) => HarnessError::Param(p),
            other => HarnessError::Mpc(other),
        }
    }
}

impl From<CbfError> for HarnessError {
    fn from(e: CbfError) -> Self {
        match e {
            CbfError::Param(p) => HarnessError::Param(p),
            other => HarnessError::Cbf(other),
        }
    }
}

/// Path length, altitude change and the thinned x-y path of the samples.
struct PathAcc {
    last: Option<nalgebra::Vector3<f64>>,
    z0: Option<f64>,
    length: f64,
    dz: f64,
    xy: Vec<(f64, f64)>,
    k: u64,
}

impl PathAcc {
    fn new() -> Self {
        PathAcc {
            last: None,
            z0: None,
            length: 0.0,
            dz: 0.0,
            xy: Vec::new(),
            k: 0,
        }
    }

    fn push(&mut self, s: &Sample) {
        if let Some(l) = self.last {
            self.length += (s.x.p - l).norm();
        }
        self.last = Some(s.x.p);
        let z0 = *self.z0.get_or_insert(s.x.p.z);
        self.dz = self.dz.max((s.x.p.z - z0).abs());
        if self.k % 50 == 0 {
            self.xy.push((s.x.p.x, s.x.p.y));
        }
        self.k += 1;
    }
}

/// Any navigator with each step timed; `solving` tells the steps that ran a QP solve.
struct Timed<N> {
    nav: N,
    solving: fn(&N) -> bool,
    steps: Vec<f64>,
    solves: Vec<f64>,
}

impl<N: Navigator> Timed<N> {
    fn new(nav: N, solving: fn(&N) -> bool) -> Self {
        Timed {
            nav,
            solving,
            steps: Vec::new(),
            solves: Vec::new(),
        }
    }

    fn cost(&mut self) -> StepCost {
        let solves = (!self.solves.is_empty()).then(|| percentiles(&mut self.solves));
        let mean = self.steps.iter().sum::<f64>() / self.steps.len().max(1) as f64;
        let (m, p) = percentiles(&mut self.steps);
        StepCost {
            step_us_median: m,
            step_us_mean: mean,
            step_us_p99: p,
            solve_us_median: solves.map(|s| s.0),
            solve_us_p99: solves.map(|s| s.1),
        }
    }
}

impl<N: Navigator> Navigator for Timed<N> {
    fn step(&mut self, design: &Design, x: &State, reference: &Reference) -> StepOutput {
        let t0 = Instant::now();
        let out = self.nav.step(design, x, reference);
        let us = t0.elapsed().as_secs_f64() * 1e6;
        self.steps.push(us);
        if (self.solving)(&self.nav) {
            self.solves.push(us);
        }
        out
    }
}

/// (median, p99) of `v` (sorted in place); (0, 0) if empty.
fn percentiles(v: &mut [f64]) -> (f64, f64) {
    if v.is_empty() {
        return (0.0, 0.0);
    }
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
    (at(0.5), at(0.99))
}

/// `s` flown with the margins `dsm`: its own tuning if it is of that kind, else the
/// kappas (and horizon) of `scenarios/paper.toml` / `paper_trajectory.toml` with the
/// scenario's field parameters (eta_w, eta_theta, zeta, delta, a, erg_step).
pub fn with_dsm(s: &Scenario, dsm: Dsm) -> Scenario {
    let mut out = s.clone();
    if s.erg.dsm == dsm {
        return out;
    }
    let t = match dsm {
        Dsm::Lyapunov => Scenario::paper().erg,
        Dsm::Trajectory => Scenario::paper_trajectory().erg,
    };
    let e = &s.erg;
    out.erg = ErgTuning {
        eta_w: e.eta_w,
        eta_theta: e.eta_theta,
        zeta: e.zeta,
        delta: e.delta,
        circulation_a: e.circulation_a,
        erg_step: e.erg_step,
        ..t
    };
    out
}

/// `s` flown with the trajectory margins ([`with_dsm`]) and the verified jump
/// (`erg.step_rule = "verified_jump"`, `uav_erg::erg::fast`).
pub fn with_fast(s: &Scenario) -> Scenario {
    let mut out = with_dsm(s, Dsm::Trajectory);
    out.erg.step_rule = StepRule::VerifiedJump;
    out
}

/// The name of a governor row.
pub fn erg_name(dsm: Dsm) -> &'static str {
    match dsm {
        Dsm::Lyapunov => "ERG (Lyapunov)",
        Dsm::Trajectory => "ERG (trajectory)",
    }
}

/// The peers' settings of a comparison.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompareConfig {
    pub mpc: MpcConfig,
    /// The CBF filter's `vertical_weight` (the rest of its tuning is
    /// [`CbfConfig::for_design`]); 1 = the plain |a - a_nom|^2.
    pub cbf_vertical_weight: f64,
}

impl Default for CompareConfig {
    fn default() -> Self {
        CompareConfig {
            mpc: MpcConfig::default(),
            cbf_vertical_weight: 1.0,
        }
    }
}

impl CompareConfig {
    /// Refuse settings no flight could use (before any flight).
    pub fn validate(&self) -> Result<(), HarnessError> {
        let w = self.cbf_vertical_weight;
        if !(w.is_finite() && w > 0.0) {
            return Err(CbfError::Config {
                field: "cbf_vertical_weight",
                value: w.to_string(),
                rule: "must be finite and > 0",
            }
            .into());
        }
        Ok(())
    }
}

/// Fly `s` with the governor `kind` on the ideal plant (the MPC with `cfg.mpc`, the CBF
/// with [`CbfConfig::for_design`] and `cfg.cbf_vertical_weight`).
pub fn row(s: &Scenario, kind: GovernorKind, cfg: &CompareConfig) -> Result<Row, HarnessError> {
    row_on(s, kind, cfg, crate::plant::PlantKind::Ideal)
}

/// [`row`] on the plant `plant_kind` (the quadrotor flies the design that declares its
/// rotors, `crate::plant::params_for`; the MPC and the CBF filter keep their own models).
pub fn row_on(
    s: &Scenario,
    kind: GovernorKind,
    cfg: &CompareConfig,
    plant_kind: crate::plant::PlantKind,
) -> Result<Row, HarnessError> {
    let s = &*crate::plant::as_flown(s, plant_kind);
    let sd = match kind {
        GovernorKind::ErgLyapunov => with_dsm(s, Dsm::Lyapunov),
        GovernorKind::ErgTrajectory => {
            let mut out = with_dsm(s, Dsm::Trajectory);
            out.erg.step_rule = StepRule::Field;
            out
        }
        GovernorKind::ErgFast => with_fast(s),
        GovernorKind::Mpc | GovernorKind::Cbf => s.clone(),
    };
    let design = Design::new(&crate::plant::params_for(&sd, plant_kind))?;
    let mut plant = crate::plant::AnyPlant::new(plant_kind, &sd)?;
    let x0 = uav_erg::model::Plant::state(&plant);
    let mut geo = BallGeometry::for_scenario(&sd);
    let mut acc = PathAcc::new();
    let t0 = Instant::now();
    // the same flight for every governor: the plant, the scenario's geometry
    let mut fly = |mut nav: &mut dyn Navigator| {
        fly_with(
            &sd,
            &design,
            &mut plant,
            &mut geo,
            &mut nav,
            plant_kind.name(),
            |x: &Sample| acc.push(x),
        )
    };
    let (summary, cost, mpc_stats, cbf_stats) = match kind {
        GovernorKind::ErgLyapunov | GovernorKind::ErgTrajectory | GovernorKind::ErgFast => {
            let mut nav = Timed::new(Erg::new(&design, &x0, None)?, |_| false);
            let sum = fly(&mut nav)?;
            (sum, nav.cost(), None, None)
        }
        GovernorKind::Mpc => {
            let mut nav = Timed::new(MpcNav::new(&design, &x0, cfg.mpc)?, |n| n.last_planned);
            let sum = fly(&mut nav)?;
            (sum, nav.cost(), Some(nav.nav.finish()?), None)
        }
        GovernorKind::Cbf => {
            let cbf = CbfConfig {
                vertical_weight: cfg.cbf_vertical_weight,
                ..CbfConfig::for_design(&design)
            };
            let mut nav = Timed::new(CbfNav::new(&design, &x0, cbf)?, |_| true);
            let sum = fly(&mut nav)?;
            (sum, nav.cost(), None, Some(nav.nav.finish()?))
        }
    };
    let wall_clock_s = t0.elapsed().as_secs_f64();
    Ok(Row {
        scenario: s.name.clone(),
        governor: match kind {
            GovernorKind::Cbf if cfg.cbf_vertical_weight != 1.0 => {
                format!("CBF-QP (w_z = {})", cfg.cbf_vertical_weight)
            }
            _ => kind.label().to_string(),
        },
        kind,
        summary,
        path_length_m: acc.length,
        max_altitude_change_m: acc.dz,
        wall_clock_s,
        cost,
        mpc: mpc_stats,
        cbf: cbf_stats,
        path_xy: acc.xy,
    })
}

/// Fly `s` with each governor of `governors` (in that order) on the ideal plant.
pub fn compare(
    s: &Scenario,
    governors: &Governors,
    cfg: &CompareConfig,
) -> Result<Vec<Row>, HarnessError> {
    compare_on(s, governors, cfg, crate::plant::PlantKind::Ideal)
}

/// [`compare`] on the plant `plant` ([`row_on`]).
pub fn compare_on(
    s: &Scenario,
    governors: &Governors,
    cfg: &CompareConfig,
    plant: crate::plant::PlantKind,
) -> Result<Vec<Row>, HarnessError> {
    governors
        .0
        .iter()
        .map(|&g| row_on(s, g, cfg, plant))
        .collect()
}

fn dist(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2}")
    } else {
        "-".into()
    }
}

fn opt_us(x: Option<f64>) -> String {
    x.map_or("-".into(), |x| format!("{x:.2}"))
}

/// The markdown table of the rows.
pub fn table(rows: &[Row]) -> String {
    let mut t = String::from(
        "| scenario | governor | time to goal [s] | path [m] | max climb [m] | max T [N] | max \\|tau\\| [N m] | max attitude err [deg] | min wall dist [m] | min sphere dist [m] | violations T/tau/wall/sphere/att | step median / mean / p99 [us] | solve median / p99 [us] | QP infeasible / fallbacks | wall clock [s] |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let s = &r.summary;
        let v = &s.violations;
        let c = &r.cost;
        let qp = match (&r.mpc, &r.cbf) {
            (Some(m), _) => format!("- / {}", m.fallbacks),
            (_, Some(c)) => format!("{} / {}", c.infeasible, c.fallbacks),
            _ => "-".into(),
        };
        t += &format!(
            "| {} | {} | {} | {:.1} | {:.2} | {:.2} | {:.4} | {:.2} | {} | {} | {}/{}/{}/{}/{} | {:.2} / {:.2} / {:.2} | {} / {} | {} | {:.3} |\n",
            r.scenario,
            r.governor,
            s.time_to_goal_s
                .map_or("not reached".into(), |t| format!("{t:.2}")),
            r.path_length_m,
            r.max_altitude_change_m,
            s.max_thrust_n,
            s.max_torque_nm,
            s.max_attitude_error_deg,
            dist(s.min_wall_distance_m),
            dist(s.min_obstacle_distance_m),
            v.thrust,
            v.torque,
            v.wall,
            v.obstacle,
            v.attitude,
            c.step_us_median,
            c.step_us_mean,
            c.step_us_p99,
            opt_us(c.solve_us_median),
            opt_us(c.solve_us_p99),
            qp,
            r.wall_clock_s,
        );
    }
    t
}

const ERG_C: RGBColor = RGBColor(31, 119, 180);
const TRAJ_C: RGBColor = RGBColor(44, 160, 44);
const FAST_C: RGBColor = RGBColor(148, 103, 189);
const MPC_C: RGBColor = RGBColor(230, 110, 0);
const CBF_C: RGBColor = RGBColor(214, 39, 40);
const OBST: RGBColor = RGBColor(200, 200, 200);

/// The line {c_x x + c_y y + k = 0} clipped to the rectangle [x0, x1] x [y0, y1].
fn clip_line(cx: f64, cy: f64, k: f64, r: [f64; 4]) -> Option<[(f64, f64); 2]> {
    let [x0, x1, y0, y1] = r;
    let mut pts = Vec::new();
    if cy.abs() > 1e-12 {
        for x in [x0, x1] {
            let y = -(k + cx * x) / cy;
            if (y0..=y1).contains(&y) {
                pts.push((x, y));
            }
        }
    }
    if cx.abs() > 1e-12 {
        for y in [y0, y1] {
            let x = -(k + cy * y) / cx;
            if (x0..=x1).contains(&x) {
                pts.push((x, y));
            }
        }
    }
    (pts.len() >= 2).then(|| [pts[0], pts[pts.len() - 1]])
}

/// One panel per scenario: walls and sphere sections at the start altitude (as given,
/// not inflated), the ERG's and the MPC's paths of p, the start and r*.
pub fn figure(path: &Path, scenarios: &[Scenario], rows: &[Row]) -> Result<(), HarnessError> {
    let err = |e: Box<dyn std::error::Error>| HarnessError::Figure {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    draw(path, scenarios, rows).map_err(err)
}

/// Register the embedded DejaVu Sans once.
fn font() -> Result<(), Box<dyn std::error::Error>> {
    static FONT: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *FONT.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
            .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err("the embedded DejaVu Sans font could not be parsed".into())
    }
}

/// The Pareto figure: time to goal against the cost of a governor update
/// ([`StepCost::update_us`], log scale), one marker per (scenario, governor): filled
/// when the flight has no violation of any kind, hollow with a cross otherwise; the
/// scenario's name beside it. Rows that did not reach the goal are listed in the
/// caption instead.
pub fn pareto(path: &Path, rows: &[Row]) -> Result<(), HarnessError> {
    let err = |e: Box<dyn std::error::Error>| HarnessError::Figure {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    draw_pareto(path, rows).map_err(err)
}

fn draw_pareto(path: &Path, rows: &[Row]) -> Result<(), Box<dyn std::error::Error>> {
    font()?;
    let pts: Vec<(&Row, f64, f64)> = rows
        .iter()
        .filter_map(|r| {
            let x = r.cost.update_us();
            r.summary
                .time_to_goal_s
                .filter(|_| x > 0.0 && x.is_finite())
                .map(|t| (r, x, t))
        })
        .collect();
    let missing: Vec<String> = rows
        .iter()
        .filter(|r| r.summary.time_to_goal_s.is_none())
        .map(|r| format!("{} {}", r.scenario, r.governor))
        .collect();
    let (mut x0, mut x1, mut y1) = (f64::MAX, f64::MIN, 1.0f64);
    for &(_, x, t) in &pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y1 = y1.max(t);
    }
    if pts.is_empty() {
        (x0, x1) = (0.1, 1.0);
    }
    let root = BitMapBackend::new(path, (900, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let caption = if missing.is_empty() {
        "time to goal vs cost per governor update (filled: no violation of any kind)".to_string()
    } else {
        format!(
            "time to goal vs cost per update (filled: no violation); not reached: {}",
            missing.join(", ")
        )
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 18))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d((x0 / 3.0..x1 * 12.0).log_scale(), 0.0..y1 * 1.15)?;
    chart
        .configure_mesh()
        .x_desc("median cost of a governor update [us] (ERG, CBF: one step; MPC: one solve)")
        .y_desc("time to goal [s]")
        .draw()?;
    for &(r, x, t) in &pts {
        let c = r.kind.color();
        let clean = r.summary.violations.safety() + r.summary.violations.torque == 0;
        if clean {
            chart.draw_series(std::iter::once(Circle::new((x, t), 7, c.filled())))?;
        } else {
            chart.draw_series(std::iter::once(Circle::new((x, t), 7, c.stroke_width(2))))?;
            chart.draw_series(std::iter::once(Cross::new((x, t), 5, c.stroke_width(2))))?;
        }
        chart.draw_series(std::iter::once(Text::new(
            r.scenario.clone(),
            (x * 1.12, t),
            ("sans-serif", 13),
        )))?;
    }
    for kind in GovernorKind::ALL {
        if rows.iter().any(|r| r.kind == kind) {
            let c = kind.color();
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
                .label(kind.label())
                .legend(move |(x, y)| Circle::new((x, y), 5, c.filled()));
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    root.present()?;
    Ok(())
}

fn draw(
    path: &Path,
    scenarios: &[Scenario],
    rows: &[Row],
) -> Result<(), Box<dyn std::error::Error>> {
    font()?;
    let n = scenarios.len().max(1) as u32;
    let side = 560u32;
    let root = BitMapBackend::new(path, (side * n, side + 30)).into_drawing_area();
    root.fill(&WHITE)?;
    let (legend, body) = root.split_vertically(30);
    legend.draw(&Text::new(
        "ERG Lyapunov (blue), ERG trajectory (green), MPC-RG (orange), CBF-QP (purple): top view of p; walls, spheres (grey), start (o), r* (x)",
        (10, 6),
        ("sans-serif", 18),
    ))?;
    for (panel, s) in body.split_evenly((1, n as usize)).iter().zip(scenarios) {
        let mine: Vec<&Row> = rows.iter().filter(|r| r.scenario == s.name).collect();
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in mine.iter().flat_map(|r| r.path_xy.iter()) {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        let z0 = s.initial.p[2];
        let (walls, spheres) = s.geometry();
        for sp in &spheres {
            x0 = x0.min(sp.center.x - sp.radius);
            x1 = x1.max(sp.center.x + sp.radius);
            y0 = y0.min(sp.center.y - sp.radius);
            y1 = y1.max(sp.center.y + sp.radius);
        }
        let span = (x1 - x0).max(y1 - y0).max(2.0) * 1.15;
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let r = [
            cx - span / 2.0,
            cx + span / 2.0,
            cy - span / 2.0,
            cy + span / 2.0,
        ];
        let mut chart = ChartBuilder::on(panel)
            .caption(&s.name, ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(r[0]..r[1], r[2]..r[3])?;
        chart
            .configure_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .light_line_style(WHITE)
            .draw()?;
        for sp in &spheres {
            let h = sp.radius * sp.radius - (sp.center.z - z0).powi(2);
            if h > 0.0 {
                let rad = h.sqrt();
                let pts: Vec<(f64, f64)> = (0..=120)
                    .map(|i| {
                        let a = std::f64::consts::TAU * f64::from(i) / 120.0;
                        (sp.center.x + rad * a.cos(), sp.center.y + rad * a.sin())
                    })
                    .collect();
                chart.draw_series(std::iter::once(Polygon::new(pts, OBST.filled())))?;
            }
        }
        for w in &walls {
            if let Some(seg) = clip_line(w.c.x, w.c.y, w.c.z * z0 + w.d, r) {
                chart.draw_series(LineSeries::new(seg, OBST.stroke_width(4)))?;
            }
        }
        for row in &mine {
            let c = row.kind.color();
            chart.draw_series(LineSeries::new(row.path_xy.clone(), c.stroke_width(2)))?;
        }
        let start = (s.initial.p[0], s.initial.p[1]);
        chart.draw_series(std::iter::once(Circle::new(
            start,
            5,
            BLACK.stroke_width(2),
        )))?;
        if let Some(row) = mine.first() {
            let rs = row.summary.r_star;
            chart.draw_series(std::iter::once(Cross::new(
                (rs[0], rs[1]),
                7,
                BLACK.stroke_width(2),
            )))?;
        }
    }
    root.present()?;
    Ok(())
}
