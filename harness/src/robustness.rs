//! `uav-erg campaign --plant quadrotor --robustness FILE.toml`: the campaign's random
//! geometries (`campaign::generate`, the same cases for every class, [`generate_case`]) flown under each
//! disturbance class of FILE, with and without the robust margin.
//!
//! FILE: `robust_margin` (the erg.disturbance_accel_max of the "with margin" runs
//! [m/s^2]), `observer_bandwidth` (erg.observer_bandwidth of every run, 0 = off), and
//! `[[class]]` entries with a `name` and any of `tau_m` (the motors' time constant \[s\]),
//! `wind`, `sensing`, `mismatch`, `faults` (the scenario sections), `gains` (the
//! controller's kp, kd, hp, hd for the class: inner-loop gains chosen for its motors or
//! sensing, as a user would; the design is redone with them), `tolerance_m` and
//! `tolerance_yaw_deg` (the "reached" tolerances, the scenario keys: for classes whose
//! gusts move the vehicle by more than the campaign's 0.1 m, or whose wind leaves a yaw
//! offset above its 1 deg, the inner loop having no integral action). Per case the mean
//! wind is turned to a random heading and the noise and turbulence seeds are the case's,
//! so a class sees varied but reproducible conditions. Every number in
//! `robustness.json` is a pure function of (FILE, seed, cases).
//!
//! [`run_range`] flies one class's range of cases (a shard, e.g. a Ray task of
//! `python -m uav_erg.distributed robustness`) and [`merge`] puts shards together into
//! the report [`run`] writes.
//!
//! A case whose tightened constraints (the robust margin grows spheres and moves walls)
//! no longer meet the campaign's assumptions (eq. 56 at the start, Theorem 2's
//! non-overlap) is not flown with the margin and is counted in `margin_inadmissible`.
//! A geometry that a class's design refuses without the margin (a class's gains
//! tighten the constraints more than the paper's) is drawn again for every class, from
//! the case's own stream as the campaign draws again ([`generate_case`]); the report
//! counts those draws (`redrawn_geometries`).

use crate::campaign::case_seed;
use crate::disturbance;
use crate::figures::{self, MarginBars, MarginRow};
use crate::plant::{AnyPlant, PlantKind};
use crate::HarnessError;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::OnceLock;
use std::time::Instant;
use uav_erg::design::Design;
use uav_erg::disturbance::{FaultSpec, MismatchSpec, SensingSpec, WindSpec};
use uav_erg::erg::Governor;
use uav_erg::fault_tolerance::FaultToleranceSpec;
use uav_erg::params::{Gains, Limits};
use uav_erg::rng::SplitMix64;
use uav_erg::scenario::Scenario;
use uav_erg::sim::{self, BallGeometry, Summary};
use uav_erg::ParamError;

/// The robustness file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobustnessFile {
    /// d_max of the runs with the robust margin [m/s^2].
    pub robust_margin: f64,
    /// Disturbance observer bandwidth of every run [rad/s] (0: off).
    #[serde(default)]
    pub observer_bandwidth: f64,
    #[serde(rename = "class")]
    pub classes: Vec<Class>,
}

/// One disturbance class.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Class {
    pub name: String,
    /// Motor time constant \[s\] (default: the scenario's `[rotors]`).
    #[serde(default)]
    pub tau_m: Option<f64>,
    #[serde(default)]
    pub wind: Option<WindSpec>,
    #[serde(default)]
    pub sensing: Option<SensingSpec>,
    #[serde(default)]
    pub mismatch: Option<MismatchSpec>,
    #[serde(default)]
    pub faults: Vec<FaultSpec>,
    /// The controller's gains for this class (default: the campaign's, the paper's).
    #[serde(default)]
    pub gains: Option<Gains>,
    /// The "reached" position and speed tolerance \[m, m/s\] (default: the campaign's).
    #[serde(default)]
    pub tolerance_m: Option<f64>,
    /// The "reached" yaw tolerance \[deg\] (default: the campaign's).
    #[serde(default)]
    pub tolerance_yaw_deg: Option<f64>,
    /// Every fault's time drawn per case, uniformly in [t0, t1] \[s\] (one draw per case).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fault_time_s: Option<[f64; 2]>,
    /// The controller's `[fault_tolerance]` (default: off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fault_tolerance: Option<FaultToleranceSpec>,
}

impl RobustnessFile {
    pub fn from_file(path: &Path) -> Result<RobustnessFile, HarnessError> {
        let text = std::fs::read_to_string(path).map_err(HarnessError::io(path))?;
        RobustnessFile::from_toml(&text, &path.display().to_string())
    }

    /// Parse and check the text of a robustness file (`origin` names it in errors).
    pub fn from_toml(text: &str, origin: &str) -> Result<RobustnessFile, HarnessError> {
        let f: RobustnessFile = toml::from_str(text).map_err(|e| {
            ParamError::Scenario(format!(
                "{origin}: {}",
                uav_erg::scenario::one_line(text, &e)
            ))
        })?;
        f.check()?;
        Ok(f)
    }

