//! PNG figures of a flight, in the manner of the paper's Figs. 3-5.
//!
//! - `top_view.png`: the x-y plane at the start altitude, seen with x to the right and
//!   y up (the paper's "planar trajectory"): walls (solid line, the forbidden side
//!   shaded), spheres (their section, filled), the configuration-space boundary the
//!   ERG enforces (obstacles grown by the vehicle's bounding radius, dotted) and the
//!   influence regions at distance zeta beyond it (dashed), the vehicle path p and the
//!   applied reference w, the start, the references r and the steady state r*.
//! - `constraints.png`: thrust, torque norm, attitude error and the distance to each
//!   wall and sphere over time, each against its limit (dashed red line).
//! - `tracking.png`: p against w (and r) per axis, and yaw against theta (and phi).
//! - `rotors.png` (quadrotor plant only): the four rotor speeds against [w_min, w_max],
//!   the mixer's speed commands, and the wrench the rotors could not produce
//!   (demanded - achieved: thrust and torque norm).
//!
//! Fonts: plotters' `ab_glyph` backend with DejaVu Sans embedded from the `dejavu`
//! crate, registered once as "sans-serif". No system fonts, fontconfig or freetype are
//! needed, so the figures look the same on any machine (and headless).
//!
//! Time series are thinned for drawing with a min/max envelope per pixel-sized bucket,
//! so a one-sample torque spike still shows.

use crate::collision::ParryGeometry;
use crate::error::HarnessError;
use crate::flight::Flight;
use nalgebra::Vector3;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::RGBColor;
use std::error::Error;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use uav_erg::model::yaw_of;
use uav_erg::params::{Sphere, Wall};
use uav_erg::scenario::Scenario;

type DrawResult<T> = Result<T, Box<dyn Error>>;
type DrawFn = fn(&Path, &Data) -> DrawResult<()>;

const FONT: &str = "sans-serif";
const BLUE_P: RGBColor = RGBColor(31, 119, 180);
const ORANGE_W: RGBColor = RGBColor(230, 110, 0);
const GREY_R: RGBColor = RGBColor(110, 110, 110);
const LIMIT: RGBColor = RGBColor(200, 30, 30);
const OBSTACLE_FILL: RGBColor = RGBColor(200, 200, 200);
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];
/// Points per drawn time series (before the min/max envelope doubles them).
const MAX_BUCKETS: usize = 1500;

/// Register DejaVu Sans as "sans-serif" once per process.
pub(crate) fn fonts() -> Result<(), HarnessError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(HarnessError::Figure {
            path: PathBuf::from("(font)"),
            reason: "the embedded DejaVu Sans font could not be parsed".into(),
        })
    }
}

