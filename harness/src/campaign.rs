//! `uav-erg campaign`: a Monte-Carlo safety campaign of the ERG on random scenarios.
//!
//! Each case is drawn from its own seed (derived from the campaign seed and the case
//! index, so a case does not depend on the thread count or on the other cases):
//! - a start within +-10 m (x, y), +-3 m (z) of the origin, at rest, random yaw;
//! - 0 to 2 walls, normal mostly horizontal (z component scaled by 0.3), 3 to 20 m from
//!   the start, and 0 to 2 spheres of radius 1 to 6 m with a 3 to 25 m gap to the start;
//! - 1 to 3 piecewise-constant references held 2 to 6 s each (the last one to the end),
//!   each either free (an offset of up to +-30 m, +-5 m), inside the first sphere or 4 m
//!   behind the first wall, with random yaw;
//! - duration: the last switch + `SETTLE_S` (at most 40 s simulated).
//!
//! This is the generator of the core's property test (tests/properties.rs) with the same
//! ranges. A draw is kept only if it meets Theorem 2's assumptions as the core checks
//! them: `Design::new` succeeds (influence regions of walls and spheres apart by more
//! than 2 zeta, the design conditions), `Governor::new` succeeds (eq. 56 at the start),
//! and no two walls form a wedge with n_i . n_j < `WEDGE_MIN_COS` (safe but possibly not
//! convergent, see the property test). Otherwise the case redraws from its own stream;
//! the draws are counted (`attempts`).
//!
//! The vehicle is the paper's ball of radius 0.25 m, so the analytic `BallGeometry`
//! measures the shape's distances exactly (parry is not needed for a ball).
//! `uav-erg campaign --dsm trajectory` flies the same draws with the trajectory margins
//! and `scenarios/paper_trajectory.toml`'s ERG tuning ([`run_range_tuned`] with that
//! tuning: its field parameters equal the paper's, so the geometry checks are the
//! same; admissibility also uses the prediction's initial check).
//! Every summary line is a pure function of (seed, case): `cases.jsonl` is identical
//! bit for bit whatever `--threads`; the wall clock only enters `aggregate.json`.

use crate::mpc::compare::{self, CompareConfig, GovernorKind, StepCost};
use crate::plant::{AnyPlant, PlantKind};
use crate::HarnessError;
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Deserializer, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Instant;
use uav_erg::design::Design;
use uav_erg::erg::Governor;
use uav_erg::params::{ErgTuning, StepRule};
use uav_erg::rng::SplitMix64;
use uav_erg::scenario::{ReferenceSpec, Scenario, SphereSpec, WallSpec};
use uav_erg::sim::{fly, BallGeometry, Summary, Violations};

/// Simulated time after the last reference switch \[s\].
pub const SETTLE_S: f64 = 28.0;
/// Two walls with n_i . n_j below this form a wedge the field may not converge in.
pub const WEDGE_MIN_COS: f64 = -0.4;
/// Draws per case before giving up (a valid draw takes a few on average).
pub const MAX_ATTEMPTS: u32 = 10_000;

/// What to run.
#[derive(Debug, Clone)]
pub struct CampaignOptions {
    pub cases: u64,
    pub plant: PlantKind,
    pub seed: u64,
    /// Worker threads; 0: all cores.
    pub threads: usize,
    pub out: PathBuf,
    pub progress: bool,
}

/// One case's summary line (`cases.jsonl`). It reads back exactly what it wrote (for
/// merging campaign shards run elsewhere, e.g. the Python package's Ray campaigns;
/// parse with serde_json's `float_roundtrip` for exact floats).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseLine {
    pub case: u64,
    /// The case's own seed (`case_seed(campaign seed, case)`).
    pub seed: u64,
    /// Draws until a valid scenario.
    pub attempts: u32,
    pub walls: usize,
    pub spheres: usize,
    pub references: usize,
    pub start: [f64; 3],
    pub duration_s: f64,
    pub reached: bool,
    pub time_to_goal_s: Option<f64>,
    pub r_star: [f64; 3],
    pub final_position: [f64; 3],
    /// Smallest distance of the vehicle shape to any wall / sphere \[m\] (null: none).
    pub min_wall_distance_m: Option<f64>,
    pub min_obstacle_distance_m: Option<f64>,
    #[serde(rename = "max_thrust_N")]
    pub max_thrust_n: f64,
    #[serde(rename = "max_torque_Nm")]
    pub max_torque_nm: f64,
    pub max_attitude_error_deg: f64,
    /// max T / T_max, max |tau| / tau_max, max alpha~ / Delta-alpha.
    pub thrust_ratio: f64,
    pub torque_ratio: f64,
    pub attitude_ratio: f64,
    /// Samples violating each constraint.
    #[serde(deserialize_with = "violations_from")]
    pub violations: Violations,
    pub first_contact_s: Option<f64>,
}

