//! The quadrotor plant open loop: rotor speed commands from a CSV schedule, the state
//! as CSV on stdout (the RotorPy cross-check, `harness/tests/rotorpy/`, reads it).
//!
//! Usage: `quad_open_loop SCENARIO.toml SCHEDULE.csv`
//! - SCENARIO.toml: vehicle, `[rotors]`, `[initial]` (p, v, yaw_deg, omega) and the physics
//!   step `sim.plant_step_s` / `sim.rapier_substeps` (walls and spheres are ignored);
//! - SCHEDULE.csv: header `t,w1,w2,w3,w4`, then rows: rotor speed commands [rad/s] (PX4
//!   numbering) held from t to the next row's t; the last row ends the run.
//!
//! Output: header `t,p_x,p_y,p_z,v_x,v_y,v_z,q_w,q_x,q_y,q_z,omega_x,omega_y,omega_z,w1,w2,w3,w4`,
//! one row at each schedule time (SPEC frames: z-down world, FRD body). The rotors start
//! at the hover speed. Bad input: a one-line error on stderr, exit code 2.

use std::process::ExitCode;
use uav_erg::model::Plant;
use uav_erg::scenario::Scenario;
use uav_erg_harness::quad::params::Rotors;
use uav_erg_harness::quad::QuadrotorPlant;

fn run() -> Result<String, String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scenario, schedule] = args.as_slice() else {
        return Err("usage: quad_open_loop SCENARIO.toml SCHEDULE.csv".into());
    };
    let s = Scenario::from_file(std::path::Path::new(scenario)).map_err(|e| e.to_string())?;
    let text = std::fs::read_to_string(schedule).map_err(|e| format!("{schedule}: {e}"))?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().skip(1).enumerate() {
        let v: Vec<f64> = line
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("{schedule}: row {}: {e}", i + 1))?;
        if v.len() != 5 || !v.iter().all(|x| x.is_finite()) {
            return Err(format!(
                "{schedule}: row {}: 5 finite numbers expected",
                i + 1
            ));
        }
        rows.push(v);
    }
    if rows.len() < 2 || rows.windows(2).any(|w| w[1][0] <= w[0][0]) {
        return Err(format!(
            "{schedule}: at least two rows with increasing t expected"
        ));
    }
    let rotors = Rotors::from_spec(&s.rotors_flown()).map_err(|e| e.to_string())?;
    let mut quad = QuadrotorPlant::free(
        &s.params().vehicle,
        rotors,
        s.initial_state(),
        s.sim.plant_step_s,
        s.sim.rapier_substeps as usize,
    )
    .map_err(|e| e.to_string())?;
    let mut out = String::from(
        "t,p_x,p_y,p_z,v_x,v_y,v_z,q_w,q_x,q_y,q_z,omega_x,omega_y,omega_z,w1,w2,w3,w4\n",
    );
    let mut emit = |t: f64, quad: &QuadrotorPlant| {
        let x = quad.state();
        let q = x.q.quaternion();
        let w = quad.rotor_speeds();
        let vals = [
            t, x.p.x, x.p.y, x.p.z, x.v.x, x.v.y, x.v.z, q.w, q.i, q.j, q.k, x.omega.x, x.omega.y,
            x.omega.z, w[0], w[1], w[2], w[3],
        ];
        let line: Vec<String> = vals.iter().map(|v| format!("{v}")).collect();
        out += &line.join(",");
        out.push('\n');
    };
    emit(rows[0][0], &quad);
    for w in rows.windows(2) {
        quad.advance_rotors(&[w[0][1], w[0][2], w[0][3], w[0][4]], w[1][0] - w[0][0]);
        emit(w[1][0], &quad);
    }
    Ok(out)
}

fn main() -> ExitCode {
    match run() {
        Ok(csv) => {
            print!("{csv}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("quad_open_loop: error: {e}");
            ExitCode::from(2)
        }
    }
}