    fn check(&self) -> Result<(), HarnessError> {
        let bad = |field: String, value: String, rule: &'static str| {
            Err(HarnessError::Param(ParamError::Invalid {
                field,
                value,
                rule,
            }))
        };
        if !(self.robust_margin.is_finite() && self.robust_margin > 0.0) {
            return bad(
                "robust_margin".into(),
                self.robust_margin.to_string(),
                "must be finite and > 0 [m/s^2]",
            );
        }
        if self.classes.is_empty() {
            return bad(
                "class".into(),
                "0".into(),
                "at least one [[class]] is needed",
            );
        }
        for (i, c) in self.classes.iter().enumerate() {
            // an error of the class's scenario, named as the class's field
            let in_class = |e: ParamError| match e {
                ParamError::Invalid { field, value, rule } => ParamError::Invalid {
                    field: format!("class[{i}] ({}).{field}", c.name),
                    value,
                    rule,
                },
                e => e,
            };
            let s = apply(&Scenario::paper(), c, 0.0, 1);
            for (field, x, rule) in [
                ("tau_m", c.tau_m, "must be finite and > 0 [s]"),
                ("tolerance_m", c.tolerance_m, "must be finite and > 0 [m]"),
                (
                    "tolerance_yaw_deg",
                    c.tolerance_yaw_deg,
                    "must be finite and > 0 [deg]",
                ),
            ] {
                if let Some(t) = x.filter(|t| !(t.is_finite() && *t > 0.0)) {
                    return Err(in_class(ParamError::Invalid {
                        field: field.into(),
                        value: t.to_string(),
                        rule,
                    })
                    .into());
                }
            }
            if c.gains.is_some() {
                s.params().validated().map_err(in_class)?;
            }
            if let Some([t0, t1]) = c.fault_time_s {
                if !(t0.is_finite() && t1.is_finite() && 0.0 <= t0 && t0 <= t1) {
                    return Err(in_class(ParamError::Invalid {
                        field: "fault_time_s".into(),
                        value: format!("[{t0}, {t1}]"),
                        rule: "must be [t0, t1] with 0 <= t0 <= t1 [s]",
                    })
                    .into());
                }
            }
            s.fault_tolerance.validate().map_err(in_class)?;
            uav_erg::disturbance::validate(&s.wind, &s.sensing, &s.mismatch, &s.faults)
                .map_err(in_class)?;
        }
        Ok(())
    }
}

/// The scenario with the class's conditions; the mean wind turned by `heading` \[rad\]
/// about z; `seed` for the noise and the turbulence.
pub fn apply(s: &Scenario, c: &Class, heading: f64, seed: u64) -> Scenario {
    let mut s = s.clone();
    if let Some(tau) = c.tau_m {
        let mut r = s.rotors_flown();
        r.tau_m = tau;
        s.rotors = Some(r);
    }
    s.wind = c.wind.map(|mut w| {
        let (sn, cs) = heading.sin_cos();
        let m = w.mean;
        w.mean = [cs * m[0] - sn * m[1], sn * m[0] + cs * m[1], m[2]];
        w.seed = seed;
        w
    });
    s.sensing = c.sensing.map_or(SensingSpec::default(), |mut x| {
        x.seed = seed ^ 0x5EED;
        x
    });
    s.mismatch = c.mismatch.unwrap_or_default();
    s.faults = c.faults.clone();
    if let Some([t0, t1]) = c.fault_time_s {
        let t = SplitMix64::new(seed ^ 0xFA_0175).range(t0, t1);
        for f in &mut s.faults {
            f.t = t;
        }
    }
    s.fault_tolerance = c.fault_tolerance.unwrap_or_default();
    if let Some(g) = c.gains {
        s.gains = g;
    }
    if let Some(t) = c.tolerance_m {
        s.tolerance_m = t;
    }
    if let Some(t) = c.tolerance_yaw_deg {
        s.tolerance_yaw_deg = t;
    }
    s
}

/// One flight's figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Run {
    pub reached: bool,
    pub time_to_goal_s: Option<f64>,
    /// +inf (no wall, no sphere) is null in JSON.
    #[serde(with = "inf_as_null")]
    pub min_wall_distance_m: f64,
    #[serde(with = "inf_as_null")]
    pub min_obstacle_distance_m: f64,
    pub violations: sim::Violations,
    pub rotor_saturated_samples: u64,
    /// Time from the first fault to its detection (or report) \[s\] (None: no fault or
    /// not detected; fault-tolerant classes only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detection_delay_s: Option<f64>,
    /// A detection before any fault or of a rotor without a fault.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub false_detection: bool,
    /// The yaw reference was limited to the degraded rotors' authority in some sample,
    /// and the yaw turned the long way round (`fault_tolerant::Tolerant`'s `limit_yaw`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub yaw_limited: bool,
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub yaw_detour: bool,
}