/// Draw the three figures into `dir`; returns their paths.
pub fn draw_all(
    dir: &Path,
    scenario: &Scenario,
    flight: &Flight,
) -> Result<Vec<PathBuf>, HarnessError> {
    fonts()?;
    let data = Data::new(scenario, flight);
    let figs: [(&str, DrawFn); 3] = [
        ("top_view.png", top_view),
        ("constraints.png", constraints),
        ("tracking.png", tracking),
    ];
    let mut out = Vec::new();
    let quad: Option<(&str, DrawFn)> = flight
        .rotors
        .as_ref()
        .map(|_| ("rotors.png", rotors as DrawFn));
    let tolerant: Option<(&str, DrawFn)> = flight
        .rotors
        .as_ref()
        .and_then(|r| r.tolerance.as_ref())
        .map(|_| ("limits.png", limits as DrawFn));
    for (name, draw) in figs.into_iter().chain(quad).chain(tolerant) {
        let path = dir.join(name);
        draw(&path, &data).map_err(|e| HarnessError::Figure {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        out.push(path);
    }
    Ok(out)
}

/// What the figures need, extracted once from the flight.
struct Data<'a> {
    scenario: &'a Scenario,
    flight: &'a Flight,
    t: Vec<f64>,
    walls: Vec<Wall>,
    spheres: Vec<Sphere>,
    /// The vehicle shape's bounding radius \[m\].
    radius: f64,
    zeta: f64,
    /// Altitude of the top view's section \[m\].
    z0: f64,
}

impl<'a> Data<'a> {
    fn new(scenario: &'a Scenario, flight: &'a Flight) -> Self {
        let (walls, spheres) = scenario.geometry();
        Data {
            scenario,
            flight,
            t: flight.samples.iter().map(|s| s.t).collect(),
            walls,
            spheres,
            radius: scenario.vehicle.shape.bounding_radius(),
            zeta: flight.design.params.erg.zeta,
            z0: scenario.initial.p[2],
        }
    }

    fn series(&self, f: impl Fn(&uav_erg::sim::Sample) -> f64) -> Vec<f64> {
        self.flight.samples.iter().map(f).collect()
    }

    /// A solid line of `y` against the samples' times.
    fn line(&self, label: &str, y: Vec<f64>, color: RGBColor) -> Series {
        Series {
            label: label.into(),
            points: envelope(&self.t, &y),
            color,
            width: 2,
            dash: Dash::Solid,
        }
    }

    fn duration(&self) -> f64 {
        self.t.last().copied().unwrap_or(0.0).max(1e-9)
    }

    fn title(&self, what: &str) -> String {
        format!(
            "{what}: {} on the {} plant{}",
            self.scenario.name,
            self.flight.summary.plant,
            if self.flight.erg { "" } else { ", ERG off" }
        )
    }
}

/// Line styles of a series.
#[derive(Clone, Copy)]
enum Dash {
    Solid,
    Dashed,
    Dotted,
}

struct Series {
    label: String,
    points: Vec<(f64, f64)>,
    color: RGBColor,
    width: u32,
    dash: Dash,
}

/// One panel of a stacked time plot.
struct Panel {
    ylabel: String,
    series: Vec<Series>,
    /// Horizontal limit lines: (value, label).
    limits: Vec<(f64, String)>,
    /// Text shown when there is nothing to plot.
    empty_note: Option<String>,
}

/// Min/max envelope of (t, y) in at most `MAX_BUCKETS` buckets, in time order.
/// Non-finite values are dropped.
fn envelope(t: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    let n = t.len().min(y.len());
    if n <= 2 * MAX_BUCKETS {
        return (0..n)
            .filter(|&i| y[i].is_finite())
            .map(|i| (t[i], y[i]))
            .collect();
    }
    let per = n.div_ceil(MAX_BUCKETS);
    let mut out = Vec::with_capacity(2 * MAX_BUCKETS + 2);
    for start in (0..n).step_by(per) {
        let end = (start + per).min(n);
        let (mut lo, mut hi) = (None::<usize>, None::<usize>);
        for i in start..end {
            if !y[i].is_finite() {
                continue;
            }
            if lo.is_none_or(|k| y[i] < y[k]) {
                lo = Some(i);
            }
            if hi.is_none_or(|k| y[i] > y[k]) {
                hi = Some(i);
            }
        }
        match (lo, hi) {
            (Some(a), Some(b)) if a != b => {
                let (a, b) = (a.min(b), a.max(b));
                out.push((t[a], y[a]));
                out.push((t[b], y[b]));
            }
            (Some(a), _) => out.push((t[a], y[a])),
            _ => {}
        }
    }
    out
}

/// Unwrap an angle sequence \[rad\] into a continuous one, in degrees.
fn unwrap_deg(a: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(a.len());
    let mut offset = 0.0;
    let mut prev: Option<f64> = None;
    for &x in a {
        if let Some(p) = prev {
            let mut d = x + offset - p;
            while d > std::f64::consts::PI {
                offset -= std::f64::consts::TAU;
                d -= std::f64::consts::TAU;
            }
            while d < -std::f64::consts::PI {
                offset += std::f64::consts::TAU;
                d += std::f64::consts::TAU;
            }
        }
        let v = x + offset;
        out.push(v);
        prev = Some(v);
    }
    out.into_iter().map(f64::to_degrees).collect()
}

fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span < 1e-9 {
        let pad = lo.abs().max(1.0) * 0.05;
        (lo - pad, hi + pad)
    } else {
        (lo - 0.06 * span, hi + 0.08 * span)
    }
}

fn style(color: RGBColor, width: u32) -> ShapeStyle {
    ShapeStyle {
        color: color.to_rgba(),
        filled: false,
        stroke_width: width,
    }
}

/// Draw a series on a chart with its legend entry.
fn draw_series<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    s: &Series,
) -> DrawResult<()>
where
    DB::ErrorType: 'static,
{
    let st = style(s.color, s.width);
    let legend_st = st;
    let dash = s.dash;
    let anno = match s.dash {
        Dash::Solid => chart.draw_series(LineSeries::new(s.points.iter().copied(), st))?,
        Dash::Dashed => {
            chart.draw_series(DashedLineSeries::new(s.points.iter().copied(), 9, 6, st))?
        }
        Dash::Dotted => {
            chart.draw_series(DashedLineSeries::new(s.points.iter().copied(), 2, 4, st))?
        }
    };
    if !s.label.is_empty() {
        anno.label(s.label.clone()).legend(move |(x, y)| {
            let pts = vec![(x, y), (x + 24, y)];
            match dash {
                Dash::Solid => DashedPathElement::new(pts, 24, 0, legend_st),
                Dash::Dashed => DashedPathElement::new(pts, 7, 4, legend_st),
                Dash::Dotted => DashedPathElement::new(pts, 2, 3, legend_st),
            }
        });
    }
    Ok(())
}

