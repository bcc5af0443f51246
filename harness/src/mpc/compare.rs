//! `uav-erg compare`: the ERG against the MPC reference governor on the same scenarios
//! (ideal plant, analytic ball geometry): time to goal, path length, constraint peaks,
//! smallest distances and violations, as a markdown table, JSON, and a PNG top view
//! of both paths per scenario.

use super::{fly_mpc, MpcConfig, MpcError, MpcStats};
use crate::HarnessError;
use plotters::prelude::*;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;
use uav_erg::design::Design;
use uav_erg::model::IdealPlant;
use uav_erg::scenario::Scenario;
use uav_erg::sim::{fly, BallGeometry, Sample, Summary};

/// One governor's flight of one scenario.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub scenario: String,
    pub governor: &'static str,
    pub summary: Summary,
    /// Length of the path flown by p \[m\].
    pub path_length_m: f64,
    /// Wall clock of the flight \[s\] (the MPC's includes its QP solves).
    pub wall_clock_s: f64,
    /// The MPC's solver counters (None for the ERG).
    pub mpc: Option<MpcStats>,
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

/// Path length and the thinned x-y path of the samples.
struct PathAcc {
    last: Option<nalgebra::Vector3<f64>>,
    length: f64,
    xy: Vec<(f64, f64)>,
    k: u64,
}

impl PathAcc {
    fn new() -> Self {
        PathAcc {
            last: None,
            length: 0.0,
            xy: Vec::new(),
            k: 0,
        }
    }

    fn push(&mut self, s: &Sample) {
        if let Some(l) = self.last {
            self.length += (s.x.p - l).norm();
        }
        self.last = Some(s.x.p);
        if self.k % 50 == 0 {
            self.xy.push((s.x.p.x, s.x.p.y));
        }
        self.k += 1;
    }
}

/// Fly `s` with the ERG and with the MPC governor (`cfg`) on the ideal plant.
pub fn compare(s: &Scenario, cfg: MpcConfig) -> Result<[Row; 2], HarnessError> {
    let design = Design::new(&s.params())?;
    let plant = || {
        IdealPlant::new(
            &design.params.vehicle,
            s.initial_state(),
            s.sim.plant_step_s,
        )
    };

    let mut acc = PathAcc::new();
    let t0 = Instant::now();
    let erg = fly(
        s,
        &design,
        &mut plant(),
        &mut BallGeometry::for_scenario(s),
        true,
        "ideal",
        |x| acc.push(x),
    )?;
    let erg_row = Row {
        scenario: s.name.clone(),
        governor: "ERG",
        summary: erg,
        path_length_m: acc.length,
        wall_clock_s: t0.elapsed().as_secs_f64(),
        mpc: None,
        path_xy: acc.xy,
    };

    let mut acc = PathAcc::new();
    let t0 = Instant::now();
    let (mpc, stats) = fly_mpc(
        s,
        &design,
        cfg,
        &mut plant(),
        &mut BallGeometry::for_scenario(s),
        "ideal",
        |x| acc.push(x),
    )?;
    let mpc_row = Row {
        scenario: s.name.clone(),
        governor: "MPC-RG",
        summary: mpc,
        path_length_m: acc.length,
        wall_clock_s: t0.elapsed().as_secs_f64(),
        mpc: Some(stats),
        path_xy: acc.xy,
    };
    Ok([erg_row, mpc_row])
}

fn dist(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2}")
    } else {
        "-".into()
    }
}

/// The markdown table of the rows.
pub fn table(rows: &[Row]) -> String {
    let mut t = String::from(
        "| scenario | governor | time to goal [s] | path [m] | max T [N] | max \\|tau\\| [N m] | max attitude err [deg] | min wall dist [m] | min sphere dist [m] | violations T/tau/wall/sphere/att | wall clock [s] |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let s = &r.summary;
        let v = &s.violations;
        t += &format!(
            "| {} | {} | {} | {:.1} | {:.2} | {:.4} | {:.2} | {} | {} | {}/{}/{}/{}/{} | {:.3} |\n",
            r.scenario,
            r.governor,
            s.time_to_goal_s
                .map_or("not reached".into(), |t| format!("{t:.2}")),
            r.path_length_m,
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
            r.wall_clock_s
        );
    }
    t
}

const ERG_C: RGBColor = RGBColor(31, 119, 180);
const MPC_C: RGBColor = RGBColor(230, 110, 0);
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

fn draw(
    path: &Path,
    scenarios: &[Scenario],
    rows: &[Row],
) -> Result<(), Box<dyn std::error::Error>> {
    static FONT: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *FONT.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
            .is_ok()
    });
    if !ok {
        return Err("the embedded DejaVu Sans font could not be parsed".into());
    }
    let n = scenarios.len().max(1) as u32;
    let side = 560u32;
    let root = BitMapBackend::new(path, (side * n, side + 30)).into_drawing_area();
    root.fill(&WHITE)?;
    let (legend, body) = root.split_vertically(30);
    legend.draw(&Text::new(
        "ERG (blue)  vs  MPC reference governor (orange): top view of p; walls and spheres (grey), start (o), r* (x)",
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
            let c = if row.governor == "ERG" { ERG_C } else { MPC_C };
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
