//! The Rerun recording of a flight (`uav-erg fly --rerun`, SPEC section 18): one
//! `.rrd` file on the `sim_time` timeline \[s\], written from the same per-sample
//! records (`uav_erg::sim::Sample`) as `trajectory.csv`, so the two cannot disagree.
//!
//! # Entity tree
//! - `world` (static): the view coordinates. Our world frame is NED and the data are
//!   logged in it unchanged; `world` carries `ViewCoordinates::FRD` (X = forward =
//!   north, Y = right = east, Z = down), so the viewer draws "up" as -z.
//! - `world/walls/k` (static, k = 1, 2, ...): each wall as a thin box (0.05 m thick, on
//!   the wall's inadmissible side, so its admissible face is the plane c^T p + d = 0),
//!   spanning the scene in the plane.
//! - `world/spheres/k` (static): each sphere; `world/spheres/k/grown` its radius grown
//!   by the robust margin's bound when the design has one.
//! - `world/start` (static), `world/target` (the reference r, when it changes).
//! - `world/vehicle`: the pose (translation p, rotation q body -> world), every
//!   sample. The body frame is FRD, its axes drawn by `TransformAxes3D` (x red
//!   forward, y green right, z blue down); `world/vehicle/body` the vehicle's bounding
//!   ball; on the quadrotor plant `world/vehicle/rotors/i` (i = 1..4) a rotor disc at its
//!   arm and its thrust k_f w_i^2 as an arrow along -z_body (0.3 m at hover thrust).
//! - `world/w`: the applied reference w, labelled with the active constraint of
//!   Delta_w; `world/w/heading` the applied yaw theta as an arrow.
//! - `world/path`: the flown path up to the current time.
//! - `world/prediction` (trajectory margins only): the predicted closed loop from the
//!   sample's state with (w, theta) held, coloured by its smallest normalized slack
//!   ([`slack_color`]) and labelled with the constraint that has it.
//! - `plots/...`: time series ([`PLOTS`]).
//!
//! # Decimation ([`Decimation`])
//! The pose and `plots/position` (p in f64: the exact copy of trajectory.csv's p_x,
//! p_y, p_z that a reader can compare) are logged at every sample; the other 3-D items
//! and plots every `plots`-th sample, the prediction every `prediction`-th, the path
//! every `path`-th (with a point every `plots`-th sample).

use crate::error::HarnessError;
use crate::flight::Flight;
use crate::quad::params::Rotors;
use nalgebra::{UnitQuaternion, Vector3};
use re_sdk::{RecordingStream, RecordingStreamBuilder};
use re_sdk_types::archetypes as rr;
use re_sdk_types::components::{Color, FillMode};
use std::path::{Path, PathBuf};
use uav_erg::design::Design;
use uav_erg::erg::{trajectory, Active};
use uav_erg::model::yaw_quaternion;
use uav_erg::params::Dsm;
use uav_erg::scenario::Scenario;
use uav_erg::sim::Sample;

/// The timeline: simulated time \[s\].
pub const TIMELINE: &str = "sim_time";

/// The time series under `plots/` and what each holds.
pub const PLOTS: [(&str, &str); 11] = [
    (
        "plots/position",
        "p_x, p_y, p_z [m] (NED, f64, every sample)",
    ),
    ("plots/delta_w", "Delta_w"),
    ("plots/delta_theta", "Delta_theta"),
    (
        "plots/delta_w_components",
        "kappa x slack of each constraint (trajectory margins, at the prediction samples)",
    ),
    ("plots/thrust", "T and T_max [N]"),
    ("plots/torque", "|tau| and tau_max [N m]"),
    ("plots/attitude", "alpha~ and Delta-alpha [deg]"),
    ("plots/distance/wall", "smallest wall distance [m]"),
    ("plots/distance/obstacle", "smallest sphere distance [m]"),
    (
        "plots/active_constraint",
        "the active constraint's code (record.rs)",
    ),
    (
        "plots/rotors",
        "rotor speeds w_1..w_4 and w_max [rad/s] (quadrotor)",
    ),
];

/// Which samples carry what (counts of controller samples).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decimation {
    /// Plots, w, the target, the rotors, the active-constraint label.
    pub plots: usize,
    /// The trajectory margins' prediction strip.
    pub prediction: usize,
    /// The flown path (a strip of every `plots`-th position up to now).
    pub path: usize,
    /// Every how many prediction grid points a strip has a vertex.
    pub prediction_points: usize,
}