/// Stacked panels over time, one shared x axis.
fn draw_panels(path: &Path, title: &str, panels: &[Panel], t_end: f64) -> DrawResult<()> {
    let height = 290 * panels.len() as u32 + 60;
    let root = BitMapBackend::new(path, (1100, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, (FONT, 24))?;
    let areas = root.split_evenly((panels.len(), 1));
    for (k, (area, panel)) in areas.iter().zip(panels).enumerate() {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for s in &panel.series {
            for &(_, y) in &s.points {
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
        for (v, _) in &panel.limits {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        let (lo, hi) = padded(lo, hi);
        let last = k + 1 == panels.len();
        let mut chart = ChartBuilder::on(area)
            .margin_left(12)
            .margin_right(24)
            .margin_top(8)
            .x_label_area_size(if last { 48 } else { 28 })
            .y_label_area_size(86)
            .build_cartesian_2d(0.0..t_end, lo..hi)?;
        chart
            .configure_mesh()
            .max_light_lines(0)
            .bold_line_style(RGBColor(225, 225, 225))
            .y_labels(7)
            .x_desc(if last { "time t [s]" } else { "" })
            .y_desc(panel.ylabel.as_str())
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .draw()?;
        for (v, label) in &panel.limits {
            draw_series(
                &mut chart,
                &Series {
                    label: label.clone(),
                    points: vec![(0.0, *v), (t_end, *v)],
                    color: LIMIT,
                    width: 2,
                    dash: Dash::Dashed,
                },
            )?;
        }
        for s in &panel.series {
            draw_series(&mut chart, s)?;
        }
        if let Some(note) = &panel.empty_note {
            chart.draw_series(std::iter::once(Text::new(
                note.clone(),
                (0.03 * t_end, 0.5 * (lo + hi)),
                (FONT, 17).into_font().color(&GREY_R),
            )))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FONT, 15))
            .draw()?;
    }
    root.present()?;
    Ok(())
}

fn constraints(path: &Path, d: &Data) -> DrawResult<()> {
    let lim = &d.flight.design.params.limits;
    let series = |label: &str, y: Vec<f64>, color| d.line(label, y, color);
    // per wall and per sphere, the signed distance of the vehicle's shape (parry, as the
    // summary's minimum)
    let geometry = ParryGeometry::for_scenario(d.scenario);
    let measured: Vec<(Vec<f64>, Vec<f64>)> = d
        .flight
        .samples
        .iter()
        .map(|s| geometry.measure(&s.x))
        .collect();
    let mut dist = Vec::new();
    let mut color = PALETTE.iter().cycle();
    let mut add = |label: String, y: Vec<f64>| {
        let min = y.iter().copied().fold(f64::INFINITY, f64::min);
        dist.push(series(
            &format!("{label}, min {min:.3} m"),
            y,
            *color.next().unwrap_or(&BLUE_P),
        ));
    };
    for i in 0..d.walls.len() {
        add(
            format!("wall {}", i + 1),
            measured.iter().map(|m| m.0[i]).collect(),
        );
    }
    for j in 0..d.spheres.len() {
        add(
            format!("sphere {}", j + 1),
            measured.iter().map(|m| m.1[j]).collect(),
        );
    }
    let panels = [
        Panel {
            ylabel: "thrust T [N]".into(),
            series: vec![series("T", d.series(|s| s.out.thrust), BLUE_P)],
            limits: vec![(lim.t_max, format!("T_max = {} N", lim.t_max))],
            empty_note: None,
        },
        Panel {
            ylabel: "torque |τ| [N m]".into(),
            series: vec![series("|τ|", d.series(|s| s.out.torque.norm()), BLUE_P)],
            limits: vec![(lim.tau_max, format!("τ_max = {} N m", lim.tau_max))],
            empty_note: None,
        },
        Panel {
            ylabel: "attitude error [deg]".into(),
            series: vec![series(
                "α (error angle)",
                d.series(|s| s.out.alpha_err.to_degrees()),
                BLUE_P,
            )],
            limits: vec![(
                lim.dalpha.to_degrees(),
                format!("Δα = {:.1} deg", lim.dalpha.to_degrees()),
            )],
            empty_note: None,
        },
        Panel {
            ylabel: "distance [m]".into(),
            empty_note: dist.is_empty().then(|| "no walls or spheres".to_string()),
            series: dist,
            limits: vec![(0.0, "contact".into())],
        },
    ];
    draw_panels(path, &d.title("Constraints"), &panels, d.duration())
}

fn tracking(path: &Path, d: &Data) -> DrawResult<()> {
    let line = |label: &str, y: Vec<f64>, color, width, dash| Series {
        label: label.into(),
        points: envelope(&d.t, &y),
        color,
        width,
        dash,
    };
    let mut panels = Vec::new();
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        panels.push(Panel {
            ylabel: if k == 2 {
                "z [m] (positive down)".into()
            } else {
                format!("{axis} [m]")
            },
            series: vec![
                line(
                    &format!("r_{axis} (guidance)"),
                    d.series(|s| s.reference.r[k]),
                    GREY_R,
                    2,
                    Dash::Dotted,
                ),
                line(
                    &format!("w_{axis} (applied)"),
                    d.series(|s| s.out.w[k]),
                    ORANGE_W,
                    2,
                    Dash::Dashed,
                ),
                line(
                    &format!("p_{axis}"),
                    d.series(|s| s.x.p[k]),
                    BLUE_P,
                    2,
                    Dash::Solid,
                ),
            ],
            limits: vec![],
            empty_note: None,
        });
    }
    panels.push(Panel {
        ylabel: "yaw [deg]".into(),
        series: vec![
            line(
                "φ (guidance)",
                unwrap_deg(&d.series(|s| s.reference.phi)),
                GREY_R,
                2,
                Dash::Dotted,
            ),
            line(
                "θ (applied)",
                unwrap_deg(&d.series(|s| s.out.theta)),
                ORANGE_W,
                2,
                Dash::Dashed,
            ),
            line(
                "yaw",
                unwrap_deg(&d.series(|s| yaw_of(&s.x.q))),
                BLUE_P,
                2,
                Dash::Solid,
            ),
        ],
        limits: vec![],
        empty_note: None,
    });
    draw_panels(path, &d.title("Tracking"), &panels, d.duration())
}

fn rotors(path: &Path, d: &Data) -> DrawResult<()> {
    let Some(r) = d.flight.rotors.as_ref() else {
        return Ok(());
    };
    let t: Vec<f64> = r.samples.iter().map(|s| s.t).collect();
    let line = |label: String, y: Vec<f64>, color, dash| Series {
        label,
        points: envelope(&t, &y),
        color,
        width: 2,
        dash,
    };
    let names = crate::quad::params::QUAD_X;
    let limits = vec![
        (r.w_max, format!("w_max = {} rad/s", r.w_max)),
        (r.w_min, format!("w_min = {} rad/s", r.w_min)),
    ];
    let speeds = |cmd: bool| {
        (0..4)
            .map(|i| {
                line(
                    format!("{} {}", if cmd { "w_cmd" } else { "w" }, names[i].number),
                    r.samples
                        .iter()
                        .map(|s| if cmd { s.w_cmd[i] } else { s.w[i] })
                        .collect(),
                    PALETTE[i],
                    Dash::Solid,
                )
            })
            .collect::<Vec<_>>()
    };
    let panels = [
        Panel {
            ylabel: "rotor speed w [rad/s]".into(),
            series: speeds(false),
            limits: limits.clone(),
            empty_note: None,
        },
        Panel {
            ylabel: "mixer command w_cmd [rad/s]".into(),
            series: speeds(true),
            limits,
            empty_note: None,
        },
        Panel {
            ylabel: "not produced (demand - achieved)".into(),
            series: vec![
                line(
                    "thrust [N]".into(),
                    r.samples
                        .iter()
                        .map(|s| s.demanded[0] - s.achieved[0])
                        .collect(),
                    BLUE_P,
                    Dash::Solid,
                ),
                line(
                    "|torque| [N m]".into(),
                    r.samples
                        .iter()
                        .map(|s| (s.demanded - s.achieved).fixed_rows::<3>(1).norm())
                        .collect(),
                    ORANGE_W,
                    Dash::Dashed,
                ),
            ],
            limits: vec![],
            empty_note: None,
        },
    ];
    draw_panels(path, &d.title("Rotors"), &panels, d.duration())
}

/// The fault-tolerant controller's limits in force over time (`[fault_tolerance]`, the
/// summary's `limits_in_force`) against the commanded thrust and torque norm, with the
/// fault's detection time.
fn limits(path: &Path, d: &Data) -> DrawResult<()> {
    let Some(rep) = d.flight.rotors.as_ref().and_then(|r| r.tolerance.as_ref()) else {
        return Ok(());
    };
    let t_end = d.duration();
    // a step line through the changes, held to the end
    let steps = |value: fn(&(f64, f64, f64)) -> f64| {
        let mut pts = Vec::new();
        for (k, l) in rep.limits_in_force.iter().enumerate() {
            if k > 0 {
                pts.push((l.0, value(&rep.limits_in_force[k - 1])));
            }
            pts.push((l.0, value(l)));
        }
        if let Some(l) = rep.limits_in_force.last() {
            pts.push((t_end, value(l)));
        }
        pts
    };
    let detected = rep
        .fault_detected_s
        .map_or("no fault detected".to_string(), |t| {
            format!("fault detected at {t:.3} s")
        });
    let line = |label: &str, y: Vec<f64>, color| d.line(label, y, color);
    let bound = |label: String, points| Series {
        label,
        points,
        color: LIMIT,
        width: 2,
        dash: Dash::Dashed,
    };
    let panels = [
        Panel {
            ylabel: "thrust [N]".into(),
            series: vec![
                line("T commanded", d.series(|s| s.out.thrust), BLUE_P),
                bound(format!("T_max in force ({detected})"), steps(|l| l.1)),
            ],
            limits: vec![],
            empty_note: None,
        },
        Panel {
            ylabel: "|torque| [N m]".into(),
            series: vec![
                line(
                    "|tau| commanded",
                    d.series(|s| s.out.torque.norm()),
                    ORANGE_W,
                ),
                bound("tau_max in force".into(), steps(|l| l.2)),
            ],
            limits: vec![],
            empty_note: None,
        },
    ];
    draw_panels(path, &d.title("Limits in force"), &panels, t_end)
}

/// Points of a circle in the x-y plane.
fn circle(cx: f64, cy: f64, r: f64) -> Vec<(f64, f64)> {
    (0..=180)
        .map(|i| {
            let a = std::f64::consts::TAU * f64::from(i) / 180.0;
            (cx + r * a.cos(), cy + r * a.sin())
        })
        .collect()
}

/// Radius of the section of a ball of radius `r` centred at height `cz` by the plane z = z0.
fn section(r: f64, cz: f64, z0: f64) -> Option<f64> {
    let h = r * r - (cz - z0).powi(2);
    (h > 0.0).then(|| h.sqrt())
}

/// The wall's level line {c_xy . x + c_z z0 + d = level} clipped to the rectangle.
fn wall_segment(w: &Wall, z0: f64, level: f64, rect: [f64; 4]) -> Option<[(f64, f64); 2]> {
    let (cx, cy) = (w.c.x, w.c.y);
    let n2 = cx * cx + cy * cy;
    if n2 < 1e-12 {
        return None;
    }
    let k = level - w.d - w.c.z * z0; // c_xy . x = k
    let base = (cx * k / n2, cy * k / n2);
    let dir = (-cy, cx);
    let [x0, x1, y0, y1] = rect;
    // Liang-Barsky on the infinite line base + s dir
    let (mut smin, mut smax) = (f64::NEG_INFINITY, f64::INFINITY);
    for (p, q0, q1) in [
        (dir.0, x0 - base.0, x1 - base.0),
        (dir.1, y0 - base.1, y1 - base.1),
    ] {
        if p.abs() < 1e-15 {
            if q0 > 0.0 || q1 < 0.0 {
                return None;
            }
        } else {
            let (a, b) = ((q0 / p).min(q1 / p), (q0 / p).max(q1 / p));
            smin = smin.max(a);
            smax = smax.min(b);
        }
    }
    (smin < smax).then_some([
        (base.0 + smin * dir.0, base.1 + smin * dir.1),
        (base.0 + smax * dir.0, base.1 + smax * dir.1),
    ])
}

/// The rectangle clipped to the wall's forbidden side {c_xy . x + c_z z0 + d < 0}
/// (Sutherland-Hodgman with one edge).
fn forbidden_polygon(w: &Wall, z0: f64, rect: [f64; 4]) -> Vec<(f64, f64)> {
    let [x0, x1, y0, y1] = rect;
    let corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)];
    let f = |p: (f64, f64)| w.c.x * p.0 + w.c.y * p.1 + w.c.z * z0 + w.d;
    let mut out = Vec::new();
    for i in 0..4 {
        let (a, b) = (corners[i], corners[(i + 1) % 4]);
        let (fa, fb) = (f(a), f(b));
        if fa < 0.0 {
            out.push(a);
        }
        if (fa < 0.0) != (fb < 0.0) {
            let s = fa / (fa - fb);
            out.push((a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1)));
        }
    }
    out
}

