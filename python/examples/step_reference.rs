//! The core's `Governor::step` on states read from stdin, for python/tests/test_step.py:
//! an evaluation independent of the Python binding (the core called directly).
//!
//! Usage: `step_reference SCENARIO.toml < states.txt`. Each input line is 21 numbers
//! `p(3) v(3) q(4, scalar first) omega(3) r(3) phi w(3) theta`; the governor starts at
//! (w, theta) (`Governor::at`), steps once, and the line printed is the 64-bit patterns
//! (hex) of `T tau(3) w(3) theta delta_w delta_theta alpha_err active v_out v_in phi_in
//! v_t v_w w_next(3) theta_next`.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::io::{BufRead, Write};
use uav_erg::design::Design;
use uav_erg::erg::{Governor, Reference};
use uav_erg::model::State;
use uav_erg::scenario::Scenario;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .ok_or("usage: step_reference SCENARIO.toml")?;
    let scenario = Scenario::from_file(std::path::Path::new(&path))?;
    let design = Design::new(&scenario.params())?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    for line in std::io::stdin().lock().lines() {
        let line = line?;
        let v: Vec<f64> = line
            .split_whitespace()
            .map(str::parse)
            .collect::<Result<_, _>>()?;
        if v.len() != 21 {
            return Err(format!("expected 21 numbers, got {}", v.len()).into());
        }
        let x = State {
            p: Vector3::new(v[0], v[1], v[2]),
            v: Vector3::new(v[3], v[4], v[5]),
            q: UnitQuaternion::new_unchecked(Quaternion::new(v[6], v[7], v[8], v[9])),
            omega: Vector3::new(v[10], v[11], v[12]),
        };
        let r = Reference::new([v[13], v[14], v[15]], v[16]);
        let mut gov = Governor::at(Vector3::new(v[17], v[18], v[19]), v[20]);
        let o = gov.step(&design, &x, &r);
        let l = &o.lyapunov;
        let vals = [
            o.thrust,
            o.torque.x,
            o.torque.y,
            o.torque.z,
            o.w.x,
            o.w.y,
            o.w.z,
            o.theta,
            o.delta_w,
            o.delta_theta,
            o.alpha_err,
            f64::from(o.active.code()),
            l.v_out,
            l.v_in,
            l.phi_in,
            l.v_t,
            l.v_w,
            gov.w.x,
            gov.w.y,
            gov.w.z,
            gov.theta,
        ];
        let hex: Vec<String> = vals
            .iter()
            .map(|x| format!("{:016x}", x.to_bits()))
            .collect();
        writeln!(out, "{}", hex.join(" "))?;
    }
    Ok(())
}
