//! End-to-end tests of the `uav-erg` binary: `design --json`, `fly --plant ideal`
//! outputs (SPEC section 8), typed errors on bad input, and every scenario in
//! `scenarios/` flying safely to its r* on the ideal plant.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use uav_erg::model::wrap_angle;

const SPEC_HEADER: [&str; 31] = [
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

const SUMMARY_KEYS: [&str; 17] = [
    "scenario",
    "plant",
    "duration_s",
    "reached",
    "time_to_goal_s",
    "final_position",
    "r_star",
    "min_wall_distance_m",
    "min_obstacle_distance_m",
    "max_thrust_N",
    "max_torque_Nm",
    "max_attitude_error_deg",
    "violations",
    "first_contact_s",
    "wall_clock_s",
    "erg",
    "real_time_factor",
];

fn scenarios_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
}

fn paper() -> PathBuf {
    scenarios_dir().join("paper.toml")
}

fn uav_erg(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_uav-erg"))
        .args(args)
        .output()
        .expect("the uav-erg binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A fresh output directory for one test.
fn out_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("cli")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn fly(scenario: &Path, out: &Path, extra: &[&str]) -> Output {
    fly_on("ideal", scenario, out, extra)
}

fn fly_on(plant: &str, scenario: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "fly",
        scenario.to_str().expect("utf-8 path"),
        "--plant",
        plant,
        "--out",
        out.to_str().expect("utf-8 path"),
    ];
    args.extend_from_slice(extra);
    uav_erg(&args)
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("valid JSON")
}

/// The CSV as (header, rows).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("a header")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|x| x.parse::<f64>().unwrap_or_else(|_| panic!("number: {x}")))
                .collect()
        })
        .collect();
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("column {name}"))
}

fn safety_violations(summary: &Value) -> u64 {
    ["thrust", "wall", "obstacle", "attitude"]
        .iter()
        .map(|k| summary["violations"][k].as_u64().expect("a count"))
        .sum()
}