impl Default for Decimation {
    /// At erg_step = 1 ms: plots at 100 Hz, a prediction every 10 ms (vertices every
    /// 50 ms of predicted time), the path at 2 Hz.
    fn default() -> Self {
        Decimation {
            plots: 10,
            prediction: 10,
            path: 500,
            prediction_points: 5,
        }
    }
}

/// What was written.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingInfo {
    pub path: PathBuf,
    pub samples: usize,
    pub predictions: usize,
    pub bytes: u64,
}

/// Write the recording of `flight` (flown on `scenario`, with its samples recorded)
/// to `path`.
pub fn write(
    path: &Path,
    scenario: &Scenario,
    flight: &Flight,
    dec: Decimation,
) -> Result<RecordingInfo, HarnessError> {
    let err = |e: &dyn std::fmt::Display| HarnessError::Rerun {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let rec = RecordingStreamBuilder::new("uav-erg")
        .save(path)
        .map_err(|e| err(&e))?;
    let w = Writer::new(&rec, scenario, flight, dec);
    w.world().map_err(|e| err(&e))?;
    let predictions = w.samples().map_err(|e| err(&e))?;
    rec.flush_blocking().map_err(|e| err(&e))?;
    drop(rec);
    let bytes = std::fs::metadata(path)
        .map_err(HarnessError::io(path))?
        .len();
    Ok(RecordingInfo {
        path: path.to_path_buf(),
        samples: flight.samples.len(),
        predictions,
        bytes,
    })
}

type Res<T> = Result<T, re_sdk::RecordingStreamError>;

/// f64 NED -> the viewer's f32 (same axes: see the module doc).
fn v3(p: &Vector3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

fn quat(q: &UnitQuaternion<f64>) -> re_sdk_types::components::RotationQuat {
    let q = q.quaternion();
    re_sdk_types::components::RotationQuat(re_sdk_types::datatypes::Quaternion::from_xyzw([
        q.i as f32, q.j as f32, q.k as f32, q.w as f32,
    ]))
}

fn rgba(r: u8, g: u8, b: u8, a: u8) -> Color {
    Color::from_unmultiplied_rgba(r, g, b, a)
}

/// The colour of a prediction by its smallest normalized slack s (<= 1): red at s <= 0
/// (the held reference is not verified), through yellow at 0.25, to green at s >= 0.5.
pub fn slack_color(s: f64) -> Color {
    let u = (s / 0.5).clamp(0.0, 1.0);
    let (r, g) = if u < 0.5 {
        (255.0, 510.0 * u)
    } else {
        (510.0 * (1.0 - u), 255.0)
    };
    rgba(r as u8, g as u8, 40, 255)
}

/// The smallest normalized slack of a prediction and the constraint that has it: each
/// slack over its limit (thrust / T_max, torque / tau_max, alpha / Delta-alpha, wall and
/// sphere distances / zeta, the terminal fraction as it is).
pub fn smallest_slack(design: &Design, s: &trajectory::Slacks) -> (f64, Active) {
    let p = &design.params;
    let zeta = p.erg.zeta.max(1e-9);
    let mut c = vec![
        (s.thrust / p.limits.t_max, Active::Thrust),
        (s.torque / p.limits.tau_max, Active::Torque),
        (s.alpha / p.limits.dalpha, Active::Attitude),
        (s.terminal, Active::Terminal),
    ];
    if !p.walls.is_empty() {
        c.push((s.wall.0 / zeta, Active::Wall(s.wall.1)));
    }
    if !p.spheres.is_empty() {
        c.push((s.sphere.0 / zeta, Active::Sphere(s.sphere.1)));
    }
    c.into_iter()
        .fold((f64::INFINITY, Active::Attitude), |a, b| {
            if b.0 < a.0 {
                b
            } else {
                a
            }
        })
}

/// The constraint's name (1-based, as the entity paths).
pub fn active_name(a: Active) -> String {
    match a {
        Active::Attitude => "attitude".into(),
        Active::Torque => "torque".into(),
        Active::Thrust => "thrust".into(),
        Active::Terminal => "terminal".into(),
        Active::Wall(i) => format!("wall {}", i + 1),
        Active::Sphere(j) => format!("sphere {}", j + 1),
    }
}

/// The scene's centre and half extent (start, references, spheres, the flown path).
fn scene_bounds(scenario: &Scenario, samples: &[Sample]) -> (Vector3<f64>, f64) {
    let mut lo = Vector3::from(scenario.initial.p);
    let mut hi = lo;
    let mut add = |p: Vector3<f64>, r: f64| {
        lo = lo.inf(&(p - Vector3::repeat(r)));
        hi = hi.sup(&(p + Vector3::repeat(r)));
    };
    for r in &scenario.references {
        add(Vector3::from(r.r), 0.0);
    }
    let (_, spheres) = scenario.geometry();
    for s in &spheres {
        add(s.center, s.radius);
    }
    for s in samples.iter().step_by(100) {
        add(s.x.p, 0.0);
    }
    ((lo + hi) * 0.5, 0.5 * (hi - lo).norm() + 5.0)
}

/// The per-flight state of the writer.
struct Writer<'a> {
    rec: &'a RecordingStream,
    scenario: &'a Scenario,
    flight: &'a Flight,
    dec: Decimation,
    rotors: Option<Rotors>,
}

impl<'a> Writer<'a> {
    fn new(
        rec: &'a RecordingStream,
        scenario: &'a Scenario,
        flight: &'a Flight,
        dec: Decimation,
    ) -> Self {
        let rotors = flight
            .rotors
            .as_ref()
            .and_then(|_| Rotors::from_spec(&scenario.rotors_flown()).ok());
        let one = |n: usize| n.max(1);
        Writer {
            rec,
            scenario,
            flight,
            dec: Decimation {
                plots: one(dec.plots),
                prediction: one(dec.prediction),
                path: one(dec.path),
                prediction_points: one(dec.prediction_points),
            },
            rotors,
        }
    }

    /// The static part: frames, walls, spheres, start, vehicle shape, rotor discs,
    /// series names.
    fn world(&self) -> Res<()> {
        let rec = self.rec;
        rec.log_static("world", &rr::ViewCoordinates::FRD())?;
        self.walls()?;
        self.spheres()?;
        rec.log_static(
            "world/start",
            &rr::Points3D::new([v3(&Vector3::from(self.scenario.initial.p))])
                .with_radii([0.4])
                .with_colors([rgba(60, 120, 255, 255)])
                .with_labels(["start"]),
        )?;
        rec.log_static("world/vehicle", &rr::TransformAxes3D::new(1.0))?;
        let radius = self.scenario.vehicle.shape.bounding_radius() as f32;
        rec.log_static(
            "world/vehicle/body",
            &rr::Ellipsoids3D::from_radii([radius])
                .with_colors([rgba(230, 230, 230, 120)])
                .with_fill_mode(FillMode::MajorWireframe),
        )?;
        if let Some(r) = &self.rotors {
            for (i, arm) in r.r.iter().enumerate() {
                let disc = rr::Ellipsoids3D::from_centers_and_half_sizes(
                    [v3(arm)],
                    [[0.12f32, 0.12, 0.005]],
                )
                .with_colors([rgba(40, 40, 40, 200)])
                .with_fill_mode(FillMode::Solid);
                rec.log_static(format!("world/vehicle/rotors/{}", i + 1), &disc)?;
            }
        }
        self.series_names()
    }

    fn walls(&self) -> Res<()> {
        const THICK: f64 = 0.05;
        let (centre, half) = scene_bounds(self.scenario, &self.flight.samples);
        let (walls, _) = self.scenario.geometry();
        for (k, wall) in walls.iter().enumerate() {
            let n = wall.c.normalize();
            // the foot of the scene centre on the plane, moved half the thickness out
            let foot = centre - (n.dot(&centre) + wall.d / wall.c.norm()) * n;
            let q = UnitQuaternion::rotation_between(&Vector3::x(), &n).unwrap_or_else(|| {
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
            });
            let b = rr::Boxes3D::from_centers_and_half_sizes(
                [v3(&(foot - 0.5 * THICK * n))],
                [[0.5 * THICK as f32, half as f32, half as f32]],
            )
            .with_quaternions([quat(&q)])
            .with_colors([rgba(200, 120, 60, 90)])
            .with_fill_mode(FillMode::Solid)
            .with_labels([format!("wall {}", k + 1)]);
            self.rec.log_static(format!("world/walls/{}", k + 1), &b)?;
        }
        Ok(())
    }

    fn spheres(&self) -> Res<()> {
        let (_, spheres) = self.scenario.geometry();
        let grow = self.flight.design.robust.map(|r| r.bound);
        for (k, s) in spheres.iter().enumerate() {
            let path = format!("world/spheres/{}", k + 1);
            let e = rr::Ellipsoids3D::from_centers_and_radii([v3(&s.center)], [s.radius as f32])
                .with_colors([rgba(220, 60, 60, 110)])
                .with_fill_mode(FillMode::Solid)
                .with_labels([format!("sphere {}", k + 1)]);
            self.rec.log_static(path.as_str(), &e)?;
            if let Some(b) = grow.filter(|b| *b > 0.0) {
                let g = rr::Ellipsoids3D::from_centers_and_radii(
                    [v3(&s.center)],
                    [(s.radius + b) as f32],
                )
                .with_colors([rgba(220, 60, 60, 40)])
                .with_fill_mode(FillMode::MajorWireframe);
                self.rec.log_static(format!("{path}/grown"), &g)?;
            }
        }
        Ok(())
    }

    /// The names of the multi-series plots.
    fn series_names(&self) -> Res<()> {
        let names = |n: &[&str]| rr::SeriesLines::new().with_names(n.iter().copied());
        let rec = self.rec;
        rec.log_static("plots/position", &names(&["p_x", "p_y", "p_z"]))?;
        rec.log_static("plots/thrust", &names(&["T", "T_max"]))?;
        rec.log_static("plots/torque", &names(&["|tau|", "tau_max"]))?;
        rec.log_static("plots/attitude", &names(&["alpha~", "Delta-alpha"]))?;
        rec.log_static(
            "plots/delta_w_components",
            &names(&["attitude", "torque", "thrust", "terminal", "wall", "sphere"]),
        )?;
        if self.rotors.is_some() {
            rec.log_static(
                "plots/rotors",
                &names(&["w_1", "w_2", "w_3", "w_4", "w_max"]),
            )?;
        }
        Ok(())
    }

    /// Every sample; returns the number of predictions drawn.
    fn samples(&self) -> Res<usize> {
        let trajectory = self.flight.design.params.erg.dsm == Dsm::Trajectory;
        let mut path: Vec<[f32; 3]> = Vec::new();
        let mut last_r = None;
        let mut predictions = 0;
        let n = self.flight.samples.len();
        for (i, s) in self.flight.samples.iter().enumerate() {
            self.rec.set_duration_secs(TIMELINE, s.t);
            self.pose(s)?;
            let last = i + 1 == n;
            if i % self.dec.plots == 0 || last {
                path.push(v3(&s.x.p));
                self.reference(s, &mut last_r)?;
                self.plots(s)?;
                self.rotor_arrows(i)?;
            }
            if (i % self.dec.path == 0 || last) && !path.is_empty() {
                let mut strip = path.clone();
                strip.push(v3(&s.x.p));
                self.rec.log(
                    "world/path",
                    &rr::LineStrips3D::new([strip])
                        .with_radii([0.06])
                        .with_colors([rgba(80, 160, 255, 255)]),
                )?;
            }
            if trajectory && i % self.dec.prediction == 0 {
                self.prediction(s)?;
                predictions += 1;
            }
        }
        Ok(predictions)
    }

    /// The vehicle pose and the exact position series.
    fn pose(&self, s: &Sample) -> Res<()> {
        self.rec.log(
            "world/vehicle",
            &rr::Transform3D::from_translation(v3(&s.x.p)).with_quaternion(quat(&s.x.q)),
        )?;
        self.rec.log(
            "plots/position",
            &rr::Scalars::new([s.x.p.x, s.x.p.y, s.x.p.z]),
        )
    }

    /// w with the active constraint, its heading, and the target when it changed.
    fn reference(&self, s: &Sample, last_r: &mut Option<[f64; 3]>) -> Res<()> {
        let o = &s.out;
        let label = format!("w: {} (Delta_w {:.3})", active_name(o.active), o.delta_w);
        self.rec.log(
            "world/w",
            &rr::Points3D::new([v3(&o.w)])
                .with_radii([0.35])
                .with_colors([rgba(40, 200, 90, 255)])
                .with_labels([label]),
        )?;
        let heading = Vector3::new(o.theta.cos(), o.theta.sin(), 0.0) * 2.0;
        self.rec.log(
            "world/w/heading",
            &rr::Arrows3D::from_vectors([v3(&heading)])
                .with_origins([v3(&o.w)])
                .with_colors([rgba(40, 200, 90, 255)]),
        )?;
        let r = [s.reference.r.x, s.reference.r.y, s.reference.r.z];
        if *last_r != Some(r) {
            *last_r = Some(r);
            self.rec.log(
                "world/target",
                &rr::Points3D::new([v3(&s.reference.r)])
                    .with_radii([0.5])
                    .with_colors([rgba(255, 200, 0, 255)])
                    .with_labels(["target r"]),
            )?;
        }
        Ok(())
    }

    fn plots(&self, s: &Sample) -> Res<()> {
        let o = &s.out;
        let lim = &self.flight.design.params.limits;
        let rec = self.rec;
        rec.log("plots/delta_w", &rr::Scalars::single(o.delta_w))?;
        rec.log("plots/delta_theta", &rr::Scalars::single(o.delta_theta))?;
        rec.log("plots/thrust", &rr::Scalars::new([o.thrust, lim.t_max]))?;
        rec.log(
            "plots/torque",
            &rr::Scalars::new([o.torque.norm(), lim.tau_max]),
        )?;
        rec.log(
            "plots/attitude",
            &rr::Scalars::new([o.alpha_err.to_degrees(), lim.dalpha.to_degrees()]),
        )?;
        if s.wall_dist_min.is_finite() {
            rec.log("plots/distance/wall", &rr::Scalars::single(s.wall_dist_min))?;
        }
        if s.obstacle_dist_min.is_finite() {
            rec.log(
                "plots/distance/obstacle",
                &rr::Scalars::single(s.obstacle_dist_min),
            )?;
        }
        rec.log(
            "plots/active_constraint",
            &rr::Scalars::single(f64::from(o.active.code())),
        )
    }

    /// The rotors' thrust arrows and speeds at sample i (quadrotor plant only; the
    /// rotor log has one entry per sample but the last).
    fn rotor_arrows(&self, i: usize) -> Res<()> {
        let (Some(rotors), Some(rf)) = (&self.rotors, &self.flight.rotors) else {
            return Ok(());
        };
        let Some(rs) = rf.samples.get(i) else {
            return Ok(());
        };
        let veh = &self.flight.design.params.vehicle;
        let hover = (veh.m * veh.g / 4.0).max(1e-9);
        for (k, (arm, w)) in rotors.r.iter().zip(rs.w).enumerate() {
            let f = rotors.k_f * w * w;
            let v = Vector3::new(0.0, 0.0, -0.3 * f / hover);
            self.rec.log(
                format!("world/vehicle/rotors/{}", k + 1),
                &rr::Arrows3D::from_vectors([v3(&v)])
                    .with_origins([v3(arm)])
                    .with_colors([rgba(255, 140, 0, 255)]),
            )?;
        }
        let mut speeds = rs.w.to_vec();
        speeds.push(rf.w_max);
        self.rec.log("plots/rotors", &rr::Scalars::new(speeds))
    }

    /// The predicted closed loop from sample s, its colour and label, and the margin
    /// components.
    fn prediction(&self, s: &Sample) -> Res<()> {
        let d = &self.flight.design;
        let q_theta = yaw_quaternion(s.out.theta);
        let every = self.dec.prediction_points;
        let mut strip = Vec::new();
        let (_, end) =
            trajectory::predict(d, &s.x, &s.out.w, &q_theta, &s.out.cascade, |k, x, _| {
                if k % every == 0 {
                    strip.push(v3(&x.p));
                }
                false
            });
        strip.push(v3(&end.p));
        let sl = trajectory::slacks(d, &s.x, &s.out.w, &q_theta, &s.out.cascade);
        let (smallest, which) = smallest_slack(d, &sl);
        self.rec.log(
            "world/prediction",
            &rr::LineStrips3D::new([strip])
                .with_radii([0.05])
                .with_colors([slack_color(smallest)])
                .with_labels([format!("{}: {smallest:.2}", active_name(which))]),
        )?;
        let e = &d.params.erg;
        let inf = f64::INFINITY;
        let comp = [
            e.kappa_w * sl.alpha,
            e.kappa_tau * sl.torque,
            e.kappa_t * sl.thrust,
            e.kappa_terminal * sl.terminal,
            if d.params.walls.is_empty() {
                inf
            } else {
                e.kappa_wall * sl.wall.0
            },
            if d.params.spheres.is_empty() {
                inf
            } else {
                e.kappa_obs * sl.sphere.0
            },
        ];
        // the viewer draws no infinity: an absent constraint is NaN (a gap)
        let comp = comp.map(|c| if c.is_finite() { c } else { f64::NAN });
        self.rec
            .log("plots/delta_w_components", &rr::Scalars::new(comp))
    }
}