/// The core's `Violations` (serialized by the core) read back with the same keys.
fn violations_from<'de, D: Deserializer<'de>>(d: D) -> Result<Violations, D::Error> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Counts {
        thrust: u64,
        torque: u64,
        wall: u64,
        obstacle: u64,
        attitude: u64,
    }
    let c = Counts::deserialize(d)?;
    Ok(Violations {
        thrust: c.thrust,
        torque: c.torque,
        wall: c.wall,
        obstacle: c.obstacle,
        attitude: c.attitude,
    })
}

/// Counts of cases with at least one violating sample, per kind.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct CaseCounts {
    pub thrust: u64,
    pub torque: u64,
    pub wall: u64,
    pub obstacle: u64,
    pub attitude: u64,
}

/// Worst values over all cases.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Worst {
    pub min_wall_distance_m: Option<f64>,
    pub min_obstacle_distance_m: Option<f64>,
    pub max_thrust_ratio: f64,
    pub max_torque_ratio: f64,
    pub max_attitude_ratio: f64,
    /// The cases where they occur.
    pub min_wall_case: Option<u64>,
    pub min_obstacle_case: Option<u64>,
    pub max_torque_case: u64,
}

/// Percentiles of the time to goal over the cases that reached r*.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Percentiles {
    pub p50: Option<f64>,
    pub p90: Option<f64>,
    pub p99: Option<f64>,
    pub max: Option<f64>,
}

/// `aggregate.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Aggregate {
    pub cases: u64,
    pub plant: &'static str,
    pub seed: u64,
    pub threads: usize,
    /// Violating samples of each kind, over all cases.
    pub violations: Violations,
    /// Cases with at least one violating sample of each kind.
    pub cases_violating: CaseCounts,
    pub worst: Worst,
    pub reached: u64,
    pub time_to_goal_s: Percentiles,
    pub simulated_s: f64,
    pub wall_clock_s: f64,
    pub cases_per_second: f64,
    /// Simulated seconds per wall-clock second, all threads together.
    pub real_time_factor: f64,
    pub mean_attempts: f64,
    pub walls_total: u64,
    pub spheres_total: u64,
    pub settle_s: f64,
    /// `--governor`'s name and step cost (absent for the ERG campaigns of `--dsm`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub governor: Option<GovernorCost>,
}

/// A governor campaign's cost per step \[us\] (wall clock, same run): over the cases,
/// the median of each case's median step and the 99th percentile of each case's p99
/// step; for the QP governors the same of the steps that ran a solve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GovernorCost {
    pub name: &'static str,
    pub step_us_median: f64,
    /// The mean over the cases of each case's mean step (the amortized cost).
    pub step_us_mean: f64,
    pub step_us_p99: f64,
    pub solve_us_median: Option<f64>,
    pub solve_us_p99: Option<f64>,
}

impl GovernorCost {
    /// Fold the cases' costs (empty: zeros).
    pub fn of(kind: GovernorKind, costs: &[StepCost]) -> GovernorCost {
        let sorted = |f: &dyn Fn(&StepCost) -> Option<f64>| {
            let mut v: Vec<f64> = costs.iter().filter_map(f).collect();
            v.sort_by(f64::total_cmp);
            v
        };
        let median = sorted(&|c| Some(c.step_us_median));
        let p99 = sorted(&|c| Some(c.step_us_p99));
        let s_median = sorted(&|c| c.solve_us_median);
        let s_p99 = sorted(&|c| c.solve_us_p99);
        GovernorCost {
            name: kind.name(),
            step_us_median: quantile(&median, 0.5).unwrap_or(0.0),
            step_us_mean: costs.iter().map(|c| c.step_us_mean).sum::<f64>()
                / costs.len().max(1) as f64,
            step_us_p99: quantile(&p99, 0.99).unwrap_or(0.0),
            solve_us_median: quantile(&s_median, 0.5),
            solve_us_p99: quantile(&s_p99, 0.99),
        }
    }
}

