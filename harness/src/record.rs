//! The run outputs of SPEC section 8: `trajectory.csv` and `summary.json`.
//!
//! The CSV has the SPEC columns first, in the SPEC order, then extra columns
//! ([`EXTRA_COLUMNS`]). Numbers are written with Rust's shortest round-trip format
//! (exact, deterministic); a distance with no wall or sphere to measure is `inf`.
//! Angles follow the SPEC names: `theta`, `phi` and `yaw` in radians, `*_deg` in degrees.

use crate::error::HarnessError;
use crate::flight::Flight;
use crate::quad::plant::RotorSample;
use std::io::Write;
use std::path::Path;
use uav_erg::model::yaw_of;
use uav_erg::sim::Sample;

/// The SPEC section 8 columns, in order.
pub const SPEC_COLUMNS: [&str; 31] = [
    "t",
    "p_x",
    "p_y",
    "p_z",
    "v_x",
    "v_y",
    "v_z",
    "q_w",
    "q_x",
    "q_y",
    "q_z",
    "omega_x",
    "omega_y",
    "omega_z",
    "w_x",
    "w_y",
    "w_z",
    "theta",
    "r_x",
    "r_y",
    "r_z",
    "phi",
    "T",
    "tau_x",
    "tau_y",
    "tau_z",
    "alpha_err_deg",
    "delta_w",
    "delta_theta",
    "wall_dist_min",
    "obstacle_dist_min",
];

/// Extra columns after the SPEC ones: the active constraint code of Delta_w
/// (`uav_erg::erg::Active::code`: 1 attitude, 2 torque, 3 thrust, 11+i wall i,
/// 21+j sphere j), the vehicle's yaw \[rad\], |tau| [N m], and the Lyapunov values
/// V_Out, V_In, phi_In(V_In) \[deg\], V_T, V_W.
pub const EXTRA_COLUMNS: [&str; 8] = [
    "active_constraint",
    "yaw",
    "tau_norm",
    "v_out",
    "v_in",
    "phi_in_deg",
    "v_t",
    "v_w",
];

const NCOLS: usize = SPEC_COLUMNS.len() + EXTRA_COLUMNS.len();

/// The header line (no newline).
pub fn header() -> String {
    SPEC_COLUMNS
        .iter()
        .chain(EXTRA_COLUMNS.iter())
        .copied()
        .collect::<Vec<_>>()
        .join(",")
}

/// One CSV row's values, in header order.
pub fn row(s: &Sample) -> [f64; NCOLS] {
    let x = &s.x;
    let o = &s.out;
    let q = x.q.quaternion();
    let l = &o.lyapunov;
    [
        s.t,
        x.p.x,
        x.p.y,
        x.p.z,
        x.v.x,
        x.v.y,
        x.v.z,
        q.w,
        q.i,
        q.j,
        q.k,
        x.omega.x,
        x.omega.y,
        x.omega.z,
        o.w.x,
        o.w.y,
        o.w.z,
        o.theta,
        s.reference.r.x,
        s.reference.r.y,
        s.reference.r.z,
        s.reference.phi,
        o.thrust,
        o.torque.x,
        o.torque.y,
        o.torque.z,
        o.alpha_err.to_degrees(),
        o.delta_w,
        o.delta_theta,
        s.wall_dist_min,
        s.obstacle_dist_min,
        f64::from(o.active.code()),
        yaw_of(&x.q),
        o.torque.norm(),
        l.v_out,
        l.v_in,
        l.phi_in.to_degrees(),
        l.v_t,
        l.v_w,
    ]
}

/// Write `trajectory.csv` (header + one row per sample).
pub fn write_csv(path: &Path, samples: &[Sample]) -> Result<(), HarnessError> {
    write_table(path, &header(), samples.iter().map(row))
}

/// Write a CSV file: `header`, then one line per row, each value in the shortest
/// representation that parses back to the same f64 (`{}`).
fn write_table<R: IntoIterator<Item = f64>>(
    path: &Path,
    header: &str,
    rows: impl Iterator<Item = R>,
) -> Result<(), HarnessError> {
    let file = std::fs::File::create(path).map_err(HarnessError::io(path))?;
    let mut w = std::io::BufWriter::new(file);
    let mut line = String::with_capacity(NCOLS * 24);
    let io = HarnessError::io;
    writeln!(w, "{header}").map_err(io(path))?;
    for r in rows {
        line.clear();
        for (i, v) in r.into_iter().enumerate() {
            if i > 0 {
                line.push(',');
            }
            use std::fmt::Write as _;
            let _ = write!(line, "{v}");
        }
        line.push('\n');
        w.write_all(line.as_bytes()).map_err(io(path))?;
    }
    w.flush().map_err(io(path))
}