/// Fly scenario `s` (already with the class applied) with `design` on `plant`.
fn fly_case(s: &Scenario, design: &Design, plant: PlantKind) -> Result<Run, HarnessError> {
    disturbance::check_plant(s, plant)?;
    let ps = disturbance::mismatch::plant_scenario(s);
    let mut p = AnyPlant::new(plant, &ps)?;
    if let AnyPlant::Quadrotor(q) = &mut p {
        disturbance::mismatch::keep_nominal_mixer(q, s)?;
    }
    let mut geo = BallGeometry::for_scenario(s);
    let mut detection = (None, false);
    let mut yaw = (false, false);
    let (sum, p): (Summary, AnyPlant) = if !s.fault_tolerance.is_off() {
        if plant != PlantKind::Quadrotor {
            return Err(HarnessError::Plant {
                plant: plant.name(),
                reason: "[fault_tolerance] needs --plant quadrotor".into(),
            });
        }
        let grid = if s.fault_tolerance.adaptive_limits {
            let params = untold(s);
            let alloc = crate::fault_tolerant::controller_allocator(s)?;
            Some(crate::fault_tolerant::LimitGrid::new(
                &alloc,
                &params,
                |p| {
                    let base =
                        base_design_with(&p.gains, p.erg.disturbance_accel_max, Some(p.limits))
                            .ok_or_else(|| HarnessError::Plant {
                                plant: "quadrotor",
                                reason: format!("no design at the limits {:?}", p.limits),
                            })?;
                    Ok(base.with_constraints(p)?)
                },
            ))
        } else {
            None
        };
        let (sum, p, rep) = crate::fault_tolerant::fly_tolerant(
            s,
            design,
            p,
            &mut geo,
            grid.as_ref(),
            plant.name(),
            |_| {},
        )?;
        detection = detection_of(s, &rep);
        yaw = (rep.yaw_limited_samples > 0, rep.yaw_detours > 0);
        (sum, p)
    } else if disturbance::is_nominal(s) {
        let sum = sim::fly(s, design, &mut p, &mut geo, true, plant.name(), |_| {})?;
        (sum, p)
    } else {
        disturbance::fly_disturbed(s, design, p, &mut geo, true, plant.name(), |_| {})?
    };
    let rotor_saturated_samples = match &p {
        AnyPlant::Quadrotor(q) => q.stats().saturated_samples,
        _ => 0,
    };
    Ok(Run {
        reached: sum.reached,
        time_to_goal_s: sum.time_to_goal_s,
        min_wall_distance_m: sum.min_wall_distance_m,
        min_obstacle_distance_m: sum.min_obstacle_distance_m,
        violations: sum.violations,
        rotor_saturated_samples,
        detection_delay_s: detection.0,
        false_detection: detection.1,
        yaw_limited: yaw.0,
        yaw_detour: yaw.1,
    })
}

/// (time from the first fault to its detection, whether something was detected that is
/// not a fault: before any fault, or a rotor without one).
fn detection_of(s: &Scenario, rep: &crate::fault_tolerant::ToleranceReport) -> (Option<f64>, bool) {
    let faults = crate::disturbance::fault::Faults(s.faults.clone());
    let first = faults.first_time();
    let mut false_detection = false;
    for (i, d) in rep.detected_s.iter().enumerate() {
        if let Some(t) = d {
            let own = s
                .faults
                .iter()
                .filter(|f| f.rotor == i + 1)
                .map(|f| f.t)
                .reduce(f64::min);
            false_detection |= own.is_none_or(|t_f| *t < t_f);
        }
    }
    let delay = match (first, rep.fault_detected_s) {
        (Some(t_f), Some(t)) if t >= t_f => Some(t - t_f),
        _ => None,
    };
    (delay, false_detection)
}

/// The case's parameters with the design told of no sensing noise: the campaign measures
/// what the classes' disturbances do to the designs of the paper's vehicle where no
/// certificate covers them (README "Robustness campaign"); a scenario flown with
/// `uav-erg fly` declares its `[sensing]` noise to its design (`uav_erg::design::noise`).
fn untold(s: &Scenario) -> uav_erg::params::Params {
    let mut p = s.params();
    p.noise = Default::default();
    p
}

/// The design with the robust margin for the case's geometry (None: the tightened
/// constraints are not admissible for this case).
fn margin_design(s: &Scenario, d_max: f64, bw: f64) -> Option<Design> {
    let mut p = untold(s);
    p.erg.disturbance_accel_max = d_max;
    p.erg.observer_bandwidth = bw;
    let base = base_design(&p.gains, d_max)?;
    let d = base.with_constraints(&p).ok()?;
    Governor::new(&d, &s.initial_state(), None).ok()?;
    Some(d)
}