/// The seed of case `case` of a campaign with seed `seed`.
pub fn case_seed(seed: u64, case: u64) -> u64 {
    let mut r = SplitMix64::new(seed ^ case.wrapping_mul(0xD1B5_4A32_D192_ED03));
    r.next_u64()
}

fn unit(v: [f64; 3]) -> Vector3<f64> {
    let v = Vector3::from(v);
    v / v.norm().max(1e-9)
}

/// A vector uniform in [-r, r]^2 x [-rz, rz].
fn box3(rng: &mut SplitMix64, r: f64, rz: f64) -> [f64; 3] {
    [rng.range(-r, r), rng.range(-r, r), rng.range(-rz, rz)]
}

/// Count in [lo, hi] inclusive.
fn count(rng: &mut SplitMix64, lo: u64, hi: u64) -> usize {
    (lo + rng.next_u64() % (hi - lo + 1)) as usize
}

/// One draw of the generator (not yet checked against Theorem 2).
pub fn draw(rng: &mut SplitMix64) -> Scenario {
    let mut s = Scenario::paper();
    s.name = "campaign".into();
    let start = box3(rng, 10.0, 3.0);
    let p0 = Vector3::from(start);
    s.initial.p = start;
    s.initial.yaw_deg = rng.range(-180.0, 180.0);
    s.walls = (0..count(rng, 0, 2))
        .map(|_| {
            let n = unit(box3(rng, 1.0, 0.3));
            let dist = rng.range(3.0, 20.0);
            WallSpec {
                c: n.into(),
                d: dist - n.dot(&p0),
            }
        })
        .collect();
    s.spheres = (0..count(rng, 0, 2))
        .map(|_| {
            let dir = unit(box3(rng, 1.0, 0.3));
            let gap = rng.range(3.0, 25.0);
            let r = rng.range(1.0, 6.0);
            SphereSpec {
                center: (p0 + dir * (r + gap)).into(),
                r,
            }
        })
        .collect();
    let mut t = 0.0;
    let n_refs = count(rng, 1, 3);
    s.references = (0..n_refs)
        .map(|_| {
            let kind = rng.next_u64() % 3;
            let off = box3(rng, 30.0, 5.0);
            let free = p0 + Vector3::from(off);
            let r = match (kind, s.spheres.first(), s.walls.first()) {
                (1, Some(sp), _) => Vector3::from(sp.center) + 0.5 * sp.r * unit(off),
                (2, _, Some(w)) => {
                    let c = Vector3::from(w.c);
                    free - (c.dot(&free) + w.d + 4.0) * c // 4 m behind the wall plane
                }
                _ => free,
            };
            let spec = ReferenceSpec {
                t,
                r: r.into(),
                phi_deg: rng.range(-180.0, 180.0),
            };
            t += rng.range(2.0, 6.0);
            spec
        })
        .collect();
    let last = s.references.last().map_or(0.0, |r| r.t);
    s.duration_s = last + SETTLE_S;
    s
}

/// Whether a drawn scenario meets the assumptions the campaign asks for; its design.
pub fn admissible(s: &Scenario) -> Option<Design> {
    // Theorem 2's non-overlap and the design; the offline part (the paper's vehicle,
    // gains and limits, the same in every case) is computed once per process.
    static BASE: OnceLock<Design> = OnceLock::new();
    let base = BASE.get_or_init(|| {
        Design::new(&Scenario::paper().params()).expect("scenarios/paper.toml designs")
    });
    let d = base.with_constraints(&s.params()).ok()?;
    Governor::new(&d, &s.initial_state(), None).ok()?; // eq. 56
    let w = &d.params.walls;
    let wedge_ok = w
        .iter()
        .enumerate()
        .all(|(i, a)| w.iter().skip(i + 1).all(|b| a.c.dot(&b.c) >= WEDGE_MIN_COS));
    wedge_ok.then_some(d)
}