/// A growing bounding box of the top view.
struct Bounds {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Default for Bounds {
    fn default() -> Self {
        Bounds {
            x0: f64::INFINITY,
            x1: f64::NEG_INFINITY,
            y0: f64::INFINITY,
            y1: f64::NEG_INFINITY,
        }
    }
}

impl Bounds {
    fn grow(&mut self, x: f64, y: f64) {
        if x.is_finite() && y.is_finite() {
            self.x0 = self.x0.min(x);
            self.x1 = self.x1.max(x);
            self.y0 = self.y0.min(y);
            self.y1 = self.y1.max(y);
        }
    }

    fn span(&self) -> f64 {
        (self.x1 - self.x0).max(self.y1 - self.y0).max(2.0)
    }
}

fn top_view(path: &Path, d: &Data) -> DrawResult<()> {
    let samples = &d.flight.samples;
    let stride = (samples.len() / 4000).max(1);
    let p: Vec<(f64, f64)> = samples
        .iter()
        .step_by(stride)
        .map(|s| (s.x.p.x, s.x.p.y))
        .collect();
    let w: Vec<(f64, f64)> = samples
        .iter()
        .step_by(stride)
        .map(|s| (s.out.w.x, s.out.w.y))
        .collect();
    let refs: Vec<(f64, f64)> = d
        .scenario
        .references
        .iter()
        .map(|r| (r.r[0], r.r[1]))
        .collect();
    let rstar = d.flight.summary.r_star;
    let start = (d.scenario.initial.p[0], d.scenario.initial.p[1]);

    // bounds: paths, markers, spheres with their influence regions
    let mut b = Bounds::default();
    for &(x, y) in p
        .iter()
        .chain(&w)
        .chain(&refs)
        .chain([&start, &(rstar[0], rstar[1])])
    {
        b.grow(x, y);
    }
    for s in &d.spheres {
        let r = s.radius + d.radius + d.zeta;
        if section(r, s.center.z, d.z0).is_some() {
            b.grow(s.center.x - r, s.center.y - r);
            b.grow(s.center.x + r, s.center.y + r);
        }
    }
    // walls: the foot of the perpendicular from the start (so the wall the start
    // faces is in view), unless it is far beyond everything else
    let span = b.span();
    for wall in &d.walls {
        let c = Vector3::new(wall.c.x, wall.c.y, 0.0);
        let n2 = c.norm_squared();
        if n2 < 1e-12 {
            continue;
        }
        let p0 = Vector3::new(start.0, start.1, d.z0);
        let dist = wall.distance(&p0);
        if dist.abs() < 1.5 * span {
            let foot = p0 - c * (dist / n2);
            b.grow(foot.x, foot.y);
        }
    }
    let span = b.span();
    let pad = 0.08 * span;
    let (mut x0, mut x1, mut y0, mut y1) = (b.x0 - pad, b.x1 + pad, b.y0 - pad, b.y1 + pad);
    // equal scale: plot area is (W - label areas) x (H - caption - label areas)
    let (wpx, hpx) = (1000u32, 1000u32);
    let (area_w, area_h) = (f64::from(wpx - 90 - 40), f64::from(hpx - 60 - 55 - 20));
    let (sx, sy) = ((x1 - x0) / area_w, (y1 - y0) / area_h);
    if sx > sy {
        let extra = (sx * area_h - (y1 - y0)) / 2.0;
        y0 -= extra;
        y1 += extra;
    } else {
        let extra = (sy * area_w - (x1 - x0)) / 2.0;
        x0 -= extra;
        x1 += extra;
    }
    let rect = [x0, x1, y0, y1];

    let root = BitMapBackend::new(path, (wpx, hpx)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            d.title(&format!("Top view (section z = {} m)", d.z0)),
            (FONT, 24),
        )
        .margin_left(12)
        .margin_right(28)
        .margin_top(8)
        .margin_bottom(12)
        .x_label_area_size(55)
        .y_label_area_size(90)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .max_light_lines(0)
        .bold_line_style(RGBColor(225, 225, 225))
        .x_desc("x [m]")
        .y_desc("y [m]")
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 18))
        .draw()?;

    let mut labelled_obstacle = false;
    let mut labelled_cspace = false;
    let mut labelled_influence = false;
    let legend_once = |flag: &mut bool, label: &str| -> String {
        if *flag {
            String::new()
        } else {
            *flag = true;
            label.to_string()
        }
    };
    // walls: forbidden side shaded, the wall, its configuration-space and influence lines
    for wall in &d.walls {
        let poly = forbidden_polygon(wall, d.z0, rect);
        if poly.len() >= 3 {
            let anno = chart.draw_series(std::iter::once(Polygon::new(
                poly,
                OBSTACLE_FILL.mix(0.6).filled(),
            )))?;
            let label = legend_once(&mut labelled_obstacle, "wall / sphere");
            if !label.is_empty() {
                anno.label(label).legend(|(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 24, y + 6)], OBSTACLE_FILL.filled())
                });
            }
        }
        for (level, dash, width, which) in [
            (0.0, Dash::Solid, 3, 0),
            (d.radius, Dash::Dotted, 1, 1),
            (d.radius + d.zeta, Dash::Dashed, 1, 2),
        ] {
            if which == 1 && d.radius <= 0.0 {
                continue;
            }
            if let Some(seg) = wall_segment(wall, d.z0, level, rect) {
                let label = match which {
                    1 => legend_once(&mut labelled_cspace, "grown by vehicle radius"),
                    2 => legend_once(&mut labelled_influence, "influence region (ζ)"),
                    _ => String::new(),
                };
                draw_series(
                    &mut chart,
                    &Series {
                        label,
                        points: seg.to_vec(),
                        color: RGBColor(40, 40, 40),
                        width,
                        dash,
                    },
                )?;
            }
        }
    }
    // spheres
    for s in &d.spheres {
        if let Some(r) = section(s.radius, s.center.z, d.z0) {
            let anno = chart.draw_series(std::iter::once(Polygon::new(
                circle(s.center.x, s.center.y, r),
                OBSTACLE_FILL.mix(0.8).filled(),
            )))?;
            let label = legend_once(&mut labelled_obstacle, "wall / sphere");
            if !label.is_empty() {
                anno.label(label).legend(|(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 24, y + 6)], OBSTACLE_FILL.filled())
                });
            }
            draw_series(
                &mut chart,
                &Series {
                    label: String::new(),
                    points: circle(s.center.x, s.center.y, r),
                    color: RGBColor(40, 40, 40),
                    width: 2,
                    dash: Dash::Solid,
                },
            )?;
        }
        for (grow_by, dash, width, which) in [
            (d.radius, Dash::Dotted, 1, 1),
            (d.radius + d.zeta, Dash::Dashed, 1, 2),
        ] {
            if which == 1 && d.radius <= 0.0 {
                continue;
            }
            if let Some(r) = section(s.radius + grow_by, s.center.z, d.z0) {
                let label = match which {
                    1 => legend_once(&mut labelled_cspace, "grown by vehicle radius"),
                    _ => legend_once(&mut labelled_influence, "influence region (ζ)"),
                };
                draw_series(
                    &mut chart,
                    &Series {
                        label,
                        points: circle(s.center.x, s.center.y, r),
                        color: RGBColor(40, 40, 40),
                        width,
                        dash,
                    },
                )?;
            }
        }
    }
    // paths
    draw_series(
        &mut chart,
        &Series {
            label: "w (applied reference)".into(),
            points: w,
            color: ORANGE_W,
            width: 2,
            dash: Dash::Dashed,
        },
    )?;
    draw_series(
        &mut chart,
        &Series {
            label: "p (vehicle)".into(),
            points: p,
            color: BLUE_P,
            width: 2,
            dash: Dash::Solid,
        },
    )?;
    // markers
    chart
        .draw_series(std::iter::once(Circle::new(start, 7, BLACK.filled())))?
        .label("start")
        .legend(|(x, y)| Circle::new((x + 12, y), 6, BLACK.filled()));
    chart
        .draw_series(refs.iter().map(|&r| Cross::new(r, 9, style(LIMIT, 3))))?
        .label("reference r")
        .legend(|(x, y)| Cross::new((x + 12, y), 7, style(LIMIT, 3)));
    chart
        .draw_series(std::iter::once(TriangleMarker::new(
            (rstar[0], rstar[1]),
            9,
            RGBColor(20, 140, 20).filled(),
        )))?
        .label("r* (steady state)")
        .legend(|(x, y)| TriangleMarker::new((x + 12, y), 7, RGBColor(20, 140, 20).filled()));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(160, 160, 160))
        .label_font((FONT, 15))
        .draw()?;
    root.present()?;
    Ok(())
}