/// The paper vehicle's design with `gains` and the robust margin d_max (0: none), once
/// per process, gains and d_max (the offline steps are the slow part; each case then
/// only swaps its walls and spheres in, `Design::with_constraints`).
fn base_design(gains: &Gains, d_max: f64) -> Option<Design> {
    base_design_with(gains, d_max, None)
}

/// [`base_design`] with the limits replaced (None: the paper's).
fn base_design_with(gains: &Gains, d_max: f64, limits: Option<Limits>) -> Option<Design> {
    type Key = [u64; 8];
    static CACHE: OnceLock<std::sync::Mutex<Vec<(Key, Design)>>> = OnceLock::new();
    let l = limits.map_or([f64::NAN; 3], |l| [l.t_max, l.tau_max, l.dalpha]);
    let key = [
        gains.kp, gains.kd, gains.hp, gains.hd, d_max, l[0], l[1], l[2],
    ]
    .map(f64::to_bits);
    let cache = CACHE.get_or_init(Default::default);
    if let Some((_, d)) = cache.lock().ok()?.iter().find(|(k, _)| *k == key) {
        return Some(d.clone());
    }
    let mut p = Scenario::paper().params();
    p.gains = *gains;
    p.erg.disturbance_accel_max = d_max;
    if let Some(l) = limits {
        p.limits = l;
    }
    let d = Design::new(&p).ok()?;
    cache.lock().ok()?.push((key, d.clone()));
    Some(d)
}

/// An f64 that may be +inf (a distance with nothing to measure) as a JSON number or null.
mod inf_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        if x.is_finite() {
            s.serialize_some(x)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }
}

/// One case of one class, without and with the robust margin (None: not admissible
/// with it): a line of a shard (`run_range`), JSON that reads back bit for bit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    /// The class's index in the file.
    pub class: usize,
    pub case: u64,
    /// Draws of the case's geometry that a class of the file refused and that were drawn
    /// again ([`generate_case`]; the same for every class; 0, absent in JSON, for most).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub redrawn: u32,
    pub without: Run,
    pub with: Option<Run>,
}

/// The scenario of case `case` of class `c` (index `class_index` in the file) on the
/// case's geometry `s0`: the class applied ([`apply`]) with the case's wind heading and
/// noise seeds, the file's observer bandwidth.
fn class_scenario(
    file: &RobustnessFile,
    c: &Class,
    class_index: usize,
    seed: u64,
    case: u64,
    s0: &Scenario,
) -> Scenario {
    let cs = case_seed(seed, case) ^ (class_index as u64).wrapping_mul(0x9E37_79B9);
    let heading = SplitMix64::new(cs).range(-std::f64::consts::PI, std::f64::consts::PI);
    let mut s = apply(s0, c, heading, cs);
    s.erg.observer_bandwidth = file.observer_bandwidth;
    s
}

/// The design class `c` flies case scenario `s` (from [`class_scenario`] on the
/// geometry `s0`) with, without the margin: `Ok(None)` for the campaign's own `design`
/// (the class keeps the paper's gains and no observer), `Ok(Some(Err))` where the
/// class's design refuses the case's walls and spheres (e.g. Theorem 2's non-overlap
/// with the class's larger position tightening), `Err` where the class has no design
/// at all (its gains: no case could fly it).
#[allow(clippy::type_complexity)]
fn class_design(
    file: &RobustnessFile,
    c: &Class,
    s0: &Scenario,
    s: &Scenario,
    design: &Design,
) -> Result<Option<Result<Design, ParamError>>, HarnessError> {
    if c.gains.is_some_and(|g| g != s0.gains) {
        let base = base_design(&s.gains, 0.0).ok_or_else(|| {
            HarnessError::Param(ParamError::Invalid {
                field: format!("class {:?}.gains", c.name),
                value: format!("{:?}", s.gains),
                rule: "the paper vehicle's design must exist with these gains",
            })
        })?;
        Ok(Some(base.with_constraints(&untold(s))))
    } else if file.observer_bandwidth > 0.0 {
        Ok(Some(design.with_constraints(&untold(s))))
    } else {
        Ok(None)
    }
}

/// Why class `class_index` of `file` refuses `s0` as the geometry of case `case` (`design`:
/// the campaign's design of it): its design without the margin refuses the walls and
/// spheres, or eq. 56 fails at the start with it; None: the class can fly it. An error
/// where the class has no design at all (no index `class_index`, gains without a design).
pub fn class_refusal(
    file: &RobustnessFile,
    class_index: usize,
    seed: u64,
    case: u64,
    s0: &Scenario,
    design: &Design,
) -> Result<Option<ParamError>, HarnessError> {
    let c = class_at(file, class_index)?;
    let s = class_scenario(file, c, class_index, seed, case, s0);
    Ok(match class_design(file, c, s0, &s, design)? {
        None => None, // the campaign's own design: admissible already
        Some(Ok(d)) => Governor::new(&d, &s.initial_state(), None).err(),
        Some(Err(e)) => Some(e),
    })
}