/// The design of a drawn scenario for the quadrotor plant (`Scenario::params_with_rotors`):
/// its constraint-free part is computed once per process and parameter set (a cache of
/// the few tunings a campaign uses), the constraints swapped in (`Design::with_constraints`).
pub fn rotor_design(s: &Scenario) -> Result<Design, HarnessError> {
    static CACHE: OnceLock<std::sync::Mutex<Vec<Design>>> = OnceLock::new();
    let p = s.params_with_rotors();
    let mut free = p.clone();
    free.walls.clear();
    free.spheres.clear();
    let cache = CACHE.get_or_init(Default::default);
    let found = {
        let c = cache.lock().unwrap_or_else(|e| e.into_inner());
        c.iter().find(|d| d.params == free).cloned()
    };
    let base = match found {
        Some(d) => d,
        None => {
            let d = Design::new(&free)?;
            cache
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .push(d.clone());
            d
        }
    };
    Ok(base.with_constraints(&p)?)
}

/// The scenario of case `case`: draws from the case's stream until one is admissible.
pub fn generate(seed: u64, case: u64) -> Result<(Scenario, Design, u32), HarnessError> {
    generate_tuned(seed, case, None)
}

/// [`generate`] with the ERG tuning `erg` in every draw instead of the paper's (the
/// admissibility check then uses it too: zeta enters Theorem 2's non-overlap).
pub fn generate_tuned(
    seed: u64,
    case: u64,
    erg: Option<&ErgTuning>,
) -> Result<(Scenario, Design, u32), HarnessError> {
    let (s, d, attempts, _) = generate_accepted(seed, case, erg, |_, _| Ok(true))?;
    Ok((s, d, attempts))
}

