//! Guarantees on the vehicle (issue 32): the plant flown is the plant certified. On the
//! quadrotor plant the design declares its rotors (a scenario without `[rotors]` the
//! paper's), its certificate is measured on the core's rotor model (lag, drag,
//! allocation and saturation), T_max is capped at what the rotors produce with tau_max
//! (row `rotor_capacity`), and configurations of the kinds a reviewer found breaking
//! constraints under `--strict` are refused with one line naming the row, or flown with
//! zero violations.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn uav_erg(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_uav-erg"))
        .current_dir(root())
        .args(args)
        .output()
        .expect("uav-erg runs")
}

fn scenario(name: &str) -> String {
    std::fs::read_to_string(root().join("scenarios").join(format!("{name}.toml"))).unwrap()
}

/// scenarios/paper.toml's `[rotors]` section (to the end of the file).
fn paper_rotors() -> String {
    let p = scenario("paper");
    p[p.find("[rotors]").unwrap()..].to_string()
}

/// Without the `[rotors]` section.
fn without_rotors(text: &str) -> String {
    text.find("[rotors]")
        .map_or(text.to_string(), |i| text[..i].to_string())
}

/// The verified jump (trajectory margins' default kappas).
fn verified_jump(text: &str) -> String {
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| !l.trim_start().starts_with("kappa_"))
        .collect();
    kept.join("\n").replacen(
        "erg_step = 0.001",
        "erg_step = 0.001\ndsm = \"trajectory\"\nstep_rule = \"verified_jump\"",
        1,
    )
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("uav-erg-vehicle-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("s.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn row<'a>(design: &'a Value, name: &str) -> Option<&'a Value> {
    design["guarantees"]
        .as_array()
        .unwrap()
        .iter()
        .find(|g| g["constraint"] == name)
}