/// Class `class_index` of the file.
fn class_at(file: &RobustnessFile, class_index: usize) -> Result<&Class, HarnessError> {
    file.classes.get(class_index).ok_or_else(|| {
        HarnessError::Param(ParamError::Invalid {
            field: "class".into(),
            value: class_index.to_string(),
            rule: "must be the index of a [[class]] of the file",
        })
    })
}

/// The geometry of case `case`, the same for every class of the file: the campaign's
/// draws from the case's own stream (`campaign::generate`), the first one admissible
/// for the campaign and for every class of `file` (its design without the margin,
/// `class_design`, accepts the walls and spheres, and eq. 56 holds at the start).
/// A draw a class refuses is drawn again, as the campaign draws again a draw it
/// refuses itself: deterministic, and where no class refuses (most cases) the
/// campaign's own case bit for bit. Every class of the file takes part, whichever
/// `--class` runs, so a class's rows are those of the whole file's run. Returns the
/// scenario, the campaign's design of it and the draws the classes refused.
pub fn generate_case(
    file: &RobustnessFile,
    seed: u64,
    case: u64,
) -> Result<(Scenario, Design, u32), HarnessError> {
    let mut last_refusal = None;
    let accept = |s0: &Scenario, design: &Design| {
        for (i, c) in file.classes.iter().enumerate() {
            if let Some(e) = class_refusal(file, i, seed, case, s0, design)? {
                last_refusal = Some(format!("class {:?}: {e}", c.name));
                return Ok(false);
            }
        }
        Ok(true)
    };
    match crate::campaign::generate_accepted(seed, case, None, accept) {
        Ok((s, d, _, redrawn)) => Ok((s, d, redrawn)),
        Err(HarnessError::Param(ParamError::Invalid { field, value, rule })) => {
            Err(HarnessError::Param(ParamError::Invalid {
                field,
                value: match last_refusal {
                    Some(r) => format!("{value}, the last draw refused by {r}"),
                    None => value,
                },
                rule,
            }))
        }
        Err(e) => Err(e),
    }
}

fn is_zero(x: &u32) -> bool {
    *x == 0
}

/// Fly case `case` of class `c` (on [`generate_case`]'s geometry).
pub fn run_case(
    file: &RobustnessFile,
    c: &Class,
    class_index: usize,
    seed: u64,
    case: u64,
    plant: PlantKind,
) -> Result<CaseResult, HarnessError> {
    let (s0, design, redrawn) = generate_case(file, seed, case)?;
    let s = class_scenario(file, c, class_index, seed, case, &s0);
    let design = match class_design(file, c, &s0, &s, &design)? {
        None => design,
        Some(d) => d?,
    };
    let without = fly_case(&s, &design, plant)?;
    let with = match margin_design(&s, file.robust_margin, file.observer_bandwidth) {
        Some(d) => {
            let mut sm = s.clone();
            sm.erg.disturbance_accel_max = file.robust_margin;
            Some(fly_case(&sm, &d, plant)?)
        }
        None => None,
    };
    Ok(CaseResult {
        class: class_index,
        case,
        redrawn,
        without,
        with,
    })
}

/// Per-kind counts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Kinds {
    pub thrust: u64,
    pub torque: u64,
    pub attitude: u64,
    pub wall: u64,
    pub sphere: u64,
}

/// One class, one setting (with or without the margin).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stats {
    pub cases: u64,
    /// Samples violating each constraint, over all cases.
    pub violating_samples: Kinds,
    /// Cases with at least one violating sample of each kind.
    pub violating_cases: Kinds,
    /// Smallest distance to a wall / sphere over the cases (negative: inside) \[m\].
    pub worst_wall_distance_m: Option<f64>,
    pub worst_sphere_distance_m: Option<f64>,
    pub rotor_saturated_samples: u64,
    pub reached_fraction: f64,
    pub time_to_goal_p50_s: Option<f64>,
    pub time_to_goal_p90_s: Option<f64>,
    /// Fault-tolerant classes: cases whose fault was detected (or reported), the time
    /// from the fault to that p50 / p90 \[s\], and cases with a false detection.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detection: Option<Detection>,
}

/// Fault detection over a class's cases.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Detection {
    pub detected_cases: u64,
    pub delay_p50_s: Option<f64>,
    pub delay_p90_s: Option<f64>,
    pub false_detection_cases: u64,
    /// Cases whose yaw reference was limited to the rotors' authority, and those that
    /// turned the long way round.
    pub yaw_limited_cases: u64,
    pub yaw_detour_cases: u64,
}