/// [`generate_tuned`] keeping, of the admissible draws, only those `accept` also takes
/// (the robustness campaign's classes, `robustness::generate_case`): the same stream
/// of draws, so a case whose first admissible draw `accept` takes is [`generate_tuned`]'s
/// case bit for bit, and a refused one is drawn again deterministically. Returns the
/// scenario, its design, the draws made and how many admissible draws `accept`
/// refused; an error of `accept` ends the search with it.
pub fn generate_accepted(
    seed: u64,
    case: u64,
    erg: Option<&ErgTuning>,
    mut accept: impl FnMut(&Scenario, &Design) -> Result<bool, HarnessError>,
) -> Result<(Scenario, Design, u32, u32), HarnessError> {
    let cs = case_seed(seed, case);
    let mut rng = SplitMix64::new(cs);
    let mut refused = 0;
    for attempt in 1..=MAX_ATTEMPTS {
        let mut s = draw(&mut rng);
        if let Some(e) = erg {
            s.erg = *e;
        }
        if let Some(d) = admissible(&s) {
            if accept(&s, &d)? {
                return Ok((s, d, attempt, refused));
            }
            refused += 1;
        }
    }
    Err(HarnessError::Param(uav_erg::ParamError::Invalid {
        field: "campaign case".into(),
        value: format!("case {case} (seed {cs})"),
        rule: "no admissible scenario within MAX_ATTEMPTS draws",
    }))
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// Generate and fly case `case`.
pub fn run_case(seed: u64, case: u64, plant: PlantKind) -> Result<CaseLine, HarnessError> {
    run_case_tuned(seed, case, plant, None)
}

/// [`run_case`] with the ERG tuning `erg` (see [`generate_tuned`]).
pub fn run_case_tuned(
    seed: u64,
    case: u64,
    plant: PlantKind,
    erg: Option<&ErgTuning>,
) -> Result<CaseLine, HarnessError> {
    let (s, design, attempts) = generate_tuned(seed, case, erg)?;
    // the same cases on every plant (drawn and checked with the rigid body's design);
    // the quadrotor flies the design that declares its rotors
    let design = if plant == PlantKind::Quadrotor {
        rotor_design(&s)?
    } else {
        design
    };
    let mut p = AnyPlant::new(plant, &s)?;
    let mut geo = BallGeometry::for_scenario(&s);
    let sum: Summary = fly(&s, &design, &mut p, &mut geo, true, plant.name(), |_| {})?;
    Ok(case_line(seed, case, attempts, &s, &design, &sum))
}

/// The summary line of case `case` flown as `sum`.
fn case_line(
    seed: u64,
    case: u64,
    attempts: u32,
    s: &Scenario,
    design: &Design,
    sum: &Summary,
) -> CaseLine {
    let lim = &design.params.limits;
    CaseLine {
        case,
        seed: case_seed(seed, case),
        attempts,
        walls: s.walls.len(),
        spheres: s.spheres.len(),
        references: s.references.len(),
        start: s.initial.p,
        duration_s: sum.duration_s,
        reached: sum.reached,
        time_to_goal_s: sum.time_to_goal_s,
        r_star: sum.r_star,
        final_position: sum.final_position,
        min_wall_distance_m: finite(sum.min_wall_distance_m),
        min_obstacle_distance_m: finite(sum.min_obstacle_distance_m),
        max_thrust_n: sum.max_thrust_n,
        max_torque_nm: sum.max_torque_nm,
        max_attitude_error_deg: sum.max_attitude_error_deg,
        thrust_ratio: sum.max_thrust_n / lim.t_max,
        torque_ratio: sum.max_torque_nm / lim.tau_max,
        attitude_ratio: sum.max_attitude_error_deg.to_radians() / lim.dalpha,
        violations: sum.violations,
        first_contact_s: sum.first_contact_s,
    }
}

/// The ERG tuning a governor's campaign draws its cases with: the paper's (None) for the
/// Lyapunov ERG, the MPC and the CBF (they fly the same scenarios), and
/// `scenarios/paper_trajectory.toml`'s for the trajectory kinds, the field or the
/// verified jump (`uav-erg campaign --dsm trajectory | fast` draws the same).
pub fn tuning_for(kind: GovernorKind) -> Option<ErgTuning> {
    let trajectory = uav_erg::scenario::Scenario::paper_trajectory().erg;
    match kind {
        GovernorKind::ErgLyapunov | GovernorKind::Mpc | GovernorKind::Cbf => None,
        GovernorKind::ErgTrajectory => Some(ErgTuning {
            step_rule: StepRule::Field,
            ..trajectory
        }),
        GovernorKind::ErgFast => Some(ErgTuning {
            step_rule: StepRule::VerifiedJump,
            ..trajectory
        }),
    }
}

/// Generate case `case` with [`tuning_for`]`(kind)` and fly it with the governor `kind`
/// on the ideal plant through `compare`'s timed flight ([`compare::row`]): the line
/// (a pure function of seed and case) and the step cost (wall clock, kept out of the
/// line).
pub fn run_case_governor(
    seed: u64,
    case: u64,
    kind: GovernorKind,
    cfg: &CompareConfig,
) -> Result<(CaseLine, StepCost), HarnessError> {
    run_case_governor_on(seed, case, kind, cfg, PlantKind::Ideal)
}

/// [`run_case_governor`] on `plant` (the ideal plant or the quadrotor).
pub fn run_case_governor_on(
    seed: u64,
    case: u64,
    kind: GovernorKind,
    cfg: &CompareConfig,
    plant: PlantKind,
) -> Result<(CaseLine, StepCost), HarnessError> {
    let (s, design, attempts) = generate_tuned(seed, case, tuning_for(kind).as_ref())?;
    let design = if plant == PlantKind::Quadrotor {
        rotor_design(&s)?
    } else {
        design
    };
    let row = compare::row_on(&s, kind, cfg, plant)?;
    Ok((
        case_line(seed, case, attempts, &s, &design, &row.summary),
        row.cost,
    ))
}

/// The case's clearance: its smallest wall or sphere distance \[m\] (+inf with neither).
pub fn clearance(l: &CaseLine) -> f64 {
    let d = |x: Option<f64>| x.unwrap_or(f64::INFINITY);
    d(l.min_wall_distance_m).min(d(l.min_obstacle_distance_m))
}

/// The cases `--rerun-worst k` records: every case with a violating sample, and the k
/// with the smallest clearance (ties by case number), in case order, each once.
pub fn worst_cases(lines: &[CaseLine], k: usize) -> Vec<u64> {
    let mut by_clearance: Vec<&CaseLine> = lines.iter().collect();
    by_clearance.sort_by(|a, b| {
        clearance(a)
            .total_cmp(&clearance(b))
            .then(a.case.cmp(&b.case))
    });
    let mut cases: Vec<u64> = by_clearance.iter().take(k).map(|l| l.case).collect();
    let v = |l: &CaseLine| l.violations.safety() + l.violations.torque > 0;
    cases.extend(lines.iter().filter(|l| v(l)).map(|l| l.case));
    cases.sort_unstable();
    cases.dedup();
    cases
}

/// Quantile q of sorted data (nearest rank); None if empty.
fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let i = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
    Some(sorted[i])
}