/// `fly --plant quadrotor --strict`: Ok(summary) for a flight (exit 0), Err(stderr) for a
/// refusal (exit 2, one line).
fn fly_strict(name: &str, text: &str) -> Result<(Value, Value), String> {
    let dir = tmp(name);
    let s = write(&dir, text);
    let out = dir.join("out");
    let o = uav_erg(&[
        "fly",
        s.to_str().unwrap(),
        "--plant",
        "quadrotor",
        "--strict",
        "--no-figures",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    match o.status.code() {
        Some(0) => Ok((
            json(&out.join("summary.json")),
            json(&out.join("design.json")),
        )),
        Some(2) => {
            let lines: Vec<&str> = stderr
                .lines()
                .filter(|l| l.starts_with("uav-erg:"))
                .collect();
            assert_eq!(lines.len(), 1, "{name}: one error line: {stderr}");
            Err(lines[0].to_string())
        }
        c => panic!("{name}: exit {c:?}: {stderr}"),
    }
}

fn assert_clean(name: &str, summary: &Value) {
    let v = &summary["violations"];
    for k in ["thrust", "torque", "wall", "obstacle", "attitude"] {
        assert_eq!(v[k], 0, "{name}: {k} violated: {summary:#}");
    }
    assert!(summary["first_contact_s"].is_null(), "{name}: {summary:#}");
}

#[test]
fn a_design_with_rotors_has_the_vehicles_rows_and_one_without_has_none() {
    let o = uav_erg(&["design", "scenarios/paper_motors30.toml", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d: Value = serde_json::from_slice(&o.stdout).unwrap();
    let cap = row(&d, "rotor_capacity").expect("rotor_capacity row");
    assert_eq!(cap["status"], "proved", "{cap:#}");
    let n = &cap["numbers"];
    assert!(n["T_cap_N"].as_f64().unwrap() > 0.0);
    assert!(n["T_max_in_force_N"].as_f64().unwrap() <= n["T_cap_N"].as_f64().unwrap() + 1e-9);
    for name in ["rotor_thrust_floor", "motor_lag", "drag"] {
        let r = row(&d, name).unwrap_or_else(|| panic!("{name} row"));
        assert_eq!(r["status"], "sampled", "{r:#}");
    }
    let drag = &row(&d, "drag").unwrap()["numbers"];
    assert!(
        drag["largest_drag_accel_mps2"].as_f64().unwrap() > 0.1,
        "{drag:#}"
    );
    assert!(drag["k_d"].as_f64().unwrap() > 0.0);
    // the same scenario designed for the rigid body: no row about rotors
    let o = uav_erg(&[
        "design",
        "scenarios/paper_motors30.toml",
        "--json",
        "--plant",
        "ideal",
    ]);
    let d: Value = serde_json::from_slice(&o.stdout).unwrap();
    for name in ["rotor_capacity", "rotor_thrust_floor", "motor_lag", "drag"] {
        assert!(row(&d, name).is_none(), "{name} on the ideal body");
    }
}

#[test]
fn the_quadrotor_flight_of_a_scenario_without_rotors_declares_the_papers() {
    let dir = tmp("no-rotors");
    let s = write(&dir, &without_rotors(&scenario("paper")));
    let out = dir.join("out");
    let o = uav_erg(&[
        "fly",
        s.to_str().unwrap(),
        "--plant",
        "quadrotor",
        "--no-figures",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = json(&out.join("design.json"));
    for name in ["rotor_capacity", "drag", "motor_lag", "rotors_inner_loop"] {
        assert!(row(&d, name).is_some(), "{name} row missing");
    }
    assert_clean("paper without [rotors]", &json(&out.join("summary.json")));
}

/// hd = 7 leaves a 34.9 deg phase margin with the paper's motor lag: refused by
/// `--strict` with `[rotors]` and without (the quadrotor declares the paper's rotors).
#[test]
fn a_low_phase_margin_is_refused_with_or_without_a_rotors_section() {
    let p = scenario("paper").replace("hd = 3.7768", "hd = 7.0");
    for (name, text) in [("hd7", p.clone()), ("hd7-no-rotors", without_rotors(&p))] {
        let e = fly_strict(name, &text).expect_err("refused");
        assert!(e.contains("rotors_inner_loop"), "{name}: {e}");
    }
}

/// Rotors that cannot reach T_max with the torque ball (yaw included) on top: rotors of
/// 36 N at w_max (T_cap = 36 - 12.39 = 23.61 N, the goal behind a wall, the verified
/// jump; the reviewer's 24 N rotors crossed the wall by 2.34 m) are capped at T_cap and
/// flown within it with zero violations; rotors of 24 N (T_cap below m g) are refused by
/// name with the largest tau_max that would fit.
#[test]
fn rotors_that_cannot_reach_t_max_are_capped_and_too_weak_ones_refused() {
    let k_f: f64 = 1.5328125e-5;
    let w_max = |thrust: f64| (thrust / (4.0 * k_f)).sqrt();
    let base = verified_jump(&without_rotors(&scenario("goal_behind_wall")));
    let weak = format!(
        "{base}\n{}",
        paper_rotors().replace("w_max = 800.0", &format!("w_max = {}", w_max(36.0)))
    );
    let (summary, design) = fly_strict("weak", &weak).expect("flown");
    assert_clean("36 N rotors", &summary);
    let cap = row(&design, "rotor_capacity").unwrap();
    let t_cap = cap["numbers"]["T_cap_N"].as_f64().unwrap();
    // 4 (f_max - tau_max |a|), |a|^2 = 2 / (4 h)^2 + (k_f / (4 k_m))^2
    let h = 0.225 / 2f64.sqrt();
    let a = (2.0 / (4.0 * h).powi(2) + (k_f / (4.0 * 2.5e-7)).powi(2)).sqrt();
    assert!((t_cap - (36.0 - 4.0 * 0.2 * a)).abs() < 1e-6, "{cap:#}");
    assert!(
        summary["max_thrust_N"].as_f64().unwrap() <= t_cap,
        "{summary:#}"
    );
    let too_weak = format!(
        "{base}\n{}",
        paper_rotors().replace("w_max = 800.0", &format!("w_max = {}", w_max(24.0)))
    );
    let e = fly_strict("too-weak", &too_weak).expect_err("refused");
    assert!(e.contains("`rotors`") && e.contains("tau_max <="), "{e}");
}

/// A heavy vehicle (m = 3.6 kg: T_max = 1.11 m g) with the verified jump (the reviewer's
/// case, on the paper's rotors, commanded 39.264 N > T_max): on the paper's rotors it is
/// refused (they give the torque ball only up to 26.85 N < m g); on rotors that reach
/// it (w_max 1100 rad/s) the commanded thrust stays within T_max, on the paper's path
/// and on a 30 m descent onto a floor.
#[test]
fn a_heavy_vehicle_keeps_its_thrust_limit() {
    let p = scenario("paper").replace("m = 2.0", "m = 3.6").replace(
        "J = [[0.0082, 0.0, 0.0], [0.0, 0.0082, 0.0], [0.0, 0.0, 0.0164]]",
        "J = [[0.01476, 0.0, 0.0], [0.0, 0.01476, 0.0], [0.0, 0.0, 0.02952]]",
    );
    let on_paper_rotors = verified_jump(&without_rotors(&p)) + "\n" + &paper_rotors();
    let e = fly_strict("heavy-paper-rotors", &on_paper_rotors).expect_err("refused");
    assert!(e.contains("`rotors`"), "{e}");
    let strong = paper_rotors().replace("w_max = 800.0", "w_max = 1100.0");
    let heavy = verified_jump(&without_rotors(&p)) + "\n" + &strong;
    let descent = verified_jump(&without_rotors(&p))
        .replace("r = [0.0, 80.0, 0.0]", "r = [0.0, 0.0, 30.0]")
        .replace("[[spheres]]\ncenter = [0.0, 23.0, 0.0]\nR = 8.0\n", "")
        + "\n[[walls]]\nc = [0.0, 0.0, -1.0]\nd = 32.0\n\n"
        + &strong;
    for (name, text) in [("heavy", heavy), ("heavy-descent", descent)] {
        let (summary, _) = fly_strict(name, &text).expect("flown");
        assert_clean(name, &summary);
        assert!(
            summary["max_thrust_N"].as_f64().unwrap() <= 39.24,
            "{name}: {summary:#}"
        );
        assert!(summary["reached"].as_bool().unwrap(), "{name}: {summary:#}");
    }
}

/// A sphere grazing the straight path (centre 9 m off it, R = 8 m plus the ball) with
/// the verified jump, the paper's drag and three times it: zero violations.
#[test]
fn a_sphere_grazing_the_path_is_kept_with_the_papers_drag_and_three_times_it() {
    let base = verified_jump(&scenario("paper"))
        .replace("center = [0.0, 23.0, 0.0]", "center = [9.0, 40.0, 0.0]");
    let base = without_rotors(&base);
    let drag3 = paper_rotors()
        .replace("k_d = 3.95e-4", "k_d = 1.185e-3")
        .replace(
            "c_d = [0.0126, 0.0126, 0.0252]",
            "c_d = [0.0378, 0.0378, 0.0756]",
        );
    for (name, rotors) in [("graze", paper_rotors()), ("graze-3-drag", drag3)] {
        let (summary, _) = fly_strict(name, &format!("{base}\n{rotors}")).expect("flown");
        assert_clean(name, &summary);
        assert!(summary["reached"].as_bool().unwrap(), "{name}: {summary:#}");
    }
}