/// What `robustness.png` shows, as plain numbers (the robustness campaign's report
/// turns itself into this: a figure never reads an experiment's types).
#[derive(Debug, Clone, PartialEq)]
pub struct MarginBars {
    pub plant: &'static str,
    pub cases_per_class: u64,
    /// The robust margin's d_max \[m/s^2\] and the distance b it tightens by \[m\].
    pub robust_margin_accel: f64,
    pub robust_margin_m: f64,
    /// The panels' captions, one per value of a row.
    pub panels: [&'static str; 4],
    /// One per disturbance class, top to bottom.
    pub rows: Vec<MarginRow>,
}

/// One disturbance class of [`MarginBars`]: a value per panel \[%\] without and with
/// the robust margin.
#[derive(Debug, Clone, PartialEq)]
pub struct MarginRow {
    pub name: String,
    pub without_margin: [f64; 4],
    pub with_margin: [f64; 4],
}

/// `robustness.png` (`uav-erg campaign --robustness`): one row per disturbance class,
/// a panel of horizontal bars per value (`crate::robustness::margin_bars`: the cases
/// that touched a wall or a sphere, those with a thrust or attitude-error violation,
/// those over the torque limit, those that reached r*, in per cent of the cases flown),
/// without (orange) and with (blue) the robust margin.
pub fn robustness(path: &Path, r: &MarginBars) -> Result<(), HarnessError> {
    fonts()?;
    let fig = |e: String| HarnessError::Figure {
        path: path.to_path_buf(),
        reason: e,
    };
    let n = r.rows.len();
    let height = 140 + 34 * n as u32;
    let root = BitMapBackend::new(path, (1700, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fig(e.to_string()))?;
    let title = format!(
        "Robustness on {} ({} cases per class): orange without, blue with the robust margin (d_max = {} m/s^2, b = {:.2} m)",
        r.plant, r.cases_per_class, r.robust_margin_accel, r.robust_margin_m
    );
    let root = root
        .titled(&title, (FONT, 22))
        .map_err(|e| fig(e.to_string()))?;
    let (left, rest) = root.split_horizontally(260);
    let panels = rest.split_evenly((1, 4));
    for (pi, (panel, label)) in panels.iter().zip(r.panels).enumerate() {
        let mut chart = ChartBuilder::on(panel)
            .margin(10)
            .x_label_area_size(40)
            .caption(label, (FONT, 16))
            .build_cartesian_2d(0f64..100f64, 0f64..n as f64)
            .map_err(|e| fig(e.to_string()))?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .disable_y_axis()
            .x_labels(6)
            .label_style((FONT, 14))
            .draw()
            .map_err(|e| fig(e.to_string()))?;
        for (i, c) in r.rows.iter().enumerate() {
            let y0 = (n - 1 - i) as f64;
            if pi == 0 {
                // the class name on the left, level with its bars
                let (_, py) = chart.backend_coord(&(0.0, y0 + 0.5));
                let (_, base) = left.get_base_pixel();
                left.draw(&Text::new(
                    c.name.clone(),
                    (10, py - base - 8),
                    (FONT, 16).into_font(),
                ))
                .map_err(|e| fig(e.to_string()))?;
            }
            for (k, (values, color)) in [(&c.without_margin, ORANGE_W), (&c.with_margin, BLUE_P)]
                .into_iter()
                .enumerate()
            {
                let v = values[pi];
                let (a, b) = (y0 + 0.1 + 0.4 * k as f64, y0 + 0.45 + 0.4 * k as f64);
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(0.0, a), (v.max(0.4), b)],
                        color.filled(),
                    )))
                    .map_err(|e| fig(e.to_string()))?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("{v:.0}"),
                        ((v + 1.5).min(92.0), b),
                        (FONT, 12).into_font(),
                    )))
                    .map_err(|e| fig(e.to_string()))?;
            }
        }
    }
    root.present().map_err(|e| fig(e.to_string()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_keeps_a_single_sample_spike() {
        let n = 60_001;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
        let mut y = vec![0.0; n];
        y[31_337] = 5.0;
        let e = envelope(&t, &y);
        assert!(e.len() <= 2 * MAX_BUCKETS + 2);
        assert!(e.iter().any(|&(tt, v)| v == 5.0 && tt == t[31_337]));
        assert!(e.windows(2).all(|w| w[0].0 <= w[1].0), "time order");
    }

    #[test]
    fn unwrap_removes_jumps_across_pi() {
        let a = [3.1, -3.1, 3.1, -3.12];
        let u = unwrap_deg(&a);
        assert!(u.windows(2).all(|w| (w[1] - w[0]).abs() < 10.0), "{u:?}");
    }

    #[test]
    fn wall_segment_lies_on_the_wall_and_in_the_rectangle() {
        let w = Wall {
            c: Vector3::new(1.0, 1.0, 0.0).normalize(),
            d: 60.0 / 2f64.sqrt(),
        };
        let rect = [-80.0, 20.0, -10.0, 90.0];
        let seg = wall_segment(&w, 0.0, 0.0, rect).expect("the wall crosses the rectangle");
        for (x, y) in seg {
            assert!((w.distance(&Vector3::new(x, y, 0.0))).abs() < 1e-9);
            assert!(
                x >= rect[0] - 1e-9
                    && x <= rect[1] + 1e-9
                    && y >= rect[2] - 1e-9
                    && y <= rect[3] + 1e-9
            );
        }
        let poly = forbidden_polygon(&w, 0.0, rect);
        assert!(poly.len() >= 3);
        assert!(poly
            .iter()
            .all(|&(x, y)| w.distance(&Vector3::new(x, y, 0.0)) <= 1e-9));
    }
}