/// Fold the case lines into the aggregate (wall clock and threads from the caller).
pub fn aggregate(
    lines: &[CaseLine],
    opts: &CampaignOptions,
    threads: usize,
    wall_clock_s: f64,
) -> Aggregate {
    let mut v = Violations::default();
    let mut cv = CaseCounts::default();
    let mut worst = Worst {
        min_wall_distance_m: None,
        min_obstacle_distance_m: None,
        max_thrust_ratio: 0.0,
        max_torque_ratio: 0.0,
        max_attitude_ratio: 0.0,
        min_wall_case: None,
        min_obstacle_case: None,
        max_torque_case: 0,
    };
    let mut ttg = Vec::new();
    let (mut sim_s, mut attempts, mut walls, mut spheres) = (0.0, 0u64, 0u64, 0u64);
    for l in lines {
        let lv = &l.violations;
        v.thrust += lv.thrust;
        v.torque += lv.torque;
        v.wall += lv.wall;
        v.obstacle += lv.obstacle;
        v.attitude += lv.attitude;
        cv.thrust += u64::from(lv.thrust > 0);
        cv.torque += u64::from(lv.torque > 0);
        cv.wall += u64::from(lv.wall > 0);
        cv.obstacle += u64::from(lv.obstacle > 0);
        cv.attitude += u64::from(lv.attitude > 0);
        if let Some(d) = l.min_wall_distance_m {
            if worst.min_wall_distance_m.is_none_or(|w| d < w) {
                worst.min_wall_distance_m = Some(d);
                worst.min_wall_case = Some(l.case);
            }
        }
        if let Some(d) = l.min_obstacle_distance_m {
            if worst.min_obstacle_distance_m.is_none_or(|w| d < w) {
                worst.min_obstacle_distance_m = Some(d);
                worst.min_obstacle_case = Some(l.case);
            }
        }
        worst.max_thrust_ratio = worst.max_thrust_ratio.max(l.thrust_ratio);
        if l.torque_ratio > worst.max_torque_ratio {
            worst.max_torque_ratio = l.torque_ratio;
            worst.max_torque_case = l.case;
        }
        worst.max_attitude_ratio = worst.max_attitude_ratio.max(l.attitude_ratio);
        if let Some(t) = l.time_to_goal_s {
            ttg.push(t);
        }
        sim_s += l.duration_s;
        attempts += u64::from(l.attempts);
        walls += l.walls as u64;
        spheres += l.spheres as u64;
    }
    ttg.sort_by(f64::total_cmp);
    let n = lines.len() as u64;
    Aggregate {
        cases: n,
        plant: opts.plant.name(),
        seed: opts.seed,
        threads,
        violations: v,
        cases_violating: cv,
        worst,
        reached: ttg.len() as u64,
        time_to_goal_s: Percentiles {
            p50: quantile(&ttg, 0.5),
            p90: quantile(&ttg, 0.9),
            p99: quantile(&ttg, 0.99),
            max: ttg.last().copied(),
        },
        simulated_s: sim_s,
        wall_clock_s,
        cases_per_second: n as f64 / wall_clock_s.max(1e-12),
        real_time_factor: sim_s / wall_clock_s.max(1e-12),
        mean_attempts: attempts as f64 / n.max(1) as f64,
        walls_total: walls,
        spheres_total: spheres,
        settle_s: SETTLE_S,
        governor: None,
    }
}

/// Run the campaign on a local rayon pool; the lines in case order and the aggregate.
pub fn run(opts: &CampaignOptions) -> Result<(Vec<CaseLine>, Aggregate), HarnessError> {
    run_range(opts, 0)
}

/// Run cases `first_case .. first_case + opts.cases` of the campaign with seed
/// `opts.seed` (a shard of a larger campaign: each case keeps its own seed, so the
/// shards' lines in order are the whole campaign's); the aggregate is over the shard.
pub fn run_range(
    opts: &CampaignOptions,
    first_case: u64,
) -> Result<(Vec<CaseLine>, Aggregate), HarnessError> {
    run_range_tuned(opts, first_case, None)
}