#[test]
fn design_json_has_the_required_keys() {
    let o = uav_erg(&["design", paper().to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).expect("JSON on stdout");
    for k in [
        "epsilon",
        "dalpha_max_deg",
        "gamma_dalpha",
        "eta",
        "gamma_tau",
        "phi_in_gamma_tau_deg",
        "P_W",
        "P_T",
        "gamma_T",
        "conditions",
        "eta_bar",
        "gamma_tau_level",
        "chi_table",
        "initial_condition",
    ] {
        assert!(v.get(k).is_some(), "key {k} missing");
    }
    for m in ["P_W", "P_T"] {
        let rows = v[m].as_array().expect("2x2 array");
        assert_eq!(rows.len(), 2);
        for r in rows {
            let r = r.as_array().expect("a row");
            assert_eq!(r.len(), 2);
            assert!(r.iter().all(|x| x.as_f64().is_some_and(f64::is_finite)));
        }
        // symmetric positive definite
        let p = |i: usize, k: usize| v[m][i][k].as_f64().unwrap();
        assert_eq!(p(0, 1), p(1, 0));
        assert!(p(0, 0) > 0.0 && p(0, 0) * p(1, 1) - p(0, 1) * p(1, 0) > 0.0);
    }
    if v["gamma_tau"].is_null() {
        assert!(
            v["gamma_tau_note"].is_string(),
            "an infinite Gamma_tau is explained"
        );
    }
    let conds = v["conditions"].as_array().expect("a list");
    assert!(!conds.is_empty());
    for c in conds {
        assert!(c["name"].is_string());
        assert!(c["holds"].is_boolean());
        assert!(c.get("value").is_some());
    }
    assert_eq!(v["initial_condition"]["holds"], Value::Bool(true));
    assert!(v["dalpha_max_deg"].as_f64().unwrap() > 35.0);
}

#[test]
fn design_text_reports_conditions_and_the_initial_check() {
    let o = uav_erg(&["design", paper().to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = stdout(&o);
    for needle in [
        "epsilon",
        "P_W",
        "P_T",
        "Gamma_T",
        "chi_Out table",
        "eq. 56",
        "[holds]",
    ] {
        assert!(t.contains(needle), "missing {needle:?} in\n{t}");
    }
}

#[test]
fn fly_paper_on_the_ideal_plant_writes_spec_outputs() {
    let out = out_dir("paper-ideal");
    let o = fly(&paper(), &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("reached"),
        "one-line summary: {}",
        stdout(&o)
    );

    let (header, rows) = read_csv(&out.join("trajectory.csv"));
    assert_eq!(
        &header[..SPEC_HEADER.len()],
        &SPEC_HEADER[..],
        "SPEC column prefix"
    );
    assert!(
        header.len() > SPEC_HEADER.len(),
        "extra columns after the SPEC ones"
    );
    assert!(rows.iter().all(|r| r.len() == header.len()));

    let dj = read_json(&out.join("design.json"));
    assert!(
        dj["epsilon"].as_f64().unwrap() > 0.0,
        "design.json beside the flight"
    );
    assert!(std::fs::read_to_string(out.join("design.txt"))
        .unwrap()
        .contains("theory conditions"));
    let s = read_json(&out.join("summary.json"));
    for k in SUMMARY_KEYS {
        assert!(s.get(k).is_some(), "summary key {k} missing");
    }
    for k in ["thrust", "torque", "wall", "obstacle", "attitude"] {
        assert!(s["violations"][k].is_u64(), "violations.{k}");
    }
    assert_eq!(
        rows.len() as u64,
        s["samples"].as_u64().unwrap(),
        "one row per sample"
    );
    let dt = rows[1][0] - rows[0][0];
    assert!((dt - 1e-3).abs() < 1e-12, "controller period {dt}");
    assert_eq!(s["reached"], Value::Bool(true));
    assert_eq!(safety_violations(&s), 0);
    assert!(s["first_contact_s"].is_null());
    assert!(s["wall_clock_s"].as_f64().unwrap() > 0.0);
    let ttg = s["time_to_goal_s"].as_f64().unwrap();
    assert!(ttg > 0.0 && ttg < 60.0, "time to goal {ttg}");
    // the CSV agrees with the summary
    let t_idx = col(&header, "T");
    let max_t = rows.iter().map(|r| r[t_idx]).fold(0.0, f64::max);
    assert_eq!(max_t, s["max_thrust_N"].as_f64().unwrap());
    let last = rows.last().unwrap();
    let fp = s["final_position"].as_array().unwrap();
    for (k, name) in ["p_x", "p_y", "p_z"].iter().enumerate() {
        assert_eq!(last[col(&header, name)], fp[k].as_f64().unwrap());
    }

    for png in ["top_view.png", "constraints.png", "tracking.png"] {
        let bytes = std::fs::read(out.join(png)).unwrap_or_else(|e| panic!("{png}: {e}"));
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{png} is a PNG");
        assert!(bytes.len() > 10_000, "{png} has content");
    }
}

/// With the ERG off (w = r from t = 0) the paper flight breaks the thrust and
/// attitude-error limits that the governed flight keeps. (It does not touch the sphere:
/// the saturated attitude transient throws it sideways past the sphere; see
/// `tests/rapier_vs_ideal.rs` for the pinned figures and the contact-time check.)
#[test]
fn fly_without_the_erg_breaks_the_limits_the_erg_keeps() {
    let out = out_dir("paper-no-erg");
    let o = fly(&paper(), &out, &["--no-erg", "--no-figures"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("ERG off"), "{}", stdout(&o));
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["erg"], Value::Bool(false));
    assert!(
        s["violations"]["thrust"].as_u64().unwrap() > 0,
        "{}",
        s["violations"]
    );
    assert!(
        s["violations"]["attitude"].as_u64().unwrap() > 0,
        "{}",
        s["violations"]
    );
    assert!(s["max_thrust_N"].as_f64().unwrap() > 39.24);
    let (header, rows) = read_csv(&out.join("trajectory.csv"));
    let (wx, rx) = (col(&header, "w_y"), col(&header, "r_y"));
    assert!(rows.iter().all(|r| r[wx] == r[rx]), "w = r throughout");
    assert!(
        !out.join("top_view.png").exists(),
        "--no-figures draws nothing"
    );
}

fn bad_scenario(name: &str, edit: impl Fn(&str) -> String) -> PathBuf {
    let text = std::fs::read_to_string(paper()).unwrap();
    let edited = edit(&text);
    assert_ne!(edited, text, "the edit applies");
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli-bad");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, edited).unwrap();
    p
}

fn assert_fails_naming(path: &Path, needle: &str) {
    for cmd in ["design", "fly"] {
        let out = out_dir(&format!("bad-{cmd}-{needle}"));
        let o = if cmd == "fly" {
            fly(path, &out, &["--no-figures"])
        } else {
            uav_erg(&["design", path.to_str().unwrap()])
        };
        assert_eq!(o.status.code(), Some(2), "{cmd}: exit code 2");
        let e = stderr(&o);
        assert!(e.contains(needle), "{cmd}: the error names {needle:?}: {e}");
        assert!(!e.contains("panicked"), "{cmd}: no panic: {e}");
    }
}

#[test]
fn an_unknown_key_is_an_error_naming_it() {
    let p = bad_scenario("unknown_key.toml", |t| {
        t.replace("tau_max = 0.2", "tau_max = 0.2\ntau_maks = 0.3")
    });
    assert_fails_naming(&p, "tau_maks");
}

#[test]
fn thrust_below_weight_is_an_error_naming_t_max() {
    let p = bad_scenario("t_max_low.toml", |t| {
        t.replace("T_max = 39.24", "T_max = 19.0")
    });
    assert_fails_naming(&p, "T_max");
}

#[test]
fn a_start_inside_the_sphere_is_refused_by_fly_naming_the_margin() {
    let p = bad_scenario("start_in_sphere.toml", |t| {
        t.replace("p = [0.0, 0.0, 0.0]", "p = [0.0, 20.0, 0.0]")
    });
    // design reports the failed eq. 56 check but succeeds; fly refuses to start
    let d = uav_erg(&["design", p.to_str().unwrap(), "--json"]);
    assert!(d.status.success(), "{}", stderr(&d));
    let v: Value = serde_json::from_str(&stdout(&d)).unwrap();
    assert_eq!(v["initial_condition"]["holds"], Value::Bool(false));
    let out = out_dir("start-in-sphere");
    let o = fly(&p, &out, &["--no-figures"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("Delta_obs1"), "{}", stderr(&o));
}

#[test]
fn a_missing_file_is_an_error() {
    let o = uav_erg(&["design", "no/such/scenario.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no/such/scenario.toml"));
}

/// Every scenario in scenarios/, on every plant (ideal, rapier, quadrotor): zero thrust, wall, sphere and attitude
/// violations, no contact, r* reached within the duration, and the final yaw at the
/// final yaw reference.
#[test]
fn every_scenario_flies_safely_and_reaches_on_both_plants() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(scenarios_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        // (disturbed scenarios and campaign files are flown by their own tests)
        .filter(|p| {
            uav_erg::scenario::Scenario::from_file(p).is_ok_and(|s| {
                s.wind.is_none()
                    && s.faults.is_empty()
                    && s.sensing.is_exact()
                    && s.mismatch.is_none()
            })
        })
        .collect();
    files.sort();
    assert!(files.len() >= 6, "the scenario set: {files:?}");
    for f in &files {
        for plant in ["ideal", "rapier", "quadrotor"] {
            let name = format!("{}-{plant}", f.file_stem().unwrap().to_string_lossy());
            let out = out_dir(&format!("all-{name}"));
            let o = fly_on(plant, f, &out, &["--no-figures"]);
            assert!(o.status.success(), "{name}: {}", stderr(&o));
            let s = read_json(&out.join("summary.json"));
            assert_eq!(s["plant"], Value::String(plant.into()));
            assert_eq!(s["reached"], Value::Bool(true), "{name}: reached");
            assert_eq!(safety_violations(&s), 0, "{name}: {}", s["violations"]);
            assert!(s["first_contact_s"].is_null(), "{name}: contact");
            let ttg = s["time_to_goal_s"].as_f64().unwrap();
            assert!(ttg <= s["duration_s"].as_f64().unwrap(), "{name}");
            let (header, rows) = read_csv(&out.join("trajectory.csv"));
            let last = rows.last().unwrap();
            let yaw_err = wrap_angle(last[col(&header, "yaw")] - last[col(&header, "phi")]);
            assert!(
                yaw_err.abs() < 1f64.to_radians(),
                "{name}: final yaw error {yaw_err} rad"
            );
        }
    }
}

// ---------------------------------------------------------------- quadrotor plant (issue 9)

#[test]
fn fly_paper_on_the_quadrotor_reports_rotor_figures() {
    let out = out_dir("paper-quadrotor");
    let o = fly_on("quadrotor", &paper(), &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["plant"], Value::String("quadrotor".into()));
    assert_eq!(s["reached"], Value::Bool(true));
    assert_eq!(safety_violations(&s), 0, "{}", s["violations"]);
    let sat = s["rotor_saturated_samples"].as_u64().expect("a count");
    let ratio = s["max_rotor_command_ratio"].as_f64().expect("a number");
    // hover is sqrt(m g / (4 k_f)) / w_max = 0.707 of full speed; the flight asks a little more
    assert!(sat == 0 && (0.7..1.0).contains(&ratio), "{sat} {ratio}");
    assert!(out.join("rotors.png").exists(), "the rotor-speed figure");
    // rotors.csv: one row per controller step applied, and what the mixer was asked is
    // the controller's (T, tau) of trajectory.csv at the same sample, bit for bit
    let table = |f: &str| -> (Vec<String>, Vec<Vec<f64>>) {
        let text = std::fs::read_to_string(out.join(f)).unwrap();
        let mut lines = text.lines();
        let head = lines.next().unwrap().split(',').map(String::from).collect();
        let rows = lines
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        (head, rows)
    };
    let (rh, rotors) = table("rotors.csv");
    let (th, traj) = table("trajectory.csv");
    assert_eq!(rh, uav_erg_harness::record::ROTOR_COLUMNS);
    assert_eq!(
        rotors.len() + 1,
        traj.len(),
        "the last sample is not applied"
    );
    let col = |h: &[String], n: &str| h.iter().position(|c| c == n).unwrap();
    for (r, x) in rotors.iter().zip(&traj) {
        // (the plant's clock, summed in steps: equal to rounding)
        assert!(
            (r[0] - x[col(&th, "t")]).abs() < 1e-9,
            "t {} vs {}",
            r[0],
            x[0]
        );
        for (a, b) in [
            ("T_demanded", "T"),
            ("tau_x_demanded", "tau_x"),
            ("tau_z_demanded", "tau_z"),
        ] {
            assert_eq!(r[col(&rh, a)], x[col(&th, b)], "{a} at t = {}", r[0]);
        }
        for i in 1..=4 {
            let w = r[col(&rh, &format!("w_{i}"))];
            assert!(
                (100.0..=800.0).contains(&w),
                "w_{i} = {w} inside [w_min, w_max]"
            );
        }
    }
    // the other plants have no rotors: null, and no rotors.csv
    let out_i = out_dir("paper-ideal-rotor-keys");
    assert!(fly(&paper(), &out_i, &["--no-figures"]).status.success());
    let si = read_json(&out_i.join("summary.json"));
    assert!(si["rotor_saturated_samples"].is_null() && si["max_rotor_command_ratio"].is_null());
    assert!(!out_i.join("rotors.csv").exists());
}

#[test]
fn design_warns_about_the_phase_margin_of_30_ms_motors_with_the_papers_gains() {
    let p = bad_scenario("motors30_paper_gains.toml", |t| {
        t.replace("tau_m = 0.001", "tau_m = 0.03")
    });
    let o = uav_erg(&["design", p.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("phase margin 10.4"), "{text}");
    assert!(
        text.contains("WARNING: phase margin below 45 deg"),
        "{text}"
    );
    let o = uav_erg(&["design", p.to_str().unwrap(), "--json"]);
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let axes = v["quadrotor"]["inner_loop"]["axes"].as_array().unwrap();
    assert!(axes.iter().all(|a| a["warning"] == Value::Bool(true)));
}

#[test]
fn paper_motors30_keeps_45_degrees_and_reaches_on_the_quadrotor() {
    let p = scenarios_dir().join("paper_motors30.toml");
    let o = uav_erg(&["design", p.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let q = &v["quadrotor"];
    assert_eq!(q["inner_loop"]["tau_m_s"].as_f64(), Some(0.03));
    for a in q["inner_loop"]["axes"].as_array().unwrap() {
        let pm = a["phase_margin_deg"].as_f64().unwrap();
        assert!(pm >= 45.0, "{}: {pm} deg", a["axis"]);
    }
    let out = out_dir("paper-motors30-quadrotor");
    let o = fly_on("quadrotor", &p, &out, &["--no-figures"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["reached"], Value::Bool(true));
    assert_eq!(safety_violations(&s), 0, "{}", s["violations"]);
}

/// Bad `[rotors]` input: exit 2, one line naming the field, the value and the rule.
fn assert_one_line_error(path: &Path, needles: &[&str]) {
    for cmd in ["design", "fly"] {
        let out = out_dir(&format!("bad-rotors-{cmd}-{}", needles[0]));
        let o = if cmd == "fly" {
            fly_on("quadrotor", path, &out, &["--no-figures"])
        } else {
            uav_erg(&["design", path.to_str().unwrap()])
        };
        assert_eq!(o.status.code(), Some(2), "{cmd}: exit code 2");
        let e = stderr(&o);
        assert_eq!(e.trim_end().lines().count(), 1, "{cmd}: one line: {e}");
        for n in needles {
            assert!(e.contains(n), "{cmd}: the error names {n:?}: {e}");
        }
    }
}

#[test]
fn bad_rotor_input_exits_2_naming_field_value_and_rule() {
    let p = bad_scenario("rotors_negative_tau.toml", |t| {
        t.replace("tau_m = 0.001", "tau_m = -0.01")
    });
    assert_one_line_error(&p, &["rotors.tau_m", "-0.01", ">= 0"]);
    let p = bad_scenario("rotors_w_range.toml", |t| {
        t.replace("w_max = 800.0", "w_max = 90.0")
    });
    assert_one_line_error(&p, &["rotors.w_max", "90", "> rotors.w_min"]);
    let p = bad_scenario("rotors_unknown_key.toml", |t| {
        t.replace("tau_m = 0.001", "tau_m = 0.001\ntau_motor = 0.002")
    });
    assert_one_line_error(&p, &["tau_motor", "unknown field"]);
}

/// Without the `rerun` feature, `--rerun` and `--rerun-worst` exit 2 (before flying)
/// with the one line that says how to rebuild.
#[cfg(not(feature = "rerun"))]
#[test]
fn rerun_without_the_feature_exits_2_with_how_to_enable_it() {
    let out = out_dir("rerun-off");
    for args in [
        vec![
            "fly",
            paper().to_str().unwrap(),
            "--rerun",
            "--out",
            out.to_str().unwrap(),
        ],
        vec![
            "campaign",
            "--cases",
            "1",
            "--rerun-worst",
            "1",
            "--out",
            out.to_str().unwrap(),
        ],
    ] {
        let o = uav_erg(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let e = stderr(&o);
        assert_eq!(e.lines().count(), 1, "{e}");
        assert!(
            e.contains("needs the `rerun` feature") && e.contains("--features rerun"),
            "{e}"
        );
    }
    assert!(!out.exists(), "nothing written");
}

/// With the feature: a short flight's recording next to trajectory.csv.
#[cfg(feature = "rerun")]
#[test]
fn rerun_writes_flight_rrd_beside_the_csv() {
    let out = out_dir("rerun-on");
    let o = fly(&paper(), &out, &["--rerun", "--no-figures"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rrd = out.join("flight.rrd");
    assert!(std::fs::metadata(&rrd)
        .map(|m| m.len() > 1000)
        .unwrap_or(false));
    assert!(stdout(&o).contains("rerun: "), "{}", stdout(&o));
}

/// `fly` (and `design`) of an input breaking a limit of README "Limits": exit 2, one
/// line on stderr naming `field`, no panic, and nothing written (the output directory
/// is not created).
fn assert_refused_before_writing(path: &Path, field: &str) {
    for cmd in ["design", "fly"] {
        let out = out_dir(&format!(
            "limits-{cmd}-{}",
            path.file_stem().unwrap().to_string_lossy()
        ));
        let o = if cmd == "fly" {
            fly(path, &out, &[])
        } else {
            uav_erg(&["design", path.to_str().unwrap()])
        };
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{cmd}: exit code 2: {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{cmd}: one line: {e}");
        assert!(
            e.contains(&format!("`{field}`")),
            "{cmd}: names {field}: {e}"
        );
        assert!(!e.contains("panicked"), "{cmd}: no panic: {e}");
        assert!(!out.exists(), "{cmd}: nothing written to {}", out.display());
    }
}

#[test]
fn a_duration_beyond_the_controller_step_limit_exits_2_naming_duration_s() {
    // 1e15 s panicked (capacity overflow), 1e9 s aborted allocating tens of GB
    for d in ["1e15", "1e9", "1001.0"] {
        let p = bad_scenario(&format!("duration_{d}.toml"), |t| {
            t.replace("duration_s = 60.0", &format!("duration_s = {d}"))
        });
        assert_refused_before_writing(&p, "duration_s");
        let e = stderr(&uav_erg(&["design", p.to_str().unwrap()]));
        assert!(
            e.contains("at most 1000000 controller steps"),
            "the rule: {e}"
        );
    }
    // nor NaN, infinite, zero or negative durations
    for (name, d) in [
        ("nan", "nan"),
        ("inf", "inf"),
        ("zero", "0.0"),
        ("neg", "-5.0"),
    ] {
        let p = bad_scenario(&format!("duration_{name}.toml"), |t| {
            t.replace("duration_s = 60.0", &format!("duration_s = {d}"))
        });
        assert_refused_before_writing(&p, "duration_s");
    }
}

#[test]
fn a_controller_step_too_fine_for_the_duration_exits_2_naming_erg_step() {
    // 1e-6 s steps over 60 s: 6e7 samples, aborted allocating ~24 GB
    let p = bad_scenario("erg_step_1e-6.toml", |t| {
        t.replace("erg_step = 0.001", "erg_step = 1e-6") + "\n[sim]\nplant_step_s = 1e-6\n"
    });
    assert_refused_before_writing(&p, "erg.erg_step");
}

#[test]
fn a_plant_step_too_fine_for_the_duration_exits_2_naming_plant_step_s() {
    // 6e10 plant steps of 1e-9 s over 60 s (10^6 per controller step): hours of run time
    let p = bad_scenario("plant_step_1e-9.toml", |t| {
        t.to_string() + "\n[sim]\nplant_step_s = 1e-9\n"
    });
    assert_refused_before_writing(&p, "sim.plant_step_s");
    let e = stderr(&uav_erg(&["design", p.to_str().unwrap()]));
    assert!(e.contains("at most 100000000 plant steps"), "the rule: {e}");
}

#[test]
fn a_scenario_name_with_parent_components_stays_under_out() {
    // fly without --out in a fresh working directory top/a/b: the old
    // `out/../../x-ideal` landed in top/a, beside the working directory
    let top = out_dir("name-traversal");
    let cwd = top.join("a").join("b");
    std::fs::create_dir_all(&cwd).unwrap();
    let p = bad_scenario("name_traversal.toml", |t| {
        t.replace("name = \"paper\"", "name = \"../../x\"")
            .replace("duration_s = 60.0", "duration_s = 2.0")
    });
    let o = Command::new(env!("CARGO_BIN_EXE_uav-erg"))
        .args(["fly", p.to_str().unwrap(), "--no-figures"])
        .current_dir(&cwd)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let entries = |d: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    assert_eq!(entries(&top), ["a"], "nothing new beside a/");
    assert_eq!(entries(&top.join("a")), ["b"], "nothing new beside b/");
    assert_eq!(entries(&cwd), ["out"], "only out/ in the working directory");
    let dirs = entries(&cwd.join("out"));
    assert_eq!(dirs, ["_._.._x-ideal"], "one directory, the name made safe");
    let dir = cwd.join("out").join(&dirs[0]);
    assert!(dir.join("trajectory.csv").is_file());
    // the summary keeps the name as written
    let s = read_json(&dir.join("summary.json"));
    assert_eq!(s["scenario"], "../../x");
    for (name, safe) in [
        ("paper", "paper"),
        ("..", "_."),
        (".", "_"),
        ("", "scenario"),
        ("/etc/passwd", "_etc_passwd"),
        ("a\\..\\b", "a_.._b"),
        ("C:x", "C_x"),
    ] {
        assert_eq!(uav_erg_harness::cli::safe_file_name(name), safe, "{name:?}");
    }
    let long = "é".repeat(300);
    assert_eq!(uav_erg_harness::cli::safe_file_name(&long).len(), 100);
}

/// A scenario built in code (as the campaigns and `falsify` build theirs) is not checked
/// by the TOML reader: the flight checks the limits itself, before allocating its record.
#[test]
fn a_scenario_built_in_code_beyond_the_limits_is_refused_by_the_flight() {
    use uav_erg_harness::flight::{fly_scenario, FlyOptions};
    use uav_erg_harness::plant::PlantKind;
    for plant in [PlantKind::Ideal, PlantKind::Quadrotor] {
        let opts = FlyOptions {
            plant,
            erg: true,
            record: true,
            progress: false,
        };
        for (d, step, field) in [
            (1e15, 1e-3, "duration_s"),
            (1e9, 1e-3, "duration_s"),
            (60.0, 1e-6, "erg.erg_step"),
        ] {
            let mut s = uav_erg::scenario::Scenario::paper();
            s.duration_s = d;
            s.erg.erg_step = step;
            s.sim.plant_step_s = step;
            let e = fly_scenario(&s, &opts).err().expect("refused");
            let uav_erg_harness::HarnessError::Param(p) = &e else {
                panic!("a parameter error: {e}");
            };
            assert_eq!(p.field(), field, "{e}");
        }
    }
}