/// The p-quantile (nearest rank) of sorted values.
fn quantile(sorted: &[f64], f: f64) -> Option<f64> {
    (!sorted.is_empty())
        .then(|| sorted[((f * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1])
}

fn stats<'a>(runs: impl Iterator<Item = &'a Run>, tolerant: bool) -> Stats {
    let (mut vs, mut vc) = (Kinds::default(), Kinds::default());
    let (mut ww, mut ws) = (f64::INFINITY, f64::INFINITY);
    let (mut n, mut reached, mut sat) = (0u64, 0u64, 0u64);
    let mut ttg = Vec::new();
    let (mut delays, mut false_det) = (Vec::new(), 0u64);
    let (mut limited, mut detour) = (0u64, 0u64);
    for r in runs {
        delays.extend(r.detection_delay_s);
        false_det += u64::from(r.false_detection);
        limited += u64::from(r.yaw_limited);
        detour += u64::from(r.yaw_detour);
        n += 1;
        let v = &r.violations;
        for (s, c, x) in [
            (&mut vs.thrust, &mut vc.thrust, v.thrust),
            (&mut vs.torque, &mut vc.torque, v.torque),
            (&mut vs.attitude, &mut vc.attitude, v.attitude),
            (&mut vs.wall, &mut vc.wall, v.wall),
            (&mut vs.sphere, &mut vc.sphere, v.obstacle),
        ] {
            *s += x;
            *c += u64::from(x > 0);
        }
        ww = ww.min(r.min_wall_distance_m);
        ws = ws.min(r.min_obstacle_distance_m);
        sat += r.rotor_saturated_samples;
        reached += u64::from(r.reached);
        if let Some(t) = r.time_to_goal_s {
            ttg.push(t);
        }
    }
    ttg.sort_by(f64::total_cmp);
    delays.sort_by(f64::total_cmp);
    let q = |f: f64| quantile(&ttg, f);
    Stats {
        cases: n,
        violating_samples: vs,
        violating_cases: vc,
        worst_wall_distance_m: ww.is_finite().then_some(ww),
        worst_sphere_distance_m: ws.is_finite().then_some(ws),
        rotor_saturated_samples: sat,
        reached_fraction: reached as f64 / n.max(1) as f64,
        time_to_goal_p50_s: q(0.5),
        time_to_goal_p90_s: q(0.9),
        detection: tolerant.then(|| Detection {
            detected_cases: delays.len() as u64,
            delay_p50_s: quantile(&delays, 0.5),
            delay_p90_s: quantile(&delays, 0.9),
            false_detection_cases: false_det,
            yaw_limited_cases: limited,
            yaw_detour_cases: detour,
        }),
    }
}

/// One class's entry of `robustness.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClassReport {
    pub name: String,
    pub class: Class,
    pub without_margin: Stats,
    pub with_margin: Stats,
    /// Cases not flown with the margin (tightened constraints inadmissible).
    pub margin_inadmissible: u64,
}

/// `robustness.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    pub plant: &'static str,
    pub seed: u64,
    pub cases_per_class: u64,
    pub robust_margin_accel: f64,
    /// The margin b the walls and spheres are tightened by \[m\].
    pub robust_margin_m: f64,
    pub observer_bandwidth: f64,
    /// Draws of the cases' geometries that a class's design refused (Theorem 2's
    /// non-overlap with its tightening, eq. 56 at the start) and that were drawn again
    /// from the case's stream ([`generate_case`]), over all cases: the campaign's own
    /// redraws are not counted (`cases.jsonl`'s `attempts`).
    pub redrawn_geometries: u64,
    pub classes: Vec<ClassReport>,
    pub wall_clock_s: f64,
}

/// A progress bar over `total` flights (hidden unless `progress`).
fn bar(total: u64, progress: bool) -> ProgressBar {
    let bar = if progress {
        ProgressBar::new(total)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} flights x2 ({per_sec}, eta {eta}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar
}

fn pool(threads: usize, plant: PlantKind) -> Result<rayon::ThreadPool, HarnessError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| HarnessError::Plant {
            plant: plant.name(),
            reason: format!("thread pool: {e}"),
        })
}

/// Cases `first_case .. first_case + cases` of class `class_index` (in parallel over the
/// cases on `threads` threads, 0: all cores), in case order: one shard of a campaign
/// that [`merge`] puts together. A case does not depend on the shard it runs in.
#[allow(clippy::too_many_arguments)]
pub fn run_range(
    file: &RobustnessFile,
    class_index: usize,
    first_case: u64,
    cases: u64,
    seed: u64,
    plant: PlantKind,
    threads: usize,
    progress: &ProgressBar,
) -> Result<Vec<CaseResult>, HarnessError> {
    let c = class_at(file, class_index)?;
    pool(threads, plant)?.install(|| {
        (first_case..first_case.saturating_add(cases))
            .into_par_iter()
            .map(|k| {
                let r = run_case(file, c, class_index, seed, k, plant);
                progress.inc(1);
                r
            })
            .collect()
    })
}

/// Run every class on `cases` geometries (in parallel over cases).
pub fn run(
    file: &RobustnessFile,
    cases: u64,
    seed: u64,
    plant: PlantKind,
    threads: usize,
    progress: bool,
) -> Result<Report, HarnessError> {
    let all: Vec<usize> = (0..file.classes.len()).collect();
    run_classes(file, &all, cases, seed, plant, threads, progress)
}