/// [`run_range`] with the ERG tuning `erg` in every case (see [`generate_tuned`]): a
/// validation campaign of a tuning (the Python package's `tune`).
pub fn run_range_tuned(
    opts: &CampaignOptions,
    first_case: u64,
    erg: Option<&ErgTuning>,
) -> Result<(Vec<CaseLine>, Aggregate), HarnessError> {
    let (lines, threads, wall) = run_cases(opts, first_case, |case| {
        run_case_tuned(opts.seed, case, opts.plant, erg)
    })?;
    let agg = aggregate(&lines, opts, threads, wall);
    Ok((lines, agg))
}

/// The campaign of the governor `kind` (`uav-erg campaign --governor`, ideal plant
/// only): cases drawn with [`tuning_for`]`(kind)`, each flown by [`run_case_governor`];
/// the aggregate carries the cost per step ([`GovernorCost`]).
pub fn run_governor(
    opts: &CampaignOptions,
    kind: GovernorKind,
    cfg: &CompareConfig,
) -> Result<(Vec<CaseLine>, Aggregate), HarnessError> {
    if opts.plant == PlantKind::Rapier {
        return Err(HarnessError::Param(uav_erg::ParamError::Invalid {
            field: "--plant".into(),
            value: opts.plant.name().into(),
            rule: "`campaign --governor` flies the ideal plant (as `compare`) or the quadrotor",
        }));
    }
    cfg.validate()?;
    let (out, threads, wall) = run_cases(opts, 0, |case| {
        run_case_governor_on(opts.seed, case, kind, cfg, opts.plant)
    })?;
    let (lines, costs): (Vec<CaseLine>, Vec<StepCost>) = out.into_iter().unzip();
    let mut agg = aggregate(&lines, opts, threads, wall);
    agg.governor = Some(GovernorCost::of(kind, &costs));
    Ok((lines, agg))
}

/// Cases `first_case .. first_case + opts.cases` through `f` on a rayon pool of
/// `opts.threads`, with the progress bar: the results in case order, the threads, the
/// wall clock \[s\].
fn run_cases<T: Send>(
    opts: &CampaignOptions,
    first_case: u64,
    f: impl Fn(u64) -> Result<T, HarnessError> + Sync,
) -> Result<(Vec<T>, usize, f64), HarnessError> {
    let end = first_case.checked_add(opts.cases).ok_or_else(|| {
        HarnessError::Param(uav_erg::ParamError::Invalid {
            field: "first_case".into(),
            value: format!("{first_case} (+ {} cases)", opts.cases),
            rule: "the last case index must fit in 64 bits",
        })
    })?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|e| {
            HarnessError::Param(uav_erg::ParamError::Invalid {
                field: "--threads".into(),
                value: format!("{} ({e})", opts.threads),
                rule: "a thread pool of that size must start",
            })
        })?;
    let threads = pool.current_num_threads();
    let bar = if opts.progress {
        ProgressBar::new(opts.cases)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} cases ({per_sec}, eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    let start = Instant::now();
    let out: Result<Vec<T>, HarnessError> = pool.install(|| {
        (first_case..end)
            .into_par_iter()
            .map(|case| {
                let l = f(case);
                bar.inc(1);
                l
            })
            .collect()
    });
    let wall = start.elapsed().as_secs_f64();
    bar.finish_and_clear();
    Ok((out?, threads, wall))
}

/// Write `cases.jsonl` and `aggregate.json` into `dir`.
pub fn write(dir: &Path, lines: &[CaseLine], agg: &Aggregate) -> Result<(), HarnessError> {
    std::fs::create_dir_all(dir).map_err(HarnessError::io(dir))?;
    let path = dir.join("cases.jsonl");
    let mut buf = Vec::with_capacity(lines.len() * 600);
    for l in lines {
        serde_json::to_writer(&mut buf, l)?;
        buf.push(b'\n');
    }
    std::fs::File::create(&path)
        .and_then(|mut f| f.write_all(&buf))
        .map_err(HarnessError::io(&path))?;
    let path = dir.join("aggregate.json");
    let text = serde_json::to_string_pretty(agg)? + "\n";
    std::fs::write(&path, text).map_err(HarnessError::io(&path))?;
    Ok(())
}
