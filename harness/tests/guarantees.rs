//! The guarantee table from the command line (SPEC section 15): every shipped scenario
//! prints it; configurations no certificate covers are refused or flagged.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_uav-erg"));
    c.current_dir(root());
    c
}

fn scenario(name: &str) -> String {
    std::fs::read_to_string(root().join("scenarios").join(format!("{name}.toml"))).unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("uav-erg-guarantees-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn every_shipped_scenario_prints_its_guarantee_table() {
    for entry in std::fs::read_dir(root().join("scenarios")).unwrap() {
        let path = entry.unwrap().path();
        if path.file_name().unwrap() == "robustness.toml" {
            continue;
        }
        let out = bin()
            .arg("design")
            .arg(&path)
            .arg("--json")
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", path.display());
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let rows = v["guarantees"].as_array().expect("guarantees");
        for c in ["thrust", "torque", "attitude", "small_gain_theorem1"] {
            assert!(
                rows.iter().any(|r| r["constraint"] == c),
                "{}: {c}",
                path.display()
            );
        }
        for r in rows {
            let st = r["status"].as_str().unwrap();
            assert!(["proved", "sampled", "not_covered"].contains(&st));
            assert!(!r["basis"].as_str().unwrap().is_empty());
        }
        let name = v["scenario"].as_str().unwrap();
        if ["paper", "paper_trajectory", "paper_wind"].contains(&name) {
            assert!(
                rows.iter().all(|r| r["status"] != "not_covered"),
                "{name}: {rows:?}"
            );
        }
        if name == "paper_wind" {
            // its wind within d_max, its sensing noise reserved for by the design
            let status = |c: &str| {
                rows.iter()
                    .find(|r| r["constraint"] == c)
                    .map(|r| r["status"].clone())
            };
            assert_eq!(status("wind").unwrap(), "sampled");
            assert_eq!(status("sensing_noise").unwrap(), "proved");
        }
    }
}

#[test]
fn robust_floor_is_refused_by_design_and_fly() {
    // the paper's vehicle, T_max 21 N, d_max 1, a floor at p_z <= 6, a 10 % heavier plant
    let s = scenario("paper")
        .replace("name = \"paper\"", "name = \"robust_floor\"")
        .replace("T_max = 39.24", "T_max = 21.0")
        .replace(
            "erg_step = 0.001",
            "erg_step = 0.001\ndisturbance_accel_max = 1.0",
        )
        .replace(
            "c = [0.7071067811865476, 0.7071067811865476, 0.0]",
            "c = [0.0, 0.0, -1.0]",
        )
        .replace("d = 42.42640687119285   # 60 / sqrt(2)", "d = 6.0")
        .replace("r = [0.0, 80.0, 0.0]", "r = [10.0, 0.0, 0.0]")
        + "\n[mismatch]\nmass = 1.1\n";
    let dir = tmp("floor");
    let p = write(&dir, "robust_floor.toml", &s);
    for cmd in ["design", "fly"] {
        let mut c = bin();
        c.arg(cmd).arg(&p);
        if cmd == "fly" {
            c.arg("--out").arg(dir.join("o"));
        }
        let out = c.output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{cmd}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(
            err.contains("`T_max` = 21") && err.contains("d_max = 1"),
            "{err}"
        );
    }
}

#[test]
fn the_sampled_data_limit_refuses_4_5_ms_and_certifies_3_ms() {
    let base = scenario("paper_trajectory").replace("tau_max = 0.2", "tau_max = 0.08")
        + "\n[sim]\nplant_step_s = 0.0005\n";
    let dir = tmp("zoh");
    let slow = write(
        &dir,
        "slow.toml",
        &base.replace("erg_step = 0.001", "erg_step = 0.0045"),
    );
    let out = bin().arg("design").arg(&slow).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("`erg_step` = 0.0045") && err.contains("spectral radius"),
        "{err}"
    );
    let ok = write(
        &dir,
        "ok.toml",
        &base.replace("erg_step = 0.001", "erg_step = 0.003"),
    );
    let out = bin()
        .arg("design")
        .arg(&ok)
        .arg("--json")
        .arg("--strict")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let row = v["guarantees"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["constraint"] == "sampled_data_cascade")
        .unwrap()
        .clone();
    let radius = row["numbers"]["spectral_radius"].as_f64().unwrap();
    assert!(radius < 1.0 && row["numbers"]["erg_step_limit_s"].as_f64().unwrap() < 0.0045);
    let out = bin()
        .args(["fly", ok.to_str().unwrap(), "--no-figures", "--out"])
        .arg(dir.join("fly"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let sum: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("fly/summary.json")).unwrap())
            .unwrap();
    assert_eq!(sum["margins"], "trajectory");
    assert_eq!(sum["reached"], true);
    for k in ["thrust", "torque", "wall", "obstacle", "attitude"] {
        assert_eq!(sum["violations"][k], 0, "{k}");
    }
}