/// The columns of `rotors.csv` (quadrotor plant only), one row per controller sample:
/// the rotor speeds, the mixer's speed commands [rad/s], and the (T, tau) the controller
/// demanded and the mixer achieved [N, N m] (they differ where the rotors saturate).
pub const ROTOR_COLUMNS: [&str; 17] = [
    "t",
    "w_1",
    "w_2",
    "w_3",
    "w_4",
    "w_cmd_1",
    "w_cmd_2",
    "w_cmd_3",
    "w_cmd_4",
    "T_demanded",
    "tau_x_demanded",
    "tau_y_demanded",
    "tau_z_demanded",
    "T_achieved",
    "tau_x_achieved",
    "tau_y_achieved",
    "tau_z_achieved",
];

/// One row of `rotors.csv` ([`ROTOR_COLUMNS`]).
pub fn rotor_row(r: &RotorSample) -> [f64; ROTOR_COLUMNS.len()] {
    let mut row = [r.t; ROTOR_COLUMNS.len()];
    row[1..5].copy_from_slice(&r.w);
    row[5..9].copy_from_slice(&r.w_cmd);
    row[9..13].copy_from_slice(r.demanded.as_slice());
    row[13..17].copy_from_slice(r.achieved.as_slice());
    row
}

/// Write `rotors.csv` (header [`ROTOR_COLUMNS`] + one row per recorded rotor sample).
pub fn write_rotor_csv(path: &Path, samples: &[RotorSample]) -> Result<(), HarnessError> {
    write_table(
        path,
        &ROTOR_COLUMNS.join(","),
        samples.iter().map(rotor_row),
    )
}

/// `summary.json`: the core's `Summary` (SPEC section 8 keys, `wall_clock_s` set), plus
/// `erg` (bool, false for `--no-erg`), `real_time_factor` and `controller_step_s`,
/// `plant_step_s`, and `rotor_saturated_samples`, `max_rotor_command_ratio` (the
/// quadrotor plant's [`crate::quad::plant::RotorStats`]; null on the other plants), and with
/// `[fault_tolerance]` on: `fault_detected_s`, `limits_in_force` ([t, T_max, tau_max] each
/// time the ERG's limits changed) and `fault_tolerance` (the whole record). JSON has no infinity: a distance with nothing to measure is null.
pub fn summary_json(
    flight: &Flight,
    scenario: &uav_erg::scenario::Scenario,
) -> Result<serde_json::Value, HarnessError> {
    let plant_step_s = scenario.sim.plant_step_s;
    let mut v = serde_json::to_value(&flight.summary)?;
    if let Some(m) = v.as_object_mut() {
        // the guarantee rows not covered for this scenario (crate::coverage), "" if none
        m.insert(
            "not_covered".into(),
            crate::coverage::not_covered_line(&crate::coverage::scenario_guarantees(
                scenario,
                &flight.design,
            ))
            .into(),
        );
        m.insert("erg".into(), flight.erg.into());
        m.insert(
            "margins".into(),
            uav_erg::design::certificate::margins_label(&flight.design).into(),
        );
        m.insert("real_time_factor".into(), flight.real_time_factor().into());
        m.insert(
            "controller_step_s".into(),
            flight.design.params.erg.erg_step.into(),
        );
        m.insert("plant_step_s".into(), plant_step_s.into());
        // the quadrotor plant's rotor figures; null on the other plants (no rotors)
        let r = flight.rotors.as_ref().map(|r| r.stats);
        m.insert(
            "rotor_saturated_samples".into(),
            r.map(|s| s.saturated_samples).into(),
        );
        m.insert(
            "max_rotor_command_ratio".into(),
            r.map(|s| s.max_command_ratio).into(),
        );
        // the fault-tolerant controller's record ([fault_tolerance] on)
        if let Some(t) = flight.rotors.as_ref().and_then(|r| r.tolerance.as_ref()) {
            m.insert("fault_tolerance".into(), serde_json::to_value(t)?);
            m.insert("fault_detected_s".into(), t.fault_detected_s.into());
            m.insert(
                "limits_in_force".into(),
                serde_json::to_value(&t.limits_in_force)?,
            );
        }
    }
    Ok(v)
}

/// Write `summary.json`.
pub fn write_summary(path: &Path, summary: &serde_json::Value) -> Result<(), HarnessError> {
    let text = serde_json::to_string_pretty(summary)?;
    std::fs::write(path, text + "\n").map_err(HarnessError::io(path))
}