/// The indices of the classes named `names` (each must name one; `campaign --class`).
pub fn class_indices(file: &RobustnessFile, names: &[String]) -> Result<Vec<usize>, HarnessError> {
    let mut out = Vec::new();
    for n in names {
        let i = file
            .classes
            .iter()
            .position(|c| &c.name == n)
            .ok_or_else(|| {
                HarnessError::Param(ParamError::Invalid {
                    field: "--class".into(),
                    value: n.clone(),
                    rule: "must be the name of a [[class]] of the robustness file",
                })
            })?;
        if !out.contains(&i) {
            out.push(i);
        }
    }
    out.sort_unstable();
    Ok(out)
}

/// [`run`] for the classes `classes` (indices into the file, ascending) only: each class
/// keeps its index, so its cases (headings, noise seeds) are those of the whole file's run
/// and its rows equal that run's.
pub fn run_classes(
    file: &RobustnessFile,
    classes: &[usize],
    cases: u64,
    seed: u64,
    plant: PlantKind,
    threads: usize,
    progress: bool,
) -> Result<Report, HarnessError> {
    let bar = bar(cases.saturating_mul(classes.len() as u64), progress);
    let start = Instant::now();
    let mut results = Vec::new();
    for &i in classes {
        bar.set_message(
            file.classes
                .get(i)
                .map(|c| c.name.clone())
                .unwrap_or_default(),
        );
        results.extend(run_range(file, i, 0, cases, seed, plant, threads, &bar)?);
    }
    bar.finish_and_clear();
    merge_classes(
        file,
        classes,
        cases,
        seed,
        plant,
        results,
        start.elapsed().as_secs_f64(),
    )
}

/// The report of shards' results (in any order): sorted by class and case, checked to
/// hold cases `0..cases` of every class exactly once, then folded per class. Equal to
/// [`run`]'s report for the same file, seed and cases, but `wall_clock_s` (given).
pub fn merge(
    file: &RobustnessFile,
    cases: u64,
    seed: u64,
    plant: PlantKind,
    results: Vec<CaseResult>,
    wall_clock_s: f64,
) -> Result<Report, HarnessError> {
    let all: Vec<usize> = (0..file.classes.len()).collect();
    merge_classes(file, &all, cases, seed, plant, results, wall_clock_s)
}

/// [`merge`] of the classes `selected` (indices into the file, ascending) only.
pub fn merge_classes(
    file: &RobustnessFile,
    selected: &[usize],
    cases: u64,
    seed: u64,
    plant: PlantKind,
    mut results: Vec<CaseResult>,
    wall_clock_s: f64,
) -> Result<Report, HarnessError> {
    results.sort_by_key(|r| (r.class, r.case));
    let n = selected.len();
    let incomplete = |value: String| {
        HarnessError::Param(ParamError::Invalid {
            field: "robustness shards".into(),
            value,
            rule: "must hold cases 0..cases of every class exactly once",
        })
    };
    if results.len() as u64 != cases.saturating_mul(n as u64) {
        return Err(incomplete(format!(
            "{} results for {n} classes x {cases} cases",
            results.len()
        )));
    }
    let mut classes = Vec::with_capacity(n);
    let mut redrawn = None;
    for (&i, rs) in selected
        .iter()
        .zip(results.chunks(usize::try_from(cases.max(1)).unwrap_or(usize::MAX)))
    {
        let c = file.classes.get(i).ok_or_else(|| {
            incomplete(format!("class {i} of a file with {}", file.classes.len()))
        })?;
        if let Some((k, r)) = rs
            .iter()
            .enumerate()
            .find(|(k, r)| r.class != i || r.case != *k as u64)
        {
            return Err(incomplete(format!(
                "class {} case {} where class {i} case {k} was expected",
                r.class, r.case
            )));
        }
        // a case's geometry is the same for every class: its redraws counted once
        let r: u64 = rs.iter().map(|r| u64::from(r.redrawn)).sum();
        if *redrawn.get_or_insert(r) != r {
            return Err(incomplete(format!(
                "class {i} redrew {r} geometries where the first class redrew {}",
                redrawn.unwrap_or(0)
            )));
        }
        classes.push(ClassReport {
            name: c.name.clone(),
            class: c.clone(),
            without_margin: stats(rs.iter().map(|r| &r.without), c.fault_tolerance.is_some()),
            with_margin: stats(
                rs.iter().filter_map(|r| r.with.as_ref()),
                c.fault_tolerance.is_some(),
            ),
            margin_inadmissible: rs.iter().filter(|r| r.with.is_none()).count() as u64,
        });
    }
    let b = base_design(&Scenario::paper().gains, file.robust_margin)
        .and_then(|d| d.robust)
        .map_or(f64::NAN, |r| r.bound);
    Ok(Report {
        plant: plant.name(),
        seed,
        cases_per_class: cases,
        robust_margin_accel: file.robust_margin,
        robust_margin_m: b,
        observer_bandwidth: file.observer_bandwidth,
        redrawn_geometries: redrawn.unwrap_or(0),
        classes,
        wall_clock_s,
    })
}