#[test]
fn trajectory_margins_with_the_observer_or_the_robust_margin_are_refused() {
    let t = scenario("paper_trajectory");
    let dir = tmp("traj");
    for (field, extra) in [
        ("observer_bandwidth", "observer_bandwidth = 2.0"),
        ("disturbance_accel_max", "disturbance_accel_max = 0.5"),
    ] {
        let anchor = "\ndsm = \"trajectory\"";
        assert!(t.contains(anchor), "paper_trajectory.toml sets {anchor}");
        let p = write(
            &dir,
            &format!("{field}.toml"),
            &t.replace(anchor, &format!("{anchor}\n{extra}")),
        );
        let out = bin().arg("design").arg(&p).output().unwrap();
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!("`{field}`")) && err.contains("trajectory"),
            "{err}"
        );
    }
}

#[test]
fn a_declared_wind_no_margin_covers_is_not_covered_and_strict_refuses_it() {
    let s = scenario("paper").replace("name = \"paper\"", "name = \"paper_wind3\"")
        + "\n[wind]\nmean = [2.1213203435596424, 2.1213203435596424, 0.0]\n";
    let dir = tmp("wind");
    let p = write(&dir, "wind3.toml", &s);
    let out = bin().arg("design").arg(&p).arg("--json").output().unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v["guarantees"].as_array().unwrap();
    for c in ["thrust", "attitude", "wall[1]", "sphere[1]", "wind"] {
        let r = rows.iter().find(|r| r["constraint"] == c).unwrap();
        assert_eq!(r["status"], "not_covered", "{c}");
    }
    let out = bin()
        .arg("design")
        .arg(&p)
        .arg("--strict")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not covered: thrust"));
}

/// paper_wind on the motor-level plant (8 m/s wind, Dryden turbulence, sensor noise,
/// 30 ms motors): its table covers it (the noise's reserves applied, the wind's residual
/// within d_max), so `fly` flies it without a warning, with zero violations, and
/// `--strict` accepts it. With four times its noise the reserves do not fit: flown with
/// the WARNING line and the rows listed in summary.json, refused by `--strict`.
#[test]
fn paper_wind_is_covered_and_four_times_its_noise_is_flown_with_a_warning() {
    let dir = tmp("paper_wind");
    let fly = |scenario: &std::path::Path, out: std::path::PathBuf, strict: bool| {
        let mut c = bin();
        c.arg("fly").arg(scenario).args(["--plant", "quadrotor"]);
        if strict {
            c.arg("--strict");
        }
        c.arg("--out").arg(out).output().unwrap()
    };
    let summary = |d: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap()
    };
    let shipped = std::path::Path::new("scenarios/paper_wind.toml");
    let out = fly(shipped, dir.join("shipped"), true);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!String::from_utf8_lossy(&out.stdout).contains("WARNING"));
    let v = summary(&dir.join("shipped"));
    assert_eq!(v["margins"], "lyapunov+robust");
    assert_eq!(v["reached"], true);
    let viol = &v["violations"];
    for k in ["thrust", "torque", "wall", "obstacle", "attitude"] {
        assert_eq!(viol[k], 0, "{k}: {viol}");
    }
    let noisy = scenario("paper_wind")
        .replace("sigma_p = 0.02", "sigma_p = 0.08")
        .replace("sigma_v = 0.05", "sigma_v = 0.2")
        .replace("sigma_attitude_deg = 0.3", "sigma_attitude_deg = 1.2")
        .replace("sigma_omega = 0.005", "sigma_omega = 0.02");
    let p = write(&dir, "noisy.toml", &noisy);
    let out = fly(&p, dir.join("noisy"), false);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("WARNING: not covered"));
    let v = summary(&dir.join("noisy"));
    assert!(
        v["not_covered"].as_str().unwrap().contains("sensing_noise"),
        "{}",
        v["not_covered"]
    );
    let strict = fly(&p, dir.join("noisy_strict"), true);
    assert_eq!(strict.status.code(), Some(2));
}

/// The declared disturbances' residuals add up against the one d_max: paper_wind's wind
/// (2.08 m/s^2) and a 20 % heavier plant (0.65 m/s^2 through the observer) are each
/// within d_max = 2.25, together not.
#[test]
fn declared_residuals_add_up_against_d_max() {
    let s = scenario("paper_wind") + "\n[mismatch]\nmass = 1.2\n";
    let dir = tmp("sum");
    let p = write(&dir, "wind_mass.toml", &s);
    let out = bin().arg("design").arg(&p).arg("--json").output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v["guarantees"].as_array().unwrap();
    let row = |c: &str| rows.iter().find(|r| r["constraint"] == c).unwrap();
    for c in ["wind", "mismatch"] {
        let r = row(c);
        let (own, total) = (
            r["numbers"]["residual_estimate"].as_f64().unwrap(),
            r["numbers"]["residual_estimate_total"].as_f64().unwrap(),
        );
        let d_max = r["numbers"]["d_max"].as_f64().unwrap();
        assert!(
            own < d_max && total > d_max,
            "{c}: {own} {total} (d_max {d_max})"
        );
        assert_eq!(r["status"], "not_covered", "{c}");
    }
}