/// Markdown table of the report (README).
pub fn table(r: &Report) -> String {
    let mut s = String::from(
        "| class | margin | cases | violating cases T / tau / att / wall / sphere | worst wall / sphere [m] | rotor-sat. samples | reached | t_goal p50 / p90 [s] |\n|---|---|---|---|---|---|---|---|\n",
    );
    let f = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.2}"));
    for c in &r.classes {
        for (label, st) in [("off", &c.without_margin), ("on", &c.with_margin)] {
            let k = &st.violating_cases;
            s += &format!(
                "| {} | {} | {} | {} / {} / {} / {} / {} | {} / {} | {} | {:.0} % | {} / {} |\n",
                c.name,
                label,
                st.cases,
                k.thrust,
                k.torque,
                k.attitude,
                k.wall,
                k.sphere,
                f(st.worst_wall_distance_m),
                f(st.worst_sphere_distance_m),
                st.rotor_saturated_samples,
                100.0 * st.reached_fraction,
                f(st.time_to_goal_p50_s),
                f(st.time_to_goal_p90_s),
            );
        }
    }
    if r.redrawn_geometries > 0 {
        s += &format!(
            "\nGeometries drawn again because a class's design refused them (Theorem 2's non-overlap or eq. 56 with its tightening; every class flies the redrawn one): {}.\n",
            r.redrawn_geometries
        );
    }
    let tolerant: Vec<_> = r
        .classes
        .iter()
        .filter(|c| c.class.fault_tolerance.is_some())
        .collect();
    if !tolerant.is_empty() {
        s += "\nFault detection (fault-tolerant classes: time from the fault to its detection or report):\n\n| class | margin | cases with a fault detected | detection p50 / p90 [s] | false detections | yaw limited / detour cases |\n|---|---|---|---|---|---|\n";
        for c in tolerant {
            for (label, st) in [("off", &c.without_margin), ("on", &c.with_margin)] {
                if let Some(d) = &st.detection {
                    s += &format!(
                        "| {} | {} | {} of {} | {} / {} | {} | {} / {} |\n",
                        c.name,
                        label,
                        d.detected_cases,
                        st.cases,
                        d.delay_p50_s.map_or("-".to_string(), |v| format!("{v:.3}")),
                        d.delay_p90_s.map_or("-".to_string(), |v| format!("{v:.3}")),
                        d.false_detection_cases,
                        d.yaw_limited_cases,
                        d.yaw_detour_cases
                    );
                }
            }
        }
    }
    s
}

/// Write robustness.json, robustness.md and robustness.png into `dir`.
pub fn write(dir: &Path, r: &Report) -> Result<(), HarnessError> {
    std::fs::create_dir_all(dir).map_err(HarnessError::io(dir))?;
    let p = dir.join("robustness.json");
    std::fs::write(&p, serde_json::to_string_pretty(r)? + "\n").map_err(HarnessError::io(&p))?;
    let p = dir.join("robustness.md");
    std::fs::write(&p, table(r)).map_err(HarnessError::io(&p))?;
    figures::robustness(&dir.join("robustness.png"), &margin_bars(r))
}

/// `robustness.png`'s numbers: per class, the cases that touched a wall or a sphere,
/// the cases with a thrust or attitude-error violation, those over the torque limit
/// and the cases that reached r*, in per cent of the cases flown.
pub fn margin_bars(r: &Report) -> MarginBars {
    type Pick = fn(&Stats) -> f64;
    let series: [(&str, Pick); 4] = [
        ("cases touching a wall or sphere [%]", |s| {
            100.0 * (s.violating_cases.wall.max(s.violating_cases.sphere)) as f64
                / s.cases.max(1) as f64
        }),
        ("cases over T_max or Delta-alpha [%]", |s| {
            100.0 * (s.violating_cases.thrust.max(s.violating_cases.attitude)) as f64
                / s.cases.max(1) as f64
        }),
        ("cases over tau_max [%]", |s| {
            100.0 * s.violating_cases.torque as f64 / s.cases.max(1) as f64
        }),
        ("cases reached [%]", |s| 100.0 * s.reached_fraction),
    ];
    MarginBars {
        plant: r.plant,
        cases_per_class: r.cases_per_class,
        robust_margin_accel: r.robust_margin_accel,
        robust_margin_m: r.robust_margin_m,
        panels: series.map(|(label, _)| label),
        rows: r
            .classes
            .iter()
            .map(|c| MarginRow {
                name: c.name.clone(),
                without_margin: series.map(|(_, pick)| pick(&c.without_margin)),
                with_margin: series.map(|(_, pick)| pick(&c.with_margin)),
            })
            .collect(),
    }
}
